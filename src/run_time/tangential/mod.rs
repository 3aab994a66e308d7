//! Tangential sources: where the ω̇ of the tangential term `ω̇ × r` (paper eq. 2) comes from
//! (paper sections 2.1, 2.2 and 3.2; `docs/model.md`).
//!
//! | source | ω̇ | what it leaves |
//! |---|---|---|
//! | [`LowPassOnly`] ([`LowPassOnlyConfig`]) | none: nothing is subtracted | the tangential term, to be removed by the centripetal strategy's low-pass filter; its DC (a constant ω̇) stays (§2.1) |
//! | [`Differentiated`] ([`DifferentiatedConfig`]) | first differences of the gyro (eq. 9) | noise of variance `2Q/ΔT²` (eq. 11) |
//! | [`ArraySolved`] | any [`AngularAccelSolver`] on the accelerometer array: a designed estimator, gyro-free or gyro-aided, or the paper's closed forms (eq. 24, 26) | its error budget ([`crate::budget`], feature `design`) |
//! | [`FusedSource`] | any [`FusedSolver`]: ω, ω̇ and f by maximum likelihood from the array and the gyro (`docs/fused.md`); its ω also feeds the centripetal strategy ([`TangentialOutput::WithRate`]) | the fused Cramér–Rao bound ([`crate::budget::FusedBudget`], feature `design`) |
//!
//! A source is a [`Process`] from [`TangentialInput`] (the gyro rate and the array readings)
//! to a [`TangentialOutput`], built by the compensator from a [`BuildTangential`]
//! configuration and its [`Stream`]. The output says what the compensator does with the
//! sample: subtract `ω̇ × r` ([`TangentialOutput::AngularAcceleration`]), also hand the
//! centripetal strategy the source's own ω ([`TangentialOutput::WithRate`], the fused source),
//! or subtract nothing — by design ([`TangentialOutput::Nothing`], [`LowPassOnly`]) or because
//! no ω̇ exists yet ([`TangentialOutput::WarmingUp`], the first sample of [`Differentiated`],
//! which the compensator flags rather than pretending ω̇ = 0).

use crate::error::{ParameterError, ShapeError};
use crate::process::{Finite, Process};
use crate::solve::{AngularAccelSolver, FusedEstimate, FusedSolver, FusedState};
use crate::stream::Stream;
use core::marker::PhantomData;

mod differentiate;

pub use differentiate::{DifferentiatorState, GyroDifferentiator};
use nalgebra::{RealField, Vector3};

/// One sample for a [`TangentialSource`]: the gyro rate (rad/s) and the accelerometer-array
/// readings A_1…A_N (m/s²; empty unless the source uses the array).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TangentialInput<'a, T: RealField + Copy> {
    /// The gyro rate, rad/s. Body frame.
    pub omega_gyro: Vector3<T>,
    /// The array readings, m/s² ([`TangentialSource::array_len`] of them).
    pub array: &'a [T],
}

impl<T: RealField + Copy> Finite for TangentialInput<'_, T> {
    #[inline]
    fn is_finite(&self) -> bool {
        self.omega_gyro.is_finite() && self.array.iter().all(|a| a.is_finite())
    }
}

/// What a [`TangentialSource`] gives for one sample (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TangentialOutput<T> {
    /// ω̇ (rad/s²): the compensator subtracts `ω̇ × r`.
    AngularAcceleration(Vector3<T>),
    /// ω̇ (rad/s²) and the source's own estimate of the body rate ω (rad/s) from one
    /// solution: the compensator subtracts `ω̇ × r` and hands this ω, instead of the gyro's,
    /// to the centripetal strategy, so that both terms come from one consistent estimate.
    WithRate {
        /// ω̇, rad/s².
        angular_acceleration: Vector3<T>,
        /// ω, rad/s.
        rate: Vector3<T>,
    },
    /// No ω̇ yet (a source that needs a history, on its first sample): nothing is subtracted
    /// and the compensator flags the sample as warming up.
    WarmingUp,
    /// Nothing to subtract, by design: the tangential term is left to the centripetal
    /// strategy's low-pass filter.
    Nothing,
}

impl<T: Copy> TangentialOutput<T> {
    /// The ω̇ to subtract, if any. Body frame.
    #[inline(always)]
    pub fn angular_acceleration(&self) -> Option<Vector3<T>> {
        match self {
            TangentialOutput::AngularAcceleration(a)
            | TangentialOutput::WithRate {
                angular_acceleration: a,
                ..
            } => Some(*a),
            TangentialOutput::WarmingUp | TangentialOutput::Nothing => None,
        }
    }

    /// The source's own ω, if it estimated one. Body frame.
    #[inline(always)]
    pub fn rate(&self) -> Option<Vector3<T>> {
        match self {
            TangentialOutput::WithRate { rate, .. } => Some(*rate),
            _ => None,
        }
    }
}

/// A source of the angular acceleration ω̇ (rad/s²) that the tangential term `ω̇ × r` is
/// computed from: a [`Process`] from [`TangentialInput`] to [`TangentialOutput`] (module
/// docs).
///
/// `step` may assume `input.array.len() == self.array_len()` (the compensator checks it once,
/// when it is built).
pub trait TangentialSource<T: RealField + Copy>:
    for<'a> Process<Input<'a> = TangentialInput<'a, T>, Output = TangentialOutput<T>>
{
    /// How many accelerometer-array readings a sample carries (0 when the source does not
    /// use the array).
    fn array_len(&self) -> usize;

    /// A short name for messages and reports (e.g. `array`, `differentiate`).
    fn name(&self) -> &'static str;
}

/// A tangential source's configuration, built against the compensator's [`Stream`].
pub trait BuildTangential<T: RealField + Copy> {
    /// The source it builds.
    type Source: TangentialSource<T>;

    /// Validate against `stream` and build the source.
    ///
    /// # Errors
    /// A [`ParameterError`] naming the field at fault.
    fn build(&self, stream: &Stream<T>) -> Result<Self::Source, ParameterError>;
}

/// No tangential subtraction: rely on the centripetal strategy's low-pass filter (paper
/// §2.1). Under vibration ω̇ oscillates and is filtered out; a constant ω̇ (a manoeuvre) is
/// not. Built from [`LowPassOnlyConfig`]; stateless.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct LowPassOnly<T> {
    scalar: PhantomData<T>,
}

/// The configuration of [`LowPassOnly`]: nothing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct LowPassOnlyConfig;

impl<T: RealField + Copy> BuildTangential<T> for LowPassOnlyConfig {
    type Source = LowPassOnly<T>;
    fn build(&self, _: &Stream<T>) -> Result<LowPassOnly<T>, ParameterError> {
        Ok(LowPassOnly {
            scalar: PhantomData,
        })
    }
}

impl<T: RealField + Copy> Process for LowPassOnly<T> {
    type Input<'a> = TangentialInput<'a, T>;
    type Output = TangentialOutput<T>;
    type State = ();
    fn init(&self) {}
    #[inline]
    fn step(&self, _: &mut (), _: TangentialInput<'_, T>) -> TangentialOutput<T> {
        TangentialOutput::Nothing
    }
}

impl<T: RealField + Copy> TangentialSource<T> for LowPassOnly<T> {
    fn array_len(&self) -> usize {
        0
    }
    fn name(&self) -> &'static str {
        "low-pass"
    }
}

/// ω̇ by differencing the gyro (eq. 9), the paper's "mechanical compensation" of the
/// tangential term; its noise variance is `2Q/ΔT²` (eq. 11). The first sample has no
/// predecessor and yields `None` (a warm-up, not ω̇ = 0); a dropped sample is bridged
/// ([`GyroDifferentiator`]). Built from [`DifferentiatedConfig`] at the stream's interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Differentiated<T: RealField + Copy> {
    differentiator: GyroDifferentiator<T>,
}

/// The configuration of [`Differentiated`]: nothing but the stream's sample interval.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct DifferentiatedConfig;

impl<T: RealField + Copy> BuildTangential<T> for DifferentiatedConfig {
    type Source = Differentiated<T>;
    fn build(&self, stream: &Stream<T>) -> Result<Differentiated<T>, ParameterError> {
        Ok(Differentiated {
            differentiator: GyroDifferentiator::new(stream.sample_interval())?,
        })
    }
}

impl<T: RealField + Copy> Differentiated<T> {
    /// The differentiator.
    pub fn differentiator(&self) -> &GyroDifferentiator<T> {
        &self.differentiator
    }
}

impl<T: RealField + Copy> Process for Differentiated<T> {
    type Input<'a> = TangentialInput<'a, T>;
    type Output = TangentialOutput<T>;
    type State = DifferentiatorState<T>;
    fn init(&self) -> Self::State {
        self.differentiator.init()
    }
    #[inline]
    fn step(&self, state: &mut Self::State, input: TangentialInput<'_, T>) -> TangentialOutput<T> {
        match self.differentiator.step(state, input.omega_gyro) {
            Some(wd) => TangentialOutput::AngularAcceleration(wd),
            None => TangentialOutput::WarmingUp,
        }
    }
    fn skip(&self, state: &mut Self::State) {
        self.differentiator.skip(state);
    }
}

impl<T: RealField + Copy> TangentialSource<T> for Differentiated<T> {
    fn array_len(&self) -> usize {
        0
    }
    fn name(&self) -> &'static str {
        "differentiate"
    }
}

/// ω̇ from the accelerometer array (paper §3.2): any [`AngularAccelSolver`] — a designed
/// [`Estimator`](crate::solve::Estimator) or [`FixedEstimator`](crate::solve::FixedEstimator)
/// (gyro-free or gyro-aided), or the closed forms
/// [`Config1ClosedForm`](crate::solve::Config1ClosedForm) (eq. 24) and
/// [`Config2ClosedForm`](crate::solve::Config2ClosedForm) (eq. 26). Stateless; its own
/// configuration.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ArraySolved<S> {
    solver: S,
}

impl<S: AngularAccelSolver> ArraySolved<S> {
    /// The source for `solver`. Infallible: every solver reads at least one sensor (an
    /// [`Estimator`](crate::solve::Estimator) cannot be made of none, the closed forms read
    /// six).
    pub fn new(solver: S) -> Self {
        Self { solver }
    }

    /// The solver.
    pub fn solver(&self) -> &S {
        &self.solver
    }

    /// The solver, by value.
    pub fn into_solver(self) -> S {
        self.solver
    }
}

impl<S: AngularAccelSolver + Clone> BuildTangential<S::Scalar> for ArraySolved<S> {
    type Source = Self;
    fn build(&self, _: &Stream<S::Scalar>) -> Result<Self, ParameterError> {
        Ok(self.clone())
    }
}

impl<S: AngularAccelSolver> Process for ArraySolved<S> {
    type Input<'a> = TangentialInput<'a, S::Scalar>;
    type Output = TangentialOutput<S::Scalar>;
    type State = ();
    fn init(&self) {}
    #[inline(always)]
    fn step(
        &self,
        _: &mut (),
        input: TangentialInput<'_, S::Scalar>,
    ) -> TangentialOutput<S::Scalar> {
        TangentialOutput::AngularAcceleration(self.solver.solve(input.array, &input.omega_gyro))
    }
}

impl<S: AngularAccelSolver> TangentialSource<S::Scalar> for ArraySolved<S> {
    fn array_len(&self) -> usize {
        self.solver.sensors()
    }
    fn name(&self) -> &'static str {
        "array"
    }
}

/// ω̇ and ω from a fused maximum-likelihood estimator on the array and the gyro
/// (`docs/fused.md`): any [`FusedSolver`] with at most one gyro triad (the compensator's
/// sample carries one gyro rate; a gyro-free design ignores it), a
/// [`FusedEstimator`](crate::solve::FusedEstimator) or a
/// [`FixedFusedEstimator`](crate::solve::FixedFusedEstimator). Its output carries the fused ω
/// ([`TangentialOutput::WithRate`]), so the compensator removes the centripetal and the tangential terms with
/// one consistent solution; at high rates, where the array knows ω better than the gyro, that
/// beats the gyro's ω. The state keeps the last estimate (the warm start and the sign of the
/// next, and its [`FusedReport`](crate::solve::FusedReport)). Its own configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct FusedSource<S> {
    solver: S,
}

/// The state of a [`FusedSource`]: the fused estimator's state and the last estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FusedSourceState<T: RealField + Copy> {
    fused: FusedState<T>,
    last: Option<FusedEstimate<T>>,
}

impl<T: RealField + Copy> FusedSourceState<T> {
    /// The last estimate (ω, ω̇, f and its report), if any sample was solved.
    pub fn last(&self) -> Option<&FusedEstimate<T>> {
        self.last.as_ref()
    }
}

impl<S: FusedSolver> FusedSource<S> {
    /// The source for `solver`.
    ///
    /// # Errors
    /// A [`ShapeError`] naming `solver sensors` (none) or `solver gyros` (more than one
    /// triad: the compensator's sample has one gyro rate).
    pub fn new(solver: S) -> Result<Self, ShapeError> {
        if solver.sensors() == 0 {
            return Err(ShapeError::new("solver sensors", 1, 0));
        }
        if solver.gyros() > 1 {
            return Err(ShapeError::new("solver gyros", 1, solver.gyros()));
        }
        Ok(Self { solver })
    }

    /// The solver.
    pub fn solver(&self) -> &S {
        &self.solver
    }
}

impl<S: FusedSolver + Clone> BuildTangential<S::Scalar> for FusedSource<S> {
    type Source = Self;
    fn build(&self, _: &Stream<S::Scalar>) -> Result<Self, ParameterError> {
        Ok(self.clone())
    }
}

impl<S: FusedSolver> Process for FusedSource<S> {
    type Input<'a> = TangentialInput<'a, S::Scalar>;
    type Output = TangentialOutput<S::Scalar>;
    type State = FusedSourceState<S::Scalar>;
    fn init(&self) -> Self::State {
        FusedSourceState {
            fused: FusedState::default(),
            last: None,
        }
    }
    #[inline]
    fn step(
        &self,
        state: &mut Self::State,
        input: TangentialInput<'_, S::Scalar>,
    ) -> TangentialOutput<S::Scalar> {
        let gyro = if self.solver.gyros() == 1 {
            core::slice::from_ref(&input.omega_gyro)
        } else {
            &[]
        };
        let e = self
            .solver
            .estimate(input.array, gyro, state.fused.previous());
        state.fused.record(&e);
        state.last = Some(e);
        TangentialOutput::WithRate {
            angular_acceleration: e.angular_acceleration,
            rate: e.omega,
        }
    }
}

impl<S: FusedSolver> TangentialSource<S::Scalar> for FusedSource<S> {
    fn array_len(&self) -> usize {
        self.solver.sensors()
    }
    fn name(&self) -> &'static str {
        "fused"
    }
}

#[cfg(all(test, feature = "design"))]
mod tests {
    use super::*;
    use crate::array::{config1, config2};
    use crate::design::AccelNoise;
    use crate::model::readings;
    use crate::solve::{Config1ClosedForm, Config2ClosedForm, DynEstimator};

    fn stream() -> Stream<f64> {
        Stream::new(Vector3::x(), 100.0).unwrap()
    }

    #[test]
    fn sources_report_their_needs() {
        let est = DynEstimator::gyro_free(&config1(0.05).unwrap(), &AccelNoise::default()).unwrap();
        let a = ArraySolved::new(est);
        assert_eq!(a.array_len(), 6);
        let lp = LowPassOnlyConfig.build(&stream()).unwrap();
        assert_eq!(lp.array_len(), 0);
        // low-pass only subtracts nothing, by design (not a warm-up)
        assert_eq!(
            lp.step(
                &mut (),
                TangentialInput {
                    omega_gyro: Vector3::x(),
                    array: &[],
                }
            ),
            TangentialOutput::Nothing
        );
        let d = DifferentiatedConfig.build(&stream()).unwrap();
        assert_eq!(d.name(), "differentiate");
        assert_eq!(d.differentiator().dt(), 0.01);
    }

    #[test]
    fn any_solver_drives_the_array_source() {
        let (f, w, wd) = (
            Vector3::new(0.0, 0.0, 9.8),
            Vector3::new(1.0, 2.0, -1.0),
            Vector3::new(4.0, -3.0, 0.5),
        );
        let c1 = config1(0.05).unwrap();
        let r1 = readings(&c1, &f, &w, &wd);
        let general =
            ArraySolved::new(DynEstimator::gyro_free(&c1, &AccelNoise::default()).unwrap());
        let closed = ArraySolved::new(Config1ClosedForm::<f64>::new(0.05).unwrap());
        for got in [
            general.step(
                &mut (),
                TangentialInput {
                    omega_gyro: w,
                    array: &r1,
                },
            ),
            closed.step(
                &mut (),
                TangentialInput {
                    omega_gyro: w,
                    array: &r1,
                },
            ),
        ] {
            assert!((got.angular_acceleration().unwrap() - wd).norm() < 1e-9);
            assert_eq!(got.rate(), None);
        }
        let c2 = config2(0.05).unwrap();
        let r2 = readings(&c2, &f, &w, &wd);
        let closed2 = ArraySolved::new(Config2ClosedForm::<f64>::new(0.05).unwrap());
        let got = closed2.step(
            &mut (),
            TangentialInput {
                omega_gyro: w,
                array: &r2,
            },
        );
        assert!((got.angular_acceleration().unwrap() - wd).norm() < 1e-9);
    }

    #[test]
    fn differentiated_source_warms_up_then_bridges_a_skip() {
        let d = DifferentiatedConfig
            .build(&Stream::new(Vector3::x(), 2.0).unwrap())
            .unwrap();
        let mut s = d.init();
        let alpha = Vector3::new(1.0, 0.0, -2.0);
        let input = |w| TangentialInput {
            omega_gyro: w,
            array: &[],
        };
        assert_eq!(
            d.step(&mut s, input(Vector3::zeros())),
            TangentialOutput::WarmingUp
        );
        d.skip(&mut s);
        let got = d.step(&mut s, input(alpha)).angular_acceleration().unwrap();
        assert!((got - alpha).norm() < 1e-12);
    }
}
