//! The figures of one calibration judged on one log: the static residual over the noise
//! floor, the tilt closure, the residual in motion against the nominal model's (from the
//! library's [`assess`](leverarm::calibration::assess)), and ω̇ at rest against its budget;
//! and the spread of the positions over the logs against their reported σ
//! (`docs/calibration.md` §9).

use crate::error::MimuError;
use leverarm::array::Layout;
use leverarm::budget::wdot_covariance;
use leverarm::calibration::{Assessment, CalibrationLog, RestSummary};
use leverarm::correction::{DynAccelCorrection, DynGyroCombination};
use leverarm::design::{AccelNoise, Design};
use nalgebra::Vector3;
use serde::Serialize;

/// Root mean square of the finite values (NaN when there are none).
pub fn rms(v: &[f64]) -> f64 {
    let (ss, n) = v
        .iter()
        .filter(|x| x.is_finite())
        .fold((0.0, 0usize), |(s, n), x| (s + x * x, n + 1));
    if n == 0 {
        f64::NAN
    } else {
        (ss / n as f64).sqrt()
    }
}

/// The median of the finite values (NaN when there are none).
pub fn median(v: &[f64]) -> f64 {
    let mut s: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if s.is_empty() {
        return f64::NAN;
    }
    s.sort_by(f64::total_cmp);
    let n = s.len();
    if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    }
}

/// ω̇ at rest from the calibrated array against its budget.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WdotAtRest {
    /// Samples at rest used.
    pub samples: usize,
    /// RMS of each axis of ω̇ over them (rad/s²).
    pub rms: [f64; 3],
    /// The design's σ of each axis from the library's budget (rad/s²).
    pub budget_std: [f64; 3],
    /// `rms / budget_std` per axis.
    pub ratio: [f64; 3],
}

/// ω̇ over the samples at rest of `log` from the calibrated `layout`: a gyro-aided
/// [`Design`] of the layout weighted by its sensors' own `noise_std`, the readings corrected
/// by [`DynAccelCorrection`], ω from [`DynGyroCombination`]; against the σ of
/// [`wdot_covariance`].
///
/// # Errors
/// A [`MimuError`] when the library cannot design the estimator or combine the gyros.
pub fn wdot_at_rest(
    layout: &Layout,
    log: &CalibrationLog,
    rest: &RestSummary,
) -> Result<WdotAtRest, MimuError> {
    let design = Design::gyro_aided(layout, &AccelNoise::FromLayout)?;
    let cov = wdot_covariance(&design);
    let correction = DynAccelCorrection::from_layout(layout);
    let gyros = DynGyroCombination::from_layout(layout)?;
    let estimator = design.estimator();
    let mut ss = Vector3::zeros();
    let mut n = 0usize;
    let mut readings = vec![0.0; log.accels()];
    let mut triads = vec![[0.0; 3]; log.gyros()];
    for &(a, b) in &rest.intervals {
        for s in a..b {
            readings.copy_from_slice(log.accel(s));
            correction.correct(&mut readings);
            for (t, g) in triads.iter_mut().zip(log.gyro(s).chunks_exact(3)) {
                *t = [g[0], g[1], g[2]];
            }
            let Some(w) = gyros.rate(&triads) else {
                continue;
            };
            let wd = estimator.angular_acceleration(&readings, &w);
            ss += wd.component_mul(&wd);
            n += 1;
        }
    }
    if n == 0 {
        return Err(MimuError::compute("no sample at rest to estimate ω̇ on"));
    }
    let r = (ss / n as f64).map(f64::sqrt);
    let sd = Vector3::from_fn(|k, _| cov[(k, k)].sqrt());
    Ok(WdotAtRest {
        samples: n,
        rms: r.into(),
        budget_std: sd.into(),
        ratio: r.component_div(&sd).into(),
    })
}

/// One calibration judged on one log.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Judged {
    /// The log calibrated on.
    pub calibrated_on: String,
    /// The log judged on.
    pub judged_on: String,
    /// RMS over accelerometers of the residual at rest (m/s²).
    pub rest_rms: f64,
    /// RMS over accelerometers of the log's white noise at rest (m/s²).
    pub noise_floor: f64,
    /// `rest_rms / noise_floor`.
    pub static_ratio: f64,
    /// Median tilt closure over the transitions (degrees).
    pub closure_median_deg: f64,
    /// Transitions closed.
    pub transitions: usize,
    /// RMS over accelerometers of the residual in motion (m/s²).
    pub motion_rms: f64,
    /// The same with the nominal layout (m/s²).
    pub motion_rms_nominal: f64,
    /// `motion_rms / motion_rms_nominal`.
    pub motion_ratio: f64,
    /// ω̇ at rest against its budget.
    pub wdot: WdotAtRest,
}

/// Judge `layout` (calibrated on `calibrated_on`) on a log from the library's assessments
/// of it and of the nominal layout.
///
/// # Errors
/// As [`wdot_at_rest`].
pub fn judge(
    calibrated_on: &str,
    judged_on: &str,
    layout: &Layout,
    log: &CalibrationLog,
    assessment: &Assessment,
    nominal: &Assessment,
) -> Result<Judged, MimuError> {
    let rest_rms = rms(&assessment.rest_rms);
    let noise_floor = rms(&assessment.accel_noise_at_rest);
    let motion_rms = rms(&assessment.motion_rms);
    let motion_rms_nominal = rms(&nominal.motion_rms);
    let closure: Vec<f64> = assessment.closure.iter().map(|c| c.to_degrees()).collect();
    Ok(Judged {
        calibrated_on: calibrated_on.to_owned(),
        judged_on: judged_on.to_owned(),
        rest_rms,
        noise_floor,
        static_ratio: rest_rms / noise_floor,
        closure_median_deg: median(&closure),
        transitions: closure.len(),
        motion_rms,
        motion_rms_nominal,
        motion_ratio: motion_rms / motion_rms_nominal,
        wdot: wdot_at_rest(layout, log, &assessment.rest)?,
    })
}

/// The spread of the positions found on several logs, against their reported σ.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PositionSpread {
    /// Per accelerometer, the std over the logs of each coordinate (m).
    pub std: Vec<[f64; 3]>,
    /// Per accelerometer, the RMS over the logs of the reported `position_std` (m).
    pub reported: Vec<[f64; 3]>,
    /// RMS over accelerometers and coordinates of `std` (m), the coordinates the
    /// calibration held at their nominal values (reported σ 0 on every log) left out.
    pub spread_rms: f64,
    /// RMS over the same of `reported` (m).
    pub reported_rms: f64,
    /// `spread_rms / reported_rms`.
    pub ratio: f64,
    /// Coordinates held (reported σ 0).
    pub held: usize,
}

/// The spread of the positions of the calibrated `layouts` (one per log, same sensors).
pub fn position_spread(layouts: &[&Layout]) -> PositionSpread {
    let n = layouts[0].sensors().len();
    let m = layouts.len() as f64;
    let (mut std, mut reported) = (Vec::with_capacity(n), Vec::with_capacity(n));
    let (mut s_sd, mut s_rep, mut count, mut held) = (0.0, 0.0, 0usize, 0usize);
    for i in 0..n {
        let p: Vec<Vector3<f64>> = layouts.iter().map(|l| *l.sensors()[i].position()).collect();
        let mean = p.iter().sum::<Vector3<f64>>() / m;
        let sd = p
            .iter()
            .map(|q| (q - mean).component_mul(&(q - mean)))
            .sum::<Vector3<f64>>()
            .map(|v| (v / (m - 1.0)).sqrt());
        let rep = layouts
            .iter()
            .map(|l| {
                let u = l.sensors()[i].uncertainty().map(|u| u.position_std);
                let u = u.unwrap_or_else(|| Vector3::repeat(f64::NAN));
                u.component_mul(&u)
            })
            .sum::<Vector3<f64>>()
            .map(|v| (v / m).sqrt());
        for k in 0..3 {
            if rep[k] > 0.0 {
                s_sd += sd[k] * sd[k];
                s_rep += rep[k] * rep[k];
                count += 1;
            } else {
                held += 1;
            }
        }
        std.push(sd.into());
        reported.push(rep.into());
    }
    let c = count.max(1) as f64;
    let (spread_rms, reported_rms) = ((s_sd / c).sqrt(), (s_rep / c).sqrt());
    PositionSpread {
        std,
        reported,
        spread_rms,
        reported_rms,
        ratio: spread_rms / reported_rms,
        held,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rms_and_median_skip_what_is_not_finite() {
        assert_eq!(rms(&[3.0, f64::NAN, 4.0]), (12.5f64).sqrt());
        assert!(rms(&[f64::NAN]).is_nan());
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), 2.5);
    }
}
