//! Gyro-free layouts of fewer than 12 sensors are identifiable only where the nuisance
//! columns `[F C]` lose rank (generically they have rank `min(N, 9)` and leave nothing of ω̇
//! for N < 12). The regularised criterion leads the optimiser close to such a layout; this
//! module lands on it and finishes there:
//!
//! * **projection** onto `{rank N ≤ r}` by Gauss–Newton on the tail `U⊥ᵀ N V⊥` (the normal
//!   coordinates of the rank-r manifold, `U⊥`, `V⊥` the singular vectors beyond the r-th),
//!   minimum-norm steps, quadratic convergence to a layout whose tail is at rounding level;
//! * **polish**: L-BFGS on the exact criterion restricted to the manifold, with gradients
//!   projected on its tangent space (the null space of the tail's Jacobian) and every trial
//!   point projected back (a retraction).

use super::objective::{Gradient, Row, Spec, Stage, evaluate};
use super::optimize::{Control, Lbfgs};
use super::space::{Point, RowJacobian, Space};
use faer::Mat;
use nalgebra::{DMatrix, DVector, SVector};
use std::collections::VecDeque;

/// The nuisance matrix of `rows` (n × 9).
fn nuisance(rows: &[Row]) -> Mat<f64> {
    let nu: Vec<SVector<f64, 9>> = rows.iter().map(Row::nuisance).collect();
    Mat::from_fn(rows.len(), 9, |i, j| nu[i][j])
}

/// The tail `U⊥ᵀ N V⊥` (as a vector) at `pt` for rank `r`, its Jacobian with respect to the
/// continuous parameters, and the largest singular value.
fn tail(space: &Space, pt: &Point, r: usize) -> Option<(DVector<f64>, DMatrix<f64>, f64)> {
    let mut jac: Vec<RowJacobian> = Vec::new();
    let rows = space.rows_with(pt, Some(&mut jac));
    let n = rows.len();
    let m = nuisance(&rows);
    let svd = m.svd().ok()?;
    let (u, v) = (svd.U(), svd.V());
    let s0 = svd.S().column_vector()[0];
    let (cu, cv) = (n - r, 9 - r);
    let nx = pt.x.len();
    // N V⊥ (n × cv), then U⊥ᵀ (N V⊥)
    let nv = DMatrix::from_fn(n, cv, |i, b| {
        (0..9).map(|k| m[(i, k)] * v[(k, r + b)]).sum::<f64>()
    });
    let c = DVector::from_fn(cu * cv, |ab, _| {
        let (a, b) = (ab / cv, ab % cv);
        (0..n).map(|i| u[(i, r + a)] * nv[(i, b)]).sum::<f64>()
    });
    let mut a = DMatrix::zeros(cu * cv, nx);
    let nf = space.fixed.len();
    for (k, j) in jac.iter().enumerate() {
        let i = nf + k;
        let dn = space.nuisance_jacobian(&rows[i], j); // 9 × 6
        let width = space.unit_params();
        // V⊥ᵀ dn: cv × width
        let vdn = DMatrix::from_fn(cv, width, |b, col| {
            (0..9).map(|kk| v[(kk, r + b)] * dn[(kk, col)]).sum::<f64>()
        });
        for aa in 0..cu {
            let ui = u[(i, r + aa)];
            if ui == 0.0 {
                continue;
            }
            for b in 0..cv {
                for col in 0..width {
                    a[(aa * cv + b, j.offset + col)] += ui * vdn[(b, col)];
                }
            }
        }
    }
    Some((c, a, s0))
}

/// `A⁺ b` (minimum norm) and an orthonormal basis (columns) of the row space of `A`, by SVD,
/// singular values below `1e-10 σ_max` dropped.
fn pinv_solve(a: &DMatrix<f64>, b: &DVector<f64>) -> Option<(DVector<f64>, DMatrix<f64>)> {
    let (m, n) = a.shape();
    if m == 0 {
        return Some((DVector::zeros(n), DMatrix::zeros(n, 0)));
    }
    let f = Mat::from_fn(m, n, |i, j| a[(i, j)]).thin_svd().ok()?;
    let (u, s, v) = (f.U(), f.S().column_vector(), f.V());
    let k = s.nrows();
    let smax = if k > 0 { s[0] } else { 0.0 };
    let keep: Vec<usize> = (0..k)
        .filter(|&j| s[j] > 1e-10 * smax && s[j] > 0.0)
        .collect();
    let mut x = DVector::zeros(n);
    for &j in &keep {
        let coef = (0..m).map(|i| u[(i, j)] * b[i]).sum::<f64>() / s[j];
        for i in 0..n {
            x[i] += coef * v[(i, j)];
        }
    }
    let basis = DMatrix::from_fn(n, keep.len(), |i, c| v[(i, keep[c])]);
    Some((x, basis))
}

/// Tail norm below which a layout counts as on the manifold, relative to `σ_max` of `N`.
const ON_MANIFOLD: f64 = 1e-14;

/// Project `pt` onto `{rank N ≤ r}`; `None` when Gauss–Newton does not get there.
pub(crate) fn project(space: &Space, pt: &Point, r: usize) -> Option<Point> {
    let mut pt = pt.clone();
    if space.n_rows() <= r || r >= 9 {
        return Some(pt);
    }
    let mut last = f64::INFINITY;
    for _ in 0..60 {
        let (c, a, s0) = tail(space, &pt, r)?;
        let norm = c.norm();
        if norm <= ON_MANIFOLD * s0 {
            space.normalize(&mut pt);
            return Some(pt);
        }
        let (dx, _) = pinv_solve(&a, &c)?;
        // damped when a full step does not reduce the tail
        let mut step = 1.0;
        let mut next = pt.clone();
        loop {
            for (x, d) in next.x.iter_mut().zip(pt.x.iter().zip(dx.iter())) {
                *x = d.0 - step * d.1;
            }
            let t = tail(space, &next, r)?.0.norm();
            if t < norm || step < 1e-3 {
                break;
            }
            step *= 0.5;
        }
        if norm.is_nan() || norm >= last * 1.5 {
            return None;
        }
        last = norm;
        pt = next;
    }
    None
}

/// The tangent projection `(I − B Bᵀ) g` of `g` at `pt` (`B` the row space of the tail's
/// Jacobian).
fn tangent(space: &Space, pt: &Point, r: usize, g: &[f64]) -> Option<Vec<f64>> {
    if space.n_rows() <= r || r >= 9 {
        return Some(g.to_vec());
    }
    let (c, a, _) = tail(space, pt, r)?;
    let (_, basis) = pinv_solve(&a, &c)?;
    let gv = DVector::from_column_slice(g);
    let out = &gv - &basis * (basis.transpose() * &gv);
    Some(out.as_slice().to_vec())
}

fn value_grad(
    space: &Space,
    spec: &Spec,
    stage: &Stage,
    pt: &Point,
    r: usize,
) -> Option<(f64, Vec<f64>)> {
    let mut jac = Vec::new();
    let rows = space.rows_with(pt, Some(&mut jac));
    let mut g = Gradient::zeros(rows.len());
    let v = evaluate(&rows, spec, stage, Some(&mut g))?;
    let mut gx = vec![0.0; pt.x.len()];
    space.chain(&jac, &g, &mut gx);
    Some((v, tangent(space, pt, r, &gx)?))
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Minimise the criterion of `stage` over `{rank N ≤ r}` from `pt` (projected first); the
/// final point and value.
pub(crate) fn polish(
    space: &Space,
    spec: &Spec,
    stage: &Stage,
    pt: &Point,
    r: usize,
    opts: &Lbfgs,
    control: &Control<'_>,
) -> Option<(Point, f64)> {
    let mut pt = project(space, pt, r)?;
    control.count();
    let (mut fx, mut g) = value_grad(space, spec, stage, &pt, r)?;
    let mut hist: VecDeque<(Vec<f64>, Vec<f64>, f64)> = VecDeque::new();
    let mut flat = 0;
    for _ in 0..opts.max_iter {
        if control.should_stop() {
            break;
        }
        let gmax = g.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        if gmax.is_nan() || gmax <= opts.gtol {
            break;
        }
        let mut d = g.clone();
        let mut alphas = Vec::new();
        for (s, y, rho) in hist.iter().rev() {
            let a = rho * dot(s, &d);
            d.iter_mut().zip(y).for_each(|(di, yi)| *di -= a * yi);
            alphas.push(a);
        }
        if let Some((s, y, _)) = hist.back() {
            let gamma = dot(s, y) / dot(y, y);
            d.iter_mut().for_each(|v| *v *= gamma);
        }
        for ((s, y, rho), a) in hist.iter().zip(alphas.iter().rev()) {
            let b = rho * dot(y, &d);
            d.iter_mut().zip(s).for_each(|(di, si)| *di += (a - b) * si);
        }
        let mut d: Vec<f64> = tangent(space, &pt, r, &d)?.iter().map(|v| -v).collect();
        let mut slope = dot(&d, &g);
        if slope.is_nan() || slope >= 0.0 {
            hist.clear();
            d = g.iter().map(|v| -v).collect();
            slope = dot(&d, &g);
        }
        let mut step = if hist.is_empty() {
            (0.05 / gmax).min(1.0)
        } else {
            1.0
        };
        let mut accepted = None;
        for _ in 0..40 {
            let mut trial = pt.clone();
            trial
                .x
                .iter_mut()
                .zip(&d)
                .for_each(|(x, di)| *x += step * di);
            control.count();
            let next = project(space, &trial, r)
                .and_then(|p| value_grad(space, spec, stage, &p, r).map(|vg| (p, vg)));
            match next {
                Some((p, (ft, gt))) if ft <= fx + 1e-4 * step * slope => {
                    accepted = Some((p, ft, gt));
                    break;
                }
                _ => step *= 0.5,
            }
        }
        let Some((next, ft, gt)) = accepted else {
            break;
        };
        let s: Vec<f64> = next.x.iter().zip(&pt.x).map(|(a, b)| a - b).collect();
        let y: Vec<f64> = gt.iter().zip(&g).map(|(a, b)| a - b).collect();
        let sy = dot(&s, &y);
        if sy > 1e-12 * dot(&s, &s).sqrt() * dot(&y, &y).sqrt() {
            if hist.len() == opts.memory {
                hist.pop_front();
            }
            hist.push_back((s, y, 1.0 / sy));
        }
        let decrease = (fx - ft) / fx.abs().max(f64::MIN_POSITIVE);
        flat = if decrease < opts.ftol { flat + 1 } else { 0 };
        pt = next;
        fx = ft;
        g = gt;
        if flat >= 3 {
            break;
        }
    }
    Some((pt, fx))
}

/// The singular values of the whole layout's nuisance, descending.
pub(crate) fn nuisance_singular_values(rows: &[Row]) -> Option<Vec<f64>> {
    let f = nuisance(rows).singular_values().ok()?;
    let mut s = f;
    s.sort_by(|a, b| b.total_cmp(a));
    Some(s)
}
