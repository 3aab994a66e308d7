//! The Cramér–Rao bound of fused estimation (`docs/fused.md`): θ = (ω, ω̇, f) from the
//! single-axis readings `A = F f + T ω̇ + C w(ω) + n` (`Cov n = diag σ²`) and the gyro
//! channels in range `y_k = ω + n_k` (`Cov n_k = Q_k`), at a given ω, beside the gyro-aided
//! design, which takes ω from the gyro and solves `(f, ω̇)` linearly.

use crate::design::{FusedDesign, subset_information};
use crate::error::SolveError;
use crate::model::centripetal_vector_jacobian;
use faer::Mat;
use nalgebra::{Matrix3, SMatrix, Vector3};

/// A covariance of θ = (ω, ω̇, f): rows and columns 0–2 ω (rad/s), 3–5 ω̇ (rad/s²), 6–8 f
/// (m/s²).
pub type ThetaCovariance = SMatrix<f64, 9, 9>;

/// Standard deviations of θ = (ω, ω̇, f), per axis.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
#[non_exhaustive]
pub struct ThetaStd {
    /// ω, rad/s. Body frame.
    pub omega: Vector3<f64>,
    /// ω̇, rad/s². Body frame.
    pub angular_acceleration: Vector3<f64>,
    /// f, m/s². Body frame.
    pub force: Vector3<f64>,
}

impl ThetaStd {
    /// The square roots of the diagonal of `c`.
    pub fn of(c: &ThetaCovariance) -> Self {
        let d = |k: usize| Vector3::from_fn(|i, _| c[(k + i, k + i)].max(0.0).sqrt());
        Self {
            omega: d(0),
            angular_acceleration: d(3),
            force: d(6),
        }
    }

    /// Component-wise `self / other`.
    pub fn ratio(&self, other: &Self) -> Self {
        Self {
            omega: self.omega.component_div(&other.omega),
            angular_acceleration: self
                .angular_acceleration
                .component_div(&other.angular_acceleration),
            force: self.force.component_div(&other.force),
        }
    }
}

/// The 3 × 3 block `(k, k)` of a θ covariance (`k` = 0 ω, 1 ω̇, 2 f).
pub fn theta_block(c: &ThetaCovariance, k: usize) -> Matrix3<f64> {
    c.fixed_view::<3, 3>(3 * k, 3 * k).into_owned()
}

const FUSED_CRB_SVD: &str = "SVD of the whitened fused Jacobian (Cramér–Rao bound)";

/// The Fisher information's inverse from the whitened Jacobian `rows` (scaled by σ₀, so that
/// the information is `σ₀⁻² JᵀJ`): equilibrate the three column blocks, SVD, invert.
/// `Err(RateNotIdentifiable)` when the Jacobian is short of rank 9.
fn inverse_information(
    rows: &[[f64; 9]],
    sigma0: f64,
    tol: f64,
) -> Result<ThetaCovariance, SolveError> {
    let mut scale = [1.0; 9];
    for b in 0..3 {
        let sq: f64 = rows
            .iter()
            .flat_map(|r| r[3 * b..3 * b + 3].iter())
            .map(|x| x * x)
            .sum();
        let rms = (sq / 3.0).sqrt();
        for j in 0..3 {
            scale[3 * b + j] = if rms > 0.0 { rms } else { 1.0 };
        }
    }
    let m = Mat::from_fn(rows.len(), 9, |i, j| rows[i][j] / scale[j]);
    let svd = if m.nrows() >= 9 {
        m.thin_svd()
    } else {
        m.svd()
    }
    .map_err(|_| SolveError::Factorization {
        stage: FUSED_CRB_SVD,
    })?;
    let sv = svd.S().column_vector();
    let v = svd.V();
    let k = sv.nrows().min(9);
    let top = if k > 0 { sv[0] } else { 0.0 };
    let rank = (0..k).filter(|&l| sv[l] > tol * top && sv[l] > 0.0).count();
    if rank < 9 {
        return Err(SolveError::RateNotIdentifiable {
            rate_rank: 3usize.saturating_sub(9 - rank),
        });
    }
    let out = ThetaCovariance::from_fn(|r, c| {
        (0..9)
            .map(|l| v[(r, l)] * v[(c, l)] / (sv[l] * sv[l]))
            .sum::<f64>()
            * sigma0
            * sigma0
            / (scale[r] * scale[c])
    });
    if out.iter().all(|x| x.is_finite()) {
        Ok(out)
    } else {
        Err(SolveError::Factorization {
            stage: FUSED_CRB_SVD,
        })
    }
}

/// The whitened Jacobian rows of the accelerometers at ω, scaled by σ₀:
/// `σ₀/σ_i [C_i ∂w/∂ω, T_i, F_i]`.
fn accel_rows(design: &FusedDesign, omega: &Vector3<f64>) -> Vec<[f64; 9]> {
    let reg = design.regressor();
    let stds = design.noise_std();
    let sigma0 = stds.iter().copied().fold(f64::INFINITY, f64::min);
    let e = centripetal_vector_jacobian(omega);
    (0..stds.len())
        .map(|i| {
            let w = sigma0 / stds[i];
            let mut row = [0.0; 9];
            for j in 0..3 {
                row[j] = w
                    * (0..6)
                        .map(|k| reg.centripetal[(i, k)] * e[(k, j)])
                        .sum::<f64>();
                row[3 + j] = w * reg.tangential[(i, j)];
                row[6 + j] = w * reg.force[(i, j)];
            }
            row
        })
        .collect()
}

/// The Cramér–Rao bound of θ = (ω, ω̇, f) at the rate `omega` (rad/s) for the layout, noise and
/// gyro triads of `design`, with the gyro channels `in_range` (one `[x, y, z]` per triad;
/// the channels out of range carry no information): the inverse of the Fisher information
/// `Jᵀ R⁻¹ J + Σ_k S_kᵀ Q_{k,S}⁻¹ S_k` of the nonlinear model, `J = [C ∂w/∂ω, T, F]`.
///
/// Computed from an SVD of the whitened, column-equilibrated Jacobian (never the normal
/// equations), independently of the estimator's factorisations.
///
/// # Errors
/// [`SolveError::Shape`] when `in_range` does not have one entry per triad;
/// [`SolveError::RateNotIdentifiable`] when the information is singular (no gyro channel
/// covers a direction the array does not see at this rate, e.g. without a gyro at ω = 0);
/// [`SolveError::Factorization`] when the SVD fails.
pub fn fused_cramer_rao_bound(
    design: &FusedDesign,
    omega: &Vector3<f64>,
    in_range: &[[bool; 3]],
) -> Result<ThetaCovariance, SolveError> {
    crate::error::ShapeError::check(
        "in_range (one per gyro triad)",
        design.gyros().len(),
        in_range.len(),
    )?;
    crate::error::Requirement::Finite.check_all("omega", omega.iter().copied())?;
    let stds = design.noise_std();
    let sigma0 = stds.iter().copied().fold(f64::INFINITY, f64::min);
    let mut rows = accel_rows(design, omega);
    for (g, used) in design.gyros().iter().zip(in_range) {
        let mask = (0..3)
            .filter(|&j| used[j])
            .fold(0usize, |m, j| m | (1 << j));
        // the information of the channels in range, as rows: its symmetric square root
        let info = subset_information(g.covariance(), mask) * (sigma0 * sigma0);
        let eig = info.symmetric_eigen();
        for (l, &lam) in eig.eigenvalues.iter().enumerate() {
            if lam > 0.0 {
                let mut row = [0.0; 9];
                for (j, x) in row.iter_mut().take(3).enumerate() {
                    *x = lam.sqrt() * eig.eigenvectors[(j, l)];
                }
                rows.push(row);
            }
        }
    }
    inverse_information(&rows, sigma0, design.options().design.rank_tolerance)
}

/// The fused Cramér–Rao bound at a rate beside the gyro-aided design (`docs/fused.md`).
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
#[non_exhaustive]
pub struct FusedBudget {
    /// The rate evaluated at, rad/s. Body frame.
    pub omega: Vector3<f64>,
    /// The gyro channels in range at that rate (one `[x, y, z]` per triad): a noise-free
    /// reading `|ω_j| < range`.
    pub channels_in_range: Vec<[bool; 3]>,
    /// The Cramér–Rao bound of θ = (ω, ω̇, f) ([`fused_cramer_rao_bound`]).
    pub crb: ThetaCovariance,
    /// Its standard deviations.
    pub crb_std: ThetaStd,
    /// The bound on ω from the array alone (no gyro), per axis, rad/s; `None` where the
    /// array alone does not determine ω. Body frame.
    pub array_only_omega_std: Option<Vector3<f64>>,
    /// The covariance of the gyro-aided design with every gyro channel (ω from the
    /// information-weighted gyro triads, `(f, ω̇)` by its weighted least squares with the
    /// gyro noise propagated to first order, `−K C ∂w/∂ω`); `None` without a gyro.
    pub gyro_aided: Option<ThetaCovariance>,
    /// Its standard deviations.
    pub gyro_aided_std: Option<ThetaStd>,
    /// The gain of fused estimation: gyro-aided std / Cramér–Rao std, per axis (≥ 1: the
    /// bound uses all the information the gyro-aided design does, and the array's besides).
    /// `None` without a gyro, and when a channel is out of range (`channels_in_range`): the
    /// gyro-aided figure assumes every channel reads true, which a saturated one does not,
    /// so the gyro-aided design has no bounded error to compare with.
    pub gain: Option<ThetaStd>,
}

impl FusedBudget {
    /// The budget of `design` at the rate `omega` (rad/s), with the gyro channels in range
    /// that a noise-free reading of `omega` leaves in range. Body frame.
    ///
    /// # Errors
    /// As [`fused_cramer_rao_bound`].
    pub fn new(design: &FusedDesign, omega: &Vector3<f64>) -> Result<Self, SolveError> {
        let in_range = design.channels_in_range(&vec![*omega; design.gyros().len()]);
        Self::with_channels(design, omega, &in_range)
    }

    /// The budget with the gyro channels `in_range` given (one `[x, y, z]` per triad).
    ///
    /// # Errors
    /// As [`fused_cramer_rao_bound`].
    pub fn with_channels(
        design: &FusedDesign,
        omega: &Vector3<f64>,
        in_range: &[[bool; 3]],
    ) -> Result<Self, SolveError> {
        let crb = fused_cramer_rao_bound(design, omega, in_range)?;
        let stds = design.noise_std();
        let sigma0 = stds.iter().copied().fold(f64::INFINITY, f64::min);
        let tol = design.options().design.rank_tolerance;
        let array_only_omega_std = inverse_information(&accel_rows(design, omega), sigma0, tol)
            .ok()
            .map(|c| ThetaStd::of(&c).omega);
        let gyro_aided = (!design.gyros().is_empty()).then(|| gyro_aided_covariance(design, omega));
        let crb_std = ThetaStd::of(&crb);
        let gyro_aided_std = gyro_aided.as_ref().map(ThetaStd::of);
        Ok(Self {
            omega: *omega,
            channels_in_range: in_range.to_vec(),
            crb,
            crb_std,
            array_only_omega_std,
            gain: gyro_aided_std
                .filter(|_| in_range.iter().flatten().all(|&b| b))
                .map(|g| g.ratio(&crb_std)),
            gyro_aided,
            gyro_aided_std,
        })
    }

    /// The bound on ω (3 × 3), rad²/s².
    pub fn omega_covariance(&self) -> Matrix3<f64> {
        theta_block(&self.crb, 0)
    }

    /// The bound on ω̇ (3 × 3), rad²/s⁴.
    pub fn wdot_covariance(&self) -> Matrix3<f64> {
        theta_block(&self.crb, 1)
    }

    /// The bound on f (3 × 3), m²/s⁴.
    pub fn force_covariance(&self) -> Matrix3<f64> {
        theta_block(&self.crb, 2)
    }
}

/// The first-order covariance of θ for the gyro-aided design at ω with every gyro channel:
/// `ω̂ = Λ⁻¹ Σ Q_k⁻¹ y_k`, `[ω̇; f] = K (A − C w(ω̂))`.
fn gyro_aided_covariance(design: &FusedDesign, omega: &Vector3<f64>) -> ThetaCovariance {
    let total: Matrix3<f64> = design
        .gyros()
        .iter()
        .map(|g| subset_information(g.covariance(), 0b111))
        .sum();
    let gyro_cov = total.try_inverse().unwrap_or_else(Matrix3::zeros);
    let est = design.linear().estimator();
    let kw = est.wdot_gain();
    let kf = est.force_gain().expect("gyro-aided");
    let n = design.noise_std().len();
    let k =
        nalgebra::DMatrix::from_fn(6, n, |r, i| if r < 3 { kw[(r, i)] } else { kf[(r - 3, i)] });
    let stds = design.noise_std();
    let mut krk = SMatrix::<f64, 6, 6>::zeros();
    for i in 0..n {
        let c = SMatrix::<f64, 6, 1>::from_fn(|r, _| k[(r, i)] * stds[i]);
        krk += c * c.transpose();
    }
    // S = −K C ∂w/∂ω (6 × 3)
    let kc = &k * &design.regressor().centripetal;
    let e = centripetal_vector_jacobian(omega);
    let s =
        SMatrix::<f64, 6, 3>::from_fn(|r, j| -(0..6).map(|l| kc[(r, l)] * e[(l, j)]).sum::<f64>());
    let mut out = ThetaCovariance::zeros();
    out.fixed_view_mut::<3, 3>(0, 0).copy_from(&gyro_cov);
    let cross = s * gyro_cov;
    out.fixed_view_mut::<6, 3>(3, 0).copy_from(&cross);
    out.fixed_view_mut::<3, 6>(0, 3)
        .copy_from(&cross.transpose());
    out.fixed_view_mut::<6, 6>(3, 3)
        .copy_from(&(krk + s * gyro_cov * s.transpose()));
    out
}
