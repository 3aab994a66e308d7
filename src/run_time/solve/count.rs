//! How many inputs a run-time estimator takes, as a type: [`Const<N>`] or [`Dyn`], in the
//! manner of nalgebra's dimensions.

#[cfg(feature = "std")]
use nalgebra::Dyn;
use nalgebra::{Const, Dim};

/// The number of inputs of a run-time estimator — accelerometers, or the gyro triads of a
/// fused one — as a type:
///
/// * [`Const<N>`]: `N` fixed at compile time; every gain is a fixed-size array, so the
///   estimator is `Copy`, needs no heap and builds without `std`; the per-sample methods take
///   `&[T; N]`, whose length the compiler checks;
/// * [`Dyn`]: a count known at run time, the gains on the heap (feature `std`); the per-sample
///   methods take `&[T]`.
///
/// Sealed: these two are all there is.
pub trait Count: Dim + sealed::Storage {
    /// One `X` per input as the per-sample methods take them: `[X; N]` or `[X]`.
    type Slice<X>: ?Sized + AsRef<[X]> + AsMut<[X]>;

    /// `s` as a [`Count::Slice`], or `None` when its length is not the count.
    fn slice<X>(s: &[X]) -> Option<&Self::Slice<X>>;
}

impl<const N: usize> Count for Const<N> {
    type Slice<X> = [X; N];
    #[inline(always)]
    fn slice<X>(s: &[X]) -> Option<&[X; N]> {
        s.try_into().ok()
    }
}

#[cfg(feature = "std")]
impl Count for Dyn {
    type Slice<X> = [X];
    #[inline(always)]
    fn slice<X>(s: &[X]) -> Option<&[X]> {
        Some(s)
    }
}

/// The storage behind a [`Count`] (not part of the API).
pub(crate) mod sealed {
    #[cfg(feature = "std")]
    use super::super::batch::with_fixed_size;
    use super::super::batch::{FixedJob, GainSlices, Job};
    use super::super::simd::dispatch;
    use core::fmt::Debug;
    use nalgebra::RealField;

    /// The element type of a list: what the gains and the gyro models are made of.
    pub trait Element: Copy + Debug + PartialEq {}
    impl<X: Copy + Debug + PartialEq> Element for X {}

    /// One `X` per input, owned: `[X; N]` or `Vec<X>`.
    pub trait Storage: Sized {
        /// The owned list.
        type List<X: Element>: AsRef<[X]> + AsMut<[X]> + Clone + Debug + PartialEq;
        /// `Some(N)` for `Const<N>`, `None` for `Dyn`.
        const FIXED: Option<usize>;
        /// The list `f(0) … f(n − 1)`, or `None` when `n` is not the count.
        fn list<X: Element>(n: usize, f: impl FnMut(usize) -> X) -> Option<Self::List<X>>;
        /// `f` of every element.
        fn map<X: Element, Y: Element>(
            list: &Self::List<X>,
            f: impl FnMut(&X) -> Y,
        ) -> Self::List<Y>;
        /// Run a batch `job` on `gains`, with the sensor count a constant where it can be
        /// (`Const<N>`: always; `Dyn`: up to 16 sensors).
        fn run_batch<T: RealField + Copy>(gains: &GainSlices<'_, T>, job: Job<'_, T>);
    }

    impl<const N: usize> Storage for nalgebra::Const<N> {
        type List<X: Element> = [X; N];
        const FIXED: Option<usize> = Some(N);
        #[inline]
        fn list<X: Element>(n: usize, f: impl FnMut(usize) -> X) -> Option<[X; N]> {
            (n == N).then(|| core::array::from_fn(f))
        }
        #[inline]
        fn map<X: Element, Y: Element>(list: &[X; N], mut f: impl FnMut(&X) -> Y) -> [Y; N] {
            core::array::from_fn(|i| f(&list[i]))
        }
        #[inline(always)]
        fn run_batch<T: RealField + Copy>(gains: &GainSlices<'_, T>, job: Job<'_, T>) {
            let gains = gains.fixed::<N>().expect("N columns of gains");
            dispatch(FixedJob { job, gains });
        }
    }

    #[cfg(feature = "std")]
    impl Storage for nalgebra::Dyn {
        type List<X: Element> = std::vec::Vec<X>;
        const FIXED: Option<usize> = None;
        #[inline]
        fn list<X: Element>(n: usize, f: impl FnMut(usize) -> X) -> Option<std::vec::Vec<X>> {
            Some((0..n).map(f).collect())
        }
        #[inline]
        fn map<X: Element, Y: Element>(
            list: &std::vec::Vec<X>,
            f: impl FnMut(&X) -> Y,
        ) -> std::vec::Vec<Y> {
            list.iter().map(f).collect()
        }
        #[inline(always)]
        fn run_batch<T: RealField + Copy>(gains: &GainSlices<'_, T>, job: Job<'_, T>) {
            with_fixed_size!(
                gains.wdot.len(),
                |K| {
                    let gains = gains.fixed::<K>().expect("K columns of gains");
                    dispatch(FixedJob { job, gains })
                },
                { job.general(gains) }
            );
        }
    }
}
