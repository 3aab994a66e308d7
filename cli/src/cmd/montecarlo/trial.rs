//! One Monte Carlo trial of `leverarm montecarlo`: the estimator applied to one sample of
//! seeded sensor errors, and its error against the truth.
//!
//! The truth is the body at rest in attitude but turning: ω = `--omega`, ω̇ = 0 and
//! f = (0, 0, −g) at the reference point; the noise-free readings come from the forward model
//! (`docs/model.md`, model (*)). A trial adds white noise N(0, σᵢ²) to each reading (σᵢ the
//! design's noise std of sensor i: its own `noise_std`, else `--accel-noise`) and reads the
//! gyro as ω + `--gyro-error`, plus N(0, σ_g²) per axis with `--mode fused` (σ_g =
//! `--gyro-noise`), clipped to `--gyro-range`. Its draws come from the trial's own stream
//! ([`leverarm::sim::Trial::user_rng`]): the array's N standard normals first, then the
//! gyro's three, so a trial depends only on (seed, index).

use leverarm::array::Layout;
use leverarm::kinematics::STANDARD_GRAVITY;
use leverarm::model::readings;
use leverarm::prelude::Process;
use leverarm::sim::Trial;
use leverarm::solve::{DynEstimator, DynFusedEstimator, FusedInput, FusedState};
use nalgebra::Vector3;
use rand::Rng;
use rand_distr::StandardNormal;

/// The estimator under test (each on the heap: they differ in size by hundreds of bytes).
#[derive(Debug)]
pub enum Estimator {
    /// The linear estimator of `--mode gyro-free` or `gyro-aided`.
    Linear(Box<DynEstimator<f64>>),
    /// The fused estimator, with one gyro triad or none (`--without-gyro`).
    Fused {
        /// The estimator.
        estimator: Box<DynFusedEstimator<f64>>,
        /// The gyro's white-noise std per axis, rad/s (0 without a gyro).
        gyro_noise: f64,
        /// The gyro's range per channel, rad/s (`None`: never saturates).
        gyro_range: Option<f64>,
    },
}

/// The errors of one trial: ω̇, then f, then ω (as many as the mode estimates).
pub type Errors = [f64; 9];

/// A trial's model: the estimator, the truth and the noise.
#[derive(Debug)]
pub struct TrialModel {
    estimator: Estimator,
    /// Noise-free readings of the truth.
    clean: Vec<f64>,
    /// Noise std of each reading, m/s².
    noise_std: Vec<f64>,
    /// The gyro's noise-free reading, ω + Δω, rad/s.
    gyro: Vector3<f64>,
    omega: Vector3<f64>,
    force: Vector3<f64>,
}

impl TrialModel {
    /// The model of `layout` for `estimator` at the rate `omega` with the gyro error
    /// `gyro_error`; `noise_std` per sensor, in layout order.
    pub fn new(
        layout: &Layout,
        estimator: Estimator,
        noise_std: Vec<f64>,
        omega: Vector3<f64>,
        gyro_error: Vector3<f64>,
    ) -> Self {
        let force = Vector3::new(0.0, 0.0, -STANDARD_GRAVITY);
        let clean = readings(layout, &force, &omega, &Vector3::zeros());
        Self {
            estimator,
            clean,
            noise_std,
            gyro: omega + gyro_error,
            omega,
            force,
        }
    }

    /// How many errors a trial has: 3 (ω̇) gyro-free, 6 (ω̇, f) gyro-aided, 9 (ω̇, f, ω) fused.
    pub fn dimension(&self) -> usize {
        match &self.estimator {
            Estimator::Linear(e) if e.mode() == leverarm::solve::Mode::GyroFree => 3,
            Estimator::Linear(_) => 6,
            Estimator::Fused { .. } => 9,
        }
    }

    /// The errors of the noise-free sample: the estimator's own bias at this truth (for the
    /// linear estimators exactly the mean error, e.g. the budget's
    /// `gyro_induced_wdot_error`), and whether the fused iteration converged.
    pub fn noise_free(&self) -> (Errors, bool) {
        let mut a = self.clean.clone();
        self.errors(&mut a, self.gyro)
    }

    /// The errors of `trial` and whether the fused iteration converged (always `true` for
    /// the linear estimators). `buffer` holds the readings (one slot per sensor).
    pub fn trial(&self, trial: Trial, buffer: &mut [f64]) -> (Errors, bool) {
        let mut rng = trial.user_rng();
        for ((a, clean), s) in buffer.iter_mut().zip(&self.clean).zip(&self.noise_std) {
            let z: f64 = rng.sample(StandardNormal);
            *a = clean + s * z;
        }
        let mut gyro = self.gyro;
        if let Estimator::Fused { gyro_noise, .. } = &self.estimator {
            for g in gyro.iter_mut() {
                let z: f64 = rng.sample(StandardNormal);
                *g += gyro_noise * z;
            }
        }
        self.errors(buffer, gyro)
    }

    fn errors(&self, readings: &mut [f64], mut gyro: Vector3<f64>) -> (Errors, bool) {
        let mut e = [0.0; 9];
        let mut put = |k: usize, v: &Vector3<f64>, truth: &Vector3<f64>| {
            for i in 0..3 {
                e[3 * k + i] = v[i] - truth[i];
            }
        };
        let converged = match &self.estimator {
            Estimator::Linear(est) => {
                let out = est.estimate(readings, &gyro);
                put(0, &out.angular_acceleration, &Vector3::zeros());
                if let Some(f) = out.force {
                    put(1, &f, &self.force);
                }
                true
            }
            Estimator::Fused {
                estimator,
                gyro_range,
                ..
            } => {
                if let Some(r) = gyro_range {
                    gyro.iter_mut().for_each(|g| *g = g.clamp(-r, *r));
                }
                let rate = [gyro];
                let gyro_readings: &[Vector3<f64>] =
                    if estimator.gyros() == 0 { &[] } else { &rate };
                // without a gyro the array sees ω up to sign: a tracking estimator keeps it
                // from the previous sample, here the truth
                let mut state = if gyro_readings.is_empty() {
                    FusedState::with_previous(self.omega)
                } else {
                    FusedState::default()
                };
                let out = estimator.step(
                    &mut state,
                    FusedInput {
                        readings,
                        gyro: gyro_readings,
                    },
                );
                put(0, &out.angular_acceleration, &Vector3::zeros());
                put(1, &out.force, &self.force);
                put(2, &out.omega, &self.omega);
                out.report.is_ok()
            }
        };
        (e, converged)
    }
}
