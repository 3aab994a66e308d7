//! The run-time estimator of a fixed sensor count: no heap, for firmware.

use super::batch::{self, Gains};
use super::kernel;
use super::{AngularAccelSolver, Estimate, Mode};
use crate::error::{ParameterError, Requirement, ShapeError};
use crate::stream::to_f64;
use nalgebra::{RealField, SMatrix, Vector3};
use simba::scalar::SupersetOf;

/// A designed linear estimator of `N` accelerometers, `x̂ = K A + K_c w(ω)` (see
/// [`super::Estimator`]), with every gain in a fixed-size matrix: `Copy`, no heap, usable in
/// a `#![no_std]` build.
///
/// Made on the desktop from a design with [`Estimator::to_fixed`](super::Estimator::to_fixed)
/// (or from gains with [`FixedEstimator::from_gains`]), serialised there (feature `serde`),
/// and loaded in firmware with a `no_std` serde format such as postcard; deserialisation
/// validates like [`FixedEstimator::from_gains`]. Its output is bit-identical to the heap
/// estimator's (one shared kernel).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(
        try_from = "RawFixed<T, N>",
        into = "RawFixed<T, N>",
        bound(
            serialize = "T: RealField + Copy + serde::Serialize",
            deserialize = "T: RealField + Copy + serde::Deserialize<'de>"
        )
    )
)]
pub struct FixedEstimator<T: RealField + Copy, const N: usize> {
    mode: Mode,
    wdot_gain: SMatrix<T, 3, N>,
    force_gain: SMatrix<T, 3, N>,
    wdot_centripetal: SMatrix<T, 3, 6>,
    force_centripetal: SMatrix<T, 3, 6>,
}

/// The serialised form of a [`FixedEstimator`] (validated into one by `TryFrom`).
#[cfg(feature = "serde")]
#[derive(Clone, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
#[serde(bound(
    serialize = "T: RealField + Copy + serde::Serialize",
    deserialize = "T: RealField + Copy + serde::Deserialize<'de>"
))]
struct RawFixed<T: RealField + Copy, const N: usize> {
    mode: Mode,
    wdot_gain: SMatrix<T, 3, N>,
    force_gain: Option<SMatrix<T, 3, N>>,
    wdot_centripetal: SMatrix<T, 3, 6>,
    force_centripetal: SMatrix<T, 3, 6>,
}

#[cfg(feature = "serde")]
impl<T: RealField + Copy, const N: usize> From<FixedEstimator<T, N>> for RawFixed<T, N> {
    fn from(e: FixedEstimator<T, N>) -> Self {
        RawFixed {
            mode: e.mode,
            wdot_gain: e.wdot_gain,
            force_gain: (e.mode == Mode::GyroAided).then_some(e.force_gain),
            wdot_centripetal: e.wdot_centripetal,
            force_centripetal: e.force_centripetal,
        }
    }
}

#[cfg(feature = "serde")]
impl<T: RealField + Copy, const N: usize> TryFrom<RawFixed<T, N>> for FixedEstimator<T, N> {
    type Error = EstimatorError;
    fn try_from(r: RawFixed<T, N>) -> Result<Self, EstimatorError> {
        Self::from_gains(
            r.mode,
            r.wdot_gain,
            r.force_gain,
            r.wdot_centripetal,
            r.force_centripetal,
        )
    }
}

/// Gains that cannot make an estimator.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum EstimatorError {
    /// A gain is not finite, or a gain that must be zero is not.
    #[error(transparent)]
    Parameter(#[from] ParameterError),
    /// The gains disagree on the number of sensors, or there are none, or a fixed-size form
    /// was asked for another count.
    #[error(transparent)]
    Shape(#[from] ShapeError),
}

/// The checks of `from_gains`, shared by both forms: finite gains, and for a gyro-free
/// estimator no force gain and zero centripetal gains.
pub(super) fn check_gains<'a, T: RealField + Copy>(
    mode: Mode,
    wdot_gain: impl IntoIterator<Item = &'a T>,
    force_gain: Option<impl IntoIterator<Item = &'a T>>,
    wdot_centripetal: &SMatrix<T, 3, 6>,
    force_centripetal: &SMatrix<T, 3, 6>,
) -> Result<(), EstimatorError> {
    fn finite<'b, T: RealField + Copy + 'b>(
        field: &'static str,
        values: impl IntoIterator<Item = &'b T>,
    ) -> Result<(), ParameterError> {
        Requirement::Finite.check_all(field, values.into_iter().map(|v| to_f64(*v)))
    }
    finite("wdot_gain", wdot_gain)?;
    match (mode, force_gain) {
        (Mode::GyroAided, Some(f)) => finite("force_gain", f)?,
        (Mode::GyroAided, None) => return Err(ShapeError::new("force_gain", 1, 0).into()),
        (_, Some(f)) => {
            // a gyro-free estimator has no force output: any force gain must be zero
            if let Some(v) = f.into_iter().find(|v| **v != T::zero()) {
                return Err(
                    ParameterError::new("force_gain", Requirement::Zero, to_f64(*v)).into(),
                );
            }
        }
        (_, None) => {}
    }
    finite("wdot_centripetal", wdot_centripetal.iter())?;
    finite("force_centripetal", force_centripetal.iter())?;
    if mode == Mode::GyroFree {
        for (field, m) in [
            ("wdot_centripetal", wdot_centripetal),
            ("force_centripetal", force_centripetal),
        ] {
            if let Some(v) = m.iter().find(|v| **v != T::zero()) {
                return Err(ParameterError::new(field, Requirement::Zero, to_f64(*v)).into());
            }
        }
    }
    Ok(())
}

impl<T: RealField + Copy, const N: usize> FixedEstimator<T, N> {
    /// An estimator from its gains: column `i` of `wdot_gain` (and of `force_gain`,
    /// gyro-aided; `None` or zero gyro-free) multiplies reading `A_{i+1}`;
    /// `wdot_centripetal` and `force_centripetal` (3×6) multiply `w(ω)` and must be zero
    /// gyro-free.
    ///
    /// # Errors
    /// [`EstimatorError::Shape`] for `N = 0` or a gyro-aided estimator without a force gain;
    /// [`EstimatorError::Parameter`] naming the first non-finite gain, a gyro-free force
    /// gain, or a non-zero gyro-free centripetal gain.
    pub fn from_gains(
        mode: Mode,
        wdot_gain: SMatrix<T, 3, N>,
        force_gain: Option<SMatrix<T, 3, N>>,
        wdot_centripetal: SMatrix<T, 3, 6>,
        force_centripetal: SMatrix<T, 3, 6>,
    ) -> Result<Self, EstimatorError> {
        if N == 0 {
            return Err(ShapeError::new("wdot_gain columns", 1, 0).into());
        }
        check_gains(
            mode,
            wdot_gain.iter(),
            force_gain.as_ref().map(|f| f.iter()),
            &wdot_centripetal,
            &force_centripetal,
        )?;
        Ok(Self {
            mode,
            wdot_gain,
            force_gain: force_gain.unwrap_or_else(SMatrix::zeros),
            wdot_centripetal,
            force_centripetal,
        })
    }

    /// Gyro-free or gyro-aided.
    pub fn mode(&self) -> Mode {
        self.mode
    }
    /// The ω̇ gain `K` (3×N).
    pub fn wdot_gain(&self) -> &SMatrix<T, 3, N> {
        &self.wdot_gain
    }
    /// The force gain (3×N), `None` gyro-free.
    pub fn force_gain(&self) -> Option<&SMatrix<T, 3, N>> {
        (self.mode == Mode::GyroAided).then_some(&self.force_gain)
    }
    /// The ω̇ centripetal gain `−K C` (3×6, zero gyro-free).
    pub fn wdot_centripetal_gain(&self) -> &SMatrix<T, 3, 6> {
        &self.wdot_centripetal
    }
    /// The force centripetal gain `−K_f C` (3×6, zero gyro-free).
    pub fn force_centripetal_gain(&self) -> &SMatrix<T, 3, 6> {
        &self.force_centripetal
    }

    /// ω̇ (rad/s²) from one sample: the readings A_1…A_N (m/s²) and the gyro rate `omega`
    /// (rad/s; ignored gyro-free). Allocation-free; the length is checked by the type.
    #[inline]
    pub fn angular_acceleration(&self, readings: &[T; N], omega: &Vector3<T>) -> Vector3<T> {
        kernel::angular_acceleration(
            self.wdot_gain.as_slice(),
            (self.mode == Mode::GyroAided).then_some(&self.wdot_centripetal),
            readings,
            omega,
        )
    }

    /// ω̇ and, gyro-aided, f from one sample.
    #[inline]
    pub fn estimate(&self, readings: &[T; N], omega: &Vector3<T>) -> Estimate<T> {
        if self.mode == Mode::GyroFree {
            return Estimate {
                angular_acceleration: self.angular_acceleration(readings, omega),
                force: None,
            };
        }
        let (wd, f) = kernel::aided_estimate(
            self.wdot_gain.as_slice(),
            self.force_gain.as_slice(),
            &self.wdot_centripetal,
            &self.force_centripetal,
            readings,
            omega,
        );
        Estimate {
            angular_acceleration: wd,
            force: Some(f),
        }
    }

    /// The gains for the batch loops.
    pub(super) fn gains(&self) -> Gains<'_, T, N> {
        Gains {
            mode: self.mode,
            wdot: &self.wdot_gain,
            force: &self.force_gain,
            wdot_centripetal: &self.wdot_centripetal,
            force_centripetal: &self.force_centripetal,
        }
    }

    /// The estimator of already validated gains (a heap estimator's, for its batch loops):
    /// `wdot` and `force` 3N scalars column-major, `force` empty gyro-free.
    #[cfg(feature = "std")]
    pub(super) fn from_validated(
        mode: Mode,
        wdot: &[T],
        force: &[T],
        wdot_centripetal: SMatrix<T, 3, 6>,
        force_centripetal: SMatrix<T, 3, 6>,
    ) -> Self {
        Self {
            mode,
            wdot_gain: SMatrix::from_column_slice(wdot),
            force_gain: if force.is_empty() {
                SMatrix::zeros()
            } else {
                SMatrix::from_column_slice(force)
            },
            wdot_centripetal,
            force_centripetal,
        }
    }

    /// ω̇ (rad/s²) of every sample of a batch, into `wdot`: `readings` holds the samples one
    /// after the other, `N` readings (m/s²) each; `omegas` one gyro rate (rad/s) per sample
    /// (gyro-aided; gyro-free it may be empty and is ignored); `wdot` one entry per sample.
    /// The shapes are checked once, then the loop cannot fail. Sample `k` gets exactly the
    /// bits of [`FixedEstimator::angular_acceleration`] on it (the same kernel, vectorised
    /// across samples; [`super::batch`] and `docs/performance.md`).
    ///
    /// # Errors
    /// A [`ShapeError`] naming the slice whose length does not fit.
    pub fn angular_acceleration_batch(
        &self,
        readings: &[T],
        omegas: &[Vector3<T>],
        wdot: &mut [Vector3<T>],
    ) -> Result<(), ShapeError> {
        let lengths = batch::Lengths {
            sensors: N,
            readings: readings.len(),
            omegas: omegas.len(),
            wdot: wdot.len(),
            force: 0,
        };
        lengths.wdot_rows(self.mode)?;
        self.gains().wdot_rows(readings, omegas, wdot);
        Ok(())
    }

    /// ω̇ (rad/s²) and f (m/s²) of every sample of a batch of a gyro-aided estimator, into
    /// `wdot` and `force` (one entry per sample each); `readings` and `omegas` as in
    /// [`FixedEstimator::angular_acceleration_batch`], `omegas` required. Gyro-free there is
    /// no force: `force` must be empty and only `wdot` is written. Bit-identical per sample
    /// to [`FixedEstimator::estimate`].
    ///
    /// # Errors
    /// A [`ShapeError`] naming the slice whose length does not fit.
    pub fn estimate_batch(
        &self,
        readings: &[T],
        omegas: &[Vector3<T>],
        wdot: &mut [Vector3<T>],
        force: &mut [Vector3<T>],
    ) -> Result<(), ShapeError> {
        let lengths = batch::Lengths {
            sensors: N,
            readings: readings.len(),
            omegas: omegas.len(),
            wdot: wdot.len(),
            force: force.len(),
        };
        lengths.estimate_rows(self.mode)?;
        if self.mode == Mode::GyroFree {
            return self.angular_acceleration_batch(readings, omegas, wdot);
        }
        self.gains().estimate_rows(readings, omegas, wdot, force);
        Ok(())
    }

    /// [`FixedEstimator::angular_acceleration_batch`] in columns (structure of arrays):
    /// `readings` holds one slice per sensor back to back (`readings[i S + k]` is reading
    /// `A_{i+1}` of sample `k`, S samples), `omegas` the gyro rates as `[x, y, z]` slices of S
    /// (gyro-free: empty, or S and ignored), `wdot` the outputs as `[x, y, z]` slices of S.
    /// Bit-identical per sample to [`FixedEstimator::angular_acceleration`].
    ///
    /// # Errors
    /// A [`ShapeError`] naming the slice whose length does not fit.
    pub fn angular_acceleration_batch_soa(
        &self,
        readings: &[T],
        omegas: [&[T]; 3],
        wdot: [&mut [T]; 3],
    ) -> Result<(), ShapeError> {
        let lengths = batch::Lengths {
            sensors: N,
            readings: readings.len(),
            omegas: omegas.map(<[T]>::len),
            wdot: wdot.each_ref().map(|w| w.len()),
            force: [0; 3],
        };
        lengths.wdot_columns(self.mode)?;
        self.gains().wdot_columns(readings, omegas, wdot);
        Ok(())
    }

    /// [`FixedEstimator::estimate_batch`] in columns (see
    /// [`FixedEstimator::angular_acceleration_batch_soa`]): `force` as `[x, y, z]` slices of
    /// S gyro-aided, empty gyro-free.
    ///
    /// # Errors
    /// A [`ShapeError`] naming the slice whose length does not fit.
    pub fn estimate_batch_soa(
        &self,
        readings: &[T],
        omegas: [&[T]; 3],
        wdot: [&mut [T]; 3],
        force: [&mut [T]; 3],
    ) -> Result<(), ShapeError> {
        let lengths = batch::Lengths {
            sensors: N,
            readings: readings.len(),
            omegas: omegas.map(<[T]>::len),
            wdot: wdot.each_ref().map(|w| w.len()),
            force: force.each_ref().map(|f| f.len()),
        };
        lengths.estimate_columns(self.mode)?;
        if self.mode == Mode::GyroFree {
            return self.angular_acceleration_batch_soa(readings, omegas, wdot);
        }
        self.gains().estimate_columns(readings, omegas, wdot, force);
        Ok(())
    }

    /// The same estimator in another scalar type (e.g. `f32` for a microcontroller).
    pub fn cast<U: RealField + Copy + SupersetOf<T>>(&self) -> FixedEstimator<U, N> {
        FixedEstimator {
            mode: self.mode,
            wdot_gain: self.wdot_gain.cast(),
            force_gain: self.force_gain.cast(),
            wdot_centripetal: self.wdot_centripetal.cast(),
            force_centripetal: self.force_centripetal.cast(),
        }
    }
}

impl<T: RealField + Copy, const N: usize> AngularAccelSolver for FixedEstimator<T, N> {
    type Scalar = T;
    fn sensors(&self) -> usize {
        N
    }
    fn mode(&self) -> Mode {
        self.mode
    }
    /// # Panics
    /// When `readings.len() != N`.
    #[inline]
    fn solve(&self, readings: &[T], omega: &Vector3<T>) -> Vector3<T> {
        let readings: &[T; N] = readings.try_into().expect("one reading per sensor");
        self.angular_acceleration(readings, omega)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gains() -> SMatrix<f64, 3, 2> {
        SMatrix::<f64, 3, 2>::from_column_slice(&[1.0, 2.0, 3.0, -1.0, 0.5, 0.25])
    }

    #[test]
    fn applies_its_gains() {
        let e = FixedEstimator::from_gains(
            Mode::GyroFree,
            gains(),
            None,
            SMatrix::zeros(),
            SMatrix::zeros(),
        )
        .unwrap();
        let wd = e.angular_acceleration(&[2.0, 4.0], &Vector3::zeros());
        assert_eq!(wd, Vector3::new(2.0 - 4.0, 4.0 + 2.0, 6.0 + 1.0));
        assert_eq!(e.estimate(&[2.0, 4.0], &Vector3::zeros()).force, None);
        assert_eq!(e.solve(&[2.0, 4.0], &Vector3::zeros()), wd);
        assert_eq!(e.sensors(), 2);
    }

    #[test]
    fn validates_the_gains() {
        let z = SMatrix::<f64, 3, 6>::zeros();
        let mut bad = gains();
        bad[(1, 1)] = f64::NAN;
        let e = FixedEstimator::from_gains(Mode::GyroFree, bad, None, z, z).unwrap_err();
        assert!(matches!(e, EstimatorError::Parameter(p) if p.field == "wdot_gain"));
        let mut kc = z;
        kc[(0, 3)] = 1.0;
        let e = FixedEstimator::from_gains(Mode::GyroFree, gains(), None, kc, z).unwrap_err();
        assert_eq!(
            e,
            EstimatorError::Parameter(ParameterError::new(
                "wdot_centripetal",
                Requirement::Zero,
                1.0
            ))
        );
        let e = FixedEstimator::from_gains(Mode::GyroAided, gains(), None, z, z).unwrap_err();
        assert!(matches!(e, EstimatorError::Shape(s) if s.field == "force_gain"));
        let e = FixedEstimator::<f64, 0>::from_gains(Mode::GyroFree, SMatrix::zeros(), None, z, z)
            .unwrap_err();
        assert!(matches!(e, EstimatorError::Shape(_)));
    }
}
