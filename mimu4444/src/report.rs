//! What a run writes besides the logs and layouts: `summary.json` (every number, [`Summary`]),
//! `report.md` (the tables and the diagnosis in words) and the figures
//! (`mimu4444/README.md`).

use crate::diagnosis::Diagnosis;
use crate::error::MimuError;
use crate::evaluate::{Judged, PositionSpread, median, rms};
use crate::logs::ReadStats;
use crate::run::Results;
use leverarm::calibration::Calibration;
use leverarm_tools::plot::{Axis, GREY, INK, Legend, Mark, PALETTE, Panel, Series, render};
use leverarm_tools::staging::{StageError, Staging};
use serde::Serialize;
use std::fmt::Write as _;

/// The targets: static residual over the noise floor at most this (median).
pub const STATIC_TARGET: f64 = 1.1;
/// Tilt closure median at most this (degrees).
pub const CLOSURE_TARGET_DEG: f64 = 0.1;
/// Residual in motion over the nominal model's at most this.
pub const MOTION_TARGET: f64 = 0.5;
/// ω̇ at rest RMS over its budget σ within this range.
pub const WDOT_TARGET: (f64, f64) = (0.7, 1.5);
/// Spread of the positions over the logs at most this (m).
pub const SPREAD_TARGET: f64 = 0.2e-3;
/// The reported `position_std` within this factor of the spread.
pub const SIGMA_FACTOR: f64 = 2.0;

/// One log's calibration, in the summary.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CalibrationRun {
    /// The log.
    pub log: String,
    /// Wall-clock time of the library's `calibrate` (s).
    pub seconds: f64,
    /// Levenberg–Marquardt iterations, and whether it converged.
    pub iterations: usize,
    /// Converged.
    pub converged: bool,
    /// Intervals at rest found, and the thresholds (m/s², rad/s).
    pub rest_intervals: usize,
    /// Accelerometer threshold of the rest detection (m/s²).
    pub accel_threshold: Option<f64>,
    /// Gyro threshold (rad/s).
    pub gyro_threshold: Option<f64>,
    /// Dimension of the numerical null space, and its smallest cosine with the gauges.
    pub null_space: (usize, f64),
    /// Directions held at their nominal values.
    pub held: usize,
    /// In-sample RMS residual at rest, nominal and calibrated (m/s²).
    pub rest_rms: [f64; 2],
    /// In-sample RMS residual in motion, nominal and calibrated (m/s²).
    pub motion_rms: [f64; 2],
    /// In-sample closure median, nominal and calibrated (degrees).
    pub closure_median_deg: [f64; 2],
    /// The closure's factor on the gyro gains and its σ.
    pub gyro_scale: [f64; 2],
}

impl CalibrationRun {
    /// The summary of `cal`, calibrated on `log` in `seconds`.
    pub fn of(log: &str, cal: &Calibration, seconds: f64) -> Self {
        let r = &cal.report;
        let deg = |v: &[f64]| median(&v.iter().map(|x| x.to_degrees()).collect::<Vec<_>>());
        Self {
            log: log.to_owned(),
            seconds,
            iterations: r.iterations,
            converged: r.converged,
            rest_intervals: r.rest.intervals.len(),
            accel_threshold: r.rest.accel_threshold,
            gyro_threshold: r.rest.gyro_threshold,
            null_space: r.null_space,
            held: r.held.len(),
            rest_rms: [rms(&r.residuals.rest_before), rms(&r.residuals.rest_after)],
            motion_rms: [
                rms(&r.residuals.motion_before),
                rms(&r.residuals.motion_after),
            ],
            closure_median_deg: [deg(&r.closure.before), deg(&r.closure.after)],
            gyro_scale: [r.closure.gyro_scale, r.closure.gyro_scale_std],
        }
    }
}

/// One calibration's figures on the other logs: medians over them.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Targets {
    /// The log calibrated on.
    pub calibrated_on: String,
    /// Static residual over the noise floor.
    pub static_ratio: f64,
    /// Tilt closure (degrees).
    pub closure_median_deg: f64,
    /// Residual in motion over the nominal model's.
    pub motion_ratio: f64,
    /// ω̇ at rest RMS over the budget σ, per axis.
    pub wdot_ratio: [f64; 3],
}

impl Targets {
    /// The medians over the logs other than `log` of its calibration's figures.
    pub fn of(log: &str, judged: &[Judged]) -> Self {
        let others: Vec<&Judged> = judged
            .iter()
            .filter(|j| j.calibrated_on == log && j.judged_on != log)
            .collect();
        let med =
            |f: &dyn Fn(&Judged) -> f64| median(&others.iter().map(|j| f(j)).collect::<Vec<_>>());
        Self {
            calibrated_on: log.to_owned(),
            static_ratio: med(&|j| j.static_ratio),
            closure_median_deg: med(&|j| j.closure_median_deg),
            motion_ratio: med(&|j| j.motion_ratio),
            wdot_ratio: core::array::from_fn(|k| med(&|j| j.wdot.ratio[k])),
        }
    }
}

/// Every number of a run (`summary.json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// What reading each log found.
    pub reads: Vec<ReadStats>,
    /// Each log's calibration.
    pub calibrations: Vec<CalibrationRun>,
    /// Each calibration judged on each log (in-sample included).
    pub cross_validation: Vec<Judged>,
    /// Per calibration, the medians over the other logs.
    pub targets: Vec<Targets>,
    /// The positions' spread over the logs.
    pub positions: PositionSpread,
    /// The diagnosis per log.
    pub diagnosis: Vec<Diagnosis>,
    /// Wall-clock time of the run (s).
    pub elapsed_s: f64,
}

impl Summary {
    /// The median over calibrations of a target.
    pub fn overall(&self, f: impl Fn(&Targets) -> f64) -> f64 {
        median(&self.targets.iter().map(f).collect::<Vec<_>>())
    }
}

fn stage(e: StageError) -> MimuError {
    MimuError::Write {
        path: e.path,
        source: e.source,
    }
}

fn yes(ok: bool) -> &'static str {
    if ok { "met" } else { "not met" }
}

/// Write `summary.json`, `report.md` and the figures.
///
/// # Errors
/// A [`MimuError`] if a file cannot be written or a figure drawn.
pub fn write(summary: &Summary, results: &Results, staging: &mut Staging) -> Result<(), MimuError> {
    let mut json = leverarm_tools::json::pretty(summary)?;
    json.push('\n');
    staging.write("summary.json", &json).map_err(stage)?;
    staging
        .write("report.md", &markdown(summary))
        .map_err(stage)?;
    staging
        .write("residuals.svg", &residual_figure(results)?)
        .map_err(stage)?;
    staging
        .write("positions.svg", &position_figure(results)?)
        .map_err(stage)?;
    staging
        .write("wdot_rest.svg", &wdot_figure(summary)?)
        .map_err(stage)?;
    staging
        .write("closure.svg", &closure_figure(summary)?)
        .map_err(stage)?;
    staging
        .write("delays.svg", &delay_figure(summary)?)
        .map_err(stage)?;
    Ok(())
}

fn f(x: f64, digits: usize) -> String {
    if x.is_finite() {
        format!("{x:.digits$}")
    } else {
        "–".into()
    }
}

/// The report in words and tables.
pub fn markdown(s: &Summary) -> String {
    let mut m = String::new();
    let _ = writeln!(m, "# The MIMU4444 logs, calibrated\n");
    let _ = writeln!(
        m,
        "Written by `leverarm-mimu4444` in {:.0} s. Every number is computed by this run; \
         `summary.json` holds them all. The method is `docs/calibration.md`.\n",
        s.elapsed_s
    );
    let _ = writeln!(m, "## The logs\n");
    let _ = writeln!(
        m,
        "| log | packets | skipped bytes | trailing bytes | counter gaps | duration (s) | interval (ms) |"
    );
    let _ = writeln!(m, "|---|---|---|---|---|---|---|");
    for r in &s.reads {
        let _ = writeln!(
            m,
            "| {} | {} | {} | {} | {} | {:.1} | {:.2} |",
            r.name,
            r.packets,
            r.skipped,
            r.trailing,
            r.counter_gaps,
            r.duration,
            r.median_interval * 1e3
        );
    }
    let _ = writeln!(m, "\n## Each log calibrated on itself\n");
    let _ = writeln!(
        m,
        "| log | time (s) | iterations | rest intervals | null space | held | rest RMS nominal → calibrated (m/s²) | motion RMS (m/s²) | closure median (°) |"
    );
    let _ = writeln!(m, "|---|---|---|---|---|---|---|---|---|");
    for c in &s.calibrations {
        let _ = writeln!(
            m,
            "| {} | {:.1} | {}{} | {} | {} ({}) | {} | {} → {} | {} → {} | {} → {} |",
            c.log,
            c.seconds,
            c.iterations,
            if c.converged { "" } else { " (not converged)" },
            c.rest_intervals,
            c.null_space.0,
            f(c.null_space.1, 6),
            c.held,
            f(c.rest_rms[0], 3),
            f(c.rest_rms[1], 3),
            f(c.motion_rms[0], 3),
            f(c.motion_rms[1], 3),
            f(c.closure_median_deg[0], 2),
            f(c.closure_median_deg[1], 2),
        );
    }
    let _ = writeln!(
        m,
        "\n## Cross-validation: calibrated on one log, judged on the other three\n"
    );
    let _ = writeln!(
        m,
        "Medians over the three other logs. Targets: static ≤ {STATIC_TARGET}x the noise floor, closure ≤ {CLOSURE_TARGET_DEG}°, motion ≤ {MOTION_TARGET}x the nominal model's, ω̇ at rest {}–{} of its budget σ.\n",
        WDOT_TARGET.0, WDOT_TARGET.1
    );
    let _ = writeln!(
        m,
        "| calibrated on | static / noise floor | closure median (°) | motion / nominal | ω̇ at rest / σ (x, y, z) |"
    );
    let _ = writeln!(m, "|---|---|---|---|---|");
    for t in &s.targets {
        let _ = writeln!(
            m,
            "| {} | {} | {} | {} | {}, {}, {} |",
            t.calibrated_on,
            f(t.static_ratio, 3),
            f(t.closure_median_deg, 3),
            f(t.motion_ratio, 3),
            f(t.wdot_ratio[0], 2),
            f(t.wdot_ratio[1], 2),
            f(t.wdot_ratio[2], 2)
        );
    }
    let st = s.overall(|t| t.static_ratio);
    let cl = s.overall(|t| t.closure_median_deg);
    let mo = s.overall(|t| t.motion_ratio);
    let wd = median(
        &s.targets
            .iter()
            .flat_map(|t| t.wdot_ratio)
            .collect::<Vec<_>>(),
    );
    let p = &s.positions;
    let _ = writeln!(
        m,
        "\nOver the four calibrations (medians): static {} ({}), closure {}° ({}), motion {} ({}), ω̇ at rest {} ({}).\n",
        f(st, 3),
        yes(st <= STATIC_TARGET),
        f(cl, 3),
        yes(cl <= CLOSURE_TARGET_DEG),
        f(mo, 3),
        yes(mo <= MOTION_TARGET),
        f(wd, 2),
        yes(wd >= WDOT_TARGET.0 && wd <= WDOT_TARGET.1)
    );
    let _ = writeln!(m, "Every pair:\n");
    let _ = writeln!(
        m,
        "| calibrated on | judged on | rest RMS (m/s²) | noise floor (m/s²) | static ratio | closure (°) | transitions | motion RMS (m/s²) | nominal (m/s²) | ω̇ RMS (rad/s²) | ω̇ σ (rad/s²) |"
    );
    let _ = writeln!(m, "|---|---|---|---|---|---|---|---|---|---|---|");
    for j in &s.cross_validation {
        let _ = writeln!(
            m,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {}, {}, {} | {}, {}, {} |",
            j.calibrated_on,
            j.judged_on,
            f(j.rest_rms, 4),
            f(j.noise_floor, 4),
            f(j.static_ratio, 3),
            f(j.closure_median_deg, 3),
            j.transitions,
            f(j.motion_rms, 3),
            f(j.motion_rms_nominal, 3),
            f(j.wdot.rms[0], 2),
            f(j.wdot.rms[1], 2),
            f(j.wdot.rms[2], 2),
            f(j.wdot.budget_std[0], 2),
            f(j.wdot.budget_std[1], 2),
            f(j.wdot.budget_std[2], 2)
        );
    }
    let _ = writeln!(m, "\n## The positions over the four logs\n");
    let _ = writeln!(
        m,
        "The std over the four logs of each coordinate, RMS over the 24 accelerometers: {} mm \
         (target ≤ {} mm: {}); the reported `position_std`, RMS over the same: {} mm; their \
         ratio {} (target: within {SIGMA_FACTOR}x: {}). Coordinates with a reported σ of 0 \
         (held at nominal): {}.\n",
        f(p.spread_rms * 1e3, 3),
        SPREAD_TARGET * 1e3,
        yes(p.spread_rms <= SPREAD_TARGET),
        f(p.reported_rms * 1e3, 3),
        f(p.ratio, 2),
        yes(p.ratio <= SIGMA_FACTOR && p.ratio >= 1.0 / SIGMA_FACTOR),
        p.held
    );
    let _ = writeln!(m, "| sensor | std x, y, z (mm) | reported σ x, y, z (mm) |");
    let _ = writeln!(m, "|---|---|---|");
    for (i, (sd, rep)) in p.std.iter().zip(&p.reported).enumerate() {
        let _ = writeln!(
            m,
            "| a{} | {}, {}, {} | {}, {}, {} |",
            i + 1,
            f(sd[0] * 1e3, 3),
            f(sd[1] * 1e3, 3),
            f(sd[2] * 1e3, 3),
            f(rep[0] * 1e3, 3),
            f(rep[1] * 1e3, 3),
            f(rep[2] * 1e3, 3)
        );
    }
    m.push_str(&diagnosis_markdown(&s.diagnosis));
    m.push_str(&bounds_markdown(s));
    m
}

fn diagnosis_markdown(ds: &[Diagnosis]) -> String {
    let mut m = String::new();
    let _ = writeln!(m, "\n## The residual in motion, diagnosed\n");
    let _ = writeln!(
        m,
        "Each log with its own calibration, over the moving samples with every gyro channel in \
         range; the baseline fits f and ω̇ per sample by unweighted least squares (so its RMS \
         differs a little from the library's weighted figure above). Each row is the RMS left \
         after fitting that effect on top of the calibration, and the share of the baseline's \
         residual energy it removes.\n"
    );
    let mut head = "| effect | parameters |".to_owned();
    let mut rule = "|---|---|".to_owned();
    for d in ds {
        let _ = write!(head, " {} (m/s², share) |", d.log);
        rule.push_str("---|");
    }
    let _ = writeln!(m, "{head}\n{rule}");
    let mut row = "| baseline (calibrated) | – |".to_owned();
    for d in ds {
        let _ = write!(row, " {} |", f(d.base_rms, 3));
    }
    let _ = writeln!(m, "{row}");
    if let Some(first) = ds.first() {
        for (k, e) in first.effects.iter().enumerate() {
            let mut row = format!("| {} | {} |", e.effect, e.parameters);
            for d in ds {
                let x = &d.effects[k];
                let _ = write!(row, " {} ({}%) |", f(x.rms, 3), f(100.0 * x.explained, 1));
            }
            let _ = writeln!(m, "{row}");
        }
        let mut row = "| per-sample jerk nuisance, gyro-derived delays (samples with large ω̇) | 3 per sample |".to_owned();
        for d in ds {
            let a = &d.asynchrony;
            let _ = write!(
                row,
                " {} → {} ({}%) |",
                f(a.jerk_base_rms, 3),
                f(a.jerk_rms, 3),
                f(100.0 * a.jerk_explained, 1)
            );
        }
        let _ = writeln!(m, "{row}");
        let mut row = "| control: the delays shuffled in time | 3 per sample |".to_owned();
        for d in ds {
            let _ = write!(row, " {} |", f(d.asynchrony.jerk_shuffled_rms, 3));
        }
        let _ = writeln!(m, "{row}");
        let mut row = "| control: random per-chip weights | 3 per sample |".to_owned();
        for d in ds {
            let _ = write!(row, " {} |", f(d.asynchrony.jerk_random_rms, 3));
        }
        let _ = writeln!(m, "{row}");
    }
    let _ = writeln!(
        m,
        "\n**Clipping.** Residual on the moving samples with a clipped gyro channel (ω from the channels in range) against the others:\n"
    );
    for d in ds {
        let _ = writeln!(
            m,
            "- {}: {} samples clipped, {} m/s² against {} m/s² on {} samples in range.",
            d.log,
            d.clipped_samples,
            f(d.clipped_rms, 3),
            f(d.base_rms, 3),
            d.samples
        );
    }
    let _ = writeln!(m, "\n**The chips' sampling asynchrony.**\n");
    let _ = writeln!(
        m,
        "| log | gyro disagreement (rad/s) | gyro noise (rad/s) | share along ω̇ | delays 5–95 % (ms) | periods (reads) | sawtooth p-p (ms) | residual–delay \\|corr\\| (shuffled) |"
    );
    let _ = writeln!(m, "|---|---|---|---|---|---|---|---|");
    for d in ds {
        let a = &d.asynchrony;
        let periods: Vec<String> = a.periods.iter().map(|p| f(p.period, 1)).collect();
        let pp: Vec<String> = a.periods.iter().map(|p| f(p.peak_to_peak_ms, 2)).collect();
        let _ = writeln!(
            m,
            "| {} | {} | {} | {} | {} to {} | {} | {} | {} ({}) |",
            d.log,
            f(a.disagreement, 3),
            f(a.noise, 4),
            f(a.along_wdot, 2),
            f(a.delay_quantiles_ms[0], 2),
            f(a.delay_quantiles_ms[1], 2),
            periods.join(", "),
            pp.join(", "),
            f(a.residual_delay_corr, 2),
            f(a.residual_delay_corr_shuffled, 2)
        );
    }
    let _ = writeln!(
        m,
        "\n**The closure's bound.** Per transition between poses: the closure error with the combined gyros, how far the eight chips' own closures spread about their mean, the largest step of the rate between two reads, and the closure σ those steps predict when each falls at an unknown time within its read (Δω·Δt/√12 per step).\n"
    );
    let _ = writeln!(
        m,
        "| log | transitions | observed RMS (°) | chip spread (°) min–max | largest step (°/s) min–max | predicted RMS (°) | correlation |"
    );
    let _ = writeln!(m, "|---|---|---|---|---|---|---|");
    let range = |v: &[f64], digits: usize| {
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        format!("{}–{}", f(lo, digits), f(hi, digits))
    };
    for d in ds {
        let c = &d.closure;
        let _ = writeln!(
            m,
            "| {} | {} | {} | {} | {} | {} | {} |",
            d.log,
            c.observed_deg.len(),
            f(c.observed_rms_deg, 3),
            range(&c.chip_spread_deg, 2),
            range(&c.largest_step_deg_s, 0),
            f(c.predicted_rms_deg, 3),
            f(c.correlation, 2)
        );
    }
    m
}

fn residual_figure(results: &Results) -> Result<String, MimuError> {
    let (cal, _) = &results.calibrations[0];
    let r = &cal.report.residuals;
    let pts = |v: &[f64]| {
        v.iter()
            .enumerate()
            .map(|(i, y)| ((i + 1) as f64, *y))
            .collect::<Vec<_>>()
    };
    let noise = pts(&cal.report.noise.accel_at_rest);
    let rest = Panel {
        title: format!("at rest ({})", results.reads[0].name),
        x: Axis::linear("accelerometer"),
        y: Axis::log("residual RMS (m/s²)"),
        series: vec![
            Series::points("nominal", PALETTE[1], Mark::Cross, pts(&r.rest_before)),
            Series::points("calibrated", PALETTE[0], Mark::Circle, pts(&r.rest_after)),
            Series::dashed("noise at rest", GREY, noise),
        ],
        legend: Legend::UpperRight,
    };
    let motion = Panel {
        title: format!("in motion ({})", results.reads[0].name),
        x: Axis::linear("accelerometer"),
        y: Axis::linear("residual RMS (m/s²)"),
        series: vec![
            Series::points("nominal", PALETTE[1], Mark::Cross, pts(&r.motion_before)),
            Series::points("calibrated", PALETTE[0], Mark::Circle, pts(&r.motion_after)),
        ],
        legend: Legend::LowerLeft,
    };
    Ok(render(
        "Residual per accelerometer, before and after",
        (1000, 420),
        (1, 2),
        &[rest, motion],
    )?)
}

fn position_figure(results: &Results) -> Result<String, MimuError> {
    let nominal = results.nominal.sensors();
    let mut panels = Vec::new();
    for (k, axis) in ["x", "y", "z"].iter().enumerate() {
        let mut series = Vec::new();
        for (l, (cal, _)) in results.calibrations.iter().enumerate() {
            let pts: Vec<(f64, f64)> = cal
                .layout
                .sensors()
                .iter()
                .zip(nominal)
                .enumerate()
                .map(|(i, (s, n))| {
                    (
                        (i + 1) as f64 + 0.15 * l as f64,
                        (s.position()[k] - n.position()[k]) * 1e3,
                    )
                })
                .collect();
            series.push(Series::points(
                results.reads[l].name.clone(),
                PALETTE[l],
                Mark::Circle,
                pts,
            ));
        }
        let (cal, _) = &results.calibrations[0];
        let sd: Vec<(f64, f64)> = cal
            .layout
            .sensors()
            .iter()
            .enumerate()
            .map(|(i, s)| {
                (
                    (i + 1) as f64,
                    s.uncertainty().map_or(f64::NAN, |u| u.position_std[k]) * 1e3,
                )
            })
            .collect();
        series.push(Series::points(
            format!("σ ({})", results.reads[0].name),
            INK,
            Mark::Triangle,
            sd.clone(),
        ));
        series.push(
            Series::points(
                "−σ",
                INK,
                Mark::Triangle,
                sd.iter().map(|(x, y)| (*x, -y)).collect(),
            )
            .unlabelled(),
        );
        panels.push(Panel {
            title: format!("position {axis} − nominal"),
            x: Axis::linear("accelerometer"),
            y: Axis::linear("offset (mm)"),
            series,
            legend: Legend::UpperLeft,
        });
    }
    Ok(render(
        "Positions found against the nominal ones, per log",
        (1000, 900),
        (3, 1),
        &panels,
    )?)
}

fn wdot_figure(s: &Summary) -> Result<String, MimuError> {
    let cross: Vec<&Judged> = s
        .cross_validation
        .iter()
        .filter(|j| j.calibrated_on != j.judged_on)
        .collect();
    let series = (0..3)
        .map(|k| {
            let pts = cross
                .iter()
                .enumerate()
                .map(|(n, j)| ((n + 1) as f64, j.wdot.ratio[k]))
                .collect();
            Series::points(["x", "y", "z"][k], PALETTE[k], Mark::Circle, pts)
        })
        .chain([
            Series::dashed(
                "target range",
                GREY,
                vec![
                    (0.5, WDOT_TARGET.0),
                    (cross.len() as f64 + 0.5, WDOT_TARGET.0),
                ],
            ),
            Series::dashed(
                "",
                GREY,
                vec![
                    (0.5, WDOT_TARGET.1),
                    (cross.len() as f64 + 0.5, WDOT_TARGET.1),
                ],
            )
            .unlabelled(),
        ])
        .collect();
    let panel = Panel {
        title: "each calibration judged on each other log (12 pairs)".into(),
        x: Axis::linear("pair (calibration-major)"),
        y: Axis::linear("ω̇ RMS at rest / budget σ").range(0.0, 2.0),
        series,
        legend: Legend::LowerLeft,
    };
    Ok(render(
        "ω̇ at rest against its budget",
        (800, 420),
        (1, 1),
        &[panel],
    )?)
}

fn closure_figure(s: &Summary) -> Result<String, MimuError> {
    let series = s
        .diagnosis
        .iter()
        .enumerate()
        .map(|(l, d)| {
            let pts = d
                .closure
                .predicted_deg
                .iter()
                .zip(&d.closure.observed_deg)
                .map(|(p, o)| (*p, *o))
                .collect();
            Series::points(d.log.clone(), PALETTE[l], Mark::Circle, pts)
        })
        .chain([Series::dashed(
            "observed = predicted",
            GREY,
            vec![(0.0, 0.0), (2.0, 2.0)],
        )])
        .collect();
    let panel = Panel {
        title: "per transition".into(),
        x: Axis::linear("predicted σ from the rate steps' timing (°)").range(0.0, 2.0),
        y: Axis::linear("closure error observed (°)").range(0.0, 2.0),
        series,
        legend: Legend::UpperLeft,
    };
    Ok(render(
        "Tilt closure against its bound",
        (700, 600),
        (1, 1),
        &[panel],
    )?)
}

fn delay_figure(s: &Summary) -> Result<String, MimuError> {
    let d = &s.diagnosis[0];
    let series = (0..4)
        .map(|j| {
            let pts = d
                .delay_trace
                .iter()
                .map(|(n, v)| (*n as f64, v[j]))
                .collect();
            Series::points(format!("chip {}", j + 1), PALETTE[j], Mark::Circle, pts)
        })
        .collect();
    let panel = Panel {
        title: format!(
            "{}: δ_j = e_jᵀ ω̇ / |ω̇|², relative to the chips' mean",
            d.log
        ),
        x: Axis::linear("read"),
        y: Axis::linear("delay (ms)").range(-1.5, 1.5),
        series,
        legend: Legend::UpperLeft,
    };
    Ok(render(
        "Per-read sampling delays of the chips, from their gyros",
        (1000, 420),
        (1, 1),
        &[panel],
    )?)
}

/// What bounds each figure, in words, from the run's own numbers.
fn bounds_markdown(s: &Summary) -> String {
    let span = |v: Vec<f64>, scale: f64, digits: usize| {
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min) * scale;
        let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max) * scale;
        format!("{}–{}", f(lo, digits), f(hi, digits))
    };
    let d = &s.diagnosis;
    let mut m = String::new();
    let _ = writeln!(m, "\n## What bounds what\n");
    let _ = writeln!(
        m,
        "- **At rest** the calibrated residual is {}x the white noise at rest (median over the \
         calibrations, each judged on the other logs), and ω̇ at rest is {} of its budget σ: \
         the noise bounds both.",
        f(s.overall(|t| t.static_ratio), 3),
        f(
            median(
                &s.targets
                    .iter()
                    .flat_map(|t| t.wdot_ratio)
                    .collect::<Vec<_>>()
            ),
            2
        )
    );
    let _ = writeln!(
            m,
            "- **In motion** the calibrated residual is {}x the nominal model's. The chips do not \
         sample together: their gyros disagree {} times their noise, {} of it along ω̇ (a \
         third by chance), and a per-sample jerk entering each chip by its gyro-derived delay \
         removes {} % of the residual's energy where |ω̇| is large (the same nuisance with \
         shuffled delays or random weights: {} % and {} %). None of the other effects \
         removes more than {} %. The asynchrony bounds the residual in motion.",
            f(s.overall(|t| t.motion_ratio), 3),
            span(
                d.iter()
                    .map(|x| x.asynchrony.disagreement / x.asynchrony.noise)
                    .collect(),
                1.0,
                0
            ),
            span(d.iter().map(|x| x.asynchrony.along_wdot).collect(), 1.0, 2),
            span(
                d.iter().map(|x| x.asynchrony.jerk_explained).collect(),
                100.0,
                0
            ),
            span(
                d.iter()
                    .map(|x| 1.0
                        - (x.asynchrony.jerk_shuffled_rms / x.asynchrony.jerk_base_rms).powi(2))
                    .collect(),
                100.0,
                0
            ),
            span(
                d.iter()
                    .map(|x| 1.0
                        - (x.asynchrony.jerk_random_rms / x.asynchrony.jerk_base_rms).powi(2))
                    .collect(),
                100.0,
                0
            ),
            f(
                d.iter()
                    .flat_map(|x| x.effects.iter().map(|e| e.explained))
                    .fold(f64::NEG_INFINITY, f64::max)
                    * 100.0,
                0
            ),
        );
    let _ = writeln!(
        m,
        "- **The tilt closure** ({}° median over the calibrations) is common to all chips: their \
         own closures spread {}° about their mean (median per log). The rate jumps by up to {} \
         °/s between two reads, and such steps at unknown times within a read predict a \
         closure RMS of {}° against {}° observed (correlation {} over the transitions): the \
         sampling of the rate bounds the closure, not the calibration.",
        f(s.overall(|t| t.closure_median_deg), 3),
        span(
            d.iter()
                .map(|x| median(&x.closure.chip_spread_deg))
                .collect(),
            1.0,
            2
        ),
        span(
            d.iter()
                .map(|x| x
                    .closure
                    .largest_step_deg_s
                    .iter()
                    .copied()
                    .fold(0.0, f64::max))
                .collect(),
            1.0,
            0
        ),
        span(
            d.iter().map(|x| x.closure.predicted_rms_deg).collect(),
            1.0,
            2
        ),
        span(
            d.iter().map(|x| x.closure.observed_rms_deg).collect(),
            1.0,
            2
        ),
        span(d.iter().map(|x| x.closure.correlation).collect(), 1.0, 2),
    );
    m
}
