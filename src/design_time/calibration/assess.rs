//! How well a layout (nominal or calibrated) explains a log it was not fitted to: the
//! residuals at rest and in motion, the noise at rest and the tilt closure, with every
//! per-sample nuisance fitted and no calibration parameter moved (`docs/calibration.md` §8).

use super::calibrate::{CalibrationOptions, problem};
use super::closure::{closure_angles, transitions};
use super::error::CalibrationError;
use super::log::CalibrationLog;
use super::nominal;
use super::problem::solve_all;
use super::report::SampleCounts;
use super::residuals::{motion_sigma, moving_rms, rest_rms};
use super::rest::RestSummary;
use crate::array::Layout;

/// What a layout leaves unexplained in a log: the figures of a [`CalibrationReport`]
/// (`rest_after`, `motion_after`, the closure `after`) for a layout held fixed, so that a
/// calibration found on one log can be judged on another (cross-validation).
///
/// [`CalibrationReport`]: super::CalibrationReport
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
#[non_exhaustive]
pub struct Assessment {
    /// Where the log was found at rest.
    pub rest: RestSummary,
    /// How many samples went where.
    pub samples: SampleCounts,
    /// Residual RMS of each accelerometer at rest (m/s²), the force of each pose fitted.
    pub rest_rms: Vec<f64>,
    /// Residual RMS of each accelerometer in motion (m/s²), ω̇ and f fitted per sample with ω
    /// from the gyros where they are in range.
    pub motion_rms: Vec<f64>,
    /// White-noise σ of each accelerometer at rest in this log (m/s²): the floor a residual
    /// at rest can reach.
    pub accel_noise_at_rest: Vec<f64>,
    /// Noise σ of each accelerometer in motion (m/s²): the RMS the residual in motion would
    /// have if the model were complete, corrected for the fitted nuisances.
    pub accel_noise_in_motion: Vec<f64>,
    /// Tilt closure of each transition between poses at rest (rad): the gyros' rotation
    /// against the turn of gravity the accelerometers see.
    pub closure: Vec<f64>,
}

/// Judge `layout` on `log`: its residuals at rest and in motion, the log's noise at rest and
/// the tilt closure, with the per-sample nuisances fitted and the layout's parameters as they
/// are (its positions, axes, scales, biases and gyro gains).
///
/// # Errors
/// As [`calibrate`](super::calibrate) for a log that does not fit the layout, a layout without
/// gyros, a log with no interval at rest, or a bad option.
pub fn assess(
    layout: &Layout,
    log: &CalibrationLog,
    options: &CalibrationOptions,
) -> Result<Assessment, CalibrationError> {
    options.validate()?;
    nominal::check(layout)?;
    let p = nominal::params(layout);
    let (mut pr, rest) = problem(layout, log, options)?;
    // the moving samples weighted by the noise they show, as the calibration weights them
    let x = solve_all(&p, &pr, None);
    pr.sigma_motion = motion_sigma(&p, &pr, &x);
    let x = solve_all(&p, &pr, Some(&x));
    let trs = transitions(&pr, &rest, options.max_transition);
    Ok(Assessment {
        samples: SampleCounts {
            total: log.len(),
            at_rest: pr.windows.iter().map(|w| w.count()).sum(),
            windows: pr.windows.len(),
            moving: x.moving.iter().filter(|m| m.is_some()).count(),
            moving_dropped: x.moving.iter().filter(|m| m.is_none()).count(),
            clipped: super::calibrate::count_clipped(&pr),
        },
        rest,
        rest_rms: rest_rms(&p, &pr, &x),
        motion_rms: moving_rms(&p, &pr, &x),
        accel_noise_at_rest: pr.sigma_rest[..pr.accels()].to_vec(),
        closure: closure_angles(&p, &pr, &x, &trs),
        accel_noise_in_motion: pr.sigma_motion[..pr.accels()].to_vec(),
    })
}
