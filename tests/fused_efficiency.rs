//! Fused estimation against its Cramér–Rao bound: seeded Monte Carlo with and without a
//! gyro (`docs/fused.md`).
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

mod common;

use common::fused::*;
use leverarm::array::{Layout, tetrahedron};
use leverarm::budget::FusedBudget;
use leverarm::design::GyroTriad;
use leverarm::model::readings;
use nalgebra::Matrix3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

// ---------------------------------------------------------------------------------------
// Monte Carlo against the Cramér–Rao bound.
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
