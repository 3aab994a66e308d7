//! [`PlacementError`]: why a placement problem cannot be set up or solved.

use super::Stop;
use crate::error::{LayoutError, ParameterError, ShapeError, SolveError};

/// A design problem cannot be set up or solved.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PlacementError {
    /// A parameter is out of its domain (the field is named).
    #[error(transparent)]
    Parameter(#[from] ParameterError),
    /// A list has the wrong length.
    #[error(transparent)]
    Shape(#[from] ShapeError),
    /// The fixed sensors or the candidates are not a valid layout.
    #[error(transparent)]
    Layout(#[from] LayoutError),
    /// The problem cannot have an identifiable solution, whatever the search: `field` names
    /// the input at fault.
    #[error("{field}: {reason}")]
    Unsatisfiable {
        /// The input at fault (`envelope`, `axes`, `sensors`, `criterion`, …).
        field: &'static str,
        /// Why.
        reason: &'static str,
    },
    /// No start ended on an identifiable layout (or the search was stopped before one did).
    #[error(
        "no identifiable layout found in {starts} start(s){}",
        match stop { Stop::Completed => "", Stop::TimeLimit => " (time limit reached)", Stop::Cancelled => " (cancelled)" }
    )]
    NoFeasibleLayout {
        /// Starts run.
        starts: usize,
        /// Why the search stopped.
        stop: Stop,
    },
    /// The results of the starts given to [`super::PlacementProblem::finish`] do not fit the
    /// problem (another problem's, tampered with, or not every start).
    #[error("the starts' results do not fit this problem: {0}")]
    Starts(String),
    /// Designing the estimator of a layout failed.
    #[error(transparent)]
    Solve(#[from] SolveError),
}
