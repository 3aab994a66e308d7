//! Design time of fused maximum-likelihood estimation (feature `design`, faer;
//! `docs/fused.md`): the gyro triads' noise and range, the options of the solver, and
//! [`FusedDesign`], which precomputes every matrix of the run time that does not depend on ω.

use super::{AccelNoise, Design, DesignOptions, Observability};
use crate::array::{AccelArray, Accelerometer};
use crate::error::{ParameterError, Requirement, SolveError};
use crate::model::{Regressor, centripetal_vector_jacobian};
use crate::solve::{DynFusedEstimator, FusedCore, FusedEstimator, GyroModel, Mode, PROJECTOR_ROWS};
use faer::{Mat, MatRef};
use nalgebra::{DMatrix, Matrix3, SMatrix, Vector3};

/// One gyro triad of a fused design: the covariance `Q` of its white noise per sample
/// (rad²/s², body axes) and its range (rad/s per channel; a reading at or beyond it is
/// saturated and dropped from the likelihood for that sample).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GyroTriad {
    covariance: Matrix3<f64>,
    range: Option<f64>,
}

impl GyroTriad {
    /// A triad with white noise of std `noise_std` per sample and axis (rad/s), uncorrelated
    /// between axes, that never saturates.
    ///
    /// # Errors
    /// A [`ParameterError`] (`gyro noise_std`) unless finite and positive.
    pub fn new(noise_std: f64) -> Result<Self, ParameterError> {
        Requirement::Positive.check("gyro noise_std", noise_std)?;
        Ok(Self {
            covariance: Matrix3::from_diagonal_element(noise_std * noise_std),
            range: None,
        })
    }

    /// [`GyroTriad::new`] and [`GyroTriad::with_range`] in °/s (e.g. `(0.1, 2000.0)`).
    ///
    /// # Errors
    /// As [`GyroTriad::new`] and [`GyroTriad::with_range`].
    pub fn from_degrees(noise_std_deg_s: f64, range_deg_s: f64) -> Result<Self, ParameterError> {
        Requirement::Positive.check("gyro noise_std", noise_std_deg_s)?;
        Requirement::Positive.check("gyro range", range_deg_s)?;
        Self::new(noise_std_deg_s.to_radians())?.with_range(range_deg_s.to_radians())
    }

    /// A triad with the noise covariance `covariance` (rad²/s², symmetric positive definite),
    /// that never saturates.
    ///
    /// # Errors
    /// A [`ParameterError`] (`gyro covariance`) for a non-finite or asymmetric entry, or a
    /// matrix that is not positive definite (the value is its smallest Cholesky pivot).
    pub fn with_covariance(covariance: Matrix3<f64>) -> Result<Self, ParameterError> {
        Requirement::Finite.check_all("gyro covariance", covariance.iter().copied())?;
        for i in 0..3 {
            for j in 0..i {
                let (a, b) = (covariance[(i, j)], covariance[(j, i)]);
                if (a - b).abs() > 1e-12 * (a.abs() + b.abs()) {
                    return Err(
                        ParameterError::new("gyro covariance", Requirement::Zero, a - b)
                            .with_component(3 * j + i),
                    );
                }
            }
        }
        let pivot = smallest_pivot(&covariance);
        if pivot.is_nan() || pivot <= 0.0 {
            return Err(ParameterError::new(
                "gyro covariance",
                Requirement::Positive,
                pivot,
            ));
        }
        Ok(Self {
            covariance,
            range: None,
        })
    }

    /// The same triad with a range of `range` rad/s per channel.
    ///
    /// # Errors
    /// A [`ParameterError`] (`gyro range`) unless finite and positive.
    pub fn with_range(mut self, range: f64) -> Result<Self, ParameterError> {
        Requirement::Positive.check("gyro range", range)?;
        self.range = Some(range);
        Ok(self)
    }

    /// The noise covariance per sample, rad²/s².
    pub fn covariance(&self) -> &Matrix3<f64> {
        &self.covariance
    }

    /// The range per channel, rad/s (`None`: never saturates).
    pub fn range(&self) -> Option<f64> {
        self.range
    }

    /// Which channels a reading `y` (rad/s) has in range: `|y_j| < range`. Body frame.
    pub fn in_range(&self, y: &Vector3<f64>) -> [bool; 3] {
        core::array::from_fn(|j| self.range.is_none_or(|r| y[j].abs() < r))
    }
}

/// The smallest pivot of an unpivoted Cholesky factorisation, squared (≤ 0 or NaN when the
/// matrix is not positive definite).
fn smallest_pivot(m: &Matrix3<f64>) -> f64 {
    let mut l = Matrix3::<f64>::zeros();
    let mut smallest = f64::INFINITY;
    for j in 0..3 {
        let d = m[(j, j)] - (0..j).map(|k| l[(j, k)] * l[(j, k)]).sum::<f64>();
        smallest = smallest.min(d);
        if d.is_nan() || d <= 0.0 {
            return d;
        }
        l[(j, j)] = d.sqrt();
        for i in j + 1..3 {
            let s = m[(i, j)] - (0..j).map(|k| l[(i, k)] * l[(j, k)]).sum::<f64>();
            l[(i, j)] = s / l[(j, j)];
        }
    }
    smallest
}

/// The information `(Q_S)⁻¹` of the channels `S` of `mask` (bit j = channel j), embedded in
/// 3 × 3 (zero rows and columns for the channels not in `S`).
pub(crate) fn subset_information(q: &Matrix3<f64>, mask: usize) -> Matrix3<f64> {
    let idx: Vec<usize> = (0..3).filter(|j| mask & (1 << j) != 0).collect();
    let k = idx.len();
    let mut out = Matrix3::zeros();
    if k == 0 {
        return out;
    }
    let sub = DMatrix::from_fn(k, k, |a, b| q[(idx[a], idx[b])]);
    let inv = sub
        .cholesky()
        .expect("a principal submatrix of a positive definite matrix")
        .inverse();
    for (a, &i) in idx.iter().enumerate() {
        for (b, &j) in idx.iter().enumerate() {
            out[(i, j)] = inv[(a, b)];
        }
    }
    out
}

/// Options of a fused design.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct FusedOptions {
    /// The rank tolerance of the linear design (and of the rank of the reduced centripetal
    /// regressor and of the array's information about ω).
    pub design: DesignOptions,
    /// Gauss–Newton iteration cap per sample (default 10).
    pub max_iterations: u32,
    /// Convergence tolerance: the iteration stops when the Newton decrement, the length of the
    /// step in standard deviations of ω, is below it (default 1e-2), or when the step is at the
    /// rounding level of ω. The last step is applied, so what is left of the optimisation is
    /// far below the tolerance (the error after a Gauss–Newton step shrinks by the ratio of
    /// the noise to the signal of the centripetal terms); 1e-2 of a standard deviation changes
    /// the estimator's variance by 1e-4 relative.
    pub tolerance: f64,
    /// A direction of ω that no gyro channel in range covers counts as resolved by the array
    /// when `|ω̂| ≥ rate_snr · √tr Cov(ω̂)` (default 3): below that the array cannot tell the
    /// rate from zero and its sign from the opposite.
    pub rate_snr: f64,
    /// Largest rate component an iterate may take, rad/s (default
    /// [`SampleBounds::DEFAULT_MAX_RATE`](crate::stream::SampleBounds::DEFAULT_MAX_RATE),
    /// 10⁴): a bound that keeps every run-time quantity finite in `f32`.
    pub max_rate: f64,
}

impl Default for FusedOptions {
    fn default() -> Self {
        Self {
            design: DesignOptions::default(),
            max_iterations: Self::DEFAULT_MAX_ITERATIONS,
            tolerance: Self::DEFAULT_TOLERANCE,
            rate_snr: Self::DEFAULT_RATE_SNR,
            max_rate: crate::stream::SampleBounds::DEFAULT_MAX_RATE,
        }
    }
}

impl FusedOptions {
    /// The default iteration cap, 10.
    pub const DEFAULT_MAX_ITERATIONS: u32 = 10;
    /// The default convergence tolerance, 1e-2 standard deviations of ω.
    pub const DEFAULT_TOLERANCE: f64 = 1e-2;
    /// The default signal-to-noise ratio at which the array resolves a rate, 3.
    pub const DEFAULT_RATE_SNR: f64 = 3.0;

    /// The same options with the iteration cap `max_iterations`.
    ///
    /// # Errors
    /// A [`ParameterError`] (`max_iterations`) outside 1..=1000.
    pub fn with_max_iterations(mut self, max_iterations: u32) -> Result<Self, ParameterError> {
        Requirement::IntegerIn { min: 1, max: 1000 }
            .check("max_iterations", f64::from(max_iterations))?;
        self.max_iterations = max_iterations;
        Ok(self)
    }

    /// The same options with the convergence tolerance `tolerance` (standard deviations).
    ///
    /// # Errors
    /// A [`ParameterError`] (`tolerance`) unless in (0, 1).
    pub fn with_tolerance(mut self, tolerance: f64) -> Result<Self, ParameterError> {
        Requirement::Between { min: 0.0, max: 1.0 }.check("tolerance", tolerance)?;
        self.tolerance = tolerance;
        Ok(self)
    }

    /// The same options with the resolving signal-to-noise ratio `rate_snr`.
    ///
    /// # Errors
    /// A [`ParameterError`] (`rate_snr`) unless finite and non-negative.
    pub fn with_rate_snr(mut self, rate_snr: f64) -> Result<Self, ParameterError> {
        Requirement::NonNegative.check("rate_snr", rate_snr)?;
        self.rate_snr = rate_snr;
        Ok(self)
    }

    /// The same options with the largest rate component `max_rate` (rad/s).
    ///
    /// # Errors
    /// A [`ParameterError`] (`max_rate`) unless positive and at most
    /// [`MAX_RATE_BOUND`](crate::stream::MAX_RATE_BOUND).
    pub fn with_max_rate(mut self, max_rate: f64) -> Result<Self, ParameterError> {
        Requirement::Positive.check("max_rate", max_rate)?;
        Requirement::MagnitudeAtMost(crate::stream::MAX_RATE_BOUND).check("max_rate", max_rate)?;
        self.max_rate = max_rate;
        Ok(self)
    }

    /// The same options with the linear design's options.
    pub fn with_design_options(mut self, design: DesignOptions) -> Self {
        self.design = design;
        self
    }

    fn validate(&self) -> Result<(), SolveError> {
        DesignOptions::with_rank_tolerance(self.design.rank_tolerance)?;
        Self::default()
            .with_max_iterations(self.max_iterations)?
            .with_tolerance(self.tolerance)?
            .with_rate_snr(self.rate_snr)?
            .with_max_rate(self.max_rate)?;
        Ok(())
    }
}

/// What a layout and gyro set can observe in fused estimation, decided on the geometry.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct FusedObservability {
    /// The linear part, `(f, ω̇)` given ω: the gyro-aided analysis (`[F T]` of rank 6).
    pub linear: Observability,
    /// Rank of the centripetal columns `C` once `[F T]` is projected out: how many
    /// combinations of the six centripetal products the array sees (0 to 6; 6 for generic
    /// layouts of 12 sensors or more).
    pub reduced_rank: usize,
    /// Rank of the array's information about ω at a generic rate, `(R ∂w/∂ω)ᵀ (R ∂w/∂ω)`
    /// (0 to 3). At 3 the array alone determines ω up to sign at almost every rate; its
    /// information grows as `|ω|²`, so at low rates the gyro dominates whatever the layout.
    pub rate_rank: usize,
    /// The reduced rank is 6 and well conditioned: the array gives a starting point for
    /// the gyro-free iteration, the linear solution `ŵ = R⁻¹ s`.
    pub linear_start: bool,
    /// Number of gyro triads.
    pub gyros: usize,
}

impl FusedObservability {
    /// Whether the array alone determines ω (up to sign) at a generic rate.
    pub fn rate_observable_from_array(&self) -> bool {
        self.rate_rank == 3
    }
}

/// A fused maximum-likelihood design (`docs/fused.md`): the run-time [`FusedEstimator`],
/// the linear gyro-aided [`Design`] it contains, what the layout observes, and the inputs of
/// the Cramér–Rao bound ([`crate::budget::FusedBudget`]).
///
/// # What is precomputed
///
/// With σ₀ the smallest accelerometer std and the rows whitened relative to it
/// (`W = diag(σ₀/σ_i)`), the linear part `[ω̇; f] = K (A − C w(ω))` comes from the
/// gyro-aided design; `U` is an orthonormal basis of the whitened centripetal columns with
/// `[F T]` projected out, `P⊥ W C = U R` (by an SVD, rank decided on the equilibrated
/// unweighted geometry); the per-sample projector stacks `K` and `Uᵀ W`, so that
/// `s = Uᵀ W A = R w(ω) + e` with `Cov e = σ₀² I` carries everything the array says about
/// ω. Each gyro triad gets, for each of the eight subsets of its channels, the information
/// `σ₀² Q_S⁻¹`.
///
/// ```
/// use leverarm::array::tetrahedron;
/// use leverarm::design::{AccelNoise, FusedDesign, FusedOptions, GyroTriad};
/// use leverarm::solve::FusedSolver;
/// use nalgebra::Vector3;
///
/// let layout = tetrahedron(0.1)?;
/// let gyro = GyroTriad::new(0.01)?.with_range(2000f64.to_radians())?;
/// let design = FusedDesign::new(&layout, &AccelNoise::Uniform(0.01), &[gyro], &FusedOptions::default())?;
/// let (f, w, wd) = (Vector3::new(0.0, 0.0, 9.8), Vector3::new(5.0, -20.0, 3.0), Vector3::new(1.0, 2.0, -3.0));
/// let readings = leverarm::model::readings(&layout, &f, &w, &wd);
/// let e = design.estimator().estimate(&readings, &[w], None);
/// assert!(e.report.converged);
/// assert!((e.omega - w).norm() < 1e-9 && (e.angular_acceleration - wd).norm() < 1e-9);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone)]
pub struct FusedDesign {
    estimator: DynFusedEstimator<f64>,
    linear: Design,
    observability: FusedObservability,
    gyros: Vec<GyroTriad>,
    options: FusedOptions,
}

/// `U`, the singular values and `V` of an SVD.
type SvdParts = (Mat<f64>, Vec<f64>, Mat<f64>);

/// A thin SVD of a small matrix with faer.
fn svd(m: MatRef<'_, f64>, stage: &'static str) -> Result<SvdParts, SolveError> {
    let f = if m.nrows() >= m.ncols() {
        m.thin_svd()
    } else {
        m.svd()
    }
    .map_err(|_| SolveError::Factorization { stage })?;
    let sv = f.S().column_vector();
    let s: Vec<f64> = (0..sv.nrows()).map(|i| sv[i]).collect();
    if s.iter().any(|x| !x.is_finite()) {
        return Err(SolveError::Factorization { stage });
    }
    Ok((f.U().to_owned(), s, f.V().to_owned()))
}

/// `m − Q (Qᵀ m)`, twice (re-orthogonalised).
fn project_out(q: MatRef<'_, f64>, m: MatRef<'_, f64>) -> Mat<f64> {
    let mut out = m.to_owned();
    for _ in 0..2 {
        let inside = q * (q.transpose() * &out);
        out -= inside;
    }
    out
}

fn block_rms(b: &DMatrix<f64>) -> f64 {
    let rms = crate::numeric::norm(b.as_slice().iter().copied()) / (b.ncols() as f64).sqrt();
    if rms > 0.0 { rms } else { 1.0 }
}

/// The rank of `C` with `[F T]` projected out, on the equilibrated unweighted geometry.
fn reduced_rank(reg: &Regressor, tol: f64) -> Result<usize, SolveError> {
    let n = reg.sensors();
    let (sf, st, sc) = (
        block_rms(&reg.force),
        block_rms(&reg.tangential),
        block_rms(&reg.centripetal),
    );
    let ft = Mat::from_fn(n, 6, |i, j| {
        if j < 3 {
            reg.force[(i, j)] / sf
        } else {
            reg.tangential[(i, j - 3)] / st
        }
    });
    let c = Mat::from_fn(n, 6, |i, j| reg.centripetal[(i, j)] / sc);
    let q = ft.qr().compute_thin_Q();
    let (_, reference, _) = svd(c.as_ref(), "SVD of the equilibrated centripetal columns")?;
    let (_, s, _) = svd(
        project_out(q.as_ref(), c.as_ref()).as_ref(),
        "SVD of the centripetal columns without [F T]",
    )?;
    let top = reference.first().copied().unwrap_or(0.0);
    Ok(if top > 0.0 {
        s.iter().filter(|&&x| x > tol * top).count().min(6)
    } else {
        0
    })
}

/// The rank of the array's information about ω, `R ∂w/∂ω`, at fixed generic rates (the
/// largest over them; the rank is the same at almost every rate).
fn rate_rank(reduced: &SMatrix<f64, 6, 6>, tol: f64) -> usize {
    const PROBES: [[f64; 3]; 3] = [
        [0.267, 0.534, 0.802],
        [-0.8, 0.36, 0.48],
        [0.6, -0.64, 0.48],
    ];
    PROBES
        .iter()
        .map(|p| {
            let j = reduced * centripetal_vector_jacobian(&Vector3::from(*p));
            let s = j.singular_values();
            let top = s.max();
            if top > 0.0 {
                s.iter().filter(|&&x| x > tol * top).count()
            } else {
                0
            }
        })
        .max()
        .unwrap_or(0)
}

/// The reduced centripetal regressor of a layout: `P⊥ W C = U R` with `P⊥` the projection
/// off `[F T]` and `W` the whitening (to σ₀).
struct Reduced {
    /// Its rank (the centripetal combinations the array sees once f and ω̇ are out).
    rank: usize,
    /// `R` (rows beyond the rank zero).
    matrix: SMatrix<f64, 6, 6>,
    /// `R⁻¹` when the rank is 6 and `R` is well conditioned.
    inverse: Option<SMatrix<f64, 6, 6>>,
    /// `U` (N × rank).
    basis: Mat<f64>,
}

impl Reduced {
    fn of(reg: &Regressor, weights: &[f64], tol: f64) -> Result<Self, SolveError> {
        let n = weights.len();
        let m = reduced_rank(reg, tol)?;
        let gw = Mat::from_fn(n, 6, |i, j| {
            weights[i]
                * if j < 3 {
                    reg.force[(i, j)]
                } else {
                    reg.tangential[(i, j - 3)]
                }
        });
        let q = gw.qr().compute_thin_Q();
        let cw = Mat::from_fn(n, 6, |i, j| weights[i] * reg.centripetal[(i, j)]);
        let mut reduced = SMatrix::<f64, 6, 6>::zeros();
        let mut basis = Mat::<f64>::zeros(n, 0);
        let mut singular = Vec::new();
        let mut v_right = Mat::<f64>::zeros(6, 6);
        if m > 0 {
            let (u, s, v) = svd(
                project_out(q.as_ref(), cw.as_ref()).as_ref(),
                "SVD of the whitened centripetal columns without [F T]",
            )?;
            for k in 0..m {
                for j in 0..6 {
                    reduced[(k, j)] = s[k] * v[(j, k)];
                }
            }
            basis = u.subcols(0, m).to_owned();
            singular = s;
            v_right = v;
        }
        let inverse = (m == 6 && singular[5] > tol * singular[0])
            .then(|| SMatrix::<f64, 6, 6>::from_fn(|i, k| v_right[(i, k)] / singular[k]));
        Ok(Self {
            rank: m,
            matrix: reduced,
            inverse,
            basis,
        })
    }
}

/// The per-sample projector, 12 scalars per sensor: the gyro-aided ω̇ and f gains, then
/// `Uᵀ W`.
fn projector(linear: &Design, reduced: &Reduced, weights: &[f64]) -> Vec<f64> {
    let n = weights.len();
    let est = linear.estimator();
    let (kw, kf) = (
        est.wdot_gain(),
        est.force_gain()
            .expect("a gyro-aided design has a force gain"),
    );
    let mut projector = Vec::with_capacity(PROJECTOR_ROWS * n);
    for i in 0..n {
        projector.extend((0..3).map(|r| kw[(r, i)]));
        projector.extend((0..3).map(|r| kf[(r, i)]));
        projector.extend((0..6).map(|k| {
            if k < reduced.rank {
                reduced.basis[(i, k)] * weights[i]
            } else {
                0.0
            }
        }));
    }
    projector
}

/// The run-time models of the gyro triads: each subset's information (scaled by σ₀²) and the
/// triad's weight in the fallback rate.
fn gyro_models(gyros: &[GyroTriad], sigma0: f64) -> Result<Vec<GyroModel<f64>>, SolveError> {
    let total: Matrix3<f64> = gyros
        .iter()
        .map(|g| subset_information(g.covariance(), 0b111))
        .sum();
    let total_inv = if gyros.is_empty() {
        Matrix3::zeros()
    } else {
        total.try_inverse().ok_or(SolveError::Factorization {
            stage: "inverse of the total gyro information",
        })?
    };
    Ok(gyros
        .iter()
        .map(|g| GyroModel {
            range: g.range(),
            information: core::array::from_fn(|mask| {
                subset_information(g.covariance(), mask) * (sigma0 * sigma0)
            }),
            mix: total_inv * subset_information(g.covariance(), 0b111),
        })
        .collect())
}

impl FusedDesign {
    /// The fused design of `array` with accelerometer noise `noise` and the gyro triads
    /// `gyros` (none for the gyro-free nonlinear mode).
    ///
    /// # Errors
    /// Everything [`Design::new`] reports for the gyro-aided linear part (an invalid layout
    /// or noise model, [`SolveError::NotIdentifiable`] when `[F T]` is short of rank 6, a
    /// failed factorisation); [`SolveError::Parameter`] for bad options;
    /// [`SolveError::RateNotIdentifiable`] without a gyro when the array alone cannot
    /// determine ω ([`FusedObservability::rate_rank`] below 3).
    pub fn new<A: AccelArray + ?Sized>(
        array: &A,
        noise: &AccelNoise,
        gyros: &[GyroTriad],
        options: &FusedOptions,
    ) -> Result<Self, SolveError> {
        options.validate()?;
        for g in gyros {
            // the constructors validate; checked again so that no triad reaches a
            // factorisation unchecked
            let checked = GyroTriad::with_covariance(g.covariance)?;
            if let Some(r) = g.range {
                checked.with_range(r)?;
            }
        }
        let tol = options.design.rank_tolerance;
        let linear = Design::new(array, noise, Mode::GyroAided, &options.design)?;
        let stds = linear.noise_std();
        let sigma0 = stds.iter().copied().fold(f64::INFINITY, f64::min);
        let weights: Vec<f64> = stds.iter().map(|s| sigma0 / s).collect();
        let reduced = Reduced::of(linear.regressor(), &weights, tol)?;
        let projector = projector(&linear, &reduced, &weights);
        let models = gyro_models(gyros, sigma0)?;
        let rate_rank = rate_rank(&reduced.matrix, tol);
        let observability = FusedObservability {
            linear: linear.observability().clone(),
            reduced_rank: reduced.rank,
            rate_rank,
            linear_start: reduced.inverse.is_some(),
            gyros: gyros.len(),
        };
        if gyros.is_empty() && rate_rank < 3 {
            return Err(SolveError::RateNotIdentifiable { rate_rank });
        }
        let est = linear.estimator();
        let mut centripetal = SMatrix::<f64, 6, 6>::zeros();
        centripetal
            .fixed_rows_mut::<3>(0)
            .copy_from(est.wdot_centripetal_gain());
        centripetal
            .fixed_rows_mut::<3>(3)
            .copy_from(est.force_centripetal_gain());
        let core = FusedCore {
            centripetal,
            reduced: reduced.matrix,
            reduced_inverse: reduced.inverse,
            sigma0,
            tolerance2: (options.tolerance * sigma0).powi(2),
            snr2: options.rate_snr * options.rate_snr,
            pivot: tol.max(64.0 * f64::EPSILON),
            max_rate: options.max_rate,
            max_iterations: options.max_iterations,
        };
        let estimator = FusedEstimator::from_parts(&projector, core, &models).map_err(|_| {
            SolveError::Factorization {
                stage: "fused run-time matrices (not finite)",
            }
        })?;
        Ok(Self {
            estimator,
            linear,
            observability,
            gyros: gyros.to_vec(),
            options: *options,
        })
    }

    /// The fused design with one gyro triad and the default options.
    ///
    /// # Errors
    /// See [`FusedDesign::new`].
    pub fn with_gyro<A: AccelArray + ?Sized>(
        array: &A,
        noise: &AccelNoise,
        gyro: GyroTriad,
    ) -> Result<Self, SolveError> {
        Self::new(array, noise, &[gyro], &FusedOptions::default())
    }

    /// The gyro-free nonlinear design (no gyro) with the default options: ω up to sign from
    /// the array, the sign from the previous estimate.
    ///
    /// # Errors
    /// See [`FusedDesign::new`].
    pub fn gyro_free<A: AccelArray + ?Sized>(
        array: &A,
        noise: &AccelNoise,
    ) -> Result<Self, SolveError> {
        Self::new(array, noise, &[], &FusedOptions::default())
    }

    /// The run-time estimator.
    pub fn estimator(&self) -> &DynFusedEstimator<f64> {
        &self.estimator
    }

    /// The run-time estimator, by value.
    pub fn into_estimator(self) -> DynFusedEstimator<f64> {
        self.estimator
    }

    /// The gyro-aided linear design of `(f, ω̇)` given ω (whose gains the fused estimator
    /// applies at its ω̂).
    pub fn linear(&self) -> &Design {
        &self.linear
    }

    /// What the layout and gyros observe.
    pub fn observability(&self) -> &FusedObservability {
        &self.observability
    }

    /// The gyro triads.
    pub fn gyros(&self) -> &[GyroTriad] {
        &self.gyros
    }

    /// The options designed with.
    pub fn options(&self) -> &FusedOptions {
        &self.options
    }

    /// The accelerometer noise stds (m/s²).
    pub fn noise_std(&self) -> &[f64] {
        self.linear.noise_std()
    }

    /// The sensors designed for.
    pub fn sensors(&self) -> &[Accelerometer] {
        self.linear.sensors()
    }

    /// The regressors `F`, `T`, `C`.
    pub fn regressor(&self) -> &Regressor {
        self.linear.regressor()
    }

    /// The in-range channels of every triad for the readings `gyro` (rad/s, one per triad),
    /// as the run time decides them. Body frame.
    pub fn channels_in_range(&self, gyro: &[Vector3<f64>]) -> Vec<[bool; 3]> {
        self.gyros
            .iter()
            .zip(gyro)
            .map(|(g, y)| g.in_range(y))
            .collect()
    }
}
