//! The layout designer (feature `design`): where the accelerometers go and which way they
//! point, chosen to minimise the error of ω̇ (`docs/designer.md`).
//!
//! A [`PlacementProblem`] says how many sensors to place (or which are already fixed and how
//! many to add), where they may go ([`Envelope`]: a box, a ball, one or two boards, or a list
//! of candidate footprints), how they may point ([`Axes`]), in which [`PlacementMode`] the
//! estimator runs, what to minimise ([`Criterion`]), and optionally how many sensor failures
//! the layout must survive. [`PlacementProblem::run`] returns the best layout found with its
//! criterion, the information bound of the envelope, the ratio between them and the
//! [`ErrorBudget`] of its design.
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
//! lists by Fedorov's exchange algorithm. The starts are the presets fitted to the envelope
//! (when they fit) and seeded random layouts; everything is deterministic for a seed.
//!
//! The designer's own criterion is checked against [`Design::new`] and
//! [`budget::wdot_covariance`] on its result: the reported figures come from those. In the
//! fused mode ([`PlacementMode::Fused`]: ω, ω̇ and f estimated jointly with a gyro, designed at
//! a given rate) the criterion is that of the ω̇ block of the fused Cramér–Rao bound, and the
//! figures come from [`FusedDesign::new`] and [`budget::fused_cramer_rao_bound`];
//! [`Criterion::WeightedTheta`] also weighs the bound on ω (`docs/designer.md`, §7).
//!
//! # Progress, time limit and cancellation
//!
//! [`PlacementProblem::run_with`] takes [`RunOptions`]: a progress callback called after every
//! start, a time limit, and a cancellation flag (e.g. set by a Ctrl-C handler). Either stop
//! ends the search at the next optimiser iteration and returns the best layout found so far
//! ([`RunStats::stop`] says why it stopped).

mod envelope;
mod manifold;
mod objective;
mod optimize;
mod rng;
mod search;
mod space;

pub use envelope::{Envelope, Outline, Shape};

use crate::array::{AccelArray, Accelerometer, Layout, MIN_AXIS_NORM, Preset};
use crate::budget::{self, BudgetInputs, ErrorBudget, FusedBudget};
use crate::design::{
    AccelNoise, Design, DesignOptions, FusedDesign, FusedOptions, GyroTriad, subset_information,
};
use crate::error::{LayoutError, ParameterError, Requirement, ShapeError, SolveError};
use crate::solve::Mode;
use nalgebra::{Matrix3, SymmetricEigen, Vector3};
use objective::{FusedSpec, Kind, Row, Spec};
use space::{AxisFreedom, Space};
use std::sync::atomic::AtomicBool;
use std::time::Duration;

/// How many sensors to place.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum SensorSpec {
    /// Place this many sensors (N).
    Count(usize),
    /// Keep these sensors (body frame, as given) and add `count` more.
    Add {
        /// The sensors already there; they count in N, in the criterion and in the failures.
        fixed: Vec<Accelerometer>,
        /// How many sensors to add.
        count: usize,
    },
}

impl SensorSpec {
    /// The fixed sensors (none for [`SensorSpec::Count`]).
    pub fn fixed(&self) -> &[Accelerometer] {
        match self {
            SensorSpec::Count(_) => &[],
            SensorSpec::Add { fixed, .. } => fixed,
        }
    }

    /// How many sensors the designer places.
    pub fn added(&self) -> usize {
        match self {
            SensorSpec::Count(n) => *n,
            SensorSpec::Add { count, .. } => *count,
        }
    }

    /// N: fixed plus added.
    pub fn total(&self) -> usize {
        self.fixed().len() + self.added()
    }
}

/// How the designed sensors may point (axes in the envelope's frame).
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum Axes {
    /// Any unit vector. With a candidate list: each candidate's own axis.
    Any,
    /// One of these axes (any non-zero length; normalised, duplicates up to sign removed),
    /// e.g. [`Axes::board`]. With a candidate list: any of them at any candidate position.
    Set(Vec<Vector3<f64>>),
    /// Triads: the sensors come in threes at one point, along the envelope's x, y, z (N a
    /// multiple of 3). With equal noise a triad's information does not depend on its
    /// orientation, so aligned triads lose nothing.
    Triads,
}

impl Axes {
    /// The board's (envelope's) x, y and z.
    pub fn board() -> Self {
        Axes::Set(vec![Vector3::x(), Vector3::y(), Vector3::z()])
    }
}

/// The estimator the layout is designed for.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum PlacementMode {
    /// [`Mode::GyroFree`]: f and the centripetal products are nuisance parameters.
    GyroFree,
    /// [`Mode::GyroAided`]: the gyro gives the centripetal terms; f is estimated with ω̇.
    GyroAided,
    /// Fused maximum-likelihood estimation of (ω, ω̇, f) with a gyro triad
    /// ([`crate::design::FusedDesign`], `docs/fused.md`) at a given rate: the criterion is that
    /// of the ω̇ block of the Cramér–Rao bound [`budget::fused_cramer_rao_bound`] there
    /// (`docs/designer.md`, §7). Its linear part is the gyro-aided design.
    Fused(FusedMode),
}

/// The operating point of [`PlacementMode::Fused`]: the rate the layout is designed for and the
/// gyro triad that is fused with the array.
///
/// At the rate ω₀ the fused estimator's information is that of the linear model with
/// regressor `[C E(ω₀), T, F]` (`E = ∂w/∂ω`) plus the gyro's on ω; the array's share of the
/// information about ω grows as `|ω₀|²`, so at rest the fused criterion is the gyro-aided one.
/// A gyro channel whose range `rate` reaches (`|ω₀_j| ≥ range`) is dropped from the
/// information, as [`budget::FusedBudget::new`] drops it.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct FusedMode {
    /// ω₀, rad/s, body frame (every component within ±[`FusedMode::MAX_RATE`]).
    pub rate: Vector3<f64>,
    /// The gyro triad (its noise covariance and range).
    pub gyro: GyroTriad,
}

impl FusedMode {
    /// The largest rate component the designer accepts, rad/s: the crate's default sample
    /// bound ([`SampleBounds::DEFAULT_MAX_RATE`](crate::stream::SampleBounds::DEFAULT_MAX_RATE),
    /// 10⁴ rad/s), which is also the fused estimator's clamp.
    pub const MAX_RATE: f64 = crate::stream::SampleBounds::DEFAULT_MAX_RATE;

    /// The fused mode at `rate` (rad/s, body frame) with `gyro` (checked by
    /// [`PlacementProblem::validate`]).
    pub fn new(rate: Vector3<f64>, gyro: GyroTriad) -> Self {
        Self { rate, gyro }
    }

    /// Which gyro channels are in range at the rate: `|ω₀_j| < range` ([`GyroTriad::in_range`]).
    pub fn channels_in_range(&self) -> [bool; 3] {
        self.gyro.in_range(&self.rate)
    }

    /// The checks of [`PlacementProblem::validate`] on the mode: the rate finite and within
    /// ±[`FusedMode::MAX_RATE`] per component (`mode.rate`), the gyro's covariance
    /// (`mode.gyro.covariance`) and range (`mode.gyro.range`) as its constructors require.
    fn validate(&self) -> Result<(), ParameterError> {
        Requirement::MagnitudeAtMost(Self::MAX_RATE)
            .check_all("mode.rate", self.rate.iter().copied())?;
        let rename = |e: ParameterError, field| ParameterError { field, ..e };
        let checked = GyroTriad::with_covariance(*self.gyro.covariance())
            .map_err(|e| rename(e, "mode.gyro.covariance"))?;
        if let Some(r) = self.gyro.range() {
            checked
                .with_range(r)
                .map_err(|e| rename(e, "mode.gyro.range"))?;
        }
        Ok(())
    }
}

impl PlacementMode {
    /// [`PlacementMode::Fused`] at `rate` (rad/s, body frame) with `gyro`.
    pub fn fused(rate: Vector3<f64>, gyro: GyroTriad) -> Self {
        PlacementMode::Fused(FusedMode::new(rate, gyro))
    }

    /// The estimator's mode: for [`PlacementMode::Fused`] that of its linear part,
    /// [`Mode::GyroAided`] (the fused design contains the gyro-aided one).
    pub fn estimator_mode(self) -> Mode {
        match self {
            PlacementMode::GyroFree => Mode::GyroFree,
            PlacementMode::GyroAided | PlacementMode::Fused(_) => Mode::GyroAided,
        }
    }

    /// The fused operating point, if this is the fused mode.
    pub fn fused_mode(&self) -> Option<&FusedMode> {
        match self {
            PlacementMode::Fused(f) => Some(f),
            _ => None,
        }
    }
}

impl From<Mode> for PlacementMode {
    fn from(m: Mode) -> Self {
        match m {
            Mode::GyroFree => PlacementMode::GyroFree,
            Mode::GyroAided => PlacementMode::GyroAided,
        }
    }
}

/// What the designer minimises (Σ = Cov(ω̇) from the accelerometer white noise, body frame).
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum Criterion {
    /// A-optimal: `tr Σ` (rad²/s⁴).
    A,
    /// D-optimal: `ln det Σ` (of Σ in rad²/s⁴).
    D,
    /// E-optimal: the largest eigenvalue of Σ (rad²/s⁴).
    E,
    /// `Σ_k wdot_k Σ_kk + force · tr Cov(f)`: per-axis weights of the ω̇ variances (body axes)
    /// and a weight of the specific-force variance (gyro-aided and fused only; gyro-free f is
    /// not estimated). The units of the weights are the user's: e.g. `wdot = r²` and `force = 1`
    /// weigh the tangential error at a lever arm r against the error of f, both in m²/s⁴.
    Weighted {
        /// Weights of the ω̇ variances along the body x, y, z (non-negative).
        wdot: Vector3<f64>,
        /// Weight of `tr Cov(f)` (non-negative; zero gyro-free).
        force: f64,
    },
    /// [`Criterion::Weighted`] plus `Σ_k omega_k Cov(ω)_kk`: also per-axis weights of the
    /// variances of ω (body axes), which only the fused mode estimates (Cov from the
    /// Cramér–Rao bound of θ = (ω, ω̇, f), `docs/designer.md` §7). E.g. `omega = (2|ω₀| r)²`
    /// per axis weighs the centripetal error at a lever arm r, `2|ω₀| r |δω|` to first order,
    /// against the tangential one, `r |δω̇|` (`wdot = r²`).
    WeightedTheta {
        /// Weights of the ω variances along the body x, y, z (non-negative; zero unless fused).
        omega: Vector3<f64>,
        /// Weights of the ω̇ variances along the body x, y, z (non-negative).
        wdot: Vector3<f64>,
        /// Weight of `tr Cov(f)` (non-negative; zero gyro-free).
        force: f64,
    },
}

/// Why a search stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Stop {
    /// Every start ran to convergence.
    Completed,
    /// The time limit of [`RunOptions::max_time`] was reached.
    TimeLimit,
    /// The cancellation flag of [`RunOptions::cancel`] was set.
    Cancelled,
}

/// The start a result came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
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
}

/// A layout design problem; build it with [`PlacementProblem::new`] and the `with_*` methods,
/// then [`PlacementProblem::run`] it.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct PlacementProblem {
    /// How many sensors, and which are fixed.
    pub sensors: SensorSpec,
    /// Where they may go.
    pub envelope: Envelope,
    /// How they may point (default [`Axes::Any`]).
    pub axes: Axes,
    /// The estimator (default [`PlacementMode::GyroFree`]).
    pub mode: PlacementMode,
    /// What to minimise (default [`Criterion::A`]).
    pub criterion: Criterion,
    /// Minimise the worst criterion over every failure of this many sensors (default 0);
    /// every such failure must leave the layout identifiable.
    pub tolerate_failures: usize,
    /// Seed of the random starts (default 0).
    pub seed: u64,
    /// White-noise std of every added sensor (m/s²; default
    /// [`AccelNoise::PAPER_DEFAULT_STD`]); fixed sensors and candidates with their own std
    /// keep it. It weights the design and scales every figure, not the layout (with equal
    /// noise).
    pub noise_std: f64,
    /// Number of random starts (default 12).
    pub starts: usize,
    /// Also start from every preset (configurations 1 and 2, the tetrahedron; with random
    /// sensors added to make up N) that fits the envelope and the axes (default `true`).
    pub preset_starts: bool,
    /// The extra terms of the result's [`ErrorBudget`].
    pub budget: BudgetInputs,
}

/// The options of [`PlacementProblem::run_with`].
#[derive(Default)]
#[non_exhaustive]
pub struct RunOptions<'a> {
    /// Stop after this long and return the best layout found so far.
    pub max_time: Option<Duration>,
    /// Stop as soon as this flag is set (checked every optimiser iteration) and return the
    /// best layout found so far.
    pub cancel: Option<&'a AtomicBool>,
    /// Called after every start.
    pub progress: Option<&'a mut dyn FnMut(&Progress)>,
}

impl core::fmt::Debug for RunOptions<'_> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("RunOptions")
            .field("max_time", &self.max_time)
            .field("cancel", &self.cancel)
            .field("progress", &self.progress.is_some())
            .finish()
    }
}

impl<'a> RunOptions<'a> {
    /// Stop after `max_time`.
    pub fn with_max_time(mut self, max_time: Duration) -> Self {
        self.max_time = Some(max_time);
        self
    }
    /// Stop when `flag` is set.
    pub fn with_cancel(mut self, flag: &'a AtomicBool) -> Self {
        self.cancel = Some(flag);
        self
    }
    /// Call `callback` after every start.
    pub fn with_progress(mut self, callback: &'a mut dyn FnMut(&Progress)) -> Self {
        self.progress = Some(callback);
        self
    }
}

/// Where a search is, reported after every start.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Progress {
    /// Starts finished (or interrupted).
    pub starts_done: usize,
    /// Starts planned.
    pub starts_total: usize,
    /// The best criterion so far (the designer's own evaluation, in the criterion's units).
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

/// A layout's criterion against the envelope's bound, from [`Design::new`] and
/// [`budget::wdot_covariance`] (fused: [`FusedDesign::new`] and
/// [`budget::fused_cramer_rao_bound`]).
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Evaluation {
    /// The criterion: with failures tolerated the worst over them, else with every sensor.
    pub criterion: f64,
    /// Its lower bound over every layout of N sensors in the envelope (the information bound,
    /// `docs/designer.md`).
    pub bound: f64,
    /// Criterion over bound (for D, of `(det Σ)^{1/3}`), ≥ 1; 1 means no layout can do
    /// better.
    pub ratio: f64,
    /// `tr Cov(ω̇)` with every sensor (rad²/s⁴).
    pub trace: f64,
    /// The trace bound `9 / Σ_i (R_i²/σ_i²)` (R_i = R for sensors the designer places,
    /// their distance from the envelope's centre for fixed ones): `9σ²/(N R²)` for N equal
    /// sensors.
    pub trace_bound: f64,
    /// `Cov(ω̇)` with every sensor (rad²/s⁴, body frame).
    pub wdot_covariance: Matrix3<f64>,
    /// Fused mode: the bound on `Cov(ω)` with every sensor (rad²/s², body frame; the ω block
    /// of [`budget::fused_cramer_rao_bound`]); `None` in the other modes.
    pub omega_covariance: Option<Matrix3<f64>>,
    /// With failures tolerated, what they cost.
    pub failures: Option<FailureReport>,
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
    /// Its error budget ([`PlacementProblem::budget`]) of [`PlacementResult::design`].
    pub budget: ErrorBudget,
    /// Fused mode: the fused design of the layout with the mode's gyro (default
    /// [`FusedOptions`]); `None` in the other modes.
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
    /// Designing the estimator of a layout failed.
    #[error(transparent)]
    Solve(#[from] SolveError),
}

/// Largest number of failure cases (k-subsets of N) the designer evaluates per criterion.
pub const MAX_FAILURE_CASES: usize = 5000;

impl PlacementProblem {
    /// A problem with the defaults of the fields' docs.
    pub fn new(sensors: SensorSpec, envelope: Envelope) -> Self {
        Self {
            sensors,
            envelope,
            axes: Axes::Any,
            mode: PlacementMode::GyroFree,
            criterion: Criterion::A,
            tolerate_failures: 0,
            seed: 0,
            noise_std: AccelNoise::PAPER_DEFAULT_STD,
            starts: 12,
            preset_starts: true,
            budget: BudgetInputs::default(),
        }
    }
    /// Set [`PlacementProblem::axes`].
    pub fn with_axes(mut self, axes: Axes) -> Self {
        self.axes = axes;
        self
    }
    /// Set [`PlacementProblem::mode`].
    pub fn with_mode(mut self, mode: PlacementMode) -> Self {
        self.mode = mode;
        self
    }
    /// Set [`PlacementProblem::criterion`].
    pub fn with_criterion(mut self, criterion: Criterion) -> Self {
        self.criterion = criterion;
        self
    }
    /// Set [`PlacementProblem::tolerate_failures`].
    pub fn with_tolerate_failures(mut self, k: usize) -> Self {
        self.tolerate_failures = k;
        self
    }
    /// Set [`PlacementProblem::seed`].
    pub fn with_seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }
    /// Set [`PlacementProblem::noise_std`] (m/s²).
    pub fn with_noise_std(mut self, std: f64) -> Self {
        self.noise_std = std;
        self
    }
    /// Set [`PlacementProblem::starts`].
    pub fn with_starts(mut self, starts: usize) -> Self {
        self.starts = starts;
        self
    }
    /// Set [`PlacementProblem::preset_starts`].
    pub fn with_preset_starts(mut self, on: bool) -> Self {
        self.preset_starts = on;
        self
    }
    /// Set [`PlacementProblem::budget`].
    pub fn with_budget_inputs(mut self, inputs: BudgetInputs) -> Self {
        self.budget = inputs;
        self
    }

    /// Check the problem without searching (what [`PlacementProblem::run`] checks first).
    ///
    /// # Errors
    /// [`PlacementError::Parameter`] naming the field: `noise_std` (finite, positive),
    /// `starts` (at least 1), `count` (at least 1 sensor to add), `sensors` (at least 6, and
    /// with failures tolerated at least 6 + k; at most the number of candidates),
    /// `tolerate_failures` (at most N − 6, and at most [`MAX_FAILURE_CASES`] cases), `axes`
    /// (finite, non-zero), `wdot`/`force`/`omega` (non-negative; `force` zero gyro-free,
    /// `omega` zero unless fused); in the fused mode `mode.rate` (finite, every component
    /// within ±[`FusedMode::MAX_RATE`]), `mode.gyro.covariance` and `mode.gyro.range` (as
    /// [`GyroTriad`]'s constructors require), and each gyro channel saturated at the rate
    /// (`|ω₀_j| ≥ range`) adds one to the least N (`sensors`) and to N − k
    /// (`tolerate_failures`), since the array must then resolve that direction of ω;
    /// [`PlacementError::Layout`] for invalid fixed sensors; [`PlacementError::Solve`] for a
    /// fixed sensor's unusable noise std; [`PlacementError::Unsatisfiable`] when no layout can
    /// be identifiable: a single board gyro-free (every sensor in one plane), collinear
    /// candidates, axes spanning fewer than three directions, triads with N not a multiple
    /// of 3, all criterion weights zero.
    pub fn validate(&self) -> Result<(), PlacementError> {
        self.prepare().map(|_| ())
    }

    /// The criterion of `layout` (the whole layout, fixed sensors included, N sensors) in
    /// this problem, with its bound and ratio, from [`Design::new`] and
    /// [`budget::wdot_covariance`] (fused: [`FusedDesign::new`] with the mode's gyro and
    /// [`budget::fused_cramer_rao_bound`] at its rate, the saturated channels dropped; every
    /// failure case designed on its own).
    ///
    /// # Errors
    /// The errors of [`PlacementProblem::validate`]; [`PlacementError::Shape`] when the layout
    /// does not have N sensors; [`PlacementError::Solve`] when it (or a failure case) is not
    /// identifiable (fused: [`SolveError::RateNotIdentifiable`] when a saturated gyro channel
    /// leaves a direction of ω that the array does not see).
    pub fn evaluate<A: AccelArray + ?Sized>(
        &self,
        layout: &A,
    ) -> Result<Evaluation, PlacementError> {
        let prep = self.prepare()?;
        ShapeError::check("layout (sensors)", prep.n_total, layout.len())?;
        Ok(prep.truth(layout.accelerometers())?.evaluation)
    }

    /// Search with the default [`RunOptions`] (no time limit, no cancellation, no progress).
    ///
    /// # Errors
    /// See [`PlacementProblem::run_with`].
    pub fn run(&self) -> Result<PlacementResult, PlacementError> {
        self.run_with(RunOptions::default())
    }

    /// Search: every start (presets that fit, then [`PlacementProblem::starts`] random ones)
    /// in turn, keeping the best; stopped early by the options' time limit or cancellation
    /// flag, it returns the best layout found so far.
    ///
    /// # Errors
    /// The errors of [`PlacementProblem::validate`]; [`PlacementError::NoFeasibleLayout`] when
    /// no start ended on an identifiable layout.
    pub fn run_with(&self, options: RunOptions<'_>) -> Result<PlacementResult, PlacementError> {
        let prep = self.prepare()?;
        search::run(&prep, self, options)
    }
}

/// The positive, degree-one form of a criterion (the reported value for all but D, whose
/// reported value is `3 ln` of it): `tr Σ`, `(det Σ)^{1/3}`, `λ_max`, the weighted sum.
fn criterion_value(criterion: &Criterion, cov: &TruthCovariances) -> f64 {
    let wdot = &cov.wdot;
    let weighted = |w: &Vector3<f64>, wf: f64, wo: &Vector3<f64>| {
        (0..3).map(|k| w[k] * wdot[(k, k)]).sum::<f64>()
            + wf * cov.force.map_or(0.0, |f| f.trace())
            + cov
                .omega
                .map_or(0.0, |o| (0..3).map(|k| wo[k] * o[(k, k)]).sum::<f64>())
    };
    match criterion {
        Criterion::A => wdot.trace(),
        Criterion::D => wdot.determinant().max(0.0).cbrt(),
        Criterion::E => SymmetricEigen::new(*wdot).eigenvalues.max(),
        Criterion::Weighted { wdot: w, force: wf } => weighted(w, *wf, &Vector3::zeros()),
        Criterion::WeightedTheta {
            omega,
            wdot: w,
            force: wf,
        } => weighted(w, *wf, omega),
    }
}

/// The covariances of one layout (or failure case) from the library's designs (body frame).
struct TruthCovariances {
    wdot: Matrix3<f64>,
    force: Option<Matrix3<f64>>,
    omega: Option<Matrix3<f64>>,
}

/// The designs of a layout: the linear one and, fused, the fused design and its budget.
type Designs = (Design, Option<(FusedDesign, FusedBudget)>);

/// What [`Prepared::truth`] computes: the evaluation and the designs of the whole layout.
pub(crate) struct Truth {
    evaluation: Evaluation,
    design: Design,
    fused: Option<(FusedDesign, FusedBudget)>,
}

/// `min Σ_k w_k/(g_k + a_k)` over `a ≥ 0`, `Σ a_k ≤ total` (water filling): the least
/// weighted sum of the variances `1/(g_k + a_k)` when the information `total` can be added to
/// the diagonal `g` in any split. Infinite when a weighted `g_k + total` is zero.
fn water_filling(w: &Vector3<f64>, g: &Vector3<f64>, total: f64) -> f64 {
    // the active axes take a_k = t √w_k − g_k; add them in order of g_k/√w_k
    let mut order: Vec<usize> = (0..3).filter(|&k| w[k] > 0.0).collect();
    order.sort_by(|&a, &b| (g[a] / w[a].sqrt()).total_cmp(&(g[b] / w[b].sqrt())));
    let (mut sum_g, mut sum_r) = (0.0, 0.0);
    for (m, &k) in order.iter().enumerate() {
        sum_g += g[k];
        sum_r += w[k].sqrt();
        let t = (total + sum_g) / sum_r;
        let next = order.get(m + 1).map(|&j| g[j] / w[j].sqrt());
        if next.is_none_or(|b| t <= b) {
            if t.is_nan() || t <= 0.0 {
                return f64::INFINITY;
            }
            let inactive: f64 = order[m + 1..].iter().map(|&j| w[j] / g[j]).sum();
            return sum_r / t + inactive;
        }
    }
    0.0
}

/// The reported value of the positive form `v`.
fn reported(criterion: &Criterion, v: f64) -> f64 {
    match criterion {
        Criterion::D => 3.0 * v.ln(),
        _ => v,
    }
}

/// The bounds of a problem, scaled (units of `σ_ref²/R²`, weighted: `σ_ref²`).
#[derive(Debug, Clone, Copy)]
struct Bounds {
    /// `9 / Λ` with every sensor.
    trace: f64,
    /// The positive form's bound for the reported criterion (robust-aware).
    criterion: f64,
}

/// A validated problem in the designer's scaled envelope-frame terms.
pub(crate) struct Prepared {
    mode: Mode,
    /// The fused operating point (body frame), with `mode` gyro-aided.
    fused: Option<FusedMode>,
    criterion: Criterion,
    tolerate: usize,
    noise: f64,
    sigma_ref: f64,
    radius: f64,
    /// The bound centre in the envelope frame.
    centre: Vector3<f64>,
    envelope: Envelope,
    fixed: Vec<Accelerometer>,
    spec: Spec,
    search: Search,
    n_total: usize,
    bounds: Bounds,
    budget: BudgetInputs,
}

/// The search space.
pub(crate) enum Search {
    Continuous(Space),
    Discrete(search::Pool),
}

impl Prepared {
    /// The scale from the designer's units to the criterion's (rad²/s⁴ and the weights').
    fn scale(&self) -> f64 {
        match self.criterion {
            Criterion::Weighted { .. } | Criterion::WeightedTheta { .. } => {
                self.sigma_ref * self.sigma_ref
            }
            _ => (self.sigma_ref / self.radius).powi(2),
        }
    }

    /// The row of a body-frame sensor with std `std`.
    fn row_of(&self, s: &Accelerometer, std: f64) -> Row {
        let q = self.envelope.to_local(s.position()) - self.centre;
        Row {
            u: self.envelope.rotation().inverse() * s.axis().into_inner(),
            p: q / self.radius,
            w: self.sigma_ref / std,
        }
    }

    /// The body-frame position of a scaled envelope-frame position.
    fn body_position(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.envelope.to_body(&(self.centre + p * self.radius))
    }

    /// The body-frame axis of an envelope-frame axis.
    fn body_axis(&self, u: &Vector3<f64>) -> Vector3<f64> {
        self.envelope.rotation() * u
    }

    /// The covariances of `sensors` from the library's designs: [`Design::new`] and
    /// [`budget`]; fused, [`FusedDesign::new`] and [`budget::fused_cramer_rao_bound`] with the
    /// mode's channels in range (with `whole`, also [`FusedBudget::new`] and the designs).
    fn covariances(
        &self,
        sensors: &[Accelerometer],
        whole: bool,
    ) -> Result<(TruthCovariances, Option<Designs>), PlacementError> {
        let noise = AccelNoise::Default(self.noise);
        match &self.fused {
            None => {
                let design = Design::new(sensors, &noise, self.mode, &DesignOptions::default())?;
                let cov = TruthCovariances {
                    wdot: budget::wdot_covariance(&design),
                    force: budget::force_covariance(&design),
                    omega: None,
                };
                Ok((cov, whole.then_some((design, None))))
            }
            Some(f) => {
                let fd = FusedDesign::new(sensors, &noise, &[f.gyro], &FusedOptions::default())?;
                let in_range = [f.channels_in_range()];
                if whole {
                    let fb = FusedBudget::with_channels(&fd, &f.rate, &in_range)?;
                    let cov = TruthCovariances {
                        wdot: fb.wdot_covariance(),
                        force: Some(fb.force_covariance()),
                        omega: Some(fb.omega_covariance()),
                    };
                    let design = fd.linear().clone();
                    Ok((cov, Some((design, Some((fd, fb))))))
                } else {
                    let crb = budget::fused_cramer_rao_bound(&fd, &f.rate, &in_range)?;
                    let cov = TruthCovariances {
                        wdot: budget::theta_block(&crb, 1),
                        force: Some(budget::theta_block(&crb, 2)),
                        omega: Some(budget::theta_block(&crb, 0)),
                    };
                    Ok((cov, None))
                }
            }
        }
    }

    /// The truth: criterion, bound and ratio of a whole layout from the library's designs
    /// ([`Prepared::covariances`]), with the nominal designs.
    fn truth(&self, sensors: &[Accelerometer]) -> Result<Truth, PlacementError> {
        let (cov, designs) = self.covariances(sensors, true)?;
        let (design, fused) = designs.expect("the whole layout's designs");
        let nominal = criterion_value(&self.criterion, &cov);
        let scale = self.scale();
        let bound = self.bounds.criterion * scale;
        let (worst, failures) = if self.tolerate == 0 {
            (nominal, None)
        } else {
            let mut worst = (f64::NEG_INFINITY, Vec::new());
            for case in &self.spec.cases {
                let sub: Vec<Accelerometer> = case.iter().map(|&i| sensors[i].clone()).collect();
                let v = criterion_value(&self.criterion, &self.covariances(&sub, false)?.0);
                if v > worst.0 {
                    let removed = (0..sensors.len()).filter(|i| !case.contains(i)).collect();
                    worst = (v, removed);
                }
            }
            let report = FailureReport {
                tolerated: self.tolerate,
                cases: self.spec.cases.len(),
                worst_removed: worst.1,
                nominal_criterion: reported(&self.criterion, nominal),
                worst_criterion: reported(&self.criterion, worst.0),
                price: worst.0 / nominal,
            };
            (worst.0, Some(report))
        };
        let trace_bound = self.bounds.trace * (self.sigma_ref / self.radius).powi(2);
        Ok(Truth {
            evaluation: Evaluation {
                criterion: reported(&self.criterion, worst),
                bound: reported(&self.criterion, bound),
                ratio: worst / bound,
                trace: cov.wdot.trace(),
                trace_bound,
                wdot_covariance: cov.wdot,
                omega_covariance: cov.omega,
                failures,
            },
            design,
            fused,
        })
    }
}

/// Every way of keeping `n − k` of `n` indices, in lexicographic order of the removed ones.
fn cases(n: usize, k: usize) -> Vec<Vec<usize>> {
    let mut out = Vec::new();
    let mut removed: Vec<usize> = (0..k).collect();
    loop {
        out.push((0..n).filter(|i| !removed.contains(i)).collect());
        // next k-combination
        let mut i = k;
        loop {
            if i == 0 {
                return out;
            }
            i -= 1;
            if removed[i] < n - k + i {
                removed[i] += 1;
                for j in i + 1..k {
                    removed[j] = removed[j - 1] + 1;
                }
                break;
            }
        }
    }
}

/// The channel mask (bit j = channel j) of the channels in range.
fn channel_mask(in_range: &[bool; 3]) -> usize {
    (0..3).filter(|&j| in_range[j]).fold(0, |m, j| m | (1 << j))
}

/// The checks of a weighted criterion's weights: non-negative, `force` zero gyro-free,
/// `omega` zero unless fused, not all zero.
fn check_weights(
    mode: Mode,
    fused: bool,
    wdot: &Vector3<f64>,
    force: f64,
    omega: &Vector3<f64>,
) -> Result<(), PlacementError> {
    Requirement::NonNegative.check_all("wdot", wdot.iter().copied())?;
    Requirement::NonNegative.check("force", force)?;
    Requirement::NonNegative.check_all("omega", omega.iter().copied())?;
    if mode == Mode::GyroFree && force != 0.0 {
        return Err(ParameterError::new("force", Requirement::Zero, force).into());
    }
    if !fused && let Some(k) = omega.iter().position(|&w| w != 0.0) {
        return Err(ParameterError::new("omega", Requirement::Zero, omega[k])
            .with_component(k)
            .into());
    }
    if wdot.iter().chain(omega.iter()).all(|&w| w == 0.0) && force == 0.0 {
        return Err(PlacementError::Unsatisfiable {
            field: "criterion",
            reason: "every weight is zero",
        });
    }
    Ok(())
}

/// `C(n, k)`, saturating.
fn binomial(n: usize, k: usize) -> usize {
    let k = k.min(n - k.min(n));
    (0..k).fold(1usize, |acc, i| acc.saturating_mul(n - i) / (i + 1))
}

/// The number of independent directions among `vectors` (rank to `1e-9` relative).
fn span(vectors: &[Vector3<f64>]) -> usize {
    let mut g = Matrix3::zeros();
    for v in vectors {
        g += v * v.transpose();
    }
    let e = SymmetricEigen::new(g).eigenvalues;
    let max = e.max();
    e.iter().filter(|&&x| x > 1e-18 * max && x > 0.0).count()
}

/// The affine dimension of `points` (0 for one point, 1 on a line, 2 in a plane, else 3).
fn affine_dimension(points: &[Vector3<f64>]) -> usize {
    if points.is_empty() {
        return 0;
    }
    let mean = points.iter().sum::<Vector3<f64>>() / points.len() as f64;
    let scale = points.iter().map(|p| (p - mean).norm()).fold(0.0, f64::max);
    if scale == 0.0 {
        return 0;
    }
    let centred: Vec<Vector3<f64>> = points.iter().map(|p| (p - mean) / scale).collect();
    span(&centred)
}

impl PlacementProblem {
    pub(crate) fn prepare(&self) -> Result<Prepared, PlacementError> {
        let noise = Requirement::Positive.check("noise_std", self.noise_std)?;
        Requirement::AtLeast(1.0).check("starts", self.starts as f64)?;
        let fixed = self.sensors.fixed().to_vec();
        if !fixed.is_empty() {
            fixed.validate()?;
        }
        let fixed_stds = AccelNoise::Default(noise).stds(&fixed[..])?;
        let added = self.sensors.added();
        if let SensorSpec::Add { count, .. } = &self.sensors {
            Requirement::AtLeast(1.0).check("count", *count as f64)?;
        }
        let mode = self.mode.estimator_mode();
        let fused = self.mode.fused_mode().copied();
        if let Some(f) = &fused {
            f.validate()?;
        }
        // fused: a saturated gyro channel leaves its direction of ω to the array, one more
        // unknown for the sensors
        let saturated = fused.map_or(0, |f| f.channels_in_range().iter().filter(|&&b| !b).count());
        let min_sensors = 6 + saturated;
        let n_total = self.sensors.total();
        let k = self.tolerate_failures;
        Requirement::AtLeast(min_sensors as f64).check("sensors", n_total as f64)?;
        Requirement::IntegerIn {
            min: 0,
            max: (n_total - min_sensors) as u64,
        }
        .check("tolerate_failures", k as f64)?;
        if binomial(n_total, k) > MAX_FAILURE_CASES {
            return Err(PlacementError::Unsatisfiable {
                field: "tolerate_failures",
                reason: "too many failure cases to evaluate (more than MAX_FAILURE_CASES)",
            });
        }
        // the criterion
        let (kind, wdot_body, force_weight, omega_body) = match self.criterion {
            Criterion::A => (Kind::A, Vector3::zeros(), 0.0, Vector3::zeros()),
            Criterion::D => (Kind::D, Vector3::zeros(), 0.0, Vector3::zeros()),
            Criterion::E => (Kind::E, Vector3::zeros(), 0.0, Vector3::zeros()),
            Criterion::Weighted { wdot, force } => {
                check_weights(mode, fused.is_some(), &wdot, force, &Vector3::zeros())?;
                (Kind::Weighted, wdot, force, Vector3::zeros())
            }
            Criterion::WeightedTheta { omega, wdot, force } => {
                check_weights(mode, fused.is_some(), &wdot, force, &omega)?;
                (Kind::Weighted, wdot, force, omega)
            }
        };
        // the axes
        let set: Option<Vec<Vector3<f64>>> = match &self.axes {
            Axes::Set(axes) => {
                if axes.is_empty() {
                    return Err(PlacementError::Unsatisfiable {
                        field: "axes",
                        reason: "the set of axes is empty",
                    });
                }
                let mut unit: Vec<Vector3<f64>> = Vec::new();
                for (i, a) in axes.iter().enumerate() {
                    Requirement::Finite
                        .check_all("axes", a.iter().copied())
                        .map_err(|e| e.with_component(i))?;
                    let n = crate::numeric::norm3(a);
                    Requirement::LengthAtLeast(MIN_AXIS_NORM)
                        .check("axes", n)
                        .map_err(|e| e.with_component(i))?;
                    let u = (a / a.amax()).normalize();
                    if !unit
                        .iter()
                        .any(|v| (v - u).amax() <= 1e-12 || (v + u).amax() <= 1e-12)
                    {
                        unit.push(u);
                    }
                }
                Some(unit)
            }
            _ => None,
        };
        let triads = self.axes == Axes::Triads;
        if triads && !added.is_multiple_of(3) {
            return Err(PlacementError::Unsatisfiable {
                field: "sensors",
                reason: "triads need a multiple of 3 sensors to add",
            });
        }
        let envelope = self.envelope.clone();
        let radius = envelope.radius();
        let centre = envelope.bound_centre();
        let rot_inv = envelope.rotation().inverse();
        // identifiability that no search can give
        let fixed_axes: Vec<Vector3<f64>> = fixed
            .iter()
            .map(|s| rot_inv * s.axis().into_inner())
            .collect();
        let fixed_pos: Vec<Vector3<f64>> = fixed
            .iter()
            .map(|s| envelope.to_local(s.position()))
            .collect();
        let mut axes_avail = fixed_axes.clone();
        match (&set, envelope.shape()) {
            (Some(s), _) => axes_avail.extend(s.iter().copied()),
            (None, Shape::Candidates(c)) if !triads => {
                axes_avail.extend(c.iter().map(|s| s.axis().into_inner()))
            }
            _ => axes_avail.extend([Vector3::x(), Vector3::y(), Vector3::z()]),
        }
        if span(&axes_avail) < 3 {
            return Err(PlacementError::Unsatisfiable {
                field: "axes",
                reason: "the axes allowed (with the fixed sensors') span fewer than three \
                         directions: f and ω̇ cannot be told apart",
            });
        }
        let mut points = fixed_pos.clone();
        match envelope.shape() {
            Shape::Candidates(c) => points.extend(c.iter().map(|s| *s.position())),
            Shape::Board { half_x, half_y } => points.extend([
                Vector3::new(*half_x, 0.0, 0.0),
                Vector3::new(0.0, *half_y, 0.0),
                Vector3::new(-half_x, -half_y, 0.0),
            ]),
            _ => points.extend([Vector3::zeros(), Vector3::x(), Vector3::y(), Vector3::z()]),
        }
        let dim = affine_dimension(&points);
        if dim < 2 {
            return Err(PlacementError::Unsatisfiable {
                field: "envelope",
                reason: "every position lies on one line: ω̇ about it is not observable",
            });
        }
        if dim < 3 && mode == Mode::GyroFree {
            return Err(PlacementError::Unsatisfiable {
                field: "envelope",
                reason: "every position lies in one plane (a single board): gyro-free, only ω̇ \
                         about its normal is observable; use two boards, a box, or the \
                         gyro-aided mode",
            });
        }
        let sigma_ref = fixed_stds.iter().copied().fold(noise, f64::min);
        let rot: Matrix3<f64> = *envelope.rotation().matrix();
        let fused_spec = fused.map(|f| {
            let info =
                subset_information(f.gyro.covariance(), channel_mask(&f.channels_in_range()));
            FusedSpec {
                rate: rot.transpose() * f.rate,
                prior: rot.transpose() * info * rot * (sigma_ref * sigma_ref / (radius * radius)),
            }
        });
        let mut prep = Prepared {
            mode,
            fused,
            criterion: self.criterion,
            tolerate: k,
            noise,
            sigma_ref,
            radius,
            centre,
            envelope,
            fixed: fixed.clone(),
            spec: Spec {
                mode,
                kind,
                wdot_weight: rot.transpose() * Matrix3::from_diagonal(&wdot_body) * rot
                    / (radius * radius),
                force_weight,
                omega_weight: rot.transpose() * Matrix3::from_diagonal(&omega_body) * rot
                    / (radius * radius),
                fused: fused_spec,
                cases: cases(n_total, k),
            },
            // the search space and the bounds need the frame (`row_of`): set below
            search: Search::Continuous(Space {
                map: envelope::PositionMap::Ball { radius: 1.0 },
                axes: AxisFreedom::Any,
                units: 0,
                fixed: Vec::new(),
                weight: 1.0,
            }),
            n_total,
            bounds: Bounds {
                trace: 0.0,
                criterion: 0.0,
            },
            budget: self.budget,
        };
        let fixed_rows: Vec<Row> = fixed
            .iter()
            .zip(&fixed_stds)
            .map(|(s, &std)| prep.row_of(s, std))
            .collect();
        let free_weight = sigma_ref / noise;
        // the information bound's contributions w²ρ² (fixed at their distance, added at R)
        let mut contributions: Vec<f64> = fixed_rows
            .iter()
            .map(|r| r.w * r.w * r.p.norm_squared())
            .collect();
        let mut force_info: f64 = fixed_rows.iter().map(|r| r.w * r.w).sum();
        prep.search = match prep.envelope.shape().clone() {
            Shape::Candidates(cands) => {
                let pool = search::Pool::new(&prep, &cands, set.as_deref(), triads, &fixed_rows)?;
                let units = if triads { added / 3 } else { added };
                Requirement::IntegerIn {
                    min: 1,
                    max: pool.units.len() as u64,
                }
                .check("sensors", units as f64)?;
                let mut best: Vec<(f64, f64)> = pool
                    .units
                    .iter()
                    .map(|u| {
                        (
                            u.iter().map(|r| r.w * r.w * r.p.norm_squared()).sum(),
                            u.iter().map(|r| r.w * r.w).sum(),
                        )
                    })
                    .collect();
                best.sort_by(|a, b| b.0.total_cmp(&a.0));
                let rows_per = if triads { 3 } else { 1 };
                for (c, _) in best.iter().take(units) {
                    contributions.extend(std::iter::repeat_n(c / rows_per as f64, rows_per));
                }
                best.sort_by(|a, b| b.1.total_cmp(&a.1));
                force_info += best.iter().take(units).map(|b| b.1).sum::<f64>();
                Search::Discrete(search::Pool {
                    count: units,
                    ..pool
                })
            }
            _ => {
                let map = prep.envelope.position_map().expect("continuous envelope");
                let axes = match (&set, triads) {
                    (Some(s), _) => AxisFreedom::Set(s.clone()),
                    (None, true) => AxisFreedom::Triad,
                    (None, false) => AxisFreedom::Any,
                };
                let units = if triads { added / 3 } else { added };
                contributions.extend(std::iter::repeat_n(free_weight * free_weight, added));
                force_info += free_weight * free_weight * added as f64;
                Search::Continuous(Space {
                    map,
                    axes,
                    units,
                    fixed: fixed_rows.clone(),
                    weight: free_weight,
                })
            }
        };
        let lambda: f64 = contributions.iter().sum();
        contributions.sort_by(|a, b| b.total_cmp(a));
        let lambda_robust = lambda - contributions.iter().take(k).sum::<f64>();
        let criterion_bound = match kind {
            Kind::A => 9.0 / lambda_robust,
            Kind::D | Kind::E => 3.0 / lambda_robust,
            Kind::Weighted => {
                let root: f64 = wdot_body.iter().map(|w| w.sqrt()).sum::<f64>() / radius;
                let omega_part = match &prep.fused {
                    // six sensors left: nothing of the readings is left for ω once (f, ω̇)
                    // are solved, Cov(ω) = Q for every layout (no channel is saturated then)
                    Some(f) if n_total - k == 6 => {
                        (Matrix3::from_diagonal(&omega_body) * f.gyro.covariance()).trace()
                            / (sigma_ref * sigma_ref)
                    }
                    Some(f) if omega_body.iter().any(|&w| w > 0.0) => {
                        // the diagonal of ω's information is at most the gyro's plus, in all,
                        // 4 |ω₀|² Σ_i |l_i − c|²/σ_i² (designer's units: over σ_ref²)
                        let gyro = subset_information(
                            f.gyro.covariance(),
                            channel_mask(&f.channels_in_range()),
                        );
                        let total = 4.0 * f.rate.norm_squared() * lambda_robust * radius * radius
                            / (sigma_ref * sigma_ref);
                        let filled = water_filling(&omega_body, &gyro.diagonal(), total);
                        // and the array's part has rank at most N − k − 6: on the 3 − rank
                        // directions it misses, Cov(ω) is at least 1/λ_max(gyro)
                        let missed = 3usize.saturating_sub(n_total - k - 6);
                        let mut w = omega_body;
                        w.as_mut_slice().sort_by(f64::total_cmp);
                        let blind = w.iter().take(missed).sum::<f64>()
                            / SymmetricEigen::new(gyro).eigenvalues.max();
                        filled.max(blind) / (sigma_ref * sigma_ref)
                    }
                    _ => 0.0,
                };
                root * root / lambda_robust + force_weight * 9.0 / force_info + omega_part
            }
        };
        prep.bounds = Bounds {
            trace: 9.0 / lambda,
            criterion: criterion_bound,
        };
        Ok(prep)
    }
}

#[cfg(test)]
mod tests;
