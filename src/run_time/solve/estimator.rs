//! The run-time estimator of any sensor count: a plain precomputed matrix on the heap,
//! applied allocation-free per sample.

use super::batch;
use super::fixed::{EstimatorError, check_gains};
use super::kernel;
use super::{AngularAccelSolver, Estimate, FixedEstimator, Mode};
use crate::error::ShapeError;
use nalgebra::{DMatrix, RealField, SMatrix, Vector3};
use simba::scalar::SupersetOf;

/// A designed linear estimator `x̂ = K A + K_c w(ω)` (`docs/model.md`): gains `K` (one column
/// of three per sensor) for ω̇ and, gyro-aided, for f; centripetal gains `K_c = −K C` applied
/// to the gyro's `w(ω)` ([`crate::model::centripetal_vector`]).
///
/// Built at design time by [`super::Design`] (faer, feature `design`), then applied at run
/// time with nalgebra only: [`Estimator::estimate`] is allocation-free and infallible. It can
/// be cast to `f32` ([`Estimator::cast`]), converted to the heap-free
/// [`FixedEstimator`] for firmware ([`Estimator::to_fixed`]) and, with the `serde` feature,
/// serialised (deserialisation validates like [`Estimator::from_gains`]).
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(
        try_from = "RawEstimator<T>",
        into = "RawEstimator<T>",
        bound(
            serialize = "T: RealField + Copy + serde::Serialize",
            deserialize = "T: RealField + Copy + serde::Deserialize<'de>"
        )
    )
)]
pub struct Estimator<T: RealField + Copy> {
    mode: Mode,
    /// 3N scalars, sensor-major (the memory of a 3×N column-major matrix).
    wdot_gain: Vec<T>,
    /// 3N scalars gyro-aided, empty gyro-free.
    force_gain: Vec<T>,
    wdot_centripetal: SMatrix<T, 3, 6>,
    force_centripetal: SMatrix<T, 3, 6>,
}

/// The serialised form of an [`Estimator`]: one `[x, y, z]` per sensor for each gain.
#[cfg(feature = "serde")]
#[derive(Clone, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
#[serde(bound(
    serialize = "T: RealField + Copy + serde::Serialize",
    deserialize = "T: RealField + Copy + serde::Deserialize<'de>"
))]
struct RawEstimator<T: RealField + Copy> {
    mode: Mode,
    wdot_gain: Vec<Vector3<T>>,
    force_gain: Vec<Vector3<T>>,
    wdot_centripetal: SMatrix<T, 3, 6>,
    force_centripetal: SMatrix<T, 3, 6>,
}

#[cfg(feature = "serde")]
impl<T: RealField + Copy> From<Estimator<T>> for RawEstimator<T> {
    fn from(e: Estimator<T>) -> Self {
        let columns = |g: &[T]| {
            g.chunks_exact(3)
                .map(|c| Vector3::new(c[0], c[1], c[2]))
                .collect()
        };
        RawEstimator {
            mode: e.mode,
            wdot_gain: columns(&e.wdot_gain),
            force_gain: columns(&e.force_gain),
            wdot_centripetal: e.wdot_centripetal,
            force_centripetal: e.force_centripetal,
        }
    }
}

#[cfg(feature = "serde")]
impl<T: RealField + Copy> TryFrom<RawEstimator<T>> for Estimator<T> {
    type Error = EstimatorError;
    fn try_from(r: RawEstimator<T>) -> Result<Self, EstimatorError> {
        Estimator::from_gains(
            r.mode,
            r.wdot_gain,
            r.force_gain,
            r.wdot_centripetal,
            r.force_centripetal,
        )
    }
}

/// Run `$fixed` with `$n` as the const generic `N` when `$n` is at most
/// [`Estimator::MAX_FIXED_BATCH`], else `$general`.
macro_rules! with_fixed_size {
    ($n:expr, |$N:ident| $fixed:expr, $general:block) => {
        with_fixed_size!(@arms $n, $N, $fixed, $general,
            1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16)
    };
    (@arms $n:expr, $N:ident, $fixed:expr, $general:block, $($k:literal)*) => {
        match $n {
            $($k => {
                const $N: usize = $k;
                $fixed
            })*
            _ => $general,
        }
    };
}

fn flatten<T: RealField + Copy>(v: &[Vector3<T>]) -> Vec<T> {
    v.iter().flat_map(|c| [c.x, c.y, c.z]).collect()
}

impl<T: RealField + Copy> Estimator<T> {
    /// Up to this many sensors the batch methods run the fixed-size kernels of
    /// [`FixedEstimator`] (the sensor count a constant, the loop vectorised across samples);
    /// beyond, a loop of the per-sample method. Both give the same bits.
    pub const MAX_FIXED_BATCH: usize = 16;

    /// An estimator from its gains: column `i` of `wdot_gain` (3×N) and `force_gain` (3×N,
    /// gyro-aided; empty gyro-free) multiplies reading `A_{i+1}`; `wdot_centripetal` and
    /// `force_centripetal` (3×6) multiply `w(ω)` and must be zero gyro-free.
    ///
    /// # Errors
    /// [`EstimatorError::Shape`] when there are no sensors or the force gain has another
    /// count than the ω̇ gain (gyro-aided) or any entry (gyro-free);
    /// [`EstimatorError::Parameter`] naming the first non-finite gain or a non-zero
    /// gyro-free centripetal gain.
    pub fn from_gains(
        mode: Mode,
        wdot_gain: Vec<Vector3<T>>,
        force_gain: Vec<Vector3<T>>,
        wdot_centripetal: SMatrix<T, 3, 6>,
        force_centripetal: SMatrix<T, 3, 6>,
    ) -> Result<Self, EstimatorError> {
        let n = wdot_gain.len();
        if n == 0 {
            return Err(ShapeError::new("wdot_gain", 1, 0).into());
        }
        let expected_force = if mode == Mode::GyroAided { n } else { 0 };
        ShapeError::check("force_gain", expected_force, force_gain.len())?;
        let wdot_gain = flatten(&wdot_gain);
        let force_gain = flatten(&force_gain);
        check_gains(
            mode,
            wdot_gain.iter(),
            (mode == Mode::GyroAided).then_some(force_gain.iter()),
            &wdot_centripetal,
            &force_centripetal,
        )?;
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
        self.wdot_gain.len() / 3
    }

    /// Gyro-free or gyro-aided.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// The ω̇ gain `K` as a 3×N matrix.
    pub fn wdot_gain(&self) -> DMatrix<T> {
        DMatrix::from_column_slice(3, self.sensors(), &self.wdot_gain)
    }

    /// The force gain as a 3×N matrix (gyro-aided), `None` gyro-free.
    pub fn force_gain(&self) -> Option<DMatrix<T>> {
        (self.mode == Mode::GyroAided)
            .then(|| DMatrix::from_column_slice(3, self.sensors(), &self.force_gain))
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
    #[inline(always)]
    pub fn angular_acceleration(&self, readings: &[T], omega: &Vector3<T>) -> Vector3<T> {
        kernel::angular_acceleration(
            &self.wdot_gain,
            (self.mode == Mode::GyroAided).then_some(&self.wdot_centripetal),
            readings,
            omega,
        )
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
        let (wd, f) = kernel::aided_estimate(
            &self.wdot_gain,
            &self.force_gain,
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

    /// Check that a sample of `readings` readings fits this estimator.
    ///
    /// # Errors
    /// A [`ShapeError`] (`readings`).
    pub fn check_sample(&self, readings: usize) -> Result<(), ShapeError> {
        ShapeError::check("readings", self.sensors(), readings)
    }

    /// [`Estimator::estimate`] with the length check as an error instead of a panic.
    ///
    /// # Errors
    /// A [`ShapeError`] (`readings`).
    pub fn try_estimate(
        &self,
        readings: &[T],
        omega: &Vector3<T>,
    ) -> Result<Estimate<T>, ShapeError> {
        self.check_sample(readings.len())?;
        Ok(self.estimate(readings, omega))
    }

    /// The fixed-size form of these gains (no checks: they are valid), for the batch loops.
    fn fixed<const N: usize>(&self) -> FixedEstimator<T, N> {
        FixedEstimator::from_validated(
            self.mode,
            &self.wdot_gain,
            &self.force_gain,
            self.wdot_centripetal,
            self.force_centripetal,
        )
    }

    /// ω̇ (rad/s²) of every sample of a batch, into `wdot`: `readings` holds the samples one
    /// after the other, [`Estimator::sensors`] readings (m/s²) each; `omegas` one gyro rate
    /// (rad/s) per sample (gyro-aided; gyro-free it may be empty and is ignored); `wdot` one
    /// entry per sample. The shapes are checked once, then the loop cannot fail. Up to
    /// [`Estimator::MAX_FIXED_BATCH`] sensors the loop is the fixed-size kernel of
    /// [`FixedEstimator::angular_acceleration_batch`] (vectorised across samples), beyond a
    /// loop of [`Estimator::angular_acceleration`]; either way sample `k` gets exactly the
    /// bits of [`Estimator::angular_acceleration`] on it.
    ///
    /// # Errors
    /// A [`ShapeError`] naming the slice whose length does not fit.
    pub fn angular_acceleration_batch(
        &self,
        readings: &[T],
        omegas: &[Vector3<T>],
        wdot: &mut [Vector3<T>],
    ) -> Result<(), ShapeError> {
        let n = self.sensors();
        let lengths = batch::Lengths {
            sensors: n,
            readings: readings.len(),
            omegas: omegas.len(),
            wdot: wdot.len(),
            force: 0,
        };
        lengths.wdot_rows(self.mode)?;
        with_fixed_size!(
            n,
            |N| self.fixed::<N>().gains().wdot_rows(readings, omegas, wdot),
            {
                let zero = Vector3::zeros();
                for (k, (sample, o)) in readings.chunks_exact(n).zip(wdot.iter_mut()).enumerate() {
                    *o = self.angular_acceleration(sample, omegas.get(k).unwrap_or(&zero));
                }
            }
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
        let n = self.sensors();
        let lengths = batch::Lengths {
            sensors: n,
            readings: readings.len(),
            omegas: omegas.len(),
            wdot: wdot.len(),
            force: force.len(),
        };
        lengths.estimate_rows(self.mode)?;
        if self.mode == Mode::GyroFree {
            return self.angular_acceleration_batch(readings, omegas, wdot);
        }
        with_fixed_size!(
            n,
            |N| self
                .fixed::<N>()
                .gains()
                .estimate_rows(readings, omegas, wdot, force),
            {
                for (((sample, w), wd), f) in readings
                    .chunks_exact(n)
                    .zip(omegas)
                    .zip(wdot.iter_mut())
                    .zip(force.iter_mut())
                {
                    (*wd, *f) = kernel::aided_estimate(
                        &self.wdot_gain,
                        &self.force_gain,
                        &self.wdot_centripetal,
                        &self.force_centripetal,
                        sample,
                        w,
                    );
                }
            }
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
        let n = self.sensors();
        let lengths = batch::Lengths {
            sensors: n,
            readings: readings.len(),
            omegas: omegas.map(<[T]>::len),
            wdot: wdot.each_ref().map(|w| w.len()),
            force: [0; 3],
        };
        let samples = lengths.wdot_columns(self.mode)?;
        with_fixed_size!(
            n,
            |N| self
                .fixed::<N>()
                .gains()
                .wdot_columns(readings, omegas, wdot),
            {
                let aided = self.mode == Mode::GyroAided;
                let [ox, oy, oz] = wdot;
                let mut sample = vec![T::zero(); n];
                for k in 0..samples {
                    for (i, a) in sample.iter_mut().enumerate() {
                        *a = readings[i * samples + k];
                    }
                    let w = if aided {
                        Vector3::new(omegas[0][k], omegas[1][k], omegas[2][k])
                    } else {
                        Vector3::zeros()
                    };
                    let wd = self.angular_acceleration(&sample, &w);
                    (ox[k], oy[k], oz[k]) = (wd.x, wd.y, wd.z);
                }
            }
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
        let n = self.sensors();
        let lengths = batch::Lengths {
            sensors: n,
            readings: readings.len(),
            omegas: omegas.map(<[T]>::len),
            wdot: wdot.each_ref().map(|w| w.len()),
            force: force.each_ref().map(|f| f.len()),
        };
        let samples = lengths.estimate_columns(self.mode)?;
        if self.mode == Mode::GyroFree {
            return self.angular_acceleration_batch_soa(readings, omegas, wdot);
        }
        with_fixed_size!(
            n,
            |N| self
                .fixed::<N>()
                .gains()
                .estimate_columns(readings, omegas, wdot, force),
            {
                let [dx, dy, dz] = wdot;
                let [fx, fy, fz] = force;
                for k in 0..samples {
                    let (wd, f) = kernel::aided_estimate_by(
                        &self.wdot_gain,
                        &self.force_gain,
                        &self.wdot_centripetal,
                        &self.force_centripetal,
                        |i| readings[i * samples + k],
                        &Vector3::new(omegas[0][k], omegas[1][k], omegas[2][k]),
                    );
                    (dx[k], dy[k], dz[k]) = (wd.x, wd.y, wd.z);
                    (fx[k], fy[k], fz[k]) = (f.x, f.y, f.z);
                }
            }
        );
        Ok(())
    }

    /// The same estimator in another scalar type (e.g. `f32` for a microcontroller).
    pub fn cast<U: RealField + Copy + SupersetOf<T>>(&self) -> Estimator<U> {
        let cast = |v: &[T]| v.iter().map(|&x| nalgebra::convert(x)).collect();
        Estimator {
            mode: self.mode,
            wdot_gain: cast(&self.wdot_gain),
            force_gain: cast(&self.force_gain),
            wdot_centripetal: self.wdot_centripetal.cast(),
            force_centripetal: self.force_centripetal.cast(),
        }
    }

    /// The same gains in the heap-free form of `N` sensors, for firmware. Its outputs are
    /// bit-identical to this estimator's.
    ///
    /// # Errors
    /// A [`ShapeError`] (`sensors`) when the estimator has another number of sensors than `N`.
    pub fn to_fixed<const N: usize>(&self) -> Result<FixedEstimator<T, N>, ShapeError> {
        ShapeError::check("sensors", N, self.sensors())?;
        let force = (self.mode == Mode::GyroAided)
            .then(|| SMatrix::<T, 3, N>::from_column_slice(&self.force_gain));
        FixedEstimator::from_gains(
            self.mode,
            SMatrix::<T, 3, N>::from_column_slice(&self.wdot_gain),
            force,
            self.wdot_centripetal,
            self.force_centripetal,
        )
        .map_err(|_| ShapeError::new("sensors", N, self.sensors()))
    }
}

impl<T: RealField + Copy, const N: usize> From<FixedEstimator<T, N>> for Estimator<T> {
    fn from(f: FixedEstimator<T, N>) -> Self {
        Estimator {
            mode: f.mode(),
            wdot_gain: f.wdot_gain().as_slice().to_vec(),
            force_gain: f
                .force_gain()
                .map(|g| g.as_slice().to_vec())
                .unwrap_or_default(),
            wdot_centripetal: *f.wdot_centripetal_gain(),
            force_centripetal: *f.force_centripetal_gain(),
        }
    }
}

impl<T: RealField + Copy> AngularAccelSolver for Estimator<T> {
    type Scalar = T;
    fn sensors(&self) -> usize {
        Estimator::sensors(self)
    }
    fn mode(&self) -> Mode {
        self.mode
    }
    #[inline(always)]
    fn solve(&self, readings: &[T], omega: &Vector3<T>) -> Vector3<T> {
        self.angular_acceleration(readings, omega)
    }
}
