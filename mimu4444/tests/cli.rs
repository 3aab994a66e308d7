//! The binary's bad input: errors are one line naming what is at fault, with exit code 2 for
//! the command line and 1 for the rest, and nothing is written.

use std::process::Command;

fn run(args: &[&str]) -> (Option<i32>, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_leverarm-mimu4444"))
        .args(args)
        .output()
        .expect("the binary runs");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn a_missing_option_is_a_usage_error() {
    let (code, err) = run(&["--out", "x"]);
    assert_eq!(code, Some(2));
    assert!(
        err.starts_with("error: ") && err.contains("--data"),
        "{err}"
    );
    assert_eq!(err.lines().count(), 1, "{err}");
}

#[test]
fn a_data_directory_without_the_logs_names_the_file_and_writes_nothing() {
    let root = tempfile::tempdir().unwrap();
    let data = root.path().join("data");
    std::fs::create_dir(&data).unwrap();
    let out = root.path().join("out");
    let (code, err) = run(&[
        "--data",
        data.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(1));
    assert!(err.contains("IMU_positions.csv"), "{err}");
    // the positions are there but not a log
    std::fs::write(
        data.join("IMU_positions.csv"),
        "axes,1,2,3,4,5,6,7,8\nx,0,0,0,0,1,1,1,1\ny,0,1,0,1,0,1,0,1\nz,0,0,1,1,0,0,1,1\n",
    )
    .unwrap();
    std::fs::write(data.join("exp_1.bin"), [0xAAu8; 500]).unwrap();
    let (code, err) = run(&[
        "--data",
        data.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(1));
    assert!(
        err.contains("exp_1.bin") && err.contains("0 packets"),
        "{err}"
    );
    assert!(!out.exists());
    assert_eq!(
        std::fs::read_dir(root.path()).unwrap().count(),
        1,
        "nothing left beside OUT"
    );
}
