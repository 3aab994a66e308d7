//! The designed linear estimator, one type for every sensor count ([`Count`]): its gains,
//! the per-sample methods, the batches and the conversions.

use super::batch::{self, Job, Lengths};
use super::count::Count;
use super::kernel;
use super::{AngularAccelSolver, Estimate, Mode};
use crate::error::{ParameterError, Requirement, ShapeError};
use crate::stream::to_f64;
#[cfg(feature = "std")]
use nalgebra::Dyn;
use nalgebra::allocator::Allocator;
use nalgebra::{Const, DefaultAllocator, MatrixView, OMatrix, RealField, SMatrix, U3, Vector3};
use simba::scalar::SupersetOf;

/// A designed linear estimator `x̂ = K A + K_c w(ω)` (`docs/model.md`): gains `K` (one column
/// of three per sensor) for ω̇ and, gyro-aided, for f; centripetal gains `K_c = −K C` applied
/// to the gyro's `w(ω)` ([`crate::model::centripetal_vector`]).
///
/// `N` is the sensor count as a type ([`Count`]): [`Const<N>`](nalgebra::Const) for firmware
/// ([`FixedEstimator`]: `Copy`, no heap, `no_std`, readings as `&[T; N]`), or
/// [`Dyn`](nalgebra::Dyn) for any count on the heap ([`DynEstimator`], feature `std`,
/// readings as `&[T]`). Both run the same kernel and give the same bits; the batches run the
/// kernel with the sensor count a constant (for `Dyn` up to 16 sensors).
///
/// Built at design time by [`Design`](crate::design::Design) (feature `design`) as a
/// `DynEstimator<f64>`, or from gains ([`Estimator::from_gains`]); applied at run time with
/// nalgebra only: [`Estimator::estimate`] is allocation-free and infallible. It can be cast
/// to `f32` ([`Estimator::cast`]), given a fixed sensor count ([`Estimator::to_fixed`]) and,
/// with the `serde` feature, serialised (deserialisation validates like
/// [`Estimator::from_gains`]; the fixed form also in `no_std` formats such as postcard).
pub struct Estimator<T: RealField + Copy, N: Count> {
    mode: Mode,
    /// `K`: one column `[k_x, k_y, k_z]` per sensor.
    wdot_gain: N::List<[T; 3]>,
    /// The force gain gyro-aided, zero gyro-free.
    force_gain: N::List<[T; 3]>,
    wdot_centripetal: SMatrix<T, 3, 6>,
    force_centripetal: SMatrix<T, 3, 6>,
}

/// The estimator of `N` sensors known at compile time: every gain in an array, `Copy`, no
/// heap, `no_std`.
pub type FixedEstimator<T, const N: usize> = Estimator<T, Const<N>>;

/// The estimator of any number of sensors, on the heap (feature `std`): what a design makes.
#[cfg(feature = "std")]
pub type DynEstimator<T> = Estimator<T, Dyn>;

impl<T: RealField + Copy, N: Count> Clone for Estimator<T, N> {
    fn clone(&self) -> Self {
        Self {
            mode: self.mode,
            wdot_gain: self.wdot_gain.clone(),
            force_gain: self.force_gain.clone(),
            wdot_centripetal: self.wdot_centripetal,
            force_centripetal: self.force_centripetal,
        }
    }
}

impl<T: RealField + Copy, const N: usize> Copy for Estimator<T, Const<N>> {}

impl<T: RealField + Copy, N: Count> PartialEq for Estimator<T, N> {
    fn eq(&self, other: &Self) -> bool {
        self.mode == other.mode
            && self.wdot_gain == other.wdot_gain
            && self.force_gain == other.force_gain
            && self.wdot_centripetal == other.wdot_centripetal
            && self.force_centripetal == other.force_centripetal
    }
}

impl<T: RealField + Copy, N: Count> core::fmt::Debug for Estimator<T, N> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Estimator")
            .field("mode", &self.mode)
            .field("wdot_gain", &self.wdot_gain)
            .field("force_gain", &self.force_gain)
            .field("wdot_centripetal", &self.wdot_centripetal)
            .field("force_centripetal", &self.force_centripetal)
            .finish()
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

/// The checks of every constructor: finite gains, and for a gyro-free estimator no force
/// gain (or a zero one) and zero centripetal gains.
fn check_gains<T: RealField + Copy>(
    mode: Mode,
    wdot_gain: &[T],
    force_gain: Option<&[T]>,
    wdot_centripetal: &SMatrix<T, 3, 6>,
    force_centripetal: &SMatrix<T, 3, 6>,
) -> Result<(), EstimatorError> {
    fn finite<T: RealField + Copy>(
        field: &'static str,
        values: &[T],
    ) -> Result<(), ParameterError> {
        Requirement::Finite.check_all(field, values.iter().map(|v| to_f64(*v)))
    }
    fn zero<T: RealField + Copy>(field: &'static str, values: &[T]) -> Result<(), ParameterError> {
        match values.iter().find(|v| **v != T::zero()) {
            Some(v) => Err(ParameterError::new(field, Requirement::Zero, to_f64(*v))),
            None => Ok(()),
        }
    }
    finite("wdot_gain", wdot_gain)?;
    match (mode, force_gain) {
        (Mode::GyroAided, Some(f)) => finite("force_gain", f)?,
        (Mode::GyroAided, None) => return Err(ShapeError::new("force_gain", 1, 0).into()),
        // a gyro-free estimator has no force output: any force gain must be zero
        (_, Some(f)) => zero("force_gain", f)?,
        (_, None) => {}
    }
    finite("wdot_centripetal", wdot_centripetal.as_slice())?;
    finite("force_centripetal", force_centripetal.as_slice())?;
    if mode == Mode::GyroFree {
        zero("wdot_centripetal", wdot_centripetal.as_slice())?;
        zero("force_centripetal", force_centripetal.as_slice())?;
    }
    Ok(())
}

/// Column `i` of a 3-row matrix as an array.
fn column<T: RealField + Copy, S: nalgebra::RawStorage<T, U3, N>, N: nalgebra::Dim>(
    m: &nalgebra::Matrix<T, U3, N, S>,
    i: usize,
) -> [T; 3] {
    [m[(0, i)], m[(1, i)], m[(2, i)]]
}

impl<T: RealField + Copy, N: Count> Estimator<T, N> {
    /// An estimator from its gains: column `i` of `wdot_gain` (3×N) and of `force_gain`
    /// (3×N, gyro-aided; `None` or zero gyro-free) multiplies reading `A_{i+1}`;
    /// `wdot_centripetal` and `force_centripetal` (3×6) multiply `w(ω)` and must be zero
    /// gyro-free.
    ///
    /// # Errors
    /// [`EstimatorError::Shape`] when there are no sensors, the force gain has another count
    /// than the ω̇ gain, or a gyro-aided estimator has no force gain;
    /// [`EstimatorError::Parameter`] naming the first non-finite gain, a non-zero gyro-free
    /// force gain or a non-zero gyro-free centripetal gain.
    pub fn from_gains(
        mode: Mode,
        wdot_gain: OMatrix<T, U3, N>,
        force_gain: Option<OMatrix<T, U3, N>>,
        wdot_centripetal: SMatrix<T, 3, 6>,
        force_centripetal: SMatrix<T, 3, 6>,
    ) -> Result<Self, EstimatorError>
    where
        DefaultAllocator: Allocator<U3, N>,
    {
        let n = wdot_gain.ncols();
        if n == 0 {
            return Err(ShapeError::new("wdot_gain", 1, 0).into());
        }
        if let Some(f) = &force_gain {
            ShapeError::check("force_gain", n, f.ncols())?;
        }
        check_gains(
            mode,
            wdot_gain.as_slice(),
            force_gain.as_ref().map(|f| f.as_slice()),
            &wdot_centripetal,
            &force_centripetal,
        )?;
        let force = |i| match (&force_gain, mode) {
            (Some(f), Mode::GyroAided) => column(f, i),
            _ => [T::zero(); 3],
        };
        Ok(Self::from_valid(
            mode,
            n,
            |i| column(&wdot_gain, i),
            force,
            wdot_centripetal,
            force_centripetal,
        )?)
    }

    /// An estimator from gain columns, one `[x, y, z]` per sensor (the serialised form of the
    /// heap estimator and what a design computes): `force_gain` one per sensor gyro-aided,
    /// empty gyro-free.
    ///
    /// # Errors
    /// As [`Estimator::from_gains`]; a [`ShapeError`] (`force_gain`) when the force gain is
    /// not empty gyro-free.
    #[cfg(feature = "std")]
    pub(crate) fn from_columns(
        mode: Mode,
        wdot_gain: &[Vector3<T>],
        force_gain: &[Vector3<T>],
        wdot_centripetal: SMatrix<T, 3, 6>,
        force_centripetal: SMatrix<T, 3, 6>,
    ) -> Result<Self, EstimatorError> {
        let n = wdot_gain.len();
        if n == 0 {
            return Err(ShapeError::new("wdot_gain", 1, 0).into());
        }
        let aided = mode == Mode::GyroAided;
        ShapeError::check("force_gain", if aided { n } else { 0 }, force_gain.len())?;
        let flat = |v: &[Vector3<T>]| -> Option<N::List<[T; 3]>> {
            N::list(v.len(), |i| [v[i].x, v[i].y, v[i].z])
        };
        let wdot = flat(wdot_gain);
        let force = if aided {
            flat(force_gain)
        } else {
            N::list(n, |_| [T::zero(); 3])
        };
        let (Some(wdot), Some(force)) = (wdot, force) else {
            return Err(ShapeError::new("wdot_gain", N::FIXED.unwrap_or(n), n).into());
        };
        check_gains(
            mode,
            wdot.as_ref().as_flattened(),
            aided.then(|| force.as_ref().as_flattened()),
            &wdot_centripetal,
            &force_centripetal,
        )?;
        Ok(Self {
            mode,
            wdot_gain: wdot,
            force_gain: force,
            wdot_centripetal,
            force_centripetal,
        })
    }

    /// The estimator of validated gains.
    fn from_valid(
        mode: Mode,
        n: usize,
        wdot: impl FnMut(usize) -> [T; 3],
        force: impl FnMut(usize) -> [T; 3],
        wdot_centripetal: SMatrix<T, 3, 6>,
        force_centripetal: SMatrix<T, 3, 6>,
    ) -> Result<Self, ShapeError> {
        let mismatch = || ShapeError::new("sensors", N::FIXED.unwrap_or(n), n);
        Ok(Self {
            mode,
            wdot_gain: N::list(n, wdot).ok_or_else(mismatch)?,
            force_gain: N::list(n, force).ok_or_else(mismatch)?,
            wdot_centripetal,
            force_centripetal,
        })
    }

    /// Number of accelerometer readings a sample must have.
    #[inline]
    pub fn sensors(&self) -> usize {
        self.wdot_gain.as_ref().len()
    }

    /// Gyro-free or gyro-aided.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// The ω̇ gain `K` (3×N; [`MatrixView::into_owned`] for a matrix of its own).
    pub fn wdot_gain(&self) -> MatrixView<'_, T, U3, N> {
        self.view(&self.wdot_gain)
    }

    /// The force gain (3×N) gyro-aided, `None` gyro-free.
    pub fn force_gain(&self) -> Option<MatrixView<'_, T, U3, N>> {
        (self.mode == Mode::GyroAided).then(|| self.view(&self.force_gain))
    }

    fn view<'a>(&self, gain: &'a N::List<[T; 3]>) -> MatrixView<'a, T, U3, N> {
        MatrixView::from_slice_generic(
            gain.as_ref().as_flattened(),
            U3,
            N::from_usize(self.sensors()),
        )
    }

    /// The ω̇ centripetal gain `−K C` (3×6, zero gyro-free).
    pub fn wdot_centripetal_gain(&self) -> &SMatrix<T, 3, 6> {
        &self.wdot_centripetal
    }

    /// The force centripetal gain `−K_f C` (3×6, zero gyro-free).
    pub fn force_centripetal_gain(&self) -> &SMatrix<T, 3, 6> {
        &self.force_centripetal
    }

    /// ω̇ (rad/s²) from one sample: the readings A_1…A_N (m/s²; `&[T; N]` for a fixed count,
    /// whose length the compiler checks, `&[T]` for `Dyn`) and the gyro rate `omega` (rad/s;
    /// ignored gyro-free). Allocation-free. Body frame.
    ///
    /// # Panics
    /// `Dyn` only: when `readings.len()` differs from [`Estimator::sensors`] (a programming
    /// error, like a slice index out of bounds; check once with [`Estimator::check_sample`]
    /// or use [`Estimator::try_estimate`] where the length comes from outside).
    #[inline(always)]
    pub fn angular_acceleration(&self, readings: &N::Slice<T>, omega: &Vector3<T>) -> Vector3<T> {
        kernel::angular_acceleration(
            self.wdot_gain.as_ref().as_flattened(),
            (self.mode == Mode::GyroAided).then_some(&self.wdot_centripetal),
            readings.as_ref(),
            omega,
        )
    }

    /// ω̇ and, gyro-aided, f from one sample (see [`Estimator::angular_acceleration`]). Body frame.
    ///
    /// # Panics
    /// As [`Estimator::angular_acceleration`].
    #[inline]
    pub fn estimate(&self, readings: &N::Slice<T>, omega: &Vector3<T>) -> Estimate<T> {
        if self.mode == Mode::GyroFree {
            return Estimate {
                angular_acceleration: self.angular_acceleration(readings, omega),
                force: None,
            };
        }
        let (wd, f) = kernel::aided_estimate(
            self.wdot_gain.as_ref().as_flattened(),
            self.force_gain.as_ref().as_flattened(),
            &self.wdot_centripetal,
            &self.force_centripetal,
            readings.as_ref(),
            omega,
        );
        Estimate {
            angular_acceleration: wd,
            force: Some(f),
        }
    }

    /// Check that a sample of `readings` readings fits this estimator.
    ///
    /// # Errors
    /// A [`ShapeError`] (`readings`).
    pub fn check_sample(&self, readings: usize) -> Result<(), ShapeError> {
        ShapeError::check("readings", self.sensors(), readings)
    }

    /// [`Estimator::estimate`] of a slice whose length is checked, as an error instead of a
    /// panic or a type error.
    ///
    /// # Errors
    /// A [`ShapeError`] (`readings`).
    pub fn try_estimate(
        &self,
        readings: &[T],
        omega: &Vector3<T>,
    ) -> Result<Estimate<T>, ShapeError> {
        self.check_sample(readings.len())?;
        let sample = N::slice(readings)
            .ok_or_else(|| ShapeError::new("readings", self.sensors(), readings.len()))?;
        Ok(self.estimate(sample, omega))
    }

    /// The gains as the batch loops take them.
    fn gains(&self) -> batch::GainSlices<'_, T> {
        batch::GainSlices {
            mode: self.mode,
            wdot: self.wdot_gain.as_ref(),
            force: self.force_gain.as_ref(),
            wdot_centripetal: &self.wdot_centripetal,
            force_centripetal: &self.force_centripetal,
        }
    }

    /// ω̇ (rad/s²) of every sample of a batch, into `wdot`: `readings` holds the samples one
    /// after the other, [`Estimator::sensors`] readings (m/s²) each; `omegas` one gyro rate
    /// (rad/s) per sample (gyro-aided; gyro-free it may be empty and is ignored); `wdot` one
    /// entry per sample. The shapes are checked once, then the loop cannot fail. The loop runs
    /// the per-sample kernel with the sensor count a constant, vectorised across samples
    /// (`docs/performance.md`); sample `k` gets exactly the bits of
    /// [`Estimator::angular_acceleration`] on it.
    ///
    /// # Errors
    /// A [`ShapeError`] naming the slice whose length does not fit.
    pub fn angular_acceleration_batch(
        &self,
        readings: &[T],
        omegas: &[Vector3<T>],
        wdot: &mut [Vector3<T>],
    ) -> Result<(), ShapeError> {
        let lengths = Lengths {
            sensors: self.sensors(),
            readings: readings.len(),
            omegas: omegas.len(),
            wdot: wdot.len(),
            force: 0,
        };
        lengths.wdot_rows(self.mode)?;
        N::run_batch(
            &self.gains(),
            Job::WdotRows {
                readings,
                omegas,
                wdot,
            },
        );
        Ok(())
    }

    /// ω̇ (rad/s²) and f (m/s²) of every sample of a batch of a gyro-aided estimator, into
    /// `wdot` and `force` (one entry per sample each); `readings` and `omegas` as in
    /// [`Estimator::angular_acceleration_batch`], `omegas` required. Gyro-free there is no
    /// force: `force` must be empty and only `wdot` is written. Bit-identical per sample to
    /// [`Estimator::estimate`].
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
        let lengths = Lengths {
            sensors: self.sensors(),
            readings: readings.len(),
            omegas: omegas.len(),
            wdot: wdot.len(),
            force: force.len(),
        };
        lengths.estimate_rows(self.mode)?;
        if self.mode == Mode::GyroFree {
            return self.angular_acceleration_batch(readings, omegas, wdot);
        }
        N::run_batch(
            &self.gains(),
            Job::EstimateRows {
                readings,
                omegas,
                wdot,
                force,
            },
        );
        Ok(())
    }

    /// [`Estimator::angular_acceleration_batch`] in columns (structure of arrays):
    /// `readings` holds one slice per sensor back to back (`readings[i S + k]` is reading
    /// `A_{i+1}` of sample `k`, S samples), `omegas` the gyro rates as `[x, y, z]` slices of S
    /// (gyro-free: empty, or S and ignored), `wdot` the outputs as `[x, y, z]` slices of S.
    /// Bit-identical per sample to [`Estimator::angular_acceleration`].
    ///
    /// # Errors
    /// A [`ShapeError`] naming the slice whose length does not fit.
    pub fn angular_acceleration_batch_soa(
        &self,
        readings: &[T],
        omegas: [&[T]; 3],
        wdot: [&mut [T]; 3],
    ) -> Result<(), ShapeError> {
        let lengths = Lengths {
            sensors: self.sensors(),
            readings: readings.len(),
            omegas: omegas.map(<[T]>::len),
            wdot: wdot.each_ref().map(|w| w.len()),
            force: [0; 3],
        };
        let samples = lengths.wdot_columns(self.mode)?;
        N::run_batch(
            &self.gains(),
            Job::WdotColumns {
                samples,
                readings,
                omegas,
                wdot,
            },
        );
        Ok(())
    }

    /// [`Estimator::estimate_batch`] in columns (see
    /// [`Estimator::angular_acceleration_batch_soa`]): `force` as `[x, y, z]` slices of S
    /// gyro-aided, empty gyro-free.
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
        let lengths = Lengths {
            sensors: self.sensors(),
            readings: readings.len(),
            omegas: omegas.map(<[T]>::len),
            wdot: wdot.each_ref().map(|w| w.len()),
            force: force.each_ref().map(|f| f.len()),
        };
        let samples = lengths.estimate_columns(self.mode)?;
        if self.mode == Mode::GyroFree {
            return self.angular_acceleration_batch_soa(readings, omegas, wdot);
        }
        N::run_batch(
            &self.gains(),
            Job::EstimateColumns {
                samples,
                readings,
                omegas,
                wdot,
                force,
            },
        );
        Ok(())
    }

    /// The same estimator in another scalar type (e.g. `f32` for a microcontroller).
    pub fn cast<U: RealField + Copy + SupersetOf<T>>(&self) -> Estimator<U, N> {
        let cast = |c: &[T; 3]| c.map(nalgebra::convert);
        Estimator {
            mode: self.mode,
            wdot_gain: N::map(&self.wdot_gain, cast),
            force_gain: N::map(&self.force_gain, cast),
            wdot_centripetal: self.wdot_centripetal.cast(),
            force_centripetal: self.force_centripetal.cast(),
        }
    }

    /// The same gains with the sensor count `M`: bit-identical outputs.
    fn with_count<M: Count>(&self) -> Result<Estimator<T, M>, ShapeError> {
        let (n, w, f) = (
            self.sensors(),
            self.wdot_gain.as_ref(),
            self.force_gain.as_ref(),
        );
        let mismatch = || ShapeError::new("sensors", M::FIXED.unwrap_or(n), n);
        Ok(Estimator {
            mode: self.mode,
            wdot_gain: M::list(n, |i| w[i]).ok_or_else(mismatch)?,
            force_gain: M::list(n, |i| f[i]).ok_or_else(mismatch)?,
            wdot_centripetal: self.wdot_centripetal,
            force_centripetal: self.force_centripetal,
        })
    }

    /// The same gains in the heap-free form of `K` sensors, for firmware. Its outputs are
    /// bit-identical to this estimator's.
    ///
    /// # Errors
    /// A [`ShapeError`] (`sensors`) when the estimator has another number of sensors than `K`.
    pub fn to_fixed<const K: usize>(&self) -> Result<FixedEstimator<T, K>, ShapeError> {
        self.with_count()
    }
}

#[cfg(feature = "std")]
impl<T: RealField + Copy, const N: usize> From<FixedEstimator<T, N>> for DynEstimator<T> {
    fn from(f: FixedEstimator<T, N>) -> Self {
        Estimator {
            mode: f.mode,
            wdot_gain: f.wdot_gain.to_vec(),
            force_gain: f.force_gain.to_vec(),
            wdot_centripetal: f.wdot_centripetal,
            force_centripetal: f.force_centripetal,
        }
    }
}

impl<T: RealField + Copy, N: Count> AngularAccelSolver for Estimator<T, N> {
    type Scalar = T;
    fn sensors(&self) -> usize {
        Estimator::sensors(self)
    }
    fn mode(&self) -> Mode {
        self.mode
    }
    /// # Panics
    /// When `readings.len()` differs from the sensor count.
    #[inline(always)]
    fn solve(&self, readings: &[T], omega: &Vector3<T>) -> Vector3<T> {
        let readings = N::slice(readings).expect("one reading per sensor");
        self.angular_acceleration(readings, omega)
    }
}

/// The serialised forms: one `[x, y, z]` per sensor for each gain on the heap (the force gain
/// empty gyro-free), 3×N matrices for a fixed count (the force gain `None` gyro-free). Both
/// deserialise through the constructors' checks.
#[cfg(feature = "serde")]
mod serde_impl {
    use super::*;
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    /// The serialised form of a [`DynEstimator`].
    #[cfg(feature = "std")]
    #[derive(serde::Serialize, serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    #[serde(bound(
        serialize = "T: RealField + Copy + Serialize",
        deserialize = "T: RealField + Copy + Deserialize<'de>"
    ))]
    struct RawDyn<T: RealField + Copy> {
        mode: Mode,
        wdot_gain: std::vec::Vec<Vector3<T>>,
        force_gain: std::vec::Vec<Vector3<T>>,
        wdot_centripetal: SMatrix<T, 3, 6>,
        force_centripetal: SMatrix<T, 3, 6>,
    }

    /// The serialised form of a [`FixedEstimator`].
    #[derive(serde::Serialize, serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    #[serde(bound(
        serialize = "T: RealField + Copy + Serialize",
        deserialize = "T: RealField + Copy + Deserialize<'de>"
    ))]
    struct RawFixed<T: RealField + Copy, const N: usize> {
        mode: Mode,
        wdot_gain: SMatrix<T, 3, N>,
        force_gain: Option<SMatrix<T, 3, N>>,
        wdot_centripetal: SMatrix<T, 3, 6>,
        force_centripetal: SMatrix<T, 3, 6>,
    }

    #[cfg(feature = "std")]
    impl<T: RealField + Copy + Serialize> Serialize for DynEstimator<T> {
        fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
            let columns = |g: &[[T; 3]]| g.iter().map(|&c| Vector3::from(c)).collect();
            let aided = self.mode == Mode::GyroAided;
            RawDyn {
                mode: self.mode,
                wdot_gain: columns(&self.wdot_gain),
                force_gain: if aided {
                    columns(&self.force_gain)
                } else {
                    Vec::new()
                },
                wdot_centripetal: self.wdot_centripetal,
                force_centripetal: self.force_centripetal,
            }
            .serialize(s)
        }
    }

    #[cfg(feature = "std")]
    impl<'de, T: RealField + Copy + Deserialize<'de>> Deserialize<'de> for DynEstimator<T> {
        fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
            let r = RawDyn::<T>::deserialize(d)?;
            Estimator::from_columns(
                r.mode,
                &r.wdot_gain,
                &r.force_gain,
                r.wdot_centripetal,
                r.force_centripetal,
            )
            .map_err(serde::de::Error::custom)
        }
    }

    impl<T: RealField + Copy + Serialize, const N: usize> Serialize for FixedEstimator<T, N> {
        fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
            let matrix = |g: &[[T; 3]; N]| SMatrix::<T, 3, N>::from_fn(|r, c| g[c][r]);
            RawFixed {
                mode: self.mode,
                wdot_gain: matrix(&self.wdot_gain),
                force_gain: (self.mode == Mode::GyroAided).then(|| matrix(&self.force_gain)),
                wdot_centripetal: self.wdot_centripetal,
                force_centripetal: self.force_centripetal,
            }
            .serialize(s)
        }
    }

    impl<'de, T: RealField + Copy + Deserialize<'de>, const N: usize> Deserialize<'de>
        for FixedEstimator<T, N>
    {
        fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
            let r = RawFixed::<T, N>::deserialize(d)?;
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
