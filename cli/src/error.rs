//! The one error type of the CLI, [`CliError`]: each variant's `Display` is one line that
//! names the option, file, line, column or sensor at fault, and [`CliError::exit_code`] maps
//! it to the process exit code (2 for input errors, 1 for the rest). The part every program of
//! the workspace shares (a bad command line, a result that cannot be produced) is
//! [`leverarm_tools::Error`].

use leverarm::error::{LayoutError, SolveError};
use leverarm::solve::Mode;
use std::path::{Path, PathBuf};

/// Everything that can go wrong in the CLI.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CliError {
    /// The command line (unparsable, or an option out of its domain) or a result that cannot
    /// be produced (not finite, not serialisable).
    #[error(transparent)]
    Common(#[from] leverarm_tools::Error),
    /// An input file cannot be opened or read.
    #[error("cannot read {what} `{}`: {source}", path.display())]
    Read {
        /// What the file is for (`layout file`, `input CSV`, ...).
        what: &'static str,
        /// The file.
        path: PathBuf,
        /// The operating system's reason.
        #[source]
        source: std::io::Error,
    },
    /// A layout file does not parse or does not describe a valid layout.
    #[error(
        "layout file `{}`{}{}: {message}",
        path.display(),
        read_as.map(|f| format!(" (read as {f})")).unwrap_or_default(),
        position(*line, *column)
    )]
    LayoutFile {
        /// The file.
        path: PathBuf,
        /// The format tried, when the extension did not name one (`JSON`, `TOML`).
        read_as: Option<&'static str>,
        /// 1-based line of the error, when the parser knows it.
        line: Option<usize>,
        /// 1-based column of the error, when the parser knows it.
        column: Option<usize>,
        /// The parser's or validator's message (a sensor is named `a1` … `aN`).
        message: String,
    },
    /// A preset layout could not be built.
    #[error("layout: {0}")]
    Layout(#[from] LayoutError),
    /// A CSV input is malformed: bad quoting, missing columns, wrong field counts, invalid
    /// UTF-8, unparsable or non-finite values.
    #[error("{}{}: {message}", path.display(), csv_position(*line, column.as_deref()))]
    Csv {
        /// The file.
        path: PathBuf,
        /// 1-based line (the header is line 1), when the error belongs to one.
        line: Option<u64>,
        /// Name of the column at fault, when the error belongs to one.
        column: Option<String>,
        /// What is wrong.
        message: String,
    },
    /// The estimator cannot be designed for this layout and mode (or a budget term failed).
    #[error("{0}{hint}", hint = solve_hint(.0))]
    Solve(SolveError),
    /// A numerical factorisation of a layout's design failed.
    #[error("cannot factorise the {mode} design of {layout}: the {stage} failed")]
    Factorization {
        /// The layout, as [`crate::layouts::LayoutSource::describe`] names it.
        layout: String,
        /// The mode designed.
        mode: Mode,
        /// The factorisation that failed, as the library names it.
        stage: &'static str,
    },
    /// The output cannot be written.
    #[error("cannot write {}: {source}", describe_output(path.as_deref()))]
    Write {
        /// The output file; `None` for stdout.
        path: Option<PathBuf>,
        /// The operating system's reason.
        #[source]
        source: std::io::Error,
    },
}

impl From<SolveError> for CliError {
    fn from(e: SolveError) -> Self {
        CliError::Solve(e)
    }
}

impl CliError {
    /// An option value out of its domain, or options that contradict each other: `option`
    /// names the flag (e.g. `--dt`).
    pub fn option(option: &'static str, message: impl Into<String>) -> Self {
        leverarm_tools::Error::option(option, message).into()
    }

    /// A result that cannot be produced (e.g. it is not finite).
    pub fn compute(message: impl Into<String>) -> Self {
        leverarm_tools::Error::Compute(message.into()).into()
    }

    /// The process exit code: 2 for usage and input errors, 1 for the rest.
    pub fn exit_code(&self) -> u8 {
        match self {
            CliError::Common(e) => e.exit_code(),
            CliError::Read { .. }
            | CliError::LayoutFile { .. }
            | CliError::Layout(_)
            | CliError::Csv { .. } => 2,
            CliError::Solve(SolveError::Factorization { .. }) => 1,
            CliError::Solve(_) => 2,
            CliError::Factorization { .. } | CliError::Write { .. } => 1,
        }
    }
}

fn position(line: Option<usize>, column: Option<usize>) -> String {
    match (line, column) {
        (Some(l), Some(c)) => format!(", line {l}, column {c}"),
        (Some(l), None) => format!(", line {l}"),
        _ => String::new(),
    }
}

fn csv_position(line: Option<u64>, column: Option<&str>) -> String {
    match (line, column) {
        (Some(l), Some(c)) => format!(", line {l}, column `{c}`"),
        (Some(l), None) => format!(", line {l}"),
        (None, Some(c)) => format!(", column `{c}`"),
        (None, None) => String::new(),
    }
}

fn describe_output(path: Option<&Path>) -> String {
    match path {
        Some(p) => format!("output file `{}`", p.display()),
        None => "to stdout".to_owned(),
    }
}

fn solve_hint(e: &SolveError) -> &'static str {
    match e {
        SolveError::NotIdentifiable { observability } if observability.mode == Mode::GyroFree => {
            "; use --mode gyro-aided (the input then needs the gyro columns wx, wy, wz)"
        }
        _ => "",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exit_codes() {
        assert_eq!(CliError::option("--x", "bad").exit_code(), 2);
        assert_eq!(CliError::compute("x").exit_code(), 1);
        assert_eq!(
            CliError::Solve(SolveError::Factorization { stage: "QR" }).exit_code(),
            1
        );
        let w = CliError::Write {
            path: None,
            source: std::io::Error::other("x"),
        };
        assert_eq!(w.exit_code(), 1);
        let f = CliError::Factorization {
            layout: "layout file `l.json`".into(),
            mode: Mode::GyroFree,
            stage: "QR of the whitened regressor",
        };
        assert_eq!(f.exit_code(), 1);
        assert!(
            f.to_string()
                .contains("gyro-free design of layout file `l.json`"),
            "{f}"
        );
    }
}
