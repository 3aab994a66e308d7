//! What the end-to-end tests of `leverarm-paper` share: running it, reading what it wrote,
//! interrupting it.

use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// Run `leverarm-paper` with `args` in `dir`.
pub fn paper(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_leverarm-paper"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the binary runs")
}

/// The program's standard error.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The names in `dir`, sorted.
pub fn listing(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// Start `leverarm-paper` with `args` in the empty directory `dir`, wait until its staging
/// appears there (a run has started writing), send it `signal` (`-INT`, `-TERM`, `-KILL`)
/// and check that it failed.
pub fn interrupt_once_staged(dir: &Path, args: &[&str], signal: &str) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_leverarm-paper"))
        .args(args)
        .current_dir(dir)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while listing(dir).is_empty() && start.elapsed() < Duration::from_secs(20) {
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(!listing(dir).is_empty(), "{args:?}: no staging appeared");
    std::thread::sleep(Duration::from_millis(300));
    let pid = child.id().to_string();
    assert!(
        Command::new("kill")
            .args([signal, &pid])
            .status()
            .unwrap()
            .success()
    );
    assert!(!child.wait().unwrap().success(), "{args:?} {signal}");
}
