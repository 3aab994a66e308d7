//! A calibration applied at run time (`docs/calibration.md` §10): the scale and bias of each
//! accelerometer undone ([`AccelCorrection`]), and the body rate from calibrated gyro triads
//! ([`GyroCombination`]). Built once from a calibrated [`Layout`](crate::array::Layout) (or
//! from plain numbers in firmware), then allocation-free, `no_std` and infallible, in `f32` or
//! `f64`.
//!
//! A calibrated sensor reads `y_i = s_i u_iᵀ f_i + b_i`; the estimators take the reading of a
//! unit-scale, zero-bias sensor, `A_i = (y_i − b_i) / s_i`, and a design made from the
//! calibrated layout (its positions and axes) gives the gains. The estimators themselves do not
//! change: correct the readings, then estimate.
//!
//! ```
//! use leverarm::correction::FixedAccelCorrection;
//!
//! // two sensors: scale 1.02 and bias 0.1 m/s², and a nominal one
//! let correction = FixedAccelCorrection::<f32, 2>::new(&[1.02, 1.0], &[0.1, 0.0])?;
//! let mut readings = [9.9, 3.0];
//! correction.correct(&mut readings);
//! assert!((readings[0] - 9.6078).abs() < 1e-3);
//! assert_eq!(readings[1], 3.0);
//! # Ok::<(), leverarm::error::CorrectionError>(())
//! ```

use crate::error::{CorrectionError, Requirement, ShapeError};
use crate::solve::Count;
use crate::stream::to_f64;
#[cfg(feature = "std")]
use nalgebra::Dyn;
use nalgebra::{Const, Matrix3, RealField, Vector3};
use simba::scalar::SupersetOf;

/// The scale and bias of each accelerometer of an array, undone: `A_i = (y_i − b_i) / s_i`.
///
/// `N` is the sensor count as a type, as for the [`Estimator`](crate::solve::Estimator):
/// [`FixedAccelCorrection`] in firmware (`Copy`, no heap), [`DynAccelCorrection`] on the heap.
/// With scale 1 and bias 0 the correction returns its input bit for bit.
#[derive(Clone, Debug, PartialEq)]
pub struct AccelCorrection<T: RealField + Copy, N: Count> {
    /// `1 / s_i`.
    inverse_scale: N::List<T>,
    /// `b_i` (m/s²).
    bias: N::List<T>,
}

/// The correction of `N` accelerometers known at compile time: no heap, `Copy`.
pub type FixedAccelCorrection<T, const N: usize> = AccelCorrection<T, Const<N>>;

/// The correction of any number of accelerometers, on the heap (feature `std`).
#[cfg(feature = "std")]
pub type DynAccelCorrection<T> = AccelCorrection<T, Dyn>;

impl<T: RealField + Copy, const N: usize> Copy for AccelCorrection<T, Const<N>> {}

impl<T: RealField + Copy, N: Count> AccelCorrection<T, N> {
    /// The correction of sensors with these scales (finite, positive) and biases (finite,
    /// m/s²), one each in the layout's order.
    ///
    /// # Errors
    /// [`CorrectionError::Shape`] when the lists have different lengths, are empty or (fixed
    /// count) do not have `N` entries; [`CorrectionError::Sensor`] naming the first sensor
    /// whose scale or bias is not usable.
    pub fn new(scales: &[T], biases: &[T]) -> Result<Self, CorrectionError> {
        let n = scales.len();
        if n == 0 {
            return Err(ShapeError::new("scales", 1, 0).into());
        }
        ShapeError::check("biases", n, biases.len())?;
        for (index, (s, b)) in scales.iter().zip(biases).enumerate() {
            let sensor = |error| CorrectionError::Sensor { index, error };
            Requirement::Positive
                .check("scale", to_f64(*s))
                .map_err(sensor)?;
            Requirement::Finite
                .check("bias", to_f64(*b))
                .map_err(sensor)?;
        }
        let mismatch = || ShapeError::new("scales", N::FIXED.unwrap_or(n), n);
        Ok(Self {
            inverse_scale: N::list(n, |i| T::one() / scales[i]).ok_or_else(mismatch)?,
            bias: N::list(n, |i| biases[i]).ok_or_else(mismatch)?,
        })
    }

    /// The number of sensors.
    pub fn sensors(&self) -> usize {
        self.bias.as_ref().len()
    }

    /// Whether every scale is 1 and every bias 0 (the correction changes nothing).
    pub fn is_identity(&self) -> bool {
        self.inverse_scale.as_ref().iter().all(|s| *s == T::one())
            && self.bias.as_ref().iter().all(|b| *b == T::zero())
    }

    /// Correct raw readings in place: `y_i ← (y_i − b_i) / s_i`. Allocation-free.
    ///
    /// # Panics
    /// `Dyn` only: when `readings.len()` differs from [`AccelCorrection::sensors`] (check once
    /// where the length comes from outside).
    #[inline]
    pub fn correct(&self, readings: &mut N::Slice<T>) {
        let readings = readings.as_mut();
        assert_eq!(readings.len(), self.sensors(), "one reading per sensor");
        let (inverse, bias) = (self.inverse_scale.as_ref(), self.bias.as_ref());
        for ((y, s), b) in readings.iter_mut().zip(inverse).zip(bias) {
            *y = (*y - *b) * *s;
        }
    }

    /// The same correction in another scalar type (e.g. `f32` for a microcontroller).
    pub fn cast<U: RealField + Copy + SupersetOf<T>>(&self) -> AccelCorrection<U, N> {
        AccelCorrection {
            inverse_scale: N::map(&self.inverse_scale, |s| nalgebra::convert(*s)),
            bias: N::map(&self.bias, |b| nalgebra::convert(*b)),
        }
    }

    /// The same correction for a sensor count fixed at compile time, for firmware.
    ///
    /// # Errors
    /// A [`ShapeError`] (`sensors`) when the correction has another number of sensors than `K`.
    pub fn to_fixed<const K: usize>(&self) -> Result<FixedAccelCorrection<T, K>, ShapeError> {
        self.with_count()
    }

    /// The same correction with the sensor count `M`.
    fn with_count<M: Count>(&self) -> Result<AccelCorrection<T, M>, ShapeError> {
        let n = self.sensors();
        let mismatch = || ShapeError::new("sensors", M::FIXED.unwrap_or(n), n);
        let (s, b) = (self.inverse_scale.as_ref(), self.bias.as_ref());
        Ok(AccelCorrection {
            inverse_scale: M::list(n, |i| s[i]).ok_or_else(mismatch)?,
            bias: M::list(n, |i| b[i]).ok_or_else(mismatch)?,
        })
    }
}

#[cfg(feature = "std")]
impl DynAccelCorrection<f64> {
    /// The correction a layout's sensors carry (their `scale` and `bias`; the identity for a
    /// nominal layout).
    pub fn from_layout(layout: &crate::array::Layout) -> Self {
        let sensors = layout.sensors();
        Self {
            inverse_scale: sensors.iter().map(|s| 1.0 / s.scale()).collect(),
            bias: sensors.iter().map(|s| s.bias()).collect(),
        }
    }
}

/// One gyro triad as the combination uses it: its gain rows, bias, weight and range.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TriadModel<T> {
    /// `G_j`: reading = `G_j ω + c_j` (rows = the chip's channels).
    pub gain: [[T; 3]; 3],
    /// `c_j` (rad/s).
    pub bias: [T; 3],
    /// `1 / σ_j²`, the weight of each of its channels.
    pub weight: T,
    /// The magnitude a channel clips at (rad/s): a reading at or beyond it is not used.
    pub range: Option<T>,
}

/// The body rate `ω` from one or more calibrated gyro triads: the weighted least-squares
/// solution of `g_j = G_j ω + c_j` over every channel in range (`docs/calibration.md` §10).
///
/// When no channel clips, `ω = H⁻¹ Σ_j G_jᵀ w_j (g_j − c_j)` with `H = Σ_j w_j G_jᵀ G_j`
/// precomputed; a channel at or beyond its range is left out and `H` is rebuilt from the rest
/// for that sample (a 3×3 solve, still allocation-free).
#[derive(Clone, Debug, PartialEq)]
pub struct GyroCombination<T: RealField + Copy, G: Count> {
    triads: G::List<TriadModel<T>>,
    /// `H⁻¹` over every channel.
    inverse_information: Matrix3<T>,
}

/// The combination of `G` triads known at compile time: no heap, `Copy`.
pub type FixedGyroCombination<T, const G: usize> = GyroCombination<T, Const<G>>;

/// The combination of any number of triads, on the heap (feature `std`).
#[cfg(feature = "std")]
pub type DynGyroCombination<T> = GyroCombination<T, Dyn>;

impl<T: RealField + Copy, const G: usize> Copy for GyroCombination<T, Const<G>> {}

/// `Σ w G_kᵀ G_k` over the channels `k` that `keep` keeps.
fn information<T: RealField + Copy>(
    triads: &[TriadModel<T>],
    mut keep: impl FnMut(usize, usize) -> bool,
) -> Matrix3<T> {
    let mut h = Matrix3::zeros();
    for (j, t) in triads.iter().enumerate() {
        for (k, row) in t.gain.iter().enumerate() {
            if keep(j, k) {
                let g = Vector3::from(*row);
                h += g * g.transpose() * t.weight;
            }
        }
    }
    h
}

/// The Cholesky factor of `h` when it determines ω: its smallest eigenvalue above `√ε` times
/// its trace (a rank-deficient `h` can factor in floating point with a pivot of rounding size).
fn determined<T: RealField + Copy>(h: Matrix3<T>) -> Option<nalgebra::Cholesky<T, nalgebra::U3>> {
    let trace = h.trace();
    let smallest = h.symmetric_eigenvalues().min();
    let finite = to_f64(trace).is_finite() && trace > T::zero();
    (finite && smallest > trace * T::default_epsilon().sqrt())
        .then(|| h.cholesky())
        .flatten()
}

impl<T: RealField + Copy, G: Count> GyroCombination<T, G> {
    /// The combination of these triads.
    ///
    /// # Errors
    /// [`CorrectionError::Shape`] when there are no triads or (fixed count) not `G`;
    /// [`CorrectionError::Gyro`] naming the first triad with a non-finite gain or bias, a
    /// weight or range that is not finite and positive; [`CorrectionError::Unobservable`]
    /// when the gains together do not determine ω (the smallest eigenvalue of `H` under `√ε`
    /// times its trace).
    pub fn new(triads: &[TriadModel<T>]) -> Result<Self, CorrectionError> {
        let n = triads.len();
        if n == 0 {
            return Err(ShapeError::new("gyros", 1, 0).into());
        }
        for (index, t) in triads.iter().enumerate() {
            let gyro = |error| CorrectionError::Gyro { index, error };
            let f = to_f64::<T>;
            Requirement::Finite
                .check_all("gain", t.gain.iter().flatten().map(|v| f(*v)))
                .map_err(gyro)?;
            Requirement::Finite
                .check_all("bias", t.bias.iter().map(|v| f(*v)))
                .map_err(gyro)?;
            Requirement::Positive
                .check("weight", f(t.weight))
                .map_err(gyro)?;
            if let Some(r) = t.range {
                Requirement::Positive.check("range", f(r)).map_err(gyro)?;
            }
        }
        let inverse = determined(information(triads, |_, _| true))
            .ok_or(CorrectionError::Unobservable)?
            .inverse();
        let mismatch = || ShapeError::new("gyros", G::FIXED.unwrap_or(n), n);
        Ok(Self {
            triads: G::list(n, |i| triads[i]).ok_or_else(mismatch)?,
            inverse_information: inverse,
        })
    }

    /// The number of triads.
    pub fn triads(&self) -> usize {
        self.triads.as_ref().len()
    }

    /// The body rate (rad/s) from one reading per triad (each in its chip's axes, rad/s), or
    /// `None` when the channels in range do not determine it (too many clip: the smallest
    /// eigenvalue of their information under `√ε` times its trace). Allocation-free.
    ///
    /// # Panics
    /// `Dyn` only: when `readings.len()` differs from [`GyroCombination::triads`].
    pub fn rate(&self, readings: &G::Slice<[T; 3]>) -> Option<Vector3<T>> {
        let readings = readings.as_ref();
        let triads = self.triads.as_ref();
        assert_eq!(readings.len(), triads.len(), "one reading per triad");
        let in_range = |j: usize, k: usize| match triads[j].range {
            Some(r) => readings[j][k].abs() < r,
            None => true,
        };
        let mut b = Vector3::zeros();
        let mut clipped = false;
        for (j, (t, g)) in triads.iter().zip(readings).enumerate() {
            for (k, ((row, reading), bias)) in t.gain.iter().zip(g).zip(&t.bias).enumerate() {
                if in_range(j, k) {
                    b += Vector3::from(*row) * ((*reading - *bias) * t.weight);
                } else {
                    clipped = true;
                }
            }
        }
        if !clipped {
            return Some(self.inverse_information * b);
        }
        determined(information(triads, in_range)).map(|c| c.solve(&b))
    }

    /// The same combination in another scalar type.
    pub fn cast<U: RealField + Copy + SupersetOf<T>>(&self) -> GyroCombination<U, G> {
        GyroCombination {
            triads: G::map(&self.triads, |t| TriadModel {
                gain: t.gain.map(|r| r.map(nalgebra::convert)),
                bias: t.bias.map(nalgebra::convert),
                weight: nalgebra::convert(t.weight),
                range: t.range.map(nalgebra::convert),
            }),
            inverse_information: self.inverse_information.cast(),
        }
    }
}

#[cfg(feature = "std")]
impl DynGyroCombination<f64> {
    /// The combination of a layout's gyro triads: their calibrated gains and biases, ranges,
    /// and weights `1/σ_j²` from their `noise_std` (equal weights when none has one).
    ///
    /// # Errors
    /// [`CorrectionError::Shape`] (`gyros`) when the layout has no gyro triads;
    /// [`CorrectionError::GyroNoiseMissing`] naming a triad without a `noise_std` when others
    /// have one; [`CorrectionError::Gyro`] as [`GyroCombination::new`]; [`CorrectionError::Unobservable`] as
    /// [`GyroCombination::new`].
    pub fn from_layout(layout: &crate::array::Layout) -> Result<Self, CorrectionError> {
        let gyros = layout.gyros();
        let any_noise = gyros.iter().any(|g| g.noise_std().is_some());
        let mut triads = Vec::with_capacity(gyros.len());
        for (index, g) in gyros.iter().enumerate() {
            let weight = match (any_noise, g.noise_std()) {
                (false, _) => 1.0,
                (true, Some(s)) => 1.0 / (s * s),
                (true, None) => return Err(CorrectionError::GyroNoiseMissing { index }),
            };
            let gain = g.gain();
            triads.push(TriadModel {
                gain: core::array::from_fn(|r| core::array::from_fn(|c| gain[(r, c)])),
                bias: (*g.bias()).into(),
                weight,
                range: g.range(),
            });
        }
        Self::new(&triads)
    }
}

#[cfg(all(test, feature = "std"))]
mod tests;
