//! Self-calibration against simulated arrays whose errors are known: the estimates fall
//! within their reported σ, the Monte Carlo spread matches the Cramér–Rao bound, and the
//! gauges come out as the only unobservable directions (`docs/calibration.md` §7).
//!
//! The truth is compared in the calibration's own gauge, computed here independently:
//! the true axes turned onto the nominal ones by least squares, then the positions moved
//! so that their centroid is the nominal one (the gyro scale is fixed by the tilt closure,
//! so the truth keeps its own).

#![cfg(all(feature = "design", feature = "sim"))]

use leverarm::array::{Accelerometer, GyroTriad, Layout};
use leverarm::calibration::{
    Calibration, CalibrationError, CalibrationLog, CalibrationOptions, RestIntervals, assess,
    calibrate,
};
use leverarm::sim::Trial;
use leverarm::sim::calibration::{ArrayErrors, ArrayTruth, CalibrationSession};
use nalgebra::{Matrix3, Rotation3, Vector3};
use rayon::prelude::*;

/// Four triads at generic points of a 4 cm box, each turned its own way, and two gyro
/// triads: no two sensing axes parallel, so nothing but the gauges is hidden.
fn board(gyros: bool) -> Layout {
    let centres = [
        Vector3::new(0.02, 0.015, -0.01),
        Vector3::new(-0.018, 0.02, 0.012),
        Vector3::new(0.01, -0.02, 0.018),
        Vector3::new(-0.015, -0.012, -0.02),
    ];
    let turns = [
        Rotation3::from_euler_angles(0.1, 0.2, 0.3),
        Rotation3::from_euler_angles(1.0, -0.4, 0.7),
        Rotation3::from_euler_angles(-0.6, 0.9, -1.2),
        Rotation3::from_euler_angles(2.0, 0.3, -0.5),
    ];
    let mut accelerometers = Vec::new();
    for (c, t) in centres.iter().zip(&turns) {
        for m in 0..3 {
            accelerometers.push(Accelerometer::new(*c, t.matrix().row(m).transpose()).unwrap());
        }
    }
    let gyros = if gyros {
        vec![
            GyroTriad::new(*turns[0].matrix()).unwrap(),
            GyroTriad::new(*turns[2].matrix()).unwrap(),
        ]
    } else {
        Vec::new()
    };
    Layout::new(accelerometers).unwrap().with_gyros(gyros)
}

/// The rotation that best turns the directions of `from` onto those of `to`.
fn procrustes(from: &[Vector3<f64>], to: &[Vector3<f64>]) -> Matrix3<f64> {
    let m = from.iter().zip(to).fold(Matrix3::zeros(), |m, (a, b)| {
        m + b.normalize() * a.normalize().transpose()
    });
    let svd = m.svd(true, true);
    let (u, vt) = (svd.u.unwrap(), svd.v_t.unwrap());
    u * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, (u * vt).determinant().signum())) * vt
}

/// The truth in the calibration's gauge.
fn in_gauge(nominal: &Layout, truth: &ArrayTruth) -> ArrayTruth {
    let axes: Vec<Vector3<f64>> = nominal
        .sensors()
        .iter()
        .map(|a| a.axis().into_inner())
        .collect();
    let q = procrustes(&truth.gains, &axes);
    let mut t = truth.clone();
    t.gains = truth.gains.iter().map(|k| q * k).collect();
    t.positions = truth.positions.iter().map(|r| q * r).collect();
    t.gyro_gains = truth.gyro_gains.iter().map(|g| g * q.transpose()).collect();
    let n = t.positions.len() as f64;
    let centroid = |v: &[Vector3<f64>]| v.iter().fold(Vector3::zeros(), |s, r| s + r) / n;
    let nominal_positions: Vec<Vector3<f64>> =
        nominal.sensors().iter().map(|a| *a.position()).collect();
    let shift = centroid(&nominal_positions) - centroid(&t.positions);
    t.positions.iter_mut().for_each(|r| *r += shift);
    t
}

/// Every estimate minus the truth over its reported σ: positions (3 each), scales, biases,
/// axis angles (over the axis σ), gyro gain entries and biases.
fn normalized_errors(cal: &Calibration, truth: &ArrayTruth) -> Vec<f64> {
    let mut z = Vec::new();
    for (i, a) in cal.layout.sensors().iter().enumerate() {
        let u = a.uncertainty().unwrap();
        let d = a.position() - truth.positions[i];
        z.extend((0..3).map(|c| d[c] / u.position_std[c]));
        z.push((a.scale() - truth.gains[i].norm()) / u.scale_std);
        z.push((a.bias() - truth.biases[i]) / u.bias_std);
        // the axis σ covers both directions across the axis, so the angle over it has a
        // mean square of one
        let angle = a.axis().cross(&truth.gains[i].normalize()).norm();
        z.push(angle / u.axis_std);
    }
    for (j, g) in cal.layout.gyros().iter().enumerate() {
        let u = g.uncertainty().unwrap();
        z.extend(
            (g.gain() - truth.gyro_gains[j])
                .component_div(&u.gain_std)
                .iter(),
        );
        z.extend(
            (g.bias() - truth.gyro_biases[j])
                .component_div(&u.bias_std)
                .iter(),
        );
    }
    z
}

fn run(
    nominal: &Layout,
    truth: &ArrayTruth,
    session: &CalibrationSession,
    trial: Trial,
) -> Calibration {
    let log = session.simulate(nominal, truth, trial).unwrap();
    calibrate(nominal, &log, &CalibrationOptions::default(), &mut |_| true).unwrap()
}

#[test]
fn recovers_a_perturbed_array_within_its_sigma() {
    let nominal = board(true);
    let truth = ArrayTruth::perturbed(&nominal, &ArrayErrors::default(), Trial::new(3, 0)).unwrap();
    let cal = run(
        &nominal,
        &truth,
        &CalibrationSession::default(),
        Trial::new(3, 0),
    );
    let z = normalized_errors(&cal, &in_gauge(&nominal, &truth));
    let mean_square = z.iter().map(|v| v * v).sum::<f64>() / z.len() as f64;
    let worst = z.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    // 126 values: their mean square is within 0.6..1.5 and none beyond 4.5σ unless the σ
    // are wrong (the chance of either otherwise is below 1e-3)
    assert!(
        (0.6..1.5).contains(&mean_square),
        "mean square of the normalized errors {mean_square}"
    );
    assert!(worst < 4.5, "largest normalized error {worst}");
    let r = &cal.report;
    assert_eq!(r.null_space.0, 7, "the seven gauges, found numerically");
    assert!(
        r.null_space.1 > 0.9999,
        "and matching the analytic ones: {}",
        r.null_space.1
    );
    assert!(r.held.is_empty(), "nothing else is hidden: {:?}", r.held);
    assert!(r.converged);
    let rms = |v: &[f64]| (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt();
    let noise = rms(&r.noise.accel_at_rest);
    assert!(
        rms(&r.residuals.rest_after) < 1.02 * noise,
        "at rest the model leaves only the noise"
    );
    assert!(
        rms(&r.residuals.rest_before) > 5.0 * noise,
        "and the nominal model much more"
    );
    assert!(rms(&r.residuals.motion_after) < 1.05 * 0.02 * 1.5);
    let median = |v: &[f64]| {
        let mut w = v.to_vec();
        w.sort_by(f64::total_cmp);
        w[w.len() / 2]
    };
    assert!(
        median(&r.closure.after) < 0.1f64.to_radians(),
        "closure {:?}",
        r.closure.after
    );
    assert!(median(&r.closure.after) < 0.5 * median(&r.closure.before));
}

#[test]
fn an_array_without_gyros_is_refused() {
    let e = calibrate(
        &board(false),
        &small_log(&board(false), &CalibrationSession::default()),
        &CalibrationOptions::default(),
        &mut |_| true,
    )
    .unwrap_err();
    assert_eq!(e, CalibrationError::NoGyro);
    assert!(e.to_string().contains("needs at least one"), "{e}");
}

/// Per kind, the mean over sensors of (Monte Carlo variance) / (mean reported variance),
/// over `trials` noise draws of one perturbed array.
fn variance_ratios(trials: usize, session: &CalibrationSession) -> [(&'static str, f64); 6] {
    let nominal = board(true);
    let truth = ArrayTruth::perturbed(&nominal, &ArrayErrors::default(), Trial::new(1, 0)).unwrap();
    let runs: Vec<Calibration> = (0..trials)
        .into_par_iter()
        .map(|t| run(&nominal, &truth, session, Trial::new(77, t as u64)))
        .collect();
    let n = runs.len() as f64;
    let sensors = nominal.sensors().len();
    let ratio = |value: &dyn Fn(&Calibration, usize) -> Vec<f64>,
                 sigma2: &dyn Fn(&Calibration, usize) -> f64| {
        let mut sum = 0.0;
        for i in 0..sensors {
            let values: Vec<Vec<f64>> = runs.iter().map(|c| value(c, i)).collect();
            let dims = values[0].len();
            let mut var = 0.0;
            for d in 0..dims {
                let mean = values.iter().map(|v| v[d]).sum::<f64>() / n;
                var += values.iter().map(|v| (v[d] - mean).powi(2)).sum::<f64>() / (n - 1.0);
            }
            let crb = runs.iter().map(|c| sigma2(c, i)).sum::<f64>() / n;
            sum += var / crb;
        }
        sum / sensors as f64
    };
    let a = |c: &Calibration, i: usize| c.layout.sensors()[i].clone();
    let u = |c: &Calibration, i: usize| *c.layout.sensors()[i].uncertainty().unwrap();
    [
        (
            "positions x",
            ratio(&|c, i| vec![a(c, i).position().x], &|c, i| {
                u(c, i).position_std.x.powi(2)
            }),
        ),
        (
            "positions y",
            ratio(&|c, i| vec![a(c, i).position().y], &|c, i| {
                u(c, i).position_std.y.powi(2)
            }),
        ),
        (
            "positions z",
            ratio(&|c, i| vec![a(c, i).position().z], &|c, i| {
                u(c, i).position_std.z.powi(2)
            }),
        ),
        (
            "axes",
            ratio(&|c, i| a(c, i).axis().iter().copied().collect(), &|c, i| {
                u(c, i).axis_std.powi(2)
            }),
        ),
        (
            "scales",
            ratio(&|c, i| vec![a(c, i).scale()], &|c, i| {
                u(c, i).scale_std.powi(2)
            }),
        ),
        (
            "biases",
            ratio(&|c, i| vec![a(c, i).bias()], &|c, i| {
                u(c, i).bias_std.powi(2)
            }),
        ),
    ]
}

#[test]
fn monte_carlo_spread_is_near_the_cramer_rao_bound() {
    // 24 trials, a shorter session: each kind's mean ratio over twelve sensors has a
    // relative std of about √(2/23)/√12 ≈ 0.09 were the sensors independent (they are
    // not quite), so 0.6..1.5 fails only for a wrong σ
    let mut session = CalibrationSession::default();
    session.motion = 10.0;
    for (kind, r) in variance_ratios(24, &session) {
        assert!(
            (0.6..1.5).contains(&r),
            "{kind}: Monte Carlo variance / Cramér–Rao bound = {r}"
        );
    }
}

/// The full check: 300 trials (about 3 minutes on 2 cores). Run with
/// `cargo test --release --all-features --test calibration_sim -- --ignored`.
#[test]
#[ignore]
fn monte_carlo_variance_within_15_percent_of_the_cramer_rao_bound() {
    for (kind, r) in variance_ratios(300, &CalibrationSession::default()) {
        println!("{kind}: Monte Carlo variance / Cramér–Rao bound = {r:.3}");
        assert!((0.85..1.15).contains(&r), "{kind}: {r}");
    }
}

fn small_log(nominal: &Layout, session: &CalibrationSession) -> CalibrationLog {
    let truth = ArrayTruth::perturbed(nominal, &ArrayErrors::default(), Trial::new(9, 0)).unwrap();
    session.simulate(nominal, &truth, Trial::new(9, 0)).unwrap()
}

#[test]
fn a_log_without_rest_is_refused_naming_what_is_missing() {
    let nominal = board(true);
    let mut session = CalibrationSession::default();
    session.poses = vec![Rotation3::identity()];
    session.rest = 0.2;
    let log = small_log(&nominal, &session);
    let e = calibrate(&nominal, &log, &CalibrationOptions::default(), &mut |_| {
        true
    })
    .unwrap_err();
    assert!(matches!(e, CalibrationError::NoRest { .. }), "{e}");
    assert!(e.to_string().contains("no interval at rest"), "{e}");
}

#[test]
fn too_few_orientations_are_refused() {
    let nominal = board(true);
    let mut session = CalibrationSession::default();
    session.poses.truncate(3);
    let log = small_log(&nominal, &session);
    let e = calibrate(&nominal, &log, &CalibrationOptions::default(), &mut |_| {
        true
    })
    .unwrap_err();
    assert!(
        matches!(
            e,
            CalibrationError::TooFewOrientations {
                orientations: 3,
                ..
            }
        ),
        "{e}"
    );
}

#[test]
fn a_log_too_short_to_excite_the_positions_is_refused() {
    let nominal = board(true);
    let mut session = CalibrationSession::default();
    session.motion = 0.5;
    let log = small_log(&nominal, &session);
    let e = calibrate(&nominal, &log, &CalibrationOptions::default(), &mut |_| {
        true
    })
    .unwrap_err();
    assert!(matches!(e, CalibrationError::NotExcited { .. }), "{e}");
    assert!(
        e.to_string()
            .contains("the log does not determine the positions"),
        "{e}"
    );
    assert!(e.to_string().contains("turn the array faster"), "{e}");
}

#[test]
fn a_log_whose_gyros_do_not_match_the_array_is_refused() {
    let nominal = board(true);
    let mut gyros = board(true).gyros().to_vec();
    gyros.pop();
    let other = board(true).with_gyros(gyros);
    let log = small_log(&other, &CalibrationSession::default());
    let e = calibrate(&nominal, &log, &CalibrationOptions::default(), &mut |_| {
        true
    })
    .unwrap_err();
    assert_eq!(
        e.to_string(),
        "gyro triads (three columns each, one triad per gyro of the layout): expected 2, got 1"
    );
}

#[test]
fn given_rest_intervals_are_used() {
    let nominal = board(true);
    let session = CalibrationSession::default();
    let log = small_log(&nominal, &session);
    let period = session.rest + session.turn;
    let intervals = (0..session.poses.len())
        .map(|p| {
            (
                p as f64 * period + 0.3,
                p as f64 * period + session.rest - 0.3,
            )
        })
        .collect();
    let mut options = CalibrationOptions::default();
    options.rest = RestIntervals::Given {
        intervals,
        pose_window: 1.0,
    };
    let cal = calibrate(&nominal, &log, &options, &mut |_| true).unwrap();
    assert_eq!(cal.report.rest.intervals.len(), session.poses.len());
    assert!(cal.report.rest.accel_threshold.is_none());
}

#[test]
fn the_caller_can_stop_it() {
    let nominal = board(true);
    let log = small_log(&nominal, &CalibrationSession::default());
    let mut calls = 0;
    let e = calibrate(&nominal, &log, &CalibrationOptions::default(), &mut |_| {
        calls += 1;
        calls < 3
    })
    .unwrap_err();
    assert_eq!(e, CalibrationError::Stopped);
}

fn median(v: &[f64]) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

#[test]
fn a_calibration_holds_on_a_log_it_was_not_fitted_to() {
    let nominal = board(true);
    let truth = ArrayTruth::perturbed(&nominal, &ArrayErrors::default(), Trial::new(3, 0)).unwrap();
    let session = CalibrationSession::default();
    let fitted = session
        .simulate(&nominal, &truth, Trial::new(3, 0))
        .unwrap();
    let options = CalibrationOptions::default();
    let cal = calibrate(&nominal, &fitted, &options, &mut |_| true).unwrap();
    // on its own log, the calibrated layout's assessment is the report's "after" (the same
    // parameters, rounded through the layout, and noise weights re-estimated from them)
    let same = assess(&cal.layout, &fitted, &options).unwrap();
    let close = |a: &[f64], b: &[f64], tol: f64| {
        a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() <= tol * y.abs())
    };
    let r = &cal.report.residuals;
    assert!(
        close(&same.rest_rms, &r.rest_after, 0.1),
        "{:?} {:?}",
        same.rest_rms,
        r.rest_after
    );
    assert!(
        close(&same.motion_rms, &r.motion_after, 0.1),
        "{:?} {:?}",
        same.motion_rms,
        r.motion_after
    );
    assert!(close(&same.closure, &cal.report.closure.after, 0.05));

    // another log of the same array: new noise, new motion
    let other = session
        .simulate(&nominal, &truth, Trial::new(4, 0))
        .unwrap();
    let before = assess(&nominal, &other, &options).unwrap();
    let after = assess(&cal.layout, &other, &options).unwrap();
    let floor = median(&after.accel_noise_at_rest);
    let (rest_before, rest_after) = (median(&before.rest_rms), median(&after.rest_rms));
    assert!(rest_before > 3.0 * floor, "{rest_before} vs noise {floor}");
    assert!(rest_after < 1.15 * floor, "{rest_after} vs noise {floor}");
    assert!(median(&after.motion_rms) < 0.5 * median(&before.motion_rms));
    assert!(median(&after.closure) < 0.5 * median(&before.closure));
    assert_eq!(after.samples.total, other.len());
}
