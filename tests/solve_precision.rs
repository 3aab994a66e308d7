//! Property tests of the solvers' arithmetic: f32 against f64, batches against the
//! per-sample path, the solvers behind one trait, frame-invariant conditioning, and noise of
//! any scale and spread (the geometry decides, the weights only weigh; the BLUE against a
//! double-double reference).
//!
//! All proptests run from a fixed seed ([`common::config`]); degenerate draws (near-singular
//! geometry, by an independent nalgebra check with 1000× the library's rank tolerance) are
//! skipped with `prop_assume!`; tolerances are those of `tests/common/solve.rs`.

mod common;

use common::solve::*;
use common::*;
use leverarm::array::{AccelArray, Layout, config1, config2};
use leverarm::budget;
use leverarm::design::AccelNoise;
use leverarm::model::Regressor;
use leverarm::solve::{AngularAccelSolver, Config1ClosedForm, Config2ClosedForm, Estimator};
use leverarm::solve::{DynEstimator, Mode};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use proptest::prelude::*;

// ---------------------------------------------------------------------------------------
// f32 against f64; batch against per-sample.
// ---------------------------------------------------------------------------------------

/// The f32 estimate of the cast estimator against the f64 one, within the worst-case
/// first-order rounding bound of an f32 dot product: `(N + 10) ε₃₂ · scale` (N − 1
/// additions, one product, the casts of K and A, and the f32 centripetal vector).
fn check_f32(
    est: &DynEstimator<f64>,
    a: &[f64],
    omega: &Vector3<f64>,
) -> Result<(), TestCaseError> {
    let e32 = est.cast::<f32>();
    let a32: Vec<f32> = a.iter().map(|&x| x as f32).collect();
    let w32: Vector3<f32> = omega.cast();
    let got = e32.estimate(&a32, &w32);
    let want = est.estimate(a, omega);
    let (sw, sf) = rounding_scale(est, a, omega);
    let k = (a.len() as f64 + 10.0) * f64::from(f32::EPSILON);
    close(
        "f32 ω̇",
        &got.angular_acceleration.cast::<f64>(),
        &want.angular_acceleration,
        &(sw * k),
    )?;
    prop_assert_eq!(got.force.is_some(), want.force.is_some());
    if let (Some(g), Some(w)) = (got.force, want.force) {
        close("f32 f", &g.cast::<f64>(), &w, &(sf.unwrap() * k))?;
    }
    Ok(())
}

proptest! {
    #![proptest_config(config(256))]

    /// f32 estimators (cast from the f64 design) agree with f64 within f32 rounding, on
    /// arbitrary readings and on noise-free readings of a random motion.
    #[test]
    fn f32_estimators_agree_with_f64(
        (layout, stds) in layout_with_noise(6..=40),
        m in motion(),
        arbitrary in arbitrary_readings(40),
    ) {
        prop_assume!(Genericity::of(&layout, &stds).is_generic());
        let mut modes = vec![Mode::GyroAided];
        if layout.len() >= 12 {
            modes.push(Mode::GyroFree);
        }
        for mode in modes {
            let d = design(&layout, &stds, mode).unwrap();
            check_f32(d.estimator(), &arbitrary[..layout.len()], &m.omega)?;
            check_f32(d.estimator(), &m.readings(&layout), &m.omega)?;
        }
    }

    /// The closed forms in f32 agree with f64 (eq. 24: four terms; eq. 26: two terms and a
    /// product).
    #[test]
    fn f32_closed_forms_agree_with_f64(l in arm(), a in arbitrary_readings(6), omega in vector_up_to(MAX_RATE)) {
        let a64: [f64; 6] = a.clone().try_into().unwrap();
        let a32 = a64.map(|x| x as f32);
        let w32: Vector3<f32> = omega.cast();
        let e = f64::from(f32::EPSILON);
        let c1 = Config1ClosedForm::<f64>::new(l).unwrap().angular_acceleration(&a64);
        let c1f = Config1ClosedForm::<f32>::new(l).unwrap().angular_acceleration(&a32);
        let s1 = 4.0 * max_abs(&a) * 2f64.sqrt() / (4.0 * l);
        close("eq.24 f32", &c1f.cast::<f64>(), &c1, &Vector3::repeat(8.0 * e * s1))?;
        let c2 = Config2ClosedForm::<f64>::new(l).unwrap();
        let c2f = Config2ClosedForm::<f32>::new(l).unwrap();
        let s2 = max_abs(&a) / l + omega.norm_squared();
        close("eq.26 f32", &c2f.angular_acceleration(&a32, &w32).cast::<f64>(), &c2.angular_acceleration(&a64, &omega), &Vector3::repeat(8.0 * e * s2))?;
        close("eq.26 f f32", &c2f.force(&a32).cast::<f64>(), &c2.force(&a64), &Vector3::repeat(4.0 * e * max_abs(&a)))?;
    }

    /// The batches give exactly the per-sample estimates (f64 and f32, rows and columns).
    #[test]
    fn batch_equals_per_sample(
        (layout, stds) in layout_with_noise(12..=20),
        samples in 1usize..=16,
        seed in proptest::collection::vec(-50.0f64..=50.0, 20 * 16),
        omegas in proptest::collection::vec(vector_up_to(MAX_RATE), 16),
    ) {
        prop_assume!(Genericity::of(&layout, &stds).is_generic());
        let n = layout.len();
        let buf = &seed[..n * samples];
        for mode in [Mode::GyroFree, Mode::GyroAided] {
            let est = design(&layout, &stds, mode).unwrap().into_estimator();
            let aided = mode == Mode::GyroAided;
            let mut wdot = vec![Vector3::zeros(); samples];
            let mut force = vec![Vector3::zeros(); if aided { samples } else { 0 }];
            est.estimate_batch(buf, &omegas[..samples], &mut wdot, &mut force).unwrap();
            for k in 0..samples {
                let e = est.estimate(&buf[k * n..(k + 1) * n], &omegas[k]);
                prop_assert_eq!(wdot[k], e.angular_acceleration);
                prop_assert_eq!(force.get(k).copied(), e.force);
            }
            let e32 = est.cast::<f32>();
            let b32: Vec<f32> = buf.iter().map(|&x| x as f32).collect();
            let w32: Vec<Vector3<f32>> = omegas[..samples].iter().map(|w| w.cast()).collect();
            let mut wdot32 = vec![Vector3::zeros(); samples];
            e32.angular_acceleration_batch(&b32, &w32, &mut wdot32).unwrap();
            // columns: sensor-major readings, the rates and ω̇ as x, y, z slices
            let soa: Vec<f32> = (0..n).flat_map(|i| (0..samples).map(move |k| (i, k))).map(|(i, k)| b32[k * n + i]).collect();
            let wc: [Vec<f32>; 3] = std::array::from_fn(|c| w32.iter().map(|w| w[c]).collect());
            let (mut x, mut y, mut z) = (vec![0.0; samples], vec![0.0; samples], vec![0.0; samples]);
            e32.angular_acceleration_batch_soa(&soa, [&wc[0], &wc[1], &wc[2]], [&mut x, &mut y, &mut z]).unwrap();
            for k in 0..samples {
                let want = e32.angular_acceleration(&b32[k * n..(k + 1) * n], &w32[k]);
                prop_assert_eq!(wdot32[k], want);
                prop_assert_eq!(Vector3::new(x[k], y[k], z[k]), want);
            }
        }
    }
}

/// The trait object view: the general estimator, eq. 24 and eq. 26 are interchangeable
/// `AngularAccelSolver`s and report their modes and sizes.
#[test]
fn solvers_are_interchangeable_behind_the_trait() {
    let l = 0.05;
    let noise = AccelNoise::Uniform(1e-3);
    let general1 = Estimator::gyro_free(&config1(l).unwrap(), &noise).unwrap();
    let general2 = Estimator::gyro_aided(&config2(l).unwrap(), &noise).unwrap();
    let c1 = Config1ClosedForm::<f64>::new(l).unwrap();
    let c2 = Config2ClosedForm::<f64>::new(l).unwrap();
    let m = Motion {
        f: Vector3::new(0.3, -9.7, 1.2),
        omega: Vector3::new(2.0, -3.0, 1.5),
        omega_dot: Vector3::new(10.0, -20.0, 5.0),
    };
    let a1 = m.readings(&config1(l).unwrap());
    let a2 = m.readings(&config2(l).unwrap());
    let cases: [(&dyn AngularAccelSolver<Scalar = f64>, &[f64], Mode); 4] = [
        (&general1, &a1, Mode::GyroFree),
        (&c1, &a1, Mode::GyroFree),
        (&general2, &a2, Mode::GyroAided),
        (&c2, &a2, Mode::GyroAided),
    ];
    for (solver, a, mode) in cases {
        assert_eq!(solver.sensors(), 6);
        assert_eq!(solver.mode(), mode);
        let got = solver.solve(a, &m.omega);
        assert!((got - m.omega_dot).norm() < 1e-9, "{mode}: {got:?}");
    }
}

/// The gyro-aided condition number is `σ_max/σ_min` of `[F T]` equilibrated by blocks (one
/// scale for F, one for T), so the same physical layout described in a rotated frame reports
/// the same κ. (Column-by-column equilibration, the first design, changed κ by up to 3.3×
/// under rotation.)
#[test]
fn gyro_aided_condition_number_is_frame_invariant() {
    let mut runner = runner();
    let strategy = (layout_with_noise(6..=20), rotation());
    let mut worst: f64 = 1.0;
    for _ in 0..200 {
        let ((layout, stds), r) = draw(&strategy, &mut runner);
        if !Genericity::of(&layout, &stds).is_generic() {
            continue;
        }
        let a = analyse(&layout, &stds, Mode::GyroAided).condition_number;
        let b = analyse(&layout.rotated(&r), &stds, Mode::GyroAided).condition_number;
        worst = worst.max(a / b).max(b / a);
    }
    assert!(
        worst <= 1.0 + 1e-9,
        "κ changes by a factor {worst} under rotation"
    );
}

// ---------------------------------------------------------------------------------------
// Noise scale and spread: the geometry decides, the weights only weigh.
// ---------------------------------------------------------------------------------------

/// The reference BLUE of ω̇ (gain 3×N, covariance) by double-double WLS on the full design
/// (of full column rank for generic layouts, N ≥ 12 gyro-free).
fn dd_reference(layout: &Layout, stds: &[f64], mode: Mode) -> (DMatrix<f64>, Matrix3<f64>) {
    let reg = Regressor::of(layout);
    let g = match mode {
        Mode::GyroFree => hcat(&[&reg.force, &reg.centripetal, &reg.tangential]),
        Mode::GyroAided => hcat(&[&reg.force, &reg.tangential]),
        other => panic!("no reference for {other}"),
    };
    let p = g.ncols();
    let (k, cov) = dd::wls(&g, stds);
    (
        k.rows(p - 3, 3).into_owned(),
        Matrix3::from_fn(|i, j| cov[(p - 3 + i, p - 3 + j)]),
    )
}

proptest! {
    #![proptest_config(config(64))]

    /// Every σ times 10^e, e ∈ [-150, 150]: the same observability, gains and estimates in
    /// both modes; the covariance times s² (checked for |e| ≤ 100, where s² σ² fits in an
    /// f64 with all its digits).
    #[test]
    fn a_common_noise_scale_leaves_the_design_unchanged(
        (layout, stds) in layout_with_noise(12..=30),
        e in -150.0f64..=150.0,
        m in motion(),
    ) {
        prop_assume!(Genericity::of(&layout, &stds).is_generic());
        let s = 10f64.powf(e);
        let scaled: Vec<f64> = stds.iter().map(|x| x * s).collect();
        let a = m.readings(&layout);
        for mode in [Mode::GyroFree, Mode::GyroAided] {
            let d = design(&layout, &stds, mode).unwrap();
            let ds = design(&layout, &scaled, mode).unwrap();
            prop_assert_eq!(ds.observability(), d.observability());
            let tol = ROUNDING * EPS * (condition(&d) + layout.len() as f64);
            let k = d.estimator().wdot_gain();
            let dk = (ds.estimator().wdot_gain() - k).norm() / k.norm();
            prop_assert!(dk <= tol, "{}: gains differ by {:e}", mode, dk);
            let (tw, _) = tolerance(&d, &model_magnitudes(&layout, &m), &m.omega);
            close(
                "ω̇ with scaled σ",
                &ds.estimator().angular_acceleration(&a, &m.omega),
                &d.estimator().angular_acceleration(&a, &m.omega),
                &(tw * 2.0),
            )?;
            if e.abs() <= 100.0 {
                let c = ds.wdot_covariance() / s / s;
                prop_assert!(rel(&c, d.wdot_covariance()) <= 2.0 * tol, "Cov: {:e}", rel(&c, d.wdot_covariance()));
            }
        }
    }

    /// σ log-uniform over 1e-6…1e3 m/s² (nine decades) on generic N = 12–24 layouts: the
    /// design is the BLUE of an independent double-double reference to `ROUNDING · ε ·
    /// (κ + N)` (κ reported, of the geometry): whitened gain `K Σ`, reported covariance and
    /// `K R Kᵀ` (normwise relative); the budget attains the CRB; identifiability is that of
    /// the geometry.
    #[test]
    fn noise_spread_over_nine_decades_gives_the_blue(
        layout in generic_layout(12..=24),
        exps in proptest::collection::vec(-6.0f64..=3.0, 24),
    ) {
        let n = layout.len();
        prop_assume!(Genericity::of(&layout, &vec![1.0; n]).is_generic());
        let stds: Vec<f64> = exps[..n].iter().map(|e| 10f64.powf(*e)).collect();
        let sig = DMatrix::from_diagonal(&DVector::from_column_slice(&stds));
        for mode in [Mode::GyroFree, Mode::GyroAided] {
            prop_assert_eq!(analyse(&layout, &stds, mode), analyse(&layout, &vec![1e-3; n], mode));
            let d = design(&layout, &stds, mode).unwrap();
            let (k_ref, cov_ref) = dd_reference(&layout, &stds, mode);
            let tol = ROUNDING * EPS * (d.observability().condition_number + n as f64);
            let k = d.estimator().wdot_gain();
            let g = (k * &sig - &k_ref * &sig).norm() / (&k_ref * &sig).norm();
            prop_assert!(g <= tol, "{}: whitened gain off by {:e} > {:e}", mode, g, tol);
            prop_assert!(rel(d.wdot_covariance(), &cov_ref) <= 2.0 * tol);
            prop_assert!(rel(&budget::wdot_covariance(&d), &cov_ref) <= 2.0 * tol);
            prop_assert!(budget::ErrorBudget::new(&d, &Default::default()).unwrap().attains_crb);
        }
    }
}
