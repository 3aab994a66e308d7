//! `leverarm-mimu4444 --data DIR --out OUT`: the MIMU4444 logs read, converted to the
//! `leverarm calibrate` command's CSV and nominal layout, calibrated, cross-validated and
//! diagnosed, into `OUT` (`mimu4444/README.md`).

use clap::Parser;
use leverarm_mimu4444::{MimuError, RunOptions, run};
use leverarm_tools::report;
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

/// Calibrate the MIMU4444 logs with the leverarm library and report.
#[derive(Debug, Clone, Parser)]
#[command(name = "leverarm-mimu4444", version)]
struct Args {
    /// The data directory: exp_1.bin … exp_4.bin and IMU_positions.csv.
    #[arg(long, value_name = "DIR")]
    data: PathBuf,
    /// Directory for report.md, summary.json, the figures, the CSV logs and the layouts;
    /// created if it does not exist (its parent must), files of the same names replaced.
    #[arg(long, value_name = "OUT")]
    out: PathBuf,
    /// Leave out the four CSV logs (about 36 MB each).
    #[arg(long)]
    no_csv: bool,
}

fn main() -> ExitCode {
    leverarm_tools::interrupt::install();
    let args = match Args::try_parse() {
        Ok(a) => a,
        Err(e) => {
            use clap::error::ErrorKind;
            if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) {
                let _ = e.print();
                return ExitCode::SUCCESS;
            }
            return fail(&leverarm_tools::Error::Usage(report::clap_paragraph(&e)).into());
        }
    };
    let options = RunOptions {
        data: args.data,
        out: args.out,
        csv: !args.no_csv,
    };
    match run(&options) {
        Ok((summary, dest)) => {
            let text = format!(
                "leverarm-mimu4444: {} logs calibrated, report in {} ({:.1} s)\n",
                summary.reads.len(),
                dest.join("report.md").display(),
                summary.elapsed_s
            );
            let mut out = std::io::stdout().lock();
            match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
                Ok(()) => ExitCode::SUCCESS,
                Err(source) => fail(&MimuError::Write {
                    path: PathBuf::from("stdout"),
                    source,
                }),
            }
        }
        Err(e) => fail(&e),
    }
}

/// Print `e` as one line on stderr and return its exit code.
fn fail(e: &MimuError) -> ExitCode {
    report::print(&report::one_line(&e.to_string()), e.exit_code())
}
