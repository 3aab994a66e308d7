//! `leverarm compensate`: the streaming lever-arm compensator
//! ([`leverarm::compensate::LeverArmCompensator`]) over a CSV of gyro and triad readings.
//!
//! Input columns, found by name (other columns are ignored, order is free): `t` (s), the gyro
//! `wx,wy,wz` (rad/s), the triad at `--lever-arm` `fx,fy,fz` (m/s²) and, with
//! `--tangential array`, the array readings `a1` … `aN` (m/s²). Output columns:
//! `t,fx,fy,fz,wdx,wdy,wdz,roll,pitch,centripetal_mode`: the specific force at the reference
//! point (m/s²), the ω̇ whose tangential term was subtracted (rad/s², zeros for
//! `--tangential none`), levelling roll and pitch on the output force (eq. 3, rad), and the
//! centripetal mode in force (`low-pass`, `mechanical`, `mechanical-low-pass`).
//!
//! Defaults (`docs/cli.md` explains each choice): `--centripetal threshold` (the paper's
//! improved method), `--tangential array` when a layout is given, else `differentiate`;
//! `--tangential none` and `low-pass` are synonyms (nothing is subtracted; the strategy's
//! filter removes an oscillating tangential term); a Butterworth filter of `--order 2` at
//! `--cutoff` 0.5 Hz (or rate/10 when lower); `--gyro-error-bound` 0.2 °/s per axis,
//! `--trust-periods` 2 and `--max-period` 200 s for the threshold strategy (it starts in
//! mechanical + low-pass and decides after that many vibration periods); the array estimator
//! gyro-free when the
//! layout allows it, else gyro-aided (`--mode` forces one). The filters start settled at the
//! first row's `f − ω̇ × r − ω × (ω × r)`
//! ([`LeverArmCompensator::settle_and_step`]), so there is no start-up transient.
//!
//! Rows must be evenly spaced: every time step must be within ±50 % of `1/--rate` (the
//! filters and the differentiator assume uniform sampling; a gap or a wrong `--rate` is an
//! error naming the line). As in every command, a bad cell is an error naming its line and
//! column and the output appears only when the whole input has been processed.

use crate::CliError;
use crate::io::{
    CsvReader, DesignArgs, LayoutArgs, ModeArg, Num, Output, parse_non_negative, parse_positive,
    parse_vec3, reading_columns,
};
use leverarm::CompensateError;
use leverarm::array::Layout;
use leverarm::centripetal::{
    CentripetalStrategy, FrequencyThreshold, FrequencyThresholdConfig, LowPass, Mechanical,
    MechanicalLowPass, StrategyError,
};
use leverarm::compensate::{CompensatorSample, LeverArmCompensator};
use leverarm::filter::{ButterworthLowPass, FilterError};
use leverarm::solve::Estimator;
use leverarm::tangential::{ArraySolved, Differentiated, LowPassOnly, TangentialSource};
use leverarm::{Mode, SolveError};
use nalgebra::Vector3;
use std::io::Write;
use std::path::PathBuf;

/// The default low-pass cutoff, Hz (lowered to rate/10 for slow inputs).
pub const DEFAULT_CUTOFF_HZ: f64 = 0.5;
/// The default Butterworth order.
pub const DEFAULT_ORDER: usize = 2;
/// The default gyro error bound, °/s per axis (the paper's gyro, §4.1).
pub const DEFAULT_GYRO_ERROR_BOUND_DEG_S: f64 = 0.2;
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

/// Options of `leverarm compensate`.
///
/// The layout options are those of every command ([`LayoutArgs`]), made optional here: a
/// layout is needed only for `--tangential array`.
#[derive(Debug, Clone, clap::Args)]
#[command(mut_group("layout_source", |g| g.required(false)))]
pub struct Args {
    /// Lever arm r of the triad from the reference point, m. Negative values:
    /// --lever-arm=-1,0,0 (or --lever-arm -1,0,0).
    #[arg(long, value_name = "RX,RY,RZ", value_parser = parse_vec3, allow_hyphen_values = true)]
    pub lever_arm: Vector3<f64>,
    /// Sample rate of the input, Hz (the rows must be 1/rate apart).
    #[arg(long, value_name = "HZ", value_parser = parse_positive, allow_hyphen_values = true)]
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
    #[arg(long, value_name = "HZ", value_parser = parse_positive, allow_hyphen_values = true)]
    pub cutoff: Option<f64>,
    /// Butterworth filter order, 1–8 (default 2; not with --centripetal mechanical).
    #[arg(long, value_name = "N", value_parser = parse_order, allow_hyphen_values = true)]
    pub order: Option<usize>,
    /// Bound on the gyro error per axis, rad/s, from which the threshold is derived
    /// (default 0.2 °/s = 0.0034906585; --centripetal threshold only).
    #[arg(long, value_name = "RAD_S", value_parser = parse_non_negative, allow_hyphen_values = true)]
    pub gyro_error_bound: Option<f64>,
    /// Vibration periods of agreeing length the threshold strategy measures before it
    /// trusts its estimate and decides, 1–8 (default 2; mechanical + low-pass until then;
    /// --centripetal threshold only).
    #[arg(long, value_name = "N", allow_hyphen_values = true)]
    pub trust_periods: Option<u32>,
    /// The longest vibration period the threshold strategy tracks, s, at least 4/rate
    /// (default 200; --centripetal threshold only).
    #[arg(long, value_name = "S", value_parser = parse_positive, allow_hyphen_values = true)]
    pub max_period: Option<f64>,
    /// The accelerometer array (--tangential array only).
    #[command(flatten)]
    pub layout: LayoutArgs,
    /// Array estimator mode (default: gyro-free when the layout allows it, else gyro-aided;
    /// --tangential array only).
    #[arg(long, value_enum)]
    pub mode: Option<ModeArg>,
    /// Accelerometer white-noise std of the array, m/s², for sensors without their own
    /// noise_std (default 1e-4 g; --tangential array only).
    #[arg(long, value_name = "SIGMA", value_parser = parse_positive, allow_hyphen_values = true)]
    pub accel_noise: Option<f64>,
    /// Input CSV with a header row: t, wx,wy,wz, fx,fy,fz and, with --tangential array,
    /// a1..aN.
    #[arg(long, value_name = "CSV")]
    pub input: PathBuf,
    /// Output CSV (default: stdout). Written atomically: it appears only on success.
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

fn only(option: &'static str, what: &str) -> CliError {
    CliError::Option {
        option,
        message: format!("only applies to {what}"),
    }
}

fn option(option: &'static str, e: impl std::fmt::Display) -> CliError {
    CliError::Option {
        option,
        message: e.to_string(),
    }
}

/// The source of ω̇, resolved from the options.
enum Source {
    None,
    Differentiate,
    Array(Box<Estimator<f64>>),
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
        self.layout.layout.is_some() || self.layout.preset.is_some()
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
            return Err(CliError::Option {
                option: "--tangential",
                message: "array needs a layout: --layout FILE or --preset P --arm L".to_owned(),
            });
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
        Ok(())
    }

    fn filter(&self) -> Result<ButterworthLowPass<f64>, CliError> {
        ButterworthLowPass::new(
            self.order.unwrap_or(DEFAULT_ORDER),
            self.cutoff(),
            self.rate,
        )
        .map_err(|e| match e {
            FilterError::Order { .. } => option("--order", e),
            FilterError::SampleRate { .. } => option("--rate", e),
            _ => option("--cutoff", e),
        })
    }

    /// The array estimator: `--mode` if given, else gyro-free when the layout allows it and
    /// gyro-aided otherwise.
    fn estimator(&self, layout: &Layout) -> Result<Estimator<f64>, CliError> {
        let design = |mode: ModeArg| {
            DesignArgs {
                mode,
                accel_noise: self.accel_noise,
            }
            .design(layout)
        };
        let d = match self.mode {
            Some(m) => design(m)?,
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
            let layout = args.layout.load()?;
            Source::Array(Box::new(args.estimator(&layout)?))
        }
    };
    let r = args.lever_arm;
    match args.centripetal {
        CentripetalArg::LowPass => with_source(args, LowPass::new(args.filter()?), source),
        CentripetalArg::Mechanical => {
            with_source(args, Mechanical::new(r).map_err(strategy_error)?, source)
        }
        CentripetalArg::MechanicalLowPass => with_source(
            args,
            MechanicalLowPass::new(r, args.filter()?).map_err(strategy_error)?,
            source,
        ),
        CentripetalArg::Threshold => {
            let bound = args
                .gyro_error_bound
                .unwrap_or(DEFAULT_GYRO_ERROR_BOUND_DEG_S.to_radians());
            let mut cfg = FrequencyThresholdConfig::new(r, Vector3::repeat(bound));
            if let Some(n) = args.trust_periods {
                cfg.trust_periods = n;
            }
            if let Some(t) = args.max_period {
                cfg.max_period = t;
            }
            let s = FrequencyThreshold::new(cfg, args.filter()?).map_err(strategy_error)?;
            with_source(args, s, source)
        }
    }
}

fn strategy_error(e: StrategyError) -> CliError {
    let flag = match &e {
        StrategyError::NonFinite { field }
        | StrategyError::Negative { field, .. }
        | StrategyError::NotPositive { field, .. }
        | StrategyError::OutOfRange { field, .. } => match *field {
            "lever_arm" => "--lever-arm",
            "gyro_error_bound" => "--gyro-error-bound",
            "trust_periods" => "--trust-periods",
            "max_period" => "--max-period",
            _ => "--centripetal",
        },
        _ => "--centripetal",
    };
    option(flag, e)
}

fn compensate_error(e: CompensateError) -> CliError {
    let flag = match &e {
        CompensateError::NonFinite { .. } | CompensateError::LeverArmMismatch { .. } => {
            "--lever-arm"
        }
        _ => "--rate",
    };
    option(flag, e)
}

fn with_source<C: CentripetalStrategy<f64>>(
    args: &Args,
    strategy: C,
    source: Source,
) -> Result<(), CliError> {
    let (r, dt) = (args.lever_arm, 1.0 / args.rate);
    let build = |e| compensate_error(e);
    match source {
        Source::None => stream(
            args,
            &LeverArmCompensator::new(r, dt, strategy, LowPassOnly).map_err(build)?,
        ),
        Source::Differentiate => {
            let d = Differentiated::new(dt).map_err(|e| option("--rate", e))?;
            stream(
                args,
                &LeverArmCompensator::new(r, dt, strategy, d).map_err(build)?,
            )
        }
        Source::Array(est) => stream(
            args,
            &LeverArmCompensator::new(r, dt, strategy, ArraySolved::new(*est)).map_err(build)?,
        ),
    }
}

/// The output header.
pub const HEADER: &str = "t,fx,fy,fz,wdx,wdy,wdz,roll,pitch,centripetal_mode";

/// Read, compensate and write every row.
fn stream<C, S>(args: &Args, comp: &LeverArmCompensator<f64, C, S>) -> Result<(), CliError>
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

    let mut out = Output::create(args.output.as_deref())?;
    out.emit(format_args!("{HEADER}\n"))?;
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
        let sample = CompensatorSample::new(w, f, &row[7..]);
        let o = match previous_t {
            None => comp.settle_and_step(&mut state, &sample),
            Some(_) => comp.step(&mut state, &sample),
        };
        previous_t = Some(t);
        if o.skipped {
            return Err(csv_error(
                &csv,
                None,
                "the compensated specific force is not finite (readings too large)".to_owned(),
            ));
        }
        let wd = o.angular_acceleration.unwrap_or_else(Vector3::zeros);
        let level = o.level();
        write_row(
            &mut out,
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
            o.mode.as_str(),
        )
        .map_err(|e| out.error(e))?;
    }
    drop(csv);
    out.finish()
}

/// `x` to 6 significant digits, for messages (`0.010000000000000009` reads `0.01`).
fn short(x: f64) -> Num {
    Num(format!("{x:.5e}").parse().unwrap_or(x))
}

/// Write `values` and the mode as one CSV line, numbers in round-trip form.
fn write_row(out: &mut Output, values: &[f64], mode: &str) -> std::io::Result<()> {
    for v in values {
        write!(out, "{},", Num(*v))?;
    }
    out.write_all(mode.as_bytes())?;
    out.write_all(b"\n")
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
        assert_eq!(HEADER.split(',').count(), 10);
    }
}
