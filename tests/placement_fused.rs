//! The placement in the fused mode (`docs/placement.md` §7) against the fused Cramér–Rao
//! bound: the gyro adds no information about ω̇, at rest it is the gyro-aided design, at a
//! high rate it beats the gyro-aided optimum, weighting ω, failures, a saturated gyro, and
//! field-named errors.

mod common;

use common::placement::*;
use leverarm::array::{Accelerometer, config1};
use leverarm::budget;
use leverarm::budget::FusedBudget;
use leverarm::design::{AccelNoise, Design, DesignOptions, FusedDesign, GyroTriad};
use leverarm::error::ParameterError;
use leverarm::placement::{Criterion, Envelope, PlacementError, PlacementMode, PlacementProblem};
use leverarm::solve::Mode;
use nalgebra::{Matrix3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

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
/// gives the gyro-aided covariance back. The placement reports the same bound as gyro-aided.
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
        let noise = AccelNoise::FromLayoutOr(SIGMA);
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
/// criterion is the gyro-aided one: on random layouts to rounding, and the placement returns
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
    let noise = AccelNoise::FromLayoutOr(SIGMA);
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
    let noise = AccelNoise::FromLayoutOr(SIGMA);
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
    let no_gyro = FusedDesign::gyro_free(&r.layout, &AccelNoise::FromLayoutOr(SIGMA)).unwrap();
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
