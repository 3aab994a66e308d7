//! The run-time estimator: a plain precomputed matrix, applied allocation-free per sample.

use super::AngularAccelSolver;
use crate::error::{Mode, SolveError};
use crate::model::centripetal_vector;
use nalgebra::{DMatrix, RealField, SMatrix, Vector3};
use simba::scalar::SupersetOf;

/// The estimate of one sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate<T> {
    /// ω̇, rad/s².
    pub angular_acceleration: Vector3<T>,
    /// Specific force at the reference point (m/s²); `Some` gyro-aided, `None` gyro-free
    /// (there f is a nuisance parameter that in general cannot be separated from the
    /// centripetal terms).
    pub force: Option<Vector3<T>>,
}

/// A designed linear estimator `x̂ = K A + K_c w(ω)` (DESIGN.md §1): gains `K` (one column of
/// three per sensor) for ω̇ and, gyro-aided, for f; centripetal gains `K_c = −K C` applied to
/// the gyro's `w(ω)` ([`centripetal_vector`]).
///
/// Built at design time by [`super::Design`] (faer), then applied at run time with nalgebra
/// only: [`Estimator::estimate`] is allocation-free and infallible. It can be cast to `f32`
/// ([`Estimator::cast`]) and, with the `serde` feature, serialised and shipped.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct Estimator<T: RealField + Copy> {
    mode: Mode,
    wdot_gain: Vec<Vector3<T>>,
    force_gain: Vec<Vector3<T>>,
    wdot_centripetal: SMatrix<T, 3, 6>,
    force_centripetal: SMatrix<T, 3, 6>,
}

impl<T: RealField + Copy> Estimator<T> {
    /// An estimator from its gains: column `i` of `wdot_gain` (3×N) and `force_gain` (3×N,
    /// gyro-aided only) multiplies reading `A_{i+1}`; `wdot_centripetal` and
    /// `force_centripetal` (3×6) multiply `w(ω)`.
    ///
    /// # Errors
    /// [`SolveError::ReadingCount`] when the gains disagree on N or N = 0, or gyro-free gains
    /// come with force or centripetal parts; [`SolveError::InvalidParameter`] for a non-finite
    /// gain.
    pub fn from_gains(
        mode: Mode,
        wdot_gain: Vec<Vector3<T>>,
        force_gain: Vec<Vector3<T>>,
        wdot_centripetal: SMatrix<T, 3, 6>,
        force_centripetal: SMatrix<T, 3, 6>,
    ) -> Result<Self, SolveError> {
        let n = wdot_gain.len();
        let expected_force = if mode == Mode::GyroAided { n } else { 0 };
        if n == 0 || force_gain.len() != expected_force {
            return Err(SolveError::ReadingCount {
                expected: expected_force.max(1),
                got: force_gain.len().min(n),
            });
        }
        let finite = |v: &T| v.is_finite();
        if !wdot_gain
            .iter()
            .chain(&force_gain)
            .all(|c| c.iter().all(finite))
            || !wdot_centripetal
                .iter()
                .chain(force_centripetal.iter())
                .all(finite)
        {
            return Err(SolveError::InvalidParameter {
                name: "estimator gain",
                value: f64::NAN,
            });
        }
        if mode == Mode::GyroFree
            && (wdot_centripetal.iter().any(|v| *v != T::zero())
                || force_centripetal.iter().any(|v| *v != T::zero()))
        {
            return Err(SolveError::InvalidParameter {
                name: "gyro-free centripetal gain (must be zero)",
                value: 1.0,
            });
        }
        Ok(Self {
            mode,
            wdot_gain,
            force_gain,
            wdot_centripetal,
            force_centripetal,
        })
    }

    /// Number of accelerometer readings a sample must have.
    pub fn sensors(&self) -> usize {
        self.wdot_gain.len()
    }

    /// Gyro-free or gyro-aided.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// The ω̇ gain `K` as a 3×N matrix.
    pub fn wdot_gain(&self) -> DMatrix<T> {
        DMatrix::from_fn(3, self.sensors(), |r, c| self.wdot_gain[c][r])
    }

    /// The force gain as a 3×N matrix (gyro-aided), `None` gyro-free.
    pub fn force_gain(&self) -> Option<DMatrix<T>> {
        (self.mode == Mode::GyroAided)
            .then(|| DMatrix::from_fn(3, self.sensors(), |r, c| self.force_gain[c][r]))
    }

    /// The ω̇ centripetal gain `−K C` (3×6, zero gyro-free).
    pub fn wdot_centripetal_gain(&self) -> &SMatrix<T, 3, 6> {
        &self.wdot_centripetal
    }

    /// The force centripetal gain `−K_f C` (3×6, zero gyro-free).
    pub fn force_centripetal_gain(&self) -> &SMatrix<T, 3, 6> {
        &self.force_centripetal
    }

    /// ω̇ (rad/s²) from one sample: `readings` A_1…A_N (m/s²) and the gyro rate `omega`
    /// (rad/s; ignored gyro-free). Allocation-free.
    ///
    /// # Panics
    /// When `readings.len()` differs from [`Estimator::sensors`] (a programming error, like a
    /// slice index out of bounds; check once with [`Estimator::check_sample`] or use
    /// [`Estimator::try_estimate`] where the length comes from outside).
    #[inline]
    pub fn angular_acceleration(&self, readings: &[T], omega: &Vector3<T>) -> Vector3<T> {
        assert_eq!(
            readings.len(),
            self.wdot_gain.len(),
            "one reading per sensor"
        );
        let mut acc = Vector3::zeros();
        for (k, &a) in self.wdot_gain.iter().zip(readings) {
            acc += k * a;
        }
        if self.mode == Mode::GyroAided {
            acc += self.wdot_centripetal * centripetal_vector(omega);
        }
        acc
    }

    /// ω̇ and, gyro-aided, f from one sample (see [`Estimator::angular_acceleration`]).
    ///
    /// # Panics
    /// When `readings.len()` differs from [`Estimator::sensors`].
    #[inline]
    pub fn estimate(&self, readings: &[T], omega: &Vector3<T>) -> Estimate<T> {
        if self.mode == Mode::GyroFree {
            return Estimate {
                angular_acceleration: self.angular_acceleration(readings, omega),
                force: None,
            };
        }
        assert_eq!(
            readings.len(),
            self.wdot_gain.len(),
            "one reading per sensor"
        );
        // one pass over the readings for both outputs, and w(ω) once
        let w = centripetal_vector(omega);
        let mut wd = self.wdot_centripetal * w;
        let mut f = self.force_centripetal * w;
        for ((kw, kf), &a) in self.wdot_gain.iter().zip(&self.force_gain).zip(readings) {
            wd += kw * a;
            f += kf * a;
        }
        Estimate {
            angular_acceleration: wd,
            force: Some(f),
        }
    }

    /// Check that a sample of `readings` readings fits this estimator.
    ///
    /// # Errors
    /// [`SolveError::ReadingCount`].
    pub fn check_sample(&self, readings: usize) -> Result<(), SolveError> {
        if readings == self.sensors() {
            Ok(())
        } else {
            Err(SolveError::ReadingCount {
                expected: self.sensors(),
                got: readings,
            })
        }
    }

    /// [`Estimator::estimate`] with the length check as an error instead of a panic.
    ///
    /// # Errors
    /// [`SolveError::ReadingCount`].
    pub fn try_estimate(
        &self,
        readings: &[T],
        omega: &Vector3<T>,
    ) -> Result<Estimate<T>, SolveError> {
        self.check_sample(readings.len())?;
        Ok(self.estimate(readings, omega))
    }

    /// Estimate a batch: `readings` holds the samples one after the other (row-major,
    /// `N` readings per sample), `omegas` one gyro rate per sample (may be empty gyro-free),
    /// `out` one estimate per sample. The shapes are checked once, then the loop cannot fail.
    ///
    /// # Errors
    /// [`SolveError::BatchShape`] naming the slice whose length does not fit.
    pub fn estimate_batch(
        &self,
        readings: &[T],
        omegas: &[Vector3<T>],
        out: &mut [Estimate<T>],
    ) -> Result<(), SolveError> {
        let n = self.sensors();
        if !readings.len().is_multiple_of(n) {
            return Err(SolveError::BatchShape {
                field: "readings (a multiple of the sensor count)",
                expected: (readings.len() / n + 1) * n,
                got: readings.len(),
            });
        }
        let samples = readings.len() / n;
        let omega_ok =
            omegas.len() == samples || (self.mode == Mode::GyroFree && omegas.is_empty());
        if !omega_ok {
            return Err(SolveError::BatchShape {
                field: "omegas (one per sample)",
                expected: samples,
                got: omegas.len(),
            });
        }
        if out.len() != samples {
            return Err(SolveError::BatchShape {
                field: "out (one per sample)",
                expected: samples,
                got: out.len(),
            });
        }
        let zero = Vector3::zeros();
        for (k, (o, sample)) in out.iter_mut().zip(readings.chunks_exact(n)).enumerate() {
            let w = omegas.get(k).unwrap_or(&zero);
            *o = self.estimate(sample, w);
        }
        Ok(())
    }

    /// The same estimator in another scalar type (e.g. `f32` for a microcontroller).
    pub fn cast<U: RealField + Copy + SupersetOf<T>>(&self) -> Estimator<U> {
        Estimator {
            mode: self.mode,
            wdot_gain: self.wdot_gain.iter().map(|v| v.cast()).collect(),
            force_gain: self.force_gain.iter().map(|v| v.cast()).collect(),
            wdot_centripetal: self.wdot_centripetal.cast(),
            force_centripetal: self.force_centripetal.cast(),
        }
    }
}

impl<T: RealField + Copy> AngularAccelSolver<T> for Estimator<T> {
    fn sensors(&self) -> usize {
        self.wdot_gain.len()
    }
    fn mode(&self) -> Mode {
        self.mode
    }
    fn solve(&self, readings: &[T], omega: &Vector3<T>) -> Vector3<T> {
        self.angular_acceleration(readings, omega)
    }
}

#[cfg(feature = "serde")]
mod serde_impl {
    use super::*;
    use serde::{Deserialize, Deserializer};

    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct RawEstimator<T: RealField + Copy> {
        mode: Mode,
        wdot_gain: Vec<Vector3<T>>,
        force_gain: Vec<Vector3<T>>,
        wdot_centripetal: SMatrix<T, 3, 6>,
        force_centripetal: SMatrix<T, 3, 6>,
    }

    impl<'de, T> Deserialize<'de> for Estimator<T>
    where
        T: RealField + Copy + Deserialize<'de>,
    {
        fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
            let r = RawEstimator::<T>::deserialize(d)?;
            Estimator::from_gains(
                r.mode,
                r.wdot_gain,
                r.force_gain,
                r.wdot_centripetal,
                r.force_centripetal,
            )
            .map_err(serde::de::Error::custom)
        }
    }
}
