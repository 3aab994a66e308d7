//! The error type of the MIMU4444 runs, [`MimuError`]: one line naming the file, log, option
//! or sensor at fault; exit code 2 for a bad command line, 1 for the rest. The part every
//! program of the workspace shares is [`leverarm_tools::Error`].

use leverarm::calibration::CalibrationError;
use leverarm::error::{CorrectionError, LayoutError, ParameterError, SolveError};
use std::path::PathBuf;

/// Everything that can go wrong in a MIMU4444 run.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum MimuError {
    /// The command line, or a result that cannot be produced.
    #[error(transparent)]
    Common(#[from] leverarm_tools::Error),
    /// An input file cannot be read.
    #[error("cannot read `{}`: {source}", path.display())]
    Read {
        /// The file at fault.
        path: PathBuf,
        /// The operating system's reason.
        #[source]
        source: std::io::Error,
    },
    /// An output file or directory cannot be written.
    #[error("cannot write `{}`: {source}", path.display())]
    Write {
        /// The file or directory at fault.
        path: PathBuf,
        /// The operating system's reason.
        #[source]
        source: std::io::Error,
    },
    /// The geometry file does not hold the nominal positions.
    #[error("`{}`: {message}", path.display())]
    Geometry {
        /// The file at fault.
        path: PathBuf,
        /// What is wrong, with its line.
        message: String,
    },
    /// A log holds no packet, or too few to calibrate.
    #[error("`{}`: {message}", path.display())]
    Log {
        /// The log at fault.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// The data directory holds no log.
    #[error("`{}`: no log `exp_*.bin` in it", path.display())]
    NoLogs {
        /// The directory.
        path: PathBuf,
    },
    /// The library refused a log or a layout.
    #[error("{log}: {source}")]
    Calibration {
        /// The log (its file name) and step.
        log: String,
        /// The library's reason.
        #[source]
        source: CalibrationError,
    },
}

impl From<LayoutError> for MimuError {
    fn from(e: LayoutError) -> Self {
        MimuError::compute(format!("layout: {e}"))
    }
}

impl From<ParameterError> for MimuError {
    fn from(e: ParameterError) -> Self {
        MimuError::compute(format!("parameter: {e}"))
    }
}

impl From<SolveError> for MimuError {
    fn from(e: SolveError) -> Self {
        MimuError::compute(format!("estimator design: {e}"))
    }
}

impl From<CorrectionError> for MimuError {
    fn from(e: CorrectionError) -> Self {
        MimuError::compute(format!("correction: {e}"))
    }
}

impl MimuError {
    /// A result that cannot be produced.
    pub fn compute(message: impl Into<String>) -> Self {
        leverarm_tools::Error::Compute(message.into()).into()
    }

    /// The process exit code: 2 for usage and option errors, 1 for the rest.
    pub fn exit_code(&self) -> u8 {
        match self {
            MimuError::Common(e) => e.exit_code(),
            _ => 1,
        }
    }
}
