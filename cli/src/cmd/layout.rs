//! `leverarm layout`: print a layout as pretty JSON.
//!
//! With `--preset P --arm L` it prints the preset; with `--layout FILE` it re-reads a JSON or
//! TOML layout and prints it validated and normalised (unit axes), which also converts TOML to
//! JSON. The output reads back with `--layout` to the same layout, bit for bit.

use crate::CliError;
use crate::layouts::LayoutArgs;
use crate::output::Output;
use leverarm_tools::json::pretty;

/// Options of `leverarm layout`.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// Which layout.
    #[command(flatten)]
    pub layout: LayoutArgs,
}

/// Print the layout's JSON on stdout.
///
/// # Errors
/// Layout errors ([`LayoutArgs::load`]) or a failed write.
pub fn run(args: &Args) -> Result<(), CliError> {
    let layout = args.layout.load()?;
    let json = pretty(&layout)?;
    let mut out = Output::stdout();
    out.emit(format_args!("{json}\n"))?;
    out.finish()
}
