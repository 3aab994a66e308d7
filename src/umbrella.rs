//! The one error every fallible public function's error converts into, [`Error`].

#[cfg(feature = "design")]
use crate::calibration::CalibrationError;
#[cfg(feature = "design")]
use crate::error::SolveError;
use crate::error::{CorrectionError, LayoutError, ParameterError, ShapeError};
#[cfg(feature = "design")]
use crate::placement::PlacementError;
#[cfg(feature = "sim")]
use crate::sim::SimError;
use crate::solve::{EstimatorError, ImageError};

/// Any error of the crate: each module's error converts into it with `?`, so code that calls
/// several modules returns `Result<_, leverarm::Error>` (`examples/firmware_loop.rs`). Match
/// on the variant for the module's own error and its fields; the message is the module
/// error's. New variants may come with new modules.
///
/// ```
/// use leverarm::nalgebra::Vector3;
/// use leverarm::stream::Stream;
/// use leverarm::tangential::ArraySolved;
///
/// fn boot(image: &[u8]) -> Result<(), leverarm::Error> {
///     let stream = Stream::new(Vector3::new(1.0f32, 0.0, 0.0), 100.0)?; // a ParameterError
///     let estimator = leverarm::solve::FixedEstimator::<f32, 6>::from_image(image)?; // an ImageError
///     let _ = (stream, ArraySolved::new(estimator));
///     Ok(())
/// }
/// let e = boot(b"LVAE").unwrap_err();
/// assert!(matches!(e, leverarm::Error::Image(_)));
/// assert_eq!(e.to_string(), "estimator image: expected 12 bytes, got 4 (truncated or padded)");
/// ```
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A value outside its domain ([`ParameterError`]).
    #[error(transparent)]
    Parameter(#[from] ParameterError),
    /// A slice or count that does not fit ([`ShapeError`]).
    #[error(transparent)]
    Shape(#[from] ShapeError),
    /// An invalid accelerometer layout ([`LayoutError`]).
    #[error(transparent)]
    Layout(#[from] LayoutError),
    /// A preset name that names none ([`crate::array::UnknownPreset`], feature `std`).
    #[cfg(feature = "std")]
    #[error(transparent)]
    UnknownPreset(#[from] crate::array::UnknownPreset),
    /// Gains that cannot make an estimator ([`EstimatorError`]).
    #[error(transparent)]
    Estimator(#[from] EstimatorError),
    /// A firmware image that does not load ([`ImageError`]).
    #[error(transparent)]
    Image(#[from] ImageError),
    /// A calibration correction that cannot be built ([`CorrectionError`]).
    #[error(transparent)]
    Correction(#[from] CorrectionError),
    /// A log that cannot calibrate its array, or a calibration that fails
    /// ([`CalibrationError`], feature `design`).
    #[cfg(feature = "design")]
    #[error(transparent)]
    Calibration(#[from] CalibrationError),
    /// An estimator that cannot be designed, a budget input out of range ([`SolveError`],
    /// feature `design`).
    #[cfg(feature = "design")]
    #[error(transparent)]
    Solve(#[from] SolveError),
    /// A placement problem or search that fails ([`PlacementError`], feature `design`).
    #[cfg(feature = "design")]
    #[error(transparent)]
    Placement(#[from] PlacementError),
    /// A simulation that cannot be set up ([`SimError`], feature `sim`).
    #[cfg(feature = "sim")]
    #[error(transparent)]
    Sim(#[from] SimError),
}
