//! How far the `f32` compensator is from the `f64` one over the paper's scenarios (§4.2: the
//! low- and high-dynamic 650 s ramps, the 10° vibration from 1 to 20 Hz), with the paper's
//! sensor errors, configuration 1 (gyro-free) and 2 (gyro-aided) at l = 5 cm, the triad at
//! r = 1 m, and the differentiated gyro.
//!
//! # The bound
//!
//! With unit roundoff `u = 2⁻²⁴`, the `f32` output differs from the `f64` one by at most
//!
//! ```text
//! max_k |f̂32_k − f̂64_k|  ≤  c · u · max_k M_k,      c = N + 16,
//! M_k = |f_P| + |ω_g|² |r| + |r| (Σ_i ‖k_i‖ |A_i| + ‖K_c‖ |w(ω_g)|)   (array source)
//!       + 2 |r| |ω_g| / ΔT                                             (differentiated source)
//! ```
//!
//! while the modes agree. Each term of `M` is the magnitude of one sum the step computes: the
//! triad reading, the centripetal term `ω × (ω × r)`, the tangential term from the estimate
//! `Σ k_i A_i (+ K_c w)` (N products, each input rounded once) or from the difference
//! `(ω_k − ω_{k−1})/ΔT`; a sum of n terms in floating point is off by at most `(n + 1) u`
//! times the sum of their magnitudes, the readings and gains add one rounding each, and the
//! low-pass filter is linear with an impulse response of absolute sum below 1.1 and its own
//! compensated rounding, which the 16 leaves room for. It is a normwise bound: it says
//! nothing about the relative error of a force component that happens to be small.
//!
//! The measured worst ratio `max |Δf| / (u max M)` is printed for each case; the test fails if
//! any exceeds `c`. The frequency-threshold strategy switches on estimates, so near its
//! threshold f32 and f64 may switch a few samples apart; the bound is checked on the samples
//! where the modes agree, and the disagreements are counted and must be rare.
#![cfg(feature = "sim")]

use leverarm::array::{Layout, config1, config2};
use leverarm::centripetal::{
    BuildCentripetal, FrequencyThresholdConfig, MechanicalConfig, MechanicalLowPassConfig,
};
use leverarm::compensate::{CompensatorSample, LeverArmCompensator};
use leverarm::design::AccelNoise;
use leverarm::filter::LowPassSpec;
use leverarm::model::centripetal_vector;
use leverarm::prelude::*;
use leverarm::sim::{
    AccelErrorModel, GyroErrorModel, Sampling, Scenario, SensorModel, SimRun, Simulation,
    TriadModel, Trial,
};
use leverarm::solve::{DynEstimator, Mode};
use leverarm::stream::Stream;
use leverarm::tangential::{ArraySolved, DifferentiatedConfig};
use nalgebra::Vector3;

const U: f64 = f32::EPSILON as f64 / 2.0;

fn run(layout: &Layout, scenario: &Scenario, rate: f64, seconds: f64) -> SimRun {
    let r = Vector3::new(1.0, 0.0, 0.0);
    let sensors = SensorModel::new(
        layout,
        AccelErrorModel::from_paper(),
        GyroErrorModel::from_paper().with_noise_std(1e-3).unwrap(),
    )
    .unwrap()
    .with_triad(TriadModel::new(r, AccelErrorModel::from_paper()).unwrap());
    Simulation::from_scenario(scenario, Sampling::new(rate, seconds).unwrap(), sensors)
        .unwrap()
        .run(Trial::new(2020, 0))
        .unwrap()
}

/// What one comparison found.
struct Found {
    ratio: f64,
    worst: f64,
    disagreements: usize,
}

/// Run the f64 and the f32 compensator on the same samples (the f32 one on the readings
/// rounded to f32) and compare.
fn compare<C64, C32, S64, S32>(
    config: (C64, C32),
    source64: S64,
    source32: S32,
    run: &SimRun,
    m: &dyn Fn(usize) -> f64,
) -> Found
where
    C64: BuildCentripetal<f64>,
    C32: BuildCentripetal<f32>,
    S64: BuildTangential<f64>,
    S32: BuildTangential<f32>,
{
    let rate = run.sampling().rate_hz();
    let r = Vector3::new(1.0, 0.0, 0.0);
    let c64 = LeverArmCompensator::new(Stream::new(r, rate).unwrap(), config.0, source64).unwrap();
    let c32 =
        LeverArmCompensator::new(Stream::new(r.cast(), rate).unwrap(), config.1, source32).unwrap();
    let (mut s64, mut s32) = (c64.init(), c32.init());
    let triad = run.triad().unwrap();
    let use_array = c64.array_len() > 0;
    let (mut worst, mut max_m, mut disagreements) = (0.0f64, 0.0f64, 0);
    let mut row32 = vec![0.0f32; run.sensors()];
    for (k, (&g, &f)) in run.gyro().iter().zip(triad).enumerate() {
        let a64: &[f64] = if use_array { run.array_row(k) } else { &[] };
        for (d, s) in row32.iter_mut().zip(a64) {
            *d = *s as f32;
        }
        let a32: &[f32] = if use_array { &row32 } else { &[] };
        let (o64, o32) = if k == 0 {
            (
                c64.settle_and_step(&mut s64, CompensatorSample::new(g, f, a64)),
                c32.settle_and_step(&mut s32, CompensatorSample::new(g.cast(), f.cast(), a32)),
            )
        } else {
            (
                c64.step(&mut s64, CompensatorSample::new(g, f, a64)),
                c32.step(&mut s32, CompensatorSample::new(g.cast(), f.cast(), a32)),
            )
        };
        max_m = max_m.max(m(k));
        if format!("{:?}", o64.mode) != format!("{:?}", o32.mode) {
            disagreements += 1;
            continue;
        }
        worst = worst.max((o32.force.cast::<f64>() - o64.force).norm());
    }
    Found {
        ratio: worst / (U * max_m),
        worst,
        disagreements,
    }
}

/// `M_k` of the array source (module docs).
fn array_magnitude<'a>(run: &'a SimRun, est: &'a DynEstimator<f64>) -> impl Fn(usize) -> f64 + 'a {
    let k = est.wdot_gain();
    let norms: Vec<f64> = (0..k.ncols()).map(|i| k.column(i).norm()).collect();
    let kc = est.wdot_centripetal_gain().norm();
    move |i| {
        let w = run.gyro()[i];
        let sum: f64 = norms
            .iter()
            .zip(run.array_row(i))
            .map(|(n, a)| n * a.abs())
            .sum();
        let cw = if est.mode() == Mode::GyroAided {
            kc * centripetal_vector(&w).norm()
        } else {
            0.0
        };
        run.triad().unwrap()[i].norm() + w.norm_squared() + sum + cw
    }
}

#[test]
fn f32_stays_within_its_rounding_bound_over_the_paper_scenarios() {
    let l = 0.05;
    let low_pass = LowPassSpec::new(2, 0.5).unwrap();
    let threshold = FrequencyThresholdConfig::from_degrees(low_pass, 0.2);
    let scenarios = [
        ("low-dynamic 650 s", Scenario::LowDynamic, 100.0, 650.0),
        ("high-dynamic 650 s", Scenario::HighDynamic, 100.0, 650.0),
        (
            "vibration 1 Hz",
            Scenario::paper_vibration(1.0),
            200.0,
            40.0,
        ),
        (
            "vibration 5 Hz",
            Scenario::paper_vibration(5.0),
            200.0,
            40.0,
        ),
        (
            "vibration 20 Hz",
            Scenario::paper_vibration(20.0),
            400.0,
            40.0,
        ),
    ];
    let mlp = MechanicalLowPassConfig::new(low_pass);
    let mut worst_ratio = 0.0f64;
    for (layout, mode) in [
        (config1(l).unwrap(), Mode::GyroFree),
        (config2(l).unwrap(), Mode::GyroAided),
    ] {
        let n = layout.len();
        let c = (n + 16) as f64;
        let est = leverarm::design::Design::new(
            &layout,
            &AccelNoise::default(),
            mode,
            &Default::default(),
        )
        .unwrap()
        .into_estimator();
        for (name, scenario, rate, seconds) in &scenarios {
            let run = run(&layout, scenario, *rate, *seconds);
            let m = array_magnitude(&run, &est);
            let arrays = || {
                (
                    ArraySolved::new(est.clone()),
                    ArraySolved::new(est.cast::<f32>()),
                )
            };
            let mut cases = Vec::new();
            let (a64, a32) = arrays();
            cases.push((
                "mechanical",
                compare((MechanicalConfig, MechanicalConfig), a64, a32, &run, &m),
            ));
            let (a64, a32) = arrays();
            cases.push((
                "mechanical + low-pass",
                compare((mlp, mlp), a64, a32, &run, &m),
            ));
            let (a64, a32) = arrays();
            cases.push((
                "threshold",
                compare((threshold, threshold), a64, a32, &run, &m),
            ));
            for (strategy, found) in cases {
                println!(
                    "{name:>18} {mode:>10} {strategy:>22}: max |Δf| {:.2e} m/s², {:.2} u·max M \
                     (bound {c}), modes disagree on {} of {} samples",
                    found.worst,
                    found.ratio,
                    found.disagreements,
                    run.len()
                );
                assert!(
                    found.ratio <= c,
                    "{name} {mode} {strategy}: {:.2} > {c}",
                    found.ratio
                );
                assert!(
                    found.disagreements * 1000 <= run.len(),
                    "{name} {mode} {strategy}: modes disagree on {} samples",
                    found.disagreements
                );
                worst_ratio = worst_ratio.max(found.ratio);
            }
        }
    }
    // the differentiated source: its difference adds 2 |r| |ω_g| / ΔT to M
    for (name, scenario, rate, seconds) in &scenarios[..3] {
        let run = run(&config1(l).unwrap(), scenario, *rate, *seconds);
        let m = |i: usize| {
            let w = run.gyro()[i];
            run.triad().unwrap()[i].norm() + w.norm_squared() + 2.0 * w.norm() * rate
        };
        let found = compare(
            (mlp, mlp),
            DifferentiatedConfig,
            DifferentiatedConfig,
            &run,
            &m,
        );
        println!(
            "{name:>18} differentiated mechanical + low-pass: max |Δf| {:.2e} m/s², {:.2} u·max M",
            found.worst, found.ratio
        );
        assert!(found.ratio <= 16.0, "{name}: {:.2}", found.ratio);
        worst_ratio = worst_ratio.max(found.ratio);
    }
    println!("worst over every case: {worst_ratio:.2} u·max M");
}
