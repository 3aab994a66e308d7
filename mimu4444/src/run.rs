//! `leverarm-mimu4444 --data DIR --out OUT`: read the four logs, write each as the
//! `leverarm calibrate` command's CSV with the nominal layout, calibrate each with the
//! library, cross-validate (calibrate on one log, assess on each of the other three), diagnose
//! the residual in motion, and write the report, its summary and its figures
//! (`mimu4444/README.md`).
//!
//! **Output.** Every file is staged ([`Staging`]) and moved into `OUT` whole at the end; on
//! an error or an interruption (SIGINT, SIGTERM) nothing is left behind and `OUT` is as it
//! was.

use crate::board::{nominal_layout, read_positions};
use crate::convert::{layout_json, write_csv};
use crate::diagnosis::{Diagnosis, diagnose};
use crate::error::MimuError;
use crate::evaluate::{Judged, PositionSpread, judge, position_spread};
use crate::logs::{LOGS, Log, POSITIONS_FILE, ReadStats, read_log};
use crate::report::{CalibrationRun, Summary, Targets};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use leverarm::array::Layout;
use leverarm::calibration::{
    Assessment, Calibration, CalibrationError, CalibrationOptions, Stage, assess, calibrate,
};
use leverarm_tools::staging::Staging;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The files of a run, in `OUT`.
pub const FILES: [&str; 16] = [
    "report.md",
    "summary.json",
    "mimu4444_nominal.json",
    "exp_1.csv",
    "exp_2.csv",
    "exp_3.csv",
    "exp_4.csv",
    "exp_1.cal.json",
    "exp_2.cal.json",
    "exp_3.cal.json",
    "exp_4.cal.json",
    "residuals.svg",
    "positions.svg",
    "wdot_rest.svg",
    "closure.svg",
    "delays.svg",
];

/// What to run.
#[derive(Debug, Clone, PartialEq)]
pub struct RunOptions {
    /// The data directory: `exp_1.bin` … `exp_4.bin` and `IMU_positions.csv`.
    pub data: PathBuf,
    /// The output directory.
    pub out: PathBuf,
    /// Write the four CSV logs (about 36 MB each).
    pub csv: bool,
}

/// A terminal progress bar over the run's steps (drawn only on a terminal).
struct Progress {
    bar: ProgressBar,
}

impl Progress {
    fn new(total: u64) -> Self {
        let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
        if let Ok(style) =
            ProgressStyle::with_template("{spinner} {msg:<40} [{bar:30}] {pos}/{len} {elapsed}")
        {
            bar.set_style(style.progress_chars("=> "));
        }
        Self { bar }
    }

    fn step(&self, what: String) {
        self.bar.set_message(what);
    }

    fn done(&self) {
        self.bar.inc(1);
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        self.bar.finish_and_clear();
    }
}

fn calibration_error(log: &str, step: &str) -> impl Fn(CalibrationError) -> MimuError {
    let log = format!("{log}: {step}");
    move |source| MimuError::Calibration {
        log: log.clone(),
        source,
    }
}

/// Everything a run computes, before it is written.
#[derive(Debug, Clone)]
pub struct Results {
    /// What reading each log found.
    pub reads: Vec<ReadStats>,
    /// The nominal layout.
    pub nominal: Layout,
    /// Each log's calibration and its wall-clock time (s).
    pub calibrations: Vec<(Calibration, f64)>,
    /// Each calibration judged on each log (in-sample ones included), calibration-major.
    pub judged: Vec<Judged>,
    /// The spread of the positions over the logs.
    pub positions: PositionSpread,
    /// The diagnosis of the residual in motion, one per log (its own calibration).
    pub diagnoses: Vec<Diagnosis>,
}

/// Compute everything from the logs in `data` (nothing is written).
///
/// # Errors
/// A [`MimuError`] naming the file, log or step at fault.
pub fn compute(data: &Path, mut each_log: impl FnMut(&Log)) -> Result<Results, MimuError> {
    let n = LOGS.len() as u64;
    let progress = Progress::new(n + n + n * n + n);
    let positions = read_positions(&data.join(POSITIONS_FILE))?;
    let nominal = nominal_layout(&positions)?;
    let options = CalibrationOptions::default();
    let mut logs = Vec::with_capacity(LOGS.len());
    for name in LOGS {
        progress.step(format!("{name}: read"));
        let log = read_log(data, name)?;
        each_log(&log);
        logs.push(log);
        progress.done();
    }
    let mut calibrations = Vec::with_capacity(logs.len());
    for l in &logs {
        let name = &l.stats.name;
        let start = Instant::now();
        let mut stage = |s: Stage| {
            if let Stage::Step { iteration, .. } = s {
                progress.step(format!("{name}: calibrate, step {iteration}"));
            }
            true
        };
        progress.step(format!("{name}: calibrate"));
        let cal = calibrate(&nominal, &l.log, &options, &mut stage)
            .map_err(calibration_error(name, "calibrate"))?;
        calibrations.push((cal, start.elapsed().as_secs_f64()));
        progress.done();
    }
    let mut nominal_on: Vec<Assessment> = Vec::with_capacity(logs.len());
    for l in &logs {
        progress.step(format!("{}: assess the nominal layout", l.stats.name));
        nominal_on.push(
            assess(&nominal, &l.log, &options).map_err(calibration_error(
                &l.stats.name,
                "assess the nominal layout",
            ))?,
        );
    }
    let mut judged = Vec::with_capacity(logs.len() * logs.len());
    for (i, (cal, _)) in calibrations.iter().enumerate() {
        for (j, l) in logs.iter().enumerate() {
            let (a, b) = (&logs[i].stats.name, &l.stats.name);
            progress.step(format!("{a} on {b}: assess"));
            let step = format!("assess the calibration of {a}");
            let assessment =
                assess(&cal.layout, &l.log, &options).map_err(calibration_error(b, &step))?;
            judged.push(judge(
                a,
                b,
                &cal.layout,
                &l.log,
                &assessment,
                &nominal_on[j],
            )?);
            progress.done();
        }
    }
    let layouts: Vec<&Layout> = calibrations.iter().map(|(c, _)| &c.layout).collect();
    let positions = position_spread(&layouts);
    let mut diagnoses = Vec::with_capacity(logs.len());
    for (l, (cal, _)) in logs.iter().zip(&calibrations) {
        progress.step(format!("{}: diagnose", l.stats.name));
        diagnoses.push(diagnose(
            &l.stats.name,
            &cal.layout,
            &l.log,
            &cal.report.rest,
        )?);
        progress.done();
    }
    Ok(Results {
        reads: logs.iter().map(|l| l.stats.clone()).collect(),
        nominal,
        calibrations,
        judged,
        positions,
        diagnoses,
    })
}

/// Run: compute, then write every file into `OUT` whole.
///
/// # Errors
/// A [`MimuError`] naming the file, log or step at fault; `OUT` is then as it was.
pub fn run(options: &RunOptions) -> Result<(Summary, PathBuf), MimuError> {
    let mut staging = Staging::create(&options.out, &FILES).map_err(stage_error)?;
    let start = Instant::now();
    let mut csv_error = None;
    let results = compute(&options.data, |log| {
        if options.csv && csv_error.is_none() {
            let name = format!("{}.csv", log.stats.name);
            if let Err(e) = staging.write_with(&name, |w| write_csv(&log.samples, w)) {
                csv_error = Some(e);
            }
        }
    })?;
    if let Some(e) = csv_error {
        return Err(stage_error(e));
    }
    staging
        .write("mimu4444_nominal.json", &layout_json(&results.nominal)?)
        .map_err(stage_error)?;
    for (r, (cal, _)) in results.reads.iter().zip(&results.calibrations) {
        staging
            .write(&format!("{}.cal.json", r.name), &layout_json(&cal.layout)?)
            .map_err(stage_error)?;
    }
    let runs: Vec<CalibrationRun> = results
        .reads
        .iter()
        .zip(&results.calibrations)
        .map(|(r, (c, t))| CalibrationRun::of(&r.name, c, *t))
        .collect();
    let targets: Vec<Targets> = results
        .reads
        .iter()
        .map(|r| Targets::of(&r.name, &results.judged))
        .collect();
    let summary = Summary {
        reads: results.reads.clone(),
        calibrations: runs,
        cross_validation: results.judged.clone(),
        targets,
        positions: results.positions.clone(),
        diagnosis: results.diagnoses.clone(),
        elapsed_s: start.elapsed().as_secs_f64(),
    };
    crate::report::write(&summary, &results, &mut staging)?;
    let dest = staging.commit().map_err(stage_error)?;
    Ok((summary, dest))
}

fn stage_error(e: leverarm_tools::staging::StageError) -> MimuError {
    MimuError::Write {
        path: e.path,
        source: e.source,
    }
}
