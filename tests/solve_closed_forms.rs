//! Property tests of the solvers against the truth: the closed forms (eq. 24, 26) equal the
//! general solver and the simulated truth, and random layouts recover noise-free motion.
//!
//! All proptests run from a fixed seed ([`common::config`]); degenerate draws (near-singular
//! geometry, by an independent nalgebra check with 1000× the library's rank tolerance) are
//! skipped with `prop_assume!`; tolerances are those of `tests/common/solve.rs`.

mod common;

use common::solve::*;
use common::*;
use leverarm::array::{AccelArray, config1, config2, tetrahedron};
use leverarm::solve::Mode;
use leverarm::solve::{AngularAccelSolver, Config1ClosedForm, Config2ClosedForm};
use proptest::prelude::*;

// ---------------------------------------------------------------------------------------
// Closed forms = general solver = simulated truth.
// ---------------------------------------------------------------------------------------

proptest! {
    #![proptest_config(config(256))]

    /// Eq. 24 (configuration 1, gyro-free) = `Design::gyro_free` = the forward model's ω̇,
    /// for random l, motions and (unequal) noise weights. Config 1 has exactly as many
    /// readings as independent unknowns (rank [F C T] = 6 with rank [F C] = 3), so the
    /// BLUE is the same linear map whatever the weights; checked on arbitrary readings too.
    /// Eq. 24 ignores the gyro.
    #[test]
    fn config1_closed_form_equals_general_solver_and_truth(
        l in arm(),
        m in motion(),
        stds in proptest::collection::vec(noise_std(), 6..=6),
        arbitrary in arbitrary_readings(6),
        gyro in vector_up_to(MAX_RATE),
    ) {
        let layout = config1(l).unwrap();
        let d = design(&layout, &stds, Mode::GyroFree).unwrap();
        let est = d.estimator();
        let closed = Config1ClosedForm::<f64>::new(l).unwrap();
        let a: [f64; 6] = m.readings(&layout).try_into().unwrap();
        let tol = tolerance(&d, &model_magnitudes(&layout, &m), &m.omega).0;
        let cf = closed.angular_acceleration(&a);
        close("eq.24 vs truth", &cf, &m.omega_dot, &tol)?;
        close("solver vs truth", &est.angular_acceleration(&a, &m.omega), &m.omega_dot, &tol)?;
        prop_assert_eq!(closed.solve(&a, &gyro), cf);
        prop_assert_eq!(est.angular_acceleration(&a, &gyro), est.angular_acceleration(&a, &m.omega));

        let arb: [f64; 6] = arbitrary.clone().try_into().unwrap();
        let tol = tolerance(&d, &magnitudes(&arbitrary), &gyro).0;
        close(
            "eq.24 vs solver, arbitrary readings",
            &closed.angular_acceleration(&arb),
            &est.angular_acceleration(&arbitrary, &gyro),
            &tol,
        )?;
    }

    /// Corrected eq. 26 (configuration 2, gyro-aided) = `Design::gyro_aided` = truth, for ω̇
    /// and f, random l, motions and weights; `[F T]` is square and invertible so the WLS map
    /// is weight-independent: checked on arbitrary readings and gyro rates as well.
    #[test]
    fn config2_closed_form_equals_general_solver_and_truth(
        l in arm(),
        m in motion(),
        stds in proptest::collection::vec(noise_std(), 6..=6),
        arbitrary in arbitrary_readings(6),
        gyro in vector_up_to(MAX_RATE),
    ) {
        let layout = config2(l).unwrap();
        prop_assert!(design(&layout, &stds, Mode::GyroFree).is_err());
        let d = design(&layout, &stds, Mode::GyroAided).unwrap();
        let est = d.estimator();
        let closed = Config2ClosedForm::<f64>::new(l).unwrap();
        let a: [f64; 6] = m.readings(&layout).try_into().unwrap();
        let (tw, tf) = tolerance(&d, &model_magnitudes(&layout, &m), &m.omega);
        let tf = tf.unwrap();
        let e = est.estimate(&a, &m.omega);
        close("eq.26 ω̇ vs truth", &closed.angular_acceleration(&a, &m.omega), &m.omega_dot, &tw)?;
        close("eq.26 f vs truth", &closed.force(&a), &m.f, &tf)?;
        close("solver ω̇ vs truth", &e.angular_acceleration, &m.omega_dot, &tw)?;
        close("solver f vs truth", &e.force.unwrap(), &m.f, &tf)?;
        prop_assert_eq!(closed.solve(&a, &m.omega), closed.angular_acceleration(&a, &m.omega));

        let arb: [f64; 6] = arbitrary.clone().try_into().unwrap();
        let (tw, tf) = tolerance(&d, &magnitudes(&arbitrary), &gyro);
        let e = est.estimate(&arbitrary, &gyro);
        close("eq.26 vs solver ω̇", &closed.angular_acceleration(&arb, &gyro), &e.angular_acceleration, &tw)?;
        close("eq.26 vs solver f", &closed.force(&arb), &e.force.unwrap(), &tf.unwrap())?;
    }

    /// The general solver on configuration 1 used gyro-aided agrees with truth too (ω̇ and f),
    /// and with eq. 24 on ω̇ for consistent readings.
    #[test]
    fn config1_gyro_aided_agrees_with_eq24(l in arm(), m in motion()) {
        let layout = config1(l).unwrap();
        let stds = vec![1e-3; 6];
        let d = design(&layout, &stds, Mode::GyroAided).unwrap();
        let est = d.estimator();
        let a: [f64; 6] = m.readings(&layout).try_into().unwrap();
        let (tw, tf) = tolerance(&d, &model_magnitudes(&layout, &m), &m.omega);
        let e = est.estimate(&a, &m.omega);
        close("aided ω̇ vs truth", &e.angular_acceleration, &m.omega_dot, &tw)?;
        close("aided f vs truth", &e.force.unwrap(), &m.f, &tf.unwrap())?;
        let cf = Config1ClosedForm::<f64>::new(l).unwrap().angular_acceleration(&a);
        close("aided vs eq.24", &e.angular_acceleration, &cf, &(tw * 2.0))?;
        // eq. 24's combinations cancel every centripetal product, so the gyro-aided solution
        // on config 1 does not depend on the gyro at all: K C = 0
        let kc = est.wdot_centripetal_gain();
        let gains = est.wdot_gain();
        prop_assert!(kc.amax() <= 1e3 * EPS * gains.amax() * l, "K C = {kc}");
    }
}

// ---------------------------------------------------------------------------------------
// Random layouts recover ω̇ (and f) from noise-free readings.
// ---------------------------------------------------------------------------------------

proptest! {
    #![proptest_config(config(256))]

    /// N = 6–40 random sensors with unequal weights: ω̇ and f (gyro-aided) and, for N ≥ 12,
    /// ω̇ gyro-free, equal the forward model's truth.
    #[test]
    fn random_layouts_recover_noise_free_motion(
        (layout, stds) in layout_with_noise(6..=40),
        m in motion(),
    ) {
        prop_assume!(Genericity::of(&layout, &stds).is_generic());
        if layout.len() >= 12 {
            prop_assert!(analyse(&layout, &stds, Mode::GyroFree).is_identifiable());
        }
        check_recovery(&layout, &stds, &m)?;
    }

    /// The tetrahedron preset recovers the motion in both modes at any size.
    #[test]
    fn tetrahedron_recovers_noise_free_motion(l in arm(), m in motion()) {
        let layout = tetrahedron(l).unwrap();
        prop_assert!(analyse(&layout, &[1e-3; 12], Mode::GyroFree).is_identifiable());
        check_recovery(&layout, &[1e-3; 12], &m)?;
    }
}
