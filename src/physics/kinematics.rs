//! Rigid-body lever-arm kinematics (paper eq. 1–4).
//!
//! Everything here is SI: positions in m, rates in rad/s, angular accelerations in rad/s²,
//! specific force in m/s², angles in rad. All functions are generic over the scalar
//! (`f32` or `f64`) and allocation-free.
//!
//! # Frames and sign conventions
//!
//! Levelling depends on how the body axes are named, so it takes the convention explicitly
//! ([`BodyAxes`]); both conventions mean the same angles: roll about the forward axis
//! (positive right side down), pitch about the right axis (positive nose up).
//!
//! * [`BodyAxes::RightForwardUp`], the paper's frame (eq. 6): `x` right, `y` forward (the
//!   roll axis), `z` up, navigation frame east-north-up. A body at rest pitched by θ and
//!   rolled by γ feels `f = g · [−sin γ cos θ, sin θ, cos γ cos θ]ᵀ`, so that eq. 3 reads
//!   `θ = asin(f_y / g)`, `γ = atan2(−f_x, f_z)`.
//! * [`BodyAxes::ForwardRightDown`], the aerospace convention (FRD body, NED navigation
//!   frame): `x` forward, `y` right, `z` down. At rest `f = g · [sin θ, −sin φ cos θ,
//!   −cos φ cos θ]ᵀ`, so `θ = atan2(f_x, √(f_y² + f_z²))`, `φ = atan2(−f_y, −f_z)`.
//!
//! See [`level`] and [`specific_force_at_rest`].

use nalgebra::{Matrix3, RealField, Vector3};

/// Standard gravity, 9.806 65 m/s² (the value behind "1 g" everywhere in this crate).
///
/// The paper uses g = 9.8 m/s² in eq. 3; the difference (0.07 %) is below every error it
/// reports.
pub const STANDARD_GRAVITY: f64 = 9.806_65;

/// The centripetal term `ω × (ω × r)` of the lever-arm effect (paper eq. 2, first term).
/// Body frame.
///
/// `omega` in rad/s, `r` in m, result in m/s².
#[inline]
pub fn centripetal<T: RealField + Copy>(omega: &Vector3<T>, r: &Vector3<T>) -> Vector3<T> {
    omega.cross(&omega.cross(r))
}

/// The tangential term `ω̇ × r` of the lever-arm effect (paper eq. 2, second term). Body frame.
///
/// `omega_dot` in rad/s², `r` in m, result in m/s².
#[inline]
pub fn tangential<T: RealField + Copy>(omega_dot: &Vector3<T>, r: &Vector3<T>) -> Vector3<T> {
    omega_dot.cross(r)
}

/// The whole lever-arm disturbance `δf = ω × (ω × r) + ω̇ × r` (paper eq. 2). Body frame.
#[inline]
pub fn lever_arm_acceleration<T: RealField + Copy>(
    omega: &Vector3<T>,
    omega_dot: &Vector3<T>,
    r: &Vector3<T>,
) -> Vector3<T> {
    centripetal(omega, r) + tangential(omega_dot, r)
}

/// Specific force at a point `P` at lever arm `r` from the reference point (paper eq. 1):
/// `f_P = f_ref + ω × (ω × r) + ω̇ × r`. Body frame.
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
/// the inverse of [`transfer_to_point`], `f_ref = f_P − ω × (ω × r) − ω̇ × r`. Body frame.
#[inline]
pub fn transfer_to_reference<T: RealField + Copy>(
    f_p: &Vector3<T>,
    omega: &Vector3<T>,
    omega_dot: &Vector3<T>,
    r: &Vector3<T>,
) -> Vector3<T> {
    f_p - lever_arm_acceleration(omega, omega_dot, r)
}

/// The centripetal matrix `W(ω) = ω ωᵀ − |ω|² I`, so that `ω × (ω × r) = W(ω) r` (the
/// matrix behind the measurement model (*), `docs/model.md`).
/// Any frame; in the crate, the body frame.
#[inline]
pub fn centripetal_matrix<T: RealField + Copy>(omega: &Vector3<T>) -> Matrix3<T> {
    omega * omega.transpose() - Matrix3::identity() * omega.norm_squared()
}

/// The skew-symmetric cross-product matrix `[v]×`, so that `[v]× x = v × x`.
/// Any frame; in the crate, the body frame.
#[inline]
pub fn skew<T: RealField + Copy>(v: &Vector3<T>) -> Matrix3<T> {
    v.cross_matrix()
}

/// How the body axes are named, for levelling (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
#[non_exhaustive]
pub enum BodyAxes {
    /// The paper's frame (eq. 6): `x` right, `y` forward, `z` up.
    RightForwardUp,
    /// The aerospace FRD frame: `x` forward, `y` right, `z` down (with a NED navigation
    /// frame).
    ForwardRightDown,
}

impl BodyAxes {
    /// The components of `f` along (forward, right, up).
    #[inline]
    fn forward_right_up<T: RealField + Copy>(self, f: &Vector3<T>) -> (T, T, T) {
        match self {
            BodyAxes::RightForwardUp => (f.y, f.x, f.z),
            BodyAxes::ForwardRightDown => (f.x, f.y, -f.z),
        }
    }

    /// The vector with components (forward, right, up) in this convention.
    #[inline]
    fn compose<T: RealField + Copy>(self, fwd: T, right: T, up: T) -> Vector3<T> {
        match self {
            BodyAxes::RightForwardUp => Vector3::new(right, fwd, up),
            BodyAxes::ForwardRightDown => Vector3::new(fwd, right, -up),
        }
    }
}

/// Roll and pitch from levelling (paper eq. 3), in rad.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Level<T> {
    /// Roll about the forward axis (positive right side down), rad, in (−π, π]. The paper's
    /// γ about `y`; the aerospace φ about `x`.
    pub roll: T,
    /// Pitch about the right axis (positive nose up), rad, in [−π/2, π/2]. The paper's θ
    /// about `x`; the aerospace θ about `y`.
    pub pitch: T,
}

/// Levelling: roll and pitch from the specific force `f` felt at rest, with the body axes
/// named as `axes` says (paper eq. 3; module docs). Body frame.
///
/// `pitch = atan2(f_fwd, √(f_right² + f_up²))` (which is `asin(f_y / g)` when `|f| = g` in the
/// paper's frame, eq. 3) and `roll = atan2(−f_right, f_up)`. The magnitude of `f` does not
/// matter, so neither does the value of g. A specific force of zero length gives zero angles.
///
/// ```
/// use leverarm::kinematics::{BodyAxes, level, specific_force_at_rest};
/// for axes in [BodyAxes::RightForwardUp, BodyAxes::ForwardRightDown] {
///     let f = specific_force_at_rest(0.2_f64, -0.1, 9.8, axes);
///     let l = level(&f, axes);
///     assert!((l.roll - 0.2).abs() < 1e-12 && (l.pitch + 0.1).abs() < 1e-12);
/// }
/// ```
#[inline]
pub fn level<T: RealField + Copy>(f: &Vector3<T>, axes: BodyAxes) -> Level<T> {
    let (fwd, right, up) = axes.forward_right_up(f);
    let horizontal = (right * right + up * up).sqrt();
    Level {
        roll: (-right).atan2(up),
        pitch: fwd.atan2(horizontal),
    }
}

/// The specific force a body at rest feels when pitched by `pitch` and rolled by `roll`
/// (rad) under gravity `g` (m/s²), in the body axes `axes`: (forward, right, up) components
/// `g · [sin θ, −sin γ cos θ, cos γ cos θ]`. The inverse of [`level`].
#[inline]
pub fn specific_force_at_rest<T: RealField + Copy>(
    roll: T,
    pitch: T,
    g: T,
    axes: BodyAxes,
) -> Vector3<T> {
    axes.compose(
        pitch.sin() * g,
        -roll.sin() * pitch.cos() * g,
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
/// levelling from `f` (body axes `axes`): `level(f + Δf) − level(f)` (the exact form behind
/// eq. 4), with the roll difference wrapped into (−π, π]. Body frame.
#[inline]
pub fn level_error<T: RealField + Copy>(
    f: &Vector3<T>,
    delta_f: &Vector3<T>,
    axes: BodyAxes,
) -> Level<T> {
    let a = level(f, axes);
    let b = level(&(f + delta_f), axes);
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

    const PAPER: BodyAxes = BodyAxes::RightForwardUp;
    const FRD: BodyAxes = BodyAxes::ForwardRightDown;

    #[test]
    fn levelling_inverts_rest_specific_force() {
        for axes in [PAPER, FRD] {
            for &(roll, pitch) in &[(0.0, 0.0), (0.3, -0.2), (-2.5, 1.2), (1.0, -1.4)] {
                let f = specific_force_at_rest(roll, pitch, STANDARD_GRAVITY, axes);
                let l = level(&f, axes);
                assert_relative_eq!(l.roll, roll, epsilon = 1e-12);
                assert_relative_eq!(l.pitch, pitch, epsilon = 1e-12);
            }
        }
        // eq. 3 in the paper's form: asin(f_y / g)
        let f = specific_force_at_rest(0.3, -0.2, STANDARD_GRAVITY, PAPER);
        assert_relative_eq!((f.y / STANDARD_GRAVITY).asin(), -0.2, epsilon = 1e-12);
    }

    #[test]
    fn levelling_signs_in_the_paper_frame() {
        // nose up (positive pitch about x): the forward (y) accelerometer feels +g sin θ
        let f = specific_force_at_rest(0.0, 0.1_f64, 9.8, PAPER);
        assert!(f.y > 0.0);
        // right side down is positive roll about the forward axis: f_x = −g sin γ
        let f = specific_force_at_rest(0.1_f64, 0.0, 9.8, PAPER);
        assert!(f.x < 0.0);
        assert!(level(&f, PAPER).roll > 0.0);
        // level: z up feels +g
        assert_relative_eq!(
            specific_force_at_rest(0.0, 0.0, 9.8, PAPER),
            Vector3::new(0.0, 0.0, 9.8)
        );
    }

    #[test]
    fn levelling_signs_in_frd() {
        // FRD at rest and level: the accelerometer reads −g on z (down)
        let f = specific_force_at_rest(0.0, 0.0, 9.8_f64, FRD);
        assert_relative_eq!(f, Vector3::new(0.0, 0.0, -9.8));
        // nose up: the forward (x) accelerometer feels +g sin θ
        let f = specific_force_at_rest(0.0, 0.1_f64, 9.8, FRD);
        assert!(f.x > 0.0);
        assert_relative_eq!(level(&f, FRD).pitch, 0.1, epsilon = 1e-12);
        // right wing down (positive φ about x): the right (y) accelerometer feels −g sin φ
        let f = specific_force_at_rest(0.1_f64, 0.0, 9.8, FRD);
        assert!(f.y < 0.0);
        assert_relative_eq!(level(&f, FRD).roll, 0.1, epsilon = 1e-12);
        // a NED/FRD reading levelled with the paper's convention gives other angles: the
        // convention is not a detail
        let wrong = level(&f, PAPER);
        assert!((wrong.roll - 0.1).abs() > 1.0);
    }

    #[test]
    fn attitude_error_is_eq4_linearisation() {
        let g = 9.8_f64;
        let pitch = 0.4;
        let f = specific_force_at_rest(0.0, pitch, g, PAPER);
        // eq. 4 is the derivative of asin(f_y / g) (eq. 3)
        let df = 1e-6;
        let eq4 = attitude_error(pitch, df, g);
        let asin_diff = ((f.y + df) / g).asin() - (f.y / g).asin();
        assert_relative_eq!(eq4, asin_diff, max_relative = 1e-5);
        // a residual along the attitude change is recovered exactly by level_error
        let f2 = specific_force_at_rest(0.0, pitch + 1e-6, g, PAPER);
        assert_relative_eq!(
            level_error(&f, &(f2 - f), PAPER).pitch,
            1e-6,
            epsilon = 1e-12
        );
        // the roll difference is wrapped across ±π
        let f = specific_force_at_rest(3.1, 0.0, g, PAPER);
        let f2 = specific_force_at_rest(-3.1, 0.0, g, PAPER);
        let d = level_error(&f, &(f2 - f), PAPER).roll;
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
        let l = level(&specific_force_at_rest(0.2_f32, -0.1, 9.8, FRD), FRD);
        assert_relative_eq!(l.roll, 0.2, epsilon = 1e-6);
    }
}
