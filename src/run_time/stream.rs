//! The stream a compensator runs on: the triad's lever arm, the sample rate and the physical
//! bounds of an admissible sample, validated once and owned by the
//! [`LeverArmCompensator`](crate::compensate::LeverArmCompensator).
//!
//! Strategies and sources never take a lever arm or a rate of their own: the compensator
//! builds them from its [`Stream`] ([`crate::centripetal::BuildCentripetal`],
//! [`crate::tangential::BuildTangential`]), so they cannot disagree with it.

use crate::error::{ParameterError, Requirement};
use nalgebra::{RealField, Vector3};

/// The largest lever-arm component accepted, m: beyond a kilometre a rigid-body lever arm is
/// not a model of anything, and inside it no arithmetic of the run time overflows in `f32`.
pub const MAX_LEVER_ARM: f64 = 1e3;

/// The sample rates accepted, Hz: from one sample in 1000 s to 10 MHz.
pub const SAMPLE_RATE_RANGE: Requirement = Requirement::Within {
    min: 1e-3,
    max: 1e7,
};

/// The largest `max_rate` a stream accepts, rad/s.
pub const MAX_RATE_BOUND: f64 = 1e6;

/// The largest `max_specific_force` a stream accepts, m/s².
pub const MAX_FORCE_BOUND: f64 = 1e12;

/// What an admissible sample is (see [`crate::process`]): every gyro component within
/// `±max_rate` (rad/s) and every accelerometer reading within `±max_specific_force` (m/s²).
/// A sample outside, or with a NaN or infinite component, is dropped as a whole.
///
/// The defaults, 10⁴ rad/s (573 000 °/s) and 10⁶ m/s² (about 100 000 g), are far beyond any
/// inertial sensor, so they reject only corrupt data; tighten them to a sensor's range to
/// drop samples a saturated or glitching sensor produced.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[non_exhaustive]
pub struct SampleBounds {
    /// Largest admissible gyro component magnitude, rad/s.
    pub max_rate: f64,
    /// Largest admissible accelerometer reading magnitude, m/s².
    pub max_specific_force: f64,
}

impl SampleBounds {
    /// The default `max_rate`, rad/s.
    pub const DEFAULT_MAX_RATE: f64 = 1e4;
    /// The default `max_specific_force`, m/s².
    pub const DEFAULT_MAX_SPECIFIC_FORCE: f64 = 1e6;

    /// Bounds of `max_rate` (rad/s) and `max_specific_force` (m/s²).
    ///
    /// # Errors
    /// A [`ParameterError`] naming `max_rate` (positive, at most [`MAX_RATE_BOUND`]) or
    /// `max_specific_force` (positive, at most [`MAX_FORCE_BOUND`]).
    pub fn new(max_rate: f64, max_specific_force: f64) -> Result<Self, ParameterError> {
        Requirement::Positive.check("max_rate", max_rate)?;
        Requirement::MagnitudeAtMost(MAX_RATE_BOUND).check("max_rate", max_rate)?;
        Requirement::Positive.check("max_specific_force", max_specific_force)?;
        Requirement::MagnitudeAtMost(MAX_FORCE_BOUND)
            .check("max_specific_force", max_specific_force)?;
        Ok(Self {
            max_rate,
            max_specific_force,
        })
    }

    /// Whether every component of the gyro rate is within `±max_rate`. Body frame.
    #[inline]
    pub fn admits_rate<T: RealField + Copy>(&self, omega: &Vector3<T>) -> bool {
        let b: T = nalgebra::convert(self.max_rate);
        omega.iter().all(|w| w.abs() <= b)
    }

    /// Whether every reading is within `±max_specific_force` (NaN fails).
    #[inline]
    pub fn admits_force<T: RealField + Copy>(&self, readings: &[T]) -> bool {
        let b: T = nalgebra::convert(self.max_specific_force);
        readings.iter().all(|a| a.abs() <= b)
    }
}

impl Default for SampleBounds {
    fn default() -> Self {
        Self {
            max_rate: Self::DEFAULT_MAX_RATE,
            max_specific_force: Self::DEFAULT_MAX_SPECIFIC_FORCE,
        }
    }
}

/// The stream: lever arm `r` of the triad from the reference point (m, body frame), sample
/// rate (Hz) and [`SampleBounds`]. Validated once by [`Stream::new`].
///
/// ```
/// use leverarm::stream::Stream;
/// use nalgebra::Vector3;
/// let s = Stream::new(Vector3::new(1.0, 0.0, 0.0), 100.0)?;
/// assert_eq!(s.sample_interval(), 0.01);
/// assert!(Stream::new(Vector3::new(1e200, 0.0, 0.0), 100.0).is_err());
/// # Ok::<(), leverarm::error::ParameterError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stream<T: RealField + Copy> {
    lever_arm: Vector3<T>,
    sample_rate: f64,
    bounds: SampleBounds,
}

impl<T: RealField + Copy> Stream<T> {
    /// A stream for the triad at `lever_arm` (m) sampled at `sample_rate` (Hz), with the
    /// default [`SampleBounds`]. Body frame.
    ///
    /// # Errors
    /// A [`ParameterError`] naming `lever_arm` (every component finite and at most
    /// [`MAX_LEVER_ARM`] in magnitude) or `sample_rate` ([`SAMPLE_RATE_RANGE`]).
    pub fn new(lever_arm: Vector3<T>, sample_rate: f64) -> Result<Self, ParameterError> {
        Requirement::MagnitudeAtMost(MAX_LEVER_ARM)
            .check_all("lever_arm", lever_arm.iter().map(|c| to_f64(*c)))?;
        SAMPLE_RATE_RANGE.check("sample_rate", sample_rate)?;
        Ok(Self {
            lever_arm,
            sample_rate,
            bounds: SampleBounds::default(),
        })
    }

    /// The same stream with other [`SampleBounds`].
    pub fn with_bounds(mut self, bounds: SampleBounds) -> Self {
        self.bounds = bounds;
        self
    }

    /// The lever arm `r`, m. Body frame.
    pub fn lever_arm(&self) -> &Vector3<T> {
        &self.lever_arm
    }
    /// The sample rate, Hz.
    pub fn sample_rate(&self) -> f64 {
        self.sample_rate
    }
    /// The sample interval `1 / sample_rate`, s.
    pub fn sample_interval(&self) -> f64 {
        1.0 / self.sample_rate
    }
    /// What an admissible sample is.
    pub fn bounds(&self) -> &SampleBounds {
        &self.bounds
    }
}

/// `T` → `f64` (exact for `f32` and `f64`).
pub(crate) fn to_f64<T: RealField + Copy>(x: T) -> f64 {
    x.to_subset().unwrap_or(f64::NAN)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn validation_names_the_field() {
        let e = Stream::new(Vector3::new(0.0, f64::NAN, 0.0), 100.0).unwrap_err();
        assert_eq!(e.field, "lever_arm");
        let e = Stream::new(Vector3::new(2e3f32, 0.0, 0.0), 100.0).unwrap_err();
        assert_eq!(e.field, "lever_arm");
        assert_eq!(e.value, 2e3);
        for bad in [0.0, -1.0, 1e-308, f64::INFINITY, 1e8] {
            let e = Stream::new(Vector3::<f64>::x(), bad).unwrap_err();
            assert_eq!(e.field, "sample_rate", "{bad}");
            assert!(e.to_string().contains("[0.001, 10000000]"), "{e}");
        }
        assert_eq!(SampleBounds::new(0.0, 1.0).unwrap_err().field, "max_rate");
        assert_eq!(
            SampleBounds::new(1.0, 1e13).unwrap_err().field,
            "max_specific_force"
        );
    }

    #[test]
    fn bounds_reject_nan_and_out_of_range() {
        let b = SampleBounds::default();
        assert!(b.admits_rate(&Vector3::new(1.0, -2.0, 3.0)));
        assert!(!b.admits_rate(&Vector3::new(1.0, f64::NAN, 3.0)));
        assert!(!b.admits_rate(&Vector3::new(2e4f32, 0.0, 0.0)));
        assert!(b.admits_force(&[9.8, -1e5]));
        assert!(!b.admits_force(&[9.8, f64::INFINITY]));
        assert!(!b.admits_force(&[2e6]));
    }
}
