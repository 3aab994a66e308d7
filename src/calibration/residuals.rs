//! Residuals per channel: the noise the model leaves in motion (the weights of the moving
//! samples) and the root-mean-square residuals the report gives before and after.

use super::forward::{accel_terms, centripetal_matrix, gyro_predicted, rate};
use super::params::Params;
use super::problem::{Nuisances, Problem, gyro_rate, linear_part};

/// Floor of any standard deviation used as a weight, relative to the channel's noise at
/// rest: a channel the model fits exactly still counts as noisy as at rest.
const FLOOR: f64 = 1.0;

/// Sums of squared residuals and counts per channel over the moving samples
/// (accelerometers then gyro channels), and the number of readings per used sample.
fn moving_sums(p: &Params, pr: &Problem, x: &Nuisances) -> (Vec<f64>, Vec<usize>, f64) {
    let n = pr.accels();
    let channels = n + 3 * p.gyros();
    let mut ss = vec![0.0; channels];
    let mut count = vec![0usize; channels];
    let mut readings = 0usize;
    let mut samples = 0usize;
    for (&s, xs) in pr.moving.iter().zip(&x.moving) {
        let Some(xs) = xs else { continue };
        samples += 1;
        let w = rate(xs);
        let wm = centripetal_matrix(&w);
        for (i, &y) in pr.log.accel(s).iter().enumerate() {
            if pr.accel_valid(i, y) {
                let e = y - accel_terms(p, i, xs, &wm).predicted;
                ss[i] += e * e;
                count[i] += 1;
                readings += 1;
            }
        }
        for (ch, &g) in pr.log.gyro(s).iter().enumerate() {
            if pr.gyro_valid(ch, g) {
                let e = g - gyro_predicted(p, ch / 3, ch % 3, &w);
                ss[n + ch] += e * e;
                count[n + ch] += 1;
                readings += 1;
            }
        }
    }
    let per_sample = if samples > 0 { readings as f64 / samples as f64 } else { 0.0 };
    (ss, count, per_sample)
}

/// The residual standard deviation of every channel over the moving samples, corrected
/// for the nine nuisances fitted to each sample's readings, and never below its noise at
/// rest.
pub(crate) fn motion_sigma(p: &Params, pr: &Problem, x: &Nuisances) -> Vec<f64> {
    let (ss, count, per_sample) = moving_sums(p, pr, x);
    let dof = if per_sample > 9.0 { per_sample / (per_sample - 9.0) } else { 1.0 };
    ss.iter()
        .zip(&count)
        .zip(&pr.sigma_rest)
        .map(|((s, &c), &rest)| {
            if c == 0 {
                rest
            } else {
                ((s / c as f64) * dof).sqrt().max(FLOOR * rest)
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
        let (ss, count, _) = moving_sums(p, pr, x);
        return (0..pr.accels())
            .map(|i| if count[i] == 0 { f64::NAN } else { (ss[i] / count[i] as f64).sqrt() })
            .collect();
    }
    let n = pr.accels();
    let mut ss = vec![0.0; n];
    let mut count = vec![0usize; n];
    for &s in &pr.moving {
        let clipped = pr.log.gyro(s).iter().enumerate().any(|(ch, &g)| !pr.gyro_valid(ch, g));
        if clipped {
            continue;
        }
        let Some(w) = gyro_rate(p, pr, s, false) else { continue };
        let Some(xs) = linear_part(p, pr, s, &w) else { continue };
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
        .map(|i| if count[i] == 0 { f64::NAN } else { (ss[i] / count[i] as f64).sqrt() })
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
            if count == 0 { f64::NAN } else { (ss / count as f64).sqrt() }
        })
        .collect()
}
