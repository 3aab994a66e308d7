//! Fused estimation at its limits: gyro saturation (a spin-up past the range, every channel
//! clipped) and samples where ω is not observable (the fallback).

mod common;

use common::fused::*;
use leverarm::array::{Accelerometer, Layout, tetrahedron};
use leverarm::budget::FusedBudget;
use leverarm::model::readings;
use leverarm::prelude::*;
use leverarm::solve::{FusedInput, SignSource};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

// ---------------------------------------------------------------------------------------
// Gyro saturation.
// ---------------------------------------------------------------------------------------

/// A gyro that clips at `range`: the reading of each channel is limited to `±range`.
fn clip(y: V3, range: f64) -> V3 {
    y.map(|c| c.clamp(-range, range))
}

/// A spin-up from rest to 3000 °/s in 2 s about a tilted axis, sampled at
/// 1 kHz, with a gyro of range 2000 °/s whose z channel clips from 1.4 s on (the x and y
/// channels stay in range). While it clips the clipped channel is dropped, the array
/// carries ω about z, and the errors of ω and ω̇ stay within the Cramér–Rao bound of the
/// channels in range: their RMS over the clipping samples, per component in units of the
/// per-sample bound, is below 3 (the requirement; an efficient estimator gives ≈ 1, printed)
/// and no single error exceeds 6 of its standard deviations. The gyro-aided design, fed the
/// clipped reading, is off by up to 17 rad/s.
#[test]
fn spin_up_past_the_gyro_range() {
    let layout = tetrahedron(0.1).unwrap();
    let range = 2000f64.to_radians();
    let d = design(&layout, &[gyro().with_range(range).unwrap()]);
    let aided = d.linear().estimator();
    let axis = V3::new(0.25, -0.15, 0.95).normalize();
    let (top, seconds, fs) = (3000f64.to_radians(), 2.0, 1000.0);
    let alpha = axis * (top / seconds);
    let f = V3::new(0.2, -0.1, 9.8);
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    let est = d.estimator();
    let mut state = est.init();
    let (mut sq_w, mut sq_wd, mut count) = (V3::zeros(), V3::zeros(), 0usize);
    let (mut worst, mut aided_worst): (f64, f64) = (0.0, 0.0);
    for k in 0..=(seconds * fs) as usize {
        let omega = alpha * (k as f64 / fs);
        let a: Vec<f64> = readings(&layout, &f, &omega, &alpha)
            .iter()
            .map(|x| x + SIGMA_A * gauss(&mut rng))
            .collect();
        let y = clip(omega + gauss3(&mut rng) * SIGMA_G, range);
        let e = est.step(
            &mut state,
            FusedInput {
                readings: &a,
                gyro: &[y],
            },
        );
        assert!(e.report.is_ok(), "sample {k}: {:?}", e.report);
        if e.report.saturated_channels == 0 {
            continue;
        }
        assert_eq!(e.report.sign, SignSource::SaturatedGyro);
        let used = d.channels_in_range(&[y]);
        let b = FusedBudget::with_channels(&d, &omega, &used).unwrap();
        let zw = (e.omega - omega).component_div(&b.crb_std.omega);
        let zwd = (e.angular_acceleration - alpha).component_div(&b.crb_std.angular_acceleration);
        sq_w += zw.component_mul(&zw);
        sq_wd += zwd.component_mul(&zwd);
        worst = worst.max(zw.amax()).max(zwd.amax());
        count += 1;
        aided_worst = aided_worst.max((aided.estimate(&a, &y).angular_acceleration - alpha).norm());
        aided_worst = aided_worst.max((y - omega).norm());
    }
    let rms_w = (sq_w / count as f64).map(f64::sqrt);
    let rms_wd = (sq_wd / count as f64).map(f64::sqrt);
    eprintln!(
        "spin-up: {count} clipping samples; RMS error / CRB: ω {rms_w:.3?}, ω̇ {rms_wd:.3?}; \
         worst {worst:.2} σ; gyro-aided on the clipped gyro: worst error {aided_worst:.1}"
    );
    assert!(count > 500, "{count}");
    assert!(rms_w.max() <= 3.0 && rms_wd.max() <= 3.0);
    assert!(worst <= 6.0);
    assert!(aided_worst > 10.0);
}

/// Every channel clipped (a 500 °/s gyro at up to 3000 °/s about (1, 1, 1)): the gyro-free
/// nonlinear mode, the sign from the clipped channels, the errors within the array-only
/// bound as in [`spin_up_past_the_gyro_range`].
#[test]
fn every_channel_clipped_is_the_gyro_free_mode() {
    let layout = tetrahedron(0.1).unwrap();
    let range = 500f64.to_radians();
    let d = design(&layout, &[gyro().with_range(range).unwrap()]);
    let axis = -V3::new(1.0, 1.0, 1.0).normalize();
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let f = V3::new(0.0, 0.0, 9.8);
    let wd = V3::new(2.0, 0.0, -1.0);
    let (mut sq, mut count) = (V3::zeros(), 0usize);
    for k in 0..400 {
        let omega = axis * (20.0 + 0.08 * k as f64); // 20 to 52 rad/s, every channel > 8.7
        let a: Vec<f64> = readings(&layout, &f, &omega, &wd)
            .iter()
            .map(|x| x + SIGMA_A * gauss(&mut rng))
            .collect();
        let y = clip(omega + gauss3(&mut rng) * SIGMA_G, range);
        // no previous estimate: the clipped channels alone say which sign
        let e = d.estimator().estimate(&a, &[y], None);
        assert!(e.report.is_ok(), "{:?}", e.report);
        assert_eq!(e.report.saturated_channels, 3);
        assert_eq!(e.report.sign, SignSource::SaturatedGyro);
        let b = FusedBudget::with_channels(&d, &omega, &[[false; 3]]).unwrap();
        let z = (e.omega - omega).component_div(&b.crb_std.omega);
        sq += z.component_mul(&z);
        count += 1;
    }
    let rms = (sq / count as f64).map(f64::sqrt);
    eprintln!("every channel clipped: RMS error / CRB of ω {rms:.3?}");
    assert!(rms.max() <= 3.0);
}

// ---------------------------------------------------------------------------------------
// Identifiability: when ω is not observable, say so and fall back.
// ---------------------------------------------------------------------------------------

/// The paper's configuration 2 has N = 6 = rank [F T]: the array says nothing about ω. With
/// a gyro channel clipped, ω is not observable in that sample: the output is the gyro-aided
/// solution at the reading as read, flagged.
#[test]
fn unobservable_samples_fall_back_to_the_gyro_aided_solution() {
    let layout = leverarm::array::config2(0.05).unwrap();
    let range = 1.0;
    let d = design(&layout, &[gyro().with_range(range).unwrap()]);
    assert_eq!(d.observability().reduced_rank, 0);
    assert_eq!(d.observability().rate_rank, 0);
    let omega = V3::new(2.0, 0.3, -0.2);
    let wd = V3::new(1.0, 2.0, 3.0);
    let a = readings(&layout, &V3::new(0.0, 0.0, 9.8), &omega, &wd);
    let y = clip(omega, range);
    let e = d.estimator().estimate(&a, &[y], None);
    assert!(!e.report.observable && e.report.fallback && !e.report.is_ok());
    assert_eq!(e.omega, y);
    let g = d.linear().estimator().estimate(&a, &y);
    assert!((e.angular_acceleration - g.angular_acceleration).norm() < 1e-9);
    assert!((e.force - g.force.unwrap()).norm() < 1e-9);
    // in range, the same layout is plainly gyro-aided
    let d = design(&layout, &[gyro()]);
    let e = d.estimator().estimate(&a, &[omega], None);
    assert!(e.report.is_ok());
    assert!((e.angular_acceleration - wd).norm() < 1e-9);
}

/// A saturated channel is used at its limit, however far beyond it the raw reading is: a
/// reading of 1e100 from a gyro of range 0.03 rad/s, near rest where ω is not observable,
/// falls back to the gyro-aided solution at the clipped reading, never at the raw one.
#[test]
fn a_saturated_reading_is_used_at_its_limit_in_the_fallback() {
    let layout = leverarm::array::config2(0.05).unwrap();
    let range = 0.03;
    let d = design(&layout, &[gyro().with_range(range).unwrap()]);
    let omega = V3::new(0.01, -0.02, 0.05);
    let wd = V3::new(0.1, 0.2, 0.3);
    let a = readings(&layout, &V3::new(0.0, 0.0, 9.8), &omega, &wd);
    for raw in [1e100, -1e100, 0.05, 1e300] {
        let y = V3::new(omega.x, omega.y, raw);
        let e = d.estimator().estimate(&a, &[y], None);
        assert!(
            e.report.fallback && !e.report.is_ok(),
            "{raw}: {:?}",
            e.report
        );
        let limit = V3::new(omega.x, omega.y, range.copysign(raw));
        assert_eq!(e.omega, limit, "{raw}");
        let g = d.linear().estimator().estimate(&a, &limit);
        assert!(
            (e.angular_acceleration - g.angular_acceleration).norm() < 1e-9,
            "{raw}"
        );
        assert!((e.force - g.force.unwrap()).norm() < 1e-9, "{raw}");
    }
}

/// Twelve sensors in one plane (z = 0): `[F T]` projects out the centripetal products with
/// z, and the array sees only three of them (reduced rank 3). Without a gyro ω is observable
/// at a generic rate, but not at a low one: at 0.05 rad/s the array cannot tell the rate from
/// zero (flagged not observable), at 20 rad/s it can.
#[test]
fn coplanar_layout_at_low_rate_is_not_observable() {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let sensors: Vec<Accelerometer> = (0..12)
        .map(|_| {
            let p = V3::new(
                rng.random_range(-0.1..0.1),
                rng.random_range(-0.1..0.1),
                0.0,
            );
            Accelerometer::new(p, unit(&mut rng)).unwrap()
        })
        .collect();
    let layout = Layout::new(sensors).unwrap();
    let d = design(&layout, &[]);
    assert_eq!(d.observability().reduced_rank, 3);
    assert!(!d.observability().linear_start);
    let dir = V3::new(0.5, -0.3, 0.8).normalize();
    let f = V3::new(0.0, 0.0, 9.8);
    for (rate, observable) in [(0.05, false), (20.0, true)] {
        let omega = dir * rate;
        let mut flagged = 0;
        for _ in 0..50 {
            let a: Vec<f64> = readings(&layout, &f, &omega, &V3::zeros())
                .iter()
                .map(|x| x + SIGMA_A * gauss(&mut rng))
                .collect();
            let e = d.estimator().estimate(&a, &[], Some(&omega));
            if !e.report.observable {
                flagged += 1;
                assert!(!e.report.fallback, "no gyro to fall back to");
            }
        }
        if observable {
            assert_eq!(flagged, 0, "|ω| = {rate}");
        } else {
            assert_eq!(flagged, 50, "|ω| = {rate}");
        }
    }
}
