//! Levenberg–Marquardt over the calibration parameters, with the nuisances of every
//! sample solved exactly at each trial point (variable projection) and the steps kept out
//! of the gauges and the held directions.

use super::error::CalibrationError;
use super::normal::{Normal, reduced_normal};
use super::params::Params;
use super::problem::{Nuisances, Problem, solve_all, total_cost};
use super::residuals::motion_sigma;
use super::subspace::{Split, Tolerances, split};

/// What the iteration reports after each step; returning `false` stops the calibration.
pub(crate) type Progress<'a> = dyn FnMut(Stage) -> bool + 'a;

/// A point in the calibration, for progress reports.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum Stage {
    /// Fitting the starting point (gains at rest, gyro gains, first nuisances).
    Start,
    /// One Levenberg–Marquardt step: its number, and the cost `½ Σ e²` (whitened, at the
    /// noise estimated after it).
    Step {
        /// Iteration.
        iteration: usize,
        /// Cost after the step.
        cost: f64,
    },
    /// Fixing the gauges, the covariance and the report.
    Finish,
}

/// Where the iteration ended.
#[derive(Debug, Clone)]
pub(crate) struct Solution {
    pub params: Params,
    pub nuisances: Nuisances,
    pub iterations: usize,
    pub converged: bool,
}

/// Iterations of one round, at most.
pub(crate) const MAX_ITERATIONS: usize = 60;

/// A step that lowers the whitened cost `½ Σ e²` by less than this has converged: the
/// estimate moved by less than `√(2 · 1e-3) ≈ 0.045` of its own σ (Mahalanobis length).
pub(crate) const CONVERGED_GAIN: f64 = 1e-3;

/// The noise in motion has settled when no channel's estimate changes by more than this
/// fraction between steps.
pub(crate) const NOISE_SETTLED: f64 = 0.03;

fn step_from(split: &Split, normal: &Normal, damping: f64) -> Vec<f64> {
    let free = &split.free;
    let dim = free.nrows();
    // the gradient in tolerance units, projected on the determined directions
    let gs: Vec<f64> = (0..dim).map(|a| normal.g[a] * split.units[a]).collect();
    let mut y = vec![0.0; free.ncols()];
    for (c, yc) in y.iter_mut().enumerate() {
        let q: f64 = (0..dim).map(|a| free[(a, c)] * gs[a]).sum();
        *yc = q / (split.free_info[c] + damping);
    }
    (0..dim)
        .map(|a| split.units[a] * (0..free.ncols()).map(|c| free[(a, c)] * y[c]).sum::<f64>())
        .collect()
}

/// How far the noise in motion moved when it was last re-estimated: the largest relative
/// change of any channel's std.
fn noise_change(new: &[f64], old: &[f64]) -> f64 {
    new.iter()
        .zip(old)
        .map(|(a, b)| (a / b - 1.0).abs())
        .fold(0.0, f64::max)
}

/// Levenberg–Marquardt from `params`, nuisances `x`, re-estimating the noise in motion
/// after each accepted step until it settles (a channel down-weighted by a poor start
/// would otherwise keep its share of the misfit). Each step is judged at the weights it
/// was computed with; the iteration ends when a step gains less than
/// [`CONVERGED_GAIN`] with the noise settled to [`NOISE_SETTLED`].
pub(crate) fn iterate(
    mut params: Params,
    pr: &mut Problem,
    mut x: Nuisances,
    tol: &Tolerances,
    progress: &mut Progress,
) -> Result<Solution, CalibrationError> {
    let mut normal = reduced_normal(&params, pr, &x);
    let mut damping = 0.0;
    let mut converged = false;
    let mut settled = false;
    let mut iterations = 0;
    for it in 0..MAX_ITERATIONS {
        iterations = it + 1;
        if !normal.cost.is_finite() {
            return Err(CalibrationError::Diverged("the cost is not finite"));
        }
        let sp = split(&params, &normal.s, tol).ok_or(CalibrationError::Diverged(
            "eigen-decomposition of the information",
        ))?;
        let mut gain = None;
        for _ in 0..16 {
            let step = step_from(&sp, &normal, damping);
            if step.iter().any(|v| !v.is_finite()) {
                return Err(CalibrationError::Diverged("a step is not finite"));
            }
            let trial = params.stepped(&step);
            let tx = solve_all(&trial, pr, Some(&x));
            let cost = total_cost(&trial, pr, &tx);
            if cost.is_finite() && cost <= normal.cost {
                let size = step
                    .iter()
                    .zip(&sp.units)
                    .map(|(d, u)| (d / u).abs())
                    .fold(0.0, f64::max);
                gain = Some(if size < 1e-9 { 0.0 } else { normal.cost - cost });
                params = trial;
                x = tx;
                normal.cost = cost;
                damping = if damping < 1e-3 { 0.0 } else { damping / 10.0 };
                break;
            }
            damping = (damping * 10.0).max(1.0);
        }
        // no step lowers the cost: a minimum to the precision of the arithmetic
        let small = gain.is_none_or(|g| g <= CONVERGED_GAIN);
        if !settled {
            let sigma = motion_sigma(&params, pr, &x);
            settled = noise_change(&sigma, &pr.sigma_motion) < NOISE_SETTLED;
            pr.sigma_motion = sigma;
            x = solve_all(&params, pr, Some(&x));
        }
        converged = small && settled;
        if !converged {
            normal = reduced_normal(&params, pr, &x);
        }
        if !progress(Stage::Step {
            iteration: iterations,
            cost: normal.cost,
        }) {
            return Err(CalibrationError::Stopped);
        }
        if converged {
            break;
        }
    }
    Ok(Solution {
        params,
        nuisances: x,
        iterations,
        converged,
    })
}
