//! What the figure modules share: the two paper arrays with their designed estimators and
//! closed forms, the sensor models, the lock-step streaming of one trial through both
//! arrays with the ω̇ errors of the three methods, sums of squares for Monte Carlo RMS, the
//! analytic budget terms, and the progress bar.

use crate::PaperError;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use leverarm::array::{Layout, config1, config2};
use leverarm::budget::{bias_covariance, gyro_wdot_mean_square_over};
use leverarm::design::{AccelNoise, Design};
use leverarm::motion::AngularMotion;
use leverarm::process::Process;
use leverarm::sim::{
    AccelErrorModel, GyroErrorModel, MeanSquare, Sampling, Scenario, SensorModel, SimError,
    Simulation, Trial, Truth,
};
use leverarm::solve::{Config1ClosedForm, Config2ClosedForm};
use leverarm::tangential::GyroDifferentiator;
use nalgebra::Vector3;

/// A library error in a reproduction stage (the settings are fixed, so this is a bug).
pub fn internal(stage: &'static str) -> impl Fn(SimError) -> PaperError {
    move |e| PaperError::compute(format!("{stage}: {e}"))
}

/// The per-sample white-noise std (rad/s) of a gyro of noise density `density_deg`
/// (°/s/√Hz) sampled at `rate_hz`: [`GyroErrorModel::noise_std_from_density`] in degrees
/// (NaN for a density or rate out of range, which the fixed settings never give).
pub fn gyro_noise_std(density_deg: f64, rate_hz: f64) -> f64 {
    GyroErrorModel::noise_std_from_density(density_deg.to_radians(), rate_hz).unwrap_or(f64::NAN)
}

/// The paper's gyro (constant error 0.2 °/s per axis) with white noise of `noise_std` rad/s
/// per sample.
pub fn gyro(noise_std: f64) -> Result<GyroErrorModel, PaperError> {
    GyroErrorModel::from_paper()
        .with_noise_std(noise_std)
        .map_err(internal("gyro model"))
}

/// The paper's two six-accelerometer arrays at one inner lever arm, with the estimators the
/// reproduction applies: the general least-squares designs (gyro-free for configuration 1,
/// gyro-aided for configuration 2, both weighted with σ = 1e-4 g) and the closed forms of
/// eq. 24 and the corrected eq. 26, which must agree with them.
#[derive(Debug, Clone)]
pub struct Arrays {
    /// Configuration 1.
    pub layout1: Layout,
    /// Configuration 2.
    pub layout2: Layout,
    /// Gyro-free design of configuration 1.
    pub design1: Design,
    /// Gyro-aided design of configuration 2.
    pub design2: Design,
    /// Eq. 24.
    pub closed1: Config1ClosedForm<f64>,
    /// Eq. 26 corrected.
    pub closed2: Config2ClosedForm<f64>,
}

impl Arrays {
    /// Both arrays at inner lever arm `arm` (m).
    ///
    /// # Errors
    /// Layout or design errors (none for a positive arm).
    pub fn new(arm: f64) -> Result<Self, PaperError> {
        let layout1 = config1(arm)?;
        let layout2 = config2(arm)?;
        let design1 = Design::gyro_free(&layout1, &AccelNoise::default())?;
        let design2 = Design::gyro_aided(&layout2, &AccelNoise::default())?;
        Ok(Self {
            closed1: Config1ClosedForm::new(arm)?,
            closed2: Config2ClosedForm::new(arm)?,
            layout1,
            layout2,
            design1,
            design2,
        })
    }

    /// The simulations of `scenario` through both arrays with the same accelerometer and gyro
    /// error models (no triad: only ω̇ is studied here).
    ///
    /// # Errors
    /// Simulator errors (none for the fixed settings).
    pub fn sims(
        &self,
        scenario: &Scenario,
        sampling: Sampling,
        accel: AccelErrorModel,
        gyro: GyroErrorModel,
    ) -> Result<Pair, PaperError> {
        let err = internal("simulation");
        let s1 = SensorModel::new(&self.layout1, accel, gyro).map_err(&err)?;
        let s2 = SensorModel::new(&self.layout2, accel, gyro).map_err(&err)?;
        Ok(Pair {
            config1: Simulation::from_scenario(scenario, sampling, s1).map_err(&err)?,
            config2: Simulation::from_scenario(scenario, sampling, s2).map_err(&err)?,
        })
    }

    /// Analytic std of the ω̇x error that per-sensor biases of std `bias_std` cause:
    /// `σ_b √((K Kᵀ)_xx)` (eq. 25 and the first term of eq. 27: `σ_b/(√2 l)` for both).
    pub fn bias_std_x(design: &Design, bias_std: f64) -> f64 {
        bias_covariance(design, bias_std)[(0, 0)].sqrt()
    }

    /// The analytic mean square of the configuration-2 ω̇x error caused by the gyro, over
    /// the true rates `rates`, of the constant error `delta` and white noise `sigma_g`
    /// ([`gyro_wdot_mean_square_over`], the gyro terms of eq. 27).
    pub fn config2_gyro_mean_square(
        &self,
        rates: impl Iterator<Item = Vector3<f64>>,
        delta: &Vector3<f64>,
        sigma_g: f64,
    ) -> f64 {
        gyro_wdot_mean_square_over(&self.design2, rates, delta, sigma_g).x
    }
}

/// The simulations of one scenario through both arrays.
#[derive(Debug, Clone)]
pub struct Pair {
    /// Through configuration 1.
    pub config1: Simulation,
    /// Through configuration 2.
    pub config2: Simulation,
}

impl Pair {
    /// The differentiator for the pair's sample interval.
    ///
    /// # Errors
    /// None for a valid sampling (its interval is positive).
    pub fn differentiator(&self) -> Result<GyroDifferentiator<f64>, PaperError> {
        Ok(GyroDifferentiator::new(self.config1.sampling().dt())?)
    }

    /// The true rates at samples `1 … K` (the samples the errors are averaged over).
    pub fn rates_after_first(&self) -> impl Iterator<Item = Vector3<f64>> + '_ {
        let s = self.config1.sampling();
        (1..s.samples()).map(move |k| self.config1.motion().rate(s.time(k)))
    }
}

/// The ω̇ errors (estimate − truth, rad/s²) of the three methods at one sample.
#[derive(Debug, Clone, Copy)]
pub struct Step {
    /// Sample index.
    pub k: usize,
    /// Time, s.
    pub t: f64,
    /// The truth.
    pub truth: Truth,
    /// Differentiated gyro (eq. 9).
    pub diff: Vector3<f64>,
    /// Configuration 1, gyro-free estimator.
    pub config1: Vector3<f64>,
    /// Configuration 2, gyro-aided estimator.
    pub config2: Vector3<f64>,
}

/// What one streamed trial leaves besides its steps.
#[derive(Debug, Clone, Default)]
pub struct Streamed {
    /// Largest |estimator − closed form| over the run and both arrays, rad/s².
    pub closed_form_deviation: f64,
    /// Largest |gyro of array 1's run − gyro of array 2's run| (0: common random numbers).
    pub gyro_mismatch: f64,
}

/// Stream `trial` through both simulations of `pair` in lock step and call `f` with the ω̇
/// errors of the differentiated gyro (`diff`, designed for the pair's sample interval),
/// configuration 1 and configuration 2 at every sample.
/// Both runs see the same gyro (its draws do not depend on the layout) and the same
/// standard-normal bias draws per sensor index.
pub fn stream(
    arrays: &Arrays,
    pair: &Pair,
    diff: &GyroDifferentiator<f64>,
    trial: Trial,
    mut f: impl FnMut(&Step),
) -> Streamed {
    let mut state = diff.init();
    let mut s1 = pair.config1.sampler(trial);
    let mut s2 = pair.config2.sampler(trial);
    let mut out = Streamed::default();
    let e1 = arrays.design1.estimator();
    let e2 = arrays.design2.estimator();
    while let (Some(a), Some(b)) = (s1.next_sample(), s2.next_sample()) {
        let wd = a.truth.angular_acceleration;
        // the differentiator has no estimate on the first sample (nothing to difference):
        // its error there is taken as zero; the errors are averaged from sample 1 on
        let d = diff.step(&mut state, a.gyro).unwrap_or(wd);
        let w1 = e1.angular_acceleration(a.array, &a.gyro);
        let w2 = e2.angular_acceleration(b.array, &b.gyro);
        if let (Ok(r1), Ok(r2)) = (
            <&[f64; 6]>::try_from(a.array),
            <&[f64; 6]>::try_from(b.array),
        ) {
            let c1 = arrays.closed1.angular_acceleration(r1);
            let c2 = arrays.closed2.angular_acceleration(r2, &b.gyro);
            out.closed_form_deviation = out
                .closed_form_deviation
                .max((w1 - c1).amax())
                .max((w2 - c2).amax());
        }
        out.gyro_mismatch = out.gyro_mismatch.max((a.gyro - b.gyro).amax());
        f(&Step {
            k: a.index,
            t: a.t,
            truth: a.truth,
            diff: d - wd,
            config1: w1 - wd,
            config2: w2 - wd,
        });
    }
    out
}

/// Mean squares of the ω̇x errors of the three methods, and the checks, over samples and
/// trials; merged in a fixed order by [`leverarm::sim::MonteCarlo::map_reduce`].
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Squares {
    /// The differentiated gyro.
    pub diff: MeanSquare,
    /// Configuration 1.
    pub config1: MeanSquare,
    /// Configuration 2.
    pub config2: MeanSquare,
    /// Largest closed-form deviation seen.
    pub closed_form_deviation: f64,
    /// Largest gyro mismatch between the two arrays' runs.
    pub gyro_mismatch: f64,
}

impl Squares {
    /// Add one sample's x errors.
    pub fn add(&mut self, s: &Step) {
        self.diff.add(s.diff.x);
        self.config1.add(s.config1.x);
        self.config2.add(s.config2.x);
    }

    /// Record a trial's checks.
    pub fn checks(&mut self, s: &Streamed) {
        self.closed_form_deviation = self.closed_form_deviation.max(s.closed_form_deviation);
        self.gyro_mismatch = self.gyro_mismatch.max(s.gyro_mismatch);
    }

    /// The merge of two partial sums.
    pub fn merge(a: Self, b: Self) -> Self {
        Self {
            diff: MeanSquare::merge(a.diff, b.diff),
            config1: MeanSquare::merge(a.config1, b.config1),
            config2: MeanSquare::merge(a.config2, b.config2),
            closed_form_deviation: a.closed_form_deviation.max(b.closed_form_deviation),
            gyro_mismatch: a.gyro_mismatch.max(b.gyro_mismatch),
        }
    }

    /// RMS of the three methods: `√(Σe² / n)` (NaN without samples).
    pub fn rms(&self) -> Methods {
        Methods {
            differentiation: self.diff.rms(),
            config1: self.config1.rms(),
            config2: self.config2.rms(),
        }
    }
}

/// One number per method.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Methods {
    /// Differentiated gyro (eq. 9).
    pub differentiation: f64,
    /// Configuration 1 (eq. 24 / gyro-free least squares).
    pub config1: f64,
    /// Configuration 2 (eq. 26 / gyro-aided least squares).
    pub config2: f64,
}

/// Sample indices to keep so that about `rows` remain (every `step`-th, and the last).
pub fn decimation(samples: usize, rows: usize) -> usize {
    (samples / rows.max(1)).max(1)
}

/// The progress bar on stderr (drawn only when stderr is a terminal), in work units of
/// simulated samples.
#[derive(Debug)]
pub struct Progress {
    bar: ProgressBar,
}

impl Progress {
    /// A bar of `total` units.
    pub fn new(total: u64) -> Self {
        let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
        if let Ok(style) = ProgressStyle::with_template(
            "{spinner} {msg:<34} [{bar:32}] {percent:>3}% {elapsed_precise} (eta {eta})",
        ) {
            bar.set_style(style.progress_chars("=> "));
        }
        Self { bar }
    }

    /// Name the stage now running.
    pub fn stage(&self, name: &'static str) {
        self.bar.set_message(name);
    }

    /// Count `units` more done.
    pub fn inc(&self, units: u64) {
        self.bar.inc(units);
    }

    /// Remove the bar.
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}
