//! `leverarm-paper --out DIR`: the reproduction of Tan et al. 2020 with the `leverarm`
//! library — the paper's figures 2, 6, 7(a), 7(b), 8 and 9 as SVG with the CSV behind each,
//! a figure of the differentiation-to-configuration-1 ratio against sample rate and gyro
//! noise, and `summary.json` / `summary.md` with every number the paper states beside ours
//! (`docs/reproduction.md` explains each figure). A research artefact of the workspace, not
//! published; the published tool is the `leverarm` command line.
//!
//! Every estimate comes from the library's estimators applied to simulated sensor data
//! ([`leverarm::sim`]): the general least-squares designs ([`leverarm::design::Design`];
//! gyro-free for configuration 1, gyro-aided for configuration 2), cross-checked sample by
//! sample against the closed forms (eq. 24, 26), and the differentiated gyro
//! ([`leverarm::tangential::GyroDifferentiator`], eq. 9). The analytic prediction of
//! [`leverarm::budget`] is shown beside each Monte Carlo result.
//!
//! **Randomness.** Every random draw comes from the base seed `--seed` (default 2020): trial
//! `i` draws from ChaCha8 streams keyed by `(seed, i)` ([`leverarm::sim::MonteCarlo`]). Every
//! point of a sweep and both configurations use the same trials, so they see the same gyro
//! noise and the same standard-normal bias draw per sensor index (common random numbers); a
//! curve shows the swept variable, not the luck of a draw. A single-run figure is trial 0 and
//! names its seed. Monte Carlo results are RMS over samples and `--trials` trials (at least
//! 200 unless `--quick`); results are bit-identical for a seed whatever the thread count.
//!
//! **Output** ([`Staging`]). Before anything is computed, `DIR` is checked: its parent must
//! exist, and where `DIR` exists, each of the [`FILES`] in it must be absent or a regular
//! file; otherwise the run is refused naming the file at fault. Everything is then written
//! into a hidden staging directory (beside `DIR` when it does not exist, inside it when it
//! does, so that every rename stays on one file system) and swapped in whole at the end: the
//! staging directory is renamed to `DIR`, or the files it replaces are moved aside, the new
//! ones moved in, and on any failure the old ones put back. Other files in `DIR` are left
//! alone. On a failure or an interruption (SIGINT, SIGTERM) the staging directory is removed
//! and `DIR` is as it was.
//!
//! **Shards** (`docs/scale-out.md`, *The paper reproduction*). `--shard K/N --out PART.json`
//! runs shard K's share of every Monte Carlo point ([`points`]: whole blocks of 16 trials,
//! the same at every point) and writes a partial result ([`partial`]) through a
//! [`StagedFile`]; `leverarm-paper merge PARTS... --out DIR` checks that the parts are every
//! shard of one run, folds their blocks as the whole run does and computes the rest (the
//! single runs, fig. 2 and 6, the figures, the summary), writing the directory the run in one
//! piece writes, byte for byte, through [`Staging`] as above.
//!
//! **Cost.** About 200 million simulated samples for the full run; trials run in parallel on
//! rayon's pool. `--quick` keeps every figure and key but lowers sample rates, shortens the
//! vibration runs and uses 16 trials (for tests; its numbers are not a reproduction).

mod attitude;
mod centripetal;
mod common;
mod error;
mod partial;
mod points;
mod ramps;
mod ratio;
mod reproduce;
mod summary;
mod table;
mod vibration;

pub use error::PaperError;

use clap::Parser;
use common::Progress;
use leverarm::sim::MonteCarlo;
use leverarm_tools::plot;
use leverarm_tools::report;
use leverarm_tools::shard::Shard;
use leverarm_tools::staging::StagedFile;
pub use leverarm_tools::staging::Staging;
use points::Points;
use reproduce::Stages;
use serde::Serialize;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;
use summary::FILES;

/// The default base seed (the paper's year).
pub const DEFAULT_SEED: u64 = 2020;
/// The default number of Monte Carlo trials, also the least a full run accepts.
pub const DEFAULT_TRIALS: usize = 200;
/// Trials of a `--quick` run unless `--trials` says otherwise.
pub const QUICK_TRIALS: usize = 16;

/// Reproduce the figures and numbers of Tan et al. 2020 (SVG, CSV, summary.json/md) into a
/// directory; or one shard of its Monte Carlo points (`--shard K/N`), merged afterwards with
/// `leverarm-paper merge`.
#[derive(Debug, Clone, Parser)]
#[command(
    name = "leverarm-paper",
    version,
    args_conflicts_with_subcommands = true,
    subcommand_negates_reqs = true
)]
pub struct Args {
    /// Merge the partial results of a sharded run instead.
    #[command(subcommand)]
    pub command: Option<Command>,
    /// Directory for the figures (SVG + CSV) and summary.json / summary.md; created if it
    /// does not exist (its parent must), files of the same names in it are replaced. With
    /// --shard, the partial result's file (JSON), written whole or not at all.
    #[arg(long, value_name = "DIR", required = true)]
    pub out: Option<PathBuf>,
    /// Monte Carlo trials per point (default 200; at least 200 unless --quick).
    #[arg(long, value_name = "N", value_parser = parse_trials)]
    pub trials: Option<usize>,
    /// Base seed of every random draw.
    #[arg(long, value_name = "S", default_value_t = DEFAULT_SEED)]
    pub seed: u64,
    /// Reduced sample rates, durations and trials (16): every file and key, in seconds; for
    /// tests, not a reproduction.
    #[arg(long)]
    pub quick: bool,
    /// Run shard K of N (1-based) of every Monte Carlo point only (whole blocks of 16
    /// trials, so N is at most ⌈trials/16⌉) and write its partial result to --out, for
    /// `leverarm-paper merge` (docs/scale-out.md).
    #[arg(long, value_name = "K/N", value_parser = Shard::parse)]
    pub shard: Option<Shard>,
}

/// The subcommands.
#[derive(Debug, Clone, clap::Subcommand)]
pub enum Command {
    /// Merge the partial results of `--shard K/N` runs into the directory the run in one
    /// piece writes, byte for byte; the parts must be every shard of one run.
    Merge(MergeArgs),
}

/// Options of `leverarm-paper merge`.
#[derive(Debug, Clone, clap::Args)]
pub struct MergeArgs {
    /// The partial results, one per shard, in any order.
    #[arg(value_name = "PARTS", required = true)]
    pub parts: Vec<PathBuf>,
    /// Directory for what the unsharded run writes to its --out.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
}

fn parse_trials(s: &str) -> Result<usize, String> {
    let t = s.trim();
    match t.parse::<usize>() {
        Ok(n) if n >= 1 => Ok(n),
        _ => Err(format!("must be a whole number ≥ 1, got `{t}`")),
    }
}

/// The settings of one reproduction (recorded in `summary.json` under `settings`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Settings {
    /// Base seed.
    pub seed: u64,
    /// Monte Carlo trials per point.
    pub trials: usize,
    /// A `--quick` run.
    pub quick: bool,
    /// Inner lever arm of 4.2.1–4.2.3, m.
    pub inner_arm_m: f64,
    /// Outer lever arm r (fig. 6), m, along body x.
    pub outer_lever_arm_m: [f64; 3],
    /// The paper's gyro constant error per axis, °/s.
    pub gyro_constant_error_deg_s: f64,
    /// The paper's accelerometer bias std, g.
    pub accel_bias_std_g: f64,
    /// Assumed gyro white-noise density, °/s/√Hz (the paper states none).
    pub gyro_noise_density_deg_s_sqrt_hz: f64,
    /// Sample rate of the 650 s ramps (4.2.1, 4.2.2, 4.2.4), Hz.
    pub ramp_rate_hz: f64,
    /// Duration of the ramps, s.
    pub ramp_duration_s: f64,
    /// About this many rows of a single run go into its CSV and SVG.
    pub plotted_rows: usize,
    /// Sample rate of the vibration runs (4.2.3), Hz.
    pub vibration_rate_hz: f64,
    /// Duration of the vibration runs, s.
    pub vibration_duration_s: f64,
    /// θ_m = γ_m of 4.2.3, degrees.
    pub vibration_amplitude_deg: f64,
    /// Frequencies of fig. 8, Hz.
    pub vibration_freqs_hz: Vec<f64>,
    /// Inner lever arms of fig. 9, cm (the last one is the paper's 5 cm of 4.2.1).
    pub inner_arms_cm: Vec<f64>,
    /// Sample rate of fig. 9's runs, Hz (its errors are quasi-static: bias plus a slowly
    /// growing gyro term).
    pub inner_arm_rate_hz: f64,
    /// Sample rates of the ratio figure, Hz.
    pub ratio_rates_hz: Vec<f64>,
    /// Gyro noise densities of the ratio figure, °/s/√Hz.
    pub ratio_densities_deg_s_sqrt_hz: Vec<f64>,
    /// Duration of each ratio run (low dynamic), s.
    pub ratio_duration_s: f64,
    /// The sample rate of the assumed operating point marked in the ratio figure, Hz.
    pub ratio_assumed_rate_hz: f64,
    /// Vibration amplitudes of fig. 6, degrees.
    pub fig6_amplitudes_deg: Vec<f64>,
    /// Frequencies at which fig. 6's strategies are simulated, Hz.
    pub fig6_simulated_freqs_hz: Vec<f64>,
    /// Lever arms of fig. 2, m.
    pub fig2_lever_arms_m: Vec<f64>,
}

impl Settings {
    /// The settings of a full run with `trials` trials under `seed`.
    pub fn full(seed: u64, trials: usize) -> Self {
        Self {
            seed,
            trials,
            quick: false,
            inner_arm_m: 0.05,
            outer_lever_arm_m: [1.0, 0.0, 0.0],
            gyro_constant_error_deg_s: 0.2,
            accel_bias_std_g: 1e-4,
            gyro_noise_density_deg_s_sqrt_hz: 0.01,
            ramp_rate_hz: 100.0,
            ramp_duration_s: 650.0,
            plotted_rows: 1300,
            vibration_rate_hz: 400.0,
            vibration_duration_s: 40.0,
            vibration_amplitude_deg: 10.0,
            vibration_freqs_hz: (1..=20).map(f64::from).collect(),
            inner_arms_cm: vec![1.0, 2.0, 3.0, 4.0, 5.0],
            inner_arm_rate_hz: 10.0,
            ratio_rates_hz: vec![10.0, 20.0, 50.0, 100.0, 200.0, 500.0, 1000.0],
            ratio_densities_deg_s_sqrt_hz: vec![0.002, 0.005, 0.01, 0.02],
            ratio_duration_s: 5.0,
            ratio_assumed_rate_hz: 100.0,
            fig6_amplitudes_deg: vec![1.0, 2.0, 5.0, 10.0],
            fig6_simulated_freqs_hz: vec![0.01, 0.03, 0.1, 0.3, 1.0, 3.0, 10.0, 20.0],
            fig2_lever_arms_m: vec![0.1, 0.5, 1.0],
        }
    }

    /// The settings of a `--quick` run: the same figures and keys, 2 Hz ramps, 2 s
    /// vibrations, short ratio runs and fewer simulated fig. 6 points.
    pub fn quick(seed: u64, trials: usize) -> Self {
        Self {
            quick: true,
            ramp_rate_hz: 2.0,
            inner_arm_rate_hz: 1.0,
            plotted_rows: 400,
            vibration_duration_s: 2.0,
            ratio_duration_s: 0.3,
            fig6_simulated_freqs_hz: vec![0.03, 3.0],
            ..Self::full(seed, trials)
        }
    }

    /// The settings `args` ask for.
    ///
    /// # Errors
    /// an option error for fewer than 200 trials without `--quick`.
    pub fn from_args(args: &Args) -> Result<Self, PaperError> {
        if args.quick {
            return Ok(Self::quick(args.seed, args.trials.unwrap_or(QUICK_TRIALS)));
        }
        let trials = args.trials.unwrap_or(DEFAULT_TRIALS);
        if trials < DEFAULT_TRIALS {
            return Err(leverarm_tools::Error::option(
                "--trials",
                format!(
                    "a reproduction needs at least {DEFAULT_TRIALS} trials, got {trials} \
                     (use --quick for a smaller run)"
                ),
            )
            .into());
        }
        Ok(Self::full(args.seed, trials))
    }

    /// The assumed per-sample gyro white-noise std at `rate_hz`, rad/s.
    pub fn gyro_noise_std(&self, rate_hz: f64) -> f64 {
        common::gyro_noise_std(self.gyro_noise_density_deg_s_sqrt_hz, rate_hz)
    }

    /// Samples of one ramp run.
    fn ramp_samples(&self) -> u64 {
        (self.ramp_duration_s * self.ramp_rate_hz).floor() as u64 + 1
    }

    /// The work outside the Monte Carlo points in simulated samples (for the progress bar):
    /// the single runs (fig. 7: two scenarios, two arrays) and the gyro-only 650 s run.
    fn single_work(&self) -> u64 {
        4 * self.ramp_samples() + 2 * 651
    }

    /// The work of one trial of every Monte Carlo point in simulated samples: the low- and
    /// high-dynamic Monte Carlo, fig. 9, the 650 s runs, fig. 8, the ratio.
    fn trial_work(&self) -> u64 {
        let ramp = self.ramp_samples();
        let arm_samples = (self.ramp_duration_s * self.inner_arm_rate_hz).floor() as u64 + 1;
        let arms = self.inner_arms_cm.len() as u64 * arm_samples;
        let vib = (self.vibration_duration_s * self.vibration_rate_hz).floor() as u64 + 1;
        let freqs = self.vibration_freqs_hz.len() as u64;
        let ratio: u64 = self
            .ratio_rates_hz
            .iter()
            .map(|r| (self.ratio_duration_s * r).floor() as u64 + 1)
            .sum::<u64>()
            * self.ratio_densities_deg_s_sqrt_hz.len() as u64;
        4 * ramp + 2 * arms + 2 * 651 + 2 * vib * freqs + ratio
    }
}

/// Run the reproduction, one shard of it, or a merge.
///
/// # Errors
/// an option error for too few trials or too many shards, [`PaperError::Write`] when `--out`
/// cannot be written (checked before any computation), a merge's parts that do not belong
/// together (nothing is written), [`PaperError::compute`] if a figure cannot be drawn.
pub fn run(args: &Args) -> Result<(), PaperError> {
    if let Some(Command::Merge(m)) = &args.command {
        return merge(m);
    }
    let settings = Settings::from_args(args)?;
    let out = args
        .out
        .as_deref()
        .ok_or_else(|| PaperError::from(leverarm_tools::Error::option("--out", "is required")))?;
    match args.shard {
        Some(shard) => run_shard(&settings, shard, out),
        None => {
            let staging = Staging::create(out, &FILES)?;
            let points = Points::whole(&settings);
            reproduce(&settings, &points, staging, Instant::now())
        }
    }
}

/// Compute the reproduction from `points` (whole, or a merge's), write it through `staging`
/// and list the files on stdout.
fn reproduce(
    settings: &Settings,
    points: &Points,
    mut staging: Staging,
    start: Instant,
) -> Result<(), PaperError> {
    let progress =
        Progress::new(settings.single_work() + settings.trial_work() * points.trials_run() as u64);
    let stages = Stages::new(settings)?;
    let results = stages.monte_carlo(points, &progress)?.ok_or_else(|| {
        PaperError::compute("the Monte Carlo points gave no results (a shard's points)")
    })?;
    stages.finish(settings, results, &mut staging, &progress)?;
    progress.finish();

    let files = staging.files().to_vec();
    let dest = staging.commit()?;
    let elapsed = start.elapsed().as_secs_f64();
    let mut text = format!(
        "leverarm-paper: {} files in {} (seed {}, {} trials{}, {elapsed:.1} s)\n",
        files.len(),
        dest.display(),
        settings.seed,
        settings.trials,
        if settings.quick { ", quick" } else { "" },
    );
    for f in &files {
        text.push_str(&format!("  {}\n", dest.join(f).display()));
    }
    print(&text)
}

/// Run shard `shard` of every Monte Carlo point and write its partial result to `out`.
fn run_shard(settings: &Settings, shard: Shard, out: &Path) -> Result<(), PaperError> {
    let blocks = MonteCarlo::new(settings.seed, settings.trials).blocks();
    if shard.count > blocks {
        return Err(leverarm_tools::Error::option(
            "--shard",
            format!(
                "{} shards of {} trials: at most {blocks} (a shard holds whole blocks of {} \
                 trials; raise --trials or lower N)",
                shard.count,
                settings.trials,
                MonteCarlo::BLOCK_TRIALS
            ),
        )
        .into());
    }
    let file = StagedFile::create(out)?;
    let start = Instant::now();
    let points = Points::shard(settings, shard);
    let progress = Progress::new(settings.trial_work() * points.trials_run() as u64);
    Stages::new(settings)?.monte_carlo(&points, &progress)?;
    progress.finish();
    let trials = points.trials_run();
    let result = points.into_part().ok_or_else(|| {
        PaperError::compute("a shard's points recorded nothing (not a shard's points)")
    })?;
    let range = result.trials.clone();
    file.commit(&partial::to_text(settings, shard, result)?)?;
    print(&format!(
        "leverarm-paper: shard {shard} ({trials} trials, {}..{}, seed {}{}) in {} ({:.1} s)\n",
        range.start,
        range.end,
        settings.seed,
        if settings.quick { ", quick" } else { "" },
        out.display(),
        start.elapsed().as_secs_f64()
    ))
}

/// `leverarm-paper merge`: check the parts, then compute everything but the Monte Carlo
/// points and write the directory the whole run writes.
fn merge(args: &MergeArgs) -> Result<(), PaperError> {
    let start = Instant::now();
    let (settings, parts) = partial::read_set(&args.parts)?;
    let points = Points::merged(&settings, parts)?;
    let staging = Staging::create(&args.out, &FILES)?;
    reproduce(&settings, &points, staging, start)
}

/// Write `text` to stdout; a closed stdout is an error to report, not a panic.
fn print(text: &str) -> Result<(), PaperError> {
    let mut out = std::io::stdout().lock();
    out.write_all(text.as_bytes())
        .and_then(|()| out.flush())
        .map_err(|source| PaperError::Write {
            path: PathBuf::from("stdout"),
            source,
        })
}

fn main() -> ExitCode {
    leverarm_tools::interrupt::install();
    let args = match Args::try_parse() {
        Ok(a) => a,
        Err(e) => {
            use clap::error::ErrorKind;
            if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) {
                let _ = e.print();
                return ExitCode::SUCCESS;
            }
            return fail(&leverarm_tools::Error::Usage(report::clap_paragraph(&e)).into());
        }
    };
    match run(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => fail(&e),
    }
}

/// Print `e` as one line on stderr (a stderr that cannot be written does not matter) and
/// return its exit code.
fn fail(e: &PaperError) -> ExitCode {
    report::print(&report::one_line(&e.to_string()), e.exit_code())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trials_are_checked() {
        let args = |trials, quick| Args {
            command: None,
            out: Some(PathBuf::from("x")),
            trials,
            seed: 1,
            quick,
            shard: None,
        };
        assert_eq!(Settings::from_args(&args(None, false)).unwrap().trials, 200);
        assert_eq!(Settings::from_args(&args(None, true)).unwrap().trials, 16);
        assert_eq!(Settings::from_args(&args(Some(3), true)).unwrap().trials, 3);
        let e = Settings::from_args(&args(Some(199), false)).unwrap_err();
        assert!(e.to_string().starts_with("--trials: "), "{e}");
        assert!(parse_trials("0").is_err() && parse_trials("x").is_err());
        assert_eq!(parse_trials(" 7 ").unwrap(), 7);
    }
}
