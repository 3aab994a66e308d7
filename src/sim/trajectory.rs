//! Trajectories: the paper's angular motions (section 4.2, eq. 5–6) with their attitude over
//! time, and the [`Scenario`] presets that name them.
//!
//! The rates and angular accelerations come from [`crate::motion`] (exact, no finite
//! differences). This module adds the attitude `q(t) = C_b^n(t)`, the rotation that takes body
//! vectors into the navigation frame (east-north-up, the body frame x-right y-forward z-up of
//! [`crate::kinematics`]), which obeys
//!
//! ```text
//! q̇ = ½ q ⊗ (0, ω^b),        f_ref = C_n^b [0, 0, g]ᵀ = q⁻¹ ⊗ (0, 0, g) ⊗ q
//! ```
//!
//! the specific force at the reference point being gravity alone because the reference point
//! does not translate (paper section 4). Where the attitude has a closed form it is used
//! ([`Trajectory::closed_form_attitude`]); elsewhere [`AttitudeTracker`] integrates the
//! exact rate with a fourth-order Magnus step (see there for its accuracy).

use crate::kinematics::Level;
use crate::motion::{AngularMotion, AngularVibration, ConstantAngularAcceleration, SumMotion};
use crate::sim::SimError;
use crate::sim::error::{check_non_negative, check_positive};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};

/// Default largest internal step of the attitude integration, s.
///
/// With it the fourth-order Magnus step of [`AttitudeTracker`] stays within 3e-9 rad of the
/// closed form over 40 s of the paper's hardest vibration (20 Hz, 10°; measured 2.5e-9 rad,
/// see `tests/sim.rs`), i.e. a gravity error below 3e-8 m/s², far under the paper's
/// accelerometer bias; a fixed-axis ramp is integrated exactly (to rounding) at any step.
pub const DEFAULT_MAX_STEP: f64 = 1e-4;

/// An angular motion whose attitude is known: a closed form, or at least its initial value so
/// that it can be integrated from the exact rate.
///
/// The attitude is `q(t) = C_b^n(t)` (body to navigation frame, the module docs' convention);
/// implementations must keep it consistent with [`AngularMotion::rate`], i.e.
/// `q̇ = ½ q ⊗ (0, ω)`.
pub trait Trajectory: AngularMotion {
    /// The attitude at `t = 0`; level (identity) unless the motion says otherwise.
    fn initial_attitude(&self) -> UnitQuaternion<f64> {
        UnitQuaternion::identity()
    }

    /// The exact attitude at `t` when the motion has a closed form, else `None`. It must be
    /// either `Some` for every `t` or `None` for every `t`, and equal
    /// [`Trajectory::initial_attitude`] at `t = 0`.
    fn closed_form_attitude(&self, _t: f64) -> Option<UnitQuaternion<f64>> {
        None
    }
}

impl<M: Trajectory + ?Sized> Trajectory for &M {
    fn initial_attitude(&self) -> UnitQuaternion<f64> {
        (**self).initial_attitude()
    }
    fn closed_form_attitude(&self, t: f64) -> Option<UnitQuaternion<f64>> {
        (**self).closed_form_attitude(t)
    }
}

/// `C_b^n` of the Euler angles of [`crate::kinematics`]: yaw ψ about `z`, then pitch θ about
/// `x`, then roll γ about `y`, `C_b^n = R_z(ψ) R_x(θ) R_y(γ)`.
/// From the body frame to the navigation frame (east-north-up; body axes [`crate::sim::BODY_AXES`]).
///
/// At rest this attitude feels `C_n^b [0, 0, g]ᵀ = g [−sin γ cos θ, sin θ, cos γ cos θ]ᵀ`, the
/// specific force of [`crate::kinematics::specific_force_at_rest`], and its body rate is the
/// paper's eq. 6.
pub fn attitude_from_euler(yaw: f64, pitch: f64, roll: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw)
        * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), pitch)
        * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), roll)
}

/// The specific force at a non-translating reference point, `f_ref = C_n^b [0, 0, g]ᵀ`
/// (m/s², body frame), for attitude `q = C_b^n` and gravity `g` (m/s²).
#[inline]
pub fn gravity_in_body(q: &UnitQuaternion<f64>, g: f64) -> Vector3<f64> {
    q.inverse_transform_vector(&Vector3::new(0.0, 0.0, g))
}

/// The angle (rad, in [0, π]) of the rotation between two attitudes, `|log(a⁻¹ b)|`,
/// computed as `2 atan2(|v|, |w|)` so that it stays accurate for tiny differences.
/// Attitudes from the body frame to the navigation frame.
pub fn rotation_angle_between(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>) -> f64 {
    let d = a.inverse() * b;
    let q = d.quaternion();
    2.0 * q.imag().norm().atan2(q.w.abs())
}

/// The unit quaternion `exp(φ/2)` of a rotation vector `φ` (rad), accurate for any size.
#[inline]
fn exp_rotation_vector(phi: &Vector3<f64>) -> UnitQuaternion<f64> {
    let theta2 = phi.norm_squared();
    let theta = theta2.sqrt();
    // sin(θ/2)/θ, with its series below 1e-4 rad where the quotient loses digits
    let s = if theta < 1e-4 {
        0.5 * (1.0 - theta2 / 24.0 + theta2 * theta2 / 1920.0)
    } else {
        (0.5 * theta).sin() / theta
    };
    let w = (0.5 * theta).cos();
    UnitQuaternion::new_unchecked(Quaternion::new(w, s * phi.x, s * phi.y, s * phi.z))
}

impl Trajectory for ConstantAngularAcceleration {
    /// Closed form when the rotation axis is fixed, i.e. `ω₀ ∥ α` (always for the paper's
    /// scenarios, which start from rest): `q(t) = exp((ω₀ t + α t²/2) / 2)`, a rotation by
    /// `|ω₀ t + α t²/2|` about that axis (`|α| t²/2` about `α/|α|` from rest).
    fn closed_form_attitude(&self, t: f64) -> Option<UnitQuaternion<f64>> {
        let (w0, a) = (self.initial_rate, self.acceleration);
        let fixed_axis = w0.cross(&a).norm() <= 4.0 * f64::EPSILON * w0.norm() * a.norm();
        fixed_axis.then(|| exp_rotation_vector(&(w0 * t + a * (0.5 * t * t))))
    }
}

impl Trajectory for AngularVibration {
    /// `C_b^n = R_x(θ(t)) R_y(γ(t))` with `θ = θ_m sin Ωt`, `γ = γ_m cos Ωt`, `ψ = 0`
    /// (eq. 5); at `t = 0` the body is rolled by `γ_m`.
    fn initial_attitude(&self) -> UnitQuaternion<f64> {
        attitude_from_euler(0.0, 0.0, self.roll_amplitude)
    }

    fn closed_form_attitude(&self, t: f64) -> Option<UnitQuaternion<f64>> {
        let Level { roll, pitch } = self.attitude(t);
        Some(attitude_from_euler(0.0, pitch, roll))
    }
}

impl<A: Trajectory, B: Trajectory> Trajectory for SumMotion<A, B> {
    /// The product of the two initial attitudes (for the paper's ramp plus vibration, the
    /// vibration's initial roll).
    fn initial_attitude(&self) -> UnitQuaternion<f64> {
        self.0.initial_attitude() * self.1.initial_attitude()
    }
}

/// Keeps track of a trajectory's attitude over increasing times: the closed form when there
/// is one, otherwise the exact rate integrated from [`Trajectory::initial_attitude`].
///
/// # Integration and its accuracy
///
/// Each internal step of length `h ≤ max_step` is the fourth-order Magnus step with the
/// exact rate at the two Gauss–Legendre nodes `t + (½ ∓ √3/6) h`:
///
/// ```text
/// φ = h/2 (ω₁ + ω₂) + (√3/12) h² (ω₁ × ω₂),      q ← q ⊗ exp(φ/2)
/// ```
///
/// It is norm-preserving, has a local error `O(h⁵)` and a global error `O(h⁴)`, and is exact
/// (to rounding) whenever the rate keeps a fixed direction and varies linearly, e.g. the
/// paper's ramps. Measured against the closed form of the paper's 20 Hz, 10° vibration over
/// 40 s (largest error over the run): 2.2e-5 rad at h = 1 ms, 1.9e-7 rad at 0.3 ms,
/// 2.5e-9 rad at the default [`DEFAULT_MAX_STEP`] = 0.1 ms, 2.0e-11 rad at 30 µs (fourth
/// order; the error grows linearly with time). Against the fixed-axis high-dynamic ramp it
/// stays at rounding level (9e-13 rad over 650 s, 75 rad of rotation after 100 s); halving
/// the step divides the error of a tumbling (non-fixed-axis) ramp by ≈16. Cost: two rate
/// evaluations per internal step.
#[derive(Debug, Clone)]
pub struct AttitudeTracker<'a, M: ?Sized> {
    motion: &'a M,
    max_step: f64,
    closed_form: bool,
    t: f64,
    q: UnitQuaternion<f64>,
}

impl<'a, M: Trajectory + ?Sized> AttitudeTracker<'a, M> {
    /// A tracker at `t = 0` that uses the closed form when the motion has one and integrates
    /// with internal steps of at most `max_step` (s) otherwise.
    ///
    /// # Errors
    /// [`SimError::Parameter`] naming `max_step` when it is not finite and positive.
    pub fn new(motion: &'a M, max_step: f64) -> Result<Self, SimError> {
        Ok(Self::with_valid_step(
            motion,
            check_positive("max_step", max_step)?,
        ))
    }

    /// [`AttitudeTracker::new`] for a `max_step` already checked to be finite and positive.
    pub(crate) fn with_valid_step(motion: &'a M, max_step: f64) -> Self {
        Self {
            motion,
            max_step,
            closed_form: motion.closed_form_attitude(0.0).is_some(),
            t: 0.0,
            q: motion.initial_attitude(),
        }
    }

    /// A tracker that always integrates, even when a closed form exists (to test the
    /// integration against it).
    ///
    /// # Errors
    /// As [`AttitudeTracker::new`].
    pub fn integrating(motion: &'a M, max_step: f64) -> Result<Self, SimError> {
        let mut s = Self::new(motion, max_step)?;
        s.closed_form = false;
        Ok(s)
    }

    /// Whether the attitude comes from a closed form rather than integration.
    pub fn is_closed_form(&self) -> bool {
        self.closed_form
    }

    /// The largest internal integration step, s.
    pub fn max_step(&self) -> f64 {
        self.max_step
    }

    /// The attitude `C_b^n` at time `t` (s).
    /// From the body frame to the navigation frame (east-north-up; body axes [`crate::sim::BODY_AXES`]).
    ///
    /// Integration runs forward from the last time asked for; a time before it restarts from
    /// `t = 0`. A negative or non-finite `t` leaves the state alone and returns the last
    /// attitude.
    pub fn attitude_at(&mut self, t: f64) -> UnitQuaternion<f64> {
        if check_non_negative("t", t).is_err() {
            return self.q;
        }
        if self.closed_form {
            if let Some(q) = self.motion.closed_form_attitude(t) {
                self.t = t;
                self.q = q;
            }
            return self.q;
        }
        if t < self.t {
            self.t = 0.0;
            self.q = self.motion.initial_attitude();
        }
        let span = t - self.t;
        if span > 0.0 {
            let steps = (span / self.max_step).ceil().max(1.0);
            let h = span / steps;
            let t0 = self.t;
            // steps ≤ span / max_step + 1; counted in f64 so that no cast can overflow
            let mut k = 0.0;
            while k < steps {
                self.q = magnus4_step(self.motion, t0 + k * h, h, &self.q);
                k += 1.0;
            }
            self.t = t;
        }
        self.q
    }
}

/// One fourth-order Magnus step of `q̇ = ½ q ⊗ ω` from `t` to `t + h`.
#[inline]
fn magnus4_step<M: AngularMotion + ?Sized>(
    motion: &M,
    t: f64,
    h: f64,
    q: &UnitQuaternion<f64>,
) -> UnitQuaternion<f64> {
    const SQRT3: f64 = 1.732_050_807_568_877_2;
    let c = SQRT3 / 6.0;
    let w1 = motion.rate(t + (0.5 - c) * h);
    let w2 = motion.rate(t + (0.5 + c) * h);
    let phi = (w1 + w2) * (0.5 * h) + w1.cross(&w2) * (SQRT3 / 12.0 * h * h);
    let mut next = q * exp_rotation_vector(&phi);
    next.renormalize_fast();
    next
}

/// The paper's simulation scenarios (section 4), by name. Durations and sample rates are not
/// part of a scenario; see [`crate::sim::Sampling`] (the paper uses
/// [`Scenario::PAPER_DURATION_S`] = 650 s and [`Scenario::PAPER_VIBRATION_DURATION_S`] =
/// 40 s).
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
#[non_exhaustive]
pub enum Scenario {
    /// Section 4.2.1, non-vibrating low dynamics: ω̇ = 0.01 °/s² on every axis, ω₀ = 0.
    LowDynamic,
    /// Section 4.2.2, non-vibrating high dynamics: ω̇ = 0.5 °/s² on every axis, ω₀ = 0
    /// (so ω reaches 325 °/s per axis at 650 s).
    HighDynamic,
    /// A ramp from rest with the same angular acceleration `alpha_deg_s2` (°/s²) on every
    /// axis (the two scenarios above are its paper values).
    Ramp {
        /// Angular acceleration per axis, °/s².
        alpha_deg_s2: f64,
    },
    /// Section 4.2.3 / eq. 5–6: pitch and roll vibration `θ = θ_m sin Ωt`, `γ = γ_m cos Ωt`
    /// with `θ_m = γ_m = amplitude_deg` and `Ω = 2π freq_hz` (paper: 0–20 Hz at 10°).
    Vibration {
        /// Vibration frequency `Ω/2π`, Hz (finite, ≥ 0).
        freq_hz: f64,
        /// Pitch and roll amplitude `θ_m = γ_m`, degrees (finite, ≥ 0).
        amplitude_deg: f64,
    },
    /// The sum of two scenarios: their rates and angular accelerations add (e.g. a manoeuvre
    /// with vibration on top), and the attitude is integrated from the summed rate.
    Sum(Box<Scenario>, Box<Scenario>),
}

impl Scenario {
    /// Paper 4.2.1: angular acceleration per axis of the low-dynamic scenario, °/s².
    pub const LOW_DYNAMIC_DEG_S2: f64 = 0.01;
    /// Paper 4.2.2: angular acceleration per axis of the high-dynamic scenario, °/s².
    pub const HIGH_DYNAMIC_DEG_S2: f64 = 0.5;
    /// Paper 4.2.1–4.2.2: simulated time of the non-vibrating scenarios, s.
    pub const PAPER_DURATION_S: f64 = 650.0;
    /// Paper 4.2.3: simulated time of the vibration scenario, s.
    pub const PAPER_VIBRATION_DURATION_S: f64 = 40.0;
    /// Paper 4.1 and 4.2.3: the vibration amplitude `θ_m = γ_m`, degrees.
    pub const PAPER_VIBRATION_AMPLITUDE_DEG: f64 = 10.0;

    /// The paper's vibration at `freq_hz` (Hz) with its 10° amplitude (section 4.2.3).
    pub fn paper_vibration(freq_hz: f64) -> Self {
        Scenario::Vibration {
            freq_hz,
            amplitude_deg: Self::PAPER_VIBRATION_AMPLITUDE_DEG,
        }
    }

    /// This scenario with `other` added on top ([`Scenario::Sum`]).
    pub fn plus(self, other: Scenario) -> Self {
        Scenario::Sum(Box::new(self), Box::new(other))
    }

    /// The duration the paper simulates this scenario for: 40 s when it contains a vibration,
    /// else 650 s.
    pub fn paper_duration_s(&self) -> f64 {
        if self.has_vibration() {
            Self::PAPER_VIBRATION_DURATION_S
        } else {
            Self::PAPER_DURATION_S
        }
    }

    fn has_vibration(&self) -> bool {
        match self {
            Scenario::Vibration { .. } => true,
            Scenario::Sum(a, b) => a.has_vibration() || b.has_vibration(),
            _ => false,
        }
    }

    /// The motion (rates, angular accelerations and attitude) of this scenario.
    ///
    /// # Errors
    /// [`SimError::Parameter`] naming `alpha_deg_s2`, `freq_hz` or `amplitude_deg`
    /// when one is not finite, or (frequency, amplitude) negative.
    pub fn motion(&self) -> Result<ScenarioMotion, SimError> {
        Ok(match self {
            Scenario::LowDynamic => ScenarioMotion::Ramp(
                ConstantAngularAcceleration::from_degrees_per_axis(Self::LOW_DYNAMIC_DEG_S2),
            ),
            Scenario::HighDynamic => ScenarioMotion::Ramp(
                ConstantAngularAcceleration::from_degrees_per_axis(Self::HIGH_DYNAMIC_DEG_S2),
            ),
            Scenario::Ramp { alpha_deg_s2 } => {
                crate::sim::error::check_finite("alpha_deg_s2", *alpha_deg_s2)?;
                ScenarioMotion::Ramp(ConstantAngularAcceleration::from_degrees_per_axis(
                    *alpha_deg_s2,
                ))
            }
            Scenario::Vibration {
                freq_hz,
                amplitude_deg,
            } => {
                check_non_negative("freq_hz", *freq_hz)?;
                check_non_negative("amplitude_deg", *amplitude_deg)?;
                ScenarioMotion::Vibration(AngularVibration::from_degrees_hz(
                    *amplitude_deg,
                    *amplitude_deg,
                    *freq_hz,
                ))
            }
            Scenario::Sum(a, b) => {
                ScenarioMotion::Sum(Box::new(a.motion()?), Box::new(b.motion()?))
            }
        })
    }
}

/// The motion of a [`Scenario`]: a ramp, a vibration, or a sum of motions.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum ScenarioMotion {
    /// Constant angular acceleration (paper 4.2.1–4.2.2).
    Ramp(ConstantAngularAcceleration),
    /// The angular vibration of eq. 5–6 (paper 4.2.3).
    Vibration(AngularVibration),
    /// Rates and angular accelerations add; the attitude is integrated.
    Sum(Box<ScenarioMotion>, Box<ScenarioMotion>),
}

impl AngularMotion for ScenarioMotion {
    fn rate(&self, t: f64) -> Vector3<f64> {
        match self {
            ScenarioMotion::Ramp(m) => m.rate(t),
            ScenarioMotion::Vibration(m) => m.rate(t),
            ScenarioMotion::Sum(a, b) => a.rate(t) + b.rate(t),
        }
    }

    fn angular_acceleration(&self, t: f64) -> Vector3<f64> {
        match self {
            ScenarioMotion::Ramp(m) => m.angular_acceleration(t),
            ScenarioMotion::Vibration(m) => m.angular_acceleration(t),
            ScenarioMotion::Sum(a, b) => a.angular_acceleration(t) + b.angular_acceleration(t),
        }
    }
}

impl Trajectory for ScenarioMotion {
    /// As the underlying motion; a sum starts at the product of its parts' initial
    /// attitudes, as [`SumMotion`] does.
    fn initial_attitude(&self) -> UnitQuaternion<f64> {
        match self {
            ScenarioMotion::Ramp(m) => m.initial_attitude(),
            ScenarioMotion::Vibration(m) => m.initial_attitude(),
            ScenarioMotion::Sum(a, b) => a.initial_attitude() * b.initial_attitude(),
        }
    }

    fn closed_form_attitude(&self, t: f64) -> Option<UnitQuaternion<f64>> {
        match self {
            ScenarioMotion::Ramp(m) => m.closed_form_attitude(t),
            ScenarioMotion::Vibration(m) => m.closed_form_attitude(t),
            ScenarioMotion::Sum(..) => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::{STANDARD_GRAVITY, specific_force_at_rest};
    use approx::assert_relative_eq;

    /// The body rate of the attitude from a central difference of `q`: `log(q(t−h)⁻¹ q(t+h))
    /// / 2h`.
    fn rate_from_attitude<M: Trajectory>(m: &M, t: f64, h: f64) -> Vector3<f64> {
        let a = m.closed_form_attitude(t - h).unwrap();
        let b = m.closed_form_attitude(t + h).unwrap();
        (a.inverse() * b).scaled_axis() / (2.0 * h)
    }

    #[test]
    fn closed_forms_are_consistent_with_the_rate() {
        let vib = AngularVibration::from_degrees_hz(10.0, 10.0, 3.0);
        let ramp = ConstantAngularAcceleration::from_degrees_per_axis(0.5);
        for k in 1..20 {
            let t = 0.0371 * k as f64;
            // the central difference of the attitude is the rate at the midpoint to O(h²)
            let w = vib.rate(t);
            assert_relative_eq!(rate_from_attitude(&vib, t, 1e-5), w, epsilon = 1e-7);
            let t = 13.0 * k as f64;
            assert_relative_eq!(
                rate_from_attitude(&ramp, t, 1e-4),
                ramp.rate(t),
                epsilon = 1e-9
            );
        }
        assert_eq!(
            vib.closed_form_attitude(0.0).unwrap(),
            vib.initial_attitude()
        );
    }

    #[test]
    fn vibration_attitude_feels_the_rest_specific_force() {
        let vib = AngularVibration::from_degrees_hz(10.0, 7.0, 2.0);
        for k in 0..10 {
            let t = 0.043 * k as f64;
            let l = vib.attitude(t);
            let q = vib.closed_form_attitude(t).unwrap();
            assert_relative_eq!(
                gravity_in_body(&q, STANDARD_GRAVITY),
                specific_force_at_rest(l.roll, l.pitch, STANDARD_GRAVITY, crate::sim::BODY_AXES),
                epsilon = 1e-12
            );
        }
    }

    #[test]
    fn magnus_integrates_a_fixed_axis_ramp_exactly() {
        let ramp = ConstantAngularAcceleration::from_degrees_per_axis(0.5);
        let mut tr = AttitudeTracker::integrating(&ramp, 1e-2).unwrap();
        for k in 1..=10 {
            let t = 10.0 * k as f64;
            let q = tr.attitude_at(t);
            let exact = ramp.closed_form_attitude(t).unwrap();
            // 100 s, 75 rad of rotation: rounding only
            assert!(rotation_angle_between(&q, &exact) < 1e-11, "t = {t}");
        }
    }

    #[test]
    fn magnus_is_fourth_order_on_a_tumbling_ramp() {
        // ω₀ not parallel to α: the axis moves and there is no closed form
        let m = ConstantAngularAcceleration {
            initial_rate: Vector3::new(2.0, -1.0, 0.5),
            acceleration: Vector3::new(-0.5, 1.5, 1.0),
        };
        assert!(m.closed_form_attitude(1.0).is_none());
        let at = |h: f64| AttitudeTracker::new(&m, h).unwrap().attitude_at(2.0);
        let reference = at(1e-4);
        let e1 = rotation_angle_between(&at(0.04), &reference);
        let e2 = rotation_angle_between(&at(0.02), &reference);
        let ratio = e1 / e2;
        assert!((12.0..20.0).contains(&ratio), "ratio {ratio}, e1 {e1:e}");
    }

    #[test]
    fn tracker_restarts_when_time_goes_back() {
        let s = Scenario::HighDynamic
            .plus(Scenario::paper_vibration(2.0))
            .motion()
            .unwrap();
        let mut tr = AttitudeTracker::new(&s, 1e-3).unwrap();
        assert!(!tr.is_closed_form());
        let a = tr.attitude_at(0.5);
        tr.attitude_at(0.9);
        assert_eq!(tr.attitude_at(0.5), a);
        assert_eq!(tr.attitude_at(f64::NAN), a);
        assert_eq!(tr.attitude_at(0.0), s.initial_attitude());
    }

    #[test]
    fn sum_motion_and_scenario_sum_agree() {
        let ramp = ConstantAngularAcceleration::from_degrees_per_axis(0.5);
        let vib = AngularVibration::from_degrees_hz(10.0, 10.0, 4.0);
        let sum = SumMotion(ramp, vib);
        let scenario = Scenario::HighDynamic
            .plus(Scenario::Vibration {
                freq_hz: 4.0,
                amplitude_deg: 10.0,
            })
            .motion()
            .unwrap();
        assert_eq!(sum.initial_attitude(), vib.initial_attitude());
        assert_eq!(scenario.initial_attitude(), sum.initial_attitude());
        let mut a = AttitudeTracker::new(&sum, 1e-3).unwrap();
        let mut b = AttitudeTracker::new(&scenario, 1e-3).unwrap();
        for k in 1..5 {
            let t = 0.1 * k as f64;
            assert!(rotation_angle_between(&a.attitude_at(t), &b.attitude_at(t)) < 1e-14);
        }
    }

    #[test]
    fn scenario_parameters() {
        let m = Scenario::HighDynamic.motion().unwrap();
        assert_relative_eq!(m.rate(650.0).x.to_degrees(), 325.0, epsilon = 1e-9);
        assert_eq!(Scenario::LowDynamic.paper_duration_s(), 650.0);
        assert_eq!(Scenario::paper_vibration(5.0).paper_duration_s(), 40.0);
        let e = Scenario::Vibration {
            freq_hz: -1.0,
            amplitude_deg: 10.0,
        }
        .motion()
        .unwrap_err();
        assert!(e.to_string().starts_with("freq_hz"), "{e}");
        let e = Scenario::LowDynamic
            .plus(Scenario::Vibration {
                freq_hz: 1.0,
                amplitude_deg: f64::NAN,
            })
            .motion()
            .unwrap_err();
        assert!(e.to_string().starts_with("amplitude_deg"), "{e}");
        let e = Scenario::Ramp {
            alpha_deg_s2: f64::INFINITY,
        }
        .motion()
        .unwrap_err();
        assert!(e.to_string().starts_with("alpha_deg_s2"), "{e}");
        assert!(AttitudeTracker::new(&m, 0.0).is_err());
    }

    #[test]
    fn exp_is_accurate_for_small_and_large_angles() {
        for &a in &[0.0, 1e-12, 3e-5, 1e-4, 2e-4, 0.3, 3.0] {
            let v = Vector3::new(0.6, -0.8, 0.0) * a;
            let q = exp_rotation_vector(&v);
            let r = UnitQuaternion::from_scaled_axis(v);
            assert!((q.quaternion() - r.quaternion()).norm() < 1e-16 + 1e-15 * a);
            assert!((q.quaternion().norm() - 1.0).abs() < 1e-15);
        }
    }
}
