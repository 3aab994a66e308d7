//! `leverarm compensate`: the streaming lever-arm compensator
//! ([`leverarm::compensate::LeverArmCompensator`]) over a CSV of gyro and triad readings.
//!
//! Input columns, found by name (other columns are ignored, order is free): `t` (s), the gyro
//! `wx,wy,wz` (rad/s), the triad at `--lever-arm` `fx,fy,fz` (m/s²) and, with
//! `--tangential array`, the array readings `a1` … `aN` (m/s²). Output columns:
//! `t,fx,fy,fz,wdx,wdy,wdz,roll,pitch,centripetal_mode,status`: the specific force at the
//! reference point (m/s²), the ω̇ whose tangential term was subtracted (rad/s², zeros when
//! nothing was: `--tangential none`, or the differentiator's first row), levelling roll and
//! pitch on the output force in the `--body-axes` convention (eq. 3, rad), the centripetal mode
//! in force (`low-pass`, `mechanical`, `mechanical-low-pass`) and the row's status (`valid`, or
//! `warming-up` when the source had no ω̇ yet: the differentiator's first row).
//!
//! Defaults (`docs/cli.md` explains each choice): `--centripetal threshold` (the paper's
//! improved method), `--tangential array` when a layout is given, else `differentiate`;
//! `--tangential none` and `low-pass` are synonyms (nothing is subtracted; the strategy's
//! filter removes an oscillating tangential term); a Butterworth filter of `--order 2` at
//! `--cutoff` 0.5 Hz (or rate/10 when lower); `--gyro-error-bound` 0.2 °/s per axis,
//! `--trust-periods` 2 and `--max-period` 200 s for the threshold strategy; the array
//! estimator gyro-free when the
//! layout allows it, else gyro-aided (`--mode` forces one). The filters start settled at the
//! first row's `f − ω̇ × r − ω × (ω × r)`
//! ([`LeverArmCompensator::settle_and_step`]), so there is no start-up transient.
//!
//! Rows must be evenly spaced: every time step must be within ±50 % of `1/--rate` (the
//! filters and the differentiator assume uniform sampling; a gap or a wrong `--rate` is an
//! error naming the line). As in every command, a bad cell is an error naming its line and
//! column and the output appears only when the whole input has been processed.

use crate::CliError;
use crate::array_input::{correct, corrections};
use crate::csv_in::CsvReader;
use crate::design::{DesignArgs, ModeArg, reading_columns};
use crate::layouts::{LayoutArgs, LayoutSource};
use crate::options::{ACCEL_STD, CUTOFF, GYRO_STD, POSITION, SAMPLE_RATE, TIME_CONSTANT};
use crate::output::{CsvOut, Input, Output};
use leverarm::array::Layout;
use leverarm::centripetal::{
    BuildCentripetal, CentripetalStrategy, FrequencyThresholdConfig, LowPassConfig,
    MechanicalConfig, MechanicalLowPassConfig,
};
use leverarm::compensate::{CompensatorSample, LeverArmCompensator, SampleStatus};
use leverarm::correction::DynAccelCorrection;
use leverarm::error::ParameterError;
use leverarm::error::SolveError;
use leverarm::filter::LowPassSpec;
use leverarm::kinematics::BodyAxes;
use leverarm::prelude::*;
use leverarm::solve::DynEstimator;
use leverarm::solve::Mode;
use leverarm::stream::{SampleBounds, Stream};
use leverarm::tangential::{ArraySolved, BuildTangential, DifferentiatedConfig, LowPassOnlyConfig};
use leverarm_tools::Num;
use nalgebra::Vector3;
use std::path::PathBuf;

/// The default low-pass cutoff, Hz (lowered to rate/10 for slow inputs).
pub const DEFAULT_CUTOFF_HZ: f64 = 0.5;
/// The default Butterworth order.
pub const DEFAULT_ORDER: usize = 2;
/// The default gyro error bound, °/s per axis (the paper's gyro, §4.1).
pub const DEFAULT_GYRO_ERROR_BOUND_DEG_S: f64 = 0.2;
/// The default longest vibration period the threshold strategy tracks, s.
pub const DEFAULT_MAX_PERIOD_S: f64 = 200.0;
/// How far a time step may be from `1/rate`, relative.
pub const TIME_STEP_TOLERANCE: f64 = 0.5;

/// `--centripetal`: how the centripetal term is removed (paper §2.1, §2.2, §3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum CentripetalArg {
    /// Low-pass filter the reading (§2.1); leaves the DC of eq. 8.
    LowPass,
    /// Subtract ω_g × (ω_g × r) with the gyro rate (§2.2); no filter.
    Mechanical,
    /// Both: subtract, then low-pass filter.
    MechanicalLowPass,
    /// The paper's improved method (§3): low-pass below the derived frequency threshold,
    /// mechanical + low-pass above it, switching on the vibration estimated from the gyro.
    #[default]
    Threshold,
}

/// `--tangential`: where the ω̇ of the tangential term comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum TangentialArg {
    /// Subtract nothing; the centripetal strategy's low-pass filter removes an oscillating
    /// tangential term (a synonym of `low-pass`).
    None,
    /// Subtract nothing (a synonym of `none`: the name of the paper's §2.1 method).
    LowPass,
    /// Difference the gyro rate (eq. 9; noise variance 2Q/ΔT², eq. 11).
    Differentiate,
    /// Solve ω̇ from the accelerometer array of the layout (eq. 24, 26, general solver).
    Array,
}

/// `--body-axes`: how the body axes are named, for the roll and pitch columns.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum BodyAxesArg {
    /// The paper's frame (eq. 6): x right, y forward, z up.
    #[default]
    RightForwardUp,
    /// The aerospace FRD frame: x forward, y right, z down (NED navigation frame).
    ForwardRightDown,
}

impl BodyAxesArg {
    fn axes(self) -> BodyAxes {
        match self {
            BodyAxesArg::RightForwardUp => BodyAxes::RightForwardUp,
            BodyAxesArg::ForwardRightDown => BodyAxes::ForwardRightDown,
        }
    }
}

/// The array estimator's mode in `compensate` (the fused estimate is `solve`'s).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ArrayModeArg {
    /// Accelerometers only; f and the centripetal terms are nuisance parameters.
    GyroFree,
    /// The gyro's ω removes the centripetal terms; f and ω̇ are estimated.
    GyroAided,
}

impl From<ArrayModeArg> for ModeArg {
    fn from(m: ArrayModeArg) -> Self {
        match m {
            ArrayModeArg::GyroFree => ModeArg::GyroFree,
            ArrayModeArg::GyroAided => ModeArg::GyroAided,
        }
    }
}

/// Options of `leverarm compensate`.
///
/// The layout options are those of every command ([`LayoutArgs`]), made optional here: a
/// layout is needed only for `--tangential array`.
#[derive(Debug, Clone, clap::Args)]
#[command(mut_group("layout_source", |g| g.required(false)))]
pub struct Args {
    /// Lever arm r of the triad from the reference point, m, each in [-1000, 1000]. Negative
    /// values: --lever-arm=-1,0,0 (or --lever-arm -1,0,0).
    #[arg(long, value_name = "RX,RY,RZ", value_parser = |s: &str| POSITION.parse_vec3(s), allow_hyphen_values = true)]
    pub lever_arm: Vector3<f64>,
    /// Sample rate of the input, Hz, in [0.001, 1e7] (the rows must be 1/rate apart).
    #[arg(long, value_name = "HZ", value_parser = |s: &str| SAMPLE_RATE.parse(s), allow_hyphen_values = true)]
    pub rate: f64,
    /// How the centripetal term ω × (ω × r) is removed.
    #[arg(long, value_enum, default_value_t = CentripetalArg::Threshold)]
    pub centripetal: CentripetalArg,
    /// Where ω̇ for the tangential term ω̇ × r comes from (default: array with a layout,
    /// else differentiate; none and low-pass are synonyms).
    #[arg(long, value_enum)]
    pub tangential: Option<TangentialArg>,
    /// Low-pass cutoff, Hz, below rate/2 (default 0.5, or rate/10 when lower; not with
    /// --centripetal mechanical).
    #[arg(long, value_name = "HZ", value_parser = |s: &str| CUTOFF.parse(s), allow_hyphen_values = true)]
    pub cutoff: Option<f64>,
    /// Butterworth filter order, 1–8 (default 2; not with --centripetal mechanical).
    #[arg(long, value_name = "N", value_parser = parse_order, allow_hyphen_values = true)]
    pub order: Option<usize>,
    /// Bound on the gyro error per axis, rad/s, from which the threshold is derived
    /// in [0, 100] (default 0.2 °/s = 0.0034906585; --centripetal threshold only).
    #[arg(long, value_name = "RAD_S", value_parser = |s: &str| GYRO_STD.parse(s), allow_hyphen_values = true)]
    pub gyro_error_bound: Option<f64>,
    /// Vibration periods of agreeing length the threshold strategy measures before it trusts
    /// its estimate and decides, 1–8 (default 2; mechanical + low-pass until then;
    /// --centripetal threshold only).
    #[arg(long, value_name = "N", value_parser = parse_trust_periods, allow_hyphen_values = true)]
    pub trust_periods: Option<u32>,
    /// The longest vibration period the threshold strategy tracks, s, at least 4/rate
    /// (default 200; --centripetal threshold only).
    #[arg(long, value_name = "S", value_parser = |s: &str| TIME_CONSTANT.parse(s), allow_hyphen_values = true)]
    pub max_period: Option<f64>,
    /// How the body axes are named, for the roll and pitch columns (default right-forward-up,
    /// the paper's frame).
    #[arg(long, value_enum, default_value_t = BodyAxesArg::RightForwardUp)]
    pub body_axes: BodyAxesArg,
    /// The accelerometer array (--tangential array only).
    #[command(flatten)]
    pub layout: LayoutArgs,
    /// Array estimator mode (default: gyro-free when the layout allows it, else gyro-aided;
    /// --tangential array only).
    #[arg(long, value_enum)]
    pub mode: Option<ArrayModeArg>,
    /// Accelerometer white-noise std of the array, m/s², for sensors without their own
    /// noise_std, in [1e-12, 10000] (default 1e-4 g; --tangential array only).
    #[arg(long, value_name = "SIGMA", value_parser = |s: &str| ACCEL_STD.parse(s), allow_hyphen_values = true)]
    pub accel_noise: Option<f64>,
    /// Input CSV with a header row: t, wx,wy,wz, fx,fy,fz and, with --tangential array,
    /// a1..aN.
    #[arg(long, value_name = "CSV")]
    pub input: PathBuf,
    /// Output CSV (default: stdout). A file is written atomically: it appears only on
    /// success; a FIFO or device is written as rows come. Never one of the inputs.
    #[arg(long, value_name = "CSV")]
    pub output: Option<PathBuf>,
}

/// clap value parser: a filter order, an integer in 1..=8.
///
/// # Errors
/// A message saying why `s` is not one.
pub fn parse_order(s: &str) -> Result<usize, String> {
    let t = s.trim();
    match t.parse::<usize>() {
        Ok(n) if (1..=leverarm::filter::MAX_ORDER).contains(&n) => Ok(n),
        _ => Err(format!("must be an integer from 1 to 8, got {t}")),
    }
}

/// clap value parser: `--trust-periods`, an integer in 1..=8.
///
/// # Errors
/// A message saying why `s` is not one.
pub fn parse_trust_periods(s: &str) -> Result<u32, String> {
    let t = s.trim();
    match t.parse::<u32>() {
        Ok(n) if (1..=leverarm::centripetal::MAX_TRUST_PERIODS).contains(&n) => Ok(n),
        _ => Err(format!(
            "must be an integer from 1 to 8, got {}",
            crate::text::cap(t, 40)
        )),
    }
}

fn only(option: &'static str, what: &str) -> CliError {
    CliError::option(option, format!("only applies to {what}"))
}

fn option(option: &'static str, e: impl std::fmt::Display) -> CliError {
    CliError::option(option, e.to_string())
}

/// The source of ω̇, resolved from the options.
enum Source {
    None,
    Differentiate,
    /// The array's estimator, and the correction of its readings (a calibrated layout).
    Array(Box<DynEstimator<f64>>, Option<DynAccelCorrection<f64>>),
}

impl Args {
    /// The tangential source the options name (default: array with a layout, else
    /// differentiate).
    pub fn tangential(&self) -> TangentialArg {
        self.tangential.unwrap_or(if self.has_layout() {
            TangentialArg::Array
        } else {
            TangentialArg::Differentiate
        })
    }

    /// Whether a layout option is given.
    pub fn has_layout(&self) -> bool {
        self.layout.is_given()
    }

    /// The low-pass cutoff, Hz.
    pub fn cutoff(&self) -> f64 {
        self.cutoff
            .unwrap_or_else(|| DEFAULT_CUTOFF_HZ.min(self.rate / 10.0))
    }

    /// Check that no option is given that the chosen methods would ignore.
    fn check_combination(&self) -> Result<(), CliError> {
        let array = self.tangential() == TangentialArg::Array;
        if !array {
            if self.has_layout() {
                let flag = if self.layout.layout.is_some() {
                    "--layout"
                } else {
                    "--preset"
                };
                return Err(only(flag, "--tangential array"));
            }
            if self.mode.is_some() {
                return Err(only("--mode", "--tangential array"));
            }
            if self.accel_noise.is_some() {
                return Err(only("--accel-noise", "--tangential array"));
            }
        } else if !self.has_layout() {
            return Err(CliError::option(
                "--tangential",
                "array needs a layout: --layout FILE or --preset P --arm L",
            ));
        }
        if self.centripetal == CentripetalArg::Mechanical {
            let filtering = "a filtering --centripetal (low-pass, mechanical-low-pass, threshold)";
            if self.cutoff.is_some() {
                return Err(only("--cutoff", filtering));
            }
            if self.order.is_some() {
                return Err(only("--order", filtering));
            }
        }
        if self.centripetal != CentripetalArg::Threshold {
            if self.gyro_error_bound.is_some() {
                return Err(only("--gyro-error-bound", "--centripetal threshold"));
            }
            if self.trust_periods.is_some() {
                return Err(only("--trust-periods", "--centripetal threshold"));
            }
            if self.max_period.is_some() {
                return Err(only("--max-period", "--centripetal threshold"));
            }
        }
        self.check_against_rate()
    }

    /// The values that `--rate` bounds, checked here so that the message names the option
    /// the user gave: `--cutoff` below half the rate, `--max-period` at least four sample
    /// intervals, and `--rate` itself when a default no longer fits it.
    fn check_against_rate(&self) -> Result<(), CliError> {
        let rate = self.rate;
        if let Some(c) = self.cutoff
            && c >= rate / 2.0
        {
            return Err(option(
                "--cutoff",
                format!(
                    "must be below half of --rate {} Hz (Nyquist, {} Hz), got {}",
                    Num(rate),
                    short(rate / 2.0),
                    Num(c)
                ),
            ));
        }
        if self.centripetal == CentripetalArg::Threshold {
            let min = 4.0 / rate;
            match self.max_period {
                Some(t) if t < min => {
                    return Err(option(
                        "--max-period",
                        format!(
                            "must be at least four sample intervals, 4/--rate = {} s, got {}",
                            short(min),
                            Num(t)
                        ),
                    ));
                }
                None if DEFAULT_MAX_PERIOD_S < min => {
                    return Err(option(
                        "--rate",
                        format!(
                            "at {} Hz the threshold strategy needs --max-period of at least \
                             4/rate = {} s, above its default {DEFAULT_MAX_PERIOD_S} s: give \
                             --max-period (or another --centripetal)",
                            Num(rate),
                            short(min)
                        ),
                    ));
                }
                _ => {}
            }
        }
        Ok(())
    }

    fn low_pass(&self) -> Result<LowPassSpec, CliError> {
        LowPassSpec::new(self.order.unwrap_or(DEFAULT_ORDER), self.cutoff())
            .map_err(parameter_error)
    }

    /// The array estimator: `--mode` if given, else gyro-free when the layout allows it and
    /// gyro-aided otherwise.
    fn estimator(
        &self,
        layout: &Layout,
        source: &LayoutSource,
    ) -> Result<DynEstimator<f64>, CliError> {
        let design = |mode: ModeArg| {
            DesignArgs {
                mode,
                accel_noise: self.accel_noise,
            }
            .design(layout, source)
        };
        let d = match self.mode {
            Some(m) => design(m.into())?,
            None => match design(ModeArg::GyroFree) {
                Err(CliError::Solve(SolveError::NotIdentifiable { observability }))
                    if observability.mode == Mode::GyroFree =>
                {
                    design(ModeArg::GyroAided)?
                }
                other => other?,
            },
        };
        Ok(d.into_estimator())
    }
}

/// Run the compensation.
///
/// # Errors
/// Option errors (contradicting or inapplicable options, a cutoff above Nyquist, ...),
/// layout and design errors, CSV errors naming line and column, write errors.
pub fn run(args: &Args) -> Result<(), CliError> {
    args.check_combination()?;
    let source = match args.tangential() {
        TangentialArg::None | TangentialArg::LowPass => Source::None,
        TangentialArg::Differentiate => Source::Differentiate,
        TangentialArg::Array => {
            let source = args.layout.source()?;
            let layout = crate::layouts::load_layout(&source)?;
            let estimator = args.estimator(&layout, &source)?;
            Source::Array(Box::new(estimator), corrections(&layout))
        }
    };
    match args.centripetal {
        CentripetalArg::LowPass => with_source(args, LowPassConfig::new(args.low_pass()?), source),
        CentripetalArg::Mechanical => with_source(args, MechanicalConfig, source),
        CentripetalArg::MechanicalLowPass => {
            with_source(args, MechanicalLowPassConfig::new(args.low_pass()?), source)
        }
        CentripetalArg::Threshold => {
            let bound = args
                .gyro_error_bound
                .unwrap_or(DEFAULT_GYRO_ERROR_BOUND_DEG_S.to_radians());
            let mut cfg = FrequencyThresholdConfig::new(args.low_pass()?, Vector3::repeat(bound));
            if let Some(n) = args.trust_periods {
                cfg.trust_periods = n;
            }
            cfg.max_period = args.max_period.unwrap_or(DEFAULT_MAX_PERIOD_S);
            with_source(args, cfg, source)
        }
    }
}

/// A library parameter error as an option error naming the flag the user gave.
fn parameter_error(e: ParameterError) -> CliError {
    let flag = match e.field {
        "lever_arm" => "--lever-arm",
        "sample_rate" => "--rate",
        "order" => "--order",
        "cutoff" => "--cutoff",
        "gyro_error_bound" => "--gyro-error-bound",
        "trust_periods" => "--trust-periods",
        "max_period" => "--max-period",
        _ => "--centripetal",
    };
    option(flag, e)
}

fn with_source<C: BuildCentripetal<f64>>(
    args: &Args,
    strategy: C,
    source: Source,
) -> Result<(), CliError> {
    let stream = Stream::new(args.lever_arm, args.rate).map_err(parameter_error)?;
    fn build<C, S>(
        stream: Stream<f64>,
        c: C,
        s: S,
    ) -> Result<LeverArmCompensator<f64, C::Strategy, S::Source>, CliError>
    where
        C: BuildCentripetal<f64>,
        S: BuildTangential<f64>,
    {
        LeverArmCompensator::new(stream, c, s).map_err(parameter_error)
    }
    match source {
        Source::None => run_stream(args, &build(stream, strategy, LowPassOnlyConfig)?, None),
        Source::Differentiate => {
            run_stream(args, &build(stream, strategy, DifferentiatedConfig)?, None)
        }
        Source::Array(est, correction) => {
            let array = ArraySolved::new(*est).map_err(|e| option("--layout", e))?;
            run_stream(args, &build(stream, strategy, array)?, correction)
        }
    }
}

/// The output header.
pub const HEADER: &str = "t,fx,fy,fz,wdx,wdy,wdz,roll,pitch,centripetal_mode,status";

/// Which readings of a sample are beyond the stream's bounds, for the message.
fn out_of_bounds(bounds: &SampleBounds, sample: &CompensatorSample<'_, f64>) -> String {
    if !bounds.admits_rate(&sample.gyro) {
        format!(
            "a gyro rate is beyond ±{} rad/s, the largest rate the compensator accepts",
            Num(bounds.max_rate)
        )
    } else {
        format!(
            "a specific-force reading is beyond ±{} m/s², the largest the compensator accepts",
            Num(bounds.max_specific_force)
        )
    }
}

/// Read, compensate and write every row, the array readings corrected first for a
/// calibrated layout's scales and biases.
fn run_stream<C, S>(
    args: &Args,
    comp: &LeverArmCompensator<f64, C, S>,
    correction: Option<DynAccelCorrection<f64>>,
) -> Result<(), CliError>
where
    C: CentripetalStrategy<f64>,
    S: TangentialSource<f64>,
{
    let n = comp.array_len();
    let mut csv = CsvReader::open(&args.input)?;
    let mut names: Vec<String> = ["t", "wx", "wy", "wz", "fx", "fy", "fz"]
        .map(str::to_owned)
        .to_vec();
    names.extend(reading_columns(n));
    // one call, so that a message names every missing column
    let columns = csv.columns(&names)?;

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
    let mut out = CsvOut::new(out, &HEADER.split(',').collect::<Vec<_>>())?;
    let mut state = comp.init();
    let mut row = vec![0.0; 7 + n];
    let mut previous_t: Option<f64> = None;
    let step = 1.0 / args.rate;
    let csv_error = |csv: &CsvReader<_>, column: Option<&str>, message: String| CliError::Csv {
        path: args.input.clone(),
        line: Some(csv.line()),
        column: column.map(str::to_owned),
        message,
    };
    while csv.next_record()? {
        csv.parse(&columns, &mut row)?;
        let t = row[0];
        let w = Vector3::new(row[1], row[2], row[3]);
        let f = Vector3::new(row[4], row[5], row[6]);
        if let Some(p) = previous_t
            && ((t - p) - step).abs() > TIME_STEP_TOLERANCE * step
        {
            return Err(csv_error(
                &csv,
                Some("t"),
                format!(
                    "time step {} s does not match --rate {} Hz (1/rate = {} s, ±50 %): \
                     rows must be evenly spaced",
                    short(t - p),
                    short(args.rate),
                    short(step)
                ),
            ));
        }
        correct(&correction, &mut row[7..]);
        let sample = CompensatorSample::new(w, f, &row[7..]);
        // every cell is finite (the reader checks); beyond the stream's bounds a sample
        // would be dropped: refuse it instead, naming the line
        if !comp.admits(&sample) {
            return Err(csv_error(
                &csv,
                None,
                out_of_bounds(comp.stream().bounds(), &sample),
            ));
        }
        let o = match previous_t {
            None => comp.settle_and_step(&mut state, sample),
            Some(_) => comp.step(&mut state, sample),
        };
        previous_t = Some(t);
        debug_assert_ne!(o.status, SampleStatus::Dropped);
        let wd = o.angular_acceleration.unwrap_or_else(Vector3::zeros);
        let level = o.level(args.body_axes.axes());
        let mode = o.mode.to_string();
        out.row(
            &[
                t,
                o.force.x,
                o.force.y,
                o.force.z,
                wd.x,
                wd.y,
                wd.z,
                level.roll,
                level.pitch,
            ],
            &[mode.as_str(), o.status.as_str()],
        )?;
    }
    drop(csv);
    out.finish()
}

/// `x` to 6 significant digits, for messages (`0.010000000000000009` reads `0.01`).
fn short(x: f64) -> Num {
    Num(format!("{x:.5e}").parse().unwrap_or(x))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn order_parser() {
        assert_eq!(parse_order("4"), Ok(4));
        for bad in ["0", "9", "-1", "2.5", "x", ""] {
            assert!(parse_order(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn header_has_the_issue_columns() {
        assert_eq!(HEADER.split(',').count(), 11);
    }

    #[test]
    fn trust_periods_parser() {
        assert_eq!(parse_trust_periods("3"), Ok(3));
        for bad in ["0", "9", "-1", "2.5", "x", ""] {
            assert!(parse_trust_periods(bad).is_err(), "{bad}");
        }
    }
}
