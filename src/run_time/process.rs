//! The one run-time protocol: configuration apart from state, one verb, one rule for a bad
//! sample.
//!
//! Everything that runs sample by sample — the low-pass filters ([`crate::filter`]), the
//! centripetal strategies ([`crate::centripetal`]), the tangential sources
//! ([`crate::tangential`]), the gyro differentiator and the [`LeverArmCompensator`] that ties
//! them together — implements [`Process`]: an immutable, validated configuration (`&self`)
//! that advances a small caller-owned [`Process::State`] by one input with
//! [`Process::step`]. A configuration can run any number of streams, a state can be copied,
//! stored, reset and inspected, and nothing allocates.
//!
//! # One rule for a bad sample, applied in one place
//!
//! `step` assumes its input is **admissible**: finite, and within the physical bounds of the
//! stream ([`crate::stream::SampleBounds`]). Inside that domain no arithmetic of the crate
//! overflows, in `f32` or `f64`, so `step` never checks, never fails and never produces a
//! non-finite output. The check happens once, where samples enter:
//!
//! * [`LeverArmCompensator::step`] checks every component of a sample (gyro, triad, array)
//!   against its stream's bounds; a sample that fails is dropped as a whole: every part is
//!   told with [`Process::skip`] (the differentiator, for one, then differences across the
//!   gap), and the previous output is returned, flagged;
//! * [`Guarded`] wraps any other processor with the same rule (finite inputs only), for
//!   components run on their own.
//!
//! A processor fed inadmissible input without either does not panic, but its state is then
//! meaningless until it is re-initialised.
//!
//! [`LeverArmCompensator`]: crate::compensate::LeverArmCompensator
//! [`LeverArmCompensator::step`]: crate::compensate::LeverArmCompensator::step

use core::fmt;
use nalgebra::{RealField, Vector3};

/// Something that advances a caller-owned state by one input: filters, centripetal
/// strategies, tangential sources, the differentiator and the compensator (module docs).
///
/// ```
/// use leverarm::filter::ButterworthLowPass;
/// use leverarm::process::Process;
///
/// let lpf = ButterworthLowPass::<f64>::new(2, 1.0, 100.0)?;
/// let mut state = lpf.init();
/// let mut y = 0.0;
/// for _ in 0..1000 {
///     y = lpf.step(&mut state, 1.0);
/// }
/// assert!((y - 1.0).abs() < 1e-9);
/// # Ok::<(), leverarm::error::ParameterError>(())
/// ```
pub trait Process {
    /// One sample's input (it may borrow, e.g. a slice of array readings).
    type Input<'a>;
    /// One sample's output.
    type Output;
    /// The caller-owned run-time state.
    type State: Clone + fmt::Debug;

    /// A fresh state.
    fn init(&self) -> Self::State;

    /// Advance `state` by one admissible `input` (module docs) and return the output.
    /// Infallible and allocation-free.
    fn step(&self, state: &mut Self::State, input: Self::Input<'_>) -> Self::Output;

    /// One sample was dropped upstream: keep the state consistent (e.g. count the gap, advance
    /// a clock). The provided implementation does nothing, which is right for anything that
    /// does not measure time in samples.
    fn skip(&self, state: &mut Self::State) {
        let _ = state;
    }
}

/// Whether every component of a value is finite: the admissibility rule of [`Guarded`].
pub trait Finite {
    /// `true` when no component is NaN or infinite.
    fn is_finite(&self) -> bool;
}

impl Finite for f32 {
    #[inline]
    fn is_finite(&self) -> bool {
        f32::is_finite(*self)
    }
}

impl Finite for f64 {
    #[inline]
    fn is_finite(&self) -> bool {
        f64::is_finite(*self)
    }
}

impl<T: RealField + Copy> Finite for Vector3<T> {
    #[inline]
    fn is_finite(&self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.z.is_finite()
    }
}

impl<T: Finite> Finite for [T] {
    #[inline]
    fn is_finite(&self) -> bool {
        self.iter().all(Finite::is_finite)
    }
}

impl<T: Finite> Finite for &T
where
    T: ?Sized,
{
    #[inline]
    fn is_finite(&self) -> bool {
        (**self).is_finite()
    }
}

impl<T: Finite> Finite for Option<T> {
    #[inline]
    fn is_finite(&self) -> bool {
        self.as_ref().is_none_or(Finite::is_finite)
    }
}

/// One output of a [`Guarded`] processor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Checked<O> {
    /// The output: the inner processor's for an admitted sample, the previous one for a
    /// dropped sample.
    pub value: O,
    /// `true` when the input was not finite and the sample was dropped.
    pub dropped: bool,
}

/// The state of a [`Guarded`] processor: the inner state, the last output, the drop count.
#[derive(Debug, Clone, PartialEq)]
pub struct GuardedState<S, O> {
    inner: S,
    last: O,
    dropped: u64,
}

impl<S, O: Copy> GuardedState<S, O> {
    /// The inner processor's state.
    pub fn inner(&self) -> &S {
        &self.inner
    }
    /// The inner processor's state, mutably (e.g. to settle a filter).
    pub fn inner_mut(&mut self) -> &mut S {
        &mut self.inner
    }
    /// The last output (what a dropped sample returns).
    pub fn last(&self) -> O {
        self.last
    }
    /// How many samples were dropped.
    pub fn dropped(&self) -> u64 {
        self.dropped
    }
}

/// Any [`Process`] behind the crate's one rule for a bad sample: a non-finite input is
/// dropped (the inner state is told with [`Process::skip`], nothing else changes) and the
/// previous output is returned, flagged. Outputs start at `initial` until the first admitted
/// sample.
///
/// ```
/// use leverarm::filter::ButterworthLowPass;
/// use leverarm::process::{Guarded, Process};
///
/// let lpf = Guarded::new(ButterworthLowPass::<f64>::new(2, 1.0, 100.0)?, 0.0);
/// let mut s = lpf.init();
/// let a = lpf.step(&mut s, 1.0);
/// let b = lpf.step(&mut s, f64::NAN); // dropped: the previous output again
/// assert!(b.dropped && b.value == a.value);
/// assert_eq!(s.dropped(), 1);
/// # Ok::<(), leverarm::error::ParameterError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Guarded<P, O> {
    inner: P,
    initial: O,
}

impl<P, O> Guarded<P, O> {
    /// Guard `inner`; `initial` is the output reported for drops before the first admitted
    /// sample.
    pub const fn new(inner: P, initial: O) -> Self {
        Self { inner, initial }
    }
    /// The guarded processor.
    pub fn inner(&self) -> &P {
        &self.inner
    }
}

impl<P, O> Process for Guarded<P, O>
where
    P: Process<Output = O>,
    O: Copy + fmt::Debug,
    for<'a> P::Input<'a>: Finite,
{
    type Input<'a> = P::Input<'a>;
    type Output = Checked<O>;
    type State = GuardedState<P::State, O>;

    fn init(&self) -> Self::State {
        GuardedState {
            inner: self.inner.init(),
            last: self.initial,
            dropped: 0,
        }
    }

    #[inline]
    fn step(&self, state: &mut Self::State, input: Self::Input<'_>) -> Checked<O> {
        if !input.is_finite() {
            self.skip(state);
            return Checked {
                value: state.last,
                dropped: true,
            };
        }
        let value = self.inner.step(&mut state.inner, input);
        state.last = value;
        Checked {
            value,
            dropped: false,
        }
    }

    fn skip(&self, state: &mut Self::State) {
        self.inner.skip(&mut state.inner);
        state.dropped = state.dropped.saturating_add(1);
    }
}
