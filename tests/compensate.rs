//! The streaming compensator (issue 3 §4): with perfect sensors it returns the reference-point
//! specific force exactly (mechanical strategy, array source: configuration 1 gyro-free,
//! configuration 2 gyro-aided, custom layouts, and the closed forms of eq. 24 and 26) and to
//! the filter's accuracy for the low-pass variants; every strategy × source combination
//! runs; inadmissible samples are dropped and recovery is exact; f32 follows f64; every
//! configuration error names its field; the differentiated source's noise is 2Q/ΔT² (eq. 11)
//! through the compensator.
//!
//! "Perfect sensors" are the library's simulator ([`leverarm::sim`]) with ideal error models:
//! the array reads the forward model (*) and the triad `f + ω × (ω × r) + ω̇ × r` (eq. 1) of
//! the true motion, so the only errors left are rounding (tolerance 1e-9 m/s² on readings of
//! order 10–100 m/s², ≈ 1e5 ulps, against a first error term of ω̇-rounding × |r|).

use leverarm::array::{Accelerometer, Layout, config1, config2};
use leverarm::centripetal::{
    BuildCentripetal, CentripetalMode, CentripetalStrategy, FrequencyThresholdConfig,
    LowPassConfig, MechanicalConfig, MechanicalLowPassConfig,
};
use leverarm::compensate::{
    CompensatorOutput, CompensatorSample, LeverArmCompensator, SampleStatus, StateOf,
};
use leverarm::design::AccelNoise;
use leverarm::error::ShapeError;
use leverarm::filter::{ButterworthLowPass, LowPassSpec};
use leverarm::kinematics::{BodyAxes, centripetal, level};
use leverarm::motion::AngularVibration;
use leverarm::process::Process;
use leverarm::rectification::low_pass_dc_residual;
use leverarm::sim::Sampling;
use leverarm::sim::{
    AccelErrorModel, GyroErrorModel, Scenario, SensorModel, SimRun, Simulation, TriadModel, Trial,
};
use leverarm::solve::{Config1ClosedForm, Config2ClosedForm, DynEstimator, Estimator};
use leverarm::stream::Stream;
use leverarm::tangential::{
    ArraySolved, BuildTangential, DifferentiatedConfig, LowPassOnlyConfig, TangentialSource,
};
use nalgebra::{RealField, Vector3};
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};

type V3 = Vector3<f64>;

/// Sample rate of the simulated runs, Hz.
const FS: f64 = 200.0;
const DT: f64 = 1.0 / FS;
/// Rounding tolerance of an "exact" force, m/s² (module docs).
const EXACT: f64 = 1e-9;

/// The triad's lever arm in most tests: off every axis, 1.4 m long.
fn r() -> V3 {
    V3::new(0.7, -0.4, 1.1)
}

/// The stream of most tests: the triad at `r()`, sampled at `FS`.
fn stream() -> Stream<f64> {
    Stream::new(r(), FS).unwrap()
}

const PAPER: BodyAxes = BodyAxes::RightForwardUp;

/// The low-pass filters of the tests.
fn spec(order: usize, cutoff: f64) -> LowPassSpec {
    LowPassSpec::new(order, cutoff).unwrap()
}

/// A manoeuvre with a fast vibration on top: ω̇ up to ≈ 60 rad/s², ω up to ≈ 3.3 rad/s.
fn busy() -> Scenario {
    Scenario::HighDynamic.plus(Scenario::paper_vibration(3.0))
}

/// A perfect-sensor run of `layout` with the triad at `lever_arm`.
fn perfect(layout: &Layout, lever_arm: V3, scenario: &Scenario, seconds: f64) -> SimRun {
    let sensors = SensorModel::ideal(layout)
        .unwrap()
        .with_triad(TriadModel::new(lever_arm, AccelErrorModel::ideal()).unwrap());
    Simulation::from_scenario(scenario, Sampling::new(FS, seconds).unwrap(), sensors)
        .unwrap()
        .run(Trial::new(3, 0))
        .unwrap()
}

/// A run with the paper's sensor errors plus white noise: gyro `gyro_noise` rad/s,
/// accelerometers (array and triad) 1e-3 m/s².
fn noisy(layout: &Layout, scenario: &Scenario, seconds: f64, gyro_noise: f64) -> SimRun {
    let sensors = SensorModel::new(
        layout,
        AccelErrorModel::new(AccelErrorModel::PAPER_BIAS_STD, 1e-3).unwrap(),
        GyroErrorModel::from_paper()
            .with_noise_std(gyro_noise)
            .unwrap(),
    )
    .unwrap()
    .with_triad(TriadModel::new(r(), AccelErrorModel::new(1e-3, 1e-3).unwrap()).unwrap());
    Simulation::from_scenario(scenario, Sampling::new(FS, seconds).unwrap(), sensors)
        .unwrap()
        .run(Trial::new(11, 0))
        .unwrap()
}

type Out<C> = CompensatorOutput<f64, <C as CentripetalStrategy<f64>>::Mode>;

/// Compensate a whole run with [`LeverArmCompensator::step_batch`].
fn compensate<C, S>(c: &LeverArmCompensator<f64, C, S>, run: &SimRun) -> Vec<Out<C>>
where
    C: CentripetalStrategy<f64>,
    S: TangentialSource<f64>,
{
    let mut state = c.init();
    compensate_from(c, &mut state, run)
}

fn compensate_from<C, S>(
    c: &LeverArmCompensator<f64, C, S>,
    state: &mut StateOf<f64, C, S>,
    run: &SimRun,
) -> Vec<Out<C>>
where
    C: CentripetalStrategy<f64>,
    S: TangentialSource<f64>,
{
    let triad = run.triad().unwrap();
    let array: &[f64] = if c.array_len() > 0 { run.array() } else { &[] };
    let mut out = vec![c.last_output(state); run.len()];
    c.step_batch(state, run.gyro(), triad, array, &mut out)
        .unwrap();
    out
}

fn array_source(layout: &Layout, gyro_aided: bool) -> ArraySolved<DynEstimator<f64>> {
    let noise = AccelNoise::default();
    ArraySolved::new(if gyro_aided {
        Estimator::gyro_aided(layout, &noise).unwrap()
    } else {
        Estimator::gyro_free(layout, &noise).unwrap()
    })
    .unwrap()
}

/// The largest `|out.force − truth|` and `|ω̇ − truth|` over a run (from sample `from`).
fn worst<M>(out: &[CompensatorOutput<f64, M>], run: &SimRun, from: usize) -> (f64, f64) {
    let mut e = (0.0f64, 0.0f64);
    for (k, o) in out.iter().enumerate().skip(from) {
        assert!(!o.is_dropped());
        e.0 = e.0.max((o.force - run.true_specific_force()[k]).norm());
        if let Some(wd) = o.angular_acceleration {
            e.1 = e.1.max((wd - run.true_angular_acceleration()[k]).norm());
        }
    }
    e
}

fn exact_with_mechanical_array(layout: &Layout, gyro_aided: bool, what: &str) {
    exact_with_mechanical(layout, array_source(layout, gyro_aided), what);
}

/// Mechanical strategy and any array solver on a perfect-sensor run: exact.
fn exact_with_mechanical<S>(layout: &Layout, source: S, what: &str)
where
    S: BuildTangential<f64>,
{
    let run = perfect(layout, r(), &busy(), 3.0);
    let c = LeverArmCompensator::new(stream(), MechanicalConfig, source).unwrap();
    let out = compensate(&c, &run);
    let (ef, ewd) = worst(&out, &run, 0);
    // the motion is not trivial: the triad reads far from the reference point
    let lever: f64 = (0..run.len())
        .map(|k| (run.triad().unwrap()[k] - run.true_specific_force()[k]).norm())
        .fold(0.0, f64::max);
    println!("{what}: lever-arm effect up to {lever:.3} m/s², residual {ef:.2e} m/s², ω̇ {ewd:.2e}");
    assert!(lever > 50.0, "{what}: {lever}");
    assert!(ef < EXACT, "{what}: force off by {ef:e}");
    assert!(ewd < 1e-9, "{what}: ω̇ off by {ewd:e}");
    for (k, o) in out.iter().enumerate() {
        assert_eq!(o.mode, CentripetalMode::Mechanical);
        let (got, want) = (o.level(PAPER), level(&run.true_specific_force()[k], PAPER));
        assert!((got.roll - want.roll).abs() < 1e-10 && (got.pitch - want.pitch).abs() < 1e-10);
    }
}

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
        ArraySolved::new(Config1ClosedForm::<f64>::new(l).unwrap()).unwrap(),
        "config1 eq. 24",
    );
    exact_with_mechanical(
        &config2(l).unwrap(),
        ArraySolved::new(Config2ClosedForm::<f64>::new(l).unwrap()).unwrap(),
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

/// The same configuration in f32 and f64 (configuration 2, gyro-aided) on the same noisy run.
fn f32_follows_f64_with<C>(name: &str, config: C, tol: f64)
where
    C: BuildCentripetal<f32> + BuildCentripetal<f64> + Clone,
{
    let layout = config2(0.05).unwrap();
    let run = noisy(&layout, &busy(), 2.0, 1e-3);
    let est = Estimator::gyro_aided(&layout, &AccelNoise::default()).unwrap();
    let c64 = LeverArmCompensator::new(
        stream(),
        config.clone(),
        ArraySolved::new(est.clone()).unwrap(),
    )
    .unwrap();
    let s32 = Stream::new(r().cast::<f32>(), FS).unwrap();
    let c32 = LeverArmCompensator::new(s32, config, ArraySolved::new(est.cast::<f32>()).unwrap())
        .unwrap();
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
        assert_eq!(o32.mode.to_string(), o64.mode.to_string(), "{name}: {k}");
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
