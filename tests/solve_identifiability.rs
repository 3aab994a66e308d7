//! Property tests of the solvers' identifiability: random generic layouts (rank [F C] =
//! min(N, 9), `docs/model.md`), degenerate draws counted, random triad layouts, and
//! rank-deficient layouts (coplanar, parallel) with their observable directions.
//!
//! All proptests run from a fixed seed ([`common::config`]); degenerate draws (near-singular
//! geometry, by an independent nalgebra check with 1000× the library's rank tolerance) are
//! skipped with `prop_assume!`; tolerances are those of `tests/common/solve.rs`.

mod common;

use common::solve::*;
use common::*;
use leverarm::array::{AccelArray, Accelerometer, Layout};
use leverarm::error::SolveError;
use leverarm::model::{Regressor, centripetal_vector};
use leverarm::solve::Mode;
use nalgebra::{DMatrix, DVector, Vector3};
use proptest::prelude::*;

// ---------------------------------------------------------------------------------------
// Identifiability of random generic layouts (`docs/model.md`: rank [F C] = min(N, 9)).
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
// Rank-deficient layouts: the reported directions are right.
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
