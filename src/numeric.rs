//! Overflow- and underflow-free Euclidean norms.
//!
//! `√(Σ x²)` squares its entries: `1e200` overflows to infinity and `1e-170` underflows to
//! zero although the norm itself is representable. These helpers scale by the largest
//! absolute entry first, `m · √(Σ (x/m)²)`, which is exact in its scaling (every `x/m` is in
//! `[-1, 1]`) and loses nothing but the usual rounding of the sum.

use nalgebra::Vector3;

/// The Euclidean norm of `values`, scaled by the largest absolute value first (zero for an
/// empty or all-zero input; infinite or NaN if an entry is).
pub(crate) fn norm<I>(values: I) -> f64
where
    I: IntoIterator<Item = f64>,
    I::IntoIter: Clone,
{
    let values = values.into_iter();
    let max = values.clone().fold(0.0f64, |m, x| m.max(x.abs()));
    if max == 0.0 || !max.is_finite() {
        return max;
    }
    let sum: f64 = values.map(|x| (x / max) * (x / max)).sum();
    max * crate::math::sqrt(sum)
}

/// The Euclidean norm of a 3-vector, scaled first (see [`norm`]).
pub(crate) fn norm3(v: &Vector3<f64>) -> f64 {
    norm(v.iter().copied())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn norms_neither_overflow_nor_underflow() {
        let close = |got: f64, want: f64| (got / want - 1.0).abs() <= 4.0 * f64::EPSILON;
        assert!(close(norm3(&Vector3::new(3e200, 4e200, 0.0)), 5e200));
        assert!(close(norm3(&Vector3::new(3e-200, 0.0, 4e-200)), 5e-200));
        assert_eq!(norm3(&Vector3::zeros()), 0.0);
        assert!(close(norm([1e308, 1e308]), 1e308 * 2f64.sqrt()));
        assert!(norm([1.0, f64::INFINITY]).is_infinite());
        assert_eq!(norm(std::iter::empty()), 0.0);
        // agrees with the naive norm where that is safe
        let v = Vector3::new(0.3, -1.7, 2.9);
        assert!((norm3(&v) - v.norm()).abs() <= 2.0 * f64::EPSILON * v.norm());
    }
}
