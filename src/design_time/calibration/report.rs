//! What a calibration found: every parameter with its Cramér–Rao σ, the residuals before
//! and after, the gauges and held directions, and what the data leave poorly determined.

use super::rest::RestSummary;
use crate::array::Layout;
use nalgebra::Vector3;

/// Root-mean-square residual of each accelerometer (m/s²), with the nominal parameters and
/// with the calibrated ones, at rest and in motion (`NaN` where a sensor had no reading).
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
#[non_exhaustive]
pub struct Residuals {
    /// At rest, nominal.
    pub rest_before: Vec<f64>,
    /// At rest, calibrated.
    pub rest_after: Vec<f64>,
    /// In motion, nominal.
    pub motion_before: Vec<f64>,
    /// In motion, calibrated.
    pub motion_after: Vec<f64>,
}

/// How one gauge of the model was fixed.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
#[non_exhaustive]
pub struct Gauge {
    /// Which freedom: `"translation"`, `"rotation"` or `"scale"`.
    pub freedom: &'static str,
    /// What fixes it, in words.
    pub fixed_by: String,
}

/// A direction of the parameters the data determine worse than its tolerance, held at its
/// nominal value.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
#[non_exhaustive]
pub struct HeldDirection {
    /// Its Cramér–Rao σ in tolerance units (above 1, or it would not be held).
    pub sigma: f64,
    /// What it moves, in words.
    pub description: String,
    /// What would determine it, in words.
    pub remedy: String,
    /// Whether a motion the log lacks would determine it (otherwise no motion does: the
    /// layout itself hides it).
    pub motion_would_fix: bool,
}

/// A kind of parameter the data leave poorly determined, and what would help.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
#[non_exhaustive]
pub struct Finding {
    /// The kind, e.g. `"positions along z"`.
    pub what: String,
    /// Its largest σ (in the kind's unit: m, rad, 1, m/s², rad/s).
    pub worst_sigma: f64,
    /// The sensor with that σ (`a7`, `g2`).
    pub worst_sensor: String,
    /// The largest σ over its tolerance.
    pub relative: f64,
    /// What would determine it better, in words (empty when nothing tried helps).
    pub remedy: String,
}

/// Tilt closure between consecutive poses at rest (rad), nominal and calibrated, and the
/// gyro scale it fixed.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
#[non_exhaustive]
pub struct Closure {
    /// Closure angle of each transition with the nominal parameters (rad).
    pub before: Vec<f64>,
    /// Closure angle of each transition calibrated (rad).
    pub after: Vec<f64>,
    /// The factor the closure applied to the gyro gains (1 when it fixed nothing).
    pub gyro_scale: f64,
    /// Its standard error.
    pub gyro_scale_std: f64,
}

/// How many samples went where.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
#[non_exhaustive]
pub struct SampleCounts {
    /// Samples in the log.
    pub total: usize,
    /// Samples in windows at rest.
    pub at_rest: usize,
    /// Windows at rest (one gravity vector each).
    pub windows: usize,
    /// Moving samples used.
    pub moving: usize,
    /// Moving samples left out (their nuisance could not be determined).
    pub moving_dropped: usize,
    /// Readings left out as clipped (at or beyond their sensor's range).
    pub clipped: usize,
}

/// The noise of every channel, at rest (white) and in motion (what the model leaves).
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
#[non_exhaustive]
pub struct Noise {
    /// Each accelerometer at rest (m/s²).
    pub accel_at_rest: Vec<f64>,
    /// Each accelerometer in motion (m/s²).
    pub accel_in_motion: Vec<f64>,
    /// Each gyro channel at rest (rad/s), three per triad.
    pub gyro_at_rest: Vec<Vector3<f64>>,
    /// Each gyro channel in motion (rad/s).
    pub gyro_in_motion: Vec<Vector3<f64>>,
}

/// Everything a calibration reports besides the parameters.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
#[non_exhaustive]
pub struct CalibrationReport {
    /// The intervals at rest and how they were found.
    pub rest: RestSummary,
    /// Where the samples went.
    pub samples: SampleCounts,
    /// Residuals per accelerometer, before and after.
    pub residuals: Residuals,
    /// Noise per channel.
    pub noise: Noise,
    /// Tilt closure between poses.
    pub closure: Closure,
    /// How each gauge was fixed.
    pub gauges: Vec<Gauge>,
    /// Directions of the information's numerical null space (tolerance units, below 1e-9
    /// of its largest eigenvalue), and the smallest cosine of the principal angles between
    /// them and the analytic gauges.
    pub null_space: (usize, f64),
    /// Directions held at their nominal values.
    pub held: Vec<HeldDirection>,
    /// What the data leave poorly determined.
    pub findings: Vec<Finding>,
    /// Levenberg–Marquardt iterations.
    pub iterations: usize,
    /// Whether the iteration converged.
    pub converged: bool,
}

/// A calibrated array and its report.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Calibration {
    /// The calibrated layout, in the order of the nominal one: every accelerometer with its
    /// position, axis, scale, bias, noise at rest and their σ; every gyro triad with its
    /// gain, bias, noise at rest and their σ.
    pub layout: Layout,
    /// What the calibration found.
    pub report: CalibrationReport,
}
