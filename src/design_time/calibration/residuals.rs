//! Residuals per channel: the noise the model leaves in motion (the weights of the moving
//! samples) and the root-mean-square residuals the report gives before and after.

use super::forward::{Nuisance, accel_terms, centripetal_matrix, gyro_predicted, rate};
use super::params::Params;
use super::problem::{Nuisances, Problem, gyro_rate, linear_part};
use nalgebra::SMatrix;

/// Floor of any standard deviation used as a weight, relative to the channel's noise at
/// rest: a channel the model fits exactly still counts as noisy as at rest.
const FLOOR: f64 = 1.0;

/// Sums of squared residuals and of residual degrees of freedom per channel over the
/// moving samples (accelerometers then gyro channels). A channel's residual in a sample
/// has variance `σ² (1 − h)`, with `h` its leverage in the fit of that sample's nuisance
/// (the diagonal of the hat matrix `J V⁻¹ Jᵀ`, whitened at the current weights); summing
/// `1 − h` instead of counting readings makes the estimate of `σ²` unbiased.
fn moving_sums(p: &Params, pr: &Problem, x: &Nuisances) -> (Vec<f64>, Vec<f64>) {
    let n = pr.accels();
    let channels = n + 3 * p.gyros();
    let mut ss = vec![0.0; channels];
    let mut dof = vec![0.0; channels];
    let mut rows: Vec<(usize, f64, Nuisance)> = Vec::with_capacity(channels);
    for (&s, xs) in pr.moving.iter().zip(&x.moving) {
        let Some(xs) = xs else { continue };
        rows.clear();
        let w = rate(xs);
        let wm = centripetal_matrix(&w);
        for (i, &y) in pr.log.accel(s).iter().enumerate() {
            if pr.accel_valid(i, y) {
                let t = accel_terms(p, i, xs, &wm);
                rows.push((i, y - t.predicted, t.by_nuisance / pr.sigma_motion[i]));
            }
        }
        for (ch, &g) in pr.log.gyro(s).iter().enumerate() {
            if pr.gyro_valid(ch, g) {
                let mut j = Nuisance::zeros();
                j.fixed_rows_mut::<3>(6)
                    .copy_from(&(p.g[ch / 3].row(ch % 3).transpose() / pr.sigma_motion[n + ch]));
                rows.push((n + ch, g - gyro_predicted(p, ch / 3, ch % 3, &w), j));
            }
        }
        let v = rows.iter().fold(SMatrix::<f64, 9, 9>::zeros(), |v, r| {
            v + r.2 * r.2.transpose()
        });
        let Some(chol) = v.cholesky() else { continue };
        for (c, e, j) in &rows {
            let h = j.dot(&chol.solve(j)).clamp(0.0, 1.0);
            ss[*c] += e * e;
            dof[*c] += 1.0 - h;
        }
    }
    (ss, dof)
}

/// The residual standard deviation of every channel over the moving samples, corrected
/// for the nuisances fitted to each sample (its leverage), and never below its noise at
/// rest.
pub(crate) fn motion_sigma(p: &Params, pr: &Problem, x: &Nuisances) -> Vec<f64> {
    let (ss, dof) = moving_sums(p, pr, x);
    ss.iter()
        .zip(&dof)
        .zip(&pr.sigma_rest)
        .map(|((s, &d), &rest)| {
            if d > 0.5 {
                (s / d).sqrt().max(FLOOR * rest)
            } else {
                rest
            }
        })
        .collect()
}

/// Root-mean-square residual of every accelerometer over the moving samples (m/s²; `NaN`
/// for a sensor with no reading in range): the rigid-body model with the rate the gyros
/// read and `f`, `ω̇` fitted by weighted least squares (gyro-aided), as a compensator would
/// use it, over the samples where every gyro channel is in range; without gyros, with the
/// fitted nuisance.
pub(crate) fn moving_rms(p: &Params, pr: &Problem, x: &Nuisances) -> Vec<f64> {
    if p.gyros() == 0 {
        return fitted_rms(p, pr, x);
    }
    let n = pr.accels();
    let mut ss = vec![0.0; n];
    let mut count = vec![0usize; n];
    for &s in &pr.moving {
        let clipped = pr
            .log
            .gyro(s)
            .iter()
            .enumerate()
            .any(|(ch, &g)| !pr.gyro_valid(ch, g));
        if clipped {
            continue;
        }
        let Some(w) = gyro_rate(p, pr, s, false) else {
            continue;
        };
        let Some(xs) = linear_part(p, pr, s, &w) else {
            continue;
        };
        let wm = centripetal_matrix(&w);
        for (i, &y) in pr.log.accel(s).iter().enumerate() {
            if pr.accel_valid(i, y) {
                let e = y - accel_terms(p, i, &xs, &wm).predicted;
                ss[i] += e * e;
                count[i] += 1;
            }
        }
    }
    (0..n)
        .map(|i| {
            if count[i] == 0 {
                f64::NAN
            } else {
                (ss[i] / count[i] as f64).sqrt()
            }
        })
        .collect()
}

/// Root-mean-square residual of every accelerometer over the samples at rest (m/s²): each
/// window's spread about its mean plus its mean's misfit, over every sample of every
/// window.
pub(crate) fn rest_rms(p: &Params, pr: &Problem, x: &Nuisances) -> Vec<f64> {
    let n = pr.accels();
    (0..n)
        .map(|i| {
            let (mut ss, mut count) = (0.0, 0usize);
            for (win, f) in pr.windows.iter().zip(&x.window_force) {
                let y = win.accel_mean[i];
                if pr.accel_valid(i, y) {
                    let e = y - p.k[i].dot(f) - p.b[i];
                    ss += win.sum_squares[i] + win.count() as f64 * e * e;
                    count += win.count();
                }
            }
            if count == 0 {
                f64::NAN
            } else {
                (ss / count as f64).sqrt()
            }
        })
        .collect()
}

/// Root-mean-square residual of every accelerometer over the moving samples with the
/// fitted nuisances.
fn fitted_rms(p: &Params, pr: &Problem, x: &Nuisances) -> Vec<f64> {
    let n = pr.accels();
    let mut ss = vec![0.0; n];
    let mut count = vec![0usize; n];
    for (&s, xs) in pr.moving.iter().zip(&x.moving) {
        let Some(xs) = xs else { continue };
        let wm = centripetal_matrix(&rate(xs));
        for (i, &y) in pr.log.accel(s).iter().enumerate() {
            if pr.accel_valid(i, y) {
                let e = y - accel_terms(p, i, xs, &wm).predicted;
                ss[i] += e * e;
                count[i] += 1;
            }
        }
    }
    (0..n)
        .map(|i| {
            if count[i] == 0 {
                f64::NAN
            } else {
                (ss[i] / count[i] as f64).sqrt()
            }
        })
        .collect()
}
