//! `leverarm solve`: ω̇ (and, gyro-aided, f) sample by sample from a CSV of readings.
//!
//! Input columns, found by name in the header (other columns are ignored, order is free):
//! `t` (optional, copied through), `wx,wy,wz` (rad/s, gyro-aided only), `a1` … `aN` (m/s², the
//! readings of the layout's sensors in layout order). Output columns: `t` (when the input has
//! it), `wdx,wdy,wdz` (rad/s²) and, gyro-aided, `fx,fy,fz` (m/s², specific force at the
//! reference point). Numbers are written in shortest round-trip form
//! ([`crate::num::Num`]) through [`CsvOut`].
//!
//! The estimator is designed once; every row is then parsed into reused buffers and applied
//! with [`leverarm::solve::Estimator::estimate`] (allocation-free). The output ([`Output`]) is
//! never one of the inputs, and appears only when the whole input has been read without error
//! (a FIFO or device is written as the rows come).

use crate::CliError;
use crate::csv_in::CsvReader;
use crate::design::{DesignArgs, reading_columns};
use crate::layouts::LayoutArgs;
use crate::output::{CsvOut, Input, Output};
use leverarm::Mode;
use leverarm::solve::Estimator;
use nalgebra::Vector3;
use std::path::PathBuf;

/// Options of `leverarm solve`.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// Which layout.
    #[command(flatten)]
    pub layout: LayoutArgs,
    /// How to design the estimator.
    #[command(flatten)]
    pub design: DesignArgs,
    /// Input CSV with a header row: t (optional), wx,wy,wz (gyro-aided), a1..aN.
    #[arg(long, value_name = "CSV")]
    pub input: PathBuf,
    /// Output CSV (default: stdout). A file is written atomically: it appears only on
    /// success; a FIFO or device is written as rows come. Never one of the inputs.
    #[arg(long, value_name = "CSV")]
    pub output: Option<PathBuf>,
}

/// The estimator of the options' layout and mode.
fn estimator(args: &Args) -> Result<Estimator<f64>, CliError> {
    let source = args.layout.source()?;
    let layout = crate::layouts::load_layout(&source)?;
    Ok(args.design.design(&layout, &source)?.into_estimator())
}

/// Run the solve.
///
/// # Errors
/// Layout and design errors (e.g. a layout that is not gyro-free identifiable: the message
/// suggests `--mode gyro-aided`), CSV errors naming line and column, an output that is an
/// input, write errors.
pub fn run(args: &Args) -> Result<(), CliError> {
    let estimator = estimator(args)?;
    let mode = estimator.mode();

    let mut csv = CsvReader::open(&args.input)?;
    let accel = csv.columns(&reading_columns(estimator.sensors()))?;
    let gyro = match mode {
        Mode::GyroFree => None,
        _ => Some(csv.columns(&["wx", "wy", "wz"])?),
    };
    let time = csv.optional_columns(&["t"])?;

    let mut inputs = vec![Input {
        option: "--input",
        path: &args.input,
    }];
    if let Some(l) = &args.layout.layout {
        inputs.push(Input {
            option: "--layout",
            path: l,
        });
    }
    let out = Output::create_or_stdout("--output", args.output.as_deref(), &inputs)?;
    let mut header = Vec::with_capacity(7);
    if time.is_some() {
        header.push("t");
    }
    header.extend(["wdx", "wdy", "wdz"]);
    if mode == Mode::GyroAided {
        header.extend(["fx", "fy", "fz"]);
    }
    let mut out = CsvOut::new(out, &header)?;

    let mut a = vec![0.0; accel.len()];
    let mut w = [0.0; 3];
    let mut t = [0.0; 1];
    let mut row = [0.0; 7];
    while csv.next_record()? {
        csv.parse(&accel, &mut a)?;
        if let Some(g) = &gyro {
            csv.parse(g, &mut w)?;
        }
        if let Some(c) = &time {
            csv.parse(c, &mut t)?;
        }
        let est = estimator.estimate(&a, &Vector3::from(w));
        let mut k = 0;
        let mut push = |v: f64| {
            row[k] = v;
            k += 1;
        };
        if time.is_some() {
            push(t[0]);
        }
        est.angular_acceleration.iter().for_each(|&v| push(v));
        if let Some(f) = est.force {
            f.iter().for_each(|&v| push(v));
        }
        let values = &row[..k];
        if values.iter().any(|v| !v.is_finite()) {
            return Err(CliError::Csv {
                path: args.input.clone(),
                line: Some(csv.line()),
                column: None,
                message: "the estimate is not finite (readings too large)".to_owned(),
            });
        }
        out.row(values, &[])?;
    }
    drop(csv);
    out.finish()
}
