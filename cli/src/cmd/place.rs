//! `leverarm place`: choose where the accelerometers go and which way they point
//! ([`leverarm::placement`], `docs/placement.md`). `design` is an alias of the command.
//!
//! Writes the layout found to `--output` (a layout file every other command reads; the added
//! sensors have no `noise_std`, so `--accel-noise` of those commands applies), optionally its
//! picture to `--svg` (three orthographic views, [`crate::picture`]), and prints a JSON
//! summary on stdout (key order as in [`Summary`]): the criterion, the information bound of
//! the envelope, their ratio, `Cov(ω̇)`, with `--mode fused` the design rate and the bound's
//! std of ω there, and, with `--tolerate-failures`, the price of the worst failure.
//!
//! The search shows its progress on stderr when stderr is a terminal. `--max-time` bounds it,
//! and the first Ctrl-C (SIGINT) stops it: either way the best layout found so far is written
//! and the summary's `stop` says why it ended (`completed`, `time-limit`, `cancelled`); a
//! second Ctrl-C ends the process at once, leaving no file. The outputs are checked (never an
//! input, never each other) before the search starts.

mod spec;

pub use spec::{EnvelopeSpec, Spec};

use crate::CliError;
use crate::design::ModeArg;
use crate::json::{arr3, rows};
use crate::layouts::{LayoutSource, load_layout};
use crate::options::{ACCEL_STD, ARM, GYRO_NOISE, GYRO_RANGE, RATE, parse_finite};
use crate::output::{Input, Output, finish_all, same_target};
use crate::picture::layout_svg;
use crate::text::quote;
use leverarm::array::AccelArray;
use leverarm::placement::{
    PlacementError, PlacementProblem, PlacementResult, Progress, RunOptions, Start, StartsResult,
    Stop,
};
use leverarm_tools::Num;
use leverarm_tools::interrupt::Interrupts;
use leverarm_tools::json::pretty;
use leverarm_tools::shard::{FORMAT, Partial, Shard};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::time::Duration;

/// The most sensors a design may have (the search is O(N²) per evaluation, or worse with
/// failures tolerated).
pub const MAX_SENSORS: usize = 1000;
/// The most starts.
pub const MAX_STARTS: usize = 100_000;
/// The most sensors of a placement in all (fixed and added) and the most candidates: every
/// start evaluates the criterion over every sensor thousands of times, and a larger problem
/// would not finish in any time a user waits for.
pub const MAX_TOTAL_SENSORS: usize = 10_000;
/// The longest `--max-time`, s (a week).
pub const MAX_TIME_S: f64 = 7.0 * 86_400.0;

/// Where the sensors may go: `--envelope`.
#[derive(Debug, Clone, PartialEq)]
pub enum EnvelopeArg {
    /// `box:HX,HY,HZ`, half-extents, m.
    Box(Vector3<f64>),
    /// `ball:R`, m.
    Ball(f64),
    /// `board:HX,HY`: a rectangle at z = 0, m.
    Board(f64, f64),
    /// `boards:HX,HY,SEP`: two boards at z = ±SEP/2, m.
    TwoBoards(f64, f64, f64),
    /// `candidates:FILE`: a layout file whose sensors are the candidates.
    Candidates(PathBuf),
}

/// clap value parser of `--envelope`.
///
/// # Errors
/// A message naming the shape, the expected form or the bad number.
pub fn parse_envelope(s: &str) -> Result<EnvelopeArg, String> {
    let (kind, rest) = s.split_once(':').ok_or_else(|| {
        format!(
            "expected box:HX,HY,HZ, ball:R, board:HX,HY, boards:HX,HY,SEP or candidates:FILE, \
             got `{}`",
            quote(s)
        )
    })?;
    let kind = kind.trim();
    if kind == "candidates" {
        if rest.is_empty() {
            return Err("candidates: needs a layout file, candidates:FILE".to_owned());
        }
        return Ok(EnvelopeArg::Candidates(PathBuf::from(rest)));
    }
    let numbers = |n: usize, form: &str| -> Result<Vec<f64>, String> {
        let parts: Vec<&str> = rest.split(',').collect();
        if parts.len() != n {
            return Err(format!(
                "{kind}: expected {form}, found {} number(s)",
                parts.len()
            ));
        }
        parts
            .iter()
            .map(|p| {
                parse_finite(p)
                    .and_then(|v| ARM.check(v))
                    .map_err(|e| format!("{kind}: {e}"))
            })
            .collect()
    };
    match kind {
        "box" => {
            let v = numbers(3, "box:HX,HY,HZ (half-extents, m)")?;
            Ok(EnvelopeArg::Box(Vector3::new(v[0], v[1], v[2])))
        }
        "ball" => Ok(EnvelopeArg::Ball(numbers(1, "ball:R (radius, m)")?[0])),
        "board" => {
            let v = numbers(2, "board:HX,HY (half-extents, m)")?;
            Ok(EnvelopeArg::Board(v[0], v[1]))
        }
        "boards" => {
            let v = numbers(3, "boards:HX,HY,SEP (half-extents and separation, m)")?;
            Ok(EnvelopeArg::TwoBoards(v[0], v[1], v[2]))
        }
        _ => Err(format!(
            "unknown envelope `{}`: expected box, ball, board, boards or candidates",
            quote(kind)
        )),
    }
}

/// How the sensing axes may point: `--axes`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum AxesArg {
    /// Any unit vector.
    #[default]
    Any,
    /// The envelope's x, y or z only (a board's in-plane and normal axes).
    Board,
    /// Triads: three sensors with the envelope's x, y, z at each position (N a multiple of 3).
    Triads,
}

/// What to minimise: `--criterion`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CriterionArg {
    /// A-optimal: the trace of Cov(ω̇), rad²/s⁴.
    #[default]
    A,
    /// D-optimal: ln det Cov(ω̇).
    D,
    /// E-optimal: the largest eigenvalue of Cov(ω̇), rad²/s⁴.
    E,
}

/// Options of `leverarm place`.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// Number of sensors N, in [1, 1000] (with --fixed: how many to add).
    #[arg(long, value_name = "N", value_parser = parse_sensors)]
    pub sensors: usize,
    /// Sensors already there, as a layout file (JSON or TOML); --sensors more are added.
    #[arg(long, value_name = "FILE")]
    pub fixed: Option<PathBuf>,
    /// Where the sensors may go: box:HX,HY,HZ (half-extents, m), ball:R, board:HX,HY (a
    /// rectangle at z = 0), boards:HX,HY,SEP (two boards at z = ±SEP/2) or candidates:FILE
    /// (a layout file whose sensors are the candidate footprints); lengths in [1e-6, 1000] m.
    #[arg(long, value_name = "SHAPE", value_parser = parse_envelope)]
    pub envelope: EnvelopeArg,
    /// How the sensing axes may point.
    #[arg(long, value_enum, default_value_t = AxesArg::Any)]
    pub axes: AxesArg,
    /// The estimator mode the layout is designed for. fused: the fused estimator with a gyro
    /// at the rate --omega (needs --gyro-noise).
    #[arg(long, value_enum, default_value_t = ModeArg::GyroFree)]
    pub mode: ModeArg,
    /// The rate the fused layout is designed for, rad/s, body frame, each in [-1e4, 1e4]
    /// (--mode fused only, required there). Negative values: --omega=-1,2,3.
    #[arg(long, value_name = "WX,WY,WZ", value_parser = |s: &str| RATE.parse_vec3(s), allow_hyphen_values = true)]
    pub omega: Option<Vector3<f64>>,
    /// The fused gyro's white-noise std per sample and axis, rad/s, in [1e-9, 100] (--mode
    /// fused only, required there).
    #[arg(long, value_name = "SIGMA", value_parser = |s: &str| GYRO_NOISE.parse(s), allow_hyphen_values = true)]
    pub gyro_noise: Option<f64>,
    /// The fused gyro's range per channel, rad/s, in [0.001, 10000] (--mode fused only;
    /// default: never saturates). A channel that --omega saturates is dropped.
    #[arg(long, value_name = "RAD_S", value_parser = |s: &str| GYRO_RANGE.parse(s), allow_hyphen_values = true)]
    pub gyro_range: Option<f64>,
    /// What to minimise.
    #[arg(long, value_enum, default_value_t = CriterionArg::A)]
    pub criterion: CriterionArg,
    /// Design for the failure of any K sensors: the criterion is the worst over every layout
    /// with K sensors removed, each of which must stay identifiable (default 0).
    #[arg(long, value_name = "K", default_value_t = 0, value_parser = parse_failures)]
    pub tolerate_failures: usize,
    /// Seed of the random starts (the result is deterministic for a seed).
    #[arg(long, value_name = "S", default_value_t = 0)]
    pub seed: u64,
    /// Random starts, in [1, 100000] (besides the presets that fit the envelope).
    #[arg(long, value_name = "N", default_value_t = 12, value_parser = parse_starts)]
    pub starts: usize,
    /// Accelerometer white-noise std assumed by the criterion, m/s², in [1e-12, 10000]
    /// (default 1e-4 g = 9.80665e-4). It scales the criterion, not the layout; the output
    /// layout carries no noise of its own.
    #[arg(long, value_name = "SIGMA", value_parser = |s: &str| ACCEL_STD.parse(s), allow_hyphen_values = true)]
    pub accel_noise: Option<f64>,
    /// Stop the search after this many seconds, in (0, 604800], and write the best layout
    /// found so far.
    #[arg(long, value_name = "S", value_parser = parse_max_time, allow_hyphen_values = true)]
    pub max_time: Option<f64>,
    /// The layout file to write (JSON; written atomically, never one of the inputs).
    #[arg(long, value_name = "FILE")]
    pub output: PathBuf,
    /// Also draw the layout as SVG: three orthographic views with the sensing axes as arrows
    /// and the envelope.
    #[arg(long, value_name = "FILE")]
    pub svg: Option<PathBuf>,
    /// Run shard K of N (1-based) of the starts only and write a partial result to --output
    /// for `leverarm merge` (no --svg, no --max-time).
    #[arg(long, value_name = "K/N", value_parser = Shard::parse)]
    pub shard: Option<Shard>,
}

fn parse_count(s: &str, min: usize, max: usize) -> Result<usize, String> {
    let t = s.trim();
    match t.parse::<usize>() {
        Ok(n) if (min..=max).contains(&n) => Ok(n),
        _ => Err(format!(
            "must be an integer from {min} to {max}, got {}",
            crate::text::cap(t, 40)
        )),
    }
}

fn parse_sensors(s: &str) -> Result<usize, String> {
    parse_count(s, 1, MAX_SENSORS)
}

fn parse_failures(s: &str) -> Result<usize, String> {
    parse_count(s, 0, MAX_SENSORS)
}

fn parse_starts(s: &str) -> Result<usize, String> {
    parse_count(s, 1, MAX_STARTS)
}

fn parse_max_time(s: &str) -> Result<f64, String> {
    let v = parse_finite(s)?;
    if v > 0.0 && v <= MAX_TIME_S {
        Ok(v)
    } else {
        Err(format!("must be in (0, {MAX_TIME_S}] s, got {}", Num(v)))
    }
}

/// The printed summary of a design (field order is the key order).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// Sensors in the layout (fixed and added).
    pub sensors: usize,
    /// Of them, fixed by `--fixed`.
    pub fixed: usize,
    /// Mode designed for.
    pub mode: ModeArg,
    /// Criterion minimised.
    pub criterion: CriterionArg,
    /// The criterion of the layout (with failures tolerated, the worst over them).
    pub criterion_value: f64,
    /// Its lower bound over every layout of N sensors in the envelope.
    pub bound: f64,
    /// Criterion over bound (D: of `(det Σ)^{1/3}`), ≥ 1; 1: no layout does better.
    pub ratio: f64,
    /// `tr Cov(ω̇)` with every sensor, rad²/s⁴.
    pub trace: f64,
    /// `9σ²/(N R²)`, the trace bound, rad²/s⁴.
    pub trace_bound: f64,
    /// Square roots of `Cov(ω̇)`'s diagonal, rad/s².
    pub wdot_std: [f64; 3],
    /// `Cov(ω̇)` with every sensor, rad²/s⁴, rows.
    pub wdot_covariance: [[f64; 3]; 3],
    /// `--mode fused`: the design rate ω₀, rad/s (else `null`).
    pub omega: Option<[f64; 3]>,
    /// `--mode fused`: square roots of the Cramér–Rao bound's ω diagonal at ω₀, rad/s (else
    /// `null`).
    pub omega_std: Option<[f64; 3]>,
    /// With `--tolerate-failures`: what the worst failure costs (else `null`).
    pub failures: Option<FailureSummary>,
    /// The start the layout came from: `random N` or a preset name (`+ k` random sensors).
    pub start: String,
    /// Starts run.
    pub starts_run: usize,
    /// Starts that ended on an identifiable layout.
    pub starts_feasible: usize,
    /// Why the search ended: `completed`, `time-limit` or `cancelled`.
    pub stop: &'static str,
}

/// The failure part of the summary.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FailureSummary {
    /// Failures tolerated.
    pub tolerated: usize,
    /// Failure cases checked, every one identifiable.
    pub cases: usize,
    /// The sensors whose failure is worst (`a1` … `aN`).
    pub worst_removed: Vec<String>,
    /// The criterion with every sensor working.
    pub nominal_criterion: f64,
    /// The criterion after the worst failure.
    pub worst_criterion: f64,
    /// Worst over nominal, ≥ 1.
    pub price: f64,
}

fn stop_word(stop: &Stop) -> &'static str {
    match stop {
        Stop::Completed => "completed",
        Stop::TimeLimit => "time-limit",
        _ => "cancelled",
    }
}

fn start_words(start: &Start) -> String {
    match start {
        Start::Random { index } => format!("random {index}"),
        Start::Preset { preset, extra: 0 } => preset.to_string(),
        Start::Preset { preset, extra } => format!("{preset} + {extra} random"),
        Start::Exhaustive => "every subset".to_owned(),
        _ => "other".to_owned(),
    }
}

impl Summary {
    fn of(args: &Spec, fixed: usize, r: &PlacementResult) -> Self {
        let e = &r.evaluation;
        let c = &e.wdot_covariance;
        Summary {
            sensors: r.layout.len(),
            fixed,
            mode: args.mode,
            criterion: args.criterion,
            criterion_value: e.criterion,
            bound: e.bound,
            ratio: e.ratio,
            trace: e.trace,
            trace_bound: e.trace_bound,
            wdot_std: arr3(&Vector3::from_fn(|i, _| c[(i, i)].max(0.0).sqrt())),
            wdot_covariance: rows(c),
            omega: args.omega.filter(|_| args.mode == ModeArg::Fused),
            omega_std: e
                .omega_covariance
                .map(|o| arr3(&Vector3::from_fn(|i, _| o[(i, i)].max(0.0).sqrt()))),
            failures: e.failures.as_ref().map(|f| FailureSummary {
                tolerated: f.tolerated,
                cases: f.cases,
                worst_removed: f
                    .worst_removed
                    .iter()
                    .map(|i| format!("a{}", i + 1))
                    .collect(),
                nominal_criterion: f.nominal_criterion,
                worst_criterion: f.worst_criterion,
                price: f.price,
            }),
            start: start_words(&r.start),
            starts_run: r.stats.starts_run,
            starts_feasible: r.stats.starts_feasible,
            stop: stop_word(&r.stats.stop),
        }
    }
}

/// The option a placement field belongs to.
fn option_of(field: &str) -> &'static str {
    match field {
        "noise_std" => "--accel-noise",
        "starts" => "--starts",
        "count" | "sensors" => "--sensors",
        "tolerate_failures" => "--tolerate-failures",
        "axes" => "--axes",
        "criterion" | "wdot" | "force" => "--criterion",
        "mode.rate" => "--omega",
        "mode.gyro.covariance" => "--gyro-noise",
        "mode.gyro.range" => "--gyro-range",
        _ => "--envelope",
    }
}

/// The [`CliError`] of a placement error, naming the option at fault.
fn placement_error(e: PlacementError, fixed: Option<&Path>) -> CliError {
    match e {
        PlacementError::Parameter(p) => CliError::option(option_of(p.field), p.to_string()),
        PlacementError::Unsatisfiable { field, reason } => {
            CliError::option(option_of(field), reason)
        }
        PlacementError::Layout(l) => match fixed {
            Some(path) => CliError::LayoutFile {
                path: path.to_path_buf(),
                read_as: None,
                line: None,
                column: None,
                message: l.to_string(),
            },
            None => CliError::Layout(l),
        },
        PlacementError::Solve(s) => CliError::Solve(s),
        other => CliError::compute(other.to_string()),
    }
}

impl Args {
    /// Refuse the fused mode's options in the other modes.
    fn check_fused_options(&self) -> Result<(), CliError> {
        if self.mode == ModeArg::Fused {
            return Ok(());
        }
        for (option, given) in [
            ("--gyro-range", self.gyro_range.is_some()),
            ("--omega", self.omega.is_some()),
            ("--gyro-noise", self.gyro_noise.is_some()),
        ] {
            if given {
                return Err(CliError::option(option, "only applies to --mode fused"));
            }
        }
        Ok(())
    }

    /// The problem the options describe, the files read.
    fn spec(&self) -> Result<Spec, CliError> {
        self.check_fused_options()?;
        let fixed = match &self.fixed {
            Some(path) => {
                let layout = load_layout(&LayoutSource::File(path.clone()))?;
                let n = layout.len();
                if n + self.sensors > MAX_TOTAL_SENSORS {
                    return Err(CliError::option(
                        "--fixed",
                        format!(
                            "{n} fixed and {} added sensors are more than the placement's limit \
                             of {MAX_TOTAL_SENSORS} in all (each start evaluates the criterion \
                             over every sensor thousands of times)",
                            self.sensors
                        ),
                    ));
                }
                Some(layout)
            }
            None => None,
        };
        let envelope = match &self.envelope {
            EnvelopeArg::Box(h) => EnvelopeSpec::Box([h.x, h.y, h.z]),
            EnvelopeArg::Ball(r) => EnvelopeSpec::Ball(*r),
            EnvelopeArg::Board(hx, hy) => EnvelopeSpec::Board([*hx, *hy]),
            EnvelopeArg::TwoBoards(hx, hy, sep) => EnvelopeSpec::Boards([*hx, *hy, *sep]),
            EnvelopeArg::Candidates(path) => {
                let layout = load_layout(&LayoutSource::File(path.clone()))?;
                if layout.len() > MAX_TOTAL_SENSORS {
                    return Err(CliError::option(
                        "--envelope",
                        format!(
                            "{} candidates in `{}` are more than the placement's limit of \
                             {MAX_TOTAL_SENSORS}",
                            layout.len(),
                            path.display()
                        ),
                    ));
                }
                EnvelopeSpec::Candidates(layout)
            }
        };
        Ok(Spec {
            version: env!("CARGO_PKG_VERSION").to_owned(),
            sensors: self.sensors,
            fixed,
            envelope,
            axes: self.axes,
            mode: self.mode,
            omega: self.omega.map(|w| arr3(&w)),
            gyro_noise: self.gyro_noise,
            gyro_range: self.gyro_range,
            criterion: self.criterion,
            tolerate_failures: self.tolerate_failures,
            seed: self.seed,
            starts: self.starts,
            accel_noise: self.accel_noise,
        })
    }

    /// The input files, for the outputs' same-file check.
    fn inputs(&self) -> Vec<Input<'_>> {
        let mut inputs = Vec::new();
        if let Some(f) = &self.fixed {
            inputs.push(Input {
                option: "--fixed",
                path: f,
            });
        }
        if let EnvelopeArg::Candidates(path) = &self.envelope {
            inputs.push(Input {
                option: "--envelope",
                path,
            });
        }
        inputs
    }
}

/// The progress bar on stderr (hidden when stderr is not a terminal), with the time left at
/// the pace so far.
fn progress_bar() -> indicatif::ProgressBar {
    let bar =
        indicatif::ProgressBar::with_draw_target(None, indicatif::ProgressDrawTarget::stderr());
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{spinner} place [{elapsed_precise}, about {eta} left] {pos}/{len} starts {msg}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar
}

/// Seconds of a run after which progress is logged when stderr is not a terminal, and
/// between two log lines.
const LOG_INTERVAL_S: f64 = 10.0;

/// Progress as log lines on stderr, for a run whose stderr is not a terminal (a file, a
/// pipe, a batch system): nothing for a run shorter than [`LOG_INTERVAL_S`]; then, once, what
/// the whole run will take at the pace of the starts so far, and a line every
/// [`LOG_INTERVAL_S`] after that.
#[derive(Debug, Default)]
struct ProgressLog {
    last: Option<f64>,
}

impl ProgressLog {
    /// The line to log after `done` of `total` starts at `t` seconds, the best ratio so far
    /// `ratio`, if one is due.
    fn line(&mut self, done: usize, total: usize, ratio: Option<f64>, t: f64) -> Option<String> {
        if t < self.last.map_or(LOG_INTERVAL_S, |l| l + LOG_INTERVAL_S) || done == 0 {
            return None;
        }
        let first = self.last.is_none();
        self.last = Some(t);
        let left = t / done as f64 * total.saturating_sub(done) as f64;
        let best = ratio.map_or_else(
            || "none identifiable yet".to_owned(),
            |r| format!("best ratio to the bound {r:.4}"),
        );
        let mut line = format!(
            "leverarm place: {done} of {total} starts in {t:.0} s, {best}; about {left:.0} s left"
        );
        if first {
            line += " at this pace (--max-time bounds the run; Ctrl-C or SIGINT stops it and \
                     writes the best so far)";
        }
        Some(line)
    }
}

/// Run the design and write its outputs (with `--shard`, its share of the starts and the
/// partial result).
///
/// # Errors
/// Option errors naming the option (a problem that cannot have an identifiable layout, N too
/// small for the mode), layout-file errors, an output that is an input or the other output,
/// [`PlacementError::NoFeasibleLayout`] as [`CliError::compute`] (exit 1), write errors.
pub fn run(args: &Args) -> Result<(), CliError> {
    let spec = args.spec()?;
    let (problem, fixed) = spec.problem(args.fixed.as_deref())?;
    let inputs = args.inputs();
    if let Some(shard) = args.shard {
        return run_shard(args, &spec, &problem, shard, &inputs);
    }
    if let Some(svg) = &args.svg
        && same_target(svg, &args.output)
    {
        return Err(CliError::option(
            "--svg",
            format!(
                "`{}` is the same file as --output `{}`",
                svg.display(),
                args.output.display()
            ),
        ));
    }
    // the outputs are checked, and their temporary files made, before the search
    let layout_out = Output::create("--output", &args.output, &inputs)?;
    let svg_out = match &args.svg {
        Some(p) => Some(Output::create("--svg", p, &inputs)?),
        None => None,
    };

    let bar = progress_bar();
    let mut log = (!std::io::stderr().is_terminal()).then(ProgressLog::default);
    let mut on_progress = |p: &Progress| {
        show_progress(&bar, p);
        let t = p.elapsed.as_secs_f64();
        let line = log
            .as_mut()
            .and_then(|l| l.line(p.starts_done, p.starts_total, p.best_ratio, t));
        if let Some(line) = line {
            // a closed stderr is not a failure of the placement
            let _ = writeln!(std::io::stderr().lock(), "{line}");
        }
    };
    let cancel = Interrupts::soft();
    let mut options = RunOptions::default()
        .with_cancel(cancel)
        .with_progress(&mut on_progress);
    if let Some(t) = args.max_time {
        options = options.with_max_time(Duration::from_secs_f64(t));
    }
    let result = problem.run_with(options);
    Interrupts::hard();
    bar.finish_and_clear();
    let result = result.map_err(|e| search_error(e, args.fixed.as_deref()))?;
    write_outputs(&spec, fixed, &problem, &result, layout_out, svg_out)
}

/// The progress of a search on the bar.
fn show_progress(bar: &indicatif::ProgressBar, p: &Progress) {
    bar.set_length(p.starts_total as u64);
    bar.set_position(p.starts_done as u64);
    if let Some(r) = p.best_ratio {
        bar.set_message(format!("best ratio to the bound {r:.4}"));
    }
}

/// The [`CliError`] of a failed search.
fn search_error(e: PlacementError, fixed: Option<&Path>) -> CliError {
    match e {
        PlacementError::NoFeasibleLayout { .. } => CliError::compute(format!(
            "design: {e}; nothing was written (try more --starts, a larger --envelope, or \
             another --mode)"
        )),
        e => placement_error(e, fixed),
    }
}

/// Write the layout found, its picture and the summary (on stdout): what `leverarm place`
/// writes, and `leverarm merge` of its shards.
///
/// # Errors
/// A criterion that is not finite; write errors.
pub fn write_outputs(
    spec: &Spec,
    fixed: usize,
    problem: &PlacementProblem,
    result: &PlacementResult,
    mut layout_out: Output,
    mut svg_out: Option<Output>,
) -> Result<(), CliError> {
    let summary = Summary::of(spec, fixed, result);
    let json = pretty(&summary)?;
    if !summary.ratio.is_finite() || !summary.criterion_value.is_finite() {
        return Err(CliError::compute(
            "design: the criterion of the result is not finite; nothing was written".to_owned(),
        ));
    }
    // the fixed board's gyro triads stay with it
    let gyros = spec
        .fixed
        .as_ref()
        .map(|f| f.gyros().to_vec())
        .unwrap_or_default();
    let layout_json = pretty(&result.layout.clone().with_gyros(gyros))?;
    layout_out.emit(format_args!("{layout_json}\n"))?;
    if let Some(out) = &mut svg_out {
        let picture = layout_svg(&result.layout, &problem.envelope);
        out.emit(format_args!("{picture}\n"))?;
    }
    // the layout, its picture and the summary appear together or not at all
    let mut outputs = vec![layout_out];
    outputs.extend(svg_out);
    let mut stdout = Output::stdout();
    stdout.emit(format_args!("{json}\n"))?;
    outputs.push(stdout);
    finish_all(outputs)?;
    if result.stats.stop != Stop::Completed {
        // not an error: the best layout so far is written; say so where a person looks
        let why = match result.stats.stop {
            Stop::TimeLimit => "the time limit",
            _ => "Ctrl-C",
        };
        // a closed stderr is not a failure of the design
        let _ = writeln!(
            std::io::stderr().lock(),
            "leverarm design: stopped by {why} after {} of the starts; wrote the best layout \
             found so far",
            result.stats.starts_run
        );
    }
    Ok(())
}

/// The command name in partial results.
pub const COMMAND: &str = "place";

/// Run shard `shard` of the starts and write the partial result.
fn run_shard(
    args: &Args,
    spec: &Spec,
    problem: &PlacementProblem,
    shard: Shard,
    inputs: &[Input<'_>],
) -> Result<(), CliError> {
    for (option, given) in [
        ("--svg", args.svg.is_some()),
        ("--max-time", args.max_time.is_some()),
    ] {
        if given {
            return Err(CliError::option(
                option,
                "does not apply to a shard (--shard): a shard runs its starts to the end, \
                 and `leverarm merge --svg` draws the merged layout",
            ));
        }
    }
    let mut out = Output::create("--output", &args.output, inputs)?;
    let total = problem
        .start_count()
        .map_err(|e| placement_error(e, args.fixed.as_deref()))?;
    let bar = progress_bar();
    let mut on_progress = |p: &Progress| show_progress(&bar, p);
    let cancel = Interrupts::soft();
    let options = RunOptions::default()
        .with_cancel(cancel)
        .with_progress(&mut on_progress);
    let result = problem.run_starts(shard.range(total), options);
    Interrupts::hard();
    bar.finish_and_clear();
    let result = result.map_err(|e| placement_error(e, args.fixed.as_deref()))?;
    if !result.complete {
        return Err(CliError::compute(format!(
            "design: shard {shard} stopped by Ctrl-C after {} starts; a shard writes nothing \
             unless every start of its share ran",
            result.starts_run
        )));
    }
    let options = serde_json::to_value(spec)
        .map_err(|e| CliError::compute(format!("cannot serialise the options: {e}")))?;
    let part = Partial {
        format: FORMAT.to_owned(),
        command: COMMAND.to_owned(),
        options,
        shard,
        result,
    };
    out.emit(format_args!("{}\n", pretty(&part)?))?;
    out.finish()
}

/// Merge the shards of one search (checked to belong together, in shard order): the
/// refinement and the final check, then what the search in one piece writes.
///
/// # Errors
/// Options or parts that are not a place run's (naming the file), results that do not fit
/// the problem, the errors of [`write_outputs`].
pub fn merge(
    options: serde_json::Value,
    parts: Vec<(PathBuf, serde_json::Value)>,
    layout_out: Output,
    svg_out: Option<Output>,
) -> Result<(), CliError> {
    let spec: Spec = serde_json::from_value(options)
        .map_err(|e| CliError::compute(format!("merge: not the options of a place run: {e}")))?;
    let (problem, fixed) = spec.problem(None)?;
    let results = parts
        .into_iter()
        .map(|(path, v)| {
            serde_json::from_value(v).map_err(|e| {
                CliError::compute(format!(
                    "merge: `{}`: not the result of place starts: {e}",
                    path.display()
                ))
            })
        })
        .collect::<Result<Vec<StartsResult>, CliError>>()?;
    let bar = progress_bar();
    let mut on_progress = |p: &Progress| show_progress(&bar, p);
    let options = RunOptions::default().with_progress(&mut on_progress);
    let result = problem.finish(&results, options);
    bar.finish_and_clear();
    let result = result.map_err(|e| search_error(e, None))?;
    write_outputs(&spec, fixed, &problem, &result, layout_out, svg_out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn progress_is_logged_once_a_run_is_long_with_the_time_left() {
        let mut log = ProgressLog::default();
        assert_eq!(
            log.line(3, 12, Some(1.2), 9.0),
            None,
            "a short run logs nothing"
        );
        let first = log.line(4, 12, Some(1.25), 12.0).unwrap();
        assert!(first.contains("4 of 12 starts in 12 s"), "{first}");
        assert!(
            first.contains("about 24 s left") && first.contains("--max-time"),
            "{first}"
        );
        assert_eq!(
            log.line(5, 12, None, 15.0),
            None,
            "not before the next interval"
        );
        let next = log.line(6, 12, None, 22.5).unwrap();
        assert!(
            next.contains("none identifiable yet") && !next.contains("--max-time"),
            "{next}"
        );
    }
}
