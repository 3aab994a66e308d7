//! The run time of fused maximum-likelihood estimation (`docs/fused.md`): ω, ω̇ and f
//! together from the accelerometer array and the gyro triads, allocation-free, in the
//! `no_std` core.
//!
//! A [`FusedDesign`](crate::design::FusedDesign) (feature `design`) precomputes everything that does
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
//! The run-time estimator is one type for every sensor and triad count ([`FusedEstimator`],
//! counts as types, [`Count`](super::Count)): [`FixedFusedEstimator`] (no heap) and, with
//! `std`, [`DynFusedEstimator`] (any count, on the heap) run the same kernel, so they give the
//! same bits. It implements [`FusedSolver`] (the stateless per-sample solve) and [`Process`]
//! (a caller-owned [`FusedState`] remembers the last estimate for the warm start and the
//! sign).

mod estimator;
mod kernel;

#[cfg(feature = "std")]
pub use estimator::DynFusedEstimator;
pub use estimator::{FixedFusedEstimator, FusedEstimator};
#[cfg(feature = "design")]
pub(crate) use kernel::FusedCore;

use crate::process::Finite;
use nalgebra::{Matrix3, RealField, Vector3};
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
    /// `|ω̂|` from zero (module docs of [`FusedDesign`](crate::design::FusedDesign)).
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
    /// Body rate ω, rad/s. Body frame.
    pub omega: Vector3<T>,
    /// Angular acceleration ω̇, rad/s². Body frame.
    pub angular_acceleration: Vector3<T>,
    /// Specific force at the reference point f, m/s². Body frame.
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

/// A fused estimator: one sample's readings and gyro readings (and, optionally, the previous
/// estimate of ω) to θ = (ω, ω̇, f). Implemented by [`FusedEstimator`] of every count; the
/// compensator's [`FusedSource`](crate::tangential::FusedSource) takes any.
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

/// One sample for the [`Process`](crate::process::Process) of a fused estimator: the array readings (m/s²) and one
/// reading per gyro triad (rad/s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FusedInput<'a, T: RealField + Copy> {
    /// A_1 … A_N, m/s².
    pub readings: &'a [T],
    /// One rate per gyro triad, rad/s (empty for a gyro-free design). Body frame.
    pub gyro: &'a [Vector3<T>],
}

impl<T: RealField + Copy> Finite for FusedInput<'_, T> {
    fn is_finite(&self) -> bool {
        self.readings.iter().all(|a| a.is_finite()) && self.gyro.iter().all(Finite::is_finite)
    }
}

/// The caller-owned state of a fused estimator run as a [`Process`](crate::process::Process): the last observable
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
    /// A state whose previous estimate is `previous` (e.g. to resume a stream). Body frame.
    pub fn with_previous(previous: Vector3<T>) -> Self {
        Self {
            previous: Some(previous),
        }
    }

    /// The last observable estimate of ω, rad/s. Body frame.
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
