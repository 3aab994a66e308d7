//! The instruction set the batches run on (`docs/performance.md`, "Batch ω̇").
//!
//! With `std`, a batch loop runs inside `pulp`'s safe run-time dispatch: the best instruction
//! set the processor has is detected once and the loop is compiled for each. On x86-64 the
//! copies are AVX-512 (x86-64-v4), AVX2 and FMA (x86-64-v3) and the SSE2 baseline; a kernel
//! says whether it runs faster on AVX-512 than on AVX2 ([`Kernel::avx512`]: the row layouts,
//! whose transposes AVX-512's two-source permutes do in fewer steps) and is otherwise given the
//! AVX2 copy on a processor that has both. The kernels are plain Rust arithmetic, never
//! `mul_add`, and Rust does not contract `a * b + c` into a fused multiply-add, so every
//! instruction set computes the same roundings in the same order: the outputs are the same
//! bits as the per-sample calls on every path. Without `std` the loops are compiled for the
//! target alone.

#[cfg(feature = "std")]
use core::sync::atomic::{AtomicU8, Ordering};

/// Which instruction set the batches use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum BatchSimd {
    /// The best one the processor has for each batch, detected at run time (the default).
    Detected,
    /// At most AVX2 and FMA (x86-64-v3) on x86-64 even where AVX-512 is present (elsewhere
    /// the same as [`BatchSimd::Detected`]): what a processor without AVX-512 runs, for tests
    /// and benchmarks on one that has it.
    Avx2,
    /// The compilation target's own (SSE2 on the default x86-64 target): what a processor
    /// without AVX2 runs, for tests and benchmarks on one that has it.
    Baseline,
}

#[cfg(feature = "std")]
static CHOICE: AtomicU8 = AtomicU8::new(0);

/// Set the instruction set of every later batch call in this process (feature `std`). The
/// outputs are the same bits either way; only the speed differs.
#[cfg(feature = "std")]
pub fn set_batch_simd(simd: BatchSimd) {
    let code = match simd {
        BatchSimd::Detected => 0,
        BatchSimd::Avx2 => 1,
        BatchSimd::Baseline => 2,
    };
    CHOICE.store(code, Ordering::Relaxed);
}

/// The instruction set batch calls use now (feature `std`).
#[cfg(feature = "std")]
pub fn batch_simd() -> BatchSimd {
    match CHOICE.load(Ordering::Relaxed) {
        0 => BatchSimd::Detected,
        1 => BatchSimd::Avx2,
        _ => BatchSimd::Baseline,
    }
}

/// The registers of the instruction set a dispatched copy is compiled for (without `std`
/// there is one copy, [`Width::Baseline`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(not(feature = "std"), allow(dead_code))]
pub(super) enum Width {
    /// The target's own (128-bit SSE2 on x86-64), or no SIMD.
    Baseline,
    /// 256-bit (AVX2).
    Avx2,
    /// 512-bit (AVX-512).
    Avx512,
}

/// A batch loop that [`dispatch`] runs.
pub(super) trait Kernel {
    /// Whether the loop runs faster on AVX-512 than on AVX2 (measured in `benches/batch.rs`):
    /// [`dispatch`] gives it the AVX-512 copy only then.
    #[cfg_attr(not(feature = "std"), allow(dead_code))]
    fn avx512(&self) -> bool;

    /// Run the loop. Every implementation is `#[inline(always)]`, and so is everything its
    /// loops call: a function that is not inlined into the dispatched copy is compiled for the
    /// baseline alone (a closure's body is such a function, whence this trait). `width`: the
    /// registers of the copy, so that a loop may pick its blocks for them.
    fn run(self, width: Width);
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
        let width = match size_of::<S::f32s>() {
            64.. => Width::Avx512,
            32.. => Width::Avx2,
            _ => Width::Baseline,
        };
        self.0.run(width);
    }
}

/// Run `kernel`, compiled for the instruction set [`batch_simd`] names: with
/// [`BatchSimd::Detected`], AVX-512 if the processor has it and the kernel gains from it,
/// else the best of the others.
#[cfg(feature = "std")]
#[inline(always)]
pub(super) fn dispatch(kernel: impl Kernel) {
    let arch = match batch_simd() {
        BatchSimd::Baseline => pulp::Arch::Scalar,
        BatchSimd::Detected if kernel.avx512() => pulp::Arch::new(),
        BatchSimd::Detected | BatchSimd::Avx2 => at_most_avx2(),
    };
    arch.dispatch(OnSimd(kernel));
}

/// The best instruction set the processor has short of AVX-512: AVX2 and FMA where present,
/// else the baseline.
#[cfg(all(feature = "std", any(target_arch = "x86", target_arch = "x86_64")))]
fn at_most_avx2() -> pulp::Arch {
    pulp::x86::V3::try_new().map_or(pulp::Arch::Scalar, pulp::Arch::V3)
}

/// The best instruction set the processor has (no AVX-512 off x86).
#[cfg(all(feature = "std", not(any(target_arch = "x86", target_arch = "x86_64"))))]
fn at_most_avx2() -> pulp::Arch {
    pulp::Arch::new()
}

/// Run `kernel` (without `std`: compiled for the target alone).
#[cfg(not(feature = "std"))]
#[inline(always)]
pub(super) fn dispatch(kernel: impl Kernel) {
    kernel.run(Width::Baseline);
}
