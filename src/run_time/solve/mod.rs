//! Angular acceleration from accelerometers at run time: the [`AngularAccelSolver`] trait and
//! the solvers behind it — the designed linear [`Estimator`], one type for every sensor count
//! ([`Count`]: [`FixedEstimator`] for firmware, no heap; [`DynEstimator`] on the heap), the
//! paper's closed forms (eq. 24, 26) — and the fused maximum-likelihood [`FusedEstimator`] of
//! ω, ω̇ and f from the array and the gyro (`docs/fused.md`), a [`FusedSolver`].
//!
//! The estimators are made at design time ([`crate::design::Design`],
//! [`crate::design::FusedDesign`], feature `design`), which factors the layout once and hands
//! out plain gains; applying them is small fixed-size algebra that allocates nothing and cannot
//! fail, in `f64` or `f32`, with or without `std`.
//!
//! The fused estimator keeps its own types rather than a third [`Mode`]: every type that
//! carries a `Mode` (the designs, [`Estimator`], the observability, the budgets) is a linear
//! estimator, for which a fused mode would be a state to reject everywhere. Through
//! [`AngularAccelSolver`] it reports [`Mode::GyroAided`] when it reads the gyro and
//! [`Mode::GyroFree`] when it has none, which is what that trait's mode says.
//!
//! ```
//! # #[cfg(feature = "design")] {
//! use leverarm::array::config1;
//! use leverarm::design::{AccelNoise, Design};
//! use leverarm::solve::{AngularAccelSolver, FixedEstimator};
//! use nalgebra::Vector3;
//!
//! let layout = config1(0.05)?;
//! let design = Design::gyro_free(&layout, &AccelNoise::Uniform(1e-3))?;
//! // noise-free readings of a body spinning at 1 rad/s and accelerating at 2 rad/s² about x
//! let readings = leverarm::model::readings(
//!     &layout,
//!     &Vector3::new(0.0, 0.0, 9.8),
//!     &Vector3::new(1.0, 0.0, 0.0),
//!     &Vector3::new(2.0, 0.0, 0.0),
//! );
//! let wdot = design.estimator().angular_acceleration(&readings, &Vector3::zeros());
//! assert!((wdot - Vector3::new(2.0, 0.0, 0.0)).norm() < 1e-9);
//! // the same gains in a fixed-size form for firmware: no heap, the same numbers
//! let fixed: FixedEstimator<f32, 6> = design.estimator().cast::<f32>().to_fixed()?;
//! let r32: Vec<f32> = readings.iter().map(|&a| a as f32).collect();
//! assert_eq!(fixed.solve(&r32, &Vector3::zeros()), design.estimator().cast::<f32>().solve(&r32, &Vector3::zeros()));
//! # }
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod batch;
mod closed_form;
mod count;
mod estimator;
mod fused;
mod image;
mod kernel;
mod simd;

pub use closed_form::{Config1ClosedForm, Config2ClosedForm};
pub use count::Count;
#[cfg(feature = "std")]
pub use estimator::DynEstimator;
pub use estimator::{Estimator, EstimatorError, FixedEstimator};
#[cfg(feature = "std")]
pub use fused::DynFusedEstimator;
pub use fused::{
    FixedFusedEstimator, FusedEstimate, FusedEstimator, FusedInput, FusedReport, FusedSolver,
    FusedState, GyroModel, SignSource,
};
#[cfg(feature = "design")]
pub(crate) use fused::{FusedCore, PROJECTOR_ROWS};
pub use image::{IMAGE_MAGIC, IMAGE_VERSION, ImageError, ImageScalar, ScalarType};
pub use simd::BatchSimd;
#[cfg(feature = "std")]
pub use simd::{batch_simd, set_batch_simd};

use core::fmt;
use nalgebra::{RealField, Vector3};

/// Which solution an estimator computes (`docs/model.md`, "Two ways to solve it").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
#[non_exhaustive]
pub enum Mode {
    /// Accelerometers only: the specific force and the centripetal terms are nuisance
    /// parameters projected out; only ω̇ is estimated.
    GyroFree,
    /// The gyro's ω removes the centripetal terms; `[f; ω̇]` is estimated by weighted least
    /// squares.
    GyroAided,
}

impl fmt::Display for Mode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.pad(match self {
            Mode::GyroFree => "gyro-free",
            Mode::GyroAided => "gyro-aided",
        })
    }
}

/// The estimate of one sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate<T> {
    /// ω̇, rad/s². Body frame.
    pub angular_acceleration: Vector3<T>,
    /// Specific force at the reference point (m/s²); `Some` gyro-aided, `None` gyro-free
    /// (there f is a nuisance parameter that in general cannot be separated from the
    /// centripetal terms). Body frame.
    pub force: Option<Vector3<T>>,
}

/// Something that turns one sample of accelerometer readings (and, if it needs it, the gyro
/// rate) into ω̇: the designed estimators ([`FixedEstimator`], and [`Estimator`] with `std`)
/// and the closed forms [`Config1ClosedForm`] (eq. 24) and [`Config2ClosedForm`] (eq. 26).
/// Any of them drives the compensator's array source
/// ([`ArraySolved`](crate::tangential::ArraySolved)).
///
/// `solve` is infallible and allocation-free; its only precondition is
/// `readings.len() == self.sensors()` (it panics otherwise, like an out-of-bounds index; the
/// compensator checks it once when it is built).
pub trait AngularAccelSolver {
    /// The scalar type (`f32` or `f64`).
    type Scalar: RealField + Copy;
    /// Number of readings per sample, at least one.
    fn sensors(&self) -> usize;
    /// Whether the gyro rate is used ([`Mode::GyroAided`]) or ignored ([`Mode::GyroFree`]).
    fn mode(&self) -> Mode;
    /// ω̇ (rad/s²) from readings A_1…A_N (m/s²) and the gyro rate (rad/s).
    fn solve(
        &self,
        readings: &[Self::Scalar],
        omega: &Vector3<Self::Scalar>,
    ) -> Vector3<Self::Scalar>;
}

#[cfg(all(test, feature = "design"))]
mod tests;
