//! Integration tests of the centripetal strategies (paper sections 2.1, 2.2, 3 and 4.1):
//! rectification residuals by simulation against the analysis, the derived threshold, the
//! online estimator, hysteresis and validation.
//!
//! The paper's setting (§4.1): gyro error 0.2 °/s on every axis, lever arm 1 m, pitch and
//! roll amplitudes up to 10°. The lever arm is taken along body x, the only lever arm the
//! paper states (§1, `r_x = r`); `docs/threshold.md` gives the numbers for y and z too.

use leverarm::centripetal::{
    BuildCentripetal, CentripetalInput, CentripetalMode, FrequencyThreshold,
    FrequencyThresholdConfig, LowPassConfig, MechanicalConfig, MechanicalLowPassConfig,
    SimulationSettings, ThresholdProblem, VibrationShape, low_pass_dc_residual,
    mechanical_dc_residual, simulate_dc_residual, small_angle_moments, worst_sign_threshold,
};
use leverarm::error::{ParameterError, Requirement};
use leverarm::filter::{ButterworthLowPass, LowPassSpec};
use leverarm::motion::{AngularMotion, AngularVibration};
use leverarm::process::{Guarded, Process};
use leverarm::stream::Stream;
use nalgebra::Vector3;

const TAU: f64 = std::f64::consts::TAU;

fn gyro_error() -> Vector3<f64> {
    Vector3::repeat(0.2f64.to_radians())
}

fn analytic_norms(v: &AngularVibration, r: &Vector3<f64>, dw: &Vector3<f64>) -> (f64, f64) {
    let m = v.rate_moments();
    (
        low_pass_dc_residual(&m, r).norm(),
        mechanical_dc_residual(&m, r, dw).norm(),
    )
}

fn lpf() -> LowPassSpec {
    LowPassSpec::new(4, 0.5).unwrap()
}

fn spec(order: usize, cutoff: f64) -> LowPassSpec {
    LowPassSpec::new(order, cutoff).unwrap()
}

/// The threshold strategy of `cfg` for the triad at `r` sampled at `fs`.
fn threshold(
    cfg: FrequencyThresholdConfig<f64>,
    r: Vector3<f64>,
    fs: f64,
) -> FrequencyThreshold<f64> {
    cfg.build(&Stream::new(r, fs).unwrap()).unwrap()
}

fn input(f_p: Vector3<f64>, omega_gyro: Vector3<f64>) -> CentripetalInput<f64> {
    CentripetalInput { f_p, omega_gyro }
}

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

/// Sample rate for a vibration at `hz`: at least 20 samples per period, at least 20 Hz.
fn rate_for(hz: f64) -> f64 {
    (20.0 * hz).max(20.0)
}

/// The paper's §4.1 comparison, as a test: amplitudes 1, 2, 5, 10°, r = 1 m along x,
/// Δω = 0.2 °/s per axis, a 12-point log sweep over 0.01–20 Hz. At every point the
/// threshold strategy, simulated with its online estimator, must leave a DC residual within
/// 10 % of the smaller of the low-pass and mechanical residuals (evaluated analytically with
/// the exact moments; both analyses are checked against simulation in the tests above).
#[test]
fn threshold_strategy_is_within_10_percent_of_the_better_method_over_the_sweep() {
    let r = Vector3::x();
    let dw = gyro_error();
    let freqs: Vec<f64> = (0..12)
        .map(|k| 0.01 * 2000f64.powf(k as f64 / 11.0))
        .collect();
    let mut both_modes_seen = [false; 2];
    for amp in [1.0, 2.0, 5.0, 10.0] {
        let omega_star = ThresholdProblem::from_degrees(amp, amp, r, Vector3::repeat(0.2))
            .unwrap()
            .numeric()
            .unwrap();
        for &hz in &freqs {
            let fs = rate_for(hz);
            let s = FrequencyThresholdConfig::from_degrees(spec(2, 0.05), 0.2, 100.0);
            let v = AngularVibration::from_degrees_hz(amp, amp, hz);
            // warm-up 2τ = 200 s, then settling
            let set = SimulationSettings::new(fs, 300.0, (20.0 * hz).ceil().max(1.0) as u32);
            let sim = simulate_dc_residual::<f64, _>(&s, &v, &r, &dw, &set).unwrap();
            let (lp, me) = analytic_norms(&v, &r, &dw);
            let best = lp.min(me);
            let got = sim.dc.norm();
            println!(
                "{amp:>4}° {hz:>8.4} Hz  Ω/Ω* {:>9.3}  low-pass {lp:.3e}  mechanical {me:.3e}  \
                 threshold {got:.3e} ({})",
                v.angular_frequency / omega_star,
                sim.final_mode
            );
            assert!(
                got <= 1.1 * best,
                "{amp}° at {hz:.4} Hz (Ω*/2π = {:.4} Hz): residual {got:.3e}, low-pass {lp:.3e}, \
                 mechanical {me:.3e}, mode {}",
                omega_star / TAU,
                sim.final_mode
            );
            assert_eq!(sim.switches_while_averaging, 0, "{amp}° {hz} Hz chattered");
            // away from the threshold the mode is the better one, not merely close enough
            let ratio = v.angular_frequency / omega_star;
            if !(0.9..=1.1).contains(&ratio) {
                let want = if ratio > 1.0 {
                    CentripetalMode::MechanicalLowPass
                } else {
                    CentripetalMode::LowPass
                };
                assert_eq!(sim.final_mode, want, "{amp}° at {hz} Hz");
            }
            both_modes_seen[(sim.final_mode == CentripetalMode::LowPass) as usize] = true;
        }
    }
    assert!(
        both_modes_seen[0] && both_modes_seen[1],
        "the sweep must cross a threshold"
    );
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
fn online_estimator_converges_on_a_pure_vibration() {
    // (pitch °, roll °, Hz, sample rate, τ)
    let cases = [
        (3.0, 5.0, 0.5, 50.0, 20.0),
        (10.0, 10.0, 15.0, 100.0, 2.0), // 6.7 samples per period: the asin correction matters
        (1.0, 2.0, 0.05, 10.0, 200.0),
        (6.0, 0.5, 4.0, 400.0, 5.0),
    ];
    for (tm, gm, hz, fs, tau) in cases {
        let lp = spec(2, 0.1f64.min(hz / 4.0));
        let s = threshold(
            FrequencyThresholdConfig::from_degrees(lp, 0.2, tau),
            Vector3::x(),
            fs,
        );
        let s32 = FrequencyThresholdConfig::from_degrees(lp, 0.2f32, tau as f32)
            .build(&Stream::new(Vector3::x(), fs).unwrap())
            .unwrap();
        let v = AngularVibration::from_degrees_hz(tm, gm, hz);
        let (mut st, mut st32) = (s.init(), s32.init());
        let n = (8.0 * tau * fs) as usize;
        for k in 0..n {
            let w = v.rate(k as f64 / fs) + gyro_error();
            s.step(&mut st, input(Vector3::zeros(), w));
            s32.step(
                &mut st32,
                CentripetalInput {
                    f_p: Vector3::zeros(),
                    omega_gyro: w.cast::<f32>(),
                },
            );
        }
        let e = st.estimate();
        let rel = |a: f64, b: f64| (a / b - 1.0).abs();
        assert!(
            rel(e.angular_frequency, v.angular_frequency) < 0.01,
            "{hz} Hz: Ω̂ {}",
            e.angular_frequency
        );
        // eq. 6 vs the eq. 7 fit: cos(γ cos Ωt) shrinks the x-rate by ≈ γ_m²/8
        assert!(
            rel(e.pitch_amplitude, v.pitch_amplitude) < 0.02,
            "{hz} Hz: θ̂ {}",
            e.pitch_amplitude
        );
        assert!(
            rel(e.roll_amplitude, v.roll_amplitude) < 0.02,
            "{hz} Hz: γ̂ {}",
            e.roll_amplitude
        );
        // the mean holds the gyro bias plus the coning mean of eq. 7, up to the EMA's ripple
        // of the oscillating rate, ≈ amplitude·Ω / (Ω τ)
        let m = v.rate_moments().mean + gyro_error();
        let ripple = v.pitch_amplitude.max(v.roll_amplitude) / tau;
        assert!(
            (e.mean_rate - m).norm() < 0.02 * m.norm() + 1.5 * ripple,
            "{hz} Hz: m̂"
        );
        let e32 = st32.estimate();
        assert!(rel(e32.angular_frequency as f64, v.angular_frequency) < 0.01);
        assert!(rel(e32.roll_amplitude as f64, v.roll_amplitude) < 0.02);
    }
    // without the finite-difference correction 15 Hz at 100 Hz would read 2 sin(ΩΔt/2)/Δt,
    // 3.6 % low: the case above would fail a 1 % check
    let w = TAU * 15.0;
    assert!((2.0 * (w * 0.005).sin() / 0.01) / w < 0.97);
}

/// A threshold strategy for 10° pitch, 5° roll, r = x, the paper's gyro error bound, a
/// short time constant of `tau_periods` vibration periods at the threshold, and the given
/// hysteresis and hold time (in periods).
fn chatter_strategy(
    omega: f64,
    hysteresis: f64,
    hold_periods: f64,
    fs: f64,
    noise: f64,
) -> FrequencyThreshold<f64> {
    let period = TAU / omega;
    let mut cfg = FrequencyThresholdConfig::new(spec(2, 0.01), gyro_error(), 3.0 * period);
    cfg.hysteresis = hysteresis;
    cfg.hold_time = hold_periods * period;
    cfg.gyro_noise_std = noise;
    threshold(cfg, Vector3::x(), fs)
}

/// Run `s` over the 10°/5° vibration at `omega` with seeded gyro noise (std `noise`) for
/// `periods` periods; returns the final state and the mean of Ω̂ / Ω*(estimate) over the
/// second half.
fn run_noisy(
    s: &FrequencyThreshold<f64>,
    omega: f64,
    fs: f64,
    noise: f64,
    periods: f64,
) -> (leverarm::centripetal::FrequencyThresholdState<f64>, f64) {
    let v = AngularVibration {
        pitch_amplitude: 10f64.to_radians(),
        roll_amplitude: 5f64.to_radians(),
        angular_frequency: omega,
    };
    let r = Vector3::x();
    let mut st = s.init();
    let mut seed = 0x9e37_79b9_7f4a_7c15u64;
    let mut white = || {
        // xorshift64*, uniform with standard deviation `noise`
        seed ^= seed >> 12;
        seed ^= seed << 25;
        seed ^= seed >> 27;
        let u = (seed.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64;
        (2.0 * u - 1.0) * 3f64.sqrt() * noise
    };
    let n = (periods * TAU / omega * fs) as usize;
    let (mut sum, mut count) = (0.0, 0);
    for k in 0..n {
        let truth = v.rate(k as f64 / fs);
        let w = truth + gyro_error() + Vector3::new(white(), white(), white());
        s.step(
            &mut st,
            input(leverarm::kinematics::centripetal(&truth, &r), w),
        );
        if k > n / 2 {
            sum += st.estimate().angular_frequency / s.threshold(&st).unwrap();
            count += 1;
        }
    }
    (st, sum / count as f64)
}

/// Switches over 40 periods at the frequency where the strategy's own estimate sits on its
/// threshold (found by one calibration run: Ω* from the estimated amplitudes does not depend
/// on Ω, Ω̂ is proportional to it).
fn switches_at_threshold(hysteresis: f64, hold_periods: f64) -> u64 {
    let fs = 20.0;
    let noise = 2e-4; // rad/s per sample, a MEMS gyro at 20 Hz
    let omega0 = worst_sign_threshold(
        &VibrationShape::small_angle(10f64.to_radians(), 5f64.to_radians()),
        &Vector3::x(),
        &gyro_error(),
    )
    .unwrap();
    let cal = chatter_strategy(omega0, 0.04, 1.0, fs, noise);
    let (_, ratio) = run_noisy(&cal, omega0, fs, noise, 40.0);
    assert!(
        (ratio - 1.0).abs() < 0.05,
        "estimator off at the threshold: {ratio}"
    );
    let omega = omega0 / ratio;
    let s = chatter_strategy(omega, hysteresis, hold_periods, fs, noise);
    let (st, ratio) = run_noisy(&s, omega, fs, noise, 40.0);
    assert!((ratio - 1.0).abs() < 0.01, "not at the threshold: {ratio}");
    st.switches()
}

#[test]
fn hysteresis_prevents_chatter_at_the_threshold() {
    // right at the threshold, without hysteresis or hold, the mode flips with the ripple and
    // the noise of the estimate
    let bare = switches_at_threshold(0.0, 0.0);
    assert!(
        bare >= 20,
        "expected chatter without hysteresis, got {bare} switches"
    );
    // with the defaults (4 % band, hold of one time constant = 3 periods) it does not
    let with = switches_at_threshold(0.04, 3.0);
    assert!(with <= 2, "{with} switches with hysteresis");
    // each mechanism alone already helps; the hold allows at most one switch per hold time
    let band_only = switches_at_threshold(0.04, 0.0);
    assert!(band_only * 4 < bare, "band only: {band_only} vs {bare}");
    let hold_only = switches_at_threshold(0.0, 3.0);
    println!("switches: bare {bare}, band+hold {with}, band {band_only}, hold {hold_only}");
    assert!(hold_only <= 14, "hold only: {hold_only}");
}

#[test]
fn a_guarded_threshold_strategy_drops_non_finite_samples_without_moving() {
    let fs = 100.0;
    let s = threshold(
        FrequencyThresholdConfig::from_degrees(spec(2, 0.2), 0.2, 2.0),
        Vector3::x(),
        fs,
    );
    let g = Guarded::new(s, Vector3::zeros());
    let v = AngularVibration::from_degrees_hz(5.0, 5.0, 2.0);
    let r = Vector3::x();
    let (mut clean, mut dirty) = (s.init(), g.init());
    let nan = Vector3::new(0.0, f64::NAN, 0.0);
    let mut last = Vector3::zeros();
    for k in 0..2000 {
        let w = v.rate(k as f64 / fs) + gyro_error();
        let f = leverarm::kinematics::centripetal(&v.rate(k as f64 / fs), &r);
        if k % 97 == 13 {
            // a NaN in the gyro, then one in the specific force: both dropped and flagged,
            // the previous output repeated, nothing in the estimate moved
            let prev = *dirty.inner();
            let o = g.step(&mut dirty, input(f, nan));
            assert!(o.dropped);
            assert_eq!(o.value, last);
            let o = g.step(&mut dirty, input(nan, w));
            assert!(o.dropped);
            assert_eq!(o.value, last);
            assert_eq!(dirty.inner().estimate(), prev.estimate());
            assert_eq!(dirty.inner().mode(), prev.mode());
        }
        let a = s.step(&mut clean, input(f, w));
        let b = g.step(&mut dirty, input(f, w));
        assert!(!b.dropped);
        assert_eq!(a, b.value, "sample {k}");
        last = a;
    }
    assert_eq!(dirty.dropped(), 2 * 21);
    assert!(
        clean.switches() >= 1,
        "the run should have switched to mechanical"
    );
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
    let ok = FrequencyThresholdConfig::from_degrees(spec(2, 1.0), 0.2, 10.0);
    assert!(ok.build(&stream).is_ok());
    let err = |cfg: FrequencyThresholdConfig<f64>| cfg.build(&stream).unwrap_err();
    let with = |f: &dyn Fn(&mut FrequencyThresholdConfig<f64>)| {
        let mut c = ok;
        f(&mut c);
        c
    };
    let nan = f64::NAN;
    let e = err(with(&|c| c.gyro_error_bound = Vector3::new(0.0, nan, 0.0)));
    assert_eq!((e.field, e.component), ("gyro_error_bound", Some(1)));
    let e = err(with(&|c| {
        c.gyro_error_bound = Vector3::new(0.0, 0.0, -1e-3)
    }));
    assert_eq!(
        e,
        ParameterError::new("gyro_error_bound", Requirement::NonNegative, -1e-3).with_component(2)
    );
    for bad in [0.0, -1.0, f64::INFINITY] {
        assert_eq!(err(with(&|c| c.time_constant = bad)).field, "time_constant");
    }
    // f = 100 Hz: at least 4 sample intervals
    let e = err(with(&|c| c.time_constant = 0.039));
    assert_eq!(e.field, "time_constant");
    for bad in [-0.01, 0.5, 2.0, nan] {
        assert_eq!(err(with(&|c| c.hysteresis = bad)).field, "hysteresis");
    }
    assert_eq!(err(with(&|c| c.hold_time = -1.0)).field, "hold_time");
    assert_eq!(
        err(with(&|c| c.gyro_noise_std = -1e-4)).field,
        "gyro_noise_std"
    );
    assert_eq!(
        err(with(&|c| c.rate_guard = Some(-3.0))).field,
        "rate_guard"
    );
    assert!(with(&|c| c.rate_guard = None).build(&stream).is_ok());
    // the messages name the field
    let msg = err(with(&|c| c.hysteresis = 0.7)).to_string();
    assert_eq!(msg, "hysteresis must be in [0, 0.5), got 0.7");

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
