//! What a search answers: the layout with its figures ([`PlacementResult`]), how it was found
//! ([`Start`], [`RunStats`], [`Stop`]) and the progress reported on the way ([`Progress`]).

use crate::array::{Layout, Preset};
use crate::budget::{ErrorBudget, FusedBudget};
use crate::design::{Design, FusedDesign};
use nalgebra::Matrix3;
use std::time::Duration;

/// Why a search stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Stop {
    /// Every start ran to convergence.
    Completed,
    /// The time limit of [`RunOptions::max_time`](super::RunOptions::max_time) was reached.
    TimeLimit,
    /// The cancellation flag of [`RunOptions::cancel`](super::RunOptions::cancel) was set.
    Cancelled,
}

/// The start a result came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[non_exhaustive]
pub enum Start {
    /// A seeded random layout (the `index`-th random start).
    Random {
        /// Index among the random starts.
        index: usize,
    },
    /// A preset fitted to the envelope, with `extra` random sensors added.
    Preset {
        /// The preset.
        preset: Preset,
        /// Sensors added at random to make up N.
        extra: usize,
    },
    /// Every subset of a short candidate list, evaluated in turn (the exact optimum): the
    /// search when there are at most 20 000 subsets.
    Exhaustive,
}

/// Where a search is, reported after every start.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Progress {
    /// Starts finished (or interrupted).
    pub starts_done: usize,
    /// Starts planned.
    pub starts_total: usize,
    /// The best criterion so far (the placement's own evaluation, in the criterion's units).
    pub best_criterion: Option<f64>,
    /// Its ratio to the bound.
    pub best_ratio: Option<f64>,
    /// Time since the run began.
    pub elapsed: Duration,
}

/// What survives the failure of any `tolerated` sensors.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct FailureReport {
    /// Failures tolerated (k).
    pub tolerated: usize,
    /// Failure cases checked (every k-subset of the sensors); each left the layout
    /// identifiable.
    pub cases: usize,
    /// The sensors (0-based, reading order) whose failure is the worst.
    pub worst_removed: Vec<usize>,
    /// The criterion with every sensor working.
    pub nominal_criterion: f64,
    /// The criterion after the worst failure (the reported criterion).
    pub worst_criterion: f64,
    /// The price of a failure: worst over nominal (for D, of `(det Σ)^{1/3}`), ≥ 1.
    pub price: f64,
}

/// A layout's criterion against the envelope's bound, from [`Design::new`](crate::design::Design::new) and
/// [`budget::wdot_covariance`](crate::budget::wdot_covariance) (fused: [`FusedDesign::new`](crate::design::FusedDesign::new) and
/// [`budget::fused_cramer_rao_bound`](crate::budget::fused_cramer_rao_bound)).
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Evaluation {
    /// The criterion: with failures tolerated the worst over them, else with every sensor.
    pub criterion: f64,
    /// Its lower bound over every layout of N sensors in the envelope (the information bound,
    /// `docs/placement.md`).
    pub bound: f64,
    /// Criterion over bound (for D, of `(det Σ)^{1/3}`), ≥ 1; 1 means no layout can do
    /// better.
    pub ratio: f64,
    /// `tr Cov(ω̇)` with every sensor (rad²/s⁴).
    pub trace: f64,
    /// The trace bound `9 / Σ_i (R_i²/σ_i²)` (R_i = R for sensors the placement places,
    /// their distance from the envelope's centre for fixed ones): `9σ²/(N R²)` for N equal
    /// sensors.
    pub trace_bound: f64,
    /// `Cov(ω̇)` with every sensor (rad²/s⁴, body frame).
    pub wdot_covariance: Matrix3<f64>,
    /// Fused mode: the bound on `Cov(ω)` with every sensor (rad²/s², body frame; the ω block
    /// of [`budget::fused_cramer_rao_bound`](crate::budget::fused_cramer_rao_bound)); `None` in the other modes.
    pub omega_covariance: Option<Matrix3<f64>>,
    /// With failures tolerated, what they cost.
    pub failures: Option<FailureReport>,
}

/// What one start ended on, in the search's own parameters: a share of a search run apart
/// ([`PlacementProblem::run_starts`](super::PlacementProblem::run_starts)) to be finished
/// with the others ([`PlacementProblem::finish`](super::PlacementProblem::finish),
/// `docs/scale-out.md`).
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct StartFound {
    /// The start.
    pub start: Start,
    /// The criterion it reached (the search's internal positive form).
    pub value: f64,
    /// A continuous envelope: the point's parameters, unit after unit (else empty).
    pub x: Vec<f64>,
    /// A continuous envelope: the axis chosen from a set, per unit (else empty).
    pub choice: Vec<usize>,
    /// A continuous envelope: the board, per unit (else empty).
    pub plane: Vec<usize>,
    /// Candidates: the units chosen (else empty).
    pub selection: Vec<usize>,
}

/// What a range of the starts found
/// ([`PlacementProblem::run_starts`](super::PlacementProblem::run_starts)).
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct StartsResult {
    /// The range's first start (index into the search's starts: presets, then random).
    pub first: usize,
    /// Starts run.
    pub starts_run: usize,
    /// Whether every start of the range ran to its end (no time limit or cancellation).
    pub complete: bool,
    /// Criterion evaluations.
    pub evaluations: u64,
    /// The starts that ended on an identifiable layout, in start order.
    pub found: Vec<StartFound>,
}

/// How a search went.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct RunStats {
    /// Starts run (including one interrupted).
    pub starts_run: usize,
    /// Starts that ended on an identifiable layout.
    pub starts_feasible: usize,
    /// Criterion evaluations.
    pub evaluations: u64,
    /// Wall time.
    pub elapsed: Duration,
    /// Why it stopped.
    pub stop: Stop,
}

/// The designed layout with its figures.
#[derive(Debug, Clone)]
#[non_exhaustive]
pub struct PlacementResult {
    /// The layout: fixed sensors first (as given), then the added ones (without a noise std
    /// of their own, so that the noise model of whoever uses the layout applies).
    pub layout: Layout,
    /// Its estimator design with every sensor (fused: the gyro-aided linear part,
    /// [`FusedDesign::linear`]).
    pub design: Design,
    /// Its error budget ([`PlacementProblem::budget`](super::PlacementProblem::budget)) of [`PlacementResult::design`].
    pub budget: ErrorBudget,
    /// Fused mode: the fused design of the layout with the mode's gyro (default
    /// [`FusedOptions`](crate::design::FusedOptions)); `None` in the other modes.
    pub fused_design: Option<FusedDesign>,
    /// Fused mode: its bound at the mode's rate ([`FusedBudget::new`]: the Cramér–Rao bound of
    /// θ = (ω, ω̇, f) beside the gyro-aided design, the gain); the reported criterion comes
    /// from it. `None` in the other modes.
    pub fused: Option<FusedBudget>,
    /// Criterion, bound, ratio, covariance, failures.
    pub evaluation: Evaluation,
    /// The start it came from.
    pub start: Start,
    /// How the search went.
    pub stats: RunStats,
}
