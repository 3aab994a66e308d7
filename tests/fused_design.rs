//! The fused design and its uses: field-named errors, the bound's limiting cases (the
//! gyro-aided one, two triads), and the compensator taking its ω from the fused estimate.

mod common;

use common::fused::*;
use leverarm::array::tetrahedron;
use leverarm::budget::FusedBudget;
use leverarm::design::{AccelNoise, FusedDesign, FusedOptions, GyroTriad};
use leverarm::model::readings;
use leverarm::prelude::*;
use nalgebra::{Matrix3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

// ---------------------------------------------------------------------------------------
// Design: errors, observability, the bound's limiting cases.
// ---------------------------------------------------------------------------------------

#[test]
fn design_errors_name_what_is_wrong() {
    use leverarm::error::SolveError;
    // without a gyro a generic layout of fewer than 12 sensors cannot determine ω
    let mut rng = ChaCha8Rng::seed_from_u64(10);
    let layout = random_layout(&mut rng, 8, 0.1);
    let e = FusedDesign::gyro_free(&layout, &AccelNoise::Uniform(SIGMA_A)).unwrap_err();
    assert!(
        matches!(e, SolveError::RateNotIdentifiable { rate_rank: 2 }),
        "{e}"
    );
    assert!(e.to_string().contains("rank 2 of 3"), "{e}");
    // fewer than 6 sensors: the linear part is not identifiable
    let small = random_layout(&mut rng, 5, 0.1);
    let e = FusedDesign::with_gyro(&small, &AccelNoise::Uniform(SIGMA_A), gyro()).unwrap_err();
    assert!(matches!(e, SolveError::NotIdentifiable { .. }), "{e}");
    // gyro parameters
    assert_eq!(GyroTriad::new(0.0).unwrap_err().field, "gyro noise_std");
    assert_eq!(gyro().with_range(-1.0).unwrap_err().field, "gyro range");
    let e = GyroTriad::with_covariance(Matrix3::new(1.0, 2.0, 0.0, 2.0, 1.0, 0.0, 0.0, 0.0, 1.0))
        .unwrap_err();
    assert_eq!(e.field, "gyro covariance");
    let mut asym = Matrix3::identity();
    asym[(0, 1)] = 0.5;
    assert!(GyroTriad::with_covariance(asym).is_err());
    assert_eq!(
        FusedOptions::default()
            .with_max_iterations(0)
            .unwrap_err()
            .field,
        "max_iterations"
    );
    assert_eq!(
        FusedOptions::default()
            .with_tolerance(0.0)
            .unwrap_err()
            .field,
        "tolerance"
    );
    // the bound: the channel list must fit, and without a gyro ω = 0 is not identifiable
    let t = design(&tetrahedron(0.1).unwrap(), &[]);
    assert!(matches!(
        budget_at(&t, &V3::zeros()),
        Err(SolveError::RateNotIdentifiable { .. })
    ));
    assert!(matches!(
        leverarm::budget::fused_cramer_rao_bound(&t, &V3::x(), &[[true; 3]]),
        Err(SolveError::Shape(_))
    ));
}

fn budget_at(d: &FusedDesign, omega: &V3) -> Result<FusedBudget, leverarm::error::SolveError> {
    FusedBudget::new(d, omega)
}

/// At ω = 0 the centripetal terms have no derivative, so the bound splits: ω from the gyro
/// alone (its covariance Q), and (ω̇, f) exactly the bound of the linear gyro-aided model —
/// which the gyro-aided design attains, so the gain is 1 there. With an array that sees
/// nothing of ω (configuration 2) that holds at every rate for ω.
#[test]
fn the_bound_reduces_to_the_gyro_aided_one() {
    let layout = tetrahedron(0.1).unwrap();
    let q = Matrix3::new(1e-4, 2e-5, 0.0, 2e-5, 2e-4, 0.0, 0.0, 0.0, 5e-5);
    let d = design(&layout, &[GyroTriad::with_covariance(q).unwrap()]);
    let b = budget_at(&d, &V3::zeros()).unwrap();
    let rel = |a: &Matrix3<f64>, b: &Matrix3<f64>| (a - b).norm() / b.norm();
    assert!(rel(&b.omega_covariance(), &q) < 1e-9);
    let linear = d.linear();
    assert!(rel(&b.wdot_covariance(), linear.wdot_covariance()) < 1e-9);
    assert!(rel(&b.force_covariance(), linear.force_covariance().unwrap()) < 1e-9);
    let gain = b.gain.unwrap();
    for g in [gain.omega, gain.angular_acceleration, gain.force] {
        assert!((g - V3::repeat(1.0)).amax() < 1e-6, "{g:?}");
    }
    // at a rate the array helps: the bound is below the gyro-aided covariance
    let b = budget_at(&d, &V3::new(10.0, -5.0, 20.0)).unwrap();
    let gain = b.gain.unwrap();
    assert!(gain.omega.min() > 1.5 && gain.angular_acceleration.min() >= 1.0 - 1e-9);
    // configuration 2: ω is the gyro's whatever the rate
    let c2 = design(
        &leverarm::array::config2(0.05).unwrap(),
        &[GyroTriad::with_covariance(q).unwrap()],
    );
    let b = budget_at(&c2, &V3::new(10.0, -5.0, 20.0)).unwrap();
    assert!(rel(&b.omega_covariance(), &q) < 1e-9);
    assert!(b.array_only_omega_std.is_none());
    assert!((b.gain.unwrap().angular_acceleration - V3::repeat(1.0)).amax() < 1e-6);
}

/// Two triads: their information adds, and the fallback rate is the information-weighted
/// mean of the readings.
#[test]
fn two_triads_add_their_information() {
    let layout = tetrahedron(0.1).unwrap();
    let (g1, g2) = (GyroTriad::new(0.01).unwrap(), GyroTriad::new(0.02).unwrap());
    let d = design(&layout, &[g1, g2]);
    let b = budget_at(&d, &V3::zeros()).unwrap();
    let expect = 1.0 / (1.0 / 0.01f64.powi(2) + 1.0 / 0.02f64.powi(2));
    assert!((b.omega_covariance()[(0, 0)] / expect - 1.0).abs() < 1e-9);
    let omega = V3::new(0.5, 0.2, -0.1);
    let a = readings(&layout, &V3::zeros(), &omega, &V3::zeros());
    let e = d.estimator().estimate(&a, &[omega, omega], None);
    assert!(e.report.is_ok() && e.report.gyro_channels == 6);
    assert!((e.omega - omega).norm() < 1e-12);
    // the compensator's sample has one gyro rate: a two-triad design cannot be its source
    let err = leverarm::tangential::FusedSource::new(d.estimator().clone()).unwrap_err();
    assert_eq!((err.field, err.got), ("solver gyros", 2));
}

// ---------------------------------------------------------------------------------------
// The compensator takes its ω from the fused estimate.
// ---------------------------------------------------------------------------------------

/// RMS error of the compensated specific force (m/s², per component, over `samples`) at a
/// constant rate `rate` about a tilted axis, for the mechanical strategy fed (a) by the
/// gyro-aided array source with the gyro's ω and (b) by the fused source with its own ω.
fn compensated_force_errors(rate: f64, samples: usize) -> (f64, f64) {
    use leverarm::centripetal::MechanicalConfig;
    use leverarm::compensate::{CompensatorSample, LeverArmCompensator};
    use leverarm::stream::Stream;
    use leverarm::tangential::{ArraySolved, FusedSource};
    let layout = tetrahedron(0.1).unwrap();
    let d = design(&layout, &[gyro()]);
    let r = V3::new(0.7, -0.4, 1.1);
    let stream = Stream::new(r, 200.0).unwrap();
    let aided = LeverArmCompensator::new(
        stream,
        MechanicalConfig,
        ArraySolved::new(d.linear().estimator().clone()),
    )
    .unwrap();
    let fused = LeverArmCompensator::new(
        stream,
        MechanicalConfig,
        FusedSource::new(d.estimator().clone()).unwrap(),
    )
    .unwrap();
    let (mut sa, mut sf) = (aided.init(), fused.init());
    let omega = V3::new(0.3, 0.5, -0.8).normalize() * rate;
    let wd = V3::new(2.0, -1.0, 0.5);
    let f = V3::new(0.3, 0.1, 9.8);
    let f_p = leverarm::kinematics::transfer_to_point(&f, &omega, &wd, &r);
    let clean = readings(&layout, &f, &omega, &wd);
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let (mut ea, mut ef) = (0.0, 0.0);
    for _ in 0..samples {
        let a: Vec<f64> = clean
            .iter()
            .map(|x| x + SIGMA_A * gauss(&mut rng))
            .collect();
        let y = omega + gauss3(&mut rng) * SIGMA_G;
        let triad = f_p + gauss3(&mut rng) * 1e-3;
        let oa = aided.step(&mut sa, CompensatorSample::new(y, triad, &a));
        let of = fused.step(&mut sf, CompensatorSample::new(y, triad, &a));
        ea += (oa.force - f).norm_squared();
        ef += (of.force - f).norm_squared();
        assert!(sf.tangential().last().unwrap().report.is_ok());
    }
    let n = 3.0 * samples as f64;
    ((ea / n).sqrt(), (ef / n).sqrt())
}

/// The fused source's ω beats the gyro's in the compensated force at high rates, where the
/// centripetal term's sensitivity to ω, 2 |ω| |r|, amplifies the gyro's noise and the array
/// knows ω better (at 20 rad/s the force error drops by the bound's gain, ≈ 3); at low rates
/// the two agree (the array adds nothing, the gain is ≈ 1).
#[test]
fn fused_rate_beats_the_gyro_in_the_compensated_force() {
    let (aided, fused) = compensated_force_errors(20.0, 2000);
    eprintln!("|ω| = 20 rad/s: RMS force error gyro-aided {aided:.4}, fused {fused:.4} m/s²");
    assert!(fused < aided / 2.0, "{fused} vs {aided}");
    let (aided, fused) = compensated_force_errors(0.2, 2000);
    eprintln!("|ω| = 0.2 rad/s: RMS force error gyro-aided {aided:.5}, fused {fused:.5} m/s²");
    assert!((fused / aided - 1.0).abs() < 0.05, "{fused} vs {aided}");
}

/// Infallible on admissible input: readings anywhere in ±10⁶ m/s², gyro rates in ±10⁴
/// rad/s (the stream's default bounds), with or without a previous estimate, with and without
/// a gyro, in f64 and f32, give finite outputs within the iteration cap.
#[test]
fn arbitrary_admissible_input_gives_finite_output() {
    let layout = tetrahedron(0.1).unwrap();
    let with = design(&layout, &[gyro().with_range(2000f64.to_radians()).unwrap()]);
    let without = design(&layout, &[]);
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    for d in [&with, &without] {
        let e64 = d.estimator();
        let e32 = e64.cast::<f32>();
        let cap = e64.max_iterations();
        for k in 0..2000 {
            let scale = 10f64.powi(rng.random_range(-3..=6));
            let a: Vec<f64> = (0..12).map(|_| rng.random_range(-scale..scale)).collect();
            let y: Vec<V3> = (0..e64.gyros())
                .map(|_| V3::from_fn(|_, _| rng.random_range(-1e4..1e4) * 10f64.powi(-(k % 5))))
                .collect();
            let prev = V3::from_fn(|_, _| rng.random_range(-1e4..1e4));
            for previous in [None, Some(&prev)] {
                let e = e64.estimate(&a, &y, previous);
                assert!(e.report.iterations <= cap);
                for v in [e.omega, e.angular_acceleration, e.force] {
                    assert!(v.iter().all(|x| x.is_finite()), "{e:?}");
                }
                let a32: Vec<f32> = a.iter().map(|&x| x as f32).collect();
                let y32: Vec<Vector3<f32>> = y.iter().map(|v| v.cast()).collect();
                let p32 = prev.cast::<f32>();
                let e = e32.estimate(&a32, &y32, previous.map(|_| &p32));
                for v in [e.omega, e.angular_acceleration, e.force] {
                    assert!(v.iter().all(|x| x.is_finite()), "{e:?}");
                }
            }
        }
    }
}
