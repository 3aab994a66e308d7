//! `leverarm merge PARTS... --output OUT`: combine the partial results of a run split with
//! `--shard K/N` into what the run in one piece writes, byte for byte (`docs/scale-out.md`).
//!
//! Every part must be a partial result ([`leverarm_tools::shard::Partial`], format
//! [`FORMAT`](leverarm_tools::shard::FORMAT), read by [`read_part`]) of the same command with
//! the same options and shard count, and every shard must be there exactly once
//! ([`check_set`]); otherwise nothing is written and the error names the file and what
//! differs or the shards missing. A file that a killed shard left
//! (its hidden temporary file, empty or cut short) is not valid JSON and is refused.

use crate::CliError;
use crate::cmd::{montecarlo, place};
use crate::output::{Input, Output};
use leverarm_tools::shard::{Partial, ReadPartError, check_set, read_part};
use std::path::{Path, PathBuf};

/// The `command` of the paper reproduction's partial results, which `leverarm-paper merge`
/// merges (the published command line does not depend on the unpublished paper crate).
const PAPER_COMMAND: &str = "paper";

/// Options of `leverarm merge`.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// The partial results, one per shard, in any order.
    #[arg(value_name = "PARTS", required = true)]
    pub parts: Vec<PathBuf>,
    /// Where to write the merged result (what the command writes without --shard to its
    /// --output).
    #[arg(long, value_name = "FILE")]
    pub output: PathBuf,
    /// `place` parts: also draw the merged layout as SVG (as `place --svg`).
    #[arg(long, value_name = "FILE")]
    pub svg: Option<PathBuf>,
}

/// Read one partial result ([`read_part`]).
fn read(path: &Path) -> Result<Partial<serde_json::Value>, CliError> {
    read_part(path).map_err(|e| match e {
        ReadPartError::Io(source) => CliError::Read {
            what: "partial result",
            path: path.to_path_buf(),
            source,
        },
        e => CliError::compute(format!("merge: `{}` {e}", path.display())),
    })
}

/// Check the parts, merge them and write the result.
///
/// # Errors
/// Unreadable or malformed parts, parts of different runs, missing or repeated shards (each
/// naming the file or shard), an output that is one of the parts, write errors.
pub fn run(args: &Args) -> Result<(), CliError> {
    let inputs: Vec<Input<'_>> = args
        .parts
        .iter()
        .map(|path| Input {
            option: "PARTS",
            path,
        })
        .collect();
    let out = Output::create("--output", &args.output, &inputs)?;
    let svg_out = match &args.svg {
        Some(p) => Some(Output::create("--svg", p, &inputs)?),
        None => None,
    };
    let parts = args
        .parts
        .iter()
        .map(|p| Ok((p.clone(), read(p)?)))
        .collect::<Result<Vec<_>, CliError>>()?;
    let command = parts[0].1.command.clone();
    let options = parts[0].1.options.clone();
    let parts = check_set(parts)?;
    match command.as_str() {
        montecarlo::COMMAND => {
            if svg_out.is_some() {
                return Err(CliError::option(
                    "--svg",
                    "only applies to the parts of `place`",
                ));
            }
            let text = montecarlo::merge(parts)?;
            let mut out = out;
            out.emit(format_args!("{text}\n"))?;
            out.finish()
        }
        place::COMMAND => place::merge(options, parts, out, svg_out),
        PAPER_COMMAND => Err(CliError::compute(format!(
            "merge: `{}` is a partial result of the paper reproduction: merge its parts with \
             `leverarm-paper merge PARTS... --out DIR` (part of the workspace, not of this \
             command line)",
            args.parts[0].display()
        ))),
        other => Err(CliError::compute(format!(
            "merge: partial results of `{}` cannot be merged by this version",
            crate::text::quote(other)
        ))),
    }
}
