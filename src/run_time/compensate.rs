//! The streaming lever-arm compensator: a tangential source and a centripetal strategy tied
//! together to turn the readings of a triad at lever arm `r` into the specific force at the
//! reference point, sample by sample (paper eq. 1–3 and section 3; `docs/model.md`).
//!
//! # What one step does
//!
//! The triad at `r` reads `f_P = f + ω × (ω × r) + ω̇ × r` (eq. 1). For one
//! [`CompensatorSample`] (gyro ω_g, the triad's `f_P`, and the accelerometer-array readings
//! when the source needs them), [`LeverArmCompensator::step`]
//!
//! 1. checks that the sample is admissible: every component finite and within the stream's
//!    [`SampleBounds`](crate::stream::SampleBounds) (the crate's one place for that rule,
//!    [`crate::process`]);
//! 2. asks the tangential source for ω̇ ([`TangentialSource`]): the array solver, the
//!    differenced gyro (eq. 9), or nothing;
//! 3. subtracts the tangential term, `f_P − ω̇ × r` (nothing for low-pass only: the
//!    strategy's low-pass filter is what removes an oscillating ω̇ × r there);
//! 4. hands the result to the centripetal strategy with ω_g ([`CentripetalStrategy`]), which
//!    removes `ω × (ω × r)` its own way; a source that estimates the rate itself
//!    ([`TangentialOutput::WithRate`]) hands the strategy its ω instead of the gyro's.
//!
//! The [`CompensatorOutput`] carries the specific force at the reference point, the ω̇ that
//! was subtracted (`None` when nothing was), the strategy's mode and the sample's
//! [`SampleStatus`]; [`CompensatorOutput::level`] levels on the force (eq. 3,
//! [`crate::kinematics::level`]) in the body-axes convention you name. Levelling is computed
//! on demand rather than in every step: its two `atan2` cost about as much as the rest of a
//! step, and a caller that fuses the force into an attitude filter does not need it.
//!
//! # Building
//!
//! The compensator owns the lever arm and the sample rate once, in its
//! [`Stream`]: [`LeverArmCompensator::new`] takes the stream and the *configurations* of the
//! strategy ([`BuildCentripetal`]) and the source ([`BuildTangential`]) and builds both
//! against it, so a filter cannot be designed for another rate nor a strategy compensate
//! another lever arm.
//!
//! # Dropped samples and recovery
//!
//! An inadmissible sample (a NaN, an infinity, or a value beyond the stream's bounds,
//! anywhere in ω_g, `f_P` or the array) is dropped as a whole, before anything is computed
//! from it: no filter, estimator or differentiator state ever sees it. Every part is told
//! ([`Process::skip`]): the differentiator then differences the next good rate over the whole
//! gap, `(ω_k − ω_j) / ((k − j) ΔT)`, and the frequency-threshold strategy keeps its clock.
//! `step` returns the previous output again with [`SampleStatus::Dropped`] (before the first
//! good sample: the settled force, or zero, with ω̇ `None`). Recovery is immediate: the next
//! admissible sample is processed as if the dropped one had never arrived.
//!
//! Within the bounds nothing overflows, in `f32` or `f64`, so an admitted sample always gives
//! a finite output.
//!
//! ```
//! # #[cfg(feature = "design")] {
//! use leverarm::array::config1;
//! use leverarm::centripetal::MechanicalConfig;
//! use leverarm::compensate::{CompensatorSample, LeverArmCompensator};
//! use leverarm::kinematics::{BodyAxes, transfer_to_point};
//! use leverarm::model::readings;
//! use leverarm::prelude::*;
//! use leverarm::design::AccelNoise;
//! use leverarm::solve::Estimator;
//! use leverarm::stream::Stream;
//! use leverarm::tangential::ArraySolved;
//! use nalgebra::Vector3;
//!
//! let layout = config1(0.05)?;
//! let r = Vector3::new(1.0, 0.0, 0.0); // the triad, 1 m from the reference point
//! let comp = LeverArmCompensator::new(
//!     Stream::new(r, 100.0)?,
//!     MechanicalConfig,
//!     ArraySolved::new(Estimator::gyro_free(&layout, &AccelNoise::default())?),
//! )?;
//! let mut state = comp.init();
//!
//! // perfect sensors: the truth at the reference point, what the triad and the array read
//! let (f, w, wd) = (Vector3::new(0.0, 0.0, 9.8), Vector3::new(0.5, -1.0, 2.0), Vector3::new(3.0, 0.0, -1.0));
//! let triad = transfer_to_point(&f, &w, &wd, &r);
//! let array = readings(&layout, &f, &w, &wd);
//! let out = comp.step(&mut state, CompensatorSample::new(w, triad, &array));
//! assert!((out.force - f).norm() < 1e-9);
//! assert!((out.angular_acceleration.unwrap() - wd).norm() < 1e-9);
//! let level = out.level(BodyAxes::RightForwardUp); // eq. 3 on the compensated force
//! assert!(level.roll.abs() < 1e-10 && level.pitch.abs() < 1e-10);
//! # }
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use crate::centripetal::{BuildCentripetal, CentripetalInput, CentripetalStrategy};
use crate::error::{ParameterError, ShapeError};
use crate::kinematics::{BodyAxes, Level, centripetal, level};
use crate::process::Process;
use crate::stream::Stream;
use crate::tangential::{BuildTangential, TangentialInput, TangentialOutput, TangentialSource};
use nalgebra::{RealField, Vector3};

/// One input sample of a [`LeverArmCompensator`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CompensatorSample<'a, T: RealField + Copy> {
    /// Gyro rate ω_g, rad/s. Body frame.
    pub gyro: Vector3<T>,
    /// Specific force read by the triad at the lever arm, `f_P`, m/s². Body frame.
    pub force: Vector3<T>,
    /// Accelerometer-array readings A_1 … A_N, m/s², in layout order; empty unless the
    /// tangential source needs them ([`LeverArmCompensator::array_len`]).
    pub array: &'a [T],
}

impl<'a, T: RealField + Copy> CompensatorSample<'a, T> {
    /// A sample with array readings. Body frame.
    pub fn new(gyro: Vector3<T>, force: Vector3<T>, array: &'a [T]) -> Self {
        Self { gyro, force, array }
    }

    /// A sample for a source that needs no array readings. Body frame.
    pub fn without_array(gyro: Vector3<T>, force: Vector3<T>) -> Self {
        Self {
            gyro,
            force,
            array: &[],
        }
    }
}

/// How a sample was handled.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
#[non_exhaustive]
pub enum SampleStatus {
    /// Compensated.
    Valid,
    /// Compensated, but the tangential source could not supply ω̇ yet (the differentiator's
    /// first sample): the tangential term was not subtracted.
    WarmingUp,
    /// Inadmissible (non-finite or out of bounds) and dropped: the output is the previous
    /// one.
    Dropped,
}

impl SampleStatus {
    /// The kebab-case name used in CSV output (`valid`, `warming-up`, `dropped`).
    pub fn as_str(self) -> &'static str {
        match self {
            SampleStatus::Valid => "valid",
            SampleStatus::WarmingUp => "warming-up",
            SampleStatus::Dropped => "dropped",
        }
    }
}

impl core::fmt::Display for SampleStatus {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.pad(self.as_str())
    }
}

/// One output sample of a [`LeverArmCompensator`]; `M` is the strategy's mode type.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CompensatorOutput<T: RealField + Copy, M> {
    /// Estimate of the specific force at the reference point, m/s². Body frame.
    pub force: Vector3<T>,
    /// The ω̇ (rad/s²) whose tangential term `ω̇ × r` was subtracted; `None` when nothing was
    /// (the low-pass-only source, or a source still warming up). Body frame.
    pub angular_acceleration: Option<Vector3<T>>,
    /// The centripetal strategy's mode after this sample.
    pub mode: M,
    /// How the sample was handled.
    pub status: SampleStatus,
}

impl<T: RealField + Copy, M> CompensatorOutput<T, M> {
    /// Roll and pitch from levelling on [`Self::force`] (eq. 3, [`crate::kinematics::level`])
    /// with the body axes named as `axes` says, rad. For a dropped sample this is the
    /// previous sample's levelling, as `force` is its force.
    #[inline]
    pub fn level(&self, axes: BodyAxes) -> Level<T> {
        level(&self.force, axes)
    }

    /// Whether the sample was dropped.
    pub fn is_dropped(&self) -> bool {
        self.status == SampleStatus::Dropped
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
    dropped: u64,
    /// The stream was settled on a sample without ω̇ (the source warming up): settle again
    /// at the first sample that has it.
    settle_pending: bool,
}

/// The [`CompensatorState`] of a `LeverArmCompensator<T, C, S>`.
pub type StateOf<T, C, S> = CompensatorState<T, <C as Process>::State, <S as Process>::State>;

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
    /// Samples compensated (dropped ones not counted).
    pub fn samples(&self) -> u64 {
        self.samples
    }
    /// Samples dropped.
    pub fn dropped(&self) -> u64 {
        self.dropped
    }
    /// The last output's specific force, m/s² (what a dropped sample returns). Body frame.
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
    stream: Stream<T>,
    array_len: usize,
    centripetal: C,
    tangential: S,
}

impl<T, C, S> LeverArmCompensator<T, C, S>
where
    T: RealField + Copy,
    C: CentripetalStrategy<T>,
    S: TangentialSource<T>,
{
    /// A compensator on `stream` (the triad's lever arm, the sample rate, the sample bounds),
    /// removing the centripetal term with the strategy `centripetal` configures and the
    /// tangential term with ω̇ from the source `tangential` configures; both are built here
    /// against the stream.
    ///
    /// # Errors
    /// The [`ParameterError`] of the strategy's or the source's build (e.g. a filter cutoff
    /// above the stream's Nyquist rate, a time constant shorter than the sample interval).
    pub fn new<CC, SC>(
        stream: Stream<T>,
        centripetal: CC,
        tangential: SC,
    ) -> Result<Self, ParameterError>
    where
        CC: BuildCentripetal<T, Strategy = C>,
        SC: BuildTangential<T, Source = S>,
    {
        let centripetal = centripetal.build(&stream)?;
        let tangential = tangential.build(&stream)?;
        Ok(Self {
            array_len: tangential.array_len(),
            stream,
            centripetal,
            tangential,
        })
    }

    /// The stream: lever arm, sample rate, bounds.
    pub fn stream(&self) -> &Stream<T> {
        &self.stream
    }
    /// The lever arm `r`, m. Body frame.
    pub fn lever_arm(&self) -> &Vector3<T> {
        self.stream.lever_arm()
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

    /// Settle the strategy's filters at a constant reference-point specific force `force`
    /// (m/s², e.g. the first sample's `f_P − ω × (ω × r)`), so that the output starts
    /// without the filters' start-up transient ([`CentripetalStrategy::settle`]); the last
    /// output becomes `force`. An inadmissible `force` (not finite or beyond the bounds) is
    /// ignored. Body frame.
    pub fn settle(&self, state: &mut StateOf<T, C, S>, force: &Vector3<T>) {
        if self.stream.bounds().admits_force(force.as_slice()) {
            self.centripetal.settle(&mut state.centripetal, force);
            state.force = *force;
        }
    }

    /// Check that a sample with `array_len` array readings fits.
    ///
    /// # Errors
    /// A [`ShapeError`] (`array`).
    pub fn check_sample(&self, array_len: usize) -> Result<(), ShapeError> {
        ShapeError::check("array", self.array_len, array_len)
    }

    /// Whether a sample is admissible (module docs).
    #[inline]
    pub fn admits(&self, sample: &CompensatorSample<'_, T>) -> bool {
        let b = self.stream.bounds();
        b.admits_rate(&sample.gyro)
            && b.admits_force(sample.force.as_slice())
            && b.admits_force(sample.array)
    }

    /// [`Process::step`] for the first sample of a stream: the strategy's filters are first
    /// settled ([`Self::settle`]) at this sample's mechanical estimate
    /// `f_P − ω̇ × r − ω_g × (ω_g × r)` (with the source's ω̇, none for low-pass only), so the
    /// output starts without the filters' start-up transient. When the source has no ω̇ yet
    /// (the differentiator's first sample, flagged [`SampleStatus::WarmingUp`]) the filters
    /// are settled again at the first sample that has one, so the unsubtracted tangential
    /// term of the first sample does not linger in them. An inadmissible sample is dropped as
    /// by `step`, without settling.
    ///
    /// # Panics
    /// As [`Process::step`].
    pub fn settle_and_step(
        &self,
        state: &mut StateOf<T, C, S>,
        sample: CompensatorSample<'_, T>,
    ) -> CompensatorOutput<T, C::Mode> {
        self.step_impl(state, sample, true)
    }

    #[inline(always)]
    fn step_impl(
        &self,
        state: &mut StateOf<T, C, S>,
        sample: CompensatorSample<'_, T>,
        settle: bool,
    ) -> CompensatorOutput<T, C::Mode> {
        assert_eq!(
            sample.array.len(),
            self.array_len,
            "the sample must carry one array reading per sensor of the tangential source"
        );
        if !self.admits(&sample) {
            self.skip(state);
            return self.previous(state, SampleStatus::Dropped);
        }
        let r = self.stream.lever_arm();
        let tangential = self.tangential.step(
            &mut state.tangential,
            TangentialInput {
                omega_gyro: sample.gyro,
                array: sample.array,
            },
        );
        let wd = tangential.angular_acceleration();
        let f_p = match &wd {
            Some(a) => sample.force - a.cross(r),
            None => sample.force,
        };
        // the rate of the centripetal term: the source's own estimate when it makes one
        let omega = tangential.rate().unwrap_or(sample.gyro);
        let warming_up = tangential == TangentialOutput::WarmingUp;
        if settle || (state.settle_pending && !warming_up) {
            // settled on a sample without ω̇, the filters would carry its whole tangential
            // term (27 m/s² at r = 1 m under the paper's vibration) for seconds: settle
            // again at the first sample with ω̇
            state.settle_pending = warming_up;
            let f0 = f_p - centripetal(&omega, r);
            self.centripetal.settle(&mut state.centripetal, &f0);
        }
        let force = self.centripetal.step(
            &mut state.centripetal,
            CentripetalInput {
                f_p,
                omega_gyro: omega,
            },
        );
        state.force = force;
        state.angular_acceleration = wd;
        state.samples = state.samples.saturating_add(1);
        let status = if warming_up {
            SampleStatus::WarmingUp
        } else {
            SampleStatus::Valid
        };
        CompensatorOutput {
            force,
            angular_acceleration: wd,
            mode: self.centripetal.mode(&state.centripetal),
            status,
        }
    }

    /// [`Process::step`] with the array length checked instead of asserted.
    ///
    /// # Errors
    /// A [`ShapeError`] (`array`); the state is then untouched.
    pub fn try_step(
        &self,
        state: &mut StateOf<T, C, S>,
        sample: CompensatorSample<'_, T>,
    ) -> Result<CompensatorOutput<T, C::Mode>, ShapeError> {
        self.check_sample(sample.array.len())?;
        Ok(self.step(state, sample))
    }

    /// Compensate a batch: sample `k` is `gyro[k]`, `force[k]` and, for the array source,
    /// `array[k·N .. (k+1)·N]` (row-major, N = [`Self::array_len`]; empty otherwise); its
    /// output goes to `out[k]`. The shapes are checked once, then the loop cannot fail.
    ///
    /// # Errors
    /// A [`ShapeError`] naming the slice that does not fit; the state is then untouched.
    pub fn step_batch(
        &self,
        state: &mut StateOf<T, C, S>,
        gyro: &[Vector3<T>],
        force: &[Vector3<T>],
        array: &[T],
        out: &mut [CompensatorOutput<T, C::Mode>],
    ) -> Result<(), ShapeError> {
        let samples = gyro.len();
        ShapeError::check("force (one per gyro sample)", samples, force.len())?;
        let expected = samples.checked_mul(self.array_len).ok_or(ShapeError::new(
            "array (array_len per sample)",
            usize::MAX,
            array.len(),
        ))?;
        ShapeError::check("array (array_len per sample)", expected, array.len())?;
        ShapeError::check("out (one per gyro sample)", samples, out.len())?;
        let n = self.array_len;
        for (k, ((o, w), f)) in out.iter_mut().zip(gyro).zip(force).enumerate() {
            let a = &array[k * n..(k + 1) * n];
            *o = self.step(state, CompensatorSample::new(*w, *f, a));
        }
        Ok(())
    }

    /// The output a dropped sample would return now: the last output's force and ω̇, the
    /// strategy's current mode, [`SampleStatus::Dropped`] (e.g. to fill a buffer for
    /// [`Self::step_batch`]).
    pub fn last_output(&self, state: &StateOf<T, C, S>) -> CompensatorOutput<T, C::Mode> {
        self.previous(state, SampleStatus::Dropped)
    }

    fn previous(
        &self,
        state: &StateOf<T, C, S>,
        status: SampleStatus,
    ) -> CompensatorOutput<T, C::Mode> {
        CompensatorOutput {
            force: state.force,
            angular_acceleration: state.angular_acceleration,
            mode: self.centripetal.mode(&state.centripetal),
            status,
        }
    }
}

impl<T, C, S> Process for LeverArmCompensator<T, C, S>
where
    T: RealField + Copy,
    C: CentripetalStrategy<T>,
    S: TangentialSource<T>,
{
    type Input<'a> = CompensatorSample<'a, T>;
    type Output = CompensatorOutput<T, C::Mode>;
    type State = StateOf<T, C, S>;

    /// A fresh state: the strategy's and source's fresh states, a zero last output.
    fn init(&self) -> Self::State {
        CompensatorState {
            centripetal: self.centripetal.init(),
            tangential: self.tangential.init(),
            force: Vector3::zeros(),
            angular_acceleration: None,
            samples: 0,
            settle_pending: false,
            dropped: 0,
        }
    }

    /// Compensate one sample (module docs). Infallible and allocation-free; an inadmissible
    /// sample is dropped and flagged, whatever it contains.
    ///
    /// # Panics
    /// When `sample.array.len()` differs from [`Self::array_len`] (a programming error, like
    /// an index out of bounds; use [`Self::try_step`] or [`Self::step_batch`] where the
    /// length comes from outside).
    #[inline]
    fn step(&self, state: &mut Self::State, sample: CompensatorSample<'_, T>) -> Self::Output {
        self.step_impl(state, sample, false)
    }

    /// Drop a sample: every part is told, the drop is counted.
    fn skip(&self, state: &mut Self::State) {
        self.centripetal.skip(&mut state.centripetal);
        self.tangential.skip(&mut state.tangential);
        state.dropped = state.dropped.saturating_add(1);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::centripetal::{CentripetalMode, LowPassConfig, MechanicalConfig};
    use crate::filter::LowPassSpec;
    use crate::tangential::{DifferentiatedConfig, LowPassOnlyConfig};

    fn stream(r: Vector3<f64>) -> Stream<f64> {
        Stream::new(r, 100.0).unwrap()
    }

    #[test]
    fn low_pass_only_reports_no_angular_acceleration() {
        let c = LeverArmCompensator::new(
            stream(Vector3::new(0.5, 0.0, 0.0)),
            MechanicalConfig,
            LowPassOnlyConfig,
        )
        .unwrap();
        let mut s = c.init();
        let out = c.step(
            &mut s,
            CompensatorSample::without_array(Vector3::zeros(), Vector3::new(0.0, 0.0, 9.8)),
        );
        assert_eq!(out.angular_acceleration, None);
        assert_eq!(out.status, SampleStatus::Valid);
        assert_eq!(out.force, Vector3::new(0.0, 0.0, 9.8));
        assert_eq!(out.mode, CentripetalMode::Mechanical);
        assert_eq!(c.array_len(), 0);
    }

    #[test]
    fn a_drop_before_any_sample_returns_the_settled_force() {
        let c = LeverArmCompensator::new(
            stream(Vector3::x()),
            LowPassConfig::new(LowPassSpec::new(2, 1.0).unwrap()),
            DifferentiatedConfig,
        )
        .unwrap();
        let mut s = c.init();
        let g = Vector3::new(0.0, 0.0, 9.8);
        c.settle(&mut s, &g);
        let out = c.step(
            &mut s,
            CompensatorSample::without_array(Vector3::repeat(f64::NAN), g),
        );
        assert!(out.is_dropped());
        assert_eq!(out.force, g);
        assert_eq!(out.mode, CentripetalMode::LowPass);
        assert_eq!((s.samples(), s.dropped()), (0, 1));
        // the first admitted sample has no ω̇ yet: warming up, not ω̇ = 0
        let out = c.step(
            &mut s,
            CompensatorSample::without_array(Vector3::zeros(), g),
        );
        assert_eq!(out.status, SampleStatus::WarmingUp);
        assert_eq!(out.angular_acceleration, None);
        let out = c.step(
            &mut s,
            CompensatorSample::without_array(Vector3::zeros(), g),
        );
        assert_eq!(out.status, SampleStatus::Valid);
        assert_eq!(out.angular_acceleration, Some(Vector3::zeros()));
    }

    #[test]
    fn out_of_bounds_samples_are_dropped_like_non_finite_ones() {
        let c = LeverArmCompensator::new(stream(Vector3::x()), MechanicalConfig, LowPassOnlyConfig)
            .unwrap();
        let mut s = c.init();
        let g = Vector3::new(0.0, 0.0, 9.8);
        c.step(
            &mut s,
            CompensatorSample::without_array(Vector3::zeros(), g),
        );
        for (w, f) in [
            (Vector3::new(2e4, 0.0, 0.0), g),
            (Vector3::zeros(), Vector3::new(0.0, 2e6, 0.0)),
            (Vector3::new(0.0, f64::INFINITY, 0.0), g),
        ] {
            let out = c.step(&mut s, CompensatorSample::without_array(w, f));
            assert!(out.is_dropped());
            assert_eq!(out.force, g);
        }
        assert_eq!(s.dropped(), 3);
    }
}
