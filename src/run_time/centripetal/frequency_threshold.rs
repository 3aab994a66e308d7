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

/// Plain sums of `n` rate samples about the reference: `Σ d`, the upper triangle of
/// `Σ d dᵀ` (xx, xy, xz, yy, yz, zz) and `Σ (Δ³d_a)²`, the squared third differences on the
/// tracked axis (white noise of variance σ² gives 20σ² per sample, a sinusoid sampled `n`
/// times per period `(2 sin(π/n))⁶` times its variance: 0.55 at 6.7 samples per period,
/// 1e-3 at 20).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Sums<T: RealField + Copy> {
    n: u64,
    s1: Vector3<T>,
    s2: [T; 6],
    rough: T,
}

impl<T: RealField + Copy> Sums<T> {
    fn zero() -> Self {
        Self {
            n: 0,
            s1: Vector3::zeros(),
            s2: [T::zero(); 6],
            rough: T::zero(),
        }
    }

    /// One sample `d` with third difference `dd` on the tracked axis: four adds and seven
    /// multiply-adds.
    #[inline(always)]
    fn add(&mut self, d: &Vector3<T>, dd: T) {
        self.n += 1;
        self.s1 += d;
        self.rough += dd * dd;
        let s = &mut self.s2;
        s[0] += d.x * d.x;
        s[1] += d.x * d.y;
        s[2] += d.x * d.z;
        s[3] += d.y * d.y;
        s[4] += d.y * d.z;
        s[5] += d.z * d.z;
    }

    fn merge(&mut self, o: &Self) {
        self.n += o.n;
        self.s1 += o.s1;
        self.rough += o.rough;
        for (a, b) in self.s2.iter_mut().zip(&o.s2) {
            *a += *b;
        }
    }

    /// The white-noise variance per sample the third differences imply, an upper bound (the
    /// signal adds to it).
    fn noise(&self) -> T {
        if self.n == 0 {
            return T::zero();
        }
        let twenty: T = nalgebra::convert(20.0);
        self.rough / (twenty * count::<T>(self.n))
    }

    /// Re-express the sums about a reference moved by `delta`: `d' = d − δ`.
    fn recentre(&mut self, delta: &Vector3<T>) {
        let n: T = count(self.n);
        let m = outer(&self.s1, delta);
        let dd = outer(delta, delta);
        let s2 = self.second() - m - m.transpose() + dd * n;
        self.s2 = upper(&s2);
        self.s1 -= delta * n;
    }

    /// Halve the weight of every sample (forget old bootstrap data).
    fn halve(&mut self) {
        let half: T = nalgebra::convert(0.5);
        self.n /= 2;
        self.s1 *= half;
        self.rough *= half;
        for s in &mut self.s2 {
            *s *= half;
        }
    }

    fn second(&self) -> Matrix3<T> {
        let s = &self.s2;
        Matrix3::new(s[0], s[1], s[2], s[1], s[3], s[4], s[2], s[4], s[5])
    }
}

/// An upward zero crossing of the trigger signal between samples `k − 1` and `k`, at
/// `t = k − 1 + frac` (samples), moved later by `shift` samples when the centre moved.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Crossing<T: RealField + Copy> {
    k: u64,
    frac: T,
    /// `d` at samples `k − 1` and `k`.
    before: Vector3<T>,
    after: Vector3<T>,
    /// `x_k − x_{k−1} > 0`, per sample.
    slope: T,
    shift: T,
}

impl<T: RealField + Copy> Crossing<T> {
    /// `d` interpolated at the crossing.
    fn value(&self) -> Vector3<T> {
        self.before + (self.after - self.before) * self.frac
    }
}

/// One completed period: length (samples), mean rate (absolute), covariance and the noise
/// variance per sample on the tracked axis ([`Sums::noise`]).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Period<T: RealField + Copy> {
    length: T,
    mean: Vector3<T>,
    covariance: Matrix3<T>,
    noise: T,
}

/// What one sample did to the estimator.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Event {
    Quiet,
    /// A period closed; `trusted` when the estimate is trusted from this period on.
    Period {
        trusted: bool,
    },
    /// No boundary in time: periodicity lost.
    Lost,
}

/// The estimator's state (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Tracker<T: RealField + Copy> {
    // touched every sample
    reference: Vector3<T>,
    axis: usize,
    level: T,
    band: T,
    /// The trigger signal `y`: `x` smoothed with coefficient `alpha`.
    y: T,
    alpha: T,
    /// `d_a` of the last three samples, for the third difference.
    hist: [T; 3],
    active: bool,
    armed: bool,
    prev: Vector3<T>,
    since: Sums<T>,
    samples: u64,
    next_event: u64,
    // touched at events only
    period: Sums<T>,
    boot: Sums<T>,
    pending: Option<Crossing<T>>,
    start: Option<Crossing<T>>,
    deadline: u64,
    next_refresh: u64,
    ring: [Period<T>; RING],
    head: usize,
    run: u32,
    estimate: Option<VibrationEstimate<T>>,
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

/// `n` as `T`.
fn count<T: RealField + Copy>(n: u64) -> T {
    nalgebra::convert(n as f64)
}

fn outer<T: RealField + Copy>(a: &Vector3<T>, b: &Vector3<T>) -> Matrix3<T> {
    a * b.transpose()
}

fn upper<T: RealField + Copy>(m: &Matrix3<T>) -> [T; 6] {
    [
        m[(0, 0)],
        m[(0, 1)],
        m[(0, 2)],
        m[(1, 1)],
        m[(1, 2)],
        m[(2, 2)],
    ]
}

/// `(Σ − tr Σ I) r` with `Σ = C + m mᵀ`: the DC residual of low-pass filtering for a motion
/// with rate mean `m` and covariance `C`.
fn low_pass_residual<T: RealField + Copy>(
    covariance: &Matrix3<T>,
    mean: &Vector3<T>,
    r: &Vector3<T>,
) -> Vector3<T> {
    covariance * r - r * covariance.trace() + mean * mean.dot(r) - r * mean.norm_squared()
}

/// `−(m Δωᵀ + Δω mᵀ − 2 (m·Δω) I + Δω Δωᵀ − |Δω|² I) r`: the DC residual of mechanical
/// compensation with gyro error `Δω` for a motion with rate mean `m`.
fn mechanical_residual<T: RealField + Copy>(
    mean: &Vector3<T>,
    gyro_error: &Vector3<T>,
    r: &Vector3<T>,
) -> Vector3<T> {
    let (m, d) = (mean, gyro_error);
    let two = T::one() + T::one();
    -(m * d.dot(r) + d * m.dot(r) - r * (two * m.dot(d)) + d * d.dot(r) - r * d.norm_squared())
}

/// `2 σ_n² r`: what white gyro noise of variance `σ_n²` per axis adds to the mechanical
/// residual (`⟨W(n)⟩ = σ_n² I − 3 σ_n² I`, and mechanical compensation subtracts it).
fn noise_residual<T: RealField + Copy>(noise_var: T, r: &Vector3<T>) -> Vector3<T> {
    r * (noise_var + noise_var)
}

/// Whether mechanical + low-pass is preferred for the estimate `e` in mode `mode`, with the
/// hysteresis of the module docs.
fn prefer_mechanical<T: RealField + Copy>(
    p: &Params<T>,
    e: &VibrationEstimate<T>,
    r: &Vector3<T>,
    mode: CentripetalMode,
) -> bool {
    // squared norms (|e_L|², |e_M|²) per hypothesis
    let noise = noise_residual(e.noise_variance, r);
    let norms = p.hypotheses.map(|dw| {
        let m = e.mean_rate - dw;
        (
            low_pass_residual(&e.rate_covariance, &m, r).norm_squared(),
            (mechanical_residual(&m, &dw, r) + noise).norm_squared(),
        )
    });
    match mode {
        CentripetalMode::LowPass => norms.iter().all(|(l, m)| *l > p.up * *m),
        _ => !norms.iter().any(|(l, m)| *l < p.down * *m),
    }
}

impl<T: RealField + Copy> Tracker<T> {
    fn new() -> Self {
        let z = Vector3::zeros();
        Self {
            reference: z,
            axis: 0,
            level: T::zero(),
            band: T::zero(),
            y: T::zero(),
            alpha: T::one(),
            hist: [T::zero(); 3],
            active: false,
            armed: false,
            prev: z,
            since: Sums::zero(),
            samples: 0,
            next_event: FIRST_REFRESH,
            period: Sums::zero(),
            boot: Sums::zero(),
            pending: None,
            start: None,
            deadline: u64::MAX,
            next_refresh: FIRST_REFRESH,
            ring: [Period {
                length: T::zero(),
                mean: z,
                covariance: Matrix3::zeros(),
                noise: T::zero(),
            }; RING],
            head: 0,
            run: 0,
            estimate: None,
        }
    }

    /// One finite gyro sample (rad/s): the per-sample work of the module docs, and the
    /// boundary and timer work when due.
    #[inline(always)]
    fn step(&mut self, p: &Params<T>, w: &Vector3<T>) -> Event {
        let k = self.samples;
        self.samples = k + 1;
        let d = w - self.reference;
        let xa = d[self.axis];
        if k == 0 {
            self.hist = [xa; 3];
        }
        let [h1, h2, h3] = self.hist;
        let three: T = nalgebra::convert(3.0);
        let dd = (xa - h3) - three * (h1 - h2);
        self.hist = [xa, h1, h2];
        let py = self.y;
        let y = py + self.alpha * (xa - self.level - py);
        self.y = y;
        if self.armed && py <= T::zero() && y > T::zero() {
            self.cross(k, &d, py, y);
        }
        self.since.add(&d, dd);
        self.prev = d;
        let mut event = Event::Quiet;
        if self.active {
            if self.armed {
                if y > self.band {
                    self.armed = false;
                    event = self.boundary(p, k);
                }
            } else if y < -self.band {
                self.armed = true;
            }
        }
        if self.samples >= self.next_event && self.timer(p) {
            event = Event::Lost;
        }
        event
    }

    /// An armed upward zero crossing of the trigger signal (`py ≤ 0 < y`) between samples
    /// `k − 1` and `k` (not yet in the sums).
    fn cross(&mut self, k: u64, d: &Vector3<T>, py: T, y: T) {
        self.period.merge(&self.since);
        self.since = Sums::zero();
        let slope = y - py;
        self.pending = Some(Crossing {
            k,
            frac: -py / slope,
            before: self.prev,
            after: *d,
            slope,
            shift: T::zero(),
        });
    }

    /// The trigger fired: the latest crossing is a period boundary.
    fn boundary(&mut self, p: &Params<T>, k: u64) -> Event {
        let Some(end) = self.pending.take() else {
            return Event::Quiet;
        };
        let sums = self.period;
        self.period = self.since;
        self.since = Sums::zero();
        let Some(start) = self.start.replace(end) else {
            // the first boundary: what came before is bootstrap material
            self.boot.merge(&sums);
            self.deadline = end.k.saturating_add(p.max_period_samples);
            self.schedule();
            return Event::Quiet;
        };
        let period = close(p, &self.reference, &start, &end, &sums);
        let trusted = self.admit(p, period.as_ref());
        if trusted {
            let (estimate, raw_var, noise) = self.pooled(p);
            self.estimate = Some(estimate);
            self.next_refresh = u64::MAX;
            self.follow(p, &estimate.mean_rate, raw_var, noise, false);
        } else {
            self.distrust(k + 1);
            self.boot.merge(&sums);
        }
        // the next boundary is due one period after this one fired
        self.deadline = (k + 1).saturating_add(match period {
            Some(q) => {
                let limit = (q.length * p.agree).min(p.max_period);
                (to_f64(limit) as u64).saturating_add(1)
            }
            None => p.max_period_samples,
        });
        self.schedule();
        Event::Period { trusted }
    }

    /// Add a closed period to the run (or break it); `true` when the run is trusted.
    fn admit(&mut self, p: &Params<T>, period: Option<&Period<T>>) -> bool {
        let Some(q) = period else {
            self.run = 0;
            return false;
        };
        let (mut lo, mut hi) = (q.length, q.length);
        for i in 0..self.run.min(p.trust - 1) as usize {
            let l = self.ring[(self.head + RING - 1 - i) % RING].length;
            lo = lo.min(l);
            hi = hi.max(l);
        }
        self.run = if hi <= lo * p.agree {
            self.run.saturating_add(1)
        } else {
            1
        };
        self.ring[self.head] = *q;
        self.head = (self.head + 1) % RING;
        self.run >= p.trust
    }

    /// The estimate pooled over the last `trust` periods, the raw rate variance on the
    /// tracked axis (noise included) and the noise variance there, for the trigger.
    fn pooled(&self, p: &Params<T>) -> (VibrationEstimate<T>, T, T) {
        let last = |i: usize| &self.ring[(self.head + RING - 1 - i) % RING];
        let n = p.trust as usize;
        let mut total = T::zero();
        let mut mean = Vector3::zeros();
        let mut noise = T::zero();
        for i in 0..n {
            total += last(i).length;
            mean += last(i).mean * last(i).length;
            noise += last(i).noise * last(i).length;
        }
        let inv = T::one() / total;
        mean *= inv;
        let mut cov = Matrix3::zeros();
        for i in 0..n {
            let q = last(i);
            let dm = q.mean - mean;
            cov += (q.covariance + dm * dm.transpose()) * q.length;
        }
        cov *= inv;
        noise *= inv;
        let raw_var = cov[(self.axis, self.axis)];
        let noise_variance = p.noise_var.unwrap_or(noise);
        for i in 0..3 {
            cov[(i, i)] = (cov[(i, i)] - noise_variance).max(T::zero());
        }
        let two_pi: T = nalgebra::convert(core::f64::consts::TAU);
        let estimate = VibrationEstimate {
            angular_frequency: two_pi * count::<T>(n as u64) * inv / p.dt,
            mean_rate: mean,
            rate_covariance: cov,
            noise_variance,
        };
        (estimate, raw_var, noise)
    }

    /// Centre the trigger and the sums on `mean` (absolute, rad/s), set the band from the
    /// variance `var` on the tracked axis less its noise variance `noise`, and, with
    /// `smoothing` (in the bootstrap; a trusted run keeps its smoothing and so its delay), the
    /// smoothing so that the smoothed noise is a quarter of the band: for an EMA with
    /// coefficient α the noise variance falls by `α / (2 − α)`.
    fn follow(&mut self, p: &Params<T>, mean: &Vector3<T>, var: T, noise: T, smoothing: bool) {
        let delta = mean - self.reference;
        self.recentre(&delta);
        self.set_level(T::zero());
        let fraction: T = nalgebra::convert(SCHMITT_FRACTION);
        self.band = fraction * (var - noise).max(T::zero()).sqrt();
        if !smoothing {
            return;
        }
        let one = T::one();
        let alpha = if noise > T::zero() {
            let four: T = nalgebra::convert(4.0);
            let q = self.band * self.band / (four * four * noise);
            (q + q) / (one + q)
        } else {
            one
        };
        self.set_alpha(alpha.max(p.min_alpha).min(one));
    }

    /// Change the trigger's smoothing; the recorded crossings move by the change of the
    /// EMA's delay `(1 − α) / α` samples (its group delay at low frequency).
    fn set_alpha(&mut self, alpha: T) {
        let one = T::one();
        let lag = |a: T| (one - a) / a;
        let change = lag(alpha) - lag(self.alpha);
        self.alpha = alpha;
        self.shift_crossings(change);
    }

    /// Move the recorded crossings later by `samples` (at most a maximum period in all).
    fn shift_crossings(&mut self, samples: T) {
        let limit: T = count(u64::from(u32::MAX));
        for c in [&mut self.start, &mut self.pending].into_iter().flatten() {
            c.shift = (c.shift + samples).max(-limit).min(limit);
        }
    }

    /// Move the reference by `delta`; every relative quantity is re-expressed, nothing moves.
    fn recentre(&mut self, delta: &Vector3<T>) {
        self.reference += delta;
        self.since.recentre(delta);
        self.period.recentre(delta);
        self.boot.recentre(delta);
        self.prev -= delta;
        self.level -= delta[self.axis];
        for h in &mut self.hist {
            *h -= delta[self.axis];
        }
        for c in [&mut self.start, &mut self.pending].into_iter().flatten() {
            c.before -= delta;
            c.after -= delta;
        }
    }

    /// Move the trigger's centre to `level`; the recorded crossings move to where the rate
    /// crossed the new level (by the level change over their slope, at most a maximum
    /// period).
    fn set_level(&mut self, level: T) {
        let change = level - self.level;
        self.level = level;
        self.y -= change;
        let limit: T = count(u64::from(u32::MAX));
        for c in [&mut self.start, &mut self.pending].into_iter().flatten() {
            c.shift = (c.shift + change / c.slope).max(-limit).min(limit);
        }
    }

    /// The estimate is not (or no longer) trusted: restart the bootstrap if it was.
    fn distrust(&mut self, now: u64) {
        if self.next_refresh == u64::MAX {
            self.boot = Sums::zero();
            self.next_refresh = now.saturating_add(FIRST_REFRESH);
        }
        self.estimate = None;
    }

    /// A scheduled event is due; `true` when periodicity was lost.
    fn timer(&mut self, p: &Params<T>) -> bool {
        let now = self.samples;
        let mut lost = false;
        if now >= self.deadline {
            // the period that the last boundary opened is void
            lost = true;
            self.start = None;
            self.run = 0;
            self.deadline = u64::MAX;
            self.distrust(now);
        }
        if now >= self.next_refresh {
            self.refresh(p, now);
        }
        self.schedule();
        lost
    }

    /// The bootstrap: axis, centre and band from every sample since it began (module docs).
    fn refresh(&mut self, p: &Params<T>, now: u64) {
        // data that no period can use any more is bootstrap material
        if self.start.is_none() {
            self.boot.merge(&self.period);
            self.period = Sums::zero();
            let stale = self.since.n > p.max_period_samples;
            if self.pending.is_none() || stale {
                self.pending = None;
                self.boot.merge(&self.since);
                self.since = Sums::zero();
            }
        }
        let mut all = self.boot;
        all.merge(&self.period);
        all.merge(&self.since);
        if all.n >= 2 {
            let inv = T::one() / count::<T>(all.n);
            let mean = all.s1 * inv;
            let s2 = all.second() * inv;
            let var = Vector3::from_fn(|i, _| s2[(i, i)] - mean[i] * mean[i]);
            // compared without the noise (taken to be the same on every axis), so that a
            // vibration below the noise still wins over an axis with noise only
            let noise = all.noise();
            let signal = var.map(|v| v - noise);
            let best = signal.imax();
            let ratio: T = nalgebra::convert(AXIS_SWITCH_RATIO);
            if best != self.axis && signal[best] > ratio * signal[self.axis].max(T::zero()) {
                // a new axis: crossings on the old one mean nothing
                self.y = self.prev[best] - self.level;
                self.hist = [self.prev[best]; 3];
                self.axis = best;
                self.start = None;
                self.pending = None;
                self.armed = false;
                self.run = 0;
                self.deadline = u64::MAX;
                self.boot = all;
                self.period = Sums::zero();
                self.since = Sums::zero();
            }
            let axis_var = var[self.axis];
            self.follow(p, &(self.reference + mean), axis_var, noise, true);
            self.active = true;
        }
        if self.boot.n > p.boot_cap {
            self.boot.halve();
        }
        let step = all.n.max(FIRST_REFRESH).min(p.boot_cap / 2);
        self.next_refresh = now.saturating_add(step);
    }

    fn schedule(&mut self) {
        self.next_event = self.deadline.min(self.next_refresh);
    }
}

/// The period between the crossings `start` and `end` with the running sums `sums` of its
/// samples: length and moments by the trapezoid rule over `[t₀, t₁]` (partial intervals at
/// both ends by linear interpolation), or `None` when its length is not admitted.
fn close<T: RealField + Copy>(
    p: &Params<T>,
    reference: &Vector3<T>,
    start: &Crossing<T>,
    end: &Crossing<T>,
    sums: &Sums<T>,
) -> Option<Period<T>> {
    let length = count::<T>(end.k - start.k) + end.frac - start.frac - start.shift;
    if !(length >= p.min_period && length <= p.max_period) {
        return None;
    }
    let half: T = nalgebra::convert(0.5);
    let one = T::one();
    // the trapezoid rule: Σ s_k − (s_first + s_last)/2, plus the partial intervals
    // [t₀, k₀] of length a and [k₁ − 1, t₁] of length b, minus the shifted-out start
    let (a, b) = ((one - start.frac) * half, end.frac * half);
    let (c0, c1) = (start.value(), end.value());
    let (first, last) = (&start.after, &end.before);
    let s1 =
        sums.s1 - (first + last) * half + (c0 + first) * a + (last + c1) * b - c0 * start.shift;
    let o = |v: &Vector3<T>| outer(v, v);
    let s2 = sums.second() - (o(first) + o(last)) * half
        + (o(&c0) + o(first)) * a
        + (o(last) + o(&c1)) * b
        - o(&c0) * start.shift;
    let inv = one / length;
    let mean = s1 * inv;
    Some(Period {
        length,
        mean: reference + mean,
        covariance: s2 * inv - mean * mean.transpose(),
        noise: sums.noise(),
    })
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
        let params = Params {
            hypotheses: [v[0], v[1], v[2], v[3], -v[0], -v[1], -v[2], -v[3]],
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
                        if prefer_mechanical(&self.params, e, &self.lever_arm, s.mode) {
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
        let t = &state.tracker;
        if t.samples == 0 {
            return;
        }
        let held = t.reference + t.prev;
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::{AngularMotion, AngularVibration, RateMoments};
    use crate::rectification::{low_pass_dc_residual, mechanical_dc_residual};
    use approx::assert_relative_eq;

    fn config() -> FrequencyThresholdConfig {
        FrequencyThresholdConfig::from_degrees(LowPassSpec::new(2, 0.05).unwrap(), 0.2)
    }

    fn strategy(fs: f64) -> FrequencyThreshold<f64> {
        config()
            .build(&Stream::new(Vector3::x(), fs).unwrap())
            .unwrap()
    }

    fn input(f_p: Vector3<f64>, omega_gyro: Vector3<f64>) -> CentripetalInput<f64> {
        CentripetalInput { f_p, omega_gyro }
    }

    #[test]
    fn run_time_residuals_equal_the_design_time_ones() {
        let r = Vector3::new(0.3, -0.7, 0.5);
        let dw = Vector3::new(0.003, -0.001, 0.002);
        let m = Vector3::new(0.01, 0.2, -0.05);
        let c = Matrix3::new(0.4, 0.1, -0.05, 0.1, 0.3, 0.02, -0.05, 0.02, 0.1);
        let moments = RateMoments {
            mean: m,
            second_moment: c + m * m.transpose(),
        };
        assert_relative_eq!(
            low_pass_residual(&c, &m, &r),
            low_pass_dc_residual(&moments, &r),
            max_relative = 1e-14
        );
        assert_relative_eq!(
            mechanical_residual(&m, &dw, &r),
            mechanical_dc_residual(&moments, &r, &dw),
            max_relative = 1e-14
        );
    }

    #[test]
    fn sums_recentre_exactly() {
        let pts = [
            Vector3::new(1.0, 2.0, -1.0),
            Vector3::new(0.5, -0.3, 0.2),
            Vector3::new(-2.0, 0.1, 0.7),
        ];
        let delta = Vector3::new(0.3, -1.0, 2.0);
        let (mut a, mut b) = (Sums::zero(), Sums::zero());
        for p in &pts {
            a.add(p, 0.5);
            b.add(&(p - delta), 0.5);
        }
        a.recentre(&delta);
        assert_eq!(a.n, b.n);
        assert_relative_eq!(a.s1, b.s1, epsilon = 1e-14);
        assert_relative_eq!(a.second(), b.second(), epsilon = 1e-13);
    }

    #[test]
    fn no_motion_stays_mechanical() {
        let s = strategy(100.0);
        let mut st = s.init();
        let bias = Vector3::repeat(0.2f64.to_radians());
        for _ in 0..5000 {
            s.step(&mut st, input(Vector3::new(0.0, 0.0, 9.8), bias));
        }
        assert_eq!(st.mode(), CentripetalMode::MechanicalLowPass);
        assert_eq!(st.switches(), 0);
        assert!(st.estimate().is_none());
        // f32 too
        let s: FrequencyThreshold<f32> = config()
            .build(&Stream::new(Vector3::x(), 100.0).unwrap())
            .unwrap();
        let mut st = s.init();
        for _ in 0..5000 {
            s.step(
                &mut st,
                CentripetalInput {
                    f_p: Vector3::new(0.0, 0.0, 9.8),
                    omega_gyro: bias.cast::<f32>(),
                },
            );
        }
        assert!(st.estimate().is_none());
        assert_eq!(st.mode(), CentripetalMode::MechanicalLowPass);
    }

    #[test]
    fn steady_turn_stays_mechanical() {
        // a 29 °/s turn is not a vibration: no period, no estimate, no low-pass
        let s = strategy(100.0);
        let mut st = s.init();
        let w = Vector3::new(0.0, 0.0, 0.5);
        for _ in 0..30_000 {
            s.step(&mut st, input(centripetal(&w, &Vector3::x()), w));
        }
        assert_eq!(st.mode(), CentripetalMode::MechanicalLowPass);
        assert_eq!(st.switches(), 0);
        assert!(st.estimate().is_none());
    }

    #[test]
    fn the_threshold_is_where_the_decision_changes() {
        // a clean estimate of the eq. 5 vibration with the paper's error (+δ on every axis):
        // the strategy's Ω* is the exact-norm root of the true hypothesis
        let s = strategy(50.0);
        let v = AngularVibration::from_degrees_hz(5.0, 5.0, 0.4);
        let dw = Vector3::repeat(0.2f64.to_radians());
        let mut st = s.init();
        for k in 0..(50.0 * 2.5 * 8.0) as usize {
            let w = v.rate(k as f64 / 50.0);
            s.step(&mut st, input(centripetal(&w, &Vector3::x()), w + dw));
        }
        let got = s.threshold(&st).unwrap();
        let want = crate::rectification::ThresholdProblem::new(
            v.pitch_amplitude,
            v.roll_amplitude,
            Vector3::x(),
            dw,
        )
        .unwrap()
        .numeric()
        .unwrap();
        assert_relative_eq!(got, want, max_relative = 2e-3);
        // and the decision at the estimate agrees with the side of Ω*
        let e = st.estimate().unwrap();
        assert!(e.angular_frequency > got);
        assert!(prefer_mechanical(
            &s.params,
            e,
            &Vector3::x(),
            CentripetalMode::LowPass
        ));
    }
}
