//! Fused maximum-likelihood estimation of ω, ω̇ and f (issue 9; `docs/fused.md`): noise-free
//! exactness for random layouts with and without a gyro, the heap and fixed forms bit for
//! bit, f32 against f64, seeded Monte Carlo against the Cramér–Rao bound, agreement with the
//! gyro-aided design as |ω| → 0, gyro saturation (a spin-up past the range, every channel
//! clipped), the fallback when ω is not observable, and the design's errors.
//!
//! **Statistical tolerances.** A Monte Carlo check draws M independent samples of the error
//! e = θ̂ − θ and whitens its second moment about the truth by the Cholesky factor L of the
//! bound, `Z = L⁻¹ S L⁻ᵀ`. For an efficient unbiased estimator `M Z` is Wishart(M, I): a
//! diagonal entry has std √(2/M), an off-diagonal one √(1/M), and each component of the
//! whitened mean `√M L⁻¹ ē` is standard normal. The claim checked is that the estimator's
//! covariance is within 10 % of the bound, entry by entry of Z (`EFFICIENCY`); with M = 20 000
//! (in CI) that tolerance is 7 standard deviations of a diagonal entry and 14 of an
//! off-diagonal one, so a failure is not sampling noise, while a 10 % excess of variance
//! fails. The mean must be within `MEAN_SIGMAS` = 5 standard errors (a false alarm below
//! 6e-7 per component). The `#[ignore]`d heavy run uses M = 10⁶ (diagonal std 0.14 %).
//! Every draw is seeded (ChaCha8), so every run is the same.

use leverarm::array::{Accelerometer, Layout, tetrahedron, triad};
use leverarm::budget::FusedBudget;
use leverarm::model::readings;
use leverarm::prelude::*;
use leverarm::solve::{
    AccelNoise, FixedFusedEstimator, FusedDesign, FusedInput, FusedOptions, FusedSolver, GyroTriad,
    SignSource,
};
use nalgebra::{Matrix3, Rotation3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

type V3 = Vector3<f64>;

/// Accelerometer white noise of the Monte Carlo and saturation tests, m/s².
const SIGMA_A: f64 = 0.01;
/// Gyro white noise per sample and axis, rad/s.
const SIGMA_G: f64 = 0.01;
/// Allowed relative excess (or shortfall) of the covariance over the bound.
const EFFICIENCY: f64 = 0.10;
/// Allowed deviation of the mean, in standard errors.
const MEAN_SIGMAS: f64 = 5.0;

fn gauss(rng: &mut ChaCha8Rng) -> f64 {
    rng.sample(StandardNormal)
}

fn gauss3(rng: &mut ChaCha8Rng) -> V3 {
    V3::new(gauss(rng), gauss(rng), gauss(rng))
}

fn unit(rng: &mut ChaCha8Rng) -> V3 {
    loop {
        let v = gauss3(rng);
        if v.norm() > 1e-3 {
            return v.normalize();
        }
    }
}

/// `n` single-axis sensors at random positions in the cube `[−h, h]³` with random axes.
fn random_layout(rng: &mut ChaCha8Rng, n: usize, h: f64) -> Layout {
    let sensors = (0..n)
        .map(|_| {
            let p = V3::from_fn(|_, _| rng.random_range(-h..h));
            Accelerometer::new(p, unit(rng)).unwrap()
        })
        .collect();
    Layout::new(sensors).unwrap()
}

/// Four triads on four corners of a 10 cm cube (not a regular tetrahedron), each turned by
/// its own seeded random rotation.
fn cube_triads() -> Layout {
    let mut rng = ChaCha8Rng::seed_from_u64(44);
    let h = 0.05;
    let corners = [
        V3::new(h, h, h),
        V3::new(-h, h, h),
        V3::new(h, -h, h),
        V3::new(h, h, -h),
    ];
    let mut sensors = Vec::new();
    for c in corners {
        let r = Rotation3::from_scaled_axis(unit(&mut rng) * rng.random_range(0.0..3.0));
        sensors.extend(triad(c, &r).unwrap().sensors().iter().cloned());
    }
    Layout::new(sensors).unwrap()
}

/// The three layouts of the Monte Carlo: the tetrahedron preset (circumradius 10 cm), four
/// triads in a 10 cm cube, twelve random single-axis sensors in a 10 cm cube.
fn mc_layouts() -> Vec<(&'static str, Layout)> {
    vec![
        ("tetrahedron", tetrahedron(0.1).unwrap()),
        ("4 triads in a 10 cm cube", cube_triads()),
        (
            "12 random single-axis",
            random_layout(&mut ChaCha8Rng::seed_from_u64(12), 12, 0.05),
        ),
    ]
}

fn design(layout: &Layout, gyros: &[GyroTriad]) -> FusedDesign {
    FusedDesign::new(
        layout,
        &AccelNoise::Default(SIGMA_A),
        gyros,
        &FusedOptions::default(),
    )
    .unwrap()
}

fn gyro() -> GyroTriad {
    GyroTriad::new(SIGMA_G).unwrap()
}

/// `|a − b| ≤ tol · (|b| + floor)`.
fn close(what: &str, a: &V3, b: &V3, tol: f64, floor: f64) {
    let err = (a - b).norm();
    assert!(
        err <= tol * (b.norm() + floor),
        "{what}: got {a:?}, expected {b:?} (error {err:e})"
    );
}

// ---------------------------------------------------------------------------------------
// 1. Noise-free readings give θ exactly.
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
// 2. Run-time forms: heap and fixed bit for bit, f32 against f64, the Process protocol.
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
// 3. Monte Carlo against the Cramér–Rao bound.
// ---------------------------------------------------------------------------------------

/// Running moments of the error of one quantity about the truth.
#[derive(Default)]
struct Moments {
    n: usize,
    sum: V3,
    sq: Matrix3<f64>,
}

impl Moments {
    fn push(&mut self, e: &V3) {
        self.n += 1;
        self.sum += e;
        self.sq += e * e.transpose();
    }
}

/// The whitened second moment and the whitened mean (in standard errors) against `bound`.
fn whitened(m: &Moments, bound: &Matrix3<f64>) -> (Matrix3<f64>, V3) {
    let n = m.n as f64;
    let li = bound.cholesky().unwrap().l().try_inverse().unwrap();
    (
        li * (m.sq / n) * li.transpose(),
        li * (m.sum / n) * n.sqrt(),
    )
}

/// One efficiency case: the worst |Z − I| entry and the worst mean, for ω and ω̇.
struct Efficiency {
    z_omega: Matrix3<f64>,
    z_wdot: Matrix3<f64>,
    mean_omega: V3,
    mean_wdot: V3,
    iterations: f64,
}

fn monte_carlo(
    layout: &Layout,
    gyros: &[GyroTriad],
    omega: &V3,
    trials: usize,
    seed: u64,
) -> Efficiency {
    let d = design(layout, gyros);
    let b = FusedBudget::new(&d, omega).unwrap();
    let wd = V3::new(3.0, -2.0, 1.0);
    let f = V3::new(0.4, -0.3, 9.8);
    let clean = readings(layout, &f, omega, &wd);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (mut mw, mut mwd) = (Moments::default(), Moments::default());
    let mut a = clean.clone();
    let mut y = vec![V3::zeros(); gyros.len()];
    let mut iterations = 0u64;
    for _ in 0..trials {
        for (ai, ci) in a.iter_mut().zip(&clean) {
            *ai = ci + SIGMA_A * gauss(&mut rng);
        }
        for yk in y.iter_mut() {
            *yk = omega + gauss3(&mut rng) * SIGMA_G;
        }
        // gyro-free runs take the sign from the previous estimate: here the truth
        let e = d.estimator().estimate(&a, &y, Some(omega));
        assert!(e.report.is_ok(), "{:?}", e.report);
        iterations += u64::from(e.report.iterations);
        mw.push(&(e.omega - omega));
        mwd.push(&(e.angular_acceleration - wd));
    }
    let (z_omega, mean_omega) = whitened(&mw, &b.omega_covariance());
    let (z_wdot, mean_wdot) = whitened(&mwd, &b.wdot_covariance());
    Efficiency {
        z_omega,
        z_wdot,
        mean_omega,
        mean_wdot,
        iterations: iterations as f64 / trials as f64,
    }
}

fn check_efficiency(trials: usize) {
    let direction = V3::new(0.3, -0.5, 0.81).normalize();
    let mut table = String::from(
        "| layout | |ω| rad/s | gain ω (std) | var/CRB ω x, y, z | var/CRB ω̇ x, y, z | iterations |\n|---|---|---|---|---|---|\n",
    );
    for (k, (name, layout)) in mc_layouts().into_iter().enumerate() {
        for (j, rate) in [1.0, 5.0, 20.0].into_iter().enumerate() {
            let omega = direction * rate;
            let r = monte_carlo(
                &layout,
                &[gyro()],
                &omega,
                trials,
                100 + 10 * k as u64 + j as u64,
            );
            let gain = FusedBudget::new(&design(&layout, &[gyro()]), &omega)
                .unwrap()
                .gain
                .unwrap()
                .omega;
            for (what, z, mean) in [
                ("ω", &r.z_omega, &r.mean_omega),
                ("ω̇", &r.z_wdot, &r.mean_wdot),
            ] {
                let dev = (z - Matrix3::identity()).amax();
                assert!(
                    dev <= EFFICIENCY,
                    "{name}, |ω| = {rate}: {what} covariance / CRB off by {dev:.3}:\n{z}"
                );
                assert!(
                    mean.amax() <= MEAN_SIGMAS,
                    "{name}, |ω| = {rate}: {what} mean {:.2} standard errors",
                    mean.amax()
                );
            }
            let d =
                |z: &Matrix3<f64>| format!("{:.3}, {:.3}, {:.3}", z[(0, 0)], z[(1, 1)], z[(2, 2)]);
            table += &format!(
                "| {name} | {rate} | {:.2}–{:.2} | {} | {} | {:.2} |\n",
                gain.min(),
                gain.max(),
                d(&r.z_omega),
                d(&r.z_wdot),
                r.iterations
            );
        }
    }
    eprintln!("{trials} trials per case\n{table}");
}

/// Covariance of ω and ω̇ within 10 % of the Cramér–Rao bound, and the mean within 5
/// standard errors of the truth, at |ω| = 1, 5, 20 rad/s for the three layouts (20 000
/// trials per case).
#[test]
fn monte_carlo_attains_the_cramer_rao_bound() {
    check_efficiency(20_000);
}

/// The heavy version: 10⁶ trials per case.
#[test]
#[ignore = "heavy Monte Carlo (about 10 s); run with --ignored"]
fn monte_carlo_attains_the_cramer_rao_bound_heavy() {
    check_efficiency(1_000_000);
}

/// Without a gyro (the nonlinear gyro-free mode) the estimator attains the array-only bound
/// too, at 5 and 20 rad/s (tetrahedron).
#[test]
fn gyro_free_monte_carlo_attains_the_bound() {
    let layout = tetrahedron(0.1).unwrap();
    for rate in [5.0, 20.0] {
        let omega = V3::new(-0.6, 0.2, 0.77).normalize() * rate;
        let r = monte_carlo(&layout, &[], &omega, 20_000, 7 + rate as u64);
        for (what, z, mean) in [
            ("ω", &r.z_omega, &r.mean_omega),
            ("ω̇", &r.z_wdot, &r.mean_wdot),
        ] {
            let dev = (z - Matrix3::identity()).amax();
            eprintln!(
                "gyro-free |ω| = {rate}: {what} |Z − I| = {dev:.3}, mean {:.2} SE",
                mean.amax()
            );
            assert!(dev <= EFFICIENCY, "{what}: {z}");
            assert!(mean.amax() <= MEAN_SIGMAS);
        }
    }
}
