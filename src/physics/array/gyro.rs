//! A gyro triad of an array: how its chip is mounted, and its calibration.
//!
//! Triad `j` reads, in its chip's own axes, `g = G ω + c` (rad/s) with `ω` the body rate
//! (`docs/calibration.md` §1). Nominally `G` is the chip's mounting, the rotation whose rows
//! are the chip's axes in the body frame, and `c = 0`; a calibration finds the gain and
//! misalignment `G` and the bias `c`.

use crate::error::{ParameterError, Requirement};
use nalgebra::{Matrix3, Rotation3, Vector3};

/// Largest departure of `axes · axesᵀ` from the identity accepted as a rotation.
pub const ROTATION_TOL: f64 = 1e-6;

/// Largest condition number of a gyro gain accepted (its inverse gives the rate).
pub const MAX_GAIN_CONDITION: f64 = 1e6;

/// The Cramér–Rao σ of a calibrated gyro triad's parameters (`docs/calibration.md` §5).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct GyroUncertainty {
    /// σ of each entry of the gain.
    pub gain_std: Matrix3<f64>,
    /// σ of each bias (rad/s).
    pub bias_std: Vector3<f64>,
}

/// One gyro triad: the chip's axes in the body frame, its gain and bias, range, noise.
#[derive(Debug, Clone, PartialEq)]
pub struct GyroTriad {
    axes: Rotation3<f64>,
    gain: Matrix3<f64>,
    bias: Vector3<f64>,
    inverse: Matrix3<f64>,
    range: Option<f64>,
    noise_std: Option<f64>,
    uncertainty: Option<GyroUncertainty>,
}

impl GyroTriad {
    /// A nominal triad whose chip's x, y and z axes are the rows of `axes` (body frame):
    /// gain `axes`, bias zero.
    ///
    /// # Errors
    /// A [`ParameterError`] naming `axes` when they are not finite or not a rotation
    /// (orthonormal rows to [`ROTATION_TOL`], determinant +1).
    pub fn new(axes: Matrix3<f64>) -> Result<Self, ParameterError> {
        Requirement::Finite.check_all("axes", axes.iter().copied())?;
        let departure = (axes * axes.transpose() - Matrix3::identity()).amax();
        Requirement::Within {
            min: 0.0,
            max: ROTATION_TOL,
        }
        .check("axes (orthonormality)", departure)?;
        Requirement::Positive.check("axes (determinant)", axes.determinant())?;
        Ok(Self {
            axes: Rotation3::from_matrix_unchecked(axes),
            gain: axes,
            bias: Vector3::zeros(),
            inverse: axes.transpose(),
            range: None,
            noise_std: None,
            uncertainty: None,
        })
    }

    /// The same triad with a calibrated `gain` (reading = `gain · ω + bias`) and `bias`
    /// (rad/s).
    ///
    /// # Errors
    /// A [`ParameterError`] naming `gain` (not finite, or a condition number above
    /// [`MAX_GAIN_CONDITION`]) or `bias`.
    pub fn with_calibration(
        mut self,
        gain: Matrix3<f64>,
        bias: Vector3<f64>,
    ) -> Result<Self, ParameterError> {
        Requirement::Finite.check_all("gain", gain.iter().copied())?;
        Requirement::Finite.check_all("bias", bias.iter().copied())?;
        let sv = gain.singular_values();
        let condition = if sv.min() > 0.0 {
            sv.max() / sv.min()
        } else {
            f64::INFINITY
        };
        Requirement::Within {
            min: 1.0,
            max: MAX_GAIN_CONDITION,
        }
        .check("gain (condition number)", condition)?;
        let inverse = gain.try_inverse().ok_or(ParameterError::new(
            "gain (condition number)",
            Requirement::Within {
                min: 1.0,
                max: MAX_GAIN_CONDITION,
            },
            f64::INFINITY,
        ))?;
        self.gain = gain;
        self.bias = bias;
        self.inverse = inverse;
        Ok(self)
    }

    /// The same triad clipping at `±range` per channel (rad/s, finite and positive).
    ///
    /// # Errors
    /// A [`ParameterError`] naming `range`.
    pub fn with_range(mut self, range: f64) -> Result<Self, ParameterError> {
        Requirement::Positive.check("range", range)?;
        self.range = Some(range);
        Ok(self)
    }

    /// The same triad with its channels' white-noise std (rad/s, finite and positive).
    ///
    /// # Errors
    /// A [`ParameterError`] naming `noise_std`.
    pub fn with_noise_std(mut self, std: f64) -> Result<Self, ParameterError> {
        Requirement::Positive.check("noise_std", std)?;
        self.noise_std = Some(std);
        Ok(self)
    }

    /// The same triad with the σ of a calibration.
    ///
    /// # Errors
    /// A [`ParameterError`] naming the negative or non-finite field.
    pub fn with_uncertainty(mut self, u: GyroUncertainty) -> Result<Self, ParameterError> {
        Requirement::NonNegative.check_all("gain_std", u.gain_std.iter().copied())?;
        Requirement::NonNegative.check_all("bias_std", u.bias_std.iter().copied())?;
        self.uncertainty = Some(u);
        Ok(self)
    }

    /// The chip's axes in the body frame (rows), its nominal mounting.
    pub fn axes(&self) -> &Rotation3<f64> {
        &self.axes
    }

    /// Gain and misalignment: reading = `gain · ω + bias`.
    pub fn gain(&self) -> &Matrix3<f64> {
        &self.gain
    }

    /// Bias (rad/s).
    pub fn bias(&self) -> &Vector3<f64> {
        &self.bias
    }

    /// The rate per channel its readings clip at (rad/s), if known.
    pub fn range(&self) -> Option<f64> {
        self.range
    }

    /// Its channels' white-noise std (rad/s), if known.
    pub fn noise_std(&self) -> Option<f64> {
        self.noise_std
    }

    /// The σ of its calibration, if it has one.
    pub fn uncertainty(&self) -> Option<&GyroUncertainty> {
        self.uncertainty.as_ref()
    }

    /// The body rate its `reading` (rad/s, chip axes, every channel in range) stands for,
    /// `gain⁻¹ (reading − bias)`.
    pub fn rate(&self, reading: &Vector3<f64>) -> Vector3<f64> {
        self.inverse * (reading - self.bias)
    }

    /// This triad on a body rotated by `rotation` (its axes and gain turn with the body).
    pub fn rotated(&self, rotation: &Rotation3<f64>) -> Self {
        let r = rotation.matrix().transpose();
        Self {
            axes: Rotation3::from_matrix_unchecked(self.axes.matrix() * r),
            gain: self.gain * r,
            inverse: rotation.matrix() * self.inverse,
            uncertainty: None,
            ..self.clone()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bottom() -> Matrix3<f64> {
        Matrix3::new(0.0, -1.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, -1.0)
    }

    #[test]
    fn a_mounting_must_be_a_rotation() {
        assert!(GyroTriad::new(bottom()).is_ok());
        let e = GyroTriad::new(bottom() * 1.01).unwrap_err();
        assert_eq!(e.field, "axes (orthonormality)");
        let mirror = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -1.0));
        assert_eq!(
            GyroTriad::new(mirror).unwrap_err().field,
            "axes (determinant)"
        );
        let e = GyroTriad::new(Matrix3::from_element(f64::NAN)).unwrap_err();
        assert_eq!(e.field, "axes");
    }

    #[test]
    fn the_rate_inverts_the_reading() {
        let g = GyroTriad::new(bottom()).unwrap();
        let w = Vector3::new(0.3, -1.2, 2.0);
        assert_eq!(g.rate(&(bottom() * w)), w);
        let gain = bottom() * Matrix3::new(1.02, 0.01, 0.0, -0.01, 0.99, 0.02, 0.0, 0.0, 1.0);
        let c = Vector3::new(0.01, -0.02, 0.003);
        let g = g.with_calibration(gain, c).unwrap();
        assert!((g.rate(&(gain * w + c)) - w).norm() < 1e-14);
        let e = GyroTriad::new(bottom())
            .unwrap()
            .with_calibration(Matrix3::zeros(), c)
            .unwrap_err();
        assert_eq!(e.field, "gain (condition number)");
    }

    #[test]
    fn turning_the_body_keeps_the_readings() {
        let gain = bottom() * Matrix3::new(1.02, 0.01, 0.0, -0.01, 0.99, 0.02, 0.0, 0.0, 1.0);
        let g = GyroTriad::new(bottom())
            .unwrap()
            .with_calibration(gain, Vector3::zeros())
            .unwrap();
        let q = Rotation3::from_euler_angles(0.3, -0.2, 1.1);
        let w = Vector3::new(0.3, -1.2, 2.0);
        let turned = g.rotated(&q);
        assert!((turned.gain() * (q * w) - g.gain() * w).norm() < 1e-14);
        assert!((turned.rate(&(g.gain() * w)) - q * w).norm() < 1e-14);
    }
}
