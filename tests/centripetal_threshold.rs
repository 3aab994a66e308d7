//! The frequency-threshold strategy (paper §3) over a sweep: within 10 % of the better
//! method, safe from the start, its online estimator (frequency, moments, vibration about z,
//! a steady turn, irregular motion, lost periodicity), white gyro noise, hysteresis, and
//! dropped samples.
//!
//! The paper's setting (§4.1): gyro error 0.2 °/s on every axis, lever arm 1 m, pitch and
//! roll amplitudes up to 10°. The lever arm is taken along body x, the only lever arm the
//! paper states (§1, `r_x = r`); `docs/threshold.md` gives the numbers for y and z too.

mod common;

use common::centripetal::*;
use leverarm::centripetal::{
    BuildCentripetal, CentripetalMode, CentripetalStrategy, FrequencyThreshold,
    FrequencyThresholdConfig, FrequencyThresholdState, LowPassConfig, MechanicalLowPass,
    MechanicalLowPassConfig, VibrationShape, worst_sign_threshold,
};
use leverarm::kinematics::centripetal;
use leverarm::motion::{AngularMotion, AngularVibration};
use leverarm::process::{Guarded, Process};
use leverarm::rectification::{
    SimulationSettings, ThresholdProblem, low_pass_dc_residual, mechanical_dc_residual,
    simulate_dc_residual,
};
use nalgebra::{RealField, Vector3};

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
            let s = FrequencyThresholdConfig::from_degrees(spec(2, 0.05), 0.2);
            let v = AngularVibration::from_degrees_hz(amp, amp, hz);
            // decided after about three periods, then the 0.05 Hz filter settles
            let set =
                SimulationSettings::new(fs, 4.0 / hz + 60.0, (20.0 * hz).ceil().max(1.0) as u32);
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

/// What [`warm_up`] saw.
struct WarmUp {
    /// When the estimate was first trusted (the first decision), periods.
    decided: Option<f64>,
    /// When the mode first changed, periods.
    switched: Option<f64>,
    /// Mode changes in all.
    switches: u64,
}

/// Run the threshold strategy `th` and the mechanical + low-pass strategy `ml` side by side
/// over `periods` periods of `v` (triad at `r` reads `W(ω) r`, the gyro `ω + Δω`) and check
/// that their outputs are identical, sample for sample, until `th` first changes mode.
fn warm_up<T: RealField + Copy>(
    th: &FrequencyThreshold<T>,
    ml: &MechanicalLowPass<T>,
    v: &AngularVibration,
    fs: f64,
    periods: f64,
) -> WarmUp {
    let r = Vector3::x();
    let (mut st, mut sm) = (th.init(), ml.init());
    let period = TAU / v.angular_frequency;
    let mut seen = WarmUp {
        decided: None,
        switched: None,
        switches: 0,
    };
    for k in 0..(periods * period * fs).round() as usize {
        let w = v.rate(k as f64 / fs);
        let (f, g) = (to(&centripetal(&w, &r)), to(&(w + gyro_error())));
        let (a, b) = (th.step(&mut st, input(f, g)), ml.step(&mut sm, input(f, g)));
        let t = k as f64 / fs / period;
        if seen.decided.is_none() && st.estimate().is_some() {
            seen.decided = Some(t);
        }
        if seen.switched.is_none() {
            if th.mode(&st) == CentripetalMode::MechanicalLowPass {
                assert_eq!(a, b, "sample {k}: differs from mechanical + low-pass");
            } else {
                seen.switched = Some(t);
            }
        }
    }
    seen.switches = st.switches();
    seen
}

/// The DC residual norm of `s` over the last 6 of 16 periods of `v` (module settings).
fn last_six_of_16<T: RealField + Copy, C: BuildCentripetal<T>>(
    s: &C,
    v: &AngularVibration,
    fs: f64,
) -> leverarm::rectification::SimulatedResidual<<C::Strategy as CentripetalStrategy<T>>::Mode> {
    let set = SimulationSettings::new(fs, 10.0 * TAU / v.angular_frequency, 6);
    simulate_dc_residual::<T, C>(s, v, &Vector3::x(), &gyro_error(), &set).unwrap()
}

/// Issue 7 §3, the requirement: for the vibration of eq. 5 (θ_m = γ_m) of 1° and 10° at
/// 0.02, 0.2 and 2 Hz, r = 1 m along x, Δω = 0.2 °/s per axis, given only 16 periods of data,
/// the threshold strategy's DC residual over the last 6 periods is within 10 % of the better
/// fixed strategy (both simulated with the same filter, the CLI's default: order 2 at
/// 0.5 Hz, here at 100 Hz), and until its first switch its output is the mechanical +
/// low-pass strategy's, sample for sample; f64 and f32.
#[test]
fn threshold_strategy_starts_safe_and_decides_within_a_few_periods() {
    fn check<T: RealField + Copy>(name: &str) {
        let fs = 100.0;
        let lpf = spec(2, 0.5);
        let cfg = FrequencyThresholdConfig::from_degrees(lpf, 0.2);
        let (mlc, lp) = (MechanicalLowPassConfig::new(lpf), LowPassConfig::new(lpf));
        let th: FrequencyThreshold<T> = build(&cfg, fs);
        let ml: MechanicalLowPass<T> = build(&mlc, fs);
        println!(
            "{name}: case        better fixed  threshold  ratio   mode                decided  switched"
        );
        for amp in [1.0, 10.0] {
            for hz in [0.02, 0.2, 2.0] {
                let v = AngularVibration::from_degrees_hz(amp, amp, hz);
                let (l, m) = (
                    last_six_of_16::<T, _>(&lp, &v, fs),
                    last_six_of_16::<T, _>(&mlc, &v, fs),
                );
                let t = last_six_of_16::<T, _>(&cfg, &v, fs);
                let best = l.dc.norm().min(m.dc.norm());
                let ratio = t.dc.norm() / best;
                let w = warm_up(&th, &ml, &v, fs, 16.0);
                println!(
                    "{name}: {amp:>2}° {hz:>4} Hz  {best:.4e}   {:.4e} {ratio:.4}  {:<19} {:>5.2}    {:?}",
                    t.dc.norm(),
                    t.final_mode.as_str(),
                    w.decided.unwrap_or(f64::NAN),
                    w.switched
                );
                assert!(ratio <= 1.1, "{name} {amp}° {hz} Hz: {ratio}");
                assert_eq!(t.switches_while_averaging, 0);
                // decided within a few periods, and at most once
                assert!(w.decided.is_some_and(|d| d < 4.0), "{name} {amp}° {hz} Hz");
                assert!(
                    w.switches <= 1,
                    "{name} {amp}° {hz} Hz: {} switches",
                    w.switches
                );
                if let Some(s) = w.switched {
                    assert!(s < 4.0, "{name} {amp}° {hz} Hz switched at {s} periods");
                }
            }
        }
    }
    check::<f64>("f64");
    check::<f32>("f32");
}

/// Run `s` over `periods` periods of the motion `rate(t)` at `fs`; the triad at `r = x`
/// reads `W(ω) r`, the gyro `ω + Δω` plus `noise(k)`. Returns the final state.
fn run_motion<T: RealField + Copy>(
    s: &FrequencyThreshold<T>,
    rate: impl Fn(f64) -> Vector3<f64>,
    fs: f64,
    seconds: f64,
    mut noise: impl FnMut() -> Vector3<f64>,
) -> FrequencyThresholdState<T> {
    let r = Vector3::x();
    let mut st = s.init();
    for k in 0..(seconds * fs).round() as usize {
        let w = rate(k as f64 / fs);
        s.step(
            &mut st,
            input(to(&centripetal(&w, &r)), to(&(w + gyro_error() + noise()))),
        );
    }
    st
}

fn quiet() -> Vector3<f64> {
    Vector3::zeros()
}

fn threshold_strategy<T: RealField + Copy>(fs: f64, cutoff: f64) -> FrequencyThreshold<T> {
    build(
        &FrequencyThresholdConfig::from_degrees(spec(2, cutoff), 0.2),
        fs,
    )
}

/// [`threshold_strategy`] for a gyro known to be noiseless (no noise estimated and removed).
fn noiseless_strategy<T: RealField + Copy>(fs: f64, cutoff: f64) -> FrequencyThreshold<T> {
    let mut cfg = FrequencyThresholdConfig::from_degrees(spec(2, cutoff), 0.2);
    cfg.gyro_noise_std = Some(0.0);
    build(&cfg, fs)
}

#[test]
fn online_estimator_measures_frequency_and_moments() {
    // (pitch °, roll °, Hz, sample rate): none with a whole number of samples per period.
    // Exact moments of the sampled rate over one period by the trapezoid rule (partial
    // intervals interpolated): the error falls like (ΩΔt)²/n, 2 % at 6.7 samples per period
    // (15 Hz at 100 Hz, where the crossings are interpolated from 7 points a cycle), under
    // 1e-4 from 100 on
    let cases = [
        (3.0, 5.0, 0.47, 50.0),
        (10.0, 10.0, 15.0, 100.0),
        (1.0, 2.0, 0.053, 10.0),
        (6.0, 0.5, 4.3, 400.0),
        (10.0, 10.0, 2.3, 50.0),
    ];
    for (tm, gm, hz, fs) in cases {
        let coarse = fs / hz < 10.0;
        let v = AngularVibration::from_degrees_hz(tm, gm, hz);
        let secs = 6.0 / hz;
        let cutoff = 0.1f64.min(hz / 4.0);
        let st = run_motion(
            &noiseless_strategy::<f64>(fs, cutoff),
            |t| v.rate(t),
            fs,
            secs,
            quiet,
        );
        let s32 = run_motion(
            &noiseless_strategy::<f32>(fs, cutoff),
            |t| v.rate(t),
            fs,
            secs,
            quiet,
        );
        let exact = v.rate_moments();
        let mean = exact.mean + gyro_error();
        let cov = exact.second_moment - exact.mean * exact.mean.transpose();
        let e = st.estimate().expect("trusted after 6 periods");
        let rel = |a: f64, b: f64| (a / b - 1.0).abs();
        let ew = rel(e.angular_frequency, v.angular_frequency);
        let em = (e.mean_rate - mean).norm() / cov.norm().sqrt();
        let ec = (e.rate_covariance - cov).norm() / cov.norm();
        println!("{tm}°/{gm}° {hz} Hz at {fs} Hz: Ω̂ {ew:.1e}, m̂ {em:.1e}, Ĉ {ec:.1e}");
        let (tw, tm_, tc) = if coarse {
            (3e-3, 5e-3, 3e-2)
        } else {
            (1e-4, 1e-3, 2e-3)
        };
        assert!(ew < tw, "{hz} Hz: Ω̂ {}", e.angular_frequency);
        assert!(em < tm_, "{hz} Hz: m̂ {:?} vs {mean:?}", e.mean_rate);
        assert!(ec < tc, "{hz} Hz: Ĉ {:?} vs {cov:?}", e.rate_covariance);
        let e32 = s32.estimate().expect("f32 trusted");
        let ew32 = rel(e32.angular_frequency as f64, v.angular_frequency);
        let em32 = (e32.mean_rate.cast::<f64>() - mean).norm() / cov.norm().sqrt();
        let ec32 = (e32.rate_covariance.cast::<f64>() - cov).norm() / cov.norm();
        println!("    f32: Ω̂ {ew32:.1e}, m̂ {em32:.1e}, Ĉ {ec32:.1e}");
        assert!(ew32 < 2.0 * tw && em32 < 2.0 * tm_ && ec32 < 2.0 * tc);
    }
}

/// A yaw vibration `ψ = ψ_m sin Ωt`: `ω = (0, 0, ψ_m Ω cos Ωt)`.
fn yaw(amplitude_deg: f64, hz: f64) -> impl Fn(f64) -> Vector3<f64> {
    let (a, w) = (amplitude_deg.to_radians(), TAU * hz);
    move |t| Vector3::new(0.0, 0.0, a * w * (w * t).cos())
}

#[test]
fn vibration_about_z_is_covered() {
    // r = x: low-pass keeps Σ_zz r = ψ_m² Ω² / 2 r, mechanical |W(Δω) r| = √6 δ², so
    // Ω* = √(2√6) δ / ψ_m (0.014 Hz for 5°); the eq. 5 estimator of pitch and roll amplitudes
    // saw no vibration at all here
    let (psi, delta) = (5f64.to_radians(), 0.2f64.to_radians());
    let star = (2.0 * 6f64.sqrt()).sqrt() * delta / psi;
    for (hz, fs, want) in [
        (1.0, 100.0, CentripetalMode::MechanicalLowPass),
        (0.006, 5.0, CentripetalMode::LowPass),
    ] {
        let s = threshold_strategy::<f64>(fs, (hz / 4.0).min(0.5));
        let st = run_motion(&s, yaw(5.0, hz), fs, 8.0 / hz, quiet);
        let e = st.estimate().expect("trusted");
        let w = TAU * hz;
        assert!((e.angular_frequency / w - 1.0).abs() < 1e-4);
        let czz = psi * psi * w * w / 2.0;
        assert!((e.rate_covariance[(2, 2)] / czz - 1.0).abs() < 1e-3);
        assert!(e.rate_covariance[(0, 0)].abs() < 1e-9 * czz);
        assert_eq!(st.mode(), want, "{hz} Hz (Ω/Ω* = {})", w / star);
        // the strategy's threshold is on the side of its decision; at 1 Hz it is that one (at
        // 0.006 Hz the hypothesis Δω = δ(−1, 1, 1), a steady 2δ roll about r, sets a higher
        // one: its steady rate is scaled with Ω too)
        let t = s.threshold(&st).unwrap();
        assert_eq!(
            e.angular_frequency > t,
            want == CentripetalMode::MechanicalLowPass
        );
        if hz == 1.0 {
            assert!((t / star - 1.0).abs() < 1e-3, "{t} vs {star}");
        }
    }
}

#[test]
fn a_steady_turn_on_a_vibration_needs_mechanical() {
    // 1° at 0.02 Hz alone favours low-pass (the requirement's first case); a 3 °/s turn about
    // z on top makes low-pass keep W(m) r ≈ |m|² r as well, which the general residuals see:
    // no separate rate guard
    let v = AngularVibration::from_degrees_hz(1.0, 1.0, 0.02);
    let turn = Vector3::new(0.0, 0.0, 3f64.to_radians());
    let s = threshold_strategy::<f64>(20.0, 0.5);
    let alone = run_motion(&s, |t| v.rate(t), 20.0, 8.0 / 0.02, quiet);
    assert_eq!(alone.mode(), CentripetalMode::LowPass);
    let both = run_motion(&s, |t| v.rate(t) + turn, 20.0, 8.0 / 0.02, quiet);
    assert_eq!(both.mode(), CentripetalMode::MechanicalLowPass);
    assert_eq!(both.switches(), 0);
    let e = both.estimate().expect("the vibration is still periodic");
    let m = v.rate_moments().mean + turn + gyro_error();
    assert!((e.mean_rate - m).norm() < 1e-9);
    // and that is the better mode: the analytic residuals with the turn
    let mut moments = v.rate_moments();
    moments.second_moment +=
        moments.mean * turn.transpose() + turn * moments.mean.transpose() + turn * turn.transpose();
    moments.mean += turn;
    let lp = low_pass_dc_residual(&moments, &Vector3::x()).norm();
    let me = mechanical_dc_residual(&moments, &Vector3::x(), &gyro_error()).norm();
    assert!(me < lp / 4.0, "{me} vs {lp}");
}

/// A roll rate made of whole sine cycles whose lengths alternate between `t1` and `t2` s,
/// amplitude `a` rad/s: continuous, but not periodic when `t1 ≠ t2`.
fn alternating(a: f64, t1: f64, t2: f64) -> impl Fn(f64) -> Vector3<f64> {
    move |t| {
        let u = t % (t1 + t2);
        let phase = if u < t1 { u / t1 } else { (u - t1) / t2 };
        Vector3::new(0.0, a * (TAU * phase).sin(), 0.0)
    }
}

#[test]
fn irregular_motion_stays_mechanical() {
    // a 1° roll at ≈ 0.02 Hz favours low-pass when it is periodic (the control), but cycles of
    // 40 s and 55 s (37 % apart) never agree: no estimate is trusted, mechanical + low-pass
    // throughout
    let a = 1f64.to_radians() * TAU * 0.02;
    let s = threshold_strategy::<f64>(10.0, 0.2);
    let periodic = run_motion(&s, alternating(a, 47.5, 47.5), 10.0, 600.0, quiet);
    assert_eq!(periodic.mode(), CentripetalMode::LowPass);
    let mut st = s.init();
    let rate = alternating(a, 40.0, 55.0);
    for k in 0..(1000.0 * 10.0) as usize {
        let w = rate(k as f64 / 10.0);
        s.step(
            &mut st,
            input(centripetal(&w, &Vector3::x()), w + gyro_error()),
        );
        assert_eq!(
            s.mode(&st),
            CentripetalMode::MechanicalLowPass,
            "sample {k}"
        );
        assert!(st.estimate().is_none());
    }
    assert_eq!(st.switches(), 0);
    assert!(st.periods() <= 1);
}

#[test]
fn losing_periodicity_falls_back_at_once() {
    // trusted in low-pass on a 1° roll at 0.02 Hz (period 50 s); then the vibration stops, or a
    // 3 °/s turn starts: back in mechanical + low-pass within (1 + tol) = 1.1 periods
    let v = AngularVibration::from_degrees_hz(1.0, 1.0, 0.02);
    let s = threshold_strategy::<f64>(10.0, 0.2);
    let stop = 8.0 * 50.0;
    for after in [Vector3::zeros(), Vector3::new(0.0, 0.0, 3f64.to_radians())] {
        let mut st = s.init();
        let mut back = None;
        for k in 0..(12.0 * 50.0 * 10.0) as usize {
            let t = k as f64 / 10.0;
            let w = if t < stop { v.rate(t) } else { after };
            s.step(
                &mut st,
                input(centripetal(&w, &Vector3::x()), w + gyro_error()),
            );
            let mode = s.mode(&st);
            if t < stop {
                if t > stop - 50.0 {
                    assert_eq!(mode, CentripetalMode::LowPass);
                }
            } else if back.is_none() && mode == CentripetalMode::MechanicalLowPass {
                back = Some(t - stop);
            }
        }
        let back = back.expect("falls back");
        println!("back in mechanical + low-pass {back} s after the change");
        assert!(back <= 1.1 * 50.0, "{back} s");
        assert!(st.estimate().is_none());
        assert_eq!(st.mode(), CentripetalMode::MechanicalLowPass);
    }
}

/// The DC residual norm of `s` over the last 6 of 16 periods of `v` at 100 Hz, the gyro with
/// seeded white noise of std `noise`; and the strategy's final state when it is the
/// threshold strategy.
fn noisy_last_six<S: CentripetalStrategy<f64>>(
    s: &S,
    v: &AngularVibration,
    noise: f64,
) -> (f64, S::State) {
    let fs = 100.0;
    let r = Vector3::x();
    let mut white = white(noise);
    let period = (fs * TAU / v.angular_frequency).round() as usize;
    let mut st = s.init();
    let mut sum = Vector3::zeros();
    for k in 0..16 * period {
        let w = v.rate(k as f64 / fs);
        let o = s.step(
            &mut st,
            input(centripetal(&w, &r), w + gyro_error() + white()),
        );
        if k >= 10 * period {
            sum += o;
        }
    }
    ((sum / (6 * period) as f64).norm(), st)
}

#[test]
fn the_strategy_is_robust_to_white_gyro_noise() {
    // a MEMS gyro's white noise, 3e-3 rad/s (0.17 °/s) per sample at 100 Hz: more than the
    // rate amplitude of the 1° vibration at 0.02 Hz (2.2e-3 rad/s). The trigger smooths the
    // rate by as much as the noise it measures requires; the moments come from the raw rate,
    // the configured noise variance removed, and the noise's own rectification, 2σ² r, is
    // added to the mechanical residual. Same 16 periods as the requirement.
    let noise = 3e-3;
    let lpf = spec(2, 0.5);
    let low_pass: leverarm::centripetal::LowPass<f64> = build(&LowPassConfig::new(lpf), 100.0);
    let mechanical: MechanicalLowPass<f64> = build(&MechanicalLowPassConfig::new(lpf), 100.0);
    for configured in [true, false] {
        let mut cfg = FrequencyThresholdConfig::from_degrees(lpf, 0.2);
        if configured {
            cfg.gyro_noise_std = Some(noise);
        }
        let th: FrequencyThreshold<f64> = build(&cfg, 100.0);
        // (pitch °, roll °, Hz): a roll alone has its rate on y only, under noise on x, y, z
        for (pitch, amp, hz, want) in [
            (1.0, 1.0, 0.02, CentripetalMode::LowPass),
            (0.0, 1.0, 0.02, CentripetalMode::LowPass),
            (5.0, 5.0, 0.01, CentripetalMode::LowPass),
            (1.0, 1.0, 0.2, CentripetalMode::MechanicalLowPass),
            (10.0, 10.0, 2.0, CentripetalMode::MechanicalLowPass),
        ] {
            let v = AngularVibration::from_degrees_hz(pitch, amp, hz);
            let (l, _) = noisy_last_six(&low_pass, &v, noise);
            let (m, _) = noisy_last_six(&mechanical, &v, noise);
            let (t, st) = noisy_last_six(&th, &v, noise);
            let ratio = t / l.min(m);
            let e = st.estimate().expect("trusted");
            let exact = v.rate_moments();
            let cov = exact.second_moment - exact.mean * exact.mean.transpose();
            let ew = (e.angular_frequency / v.angular_frequency - 1.0).abs();
            let ec = (e.rate_covariance - cov).norm() / cov.norm();
            println!(
                "noise {}: {pitch}°/{amp}° {hz} Hz: low-pass {l:.3e} mechanical {m:.3e} threshold \
                 {t:.3e} ({ratio:.3}), {} switches, Ω̂ {ew:.1e}, Ĉ {ec:.1e}",
                if configured { "configured" } else { "unknown" },
                st.switches()
            );
            assert_eq!(st.mode(), want, "{amp}° {hz} Hz");
            assert!(st.switches() <= 1, "{amp}° {hz} Hz chattered");
            assert!(ratio <= 1.1, "{amp}° {hz} Hz: {ratio}");
            assert!(ew < 1e-2, "{amp}° {hz} Hz: Ω̂ off by {ew}");
            if configured {
                assert!(ec < 0.15, "{amp}° {hz} Hz: Ĉ off by {ec}");
            }
        }
    }
}

/// A threshold strategy for r = x, the paper's gyro error bound, the given hysteresis and
/// hold (periods), and a configured white gyro noise `noise` (rad/s per sample).
fn chatter_strategy(
    hysteresis: f64,
    hold_periods: u32,
    fs: f64,
    noise: f64,
) -> FrequencyThreshold<f64> {
    let mut cfg = FrequencyThresholdConfig::new(spec(2, 0.01), gyro_error());
    cfg.hysteresis = hysteresis;
    cfg.hold_periods = hold_periods;
    cfg.gyro_noise_std = Some(noise);
    build(&cfg, fs)
}

/// Seeded white noise, uniform with standard deviation `std` per component (xorshift64*).
fn white(std: f64) -> impl FnMut() -> Vector3<f64> {
    let mut seed = 0x9e37_79b9_7f4a_7c15u64;
    let mut one = move || {
        seed ^= seed >> 12;
        seed ^= seed << 25;
        seed ^= seed >> 27;
        let u = (seed.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64;
        (2.0 * u - 1.0) * 3f64.sqrt() * std
    };
    move || Vector3::new(one(), one(), one())
}

/// Run `s` over the 10°/5° vibration at `omega` with seeded gyro noise (std `noise`) for
/// `periods` periods; returns the final state and the mean of Ω̂ / Ω*(estimate) over the
/// trusted decisions.
fn run_noisy(
    s: &FrequencyThreshold<f64>,
    omega: f64,
    fs: f64,
    noise: f64,
    periods: f64,
) -> (FrequencyThresholdState<f64>, f64) {
    let v = AngularVibration {
        pitch_amplitude: 10f64.to_radians(),
        roll_amplitude: 5f64.to_radians(),
        angular_frequency: omega,
    };
    let r = Vector3::x();
    let mut st = s.init();
    let mut white = white(noise);
    let n = (periods * TAU / omega * fs) as usize;
    let (mut sum, mut count) = (0.0, 0);
    let mut last = None;
    for k in 0..n {
        let truth = v.rate(k as f64 / fs);
        let w = truth + gyro_error() + white();
        s.step(&mut st, input(centripetal(&truth, &r), w));
        if let Some(e) = st.estimate()
            && last != Some(*e)
        {
            last = Some(*e);
            sum += e.angular_frequency / s.threshold(&st).unwrap();
            count += 1;
        }
    }
    (st, sum / count as f64)
}

/// Switches over 100 periods at the frequency where the strategy's own estimate sits on its
/// threshold (found by one trial run: Ω* of the estimated shape does not depend on Ω,
/// Ω̂ is proportional to it).
fn switches_at_threshold(hysteresis: f64, hold_periods: u32) -> u64 {
    let fs = 20.0;
    let noise = 1e-3; // rad/s per sample, a MEMS gyro at 20 Hz
    let omega0 = worst_sign_threshold(
        &VibrationShape::small_angle(10f64.to_radians(), 5f64.to_radians()),
        &Vector3::x(),
        &gyro_error(),
    )
    .unwrap();
    let cal = chatter_strategy(0.04, 2, fs, noise);
    let (_, ratio) = run_noisy(&cal, omega0, fs, noise, 40.0);
    assert!(
        (ratio - 1.0).abs() < 0.05,
        "estimator off at the threshold: {ratio}"
    );
    let omega = omega0 / ratio;
    let s = chatter_strategy(hysteresis, hold_periods, fs, noise);
    let (st, ratio) = run_noisy(&s, omega, fs, noise, 100.0);
    assert!((ratio - 1.0).abs() < 0.003, "not at the threshold: {ratio}");
    st.switches()
}

#[test]
fn hysteresis_prevents_chatter_at_the_threshold() {
    // right at the threshold, without hysteresis or hold, the mode flips with the noise of
    // the estimate
    let bare = switches_at_threshold(0.0, 0);
    let with = switches_at_threshold(0.04, 2);
    let band_only = switches_at_threshold(0.04, 0);
    let hold_only = switches_at_threshold(0.0, 2);
    println!("switches: bare {bare}, band+hold {with}, band {band_only}, hold {hold_only}");
    assert!(
        bare >= 20,
        "expected chatter without hysteresis, got {bare} switches"
    );
    // with the defaults (4 % band, hold of 2 periods) it does not
    assert!(with <= 2, "{with} switches with hysteresis");
    // each mechanism alone already helps; the hold allows at most one switch per hold
    assert!(band_only * 4 < bare, "band only: {band_only} vs {bare}");
    assert!(
        hold_only < bare && hold_only <= 50,
        "hold only: {hold_only}"
    );
}

#[test]
fn dropped_samples_keep_the_clock_of_a_guarded_threshold_strategy() {
    // 1° at 0.03 Hz, which favours low-pass: the run switches once its estimate is trusted.
    // One sample in 97 is replaced by a NaN (gyro or specific force): the guard drops it, the
    // output is the previous one, and the strategy is told (`skip`): its estimator holds the
    // last rate for that sample, so the periods keep their length in true samples and the
    // run decides as the clean one does.
    let fs = 10.0;
    let s = threshold_strategy::<f64>(fs, 0.2);
    let g = Guarded::new(s, Vector3::zeros());
    let v = AngularVibration::from_degrees_hz(1.0, 1.0, 0.03);
    let r = Vector3::x();
    let (mut clean, mut dirty) = (s.init(), g.init());
    let nan = Vector3::new(0.0, f64::NAN, 0.0);
    let mut last = Vector3::zeros();
    let mut drops = 0;
    for k in 0..3000 {
        let w = v.rate(k as f64 / fs) + gyro_error();
        let f = centripetal(&v.rate(k as f64 / fs), &r);
        s.step(&mut clean, input(f, w));
        if k % 97 == 13 {
            let bad = if drops % 2 == 0 {
                input(f, nan)
            } else {
                input(nan, w)
            };
            drops += 1;
            let o = g.step(&mut dirty, bad);
            assert!(o.dropped);
            assert_eq!(o.value, last);
            continue;
        }
        let b = g.step(&mut dirty, input(f, w));
        assert!(!b.dropped);
        assert!(b.value.iter().all(|x| x.is_finite()));
        last = b.value;
    }
    assert_eq!(dirty.dropped(), drops);
    let inner = dirty.inner();
    assert_eq!(
        inner.samples(),
        clean.samples(),
        "a dropped sample still takes its time"
    );
    assert_eq!(
        clean.switches(),
        1,
        "the run should have switched to low-pass"
    );
    assert_eq!(s.mode(&clean), CentripetalMode::LowPass);
    assert_eq!(s.mode(inner), CentripetalMode::LowPass);
    let (ec, ed) = (clean.estimate().unwrap(), inner.estimate().unwrap());
    assert!((ed.angular_frequency / ec.angular_frequency - 1.0).abs() < 1e-3);
}
