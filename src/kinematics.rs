//! Rigid-body lever-arm kinematics (paper eq. 1–4).
//!
//! Everything here is SI: positions in m, rates in rad/s, angular accelerations in rad/s²,
//! specific force in m/s², angles in rad. All functions are generic over the scalar
//! (`f32` or `f64`) and allocation-free.
//!
//! # Frames and sign conventions
//!
//! The body frame is the paper's: `x` to the right, `y` forward (the roll axis), `z` up; the
//! navigation frame is east-north-up and the Euler sequence is yaw ψ about `z`, then pitch θ
//! about `x`, then roll γ about `y` (paper eq. 6). With this convention a body at rest, pitched
//! by θ and rolled by γ, feels the specific force
//!
//! ```text
//! f = g · [ −sin γ cos θ,  sin θ,  cos γ cos θ ]ᵀ
//! ```
//!
//! so that levelling (eq. 3) gives `θ = asin(f_y / g)` and `γ = atan2(−f_x, f_z)`; see
//! [`level`] and [`specific_force_at_rest`].

use nalgebra::{Matrix3, RealField, Vector3};

/// Standard gravity, 9.806 65 m/s² (the value behind "1 g" everywhere in this crate).
///
/// The paper uses g = 9.8 m/s² in eq. 3; the difference (0.07 %) is below every error it
/// reports.
pub const STANDARD_GRAVITY: f64 = 9.806_65;

/// The centripetal term `ω × (ω × r)` of the lever-arm effect (paper eq. 2, first term).
///
/// `omega` in rad/s, `r` in m, result in m/s².
#[inline]
pub fn centripetal<T: RealField + Copy>(omega: &Vector3<T>, r: &Vector3<T>) -> Vector3<T> {
    omega.cross(&omega.cross(r))
}

/// The tangential term `ω̇ × r` of the lever-arm effect (paper eq. 2, second term).
///
/// `omega_dot` in rad/s², `r` in m, result in m/s².
#[inline]
pub fn tangential<T: RealField + Copy>(omega_dot: &Vector3<T>, r: &Vector3<T>) -> Vector3<T> {
    omega_dot.cross(r)
}

/// The whole lever-arm disturbance `δf = ω × (ω × r) + ω̇ × r` (paper eq. 2).
#[inline]
pub fn lever_arm_acceleration<T: RealField + Copy>(
    omega: &Vector3<T>,
    omega_dot: &Vector3<T>,
    r: &Vector3<T>,
) -> Vector3<T> {
    centripetal(omega, r) + tangential(omega_dot, r)
}

/// Specific force at a point `P` at lever arm `r` from the reference point (paper eq. 1):
/// `f_P = f_ref + ω × (ω × r) + ω̇ × r`.
#[inline]
pub fn transfer_to_point<T: RealField + Copy>(
    f_ref: &Vector3<T>,
    omega: &Vector3<T>,
    omega_dot: &Vector3<T>,
    r: &Vector3<T>,
) -> Vector3<T> {
    f_ref + lever_arm_acceleration(omega, omega_dot, r)
}

/// Specific force at the reference point from the specific force `f_p` felt at lever arm `r`:
/// the inverse of [`transfer_to_point`], `f_ref = f_P − ω × (ω × r) − ω̇ × r`.
#[inline]
pub fn transfer_to_reference<T: RealField + Copy>(
    f_p: &Vector3<T>,
    omega: &Vector3<T>,
    omega_dot: &Vector3<T>,
    r: &Vector3<T>,
) -> Vector3<T> {
    f_p - lever_arm_acceleration(omega, omega_dot, r)
}

/// The centripetal matrix `W(ω) = ω ωᵀ − |ω|² I`, so that `ω × (ω × r) = W(ω) r`
/// (DESIGN.md §1, the matrix behind the measurement model (*)).
#[inline]
pub fn centripetal_matrix<T: RealField + Copy>(omega: &Vector3<T>) -> Matrix3<T> {
    omega * omega.transpose() - Matrix3::identity() * omega.norm_squared()
}

/// The skew-symmetric cross-product matrix `[v]×`, so that `[v]× x = v × x`.
#[inline]
pub fn skew<T: RealField + Copy>(v: &Vector3<T>) -> Matrix3<T> {
    v.cross_matrix()
}

/// Roll and pitch from levelling (paper eq. 3), in rad.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Level<T> {
    /// Roll γ about the body `y` (forward) axis, rad, in (−π, π].
    pub roll: T,
    /// Pitch θ about the body `x` (right) axis, rad, in [−π/2, π/2].
    pub pitch: T,
}

/// Levelling: roll and pitch from the specific force felt at rest (paper eq. 3).
///
/// `pitch = atan2(f_y, √(f_x² + f_z²))` (which is `asin(f_y / g)` when `|f| = g`, the paper's
/// eq. 3) and `roll = atan2(−f_x, f_z)`. The magnitude of `f` does not matter, so neither does
/// the value of g. A specific force of zero length gives zero angles.
#[inline]
pub fn level<T: RealField + Copy>(f: &Vector3<T>) -> Level<T> {
    let horizontal = (f.x * f.x + f.z * f.z).sqrt();
    Level {
        roll: (-f.x).atan2(f.z),
        pitch: f.y.atan2(horizontal),
    }
}

/// The specific force a body at rest feels when pitched by `pitch` and rolled by `roll`
/// (rad) under gravity `g` (m/s²): `g · [−sin γ cos θ, sin θ, cos γ cos θ]ᵀ`. The inverse
/// of [`level`].
#[inline]
pub fn specific_force_at_rest<T: RealField + Copy>(roll: T, pitch: T, g: T) -> Vector3<T> {
    Vector3::new(
        -roll.sin() * pitch.cos() * g,
        pitch.sin() * g,
        roll.cos() * pitch.cos() * g,
    )
}

/// The single-axis attitude error that a specific-force residual `delta_f` (m/s²) on the
/// levelling axis causes at attitude `angle` (rad), to first order (paper eq. 4):
/// `Δγ = Δf / (g cos γ)`.
///
/// This is the derivative of `asin(f / g)`; near ±90° the linearisation breaks down (the
/// result grows without bound), use [`level_error`] there.
#[inline]
pub fn attitude_error<T: RealField + Copy>(angle: T, delta_f: T, g: T) -> T {
    delta_f / (g * angle.cos())
}

/// The exact roll and pitch error that a specific-force residual `delta_f` causes when
/// levelling from `f`: `level(f + Δf) − level(f)` (the exact form behind eq. 4), with the roll
/// difference wrapped into (−π, π].
#[inline]
pub fn level_error<T: RealField + Copy>(f: &Vector3<T>, delta_f: &Vector3<T>) -> Level<T> {
    let a = level(f);
    let b = level(&(f + delta_f));
    let mut droll = b.roll - a.roll;
    let pi = T::pi();
    let two_pi = T::two_pi();
    if droll > pi {
        droll -= two_pi;
    } else if droll <= -pi {
        droll += two_pi;
    }
    Level {
        roll: droll,
        pitch: b.pitch - a.pitch,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn centripetal_matches_matrix_form() {
        let w = Vector3::new(0.3, -1.2, 2.0);
        let r = Vector3::new(0.05, 0.7, -0.2);
        assert_relative_eq!(
            centripetal(&w, &r),
            centripetal_matrix(&w) * r,
            epsilon = 1e-12
        );
    }

    #[test]
    fn centripetal_points_to_the_axis() {
        // spin about z, arm along x: the centripetal acceleration points back to the axis
        let w = Vector3::new(0.0, 0.0, 2.0);
        let r = Vector3::new(1.5, 0.0, 0.0);
        assert_relative_eq!(
            centripetal(&w, &r),
            Vector3::new(-6.0, 0.0, 0.0),
            epsilon = 1e-12
        );
        // the paper's section 1 example: only z rate and acceleration, r along x,
        // the tangential term is on y and equals ω̇ r
        let wd = Vector3::new(0.0, 0.0, 0.4);
        assert_relative_eq!(
            tangential(&wd, &r),
            Vector3::new(0.0, 0.6, 0.0),
            epsilon = 1e-12
        );
    }

    #[test]
    fn transfer_round_trips() {
        let f = Vector3::new(0.1, 0.2, 9.8);
        let w = Vector3::new(0.3, -0.1, 0.2);
        let wd = Vector3::new(-1.0, 0.5, 0.25);
        let r = Vector3::new(0.2, 0.1, -0.3);
        let p = transfer_to_point(&f, &w, &wd, &r);
        assert_relative_eq!(transfer_to_reference(&p, &w, &wd, &r), f, epsilon = 1e-12);
        assert_relative_eq!(p - f, lever_arm_acceleration(&w, &wd, &r), epsilon = 1e-12);
    }

    #[test]
    fn levelling_inverts_rest_specific_force() {
        for &(roll, pitch) in &[(0.0, 0.0), (0.3, -0.2), (-2.5, 1.2), (1.0, -1.4)] {
            let f = specific_force_at_rest(roll, pitch, STANDARD_GRAVITY);
            let l = level(&f);
            assert_relative_eq!(l.roll, roll, epsilon = 1e-12);
            assert_relative_eq!(l.pitch, pitch, epsilon = 1e-12);
            // eq. 3 in the paper's form: asin(f_y / g)
            assert_relative_eq!((f.y / STANDARD_GRAVITY).asin(), pitch, epsilon = 1e-12);
        }
    }

    #[test]
    fn levelling_signs() {
        // nose up (positive pitch about x): the forward accelerometer feels +g sin θ
        let f = specific_force_at_rest(0.0, 0.1_f64, 9.8);
        assert!(f.y > 0.0);
        // right wing down is positive roll about the forward axis: f_x = −g sin γ
        let f = specific_force_at_rest(0.1_f64, 0.0, 9.8);
        assert!(f.x < 0.0);
        assert!(level(&f).roll > 0.0);
    }

    #[test]
    fn attitude_error_is_eq4_linearisation() {
        let g = 9.8_f64;
        let pitch = 0.4;
        let f = specific_force_at_rest(0.0, pitch, g);
        // eq. 4 is the derivative of asin(f_y / g) (eq. 3)
        let df = 1e-6;
        let eq4 = attitude_error(pitch, df, g);
        let asin_diff = ((f.y + df) / g).asin() - (f.y / g).asin();
        assert_relative_eq!(eq4, asin_diff, max_relative = 1e-5);
        // a residual along the attitude change is recovered exactly by level_error
        let f2 = specific_force_at_rest(0.0, pitch + 1e-6, g);
        assert_relative_eq!(level_error(&f, &(f2 - f)).pitch, 1e-6, epsilon = 1e-12);
        // the roll difference is wrapped across ±π
        let f = specific_force_at_rest(3.1, 0.0, g);
        let f2 = specific_force_at_rest(-3.1, 0.0, g);
        let d = level_error(&f, &(f2 - f)).roll;
        assert_relative_eq!(d, 2.0 * std::f64::consts::PI - 6.2, epsilon = 1e-9);
    }

    #[test]
    fn works_in_f32() {
        let w = Vector3::new(0.3_f32, -1.2, 2.0);
        let r = Vector3::new(0.05_f32, 0.7, -0.2);
        assert_relative_eq!(
            centripetal(&w, &r),
            centripetal_matrix(&w) * r,
            epsilon = 1e-5
        );
        let l = level(&specific_force_at_rest(0.2_f32, -0.1, 9.8));
        assert_relative_eq!(l.roll, 0.2, epsilon = 1e-6);
    }
}
