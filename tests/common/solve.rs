//! What the solver property tests share (`tests/solve_*.rs`): the designs of a layout with
//! per-sensor stds, and the rounding tolerances.
//!
//! **Rounding tolerances.** An evaluation `x̂_i = Σ_j K_ij A_j (+ Σ_k K_c,ik w_k)` has a
//! forward rounding error below a small multiple of `ε · apply_i`, `apply_i = Σ_j |K_ij|
//! |A_j| (+ Σ_k |K_c,ik| |w_k|)`; a least-squares design by a backward-stable SVD adds
//! `κ ε |K̃_i| |W A|` in whitened terms (`|K̃_i| = √Cov_ii`). So estimates are compared with
//! `ROUNDING · ε · (κ + N) · (apply_i + √Cov_ii |W A|)` ([`tolerance`]), where κ is the
//! larger of the library's reduced condition number and an independent one of the whole
//! design ([`condition`]); covariances (squares of gains) with `2 · ROUNDING · ε · (κ + N)`
//! relative; the Cramér–Rao bound (through the Fisher information) with
//! `CRB_ROUNDING · ε · (κ + N)²`. `ROUNDING` = 64: the worst ratio observed over all cases
//! of these tests is 2.2 (ω̇ on arbitrary readings, two independent designs), below 1 for
//! everything else. Tolerances of the f32 checks are worst-case f32 dot-product bounds.
//! Any real defect gives errors of order 1 relative, many orders above these tolerances.

use super::*;
use leverarm::array::Layout;
use leverarm::design::{AccelNoise, Design, DesignOptions, Observability};
use leverarm::error::SolveError;
use leverarm::model::centripetal_vector;
use leverarm::solve::Mode;
use nalgebra::{DVector, Matrix3, Vector3};
use proptest::prelude::*;

/// Safety factor of every rounding tolerance (see the module docs).
pub const ROUNDING: f64 = 64.0;

/// Safety factor of the Cramér–Rao bound's tolerance `CRB_ROUNDING · ε · (κ + N)²` (the
/// Fisher information squares κ; the worst ratio observed is 87).
pub const CRB_ROUNDING: f64 = 1024.0;

pub fn analyse(layout: &Layout, stds: &[f64], mode: Mode) -> Observability {
    Design::analyse(
        layout,
        &AccelNoise::PerSensor(stds.to_vec()),
        mode,
        &DesignOptions::default(),
    )
    .expect("valid layout and noise")
}

pub fn design(layout: &Layout, stds: &[f64], mode: Mode) -> Result<Design, SolveError> {
    Design::new(
        layout,
        &AccelNoise::PerSensor(stds.to_vec()),
        mode,
        &DesignOptions::default(),
    )
}

/// `|a − b|_k ≤ tol_k` component-wise, with a message naming what was compared.
pub fn close(
    what: &str,
    got: &Vector3<f64>,
    expect: &Vector3<f64>,
    tol: &Vector3<f64>,
) -> Result<(), TestCaseError> {
    for k in 0..3 {
        prop_assert!(
            (got[k] - expect[k]).abs() <= tol[k],
            "{what}[{k}]: got {:e}, expected {:e} (diff {:e} > tol {:e})",
            got[k],
            expect[k],
            (got[k] - expect[k]).abs(),
            tol[k]
        );
    }
    Ok(())
}

/// Relative Frobenius distance `|a − b| / |b|`.
pub fn rel(a: &Matrix3<f64>, b: &Matrix3<f64>) -> f64 {
    (a - b).norm() / b.norm()
}

/// Per-sensor bounds of the terms a noise-free reading is made of,
/// `|f| + |ω|² |l_j| + |ω̇| |l_j|` (m/s²): the magnitudes behind the readings' own rounding
/// and the estimator's.
pub fn model_magnitudes(layout: &Layout, m: &Motion) -> Vec<f64> {
    layout
        .sensors()
        .iter()
        .map(|s| {
            let r = s.position().norm();
            m.f.norm() + m.omega.norm_squared() * r + m.omega_dot.norm() * r
        })
        .collect()
}

/// The rounding scale of the gyro sensitivity `G = −K J(ω)` (Frobenius): the evaluation,
/// `Σ_i |K_i| |J_i|`, plus the design error `√tr Cov · |W J|` (see [`tolerance`]). G itself
/// can be zero (configuration 1: eq. 24 cancels every centripetal product), so G is compared
/// absolutely against this scale.
pub fn gyro_scale(d: &Design, omega: &Vector3<f64>) -> f64 {
    let k = d.estimator().wdot_gain();
    let (mut apply, mut wj) = (0.0, 0.0);
    for (i, (s, sd)) in d.sensors().iter().zip(d.noise_std()).enumerate() {
        let j = leverarm::model::gyro_jacobian_row(s, omega).norm();
        apply += k.column(i).norm() * j;
        wj += (j / sd).powi(2);
    }
    apply + d.wdot_covariance().trace().sqrt() * wj.sqrt()
}

/// The condition number that bounds the design's rounding: the larger of the reported κ
/// (of the reduced design) and an independent one of the whole whitened, equilibrated
/// design — `[F C T]` gyro-free (rank: nuisance rank + 3), `[F T]` gyro-aided (rank 6). The
/// reduced κ alone misses how well the nuisance range is determined: with N = 12 gyro-free
/// the observed design error follows the full κ (up to ~10 ε κ_full · scale) while the
/// reduced κ is 10–100 times smaller.
pub fn condition(d: &Design) -> f64 {
    let reg = d.regressor();
    let w: Vec<f64> = d.noise_std().iter().map(|s| 1.0 / s).collect();
    let obs = d.observability();
    let (m, r) = match d.mode() {
        Mode::GyroFree => (
            hcat(&[&reg.force, &reg.centripetal, &reg.tangential]),
            obs.nuisance_rank + 3,
        ),
        Mode::GyroAided => (hcat(&[&reg.force, &reg.tangential]), 6),
        other => panic!("no condition number for {other}"),
    };
    let sv = singular_values(&whiten_equilibrate(&m, &w));
    (sv[0] / sv[r - 1]).max(obs.condition_number)
}

/// `|A_j|`.
pub fn magnitudes(a: &[f64]) -> Vec<f64> {
    a.iter().map(|x| x.abs()).collect()
}

/// The tolerance of an estimate of `d` on readings of magnitudes `mag` (m/s², one per
/// sensor) with gyro rate `omega`, for ω̇ and (gyro-aided) f:
/// `ROUNDING · ε · (κ + N) · (apply + solve)` with
///
/// * `apply = Σ_j |K_ij| mag_j + Σ_k |K_c,ik| |w_k|` — the rounding of the evaluation;
/// * `solve = √Cov_ii · (|mag/σ| + |C w/σ|)` — the design's own error: a backward-stable
///   whitened solve has `|δx_i| ≲ κ ε |K̃_i| |W A|`, and the whitened gain row has norm
///   `|K̃_i| = √Cov_ii` (BLUE). This term dominates with unequal weights, where un-whitening
///   amplifies the design error on the lightly weighted sensors.
pub fn tolerance(
    d: &Design,
    mag: &[f64],
    omega: &Vector3<f64>,
) -> (Vector3<f64>, Option<Vector3<f64>>) {
    let est = d.estimator();
    let (aw, af) = rounding_scale(est, mag, omega);
    let stds = d.noise_std();
    let mut whitened = mag
        .iter()
        .zip(stds)
        .map(|(a, s)| (a / s).powi(2))
        .sum::<f64>()
        .sqrt();
    if d.mode() == Mode::GyroAided {
        let cw = &d.regressor().centripetal
            * DVector::from_column_slice(centripetal_vector(omega).as_slice());
        whitened += cw
            .iter()
            .zip(stds)
            .map(|(c, s)| (c / s).powi(2))
            .sum::<f64>()
            .sqrt();
    }
    let k = ROUNDING * EPS * (condition(d) + mag.len() as f64);
    let sd = |c: &Matrix3<f64>| Vector3::from_fn(|i, _| c[(i, i)].sqrt());
    let tw = (aw + sd(d.wdot_covariance()) * whitened) * k;
    let tf = af.map(|af| (af + sd(d.force_covariance().unwrap()) * whitened) * k);
    (tw, tf)
}

/// Noise-free recovery on one layout in both modes where identifiable.
pub fn check_recovery(layout: &Layout, stds: &[f64], m: &Motion) -> Result<(), TestCaseError> {
    let a = m.readings(layout);
    let mut modes = vec![Mode::GyroAided];
    if analyse(layout, stds, Mode::GyroFree).is_identifiable() {
        modes.push(Mode::GyroFree);
    }
    for mode in modes {
        let d = design(layout, stds, mode).unwrap();
        let (tw, tf) = tolerance(&d, &model_magnitudes(layout, m), &m.omega);
        let e = d.estimator().estimate(&a, &m.omega);
        close(
            &format!("{mode} ω̇"),
            &e.angular_acceleration,
            &m.omega_dot,
            &tw,
        )?;
        match mode {
            Mode::GyroAided => close("gyro-aided f", &e.force.unwrap(), &m.f, &tf.unwrap())?,
            Mode::GyroFree => prop_assert!(e.force.is_none()),
            other => panic!("unexpected mode {other}"),
        }
    }
    Ok(())
}
