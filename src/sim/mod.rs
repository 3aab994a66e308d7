//! Simulation: trajectories with attitude, sensor error models, a streaming sampler and a
//! seeded parallel Monte Carlo runner (paper section 4; feature `sim`).
//!
//! The pieces, each validated when it is built so that sampling never fails:
//!
//! - [`Scenario`] names the paper's motions: [`Scenario::LowDynamic`] (0.01 °/s² per axis
//!   from rest, 4.2.1), [`Scenario::HighDynamic`] (0.5 °/s², 4.2.2), [`Scenario::Vibration`]
//!   (eq. 5–6 with θ_m = γ_m, 4.2.3) and their sums. Any [`Trajectory`] (an
//!   [`crate::motion::AngularMotion`] with an attitude) can be simulated; the attitude has a
//!   closed form for the paper's ramps and vibration and is integrated otherwise
//!   ([`AttitudeTracker`]).
//! - [`Sampling`]: rate and duration (the paper: 650 s, 40 s for the vibration).
//! - [`SensorModel`]: the accelerometer array with [`AccelErrorModel`] (constant bias
//!   N(0, σ_b) per sensor, white noise, optional scale factor), the gyro with
//!   [`GyroErrorModel`] (constant error Δω, optional random bias, white noise), and
//!   optionally a [`TriadModel`] at an outer lever arm. `from_paper()` constructors give the
//!   paper's values (σ_b = 1e-4 g, Δω = 0.2 °/s per axis, r = 1 m).
//! - [`Simulation`] ties them together; [`Simulation::sampler`] streams [`Sample`]s and
//!   [`Simulation::run`] collects a [`SimRun`] (struct-of-arrays).
//! - [`MonteCarlo`] runs trials in parallel (rayon); trial `i` of base seed `s` draws only
//!   from ChaCha8 streams derived from `(s, i)`, so results are bit-identical whatever the
//!   thread count ([`MonteCarlo`]); [`MeanSquare`] accumulates RMS errors across
//!   trials in a fixed merge order, and [`ExactSum`] sums exactly, in any order, so that
//!   trials split into shards merge to the same bits (`docs/scale-out.md`).
//!
//! The model behind every reading is the measurement model (*) of `docs/model.md` through
//! [`crate::model::readings_into`], with the specific force at the (non-translating)
//! reference point `f_ref = C_n^b [0, 0, g]ᵀ`; see [`SensorModel`] for the error equations.
//!
//! # Example: the paper's high-dynamic case, 8 trials
//!
//! ```
//! use leverarm::array::config1;
//! use leverarm::sim::{
//!     AccelErrorModel, GyroErrorModel, MonteCarlo, Sampling, Scenario, SensorModel,
//!     Simulation, TriadModel,
//! };
//!
//! let layout = config1(0.05)?; // inner lever arm 5 cm (4.2.1)
//! let sensors = SensorModel::new(
//!     &layout,
//!     AccelErrorModel::from_paper(),                  // σ_b = 1e-4 g
//!     GyroErrorModel::from_paper().with_noise_std(1e-3)?, // Δω = 0.2 °/s + 1 mrad/s noise
//! )?
//! .with_triad(TriadModel::from_paper(AccelErrorModel::from_paper())); // r = 1 m
//! let sim = Simulation::from_scenario(&Scenario::HighDynamic, Sampling::new(100.0, 10.0)?, sensors)?;
//!
//! // per trial: the mean of A1 − A2 over the run (streamed, nothing stored)
//! let mc = MonteCarlo::new(2020, 8);
//! let means = mc.map(|trial| {
//!     let (mut sum, mut n) = (0.0, 0.0);
//!     sim.for_each_sample(trial, |s| {
//!         sum += s.array[0] - s.array[1];
//!         n += 1.0;
//!     });
//!     sum / n
//! });
//! assert_eq!(means.len(), 8);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

#[cfg(feature = "design")]
pub mod calibration;
mod error;
mod exact_sum;
mod montecarlo;
mod sampler;
mod sensors;
mod trajectory;

pub use error::SimError;
pub use exact_sum::{ExactSum, ExactSumParseError};
pub use montecarlo::{MeanSquare, MonteCarlo, Trial};
pub use sampler::{Sample, Sampler, Sampling, SimRun, Simulation, Truth};
pub use sensors::{AccelErrorModel, GyroErrorModel, SensorErrors, SensorModel, TriadModel};
pub use trajectory::{
    AttitudeTracker, DEFAULT_MAX_STEP, Scenario, ScenarioMotion, Trajectory, attitude_from_euler,
    gravity_in_body, rotation_angle_between,
};

/// The body axes of the simulator's trajectories, attitudes and gravity
/// ([`gravity_in_body`]'s navigation `[0, 0, g]` is up): the paper's, `x` right, `y` forward,
/// `z` up. Level a simulated run with these axes.
pub const BODY_AXES: crate::kinematics::BodyAxes = crate::kinematics::BodyAxes::RightForwardUp;
