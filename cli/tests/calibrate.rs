//! `leverarm calibrate` on simulated logs of an array with known errors, and what the other
//! commands do with the calibrated layout it writes: `solve` at rest reads ω̇ near zero where
//! the nominal layout reads the biases as rotation; bad logs and layouts are refused naming
//! what is wrong, and nothing is written.

mod common;

use common::data::layout_file;
use common::{files, leverarm, ok, stderr};
use leverarm::array::{Accelerometer, GyroTriad, Layout};
use leverarm::calibration::CalibrationLog;
use leverarm::sim::Trial;
use leverarm::sim::calibration::{ArrayErrors, ArrayTruth, CalibrationSession};
use nalgebra::{Rotation3, Vector3};
use std::fmt::Write as _;
use std::path::Path;

/// Three triads at generic points of a 4 cm box, each turned its own way, and two gyros.
fn board() -> Layout {
    let centres = [
        Vector3::new(0.02, 0.015, -0.01),
        Vector3::new(-0.018, 0.02, 0.012),
        Vector3::new(0.01, -0.02, 0.018),
        Vector3::new(-0.015, -0.012, -0.02),
    ];
    let turns = [
        Rotation3::from_euler_angles(0.1, 0.2, 0.3),
        Rotation3::from_euler_angles(1.0, -0.4, 0.7),
        Rotation3::from_euler_angles(-0.6, 0.9, -1.2),
        Rotation3::from_euler_angles(2.0, 0.3, -0.5),
    ];
    let mut sensors = Vec::new();
    for (c, t) in centres.iter().zip(&turns) {
        for m in 0..3 {
            sensors.push(Accelerometer::new(*c, t.matrix().row(m).transpose()).unwrap());
        }
    }
    let gyros = vec![
        GyroTriad::new(*turns[0].matrix()).unwrap(),
        GyroTriad::new(*turns[2].matrix()).unwrap(),
    ];
    Layout::new(sensors).unwrap().with_gyros(gyros)
}

/// The log as the command reads it: t, a1..aN, g1x..gMz.
fn write_log(path: &Path, log: &CalibrationLog) {
    let mut s = String::from("t");
    (1..=log.accels()).for_each(|i| write!(s, ",a{i}").unwrap());
    for j in 1..=log.gyros() {
        for a in ["x", "y", "z"] {
            write!(s, ",g{j}{a}").unwrap();
        }
    }
    s.push('\n');
    for k in 0..log.len() {
        write!(s, "{}", log.time()[k]).unwrap();
        for v in log.accel(k).iter().chain(log.gyro(k)) {
            write!(s, ",{v}").unwrap();
        }
        s.push('\n');
    }
    std::fs::write(path, s).unwrap();
}

/// A nominal layout file and a log of the perturbed array in `dir`.
fn setup(dir: &Path, session: &CalibrationSession) -> (Layout, ArrayTruth) {
    let nominal = board();
    let truth = ArrayTruth::perturbed(&nominal, &ArrayErrors::default(), Trial::new(5, 0)).unwrap();
    let log = session
        .simulate(&nominal, &truth, Trial::new(5, 0))
        .unwrap();
    std::fs::write(
        dir.join("nominal.json"),
        serde_json::to_string(&nominal).unwrap(),
    )
    .unwrap();
    write_log(&dir.join("log.csv"), &log);
    (nominal, truth)
}

/// RMS of the ω̇ columns of a `solve` output over the rows with `t` in the first pose at rest.
fn wdot_rms_in_first_pose(csv: &str, session: &CalibrationSession) -> f64 {
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
    let (t, w) = (col("t"), [col("wdx"), col("wdy"), col("wdz")]);
    let (mut sum, mut n) = (0.0, 0);
    for line in lines {
        let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        if v[t] > 0.5 && v[t] < session.rest - 0.5 {
            sum += w.iter().map(|&c| v[c] * v[c]).sum::<f64>();
            n += 3;
        }
    }
    assert!(n > 0);
    (sum / n as f64).sqrt()
}

#[test]
fn calibrates_and_every_command_reads_the_result() {
    let dir = tempfile::tempdir().unwrap();
    let session = CalibrationSession::default();
    let (nominal, truth) = setup(dir.path(), &session);
    let args = [
        "calibrate",
        "--layout",
        "nominal.json",
        "--input",
        "log.csv",
        "--output",
        "cal.json",
        "--report",
        "report.json",
    ];
    ok(&leverarm(dir.path(), &args));
    let cal = layout_file(&dir.path().join("cal.json"));
    assert_eq!(cal.sensors().len(), nominal.sensors().len());
    assert_eq!(cal.gyros().len(), 2);
    // the biases are found (truth up to 0.1 g): within 5 sigma of the truth
    for (i, (a, t)) in cal.sensors().iter().zip(&truth.biases).enumerate() {
        let sd = a.uncertainty().unwrap().bias_std;
        assert!(
            (a.bias() - t).abs() < 5.0 * sd,
            "a{}: {} vs {t} (σ {sd})",
            i + 1,
            a.bias()
        );
    }
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("report.json")).unwrap())
            .unwrap();
    for key in [
        "rest",
        "residuals",
        "noise",
        "closure",
        "gauges",
        "held",
        "converged",
    ] {
        assert!(report.get(key).is_some(), "report without {key}");
    }
    // the calibrated layout reads back in the layout command and the budget
    ok(&leverarm(dir.path(), &["layout", "--layout", "cal.json"]));
    ok(&leverarm(
        dir.path(),
        &["budget", "--layout", "cal.json", "--mode", "gyro-aided"],
    ));

    // sensors placed around the calibrated board keep its calibration and its gyros
    let args = [
        "place",
        "--sensors",
        "2",
        "--fixed",
        "cal.json",
        "--envelope",
        "ball:0.05",
        "--mode",
        "gyro-aided",
        "--seed",
        "1",
        "--starts",
        "1",
        "--output",
        "placed.json",
    ];
    ok(&leverarm(dir.path(), &args));
    let placed = layout_file(&dir.path().join("placed.json"));
    assert_eq!(placed.gyros(), cal.gyros());
    assert_eq!(&placed.sensors()[..cal.sensors().len()], cal.sensors());

    // at rest the nominal layout reads the biases as angular acceleration; calibrated, the
    // array reads noise
    let solve = |layout: &str| {
        let args = [
            "solve",
            "--layout",
            layout,
            "--mode",
            "gyro-aided",
            "--input",
            "log.csv",
        ];
        wdot_rms_in_first_pose(&ok(&leverarm(dir.path(), &args)), &session)
    };
    let (before, after) = (solve("nominal.json"), solve("cal.json"));
    assert!(
        after < 0.2 * before,
        "ω̇ at rest: nominal {before}, calibrated {after}"
    );
}

#[test]
fn bad_logs_and_layouts_are_refused_and_nothing_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let mut session = CalibrationSession::default();
    session.motion = 0.5;
    setup(dir.path(), &session);
    let before = files(dir.path());
    let run = |args: &[&str]| {
        let o = leverarm(dir.path(), args);
        assert_eq!(o.status.code(), Some(2), "stderr: {}", stderr(&o));
        assert_eq!(files(dir.path()), before, "something was written");
        stderr(&o)
    };
    let base = [
        "calibrate",
        "--layout",
        "nominal.json",
        "--input",
        "log.csv",
        "--output",
        "cal.json",
    ];

    // too little motion to find the positions: says what would
    let e = run(&base);
    assert!(
        e.contains("log.csv") && e.contains("does not determine the positions"),
        "{e}"
    );

    // a layout without gyros
    let no_gyro = Layout::new(board().sensors().to_vec()).unwrap();
    std::fs::write(
        dir.path().join("plain.json"),
        serde_json::to_string(&no_gyro).unwrap(),
    )
    .unwrap();
    let before = files(dir.path());
    let o = leverarm(
        dir.path(),
        &[
            "calibrate",
            "--layout",
            "plain.json",
            "--input",
            "log.csv",
            "--output",
            "cal.json",
        ],
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("plain.json") && stderr(&o).contains("gyro"),
        "{}",
        stderr(&o)
    );
    assert_eq!(files(dir.path()), before);

    // a log without the second gyro's columns, and a NaN cell
    let log = std::fs::read_to_string(dir.path().join("log.csv")).unwrap();
    let cut: String = log
        .lines()
        .map(|l| l.rsplitn(4, ',').nth(3).unwrap().to_owned() + "\n")
        .collect();
    std::fs::write(dir.path().join("cut.csv"), cut).unwrap();
    let mut lines: Vec<String> = log.lines().map(str::to_owned).collect();
    let mut row: Vec<&str> = lines[10].split(',').collect();
    row[1] = "NaN";
    lines[10] = row.join(",");
    std::fs::write(dir.path().join("nan.csv"), lines.join("\n") + "\n").unwrap();
    let before = files(dir.path());
    let run = |input: &str| {
        let o = leverarm(
            dir.path(),
            &[
                "calibrate",
                "--layout",
                "nominal.json",
                "--input",
                input,
                "--output",
                "cal.json",
            ],
        );
        assert_eq!(o.status.code(), Some(2), "stderr: {}", stderr(&o));
        assert_eq!(files(dir.path()), before);
        stderr(&o)
    };
    let e = run("cut.csv");
    assert!(
        e.contains("g2x") && e.contains("g2y") && e.contains("g2z"),
        "{e}"
    );
    let e = run("nan.csv");
    assert!(e.contains("line 11") && e.contains("a1"), "{e}");

    // the report cannot be the output
    let o = leverarm(
        dir.path(),
        &[
            "calibrate",
            "--layout",
            "nominal.json",
            "--input",
            "log.csv",
            "--output",
            "x.json",
            "--report",
            "x.json",
        ],
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--report"), "{}", stderr(&o));
    assert_eq!(files(dir.path()), before);
}

/// The calibrated layout and its report are committed together or not at all: a report that
/// cannot be written (a full device) leaves an existing layout file untouched.
#[cfg(target_os = "linux")]
#[test]
fn the_layout_and_its_report_commit_together() {
    let dir = tempfile::tempdir().unwrap();
    setup(dir.path(), &CalibrationSession::default());
    std::fs::write(dir.path().join("cal.json"), "keep").unwrap();
    let before = files(dir.path());
    let o = leverarm(
        dir.path(),
        &[
            "calibrate",
            "--layout",
            "nominal.json",
            "--input",
            "log.csv",
            "--output",
            "cal.json",
            "--report",
            "/dev/full",
        ],
    );
    assert_eq!(o.status.code(), Some(1), "stderr: {}", stderr(&o));
    assert!(stderr(&o).contains("/dev/full"), "{}", stderr(&o));
    assert_eq!(
        std::fs::read_to_string(dir.path().join("cal.json")).unwrap(),
        "keep"
    );
    assert_eq!(files(dir.path()), before);
}
