//! The error type of the reproduction, [`PaperError`]: one line naming the option or file at
//! fault; exit code 2 for a bad option, 1 for the rest. The part every program of the
//! workspace shares (a bad command line, a result that cannot be produced) is
//! [`leverarm_tools::Error`].

use leverarm::error::{LayoutError, ParameterError, SolveError};
use std::path::PathBuf;

/// Everything that can go wrong in a reproduction.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PaperError {
    /// The command line (unparsable, or an option out of its domain) or a figure or number
    /// that cannot be produced (with the fixed settings, a bug).
    #[error(transparent)]
    Common(#[from] leverarm_tools::Error),
    /// An output file or directory cannot be written.
    #[error("cannot write `{}`: {source}", path.display())]
    Write {
        /// The file or directory at fault.
        path: PathBuf,
        /// The operating system's reason.
        #[source]
        source: std::io::Error,
    },
}

impl From<leverarm_tools::staging::StageError> for PaperError {
    fn from(e: leverarm_tools::staging::StageError) -> Self {
        PaperError::Write {
            path: e.path,
            source: e.source,
        }
    }
}

impl From<SolveError> for PaperError {
    fn from(e: SolveError) -> Self {
        PaperError::compute(format!("estimator design: {e}"))
    }
}

impl From<ParameterError> for PaperError {
    fn from(e: ParameterError) -> Self {
        PaperError::compute(format!("parameter: {e}"))
    }
}

impl From<LayoutError> for PaperError {
    fn from(e: LayoutError) -> Self {
        PaperError::compute(format!("layout: {e}"))
    }
}

impl PaperError {
    /// A figure or number that cannot be produced.
    pub fn compute(message: impl Into<String>) -> Self {
        leverarm_tools::Error::Compute(message.into()).into()
    }

    /// The process exit code: 2 for usage and option errors, 1 for the rest.
    pub fn exit_code(&self) -> u8 {
        match self {
            PaperError::Common(e) => e.exit_code(),
            PaperError::Write { .. } => 1,
        }
    }
}
