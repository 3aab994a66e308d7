//! The frequency-threshold strategy against the closed forms and exact motions.

use super::*;
use crate::motion::{AngularMotion, AngularVibration, RateMoments};
use crate::rectification::{low_pass_dc_residual, mechanical_dc_residual};
use approx::assert_relative_eq;

fn config() -> FrequencyThresholdConfig {
    FrequencyThresholdConfig::from_degrees(LowPassSpec::new(2, 0.05).unwrap(), 0.2)
}

fn strategy(fs: f64) -> FrequencyThreshold<f64> {
    config()
        .build(&Stream::new(Vector3::x(), fs).unwrap())
        .unwrap()
}

fn input(f_p: Vector3<f64>, omega_gyro: Vector3<f64>) -> CentripetalInput<f64> {
    CentripetalInput { f_p, omega_gyro }
}

#[test]
fn run_time_residuals_equal_the_design_time_ones() {
    let r = Vector3::new(0.3, -0.7, 0.5);
    let dw = Vector3::new(0.003, -0.001, 0.002);
    let m = Vector3::new(0.01, 0.2, -0.05);
    let c = Matrix3::new(0.4, 0.1, -0.05, 0.1, 0.3, 0.02, -0.05, 0.02, 0.1);
    let moments = RateMoments {
        mean: m,
        second_moment: c + m * m.transpose(),
    };
    assert_relative_eq!(
        low_pass_residual(&c, &m, &r),
        low_pass_dc_residual(&moments, &r),
        max_relative = 1e-14
    );
    assert_relative_eq!(
        mechanical_residual(&m, &dw, &r),
        mechanical_dc_residual(&moments, &r, &dw),
        max_relative = 1e-14
    );
}

#[test]
fn no_motion_stays_mechanical() {
    let s = strategy(100.0);
    let mut st = s.init();
    let bias = Vector3::repeat(0.2f64.to_radians());
    for _ in 0..5000 {
        s.step(&mut st, input(Vector3::new(0.0, 0.0, 9.8), bias));
    }
    assert_eq!(st.mode(), CentripetalMode::MechanicalLowPass);
    assert_eq!(st.switches(), 0);
    assert!(st.estimate().is_none());
    // f32 too
    let s: FrequencyThreshold<f32> = config()
        .build(&Stream::new(Vector3::x(), 100.0).unwrap())
        .unwrap();
    let mut st = s.init();
    for _ in 0..5000 {
        s.step(
            &mut st,
            CentripetalInput {
                f_p: Vector3::new(0.0, 0.0, 9.8),
                omega_gyro: bias.cast::<f32>(),
            },
        );
    }
    assert!(st.estimate().is_none());
    assert_eq!(st.mode(), CentripetalMode::MechanicalLowPass);
}

#[test]
fn steady_turn_stays_mechanical() {
    // a 29 °/s turn is not a vibration: no period, no estimate, no low-pass
    let s = strategy(100.0);
    let mut st = s.init();
    let w = Vector3::new(0.0, 0.0, 0.5);
    for _ in 0..30_000 {
        s.step(&mut st, input(centripetal(&w, &Vector3::x()), w));
    }
    assert_eq!(st.mode(), CentripetalMode::MechanicalLowPass);
    assert_eq!(st.switches(), 0);
    assert!(st.estimate().is_none());
}

#[test]
fn the_threshold_is_where_the_decision_changes() {
    // a clean estimate of the eq. 5 vibration with the paper's error (+δ on every axis):
    // the strategy's Ω* is the exact-norm root of the true hypothesis
    let s = strategy(50.0);
    let v = AngularVibration::from_degrees_hz(5.0, 5.0, 0.4);
    let dw = Vector3::repeat(0.2f64.to_radians());
    let mut st = s.init();
    for k in 0..(50.0 * 2.5 * 8.0) as usize {
        let w = v.rate(k as f64 / 50.0);
        s.step(&mut st, input(centripetal(&w, &Vector3::x()), w + dw));
    }
    let got = s.threshold(&st).unwrap();
    let want = crate::rectification::ThresholdProblem::new(
        v.pitch_amplitude,
        v.roll_amplitude,
        Vector3::x(),
        dw,
    )
    .unwrap()
    .numeric()
    .unwrap();
    assert_relative_eq!(got, want, max_relative = 2e-3);
    // and the decision at the estimate agrees with the side of Ω*
    let e = st.estimate().unwrap();
    assert!(e.angular_frequency > got);
    assert_eq!(s.params.lever_arm, Vector3::x());
    assert!(prefer_mechanical(&s.params, e, CentripetalMode::LowPass));
}
