//! The paper's improved centripetal method (section 3): low-pass below the angular-frequency
//! threshold Ω\*, mechanical + low-pass above it, with Ω\* derived from the error model
//! ([`super::threshold`]) for the vibration estimated online from the gyro.
//!
//! # The online estimator
//!
//! Per sample `k` (interval Δt), with `α = 1 − e^(−Δt/τ)` for the averaging time constant τ,
//! bias-corrected exponential moving averages (each divided by its weight
//! `1 − (1 − α)^k`, so that the first samples are averaged rather than pulled to zero), and a
//! leaky integral `φ` of the de-meaned rate with time constant τ/4 (`λ = e^(−4Δt/τ)`):
//!
//! ```text
//! m̂   = EMA(ω_g)                                   mean rate (includes the gyro bias)
//! v̂_i = EMA((ω_g,i − m̂_i)²) − σ_n²                 rate variance per axis
//! φ[k] = λ φ[k−1] + Δt (ω_g[k] − m̂[k])              ≈ the vibration angle
//! p̂_i = EMA(φ_i²) − EMA(φ_i)² − σ_n² Δt² / (1 − λ²) angle variance per axis
//! G   = Δt² Σ v̂_i / Σ p̂_i,    Ω̂ = (2/Δt) asin(√((G − (1 − λ)²) / (4λ)))
//! θ̂_m = √(2 v̂_x) / Ω̂,    γ̂_m = √(2 v̂_y) / Ω̂
//! ```
//!
//! `Ω̂` is rms(ω − m)/rms(φ) with the leaky integrator's gain
//! `|1 − λ e^(−jΩΔt)|² / Δt² = ((1 − λ)² + 4λ sin²(ΩΔt/2)) / Δt²` undone, which is exact for
//! a sinusoid at any frequency below Nyquist. The gyro bias is removed by m̂. The second-moment
//! averages (v̂, p̂) restart once, after one time constant, to forget the start-up transient of
//! m̂ and φ; from two time constants on Ω̂ is within about 1 % (ripple ≈ `(θ_m² − γ_m²) /
//! ((θ_m² + γ_m²) Ω τ)`). Integration
//! rather than differencing is deliberate: differencing the gyro multiplies its white noise
//! variance by `2/Δt²` (eq. 9–11) and at low vibration frequencies (Ω Δt ~ 1e-3) swamps the
//! signal completely for a MEMS gyro, while integration attenuates it. σ_n is an optional
//! white-noise std of the gyro per sample, subtracted from both variances. The amplitudes fit
//! the vibration of eq. 5 (pitch about x, roll about y): for eq. 7 the rate variances are
//! `θ_m² Ω²/2` and `γ_m² Ω²/2`.
//!
//! # The switch
//!
//! The threshold is the closed form of [`super::threshold`] for the estimated amplitudes,
//! worst case over the signs of the configured per-axis gyro error bound
//! ([`super::worst_sign_threshold`]). The strategy starts in low-pass; after a warm-up of two
//! time constants it moves to mechanical + low-pass when `Ω̂ > (1 + h) Ω*` and back when
//! `Ω̂ < (1 − h) Ω*` (hysteresis band `h`), and never changes mode twice within the hold
//! time. The comparison is made as `q(Ω̂ / (1 ± h)) ≷ 0` with `q(Ω) = aΩ² − bΩ − c`, so no
//! division by `a` and no special case when Ω\* does not exist.
//!
//! The averages are updated every sample; the derived estimate (Ω̂, θ̂_m, γ̂_m, with its
//! square roots and arcsine) and the decision are refreshed every
//! `K = clamp(⌈τ f_s⌉ / 64, 1, 64)` samples, at least 64 times per time constant, which the
//! hold time and the averaging make invisible and which halves the per-sample cost.
//!
//! **One filter path.** The mode selects what enters the one low-pass filter: `f_P` in
//! low-pass mode, `f_P − W(ω_g) r` in mechanical + low-pass mode. The filter is linear and
//! time-invariant, so after a switch its output is exactly the output of the fixed strategy of
//! the new mode plus the free response of its state to the input before the switch, which
//! decays with the filter's impulse response: the output glides from one residual to the
//! other within one filter settling time (about `1/f_c`), without a jump and without an
//! explicit settle, and from then on equals the fixed strategy's output. Switches are at least
//! a hold time (default τ) apart, so the glide is over long before the next decision. Running
//! one path instead of two (both `LPF(f_P)` and `LPF(f_P − W(ω_g) r)`, with the mode picking
//! one) halves the filtering cost, the bulk of a step.
//!
//! **Rate guard.** A steady turn is not a vibration: Ω̂ ≈ 0 there, yet low-pass filtering
//! keeps the whole `W(m) r`. The paper's criterion does not cover it. The strategy therefore
//! also prefers mechanical + low-pass while `|m̂| > g |Δω_bound|` (default `g = 3`): then the
//! true mean rate exceeds `2|Δω|`, where `|W(m) r| ≈ |m|²|r|` exceeds the mechanical residual
//! `≈ 2|m||Δω||r|`. For the vibration of eq. 5 below its threshold the mean rate is
//! `≈ 1.1 θ_m |Δω|`, far below the guard, so the guard never contradicts Ω\*. Disable it with
//! `rate_guard: None`.

use super::threshold::{
    ResidualCoefficients, VibrationShape, mechanical_constant, sign_vertices, worst_sign_threshold,
};
use super::{
    BuildCentripetal, CentripetalInput, CentripetalMode, CentripetalStrategy, check_non_negative,
    check_non_negative_vec, check_positive, to_f64,
};
use crate::error::{ParameterError, Requirement};
use crate::filter::{ButterworthLowPass, LowPassSpec, LowPassState};
use crate::kinematics::centripetal;
use crate::process::Process;
use crate::stream::Stream;
use nalgebra::{RealField, Vector3};

/// The leaky integrator runs 4× faster than the averages (`T_L = τ/4`), so its start-up
/// transient has died out (e⁻⁴) by the time the moment averages restart.
const LEAK: f64 = 4.0;

/// The configuration of [`FrequencyThreshold`], checked when it is built against the
/// compensator's [`Stream`] (which gives the lever arm and the sample rate).
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct FrequencyThresholdConfig<T: RealField + Copy> {
    /// The low-pass filter of both modes.
    pub low_pass: LowPassSpec,
    /// Per-axis bound on the gyro error `|Δω_i|`, rad/s (≥ 0): the bias the mechanical
    /// compensation has to live with. A vector because gyro axes differ; use
    /// `Vector3::repeat(δ)` for the paper's 0.2 °/s on every axis. Its signs are unknown, so
    /// the threshold is the worst over them.
    pub gyro_error_bound: Vector3<T>,
    /// Averaging time constant τ of the online estimator, s (at least 4 sample intervals).
    /// Several vibration periods at the lowest frequency of interest; the warm-up is 2τ.
    pub time_constant: T,
    /// Relative hysteresis band `h` around Ω\*, in [0, 0.5). The default 0.04 keeps a wrong
    /// mode within the band within `(1 + h)² ≈ 8 %` of the better residual.
    pub hysteresis: T,
    /// Minimum time between two mode changes, s (≥ 0). Default: one time constant (a new
    /// decision then rests mostly on new data).
    pub hold_time: T,
    /// White-noise standard deviation of the gyro per sample, rad/s (≥ 0), removed from the
    /// variance estimates. Default 0.
    pub gyro_noise_std: T,
    /// Rate guard factor `g` (≥ 0): prefer mechanical + low-pass while
    /// `|m̂| > g |gyro_error_bound|` (module docs). Default `Some(3)`; `None` disables it.
    pub rate_guard: Option<T>,
}

impl<T: RealField + Copy> FrequencyThresholdConfig<T> {
    /// The configuration with the defaults for everything but the filter, the gyro error
    /// bound (rad/s per axis) and the time constant (s).
    pub fn new(low_pass: LowPassSpec, gyro_error_bound: Vector3<T>, time_constant: T) -> Self {
        Self {
            low_pass,
            gyro_error_bound,
            time_constant,
            hysteresis: nalgebra::convert(0.04),
            hold_time: time_constant,
            gyro_noise_std: T::zero(),
            rate_guard: Some(nalgebra::convert(3.0)),
        }
    }

    /// [`Self::new`] with the same gyro error bound on every axis given in °/s (the paper's
    /// 0.2 °/s).
    pub fn from_degrees(
        low_pass: LowPassSpec,
        gyro_error_bound_deg_s: T,
        time_constant: T,
    ) -> Self {
        let rad: T = nalgebra::convert(core::f64::consts::PI / 180.0);
        Self::new(
            low_pass,
            Vector3::repeat(gyro_error_bound_deg_s * rad),
            time_constant,
        )
    }
}

/// The paper's improved centripetal method (section 3): see the [module docs](self).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrequencyThreshold<T: RealField + Copy> {
    config: FrequencyThresholdConfig<T>,
    lever_arm: Vector3<T>,
    filter: ButterworthLowPass<Vector3<T>>,
    /// `|B(ẑ, Δω_v) r|` per sign vertex v: the small-angle mean is `μ = (θγ/2) ẑ`, so
    /// `b_v = (θγ/2) β_v` needs no per-sample norm.
    betas: [T; 4],
    /// `c_v = |W(Δω_v) r|` per sign vertex.
    constants: [T; 4],
    alpha: T,
    dt: T,
    lambda: T,
    one_minus_lambda_sq: T,
    inv_up: T,
    inv_down: T,
    noise_var: T,
    phi_noise_var: T,
    guard_up: Option<T>,
    guard_down: Option<T>,
    hold_samples: u64,
    warmup_samples: u64,
    restart_samples: u64,
    refresh_every: u64,
}

/// The vibration the estimator currently sees (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VibrationEstimate<T: RealField + Copy> {
    /// Ω̂, rad/s (0 while the rate variance is below the rounding floor `(256 ε |m̂|)²`).
    pub angular_frequency: T,
    /// θ̂_m, rad.
    pub pitch_amplitude: T,
    /// γ̂_m, rad.
    pub roll_amplitude: T,
    /// m̂, the mean gyro rate (vibration mean plus gyro bias), rad/s.
    pub mean_rate: Vector3<T>,
}

/// The caller-owned state of [`FrequencyThreshold`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrequencyThresholdState<T: RealField + Copy> {
    filter: LowPassState<Vector3<T>>,
    mean_acc: Vector3<T>,
    var_acc: Vector3<T>,
    phi: Vector3<T>,
    phi_acc: Vector3<T>,
    phi_sq_acc: Vector3<T>,
    weight: T,
    moment_weight: T,
    samples: u64,
    since_switch: u64,
    until_refresh: u64,
    mode: CentripetalMode,
    switches: u64,
    estimate: VibrationEstimate<T>,
}

impl<T: RealField + Copy> FrequencyThresholdState<T> {
    /// The mode in force (`LowPass` or `MechanicalLowPass`).
    pub fn mode(&self) -> CentripetalMode {
        self.mode
    }
    /// How many times the mode changed.
    pub fn switches(&self) -> u64 {
        self.switches
    }
    /// The current vibration estimate (refreshed every few samples, module docs).
    pub fn estimate(&self) -> &VibrationEstimate<T> {
        &self.estimate
    }
    /// Samples processed (dropped ones not counted).
    pub fn samples(&self) -> u64 {
        self.samples
    }
}

impl<T: RealField + Copy> BuildCentripetal<T> for FrequencyThresholdConfig<T> {
    type Strategy = FrequencyThreshold<T>;
    fn build(&self, stream: &Stream<T>) -> Result<FrequencyThreshold<T>, ParameterError> {
        FrequencyThreshold::new(
            *self,
            *stream.lever_arm(),
            self.low_pass.design(stream.sample_rate())?,
        )
    }
}

impl<T: RealField + Copy> FrequencyThreshold<T> {
    /// Validate `config` and build the strategy for `lever_arm` around `filter`, which also
    /// fixes the sample interval.
    ///
    /// # Errors
    /// A [`ParameterError`] naming `gyro_error_bound` (non-finite or negative),
    /// `time_constant` (not positive, or shorter than 4 sample intervals of `filter`),
    /// `hysteresis` (outside [0, 0.5)), `hold_time`, `gyro_noise_std` or `rate_guard`
    /// (non-finite or negative).
    fn new(
        config: FrequencyThresholdConfig<T>,
        lever_arm: Vector3<T>,
        filter: ButterworthLowPass<Vector3<T>>,
    ) -> Result<Self, ParameterError> {
        check_non_negative_vec(&config.gyro_error_bound, "gyro_error_bound")?;
        check_positive(config.time_constant, "time_constant")?;
        let min_tau = 4.0 * filter.sample_interval();
        Requirement::InRange {
            min: min_tau,
            max: f64::INFINITY,
        }
        .check("time_constant", to_f64(config.time_constant))?;
        let h = to_f64(config.hysteresis);
        Requirement::InRange { min: 0.0, max: 0.5 }.check("hysteresis", h)?;
        let h = config.hysteresis;
        check_non_negative(config.hold_time, "hold_time")?;
        check_non_negative(config.gyro_noise_std, "gyro_noise_std")?;
        if let Some(g) = config.rate_guard {
            check_non_negative(g, "rate_guard")?;
        }

        let dt_f = filter.sample_interval();
        let dt: T = nalgebra::convert(dt_f);
        let tau = to_f64(config.time_constant);
        let alpha_f = -crate::math::exp_m1(-dt_f / tau); // α = 1 − e^(−Δt/τ), accurately
        let alpha: T = nalgebra::convert(alpha_f);
        let leak_f = -crate::math::exp_m1(-dt_f * LEAK / tau); // 1 − λ for the integrator
        let lambda_f = 1.0 - leak_f;
        let noise_f = to_f64(config.gyro_noise_std);
        let one = T::one();
        let vertices = sign_vertices(&config.gyro_error_bound);
        let constants = vertices.map(|v| mechanical_constant(&lever_arm, &v));
        let unit_mean = VibrationShape {
            second_moment: nalgebra::Matrix3::zeros(),
            mean: Vector3::z(),
        };
        let betas = vertices.map(|v| unit_mean.mechanical_linear(&lever_arm, &v));
        let bound_norm = config.gyro_error_bound.norm();
        let samples_for = |t: f64| crate::math::ceil(t * filter.sample_rate()).max(0.0) as u64;
        Ok(Self {
            betas,
            constants,
            alpha,
            dt,
            lambda: nalgebra::convert(lambda_f),
            one_minus_lambda_sq: nalgebra::convert(leak_f * leak_f),
            inv_up: one / (one + h),
            inv_down: one / (one - h),
            noise_var: config.gyro_noise_std * config.gyro_noise_std,
            // variance of leaky-integrated white noise: σ² Δt² / (1 − λ²)
            phi_noise_var: nalgebra::convert(
                noise_f * noise_f * dt_f * dt_f / (leak_f * (1.0 + lambda_f)),
            ),
            // compared with |m̂|², so squared
            guard_up: config.rate_guard.map(|g| {
                let x = g * bound_norm * (one + h);
                x * x
            }),
            guard_down: config.rate_guard.map(|g| {
                let x = g * bound_norm * (one - h);
                x * x
            }),
            hold_samples: samples_for(to_f64(config.hold_time)),
            warmup_samples: samples_for(tau).saturating_mul(2),
            restart_samples: samples_for(tau),
            refresh_every: (samples_for(tau) / 64).clamp(1, 64),
            config,
            lever_arm,
            filter,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &FrequencyThresholdConfig<T> {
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

    /// The threshold Ω\* (rad/s) for the vibration currently estimated in `state`, worst
    /// over the gyro error signs; `None` while the estimate shows no low-pass residual.
    pub fn threshold(&self, state: &FrequencyThresholdState<T>) -> Option<T> {
        let e = &state.estimate;
        worst_sign_threshold(
            &VibrationShape::small_angle(e.pitch_amplitude, e.roll_amplitude),
            &self.lever_arm,
            &self.config.gyro_error_bound,
        )
    }

    /// Update the estimator's averages with one finite gyro sample (module docs).
    #[inline]
    fn accumulate(&self, s: &mut FrequencyThresholdState<T>, w: &Vector3<T>) {
        let zero = T::zero();
        let one = T::one();
        let a = self.alpha;
        let keep = one - a;
        s.weight = keep * s.weight + a;
        s.mean_acc = s.mean_acc * keep + w * a;
        // one division, not three
        let e = w - s.mean_acc * (one / s.weight);
        s.phi = s.phi * self.lambda + e * self.dt;
        if s.samples == self.restart_samples {
            // forget the start-up: m̂ and φ were still settling
            s.moment_weight = zero;
            s.var_acc = Vector3::zeros();
            s.phi_acc = Vector3::zeros();
            s.phi_sq_acc = Vector3::zeros();
        }
        s.moment_weight = keep * s.moment_weight + a;
        s.var_acc = s.var_acc * keep + e.component_mul(&e) * a;
        s.phi_acc = s.phi_acc * keep + s.phi * a;
        s.phi_sq_acc = s.phi_sq_acc * keep + s.phi.component_mul(&s.phi) * a;
    }

    /// Derive Ω̂, θ̂_m, γ̂_m and m̂ from the averages (module docs).
    fn refresh_estimate(&self, s: &mut FrequencyThresholdState<T>) {
        let zero = T::zero();
        let one = T::one();
        let two = one + one;
        let four = two + two;
        let mean = s.mean_acc / s.weight;
        let inv_w = one / s.moment_weight;
        let var = (s.var_acc * inv_w).map(|v| (v - self.noise_var).max(zero));
        let pm = s.phi_acc * inv_w;
        let pvar = (s.phi_sq_acc * inv_w - pm.component_mul(&pm))
            .map(|v| (v - self.phi_noise_var).max(zero));
        let (sv, sp) = (var.x + var.y + var.z, pvar.x + pvar.y + pvar.z);
        let (mut omega, mut pitch, mut roll) = (zero, zero, zero);
        // below the rounding floor of `ω − m̂` there is no vibration to measure
        let floor = T::default_epsilon() * nalgebra::convert(256.0);
        let floor = floor * floor * mean.norm_squared();
        if sv > floor && sp > zero {
            // G = |1 − λ e^{−jθ}|² = (1 − λ)² + 4λ sin²(θ/2), θ = ΩΔt
            let g = self.dt * self.dt * sv / sp;
            let s2 = ((g - self.one_minus_lambda_sq) / (four * self.lambda)).max(zero);
            omega = two * s2.sqrt().min(one).asin() / self.dt;
            if omega > zero {
                let inv = one / omega;
                pitch = (two * var.x).sqrt() * inv;
                roll = (two * var.y).sqrt() * inv;
            }
        }
        s.estimate = VibrationEstimate {
            angular_frequency: omega,
            pitch_amplitude: pitch,
            roll_amplitude: roll,
            mean_rate: mean,
        };
    }

    /// The residual coefficients `(a, b_v, c_v)` of the small-angle shape with amplitudes
    /// θ_m, γ_m (rad) for each sign vertex `v` of the gyro error bound; equal to
    /// `VibrationShape::small_angle(θ_m, γ_m).coefficients(r, Δω_v)` but without per-vertex
    /// norms.
    #[inline]
    fn vertex_coefficients(&self, pitch: T, roll: T) -> [ResidualCoefficients<T>; 4] {
        let two = T::one() + T::one();
        let three: T = nalgebra::convert(3.0);
        let eight: T = nalgebra::convert(8.0);
        let (t2, g2) = (pitch * pitch, roll * roll);
        let (s1, s2, s3) = (t2 / two, g2 / two, three * t2 * g2 / eight);
        let r = &self.lever_arm;
        // (S − tr S I) r for diagonal S
        let a = Vector3::new((s2 + s3) * r.x, (s1 + s3) * r.y, (s1 + s2) * r.z).norm();
        let kappa = pitch * roll / two;
        let mut out = [ResidualCoefficients {
            low_pass: a,
            mechanical_linear: T::zero(),
            mechanical_constant: T::zero(),
        }; 4];
        for (o, (beta, c)) in out.iter_mut().zip(self.betas.iter().zip(&self.constants)) {
            o.mechanical_linear = kappa * *beta;
            o.mechanical_constant = *c;
        }
        out
    }

    /// Whether mechanical + low-pass is preferred, with hysteresis around the current mode.
    #[inline]
    fn prefer_mechanical(&self, s: &FrequencyThresholdState<T>) -> bool {
        let e = &s.estimate;
        let coeffs = self.vertex_coefficients(e.pitch_amplitude, e.roll_amplitude);
        let rate2 = e.mean_rate.norm_squared();
        match s.mode {
            CentripetalMode::LowPass => {
                // up: Ω̂ / (1 + h) above every vertex's threshold, or the rate guard trips
                let w = e.angular_frequency * self.inv_up;
                coeffs.iter().all(|c| c.quadratic(w) > T::zero())
                    || self.guard_up.is_some_and(|g| rate2 > g)
            }
            _ => {
                // stay up unless Ω̂ / (1 − h) is below some vertex's threshold and the guard
                // is clear
                let w = e.angular_frequency * self.inv_down;
                let below = coeffs.iter().any(|c| c.quadratic(w) < T::zero());
                !below || self.guard_down.is_some_and(|g| rate2 >= g)
            }
        }
    }
}

impl<T: RealField + Copy> Process for FrequencyThreshold<T> {
    type Input<'a> = CentripetalInput<T>;
    type Output = Vector3<T>;
    type State = FrequencyThresholdState<T>;

    fn init(&self) -> Self::State {
        let z = Vector3::zeros();
        FrequencyThresholdState {
            filter: self.filter.init(),
            mean_acc: z,
            var_acc: z,
            phi: z,
            phi_acc: z,
            phi_sq_acc: z,
            weight: T::zero(),
            moment_weight: T::zero(),
            samples: 0,
            since_switch: 0,
            until_refresh: 1,
            mode: CentripetalMode::LowPass,
            switches: 0,
            estimate: VibrationEstimate {
                angular_frequency: T::zero(),
                pitch_amplitude: T::zero(),
                roll_amplitude: T::zero(),
                mean_rate: z,
            },
        }
    }

    fn step(&self, state: &mut Self::State, input: CentripetalInput<T>) -> Vector3<T> {
        let omega_gyro = &input.omega_gyro;
        self.accumulate(state, omega_gyro);
        state.samples = state.samples.saturating_add(1);
        state.since_switch = state.since_switch.saturating_add(1);
        state.until_refresh = state.until_refresh.saturating_sub(1);
        if state.until_refresh == 0 {
            state.until_refresh = self.refresh_every;
            self.refresh_estimate(state);
        }
        if state.until_refresh == self.refresh_every
            && state.samples >= self.warmup_samples
            && state.since_switch >= self.hold_samples
        {
            let mech = self.prefer_mechanical(state);
            let want = if mech {
                CentripetalMode::MechanicalLowPass
            } else {
                CentripetalMode::LowPass
            };
            if want != state.mode {
                state.mode = want;
                state.switches = state.switches.saturating_add(1);
                state.since_switch = 0;
            }
        }
        let x = match state.mode {
            CentripetalMode::LowPass => input.f_p,
            _ => input.f_p - centripetal(omega_gyro, &self.lever_arm),
        };
        self.filter.step(&mut state.filter, x)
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
    use crate::motion::{AngularMotion, AngularVibration};
    use approx::assert_relative_eq;

    fn spec() -> LowPassSpec {
        LowPassSpec::new(2, 0.05).unwrap()
    }

    fn input(f_p: Vector3<f64>, omega_gyro: Vector3<f64>) -> CentripetalInput<f64> {
        CentripetalInput { f_p, omega_gyro }
    }

    fn strategy(fs: f64, tau: f64) -> FrequencyThreshold<f64> {
        let cfg = FrequencyThresholdConfig::from_degrees(spec(), 0.2, tau);
        cfg.build(&Stream::new(Vector3::x(), fs).unwrap()).unwrap()
    }

    #[test]
    fn estimator_recovers_frequency_and_amplitudes() {
        let s = strategy(100.0, 5.0);
        let v = AngularVibration::from_degrees_hz(4.0, 2.0, 1.7);
        let mut st = s.init();
        for k in 0..3000 {
            let w = v.rate(k as f64 * 0.01);
            s.step(&mut st, input(w, w));
        }
        let e = st.estimate();
        assert_relative_eq!(
            e.angular_frequency,
            v.angular_frequency,
            max_relative = 0.01
        );
        assert_relative_eq!(e.pitch_amplitude, v.pitch_amplitude, max_relative = 0.02);
        assert_relative_eq!(e.roll_amplitude, v.roll_amplitude, max_relative = 0.02);
    }

    #[test]
    fn steady_turn_trips_the_rate_guard() {
        let s = strategy(100.0, 1.0);
        let mut st = s.init();
        let w = Vector3::new(0.0, 0.0, 0.5); // 29 °/s turn, no vibration
        for _ in 0..300 {
            s.step(&mut st, input(Vector3::zeros(), w));
        }
        assert_eq!(st.mode(), CentripetalMode::MechanicalLowPass);
        // without the guard the paper's criterion alone keeps low-pass (Ω̂ = 0)
        let cfg = FrequencyThresholdConfig {
            rate_guard: None,
            ..*s.config()
        };
        let s = cfg
            .build(&Stream::new(Vector3::x(), 100.0).unwrap())
            .unwrap();
        let mut st = s.init();
        for _ in 0..300 {
            s.step(&mut st, input(Vector3::zeros(), w));
        }
        assert_eq!(st.mode(), CentripetalMode::LowPass);
    }

    #[test]
    fn run_time_coefficients_equal_the_design_time_ones() {
        let r = Vector3::new(0.3, -0.7, 0.5);
        let cfg = FrequencyThresholdConfig::new(spec(), Vector3::new(0.003, 0.001, 0.002), 1.0);
        let s = cfg.build(&Stream::new(r, 100.0).unwrap()).unwrap();
        for &(t, g) in &[(0.1, 0.05), (0.0, 0.2), (0.17, 0.17), (0.01, 0.0)] {
            let fast = s.vertex_coefficients(t, g);
            let shape = VibrationShape::small_angle(t, g);
            for (k, v) in sign_vertices(&cfg.gyro_error_bound).iter().enumerate() {
                let slow = shape.coefficients(&r, v);
                assert_relative_eq!(fast[k].low_pass, slow.low_pass, max_relative = 1e-14);
                assert_relative_eq!(
                    fast[k].mechanical_linear,
                    slow.mechanical_linear,
                    max_relative = 1e-14
                );
                assert_eq!(fast[k].mechanical_constant, slow.mechanical_constant);
            }
        }
    }

    #[test]
    fn no_motion_stays_low_pass() {
        let s = strategy(100.0, 0.5);
        let mut st = s.init();
        let bias = Vector3::repeat(0.2f64.to_radians());
        for _ in 0..500 {
            s.step(&mut st, input(Vector3::new(0.0, 0.0, 9.8), bias));
        }
        assert_eq!(st.mode(), CentripetalMode::LowPass);
        assert_eq!(st.switches(), 0);
        assert_eq!(st.estimate().angular_frequency, 0.0);
        // f32 too
        let cfg = FrequencyThresholdConfig::from_degrees(spec(), 0.2f32, 0.5);
        let s = cfg
            .build(&Stream::new(Vector3::x(), 100.0).unwrap())
            .unwrap();
        let mut st = s.init();
        for _ in 0..500 {
            s.step(
                &mut st,
                CentripetalInput {
                    f_p: Vector3::new(0.0, 0.0, 9.8),
                    omega_gyro: bias.cast::<f32>(),
                },
            );
        }
        assert_eq!(st.estimate().angular_frequency, 0.0);
        assert_eq!(st.mode(), CentripetalMode::LowPass);
    }
}
