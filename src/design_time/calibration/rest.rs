//! Intervals at rest: found in the log, or given; and the windows the calibration fits one
//! gravity vector to.
//!
//! A sample is at rest when, over a window of [`RestDetection::window`] seconds centred on
//! it, the readings barely vary: the root-mean-square over accelerometers of their standard
//! deviation is at most the accelerometer threshold, and the same over gyro channels at most
//! the gyro threshold. Each threshold is [`RestDetection::factor`] times the log's quiet
//! level (the [`RestDetection::quiet_quantile`] quantile of the statistic over the log),
//! capped at [`RestDetection::accel_max`] and [`RestDetection::gyro_max`]. Runs at rest lose
//! [`RestDetection::margin`] seconds at each end and count when at least
//! [`RestDetection::min_duration`] seconds remain. A board held by hand drifts slowly while
//! "still", so each interval is cut into windows of at most [`RestDetection::pose_window`]
//! seconds, each with its own gravity direction (`docs/calibration.md` §3).

use super::error::CalibrationError;
use super::log::CalibrationLog;
use crate::error::{ParameterError, Requirement};

/// How the intervals at rest are found (`docs/calibration.md` §3).
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
#[non_exhaustive]
pub struct RestDetection {
    /// Length of the centred window of the statistics (s).
    pub window: f64,
    /// Threshold as a multiple of the quiet level.
    pub factor: f64,
    /// Quantile of the statistic over the log taken as its quiet level.
    pub quiet_quantile: f64,
    /// Cap on the accelerometer threshold (m/s²).
    pub accel_max: f64,
    /// Cap on the gyro threshold (rad/s).
    pub gyro_max: f64,
    /// Trimmed from each end of a run at rest (s).
    pub margin: f64,
    /// Shortest interval kept (s).
    pub min_duration: f64,
    /// Longest window fitted with one gravity vector (s).
    pub pose_window: f64,
}

impl Default for RestDetection {
    /// Window 0.5 s, factor 4 of the 10 % quantile, caps 0.5 m/s² and 0.05 rad/s, margin
    /// 0.25 s, intervals of at least 2 s, gravity windows of at most 1 s.
    fn default() -> Self {
        Self {
            window: 0.5,
            factor: 4.0,
            quiet_quantile: 0.1,
            accel_max: 0.5,
            gyro_max: 0.05,
            margin: 0.25,
            min_duration: 2.0,
            pose_window: 1.0,
        }
    }
}

impl RestDetection {
    fn validate(&self) -> Result<(), ParameterError> {
        Requirement::Positive.check("rest.window", self.window)?;
        Requirement::AtLeast(1.0).check("rest.factor", self.factor)?;
        Requirement::Between { min: 0.0, max: 1.0 }
            .check("rest.quiet_quantile", self.quiet_quantile)?;
        Requirement::Positive.check("rest.accel_max", self.accel_max)?;
        Requirement::Positive.check("rest.gyro_max", self.gyro_max)?;
        Requirement::NonNegative.check("rest.margin", self.margin)?;
        Requirement::Positive.check("rest.min_duration", self.min_duration)?;
        Requirement::Positive.check("rest.pose_window", self.pose_window)?;
        Ok(())
    }
}

/// Where the log is at rest: found by [`RestDetection`] or given as `(start, end)` times.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum RestIntervals {
    /// Found in the log.
    Detect(RestDetection),
    /// Given, in seconds of the log's time, each cut into gravity windows of at most
    /// `pose_window` seconds.
    Given {
        /// `(start, end)` of each interval (s), in order.
        intervals: Vec<(f64, f64)>,
        /// Longest window fitted with one gravity vector (s).
        pose_window: f64,
    },
}

impl Default for RestIntervals {
    fn default() -> Self {
        Self::Detect(RestDetection::default())
    }
}

/// The intervals at rest of one log, and how they were found.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
#[non_exhaustive]
pub struct RestSummary {
    /// `(start, end)` sample indices of each interval (end exclusive).
    pub intervals: Vec<(usize, usize)>,
    /// `(start, end)` times of each interval (s, of the first and last sample).
    pub times: Vec<(f64, f64)>,
    /// Accelerometer threshold used (m/s²), `None` for given intervals.
    pub accel_threshold: Option<f64>,
    /// Gyro threshold used (rad/s), `None` for given intervals or no gyros.
    pub gyro_threshold: Option<f64>,
}

/// One window at rest: its samples' count, means and sums of squared deviations.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct RestWindow {
    /// Index of its interval in [`RestSummary::intervals`].
    pub interval: usize,
    /// First sample and one past the last.
    pub range: (usize, usize),
    /// Mean accelerometer readings.
    pub accel_mean: Vec<f64>,
    /// Mean gyro readings.
    pub gyro_mean: Vec<f64>,
    /// Sums of squared deviations from the means, accelerometers then gyro channels.
    pub sum_squares: Vec<f64>,
}

impl RestWindow {
    /// Samples in the window.
    pub fn count(&self) -> usize {
        self.range.1 - self.range.0
    }
}

/// The median sample interval of a log (s).
pub(crate) fn median_interval(log: &CalibrationLog) -> f64 {
    let mut d: Vec<f64> = log.time().windows(2).map(|w| w[1] - w[0]).collect();
    d.sort_by(f64::total_cmp);
    d[d.len() / 2]
}

/// Find or check the intervals at rest of `log`.
pub(crate) fn rest_intervals(
    log: &CalibrationLog,
    how: &RestIntervals,
) -> Result<RestSummary, CalibrationError> {
    match how {
        RestIntervals::Detect(d) => detect(log, d),
        RestIntervals::Given {
            intervals,
            pose_window,
        } => {
            Requirement::Positive.check("rest.pose_window", *pose_window)?;
            given(log, intervals)
        }
    }
}

fn given(log: &CalibrationLog, intervals: &[(f64, f64)]) -> Result<RestSummary, CalibrationError> {
    let t = log.time();
    let mut out = Vec::with_capacity(intervals.len());
    for (index, &(start, end)) in intervals.iter().enumerate() {
        let bad = |why| CalibrationError::BadInterval {
            index,
            start,
            end,
            why,
        };
        if !(start.is_finite() && end.is_finite()) || end <= start {
            return Err(bad("its end must follow its start"));
        }
        let a = t.partition_point(|&x| x < start);
        let b = t.partition_point(|&x| x <= end);
        if b <= a + 1 {
            return Err(bad("it holds fewer than two samples of the log"));
        }
        if out.last().is_some_and(|&(_, prev)| a < prev) {
            return Err(bad("it overlaps the interval before it or comes before it"));
        }
        out.push((a, b));
    }
    if out.is_empty() {
        return Err(CalibrationError::NoRest {
            min_duration: 0.0,
            found: 0,
        });
    }
    Ok(summary(log, out, None, None))
}

fn summary(
    log: &CalibrationLog,
    intervals: Vec<(usize, usize)>,
    accel_threshold: Option<f64>,
    gyro_threshold: Option<f64>,
) -> RestSummary {
    let t = log.time();
    RestSummary {
        times: intervals.iter().map(|&(a, b)| (t[a], t[b - 1])).collect(),
        intervals,
        accel_threshold,
        gyro_threshold,
    }
}

/// The root-mean-square over channels of each channel's standard deviation over the
/// centred window of `half` samples each side, for every sample (prefix sums: linear in the
/// log's length).
fn activity(
    samples: usize,
    channels: usize,
    half: usize,
    value: impl Fn(usize, usize) -> f64,
) -> Vec<f64> {
    let mut sum = vec![0.0; (samples + 1) * channels];
    let mut sq = vec![0.0; (samples + 1) * channels];
    // each channel is centred on its first value, so that the sums of squares do not
    // cancel for readings with a large mean (gravity)
    let offset: Vec<f64> = (0..channels).map(|c| value(0, c)).collect();
    for s in 0..samples {
        for c in 0..channels {
            let x = value(s, c) - offset[c];
            sum[(s + 1) * channels + c] = sum[s * channels + c] + x;
            sq[(s + 1) * channels + c] = sq[s * channels + c] + x * x;
        }
    }
    (0..samples)
        .map(|s| {
            let a = s.saturating_sub(half);
            let b = (s + half + 1).min(samples);
            let n = (b - a) as f64;
            let mut total = 0.0;
            for c in 0..channels {
                let m = (sum[b * channels + c] - sum[a * channels + c]) / n;
                let v = (sq[b * channels + c] - sq[a * channels + c]) / n - m * m;
                total += v.max(0.0);
            }
            (total / channels as f64).sqrt()
        })
        .collect()
}

fn quantile(values: &[f64], q: f64) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

fn detect(log: &CalibrationLog, d: &RestDetection) -> Result<RestSummary, CalibrationError> {
    d.validate()?;
    let dt = median_interval(log);
    let half = ((d.window / dt / 2.0).round() as usize).max(1);
    let n = log.len();
    let acc = activity(n, log.accels(), half, |s, c| log.accel(s)[c]);
    let accel_threshold = (d.factor * quantile(&acc, d.quiet_quantile)).min(d.accel_max);
    let (gyr, gyro_threshold) = if log.gyros() > 0 {
        let g = activity(n, 3 * log.gyros(), half, |s, c| log.gyro(s)[c]);
        let th = (d.factor * quantile(&g, d.quiet_quantile)).min(d.gyro_max);
        (Some(g), Some(th))
    } else {
        (None, None)
    };
    let at_rest = |s: usize| {
        acc[s] <= accel_threshold
            && match (&gyr, gyro_threshold) {
                (Some(g), Some(th)) => g[s] <= th,
                _ => true,
            }
    };
    let margin = (d.margin / dt).round() as usize;
    let min_len = (d.min_duration / dt).ceil() as usize;
    let mut intervals = Vec::new();
    let mut short = 0;
    let mut s = 0;
    while s < n {
        if !at_rest(s) {
            s += 1;
            continue;
        }
        let start = s;
        while s < n && at_rest(s) {
            s += 1;
        }
        let (a, b) = (start + margin, s.saturating_sub(margin));
        if b > a && b - a >= min_len.max(2) {
            intervals.push((a, b));
        } else {
            short += 1;
        }
    }
    if intervals.is_empty() {
        return Err(CalibrationError::NoRest {
            min_duration: d.min_duration,
            found: short,
        });
    }
    Ok(summary(
        log,
        intervals,
        Some(accel_threshold),
        gyro_threshold,
    ))
}

/// Cut each interval into windows of at most `pose_window` seconds (nearly equal lengths)
/// and gather their statistics.
pub(crate) fn rest_windows(
    log: &CalibrationLog,
    rest: &RestSummary,
    pose_window: f64,
) -> Vec<RestWindow> {
    let dt = median_interval(log);
    let per = ((pose_window / dt).floor() as usize).max(2);
    let mut out = Vec::new();
    for (interval, &(a, b)) in rest.intervals.iter().enumerate() {
        let len = b - a;
        let pieces = len.div_ceil(per).max(1);
        for p in 0..pieces {
            let s0 = a + p * len / pieces;
            let s1 = a + (p + 1) * len / pieces;
            if s1 - s0 >= 2 {
                out.push(window(log, interval, s0, s1));
            }
        }
    }
    out
}

fn window(log: &CalibrationLog, interval: usize, s0: usize, s1: usize) -> RestWindow {
    let n = (s1 - s0) as f64;
    let na = log.accels();
    let ng = 3 * log.gyros();
    let mut accel_mean = vec![0.0; na];
    let mut gyro_mean = vec![0.0; ng];
    for s in s0..s1 {
        for (m, x) in accel_mean.iter_mut().zip(log.accel(s)) {
            *m += x;
        }
        for (m, x) in gyro_mean.iter_mut().zip(log.gyro(s)) {
            *m += x;
        }
    }
    accel_mean.iter_mut().for_each(|m| *m /= n);
    gyro_mean.iter_mut().for_each(|m| *m /= n);
    let mut sum_squares = vec![0.0; na + ng];
    for s in s0..s1 {
        for (c, (x, m)) in log.accel(s).iter().zip(&accel_mean).enumerate() {
            sum_squares[c] += (x - m) * (x - m);
        }
        for (c, (x, m)) in log.gyro(s).iter().zip(&gyro_mean).enumerate() {
            sum_squares[na + c] += (x - m) * (x - m);
        }
    }
    RestWindow {
        interval,
        range: (s0, s1),
        accel_mean,
        gyro_mean,
        sum_squares,
    }
}

/// The white-noise standard deviation of every channel at rest, pooled over the windows
/// (accelerometers then gyro channels).
pub(crate) fn noise_at_rest(windows: &[RestWindow], channels: usize) -> Vec<f64> {
    let dof: f64 = windows.iter().map(|w| (w.count() - 1) as f64).sum();
    (0..channels)
        .map(|c| (windows.iter().map(|w| w.sum_squares[c]).sum::<f64>() / dof).sqrt())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One accelerometer and one gyro at 100 Hz: still for 5 s, shaken for 1 s, still 5 s.
    fn log() -> CalibrationLog {
        let n = 1100;
        let time: Vec<f64> = (0..n).map(|s| s as f64 * 0.01).collect();
        let noise = |s: usize| ((s * 7919) % 101) as f64 / 101.0 - 0.5;
        let moving = |s: usize| (500..600).contains(&s);
        let accel = (0..n)
            .map(|s| {
                9.8 + 0.01 * noise(s)
                    + if moving(s) {
                        3.0 * (s as f64).sin()
                    } else {
                        0.0
                    }
            })
            .collect();
        let gyro = (0..n)
            .flat_map(|s| {
                let w = if moving(s) {
                    2.0 * (s as f64 * 0.3).cos()
                } else {
                    0.0
                };
                [0.001 * noise(s + 1), w, 0.001 * noise(s + 2)]
            })
            .collect();
        CalibrationLog::new(time, accel, gyro, 1, 1).unwrap()
    }

    #[test]
    fn finds_the_two_still_stretches() {
        let log = log();
        let r = rest_intervals(&log, &RestIntervals::default()).unwrap();
        assert_eq!(r.intervals.len(), 2, "{:?}", r.intervals);
        // the centred 0.5 s window sees the motion 25 samples early and late, and the
        // 0.25 s margin trims 25 more at each end of a run
        let (a, b) = r.intervals[0];
        assert!(a <= 30 && (445..=455).contains(&b), "{a}..{b}");
        let (a, b) = r.intervals[1];
        assert!((645..=655).contains(&a) && b >= 1070, "{a}..{b}");
        let w = rest_windows(&log, &r, 1.0);
        assert!(w.iter().all(|w| w.count() <= 100 && w.count() >= 2));
        let covered: usize = w.iter().map(RestWindow::count).sum();
        let total: usize = r.intervals.iter().map(|(a, b)| b - a).sum();
        assert_eq!(covered, total);
        let sigma = noise_at_rest(&w, 4);
        assert!(sigma[0] > 0.002 && sigma[0] < 0.004, "{sigma:?}");
    }

    #[test]
    fn given_intervals_are_checked() {
        let log = log();
        let ok = RestIntervals::Given {
            intervals: vec![(0.0, 4.0), (6.5, 10.0)],
            pose_window: 1.0,
        };
        let r = rest_intervals(&log, &ok).unwrap();
        assert_eq!(r.intervals, vec![(0, 401), (650, 1001)]);
        let bad = RestIntervals::Given {
            intervals: vec![(5.0, 4.0)],
            pose_window: 1.0,
        };
        let e = rest_intervals(&log, &bad).unwrap_err();
        assert!(
            e.to_string().starts_with("interval at rest 1 (5 s to 4 s)"),
            "{e}"
        );
        let outside = RestIntervals::Given {
            intervals: vec![(100.0, 200.0)],
            pose_window: 1.0,
        };
        assert!(rest_intervals(&log, &outside).is_err());
    }

    #[test]
    fn a_log_in_motion_has_no_rest() {
        let n = 1000;
        let time: Vec<f64> = (0..n).map(|s| s as f64 * 0.01).collect();
        let accel = (0..n).map(|s| 9.8 + 3.0 * (s as f64 * 0.2).sin()).collect();
        let gyro = (0..n)
            .flat_map(|s| [(s as f64 * 0.1).sin(), 0.5, 0.0])
            .collect();
        let log = CalibrationLog::new(time, accel, gyro, 1, 1).unwrap();
        let e = rest_intervals(&log, &RestIntervals::default()).unwrap_err();
        assert!(matches!(e, CalibrationError::NoRest { .. }), "{e}");
    }
}
