//! `leverarm place`: the sensor placement end to end — the layout file it writes is read by
//! the other commands, the picture, determinism, failures, candidates, fixed sensors, the
//! time limit and Ctrl-C, and the one-line errors of bad options.

use leverarm::array::{AccelArray, config1};
use std::process::{Command, Stdio};

mod common;
use common::data::layout_file;
use common::{files, input_error, leverarm, ok, stderr, write};

fn json(text: &str) -> serde_json::Value {
    serde_json::from_str(text).unwrap()
}

#[test]
fn six_sensors_in_a_ball_reach_the_bound_and_every_command_reads_the_layout() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let summary = json(&ok(&leverarm(
        d,
        &[
            "place",
            "--sensors",
            "6",
            "--envelope",
            "ball:0.05",
            "--output",
            "six.json",
            "--svg",
            "six.svg",
        ],
    )));
    assert_eq!(summary["sensors"], 6);
    assert_eq!(summary["mode"], "gyro-free");
    assert_eq!(summary["stop"], "completed");
    let ratio = summary["ratio"].as_f64().unwrap();
    assert!((ratio - 1.0).abs() < 1e-6, "ratio {ratio}");
    // the bound 9σ²/(N R²) at the default σ = 1e-4 g
    let sigma = 9.80665e-4_f64;
    let bound = 9.0 * sigma * sigma / (6.0 * 0.05 * 0.05);
    let b = summary["bound"].as_f64().unwrap();
    assert!((b - bound).abs() < 1e-12 * bound, "{b} vs {bound}");
    assert_eq!(files(d), ["six.json", "six.svg"]);

    // the budget of the written layout is the placement's covariance
    let layout = layout_file(&d.join("six.json"));
    assert_eq!(layout.len(), 6);
    for s in layout.sensors() {
        assert!(s.position().norm() <= 0.05 * (1.0 + 1e-9));
        assert!(s.noise_std().is_none(), "the added sensors carry no noise");
    }
    let budget = json(&ok(&leverarm(d, &["budget", "--layout", "six.json"])));
    for (r, (got, want)) in budget["wdot_covariance"]
        .as_array()
        .unwrap()
        .iter()
        .zip(summary["wdot_covariance"].as_array().unwrap())
        .enumerate()
    {
        for c in 0..3 {
            let (g, w) = (got[c].as_f64().unwrap(), want[c].as_f64().unwrap());
            assert!((g - w).abs() <= 1e-9 * bound, "({r}, {c}): {g} vs {w}");
        }
    }
    // at least as good as the paper's configuration 1 at the same radius
    let c1 = json(&ok(&leverarm(
        d,
        &["budget", "--preset", "config1", "--arm", "0.05"],
    )));
    let c1_trace: f64 = (0..3)
        .map(|i| c1["wdot_std"][i].as_f64().unwrap().powi(2))
        .sum();
    let trace = summary["trace"].as_f64().unwrap();
    assert!(trace <= c1_trace * (1.0 + 1e-9), "{trace} vs {c1_trace}");

    // the picture: three views, every sensor named in each
    let svg = std::fs::read_to_string(d.join("six.svg")).unwrap();
    assert!(svg.starts_with("<svg"));
    for title in [
        "top: x right, y up",
        "front: x right, z up",
        "side: y right, z up",
    ] {
        assert!(svg.contains(title), "{title}");
    }
    for i in 1..=6 {
        let name = format!("a{i}");
        let named = svg.lines().filter(|l| l.trim() == name).count();
        assert_eq!(named, 3, "{name}");
    }
}

#[test]
fn the_same_seed_gives_the_same_layout() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let run = |out: &str, seed: &str| {
        ok(&leverarm(
            d,
            &[
                "place",
                "--sensors",
                "9",
                "--envelope",
                "box:0.05,0.04,0.03",
                "--mode",
                "gyro-aided",
                "--criterion",
                "d",
                "--seed",
                seed,
                "--starts",
                "3",
                "--output",
                out,
            ],
        ))
    };
    let s1 = json(&run("a.json", "7"));
    let s2 = json(&run("b.json", "7"));
    assert_eq!(s1, s2);
    assert_eq!(
        std::fs::read(d.join("a.json")).unwrap(),
        std::fs::read(d.join("b.json")).unwrap()
    );
    assert_eq!(s1["criterion"], "d");
    assert!(s1["ratio"].as_f64().unwrap() >= 1.0 - 1e-9);
}

#[test]
fn tolerating_a_failure_reports_its_price() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let s = json(&ok(&leverarm(
        d,
        &[
            "place",
            "--sensors",
            "8",
            "--envelope",
            "board:0.05,0.04",
            "--mode",
            "gyro-aided",
            "--tolerate-failures",
            "1",
            "--output",
            "l.json",
        ],
    )));
    let f = &s["failures"];
    assert_eq!(f["tolerated"], 1);
    assert_eq!(f["cases"], 8);
    let worst = f["worst_removed"][0].as_str().unwrap();
    assert!(worst.starts_with('a'), "{worst}");
    let price = f["price"].as_f64().unwrap();
    assert!(price >= 1.0, "{price}");
    assert_eq!(s["criterion_value"], f["worst_criterion"]);
    // every sensor of the layout lies on the board
    for sensor in layout_file(&d.join("l.json")).sensors() {
        assert!(sensor.position().z.abs() < 1e-12);
    }
}

#[test]
fn candidates_and_fixed_sensors() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write(d, "cand.json", &common::data::cube_candidates_json());
    let candidates = layout_file(&d.join("cand.json"));
    ok(&leverarm(
        d,
        &[
            "place",
            "--sensors",
            "6",
            "--mode",
            "gyro-aided",
            "--envelope",
            "candidates:cand.json",
            "--output",
            "pick.json",
        ],
    ));
    let pick = layout_file(&d.join("pick.json"));
    assert_eq!(pick.len(), 6);
    for s in pick.sensors() {
        assert!(
            candidates
                .sensors()
                .iter()
                .any(|c| (c.position() - s.position()).norm() < 1e-12
                    && (c.axis().into_inner() - s.axis().into_inner()).norm() < 1e-12),
            "{s:?} is not a candidate"
        );
    }

    // three sensors are already on the board; three more are added around them
    write(
        d,
        "fixed.json",
        r#"{"accelerometers": [
            {"position": [0.02, 0, 0], "axis": [0, 1, 0]},
            {"position": [0, 0.02, 0], "axis": [0, 0, 1]},
            {"position": [0, 0, 0.02], "axis": [1, 0, 0]}]}"#,
    );
    let s = json(&ok(&leverarm(
        d,
        &[
            "place",
            "--fixed",
            "fixed.json",
            "--sensors",
            "6",
            "--envelope",
            "ball:0.05",
            "--output",
            "more.json",
        ],
    )));
    assert_eq!(s["sensors"], 9);
    assert_eq!(s["fixed"], 3);
    let more = layout_file(&d.join("more.json"));
    let fixed = layout_file(&d.join("fixed.json"));
    assert_eq!(&more.sensors()[..3], fixed.sensors());
}

#[test]
fn bad_options_get_one_line_errors_and_leave_no_file() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write(
        d,
        "in.json",
        &serde_json::to_string(&config1(0.05).unwrap()).unwrap(),
    );
    // (the last case writes out.json first: it is the candidates file there)
    let cases: [(&[&str], &[&str]); 17] = [
        (
            &["--sensors", "5", "--envelope", "ball:0.05"],
            &["--sensors", "6"],
        ),
        (
            &["--sensors", "6", "--envelope", "board:0.05,0.05"],
            &["--envelope", "one plane"],
        ),
        (
            &["--sensors", "6", "--envelope", "box:0.05,0.05"],
            &["--envelope", "found 2"],
        ),
        (
            &["--sensors", "6", "--envelope", "box:0.05,0,0.05"],
            &["--envelope", "must be in"],
        ),
        (
            &["--sensors", "6", "--envelope", "sphere:1"],
            &["--envelope", "sphere"],
        ),
        (
            &["--sensors", "6", "--envelope", "ball:nan"],
            &["--envelope", "not finite"],
        ),
        (
            &["--sensors", "6", "--envelope", "candidates:missing.json"],
            &["missing.json"],
        ),
        (
            &["--sensors", "7", "--envelope", "ball:1", "--axes", "triads"],
            &["--sensors", "multiple of 3"],
        ),
        (
            &[
                "--sensors",
                "6",
                "--envelope",
                "ball:1",
                "--tolerate-failures",
                "1",
            ],
            &["--tolerate-failures"],
        ),
        (
            &["--sensors", "6", "--envelope", "ball:1", "--mode", "fused"],
            &["--omega", "give --omega"],
        ),
        (
            &[
                "--sensors",
                "6",
                "--envelope",
                "ball:1",
                "--mode",
                "fused",
                "--omega",
                "1,2,3",
            ],
            &["--gyro-noise", "white-noise std"],
        ),
        (
            &[
                "--sensors",
                "6",
                "--envelope",
                "ball:1",
                "--mode",
                "fused",
                "--omega",
                "1,2,3",
                "--without-gyro",
            ],
            // not an option of the placement (no design is made without a gyro)
            &["--without-gyro", "unexpected argument"],
        ),
        (
            &["--sensors", "6", "--envelope", "ball:1", "--omega", "1,2,3"],
            &["--omega", "only applies to --mode fused"],
        ),
        (
            &[
                "--sensors",
                "6",
                "--envelope",
                "ball:1",
                "--gyro-noise",
                "0.01",
            ],
            &["--gyro-noise", "only applies to --mode fused"],
        ),
        (
            &["--sensors", "6", "--envelope", "ball:1", "--max-time", "-1"],
            &["--max-time"],
        ),
        (
            &[
                "--sensors",
                "6",
                "--envelope",
                "ball:1",
                "--svg",
                "out.json",
            ],
            &["--svg", "same file as --output"],
        ),
        (
            &["--sensors", "6", "--envelope", "candidates:out.json"],
            &["--output", "same file as --envelope"],
        ),
    ];
    for (extra, needles) in cases {
        if extra.contains(&"candidates:out.json") {
            write(
                d,
                "out.json",
                &serde_json::to_string(&config1(0.05).unwrap()).unwrap(),
            );
        }
        let mut args = vec!["place"];
        args.extend_from_slice(extra);
        args.extend(["--output", "out.json"]);
        input_error(&leverarm(d, &args), needles);
        let mut expected = vec!["in.json".to_owned()];
        if extra.contains(&"candidates:out.json") {
            expected.push("out.json".to_owned());
        }
        assert_eq!(files(d), expected, "{extra:?}");
        if extra.contains(&"candidates:out.json") {
            std::fs::remove_file(d.join("out.json")).unwrap();
        }
    }
    // --output that is the fixed layout
    input_error(
        &leverarm(
            d,
            &[
                "place",
                "--fixed",
                "in.json",
                "--sensors",
                "3",
                "--envelope",
                "ball:0.1",
                "--output",
                "in.json",
            ],
        ),
        &["--output", "--fixed"],
    );
    assert_eq!(files(d), ["in.json"]);
}

/// A search of many cheap starts: far longer than the tests wait, feasible from the first.
const LONG: [&str; 8] = [
    "place",
    "--sensors",
    "6",
    "--envelope",
    "ball:0.05",
    "--starts",
    "100000",
    "--output",
];

/// `--mode fused` at 20 rad/s: six sensors in a cube designed for the fused estimator come
/// within 1.2 of the bound, where the gyro-aided optimum, evaluated by `budget --mode fused` at
/// the same rate and gyro, is far worse; the summary's ω std is the budget's.
#[test]
fn a_fused_design_beats_the_gyro_aided_optimum_at_high_rate() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // 20 rad/s along (1, 2, 3)/√14
    let w = nalgebra::Vector3::new(1.0, 2.0, 3.0).normalize() * 20.0;
    let omega = format!("--omega={},{},{}", w.x, w.y, w.z);
    let common = ["--sensors", "6", "--envelope", "box:0.05,0.05,0.05"];
    let noise = ["--accel-noise", "1e-3"];
    let fused = json(&ok(&leverarm(
        d,
        &[
            &["place"][..],
            &common,
            &noise,
            &["--mode", "fused", &omega, "--gyro-noise", "0.01"],
            &["--output", "fused.json"],
        ]
        .concat(),
    )));
    assert_eq!(fused["mode"], "fused");
    let ratio = fused["ratio"].as_f64().unwrap();
    assert!((1.0..1.2).contains(&ratio), "fused ratio {ratio}");
    // through the command's alias, `design`
    ok(&leverarm(
        d,
        &[
            &["design"][..],
            &common,
            &noise,
            &["--mode", "gyro-aided", "--output", "aided.json"],
        ]
        .concat(),
    ));
    let trace_of = |layout: &str| {
        let b = json(&ok(&leverarm(
            d,
            &[
                "budget",
                "--layout",
                layout,
                "--mode",
                "fused",
                &omega,
                "--gyro-noise",
                "0.01",
                "--accel-noise",
                "1e-3",
            ],
        )));
        let f = &b["fused"];
        let t: f64 = (0..3)
            .map(|i| f["crb_wdot_std"][i].as_f64().unwrap().powi(2))
            .sum();
        (t, f["crb_omega_std"].clone())
    };
    let (t_fused, omega_std) = trace_of("fused.json");
    let (t_aided, _) = trace_of("aided.json");
    let own = fused["trace"].as_f64().unwrap();
    assert!((t_fused - own).abs() < 1e-9 * own, "{t_fused} vs {own}");
    assert!(t_aided > 10.0 * t_fused, "{t_aided} vs {t_fused}");
    for i in 0..3 {
        let (a, b) = (
            fused["omega_std"][i].as_f64().unwrap(),
            omega_std[i].as_f64().unwrap(),
        );
        assert!((a - b).abs() < 1e-9 * b, "{a} vs {b}");
    }
}

#[test]
fn the_time_limit_writes_the_best_layout_so_far() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let mut args = LONG.to_vec();
    args.extend(["l.json", "--max-time", "0.5"]);
    let o = leverarm(d, &args);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let s = json(&String::from_utf8(o.stdout.clone()).unwrap());
    assert_eq!(s["stop"], "time-limit");
    assert!(s["starts_run"].as_u64().unwrap() < 100_000);
    assert!(stderr(&o).contains("time limit"), "{}", stderr(&o));
    assert_eq!(layout_file(&d.join("l.json")).len(), 6);
    assert_eq!(files(d), ["l.json"]);
}

#[cfg(unix)]
#[test]
fn ctrl_c_writes_the_best_layout_so_far() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let mut args = LONG.to_vec();
    args.extend(["l.json", "--svg", "l.svg"]);
    let child = Command::new(env!("CARGO_BIN_EXE_leverarm"))
        .args(&args)
        .current_dir(d)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(1500));
    let killed = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let s = json(&String::from_utf8(o.stdout.clone()).unwrap());
    assert_eq!(s["stop"], "cancelled");
    assert!(stderr(&o).contains("Ctrl-C"), "{}", stderr(&o));
    assert_eq!(layout_file(&d.join("l.json")).len(), 6);
    assert_eq!(files(d), ["l.json", "l.svg"]);
}

/// Triads stand at one point each, so two always lie on a line and three in a plane: such
/// problems are refused up front naming `--axes` (exit 2, nothing written), as a single board
/// is, instead of a search that cannot succeed and a suggestion of more `--starts`. Four
/// triads gyro-free, and three gyro-aided, are placed.
#[test]
fn triads_that_can_only_be_coplanar_are_refused_up_front() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let base = [
        "place",
        "--envelope",
        "box:0.05,0.05,0.05",
        "--axes",
        "triads",
        "--starts",
        "2",
    ];
    for (sensors, mode, needle) in [
        ("9", "gyro-free", "one plane"),
        ("6", "gyro-free", "one line"),
        ("6", "gyro-aided", "one line"),
    ] {
        let mut args = base.to_vec();
        args.extend(["--sensors", sensors, "--mode", mode, "--output", "o.json"]);
        input_error(&leverarm(d, &args), &["--axes", needle]);
        assert!(files(d).is_empty());
    }
    for (sensors, mode) in [("12", "gyro-free"), ("9", "gyro-aided")] {
        let mut args = base.to_vec();
        args.extend(["--sensors", sensors, "--mode", mode, "--output", "o.json"]);
        let s = json(&ok(&leverarm(d, &args)));
        assert_eq!(s["sensors"].as_u64(), Some(sensors.parse().unwrap()));
    }
}
