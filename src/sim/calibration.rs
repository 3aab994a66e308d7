//! Simulated calibration sessions: an array with known errors, held still in several
//! orientations, turned between them, then moved briskly (`docs/calibration.md` §7).
//!
//! The readings come from the kinematics ([`crate::kinematics::transfer_to_point`]) and
//! the true gains, biases and gyro gains, not from the calibration's own model code, so a
//! calibration tested on them is checked against an independent truth.

use super::error::{SimError, check};
use super::montecarlo::{Substream, Trial};
use crate::array::Layout;
use crate::calibration::CalibrationLog;
use crate::error::Requirement;
use crate::kinematics::transfer_to_point;
use nalgebra::{Matrix3, Rotation3, Unit, Vector3};
use rand::Rng;
use rand_distr::{Distribution, Normal};

/// The true parameters of an array: accelerometer `i` reads `gains[i] · a(positions[i]) +
/// biases[i]`, gyro triad `j` reads `gyro_gains[j] · ω + gyro_biases[j]`.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct ArrayTruth {
    /// Positions (m).
    pub positions: Vec<Vector3<f64>>,
    /// Gain vectors (scale times unit axis).
    pub gains: Vec<Vector3<f64>>,
    /// Biases (m/s²).
    pub biases: Vec<f64>,
    /// Gyro gains (rows: the chip's channels).
    pub gyro_gains: Vec<Matrix3<f64>>,
    /// Gyro biases (rad/s).
    pub gyro_biases: Vec<Vector3<f64>>,
}

/// How far a simulated array is from its nominal one: each error drawn uniformly within
/// `±` its bound.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct ArrayErrors {
    /// Each position coordinate (m).
    pub position: f64,
    /// Each axis, turned by up to this angle about a random direction across it (rad).
    pub axis: f64,
    /// Each scale, as a fraction.
    pub scale: f64,
    /// Each accelerometer bias (m/s²).
    pub bias: f64,
    /// Each gyro gain entry, as a fraction of the gain (misalignment and scale).
    pub gyro_gain: f64,
    /// Each gyro bias (rad/s).
    pub gyro_bias: f64,
}

impl Default for ArrayErrors {
    /// Positions 1 mm, axes 1°, scales 2 %, biases 0.1 g, gyro gains 3 %, gyro biases
    /// 0.02 rad/s.
    fn default() -> Self {
        Self {
            position: 1e-3,
            axis: 1f64.to_radians(),
            scale: 0.02,
            bias: 0.1 * crate::calibration::STANDARD_GRAVITY,
            gyro_gain: 0.03,
            gyro_bias: 0.02,
        }
    }
}

impl ArrayTruth {
    /// The array as `layout` states it: its scales times its axes as gains, its biases,
    /// its gyro gains and biases (a nominal layout: unit gains, zero biases, the chips' axes
    /// as gyro gains).
    pub fn nominal(layout: &Layout) -> Self {
        let s = layout.sensors();
        Self {
            positions: s.iter().map(|a| *a.position()).collect(),
            gains: s
                .iter()
                .map(|a| a.axis().into_inner() * a.scale())
                .collect(),
            biases: s.iter().map(|a| a.bias()).collect(),
            gyro_gains: layout.gyros().iter().map(|g| *g.gain()).collect(),
            gyro_biases: layout.gyros().iter().map(|g| *g.bias()).collect(),
        }
    }

    /// The nominal array with errors drawn within `errors` (trial `trial`'s own stream).
    ///
    /// # Errors
    /// [`SimError::Parameter`] for a negative or non-finite bound.
    pub fn perturbed(
        nominal: &Layout,
        errors: &ArrayErrors,
        trial: Trial,
    ) -> Result<Self, SimError> {
        for (name, v) in [
            ("errors.position", errors.position),
            ("errors.axis", errors.axis),
            ("errors.scale", errors.scale),
            ("errors.bias", errors.bias),
            ("errors.gyro_gain", errors.gyro_gain),
            ("errors.gyro_bias", errors.gyro_bias),
        ] {
            check(name, v, Requirement::NonNegative)?;
        }
        let mut rng = trial.rng(Substream::CalibrationTruth);
        let mut u = |bound: f64| {
            if bound > 0.0 {
                rng.random_range(-bound..=bound)
            } else {
                0.0
            }
        };
        let mut truth = Self::nominal(nominal);
        for i in 0..truth.positions.len() {
            truth.positions[i] +=
                Vector3::new(u(errors.position), u(errors.position), u(errors.position));
            let axis = truth.gains[i];
            let across = axis.cross(&Vector3::new(u(1.0), u(1.0), u(1.0)));
            let turned = if across.norm() > 1e-9 {
                Rotation3::from_axis_angle(&Unit::new_normalize(across), u(errors.axis)) * axis
            } else {
                axis
            };
            truth.gains[i] = turned * (1.0 + u(errors.scale));
            truth.biases[i] = u(errors.bias);
        }
        for j in 0..truth.gyro_gains.len() {
            let g = truth.gyro_gains[j];
            let e = Matrix3::from_fn(|_, _| u(errors.gyro_gain));
            truth.gyro_gains[j] = (Matrix3::identity() + e) * g;
            truth.gyro_biases[j] = Vector3::new(
                u(errors.gyro_bias),
                u(errors.gyro_bias),
                u(errors.gyro_bias),
            );
        }
        Ok(truth)
    }
}

/// A calibration session: `poses` held still for `rest` seconds each, turned between in
/// `turn` seconds (about a fixed axis, smoothly from rest to rest), then `motion` seconds
/// of brisk motion (rates of about `motion_rate` rad/s about every axis, accelerations of
/// about `motion_acceleration` m/s²), sampled at `rate` Hz.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct CalibrationSession {
    /// Sample rate (Hz).
    pub rate: f64,
    /// Orientations of the body at rest (body to world).
    pub poses: Vec<Rotation3<f64>>,
    /// Seconds at rest in each pose.
    pub rest: f64,
    /// Seconds of each turn between poses.
    pub turn: f64,
    /// Seconds of brisk motion after the last pose.
    pub motion: f64,
    /// Root-mean-square rate of the motion per axis (rad/s).
    pub motion_rate: f64,
    /// Root-mean-square linear acceleration of the motion per axis (m/s²).
    pub motion_acceleration: f64,
    /// Magnitude of gravity (m/s²).
    pub gravity: f64,
    /// White-noise std of each accelerometer reading (m/s²).
    pub accel_noise: f64,
    /// White-noise std of each gyro channel (rad/s).
    pub gyro_noise: f64,
}

impl Default for CalibrationSession {
    /// 100 Hz; twelve poses (gravity along ±x, ±y, ±z and six diagonals), 3 s each with
    /// turns of 1 s; 20 s of motion at 6 rad/s and 5 m/s² per axis; noise 0.02 m/s² and
    /// 0.004 rad/s.
    fn default() -> Self {
        Self {
            rate: 100.0,
            poses: Self::standard_poses(),
            rest: 3.0,
            turn: 1.0,
            motion: 20.0,
            motion_rate: 6.0,
            motion_acceleration: 5.0,
            gravity: crate::calibration::STANDARD_GRAVITY,
            accel_noise: 0.02,
            gyro_noise: 0.004,
        }
    }
}

/// Components of the brisk motion: `(frequency Hz, relative amplitude)`.
const MOTION_TONES: [(f64, f64); 3] = [(0.37, 1.0), (0.91, 0.8), (1.73, 0.6)];

impl CalibrationSession {
    /// Twelve orientations: gravity along each of ±x, ±y, ±z of the body, and along six
    /// diagonals between them.
    pub fn standard_poses() -> Vec<Rotation3<f64>> {
        let h = core::f64::consts::FRAC_PI_2;
        let q = core::f64::consts::FRAC_PI_4;
        let mut poses = vec![
            Rotation3::identity(),
            Rotation3::from_euler_angles(h, 0.0, 0.0),
            Rotation3::from_euler_angles(2.0 * h, 0.0, 0.0),
            Rotation3::from_euler_angles(-h, 0.0, 0.0),
            Rotation3::from_euler_angles(0.0, h, 0.0),
            Rotation3::from_euler_angles(0.0, -h, 0.0),
        ];
        for (r, p) in [(q, 0.0), (-q, 0.0), (0.0, q), (0.0, -q), (q, q), (-q, -q)] {
            poses.push(Rotation3::from_euler_angles(r + 0.3, p + 0.2, 0.4));
        }
        poses
    }

    fn validate(&self) -> Result<(), SimError> {
        check("rate", self.rate, Requirement::Positive)?;
        check("rest", self.rest, Requirement::Positive)?;
        check("turn", self.turn, Requirement::Positive)?;
        check("motion", self.motion, Requirement::NonNegative)?;
        check("motion_rate", self.motion_rate, Requirement::NonNegative)?;
        check(
            "motion_acceleration",
            self.motion_acceleration,
            Requirement::NonNegative,
        )?;
        check("gravity", self.gravity, Requirement::Positive)?;
        check("accel_noise", self.accel_noise, Requirement::NonNegative)?;
        check("gyro_noise", self.gyro_noise, Requirement::NonNegative)?;
        Ok(())
    }

    /// The body's rate, angular acceleration and specific force at time `t` (s) of the
    /// session, and its attitude (body to world) for the poses and turns; the brisk motion
    /// starts from the last pose and integrates its own attitude.
    fn state(
        &self,
        t: f64,
        motion_attitude: &mut MotionAttitude,
    ) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
        let up = Vector3::new(0.0, 0.0, self.gravity);
        let period = self.rest + self.turn;
        let n = self.poses.len();
        let still_part = n as f64 * self.rest + (n.saturating_sub(1)) as f64 * self.turn;
        if t < still_part {
            let p = ((t / period).floor() as usize).min(n - 1);
            let tau = t - p as f64 * period;
            if tau < self.rest || p + 1 >= n {
                return (
                    Vector3::zeros(),
                    Vector3::zeros(),
                    self.poses[p].inverse() * up,
                );
            }
            let s = (tau - self.rest) / self.turn;
            let delta = self.poses[p].inverse() * self.poses[p + 1];
            let (axis, phi) = delta
                .axis_angle()
                .map(|(a, phi)| (a.into_inner(), phi))
                .unwrap_or((Vector3::z(), 0.0));
            let two_pi = 2.0 * core::f64::consts::PI;
            let theta = phi * (s - (two_pi * s).sin() / two_pi);
            let theta_dot = phi / self.turn * (1.0 - (two_pi * s).cos());
            let theta_ddot = phi / self.turn * two_pi / self.turn * (two_pi * s).sin();
            let attitude =
                self.poses[p] * Rotation3::from_axis_angle(&Unit::new_normalize(axis), theta);
            return (axis * theta_dot, axis * theta_ddot, attitude.inverse() * up);
        }
        let tm = t - still_part;
        let (w, wd) = motion_rate(tm, self.motion_rate);
        let a = motion_acceleration(tm, self.motion_acceleration);
        let attitude = motion_attitude.at(tm, self.motion_rate);
        (w, wd, attitude.inverse() * (a + up))
    }

    /// The number of samples of the session.
    pub fn samples(&self) -> usize {
        let n = self.poses.len();
        let total = n as f64 * self.rest + (n.saturating_sub(1)) as f64 * self.turn + self.motion;
        (total * self.rate).floor() as usize
    }

    /// Simulate the session for the array `truth` (the readings of trial `trial`'s noise
    /// stream), clipping readings at the ranges of `layout`'s sensors.
    ///
    /// # Errors
    /// [`SimError::Parameter`] for a bad session setting; [`SimError::Calibration`] should
    /// the log not validate.
    pub fn simulate(
        &self,
        layout: &Layout,
        truth: &ArrayTruth,
        trial: Trial,
    ) -> Result<CalibrationLog, SimError> {
        self.validate()?;
        if self.poses.is_empty() {
            return Err(SimError::Parameter(crate::error::ParameterError::new(
                "poses",
                Requirement::AtLeast(1.0),
                0.0,
            )));
        }
        let n = truth.positions.len();
        let m = truth.gyro_gains.len();
        let samples = self.samples();
        let mut rng = trial.rng(Substream::CalibrationNoise);
        let accel_noise =
            Normal::new(0.0, self.accel_noise).map_err(|_| nonfinite("accel_noise"))?;
        let gyro_noise = Normal::new(0.0, self.gyro_noise).map_err(|_| nonfinite("gyro_noise"))?;
        let mut time = Vec::with_capacity(samples);
        let mut accel = Vec::with_capacity(samples * n);
        let mut gyro = Vec::with_capacity(samples * 3 * m);
        let mut attitude = MotionAttitude::new(self.poses[self.poses.len() - 1], 1.0 / self.rate);
        for s in 0..samples {
            let t = s as f64 / self.rate;
            let (w, wd, f) = self.state(t, &mut attitude);
            time.push(t);
            for i in 0..n {
                let a = transfer_to_point(&f, &w, &wd, &truth.positions[i]);
                let y = truth.gains[i].dot(&a) + truth.biases[i] + accel_noise.sample(&mut rng);
                let range = layout.sensors()[i].range().unwrap_or(f64::INFINITY);
                accel.push(y.clamp(-range, range));
            }
            for j in 0..m {
                let g = truth.gyro_gains[j] * w + truth.gyro_biases[j];
                let range = layout.gyros()[j].range().unwrap_or(f64::INFINITY);
                for c in 0..3 {
                    gyro.push((g[c] + gyro_noise.sample(&mut rng)).clamp(-range, range));
                }
            }
        }
        CalibrationLog::new(time, accel, gyro, n, m).map_err(SimError::Calibration)
    }
}

fn nonfinite(field: &'static str) -> SimError {
    SimError::Parameter(crate::error::ParameterError::new(
        field,
        Requirement::Finite,
        f64::NAN,
    ))
}

/// The brisk motion's rate and angular acceleration at `t` (s) after it starts: a sum of
/// tones per axis with phases of their own, ramped in over the first second so that it
/// starts from rest.
fn motion_rate(t: f64, rms: f64) -> (Vector3<f64>, Vector3<f64>) {
    let two_pi = 2.0 * core::f64::consts::PI;
    let norm: f64 = MOTION_TONES
        .iter()
        .map(|(_, a)| a * a / 2.0)
        .sum::<f64>()
        .sqrt();
    let (ramp, ramp_dot) = if t < 1.0 {
        let s = t;
        (s * s * (3.0 - 2.0 * s), 6.0 * s * (1.0 - s))
    } else {
        (1.0, 0.0)
    };
    let mut w = Vector3::zeros();
    let mut wd = Vector3::zeros();
    for axis in 0..3 {
        for (k, (f, a)) in MOTION_TONES.iter().enumerate() {
            let phase = 1.1 * axis as f64 + 2.3 * k as f64;
            let f = f * (1.0 + 0.17 * axis as f64);
            let arg = two_pi * f * t + phase;
            let amp = rms * a / norm;
            w[axis] += amp * (arg.sin() - phase.sin());
            wd[axis] += amp * two_pi * f * arg.cos();
        }
    }
    (w * ramp, wd * ramp + w * ramp_dot)
}

/// The brisk motion's linear acceleration (world frame) at `t`.
fn motion_acceleration(t: f64, rms: f64) -> Vector3<f64> {
    let two_pi = 2.0 * core::f64::consts::PI;
    let ramp = if t < 1.0 {
        t * t * (3.0 - 2.0 * t)
    } else {
        1.0
    };
    Vector3::from_fn(|axis, _| {
        let f = 1.3 + 0.4 * axis as f64;
        rms * 2f64.sqrt() * (two_pi * f * t + 0.7 * axis as f64).sin() * ramp
    })
}

/// The attitude during the brisk motion, integrated from its rate: four steps per sample,
/// each turning by the step's mean rate (Simpson's rule). Its small error does not matter:
/// the attitude only sets the direction of gravity in the specific force, which the
/// calibration fits freely per moving sample.
struct MotionAttitude {
    attitude: Rotation3<f64>,
    t: f64,
    step: f64,
}

impl MotionAttitude {
    fn new(start: Rotation3<f64>, sample: f64) -> Self {
        Self {
            attitude: start,
            t: 0.0,
            step: sample / 4.0,
        }
    }

    fn at(&mut self, t: f64, rms: f64) -> Rotation3<f64> {
        while self.t + 0.5 * self.step < t {
            let h = self.step;
            let w = |s: f64| motion_rate(s, rms).0;
            let k1 = w(self.t);
            let k2 = w(self.t + h / 2.0);
            let k4 = w(self.t + h);
            // the rate's mean over the step (Simpson), applied as one rotation
            let mean = (k1 + 4.0 * k2 + k4) / 6.0;
            self.attitude *= Rotation3::new(mean * h);
            self.t += h;
        }
        self.attitude
    }
}
