//! `docs/cli.md` and the help texts agree: every option of the range table is described with
//! the same range in its command's `--help`.

use std::path::Path;

mod common;
use common::leverarm;

/// The `(command, option, range text)` rows of the table in *Option values and their ranges*.
fn table() -> Vec<(String, String, String)> {
    let text =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/cli.md"))
            .unwrap();
    let start = text.find("| quantity | options | range |").unwrap();
    let mut rows = Vec::new();
    for line in text[start..].lines().skip(2) {
        if !line.starts_with('|') {
            break;
        }
        let cells: Vec<&str> = line.split('|').map(str::trim).collect();
        let (options, range) = (cells[2], cells[3]);
        for part in options.split('`').skip(1).step_by(2) {
            let words: Vec<&str> = part.split_whitespace().collect();
            if let [cmd, opt] = words[..]
                && opt.starts_with("--")
            {
                rows.push((cmd.to_owned(), opt.to_owned(), range.to_owned()));
            }
        }
    }
    rows
}

/// The two numbers of the first interval `[a, b]`, `(a, b]`, … of numbers in `s`, or of
/// `an integer from a to b`.
fn interval(s: &str) -> Option<(f64, f64)> {
    if let Some(i) = s.find("integer from ") {
        let rest = &s[i + "integer from ".len()..];
        let mut w = rest.split_whitespace();
        let a = w.next()?.parse().ok()?;
        w.next().filter(|&t| t == "to")?;
        let b = w
            .next()?
            .trim_end_matches(|c: char| !c.is_ascii_digit())
            .parse()
            .ok()?;
        return Some((a, b));
    }
    s.match_indices(['[', '(']).find_map(|(open, _)| {
        let close = open + s[open..].find([']', ')'])?;
        let (a, b) = s[open + 1..close].split_once(',')?;
        Some((a.trim().parse().ok()?, b.trim().parse().ok()?))
    })
}

/// The help paragraph of `option` in `help` (from its line to the next option's), on one line.
fn paragraph(help: &str, option: &str) -> Option<String> {
    let lines: Vec<&str> = help.lines().collect();
    let k = lines.iter().position(|l| {
        let t = l.trim_start();
        t.starts_with(&format!("{option} ")) || t == option || t.starts_with(&format!("{option}="))
    })?;
    let mut out = String::new();
    for l in &lines[k..] {
        if !out.is_empty() && l.trim_start().starts_with('-') {
            break;
        }
        out.push(' ');
        out.push_str(l.trim());
    }
    Some(out)
}

#[test]
fn the_range_table_and_the_help_texts_agree() {
    let dir = tempfile::tempdir().unwrap();
    let rows = table();
    assert!(rows.len() > 30, "{rows:?}");
    let mut failures = Vec::new();
    for (cmd, opt, range) in &rows {
        let documented = interval(range).unwrap_or_else(|| panic!("{cmd} {opt}: {range}"));
        let help = common::stdout(&leverarm(dir.path(), &[cmd, "--help"]));
        let Some(p) = paragraph(&help, opt) else {
            failures.push(format!("{cmd} {opt}: not in --help"));
            continue;
        };
        match interval(&p) {
            Some(given) if given == documented => {}
            given => failures.push(format!("{cmd} {opt}: docs {range}, help {given:?}:{p}")),
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
