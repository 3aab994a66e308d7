//! Rectification analysis: the DC residual each centripetal strategy leaves, analytically
//! (eq. 8 generalised to any lever arm and any rate moments, `docs/model.md`) and numerically
//! (by running a strategy over a simulated vibration of eq. 5–6).
//!
//! Residual means "estimate − truth" of the reference-point specific force, averaged over
//! whole periods. With `Σ = ⟨ω ωᵀ⟩`, `m = ⟨ω⟩` and a constant gyro error `Δω = ω_g − ω`:
//!
//! ```text
//! low-pass:               ⟨W(ω)⟩ r = (Σ − tr Σ I) r
//! mechanical (+ low-pass): ⟨W(ω) − W(ω_g)⟩ r = −(m Δωᵀ + Δω mᵀ − 2 (m·Δω) I + Δω Δωᵀ − |Δω|² I) r
//! ```
//!
//! The low-pass filter has unit DC gain, so filtering never changes these DCs; it only
//! removes the AC around them.

use crate::centripetal::{
    BuildCentripetal, CentripetalInput, CentripetalMode, CentripetalStrategy,
};
use crate::error::{ParameterError, Requirement};
use crate::kinematics::centripetal;
use crate::motion::{AngularMotion, AngularVibration, RateMoments};
use crate::process::Process;
use crate::stream::Stream;
use crate::stream::to_f64;
use nalgebra::{Matrix3, RealField, Vector3};

mod threshold;

pub use threshold::{ResidualNorms, ThresholdProblem};

/// Every component finite.
pub(crate) fn check_finite_vec<T: RealField + Copy>(
    v: &Vector3<T>,
    field: &'static str,
) -> Result<(), ParameterError> {
    Requirement::Finite.check_all(field, v.iter().map(|c| to_f64(*c)))
}

/// Finite and ≥ 0.
pub(crate) fn check_non_negative<T: RealField + Copy>(
    x: T,
    field: &'static str,
) -> Result<(), ParameterError> {
    Requirement::NonNegative.check(field, to_f64(x)).map(|_| ())
}

/// Finite and > 0.
pub(crate) fn check_positive<T: RealField + Copy>(
    x: T,
    field: &'static str,
) -> Result<(), ParameterError> {
    Requirement::Positive.check(field, to_f64(x)).map(|_| ())
}

/// The small-angle moments of the vibration of eq. 5 (rate of eq. 7): the mean
/// `m = (0, 0, θ_m γ_m Ω / 2)` and `Σ = diag(θ_m² Ω²/2, γ_m² Ω²/2, 3 γ_m² θ_m² Ω²/8)`, whose
/// diagonal is eq. 8 (the off-diagonal DCs of eq. 7 vanish).
/// [`AngularVibration::rate_moments`] gives the exact moments of eq. 6.
pub fn small_angle_moments(vibration: &AngularVibration) -> RateMoments {
    let w = vibration.angular_frequency;
    RateMoments {
        mean: Vector3::new(
            0.0,
            0.0,
            vibration.pitch_amplitude * vibration.roll_amplitude * w / 2.0,
        ),
        second_moment: Matrix3::from_diagonal(&vibration.eq8_squared_rate_dc()),
    }
}

/// The DC residual of low-pass filtering, `⟨W(ω)⟩ r = (Σ − tr Σ I) r` (m/s²): eq. 8
/// generalised to any lever arm `r` (m) and rate moments. Body frame.
pub fn low_pass_dc_residual(moments: &RateMoments, lever_arm: &Vector3<f64>) -> Vector3<f64> {
    let s = &moments.second_moment;
    s * lever_arm - lever_arm * s.trace()
}

/// The DC residual of mechanical compensation (with or without low-pass) with a constant
/// gyro error `Δω` (rad/s), `⟨W(ω) − W(ω + Δω)⟩ r` (m/s², `docs/model.md`):
/// `−(m Δωᵀ + Δω mᵀ − 2 (m·Δω) I + Δω Δωᵀ − |Δω|² I) r`.
pub fn mechanical_dc_residual(
    moments: &RateMoments,
    lever_arm: &Vector3<f64>,
    gyro_error: &Vector3<f64>,
) -> Vector3<f64> {
    let (m, d, r) = (&moments.mean, gyro_error, lever_arm);
    -(m * d.dot(r) + d * m.dot(r) - r * (2.0 * m.dot(d)) + d * d.dot(r) - r * d.norm_squared())
}

/// The DC residual of a strategy in `mode` (m/s²): [`low_pass_dc_residual`] for
/// [`CentripetalMode::LowPass`], [`mechanical_dc_residual`] for the other two (filtering
/// does not change the DC).
pub fn dc_residual(
    mode: CentripetalMode,
    moments: &RateMoments,
    lever_arm: &Vector3<f64>,
    gyro_error: &Vector3<f64>,
) -> Vector3<f64> {
    match mode {
        CentripetalMode::LowPass => low_pass_dc_residual(moments, lever_arm),
        CentripetalMode::Mechanical | CentripetalMode::MechanicalLowPass => {
            mechanical_dc_residual(moments, lever_arm, gyro_error)
        }
    }
}

/// How to simulate a strategy for [`simulate_dc_residual`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct SimulationSettings {
    /// Sample rate, Hz (the strategy is built for it).
    pub sample_rate: f64,
    /// Time to run before averaging starts (filter settling, estimator warm-up), s.
    pub settle_time: f64,
    /// Number of whole vibration periods to average over (≥ 1).
    pub periods: u32,
}

impl SimulationSettings {
    /// Settings: `sample_rate` (Hz), `settle_time` (s) before averaging, `periods` averaged
    /// (validated by [`simulate_dc_residual`]).
    pub const fn new(sample_rate: f64, settle_time: f64, periods: u32) -> Self {
        Self {
            sample_rate,
            settle_time,
            periods,
        }
    }
}

/// What [`simulate_dc_residual`] measured; `M` is the strategy's mode type.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct SimulatedResidual<M> {
    /// The output error averaged over the whole periods after settling, m/s². Body frame.
    pub dc: Vector3<f64>,
    /// The mode at the end of the run.
    pub final_mode: M,
    /// Mode changes over the whole run.
    pub switches: usize,
    /// Mode changes inside the averaging window (0 for a clean measurement).
    pub switches_while_averaging: usize,
    /// Samples simulated.
    pub samples: usize,
}

/// Build the strategy of `config` for the triad at `lever_arm` sampled at
/// `settings.sample_rate`, run it over the vibration of eq. 5–6 and measure its DC residual.
///
/// The reference point does not accelerate and gravity is left out (`f = 0`): the strategies
/// are affine in `f` and the filters have unit DC gain, so gravity changes no DC residual
/// and would only add rounding. The triad at `lever_arm` (m) reads `f_P = W(ω(t)) r` with the
/// exact rate of eq. 6 (the tangential term is taken as already removed, as the trait
/// requires); the gyro reads `ω(t) + gyro_error` (rad/s). The strategy runs from its
/// [`Process::init`] state for `settle_time`, then its output is averaged over
/// exactly `periods` vibration periods (trapezoid rule, the last partial sample interpolated).
/// Cost: `(settle_time + periods·2π/Ω)·sample_rate` strategy steps, no allocation.
///
/// # Errors
/// A [`ParameterError`] naming `sample_rate`, `settle_time`, `periods`, `angular_frequency`,
/// `pitch_amplitude`, `roll_amplitude`, `lever_arm` or `gyro_error`, or the configuration's
/// own error when it cannot be built for this stream.
pub fn simulate_dc_residual<T, C>(
    config: &C,
    vibration: &AngularVibration,
    lever_arm: &Vector3<f64>,
    gyro_error: &Vector3<f64>,
    settings: &SimulationSettings,
) -> Result<SimulatedResidual<<C::Strategy as CentripetalStrategy<T>>::Mode>, ParameterError>
where
    T: RealField + Copy,
    C: BuildCentripetal<T>,
{
    check_positive(settings.sample_rate, "sample_rate")?;
    check_non_negative(settings.settle_time, "settle_time")?;
    if settings.periods == 0 {
        return Err(ParameterError::new("periods", Requirement::Positive, 0.0));
    }
    check_positive(vibration.angular_frequency, "angular_frequency")?;
    check_non_negative(vibration.pitch_amplitude, "pitch_amplitude")?;
    check_non_negative(vibration.roll_amplitude, "roll_amplitude")?;
    check_finite_vec(lever_arm, "lever_arm")?;
    check_finite_vec(gyro_error, "gyro_error")?;
    let to_t = |v: &Vector3<f64>| v.map(|x| nalgebra::convert::<f64, T>(x));
    let strategy = config.build(&Stream::new(to_t(lever_arm), settings.sample_rate)?)?;

    let fs = settings.sample_rate;
    let dt = 1.0 / fs;
    let period = core::f64::consts::TAU / vibration.angular_frequency;
    let start = (settings.settle_time * fs).ceil() as usize;
    let window = f64::from(settings.periods) * period * fs; // samples, fractional
    let full = crate::math::floor(window) as usize;
    let frac = window - full as f64;
    let end = start + full + 1; // last sample index needed (for the interpolated tail)

    let to_f64 = |v: &Vector3<T>| v.map(crate::stream::to_f64);

    let mut state = strategy.init();
    let mut sum = Vector3::zeros();
    let mut prev_err = Vector3::zeros();
    let mut final_mode = strategy.mode(&state);
    let (mut switches, mut switches_avg) = (0, 0);
    for k in 0..=end {
        let t = k as f64 * dt;
        let w = vibration.rate(t);
        let input = CentripetalInput {
            f_p: to_t(&centripetal(&w, lever_arm)),
            omega_gyro: to_t(&(w + gyro_error)),
        };
        let err = to_f64(&strategy.step(&mut state, input)); // truth is f = 0
        let mode = strategy.mode(&state);
        if k > 0 && mode != final_mode {
            switches += 1;
            if k > start {
                switches_avg += 1;
            }
        }
        final_mode = mode;
        // trapezoid over [start, start + full] plus the fractional interval after it
        if k > start && k <= start + full {
            sum += (prev_err + err) * 0.5;
        } else if k == end && frac > 0.0 {
            let tail = prev_err + (err - prev_err) * frac;
            sum += (prev_err + tail) * (0.5 * frac);
        }
        prev_err = err;
    }
    Ok(SimulatedResidual {
        dc: sum / window,
        final_mode,
        switches,
        switches_while_averaging: switches_avg,
        samples: end + 1,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checks_name_the_field() {
        let bad = Vector3::new(1.0, f64::NAN, 0.0);
        let e = check_finite_vec(&bad, "lever_arm").unwrap_err();
        assert_eq!((e.field, e.requirement), ("lever_arm", Requirement::Finite));
        let e = Requirement::NonNegative
            .check_all("gyro_error_bound", [0.0, -1.0, 0.0])
            .unwrap_err();
        assert_eq!(
            e,
            ParameterError::new("gyro_error_bound", Requirement::NonNegative, -1.0)
                .with_component(1)
        );
        let e = check_positive(0.0f32, "time_constant").unwrap_err();
        assert_eq!(
            e,
            ParameterError::new("time_constant", Requirement::Positive, 0.0)
        );
        let msg = check_positive(-2.0, "time_constant")
            .unwrap_err()
            .to_string();
        assert!(msg.contains("time_constant") && msg.contains("-2"), "{msg}");
    }

    use crate::centripetal::{LowPassConfig, MechanicalConfig, MechanicalLowPassConfig};
    use crate::filter::LowPassSpec;
    use approx::assert_relative_eq;

    #[test]
    fn eq8_is_the_small_angle_diagonal() {
        let v = AngularVibration::from_degrees_hz(2.0, 3.0, 1.5);
        let m = small_angle_moments(&v);
        let eq8 = v.eq8_squared_rate_dc();
        for i in 0..3 {
            assert_eq!(m.second_moment[(i, i)], eq8[i]);
        }
        // r along x: the residual is −(Σyy + Σzz) r on x, the paper's eq. 8 combination
        let e = low_pass_dc_residual(&m, &Vector3::x());
        assert_relative_eq!(e, Vector3::new(-(eq8.y + eq8.z), 0.0, 0.0), epsilon = 1e-15);
    }

    #[test]
    fn mechanical_residual_is_the_average_of_the_exact_difference() {
        // ⟨W(ω) − W(ω + Δω)⟩ r over a sampled period equals the closed expression
        let v = AngularVibration::from_degrees_hz(8.0, 6.0, 2.0);
        let r = Vector3::new(0.2, -0.4, 1.0);
        let d = Vector3::new(0.01, -0.02, 0.015);
        let n = 4096;
        let mut acc = Vector3::zeros();
        let p = core::f64::consts::TAU / v.angular_frequency;
        for k in 0..n {
            let w = v.rate(p * k as f64 / n as f64);
            acc += centripetal(&w, &r) - centripetal(&(w + d), &r);
        }
        let m = v.rate_moments();
        assert_relative_eq!(
            acc / n as f64,
            mechanical_dc_residual(&m, &r, &d),
            epsilon = 1e-13
        );
        let mut acc = Vector3::zeros();
        for k in 0..n {
            acc += centripetal(&v.rate(p * k as f64 / n as f64), &r);
        }
        assert_relative_eq!(
            acc / n as f64,
            low_pass_dc_residual(&m, &r),
            epsilon = 1e-12
        );
        assert_eq!(
            dc_residual(CentripetalMode::Mechanical, &m, &r, &d),
            mechanical_dc_residual(&m, &r, &d)
        );
    }

    #[test]
    fn simulation_agrees_with_the_analysis() {
        let v = AngularVibration::from_degrees_hz(10.0, 10.0, 2.0);
        let r = Vector3::new(1.0, 0.0, 0.0);
        let d = Vector3::repeat(0.2f64.to_radians());
        let fs = 200.0;
        let f = LowPassSpec::new(4, 0.5).unwrap();
        let set = SimulationSettings {
            sample_rate: fs,
            settle_time: 30.0,
            periods: 4,
        };
        let m = v.rate_moments();
        let lp = simulate_dc_residual::<f64, _>(&LowPassConfig::new(f), &v, &r, &d, &set).unwrap();
        assert_relative_eq!(
            lp.dc,
            low_pass_dc_residual(&m, &r),
            max_relative = 1e-6,
            epsilon = 1e-9
        );
        let me = simulate_dc_residual::<f64, _>(&MechanicalConfig, &v, &r, &d, &set).unwrap();
        let ml = simulate_dc_residual::<f64, _>(&MechanicalLowPassConfig::new(f), &v, &r, &d, &set)
            .unwrap();
        let want = mechanical_dc_residual(&m, &r, &d);
        assert_relative_eq!(me.dc, want, max_relative = 1e-6, epsilon = 1e-10);
        assert_relative_eq!(ml.dc, want, max_relative = 1e-6, epsilon = 1e-10);
        assert_eq!(lp.switches, 0);
        assert_eq!(lp.final_mode, CentripetalMode::LowPass);
    }

    #[test]
    fn settings_are_validated() {
        let v = AngularVibration::from_degrees_hz(1.0, 1.0, 1.0);
        let ok = SimulationSettings {
            sample_rate: 100.0,
            settle_time: 0.0,
            periods: 1,
        };
        let run = |v: &AngularVibration, set: &SimulationSettings| {
            simulate_dc_residual::<f64, _>(
                &MechanicalConfig,
                v,
                &Vector3::x(),
                &Vector3::zeros(),
                set,
            )
            .map(|_| ())
            .map_err(|e| e.field)
        };
        assert!(run(&v, &ok).is_ok());
        let bad_rate = SimulationSettings {
            sample_rate: 0.0,
            ..ok
        };
        assert_eq!(run(&v, &bad_rate), Err("sample_rate"));
        let bad_settle = SimulationSettings {
            settle_time: -1.0,
            ..ok
        };
        assert_eq!(run(&v, &bad_settle), Err("settle_time"));
        assert_eq!(
            run(&v, &SimulationSettings { periods: 0, ..ok }),
            Err("periods")
        );
        let still = AngularVibration {
            angular_frequency: 0.0,
            ..v
        };
        assert_eq!(run(&still, &ok), Err("angular_frequency"));
        let bad = AngularVibration {
            roll_amplitude: f64::NAN,
            ..v
        };
        assert_eq!(run(&bad, &ok), Err("roll_amplitude"));
        let e = simulate_dc_residual::<f64, _>(
            &MechanicalConfig,
            &v,
            &Vector3::x(),
            &Vector3::repeat(f64::NAN),
            &ok,
        )
        .unwrap_err();
        assert_eq!(e.field, "gyro_error");
    }
}
