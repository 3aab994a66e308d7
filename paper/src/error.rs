//! The error type of the reproduction, [`PaperError`]: one line naming the option or file at
//! fault; exit code 2 for a bad option, 1 for the rest.

use leverarm::{LayoutError, ParameterError, SolveError};
use std::path::PathBuf;

/// Everything that can go wrong in a reproduction.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PaperError {
    /// The command line could not be parsed (clap's message, flattened to one line).
    #[error("{0}")]
    Usage(String),
    /// An option value is out of its domain; `option` names the flag.
    #[error("{option}: {message}")]
    Option {
        /// The option at fault, with its dashes.
        option: &'static str,
        /// What is wrong.
        message: String,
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
    /// A figure or number cannot be produced (with the fixed settings, a bug).
    #[error("{0}")]
    Compute(String),
}

impl From<SolveError> for PaperError {
    fn from(e: SolveError) -> Self {
        PaperError::Compute(format!("estimator design: {e}"))
    }
}

impl From<ParameterError> for PaperError {
    fn from(e: ParameterError) -> Self {
        PaperError::Compute(format!("parameter: {e}"))
    }
}

impl From<LayoutError> for PaperError {
    fn from(e: LayoutError) -> Self {
        PaperError::Compute(format!("layout: {e}"))
    }
}

impl PaperError {
    /// The process exit code: 2 for usage and option errors, 1 for the rest.
    pub fn exit_code(&self) -> u8 {
        match self {
            PaperError::Usage(_) | PaperError::Option { .. } => 2,
            PaperError::Write { .. } | PaperError::Compute(_) => 1,
        }
    }
}
