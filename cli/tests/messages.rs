//! Every message names the real culprit in one bounded line: the option actually given and
//! its range, physically absurd values refused at the edge, echoed input capped, no `null`
//! for an out-of-range budget value, no non-finite number written.

use std::path::Path;

mod common;
use common::{files, input_error, leverarm, write};

fn comp_csv() -> String {
    let mut s = String::from("t,wx,wy,wz,fx,fy,fz\n");
    for k in 0..10 {
        s += &format!("{},0.1,0,0,0,0,9.8\n", k as f64 * 5.0);
    }
    s
}

#[test]
fn compensate_rate_errors_name_the_rate_and_a_finite_range() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write(d, "in.csv", &comp_csv());
    // the default longest period (200 s) is too short for 0.01 Hz (4/rate = 400 s): the
    // user gave --rate
    let o = leverarm(
        d,
        &[
            "compensate",
            "--lever-arm=1,0,0",
            "--rate",
            "0.01",
            "--input",
            "in.csv",
        ],
    );
    input_error(&o, &["--rate"]);
    let err = common::stderr(&o);
    assert!(!err.starts_with("error: --max-period"), "{err}");
    // an absurd rate: a finite range, no `inf`
    for rate in ["1e-308", "1e300"] {
        let o = leverarm(
            d,
            &[
                "compensate",
                "--lever-arm=1,0,0",
                "--rate",
                rate,
                "--input",
                "in.csv",
            ],
        );
        input_error(&o, &["--rate"]);
        let err = common::stderr(&o);
        assert!(!err.contains("inf"), "{err}");
    }
    // a longest period given and too short names itself
    let o = leverarm(
        d,
        &[
            "compensate",
            "--lever-arm=1,0,0",
            "--rate",
            "0.2",
            "--max-period",
            "1",
            "--input",
            "in.csv",
        ],
    );
    input_error(&o, &["--max-period", "20"]);
}

#[test]
fn absurd_values_are_refused_at_the_edge_with_a_physical_range() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let cases: [(&[&str], &[&str]); 6] = [
        (
            &["budget", "--preset", "config1", "--arm", "1e200"],
            &["--arm", "m"],
        ),
        (
            &["budget", "--preset", "config1", "--arm", "1e-300"],
            &["--arm"],
        ),
        (
            &[
                "budget",
                "--preset",
                "config1",
                "--arm",
                "0.05",
                "--accel-noise",
                "1e170",
            ],
            &["--accel-noise"],
        ),
        (
            &[
                "budget",
                "--preset",
                "config1",
                "--arm",
                "0.05",
                "--lever-arm=1e200,0,0",
            ],
            &["--lever-arm"],
        ),
        (
            &[
                "budget",
                "--preset",
                "config2",
                "--arm",
                "0.05",
                "--mode",
                "gyro-aided",
                "--omega=1e200,0,0",
            ],
            &["--omega"],
        ),
        (
            &[
                "simulate",
                "--scenario",
                "vibration",
                "--freq",
                "1",
                "--amplitude",
                "1e300",
                "--duration",
                "1",
                "--rate",
                "10",
                "--seed",
                "1",
                "--preset",
                "config1",
                "--arm",
                "0.05",
                "--output",
                "s.csv",
            ],
            &["--amplitude"],
        ),
    ];
    for (args, needles) in cases {
        let o = leverarm(d, args);
        input_error(&o, needles);
        let err = common::stderr(&o);
        assert!(!err.contains("did not converge"), "{err}");
    }
    // positions and noise in a layout file name the file and the sensor
    for (json, needle) in [
        (
            r#"{"accelerometers":[{"position":[1e200,0,0],"axis":[1,0,0]},{"position":[0,1,0],"axis":[0,1,0]}]}"#,
            "position",
        ),
        (
            r#"{"accelerometers":[{"position":[1,0,0],"axis":[1,0,0],"noise_std":1e170},{"position":[0,1,0],"axis":[0,1,0]}]}"#,
            "noise",
        ),
    ] {
        write(d, "l.json", json);
        let o = leverarm(d, &["budget", "--layout", "l.json"]);
        input_error(&o, &["l.json", "sensor a1", needle]);
    }
    assert_eq!(files(d), ["l.json"]);
}

#[test]
fn messages_never_echo_unbounded_input() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // a 2 MB cell
    let big = "9".repeat(1000) + &"x".repeat(2_000_000);
    write(
        d,
        "in.csv",
        &format!("a1,a2,a3,a4,a5,a6\n1,2,3,4,5,{big}\n"),
    );
    let o = leverarm(
        d,
        &[
            "solve", "--preset", "config1", "--arm", "0.05", "--input", "in.csv",
        ],
    );
    input_error(&o, &["line 2", "column `a6`"]);
    assert!(o.stderr.len() < 600, "{} bytes", o.stderr.len());
    // a 100 000-column header without the needed columns
    let header: Vec<String> = (0..100_000).map(|i| format!("c{i}")).collect();
    write(d, "in.csv", &(header.join(",") + "\n"));
    let o = leverarm(
        d,
        &[
            "solve", "--preset", "config1", "--arm", "0.05", "--input", "in.csv",
        ],
    );
    input_error(&o, &["line 1", "missing columns a1"]);
    assert!(o.stderr.len() < 600, "{} bytes", o.stderr.len());
    // a long option value
    let long = "7".repeat(100_000);
    let o = leverarm(d, &["budget", "--preset", "config1", "--arm", &long]);
    input_error(&o, &["--arm"]);
    assert!(o.stderr.len() < 600, "{} bytes", o.stderr.len());
    // a long unknown key in a layout file
    write(
        d,
        "l.json",
        &format!(
            r#"{{"accelerometers":[{{"position":[0,0,0],"axis":[1,0,0],"{}":1}}]}}"#,
            "k".repeat(100_000)
        ),
    );
    let o = leverarm(d, &["budget", "--layout", "l.json"]);
    input_error(&o, &["l.json"]);
    assert!(o.stderr.len() < 600, "{} bytes", o.stderr.len());
}

#[test]
fn budget_values_out_of_range_are_errors_not_null() {
    let dir = tempfile::tempdir().unwrap();
    let o = leverarm(
        dir.path(),
        &[
            "budget",
            "--preset",
            "config1",
            "--arm",
            "0.05",
            "--dt",
            "1e-300",
            "--gyro-noise",
            "1",
        ],
    );
    input_error(&o, &["--dt"]);
    // not identifiable: still no null for the baseline
    let o = leverarm(
        dir.path(),
        &[
            "budget",
            "--preset",
            "config2",
            "--arm",
            "0.05",
            "--dt",
            "1e-300",
            "--gyro-noise",
            "1",
        ],
    );
    input_error(&o, &["--dt"]);
}

#[test]
fn simulate_never_writes_a_non_finite_number() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for (opt, val) in [
        ("--amplitude", "1e300"),
        ("--freq", "1e300"),
        ("--gyro-error", "1e300,0,0"),
        ("--lever-arm", "1e300,0,0"),
        ("--accel-bias", "1e300"),
    ] {
        let mut args = vec![
            "simulate",
            "--scenario",
            "vibration",
            "--duration",
            "1",
            "--rate",
            "10",
            "--seed",
            "1",
            "--preset",
            "config1",
            "--arm",
            "0.05",
            "--output",
            "s.csv",
        ];
        let assigned = format!("{opt}={val}");
        if opt != "--freq" {
            args.extend(["--freq", "1"]);
        }
        args.push(&assigned);
        let o = leverarm(d, &args);
        input_error(&o, &[opt]);
        assert!(!Path::new(&d.join("s.csv")).exists(), "{opt}");
    }
}

/// Messages blame only what the user gave, name limits by their value and print values
/// readably; and a UTF-8 byte-order mark is accepted in every input format alike.
#[test]
fn messages_blame_what_was_given_and_every_format_takes_a_bom() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // one candidate for six sensors: the candidates are at fault, not --axes (never given)
    write(
        d,
        "one.json",
        r#"{"accelerometers": [{"position": [0.01, 0, 0], "axis": [1, 0, 0]}]}"#,
    );
    let o = leverarm(
        d,
        &[
            "place",
            "--sensors",
            "6",
            "--envelope",
            "candidates:one.json",
            "--output",
            "o.json",
        ],
    );
    input_error(&o, &["--envelope"]);
    assert!(
        !common::stderr(&o).contains("--axes"),
        "{}",
        common::stderr(&o)
    );
    // a limit is named by its value
    let o = leverarm(
        d,
        &[
            "place",
            "--sensors",
            "30",
            "--envelope",
            "ball:0.05",
            "--tolerate-failures",
            "4",
            "--output",
            "o.json",
        ],
    );
    input_error(&o, &["--tolerate-failures", "5000"]);
    assert!(
        !common::stderr(&o).contains("MAX_"),
        "{}",
        common::stderr(&o)
    );
    // a tiny value is printed as a number, not three hundred zeros
    write(
        d,
        "tiny.json",
        r#"{"accelerometers": [{"position": [0.01, 0, 0], "axis": [1e-300, 0, 0]}]}"#,
    );
    let o = leverarm(d, &["layout", "--layout", "tiny.json"]);
    input_error(&o, &["tiny.json", "sensor a1", "got 1e-300"]);
    assert!(
        !common::stderr(&o).contains("0.0000"),
        "{}",
        common::stderr(&o)
    );
    // a byte-order mark: JSON, TOML and CSV alike
    let plain = r#"{"accelerometers": [{"position": [0.05, 0, 0], "axis": [0, 1, 0]}]}"#;
    write(d, "plain.json", plain);
    write(d, "bom.json", &format!("\u{feff}{plain}"));
    write(
        d,
        "bom.toml",
        "\u{feff}[[accelerometers]]\nposition = [0.05, 0, 0]\naxis = [0, 1, 0]\n",
    );
    let expect = common::ok(&leverarm(d, &["layout", "--layout", "plain.json"]));
    for f in ["bom.json", "bom.toml"] {
        assert_eq!(
            common::ok(&leverarm(d, &["layout", "--layout", f])),
            expect,
            "{f}"
        );
    }
    write(d, "bom.csv", "\u{feff}t,a1,a2,a3,a4,a5,a6\n0,1,2,3,4,5,6\n");
    common::ok(&leverarm(
        d,
        &[
            "solve", "--preset", "config1", "--arm", "0.05", "--input", "bom.csv",
        ],
    ));
}
