//! The design against its frozen reference ([`super::reference`], the code path before the
//! issue-11 performance work): the same identifiability answers, and gains and covariances
//! equal to `1e-12` relative (to the largest entry of each matrix) on generic layouts of 6
//! to 1000 sensors, planar boards (a rank-deficient nuisance), triads, the presets, and
//! equal, spread and widely spread noise.

use super::reference::{self, ReferenceDesign};
use super::*;
use crate::array::{Accelerometer, Layout, config1, config2, tetrahedron};
use crate::model::Regressor;
use crate::solve::Mode;
use nalgebra::{DMatrix, Matrix3, Rotation3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

/// The relative tolerance of the comparison.
const REL: f64 = 1e-12;

fn unit(rng: &mut ChaCha8Rng) -> Vector3<f64> {
    loop {
        let v = Vector3::from_fn(|_, _| rng.sample::<f64, _>(StandardNormal));
        if v.norm() > 1e-3 {
            return v.normalize();
        }
    }
}

/// `n` sensors at random positions (0.02–0.5 m) with random axes.
fn generic(n: usize, rng: &mut ChaCha8Rng) -> Layout {
    let sensors = (0..n)
        .map(|_| {
            let p = unit(rng) * rng.random_range(0.02..0.5);
            Accelerometer::new(p, unit(rng)).unwrap()
        })
        .collect();
    Layout::new(sensors).unwrap()
}

/// `n` sensors on the board plane z = 0 with random axes: `C` has a zero column, so the
/// gyro-free nuisance has rank 8.
fn board(n: usize, rng: &mut ChaCha8Rng) -> Layout {
    let sensors = (0..n)
        .map(|_| {
            let p = Vector3::new(
                rng.random_range(-0.1..0.1),
                rng.random_range(-0.1..0.1),
                0.0,
            );
            Accelerometer::new(p, unit(rng)).unwrap()
        })
        .collect();
    Layout::new(sensors).unwrap()
}

/// `k` triads at random points, each turned by a random rotation.
fn triads(k: usize, rng: &mut ChaCha8Rng) -> Layout {
    let mut sensors = Vec::new();
    for _ in 0..k {
        let p = unit(rng) * rng.random_range(0.05..0.3);
        let r = Rotation3::from_scaled_axis(unit(rng) * rng.random_range(0.0..3.0));
        for e in [Vector3::x(), Vector3::y(), Vector3::z()] {
            sensors.push(Accelerometer::new(p, r * e).unwrap());
        }
    }
    Layout::new(sensors).unwrap()
}

/// Configuration 1 at arm `l`, and with it a second one at arm `l2` when given, both turned by
/// one random rotation: the gyro-free nuisance has rank 3 (one arm) or 6 (two), not 9.
fn config1_turned(l: f64, l2: Option<f64>, rng: &mut ChaCha8Rng) -> Layout {
    let r = Rotation3::from_scaled_axis(unit(rng) * rng.random_range(0.0..3.0));
    let mut layout = config1(l).unwrap();
    if let Some(l2) = l2 {
        layout = layout.concat(&config1(l2).unwrap()).unwrap();
    }
    layout.rotated(&r)
}

/// Noise models for `n` sensors: one σ, a spread of one decade, a spread of nine decades.
fn noises(n: usize, rng: &mut ChaCha8Rng) -> Vec<AccelNoise> {
    let spread = |decades: f64, rng: &mut ChaCha8Rng| {
        (0..n)
            .map(|_| 1e-3 * 10f64.powf(-rng.random_range(0.0..decades)))
            .collect::<Vec<_>>()
    };
    vec![
        AccelNoise::Default(1e-3),
        AccelNoise::PerSensor(spread(1.0, rng)),
        AccelNoise::PerSensor(spread(9.0, rng)),
    ]
}

fn max_abs<'a>(v: impl IntoIterator<Item = &'a f64>) -> f64 {
    v.into_iter().fold(0.0, |m, x| m.max(x.abs()))
}

/// `max |a − b| ≤ REL · max |b|`.
fn assert_close(what: &str, a: &[f64], b: &[f64]) {
    assert_close_to(what, a, b, max_abs(b));
}

/// `max |a − b| ≤ REL · scale`.
fn assert_close_to(what: &str, a: &[f64], b: &[f64], scale: f64) {
    assert_eq!(a.len(), b.len(), "{what}: shapes");
    let diff = a
        .iter()
        .zip(b)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    assert!(
        diff <= REL * scale,
        "{what}: max difference {diff:e} against max entry {scale:e} ({:e} relative)",
        diff / scale
    );
}

fn flat(v: &[Vector3<f64>]) -> Vec<f64> {
    v.iter().flat_map(|c| [c.x, c.y, c.z]).collect()
}

fn cov(m: &Matrix3<f64>) -> &[f64] {
    m.as_slice()
}

fn assert_same_observability(what: &str, got: &Observability, want: &Observability) {
    assert_eq!(got.mode, want.mode, "{what}");
    assert_eq!(got.observable_rank, want.observable_rank, "{what}");
    assert_eq!(got.nuisance_rank, want.nuisance_rank, "{what}");
    assert_eq!(got.design_rank, want.design_rank, "{what}");
    assert_eq!(got.force_rank, want.force_rank, "{what}");
    assert_eq!(got.force_identifiable, want.force_identifiable, "{what}");
    assert_eq!(got.is_identifiable(), want.is_identifiable(), "{what}");
    assert_close(
        &format!("{what}: relative singular values"),
        &got.relative_singular_values,
        &want.relative_singular_values,
    );
    if want.condition_number.is_finite() {
        let rel = (got.condition_number / want.condition_number - 1.0).abs();
        assert!(rel <= REL, "{what}: condition number {rel:e} relative");
    } else {
        assert_eq!(got.condition_number, want.condition_number, "{what}");
    }
    // directions are determined up to sign
    for (g, w) in got
        .observable_directions
        .iter()
        .chain(&got.unobservable_directions)
        .zip(
            want.observable_directions
                .iter()
                .chain(&want.unobservable_directions),
        )
    {
        let d = (g - w).amax().min((g + w).amax());
        assert!(d <= 1e-9, "{what}: direction {g} against {w}");
    }
}

/// Design `layout` both ways in both modes and compare.
fn compare(what: &str, layout: &Layout, noise: &AccelNoise) {
    let stds = noise.stds(layout).unwrap();
    let reg = Regressor::of(layout);
    let tol = DesignOptions::DEFAULT_RANK_TOLERANCE;
    for mode in [Mode::GyroFree, Mode::GyroAided] {
        let what = format!("{what}, {mode}");
        let want: ReferenceDesign = reference::design(&reg, &stds, mode, tol).unwrap();
        let obs = Design::analyse(layout, noise, mode, &DesignOptions::default()).unwrap();
        assert_same_observability(&what, &obs, &want.observability);
        let got = Design::new(layout, noise, mode, &DesignOptions::default());
        let Some(sol) = want.solution else {
            match got {
                Err(SolveError::NotIdentifiable { observability }) => {
                    assert_same_observability(&what, &observability, &want.observability)
                }
                other => panic!("{what}: expected NotIdentifiable, got {other:?}"),
            }
            continue;
        };
        let d = got.unwrap_or_else(|e| panic!("{what}: {e}"));
        assert_same_observability(&what, d.observability(), &want.observability);
        let e = d.estimator();
        let k: DMatrix<f64> = e.wdot_gain();
        assert_close(
            &format!("{what}: wdot gain"),
            k.as_slice(),
            &flat(&sol.wdot_gain),
        );
        match e.force_gain() {
            Some(kf) => assert_close(
                &format!("{what}: force gain"),
                kf.as_slice(),
                &flat(&sol.force_gain),
            ),
            None => assert!(sol.force_gain.is_empty(), "{what}"),
        }
        // −K C is relative to the size of its terms, max Σ_i |K_ri| |C_ij| (it vanishes for
        // symmetric layouts, up to rounding)
        let c = &reg.centripetal;
        let term_scale = |k: &[Vector3<f64>]| {
            let mut m = 0.0f64;
            for r in 0..3 {
                for j in 0..6 {
                    m = m.max(
                        k.iter()
                            .enumerate()
                            .map(|(i, k)| (k[r] * c[(i, j)]).abs())
                            .sum(),
                    );
                }
            }
            m
        };
        assert_close_to(
            &format!("{what}: wdot centripetal gain"),
            e.wdot_centripetal_gain().as_slice(),
            sol.wdot_centripetal.as_slice(),
            term_scale(&sol.wdot_gain),
        );
        assert_close_to(
            &format!("{what}: force centripetal gain"),
            e.force_centripetal_gain().as_slice(),
            sol.force_centripetal.as_slice(),
            term_scale(&sol.force_gain),
        );
        assert_close(
            &format!("{what}: wdot covariance"),
            cov(d.wdot_covariance()),
            cov(&sol.wdot_covariance),
        );
        match (d.force_covariance(), sol.force_covariance.as_ref()) {
            (Some(a), Some(b)) => {
                assert_close(&format!("{what}: force covariance"), cov(a), cov(b))
            }
            (None, None) => {}
            other => panic!("{what}: force covariance {other:?}"),
        }
    }
}

#[test]
fn generic_layouts_design_as_the_reference() {
    let mut rng = ChaCha8Rng::seed_from_u64(0x11_de51_u64);
    for n in [6, 7, 9, 10, 12, 24, 100, 1000] {
        for rep in 0..if n >= 100 { 2 } else { 6 } {
            let layout = generic(n, &mut rng);
            for (k, noise) in noises(n, &mut rng).iter().enumerate() {
                compare(
                    &format!("generic N = {n} #{rep}, noise {k}"),
                    &layout,
                    noise,
                );
            }
        }
    }
}

#[test]
fn boards_triads_and_presets_design_as_the_reference() {
    let mut rng = ChaCha8Rng::seed_from_u64(0xb0a2d);
    for n in [6, 9, 12, 40, 300] {
        let layout = board(n, &mut rng);
        for (k, noise) in noises(n, &mut rng).iter().enumerate() {
            compare(&format!("board N = {n}, noise {k}"), &layout, noise);
        }
    }
    for (l, l2) in [
        (0.05, None),
        (0.3, None),
        (0.05, Some(0.2)),
        (0.1, Some(0.12)),
    ] {
        let layout = config1_turned(l, l2, &mut rng);
        for (k, noise) in noises(layout.len(), &mut rng).iter().enumerate() {
            compare(
                &format!("config1 ({l}, {l2:?}) turned, noise {k}"),
                &layout,
                noise,
            );
        }
    }
    for k in [2, 4, 5, 16] {
        let layout = triads(k, &mut rng);
        for (j, noise) in noises(3 * k, &mut rng).iter().enumerate() {
            compare(&format!("{k} triads, noise {j}"), &layout, noise);
        }
    }
    for (name, layout) in [
        ("config1", config1(0.05).unwrap()),
        ("config2", config2(0.05).unwrap()),
        ("tetrahedron", tetrahedron(0.1).unwrap()),
    ] {
        for (j, noise) in noises(layout.len(), &mut rng).iter().enumerate() {
            compare(&format!("{name}, noise {j}"), &layout, noise);
        }
    }
}
