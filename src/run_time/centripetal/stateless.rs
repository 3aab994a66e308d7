//! Strategies that are a function of the sample: one trait impl, or one closure.

use super::{BuildCentripetal, CentripetalInput, CentripetalStrategy};
use crate::error::ParameterError;
use crate::process::Process;
use crate::stream::Stream;
use core::marker::PhantomData;
use nalgebra::{RealField, Vector3};

/// A centripetal strategy without state: the specific force at the reference point (m/s²,
/// body frame) as a function of one [`CentripetalInput`] and the stream's lever arm `r` (m,
/// body frame). Implementing it is all a strategy of this kind needs: the compensator builds
/// it ([`BuildCentripetal`]) into a [`Stateless`], which runs it (module docs of
/// [`crate::centripetal`] for an example).
pub trait StatelessStrategy: Clone {
    /// The scalar of the stream it runs on (`f32` or `f64`).
    type Scalar: RealField + Copy;

    /// The estimate of the specific force at the reference point for `input` at lever arm
    /// `r`. It gets admissible input only (finite, within the stream's bounds).
    fn compensate(
        &self,
        input: CentripetalInput<Self::Scalar>,
        r: &Vector3<Self::Scalar>,
    ) -> Vector3<Self::Scalar>;

    /// The mode the strategy reports ([`CentripetalStrategy::mode`]); `"custom"` unless
    /// overridden.
    fn name(&self) -> &'static str {
        "custom"
    }
}

/// A [`StatelessStrategy`] built against a stream: the strategy and the stream's lever arm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stateless<T: RealField + Copy, S> {
    strategy: S,
    lever_arm: Vector3<T>,
}

impl<T: RealField + Copy, S> Stateless<T, S> {
    /// The strategy.
    pub fn strategy(&self) -> &S {
        &self.strategy
    }
}

impl<S: StatelessStrategy> BuildCentripetal<S::Scalar> for S {
    type Strategy = Stateless<S::Scalar, S>;
    fn build(&self, stream: &Stream<S::Scalar>) -> Result<Self::Strategy, ParameterError> {
        Ok(Stateless {
            strategy: self.clone(),
            lever_arm: *stream.lever_arm(),
        })
    }
}

impl<T: RealField + Copy, S: StatelessStrategy<Scalar = T>> Process for Stateless<T, S> {
    type Input<'a> = CentripetalInput<T>;
    type Output = Vector3<T>;
    type State = ();
    fn init(&self) {}
    #[inline]
    fn step(&self, _: &mut (), input: CentripetalInput<T>) -> Vector3<T> {
        self.strategy.compensate(input, &self.lever_arm)
    }
}

impl<T: RealField + Copy, S: StatelessStrategy<Scalar = T>> CentripetalStrategy<T>
    for Stateless<T, S>
{
    type Mode = &'static str;
    fn mode(&self, _: &()) -> &'static str {
        self.strategy.name()
    }
}

/// A [`StatelessStrategy`] from a closure `f(input, r)` (see [`from_fn`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FromFn<T, F> {
    name: &'static str,
    f: F,
    scalar: PhantomData<T>,
}

/// The strategy that returns `f(input, r)` for each sample, reporting the mode `name`: a
/// strategy in one expression.
///
/// ```
/// use leverarm::centripetal::{CentripetalInput, from_fn};
/// use leverarm::kinematics::centripetal;
/// use leverarm::nalgebra::Vector3;
///
/// // mechanical compensation, but not below 0.05 rad/s
/// let dead_band = from_fn("dead band", |i: CentripetalInput<f64>, r: &Vector3<f64>| {
///     if i.omega_gyro.norm() > 0.05 { i.f_p - centripetal(&i.omega_gyro, r) } else { i.f_p }
/// });
/// # let c = leverarm::compensate::LeverArmCompensator::new(
/// #     leverarm::stream::Stream::new(Vector3::x(), 100.0)?, dead_band,
/// #     leverarm::tangential::LowPassOnlyConfig)?;
/// # use leverarm::prelude::*;
/// # let mut s = c.init();
/// # let out = c.step(&mut s, leverarm::compensate::CompensatorSample::new(Vector3::z() * 0.01, Vector3::z(), &[]));
/// # assert_eq!((out.force, out.mode), (Vector3::z(), "dead band"));
/// # Ok::<(), leverarm::Error>(())
/// ```
pub fn from_fn<T, F>(name: &'static str, f: F) -> FromFn<T, F>
where
    T: RealField + Copy,
    F: Fn(CentripetalInput<T>, &Vector3<T>) -> Vector3<T> + Clone,
{
    FromFn {
        name,
        f,
        scalar: PhantomData,
    }
}

impl<T, F> StatelessStrategy for FromFn<T, F>
where
    T: RealField + Copy,
    F: Fn(CentripetalInput<T>, &Vector3<T>) -> Vector3<T> + Clone,
{
    type Scalar = T;

    #[inline]
    fn compensate(&self, input: CentripetalInput<T>, r: &Vector3<T>) -> Vector3<T> {
        (self.f)(input, r)
    }
    fn name(&self) -> &'static str {
        self.name
    }
}
