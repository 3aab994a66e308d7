//! [`Error`]: what every program of the workspace can report besides its own errors.

/// The errors every program of the workspace shares: a bad command line (exit code 2) and a
/// result that cannot be produced (exit code 1). Each program's own error type wraps it.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The command line could not be parsed (clap's message, flattened to one line).
    #[error("{0}")]
    Usage(String),
    /// An option value is out of its domain or options contradict each other; `option`
    /// names the flag (e.g. `--dt`).
    #[error("{option}: {message}")]
    Option {
        /// The option at fault, with its dashes.
        option: &'static str,
        /// What is wrong.
        message: String,
    },
    /// A result cannot be produced (e.g. it is not finite, or cannot be serialised).
    #[error("{0}")]
    Compute(String),
}

impl Error {
    /// An [`Error::Option`].
    pub fn option(option: &'static str, message: impl Into<String>) -> Self {
        Error::Option {
            option,
            message: message.into(),
        }
    }

    /// The process exit code: 2 for the command line, 1 for a result.
    pub fn exit_code(&self) -> u8 {
        match self {
            Error::Usage(_) | Error::Option { .. } => 2,
            Error::Compute(_) => 1,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_and_exit_codes() {
        let e = Error::option("--dt", "must be positive");
        assert_eq!(e.to_string(), "--dt: must be positive");
        assert_eq!(e.exit_code(), 2);
        assert_eq!(Error::Usage("x".into()).exit_code(), 2);
        assert_eq!(Error::Compute("x".into()).exit_code(), 1);
    }
}
