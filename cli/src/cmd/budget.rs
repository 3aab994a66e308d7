//! `leverarm budget`: the error budget of a layout in one mode, as one JSON object.
//!
//! Keys, in this order (units SI; a 3×3 matrix is an array of three rows):
//!
//! | key | value |
//! |---|---|
//! | `mode` | `"gyro-free"`, `"gyro-aided"` or `"fused"` (whose linear part, every key below but `fused`, is the gyro-aided design's) |
//! | `sensors` | number of accelerometers N |
//! | `identifiable` | whether ω̇ (and, gyro-aided, f) is identifiable |
//! | `observable_rank` | observable directions of ω̇, 0–3 |
//! | `condition_number` | of the reduced design; `null` when infinite |
//! | `wdot_covariance` | `K R Kᵀ`, rad²/s⁴ |
//! | `wdot_std` | its diagonal's square roots, rad/s² |
//! | `force_covariance` | specific-force covariance, m²/s⁴ (gyro-aided, else `null`) |
//! | `gyro_sensitivity` | `∂ω̂̇/∂ω` at `--omega`, s⁻¹ (zeros gyro-free) |
//! | `gyro_induced_wdot_error` | exact ω̇ error of `--gyro-error` at `--omega`, rad/s² (zeros without it) |
//! | `tangential_error_std` | std of `δω̇ × r` at `--lever-arm r`, m/s² (`null` without it) |
//! | `differentiation_wdot_std` | `√2·σ/ΔT` of `--dt`, `--gyro-noise`, rad/s² (`null` without them) |
//! | `gyro_noise_wdot_std` | std of ω̇ from the gyro white noise `--gyro-noise` at `--omega` (+ `--gyro-error`), rad/s² (zeros gyro-free, `null` without it) |
//! | `total_wdot_rms` | root mean square of the whole ω̇ error per axis: `wdot_std`, the gyro noise and the gyro error added in mean square, rad/s² |
//! | `crb_wdot_std` | square roots of the Cramér–Rao bound's diagonal, rad/s² |
//! | `attains_crb` | whether `K R Kᵀ` equals the bound (1e-6 relative) |
//! | `observable_directions` | unit 3-vectors, best determined first, when not identifiable (else `null`) |
//! | `fused` | `--mode fused` only (absent otherwise; `null` when the gyro-aided part is not identifiable): the object below |
//!
//! The `fused` object: the Cramér–Rao bound of θ = (ω, ω̇, f) at `--omega` from the array and
//! the gyro together, beside the gyro-aided design with the same gyro.
//!
//! | key | value |
//! |---|---|
//! | `gyros` | gyro triads, 1 or 0 (`--without-gyro`) |
//! | `gyro_noise` | `--gyro-noise`, rad/s (`null` without a gyro) |
//! | `gyro_range` | `--gyro-range`, rad/s (`null`: never saturates) |
//! | `channels_in_range` | per triad, which channels a noise-free reading of `--omega` leaves in range |
//! | `reduced_rank` | centripetal combinations the array sees once f and ω̇ are projected out, 0–6 (`null` without a gyro when the array cannot determine ω) |
//! | `rate_rank` | rank of the array's own information about ω at a generic rate, 0–3 |
//! | `rate_identifiable` | whether ω is determined at `--omega` (gyro channels in range and the array together) |
//! | `crb_omega_std` | square roots of the bound's ω diagonal, rad/s (`null` when not `rate_identifiable`) |
//! | `crb_wdot_std` | the same for ω̇, rad/s² |
//! | `crb_force_std` | the same for f, m/s² |
//! | `crb_omega_covariance` | the bound's ω block, rad²/s² |
//! | `array_only_omega_std` | the bound on ω from the array alone, rad/s (`null` where it does not determine ω, e.g. at `--omega` 0) |
//! | `gyro_aided_omega_std` | the gyro-aided design's std of ω (the gyro's), rad/s (`null` without a gyro) |
//! | `gyro_aided_wdot_std` | its std of ω̇ with the gyro noise propagated, rad/s² |
//! | `gyro_aided_force_std` | its std of f, m/s² |
//! | `gain_omega` | gyro-aided std / bound std of ω per axis (≥ 1): what fused estimation gains |
//! | `gain_wdot` | the same for ω̇ |
//! | `gain_force` | the same for f |
//!
//! When the layout is not identifiable in the mode, the command still succeeds (exit 0): it
//! prints `identifiable: false`, the rank, the observable directions and the condition number,
//! and `null` for every key derived from an estimator (`wdot_covariance`, `wdot_std`,
//! `force_covariance`, `gyro_sensitivity`, `gyro_induced_wdot_error`, `tangential_error_std`,
//! `gyro_noise_wdot_std`, `total_wdot_rms`, `crb_wdot_std`, `attains_crb`); `differentiation_wdot_std` does not depend on the layout
//! and is still given.
//!
//! Every option value must be in its physical range (`docs/cli.md`), so every number of the
//! report is finite; a value that is not (which the ranges should make impossible) is an
//! error naming its key, never a `null` (which means "not requested" or "not identifiable").

use crate::CliError;
use crate::design::{DesignArgs, GyroArgs, ModeArg, design_error, fused_design};
use crate::json::{arr3, finite, rows};
use crate::layouts::{LayoutArgs, LayoutSource, load_layout};
use crate::options::{DT, GYRO_ERROR, POSITION, RATE};
use crate::output::Output;
use leverarm::array::Layout;
use leverarm::budget::{BudgetInputs, ErrorBudget, FusedBudget, differentiation_variance};
use leverarm::error::SolveError;
use leverarm::solve::Mode;
use leverarm_tools::json::pretty;
use nalgebra::Vector3;
use serde::Serialize;

/// Options of `leverarm budget`.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// Which layout.
    #[command(flatten)]
    pub layout: LayoutArgs,
    /// How to design the estimator.
    #[command(flatten)]
    pub design: DesignArgs,
    /// The gyro: its noise serves the differentiation baseline (with --dt) and the fused
    /// bound (--mode fused).
    #[command(flatten)]
    pub gyro: GyroArgs,
    /// True body rate ω at which to evaluate the gyro terms, rad/s, each in [-1e4, 1e4]
    /// (default 0,0,0). Negative values: --omega=-1,2,3 (or --omega -1,2,3).
    #[arg(long, value_name = "WX,WY,WZ", value_parser = |s: &str| RATE.parse_vec3(s), allow_hyphen_values = true)]
    pub omega: Option<Vector3<f64>>,
    /// Gyro error Δω whose ω̇ effect to report, rad/s, each in [-100, 100].
    #[arg(long, value_name = "DX,DY,DZ", value_parser = |s: &str| GYRO_ERROR.parse_vec3(s), allow_hyphen_values = true)]
    pub gyro_error: Option<Vector3<f64>>,
    /// Lever arm r at which to report the tangential-acceleration error, m, each in
    /// [-1000, 1000].
    #[arg(long, value_name = "RX,RY,RZ", value_parser = |s: &str| POSITION.parse_vec3(s), allow_hyphen_values = true)]
    pub lever_arm: Option<Vector3<f64>>,
    /// Sample interval of the gyro-differentiation baseline, s, in [1e-9, 1e6] (with
    /// --gyro-noise).
    #[arg(
        long,
        value_name = "DT",
        value_parser = |s: &str| DT.parse(s),
        allow_hyphen_values = true,
        requires = "gyro_noise"
    )]
    pub dt: Option<f64>,
}

/// The JSON object printed by `leverarm budget` (field order is the key order).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BudgetReport {
    /// Mode analysed.
    pub mode: ModeArg,
    /// Number of sensors.
    pub sensors: usize,
    /// Whether an estimator exists.
    pub identifiable: bool,
    /// Observable directions of ω̇.
    pub observable_rank: usize,
    /// Condition number, `None` when infinite.
    pub condition_number: Option<f64>,
    /// ω̇ covariance, rows.
    pub wdot_covariance: Option<[[f64; 3]; 3]>,
    /// ω̇ std.
    pub wdot_std: Option<[f64; 3]>,
    /// Force covariance (gyro-aided), rows.
    pub force_covariance: Option<[[f64; 3]; 3]>,
    /// Gyro sensitivity, rows.
    pub gyro_sensitivity: Option<[[f64; 3]; 3]>,
    /// ω̇ error of the gyro error.
    pub gyro_induced_wdot_error: Option<[f64; 3]>,
    /// Tangential error std at the lever arm.
    pub tangential_error_std: Option<[f64; 3]>,
    /// Differentiation baseline std.
    pub differentiation_wdot_std: Option<f64>,
    /// ω̇ std from the gyro noise.
    pub gyro_noise_wdot_std: Option<[f64; 3]>,
    /// Root mean square of the whole ω̇ error.
    pub total_wdot_rms: Option<[f64; 3]>,
    /// Cramér–Rao bound std.
    pub crb_wdot_std: Option<[f64; 3]>,
    /// Whether the estimator attains the bound.
    pub attains_crb: Option<bool>,
    /// Observable directions when not identifiable.
    pub observable_directions: Option<Vec<[f64; 3]>>,
    /// The fused bound (`--mode fused` only; `Some(None)` when the gyro-aided part is not
    /// identifiable).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fused: Option<Option<FusedReport>>,
}

/// The `fused` object of the budget (field order is the key order).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FusedReport {
    /// Gyro triads.
    pub gyros: usize,
    /// Gyro noise std, rad/s.
    pub gyro_noise: Option<f64>,
    /// Gyro range, rad/s.
    pub gyro_range: Option<f64>,
    /// Channels in range at `--omega`, per triad.
    pub channels_in_range: Vec<[bool; 3]>,
    /// Rank of the reduced centripetal regressor (`None` when the design failed).
    pub reduced_rank: Option<usize>,
    /// Rank of the array's information about ω.
    pub rate_rank: usize,
    /// Whether ω is determined at `--omega`.
    pub rate_identifiable: bool,
    /// Bound std of ω.
    pub crb_omega_std: Option<[f64; 3]>,
    /// Bound std of ω̇.
    pub crb_wdot_std: Option<[f64; 3]>,
    /// Bound std of f.
    pub crb_force_std: Option<[f64; 3]>,
    /// Bound covariance of ω, rows.
    pub crb_omega_covariance: Option<[[f64; 3]; 3]>,
    /// Bound std of ω from the array alone.
    pub array_only_omega_std: Option<[f64; 3]>,
    /// Gyro-aided std of ω.
    pub gyro_aided_omega_std: Option<[f64; 3]>,
    /// Gyro-aided std of ω̇.
    pub gyro_aided_wdot_std: Option<[f64; 3]>,
    /// Gyro-aided std of f.
    pub gyro_aided_force_std: Option<[f64; 3]>,
    /// Gain in ω.
    pub gain_omega: Option<[f64; 3]>,
    /// Gain in ω̇.
    pub gain_wdot: Option<[f64; 3]>,
    /// Gain in f.
    pub gain_force: Option<[f64; 3]>,
}

impl Args {
    fn inputs(&self) -> BudgetInputs {
        let mut inputs = BudgetInputs::default().at_rate(self.omega.unwrap_or_else(Vector3::zeros));
        if let Some(g) = self.gyro_error {
            inputs = inputs.with_gyro_error(g);
        }
        if let Some(r) = self.lever_arm {
            inputs = inputs.with_lever_arm(r);
        }
        if let Some((dt, s)) = self.dt.zip(self.gyro.gyro_noise) {
            inputs = inputs.with_differentiation(dt, s);
        }
        if let Some(s) = self.gyro.gyro_noise {
            inputs = inputs.with_gyro_noise(s);
        }
        inputs
    }
}

/// Compute the report for `args` (no printing), for reuse and tests.
///
/// # Errors
/// Layout errors, an unusable noise model, a failed factorisation.
pub fn report(args: &Args) -> Result<BudgetReport, CliError> {
    let r = compute(args)?;
    check_finite(&r)?;
    Ok(r)
}

/// Refuse gyro options that this mode would ignore.
fn check_gyro_options(args: &Args) -> Result<(), CliError> {
    args.gyro.check_unused(args.design.mode)?;
    if args.design.mode == ModeArg::GyroFree && args.gyro.gyro_noise.is_some() && args.dt.is_none()
    {
        return Err(CliError::option(
            "--gyro-noise",
            "needs --dt (the differentiation baseline), --mode gyro-aided or --mode fused",
        ));
    }
    Ok(())
}

/// The `fused` object of an identifiable layout.
fn fused_report(
    args: &Args,
    layout: &Layout,
    source: &LayoutSource,
    omega: &Vector3<f64>,
) -> Result<FusedReport, CliError> {
    let gyro_noise = (!args.gyro.without_gyro)
        .then_some(args.gyro.gyro_noise)
        .flatten();
    let empty = |reduced_rank, rate_rank, channels_in_range| FusedReport {
        gyros: usize::from(!args.gyro.without_gyro),
        gyro_noise,
        gyro_range: args.gyro.gyro_range,
        channels_in_range,
        reduced_rank,
        rate_rank,
        rate_identifiable: false,
        crb_omega_std: None,
        crb_wdot_std: None,
        crb_force_std: None,
        crb_omega_covariance: None,
        array_only_omega_std: None,
        gyro_aided_omega_std: None,
        gyro_aided_wdot_std: None,
        gyro_aided_force_std: None,
        gain_omega: None,
        gain_wdot: None,
        gain_force: None,
    };
    let design = match fused_design(&args.design, &args.gyro, layout, source) {
        // without a gyro, an array that cannot see ω is an answer, not an error
        Err(CliError::Solve(SolveError::RateNotIdentifiable { rate_rank })) => {
            return Ok(empty(None, rate_rank, Vec::new()));
        }
        other => other?,
    };
    let obs = design.observability();
    let in_range = design.channels_in_range(&vec![*omega; design.gyros().len()]);
    let b = match FusedBudget::with_channels(&design, omega, &in_range) {
        Err(SolveError::RateNotIdentifiable { .. }) => {
            return Ok(empty(Some(obs.reduced_rank), obs.rate_rank, in_range));
        }
        other => other.map_err(|e| design_error(e, source, Mode::GyroAided))?,
    };
    let std3 = |v: &Vector3<f64>| Some(arr3(v));
    Ok(FusedReport {
        reduced_rank: Some(obs.reduced_rank),
        rate_rank: obs.rate_rank,
        rate_identifiable: true,
        crb_omega_std: std3(&b.crb_std.omega),
        crb_wdot_std: std3(&b.crb_std.angular_acceleration),
        crb_force_std: std3(&b.crb_std.force),
        crb_omega_covariance: Some(rows(&b.omega_covariance())),
        array_only_omega_std: b.array_only_omega_std.as_ref().map(arr3),
        gyro_aided_omega_std: b.gyro_aided_std.as_ref().map(|s| arr3(&s.omega)),
        gyro_aided_wdot_std: b
            .gyro_aided_std
            .as_ref()
            .map(|s| arr3(&s.angular_acceleration)),
        gyro_aided_force_std: b.gyro_aided_std.as_ref().map(|s| arr3(&s.force)),
        gain_omega: b.gain.as_ref().map(|s| arr3(&s.omega)),
        gain_wdot: b.gain.as_ref().map(|s| arr3(&s.angular_acceleration)),
        gain_force: b.gain.as_ref().map(|s| arr3(&s.force)),
        ..empty(None, 0, b.channels_in_range.clone())
    })
}

fn compute(args: &Args) -> Result<BudgetReport, CliError> {
    check_gyro_options(args)?;
    let fused = args.design.mode == ModeArg::Fused;
    let source = args.layout.source()?;
    let layout = load_layout(&source)?;
    let obs = args.design.analyse(&layout, &source)?;
    // `analyse` and `design` decide identifiability alike: an identifiable layout designs
    let design = if obs.is_identifiable() {
        Some(args.design.design(&layout, &source)?)
    } else {
        None
    };
    let inputs = args.inputs();
    let Some(design) = design else {
        let differentiation_wdot_std = inputs
            .differentiation
            .map(|(dt, s)| differentiation_variance(s, dt).map(f64::sqrt))
            .transpose()?;
        return Ok(BudgetReport {
            mode: args.design.mode,
            sensors: layout.sensors().len(),
            identifiable: false,
            observable_rank: obs.observable_rank,
            condition_number: finite(obs.condition_number),
            wdot_covariance: None,
            wdot_std: None,
            force_covariance: None,
            gyro_sensitivity: None,
            gyro_induced_wdot_error: None,
            tangential_error_std: None,
            differentiation_wdot_std,
            gyro_noise_wdot_std: None,
            total_wdot_rms: None,
            crb_wdot_std: None,
            attains_crb: None,
            observable_directions: Some(obs.observable_directions.iter().map(arr3).collect()),
            fused: fused.then_some(None),
        });
    };
    let b = ErrorBudget::new(&design, &inputs)
        .map_err(|e| design_error(e, &source, args.design.mode()))?;
    let fused = if fused {
        Some(Some(fused_report(args, &layout, &source, &inputs.omega)?))
    } else {
        None
    };
    Ok(BudgetReport {
        mode: args.design.mode,
        sensors: b.sensors,
        identifiable: true,
        observable_rank: design.observability().observable_rank,
        condition_number: finite(design.observability().condition_number),
        wdot_covariance: Some(rows(&b.wdot_covariance)),
        wdot_std: Some(arr3(&b.wdot_std)),
        force_covariance: b.force_covariance.as_ref().map(rows),
        gyro_sensitivity: Some(rows(&b.gyro_sensitivity)),
        gyro_induced_wdot_error: Some(arr3(&b.gyro_induced_wdot_error)),
        tangential_error_std: b.tangential_error_std.as_ref().map(arr3),
        differentiation_wdot_std: b.differentiation_wdot_std,
        gyro_noise_wdot_std: b.gyro_noise_wdot_std.as_ref().map(arr3),
        total_wdot_rms: Some(arr3(&b.total_wdot_rms)),
        crb_wdot_std: Some(arr3(&b.crb_wdot_std)),
        attains_crb: Some(b.attains_crb),
        observable_directions: None,
        fused,
    })
}

/// Refuse a report with a non-finite number (JSON would print it as `null`), naming its key.
fn check_finite(r: &BudgetReport) -> Result<(), CliError> {
    let flat = |m: &Option<[[f64; 3]; 3]>| m.iter().flatten().flatten().copied().collect();
    let vec = |v: &Option<[f64; 3]>| v.iter().flatten().copied().collect();
    let f = r.fused.as_ref().and_then(Option::as_ref);
    let fv = |g: fn(&FusedReport) -> &Option<[f64; 3]>| vec(f.map_or(&None, g));
    let keys: [(&str, Vec<f64>); 23] = [
        ("wdot_covariance", flat(&r.wdot_covariance)),
        ("wdot_std", vec(&r.wdot_std)),
        ("force_covariance", flat(&r.force_covariance)),
        ("gyro_sensitivity", flat(&r.gyro_sensitivity)),
        ("gyro_induced_wdot_error", vec(&r.gyro_induced_wdot_error)),
        ("tangential_error_std", vec(&r.tangential_error_std)),
        (
            "differentiation_wdot_std",
            r.differentiation_wdot_std.into_iter().collect(),
        ),
        ("gyro_noise_wdot_std", vec(&r.gyro_noise_wdot_std)),
        ("total_wdot_rms", vec(&r.total_wdot_rms)),
        ("crb_wdot_std", vec(&r.crb_wdot_std)),
        (
            "fused.gyro_noise",
            f.and_then(|f| f.gyro_noise).into_iter().collect(),
        ),
        (
            "fused.gyro_range",
            f.and_then(|f| f.gyro_range).into_iter().collect(),
        ),
        ("fused.crb_omega_std", fv(|f| &f.crb_omega_std)),
        ("fused.crb_wdot_std", fv(|f| &f.crb_wdot_std)),
        ("fused.crb_force_std", fv(|f| &f.crb_force_std)),
        (
            "fused.crb_omega_covariance",
            flat(f.map_or(&None, |f| &f.crb_omega_covariance)),
        ),
        (
            "fused.array_only_omega_std",
            fv(|f| &f.array_only_omega_std),
        ),
        (
            "fused.gyro_aided_omega_std",
            fv(|f| &f.gyro_aided_omega_std),
        ),
        ("fused.gyro_aided_wdot_std", fv(|f| &f.gyro_aided_wdot_std)),
        (
            "fused.gyro_aided_force_std",
            fv(|f| &f.gyro_aided_force_std),
        ),
        ("fused.gain_omega", fv(|f| &f.gain_omega)),
        ("fused.gain_wdot", fv(|f| &f.gain_wdot)),
        ("fused.gain_force", fv(|f| &f.gain_force)),
    ];
    for (key, values) in keys {
        if let Some(v) = values.iter().find(|v| !v.is_finite()) {
            return Err(CliError::compute(format!(
                "budget: `{key}` is not finite ({v}) for these options; no report was printed"
            )));
        }
    }
    Ok(())
}

/// Print the budget JSON on stdout.
///
/// # Errors
/// See [`report`]; a failed write.
pub fn run(args: &Args) -> Result<(), CliError> {
    let r = report(args)?;
    let json = pretty(&r)?;
    let mut out = Output::stdout();
    out.emit(format_args!("{json}\n"))?;
    out.finish()
}
