//! One calibration problem: the log split into windows at rest and moving samples, which
//! readings are usable, the noise weights, and the per-sample nuisances fitted to them.

use super::forward::{Nuisance, accel_terms, centripetal_matrix, gyro_predicted, rate};
use super::log::CalibrationLog;
use super::params::Params;
use super::rest::RestWindow;
use nalgebra::{Matrix2, Matrix3, SMatrix, Vector2, Vector3};

/// A reading within this fraction of its sensor's range counts as clipped.
pub(crate) const CLIP_FRACTION: f64 = 0.999;

/// Gauss–Newton iterations of one moving sample's nuisance, at most.
const NUISANCE_ITERATIONS: usize = 12;

/// The data of one calibration and the weights its residuals are whitened with.
#[derive(Debug, Clone)]
pub(crate) struct Problem<'a> {
    /// The log.
    pub log: &'a CalibrationLog,
    /// Windows at rest, one gravity vector each.
    pub windows: Vec<RestWindow>,
    /// Moving samples (indices into the log).
    pub moving: Vec<usize>,
    /// Range of each accelerometer (m/s², infinite for none).
    pub accel_range: Vec<f64>,
    /// Range of each gyro triad (rad/s, infinite for none).
    pub gyro_range: Vec<f64>,
    /// Local gravity (m/s²).
    pub gravity: f64,
    /// White-noise std of every channel at rest, accelerometers then gyro channels.
    pub sigma_rest: Vec<f64>,
    /// Residual std of every channel in motion (noise and what the model leaves).
    pub sigma_motion: Vec<f64>,
}

impl Problem<'_> {
    /// Number of accelerometers.
    pub fn accels(&self) -> usize {
        self.log.accels()
    }

    /// Whether accelerometer `i`'s reading `y` is within its range.
    pub fn accel_valid(&self, i: usize, y: f64) -> bool {
        y.abs() < CLIP_FRACTION * self.accel_range[i]
    }

    /// Whether gyro channel `channel` (three per triad) reading `g` is within its range.
    pub fn gyro_valid(&self, channel: usize, g: f64) -> bool {
        g.abs() < CLIP_FRACTION * self.gyro_range[channel / 3]
    }
}

/// The nuisances fitted at the current parameters: one gravity vector per window at rest,
/// one `(f, ω̇, ω)` per moving sample (`None` where the sample's nuisance could not be
/// determined; such samples are left out).
#[derive(Debug, Clone)]
pub(crate) struct Nuisances {
    /// Gravity in the body frame, per window at rest.
    pub window_force: Vec<Vector3<f64>>,
    /// `(f, ω̇, ω)` per moving sample.
    pub moving: Vec<Option<Nuisance>>,
}

/// The whitened cost `½ Σ e²` of one moving sample at nuisance `x`.
pub(crate) fn moving_cost(p: &Params, pr: &Problem, s: usize, x: &Nuisance) -> f64 {
    let n = pr.accels();
    let w = rate(x);
    let wm = centripetal_matrix(&w);
    let mut cost = 0.0;
    for (i, &y) in pr.log.accel(s).iter().enumerate() {
        if pr.accel_valid(i, y) {
            let e = (y - accel_terms(p, i, x, &wm).predicted) / pr.sigma_motion[i];
            cost += e * e;
        }
    }
    for (ch, &g) in pr.log.gyro(s).iter().enumerate() {
        if pr.gyro_valid(ch, g) {
            let e = (g - gyro_predicted(p, ch / 3, ch % 3, &w)) / pr.sigma_motion[n + ch];
            cost += e * e;
        }
    }
    0.5 * cost
}

/// The normal equations of one moving sample's nuisance: `(JᵀJ, Jᵀe, ½ eᵀe)`.
fn moving_normal(
    p: &Params,
    pr: &Problem,
    s: usize,
    x: &Nuisance,
) -> (SMatrix<f64, 9, 9>, Nuisance, f64) {
    let n = pr.accels();
    let w = rate(x);
    let wm = centripetal_matrix(&w);
    let mut h = SMatrix::<f64, 9, 9>::zeros();
    let mut g = Nuisance::zeros();
    let mut cost = 0.0;
    for (i, &y) in pr.log.accel(s).iter().enumerate() {
        if pr.accel_valid(i, y) {
            let t = accel_terms(p, i, x, &wm);
            let sig = pr.sigma_motion[i];
            let e = (y - t.predicted) / sig;
            let j = t.by_nuisance / sig;
            h += j * j.transpose();
            g += j * e;
            cost += e * e;
        }
    }
    for (ch, &gy) in pr.log.gyro(s).iter().enumerate() {
        if pr.gyro_valid(ch, gy) {
            let sig = pr.sigma_motion[n + ch];
            let e = (gy - gyro_predicted(p, ch / 3, ch % 3, &w)) / sig;
            let row = p.g[ch / 3].row(ch % 3).transpose() / sig;
            let mut j = Nuisance::zeros();
            j.fixed_rows_mut::<3>(6).copy_from(&row);
            h += j * j.transpose();
            g += j * e;
            cost += e * e;
        }
    }
    (h, g, 0.5 * cost)
}

/// The rate the gyros of sample `s` read at parameters `p`, by least squares over the
/// channels within range (clipped channels at their reading, a lower bound of the rate,
/// when the others leave a direction unseen); `None` without gyros.
pub(crate) fn gyro_rate(
    p: &Params,
    pr: &Problem,
    s: usize,
    all_channels: bool,
) -> Option<Vector3<f64>> {
    if p.gyros() == 0 {
        return None;
    }
    let n = pr.accels();
    let mut h = Matrix3::zeros();
    let mut r = Vector3::zeros();
    for (ch, &g) in pr.log.gyro(s).iter().enumerate() {
        if all_channels || pr.gyro_valid(ch, g) {
            let (j, m) = (ch / 3, ch % 3);
            let sig = pr.sigma_motion[n + ch];
            let row = p.g[j].row(m).transpose() / sig;
            h += row * row.transpose();
            r += row * ((g - p.c[j][m]) / sig);
        }
    }
    let chol = h.cholesky()?;
    // a direction no valid channel sees: start from every channel instead
    let eig = h.symmetric_eigenvalues();
    if eig.min() < 1e-9 * eig.max() {
        return if all_channels {
            None
        } else {
            gyro_rate(p, pr, s, true)
        };
    }
    Some(chol.solve(&r))
}

/// `f` and `ω̇` by weighted least squares at a given rate `w` (the gyro-aided solve).
pub(crate) fn linear_part(
    p: &Params,
    pr: &Problem,
    s: usize,
    w: &Vector3<f64>,
) -> Option<Nuisance> {
    let wm = centripetal_matrix(w);
    let mut x = Nuisance::zeros();
    x.fixed_rows_mut::<3>(6).copy_from(w);
    let mut h = SMatrix::<f64, 6, 6>::zeros();
    let mut g = SMatrix::<f64, 6, 1>::zeros();
    for (i, &y) in pr.log.accel(s).iter().enumerate() {
        if pr.accel_valid(i, y) {
            let t = accel_terms(p, i, &x, &wm);
            let sig = pr.sigma_motion[i];
            let j = t.by_nuisance.fixed_rows::<6>(0) / sig;
            h += j * j.transpose();
            g += j * ((y - t.predicted) / sig);
        }
    }
    let d = h.cholesky()?.solve(&g);
    for k in 0..6 {
        x[k] += d[k];
    }
    Some(x)
}

/// The nuisance of moving sample `s` at parameters `p`, by damped Gauss–Newton from `start`
/// (or from the gyros' rate); `None` when the readings within range cannot determine it.
pub(crate) fn solve_moving(
    p: &Params,
    pr: &Problem,
    s: usize,
    start: Option<&Nuisance>,
) -> Option<Nuisance> {
    let mut x = match start {
        Some(x) => *x,
        None => {
            let w = gyro_rate(p, pr, s, false).unwrap_or_else(Vector3::zeros);
            linear_part(p, pr, s, &w)?
        }
    };
    for _ in 0..NUISANCE_ITERATIONS {
        let (h, g, cost) = moving_normal(p, pr, s, &x);
        let mut step = h.cholesky()?.solve(&g);
        // the Gauss–Newton decrease it predicts; below this fraction of the cost, done
        if step.dot(&g) <= 1e-14 * cost.max(1e-300) {
            break;
        }
        let mut accepted = false;
        for _ in 0..8 {
            let trial = x + step;
            let c2 = moving_cost(p, pr, s, &trial);
            if c2.is_finite() && c2 <= cost {
                x = trial;
                accepted = true;
                break;
            }
            step *= 0.5;
        }
        if !accepted {
            break;
        }
    }
    x.iter().all(|v| v.is_finite()).then_some(x)
}

/// Two unit vectors orthogonal to `u` and to each other.
pub(crate) fn tangent_basis(u: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let pick = if u.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let e1 = u.cross(&pick).normalize();
    let e2 = u.cross(&e1);
    (e1, e2)
}

/// The gravity vector of window `w` at parameters `p`: `|f| = g` and the window's mean
/// readings fitted by least squares, from `start` (or from the unconstrained fit).
pub(crate) fn solve_window(
    p: &Params,
    pr: &Problem,
    w: usize,
    start: Option<&Vector3<f64>>,
) -> Vector3<f64> {
    let win = &pr.windows[w];
    let n = pr.accels();
    let valid: Vec<bool> = (0..n)
        .map(|i| pr.accel_valid(i, win.accel_mean[i]))
        .collect();
    let mut f = match start {
        Some(f) => *f,
        None => {
            let mut h = Matrix3::zeros();
            let mut r = Vector3::zeros();
            for i in (0..n).filter(|&i| valid[i]) {
                let k = p.k[i] / pr.sigma_rest[i];
                h += k * k.transpose();
                r += k * ((win.accel_mean[i] - p.b[i]) / pr.sigma_rest[i]);
            }
            let f = h.cholesky().map(|c| c.solve(&r)).unwrap_or_else(Vector3::z);
            if f.norm() > 0.0 { f } else { Vector3::z() }
        }
    };
    f = f.normalize() * pr.gravity;
    for _ in 0..20 {
        let (e1, e2) = tangent_basis(&(f / pr.gravity));
        let mut h = Matrix2::zeros();
        let mut r = Vector2::zeros();
        for i in (0..n).filter(|&i| valid[i]) {
            let sig = pr.sigma_rest[i];
            let e = (win.accel_mean[i] - p.k[i].dot(&f) - p.b[i]) / sig;
            let j = Vector2::new(p.k[i].dot(&e1), p.k[i].dot(&e2)) * (pr.gravity / sig);
            h += j * j.transpose();
            r += j * e;
        }
        let Some(chol) = h.cholesky() else { break };
        let d = chol.solve(&r);
        let next = (f / pr.gravity + e1 * d.x + e2 * d.y).normalize() * pr.gravity;
        let moved = (next - f).norm();
        f = next;
        if moved < 1e-13 * pr.gravity {
            break;
        }
    }
    f
}

/// Every nuisance at parameters `p`, warm-started from `start` where given.
pub(crate) fn solve_all(p: &Params, pr: &Problem, start: Option<&Nuisances>) -> Nuisances {
    use rayon::prelude::*;
    let window_force = (0..pr.windows.len())
        .map(|w| solve_window(p, pr, w, start.map(|s| &s.window_force[w])))
        .collect();
    let moving = pr
        .moving
        .par_iter()
        .enumerate()
        .map(|(m, &s)| {
            let from = start.and_then(|st| st.moving[m].as_ref());
            solve_moving(p, pr, s, from).or_else(|| from.and_then(|_| solve_moving(p, pr, s, None)))
        })
        .collect();
    Nuisances {
        window_force,
        moving,
    }
}

/// The whitened cost `½ Σ e²` of the whole problem at `p` with nuisances `x`.
pub(crate) fn total_cost(p: &Params, pr: &Problem, x: &Nuisances) -> f64 {
    use rayon::prelude::*;
    let rest: f64 = (0..pr.windows.len())
        .map(|w| window_cost(p, pr, w, &x.window_force[w]))
        .sum();
    let moving: f64 = pr
        .moving
        .par_iter()
        .zip(&x.moving)
        .filter_map(|(&s, x)| x.as_ref().map(|x| moving_cost(p, pr, s, x)))
        .sum();
    rest + moving
}

/// The whitened cost of window `w` at gravity `f`: its mean readings weighted by its count
/// (the spread within the window does not depend on the parameters).
pub(crate) fn window_cost(p: &Params, pr: &Problem, w: usize, f: &Vector3<f64>) -> f64 {
    let win = &pr.windows[w];
    let n = pr.accels();
    let count = win.count() as f64;
    let mut cost = 0.0;
    for i in 0..n {
        if pr.accel_valid(i, win.accel_mean[i]) {
            let e = (win.accel_mean[i] - p.k[i].dot(f) - p.b[i]) / pr.sigma_rest[i];
            cost += count * e * e;
        }
    }
    for (ch, &g) in win.gyro_mean.iter().enumerate() {
        let e = (g - p.c[ch / 3][ch % 3]) / pr.sigma_rest[n + ch];
        cost += count * e * e;
    }
    0.5 * cost
}
