//! Six jobs a user of another INS project does first, written as a client crate writes them:
//! only `leverarm::` paths (and `nalgebra`), nothing private. Each job is one test.

use leverarm::array::{AccelArray, Accelerometer, Layout, config2};
use leverarm::budget::{BudgetInputs, ErrorBudget, gyro_sensitivity};
use leverarm::centripetal::{BuildCentripetal, CentripetalInput, CentripetalStrategy};
use leverarm::compensate::{CompensatorSample, LeverArmCompensator};
use leverarm::design::{AccelNoise, Design};
use leverarm::error::{ParameterError, Requirement};
use leverarm::kinematics::{centripetal, transfer_to_point};
use leverarm::model::readings;
use leverarm::placement::{Envelope, PlacementMode, PlacementProblem, SensorSpec};
use leverarm::process::Process;
use leverarm::solve::FixedEstimator;
use leverarm::stream::Stream;
use leverarm::tangential::ArraySolved;
use nalgebra::Vector3;

/// Job 1: the crash-test 3-2-2-2 array (a triad at the origin, two sensors at distance d on
/// each axis), gyro-free: each axis of ω̇ has std σ/d.
#[test]
fn job1_crash_test_array() {
    let (d, sigma) = (0.1, 1e-3);
    let (x, y, z) = (Vector3::x(), Vector3::y(), Vector3::z());
    let mut sensors = Vec::new();
    for (p, axes) in [
        (Vector3::zeros(), vec![x, y, z]),
        (x * d, vec![y, z]),
        (y * d, vec![x, z]),
        (z * d, vec![x, y]),
    ] {
        for u in axes {
            sensors.push(Accelerometer::new(p, u).unwrap());
        }
    }
    let layout = Layout::new(sensors).unwrap();
    let design = Design::gyro_free(&layout, &AccelNoise::Default(sigma)).unwrap();
    let budget = ErrorBudget::new(&design, &BudgetInputs::default()).unwrap();
    for axis in 0..3 {
        assert!((budget.wdot_std[axis] - sigma / d).abs() < 1e-12 * sigma / d);
    }
}

/// A user's own array type: a board of sensors with a serial number.
struct Board {
    serial: u32,
    sensors: Vec<Accelerometer>,
}

impl AccelArray for Board {
    fn accelerometers(&self) -> &[Accelerometer] {
        &self.sensors
    }
}

/// Job 2: a custom `AccelArray` designed directly, gyro-aided, each sensor's own σ.
#[test]
fn job2_custom_accel_array() {
    let mut sensors = Vec::new();
    for (k, p) in [[0.05, 0.0, 0.0], [0.0, 0.05, 0.0], [0.0, 0.0, 0.05]]
        .iter()
        .enumerate()
    {
        for u in [Vector3::x(), Vector3::y(), Vector3::z()] {
            let s = Accelerometer::new(Vector3::from(*p), u).unwrap();
            sensors.push(s.with_noise_std(1e-3 * (k + 1) as f64).unwrap());
        }
    }
    let board = Board { serial: 7, sensors };
    assert_eq!((board.serial, board.len()), (7, 9));
    board.validate().unwrap();
    // the sensors' own σ win over the default
    let design = Design::gyro_aided(&board, &AccelNoise::Default(1.0)).unwrap();
    assert_eq!(design.noise_std()[8], 3e-3);
    let (f, w, wd) = (
        Vector3::z() * 9.8,
        Vector3::new(0.3, 0.2, -0.1),
        Vector3::x(),
    );
    let a = readings(&board, &f, &w, &wd);
    let est = design.estimator().estimate(&a, &w);
    assert!((est.angular_acceleration - wd).norm() < 1e-9);
}

/// Mechanical compensation that leaves rates below a dead band alone (its configuration).
#[derive(Debug, Clone, Copy)]
struct DeadBand {
    band: f64,
}

/// The built strategy: the stream's lever arm and the band.
#[derive(Debug, Clone, Copy)]
struct DeadBandStrategy {
    r: Vector3<f64>,
    band: f64,
}

impl BuildCentripetal<f64> for DeadBand {
    type Strategy = DeadBandStrategy;
    fn build(&self, stream: &Stream<f64>) -> Result<DeadBandStrategy, ParameterError> {
        let band = Requirement::NonNegative.check("band", self.band)?;
        Ok(DeadBandStrategy {
            r: *stream.lever_arm(),
            band,
        })
    }
}

impl Process for DeadBandStrategy {
    type Input<'a> = CentripetalInput<f64>;
    type Output = Vector3<f64>;
    type State = ();
    fn init(&self) {}
    fn step(&self, _: &mut (), input: CentripetalInput<f64>) -> Vector3<f64> {
        if input.omega_gyro.norm() > self.band {
            input.f_p - centripetal(&input.omega_gyro, &self.r)
        } else {
            input.f_p
        }
    }
}

impl CentripetalStrategy<f64> for DeadBandStrategy {
    type Mode = &'static str;
    fn mode(&self, _: &()) -> &'static str {
        "dead band"
    }
    fn settle(&self, _: &mut (), _: &Vector3<f64>) {}
}

/// Job 3: a custom strategy (mechanical with a dead band) in the library's compensator.
#[test]
fn job3_custom_strategy() {
    let layout = config2(0.05).unwrap();
    let design = Design::gyro_aided(&layout, &AccelNoise::Default(1e-3)).unwrap();
    let r = Vector3::new(0.5, -0.2, 0.1);
    let source = ArraySolved::new(design.into_estimator()).unwrap();
    let stream = Stream::new(r, 200.0).unwrap();
    let comp = LeverArmCompensator::new(stream, DeadBand { band: 0.05 }, source).unwrap();
    let (f, w, wd) = (
        Vector3::z() * 9.8,
        Vector3::new(0.4, -0.6, 1.5),
        Vector3::x(),
    );
    let array = readings(&layout, &f, &w, &wd);
    let triad = transfer_to_point(&f, &w, &wd, &r);
    let mut state = comp.init();
    let out = comp.step(&mut state, CompensatorSample::new(w, triad, &array));
    assert!((out.force - f).norm() < 1e-9);
    assert!((out.angular_acceleration.unwrap() - wd).norm() < 1e-9);
}

/// Job 4: the f32 firmware image of a config-2 estimator through postcard, loaded back; an
/// image loaded as the wrong sensor count is refused.
#[test]
fn job4_firmware_image() {
    let design = Design::gyro_aided(&config2(0.05).unwrap(), &AccelNoise::Default(1e-3)).unwrap();
    let fixed: FixedEstimator<f32, 6> = design.estimator().cast::<f32>().to_fixed().unwrap();
    let image = postcard::to_allocvec(&fixed).unwrap();
    let loaded: FixedEstimator<f32, 6> = postcard::from_bytes(&image).unwrap();
    assert_eq!(loaded, fixed);
    let wrong: Result<FixedEstimator<f32, 7>, _> = postcard::from_bytes(&image);
    assert!(wrong.is_err());
}

/// Job 5: the configuration-2 budget against |ω|: the total ω̇ std (the norm over the axes)
/// with a gyro of white noise σ_g grows with the rate (eq. 27).
#[test]
fn job5_config2_budget_against_rate() {
    let (sigma, sigma_g) = (1e-3, 1e-3);
    let design = Design::gyro_aided(&config2(0.05).unwrap(), &AccelNoise::Default(sigma)).unwrap();
    for rate in [0.0, 1.0, 2.0, 5.0, 10.0] {
        let omega = Vector3::new(1.0, 1.0, 1.0).normalize() * rate;
        let budget = ErrorBudget::new(&design, &BudgetInputs::default().at_rate(omega)).unwrap();
        let s = gyro_sensitivity(&design, &omega);
        let total = (0..3)
            .map(|k| budget.wdot_std[k].powi(2) + sigma_g * sigma_g * s.row(k).norm_squared())
            .sum::<f64>()
            .sqrt();
        // configuration 2: 3σ²/(2l²) from the array, 2σ_g²|ω|² from the gyro noise
        let expected = (1.5 * (sigma / 0.05f64).powi(2) + 2.0 * (sigma_g * rate).powi(2)).sqrt();
        assert!(
            (total - expected).abs() < 1e-12 * expected,
            "{total} against {expected}"
        );
    }
}

/// Job 6: eight sensors placed in a 10 × 8 × 6 cm box, gyro-aided, near the information
/// bound.
#[test]
fn job6_designer_eight_sensors() {
    let envelope = Envelope::cuboid(Vector3::new(0.05, 0.04, 0.03)).unwrap();
    let result = PlacementProblem::new(SensorSpec::Count(8), envelope)
        .with_mode(PlacementMode::GyroAided)
        .with_noise_std(1e-3)
        .with_seed(0)
        .run()
        .unwrap();
    assert_eq!(result.layout.len(), 8);
    let ratio = result.evaluation.ratio;
    assert!((1.0..1.005).contains(&ratio), "{ratio}");
}
