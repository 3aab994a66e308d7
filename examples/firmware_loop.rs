//! The design-time / run-time split, end to end: design an estimator on the desktop (faer,
//! f64), ship it as a few hundred bytes, and run the compensator per sample in f32 with
//! nothing but the `no_std` run-time core on the device side.
//!
//! Run with `cargo run --example firmware_loop --features sim`.
//!
//! In a real firmware the `device` module is its own crate, depending on
//! `leverarm = { version = "0.2", default-features = false }`, and built for the target, e.g.
//! `cargo build --release --target thumbv7em-none-eabihf`; the image bytes
//! (`FixedEstimator::to_image` on the desktop: a header, the gains, a CRC-32) are embedded
//! with `include_bytes!` or written to flash. Everything in `device` compiles there: it uses
//! no heap and no `std`.

use leverarm::array::config1;
use leverarm::design::{AccelNoise, Design};
use leverarm::nalgebra::Vector3;
use leverarm::sim::{
    AccelErrorModel, GyroErrorModel, Sampling, Scenario, SensorModel, Simulation, TriadModel, Trial,
};
use leverarm::solve::FixedEstimator;

/// What runs on the microcontroller: `no_std`, f32, allocation-free.
mod device {
    use leverarm::centripetal::{CentripetalMode, FrequencyThreshold, FrequencyThresholdConfig};
    use leverarm::compensate::{
        CompensatorOutput, CompensatorSample, LeverArmCompensator, StateOf,
    };
    use leverarm::filter::LowPassSpec;
    use leverarm::prelude::*;
    use leverarm::solve::FixedEstimator;
    use leverarm::stream::Stream;
    use leverarm::tangential::ArraySolved;
    use leverarm::{Error, nalgebra::Vector3};

    /// The compensator type, named once (a firmware keeps it in a static or a task struct).
    pub type Compensator =
        LeverArmCompensator<f32, FrequencyThreshold<f32>, ArraySolved<FixedEstimator<f32, 6>>>;

    /// Everything the firmware keeps: configuration and state, both plain values.
    pub struct Firmware {
        compensator: Compensator,
        state: StateOf<f32, FrequencyThreshold<f32>, ArraySolved<FixedEstimator<f32, 6>>>,
        started: bool,
    }

    impl Firmware {
        /// Boot: load the estimator from its image and build the compensator for the triad at
        /// `lever_arm` (m) sampled at `rate` (Hz).
        /// Every check is here, and every error is a `leverarm::Error` naming what is wrong
        /// (a corrupted image, a wrong sensor count, a rate out of range).
        pub fn boot(image: &[u8], lever_arm: Vector3<f32>, rate: f64) -> Result<Self, Error> {
            let estimator = FixedEstimator::<f32, 6>::from_image(image)?;
            let stream = Stream::new(lever_arm, rate)?;
            let low_pass = LowPassSpec::new(2, 0.5)?;
            let compensator = LeverArmCompensator::new(
                stream,
                FrequencyThresholdConfig::from_degrees(low_pass, 0.2),
                ArraySolved::new(estimator),
            )?;
            let state = compensator.init();
            Ok(Self {
                compensator,
                state,
                started: false,
            })
        }

        /// One sample from the sensors: infallible, allocation-free.
        pub fn on_sample(
            &mut self,
            gyro: Vector3<f32>,
            triad: Vector3<f32>,
            array: &[f32; 6],
        ) -> CompensatorOutput<f32, CentripetalMode> {
            let sample = CompensatorSample::new(gyro, triad, array);
            if self.started {
                self.compensator.step(&mut self.state, sample)
            } else {
                self.started = true;
                self.compensator.settle_and_step(&mut self.state, sample)
            }
        }
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // ---- desktop: design, check, serialise -------------------------------------------------
    let layout = config1(0.05)?;
    let design = Design::gyro_free(&layout, &AccelNoise::uniform_from_g(1e-4))?;
    println!(
        "designed {} (κ = {:.2}), ω̇ std {:.4} rad/s² per axis",
        design.mode(),
        design.observability().condition_number,
        design.wdot_covariance()[(0, 0)].sqrt()
    );
    let fixed: FixedEstimator<f32, 6> = design.estimator().cast::<f32>().to_fixed()?;
    let image = fixed.to_image();
    println!(
        "estimator image: {} bytes (header, gains, CRC-32)",
        image.len()
    );

    // ---- device: boot from the image, run per sample -----------------------------------------
    let r = Vector3::new(1.0, 0.0, 0.0);
    let mut fw = device::Firmware::boot(&image, r.cast(), 100.0)?;
    // a corrupted image does not boot, and says why
    let mut corrupted = image.clone();
    corrupted[40] ^= 0x10;
    match device::Firmware::boot(&corrupted, r.cast(), 100.0) {
        Err(e) => println!("a corrupted image is refused: {e}"),
        Ok(_) => return Err("a corrupted image booted".into()),
    }

    // the sensors: the paper's vibration (10°, 2 Hz) with its sensor errors, simulated
    let sensors = SensorModel::new(
        &layout,
        AccelErrorModel::from_paper(),
        GyroErrorModel::from_paper().with_noise_std(1e-3)?,
    )?
    .with_triad(TriadModel::new(r, AccelErrorModel::from_paper())?);
    let sim = Simulation::from_scenario(
        &Scenario::paper_vibration(2.0),
        Sampling::new(100.0, 20.0)?,
        sensors,
    )?;
    // the mean output and truth over the last 10 s: what levelling with a low-pass filter
    // can see is the DC, and its error is what the strategies are about (eq. 8)
    let (mut out_sum, mut truth_sum, mut n) = (Vector3::zeros(), Vector3::zeros(), 0.0);
    let mut last = None;
    sim.for_each_sample(Trial::new(7, 0), |s| {
        let array: [f32; 6] = std::array::from_fn(|i| s.array[i] as f32);
        let triad = s.triad.expect("the model has a triad");
        let out = fw.on_sample(s.gyro.cast(), triad.cast(), &array);
        if s.t > 10.0 {
            out_sum += out.force.cast::<f64>();
            truth_sum += s.truth.specific_force;
            n += 1.0;
        }
        last = Some(out);
    });
    let out = last.expect("samples");
    let level = out.level(leverarm::kinematics::BodyAxes::RightForwardUp);
    let dc_error = (out_sum - truth_sum) / n;
    println!(
        "after 20 s of 10° / 2 Hz vibration, r = 1 m: mode {}, f = [{:.4}, {:.4}, {:.4}] m/s², \
         roll {:.3}°, pitch {:.3}°; DC error over the last 10 s {:.2e} m/s² (the lever-arm \
         effect there: {:.2} m/s² of centripetal DC alone)",
        out.mode,
        out.force.x,
        out.force.y,
        out.force.z,
        level.roll.to_degrees(),
        level.pitch.to_degrees(),
        dc_error.norm(),
        leverarm::rectification::low_pass_dc_residual(
            &leverarm::motion::AngularVibration::from_degrees_hz(10.0, 10.0, 2.0).rate_moments(),
            &r
        )
        .norm()
    );
    Ok(())
}
