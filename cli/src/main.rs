//! The `leverarm` command line: layouts, angular-acceleration solves and error budgets for
//! accelerometer arrays (SI units throughout). The reference is `docs/cli.md`.
//!
//! # Structure
//!
//! * this file: the clap top level ([`Cli`], [`Command`]), the dispatch ([`run`]) and the one
//!   error type [`CliError`] with its exit codes;
//! * [`io`]: the shared pieces every subcommand builds on — the layout source
//!   (`--layout FILE | --preset P --arm L`), a by-name CSV reader, an atomic output writer,
//!   round-trip number formatting and option value parsers;
//! * [`cmd`]: one module per subcommand, each an `Args` struct and a `run` function.
//!
//! To add a subcommand: write `cmd/<name>.rs` with `pub struct Args` (clap `Args`, flattening
//! [`io::LayoutArgs`] if it takes a layout) and `pub fn run(args: &Args) -> Result<(), CliError>`,
//! add a variant to [`Command`] and an arm to [`run`].
//!
//! # Exit codes
//!
//! * `0`: success (also `--help`, `--version`, and a budget that reports a layout as not
//!   identifiable — that is an answer, not a failure);
//! * `2`: usage or input error — bad command line or option value, unreadable or malformed
//!   layout or CSV file, invalid layout, a layout that cannot serve the requested mode
//!   (e.g. config2 gyro-free);
//! * `1`: any other failure — the output cannot be written, or a numerical factorisation
//!   failed.
//!
//! Every error is printed as a single line `error: <message>` on stderr, and no output file is
//! left behind.

mod cmd;
mod io;

use clap::{Parser, Subcommand};
use leverarm::{LayoutError, SolveError};
use std::path::PathBuf;
use std::process::ExitCode;

/// Lever-arm effect compensation for accelerometer arrays: layouts, angular-acceleration
/// solves and error budgets (SI units: m, m/s², rad/s, rad/s²).
#[derive(Debug, Parser)]
#[command(name = "leverarm", version, propagate_version = true)]
pub struct Cli {
    /// The subcommand to run.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Print a layout as JSON (a preset, or a layout file re-read and normalised).
    Layout(cmd::layout::Args),
    /// Estimate the angular acceleration (and, gyro-aided, the specific force) sample by
    /// sample from a CSV of accelerometer readings.
    Solve(cmd::solve::Args),
    /// Print the error budget of a layout as one JSON object.
    Budget(cmd::budget::Args),
    /// Compensate the lever-arm effect of a triad sample by sample: the specific force at the
    /// reference point, ω̇, levelling and the centripetal mode, from a CSV of gyro and triad
    /// (and array) readings.
    Compensate(cmd::compensate::Args),
    /// Simulate a paper scenario (section 4) through the sensor models and write it as CSV.
    Simulate(cmd::simulate::Args),
    /// Reproduce the paper's figures and numbers (SVG, CSV, summary.json/md) into a directory.
    Reproduce(cmd::reproduce::Args),
}

/// Run one parsed command line.
///
/// # Errors
/// Whatever the subcommand reports; see [`CliError`].
pub fn run(cli: &Cli) -> Result<(), CliError> {
    match &cli.command {
        Command::Layout(args) => cmd::layout::run(args),
        Command::Solve(args) => cmd::solve::run(args),
        Command::Budget(args) => cmd::budget::run(args),
        Command::Compensate(args) => cmd::compensate::run(args),
        Command::Simulate(args) => cmd::simulate::run(args),
        Command::Reproduce(args) => cmd::reproduce::run(args),
    }
}

/// Everything that can go wrong in the CLI. `Display` is one line that names the option,
/// file, line, column or sensor at fault; [`CliError::exit_code`] maps it to the process exit
/// code.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CliError {
    /// The command line could not be parsed (clap's message, flattened to one line).
    #[error("{0}")]
    Usage(String),
    /// An option value is out of its domain or options contradict each other; `option`
    /// names the flag (e.g. `--dt`).
    #[error("{option}: {message}")]
    Option {
        /// The option at fault, with its dashes.
        option: &'static str,
        /// What is wrong.
        message: String,
    },
    /// An input file cannot be opened or read.
    #[error("cannot read {what} `{}`: {source}", path.display())]
    Read {
        /// What the file is for (`layout file`, `input CSV`, ...).
        what: &'static str,
        /// The file.
        path: PathBuf,
        /// The operating system's reason.
        #[source]
        source: std::io::Error,
    },
    /// A layout file does not parse or does not describe a valid layout.
    #[error(
        "layout file `{}`{}{}: {message}",
        path.display(),
        read_as.map(|f| format!(" (read as {f})")).unwrap_or_default(),
        position(*line, *column)
    )]
    LayoutFile {
        /// The file.
        path: PathBuf,
        /// The format tried, when the extension did not name one (`JSON`, `TOML`).
        read_as: Option<&'static str>,
        /// 1-based line of the error, when the parser knows it.
        line: Option<usize>,
        /// 1-based column of the error, when the parser knows it.
        column: Option<usize>,
        /// The parser's or validator's message (a sensor is named `a1` … `aN`).
        message: String,
    },
    /// A preset layout could not be built (e.g. a bad `--arm`).
    #[error("layout: {0}")]
    Layout(#[from] LayoutError),
    /// A CSV input is malformed: missing columns, wrong field counts, unparsable or
    /// non-finite values.
    #[error("{}{}: {message}", path.display(), csv_position(*line, column.as_deref()))]
    Csv {
        /// The file.
        path: PathBuf,
        /// 1-based line (the header is line 1), when the error belongs to one.
        line: Option<u64>,
        /// Name of the column at fault, when the error belongs to one.
        column: Option<String>,
        /// What is wrong.
        message: String,
    },
    /// The estimator cannot be designed for this layout and mode (or a budget term failed).
    #[error("{0}{hint}", hint = solve_hint(.0))]
    Solve(#[from] SolveError),
    /// The output cannot be written.
    #[error("cannot write {}: {source}", describe_output(path.as_deref()))]
    Write {
        /// The output file; `None` for stdout.
        path: Option<PathBuf>,
        /// The operating system's reason.
        #[source]
        source: std::io::Error,
    },
    /// A result cannot be produced (e.g. it cannot be serialised).
    #[error("{0}")]
    Compute(String),
}

fn position(line: Option<usize>, column: Option<usize>) -> String {
    match (line, column) {
        (Some(l), Some(c)) => format!(", line {l}, column {c}"),
        (Some(l), None) => format!(", line {l}"),
        _ => String::new(),
    }
}

fn csv_position(line: Option<u64>, column: Option<&str>) -> String {
    match (line, column) {
        (Some(l), Some(c)) => format!(", line {l}, column `{c}`"),
        (Some(l), None) => format!(", line {l}"),
        (None, Some(c)) => format!(", column `{c}`"),
        (None, None) => String::new(),
    }
}

fn describe_output(path: Option<&std::path::Path>) -> String {
    match path {
        Some(p) => format!("output file `{}`", p.display()),
        None => "to stdout".to_owned(),
    }
}

fn solve_hint(e: &SolveError) -> &'static str {
    match e {
        SolveError::NotIdentifiable { observability }
            if observability.mode == leverarm::Mode::GyroFree =>
        {
            "; use --mode gyro-aided (the input then needs the gyro columns wx, wy, wz)"
        }
        _ => "",
    }
}

impl CliError {
    /// The process exit code: 2 for usage and input errors, 1 for the rest (see the crate
    /// docs).
    pub fn exit_code(&self) -> u8 {
        match self {
            CliError::Usage(_)
            | CliError::Option { .. }
            | CliError::Read { .. }
            | CliError::LayoutFile { .. }
            | CliError::Layout(_)
            | CliError::Csv { .. } => 2,
            CliError::Solve(SolveError::Factorization { .. }) => 1,
            CliError::Solve(_) => 2,
            CliError::Write { .. } | CliError::Compute(_) => 1,
        }
    }
}

/// Flatten a message to one line: every line trimmed, empty lines dropped, joined by spaces.
fn one_line(message: &str) -> String {
    message
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join(" ")
}

/// clap's error as one line: its first paragraph (the usage and "For more information"
/// paragraphs dropped), without the leading `error: `.
fn clap_message(e: &clap::Error) -> String {
    let rendered = e.render().to_string();
    let first = rendered.split("\n\n").next().unwrap_or_default();
    let msg = one_line(first);
    msg.strip_prefix("error:")
        .map(str::trim_start)
        .unwrap_or(&msg)
        .to_owned()
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            use clap::error::ErrorKind;
            return match e.kind() {
                ErrorKind::DisplayHelp
                | ErrorKind::DisplayVersion
                | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => {
                    // help and version text is meant to be multi-line
                    let _ = e.print();
                    ExitCode::from(u8::try_from(e.exit_code()).unwrap_or(2))
                }
                _ => report(&CliError::Usage(clap_message(&e))),
            };
        }
    };
    match run(&cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => report(&e),
    }
}

fn report(e: &CliError) -> ExitCode {
    eprintln!("error: {}", one_line(&e.to_string()));
    ExitCode::from(e.exit_code())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    #[test]
    fn clap_definition_is_consistent() {
        Cli::command().debug_assert();
    }

    #[test]
    fn clap_errors_become_one_line() {
        let e = Cli::try_parse_from(["leverarm", "budget", "--preset", "config1"]).unwrap_err();
        let m = clap_message(&e);
        assert!(!m.contains('\n'), "{m}");
        assert!(m.contains("--arm"), "{m}");
        assert!(!m.starts_with("error"), "{m}");
    }

    #[test]
    fn exit_codes() {
        assert_eq!(CliError::Usage("x".into()).exit_code(), 2);
        assert_eq!(
            CliError::Solve(SolveError::Factorization { stage: "x" }).exit_code(),
            1
        );
        let w = CliError::Write {
            path: None,
            source: std::io::Error::other("x"),
        };
        assert_eq!(w.exit_code(), 1);
    }
}
