//! The compensator's samples: inadmissible ones are dropped and recovery is exact, the
//! differentiator bridges a dropped sample, a warming-up first sample does not linger,
//! samples beyond the bounds are dropped before they can overflow, every configuration error
//! names its field, sample and batch shapes are checked.

mod common;

use common::compensate::*;
use leverarm::array::config1;
use leverarm::centripetal::{
    CentripetalStrategy, FrequencyThresholdConfig, LowPassConfig, MechanicalConfig,
    MechanicalLowPassConfig,
};
use leverarm::compensate::{CompensatorSample, LeverArmCompensator, SampleStatus, StateOf};
use leverarm::error::ShapeError;
use leverarm::filter::ButterworthLowPass;
use leverarm::kinematics::centripetal;
use leverarm::process::Process;
use leverarm::sim::SimRun;
use leverarm::stream::Stream;
use leverarm::tangential::{DifferentiatedConfig, LowPassOnlyConfig, TangentialSource};

/// No NaN or infinity anywhere in a state (its `Debug` form lists every field).
fn assert_clean<D: std::fmt::Debug>(state: &D) {
    let s = format!("{state:?}");
    assert!(!s.contains("NaN") && !s.contains("inf"), "{s}");
}

/// Drop samples 100 (gyro), 200 (triad) and, with an array, 300 (array) by making one
/// component non-finite, and compare with the run on the same samples with those removed.
fn recovery<C, S>(name: &str, c: &LeverArmCompensator<f64, C, S>, run: &SimRun)
where
    C: CentripetalStrategy<f64>,
    S: TangentialSource<f64>,
    StateOf<f64, C, S>: std::fmt::Debug,
{
    let n = c.array_len();
    let bad: &[usize] = if n > 0 { &[100, 200, 300] } else { &[100, 200] };
    let triad = run.triad().unwrap();
    let row = |k: usize| if n > 0 { run.array_row(k) } else { &[][..] };
    let mut dirty = c.init();
    let mut clean = c.init();
    let mut dropped = 0;
    let mut previous: Option<Out<C>> = None;
    for (k, (&w, &f)) in run.gyro().iter().zip(triad).enumerate() {
        let (mut w, mut f, mut a) = (w, f, row(k).to_vec());
        match bad.iter().position(|&b| b == k) {
            Some(0) => w.y = f64::NAN,
            Some(1) => f.z = f64::INFINITY,
            Some(_) => a[2] = f64::NEG_INFINITY,
            None => {}
        }
        let got = c.step(&mut dirty, CompensatorSample::new(w, f, &a));
        if bad.contains(&k) {
            dropped += 1;
            let p = previous.unwrap();
            assert!(got.is_dropped(), "{name}: sample {k}");
            assert_eq!(
                (got.force, got.angular_acceleration, got.mode),
                (p.force, p.angular_acceleration, p.mode),
                "{name}: a dropped sample returns the previous output"
            );
            assert_clean(&dirty);
            continue;
        }
        let want = c.step(&mut clean, CompensatorSample::new(w, f, &a));
        assert!(!got.is_dropped());
        if c.tangential().name() != "differentiate" {
            assert_eq!(
                got, want,
                "{name}: sample {k} differs from the run without the drops"
            );
        }
        previous = Some(got);
    }
    assert_eq!(dirty.dropped(), dropped, "{name}");
    assert_eq!(dirty.samples() + dropped, run.len() as u64);
    assert_clean(&dirty);
}

#[test]
fn inadmissible_samples_are_dropped_and_recovery_is_exact() {
    let layout = config1(0.05).unwrap();
    let run = noisy(&layout, &busy(), 2.0, 1e-3);
    let lp = spec(4, 2.0);
    let ft = FrequencyThresholdConfig::from_degrees(lp, 0.2);
    let ml = MechanicalLowPassConfig::new(lp);
    let c = LeverArmCompensator::new(stream(), ft, array_source(&layout, false)).unwrap();
    recovery("threshold + array", &c, &run);
    let c = LeverArmCompensator::new(stream(), ml, array_source(&layout, true)).unwrap();
    recovery("mechanical + low-pass + gyro-aided array", &c, &run);
    let c = LeverArmCompensator::new(stream(), LowPassConfig::new(lp), LowPassOnlyConfig).unwrap();
    recovery("low-pass + low-pass only", &c, &run);
    let c = LeverArmCompensator::new(stream(), ft, LowPassOnlyConfig).unwrap();
    recovery("threshold + low-pass only", &c, &run);
}

#[test]
fn the_differentiator_bridges_a_dropped_sample() {
    // after a drop, the next ω̇ is the difference over both intervals: the mean over the gap
    let layout = config1(0.05).unwrap();
    let run = noisy(&layout, &busy(), 1.0, 1e-3);
    let c = LeverArmCompensator::new(stream(), MechanicalConfig, DifferentiatedConfig).unwrap();
    let mut s = c.init();
    let g = run.gyro();
    let triad = run.triad().unwrap();
    for k in 0..run.len() {
        let mut f = triad[k];
        if k == 50 {
            f.x = f64::NAN;
        }
        let out = c.step(&mut s, CompensatorSample::without_array(g[k], f));
        assert_eq!(out.is_dropped(), k == 50);
        let Some(wd) = out.angular_acceleration else {
            assert_eq!((k, out.status), (0, SampleStatus::WarmingUp));
            continue;
        };
        let expect = match k {
            50 => (g[49] - g[48]) / DT, // held
            51 => (g[51] - g[49]) / (2.0 * DT),
            _ => (g[k] - g[k - 1]) / DT,
        };
        assert!(
            (wd - expect).norm() <= 1e-12 * expect.norm().max(1.0),
            "{k}"
        );
        if k != 50 {
            let want = triad[k] - wd.cross(&r()) - centripetal(&g[k], &r());
            assert!((out.force - want).norm() < 1e-9, "{k}");
        }
    }
    assert_clean(&s);
}

#[test]
fn a_warming_up_first_sample_does_not_linger_in_the_filters() {
    // the differentiator has no ω̇ on the first sample, so the stream is settled on a force
    // that still carries that sample's tangential term; it is settled again on the first
    // sample with ω̇, and from there the output is the filtered mechanical estimate exactly
    let layout = config1(0.05).unwrap();
    let run = perfect(&layout, r(), &busy(), 2.0);
    let lp = spec(2, 0.5);
    let c = LeverArmCompensator::new(
        stream(),
        MechanicalLowPassConfig::new(lp),
        DifferentiatedConfig,
    )
    .unwrap();
    let (g, triad) = (run.gyro(), run.triad().unwrap());
    let mut s = c.init();
    let first = c.settle_and_step(&mut s, CompensatorSample::without_array(g[0], triad[0]));
    assert_eq!(first.status, SampleStatus::WarmingUp);
    let lpf: ButterworthLowPass<V3> = lp.design(FS).unwrap();
    let mut reference = None;
    let mut worst: f64 = 0.0;
    for k in 1..run.len() {
        let o = c.step(&mut s, CompensatorSample::without_array(g[k], triad[k]));
        assert_eq!(o.status, SampleStatus::Valid, "{k}");
        let wd = o.angular_acceleration.unwrap();
        let x = triad[k] - wd.cross(&r()) - centripetal(&g[k], &r());
        let state = reference.get_or_insert_with(|| lpf.settled_state(x));
        let y = lpf.step(state, x);
        worst = worst.max((o.force - y).norm());
    }
    assert!(worst < EXACT, "{worst:e}");
    // what the first sample would have left in the filters: its tangential term
    let wd1 = (g[1] - g[0]) / DT;
    assert!(wd1.cross(&r()).norm() > 1.0, "{}", wd1.cross(&r()).norm());
}

#[test]
fn samples_beyond_the_bounds_are_dropped_before_they_can_overflow() {
    let c = LeverArmCompensator::new(
        stream(),
        MechanicalLowPassConfig::new(spec(2, 1.0)),
        LowPassOnlyConfig,
    )
    .unwrap();
    let mut s = c.init();
    let g = V3::new(0.0, 0.0, 9.8);
    c.settle(&mut s, &g);
    let good = c.step(&mut s, CompensatorSample::without_array(V3::zeros(), g));
    // finite, but ω × (ω × r) would overflow: beyond the stream's rate bound, so dropped
    let out = c.step(
        &mut s,
        CompensatorSample::without_array(V3::repeat(1e200), g),
    );
    assert!(out.is_dropped());
    assert_eq!(out.force, good.force);
    assert_eq!((s.samples(), s.dropped()), (1, 1));
    assert_clean(&s);
    let next = c.step(&mut s, CompensatorSample::without_array(V3::zeros(), g));
    assert!(!next.is_dropped() && (next.force - g).norm() < 1e-12);
    // tighter bounds model a real sensor's range
    let bounds = leverarm::stream::SampleBounds::new(35.0, 160.0).unwrap();
    let c = LeverArmCompensator::new(
        stream().with_bounds(bounds),
        MechanicalConfig,
        LowPassOnlyConfig,
    )
    .unwrap();
    let mut s = c.init();
    assert!(
        !c.step(
            &mut s,
            CompensatorSample::without_array(V3::repeat(34.9), g)
        )
        .is_dropped()
    );
    assert!(
        c.step(
            &mut s,
            CompensatorSample::without_array(V3::repeat(35.1), g)
        )
        .is_dropped()
    );
    assert!(
        c.step(
            &mut s,
            CompensatorSample::without_array(V3::zeros(), g * 20.0)
        )
        .is_dropped()
    );
}

#[test]
fn every_configuration_error_names_its_field() {
    // the stream: lever arm and rate, once
    let bad = V3::new(0.0, f64::NAN, 1.0);
    assert_eq!(Stream::new(bad, FS).unwrap_err().field, "lever_arm");
    for rate in [0.0, -100.0, f64::NAN, f64::INFINITY, 1e-308] {
        assert_eq!(
            Stream::new(r(), rate).unwrap_err().field,
            "sample_rate",
            "{rate}"
        );
    }
    // what the strategies and sources are built with is checked against the stream: a
    // filter above its Nyquist rate, a threshold time constant shorter than 4 samples
    let high = spec(2, 0.6 * FS);
    for e in [
        LeverArmCompensator::new(stream(), LowPassConfig::new(high), LowPassOnlyConfig)
            .unwrap_err(),
        LeverArmCompensator::new(
            stream(),
            MechanicalLowPassConfig::new(high),
            LowPassOnlyConfig,
        )
        .unwrap_err(),
        LeverArmCompensator::new(
            stream(),
            FrequencyThresholdConfig::from_degrees(high, 0.2),
            DifferentiatedConfig,
        )
        .unwrap_err(),
    ] {
        assert_eq!(e.field, "cutoff");
        assert!(
            e.to_string().starts_with("cutoff must be in (0, 100)"),
            "{e}"
        );
    }
    let mut short = FrequencyThresholdConfig::from_degrees(spec(2, 1.0), 0.2);
    short.max_period = 1e-3; // under 4 sample intervals at 200 Hz
    let e = LeverArmCompensator::new(stream(), short, DifferentiatedConfig).unwrap_err();
    assert_eq!(e.field, "max_period");
    // a mechanical strategy with a differentiator, in f32 too
    let s32 = Stream::new(r().cast::<f32>(), FS).unwrap();
    assert!(LeverArmCompensator::new(s32, MechanicalConfig, DifferentiatedConfig).is_ok());
}

#[test]
fn sample_and_batch_shapes_are_checked() {
    let layout = config1(0.05).unwrap();
    let c =
        LeverArmCompensator::new(stream(), MechanicalConfig, array_source(&layout, false)).unwrap();
    let mut s = c.init();
    let w = V3::zeros();
    let e = c
        .try_step(&mut s, CompensatorSample::new(w, w, &[0.0; 5]))
        .unwrap_err();
    assert_eq!(e, ShapeError::new("array", 6, 5));
    assert_eq!(e.to_string(), "array: expected 6 entries, got 5");
    assert_eq!(s, c.init(), "a rejected sample leaves the state alone");
    assert!(
        c.try_step(&mut s, CompensatorSample::new(w, w, &[0.0; 6]))
            .is_ok()
    );

    let d = LeverArmCompensator::new(stream(), MechanicalConfig, DifferentiatedConfig).unwrap();
    let mut ds = d.init();
    assert_eq!(
        d.try_step(&mut ds, CompensatorSample::new(w, w, &[1.0])),
        Err(ShapeError::new("array", 0, 1))
    );

    // batches: every slice is checked before anything runs
    let run = perfect(&layout, r(), &busy(), 0.2);
    let k = run.len();
    let triad = run.triad().unwrap();
    let fresh = c.init();
    let mut out = vec![c.last_output(&fresh); k];
    let mut st = c.init();
    let shape = |e: ShapeError| (e.field, e.expected, e.got);
    let e = c
        .step_batch(&mut st, run.gyro(), &triad[1..], run.array(), &mut out)
        .unwrap_err();
    assert_eq!(shape(e), ("force (one per gyro sample)", k, k - 1));
    let e = c
        .step_batch(&mut st, run.gyro(), triad, &run.array()[1..], &mut out)
        .unwrap_err();
    assert_eq!(shape(e), ("array (array_len per sample)", 6 * k, 6 * k - 1));
    let e = c
        .step_batch(&mut st, run.gyro(), triad, run.array(), &mut out[1..])
        .unwrap_err();
    assert_eq!(shape(e), ("out (one per gyro sample)", k, k - 1));
    assert_eq!(st, fresh);
    // and a batch is the same as the steps one by one
    c.step_batch(&mut st, run.gyro(), triad, run.array(), &mut out)
        .unwrap();
    let mut one = c.init();
    for i in 0..k {
        let o = c.step(
            &mut one,
            CompensatorSample::new(run.gyro()[i], triad[i], run.array_row(i)),
        );
        assert_eq!(o, out[i]);
    }
    assert_eq!(one, st);
    // without an array the array slice must be empty
    let mut o2 = vec![d.last_output(&d.init()); k];
    assert!(
        d.step_batch(&mut d.init(), run.gyro(), triad, &[], &mut o2)
            .is_ok()
    );
    assert!(
        d.step_batch(&mut d.init(), run.gyro(), triad, run.array(), &mut o2)
            .is_err()
    );
}

#[test]
#[should_panic(expected = "one array reading per sensor")]
fn step_panics_on_a_wrong_array_length() {
    let layout = config1(0.05).unwrap();
    let c =
        LeverArmCompensator::new(stream(), MechanicalConfig, array_source(&layout, false)).unwrap();
    let mut s = c.init();
    let w = V3::zeros();
    c.step(&mut s, CompensatorSample::new(w, w, &[0.0; 3]));
}
