//! What the compensator tests share (`tests/compensate_*.rs`): the stream, the simulated runs
//! (perfect and noisy), the compensator over a run, the array source, and the exactness check
//! with the mechanical strategy.

use leverarm::array::Layout;
use leverarm::centripetal::{CentripetalMode, CentripetalStrategy, MechanicalConfig};
use leverarm::compensate::{CompensatorOutput, LeverArmCompensator, StateOf};
use leverarm::design::AccelNoise;
use leverarm::filter::LowPassSpec;
use leverarm::kinematics::{BodyAxes, level};
use leverarm::process::Process;
use leverarm::sim::Sampling;
use leverarm::sim::{
    AccelErrorModel, GyroErrorModel, Scenario, SensorModel, SimRun, Simulation, TriadModel, Trial,
};
use leverarm::solve::{DynEstimator, Estimator};
use leverarm::stream::Stream;
use leverarm::tangential::{ArraySolved, BuildTangential, TangentialSource};
use nalgebra::Vector3;

pub type V3 = Vector3<f64>;

/// Sample rate of the simulated runs, Hz.
pub const FS: f64 = 200.0;
pub const DT: f64 = 1.0 / FS;
/// Rounding tolerance of an "exact" force, m/s² (module docs).
pub const EXACT: f64 = 1e-9;

/// The triad's lever arm in most tests: off every axis, 1.4 m long.
pub fn r() -> V3 {
    V3::new(0.7, -0.4, 1.1)
}

/// The stream of most tests: the triad at `r()`, sampled at `FS`.
pub fn stream() -> Stream<f64> {
    Stream::new(r(), FS).unwrap()
}

pub const PAPER: BodyAxes = BodyAxes::RightForwardUp;

/// The low-pass filters of the tests.
pub fn spec(order: usize, cutoff: f64) -> LowPassSpec {
    LowPassSpec::new(order, cutoff).unwrap()
}

/// A manoeuvre with a fast vibration on top: ω̇ up to ≈ 60 rad/s², ω up to ≈ 3.3 rad/s.
pub fn busy() -> Scenario {
    Scenario::HighDynamic.plus(Scenario::paper_vibration(3.0))
}

/// A perfect-sensor run of `layout` with the triad at `lever_arm`.
pub fn perfect(layout: &Layout, lever_arm: V3, scenario: &Scenario, seconds: f64) -> SimRun {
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
pub fn noisy(layout: &Layout, scenario: &Scenario, seconds: f64, gyro_noise: f64) -> SimRun {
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

pub type Out<C> = CompensatorOutput<f64, <C as CentripetalStrategy<f64>>::Mode>;

/// Compensate a whole run with [`LeverArmCompensator::step_batch`].
pub fn compensate<C, S>(c: &LeverArmCompensator<f64, C, S>, run: &SimRun) -> Vec<Out<C>>
where
    C: CentripetalStrategy<f64>,
    S: TangentialSource<f64>,
{
    let mut state = c.init();
    compensate_from(c, &mut state, run)
}

pub fn compensate_from<C, S>(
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

pub fn array_source(layout: &Layout, gyro_aided: bool) -> ArraySolved<DynEstimator<f64>> {
    let noise = AccelNoise::default();
    ArraySolved::new(if gyro_aided {
        Estimator::gyro_aided(layout, &noise).unwrap()
    } else {
        Estimator::gyro_free(layout, &noise).unwrap()
    })
}

/// The largest `|out.force − truth|` and `|ω̇ − truth|` over a run (from sample `from`).
pub fn worst<M>(out: &[CompensatorOutput<f64, M>], run: &SimRun, from: usize) -> (f64, f64) {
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

pub fn exact_with_mechanical_array(layout: &Layout, gyro_aided: bool, what: &str) {
    exact_with_mechanical(layout, array_source(layout, gyro_aided), what);
}

/// Mechanical strategy and any array solver on a perfect-sensor run: exact.
pub fn exact_with_mechanical<S>(layout: &Layout, source: S, what: &str)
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
