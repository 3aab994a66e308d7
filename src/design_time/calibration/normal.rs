//! The normal equations of the calibration parameters with the nuisances eliminated.
//!
//! Every sample (a window at rest or a moving sample) has its own nuisance `x_s`; the
//! Gauss–Newton system of `(θ, x_1, …, x_T)` is block-arrow shaped, and eliminating each
//! `x_s` (the Schur complement, as in bundle adjustment) leaves
//!
//! ```text
//! S = Σ_s (J_θᵀ J_θ − J_θᵀ J_x (J_xᵀ J_x)⁻¹ J_xᵀ J_θ),   g = Σ_s (J_θᵀ e − J_θᵀ J_x (J_xᵀ J_x)⁻¹ J_xᵀ e)
//! ```
//!
//! over the whitened residuals `e` and Jacobians of each sample: the information about θ
//! with the nuisances profiled out (`docs/calibration.md` §4). The cost is linear in the
//! number of samples: each moving sample adds a rank-9 term, accumulated in blocks of
//! samples by one matrix product each, in parallel.

use super::forward::{accel_terms, centripetal_matrix, gyro_predicted, rate};
use super::params::{PER_ACCEL, Params};
use super::problem::{Nuisances, Problem, tangent_basis};
use faer::linalg::matmul::triangular::{BlockStructure, matmul};
use faer::{Accum, Mat, Par};
use nalgebra::{SMatrix, SVector};
use rayon::prelude::*;

/// Moving samples per block of the rank updates.
const BLOCK: usize = 64;

/// The reduced normal equations: information `S`, gradient `g = Jᵀe` (the descent
/// direction of `½ eᵀe` is `+g`), and the cost `½ eᵀe`.
#[derive(Debug, Clone)]
pub(crate) struct Normal {
    pub s: Mat<f64>,
    pub g: Vec<f64>,
    pub cost: f64,
}

/// [`Normal`] while it is summed: `S` as a plain column-major buffer (its lower triangle).
struct Sums {
    dim: usize,
    s: Vec<f64>,
    g: Vec<f64>,
    cost: f64,
}

impl Sums {
    fn zeros(dim: usize) -> Self {
        Self {
            dim,
            s: vec![0.0; dim * dim],
            g: vec![0.0; dim],
            cost: 0.0,
        }
    }

    fn add(mut self, other: &Sums) -> Self {
        for (a, b) in self.s.iter_mut().zip(&other.s) {
            *a += b;
        }
        for (a, b) in self.g.iter_mut().zip(&other.g) {
            *a += b;
        }
        self.cost += other.cost;
        self
    }

    /// The finished equations, the upper triangle copied from the lower.
    fn finish(self) -> Normal {
        let d = self.dim;
        let s = Mat::from_fn(d, d, |r, c| {
            if r >= c {
                self.s[c * d + r]
            } else {
                self.s[r * d + c]
            }
        });
        Normal {
            s,
            g: self.g,
            cost: self.cost,
        }
    }
}

/// A column-major block of `dim` rows and `cols` columns, cleared after each flush.
struct Block {
    dim: usize,
    cols: usize,
    data: Vec<f64>,
}

impl Block {
    fn new(dim: usize, cols: usize) -> Self {
        Self {
            dim,
            cols,
            data: vec![0.0; dim * cols],
        }
    }
}

/// One reading's whitened residual and Jacobians: `params` holds `(flat index, value)`
/// pairs of its derivative by θ.
struct Row<const Q: usize> {
    e: f64,
    by_nuisance: SVector<f64, Q>,
    params: [(usize, f64); PER_ACCEL],
    len: usize,
}

/// Add one sample's rows to `acc`: the plain part to `S` (lower triangle and diagonal)
/// and `g`, the eliminated part's factor `J_θᵀ J_x L⁻ᵀ` into `block` columns `col..col + Q`
/// (with `L Lᵀ = J_xᵀ J_x`), and its share of the gradient.
fn add_sample<const Q: usize>(rows: &[Row<Q>], acc: &mut Sums, block: &mut Block, col: usize) {
    let d = acc.dim;
    let mut v = SMatrix::<f64, Q, Q>::zeros();
    let mut gn = SVector::<f64, Q>::zeros();
    for r in rows {
        v += r.by_nuisance * r.by_nuisance.transpose();
        gn += r.by_nuisance * r.e;
        acc.cost += 0.5 * r.e * r.e;
        for a in 0..r.len {
            let (ia, va) = r.params[a];
            acc.g[ia] += va * r.e;
            for b in 0..r.len {
                let (ib, vb) = r.params[b];
                if ib <= ia {
                    acc.s[ib * d + ia] += va * vb;
                }
            }
        }
    }
    // a nuisance direction the sample cannot see (without a gyro, the rate of a sample at
    // rest) has no information and nothing to eliminate: a ridge of 1e-12 of the trace
    // keeps the factor finite without moving the rest
    let ridge = 1e-12 * v.trace() / Q as f64;
    for d in 0..Q {
        v[(d, d)] += ridge;
    }
    let Some(chol) = v.cholesky() else { return };
    let Some(l_inv) = chol.l().try_inverse() else {
        return;
    };
    let z_gn = l_inv * gn;
    for r in rows {
        let z = l_inv * r.by_nuisance;
        // g −= J_θᵀ J_x V⁻¹ J_xᵀ e, one reading at a time: its row times zᵀ z_gn
        let d = z.dot(&z_gn);
        for a in 0..r.len {
            let (ia, va) = r.params[a];
            acc.g[ia] -= va * d;
            for q in 0..Q {
                block.data[(col + q) * block.dim + ia] += va * z[q];
            }
        }
    }
}

/// The rows of a moving sample with readings `accel`, `gyro` at nuisance `x`.
fn moving_rows(
    p: &Params,
    pr: &Problem,
    accel: &[f64],
    gyro: &[f64],
    x: &super::forward::Nuisance,
) -> Vec<Row<9>> {
    let n = pr.accels();
    let w = rate(x);
    let wm = centripetal_matrix(&w);
    let mut rows = Vec::with_capacity(n + 3 * p.gyros());
    for (i, &y) in accel.iter().enumerate() {
        if !pr.accel_valid(i, y) {
            continue;
        }
        let t = accel_terms(p, i, x, &wm);
        let sig = pr.sigma_motion[i];
        let base = Params::accel_base(i);
        let mut params = [(0, 0.0); PER_ACCEL];
        for (q, v) in t.by_params.iter().enumerate() {
            params[q] = (base + q, v / sig);
        }
        rows.push(Row {
            e: (y - t.predicted) / sig,
            by_nuisance: t.by_nuisance / sig,
            params,
            len: PER_ACCEL,
        });
    }
    for (ch, &g) in gyro.iter().enumerate() {
        if !pr.gyro_valid(ch, g) {
            continue;
        }
        let (j, m) = (ch / 3, ch % 3);
        let sig = pr.sigma_motion[n + ch];
        let base = Params::gyro_base(n, j);
        let mut by_nuisance = SVector::<f64, 9>::zeros();
        by_nuisance
            .fixed_rows_mut::<3>(6)
            .copy_from(&(p.g[j].row(m).transpose() / sig));
        let mut params = [(0, 0.0); PER_ACCEL];
        params[0] = (base + 3 * m, w.x / sig);
        params[1] = (base + 3 * m + 1, w.y / sig);
        params[2] = (base + 3 * m + 2, w.z / sig);
        params[3] = (base + 9 + m, 1.0 / sig);
        rows.push(Row {
            e: (g - gyro_predicted(p, j, m, &w)) / sig,
            by_nuisance,
            params,
            len: 4,
        });
    }
    rows
}

/// The rows of window `w` at gravity `f`: its mean readings, weighted by its count, with
/// the nuisance the two directions tangent to the sphere `|f| = g`.
fn window_rows(p: &Params, pr: &Problem, w: usize, f: &nalgebra::Vector3<f64>) -> Vec<Row<2>> {
    window_rows_of(p, pr, &pr.windows[w], f)
}

fn window_rows_of(
    p: &Params,
    pr: &Problem,
    win: &super::rest::RestWindow,
    f: &nalgebra::Vector3<f64>,
) -> Vec<Row<2>> {
    let n = pr.accels();
    let root = (win.count() as f64).sqrt();
    let (e1, e2) = tangent_basis(&(f / pr.gravity));
    let mut rows = Vec::with_capacity(n + 3 * p.gyros());
    for i in 0..n {
        let y = win.accel_mean[i];
        if !pr.accel_valid(i, y) {
            continue;
        }
        let sc = root / pr.sigma_rest[i];
        let base = Params::accel_base(i);
        let mut params = [(0, 0.0); PER_ACCEL];
        params[0] = (base, f.x * sc);
        params[1] = (base + 1, f.y * sc);
        params[2] = (base + 2, f.z * sc);
        params[3] = (base + 3, sc);
        rows.push(Row {
            e: (y - p.k[i].dot(f) - p.b[i]) * sc,
            by_nuisance: SVector::<f64, 2>::new(p.k[i].dot(&e1), p.k[i].dot(&e2))
                * (pr.gravity * sc),
            params,
            len: 4,
        });
    }
    for (ch, &g) in win.gyro_mean.iter().enumerate() {
        let (j, m) = (ch / 3, ch % 3);
        let sc = root / pr.sigma_rest[n + ch];
        let mut params = [(0, 0.0); PER_ACCEL];
        params[0] = (Params::gyro_base(n, j) + 9 + m, sc);
        rows.push(Row {
            e: (g - p.c[j][m]) * sc,
            by_nuisance: SVector::<f64, 2>::zeros(),
            params,
            len: 1,
        });
    }
    rows
}

/// Subtract `block · blockᵀ` from the lower triangle of `acc.s`, then clear the block.
fn flush(acc: &mut Sums, block: &mut Block) {
    let m = faer::MatRef::from_column_major_slice(&block.data, block.dim, block.cols);
    let dst = faer::MatMut::from_column_major_slice_mut(&mut acc.s, acc.dim, acc.dim);
    matmul(
        dst,
        BlockStructure::TriangularLower,
        Accum::Add,
        m,
        BlockStructure::Rectangular,
        m.transpose(),
        BlockStructure::Rectangular,
        -1.0,
        Par::Seq,
    );
    block.data.fill(0.0);
}

/// The reduced normal equations of the whole problem at `p`, nuisances `x`.
pub(crate) fn reduced_normal(p: &Params, pr: &Problem, x: &Nuisances) -> Normal {
    let dim = p.dim();
    let items: Vec<(usize, &super::forward::Nuisance)> = pr
        .moving
        .iter()
        .zip(&x.moving)
        .filter_map(|(&s, x)| x.as_ref().map(|x| (s, x)))
        .collect();
    let parts = rayon::current_num_threads().max(1) * 2;
    let per = items.len().div_ceil(parts).max(1);
    let moving = items
        .par_chunks(per)
        .map(|chunk| {
            let mut acc = Sums::zeros(dim);
            let mut block = Block::new(dim, 9 * BLOCK);
            for samples in chunk.chunks(BLOCK) {
                for (q, &(s, xs)) in samples.iter().enumerate() {
                    let rows = moving_rows(p, pr, pr.log.accel(s), pr.log.gyro(s), xs);
                    add_sample(&rows, &mut acc, &mut block, 9 * q);
                }
                flush(&mut acc, &mut block);
            }
            acc
        })
        .reduce(|| Sums::zeros(dim), |a, b| a.add(&b));
    let mut rest = Sums::zeros(dim);
    let mut block = Block::new(dim, 2);
    for (w, f) in x.window_force.iter().enumerate() {
        let rows = window_rows(p, pr, w, f);
        add_sample(&rows, &mut rest, &mut block, 0);
        flush(&mut rest, &mut block);
    }
    moving.add(&rest).finish()
}

/// The reduced information of one moving sample with readings `accel`, `gyro` at nuisance
/// `x` (whitened with the problem's weights in motion).
pub(crate) fn sample_information(
    p: &Params,
    pr: &Problem,
    accel: &[f64],
    gyro: &[f64],
    x: &super::forward::Nuisance,
) -> Mat<f64> {
    let dim = p.dim();
    let mut acc = Sums::zeros(dim);
    let mut block = Block::new(dim, 9);
    let rows = moving_rows(p, pr, accel, gyro, x);
    add_sample(&rows, &mut acc, &mut block, 0);
    flush(&mut acc, &mut block);
    acc.finish().s
}

/// The reduced information of one window at rest of `count` samples with gravity `f`,
/// its readings as the model predicts them.
pub(crate) fn window_information(
    p: &Params,
    pr: &Problem,
    f: &nalgebra::Vector3<f64>,
    count: usize,
) -> Mat<f64> {
    let dim = p.dim();
    let n = pr.accels();
    let mut acc = Sums::zeros(dim);
    let mut block = Block::new(dim, 2);
    let win = super::rest::RestWindow {
        interval: 0,
        range: (0, count),
        accel_mean: (0..n).map(|i| p.k[i].dot(f) + p.b[i]).collect(),
        gyro_mean: (0..3 * p.gyros()).map(|ch| p.c[ch / 3][ch % 3]).collect(),
        sum_squares: vec![0.0; n + 3 * p.gyros()],
    };
    let rows = window_rows_of(p, pr, &win, f);
    add_sample(&rows, &mut acc, &mut block, 0);
    flush(&mut acc, &mut block);
    acc.finish().s
}
