//! Batches: many samples per call into plain caller-provided slices, shapes checked once
//! (the public methods are on [`super::Estimator`]).
//!
//! # Layouts
//!
//! * **Rows** (`…_batch`): the readings of a sample one after the other, `N` per sample
//!   (`readings[k N + i]` is `A_{i+1}` of sample `k`), the gyro rates as `[Vector3<T>]`, the
//!   outputs as `[Vector3<T>]`.
//! * **Columns** (`…_batch_soa`, structure of arrays): one slice per sensor, back to back
//!   (`readings[i S + k]`), the rates and outputs as three slices of `x`, `y` and `z`.
//!
//! # What the loop compiles to
//!
//! Each sample runs the per-sample kernel (`kernel.rs`) with the sensor count a constant, so
//! the loop over the sensors is unrolled and the compiler vectorises across samples: every
//! SIMD lane is one sample, doing exactly the operations of the per-sample path in the same
//! order. A batch is therefore bit-identical to calling the per-sample method on each sample,
//! for both layouts, both scalar types and both estimators (tested). With `std` the loops run
//! inside the run-time dispatch of `simd.rs`, inlined into its copy for each instruction set:
//! the rows on AVX-512 where the processor has it (16 samples per iteration in `f32`, 8 in
//! `f64`), else AVX2 (8 and 4), else the SSE2 baseline (4 and 2); the columns on AVX2 at most.
//! In rows the wide copies load their samples whole and transpose them into one register per
//! sensor with shuffles (and the outputs back), the SSE2 one gathers each sensor's readings
//! with scalar loads; in columns each sensor is one vector load.
//! The ω̇ + f columns go in blocks of one AVX2 register of samples through fixed-size arrays
//! (`estimate_columns_in`). See `docs/performance.md` for the ratios to the stream floor.

use super::Mode;
use super::kernel;
use super::simd::{Kernel, Width};
use crate::error::ShapeError;
use nalgebra::{RealField, SMatrix, Vector3};

/// The gains of an estimator of `N` sensors, `N` a constant: what the batch loops run on.
pub struct Gains<'a, T: RealField + Copy, const N: usize> {
    mode: Mode,
    wdot: &'a [[T; 3]; N],
    force: &'a [[T; 3]; N],
    wdot_centripetal: &'a SMatrix<T, 3, 6>,
    force_centripetal: &'a SMatrix<T, 3, 6>,
}

/// The number of samples in `len` readings of `n` sensors.
///
/// # Errors
/// A [`ShapeError`] (`readings`) unless `len` is a multiple of `n`.
pub(super) fn samples(n: usize, len: usize) -> Result<usize, ShapeError> {
    let samples = len.checked_div(n).unwrap_or(0);
    ShapeError::check(
        "readings (a multiple of the sensor count)",
        samples * n,
        len,
    )?;
    Ok(samples)
}

/// The gyro rates of `samples` samples: one per sample gyro-aided; none (or one per sample,
/// ignored) gyro-free.
///
/// # Errors
/// A [`ShapeError`] (`field`).
pub(super) fn check_rates(
    mode: Mode,
    field: &'static str,
    samples: usize,
    len: usize,
) -> Result<(), ShapeError> {
    if mode == Mode::GyroFree && len == 0 {
        return Ok(());
    }
    ShapeError::check(field, samples, len)
}

/// The force output of a batch: one per sample gyro-aided, none gyro-free.
///
/// # Errors
/// A [`ShapeError`] (`field`).
pub(super) fn check_force(
    mode: Mode,
    field: &'static str,
    samples: usize,
    len: usize,
) -> Result<(), ShapeError> {
    let expected = if mode == Mode::GyroAided { samples } else { 0 };
    ShapeError::check(field, expected, len)
}

/// Every slice of `slices` has `samples` entries.
///
/// # Errors
/// A [`ShapeError`] (`field`) naming the first that does not.
pub(super) fn check_each(
    field: &'static str,
    samples: usize,
    lens: [usize; 3],
) -> Result<(), ShapeError> {
    lens.iter()
        .try_for_each(|&len| ShapeError::check(field, samples, len))
}

/// The slice lengths of a batch call, checked in one order by every estimator (the first that
/// does not fit is the error).
#[derive(Clone, Copy)]
pub(super) struct Lengths<R, O> {
    /// Sensors of the estimator.
    pub sensors: usize,
    /// `readings.len()`.
    pub readings: usize,
    /// The rates' length(s).
    pub omegas: R,
    /// The ω̇ output's length(s).
    pub wdot: R,
    /// The force output's length(s).
    pub force: O,
}

impl Lengths<usize, usize> {
    /// `…_batch` (rows): the samples, the rates (one per sample, none gyro-free), `wdot`.
    ///
    /// # Errors
    /// A [`ShapeError`] naming the first slice that does not fit.
    pub(super) fn wdot_rows(self, mode: Mode) -> Result<usize, ShapeError> {
        let samples = samples(self.sensors, self.readings)?;
        check_rates(mode, "omegas (one per sample)", samples, self.omegas)?;
        ShapeError::check("wdot (one per sample)", samples, self.wdot)?;
        Ok(samples)
    }

    /// `estimate_batch` (rows): gyro-free the force must be empty and the rest is
    /// [`Self::wdot_rows`]; gyro-aided the rates and `wdot` have one entry per sample.
    ///
    /// # Errors
    /// A [`ShapeError`] naming the first slice that does not fit.
    pub(super) fn estimate_rows(self, mode: Mode) -> Result<usize, ShapeError> {
        let samples = samples(self.sensors, self.readings)?;
        check_force(
            mode,
            "force (one per sample gyro-aided, none gyro-free)",
            samples,
            self.force,
        )?;
        if mode == Mode::GyroFree {
            return self.wdot_rows(mode);
        }
        ShapeError::check("omegas (one per sample)", samples, self.omegas)?;
        ShapeError::check("wdot (one per sample)", samples, self.wdot)?;
        Ok(samples)
    }
}

impl Lengths<[usize; 3], [usize; 3]> {
    /// `…_batch_soa` (columns): the samples, the rates' x, y, z (one per sample, none
    /// gyro-free), `wdot`'s x, y, z.
    ///
    /// # Errors
    /// A [`ShapeError`] naming the first slice that does not fit.
    pub(super) fn wdot_columns(self, mode: Mode) -> Result<usize, ShapeError> {
        let samples = samples(self.sensors, self.readings)?;
        for len in self.omegas {
            check_rates(mode, "omegas (x, y, z: one per sample)", samples, len)?;
        }
        check_each("wdot (x, y, z: one per sample)", samples, self.wdot)?;
        Ok(samples)
    }

    /// `estimate_batch_soa` (columns), as [`Lengths::estimate_rows`] for three slices each.
    ///
    /// # Errors
    /// A [`ShapeError`] naming the first slice that does not fit.
    pub(super) fn estimate_columns(self, mode: Mode) -> Result<usize, ShapeError> {
        let samples = samples(self.sensors, self.readings)?;
        for len in self.force {
            check_force(
                mode,
                "force (x, y, z: one per sample gyro-aided, none gyro-free)",
                samples,
                len,
            )?;
        }
        if mode == Mode::GyroFree {
            return self.wdot_columns(mode);
        }
        check_each("omegas (x, y, z: one per sample)", samples, self.omegas)?;
        check_each("wdot (x, y, z: one per sample)", samples, self.wdot)?;
        Ok(samples)
    }
}

impl<T: RealField + Copy, const N: usize> Gains<'_, T, N> {
    fn centripetal(&self) -> Option<&SMatrix<T, 3, 6>> {
        (self.mode == Mode::GyroAided).then_some(self.wdot_centripetal)
    }

    /// ω̇ and f of `L` samples of a gyro-aided estimator: readings `a[i][j]` (sensor `i`,
    /// sample `j`), rates `w[c][j]` (component `c`). Each sample runs the per-sample kernel,
    /// so the same bits.
    #[inline(always)]
    fn estimate_block<const L: usize>(
        &self,
        gains: &BlockGains<T, N, L>,
        a: &[[T; L]; N],
        w: &[[T; L]; 3],
    ) -> ([[T; L]; 3], [[T; L]; 3]) {
        let (mut wdot, mut force) = ([[T::zero(); L]; 3], [[T::zero(); L]; 3]);
        for j in 0..L {
            let (wd, f) = kernel::aided_estimate_with(
                N,
                |i| core::array::from_fn(|c| gains.wdot[i][c][j]),
                |i| core::array::from_fn(|c| gains.force[i][c][j]),
                self.wdot_centripetal,
                self.force_centripetal,
                |i| a[i][j],
                &Vector3::new(w[0][j], w[1][j], w[2][j]),
            );
            (wdot[0][j], wdot[1][j], wdot[2][j]) = (wd.x, wd.y, wd.z);
            (force[0][j], force[1][j], force[2][j]) = (f.x, f.y, f.z);
        }
        (wdot, force)
    }

    /// ω̇ of every sample, rows. Shapes checked by the caller: `readings` `N` per sample,
    /// `omegas` one per sample gyro-aided, `out` one per sample.
    #[inline(always)]
    pub(super) fn wdot_rows(&self, readings: &[T], omegas: &[Vector3<T>], out: &mut [Vector3<T>]) {
        let (samples, _) = readings.as_chunks::<N>();
        let gain = self.wdot.as_flattened();
        match self.centripetal() {
            None => {
                let zero = Vector3::zeros();
                for (a, o) in samples.iter().zip(out.iter_mut()) {
                    *o = kernel::angular_acceleration(gain, None, a, &zero);
                }
            }
            Some(kc) => {
                for ((a, w), o) in samples.iter().zip(omegas).zip(out.iter_mut()) {
                    *o = kernel::angular_acceleration(gain, Some(kc), a, w);
                }
            }
        }
    }

    /// ω̇ and f of every sample of a gyro-aided estimator, rows.
    #[inline(always)]
    pub(super) fn estimate_rows(
        &self,
        readings: &[T],
        omegas: &[Vector3<T>],
        wdot: &mut [Vector3<T>],
        force: &mut [Vector3<T>],
    ) {
        let (samples, _) = readings.as_chunks::<N>();
        for (((a, w), wd), f) in samples
            .iter()
            .zip(omegas)
            .zip(wdot.iter_mut())
            .zip(force.iter_mut())
        {
            (*wd, *f) = kernel::aided_estimate(
                self.wdot.as_flattened(),
                self.force.as_flattened(),
                self.wdot_centripetal,
                self.force_centripetal,
                a,
                w,
            );
        }
    }

    /// ω̇ of every sample, columns: `readings` `N` slices of `samples`, `omegas` three slices
    /// of `samples` gyro-aided, `out` three slices of `samples`.
    #[inline(always)]
    pub(super) fn wdot_columns(&self, readings: &[T], omegas: [&[T]; 3], out: [&mut [T]; 3]) {
        let samples = readings.len() / N;
        let columns: [&[T]; N] =
            core::array::from_fn(|i| &readings[i * samples..(i + 1) * samples]);
        let [ox, oy, oz] = out;
        let (ox, oy, oz) = (&mut ox[..samples], &mut oy[..samples], &mut oz[..samples]);
        let gain = self.wdot.as_flattened();
        match self.centripetal() {
            None => {
                for k in 0..samples {
                    let wd = kernel::accumulate_by(Vector3::zeros(), gain, |i| columns[i][k]);
                    (ox[k], oy[k], oz[k]) = (wd.x, wd.y, wd.z);
                }
            }
            Some(kc) => {
                let [wx, wy, wz] = omegas;
                let (wx, wy, wz) = (&wx[..samples], &wy[..samples], &wz[..samples]);
                for k in 0..samples {
                    let w = Vector3::new(wx[k], wy[k], wz[k]);
                    let init = kc * crate::model::centripetal_vector(&w);
                    let wd = kernel::accumulate_by(init, gain, |i| columns[i][k]);
                    (ox[k], oy[k], oz[k]) = (wd.x, wd.y, wd.z);
                }
            }
        }
    }

    /// ω̇ and f of every sample of a gyro-aided estimator, columns: in blocks of one register
    /// of samples on AVX2 and AVX-512, the baseline's loop on the baseline.
    #[inline(always)]
    pub(super) fn estimate_columns(
        &self,
        readings: &[T],
        omegas: [&[T]; 3],
        wdot: [&mut [T]; 3],
        force: [&mut [T]; 3],
        width: Width,
    ) {
        let lanes = match width {
            Width::Baseline => 0,
            Width::Avx2 => 32 / size_of::<T>(),
            Width::Avx512 => 64 / size_of::<T>(),
        };
        if lanes == 0 {
            let samples = readings.len() / N;
            let columns: [&[T]; N] =
                core::array::from_fn(|i| &readings[i * samples..(i + 1) * samples]);
            let [wx, wy, wz] = omegas;
            let [dx, dy, dz] = wdot;
            let [fx, fy, fz] = force;
            self.estimate_columns_into(
                &columns,
                [&wx[..samples], &wy[..samples], &wz[..samples]],
                &mut dx[..samples],
                &mut dy[..samples],
                &mut dz[..samples],
                &mut fx[..samples],
                &mut fy[..samples],
                &mut fz[..samples],
            );
        } else if lanes >= 16 {
            self.estimate_columns_in::<16>(readings, omegas, wdot, force);
        } else if lanes == 8 {
            self.estimate_columns_in::<8>(readings, omegas, wdot, force);
        } else {
            self.estimate_columns_in::<4>(readings, omegas, wdot, force);
        }
    }

    /// [`Self::estimate_columns`] in blocks of `L` samples: each block's readings and rates
    /// are copied into fixed-size arrays, run through [`Self::estimate_block`] and its outputs
    /// copied out, so that no output can overlap what the block reads; the tail goes sample
    /// by sample through the same kernel (the same bits).
    #[inline(always)]
    fn estimate_columns_in<const L: usize>(
        &self,
        readings: &[T],
        omegas: [&[T]; 3],
        wdot: [&mut [T]; 3],
        force: [&mut [T]; 3],
    ) {
        let samples = readings.len() / N;
        let full = samples - samples % L;
        let blocks: [&[[T; L]]; N] =
            core::array::from_fn(|i| readings[i * samples..i * samples + full].as_chunks::<L>().0);
        let rates: [&[[T; L]]; 3] = omegas.map(|w| w[..full].as_chunks::<L>().0);
        let [dx, dy, dz] = wdot;
        let [fx, fy, fz] = force;
        let outputs = dx[..full]
            .as_chunks_mut::<L>()
            .0
            .iter_mut()
            .zip(dy[..full].as_chunks_mut::<L>().0)
            .zip(dz[..full].as_chunks_mut::<L>().0)
            .zip(fx[..full].as_chunks_mut::<L>().0)
            .zip(fy[..full].as_chunks_mut::<L>().0)
            .zip(fz[..full].as_chunks_mut::<L>().0);
        let gains = BlockGains {
            wdot: self.wdot.map(|k| k.map(|g| [g; L])),
            force: self.force.map(|k| k.map(|g| [g; L])),
        };
        for (b, (((((ox, oy), oz), px), py), pz)) in outputs.enumerate() {
            let a: [[T; L]; N] = core::array::from_fn(|i| blocks[i][b]);
            let w: [[T; L]; 3] = core::array::from_fn(|c| rates[c][b]);
            let ([rx, ry, rz], [qx, qy, qz]) = self.estimate_block(&gains, &a, &w);
            (*ox, *oy, *oz, *px, *py, *pz) = (rx, ry, rz, qx, qy, qz);
        }
        for k in full..samples {
            let (wd, f) = kernel::aided_estimate_by(
                self.wdot.as_flattened(),
                self.force.as_flattened(),
                self.wdot_centripetal,
                self.force_centripetal,
                |i| readings[i * samples + k],
                &Vector3::new(omegas[0][k], omegas[1][k], omegas[2][k]),
            );
            (dx[k], dy[k], dz[k]) = (wd.x, wd.y, wd.z);
            (fx[k], fy[k], fz[k]) = (f.x, f.y, f.z);
        }
    }

    /// [`Self::estimate_columns`] on slices of one length, the six outputs separate `&mut`
    /// parameters: the compiler then knows that no output overlaps another or an input (with
    /// the outputs in arrays it gave up vectorising: 5× slower). The samples go in blocks of
    /// [`BLOCK`], each column's block a fixed-size array, so no index inside a block is
    /// checked; the tail goes one by one through the same kernel (the same bits). Out of
    /// line: the baseline's loop (inlined, the compiler vectorises it worse).
    #[inline(never)]
    #[allow(clippy::too_many_arguments)]
    fn estimate_columns_into(
        &self,
        columns: &[&[T]; N],
        [wx, wy, wz]: [&[T]; 3],
        dx: &mut [T],
        dy: &mut [T],
        dz: &mut [T],
        fx: &mut [T],
        fy: &mut [T],
        fz: &mut [T],
    ) {
        let n = dx.len();
        let full = n - n % BLOCK;
        let sample = |k: usize| {
            kernel::aided_estimate_by(
                self.wdot.as_flattened(),
                self.force.as_flattened(),
                self.wdot_centripetal,
                self.force_centripetal,
                |i| columns[i][k],
                &Vector3::new(wx[k], wy[k], wz[k]),
            )
        };
        let blocks: [&[[T; BLOCK]]; N] =
            core::array::from_fn(|i| columns[i][..full].as_chunks::<BLOCK>().0);
        let (bx, by, bz) = (
            wx[..full].as_chunks::<BLOCK>().0,
            wy[..full].as_chunks::<BLOCK>().0,
            wz[..full].as_chunks::<BLOCK>().0,
        );
        let outputs = dx[..full]
            .as_chunks_mut::<BLOCK>()
            .0
            .iter_mut()
            .zip(dy[..full].as_chunks_mut::<BLOCK>().0)
            .zip(dz[..full].as_chunks_mut::<BLOCK>().0)
            .zip(fx[..full].as_chunks_mut::<BLOCK>().0)
            .zip(fy[..full].as_chunks_mut::<BLOCK>().0)
            .zip(fz[..full].as_chunks_mut::<BLOCK>().0);
        for (b, (((((ox, oy), oz), px), py), pz)) in outputs.enumerate() {
            let a: [&[T; BLOCK]; N] = core::array::from_fn(|i| &blocks[i][b]);
            let (wbx, wby, wbz) = (&bx[b], &by[b], &bz[b]);
            for j in 0..BLOCK {
                let (wd, f) = kernel::aided_estimate_by(
                    self.wdot.as_flattened(),
                    self.force.as_flattened(),
                    self.wdot_centripetal,
                    self.force_centripetal,
                    |i| a[i][j],
                    &Vector3::new(wbx[j], wby[j], wbz[j]),
                );
                (ox[j], oy[j], oz[j]) = (wd.x, wd.y, wd.z);
                (px[j], py[j], pz[j]) = (f.x, f.y, f.z);
            }
        }
        for k in full..n {
            let (wd, f) = sample(k);
            (dx[k], dy[k], dz[k]) = (wd.x, wd.y, wd.z);
            (fx[k], fy[k], fz[k]) = (f.x, f.y, f.z);
        }
    }
}

/// The gains of a block of `L` samples: each gain once per lane, so that the block multiplies
/// whole registers of gains rather than broadcasting each one again.
struct BlockGains<T, const N: usize, const L: usize> {
    wdot: [[[T; L]; 3]; N],
    force: [[[T; L]; 3]; N],
}

/// The gains of an estimator of any sensor count, as the batch loops borrow them.
pub struct GainSlices<'a, T: RealField + Copy> {
    /// Gyro-free or gyro-aided.
    pub mode: Mode,
    /// One ω̇ column per sensor.
    pub wdot: &'a [[T; 3]],
    /// One force column per sensor (zero gyro-free).
    pub force: &'a [[T; 3]],
    /// `−K C` of ω̇.
    pub wdot_centripetal: &'a SMatrix<T, 3, 6>,
    /// `−K_f C`.
    pub force_centripetal: &'a SMatrix<T, 3, 6>,
}

impl<'a, T: RealField + Copy> GainSlices<'a, T> {
    /// The same gains with the sensor count the constant `N`, `None` for another count.
    #[inline(always)]
    pub fn fixed<const N: usize>(&self) -> Option<Gains<'a, T, N>> {
        Some(Gains {
            mode: self.mode,
            wdot: self.wdot.try_into().ok()?,
            force: self.force.try_into().ok()?,
            wdot_centripetal: self.wdot_centripetal,
            force_centripetal: self.force_centripetal,
        })
    }
}

/// One batch call, its slices checked ([`Lengths`]): what [`Job::fixed`] runs with the
/// sensor count a constant and [`Job::general`] for any count.
pub enum Job<'a, T> {
    /// `angular_acceleration_batch`.
    WdotRows {
        /// N readings per sample.
        readings: &'a [T],
        /// One rate per sample gyro-aided (gyro-free: any).
        omegas: &'a [Vector3<T>],
        /// One output per sample.
        wdot: &'a mut [Vector3<T>],
    },
    /// `estimate_batch` gyro-aided.
    EstimateRows {
        /// N readings per sample.
        readings: &'a [T],
        /// One rate per sample.
        omegas: &'a [Vector3<T>],
        /// One ω̇ per sample.
        wdot: &'a mut [Vector3<T>],
        /// One f per sample.
        force: &'a mut [Vector3<T>],
    },
    /// `angular_acceleration_batch_soa`.
    WdotColumns {
        /// Samples per column.
        samples: usize,
        /// N columns of `samples` readings.
        readings: &'a [T],
        /// The rates' x, y, z gyro-aided (gyro-free: any).
        omegas: [&'a [T]; 3],
        /// ω̇'s x, y, z.
        wdot: [&'a mut [T]; 3],
    },
    /// `estimate_batch_soa` gyro-aided.
    EstimateColumns {
        /// Samples per column.
        samples: usize,
        /// N columns of `samples` readings.
        readings: &'a [T],
        /// The rates' x, y, z.
        omegas: [&'a [T]; 3],
        /// ω̇'s x, y, z.
        wdot: [&'a mut [T]; 3],
        /// f's x, y, z.
        force: [&'a mut [T]; 3],
    },
}

impl<T: RealField + Copy> Job<'_, T> {
    /// Run the job with the sensor count the constant `N`, compiled for registers of `width`.
    #[inline(always)]
    pub(super) fn fixed<const N: usize>(self, gains: &Gains<'_, T, N>, width: Width) {
        match self {
            Job::WdotRows {
                readings,
                omegas,
                wdot,
            } => gains.wdot_rows(readings, omegas, wdot),
            Job::EstimateRows {
                readings,
                omegas,
                wdot,
                force,
            } => gains.estimate_rows(readings, omegas, wdot, force),
            Job::WdotColumns {
                readings,
                omegas,
                wdot,
                ..
            } => gains.wdot_columns(readings, omegas, wdot),
            Job::EstimateColumns {
                readings,
                omegas,
                wdot,
                force,
                ..
            } => gains.estimate_columns(readings, omegas, wdot, force, width),
        }
    }

    /// Run the job for a sensor count that is not a constant: a loop of the per-sample
    /// kernels (the same operations in the same order as [`Job::fixed`], so the same bits).
    #[cfg(feature = "std")]
    pub fn general(self, gains: &GainSlices<'_, T>) {
        let wdot_gain = gains.wdot.as_flattened();
        let force_gain = gains.force.as_flattened();
        let n = gains.wdot.len();
        let aided = gains.mode == Mode::GyroAided;
        let centripetal = aided.then_some(gains.wdot_centripetal);
        match self {
            Job::WdotRows {
                readings,
                omegas,
                wdot,
            } => {
                let zero = Vector3::zeros();
                for (k, (sample, o)) in readings.chunks_exact(n).zip(wdot.iter_mut()).enumerate() {
                    let w = omegas.get(k).unwrap_or(&zero);
                    *o = kernel::angular_acceleration(wdot_gain, centripetal, sample, w);
                }
            }
            Job::EstimateRows {
                readings,
                omegas,
                wdot,
                force,
            } => {
                for (((sample, w), wd), f) in readings
                    .chunks_exact(n)
                    .zip(omegas)
                    .zip(wdot.iter_mut())
                    .zip(force.iter_mut())
                {
                    (*wd, *f) = kernel::aided_estimate(
                        wdot_gain,
                        force_gain,
                        gains.wdot_centripetal,
                        gains.force_centripetal,
                        sample,
                        w,
                    );
                }
            }
            Job::WdotColumns {
                samples,
                readings,
                omegas,
                wdot,
            } => {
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
                    let wd = kernel::angular_acceleration(wdot_gain, centripetal, &sample, &w);
                    (ox[k], oy[k], oz[k]) = (wd.x, wd.y, wd.z);
                }
            }
            Job::EstimateColumns {
                samples,
                readings,
                omegas,
                wdot,
                force,
            } => {
                let [dx, dy, dz] = wdot;
                let [fx, fy, fz] = force;
                for k in 0..samples {
                    let (wd, f) = kernel::aided_estimate_by(
                        wdot_gain,
                        force_gain,
                        gains.wdot_centripetal,
                        gains.force_centripetal,
                        |i| readings[i * samples + k],
                        &Vector3::new(omegas[0][k], omegas[1][k], omegas[2][k]),
                    );
                    (dx[k], dy[k], dz[k]) = (wd.x, wd.y, wd.z);
                    (fx[k], fy[k], fz[k]) = (f.x, f.y, f.z);
                }
            }
        }
    }
}

/// A [`Job`] with the gains of `N` sensors: the loop [`super::simd::dispatch`] compiles for
/// each instruction set.
pub struct FixedJob<'a, 'g, T: RealField + Copy, const N: usize> {
    /// The slices.
    pub job: Job<'a, T>,
    /// The gains.
    pub gains: Gains<'g, T, N>,
}

impl<T: RealField + Copy, const N: usize> Kernel for FixedJob<'_, '_, T, N> {
    /// The rows: AVX-512 runs their transposes in fewer shuffles and their arithmetic in half
    /// the instructions. The columns need no transpose and measured slower on it.
    #[inline(always)]
    fn avx512(&self) -> bool {
        matches!(self.job, Job::WdotRows { .. } | Job::EstimateRows { .. })
    }

    #[inline(always)]
    fn run(self, width: Width) {
        self.job.fixed(&self.gains, width);
    }
}

/// Run `$fixed` with `$n` as the const generic `$N` when `$n` is at most 16, else `$general`.
#[cfg(feature = "std")]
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
#[cfg(feature = "std")]
pub(super) use with_fixed_size;

/// Samples per block of the column kernels: one SSE vector of f32, two of f64 (measured best
/// of 4 and 8 in `benches/batch.rs`).
const BLOCK: usize = 4;

#[cfg(all(test, feature = "design"))]
mod tests {
    use crate::array::{Accelerometer, Layout, config1, config2, tetrahedron};
    use crate::design::{AccelNoise, Design, DesignOptions};
    use crate::solve::{BatchSimd, DynEstimator, FixedEstimator, Mode, batch_simd, set_batch_simd};
    use nalgebra::{RealField, Vector3};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use simba::scalar::SupersetOf;

    /// Samples per batch: not a multiple of any vector width, so the loops' tails run too.
    const SAMPLES: usize = 37;

    fn bits<T: RealField + Copy>(v: &Vector3<T>) -> [u64; 3] {
        v.map(crate::stream::to_f64)
            .into_iter()
            .map(|x| x.to_bits())
            .collect::<Vec<_>>()
            .try_into()
            .unwrap()
    }

    fn assert_bits<T: RealField + Copy>(what: &str, got: &[Vector3<T>], want: &[Vector3<T>]) {
        assert_eq!(got.len(), want.len(), "{what}");
        for (k, (g, w)) in got.iter().zip(want).enumerate() {
            assert_eq!(bits(g), bits(w), "{what}: sample {k}: {g} against {w}");
        }
    }

    /// The rows of `v` as three columns.
    fn columns<T: Copy>(v: &[Vector3<T>]) -> [Vec<T>; 3] {
        core::array::from_fn(|c| v.iter().map(|w| w[c]).collect())
    }

    fn from_columns<T: RealField + Copy>(c: &[Vec<T>; 3]) -> Vec<Vector3<T>> {
        (0..c[0].len())
            .map(|k| Vector3::new(c[0][k], c[1][k], c[2][k]))
            .collect()
    }

    /// `count` random samples for `heap` (readings ±50 m/s², rates ±10 rad/s) and what its
    /// per-sample methods give for each: ω̇, and f gyro-aided (empty gyro-free).
    struct Truth<T: RealField> {
        readings: Vec<T>,
        omegas: Vec<Vector3<T>>,
        wdot: Vec<Vector3<T>>,
        force: Vec<Vector3<T>>,
    }

    fn truth<T: RealField + Copy>(
        heap: &DynEstimator<T>,
        count: usize,
        rng: &mut ChaCha8Rng,
    ) -> Truth<T> {
        let readings: Vec<T> = (0..heap.sensors() * count)
            .map(|_| nalgebra::convert(rng.random_range(-50.0..50.0)))
            .collect();
        let omegas: Vec<Vector3<T>> = (0..count)
            .map(|_| Vector3::from_fn(|_, _| nalgebra::convert(rng.random_range(-10.0..10.0))))
            .collect();
        let samples = || readings.chunks_exact(heap.sensors()).zip(&omegas);
        let wdot = samples()
            .map(|(a, w)| heap.angular_acceleration(a, w))
            .collect();
        let force = if heap.mode() == Mode::GyroAided {
            samples()
                .map(|(a, w)| heap.estimate(a, w).force.unwrap())
                .collect()
        } else {
            Vec::new()
        };
        Truth {
            readings,
            omegas,
            wdot,
            force,
        }
    }

    /// Every batch method of `heap` (and of its fixed form when `N` fits) against the
    /// per-sample methods, bit for bit, in rows and in columns.
    fn check<T: RealField + Copy, const N: usize>(heap: &DynEstimator<T>, rng: &mut ChaCha8Rng) {
        let n = heap.sensors();
        let aided = heap.mode() == Mode::GyroAided;
        let Truth {
            readings,
            omegas,
            wdot: want,
            force: want_force,
        } = truth(heap, SAMPLES, rng);
        let samples: Vec<&[T]> = readings.chunks_exact(n).collect();
        // sensor-major copy of the readings, and the rates as columns
        let soa: Vec<T> = (0..n)
            .flat_map(|i| samples.iter().map(move |a| a[i]))
            .collect();
        let w_cols = columns(&omegas);
        let w_soa: [&[T]; 3] = [&w_cols[0], &w_cols[1], &w_cols[2]];
        let what = format!("{} sensors, {}", n, heap.mode());

        let mut out = vec![Vector3::zeros(); SAMPLES];
        let mut force = vec![Vector3::zeros(); if aided { SAMPLES } else { 0 }];
        heap.angular_acceleration_batch(&readings, &omegas, &mut out)
            .unwrap();
        assert_bits(&format!("{what}: heap rows"), &out, &want);
        if !aided {
            // the rates are optional gyro-free
            heap.angular_acceleration_batch(&readings, &[], &mut out)
                .unwrap();
            assert_bits(&format!("{what}: heap rows, no rates"), &out, &want);
        }
        heap.estimate_batch(&readings, &omegas, &mut out, &mut force)
            .unwrap();
        assert_bits(&format!("{what}: heap estimate rows"), &out, &want);
        assert_bits(
            &format!("{what}: heap estimate rows, force"),
            &force,
            &want_force,
        );

        let mut o = [
            vec![T::zero(); SAMPLES],
            vec![T::zero(); SAMPLES],
            vec![T::zero(); SAMPLES],
        ];
        let fs = if aided { SAMPLES } else { 0 };
        let mut f = [
            vec![T::zero(); fs],
            vec![T::zero(); fs],
            vec![T::zero(); fs],
        ];
        {
            let [ox, oy, oz] = &mut o;
            heap.angular_acceleration_batch_soa(&soa, w_soa, [ox, oy, oz])
                .unwrap();
        }
        assert_bits(&format!("{what}: heap columns"), &from_columns(&o), &want);
        {
            let [ox, oy, oz] = &mut o;
            let [fx, fy, fz] = &mut f;
            heap.estimate_batch_soa(&soa, w_soa, [ox, oy, oz], [fx, fy, fz])
                .unwrap();
        }
        assert_bits(
            &format!("{what}: heap estimate columns"),
            &from_columns(&o),
            &want,
        );
        if aided {
            assert_bits(
                &format!("{what}: heap estimate columns, force"),
                &from_columns(&f),
                &want_force,
            );
        }

        if N != n {
            return;
        }
        let fixed: FixedEstimator<T, N> = heap.to_fixed().unwrap();
        fixed
            .angular_acceleration_batch(&readings, &omegas, &mut out)
            .unwrap();
        assert_bits(&format!("{what}: fixed rows"), &out, &want);
        fixed
            .estimate_batch(&readings, &omegas, &mut out, &mut force)
            .unwrap();
        assert_bits(&format!("{what}: fixed estimate rows"), &out, &want);
        assert_bits(
            &format!("{what}: fixed estimate rows, force"),
            &force,
            &want_force,
        );
        {
            let [ox, oy, oz] = &mut o;
            let [fx, fy, fz] = &mut f;
            fixed
                .estimate_batch_soa(&soa, w_soa, [ox, oy, oz], [fx, fy, fz])
                .unwrap();
        }
        assert_bits(
            &format!("{what}: fixed estimate columns"),
            &from_columns(&o),
            &want,
        );
        if aided {
            assert_bits(
                &format!("{what}: fixed estimate columns, force"),
                &from_columns(&f),
                &want_force,
            );
        }
        {
            let [ox, oy, oz] = &mut o;
            fixed
                .angular_acceleration_batch_soa(&soa, w_soa, [ox, oy, oz])
                .unwrap();
        }
        assert_bits(&format!("{what}: fixed columns"), &from_columns(&o), &want);
        // and the fixed per-sample path is the heap one (the existing guarantee)
        for (a, w) in samples.iter().zip(&omegas) {
            let a: &[T; N] = (*a).try_into().unwrap();
            assert_eq!(
                bits(&fixed.angular_acceleration(a, w)),
                bits(&heap.angular_acceleration(a, w))
            );
        }
    }

    fn both<const N: usize>(e: &DynEstimator<f64>, rng: &mut ChaCha8Rng)
    where
        f32: SupersetOf<f64>,
    {
        check::<f64, N>(e, rng);
        check::<f32, N>(&e.cast::<f32>(), rng);
    }

    fn design(layout: &Layout, mode: Mode) -> Option<DynEstimator<f64>> {
        Design::new(
            layout,
            &AccelNoise::default(),
            mode,
            &DesignOptions::default(),
        )
        .ok()
        .map(Design::into_estimator)
    }

    #[test]
    fn batches_are_the_per_sample_estimates_bit_for_bit() {
        // the instruction sets the processor has, then at most AVX2 (what a processor without
        // AVX-512 runs), then the baseline a processor without AVX2 runs (the setting is
        // process-wide; all give the same bits, so other tests running meanwhile are
        // unaffected)
        for simd in [BatchSimd::Detected, BatchSimd::Avx2, BatchSimd::Baseline] {
            set_batch_simd(simd);
            assert_eq!(batch_simd(), simd);
            every_batch_against_the_per_sample_calls();
            row_batches_from_every_start();
        }
        set_batch_simd(BatchSimd::Detected);
    }

    /// Row batches from every sample of a buffer (every offset of the vector loops' loads from
    /// a cache line), some shorter than one register of samples.
    fn row_batches_from_every_start() {
        let mut rng = ChaCha8Rng::seed_from_u64(0x5a17);
        for mode in [Mode::GyroFree, Mode::GyroAided] {
            let twelve = design(&tetrahedron(0.1).unwrap(), mode).unwrap();
            starts::<f64, 12>(&twelve, &mut rng);
            starts::<f32, 12>(&twelve.cast(), &mut rng);
            if let Some(six) = design(&config2(0.05).unwrap(), mode) {
                starts::<f64, 6>(&six, &mut rng);
                starts::<f32, 6>(&six.cast(), &mut rng);
            }
        }
    }

    /// The row batches of `heap` and its fixed form on `[start, start + len)` of one buffer,
    /// for every start of the first 16 samples (every offset of a sample from a 64-byte
    /// boundary), against the per-sample calls.
    fn starts<T: RealField + Copy, const N: usize>(heap: &DynEstimator<T>, rng: &mut ChaCha8Rng) {
        const BUFFER: usize = 64;
        let fixed: FixedEstimator<T, N> = heap.to_fixed().unwrap();
        let aided = heap.mode() == Mode::GyroAided;
        let Truth {
            readings,
            omegas,
            wdot: want,
            force: want_force,
        } = truth(heap, BUFFER, rng);
        for start in 0..16 {
            for len in [0, 1, 2, 5, 17, BUFFER - 16] {
                let what = format!("{N} sensors, {}, from {start}, {len}", heap.mode());
                let (a, w) = (
                    &readings[start * N..(start + len) * N],
                    &omegas[start..][..len],
                );
                let want = &want[start..][..len];
                let rates = if aided { w } else { &[] };
                let mut out = vec![Vector3::zeros(); len];
                fixed
                    .angular_acceleration_batch(a, rates, &mut out)
                    .unwrap();
                assert_bits(&format!("{what}: fixed rows"), &out, want);
                heap.angular_acceleration_batch(a, rates, &mut out).unwrap();
                assert_bits(&format!("{what}: heap rows"), &out, want);
                if aided {
                    let want_force = &want_force[start..][..len];
                    let mut force = vec![Vector3::zeros(); len];
                    fixed.estimate_batch(a, w, &mut out, &mut force).unwrap();
                    assert_bits(&format!("{what}: fixed estimate rows"), &out, want);
                    assert_bits(&format!("{what}: fixed force rows"), &force, want_force);
                    heap.estimate_batch(a, w, &mut out, &mut force).unwrap();
                    assert_bits(&format!("{what}: heap estimate rows"), &out, want);
                    assert_bits(&format!("{what}: heap force rows"), &force, want_force);
                }
            }
        }
    }

    fn every_batch_against_the_per_sample_calls() {
        let mut rng = ChaCha8Rng::seed_from_u64(0xba7c4);
        for mode in [Mode::GyroFree, Mode::GyroAided] {
            for layout in [config1(0.05).unwrap(), config2(0.05).unwrap()] {
                if let Some(e) = design(&layout, mode) {
                    both::<6>(&e, &mut rng);
                }
            }
            both::<12>(&design(&tetrahedron(0.1).unwrap(), mode).unwrap(), &mut rng);
            // beyond the fixed kernels: the heap loop
            let sensors = (0..20)
                .map(|i| {
                    let a = f64::from(i);
                    let p = Vector3::new((1.3 * a).cos(), (0.7 * a).sin(), (0.3 * a).cos()) * 0.2;
                    let u = Vector3::new((2.1 * a).sin(), (1.1 * a).cos(), 1.0);
                    Accelerometer::new(p, u).unwrap()
                })
                .collect();
            let wide = Layout::new(sensors).unwrap();
            both::<20>(&design(&wide, mode).unwrap(), &mut rng);
        }
    }
}
