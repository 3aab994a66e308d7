//! The sensor placement (feature `design`): where the accelerometers go and which way they
//! point, chosen to minimise the error of ω̇ (`docs/placement.md`).
//!
//! A [`PlacementProblem`] says how many sensors to place (or which are already fixed and how
//! many to add), where they may go ([`Envelope`]: a box, a ball, one or two boards, or a list
//! of candidate footprints), how they may point ([`Axes`]), in which [`PlacementMode`] the
//! estimator runs, what to minimise ([`Criterion`]), and optionally how many sensor failures
//! the layout must survive. [`PlacementProblem::run`] returns the best layout found with its
//! criterion, the information bound of the envelope, the ratio between them and the
//! [`ErrorBudget`](crate::budget::ErrorBudget) of its design.
//!
//! ```
//! use leverarm::placement::{Criterion, PlacementMode, PlacementProblem, Envelope, SensorSpec};
//!
//! // six sensors in a ball of radius 5 cm, gyro-free, minimising tr Cov(ω̇)
//! let problem = PlacementProblem::new(SensorSpec::Count(6), Envelope::ball(0.05)?)
//!     .with_mode(PlacementMode::GyroFree)
//!     .with_criterion(Criterion::A)
//!     .with_noise_std(1e-3)
//!     .with_starts(2);
//! let result = problem.run()?;
//! // the bound 9σ²/(N R²) is reached: the layout is as good as any six sensors can be
//! assert!(result.evaluation.ratio < 1.0 + 1e-6);
//! assert_eq!(result.layout.sensors().len(), 6);
//! # Ok::<(), leverarm::placement::PlacementError>(())
//! ```
//!
//! # Method
//!
//! Continuous envelopes: multi-start L-BFGS with analytic gradients of the criterion with
//! respect to every position (smoothly parametrised inside the envelope) and axis (on the
//! sphere). Gyro-free, the nuisance of the centripetal terms is first regularised and the
//! regularisation relaxed step by step, which leads to the rank-deficient layouts that
//! gyro-free designs of fewer than 12 sensors need; the result is then projected onto the
//! rank-deficient set and polished there on the exact criterion. Discrete choices (an axis from
//! a set, one of two boards) are improved by exchange between the continuous steps; candidate
//! lists by Fedorov's exchange algorithm, or, when they have at most 20 000 subsets of the
//! size asked for, by evaluating every subset ([`Start::Exhaustive`]). The starts are the presets fitted to the envelope
//! (when they fit) and seeded random layouts; everything is deterministic for a seed.
//!
//! The placement's own criterion is checked against [`Design::new`](crate::design::Design::new) and
//! [`budget::wdot_covariance`](crate::budget::wdot_covariance) on its result: the reported figures come from those. In the
//! fused mode ([`PlacementMode::Fused`]: ω, ω̇ and f estimated jointly with a gyro, designed at
//! a given rate) the criterion is that of the ω̇ block of the fused Cramér–Rao bound, and the
//! figures come from [`FusedDesign::new`](crate::design::FusedDesign::new) and [`budget::fused_cramer_rao_bound`](crate::budget::fused_cramer_rao_bound);
//! [`Criterion::WeightedTheta`] also weighs the bound on ω (`docs/placement.md`, §7).
//!
//! # Progress, time limit and cancellation
//!
//! [`PlacementProblem::run_with`] takes [`RunOptions`]: a progress callback called after every
//! start, a time limit, and a cancellation flag (e.g. set by a Ctrl-C handler). Either stop
//! ends the search at the next optimiser iteration and returns the best layout found so far
//! ([`RunStats::stop`] says why it stopped).
//!
//! # A search in shards
//!
//! The starts are independent: [`PlacementProblem::run_starts`] runs a range of them (one
//! shard of a search spread over processes or machines) and [`PlacementProblem::finish`]
//! takes every range's [`StartsResult`] and ends the search as [`PlacementProblem::run`]
//! does, on the same layout, bit for bit (`docs/scale-out.md`).

mod envelope;
mod error;
mod manifold;
mod objective;
mod optimize;
mod prepare;
mod problem;
mod report;
mod rng;
mod search;
mod space;
mod truth;

pub use envelope::{Envelope, Outline, Shape};
pub use error::PlacementError;
pub use problem::{
    Axes, Criterion, FusedMode, PlacementMode, PlacementProblem, RunOptions, SensorSpec,
};
pub use report::{
    Evaluation, FailureReport, PlacementResult, Progress, RunStats, Start, StartFound,
    StartsResult, Stop,
};

/// Largest number of failure cases (k-subsets of N) the placement evaluates per criterion.
pub const MAX_FAILURE_CASES: usize = 5000;

#[cfg(test)]
mod tests;
