//! The question: how many sensors, where, pointing how, for which estimator, minimising what
//! ([`PlacementProblem`] and its parts), and the entry points that answer it.

use super::{
    Envelope, Evaluation, PlacementError, PlacementResult, Progress, StartsResult, search,
};
use crate::array::{AccelArray, Accelerometer};
use crate::budget::BudgetInputs;
use crate::design::{AccelNoise, GyroTriad};
use crate::error::{ParameterError, Requirement, ShapeError};
use crate::solve::Mode;
use nalgebra::Vector3;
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

    /// How many sensors the placement places.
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
    /// of the ω̇ block of the Cramér–Rao bound [`budget::fused_cramer_rao_bound`](crate::budget::fused_cramer_rao_bound) there
    /// (`docs/placement.md`, §7). Its linear part is the gyro-aided design.
    Fused(FusedMode),
}

/// The operating point of [`PlacementMode::Fused`]: the rate the layout is designed for and the
/// gyro triad that is fused with the array.
///
/// At the rate ω₀ the fused estimator's information is that of the linear model with
/// regressor `[C E(ω₀), T, F]` (`E = ∂w/∂ω`) plus the gyro's on ω; the array's share of the
/// information about ω grows as `|ω₀|²`, so at rest the fused criterion is the gyro-aided one.
/// A gyro channel whose range `rate` reaches (`|ω₀_j| ≥ range`) is dropped from the
/// information, as [`budget::FusedBudget::new`](crate::budget::FusedBudget::new) drops it.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct FusedMode {
    /// ω₀, rad/s, body frame (every component within ±[`FusedMode::MAX_RATE`]).
    pub rate: Vector3<f64>,
    /// The gyro triad (its noise covariance and range).
    pub gyro: GyroTriad,
}

impl FusedMode {
    /// The largest rate component the placement accepts, rad/s: the crate's default sample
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
    pub(super) fn validate(&self) -> Result<(), ParameterError> {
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

/// What the placement minimises (Σ = Cov(ω̇) from the accelerometer white noise, body frame).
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
    /// Cramér–Rao bound of θ = (ω, ω̇, f), `docs/placement.md` §7). E.g. `omega = (2|ω₀| r)²`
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
    /// Number of random starts (default 12); unused for a candidate list with at most
    /// 20 000 subsets, which is enumerated.
    pub starts: usize,
    /// Also start from every preset (configurations 1 and 2, the tetrahedron; with random
    /// sensors added to make up N) that fits the envelope and the axes (default `true`).
    pub preset_starts: bool,
    /// The extra terms of the result's [`ErrorBudget`](crate::budget::ErrorBudget).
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
    /// `tolerate_failures` (at most N − 6, and at most [`MAX_FAILURE_CASES`](super::MAX_FAILURE_CASES) cases), `axes`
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
    /// this problem, with its bound and ratio, from [`Design::new`](crate::design::Design::new) and
    /// [`budget::wdot_covariance`](crate::budget::wdot_covariance) (fused: [`FusedDesign::new`](crate::design::FusedDesign::new) with the mode's gyro and
    /// [`budget::fused_cramer_rao_bound`](crate::budget::fused_cramer_rao_bound) at its rate, the saturated channels dropped; every
    /// failure case designed on its own).
    ///
    /// # Errors
    /// The errors of [`PlacementProblem::validate`]; [`PlacementError::Shape`] when the layout
    /// does not have N sensors; [`PlacementError::Solve`] when it (or a failure case) is not
    /// identifiable (fused: [`SolveError::RateNotIdentifiable`](crate::error::SolveError::RateNotIdentifiable) when a saturated gyro channel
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

    /// The number of starts [`PlacementProblem::run`] runs: the presets that fit the
    /// envelope, then [`PlacementProblem::starts`] random ones.
    ///
    /// # Errors
    /// The errors of [`PlacementProblem::validate`].
    pub fn start_count(&self) -> Result<usize, PlacementError> {
        let prep = self.prepare()?;
        Ok(search::start_count(&prep, self))
    }

    /// Run the starts `range` (of [`PlacementProblem::start_count`]) only: one shard of the
    /// search, to be ended by [`PlacementProblem::finish`] with the others
    /// (`docs/scale-out.md`). The options' progress counts the range's starts.
    ///
    /// # Errors
    /// The errors of [`PlacementProblem::validate`]; [`PlacementError::Starts`] for a range
    /// beyond the starts.
    pub fn run_starts(
        &self,
        range: core::ops::Range<usize>,
        options: RunOptions<'_>,
    ) -> Result<StartsResult, PlacementError> {
        let prep = self.prepare()?;
        let total = search::start_count(&prep, self);
        if range.start > range.end || range.end > total {
            return Err(PlacementError::Starts(format!(
                "starts {range:?} of a search of {total}"
            )));
        }
        Ok(search::run_starts(&prep, self, range, options))
    }

    /// End the search from what every range of its starts found ([`StartsResult`]s in start
    /// order, together every start once): the refinement of the best and the final check,
    /// as [`PlacementProblem::run_with`] does, so the layout is the same, bit for bit. The
    /// options bound the refinement.
    ///
    /// # Errors
    /// The errors of [`PlacementProblem::validate`]; [`PlacementError::Starts`] when the
    /// results are not those of every start of this problem once, complete, in order, with
    /// solutions in its search space; [`PlacementError::NoFeasibleLayout`].
    pub fn finish(
        &self,
        parts: &[StartsResult],
        options: RunOptions<'_>,
    ) -> Result<PlacementResult, PlacementError> {
        let prep = self.prepare()?;
        search::finish(&prep, self, parts, options)
    }
}
