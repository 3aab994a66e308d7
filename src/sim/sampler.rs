//! Sampling a trajectory through the sensor models: a streaming [`Sampler`] and the
//! struct-of-arrays [`SimRun`] of a whole run.

use crate::array::AccelArray;
use crate::kinematics::{STANDARD_GRAVITY, transfer_to_point};
use crate::model::readings_into;
use crate::sim::SimError;
use crate::sim::error::{check_non_negative, check_positive};
use crate::sim::montecarlo::{Substream, Trial};
use crate::sim::sensors::{SensorErrors, SensorModel, normal, normal3};
use crate::sim::trajectory::{
    AttitudeTracker, DEFAULT_MAX_STEP, Scenario, ScenarioMotion, Trajectory, gravity_in_body,
};
use nalgebra::{UnitQuaternion, Vector3};
use rand_chacha::ChaCha8Rng;

/// Sample rate and duration: samples `k = 0 … K` at `t_k = k / rate_hz`, where
/// `K = ⌊duration_s · rate_hz⌋` (so `t = duration_s` itself is sampled when it falls on the
/// grid, e.g. the paper's "at 650 s").
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sampling {
    rate_hz: f64,
    duration_s: f64,
    samples: usize,
}

impl Sampling {
    /// The most samples one run may have (2³²: 50 days at 1 kHz).
    pub const MAX_SAMPLES: u64 = 1 << 32;

    /// Sampling at `rate_hz` (Hz) for `duration_s` (s).
    ///
    /// # Errors
    /// [`SimError::Parameter`] naming `rate_hz` or `duration_s` when not finite and
    /// positive; [`SimError::TooManySamples`] beyond [`Sampling::MAX_SAMPLES`].
    pub fn new(rate_hz: f64, duration_s: f64) -> Result<Self, SimError> {
        check_positive("rate_hz", rate_hz)?;
        check_positive("duration_s", duration_s)?;
        let x = duration_s * rate_hz;
        // a relative 1e-12 absorbs the rounding of e.g. 0.29 × 100 = 28.999…
        let last = (x * (1.0 + 1e-12)).floor();
        if last.is_nan() || last >= Self::MAX_SAMPLES as f64 {
            return Err(SimError::TooManySamples {
                requested: last + 1.0,
                limit: Self::MAX_SAMPLES,
            });
        }
        let samples = usize::try_from(last as u64 + 1).map_err(|_| SimError::TooManySamples {
            requested: last + 1.0,
            limit: Self::MAX_SAMPLES,
        })?;
        Ok(Self {
            rate_hz,
            duration_s,
            samples,
        })
    }

    /// Sample rate, Hz.
    pub fn rate_hz(&self) -> f64 {
        self.rate_hz
    }

    /// Sample interval `1 / rate_hz`, s.
    pub fn dt(&self) -> f64 {
        1.0 / self.rate_hz
    }

    /// Duration asked for, s.
    pub fn duration_s(&self) -> f64 {
        self.duration_s
    }

    /// Number of samples `K + 1`.
    pub fn samples(&self) -> usize {
        self.samples
    }

    /// Time of sample `k`, `k / rate_hz` (s).
    pub fn time(&self, k: usize) -> f64 {
        k as f64 / self.rate_hz
    }
}

/// The true state of the body at one sample (reference point `o_b`, body frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Truth {
    /// Body rate ω, rad/s. Body frame.
    pub rate: Vector3<f64>,
    /// Angular acceleration ω̇, rad/s². Body frame.
    pub angular_acceleration: Vector3<f64>,
    /// Specific force at the reference point, `f_ref = C_n^b [0, 0, g]ᵀ`, m/s². Body frame.
    pub specific_force: Vector3<f64>,
    /// Attitude `C_b^n` (body to east-north-up).
    /// From the body frame to the navigation frame (east-north-up; body axes [`crate::sim::BODY_AXES`]).
    pub attitude: UnitQuaternion<f64>,
}

/// One sample of a simulated run: what the sensors read, and the truth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample<'a> {
    /// Sample index `k`.
    pub index: usize,
    /// Time `t_k`, s.
    pub t: f64,
    /// Gyro reading (with its errors), rad/s. Body frame.
    pub gyro: Vector3<f64>,
    /// Array readings `A_1 … A_N` (with their errors), m/s², in layout order.
    pub array: &'a [f64],
    /// Triad reading at the outer lever arm (with its errors), m/s², if there is a triad.
    /// Body frame.
    pub triad: Option<Vector3<f64>>,
    /// The truth at the reference point.
    pub truth: Truth,
}

/// A simulation: a trajectory sampled at a rate through a sensor model. Validated at
/// construction; sampling it never fails.
///
/// ```
/// use leverarm::array::config1;
/// use leverarm::sim::{Sampling, Scenario, SensorModel, Simulation, Trial};
///
/// let sensors = SensorModel::from_paper(&config1(0.05)?)?;
/// let sim = Simulation::from_scenario(&Scenario::HighDynamic, Sampling::new(100.0, 2.0)?, sensors)?;
/// // the whole run in memory ...
/// let run = sim.run(Trial::new(42, 0))?;
/// assert_eq!(run.len(), 201);
/// // ... or streamed sample by sample, with the same numbers
/// let mut sampler = sim.sampler(Trial::new(42, 0));
/// while let Some(s) = sampler.next_sample() {
///     assert_eq!(s.array, run.array_row(s.index));
/// }
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone)]
pub struct Simulation<M = ScenarioMotion> {
    motion: M,
    sampling: Sampling,
    sensors: SensorModel,
    gravity: f64,
    max_step: f64,
}

impl Simulation<ScenarioMotion> {
    /// The simulation of a named [`Scenario`].
    ///
    /// # Errors
    /// The scenario's own errors ([`Scenario::motion`]).
    pub fn from_scenario(
        scenario: &Scenario,
        sampling: Sampling,
        sensors: SensorModel,
    ) -> Result<Self, SimError> {
        Ok(Self::new(scenario.motion()?, sampling, sensors))
    }
}

impl<M: Trajectory> Simulation<M> {
    /// The simulation of any trajectory `motion`, with g = [`STANDARD_GRAVITY`] and the
    /// attitude integration step [`DEFAULT_MAX_STEP`].
    pub fn new(motion: M, sampling: Sampling, sensors: SensorModel) -> Self {
        Self {
            motion,
            sampling,
            sensors,
            gravity: STANDARD_GRAVITY,
            max_step: DEFAULT_MAX_STEP,
        }
    }

    /// The same simulation under gravity `g` (m/s²; the paper's eq. 3 uses 9.8).
    ///
    /// # Errors
    /// [`SimError::Parameter`] naming `gravity` when negative or not finite.
    pub fn with_gravity(mut self, g: f64) -> Result<Self, SimError> {
        self.gravity = check_non_negative("gravity", g)?;
        Ok(self)
    }

    /// The same simulation with attitude integration steps of at most `max_step` (s); see
    /// [`AttitudeTracker`] (unused when the attitude has a closed form).
    ///
    /// # Errors
    /// [`SimError::Parameter`] naming `max_step` when not finite and positive.
    pub fn with_max_step(mut self, max_step: f64) -> Result<Self, SimError> {
        self.max_step = check_positive("max_step", max_step)?;
        Ok(self)
    }

    /// The trajectory.
    pub fn motion(&self) -> &M {
        &self.motion
    }

    /// The sampling.
    pub fn sampling(&self) -> &Sampling {
        &self.sampling
    }

    /// The sensors.
    pub fn sensors(&self) -> &SensorModel {
        &self.sensors
    }

    /// Gravity g, m/s².
    pub fn gravity(&self) -> f64 {
        self.gravity
    }

    /// A streaming sampler of `trial`: one [`Sample`] at a time, nothing held but the current
    /// sample (a 650 s × 1 kHz run needs no memory to speak of).
    pub fn sampler(&self, trial: Trial) -> Sampler<'_, M> {
        // max_step was validated by `with_max_step` (or is the default)
        let tracker = AttitudeTracker::with_valid_step(&self.motion, self.max_step);
        let n = self.sensors.array().len();
        let has_triad = self.sensors.triad().is_some();
        Sampler {
            sim: self,
            tracker,
            errors: self.sensors.draw_errors(&trial),
            gyro_rng: trial.rng(Substream::GyroNoise),
            array_rng: trial.rng(Substream::ArrayNoise),
            triad_rng: trial.rng(Substream::TriadNoise),
            gyro_noise: self.sensors.gyro().noise_std() > 0.0,
            array_noise: self.sensors.array_noise_std().iter().any(|&s| s > 0.0),
            triad_noise: has_triad
                && self
                    .sensors
                    .triad()
                    .is_some_and(|t| t.errors().noise_std() > 0.0),
            next: 0,
            readings: vec![0.0; n],
        }
    }

    /// Call `f` on every sample of `trial`, in order (streaming, like
    /// [`Simulation::sampler`]).
    pub fn for_each_sample<F: FnMut(&Sample<'_>)>(&self, trial: Trial, mut f: F) {
        let mut sampler = self.sampler(trial);
        while let Some(s) = sampler.next_sample() {
            f(&s);
        }
    }

    /// The whole run of `trial` in memory, as struct-of-arrays. About
    /// `(176 + 8 N) × samples` bytes (N array sensors; 24 fewer per sample without a triad).
    ///
    /// # Errors
    /// [`SimError::Allocation`] when the record does not fit in memory.
    pub fn run(&self, trial: Trial) -> Result<SimRun, SimError> {
        let k = self.sampling.samples();
        let n = self.sensors.array().len();
        let alloc = SimError::Allocation { samples: k };
        let mut run = SimRun {
            sampling: self.sampling,
            sensors: n,
            errors: SensorErrors {
                array_bias: Vec::new(),
                array_scale_factor: Vec::new(),
                gyro_constant_error: Vector3::zeros(),
                triad_bias: Vector3::zeros(),
                triad_scale_factor: Vector3::zeros(),
            },
            t: Vec::new(),
            gyro: Vec::new(),
            array: Vec::new(),
            triad: Vec::new(),
            true_rate: Vec::new(),
            true_angular_acceleration: Vec::new(),
            true_specific_force: Vec::new(),
            true_attitude: Vec::new(),
        };
        let vec3 = |v: &mut Vec<Vector3<f64>>| v.try_reserve_exact(k).map_err(|_| alloc.clone());
        run.t.try_reserve_exact(k).map_err(|_| alloc.clone())?;
        vec3(&mut run.gyro)?;
        vec3(&mut run.true_rate)?;
        vec3(&mut run.true_angular_acceleration)?;
        vec3(&mut run.true_specific_force)?;
        if self.sensors.triad().is_some() {
            vec3(&mut run.triad)?;
        }
        run.true_attitude
            .try_reserve_exact(k)
            .map_err(|_| alloc.clone())?;
        let flat = k.checked_mul(n).ok_or_else(|| alloc.clone())?;
        run.array.try_reserve_exact(flat).map_err(|_| alloc)?;

        let mut sampler = self.sampler(trial);
        run.errors = sampler.errors().clone();
        while let Some(s) = sampler.next_sample() {
            run.t.push(s.t);
            run.gyro.push(s.gyro);
            run.array.extend_from_slice(s.array);
            if let Some(f) = s.triad {
                run.triad.push(f);
            }
            run.true_rate.push(s.truth.rate);
            run.true_angular_acceleration
                .push(s.truth.angular_acceleration);
            run.true_specific_force.push(s.truth.specific_force);
            run.true_attitude.push(s.truth.attitude);
        }
        Ok(run)
    }
}

/// The streaming sampler of one trial ([`Simulation::sampler`]): call
/// [`Sampler::next_sample`] until it returns `None`. Its buffers are allocated once, at
/// construction.
#[derive(Debug, Clone)]
pub struct Sampler<'a, M> {
    sim: &'a Simulation<M>,
    tracker: AttitudeTracker<'a, M>,
    errors: SensorErrors,
    gyro_rng: ChaCha8Rng,
    array_rng: ChaCha8Rng,
    triad_rng: ChaCha8Rng,
    gyro_noise: bool,
    array_noise: bool,
    triad_noise: bool,
    next: usize,
    readings: Vec<f64>,
}

impl<M: Trajectory> Sampler<'_, M> {
    /// The constant errors drawn for this trial.
    pub fn errors(&self) -> &SensorErrors {
        &self.errors
    }

    /// Samples not yet produced.
    pub fn remaining(&self) -> usize {
        self.sim.sampling.samples() - self.next
    }

    /// The next sample, or `None` after the last one. Allocation-free.
    pub fn next_sample(&mut self) -> Option<Sample<'_>> {
        let sim = self.sim;
        if self.next >= sim.sampling.samples() {
            return None;
        }
        let k = self.next;
        self.next += 1;
        let t = sim.sampling.time(k);
        let attitude = self.tracker.attitude_at(t);
        let rate = sim.motion.rate(t);
        let angular_acceleration = sim.motion.angular_acceleration(t);
        let specific_force = gravity_in_body(&attitude, sim.gravity);

        let mut gyro = rate + self.errors.gyro_constant_error;
        if self.gyro_noise {
            gyro += normal3(&mut self.gyro_rng) * sim.sensors.gyro().noise_std();
        }

        readings_into(
            sim.sensors.array(),
            &specific_force,
            &rate,
            &angular_acceleration,
            &mut self.readings,
        );
        for (i, a) in self.readings.iter_mut().enumerate() {
            *a = (1.0 + self.errors.array_scale_factor[i]) * *a + self.errors.array_bias[i];
        }
        if self.array_noise {
            for (a, &s) in self.readings.iter_mut().zip(sim.sensors.array_noise_std()) {
                *a += normal(&mut self.array_rng) * s;
            }
        }

        let triad = sim.sensors.triad().map(|tm| {
            let f = transfer_to_point(
                &specific_force,
                &rate,
                &angular_acceleration,
                &tm.lever_arm(),
            );
            let mut f = f.component_mul(&self.errors.triad_scale_factor.add_scalar(1.0))
                + self.errors.triad_bias;
            if self.triad_noise {
                f += normal3(&mut self.triad_rng) * tm.errors().noise_std();
            }
            f
        });

        Some(Sample {
            index: k,
            t,
            gyro,
            array: &self.readings,
            triad,
            truth: Truth {
                rate,
                angular_acceleration,
                specific_force,
                attitude,
            },
        })
    }
}

/// A whole simulated run as struct-of-arrays ([`Simulation::run`]): one entry per sample
/// in every column, the array readings flat and row-major (`N` per sample).
///
/// The columns are those of `leverarm simulate`: `t`, the gyro `wx,wy,wz`, `a1…aN`, the
/// triad `fx,fy,fz`, and the truth at the reference point (rate, angular acceleration,
/// specific force, and the attitude).
#[derive(Debug, Clone, PartialEq)]
pub struct SimRun {
    sampling: Sampling,
    sensors: usize,
    errors: SensorErrors,
    t: Vec<f64>,
    gyro: Vec<Vector3<f64>>,
    array: Vec<f64>,
    triad: Vec<Vector3<f64>>,
    true_rate: Vec<Vector3<f64>>,
    true_angular_acceleration: Vec<Vector3<f64>>,
    true_specific_force: Vec<Vector3<f64>>,
    true_attitude: Vec<UnitQuaternion<f64>>,
}

impl SimRun {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// `true` for a run without samples (never from [`Simulation::run`]).
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// The sampling of the run.
    pub fn sampling(&self) -> &Sampling {
        &self.sampling
    }

    /// Number of array sensors N.
    pub fn sensors(&self) -> usize {
        self.sensors
    }

    /// The constant errors drawn for the run.
    pub fn errors(&self) -> &SensorErrors {
        &self.errors
    }

    /// Sample times, s.
    pub fn t(&self) -> &[f64] {
        &self.t
    }

    /// Gyro readings (with errors), rad/s. Body frame.
    pub fn gyro(&self) -> &[Vector3<f64>] {
        &self.gyro
    }

    /// All array readings (with errors), m/s², row-major: sample `k`, sensor `i` at
    /// `k · N + i`.
    pub fn array(&self) -> &[f64] {
        &self.array
    }

    /// The array readings of sample `k`.
    ///
    /// # Panics
    /// When `k ≥ len()`.
    pub fn array_row(&self, k: usize) -> &[f64] {
        &self.array[k * self.sensors..(k + 1) * self.sensors]
    }

    /// Triad readings at the outer lever arm (with errors), m/s², if the run has a triad.
    /// Body frame.
    pub fn triad(&self) -> Option<&[Vector3<f64>]> {
        (self.triad.len() == self.t.len() && !self.t.is_empty()).then_some(&self.triad[..])
    }

    /// True body rates ω, rad/s. Body frame.
    pub fn true_rate(&self) -> &[Vector3<f64>] {
        &self.true_rate
    }

    /// True angular accelerations ω̇, rad/s². Body frame.
    pub fn true_angular_acceleration(&self) -> &[Vector3<f64>] {
        &self.true_angular_acceleration
    }

    /// True specific force at the reference point, m/s². Body frame.
    pub fn true_specific_force(&self) -> &[Vector3<f64>] {
        &self.true_specific_force
    }

    /// True attitudes `C_b^n`.
    /// From the body frame to the navigation frame (east-north-up; body axes [`crate::sim::BODY_AXES`]).
    pub fn true_attitude(&self) -> &[UnitQuaternion<f64>] {
        &self.true_attitude
    }

    /// Sample `k` as a [`Sample`] view, if `k < len()`.
    pub fn sample(&self, k: usize) -> Option<Sample<'_>> {
        (k < self.len()).then(|| Sample {
            index: k,
            t: self.t[k],
            gyro: self.gyro[k],
            array: self.array_row(k),
            triad: self.triad().map(|f| f[k]),
            truth: Truth {
                rate: self.true_rate[k],
                angular_acceleration: self.true_angular_acceleration[k],
                specific_force: self.true_specific_force[k],
                attitude: self.true_attitude[k],
            },
        })
    }

    /// The samples in order.
    pub fn iter(&self) -> impl ExactSizeIterator<Item = Sample<'_>> + '_ {
        (0..self.len()).map(|k| self.sample(k).unwrap_or_else(|| unreachable!()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::array::config2;
    use crate::error::{ParameterError, Requirement};

    #[test]
    fn sample_grid() {
        let s = Sampling::new(100.0, 0.29).unwrap();
        assert_eq!(s.samples(), 30);
        assert_eq!(s.time(29), 0.29);
        let s = Sampling::new(1000.0, 650.0).unwrap();
        assert_eq!(s.samples(), 650_001);
        assert_eq!(s.time(650_000), 650.0);
        assert_eq!(Sampling::new(1.0, 0.5).unwrap().samples(), 1);
    }

    #[test]
    fn sampling_rejections() {
        for (r, d, name) in [
            (0.0, 1.0, "rate_hz"),
            (-1.0, 1.0, "rate_hz"),
            (f64::NAN, 1.0, "rate_hz"),
            (1.0, 0.0, "duration_s"),
            (1.0, f64::INFINITY, "duration_s"),
        ] {
            match Sampling::new(r, d).unwrap_err() {
                SimError::Parameter(ParameterError {
                    field: n,
                    requirement: Requirement::Positive,
                    ..
                }) => assert_eq!(n, name),
                e => panic!("{e:?}"),
            }
        }
        assert!(matches!(
            Sampling::new(1e9, 1e9).unwrap_err(),
            SimError::TooManySamples { .. }
        ));
        let sim = Simulation::from_scenario(
            &Scenario::LowDynamic,
            Sampling::new(10.0, 1.0).unwrap(),
            SensorModel::ideal(&config2(0.05).unwrap()).unwrap(),
        )
        .unwrap();
        assert!(matches!(
            sim.clone().with_gravity(-9.8).unwrap_err(),
            SimError::Parameter(ParameterError {
                field: "gravity",
                ..
            })
        ));
        assert!(matches!(
            sim.with_max_step(0.0).unwrap_err(),
            SimError::Parameter(ParameterError {
                field: "max_step",
                ..
            })
        ));
    }

    #[test]
    fn run_equals_stream() {
        let sensors = SensorModel::from_paper(&config2(0.05).unwrap())
            .unwrap()
            .with_triad(crate::sim::TriadModel::from_paper(
                crate::sim::AccelErrorModel::new(1e-3, 1e-2).unwrap(),
            ));
        let sim = Simulation::from_scenario(
            &Scenario::HighDynamic.plus(Scenario::paper_vibration(3.0)),
            Sampling::new(200.0, 0.5).unwrap(),
            sensors,
        )
        .unwrap();
        let trial = Trial::new(5, 1);
        let run = sim.run(trial).unwrap();
        assert_eq!(run.len(), 101);
        assert_eq!(run.iter().len(), 101);
        let mut k = 0;
        sim.for_each_sample(trial, |s| {
            assert_eq!(*s, run.sample(k).unwrap());
            k += 1;
        });
        assert_eq!(k, run.len());
        assert!(run.sample(101).is_none());
        let mut sampler = sim.sampler(trial);
        assert_eq!(sampler.remaining(), 101);
        sampler.next_sample();
        assert_eq!(sampler.remaining(), 100);
    }
}
