//! The one apply kernel of the run-time estimators, shared by [`super::Estimator`] and
//! [`super::FixedEstimator`] so that both give bit-identical results.
//!
//! Gains are stored column-major, three scalars per sensor (`[k_x, k_y, k_z]` of sensor 0,
//! then sensor 1, ...), the memory layout of a 3×N nalgebra matrix.

use crate::model::centripetal_vector;
use nalgebra::{RealField, SMatrix, Vector3};

/// `init + Σ_i k_i A_i` over the 3-vectors `k_i` in `gain` (3N scalars) and the readings
/// `A_i`, accumulated in reading order.
#[inline(always)]
pub(super) fn accumulate<T: RealField + Copy>(
    init: Vector3<T>,
    gain: &[T],
    readings: &[T],
) -> Vector3<T> {
    let (mut x, mut y, mut z) = (init.x, init.y, init.z);
    for (k, &a) in gain.chunks_exact(3).zip(readings) {
        x += k[0] * a;
        y += k[1] * a;
        z += k[2] * a;
    }
    Vector3::new(x, y, z)
}

/// [`accumulate`] with reading `A_i` given by `reading(i)`, `i < gain.len() / 3` (the
/// batches in columns): the same operations in the same order, so the same bits.
#[inline(always)]
pub(super) fn accumulate_by<T: RealField + Copy>(
    init: Vector3<T>,
    gain: &[T],
    reading: impl Fn(usize) -> T,
) -> Vector3<T> {
    let (mut x, mut y, mut z) = (init.x, init.y, init.z);
    for (i, k) in gain.chunks_exact(3).enumerate() {
        let a = reading(i);
        x += k[0] * a;
        y += k[1] * a;
        z += k[2] * a;
    }
    Vector3::new(x, y, z)
}

/// ω̇ = `K A` (+ `K_c w(ω)` gyro-aided, added first, as in [`aided_estimate`], so that both
/// give the same bits).
#[inline(always)]
pub(super) fn angular_acceleration<T: RealField + Copy>(
    wdot_gain: &[T],
    wdot_centripetal: Option<&SMatrix<T, 3, 6>>,
    readings: &[T],
    omega: &Vector3<T>,
) -> Vector3<T> {
    assert_eq!(
        readings.len() * 3,
        wdot_gain.len(),
        "one reading per sensor"
    );
    let init = match wdot_centripetal {
        Some(kc) => kc * centripetal_vector(omega),
        None => Vector3::zeros(),
    };
    accumulate(init, wdot_gain, readings)
}

/// ω̇ and f of a gyro-aided estimator in one pass over the readings, `w(ω)` once.
#[inline(always)]
pub(super) fn aided_estimate<T: RealField + Copy>(
    wdot_gain: &[T],
    force_gain: &[T],
    wdot_centripetal: &SMatrix<T, 3, 6>,
    force_centripetal: &SMatrix<T, 3, 6>,
    readings: &[T],
    omega: &Vector3<T>,
) -> (Vector3<T>, Vector3<T>) {
    assert_eq!(
        readings.len() * 3,
        wdot_gain.len(),
        "one reading per sensor"
    );
    let w = centripetal_vector(omega);
    let mut wd = wdot_centripetal * w;
    let mut f = force_centripetal * w;
    for ((kw, kf), &a) in wdot_gain
        .chunks_exact(3)
        .zip(force_gain.chunks_exact(3))
        .zip(readings)
    {
        wd.x += kw[0] * a;
        wd.y += kw[1] * a;
        wd.z += kw[2] * a;
        f.x += kf[0] * a;
        f.y += kf[1] * a;
        f.z += kf[2] * a;
    }
    (wd, f)
}

/// [`aided_estimate`] with reading `A_i` given by `reading(i)`, `i < wdot_gain.len() / 3`
/// (the batches in columns): the same operations in the same order, so the same bits.
#[inline(always)]
pub(super) fn aided_estimate_by<T: RealField + Copy>(
    wdot_gain: &[T],
    force_gain: &[T],
    wdot_centripetal: &SMatrix<T, 3, 6>,
    force_centripetal: &SMatrix<T, 3, 6>,
    reading: impl Fn(usize) -> T,
    omega: &Vector3<T>,
) -> (Vector3<T>, Vector3<T>) {
    let (kw, _) = wdot_gain.as_chunks::<3>();
    let (kf, _) = force_gain.as_chunks::<3>();
    // `n` no longer than either, so that neither index is checked in the loop
    aided_estimate_with(
        kw.len().min(kf.len()),
        |i| kw[i],
        |i| kf[i],
        wdot_centripetal,
        force_centripetal,
        reading,
        omega,
    )
}

/// [`aided_estimate_by`] over `n` sensors with the gains of sensor `i` given by
/// `wdot_gain(i)` and `force_gain(i)` (the column blocks, whose gains are held once per lane):
/// the same operations in the same order, so the same bits.
#[inline(always)]
pub(super) fn aided_estimate_with<T: RealField + Copy>(
    n: usize,
    wdot_gain: impl Fn(usize) -> [T; 3],
    force_gain: impl Fn(usize) -> [T; 3],
    wdot_centripetal: &SMatrix<T, 3, 6>,
    force_centripetal: &SMatrix<T, 3, 6>,
    reading: impl Fn(usize) -> T,
    omega: &Vector3<T>,
) -> (Vector3<T>, Vector3<T>) {
    let w = centripetal_vector(omega);
    let mut wd = wdot_centripetal * w;
    let mut f = force_centripetal * w;
    for i in 0..n {
        let (kw, kf, a) = (wdot_gain(i), force_gain(i), reading(i));
        wd.x += kw[0] * a;
        wd.y += kw[1] * a;
        wd.z += kw[2] * a;
        f.x += kf[0] * a;
        f.y += kf[1] * a;
        f.z += kf[2] * a;
    }
    (wd, f)
}
