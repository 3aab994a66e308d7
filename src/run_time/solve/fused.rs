//! The run time of fused maximum-likelihood estimation (`docs/fused.md`): ω, ω̇ and f
//! together from the accelerometer array and the gyro triads, allocation-free, in the
//! `no_std` core.
//!
//! A [`FusedDesign`](super::FusedDesign) (feature `design`) precomputes everything that does
//! not depend on ω; what is left per sample is small fixed-size algebra:
//!
//! 1. one pass over the N readings, `z = P A` with a 12 × N projector: the gyro-aided gains
//!    of ω̇ and f (the linear part, `[ω̇; f] = K (A − C w(ω))`) and the six whitened
//!    combinations `s` of the readings orthogonal to `[F T]`, in which the centripetal terms
//!    are all that is left: `s = R w(ω) + e`, `e` white of std σ₀ (the smallest
//!    accelerometer std);
//! 2. the gyro channels in range (a channel at or beyond its triad's range is dropped from the
//!    likelihood for this sample) add their information `Λ` and `η = Σ Λ_k y_k`;
//! 3. Gauss–Newton on the concentrated cost `J(ω) = |s − R w(ω)|² + Σ_k |y_k − ω|²_{Λ_k}`
//!    in three unknowns (the Jacobian of `w` is [`centripetal_vector_jacobian`]), from the
//!    gyro (all three directions in range), else from the previous estimate or the array's
//!    linear solution, with a convergence test on the Newton decrement, a backtracking line
//!    search and a fixed iteration cap;
//! 4. the linear part at the estimate: `[ω̇; f] = K A + K_c w(ω̂)`.
//!
//! Cost: 12 N multiply–adds for the projection plus about 250 flops per Gauss–Newton
//! iteration (two or three iterations from a warm start).
//!
//! The run-time forms are [`FixedFusedEstimator`] (const-generic sensor and triad counts, no
//! heap) and, with `std`, [`FusedEstimator`] (any count, on the heap). They share one kernel,
//! so they give the same bits. Both implement [`FusedSolver`] (the stateless per-sample
//! solve) and [`Process`] (a caller-owned [`FusedState`] remembers the last estimate for the
//! warm start and the sign).

use super::{AngularAccelSolver, Mode};
use crate::model::centripetal_vector;
#[cfg(doc)]
use crate::model::centripetal_vector_jacobian;
use crate::process::{Finite, Process};
use nalgebra::{Matrix3, RealField, SMatrix, SVector, Vector3};
use simba::scalar::SupersetOf;

/// Rows of the per-sample projector: ω̇ (3), f (3), the reduced centripetal combinations (6).
pub(crate) const PROJECTOR_ROWS: usize = 12;

/// How the sign of ω was decided in one sample. The array alone sees ω only through
/// `w(ω) = ω ωᵀ − |ω|² I`, which is even in ω.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
#[non_exhaustive]
pub enum SignSource {
    /// Gyro channels in range carry the sign (the gyro term of the likelihood is not even).
    Gyro,
    /// The signs of saturated gyro channels: a channel clipped at `+range` says that the rate
    /// along it exceeds the range.
    SaturatedGyro,
    /// Continuity with the previous estimate (no gyro channel says anything).
    Previous,
    /// Nothing decides it: the estimate may be `−ω`.
    Unresolved,
}

/// What happened in one sample of a fused solve.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[non_exhaustive]
pub struct FusedReport {
    /// Gauss–Newton iterations taken (at most the design's cap).
    pub iterations: u32,
    /// The convergence test passed (Newton decrement below the tolerance, or a step at the
    /// rounding level of ω) within the cap.
    pub converged: bool,
    /// ω is determined in this sample: either the gyro channels in range cover all three
    /// directions, or the array's information about the rest is non-singular and resolves
    /// `|ω̂|` from zero (module docs of [`FusedDesign`](super::FusedDesign)).
    pub observable: bool,
    /// ω was not observable and the output is the gyro-aided solution at the gyro's reading
    /// as read (saturated channels at their limit), flagged so.
    pub fallback: bool,
    /// How the sign of ω was decided.
    pub sign: SignSource,
    /// Gyro channels used (in range), over all triads.
    pub gyro_channels: u8,
    /// Gyro channels dropped as saturated, over all triads.
    pub saturated_channels: u8,
}

impl FusedReport {
    /// `converged && observable && !fallback`: the sample is a converged maximum-likelihood
    /// estimate (the `converged` column of a command-line solve).
    pub fn is_ok(&self) -> bool {
        self.converged && self.observable && !self.fallback
    }
}

/// The fused estimate of one sample: θ = (ω, ω̇, f) and how it was obtained.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct FusedEstimate<T> {
    /// Body rate ω, rad/s.
    pub omega: Vector3<T>,
    /// Angular acceleration ω̇, rad/s².
    pub angular_acceleration: Vector3<T>,
    /// Specific force at the reference point f, m/s².
    pub force: Vector3<T>,
    /// Iterations, convergence, observability, sign.
    pub report: FusedReport,
}

/// The run-time model of one gyro triad: its range and, for each of the eight subsets of its
/// channels that can be in range, the information the subset carries (scaled by σ₀², see
/// the module docs) and the fallback weight of the triad.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GyroModel<T: RealField + Copy> {
    /// Range per channel, rad/s (`None`: never saturates).
    pub(crate) range: Option<T>,
    /// `σ₀² (Q_S)⁻¹` embedded in 3 × 3, indexed by the mask of channels in range (bit j =
    /// channel j).
    pub(crate) information: [Matrix3<T>; 8],
    /// The triad's weight in the fallback rate `Σ_k M_k y_k` (`M_k = (Σ Q⁻¹)⁻¹ Q_k⁻¹`).
    pub(crate) mix: Matrix3<T>,
}

impl<T: RealField + Copy> GyroModel<T> {
    /// The range per channel, rad/s (`None`: the triad never saturates).
    pub fn range(&self) -> Option<T> {
        self.range
    }

    /// The same model in another scalar type.
    pub fn cast<U: RealField + Copy + SupersetOf<T>>(&self) -> GyroModel<U> {
        GyroModel {
            range: self.range.map(nalgebra::convert),
            information: self.information.map(|m| m.cast()),
            mix: self.mix.cast(),
        }
    }
}

/// Everything of a fused estimator but its per-sensor projector and its gyros: the
/// centripetal gains of the linear part, the reduced centripetal regressor, the optional
/// linear initialiser and the solver's constants.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct FusedCore<T: RealField + Copy> {
    /// `K_c = −K C` for ω̇ (rows 0–2) and f (rows 3–5).
    pub(crate) centripetal: SMatrix<T, 6, 6>,
    /// `R`: `s = R w(ω) + e` (rows beyond the reduced rank are zero), m (scaled units).
    pub(crate) reduced: SMatrix<T, 6, 6>,
    /// `R⁻¹` when the reduced rank is 6 and `R` is well conditioned: the linear solution
    /// `ŵ = R⁻¹ s` of the gyro-free design, from which ω follows up to sign.
    pub(crate) reduced_inverse: Option<SMatrix<T, 6, 6>>,
    /// σ₀, the smallest accelerometer std (m/s²): the unit of the scaled cost.
    pub(crate) sigma0: T,
    /// `(tolerance · σ₀)²`: the Newton decrement below which the iteration has converged.
    pub(crate) tolerance2: T,
    /// `snr²`: a direction the in-range gyro does not cover is resolved when
    /// `snr² tr Cov(ω̂) ≤ |ω̂|²`.
    pub(crate) snr2: T,
    /// Relative pivot tolerance of the 3 × 3 Cholesky factorisations.
    pub(crate) pivot: T,
    /// Largest rate component an iterate may take, rad/s.
    pub(crate) max_rate: T,
    /// Gauss–Newton iteration cap.
    pub(crate) max_iterations: u32,
}

impl<T: RealField + Copy> FusedCore<T> {
    fn cast<U: RealField + Copy + SupersetOf<T>>(&self) -> FusedCore<U> {
        FusedCore {
            centripetal: self.centripetal.cast(),
            reduced: self.reduced.cast(),
            reduced_inverse: self.reduced_inverse.map(|m| m.cast()),
            sigma0: nalgebra::convert(self.sigma0),
            tolerance2: nalgebra::convert(self.tolerance2),
            snr2: nalgebra::convert(self.snr2),
            pivot: nalgebra::convert(self.pivot),
            max_rate: nalgebra::convert(self.max_rate),
            max_iterations: self.max_iterations,
        }
    }
}

/// A lower-triangular Cholesky factor of a 3 × 3 symmetric matrix, or `None` when a pivot is
/// not above `pivot` times the largest diagonal entry (or not finite).
fn cholesky3<T: RealField + Copy>(h: &Matrix3<T>, pivot: T) -> Option<Matrix3<T>> {
    let scale = h[(0, 0)].max(h[(1, 1)]).max(h[(2, 2)]);
    if scale.partial_cmp(&T::zero()) != Some(core::cmp::Ordering::Greater) || !scale.is_finite() {
        return None;
    }
    let floor = pivot * scale;
    let mut l = Matrix3::zeros();
    for j in 0..3 {
        let mut d = h[(j, j)];
        for k in 0..j {
            d -= l[(j, k)] * l[(j, k)];
        }
        if d.partial_cmp(&floor) != Some(core::cmp::Ordering::Greater) || !d.is_finite() {
            return None;
        }
        let dj = d.sqrt();
        l[(j, j)] = dj;
        for i in j + 1..3 {
            let mut s = h[(i, j)];
            for k in 0..j {
                s -= l[(i, k)] * l[(j, k)];
            }
            l[(i, j)] = s / dj;
        }
    }
    Some(l)
}

/// `x` with `L Lᵀ x = b`.
fn cholesky_solve<T: RealField + Copy>(l: &Matrix3<T>, b: &Vector3<T>) -> Vector3<T> {
    let mut y = *b;
    for i in 0..3 {
        for k in 0..i {
            y[i] = y[i] - l[(i, k)] * y[k];
        }
        y[i] /= l[(i, i)];
    }
    for i in (0..3).rev() {
        for k in i + 1..3 {
            y[i] = y[i] - l[(k, i)] * y[k];
        }
        y[i] /= l[(i, i)];
    }
    y
}

/// `tr (L Lᵀ)⁻¹ = ‖L⁻¹‖_F²`.
fn inverse_trace<T: RealField + Copy>(l: &Matrix3<T>) -> T {
    let mut total = T::zero();
    for c in 0..3 {
        // column c of L⁻¹ by forward substitution
        let mut x = Vector3::zeros();
        for i in c..3 {
            let mut s = if i == c { T::one() } else { T::zero() };
            for k in c..i {
                s -= l[(i, k)] * x[k];
            }
            x[i] = s / l[(i, i)];
        }
        total += x.norm_squared();
    }
    total
}

fn clamp3<T: RealField + Copy>(v: Vector3<T>, bound: T) -> Vector3<T> {
    v.map(|x| x.max(-bound).min(bound))
}

/// `R ∂w/∂ω` (6 × 3) from the four non-zero entries of each column of `∂w/∂ω`
/// ([`centripetal_vector_jacobian`]): `∂w/∂ω_x = (0, −2x, −2x, y, z, 0)`,
/// `∂w/∂ω_y = (−2y, 0, −2y, x, 0, z)`, `∂w/∂ω_z = (−2z, −2z, 0, 0, x, y)`.
#[inline(always)]
fn reduced_jacobian<T: RealField + Copy>(r: &SMatrix<T, 6, 6>, w: &Vector3<T>) -> SMatrix<T, 6, 3> {
    let (x, y, z) = (w.x, w.y, w.z);
    let (x2, y2, z2) = (x + x, y + y, z + z);
    SMatrix::<T, 6, 3>::from_fn(|i, j| match j {
        0 => y * r[(i, 3)] + z * r[(i, 4)] - x2 * (r[(i, 1)] + r[(i, 2)]),
        1 => x * r[(i, 3)] + z * r[(i, 5)] - y2 * (r[(i, 0)] + r[(i, 2)]),
        _ => x * r[(i, 4)] + y * r[(i, 5)] - z2 * (r[(i, 0)] + r[(i, 1)]),
    })
}

/// ω up to sign from the centripetal products `w`: `ω ωᵀ = W − tr(W)/2 · I`, read off the
/// column of its largest diagonal entry; `None` when no diagonal entry is positive.
fn rate_from_products<T: RealField + Copy>(w: &SVector<T, 6>) -> Option<Vector3<T>> {
    let half = nalgebra::convert::<f64, T>(0.5);
    let t = (w[0] + w[1] + w[2]) * half;
    let m = Matrix3::new(
        w[0] - t,
        w[3],
        w[4],
        w[3],
        w[1] - t,
        w[5],
        w[4],
        w[5],
        w[2] - t,
    );
    let mut k = 0;
    for j in 1..3 {
        if m[(j, j)] > m[(k, k)] {
            k = j;
        }
    }
    let d = m[(k, k)];
    if d.partial_cmp(&T::zero()) != Some(core::cmp::Ordering::Greater) {
        return None;
    }
    Some(m.column(k).into_owned() / d.sqrt())
}

/// The gyro readings of one sample: one per triad, or one reading given to every triad (the
/// [`AngularAccelSolver`] interface has a single rate).
#[derive(Debug, Clone, Copy)]
pub(crate) enum Gyro<'a, T> {
    PerTriad(&'a [Vector3<T>]),
    Same(&'a Vector3<T>),
}

/// `max_i |v_i|`.
fn max_abs<T: RealField + Copy>(v: &Vector3<T>) -> T {
    v.x.abs().max(v.y.abs()).max(v.z.abs())
}

/// The one per-sample kernel shared by [`FusedEstimator`] and [`FixedFusedEstimator`].
///
/// `projector` holds 12 scalars per sensor (column-major 12 × N), `gyros` one model per
/// triad, `gyro` one reading per triad ([`Gyro::PerTriad`]) or one for all
/// ([`Gyro::Same`]).
///
/// # Panics
/// When `readings.len() * 12 != projector.len()` or a per-triad `gyro` has another length
/// than `gyros`.
#[inline]
pub(crate) fn solve<T: RealField + Copy>(
    core: &FusedCore<T>,
    projector: &[T],
    gyros: &[GyroModel<T>],
    readings: &[T],
    gyro: Gyro<'_, T>,
    previous: Option<&Vector3<T>>,
) -> FusedEstimate<T> {
    assert_eq!(
        readings.len() * PROJECTOR_ROWS,
        projector.len(),
        "one reading per sensor"
    );
    if let Gyro::PerTriad(g) = gyro {
        assert_eq!(g.len(), gyros.len(), "one reading per gyro triad");
    }
    let zero = T::zero();

    // 1. one pass over the readings
    let mut z = [zero; PROJECTOR_ROWS];
    for (p, &a) in projector.chunks_exact(PROJECTOR_ROWS).zip(readings) {
        for (zk, &pk) in z.iter_mut().zip(p) {
            *zk += pk * a;
        }
    }
    let s = SVector::<T, 6>::from_fn(|i, _| z[6 + i]);

    // 2. the gyro channels in range
    let mut lambda = Matrix3::zeros();
    let mut eta = Vector3::zeros();
    let mut covered = 0u8;
    let mut used = 0u8;
    let mut saturated = 0u8;
    let mut clipped = Vector3::zeros(); // Σ sign(y_j) over saturated channels j
    let mut fallback_rate = Vector3::zeros();
    for (k, model) in gyros.iter().enumerate() {
        let y = match gyro {
            Gyro::PerTriad(g) => &g[k],
            Gyro::Same(y) => y,
        };
        let mut mask = 0u8;
        for j in 0..3 {
            let in_range = match model.range {
                Some(range) => y[j].abs() < range,
                None => true,
            };
            if in_range {
                mask |= 1 << j;
                used += 1;
            } else {
                saturated += 1;
                clipped[j] += if y[j] > zero { T::one() } else { -T::one() };
            }
        }
        let info = &model.information[mask as usize];
        lambda += info;
        eta += info * y;
        covered |= mask;
        fallback_rate += model.mix * y;
    }
    let full_gyro = covered == 0b111;
    let any_gyro = used > 0;

    // the array's linear solution ŵ = R⁻¹ s (only needed when the gyro does not cover ω)
    let linear = || core.reduced_inverse.map(|ri| ri * s);

    // 3. the starting point and its sign
    let (start, sign) = if full_gyro {
        match cholesky3(&lambda, core.pivot) {
            Some(l) => (cholesky_solve(&l, &eta), SignSource::Gyro),
            None => (fallback_rate, SignSource::Gyro),
        }
    } else {
        let from_linear = linear().as_ref().and_then(rate_from_products);
        let candidate = match (any_gyro, previous, from_linear) {
            (true, Some(p), _) => *p,
            (_, _, Some(w)) => w,
            (_, Some(p), None) => *p,
            (_, None, None) => fallback_rate,
        };
        let score = clipped.dot(&candidate);
        if saturated > 0 && score != zero {
            let c = if score < zero { -candidate } else { candidate };
            (c, SignSource::SaturatedGyro)
        } else if any_gyro {
            // the gyro term's log-likelihood ratio of ±candidate is 4 candidate·η
            let c = if candidate.dot(&eta) < zero {
                -candidate
            } else {
                candidate
            };
            (c, SignSource::Gyro)
        } else if let Some(p) = previous {
            let c = if candidate.dot(p) < zero {
                -candidate
            } else {
                candidate
            };
            (c, SignSource::Previous)
        } else {
            (candidate, SignSource::Unresolved)
        }
    };

    // 4. Gauss–Newton on the concentrated cost
    let r_mat = &core.reduced;
    let mut omega = clamp3(start, core.max_rate);
    let mut residual = s - r_mat * centripetal_vector(&omega);
    let mut factor: Option<Matrix3<T>> = None;
    let mut iterations = 0u32;
    let mut converged = false;
    let rounding = T::default_epsilon() * nalgebra::convert::<f64, T>(64.0);
    let half = nalgebra::convert::<f64, T>(0.5);
    let (s_norm, eta_norm) = (s.lp_norm(1), eta.lp_norm(1));
    while iterations < core.max_iterations {
        iterations += 1;
        let jac = reduced_jacobian(r_mat, &omega);
        let h = jac.tr_mul(&jac) + lambda;
        let gyro_gradient = eta - lambda * omega;
        let g = jac.tr_mul(&residual) + gyro_gradient;
        let Some(l) = cholesky3(&h, core.pivot) else {
            factor = None;
            break;
        };
        factor = Some(l);
        let delta = cholesky_solve(&l, &g);
        let decrement = delta.dot(&g);
        if decrement <= core.tolerance2 || max_abs(&delta) <= rounding * max_abs(&omega) {
            omega = clamp3(omega + delta, core.max_rate);
            converged = true;
            break;
        }
        // backtracking: accept the first step that does not increase the cost
        let mut step = delta;
        let mut accepted = false;
        for _ in 0..4 {
            let candidate = clamp3(omega + step, core.max_rate);
            let d = candidate - omega;
            let r_new = s - r_mat * centripetal_vector(&candidate);
            let change = (r_new - residual).dot(&(r_new + residual))
                - (d.dot(&gyro_gradient) + d.dot(&gyro_gradient))
                + d.dot(&(lambda * d));
            // what rounding makes of a change that is really zero: the residuals cancel
            // against `s` to `ε |s|`, the gyro gradient against `η` to `ε |η|`
            let noise = rounding
                * (s_norm * (r_new.lp_norm(1) + residual.lp_norm(1)) + d.lp_norm(1) * eta_norm);
            if change <= noise {
                omega = candidate;
                residual = r_new;
                accepted = true;
                break;
            }
            step *= half;
        }
        if !accepted {
            break;
        }
    }

    // 5. observability, the fallback, the linear part
    let observable = full_gyro
        || factor.is_some_and(|l| {
            core.snr2 * core.sigma0 * core.sigma0 * inverse_trace(&l) <= omega.norm_squared()
        });
    let fallback = !observable && !gyros.is_empty();
    let w = if fallback {
        omega = fallback_rate;
        centripetal_vector(&omega)
    } else {
        match (observable, if observable { None } else { linear() }) {
            // gyro-free and ω not resolved: f and ω̇ from the linear gyro-free solution
            (false, Some(lin)) => lin,
            _ => centripetal_vector(&omega),
        }
    };
    let x = core.centripetal * w;
    FusedEstimate {
        omega,
        angular_acceleration: Vector3::new(z[0] + x[0], z[1] + x[1], z[2] + x[2]),
        force: Vector3::new(z[3] + x[3], z[4] + x[4], z[5] + x[5]),
        report: FusedReport {
            iterations,
            converged,
            observable,
            fallback,
            sign,
            gyro_channels: used,
            saturated_channels: saturated,
        },
    }
}

/// A fused estimator: one sample's readings and gyro readings (and, optionally, the previous
/// estimate of ω) to θ = (ω, ω̇, f). Implemented by [`FixedFusedEstimator`] and, with `std`,
/// [`FusedEstimator`]; the compensator's [`FusedSource`](crate::tangential::FusedSource)
/// takes any.
pub trait FusedSolver {
    /// The scalar type (`f32` or `f64`).
    type Scalar: RealField + Copy;
    /// Number of accelerometer readings per sample.
    fn sensors(&self) -> usize;
    /// Number of gyro triads (readings per sample); 0 for a gyro-free design.
    fn gyros(&self) -> usize;
    /// The estimate from `readings` (m/s², [`Self::sensors`] of them), `gyro` (rad/s, one
    /// reading per triad) and the previous estimate of ω (rad/s), used for the warm start
    /// and the sign when the gyro does not cover every direction. Allocation-free and
    /// infallible on finite input.
    ///
    /// # Panics
    /// When a slice has the wrong length (a programming error, like an index out of bounds).
    fn estimate(
        &self,
        readings: &[Self::Scalar],
        gyro: &[Vector3<Self::Scalar>],
        previous: Option<&Vector3<Self::Scalar>>,
    ) -> FusedEstimate<Self::Scalar>;
}

/// One sample for the [`Process`] of a fused estimator: the array readings (m/s²) and one
/// reading per gyro triad (rad/s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FusedInput<'a, T: RealField + Copy> {
    /// A_1 … A_N, m/s².
    pub readings: &'a [T],
    /// One rate per gyro triad, rad/s (empty for a gyro-free design).
    pub gyro: &'a [Vector3<T>],
}

impl<T: RealField + Copy> Finite for FusedInput<'_, T> {
    fn is_finite(&self) -> bool {
        self.readings.iter().all(|a| a.is_finite()) && self.gyro.iter().all(Finite::is_finite)
    }
}

/// The caller-owned state of a fused estimator run as a [`Process`]: the last observable
/// estimate of ω (the warm start and the sign reference of the next sample).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FusedState<T: RealField + Copy> {
    previous: Option<Vector3<T>>,
}

impl<T: RealField + Copy> Default for FusedState<T> {
    fn default() -> Self {
        Self { previous: None }
    }
}

impl<T: RealField + Copy> FusedState<T> {
    /// A state whose previous estimate is `previous` (e.g. to resume a stream).
    pub fn with_previous(previous: Vector3<T>) -> Self {
        Self {
            previous: Some(previous),
        }
    }

    /// The last observable estimate of ω, rad/s.
    pub fn previous(&self) -> Option<&Vector3<T>> {
        self.previous.as_ref()
    }

    /// Advance with one estimate: keep its ω if it was observable and not a fallback.
    pub(crate) fn record(&mut self, e: &FusedEstimate<T>) {
        if e.report.observable && !e.report.fallback {
            self.previous = Some(e.omega);
        }
    }
}

fn process_step<S: FusedSolver>(
    solver: &S,
    state: &mut FusedState<S::Scalar>,
    input: FusedInput<'_, S::Scalar>,
) -> FusedEstimate<S::Scalar> {
    let e = solver.estimate(input.readings, input.gyro, state.previous.as_ref());
    state.record(&e);
    e
}

/// The fused estimator of `N` accelerometers and `G` gyro triads, every matrix fixed-size:
/// `Copy`, no heap, usable in a `#![no_std]` build. Made on the desktop from a design with
/// [`FusedEstimator::to_fixed`] (feature `std`); its output is bit-identical to the heap
/// form's (one shared kernel).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FixedFusedEstimator<T: RealField + Copy, const N: usize, const G: usize> {
    projector: SMatrix<T, PROJECTOR_ROWS, N>,
    core: FusedCore<T>,
    gyros: [GyroModel<T>; G],
}

impl<T: RealField + Copy, const N: usize, const G: usize> FixedFusedEstimator<T, N, G> {
    /// The estimate of one sample (see [`FusedSolver::estimate`]); the lengths are checked by
    /// the types.
    #[inline]
    pub fn estimate(
        &self,
        readings: &[T; N],
        gyro: &[Vector3<T>; G],
        previous: Option<&Vector3<T>>,
    ) -> FusedEstimate<T> {
        solve(
            &self.core,
            self.projector.as_slice(),
            &self.gyros,
            readings,
            Gyro::PerTriad(gyro),
            previous,
        )
    }

    /// The same estimator in another scalar type (e.g. `f32`).
    pub fn cast<U: RealField + Copy + SupersetOf<T>>(&self) -> FixedFusedEstimator<U, N, G> {
        FixedFusedEstimator {
            projector: self.projector.cast(),
            core: self.core.cast(),
            gyros: self.gyros.map(|g| g.cast()),
        }
    }

    /// The gyro triads' run-time models.
    pub fn gyro_models(&self) -> &[GyroModel<T>; G] {
        &self.gyros
    }
}

impl<T: RealField + Copy, const N: usize, const G: usize> FusedSolver
    for FixedFusedEstimator<T, N, G>
{
    type Scalar = T;
    fn sensors(&self) -> usize {
        N
    }
    fn gyros(&self) -> usize {
        G
    }
    #[inline]
    fn estimate(
        &self,
        readings: &[T],
        gyro: &[Vector3<T>],
        previous: Option<&Vector3<T>>,
    ) -> FusedEstimate<T> {
        solve(
            &self.core,
            self.projector.as_slice(),
            &self.gyros,
            readings,
            Gyro::PerTriad(gyro),
            previous,
        )
    }
}

impl<T: RealField + Copy, const N: usize, const G: usize> Process for FixedFusedEstimator<T, N, G> {
    type Input<'a> = FusedInput<'a, T>;
    type Output = FusedEstimate<T>;
    type State = FusedState<T>;
    fn init(&self) -> FusedState<T> {
        FusedState::default()
    }
    /// # Panics
    /// When a slice of `input` has the wrong length.
    #[inline]
    fn step(&self, state: &mut FusedState<T>, input: FusedInput<'_, T>) -> FusedEstimate<T> {
        process_step(self, state, input)
    }
}

/// ω̇ of the fused estimate for the [`AngularAccelSolver`] interface: `omega` is taken as the
/// reading of every gyro triad (ignored gyro-free), no previous estimate. The mode says
/// whether the gyro reading is used: [`Mode::GyroAided`] with a triad, [`Mode::GyroFree`]
/// without.
impl<T: RealField + Copy, const N: usize, const G: usize> AngularAccelSolver
    for FixedFusedEstimator<T, N, G>
{
    type Scalar = T;
    fn sensors(&self) -> usize {
        N
    }
    fn mode(&self) -> Mode {
        if G == 0 {
            Mode::GyroFree
        } else {
            Mode::GyroAided
        }
    }
    /// # Panics
    /// When `readings.len() != N`.
    fn solve(&self, readings: &[T], omega: &Vector3<T>) -> Vector3<T> {
        solve(
            &self.core,
            self.projector.as_slice(),
            &self.gyros,
            readings,
            Gyro::Same(omega),
            None,
        )
        .angular_acceleration
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::centripetal_vector_jacobian;

    #[test]
    fn cholesky_solves_and_refuses_singular_matrices() {
        let h = Matrix3::<f64>::new(4.0, 1.0, 0.5, 1.0, 3.0, -0.2, 0.5, -0.2, 2.0);
        let l = cholesky3(&h, 1e-12).unwrap();
        let b = Vector3::new(1.0, -2.0, 0.5);
        assert!((h * cholesky_solve(&l, &b) - b).norm() < 1e-14);
        assert!((inverse_trace(&l) - h.try_inverse().unwrap().trace()).abs() < 1e-14);
        let singular = Matrix3::new(1.0, 1.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 1.0);
        assert!(cholesky3(&singular, 1e-12).is_none());
        assert!(cholesky3(&Matrix3::<f64>::zeros(), 1e-12).is_none());
        assert!(cholesky3(&(Matrix3::<f64>::identity() * f64::NAN), 1e-12).is_none());
    }

    #[test]
    fn rate_from_products_recovers_the_rate_up_to_sign() {
        for w in [
            Vector3::new(0.3, -1.2, 2.0),
            Vector3::new(-5.0, 0.0, 0.0),
            Vector3::new(0.0, 1e-3, -1e-3),
        ] {
            let got = rate_from_products(&centripetal_vector(&w)).unwrap();
            let got = if got.dot(&w) < 0.0 { -got } else { got };
            assert!((got - w).norm() <= 1e-12 * w.norm(), "{got:?} vs {w:?}");
        }
        assert!(rate_from_products(&SVector::<f64, 6>::zeros()).is_none());
    }

    #[test]
    fn reduced_jacobian_is_r_times_the_jacobian_of_w() {
        let r = SMatrix::<f64, 6, 6>::from_fn(|i, j| ((i * 7 + j * 3) % 5) as f64 - 2.0);
        let w = Vector3::new(0.7, -1.3, 2.1);
        let d = reduced_jacobian(&r, &w) - r * centripetal_vector_jacobian(&w);
        assert!(d.amax() < 1e-14);
    }
}

#[cfg(feature = "std")]
pub use heap::FusedEstimator;

#[cfg(feature = "std")]
mod heap {
    use super::*;
    use crate::error::{Requirement, ShapeError};
    use crate::stream::to_f64;
    use std::vec::Vec;

    /// The fused estimator of any sensor and triad count, on the heap (feature `std`): the
    /// run-time product of a [`FusedDesign`](crate::design::FusedDesign). Applying it
    /// ([`FusedSolver::estimate`], or [`Process::step`] with a [`FusedState`]) is
    /// allocation-free and infallible on finite input; [`Self::cast`] gives the `f32` form,
    /// [`Self::to_fixed`] the heap-free one, with the same bits.
    #[derive(Debug, Clone, PartialEq)]
    pub struct FusedEstimator<T: RealField + Copy> {
        /// 12 scalars per sensor (column-major 12 × N).
        projector: Vec<T>,
        core: FusedCore<T>,
        gyros: Vec<GyroModel<T>>,
    }

    impl<T: RealField + Copy> FusedEstimator<T> {
        /// The estimator from its parts (the design builds it).
        ///
        /// # Errors
        /// A [`ShapeError`] when the projector is empty or not 12 per sensor; a
        /// [`ParameterError`](crate::error::ParameterError) naming a non-finite entry.
        pub(crate) fn from_parts(
            projector: Vec<T>,
            core: FusedCore<T>,
            gyros: Vec<GyroModel<T>>,
        ) -> Result<Self, super::super::EstimatorError> {
            if projector.is_empty() || !projector.len().is_multiple_of(PROJECTOR_ROWS) {
                return Err(ShapeError::new("projector", PROJECTOR_ROWS, projector.len()).into());
            }
            let finite = |field: &'static str, it: &mut dyn Iterator<Item = &T>| {
                Requirement::Finite.check_all(field, it.map(|v| to_f64(*v)))
            };
            finite("projector", &mut projector.iter())?;
            finite("centripetal", &mut core.centripetal.iter())?;
            finite("reduced", &mut core.reduced.iter())?;
            if let Some(ri) = &core.reduced_inverse {
                finite("reduced_inverse", &mut ri.iter())?;
            }
            for g in &gyros {
                finite(
                    "gyro information",
                    &mut g.information.iter().flat_map(|m| m.iter()),
                )?;
                finite("gyro mix", &mut g.mix.iter())?;
            }
            Ok(Self {
                projector,
                core,
                gyros,
            })
        }

        /// Number of accelerometer readings per sample.
        pub fn sensors(&self) -> usize {
            self.projector.len() / PROJECTOR_ROWS
        }

        /// Number of gyro triads.
        pub fn gyros(&self) -> usize {
            self.gyros.len()
        }

        /// The gyro triads' run-time models.
        pub fn gyro_models(&self) -> &[GyroModel<T>] {
            &self.gyros
        }

        /// The Gauss–Newton iteration cap.
        pub fn max_iterations(&self) -> u32 {
            self.core.max_iterations
        }

        /// The reduced centripetal regressor `R` (6 × 6, rows beyond the reduced rank zero),
        /// in units of σ₀ (`s = R w(ω) + e`, `Cov e = σ₀² I`; module docs).
        pub fn reduced_regressor(&self) -> &SMatrix<T, 6, 6> {
            &self.core.reduced
        }

        /// σ₀, the smallest accelerometer noise std (m/s²), the unit of the scaled cost.
        pub fn sigma0(&self) -> T {
            self.core.sigma0
        }

        /// Whether the array alone gives a starting point (the reduced rank is 6): the
        /// gyro-free linear solution `ŵ = R⁻¹ s`.
        pub fn has_linear_start(&self) -> bool {
            self.core.reduced_inverse.is_some()
        }

        /// [`FusedSolver::estimate`] with the lengths checked.
        ///
        /// # Errors
        /// A [`ShapeError`] naming `readings` or `gyro`.
        pub fn try_estimate(
            &self,
            readings: &[T],
            gyro: &[Vector3<T>],
            previous: Option<&Vector3<T>>,
        ) -> Result<FusedEstimate<T>, ShapeError> {
            ShapeError::check("readings", self.sensors(), readings.len())?;
            ShapeError::check("gyro (one per triad)", self.gyros(), gyro.len())?;
            Ok(FusedSolver::estimate(self, readings, gyro, previous))
        }

        /// The same estimator in another scalar type (e.g. `f32` for a microcontroller).
        pub fn cast<U: RealField + Copy + SupersetOf<T>>(&self) -> FusedEstimator<U> {
            FusedEstimator {
                projector: self
                    .projector
                    .iter()
                    .map(|&x| nalgebra::convert(x))
                    .collect(),
                core: self.core.cast(),
                gyros: self.gyros.iter().map(|g| g.cast()).collect(),
            }
        }

        /// The heap-free form of `N` sensors and `G` triads, for firmware; its outputs are
        /// bit-identical to this estimator's.
        ///
        /// # Errors
        /// A [`ShapeError`] naming `sensors` or `gyros` when the counts differ.
        pub fn to_fixed<const N: usize, const G: usize>(
            &self,
        ) -> Result<FixedFusedEstimator<T, N, G>, ShapeError> {
            ShapeError::check("sensors", N, self.sensors())?;
            ShapeError::check("gyros", G, self.gyros())?;
            let gyros: [GyroModel<T>; G] = core::array::from_fn(|k| self.gyros[k]);
            Ok(FixedFusedEstimator {
                projector: SMatrix::<T, PROJECTOR_ROWS, N>::from_column_slice(&self.projector),
                core: self.core,
                gyros,
            })
        }
    }

    impl<T: RealField + Copy> FusedSolver for FusedEstimator<T> {
        type Scalar = T;
        fn sensors(&self) -> usize {
            FusedEstimator::sensors(self)
        }
        fn gyros(&self) -> usize {
            self.gyros.len()
        }
        #[inline]
        fn estimate(
            &self,
            readings: &[T],
            gyro: &[Vector3<T>],
            previous: Option<&Vector3<T>>,
        ) -> FusedEstimate<T> {
            solve(
                &self.core,
                &self.projector,
                &self.gyros,
                readings,
                Gyro::PerTriad(gyro),
                previous,
            )
        }
    }

    impl<T: RealField + Copy> Process for FusedEstimator<T> {
        type Input<'a> = FusedInput<'a, T>;
        type Output = FusedEstimate<T>;
        type State = FusedState<T>;
        fn init(&self) -> FusedState<T> {
            FusedState::default()
        }
        /// # Panics
        /// When a slice of `input` has the wrong length.
        #[inline]
        fn step(&self, state: &mut FusedState<T>, input: FusedInput<'_, T>) -> FusedEstimate<T> {
            process_step(self, state, input)
        }
    }

    /// ω̇ of the fused estimate for the [`AngularAccelSolver`] interface: `omega` is taken as
    /// the reading of every gyro triad (ignored gyro-free), no previous estimate. The mode
    /// says whether the gyro reading is used: [`Mode::GyroAided`] with a triad,
    /// [`Mode::GyroFree`] without.
    impl<T: RealField + Copy> AngularAccelSolver for FusedEstimator<T> {
        type Scalar = T;
        fn sensors(&self) -> usize {
            FusedEstimator::sensors(self)
        }
        fn mode(&self) -> Mode {
            if self.gyros.is_empty() {
                Mode::GyroFree
            } else {
                Mode::GyroAided
            }
        }
        /// # Panics
        /// When `readings.len()` differs from the sensor count.
        fn solve(&self, readings: &[T], omega: &Vector3<T>) -> Vector3<T> {
            solve(
                &self.core,
                &self.projector,
                &self.gyros,
                readings,
                Gyro::Same(omega),
                None,
            )
            .angular_acceleration
        }
    }
}
