//! Property tests of the solvers (issue 2, §5): identifiability of random layouts, closed
//! forms = general solver = simulated truth, noise-free recovery, rotation equivariance,
//! 1/l² scaling of the covariance, f32 against f64, and rank-deficient layouts with their
//! observable directions.
//!
//! All proptests run from a fixed seed ([`common::config`]); degenerate draws (near-singular
//! geometry, by an independent nalgebra check with 1000× the library's rank tolerance) are
//! skipped with `prop_assume!` and counted in `degenerate_random_layouts_are_rare`.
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

mod common;

use common::*;
use leverarm::array::{AccelArray, Accelerometer, Layout, config1, config2, tetrahedron};
use leverarm::budget;
use leverarm::design::{AccelNoise, Design, DesignOptions, Observability};
use leverarm::error::SolveError;
use leverarm::model::{Regressor, centripetal_vector};
use leverarm::solve::{AngularAccelSolver, Config1ClosedForm, Config2ClosedForm, Estimator};
use leverarm::solve::{DynEstimator, Mode};
use nalgebra::{DMatrix, DVector, Matrix3, Rotation3, Vector3};
use proptest::prelude::*;

/// Safety factor of every rounding tolerance (see the module docs).
const ROUNDING: f64 = 64.0;

/// Safety factor of the Cramér–Rao bound's tolerance `CRB_ROUNDING · ε · (κ + N)²` (the
/// Fisher information squares κ; the worst ratio observed is 87).
const CRB_ROUNDING: f64 = 1024.0;

fn analyse(layout: &Layout, stds: &[f64], mode: Mode) -> Observability {
    Design::analyse(
        layout,
        &AccelNoise::PerSensor(stds.to_vec()),
        mode,
        &DesignOptions::default(),
    )
    .expect("valid layout and noise")
}

fn design(layout: &Layout, stds: &[f64], mode: Mode) -> Result<Design, SolveError> {
    Design::new(
        layout,
        &AccelNoise::PerSensor(stds.to_vec()),
        mode,
        &DesignOptions::default(),
    )
}

/// `|a − b|_k ≤ tol_k` component-wise, with a message naming what was compared.
fn close(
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
fn rel(a: &Matrix3<f64>, b: &Matrix3<f64>) -> f64 {
    (a - b).norm() / b.norm()
}

/// Per-sensor bounds of the terms a noise-free reading is made of,
/// `|f| + |ω|² |l_j| + |ω̇| |l_j|` (m/s²): the magnitudes behind the readings' own rounding
/// and the estimator's.
fn model_magnitudes(layout: &Layout, m: &Motion) -> Vec<f64> {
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
fn gyro_scale(d: &Design, omega: &Vector3<f64>) -> f64 {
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
fn condition(d: &Design) -> f64 {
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
fn magnitudes(a: &[f64]) -> Vec<f64> {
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
fn tolerance(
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

// ---------------------------------------------------------------------------------------
// 1. Identifiability of random generic layouts (`docs/model.md`: rank [F C] = min(N, 9)).
// ---------------------------------------------------------------------------------------

/// Assert the generic-geometry facts for one layout: gyro-free nuisance rank min(N, 9),
/// observable rank clamp(N − 9, 0, 3); gyro-aided fully identifiable with f for N ≥ 6.
fn check_generic_facts(layout: &Layout, stds: &[f64]) -> Result<(), TestCaseError> {
    let n = layout.len();
    let free = analyse(layout, stds, Mode::GyroFree);
    prop_assert_eq!(free.nuisance_rank, n.min(9), "rank [F C], N = {}", n);
    prop_assert_eq!(
        free.observable_rank,
        n.saturating_sub(9).min(3),
        "N = {}",
        n
    );
    prop_assert_eq!(free.is_identifiable(), n >= 12);
    assert_orthonormal_split(&free);
    match design(layout, stds, Mode::GyroFree) {
        Ok(d) => {
            prop_assert!(n >= 12);
            prop_assert_eq!(d.observability(), &free);
            prop_assert!(free.condition_number.is_finite() && free.condition_number >= 1.0);
        }
        Err(SolveError::NotIdentifiable { observability }) => {
            prop_assert!(n < 12);
            prop_assert_eq!(observability.mode, Mode::GyroFree);
            prop_assert!(!observability.force_identifiable);
            // the error carries exactly what `analyse` reports
            prop_assert_eq!(&*observability, &free);
            prop_assert!(free.condition_number.is_infinite());
        }
        Err(other) => prop_assert!(false, "unexpected error {other:?}"),
    }

    let aided = analyse(layout, stds, Mode::GyroAided);
    prop_assert!(aided.is_identifiable(), "gyro-aided N = {}: {:?}", n, aided);
    prop_assert_eq!(aided.nuisance_rank, 3);
    prop_assert_eq!(aided.force_rank, 3);
    prop_assert!(aided.unobservable_directions.is_empty());
    assert_orthonormal_split(&aided);
    prop_assert!(aided.condition_number.is_finite() && aided.condition_number >= 1.0);
    let d = design(layout, stds, Mode::GyroAided).expect("identifiable");
    prop_assert_eq!(d.observability(), &aided);
    Ok(())
}

proptest! {
    #![proptest_config(config(256))]

    /// N = 6–11 generic single-axis sensors: gyro-aided identifiable (ω̇ and f), not
    /// gyro-free (rank [F C] = min(N, 9) leaves N − 9 < 3 directions for ω̇).
    #[test]
    fn generic_layouts_below_twelve_are_gyro_aided_only(
        (layout, stds) in layout_with_noise(6..=11)
    ) {
        prop_assume!(Genericity::of(&layout, &stds).is_generic());
        check_generic_facts(&layout, &stds)?;
    }

    /// N = 12–40 generic single-axis sensors: identifiable in both modes.
    #[test]
    fn generic_layouts_of_twelve_or_more_are_gyro_free(
        (layout, stds) in layout_with_noise(12..=40)
    ) {
        prop_assume!(Genericity::of(&layout, &stds).is_generic());
        check_generic_facts(&layout, &stds)?;
    }
}

/// How often is a random draw degenerate? 1000 seeded draws of N = 6–40: count the draws the
/// independent check rejects (they are skipped by the proptests above) and assert the facts
/// on all others. With continuous draws the expected count is essentially zero; the
/// assertion allows 1 %.
#[test]
fn degenerate_random_layouts_are_rare() {
    let mut runner = runner();
    let strategy = layout_with_noise(6..=40);
    let (draws, mut degenerate, mut worst) = (1000, 0usize, f64::INFINITY);
    let mut worst_kappa = (1.0f64, 1.0f64);
    for _ in 0..draws {
        let (layout, stds) = draw(&strategy, &mut runner);
        let g = Genericity::of(&layout, &stds);
        worst = worst.min(g.worst());
        if !g.is_generic() {
            degenerate += 1;
            continue;
        }
        check_generic_facts(&layout, &stds).unwrap();
        let aided = analyse(&layout, &stds, Mode::GyroAided).condition_number;
        worst_kappa.1 = worst_kappa.1.max(aided);
        if layout.len() >= 12 {
            let free = analyse(&layout, &stds, Mode::GyroFree).condition_number;
            worst_kappa.0 = worst_kappa.0.max(free);
        }
    }
    eprintln!(
        "degenerate draws: {degenerate} of {draws}; smallest relative singular value seen \
         {worst:.3e}; largest condition number gyro-free {:.3e}, gyro-aided {:.3e}",
        worst_kappa.0, worst_kappa.1
    );
    assert!(
        degenerate * 100 <= draws,
        "{degenerate} degenerate of {draws}"
    );
}

// ---------------------------------------------------------------------------------------
// 2. Closed forms = general solver = simulated truth.
// ---------------------------------------------------------------------------------------

proptest! {
    #![proptest_config(config(256))]

    /// Eq. 24 (configuration 1, gyro-free) = `Design::gyro_free` = the forward model's ω̇,
    /// for random l, motions and (unequal) noise weights. Config 1 has exactly as many
    /// readings as independent unknowns (rank [F C T] = 6 with rank [F C] = 3), so the
    /// BLUE is the same linear map whatever the weights; checked on arbitrary readings too.
    /// Eq. 24 ignores the gyro.
    #[test]
    fn config1_closed_form_equals_general_solver_and_truth(
        l in arm(),
        m in motion(),
        stds in proptest::collection::vec(noise_std(), 6..=6),
        arbitrary in arbitrary_readings(6),
        gyro in vector_up_to(MAX_RATE),
    ) {
        let layout = config1(l).unwrap();
        let d = design(&layout, &stds, Mode::GyroFree).unwrap();
        let est = d.estimator();
        let closed = Config1ClosedForm::<f64>::new(l).unwrap();
        let a: [f64; 6] = m.readings(&layout).try_into().unwrap();
        let tol = tolerance(&d, &model_magnitudes(&layout, &m), &m.omega).0;
        let cf = closed.angular_acceleration(&a);
        close("eq.24 vs truth", &cf, &m.omega_dot, &tol)?;
        close("solver vs truth", &est.angular_acceleration(&a, &m.omega), &m.omega_dot, &tol)?;
        prop_assert_eq!(closed.solve(&a, &gyro), cf);
        prop_assert_eq!(est.angular_acceleration(&a, &gyro), est.angular_acceleration(&a, &m.omega));

        let arb: [f64; 6] = arbitrary.clone().try_into().unwrap();
        let tol = tolerance(&d, &magnitudes(&arbitrary), &gyro).0;
        close(
            "eq.24 vs solver, arbitrary readings",
            &closed.angular_acceleration(&arb),
            &est.angular_acceleration(&arbitrary, &gyro),
            &tol,
        )?;
    }

    /// Corrected eq. 26 (configuration 2, gyro-aided) = `Design::gyro_aided` = truth, for ω̇
    /// and f, random l, motions and weights; `[F T]` is square and invertible so the WLS map
    /// is weight-independent: checked on arbitrary readings and gyro rates as well.
    #[test]
    fn config2_closed_form_equals_general_solver_and_truth(
        l in arm(),
        m in motion(),
        stds in proptest::collection::vec(noise_std(), 6..=6),
        arbitrary in arbitrary_readings(6),
        gyro in vector_up_to(MAX_RATE),
    ) {
        let layout = config2(l).unwrap();
        prop_assert!(design(&layout, &stds, Mode::GyroFree).is_err());
        let d = design(&layout, &stds, Mode::GyroAided).unwrap();
        let est = d.estimator();
        let closed = Config2ClosedForm::<f64>::new(l).unwrap();
        let a: [f64; 6] = m.readings(&layout).try_into().unwrap();
        let (tw, tf) = tolerance(&d, &model_magnitudes(&layout, &m), &m.omega);
        let tf = tf.unwrap();
        let e = est.estimate(&a, &m.omega);
        close("eq.26 ω̇ vs truth", &closed.angular_acceleration(&a, &m.omega), &m.omega_dot, &tw)?;
        close("eq.26 f vs truth", &closed.force(&a), &m.f, &tf)?;
        close("solver ω̇ vs truth", &e.angular_acceleration, &m.omega_dot, &tw)?;
        close("solver f vs truth", &e.force.unwrap(), &m.f, &tf)?;
        prop_assert_eq!(closed.solve(&a, &m.omega), closed.angular_acceleration(&a, &m.omega));

        let arb: [f64; 6] = arbitrary.clone().try_into().unwrap();
        let (tw, tf) = tolerance(&d, &magnitudes(&arbitrary), &gyro);
        let e = est.estimate(&arbitrary, &gyro);
        close("eq.26 vs solver ω̇", &closed.angular_acceleration(&arb, &gyro), &e.angular_acceleration, &tw)?;
        close("eq.26 vs solver f", &closed.force(&arb), &e.force.unwrap(), &tf.unwrap())?;
    }

    /// The general solver on configuration 1 used gyro-aided agrees with truth too (ω̇ and f),
    /// and with eq. 24 on ω̇ for consistent readings.
    #[test]
    fn config1_gyro_aided_agrees_with_eq24(l in arm(), m in motion()) {
        let layout = config1(l).unwrap();
        let stds = vec![1e-3; 6];
        let d = design(&layout, &stds, Mode::GyroAided).unwrap();
        let est = d.estimator();
        let a: [f64; 6] = m.readings(&layout).try_into().unwrap();
        let (tw, tf) = tolerance(&d, &model_magnitudes(&layout, &m), &m.omega);
        let e = est.estimate(&a, &m.omega);
        close("aided ω̇ vs truth", &e.angular_acceleration, &m.omega_dot, &tw)?;
        close("aided f vs truth", &e.force.unwrap(), &m.f, &tf.unwrap())?;
        let cf = Config1ClosedForm::<f64>::new(l).unwrap().angular_acceleration(&a);
        close("aided vs eq.24", &e.angular_acceleration, &cf, &(tw * 2.0))?;
        // eq. 24's combinations cancel every centripetal product, so the gyro-aided solution
        // on config 1 does not depend on the gyro at all: K C = 0
        let kc = est.wdot_centripetal_gain();
        let gains = est.wdot_gain();
        prop_assert!(kc.amax() <= 1e3 * EPS * gains.amax() * l, "K C = {kc}");
    }
}

// ---------------------------------------------------------------------------------------
// 3. Random layouts recover ω̇ (and f) from noise-free readings.
// ---------------------------------------------------------------------------------------

/// Noise-free recovery on one layout in both modes where identifiable.
fn check_recovery(layout: &Layout, stds: &[f64], m: &Motion) -> Result<(), TestCaseError> {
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

proptest! {
    #![proptest_config(config(256))]

    /// N = 6–40 random sensors with unequal weights: ω̇ and f (gyro-aided) and, for N ≥ 12,
    /// ω̇ gyro-free, equal the forward model's truth.
    #[test]
    fn random_layouts_recover_noise_free_motion(
        (layout, stds) in layout_with_noise(6..=40),
        m in motion(),
    ) {
        prop_assume!(Genericity::of(&layout, &stds).is_generic());
        if layout.len() >= 12 {
            prop_assert!(analyse(&layout, &stds, Mode::GyroFree).is_identifiable());
        }
        check_recovery(&layout, &stds, &m)?;
    }

    /// The tetrahedron preset recovers the motion in both modes at any size.
    #[test]
    fn tetrahedron_recovers_noise_free_motion(l in arm(), m in motion()) {
        let layout = tetrahedron(l).unwrap();
        prop_assert!(analyse(&layout, &[1e-3; 12], Mode::GyroFree).is_identifiable());
        check_recovery(&layout, &[1e-3; 12], &m)?;
    }
}

// ---------------------------------------------------------------------------------------
// Random triad layouts: K triads see f + (W + [ω̇]×) p_k at K points.
// ---------------------------------------------------------------------------------------

/// Whether the triad centres are far from the degenerate configurations of their count
/// (coincident for 2, collinear for 3, coplanar for ≥ 4), by 1e-3 relative.
fn triads_are_generic(centres: &[Vector3<f64>]) -> bool {
    let k = centres.len();
    let mean = centres.iter().sum::<Vector3<f64>>() / k as f64;
    let c = DMatrix::from_fn(k, 3, |i, j| centres[i][j] - mean[j]);
    let s = singular_values(&c);
    let need = (k - 1).min(3);
    s[0] > 1e-3 && s[need - 1] > 1e-3 * s[0]
}

proptest! {
    #![proptest_config(config(256))]

    /// Triad layouts: gyro-aided identifiable iff K ≥ 3 (non-collinear); gyro-free iff
    /// K ≥ 4 (non-coplanar). Two triads gyro-aided miss exactly ω̇ along the line between
    /// them; three triads gyro-free see exactly ω̇ along the normal of their plane; two
    /// triads gyro-free see nothing (rank [F C] = 6 absorbs both tangential pairs).
    #[test]
    fn triad_layouts_observe_what_their_geometry_allows(
        t in triad_layout(2..=8),
        m in motion(),
    ) {
        prop_assume!(triads_are_generic(&t.centres));
        let k = t.centres.len();
        let stds = vec![1e-3; 3 * k];
        let free = analyse(&t.layout, &stds, Mode::GyroFree);
        let aided = analyse(&t.layout, &stds, Mode::GyroAided);
        prop_assert_eq!(aided.is_identifiable(), k >= 3);
        prop_assert_eq!(free.is_identifiable(), k >= 4);
        match k {
            2 => {
                let line = (t.centres[1] - t.centres[0]).normalize();
                prop_assert_eq!(aided.observable_rank, 2);
                // f along line × c₁ is confounded with ω̇ along the line (unless the
                // reference point is on the line)
                prop_assert!(!aided.force_identifiable);
                prop_assert_eq!(aided.force_rank, 2);
                prop_assert!((aided.unobservable_directions[0].dot(&line).abs() - 1.0).abs() < 1e-8);
                prop_assert_eq!(free.observable_rank, 0);
                check_deficient(&t.layout, &stds, Mode::GyroAided, &m, Some(&[line][..]), false)?;
                check_deficient(&t.layout, &stds, Mode::GyroFree, &m, None, false)?;
            }
            3 => {
                let normal = (t.centres[1] - t.centres[0])
                    .cross(&(t.centres[2] - t.centres[0]))
                    .normalize();
                prop_assert_eq!(free.observable_rank, 1);
                prop_assert!((free.observable_directions[0].dot(&normal).abs() - 1.0).abs() < 1e-8);
                check_deficient(&t.layout, &stds, Mode::GyroFree, &m, Some(&plane_basis(&normal)[..]), false)?;
                check_recovery(&t.layout, &stds, &m)?;
            }
            _ => check_recovery(&t.layout, &stds, &m)?,
        }
    }
}

// ---------------------------------------------------------------------------------------
// 8. Rank-deficient layouts: the reported directions are right.
// ---------------------------------------------------------------------------------------

/// The nuisance columns of a mode: `[F C]` gyro-free, `F` gyro-aided.
fn nuisance(reg: &Regressor, mode: Mode) -> DMatrix<f64> {
    match mode {
        Mode::GyroFree => hcat(&[&reg.force, &reg.centripetal]),
        Mode::GyroAided => reg.force.clone(),
        other => panic!("no nuisance columns for {other}"),
    }
}

/// Check a layout that is not identifiable in `mode`:
///
/// * the directions are an orthonormal split of R³, the same in `analyse` and in the
///   `NotIdentifiable` error; with `expected_unobservable`, they span exactly that space;
/// * the relative singular values are above the tolerance on observable directions and
///   below it on the others;
/// * every unobservable direction `d` leaves the readings unchanged up to a change of the
///   nuisance: moving ω̇ by `c·d` changes the forward-model readings by a vector in the range
///   of the nuisance columns (with `literal`, by nothing at all);
/// * every observable direction changes the readings by something the nuisance cannot
///   absorb;
/// * solving only in the observable subspace (least squares on `[nuisance, T D]`) recovers
///   `Dᵀ ω̇` of the true motion.
fn check_deficient(
    layout: &Layout,
    stds: &[f64],
    mode: Mode,
    m: &Motion,
    expected_unobservable: Option<&[Vector3<f64>]>,
    literal: bool,
) -> Result<(), TestCaseError> {
    let obs = analyse(layout, stds, mode);
    assert_orthonormal_split(&obs);
    prop_assert!(obs.observable_rank < 3, "{mode}: {obs:?}");
    let r = obs.observable_rank;
    match design(layout, stds, mode) {
        Err(SolveError::NotIdentifiable { observability }) => {
            prop_assert_eq!(observability.mode, mode);
            prop_assert_eq!(observability.observable_rank, r);
            prop_assert_eq!(&*observability, &obs);
        }
        other => prop_assert!(false, "expected NotIdentifiable, got {other:?}"),
    }
    if let Some(expected) = expected_unobservable {
        prop_assert_eq!(expected.len(), 3 - r);
        // each reported unobservable direction lies in the expected space and vice versa
        for d in &obs.unobservable_directions {
            let inside: f64 = expected.iter().map(|e| e.dot(d).powi(2)).sum();
            prop_assert!((inside - 1.0).abs() < 1e-8, "{d:?} outside {expected:?}");
        }
    }
    let tol = obs.rank_tolerance;
    for (k, s) in obs.relative_singular_values.iter().enumerate() {
        if k < r {
            prop_assert!(*s > tol, "observable σ_{k} = {s:e}");
        } else {
            prop_assert!(*s <= tol, "unobservable σ_{k} = {s:e}");
        }
    }

    let reg = Regressor::of(layout);
    let nui = nuisance(&reg, mode);
    let base = m.readings(layout);
    for d in &obs.unobservable_directions {
        prop_assert!(
            outside_range(&nui, &tangential_along(&reg, d)) < 1e-8
                || tangential_along(&reg, d).norm() < 1e-14,
            "{mode}: unobservable {d:?}: |T d| = {:e}, outside range {:e}, rel sv {:?}",
            tangential_along(&reg, d).norm(),
            outside_range(&nui, &tangential_along(&reg, d)),
            obs.relative_singular_values
        );
        for c in [1.0, -7.5, 40.0] {
            let moved = Motion {
                omega_dot: m.omega_dot + d * c,
                ..*m
            };
            let delta =
                DVector::from_vec(moved.readings(layout)) - DVector::from_column_slice(&base);
            let scale = max_abs(&base) + c.abs() * MAX_RADIUS;
            if literal {
                prop_assert!(
                    delta.amax() <= 64.0 * EPS * scale,
                    "readings moved by {:e}",
                    delta.amax()
                );
            } else if delta.amax() > 64.0 * EPS * scale {
                prop_assert!(
                    outside_range(&nui, &delta) < 1e-8,
                    "change not absorbed by the nuisance"
                );
            }
        }
    }
    for o in &obs.observable_directions {
        prop_assert!(outside_range(&nui, &tangential_along(&reg, o)) > 1e-6);
    }

    // solve in the observable subspace only
    if r > 0 {
        let dmat = DMatrix::from_fn(3, r, |i, j| obs.observable_directions[j][i]);
        let td = &reg.tangential * &dmat;
        let mut y = DVector::from_vec(base.clone());
        if mode == Mode::GyroAided {
            y -= &reg.centripetal
                * DVector::from_column_slice(centripetal_vector(&m.omega).as_slice());
        }
        // whitened, as the library weighs; the nuisance may be rank-deficient
        let w = DMatrix::from_diagonal(&DVector::from_iterator(
            stds.len(),
            stds.iter().map(|s| 1.0 / s),
        ));
        let alpha = solve_for_tail(&(&w * &nui), &(&w * &td), &(&w * &y));
        for j in 0..r {
            let alpha = alpha[j];
            let truth = obs.observable_directions[j].dot(&m.omega_dot);
            let tol = 1e-9 * (MAX_ANGULAR_ACCEL + max_abs(&base) / MIN_RADIUS);
            prop_assert!(
                (alpha - truth).abs() <= tol,
                "{mode} subspace solve {j}: {alpha} vs {truth}, rel sv {:?}",
                obs.relative_singular_values
            );
        }
    }
    Ok(())
}

/// `n` sensors in the plane z = 0 with axes in that plane, then turned by `r`: the
/// tangential columns are all along the normal (l × u ⊥ plane).
fn planar_layout(
    n: std::ops::RangeInclusive<usize>,
) -> impl Strategy<Value = (Layout, Vector3<f64>)> {
    (
        proptest::collection::vec(
            (
                MIN_RADIUS..=MAX_RADIUS,
                0.0..std::f64::consts::TAU,
                0.0..std::f64::consts::TAU,
            ),
            n,
        ),
        rotation(),
    )
        .prop_filter_map("two sensors coincide", |(sensors, r)| {
            let sensors = sensors
                .into_iter()
                .map(|(rad, th, ph)| {
                    let p = r * Vector3::new(rad * th.cos(), rad * th.sin(), 0.0);
                    let u = r * Vector3::new(ph.cos(), ph.sin(), 0.0);
                    Accelerometer::new(p, u).unwrap()
                })
                .collect();
            Some((Layout::new(sensors).ok()?, r * Vector3::z()))
        })
}

/// `n` sensors at random positions, all sensing along one random axis.
fn parallel_layout(
    n: std::ops::RangeInclusive<usize>,
) -> impl Strategy<Value = (Layout, Vector3<f64>)> {
    (proptest::collection::vec(position(), n), unit_vector()).prop_filter_map(
        "two sensors coincide",
        |(ps, a)| {
            let sensors = ps
                .into_iter()
                .map(|p| Accelerometer::new(p, a).unwrap())
                .collect();
            Some((Layout::new(sensors).ok()?, a))
        },
    )
}

/// An orthonormal pair spanning the plane orthogonal to `n`.
fn plane_basis(n: &Vector3<f64>) -> [Vector3<f64>; 2] {
    let a = if n.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let e1 = n.cross(&a).normalize();
    [e1, n.cross(&e1)]
}

proptest! {
    #![proptest_config(config(128))]

    /// Coplanar sensors with axes in their plane: every moment arm l × u is along the normal,
    /// so only ω̇ about the normal is observable, in both modes, and in-plane ω̇ does not
    /// change a single reading. Gyro-aided, f along the normal is unobservable too.
    #[test]
    fn coplanar_in_plane_axes_observe_only_the_normal(
        (layout, normal) in planar_layout(6..=20),
        m in motion(),
    ) {
        let stds = vec![1e-3; layout.len()];
        let reg = Regressor::of(&layout);
        // degenerate draw: the normal's tangential column vanishes or is absorbed
        prop_assume!(outside_range(&nuisance(&reg, Mode::GyroFree), &tangential_along(&reg, &normal)) > 1e-4);
        let in_plane = plane_basis(&normal);
        for mode in [Mode::GyroFree, Mode::GyroAided] {
            let obs = analyse(&layout, &stds, mode);
            prop_assert_eq!(obs.observable_rank, 1, "{}", mode);
            prop_assert!((obs.observable_directions[0].dot(&normal).abs() - 1.0).abs() < 1e-9);
            check_deficient(&layout, &stds, mode, &m, Some(&in_plane[..]), true)?;
        }
        let aided = analyse(&layout, &stds, Mode::GyroAided);
        prop_assert!(!aided.force_identifiable);
        prop_assert_eq!(aided.force_rank, 2);
    }

    /// All sensing axes parallel (to a): gyro-aided, ω̇ along a changes no reading (rank 2,
    /// f only along a); gyro-free nothing is observable, the centripetal products W_xz,
    /// W_yz absorb both tangential columns.
    #[test]
    fn parallel_axes_lose_the_axis_direction(
        (layout, axis) in parallel_layout(6..=20),
        m in motion(),
    ) {
        let stds = vec![1e-3; layout.len()];
        let reg = Regressor::of(&layout);
        let [e1, e2] = plane_basis(&axis);
        prop_assume!(relative_singular_value(&hcat(&[&reg.force, &(&reg.tangential * DMatrix::from_fn(3, 2, |i, j| [e1, e2][j][i]))]), 3) > 1e-4);
        let aided = analyse(&layout, &stds, Mode::GyroAided);
        prop_assert_eq!(aided.observable_rank, 2);
        prop_assert!(!aided.force_identifiable);
        prop_assert_eq!(aided.force_rank, 1);
        check_deficient(&layout, &stds, Mode::GyroAided, &m, Some(&[axis][..]), true)?;
        let free = analyse(&layout, &stds, Mode::GyroFree);
        prop_assert_eq!(free.observable_rank, 0);
        check_deficient(&layout, &stds, Mode::GyroFree, &m, None, false)?;
    }

    /// Four to six triads in one (random, offset) plane: gyro-free only ω̇ about the plane
    /// normal; in-plane ω̇ changes the readings only by what f and w can absorb.
    /// Gyro-aided they are identifiable.
    #[test]
    fn coplanar_triads_are_gyro_free_only_about_the_normal(
        k in 4usize..=6,
        pts in proptest::collection::vec((-0.3f64..=0.3, -0.3f64..=0.3), 6),
        orient in proptest::collection::vec(rotation(), 6),
        offset in -0.2f64..=0.2,
        r in rotation(),
        m in motion(),
    ) {
        let centres: Vec<Vector3<f64>> =
            pts[..k].iter().map(|&(x, y)| r * Vector3::new(x, y, offset)).collect();
        prop_assume!({
            let mean = centres.iter().sum::<Vector3<f64>>() / k as f64;
            let c = DMatrix::from_fn(k, 3, |i, j| centres[i][j] - mean[j]);
            let s = singular_values(&c);
            s[1] > 0.02 && s[1] > 1e-2 * s[0]
        });
        let mut sensors = Vec::new();
        for (c, o) in centres.iter().zip(&orient) {
            sensors.extend(leverarm::array::triad(*c, o).unwrap().sensors().iter().cloned());
        }
        let layout = Layout::new(sensors);
        prop_assume!(layout.is_ok(), "shrinking made two sensors coincide");
        let layout = layout.unwrap();
        let stds = vec![1e-3; 3 * k];
        let normal = r * Vector3::z();
        let free = analyse(&layout, &stds, Mode::GyroFree);
        prop_assert_eq!(free.observable_rank, 1);
        prop_assert!((free.observable_directions[0].dot(&normal).abs() - 1.0).abs() < 1e-8);
        check_deficient(&layout, &stds, Mode::GyroFree, &m, Some(&plane_basis(&normal)[..]), false)?;
        prop_assert!(analyse(&layout, &stds, Mode::GyroAided).is_identifiable());
    }

    /// Generic N = 10 and 11 gyro-free: N − 9 observable directions, and they pass every
    /// check of `check_deficient` (no expected span: the geometry decides it).
    #[test]
    fn generic_ten_and_eleven_are_partially_gyro_free(
        (layout, stds) in layout_with_noise(10..=11),
        m in motion(),
    ) {
        prop_assume!(Genericity::of(&layout, &stds).is_generic());
        check_deficient(&layout, &stds, Mode::GyroFree, &m, None, false)?;
    }

    /// Axes in one plane but positions in 3-D: gyro-aided ω̇ is fully observable but f along
    /// the normal is not (`NotIdentifiable` with force rank 2); gyro-free only the normal
    /// survives (the in-plane tangential columns equal centripetal columns u_y l_z, u_x l_z).
    #[test]
    fn axes_in_one_plane_lose_the_normal_force(
        ps in proptest::collection::vec(position(), 8..=20),
        phis in proptest::collection::vec(0.0..std::f64::consts::TAU, 20),
        r in rotation(),
        m in motion(),
    ) {
        let normal = r * Vector3::z();
        let sensors = ps
            .iter()
            .zip(&phis)
            .map(|(p, ph)| Accelerometer::new(*p, r * Vector3::new(ph.cos(), ph.sin(), 0.0)).unwrap())
            .collect();
        let layout = Layout::new(sensors);
        prop_assume!(layout.is_ok(), "shrinking made two sensors coincide");
        let layout = layout.unwrap();
        let stds = vec![1e-3; layout.len()];
        let reg = Regressor::of(&layout);
        prop_assume!(relative_singular_value(&whiten_equilibrate(&hcat(&[&reg.force, &reg.tangential]), &stds), 5) > 1e-4);
        prop_assume!(outside_range(&nuisance(&reg, Mode::GyroFree), &tangential_along(&reg, &normal)) > 1e-4);
        let aided = analyse(&layout, &stds, Mode::GyroAided);
        prop_assert_eq!(aided.observable_rank, 3);
        prop_assert_eq!(aided.force_rank, 2);
        prop_assert!(!aided.is_identifiable());
        prop_assert!(
            matches!(
                design(&layout, &stds, Mode::GyroAided),
                Err(SolveError::NotIdentifiable { ref observability }) if observability.force_rank == 2
            ),
            "{:?}", design(&layout, &stds, Mode::GyroAided).err()
        );
        let free = analyse(&layout, &stds, Mode::GyroFree);
        prop_assert_eq!(free.observable_rank, 1);
        prop_assert!((free.observable_directions[0].dot(&normal).abs() - 1.0).abs() < 1e-8);
        check_deficient(&layout, &stds, Mode::GyroFree, &m, Some(&plane_basis(&normal)[..]), false)?;
    }
}

// ---------------------------------------------------------------------------------------
// 4. Rotation equivariance; 5. 1/l² scaling.
// ---------------------------------------------------------------------------------------

/// Check `est_rot(A, Rω) = R est(A, ω)` for arbitrary readings, and the forward model
/// version: readings are invariant under a joint rotation of layout and motion.
fn check_rotation(
    layout: &Layout,
    stds: &[f64],
    mode: Mode,
    r: &Rotation3<f64>,
    m: &Motion,
    arbitrary: &[f64],
) -> Result<(), TestCaseError> {
    let rotated = layout.rotated(r);
    let d = design(layout, stds, mode).unwrap();
    let dr = design(&rotated, stds, mode).unwrap();
    let (o, or) = (d.observability(), dr.observability());
    // κ is frame-invariant in both modes: gyro-free it is that of the whitened projected T,
    // whose singular values a rotation keeps; gyro-aided the blocks of [F T] are scaled by
    // their Frobenius norms, which a rotation keeps (`gyro_aided_condition_number_is_frame_invariant`)
    let kappa = o.condition_number.max(or.condition_number);
    prop_assert!(
        (or.condition_number - o.condition_number).abs() <= 1e-9 * kappa,
        "κ {} vs {}",
        or.condition_number,
        o.condition_number
    );
    prop_assert_eq!(or.nuisance_rank, o.nuisance_rank);
    let n = layout.len() as f64;

    // forward model: a scalar reading does not depend on the frame it is computed in
    let a = m.readings(layout);
    let ar = m.rotated(r).readings(&rotated);
    let mag = model_magnitudes(layout, m);
    for ((x, y), s) in a.iter().zip(&ar).zip(&mag) {
        prop_assert!((x - y).abs() <= 64.0 * EPS * s, "reading {x} vs {y}");
    }
    let e = d.estimator().estimate(&a, &m.omega);
    let er = dr.estimator().estimate(&ar, &(r * m.omega));
    let (tw, tf) = tolerance(&d, &mag, &m.omega);
    close(
        "rotated ω̇ (model)",
        &er.angular_acceleration,
        &(r * m.omega_dot),
        &tw,
    )?;
    close(
        "R ω̇ (model)",
        &(r * e.angular_acceleration),
        &(r * m.omega_dot),
        &tw,
    )?;
    if let (Some(fr), Some(tf)) = (er.force, tf) {
        close("rotated f (model)", &fr, &(r * m.f), &tf)?;
    }

    // arbitrary readings: the two linear maps are R-conjugate (two designs, twice the error)
    let e = d.estimator().estimate(arbitrary, &m.omega);
    let er = dr.estimator().estimate(arbitrary, &(r * m.omega));
    let (tw, tf) = tolerance(&d, &magnitudes(arbitrary), &m.omega);
    close(
        "rotated ω̇ (arbitrary)",
        &er.angular_acceleration,
        &(r * e.angular_acceleration),
        &(tw * 2.0),
    )?;
    if mode == Mode::GyroAided {
        close(
            "rotated f (arbitrary)",
            &er.force.unwrap(),
            &(r * e.force.unwrap()),
            &(tf.unwrap() * 2.0),
        )?;
    }

    // covariances rotate as R Cov Rᵀ; the gyro sensitivity as R G Rᵀ at R ω
    let rm = r.matrix();
    // a covariance is K̃ K̃ᵀ: twice the gains' relative error
    let kf = condition(&d).max(condition(&dr));
    let ctol = 2.0 * ROUNDING * EPS * (kf + n);
    let c = budget::wdot_covariance(&d);
    let cr = budget::wdot_covariance(&dr);
    prop_assert!(
        rel(&cr, &(rm * c * rm.transpose())) <= ctol,
        "Cov: {:e}",
        rel(&cr, &(rm * c * rm.transpose()))
    );
    prop_assert!(
        rel(
            dr.wdot_covariance(),
            &(rm * d.wdot_covariance() * rm.transpose())
        ) <= ctol
    );
    if mode == Mode::GyroAided {
        let f = d.force_covariance().unwrap();
        let fr = dr.force_covariance().unwrap();
        prop_assert!(rel(fr, &(rm * f * rm.transpose())) <= ctol);
        let g = budget::gyro_sensitivity(&d, &m.omega);
        let gr = budget::gyro_sensitivity(&dr, &(r * m.omega));
        let gtol = ROUNDING * EPS * (kf + n) * gyro_scale(&d, &m.omega);
        prop_assert!(
            (gr - rm * g * rm.transpose()).norm() <= 2.0 * gtol,
            "G: {:e} > {:e}",
            (gr - rm * g * rm.transpose()).norm(),
            gtol
        );
    }
    Ok(())
}

proptest! {
    #![proptest_config(config(128))]

    /// Rotating layout and motion together rotates ω̇ (and f): estimates on the rotated
    /// layout are R times the originals, covariances R Cov Rᵀ, condition numbers equal.
    #[test]
    fn joint_rotation_rotates_estimates_and_covariances(
        (layout, stds) in layout_with_noise(6..=40),
        r in rotation(),
        m in motion(),
        arbitrary in arbitrary_readings(40),
    ) {
        prop_assume!(Genericity::of(&layout, &stds).is_generic());
        let a = &arbitrary[..layout.len()];
        check_rotation(&layout, &stds, Mode::GyroAided, &r, &m, a)?;
        if layout.len() >= 12 {
            check_rotation(&layout, &stds, Mode::GyroFree, &r, &m, a)?;
        }
    }

    /// The same for the presets (config 1 gyro-free and aided, config 2 aided, tetrahedron
    /// both).
    #[test]
    fn joint_rotation_of_presets(
        l in arm(),
        r in rotation(),
        m in motion(),
        arbitrary in arbitrary_readings(12),
    ) {
        for (layout, mode) in [
            (config1(l).unwrap(), Mode::GyroFree),
            (config1(l).unwrap(), Mode::GyroAided),
            (config2(l).unwrap(), Mode::GyroAided),
            (tetrahedron(l).unwrap(), Mode::GyroFree),
            (tetrahedron(l).unwrap(), Mode::GyroAided),
        ] {
            let stds = vec![1e-3; layout.len()];
            check_rotation(&layout, &stds, mode, &r, &m, &arbitrary[..layout.len()])?;
        }
    }
}

/// All positions times `s`.
fn scaled(layout: &Layout, s: f64) -> Layout {
    Layout::new(
        layout
            .sensors()
            .iter()
            .map(|a| Accelerometer::new(a.position() * s, a.axis().into_inner()).unwrap())
            .collect(),
    )
    .unwrap()
}

fn check_scaling(
    layout: &Layout,
    stds: &[f64],
    mode: Mode,
    s: f64,
    omega: &Vector3<f64>,
) -> Result<(), TestCaseError> {
    let d = design(layout, stds, mode).unwrap();
    let ds = design(&scaled(layout, s), stds, mode).unwrap();
    let kappa = d.observability().condition_number;
    let kf = condition(&d).max(condition(&ds));
    let tol = 2.0 * ROUNDING * EPS * (kf + layout.len() as f64);
    // the equilibrated design is unchanged by the scaling, so is its condition number
    prop_assert!((ds.observability().condition_number - kappa).abs() <= 1e-9 * kappa);
    let c = budget::wdot_covariance(&d);
    let cs = budget::wdot_covariance(&ds);
    prop_assert!(
        rel(&(cs * (s * s)), &c) <= tol,
        "{mode}: Cov·s² vs Cov: {:e}",
        rel(&(cs * (s * s)), &c)
    );
    prop_assert!(rel(&(ds.wdot_covariance() * (s * s)), d.wdot_covariance()) <= tol);
    // the Cramér–Rao bound goes through the Fisher information MᵀM, which squares κ
    let crb = budget::cramer_rao_bound(&d).unwrap();
    let crbs = budget::cramer_rao_bound(&ds).unwrap();
    let crb_tol = CRB_ROUNDING * EPS * (kf + layout.len() as f64).powi(2);
    prop_assert!(
        rel(&(crbs * (s * s)), &crb) <= crb_tol,
        "CRB: {:e}",
        rel(&(crbs * (s * s)), &crb)
    );
    // the ω̇ gains scale as 1/s (compared whitened, K diag(σ), where the design's error is
    // uniform)
    let sig = DMatrix::from_diagonal(&DVector::from_column_slice(stds));
    let k = d.estimator().wdot_gain() * &sig;
    let ks = ds.estimator().wdot_gain() * &sig;
    prop_assert!((ks * s - &k).norm() <= tol * k.norm());
    if mode == Mode::GyroAided {
        // f does not depend on the size of the array
        let f = d.force_covariance().unwrap();
        let fs = ds.force_covariance().unwrap();
        prop_assert!(rel(fs, f) <= tol, "force Cov: {:e}", rel(fs, f));
        // and neither does ∂ω̂̇/∂ω: K ∝ 1/s, J ∝ s
        let g = budget::gyro_sensitivity(&d, omega);
        let gs = budget::gyro_sensitivity(&ds, omega);
        let gtol = 2.0 * ROUNDING * EPS * (kf + layout.len() as f64) * gyro_scale(&d, omega);
        prop_assert!(
            (gs - g).norm() <= gtol,
            "G: {:e} > {:e}",
            (gs - g).norm(),
            gtol
        );
    }
    Ok(())
}

proptest! {
    #![proptest_config(config(128))]

    /// Scaling every position by s divides the ω̇ covariance (and the CRB) by s² in both
    /// modes; the force covariance and the gyro sensitivity do not change.
    #[test]
    fn covariance_scales_as_inverse_square_of_size(
        (layout, stds) in layout_with_noise(6..=40),
        s in 0.1f64..=10.0,
        omega in vector_up_to(MAX_RATE),
    ) {
        prop_assume!(Genericity::of(&layout, &stds).is_generic());
        check_scaling(&layout, &stds, Mode::GyroAided, s, &omega)?;
        if layout.len() >= 12 {
            check_scaling(&layout, &stds, Mode::GyroFree, s, &omega)?;
        }
    }

    /// The presets: config 1 and the tetrahedron gyro-free, config 2 gyro-aided, by
    /// changing l (eq. 25: each config-1 variance is σ²/(2l²)).
    #[test]
    fn preset_covariance_scales_as_inverse_square_of_arm(l in arm(), s in 0.1f64..=10.0) {
        let omega = Vector3::new(0.3, -1.0, 2.0);
        check_scaling(&config1(l).unwrap(), &[1e-3; 6], Mode::GyroFree, s, &omega)?;
        check_scaling(&config2(l).unwrap(), &[1e-3; 6], Mode::GyroAided, s, &omega)?;
        check_scaling(&tetrahedron(l).unwrap(), &[1e-3; 12], Mode::GyroFree, s, &omega)?;
        let d = design(&config1(l).unwrap(), &[1e-3; 6], Mode::GyroFree).unwrap();
        let c = budget::wdot_covariance(&d);
        for k in 0..3 {
            prop_assert!((c[(k, k)] / (1e-6 / (2.0 * l * l)) - 1.0).abs() < 1e-12);
        }
    }
}

// ---------------------------------------------------------------------------------------
// 7. f32 against f64; batch against per-sample.
// ---------------------------------------------------------------------------------------

/// The f32 estimate of the cast estimator against the f64 one, within the worst-case
/// first-order rounding bound of an f32 dot product: `(N + 10) ε₃₂ · scale` (N − 1
/// additions, one product, the casts of K and A, and the f32 centripetal vector).
fn check_f32(
    est: &DynEstimator<f64>,
    a: &[f64],
    omega: &Vector3<f64>,
) -> Result<(), TestCaseError> {
    let e32 = est.cast::<f32>();
    let a32: Vec<f32> = a.iter().map(|&x| x as f32).collect();
    let w32: Vector3<f32> = omega.cast();
    let got = e32.estimate(&a32, &w32);
    let want = est.estimate(a, omega);
    let (sw, sf) = rounding_scale(est, a, omega);
    let k = (a.len() as f64 + 10.0) * f64::from(f32::EPSILON);
    close(
        "f32 ω̇",
        &got.angular_acceleration.cast::<f64>(),
        &want.angular_acceleration,
        &(sw * k),
    )?;
    prop_assert_eq!(got.force.is_some(), want.force.is_some());
    if let (Some(g), Some(w)) = (got.force, want.force) {
        close("f32 f", &g.cast::<f64>(), &w, &(sf.unwrap() * k))?;
    }
    Ok(())
}

proptest! {
    #![proptest_config(config(256))]

    /// f32 estimators (cast from the f64 design) agree with f64 within f32 rounding, on
    /// arbitrary readings and on noise-free readings of a random motion.
    #[test]
    fn f32_estimators_agree_with_f64(
        (layout, stds) in layout_with_noise(6..=40),
        m in motion(),
        arbitrary in arbitrary_readings(40),
    ) {
        prop_assume!(Genericity::of(&layout, &stds).is_generic());
        let mut modes = vec![Mode::GyroAided];
        if layout.len() >= 12 {
            modes.push(Mode::GyroFree);
        }
        for mode in modes {
            let d = design(&layout, &stds, mode).unwrap();
            check_f32(d.estimator(), &arbitrary[..layout.len()], &m.omega)?;
            check_f32(d.estimator(), &m.readings(&layout), &m.omega)?;
        }
    }

    /// The closed forms in f32 agree with f64 (eq. 24: four terms; eq. 26: two terms and a
    /// product).
    #[test]
    fn f32_closed_forms_agree_with_f64(l in arm(), a in arbitrary_readings(6), omega in vector_up_to(MAX_RATE)) {
        let a64: [f64; 6] = a.clone().try_into().unwrap();
        let a32 = a64.map(|x| x as f32);
        let w32: Vector3<f32> = omega.cast();
        let e = f64::from(f32::EPSILON);
        let c1 = Config1ClosedForm::<f64>::new(l).unwrap().angular_acceleration(&a64);
        let c1f = Config1ClosedForm::<f32>::new(l).unwrap().angular_acceleration(&a32);
        let s1 = 4.0 * max_abs(&a) * 2f64.sqrt() / (4.0 * l);
        close("eq.24 f32", &c1f.cast::<f64>(), &c1, &Vector3::repeat(8.0 * e * s1))?;
        let c2 = Config2ClosedForm::<f64>::new(l).unwrap();
        let c2f = Config2ClosedForm::<f32>::new(l).unwrap();
        let s2 = max_abs(&a) / l + omega.norm_squared();
        close("eq.26 f32", &c2f.angular_acceleration(&a32, &w32).cast::<f64>(), &c2.angular_acceleration(&a64, &omega), &Vector3::repeat(8.0 * e * s2))?;
        close("eq.26 f f32", &c2f.force(&a32).cast::<f64>(), &c2.force(&a64), &Vector3::repeat(4.0 * e * max_abs(&a)))?;
    }

    /// The batches give exactly the per-sample estimates (f64 and f32, rows and columns).
    #[test]
    fn batch_equals_per_sample(
        (layout, stds) in layout_with_noise(12..=20),
        samples in 1usize..=16,
        seed in proptest::collection::vec(-50.0f64..=50.0, 20 * 16),
        omegas in proptest::collection::vec(vector_up_to(MAX_RATE), 16),
    ) {
        prop_assume!(Genericity::of(&layout, &stds).is_generic());
        let n = layout.len();
        let buf = &seed[..n * samples];
        for mode in [Mode::GyroFree, Mode::GyroAided] {
            let est = design(&layout, &stds, mode).unwrap().into_estimator();
            let aided = mode == Mode::GyroAided;
            let mut wdot = vec![Vector3::zeros(); samples];
            let mut force = vec![Vector3::zeros(); if aided { samples } else { 0 }];
            est.estimate_batch(buf, &omegas[..samples], &mut wdot, &mut force).unwrap();
            for k in 0..samples {
                let e = est.estimate(&buf[k * n..(k + 1) * n], &omegas[k]);
                prop_assert_eq!(wdot[k], e.angular_acceleration);
                prop_assert_eq!(force.get(k).copied(), e.force);
            }
            let e32 = est.cast::<f32>();
            let b32: Vec<f32> = buf.iter().map(|&x| x as f32).collect();
            let w32: Vec<Vector3<f32>> = omegas[..samples].iter().map(|w| w.cast()).collect();
            let mut wdot32 = vec![Vector3::zeros(); samples];
            e32.angular_acceleration_batch(&b32, &w32, &mut wdot32).unwrap();
            // columns: sensor-major readings, the rates and ω̇ as x, y, z slices
            let soa: Vec<f32> = (0..n).flat_map(|i| (0..samples).map(move |k| (i, k))).map(|(i, k)| b32[k * n + i]).collect();
            let wc: [Vec<f32>; 3] = std::array::from_fn(|c| w32.iter().map(|w| w[c]).collect());
            let (mut x, mut y, mut z) = (vec![0.0; samples], vec![0.0; samples], vec![0.0; samples]);
            e32.angular_acceleration_batch_soa(&soa, [&wc[0], &wc[1], &wc[2]], [&mut x, &mut y, &mut z]).unwrap();
            for k in 0..samples {
                let want = e32.angular_acceleration(&b32[k * n..(k + 1) * n], &w32[k]);
                prop_assert_eq!(wdot32[k], want);
                prop_assert_eq!(Vector3::new(x[k], y[k], z[k]), want);
            }
        }
    }
}

/// The trait object view: the general estimator, eq. 24 and eq. 26 are interchangeable
/// `AngularAccelSolver`s and report their modes and sizes.
#[test]
fn solvers_are_interchangeable_behind_the_trait() {
    let l = 0.05;
    let noise = AccelNoise::Default(1e-3);
    let general1 = Estimator::gyro_free(&config1(l).unwrap(), &noise).unwrap();
    let general2 = Estimator::gyro_aided(&config2(l).unwrap(), &noise).unwrap();
    let c1 = Config1ClosedForm::<f64>::new(l).unwrap();
    let c2 = Config2ClosedForm::<f64>::new(l).unwrap();
    let m = Motion {
        f: Vector3::new(0.3, -9.7, 1.2),
        omega: Vector3::new(2.0, -3.0, 1.5),
        omega_dot: Vector3::new(10.0, -20.0, 5.0),
    };
    let a1 = m.readings(&config1(l).unwrap());
    let a2 = m.readings(&config2(l).unwrap());
    let cases: [(&dyn AngularAccelSolver<Scalar = f64>, &[f64], Mode); 4] = [
        (&general1, &a1, Mode::GyroFree),
        (&c1, &a1, Mode::GyroFree),
        (&general2, &a2, Mode::GyroAided),
        (&c2, &a2, Mode::GyroAided),
    ];
    for (solver, a, mode) in cases {
        assert_eq!(solver.sensors(), 6);
        assert_eq!(solver.mode(), mode);
        let got = solver.solve(a, &m.omega);
        assert!((got - m.omega_dot).norm() < 1e-9, "{mode}: {got:?}");
    }
}

/// The gyro-aided condition number is `σ_max/σ_min` of `[F T]` equilibrated by blocks (one
/// scale for F, one for T), so the same physical layout described in a rotated frame reports
/// the same κ. (Column-by-column equilibration, the first design, changed κ by up to 3.3×
/// under rotation.)
#[test]
fn gyro_aided_condition_number_is_frame_invariant() {
    let mut runner = runner();
    let strategy = (layout_with_noise(6..=20), rotation());
    let mut worst: f64 = 1.0;
    for _ in 0..200 {
        let ((layout, stds), r) = draw(&strategy, &mut runner);
        if !Genericity::of(&layout, &stds).is_generic() {
            continue;
        }
        let a = analyse(&layout, &stds, Mode::GyroAided).condition_number;
        let b = analyse(&layout.rotated(&r), &stds, Mode::GyroAided).condition_number;
        worst = worst.max(a / b).max(b / a);
    }
    assert!(
        worst <= 1.0 + 1e-9,
        "κ changes by a factor {worst} under rotation"
    );
}

// ---------------------------------------------------------------------------------------
// 9. Noise scale and spread (issue 7): the geometry decides, the weights only weigh.
// ---------------------------------------------------------------------------------------

/// The reference BLUE of ω̇ (gain 3×N, covariance) by double-double WLS on the full design
/// (of full column rank for generic layouts, N ≥ 12 gyro-free).
fn dd_reference(layout: &Layout, stds: &[f64], mode: Mode) -> (DMatrix<f64>, Matrix3<f64>) {
    let reg = Regressor::of(layout);
    let g = match mode {
        Mode::GyroFree => hcat(&[&reg.force, &reg.centripetal, &reg.tangential]),
        Mode::GyroAided => hcat(&[&reg.force, &reg.tangential]),
        other => panic!("no reference for {other}"),
    };
    let p = g.ncols();
    let (k, cov) = dd::wls(&g, stds);
    (
        k.rows(p - 3, 3).into_owned(),
        Matrix3::from_fn(|i, j| cov[(p - 3 + i, p - 3 + j)]),
    )
}

proptest! {
    #![proptest_config(config(64))]

    /// Every σ times 10^e, e ∈ [-150, 150]: the same observability, gains and estimates in
    /// both modes; the covariance times s² (checked for |e| ≤ 100, where s² σ² fits in an
    /// f64 with all its digits).
    #[test]
    fn a_common_noise_scale_leaves_the_design_unchanged(
        (layout, stds) in layout_with_noise(12..=30),
        e in -150.0f64..=150.0,
        m in motion(),
    ) {
        prop_assume!(Genericity::of(&layout, &stds).is_generic());
        let s = 10f64.powf(e);
        let scaled: Vec<f64> = stds.iter().map(|x| x * s).collect();
        let a = m.readings(&layout);
        for mode in [Mode::GyroFree, Mode::GyroAided] {
            let d = design(&layout, &stds, mode).unwrap();
            let ds = design(&layout, &scaled, mode).unwrap();
            prop_assert_eq!(ds.observability(), d.observability());
            let tol = ROUNDING * EPS * (condition(&d) + layout.len() as f64);
            let k = d.estimator().wdot_gain();
            let dk = (ds.estimator().wdot_gain() - k).norm() / k.norm();
            prop_assert!(dk <= tol, "{}: gains differ by {:e}", mode, dk);
            let (tw, _) = tolerance(&d, &model_magnitudes(&layout, &m), &m.omega);
            close(
                "ω̇ with scaled σ",
                &ds.estimator().angular_acceleration(&a, &m.omega),
                &d.estimator().angular_acceleration(&a, &m.omega),
                &(tw * 2.0),
            )?;
            if e.abs() <= 100.0 {
                let c = ds.wdot_covariance() / s / s;
                prop_assert!(rel(&c, d.wdot_covariance()) <= 2.0 * tol, "Cov: {:e}", rel(&c, d.wdot_covariance()));
            }
        }
    }

    /// σ log-uniform over 1e-6…1e3 m/s² (nine decades) on generic N = 12–24 layouts: the
    /// design is the BLUE of an independent double-double reference to `ROUNDING · ε ·
    /// (κ + N)` (κ reported, of the geometry): whitened gain `K Σ`, reported covariance and
    /// `K R Kᵀ` (normwise relative); the budget attains the CRB; identifiability is that of
    /// the geometry.
    #[test]
    fn noise_spread_over_nine_decades_gives_the_blue(
        layout in generic_layout(12..=24),
        exps in proptest::collection::vec(-6.0f64..=3.0, 24),
    ) {
        let n = layout.len();
        prop_assume!(Genericity::of(&layout, &vec![1.0; n]).is_generic());
        let stds: Vec<f64> = exps[..n].iter().map(|e| 10f64.powf(*e)).collect();
        let sig = DMatrix::from_diagonal(&DVector::from_column_slice(&stds));
        for mode in [Mode::GyroFree, Mode::GyroAided] {
            prop_assert_eq!(analyse(&layout, &stds, mode), analyse(&layout, &vec![1e-3; n], mode));
            let d = design(&layout, &stds, mode).unwrap();
            let (k_ref, cov_ref) = dd_reference(&layout, &stds, mode);
            let tol = ROUNDING * EPS * (d.observability().condition_number + n as f64);
            let k = d.estimator().wdot_gain();
            let g = (k * &sig - &k_ref * &sig).norm() / (&k_ref * &sig).norm();
            prop_assert!(g <= tol, "{}: whitened gain off by {:e} > {:e}", mode, g, tol);
            prop_assert!(rel(d.wdot_covariance(), &cov_ref) <= 2.0 * tol);
            prop_assert!(rel(&budget::wdot_covariance(&d), &cov_ref) <= 2.0 * tol);
            prop_assert!(budget::ErrorBudget::new(&d, &Default::default()).unwrap().attains_crb);
        }
    }
}
