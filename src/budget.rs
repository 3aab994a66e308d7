//! Analytic error propagation and error budgets for any layout and mode (DESIGN.md §1, paper
//! eq. 11, 25, 27).
//!
//! Every designed estimator is linear, `x̂ = K (A − C w(ω_g))` (with `C w` absent gyro-free),
//! so its errors propagate in closed form:
//!
//! * accelerometer white noise `R = diag(σ_i²)`: `Cov(ω̂̇) = K R Kᵀ` ([`wdot_covariance`]);
//! * accelerometer biases `b`: `Δω̇ = K b` ([`bias_effect`]; eq. 25 is this for config 1);
//! * a gyro error `Δω` (gyro-aided): `∂ω̂̇/∂ω = −K J(ω)` with the rows
//!   `J_i = (ω·l_i) u_iᵀ + (ω·u_i) l_iᵀ − 2 (u_i·l_i) ωᵀ` ([`gyro_sensitivity`]), and the exact
//!   error `−K [c(ω + Δω) − c(ω)]` ([`gyro_induced_error`]; eq. 27 is this for config 2);
//! * the tangential-acceleration error at lever arm `r`: `δ(ω̇ × r) = −[r]× δω̇`
//!   ([`tangential_error_covariance`]);
//! * the differentiation baseline: `2Q/ΔT²` (eq. 11, [`differentiation_variance`]);
//! * the Cramér–Rao bound of the linear-Gaussian model ([`cramer_rao_bound`]), computed
//!   independently from the Fisher information. The WLS/BLUE estimators attain it: gyro-aided
//!   for the model with ω known; gyro-free for the model in which `f` and the six centripetal
//!   products `w` are free parameters. (The true gyro-free model ties `w` to three rates,
//!   `w = w(ω)`, a nonlinear constraint that a linear estimator does not exploit; its bound
//!   can be lower.)

use crate::error::{Mode, SolveError};
use crate::model::{gyro_jacobian_row, reading};
use crate::solve::Design;
use faer::Mat;
use nalgebra::{DMatrix, Matrix3, Vector3};

fn check_len(what: &'static str, got: usize, expected: usize) -> Result<(), SolveError> {
    if got == expected {
        Ok(())
    } else {
        Err(SolveError::BatchShape {
            field: what,
            expected,
            got,
        })
    }
}

fn check_finite(name: &'static str, v: &[f64]) -> Result<(), SolveError> {
    match v.iter().find(|x| !x.is_finite()) {
        Some(&value) => Err(SolveError::InvalidParameter { name, value }),
        None => Ok(()),
    }
}

/// `K diag(v) Kᵀ` for the ω̇ gain of `design`.
fn sandwich(k: &DMatrix<f64>, variances: &[f64]) -> Matrix3<f64> {
    let mut out = Matrix3::zeros();
    for (i, &v) in variances.iter().enumerate() {
        let c = Vector3::new(k[(0, i)], k[(1, i)], k[(2, i)]);
        out += c * c.transpose() * v;
    }
    out
}

/// ω̇ covariance from the accelerometer white noise the design was weighted for,
/// `K R Kᵀ` (rad²/s⁴).
pub fn wdot_covariance(design: &Design) -> Matrix3<f64> {
    let var: Vec<f64> = design.noise_std().iter().map(|s| s * s).collect();
    sandwich(&design.estimator().wdot_gain(), &var)
}

/// ω̇ covariance `K R' Kᵀ` when the true noise stds (m/s²) differ from the design weights.
///
/// # Errors
/// [`SolveError::BatchShape`] when `noise_std` does not have one entry per sensor,
/// [`SolveError::InvalidParameter`] for a non-finite entry.
pub fn wdot_covariance_with(
    design: &Design,
    noise_std: &[f64],
) -> Result<Matrix3<f64>, SolveError> {
    check_len(
        "noise_std (one per sensor)",
        noise_std.len(),
        design.sensors().len(),
    )?;
    check_finite("noise_std", noise_std)?;
    let var: Vec<f64> = noise_std.iter().map(|s| s * s).collect();
    Ok(sandwich(&design.estimator().wdot_gain(), &var))
}

/// Specific-force covariance `K_f R K_fᵀ` (m²/s⁴), gyro-aided only.
pub fn force_covariance(design: &Design) -> Option<Matrix3<f64>> {
    let var: Vec<f64> = design.noise_std().iter().map(|s| s * s).collect();
    design.estimator().force_gain().map(|k| sandwich(&k, &var))
}

/// The ω̇ error that constant accelerometer biases `b` (m/s², one per sensor) cause:
/// `K b` (eq. 25 for configuration 1, the first term of eq. 27 for configuration 2).
///
/// # Errors
/// [`SolveError::BatchShape`] or [`SolveError::InvalidParameter`] as for
/// [`wdot_covariance_with`].
pub fn bias_effect(design: &Design, biases: &[f64]) -> Result<Vector3<f64>, SolveError> {
    check_len(
        "biases (one per sensor)",
        biases.len(),
        design.sensors().len(),
    )?;
    check_finite("biases", biases)?;
    let k = design.estimator().wdot_gain();
    Ok(Vector3::from_fn(|r, _| {
        (0..biases.len()).map(|i| k[(r, i)] * biases[i]).sum()
    }))
}

/// The ω̇ covariance when every sensor has a random constant bias of std `bias_std` (m/s²):
/// `σ_b² K Kᵀ` — the spread, over a population of units, of the constant error of
/// [`bias_effect`].
pub fn bias_covariance(design: &Design, bias_std: f64) -> Matrix3<f64> {
    let var = vec![bias_std * bias_std; design.sensors().len()];
    sandwich(&design.estimator().wdot_gain(), &var)
}

/// `∂ω̂̇/∂ω_gyro = −K J(ω)` at the rate `omega` (rad/s), 3×3 (s⁻¹); zero gyro-free, where
/// the gyro is not used.
pub fn gyro_sensitivity(design: &Design, omega: &Vector3<f64>) -> Matrix3<f64> {
    if design.mode() == Mode::GyroFree {
        return Matrix3::zeros();
    }
    let k = design.estimator().wdot_gain();
    let mut out = Matrix3::zeros();
    for (i, s) in design.sensors().iter().enumerate() {
        let kc = Vector3::new(k[(0, i)], k[(1, i)], k[(2, i)]);
        out -= kc * gyro_jacobian_row(s, omega).transpose();
    }
    out
}

/// The exact ω̇ error (rad/s²) that a gyro error `delta_omega` causes at the true rate
/// `omega` (both rad/s): `−K [c(ω + Δω) − c(ω)]`, with `c_i(ω) = u_iᵀ W(ω) l_i`. It is
/// quadratic in `Δω`: the linear part is [`gyro_sensitivity`]` · Δω`. Zero gyro-free.
pub fn gyro_induced_error(
    design: &Design,
    omega: &Vector3<f64>,
    delta_omega: &Vector3<f64>,
) -> Vector3<f64> {
    if design.mode() == Mode::GyroFree {
        return Vector3::zeros();
    }
    let k = design.estimator().wdot_gain();
    let z = Vector3::zeros();
    let wg = omega + delta_omega;
    let mut out = Vector3::zeros();
    for (i, s) in design.sensors().iter().enumerate() {
        let dc = reading(s, &z, &wg, &z) - reading(s, &z, omega, &z);
        out -= Vector3::new(k[(0, i)], k[(1, i)], k[(2, i)]) * dc;
    }
    out
}

/// The mean square per axis (rad²/s⁴) of the ω̇ error that the gyro causes over a
/// trajectory's true rates `rates` (rad/s): `⟨g(ω)² + σ_g² |∂g/∂ω (ω + Δω)|²⟩`, with `g` the
/// exact error of the constant gyro error `gyro_error` ([`gyro_induced_error`]) and the
/// second term the gyro's white noise of std `gyro_noise_std` (rad/s per sample) through the
/// sensitivity ([`gyro_sensitivity`]) at the measured rate, to first order in `σ_g` (the
/// neglected term is `O(σ_g⁴)`). This is the gyro part of eq. 27 averaged over a run, e.g.
/// configuration 2 over the paper's ramps or vibration; add the bias part
/// ([`bias_covariance`]) for the whole budget. Zero gyro-free, and for no rates.
pub fn gyro_mean_square_error(
    design: &Design,
    rates: impl IntoIterator<Item = Vector3<f64>>,
    gyro_error: &Vector3<f64>,
    gyro_noise_std: f64,
) -> Vector3<f64> {
    let (mut sum, mut n) = (Vector3::zeros(), 0.0);
    let var = gyro_noise_std * gyro_noise_std;
    for w in rates {
        let g = gyro_induced_error(design, &w, gyro_error);
        let s = gyro_sensitivity(design, &(w + gyro_error));
        for axis in 0..3 {
            sum[axis] += g[axis] * g[axis] + var * s.row(axis).norm_squared();
        }
        n += 1.0;
    }
    if n > 0.0 { sum / n } else { sum }
}

/// Covariance (m²/s⁴) of the tangential-acceleration error `δω̇ × r` at lever arm `r` (m),
/// from an ω̇ covariance: `[r]× Cov [r]×ᵀ`.
pub fn tangential_error_covariance(
    wdot_covariance: &Matrix3<f64>,
    r: &Vector3<f64>,
) -> Matrix3<f64> {
    let s = r.cross_matrix();
    s * wdot_covariance * s.transpose()
}

/// Variance of ω̇ by first differences of a gyro with white noise of std `gyro_noise_std`
/// (rad/s, per sample) at interval `dt` (s): `2Q/ΔT²` with `Q = σ²` (eq. 11), rad²/s⁴.
///
/// # Errors
/// [`SolveError::InvalidParameter`] for a non-positive or non-finite `dt`, or a negative or
/// non-finite std.
pub fn differentiation_variance(gyro_noise_std: f64, dt: f64) -> Result<f64, SolveError> {
    if !(dt.is_finite() && dt > 0.0) {
        return Err(SolveError::InvalidParameter {
            name: "dt",
            value: dt,
        });
    }
    if !(gyro_noise_std.is_finite() && gyro_noise_std >= 0.0) {
        return Err(SolveError::InvalidParameter {
            name: "gyro noise std",
            value: gyro_noise_std,
        });
    }
    Ok(2.0 * gyro_noise_std * gyro_noise_std / (dt * dt))
}

/// The Cramér–Rao bound on ω̇ (rad²/s⁴) of the linear-Gaussian model the design solves,
/// computed from the Fisher information `J = M̃ᵀ M̃` of the whitened full design
/// (`M = [F C T]` gyro-free, `[F T]` gyro-aided) as the inverse of the Schur complement
/// `J_ωω − J_ωn J_nn⁺ J_nω` (the nuisance block may be singular: configuration 1 has
/// rank `[F C]` = 3 of 9). Independent of the estimator's own factorisation.
///
/// # Errors
/// [`SolveError::Factorization`] when the eigen-decomposition fails or the Schur complement
/// is singular.
pub fn cramer_rao_bound(design: &Design) -> Result<Matrix3<f64>, SolveError> {
    let reg = design.regressor();
    let n = reg.sensors();
    let nuis_cols = if design.mode() == Mode::GyroFree {
        9
    } else {
        3
    };
    let w: Vec<f64> = design.noise_std().iter().map(|s| 1.0 / s).collect();
    let m = Mat::<f64>::from_fn(n, nuis_cols + 3, |i, j| {
        let v = if j < 3 {
            reg.force[(i, j)]
        } else if j < nuis_cols {
            reg.centripetal[(i, j - 3)]
        } else {
            reg.tangential[(i, j - nuis_cols)]
        };
        v * w[i]
    });
    let fim = m.transpose() * &m;
    let jnn = fim.submatrix(0, 0, nuis_cols, nuis_cols).to_owned();
    let jnw = fim.submatrix(0, nuis_cols, nuis_cols, 3).to_owned();
    let jww = fim.submatrix(nuis_cols, nuis_cols, 3, 3).to_owned();
    // J_nn⁺ by eigen-decomposition, eigenvalues below tol·λ_max treated as zero
    let evd = jnn
        .self_adjoint_eigen(faer::Side::Lower)
        .map_err(|_| SolveError::Factorization)?;
    let (vals, vecs) = (evd.S().column_vector(), evd.U());
    let lmax = (0..nuis_cols).map(|i| vals[i].abs()).fold(0.0, f64::max);
    let tol = design.observability().rank_tolerance;
    // the FIM squares singular values, so the eigenvalue tolerance is the square
    let cut = lmax * tol * tol.sqrt();
    let mut pinv = Mat::<f64>::zeros(nuis_cols, nuis_cols);
    for k in 0..nuis_cols {
        if vals[k] > cut {
            for i in 0..nuis_cols {
                for j in 0..nuis_cols {
                    pinv[(i, j)] += vecs[(i, k)] * vecs[(j, k)] / vals[k];
                }
            }
        }
    }
    let schur = &jww - jnw.transpose() * &pinv * &jnw;
    let s = Matrix3::from_fn(|i, j| schur[(i, j)]);
    s.try_inverse().ok_or(SolveError::Factorization)
}

/// What to include in an [`ErrorBudget`] besides the accelerometer noise.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BudgetInputs {
    /// The true rate ω (rad/s) at which to evaluate the gyro terms (default zero).
    pub omega: Vector3<f64>,
    /// A gyro error Δω (rad/s) whose ω̇ effect to report.
    pub gyro_error: Option<Vector3<f64>>,
    /// A lever arm r (m) at which to report the tangential-acceleration error.
    pub lever_arm: Option<Vector3<f64>>,
    /// The differentiation baseline: sample interval ΔT (s) and gyro white-noise std per
    /// sample (rad/s).
    pub differentiation: Option<(f64, f64)>,
    /// A per-sensor random constant bias std (m/s²) whose ω̇ spread to report.
    pub accel_bias_std: Option<f64>,
}

/// An error budget for one design (see the module docs for each term).
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct ErrorBudget {
    /// The mode of the design.
    pub mode: Mode,
    /// Number of sensors.
    pub sensors: usize,
    /// `K R Kᵀ`, rad²/s⁴.
    pub wdot_covariance: Matrix3<f64>,
    /// Square roots of its diagonal, rad/s².
    pub wdot_std: Vector3<f64>,
    /// Specific-force covariance (gyro-aided), m²/s⁴.
    pub force_covariance: Option<Matrix3<f64>>,
    /// `−K J(ω)` at [`BudgetInputs::omega`], s⁻¹ (zero gyro-free).
    pub gyro_sensitivity: Matrix3<f64>,
    /// The exact ω̇ error of [`BudgetInputs::gyro_error`], rad/s² (zero without one).
    pub gyro_induced_wdot_error: Vector3<f64>,
    /// Std of the tangential-acceleration error at [`BudgetInputs::lever_arm`], m/s².
    pub tangential_error_std: Option<Vector3<f64>>,
    /// `√(2Q)/ΔT` of the differentiation baseline, rad/s², per axis.
    pub differentiation_wdot_std: Option<f64>,
    /// Std of ω̇ over random constant biases of [`BudgetInputs::accel_bias_std`], rad/s².
    pub bias_wdot_std: Option<Vector3<f64>>,
    /// Square roots of the Cramér–Rao bound's diagonal, rad/s².
    pub crb_wdot_std: Vector3<f64>,
    /// Whether `K R Kᵀ` equals the Cramér–Rao bound (to 1e-6 relative).
    pub attains_crb: bool,
}

fn sqrt_diag(m: &Matrix3<f64>) -> Vector3<f64> {
    Vector3::new(
        m[(0, 0)].max(0.0).sqrt(),
        m[(1, 1)].max(0.0).sqrt(),
        m[(2, 2)].max(0.0).sqrt(),
    )
}

impl ErrorBudget {
    /// The budget of `design` for `inputs`.
    ///
    /// # Errors
    /// [`SolveError::InvalidParameter`] for non-finite inputs or a bad differentiation
    /// interval; [`SolveError::Factorization`] from [`cramer_rao_bound`].
    pub fn new(design: &Design, inputs: &BudgetInputs) -> Result<Self, SolveError> {
        check_finite("omega", inputs.omega.as_slice())?;
        if let Some(g) = &inputs.gyro_error {
            check_finite("gyro error", g.as_slice())?;
        }
        if let Some(r) = &inputs.lever_arm {
            check_finite("lever arm", r.as_slice())?;
        }
        let cov = wdot_covariance(design);
        let crb = cramer_rao_bound(design)?;
        let attains_crb = (cov - crb).norm() <= 1e-6 * crb.norm();
        let bias_wdot_std = match inputs.accel_bias_std {
            Some(b) if !(b.is_finite() && b >= 0.0) => {
                return Err(SolveError::InvalidParameter {
                    name: "accelerometer bias std",
                    value: b,
                });
            }
            Some(b) => Some(sqrt_diag(&bias_covariance(design, b))),
            None => None,
        };
        Ok(Self {
            mode: design.mode(),
            sensors: design.sensors().len(),
            wdot_covariance: cov,
            wdot_std: sqrt_diag(&cov),
            force_covariance: force_covariance(design),
            gyro_sensitivity: gyro_sensitivity(design, &inputs.omega),
            gyro_induced_wdot_error: inputs
                .gyro_error
                .map(|d| gyro_induced_error(design, &inputs.omega, &d))
                .unwrap_or_else(Vector3::zeros),
            tangential_error_std: inputs
                .lever_arm
                .map(|r| sqrt_diag(&tangential_error_covariance(&cov, &r))),
            differentiation_wdot_std: inputs
                .differentiation
                .map(|(dt, s)| differentiation_variance(s, dt).map(f64::sqrt))
                .transpose()?,
            bias_wdot_std,
            crb_wdot_std: sqrt_diag(&crb),
            attains_crb,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::array::{config1, config2, tetrahedron};
    use crate::motion::AngularVibration;
    use crate::solve::{AccelNoise, Config1ClosedForm};
    use approx::assert_relative_eq;

    #[test]
    fn covariance_two_ways_and_crb() {
        for (layout, mode) in [
            (config1(0.05).unwrap(), Mode::GyroFree),
            (config2(0.05).unwrap(), Mode::GyroAided),
            (tetrahedron(0.1).unwrap(), Mode::GyroFree),
            (tetrahedron(0.1).unwrap(), Mode::GyroAided),
        ] {
            let d = Design::new(
                &layout,
                &AccelNoise::Default(1e-3),
                mode,
                &Default::default(),
            )
            .unwrap();
            let krk = wdot_covariance(&d);
            assert_relative_eq!(krk, *d.wdot_covariance(), max_relative = 1e-9);
            let crb = cramer_rao_bound(&d).unwrap();
            assert_relative_eq!(krk, crb, max_relative = 1e-6, epsilon = 1e-12 * crb.norm());
            let b = ErrorBudget::new(&d, &BudgetInputs::default()).unwrap();
            assert!(b.attains_crb);
        }
    }

    #[test]
    fn eq25_config1_noise_and_bias() {
        // eq. 25: Δω̇ = √2/(4l) [ΔA1 + ΔA5 − ΔA2 − ΔA6, ...]; each row variance σ²/(2l²)
        let (l, s) = (0.05, 1e-3);
        let d = Design::gyro_free(&config1(l).unwrap(), &AccelNoise::Default(s)).unwrap();
        let cov = wdot_covariance(&d);
        for k in 0..3 {
            assert_relative_eq!(cov[(k, k)], s * s / (2.0 * l * l), max_relative = 1e-12);
        }
        let b = [1e-3, -2e-3, 0.5e-3, 3e-3, -1e-3, 2e-3];
        let closed = Config1ClosedForm::<f64>::new(l)
            .unwrap()
            .angular_acceleration(&b);
        assert_relative_eq!(bias_effect(&d, &b).unwrap(), closed, max_relative = 1e-12);
        assert!(bias_effect(&d, &b[..5]).is_err());
    }

    #[test]
    fn eq27_config2_gyro_terms() {
        let l = 0.05;
        let d = Design::gyro_aided(&config2(l).unwrap(), &AccelNoise::Default(1e-3)).unwrap();
        let w = Vector3::new(0.3, -1.2, 0.7);
        let dw = Vector3::new(1e-3, 2e-3, -3e-3);
        // linear part of eq. 27: −[ωy Δωz + ωz Δωy, ωz Δωx + ωx Δωz, ωx Δωy + ωy Δωx]
        let eq27 = -Vector3::new(
            w.y * dw.z + w.z * dw.y,
            w.z * dw.x + w.x * dw.z,
            w.x * dw.y + w.y * dw.x,
        );
        assert_relative_eq!(gyro_sensitivity(&d, &w) * dw, eq27, max_relative = 1e-9);
        // the exact error adds the quadratic term −[Δωy Δωz, Δωz Δωx, Δωx Δωy]
        let quad = -Vector3::new(dw.y * dw.z, dw.z * dw.x, dw.x * dw.y);
        assert_relative_eq!(
            gyro_induced_error(&d, &w, &dw),
            eq27 + quad,
            max_relative = 1e-9
        );
        // eq. 27 rectified under the eq. 7 vibration: DC = −½ γm θm Ω [Δωy, Δωx, 0]
        let v = AngularVibration::from_degrees_hz(0.5, 0.5, 2.0);
        let periods = 256;
        let mut dc = Vector3::zeros();
        for k in 0..periods {
            let t = k as f64 / periods as f64 / 2.0;
            dc += gyro_sensitivity(&d, &v.rate_small_angle(t)) * dw;
        }
        dc /= periods as f64;
        let g = v.roll_amplitude * v.pitch_amplitude * v.angular_frequency;
        assert_relative_eq!(
            dc,
            -0.5 * g * Vector3::new(dw.y, dw.x, 0.0),
            epsilon = 1e-12
        );
        // gyro-free: the gyro plays no part
        let free = Design::gyro_free(&config1(l).unwrap(), &AccelNoise::Default(1e-3)).unwrap();
        assert_eq!(gyro_sensitivity(&free, &w), Matrix3::zeros());
    }

    #[test]
    fn covariance_scales_as_inverse_square_of_arm() {
        let a = Design::gyro_free(&tetrahedron(0.05).unwrap(), &AccelNoise::Default(1e-3)).unwrap();
        let b = Design::gyro_free(&tetrahedron(0.10).unwrap(), &AccelNoise::Default(1e-3)).unwrap();
        assert_relative_eq!(
            wdot_covariance(&a),
            4.0 * wdot_covariance(&b),
            max_relative = 1e-9
        );
    }

    #[test]
    fn differentiation_and_tangential() {
        assert_relative_eq!(differentiation_variance(1e-3, 0.01).unwrap(), 2e-6 / 1e-4);
        assert!(differentiation_variance(1e-3, 0.0).is_err());
        assert!(differentiation_variance(-1.0, 0.1).is_err());
        // an isotropic ω̇ error σ² I at r = (1,0,0) gives no error along x and σ on y, z
        let c =
            tangential_error_covariance(&(Matrix3::identity() * 4.0), &Vector3::new(1.0, 0.0, 0.0));
        assert_relative_eq!(sqrt_diag(&c), Vector3::new(0.0, 2.0, 2.0), epsilon = 1e-12);
    }

    #[test]
    fn gyro_mean_square_over_rates_is_the_mean_of_the_terms() {
        let layout = config2(0.05).unwrap();
        let design = Design::gyro_aided(&layout, &AccelNoise::default()).unwrap();
        let dw = Vector3::repeat(0.2f64.to_radians());
        let rates: Vec<Vector3<f64>> = (0..5)
            .map(|k| Vector3::new(0.1, -0.2, 0.3) * f64::from(k))
            .collect();
        let sigma = 1e-3;
        let ms = gyro_mean_square_error(&design, rates.iter().copied(), &dw, sigma);
        for axis in 0..3 {
            let direct: f64 = rates
                .iter()
                .map(|w| {
                    let g = gyro_induced_error(&design, w, &dw)[axis];
                    let s = gyro_sensitivity(&design, &(w + dw));
                    g * g + sigma * sigma * s.row(axis).norm_squared()
                })
                .sum::<f64>()
                / 5.0;
            assert!(
                (ms[axis] - direct).abs() <= 1e-15 * direct.max(1e-30),
                "{axis}"
            );
            assert!(ms[axis] > 0.0);
        }
        // no rates, or a gyro-free design: zero
        assert_eq!(
            gyro_mean_square_error(&design, std::iter::empty(), &dw, sigma),
            Vector3::zeros()
        );
        let free = Design::gyro_free(&config1(0.05).unwrap(), &AccelNoise::default()).unwrap();
        assert_eq!(
            gyro_mean_square_error(&free, rates.iter().copied(), &dw, sigma),
            Vector3::zeros()
        );
    }
}
