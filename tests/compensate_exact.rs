//! The streaming compensator with perfect sensors: it returns the reference-point specific
//! force exactly with the mechanical strategy and the array source (configuration 1
//! gyro-free, configuration 2 gyro-aided, custom layouts, the closed forms of eq. 24 and 26),
//! to the filter's accuracy for the low-pass variants, and with the differentiated source on
//! a constant ω̇; it works over either scalar and starts without a transient.
//!
//! "Perfect sensors" are the library's simulator ([`leverarm::sim`]) with ideal error models:
//! the array reads the forward model (*) and the triad `f + ω × (ω × r) + ω̇ × r` (eq. 1) of
//! the true motion, so the only errors left are rounding (tolerance 1e-9 m/s² on readings of
//! order 10–100 m/s², ≈ 1e5 ulps, against a first error term of ω̇-rounding × |r|).

mod common;

use common::compensate::*;
use leverarm::array::{Accelerometer, Layout, config1, config2};
use leverarm::centripetal::{
    CentripetalMode, FrequencyThresholdConfig, LowPassConfig, MechanicalConfig,
    MechanicalLowPassConfig,
};
use leverarm::compensate::{
    CompensatorOutput, CompensatorSample, LeverArmCompensator, SampleStatus,
};
use leverarm::filter::ButterworthLowPass;
use leverarm::kinematics::centripetal;
use leverarm::process::Process;
use leverarm::sim::Scenario;
use leverarm::solve::{Config1ClosedForm, Config2ClosedForm};
use leverarm::stream::Stream;
use leverarm::tangential::{ArraySolved, DifferentiatedConfig, LowPassOnlyConfig};
use nalgebra::{RealField, Vector3};

#[test]
fn perfect_sensors_give_the_reference_force_exactly_config1_gyro_free() {
    exact_with_mechanical_array(&config1(0.05).unwrap(), false, "config1 gyro-free");
}

#[test]
fn perfect_sensors_give_the_reference_force_exactly_config2_gyro_aided() {
    exact_with_mechanical_array(&config2(0.05).unwrap(), true, "config2 gyro-aided");
}

#[test]
fn the_closed_forms_drive_the_compensator_exactly() {
    // the array source takes any solver: eq. 24 (gyro-free) and the corrected eq. 26
    // (gyro-aided) give the general estimator's exactness
    let l = 0.05;
    exact_with_mechanical(
        &config1(l).unwrap(),
        ArraySolved::new(Config1ClosedForm::<f64>::new(l).unwrap()),
        "config1 eq. 24",
    );
    exact_with_mechanical(
        &config2(l).unwrap(),
        ArraySolved::new(Config2ClosedForm::<f64>::new(l).unwrap()),
        "config2 eq. 26",
    );
}

/// Four triads at irregular, non-coplanar positions (N = 12, gyro-free) and seven skewed
/// single-axis sensors (gyro-aided).
fn custom_layouts() -> (Layout, Layout) {
    let corners = [
        V3::new(0.08, 0.01, -0.02),
        V3::new(-0.03, 0.09, 0.01),
        V3::new(-0.04, -0.05, 0.06),
        V3::new(0.02, -0.03, -0.1),
    ];
    let mut sensors = Vec::new();
    for p in corners {
        for axis in [V3::x(), V3::y(), V3::z()] {
            sensors.push(Accelerometer::new(p, axis).unwrap());
        }
    }
    let triads = Layout::new(sensors).unwrap();
    let skewed = Layout::from_arrays(
        &[
            [0.1, 0.0, 0.02],
            [-0.05, 0.08, 0.0],
            [0.0, -0.07, 0.05],
            [0.03, 0.03, -0.09],
            [-0.08, -0.02, -0.03],
            [0.06, -0.06, 0.07],
            [0.0, 0.1, 0.1],
        ],
        &[
            [0.0, 1.0, 0.3],
            [1.0, 0.2, 0.0],
            [0.3, 0.0, 1.0],
            [1.0, 1.0, 0.0],
            [0.0, 0.5, -1.0],
            [-0.7, 0.0, 0.4],
            [0.2, -1.0, 0.6],
        ],
    )
    .unwrap();
    (triads, skewed)
}

#[test]
fn perfect_sensors_give_the_reference_force_exactly_with_custom_layouts() {
    let (triads, skewed) = custom_layouts();
    exact_with_mechanical_array(&triads, false, "four triads gyro-free");
    exact_with_mechanical_array(&triads, true, "four triads gyro-aided");
    exact_with_mechanical_array(&skewed, true, "seven skewed sensors gyro-aided");
}

#[test]
fn perfect_sensors_give_the_filtered_reference_force_for_the_low_pass_variants() {
    // with perfect sensors, what enters a strategy's filter is known exactly: f for
    // mechanical + low-pass, f + W(ω) r for low-pass (the tangential term is removed by the
    // array); the output must be that signal through the same filter, to rounding
    let layout = config1(0.05).unwrap();
    let run = perfect(&layout, r(), &busy(), 3.0);
    let lp = spec(4, 1.0);
    let lpf: ButterworthLowPass<V3> = lp.design(FS).unwrap();
    let f = run.true_specific_force();
    let w = run.true_rate();
    let expect = |input: &dyn Fn(usize, CentripetalMode) -> V3,
                  out: &[CompensatorOutput<f64, CentripetalMode>]| {
        let mut s = lpf.settled_state(input(0, out[0].mode));
        let mut e = 0.0f64;
        for (k, o) in out.iter().enumerate() {
            let y = lpf.step(&mut s, input(k, o.mode));
            e = e.max((o.force - y).norm());
        }
        e
    };
    let through = |mode: CentripetalMode, k: usize| match mode {
        CentripetalMode::LowPass => f[k] + centripetal(&w[k], &r()),
        _ => f[k],
    };

    let c = LeverArmCompensator::new(
        stream(),
        MechanicalLowPassConfig::new(lp),
        array_source(&layout, false),
    )
    .unwrap();
    let mut st = c.init();
    c.settle(&mut st, &f[0]);
    let out = compensate_from(&c, &mut st, &run);
    let e = expect(&|k, m| through(m, k), &out);
    assert!(e < EXACT, "mechanical + low-pass: {e:e}");
    // and the filter is what separates it from the truth: its lag on the 3 Hz attitude swing
    let (lag, _) = worst(&out, &run, 0);
    assert!(lag > 0.1, "{lag}");

    let c = LeverArmCompensator::new(
        stream(),
        LowPassConfig::new(lp),
        array_source(&layout, false),
    )
    .unwrap();
    let mut st = c.init();
    c.settle(&mut st, &through(CentripetalMode::LowPass, 0));
    let out = compensate_from(&c, &mut st, &run);
    assert!(out.iter().all(|o| o.mode == CentripetalMode::LowPass));
    let e = expect(&|k, m| through(m, k), &out);
    assert!(e < EXACT, "low-pass: {e:e}");

    // the threshold strategy: a steady 0.6 rad/s turn is not periodic, so it stays in the
    // mechanical + low-pass mode it starts in; its one filter takes whichever input the mode
    // selects, sample by sample
    let turn = Scenario::Ramp { alpha_deg_s2: 20.0 };
    let run = perfect(&layout, r(), &turn, 3.0);
    let f = run.true_specific_force();
    let w = run.true_rate();
    let cfg = FrequencyThresholdConfig::from_degrees(lp, 0.2);
    let c = LeverArmCompensator::new(stream(), cfg, array_source(&layout, false)).unwrap();
    let mut st = c.init();
    c.settle(&mut st, &f[0]);
    let out = compensate_from(&c, &mut st, &run);
    assert!(
        out.iter()
            .all(|o| o.mode == CentripetalMode::MechanicalLowPass)
    );
    assert_eq!(st.centripetal().switches(), 0);
    let input = |k: usize, m: CentripetalMode| match m {
        CentripetalMode::LowPass => f[k] + centripetal(&w[k], &r()),
        _ => f[k],
    };
    let e = expect(&input, &out);
    assert!(e < EXACT, "threshold: {e:e}");
}

#[test]
fn differentiated_source_is_exact_on_a_constant_angular_acceleration() {
    // the ramps have ω = α t: first differences are exact, so mechanical + differentiated is
    // exact from the second sample on; the first has no predecessor: it is flagged as warming
    // up and nothing is subtracted, rather than pretending ω̇ = 0
    let layout = config1(0.05).unwrap();
    let run = perfect(
        &layout,
        r(),
        &Scenario::Ramp {
            alpha_deg_s2: 2000.0,
        },
        2.0,
    );
    let c = LeverArmCompensator::new(stream(), MechanicalConfig, DifferentiatedConfig).unwrap();
    let out = compensate(&c, &run);
    assert_eq!(out[0].angular_acceleration, None);
    assert_eq!(out[0].status, SampleStatus::WarmingUp);
    assert!(out[1..].iter().all(|o| o.status == SampleStatus::Valid));
    let (ef, ewd) = worst(&out, &run, 1);
    assert!(ef < EXACT && ewd < 1e-9, "{ef:e} {ewd:e}");
}

/// Run the strategy `config` builds with each source on a noisy run and check the basics;
/// `filters` says whether the strategy low-pass filters.

#[test]
fn works_generically_over_the_scalar() {
    fn at_rest<T: RealField + Copy>() -> Vector3<T> {
        let r = Vector3::new(T::one(), T::zero(), T::zero());
        let c = LeverArmCompensator::new(
            Stream::new(r, 100.0).unwrap(),
            MechanicalConfig,
            LowPassOnlyConfig,
        )
        .unwrap();
        let mut s = c.init();
        let g = Vector3::new(T::zero(), T::zero(), nalgebra::convert(9.8));
        c.step(
            &mut s,
            CompensatorSample::without_array(Vector3::zeros(), g),
        )
        .force
    }
    assert_eq!(at_rest::<f32>(), Vector3::new(0.0, 0.0, 9.8f32));
    assert_eq!(at_rest::<f64>(), V3::new(0.0, 0.0, 9.8));
}

#[test]
fn settle_and_step_starts_without_a_transient() {
    let layout = config1(0.05).unwrap();
    let run = perfect(&layout, r(), &busy(), 0.5);
    let c = LeverArmCompensator::new(
        stream(),
        MechanicalLowPassConfig::new(spec(2, 0.5)),
        array_source(&layout, false),
    )
    .unwrap();
    let triad = run.triad().unwrap();
    let sample = |k: usize| CompensatorSample::new(run.gyro()[k], triad[k], run.array_row(k));
    let f0 = run.true_specific_force()[0];
    // settled on the first sample's own mechanical estimate: the truth, with perfect sensors
    let mut s = c.init();
    let first = c.settle_and_step(&mut s, sample(0));
    assert!((first.force - f0).norm() < EXACT, "{}", first.force);
    // the same as settling by hand on the truth
    let mut by_hand = c.init();
    c.settle(&mut by_hand, &f0);
    assert!((c.step(&mut by_hand, sample(0)).force - first.force).norm() < EXACT);
    for k in 1..run.len() {
        let (a, b) = (c.step(&mut s, sample(k)), c.step(&mut by_hand, sample(k)));
        assert!((a.force - b.force).norm() < EXACT, "{k}");
    }
    // without settling, the filter starts from zero
    let mut cold = c.init();
    assert!((c.step(&mut cold, sample(0)).force - f0).norm() > 9.0);
    // an inadmissible first sample is dropped, and nothing is settled
    let mut s = c.init();
    let bad = CompensatorSample::new(V3::repeat(f64::NAN), triad[0], run.array_row(0));
    let out = c.settle_and_step(&mut s, bad);
    assert!(out.is_dropped() && out.force == V3::zeros());
    assert_eq!(s, {
        let mut fresh = c.init();
        c.step(&mut fresh, bad);
        fresh
    });
}
