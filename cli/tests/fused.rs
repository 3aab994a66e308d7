//! `leverarm solve --mode fused` and `leverarm budget --mode fused`: the fused
//! maximum-likelihood estimate of ω, ω̇ and f from the array and the gyro, end to end.

use leverarm::array::{AccelArray, Layout, tetrahedron};
use leverarm::model::readings;
use nalgebra::Vector3;

mod common;
use common::{files, input_error, leverarm, ok, write};

/// The fused output header with a `t` column.
const FUSED_HEADER: [&str; 12] = [
    "t",
    "wx",
    "wy",
    "wz",
    "wdx",
    "wdy",
    "wdz",
    "fx",
    "fy",
    "fz",
    "converged",
    "sign",
];

/// A body motion: specific force, rate and angular acceleration at a time.
type Motion = fn(f64) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>);

/// A spin-up about z from 0 to 60 rad/s in one second (3440 °/s), with a small wobble about x
/// and y: specific force, rate, angular acceleration at time `t`.
fn spin_up(t: f64) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
    let f = Vector3::new(0.2 * (3.0 * t).sin(), -0.1, -9.8);
    let w = Vector3::new(0.3 * (5.0 * t).sin(), -0.2 + 0.1 * t, 60.0 * t * t);
    let wd = Vector3::new(1.5 * (5.0 * t).cos(), 0.1, 120.0 * t);
    (f, w, wd)
}

/// A CSV `t,wx,wy,wz,a1..aN` of noise-free array readings of `motion` at 100 Hz for one
/// second, the gyro reading clipped at `range` rad/s per channel (as a saturated gyro reads).
fn csv(layout: &Layout, motion: Motion, range: f64) -> String {
    let n = layout.len();
    let mut text = String::from("t,wx,wy,wz");
    for i in 1..=n {
        text += &format!(",a{i}");
    }
    text += "\n";
    for k in 0..=100 {
        let t = k as f64 * 0.01;
        let (f, w, wd) = motion(t);
        let a = readings(layout, &f, &w, &wd);
        let g = w.map(|v| v.clamp(-range, range));
        text += &format!("{t},{},{},{}", g.x, g.y, g.z);
        for v in a.iter() {
            text += &format!(",{v:e}");
        }
        text += "\n";
    }
    text
}

/// One output row: the numbers and the two text columns.
struct Row {
    numbers: Vec<f64>,
    converged: String,
    sign: String,
}

fn parse(text: &str, header: &[&str]) -> Vec<Row> {
    let mut lines = text.lines();
    assert_eq!(lines.next().unwrap().split(',').collect::<Vec<_>>(), header);
    lines
        .map(|l| {
            let cells: Vec<&str> = l.split(',').collect();
            let k = cells.len();
            Row {
                numbers: cells[..k - 2].iter().map(|c| c.parse().unwrap()).collect(),
                converged: cells[k - 2].to_owned(),
                sign: cells[k - 1].to_owned(),
            }
        })
        .collect()
}

fn tet_args<'a>(extra: &[&'a str]) -> Vec<&'a str> {
    let mut v = vec!["solve", "--preset", "tetrahedron", "--arm", "0.1"];
    v.extend_from_slice(extra);
    v
}

#[test]
fn fused_solve_recovers_the_rate_through_gyro_saturation() {
    let dir = tempfile::tempdir().unwrap();
    let layout = tetrahedron(0.1).unwrap();
    let range = 2000f64.to_radians();
    write(dir.path(), "in.csv", &csv(&layout, spin_up, range));
    let range_text = range.to_string();
    let out = ok(&leverarm(
        dir.path(),
        &tet_args(&[
            "--mode",
            "fused",
            "--gyro-noise",
            "0.01",
            "--gyro-range",
            &range_text,
            "--input",
            "in.csv",
        ]),
    ));
    let rows = parse(&out, &FUSED_HEADER);
    assert_eq!(rows.len(), 101);
    let mut saturated = 0;
    for (k, r) in rows.iter().enumerate() {
        let t = k as f64 * 0.01;
        assert_eq!(r.numbers[0], t);
        let (f, w, wd) = spin_up(t);
        let got = |j: usize| Vector3::new(r.numbers[j], r.numbers[j + 1], r.numbers[j + 2]);
        let scale = 1.0 + w.norm() * w.norm();
        assert!((got(1) - w).norm() < 1e-9 * scale, "row {k} ω {:?}", got(1));
        assert!(
            (got(4) - wd).norm() < 1e-9 * scale,
            "row {k} ω̇ {:?}",
            got(4)
        );
        assert!((got(7) - f).norm() < 1e-9 * scale, "row {k} f {:?}", got(7));
        // rate 0 at t = 0: nothing to converge to but the gyro's reading, which is exact
        assert_eq!(r.converged, "true", "row {k}");
        if w.z.abs() >= range {
            saturated += 1;
            assert_eq!(r.sign, "saturated-gyro", "row {k}");
        } else {
            assert_eq!(r.sign, "gyro", "row {k}");
        }
    }
    assert!(saturated > 20, "the spin-up passes the range: {saturated}");

    // at the end the gyro reads its range, 25 rad/s short: the rate is the array's
    let last = rows.last().unwrap();
    assert!(last.numbers[3] - range > 25.0, "{}", last.numbers[3]);
}

#[test]
fn fused_solve_without_a_gyro_keeps_the_sign_from_sample_to_sample() {
    let dir = tempfile::tempdir().unwrap();
    let layout = tetrahedron(0.1).unwrap();
    // the rate never passes near zero, so the array sees it in every sample
    fn turning(t: f64) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
        let w = Vector3::new(2.0 + (3.0 * t).sin(), -1.0, 0.5 * t);
        let wd = Vector3::new(3.0 * (3.0 * t).cos(), 0.0, 0.5);
        (Vector3::new(0.0, 0.0, -9.8), w, wd)
    }
    let mut text = csv(&layout, turning, f64::INFINITY);
    // no gyro columns at all: the fused design without a gyro does not read them
    text = text
        .lines()
        .map(|l| {
            l.split(',')
                .enumerate()
                .filter(|(i, _)| !(1..=3).contains(i))
        })
        .map(|cells| cells.map(|(_, c)| c).collect::<Vec<_>>().join(","))
        .collect::<Vec<_>>()
        .join("\n");
    write(dir.path(), "in.csv", &text);
    let out = ok(&leverarm(
        dir.path(),
        &tet_args(&["--mode", "fused", "--without-gyro", "--input", "in.csv"]),
    ));
    let rows = parse(&out, &FUSED_HEADER);
    assert_eq!(rows.len(), 101);
    assert_eq!(rows[0].sign, "unresolved");
    // the first estimate is ω or −ω; every later one keeps that choice
    let (_, w0, _) = turning(0.0);
    let first = Vector3::new(rows[0].numbers[1], rows[0].numbers[2], rows[0].numbers[3]);
    let s = if (first - w0).norm() < (first + w0).norm() {
        1.0
    } else {
        -1.0
    };
    for (k, r) in rows.iter().enumerate() {
        let (f, w, wd) = turning(k as f64 * 0.01);
        let got = Vector3::new(r.numbers[1], r.numbers[2], r.numbers[3]);
        assert!((got - s * w).norm() < 1e-9, "row {k}: {got:?} vs {w:?}");
        let wd_got = Vector3::new(r.numbers[4], r.numbers[5], r.numbers[6]);
        assert!((wd_got - s * wd).norm() < 1e-8, "row {k}: ω̇ {wd_got:?}");
        let f_got = Vector3::new(r.numbers[7], r.numbers[8], r.numbers[9]);
        assert!((f_got - f).norm() < 1e-9, "row {k}: f {f_got:?}");
        if k > 0 {
            assert_eq!(r.sign, "previous", "row {k}");
        }
    }
}

#[test]
fn fused_solve_refuses_options_that_do_not_fit() {
    let dir = tempfile::tempdir().unwrap();
    let layout = tetrahedron(0.1).unwrap();
    write(dir.path(), "in.csv", &csv(&layout, spin_up, f64::INFINITY));
    let cases: [(&[&str], &[&str]); 6] = [
        (&["--mode", "fused"], &["--gyro-noise", "--without-gyro"]),
        (
            &["--mode", "fused", "--gyro-noise", "0"],
            &["--gyro-noise", "must be in [1e-9, 100] rad/s, got 0"],
        ),
        (&["--gyro-noise", "0.01"], &["--gyro-noise", "--mode fused"]),
        (&["--gyro-range", "30"], &["--gyro-range", "--mode fused"]),
        (
            &["--mode", "fused", "--without-gyro", "--gyro-noise", "0.01"],
            &["--without-gyro", "--gyro-noise"],
        ),
        (
            &[
                "--mode",
                "fused",
                "--gyro-noise",
                "0.01",
                "--gyro-range",
                "1e9",
            ],
            &["--gyro-range", "must be in"],
        ),
    ];
    for (extra, needles) in cases {
        let mut args = tet_args(extra);
        args.extend(["--input", "in.csv", "--output", "out.csv"]);
        input_error(&leverarm(dir.path(), &args), needles);
        assert_eq!(files(dir.path()), ["in.csv"], "{extra:?}");
    }
    // the gyro columns are required with a gyro, and named when missing
    let no_gyro: String = csv(&layout, spin_up, f64::INFINITY).replace("wy", "gy");
    write(dir.path(), "in.csv", &no_gyro);
    input_error(
        &leverarm(
            dir.path(),
            &tet_args(&[
                "--mode",
                "fused",
                "--gyro-noise",
                "0.01",
                "--input",
                "in.csv",
            ]),
        ),
        &["in.csv", "wy"],
    );
    // compensate does not take the fused mode
    input_error(
        &leverarm(
            dir.path(),
            &[
                "compensate",
                "--preset",
                "tetrahedron",
                "--arm",
                "0.1",
                "--mode",
                "fused",
                "--lever-arm=0,0,0",
                "--rate",
                "100",
                "--input",
                "in.csv",
            ],
        ),
        &["--mode", "fused", "gyro-free, gyro-aided"],
    );
}

/// The rows `t,wx,wy,wz,a1..aN` of `layout` near rest (ω = (0.01, −0.02, 0.02) rad/s), the
/// gyro of row 2 replaced by `gyro` (text, as the cells are written).
fn near_rest_csv(layout: &Layout, gyro: [&str; 3]) -> String {
    let n = layout.len();
    let mut text = String::from("t,wx,wy,wz");
    for i in 1..=n {
        text += &format!(",a{i}");
    }
    text += "\n";
    let w = Vector3::new(0.01, -0.02, 0.02);
    let a = readings(
        layout,
        &Vector3::new(0.0, 0.0, -9.8),
        &w,
        &Vector3::new(0.1, 0.0, 0.0),
    );
    for k in 0..3 {
        let g = if k == 1 {
            gyro.map(str::to_owned)
        } else {
            [w.x, w.y, w.z].map(|v| v.to_string())
        };
        text += &format!("{},{},{},{}", k as f64 * 0.01, g[0], g[1], g[2]);
        for v in a.iter() {
            text += &format!(",{v:e}");
        }
        text += "\n";
    }
    text
}

/// Inputs the fused solve can be fed that are saturated or absurd. A saturated channel is
/// used at its limit, also in the gyro-aided fallback: config2 near rest with a 0.03 rad/s
/// gyro reading 1e100 writes wz = 0.03, not the raw reading. A gyro reading beyond the
/// body-rate range of 1e4 rad/s that no `--gyro-range` explains is an input error naming its
/// line and column, fused and gyro-aided alike (as `compensate` refuses it).
#[test]
fn saturated_and_absurd_gyro_readings_in_the_fused_path() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let config2 = leverarm::array::config2(0.05).unwrap();
    write(
        d,
        "sat.csv",
        &near_rest_csv(&config2, ["0.01", "-0.02", "1e100"]),
    );
    let out = ok(&leverarm(
        d,
        &[
            "solve",
            "--preset",
            "config2",
            "--arm",
            "0.05",
            "--mode",
            "fused",
            "--gyro-noise",
            "0.01",
            "--gyro-range",
            "0.03",
            "--input",
            "sat.csv",
        ],
    ));
    let rows = parse(&out, &FUSED_HEADER);
    assert_eq!(rows[1].numbers[3], 0.03, "{out}");
    assert_eq!(rows[1].converged, "false");
    assert!(rows[1].numbers.iter().all(|v| v.abs() < 100.0), "{out}");

    let tet = tetrahedron(0.1).unwrap();
    for (cell, column) in [(["1e308", "0", "0"], "wx"), (["0", "-2e4", "0"], "wy")] {
        write(d, "abs.csv", &near_rest_csv(&tet, cell));
        for mode in [
            &["--mode", "fused", "--gyro-noise", "0.01"][..],
            &["--mode", "gyro-aided"][..],
        ] {
            let mut args = tet_args(mode);
            args.extend(["--input", "abs.csv", "--output", "out.csv"]);
            let o = leverarm(d, &args);
            let col = format!("column `{column}`");
            input_error(&o, &["abs.csv", "line 3", &col, "--gyro-range"]);
        }
        // a gyro range explains it: the channel is saturated and used at its limit
        let mut args = tet_args(&["--mode", "fused", "--gyro-noise", "0.01"]);
        args.extend(["--gyro-range", "10", "--input", "abs.csv"]);
        ok(&leverarm(d, &args));
    }
    assert_eq!(files(d), ["abs.csv", "sat.csv"]);
}

fn budget(args: &[&str]) -> serde_json::Value {
    let dir = tempfile::tempdir().unwrap();
    let mut v = vec!["budget", "--preset", "tetrahedron", "--arm", "0.1"];
    v.extend_from_slice(args);
    serde_json::from_str(&ok(&leverarm(dir.path(), &v))).unwrap()
}

fn vec3(v: &serde_json::Value) -> [f64; 3] {
    let a = v.as_array().unwrap();
    [0, 1, 2].map(|i| a[i].as_f64().unwrap())
}

#[test]
fn fused_budget_reports_the_bound_and_the_gain_over_gyro_aided() {
    let common = ["--mode", "fused", "--accel-noise", "0.01", "--gyro-noise"];
    // at 20 rad/s a 10 cm tetrahedron of 0.01 m/s² sensors knows ω better than the gyro
    let fast = budget(&[&common[..], &["0.01", "--omega=0,0,20"]].concat());
    assert_eq!(fast["mode"], "fused");
    let f = &fast["fused"];
    assert_eq!(f["rate_identifiable"], true);
    assert_eq!(f["gyros"], 1);
    let crb = vec3(&f["crb_omega_std"]);
    let gain = vec3(&f["gain_omega"]);
    let aided = vec3(&f["gyro_aided_omega_std"]);
    for j in 0..3 {
        assert!((aided[j] - 0.01).abs() < 1e-12, "the gyro's own std");
        assert!(crb[j] < 0.005, "{crb:?}");
        assert!((gain[j] - aided[j] / crb[j]).abs() < 1e-9 * gain[j]);
    }
    // ω̇ and f gain nothing here (the tetrahedron separates them from ω), and never lose
    for key in ["gain_wdot", "gain_force"] {
        for g in vec3(&f[key]) {
            assert!(g >= 1.0 - 1e-9, "{key} {g}");
        }
    }
    // at rest the centripetal terms vanish: the bound is the gyro's, no gain in ω
    let rest = budget(&[&common[..], &["0.01"]].concat());
    for g in vec3(&rest["fused"]["gain_omega"]) {
        assert!((g - 1.0).abs() < 1e-9, "{g}");
    }
    assert!(rest["fused"]["array_only_omega_std"].is_null());
    // without a gyro at rest ω is not determined: an answer, not an error
    let blind = budget(&["--mode", "fused", "--without-gyro"]);
    assert_eq!(blind["fused"]["rate_identifiable"], false);
    assert!(blind["fused"]["crb_omega_std"].is_null());
    assert_eq!(blind["fused"]["gyros"], 0);
    // a saturated channel drops out: the z bound is the array's alone
    let clipped = budget(
        &[
            &common[..],
            &["0.01", "--gyro-range", "10", "--omega=0,0,20"],
        ]
        .concat(),
    );
    let c = &clipped["fused"];
    assert_eq!(
        c["channels_in_range"][0],
        serde_json::json!([true, true, false])
    );
    let z = vec3(&c["crb_omega_std"])[2];
    let array_z = vec3(&c["array_only_omega_std"])[2];
    assert!((z - array_z).abs() < 1e-9 * z, "{z} vs {array_z}");
    // the gain is documented as ≥ 1; with a channel saturated the gyro-aided figure is for
    // a gyro that reads true where the real one clips, so there is no gain to state
    for key in ["gain_omega", "gain_wdot", "gain_force"] {
        assert!(c[key].is_null(), "{key}: {}", c[key]);
    }
    assert!(!c["gyro_aided_omega_std"].is_null());
    let slow = budget(
        &[
            &common[..],
            &["0.01", "--gyro-range", "0.03", "--omega=0.01,0.02,0.05"],
        ]
        .concat(),
    );
    assert!(slow["fused"]["gain_omega"].is_null(), "{}", slow["fused"]);
    // every channel in range: the gain is at least 1 wherever it is stated
    for omega in ["--omega=0,0,5", "--omega=3,-2,1", "--omega=0.01,0.02,0.05"] {
        let b = budget(&[&common[..], &["0.01", "--gyro-range", "30", omega]].concat());
        for key in ["gain_omega", "gain_wdot", "gain_force"] {
            for g in vec3(&b["fused"][key]) {
                assert!(g >= 1.0 - 1e-9, "{omega} {key} {g}");
            }
        }
    }
    // other modes print no `fused` key
    let plain = budget(&["--mode", "gyro-aided"]);
    assert!(plain.get("fused").is_none());
}
