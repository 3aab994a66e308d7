//! Bad input end to end: exit 2, one line naming the field, no output file (layout files,
//! CSVs, option values), and a failed solve leaves an existing output untouched.

mod common;

use leverarm::array::{config1, config2};

use common::data::*;
use common::{files, input_error, leverarm, ok, parse_csv, write};

// ------------------------------------------------------------------------------------------
// bad input: exit 2, one line naming the field, no output file
// ------------------------------------------------------------------------------------------

/// Run a failing solve in a fresh directory holding `files_in` and check that it reports
/// `needles` and leaves no output (nor temporary) file.
fn solve_fails(files_in: &[(&str, &str)], args: &[&str], needles: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    for (name, text) in files_in {
        write(dir.path(), name, text);
    }
    let o = leverarm(
        dir.path(),
        &[&["solve"][..], args, &["--output", "out.csv"]].concat(),
    );
    input_error(&o, needles);
    let mut expect: Vec<String> = files_in.iter().map(|(n, _)| n.to_string()).collect();
    expect.sort();
    assert_eq!(files(dir.path()), expect, "no output file left");
}

fn good_csv() -> String {
    readings_csv(&config1(0.05).unwrap(), None)
}

const PRESET: [&str; 4] = ["--preset", "config1", "--arm", "0.05"];

#[test]
fn bad_layout_files() {
    let csv = good_csv();
    let input = ["--input", "in.csv"];
    // missing file
    solve_fails(
        &[("in.csv", &csv)],
        &["--layout", "missing.json", "--input", "in.csv"],
        &["missing.json", "cannot read"],
    );
    // malformed JSON: line and column
    solve_fails(
        &[
            ("in.csv", &csv),
            (
                "bad.json",
                "{\"accelerometers\": [\n  {\"position\": [0, 0, 0], \"axis\": [1, 0 0]}]}",
            ),
        ],
        &[&["--layout", "bad.json"][..], &input].concat(),
        &["bad.json", "line 2, column"],
    );
    // malformed TOML: line and column
    solve_fails(
        &[
            ("in.csv", &csv),
            (
                "bad.toml",
                "[[accelerometers]]\nposition = [0, 0, 0]\naxis = [1, 0, =]\n",
            ),
        ],
        &[&["--layout", "bad.toml"][..], &input].concat(),
        &["bad.toml", "line 3, column"],
    );
    // a zero sensing axis names the sensor
    solve_fails(
        &[
            ("in.csv", &csv),
            (
                "zero.json",
                r#"{"accelerometers":[{"position":[0,0,0],"axis":[1,0,0]},{"position":[1,0,0],"axis":[0,0,0]}]}"#,
            ),
        ],
        &[&["--layout", "zero.json"][..], &input].concat(),
        &[
            "zero.json",
            "sensor a2",
            "axis must have a length of at least 1e-9",
        ],
    );
    // an unknown field (deny_unknown_fields) is named
    solve_fails(
        &[
            ("in.csv", &csv),
            (
                "gain.toml",
                "[[accelerometers]]\nposition = [0, 0, 0]\naxis = [1, 0, 0]\ngain = 2\n",
            ),
        ],
        &[&["--layout", "gain.toml"][..], &input].concat(),
        &["gain.toml", "gain"],
    );
}

#[test]
fn bad_csv_inputs() {
    let layout = config1(0.05).unwrap();
    let args = [&PRESET[..], &["--input", "in.csv"]].concat();
    // missing input file
    solve_fails(&[], &args, &["in.csv", "cannot read"]);
    // missing column a3 (renamed in the header)
    let csv = good_csv().replacen("a3", "a9", 1);
    solve_fails(&[("in.csv", &csv)], &args, &["in.csv", "missing column a3"]);
    // gyro-aided needs wz
    let csv = readings_csv(&config2(0.05).unwrap(), None).replacen("wz", "w_z", 1);
    solve_fails(
        &[("in.csv", &csv)],
        &[
            "--preset",
            "config2",
            "--arm",
            "0.05",
            "--mode",
            "gyro-aided",
            "--input",
            "in.csv",
        ],
        &["missing column wz"],
    );
    // a line with a field too few, late in the file (earlier rows were already solved)
    let mut lines: Vec<String> = good_csv().lines().map(str::to_owned).collect();
    let cut = lines[40].rfind(',').unwrap();
    lines[40].truncate(cut);
    let csv = lines.join("\n") + "\n";
    solve_fails(
        &[("in.csv", &csv)],
        &args,
        &["in.csv", "line 41", "expected 11 fields", "found 10"],
    );
    // unparsable value at line/column
    let csv = readings_csv(&layout, Some((30, "a2", "1.2.3")));
    solve_fails(
        &[("in.csv", &csv)],
        &args,
        &["in.csv", "line 30", "column `a2`", "1.2.3"],
    );
    // NaN and infinity are errors
    for bad in ["NaN", "inf", "-1e400"] {
        let csv = readings_csv(&layout, Some((55, "a5", bad)));
        solve_fails(
            &[("in.csv", &csv)],
            &args,
            &["line 55", "column `a5`", "not finite"],
        );
    }
    // empty cell
    let csv = readings_csv(&layout, Some((3, "a1", "")));
    solve_fails(
        &[("in.csv", &csv)],
        &args,
        &["line 3", "column `a1`", "empty"],
    );
    // empty file
    solve_fails(&[("in.csv", "")], &args, &["in.csv", "header"]);
    // `t` is checked when present, ignored columns are not
    let csv = readings_csv(&layout, Some((7, "t", "soon")));
    solve_fails(&[("in.csv", &csv)], &args, &["line 7", "column `t`"]);
}

#[test]
fn ignored_columns_may_hold_anything_and_trailing_newline_is_fine() {
    let dir = tempfile::tempdir().unwrap();
    // wx is not read gyro-free, `note` never: junk there does not matter
    let csv = readings_csv(&config1(0.05).unwrap(), Some((9, "wx", "junk")));
    write(dir.path(), "in.csv", &(csv + "\n"));
    let out = ok(&leverarm(
        dir.path(),
        &[&["solve"][..], &PRESET, &["--input", "in.csv"]].concat(),
    ));
    assert_eq!(parse_csv(&out).1.len(), ROWS);
}

#[test]
fn failed_solve_leaves_an_existing_output_untouched() {
    let dir = tempfile::tempdir().unwrap();
    let csv = readings_csv(&config1(0.05).unwrap(), Some((50, "a6", "oops")));
    write(dir.path(), "in.csv", &csv);
    write(dir.path(), "out.csv", "previous\n");
    let o = leverarm(
        dir.path(),
        &[
            &["solve"][..],
            &PRESET,
            &["--input", "in.csv", "--output", "out.csv"],
        ]
        .concat(),
    );
    input_error(&o, &["line 50", "column `a6`"]);
    assert_eq!(
        std::fs::read_to_string(dir.path().join("out.csv")).unwrap(),
        "previous\n"
    );
    assert_eq!(files(dir.path()), ["in.csv", "out.csv"]);
}

#[test]
fn bad_option_values() {
    let dir = tempfile::tempdir().unwrap();
    let csv = good_csv();
    write(dir.path(), "in.csv", &csv);
    let cases: Vec<(Vec<&str>, Vec<&str>)> = vec![
        (
            vec!["budget", "--preset", "config1", "--arm", "-0.05"],
            vec!["--arm", "must be in [1e-6, 1000] m"],
        ),
        (
            vec!["budget", "--preset", "config1", "--arm=-0.05"],
            vec!["--arm", "must be in [1e-6, 1000] m"],
        ),
        (
            vec!["budget", "--preset", "config1", "--arm", "0"],
            vec!["--arm"],
        ),
        (
            vec!["layout", "--preset", "config1", "--arm", "nan"],
            vec!["--arm", "not finite"],
        ),
        (
            vec![
                "budget",
                "--preset",
                "config1",
                "--arm",
                "0.05",
                "--accel-noise",
                "0",
            ],
            vec!["--accel-noise", "must be in"],
        ),
        (
            vec![
                "budget",
                "--preset",
                "config1",
                "--arm",
                "0.05",
                "--omega=1,2",
            ],
            vec!["--omega", "3 comma-separated", "found 2"],
        ),
        (
            vec![
                "budget",
                "--preset",
                "config1",
                "--arm",
                "0.05",
                "--lever-arm=1,x,3",
            ],
            vec!["--lever-arm", "component y"],
        ),
        (
            vec![
                "budget", "--preset", "config1", "--arm", "0.05", "--dt", "0.01",
            ],
            vec!["--gyro-noise"],
        ),
        (
            vec![
                "budget",
                "--preset",
                "config1",
                "--arm",
                "0.05",
                "--dt",
                "-1",
                "--gyro-noise",
                "1",
            ],
            vec!["--dt", "must be in"],
        ),
        (
            vec!["budget", "--preset", "config3", "--arm", "0.05"],
            vec!["--preset", "config3"],
        ),
        (vec!["layout", "--preset", "config1"], vec!["--arm"]),
        (
            vec![
                "layout", "--layout", "x.json", "--preset", "config1", "--arm", "1",
            ],
            vec!["--layout", "--preset"],
        ),
        (
            vec![
                "budget", "--preset", "config1", "--arm", "0.05", "--mode", "gyro",
            ],
            vec!["--mode", "gyro-aided"],
        ),
    ];
    for (args, needles) in cases {
        let o = leverarm(dir.path(), &args);
        input_error(&o, &needles);
    }
    // the same through solve leaves no output file
    for (bad, needle) in [
        (&["--preset", "config1", "--arm", "-0.05"][..], "--arm"),
        (
            &["--preset", "config1", "--arm", "0.05", "--accel-noise", "0"][..],
            "--accel-noise",
        ),
        (&["--preset", "config3", "--arm", "0.05"][..], "--preset"),
    ] {
        solve_fails(
            &[("in.csv", &csv)],
            &[bad, &["--input", "in.csv"]].concat(),
            &[needle],
        );
    }
}

#[test]
fn zero_noise_std_in_a_layout_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let zero = config1(0.05).unwrap().with_noise_std(0.0).unwrap();
    write(dir.path(), "z.json", &serde_json::to_string(&zero).unwrap());
    let o = leverarm(dir.path(), &["budget", "--layout", "z.json"]);
    input_error(&o, &["sensor a1", "noise"]);
}

/// `l` as JSON with `key` of accelerometer `i` (0-based) set to `value` (a JSON number).
fn with_sensor_key(l: &leverarm::array::Layout, i: usize, key: &str, value: &str) -> String {
    let mut v: serde_json::Value = serde_json::to_value(l).unwrap();
    v["accelerometers"][i][key] = serde_json::from_str(value).unwrap();
    v.to_string()
}

/// A layout's noise is read by every command, and every command checks it alike against
/// the one documented range, [1e-12, 10000] m/s², naming the file, the sensor and the range:
/// `layout`, `solve`, `budget`, `simulate`, and `place` through `--fixed` and through
/// `--envelope candidates:` (one zero among the candidates is an input error, not "no
/// identifiable layout"). A gyro's noise in a layout is checked against the range of
/// `--gyro-noise`.
#[test]
fn a_layouts_noise_is_checked_alike_wherever_it_is_read() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let l = config1(0.05).unwrap().with_noise_std(1e-3).unwrap();
    write(d, "in.csv", &good_csv());
    for (value, shown) in [
        ("0.0", "got 0"),
        ("1e-300", "got 1e-300"),
        ("2e4", "got 20000"),
    ] {
        write(d, "z.json", &with_sensor_key(&l, 1, "noise_std", value));
        let commands: [&[&str]; 6] = [
            &["layout", "--layout", "z.json"],
            &[
                "solve", "--layout", "z.json", "--input", "in.csv", "--output", "o.csv",
            ],
            &["budget", "--layout", "z.json"],
            &[
                "simulate",
                "--scenario",
                "low-dynamic",
                "--duration",
                "1",
                "--rate",
                "10",
                "--seed",
                "1",
                "--layout",
                "z.json",
                "--output",
                "o.csv",
            ],
            &[
                "place",
                "--sensors",
                "6",
                "--fixed",
                "z.json",
                "--envelope",
                "ball:0.05",
                "--output",
                "o.json",
            ],
            &[
                "place",
                "--sensors",
                "6",
                "--envelope",
                "candidates:z.json",
                "--output",
                "o.json",
            ],
        ];
        for args in commands {
            let o = leverarm(d, args);
            input_error(
                &o,
                &[
                    "layout file `z.json`",
                    "sensor a2",
                    "noise_std",
                    "[1e-12, 10000]",
                    shown,
                ],
            );
            assert_eq!(files(d), ["in.csv", "z.json"], "{args:?}");
        }
    }
    // a gyro triad's noise in a layout: the range of --gyro-noise
    let mut v: serde_json::Value = serde_json::to_value(&l).unwrap();
    v["gyros"] =
        serde_json::json!([{"axes": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "noise_std": 1e-300}]);
    write(d, "g.json", &v.to_string());
    let o = leverarm(d, &["layout", "--layout", "g.json"]);
    input_error(
        &o,
        &["layout file `g.json`", "gyro g1", "noise_std", "got 1e-300"],
    );
}
