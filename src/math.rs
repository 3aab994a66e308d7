//! `f64` functions for the `no_std` core: the standard library's where it is linked, `libm`'s
//! otherwise (through `num-traits`), so every build computes the same thing with one call.

use num_traits::Float;

/// `x.sqrt()`.
#[inline]
pub(crate) fn sqrt(x: f64) -> f64 {
    Float::sqrt(x)
}

/// `x.floor()`.
#[inline]
pub(crate) fn floor(x: f64) -> f64 {
    Float::floor(x)
}

/// `x.sin()`.
#[inline]
pub(crate) fn sin(x: f64) -> f64 {
    Float::sin(x)
}

/// `x.tan()`.
#[inline]
pub(crate) fn tan(x: f64) -> f64 {
    Float::tan(x)
}

/// `(x.sin(), x.cos())`.
#[inline]
pub(crate) fn sin_cos(x: f64) -> (f64, f64) {
    Float::sin_cos(x)
}
