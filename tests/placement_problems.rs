//! The placement's problems: failure tolerance, invariance under a rotated envelope, fixed
//! sensors and axis sets, the other criteria and their bounds, field-named errors,
//! determinism, cancellation and time limits, the envelope's outline.

mod common;

use common::placement::*;
use leverarm::array::{AccelArray, Accelerometer, Preset, config1};
use leverarm::budget;
use leverarm::design::{AccelNoise, Design, DesignOptions};
use leverarm::error::ParameterError;
use leverarm::placement::{
    Axes, Criterion, Envelope, Outline, PlacementError, PlacementMode, PlacementProblem,
    RunOptions, SensorSpec, Start, Stop,
};
use nalgebra::{Rotation3, Vector3};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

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
                &AccelNoise::FromLayoutOr(SIGMA),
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
