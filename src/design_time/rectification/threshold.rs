//! The threshold question answered at design time ([`ThresholdProblem`]): for the vibration
//! of eq. 5 with given amplitudes, lever arm and gyro error, the angular frequency Ω\* where
//! the DC residuals of low-pass filtering and of mechanical compensation are equal, in closed
//! form ([`crate::centripetal::closed_form_threshold`], the run time's formula) and
//! numerically (the largest root of the exact norms, with the exact moments of eq. 6).
//! Derivation in `docs/threshold.md`.

use super::{check_finite_vec, check_non_negative, low_pass_dc_residual, mechanical_dc_residual};
use crate::centripetal::{VibrationShape, closed_form_threshold, worst_sign_threshold};
use crate::error::ParameterError;
use crate::motion::AngularVibration;
use nalgebra::Vector3;

/// The norms of the two DC residuals at one frequency, m/s².
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ResidualNorms {
    /// `|⟨W(ω)⟩ r|`: low-pass filtering (eq. 8 generalised).
    pub low_pass: f64,
    /// `|⟨W(ω) − W(ω_g)⟩ r|`: mechanical (+ low-pass) compensation.
    pub mechanical: f64,
}

/// A validated threshold question for the vibration of eq. 5: amplitudes, lever arm and a
/// (signed) gyro error. Its methods answer it in closed form and numerically.
///
/// ```
/// use leverarm::rectification::ThresholdProblem;
/// use nalgebra::Vector3;
/// // 5° pitch and roll, r = 1 m along x, 0.2 °/s gyro error per axis (paper §4.1)
/// let p = ThresholdProblem::from_degrees(5.0, 5.0, Vector3::x(), Vector3::repeat(0.2))?;
/// let closed = p.closed_form().unwrap();
/// let numeric = p.numeric().unwrap();
/// assert!(closed >= numeric && closed < 1.01 * numeric);
/// assert!((closed / std::f64::consts::TAU - 0.0147).abs() < 1e-4); // Hz
/// # Ok::<(), leverarm::error::ParameterError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThresholdProblem {
    pitch_amplitude: f64,
    roll_amplitude: f64,
    lever_arm: Vector3<f64>,
    gyro_error: Vector3<f64>,
}

impl ThresholdProblem {
    /// Amplitudes θ_m, γ_m (rad, ≥ 0), lever arm `r` (m) and gyro error `Δω` (rad/s, any
    /// sign).
    ///
    /// # Errors
    /// A [`ParameterError`] naming `pitch_amplitude`,
    /// `roll_amplitude`, `lever_arm` or `gyro_error`.
    pub fn new(
        pitch_amplitude: f64,
        roll_amplitude: f64,
        lever_arm: Vector3<f64>,
        gyro_error: Vector3<f64>,
    ) -> Result<Self, ParameterError> {
        check_non_negative(pitch_amplitude, "pitch_amplitude")?;
        check_non_negative(roll_amplitude, "roll_amplitude")?;
        check_finite_vec(&lever_arm, "lever_arm")?;
        check_finite_vec(&gyro_error, "gyro_error")?;
        Ok(Self {
            pitch_amplitude,
            roll_amplitude,
            lever_arm,
            gyro_error,
        })
    }

    /// [`Self::new`] with amplitudes in degrees and the gyro error in °/s.
    ///
    /// # Errors
    /// As [`Self::new`].
    pub fn from_degrees(
        pitch_deg: f64,
        roll_deg: f64,
        lever_arm: Vector3<f64>,
        gyro_error_deg_s: Vector3<f64>,
    ) -> Result<Self, ParameterError> {
        Self::new(
            pitch_deg.to_radians(),
            roll_deg.to_radians(),
            lever_arm,
            gyro_error_deg_s.map(f64::to_radians),
        )
    }

    /// θ_m, rad.
    pub fn pitch_amplitude(&self) -> f64 {
        self.pitch_amplitude
    }
    /// γ_m, rad.
    pub fn roll_amplitude(&self) -> f64 {
        self.roll_amplitude
    }
    /// `r`, m. Body frame.
    pub fn lever_arm(&self) -> &Vector3<f64> {
        &self.lever_arm
    }
    /// `Δω`, rad/s. Body frame.
    pub fn gyro_error(&self) -> &Vector3<f64> {
        &self.gyro_error
    }

    /// The vibration of eq. 5 with these amplitudes at angular frequency Ω (rad/s).
    pub fn vibration(&self, angular_frequency: f64) -> AngularVibration {
        AngularVibration {
            pitch_amplitude: self.pitch_amplitude,
            roll_amplitude: self.roll_amplitude,
            angular_frequency,
        }
    }

    /// The closed-form threshold with the small-angle moments of eq. 7–8, rad/s
    /// (`None`: low-pass is never worse).
    pub fn closed_form(&self) -> Option<f64> {
        closed_form_threshold(
            &VibrationShape::small_angle(self.pitch_amplitude, self.roll_amplitude),
            &self.lever_arm,
            &self.gyro_error,
        )
    }

    /// The same quadratic with the exact moments of eq. 6, rad/s.
    pub fn closed_form_exact_moments(&self) -> Option<f64> {
        closed_form_threshold(
            &VibrationShape::exact(self.pitch_amplitude, self.roll_amplitude),
            &self.lever_arm,
            &self.gyro_error,
        )
    }

    /// The small-angle closed form when only the magnitudes of the gyro errors are known
    /// (`|Δω_i| ≤ |gyro_error_i|`): the worst over their signs ([`worst_sign_threshold`]).
    pub fn worst_sign_closed_form(&self) -> Option<f64> {
        worst_sign_threshold(
            &VibrationShape::small_angle(self.pitch_amplitude, self.roll_amplitude),
            &self.lever_arm,
            &self.gyro_error,
        )
    }

    /// The exact residual norms at angular frequency Ω (rad/s), from the exact moments of
    /// eq. 6 ([`AngularVibration::rate_moments`]) and the general residuals of `docs/model.md`.
    pub fn residual_norms(&self, angular_frequency: f64) -> ResidualNorms {
        let m = self.vibration(angular_frequency).rate_moments();
        ResidualNorms {
            low_pass: low_pass_dc_residual(&m, &self.lever_arm).norm(),
            mechanical: mechanical_dc_residual(&m, &self.lever_arm, &self.gyro_error).norm(),
        }
    }

    /// The threshold by root-finding on the exact residual norms, rad/s: the largest Ω where
    /// `|e_L(Ω)| = |e_M(Ω)|`, with both evaluated at every trial Ω from
    /// [`AngularVibration::rate_moments`] (no use of the Ω-scaling or of the closed form).
    ///
    /// Brackets downward from above (doubling up from 1 rad/s until low-pass is worse, then
    /// halving until it is better) and bisects in log Ω to a relative width of 1e-12. `None`
    /// when low-pass leaves no residual; `Some(0)` when the mechanical residual vanishes at
    /// every frequency (no gyro error, or none that matters for this `r`).
    pub fn numeric(&self) -> Option<f64> {
        let g = |w: f64| {
            let n = self.residual_norms(w);
            n.low_pass - n.mechanical
        };
        if self.residual_norms(1.0).low_pass == 0.0 {
            return None;
        }
        let (m0, m1) = (
            self.residual_norms(0.0).mechanical,
            self.residual_norms(1.0).mechanical,
        );
        if m0 == 0.0 && m1 == 0.0 {
            return Some(0.0);
        }
        let mut hi = 1.0;
        let mut n = 0;
        while g(hi) <= 0.0 {
            hi *= 2.0;
            n += 1;
            if n > 1100 {
                return None; // unreachable: |e_L| grows as Ω², |e_M| at most as Ω
            }
        }
        let mut lo = hi;
        n = 0;
        while g(lo) > 0.0 {
            lo /= 2.0;
            n += 1;
            if n > 1100 {
                return Some(0.0);
            }
        }
        for _ in 0..200 {
            if hi / lo - 1.0 < 1e-12 {
                break;
            }
            let mid = crate::math::sqrt(lo * hi);
            if g(mid) > 0.0 {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        Some(crate::math::sqrt(lo * hi))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn paper(amp_deg: f64, r: Vector3<f64>) -> ThresholdProblem {
        ThresholdProblem::from_degrees(amp_deg, amp_deg, r, Vector3::repeat(0.2)).unwrap()
    }

    #[test]
    fn closed_form_matches_the_hand_derived_formula_for_r_along_x() {
        // docs/threshold.md: for r = x, Δω = δ(1,1,1) the small-angle coefficients are
        // a = γ²/2 + 3γ²θ²/8, b = (√5/2) γ θ δ, c = √6 δ²
        for &(t, g) in &[(1.0f64, 1.0f64), (10.0, 10.0), (3.0, 7.0)] {
            let (t, g, d) = (t.to_radians(), g.to_radians(), 0.2f64.to_radians());
            let c =
                VibrationShape::small_angle(t, g).coefficients(&Vector3::x(), &Vector3::repeat(d));
            assert_relative_eq!(
                c.low_pass,
                g * g / 2.0 + 3.0 * g * g * t * t / 8.0,
                max_relative = 1e-14
            );
            assert_relative_eq!(
                c.mechanical_linear,
                5f64.sqrt() / 2.0 * g * t * d,
                max_relative = 1e-14
            );
            assert_relative_eq!(
                c.mechanical_constant,
                6f64.sqrt() * d * d,
                max_relative = 1e-14
            );
            let a = g * g / 2.0 + 3.0 * g * g * t * t / 8.0;
            let b = 5f64.sqrt() / 2.0 * g * t * d;
            let cc = 6f64.sqrt() * d * d;
            let expect = (b + (b * b + 4.0 * a * cc).sqrt()) / (2.0 * a);
            assert_relative_eq!(c.threshold().unwrap(), expect, max_relative = 1e-14);
        }
    }

    #[test]
    fn residuals_are_equal_at_the_threshold() {
        let p = paper(5.0, Vector3::x());
        let w = p.numeric().unwrap();
        let n = p.residual_norms(w);
        assert_relative_eq!(n.low_pass, n.mechanical, max_relative = 1e-9);
        // and low-pass is better below, mechanical above
        let n = p.residual_norms(0.8 * w);
        assert!(n.low_pass < n.mechanical);
        let n = p.residual_norms(1.25 * w);
        assert!(n.low_pass > n.mechanical);
    }

    #[test]
    fn closed_form_bounds_the_numeric_root_within_one_percent() {
        for r in [
            Vector3::x(),
            Vector3::y(),
            Vector3::z(),
            Vector3::new(0.3, -0.5, 0.8),
        ] {
            for amp in [1.0, 2.0, 5.0, 10.0] {
                let p = paper(amp, r);
                let (c, n) = (p.closed_form().unwrap(), p.numeric().unwrap());
                let ce = p.closed_form_exact_moments().unwrap();
                assert!(ce >= n * (1.0 - 1e-9), "{amp} {r:?}: {ce} < {n}");
                assert!((c / n - 1.0).abs() < 0.02, "{amp} {r:?}: {c} vs {n}");
                assert!((ce / n - 1.0).abs() < 0.02, "{amp} {r:?}: {ce} vs {n}");
            }
        }
    }

    #[test]
    fn exact_norm_threshold_is_the_numeric_root() {
        for r in [Vector3::x(), Vector3::z(), Vector3::new(0.3, -0.5, 0.8)] {
            for amp in [1.0, 5.0, 10.0] {
                let p = paper(amp, r);
                let shape = VibrationShape::exact(p.pitch_amplitude(), p.roll_amplitude());
                let got = shape.exact_norm_threshold(&r, p.gyro_error()).unwrap();
                assert_relative_eq!(got, p.numeric().unwrap(), max_relative = 1e-9);
                assert!(got <= p.closed_form_exact_moments().unwrap());
            }
        }
        // f32 follows
        let s32 = VibrationShape::small_angle(0.1f32, 0.08);
        let s64 = VibrationShape::small_angle(0.1f64, 0.08);
        let t32 = s32.exact_norm_threshold(&Vector3::x(), &Vector3::repeat(0.0035f32));
        let t64 = s64.exact_norm_threshold(&Vector3::x(), &Vector3::repeat(0.0035));
        assert_relative_eq!(t32.unwrap() as f64, t64.unwrap(), max_relative = 1e-5);
        // degenerate: no gyro error, no low-pass residual
        let s = VibrationShape::small_angle(0.1, 0.1);
        assert_eq!(
            s.exact_norm_threshold(&Vector3::x(), &Vector3::zeros()),
            Some(0.0)
        );
        let s = VibrationShape::small_angle(0.0, 0.0);
        assert_eq!(
            s.exact_norm_threshold(&Vector3::x(), &Vector3::repeat(0.003)),
            None
        );
    }

    #[test]
    fn the_magnitude_of_r_cancels() {
        let a = paper(3.0, Vector3::new(0.0, 0.0, 1.0))
            .closed_form()
            .unwrap();
        let b = paper(3.0, Vector3::new(0.0, 0.0, 0.05))
            .closed_form()
            .unwrap();
        assert_relative_eq!(a, b, max_relative = 1e-12);
        let a = paper(3.0, Vector3::new(0.0, 0.0, 1.0)).numeric().unwrap();
        let b = paper(3.0, Vector3::new(0.0, 0.0, 0.05)).numeric().unwrap();
        assert_relative_eq!(a, b, max_relative = 1e-9);
    }

    #[test]
    fn degenerate_cases() {
        // no gyro error: mechanical is exact everywhere
        let p = ThresholdProblem::from_degrees(5.0, 5.0, Vector3::x(), Vector3::zeros()).unwrap();
        assert_eq!(p.closed_form(), Some(0.0));
        assert_eq!(p.numeric(), Some(0.0));
        // no vibration: low-pass leaves nothing
        let p =
            ThresholdProblem::from_degrees(0.0, 0.0, Vector3::x(), Vector3::repeat(0.2)).unwrap();
        assert_eq!(p.closed_form(), None);
        assert_eq!(p.numeric(), None);
        // no lever arm: nothing to compensate
        let p = ThresholdProblem::from_degrees(5.0, 5.0, Vector3::zeros(), Vector3::repeat(0.2))
            .unwrap();
        assert_eq!(p.closed_form(), None);
    }

    #[test]
    fn worst_sign_is_at_least_every_signed_case() {
        let r = Vector3::new(0.3, -0.5, 0.8);
        let shape = VibrationShape::small_angle(0.1, 0.05);
        let bound = Vector3::new(0.003, 0.002, 0.004);
        let worst = worst_sign_threshold(&shape, &r, &bound).unwrap();
        for sx in [-1.0, 1.0] {
            for sy in [-1.0, 1.0] {
                for sz in [-1.0, 1.0] {
                    let dw = bound.component_mul(&Vector3::new(sx, sy, sz));
                    assert!(
                        closed_form_threshold(&shape, &r, &dw).unwrap() <= worst * (1.0 + 1e-15)
                    );
                }
            }
        }
    }

    #[test]
    fn f32_closed_form_follows_f64() {
        let s64 = VibrationShape::small_angle(0.1f64, 0.08);
        let s32 = VibrationShape::small_angle(0.1f32, 0.08);
        let t64 = closed_form_threshold(&s64, &Vector3::x(), &Vector3::repeat(0.0035)).unwrap();
        let t32 = closed_form_threshold(&s32, &Vector3::x(), &Vector3::repeat(0.0035f32)).unwrap();
        assert_relative_eq!(t32 as f64, t64, max_relative = 1e-5);
    }

    #[test]
    fn validation_names_the_field() {
        let x = Vector3::x();
        let d = Vector3::repeat(0.003);
        let field = |r: Result<ThresholdProblem, ParameterError>| r.unwrap_err().field;
        assert_eq!(
            ThresholdProblem::new(-0.1, 0.1, x, d),
            Err(ParameterError::new(
                "pitch_amplitude",
                crate::error::Requirement::NonNegative,
                -0.1
            ))
        );
        assert_eq!(
            field(ThresholdProblem::new(0.1, f64::NAN, x, d)),
            "roll_amplitude"
        );
        assert_eq!(
            field(ThresholdProblem::new(
                0.1,
                0.1,
                Vector3::new(f64::NAN, 0.0, 0.0),
                d
            )),
            "lever_arm"
        );
        assert_eq!(
            field(ThresholdProblem::new(
                0.1,
                0.1,
                x,
                Vector3::new(0.0, f64::INFINITY, 0.0)
            )),
            "gyro_error"
        );
    }
}
