//! `leverarm solve`: ω̇ (and, gyro-aided, f; fused, ω and f) sample by sample from a CSV of
//! readings.
//!
//! Input columns, found by name in the header (other columns are ignored, order is free):
//! `t` (optional, copied through), `wx,wy,wz` (rad/s, gyro-aided and fused with a gyro) or,
//! for a layout with gyro triads, their columns `g1x,g1y,g1z, …` (each in its chip's axes:
//! the calibrated triads are combined, clipped channels left out), `a1` … `aN` (m/s², the
//! readings of the layout's sensors in layout order; a calibrated layout's scales and biases
//! are undone before the estimator sees them). Output columns:
//! `t` (when the input has it), then
//!
//! | mode | columns |
//! |---|---|
//! | `gyro-free` | `wdx,wdy,wdz` (rad/s²) |
//! | `gyro-aided` | `wdx,wdy,wdz`, `fx,fy,fz` (m/s², specific force at the reference point) |
//! | `fused` | `wx,wy,wz` (the estimated rate, rad/s), `wdx,wdy,wdz`, `fx,fy,fz`, `converged`, `sign` |
//!
//! In fused mode `converged` is `true` when the sample is a converged maximum-likelihood
//! estimate with ω observable ([`leverarm::solve::FusedReport::is_ok`]); `false` flags a
//! sample that hit the iteration cap or fell back to the gyro-aided solution because ω was
//! not observable (no gyro channel in range and the array unable to resolve it). `sign` says
//! what fixed the sign of ω, which the array alone cannot: `gyro`, `saturated-gyro`,
//! `previous` or `unresolved` (the estimate may be −ω). Numbers are written in shortest
//! round-trip form ([`leverarm_tools::Num`]) through [`CsvOut`].
//!
//! The estimator is designed once; every row is then parsed into reused buffers and applied
//! with [`leverarm::solve::Estimator::estimate`] or, fused, the
//! [`leverarm::solve::FusedEstimator`] process (allocation-free, warm-started from the
//! previous sample). The output ([`Output`]) is never one of the inputs, and appears only
//! when the whole input has been read without error (a FIFO or device is written as the rows
//! come).

use crate::CliError;
use crate::array_input::{AccelInput, RateInput};
use crate::csv_in::Columns;
use crate::csv_in::CsvReader;
use crate::design::{DesignArgs, GyroArgs, ModeArg, fused_design};
use crate::layouts::LayoutArgs;
use crate::output::{CsvOut, Input, Output};
use leverarm::array::Layout;
use leverarm::prelude::Process;
use leverarm::solve::{DynEstimator, DynFusedEstimator, Mode};
use leverarm::solve::{FusedInput, FusedState, SignSource};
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
    /// The gyro of --mode fused.
    #[command(flatten)]
    pub gyro: GyroArgs,
    /// Input CSV with a header row: t (optional), wx,wy,wz (gyro-aided, fused with a gyro;
    /// or g1x,g1y,g1z,... for a layout with gyro triads), a1..aN.
    #[arg(long, value_name = "CSV")]
    pub input: PathBuf,
    /// Output CSV (default: stdout). A file is written atomically: it appears only on
    /// success; a FIFO or device is written as rows come. Never one of the inputs.
    #[arg(long, value_name = "CSV")]
    pub output: Option<PathBuf>,
}

/// The output: a file created atomically (never one of the inputs) or stdout.
fn output(args: &Args) -> Result<Output, CliError> {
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
    Output::create_or_stdout("--output", args.output.as_deref(), &inputs)
}

/// The error of a non-finite estimate at the current line.
fn not_finite<R: std::io::Read>(args: &Args, csv: &CsvReader<R>) -> CliError {
    CliError::Csv {
        path: args.input.clone(),
        line: Some(csv.line()),
        column: None,
        message: "the estimate is not finite (readings too large)".to_owned(),
    }
}

/// Run the solve.
///
/// # Errors
/// Layout and design errors (e.g. a layout that is not gyro-free identifiable: the message
/// suggests `--mode gyro-aided`), gyro options that do not fit the mode, CSV errors naming
/// line and column, an output that is an input, write errors.
pub fn run(args: &Args) -> Result<(), CliError> {
    args.gyro.check_unused(args.design.mode)?;
    if args.design.mode != ModeArg::Fused && args.gyro.gyro_noise.is_some() {
        return Err(CliError::option(
            "--gyro-noise",
            "only applies to --mode fused",
        ));
    }
    let source = args.layout.source()?;
    let layout = crate::layouts::load_layout(&source)?;
    // designed once, then applied to every row
    match args.design.mode {
        ModeArg::Fused => {
            let design = fused_design(&args.design, &args.gyro, &layout, &source)?;
            run_fused(args, &layout, design.estimator())
        }
        _ => run_linear(
            args,
            &layout,
            &args.design.design(&layout, &source)?.into_estimator(),
        ),
    }
}

/// The columns of the input that every mode reads: the (corrected) readings and the
/// optional time.
fn reading_and_time_columns<R: std::io::Read>(
    csv: &CsvReader<R>,
    layout: &Layout,
) -> Result<(AccelInput, Option<Columns>), CliError> {
    let accel = AccelInput::open(csv, layout)?;
    let time = csv.optional_columns(&["t"])?;
    Ok((accel, time))
}

fn run_linear(args: &Args, layout: &Layout, estimator: &DynEstimator<f64>) -> Result<(), CliError> {
    let mode = estimator.mode();

    let mut csv = CsvReader::open(&args.input)?;
    let (accel, time) = reading_and_time_columns(&csv, layout)?;
    let mut gyro = match mode {
        Mode::GyroFree => None,
        _ => Some(RateInput::open(
            &csv,
            layout,
            args.layout.layout.as_deref(),
        )?),
    };

    let out = output(args)?;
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
    let mut w = Vector3::zeros();
    let mut t = [0.0; 1];
    let mut row = [0.0; 7];
    while csv.next_record()? {
        accel.read(&csv, &mut a)?;
        if let Some(g) = &mut gyro {
            w = g.read(&csv, &args.input)?;
        }
        if let Some(c) = &time {
            csv.parse(c, &mut t)?;
        }
        let est = estimator.estimate(&a, &w);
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
            return Err(not_finite(args, &csv));
        }
        out.row(values, &[])?;
    }
    drop(csv);
    out.finish()
}

/// The `sign` column's word for how the sign of ω was decided.
fn sign_word(s: SignSource) -> &'static str {
    match s {
        SignSource::Gyro => "gyro",
        SignSource::SaturatedGyro => "saturated-gyro",
        SignSource::Previous => "previous",
        _ => "unresolved",
    }
}

fn run_fused(
    args: &Args,
    layout: &Layout,
    estimator: &DynFusedEstimator<f64>,
) -> Result<(), CliError> {
    let mut csv = CsvReader::open(&args.input)?;
    let (accel, time) = reading_and_time_columns(&csv, layout)?;
    let mut gyro = match estimator.gyros() {
        0 => None,
        _ => Some(RateInput::open(
            &csv,
            layout,
            args.layout.layout.as_deref(),
        )?),
    };

    let out = output(args)?;
    let mut header = Vec::with_capacity(12);
    if time.is_some() {
        header.push("t");
    }
    header.extend(["wx", "wy", "wz", "wdx", "wdy", "wdz", "fx", "fy", "fz"]);
    header.extend(["converged", "sign"]);
    let mut out = CsvOut::new(out, &header)?;

    let mut a = vec![0.0; accel.len()];
    let mut w = Vector3::zeros();
    let mut t = [0.0; 1];
    let mut row = [0.0; 10];
    let mut state = FusedState::default();
    while csv.next_record()? {
        accel.read(&csv, &mut a)?;
        if let Some(g) = &mut gyro {
            w = g.read(&csv, &args.input)?;
        }
        if let Some(c) = &time {
            csv.parse(c, &mut t)?;
        }
        let rate = [w];
        let gyro_readings = if gyro.is_some() { &rate[..] } else { &[] };
        let e = estimator.step(
            &mut state,
            FusedInput {
                readings: &a,
                gyro: gyro_readings,
            },
        );
        let mut k = 0;
        let mut push = |v: f64| {
            row[k] = v;
            k += 1;
        };
        if time.is_some() {
            push(t[0]);
        }
        let theta = [e.omega, e.angular_acceleration, e.force];
        theta.iter().flat_map(|v| v.iter()).for_each(|&v| push(v));
        let values = &row[..k];
        if values.iter().any(|v| !v.is_finite()) {
            return Err(not_finite(args, &csv));
        }
        let converged = if e.report.is_ok() { "true" } else { "false" };
        out.row(values, &[converged, sign_word(e.report.sign)])?;
    }
    drop(csv);
    out.finish()
}
