//! `leverarm solve`: ω̇ (and, gyro-aided, f) sample by sample from a CSV of readings.
//!
//! Input columns, found by name in the header (other columns are ignored, order is free):
//! `t` (optional, copied through), `wx,wy,wz` (rad/s, gyro-aided only), `a1` … `aN` (m/s², the
//! readings of the layout's sensors in layout order). Output columns: `t` (when the input has
//! it), `wdx,wdy,wdz` (rad/s²) and, gyro-aided, `fx,fy,fz` (m/s², specific force at the
//! reference point). Numbers are written in shortest round-trip form ([`Num`]).
//!
//! The estimator is designed once; every row is then parsed into reused buffers and applied
//! with [`leverarm::solve::Estimator::estimate`] (allocation-free). Output goes to a temporary
//! file (or an in-memory buffer for stdout) that appears only when the whole input has been
//! read without error.

use crate::CliError;
use crate::io::{CsvReader, DesignArgs, LayoutArgs, Output, reading_columns, write_row};
use leverarm::Mode;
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
    /// Output CSV (default: stdout). Written atomically: it appears only on success.
    #[arg(long, value_name = "CSV")]
    pub output: Option<PathBuf>,
}

/// Run the solve.
///
/// # Errors
/// Layout and design errors (e.g. a layout that is not gyro-free identifiable: the message
/// suggests `--mode gyro-aided`), CSV errors naming line and column, write errors.
pub fn run(args: &Args) -> Result<(), CliError> {
    let layout = args.layout.load()?;
    let design = args.design.design(&layout)?;
    let estimator = design.estimator();
    let mode = estimator.mode();

    let mut csv = CsvReader::open(&args.input)?;
    let accel = csv.columns(&reading_columns(layout.sensors().len()))?;
    let gyro = match mode {
        Mode::GyroAided => Some(csv.columns(&["wx", "wy", "wz"])?),
        Mode::GyroFree => None,
    };
    let time = csv.optional_columns(&["t"])?;

    let mut out = Output::create(args.output.as_deref())?;
    let mut header = Vec::with_capacity(7);
    if time.is_some() {
        header.push("t");
    }
    header.extend(["wdx", "wdy", "wdz"]);
    if mode == Mode::GyroAided {
        header.extend(["fx", "fy", "fz"]);
    }
    out.emit(format_args!("{}\n", header.join(",")))?;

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
        write_row(&mut out, values).map_err(|e| out.error(e))?;
    }
    drop(csv);
    out.finish()
}
