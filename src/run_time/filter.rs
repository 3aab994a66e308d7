//! Butterworth low-pass filters for the centripetal strategies (paper sections 2.1 and 3:
//! "low-pass filtering" and "mechanical compensation + low-pass filtering").
//!
//! [`ButterworthLowPass`] is an immutable, validated design: order 1–8, cutoff `f_c` and
//! sample rate `f_s` in Hz, realised as a cascade of second-order sections (plus one
//! first-order section for odd orders) obtained by the bilinear transform with the cutoff
//! pre-warped, `K = tan(π f_c / f_s)`, so that the digital filter is exactly −3 dB at `f_c`.
//! It filters any [`Signal`]: a scalar (`f32`, `f64`) or a `Vector3` (every component through
//! the same design), `ButterworthLowPass<f64>` or `ButterworthLowPass<Vector3<f32>>`. The
//! caller owns the [`LowPassState`], so one design can run any number of channels;
//! [`Process::step`] is infallible and allocation-free (fixed-capacity arrays, no heap).
//! [`LowPassSpec`] is a design without a sample rate, for the strategies that get their
//! rate from the compensator's [`Stream`](crate::stream::Stream).
//!
//! # Why not `biquad` or `idsp`
//!
//! `biquad` 0.6 (well kept, `no_std`) designs single
//! second-order sections from the RBJ cookbook with one Q; a Butterworth filter of order N
//! needs the per-section Q values and a first-order section for odd N, which it leaves to the
//! caller, and its `DirectForm*` types hold coefficients and state together (we want them
//! apart, see [`crate::process`]) and are generic over `num_traits::Float`, not nalgebra's `RealField`.
//! `idsp` 0.23 (well kept, configuration/state split via `dsp-process`) has biquads but lists
//! Butterworth SOS cascades as a TODO in its source, targets mostly integer/fixed-point math,
//! and needs Rust 1.91 (this crate's MSRV is 1.89). Neither supports arbitrary order, so the
//! design (≈ 60 lines) is written here and checked against scipy's `butter` as golden numbers.
//!
//! # Structure and numerics
//!
//! Each second-order section is the bilinear (trapezoidal) discretisation of the analog
//! section `1 / (s² + s/Q + 1)` (s in units of the pre-warped cutoff), and is run as a
//! *topology-preserving* state-variable filter (Zavalishin's TPT SVF; two trapezoidal
//! integrators, `g = K`, `k = 1/Q`). Its transfer function is exactly the bilinear biquad
//! `(b0 + b1 z⁻¹ + b2 z⁻²) / (1 + a1 z⁻¹ + a2 z⁻²)` that scipy's `butter(..., output='sos')`
//! prints ([`ButterworthLowPass::sections`] reports those coefficients), but the recursion
//! works on the deviation of the input from the integrator states, so a settled state passes
//! its constant exactly, and the low-pass integrator is accumulated with Kahan compensation.
//! Without that, any float recursion with poles this close to z = 1 has a dead band at DC of
//! about `ε / K²` (measured for transposed direct form II in f32: 1e-4 to 4e-4 relative for
//! 6th order at `f_c / f_s = 0.003`, and 0.16 m/s² on gravity for 4th order at 0.05 Hz /
//! 100 Hz), which would corrupt precisely the DC
//! residual of eq. 8 that the strategies are about; with it, f32 settles on a constant to a
//! few ulps. Odd orders add one first-order TPT
//! section `1 / (s + 1)`. Sections run in increasing Q (the real pole first), the order
//! scipy's `zpk2sos` uses.
//!
//! The design is done in `f64` and `g`, `k` are then cast to `T`; the f32 filter's response
//! is that of the cast parameters (checked at DC, at the cutoff and against the f64 impulse
//! response).
//!
//! # Non-finite samples
//!
//! Like every [`Process`], the filter assumes admissible (finite) input and does not check
//! it: the compensator drops a bad sample before it reaches the filter, and
//! [`Guarded`](crate::process::Guarded) does the same for a filter run on its own. Dropping a
//! sample only shifts the filter's time base by one interval.

use crate::error::{ParameterError, Requirement};
use crate::process::Process;
use core::fmt;
use core::ops::{Add, Mul, Sub};
use nalgebra::{RealField, Vector3};
use num_traits::{One, Zero};

/// Highest supported order.
pub const MAX_ORDER: usize = 8;
/// Number of sections a state holds (`MAX_ORDER / 2`).
const MAX_SECTIONS: usize = MAX_ORDER / 2;

/// What a [`ButterworthLowPass`] can filter: `f32`, `f64`, or a `Vector3` of either, every
/// component through the same design. Sealed.
pub trait Signal: Copy + fmt::Debug + PartialEq + lanes::Lanes {}

impl Signal for f32 {}
impl Signal for f64 {}
impl<T: RealField + Copy> Signal for Vector3<T> {}

/// The form a filter computes and stores its state in (not part of the API).
///
/// The signal itself for a scalar, and four lanes for a `Vector3` (the fourth held at zero),
/// so that every operation of a step is one whole-register operation per component group and
/// every state is stored and reloaded at the width it was written (a three-component state
/// made the compiler mix lane widths, which stalls store-to-load forwarding on the
/// recursion).
mod lanes {
    use super::{Add, Mul, RealField, Sub, Vector3, fmt};

    /// The lanes of a signal.
    pub trait Lanes: Sized {
        /// The scalar type of the components (and of the filter's coefficients).
        type Scalar: RealField + Copy;
        /// The form the filter computes and stores in: component-wise `+`, `−` and scaling.
        type Lanes: Copy
            + fmt::Debug
            + PartialEq
            + Add<Output = Self::Lanes>
            + Sub<Output = Self::Lanes>
            + Mul<Self::Scalar, Output = Self::Lanes>;
        /// All components zero.
        fn zero() -> Self;
        /// The signal as lanes.
        fn to_lanes(self) -> Self::Lanes;
        /// The signal back from lanes.
        fn from_lanes(lanes: Self::Lanes) -> Self;
    }

    impl Lanes for f32 {
        type Scalar = f32;
        type Lanes = f32;
        #[inline]
        fn zero() -> Self {
            0.0
        }
        #[inline(always)]
        fn to_lanes(self) -> f32 {
            self
        }
        #[inline(always)]
        fn from_lanes(lanes: f32) -> Self {
            lanes
        }
    }

    impl Lanes for f64 {
        type Scalar = f64;
        type Lanes = f64;
        #[inline]
        fn zero() -> Self {
            0.0
        }
        #[inline(always)]
        fn to_lanes(self) -> f64 {
            self
        }
        #[inline(always)]
        fn from_lanes(lanes: f64) -> Self {
            lanes
        }
    }

    impl<T: RealField + Copy> Lanes for Vector3<T> {
        type Scalar = T;
        type Lanes = Lanes4<T>;
        #[inline]
        fn zero() -> Self {
            Vector3::zeros()
        }
        #[inline(always)]
        fn to_lanes(self) -> Lanes4<T> {
            Lanes4([self.x, self.y, self.z, T::zero()])
        }
        #[inline(always)]
        fn from_lanes(lanes: Lanes4<T>) -> Self {
            let [x, y, z, _] = lanes.0;
            Vector3::new(x, y, z)
        }
    }

    /// Four lanes of `T` with component-wise arithmetic: the lanes of a `Vector3` (its
    /// components and a zero), aligned to 16 bytes in f32 and f64 alike.
    #[derive(Debug, Clone, Copy, PartialEq)]
    #[repr(C, align(16))]
    pub struct Lanes4<T>(pub [T; 4]);

    impl<T: RealField + Copy> Add for Lanes4<T> {
        type Output = Self;
        #[inline(always)]
        fn add(self, o: Self) -> Self {
            let (a, b) = (self.0, o.0);
            Self([a[0] + b[0], a[1] + b[1], a[2] + b[2], a[3] + b[3]])
        }
    }

    impl<T: RealField + Copy> Sub for Lanes4<T> {
        type Output = Self;
        #[inline(always)]
        fn sub(self, o: Self) -> Self {
            let (a, b) = (self.0, o.0);
            Self([a[0] - b[0], a[1] - b[1], a[2] - b[2], a[3] - b[3]])
        }
    }

    impl<T: RealField + Copy> Mul<T> for Lanes4<T> {
        type Output = Self;
        #[inline(always)]
        fn mul(self, k: T) -> Self {
            let a = self.0;
            Self([a[0] * k, a[1] * k, a[2] * k, a[3] * k])
        }
    }
}

/// The transfer-function coefficients of one section,
/// `(b0 + b1 z⁻¹ + b2 z⁻²) / (1 + a1 z⁻¹ + a2 z⁻²)` (a first-order section has
/// `b2 = a2 = 0`), as scipy's `sos` rows print them up to the split of the gain. Reported by
/// [`ButterworthLowPass::sections`] for inspection; the filter runs the equivalent TPT
/// state-variable form (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SecondOrderSection {
    /// Numerator coefficient of z⁰.
    pub b0: f64,
    /// Numerator coefficient of z⁻¹.
    pub b1: f64,
    /// Numerator coefficient of z⁻².
    pub b2: f64,
    /// Denominator coefficient of z⁻¹ (the z⁰ coefficient is 1).
    pub a1: f64,
    /// Denominator coefficient of z⁻².
    pub a2: f64,
}

impl SecondOrderSection {
    const ZERO: Self = Self {
        b0: 0.0,
        b1: 0.0,
        b2: 0.0,
        a1: 0.0,
        a2: 0.0,
    };
}

/// One TPT section in the run-time scalar type.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Tpt<T> {
    /// Pre-warped integrator gain `g = tan(π f_c / f_s)` (as cast to `T`).
    g: T,
    /// Damping `k = 1/Q` (second order; unused for first order).
    k: T,
    /// Twice `c1`, where second order `c1 = 1 / (1 + g (g + k))` and first order
    /// `c1 = g / (1 + g)`. The gains are stored doubled because the integrators advance by
    /// twice the products (`s ← 2 v − s`): doubling is exact, so the results are those of
    /// the undoubled gains, one multiplication shorter on the loop-carried chain.
    c1x2: T,
    /// Second order: twice `c2 = g c1`.
    c2x2: T,
    /// Second order: twice `c3 = g c2`.
    c3x2: T,
    /// Whether this is a second-order section.
    second: bool,
}

/// A low-pass design without a sample rate: order 1–8 and cutoff (Hz). The centripetal
/// strategies take one and design the filter at the rate of the compensator's
/// [`Stream`](crate::stream::Stream) ([`LowPassSpec::design`]).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct LowPassSpec {
    order: usize,
    cutoff: f64,
}

impl LowPassSpec {
    /// A Butterworth low-pass of `order` (1–8) with −3 dB `cutoff` (Hz).
    ///
    /// # Errors
    /// A [`ParameterError`] naming `order` (an integer in 1..=8) or `cutoff` (finite and
    /// positive; it is checked against the Nyquist rate when the filter is designed).
    pub fn new(order: usize, cutoff: f64) -> Result<Self, ParameterError> {
        check_order(order)?;
        Requirement::Positive.check("cutoff", cutoff)?;
        Ok(Self { order, cutoff })
    }
    /// The order.
    pub fn order(&self) -> usize {
        self.order
    }
    /// The −3 dB cutoff, Hz.
    pub fn cutoff(&self) -> f64 {
        self.cutoff
    }
    /// The filter for samples at `sample_rate` (Hz).
    ///
    /// # Errors
    /// As [`ButterworthLowPass::new`] (e.g. a cutoff at or above Nyquist).
    pub fn design<S: Signal>(
        &self,
        sample_rate: f64,
    ) -> Result<ButterworthLowPass<S>, ParameterError> {
        ButterworthLowPass::new(self.order, self.cutoff, sample_rate)
    }
}

fn check_order(order: usize) -> Result<(), ParameterError> {
    let r = Requirement::IntegerIn {
        min: 1,
        max: MAX_ORDER as u64,
    };
    if (1..=MAX_ORDER).contains(&order) {
        Ok(())
    } else {
        Err(ParameterError::new("order", r, order as f64))
    }
}

/// A Butterworth low-pass filter of order 1–8 for a [`Signal`] `S`: immutable
/// configuration, validated once.
///
/// The strategies of paper sections 2.1 and 3 use it to remove the oscillating part of the
/// lever-arm terms; by construction it leaves the DC (the rectification residual of eq. 8)
/// unchanged.
///
/// ```
/// use leverarm::filter::ButterworthLowPass;
/// use leverarm::process::Process;
/// use nalgebra::Vector3;
///
/// let lpf = ButterworthLowPass::<f64>::new(4, 5.0, 100.0)?;
/// let mut state = lpf.settled_state(1.0);
/// assert_eq!(lpf.step(&mut state, 1.0), 1.0);
///
/// // the same design on a vector, every component filtered alike
/// let lpf3 = ButterworthLowPass::<Vector3<f32>>::new(4, 5.0, 100.0)?;
/// let g = Vector3::new(0.0, 0.0, 9.8f32);
/// let mut s3 = lpf3.settled_state(g);
/// assert_eq!(lpf3.step(&mut s3, g), g);
/// # Ok::<(), leverarm::error::ParameterError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ButterworthLowPass<S: Signal> {
    tpt: [Tpt<S::Scalar>; MAX_SECTIONS],
    sos: [SecondOrderSection; MAX_SECTIONS],
    n_sections: usize,
    order: usize,
    cutoff: f64,
    sample_rate: f64,
}

/// The caller-owned state of one [`ButterworthLowPass`] channel.
///
/// Fixed capacity (any order up to 8), `Copy`, no heap. A state can be used with any filter
/// of the same signal type; using it with a different design than the one that made it only
/// costs a transient.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LowPassState<S: Signal> {
    /// Per section: `[band-pass integrator, low-pass integrator, its Kahan compensation]`.
    s: [[S::Lanes; 3]; MAX_SECTIONS],
}

impl<S: Signal> Default for LowPassState<S> {
    fn default() -> Self {
        Self {
            s: [[S::zero().to_lanes(); 3]; MAX_SECTIONS],
        }
    }
}

impl<S: Signal> LowPassState<S> {
    /// Zero the state (as at power-up: the output starts from 0 with the filter's step
    /// transient).
    pub fn reset(&mut self) {
        *self = Self::default();
    }
}

/// Compensated (Kahan) addition: `sum − comp` holds the exact running value; returns the new
/// `(sum, comp)` after adding `inc`.
#[inline(always)]
fn kahan_add<L: Copy + Add<Output = L> + Sub<Output = L>>(sum: L, comp: L, inc: L) -> (L, L) {
    let y = inc - comp;
    let t = sum + y;
    (t, (t - sum) - y)
}

impl<S: Signal> ButterworthLowPass<S> {
    /// Design a Butterworth low-pass filter of `order` (1–8) with −3 dB `cutoff` (Hz) for
    /// samples at `sample_rate` (Hz).
    ///
    /// # Errors
    /// A [`ParameterError`] naming `order` (an integer in 1..=8), `sample_rate` (finite and
    /// positive) or `cutoff` (in the open interval (0, sample_rate/2)), checked in that
    /// order.
    pub fn new(order: usize, cutoff: f64, sample_rate: f64) -> Result<Self, ParameterError> {
        check_order(order)?;
        Requirement::Positive.check("sample_rate", sample_rate)?;
        let nyquist = sample_rate / 2.0;
        Requirement::Between {
            min: 0.0,
            max: nyquist,
        }
        .check("cutoff", cutoff)?;
        // pre-warping: the analog cutoff maps to `cutoff` exactly under the bilinear transform
        let k = crate::math::tan(core::f64::consts::PI * cutoff / sample_rate);
        let k2 = k * k;
        let g: S::Scalar = nalgebra::convert(k);
        let one = S::Scalar::one();
        let zero_tpt = Tpt {
            g,
            k: S::Scalar::zero(),
            c1x2: S::Scalar::zero(),
            c2x2: S::Scalar::zero(),
            c3x2: S::Scalar::zero(),
            second: false,
        };
        let mut tpt = [zero_tpt; MAX_SECTIONS];
        let mut sos = [SecondOrderSection::ZERO; MAX_SECTIONS];
        let mut n = 0;
        if order % 2 == 1 {
            // H(s) = 1 / (s + 1)
            let b = k / (1.0 + k);
            sos[n] = SecondOrderSection {
                b0: b,
                b1: b,
                b2: 0.0,
                a1: (k - 1.0) / (k + 1.0),
                a2: 0.0,
            };
            let c1 = g / (one + g);
            tpt[n] = Tpt {
                c1x2: c1 + c1,
                ..zero_tpt
            };
            n += 1;
        }
        // pole pairs s² + s/Q + 1 with 1/Q = 2 sin(π (2j + 1) / (2N)), in increasing Q
        for j in (0..order / 2).rev() {
            let inv_q = 2.0
                * crate::math::sin(core::f64::consts::PI * (2 * j + 1) as f64 / (2 * order) as f64);
            let norm = 1.0 / (1.0 + k * inv_q + k2);
            let b = k2 * norm;
            sos[n] = SecondOrderSection {
                b0: b,
                b1: 2.0 * b,
                b2: b,
                a1: 2.0 * (k2 - 1.0) * norm,
                a2: (1.0 - k * inv_q + k2) * norm,
            };
            let kt: S::Scalar = nalgebra::convert(inv_q);
            let c1 = one / (one + g * (g + kt));
            let c2 = g * c1;
            tpt[n] = Tpt {
                g,
                k: kt,
                c1x2: c1 + c1,
                c2x2: c2 + c2,
                c3x2: (g * c2) + (g * c2),
                second: true,
            };
            n += 1;
        }
        Ok(Self {
            tpt,
            sos,
            n_sections: n,
            order,
            cutoff,
            sample_rate,
        })
    }

    /// The filter order (1–8).
    pub fn order(&self) -> usize {
        self.order
    }
    /// The −3 dB cutoff, Hz.
    pub fn cutoff(&self) -> f64 {
        self.cutoff
    }
    /// The sample rate the filter was designed for, Hz.
    pub fn sample_rate(&self) -> f64 {
        self.sample_rate
    }
    /// The sample interval `1 / sample_rate`, s.
    pub fn sample_interval(&self) -> f64 {
        1.0 / self.sample_rate
    }
    /// The design without its rate.
    pub fn spec(&self) -> LowPassSpec {
        LowPassSpec {
            order: self.order,
            cutoff: self.cutoff,
        }
    }
    /// The equivalent transfer-function coefficients of the sections (f64 design), in the
    /// order they run: the real pole first for odd orders, then increasing Q. Each section
    /// has unit DC gain.
    pub fn sections(&self) -> &[SecondOrderSection] {
        &self.sos[..self.n_sections]
    }

    /// Magnitude of the frequency response `|H(e^{j 2π f / f_s})|` at `freq` (Hz) of the
    /// filter as cast to its scalar type: 1 at DC and 1/√2 at the cutoff by design.
    ///
    /// Evaluated through the bilinear map, `H(e^{jw}) = H_a(j tan(w/2) / g)`, which is exact
    /// and free of the cancellation a direct polynomial evaluation suffers near the cutoff.
    pub fn magnitude_at(&self, freq: f64) -> f64 {
        let to = |x: S::Scalar| crate::stream::to_f64(x);
        let t = crate::math::tan(core::f64::consts::PI * freq / self.sample_rate);
        let mut mag2 = 1.0;
        for sec in self.active() {
            let w = t / to(sec.g);
            let w2 = w * w;
            mag2 /= if sec.second {
                let k = to(sec.k);
                (1.0 - w2) * (1.0 - w2) + k * k * w2
            } else {
                1.0 + w2
            };
        }
        crate::math::sqrt(mag2)
    }

    #[inline]
    fn active(&self) -> &[Tpt<S::Scalar>] {
        &self.tpt[..self.n_sections]
    }

    /// A state settled at `value`: as if `value` had been the input for ever, so the output
    /// starts at `value` with no start-up transient.
    pub fn settled_state(&self, value: S) -> LowPassState<S> {
        let mut s = LowPassState::default();
        self.settle(&mut s, value);
        s
    }

    /// Settle `state` at the DC value `value` (see [`Self::settled_state`]): every integrator
    /// that feeds the output holds the value, the band-pass integrators and the compensations
    /// hold 0.
    pub fn settle(&self, state: &mut LowPassState<S>, value: S) {
        let zero = S::zero().to_lanes();
        let value = value.to_lanes();
        for (sec, s) in self.active().iter().zip(state.s.iter_mut()) {
            *s = if sec.second {
                [zero, value, zero]
            } else {
                [value, zero, zero]
            };
        }
    }

    /// Run one sample through the sections.
    #[inline(always)]
    fn run_sections(&self, state: &mut [[S::Lanes; 3]; MAX_SECTIONS], x: S) -> S {
        let one = S::Scalar::one();
        let half = one / (one + one);
        let mut v = x.to_lanes();
        for (sec, s) in self.active().iter().zip(state.iter_mut()) {
            // s = [band-pass integrator, low-pass integrator, its Kahan compensation]; the
            // low-pass integrator's true value is s[1] − s[2] (second order) or s[0] − s[2].
            // `p2`, `v1x2`, `d2` are twice the TPT products p, v1, d (exactly: the gains
            // are stored doubled), so halving them is exact too.
            if sec.second {
                let v3 = (v - s[1]) + s[2];
                let p2 = s[0] * sec.c2x2 + v3 * sec.c3x2;
                let v1x2 = s[0] * sec.c1x2 + v3 * sec.c2x2;
                let out = s[1] + (p2 * half - s[2]);
                s[0] = v1x2 - s[0];
                let (sum, comp) = kahan_add(s[1], s[2], p2);
                s[1] = sum;
                s[2] = comp;
                v = out;
            } else {
                let d2 = ((v - s[0]) + s[2]) * sec.c1x2;
                let out = s[0] + (d2 * half - s[2]);
                let (sum, comp) = kahan_add(s[0], s[2], d2);
                s[0] = sum;
                s[2] = comp;
                v = out;
            }
        }
        S::from_lanes(v)
    }
}

impl<S: Signal> Process for ButterworthLowPass<S> {
    type Input<'a> = S;
    type Output = S;
    type State = LowPassState<S>;

    /// A zero state (the output starts from 0 with the filter's step transient; see
    /// [`ButterworthLowPass::settled_state`] to start without one).
    fn init(&self) -> LowPassState<S> {
        LowPassState::default()
    }

    /// Filter one sample. Infallible, allocation-free.
    #[inline(always)]
    fn step(&self, state: &mut LowPassState<S>, x: S) -> S {
        self.run_sections(&mut state.s, x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::process::Guarded;
    use approx::assert_relative_eq;

    /// Run an impulse through the filter.
    fn impulse<T: RealField + Copy + Signal + super::lanes::Lanes<Scalar = T>>(
        f: &ButterworthLowPass<T>,
        n: usize,
    ) -> Vec<T> {
        let mut s = f.init();
        (0..n)
            .map(|k| {
                f.step(
                    &mut s,
                    if k == 0 {
                        T::one()
                    } else {
                        <T as Zero>::zero()
                    },
                )
            })
            .collect()
    }

    /// Golden values: `scipy.signal.butter(order, cutoff, fs=rate, output='sos')` (scipy
    /// 1.17.1) and the first 8 samples of `scipy.signal.sosfilt(sos, [1, 0, 0, ...])`.
    /// `den` lists `(a1, a2)` per sos row (scipy's rows have a0 = 1).
    struct Golden {
        order: usize,
        cutoff: f64,
        rate: f64,
        den: &'static [(f64, f64)],
        impulse: [f64; 8],
    }

    // the numbers are scipy's repr, digit for digit
    #[allow(clippy::excessive_precision)]
    const GOLDEN: &[Golden] = &[
        // scipy.signal.butter(4, 5, fs=100, output='sos')
        Golden {
            order: 4,
            cutoff: 5.0,
            rate: 100.0,
            den: &[
                (-1.4796742169311934e+00, 5.5582154328248889e-01),
                (-1.7009643319435257e+00, 7.8849973981529786e-01),
            ],
            impulse: [
                0.0004165992044066,
                0.00299144830659257,
                0.01040574053350366,
                0.02409265523187518,
                0.04300386328531425,
                0.06442081415630327,
                0.08518000836484753,
                0.10245740377665029,
            ],
        },
        // scipy.signal.butter(3, 2, fs=50, output='sos')
        Golden {
            order: 3,
            cutoff: 2.0,
            rate: 50.0,
            den: &[
                (-7.7567951104961308e-01, 0.0),
                (-1.7229288336415642e+00, 7.7881353175078949e-01),
            ],
            impulse: [
                0.00156701035058827,
                0.0086163761899621,
                0.02291535538986398,
                0.04154432940565594,
                0.06053644449837678,
                0.07722343961135929,
                0.08999849891289045,
                0.09809445434927426,
            ],
        },
        // scipy.signal.butter(1, 10, fs=100, output='sos')
        Golden {
            order: 1,
            cutoff: 10.0,
            rate: 100.0,
            den: &[(-0.5095254494944288, 0.0)],
            impulse: [
                0.24523727525278557,
                0.37019190815875014,
                0.18862219840378747,
                0.09610781042631714,
                0.04896937530739459,
                0.02495114296496161,
                0.01271324233462182,
                0.00647772051507978,
            ],
        },
        // scipy.signal.butter(8, 0.5, fs=100, output='sos')
        Golden {
            order: 8,
            cutoff: 0.5,
            rate: 100.0,
            den: &[
                (-1.9392696335916579e+00, 9.4022701850206536e-01),
                (-1.9481335385151675e+00, 9.4909529938685122e-01),
                (-1.9647269019487286e+00, 9.6569685468578736e-01),
                (-1.9868379069766875e+00, 9.8781877554628506e-01),
            ],
            impulse: [
                3.4219614165936484e-15,
                5.4200337309754522e-14,
                4.2868775373103837e-13,
                2.2752058869001903e-12,
                9.1844258646774878e-12,
                3.0281662557729773e-11,
                8.5420319588612532e-11,
                2.1296905337760498e-10,
            ],
        },
        // scipy.signal.butter(2, 1, fs=200, output='sos')
        Golden {
            order: 2,
            cutoff: 1.0,
            rate: 200.0,
            den: &[(-1.9555782403150352e+00, 9.5654367651120309e-01)],
            impulse: [
                0.00024135904904198,
                0.00095471460249359,
                0.0018775076792596,
                0.0027583869476963,
                0.0035983233950869,
                0.00439828534085853,
                0.00515923761766684,
                0.0058821407914339,
            ],
        },
    ];

    #[test]
    fn matches_scipy_golden_coefficients_and_impulse_response() {
        for g in GOLDEN {
            let f = ButterworthLowPass::<f64>::new(g.order, g.cutoff, g.rate).unwrap();
            assert_eq!(f.sections().len(), g.den.len(), "order {}", g.order);
            for (sec, &(a1, a2)) in f.sections().iter().zip(g.den) {
                assert_relative_eq!(sec.a1, a1, max_relative = 1e-13);
                assert_relative_eq!(sec.a2, a2, epsilon = 1e-15, max_relative = 1e-13);
            }
            // the numerators differ in how the gain is spread, the transfer function does not
            let h = impulse(&f, 8);
            for (got, want) in h.iter().zip(g.impulse) {
                assert_relative_eq!(*got, want, max_relative = 1e-11);
            }
        }
    }

    #[test]
    fn f32_follows_the_f64_design() {
        for g in GOLDEN.iter().filter(|g| g.cutoff / g.rate >= 0.01) {
            let f = ButterworthLowPass::<f32>::new(g.order, g.cutoff, g.rate).unwrap();
            let h = impulse(&f, 8);
            for (got, want) in h.iter().zip(g.impulse) {
                assert_relative_eq!(*got as f64, want, max_relative = 2e-4, epsilon = 1e-7);
            }
        }
    }

    fn dc_and_cutoff<T: RealField + Copy + Signal + super::lanes::Lanes<Scalar = T>>(tol: f64) {
        for order in 1..=MAX_ORDER {
            for &(fc, fs) in &[(5.0, 100.0), (0.5, 100.0), (20.0, 50.0), (1.0, 400.0)] {
                let f = ButterworthLowPass::<T>::new(order, fc, fs).unwrap();
                assert_relative_eq!(f.magnitude_at(0.0), 1.0, epsilon = tol);
                assert_relative_eq!(
                    f.magnitude_at(fc),
                    core::f64::consts::FRAC_1_SQRT_2,
                    epsilon = tol
                );
                // monotone roll-off: an octave above the cutoff is ≈ −6N dB (pre-warped)
                assert!(f.magnitude_at(fc * 1.5) < f.magnitude_at(fc));
                // a constant passes exactly through a settled state
                let one: T = nalgebra::convert(1.0);
                let mut s = f.settled_state(one);
                for _ in 0..10 {
                    assert_eq!(f.step(&mut s, one), one);
                }
            }
        }
    }

    #[test]
    fn dc_gain_is_one_and_cutoff_is_minus_3_db_f64() {
        dc_and_cutoff::<f64>(1e-12);
    }

    #[test]
    fn dc_gain_is_one_and_cutoff_is_minus_3_db_f32() {
        dc_and_cutoff::<f32>(2e-3);
    }

    #[test]
    fn dc_gain_in_f32_is_exact_even_at_low_cutoff() {
        // a transposed direct form with these poles (f_c/f_s = 0.003, order 6) settles 4e-4
        // off in f32; the TPT form settles on the constant to rounding
        let f = ButterworthLowPass::<f32>::new(6, 0.3, 100.0).unwrap();
        let mut st = f.init();
        let mut y = 0.0;
        for _ in 0..20_000 {
            y = f.step(&mut st, 9.80665f32);
        }
        assert!((y - 9.80665).abs() < 4.0 * f32::EPSILON * 9.8, "{y}");
        let mut st = f.settled_state(9.80665f32);
        assert_eq!(f.step(&mut st, 9.80665f32), 9.80665f32);
        // 4th order at 0.05 Hz / 100 Hz: a transposed direct form II in f32 settles 0.16 m/s²
        // off gravity (numpy float32 run of scipy's sos); this one to a few ulps
        let f = ButterworthLowPass::<f32>::new(4, 0.05, 100.0).unwrap();
        let mut st = f.init();
        for _ in 0..60_000 {
            y = f.step(&mut st, 9.80665f32);
        }
        assert!((y - 9.80665).abs() < 1e-5, "{y}");
        // and follows a slow sine like the f64 filter does
        let f64f = ButterworthLowPass::<f64>::new(4, 0.05, 100.0).unwrap();
        let (mut a, mut b) = (f.settled_state(9.8), f64f.settled_state(9.8));
        for k in 0..20_000 {
            let x = 9.8 + (0.002 * k as f64).sin();
            let ya = f.step(&mut a, x as f32) as f64;
            let yb = f64f.step(&mut b, x);
            assert!((ya - yb).abs() < 2e-5, "{k}: {ya} {yb}");
        }
        // sections have unit DC gain in the f64 design
        for s in f.sections() {
            let num = s.b0 + s.b1 + s.b2;
            let den = 1.0 + s.a1 + s.a2;
            assert_relative_eq!(num, den, max_relative = 1e-12);
        }
    }

    #[test]
    fn step_response_reaches_one_from_zero() {
        let f = ButterworthLowPass::<f64>::new(4, 2.0, 100.0).unwrap();
        let mut s = f.init();
        let mut y = 0.0;
        for _ in 0..2000 {
            y = f.step(&mut s, 3.0);
        }
        assert_relative_eq!(y, 3.0, epsilon = 1e-12);
        s.reset();
        assert_eq!(f.step(&mut s, 0.0), 0.0);
    }

    #[test]
    fn vector_channel_matches_three_scalar_channels() {
        let f = ButterworthLowPass::<f64>::new(5, 3.0, 100.0).unwrap();
        let fv = ButterworthLowPass::<Vector3<f64>>::new(5, 3.0, 100.0).unwrap();
        let mut sv = fv.init();
        let mut sx = [f.init(), f.init(), f.init()];
        for k in 0..200 {
            let t = k as f64 * 0.01;
            let x = Vector3::new((7.0 * t).sin(), 1.0 + t, (31.0 * t).cos());
            let y = fv.step(&mut sv, x);
            for i in 0..3 {
                // the same operations in the same order: bit for bit
                assert_eq!(y[i], f.step(&mut sx[i], x[i]));
            }
        }
        let v = Vector3::new(1.0, -2.0, 9.8);
        let mut s = fv.settled_state(v);
        assert_relative_eq!(fv.step(&mut s, v), v, epsilon = 1e-12);
        assert_eq!(fv.spec(), LowPassSpec::new(5, 3.0).unwrap());
        let again: ButterworthLowPass<Vector3<f64>> = fv.spec().design(100.0).unwrap();
        assert_eq!(again, fv);
    }

    #[test]
    fn guarded_filter_drops_non_finite_samples_without_absorbing_them() {
        let f = ButterworthLowPass::<f64>::new(4, 5.0, 100.0).unwrap();
        let g = Guarded::new(f, 0.0);
        let mut a = f.init();
        let mut b = g.init();
        let xs: Vec<f64> = (0..100).map(|k| (0.3 * k as f64).sin()).collect();
        for (k, &x) in xs.iter().enumerate() {
            let ya = f.step(&mut a, x);
            if k == 40 {
                let held = g.step(&mut b, f64::NAN);
                assert!(held.dropped);
                assert_eq!(held.value, b.last());
                assert!(g.step(&mut b, f64::INFINITY).value.is_finite());
            }
            let yb = g.step(&mut b, x);
            assert!(!yb.dropped);
            // dropping samples is the only effect: the same state as the clean run
            assert_eq!(ya, yb.value);
        }
        assert_eq!(b.dropped(), 2);
    }

    #[test]
    fn every_validation_rule_names_its_parameter() {
        type F = ButterworthLowPass<f64>;
        let field = |r: Result<F, ParameterError>| r.unwrap_err().field;
        assert_eq!(field(F::new(0, 1.0, 10.0)), "order");
        assert_eq!(field(F::new(9, 1.0, 10.0)), "order");
        for bad in [0.0, -5.0, f64::NAN, f64::INFINITY] {
            assert_eq!(field(F::new(2, 1.0, bad)), "sample_rate", "{bad}");
        }
        for bad in [0.0, -1.0, 5.0, 6.0, f64::NAN, f64::INFINITY] {
            let e = F::new(2, bad, 10.0).unwrap_err();
            assert_eq!(e.field, "cutoff", "{bad}");
            assert_eq!(e.requirement, Requirement::Between { min: 0.0, max: 5.0 });
        }
        assert_eq!(
            F::new(2, 6.0, 10.0).unwrap_err().to_string(),
            "cutoff must be in (0, 5), got 6"
        );
        assert_eq!(
            F::new(0, 1.0, 10.0).unwrap_err().to_string(),
            "order must be an integer in 1..=8, got 0"
        );
        assert!(F::new(8, 4.999, 10.0).is_ok());
        assert_eq!(LowPassSpec::new(3, -1.0).unwrap_err().field, "cutoff");
        assert_eq!(LowPassSpec::new(10, 1.0).unwrap_err().field, "order");
        let e = LowPassSpec::new(2, 60.0)
            .unwrap()
            .design::<f64>(100.0)
            .unwrap_err();
        assert_eq!(e.field, "cutoff");
    }
}
