//! A double-double (≈ 106-bit significand, unit round-off ≈ 1.2e-32) reference for weighted
//! least squares, independent of the library's code path: weights `1/σ_i` formed in
//! double-double, the whitened design orthogonalised by classical Gram–Schmidt twice (CGS2,
//! orthogonal to working precision whatever the conditioning), and the gains and covariance
//! from back substitution. Its error is of order `1e-32 · κ(W G)`, far below anything an
//! f64 design can reach for the problems of these tests (κ(W G) ≤ 1e15).
//!
//! Arithmetic after Dekker (1971) and Hida, Li & Bailey (2001): `two_sum`, `two_prod` by
//! fused multiply-add, division by two correction steps, square root by one Newton step.
#![allow(dead_code, clippy::needless_range_loop)]

use nalgebra::DMatrix;
use std::ops::{Add, Div, Mul, Neg, Sub};

/// A double-double number `hi + lo`, `|lo| ≤ ulp(hi)/2`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dd {
    /// Leading part.
    pub hi: f64,
    /// Trailing part.
    pub lo: f64,
}

fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let bb = s - a;
    (s, (a - (s - bb)) + (b - bb))
}

fn quick_two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    (s, b - (s - a))
}

impl Dd {
    /// Zero.
    pub const ZERO: Dd = Dd { hi: 0.0, lo: 0.0 };

    /// An f64, exactly.
    pub fn from(x: f64) -> Self {
        Dd { hi: x, lo: 0.0 }
    }

    /// Rounded to f64.
    pub fn to_f64(self) -> f64 {
        self.hi + self.lo
    }

    fn norm(hi: f64, lo: f64) -> Self {
        let (hi, lo) = quick_two_sum(hi, lo);
        Dd { hi, lo }
    }

    /// `√self` (self ≥ 0).
    pub fn sqrt(self) -> Self {
        if self.hi <= 0.0 {
            return Dd::ZERO;
        }
        let s = Dd::from(self.hi.sqrt());
        s + (self - s * s) / (s * Dd::from(2.0))
    }
}

impl Add for Dd {
    type Output = Dd;
    fn add(self, y: Dd) -> Dd {
        let (s, e) = two_sum(self.hi, y.hi);
        let (t, f) = two_sum(self.lo, y.lo);
        let (s, e) = quick_two_sum(s, e + t);
        Dd::norm(s, e + f)
    }
}

impl Neg for Dd {
    type Output = Dd;
    fn neg(self) -> Dd {
        Dd {
            hi: -self.hi,
            lo: -self.lo,
        }
    }
}

impl Sub for Dd {
    type Output = Dd;
    fn sub(self, y: Dd) -> Dd {
        self + (-y)
    }
}

impl Mul for Dd {
    type Output = Dd;
    fn mul(self, y: Dd) -> Dd {
        let p = self.hi * y.hi;
        let e = self.hi.mul_add(y.hi, -p);
        Dd::norm(p, e + (self.hi * y.lo + self.lo * y.hi))
    }
}

impl Div for Dd {
    type Output = Dd;
    fn div(self, y: Dd) -> Dd {
        let q1 = self.hi / y.hi;
        let r = self - y * Dd::from(q1);
        let q2 = r.hi / y.hi;
        let r = r - y * Dd::from(q2);
        let q3 = r.hi / y.hi;
        Dd::from(q1) + Dd::from(q2) + Dd::from(q3)
    }
}

fn dot(a: &[Dd], b: &[Dd]) -> Dd {
    a.iter().zip(b).fold(Dd::ZERO, |s, (x, y)| s + *x * *y)
}

/// The weighted least-squares solution operator of the full-column-rank design `g` (N×p)
/// with noise stds `stds`: the gain `K = (Gᵀ R⁻¹ G)⁻¹ Gᵀ R⁻¹` (p×N) and the covariance
/// `(Gᵀ R⁻¹ G)⁻¹` (p×p), `R = diag σ²`, both rounded to f64 at the end.
///
/// # Panics
/// When `g` is not of full column rank to double-double precision.
pub fn wls(g: &DMatrix<f64>, stds: &[f64]) -> (DMatrix<f64>, DMatrix<f64>) {
    let (n, p) = g.shape();
    let w: Vec<Dd> = stds.iter().map(|&s| Dd::from(1.0) / Dd::from(s)).collect();
    // whitened columns
    let cols: Vec<Vec<Dd>> = (0..p)
        .map(|j| (0..n).map(|i| Dd::from(g[(i, j)]) * w[i]).collect())
        .collect();
    // CGS2: A = Q R, Q orthonormal columns, R upper triangular
    let mut q: Vec<Vec<Dd>> = Vec::with_capacity(p);
    let mut r = vec![vec![Dd::ZERO; p]; p];
    for (j, c) in cols.iter().enumerate() {
        let mut v = c.clone();
        for _ in 0..2 {
            for (k, qk) in q.iter().enumerate() {
                let d = dot(qk, &v);
                r[k][j] = r[k][j] + d;
                for (vi, qi) in v.iter_mut().zip(qk) {
                    *vi = *vi - d * *qi;
                }
            }
        }
        let norm = dot(&v, &v).sqrt();
        assert!(norm.hi > 0.0, "design not of full column rank");
        r[j][j] = norm;
        q.push(v.iter().map(|x| *x / norm).collect());
    }
    // R⁻¹ by back substitution
    let mut rinv = vec![vec![Dd::ZERO; p]; p];
    for col in 0..p {
        for i in (0..p).rev() {
            let mut s = if i == col { Dd::from(1.0) } else { Dd::ZERO };
            for k in i + 1..p {
                s = s - r[i][k] * rinv[k][col];
            }
            rinv[i][col] = s / r[i][i];
        }
    }
    // K = R⁻¹ Qᵀ W, Cov = R⁻¹ R⁻ᵀ
    let k = DMatrix::from_fn(p, n, |a, i| {
        let s = (0..p).fold(Dd::ZERO, |s, b| s + rinv[a][b] * q[b][i]);
        (s * w[i]).to_f64()
    });
    let cov = DMatrix::from_fn(p, p, |a, b| {
        (0..p)
            .fold(Dd::ZERO, |s, c| s + rinv[a][c] * rinv[b][c])
            .to_f64()
    });
    (k, cov)
}
