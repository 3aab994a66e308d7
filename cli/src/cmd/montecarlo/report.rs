//! The statistics JSON of `leverarm montecarlo` ([`write()`]) from the run's [`Reference`]
//! and its [`Moments`].
//!
//! Keys, in this order: `mode`, `sensors`, `trials`, `seed`, `unconverged` (fused trials
//! whose iteration did not converge; 0 for the linear estimators), then for each quantity
//! `Q` of `wdot` (ω̇, rad/s²), `force` (f, m/s²) and `omega` (ω, rad/s), all `null` when the
//! mode does not estimate it (`force` gyro-free, `omega` but fused):
//!
//! | key | value |
//! |---|---|
//! | `Q_mean` | sample mean of the error, per axis |
//! | `Q_mean_se` | its standard error, `std/√n` |
//! | `Q_mean_budget` | the error of the noise-free sample (the linear estimators' exact mean: the budget's `gyro_induced_wdot_error` for ω̇) |
//! | `Q_covariance` | sample covariance of the error (divisor n − 1), rows |
//! | `Q_std` | its diagonal's square roots |
//! | `Q_std_se` | their standard errors, `std/√(2(n−1))` (normal errors) |
//! | `Q_std_budget` | the analytic std: `leverarm budget`'s `wdot_std` and `force_covariance`, or with `--mode fused` its Cramér–Rao bound (`fused.crb_*_std`) |
//! | `Q_std_ratio` | `Q_std / Q_std_budget` (1 when the budget is right and, fused, the estimator efficient) |
//! | `Q_std_ratio_se` | its standard error, `ratio/√(2(n−1))` |

use super::Args;
use super::moments::{Moments, upper};
use super::trial::TrialModel;
use crate::CliError;
use crate::cmd::budget::BudgetReport;
use crate::design::ModeArg;
use leverarm_tools::json::pretty;
use serde::{Deserialize, Serialize};
use serde_json::Value;

/// What the report needs besides the moments: the run's identity, the noise-free errors
/// and the analytic stds, one per error (ω̇, then f, then ω).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Reference {
    /// `--mode`.
    pub mode: String,
    /// Sensors of the layout.
    pub sensors: usize,
    /// `--trials` of the whole run.
    pub trials: usize,
    /// `--seed`.
    pub seed: u64,
    /// The errors of the noise-free sample.
    pub noise_free: Vec<f64>,
    /// The analytic std of each error.
    pub std_budget: Vec<f64>,
}

/// Square roots of a matrix's diagonal.
fn diagonal_std(m: &[[f64; 3]; 3]) -> [f64; 3] {
    [0, 1, 2].map(|i| m[i][i].max(0.0).sqrt())
}

impl Reference {
    /// The reference of a run of `args` with `model`, `budget` its analytic budget.
    ///
    /// # Errors
    /// [`CliError::option`] naming `--omega` when the fused bound does not exist there;
    /// [`CliError::compute`] for a noise-free error that is not finite.
    pub fn new(
        args: &Args,
        layout: &leverarm::array::Layout,
        model: &TrialModel,
        budget: &BudgetReport,
    ) -> Result<Self, CliError> {
        let no_budget =
            || CliError::compute("montecarlo: the budget has no std to compare with".to_owned());
        let mut std_budget: Vec<f64> = budget.wdot_std.ok_or_else(no_budget)?.to_vec();
        let mode = match args.design.mode {
            ModeArg::GyroFree => "gyro-free",
            ModeArg::GyroAided => {
                let f = budget.force_covariance.as_ref().ok_or_else(no_budget)?;
                std_budget.extend(diagonal_std(f));
                "gyro-aided"
            }
            ModeArg::Fused => {
                let bound = budget
                    .fused
                    .as_ref()
                    .and_then(Option::as_ref)
                    .and_then(|f| {
                        Some([f.crb_wdot_std?, f.crb_force_std?, f.crb_omega_std?].concat())
                    });
                std_budget = bound.ok_or_else(|| {
                    CliError::option(
                        "--omega",
                        "the fused Cramér–Rao bound does not exist at this rate (ω is not \
                         determined there): nothing to compare the trials with",
                    )
                })?;
                "fused"
            }
        };
        let d = model.dimension();
        let (e0, _) = model.noise_free();
        let noise_free = e0[..d].to_vec();
        if noise_free.iter().any(|v| !v.is_finite()) {
            return Err(CliError::compute(
                "montecarlo: the estimate of the noise-free sample is not finite".to_owned(),
            ));
        }
        Ok(Self {
            mode: mode.to_owned(),
            sensors: layout.sensors().len(),
            trials: args.trials,
            seed: args.seed,
            noise_free,
            std_budget,
        })
    }

    /// The number of errors per trial.
    pub fn dimension(&self) -> usize {
        self.noise_free.len()
    }
}

/// A JSON object whose keys keep the order they are given in.
struct Ordered(Vec<(String, Value)>);

impl Serialize for Ordered {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut map = s.serialize_map(Some(self.0.len()))?;
        for (k, v) in &self.0 {
            map.serialize_entry(k, v)?;
        }
        map.end()
    }
}

/// The statistics of the quantities.
const QUANTITIES: [&str; 3] = ["wdot", "force", "omega"];

/// The report of `moments` against `reference` as the command writes it (pretty JSON,
/// without the final newline).
///
/// # Errors
/// [`CliError::compute`] naming the first key with a non-finite number (e.g. fewer than two
/// trials), or when the moments do not fit the reference.
pub fn write(reference: &Reference, moments: &Moments) -> Result<String, CliError> {
    let d = reference.dimension();
    if moments.dimension() != d || reference.std_budget.len() != d || moments.count < 2 {
        return Err(CliError::compute(format!(
            "montecarlo: {} trials of {} errors cannot be reported against {} errors",
            moments.count,
            moments.dimension(),
            d
        )));
    }
    let n = moments.count as f64;
    let sums: Vec<f64> = moments.sums.iter().map(|s| s.value()).collect();
    let cov = |i: usize, j: usize| {
        (moments.products[upper(d, i, j)].value() - sums[i] * sums[j] / n) / (n - 1.0)
    };
    let mut keys: Vec<(String, Value)> = vec![
        ("mode".into(), Value::from(reference.mode.clone())),
        ("sensors".into(), Value::from(reference.sensors)),
        ("trials".into(), Value::from(reference.trials)),
        ("seed".into(), Value::from(reference.seed)),
        ("unconverged".into(), Value::from(moments.unconverged)),
    ];
    let mut numbers: Vec<(String, Vec<f64>)> = Vec::new();
    for (k, q) in QUANTITIES.iter().enumerate() {
        let axes = 3 * k..3 * k + 3;
        let names = [
            "mean",
            "mean_se",
            "mean_budget",
            "covariance",
            "std",
            "std_se",
            "std_budget",
            "std_ratio",
            "std_ratio_se",
        ];
        if axes.end > d {
            keys.extend(names.map(|s| (format!("{q}_{s}"), Value::Null)));
            continue;
        }
        let per_axis = |f: &dyn Fn(usize) -> f64| axes.clone().map(f).collect::<Vec<f64>>();
        let std = per_axis(&|i| cov(i, i).max(0.0).sqrt());
        let at = |i: usize| i - 3 * k;
        let dof = (2.0 * (n - 1.0)).sqrt();
        let rows: Vec<Vec<f64>> = axes
            .clone()
            .map(|i| axes.clone().map(|j| cov(i, j)).collect())
            .collect();
        let ratio = per_axis(&|i| std[at(i)] / reference.std_budget[i]);
        let values: [(&str, Vec<f64>); 9] = [
            ("mean", per_axis(&|i| reference.noise_free[i] + sums[i] / n)),
            ("mean_se", per_axis(&|i| std[at(i)] / n.sqrt())),
            ("mean_budget", per_axis(&|i| reference.noise_free[i])),
            ("covariance", rows.concat()),
            ("std", std.clone()),
            ("std_se", per_axis(&|i| std[at(i)] / dof)),
            ("std_budget", per_axis(&|i| reference.std_budget[i])),
            ("std_ratio", ratio.clone()),
            ("std_ratio_se", per_axis(&|i| ratio[at(i)] / dof)),
        ];
        for (name, v) in values {
            let key = format!("{q}_{name}");
            let json = if name == "covariance" {
                Value::from(
                    rows.iter()
                        .map(|r| Value::from(r.clone()))
                        .collect::<Vec<_>>(),
                )
            } else {
                Value::from(v.clone())
            };
            numbers.push((key.clone(), v));
            keys.push((key, json));
        }
    }
    for (key, values) in &numbers {
        if let Some(v) = values.iter().find(|v| !v.is_finite()) {
            return Err(CliError::compute(format!(
                "montecarlo: `{key}` is not finite ({v}); nothing was written"
            )));
        }
    }
    Ok(pretty(&Ordered(keys))?)
}
