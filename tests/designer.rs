//! The layout designer's proof (issue 10): the information bound and its derivation, the
//! designer reaching it, beating random layouts and the presets, the exchange algorithm
//! against exhaustive search, failure tolerance, invariance, the answer for six sensors in a
//! cube, field-named errors, determinism, cancellation and time limits; the fused mode
//! against the fused Cramér–Rao bound.
//!
//! The full sweep (N = 6–24 in a box, a ball and a board, both modes, against 100 random
//! layouts each) is `examples/designer_sweep.rs`; here a cheap version keeps CI to seconds.

use leverarm::array::{AccelArray, Accelerometer, Layout, Preset, config1, config2};
use leverarm::budget;
use leverarm::budget::FusedBudget;
use leverarm::design::{AccelNoise, Design, DesignOptions, FusedDesign, GyroTriad};
use leverarm::error::ParameterError;
use leverarm::model::Regressor;
use leverarm::placement::{
    Axes, Criterion, Envelope, Outline, PlacementError, PlacementMode, PlacementProblem,
    RunOptions, SensorSpec, Shape, Start, Stop,
};
use leverarm::solve::Mode;
use nalgebra::{Matrix3, Rotation3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

const SIGMA: f64 = 1e-3;
const L: f64 = 0.05;

fn problem(n: usize, envelope: Envelope, mode: PlacementMode) -> PlacementProblem {
    PlacementProblem::new(SensorSpec::Count(n), envelope)
        .with_mode(mode)
        .with_noise_std(SIGMA)
}

fn unit(rng: &mut ChaCha8Rng) -> Vector3<f64> {
    loop {
        let v = Vector3::from_fn(|_, _| rng.random_range(-1.0..1.0));
        let n: f64 = v.norm();
        if n > 1e-3 && n <= 1.0 {
            return v / n;
        }
    }
}

/// A point uniform in the envelope's shape (envelope frame).
fn random_position(shape: &Shape, rng: &mut ChaCha8Rng) -> Vector3<f64> {
    match shape {
        Shape::Box { half_extents } => {
            Vector3::from_fn(|k, _| half_extents[k] * rng.random_range(-1.0..1.0))
        }
        Shape::Ball { radius } => loop {
            let v = Vector3::from_fn(|_, _| rng.random_range(-1.0..1.0));
            if v.norm() <= 1.0 {
                return v * *radius;
            }
        },
        Shape::Board { half_x, half_y } => Vector3::new(
            half_x * rng.random_range(-1.0..1.0),
            half_y * rng.random_range(-1.0..1.0),
            0.0,
        ),
        _ => unreachable!("continuous envelopes only"),
    }
}

/// The best ratio of `count` random identifiable layouts (positions uniform in the envelope,
/// axes uniform on the sphere), and how many draws were identifiable; `None` when none of
/// `10 count` draws was.
fn best_random(p: &PlacementProblem, n: usize, count: usize, seed: u64) -> (Option<f64>, usize) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (mut best, mut feasible) = (f64::INFINITY, 0);
    for _ in 0..10 * count {
        let sensors: Vec<Accelerometer> = (0..n)
            .map(|_| {
                let q = random_position(p.envelope.shape(), &mut rng);
                Accelerometer::new(
                    p.envelope.to_body(&q),
                    p.envelope.rotation() * unit(&mut rng),
                )
                .unwrap()
            })
            .collect();
        if let Ok(e) = p.evaluate(&sensors) {
            best = best.min(e.ratio);
            feasible += 1;
            if feasible == count {
                break;
            }
        }
    }
    (best.is_finite().then_some(best), feasible)
}

/// The presets fitted to an envelope (a cube of half-side `h` or a ball of radius `h`):
/// configurations 1 and 2 with inner arm `h`, the tetrahedron on the cube's corners or the
/// ball's surface.
fn fitted_presets(shape: &Shape) -> Vec<Layout> {
    let (arm, tetra) = match shape {
        Shape::Box { half_extents } => (half_extents.min(), half_extents.min() * 3f64.sqrt()),
        Shape::Ball { radius } => (*radius, *radius),
        _ => return Vec::new(),
    };
    vec![
        Preset::Config1.layout(arm).unwrap(),
        Preset::Config2.layout(arm).unwrap(),
        Preset::Tetrahedron.layout(tetra).unwrap(),
    ]
}

#[test]
fn a_ball_of_six_reaches_the_bound_in_both_modes_and_beats_the_paper() {
    for mode in [PlacementMode::GyroFree, PlacementMode::GyroAided] {
        for presets in [true, false] {
            let p = problem(6, Envelope::ball(L).unwrap(), mode)
                .with_starts(4)
                .with_preset_starts(presets);
            let r = p.run().unwrap();
            let e = &r.evaluation;
            // the bound of the issue: 9σ²/(N R²) = 3σ²/(2l²) for six sensors in a ball of radius l
            let bound = 9.0 * SIGMA * SIGMA / (6.0 * L * L);
            assert!((e.trace_bound / bound - 1.0).abs() < 1e-12);
            assert!(
                (e.bound / bound - 1.0).abs() < 1e-12,
                "criterion A: bound = trace bound"
            );
            assert!(
                e.ratio <= 1.0 + 1e-6 && e.ratio >= 1.0 - 1e-9,
                "{mode:?} presets {presets}: ratio {}",
                e.ratio
            );
            assert!((e.criterion / bound - e.ratio).abs() < 1e-12);
            // from Design::new + budget::wdot_covariance on the result
            let d = Design::new(
                &r.layout,
                &AccelNoise::Default(SIGMA),
                mode.estimator_mode(),
                &DesignOptions::default(),
            )
            .unwrap();
            assert!((budget::wdot_covariance(&d).trace() / e.criterion - 1.0).abs() < 1e-12);
            assert!(r.budget.attains_crb);
            for (name, paper) in [
                ("config1", config1(L).unwrap()),
                ("config2", config2(L).unwrap()),
            ] {
                match p.evaluate(&paper) {
                    Ok(q) => assert!(e.criterion <= q.criterion * (1.0 + 1e-12), "{name}"),
                    // configuration 2 is not gyro-free
                    Err(PlacementError::Solve(_)) => {
                        assert!(name == "config2" && mode == PlacementMode::GyroFree)
                    }
                    Err(other) => panic!("{other}"),
                }
            }
            for s in r.layout.sensors() {
                assert!(s.position().norm() <= L * (1.0 + 1e-12));
            }
        }
    }
}

/// The cheap CI version of the sweep: N = 6 and 12 in a cube, a ball and a board, both
/// modes (a single board is never gyro-free), against 100 random identifiable layouts and
/// the presets.
#[test]
fn never_worse_than_random_layouts_or_the_presets() {
    let envelopes = [
        Envelope::cube(L).unwrap(),
        Envelope::ball(L).unwrap(),
        Envelope::board(L, L).unwrap(),
    ];
    for env in envelopes {
        for mode in [PlacementMode::GyroFree, PlacementMode::GyroAided] {
            if matches!(env.shape(), Shape::Board { .. }) && mode == PlacementMode::GyroFree {
                continue;
            }
            for n in [6, 12] {
                let p = problem(n, env.clone(), mode).with_starts(4);
                let r = p.run().unwrap();
                let ratio = r.evaluation.ratio;
                assert!(ratio >= 1.0 - 1e-9, "never below the bound");
                let (random, feasible) = best_random(&p, n, 100, 7);
                if let Some(best) = random {
                    assert_eq!(feasible, 100);
                    assert!(
                        ratio <= best,
                        "{env:?} {mode:?} N={n}: {ratio} vs random {best}"
                    );
                } else {
                    // generic layouts of fewer than 12 sensors are never gyro-free
                    assert!(n < 12 && mode == PlacementMode::GyroFree);
                }
                for preset in fitted_presets(env.shape()).iter().filter(|l| l.len() == n) {
                    if let Ok(q) = p.evaluate(preset) {
                        assert!(ratio <= q.ratio * (1.0 + 1e-12), "{env:?} {mode:?} N={n}");
                    }
                }
                for s in r.layout.sensors() {
                    assert!(p.envelope.contains(s.position(), 1e-9));
                }
            }
        }
    }
}

/// Fisher information of ω̇ = CRB⁻¹: its trace is at most `Σ |l_i × u_i|²/σ_i²` (the
/// nuisance only lowers it) `≤ Σ |l_i|²/σ_i²`, hence `tr Cov ≥ 9 / Σ |l_i|²/σ_i²`; and the ω̇
/// covariance does not depend on the reference point, so distances may be measured from any
/// point (the envelope's centre).
#[test]
fn the_information_bound_holds_for_random_layouts() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for trial in 0..200 {
        let n = 6 + trial % 15;
        let sensors: Vec<Accelerometer> = (0..n)
            .map(|_| {
                let p = unit(&mut rng) * rng.random_range(0.02..0.3);
                Accelerometer::new(p, unit(&mut rng))
                    .unwrap()
                    .with_noise_std(10f64.powf(rng.random_range(-4.0..-2.0)))
                    .unwrap()
            })
            .collect();
        for mode in [Mode::GyroFree, Mode::GyroAided] {
            let Ok(d) = Design::new(
                &sensors,
                &AccelNoise::Default(SIGMA),
                mode,
                &DesignOptions::default(),
            ) else {
                continue;
            };
            let fisher = budget::cramer_rao_bound(&d).unwrap().try_inverse().unwrap();
            let w = |s: &Accelerometer| 1.0 / s.noise_std().unwrap().powi(2);
            let moment: f64 = sensors
                .iter()
                .map(|s| s.moment_arm().norm_squared() * w(s))
                .sum();
            let arms: f64 = sensors
                .iter()
                .map(|s| s.position().norm_squared() * w(s))
                .sum();
            assert!(fisher.trace() <= moment * (1.0 + 1e-9), "{mode}");
            assert!(moment <= arms * (1.0 + 1e-12));
            let cov = budget::wdot_covariance(&d);
            assert!(cov.trace() >= 9.0 / arms * (1.0 - 1e-9));
            // the same layout about another reference point
            let shift = unit(&mut rng) * 0.2;
            let moved: Vec<Accelerometer> = sensors.iter().map(|s| s.translated(&shift)).collect();
            let dm = Design::new(
                &moved,
                &AccelNoise::Default(SIGMA),
                mode,
                &DesignOptions::default(),
            )
            .unwrap();
            let cm = budget::wdot_covariance(&dm);
            assert!(
                (cm - cov).norm() <= 1e-7 * cov.norm(),
                "{mode}: {cm} vs {cov}"
            );
        }
    }
}

/// Sensors at the corners `l s` (`s ∈ {±1}³`) with axes perpendicular to their diagonal
/// satisfy `(TᵀT)_xy − (TᵀC)_{z,yy} + (TᵀC)_{z,xx} = −(3/2) l² Σ_i s_x s_y` (and its cyclic
/// versions). The bound needs every sensor at a corner with such an axis, `TᵀT` isotropic
/// and `T ⊥ C`, so it needs `Σ s_x s_y = Σ s_y s_z = Σ s_z s_x = 0`: as many sensors on each
/// of the cube's four diagonals, N a multiple of 4 (`docs/designer.md`). Six sensors cannot
/// reach it gyro-free; gyro-aided (no `T ⊥ C`) they can, and the designer finds both.
#[test]
fn six_gyro_free_sensors_cannot_reach_the_bound_in_a_cube() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for _ in 0..50 {
        let sensors: Vec<Accelerometer> = (0..7)
            .map(|_| {
                let s = Vector3::from_fn(|_, _| if rng.random_bool(0.5) { 1.0 } else { -1.0 });
                let v = unit(&mut rng);
                let u = v - s * (s.dot(&v) / 3.0);
                Accelerometer::new(s * L, u).unwrap()
            })
            .collect();
        let reg = Regressor::of(&sensors[..]);
        let (t, c) = (&reg.tangential, &reg.centripetal);
        let dot = |a: usize, ma: &nalgebra::DMatrix<f64>, b: usize, mb: &nalgebra::DMatrix<f64>| {
            ma.column(a).dot(&mb.column(b))
        };
        for (x, y, z) in [(0, 1, 2), (1, 2, 0), (2, 0, 1)] {
            let lhs = dot(x, t, y, t) - dot(z, t, y, c) + dot(z, t, x, c);
            let pairs: f64 = sensors
                .iter()
                .map(|s| s.position()[x] * s.position()[y] / (L * L))
                .sum();
            assert!(
                (lhs + 1.5 * L * L * pairs).abs() < 1e-15,
                "{lhs} vs {pairs}"
            );
        }
    }
    let free = problem(6, Envelope::cube(L).unwrap(), PlacementMode::GyroFree)
        .run()
        .unwrap();
    assert!(free.evaluation.ratio > 1.25, "{}", free.evaluation.ratio);
    let aided = problem(6, Envelope::cube(L).unwrap(), PlacementMode::GyroAided)
        .run()
        .unwrap();
    assert!(
        aided.evaluation.ratio < 1.0 + 1e-6,
        "{}",
        aided.evaluation.ratio
    );
}

/// The 24 sensors of one orbit of the cube's rotation group (a corner, an axis perpendicular
/// to its diagonal) reach the bound in a cube in both modes: by symmetry `TᵀT` is isotropic
/// and `T ⊥ F`, `T ⊥ C`.
#[test]
fn an_orbit_of_the_cube_group_reaches_the_bound() {
    let mut rotations = Vec::new();
    for perm in [
        [0, 1, 2],
        [1, 2, 0],
        [2, 0, 1],
        [0, 2, 1],
        [2, 1, 0],
        [1, 0, 2],
    ] {
        for signs in 0..8 {
            let mut m = Matrix3::<f64>::zeros();
            for (i, &p) in perm.iter().enumerate() {
                m[(i, p)] = if signs >> i & 1 == 1 { -1.0 } else { 1.0 };
            }
            if m.determinant() > 0.0 {
                rotations.push(m);
            }
        }
    }
    assert_eq!(rotations.len(), 24);
    let corner = Vector3::new(L, L, L);
    let axis = Vector3::new(1.0, -1.0, 0.0).normalize() * 0.6
        + corner.cross(&Vector3::new(1.0, -1.0, 0.0)).normalize() * 0.8;
    let orbit: Vec<Accelerometer> = rotations
        .iter()
        .map(|r| Accelerometer::new(r * corner, r * axis).unwrap())
        .collect();
    for mode in [PlacementMode::GyroFree, PlacementMode::GyroAided] {
        let e = problem(24, Envelope::cube(L).unwrap(), mode)
            .evaluate(&orbit)
            .unwrap();
        assert!((e.ratio - 1.0).abs() < 1e-12, "{mode:?} {}", e.ratio);
    }
}

/// On a list small enough for exhaustive search the exchange algorithm finds the optimum.
#[test]
fn the_exchange_algorithm_finds_the_exhaustive_optimum() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    // configuration 1 plus six random footprints in the cube: 12 candidates, choose 6 (924)
    let mut candidates = config1(L).unwrap().sensors().to_vec();
    for _ in 0..6 {
        let p = Vector3::from_fn(|_, _| L * rng.random_range(-1.0..1.0));
        candidates.push(Accelerometer::new(p, unit(&mut rng)).unwrap());
    }
    let envelope = Envelope::candidates(candidates.clone()).unwrap();
    for mode in [PlacementMode::GyroFree, PlacementMode::GyroAided] {
        for criterion in [Criterion::A, Criterion::D] {
            let p = problem(6, envelope.clone(), mode)
                .with_criterion(criterion)
                .with_starts(6);
            let r = p.run().unwrap();
            let mut best = f64::INFINITY;
            for mask in 0u32..1 << 12 {
                if mask.count_ones() != 6 {
                    continue;
                }
                let pick: Vec<Accelerometer> = (0..12)
                    .filter(|i| mask >> i & 1 == 1)
                    .map(|i| candidates[i].clone())
                    .collect();
                if let Ok(e) = p.evaluate(&pick) {
                    best = best.min(e.criterion);
                }
            }
            assert!(
                (r.evaluation.criterion - best).abs() <= 1e-9 * best.abs(),
                "{mode:?} {criterion:?}: exchange {} exhaustive {best}",
                r.evaluation.criterion
            );
            for s in r.layout.sensors() {
                assert!(
                    candidates
                        .iter()
                        .any(|c| c.position() == s.position() && c.axis() == s.axis())
                );
            }
        }
    }
    // candidate positions with the board's axes: 5 positions x 3 axes = 15 units, choose 6
    let positions: Vec<Accelerometer> = (0..5)
        .map(|_| {
            let p = Vector3::from_fn(|_, _| L * rng.random_range(-1.0..1.0));
            Accelerometer::new(p, Vector3::z()).unwrap()
        })
        .collect();
    let p = problem(
        6,
        Envelope::candidates(positions.clone()).unwrap(),
        PlacementMode::GyroAided,
    )
    .with_axes(Axes::board())
    .with_starts(6);
    let r = p.run().unwrap();
    let units: Vec<Accelerometer> = positions
        .iter()
        .flat_map(|c| {
            [Vector3::x(), Vector3::y(), Vector3::z()]
                .map(|a| Accelerometer::new(*c.position(), a).unwrap())
        })
        .collect();
    let mut best = f64::INFINITY;
    for mask in 0u32..1 << 15 {
        if mask.count_ones() == 6 {
            let pick: Vec<Accelerometer> = (0..15)
                .filter(|i| mask >> i & 1 == 1)
                .map(|i| units[i].clone())
                .collect();
            if let Ok(e) = p.evaluate(&pick) {
                best = best.min(e.criterion);
            }
        }
    }
    assert!((r.evaluation.criterion - best).abs() <= 1e-9 * best);
}

/// With one failure tolerated every single removal leaves the layout identifiable, the price
/// is reported, and the worst case is better than that of the design that ignores failures.
#[test]
fn tolerating_one_failure() {
    for (n, mode, starts) in [
        (7, PlacementMode::GyroAided, 3),
        (13, PlacementMode::GyroFree, 1),
    ] {
        let base = problem(n, Envelope::ball(L).unwrap(), mode).with_starts(starts);
        let robust = base.clone().with_tolerate_failures(1).run().unwrap();
        let f = robust.evaluation.failures.as_ref().unwrap();
        assert_eq!((f.tolerated, f.cases), (1, n));
        assert_eq!(f.worst_removed.len(), 1);
        assert!(
            f.price >= 1.0 && (f.worst_criterion / f.nominal_criterion - f.price).abs() < 1e-12
        );
        assert_eq!(robust.evaluation.criterion, f.worst_criterion);
        for i in 0..n {
            let rest: Vec<Accelerometer> = robust
                .layout
                .sensors()
                .iter()
                .enumerate()
                .filter(|(j, _)| *j != i)
                .map(|(_, s)| s.clone())
                .collect();
            let obs = Design::analyse(
                &rest,
                &AccelNoise::Default(SIGMA),
                mode.estimator_mode(),
                &DesignOptions::default(),
            )
            .unwrap();
            assert!(obs.is_identifiable(), "{mode:?}: without a{}", i + 1);
        }
        // the design that ignores failures: its worst single failure is no better
        let plain = base.run().unwrap();
        let worst_plain = base
            .clone()
            .with_tolerate_failures(1)
            .evaluate(&plain.layout)
            .map_or(f64::INFINITY, |e| e.criterion);
        // (to the suboptimality of the smoothed worst case, 1e-6)
        assert!(f.worst_criterion <= worst_plain * (1.0 + 1e-6), "{mode:?}");
        assert!(robust.evaluation.ratio >= 1.0 - 1e-9);
    }
}

/// Rotating (and moving) the envelope rotates (and moves) the design and leaves the criterion
/// unchanged.
#[test]
fn rotating_the_envelope_rotates_the_design() {
    let rot = Rotation3::from_euler_angles(0.4, -1.2, 2.5);
    let centre = Vector3::new(0.01, -0.02, 0.03);
    let base = Envelope::cuboid(Vector3::new(0.03, 0.05, 0.04)).unwrap();
    for (mode, axes) in [
        (PlacementMode::GyroFree, Axes::Any),
        (PlacementMode::GyroAided, Axes::board()),
    ] {
        for criterion in [Criterion::A, Criterion::E] {
            let a = problem(8, base.clone(), mode)
                .with_axes(axes.clone())
                .with_criterion(criterion)
                .with_starts(3)
                .run()
                .unwrap();
            let turned = base.clone().with_centre(centre).unwrap().rotated(&rot);
            let b = problem(8, turned, mode)
                .with_axes(axes.clone())
                .with_criterion(criterion)
                .with_starts(3)
                .run()
                .unwrap();
            assert!((a.evaluation.criterion / b.evaluation.criterion - 1.0).abs() < 1e-9);
            for (sa, sb) in a.layout.sensors().iter().zip(b.layout.sensors()) {
                assert!((rot * (sa.position() + centre) - sb.position()).norm() < 1e-12);
                assert!((rot * sa.axis().into_inner() - sb.axis().into_inner()).norm() < 1e-9);
            }
        }
    }
}

#[test]
fn fixed_sensors_stay_and_the_added_ones_respect_the_axes() {
    // a board with two fixed triads; add six board-axis sensors, gyro-aided
    let fixed: Vec<Accelerometer> = [Vector3::new(0.02, 0.0, 0.0), Vector3::new(-0.02, 0.01, 0.0)]
        .iter()
        .flat_map(|p| {
            [Vector3::x(), Vector3::y(), Vector3::z()].map(|a| Accelerometer::new(*p, a).unwrap())
        })
        .collect();
    let p = PlacementProblem::new(
        SensorSpec::Add {
            fixed: fixed.clone(),
            count: 6,
        },
        Envelope::board(L, 0.03).unwrap(),
    )
    .with_mode(PlacementMode::GyroAided)
    .with_axes(Axes::board())
    .with_noise_std(SIGMA)
    .with_starts(3);
    let r = p.run().unwrap();
    assert_eq!(r.layout.len(), 12);
    assert_eq!(&r.layout.sensors()[..6], &fixed[..]);
    for s in &r.layout.sensors()[6..] {
        assert!(p.envelope.contains(s.position(), 1e-12));
        let u = s.axis();
        assert!(
            [Vector3::x(), Vector3::y(), Vector3::z()]
                .iter()
                .any(|a| (a - u.as_ref()).norm() < 1e-12)
        );
        assert_eq!(s.noise_std(), None);
    }
    // the bound counts the fixed sensors at their own distance from the board's centre
    let lambda: f64 = fixed
        .iter()
        .map(|s| s.position().norm_squared())
        .sum::<f64>()
        + 6.0 * (L * L + 0.03 * 0.03);
    assert!((r.evaluation.trace_bound / (9.0 * SIGMA * SIGMA / lambda) - 1.0).abs() < 1e-12);
    // triads in two boards, gyro-free
    let p = problem(
        12,
        Envelope::two_boards(L, L, L).unwrap(),
        PlacementMode::GyroFree,
    )
    .with_axes(Axes::Triads)
    .with_starts(3);
    let r = p.run().unwrap();
    for t in r.layout.sensors().chunks(3) {
        assert!(t.iter().all(|s| s.position() == t[0].position()));
        assert!(p.envelope.contains(t[0].position(), 1e-12));
    }
    // a triad sees 2|l|² of the 3|l|² three free sensors could: ratio ≥ 3/2
    assert!(r.evaluation.ratio >= 1.5 * (1.0 - 1e-9));
}

#[test]
fn other_criteria_respect_their_bounds() {
    for (criterion, mode) in [
        (Criterion::D, PlacementMode::GyroFree),
        (Criterion::E, PlacementMode::GyroAided),
        (
            Criterion::Weighted {
                wdot: Vector3::new(1.0, 2.0, 0.5),
                force: 1e-4,
            },
            PlacementMode::GyroAided,
        ),
    ] {
        let p = problem(8, Envelope::ball(L).unwrap(), mode)
            .with_criterion(criterion)
            .with_starts(3);
        let r = p.run().unwrap();
        let e = &r.evaluation;
        assert!(
            e.ratio >= 1.0 - 1e-9 && e.ratio < 1.5,
            "{criterion:?}: {}",
            e.ratio
        );
        let cov = e.wdot_covariance;
        let value = match criterion {
            Criterion::D => cov.determinant().ln(),
            Criterion::E => cov.symmetric_eigenvalues().max(),
            _ => {
                cov[(0, 0)]
                    + 2.0 * cov[(1, 1)]
                    + 0.5 * cov[(2, 2)]
                    + 1e-4 * budget::force_covariance(&r.design).unwrap().trace()
            }
        };
        assert!(
            (value - e.criterion).abs() <= 1e-9 * e.criterion.abs(),
            "{criterion:?}"
        );
        // (no random layout of 8 sensors is gyro-free)
        if let (Some(best), _) = best_random(&p, 8, 100, 13) {
            assert!(e.ratio <= best, "{criterion:?}");
        }
    }
}

#[test]
fn bad_problems_get_field_named_errors() {
    let ball = Envelope::ball(L).unwrap();
    let field = |e: PlacementError| match e {
        PlacementError::Parameter(ParameterError { field, .. }) => field,
        PlacementError::Unsatisfiable { field, .. } => field,
        other => panic!("{other}"),
    };
    let gf = PlacementMode::GyroFree;
    assert_eq!(
        field(problem(5, ball.clone(), gf).validate().unwrap_err()),
        "sensors"
    );
    assert_eq!(
        field(
            problem(7, ball.clone(), gf)
                .with_tolerate_failures(2)
                .validate()
                .unwrap_err()
        ),
        "tolerate_failures"
    );
    assert_eq!(
        field(
            problem(6, ball.clone(), gf)
                .with_noise_std(0.0)
                .validate()
                .unwrap_err()
        ),
        "noise_std"
    );
    assert_eq!(
        field(
            problem(6, ball.clone(), gf)
                .with_starts(0)
                .validate()
                .unwrap_err()
        ),
        "starts"
    );
    let board = Envelope::board(L, L).unwrap();
    let e = problem(12, board, gf).validate().unwrap_err();
    assert_eq!(
        e.to_string(),
        "envelope: every position lies in one plane (a single board): gyro-free, only ω̇ about its normal is observable; use two boards, a box, or the gyro-aided mode"
    );
    let weighted = Criterion::Weighted {
        wdot: Vector3::new(1.0, 1.0, 1.0),
        force: 1.0,
    };
    assert_eq!(
        field(
            problem(6, ball.clone(), gf)
                .with_criterion(weighted)
                .validate()
                .unwrap_err()
        ),
        "force"
    );
    assert_eq!(
        field(
            problem(6, ball.clone(), gf)
                .with_criterion(Criterion::Weighted {
                    wdot: Vector3::zeros(),
                    force: 0.0
                })
                .validate()
                .unwrap_err()
        ),
        "criterion"
    );
    assert_eq!(
        field(
            problem(7, ball.clone(), gf)
                .with_axes(Axes::Triads)
                .validate()
                .unwrap_err()
        ),
        "sensors"
    );
    assert_eq!(
        field(
            problem(6, ball.clone(), gf)
                .with_axes(Axes::Set(vec![Vector3::x(), Vector3::y()]))
                .validate()
                .unwrap_err()
        ),
        "axes"
    );
    assert_eq!(
        field(
            problem(6, ball.clone(), gf)
                .with_axes(Axes::Set(vec![Vector3::zeros()]))
                .validate()
                .unwrap_err()
        ),
        "axes"
    );
    let line: Vec<Accelerometer> = (0..8)
        .map(|i| {
            Accelerometer::new(
                Vector3::new(0.01 * i as f64, 0.0, 0.0),
                Vector3::new((i as f64).cos(), (i as f64).sin(), 0.5 * i as f64),
            )
            .unwrap()
        })
        .collect();
    let e = problem(
        6,
        Envelope::candidates(line.clone()).unwrap(),
        PlacementMode::GyroAided,
    )
    .validate()
    .unwrap_err();
    assert_eq!(field(e), "envelope");
    assert_eq!(
        field(
            problem(
                9,
                Envelope::candidates(line).unwrap(),
                PlacementMode::GyroAided
            )
            .validate()
            .unwrap_err()
        ),
        "envelope"
    );
    let few = config1(L).unwrap().sensors().to_vec();
    assert_eq!(
        field(
            problem(
                7,
                Envelope::candidates(few).unwrap(),
                PlacementMode::GyroAided
            )
            .validate()
            .unwrap_err()
        ),
        "sensors"
    );
    assert_eq!(field(Envelope::ball(0.0).unwrap_err()), "radius");
    assert_eq!(
        field(Envelope::two_boards(L, L, -1.0).unwrap_err()),
        "separation"
    );
    assert!(matches!(
        Envelope::candidates(Vec::new()),
        Err(PlacementError::Layout(_))
    ));
    // a problem that validates but has no identifiable layout: six board-axis sensors,
    // gyro-free, in a cube
    let e = problem(6, Envelope::cube(L).unwrap(), gf)
        .with_axes(Axes::board())
        .with_starts(2)
        .run()
        .unwrap_err();
    assert!(
        matches!(
            e,
            PlacementError::NoFeasibleLayout {
                stop: Stop::Completed,
                ..
            }
        ),
        "{e}"
    );
}

#[test]
fn runs_are_deterministic_and_stop_when_asked() {
    let p = problem(9, Envelope::cube(L).unwrap(), PlacementMode::GyroFree)
        .with_starts(3)
        .with_seed(42);
    let a = p.run().unwrap();
    let b = p.run().unwrap();
    assert_eq!(a.layout, b.layout);
    assert_eq!(a.evaluation, b.evaluation);
    assert_eq!(a.stats.stop, Stop::Completed);
    assert_eq!(
        a.stats.starts_run, 4,
        "one preset (configuration 1) and three random starts"
    );
    // cancelled after the first start: the best so far comes back
    let flag = AtomicBool::new(false);
    let mut seen = Vec::new();
    let mut cb = |pr: &leverarm::placement::Progress| {
        seen.push(pr.starts_done);
        flag.store(true, Ordering::Relaxed);
    };
    let c = p
        .run_with(
            RunOptions::default()
                .with_cancel(&flag)
                .with_progress(&mut cb),
        )
        .unwrap();
    assert_eq!(c.stats.stop, Stop::Cancelled);
    assert_eq!(c.stats.starts_run, 1);
    assert_eq!(seen, vec![1]);
    assert_eq!(
        c.start,
        Start::Preset {
            preset: Preset::Config1,
            extra: 3
        }
    );
    // no time at all: nothing found
    let e = p
        .run_with(RunOptions::default().with_max_time(Duration::ZERO))
        .unwrap_err();
    assert!(
        matches!(
            e,
            PlacementError::NoFeasibleLayout {
                starts: 0,
                stop: Stop::TimeLimit
            }
        ),
        "{e}"
    );
}

#[test]
fn the_envelope_can_be_drawn() {
    let rot = Rotation3::from_euler_angles(0.1, 0.2, 0.3);
    for env in [
        Envelope::cube(L).unwrap(),
        Envelope::two_boards(L, 0.03, 0.02).unwrap(),
        Envelope::ball(L).unwrap(),
    ] {
        let env = env.rotated(&rot);
        let (lo, hi) = env.bounds();
        match env.outline() {
            Outline::Edges(edges) => {
                for [a, b] in edges {
                    assert!(env.contains(&a, 1e-12) && env.contains(&b, 1e-12));
                    for k in 0..3 {
                        assert!(lo[k] <= a[k] + 1e-15 && a[k] <= hi[k] + 1e-15);
                    }
                }
            }
            Outline::Sphere { centre, radius } => {
                assert_eq!((centre, radius), (Vector3::zeros(), L))
            }
            _ => unreachable!("no candidates here"),
        }
    }
}

// ---------------------------------------------------------------------------------------
// The fused mode (docs/designer.md §7)
// ---------------------------------------------------------------------------------------

/// A generic direction for the design rate.
fn rate_along(speed: f64) -> Vector3<f64> {
    Vector3::new(1.0, 2.0, 3.0).normalize() * speed
}

fn gyro() -> GyroTriad {
    GyroTriad::new(0.01).unwrap()
}

fn fused(n: usize, envelope: Envelope, rate: Vector3<f64>, gyro: GyroTriad) -> PlacementProblem {
    problem(n, envelope, PlacementMode::fused(rate, gyro))
}

/// The gyro adds no information about ω̇: the fused bound on ω̇ is never below the gyro-aided
/// one with ω known (`Design::new` + `budget::wdot_covariance`, in the order of positive
/// semi-definite matrices), whatever the gyro's noise and the rate, so the information bound
/// `tr Cov(ω̇) ≥ 9 / Σ |l_i|²/σ_i²` holds in the fused mode too; a gyro of vanishing noise
/// gives the gyro-aided covariance back. The designer reports the same bound as gyro-aided.
#[test]
fn the_fused_bound_holds_the_gyro_adds_nothing_about_wdot() {
    let mut rng = ChaCha8Rng::seed_from_u64(17);
    let mut checked = 0;
    for trial in 0..60 {
        let n = 6 + trial % 10;
        let sensors: Vec<Accelerometer> = (0..n)
            .map(|_| {
                let p = unit(&mut rng) * rng.random_range(0.02..0.3);
                Accelerometer::new(p, unit(&mut rng))
                    .unwrap()
                    .with_noise_std(10f64.powf(rng.random_range(-4.0..-2.0)))
                    .unwrap()
            })
            .collect();
        let noise = AccelNoise::Default(SIGMA);
        let Ok(d) = Design::new(&sensors, &noise, Mode::GyroAided, &DesignOptions::default())
        else {
            continue;
        };
        let aided = budget::wdot_covariance(&d);
        let arms: f64 = sensors
            .iter()
            .map(|s| s.position().norm_squared() / s.noise_std().unwrap().powi(2))
            .sum();
        let rate = unit(&mut rng) * rng.random_range(0.0..50.0);
        for std in [1e-9, 1e-3, 1e-1] {
            let fd =
                FusedDesign::with_gyro(&sensors, &noise, GyroTriad::new(std).unwrap()).unwrap();
            let cov = FusedBudget::new(&fd, &rate).unwrap().wdot_covariance();
            let gap = (cov - aided).symmetric_eigenvalues().min();
            assert!(gap >= -1e-9 * aided.norm(), "{trial} {std}: {gap:e}");
            assert!(cov.trace() >= 9.0 / arms * (1.0 - 1e-9));
            if std == 1e-9 {
                // the gyro's information about ω then exceeds the array's (at most
                // (2 · 50 rad/s · 0.3 m / 10⁻⁴ m/s²)² ≈ 10¹¹ per sensor, 15 sensors) by 10⁵
                assert!((cov - aided).norm() <= 1e-5 * aided.norm(), "{trial}");
            }
        }
        checked += 1;
    }
    assert!(checked >= 50, "{checked}");
    let r = fused(6, Envelope::ball(L).unwrap(), rate_along(20.0), gyro())
        .with_starts(3)
        .run()
        .unwrap();
    let e = &r.evaluation;
    assert!((e.bound / (9.0 * SIGMA * SIGMA / (6.0 * L * L)) - 1.0).abs() < 1e-12);
    assert!(e.ratio >= 1.0 - 1e-9 && e.trace >= e.trace_bound * (1.0 - 1e-9));
}

/// At rest the array carries no information about ω (`∂w/∂ω = 0` at ω = 0), so the fused
/// criterion is the gyro-aided one: on random layouts to rounding, and the designer returns
/// the same layout with the same criterion.
#[test]
fn fused_at_rest_is_the_gyro_aided_design() {
    let env = Envelope::cuboid(Vector3::new(0.05, 0.04, 0.03)).unwrap();
    for (n, criterion) in [(7, Criterion::A), (9, Criterion::D)] {
        let aided = problem(n, env.clone(), PlacementMode::GyroAided)
            .with_criterion(criterion)
            .with_starts(3);
        let rest = fused(n, env.clone(), Vector3::zeros(), gyro())
            .with_criterion(criterion)
            .with_starts(3);
        let mut rng = ChaCha8Rng::seed_from_u64(23);
        for _ in 0..20 {
            let sensors: Vec<Accelerometer> = (0..n)
                .map(|_| {
                    Accelerometer::new(random_position(env.shape(), &mut rng), unit(&mut rng))
                        .unwrap()
                })
                .collect();
            let (a, f) = (
                aided.evaluate(&sensors).unwrap(),
                rest.evaluate(&sensors).unwrap(),
            );
            assert!((a.criterion - f.criterion).abs() <= 1e-9 * a.criterion.abs());
            assert!((a.wdot_covariance - f.wdot_covariance).norm() <= 1e-9 * a.trace);
            // ω from the gyro alone: its covariance
            let q = f.omega_covariance.unwrap();
            assert!((q - Matrix3::identity() * 1e-4).norm() <= 1e-12);
        }
        let (ra, rf) = (aided.run().unwrap(), rest.run().unwrap());
        assert!(
            (ra.evaluation.criterion - rf.evaluation.criterion).abs()
                <= 1e-12 * ra.evaluation.criterion.abs(),
            "{n} {criterion:?}"
        );
        assert_eq!(ra.layout, rf.layout);
        assert!(ra.fused.is_none() && rf.fused.is_some());
    }
}

/// At 20 rad/s with a 0.01 rad/s gyro the gyro's error enters ω̇ through the centripetal
/// terms, which the gyro-aided criterion (ω exact) does not see: in a cube its optimum for
/// six sensors is at the bound with ω exact but 401 times over it fused (with N = 6 the array
/// has no redundancy, sees nothing of ω, and the fused bound is the gyro-aided design's own
/// covariance with the gyro's noise propagated, `FusedBudget::gyro_aided`). The fused
/// optimum is at least as good, here 1.17; its reported figures are those of
/// `FusedDesign::new` + `fused_cramer_rao_bound` on the layout, to 1e-9.
#[test]
fn fused_at_high_rate_beats_the_gyro_aided_optimum() {
    let rate = rate_along(20.0);
    let env = Envelope::cube(L).unwrap();
    let aided = problem(6, env.clone(), PlacementMode::GyroAided)
        .with_starts(4)
        .run()
        .unwrap();
    let p = fused(6, env.clone(), rate, gyro()).with_starts(4);
    let r = p.run().unwrap();
    let aided_fused = p.evaluate(&aided.layout).unwrap();
    assert!(aided.evaluation.ratio < 1.0 + 1e-6);
    assert!(
        r.evaluation.criterion <= aided_fused.criterion * (1.0 + 1e-12),
        "fused {} vs the gyro-aided optimum {}",
        r.evaluation.criterion,
        aided_fused.criterion
    );
    assert!(
        aided_fused.ratio > 100.0 && r.evaluation.ratio < 1.25,
        "{}",
        r.evaluation.ratio
    );
    // the gyro-aided design's covariance at that rate, gyro noise included, is the fused one
    let noise = AccelNoise::Default(SIGMA);
    let fb = FusedBudget::new(
        &FusedDesign::with_gyro(&aided.layout, &noise, gyro()).unwrap(),
        &rate,
    )
    .unwrap();
    let actual = budget::theta_block(fb.gyro_aided.as_ref().unwrap(), 1);
    assert!((actual.trace() / aided_fused.criterion - 1.0).abs() < 1e-9);
    // the figures: from the library's fused design and bound on the result
    let fd = FusedDesign::with_gyro(&r.layout, &noise, gyro()).unwrap();
    let crb = budget::fused_cramer_rao_bound(&fd, &rate, &[[true; 3]]).unwrap();
    let tr = budget::theta_block(&crb, 1).trace();
    assert!((r.evaluation.criterion / tr - 1.0).abs() < 1e-9);
    let fused_budget = r.fused.as_ref().unwrap();
    assert_eq!(fused_budget.omega, rate);
    assert!((fused_budget.wdot_covariance().trace() / tr - 1.0).abs() < 1e-12);
    assert_eq!(r.fused_design.as_ref().unwrap().gyros(), &[gyro()]);
    assert!(r.design.mode() == Mode::GyroAided);
    for s in r.layout.sensors() {
        assert!(env.contains(s.position(), 1e-9));
    }
}

/// `Criterion::WeightedTheta` with the weights of the compensated force at a lever arm r
/// (ω: `(2|ω₀| r)²`, ω̇: `r²`, per axis): at 20 rad/s twelve sensors in a cube can resolve ω
/// far better than the 0.01 rad/s gyro, and the weighted design buys it with some of ω̇'s
/// accuracy; its figures are those of the fused bound, and its ratio is at least 1.
#[test]
fn weighting_omega_trades_wdot_for_the_rate() {
    let speed = 20.0;
    let rate = rate_along(speed);
    let env = Envelope::cube(L).unwrap();
    let plain = fused(12, env.clone(), rate, gyro()).with_starts(3);
    let weights = Criterion::WeightedTheta {
        omega: Vector3::repeat(4.0 * speed * speed),
        wdot: Vector3::repeat(1.0),
        force: 0.0,
    };
    let theta = plain.clone().with_criterion(weights);
    let (a, t) = (plain.run().unwrap(), theta.run().unwrap());
    let omega = |r: &leverarm::placement::PlacementResult| r.evaluation.omega_covariance.unwrap();
    // the value is the weighted sum of the bound's diagonal
    let cov_w = omega(&t);
    let value = 4.0 * speed * speed * cov_w.trace() + t.evaluation.wdot_covariance.trace();
    assert!((value / t.evaluation.criterion - 1.0).abs() < 1e-12);
    let crb = &t.fused.as_ref().unwrap().crb;
    assert!((budget::theta_block(crb, 0) - cov_w).norm() <= 1e-15 * cov_w.norm());
    assert!(t.evaluation.ratio >= 1.0 - 1e-9);
    // the A-optimal layout at the bound for ω̇; the weighted one resolves ω 100 times better
    assert!(a.evaluation.ratio < 1.0 + 1e-6);
    assert!(
        cov_w.trace() * 100.0 < omega(&a).trace(),
        "{} vs {}",
        cov_w.trace(),
        omega(&a).trace()
    );
    assert!(t.evaluation.trace < 2.0 * a.evaluation.trace);
    // and is better on the weighted criterion, by construction
    let a_theta = theta.evaluate(&a.layout).unwrap();
    assert!(t.evaluation.criterion < a_theta.criterion);
    // six sensors leave nothing of the readings for ω once (f, ω̇) are solved: Cov(ω) is the
    // gyro's for every layout, and the ω part of the bound is attained
    let omega_only = Criterion::WeightedTheta {
        omega: Vector3::new(1.0, 2.0, 3.0),
        wdot: Vector3::zeros(),
        force: 0.0,
    };
    let six = fused(6, Envelope::ball(L).unwrap(), rate, gyro()).with_criterion(omega_only);
    let e = six.evaluate(&config1(L).unwrap()).unwrap();
    assert!((e.criterion / 6e-4 - 1.0).abs() < 1e-9 && (e.ratio - 1.0).abs() < 1e-9);
}

/// Failure tolerance in the fused mode: every single removal leaves a fused design whose
/// bound exists, and the reported worst case is one of them.
#[test]
fn fused_tolerating_one_failure() {
    let rate = rate_along(5.0);
    let p = fused(7, Envelope::ball(L).unwrap(), rate, gyro())
        .with_starts(2)
        .with_tolerate_failures(1);
    let r = p.run().unwrap();
    let f = r.evaluation.failures.as_ref().unwrap();
    assert_eq!((f.tolerated, f.cases), (1, 7));
    assert!(f.price >= 1.0 && r.evaluation.ratio >= 1.0 - 1e-9);
    let noise = AccelNoise::Default(SIGMA);
    let mut worst: f64 = 0.0;
    for i in 0..7 {
        let rest: Vec<Accelerometer> = r
            .layout
            .sensors()
            .iter()
            .enumerate()
            .filter(|(j, _)| *j != i)
            .map(|(_, s)| s.clone())
            .collect();
        let fd = FusedDesign::with_gyro(&rest, &noise, gyro()).unwrap();
        let crb = budget::fused_cramer_rao_bound(&fd, &rate, &[[true; 3]]).unwrap();
        worst = worst.max(budget::theta_block(&crb, 1).trace());
    }
    assert!((worst / f.worst_criterion - 1.0).abs() < 1e-9);
}

/// A gyro saturated on every channel at the design rate leaves ω to the array: nine sensors
/// at least (one more per saturated channel than six), and the design's bound is the
/// array's, without the gyro (`FusedBudget` with no channel in range).
#[test]
fn a_saturated_gyro_leaves_the_rate_to_the_array() {
    let rate = rate_along(20.0);
    let clipped = GyroTriad::new(0.01).unwrap().with_range(4.0).unwrap();
    let p = fused(9, Envelope::cube(L).unwrap(), rate, clipped).with_starts(2);
    let r = p.run().unwrap();
    let fb = r.fused.as_ref().unwrap();
    assert_eq!(fb.channels_in_range, vec![[false; 3]]);
    let no_gyro = FusedDesign::gyro_free(&r.layout, &AccelNoise::Default(SIGMA)).unwrap();
    let crb = budget::fused_cramer_rao_bound(&no_gyro, &rate, &[]).unwrap();
    assert!((budget::theta_block(&crb, 1).trace() / r.evaluation.trace - 1.0).abs() < 1e-9);
    assert!(r.evaluation.ratio >= 1.0 - 1e-9);
    let e = fused(8, Envelope::cube(L).unwrap(), rate, clipped)
        .validate()
        .unwrap_err();
    assert!(
        matches!(e, PlacementError::Parameter(ParameterError { field: "sensors", value, .. }) if value == 8.0),
        "{e}"
    );
}

#[test]
fn bad_fused_problems_get_field_named_errors() {
    let ball = Envelope::ball(L).unwrap();
    let param = |p: PlacementProblem| match p.validate().unwrap_err() {
        PlacementError::Parameter(e) => (e.field, e.component),
        other => panic!("{other}"),
    };
    for (rate, component) in [
        (Vector3::new(0.0, 2e4, 0.0), 1),
        (Vector3::new(f64::NAN, 0.0, 0.0), 0),
        (Vector3::new(1.0, 2.0, f64::INFINITY), 2),
    ] {
        assert_eq!(
            param(fused(6, ball.clone(), rate, gyro())),
            ("mode.rate", Some(component))
        );
    }
    let e = fused(6, ball.clone(), Vector3::new(0.0, 2e4, 0.0), gyro())
        .validate()
        .unwrap_err();
    assert_eq!(
        e.to_string(),
        "mode.rate[1] must be finite with magnitude at most 10000, got 20000"
    );
    // the largest rate is admitted
    fused(6, ball.clone(), Vector3::new(1e4, -1e4, 1e4), gyro())
        .validate()
        .unwrap();
    // an ω weight outside the fused mode; a negative one
    let theta = |w: f64| Criterion::WeightedTheta {
        omega: Vector3::new(0.0, w, 0.0),
        wdot: Vector3::repeat(1.0),
        force: 0.0,
    };
    assert_eq!(
        param(problem(6, ball.clone(), PlacementMode::GyroAided).with_criterion(theta(1.0))),
        ("omega", Some(1))
    );
    assert_eq!(
        param(fused(6, ball.clone(), rate_along(1.0), gyro()).with_criterion(theta(-1.0))),
        ("omega", Some(1))
    );
    // with no ω weight it is the weighted criterion in any mode
    problem(6, ball.clone(), PlacementMode::GyroAided)
        .with_criterion(theta(0.0))
        .validate()
        .unwrap();
    // one channel saturated: seven sensors at least, one failure of eight at most
    let one = GyroTriad::new(0.01).unwrap().with_range(15.0).unwrap();
    let rate = Vector3::new(1.0, -2.0, 16.0);
    assert_eq!(param(fused(6, ball.clone(), rate, one)), ("sensors", None));
    fused(7, ball.clone(), rate, one).validate().unwrap();
    assert_eq!(
        param(fused(8, ball.clone(), rate, one).with_tolerate_failures(2)),
        ("tolerate_failures", None)
    );
}
