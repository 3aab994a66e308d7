//! The layout a calibration starts from, checked for what the calibration needs, and
//! its parameters.

use super::error::CalibrationError;
use super::params::Params;
use crate::array::Layout;

/// Check what the calibration relies on beyond a valid layout: at least one gyro triad.
pub(crate) fn check(layout: &Layout) -> Result<(), CalibrationError> {
    if layout.gyros().is_empty() {
        return Err(CalibrationError::NoGyro);
    }
    Ok(())
}

/// The parameters a layout states: gain vectors `scale · axis`, biases, positions, gyro
/// gains and biases (a nominal layout: unit scales, zero biases, the chips' axes as gains).
pub(crate) fn params(layout: &Layout) -> Params {
    let s = layout.sensors();
    Params {
        k: s.iter()
            .map(|a| a.axis().into_inner() * a.scale())
            .collect(),
        b: s.iter().map(|a| a.bias()).collect(),
        r: s.iter().map(|a| *a.position()).collect(),
        g: layout.gyros().iter().map(|g| *g.gain()).collect(),
        c: layout.gyros().iter().map(|g| *g.bias()).collect(),
    }
}
