//! The placement against the information bound: it reaches the bound where a layout can
//! (six sensors in a ball, an orbit of the cube group), beats random layouts and the
//! presets, the bound holds for random layouts, six gyro-free sensors in a cube cannot reach
//! it, and the exchange algorithm finds the exhaustive optimum of a candidate list.
//!
//! The full sweep (N = 6–24 in a box, a ball and a board, both modes, against 100 random
//! layouts each) is `examples/placement_sweep.rs`; here a cheap version keeps CI to seconds.

mod common;

use common::placement::*;
use leverarm::array::{AccelArray, Accelerometer, config1, config2};
use leverarm::budget;
use leverarm::design::{AccelNoise, Design, DesignOptions};
use leverarm::model::Regressor;
use leverarm::placement::{Axes, Criterion, Envelope, PlacementError, PlacementMode, Shape};
use leverarm::solve::Mode;
use nalgebra::{Matrix3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

#[test]
fn a_ball_of_six_reaches_the_bound_in_both_modes_and_beats_the_paper() {
    for mode in [PlacementMode::GyroFree, PlacementMode::GyroAided] {
        for presets in [true, false] {
            let p = problem(6, Envelope::ball(L).unwrap(), mode)
                .with_starts(4)
                .with_preset_starts(presets);
            let r = p.run().unwrap();
            let e = &r.evaluation;
            // the information bound: 9σ²/(N R²) = 3σ²/(2l²) for six sensors in a ball of radius l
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
                &AccelNoise::FromLayoutOr(SIGMA),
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
                &AccelNoise::FromLayoutOr(SIGMA),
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
                &AccelNoise::FromLayoutOr(SIGMA),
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
/// of the cube's four diagonals, N a multiple of 4 (`docs/placement.md`). Six sensors cannot
/// reach it gyro-free; gyro-aided (no `T ⊥ C`) they can, and the placement finds both.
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

/// The best criterion of `p` over every `k` of `candidates` (at most 32), by brute force
/// (infinite when no subset is identifiable).
fn exhaustive_best(
    p: &leverarm::placement::PlacementProblem,
    candidates: &[Accelerometer],
    k: u32,
) -> f64 {
    let n = candidates.len();
    let mut best = f64::INFINITY;
    for mask in 0u32..1 << n {
        if mask.count_ones() != k {
            continue;
        }
        let pick: Vec<Accelerometer> = (0..n)
            .filter(|i| mask >> i & 1 == 1)
            .map(|i| candidates[i].clone())
            .collect();
        if let Ok(e) = p.evaluate(&pick) {
            best = best.min(e.criterion);
        }
    }
    best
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
            let best = exhaustive_best(&p, &candidates, 6);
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

/// When the subsets are few the search enumerates them: choosing 6 of 12 random footprints
/// (924 subsets) with the default settings (12 starts) gives the exhaustive optimum for every
/// candidate list and seed tried, and says it came from the enumeration.
#[test]
fn few_subsets_are_enumerated_and_give_the_exhaustive_optimum() {
    for list in 1..=4u64 {
        let mut rng = ChaCha8Rng::seed_from_u64(list);
        let candidates: Vec<Accelerometer> = (0..12)
            .map(|_| {
                let p = Vector3::from_fn(|_, _| L * rng.random_range(-1.0..1.0));
                Accelerometer::new(p, unit(&mut rng)).unwrap()
            })
            .collect();
        let envelope = Envelope::candidates(candidates.clone()).unwrap();
        for mode in [PlacementMode::GyroFree, PlacementMode::GyroAided] {
            let p = problem(6, envelope.clone(), mode).with_seed(list);
            let best = exhaustive_best(&p, &candidates, 6);
            let Ok(r) = p.run() else {
                assert!(
                    best.is_infinite(),
                    "list {list} {mode:?}: a subset is identifiable"
                );
                continue;
            };
            assert!(
                (r.evaluation.criterion - best).abs() <= 1e-9 * best,
                "list {list} {mode:?}: search {} exhaustive {best} (ratio {})",
                r.evaluation.criterion,
                r.evaluation.criterion / best
            );
            assert_eq!(
                r.start,
                leverarm::placement::Start::Exhaustive,
                "list {list}"
            );
        }
    }
}
