//! Fused maximum-likelihood estimation of ω, ω̇ and f (`docs/fused.md`) where it must be
//! exact: noise-free readings for random layouts with and without a gyro, the fixed and
//! heap forms bit for bit, f32 against f64, the Process protocol, and agreement with the
//! gyro-aided design as |ω| → 0.

mod common;

use common::fused::*;
use leverarm::array::tetrahedron;
use leverarm::budget::FusedBudget;
use leverarm::model::readings;
use leverarm::prelude::*;
use leverarm::solve::{FixedFusedEstimator, FusedInput, FusedSolver, SignSource};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

// ---------------------------------------------------------------------------------------
// Noise-free readings give θ exactly.
// ---------------------------------------------------------------------------------------

/// Noise-free readings and gyro: ω, ω̇ and f to 1e-10 relative, for random layouts of
/// N = 6 … 40 sensors (N = 6 … 11 see nothing or part of ω; the gyro carries the rest).
#[test]
fn noise_free_with_a_gyro_is_exact() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut worst: f64 = 0.0;
    for n in 6..=40 {
        let layout = random_layout(&mut rng, n, 0.2);
        let d = design(&layout, &[gyro()]);
        for _ in 0..4 {
            let w = unit(&mut rng) * rng.random_range(0.1..30.0);
            let wd = unit(&mut rng) * rng.random_range(0.0..50.0);
            let f = unit(&mut rng) * rng.random_range(0.0..30.0);
            let a = readings(&layout, &f, &w, &wd);
            // a perturbed previous estimate changes nothing: the gyro covers every direction
            let prev = w * 1.1;
            for previous in [None, Some(&prev)] {
                let e = d.estimator().estimate(&a, &[w], previous);
                assert!(e.report.is_ok(), "N = {n}: {:?}", e.report);
                close("ω", &e.omega, &w, 1e-10, 0.0);
                close("ω̇", &e.angular_acceleration, &wd, 1e-10, 1.0);
                close("f", &e.force, &f, 1e-10, 1.0);
                worst = worst
                    .max((e.omega - w).norm() / w.norm())
                    .max((e.angular_acceleration - wd).norm() / (wd.norm() + 1.0));
            }
        }
    }
    eprintln!("noise-free with a gyro: worst relative error {worst:.1e}");
}

/// Noise-free readings without a gyro: ω up to sign, ω̇ and f, to 1e-10 relative, for
/// generic layouts of N = 12 … 40, from a cold start (the array's linear solution), and with
/// the sign of a previous estimate.
#[test]
fn noise_free_gyro_free_is_exact_up_to_sign() {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    for n in 12..=40 {
        let layout = random_layout(&mut rng, n, 0.2);
        let d = design(&layout, &[]);
        assert!(d.observability().linear_start, "N = {n}");
        for _ in 0..4 {
            let w = unit(&mut rng) * rng.random_range(1.0..30.0);
            let wd = unit(&mut rng) * rng.random_range(0.0..50.0);
            let f = unit(&mut rng) * rng.random_range(0.0..30.0);
            let a = readings(&layout, &f, &w, &wd);
            let cold = d.estimator().estimate(&a, &[], None);
            assert!(cold.report.converged && cold.report.observable, "N = {n}");
            assert_eq!(cold.report.sign, SignSource::Unresolved);
            let signed = if cold.omega.dot(&w) < 0.0 {
                -cold.omega
            } else {
                cold.omega
            };
            close("ω (cold, up to sign)", &signed, &w, 1e-10, 0.0);
            close("ω̇", &cold.angular_acceleration, &wd, 1e-10, 1.0);
            close("f", &cold.force, &f, 1e-10, 1.0);
            // the previous estimate (here 20 % and a few degrees off) decides the sign
            let prev = -(w * 1.2 + V3::new(0.1, -0.1, 0.05) * w.norm());
            let warm = d.estimator().estimate(&a, &[], Some(&prev));
            assert_eq!(warm.report.sign, SignSource::Previous);
            close("ω (sign of the previous)", &warm.omega, &-w, 1e-10, 0.0);
        }
    }
}

// ---------------------------------------------------------------------------------------
// Run-time forms: heap and fixed bit for bit, f32 against f64, the Process protocol.
// ---------------------------------------------------------------------------------------

#[test]
fn fixed_form_is_bit_identical_in_f32_and_f64() {
    let layout = tetrahedron(0.1).unwrap();
    let g = gyro().with_range(2000f64.to_radians()).unwrap();
    let d = design(&layout, &[g]);
    let heap = d.estimator();
    let fixed: FixedFusedEstimator<f64, 12, 1> = heap.to_fixed().unwrap();
    let heap32 = heap.cast::<f32>();
    let fixed32: FixedFusedEstimator<f32, 12, 1> = heap32.to_fixed().unwrap();
    assert_eq!(fixed32, fixed.cast::<f32>());
    assert!(heap.to_fixed::<11, 1>().is_err() && heap.to_fixed::<12, 2>().is_err());
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for k in 0..200 {
        let w = unit(&mut rng) * (k as f64 * 0.3);
        let a = readings(&layout, &V3::new(0.0, 0.0, 9.8), &w, &gauss3(&mut rng));
        let a: [f64; 12] = core::array::from_fn(|i| a[i] + SIGMA_A * gauss(&mut rng));
        let y = [w + gauss3(&mut rng) * SIGMA_G];
        assert_eq!(
            FusedSolver::estimate(heap, &a, &y, None),
            fixed.estimate(&a, &y, None)
        );
        let a32 = a.map(|x| x as f32);
        let y32 = [y[0].cast::<f32>()];
        assert_eq!(
            FusedSolver::estimate(&heap32, &a32, &y32, None),
            fixed32.estimate(&a32, &y32, None)
        );
    }
}

/// f32 follows f64 to its rounding: the estimates differ by less than 5 % of the bound's
/// standard deviation, and every f32 sample converges. At 50 rad/s the readings reach
/// |ω|² |l| ≈ 250 m/s², whose f32 rounding (u · 250 ≈ 1.5e-5 m/s²) is 1.5e-3 of σ = 0.01
/// m/s²; summed over 12 sensors and through the conditioning of the solve that gives the
/// few 1e-3 measured (worst 6e-3).
#[test]
fn f32_follows_f64() {
    let layout = tetrahedron(0.1).unwrap();
    let d = design(&layout, &[gyro()]);
    let e32 = d.estimator().cast::<f32>();
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let mut worst: f64 = 0.0;
    for rate in [0.5, 5.0, 20.0, 50.0] {
        let w = unit(&mut rng) * rate;
        let wd = gauss3(&mut rng) * 10.0;
        let f = V3::new(0.3, -0.2, 9.8);
        let crb = FusedBudget::new(&d, &w).unwrap().crb_std;
        let clean = readings(&layout, &f, &w, &wd);
        for _ in 0..200 {
            let a: Vec<f64> = clean
                .iter()
                .map(|x| x + SIGMA_A * gauss(&mut rng))
                .collect();
            let y = w + gauss3(&mut rng) * SIGMA_G;
            let e64 = d.estimator().estimate(&a, &[y], None);
            let a32: Vec<f32> = a.iter().map(|&x| x as f32).collect();
            let e = e32.estimate(&a32, &[y.cast()], None);
            assert!(e.report.is_ok(), "{:?}", e.report);
            let dw = (e.omega.cast::<f64>() - e64.omega)
                .component_div(&crb.omega)
                .amax();
            let dwd = (e.angular_acceleration.cast::<f64>() - e64.angular_acceleration)
                .component_div(&crb.angular_acceleration)
                .amax();
            worst = worst.max(dw).max(dwd);
        }
    }
    eprintln!("f32 − f64: worst {worst:.2e} standard deviations");
    assert!(worst < 0.05, "{worst}");
}

#[test]
fn process_keeps_the_previous_estimate() {
    let layout = tetrahedron(0.1).unwrap();
    let d = design(&layout, &[]);
    let est = d.estimator();
    let mut s = est.init();
    assert!(s.previous().is_none());
    let w = V3::new(3.0, -4.0, 12.0);
    let a = readings(&layout, &V3::zeros(), &w, &V3::zeros());
    let first = est.step(
        &mut s,
        FusedInput {
            readings: &a,
            gyro: &[],
        },
    );
    assert_eq!(first.report.sign, SignSource::Unresolved);
    // continuity: the next sample takes the sign of the first
    let second = est.step(
        &mut s,
        FusedInput {
            readings: &a,
            gyro: &[],
        },
    );
    assert_eq!(second.report.sign, SignSource::Previous);
    assert_eq!(second.omega, first.omega);
    assert_eq!(s.previous(), Some(&first.omega));
}

// ---------------------------------------------------------------------------------------
// |ω| → 0: the array carries no information about ω and fused = gyro-aided.
// ---------------------------------------------------------------------------------------

/// As |ω| → 0 the array's information about ω vanishes as |ω|², so the fused estimate tends
/// to the gyro-aided one (ω from the gyro, (f, ω̇) by the gyro-aided least squares at it).
/// The iteration starts at the gyro reading y and weighs the array by its information at
/// the rates it visits, |y| ≲ |ω| + 3 σ_gyro; with ρ = σ_gyro √λ_max(I_array) there (the
/// array's share, in standard deviations) the fused ω moves from the gyro by about ρ σ_gyro
/// and ω̇, f by less. Checked: every difference below 6 ρ of its standard deviation over 500
/// noisy samples per rate, and the differences shrink with the rate, to a floor of a few
/// per cent of a standard deviation set by the gyro's own noise.
#[test]
fn agrees_with_the_gyro_aided_design_as_the_rate_vanishes() {
    let layout = tetrahedron(0.1).unwrap();
    let d = design(&layout, &[gyro()]);
    let aided = d.linear().estimator();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut first = None;
    for rate in [1.0, 1e-1, 1e-2, 1e-3] {
        let dir = V3::new(0.2, 0.9, -0.4).normalize();
        let omega = dir * rate;
        let b = FusedBudget::new(&d, &omega).unwrap();
        let visited = FusedBudget::new(&d, &(dir * (rate + 3.0 * SIGMA_G))).unwrap();
        let rho = SIGMA_G / visited.array_only_omega_std.unwrap().min();
        let wd = V3::new(1.0, -2.0, 0.5);
        let f = V3::new(0.0, 0.1, 9.8);
        let clean = readings(&layout, &f, &omega, &wd);
        let mut worst: f64 = 0.0;
        for _ in 0..500 {
            let a: Vec<f64> = clean
                .iter()
                .map(|x| x + SIGMA_A * gauss(&mut rng))
                .collect();
            let y = omega + gauss3(&mut rng) * SIGMA_G;
            let e = d.estimator().estimate(&a, &[y], None);
            let g = aided.estimate(&a, &y);
            let std = b.gyro_aided_std.unwrap();
            worst = worst
                .max((e.omega - y).component_div(&std.omega).amax())
                .max(
                    (e.angular_acceleration - g.angular_acceleration)
                        .component_div(&std.angular_acceleration)
                        .amax(),
                )
                .max(
                    (e.force - g.force.unwrap())
                        .component_div(&std.force)
                        .amax(),
                );
        }
        eprintln!("|ω| = {rate:e}: ρ = {rho:.2e}, worst difference {worst:.2e} std");
        assert!(
            worst <= 6.0 * rho,
            "|ω| = {rate}: {worst:e} > 6 ρ = {:e}",
            6.0 * rho
        );
        let first = *first.get_or_insert(worst);
        assert!(worst <= first);
    }
    assert!(
        first.is_some_and(|w: f64| w > 0.1),
        "at 1 rad/s the array matters"
    );
}
