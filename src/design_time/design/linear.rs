//! Design time: identifiability, conditioning and the weighted-least-squares estimator,
//! computed with faer (`docs/model.md`).
//!
//! # Numerics
//!
//! What the geometry decides is kept apart from what the noise weights change.
//!
//! 1. **Equilibration (geometry).** The full design of the mode, `M = [F C T]` gyro-free and
//!    `[F T]` gyro-aided, is scaled by blocks of one physical unit (`F` dimensionless, `C` and
//!    `T` in m): each block is divided by its RMS column norm `‖block‖_F / √width`, computed
//!    without overflow or underflow (scaled by the largest entry first). A body rotation mixes
//!    the columns within a block but keeps its Frobenius norm, so ranks and condition numbers
//!    depend neither on the frame the layout is described in nor on its size (positions of
//!    1e-200 m and of 1e200 m give the same equilibrated `M̂`).
//! 2. **Ranks (geometry only).** `M̂ = Q R` by one thin Householder QR over the N rows; every
//!    rank is then decided by an SVD of a block of the small `R` (at most 12 × 12), a
//!    direction counting as present when its singular value exceeds
//!    [`DesignOptions::rank_tolerance`] `tol` times the largest of its matrix:
//!    * the nuisance (`[F̂ Ĉ]` gyro-free, `F̂` gyro-aided) has rank `nuisance_rank`; its range
//!      is projected out of `T̂`, and ω̇ is observable along the right singular vectors of the
//!      projection whose singular values exceed `tol · σ_max(T̂)` (`observable_rank`);
//!    * gyro-aided also f with ω̇ as the nuisance (`force_rank`, the same test with the roles
//!      swapped) and the joint `[F̂ T̂]` against `tol · σ_max([F̂ T̂])` (`design_rank`).
//!
//!    The noise weights take no part: for finite positive weights `rank(W M) = rank(M)`,
//!    while deciding on the whitened matrix would drop the directions that only noisy
//!    sensors see (a 1e9 spread of σ puts them at 1e-9 of `σ_max`). [`Observability`] holds
//!    every rank decided, and [`Observability::is_identifiable`] is exactly what
//!    [`Design::new`] requires.
//! 3. **Whitening.** Row `i` is multiplied by `σ_min / σ_i ∈ (0, 1]`, its weight relative to
//!    the largest, so a common factor of all σ cancels and nothing overflows or underflows;
//!    `σ_min²` enters the covariances at the very end.
//! 4. **Weighted solve, never the normal equations.** The whitened full-column-rank regressor,
//!    `[Q_N T̂]` gyro-free (`Q_N` the orthonormal basis of the nuisance range from step 2) and
//!    `[F̂ T̂]` gyro-aided, has its rows sorted by decreasing weight and is factored by
//!    Householder QR with column pivoting, `W Ĝ P = Q_w R_w`. With sorted rows this is
//!    row-wise backward stable (Powell & Reid 1969; Cox & Higham 1998): every row is perturbed
//!    relative to its own size, so the accuracy follows the geometry, not the spread of the
//!    weights. The gains are `P R_w⁻¹ Q_wᵀ W` (only the ω̇ rows gyro-free), the covariance
//!    `σ_min² P R_w⁻¹ R_w⁻ᵀ Pᵀ`, both mapped back through the equilibration.
//!
//! The condition number reported is `σ_max / σ_min` of the equilibrated, unweighted reduced
//! design on which identifiability is decided: the projected `T̂` gyro-free, `[F̂ T̂]`
//! gyro-aided. A layout whose condition number exceeds `1/tol` is not identifiable. Unequal
//! weights show in the covariance, not in the condition number.
//!
//! Cost for N sensors: two QR factorisations of N-row matrices (at most 12 columns), SVDs of
//! matrices of at most 12 × 12, and the Householder reflections of the QRs applied to a few
//! columns (`Q_N` from the first; the gains, transposed, from the second) instead of forming
//! either `Q`; no N × N matrix is formed and nothing is copied element by element between
//! nalgebra and faer (the equilibrated design and the whitened regressor are column-major
//! buffers viewed by faer). About 0.3 ms gyro-free and 0.2 ms gyro-aided for N = 1000, 2.6 ms
//! and 3.1 ms for N = 10 000 (`benches/solve.rs`, `docs/performance.md`).

use super::noise::AccelNoise;
use crate::array::{AccelArray, Accelerometer};
use crate::error::{Requirement, SolveError};
use crate::model::Regressor;
use crate::numeric;
use crate::solve::{DynEstimator, Estimator, Mode};
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::householder;
use faer::{Conj, Mat, MatRef, Par};
use nalgebra::{DMatrix, Matrix3, SMatrix, Vector3};

/// Options of the design.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct DesignOptions {
    /// Relative singular-value tolerance of every rank decision (default `1e-9`): a direction
    /// whose singular value is below `rank_tolerance` times the largest one of its matrix
    /// counts as absent. A layout whose condition number exceeds `1/rank_tolerance` is thus
    /// reported as not identifiable.
    pub rank_tolerance: f64,
}

impl DesignOptions {
    /// The default relative rank tolerance, `1e-9`.
    pub const DEFAULT_RANK_TOLERANCE: f64 = 1e-9;

    /// Options with the given rank tolerance.
    ///
    /// # Errors
    /// [`SolveError::Parameter`] (`rank_tolerance`) unless `0 < rank_tolerance < 1`.
    pub fn with_rank_tolerance(rank_tolerance: f64) -> Result<Self, SolveError> {
        Requirement::Between { min: 0.0, max: 1.0 }.check("rank_tolerance", rank_tolerance)?;
        Ok(Self { rank_tolerance })
    }
}

impl Default for DesignOptions {
    fn default() -> Self {
        Self {
            rank_tolerance: Self::DEFAULT_RANK_TOLERANCE,
        }
    }
}

/// What a layout can observe of ω̇ in one mode, and how well: every rank decision of the
/// design, made on the equilibrated geometry (see the module docs; the noise weights do not
/// enter).
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Observability {
    /// The mode analysed.
    pub mode: Mode,
    /// Number of observable directions of ω̇ (3 when identifiable).
    pub observable_rank: usize,
    /// Orthonormal observable directions of ω̇, best determined (by the geometry) first.
    /// Body frame.
    pub observable_directions: Vec<Vector3<f64>>,
    /// Orthonormal unobservable directions (empty when identifiable). Body frame.
    pub unobservable_directions: Vec<Vector3<f64>>,
    /// Singular values of the equilibrated tangential columns after projecting out the
    /// nuisance (`f` and `w` gyro-free, `f` gyro-aided), relative to the largest singular
    /// value of the equilibrated tangential columns themselves: 1 means nothing of that
    /// direction is lost to the nuisance, 0 means everything is. Descending; a direction is
    /// observable when its value exceeds [`Observability::rank_tolerance`].
    pub relative_singular_values: [f64; 3],
    /// Rank of the nuisance columns: `[F C]` gyro-free, `F` gyro-aided.
    pub nuisance_rank: usize,
    /// Rank of the full design: gyro-free `nuisance_rank + observable_rank` (of the 12
    /// columns `[F C T]`), gyro-aided the rank of the equilibrated `[F T]` decided on its own
    /// (6 needed).
    pub design_rank: usize,
    /// Whether the specific force is observable with ω̇ as the nuisance (`force_rank == 3`;
    /// gyro-aided only, always `false` gyro-free). Jointly with ω̇ see `design_rank`.
    pub force_identifiable: bool,
    /// Number of observable directions of f after projecting out ω̇ (gyro-aided; 0
    /// gyro-free).
    pub force_rank: usize,
    /// `σ_max / σ_min` of the equilibrated reduced design (see the module docs); infinite
    /// when not identifiable.
    pub condition_number: f64,
    /// The relative rank tolerance used.
    pub rank_tolerance: f64,
}

impl Observability {
    /// `true` when the estimator of the mode can be built, which is exactly what
    /// [`Design::new`] checks: gyro-free all three directions of ω̇ observable; gyro-aided
    /// also f (`force_rank == 3`) and the joint `[F T]` (`design_rank == 6`).
    pub fn is_identifiable(&self) -> bool {
        match self.mode {
            Mode::GyroFree => self.observable_rank == 3,
            Mode::GyroAided => {
                self.observable_rank == 3 && self.force_rank == 3 && self.design_rank == 6
            }
        }
    }
}

/// A designed estimator with its design-time facts: the run-time [`Estimator`], its
/// [`Observability`], the predicted covariances, and the layout and noise it was designed for
/// (the inputs of [`crate::budget`]).
#[derive(Debug, Clone)]
pub struct Design {
    estimator: DynEstimator<f64>,
    observability: Observability,
    wdot_covariance: Matrix3<f64>,
    force_covariance: Option<Matrix3<f64>>,
    noise_std: Vec<f64>,
    sensors: Vec<Accelerometer>,
    regressor: Regressor,
}

/// The full design of a mode with its columns equilibrated by unit blocks.
struct Equilibrated {
    /// `[F C T]` gyro-free, `[F T]` gyro-aided, every block divided by its RMS column norm:
    /// N × width, column-major (viewed by [`Equilibrated::m`]).
    data: Vec<f64>,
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
        let width = blocks.iter().map(|b| b.ncols()).sum();
        let mut scales = Vec::with_capacity(width);
        let mut data = Vec::with_capacity(reg.sensors() * width);
        for b in &blocks {
            let rms = numeric::norm(b.as_slice().iter().copied()) / (b.ncols() as f64).sqrt();
            let rms = if rms > 0.0 { rms } else { 1.0 };
            // the block's column-major storage, scaled: the columns of the design
            data.extend(b.as_slice().iter().map(|x| x / rms));
            scales.extend(std::iter::repeat_n(rms, b.ncols()));
        }
        Self {
            data,
            nuisance: scales.len() - 3,
            scales,
        }
    }

    /// The equilibrated design as a faer view (no copy).
    fn m(&self) -> MatRef<'_, f64> {
        MatRef::from_column_major_slice(
            &self.data,
            self.data.len() / self.scales.len(),
            self.scales.len(),
        )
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
        let qr = eq.m().qr();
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
            .then(|| apply_q(qr.Q_basis(), qr.Q_coeff(), nuisance.as_ref()));
        Ok(Self {
            eq,
            observability: obs,
            nuisance_basis,
        })
    }
}

/// `Q [x; 0]` (N × k) for the orthogonal factor `Q` of a Householder QR of N rows, given by
/// its basis and coefficients, and the first rows `x`: the Householder reflections applied to
/// the k columns, instead of forming `Q` (N × c) and multiplying.
fn apply_q(basis: MatRef<'_, f64>, coeff: MatRef<'_, f64>, x: MatRef<'_, f64>) -> Mat<f64> {
    let mut y = Mat::zeros(basis.nrows(), x.ncols());
    y.as_mut().subrows_mut(0, x.nrows()).copy_from(x);
    let scratch = householder::apply_block_householder_sequence_on_the_left_in_place_scratch::<f64>(
        basis.nrows(),
        coeff.nrows(),
        x.ncols(),
    );
    householder::apply_block_householder_sequence_on_the_left_in_place_with_conj(
        basis,
        coeff,
        Conj::No,
        y.as_mut(),
        Par::Seq,
        MemStack::new(&mut MemBuffer::new(scratch)),
    );
    y
}

/// The weighted least-squares solution of a full-column-rank regressor `g` (N × c, given as
/// column blocks side by side) with noise stds `stds` (module docs, steps 3 and 4):
/// `scaled_sqrt_cov` (c × c) is a square root of the covariance of the c coefficients
/// divided by `σ_min²`, so `Cov = σ_min² S Sᵀ`; `gains` holds, for the coefficient rows asked
/// for, one row per sensor (N × rows, column-major): the gains that map the readings to
/// those coefficients, transposed.
struct WeightedSolution {
    /// Column-major N × `rows`.
    gains: Vec<f64>,
    first_row: usize,
    rows: usize,
    scaled_sqrt_cov: Mat<f64>,
    sigma_min: f64,
}

const WEIGHTED_QR: &str = "QR of the whitened regressor";

fn weighted_solve(
    blocks: &[MatRef<'_, f64>],
    stds: &[f64],
    rows: core::ops::Range<usize>,
) -> Result<WeightedSolution, SolveError> {
    let n = stds.len();
    let sigma_min = stds.iter().copied().fold(f64::INFINITY, f64::min);
    // heaviest rows first: the row order under which Householder QR is row-wise stable
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| stds[a].total_cmp(&stds[b]));
    let weights: Vec<f64> = order.iter().map(|&i| sigma_min / stds[i]).collect();
    let columns: Vec<_> = blocks.iter().flat_map(|b| b.col_iter()).collect();
    let c = columns.len();
    // W G with the rows sorted, column-major
    let mut gw = Vec::with_capacity(n * c);
    for col in &columns {
        let col = col
            .try_as_col_major()
            .expect("contiguous columns")
            .as_slice();
        gw.extend(order.iter().zip(&weights).map(|(&i, &w)| col[i] * w));
    }
    let qr = MatRef::from_column_major_slice(&gw, n, c).col_piv_qr();
    let rinv = upper_triangular_inverse(qr.thin_R())?;
    // factorised column k is column fwd[k] of `gw`: coefficient fwd[k] = (R⁻¹ Qᵀ y)[k]
    let fwd = qr.P().arrays().0;
    let mut scaled_sqrt_cov = Mat::zeros(c, c);
    for (k, &f) in fwd.iter().enumerate() {
        for l in 0..c {
            scaled_sqrt_cov[(f, l)] = rinv[(k, l)];
        }
    }
    // the wanted rows E of P R⁻¹ map Qᵀ W y to the coefficients: their gains are E Qᵀ W,
    // transposed W Q Eᵀ, so Q is applied to the few columns Eᵀ (never formed); the rows
    // then go back to sensor order
    let sorted = apply_q(
        qr.Q_basis(),
        qr.Q_coeff(),
        scaled_sqrt_cov
            .as_ref()
            .subrows(rows.start, rows.len())
            .transpose(),
    );
    let mut gains = vec![0.0; n * rows.len()];
    for (t, to) in gains.chunks_exact_mut(n).enumerate() {
        let from = sorted.col_as_slice(t);
        for ((&i, &w), &g) in order.iter().zip(&weights).zip(from) {
            to[i] = g * w;
        }
    }
    if gains.iter().any(|x| !x.is_finite()) {
        return Err(SolveError::Factorization { stage: WEIGHTED_QR });
    }
    Ok(WeightedSolution {
        gains,
        first_row: rows.start,
        rows: rows.len(),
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

/// The gains of the 3 coefficient rows from `first` (among those solved for) as one
/// `Vector3` per sensor, divided by `scale`.
fn gain_columns(sol: &WeightedSolution, first: usize, scale: f64) -> Vec<Vector3<f64>> {
    let n = sol.gains.len() / sol.rows;
    let row = |r: usize| {
        let t = first + r - sol.first_row;
        &sol.gains[t * n..(t + 1) * n]
    };
    let (x, y, z) = (row(0), row(1), row(2));
    x.iter()
        .zip(y)
        .zip(z)
        .map(|((x, y), z)| Vector3::new(x / scale, y / scale, z / scale))
        .collect()
}

/// The checked inputs of a design.
struct Inputs {
    tol: f64,
    stds: Vec<f64>,
    regressor: Regressor,
}

impl Inputs {
    fn of<A: AccelArray + ?Sized>(
        array: &A,
        noise: &AccelNoise,
        options: &DesignOptions,
    ) -> Result<Self, SolveError> {
        let options = DesignOptions::with_rank_tolerance(options.rank_tolerance)?;
        array.validate()?;
        Ok(Self {
            tol: options.rank_tolerance,
            stds: noise.stds(array)?,
            regressor: Regressor::of(array),
        })
    }
}

impl Design {
    /// Design the gyro-free estimator of `array` with the default options.
    ///
    /// # Errors
    /// See [`Design::new`].
    pub fn gyro_free<A: AccelArray + ?Sized>(
        array: &A,
        noise: &AccelNoise,
    ) -> Result<Self, SolveError> {
        Self::new(array, noise, Mode::GyroFree, &DesignOptions::default())
    }

    /// Design the gyro-aided estimator of `array` with the default options.
    ///
    /// # Errors
    /// See [`Design::new`].
    pub fn gyro_aided<A: AccelArray + ?Sized>(
        array: &A,
        noise: &AccelNoise,
    ) -> Result<Self, SolveError> {
        Self::new(array, noise, Mode::GyroAided, &DesignOptions::default())
    }

    /// Analyse `array` in `mode` without building an estimator: identifiability, observable
    /// directions and conditioning, all from the geometry (the noise model is validated but
    /// does not change the answer). Not being identifiable is an answer here, not an error;
    /// [`Design::new`] succeeds exactly when [`Observability::is_identifiable`] is `true`.
    ///
    /// # Errors
    /// An invalid layout ([`SolveError::Layout`]), noise model ([`SolveError::InvalidNoise`],
    /// [`SolveError::Shape`]) or tolerance ([`SolveError::Parameter`]), or a
    /// failed factorisation.
    pub fn analyse<A: AccelArray + ?Sized>(
        array: &A,
        noise: &AccelNoise,
        mode: Mode,
        options: &DesignOptions,
    ) -> Result<Observability, SolveError> {
        let inputs = Inputs::of(array, noise, options)?;
        Ok(Geometry::of(&inputs.regressor, mode, inputs.tol)?.observability)
    }

    /// Design the estimator of `array` in `mode`.
    ///
    /// # Errors
    /// An invalid layout ([`SolveError::Layout`]), noise model ([`SolveError::InvalidNoise`],
    /// [`SolveError::Shape`]) or tolerance ([`SolveError::Parameter`]);
    /// [`SolveError::NotIdentifiable`] with the [`Observability`] of [`Design::analyse`]
    /// when it is not identifiable; [`SolveError::Factorization`] naming the stage if a
    /// factorisation fails.
    pub fn new<A: AccelArray + ?Sized>(
        array: &A,
        noise: &AccelNoise,
        mode: Mode,
        options: &DesignOptions,
    ) -> Result<Self, SolveError> {
        let inputs = Inputs::of(array, noise, options)?;
        let geometry = Geometry::of(&inputs.regressor, mode, inputs.tol)?;
        if !geometry.observability.is_identifiable() {
            return Err(SolveError::NotIdentifiable {
                observability: Box::new(geometry.observability),
            });
        }
        let sensors = array.accelerometers().to_vec();
        match mode {
            Mode::GyroFree => Self::build_gyro_free(geometry, inputs, sensors),
            Mode::GyroAided => Self::build_gyro_aided(geometry, inputs, sensors),
        }
    }

    /// The BLUE of ω̇ on `[Q_N T̂]`: the coefficients of the nuisance basis come first.
    fn build_gyro_free(
        geometry: Geometry,
        inputs: Inputs,
        sensors: Vec<Accelerometer>,
    ) -> Result<Self, SolveError> {
        let Geometry {
            eq,
            observability,
            nuisance_basis,
        } = geometry;
        let basis = nuisance_basis.expect("kept when identifiable gyro-free");
        let r = basis.ncols();
        let t = eq.m().subcols(eq.nuisance, 3);
        let sol = weighted_solve(&[basis.as_ref(), t], &inputs.stds, r..r + 3)?;
        let scale = eq.tangential_scale();
        let estimator = Estimator::from_columns(
            Mode::GyroFree,
            &gain_columns(&sol, r, scale),
            &[],
            SMatrix::zeros(),
            SMatrix::zeros(),
        )
        .map_err(|_| SolveError::Factorization {
            stage: "gyro-free gains (not finite)",
        })?;
        Ok(Design {
            estimator,
            observability,
            wdot_covariance: covariance3(&sol, r, scale),
            force_covariance: None,
            noise_std: inputs.stds,
            sensors,
            regressor: inputs.regressor,
        })
    }

    /// The WLS estimate of `[f; ω̇]` on `[F̂ T̂]`, with the centripetal gains `−K C`.
    fn build_gyro_aided(
        geometry: Geometry,
        inputs: Inputs,
        sensors: Vec<Accelerometer>,
    ) -> Result<Self, SolveError> {
        let Geometry {
            eq, observability, ..
        } = geometry;
        let sol = weighted_solve(&[eq.m()], &inputs.stds, 0..6)?;
        let (force_scale, wdot_scale) = (eq.scales[0], eq.tangential_scale());
        let force_gain = gain_columns(&sol, 0, force_scale);
        let wdot_gain = gain_columns(&sol, 3, wdot_scale);
        let c = &inputs.regressor.centripetal;
        // −K C, each entry summed in sensor order, from the columns of C
        let n = c.nrows();
        let centripetal = |gain: &[Vector3<f64>]| {
            let mut kc = SMatrix::<f64, 3, 6>::zeros();
            for (j, column) in c.as_slice().chunks_exact(n).enumerate() {
                let mut sum = Vector3::repeat(-0.0);
                for (k, &cij) in gain.iter().zip(column) {
                    sum += k * cij;
                }
                kc.set_column(j, &-sum);
            }
            kc
        };
        let (force_c, wdot_c) = (centripetal(&force_gain), centripetal(&wdot_gain));
        let estimator =
            Estimator::from_columns(Mode::GyroAided, &wdot_gain, &force_gain, wdot_c, force_c)
                .map_err(|_| SolveError::Factorization {
                    stage: "gyro-aided gains (not finite)",
                })?;
        Ok(Design {
            estimator,
            observability,
            wdot_covariance: covariance3(&sol, 3, wdot_scale),
            force_covariance: Some(covariance3(&sol, 0, force_scale)),
            noise_std: inputs.stds,
            sensors,
            regressor: inputs.regressor,
        })
    }

    /// The run-time estimator.
    pub fn estimator(&self) -> &DynEstimator<f64> {
        &self.estimator
    }

    /// The run-time estimator, by value.
    pub fn into_estimator(self) -> DynEstimator<f64> {
        self.estimator
    }

    /// The mode designed for.
    pub fn mode(&self) -> Mode {
        self.estimator.mode()
    }

    /// Identifiability and conditioning.
    pub fn observability(&self) -> &Observability {
        &self.observability
    }

    /// ω̇ covariance from the accelerometer white noise (rad²/s⁴), from the weighted
    /// factorisation: `σ_min² P R_w⁻¹ R_w⁻ᵀ Pᵀ` (module docs, step 4), mapped back through the
    /// equilibration. [`crate::budget::wdot_covariance`] computes the same as `K R Kᵀ`.
    /// Entries overflow to infinity only when they do not fit in an `f64` (e.g. every σ
    /// above ~1e150 m/s²); the gains do not depend on a common scale of the σ.
    pub fn wdot_covariance(&self) -> &Matrix3<f64> {
        &self.wdot_covariance
    }

    /// Specific-force covariance (m²/s⁴), gyro-aided only.
    pub fn force_covariance(&self) -> Option<&Matrix3<f64>> {
        self.force_covariance.as_ref()
    }

    /// The noise std of each sensor used as weights (m/s²).
    pub fn noise_std(&self) -> &[f64] {
        &self.noise_std
    }

    /// The sensors designed for.
    pub fn sensors(&self) -> &[Accelerometer] {
        &self.sensors
    }

    /// The regressors `F`, `T`, `C` of the layout (unwhitened).
    pub fn regressor(&self) -> &Regressor {
        &self.regressor
    }
}

impl DynEstimator<f64> {
    /// Shorthand for `Design::gyro_free(array, noise)?.into_estimator()`.
    ///
    /// # Errors
    /// See [`Design::new`].
    pub fn gyro_free<A: AccelArray + ?Sized>(
        array: &A,
        noise: &AccelNoise,
    ) -> Result<Self, SolveError> {
        Ok(Design::gyro_free(array, noise)?.into_estimator())
    }

    /// Shorthand for `Design::gyro_aided(array, noise)?.into_estimator()`.
    ///
    /// # Errors
    /// See [`Design::new`].
    pub fn gyro_aided<A: AccelArray + ?Sized>(
        array: &A,
        noise: &AccelNoise,
    ) -> Result<Self, SolveError> {
        Ok(Design::gyro_aided(array, noise)?.into_estimator())
    }
}
