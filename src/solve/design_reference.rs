//! A frozen copy of the design as it was before the issue-11 performance work (test only):
//! the reference the optimised [`super::design`] is checked against (same identifiability
//! answers; gains and covariances equal to 1e-12 relative on generic layouts).
//!
//! Nothing here is used outside the tests; do not "fix" it, it is the reference.

#![allow(dead_code)]

use super::Observability;
use crate::error::SolveError;
use crate::model::Regressor;
use crate::numeric;
use crate::solve::Mode;
use faer::{Mat, MatRef};
use nalgebra::{DMatrix, Matrix3, SMatrix, Vector3};

/// The full design of a mode with its columns equilibrated by unit blocks.
struct Equilibrated {
    /// `[F C T]` gyro-free, `[F T]` gyro-aided, every block divided by its RMS column norm.
    m: Mat<f64>,
    /// The divisor of every column.
    scales: Vec<f64>,
    /// Number of nuisance columns before the 3 tangential ones (9 gyro-free, 3 gyro-aided).
    nuisance: usize,
}

impl Equilibrated {
    fn of(reg: &Regressor, mode: Mode) -> Self {
        let blocks: Vec<&DMatrix<f64>> = match mode {
            Mode::GyroFree => vec![&reg.force, &reg.centripetal, &reg.tangential],
            Mode::GyroAided => vec![&reg.force, &reg.tangential],
        };
        let mut scales = Vec::with_capacity(12);
        for b in &blocks {
            let rms = numeric::norm(b.as_slice().iter().copied()) / (b.ncols() as f64).sqrt();
            let rms = if rms > 0.0 { rms } else { 1.0 };
            scales.extend(std::iter::repeat_n(rms, b.ncols()));
        }
        let columns: Vec<(&DMatrix<f64>, usize)> = blocks
            .iter()
            .flat_map(|b| (0..b.ncols()).map(move |c| (*b, c)))
            .collect();
        let m = Mat::from_fn(reg.sensors(), columns.len(), |i, j| {
            let (b, c) = columns[j];
            b[(i, c)] / scales[j]
        });
        Self {
            m,
            nuisance: scales.len() - 3,
            scales,
        }
    }

    /// Scale of the tangential block (m): `T = T̂ · scale`, so ω̇ = (solution for T̂) / scale.
    fn tangential_scale(&self) -> f64 {
        self.scales[self.nuisance]
    }
}

/// A full SVD: `s` has one entry per column (padded with zeros).
struct Svd {
    u: Mat<f64>,
    s: Vec<f64>,
    v: Mat<f64>,
}

/// SVD of a small matrix (at most 12 × 12: blocks of the geometry's `R`).
fn small_svd(m: MatRef<'_, f64>, stage: &'static str) -> Result<Svd, SolveError> {
    let f = m.svd().map_err(|_| SolveError::Factorization { stage })?;
    let sv = f.S().column_vector();
    let mut s: Vec<f64> = (0..sv.nrows()).map(|i| sv[i]).collect();
    s.resize(m.ncols(), 0.0);
    if s.iter().any(|x| !x.is_finite()) {
        return Err(SolveError::Factorization { stage });
    }
    Ok(Svd {
        u: f.U().to_owned(),
        s,
        v: f.V().to_owned(),
    })
}

/// Number of singular values above `tol · reference`.
fn rank(s: &[f64], reference: f64, tol: f64) -> usize {
    s.iter()
        .filter(|&&x| x > tol * reference && x > 0.0)
        .count()
}

/// Orthonormal basis (columns) of the range of `m`: its left singular vectors whose singular
/// values exceed `tol · σ_max`.
fn range_basis(m: MatRef<'_, f64>, tol: f64, stage: &'static str) -> Result<Mat<f64>, SolveError> {
    let f = small_svd(m, stage)?;
    let r = rank(&f.s, f.s[0], tol).min(f.u.ncols());
    Ok(f.u.subcols(0, r).to_owned())
}

/// `(I − B Bᵀ) m` for an orthonormal basis `B`.
fn project_out(basis: MatRef<'_, f64>, m: MatRef<'_, f64>) -> Mat<f64> {
    if basis.ncols() == 0 {
        return m.to_owned();
    }
    let inside = basis * (basis.transpose() * m);
    m - inside
}

/// What is left of three columns after projecting out a range.
struct Projected {
    rank: usize,
    /// Singular values relative to the largest one of the columns before the projection.
    relative: [f64; 3],
    /// Right singular vectors (3 × 3), best determined first.
    directions: Mat<f64>,
    /// `σ_max / σ_min` of the projection (infinite below rank 3).
    condition: f64,
}

fn projected(
    basis: MatRef<'_, f64>,
    columns: MatRef<'_, f64>,
    tol: f64,
    stage: &'static str,
) -> Result<Projected, SolveError> {
    let reference = small_svd(columns, stage)?.s[0];
    let f = small_svd(project_out(basis, columns).as_ref(), stage)?;
    let rank = if reference > 0.0 {
        rank(&f.s, reference, tol)
    } else {
        0
    };
    let rel = |k: usize| {
        if reference > 0.0 {
            f.s[k] / reference
        } else {
            0.0
        }
    };
    Ok(Projected {
        rank,
        relative: [rel(0), rel(1), rel(2)],
        condition: if rank == 3 {
            f.s[0] / f.s[2]
        } else {
            f64::INFINITY
        },
        directions: f.v,
    })
}

/// Column `j` of a 3-row matrix.
fn column3(v: &Mat<f64>, j: usize) -> Vector3<f64> {
    Vector3::new(v[(0, j)], v[(1, j)], v[(2, j)])
}

/// The rank decisions of one mode on the equilibrated geometry (module docs, step 2).
struct Geometry {
    eq: Equilibrated,
    observability: Observability,
    /// Orthonormal basis (N × nuisance rank) of the nuisance range, gyro-free and only when
    /// identifiable: the nuisance columns of the weighted solve.
    nuisance_basis: Option<Mat<f64>>,
}

impl Geometry {
    fn of(reg: &Regressor, mode: Mode, tol: f64) -> Result<Self, SolveError> {
        let eq = Equilibrated::of(reg, mode);
        let qr = eq.m.qr();
        let r = qr.thin_R();
        let (rn, rt) = (r.subcols(0, eq.nuisance), r.subcols(eq.nuisance, 3));
        let nuisance = range_basis(rn, tol, "SVD of the equilibrated nuisance columns")?;
        let wdot = projected(
            nuisance.as_ref(),
            rt,
            tol,
            "SVD of the tangential columns without the nuisance",
        )?;
        let mut obs = Observability {
            mode,
            observable_rank: wdot.rank,
            observable_directions: (0..wdot.rank)
                .map(|j| column3(&wdot.directions, j))
                .collect(),
            unobservable_directions: (wdot.rank..3)
                .map(|j| column3(&wdot.directions, j))
                .collect(),
            relative_singular_values: wdot.relative,
            nuisance_rank: nuisance.ncols(),
            design_rank: nuisance.ncols() + wdot.rank,
            force_identifiable: false,
            force_rank: 0,
            condition_number: f64::INFINITY,
            rank_tolerance: tol,
        };
        match mode {
            Mode::GyroFree => {
                if obs.is_identifiable() {
                    obs.condition_number = wdot.condition;
                }
            }
            Mode::GyroAided => {
                let joint = small_svd(r, "SVD of the equilibrated [F T]")?;
                obs.design_rank = rank(&joint.s, joint.s[0], tol);
                let tangential = range_basis(rt, tol, "SVD of the equilibrated T")?;
                let force = projected(
                    tangential.as_ref(),
                    rn,
                    tol,
                    "SVD of the force columns without the tangential ones",
                )?;
                obs.force_rank = force.rank;
                obs.force_identifiable = force.rank == 3;
                if obs.is_identifiable() {
                    obs.condition_number = joint.s[0] / joint.s[5];
                }
            }
        }
        let nuisance_basis = (mode == Mode::GyroFree && obs.is_identifiable())
            .then(|| qr.compute_thin_Q() * nuisance);
        Ok(Self {
            eq,
            observability: obs,
            nuisance_basis,
        })
    }
}

/// The weighted least-squares solution operator of a full-column-rank regressor `g` (N × c,
/// given as column blocks side by side) with noise stds `stds` (module docs, steps 3 and 4): `gains` (c × N) map readings to the
/// c coefficients of `g`, `scaled_sqrt_cov` (c × c) is a square root of their covariance
/// divided by `σ_min²`, so `Cov = σ_min² S Sᵀ`.
struct WeightedSolution {
    gains: Mat<f64>,
    scaled_sqrt_cov: Mat<f64>,
    sigma_min: f64,
}

const WEIGHTED_QR: &str = "QR of the whitened regressor";

fn weighted_solve(
    blocks: &[MatRef<'_, f64>],
    stds: &[f64],
) -> Result<WeightedSolution, SolveError> {
    let n = stds.len();
    let sigma_min = stds.iter().copied().fold(f64::INFINITY, f64::min);
    // heaviest rows first: the row order under which Householder QR is row-wise stable
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| stds[a].total_cmp(&stds[b]));
    let weights: Vec<f64> = order.iter().map(|&i| sigma_min / stds[i]).collect();
    let columns: Vec<_> = blocks.iter().flat_map(|b| b.col_iter()).collect();
    let c = columns.len();
    let mut gw = Mat::zeros(n, c);
    for (k, col) in columns.iter().enumerate() {
        for (j, (&i, &w)) in order.iter().zip(&weights).enumerate() {
            gw[(j, k)] = col[i] * w;
        }
    }
    let qr = gw.col_piv_qr();
    let rinv = upper_triangular_inverse(qr.thin_R())?;
    // factorised column k is column fwd[k] of `gw`: coefficient fwd[k] = (R⁻¹ Qᵀ y)[k]
    let fwd = qr.P().arrays().0;
    let mut scaled_sqrt_cov = Mat::zeros(c, c);
    for (k, &f) in fwd.iter().enumerate() {
        for l in 0..c {
            scaled_sqrt_cov[(f, l)] = rinv[(k, l)];
        }
    }
    // Qᵀ W with the readings back in sensor order, then P R⁻¹ in front
    let q = qr.compute_thin_Q();
    let mut qtw = Mat::zeros(c, n);
    for (j, (&i, &w)) in order.iter().zip(&weights).enumerate() {
        for k in 0..c {
            qtw[(k, i)] = q[(j, k)] * w;
        }
    }
    let gains = &scaled_sqrt_cov * &qtw;
    if gains
        .col_iter()
        .any(|col| col.iter().any(|x| !x.is_finite()))
    {
        return Err(SolveError::Factorization { stage: WEIGHTED_QR });
    }
    Ok(WeightedSolution {
        gains,
        scaled_sqrt_cov,
        sigma_min,
    })
}

/// `R⁻¹` of a square upper-triangular `R` by back substitution.
///
/// # Errors
/// [`SolveError::Factorization`] for a zero or non-finite diagonal entry.
fn upper_triangular_inverse(r: MatRef<'_, f64>) -> Result<Mat<f64>, SolveError> {
    let c = r.ncols();
    if r.nrows() != c || (0..c).any(|i| !(r[(i, i)].is_finite() && r[(i, i)] != 0.0)) {
        return Err(SolveError::Factorization { stage: WEIGHTED_QR });
    }
    let mut x = Mat::zeros(c, c);
    for col in 0..c {
        for i in (0..=col).rev() {
            let mut s = if i == col { 1.0 } else { 0.0 };
            for k in i + 1..=col {
                s -= r[(i, k)] * x[(k, col)];
            }
            x[(i, col)] = s / r[(i, i)];
        }
    }
    Ok(x)
}

/// `Cov = (σ_min S_rows / scale)(σ_min S_rows / scale)ᵀ` for the 3 coefficient rows from
/// `first`, each divided by the equilibration `scale` of its block.
fn covariance3(sol: &WeightedSolution, first: usize, scale: f64) -> Matrix3<f64> {
    let c = sol.scaled_sqrt_cov.ncols();
    let f = sol.sigma_min / scale;
    let rows = |i: usize| (0..c).map(move |k| sol.scaled_sqrt_cov[(first + i, k)] * f);
    Matrix3::from_fn(|i, j| rows(i).zip(rows(j)).map(|(a, b)| a * b).sum())
}

/// The 3 gain rows from `first` as one `Vector3` per sensor, divided by `scale`.
fn gain_columns(sol: &WeightedSolution, first: usize, scale: f64) -> Vec<Vector3<f64>> {
    (0..sol.gains.ncols())
        .map(|i| Vector3::from_fn(|r, _| sol.gains[(first + r, i)] / scale))
        .collect()
}

/// What the reference design computes for one layout, noise and mode.
#[derive(Debug, Clone)]
pub(super) struct ReferenceDesign {
    pub observability: Observability,
    /// `None` when not identifiable.
    pub solution: Option<ReferenceSolution>,
}

/// The estimator and covariances of an identifiable reference design.
#[derive(Debug, Clone)]
pub(super) struct ReferenceSolution {
    pub wdot_gain: Vec<Vector3<f64>>,
    pub force_gain: Vec<Vector3<f64>>,
    pub wdot_centripetal: SMatrix<f64, 3, 6>,
    pub force_centripetal: SMatrix<f64, 3, 6>,
    pub wdot_covariance: Matrix3<f64>,
    pub force_covariance: Option<Matrix3<f64>>,
}

/// The reference design of the regressor `reg` with noise stds `stds` (already validated).
pub(super) fn design(
    reg: &Regressor,
    stds: &[f64],
    mode: Mode,
    tol: f64,
) -> Result<ReferenceDesign, SolveError> {
    let geometry = Geometry::of(reg, mode, tol)?;
    if !geometry.observability.is_identifiable() {
        return Ok(ReferenceDesign {
            observability: geometry.observability,
            solution: None,
        });
    }
    let Geometry {
        eq,
        observability,
        nuisance_basis,
    } = geometry;
    let solution = match mode {
        Mode::GyroFree => {
            let basis = nuisance_basis.expect("kept when identifiable gyro-free");
            let r = basis.ncols();
            let t = eq.m.subcols(eq.nuisance, 3);
            let sol = weighted_solve(&[basis.as_ref(), t], stds)?;
            let scale = eq.tangential_scale();
            ReferenceSolution {
                wdot_gain: gain_columns(&sol, r, scale),
                force_gain: Vec::new(),
                wdot_centripetal: SMatrix::zeros(),
                force_centripetal: SMatrix::zeros(),
                wdot_covariance: covariance3(&sol, r, scale),
                force_covariance: None,
            }
        }
        _ => {
            let sol = weighted_solve(&[eq.m.as_ref()], stds)?;
            let (force_scale, wdot_scale) = (eq.scales[0], eq.tangential_scale());
            let force_gain = gain_columns(&sol, 0, force_scale);
            let wdot_gain = gain_columns(&sol, 3, wdot_scale);
            let c = &reg.centripetal;
            let centripetal = |gain: &[Vector3<f64>]| {
                SMatrix::<f64, 3, 6>::from_fn(|r, j| {
                    -gain
                        .iter()
                        .enumerate()
                        .map(|(i, k)| k[r] * c[(i, j)])
                        .sum::<f64>()
                })
            };
            ReferenceSolution {
                wdot_centripetal: centripetal(&wdot_gain),
                force_centripetal: centripetal(&force_gain),
                wdot_covariance: covariance3(&sol, 3, wdot_scale),
                force_covariance: Some(covariance3(&sol, 0, force_scale)),
                wdot_gain,
                force_gain,
            }
        }
    };
    Ok(ReferenceDesign {
        observability,
        solution: Some(solution),
    })
}
