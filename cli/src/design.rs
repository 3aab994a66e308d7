//! `--mode` and `--accel-noise` ([`DesignArgs`]): designing or analysing the estimator of a
//! layout, with a failed factorisation reported against the layout at fault.

use crate::error::CliError;
use crate::layouts::LayoutSource;
use crate::options::ACCEL_STD;
use leverarm::array::Layout;
use leverarm::solve::{AccelNoise, Design, DesignOptions, Observability};
use leverarm::{Mode, SolveError};

/// The estimator mode as a command-line value (`gyro-free`, `gyro-aided`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum ModeArg {
    /// Accelerometers only; f and the centripetal terms are nuisance parameters.
    #[default]
    GyroFree,
    /// The gyro's ω removes the centripetal terms; f and ω̇ are estimated.
    GyroAided,
}

impl From<ModeArg> for Mode {
    fn from(m: ModeArg) -> Self {
        match m {
            ModeArg::GyroFree => Mode::GyroFree,
            ModeArg::GyroAided => Mode::GyroAided,
        }
    }
}

/// `--mode` and `--accel-noise`: how to design the estimator. Flatten with
/// `#[command(flatten)]`.
#[derive(Debug, Clone, clap::Args)]
pub struct DesignArgs {
    /// Estimator mode.
    #[arg(long, value_enum, default_value_t = ModeArg::GyroFree)]
    pub mode: ModeArg,
    /// Accelerometer white-noise std, m/s², in [1e-12, 10000], for sensors without their own
    /// `noise_std` (default 1e-4 g = 9.80665e-4).
    #[arg(long, value_name = "SIGMA", value_parser = |s: &str| ACCEL_STD.parse(s), allow_hyphen_values = true)]
    pub accel_noise: Option<f64>,
}

impl DesignArgs {
    /// The library mode.
    pub fn mode(&self) -> Mode {
        self.mode.into()
    }

    /// The noise model: `--accel-noise` (or 1e-4 g) for every sensor without its own
    /// `noise_std`; a sensor's own value wins.
    pub fn noise(&self) -> AccelNoise {
        AccelNoise::Default(self.accel_noise.unwrap_or(AccelNoise::PAPER_DEFAULT_STD))
    }

    /// Design the estimator of `layout` (default rank tolerance); `source` names it in a
    /// factorisation failure.
    ///
    /// # Errors
    /// [`CliError::Solve`], e.g. [`SolveError::NotIdentifiable`] (its message suggests
    /// gyro-aided mode when gyro-free fails); [`CliError::Factorization`].
    pub fn design(&self, layout: &Layout, source: &LayoutSource) -> Result<Design, CliError> {
        Design::new(
            layout,
            &self.noise(),
            self.mode(),
            &DesignOptions::default(),
        )
        .map_err(|e| design_error(e, source, self.mode()))
    }

    /// Analyse `layout` without designing: identifiability is an answer here.
    ///
    /// # Errors
    /// [`CliError::Solve`] for an unusable noise model, [`CliError::Factorization`].
    pub fn analyse(
        &self,
        layout: &Layout,
        source: &LayoutSource,
    ) -> Result<Observability, CliError> {
        Design::analyse(
            layout,
            &self.noise(),
            self.mode(),
            &DesignOptions::default(),
        )
        .map_err(|e| design_error(e, source, self.mode()))
    }
}

/// The [`CliError`] of a design error: a failed factorisation names the layout and mode.
pub fn design_error(e: SolveError, source: &LayoutSource, mode: Mode) -> CliError {
    match e {
        SolveError::Factorization { stage } => CliError::Factorization {
            layout: source.describe(),
            mode,
            stage,
        },
        e => CliError::Solve(e),
    }
}

/// The column names `a1` … `aN` of the readings of a layout of `n` sensors.
pub fn reading_columns(n: usize) -> Vec<String> {
    (1..=n).map(|i| format!("a{i}")).collect()
}
