//! The directions of θ the data cannot or can hardly tell: the exact gauges, found
//! analytically and checked numerically, and the directions held at their nominal values
//! because the data determine them worse than their tolerance (`docs/calibration.md` §2).
//!
//! Everything is computed in tolerance units: each parameter divided by its
//! [`Tolerances`] entry, so that "σ above 1" means "the data know it worse than the drawing
//! does".

use super::params::Params;
use crate::error::{ParameterError, Requirement};
use faer::{Mat, Side};
use nalgebra::{Matrix3, Vector3};

/// How well the nominal array is known before calibration, per kind of parameter: the
/// unit in which the calibration judges whether the data determine a direction. A
/// direction of θ whose Cramér–Rao σ exceeds one unit is held at its nominal value and
/// reported.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
#[non_exhaustive]
pub struct Tolerances {
    /// Positions (m).
    pub position: f64,
    /// Gain vectors `s u` (dimensionless: a scale fraction, or an axis angle in rad).
    pub gain: f64,
    /// Accelerometer biases (m/s²).
    pub bias: f64,
    /// Gyro gain entries (dimensionless).
    pub gyro_gain: f64,
    /// Gyro biases (rad/s).
    pub gyro_bias: f64,
}

impl Default for Tolerances {
    /// 1 mm, 1 %, 0.1 m/s², 1 %, 0.01 rad/s.
    fn default() -> Self {
        Self {
            position: 1e-3,
            gain: 0.01,
            bias: 0.1,
            gyro_gain: 0.01,
            gyro_bias: 0.01,
        }
    }
}

impl Tolerances {
    pub(crate) fn validate(&self) -> Result<(), ParameterError> {
        Requirement::Positive.check("tolerances.position", self.position)?;
        Requirement::Positive.check("tolerances.gain", self.gain)?;
        Requirement::Positive.check("tolerances.bias", self.bias)?;
        Requirement::Positive.check("tolerances.gyro_gain", self.gyro_gain)?;
        Requirement::Positive.check("tolerances.gyro_bias", self.gyro_bias)?;
        Ok(())
    }

    /// The unit of every flat parameter of `p`.
    pub(crate) fn units(&self, p: &Params) -> Vec<f64> {
        let mut d = Vec::with_capacity(p.dim());
        for _ in 0..p.accels() {
            d.extend([self.gain; 3]);
            d.push(self.bias);
            d.extend([self.position; 3]);
        }
        for _ in 0..p.gyros() {
            d.extend([self.gyro_gain; 9]);
            d.extend([self.gyro_bias; 3]);
        }
        d
    }
}

/// The seven exact gauges of the model at `p`, as columns (flat, unscaled): the common
/// translation of the positions (x, y, z), the rotation of the frame (about x, y, z), and
/// the scale between positions and gyro gains (`r ↦ λ² r`, `G ↦ λ G`).
pub(crate) fn gauge_basis(p: &Params) -> Mat<f64> {
    let dim = p.dim();
    let n = p.accels();
    let mut g = Mat::<f64>::zeros(dim, 7);
    for a in 0..3 {
        let e = Vector3::ith(a, 1.0);
        let skew = e.cross_matrix();
        for i in 0..n {
            let o = Params::accel_base(i);
            g[(o + 4 + a, a)] = 1.0;
            let dk = e.cross(&p.k[i]);
            let dr = e.cross(&p.r[i]);
            for c in 0..3 {
                g[(o + c, 3 + a)] = dk[c];
                g[(o + 4 + c, 3 + a)] = dr[c];
                g[(o + 4 + c, 6)] = 2.0 * p.r[i][c];
            }
        }
        for j in 0..p.gyros() {
            let o = Params::gyro_base(n, j);
            let dg: Matrix3<f64> = -(p.g[j] * skew);
            for row in 0..3 {
                for col in 0..3 {
                    g[(o + 3 * row + col, 3 + a)] = dg[(row, col)];
                    g[(o + 3 * row + col, 6)] = p.g[j][(row, col)];
                }
            }
        }
    }
    g
}

/// An orthonormal basis of the complement of the column space of `m` (`rows × cols`, of
/// full column rank), from a complete QR.
pub(crate) fn complement(m: &Mat<f64>) -> Mat<f64> {
    let qr = m.qr();
    let q = qr.compute_Q();
    q.subcols(m.ncols(), m.nrows() - m.ncols()).to_owned()
}

/// The information in tolerance units, split over the complement of the gauges into
/// directions the data determine (eigenvalue ≥ 1) and directions they do not.
#[derive(Debug, Clone)]
pub(crate) struct Split {
    /// Tolerance unit of each flat parameter.
    pub units: Vec<f64>,
    /// Orthonormal basis (tolerance units) of the determined directions.
    pub free: Mat<f64>,
    /// Their eigenvalues of the information.
    pub free_info: Vec<f64>,
    /// Orthonormal basis (tolerance units) of the held directions.
    pub held: Mat<f64>,
    /// Their eigenvalues of the information.
    pub held_info: Vec<f64>,
}

/// Scale `s` (unscaled information) into tolerance units: `D S D`.
pub(crate) fn scaled_information(s: &Mat<f64>, units: &[f64]) -> Mat<f64> {
    Mat::from_fn(s.nrows(), s.ncols(), |a, b| s[(a, b)] * units[a] * units[b])
}

/// Split the information `s` at `p` by the tolerances.
pub(crate) fn split(p: &Params, s: &Mat<f64>, tol: &Tolerances) -> Option<Split> {
    let units = tol.units(p);
    let sd = scaled_information(s, &units);
    let gauges = gauge_basis(p);
    let gauges_scaled = Mat::from_fn(gauges.nrows(), gauges.ncols(), |a, b| {
        gauges[(a, b)] / units[a]
    });
    let z = complement(&gauges_scaled);
    let reduced = z.transpose() * &sd * &z;
    let eig = reduced.self_adjoint_eigen(Side::Lower).ok()?;
    let vals: Vec<f64> = (0..reduced.nrows()).map(|k| eig.S()[k]).collect();
    let v = eig.U();
    let free_idx: Vec<usize> = (0..vals.len()).filter(|&k| vals[k] >= 1.0).collect();
    let held_idx: Vec<usize> = (0..vals.len()).filter(|&k| vals[k] < 1.0).collect();
    let pick = |idx: &[usize]| {
        let mut out = Mat::<f64>::zeros(z.nrows(), idx.len());
        let zv = &z * v;
        for (c, &k) in idx.iter().enumerate() {
            out.col_mut(c).copy_from(zv.col(k));
        }
        out
    };
    Some(Split {
        free: pick(&free_idx),
        free_info: free_idx.iter().map(|&k| vals[k]).collect(),
        held: pick(&held_idx),
        held_info: held_idx.iter().map(|&k| vals[k]).collect(),
        units,
    })
}

/// How the numerical null space of the information matches the analytic gauges: the
/// number of eigenvalues (tolerance units) below `1e-9` of the largest, and the smallest
/// cosine of the principal angles between that space and the gauges (1 for a perfect
/// match; over the smaller of the two dimensions).
pub(crate) fn gauge_check(p: &Params, s: &Mat<f64>, tol: &Tolerances) -> Option<(usize, f64)> {
    let units = tol.units(p);
    let sd = scaled_information(s, &units);
    let eig = sd.self_adjoint_eigen(Side::Lower).ok()?;
    let n = sd.nrows();
    let max = (0..n).map(|k| eig.S()[k].abs()).fold(0.0, f64::max);
    let null: Vec<usize> = (0..n).filter(|&k| eig.S()[k] < 1e-9 * max).collect();
    let gauges = gauge_basis(p);
    let gs = Mat::from_fn(gauges.nrows(), gauges.ncols(), |a, b| {
        gauges[(a, b)] / units[a]
    });
    let qg = gs.qr().compute_thin_Q();
    let mut nb = Mat::<f64>::zeros(n, null.len());
    for (c, &k) in null.iter().enumerate() {
        nb.col_mut(c).copy_from(eig.U().col(k));
    }
    if null.is_empty() {
        return Some((0, 0.0));
    }
    let cross = qg.transpose() * &nb;
    let sv = cross.singular_values().ok()?;
    let m = gauges.ncols().min(null.len());
    let min_cos = sv.iter().take(m).copied().fold(1.0, f64::min);
    Some((null.len(), min_cos))
}
