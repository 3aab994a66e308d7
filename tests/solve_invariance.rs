//! Property tests of the solvers' invariances: a joint rotation of layout and motion rotates
//! the estimates and the covariances, and the covariance scales as the inverse square of
//! the layout's size.
//!
//! All proptests run from a fixed seed ([`common::config`]); degenerate draws (near-singular
//! geometry, by an independent nalgebra check with 1000× the library's rank tolerance) are
//! skipped with `prop_assume!`; tolerances are those of `tests/common/solve.rs`.

mod common;

use common::solve::*;
use common::*;
use leverarm::array::{AccelArray, Accelerometer, Layout, config1, config2, tetrahedron};
use leverarm::budget;
use leverarm::solve::Mode;
use nalgebra::{DMatrix, DVector, Rotation3, Vector3};
use proptest::prelude::*;

// ---------------------------------------------------------------------------------------
// Rotation equivariance; 1/l² scaling.
// ---------------------------------------------------------------------------------------

/// Check `est_rot(A, Rω) = R est(A, ω)` for arbitrary readings, and the forward model
/// version: readings are invariant under a joint rotation of layout and motion.
fn check_rotation(
    layout: &Layout,
    stds: &[f64],
    mode: Mode,
    r: &Rotation3<f64>,
    m: &Motion,
    arbitrary: &[f64],
) -> Result<(), TestCaseError> {
    let rotated = layout.rotated(r);
    let d = design(layout, stds, mode).unwrap();
    let dr = design(&rotated, stds, mode).unwrap();
    let (o, or) = (d.observability(), dr.observability());
    // κ is frame-invariant in both modes: gyro-free it is that of the whitened projected T,
    // whose singular values a rotation keeps; gyro-aided the blocks of [F T] are scaled by
    // their Frobenius norms, which a rotation keeps (`gyro_aided_condition_number_is_frame_invariant`)
    let kappa = o.condition_number.max(or.condition_number);
    prop_assert!(
        (or.condition_number - o.condition_number).abs() <= 1e-9 * kappa,
        "κ {} vs {}",
        or.condition_number,
        o.condition_number
    );
    prop_assert_eq!(or.nuisance_rank, o.nuisance_rank);
    let n = layout.len() as f64;

    // forward model: a scalar reading does not depend on the frame it is computed in
    let a = m.readings(layout);
    let ar = m.rotated(r).readings(&rotated);
    let mag = model_magnitudes(layout, m);
    for ((x, y), s) in a.iter().zip(&ar).zip(&mag) {
        prop_assert!((x - y).abs() <= 64.0 * EPS * s, "reading {x} vs {y}");
    }
    let e = d.estimator().estimate(&a, &m.omega);
    let er = dr.estimator().estimate(&ar, &(r * m.omega));
    let (tw, tf) = tolerance(&d, &mag, &m.omega);
    close(
        "rotated ω̇ (model)",
        &er.angular_acceleration,
        &(r * m.omega_dot),
        &tw,
    )?;
    close(
        "R ω̇ (model)",
        &(r * e.angular_acceleration),
        &(r * m.omega_dot),
        &tw,
    )?;
    if let (Some(fr), Some(tf)) = (er.force, tf) {
        close("rotated f (model)", &fr, &(r * m.f), &tf)?;
    }

    // arbitrary readings: the two linear maps are R-conjugate (two designs, twice the error)
    let e = d.estimator().estimate(arbitrary, &m.omega);
    let er = dr.estimator().estimate(arbitrary, &(r * m.omega));
    let (tw, tf) = tolerance(&d, &magnitudes(arbitrary), &m.omega);
    close(
        "rotated ω̇ (arbitrary)",
        &er.angular_acceleration,
        &(r * e.angular_acceleration),
        &(tw * 2.0),
    )?;
    if mode == Mode::GyroAided {
        close(
            "rotated f (arbitrary)",
            &er.force.unwrap(),
            &(r * e.force.unwrap()),
            &(tf.unwrap() * 2.0),
        )?;
    }

    // covariances rotate as R Cov Rᵀ; the gyro sensitivity as R G Rᵀ at R ω
    let rm = r.matrix();
    // a covariance is K̃ K̃ᵀ: twice the gains' relative error
    let kf = condition(&d).max(condition(&dr));
    let ctol = 2.0 * ROUNDING * EPS * (kf + n);
    let c = budget::wdot_covariance(&d);
    let cr = budget::wdot_covariance(&dr);
    prop_assert!(
        rel(&cr, &(rm * c * rm.transpose())) <= ctol,
        "Cov: {:e}",
        rel(&cr, &(rm * c * rm.transpose()))
    );
    prop_assert!(
        rel(
            dr.wdot_covariance(),
            &(rm * d.wdot_covariance() * rm.transpose())
        ) <= ctol
    );
    if mode == Mode::GyroAided {
        let f = d.force_covariance().unwrap();
        let fr = dr.force_covariance().unwrap();
        prop_assert!(rel(fr, &(rm * f * rm.transpose())) <= ctol);
        let g = budget::gyro_sensitivity(&d, &m.omega);
        let gr = budget::gyro_sensitivity(&dr, &(r * m.omega));
        let gtol = ROUNDING * EPS * (kf + n) * gyro_scale(&d, &m.omega);
        prop_assert!(
            (gr - rm * g * rm.transpose()).norm() <= 2.0 * gtol,
            "G: {:e} > {:e}",
            (gr - rm * g * rm.transpose()).norm(),
            gtol
        );
    }
    Ok(())
}

proptest! {
    #![proptest_config(config(128))]

    /// Rotating layout and motion together rotates ω̇ (and f): estimates on the rotated
    /// layout are R times the originals, covariances R Cov Rᵀ, condition numbers equal.
    #[test]
    fn joint_rotation_rotates_estimates_and_covariances(
        (layout, stds) in layout_with_noise(6..=40),
        r in rotation(),
        m in motion(),
        arbitrary in arbitrary_readings(40),
    ) {
        prop_assume!(Genericity::of(&layout, &stds).is_generic());
        let a = &arbitrary[..layout.len()];
        check_rotation(&layout, &stds, Mode::GyroAided, &r, &m, a)?;
        if layout.len() >= 12 {
            check_rotation(&layout, &stds, Mode::GyroFree, &r, &m, a)?;
        }
    }

    /// The same for the presets (config 1 gyro-free and aided, config 2 aided, tetrahedron
    /// both).
    #[test]
    fn joint_rotation_of_presets(
        l in arm(),
        r in rotation(),
        m in motion(),
        arbitrary in arbitrary_readings(12),
    ) {
        for (layout, mode) in [
            (config1(l).unwrap(), Mode::GyroFree),
            (config1(l).unwrap(), Mode::GyroAided),
            (config2(l).unwrap(), Mode::GyroAided),
            (tetrahedron(l).unwrap(), Mode::GyroFree),
            (tetrahedron(l).unwrap(), Mode::GyroAided),
        ] {
            let stds = vec![1e-3; layout.len()];
            check_rotation(&layout, &stds, mode, &r, &m, &arbitrary[..layout.len()])?;
        }
    }
}

/// All positions times `s`.
fn scaled(layout: &Layout, s: f64) -> Layout {
    Layout::new(
        layout
            .sensors()
            .iter()
            .map(|a| Accelerometer::new(a.position() * s, a.axis().into_inner()).unwrap())
            .collect(),
    )
    .unwrap()
}

fn check_scaling(
    layout: &Layout,
    stds: &[f64],
    mode: Mode,
    s: f64,
    omega: &Vector3<f64>,
) -> Result<(), TestCaseError> {
    let d = design(layout, stds, mode).unwrap();
    let ds = design(&scaled(layout, s), stds, mode).unwrap();
    let kappa = d.observability().condition_number;
    let kf = condition(&d).max(condition(&ds));
    let tol = 2.0 * ROUNDING * EPS * (kf + layout.len() as f64);
    // the equilibrated design is unchanged by the scaling, so is its condition number
    prop_assert!((ds.observability().condition_number - kappa).abs() <= 1e-9 * kappa);
    let c = budget::wdot_covariance(&d);
    let cs = budget::wdot_covariance(&ds);
    prop_assert!(
        rel(&(cs * (s * s)), &c) <= tol,
        "{mode}: Cov·s² vs Cov: {:e}",
        rel(&(cs * (s * s)), &c)
    );
    prop_assert!(rel(&(ds.wdot_covariance() * (s * s)), d.wdot_covariance()) <= tol);
    // the Cramér–Rao bound goes through the Fisher information MᵀM, which squares κ
    let crb = budget::cramer_rao_bound(&d).unwrap();
    let crbs = budget::cramer_rao_bound(&ds).unwrap();
    let crb_tol = CRB_ROUNDING * EPS * (kf + layout.len() as f64).powi(2);
    prop_assert!(
        rel(&(crbs * (s * s)), &crb) <= crb_tol,
        "CRB: {:e}",
        rel(&(crbs * (s * s)), &crb)
    );
    // the ω̇ gains scale as 1/s (compared whitened, K diag(σ), where the design's error is
    // uniform)
    let sig = DMatrix::from_diagonal(&DVector::from_column_slice(stds));
    let k = d.estimator().wdot_gain() * &sig;
    let ks = ds.estimator().wdot_gain() * &sig;
    prop_assert!((ks * s - &k).norm() <= tol * k.norm());
    if mode == Mode::GyroAided {
        // f does not depend on the size of the array
        let f = d.force_covariance().unwrap();
        let fs = ds.force_covariance().unwrap();
        prop_assert!(rel(fs, f) <= tol, "force Cov: {:e}", rel(fs, f));
        // and neither does ∂ω̂̇/∂ω: K ∝ 1/s, J ∝ s
        let g = budget::gyro_sensitivity(&d, omega);
        let gs = budget::gyro_sensitivity(&ds, omega);
        let gtol = 2.0 * ROUNDING * EPS * (kf + layout.len() as f64) * gyro_scale(&d, omega);
        prop_assert!(
            (gs - g).norm() <= gtol,
            "G: {:e} > {:e}",
            (gs - g).norm(),
            gtol
        );
    }
    Ok(())
}

proptest! {
    #![proptest_config(config(128))]

    /// Scaling every position by s divides the ω̇ covariance (and the CRB) by s² in both
    /// modes; the force covariance and the gyro sensitivity do not change.
    #[test]
    fn covariance_scales_as_inverse_square_of_size(
        (layout, stds) in layout_with_noise(6..=40),
        s in 0.1f64..=10.0,
        omega in vector_up_to(MAX_RATE),
    ) {
        prop_assume!(Genericity::of(&layout, &stds).is_generic());
        check_scaling(&layout, &stds, Mode::GyroAided, s, &omega)?;
        if layout.len() >= 12 {
            check_scaling(&layout, &stds, Mode::GyroFree, s, &omega)?;
        }
    }

    /// The presets: config 1 and the tetrahedron gyro-free, config 2 gyro-aided, by
    /// changing l (eq. 25: each config-1 variance is σ²/(2l²)).
    #[test]
    fn preset_covariance_scales_as_inverse_square_of_arm(l in arm(), s in 0.1f64..=10.0) {
        let omega = Vector3::new(0.3, -1.0, 2.0);
        check_scaling(&config1(l).unwrap(), &[1e-3; 6], Mode::GyroFree, s, &omega)?;
        check_scaling(&config2(l).unwrap(), &[1e-3; 6], Mode::GyroAided, s, &omega)?;
        check_scaling(&tetrahedron(l).unwrap(), &[1e-3; 12], Mode::GyroFree, s, &omega)?;
        let d = design(&config1(l).unwrap(), &[1e-3; 6], Mode::GyroFree).unwrap();
        let c = budget::wdot_covariance(&d);
        for k in 0..3 {
            prop_assert!((c[(k, k)] / (1e-6 / (2.0 * l * l)) - 1.0).abs() < 1e-12);
        }
    }
}
