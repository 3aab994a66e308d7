//! The design's numerics: the estimator must not depend on
//! a common scale of the noise stds or of the positions, must be the BLUE when the stds are
//! spread over many decades, `Design::analyse` and `Design::new` must agree at the edge of
//! the rank tolerance, and sensing axes of any length must normalise.
//!
//! References are independent of the library: a double-double weighted least-squares solve
//! ([`common::dd::wls`]) for generic layouts, and for the paper's configurations, whose
//! designs are square (as many independent readings as unknowns), the equal-weight design and
//! the closed forms, since there the BLUE does not depend on the weights at all.
//!
//! Tolerances are `ROUNDING · ε · (κ + N)` with κ the reported condition number (of the
//! equilibrated geometry) and `ROUNDING` = 64; the worst ratio observed is below 1 (errors of
//! a few ε); a real defect gives errors of order one.

mod common;

use common::{EPS, Genericity, dd, dmatrix, draw, generic_layout, hcat};
use leverarm::array::{AccelArray, Accelerometer, Layout, config1, config2, tetrahedron};
use leverarm::budget::{self, BudgetInputs, ErrorBudget};
use leverarm::design::{AccelNoise, Design, DesignOptions};
use leverarm::model::Regressor;
use leverarm::solve::Config1ClosedForm;
use leverarm::solve::Mode;
use nalgebra::{DMatrix, Matrix3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Safety factor of the rounding tolerances (module docs).
const ROUNDING: f64 = 64.0;

fn design(layout: &Layout, stds: &[f64], mode: Mode) -> Design {
    Design::new(
        layout,
        &AccelNoise::PerSensor(stds.to_vec()),
        mode,
        &DesignOptions::default(),
    )
    .unwrap_or_else(|e| panic!("{mode} design of {} sensors: {e}", layout.len()))
}

/// `ROUNDING · ε · (κ + N)` for a design.
fn tolerance(d: &Design) -> f64 {
    ROUNDING * EPS * (d.observability().condition_number + d.sensors().len() as f64)
}

fn rel(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    (a - b).norm() / b.norm()
}

fn rel3(a: &Matrix3<f64>, b: &Matrix3<f64>) -> f64 {
    (a - b).norm() / b.norm()
}

/// A motion with every term of the model present.
fn motion() -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
    (
        Vector3::new(0.3, -0.2, 9.7),
        Vector3::new(1.1, -0.7, 0.4),
        Vector3::new(-2.0, 0.5, 3.0),
    )
}

/// The test layouts of a mode: presets and seeded generic layouts.
fn layouts(mode: Mode) -> Vec<Layout> {
    let mut out = vec![tetrahedron(0.1).unwrap()];
    match mode {
        Mode::GyroFree => out.push(config1(0.05).unwrap()),
        Mode::GyroAided => out.extend([config1(0.05).unwrap(), config2(0.05).unwrap()]),
        other => panic!("no layouts for {other}"),
    }
    let mut runner = common::runner();
    let strategy = generic_layout(12..=24);
    while out.len() < 8 {
        let l = draw(&strategy, &mut runner);
        if Genericity::of(&l, &vec![1.0; l.len()]).is_generic() {
            out.push(l);
        }
    }
    out
}

/// Unequal stds (a factor 3 between the extremes).
fn unequal_stds(n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| 1e-3 * (1.0 + 2.0 * i as f64 / n as f64))
        .collect()
}

#[test]
fn a_common_scale_of_every_sigma_changes_neither_gains_nor_estimate() {
    let (f, w, wd) = motion();
    for mode in [Mode::GyroFree, Mode::GyroAided] {
        for layout in layouts(mode) {
            let stds = unequal_stds(layout.len());
            let base = design(&layout, &stds, mode);
            let k = dmatrix(&base.estimator().wdot_gain());
            let a = leverarm::model::readings(&layout, &f, &w, &wd);
            let e = base.estimator().estimate(&a, &w);
            let tol = tolerance(&base);
            for s in [1e170, 1e-170, 1e100, 1e-100, 3.7e-7] {
                let scaled: Vec<f64> = stds.iter().map(|x| x * s).collect();
                let d = design(&layout, &scaled, mode);
                let what = format!("{mode}, N = {}, σ × {s:e}", layout.len());
                let gain = rel(&dmatrix(&d.estimator().wdot_gain()), &k);
                assert!(gain <= tol, "{what}: gains differ by {gain:e} > {tol:e}");
                let es = d.estimator().estimate(&a, &w);
                let err = (es.angular_acceleration - e.angular_acceleration).norm() / wd.norm();
                assert!(err <= tol, "{what}: ω̇ differs by {err:e}");
                assert!((es.angular_acceleration - wd).norm() <= 1e3 * tol * wd.norm());
                if let (Some(fs), Some(f0)) = (es.force, e.force) {
                    assert!((fs - f0).norm() <= tol * f.norm(), "{what}: f");
                }
                assert_eq!(
                    d.observability(),
                    base.observability(),
                    "{what}: the geometry decides"
                );
                // covariances scale by s² where that fits in an f64
                if (1e-100..=1e100).contains(&s) {
                    let c = d.wdot_covariance() / s / s;
                    assert!(rel3(&c, base.wdot_covariance()) <= tol, "{what}: Cov");
                    let c = budget::wdot_covariance(&d) / s / s;
                    assert!(rel3(&c, base.wdot_covariance()) <= tol, "{what}: K R Kᵀ");
                    let crb = budget::cramer_rao_bound(&d).unwrap() / s / s;
                    assert!(rel3(&crb, base.wdot_covariance()) <= 1e-6, "{what}: CRB");
                }
                let b = ErrorBudget::new(&d, &BudgetInputs::default()).unwrap();
                assert!(b.attains_crb, "{what}: attains the CRB");
            }
        }
    }
}

/// All positions times `s`.
fn scaled_positions(layout: &Layout, s: f64) -> Vec<Accelerometer> {
    layout
        .sensors()
        .iter()
        .map(|a| Accelerometer::new(a.position() * s, a.axis().into_inner()).unwrap())
        .collect()
}

#[test]
fn positions_of_any_size_design_the_same_estimator() {
    for mode in [Mode::GyroFree, Mode::GyroAided] {
        for layout in layouts(mode) {
            let stds = unequal_stds(layout.len());
            let base = design(&layout, &stds, mode);
            let k = dmatrix(&base.estimator().wdot_gain());
            let tol = tolerance(&base);
            for s in [1e200, 1e-200, 1e150, 1e-150] {
                // at 1e-200 m every pair of same-axis sensors is within SAME_POSITION_TOL
                let Ok(sl) = Layout::new(scaled_positions(&layout, s)) else {
                    assert!(s < 1e-100, "{s:e}");
                    continue;
                };
                let d = design(&sl, &stds, mode);
                let what = format!("{mode}, N = {}, l × {s:e}", layout.len());
                let gain = rel(&(dmatrix(&d.estimator().wdot_gain()) * s), &k);
                assert!(gain <= tol, "{what}: K·s differs by {gain:e}");
                let kappa = d.observability().condition_number;
                assert!((kappa / base.observability().condition_number - 1.0).abs() <= tol);
                let b = ErrorBudget::new(&d, &BudgetInputs::default()).unwrap();
                assert!(b.attains_crb, "{what}: attains the CRB");
            }
        }
    }
}

/// The reference BLUE of ω̇ (gain 3×N and covariance) by double-double WLS on the full
/// design, which has full column rank for the generic layouts used.
fn reference(layout: &Layout, stds: &[f64], mode: Mode) -> (DMatrix<f64>, Matrix3<f64>) {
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

/// Check `d` against the reference BLUE: the whitened gain `K Σ` (the norm in which gain
/// errors become estimate errors on noise), the reported covariance and `K R Kᵀ`, all
/// normwise relative, and the CRB. (Direction by direction a covariance whose variances
/// span 1e18 cannot even be stored in f64 to better than `ε λ_max / λ_min` relative.)
fn check_blue(d: &Design, k_ref: &DMatrix<f64>, cov_ref: &Matrix3<f64>, what: &str) {
    let stds = d.noise_std();
    let tol = tolerance(d);
    let sig = DMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(stds));
    let g = rel(
        &(dmatrix(&d.estimator().wdot_gain()) * &sig),
        &(k_ref * &sig),
    );
    assert!(
        g <= tol,
        "{what}: whitened gain off the BLUE by {g:e} (tol {tol:e})"
    );
    let c = rel3(d.wdot_covariance(), cov_ref);
    assert!(c <= 2.0 * tol, "{what}: reported Cov off by {c:e}");
    let c = rel3(&budget::wdot_covariance(d), cov_ref);
    assert!(c <= 2.0 * tol, "{what}: K R Kᵀ off by {c:e}");
    let b = ErrorBudget::new(d, &BudgetInputs::default()).unwrap();
    assert!(b.attains_crb, "{what}: attains the CRB");
}

#[test]
fn sigmas_spread_over_nine_decades_give_the_blue() {
    let mut rng = ChaCha8Rng::seed_from_u64(0x5eed_0007);
    for mode in [Mode::GyroFree, Mode::GyroAided] {
        for layout in layouts(mode).into_iter().filter(|l| l.len() >= 12) {
            for _ in 0..4 {
                let stds: Vec<f64> = (0..layout.len())
                    .map(|_| 10f64.powf(rng.random_range(-6.0..=3.0)))
                    .collect();
                let d = design(&layout, &stds, mode);
                let (k_ref, cov_ref) = reference(&layout, &stds, mode);
                check_blue(
                    &d,
                    &k_ref,
                    &cov_ref,
                    &format!("{mode}, N = {}", layout.len()),
                );
                // noise-free readings: the estimate is unbiased to rounding
                let (f, w, wd) = motion();
                let a = leverarm::model::readings(&layout, &f, &w, &wd);
                let e = d.estimator().angular_acceleration(&a, &w);
                assert!((e - wd).norm() <= 1e3 * tolerance(&d) * (wd.norm() + 10.0 * f.norm()));
            }
        }
    }
}

#[test]
fn far_noisier_sensors_in_the_paper_configurations_keep_the_blue() {
    // square designs: the BLUE is the same linear map whatever the weights
    let cases = [
        (config1(0.05).unwrap(), Mode::GyroFree),
        (config1(0.05).unwrap(), Mode::GyroAided),
        (config2(0.05).unwrap(), Mode::GyroAided),
    ];
    for (layout, mode) in cases {
        let equal = design(&layout, &[1e-3; 6], mode);
        let k_ref = dmatrix(&equal.estimator().wdot_gain());
        for noisy in [vec![0], vec![0, 3], vec![2, 5]] {
            for factor in [1e3, 1e6, 1e9] {
                let mut stds = vec![1e-3; 6];
                for &i in &noisy {
                    stds[i] *= factor;
                }
                let what = format!("{mode}, sensors {noisy:?} × {factor:e}");
                let d = design(&layout, &stds, mode);
                let cov_ref = {
                    let kr = DMatrix::from_fn(3, 6, |i, j| k_ref[(i, j)] * stds[j]);
                    let c = &kr * kr.transpose();
                    Matrix3::from_fn(|i, j| c[(i, j)])
                };
                check_blue(&d, &k_ref, &cov_ref, &what);
                let tol = tolerance(&d);
                assert!(
                    rel(&dmatrix(&d.estimator().wdot_gain()), &k_ref) <= tol,
                    "{what}: K"
                );
                let (f, w, wd) = motion();
                let a = leverarm::model::readings(&layout, &f, &w, &wd);
                let e = d.estimator().angular_acceleration(&a, &w);
                assert!(
                    (e - wd).norm() <= 1e3 * tol * wd.norm(),
                    "{what}: {e} vs {wd}"
                );
                if mode == Mode::GyroFree {
                    // eq. 24 on unit readings is the gain itself
                    let closed = Config1ClosedForm::<f64>::new(0.05).unwrap();
                    for j in 0..6 {
                        let mut a = [0.0; 6];
                        a[j] = 1.0;
                        let c = closed.angular_acceleration(&a);
                        let k = dmatrix(&d.estimator().wdot_gain());
                        let g = Vector3::new(k[(0, j)], k[(1, j)], k[(2, j)]);
                        assert!((g - c).norm() <= tol * c.norm().max(1.0));
                    }
                }
            }
        }
    }
}

/// Two triads at (±0.1, 0.3, 0) and a z sensor at (0, 0.3 + h, 0): ω̇ along x together with
/// f along z is seen only through the last sensor, with a lever of h. For h near 1e-9 m the
/// three rank decisions of the gyro-aided design sit at the tolerance.
fn joint_edge_layout(h: f64) -> Layout {
    let mut sensors = Vec::new();
    for x in [0.1, -0.1] {
        for u in [Vector3::x(), Vector3::y(), Vector3::z()] {
            sensors.push(Accelerometer::new(Vector3::new(x, 0.3, 0.0), u).unwrap());
        }
    }
    sensors.push(Accelerometer::new(Vector3::new(0.0, 0.3 + h, 0.0), Vector3::z()).unwrap());
    Layout::new(sensors).unwrap()
}

/// Near the rank tolerance ω̇ and f can each be observable while the joint `[F T]` is below
/// rank 6: `analyse` and `new` must give the same answer for every one of these 400 layouts
/// (identifiability includes the joint rank).
#[test]
fn analyse_and_new_agree_at_the_rank_tolerance() {
    let noise = AccelNoise::Uniform(1e-3);
    let mut identifiable = 0;
    for k in 0..400 {
        let h = 10f64.powf(-11.0 + 3.0 * k as f64 / 400.0);
        let l = joint_edge_layout(h);
        for mode in [Mode::GyroAided, Mode::GyroFree] {
            let obs = Design::analyse(&l, &noise, mode, &DesignOptions::default()).unwrap();
            let new = Design::new(&l, &noise, mode, &DesignOptions::default());
            assert_eq!(
                obs.is_identifiable(),
                new.is_ok(),
                "{mode}, h = {h:e}: analyse says {obs:?}, new {:?}",
                new.err()
            );
            identifiable += usize::from(obs.is_identifiable());
        }
    }
    // both sides of the edge are covered
    assert!(identifiable > 0 && identifiable < 400, "{identifiable}");
}

#[test]
fn axes_of_any_length_normalise() {
    let origin = Vector3::zeros();
    let a = Accelerometer::new(origin, Vector3::new(1e200, 0.0, 0.0)).unwrap();
    assert_eq!(a.axis().into_inner(), Vector3::x());
    let a = Accelerometer::new(origin, Vector3::new(-3e300, 0.0, 4e300)).unwrap();
    assert!((a.axis().into_inner() - Vector3::new(-0.6, 0.0, 0.8)).amax() <= 2.0 * EPS);
    // below MIN_AXIS_NORM as given: rejected as zero, with the true norm
    match Accelerometer::new(origin, Vector3::new(1e-200, 1e-200, 0.0)) {
        Err(e) if e.field == "axis" => {
            let norm = e.value;
            assert!((norm / 1e-200 - 2f64.sqrt()).abs() < 1e-15, "{norm:e}")
        }
        other => panic!("{other:?}"),
    }
    // every length in between normalises along the same direction
    let d = Vector3::new(0.3, -1.7, 2.9);
    let unit = d / d.norm();
    for e in (-9..=300).step_by(7) {
        let a = Accelerometer::new(origin, d * 10f64.powi(e)).unwrap();
        assert!((a.axis().into_inner() - unit).amax() <= 4.0 * EPS, "1e{e}");
    }
}
