//! The paper's closed forms for its two configurations (eq. 24 and the corrected eq. 26).
//!
//! Both are derived from model (*) for the layouts of [`crate::array::config1`] and
//! [`crate::array::config2`], and proven equal to the general least-squares solver by the
//! tests (see `docs/discrepancies.md` for where the printed equations differ).

use super::{AngularAccelSolver, Mode};
use crate::error::{ParameterError, Requirement};
use nalgebra::{RealField, Vector3};

fn check_arm(l: f64) -> Result<(), ParameterError> {
    Requirement::Positive.check("l", l).map(|_| ())
}

/// Eq. 24: gyro-free ω̇ from configuration 1 with inner lever arm `l`,
///
/// ```text
/// ω̇ = √2/(4l) · [A1 + A5 − A2 − A6,  A3 − A1 − A4 − A6,  A2 + A5 − A3 − A4]ᵀ
/// ```
///
/// Each combination cancels the specific force and every centripetal product exactly (every
/// sensing axis of configuration 1 is perpendicular to its position, and the pairs are
/// arranged so that the off-diagonal `W` terms cancel), so no gyro is needed. The same
/// combinations of the reading errors give eq. 25; each row's noise variance is
/// `4 · (√2/(4l))² σ² = σ²/(2l²)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Config1ClosedForm<T> {
    scale: T,
}

impl<T: RealField + Copy> Config1ClosedForm<T> {
    /// The closed form for inner lever arm `l` (m).
    ///
    /// # Errors
    /// A [`ParameterError`] (`l`) unless `l` is finite and positive.
    pub fn new(l: f64) -> Result<Self, ParameterError> {
        check_arm(l)?;
        Ok(Self {
            scale: nalgebra::convert(core::f64::consts::SQRT_2 / (4.0 * l)),
        })
    }

    /// ω̇ from the six readings (eq. 24). Body frame.
    #[inline]
    pub fn angular_acceleration(&self, a: &[T; 6]) -> Vector3<T> {
        let [a1, a2, a3, a4, a5, a6] = *a;
        Vector3::new(a1 + a5 - a2 - a6, a3 - a1 - a4 - a6, a2 + a5 - a3 - a4) * self.scale
    }
}

/// Eq. 26 as it must read: gyro-aided ω̇ (and f) from configuration 2 with inner lever arm `l`,
///
/// ```text
/// ω̇x = (A2 − A1)/(2l) − ωy ωz
/// ω̇y = (A5 − A6)/(2l) − ωz ωx
/// ω̇z = (A3 − A4)/(2l) − ωx ωy
/// f  = [(A5 + A6)/2, (A3 + A4)/2, (A1 + A2)/2]ᵀ
/// ```
///
/// The printed first row, `(A1 − A2)/(2l) − ωx ωz`, has the wrong sign on the difference
/// (sensor 1 sits at −l·y sensing +z, so `A1 = f_z − l ω̇x − l ωy ωz`) and the wrong
/// product (eq. 27's own first row, `ωy Δωz + ωz Δωy`, is the derivative of `ωy ωz`). The
/// centripetal products need the gyro: configuration 2 is not gyro-free.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Config2ClosedForm<T> {
    scale: T,
}

impl<T: RealField + Copy> Config2ClosedForm<T> {
    /// The closed form for inner lever arm `l` (m).
    ///
    /// # Errors
    /// A [`ParameterError`] (`l`) unless `l` is finite and positive.
    pub fn new(l: f64) -> Result<Self, ParameterError> {
        check_arm(l)?;
        Ok(Self {
            scale: nalgebra::convert(1.0 / (2.0 * l)),
        })
    }

    /// ω̇ from the six readings and the gyro rate (corrected eq. 26). Body frame.
    #[inline]
    pub fn angular_acceleration(&self, a: &[T; 6], omega: &Vector3<T>) -> Vector3<T> {
        let [a1, a2, a3, a4, a5, a6] = *a;
        let (x, y, z) = (omega.x, omega.y, omega.z);
        Vector3::new(
            (a2 - a1) * self.scale - y * z,
            (a5 - a6) * self.scale - z * x,
            (a3 - a4) * self.scale - x * y,
        )
    }

    /// The specific force at the reference point: the mean of each opposite pair. Body frame.
    #[inline]
    pub fn force(&self, a: &[T; 6]) -> Vector3<T> {
        let [a1, a2, a3, a4, a5, a6] = *a;
        let half: T = nalgebra::convert(0.5);
        Vector3::new(a5 + a6, a3 + a4, a1 + a2) * half
    }
}

fn six<T: Copy>(readings: &[T]) -> &[T; 6] {
    readings
        .try_into()
        .expect("the paper's configurations have exactly six readings")
}

impl<T: RealField + Copy> AngularAccelSolver for Config1ClosedForm<T> {
    type Scalar = T;
    fn sensors(&self) -> usize {
        6
    }
    fn mode(&self) -> Mode {
        Mode::GyroFree
    }
    fn solve(&self, readings: &[T], _omega: &Vector3<T>) -> Vector3<T> {
        self.angular_acceleration(six(readings))
    }
}

impl<T: RealField + Copy> AngularAccelSolver for Config2ClosedForm<T> {
    type Scalar = T;
    fn sensors(&self) -> usize {
        6
    }
    fn mode(&self) -> Mode {
        Mode::GyroAided
    }
    fn solve(&self, readings: &[T], omega: &Vector3<T>) -> Vector3<T> {
        self.angular_acceleration(six(readings), omega)
    }
}
