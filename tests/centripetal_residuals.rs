//! The centripetal strategies' rectification residuals (paper sections 2.1, 2.2, 3 and 4.1):
//! low-pass and mechanical by simulation against the analysis, the derived threshold, f32
//! against f64, and the validation of every configuration.
//!
//! The paper's setting (§4.1): gyro error 0.2 °/s on every axis, lever arm 1 m, pitch and
//! roll amplitudes up to 10°. The lever arm is taken along body x, the only lever arm the
//! paper states (§1, `r_x = r`); `docs/threshold.md` gives the numbers for y and z too.

mod common;

use common::centripetal::*;
use leverarm::centripetal::{
    BuildCentripetal, FrequencyThresholdConfig, LowPassConfig, MechanicalConfig,
    MechanicalLowPassConfig,
};
use leverarm::error::{ParameterError, Requirement};
use leverarm::filter::ButterworthLowPass;
use leverarm::motion::AngularVibration;
use leverarm::rectification::{
    SimulationSettings, ThresholdProblem, low_pass_dc_residual, mechanical_dc_residual,
    simulate_dc_residual, small_angle_moments,
};
use leverarm::stream::Stream;
use nalgebra::Vector3;

#[test]
fn low_pass_residual_matches_the_analytic_dc_residual_under_eq5_vibration() {
    let fs = 200.0;
    let set = SimulationSettings::new(fs, 20.0, 6);
    let s = LowPassConfig::new(lpf());
    for &(tm, gm, hz) in &[
        (10.0, 10.0, 2.0),
        (5.0, 2.0, 7.5),
        (1.0, 1.0, 3.0),
        (10.0, 4.0, 15.0),
    ] {
        let v = AngularVibration::from_degrees_hz(tm, gm, hz);
        for r in [Vector3::x(), Vector3::z(), Vector3::new(0.4, -0.3, 0.8)] {
            let sim = simulate_dc_residual::<f64, _>(&s, &v, &r, &gyro_error(), &set).unwrap();
            let exact = low_pass_dc_residual(&v.rate_moments(), &r);
            assert!(
                (sim.dc - exact).norm() < 1e-6 * exact.norm(),
                "{tm}° {gm}° {hz} Hz r={r:?}: {:?} vs {exact:?}",
                sim.dc
            );
            // eq. 8 (small angle) is a few per cent off at 10°, close at 1°
            let eq8 = low_pass_dc_residual(&small_angle_moments(&v), &r);
            let rel = (sim.dc - eq8).norm() / exact.norm();
            let tol = if tm.max(gm) > 5.0 { 0.03 } else { 0.005 };
            assert!(rel < tol, "{tm}° {gm}° {hz} Hz: eq. 8 off by {rel}");
        }
    }
    // the paper's statement of eq. 8 for r along x: −(γ_m²Ω²/2 + 3γ_m²θ_m²Ω²/8) r on x only
    let v = AngularVibration::from_degrees_hz(1.0, 1.0, 3.0);
    let sim = simulate_dc_residual::<f64, _>(&s, &v, &Vector3::x(), &gyro_error(), &set).unwrap();
    let dc8 = v.eq8_squared_rate_dc();
    assert!((sim.dc.x + dc8.y + dc8.z).abs() < 1e-3 * (dc8.y + dc8.z));
    assert!(sim.dc.y.abs() < 1e-9 && sim.dc.z.abs() < 1e-9);
}

#[test]
fn mechanical_residual_scales_with_the_gyro_error() {
    let fs = 200.0;
    let set = SimulationSettings::new(fs, 20.0, 6);
    let r = Vector3::new(0.2, 0.5, 1.0);
    let dw = Vector3::new(0.2, -0.1, 0.15).map(f64::to_radians);
    let ml = MechanicalLowPassConfig::new(lpf());
    let me = MechanicalConfig;

    // m = 0 (pitch only, no roll): the residual is −W(Δω) r, quadratic in Δω
    let v = AngularVibration::from_degrees_hz(10.0, 0.0, 4.0);
    assert!(v.rate_moments().mean.norm() < 1e-15);
    let e1 = simulate_dc_residual::<f64, _>(&ml, &v, &r, &dw, &set)
        .unwrap()
        .dc;
    let e2 = simulate_dc_residual::<f64, _>(&ml, &v, &r, &(dw * 2.0), &set)
        .unwrap()
        .dc;
    assert!((e2 - e1 * 4.0).norm() < 1e-6 * e2.norm(), "{e1:?} {e2:?}");
    let quad = -(dw * dw.dot(&r) - r * dw.norm_squared());
    assert!((e1 - quad).norm() < 1e-6 * quad.norm());

    // m ≠ 0 (the coning mean of eq. 7, θ_m γ_m Ω / 2 on z): a linear part in Δω dominates at
    // high frequency; e(kΔω) = k·lin + k²·quad exactly
    let v = AngularVibration::from_degrees_hz(10.0, 10.0, 10.0);
    let e1 = simulate_dc_residual::<f64, _>(&ml, &v, &r, &dw, &set)
        .unwrap()
        .dc;
    let e2 = simulate_dc_residual::<f64, _>(&ml, &v, &r, &(dw * 2.0), &set)
        .unwrap()
        .dc;
    let lin = e1 * 2.0 - e2 * 0.5; // k=1: lin + quad; k=2: 2 lin + 4 quad
    let m = v.rate_moments();
    let lin_exact = -(m.mean * dw.dot(&r) + dw * m.mean.dot(&r) - r * (2.0 * m.mean.dot(&dw)));
    assert!((lin - lin_exact).norm() < 1e-5 * lin_exact.norm());
    let ratio = e2.norm() / e1.norm();
    assert!((ratio - 2.0).abs() < 0.05, "linear regime: ratio {ratio}");
    // mechanical without the filter has the same DC
    let e_me = simulate_dc_residual::<f64, _>(&me, &v, &r, &dw, &set)
        .unwrap()
        .dc;
    assert!((e_me - e1).norm() < 1e-6 * e1.norm());
    // and a perfect gyro leaves nothing
    let e0 = simulate_dc_residual::<f64, _>(&ml, &v, &r, &Vector3::zeros(), &set)
        .unwrap()
        .dc;
    assert!(e0.norm() < 1e-9);
}

#[test]
fn derived_threshold_falls_as_the_amplitude_grows() {
    // paper §4.1, fig. 6: "as the amplitude grows the angular-frequency threshold falls
    // rapidly". Golden values (Hz) from an independent numpy computation: the largest real
    // root of a²Ω⁴ − |b|²Ω² − 2(b·c)Ω − |c|² with the exact moments of eq. 6 on a 512-point
    // grid (numpy.roots), r = x, Δω = 0.2 °/s per axis.
    let golden = [
        (1.0, 0.07102),
        (2.0, 0.03578),
        (5.0, 0.01463),
        (10.0, 0.00755),
    ];
    let mut prev = f64::INFINITY;
    for (amp, hz) in golden {
        let p =
            ThresholdProblem::from_degrees(amp, amp, Vector3::x(), Vector3::repeat(0.2)).unwrap();
        let numeric = p.numeric().unwrap();
        let closed = p.closed_form().unwrap();
        assert!(
            (numeric / TAU - hz).abs() < 5e-5,
            "{amp}°: {} Hz",
            numeric / TAU
        );
        assert!((closed / numeric - 1.0).abs() < 0.01);
        assert!(closed < prev, "threshold must fall with amplitude");
        prev = closed;
        // roughly inversely proportional: Ω* ≈ √(2√6) Δω / γ_m for small amplitudes
        let approx = (2.0 * 6f64.sqrt()).sqrt() * 0.2f64.to_radians() / amp.to_radians();
        assert!(
            (closed / approx - 1.0).abs() < 0.08,
            "{amp}°: {closed} vs {approx}"
        );
    }
    // and it scales with the gyro error
    let a = ThresholdProblem::from_degrees(5.0, 5.0, Vector3::x(), Vector3::repeat(0.2)).unwrap();
    let b = ThresholdProblem::from_degrees(5.0, 5.0, Vector3::x(), Vector3::repeat(0.4)).unwrap();
    let ratio = b.closed_form().unwrap() / a.closed_form().unwrap();
    assert!((ratio - 2.0).abs() < 0.01, "{ratio}");
}

#[test]
fn f32_strategies_reproduce_the_f64_residuals() {
    let fs = 200.0;
    let set = SimulationSettings::new(fs, 20.0, 6);
    let r = Vector3::x();
    let v = AngularVibration::from_degrees_hz(10.0, 10.0, 2.0);
    let lp =
        simulate_dc_residual::<f32, _>(&LowPassConfig::new(lpf()), &v, &r, &gyro_error(), &set)
            .unwrap();
    let ml = simulate_dc_residual::<f32, _>(
        &MechanicalLowPassConfig::new(lpf()),
        &v,
        &r,
        &gyro_error(),
        &set,
    )
    .unwrap();
    let m = v.rate_moments();
    let want_lp = low_pass_dc_residual(&m, &r);
    let want_me = mechanical_dc_residual(&m, &r, &gyro_error());
    assert!(
        (lp.dc - want_lp).norm() < 1e-5 * want_lp.norm(),
        "{:?}",
        lp.dc
    );
    assert!(
        (ml.dc - want_me).norm() < 1e-3 * want_me.norm(),
        "{:?} vs {want_me:?}",
        ml.dc
    );
}

#[test]
fn every_validation_rule_names_its_field() {
    let stream = Stream::new(Vector3::x(), 100.0).unwrap();
    let ok = FrequencyThresholdConfig::from_degrees(spec(2, 1.0), 0.2);
    assert!(BuildCentripetal::<f64>::build(&ok, &stream).is_ok());
    // the config is non-exhaustive: change a field of a valid one
    let err = |change: &dyn Fn(&mut FrequencyThresholdConfig)| {
        let mut cfg = ok;
        change(&mut cfg);
        BuildCentripetal::<f64>::build(&cfg, &stream).unwrap_err()
    };
    let nan = f64::NAN;
    let e = err(&|c| c.gyro_error_bound = Vector3::new(0.0, nan, 0.0));
    assert_eq!((e.field, e.component), ("gyro_error_bound", Some(1)));
    assert_eq!(
        err(&|c| c.gyro_error_bound = Vector3::new(0.0, 0.0, -1e-3)),
        ParameterError::new("gyro_error_bound", Requirement::NonNegative, -1e-3).with_component(2)
    );
    for bad in [0, 9] {
        let e = err(&|c| c.trust_periods = bad);
        assert_eq!((e.field, e.value), ("trust_periods", f64::from(bad)));
        assert_eq!(e.requirement, Requirement::IntegerIn { min: 1, max: 8 });
    }
    for good in [1, 8] {
        let mut cfg = ok;
        cfg.trust_periods = good;
        assert!(BuildCentripetal::<f64>::build(&cfg, &stream).is_ok());
    }
    for bad in [0.0, -0.1, 1.0, nan] {
        assert_eq!(err(&|c| c.period_tolerance = bad).field, "period_tolerance");
    }
    // f = 100 Hz: at least 4 sample intervals
    for bad in [0.0, -1.0, 0.039, f64::INFINITY] {
        assert_eq!(err(&|c| c.max_period = bad).field, "max_period", "{bad}");
    }
    for bad in [-0.01, 0.5, 2.0, nan] {
        assert_eq!(err(&|c| c.hysteresis = bad).field, "hysteresis");
    }
    assert_eq!(
        err(&|c| c.gyro_noise_std = Some(-1e-4)).field,
        "gyro_noise_std"
    );
    // any hold is valid, none included
    let mut cfg = ok;
    cfg.hold_periods = 0;
    assert!(BuildCentripetal::<f64>::build(&cfg, &stream).is_ok());
    // the messages name the field, its requirement and the value
    assert_eq!(
        err(&|c| c.hysteresis = 0.7).to_string(),
        "hysteresis must be in [0, 0.5), got 0.7"
    );
    assert_eq!(
        err(&|c| c.trust_periods = 12).to_string(),
        "trust_periods must be an integer in 1..=8, got 12"
    );
    // the filter is checked against the stream's rate when it is built
    let mut cfg = ok;
    cfg.low_pass = spec(2, 60.0);
    assert_eq!(
        BuildCentripetal::<f64>::build(&cfg, &stream)
            .unwrap_err()
            .field,
        "cutoff"
    );

    // the design-time problem
    let e =
        ThresholdProblem::from_degrees(-1.0, 1.0, Vector3::x(), Vector3::repeat(0.2)).unwrap_err();
    assert_eq!((e.field, e.value), ("pitch_amplitude", -1f64.to_radians()));
    // the filter's rules
    let field = |r: Result<ButterworthLowPass<f32>, ParameterError>| r.unwrap_err().field;
    assert_eq!(field(ButterworthLowPass::new(0, 1.0, 10.0)), "order");
    assert_eq!(field(ButterworthLowPass::new(9, 1.0, 10.0)), "order");
    assert_eq!(field(ButterworthLowPass::new(2, 1.0, -10.0)), "sample_rate");
    assert_eq!(field(ButterworthLowPass::new(2, 5.0, 10.0)), "cutoff");
}
