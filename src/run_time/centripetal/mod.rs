//! Centripetal strategies: how the `ω × (ω × r)` term of the lever-arm effect (paper eq. 1–2)
//! is removed from a specific-force reading taken at lever arm `r` (paper sections 2.1, 2.2
//! and 3; `docs/model.md`, "Rectification residuals").
//!
//! The caller has already removed the tangential term `ω̇ × r`, so the reading is
//! `f_P = f + W(ω) r` with `W(ω) = ω ωᵀ − |ω|² I`. A [`CentripetalStrategy`] turns it into an
//! estimate of the specific force `f` at the reference point, one sample at a time:
//!
//! | strategy | what it does | DC residual it leaves |
//! |---|---|---|
//! | [`LowPass`] ([`LowPassConfig`]) | low-pass filter the reading (§2.1) | `⟨W(ω)⟩ r = (Σ − tr Σ I) r`, eq. 8 generalised |
//! | [`Mechanical`] ([`MechanicalConfig`]) | subtract `W(ω_g) r` with the gyro rate (§2.2) | `−(m Δωᵀ + Δω mᵀ − 2(m·Δω) I + W(Δω)) r` plus the AC of the same |
//! | [`MechanicalLowPass`] ([`MechanicalLowPassConfig`]) | both | the mechanical DC residual only |
//! | [`FrequencyThreshold`] ([`FrequencyThresholdConfig`]) | §3: low-pass below Ω\*, mechanical + low-pass above | the smaller of the two (up to the hysteresis band) |
//!
//! with `Σ = ⟨ω ωᵀ⟩`, `m = ⟨ω⟩` and the gyro error `Δω = ω_g − ω` (a constant bias).
//! [`closed_form_threshold`] gives the angular-frequency threshold Ω\* where the two residuals
//! are equal (the paper's lost section 3.1; `docs/threshold.md` has the derivation); at design
//! time [`crate::rectification`] finds it numerically and evaluates each strategy's DC residual
//! analytically and by simulation.
//!
//! # Design
//!
//! Configuration apart from state ([`crate::process`]): a strategy is built once by the
//! compensator from a configuration ([`BuildCentripetal`]: [`LowPassConfig`],
//! [`MechanicalConfig`], [`MechanicalLowPassConfig`], [`FrequencyThresholdConfig`] or your
//! own) and the compensator's [`Stream`] (the lever arm and the sample rate, given once), and
//! then runs as a [`Process`] on a caller-owned state. The mode a strategy reports is its own
//! type ([`CentripetalStrategy::Mode`]): the built-in strategies report [`CentripetalMode`],
//! a strategy written elsewhere reports whatever describes it (`examples/custom_strategy.rs`
//! writes one with nothing but the public API).
//!
//! # Your own strategy
//!
//! A strategy that is a function of the sample (no filter, no memory) is one impl of
//! [`StatelessStrategy`] — the compensator builds it like any other and hands it the lever
//! arm — or one closure through [`from_fn`]. Mechanical compensation with a dead band, in full:
//!
//! ```
//! use leverarm::centripetal::{CentripetalInput, StatelessStrategy};
//! use leverarm::kinematics::centripetal;
//! use leverarm::nalgebra::Vector3;
//!
//! /// Subtract `ω_g × (ω_g × r)` only above `band` rad/s.
//! #[derive(Debug, Clone, Copy)]
//! struct DeadBand {
//!     band: f64,
//! }
//!
//! impl StatelessStrategy for DeadBand {
//!     type Scalar = f64;
//!     fn compensate(&self, input: CentripetalInput<f64>, r: &Vector3<f64>) -> Vector3<f64> {
//!         if input.omega_gyro.norm() > self.band {
//!             input.f_p - centripetal(&input.omega_gyro, r)
//!         } else {
//!             input.f_p
//!         }
//!     }
//! }
//! # use leverarm::prelude::*;
//! # let c = leverarm::compensate::LeverArmCompensator::new(
//! #     leverarm::stream::Stream::new(Vector3::x(), 100.0)?, DeadBand { band: 0.1 },
//! #     leverarm::tangential::LowPassOnlyConfig)?;
//! # let mut s = c.init();
//! # let w = Vector3::z();
//! # let f = Vector3::z() * 9.8 + centripetal(&w, &Vector3::x());
//! # let out = c.step(&mut s, leverarm::compensate::CompensatorSample::new(w, f, &[]));
//! # assert!((out.force - Vector3::z() * 9.8).norm() < 1e-12);
//! # Ok::<(), leverarm::Error>(())
//! ```
//!
//! A strategy with filters or memory (the built-in ones, `tests/custom_strategy.rs`) implements
//! [`BuildCentripetal`] for its configuration and [`Process`] and [`CentripetalStrategy`] for
//! the built strategy.
//!
//! # Non-finite samples
//!
//! As every [`Process`], a strategy assumes admissible input (finite, within the stream's
//! bounds): the compensator drops a bad sample before it reaches the strategy and calls
//! [`Process::skip`] instead, which the frequency-threshold strategy uses to keep its clock.

use crate::error::ParameterError;
use crate::process::{Finite, Process};
use crate::stream::Stream;
use core::fmt;
use nalgebra::{RealField, Vector3};

mod frequency_threshold;
mod stateless;
mod strategies;
mod vibration_shape;

pub use frequency_threshold::{
    FrequencyThreshold, FrequencyThresholdConfig, FrequencyThresholdState, MAX_TRUST_PERIODS,
    VibrationEstimate,
};
pub use stateless::{FromFn, Stateless, StatelessStrategy, from_fn};
pub use strategies::{
    LowPass, LowPassConfig, Mechanical, MechanicalConfig, MechanicalLowPass,
    MechanicalLowPassConfig,
};
pub use vibration_shape::{
    ResidualCoefficients, VibrationShape, closed_form_threshold, worst_sign_threshold,
};

/// How a built-in strategy removes the centripetal term (paper sections 2.1, 2.2 and 3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
#[non_exhaustive]
pub enum CentripetalMode {
    /// The reading is low-pass filtered; the term's DC (eq. 8) remains.
    LowPass,
    /// `ω_g × (ω_g × r)` from the gyro is subtracted, nothing is filtered.
    Mechanical,
    /// `ω_g × (ω_g × r)` is subtracted and the result low-pass filtered.
    MechanicalLowPass,
}

impl CentripetalMode {
    /// The kebab-case name used in CSV output and on the command line (`low-pass`,
    /// `mechanical`, `mechanical-low-pass`).
    pub fn as_str(self) -> &'static str {
        match self {
            CentripetalMode::LowPass => "low-pass",
            CentripetalMode::Mechanical => "mechanical",
            CentripetalMode::MechanicalLowPass => "mechanical-low-pass",
        }
    }
}

impl fmt::Display for CentripetalMode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.pad(self.as_str())
    }
}

/// One sample for a [`CentripetalStrategy`]: the specific force at the lever arm with the
/// tangential term already removed, `f_P − ω̇ × r` (m/s²), and the gyro rate ω_g (rad/s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CentripetalInput<T: RealField + Copy> {
    /// `f_P − ω̇ × r`, m/s². Body frame.
    pub f_p: Vector3<T>,
    /// The gyro rate, rad/s. Body frame.
    pub omega_gyro: Vector3<T>,
}

impl<T: RealField + Copy> Finite for CentripetalInput<T> {
    #[inline]
    fn is_finite(&self) -> bool {
        self.f_p.is_finite() && self.omega_gyro.is_finite()
    }
}

/// A way of removing the centripetal term `ω × (ω × r)` (paper eq. 2, first term) from a
/// specific-force reading at lever arm `r`: a [`Process`] from [`CentripetalInput`] to the
/// estimate of the specific force at the reference point (m/s²), plus the mode it is in and
/// a way to start its filters settled.
///
/// Built by the compensator from a [`BuildCentripetal`] configuration and its [`Stream`],
/// so it knows `r` and the sample rate without being told twice.
///
/// ```
/// use leverarm::centripetal::{BuildCentripetal, CentripetalInput, CentripetalStrategy, MechanicalLowPassConfig};
/// use leverarm::filter::LowPassSpec;
/// use leverarm::process::Process;
/// use leverarm::stream::Stream;
/// use nalgebra::Vector3;
///
/// let r = Vector3::new(1.0, 0.0, 0.0);
/// let stream = Stream::new(r, 100.0)?;
/// let s = MechanicalLowPassConfig::new(LowPassSpec::new(2, 1.0)?).build(&stream)?;
/// let mut state = s.init();
/// let f_ref = Vector3::new(0.0, 0.0, 9.8);
/// s.settle(&mut state, &f_ref);
/// let w = Vector3::new(0.0, 0.0, 2.0);
/// let f_p = f_ref + w.cross(&w.cross(&r)); // what the triad at r feels
/// let out = s.step(&mut state, CentripetalInput { f_p, omega_gyro: w });
/// assert!((out - f_ref).norm() < 1e-12);
/// # Ok::<(), leverarm::error::ParameterError>(())
/// ```
pub trait CentripetalStrategy<T: RealField + Copy>:
    for<'a> Process<Input<'a> = CentripetalInput<T>, Output = Vector3<T>>
{
    /// What the strategy reports as its mode ([`CentripetalMode`] for the built-in ones; any
    /// small value, `()` or a name, for one of your own).
    type Mode: Copy + fmt::Debug + PartialEq;

    /// The mode in force in `state` (after the last step).
    fn mode(&self, state: &Self::State) -> Self::Mode;

    /// Put `state` in the steady state for a constant reference-point specific force `force`
    /// (m/s²), so that filters start without a transient (e.g. at gravity from a first
    /// levelling). Estimators, modes and counters are left as they are. `force` must be
    /// admissible (finite). The default does nothing: right for a strategy without filters.
    fn settle(&self, state: &mut Self::State, force: &Vector3<T>) {
        let _ = (state, force);
    }
}

/// A centripetal strategy's configuration: everything but the lever arm and the sample rate,
/// which [`BuildCentripetal::build`] takes from the compensator's [`Stream`].
pub trait BuildCentripetal<T: RealField + Copy> {
    /// The strategy it builds.
    type Strategy: CentripetalStrategy<T>;

    /// Validate the configuration against `stream` and build the strategy.
    ///
    /// # Errors
    /// A [`ParameterError`] naming the field at fault (e.g. a filter cutoff at or above the
    /// stream's Nyquist rate).
    fn build(&self, stream: &Stream<T>) -> Result<Self::Strategy, ParameterError>;
}

/// `T` → `f64` for error messages.
pub(crate) fn to_f64<T: RealField + Copy>(x: T) -> f64 {
    crate::stream::to_f64(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mode_names() {
        assert_eq!(CentripetalMode::LowPass.to_string(), "low-pass");
        assert_eq!(CentripetalMode::Mechanical.to_string(), "mechanical");
        assert_eq!(
            CentripetalMode::MechanicalLowPass.to_string(),
            "mechanical-low-pass"
        );
        assert_eq!(format!("{:>10}", CentripetalMode::LowPass), "  low-pass");
    }
}
