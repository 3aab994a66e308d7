//! Every centripetal strategy with every tangential source on a noisy run, f32 against f64,
//! and the differentiated source's noise 2Q/ΔT² (eq. 11) through the compensator.

mod common;

use common::compensate::*;
use leverarm::array::{Layout, config1, config2};
use leverarm::centripetal::{
    BuildCentripetal, CentripetalMode, CentripetalStrategy, FrequencyThresholdConfig,
    LowPassConfig, MechanicalConfig, MechanicalLowPassConfig,
};
use leverarm::compensate::{CompensatorOutput, CompensatorSample, LeverArmCompensator};
use leverarm::design::AccelNoise;
use leverarm::filter::ButterworthLowPass;
use leverarm::motion::AngularVibration;
use leverarm::process::Process;
use leverarm::rectification::low_pass_dc_residual;
use leverarm::sim::{Scenario, SimRun};
use leverarm::solve::Estimator;
use leverarm::stream::Stream;
use leverarm::tangential::{
    ArraySolved, DifferentiatedConfig, LowPassOnlyConfig, TangentialSource,
};
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};

fn with_every_source<C>(
    name: &str,
    config: C,
    filters: bool,
    run: &SimRun,
    layout: &Layout,
    bound: f64,
) where
    C: BuildCentripetal<f64> + Clone,
{
    fn check<C: CentripetalStrategy<f64>, S: TangentialSource<f64>>(
        name: &str,
        c: LeverArmCompensator<f64, C, S>,
        run: &SimRun,
        subtracts: bool,
        bound: f64,
    ) {
        let mut st = c.init();
        c.settle(&mut st, &run.true_specific_force()[0]);
        let out = compensate_from(&c, &mut st, run);
        assert_eq!(st.samples(), run.len() as u64, "{name}");
        assert_eq!(st.dropped(), 0);
        for (k, o) in out.iter().enumerate() {
            assert!(o.force.iter().all(|v| v.is_finite()), "{name}");
            // the differentiator has nothing to difference on the first sample
            let warming = subtracts && k == 0 && c.tangential().name() == "differentiate";
            assert_eq!(
                o.angular_acceleration.is_some(),
                subtracts && !warming,
                "{name}"
            );
            assert!(!o.is_dropped());
            let l = o.level(PAPER);
            assert!(l.roll.is_finite() && l.pitch.is_finite());
        }
        let e = rms(&out, run, SETTLED);
        println!("{name}: rms error {e:.3e} m/s² (bound {bound:.3e})");
        assert!(e < bound, "{name}: {e}");
    }
    let rr = r();
    // without a filter nothing removes the tangential term: the error is ω̇ × r itself
    let low_pass_only = if filters {
        bound
    } else {
        let t: f64 = run
            .true_angular_acceleration()
            .iter()
            .skip(SETTLED)
            .map(|wd| wd.cross(&rr).norm_squared())
            .sum();
        1.02 * (t / (run.len() - SETTLED) as f64).sqrt()
    };
    check(
        &format!("{name} + low-pass only"),
        LeverArmCompensator::new(stream(), config.clone(), LowPassOnlyConfig).unwrap(),
        run,
        false,
        low_pass_only,
    );
    // nor the differencing error (eq. 9 estimates ω̇ half a sample late), or its noise
    let differentiate = if filters {
        bound
    } else {
        let (w, wd) = (run.true_rate(), run.true_angular_acceleration());
        let t: f64 = (SETTLED..run.len())
            .map(|k| (((w[k] - w[k - 1]) / DT - wd[k]).cross(&rr)).norm_squared())
            .sum();
        1.02 * (t / (run.len() - SETTLED) as f64).sqrt() + bound
    };
    check(
        &format!("{name} + differentiate"),
        LeverArmCompensator::new(stream(), config.clone(), DifferentiatedConfig).unwrap(),
        run,
        true,
        differentiate,
    );
    check(
        &format!("{name} + array"),
        LeverArmCompensator::new(stream(), config, array_source(layout, false)).unwrap(),
        run,
        true,
        bound,
    );
}

/// Where [`every_strategy_runs_with_every_source`] starts measuring: 4 s, when the filters'
/// start-up transient (a 5 Hz ω̇ × r of 24 m/s² switched on at t = 0) has died out.
const SETTLED: usize = 4 * FS as usize;

/// The rms of `|out.force − truth|` from sample `from` on.
fn rms<M>(out: &[CompensatorOutput<f64, M>], run: &SimRun, from: usize) -> f64 {
    let e: Vec<f64> = out
        .iter()
        .enumerate()
        .skip(from)
        .map(|(k, o)| (o.force - run.true_specific_force()[k]).norm_squared())
        .collect();
    (e.iter().sum::<f64>() / e.len() as f64).sqrt()
}

#[test]
fn every_strategy_runs_with_every_source() {
    // a 1°, 5 Hz vibration on the low-dynamic ramp, gyro noise 1e-4 rad/s; a 4th-order
    // 0.5 Hz filter attenuates the 5 Hz terms 1e4-fold
    let layout = config1(0.05).unwrap();
    let vibration = Scenario::Vibration {
        freq_hz: 5.0,
        amplitude_deg: 1.0,
    };
    let run = noisy(&layout, &Scenario::LowDynamic.plus(vibration), 8.0, 1e-4);
    let lp = spec(4, 0.5);
    let lpf: ButterworthLowPass<V3> = lp.design(FS).unwrap();
    // what a filtered strategy cannot follow: the true specific force's own 5 Hz swing
    // (gravity tilting by ±1°), ≈ 0.17 m/s² rms
    let f = run.true_specific_force();
    let mut fs = lpf.settled_state(f[0]);
    let ac: f64 = f
        .iter()
        .map(|fk| (lpf.step(&mut fs, *fk) - fk).norm_squared())
        .skip(SETTLED)
        .sum::<f64>();
    let ac = (ac / (run.len() - SETTLED) as f64).sqrt();
    // what low-pass filtering leaves on top: the DC of the centripetal term (eq. 8
    // generalised), 0.35 m/s² here; the mechanical family leaves noise of a few 1e-2 m/s²
    let moments = AngularVibration::from_degrees_hz(1.0, 1.0, 5.0).rate_moments();
    let dc = low_pass_dc_residual(&moments, &r()).norm();
    println!("filter's own error {ac:.3} m/s², low-pass DC residual {dc:.3} m/s²");
    assert!(dc > 0.3 && ac > 0.1);
    let low = (1.1 * dc).hypot(ac) + 0.02;
    with_every_source("low-pass", LowPassConfig::new(lp), true, &run, &layout, low);
    with_every_source("mechanical", MechanicalConfig, false, &run, &layout, 0.1);
    let ml = MechanicalLowPassConfig::new(lp);
    with_every_source("mechanical + low-pass", ml, true, &run, &layout, ac + 0.05);
    // the threshold strategy starts in mechanical + low-pass and, 5 Hz being far above
    // Ω*/2π for 1°, stays there once its estimate is trusted (after about 3 periods)
    let cfg = FrequencyThresholdConfig::from_degrees(lp, 0.2);
    with_every_source("threshold", cfg, true, &run, &layout, ac + 0.05);
    let c = LeverArmCompensator::new(stream(), cfg, array_source(&layout, false)).unwrap();
    let mut st = c.init();
    let out = compensate_from(&c, &mut st, &run);
    assert!(
        out.iter()
            .all(|o| o.mode == CentripetalMode::MechanicalLowPass)
    );
    assert_eq!(st.centripetal().switches(), 0);
    let e = st.centripetal().estimate().expect("a trusted estimate");
    assert!((e.angular_frequency / (std::f64::consts::TAU * 5.0) - 1.0).abs() < 1e-3);
    let tail = rms(&out, &run, SETTLED);
    println!("threshold + array: rms error {tail:.3e} m/s²");
    assert!(tail < ac + 0.05, "threshold: {tail}");
}

/// The same configuration in f32 and f64 (configuration 2, gyro-aided) on the same noisy run.
fn f32_follows_f64_with<C>(name: &str, config: C, tol: f64)
where
    C: BuildCentripetal<f32> + BuildCentripetal<f64> + Clone,
{
    let layout = config2(0.05).unwrap();
    let run = noisy(&layout, &busy(), 2.0, 1e-3);
    let est = Estimator::gyro_aided(&layout, &AccelNoise::default()).unwrap();
    let c64 =
        LeverArmCompensator::new(stream(), config.clone(), ArraySolved::new(est.clone())).unwrap();
    let s32 = Stream::new(r().cast::<f32>(), FS).unwrap();
    let c32 = LeverArmCompensator::new(s32, config, ArraySolved::new(est.cast::<f32>())).unwrap();
    let (mut a, mut b) = (c64.init(), c32.init());
    let f0 = run.true_specific_force()[0];
    c64.settle(&mut a, &f0);
    c32.settle(&mut b, &f0.cast());
    let triad = run.triad().unwrap();
    let mut worst = 0.0f64;
    for (k, (w, f)) in run.gyro().iter().zip(triad).enumerate() {
        let row32: Vec<f32> = run.array_row(k).iter().map(|&x| x as f32).collect();
        let o64 = c64.step(&mut a, CompensatorSample::new(*w, *f, run.array_row(k)));
        let o32 = c32.step(&mut b, CompensatorSample::new(w.cast(), f.cast(), &row32));
        assert_eq!(
            format!("{:?}", o32.mode),
            format!("{:?}", o64.mode),
            "{name}: {k}"
        );
        worst = worst.max((o32.force.cast::<f64>() - o64.force).norm());
    }
    println!("{name}: f32 − f64 up to {worst:.2e} m/s²");
    assert!(worst < tol, "{name}: {worst}");
}

#[test]
fn f32_follows_f64() {
    // f32 rounding of readings of ≈ 60 m/s² (1e-5 relative: 4e-6 m/s² each) through the
    // array solve (gain 1/(2l) = 10 per m) times |r| = 1.4 m: a few 1e-4 m/s² at worst
    f32_follows_f64_with("mechanical", MechanicalConfig, 2e-3);
    f32_follows_f64_with(
        "mechanical + low-pass",
        MechanicalLowPassConfig::new(spec(2, 1.0)),
        2e-4,
    );
    f32_follows_f64_with("low-pass", LowPassConfig::new(spec(2, 1.0)), 2e-4);
}

/// Eq. 9–11 through the compensator: a body at rest, a gyro with white noise σ, the
/// differentiated source. Its ω̇ has variance 2σ²/ΔT² per axis (eq. 11) and the force error
/// it causes, `−ω̇ × r`, 2σ²r²/ΔT² on the axes across r = (1, 0, 0).
///
/// Tolerance: first differences of white noise are MA(1) with lag-1 correlation −1/2, so the
/// sample variance of n of them has relative std √((2/n)(1 + 2·¼)) = √(3/n) = 0.87 % for
/// n = 40 000; the test allows 5 of those (4.3 %) per axis. (The ω̇ noise alone is also
/// checked, with the estimator's lag structure, in `tests/budget_monte_carlo.rs`.)
#[test]
fn differentiation_noise_is_two_q_over_dt_squared_through_the_compensator() {
    let n = 40_000;
    let (sigma, rate, arm) = (2e-3, 100.0, 1.0);
    let dt = 1.0 / rate;
    let r = V3::new(arm, 0.0, 0.0);
    let c = LeverArmCompensator::new(
        Stream::new(r, rate).unwrap(),
        MechanicalConfig,
        DifferentiatedConfig,
    )
    .unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x2a_2a11);
    let noise = Normal::new(0.0, sigma).unwrap();
    let g = V3::new(0.0, 0.0, 9.80665);
    let mut s = c.init();
    c.step(
        &mut s,
        CompensatorSample::without_array(V3::from_fn(|_, _| noise.sample(&mut rng)), g),
    );
    let (mut wd2, mut f2) = (V3::zeros(), V3::zeros());
    for _ in 0..n {
        let w = V3::from_fn(|_, _| noise.sample(&mut rng));
        let o = c.step(&mut s, CompensatorSample::without_array(w, g));
        let wd = o.angular_acceleration.unwrap();
        wd2 += wd.component_mul(&wd);
        let e = o.force - g;
        f2 += e.component_mul(&e);
    }
    let expect = 2.0 * sigma * sigma / (dt * dt);
    let tol = 5.0 * (3.0 / n as f64).sqrt();
    for axis in 0..3 {
        let ratio = wd2[axis] / n as f64 / expect;
        println!("ω̇ axis {axis}: var / (2Q/ΔT²) = {ratio:.4}");
        assert!((ratio - 1.0).abs() < tol, "axis {axis}: {ratio}");
    }
    for axis in [1, 2] {
        // the mechanical term W(ω_g) r adds only O(σ²) = 4e-6 m/s² to an error of 0.28
        let ratio = f2[axis] / n as f64 / (expect * arm * arm);
        println!("force axis {axis}: var / (2Q r²/ΔT²) = {ratio:.4}");
        assert!((ratio - 1.0).abs() < tol, "axis {axis}: {ratio}");
    }
}
