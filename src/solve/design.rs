//! Design time: identifiability, conditioning and the weighted-least-squares estimator,
//! computed with faer (`docs/model.md`).
//!
//! Every rank decision comes from a singular value decomposition with a stated relative
//! tolerance ([`DesignOptions::rank_tolerance`]), never from a failed inversion:
//!
//! * **Gyro-free.** After whitening by `R^{-1/2}`, the nuisance columns `N = [F C]` are
//!   block-equilibrated (the `F` block and the `C` block each scaled to unit RMS column norm)
//!   and factored; their
//!   range (singular values above `tol · σ_max`) is projected out of `T`, `B = (I − Q Qᵀ) T̃`.
//!   ω̇ is observable along the right singular vectors of `B` whose singular values exceed
//!   `tol · σ_max(T̃)`. When all three are, the BLUE is `K̃ = B⁺`, `Cov = (BᵀB)⁻¹`.
//! * **Gyro-aided.** The centripetal columns are known from the gyro, so `[F T]` is the design;
//!   it is column-equilibrated and factored, and must have rank 6 (to `tol · σ_max`). The WLS
//!   estimate of `[f; ω̇]` is its pseudo-inverse. When the rank is short, the ω̇ directions that
//!   survive projecting out `F` are reported.
//!
//! The condition number reported is `σ_max / σ_min` of the (equilibrated, whitened) reduced
//! design that the estimate inverts: `B` gyro-free, `[F T]` gyro-aided.
//!
//! Equilibration is by blocks of one physical unit (`F` dimensionless, `T` and `C` in m), each
//! block scaled by its Frobenius norm, never column by column: a body rotation mixes the
//! columns within a block but keeps the block's Frobenius norm, so ranks and condition numbers
//! do not depend on the frame the layout is described in, nor on its size.

use super::Mode;
use super::estimator::Estimator;
use super::noise::AccelNoise;
use crate::array::{AccelArray, Accelerometer};
use crate::error::{Requirement, SolveError};
use crate::model::Regressor;
use faer::Mat;
use nalgebra::{DMatrix, Matrix3, SMatrix, Vector3};

/// Options of the design.
#[derive(Debug, Clone, Copy, PartialEq)]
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

/// What a layout can observe of ω̇ in one mode, and how well.
#[derive(Debug, Clone, PartialEq)]
pub struct Observability {
    /// The mode analysed.
    pub mode: Mode,
    /// Number of observable directions of ω̇ (3 when identifiable).
    pub observable_rank: usize,
    /// Orthonormal observable directions of ω̇, best determined first.
    pub observable_directions: Vec<Vector3<f64>>,
    /// Orthonormal unobservable directions (empty when identifiable).
    pub unobservable_directions: Vec<Vector3<f64>>,
    /// Singular values of the whitened tangential columns after projecting out the nuisance
    /// (`f` and `w` gyro-free, `f` gyro-aided), relative to the largest singular value of the
    /// whitened tangential columns themselves: 1 means nothing of that direction is lost to
    /// the nuisance, 0 means everything is. Descending.
    pub relative_singular_values: [f64; 3],
    /// Rank of the nuisance columns: `[F C]` gyro-free, `F` gyro-aided.
    pub nuisance_rank: usize,
    /// Whether the specific force is identifiable too (gyro-aided; always `false` gyro-free).
    pub force_identifiable: bool,
    /// Number of observable directions of f after projecting out ω̇ (gyro-aided; 0
    /// gyro-free).
    pub force_rank: usize,
    /// `σ_max / σ_min` of the reduced design (see the module docs); infinite when not
    /// identifiable.
    pub condition_number: f64,
    /// The relative rank tolerance used.
    pub rank_tolerance: f64,
}

impl Observability {
    /// `true` when all of ω̇ (and, gyro-aided, f) is identifiable.
    pub fn is_identifiable(&self) -> bool {
        self.observable_rank == 3 && (self.mode == Mode::GyroFree || self.force_identifiable)
    }
}

/// A designed estimator with its design-time facts: the run-time [`Estimator`], its
/// [`Observability`], the predicted covariances, and the layout and noise it was designed for
/// (the inputs of [`crate::budget`]).
#[derive(Debug, Clone)]
pub struct Design {
    estimator: Estimator<f64>,
    observability: Observability,
    wdot_covariance: Matrix3<f64>,
    force_covariance: Option<Matrix3<f64>>,
    noise_std: Vec<f64>,
    sensors: Vec<Accelerometer>,
    regressor: Regressor,
}

/// The pieces of an SVD, in nalgebra types.
struct Svd {
    u: DMatrix<f64>,
    s: Vec<f64>,
    v: DMatrix<f64>,
}

fn to_faer(m: &DMatrix<f64>) -> Mat<f64> {
    Mat::from_fn(m.nrows(), m.ncols(), |i, j| m[(i, j)])
}

/// Thin SVD through faer; for fewer rows than columns the full `V` is returned so that the
/// right singular vectors always span the column space (`s` is padded with zeros).
fn svd(m: &DMatrix<f64>) -> Result<Svd, SolveError> {
    let (rows, cols) = m.shape();
    let a = to_faer(m);
    let f =
        if rows >= cols { a.thin_svd() } else { a.svd() }.map_err(|_| SolveError::Factorization)?;
    let (u, sv, v) = (f.U(), f.S().column_vector(), f.V());
    let mut s: Vec<f64> = (0..sv.nrows()).map(|i| sv[i]).collect();
    s.resize(cols, 0.0);
    Ok(Svd {
        u: DMatrix::from_fn(u.nrows(), u.ncols().min(cols), |i, j| u[(i, j)]),
        s,
        v: DMatrix::from_fn(v.nrows(), v.ncols(), |i, j| v[(i, j)]),
    })
}

fn rank(s: &[f64], reference: f64, tol: f64) -> usize {
    s.iter()
        .filter(|&&x| x > tol * reference && x > 0.0)
        .count()
}

/// Scale each block of columns (`blocks` lists their widths, which sum to the column count) by
/// the inverse of its RMS column norm `‖block‖_F / √width`; returns the scaled matrix and the
/// scale of every column (zero blocks are left as they are, with scale 1).
fn equilibrate_blocks(m: &DMatrix<f64>, blocks: &[usize]) -> (DMatrix<f64>, Vec<f64>) {
    let mut out = m.clone();
    let mut scales = Vec::with_capacity(m.ncols());
    let mut start = 0;
    for &w in blocks {
        let norm = m.columns(start, w).norm() / (w as f64).sqrt();
        let norm = if norm > 0.0 { norm } else { 1.0 };
        out.columns_mut(start, w).unscale_mut(norm);
        scales.extend(std::iter::repeat_n(norm, w));
        start += w;
    }
    debug_assert_eq!(start, m.ncols());
    (out, scales)
}

/// An orthonormal basis of the range of `m`, whose column blocks (widths `blocks`) are
/// equilibrated first.
fn range_basis(m: &DMatrix<f64>, blocks: &[usize], tol: f64) -> Result<DMatrix<f64>, SolveError> {
    let (eq, _) = equilibrate_blocks(m, blocks);
    let f = svd(&eq)?;
    if f.s[0] == 0.0 {
        return Ok(DMatrix::zeros(m.nrows(), 0));
    }
    let r = rank(&f.s, f.s[0], tol).min(f.u.ncols());
    Ok(f.u.columns(0, r).into_owned())
}

/// `(I − Q Qᵀ) m`.
fn project_out(q: &DMatrix<f64>, m: &DMatrix<f64>) -> DMatrix<f64> {
    if q.ncols() == 0 {
        m.clone()
    } else {
        m - q * (q.transpose() * m)
    }
}

/// The observable part of the 3 columns of `t` after projecting out `q`.
struct Projected {
    svd: Svd,
    rank: usize,
    relative: [f64; 3],
}

fn projected_tangential(
    q: &DMatrix<f64>,
    t: &DMatrix<f64>,
    tol: f64,
) -> Result<Projected, SolveError> {
    let t_max = svd(t)?.s[0];
    let b = project_out(q, t);
    let f = svd(&b)?;
    let rank = if t_max > 0.0 {
        rank(&f.s, t_max, tol)
    } else {
        0
    };
    let rel = |k: usize| if t_max > 0.0 { f.s[k] / t_max } else { 0.0 };
    Ok(Projected {
        relative: [rel(0), rel(1), rel(2)],
        rank,
        svd: f,
    })
}

fn column3(v: &DMatrix<f64>, j: usize) -> Vector3<f64> {
    Vector3::new(v[(0, j)], v[(1, j)], v[(2, j)])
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
    /// directions and conditioning. Not being identifiable is an answer here, not an error.
    ///
    /// # Errors
    /// An invalid layout ([`SolveError::Layout`]) or noise model
    /// ([`SolveError::InvalidNoise`], [`SolveError::Shape`]), or a failed factorisation.
    pub fn analyse<A: AccelArray + ?Sized>(
        array: &A,
        noise: &AccelNoise,
        mode: Mode,
        options: &DesignOptions,
    ) -> Result<Observability, SolveError> {
        Ok(Self::factor(array, noise, mode, options)?.0)
    }

    /// Design the estimator of `array` in `mode`.
    ///
    /// # Errors
    /// An invalid layout ([`SolveError::Layout`]), noise model ([`SolveError::InvalidNoise`],
    /// [`SolveError::Shape`]) or tolerance ([`SolveError::Parameter`]);
    /// [`SolveError::NotIdentifiable`] (with the observable directions) when ω̇ is not fully
    /// observable; [`SolveError::ForceNotIdentifiable`] gyro-aided when f is not;
    /// [`SolveError::Factorization`] if the SVD fails.
    pub fn new<A: AccelArray + ?Sized>(
        array: &A,
        noise: &AccelNoise,
        mode: Mode,
        options: &DesignOptions,
    ) -> Result<Self, SolveError> {
        let (observability, built) = Self::factor(array, noise, mode, options)?;
        match built {
            Some(d) => Ok(d),
            None if observability.observable_rank < 3 => Err(SolveError::NotIdentifiable {
                mode,
                observable_rank: observability.observable_rank,
                observable_directions: observability
                    .observable_directions
                    .iter()
                    .map(|v| [v.x, v.y, v.z])
                    .collect(),
                force_identifiable: observability.force_identifiable,
            }),
            None if !observability.force_identifiable => Err(SolveError::ForceNotIdentifiable {
                axes_rank: observability.force_rank,
            }),
            // ω̇ and f each observable but [F T] short of rank 6 to the tolerance
            None => Err(SolveError::NotIdentifiable {
                mode,
                observable_rank: 3,
                observable_directions: observability
                    .observable_directions
                    .iter()
                    .map(|v| [v.x, v.y, v.z])
                    .collect(),
                force_identifiable: true,
            }),
        }
    }

    #[allow(clippy::type_complexity)]
    fn factor<A: AccelArray + ?Sized>(
        array: &A,
        noise: &AccelNoise,
        mode: Mode,
        options: &DesignOptions,
    ) -> Result<(Observability, Option<Design>), SolveError> {
        let options = DesignOptions::with_rank_tolerance(options.rank_tolerance)?;
        let tol = options.rank_tolerance;
        array.validate()?;
        let stds = noise.stds(array)?;
        let weights: Vec<f64> = stds.iter().map(|s| 1.0 / s).collect();
        let reg = Regressor::of(array);
        let n = reg.sensors();
        let whiten = |m: &DMatrix<f64>| {
            DMatrix::from_fn(m.nrows(), m.ncols(), |i, j| m[(i, j)] * weights[i])
        };
        let (f, t, c) = (
            whiten(&reg.force),
            whiten(&reg.tangential),
            whiten(&reg.centripetal),
        );

        let nuisance = match mode {
            Mode::GyroFree => {
                let mut fc = DMatrix::zeros(n, 9);
                fc.columns_mut(0, 3).copy_from(&f);
                fc.columns_mut(3, 6).copy_from(&c);
                fc
            }
            Mode::GyroAided => f.clone(),
        };
        let blocks: &[usize] = match mode {
            Mode::GyroFree => &[3, 6],
            Mode::GyroAided => &[3],
        };
        let q = range_basis(&nuisance, blocks, tol)?;
        let p = projected_tangential(&q, &t, tol)?;
        let observable_rank = p.rank;
        let observable_directions = (0..observable_rank).map(|j| column3(&p.svd.v, j)).collect();
        let unobservable_directions = (observable_rank..3).map(|j| column3(&p.svd.v, j)).collect();

        let mut obs = Observability {
            mode,
            observable_rank,
            observable_directions,
            unobservable_directions,
            relative_singular_values: p.relative,
            nuisance_rank: q.ncols(),
            force_identifiable: false,
            force_rank: 0,
            condition_number: f64::INFINITY,
            rank_tolerance: tol,
        };

        let sensors = array.accelerometers().to_vec();
        match mode {
            Mode::GyroFree => {
                if observable_rank < 3 {
                    return Ok((obs, None));
                }
                let Svd { u, s, v } = p.svd;
                obs.condition_number = s[0] / s[2];
                // K̃ = V Σ⁻¹ Uᵀ, then un-whiten: K = K̃ R^{-1/2}
                let sinv =
                    Matrix3::from_diagonal(&Vector3::new(1.0 / s[0], 1.0 / s[1], 1.0 / s[2]));
                let v3: Matrix3<f64> = Matrix3::from_fn(|i, j| v[(i, j)]);
                let k_white = v3 * sinv * u.columns(0, 3).transpose();
                let wdot_gain = (0..n)
                    .map(|i| {
                        Vector3::new(k_white[(0, i)], k_white[(1, i)], k_white[(2, i)]) * weights[i]
                    })
                    .collect();
                let wdot_covariance = v3 * sinv * sinv * v3.transpose();
                let estimator = Estimator::from_gains(
                    Mode::GyroFree,
                    wdot_gain,
                    Vec::new(),
                    SMatrix::zeros(),
                    SMatrix::zeros(),
                )
                .map_err(|_| SolveError::Factorization)?;
                let design = Design {
                    estimator,
                    observability: obs.clone(),
                    wdot_covariance,
                    force_covariance: None,
                    noise_std: stds,
                    sensors,
                    regressor: reg,
                };
                Ok((obs, Some(design)))
            }
            Mode::GyroAided => {
                // is f identifiable with ω̇ as nuisance?
                let qt = range_basis(&t, &[3], tol)?;
                let pf = projected_tangential(&qt, &f, tol)?;
                obs.force_rank = pf.rank;
                obs.force_identifiable = pf.rank == 3;
                if observable_rank < 3 || !obs.force_identifiable {
                    return Ok((obs, None));
                }
                let mut m = DMatrix::zeros(n, 6);
                m.columns_mut(0, 3).copy_from(&f);
                m.columns_mut(3, 3).copy_from(&t);
                let (meq, norms) = equilibrate_blocks(&m, &[3, 3]);
                let Svd { u, s, v } = svd(&meq)?;
                if rank(&s, s[0], tol) < 6 {
                    return Ok((obs, None));
                }
                obs.condition_number = s[0] / s[5];
                // K_eq = V Σ⁻¹ Uᵀ (6×N); x = D⁻¹ x_eq; K = D⁻¹ K_eq R^{-1/2}
                let dinv = DMatrix::from_diagonal(&nalgebra::DVector::from_iterator(
                    6,
                    norms.iter().map(|d| 1.0 / d),
                ));
                let sinv = DMatrix::from_diagonal(&nalgebra::DVector::from_iterator(
                    6,
                    s.iter().take(6).map(|x| 1.0 / x),
                ));
                let v6 = v.columns(0, 6).into_owned();
                let k_white = &dinv * &v6 * &sinv * u.columns(0, 6).transpose();
                let k = DMatrix::from_fn(6, n, |r, i| k_white[(r, i)] * weights[i]);
                let cov = &dinv * &v6 * &sinv * &sinv * v6.transpose() * &dinv;
                let kc = -(&k * &reg.centripetal);
                let force_gain = (0..n)
                    .map(|i| Vector3::new(k[(0, i)], k[(1, i)], k[(2, i)]))
                    .collect();
                let wdot_gain = (0..n)
                    .map(|i| Vector3::new(k[(3, i)], k[(4, i)], k[(5, i)]))
                    .collect();
                let force_c = SMatrix::<f64, 3, 6>::from_fn(|r, j| kc[(r, j)]);
                let wdot_c = SMatrix::<f64, 3, 6>::from_fn(|r, j| kc[(r + 3, j)]);
                let estimator =
                    Estimator::from_gains(Mode::GyroAided, wdot_gain, force_gain, wdot_c, force_c)
                        .map_err(|_| SolveError::Factorization)?;
                let design = Design {
                    estimator,
                    observability: obs.clone(),
                    wdot_covariance: Matrix3::from_fn(|i, j| cov[(i + 3, j + 3)]),
                    force_covariance: Some(Matrix3::from_fn(|i, j| cov[(i, j)])),
                    noise_std: stds,
                    sensors,
                    regressor: reg,
                };
                Ok((obs, Some(design)))
            }
        }
    }

    /// The run-time estimator.
    pub fn estimator(&self) -> &Estimator<f64> {
        &self.estimator
    }

    /// The run-time estimator, by value.
    pub fn into_estimator(self) -> Estimator<f64> {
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

    /// ω̇ covariance from the accelerometer white noise, `(BᵀB)⁻¹` from the factorisation
    /// (rad²/s⁴). [`crate::budget::wdot_covariance`] computes the same as `K R Kᵀ`.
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

impl Estimator<f64> {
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
