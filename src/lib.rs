//! # leverarm — lever-arm effect compensation for AHRS and INS
//!
//! An accelerometer that is not at the body's reference point `o_b` feels more than the
//! specific force there: at lever arm `r` it reads (Tan et al. 2020, eq. 1–2)
//!
//! ```text
//! f_P = f + ω × (ω × r) + ω̇ × r
//!           └ centripetal  └ tangential
//! ```
//!
//! The centripetal term needs the rate ω, the tangential term the angular acceleration ω̇,
//! which a gyro does not measure and which differentiating the gyro amplifies the noise of
//! (eq. 9–11). This crate gets ω̇ from accelerometers instead, for **any** layout of single-axis
//! accelerometers, predicts the errors analytically, and compensates a triad streaming.
//!
//! ## The measurement model
//!
//! A single-axis accelerometer `i` at position `l_i` with unit sensing axis `u_i` reads
//! (model (*) of `docs/model.md`; the paper's missing eq. 23)
//!
//! ```text
//! A_i = u_iᵀ f + (l_i × u_i)ᵀ ω̇ + u_iᵀ W(ω) l_i + b_i + n_i,     W(ω) = ω ωᵀ − |ω|² I
//! ```
//!
//! Stacked over N sensors this is linear: `A = F f + T ω̇ + C w(ω) + b + n`
//! ([`model::Regressor`], [`model::centripetal_vector`]). Two ways to solve it
//! ([`design::Design`]):
//!
//! * **gyro-free**: `f` and the six centripetal products `w` are nuisance parameters,
//!   projected out; ω̇ is identifiable iff `rank [F C T] = rank [F C] + 3`. Generic layouts need
//!   N ≥ 12; the paper's configuration 1 manages with 6 (eq. 24).
//! * **gyro-aided**: the gyro's ω gives `C w`; `[f; ω̇]` follows by weighted least squares
//!   (needs `rank [F T] = 6`, N ≥ 6; the paper's configuration 2, eq. 26).
//!
//! Design happens once (faer, identifiability, conditioning); the result is a plain matrix,
//! the [`solve::Estimator`] — of any sensor count on the heap ([`solve::DynEstimator`]) or of a
//! count fixed at compile time, heap-free, for firmware ([`solve::FixedEstimator`]) — applied
//! per sample without allocation or failure. [`budget`] propagates accelerometer noise and
//! bias, gyro error and lever arm through it.
//!
//! ## Compensating a triad, sample by sample
//!
//! [`compensate::LeverArmCompensator`] ties a tangential source (ω̇ from the array, from the
//! differenced gyro, or none) and a centripetal strategy (low-pass, mechanical, mechanical +
//! low-pass, or the paper's frequency-threshold switch) to a [`stream::Stream`] that owns the
//! triad's lever arm, the sample rate and the bounds of an admissible sample; it turns the
//! triad's reading into the specific force at the reference point and levels on it.
//! Everything that runs per sample implements one protocol, [`process::Process`] (`init`,
//! `step`, `skip`; bring it into scope with `use leverarm::prelude::*`), and a bad sample is
//! handled in one place (see [`process`]).
//!
//! ## Design time, run time, and `no_std`
//!
//! | feature | adds | default |
//! |---|---|---|
//! | — | the `#![no_std]` run-time core: kinematics, the forward model, [`solve::FixedEstimator`], closed forms, filters, every strategy, the sources, the compensator (no allocator; `libm`) | |
//! | `std` | [`array::Layout`] and presets, [`solve::DynEstimator`], [`model::Regressor`] | yes |
//! | `design` | design time, faer: [`design`], [`budget`], [`placement`], [`rectification`] | yes |
//! | `serde` | serialisation (the fixed-size estimator also in `no_std` formats such as postcard) | no |
//! | `sim` | trajectories, sensor error models, a seeded parallel Monte Carlo | no |
//!
//! A firmware depends on `leverarm = { version = "0.2", default-features = false }`, loads the
//! estimator a desktop design wrote as a firmware image (`solve::FixedEstimator::from_image`:
//! a versioned header, the gains, a CRC-32), and runs the compensator in `f32` (`examples/firmware_loop.rs`; the README shows the `thumbv7em-none-eabihf` build).
//! The f32 run time stays within a stated rounding bound of the f64 one
//! (`tests/f32_accuracy.rs`).
//!
//! ## A preset: the paper's configuration 1
//!
//! ```
//! use leverarm::array::config1;
//! use leverarm::budget;
//! use leverarm::design::{AccelNoise, Design};
//! use leverarm::solve::Config1ClosedForm;
//! use leverarm::nalgebra::Vector3;
//!
//! let l = 0.05; // inner lever arm, m
//! let layout = config1(l)?;
//! let design = Design::gyro_free(&layout, &AccelNoise::Uniform(1e-3))?;
//!
//! // truth: gravity at the reference point, spinning and accelerating
//! let (f, w, wd) = (Vector3::new(0.0, 0.0, 9.8), Vector3::new(0.5, -1.0, 2.0), Vector3::new(3.0, 0.0, -1.0));
//! let readings = leverarm::model::readings(&layout, &f, &w, &wd);
//!
//! let est = design.estimator().angular_acceleration(&readings, &Vector3::zeros());
//! assert!((est - wd).norm() < 1e-9);
//! // the closed form of eq. 24 agrees
//! let closed = Config1ClosedForm::<f64>::new(l)?.angular_acceleration(&readings.clone().try_into().unwrap());
//! assert!((closed - wd).norm() < 1e-9);
//! // eq. 25: each axis has std σ/(√2 l)
//! let std = budget::wdot_covariance(&design)[(0, 0)].sqrt();
//! assert!((std - 1e-3 / (2f64.sqrt() * l)).abs() < 1e-12);
//! # Ok::<(), leverarm::Error>(())
//! ```
//!
//! ## A custom layout
//!
//! ```
//! use leverarm::array::{Accelerometer, Layout};
//! use leverarm::design::{AccelNoise, Design, DesignOptions};
//! use leverarm::solve::Mode;
//! use leverarm::nalgebra::Vector3;
//!
//! // eight z-axis sensors on a ring cannot see ω̇z, whatever the gyro says
//! let sensors = (0..8)
//!     .map(|k| {
//!         let a = k as f64 * std::f64::consts::FRAC_PI_4;
//!         Accelerometer::new(Vector3::new(0.1 * a.cos(), 0.1 * a.sin(), 0.0), Vector3::z())
//!     })
//!     .collect::<Result<Vec<_>, _>>()?;
//! let ring = Layout::new(sensors)?;
//! let obs = Design::analyse(&ring, &AccelNoise::Uniform(1e-3), Mode::GyroAided, &DesignOptions::default())?;
//! assert!(!obs.is_identifiable());
//! assert_eq!(obs.observable_rank, 2); // ω̇x and ω̇y only
//! assert!(obs.unobservable_directions[0].z.abs() > 0.999_999);
//! # Ok::<(), leverarm::Error>(())
//! ```
//!
//! ## Modules
//!
//! The source is in one folder per layer (`ARCHITECTURE.md`): what every layer shares
//! (`src/physics/`), the run time that runs in firmware (`src/run_time/`, `no_std`), design time
//! (`src/design_time/`, feature `design`) and simulation (`src/sim/`, feature `sim`). Each
//! module below is public at one path, `leverarm::<module>`.
//!
//! | layer | module | what | paper |
//! |---|---|---|---|
//! | shared | [`kinematics`] | lever-arm terms, specific-force transfer, levelling in a named body-axes convention | eq. 1–4 |
//! | shared | [`array`](mod@array) | accelerometers, validated layouts, [`array::AccelArray`], presets | §3.2 |
//! | shared | [`model`] | the regressors F, T, C and the forward model | (*) / eq. 23 |
//! | shared | [`motion`] | exact angular motions: ramps, the eq. 5–6 vibration | eq. 5–8 |
//! | shared | [`error`] | [`error::ParameterError`], [`error::ShapeError`], [`error::LayoutError`], and with `design` [`error::SolveError`]; every module's error converts into [`Error`] | — |
//! | run time | [`process`] | the run-time protocol [`process::Process`]; [`process::Guarded`] | — |
//! | run time | [`stream`] | the [`stream::Stream`]: lever arm, sample rate, sample bounds | — |
//! | run time | [`filter`] | Butterworth low-pass filters for scalars and vectors | §2.1 |
//! | run time | [`solve`] | [`solve::AngularAccelSolver`]; the [`solve::Estimator`] of any [`solve::Count`]; closed forms; the fused [`solve::FusedEstimator`] (`docs/fused.md`) | eq. 24, 26 |
//! | run time | [`centripetal`] | [`centripetal::CentripetalStrategy`]: low-pass, mechanical, the frequency-threshold switch and its closed-form Ω\* | eq. 8, §2–3 |
//! | run time | [`tangential`] | [`tangential::TangentialSource`]: none, the differentiated gyro, any [`solve::AngularAccelSolver`] on the array, the fused estimate | eq. 9, §3.2 |
//! | run time | [`compensate`] | the streaming [`compensate::LeverArmCompensator`] | §3 |
//! | design time | [`design`] | estimator design: identifiability, conditioning, the gains ([`design::Design`], [`design::FusedDesign`]) | eq. 24–26 |
//! | design time | [`budget`] | error propagation and budgets, Cramér–Rao bounds (also of the fused estimate) | eq. 11, 25, 27 |
//! | design time | [`placement`] | sensor placement: where the sensors go and which way they point, against the information bound | — |
//! | design time | [`rectification`] | the DC residual of each strategy and the threshold Ω\* between them, analysed and simulated | eq. 8, §3.1 |
//! | simulation | [`sim`] | trajectories, sensor error models, seeded parallel Monte Carlo | §4 |
//! | — | [`prelude`] | the traits of the run time (and [`motion::AngularMotion`]), to bring into scope | — |
//! | — | [`nalgebra`] | the crate's nalgebra (0.35), the types of every signature | — |
//!
//! Vectors are in the body frame (one right-handed frame fixed to the body, origin at the
//! reference point; `ARCHITECTURE.md`, "Frames"); where a convention for the axes matters
//! (levelling against gravity) a [`kinematics::BodyAxes`] names it.
//!
//! Units are SI throughout: m, s, m/s², rad/s, rad/s². Degrees and g appear only in
//! constructors whose names say so. `docs/` in the repository holds the model and its notation
//! (`docs/model.md`), the derivations and the list of discrepancies with the paper.
#![cfg_attr(not(feature = "std"), no_std)]
#![forbid(unsafe_code)]

// The layers, one folder each (ARCHITECTURE.md); their modules are public here, once.
#[cfg(feature = "design")]
mod design_time;
mod physics;
mod run_time;
#[cfg(feature = "sim")]
pub mod sim;

#[cfg(feature = "design")]
pub use design_time::{budget, calibration, design, placement, rectification};
pub use physics::{array, kinematics, model, motion};
pub use run_time::{
    centripetal, compensate, correction, filter, process, solve, stream, tangential,
};

pub mod error;
mod math;
mod numeric;
mod umbrella;

pub use umbrella::Error;

/// The linear algebra of every signature: the crate's own nalgebra (0.35), so that a user
/// needs no nalgebra dependency of a matching version (`use leverarm::nalgebra::Vector3;`).
pub use nalgebra;

/// The traits a user of the run time needs in scope: `use leverarm::prelude::*;`.
pub mod prelude {
    pub use crate::array::AccelArray;
    pub use crate::centripetal::{BuildCentripetal, CentripetalStrategy};
    pub use crate::motion::AngularMotion;
    pub use crate::process::Process;
    pub use crate::solve::AngularAccelSolver;
    pub use crate::tangential::{BuildTangential, TangentialSource};
}

/// The README's examples, compiled and run as doctests.
#[cfg(all(doctest, feature = "design"))]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
