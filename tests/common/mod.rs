//! Shared test support for the integration tests: proptest strategies for layouts, motions
//! and rotations, an independent genericity check, and small numerical helpers.
//!
//! Ranges (SI): sensor positions at 0.02–0.5 m from the reference point in random
//! directions, random unit sensing axes (uniform on the sphere), noise std 1e-4–1e-2 m/s²
//! (log-uniform), |f| ≤ 30 m/s² (≈ 3 g), |ω| ≤ 10 rad/s, |ω̇| ≤ 50 rad/s², paper lever arms
//! l = 0.01–1 m, rotations uniform on SO(3) (Shoemake's quaternion).
#![allow(dead_code)]

pub mod centripetal;
pub mod compensate;
pub mod dd;
pub mod fused;
pub mod placement;
pub mod solve;

use leverarm::array::{AccelArray, Accelerometer, Layout, triad};
use leverarm::design::Observability;
use leverarm::model::Regressor;
use leverarm::solve::DynEstimator;
use nalgebra::{DMatrix, DVector, Quaternion, Rotation3, UnitQuaternion, Vector3};
use proptest::prelude::*;
use proptest::strategy::ValueTree;
use proptest::test_runner::{Config, RngSeed, TestRunner};
use std::f64::consts::TAU;

/// Smallest distance of a random sensor from the reference point, m.
pub const MIN_RADIUS: f64 = 0.02;
/// Largest distance of a random sensor from the reference point, m.
pub const MAX_RADIUS: f64 = 0.5;
/// Largest specific force of a random motion, m/s².
pub const MAX_FORCE: f64 = 30.0;
/// Largest body rate of a random motion, rad/s.
pub const MAX_RATE: f64 = 10.0;
/// Largest angular acceleration of a random motion, rad/s².
pub const MAX_ANGULAR_ACCEL: f64 = 50.0;

/// A draw counts as degenerate (near-singular geometry) when a singular value that generic
/// geometry makes non-zero is below this fraction of the largest one, in the independent
/// check [`Genericity`]. That is 1000 times the library's default rank tolerance (1e-9), so a
/// draw that passes is far from every rank decision the library makes.
pub const GENERIC_MARGIN: f64 = 1e-6;

/// Unit round-off of f64 (`f64::EPSILON`), the base of every rounding tolerance.
pub const EPS: f64 = f64::EPSILON;

/// proptest configuration: `cases` cases, a fixed seed (reproducible in CI), no failure
/// files written into the source tree.
pub fn config(cases: u32) -> Config {
    Config {
        cases,
        failure_persistence: None,
        rng_seed: RngSeed::Fixed(0x1e7e_4a4d),
        ..Config::default()
    }
}

/// Draw one value from a strategy outside `proptest!` (for counting experiments).
pub fn draw<S: Strategy>(strategy: &S, runner: &mut TestRunner) -> S::Value {
    strategy
        .new_tree(runner)
        .expect("strategy without filters")
        .current()
}

/// A deterministic runner for [`draw`].
pub fn runner() -> TestRunner {
    TestRunner::deterministic()
}

/// A unit vector, uniform on the sphere.
pub fn unit_vector() -> impl Strategy<Value = Vector3<f64>> + Clone {
    (-1.0f64..=1.0, 0.0f64..TAU).prop_map(|(z, phi)| {
        let r = (1.0 - z * z).max(0.0).sqrt();
        Vector3::new(r * phi.cos(), r * phi.sin(), z)
    })
}

/// A vector in a random direction with magnitude uniform in `[0, max]`.
pub fn vector_up_to(max: f64) -> impl Strategy<Value = Vector3<f64>> + Clone {
    (unit_vector(), 0.0f64..=max).prop_map(|(d, m)| d * m)
}

/// A sensor position: random direction, distance uniform in [`MIN_RADIUS`, `MAX_RADIUS`].
pub fn position() -> impl Strategy<Value = Vector3<f64>> + Clone {
    (unit_vector(), MIN_RADIUS..=MAX_RADIUS).prop_map(|(d, r)| d * r)
}

/// One single-axis accelerometer at a random position with a random unit axis.
pub fn accelerometer() -> impl Strategy<Value = Accelerometer> + Clone {
    (position(), unit_vector())
        .prop_map(|(p, u)| Accelerometer::new(p, u).expect("finite, unit axis"))
}

/// A layout of `n` random single-axis accelerometers (generic geometry with probability 1).
pub fn generic_layout(n: std::ops::RangeInclusive<usize>) -> impl Strategy<Value = Layout> + Clone {
    // continuous draws never coincide, but shrinking can make two sensors equal
    proptest::collection::vec(accelerometer(), n)
        .prop_filter_map("two sensors coincide", |s| Layout::new(s).ok())
}

/// A white-noise std, log-uniform in 1e-4–1e-2 m/s².
pub fn noise_std() -> impl Strategy<Value = f64> + Clone {
    (-4.0f64..=-2.0).prop_map(|e| 10f64.powf(e))
}

/// A generic layout with one random noise std per sensor (unequal weights).
pub fn layout_with_noise(
    n: std::ops::RangeInclusive<usize>,
) -> impl Strategy<Value = (Layout, Vec<f64>)> + Clone {
    generic_layout(n).prop_flat_map(|layout| {
        let len = layout.len();
        (
            Just(layout),
            proptest::collection::vec(noise_std(), len..=len),
        )
    })
}

/// A rotation, uniform on SO(3) (Shoemake 1992: a uniform unit quaternion from three
/// uniforms).
pub fn rotation() -> impl Strategy<Value = Rotation3<f64>> + Clone {
    (0.0f64..1.0, 0.0f64..1.0, 0.0f64..1.0).prop_map(|(u1, u2, u3)| {
        let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
        let q = Quaternion::new(
            b * (TAU * u3).cos(),
            a * (TAU * u2).sin(),
            a * (TAU * u2).cos(),
            b * (TAU * u3).sin(),
        );
        UnitQuaternion::from_quaternion(q).to_rotation_matrix()
    })
}

/// A layout of triads: their centres (m) and the combined layout.
#[derive(Debug, Clone)]
pub struct TriadLayout {
    /// Triad centres, in layout order (triad k is sensors 3k..3k+3).
    pub centres: Vec<Vector3<f64>>,
    /// The `3 × centres.len()` sensors.
    pub layout: Layout,
}

/// `k` triads at random positions with random orientations.
pub fn triad_layout(
    k: std::ops::RangeInclusive<usize>,
) -> impl Strategy<Value = TriadLayout> + Clone {
    proptest::collection::vec((position(), rotation()), k).prop_filter_map(
        "two sensors coincide",
        |triads| {
            let mut sensors = Vec::with_capacity(3 * triads.len());
            for (p, r) in &triads {
                sensors.extend(triad(*p, r).expect("finite").sensors().iter().cloned());
            }
            Some(TriadLayout {
                centres: triads.iter().map(|(p, _)| *p).collect(),
                layout: Layout::new(sensors).ok()?,
            })
        },
    )
}

/// A rigid-body motion state: specific force at the reference point, rate, angular
/// acceleration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Motion {
    /// f, m/s².
    pub f: Vector3<f64>,
    /// ω, rad/s.
    pub omega: Vector3<f64>,
    /// ω̇, rad/s².
    pub omega_dot: Vector3<f64>,
}

impl Motion {
    /// The noise-free readings of `array` in this motion (forward model, eq. 1).
    pub fn readings<A: AccelArray + ?Sized>(&self, array: &A) -> Vec<f64> {
        leverarm::model::readings(array, &self.f, &self.omega, &self.omega_dot)
    }

    /// The same motion seen in a body frame rotated by `r`.
    pub fn rotated(&self, r: &Rotation3<f64>) -> Self {
        Self {
            f: r * self.f,
            omega: r * self.omega,
            omega_dot: r * self.omega_dot,
        }
    }
}

/// A random motion in the ranges of the module docs.
pub fn motion() -> impl Strategy<Value = Motion> + Clone {
    (
        vector_up_to(MAX_FORCE),
        vector_up_to(MAX_RATE),
        vector_up_to(MAX_ANGULAR_ACCEL),
    )
        .prop_map(|(f, omega, omega_dot)| Motion {
            f,
            omega,
            omega_dot,
        })
}

/// The paper's inner lever arm l, 0.01–1 m.
pub fn arm() -> impl Strategy<Value = f64> + Clone {
    0.01f64..=1.0
}

/// `count` arbitrary readings (m/s², |A| ≤ 50): inputs that need not come from any motion,
/// to compare linear maps everywhere rather than on the model's range only.
pub fn arbitrary_readings(count: usize) -> impl Strategy<Value = Vec<f64>> + Clone {
    proptest::collection::vec(-50.0f64..=50.0, count..=count)
}

/// Rows scaled by `weights[i]`, then every column scaled to unit norm (zero columns kept as
/// zero).
pub fn whiten_equilibrate(m: &DMatrix<f64>, weights: &[f64]) -> DMatrix<f64> {
    let mut out = DMatrix::from_fn(m.nrows(), m.ncols(), |i, j| m[(i, j)] * weights[i]);
    for mut c in out.column_iter_mut() {
        let n = c.norm();
        if n > 0.0 {
            c /= n;
        }
    }
    out
}

/// Singular values of `m`, descending, as square roots of the eigenvalues of `mᵀm`
/// (nalgebra's symmetric eigen-solver). Deliberately not nalgebra's SVD: in nalgebra 0.35 it
/// returns factors that do not reconstruct the matrix (errors of 1e-2) for the rank-deficient
/// regressors with repeated columns that these tests build (e.g. all axes parallel). Squaring
/// costs half the digits, so ratios are reliable down to ~1e-7, below [`GENERIC_MARGIN`].
pub fn singular_values(m: &DMatrix<f64>) -> Vec<f64> {
    let gram = m.transpose() * m;
    let mut s: Vec<f64> = gram
        .symmetric_eigen()
        .eigenvalues
        .iter()
        .map(|&l| l.max(0.0).sqrt())
        .collect();
    s.sort_by(|a, b| b.total_cmp(a));
    s.truncate(m.nrows().min(m.ncols()));
    s
}

/// `σ_k / σ_1` (k 1-based) of `m`; 0 when `m` has fewer than k singular values.
pub fn relative_singular_value(m: &DMatrix<f64>, k: usize) -> f64 {
    let s = singular_values(m);
    if k == 0 || k > s.len() || s[0] == 0.0 {
        0.0
    } else {
        s[k - 1] / s[0]
    }
}

/// Horizontal concatenation.
pub fn hcat(blocks: &[&DMatrix<f64>]) -> DMatrix<f64> {
    let rows = blocks[0].nrows();
    let cols = blocks.iter().map(|b| b.ncols()).sum();
    let mut out = DMatrix::zeros(rows, cols);
    let mut j = 0;
    for b in blocks {
        out.columns_mut(j, b.ncols()).copy_from(b);
        j += b.ncols();
    }
    out
}

/// An independent (nalgebra) measure of how far a layout is from degenerate geometry: for
/// each matrix whose generic rank `docs/model.md` states, `σ_r / σ_1` with r that rank, after
/// whitening and column equilibration (the library's own normalisation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Genericity {
    /// `[F C T]`, generic rank min(N, 12).
    pub fct: f64,
    /// `[F C]`, generic rank min(N, 9).
    pub fc: f64,
    /// `[F T]`, generic rank 6 (N ≥ 6).
    pub ft: f64,
}

impl Genericity {
    /// The measure for `layout` with per-sensor noise stds `stds` (weights 1/σ).
    pub fn of(layout: &Layout, stds: &[f64]) -> Self {
        let reg = Regressor::of(layout);
        let n = layout.len();
        let w: Vec<f64> = stds.iter().map(|s| 1.0 / s).collect();
        let fct = hcat(&[&reg.force, &reg.centripetal, &reg.tangential]);
        let fc = hcat(&[&reg.force, &reg.centripetal]);
        let ft = hcat(&[&reg.force, &reg.tangential]);
        Self {
            fct: relative_singular_value(&whiten_equilibrate(&fct, &w), n.min(12)),
            fc: relative_singular_value(&whiten_equilibrate(&fc, &w), n.min(9)),
            ft: relative_singular_value(&whiten_equilibrate(&ft, &w), 6),
        }
    }

    /// Whether every generic rank holds with [`GENERIC_MARGIN`] to spare.
    pub fn is_generic(&self) -> bool {
        self.fct >= GENERIC_MARGIN && self.fc >= GENERIC_MARGIN && self.ft >= GENERIC_MARGIN
    }

    /// The smallest of the three ratios.
    pub fn worst(&self) -> f64 {
        self.fct.min(self.fc).min(self.ft)
    }
}

/// An orthonormal basis (columns) of the range of `m`: Gram–Schmidt with column pivoting
/// and re-orthogonalisation on the column-equilibrated matrix, stopping when the largest
/// remaining column is below `1e-10` (columns have unit norm). Checks itself: the basis must
/// reproduce every (equilibrated) column of `m` to 1e-9.
pub fn range_basis(m: &DMatrix<f64>) -> DMatrix<f64> {
    let eq = whiten_equilibrate(m, &vec![1.0; m.nrows()]);
    let mut rest: Vec<DVector<f64>> = eq.column_iter().map(|c| c.into_owned()).collect();
    let mut q: Vec<DVector<f64>> = Vec::new();
    while let Some((k, _)) = rest
        .iter()
        .map(|c| c.norm())
        .enumerate()
        .filter(|&(_, norm)| norm > 1e-10)
        .max_by(|a, b| a.1.total_cmp(&b.1))
    {
        let mut v = rest.swap_remove(k);
        for _ in 0..2 {
            for b in &q {
                let d = b.dot(&v);
                v -= b * d;
            }
        }
        let v = v.normalize();
        for c in rest.iter_mut() {
            let d = v.dot(c);
            *c -= &v * d;
        }
        q.push(v);
    }
    let basis = DMatrix::from_fn(m.nrows(), q.len(), |i, k| q[k][i]);
    let resid = &basis * (basis.transpose() * &eq) - &eq;
    assert!(
        resid.amax() <= 1e-9,
        "range_basis self-check failed: {:e}",
        resid.amax()
    );
    basis
}

/// Least squares `min |y − [N, B] (x, α)|` for `α` only, with `N` possibly rank-deficient:
/// project the range of `N` out, then solve the normal equations of the projected `B`
/// (full column rank, a few columns).
pub fn solve_for_tail(n: &DMatrix<f64>, b: &DMatrix<f64>, y: &DVector<f64>) -> DVector<f64> {
    let q = range_basis(n);
    let pb = b - &q * (q.transpose() * b);
    let py = y - &q * (q.transpose() * y);
    let gram = pb.transpose() * &pb;
    gram.cholesky()
        .expect("projected tail columns of full rank")
        .solve(&(pb.transpose() * py))
}

/// `|v − Q Qᵀ v| / |v|`: how much of `v` lies outside the range of `m` (0 = inside).
pub fn outside_range(m: &DMatrix<f64>, v: &DVector<f64>) -> f64 {
    let q = range_basis(m);
    let r = v - &q * (q.transpose() * v);
    r.norm() / v.norm()
}

/// The whitened tangential column combination `T d` (N-vector) for a direction of ω̇.
pub fn tangential_along(reg: &Regressor, d: &Vector3<f64>) -> DVector<f64> {
    &reg.tangential * DVector::from_column_slice(d.as_slice())
}

/// Check that the observable and unobservable directions of `obs` form an orthonormal basis
/// of R³ (to `1e-10`).
pub fn assert_orthonormal_split(obs: &Observability) {
    let all: Vec<&Vector3<f64>> = obs
        .observable_directions
        .iter()
        .chain(&obs.unobservable_directions)
        .collect();
    assert_eq!(all.len(), 3, "observable + unobservable must span R³");
    assert_eq!(obs.observable_directions.len(), obs.observable_rank);
    for (i, a) in all.iter().enumerate() {
        for (j, b) in all.iter().enumerate() {
            let expect = if i == j { 1.0 } else { 0.0 };
            assert!(
                (a.dot(b) - expect).abs() < 1e-10,
                "directions {i}, {j} not orthonormal: {a:?} · {b:?}"
            );
        }
    }
}

/// Component-wise rounding scale of one estimate: `Σ_j |K_ij| |A_j| + Σ_k |K_c,ik| |w_k|`
/// for the ω̇ rows and (gyro-aided) the f rows. A forward rounding error of an evaluation of
/// the estimator is a small multiple of ε times this.
pub fn rounding_scale(
    est: &DynEstimator<f64>,
    readings: &[f64],
    omega: &Vector3<f64>,
) -> (Vector3<f64>, Option<Vector3<f64>>) {
    let w = leverarm::model::centripetal_vector(omega);
    let gyro = est.mode() == leverarm::solve::Mode::GyroAided;
    let scale = |k: &DMatrix<f64>, kc: &nalgebra::SMatrix<f64, 3, 6>| {
        Vector3::from_fn(|r, _| {
            let a: f64 = (0..readings.len())
                .map(|j| (k[(r, j)] * readings[j]).abs())
                .sum();
            let c: f64 = if gyro {
                (0..6).map(|j| (kc[(r, j)] * w[j]).abs()).sum()
            } else {
                0.0
            };
            a + c
        })
    };
    (
        scale(&dmatrix(&est.wdot_gain()), est.wdot_centripetal_gain()),
        est.force_gain()
            .map(|k| scale(&dmatrix(&k), est.force_centripetal_gain())),
    )
}

/// Any matrix as a `DMatrix` (e.g. an estimator's 3×N gain view).
pub fn dmatrix<R: nalgebra::Dim, C: nalgebra::Dim, S: nalgebra::RawStorage<f64, R, C>>(
    m: &nalgebra::Matrix<f64, R, C, S>,
) -> DMatrix<f64> {
    DMatrix::from_iterator(m.nrows(), m.ncols(), m.iter().copied())
}

/// Largest absolute entry of a slice.
pub fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m, x| m.max(x.abs()))
}
