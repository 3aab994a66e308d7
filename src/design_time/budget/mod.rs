//! Analytic error propagation and error budgets for any layout and mode (`docs/model.md`,
//! paper eq. 11, 25, 27).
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

mod fused;

pub use fused::{FusedBudget, ThetaCovariance, ThetaStd, fused_cramer_rao_bound, theta_block};

use crate::design::Design;
use crate::error::{ParameterError, Requirement, ShapeError, SolveError};
use crate::model::{gyro_jacobian_row, reading};
use crate::solve::Mode;
use faer::Mat;
use nalgebra::{DMatrix, Dyn, Matrix, Matrix3, RawStorage, U3, Vector3};

fn check_len(what: &'static str, got: usize, expected: usize) -> Result<(), SolveError> {
    Ok(ShapeError::check(what, expected, got)?)
}

fn check_finite(name: &'static str, v: &[f64]) -> Result<(), SolveError> {
    Ok(Requirement::Finite.check_all(name, v.iter().copied())?)
}

/// `K diag(s²) Kᵀ = Σ_i (K_i s_i)(K_i s_i)ᵀ` for the gain `k` and stds `s`: each std is
/// multiplied into its gain column before squaring, so the result overflows or underflows
/// only when it does not fit in an `f64` itself.
fn sandwich<S: RawStorage<f64, U3, Dyn>>(
    k: &Matrix<f64, U3, Dyn, S>,
    stds: &[f64],
) -> Matrix3<f64> {
    let mut out = Matrix3::zeros();
    for (i, &s) in stds.iter().enumerate() {
        let c = Vector3::new(k[(0, i)], k[(1, i)], k[(2, i)]) * s;
        out += c * c.transpose();
    }
    out
}

/// ω̇ covariance from the accelerometer white noise the design was weighted for,
/// `K R Kᵀ` (rad²/s⁴).
pub fn wdot_covariance(design: &Design) -> Matrix3<f64> {
    sandwich(&design.estimator().wdot_gain(), design.noise_std())
}

/// ω̇ covariance `K R' Kᵀ` when the true noise stds (m/s²) differ from the design weights.
///
/// # Errors
/// [`SolveError::Shape`] when `noise_std` does not have one entry per sensor,
/// [`SolveError::Parameter`] for a non-finite entry.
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
    Ok(sandwich(&design.estimator().wdot_gain(), noise_std))
}

/// Specific-force covariance `K_f R K_fᵀ` (m²/s⁴), gyro-aided only.
pub fn force_covariance(design: &Design) -> Option<Matrix3<f64>> {
    design
        .estimator()
        .force_gain()
        .map(|k| sandwich(&k, design.noise_std()))
}

/// The ω̇ error that constant accelerometer biases `b` (m/s², one per sensor) cause:
/// `K b` (eq. 25 for configuration 1, the first term of eq. 27 for configuration 2). Body frame.
///
/// # Errors
/// [`SolveError::Shape`] or [`SolveError::Parameter`] as for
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
    let stds = vec![bias_std; design.sensors().len()];
    sandwich(&design.estimator().wdot_gain(), &stds)
}

/// `∂ω̂̇/∂ω_gyro = −K J(ω)` at the rate `omega` (rad/s), 3×3 (s⁻¹); zero gyro-free, where
/// the gyro is not used. Body frame.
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

/// The mean square per axis (rad²/s⁴) of the ω̇ error that the gyro causes at one true rate
/// `omega` (rad/s): `g(ω)² + σ_g² |∂g/∂ω (ω + Δω)|²`, with `g` the exact error of the
/// constant gyro error `gyro_error` ([`gyro_induced_error`]) and the second term the gyro's
/// white noise of std `gyro_noise_std` (rad/s per sample) through the sensitivity
/// ([`gyro_sensitivity`]) at the measured rate, to first order in `σ_g` (the neglected term
/// is `O(σ_g⁴)`). The gyro part of eq. 27 at one rate; zero gyro-free.
pub fn gyro_wdot_mean_square_at(
    design: &Design,
    omega: &Vector3<f64>,
    gyro_error: &Vector3<f64>,
    gyro_noise_std: f64,
) -> Vector3<f64> {
    let var = gyro_noise_std * gyro_noise_std;
    let g = gyro_induced_error(design, omega, gyro_error);
    let s = gyro_sensitivity(design, &(omega + gyro_error));
    Vector3::from_fn(|axis, _| g[axis] * g[axis] + var * s.row(axis).norm_squared())
}

/// [`gyro_wdot_mean_square_at`] averaged over a trajectory's true rates `rates` (rad/s), per
/// axis (rad²/s⁴): the gyro part of eq. 27 over a run, e.g. configuration 2 over the paper's
/// ramps or vibration; add the bias part ([`bias_covariance`]) for the whole budget. Zero
/// gyro-free, and for no rates.
pub fn gyro_wdot_mean_square_over(
    design: &Design,
    rates: impl IntoIterator<Item = Vector3<f64>>,
    gyro_error: &Vector3<f64>,
    gyro_noise_std: f64,
) -> Vector3<f64> {
    let (mut sum, mut n) = (Vector3::zeros(), 0.0);
    for w in rates {
        sum += gyro_wdot_mean_square_at(design, &w, gyro_error, gyro_noise_std);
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
/// [`SolveError::Parameter`] for a non-positive or non-finite `dt`, a negative or
/// non-finite std, or a `dt` so short for this std that the variance is not a finite number
/// (the error then names `dt` and the smallest interval that works).
pub fn differentiation_variance(gyro_noise_std: f64, dt: f64) -> Result<f64, SolveError> {
    Requirement::Positive.check("dt", dt)?;
    Requirement::NonNegative.check("gyro_noise_std", gyro_noise_std)?;
    let var = 2.0 * gyro_noise_std * gyro_noise_std / (dt * dt);
    if var.is_finite() {
        Ok(var)
    } else {
        // √2 σ / dt ≤ √MAX  ⇔  dt ≥ √2 σ / √MAX (scaled to avoid overflow)
        let min_dt = (2f64.sqrt() * gyro_noise_std) / f64::MAX.sqrt() * 2.0;
        Err(ParameterError::new("dt", Requirement::AtLeast(min_dt), dt).into())
    }
}

/// The Cramér–Rao bound on ω̇ (rad²/s⁴) of the linear-Gaussian model the design solves, from
/// the Fisher information `J = M̃ᵀ M̃` of the whitened full design (`M = [F C T]` gyro-free,
/// `[F T]` gyro-aided): the ω̇ block of the pseudo-inverse `J⁺`, which for an identifiable ω̇
/// is the inverse of the Schur complement `J_ωω − J_ωn J_nn⁺ J_nω` whatever the rank of the
/// nuisance block (configuration 1 has rank `[F C]` = 3 of 9).
///
/// `J` is never formed: squaring would square the condition number, and with noise stds
/// spread over many decades the Schur complement would lose every digit. Instead `M̃` is
/// scaled first (columns by unit blocks as in [`crate::solve`], rows by `σ_min/σ_i ≤ 1` and
/// sorted by decreasing weight), `J⁺ = V Σ⁻² Vᵀ` comes from its SVD over the
/// `design_rank` largest singular values (the rank decided on the geometry by the design),
/// and `σ_min²` and the block scale of `T` are applied at the end. Apart from that rank the
/// computation shares nothing with the estimator's factorisations (a projection of the
/// nuisance range and a pivoted QR), which makes it an independent check of them; its own
/// accuracy is that of an SVD of `M̃`, `ε κ(M̃)` relative, where `κ(M̃)` includes the spread of
/// the weights.
///
/// # Errors
/// [`SolveError::Factorization`] when the SVD fails or the bound is not finite.
pub fn cramer_rao_bound(design: &Design) -> Result<Matrix3<f64>, SolveError> {
    let crb = ScaledCrb::of(design)?;
    let unit = crb.sigma_min / crb.tangential_scale;
    Ok(crb.bound * unit * unit)
}

const CRB_SVD: &str = "SVD of the whitened full design (Cramér–Rao bound)";

/// The Cramér–Rao bound in units of `(σ_min / tangential_scale)²`, where every quantity is of
/// order one (see [`cramer_rao_bound`]).
struct ScaledCrb {
    bound: Matrix3<f64>,
    sigma_min: f64,
    tangential_scale: f64,
}

impl ScaledCrb {
    fn of(design: &Design) -> Result<Self, SolveError> {
        let reg = design.regressor();
        let blocks: Vec<&DMatrix<f64>> = match design.mode() {
            Mode::GyroFree => vec![&reg.force, &reg.centripetal, &reg.tangential],
            Mode::GyroAided => vec![&reg.force, &reg.tangential],
        };
        let block_scale = |b: &DMatrix<f64>| {
            let rms =
                crate::numeric::norm(b.as_slice().iter().copied()) / (b.ncols() as f64).sqrt();
            if rms > 0.0 { rms } else { 1.0 }
        };
        let columns: Vec<(&DMatrix<f64>, usize, f64)> = blocks
            .iter()
            .flat_map(|b| {
                let s = block_scale(b);
                (0..b.ncols()).map(move |c| (*b, c, s))
            })
            .collect();
        let k = columns.len();
        let stds = design.noise_std();
        let sigma_min = stds.iter().copied().fold(f64::INFINITY, f64::min);
        let mut order: Vec<usize> = (0..stds.len()).collect();
        order.sort_by(|&a, &b| stds[a].total_cmp(&stds[b]));
        let m = Mat::from_fn(order.len(), k, |j, c| {
            let (b, col, s) = columns[c];
            let i = order[j];
            b[(i, col)] / s * (sigma_min / stds[i])
        });
        let svd = if m.nrows() >= k {
            m.thin_svd()
        } else {
            m.svd()
        }
        .map_err(|_| SolveError::Factorization { stage: CRB_SVD })?;
        let (sv, v) = (svd.S().column_vector(), svd.V());
        let rank = design.observability().design_rank.min(sv.nrows());
        // the ω̇ rows of V Σ⁻¹ over the retained singular values: J⁺_ωω = X Xᵀ
        let x = |r: usize, l: usize| v[(k - 3 + r, l)] / sv[l];
        let bound = Matrix3::from_fn(|r, c| (0..rank).map(|l| x(r, l) * x(c, l)).sum::<f64>());
        if !bound.iter().all(|b| b.is_finite()) {
            return Err(SolveError::Factorization { stage: CRB_SVD });
        }
        Ok(Self {
            bound,
            sigma_min,
            tangential_scale: columns[k - 1].2,
        })
    }

    /// `K R Kᵀ` of the design in the same units, `Σ_i (K_i s_T σ_i/σ_min)(…)ᵀ`.
    fn estimator_covariance(&self, design: &Design) -> Matrix3<f64> {
        let k = design.estimator().wdot_gain() * self.tangential_scale;
        let rel: Vec<f64> = design
            .noise_std()
            .iter()
            .map(|s| s / self.sigma_min)
            .collect();
        sandwich(&k, &rel)
    }

    /// Whether `K R Kᵀ` equals the bound to `1e-6` relative (Frobenius).
    fn attained_by(&self, design: &Design) -> bool {
        let cov = self.estimator_covariance(design);
        (cov - self.bound).norm() <= 1e-6 * self.bound.norm()
    }
}

/// What to include in an [`ErrorBudget`] besides the accelerometer noise.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[non_exhaustive]
pub struct BudgetInputs {
    /// The true rate ω (rad/s) at which to evaluate the gyro terms (default zero). Body frame.
    pub omega: Vector3<f64>,
    /// A gyro error Δω (rad/s) whose ω̇ effect to report. Body frame.
    pub gyro_error: Option<Vector3<f64>>,
    /// A lever arm r (m) at which to report the tangential-acceleration error. Body frame.
    pub lever_arm: Option<Vector3<f64>>,
    /// The differentiation baseline: sample interval ΔT (s) and gyro white-noise std per
    /// sample (rad/s).
    pub differentiation: Option<(f64, f64)>,
    /// A per-sensor random constant bias std (m/s²) whose ω̇ spread to report.
    pub accel_bias_std: Option<f64>,
    /// The gyro's white-noise std per sample and axis (rad/s) whose ω̇ effect to report
    /// (gyro-aided: through [`gyro_sensitivity`]).
    pub gyro_noise_std: Option<f64>,
}

impl BudgetInputs {
    /// The gyro terms at the true rate `omega` (rad/s). Body frame.
    pub fn at_rate(mut self, omega: Vector3<f64>) -> Self {
        self.omega = omega;
        self
    }
    /// Report the ω̇ effect of the gyro error `delta_omega` (rad/s). Body frame.
    pub fn with_gyro_error(mut self, delta_omega: Vector3<f64>) -> Self {
        self.gyro_error = Some(delta_omega);
        self
    }
    /// Report the tangential-acceleration error at lever arm `r` (m). Body frame.
    pub fn with_lever_arm(mut self, r: Vector3<f64>) -> Self {
        self.lever_arm = Some(r);
        self
    }
    /// Report the differentiation baseline at interval `dt` (s) for a gyro with white noise
    /// `gyro_noise_std` (rad/s per sample).
    pub fn with_differentiation(mut self, dt: f64, gyro_noise_std: f64) -> Self {
        self.differentiation = Some((dt, gyro_noise_std));
        self
    }
    /// Report the ω̇ spread of per-sensor random constant biases of std `std` (m/s²).
    pub fn with_accel_bias_std(mut self, std: f64) -> Self {
        self.accel_bias_std = Some(std);
        self
    }
    /// Report the ω̇ std that a gyro white noise of std `std` (rad/s per sample and axis)
    /// causes, and count it in the total.
    pub fn with_gyro_noise(mut self, std: f64) -> Self {
        self.gyro_noise_std = Some(std);
        self
    }
}

/// An error budget for one design (see the module docs for each term).
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
#[non_exhaustive]
pub struct ErrorBudget {
    /// The mode of the design.
    pub mode: Mode,
    /// Number of sensors.
    pub sensors: usize,
    /// `K R Kᵀ`, rad²/s⁴.
    pub wdot_covariance: Matrix3<f64>,
    /// Square roots of its diagonal, rad/s². Body frame.
    pub wdot_std: Vector3<f64>,
    /// Specific-force covariance (gyro-aided), m²/s⁴.
    pub force_covariance: Option<Matrix3<f64>>,
    /// `−K J(ω)` at [`BudgetInputs::omega`], s⁻¹ (zero gyro-free).
    pub gyro_sensitivity: Matrix3<f64>,
    /// The exact ω̇ error of [`BudgetInputs::gyro_error`], rad/s² (zero without one). Body frame.
    pub gyro_induced_wdot_error: Vector3<f64>,
    /// Std of the tangential-acceleration error at [`BudgetInputs::lever_arm`], m/s². Body frame.
    pub tangential_error_std: Option<Vector3<f64>>,
    /// `√(2Q)/ΔT` of the differentiation baseline, rad/s², per axis.
    pub differentiation_wdot_std: Option<f64>,
    /// Std of ω̇ over random constant biases of [`BudgetInputs::accel_bias_std`], rad/s².
    /// Body frame.
    pub bias_wdot_std: Option<Vector3<f64>>,
    /// Std of ω̇ from the gyro white noise of [`BudgetInputs::gyro_noise_std`], rad/s²:
    /// `σ_g |row_k(∂ω̂̇/∂ω)|` at the measured rate `ω + Δω`, to first order in `σ_g`
    /// ([`gyro_wdot_mean_square_at`]); zero gyro-free. Body frame.
    pub gyro_noise_wdot_std: Option<Vector3<f64>>,
    /// The root mean square of the whole ω̇ error per axis, rad/s²: the accelerometer noise
    /// ([`Self::wdot_std`]), the gyro noise and the gyro's constant error (together
    /// [`gyro_wdot_mean_square_at`]) and the bias spread, added in mean square (independent
    /// errors; the constant gyro error counts with its square). Body frame.
    pub total_wdot_rms: Vector3<f64>,
    /// Square roots of the Cramér–Rao bound's diagonal, rad/s². Body frame.
    pub crb_wdot_std: Vector3<f64>,
    /// Whether `K R Kᵀ` equals the Cramér–Rao bound (to 1e-6 relative, Frobenius), compared
    /// in units of `(σ_min / s_T)²` (`s_T` the scale of the tangential block), so that the
    /// answer does not depend on a common scale of the σ or of the positions even where the
    /// covariances themselves overflow.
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
    /// [`SolveError::Parameter`] for non-finite inputs or a bad differentiation interval;
    /// [`SolveError::Factorization`] from [`cramer_rao_bound`].
    pub fn new(design: &Design, inputs: &BudgetInputs) -> Result<Self, SolveError> {
        check_finite("omega", inputs.omega.as_slice())?;
        if let Some(g) = &inputs.gyro_error {
            check_finite("gyro error", g.as_slice())?;
        }
        if let Some(r) = &inputs.lever_arm {
            check_finite("lever arm", r.as_slice())?;
        }
        if let Some(s) = inputs.gyro_noise_std {
            Requirement::NonNegative.check("gyro_noise_std", s)?;
        }
        let cov = wdot_covariance(design);
        let scaled = ScaledCrb::of(design)?;
        let unit = scaled.sigma_min / scaled.tangential_scale;
        let crb = scaled.bound * unit * unit;
        // compared in scaled units, where neither side overflows or underflows
        let attains_crb = scaled.attained_by(design);
        let bias_wdot_std = match inputs.accel_bias_std {
            Some(b) if !Requirement::NonNegative.admits(b) => {
                return Err(
                    ParameterError::new("accel_bias_std", Requirement::NonNegative, b).into(),
                );
            }
            Some(b) => Some(sqrt_diag(&bias_covariance(design, b))),
            None => None,
        };
        let gyro_error = inputs.gyro_error.unwrap_or_else(Vector3::zeros);
        let sigma_g = inputs.gyro_noise_std.unwrap_or(0.0);
        let gyro_ms = gyro_wdot_mean_square_at(design, &inputs.omega, &gyro_error, sigma_g);
        let gyro_noise_wdot_std = inputs.gyro_noise_std.map(|s| {
            let sens = gyro_sensitivity(design, &(inputs.omega + gyro_error));
            Vector3::from_fn(|k, _| s * sens.row(k).norm())
        });
        let wdot_std = sqrt_diag(&cov);
        let bias = bias_wdot_std.unwrap_or_else(Vector3::zeros);
        let total_wdot_rms = Vector3::from_fn(|k, _| {
            (wdot_std[k] * wdot_std[k] + gyro_ms[k] + bias[k] * bias[k]).sqrt()
        });
        Ok(Self {
            mode: design.mode(),
            sensors: design.sensors().len(),
            wdot_covariance: cov,
            wdot_std,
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
            gyro_noise_wdot_std,
            total_wdot_rms,
            crb_wdot_std: sqrt_diag(&crb),
            attains_crb,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::array::{config1, config2, tetrahedron};
    use crate::design::AccelNoise;
    use crate::motion::AngularVibration;
    use crate::solve::Config1ClosedForm;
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
                &AccelNoise::Uniform(1e-3),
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
        let d = Design::gyro_free(&config1(l).unwrap(), &AccelNoise::Uniform(s)).unwrap();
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
        let d = Design::gyro_aided(&config2(l).unwrap(), &AccelNoise::Uniform(1e-3)).unwrap();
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
        let free = Design::gyro_free(&config1(l).unwrap(), &AccelNoise::Uniform(1e-3)).unwrap();
        assert_eq!(gyro_sensitivity(&free, &w), Matrix3::zeros());
    }

    #[test]
    fn covariance_scales_as_inverse_square_of_arm() {
        let a = Design::gyro_free(&tetrahedron(0.05).unwrap(), &AccelNoise::Uniform(1e-3)).unwrap();
        let b = Design::gyro_free(&tetrahedron(0.10).unwrap(), &AccelNoise::Uniform(1e-3)).unwrap();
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
        let ms = gyro_wdot_mean_square_over(&design, rates.iter().copied(), &dw, sigma);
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
            gyro_wdot_mean_square_over(&design, std::iter::empty(), &dw, sigma),
            Vector3::zeros()
        );
        let free = Design::gyro_free(&config1(0.05).unwrap(), &AccelNoise::default()).unwrap();
        assert_eq!(
            gyro_wdot_mean_square_over(&free, rates.iter().copied(), &dw, sigma),
            Vector3::zeros()
        );
    }

    #[test]
    fn gyro_noise_in_the_budget_against_the_closed_form() {
        // the configuration-2 closed form (eq. 26) differentiated in ω by central
        // differences: an independent ∂ω̂̇/∂ω
        let (l, sigma, sigma_g) = (0.05, 1e-3, 2e-3);
        let design = Design::gyro_aided(&config2(l).unwrap(), &AccelNoise::Uniform(sigma)).unwrap();
        let closed = crate::solve::Config2ClosedForm::<f64>::new(l).unwrap();
        let omega = Vector3::new(1.5, -0.5, 2.0);
        let a = [0.3, -0.2, 9.8, 0.1, 0.4, -0.6];
        let h = 1e-6;
        let inputs = BudgetInputs::default()
            .at_rate(omega)
            .with_gyro_noise(sigma_g)
            .with_accel_bias_std(1e-4);
        let b = ErrorBudget::new(&design, &inputs).unwrap();
        let noise = b.gyro_noise_wdot_std.unwrap();
        for k in 0..3 {
            let row: f64 = (0..3)
                .map(|j| {
                    let e = Vector3::ith(j, h);
                    let d = closed.angular_acceleration(&a, &(omega + e))
                        - closed.angular_acceleration(&a, &(omega - e));
                    (d[k] / (2.0 * h)).powi(2)
                })
                .sum();
            assert_relative_eq!(noise[k], sigma_g * row.sqrt(), max_relative = 1e-6);
            let total =
                b.wdot_std[k].powi(2) + noise[k].powi(2) + b.bias_wdot_std.unwrap()[k].powi(2);
            assert_relative_eq!(b.total_wdot_rms[k], total.sqrt(), max_relative = 1e-12);
        }
        // without gyro inputs the total is the accelerometer noise alone
        let plain = ErrorBudget::new(&design, &BudgetInputs::default().at_rate(omega)).unwrap();
        assert_eq!(plain.gyro_noise_wdot_std, None);
        assert_eq!(plain.total_wdot_rms, plain.wdot_std);
        let bad = BudgetInputs::default().with_gyro_noise(-1.0);
        assert!(ErrorBudget::new(&design, &bad).is_err());
    }
}
