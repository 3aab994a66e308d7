//! `--mode` and `--accel-noise` ([`DesignArgs`]): designing or analysing the estimator of a
//! layout, with a failed factorisation reported against the layout at fault; and the gyro of
//! the fused design, `--gyro-noise`, `--gyro-range`, `--without-gyro` ([`GyroArgs`]).

use crate::error::CliError;
use crate::layouts::LayoutSource;
use crate::options::{ACCEL_STD, GYRO_NOISE, GYRO_RANGE};
use leverarm::array::Layout;
use leverarm::design::{
    AccelNoise, Design, DesignOptions, FusedDesign, FusedOptions, GyroTriad, Observability,
};
use leverarm::error::SolveError;
use leverarm::solve::Mode;

/// The estimator mode as a command-line value (`gyro-free`, `gyro-aided`, `fused`).
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Default,
    clap::ValueEnum,
    serde::Serialize,
    serde::Deserialize,
)]
#[serde(rename_all = "kebab-case")]
pub enum ModeArg {
    /// Accelerometers only; f and the centripetal terms are nuisance parameters.
    #[default]
    GyroFree,
    /// The gyro's ω removes the centripetal terms; f and ω̇ are estimated.
    GyroAided,
    /// Maximum likelihood of ω, ω̇ and f together from the array and the gyro (the centripetal
    /// terms carry information about ω); its linear part is the gyro-aided design.
    Fused,
}

impl ModeArg {
    /// The linear design's mode: a fused design is built on the gyro-aided one.
    pub fn linear(self) -> Mode {
        match self {
            ModeArg::GyroFree => Mode::GyroFree,
            ModeArg::GyroAided | ModeArg::Fused => Mode::GyroAided,
        }
    }
}

/// The gyro of a fused design: `--gyro-noise`, `--gyro-range`, `--without-gyro`. Flatten with
/// `#[command(flatten)]`.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct GyroArgs {
    /// Gyro white-noise std per sample and axis, rad/s, in [1e-9, 100]; --mode fused needs
    /// it unless --without-gyro.
    #[arg(long, value_name = "SIGMA", value_parser = |s: &str| GYRO_NOISE.parse(s), allow_hyphen_values = true)]
    pub gyro_noise: Option<f64>,
    /// Gyro range per channel, rad/s, in [0.001, 10000] (default: never saturates; --mode
    /// fused). A reading at or beyond it is saturated and dropped from the likelihood for
    /// that sample: the array carries ω there.
    #[arg(long, value_name = "RAD_S", value_parser = |s: &str| GYRO_RANGE.parse(s), allow_hyphen_values = true)]
    pub gyro_range: Option<f64>,
    /// Fused estimation from the array alone (the gyro-free nonlinear mode): ω up to sign,
    /// the sign kept from the previous sample (--mode fused; needs N ≥ 12 generic sensors).
    #[arg(long, conflicts_with_all = ["gyro_noise", "gyro_range"])]
    pub without_gyro: bool,
}

impl GyroArgs {
    /// Refuse gyro options in a mode that does not use them (`mode` is not fused).
    ///
    /// # Errors
    /// [`CliError::option`] naming the first such option.
    pub fn check_unused(&self, mode: ModeArg) -> Result<(), CliError> {
        if mode == ModeArg::Fused {
            return Ok(());
        }
        let given = [
            ("--gyro-range", self.gyro_range.is_some()),
            ("--without-gyro", self.without_gyro),
        ];
        match given.iter().find(|(_, g)| *g) {
            Some((option, _)) => Err(CliError::option(option, "only applies to --mode fused")),
            None => Ok(()),
        }
    }

    /// The gyro triads of the fused design: one from `--gyro-noise` (and `--gyro-range`), or
    /// none with `--without-gyro`.
    ///
    /// # Errors
    /// [`CliError::option`] when neither `--gyro-noise` nor `--without-gyro` is given.
    pub fn triads(&self) -> Result<Vec<GyroTriad>, CliError> {
        if self.without_gyro {
            return Ok(Vec::new());
        }
        let Some(sigma) = self.gyro_noise else {
            return Err(CliError::option(
                "--gyro-noise",
                "--mode fused needs the gyro's white-noise std per sample, rad/s (or \
                 --without-gyro for the array alone)",
            ));
        };
        let triad = GyroTriad::new(sigma)
            .map_err(|e| CliError::option("--gyro-noise", format!("--mode fused: {e}")))?;
        let triad = match self.gyro_range {
            Some(r) => triad
                .with_range(r)
                .map_err(|e| CliError::option("--gyro-range", e.to_string()))?,
            None => triad,
        };
        Ok(vec![triad])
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
    /// The library mode of the linear design (gyro-aided for `fused`).
    pub fn mode(&self) -> Mode {
        self.mode.linear()
    }

    /// The noise model: `--accel-noise` (or 1e-4 g) for every sensor without its own
    /// `noise_std`; a sensor's own value wins.
    pub fn noise(&self) -> AccelNoise {
        AccelNoise::FromLayoutOr(self.accel_noise.unwrap_or(AccelNoise::PAPER_DEFAULT_STD))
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

/// Design the fused estimator of `layout` with the gyro of `gyro` (default options).
///
/// # Errors
/// As [`DesignArgs::design`] for the gyro-aided linear part; [`GyroArgs::triads`];
/// [`SolveError::RateNotIdentifiable`] without a gyro when the array alone cannot determine ω.
pub fn fused_design(
    design: &DesignArgs,
    gyro: &GyroArgs,
    layout: &Layout,
    source: &LayoutSource,
) -> Result<FusedDesign, CliError> {
    let triads = gyro.triads()?;
    FusedDesign::new(layout, &design.noise(), &triads, &FusedOptions::default())
        .map_err(|e| design_error(e, source, Mode::GyroAided))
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
