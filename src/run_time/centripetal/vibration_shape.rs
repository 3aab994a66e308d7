//! The angular-frequency threshold Ω\* of the paper's improved method (its lost section 3.1,
//! reconstructed; derivation in `docs/threshold.md`).
//!
//! For a vibration of fixed shape, the DC residual of low-pass filtering grows like Ω² and
//! that of mechanical compensation with a gyro error at most like Ω, so there is a frequency
//! above which mechanical (+ low-pass) is the better choice. With the DC moments written per
//! unit frequency, `Σ = Ω² S` and `m = Ω μ` ([`VibrationShape`]), the two residuals of
//! `docs/model.md` ("Rectification residuals") are
//!
//! ```text
//! e_L(Ω) = Ω² (S − tr S I) r                         |e_L| = a Ω²
//! e_M(Ω) = −Ω B(μ, Δω) r − W(Δω) r                   |e_M| ≤ b Ω + c
//! B(μ, Δω) = μ Δωᵀ + Δω μᵀ − 2 (μ·Δω) I,   W(Δω) = Δω Δωᵀ − |Δω|² I
//! a = |(S − tr S I) r|,   b = |B(μ, Δω) r|,   c = |W(Δω) r|
//! ```
//!
//! Equating `a Ω² = b Ω + c` (the triangle bound of `|e_M|`, exact when the two mechanical
//! vectors are parallel) gives the quadratic's positive root
//!
//! ```text
//! Ω* = (b + √(b² + 4 a c)) / (2 a)
//! ```
//!
//! ([`ResidualCoefficients::threshold`]). With the small-angle moments of eq. 7–8 (the paper's
//! vibration of eq. 5: `S = diag(θ_m²/2, γ_m²/2, 3 θ_m² γ_m²/8)`, `μ = (0, 0, θ_m γ_m / 2)`)
//! this is closed form in the amplitudes ([`VibrationShape::small_angle`],
//! [`closed_form_threshold`]). Squaring the exact norms instead gives a quartic,
//! `a² Ω⁴ − b² Ω² − 2 (bᵥ·cᵥ) Ω − c² = 0`, whose largest root the design-time
//! `rectification::ThresholdProblem::numeric` finds with the exact moments of eq. 6 from
//! [`AngularVibration::rate_moments`]. With the
//! exact moments the quadratic's root is never below the quartic's; with the small-angle
//! moments it is within 1 % of it for the paper's cases (0.07–0.7 % for r along x). The
//! magnitude of `r` cancels: only its direction matters.

use crate::motion::{AngularVibration, RateMoments};
use nalgebra::{Matrix3, RealField, Vector3};

/// The DC moments of a vibration per unit angular frequency: `S = Σ / Ω²` (rad²) and
/// `μ = m / Ω` (rad), which for the vibration of eq. 5 depend on the amplitudes only.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VibrationShape<T: RealField + Copy> {
    /// `S = ⟨ω ωᵀ⟩ / Ω²`, rad².
    pub second_moment: Matrix3<T>,
    /// `μ = ⟨ω⟩ / Ω`, rad. Body frame.
    pub mean: Vector3<T>,
}

impl<T: RealField + Copy> VibrationShape<T> {
    /// The small-angle shape of the vibration of eq. 5 (rate of eq. 7, DC of eq. 8):
    /// `S = diag(θ_m²/2, γ_m²/2, 3 θ_m² γ_m²/8)`, `μ = (0, 0, θ_m γ_m / 2)`; amplitudes in
    /// rad.
    pub fn small_angle(pitch_amplitude: T, roll_amplitude: T) -> Self {
        let two = T::one() + T::one();
        let eight: T = nalgebra::convert(8.0);
        let three: T = nalgebra::convert(3.0);
        let t2 = pitch_amplitude * pitch_amplitude;
        let g2 = roll_amplitude * roll_amplitude;
        Self {
            second_moment: Matrix3::from_diagonal(&Vector3::new(
                t2 / two,
                g2 / two,
                three * t2 * g2 / eight,
            )),
            mean: Vector3::new(T::zero(), T::zero(), pitch_amplitude * roll_amplitude / two),
        }
    }

    /// The residual coefficients `a`, `b`, `c` (module docs) for lever arm `r` (m) and gyro
    /// error `Δω` (rad/s).
    pub fn coefficients(
        &self,
        lever_arm: &Vector3<T>,
        gyro_error: &Vector3<T>,
    ) -> ResidualCoefficients<T> {
        ResidualCoefficients {
            low_pass: self.low_pass_norm(lever_arm),
            mechanical_linear: self.mechanical_linear(lever_arm, gyro_error),
            mechanical_constant: mechanical_constant(lever_arm, gyro_error),
        }
    }

    /// `a = |(S − tr S I) r|`.
    pub(crate) fn low_pass_norm(&self, r: &Vector3<T>) -> T {
        (self.second_moment * r - r * self.second_moment.trace()).norm()
    }

    /// `b = |B(μ, Δω) r| = |μ (Δω·r) + Δω (μ·r) − 2 (μ·Δω) r|`.
    pub(crate) fn mechanical_linear(&self, r: &Vector3<T>, dw: &Vector3<T>) -> T {
        self.mechanical_linear_vector(r, dw).norm()
    }

    /// `b⃗ = B(μ, Δω) r`.
    pub(crate) fn mechanical_linear_vector(&self, r: &Vector3<T>, dw: &Vector3<T>) -> Vector3<T> {
        let two = T::one() + T::one();
        let mu = &self.mean;
        mu * dw.dot(r) + dw * mu.dot(r) - r * (two * mu.dot(dw))
    }

    /// The threshold from the exact residual norms (rad/s): the largest root of the quartic
    /// `a² Ω⁴ − |Ω b⃗ + c⃗|² = 0` (module docs) for lever arm `r` (m) and gyro error `Δω`
    /// (rad/s), i.e. the frequency above which a vibration of this shape leaves a smaller DC
    /// residual with mechanical compensation than with low-pass filtering.
    ///
    /// Newton's method from the closed form ([`ResidualCoefficients::threshold`], never below
    /// the root), safeguarded by bisection. `None` when `a = 0` (low-pass leaves nothing);
    /// `Some(0)` when `b⃗ = c⃗ = 0`. With [`Self::exact`] this is
    /// [`ThresholdProblem::numeric`](crate::rectification::ThresholdProblem::numeric) (the exact moments of eq. 6 scale exactly with Ω).
    pub fn exact_norm_threshold(
        &self,
        lever_arm: &Vector3<T>,
        gyro_error: &Vector3<T>,
    ) -> Option<T> {
        let r = lever_arm;
        largest_root(
            self.low_pass_norm(r),
            &self.mechanical_linear_vector(r, gyro_error),
            &(gyro_error * gyro_error.dot(r) - r * gyro_error.norm_squared()),
        )
    }
}

/// The largest root of `a² Ω⁴ − |Ω b⃗ + c⃗|²` (Ω ≥ 0): Newton from the triangle bound
/// `(|b⃗| + √(|b⃗|² + 4a|c⃗|)) / (2a)`, where the quartic is ≥ 0 and above every root, kept in
/// a bracket `[lo, hi]` with bisection as the fallback. `None` when `a = 0`.
pub(crate) fn largest_root<T: RealField + Copy>(
    a: T,
    bv: &Vector3<T>,
    cv: &Vector3<T>,
) -> Option<T> {
    let (b2, bc, c2) = (bv.norm_squared(), bv.dot(cv), cv.norm_squared());
    let closed = ResidualCoefficients {
        low_pass: a,
        mechanical_linear: b2.sqrt(),
        mechanical_constant: c2.sqrt(),
    }
    .threshold()?;
    let two = T::one() + T::one();
    let four = two + two;
    let a2 = a * a;
    let f = |w: T| a2 * w * w * w * w - b2 * w * w - two * bc * w - c2;
    let df = |w: T| four * a2 * w * w * w - two * b2 * w - two * bc;
    // f(0) = −|c⃗|² ≤ 0 ≤ f(closed): the largest root is in [lo, hi]
    let (mut lo, mut hi) = (T::zero(), closed);
    let mut w = closed;
    for _ in 0..64 {
        let fw = f(w);
        if fw >= T::zero() {
            hi = w;
        } else {
            lo = w;
        }
        let d = df(w);
        let mut next = if d > T::zero() { w - fw / d } else { w };
        if !(next > lo && next < hi) {
            next = (lo + hi) / two;
        }
        if next == w || hi - lo <= T::default_epsilon() * hi {
            break;
        }
        w = next;
    }
    Some(hi)
}

/// `c = |W(Δω) r| = |Δω (Δω·r) − |Δω|² r|`.
pub(crate) fn mechanical_constant<T: RealField + Copy>(r: &Vector3<T>, dw: &Vector3<T>) -> T {
    (dw * dw.dot(r) - r * dw.norm_squared()).norm()
}

impl VibrationShape<f64> {
    /// The exact shape of the vibration of eq. 5–6, from
    /// [`AngularVibration::rate_moments`] at Ω = 1 (the rate of eq. 6 is proportional to Ω at
    /// fixed phase, so `S` and `μ` do not depend on Ω). Amplitudes in rad.
    pub fn exact(pitch_amplitude: f64, roll_amplitude: f64) -> Self {
        let m = AngularVibration {
            pitch_amplitude,
            roll_amplitude,
            angular_frequency: 1.0,
        }
        .rate_moments();
        Self {
            second_moment: m.second_moment,
            mean: m.mean,
        }
    }

    /// The moments at angular frequency Ω (rad/s): `Σ = Ω² S`, `m = Ω μ`.
    pub fn moments(&self, angular_frequency: f64) -> RateMoments {
        RateMoments {
            mean: self.mean * angular_frequency,
            second_moment: self.second_moment * (angular_frequency * angular_frequency),
        }
    }
}

/// The coefficients of the two residual norms as functions of Ω:
/// `|e_L| = a Ω²` and `|e_M| ≤ b Ω + c` (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ResidualCoefficients<T> {
    /// `a = |(S − tr S I) r|`, m (times rad²).
    pub low_pass: T,
    /// `b = |B(μ, Δω) r|`, m·rad²/s.
    pub mechanical_linear: T,
    /// `c = |W(Δω) r|`, m·rad²/s².
    pub mechanical_constant: T,
}

impl<T: RealField + Copy> ResidualCoefficients<T> {
    /// The threshold `Ω* = (b + √(b² + 4ac)) / (2a)` (rad/s), where `a Ω² = b Ω + c`.
    ///
    /// `None` when `a = 0` (low-pass leaves no residual at any frequency: never switch);
    /// `Some(0)` when `b = c = 0` (a perfect gyro: mechanical is exact at every frequency).
    pub fn threshold(&self) -> Option<T> {
        let (a, b, c) = (
            self.low_pass,
            self.mechanical_linear,
            self.mechanical_constant,
        );
        if a <= T::zero() {
            return None;
        }
        let two = T::one() + T::one();
        let four = two + two;
        Some((b + (b * b + four * a * c).sqrt()) / (two * a))
    }

    /// `|e_L(Ω)| = a Ω²`, m/s².
    pub fn low_pass_norm(&self, angular_frequency: T) -> T {
        self.low_pass * angular_frequency * angular_frequency
    }

    /// The bound `b Ω + c ≥ |e_M(Ω)|`, m/s².
    pub fn mechanical_bound(&self, angular_frequency: T) -> T {
        self.mechanical_linear * angular_frequency + self.mechanical_constant
    }
}

/// The closed-form threshold Ω\* (rad/s) for a vibration `shape`, lever arm `r` (m) and gyro
/// error `Δω` (rad/s): [`VibrationShape::coefficients`] then
/// [`ResidualCoefficients::threshold`]. With [`VibrationShape::small_angle`] this is the
/// closed form in the amplitudes of eq. 5.
pub fn closed_form_threshold<T: RealField + Copy>(
    shape: &VibrationShape<T>,
    lever_arm: &Vector3<T>,
    gyro_error: &Vector3<T>,
) -> Option<T> {
    shape.coefficients(lever_arm, gyro_error).threshold()
}

/// The vertices of the box `|Δω_i| ≤ bound_i` up to an overall sign (the residual norms are
/// even in a joint sign flip of Δω: `b` is odd, `c` even).
pub(crate) fn sign_vertices<T: RealField + Copy>(bound: &Vector3<T>) -> [Vector3<T>; 4] {
    let (x, y, z) = (bound.x, bound.y, bound.z);
    [
        Vector3::new(x, y, z),
        Vector3::new(x, y, -z),
        Vector3::new(x, -y, z),
        Vector3::new(-x, y, z),
    ]
}

/// The threshold for a gyro error known only by a per-axis bound `|Δω_i| ≤ bound_i` (rad/s):
/// the largest closed-form threshold over the sign patterns (vertices of the box), i.e. the
/// frequency above which mechanical compensation is better whatever the signs of the errors.
/// (At run time [`super::FrequencyThreshold`] compares the general residuals of the measured
/// moments instead.)
pub fn worst_sign_threshold<T: RealField + Copy>(
    shape: &VibrationShape<T>,
    lever_arm: &Vector3<T>,
    gyro_error_bound: &Vector3<T>,
) -> Option<T> {
    let mut worst: Option<T> = None;
    for v in sign_vertices(&gyro_error_bound.abs()) {
        let t = closed_form_threshold(shape, lever_arm, &v)?;
        worst = Some(match worst {
            Some(w) if w >= t => w,
            _ => t,
        });
    }
    worst
}
