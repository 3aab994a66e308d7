//! The nominal array a calibration starts from: where the drawing puts each accelerometer
//! and which way it points, and how each gyro chip is mounted.

use super::error::CalibrationError;
use super::params::Params;
use nalgebra::{Matrix3, Unit, Vector3};

/// One accelerometer as drawn: position (m, body frame), unit sensing axis, and the
/// magnitude its readings clip at (m/s²), if known.
#[derive(Debug, Clone, PartialEq)]
pub struct NominalAccelerometer {
    /// Position (m, body frame).
    pub position: Vector3<f64>,
    /// Unit sensing axis (body frame).
    pub axis: Unit<Vector3<f64>>,
    /// Magnitude at which readings clip (m/s²); `None` for no known range.
    pub range: Option<f64>,
}

/// One gyro triad as mounted: its chip's axes in the body frame (rows), and the rate its
/// readings clip at (rad/s), if known. Its nominal reading is `axes · ω` (unit gain, zero
/// bias).
#[derive(Debug, Clone, PartialEq)]
pub struct NominalGyro {
    /// Rows: the chip's x, y and z axes in the body frame (a rotation).
    pub axes: Matrix3<f64>,
    /// Rate at which readings clip (rad/s, per channel); `None` for no known range.
    pub range: Option<f64>,
}

/// The nominal array: accelerometers `a1..aN` and gyro triads `g1..gM`, in the order of
/// the log's columns.
#[derive(Debug, Clone, PartialEq)]
pub struct NominalArray {
    /// The accelerometers.
    pub accelerometers: Vec<NominalAccelerometer>,
    /// The gyro triads (may be empty).
    pub gyros: Vec<NominalGyro>,
}

/// Finite and above zero.
fn positive(x: f64) -> bool {
    x.is_finite() && x > 0.0
}

impl NominalArray {
    /// Check what the calibration relies on: at least one accelerometer and one gyro
    /// triad, finite positive ranges, gyro axes that are a rotation (to 1e-6).
    pub(crate) fn check(&self) -> Result<(), CalibrationError> {
        if self.accelerometers.is_empty() {
            return Err(CalibrationError::Nominal("no accelerometers".into()));
        }
        if self.gyros.is_empty() {
            return Err(CalibrationError::NoGyro);
        }
        for (i, a) in self.accelerometers.iter().enumerate() {
            if a.position.iter().any(|x| !x.is_finite()) {
                return Err(CalibrationError::Nominal(format!(
                    "a{}: position is not finite",
                    i + 1
                )));
            }
            if let Some(r) = a.range.filter(|r| !positive(*r)) {
                return Err(CalibrationError::Nominal(format!(
                    "a{}: range must be finite and positive, got {r}",
                    i + 1
                )));
            }
        }
        for (j, g) in self.gyros.iter().enumerate() {
            let err = (g.axes * g.axes.transpose() - Matrix3::identity()).amax();
            let rotation = err <= 1e-6 && g.axes.determinant() > 0.0;
            if !rotation {
                return Err(CalibrationError::Nominal(format!(
                    "g{}: axes must be a rotation (orthonormal rows, determinant +1)",
                    j + 1
                )));
            }
            if let Some(r) = g.range.filter(|r| !positive(*r)) {
                return Err(CalibrationError::Nominal(format!(
                    "g{}: range must be finite and positive, got {r}",
                    j + 1
                )));
            }
        }
        Ok(())
    }

    /// The parameters of the nominal array: gains the unit axes, biases zero, gyro gains
    /// the chips' axes.
    pub(crate) fn params(&self) -> Params {
        Params {
            k: self
                .accelerometers
                .iter()
                .map(|a| a.axis.into_inner())
                .collect(),
            b: vec![0.0; self.accelerometers.len()],
            r: self.accelerometers.iter().map(|a| a.position).collect(),
            g: self.gyros.iter().map(|g| g.axes).collect(),
            c: vec![Vector3::zeros(); self.gyros.len()],
        }
    }
}
