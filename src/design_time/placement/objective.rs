//! The placement's fast criterion and its analytic gradient with respect to every sensor's
//! axis and position (`docs/placement.md`, "Method").
//!
//! A sensor is a [`Row`]: unit axis `u`, position `p` (envelope frame, from the envelope's
//! centre, over its radius R) and weight `w = σ_ref/σ ≤ 1`. Its whitened regressor rows are
//! `w uᵀ` (f), `w (p × u)ᵀ` (ω̇) and `w c̃ᵀ` (the centripetal products, in an orthonormal
//! basis of symmetric matrices, so that a rotation of the body mixes them orthogonally):
//! `c̃ = [u_x p_x, u_y p_y, u_z p_z, (u_x p_y + u_y p_x)/√2, (u_x p_z + u_z p_x)/√2,
//! (u_y p_z + u_z p_y)/√2]`. The ω̇ covariance in units of `σ_ref²/R²` is then
//!
//! * gyro-aided: the ω̇ block of `J⁻¹`, `J = Σ M_i M_iᵀ`, `M_i = w [u; p × u]`;
//! * fused at the rate ω₀ (envelope frame, rad/s): the ω̇ block of `J⁻¹`, here 9 × 9 over
//!   (ω, f, ω̇), `J = Σ M_i M_iᵀ + diag(Γ, 0, 0)`, `M_i = w [a_i; u; p × u]` with
//!   `a_i = (ω₀·p) u + (ω₀·u) p − 2 (u·p) ω₀` (the gyro-sensitivity row `C_i E(ω₀)`, scaled)
//!   and Γ the gyro's information in units of `R²/σ_ref²`; inverted by blocks, the 6 × 6
//!   gyro-aided block first, then the 3 × 3 Schur complement of ω;
//! * gyro-free: `Σ = S⁻¹`, `S = Tᵀ P T`, where `P = I − U H Uᵀ` removes the nuisance
//!   `N = w [u; c̃]` (thin SVD `N = U diag(s) Vᵀ`): exactly (`H = 1` on the singular values
//!   above a relative tolerance, the rank decision of [`crate::design::Design`]) or
//!   regularised, `h = τ²s²/(1 + τ²s²)`: the nuisance known a priori to within τ (in units of
//!   the signal), which is finite for every layout, tends to the exact criterion as τ → ∞, and
//!   lets the optimiser walk to the rank-deficient layouts that gyro-free designs with fewer
//!   than 12 sensors need.
//!
//! For a criterion `v(Σ)` with `G = ∂v/∂Σ` the gradients are, with `B = J⁻¹ A J⁻¹` (`A` the
//! blocks of `G` and the force weight) gyro-aided and fused, `∂v/∂M_i = −2 B M_i`; gyro-free, with
//! `Y = P T Σ G Σ` and `N⁺_τ T = V diag(q) Uᵀ T` (`q = τ²s/(1 + τ²s²)`, or `1/s` exactly),
//! `∂v/∂T = −2 Y` and `∂v/∂N = 2 Y (N⁺_τ T)ᵀ`. No N × N matrix is formed.

use crate::solve::Mode;
use core::f64::consts::FRAC_1_SQRT_2;
use faer::Mat;
use nalgebra::{DMatrix, Matrix3, Matrix6, SMatrix, SVector, SymmetricEigen, Vector3, Vector6};

/// One sensor as the criterion sees it (scaled, envelope frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Row {
    /// Unit sensing axis. Body frame.
    pub u: Vector3<f64>,
    /// Position from the envelope's centre over its radius. Body frame.
    pub p: Vector3<f64>,
    /// Weight `σ_ref/σ`.
    pub w: f64,
}

/// `c̃(p, u)`, the centripetal row in the orthonormal basis of symmetric matrices.
pub(crate) fn centripetal(u: &Vector3<f64>, p: &Vector3<f64>) -> SVector<f64, 6> {
    let h = FRAC_1_SQRT_2;
    SVector::<f64, 6>::from([
        u.x * p.x,
        u.y * p.y,
        u.z * p.z,
        (u.x * p.y + u.y * p.x) * h,
        (u.x * p.z + u.z * p.x) * h,
        (u.y * p.z + u.z * p.y) * h,
    ])
}

/// `∂c̃/∂u` at position `v` (6 × 3); by symmetry also `∂c̃/∂p` at axis `v`.
pub(crate) fn centripetal_jacobian(v: &Vector3<f64>) -> SMatrix<f64, 6, 3> {
    let h = FRAC_1_SQRT_2;
    SMatrix::<f64, 6, 3>::from_row_slice(&[
        v.x,
        0.0,
        0.0,
        0.0,
        v.y,
        0.0,
        0.0,
        0.0,
        v.z,
        v.y * h,
        v.x * h,
        0.0,
        v.z * h,
        0.0,
        v.x * h,
        0.0,
        v.z * h,
        v.y * h,
    ])
}

/// The symmetric matrix `G` with `c̃(p, u) · g = uᵀ G p`.
fn centripetal_form(g: &[f64]) -> Matrix3<f64> {
    let h = FRAC_1_SQRT_2;
    Matrix3::new(
        g[0],
        g[3] * h,
        g[4] * h,
        g[3] * h,
        g[1],
        g[5] * h,
        g[4] * h,
        g[5] * h,
        g[2],
    )
}

impl Row {
    /// The whitened nuisance row `w [u; c̃]` (gyro-free).
    pub(crate) fn nuisance(&self) -> SVector<f64, 9> {
        let c = centripetal(&self.u, &self.p);
        SVector::<f64, 9>::from_fn(|k, _| self.w * if k < 3 { self.u[k] } else { c[k - 3] })
    }

    /// `∂(nuisance)/∂u` and `∂(nuisance)/∂p` (9 × 3 each).
    pub(crate) fn nuisance_jacobians(&self) -> (SMatrix<f64, 9, 3>, SMatrix<f64, 9, 3>) {
        let mut du = SMatrix::<f64, 9, 3>::zeros();
        let mut dp = SMatrix::<f64, 9, 3>::zeros();
        for k in 0..3 {
            du[(k, k)] = self.w;
        }
        du.fixed_view_mut::<6, 3>(3, 0)
            .copy_from(&(centripetal_jacobian(&self.p) * self.w));
        dp.fixed_view_mut::<6, 3>(3, 0)
            .copy_from(&(centripetal_jacobian(&self.u) * self.w));
        (du, dp)
    }

    /// The whitened tangential row `w (p × u)`.
    fn tangential(&self) -> Vector3<f64> {
        self.p.cross(&self.u) * self.w
    }
}

/// How the gyro-free nuisance is removed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Nuisance {
    /// Known a priori to within τ (see the module docs).
    Regularized(f64),
    /// Projected out exactly; singular values at or below this relative tolerance count as
    /// absent.
    Exact(f64),
}

/// The criterion, as the optimiser evaluates it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Kind {
    /// `tr Σ`.
    A,
    /// `(det Σ)^{1/3}` (the reported value is `log det Σ`).
    D,
    /// `λ_max(Σ)`, smoothed as `(tr Σ^p)^{1/p}`.
    E,
    /// `tr(W Σ) + w_f tr Σ_f + tr(W_ω Σ_ω)`.
    Weighted,
}

/// What to evaluate: mode, criterion, weights and the removal cases.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Spec {
    pub mode: Mode,
    pub kind: Kind,
    /// Weighted: the ω̇ weight matrix (envelope frame, scaled units).
    pub wdot_weight: Matrix3<f64>,
    /// Weighted: the weight of `tr Σ_f` (gyro-aided and fused only).
    pub force_weight: f64,
    /// Weighted: the ω weight matrix (envelope frame, scaled units; fused only).
    pub omega_weight: Matrix3<f64>,
    /// The fused mode's operating point (with `mode` gyro-aided, the linear part).
    pub fused: Option<FusedSpec>,
    /// The rows that remain in each removal case (one case with every row when no failure
    /// is tolerated).
    pub cases: Vec<Vec<usize>>,
}

/// The operating point of the fused criterion, in the placement's terms.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct FusedSpec {
    /// ω₀ in the envelope frame, rad/s. Body frame.
    pub rate: Vector3<f64>,
    /// The gyro's information about ω (channels in range), envelope frame, in units of
    /// `R²/σ_ref²`: `σ_ref² Rᵀ Q_S⁻¹ R / R²`.
    pub prior: Matrix3<f64>,
}

/// The smoothing of one optimisation stage.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Stage {
    pub nuisance: Nuisance,
    /// The power p of the smoothed E criterion (infinite: `λ_max` itself).
    pub e_power: f64,
    /// The power ρ of the smoothed worst case over removals (infinite: the maximum itself).
    pub robust_power: f64,
}

/// The relative rank tolerance of [`Nuisance::Exact`]: a singular value of the nuisance
/// counts as zero below `1e-12` of the largest. This is stricter than the design's `1e-9`
/// ([`crate::design::DesignOptions`]) on purpose: a layout whose nuisance (or that of a failure
/// case) has a singular value between the two is nearly, but not exactly, rank-deficient, and
/// its ω̇ variance then depends on the tolerance; the placement counts such a direction as
/// nuisance (the pessimistic reading), so that it never relies on a near-degeneracy, and the
/// layouts it returns are decided the same way by both tolerances.
pub(crate) const RANK_TOLERANCE: f64 = 1e-12;

impl Stage {
    /// The exact criterion: exact nuisance, `λ_max`, the true worst case.
    pub(crate) const EXACT: Stage = Stage {
        nuisance: Nuisance::Exact(RANK_TOLERANCE),
        e_power: f64::INFINITY,
        robust_power: f64::INFINITY,
    };
}

/// The gradient of the criterion with respect to every row's axis and position.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Gradient {
    /// Body frame.
    pub u: Vec<Vector3<f64>>,
    /// Body frame.
    pub p: Vec<Vector3<f64>>,
}

impl Gradient {
    pub(crate) fn zeros(n: usize) -> Self {
        Self {
            u: vec![Vector3::zeros(); n],
            p: vec![Vector3::zeros(); n],
        }
    }

    /// Add the chain rule through one gyro-free row `r` (index `i`) of weight `w`, regressor
    /// `w (u, p × u, c̃(p, u))` for the nuisance (f, centripetal) and ω̇: `gn` is the gradient
    /// with respect to its nine nuisance entries, `gt` to its tangential `p × u`.
    fn add_gyro_free_row(&mut self, i: usize, r: &Row, gn: &SVector<f64, 9>, gt: &Vector3<f64>) {
        let form = centripetal_form(&gn.as_slice()[3..]);
        let gf = Vector3::new(gn[0], gn[1], gn[2]);
        self.u[i] += (gf + form * r.p + gt.cross(&r.p)) * r.w;
        self.p[i] += (form * r.u + r.u.cross(gt)) * r.w;
    }

    fn add_scaled(&mut self, other: &Gradient, c: f64) {
        for (a, b) in self.u.iter_mut().zip(&other.u) {
            *a += b * c;
        }
        for (a, b) in self.p.iter_mut().zip(&other.p) {
            *a += b * c;
        }
    }
}

/// The covariances of one removal case, in scaled units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Covariances {
    /// ω̇ (units `σ_ref²/R²`).
    pub wdot: Matrix3<f64>,
    /// f, gyro-aided and fused (units `σ_ref²`).
    pub force: Option<Matrix3<f64>>,
    /// ω, fused (units `σ_ref²/R²`).
    pub omega: Option<Matrix3<f64>>,
}

/// A criterion's value and `G = ∂v/∂Σ`, `∂v/∂Σ_f = force · I`, `∂v/∂Σ_ω = omega`.
struct Value {
    v: f64,
    g: Matrix3<f64>,
    force: f64,
    omega: Matrix3<f64>,
}

fn value_of(spec: &Spec, e_power: f64, cov: &Covariances, inverse: &Matrix3<f64>) -> Option<Value> {
    let sigma = &cov.wdot;
    let value = match spec.kind {
        Kind::A => Value {
            v: sigma.trace(),
            g: Matrix3::identity(),
            force: 0.0,
            omega: Matrix3::zeros(),
        },
        Kind::D => {
            let det = sigma.determinant();
            if !(det > 0.0 && det.is_finite()) {
                return None;
            }
            let v = det.cbrt();
            Value {
                v,
                g: inverse * (v / 3.0),
                force: 0.0,
                omega: Matrix3::zeros(),
            }
        }
        Kind::E => {
            let eig = SymmetricEigen::new(*sigma);
            let lambda = eig.eigenvalues.map(|l| l.max(0.0));
            let lmax = lambda.max();
            if !(lmax > 0.0 && lmax.is_finite()) {
                return None;
            }
            let vec = |k: usize| eig.eigenvectors.column(k).into_owned();
            if e_power.is_infinite() {
                let k = lambda.imax();
                Value {
                    v: lmax,
                    g: vec(k) * vec(k).transpose(),
                    force: 0.0,
                    omega: Matrix3::zeros(),
                }
            } else {
                let sum: f64 = lambda.iter().map(|l| (l / lmax).powf(e_power)).sum();
                let v = lmax * sum.powf(1.0 / e_power);
                let mut g = Matrix3::zeros();
                for k in 0..3 {
                    g += vec(k) * vec(k).transpose() * (lambda[k] / v).powf(e_power - 1.0);
                }
                Value {
                    v,
                    g,
                    force: 0.0,
                    omega: Matrix3::zeros(),
                }
            }
        }
        Kind::Weighted => {
            let f = cov.force.map_or(0.0, |c| c.trace());
            let o = cov.omega.map_or(0.0, |c| (spec.omega_weight * c).trace());
            Value {
                v: (spec.wdot_weight * sigma).trace() + spec.force_weight * f + o,
                g: spec.wdot_weight,
                force: spec.force_weight,
                omega: spec.omega_weight,
            }
        }
    };
    value.v.is_finite().then_some(value)
}

/// Smallest eigenvalue allowed of an information matrix relative to its largest (or to that
/// of the unprojected tangential columns, gyro-free) before a case counts as not
/// identifiable: a condition number of `1e6` of the whitened reduced design, well inside
/// what the normal-equation forms here resolve.
const INFORMATION_FLOOR: f64 = 1e-12;

/// Whether the smallest eigenvalue `min` clears [`INFORMATION_FLOOR`] of `max` (false for
/// NaN).
fn above_floor(min: f64, max: f64) -> bool {
    min > INFORMATION_FLOOR * max
}

fn cholesky_inverse3(m: &Matrix3<f64>) -> Option<Matrix3<f64>> {
    m.cholesky().map(|c| c.inverse())
}

/// The covariances of a gyro-aided case and, with `grad`, the criterion's gradient added
/// (scaled by `c`) into it.
fn gyro_aided(
    rows: &[Row],
    case: &[usize],
    spec: &Spec,
    stage: &Stage,
    grad: Option<(&mut Gradient, f64)>,
) -> Option<(f64, Covariances)> {
    let m: Vec<Vector6<f64>> = case
        .iter()
        .map(|&i| {
            let r = &rows[i];
            let t = r.tangential();
            Vector6::new(r.w * r.u.x, r.w * r.u.y, r.w * r.u.z, t.x, t.y, t.z)
        })
        .collect();
    let mut j = Matrix6::zeros();
    for mi in &m {
        j += mi * mi.transpose();
    }
    let jinv = j.cholesky()?.inverse();
    let eig = SymmetricEigen::new(j).eigenvalues;
    if !above_floor(eig.min(), eig.max()) {
        return None;
    }
    let cov = Covariances {
        wdot: jinv.fixed_view::<3, 3>(3, 3).into_owned(),
        force: Some(jinv.fixed_view::<3, 3>(0, 0).into_owned()),
        omega: None,
    };
    let inverse = cholesky_inverse3(&cov.wdot)?;
    let value = value_of(spec, stage.e_power, &cov, &inverse)?;
    if let Some((grad, c)) = grad {
        let mut a = Matrix6::zeros();
        a.fixed_view_mut::<3, 3>(3, 3).copy_from(&value.g);
        for k in 0..3 {
            a[(k, k)] = value.force;
        }
        let b = jinv * a * jinv;
        for (&i, mi) in case.iter().zip(&m) {
            let g = b * mi * (-2.0 * c);
            let (gf, gt) = (g.fixed_rows::<3>(0), g.fixed_rows::<3>(3).into_owned());
            let r = &rows[i];
            grad.u[i] += (gf + gt.cross(&r.p)) * r.w;
            grad.p[i] += r.u.cross(&gt) * r.w;
        }
    }
    Some((value.v, cov))
}

/// The whitened fused row `w [a; u; p × u]` of a sensor at the rate `omega` (envelope frame,
/// rad/s): `a = (ω·p) u + (ω·u) p − 2 (u·p) ω`, the derivative of its centripetal reading
/// `uᵀ (ω ωᵀ − |ω|² I) p` with respect to ω.
fn fused_row(r: &Row, omega: &Vector3<f64>) -> SVector<f64, 9> {
    let a = r.u * omega.dot(&r.p) + r.p * omega.dot(&r.u) - omega * (2.0 * r.u.dot(&r.p));
    let t = r.p.cross(&r.u);
    SVector::<f64, 9>::from_fn(|k, _| {
        r.w * match k {
            0..3 => a[k],
            3..6 => r.u[k - 3],
            _ => t[k - 6],
        }
    })
}

/// The covariances of a fused case and, with `grad`, the criterion's gradient added (scaled
/// by `c`) into it. The information over (ω, f, ω̇) is `J = Σ M_i M_iᵀ + diag(Γ, 0, 0)`; the
/// linear 6 × 6 block `J_LL` is the gyro-aided information, factored and floored as there (the
/// case is identifiable exactly when the gyro-aided one is, unless saturated gyro channels
/// leave a direction of ω to the array), then ω's Schur complement
/// `S = J_ωω + Γ − J_ωL J_LL⁻¹ J_Lω`, floored against `J_ωω + Γ`, and
/// `J⁻¹ = [S⁻¹, −S⁻¹ Yᵀ; −Y S⁻¹, J_LL⁻¹ + Y S⁻¹ Yᵀ]` with `Y = J_LL⁻¹ J_Lω`.
fn fused(
    rows: &[Row],
    case: &[usize],
    spec: &Spec,
    fs: &FusedSpec,
    stage: &Stage,
    grad: Option<(&mut Gradient, f64)>,
) -> Option<(f64, Covariances)> {
    let m: Vec<SVector<f64, 9>> = case
        .iter()
        .map(|&i| fused_row(&rows[i], &fs.rate))
        .collect();
    let mut j = SMatrix::<f64, 9, 9>::zeros();
    for mi in &m {
        j += mi * mi.transpose();
    }
    let jll: Matrix6<f64> = j.fixed_view::<6, 6>(3, 3).into_owned();
    let jll_inv = jll.cholesky()?.inverse();
    let eig = SymmetricEigen::new(jll).eigenvalues;
    if !above_floor(eig.min(), eig.max()) {
        return None;
    }
    let jlw: SMatrix<f64, 6, 3> = j.fixed_view::<6, 3>(3, 0).into_owned();
    let jww: Matrix3<f64> = j.fixed_view::<3, 3>(0, 0).into_owned() + fs.prior;
    let y = jll_inv * jlw;
    let s = jww - jlw.transpose() * y;
    let s = (s + s.transpose()) * 0.5;
    let (es, ew) = (
        SymmetricEigen::new(s).eigenvalues,
        SymmetricEigen::new(jww).eigenvalues,
    );
    if !above_floor(es.min(), ew.max()) {
        return None;
    }
    let s_inv = cholesky_inverse3(&s)?;
    let cross = -(y * s_inv); // 6 × 3: the (L, ω) block of J⁻¹
    let lin = jll_inv + y * s_inv * y.transpose();
    let mut jinv = SMatrix::<f64, 9, 9>::zeros();
    jinv.fixed_view_mut::<3, 3>(0, 0).copy_from(&s_inv);
    jinv.fixed_view_mut::<6, 3>(3, 0).copy_from(&cross);
    jinv.fixed_view_mut::<3, 6>(0, 3)
        .copy_from(&cross.transpose());
    jinv.fixed_view_mut::<6, 6>(3, 3).copy_from(&lin);
    let cov = Covariances {
        wdot: lin.fixed_view::<3, 3>(3, 3).into_owned(),
        force: Some(lin.fixed_view::<3, 3>(0, 0).into_owned()),
        omega: Some(s_inv),
    };
    let inverse = cholesky_inverse3(&cov.wdot)?;
    let value = value_of(spec, stage.e_power, &cov, &inverse)?;
    if let Some((grad, c)) = grad {
        let mut a = SMatrix::<f64, 9, 9>::zeros();
        a.fixed_view_mut::<3, 3>(0, 0).copy_from(&value.omega);
        a.fixed_view_mut::<3, 3>(6, 6).copy_from(&value.g);
        for k in 3..6 {
            a[(k, k)] = value.force;
        }
        let b = jinv * a * jinv;
        let om = &fs.rate;
        for (&i, mi) in case.iter().zip(&m) {
            let g = b * mi * (-2.0 * c);
            let ga = g.fixed_rows::<3>(0).into_owned();
            let gf = g.fixed_rows::<3>(3).into_owned();
            let gt = g.fixed_rows::<3>(6).into_owned();
            let r = &rows[i];
            let og = om.dot(&ga);
            // ∂(a·g_a)/∂u and /∂p
            let au = ga * om.dot(&r.p) + om * r.p.dot(&ga) - r.p * (2.0 * og);
            let ap = om * r.u.dot(&ga) + ga * om.dot(&r.u) - r.u * (2.0 * og);
            grad.u[i] += (gf + gt.cross(&r.p) + au) * r.w;
            grad.p[i] += (r.u.cross(&gt) + ap) * r.w;
        }
    }
    Some((value.v, cov))
}

/// The thin SVD `N = U diag(s) Vᵀ` of the whitened nuisance rows of `case` (n × 9): `U`
/// n × k, `V` 9 × k, `k = min(n, 9)`.
pub(crate) struct NuisanceSvd {
    pub u: DMatrix<f64>,
    pub s: Vec<f64>,
    pub v: DMatrix<f64>,
}

pub(crate) fn nuisance_svd(rows: &[Row], case: &[usize]) -> Option<NuisanceSvd> {
    let n = case.len();
    let nu: Vec<SVector<f64, 9>> = case.iter().map(|&i| rows[i].nuisance()).collect();
    let m = Mat::from_fn(n, 9, |i, j| nu[i][j]);
    let f = if n >= 9 { m.thin_svd() } else { m.svd() }.ok()?;
    let k = n.min(9);
    let sv = f.S().column_vector();
    let s: Vec<f64> = (0..k).map(|j| sv[j]).collect();
    if s.iter().any(|x| !x.is_finite()) {
        return None;
    }
    let (fu, fv) = (f.U(), f.V());
    Some(NuisanceSvd {
        u: DMatrix::from_fn(n, k, |i, j| fu[(i, j)]),
        s,
        v: DMatrix::from_fn(9, k, |i, j| fv[(i, j)]),
    })
}

/// The regularised gyro-free case in the 9-dimensional nuisance space:
/// `K = NᵀN + τ⁻² I`, `B = K⁻¹ NᵀT = N⁺_τ T`, `S = TᵀT − (NᵀT)ᵀ B` (`= Tᵀ P T` with
/// `P = I − N K⁻¹ Nᵀ`); `O(81 n)` and one 9 × 9 Cholesky factorisation. Regularised stages
/// only steer the search, so the normal-equation form is accurate enough here; the exact
/// criterion uses the SVD.
fn gyro_free_regularized(
    rows: &[Row],
    case: &[usize],
    spec: &Spec,
    stage: &Stage,
    tau: f64,
    grad: Option<(&mut Gradient, f64)>,
) -> Option<(f64, Covariances)> {
    let mut k = SMatrix::<f64, 9, 9>::identity() / (tau * tau);
    let mut ntt = SMatrix::<f64, 9, 3>::zeros();
    let mut ttt = Matrix3::zeros();
    let rows_nt: Vec<(SVector<f64, 9>, Vector3<f64>)> = case
        .iter()
        .map(|&i| (rows[i].nuisance(), rows[i].tangential()))
        .collect();
    for (n, t) in &rows_nt {
        k += n * n.transpose();
        ntt += n * t.transpose();
        ttt += t * t.transpose();
    }
    let b = k.cholesky()?.solve(&ntt);
    let s_mat = ttt - ntt.transpose() * b;
    let s_mat = (s_mat + s_mat.transpose()) * 0.5;
    let (es, et) = (
        SymmetricEigen::new(s_mat).eigenvalues,
        SymmetricEigen::new(ttt).eigenvalues,
    );
    if !above_floor(es.min(), et.max()) {
        return None;
    }
    let sigma = cholesky_inverse3(&s_mat)?;
    let cov = Covariances {
        wdot: sigma,
        force: None,
        omega: None,
    };
    let value = value_of(spec, stage.e_power, &cov, &s_mat)?;
    if let Some((grad, c)) = grad {
        let sgs = sigma * value.g * sigma;
        for (&i, (n, t)) in case.iter().zip(&rows_nt) {
            let pt = t - b.transpose() * n;
            let y = sgs * pt;
            let gn = b * y * (2.0 * c);
            let gt = y * (-2.0 * c);
            grad.add_gyro_free_row(i, &rows[i], &gn, &gt);
        }
    }
    Some((value.v, cov))
}

/// The covariance of a gyro-free case by the SVD of the nuisance and, with `grad`, the
/// gradient added (scaled by `c`); exact, or regularised (the normal form is cheaper there).
pub(crate) fn gyro_free_svd(
    rows: &[Row],
    case: &[usize],
    spec: &Spec,
    stage: &Stage,
    grad: Option<(&mut Gradient, f64)>,
) -> Option<(f64, Covariances)> {
    let n = case.len();
    let svd = nuisance_svd(rows, case)?;
    let k = svd.s.len();
    let s0 = svd.s.first().copied().unwrap_or(0.0);
    // h: how much of each singular direction is removed; q: the pseudo-inverse's factor
    let (h, q): (Vec<f64>, Vec<f64>) = svd
        .s
        .iter()
        .map(|&s| match stage.nuisance {
            Nuisance::Regularized(tau) => {
                let ts = tau * s;
                (ts * ts / (1.0 + ts * ts), tau * ts / (1.0 + ts * ts))
            }
            Nuisance::Exact(tol) => {
                if s > tol * s0 && s > 0.0 {
                    (1.0, 1.0 / s)
                } else {
                    (0.0, 0.0)
                }
            }
        })
        .unzip();
    let t = DMatrix::from_fn(n, 3, |i, j| rows[case[i]].tangential()[j]);
    let z = svd.u.transpose() * &t; // k × 3
    // S = (P' T)ᵀ (P' T) with P' = I − U diag(1 − √(1 − h)) Uᵀ, whose square is P
    let hz = DMatrix::from_fn(k, 3, |a, b| {
        (1.0 - (1.0 - h[a]).max(0.0).sqrt()) * z[(a, b)]
    });
    let pt_half = &t - &svd.u * hz;
    let s_mat: Matrix3<f64> = Matrix3::from_fn(|a, b| pt_half.column(a).dot(&pt_half.column(b)));
    let ttt: Matrix3<f64> = Matrix3::from_fn(|a, b| t.column(a).dot(&t.column(b)));
    let (es, et) = (
        SymmetricEigen::new(s_mat).eigenvalues,
        SymmetricEigen::new(ttt).eigenvalues,
    );
    if !above_floor(es.min(), et.max()) {
        return None;
    }
    let sigma = cholesky_inverse3(&s_mat)?;
    let cov = Covariances {
        wdot: sigma,
        force: None,
        omega: None,
    };
    let value = value_of(spec, stage.e_power, &cov, &s_mat)?;
    if let Some((grad, c)) = grad {
        let hz = DMatrix::from_fn(k, 3, |a, b| h[a] * z[(a, b)]);
        let pt = &t - &svd.u * hz; // P T
        let sgs = sigma * value.g * sigma;
        let y = pt * DMatrix::from_fn(3, 3, |a, b| sgs[(a, b)]); // n × 3
        let qz = DMatrix::from_fn(k, 3, |a, b| q[a] * z[(a, b)]);
        let npt = &svd.v * qz; // 9 × 3: N⁺ T
        for (row, &i) in case.iter().enumerate() {
            let yi = Vector3::new(y[(row, 0)], y[(row, 1)], y[(row, 2)]);
            let gn: SVector<f64, 9> = SVector::<f64, 9>::from_fn(|a, _| {
                2.0 * c * (0..3).map(|b| npt[(a, b)] * yi[b]).sum::<f64>()
            });
            let gt = yi * (-2.0 * c);
            grad.add_gyro_free_row(i, &rows[i], &gn, &gt);
        }
    }
    Some((value.v, cov))
}

/// The value of one case (`grad`: add its gradient scaled by `c`), `None` when the case is
/// not identifiable.
pub(crate) fn case_value(
    rows: &[Row],
    case: &[usize],
    spec: &Spec,
    stage: &Stage,
    grad: Option<(&mut Gradient, f64)>,
) -> Option<(f64, Covariances)> {
    match spec.mode {
        Mode::GyroAided => match &spec.fused {
            Some(fs) => fused(rows, case, spec, fs, stage, grad),
            None => gyro_aided(rows, case, spec, stage, grad),
        },
        Mode::GyroFree => match stage.nuisance {
            Nuisance::Regularized(tau) => gyro_free_regularized(rows, case, spec, stage, tau, grad),
            Nuisance::Exact(_) => gyro_free_svd(rows, case, spec, stage, grad),
        },
    }
}

/// The criterion over every removal case (the worst, smoothed by `stage.robust_power`), its
/// gradient into `grad` (overwritten), `None` when some case is not identifiable.
pub(crate) fn evaluate(
    rows: &[Row],
    spec: &Spec,
    stage: &Stage,
    grad: Option<&mut Gradient>,
) -> Option<f64> {
    if spec.cases.len() == 1 {
        return match grad {
            Some(g) => {
                *g = Gradient::zeros(rows.len());
                case_value(rows, &spec.cases[0], spec, stage, Some((g, 1.0))).map(|v| v.0)
            }
            None => case_value(rows, &spec.cases[0], spec, stage, None).map(|v| v.0),
        };
    }
    let want = grad.is_some();
    let mut values = Vec::with_capacity(spec.cases.len());
    let mut grads = Vec::new();
    for case in &spec.cases {
        if want {
            let mut g = Gradient::zeros(rows.len());
            values.push(case_value(rows, case, spec, stage, Some((&mut g, 1.0)))?.0);
            grads.push(g);
        } else {
            values.push(case_value(rows, case, spec, stage, None)?.0);
        }
    }
    let (imax, vmax) =
        values
            .iter()
            .copied()
            .enumerate()
            .fold(
                (0, f64::NEG_INFINITY),
                |a, (i, v)| if v > a.1 { (i, v) } else { a },
            );
    let rho = stage.robust_power;
    if rho.is_infinite() {
        if let Some(g) = grad {
            *g = grads.swap_remove(imax);
        }
        return Some(vmax);
    }
    let sum: f64 = values.iter().map(|v| (v / vmax).powf(rho)).sum();
    let psi = vmax * sum.powf(1.0 / rho);
    if let Some(g) = grad {
        *g = Gradient::zeros(rows.len());
        for (v, gc) in values.iter().zip(&grads) {
            let c = (v / psi).powf(rho - 1.0);
            if c > 1e-16 {
                g.add_scaled(gc, c);
            }
        }
    }
    Some(psi)
}
