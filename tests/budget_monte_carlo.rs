//! Seeded Monte Carlo checks of the analytic error budget (`budget`):
//! accelerometer white noise (`K R Kᵀ`, also with noise that differs from the design
//! weights), random constant biases (`bias_covariance`, `bias_effect`), gyro errors
//! (`gyro_sensitivity`, `gyro_induced_error`), the differentiation baseline (eq. 11) and the
//! `ErrorBudget` summary, for configuration 1 (gyro-free), configuration 2 (gyro-aided), the
//! tetrahedron (both) and a random 20-sensor layout (both).
//!
//! **Statistical tolerance.** Every check compares M seeded draws with an analytic
//! covariance Σ after whitening by its Cholesky factor L: `Z = L⁻¹ S L⁻ᵀ` with S the
//! sample second moment about the known mean. For Gaussian errors `M Z` is Wishart(M, I):
//! a diagonal entry has std √(2/M) (the relative std of a variance estimate), an off-diagonal
//! one √(1/M), and each component of the whitened mean `L⁻¹ ē` has std √(1/M). Every entry
//! must lie within [`SIGMAS`] = 5 of those stds (a false alarm probability below 1e-5 per
//! check; the seeds make the outcome deterministic anyway). With M = 4·10⁵ the variances are
//! checked to 1.1 %, so a wrong factor (√2, a missing weight, a wrong sign in a correlation)
//! fails; `a_five_percent_error_is_detected` is the negative control. The heavier
//! `#[ignore]`d version uses M = 10⁷ (0.22 %).

mod common;

use common::{Genericity, Motion};
use leverarm::array::{AccelArray, Accelerometer, Layout, config1, config2, tetrahedron};
use leverarm::budget::{
    self, BudgetInputs, ErrorBudget, bias_covariance, bias_effect, differentiation_variance,
    gyro_induced_error, gyro_sensitivity,
};
use leverarm::design::{AccelNoise, Design, DesignOptions};
use leverarm::kinematics::STANDARD_GRAVITY;
use leverarm::model::centripetal_vector;
use leverarm::motion::{AngularMotion, ConstantAngularAcceleration};
use leverarm::process::Process;
use leverarm::solve::Mode;
use leverarm::tangential::GyroDifferentiator;
use nalgebra::{Matrix3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

/// Allowed deviation, in standard deviations of the estimate being checked.
const SIGMAS: f64 = 5.0;

/// Draws per Monte Carlo check in the default run.
const DRAWS: usize = 400_000;

/// Draws per check in the `#[ignore]`d heavy run.
const HEAVY_DRAWS: usize = 10_000_000;

/// Running first and second moments of 3-vectors.
#[derive(Debug, Clone, Default)]
struct Moments {
    n: usize,
    sum: Vector3<f64>,
    sum_sq: Matrix3<f64>,
}

impl Moments {
    fn push(&mut self, e: &Vector3<f64>) {
        self.n += 1;
        self.sum += e;
        self.sum_sq += e * e.transpose();
    }

    fn mean(&self) -> Vector3<f64> {
        self.sum / self.n as f64
    }

    /// Sample second moment about `mu`.
    fn about(&self, mu: &Vector3<f64>) -> Matrix3<f64> {
        let m = self.n as f64;
        let mean = self.mean();
        self.sum_sq / m - mu * mean.transpose() - mean * mu.transpose() + mu * mu.transpose()
    }

    fn std(&self) -> Vector3<f64> {
        let s = self.about(&self.mean());
        Vector3::from_fn(|k, _| s[(k, k)].sqrt())
    }
}

/// Compare sampled errors with an analytic covariance and mean (see the module docs).
/// Returns the largest deviation found, in its own standard deviations.
fn assert_matches(what: &str, m: &Moments, covariance: &Matrix3<f64>, mean: &Vector3<f64>) -> f64 {
    let n = m.n as f64;
    let l = covariance
        .cholesky()
        .unwrap_or_else(|| panic!("{what}: analytic covariance not positive definite"))
        .l();
    let li = l.try_inverse().expect("triangular, positive diagonal");
    let z = li * m.about(mean) * li.transpose();
    let zm = li * (m.mean() - mean);
    let mut worst: f64 = 0.0;
    for i in 0..3 {
        let dev = (z[(i, i)] - 1.0).abs() / (2.0 / n).sqrt();
        worst = worst.max(dev);
        assert!(
            dev <= SIGMAS,
            "{what}: whitened variance {i} = {:.5} (analytic {:.4e}, sampled {:.4e}): {dev:.1} σ",
            z[(i, i)],
            covariance[(i, i)],
            m.about(mean)[(i, i)]
        );
        for j in 0..i {
            let dev = z[(i, j)].abs() / (1.0 / n).sqrt();
            worst = worst.max(dev);
            assert!(
                dev <= SIGMAS,
                "{what}: whitened covariance ({i},{j}) = {:.5}: {dev:.1} σ",
                z[(i, j)]
            );
        }
        let dev = zm[i].abs() / (1.0 / n).sqrt();
        worst = worst.max(dev);
        assert!(
            dev <= SIGMAS,
            "{what}: whitened mean {i} = {:.3e}: {dev:.1} σ",
            zm[i]
        );
    }
    eprintln!("{what}: {} draws, worst deviation {worst:.2} σ", m.n);
    worst
}

fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    rng.sample(StandardNormal)
}

fn gaussian3(rng: &mut ChaCha8Rng) -> Vector3<f64> {
    Vector3::new(gaussian(rng), gaussian(rng), gaussian(rng))
}

fn unit(rng: &mut ChaCha8Rng) -> Vector3<f64> {
    loop {
        let v = gaussian3(rng);
        if v.norm() > 1e-3 {
            return v.normalize();
        }
    }
}

/// A random motion in the ranges of `common` (|f| ≤ 30 m/s², |ω| ≤ 10 rad/s,
/// |ω̇| ≤ 50 rad/s²).
fn random_motion(rng: &mut ChaCha8Rng) -> Motion {
    Motion {
        f: unit(rng) * rng.random_range(0.0..common::MAX_FORCE),
        omega: unit(rng) * rng.random_range(0.0..common::MAX_RATE),
        omega_dot: unit(rng) * rng.random_range(0.0..common::MAX_ANGULAR_ACCEL),
    }
}

/// A random generic layout of `n` sensors (0.02–0.5 m) with per-sensor noise stds
/// (log-uniform 1e-4–1e-2 m/s²).
fn random_layout(rng: &mut ChaCha8Rng, n: usize) -> (Layout, Vec<f64>) {
    loop {
        let sensors = (0..n)
            .map(|_| {
                let p = unit(rng) * rng.random_range(common::MIN_RADIUS..common::MAX_RADIUS);
                Accelerometer::new(p, unit(rng)).unwrap()
            })
            .collect();
        let layout = Layout::new(sensors).unwrap();
        let stds: Vec<f64> = (0..n)
            .map(|_| 10f64.powf(rng.random_range(-4.0..-2.0)))
            .collect();
        if Genericity::of(&layout, &stds).is_generic() {
            return (layout, stds);
        }
    }
}

fn design(layout: &Layout, stds: &[f64], mode: Mode) -> Design {
    Design::new(
        layout,
        &AccelNoise::PerSensor(stds.to_vec()),
        mode,
        &DesignOptions::default(),
    )
    .expect("identifiable")
}

/// The test cases: name, layout, noise stds, mode.
fn cases(rng: &mut ChaCha8Rng) -> Vec<(String, Layout, Vec<f64>, Mode)> {
    let (random, stds) = random_layout(rng, 20);
    vec![
        (
            "config1 l=0.05".into(),
            config1(0.05).unwrap(),
            vec![1e-3; 6],
            Mode::GyroFree,
        ),
        (
            "config2 l=0.05".into(),
            config2(0.05).unwrap(),
            vec![1e-3; 6],
            Mode::GyroAided,
        ),
        (
            "tetrahedron l=0.1".into(),
            tetrahedron(0.1).unwrap(),
            vec![AccelNoise::PAPER_DEFAULT_STD; 12],
            Mode::GyroFree,
        ),
        (
            "tetrahedron l=0.1".into(),
            tetrahedron(0.1).unwrap(),
            vec![AccelNoise::PAPER_DEFAULT_STD; 12],
            Mode::GyroAided,
        ),
        (
            "random N=20".into(),
            random.clone(),
            stds.clone(),
            Mode::GyroFree,
        ),
        ("random N=20".into(), random, stds, Mode::GyroAided),
    ]
}

/// Noise Monte Carlo of one design: random motions, white noise of `true_stds`, the
/// estimator's ω̇ (and f) errors against `K R' Kᵀ` (and `K_f R' K_fᵀ`).
fn noise_monte_carlo(name: &str, d: &Design, true_stds: &[f64], draws: usize, seed: u64) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let layout = Layout::new(d.sensors().to_vec()).unwrap();
    let est = d.estimator();
    let (mut wm, mut fm) = (Moments::default(), Moments::default());
    let mut a = vec![0.0; layout.len()];
    for _ in 0..draws {
        let m = random_motion(&mut rng);
        leverarm::model::readings_into(&layout, &m.f, &m.omega, &m.omega_dot, &mut a);
        for (x, s) in a.iter_mut().zip(true_stds) {
            *x += s * gaussian(&mut rng);
        }
        let e = est.estimate(&a, &m.omega);
        wm.push(&(e.angular_acceleration - m.omega_dot));
        if let Some(f) = e.force {
            fm.push(&(f - m.f));
        }
    }
    let matched = true_stds == d.noise_std();
    let cov = if matched {
        budget::wdot_covariance(d)
    } else {
        budget::wdot_covariance_with(d, true_stds).unwrap()
    };
    let mode = d.mode();
    assert_matches(
        &format!("{name} {mode}: ω̇ noise"),
        &wm,
        &cov,
        &Vector3::zeros(),
    );
    if mode == Mode::GyroAided {
        let k = d.estimator().force_gain().unwrap();
        let fcov = Matrix3::from_fn(|i, j| {
            (0..k.ncols())
                .map(|c| k[(i, c)] * k[(j, c)] * true_stds[c] * true_stds[c])
                .sum()
        });
        if matched {
            let analytic = budget::force_covariance(d).unwrap();
            assert!((analytic - fcov).norm() <= 1e-9 * fcov.norm());
        }
        assert_matches(
            &format!("{name} {mode}: f noise"),
            &fm,
            &fcov,
            &Vector3::zeros(),
        );
    }
}

/// Accelerometer white noise: the sampled ω̇ (and f) error covariance equals `K R Kᵀ`,
/// which equals the design's own `(BᵀB)⁻¹` and the Cramér–Rao bound (BLUE).
fn accelerometer_noise(draws: usize) {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    for (k, (name, layout, stds, mode)) in cases(&mut rng).into_iter().enumerate() {
        let d = design(&layout, &stds, mode);
        let krk = budget::wdot_covariance(&d);
        assert!(
            (krk - d.wdot_covariance()).norm() <= 1e-9 * krk.norm(),
            "{name}"
        );
        let crb = budget::cramer_rao_bound(&d).unwrap();
        assert!(
            (krk - crb).norm() <= 1e-6 * crb.norm(),
            "{name}: not the CRB"
        );
        noise_monte_carlo(&name, &d, &stds, draws, 100 + k as u64);
    }
}

#[test]
fn accelerometer_noise_matches_k_r_kt() {
    accelerometer_noise(DRAWS);
}

/// The paper's closed-form variances (eq. 25 and its config-2 analogue) are what the
/// Monte Carlo samples: config 1 ω̇ ~ σ²/(2l²) I, config 2 ω̇ ~ σ²/(2l²) I and
/// f ~ σ²/2 I, all uncorrelated.
#[test]
fn closed_form_variances_are_the_sampled_ones() {
    let (l, s) = (0.05, 1e-3);
    let iso = Matrix3::identity() * (s * s / (2.0 * l * l));
    let d1 = design(&config1(l).unwrap(), &[s; 6], Mode::GyroFree);
    assert!((budget::wdot_covariance(&d1) - iso).norm() <= 1e-12 * iso.norm());
    let d2 = design(&config2(l).unwrap(), &[s; 6], Mode::GyroAided);
    assert!((budget::wdot_covariance(&d2) - iso).norm() <= 1e-12 * iso.norm());
    let fiso = Matrix3::identity() * (s * s / 2.0);
    assert!((budget::force_covariance(&d2).unwrap() - fiso).norm() <= 1e-12 * fiso.norm());
    // and the Monte Carlo of eq. 24 itself (not the general solver) gives the same
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let closed = leverarm::solve::Config1ClosedForm::<f64>::new(l).unwrap();
    let layout = config1(l).unwrap();
    let mut m = Moments::default();
    for _ in 0..DRAWS {
        let mo = random_motion(&mut rng);
        let mut a: [f64; 6] = mo.readings(&layout).try_into().unwrap();
        for x in &mut a {
            *x += s * gaussian(&mut rng);
        }
        m.push(&(closed.angular_acceleration(&a) - mo.omega_dot));
    }
    assert_matches("eq. 24 noise", &m, &iso, &Vector3::zeros());
}

/// Noise that differs from the design weights: the sample covariance follows
/// `wdot_covariance_with(true σ)`, not the design's covariance (which it exceeds, the
/// design being optimal for its own weights only).
#[test]
fn mismatched_noise_matches_wdot_covariance_with() {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let (random, stds) = random_layout(&mut rng, 20);
    let true_stds: Vec<f64> = stds.iter().rev().copied().collect();
    for mode in [Mode::GyroFree, Mode::GyroAided] {
        let d = design(&random, &stds, mode);
        noise_monte_carlo("random N=20, mismatched noise", &d, &true_stds, DRAWS, 200);
        // the design for the true noise is better (BLUE): its covariance is smaller in the
        // Loewner order
        let optimal = design(&random, &true_stds, mode);
        let diff = budget::wdot_covariance_with(&d, &true_stds).unwrap()
            - budget::wdot_covariance(&optimal);
        let eig = diff.symmetric_eigen().eigenvalues;
        assert!(eig.min() >= -1e-9 * diff.norm(), "{mode}: {eig:?}");
    }
    let c1 = design(&config1(0.05).unwrap(), &[1e-3; 6], Mode::GyroFree);
    noise_monte_carlo(
        "config1, mismatched noise",
        &c1,
        &[1e-3, 2e-3, 5e-4, 3e-3, 1e-3, 1.5e-3],
        DRAWS,
        201,
    );
}

/// Random constant biases, one population of units: `K b` per unit equals `bias_effect`
/// and the estimator's error; across units its covariance is `bias_covariance = σ_b² K Kᵀ`.
#[test]
fn random_biases_match_bias_covariance() {
    let sigma_b = 1e-4 * STANDARD_GRAVITY; // the paper's 1e-4 g
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for (k, (name, layout, stds, mode)) in cases(&mut rng).into_iter().enumerate() {
        let d = design(&layout, &stds, mode);
        let est = d.estimator();
        let mut rng = ChaCha8Rng::seed_from_u64(300 + k as u64);
        let mo = random_motion(&mut rng);
        let clean = mo.readings(&layout);
        let base = est.estimate(&clean, &mo.omega).angular_acceleration;
        let rounding = common::rounding_scale(est, &clean, &mo.omega).0.norm();
        let mut m = Moments::default();
        let mut b = vec![0.0; layout.len()];
        for _ in 0..DRAWS / 2 {
            for x in &mut b {
                *x = sigma_b * gaussian(&mut rng);
            }
            let kb = bias_effect(&d, &b).unwrap();
            let biased: Vec<f64> = clean.iter().zip(&b).map(|(a, b)| a + b).collect();
            let err = est.estimate(&biased, &mo.omega).angular_acceleration - base;
            assert!(
                (err - kb).norm() <= 1e-9 * kb.norm() + 1e-12 * rounding,
                "{name}: estimator error {err:?} vs K b {kb:?}"
            );
            m.push(&kb);
        }
        assert_matches(
            &format!("{name} {mode}: biases"),
            &m,
            &bias_covariance(&d, sigma_b),
            &Vector3::zeros(),
        );
    }
}

/// Gyro errors Δω ~ N(0, σ_g² I) with the paper's σ_g = 0.2 °/s at a fixed true rate: the
/// ω̇ error of the gyro-aided estimator is exactly `gyro_induced_error`, its linear part is
/// `gyro_sensitivity · Δω` (the remainder is exactly quadratic: halving Δω quarters it), and
/// its covariance is `G σ_g² Gᵀ` with mean `K_c E[w(Δω)] = −2σ_g² K_c [1,1,1,0,0,0]ᵀ` (the
/// second-order rectification). Gyro-free designs ignore the gyro altogether.
#[test]
fn gyro_errors_match_gyro_sensitivity() {
    let sigma_g = 0.2f64.to_radians();
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    for (k, (name, layout, stds, mode)) in cases(&mut rng).into_iter().enumerate() {
        let d = design(&layout, &stds, mode);
        let est = d.estimator();
        let mut rng = ChaCha8Rng::seed_from_u64(400 + k as u64);
        let mut mo = random_motion(&mut rng);
        mo.omega = unit(&mut rng) * rng.random_range(2.0..common::MAX_RATE);
        let a = mo.readings(&layout);
        let base = est.estimate(&a, &mo.omega).angular_acceleration;
        let g = gyro_sensitivity(&d, &mo.omega);
        if mode == Mode::GyroFree {
            assert_eq!(g, Matrix3::zeros());
            for _ in 0..100 {
                let dw = gaussian3(&mut rng) * sigma_g;
                assert_eq!(
                    est.estimate(&a, &(mo.omega + dw)).angular_acceleration,
                    base
                );
                assert_eq!(gyro_induced_error(&d, &mo.omega, &dw), Vector3::zeros());
            }
            continue;
        }
        let kc = est.wdot_centripetal_gain();
        // E[w(Δω)] for Δω ~ N(0, σ² I): W_xx = −(Δy² + Δz²) → −2σ², products → 0
        let ew =
            centripetal_vector(&Vector3::repeat(sigma_g)) - centripetal_vector(&Vector3::zeros());
        let ew = nalgebra::SVector::<f64, 6>::from([ew[0], ew[1], ew[2], 0.0, 0.0, 0.0]);
        let mean = kc * ew;
        let rounding = common::rounding_scale(est, &a, &mo.omega).0.norm();
        let scale = g.norm() * sigma_g + kc.norm() * sigma_g * sigma_g;
        // symmetric layouts (the tetrahedron; config 1, see below) have K C = 0: immune
        let immune = kc.amax() <= 1e-12 * est.wdot_gain().amax() * layout.radius();
        let mut m = Moments::default();
        for _ in 0..DRAWS {
            let dw = gaussian3(&mut rng) * sigma_g;
            let err = est.estimate(&a, &(mo.omega + dw)).angular_acceleration - base;
            let exact = gyro_induced_error(&d, &mo.omega, &dw);
            assert!(
                (err - exact).norm() <= 1e-9 * scale + 1e-12 * rounding,
                "{name}: estimator {err:?} vs gyro_induced_error {exact:?}"
            );
            m.push(&err);
        }
        if immune {
            assert!(g.norm() <= 1e-12 * est.wdot_gain().norm() * layout.radius() * mo.omega.norm());
            let rms = m.about(&Vector3::zeros()).trace().sqrt();
            assert!(
                rms <= 1e-12 * rounding,
                "{name}: immune layout moved by {rms:e}"
            );
            eprintln!("{name} {mode}: K C = 0, gyro errors do not reach ω̇ (rms {rms:.1e})");
            continue;
        }
        // first order, deterministically: the remainder is homogeneous of degree 2
        let dw = Vector3::new(1.0, -2.0, 0.5) * sigma_g;
        let r1 = gyro_induced_error(&d, &mo.omega, &dw) - g * dw;
        let r2 = gyro_induced_error(&d, &mo.omega, &(dw / 2.0)) - g * (dw / 2.0);
        assert!(
            (r1 - r2 * 4.0).norm() <= 1e-6 * r1.norm().max(1e-9 * (g * dw).norm()),
            "{name}: remainder not quadratic: {r1:?} vs 4·{r2:?}"
        );
        let cov = g * g.transpose() * (sigma_g * sigma_g);
        assert_matches(&format!("{name} {mode}: gyro errors"), &m, &cov, &mean);
    }
}

/// Symmetric layouts used gyro-aided are immune to gyro errors: for configuration 1 the WLS
/// gains are eq. 24's, which annihilate the centripetal columns; for the tetrahedron (and
/// any layout of triads with Σ p = 0 and Σ p pᵀ ∝ I) the least-squares fit of
/// `f + [ω̇]× p` to a symmetric `W p` has no antisymmetric part. So `K C = 0`, the gyro
/// sensitivity vanishes and so does the exact gyro-induced error — the gyro is not needed,
/// which is why both are gyro-free. Configuration 2 and generic layouts are not immune.
#[test]
fn symmetric_layouts_gyro_aided_are_immune_to_gyro_errors() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for (layout, immune) in [
        (config1(0.05).unwrap(), true),
        (tetrahedron(0.1).unwrap(), true),
        (config2(0.05).unwrap(), false),
        (random_layout(&mut rng, 12).0, false),
    ] {
        let d = design(&layout, &vec![1e-3; layout.len()], Mode::GyroAided);
        let k = d.estimator().wdot_gain().amax() * layout.radius();
        for _ in 0..100 {
            let w = gaussian3(&mut rng) * 3.0;
            let dw = gaussian3(&mut rng) * 0.01;
            let g = gyro_sensitivity(&d, &w).norm();
            let e = gyro_induced_error(&d, &w, &dw).norm();
            if immune {
                assert!(g <= 1e-12 * k * w.norm(), "G = {g:e}");
                assert!(e <= 1e-12 * k * (w.norm() * dw.norm() + dw.norm_squared()));
            } else {
                assert!(g >= 1e-3 * k * w.norm(), "G = {g:e}");
            }
        }
    }
}

/// Eq. 9–11: differencing a gyro with white noise of std σ at interval ΔT gives an ω̇
/// noise of variance 2σ²/ΔT² (`differentiation_variance`), with lag-1 correlation −1/2
/// (consecutive differences share a sample). The truth is a ramp (constant ω̇), which the
/// differentiator reproduces exactly. Tolerance: the differences are an MA(1) process, so
/// the variance estimate has relative std √(3/M) (Bartlett: 2/M · Σ ρ_k² γ₀², ρ₁ = −½) and
/// the lag-1 autocorrelation estimate √(0.5/M) (1 − 3ρ₁² + 4ρ₁⁴ = ½); 5σ each.
#[test]
fn differentiation_noise_is_two_q_over_dt_squared() {
    let (sigma, dt) = (1e-3, 0.01);
    let steps = 2 * DRAWS;
    let motion = ConstantAngularAcceleration {
        initial_rate: Vector3::new(0.1, -0.2, 0.3),
        acceleration: Vector3::new(0.05, 0.1, -0.02),
    };
    let diff = GyroDifferentiator::<f64>::new(dt).unwrap();
    let mut state = diff.init();
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    let mut outputs = Vec::with_capacity(steps);
    for k in 0..=steps {
        let t = k as f64 * dt;
        let w = motion.rate(t) + gaussian3(&mut rng) * sigma;
        let out = diff.step(&mut state, w);
        if let Some(out) = out {
            outputs.push(out - motion.angular_acceleration(t));
        }
    }
    let expect = differentiation_variance(sigma, dt).unwrap();
    assert!((expect - 2.0 * sigma * sigma / (dt * dt)).abs() <= 1e-15 * expect);
    let m = outputs.len() as f64;
    for axis in 0..3 {
        let x: Vec<f64> = outputs.iter().map(|v| v[axis]).collect();
        let mean = x.iter().sum::<f64>() / m;
        let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / m;
        let lag1 = x
            .windows(2)
            .map(|w| (w[0] - mean) * (w[1] - mean))
            .sum::<f64>()
            / (m - 1.0)
            / var;
        let dev_var = (var / expect - 1.0).abs() / (3.0 / m).sqrt();
        let dev_rho = (lag1 + 0.5).abs() / (0.5 / m).sqrt();
        let dev_mean = mean.abs() / (expect * 2.0 / m).sqrt();
        eprintln!(
            "differentiation axis {axis}: var/expected {:.4} ({dev_var:.2} σ), ρ₁ {lag1:.4} \
             ({dev_rho:.2} σ)",
            var / expect
        );
        assert!(
            dev_var <= SIGMAS,
            "axis {axis}: variance {var:e} vs {expect:e}"
        );
        assert!(dev_rho <= SIGMAS, "axis {axis}: lag-1 correlation {lag1}");
        // the mean of a telescoping sum: (n_M − n_0)/(M ΔT), far inside this bound
        assert!(dev_mean <= SIGMAS, "axis {axis}: mean {mean:e}");
    }
}

/// The `ErrorBudget` summary against the Monte Carlo of the paper's setting (config 1,
/// l = 5 cm, σ = 1e-4 g, outer lever arm 1 m): `wdot_std` and `tangential_error_std` are the
/// sampled stds of ω̇ and of `δω̇ × r` (relative std of a std estimate: 1/√(2M), 5σ), and
/// `crb_wdot_std` equals `wdot_std`.
#[test]
fn error_budget_stds_are_the_sampled_ones() {
    let layout = config1(0.05).unwrap();
    let sigma = AccelNoise::PAPER_DEFAULT_STD;
    let d = Design::gyro_free(&layout, &AccelNoise::Uniform(sigma)).unwrap();
    let r = Vector3::new(1.0, 0.5, -0.3);
    let b = ErrorBudget::new(
        &d,
        &BudgetInputs::default()
            .with_lever_arm(r)
            .with_differentiation(0.01, 1e-3)
            .with_accel_bias_std(sigma),
    )
    .unwrap();
    assert!(b.attains_crb);
    assert!((b.crb_wdot_std - b.wdot_std).norm() <= 1e-6 * b.wdot_std.norm());
    assert!((b.differentiation_wdot_std.unwrap() - 2f64.sqrt() * 1e-3 / 0.01).abs() < 1e-12);
    // biases of the same std as the noise spread ω̇ by the same amount
    assert!((b.bias_wdot_std.unwrap() - b.wdot_std).norm() <= 1e-12 * b.wdot_std.norm());
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let (mut wm, mut tm) = (Moments::default(), Moments::default());
    let est = d.estimator();
    for _ in 0..DRAWS {
        let mo = random_motion(&mut rng);
        let mut a = mo.readings(&layout);
        for x in &mut a {
            *x += sigma * gaussian(&mut rng);
        }
        let e = est.angular_acceleration(&a, &mo.omega) - mo.omega_dot;
        wm.push(&e);
        tm.push(&e.cross(&r));
    }
    let tol = SIGMAS / (2.0 * DRAWS as f64).sqrt();
    let t = b.tangential_error_std.unwrap();
    for k in 0..3 {
        assert!(
            (wm.std()[k] / b.wdot_std[k] - 1.0).abs() <= tol,
            "ω̇ std {k}"
        );
        assert!(
            (tm.std()[k] / t[k] - 1.0).abs() <= tol,
            "tangential std {k}"
        );
    }
    // eq. 25 numbers: σ/(√2 l) = 1.387e-2 rad/s² per axis at 1e-4 g and 5 cm
    for k in 0..3 {
        assert!((b.wdot_std[k] - sigma / (2f64.sqrt() * 0.05)).abs() <= 1e-15);
    }
}

/// Negative control: the same Monte Carlo against a covariance only 5 % too large must be
/// rejected (5 % is about 22 of the allowed σ at M = 4·10⁵).
#[test]
#[should_panic(expected = "whitened variance")]
fn a_five_percent_error_is_detected() {
    let (l, s) = (0.05, 1e-3);
    let layout = config1(l).unwrap();
    let d = design(&layout, &[s; 6], Mode::GyroFree);
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let mut m = Moments::default();
    for _ in 0..DRAWS {
        let mo = random_motion(&mut rng);
        let mut a = mo.readings(&layout);
        for x in &mut a {
            *x += s * gaussian(&mut rng);
        }
        m.push(&(d.estimator().angular_acceleration(&a, &mo.omega) - mo.omega_dot));
    }
    assert_matches(
        "5 % off",
        &m,
        &(budget::wdot_covariance(&d) * 1.05),
        &Vector3::zeros(),
    );
}

/// The noise checks with 10⁷ draws each (0.22 % on variances), about half a minute.
#[test]
#[ignore = "heavy: 1e7 draws per check"]
fn heavy_monte_carlo() {
    accelerometer_noise(HEAVY_DRAWS);
}
