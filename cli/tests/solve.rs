//! `leverarm solve` end to end (gyro-free, gyro-aided, from a layout file, without `t`), and
//! the gyro-free failure that suggests gyro-aided.

mod common;

use leverarm::array::{config1, config2, tetrahedron};
use leverarm::model::readings;

use common::data::*;
use common::{files, input_error, leverarm, ok, parse_csv, write};

// ------------------------------------------------------------------------------------------
// solve
// ------------------------------------------------------------------------------------------

#[test]
fn solve_config1_gyro_free_recovers_wdot() {
    let dir = tempfile::tempdir().unwrap();
    let layout = config1(0.05).unwrap();
    write(dir.path(), "in.csv", &readings_csv(&layout, None));
    let args = [
        "solve", "--preset", "config1", "--arm", "0.05", "--input", "in.csv",
    ];
    let out = ok(&leverarm(
        dir.path(),
        &[&args[..], &["--output", "out.csv"]].concat(),
    ));
    assert!(out.is_empty(), "nothing on stdout with --output: {out}");
    let text = std::fs::read_to_string(dir.path().join("out.csv")).unwrap();
    let (header, rows) = parse_csv(&text);
    assert_eq!(header, ["t", "wdx", "wdy", "wdz"]);
    assert_eq!(rows.len(), ROWS);
    let mut worst: f64 = 0.0;
    for (k, row) in rows.iter().enumerate() {
        let (_, _, wd) = motion(k);
        assert_eq!(row[0], k as f64 * 0.01, "t copied exactly");
        for j in 0..3 {
            worst = worst.max((row[1 + j] - wd[j]).abs());
        }
    }
    assert!(worst < 1e-9, "worst ω̇ error {worst}");
    // the explicit mode and stdout give the same bytes
    let stdout_run = ok(&leverarm(
        dir.path(),
        &[&args[..], &["--mode", "gyro-free"]].concat(),
    ));
    assert_eq!(stdout_run, text);
    assert_eq!(files(dir.path()), ["in.csv", "out.csv"]);
}

#[test]
fn solve_config2_gyro_aided_recovers_wdot_and_force() {
    let dir = tempfile::tempdir().unwrap();
    let layout = config2(0.05).unwrap();
    write(dir.path(), "in.csv", &readings_csv(&layout, None));
    ok(&leverarm(
        dir.path(),
        &[
            "solve",
            "--preset",
            "config2",
            "--arm",
            "0.05",
            "--mode",
            "gyro-aided",
            "--input",
            "in.csv",
            "--output",
            "out.csv",
        ],
    ));
    let (header, rows) = parse_csv(&std::fs::read_to_string(dir.path().join("out.csv")).unwrap());
    assert_eq!(header, ["t", "wdx", "wdy", "wdz", "fx", "fy", "fz"]);
    assert_eq!(rows.len(), ROWS);
    for (k, row) in rows.iter().enumerate() {
        let (f, _, wd) = motion(k);
        for j in 0..3 {
            assert!((row[1 + j] - wd[j]).abs() < 1e-9, "row {k} ω̇ {j}: {row:?}");
            assert!((row[4 + j] - f[j]).abs() < 1e-9, "row {k} f {j}: {row:?}");
        }
    }
}

#[test]
fn solve_without_t_column_and_from_a_layout_file() {
    let dir = tempfile::tempdir().unwrap();
    let layout = tetrahedron(0.1).unwrap();
    write(
        dir.path(),
        "tet.json",
        &serde_json::to_string(&layout).unwrap(),
    );
    // only the a-columns, in order, no t
    let mut text: String = (1..=12)
        .map(|i| format!("a{i}"))
        .collect::<Vec<_>>()
        .join(",");
    text += "\n";
    for k in 0..5 {
        let (f, w, wd) = motion(k);
        let a = readings(&layout, &f, &w, &wd);
        text += &a
            .iter()
            .map(|v| v.to_string())
            .collect::<Vec<_>>()
            .join(",");
        text += "\n";
    }
    write(dir.path(), "in.csv", &text);
    let out = ok(&leverarm(
        dir.path(),
        &["solve", "--layout", "tet.json", "--input", "in.csv"],
    ));
    let (header, rows) = parse_csv(&out);
    assert_eq!(header, ["wdx", "wdy", "wdz"]);
    for (k, row) in rows.iter().enumerate() {
        let (_, _, wd) = motion(k);
        for j in 0..3 {
            assert!((row[j] - wd[j]).abs() < 1e-9, "row {k}: {row:?}");
        }
    }
    assert_eq!(rows.len(), 5);
}

#[test]
fn solve_config2_gyro_free_fails_suggesting_gyro_aided() {
    let dir = tempfile::tempdir().unwrap();
    write(
        dir.path(),
        "in.csv",
        &readings_csv(&config2(0.05).unwrap(), None),
    );
    let o = leverarm(
        dir.path(),
        &[
            "solve", "--preset", "config2", "--arm", "0.05", "--input", "in.csv", "--output",
            "out.csv",
        ],
    );
    input_error(&o, &["gyro-aided", "not identifiable"]);
    assert_eq!(files(dir.path()), ["in.csv"]);
}
