//! The instruction set the batches run on (`docs/performance.md`, "Batch ω̇").
//!
//! With `std`, a batch loop runs inside `pulp`'s safe run-time dispatch: the best instruction
//! set the processor has (on x86-64, AVX2 and FMA where present, else the SSE2 baseline) is
//! detected once and the loop is compiled for each. The kernels are plain Rust arithmetic,
//! never `mul_add`, and Rust does not contract `a * b + c` into a fused multiply-add, so every
//! instruction set computes the same roundings in the same order: the outputs are the same
//! bits as the per-sample calls on every path. Without `std` the loops are compiled for the
//! target alone.

#[cfg(feature = "std")]
use core::sync::atomic::{AtomicBool, Ordering};

/// Which instruction set the batches use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum BatchSimd {
    /// The best one the processor has, detected at run time (the default).
    Detected,
    /// The compilation target's own (SSE2 on the default x86-64 target): what a processor
    /// without AVX2 runs, for tests and benchmarks on one that has it.
    Baseline,
}

#[cfg(feature = "std")]
static BASELINE: AtomicBool = AtomicBool::new(false);

/// Set the instruction set of every later batch call in this process (feature `std`). The
/// outputs are the same bits either way; only the speed differs.
#[cfg(feature = "std")]
pub fn set_batch_simd(simd: BatchSimd) {
    BASELINE.store(simd == BatchSimd::Baseline, Ordering::Relaxed);
}

/// The instruction set batch calls use now (feature `std`).
#[cfg(feature = "std")]
pub fn batch_simd() -> BatchSimd {
    if BASELINE.load(Ordering::Relaxed) {
        BatchSimd::Baseline
    } else {
        BatchSimd::Detected
    }
}

/// A batch loop that [`dispatch`] runs.
pub(super) trait Kernel {
    /// Run the loop. Every implementation is `#[inline(always)]`, and so is everything its
    /// loops call: a function that is not inlined into the dispatched copy is compiled for the
    /// baseline alone (a closure's body is such a function, whence this trait). `wide`: the
    /// instruction set has 256-bit registers (AVX2), so a loop may pick its blocks for them.
    fn run(self, wide: bool);
}

/// A [`Kernel`] as pulp runs it: `with_simd` is compiled once per instruction set, with the
/// kernel inlined into it.
#[cfg(feature = "std")]
struct OnSimd<K>(K);

#[cfg(feature = "std")]
impl<K: Kernel> pulp::WithSimd for OnSimd<K> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        self.0.run(size_of::<S::f32s>() >= 32);
    }
}

/// Run `kernel`, compiled for the instruction set [`batch_simd`] names.
#[cfg(feature = "std")]
#[inline(always)]
pub(super) fn dispatch(kernel: impl Kernel) {
    let arch = match batch_simd() {
        BatchSimd::Detected => pulp::Arch::new(),
        BatchSimd::Baseline => pulp::Arch::Scalar,
    };
    arch.dispatch(OnSimd(kernel));
}

/// Run `kernel` (without `std`: compiled for the target alone).
#[cfg(not(feature = "std"))]
#[inline(always)]
pub(super) fn dispatch(kernel: impl Kernel) {
    kernel.run(false);
}
