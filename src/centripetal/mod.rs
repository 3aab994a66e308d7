//! Centripetal strategies: how the `ω × (ω × r)` term of the lever-arm effect (paper eq. 1–2)
//! is removed from a specific-force reading taken at lever arm `r` (paper sections 2.1, 2.2
//! and 3; DESIGN.md §1 "Rectification residuals in general form" and §3).
//!
//! The caller has already removed the tangential term `ω̇ × r`, so the reading is
//! `f_P = f + W(ω) r` with `W(ω) = ω ωᵀ − |ω|² I`. A [`CentripetalStrategy`] turns it into an
//! estimate of the specific force `f` at the reference point, one sample at a time:
//!
//! | strategy | what it does | DC residual it leaves |
//! |---|---|---|
//! | [`LowPass`] | low-pass filter the reading (§2.1) | `⟨W(ω)⟩ r = (Σ − tr Σ I) r`, eq. 8 generalised |
//! | [`Mechanical`] | subtract `W(ω_g) r` with the gyro rate (§2.2) | `−(m Δωᵀ + Δω mᵀ − 2(m·Δω) I + W(Δω)) r` plus the AC of the same |
//! | [`MechanicalLowPass`] | both | the mechanical DC residual only |
//! | [`FrequencyThreshold`] | §3: low-pass below Ω\*, mechanical + low-pass above | the smaller of the two (up to the hysteresis band) |
//!
//! with `Σ = ⟨ω ωᵀ⟩`, `m = ⟨ω⟩` and the gyro error `Δω = ω_g − ω` (a constant bias).
//! [`threshold`] derives the angular-frequency threshold Ω\* where the two residuals are
//! equal, in closed form and numerically (the paper's lost section 3.1; `docs/threshold.md`
//! has the derivation), and [`rectification`] evaluates each strategy's DC residual
//! analytically and by simulation.
//!
//! # Design
//!
//! Configuration apart from state (STYLE.md): each strategy is an immutable value validated
//! by its constructor; the caller owns a small `Copy` state made by
//! [`CentripetalStrategy::init`]; [`CentripetalStrategy::step`] is infallible and
//! allocation-free. The trait is deliberately small (three methods) so the streaming
//! compensator can hold any strategy.
//!
//! # Non-finite samples
//!
//! Every strategy treats a sample in which `f_p` or `omega_gyro` has a NaN or infinite
//! component the same way: nothing in the state is updated (no filter, estimator or mode
//! change), the previous output is returned again with [`CentripetalOutput::skipped`] set,
//! and the state's skipped counter is incremented. The next finite sample continues as if the
//! bad one had never arrived.

use core::fmt;
use nalgebra::{RealField, Vector3};

pub mod online;
pub mod rectification;
pub mod strategies;
pub mod threshold;

pub use online::{
    FrequencyThreshold, FrequencyThresholdConfig, FrequencyThresholdState, MAX_TRUST_PERIODS,
    VibrationEstimate,
};
pub use rectification::{
    SimulatedResidual, SimulationSettings, dc_residual, low_pass_dc_residual,
    mechanical_dc_residual, simulate_dc_residual, small_angle_moments,
};
pub use strategies::{LowPass, Mechanical, MechanicalLowPass, MechanicalState};
pub use threshold::{
    ResidualCoefficients, ResidualNorms, ThresholdProblem, VibrationShape, closed_form_threshold,
    worst_sign_threshold,
};

/// How the centripetal term is being removed (paper sections 2.1, 2.2 and 3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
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
        f.write_str(self.as_str())
    }
}

/// One output sample of a [`CentripetalStrategy`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CentripetalOutput<T: RealField + Copy> {
    /// Estimate of the specific force at the reference point, m/s² (eq. 1 solved for
    /// `f_ib`, centripetal part).
    pub force: Vector3<T>,
    /// The mode that produced `force`.
    pub mode: CentripetalMode,
    /// `true` when the input sample had a non-finite component and was skipped: `force` is
    /// then the previous output and the state did not change (module docs).
    pub skipped: bool,
}

/// A way of removing the centripetal term `ω × (ω × r)` (paper eq. 2, first term) from a
/// specific-force reading at lever arm `r`.
///
/// Implementations are immutable configuration; the caller owns the [`Self::State`].
/// ```
/// use leverarm::centripetal::{CentripetalStrategy, MechanicalLowPass};
/// use leverarm::filter::ButterworthLowPass;
/// use nalgebra::Vector3;
///
/// let r = Vector3::new(1.0, 0.0, 0.0);
/// let s = MechanicalLowPass::new(r, ButterworthLowPass::new(2, 1.0, 100.0)?)?;
/// let mut state = s.init();
/// let f_ref = Vector3::new(0.0, 0.0, 9.8);
/// s.settle(&mut state, &f_ref);
/// let w = Vector3::new(0.0, 0.0, 2.0);
/// let f_p = f_ref + w.cross(&w.cross(&r)); // what the triad at r feels
/// let out = s.step(&mut state, &f_p, &w);
/// assert!((out.force - f_ref).norm() < 1e-12);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub trait CentripetalStrategy<T: RealField + Copy> {
    /// The caller-owned run-time state.
    type State: Clone + fmt::Debug;

    /// A fresh state (filters at zero, estimators empty).
    fn init(&self) -> Self::State;

    /// Put `state` in the steady state for a constant reference-point specific force `force`
    /// (m/s²), so that filters start without a transient (e.g. at gravity from a first
    /// levelling). Estimators, modes and counters are left as they are. A `force` with a
    /// non-finite component resets the filters to zero instead.
    fn settle(&self, state: &mut Self::State, force: &Vector3<T>);

    /// Process one sample: `f_p` is the specific force at the lever arm with the tangential
    /// term already removed (m/s²), `omega_gyro` the gyro rate (rad/s). Returns the estimate
    /// of the specific force at the reference point. Infallible and allocation-free; a
    /// non-finite input is skipped and flagged (module docs).
    fn step(
        &self,
        state: &mut Self::State,
        f_p: &Vector3<T>,
        omega_gyro: &Vector3<T>,
    ) -> CentripetalOutput<T>;

    /// Drop a sample for a reason the strategy cannot see (e.g. a non-finite
    /// accelerometer-array reading in [`crate::compensate::LeverArmCompensator`]): the state
    /// changes exactly as for a non-finite input to [`Self::step`] (only the skipped counter),
    /// and the previous output is returned flagged as skipped.
    ///
    /// The provided implementation hands `step` an infinite reading, which every strategy
    /// must skip (module docs, "Non-finite samples").
    fn skip(&self, state: &mut Self::State) -> CentripetalOutput<T> {
        let inf = T::one() / T::zero();
        self.step(state, &Vector3::repeat(inf), &Vector3::zeros())
    }

    /// The lever arm `r` (m) the strategy compensates, `None` when it does not use one
    /// ([`LowPass`]). The compensator checks that it equals its own.
    fn configured_lever_arm(&self) -> Option<Vector3<T>> {
        None
    }

    /// The sample rate (Hz) the strategy's low-pass filter was designed for, `None` without a
    /// filter ([`Mechanical`]). The compensator checks that it matches its sample interval.
    fn sample_rate(&self) -> Option<f64> {
        None
    }
}

/// An invalid strategy, threshold or simulation parameter; every variant names the field.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum StrategyError {
    /// A value (or a vector component) is NaN or infinite.
    #[error("{field} must be finite")]
    NonFinite {
        /// Name of the field at fault, e.g. `lever_arm`.
        field: &'static str,
    },
    /// A value (or a vector component) that must be ≥ 0 is negative.
    #[error("{field} must be non-negative, got {value}")]
    Negative {
        /// Name of the field at fault, e.g. `gyro_error_bound`.
        field: &'static str,
        /// The offending value (component).
        value: f64,
    },
    /// A value that must be > 0 is zero or negative.
    #[error("{field} must be positive, got {value}")]
    NotPositive {
        /// Name of the field at fault, e.g. `time_constant`.
        field: &'static str,
        /// The offending value.
        value: f64,
    },
    /// A value is outside its allowed interval `[min, max)`.
    #[error("{field} must be in [{min}, {max}), got {value}")]
    OutOfRange {
        /// Name of the field at fault, e.g. `hysteresis`.
        field: &'static str,
        /// The offending value.
        value: f64,
        /// Smallest allowed value.
        min: f64,
        /// Allowed values are below this.
        max: f64,
    },
}

/// `T` → `f64` for error messages.
pub(crate) fn to_f64<T: RealField + Copy>(x: T) -> f64 {
    x.to_subset().unwrap_or(f64::NAN)
}

/// Every component finite, else [`StrategyError::NonFinite`].
pub(crate) fn check_finite_vec<T: RealField + Copy>(
    v: &Vector3<T>,
    field: &'static str,
) -> Result<(), StrategyError> {
    if crate::filter::vector_is_finite(v) {
        Ok(())
    } else {
        Err(StrategyError::NonFinite { field })
    }
}

/// Finite and ≥ 0 (every component).
pub(crate) fn check_non_negative_vec<T: RealField + Copy>(
    v: &Vector3<T>,
    field: &'static str,
) -> Result<(), StrategyError> {
    check_finite_vec(v, field)?;
    for c in v.iter() {
        check_non_negative(*c, field)?;
    }
    Ok(())
}

/// Finite and ≥ 0.
pub(crate) fn check_non_negative<T: RealField + Copy>(
    x: T,
    field: &'static str,
) -> Result<(), StrategyError> {
    if !x.is_finite() {
        return Err(StrategyError::NonFinite { field });
    }
    if x < T::zero() {
        return Err(StrategyError::Negative {
            field,
            value: to_f64(x),
        });
    }
    Ok(())
}

/// Finite and > 0.
pub(crate) fn check_positive<T: RealField + Copy>(
    x: T,
    field: &'static str,
) -> Result<(), StrategyError> {
    if !x.is_finite() {
        return Err(StrategyError::NonFinite { field });
    }
    if x <= T::zero() {
        return Err(StrategyError::NotPositive {
            field,
            value: to_f64(x),
        });
    }
    Ok(())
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
    }

    #[test]
    fn checks_name_the_field() {
        let bad = Vector3::new(1.0, f64::NAN, 0.0);
        assert_eq!(
            check_finite_vec(&bad, "lever_arm"),
            Err(StrategyError::NonFinite { field: "lever_arm" })
        );
        assert_eq!(
            check_non_negative_vec(&Vector3::new(0.0, -1.0, 0.0), "gyro_error_bound"),
            Err(StrategyError::Negative {
                field: "gyro_error_bound",
                value: -1.0
            })
        );
        assert_eq!(
            check_positive(0.0f32, "time_constant"),
            Err(StrategyError::NotPositive {
                field: "time_constant",
                value: 0.0
            })
        );
        let msg = check_positive(-2.0, "time_constant")
            .unwrap_err()
            .to_string();
        assert!(msg.contains("time_constant") && msg.contains("-2"), "{msg}");
    }
}
