//! `leverarm budget`: the error budget of a layout in one mode, as one JSON object.
//!
//! Keys, in this order (units SI; a 3×3 matrix is an array of three rows):
//!
//! | key | value |
//! |---|---|
//! | `mode` | `"gyro-free"` or `"gyro-aided"` |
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
//! | `crb_wdot_std` | square roots of the Cramér–Rao bound's diagonal, rad/s² |
//! | `attains_crb` | whether `K R Kᵀ` equals the bound (1e-6 relative) |
//! | `observable_directions` | unit 3-vectors, best determined first, when not identifiable (else `null`) |
//!
//! When the layout is not identifiable in the mode, the command still succeeds (exit 0): it
//! prints `identifiable: false`, the rank, the observable directions and the condition number,
//! and `null` for every key derived from an estimator (`wdot_covariance`, `wdot_std`,
//! `force_covariance`, `gyro_sensitivity`, `gyro_induced_wdot_error`, `tangential_error_std`,
//! `crb_wdot_std`, `attains_crb`); `differentiation_wdot_std` does not depend on the layout
//! and is still given.
//!
//! Every option value must be in its physical range (`docs/cli.md`), so every number of the
//! report is finite; a value that is not (which the ranges should make impossible) is an
//! error naming its key, never a `null` (which means "not requested" or "not identifiable").

use crate::CliError;
use crate::design::{DesignArgs, design_error};
use crate::json::{arr3, finite, rows, to_json};
use crate::layouts::{LayoutArgs, load_layout};
use crate::options::{DT, GYRO_ERROR, GYRO_STD, POSITION, RATE};
use crate::output::Output;
use leverarm::Mode;
use leverarm::budget::{BudgetInputs, ErrorBudget, differentiation_variance};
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
    /// Gyro white-noise std per sample of the baseline, rad/s, in [0, 100] (with --dt).
    #[arg(
        long,
        value_name = "SIGMA",
        value_parser = |s: &str| GYRO_STD.parse(s),
        allow_hyphen_values = true,
        requires = "dt"
    )]
    pub gyro_noise: Option<f64>,
}

/// The JSON object printed by `leverarm budget` (field order is the key order).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BudgetReport {
    /// Mode analysed.
    pub mode: Mode,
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
    /// Cramér–Rao bound std.
    pub crb_wdot_std: Option<[f64; 3]>,
    /// Whether the estimator attains the bound.
    pub attains_crb: Option<bool>,
    /// Observable directions when not identifiable.
    pub observable_directions: Option<Vec<[f64; 3]>>,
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
        if let Some((dt, s)) = self.dt.zip(self.gyro_noise) {
            inputs = inputs.with_differentiation(dt, s);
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

fn compute(args: &Args) -> Result<BudgetReport, CliError> {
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
            mode: obs.mode,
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
            crb_wdot_std: None,
            attains_crb: None,
            observable_directions: Some(obs.observable_directions.iter().map(arr3).collect()),
        });
    };
    let b = ErrorBudget::new(&design, &inputs)
        .map_err(|e| design_error(e, &source, args.design.mode()))?;
    Ok(BudgetReport {
        mode: b.mode,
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
        crb_wdot_std: Some(arr3(&b.crb_wdot_std)),
        attains_crb: Some(b.attains_crb),
        observable_directions: None,
    })
}

/// Refuse a report with a non-finite number (JSON would print it as `null`), naming its key.
fn check_finite(r: &BudgetReport) -> Result<(), CliError> {
    let flat = |m: &Option<[[f64; 3]; 3]>| m.iter().flatten().flatten().copied().collect();
    let vec = |v: &Option<[f64; 3]>| v.iter().flatten().copied().collect();
    let keys: [(&str, Vec<f64>); 8] = [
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
        ("crb_wdot_std", vec(&r.crb_wdot_std)),
    ];
    for (key, values) in keys {
        if let Some(v) = values.iter().find(|v| !v.is_finite()) {
            return Err(CliError::Compute(format!(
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
    let json = to_json(&r)?;
    let mut out = Output::stdout();
    out.emit(format_args!("{json}\n"))?;
    out.finish()
}
