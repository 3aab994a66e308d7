//! Errors as one line on stderr: [`one_line`], [`clap_paragraph`] and [`print()`].

use std::io::Write;
use std::process::ExitCode;

/// Flatten a message to one line: every line trimmed, empty lines dropped, joined by spaces.
pub fn one_line(message: &str) -> String {
    message
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join(" ")
}

/// clap's error as one line: its first paragraph (the usage and "For more information"
/// paragraphs dropped), without the leading `error: `.
pub fn clap_paragraph(e: &clap::Error) -> String {
    let rendered = e.render().to_string();
    let first = rendered.split("\n\n").next().unwrap_or_default();
    let msg = one_line(first);
    msg.strip_prefix("error:")
        .map(str::trim_start)
        .unwrap_or(&msg)
        .to_owned()
}

/// Print `error: {line}` on stderr and return `code` as the exit code. A stderr that cannot
/// be written (closed, full) does not change the exit code.
pub fn print(line: &str, code: u8) -> ExitCode {
    let _ = writeln!(std::io::stderr().lock(), "error: {line}");
    ExitCode::from(code)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_become_one_line() {
        assert_eq!(one_line("  a\n\n  b \n"), "a b");
        let e = clap::Command::new("x")
            .arg(clap::Arg::new("n").long("n").required(true))
            .try_get_matches_from(["x"])
            .unwrap_err();
        let m = clap_paragraph(&e);
        assert!(
            !m.contains('\n') && !m.starts_with("error") && m.contains("--n"),
            "{m}"
        );
    }
}
