//! The simulator's error type and the parameter checks behind it.

use crate::error::LayoutError;
use core::fmt;
use nalgebra::Vector3;

/// What a parameter must be.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Requirement {
    /// Finite (not NaN, not infinite).
    Finite,
    /// Finite and `≥ 0`.
    NonNegative,
    /// Finite and `> 0`.
    Positive,
}

impl fmt::Display for Requirement {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Requirement::Finite => "finite",
            Requirement::NonNegative => "finite and non-negative",
            Requirement::Positive => "finite and positive",
        })
    }
}

/// A simulation could not be set up.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// A scalar parameter is out of range; `name` is the field at fault (e.g. `rate_hz`,
    /// `accel.bias_std`).
    #[error("{name} must be {requirement}, got {value}")]
    InvalidParameter {
        /// The parameter's name.
        name: &'static str,
        /// What it must be.
        requirement: Requirement,
        /// The value given.
        value: f64,
    },
    /// A component of a vector parameter is not finite.
    #[error("{name}[{component}] must be finite, got {value}")]
    NonFiniteComponent {
        /// The parameter's name (e.g. `gyro.constant_error`).
        name: &'static str,
        /// 0-based component (x = 0, y = 1, z = 2).
        component: usize,
        /// The value given.
        value: f64,
    },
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
}

pub(crate) fn check(
    name: &'static str,
    value: f64,
    requirement: Requirement,
) -> Result<f64, SimError> {
    let ok = value.is_finite()
        && match requirement {
            Requirement::Finite => true,
            Requirement::NonNegative => value >= 0.0,
            Requirement::Positive => value > 0.0,
        };
    if ok {
        Ok(value)
    } else {
        Err(SimError::InvalidParameter {
            name,
            requirement,
            value,
        })
    }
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
    for (component, &value) in v.iter().enumerate() {
        if !value.is_finite() {
            return Err(SimError::NonFiniteComponent {
                name,
                component,
                value,
            });
        }
    }
    Ok(*v)
}
