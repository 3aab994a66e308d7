//! Angular acceleration from accelerometers: the [`AngularAccelSolver`] trait, the general
//! weighted-least-squares design ([`Design`], faer, design time) and its run-time
//! [`Estimator`], the paper's closed forms (eq. 24, 26) and the gyro-differentiation baseline
//! (eq. 9).
//!
//! ```
//! use leverarm::array::config1;
//! use leverarm::solve::{AccelNoise, Design};
//! use nalgebra::Vector3;
//!
//! let layout = config1(0.05)?;
//! let design = Design::gyro_free(&layout, &AccelNoise::Default(1e-3))?;
//! let est = design.estimator();
//! // noise-free readings of a body spinning at 1 rad/s and accelerating at 2 rad/s² about x
//! let readings = leverarm::model::readings(
//!     &layout,
//!     &Vector3::new(0.0, 0.0, 9.8),
//!     &Vector3::new(1.0, 0.0, 0.0),
//!     &Vector3::new(2.0, 0.0, 0.0),
//! );
//! let wdot = est.angular_acceleration(&readings, &Vector3::zeros());
//! assert!((wdot - Vector3::new(2.0, 0.0, 0.0)).norm() < 1e-9);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod closed_form;
mod design;
mod differentiate;
mod estimator;
mod noise;

pub use closed_form::{Config1ClosedForm, Config2ClosedForm};
pub use design::{Design, DesignOptions, Observability};
pub use differentiate::{DifferentiatorState, GyroDifferentiator};
pub use estimator::{Estimate, Estimator};
pub use noise::AccelNoise;

use crate::error::Mode;
use nalgebra::{RealField, Vector3};

/// Something that turns one sample of accelerometer readings (and, if it needs it, the gyro
/// rate) into ω̇. Implemented by the general [`Estimator`] and the closed forms
/// [`Config1ClosedForm`] (eq. 24) and [`Config2ClosedForm`] (eq. 26).
///
/// `solve` is infallible and allocation-free; its only precondition is
/// `readings.len() == self.sensors()` (it panics otherwise, like an out-of-bounds index).
pub trait AngularAccelSolver<T: RealField + Copy> {
    /// Number of readings per sample.
    fn sensors(&self) -> usize;
    /// Whether the gyro rate is used ([`Mode::GyroAided`]) or ignored ([`Mode::GyroFree`]).
    fn mode(&self) -> Mode;
    /// ω̇ (rad/s²) from readings A_1…A_N (m/s²) and the gyro rate (rad/s).
    fn solve(&self, readings: &[T], omega: &Vector3<T>) -> Vector3<T>;
}
#[cfg(test)]
mod tests;
