//! The streaming lever-arm compensator: a [`TangentialSource`] and a [`CentripetalStrategy`]
//! tied together to turn the readings of a triad at lever arm `r` into the specific force at
//! the reference point, sample by sample (paper eq. 1–3 and section 3; DESIGN.md §3–4).
//!
//! # What one step does
//!
//! The triad at `r` reads `f_P = f + ω × (ω × r) + ω̇ × r` (eq. 1). For one
//! [`CompensatorSample`] (gyro ω_g, the triad's `f_P`, and the accelerometer-array readings
//! when the source needs them), [`LeverArmCompensator::step`]
//!
//! 1. checks that every component of ω_g, `f_P` and the array is finite (see below);
//! 2. asks the tangential source for ω̇ ([`TangentialSource::step`]): the array estimator,
//!    the differenced gyro (eq. 9), or nothing ([`LowPassOnly`](crate::tangential::LowPassOnly));
//! 3. subtracts the tangential term, `f_P − ω̇ × r` (nothing for low-pass only: the
//!    strategy's low-pass filter is what removes an oscillating ω̇ × r there);
//! 4. hands the result to the centripetal strategy with ω_g
//!    ([`CentripetalStrategy::step`]), which removes `ω × (ω × r)` its own way;
//!
//! The [`CompensatorOutput`] carries the specific force at the reference point, the ω̇ that
//! was subtracted (`None` for low-pass only: nothing was), the centripetal mode in force and
//! whether the sample was skipped; [`CompensatorOutput::level`] levels on the force (eq. 3,
//! [`crate::kinematics::level`]). Levelling is computed on demand rather than in every step:
//! its two `atan2` cost about as much as the rest of a step (see `benches/compensate.rs`),
//! and a caller that fuses the force into an attitude filter does not need it.
//!
//! # Non-finite samples and recovery
//!
//! A sample with a NaN or infinite component anywhere (ω_g, `f_P` or any array reading) is
//! dropped as a whole, before anything is computed from it: no filter, estimator or
//! differentiator state ever sees it. The centripetal strategy counts it
//! ([`CentripetalStrategy::skip`]), the tangential source bridges it
//! ([`TangentialSource::skip`]), and `step` returns the previous output again with
//! [`CompensatorOutput::skipped`] set (before the first good sample: the settled force, or
//! zero, with ω̇ `None`).
//!
//! Recovery is immediate: the next finite sample is processed as if the dropped one had never
//! arrived. The array source and the mechanical strategy are exact again at once; the filters
//! continue from their last state (a dropped sample only shifts their time base by one
//! interval); the differentiator differences the next good rate over the whole gap,
//! `(ω_k − ω_j) / ((k − j) ΔT)`, so the first ω̇ after a gap is the mean over it, not a
//! spike.
//!
//! Finite inputs so large that the arithmetic overflows (a rate near `√f64::MAX`, far outside
//! any sensor's range) cannot be compensated either: when the result is not finite, the
//! output is the previous one, flagged as skipped, and the filters never see the overflow
//! (they skip non-finite inputs themselves); an online estimator fed such a rate (the
//! frequency-threshold strategy's) is however not restored.
//!
//! # Design
//!
//! Configuration apart from state (STYLE.md): [`LeverArmCompensator::new`] checks everything
//! once (the lever arm, the sample interval, that the strategy compensates the same lever arm
//! and that its filter and the differentiator were designed for the same sample rate) and
//! the caller owns the [`CompensatorState`] made by [`LeverArmCompensator::init`]. `step`
//! allocates nothing and cannot fail; its one precondition, an array slice of the length the
//! source needs, is a panic (like an out-of-bounds index) with [`LeverArmCompensator::try_step`]
//! as the checked alternative and [`LeverArmCompensator::step_batch`] checking a whole batch
//! once.
//!
//! ```
//! use leverarm::array::config1;
//! use leverarm::centripetal::Mechanical;
//! use leverarm::compensate::{CompensatorSample, LeverArmCompensator};
//! use leverarm::kinematics::transfer_to_point;
//! use leverarm::model::readings;
//! use leverarm::solve::{AccelNoise, Estimator};
//! use leverarm::tangential::ArraySolved;
//! use nalgebra::Vector3;
//!
//! let layout = config1(0.05)?;
//! let r = Vector3::new(1.0, 0.0, 0.0); // the triad, 1 m from the reference point
//! let comp = LeverArmCompensator::new(
//!     r,
//!     0.01, // 100 Hz
//!     Mechanical::new(r)?,
//!     ArraySolved::new(Estimator::gyro_free(&layout, &AccelNoise::default())?),
//! )?;
//! let mut state = comp.init();
//!
//! // perfect sensors: the truth at the reference point, what the triad and the array read
//! let (f, w, wd) = (Vector3::new(0.0, 0.0, 9.8), Vector3::new(0.5, -1.0, 2.0), Vector3::new(3.0, 0.0, -1.0));
//! let triad = transfer_to_point(&f, &w, &wd, &r);
//! let array = readings(&layout, &f, &w, &wd);
//! let out = comp.step(&mut state, &CompensatorSample::new(w, triad, &array));
//! assert!((out.force - f).norm() < 1e-9);
//! assert!((out.angular_acceleration.unwrap() - wd).norm() < 1e-9);
//! let level = out.level(); // eq. 3 on the compensated force: level, whatever the motion
//! assert!(level.roll.abs() < 1e-10 && level.pitch.abs() < 1e-10);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use crate::centripetal::{CentripetalMode, CentripetalStrategy};
use crate::filter::vector_is_finite;
use crate::kinematics::{Level, centripetal, level};
use crate::tangential::{TangentialKind, TangentialSource};
use nalgebra::{RealField, Vector3};

/// An invalid compensator configuration, or a sample or batch of the wrong shape. Every
/// configuration variant names the field at fault.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CompensateError {
    /// A value (or a vector component) is NaN or infinite.
    #[error("{field} must be finite")]
    NonFinite {
        /// The field at fault, e.g. `lever_arm`.
        field: &'static str,
    },
    /// A value that must be > 0 is zero or negative.
    #[error("{field} must be finite and positive, got {value}")]
    NotPositive {
        /// The field at fault, e.g. `sample_interval`.
        field: &'static str,
        /// The value given.
        value: f64,
    },
    /// The centripetal strategy compensates another lever arm than the compensator's.
    #[error(
        "{field} is {strategy:?} m but the compensator's lever_arm is {compensator:?} m: \
         build the strategy with the same lever arm"
    )]
    LeverArmMismatch {
        /// The field at fault (`centripetal.lever_arm`).
        field: &'static str,
        /// The compensator's lever arm, m.
        compensator: [f64; 3],
        /// The strategy's lever arm, m.
        strategy: [f64; 3],
    },
    /// A filter or differentiator was designed for another sample rate.
    #[error("{field}: designed for {designed} Hz but the compensator samples at {expected} Hz")]
    SampleRateMismatch {
        /// The part at fault (`centripetal.sample_rate`, `tangential.sample_interval`).
        field: &'static str,
        /// The compensator's sample rate `1 / sample_interval`, Hz.
        expected: f64,
        /// The rate the part was designed for, Hz.
        designed: f64,
    },
    /// A sample has the wrong number of accelerometer-array readings.
    #[error(
        "sample has {got} accelerometer-array readings but the {kind} tangential source needs \
         {expected}"
    )]
    ArrayLength {
        /// What the source is.
        kind: TangentialKind,
        /// Readings the source needs per sample (0 when it uses no array).
        expected: usize,
        /// Readings given.
        got: usize,
    },
    /// A batch slice has the wrong length.
    #[error("batch {field}: expected length {expected}, got {got}")]
    BatchShape {
        /// The slice at fault.
        field: &'static str,
        /// The length that would fit.
        expected: usize,
        /// The length given.
        got: usize,
    },
}

/// One input sample of the compensator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CompensatorSample<'a, T: RealField + Copy> {
    /// Gyro rate ω_g, rad/s.
    pub gyro: Vector3<T>,
    /// Specific force read by the triad at the lever arm, `f_P`, m/s².
    pub force: Vector3<T>,
    /// Accelerometer-array readings A_1 … A_N, m/s², in layout order; empty unless the
    /// tangential source needs them ([`LeverArmCompensator::array_len`]).
    pub array: &'a [T],
}

impl<'a, T: RealField + Copy> CompensatorSample<'a, T> {
    /// A sample with array readings (for the array source).
    pub fn new(gyro: Vector3<T>, force: Vector3<T>, array: &'a [T]) -> Self {
        Self { gyro, force, array }
    }

    /// A sample without array readings (for the low-pass-only and differentiating sources).
    pub fn without_array(gyro: Vector3<T>, force: Vector3<T>) -> Self {
        Self {
            gyro,
            force,
            array: &[],
        }
    }
}

/// One output sample of the compensator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CompensatorOutput<T: RealField + Copy> {
    /// Estimate of the specific force at the reference point, m/s².
    pub force: Vector3<T>,
    /// The ω̇ (rad/s²) whose tangential term `ω̇ × r` was subtracted; `None` for the
    /// low-pass-only source, which subtracts nothing (the strategy's filter removes the
    /// oscillating tangential term instead).
    pub angular_acceleration: Option<Vector3<T>>,
    /// The centripetal mode that produced `force`.
    pub mode: CentripetalMode,
    /// `true` when the sample had a non-finite component and was dropped: everything else is
    /// the previous output (module docs).
    pub skipped: bool,
}

impl<T: RealField + Copy> CompensatorOutput<T> {
    /// Roll and pitch from levelling on [`Self::force`] (eq. 3, [`crate::kinematics::level`]),
    /// rad. For a skipped sample this is the previous sample's levelling, as `force` is its
    /// force.
    #[inline]
    pub fn level(&self) -> Level<T> {
        level(&self.force)
    }
}

/// The caller-owned run-time state of a [`LeverArmCompensator`]: the strategy's and the
/// source's states, the last output and two counters. Name it with [`StateOf`].
#[derive(Debug, Clone, PartialEq)]
pub struct CompensatorState<T: RealField + Copy, CS, TS> {
    centripetal: CS,
    tangential: TS,
    force: Vector3<T>,
    angular_acceleration: Option<Vector3<T>>,
    samples: u64,
    skipped: u64,
}

/// The [`CompensatorState`] of a `LeverArmCompensator<T, C, S>`.
pub type StateOf<T, C, S> =
    CompensatorState<T, <C as CentripetalStrategy<T>>::State, <S as TangentialSource<T>>::State>;

impl<T: RealField + Copy, CS, TS> CompensatorState<T, CS, TS> {
    /// The centripetal strategy's state (e.g. a
    /// [`FrequencyThresholdState`](crate::centripetal::FrequencyThresholdState) with its
    /// vibration estimate and switch count).
    pub fn centripetal(&self) -> &CS {
        &self.centripetal
    }
    /// The tangential source's state.
    pub fn tangential(&self) -> &TS {
        &self.tangential
    }
    /// Samples processed (skipped ones not counted).
    pub fn samples(&self) -> u64 {
        self.samples
    }
    /// Samples skipped (non-finite).
    pub fn skipped(&self) -> u64 {
        self.skipped
    }
    /// The last output's specific force, m/s² (what a skipped sample returns).
    pub fn last_force(&self) -> Vector3<T> {
        self.force
    }
}

/// The streaming lever-arm compensator: see the [module docs](self).
///
/// `T` is the scalar (`f32` or `f64`), `C` the centripetal strategy, `S` the tangential
/// source; all three are fixed at construction, so a step is monomorphic and inlined.
#[derive(Debug, Clone, PartialEq)]
pub struct LeverArmCompensator<T: RealField + Copy, C, S> {
    lever_arm: Vector3<T>,
    sample_interval: f64,
    array_len: usize,
    centripetal: C,
    tangential: S,
}

/// The relative tolerance of the sample-rate checks (the rates are stored in `f64`).
const RATE_TOLERANCE: f64 = 1e-9;

fn to_f64<T: RealField + Copy>(x: T) -> f64 {
    x.to_subset().unwrap_or(f64::NAN)
}

impl<T, C, S> LeverArmCompensator<T, C, S>
where
    T: RealField + Copy,
    C: CentripetalStrategy<T>,
    S: TangentialSource<T>,
{
    /// A compensator for the triad at `lever_arm` (m, from the reference point), sampled
    /// every `sample_interval` (s), removing the centripetal term with `centripetal` and the
    /// tangential term with ω̇ from `tangential`.
    ///
    /// # Errors
    /// In this order:
    /// [`CompensateError::NonFinite`] (`lever_arm`) for a non-finite component;
    /// [`CompensateError::NotPositive`] (`sample_interval`) unless it is finite and positive;
    /// [`CompensateError::LeverArmMismatch`] (`centripetal.lever_arm`) when the strategy
    /// compensates another lever arm ([`CentripetalStrategy::configured_lever_arm`], equal
    /// up to 4 ulps of the larger norm);
    /// [`CompensateError::SampleRateMismatch`] (`centripetal.sample_rate`,
    /// `tangential.sample_interval`) when the strategy's filter or the differentiator was
    /// designed for another rate (relative 1e-9).
    pub fn new(
        lever_arm: Vector3<T>,
        sample_interval: f64,
        centripetal: C,
        tangential: S,
    ) -> Result<Self, CompensateError> {
        if !vector_is_finite(&lever_arm) {
            return Err(CompensateError::NonFinite { field: "lever_arm" });
        }
        if !(sample_interval.is_finite() && sample_interval > 0.0) {
            return Err(CompensateError::NotPositive {
                field: "sample_interval",
                value: sample_interval,
            });
        }
        if let Some(r) = centripetal.configured_lever_arm() {
            let scale = lever_arm.norm().max(r.norm());
            let four: T = nalgebra::convert(4.0);
            if !vector_is_finite(&r) || (r - lever_arm).norm() > four * T::default_epsilon() * scale
            {
                return Err(CompensateError::LeverArmMismatch {
                    field: "centripetal.lever_arm",
                    compensator: lever_arm.map(to_f64).into(),
                    strategy: r.map(to_f64).into(),
                });
            }
        }
        let rate = 1.0 / sample_interval;
        let off =
            |designed: f64| designed.is_nan() || (designed - rate).abs() > RATE_TOLERANCE * rate;
        if let Some(designed) = centripetal.sample_rate()
            && off(designed)
        {
            return Err(CompensateError::SampleRateMismatch {
                field: "centripetal.sample_rate",
                expected: rate,
                designed,
            });
        }
        if let Some(dt) = tangential.sample_interval()
            && off(1.0 / dt)
        {
            return Err(CompensateError::SampleRateMismatch {
                field: "tangential.sample_interval",
                expected: rate,
                designed: 1.0 / dt,
            });
        }
        Ok(Self {
            lever_arm,
            sample_interval,
            array_len: tangential.array_len(),
            centripetal,
            tangential,
        })
    }

    /// The lever arm `r`, m.
    pub fn lever_arm(&self) -> &Vector3<T> {
        &self.lever_arm
    }
    /// The sample interval ΔT, s.
    pub fn sample_interval(&self) -> f64 {
        self.sample_interval
    }
    /// The sample rate `1 / ΔT`, Hz.
    pub fn sample_rate(&self) -> f64 {
        1.0 / self.sample_interval
    }
    /// The centripetal strategy.
    pub fn centripetal(&self) -> &C {
        &self.centripetal
    }
    /// The tangential source.
    pub fn tangential(&self) -> &S {
        &self.tangential
    }
    /// How many accelerometer-array readings a sample must carry (0 unless the source is the
    /// array).
    pub fn array_len(&self) -> usize {
        self.array_len
    }

    /// A fresh state: the strategy's and source's fresh states, a zero last output.
    pub fn init(&self) -> StateOf<T, C, S> {
        CompensatorState {
            centripetal: self.centripetal.init(),
            tangential: self.tangential.init(),
            force: Vector3::zeros(),
            angular_acceleration: None,
            samples: 0,
            skipped: 0,
        }
    }

    /// Settle the strategy's filters at a constant reference-point specific force `force`
    /// (m/s², e.g. the first sample's `f_P − ω × (ω × r)`), so that the output starts
    /// without the filters' start-up transient ([`CentripetalStrategy::settle`]); the last
    /// output becomes `force`. A non-finite `force` resets the filters and the last output to
    /// zero instead.
    pub fn settle(&self, state: &mut StateOf<T, C, S>, force: &Vector3<T>) {
        self.centripetal.settle(&mut state.centripetal, force);
        state.force = if vector_is_finite(force) {
            *force
        } else {
            Vector3::zeros()
        };
    }

    /// Check that a sample with `array_len` array readings fits.
    ///
    /// # Errors
    /// [`CompensateError::ArrayLength`].
    pub fn check_sample(&self, array_len: usize) -> Result<(), CompensateError> {
        if array_len == self.array_len {
            Ok(())
        } else {
            Err(CompensateError::ArrayLength {
                kind: self.tangential.kind(),
                expected: self.array_len,
                got: array_len,
            })
        }
    }

    /// Compensate one sample (module docs). Infallible and allocation-free; a sample with a
    /// non-finite component is skipped and flagged.
    ///
    /// # Panics
    /// When `sample.array.len()` differs from [`Self::array_len`] (a programming error, like
    /// an index out of bounds; use [`Self::try_step`] or [`Self::step_batch`] where the
    /// length comes from outside).
    #[inline]
    pub fn step(
        &self,
        state: &mut StateOf<T, C, S>,
        sample: &CompensatorSample<'_, T>,
    ) -> CompensatorOutput<T> {
        self.step_impl(state, sample, false)
    }

    /// [`Self::step`] for the first sample of a stream: the strategy's filters are first
    /// settled ([`Self::settle`]) at this sample's mechanical estimate
    /// `f_P − ω̇ × r − ω_g × (ω_g × r)` (with the source's ω̇, none for low-pass only), so the
    /// output starts without the filters' start-up transient. A non-finite sample is skipped
    /// as by `step`, without settling.
    ///
    /// # Panics
    /// As [`Self::step`].
    pub fn settle_and_step(
        &self,
        state: &mut StateOf<T, C, S>,
        sample: &CompensatorSample<'_, T>,
    ) -> CompensatorOutput<T> {
        self.step_impl(state, sample, true)
    }

    #[inline(always)]
    fn step_impl(
        &self,
        state: &mut StateOf<T, C, S>,
        sample: &CompensatorSample<'_, T>,
        settle: bool,
    ) -> CompensatorOutput<T> {
        assert_eq!(
            sample.array.len(),
            self.array_len,
            "the sample must carry one array reading per sensor of the tangential source"
        );
        let finite = vector_is_finite(&sample.gyro)
            && vector_is_finite(&sample.force)
            && sample.array.iter().all(|a| a.is_finite());
        if !finite {
            return self.skip(state);
        }
        let wd = self
            .tangential
            .step(&mut state.tangential, &sample.gyro, sample.array);
        let f_p = match &wd {
            Some(a) => sample.force - a.cross(&self.lever_arm),
            None => sample.force,
        };
        if settle {
            self.settle(state, &(f_p - centripetal(&sample.gyro, &self.lever_arm)));
        }
        let c = self
            .centripetal
            .step(&mut state.centripetal, &f_p, &sample.gyro);
        if c.skipped || !vector_is_finite(&c.force) {
            // finite inputs overflowed on the way (module docs)
            state.skipped = state.skipped.saturating_add(1);
            return self.previous(state, c.mode);
        }
        state.force = c.force;
        state.angular_acceleration = wd;
        state.samples = state.samples.saturating_add(1);
        CompensatorOutput {
            force: c.force,
            angular_acceleration: wd,
            mode: c.mode,
            skipped: false,
        }
    }

    /// [`Self::step`] with the array length checked instead of asserted.
    ///
    /// # Errors
    /// [`CompensateError::ArrayLength`]; the state is then untouched.
    pub fn try_step(
        &self,
        state: &mut StateOf<T, C, S>,
        sample: &CompensatorSample<'_, T>,
    ) -> Result<CompensatorOutput<T>, CompensateError> {
        self.check_sample(sample.array.len())?;
        Ok(self.step(state, sample))
    }

    /// Compensate a batch: sample `k` is `gyro[k]`, `force[k]` and, for the array source,
    /// `array[k·N .. (k+1)·N]` (row-major, N = [`Self::array_len`]; empty otherwise); its
    /// output goes to `out[k]`. The shapes are checked once, then the loop cannot fail.
    ///
    /// # Errors
    /// [`CompensateError::BatchShape`] naming the slice that does not fit; the state is then
    /// untouched.
    pub fn step_batch(
        &self,
        state: &mut StateOf<T, C, S>,
        gyro: &[Vector3<T>],
        force: &[Vector3<T>],
        array: &[T],
        out: &mut [CompensatorOutput<T>],
    ) -> Result<(), CompensateError> {
        let samples = gyro.len();
        let shape = |field, expected, got| {
            if expected == got {
                Ok(())
            } else {
                Err(CompensateError::BatchShape {
                    field,
                    expected,
                    got,
                })
            }
        };
        shape("force (one per gyro sample)", samples, force.len())?;
        let expected = samples
            .checked_mul(self.array_len)
            .ok_or(CompensateError::BatchShape {
                field: "array (array_len per sample)",
                expected: usize::MAX,
                got: array.len(),
            })?;
        shape("array (array_len per sample)", expected, array.len())?;
        shape("out (one per gyro sample)", samples, out.len())?;
        let n = self.array_len;
        for (k, ((o, w), f)) in out.iter_mut().zip(gyro).zip(force).enumerate() {
            let a = &array[k * n..(k + 1) * n];
            *o = self.step(state, &CompensatorSample::new(*w, *f, a));
        }
        Ok(())
    }

    /// Drop a sample in every sub-state and return the previous output, flagged.
    fn skip(&self, state: &mut StateOf<T, C, S>) -> CompensatorOutput<T> {
        let c = self.centripetal.skip(&mut state.centripetal);
        self.tangential.skip(&mut state.tangential);
        state.skipped = state.skipped.saturating_add(1);
        self.previous(state, c.mode)
    }

    fn previous(&self, state: &StateOf<T, C, S>, mode: CentripetalMode) -> CompensatorOutput<T> {
        CompensatorOutput {
            force: state.force,
            angular_acceleration: state.angular_acceleration,
            mode,
            skipped: true,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::centripetal::{LowPass, Mechanical};
    use crate::filter::ButterworthLowPass;
    use crate::tangential::{Differentiated, LowPassOnly};

    #[test]
    fn low_pass_only_reports_no_angular_acceleration() {
        let r = Vector3::new(0.5, 0.0, 0.0);
        let c =
            LeverArmCompensator::new(r, 0.01, Mechanical::new(r).unwrap(), LowPassOnly).unwrap();
        let mut s = c.init();
        let out = c.step(
            &mut s,
            &CompensatorSample::without_array(Vector3::zeros(), Vector3::new(0.0, 0.0, 9.8)),
        );
        assert_eq!(out.angular_acceleration, None);
        assert_eq!(out.force, Vector3::new(0.0, 0.0, 9.8));
        assert_eq!(out.mode, CentripetalMode::Mechanical);
        assert_eq!(c.array_len(), 0);
    }

    #[test]
    fn a_skip_before_any_sample_returns_the_settled_force() {
        let lpf = ButterworthLowPass::new(2, 1.0, 100.0).unwrap();
        let c = LeverArmCompensator::new(
            Vector3::x(),
            0.01,
            LowPass::new(lpf),
            Differentiated::new(0.01).unwrap(),
        )
        .unwrap();
        let mut s = c.init();
        let g = Vector3::new(0.0, 0.0, 9.8);
        c.settle(&mut s, &g);
        let out = c.step(
            &mut s,
            &CompensatorSample::without_array(Vector3::repeat(f64::NAN), g),
        );
        assert!(out.skipped);
        assert_eq!(out.force, g);
        assert_eq!(out.mode, CentripetalMode::LowPass);
        assert_eq!((s.samples(), s.skipped()), (0, 1));
        assert_eq!(s.centripetal().skipped(), 1);
    }
}
