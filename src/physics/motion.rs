//! Angular motions with exact rates and angular accelerations: the paper's constant angular
//! acceleration (section 4.2.1–4.2.2) and angular vibration (eq. 5–6).
//!
//! A motion gives the body rate `ω(t)` (rad/s) and angular acceleration `ω̇(t)` (rad/s²) in
//! the body frame at any time `t` (s), both exact (no finite differences). The reference point
//! does not translate, so the specific force there is gravity alone; motions that know their
//! attitude also give it ([`AngularVibration::attitude`]).

use crate::kinematics::{BodyAxes, Level};
use nalgebra::{Matrix3, Vector3};

/// A body angular motion with exact rate and angular acceleration.
pub trait AngularMotion {
    /// Body rate ω(t), rad/s.
    fn rate(&self, t: f64) -> Vector3<f64>;
    /// Angular acceleration ω̇(t), rad/s².
    fn angular_acceleration(&self, t: f64) -> Vector3<f64>;
}

/// Constant angular acceleration from an initial rate: `ω(t) = ω₀ + α t`, `ω̇ = α`
/// (paper 4.2.1: α = 0.01 °/s² per axis; 4.2.2: 0.5 °/s² per axis; ω₀ = 0).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ConstantAngularAcceleration {
    /// ω₀, rad/s. Body frame.
    pub initial_rate: Vector3<f64>,
    /// α, rad/s². Body frame.
    pub acceleration: Vector3<f64>,
}

impl ConstantAngularAcceleration {
    /// The same acceleration `alpha_deg_s2` (°/s²) on every axis, from rest: the paper's
    /// non-vibrating scenarios (0.01 °/s² low-dynamic, 0.5 °/s² high-dynamic).
    pub fn from_degrees_per_axis(alpha_deg_s2: f64) -> Self {
        Self {
            initial_rate: Vector3::zeros(),
            acceleration: Vector3::repeat(alpha_deg_s2.to_radians()),
        }
    }
}

impl AngularMotion for ConstantAngularAcceleration {
    fn rate(&self, t: f64) -> Vector3<f64> {
        self.initial_rate + self.acceleration * t
    }
    fn angular_acceleration(&self, _t: f64) -> Vector3<f64> {
        self.acceleration
    }
}

/// The paper's angular vibration (eq. 5): pitch `θ(t) = θ_m sin Ωt`, roll
/// `γ(t) = γ_m cos Ωt`, yaw `ψ = 0`, with the exact Euler-angle rate of eq. 6,
///
/// ```text
/// ω = [θ̇ cos γ,  γ̇,  θ̇ sin γ]ᵀ
///   = [θ_m Ω cos Ωt cos(γ_m cos Ωt),  −γ_m Ω sin Ωt,  θ_m Ω cos Ωt sin(γ_m cos Ωt)]ᵀ
/// ```
///
/// and its exact derivative `ω̇ = [θ̈ cos γ − θ̇ γ̇ sin γ,  γ̈,  θ̈ sin γ + θ̇ γ̇ cos γ]ᵀ` (the
/// paper prints only the small-angle forms, eq. 7 and the unnumbered ω̇ after eq. 8).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct AngularVibration {
    /// θ_m, rad.
    pub pitch_amplitude: f64,
    /// γ_m, rad.
    pub roll_amplitude: f64,
    /// Ω, rad/s.
    pub angular_frequency: f64,
}

impl AngularVibration {
    /// The body axes its rate is in: the paper's (eq. 6), `x` right (the pitch axis), `y`
    /// forward (the roll axis), `z` up.
    pub const AXES: BodyAxes = BodyAxes::RightForwardUp;

    /// Vibration with amplitudes in degrees and frequency in Hz (Ω = 2π·`freq_hz`).
    pub fn from_degrees_hz(pitch_deg: f64, roll_deg: f64, freq_hz: f64) -> Self {
        Self {
            pitch_amplitude: pitch_deg.to_radians(),
            roll_amplitude: roll_deg.to_radians(),
            angular_frequency: core::f64::consts::TAU * freq_hz,
        }
    }

    /// The Euler angles `(θ, θ̇, θ̈, γ, γ̇, γ̈)` at `t`.
    fn angles(&self, t: f64) -> [f64; 6] {
        let w = self.angular_frequency;
        let (s, c) = crate::math::sin_cos(w * t);
        let (tm, gm) = (self.pitch_amplitude, self.roll_amplitude);
        [
            tm * s,
            tm * w * c,
            -tm * w * w * s,
            gm * c,
            -gm * w * s,
            -gm * w * w * c,
        ]
    }

    /// Roll γ(t) and pitch θ(t) (eq. 5), rad.
    pub fn attitude(&self, t: f64) -> Level<f64> {
        let [theta, _, _, gamma, _, _] = self.angles(t);
        Level {
            roll: gamma,
            pitch: theta,
        }
    }

    /// The small-angle rate of eq. 7: `[θ_m Ω cos Ωt, −γ_m Ω sin Ωt, γ_m θ_m Ω cos² Ωt]`.
    /// Body frame.
    pub fn rate_small_angle(&self, t: f64) -> Vector3<f64> {
        let w = self.angular_frequency;
        let (s, c) = crate::math::sin_cos(w * t);
        Vector3::new(
            self.pitch_amplitude * w * c,
            -self.roll_amplitude * w * s,
            self.roll_amplitude * self.pitch_amplitude * w * c * c,
        )
    }

    /// The DC of the squared rates in the small-angle approximation (eq. 8):
    /// `[θ_m²Ω²/2, γ_m²Ω²/2, 3 γ_m² θ_m² Ω²/8]` (rad²/s²), the diagonal of `Σ = ⟨ω ωᵀ⟩`
    /// for the rate of eq. 7. [`AngularVibration::rate_moments`] gives the exact values.
    /// Body frame.
    pub fn eq8_squared_rate_dc(&self) -> Vector3<f64> {
        let w2 = self.angular_frequency * self.angular_frequency;
        let (tm2, gm2) = (
            self.pitch_amplitude * self.pitch_amplitude,
            self.roll_amplitude * self.roll_amplitude,
        );
        Vector3::new(tm2 * w2 / 2.0, gm2 * w2 / 2.0, 3.0 * gm2 * tm2 * w2 / 8.0)
    }

    /// The exact time averages over one period of the rate of eq. 6: the mean `m = ⟨ω⟩` and
    /// the second moment `Σ = ⟨ω ωᵀ⟩` (`docs/model.md`, rectification residuals).
    ///
    /// Computed by the periodic trapezoidal rule with 512 nodes, which is exact to rounding
    /// for these band-limited-in-practice analytic periodic integrands (the error falls like
    /// the Bessel coefficients `J_k(γ_m)` for `k` > 256).
    pub fn rate_moments(&self) -> RateMoments {
        const NODES: usize = 512;
        let w = self.angular_frequency;
        if w == 0.0 {
            return RateMoments {
                mean: Vector3::zeros(),
                second_moment: Matrix3::zeros(),
            };
        }
        let period = core::f64::consts::TAU / w;
        let mut mean = Vector3::zeros();
        let mut second = Matrix3::zeros();
        for k in 0..NODES {
            let t = period * k as f64 / NODES as f64;
            let r = self.rate(t);
            mean += r;
            second += r * r.transpose();
        }
        RateMoments {
            mean: mean / NODES as f64,
            second_moment: second / NODES as f64,
        }
    }
}

impl AngularMotion for AngularVibration {
    fn rate(&self, t: f64) -> Vector3<f64> {
        let [_, dtheta, _, gamma, dgamma, _] = self.angles(t);
        let (sg, cg) = crate::math::sin_cos(gamma);
        Vector3::new(dtheta * cg, dgamma, dtheta * sg)
    }

    fn angular_acceleration(&self, t: f64) -> Vector3<f64> {
        let [_, dtheta, ddtheta, gamma, dgamma, ddgamma] = self.angles(t);
        let (sg, cg) = crate::math::sin_cos(gamma);
        Vector3::new(
            ddtheta * cg - dtheta * dgamma * sg,
            ddgamma,
            ddtheta * sg + dtheta * dgamma * cg,
        )
    }
}

/// The time averages of a rate signal: `m = ⟨ω⟩` and `Σ = ⟨ω ωᵀ⟩`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RateMoments {
    /// `m = ⟨ω⟩`, rad/s. Body frame.
    pub mean: Vector3<f64>,
    /// `Σ = ⟨ω ωᵀ⟩`, rad²/s².
    pub second_moment: Matrix3<f64>,
}

/// The sum of two motions (rates and accelerations add), e.g. a manoeuvre with vibration on
/// top.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SumMotion<A, B>(pub A, pub B);

impl<A: AngularMotion, B: AngularMotion> AngularMotion for SumMotion<A, B> {
    fn rate(&self, t: f64) -> Vector3<f64> {
        self.0.rate(t) + self.1.rate(t)
    }
    fn angular_acceleration(&self, t: f64) -> Vector3<f64> {
        self.0.angular_acceleration(t) + self.1.angular_acceleration(t)
    }
}

impl<M: AngularMotion + ?Sized> AngularMotion for &M {
    fn rate(&self, t: f64) -> Vector3<f64> {
        (**self).rate(t)
    }
    fn angular_acceleration(&self, t: f64) -> Vector3<f64> {
        (**self).angular_acceleration(t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn check_derivative<M: AngularMotion>(m: &M, t: f64) {
        let h = 1e-5;
        let d = (m.rate(t + h) - m.rate(t - h)) / (2.0 * h);
        let a = m.angular_acceleration(t);
        assert_relative_eq!(d, a, epsilon = 1e-6 * (1.0 + a.norm()));
    }

    #[test]
    fn vibration_acceleration_is_the_rate_derivative() {
        let v = AngularVibration::from_degrees_hz(10.0, 7.0, 3.0);
        for k in 0..20 {
            check_derivative(&v, 0.0137 * k as f64);
        }
    }

    #[test]
    fn vibration_rate_matches_euler_angle_derivatives() {
        // ω from eq. 6 equals [θ̇ cos γ, γ̇, θ̇ sin γ] built from finite-differenced angles
        let v = AngularVibration::from_degrees_hz(10.0, 10.0, 2.0);
        let h = 1e-6;
        for k in 0..10 {
            let t = 0.031 * k as f64;
            let a = v.attitude(t);
            let dth = (v.attitude(t + h).pitch - v.attitude(t - h).pitch) / (2.0 * h);
            let dg = (v.attitude(t + h).roll - v.attitude(t - h).roll) / (2.0 * h);
            let expect = Vector3::new(dth * a.roll.cos(), dg, dth * a.roll.sin());
            assert_relative_eq!(v.rate(t), expect, epsilon = 1e-6);
        }
    }

    #[test]
    fn small_amplitude_moments_match_eq8() {
        let v = AngularVibration::from_degrees_hz(0.5, 0.4, 5.0);
        let m = v.rate_moments();
        let eq8 = v.eq8_squared_rate_dc();
        for k in 0..3 {
            assert_relative_eq!(m.second_moment[(k, k)], eq8[k], max_relative = 1e-4);
        }
        // at 10° the exact moments differ from eq. 8 by a few per cent only on x
        let v = AngularVibration::from_degrees_hz(10.0, 10.0, 5.0);
        let m = v.rate_moments();
        let eq8 = v.eq8_squared_rate_dc();
        assert_relative_eq!(m.second_moment[(1, 1)], eq8[1], max_relative = 1e-12);
        assert!((m.second_moment[(0, 0)] / eq8[0] - 1.0).abs() < 0.03);
        // the mean rate is along z: ⟨θ_m Ω cos Ωt sin(γ_m cos Ωt)⟩ ≈ γ_m θ_m Ω / 2
        assert!(m.mean.x.abs() < 1e-12 && m.mean.y.abs() < 1e-12);
        let approx_mean = 10f64.to_radians().powi(2) * v.angular_frequency / 2.0;
        assert_relative_eq!(m.mean.z, approx_mean, max_relative = 0.01);
    }

    #[test]
    fn small_angle_rate_is_eq7() {
        let v = AngularVibration::from_degrees_hz(0.01, 0.01, 1.0);
        for k in 0..10 {
            let t = 0.07 * k as f64;
            // the neglected terms are O(γ_m²) relative: 1.5e-8 here
            assert_relative_eq!(v.rate(t), v.rate_small_angle(t), max_relative = 1e-7);
        }
    }

    #[test]
    fn ramp_and_sum() {
        let r = ConstantAngularAcceleration::from_degrees_per_axis(0.5);
        assert_relative_eq!(r.rate(650.0).x.to_degrees(), 325.0, epsilon = 1e-9);
        let s = SumMotion(r, AngularVibration::from_degrees_hz(1.0, 1.0, 2.0));
        check_derivative(&s, 1.234);
    }
}
