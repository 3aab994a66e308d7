//! The one per-sample kernel of the fused estimator (`docs/fused.md`; the steps are those of
//! the module docs of [`super`]).

use super::{FusedEstimate, FusedReport, GyroModel, PROJECTOR_ROWS, SignSource};
use crate::model::centripetal_vector;
#[cfg(doc)]
use crate::model::centripetal_vector_jacobian;
use nalgebra::{Matrix3, RealField, SMatrix, SVector, Vector3};

/// Everything of a fused estimator but its per-sensor projector and its gyros: the
/// centripetal gains of the linear part, the reduced centripetal regressor, the optional
/// linear initialiser and the solver's constants.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct FusedCore<T: RealField + Copy> {
    /// `K_c = −K C` for ω̇ (rows 0–2) and f (rows 3–5).
    pub(crate) centripetal: SMatrix<T, 6, 6>,
    /// `R`: `s = R w(ω) + e` (rows beyond the reduced rank are zero), m (scaled units).
    pub(crate) reduced: SMatrix<T, 6, 6>,
    /// `R⁻¹` when the reduced rank is 6 and `R` is well conditioned: the linear solution
    /// `ŵ = R⁻¹ s` of the gyro-free design, from which ω follows up to sign.
    pub(crate) reduced_inverse: Option<SMatrix<T, 6, 6>>,
    /// σ₀, the smallest accelerometer std (m/s²): the unit of the scaled cost.
    pub(crate) sigma0: T,
    /// `(tolerance · σ₀)²`: the Newton decrement below which the iteration has converged.
    pub(crate) tolerance2: T,
    /// `snr²`: a direction the in-range gyro does not cover is resolved when
    /// `snr² tr Cov(ω̂) ≤ |ω̂|²`.
    pub(crate) snr2: T,
    /// Relative pivot tolerance of the 3 × 3 Cholesky factorisations.
    pub(crate) pivot: T,
    /// Largest rate component an iterate may take, rad/s.
    pub(crate) max_rate: T,
    /// Gauss–Newton iteration cap.
    pub(crate) max_iterations: u32,
}

impl<T: RealField + Copy> FusedCore<T> {
    pub(super) fn cast<U: RealField + Copy + simba::scalar::SupersetOf<T>>(&self) -> FusedCore<U> {
        FusedCore {
            centripetal: self.centripetal.cast(),
            reduced: self.reduced.cast(),
            reduced_inverse: self.reduced_inverse.map(|m| m.cast()),
            sigma0: nalgebra::convert(self.sigma0),
            tolerance2: nalgebra::convert(self.tolerance2),
            snr2: nalgebra::convert(self.snr2),
            pivot: nalgebra::convert(self.pivot),
            max_rate: nalgebra::convert(self.max_rate),
            max_iterations: self.max_iterations,
        }
    }
}

/// A lower-triangular Cholesky factor of a 3 × 3 symmetric matrix, or `None` when a pivot is
/// not above `pivot` times the largest diagonal entry (or not finite).
fn cholesky3<T: RealField + Copy>(h: &Matrix3<T>, pivot: T) -> Option<Matrix3<T>> {
    let scale = h[(0, 0)].max(h[(1, 1)]).max(h[(2, 2)]);
    if scale.partial_cmp(&T::zero()) != Some(core::cmp::Ordering::Greater) || !scale.is_finite() {
        return None;
    }
    let floor = pivot * scale;
    let mut l = Matrix3::zeros();
    for j in 0..3 {
        let mut d = h[(j, j)];
        for k in 0..j {
            d -= l[(j, k)] * l[(j, k)];
        }
        if d.partial_cmp(&floor) != Some(core::cmp::Ordering::Greater) || !d.is_finite() {
            return None;
        }
        let dj = d.sqrt();
        l[(j, j)] = dj;
        for i in j + 1..3 {
            let mut s = h[(i, j)];
            for k in 0..j {
                s -= l[(i, k)] * l[(j, k)];
            }
            l[(i, j)] = s / dj;
        }
    }
    Some(l)
}

/// `x` with `L Lᵀ x = b`.
fn cholesky_solve<T: RealField + Copy>(l: &Matrix3<T>, b: &Vector3<T>) -> Vector3<T> {
    let mut y = *b;
    for i in 0..3 {
        for k in 0..i {
            y[i] = y[i] - l[(i, k)] * y[k];
        }
        y[i] /= l[(i, i)];
    }
    for i in (0..3).rev() {
        for k in i + 1..3 {
            y[i] = y[i] - l[(k, i)] * y[k];
        }
        y[i] /= l[(i, i)];
    }
    y
}

/// `tr (L Lᵀ)⁻¹ = ‖L⁻¹‖_F²`.
fn inverse_trace<T: RealField + Copy>(l: &Matrix3<T>) -> T {
    let mut total = T::zero();
    for c in 0..3 {
        // column c of L⁻¹ by forward substitution
        let mut x = Vector3::zeros();
        for i in c..3 {
            let mut s = if i == c { T::one() } else { T::zero() };
            for k in c..i {
                s -= l[(i, k)] * x[k];
            }
            x[i] = s / l[(i, i)];
        }
        total += x.norm_squared();
    }
    total
}

fn clamp3<T: RealField + Copy>(v: Vector3<T>, bound: T) -> Vector3<T> {
    v.map(|x| x.max(-bound).min(bound))
}

/// `R ∂w/∂ω` (6 × 3) from the four non-zero entries of each column of `∂w/∂ω`
/// ([`centripetal_vector_jacobian`]): `∂w/∂ω_x = (0, −2x, −2x, y, z, 0)`,
/// `∂w/∂ω_y = (−2y, 0, −2y, x, 0, z)`, `∂w/∂ω_z = (−2z, −2z, 0, 0, x, y)`.
#[inline(always)]
fn reduced_jacobian<T: RealField + Copy>(r: &SMatrix<T, 6, 6>, w: &Vector3<T>) -> SMatrix<T, 6, 3> {
    let (x, y, z) = (w.x, w.y, w.z);
    let (x2, y2, z2) = (x + x, y + y, z + z);
    SMatrix::<T, 6, 3>::from_fn(|i, j| match j {
        0 => y * r[(i, 3)] + z * r[(i, 4)] - x2 * (r[(i, 1)] + r[(i, 2)]),
        1 => x * r[(i, 3)] + z * r[(i, 5)] - y2 * (r[(i, 0)] + r[(i, 2)]),
        _ => x * r[(i, 4)] + y * r[(i, 5)] - z2 * (r[(i, 0)] + r[(i, 1)]),
    })
}

/// ω up to sign from the centripetal products `w`: `ω ωᵀ = W − tr(W)/2 · I`, read off the
/// column of its largest diagonal entry; `None` when no diagonal entry is positive.
fn rate_from_products<T: RealField + Copy>(w: &SVector<T, 6>) -> Option<Vector3<T>> {
    let half = nalgebra::convert::<f64, T>(0.5);
    let t = (w[0] + w[1] + w[2]) * half;
    let m = Matrix3::new(
        w[0] - t,
        w[3],
        w[4],
        w[3],
        w[1] - t,
        w[5],
        w[4],
        w[5],
        w[2] - t,
    );
    let mut k = 0;
    for j in 1..3 {
        if m[(j, j)] > m[(k, k)] {
            k = j;
        }
    }
    let d = m[(k, k)];
    if d.partial_cmp(&T::zero()) != Some(core::cmp::Ordering::Greater) {
        return None;
    }
    Some(m.column(k).into_owned() / d.sqrt())
}

/// The gyro readings of one sample: one per triad, or one reading given to every triad (the
/// [`AngularAccelSolver`] interface has a single rate).
#[derive(Debug, Clone, Copy)]
pub(crate) enum Gyro<'a, T> {
    PerTriad(&'a [Vector3<T>]),
    Same(&'a Vector3<T>),
}

/// `max_i |v_i|`.
fn max_abs<T: RealField + Copy>(v: &Vector3<T>) -> T {
    v.x.abs().max(v.y.abs()).max(v.z.abs())
}

/// The one per-sample kernel of every [`super::FusedEstimator`].
///
/// `projector` holds 12 scalars per sensor (column-major 12 × N), `gyros` one model per
/// triad, `gyro` one reading per triad ([`Gyro::PerTriad`]) or one for all
/// ([`Gyro::Same`]).
///
/// # Panics
/// When `readings.len() * 12 != projector.len()` or a per-triad `gyro` has another length
/// than `gyros`.
#[inline]
pub(crate) fn solve<T: RealField + Copy>(
    core: &FusedCore<T>,
    projector: &[T],
    gyros: &[GyroModel<T>],
    readings: &[T],
    gyro: Gyro<'_, T>,
    previous: Option<&Vector3<T>>,
) -> FusedEstimate<T> {
    assert_eq!(
        readings.len() * PROJECTOR_ROWS,
        projector.len(),
        "one reading per sensor"
    );
    if let Gyro::PerTriad(g) = gyro {
        assert_eq!(g.len(), gyros.len(), "one reading per gyro triad");
    }
    let z = project(projector, readings);
    let s = SVector::<T, 6>::from_fn(|i, _| z[6 + i]);
    let g = GyroTerms::of(gyros, gyro);
    // the array's linear solution ŵ = R⁻¹ s (only needed when the gyro does not cover ω)
    let linear = || core.reduced_inverse.map(|ri| ri * s);
    let (start, sign) = start(core, &g, previous, linear);
    let fit = gauss_newton(core, &s, &g, start);
    finish(core, &z, &g, fit, sign, !gyros.is_empty(), linear)
}

/// `z = P A`, one pass over the readings (step 1).
#[inline(always)]
fn project<T: RealField + Copy>(projector: &[T], readings: &[T]) -> [T; PROJECTOR_ROWS] {
    let mut z = [T::zero(); PROJECTOR_ROWS];
    for (p, &a) in projector.chunks_exact(PROJECTOR_ROWS).zip(readings) {
        for (zk, &pk) in z.iter_mut().zip(p) {
            *zk += pk * a;
        }
    }
    z
}

/// What the gyro channels in range say in one sample (step 2 of the module docs).
struct GyroTerms<T: RealField + Copy> {
    /// `Λ = Σ_k Λ_k`, the information of the channels in range (scaled by σ₀²).
    lambda: Matrix3<T>,
    /// `η = Σ_k Λ_k y_k`.
    eta: Vector3<T>,
    /// Bit j set when some triad has channel j in range.
    covered: u8,
    /// Channels in range, over all triads.
    used: u8,
    /// Channels saturated, over all triads.
    saturated: u8,
    /// `Σ sign(y_j)` over the saturated channels j.
    clipped: Vector3<T>,
    /// The fallback rate `Σ_k M_k y_k`.
    fallback_rate: Vector3<T>,
}

impl<T: RealField + Copy> GyroTerms<T> {
    #[inline(always)]
    fn of(gyros: &[GyroModel<T>], gyro: Gyro<'_, T>) -> Self {
        let zero = T::zero();
        let mut t = GyroTerms {
            lambda: Matrix3::zeros(),
            eta: Vector3::zeros(),
            covered: 0,
            used: 0,
            saturated: 0,
            clipped: Vector3::zeros(),
            fallback_rate: Vector3::zeros(),
        };
        for (k, model) in gyros.iter().enumerate() {
            let y = match gyro {
                Gyro::PerTriad(g) => &g[k],
                Gyro::Same(y) => y,
            };
            let mut mask = 0u8;
            // the reading as used: a saturated channel at its limit, however far beyond it
            // the raw reading is (it says only that the rate is at least the range)
            let mut used = *y;
            for j in 0..3 {
                let in_range = match model.range {
                    Some(range) => y[j].abs() < range,
                    None => true,
                };
                if in_range {
                    mask |= 1 << j;
                    t.used += 1;
                } else {
                    t.saturated += 1;
                    let sign = if y[j] > zero { T::one() } else { -T::one() };
                    t.clipped[j] += sign;
                    if let Some(range) = model.range {
                        used[j] = sign * range;
                    }
                }
            }
            let info = &model.information[mask as usize];
            t.lambda += info;
            t.eta += info * used;
            t.covered |= mask;
            t.fallback_rate += model.mix * used;
        }
        t
    }

    /// The gyro channels in range cover all three directions.
    fn full(&self) -> bool {
        self.covered == 0b111
    }
}

/// The starting point of the iteration and how its sign was decided (step 3).
#[inline(always)]
fn start<T: RealField + Copy>(
    core: &FusedCore<T>,
    g: &GyroTerms<T>,
    previous: Option<&Vector3<T>>,
    linear: impl Fn() -> Option<SVector<T, 6>>,
) -> (Vector3<T>, SignSource) {
    let zero = T::zero();
    if g.full() {
        return match cholesky3(&g.lambda, core.pivot) {
            Some(l) => (cholesky_solve(&l, &g.eta), SignSource::Gyro),
            None => (g.fallback_rate, SignSource::Gyro),
        };
    }
    let any_gyro = g.used > 0;
    let from_linear = linear().as_ref().and_then(rate_from_products);
    let candidate = match (any_gyro, previous, from_linear) {
        (true, Some(p), _) => *p,
        (_, _, Some(w)) => w,
        (_, Some(p), None) => *p,
        (_, None, None) => g.fallback_rate,
    };
    let score = g.clipped.dot(&candidate);
    if g.saturated > 0 && score != zero {
        let c = if score < zero { -candidate } else { candidate };
        (c, SignSource::SaturatedGyro)
    } else if any_gyro {
        // the gyro term's log-likelihood ratio of ±candidate is 4 candidate·η
        let c = if candidate.dot(&g.eta) < zero {
            -candidate
        } else {
            candidate
        };
        (c, SignSource::Gyro)
    } else if let Some(p) = previous {
        let c = if candidate.dot(p) < zero {
            -candidate
        } else {
            candidate
        };
        (c, SignSource::Previous)
    } else {
        (candidate, SignSource::Unresolved)
    }
}

/// Where the Gauss–Newton iteration ended (step 4).
struct Fit<T: RealField + Copy> {
    omega: Vector3<T>,
    /// The Cholesky factor of the last Hessian, `None` when it was singular.
    factor: Option<Matrix3<T>>,
    iterations: u32,
    converged: bool,
}

/// Gauss–Newton on the concentrated cost `|s − R w(ω)|² + |y − ω|²_Λ` from `start` (step 4).
#[inline(always)]
fn gauss_newton<T: RealField + Copy>(
    core: &FusedCore<T>,
    s: &SVector<T, 6>,
    g: &GyroTerms<T>,
    start: Vector3<T>,
) -> Fit<T> {
    let (lambda, eta) = (g.lambda, g.eta);
    let r_mat = &core.reduced;
    let mut omega = clamp3(start, core.max_rate);
    let mut residual = s - r_mat * centripetal_vector(&omega);
    let mut factor: Option<Matrix3<T>> = None;
    let mut iterations = 0u32;
    let mut converged = false;
    let rounding = T::default_epsilon() * nalgebra::convert::<f64, T>(64.0);
    let half = nalgebra::convert::<f64, T>(0.5);
    let (s_norm, eta_norm) = (s.lp_norm(1), eta.lp_norm(1));
    while iterations < core.max_iterations {
        iterations += 1;
        let jac = reduced_jacobian(r_mat, &omega);
        let h = jac.tr_mul(&jac) + lambda;
        let gyro_gradient = eta - lambda * omega;
        let grad = jac.tr_mul(&residual) + gyro_gradient;
        let Some(l) = cholesky3(&h, core.pivot) else {
            factor = None;
            break;
        };
        factor = Some(l);
        let delta = cholesky_solve(&l, &grad);
        let decrement = delta.dot(&grad);
        if decrement <= core.tolerance2 || max_abs(&delta) <= rounding * max_abs(&omega) {
            omega = clamp3(omega + delta, core.max_rate);
            converged = true;
            break;
        }
        // backtracking: accept the first step that does not increase the cost
        let mut step = delta;
        let mut accepted = false;
        for _ in 0..4 {
            let candidate = clamp3(omega + step, core.max_rate);
            let d = candidate - omega;
            let r_new = s - r_mat * centripetal_vector(&candidate);
            let change = (r_new - residual).dot(&(r_new + residual))
                - (d.dot(&gyro_gradient) + d.dot(&gyro_gradient))
                + d.dot(&(lambda * d));
            // what rounding makes of a change that is really zero: the residuals cancel
            // against `s` to `ε |s|`, the gyro gradient against `η` to `ε |η|`
            let noise = rounding
                * (s_norm * (r_new.lp_norm(1) + residual.lp_norm(1)) + d.lp_norm(1) * eta_norm);
            if change <= noise {
                omega = candidate;
                residual = r_new;
                accepted = true;
                break;
            }
            step *= half;
        }
        if !accepted {
            break;
        }
    }
    Fit {
        omega,
        factor,
        iterations,
        converged,
    }
}

/// Observability, the fallback and the linear part at the estimate (step 5).
#[inline(always)]
fn finish<T: RealField + Copy>(
    core: &FusedCore<T>,
    z: &[T; PROJECTOR_ROWS],
    g: &GyroTerms<T>,
    fit: Fit<T>,
    sign: SignSource,
    has_gyro: bool,
    linear: impl Fn() -> Option<SVector<T, 6>>,
) -> FusedEstimate<T> {
    let Fit {
        mut omega,
        factor,
        iterations,
        converged,
    } = fit;
    let observable = g.full()
        || factor.is_some_and(|l| {
            core.snr2 * core.sigma0 * core.sigma0 * inverse_trace(&l) <= omega.norm_squared()
        });
    let fallback = !observable && has_gyro;
    let w = if fallback {
        omega = g.fallback_rate;
        centripetal_vector(&omega)
    } else {
        match (observable, if observable { None } else { linear() }) {
            // gyro-free and ω not resolved: f and ω̇ from the linear gyro-free solution
            (false, Some(lin)) => lin,
            _ => centripetal_vector(&omega),
        }
    };
    let x = core.centripetal * w;
    FusedEstimate {
        omega,
        angular_acceleration: Vector3::new(z[0] + x[0], z[1] + x[1], z[2] + x[2]),
        force: Vector3::new(z[3] + x[3], z[4] + x[4], z[5] + x[5]),
        report: FusedReport {
            iterations,
            converged,
            observable,
            fallback,
            sign,
            gyro_channels: g.used,
            saturated_channels: g.saturated,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::centripetal_vector_jacobian;

    #[test]
    fn cholesky_solves_and_refuses_singular_matrices() {
        let h = Matrix3::<f64>::new(4.0, 1.0, 0.5, 1.0, 3.0, -0.2, 0.5, -0.2, 2.0);
        let l = cholesky3(&h, 1e-12).unwrap();
        let b = Vector3::new(1.0, -2.0, 0.5);
        assert!((h * cholesky_solve(&l, &b) - b).norm() < 1e-14);
        assert!((inverse_trace(&l) - h.try_inverse().unwrap().trace()).abs() < 1e-14);
        let singular = Matrix3::new(1.0, 1.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 1.0);
        assert!(cholesky3(&singular, 1e-12).is_none());
        assert!(cholesky3(&Matrix3::<f64>::zeros(), 1e-12).is_none());
        assert!(cholesky3(&(Matrix3::<f64>::identity() * f64::NAN), 1e-12).is_none());
    }

    #[test]
    fn rate_from_products_recovers_the_rate_up_to_sign() {
        for w in [
            Vector3::new(0.3, -1.2, 2.0),
            Vector3::new(-5.0, 0.0, 0.0),
            Vector3::new(0.0, 1e-3, -1e-3),
        ] {
            let got = rate_from_products(&centripetal_vector(&w)).unwrap();
            let got = if got.dot(&w) < 0.0 { -got } else { got };
            assert!((got - w).norm() <= 1e-12 * w.norm(), "{got:?} vs {w:?}");
        }
        assert!(rate_from_products(&SVector::<f64, 6>::zeros()).is_none());
    }

    #[test]
    fn reduced_jacobian_is_r_times_the_jacobian_of_w() {
        let r = SMatrix::<f64, 6, 6>::from_fn(|i, j| ((i * 7 + j * 3) % 5) as f64 - 2.0);
        let w = Vector3::new(0.7, -1.3, 2.1);
        let d = reduced_jacobian(&r, &w) - r * centripetal_vector_jacobian(&w);
        assert!(d.amax() < 1e-14);
    }
}
