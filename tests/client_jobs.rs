//! Six jobs a user of another INS project does first, written as a client crate writes them:
//! only `leverarm::` paths (nalgebra through `leverarm::nalgebra`), nothing private. Each job
//! is one test.

use leverarm::Error;
use leverarm::array::{AccelArray, Accelerometer, Layout, config2};
use leverarm::budget::{BudgetInputs, ErrorBudget};
use leverarm::centripetal::{CentripetalInput, StatelessStrategy};
use leverarm::compensate::{CompensatorSample, LeverArmCompensator};
use leverarm::design::{AccelNoise, Design};
use leverarm::kinematics::{centripetal, transfer_to_point};
use leverarm::model::readings;
use leverarm::nalgebra::Vector3;
use leverarm::placement::{Envelope, PlacementMode, PlacementProblem, SensorSpec};
use leverarm::prelude::*;
use leverarm::solve::{FixedEstimator, ImageError};
use leverarm::stream::Stream;
use leverarm::tangential::ArraySolved;

/// Job 1: the crash-test 3-2-2-2 array (a triad at the origin, two sensors at distance d on
/// each axis), gyro-free: each axis of ω̇ has std σ/d.
#[test]
fn job1_crash_test_array() -> Result<(), Error> {
    let (d, sigma) = (0.1, 1e-3);
    let (x, y, z) = (Vector3::x(), Vector3::y(), Vector3::z());
    let arms = [
        (x * 0.0, vec![x, y, z]),
        (x * d, vec![y, z]),
        (y * d, vec![x, z]),
        (z * d, vec![x, y]),
    ];
    let sensors = arms
        .into_iter()
        .flat_map(|(p, axes)| axes.into_iter().map(move |u| Accelerometer::new(p, u)));
    let layout = Layout::new(sensors.collect::<Result<_, _>>()?)?;
    let design = Design::gyro_free(&layout, &AccelNoise::Uniform(sigma))?;
    let budget = ErrorBudget::new(&design, &BudgetInputs::default())?;
    for axis in 0..3 {
        assert!((budget.wdot_std[axis] - sigma / d).abs() < 1e-12 * sigma / d);
    }
    Ok(())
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

/// Job 2: a custom `AccelArray` designed directly, gyro-aided, with each sensor's own σ.
#[test]
fn job2_custom_accel_array() -> Result<(), Error> {
    let axes = [Vector3::x(), Vector3::y(), Vector3::z()];
    let mut sensors = Vec::new();
    for (k, p) in axes.iter().enumerate() {
        for u in axes {
            sensors.push(Accelerometer::new(p * 0.05, u)?.with_noise_std(1e-3 * (k + 1) as f64)?);
        }
    }
    let board = Board { serial: 7, sensors };
    assert_eq!((board.serial, board.len()), (7, 9));
    let design = Design::gyro_aided(&board, &AccelNoise::FromLayout)?;
    assert_eq!(design.noise_std()[8], 3e-3);
    let (f, w, wd) = (
        Vector3::z() * 9.8,
        Vector3::new(0.3, 0.2, -0.1),
        Vector3::x(),
    );
    let est = design
        .estimator()
        .estimate(&readings(&board, &f, &w, &wd), &w);
    assert!((est.angular_acceleration - wd).norm() < 1e-9);
    Ok(())
}

/// Mechanical compensation that leaves rates below a dead band alone.
#[derive(Debug, Clone, Copy)]
struct DeadBand {
    band: f64,
}

impl StatelessStrategy for DeadBand {
    type Scalar = f64;
    fn compensate(&self, input: CentripetalInput<f64>, r: &Vector3<f64>) -> Vector3<f64> {
        if input.omega_gyro.norm() > self.band {
            input.f_p - centripetal(&input.omega_gyro, r)
        } else {
            input.f_p
        }
    }
}

/// Job 3: a custom strategy (mechanical with a dead band) in the library's compensator.
#[test]
fn job3_custom_strategy() -> Result<(), Error> {
    let layout = config2(0.05)?;
    let design = Design::gyro_aided(&layout, &AccelNoise::Uniform(1e-3))?;
    let r = Vector3::new(0.5, -0.2, 0.1);
    let source = ArraySolved::new(design.into_estimator());
    let comp = LeverArmCompensator::new(Stream::new(r, 200.0)?, DeadBand { band: 0.05 }, source)?;
    let (f, w, wd) = (
        Vector3::z() * 9.8,
        Vector3::new(0.4, -0.6, 1.5),
        Vector3::x(),
    );
    let (array, triad) = (
        readings(&layout, &f, &w, &wd),
        transfer_to_point(&f, &w, &wd, &r),
    );
    let out = comp.step(&mut comp.init(), CompensatorSample::new(w, triad, &array));
    assert!((out.force - f).norm() < 1e-9);
    assert!((out.angular_acceleration.unwrap() - wd).norm() < 1e-9);
    Ok(())
}

/// Job 4: the f32 firmware image of a config-2 estimator, loaded back; an image loaded as the
/// wrong sensor count is refused with an error that says so.
#[test]
fn job4_firmware_image() -> Result<(), Error> {
    let design = Design::gyro_aided(&config2(0.05)?, &AccelNoise::Uniform(1e-3))?;
    let fixed = design.estimator().cast::<f32>().to_fixed::<6>()?;
    let image = fixed.to_image();
    assert_eq!(FixedEstimator::from_image(&image)?, fixed);
    let wrong = FixedEstimator::<f32, 7>::from_image(&image);
    assert!(matches!(wrong, Err(ImageError::SensorCount { .. })));
    Ok(())
}

/// Job 5: the configuration-2 budget against |ω|: the total ω̇ std (the norm over the axes)
/// with a gyro of white noise σ_g grows with the rate (eq. 27).
#[test]
fn job5_config2_budget_against_rate() -> Result<(), Error> {
    let (sigma, sigma_g) = (1e-3, 1e-3);
    let design = Design::gyro_aided(&config2(0.05)?, &AccelNoise::Uniform(sigma))?;
    for rate in [0.0, 1.0, 2.0, 5.0, 10.0] {
        let inputs = BudgetInputs::default().at_rate(Vector3::repeat(rate / 3f64.sqrt()));
        let total = ErrorBudget::new(&design, &inputs.with_gyro_noise(sigma_g))?
            .total_wdot_rms
            .norm();
        // configuration 2: 3σ²/(2l²) from the array, 2σ_g²|ω|² from the gyro noise
        let expected = (1.5 * (sigma / 0.05f64).powi(2) + 2.0 * (sigma_g * rate).powi(2)).sqrt();
        assert!(
            (total - expected).abs() < 1e-12 * expected,
            "{total} against {expected}"
        );
    }
    Ok(())
}

/// Job 6: eight sensors placed in a 10 × 8 × 6 cm box, gyro-aided, near the information
/// bound.
#[test]
fn job6_designer_eight_sensors() -> Result<(), Error> {
    let envelope = Envelope::cuboid(Vector3::new(0.05, 0.04, 0.03))?;
    let result = PlacementProblem::new(SensorSpec::Count(8), envelope)
        .with_mode(PlacementMode::GyroAided)
        .with_noise_std(1e-3)
        .with_seed(0)
        .run()?;
    assert_eq!(result.layout.len(), 8);
    let ratio = result.evaluation.ratio;
    assert!((1.0..1.005).contains(&ratio), "{ratio}");
    Ok(())
}
