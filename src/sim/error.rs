//! The simulator's error type and the parameter checks behind it.

use crate::error::{LayoutError, ParameterError, Requirement};
use nalgebra::Vector3;

/// A simulation could not be set up.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// A parameter is out of range; the field names it (e.g. `rate_hz`, `accel.bias_std`,
    /// `gyro.constant_error`, with the first offending component of a vector).
    #[error(transparent)]
    Parameter(#[from] ParameterError),
    /// `duration_s × rate_hz` asks for more samples than [`crate::sim::Sampling::MAX_SAMPLES`].
    #[error("duration_s × rate_hz = {requested:e} samples exceeds the limit of {limit} samples")]
    TooManySamples {
        /// The number of samples asked for.
        requested: f64,
        /// The limit.
        limit: u64,
    },
    /// A whole-run record does not fit in memory (use the streaming sampler instead).
    #[error("cannot allocate a record of {samples} samples (use the streaming sampler)")]
    Allocation {
        /// Samples in the run.
        samples: usize,
    },
    /// The accelerometer array is invalid.
    #[error(transparent)]
    Layout(#[from] LayoutError),
    /// A simulated calibration log is invalid (feature `design`).
    #[cfg(feature = "design")]
    #[error(transparent)]
    Calibration(#[from] crate::calibration::CalibrationError),
}

pub(crate) fn check(
    name: &'static str,
    value: f64,
    requirement: Requirement,
) -> Result<f64, SimError> {
    Ok(requirement.check(name, value)?)
}

pub(crate) fn check_finite(name: &'static str, value: f64) -> Result<f64, SimError> {
    check(name, value, Requirement::Finite)
}

pub(crate) fn check_non_negative(name: &'static str, value: f64) -> Result<f64, SimError> {
    check(name, value, Requirement::NonNegative)
}

pub(crate) fn check_positive(name: &'static str, value: f64) -> Result<f64, SimError> {
    check(name, value, Requirement::Positive)
}

pub(crate) fn check_vector(name: &'static str, v: &Vector3<f64>) -> Result<Vector3<f64>, SimError> {
    Requirement::Finite.check_all(name, v.iter().copied())?;
    Ok(*v)
}
