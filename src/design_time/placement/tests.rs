//! Unit tests of the placement: its fast criterion and gradient against [`Design`] and
//! [`budget::wdot_covariance`], on presets and on its own results.

use super::objective::{Gradient, Kind, Nuisance, Row, Spec, Stage};
use super::truth::reported;
use super::*;
use crate::array::{AccelArray, Accelerometer, config1, config2, tetrahedron};
use crate::design::GyroTriad;
use crate::solve::Mode;
use nalgebra::{Matrix3, Rotation3, Vector3};

#[test]
fn fast_criterion_equals_the_design_on_presets() {
    for (layout, mode) in [
        (config1(0.05).unwrap(), PlacementMode::GyroFree),
        (config1(0.05).unwrap(), PlacementMode::GyroAided),
        (config2(0.05).unwrap(), PlacementMode::GyroAided),
        (tetrahedron(0.05).unwrap(), PlacementMode::GyroFree),
    ] {
        for crit in [Criterion::A, Criterion::D, Criterion::E] {
            let p = PlacementProblem::new(
                SensorSpec::Count(layout.len()),
                Envelope::ball(0.05).unwrap(),
            )
            .with_mode(mode)
            .with_criterion(crit)
            .with_noise_std(1e-3);
            let prep = p.prepare().unwrap();
            let rows: Vec<Row> = layout
                .sensors()
                .iter()
                .map(|s| prep.row_of(s, 1e-3))
                .collect();
            let fast =
                objective::evaluate(&rows, &prep.spec, &objective::Stage::EXACT, None).unwrap();
            let truth = p.evaluate(&layout).unwrap();
            let fast_reported = reported(&crit, fast * prep.scale());
            assert!(
                (fast_reported - truth.criterion).abs() <= 1e-9 * truth.criterion.abs(),
                "{mode:?} {crit:?}: fast {fast_reported} truth {}",
                truth.criterion
            );
        }
    }
}

/// The truth (from `Design::new` + `budget`) of a body-frame layout.
fn truth(p: &PlacementProblem, sensors: &[Accelerometer]) -> f64 {
    p.evaluate(sensors).unwrap().criterion
}

/// On the placement's own results the fast criterion equals the truth to 1e-9, and its
/// gradient (positions and axes, mapped to the body frame) equals central differences of the
/// truth, wherever the criterion is smooth (gyro-aided, and gyro-free with a nuisance of full
/// rank; a rank-deficient gyro-free optimum is only defined on its rank-deficient set).
#[test]
fn fast_criterion_and_gradient_agree_with_the_design_on_results() {
    let rot = Rotation3::from_euler_angles(0.3, 0.5, -0.7);
    let cases = [
        (
            8,
            Envelope::cuboid(Vector3::new(0.03, 0.04, 0.05)).unwrap(),
            PlacementMode::GyroAided,
            Criterion::A,
            true,
        ),
        (
            8,
            Envelope::ball(0.05).unwrap().rotated(&rot),
            PlacementMode::GyroAided,
            Criterion::D,
            true,
        ),
        (
            14,
            Envelope::cube(0.05).unwrap().rotated(&rot),
            PlacementMode::GyroFree,
            Criterion::A,
            false,
        ),
        (
            13,
            Envelope::ball(0.05).unwrap(),
            PlacementMode::GyroFree,
            Criterion::E,
            false,
        ),
        (
            6,
            Envelope::ball(0.05).unwrap(),
            PlacementMode::GyroFree,
            Criterion::A,
            false,
        ),
        (
            7,
            Envelope::two_boards(0.04, 0.05, 0.03).unwrap(),
            PlacementMode::GyroAided,
            Criterion::Weighted {
                wdot: Vector3::new(1.0, 0.5, 2.0),
                force: 1e-3,
            },
            true,
        ),
    ];
    let mut checked = 0;
    // `smooth`: the result must be smooth there (gyro-aided); gyro-free results may be
    // rank-deficient, whose gradients are then not compared
    for (n, env, mode, crit, smooth) in cases {
        let p = PlacementProblem::new(SensorSpec::Count(n), env)
            .with_mode(mode)
            .with_criterion(crit)
            .with_noise_std(1e-3)
            .with_starts(2);
        let r = p.run().unwrap();
        let prep = p.prepare().unwrap();
        let sensors = r.layout.sensors().to_vec();
        let rows: Vec<Row> = sensors.iter().map(|s| prep.row_of(s, 1e-3)).collect();
        let mut g = Gradient::zeros(n);
        let fast = objective::evaluate(&rows, &prep.spec, &Stage::EXACT, Some(&mut g)).unwrap();
        let sv = manifold::nuisance_singular_values(&rows).unwrap();
        let scale = prep.scale();
        assert!(
            (reported(&crit, fast * scale) / r.evaluation.criterion - 1.0).abs() < 1e-9,
            "{n} {mode:?} {crit:?}"
        );
        // a rank-deficient gyro-free optimum is only smooth along its rank-deficient set
        let degenerate = mode == PlacementMode::GyroFree && sv[sv.len() - 1] < 1e-9 * sv[0];
        assert!(!(smooth && degenerate), "{n} {mode:?}: nuisance {sv:?}");
        if degenerate {
            continue;
        }
        checked += 1;
        let env = &p.envelope;
        let rmat = env.rotation();
        let radius = prep.radius;
        // the reported value's derivative: chain through `reported` (D: 3 ln v)
        let dreport = match crit {
            Criterion::D => 3.0 / fast,
            _ => scale,
        };
        let h = 1e-6 * radius;
        let mut worst: f64 = 0.0;
        let mut largest: f64 = 0.0;
        for i in 0..n {
            let dl = rmat * g.p[i] / radius * dreport;
            let u = rows[i].u;
            let du = rmat * ((Matrix3::identity() - u * u.transpose()) * g.u[i]) * dreport;
            for k in 0..3 {
                let mut e = Vector3::zeros();
                e[k] = 1.0;
                // central differences with one Richardson step: error O(h⁴), so that layouts
                // close to a rank-deficient one (a short scale of variation) pass too
                let along = |f: &dyn Fn(f64) -> Vec<Accelerometer>, h: f64| {
                    let d = |h: f64| (truth(&p, &f(h)) - truth(&p, &f(-h))) / (2.0 * h);
                    (4.0 * d(h / 2.0) - d(h)) / 3.0
                };
                let moved = |t: f64| {
                    let mut s = sensors.clone();
                    s[i] = Accelerometer::new(
                        sensors[i].position() + e * t,
                        sensors[i].axis().into_inner(),
                    )
                    .unwrap();
                    s
                };
                let fd = along(&moved, h);
                worst = worst.max((fd - dl[k]).abs());
                largest = largest.max(dl[k].abs());
                let turned = |t: f64| {
                    let mut s = sensors.clone();
                    s[i] = Accelerometer::new(
                        *sensors[i].position(),
                        sensors[i].axis().into_inner() + e * t,
                    )
                    .unwrap();
                    s
                };
                let fd = along(&turned, 1e-6);
                worst = worst.max((fd - du[k]).abs() * radius);
                largest = largest.max(du[k].abs() * radius);
            }
        }
        let value = r.evaluation.criterion.abs();
        assert!(
            worst <= 1e-5 * largest.max(value / radius * radius),
            "{n} {mode:?} {crit:?}: gradient off by {worst:e} (largest {largest:e}); nuisance {sv:?}"
        );
    }
    assert!(checked >= 3, "gradients checked on {checked} results");
}

/// The regularised gyro-free criterion by the SVD of the nuisance and by the 9 × 9 normal
/// form agree, value and gradient.
#[test]
fn regularised_forms_agree() {
    let mut rng = rng::SplitMix64::new(9);
    for n in [6usize, 9, 13] {
        let rows: Vec<Row> = (0..n)
            .map(|_| Row {
                u: rng.unit_vector(),
                p: rng.in_unit_ball(),
                w: rng.range(0.2, 1.0),
            })
            .collect();
        let spec = Spec {
            mode: Mode::GyroFree,
            kind: Kind::A,
            wdot_weight: Matrix3::zeros(),
            force_weight: 0.0,
            omega_weight: Matrix3::zeros(),
            fused: None,
            cases: vec![(0..n).collect()],
        };
        for tau in [0.5, 30.0, 1e4] {
            let stage = Stage {
                nuisance: Nuisance::Regularized(tau),
                e_power: f64::INFINITY,
                robust_power: f64::INFINITY,
            };
            let mut g1 = Gradient::zeros(n);
            let mut g2 = Gradient::zeros(n);
            let a =
                objective::case_value(&rows, &spec.cases[0], &spec, &stage, Some((&mut g1, 1.0)))
                    .unwrap()
                    .0;
            let b = objective::gyro_free_svd(
                &rows,
                &spec.cases[0],
                &spec,
                &stage,
                Some((&mut g2, 1.0)),
            )
            .unwrap()
            .0;
            // the normal form loses what the cancellation in S = TᵀT − (NᵀT)ᵀB costs,
            // about ε tr(TᵀT) relative to S's smallest eigenvalue (≈ ε n a)
            let tol = 1e-9 + 4.0 * f64::EPSILON * a * n as f64;
            assert!((a / b - 1.0).abs() < tol, "n {n} tau {tau}: {a} vs {b}");
            for i in 0..n {
                let gt = 1e-7 + 1e3 * tol;
                assert!((g1.u[i] - g2.u[i]).norm() <= gt * (1.0 + g2.u[i].norm()));
                assert!((g1.p[i] - g2.p[i]).norm() <= gt * (1.0 + g2.p[i].norm()));
            }
        }
    }
}

/// A fused problem: N sensors in `envelope`, fused at `rate` with a gyro of std 0.01 rad/s
/// (and `range`), accelerometers of 1e-3 m/s².
fn fused_problem(
    n: usize,
    envelope: Envelope,
    rate: Vector3<f64>,
    range: Option<f64>,
    criterion: Criterion,
) -> PlacementProblem {
    let mut gyro = GyroTriad::new(0.01).unwrap();
    if let Some(r) = range {
        gyro = gyro.with_range(r).unwrap();
    }
    PlacementProblem::new(SensorSpec::Count(n), envelope)
        .with_mode(PlacementMode::fused(rate, gyro))
        .with_criterion(criterion)
        .with_noise_std(1e-3)
        .with_starts(2)
}

/// Fused mode: the placement's fast criterion equals the truth (`FusedDesign::new` +
/// `budget::fused_cramer_rao_bound`) to 1e-9 relative, and its gradient (positions and axes,
/// body frame) equals central differences of the truth, on random layouts and on the
/// placement's own results, in a rotated envelope, for A, D, E and the weighted criteria with
/// an ω weight, with and without a saturated gyro channel.
#[test]
fn fused_criterion_and_gradient_agree_with_the_fused_bound() {
    let rot = Rotation3::from_euler_angles(0.3, 0.5, -0.7);
    let env = Envelope::cuboid(Vector3::new(0.03, 0.04, 0.05))
        .unwrap()
        .rotated(&rot);
    let theta = Criterion::WeightedTheta {
        omega: Vector3::new(2.0, 1.0, 0.5),
        wdot: Vector3::new(1e-3, 2e-3, 1e-3),
        force: 1e-4,
    };
    let cases = [
        (7, Vector3::new(4.0, -12.0, 15.0), None, Criterion::A, true),
        (8, Vector3::new(0.5, 0.3, -0.2), None, Criterion::D, false),
        (9, Vector3::new(4.0, -12.0, 15.0), None, Criterion::E, false),
        (8, Vector3::new(4.0, -12.0, 15.0), Some(13.0), theta, true),
        // the z channel saturates: ω_z from the array alone
        (
            9,
            Vector3::new(3.0, -2.0, 25.0),
            Some(20.0),
            Criterion::A,
            false,
        ),
    ];
    let mut rng = rng::SplitMix64::new(21);
    for (n, rate, range, crit, run) in cases {
        let p = fused_problem(n, env.clone(), rate, range, crit);
        let prep = p.prepare().unwrap();
        let mut layouts: Vec<Vec<Accelerometer>> = (0..2)
            .map(|_| {
                (0..n)
                    .map(|_| {
                        let q = Vector3::new(0.03, 0.04, 0.05).component_mul(&(rng.in_unit_ball()));
                        Accelerometer::new(env.to_body(&q), rng.unit_vector()).unwrap()
                    })
                    .collect()
            })
            .collect();
        if run {
            let r = p.run().unwrap();
            assert!(r.fused.is_some() && r.fused_design.is_some());
            layouts.push(r.layout.sensors().to_vec());
        }
        for sensors in layouts {
            let rows: Vec<Row> = sensors.iter().map(|s| prep.row_of(s, 1e-3)).collect();
            let mut g = Gradient::zeros(n);
            let fast = objective::evaluate(&rows, &prep.spec, &Stage::EXACT, Some(&mut g)).unwrap();
            let scale = prep.scale();
            let truth_value = truth(&p, &sensors);
            assert!(
                (reported(&crit, fast * scale) / truth_value - 1.0).abs() < 1e-9,
                "{n} {crit:?}: fast {} truth {truth_value}",
                reported(&crit, fast * scale)
            );
            let rmat = p.envelope.rotation();
            let radius = prep.radius;
            let dreport = match crit {
                Criterion::D => 3.0 / fast,
                _ => scale,
            };
            let along = |f: &dyn Fn(f64) -> Vec<Accelerometer>, h: f64| {
                let d = |h: f64| (truth(&p, &f(h)) - truth(&p, &f(-h))) / (2.0 * h);
                (4.0 * d(h / 2.0) - d(h)) / 3.0
            };
            let (mut worst, mut largest): (f64, f64) = (0.0, 0.0);
            for i in 0..n {
                let dl = rmat * g.p[i] / radius * dreport;
                let u = rows[i].u;
                let du = rmat * ((Matrix3::identity() - u * u.transpose()) * g.u[i]) * dreport;
                for k in 0..3 {
                    let e = Vector3::from_fn(|j, _| if j == k { 1.0 } else { 0.0 });
                    let moved = |t: f64| {
                        let mut s = sensors.clone();
                        s[i] = Accelerometer::new(
                            sensors[i].position() + e * t,
                            sensors[i].axis().into_inner(),
                        )
                        .unwrap();
                        s
                    };
                    let fd = along(&moved, 1e-6 * radius);
                    worst = worst.max((fd - dl[k]).abs());
                    largest = largest.max(dl[k].abs());
                    let turned = |t: f64| {
                        let mut s = sensors.clone();
                        s[i] = Accelerometer::new(
                            *sensors[i].position(),
                            sensors[i].axis().into_inner() + e * t,
                        )
                        .unwrap();
                        s
                    };
                    let fd = along(&turned, 1e-6);
                    worst = worst.max((fd - du[k]).abs() * radius);
                    largest = largest.max(du[k].abs() * radius);
                }
            }
            assert!(
                worst <= 1e-5 * largest.max(truth_value.abs() / radius * radius),
                "{n} {crit:?}: gradient off by {worst:e} (largest {largest:e})"
            );
        }
    }
}
