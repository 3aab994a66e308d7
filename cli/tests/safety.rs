//! The CLI never destroys or truncates data: an output that is an input is refused, a
//! non-regular output is written to (never renamed over), a malformed CSV anywhere is an
//! error, interrupted runs leave no temporary file, outputs that cannot fit are refused up
//! front, and a closed stderr does not turn an error into a panic.

use std::io::Write;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

mod common;
use common::{files, input_error, leverarm, ok, write};

const PRESET: [&str; 4] = ["--preset", "config1", "--arm", "0.05"];

/// A gyro-free solve input of `rows` rows: `t`, a text column `note`, `a1..a6`.
fn solve_csv(rows: usize) -> String {
    let mut s = String::from("t,note,a1,a2,a3,a4,a5,a6\n");
    for k in 0..rows {
        s += &format!(
            "{},x,0.1,0.2,0.3,0.4,0.5,{}\n",
            k as f64 * 0.01,
            0.01 * k as f64
        );
    }
    s
}

/// A compensate input (`--rate 100`) of `rows` rows.
fn compensate_csv(rows: usize) -> String {
    let mut s = String::from("t,wx,wy,wz,fx,fy,fz,a1,a2,a3,a4,a5,a6\n");
    for k in 0..rows {
        s += &format!("{},0.1,0,0,0,0,9.8,1,2,3,4,5,6\n", k as f64 * 0.01);
    }
    s
}

const COMPENSATE: [&str; 8] = [
    "compensate",
    "--lever-arm=1,0,0",
    "--rate",
    "100",
    "--tangential",
    "none",
    "--centripetal",
    "low-pass",
];

fn layout_json() -> String {
    let o = leverarm(
        Path::new("."),
        &["layout", "--preset", "config1", "--arm", "0.05"],
    );
    ok(&o)
}

// ------------------------------------------------------------------------------------------
// an output that is an input
// ------------------------------------------------------------------------------------------

#[test]
fn an_output_that_is_an_input_is_refused_by_any_spelling_or_link() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let input = solve_csv(20);
    write(d, "in.csv", &input);
    std::os::unix::fs::symlink("in.csv", d.join("link.csv")).unwrap();
    std::fs::hard_link(d.join("in.csv"), d.join("hard.csv")).unwrap();
    std::fs::create_dir(d.join("sub")).unwrap();
    for out in [
        "in.csv",
        "./in.csv",
        "sub/../in.csv",
        "link.csv",
        "hard.csv",
    ] {
        let o = leverarm(
            d,
            &[
                &["solve"][..],
                &PRESET,
                &["--input", "in.csv", "--output", out],
            ]
            .concat(),
        );
        input_error(&o, &["--output", "--input", "same file"]);
        assert_eq!(
            std::fs::read_to_string(d.join("in.csv")).unwrap(),
            input,
            "{out}"
        );
    }
    // the layout file, for solve and simulate
    write(d, "l.json", &layout_json());
    let before = std::fs::read_to_string(d.join("l.json")).unwrap();
    let o = leverarm(
        d,
        &[
            "solve", "--layout", "l.json", "--input", "in.csv", "--output", "./l.json",
        ],
    );
    input_error(&o, &["--output", "--layout", "same file"]);
    let o = leverarm(
        d,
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
            "l.json",
            "--output",
            "l.json",
        ],
    );
    input_error(&o, &["--output", "--layout", "same file"]);
    assert_eq!(std::fs::read_to_string(d.join("l.json")).unwrap(), before);
    // compensate, its input and its layout
    let comp = compensate_csv(20);
    write(d, "c.csv", &comp);
    let o = leverarm(
        d,
        &[
            &COMPENSATE[..],
            &["--input", "c.csv", "--output", "./c.csv"],
        ]
        .concat(),
    );
    input_error(&o, &["--output", "--input", "same file"]);
    assert_eq!(std::fs::read_to_string(d.join("c.csv")).unwrap(), comp);
    let o = leverarm(
        d,
        &[
            "compensate",
            "--lever-arm=1,0,0",
            "--rate",
            "100",
            "--layout",
            "l.json",
            "--input",
            "c.csv",
            "--output",
            "l.json",
        ],
    );
    input_error(&o, &["--output", "--layout", "same file"]);
    assert_eq!(std::fs::read_to_string(d.join("l.json")).unwrap(), before);
    assert_eq!(
        files(d),
        ["c.csv", "hard.csv", "in.csv", "l.json", "link.csv", "sub"]
    );
}

// ------------------------------------------------------------------------------------------
// outputs that are not regular files
// ------------------------------------------------------------------------------------------

#[test]
fn a_fifo_output_is_written_to_not_replaced() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write(d, "in.csv", &solve_csv(20));
    let fifo = d.join("fifo");
    let status = Command::new("mkfifo").arg(&fifo).status().unwrap();
    assert!(status.success());
    // the reader is a process, so that a run that replaces the FIFO cannot block the test
    let reader = Command::new("timeout")
        .args(["20", "cat", "fifo"])
        .current_dir(d)
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let o = leverarm(
        d,
        &[
            &["solve"][..],
            &PRESET,
            &["--input", "in.csv", "--output", "fifo"],
        ]
        .concat(),
    );
    use std::os::unix::fs::FileTypeExt;
    let still_fifo = std::fs::symlink_metadata(&fifo)
        .unwrap()
        .file_type()
        .is_fifo();
    if !still_fifo || !o.status.success() {
        // unblock the reader
        let _ = Command::new("sh")
            .args(["-c", ": > fifo"])
            .current_dir(d)
            .status();
    }
    let text = String::from_utf8(reader.wait_with_output().unwrap().stdout).unwrap();
    assert!(still_fifo, "the FIFO was replaced");
    ok(&o);
    assert!(text.starts_with("t,wdx,wdy,wdz\n"), "{text}");
    assert_eq!(text.lines().count(), 21);
    assert_eq!(files(d), ["fifo", "in.csv"]);
}

#[test]
fn links_are_followed_not_replaced() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write(d, "in.csv", &solve_csv(20));
    // a link to a character device stays a link to it
    std::os::unix::fs::symlink("/dev/null", d.join("null")).unwrap();
    ok(&leverarm(
        d,
        &[
            &["solve"][..],
            &PRESET,
            &["--input", "in.csv", "--output", "null"],
        ]
        .concat(),
    ));
    assert_eq!(
        std::fs::read_link(d.join("null")).unwrap(),
        Path::new("/dev/null")
    );
    use std::os::unix::fs::FileTypeExt;
    assert!(
        std::fs::metadata("/dev/null")
            .unwrap()
            .file_type()
            .is_char_device()
    );
    // a link to a regular file: the target gets the output, the link stays
    write(d, "target.csv", "old\n");
    std::os::unix::fs::symlink("target.csv", d.join("out.csv")).unwrap();
    ok(&leverarm(
        d,
        &[
            &["solve"][..],
            &PRESET,
            &["--input", "in.csv", "--output", "out.csv"],
        ]
        .concat(),
    ));
    assert_eq!(
        std::fs::read_link(d.join("out.csv")).unwrap(),
        Path::new("target.csv")
    );
    let text = std::fs::read_to_string(d.join("target.csv")).unwrap();
    assert!(text.starts_with("t,wdx,wdy,wdz\n"), "{text}");
    // an existing output keeps its permissions
    use std::os::unix::fs::PermissionsExt;
    write(d, "ro.csv", "old\n");
    std::fs::set_permissions(d.join("ro.csv"), std::fs::Permissions::from_mode(0o640)).unwrap();
    ok(&leverarm(
        d,
        &[
            &["solve"][..],
            &PRESET,
            &["--input", "in.csv", "--output", "ro.csv"],
        ]
        .concat(),
    ));
    let mode = std::fs::metadata(d.join("ro.csv"))
        .unwrap()
        .permissions()
        .mode();
    assert_eq!(mode & 0o777, 0o640);
    // a directory is refused
    std::fs::create_dir(d.join("dir")).unwrap();
    let o = leverarm(
        d,
        &[
            &["solve"][..],
            &PRESET,
            &["--input", "in.csv", "--output", "dir"],
        ]
        .concat(),
    );
    assert_eq!(o.status.code(), Some(2), "{}", common::stderr(&o));
    assert!(
        common::stderr(&o).contains("directory"),
        "{}",
        common::stderr(&o)
    );
    assert_eq!(
        files(d),
        ["dir", "in.csv", "null", "out.csv", "ro.csv", "target.csv"]
    );
}

// ------------------------------------------------------------------------------------------
// strict CSV
// ------------------------------------------------------------------------------------------

#[test]
fn an_unterminated_quote_anywhere_is_an_error_naming_line_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let good = solve_csv(100);
    // in the ignored column `note` of line 3: the rest of the file would be one cell
    let mut lines: Vec<String> = good.lines().map(str::to_owned).collect();
    lines[2] = lines[2].replacen(",x,", ",\"x,", 1);
    let bad = lines.join("\n") + "\n";
    write(d, "in.csv", &bad);
    let o = leverarm(
        d,
        &[
            &["solve"][..],
            &PRESET,
            &["--input", "in.csv", "--output", "out.csv"],
        ]
        .concat(),
    );
    input_error(&o, &["in.csv", "line 3", "column `note`", "quote"]);
    assert_eq!(files(d), ["in.csv"]);
    // in the last column: the record keeps its field count and swallowed the rest
    let mut text = String::from("t,a1,a2,a3,a4,a5,a6,note\n");
    for k in 0..100 {
        let note = if k == 1 { "\"x" } else { "y" };
        text += &format!("{k},1,2,3,4,5,6,{note}\n");
    }
    write(d, "in.csv", &text);
    let o = leverarm(
        d,
        &[
            &["solve"][..],
            &PRESET,
            &["--input", "in.csv", "--output", "out.csv"],
        ]
        .concat(),
    );
    input_error(&o, &["in.csv", "line 3", "column `note`", "unterminated"]);
    assert_eq!(files(d), ["in.csv"]);
    // in the last line, and in the header
    for text in [
        format!("{}0.5,\"x,1,2,3,4,5,6\n", good),
        "t,\"note,a1,a2,a3,a4,a5,a6\n0,x,1,2,3,4,5,6\n".to_owned(),
    ] {
        write(d, "in.csv", &text);
        let o = leverarm(
            d,
            &[&["solve"][..], &PRESET, &["--input", "in.csv"]].concat(),
        );
        input_error(&o, &["in.csv", "line", "quote"]);
    }
    // compensate reads the same way
    let mut c: Vec<String> = compensate_csv(50).lines().map(str::to_owned).collect();
    c[0] += ",note";
    for (k, l) in c.iter_mut().enumerate().skip(1) {
        *l += if k == 10 { ",\"oops" } else { ",fine" };
    }
    write(d, "c.csv", &(c.join("\n") + "\n"));
    let o = leverarm(d, &[&COMPENSATE[..], &["--input", "c.csv"]].concat());
    input_error(&o, &["c.csv", "line 11", "column `note`", "quote"]);
    // a quoted field spanning lines is fine
    let text = "t,note,a1,a2,a3,a4,a5,a6\n0,\"two\nlines, and \"\"quotes\"\"\",1,2,3,4,5,6\n0.01,x,1,2,3,4,5,6\n";
    write(d, "in.csv", text);
    let out = ok(&leverarm(
        d,
        &[&["solve"][..], &PRESET, &["--input", "in.csv"]].concat(),
    ));
    assert_eq!(out.lines().count(), 3, "{out}");
}

#[test]
fn invalid_utf8_in_an_unused_column_is_not_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let mut bytes = b"t,note,a1,a2,a3,a4,a5,a6\n".to_vec();
    for k in 0..5 {
        bytes.extend_from_slice(format!("{k},").as_bytes());
        bytes.extend_from_slice(b"\xff\xfe caf\xe9");
        bytes.extend_from_slice(b",1,2,3,4,5,6\n");
    }
    std::fs::write(d.join("in.csv"), &bytes).unwrap();
    let out = ok(&leverarm(
        d,
        &[&["solve"][..], &PRESET, &["--input", "in.csv"]].concat(),
    ));
    assert_eq!(out.lines().count(), 6, "{out}");
    // in a used column it is an error naming line and column
    let bad = b"t,a1,a2,a3,a4,a5,a6\n0,1,2,3,4,5,6\n1,1,\xff,3,4,5,6\n";
    std::fs::write(d.join("in.csv"), bad).unwrap();
    let o = leverarm(
        d,
        &[&["solve"][..], &PRESET, &["--input", "in.csv"]].concat(),
    );
    input_error(&o, &["line 3", "column `a2`", "UTF-8"]);
}

// ------------------------------------------------------------------------------------------
// interrupted runs, outputs that cannot fit, a closed stderr
// ------------------------------------------------------------------------------------------

/// A simulation of 5 million rows into `out.csv`.
const LONG_SIMULATION: [&str; 15] = [
    "simulate",
    "--scenario",
    "high-dynamic",
    "--duration",
    "5e4",
    "--rate",
    "100",
    "--seed",
    "1",
    "--preset",
    "config1",
    "--arm",
    "0.05",
    "--output",
    "out.csv",
];

/// Whether `child`, which should still be running, ended because its output would not fit
/// on the file system (the machine's disk is nearly full): the test then says it skips.
fn ended_for_lack_of_space(child: &mut std::process::Child) -> bool {
    if child.try_wait().unwrap().is_none() {
        return false;
    }
    let mut err = String::new();
    if let Some(mut e) = child.stderr.take() {
        let _ = std::io::Read::read_to_string(&mut e, &mut err);
    }
    assert!(err.contains("free"), "the run ended early: {err}");
    // straight to stderr, past the harness's capture, so that `cargo test` shows it
    let _ = writeln!(
        std::io::stderr(),
        "skipped: the long simulation needs about 2 GB free: {err}"
    );
    true
}

/// Start a long simulation into `dir/out.csv` (5 million rows, about 2 GB if it ran to the
/// end: small enough to pass the free-space check), wait for its temporary file, send
/// `signal` and check that nothing is left behind.
fn interrupt(signal: &str) {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let mut child = Command::new(env!("CARGO_BIN_EXE_leverarm"))
        .args(LONG_SIMULATION)
        .current_dir(d)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // the output is staged in an unnamed file where the file system allows, so there is
    // nothing to wait for in the directory: give the run time to start writing
    std::thread::sleep(Duration::from_millis(1000));
    if ended_for_lack_of_space(&mut child) {
        return;
    }
    let pid = child.id().to_string();
    let status = Command::new("kill").args([signal, &pid]).status().unwrap();
    assert!(status.success());
    let code = child.wait().unwrap();
    assert!(!code.success(), "{code:?}");
    assert_eq!(files(d), Vec::<String>::new(), "{signal} left files behind");
}

#[test]
fn sigint_and_sigterm_leave_no_temporary_file() {
    interrupt("-INT");
    interrupt("-TERM");
}

/// Run `args` in `dir`, killing the process after `limit` (a run that does not refuse
/// would write for hours).
fn run_with_limit(dir: &Path, args: &[&str], limit: Duration) -> std::process::Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_leverarm"))
        .args(args)
        .current_dir(dir)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > limit {
            let _ = child.kill();
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

#[test]
fn an_output_that_cannot_fit_is_refused_up_front_with_its_size() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let o = run_with_limit(
        d,
        &[
            "simulate",
            "--scenario",
            "low-dynamic",
            "--duration",
            "4e7",
            "--rate",
            "100",
            "--seed",
            "1",
            "--preset",
            "config1",
            "--arm",
            "0.05",
            "--output",
            "out.csv",
        ],
        Duration::from_secs(20),
    );
    input_error(&o, &["--duration", "TB"]);
    assert_eq!(files(d), Vec::<String>::new());
}

#[test]
fn a_closed_or_full_stderr_does_not_panic() {
    let dir = tempfile::tempdir().unwrap();
    let full = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/full")
        .unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_leverarm"))
        .args([
            "solve", "--preset", "config9", "--arm", "1", "--input", "x.csv",
        ])
        .current_dir(dir.path())
        .stderr(full)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    // and a budget into a closed pipe: an output error, not a panic
    let mut child = Command::new(env!("CARGO_BIN_EXE_leverarm"))
        .args(["budget", "--preset", "config1", "--arm", "0.05"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!err.contains("panicked"), "{err}");
    assert_ne!(o.status.code(), Some(101), "{err}");
}

/// `leverarm` with `args` in `dir`, started and left running.
fn spawn(dir: &Path, args: &[&str]) -> std::process::Child {
    Command::new(env!("CARGO_BIN_EXE_leverarm"))
        .args(args)
        .current_dir(dir)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// Watch `dir` for `watch` while `child` runs, then kill it with SIGKILL (no cleanup can
/// run) and return every name seen in the directory meanwhile and after.
#[cfg(unix)]
fn names_seen_until_killed(
    dir: &Path,
    mut child: std::process::Child,
    watch: Duration,
) -> Vec<String> {
    let mut seen: Vec<String> = Vec::new();
    let start = Instant::now();
    while start.elapsed() < watch {
        for f in files(dir) {
            if !seen.contains(&f) {
                seen.push(f);
            }
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    if ended_for_lack_of_space(&mut child) {
        return Vec::new();
    }
    child.kill().unwrap();
    let _ = child.wait();
    for f in files(dir) {
        if !seen.contains(&f) {
            seen.push(f);
        }
    }
    seen
}

/// SIGKILL cannot be caught, so the only output staging it cannot leave behind is one with
/// no name: a long placement (two outputs) and a long simulation, killed, leave nothing in
/// their directory, and no hidden name ever appears there while they run.
#[cfg(target_os = "linux")]
#[test]
fn kill_9_leaves_no_temporary_file() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let child = spawn(
        d,
        &[
            "place",
            "--sensors",
            "6",
            "--envelope",
            "ball:0.05",
            "--starts",
            "100000",
            "--output",
            "l.json",
            "--svg",
            "l.svg",
        ],
    );
    let seen = names_seen_until_killed(d, child, Duration::from_millis(1500));
    assert_eq!(seen, Vec::<String>::new(), "place left or showed files");
    let child = spawn(d, &LONG_SIMULATION);
    let seen = names_seen_until_killed(d, child, Duration::from_millis(1500));
    assert_eq!(seen, Vec::<String>::new(), "simulate left or showed files");
}

/// The outputs of one run are committed together or not at all: when the second output
/// cannot be written (a full device), the first, an existing file, is untouched and no
/// file is added.
#[cfg(target_os = "linux")]
#[test]
fn outputs_of_one_run_commit_together_or_not_at_all() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write(d, "o.json", "keep");
    let o = leverarm(
        d,
        &[
            "place",
            "--sensors",
            "6",
            "--envelope",
            "ball:0.05",
            "--starts",
            "2",
            "--output",
            "o.json",
            "--svg",
            "/dev/full",
        ],
    );
    assert_eq!(o.status.code(), Some(1), "{}", common::stderr(&o));
    assert!(o.stdout.is_empty());
    let err = common::stderr(&o);
    assert!(
        err.starts_with("error: ") && err.contains("/dev/full"),
        "{err}"
    );
    assert_eq!(std::fs::read_to_string(d.join("o.json")).unwrap(), "keep");
    assert_eq!(files(d), ["o.json"]);
}
