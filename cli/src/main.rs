//! The `leverarm` command line: layouts, angular-acceleration solves and error budgets for
//! accelerometer arrays (SI units throughout). The reference is `docs/cli.md`.
//!
//! # Structure
//!
//! * this file: the clap top level ([`Cli`], [`Command`]), the dispatch ([`run`]) and the
//!   one-line error report;
//! * [`error`]: the one error type [`CliError`] with its exit codes;
//! * the shared pieces, one job each: [`options`] (value parsers and the physical range of
//!   every quantity), [`layouts`] (`--layout FILE | --preset P --arm L`), [`design`]
//!   (`--mode`, `--accel-noise`), [`csv_in`] (the strict by-name CSV reader), [`output`]
//!   (outputs that never destroy data, and the CSV writer), [`json`] (JSON values), [`text`]
//!   (bounded quoting of input in messages), [`picture`] (the SVG of a designed layout);
//! * what the paper reproduction shares with this program comes from [`leverarm_tools`]: the
//!   JSON layout, round-trip numbers, the removal of temporary files on SIGINT/SIGTERM, the
//!   one-line report;
//! * [`cmd`]: one module per subcommand, each an `Args` struct and a `run` function.
//!
//! To add a subcommand: write `cmd/<name>.rs` with `pub struct Args` (clap `Args`, flattening
//! [`layouts::LayoutArgs`] if it takes a layout) and
//! `pub fn run(args: &Args) -> Result<(), CliError>`, add a variant to [`Command`] and an arm
//! to [`run`].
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
//! Every error is printed as a single line `error: <message>` on stderr (bounded: echoed input
//! is cut), and no output file is left behind.

mod array_input;
mod cmd;
mod csv_in;
mod design;
mod error;
mod json;
mod layouts;
mod options;
mod output;
mod picture;
use leverarm_tools::text;

pub use error::CliError;

use clap::{Parser, Subcommand};
use leverarm_tools::report;
use std::process::ExitCode;

/// The most characters of an error message (a last guard: messages cap what they quote).
const MAX_MESSAGE_CHARS: usize = 400;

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
    /// Calibrate an array from its own log: positions, axes, scales, biases and gyro gains
    /// with their Cramér–Rao σ; writes the calibrated layout (and a report).
    Calibrate(cmd::calibrate::Args),
    /// Compensate the lever-arm effect of a triad sample by sample: the specific force at the
    /// reference point, ω̇, levelling and the centripetal mode, from a CSV of gyro and triad
    /// (and array) readings.
    Compensate(cmd::compensate::Args),
    /// Simulate a paper scenario (section 4) through the sensor models and write it as CSV.
    Simulate(cmd::simulate::Args),
    /// Place sensors: where N accelerometers go in an envelope and which way they point, to
    /// minimise the error of ω̇; writes the layout file (and an SVG of it).
    #[command(alias = "design")]
    Place(cmd::place::Args),
    /// Monte Carlo of the estimator: seeded trials of the sensor errors, the sample mean
    /// and covariance of its errors beside the analytic budget (--shard K/N: one part).
    Montecarlo(cmd::montecarlo::Args),
    /// Merge the partial results of a run split with --shard K/N into what the whole run
    /// writes.
    Merge(cmd::merge::Args),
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
        Command::Calibrate(args) => cmd::calibrate::run(args),
        Command::Compensate(args) => cmd::compensate::run(args),
        Command::Simulate(args) => cmd::simulate::run(args),
        Command::Place(args) => cmd::place::run(args),
        Command::Montecarlo(args) => cmd::montecarlo::run(args),
        Command::Merge(args) => cmd::merge::run(args),
    }
}

/// clap's error as one line: its first paragraph ([`report::clap_paragraph`]), with a
/// rejected value quoted within bounds ([`text::quote`]).
fn clap_message(e: &clap::Error) -> String {
    use clap::error::{ContextKind, ContextValue};
    if let (Some(ContextValue::String(arg)), Some(ContextValue::String(value))) = (
        e.get(ContextKind::InvalidArg),
        e.get(ContextKind::InvalidValue),
    ) && let Some(why) = std::error::Error::source(e)
    {
        return format!(
            "invalid value '{}' for '{arg}': {}",
            text::quote(value),
            report::one_line(&why.to_string())
        );
    }
    report::clap_paragraph(e)
}

fn main() -> ExitCode {
    leverarm_tools::interrupt::install();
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
                _ => fail(&leverarm_tools::Error::Usage(clap_message(&e)).into()),
            };
        }
    };
    match run(&cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => fail(&e),
    }
}

/// Print `e` as one bounded line on stderr and return its exit code. A stderr that cannot
/// be written (closed, full) does not change the exit code.
fn fail(e: &CliError) -> ExitCode {
    let line = text::cap(&report::one_line(&e.to_string()), MAX_MESSAGE_CHARS);
    report::print(&line, e.exit_code())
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
        let long = "7".repeat(100_000);
        let e = Cli::try_parse_from(["leverarm", "layout", "--preset", "config1", "--arm", &long])
            .unwrap_err();
        let m = clap_message(&e);
        assert!(
            m.starts_with("invalid value '7777") && m.contains("for '--arm <L>': "),
            "{m}"
        );
        assert!(m.len() < 300, "{m}");
    }
}
