//! `leverarm simulate`: one seeded run of a paper scenario through the sensor models, as CSV.
//!
//! The scenarios are the paper's section 4 motions ([`Scenario`]): `low-dynamic` (0.01 °/s²
//! per axis from rest, §4.2.1), `high-dynamic` (0.5 °/s², §4.2.2) and `vibration` (eq. 5–6
//! with θ_m = γ_m = `--amplitude` degrees at `--freq` Hz, §4.2.3). The sensors default to the
//! paper's error models (section 4): every array accelerometer and every triad axis gets a
//! constant bias drawn from N(0, 1e-4 g) and no white noise; the gyro has the constant error
//! +0.2 °/s on every axis and no white noise. Four options change them: `--accel-bias`,
//! `--accel-noise` (array and triad alike; a layout file's own `noise_std` wins for its
//! sensor), `--gyro-error` and `--gyro-noise`.
//!
//! Output columns, in this order (SI units, numbers in shortest round-trip form):
//!
//! | columns | what |
//! |---|---|
//! | `t` | time, s |
//! | `wx,wy,wz` | gyro reading (with its errors), rad/s |
//! | `a1` … `aN` | array readings (with their errors), m/s², in layout order |
//! | `fx,fy,fz` | triad at `--lever-arm` (with its errors), m/s² |
//! | `true_wx,true_wy,true_wz` | true body rate ω at the reference point, rad/s |
//! | `true_wdx,true_wdy,true_wdz` | true angular acceleration ω̇, rad/s² |
//! | `true_fx,true_fy,true_fz` | true specific force at the reference point, m/s² |
//!
//! so the file feeds `leverarm solve` (it reads `t`, `wx,wy,wz`, `a1…aN`) and `leverarm
//! compensate` (`t`, `wx,wy,wz`, `fx,fy,fz`) unchanged. The run is trial 0 of `--seed`
//! ([`Trial`]): the same seed gives the same bytes on any machine and thread count. The
//! samples are streamed ([`leverarm::sim::Sampler`]) into a temporary file that is renamed
//! onto `--output` only when the whole run is written.

use crate::CliError;
use crate::layouts::LayoutArgs;
use crate::options::{
    ACCEL_STD_OR_ZERO, AMPLITUDE_DEG, DURATION, GYRO_ERROR, GYRO_STD, POSITION, SAMPLE_RATE,
    VIBRATION_FREQ,
};
use crate::output::{CsvOut, Input, Output, check_space};
use leverarm::sim::{
    AccelErrorModel, GyroErrorModel, Sampling, Scenario, SensorModel, SimError, Simulation,
    TriadModel, Trial,
};
use nalgebra::Vector3;
use std::path::PathBuf;

/// The scenario as a command-line value.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ScenarioArg {
    /// Paper 4.2.1: ω̇ = 0.01 °/s² on every axis from rest.
    LowDynamic,
    /// Paper 4.2.2: ω̇ = 0.5 °/s² on every axis from rest (ω reaches 325 °/s at 650 s).
    HighDynamic,
    /// Paper 4.2.3, eq. 5–6: θ = θ_m sin Ωt, γ = γ_m cos Ωt (needs --freq).
    Vibration,
}

/// Options of `leverarm simulate`.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// The motion.
    #[arg(long, value_enum)]
    pub scenario: ScenarioArg,
    /// Vibration frequency Ω/2π, Hz, in [1e-6, 10000] (required with --scenario vibration,
    /// only there).
    #[arg(long, value_name = "HZ", value_parser = |s: &str| VIBRATION_FREQ.parse(s), allow_hyphen_values = true)]
    pub freq: Option<f64>,
    /// Vibration amplitude θ_m = γ_m, degrees, in [0, 90] (default 10, the paper's;
    /// vibration only).
    #[arg(long, value_name = "DEG", value_parser = |s: &str| AMPLITUDE_DEG.parse(s), allow_hyphen_values = true)]
    pub amplitude: Option<f64>,
    /// Simulated time, s, in [1e-6, 1e10] (the paper: 650 for the ramps, 40 for the
    /// vibration).
    #[arg(long, value_name = "S", value_parser = |s: &str| DURATION.parse(s), allow_hyphen_values = true)]
    pub duration: f64,
    /// Sample rate, Hz, in [0.001, 1e7]; samples at t = k/rate for k = 0 … ⌊duration·rate⌋.
    #[arg(long, value_name = "HZ", value_parser = |s: &str| SAMPLE_RATE.parse(s), allow_hyphen_values = true)]
    pub rate: f64,
    /// Seed of every random draw (the run is trial 0 of this seed).
    #[arg(long, value_name = "N")]
    pub seed: u64,
    /// Which accelerometer array.
    #[command(flatten)]
    pub layout: LayoutArgs,
    /// Position of the triad from the reference point, m (default 1,0,0: the paper's outer
    /// lever arm r = 1 m along body x), each in [-1000, 1000]. Negative values:
    /// --lever-arm=-1,0,0.
    #[arg(long, value_name = "RX,RY,RZ", value_parser = |s: &str| POSITION.parse_vec3(s), allow_hyphen_values = true)]
    pub lever_arm: Option<Vector3<f64>>,
    /// Constant gyro error Δω, rad/s per axis (default 0.2 °/s = 0.00349 rad/s on every
    /// axis, the paper's), each in [-100, 100].
    #[arg(long, value_name = "DX,DY,DZ", value_parser = |s: &str| GYRO_ERROR.parse_vec3(s), allow_hyphen_values = true)]
    pub gyro_error: Option<Vector3<f64>>,
    /// Gyro white-noise std per sample and axis, rad/s, in [0, 100] (default 0, as the
    /// paper).
    #[arg(long, value_name = "SIGMA", value_parser = |s: &str| GYRO_STD.parse(s), allow_hyphen_values = true)]
    pub gyro_noise: Option<f64>,
    /// Std of the constant accelerometer bias drawn per sensor and triad axis, m/s² (default
    /// 1e-4 g = 9.80665e-4, the paper's), in [0, 10000].
    #[arg(long, value_name = "SIGMA", value_parser = |s: &str| ACCEL_STD_OR_ZERO.parse(s), allow_hyphen_values = true)]
    pub accel_bias: Option<f64>,
    /// Accelerometer white-noise std per sample, m/s², array and triad (default 0, as the
    /// paper; a layout file's own noise_std wins for its sensor), in [0, 10000].
    #[arg(long, value_name = "SIGMA", value_parser = |s: &str| ACCEL_STD_OR_ZERO.parse(s), allow_hyphen_values = true)]
    pub accel_noise: Option<f64>,
    /// Output CSV, written atomically (it appears only when complete; a FIFO or device is
    /// written as rows come). Never the layout file.
    #[arg(long, value_name = "CSV")]
    pub output: PathBuf,
}

/// About how many bytes a cell of the output takes, with its separator (a full-precision
/// number such as `-0.0015206483008498208` takes 22, a zero 2), for [`check_space`].
pub const BYTES_PER_CELL: f64 = 18.0;

/// The scenario the options name.
///
/// # Errors
/// [`CliError::option`] for `--freq` missing with `vibration` or given with a ramp, and for
/// `--amplitude` given with a ramp.
pub fn scenario(args: &Args) -> Result<Scenario, CliError> {
    let only_vibration =
        |option: &'static str| CliError::option(option, "only applies to --scenario vibration");
    match args.scenario {
        ScenarioArg::LowDynamic | ScenarioArg::HighDynamic => {
            if args.freq.is_some() {
                return Err(only_vibration("--freq"));
            }
            if args.amplitude.is_some() {
                return Err(only_vibration("--amplitude"));
            }
            Ok(if args.scenario == ScenarioArg::LowDynamic {
                Scenario::LowDynamic
            } else {
                Scenario::HighDynamic
            })
        }
        ScenarioArg::Vibration => {
            let freq_hz = args
                .freq
                .ok_or_else(|| CliError::option("--freq", "required with --scenario vibration"))?;
            Ok(Scenario::Vibration {
                freq_hz,
                amplitude_deg: args
                    .amplitude
                    .unwrap_or(Scenario::PAPER_VIBRATION_AMPLITUDE_DEG),
            })
        }
    }
}

/// The [`CliError`] of a simulator error, naming the option behind the parameter.
pub fn sim_error(e: SimError) -> CliError {
    let option = match &e {
        SimError::Parameter(p) => match p.field {
            "rate_hz" => "--rate",
            "duration_s" => "--duration",
            "freq_hz" => "--freq",
            "amplitude_deg" => "--amplitude",
            "triad.lever_arm" => "--lever-arm",
            "gyro.constant_error" => "--gyro-error",
            "gyro.noise_std" => "--gyro-noise",
            "accel.bias_std" => "--accel-bias",
            "accel.noise_std" => "--accel-noise",
            _ => "--scenario",
        },
        SimError::TooManySamples { .. } | SimError::Allocation { .. } => "--duration",
        SimError::Layout(_) => "--layout",
        _ => "--scenario",
    };
    CliError::option(option, e.to_string())
}

/// The output header for a layout of `n` sensors.
pub fn header(n: usize) -> Vec<String> {
    let mut h: Vec<String> = ["t", "wx", "wy", "wz"].map(str::to_owned).to_vec();
    h.extend((1..=n).map(|i| format!("a{i}")));
    h.extend(
        [
            "fx", "fy", "fz", "true_wx", "true_wy", "true_wz", "true_wdx", "true_wdy", "true_wdz",
            "true_fx", "true_fy", "true_fz",
        ]
        .map(str::to_owned),
    );
    h
}

/// Run the simulation.
///
/// # Errors
/// Layout errors, option errors ([`scenario`], [`sim_error`]), write errors.
pub fn run(args: &Args) -> Result<(), CliError> {
    let scenario = scenario(args)?;
    let layout = args.layout.load()?;
    let sampling = Sampling::new(args.rate, args.duration).map_err(sim_error)?;

    let accel = AccelErrorModel::new(
        args.accel_bias.unwrap_or(AccelErrorModel::PAPER_BIAS_STD),
        args.accel_noise.unwrap_or(0.0),
    )
    .map_err(sim_error)?;
    let paper_gyro = GyroErrorModel::from_paper();
    let gyro = GyroErrorModel::new(
        args.gyro_error.unwrap_or(paper_gyro.constant_error()),
        args.gyro_noise.unwrap_or(0.0),
    )
    .map_err(sim_error)?;
    let triad = TriadModel::new(args.lever_arm.unwrap_or(TriadModel::PAPER_LEVER_ARM), accel)
        .map_err(sim_error)?;
    let sensors = SensorModel::new(&layout, accel, gyro)
        .map_err(sim_error)?
        .with_triad(triad);
    let sim = Simulation::from_scenario(&scenario, sampling, sensors).map_err(sim_error)?;

    let n = layout.sensors().len();
    let header = header(n);
    let rows = sampling.samples();
    check_space(
        "--duration",
        &args.output,
        rows as f64 * header.len() as f64 * BYTES_PER_CELL,
        &format!(
            "{rows} rows of {} numbers at --rate {}",
            header.len(),
            leverarm_tools::Num(args.rate)
        ),
    )?;
    let inputs: Vec<Input<'_>> = args
        .layout
        .layout
        .iter()
        .map(|path| Input {
            option: "--layout",
            path,
        })
        .collect();
    let out = Output::create("--output", &args.output, &inputs)?;
    let mut out = CsvOut::new(out, &header)?;
    let mut sampler = sim.sampler(Trial::new(args.seed, 0));
    let mut row = Vec::with_capacity(n + 16);
    while let Some(s) = sampler.next_sample() {
        row.clear();
        row.push(s.t);
        row.extend(s.gyro.iter());
        row.extend_from_slice(s.array);
        // the simulation always has a triad (added above)
        row.extend(s.triad.unwrap_or_else(Vector3::zeros).iter());
        row.extend(s.truth.rate.iter());
        row.extend(s.truth.angular_acceleration.iter());
        row.extend(s.truth.specific_force.iter());
        out.row(&row, &[])?;
    }
    out.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_has_every_column_once() {
        let h = header(6);
        assert_eq!(h.len(), 4 + 6 + 12);
        assert_eq!(h[4], "a1");
        assert_eq!(h[9], "a6");
        let mut sorted = h.clone();
        sorted.sort();
        sorted.dedup();
        assert_eq!(sorted.len(), h.len());
    }

    #[test]
    fn sim_errors_name_the_option() {
        let e = sim_error(Sampling::new(1e9, 1e9).unwrap_err());
        assert!(e.to_string().starts_with("--duration: "), "{e}");
        let e = sim_error(AccelErrorModel::new(-1.0, 0.0).unwrap_err());
        assert!(e.to_string().starts_with("--accel-bias: "), "{e}");
    }
}
