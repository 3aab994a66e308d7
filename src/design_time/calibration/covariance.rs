//! The Cramér–Rao covariance of the calibration in its final gauge.
//!
//! The information `S` is singular along the gauges and tiny along the held directions.
//! The reported covariance is its inverse on the parameters that satisfy the gauge
//! conditions (positions' centroid at the nominal one, axes turned onto the nominal ones,
//! the gyro scale as fixed) and leave the held directions alone: `C = Z (Zᵀ S Z)⁻¹ Zᵀ`
//! with `Z` a basis of that subspace. The gyro scale fixed by the closure adds its own
//! variance along the scale gauge (`docs/calibration.md` §5).

use super::params::Params;
use super::subspace::{Split, complement, gauge_basis, scaled_information};
use faer::linalg::solvers::DenseSolveCore;
use faer::linalg::solvers::Solve;
use faer::{Mat, Side};
use nalgebra::Vector3;

/// The conditions that fix the gauges at `p`, as columns `A` of `Aᵀ δθ = 0`: centroid
/// (3), the Procrustes condition `Σ û_i × u_i⁰ = 0` (3), and the scale (1; the gyro gain
/// scale, or without gyros the spread of the positions).
pub(crate) fn gauge_conditions(p: &Params, nominal_axes: &[Vector3<f64>]) -> Mat<f64> {
    let dim = p.dim();
    let n = p.accels();
    let mut a = Mat::<f64>::zeros(dim, 7);
    let centroid = p.centroid();
    for (i, axis) in nominal_axes.iter().enumerate().take(n) {
        let o = Params::accel_base(i);
        for c in 0..3 {
            a[(o + 4 + c, c)] = 1.0 / n as f64;
        }
        let s = p.k[i].norm();
        let u = p.k[i] / s;
        let proj = (nalgebra::Matrix3::identity() - u * u.transpose()) / s;
        let d = -(axis.cross_matrix()) * proj;
        for row in 0..3 {
            for col in 0..3 {
                a[(o + col, 3 + row)] = d[(row, col)];
            }
        }
        if p.gyros() == 0 {
            let dr = (p.r[i] - centroid) * 2.0;
            for c in 0..3 {
                a[(o + 4 + c, 6)] = dr[c];
            }
        }
    }
    for j in 0..p.gyros() {
        let o = Params::gyro_base(n, j);
        if let Some(inv) = p.g[j].try_inverse() {
            let d = inv.transpose() / p.gyros() as f64;
            for row in 0..3 {
                for col in 0..3 {
                    a[(o + 3 * row + col, 6)] = d[(row, col)];
                }
            }
        }
    }
    a
}

/// The covariance of θ at `p` (flat, unscaled) from its information `s`, with the gauges
/// fixed by `conditions` and the held directions of `held` kept, plus `scale_var` (the
/// variance of `log λ` from the closure) along the scale gauge.
pub(crate) fn covariance(
    p: &Params,
    s: &Mat<f64>,
    held: &Split,
    conditions: &Mat<f64>,
    scale_var: f64,
) -> Option<Mat<f64>> {
    let units = &held.units;
    let dim = p.dim();
    let nh = held.held.ncols();
    // conditions in tolerance units: Aᵀ δθ = (D A)ᵀ δθ̃
    let mut a = Mat::<f64>::zeros(dim, 7 + nh);
    for c in 0..7 {
        for r in 0..dim {
            a[(r, c)] = conditions[(r, c)] * units[r];
        }
    }
    for c in 0..nh {
        a.col_mut(7 + c).copy_from(held.held.col(c));
    }
    let z = complement(&a);
    let sd = scaled_information(s, units);
    let reduced = z.transpose() * &sd * &z;
    let inv = symmetric_inverse(&reduced)?;
    let mut cov = &z * &inv * z.transpose();
    if scale_var > 0.0 {
        // the scale gauge, moved onto the translation and rotation conditions
        let g = gauge_basis(p);
        let gs = Mat::from_fn(dim, 7, |r, c| g[(r, c)] / units[r]);
        let a6 = a.subcols(0, 6).to_owned();
        let g6 = gs.subcols(0, 6).to_owned();
        let m = a6.transpose() * &g6;
        let rhs = a6.transpose() * gs.col(6).as_mat();
        let coef = m.partial_piv_lu().solve(&rhs);
        let n = gs.col(6).as_mat() - &g6 * &coef;
        cov += (n.as_ref() * n.transpose()) * scale_var;
    }
    Some(Mat::from_fn(dim, dim, |r, c| {
        cov[(r, c)] * units[r] * units[c]
    }))
}

/// The inverse of a symmetric positive definite matrix (Cholesky), `None` when it is not.
fn symmetric_inverse(m: &Mat<f64>) -> Option<Mat<f64>> {
    let llt = m.llt(Side::Lower).ok()?;
    let inv = llt.inverse();
    let finite = inv.col_iter().all(|c| c.iter().all(|v| v.is_finite()));
    finite.then_some(inv)
}
