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
use leverarm::design::{AccelNoise, FusedDesign, FusedOptions, GyroTriad};
use leverarm::model::readings;
use leverarm::prelude::*;
use leverarm::solve::{FixedFusedEstimator, FusedInput, FusedSolver, SignSource};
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

// ---------------------------------------------------------------------------------------
// 4. |ω| → 0: the array carries no information about ω and fused = gyro-aided.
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

// ---------------------------------------------------------------------------------------
// 5. Gyro saturation.
// ---------------------------------------------------------------------------------------

/// A gyro that clips at `range`: the reading of each channel is limited to `±range`.
fn clip(y: V3, range: f64) -> V3 {
    y.map(|c| c.clamp(-range, range))
}

/// The spin-up of the issue: from rest to 3000 °/s in 2 s about a tilted axis, sampled at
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
// 6. Identifiability: when ω is not observable, say so and fall back.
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

// ---------------------------------------------------------------------------------------
// 7. Design: errors, observability, the bound's limiting cases.
// ---------------------------------------------------------------------------------------

#[test]
fn design_errors_name_what_is_wrong() {
    use leverarm::error::SolveError;
    // without a gyro a generic layout of fewer than 12 sensors cannot determine ω
    let mut rng = ChaCha8Rng::seed_from_u64(10);
    let layout = random_layout(&mut rng, 8, 0.1);
    let e = FusedDesign::gyro_free(&layout, &AccelNoise::Default(SIGMA_A)).unwrap_err();
    assert!(
        matches!(e, SolveError::RateNotIdentifiable { rate_rank: 2 }),
        "{e}"
    );
    assert!(e.to_string().contains("rank 2 of 3"), "{e}");
    // fewer than 6 sensors: the linear part is not identifiable
    let small = random_layout(&mut rng, 5, 0.1);
    let e = FusedDesign::with_gyro(&small, &AccelNoise::Default(SIGMA_A), gyro()).unwrap_err();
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
// 8. The compensator takes its ω from the fused estimate.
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
        ArraySolved::new(d.linear().estimator().clone()).unwrap(),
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
