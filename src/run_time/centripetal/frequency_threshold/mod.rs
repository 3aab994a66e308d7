//! The paper's improved centripetal method (section 3): low-pass below the angular-frequency
//! threshold Ω\*, mechanical + low-pass above it, decided from the DC residuals that each mode
//! leaves for the vibration measured period by period from the gyro.
//!
//! # Start and fallback: mechanical + low-pass
//!
//! The strategy starts in mechanical + low-pass, whose DC residual
//! `−(m Δωᵀ + Δω mᵀ − 2 (m·Δω) I + W(Δω)) r` is bounded by the gyro error bound for any motion,
//! and stays there until it has measured `P` complete vibration periods of agreeing length
//! (`trust_periods`, default 2). It falls back to it at once whenever periodicity is lost.
//! Until the first switch its output is therefore sample for sample that of
//! [`super::MechanicalLowPass`] with the same filter. Low-pass, whose residual
//! `(Σ − tr Σ I) r` grows with the motion without bound, is only ever chosen on a trusted
//! estimate.
//!
//! # The period-synchronous estimator
//!
//! Per sample the gyro rate `ω_g` is taken about a reference `c` (the last measured mean, so
//! that f32 sums stay accurate), `d = ω_g − c`, and four things happen: the plain sums `n`,
//! `Σ d` and `Σ d dᵀ` (six products) grow, and so does `Σ (Δ³d_a)²`, the squared third
//! difference on the tracked axis `a`, which measures the gyro's white noise; the trigger
//! signal `y`, `x = d_a − ℓ` smoothed by an exponential average with coefficient `α`, is
//! updated; a Schmitt trigger on `y` arms when `y < −β` and fires when `y > +β`; and a
//! counter is compared with the next scheduled event. An upward zero crossing of `y` while
//! armed is interpolated to sub-sample accuracy and becomes a period boundary when the trigger
//! fires. That is all the per-sample work (about 30 flops).
//!
//! The band `β` is half the standard deviation of the rate on the tracked axis with the noise
//! variance `σ̂²` (from the third differences) taken out, and `α = 2q / (1 + q)` with
//! `q = (β / 4σ̂)²` makes the smoothed noise a quarter of the band (an exponential average
//! scales the noise variance by `α / (2 − α)`), so that noise cannot fire the trigger near a
//! slow crossing; without noise `α = 1`. A vibration whose rate is buried in noise is therefore
//! still timed (1° at 0.02 Hz under 3e-3 rad/s of noise at 100 Hz), and one smoothed away is
//! fast and mechanical + low-pass anyway. The smoothing only delays the crossings, by the same
//! amount every period; the moments always come from the raw rate.
//!
//! At a boundary the period just completed yields exact period averages: its length `T`
//! (samples, from the interpolated crossings), and the trapezoid-rule integrals of `d` and
//! `d dᵀ` over `[t₀, t₁]` (the running sums, corrected by the partial sample intervals at both
//! ends) divided by `T`: the mean `m_i` and covariance `C_i` of the gyro rate over exactly one
//! period. A period is admitted when it has at least 4 samples and is no longer than
//! `max_period`; it extends the current run when the lengths of the run's last `P` periods
//! agree, `max T ≤ (1 + tol) min T` (`period_tolerance`, default 0.1). After `P` agreeing
//! periods the estimate is trusted: `m̂` and `Ĉ` pooled (length-weighted) over them, minus the
//! white-noise variance `σ_n² I` on the diagonal of `Ĉ` (`gyro_noise_std` squared when
//! configured, else the pooled `σ̂²`), and `Ω̂ = 2π P / Σ T_i`.
//!
//! Periodicity is lost, and the mode falls back to mechanical + low-pass, when a period is not
//! admitted or does not agree, or when no boundary follows within `(1 + tol)` times the last
//! period (a period that long could no longer agree) or within `max_period` (default 200 s).
//!
//! While no estimate is trusted the trigger's axis (largest variance), centre (mean), band and
//! smoothing come from the sums since the start of the bootstrap, refreshed at doubling sample
//! counts (8, 16, 32, … samples, at most every `2 max_period`, the oldest data halved away
//! beyond that). Once trusted, centre and band follow the pooled window at every boundary, and
//! axis and smoothing are kept. When the centre or the smoothing's delay changes, the crossing
//! that opened the current period is moved to where the trigger would have crossed (by the
//! level change over the slope at the crossing, and by the change of the delay
//! `(1 − α) / α`), so that each period is measured between crossings of one level.
//!
//! # The decision
//!
//! At every boundary with a trusted estimate, the strategy evaluates the general residual
//! formulas (not the small-angle shape of eq. 5), for each gyro-error hypothesis `Δω_v` at the
//! eight sign vertices of the configured per-axis bound: the true mean consistent with the
//! measurement is `m_v = m̂ − Δω_v`, its second moment `Σ_v = Ĉ + m_v m_vᵀ`, and
//!
//! ```text
//! e_L(v) = (Σ_v − tr Σ_v I) r
//! e_M(v) = −(m_v Δω_vᵀ + Δω_v m_vᵀ − 2 (m_v·Δω_v) I + Δω_v Δω_vᵀ − |Δω_v|² I) r
//! ```
//!
//! White gyro noise of variance `σ_n²` per sample and axis adds `2 σ_n² r` to `e_M(v)`:
//! mechanical compensation subtracts `⟨W(n)⟩ r = (σ_n² − 3 σ_n²) r` as well. `σ_n` is
//! `gyro_noise_std` when configured, else the trigger's estimate `σ̂` (above), and its variance
//! is also what is removed from `Ĉ`. Both signs of each vertex are hypotheses of their own,
//! since `m_v` depends on `Δω_v`.
//!
//! Mechanical + low-pass is preferred when it is better for every hypothesis. With the
//! hysteresis band `h` (default 0.04) the strategy moves up to mechanical + low-pass when
//! `|e_L(v)|² > (1 + h)⁴ |e_M(v)|²` for every `v`, and down to low-pass when
//! `|e_L(v)|² < (1 − h)⁴ |e_M(v)|²` for some `v` (squared norms: no square root, no division).
//! Near the threshold `|e_M|` hardly changes with Ω and `|e_L| ∝ Ω²`, so this is the band
//! `Ω̂ ≷ (1 ± h) Ω*` of the paper's criterion, and a mode kept inside it costs at most a factor
//! `(1 + h)²` of the residual. Decisions change the mode at most once per `hold_periods`
//! completed periods (default 2: the next decision rests on new data); the fallback to
//! mechanical + low-pass ignores the hold.
//!
//! A steady turn needs no separate guard: it is not periodic, and on top of a vibration
//! `Σ_v = Ĉ + m_v m_vᵀ` makes low-pass keep `W(m_v) r`, which the comparison sees. Vibration
//! about any axis, z included, enters through `Ĉ`. [`FrequencyThreshold::threshold`] gives
//! the Ω\* at which this decision (with `h = 0`) changes for a vibration of the estimated
//! shape.
//!
//! **One filter path.** The mode selects what enters the one low-pass filter: `f_P` in
//! low-pass mode, `f_P − W(ω_g) r` in mechanical + low-pass mode. The filter is linear and
//! time-invariant, so after a switch its output is exactly the output of the fixed strategy of
//! the new mode plus the free response of its state to the input before the switch, which
//! decays with the filter's impulse response: the output glides from one residual to the
//! other within one filter settling time (about `1/f_c`), without a jump and without an
//! explicit settle. Running one path instead of two halves the filtering cost, the bulk of a
//! step.

use super::vibration_shape::{VibrationShape, largest_root, sign_vertices};
use super::{BuildCentripetal, CentripetalInput, CentripetalMode, CentripetalStrategy, to_f64};
use crate::error::{ParameterError, Requirement};
use crate::filter::{ButterworthLowPass, LowPassSpec, LowPassState};
use crate::kinematics::centripetal;
use crate::process::Process;
use crate::stream::Stream;
use nalgebra::{Matrix3, RealField, Vector3};
use tracker::{Event, Tracker};

#[cfg(test)]
mod tests;
mod tracker;

/// The largest [`FrequencyThresholdConfig::trust_periods`].
pub const MAX_TRUST_PERIODS: u32 = 8;
/// The fewest samples a period may have to be admitted.
const MIN_PERIOD_SAMPLES: f64 = 4.0;
/// The Schmitt trigger's half band as a fraction of the rate's standard deviation.
const SCHMITT_FRACTION: f64 = 0.5;
/// Samples before the first bootstrap refresh (the trigger is off until then).
const FIRST_REFRESH: u64 = 8;
/// In the bootstrap, another axis replaces the tracked one when its variance is this many
/// times larger (so that equal variances, as for θ_m = γ_m, do not swap the axis).
const AXIS_SWITCH_RATIO: f64 = 2.0;
/// The ring of completed periods.
const RING: usize = MAX_TRUST_PERIODS as usize;

/// The configuration of [`FrequencyThreshold`]: everything but the lever arm and the sample
/// rate, which the compensator's [`Stream`] gives when it builds the strategy
/// ([`BuildCentripetal`]). Plain `f64` design-time numbers: one configuration builds an `f32`
/// or an `f64` strategy.
///
/// Build it with [`Self::new`] or [`Self::from_degrees`] and change fields by assignment.
///
/// ```
/// use leverarm::centripetal::{BuildCentripetal, FrequencyThreshold, FrequencyThresholdConfig};
/// use leverarm::filter::LowPassSpec;
/// use leverarm::stream::Stream;
/// use nalgebra::Vector3;
///
/// let mut cfg = FrequencyThresholdConfig::from_degrees(LowPassSpec::new(2, 0.5)?, 0.2);
/// cfg.trust_periods = 3;
/// let s: FrequencyThreshold<f32> = cfg.build(&Stream::new(Vector3::new(1.0f32, 0.0, 0.0), 100.0)?)?;
/// # Ok::<(), leverarm::error::ParameterError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[non_exhaustive]
pub struct FrequencyThresholdConfig {
    /// The low-pass filter of both modes, designed at the stream's rate.
    pub low_pass: LowPassSpec,
    /// Per-axis bound on the gyro error `|Δω_i|`, rad/s (≥ 0): the bias the mechanical
    /// compensation has to live with. A vector because gyro axes differ; use
    /// `Vector3::repeat(δ)` for the paper's 0.2 °/s on every axis. Its signs are unknown, so
    /// the decision holds for every sign pattern.
    pub gyro_error_bound: Vector3<f64>,
    /// Complete vibration periods of agreeing length needed before the estimate is trusted,
    /// and over which it is pooled, 1 to [`MAX_TRUST_PERIODS`]. Default 2.
    pub trust_periods: u32,
    /// Relative tolerance on the period lengths, in (0, 1): the last `trust_periods` periods
    /// agree when `max T ≤ (1 + tol) min T`, and periodicity is lost when no boundary follows
    /// within `(1 + tol)` times the last period. Default 0.1.
    pub period_tolerance: f64,
    /// The longest vibration period the estimator tracks, s (at least 4 sample intervals):
    /// longer periods are not admitted, and without any boundary for this long periodicity
    /// is lost. Default 200 s (0.005 Hz, below the paper's thresholds of 0.0076–0.071 Hz).
    pub max_period: f64,
    /// Relative hysteresis band `h` around the threshold, in [0, 0.5): up to mechanical +
    /// low-pass when `|e_L| > (1 + h)² |e_M|` for every error hypothesis, down when
    /// `|e_L| < (1 − h)² |e_M|` for one. The default 0.04 keeps a wrong mode within the band
    /// within `(1 + h)² ≈ 8 %` of the better residual.
    pub hysteresis: f64,
    /// Completed vibration periods between two mode changes by the decision (the fallback to
    /// mechanical + low-pass is immediate). Default 2.
    pub hold_periods: u32,
    /// White-noise standard deviation of the gyro per sample and axis, rad/s (≥ 0): its
    /// variance is removed from the rate covariance, and twice it times `r` added to the
    /// mechanical residual (mechanical compensation rectifies the noise too). Default `None`:
    /// estimated online from the third differences of the rate on the tracked axis (an upper
    /// bound: a sinusoid sampled 6.7 times per period adds 3 % of its variance, 20 times
    /// 5e-5). `Some(0.0)` for a noiseless gyro.
    pub gyro_noise_std: Option<f64>,
}

impl FrequencyThresholdConfig {
    /// The configuration with the defaults for everything but the filter and the gyro error
    /// bound (rad/s per axis).
    pub fn new(low_pass: LowPassSpec, gyro_error_bound: Vector3<f64>) -> Self {
        Self {
            low_pass,
            gyro_error_bound,
            trust_periods: 2,
            period_tolerance: 0.1,
            max_period: 200.0,
            hysteresis: 0.04,
            hold_periods: 2,
            gyro_noise_std: None,
        }
    }

    /// [`Self::new`] with the same gyro error bound on every axis given in °/s (the paper's
    /// 0.2 °/s).
    pub fn from_degrees(low_pass: LowPassSpec, gyro_error_bound_deg_s: f64) -> Self {
        Self::new(
            low_pass,
            Vector3::repeat(gyro_error_bound_deg_s.to_radians()),
        )
    }
}

impl<T: RealField + Copy> BuildCentripetal<T> for FrequencyThresholdConfig {
    type Strategy = FrequencyThreshold<T>;
    fn build(&self, stream: &Stream<T>) -> Result<FrequencyThreshold<T>, ParameterError> {
        FrequencyThreshold::new(
            *self,
            *stream.lever_arm(),
            self.low_pass.design(stream.sample_rate())?,
        )
    }
}

/// The constants of the estimator and the decision, derived once from the configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Params<T: RealField + Copy> {
    /// `Δω_v`: the eight sign vertices of the gyro error bound.
    hypotheses: [Vector3<T>; 8],
    /// The lever arm `r` the decision is for, and per hypothesis what the mechanical
    /// residual computes that does not depend on the motion ([`OwnTerms`]).
    lever_arm: Vector3<T>,
    own_terms: [OwnTerms<T>; 8],
    /// `(1 + h)⁴` and `(1 − h)⁴`, on squared residual norms.
    up: T,
    down: T,
    /// The configured noise variance, `None`: estimate it.
    noise_var: Option<T>,
    /// `1 + tol`.
    agree: T,
    /// Admitted period lengths, samples.
    min_period: T,
    max_period: T,
    max_period_samples: u64,
    /// The heaviest trigger smoothing: `Ω τ = 1/2` at the longest period.
    min_alpha: T,
    /// The bootstrap sums are halved beyond this many samples.
    boot_cap: u64,
    trust: u32,
    dt: T,
}

/// The paper's improved centripetal method (section 3): see the [module docs](super).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrequencyThreshold<T: RealField + Copy> {
    config: FrequencyThresholdConfig,
    lever_arm: Vector3<T>,
    filter: ButterworthLowPass<Vector3<T>>,
    params: Params<T>,
}

/// The vibration the estimator measured over the last `trust_periods` periods (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct VibrationEstimate<T: RealField + Copy> {
    /// `Ω̂ = 2π / T̂` from the mean period length `T̂`, rad/s.
    pub angular_frequency: T,
    /// `m̂`, the mean gyro rate over the periods (vibration mean plus gyro error), rad/s.
    pub mean_rate: Vector3<T>,
    /// `Ĉ`, the covariance of the gyro rate over the periods with the white-noise variance
    /// removed from the diagonal (clamped at 0), rad²/s².
    pub rate_covariance: Matrix3<T>,
    /// `σ_n²`, the gyro's white-noise variance per sample and axis that was removed:
    /// configured, or estimated over the periods, rad²/s².
    pub noise_variance: T,
}

impl<T: RealField + Copy> VibrationEstimate<T> {
    /// The shape of the vibration if the gyro error were `gyro_error` (rad/s): the true mean
    /// `m = m̂ − Δω` and second moment `Σ = Ĉ + m mᵀ`, per unit frequency (`S = Σ / Ω̂²`,
    /// `μ = m / Ω̂`). `None` while `Ω̂ = 0`.
    pub fn shape(&self, gyro_error: &Vector3<T>) -> Option<VibrationShape<T>> {
        let w = self.angular_frequency;
        if w <= T::zero() {
            return None;
        }
        let m = self.mean_rate - gyro_error;
        let inv = T::one() / w;
        Some(VibrationShape {
            second_moment: (self.rate_covariance + m * m.transpose()) * (inv * inv),
            mean: m * inv,
        })
    }
}

/// The caller-owned state of [`FrequencyThreshold`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrequencyThresholdState<T: RealField + Copy> {
    filter: LowPassState<Vector3<T>>,
    tracker: Tracker<T>,
    mode: CentripetalMode,
    switches: u64,
    since_switch: u32,
}

impl<T: RealField + Copy> FrequencyThresholdState<T> {
    /// The mode in force (`MechanicalLowPass` or `LowPass`).
    pub fn mode(&self) -> CentripetalMode {
        self.mode
    }
    /// How many times the mode changed.
    pub fn switches(&self) -> u64 {
        self.switches
    }
    /// The trusted vibration estimate, `None` while there is none (at the start and after
    /// periodicity is lost). Updated at period boundaries.
    pub fn estimate(&self) -> Option<&VibrationEstimate<T>> {
        self.tracker.estimate.as_ref()
    }
    /// Complete periods of agreeing length in the current run (trusted from
    /// `trust_periods` on).
    pub fn periods(&self) -> u32 {
        self.tracker.run
    }
    /// Samples the estimator has timed (a dropped sample counts, held at the previous rate).
    pub fn samples(&self) -> u64 {
        self.tracker.samples
    }
}

/// `(Σ − tr Σ I) r` with `Σ = C + m mᵀ`: the DC residual of low-pass filtering for a motion
/// with rate mean `m` and covariance `C`.
#[cfg(test)]
fn low_pass_residual<T: RealField + Copy>(
    covariance: &Matrix3<T>,
    mean: &Vector3<T>,
    r: &Vector3<T>,
) -> Vector3<T> {
    low_pass_residual_with(&covariance_terms(covariance, r), mean, r)
}

/// `C r − tr C r`, the terms of the low-pass residual that do not depend on the mean.
fn covariance_terms<T: RealField + Copy>(covariance: &Matrix3<T>, r: &Vector3<T>) -> Vector3<T> {
    covariance * r - r * covariance.trace()
}

/// The low-pass residual with its covariance terms `c` ([`covariance_terms`]) given: the
/// same operations in the same order as evaluating the whole formula.
#[inline(always)]
fn low_pass_residual_with<T: RealField + Copy>(
    c: &Vector3<T>,
    mean: &Vector3<T>,
    r: &Vector3<T>,
) -> Vector3<T> {
    c + mean * mean.dot(r) - r * mean.norm_squared()
}

/// `−(m Δωᵀ + Δω mᵀ − 2 (m·Δω) I + Δω Δωᵀ − |Δω|² I) r`: the DC residual of mechanical
/// compensation with gyro error `Δω` for a motion with rate mean `m`.
#[cfg(test)]
fn mechanical_residual<T: RealField + Copy>(
    mean: &Vector3<T>,
    gyro_error: &Vector3<T>,
    r: &Vector3<T>,
) -> Vector3<T> {
    mechanical_residual_with(mean, gyro_error, r, &own_terms(gyro_error, r))
}

/// What the mechanical residual computes from the gyro error `Δω` and `r` alone.
#[derive(Debug, Clone, Copy, PartialEq)]
struct OwnTerms<T: RealField + Copy> {
    /// `Δω·r`.
    dot: T,
    /// `Δω (Δω·r)`.
    along: Vector3<T>,
    /// `|Δω|² r`.
    square: Vector3<T>,
}

fn own_terms<T: RealField + Copy>(gyro_error: &Vector3<T>, r: &Vector3<T>) -> OwnTerms<T> {
    let d = gyro_error;
    OwnTerms {
        dot: d.dot(r),
        along: d * d.dot(r),
        square: r * d.norm_squared(),
    }
}

/// The mechanical residual with its motion-free terms `own` ([`own_terms`]) given: the same
/// operations in the same order as evaluating the whole formula.
#[inline(always)]
fn mechanical_residual_with<T: RealField + Copy>(
    mean: &Vector3<T>,
    gyro_error: &Vector3<T>,
    r: &Vector3<T>,
    own: &OwnTerms<T>,
) -> Vector3<T> {
    let (m, d) = (mean, gyro_error);
    let two = T::one() + T::one();
    -(m * own.dot + d * m.dot(r) - r * (two * m.dot(d)) + own.along - own.square)
}

/// `2 σ_n² r`: what white gyro noise of variance `σ_n²` per axis adds to the mechanical
/// residual (`⟨W(n)⟩ = σ_n² I − 3 σ_n² I`, and mechanical compensation subtracts it).
fn noise_residual<T: RealField + Copy>(noise_var: T, r: &Vector3<T>) -> Vector3<T> {
    r * (noise_var + noise_var)
}

/// Whether mechanical + low-pass is preferred for the estimate `e` in mode `mode`, with the
/// hysteresis of the module docs.
///
/// The residuals are the formulas of the module docs term for term in their order, with
/// what does not depend on the hypothesis (`C r − tr C r`, the noise term) computed once
/// per decision and what does not depend on the motion once per strategy, and the
/// hypotheses tested in turn, stopping at the first that settles the answer.
fn prefer_mechanical<T: RealField + Copy>(
    p: &Params<T>,
    e: &VibrationEstimate<T>,
    mode: CentripetalMode,
) -> bool {
    let r = &p.lever_arm;
    let noise = noise_residual(e.noise_variance, r);
    let covariance = covariance_terms(&e.rate_covariance, r);
    let norms = |v: usize| hypothesis_norms(p, e, &covariance, &noise, v);
    match mode {
        CentripetalMode::LowPass => (0..8).all(|v| {
            let (l, m) = norms(v);
            l > p.up * m
        }),
        _ => !(0..8).any(|v| {
            let (l, m) = norms(v);
            l < p.down * m
        }),
    }
}

/// The squared norms `(|e_L|², |e_M|²)` of the residuals under hypothesis `v`, with the
/// decision's hypothesis-free terms `covariance` ([`covariance_terms`]) and `noise`
/// ([`noise_residual`]) given. Inlined into the decision, so that the estimate and the
/// terms stay in registers across the hypotheses.
#[inline(always)]
fn hypothesis_norms<T: RealField + Copy>(
    p: &Params<T>,
    e: &VibrationEstimate<T>,
    covariance: &Vector3<T>,
    noise: &Vector3<T>,
    v: usize,
) -> (T, T) {
    let r = &p.lever_arm;
    let dw = &p.hypotheses[v];
    let m = e.mean_rate - dw;
    let low_pass = low_pass_residual_with(covariance, &m, r);
    let mechanical = mechanical_residual_with(&m, dw, r, &p.own_terms[v]) + noise;
    (low_pass.norm_squared(), mechanical.norm_squared())
}

impl<T: RealField + Copy> FrequencyThreshold<T> {
    /// Validate `config` and build the strategy for the triad at `lever_arm` around `filter`,
    /// which also fixes the sample interval.
    ///
    /// # Errors
    /// A [`ParameterError`] naming `gyro_error_bound` (non-finite or negative),
    /// `trust_periods` (outside 1..=[`MAX_TRUST_PERIODS`]), `period_tolerance` (not in
    /// (0, 1)), `max_period` (shorter than 4 sample intervals of `filter`, or not finite),
    /// `hysteresis` (outside [0, 0.5)) or `gyro_noise_std` (non-finite or negative).
    fn new(
        config: FrequencyThresholdConfig,
        lever_arm: Vector3<T>,
        filter: ButterworthLowPass<Vector3<T>>,
    ) -> Result<Self, ParameterError> {
        Requirement::NonNegative
            .check_all("gyro_error_bound", config.gyro_error_bound.iter().copied())?;
        let trust = Requirement::IntegerIn {
            min: 1,
            max: u64::from(MAX_TRUST_PERIODS),
        };
        trust.check("trust_periods", f64::from(config.trust_periods))?;
        Requirement::Between { min: 0.0, max: 1.0 }
            .check("period_tolerance", config.period_tolerance)?;
        let dt_f = filter.sample_interval();
        Requirement::AtLeast(MIN_PERIOD_SAMPLES * dt_f).check("max_period", config.max_period)?;
        Requirement::InRange { min: 0.0, max: 0.5 }.check("hysteresis", config.hysteresis)?;
        if let Some(sigma) = config.gyro_noise_std {
            Requirement::NonNegative.check("gyro_noise_std", sigma)?;
        }
        let h: T = nalgebra::convert(config.hysteresis);
        let bound: Vector3<T> = config.gyro_error_bound.map(nalgebra::convert);

        let one = T::one();
        let fourth = |x: T| (x * x) * (x * x);
        let v = sign_vertices(&bound);
        let max_period: T = nalgebra::convert(config.max_period * filter.sample_rate());
        let max_period_samples = (to_f64(max_period) as u64).saturating_add(1);
        let hypotheses = [v[0], v[1], v[2], v[3], -v[0], -v[1], -v[2], -v[3]];
        let params = Params {
            hypotheses,
            lever_arm,
            own_terms: hypotheses.map(|dw| own_terms(&dw, &lever_arm)),
            up: fourth(one + h),
            down: fourth(one - h),
            noise_var: config.gyro_noise_std.map(|s| nalgebra::convert(s * s)),
            agree: one + nalgebra::convert(config.period_tolerance),
            min_period: nalgebra::convert(MIN_PERIOD_SAMPLES),
            max_period,
            max_period_samples,
            min_alpha: (nalgebra::convert::<f64, T>(2.0 * core::f64::consts::TAU) / max_period)
                .min(one),
            boot_cap: max_period_samples.saturating_mul(2).max(2 * FIRST_REFRESH),
            trust: config.trust_periods,
            dt: nalgebra::convert(dt_f),
        };
        Ok(Self {
            config,
            lever_arm,
            filter,
            params,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &FrequencyThresholdConfig {
        &self.config
    }
    /// The low-pass filter.
    pub fn filter(&self) -> &ButterworthLowPass<Vector3<T>> {
        &self.filter
    }
    /// The lever arm `r`, m (the stream's).
    pub fn lever_arm(&self) -> &Vector3<T> {
        &self.lever_arm
    }

    /// The threshold Ω\* (rad/s) for the vibration currently estimated in `state`: the
    /// frequency at which a vibration of the estimated shape ([`VibrationEstimate::shape`])
    /// would have equal residual norms, the largest over the gyro error hypotheses
    /// ([`VibrationShape::exact_norm_threshold`]). Above it the decision (with `h = 0`)
    /// prefers mechanical + low-pass. `None` without a trusted estimate, or when low-pass
    /// leaves no residual for some hypothesis.
    pub fn threshold(&self, state: &FrequencyThresholdState<T>) -> Option<T> {
        let e = state.estimate()?;
        let r = &self.lever_arm;
        let noise = noise_residual(e.noise_variance, r);
        let mut worst: Option<T> = None;
        for dw in &self.params.hypotheses {
            let shape = e.shape(dw)?;
            // e_M(Ω) = −(Ω b⃗ + c⃗), with the noise term in c⃗
            let c = dw * dw.dot(r) - r * dw.norm_squared() - noise;
            let t = largest_root(
                shape.low_pass_norm(r),
                &shape.mechanical_linear_vector(r, dw),
                &c,
            )?;
            worst = Some(worst.map_or(t, |w| w.max(t)));
        }
        worst
    }

    /// React to what the estimator saw: decide at trusted boundaries, fall back otherwise.
    /// Most samples are quiet: that test is inlined, the rest is not.
    #[inline(always)]
    fn react(&self, s: &mut FrequencyThresholdState<T>, event: Event) {
        if event != Event::Quiet {
            self.react_to(s, event);
        }
    }

    #[inline(never)]
    #[cold]
    fn react_to(&self, s: &mut FrequencyThresholdState<T>, event: Event) {
        let want = match event {
            Event::Quiet => return,
            Event::Lost => CentripetalMode::MechanicalLowPass,
            Event::Period { trusted } => {
                s.since_switch = s.since_switch.saturating_add(1);
                match (trusted, s.tracker.estimate.as_ref()) {
                    (true, Some(e)) => {
                        if s.since_switch < self.config.hold_periods {
                            return;
                        }
                        if prefer_mechanical(&self.params, e, s.mode) {
                            CentripetalMode::MechanicalLowPass
                        } else {
                            CentripetalMode::LowPass
                        }
                    }
                    _ => CentripetalMode::MechanicalLowPass,
                }
            }
        };
        if want != s.mode {
            s.mode = want;
            s.switches = s.switches.saturating_add(1);
            s.since_switch = 0;
        }
    }
}

impl<T: RealField + Copy> Process for FrequencyThreshold<T> {
    type Input<'a> = CentripetalInput<T>;
    type Output = Vector3<T>;
    type State = FrequencyThresholdState<T>;

    /// A fresh state, in mechanical + low-pass (module docs).
    fn init(&self) -> Self::State {
        FrequencyThresholdState {
            filter: self.filter.init(),
            tracker: Tracker::new(),
            mode: CentripetalMode::MechanicalLowPass,
            switches: 0,
            since_switch: u32::MAX,
        }
    }

    #[inline(always)]
    fn step(&self, state: &mut Self::State, input: CentripetalInput<T>) -> Vector3<T> {
        let event = state.tracker.step(&self.params, &input.omega_gyro);
        self.react(state, event);
        let x = match state.mode {
            CentripetalMode::LowPass => input.f_p,
            _ => input.f_p - centripetal(&input.omega_gyro, &self.lever_arm),
        };
        self.filter.step(&mut state.filter, x)
    }

    /// A dropped sample still takes its time: the estimator is fed the last rate again (a
    /// sample-and-hold), so that period lengths stay in true samples. The filter is not
    /// stepped (its time base shifts by one interval, as for any dropped sample).
    fn skip(&self, state: &mut Self::State) {
        if state.tracker.samples == 0 {
            return;
        }
        let held = state.tracker.held();
        let event = state.tracker.step(&self.params, &held);
        self.react(state, event);
    }
}

impl<T: RealField + Copy> CentripetalStrategy<T> for FrequencyThreshold<T> {
    type Mode = CentripetalMode;

    fn mode(&self, state: &FrequencyThresholdState<T>) -> CentripetalMode {
        state.mode
    }

    fn settle(&self, state: &mut Self::State, force: &Vector3<T>) {
        self.filter.settle(&mut state.filter, *force);
    }
}
