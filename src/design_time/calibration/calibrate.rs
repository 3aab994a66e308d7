//! The calibration, start to finish.

use super::closure::{closure_angles, fit_rate_scale, transitions};
use super::covariance::{covariance, gauge_conditions};
use super::error::CalibrationError;
use super::init::{check_orientations, gyro_biases, procrustes, relative_gyro_gains, rest_gains};
use super::log::CalibrationLog;
use super::nominal;
use super::normal::reduced_normal;
use super::params::Params;
use super::problem::{Nuisances, Problem, solve_all};
use super::report::{
    Calibration, CalibrationReport, Closure, Gauge, Noise, Residuals, SampleCounts,
};
use super::residuals::{motion_sigma, moving_rms, rest_rms};
use super::rest::{RestIntervals, noise_at_rest, rest_intervals, rest_windows};
use super::solver::{Stage, iterate};
use super::subspace::{Tolerances, gauge_check, split};
use super::sufficiency::{describe_held, findings};
use crate::array::{AccelUncertainty, Accelerometer, GyroTriad, GyroUncertainty, Layout};
use crate::error::{ParameterError, Requirement};
use faer::Mat;
use nalgebra::{Matrix3, Vector3};

/// Standard gravity (m/s²), the default of [`CalibrationOptions::gravity`].
pub const STANDARD_GRAVITY: f64 = 9.806_65;

/// Rates below this (rad/s) barely excite the positions; see
/// [`CalibrationOptions::min_moving`].
pub const EXCITING_RATE: f64 = 1.0;

/// How a calibration runs.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct CalibrationOptions {
    /// Local gravity (m/s²): the magnitude of the specific force at rest. The common scale
    /// of all accelerometers is relative to it (the two cannot be told apart).
    pub gravity: f64,
    /// Where the log is at rest.
    pub rest: RestIntervals,
    /// The units in which a direction counts as determined.
    pub tolerances: Tolerances,
    /// Longest gap between two intervals at rest whose rotation the gyros' closure uses (s).
    pub max_transition: f64,
    /// Fewest moving samples turning faster than [`EXCITING_RATE`] a calibration accepts.
    pub min_moving: usize,
}

impl Default for CalibrationOptions {
    /// Standard gravity, detected rest, default tolerances, transitions of at most 10 s,
    /// at least 200 exciting samples.
    fn default() -> Self {
        Self {
            gravity: STANDARD_GRAVITY,
            rest: RestIntervals::default(),
            tolerances: Tolerances::default(),
            max_transition: 10.0,
            min_moving: 200,
        }
    }
}

impl CalibrationOptions {
    pub(super) fn validate(&self) -> Result<(), ParameterError> {
        Requirement::Positive.check("gravity", self.gravity)?;
        Requirement::Positive.check("max_transition", self.max_transition)?;
        self.tolerances.validate()
    }
}

/// Build the problem: rest windows, moving samples, noise at rest.
pub(super) fn problem<'a>(
    layout: &Layout,
    log: &'a CalibrationLog,
    options: &CalibrationOptions,
) -> Result<(Problem<'a>, super::rest::RestSummary), CalibrationError> {
    if log.accels() != layout.sensors().len() {
        return Err(CalibrationError::Shape {
            what: "accelerometer columns (one per accelerometer of the layout)",
            expected: layout.sensors().len(),
            got: log.accels(),
        });
    }
    if log.gyros() != layout.gyros().len() {
        return Err(CalibrationError::Shape {
            what: "gyro triads (three columns each, one triad per gyro of the layout)",
            expected: layout.gyros().len(),
            got: log.gyros(),
        });
    }
    let rest = rest_intervals(log, &options.rest)?;
    let pose_window = match &options.rest {
        RestIntervals::Detect(d) => d.pose_window,
        RestIntervals::Given { pose_window, .. } => *pose_window,
    };
    let windows = rest_windows(log, &rest, pose_window);
    let channels = log.accels() + 3 * log.gyros();
    let sigma_rest: Vec<f64> = noise_at_rest(&windows, channels)
        .into_iter()
        .map(|s| s.max(1e-12))
        .collect();
    let mut in_rest = vec![false; log.len()];
    for w in &windows {
        in_rest[w.range.0..w.range.1]
            .iter_mut()
            .for_each(|x| *x = true);
    }
    let moving = (0..log.len()).filter(|&s| !in_rest[s]).collect();
    let pr = Problem {
        log,
        windows,
        moving,
        accel_range: layout
            .sensors()
            .iter()
            .map(|a| a.range().unwrap_or(f64::INFINITY))
            .collect(),
        gyro_range: layout
            .gyros()
            .iter()
            .map(|g| g.range().unwrap_or(f64::INFINITY))
            .collect(),
        gravity: options.gravity,
        sigma_motion: sigma_rest.clone(),
        sigma_rest,
    };
    Ok((pr, rest))
}

/// The starting point: gyro biases and gains at rest, relative gyro gains, the nuisances,
/// and the noise in motion they leave.
fn start(
    nominal: &Params,
    pr: &mut Problem,
    min_moving: usize,
) -> Result<(Params, Nuisances), CalibrationError> {
    let mut p = nominal.clone();
    gyro_biases(&mut p, pr);
    check_orientations(&p, pr)?;
    rest_gains(&mut p, pr, nominal);
    relative_gyro_gains(&mut p, pr);
    let x = solve_all(&p, pr, None);
    let exciting = x
        .moving
        .iter()
        .flatten()
        .filter(|x| super::forward::rate(x).norm() > EXCITING_RATE)
        .count();
    if exciting < min_moving {
        return Err(CalibrationError::TooLittleMotion {
            moving: exciting,
            rate: EXCITING_RATE,
            needed: min_moving,
        });
    }
    pr.sigma_motion = motion_sigma(&p, pr, &x);
    let x = solve_all(&p, pr, Some(&x));
    Ok((p, x))
}

/// Turn, scale and move the solution into its final gauge (an exact change of
/// description: the cost does not change), returning the closure's scale and its std.
fn fix_gauges(
    p: Params,
    pr: &Problem,
    x: &Nuisances,
    nominal: &Params,
    trs: &[super::closure::Transition],
) -> (Params, f64, f64) {
    let q = procrustes(&p.k, &nominal.k);
    let mut p = p.rotated(&q);
    let xr = Nuisances {
        window_force: x.window_force.iter().map(|f| q * f).collect(),
        moving: x.moving.clone(),
    };
    let (scale, scale_std) = if p.gyros() > 0 {
        match fit_rate_scale(&p, pr, &xr, trs) {
            // rates times s: gains divided by s, positions by s²
            Some((s, sd)) => (1.0 / s, sd),
            None => (nominal.gyro_scale() / p.gyro_scale(), 0.0),
        }
    } else {
        (nominal.spread() / p.spread(), 0.0)
    };
    p = p.scaled(scale);
    p = p.translated(&(nominal.centroid() - p.centroid()));
    (p, scale, scale_std)
}

/// Calibrate the array `layout` (its nominal geometry, or an earlier calibration to start
/// from) from its own `log` (`docs/calibration.md`): the calibrated layout, whose
/// accelerometers and gyro triads carry their scales, biases, gains and the σ of each, and
/// the report.
///
/// `progress` hears of every stage and step; returning `false` stops the calibration with
/// [`CalibrationError::Stopped`].
///
/// # Errors
/// A [`CalibrationError`] naming what is missing or wrong: a log that does not fit the
/// array, no interval at rest, too few orientations at rest, too little motion, a bad
/// option, or an iteration that diverged.
pub fn calibrate(
    layout: &Layout,
    log: &CalibrationLog,
    options: &CalibrationOptions,
    progress: &mut dyn FnMut(Stage) -> bool,
) -> Result<Calibration, CalibrationError> {
    options.validate()?;
    nominal::check(layout)?;
    let p0 = nominal::params(layout);
    let (mut pr, rest) = problem(layout, log, options)?;
    if !progress(Stage::Start) {
        return Err(CalibrationError::Stopped);
    }
    let (p, x) = start(&p0, &mut pr, options.min_moving)?;
    let tol = &options.tolerances;
    let second = iterate(p, &mut pr, x, tol, progress)?;
    let (iterations, converged) = (second.iterations, second.converged);
    if !progress(Stage::Finish) {
        return Err(CalibrationError::Stopped);
    }
    let trs = transitions(&pr, &rest, options.max_transition);
    let (p, gyro_scale, gyro_scale_std) =
        fix_gauges(second.params, &pr, &second.nuisances, &p0, &trs);
    let x = solve_all(&p, &pr, Some(&second.nuisances));

    let normal = reduced_normal(&p, &pr, &x);
    let sp = split(&p, &normal.s, tol).ok_or(CalibrationError::Diverged(
        "eigen-decomposition of the information",
    ))?;
    let conditions = gauge_conditions(&p, &p0.k);
    // the scale's variance in log λ: λ = 1/s, so σ(log λ) = σ(s)/s
    let scale_var = (gyro_scale_std * gyro_scale).powi(2);
    let cov = covariance(&p, &normal.s, &sp, &conditions, scale_var)
        .ok_or(CalibrationError::Diverged("inverse of the information"))?;
    let x0 = solve_all(&p0, &pr, None);
    let residuals = Residuals {
        rest_before: rest_rms(&p0, &pr, &x0),
        rest_after: rest_rms(&p, &pr, &x),
        motion_before: moving_rms(&p0, &pr, &x0),
        motion_after: moving_rms(&p, &pr, &x),
    };
    let closure = Closure {
        before: closure_angles(&p0, &pr, &x0, &trs),
        after: closure_angles(&p, &pr, &x, &trs),
        gyro_scale,
        gyro_scale_std: gyro_scale_std * gyro_scale * gyro_scale,
    };
    let gauges = gauge_words(&p, !trs.is_empty() && gyro_scale_std > 0.0);
    let null_space = gauge_check(&p, &normal.s, tol).unwrap_or((0, 0.0));
    let held = describe_held(&p, &pr, &normal.s, &sp);
    if let Some(h) = held.iter().find(|h| h.motion_would_fix) {
        return Err(CalibrationError::NotExcited {
            what: h.description.clone(),
            remedy: h.remedy.clone(),
        });
    }
    let found = findings(&p, &pr, &normal.s, &conditions, &cov, tol);
    let clipped = count_clipped(&pr);
    let report = CalibrationReport {
        samples: SampleCounts {
            total: log.len(),
            at_rest: pr.windows.iter().map(|w| w.count()).sum(),
            windows: pr.windows.len(),
            moving: x.moving.iter().filter(|m| m.is_some()).count(),
            moving_dropped: x.moving.iter().filter(|m| m.is_none()).count(),
            clipped,
        },
        rest,
        residuals,
        noise: noise_report(&pr),
        closure,
        gauges,
        null_space,
        held,
        findings: found,
        iterations,
        converged,
    };
    assemble(layout, &p, &pr, &cov, report)
}

fn noise_report(pr: &Problem) -> Noise {
    let n = pr.accels();
    let triads = |v: &[f64]| {
        (0..pr.gyro_range.len())
            .map(|j| Vector3::from_fn(|m, _| v[n + 3 * j + m]))
            .collect()
    };
    Noise {
        accel_at_rest: pr.sigma_rest[..n].to_vec(),
        accel_in_motion: pr.sigma_motion[..n].to_vec(),
        gyro_at_rest: triads(&pr.sigma_rest),
        gyro_in_motion: triads(&pr.sigma_motion),
    }
}

pub(super) fn count_clipped(pr: &Problem) -> usize {
    let mut n = 0;
    for s in 0..pr.log.len() {
        n += pr
            .log
            .accel(s)
            .iter()
            .enumerate()
            .filter(|(i, y)| !pr.accel_valid(*i, **y))
            .count();
        n += pr
            .log
            .gyro(s)
            .iter()
            .enumerate()
            .filter(|(ch, g)| !pr.gyro_valid(*ch, **g))
            .count();
    }
    n
}

fn gauge_words(p: &Params, by_closure: bool) -> Vec<Gauge> {
    let mut g = vec![
        Gauge {
            freedom: "translation",
            fixed_by: "the centroid of the positions is the nominal one".into(),
        },
        Gauge {
            freedom: "rotation",
            fixed_by: "the sensing axes are turned onto the nominal ones (least squares)".into(),
        },
    ];
    g.push(Gauge {
        freedom: "scale",
        fixed_by: if p.gyros() == 0 {
            "the positions' spread about their centroid is the nominal one (no gyros)".into()
        } else if by_closure {
            "the gyros' rotation between poses at rest matches the turn of gravity (tilt closure)"
                .into()
        } else {
            "the gyro gains keep their nominal scale (no transition between poses to close)".into()
        },
    });
    g
}

fn block_std(cov: &Mat<f64>, o: usize, n: usize) -> Vec<f64> {
    (0..n)
        .map(|c| cov[(o + c, o + c)].max(0.0).sqrt())
        .collect()
}

/// The calibrated layout: each sensor with its parameters, its noise at rest and the σ of
/// its calibration.
fn assemble(
    nominal: &Layout,
    p: &Params,
    pr: &Problem,
    cov: &Mat<f64>,
    report: CalibrationReport,
) -> Result<Calibration, CalibrationError> {
    let n = p.accels();
    let invalid = |what: String| CalibrationError::Invalid(what);
    let mut sensors = Vec::with_capacity(n);
    for i in 0..n {
        let o = Params::accel_base(i);
        let s = p.k[i].norm();
        let u = p.k[i] / s;
        let ck = Matrix3::from_fn(|a, b| cov[(o + a, o + b)]);
        let proj = Matrix3::identity() - u * u.transpose();
        let axis_var = (proj * ck * proj).trace() / (s * s);
        let r = block_std(cov, o + 4, 3);
        let uncertainty = AccelUncertainty {
            position_std: Vector3::new(r[0], r[1], r[2]),
            axis_std: axis_var.max(0.0).sqrt(),
            scale_std: (u.transpose() * ck * u)[(0, 0)].max(0.0).sqrt(),
            bias_std: cov[(o + 3, o + 3)].max(0.0).sqrt(),
        };
        let mut a = Accelerometer::new(p.r[i], u)
            .and_then(|a| a.with_noise_std(pr.sigma_rest[i] / s))
            .and_then(|a| a.with_calibration(s, p.b[i]))
            .and_then(|a| a.with_uncertainty(uncertainty))
            .map_err(|e| invalid(format!("a{}: {e}", i + 1)))?;
        if let Some(range) = nominal.sensors()[i].range() {
            a = a
                .with_range(range)
                .map_err(|e| invalid(format!("a{}: {e}", i + 1)))?;
        }
        sensors.push(a);
    }
    let mut gyros = Vec::with_capacity(p.gyros());
    for (j, nominal_gyro) in nominal.gyros().iter().enumerate() {
        let o = Params::gyro_base(n, j);
        let g = block_std(cov, o, 12);
        let noise = (0..3)
            .map(|m| pr.sigma_rest[n + 3 * j + m].powi(2))
            .sum::<f64>()
            / 3.0;
        let mut t = GyroTriad::new(*nominal_gyro.axes().matrix())
            .and_then(|t| t.with_calibration(p.g[j], p.c[j]))
            .and_then(|t| t.with_noise_std(noise.sqrt()))
            .and_then(|t| {
                t.with_uncertainty(GyroUncertainty {
                    gain_std: Matrix3::from_row_slice(&g[..9]),
                    bias_std: Vector3::new(g[9], g[10], g[11]),
                })
            })
            .map_err(|e| invalid(format!("g{}: {e}", j + 1)))?;
        if let Some(range) = nominal_gyro.range() {
            t = t
                .with_range(range)
                .map_err(|e| invalid(format!("g{}: {e}", j + 1)))?;
        }
        gyros.push(t);
    }
    let layout = Layout::new(sensors)
        .map_err(|e| invalid(format!("{e}")))?
        .with_gyros(gyros);
    Ok(Calibration { layout, report })
}
