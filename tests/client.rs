//! The crate as a client crate sees it: only `leverarm::` paths of the modules in the crate
//! docs' table of contents (and `nalgebra`), nothing private. A user's own layout (three
//! triads on a plate), designed gyro-aided and shipped as a fixed-size `f32` estimator in its
//! firmware image; a user's own centripetal strategy (mechanical compensation with a dead band); both
//! run in the library's compensator, on the truth of a spinning, accelerating body.

use leverarm::array::{AccelArray, Accelerometer, Layout};
use leverarm::centripetal::{BuildCentripetal, CentripetalInput, CentripetalStrategy};
use leverarm::compensate::{CompensatorSample, LeverArmCompensator, SampleStatus};
use leverarm::design::{AccelNoise, Design};
use leverarm::error::{ParameterError, Requirement};
use leverarm::kinematics::{centripetal, transfer_to_point};
use leverarm::model::readings;
use leverarm::nalgebra::Vector3;
use leverarm::process::Process;
use leverarm::solve::{FixedEstimator, Mode};
use leverarm::stream::Stream;
use leverarm::tangential::ArraySolved;

/// Three triads on a plate: at (±10, 0, 0) cm and (0, 10, 0) cm, body-aligned.
fn plate() -> Layout {
    let mut sensors = Vec::new();
    for p in [[0.1, 0.0, 0.0], [-0.1, 0.0, 0.0], [0.0, 0.1, 0.0]] {
        for u in [Vector3::x(), Vector3::y(), Vector3::z()] {
            sensors.push(Accelerometer::new(Vector3::from(p), u).unwrap());
        }
    }
    Layout::new(sensors).unwrap()
}

/// Mechanical compensation that leaves rates below a dead band alone (its configuration).
#[derive(Debug, Clone, Copy)]
struct DeadBand {
    /// Below this |ω_g| (rad/s) nothing is subtracted.
    band: f64,
}

/// The built strategy: the stream's lever arm, the band in the scalar of the stream.
#[derive(Debug, Clone, Copy)]
struct DeadBandStrategy {
    r: Vector3<f32>,
    band: f32,
}

impl BuildCentripetal<f32> for DeadBand {
    type Strategy = DeadBandStrategy;
    fn build(&self, stream: &Stream<f32>) -> Result<DeadBandStrategy, ParameterError> {
        let band = Requirement::NonNegative.check("band", self.band)?;
        Ok(DeadBandStrategy {
            r: *stream.lever_arm(),
            band: band as f32,
        })
    }
}

impl Process for DeadBandStrategy {
    type Input<'a> = CentripetalInput<f32>;
    type Output = Vector3<f32>;
    /// Whether the last sample was compensated.
    type State = bool;
    fn init(&self) -> bool {
        false
    }
    fn step(&self, active: &mut bool, input: CentripetalInput<f32>) -> Vector3<f32> {
        *active = input.omega_gyro.norm() > self.band;
        if *active {
            input.f_p - centripetal(&input.omega_gyro, &self.r)
        } else {
            input.f_p
        }
    }
}

impl CentripetalStrategy<f32> for DeadBandStrategy {
    type Mode = &'static str;
    fn mode(&self, active: &bool) -> &'static str {
        if *active { "mechanical" } else { "dead band" }
    }
}

#[test]
fn a_custom_layout_a_fixed_f32_estimator_and_a_custom_strategy() {
    let layout = plate();
    assert_eq!(layout.len(), 9);
    // design time, f64: gyro-aided (three triads in one plane do not see ω̇ gyro-free)
    let noise = AccelNoise::Uniform(1e-3);
    assert!(Design::gyro_free(&layout, &noise).is_err());
    let design = Design::gyro_aided(&layout, &noise).unwrap();
    // the firmware image: the same gains, nine sensors, f32, with a header and a CRC-32
    let fixed: FixedEstimator<f32, 9> = design.estimator().cast::<f32>().to_fixed().unwrap();
    let image = fixed.to_image();
    let loaded = FixedEstimator::<f32, 9>::from_image(&image).unwrap();
    assert_eq!(loaded, fixed);
    assert_eq!((loaded.mode(), loaded.sensors()), (Mode::GyroAided, 9));

    // the truth: gravity, a spin, an angular acceleration; a triad at r
    let r = Vector3::new(0.5, -0.2, 0.1);
    let (f, w, wd) = (
        Vector3::new(0.3, -0.1, 9.8),
        Vector3::new(0.4, -0.6, 1.5),
        Vector3::new(2.0, -1.0, 0.5),
    );
    let array: Vec<f32> = readings(&layout, &f, &w, &wd)
        .iter()
        .map(|&a| a as f32)
        .collect();
    let array: [f32; 9] = array.try_into().unwrap();
    let triad = transfer_to_point(&f, &w, &wd, &r).cast::<f32>();

    // the run time, f32: the estimator alone, then in the compensator with the strategy
    let est = loaded.estimate(&array, &w.cast());
    assert!((est.angular_acceleration - wd.cast::<f32>()).norm() < 1e-3);
    assert!((est.force.unwrap() - f.cast::<f32>()).norm() < 1e-3);
    let comp = LeverArmCompensator::new(
        Stream::new(r.cast::<f32>(), 200.0).unwrap(),
        DeadBand { band: 0.05 },
        ArraySolved::new(loaded),
    )
    .unwrap();
    let mut state = comp.init();
    let out = comp.step(&mut state, CompensatorSample::new(w.cast(), triad, &array));
    assert_eq!(out.status, SampleStatus::Valid);
    assert_eq!(out.mode, "mechanical");
    assert!((out.force - f.cast::<f32>()).norm() < 1e-3, "{}", out.force);
    // a body at rest but for a slow turn inside the band: nothing is subtracted but ω̇ × r
    let slow = Vector3::new(0.0, 0.0, 0.01);
    let at_rest = readings(&layout, &f, &slow, &Vector3::zeros());
    let at_rest: Vec<f32> = at_rest.iter().map(|&a| a as f32).collect();
    let triad = transfer_to_point(&f, &slow, &Vector3::zeros(), &r).cast::<f32>();
    let out = comp.step(
        &mut state,
        CompensatorSample::new(slow.cast(), triad, &at_rest),
    );
    assert_eq!(out.mode, "dead band");
    let left = (out.force - f.cast::<f32>()).norm();
    let expected = centripetal(&slow, &r).norm() as f32;
    assert!((left - expected).abs() < 1e-4, "{left} against {expected}");
    // a configuration error names its field
    let bad = LeverArmCompensator::new(
        Stream::new(r.cast::<f32>(), 200.0).unwrap(),
        DeadBand { band: -1.0 },
        ArraySolved::new(fixed),
    );
    assert_eq!(bad.unwrap_err().field, "band");
}
