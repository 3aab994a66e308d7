//! `leverarm montecarlo`: seeded trials of the sensor errors through the estimator, and the
//! sample statistics of its errors beside the analytic budget (`docs/cli.md`,
//! `docs/scale-out.md`).
//!
//! Each trial ([`trial`]) estimates one noisy sample of a known truth; the errors' exact
//! sums ([`moments`]) give the sample mean and covariance of the ω̇ errors (and gyro-aided
//! f, fused f and ω), which [`report`] writes beside the budget's: the mean of the
//! noise-free sample, the std of `leverarm budget` (`wdot_std`, `force_covariance`) or, with
//! `--mode fused`, of its Cramér–Rao bound. With `--shard K/N` the run does trials
//! `⌊(K−1)T/N⌋ .. ⌊KT/N⌋` only and writes a partial result that `leverarm merge` combines,
//! with the other shards, into the bytes of the whole run.

pub mod moments;
pub mod report;
pub mod trial;

use crate::CliError;
use crate::cmd::budget;
use crate::design::{DesignArgs, GyroArgs, ModeArg, fused_design};
use crate::layouts::LayoutArgs;
use crate::options::{GYRO_ERROR, RATE};
use crate::output::{Input, Output};
use leverarm::sim::MonteCarlo;
use leverarm_tools::json::pretty;
use leverarm_tools::shard::{FORMAT, Partial, Shard};
use moments::{Moments, MomentsText};
use nalgebra::Vector3;
use report::Reference;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;
use trial::{Estimator, TrialModel};

/// The most trials of one run.
pub const MAX_TRIALS: usize = 1_000_000_000_000;

/// Options of `leverarm montecarlo`.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// Which layout.
    #[command(flatten)]
    pub layout: LayoutArgs,
    /// How to design the estimator.
    #[command(flatten)]
    pub design: DesignArgs,
    /// The gyro of --mode fused: its noise is drawn in every trial.
    #[command(flatten)]
    pub gyro: GyroArgs,
    /// True body rate ω of every trial, rad/s, each in [-1e4, 1e4] (default 0,0,0).
    /// Negative values: --omega=-1,2,3.
    #[arg(long, value_name = "WX,WY,WZ", value_parser = |s: &str| RATE.parse_vec3(s), allow_hyphen_values = true)]
    pub omega: Option<Vector3<f64>>,
    /// Constant gyro error Δω added to the gyro's reading, rad/s, each in [-100, 100].
    #[arg(long, value_name = "DX,DY,DZ", value_parser = |s: &str| GYRO_ERROR.parse_vec3(s), allow_hyphen_values = true)]
    pub gyro_error: Option<Vector3<f64>>,
    /// Number of trials, from 2 to 1e12.
    #[arg(long, value_name = "N", value_parser = parse_trials)]
    pub trials: usize,
    /// Base seed: trial i draws from (seed, i) only.
    #[arg(long, value_name = "S", default_value_t = 0)]
    pub seed: u64,
    /// Run shard K of N (1-based) only and write a partial result for `leverarm merge`.
    #[arg(long, value_name = "K/N", value_parser = Shard::parse)]
    pub shard: Option<Shard>,
    /// The statistics (JSON; with --shard, the partial result), written atomically.
    #[arg(long, value_name = "FILE")]
    pub output: PathBuf,
}

fn parse_trials(s: &str) -> Result<usize, String> {
    let t = s.trim();
    match t.parse::<usize>() {
        Ok(n) if (2..=MAX_TRIALS).contains(&n) => Ok(n),
        _ => Err(format!(
            "must be an integer from 2 to {MAX_TRIALS}, got {}",
            crate::text::cap(t, 40)
        )),
    }
}

/// The `result` of a montecarlo partial: what the report needs besides the moments.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Part {
    /// The budget side and the run's identity.
    pub reference: Reference,
    /// The shard's trials.
    pub moments: MomentsText,
}

/// The command name in partial results.
pub const COMMAND: &str = "montecarlo";

impl Args {
    /// Refuse options the mode does not use.
    fn check_options(&self) -> Result<(), CliError> {
        self.gyro.check_unused(self.design.mode)?;
        if self.design.mode != ModeArg::Fused && self.gyro.gyro_noise.is_some() {
            return Err(CliError::option(
                "--gyro-noise",
                "only applies to --mode fused (the linear estimators' trials have no gyro \
                 noise)",
            ));
        }
        Ok(())
    }

    /// The budget command of the same layout and options.
    fn budget_args(&self) -> budget::Args {
        budget::Args {
            layout: self.layout.clone(),
            design: self.design.clone(),
            gyro: self.gyro.clone(),
            omega: self.omega,
            gyro_error: self.gyro_error,
            lever_arm: None,
            dt: None,
        }
    }
}

/// The options that make a run what it is, as the `options` of its partial results: the
/// layout by content, every value that changes a trial, and the program's version.
fn identity(args: &Args, layout: &leverarm::array::Layout) -> Result<serde_json::Value, CliError> {
    let layout = serde_json::to_value(layout)
        .map_err(|e| CliError::compute(format!("cannot serialise the layout: {e}")))?;
    let v3 = |v: Option<Vector3<f64>>| v.map(|v| [v.x, v.y, v.z]);
    Ok(serde_json::json!({
        "version": env!("CARGO_PKG_VERSION"),
        "layout": layout,
        "mode": args.design.mode,
        "accel_noise": args.design.accel_noise,
        "omega": v3(args.omega),
        "gyro_error": v3(args.gyro_error),
        "gyro_noise": args.gyro.gyro_noise,
        "gyro_range": args.gyro.gyro_range,
        "without_gyro": args.gyro.without_gyro,
        "trials": args.trials,
        "seed": args.seed,
    }))
}

/// The trial model of the options, and the reference of the report.
fn prepare(args: &Args) -> Result<(TrialModel, Reference, leverarm::array::Layout), CliError> {
    args.check_options()?;
    let source = args.layout.source()?;
    let layout = crate::layouts::load_layout(&source)?;
    // the linear design (for fused, its gyro-aided part) fails here when not identifiable
    let linear = args.design.design(&layout, &source)?;
    let budget = budget::report(&args.budget_args())?;
    let noise_std = linear.noise_std().to_vec();
    let estimator = match args.design.mode {
        ModeArg::Fused => Estimator::Fused {
            estimator: Box::new(
                fused_design(&args.design, &args.gyro, &layout, &source)?.into_estimator(),
            ),
            gyro_noise: args
                .gyro
                .gyro_noise
                .filter(|_| !args.gyro.without_gyro)
                .unwrap_or(0.0),
            gyro_range: args.gyro.gyro_range,
        },
        _ => Estimator::Linear(Box::new(linear.into_estimator())),
    };
    let model = TrialModel::new(
        &layout,
        estimator,
        noise_std,
        args.omega.unwrap_or_else(Vector3::zeros),
        args.gyro_error.unwrap_or_else(Vector3::zeros),
    );
    let reference = Reference::new(args, &layout, &model, &budget)?;
    Ok((model, reference, layout))
}

/// The progress bar on stderr (hidden when stderr is not a terminal).
fn progress_bar(total: usize) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::with_draw_target(
        Some(total as u64),
        indicatif::ProgressDrawTarget::stderr(),
    );
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{spinner} montecarlo [{elapsed_precise}] {pos}/{len} trials (eta {eta})",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar
}

/// Run the trials of `range` and sum their deviations from the noise-free errors.
fn run_trials(
    args: &Args,
    model: &TrialModel,
    reference: &Reference,
    range: std::ops::Range<usize>,
) -> Result<Moments, CliError> {
    let d = model.dimension();
    let e0 = &reference.noise_free;
    let sensors = reference.sensors;
    let bar = progress_bar(range.len());
    let mc = MonteCarlo::new(args.seed, args.trials);
    let moments = mc.fold_range_with_progress(
        range,
        || (Moments::new(d), vec![0.0; sensors]),
        |(m, buffer), trial| {
            let (e, converged) = model.trial(trial, buffer);
            let mut dev = [0.0; 9];
            for i in 0..d {
                dev[i] = e[i] - e0[i];
            }
            m.add(&dev[..d], converged);
        },
        |(a, buffer), (b, _)| (a.merge(b), buffer),
        |done, _| {
            if done % 4096 == 0 {
                bar.set_position(done as u64);
            }
        },
    );
    let moments = moments.0;
    bar.finish_and_clear();
    Ok(moments)
}

/// Run the Monte Carlo (or one shard of it) and write its statistics (or partial result).
///
/// # Errors
/// Option, layout and design errors (a layout the mode cannot identify), a fused bound that
/// does not exist at `--omega`, a non-finite statistic (naming its key), write errors.
pub fn run(args: &Args) -> Result<(), CliError> {
    let (model, reference, layout) = prepare(args)?;
    let inputs: Vec<Input<'_>> = args
        .layout
        .layout
        .iter()
        .map(|path| Input {
            option: "--layout",
            path,
        })
        .collect();
    let mut out = Output::create("--output", &args.output, &inputs)?;
    let range = match args.shard {
        Some(s) => s.range(args.trials),
        None => 0..args.trials,
    };
    let moments = run_trials(args, &model, &reference, range)?;
    let text = match args.shard {
        None => report::write(&reference, &moments)?,
        Some(shard) => {
            let part = Partial {
                format: FORMAT.to_owned(),
                command: COMMAND.to_owned(),
                options: identity(args, &layout)?,
                shard,
                result: Part {
                    reference,
                    moments: MomentsText::from(&moments),
                },
            };
            pretty(&part)?
        }
    };
    out.emit(format_args!("{text}\n"))?;
    out.finish()
}

/// Merge the shards of one run (checked to belong together, in shard order) into the text
/// the whole run writes.
///
/// # Errors
/// [`CliError::compute`] naming the file whose result is malformed or whose reference differs,
/// trial counts that do not add up to `--trials`; a non-finite statistic.
pub fn merge(parts: Vec<(PathBuf, serde_json::Value)>) -> Result<String, CliError> {
    let mut total: Option<(Reference, Moments)> = None;
    for (path, value) in parts {
        let file = path.display().to_string();
        let part: Part = serde_json::from_value(value).map_err(|e| {
            CliError::compute(format!("merge: `{file}`: not a montecarlo result: {e}"))
        })?;
        let m = part.moments.moments(part.reference.dimension(), &file)?;
        total = Some(match total {
            None => (part.reference, m),
            Some((r, acc)) => {
                if r != part.reference {
                    return Err(CliError::compute(format!(
                        "merge: `{file}`: its reference (budget, noise-free errors) differs \
                         from the first shard's"
                    )));
                }
                (r, acc.merge(m))
            }
        });
    }
    let Some((reference, moments)) = total else {
        return Err(CliError::compute(
            "merge: no partial results given".to_owned(),
        ));
    };
    if moments.count != reference.trials as u64 {
        return Err(CliError::compute(format!(
            "merge: the shards hold {} trials, the run has --trials {}",
            moments.count, reference.trials
        )));
    }
    report::write(&reference, &moments)
}
