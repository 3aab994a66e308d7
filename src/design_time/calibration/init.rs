//! The starting point of the iteration: the nominal array, its gyro biases and
//! accelerometer gains fitted to the poses at rest, and the gyros' relative gains.

use super::error::CalibrationError;
use super::params::Params;
use super::problem::{Problem, solve_window};
use nalgebra::{Matrix3, Matrix4, Vector3, Vector4};

/// Rounds of the alternating fit of gains, biases and gravity vectors at rest.
const REST_ROUNDS: usize = 30;

/// Two gravity directions closer than this (rad) count as one orientation.
const SAME_ORIENTATION: f64 = 10.0 * core::f64::consts::PI / 180.0;

/// Orientations to gravity a calibration needs at rest (distinct, spanning 3 directions).
pub(crate) const MIN_ORIENTATIONS: usize = 6;

/// The gyro biases: the mean gyro reading at rest (where `ω = 0`).
pub(crate) fn gyro_biases(p: &mut Params, pr: &Problem) {
    let total: f64 = pr.windows.iter().map(|w| w.count() as f64).sum();
    for j in 0..p.gyros() {
        let mut c = Vector3::zeros();
        for w in &pr.windows {
            for m in 0..3 {
                c[m] += w.gyro_mean[3 * j + m] * w.count() as f64;
            }
        }
        p.c[j] = c / total;
    }
}

/// Check that the windows at rest show gravity in enough distinct orientations, spanning
/// all three directions, at the nominal gains.
pub(crate) fn check_orientations(p: &Params, pr: &Problem) -> Result<(), CalibrationError> {
    let dirs: Vec<Vector3<f64>> = (0..pr.windows.len())
        .map(|w| solve_window(p, pr, w, None).normalize())
        .collect();
    let mut distinct: Vec<Vector3<f64>> = Vec::new();
    for d in &dirs {
        if distinct
            .iter()
            .all(|e| e.dot(d).clamp(-1.0, 1.0).acos() > SAME_ORIENTATION)
        {
            distinct.push(*d);
        }
    }
    let scatter = distinct
        .iter()
        .fold(Matrix3::zeros(), |m, d| m + d * d.transpose());
    let eig = scatter.symmetric_eigenvalues();
    let max = eig.max();
    let rank = eig.iter().filter(|&&l| l > 1e-2 * max).count();
    if distinct.len() < MIN_ORIENTATIONS || rank < 3 {
        return Err(CalibrationError::TooFewOrientations {
            orientations: distinct.len(),
            rank,
            needed: MIN_ORIENTATIONS,
        });
    }
    Ok(())
}

/// Gains and biases of every accelerometer fitted to the windows at rest by alternating
/// least squares (gravity vectors on the sphere `|f| = g`, then each sensor's `(k, b)`),
/// and the result turned back to the nominal axes (the fit leaves the frame's rotation
/// free).
pub(crate) fn rest_gains(p: &mut Params, pr: &Problem, nominal: &Params) {
    let n = p.accels();
    let mut forces: Vec<Vector3<f64>> = (0..pr.windows.len())
        .map(|w| solve_window(p, pr, w, None))
        .collect();
    for _ in 0..REST_ROUNDS {
        for i in 0..n {
            let mut h = Matrix4::zeros();
            let mut r = Vector4::zeros();
            for (win, f) in pr.windows.iter().zip(&forces) {
                let y = win.accel_mean[i];
                if !pr.accel_valid(i, y) {
                    continue;
                }
                let row = Vector4::new(f.x, f.y, f.z, 1.0);
                h += row * row.transpose() * win.count() as f64;
                r += row * (y * win.count() as f64);
            }
            if let Some(sol) = h.cholesky().map(|c| c.solve(&r)) {
                p.k[i] = Vector3::new(sol[0], sol[1], sol[2]);
                p.b[i] = sol[3];
            }
        }
        forces = (0..pr.windows.len())
            .map(|w| solve_window(p, pr, w, Some(&forces[w])))
            .collect();
    }
    let q = procrustes(&p.k, &nominal.k);
    for k in &mut p.k {
        *k = q * *k;
    }
}

/// The rotation `Q` that best turns the directions of `k` onto those of `target`
/// (orthogonal Procrustes on unit vectors).
pub(crate) fn procrustes(k: &[Vector3<f64>], target: &[Vector3<f64>]) -> Matrix3<f64> {
    let m = k.iter().zip(target).fold(Matrix3::zeros(), |m, (a, b)| {
        m + b.normalize() * a.normalize().transpose()
    });
    let svd = m.svd(true, true);
    let (u, vt) = (svd.u.unwrap(), svd.v_t.unwrap());
    let d = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, (u * vt).determinant().signum()));
    u * d * vt
}

/// Each gyro's gain relative to the others: regress its readings on the mean rate of all
/// triads over the moving samples where every channel is in range, keeping the common
/// scale of the nominal gains (the scale gauge).
pub(crate) fn relative_gyro_gains(p: &mut Params, pr: &Problem) {
    let m = p.gyros();
    if m < 2 {
        return;
    }
    let scale = p.gyro_scale();
    let rows: Vec<usize> = pr
        .moving
        .iter()
        .copied()
        .filter(|&s| {
            pr.log
                .gyro(s)
                .iter()
                .enumerate()
                .all(|(ch, &g)| pr.gyro_valid(ch, g))
        })
        .collect();
    if rows.len() < 30 {
        return;
    }
    for _ in 0..3 {
        let inv: Vec<Option<Matrix3<f64>>> = p.g.iter().map(|g| g.try_inverse()).collect();
        if inv.iter().any(Option::is_none) {
            return;
        }
        let mut hs = vec![Matrix3::zeros(); m];
        let mut rs = vec![Matrix3::zeros(); m];
        for &s in &rows {
            let g = pr.log.gyro(s);
            let reading = |j: usize| Vector3::new(g[3 * j], g[3 * j + 1], g[3 * j + 2]) - p.c[j];
            let w = (0..m)
                .map(|j| inv[j].unwrap() * reading(j))
                .fold(Vector3::zeros(), |a, b| a + b)
                / m as f64;
            for j in 0..m {
                hs[j] += w * w.transpose();
                rs[j] += reading(j) * w.transpose();
            }
        }
        for j in 0..m {
            if let Some(hi) = hs[j].try_inverse() {
                p.g[j] = rs[j] * hi;
            }
        }
        let now = p.gyro_scale();
        for g in &mut p.g {
            *g *= scale / now;
        }
    }
}
