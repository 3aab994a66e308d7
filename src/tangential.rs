//! Tangential sources: where the ω̇ of the tangential term `ω̇ × r` (paper eq. 2) comes from
//! (paper sections 2.1, 2.2 and 3.2; DESIGN.md §3).
//!
//! | source | ω̇ | what it leaves |
//! |---|---|---|
//! | [`LowPassOnly`] | none: nothing is subtracted | the tangential term, to be removed by the centripetal strategy's low-pass filter; its DC (a constant ω̇) stays (§2.1) |
//! | [`Differentiated`] | first differences of the gyro (eq. 9) | noise of variance `2Q/ΔT²` (eq. 11) |
//! | [`ArraySolved`] | an accelerometer-array estimator, gyro-free or gyro-aided ([`crate::solve`]) | its error budget ([`crate::budget`]) |
//!
//! Configuration apart from state, like the centripetal strategies: the source is immutable,
//! the caller owns its state, and [`TangentialSource::step`] is infallible and allocation-free.
//! The streaming compensator skips a sample with any non-finite input before it reaches a
//! source (see [`TangentialSource::skip`]).

use crate::error::Mode;
use crate::solve::{DifferentiatorState, Estimator, GyroDifferentiator};
use core::fmt;
use nalgebra::{RealField, Vector3};

/// How a [`TangentialSource`] obtains ω̇, for reporting.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum TangentialKind {
    /// Nothing subtracted ([`LowPassOnly`]).
    LowPassOnly,
    /// Differenced gyro ([`Differentiated`]).
    Differentiated,
    /// Accelerometer array ([`ArraySolved`]).
    Array,
}

impl fmt::Display for TangentialKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.pad(match self {
            TangentialKind::LowPassOnly => "low-pass",
            TangentialKind::Differentiated => "differentiate",
            TangentialKind::Array => "array",
        })
    }
}

/// A source of the angular acceleration ω̇ (rad/s²) that the tangential term `ω̇ × r` is
/// computed from.
pub trait TangentialSource<T: RealField + Copy> {
    /// The caller-owned run-time state.
    type State: Clone + fmt::Debug;

    /// What kind of source this is.
    fn kind(&self) -> TangentialKind;

    /// How many accelerometer-array readings [`TangentialSource::step`] needs per sample
    /// (0 when the source does not use the array).
    fn array_len(&self) -> usize;

    /// A fresh state.
    fn init(&self) -> Self::State;

    /// ω̇ for this sample, or `None` when the source subtracts nothing. `omega_gyro` is the
    /// gyro rate (rad/s), `array` the array readings A_1…A_N (m/s²).
    ///
    /// # Panics
    /// When `array.len()` differs from [`TangentialSource::array_len`] (checked by the
    /// compensator's constructor-validated sample path; a programming error otherwise).
    fn step(
        &self,
        state: &mut Self::State,
        omega_gyro: &Vector3<T>,
        array: &[T],
    ) -> Option<Vector3<T>>;

    /// A sample was dropped (not finite): keep the state consistent, e.g. so that a
    /// differentiator bridges the gap.
    fn skip(&self, state: &mut Self::State);

    /// The sample interval (s) the source was configured for, `None` when it does not depend
    /// on one. The compensator checks that it matches its own.
    fn sample_interval(&self) -> Option<f64> {
        None
    }
}

/// No tangential subtraction: rely on the centripetal strategy's low-pass filter (paper
/// §2.1). Under vibration ω̇ oscillates and is filtered out; a constant ω̇ (a manoeuvre) is
/// not.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct LowPassOnly;

impl<T: RealField + Copy> TangentialSource<T> for LowPassOnly {
    type State = ();
    fn kind(&self) -> TangentialKind {
        TangentialKind::LowPassOnly
    }
    fn array_len(&self) -> usize {
        0
    }
    fn init(&self) {}
    fn step(&self, _: &mut (), _: &Vector3<T>, array: &[T]) -> Option<Vector3<T>> {
        assert!(
            array.is_empty(),
            "the low-pass-only source takes no array readings"
        );
        None
    }
    fn skip(&self, _: &mut ()) {}
}

/// ω̇ by differencing the gyro (eq. 9), the paper's "mechanical compensation" of the
/// tangential term; its noise variance is `2Q/ΔT²` (eq. 11).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Differentiated<T> {
    differentiator: GyroDifferentiator<T>,
    /// The interval as given (the differentiator holds it cast to `T`).
    dt: f64,
}

impl<T: RealField + Copy> Differentiated<T> {
    /// Differencing at sample interval `dt` (s).
    ///
    /// # Errors
    /// [`crate::SolveError::InvalidParameter`] unless `dt` is finite and positive.
    pub fn new(dt: f64) -> Result<Self, crate::SolveError> {
        Ok(Self {
            differentiator: GyroDifferentiator::new(dt)?,
            dt,
        })
    }

    /// The differentiator.
    pub fn differentiator(&self) -> &GyroDifferentiator<T> {
        &self.differentiator
    }
}

impl<T: RealField + Copy> TangentialSource<T> for Differentiated<T> {
    type State = DifferentiatorState<T>;
    fn kind(&self) -> TangentialKind {
        TangentialKind::Differentiated
    }
    fn array_len(&self) -> usize {
        0
    }
    fn init(&self) -> Self::State {
        self.differentiator.init()
    }
    fn step(
        &self,
        state: &mut Self::State,
        omega_gyro: &Vector3<T>,
        array: &[T],
    ) -> Option<Vector3<T>> {
        assert!(
            array.is_empty(),
            "the differentiating source takes no array readings"
        );
        Some(self.differentiator.step(state, omega_gyro))
    }
    fn skip(&self, state: &mut Self::State) {
        self.differentiator.skip(state);
    }
    fn sample_interval(&self) -> Option<f64> {
        Some(self.dt)
    }
}

/// ω̇ from an accelerometer array (paper §3.2, eq. 24 and 26 generalised): any designed
/// [`Estimator`], gyro-free or gyro-aided. Stateless.
#[derive(Debug, Clone, PartialEq)]
pub struct ArraySolved<T: RealField + Copy> {
    estimator: Estimator<T>,
}

impl<T: RealField + Copy> ArraySolved<T> {
    /// The source for a designed estimator.
    pub fn new(estimator: Estimator<T>) -> Self {
        Self { estimator }
    }

    /// The estimator.
    pub fn estimator(&self) -> &Estimator<T> {
        &self.estimator
    }

    /// Whether the gyro is used.
    pub fn mode(&self) -> Mode {
        self.estimator.mode()
    }
}

impl<T: RealField + Copy> TangentialSource<T> for ArraySolved<T> {
    type State = ();
    fn kind(&self) -> TangentialKind {
        TangentialKind::Array
    }
    fn array_len(&self) -> usize {
        self.estimator.sensors()
    }
    fn init(&self) {}
    fn step(&self, _: &mut (), omega_gyro: &Vector3<T>, array: &[T]) -> Option<Vector3<T>> {
        Some(self.estimator.angular_acceleration(array, omega_gyro))
    }
    fn skip(&self, _: &mut ()) {}
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::array::config1;
    use crate::model::readings;
    use crate::solve::AccelNoise;

    #[test]
    fn sources_report_their_needs() {
        let est = Estimator::gyro_free(&config1(0.05).unwrap(), &AccelNoise::default()).unwrap();
        let a = ArraySolved::new(est);
        assert_eq!(TangentialSource::<f64>::array_len(&a), 6);
        assert_eq!(TangentialSource::<f64>::array_len(&LowPassOnly), 0);
        let d = Differentiated::<f64>::new(0.01).unwrap();
        assert_eq!(d.kind(), TangentialKind::Differentiated);
        assert!(Differentiated::<f64>::new(0.0).is_err());
    }

    #[test]
    fn array_source_recovers_angular_acceleration() {
        let layout = config1(0.05).unwrap();
        let a = ArraySolved::new(Estimator::gyro_free(&layout, &AccelNoise::default()).unwrap());
        let (f, w, wd) = (
            Vector3::new(0.0, 0.0, 9.8),
            Vector3::new(1.0, 2.0, -1.0),
            Vector3::new(4.0, -3.0, 0.5),
        );
        let r = readings(&layout, &f, &w, &wd);
        let got = a.step(&mut (), &w, &r).unwrap();
        assert!((got - wd).norm() < 1e-9);
        assert_eq!(
            TangentialSource::<f64>::step(&LowPassOnly, &mut (), &w, &[]),
            None
        );
    }

    #[test]
    fn differentiated_source_bridges_a_skip() {
        let d = Differentiated::<f64>::new(0.5).unwrap();
        let mut s = d.init();
        let alpha = Vector3::new(1.0, 0.0, -2.0);
        d.step(&mut s, &Vector3::zeros(), &[]);
        d.skip(&mut s);
        let got = d.step(&mut s, &(alpha * 1.0), &[]).unwrap();
        assert!((got - alpha).norm() < 1e-12);
    }
}
