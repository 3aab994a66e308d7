//! [`ExactSum`]: the exact sum of any number of finite `f64`s, independent of the order in
//! which they are added or partial sums are merged, so that a Monte Carlo split into shards
//! (`docs/scale-out.md`) merges to the same bits as the run in one piece.
//!
//! Every finite `f64` is an integer multiple of 2⁻¹⁰⁷⁴ (the smallest subnormal), below
//! 2⁹⁷¹·2⁵³. The sum is kept as that integer, in 32-bit limbs held in `i64`s (a
//! superaccumulator): adding a number adds its 53-bit significand, shifted, to at most three
//! limbs, and the carries are propagated every 2³⁰ additions, before any limb can overflow.
//! Integer addition is associative, so the state — and the correctly rounded
//! [`ExactSum::value`] — depends only on the multiset of numbers added.

use core::fmt;
use core::str::FromStr;

/// Bits of a limb in normal form.
const LIMB_BITS: u32 = 32;
/// Limbs: 2098 bits for the range of `f64` (exponent offset 1074, 53-bit significand) and
/// 2⁶⁴ additions' worth of headroom above it.
const LIMBS: usize = 68;
/// Additions between carry propagations: each adds below 2³² to a limb, so a limb stays
/// below 2⁶² in magnitude.
const NORMALISE_EVERY: u32 = 1 << 30;

/// The exact sum of finite `f64`s (module docs): add, merge in any order, read the correctly
/// rounded sum. Its text form ([`fmt::Display`], [`FromStr`]) is the integer `sum · 2¹⁰⁷⁴` in
/// hexadecimal with an optional leading `-`, e.g. `0` or `-1b`; it reads back to the same
/// state.
///
/// ```
/// use leverarm::sim::ExactSum;
///
/// let mut a = ExactSum::default();
/// for x in [1e16, 1.0, -1e16] {
///     a.add(x);
/// }
/// assert_eq!(a.value(), 1.0); // a plain f64 sum gives 0
/// let mut b = ExactSum::default();
/// b.add(0.5);
/// a.merge(&b);
/// assert_eq!(a.value(), 1.5);
/// let back: ExactSum = a.to_string().parse().unwrap();
/// assert_eq!(back, a);
/// ```
#[derive(Clone)]
pub struct ExactSum {
    limbs: [i64; LIMBS],
    /// Additions since the carries were last propagated.
    pending: u32,
}

impl Default for ExactSum {
    fn default() -> Self {
        Self {
            limbs: [0; LIMBS],
            pending: 0,
        }
    }
}

impl fmt::Debug for ExactSum {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "ExactSum({} = {self})", self.value())
    }
}

impl PartialEq for ExactSum {
    fn eq(&self, other: &Self) -> bool {
        self.normalised().limbs == other.normalised().limbs
    }
}

impl Eq for ExactSum {}

/// Why a text is not an [`ExactSum`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ExactSumParseError {
    /// Empty, or a character that is not a hexadecimal digit.
    #[error("expected a hexadecimal integer with an optional leading `-`")]
    NotHex,
    /// More digits than the accumulator holds.
    #[error("more than {} hexadecimal digits", LIMBS * 8)]
    TooLong,
}

impl ExactSum {
    /// Add `x` exactly. A non-finite `x` has no exact sum: it is ignored in release builds
    /// (callers validate first) and panics in debug builds.
    pub fn add(&mut self, x: f64) {
        debug_assert!(x.is_finite(), "ExactSum::add of a non-finite number");
        if !x.is_finite() || x == 0.0 {
            return;
        }
        let bits = x.to_bits();
        let field = ((bits >> 52) & 0x7ff) as u32;
        let fraction = bits & ((1 << 52) - 1);
        // x = m · 2^(p − 1074)
        let (m, p) = if field == 0 {
            (fraction, 0)
        } else {
            (fraction | (1 << 52), field - 1)
        };
        let wide = u128::from(m) << (p % LIMB_BITS);
        let i = (p / LIMB_BITS) as usize;
        let sign = if x < 0.0 { -1 } else { 1 };
        for k in 0..3 {
            let piece = ((wide >> (LIMB_BITS * k as u32)) & 0xffff_ffff) as i64;
            self.limbs[i + k] += sign * piece;
        }
        self.pending += 1;
        if self.pending >= NORMALISE_EVERY {
            self.normalise();
        }
    }

    /// Add every number of `other` (the state after is that of adding them one by one).
    pub fn merge(&mut self, other: &Self) {
        self.normalise();
        let other = other.normalised();
        for (a, b) in self.limbs.iter_mut().zip(other.limbs) {
            *a += b;
        }
        self.normalise();
    }

    /// The sum, correctly rounded to the nearest `f64` (ties to even); ±infinity when it is
    /// beyond the range of `f64`.
    pub fn value(&self) -> f64 {
        let s = self.normalised();
        let negative = s.limbs[LIMBS - 1] < 0;
        let magnitude = if negative { s.negated() } else { s };
        let v = magnitude.magnitude_value();
        if negative { -v } else { v }
    }

    /// Carries propagated: every limb but the last in `[0, 2³²)`, the last signed.
    fn normalise(&mut self) {
        for i in 0..LIMBS - 1 {
            let carry = self.limbs[i] >> LIMB_BITS;
            self.limbs[i] -= carry << LIMB_BITS;
            self.limbs[i + 1] += carry;
        }
        self.pending = 0;
    }

    fn normalised(&self) -> Self {
        let mut s = self.clone();
        s.normalise();
        s
    }

    fn negated(&self) -> Self {
        let mut s = self.clone();
        for l in &mut s.limbs {
            *l = -*l;
        }
        s.normalise();
        s
    }

    /// The highest non-zero limb of a normalised, non-negative state.
    fn top_limb(&self) -> Option<usize> {
        self.limbs.iter().rposition(|&l| l != 0)
    }

    /// The value of a normalised, non-negative state, correctly rounded.
    fn magnitude_value(&self) -> f64 {
        let Some(h) = self.top_limb() else {
            return 0.0;
        };
        let limb = |i: isize| -> u128 {
            if i < 0 {
                0
            } else {
                self.limbs[i as usize] as u128
            }
        };
        let top_bits = 64 - (self.limbs[h] as u64).leading_zeros();
        // bit length of the integer
        let length = LIMB_BITS as usize * h + top_bits as usize;
        let h = h as isize;
        if length <= 53 {
            // exact: an integer below 2⁵³ times 2⁻¹⁰⁷⁴ (a subnormal or the least normal binade)
            let m = ((limb(1) << 32) | limb(0)) as u64;
            return m as f64 * f64::from_bits(1);
        }
        // the top 64 bits, and whether anything below them is set
        let window = (limb(h) << 64) | (limb(h - 1) << 32) | limb(h - 2);
        let shift = top_bits; // bits of the window below its top 64
        let top = (window >> shift) as u64;
        let below = (window & ((1u128 << shift) - 1)) != 0
            || (0..(h - 2).max(0)).any(|i| self.limbs[i as usize] != 0);
        let mut mantissa = top >> 11;
        let rest = top & 0x7ff;
        let round_up = rest > 0x400 || (rest == 0x400 && (below || mantissa & 1 == 1));
        let mut length = length;
        if round_up {
            mantissa += 1;
            if mantissa == 1 << 53 {
                mantissa >>= 1;
                length += 1;
            }
        }
        // value = mantissa · 2^(length − 53 − 1074): biased exponent length − 52
        let field = length - 52;
        if field >= 0x7ff {
            return f64::INFINITY;
        }
        f64::from_bits(((field as u64) << 52) | (mantissa & ((1 << 52) - 1)))
    }
}

impl fmt::Display for ExactSum {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let s = self.normalised();
        let negative = s.limbs[LIMBS - 1] < 0;
        let m = if negative { s.negated() } else { s };
        let Some(h) = m.top_limb() else {
            return f.write_str("0");
        };
        if negative {
            f.write_str("-")?;
        }
        write!(f, "{:x}", m.limbs[h])?;
        for l in m.limbs[..h].iter().rev() {
            write!(f, "{l:08x}")?;
        }
        Ok(())
    }
}

impl FromStr for ExactSum {
    type Err = ExactSumParseError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let (negative, digits) = match s.strip_prefix('-') {
            Some(d) => (true, d),
            None => (false, s),
        };
        if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_hexdigit()) {
            return Err(ExactSumParseError::NotHex);
        }
        let digits = digits.trim_start_matches('0');
        // one limb of headroom stays free, so that the sign fits
        if digits.len() > (LIMBS - 1) * 8 {
            return Err(ExactSumParseError::TooLong);
        }
        let mut sum = Self::default();
        let bytes = digits.as_bytes();
        for (i, chunk) in bytes.rchunks(8).enumerate() {
            // ASCII hex digits: valid UTF-8 and a valid number
            let text = core::str::from_utf8(chunk).map_err(|_| ExactSumParseError::NotHex)?;
            sum.limbs[i] = i64::from_str_radix(text, 16).map_err(|_| ExactSumParseError::NotHex)?;
        }
        Ok(if negative { sum.negated() } else { sum })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Numbers with few significant bits over a narrow exponent range, so that their sum is
    /// exact in an `i128` count of 2⁻⁴⁰: the reference.
    fn dyadic(rng: &mut ChaCha8Rng) -> (f64, i128) {
        let m: i64 = rng.random_range(-(1 << 20)..(1 << 20));
        let e: i32 = rng.random_range(-40..40);
        let x = m as f64 * 2f64.powi(e);
        (x, i128::from(m) << (e + 40))
    }

    #[test]
    fn sums_are_exact_and_order_free() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let xs: Vec<(f64, i128)> = (0..2000).map(|_| dyadic(&mut rng)).collect();
        let truth: i128 = xs.iter().map(|(_, n)| n).sum();
        let mut forward = ExactSum::default();
        xs.iter().for_each(|(x, _)| forward.add(*x));
        let mut halves = [ExactSum::default(), ExactSum::default()];
        for (i, (x, _)) in xs.iter().enumerate().rev() {
            halves[i % 2].add(*x);
        }
        let mut merged = halves[1].clone();
        merged.merge(&halves[0]);
        assert_eq!(forward, merged);
        assert_eq!(forward.to_string(), merged.to_string());
        // the i128 count rounds to f64 exactly as the accumulator must
        assert_eq!(forward.value(), truth as f64 * 2f64.powi(-40));
    }

    #[test]
    fn rounding_is_to_nearest_even_with_the_sticky_bit() {
        let mut s = ExactSum::default();
        s.add(1.0);
        s.add(f64::EPSILON / 2.0); // a tie: stays at the even 1
        assert_eq!(s.value(), 1.0);
        s.add(f64::from_bits(1)); // just above the tie: up
        assert_eq!(s.value(), 1.0 + f64::EPSILON);
        let mut t = ExactSum::default();
        t.add(1.0 + f64::EPSILON);
        t.add(f64::EPSILON / 2.0); // a tie from an odd significand: up to even
        assert_eq!(t.value(), 1.0 + 2.0 * f64::EPSILON);
        let mut n = ExactSum::default();
        n.add(-3.0);
        n.add(0.25);
        assert_eq!(n.value(), -2.75);
    }

    #[test]
    fn extremes_of_the_range() {
        for x in [
            f64::from_bits(1),
            f64::MIN_POSITIVE,
            -f64::MIN_POSITIVE / 3.0,
            f64::MAX,
            -f64::MAX,
            1e-300,
            123.456,
        ] {
            let mut s = ExactSum::default();
            s.add(x);
            assert_eq!(s.value().to_bits(), x.to_bits(), "{x}");
            let back: ExactSum = s.to_string().parse().unwrap();
            assert_eq!(back.value().to_bits(), x.to_bits(), "{x}");
        }
        let mut s = ExactSum::default();
        s.add(f64::MAX);
        s.add(f64::MAX);
        assert_eq!(s.value(), f64::INFINITY);
        s.add(-f64::MAX);
        assert_eq!(s.value(), f64::MAX);
        let mut z = ExactSum::default();
        z.add(0.1);
        z.add(-0.1);
        assert_eq!(z.value(), 0.0);
        assert_eq!(z.to_string(), "0");
    }

    #[test]
    fn text_is_checked() {
        assert_eq!("".parse::<ExactSum>(), Err(ExactSumParseError::NotHex));
        assert_eq!("-".parse::<ExactSum>(), Err(ExactSumParseError::NotHex));
        assert_eq!("12g".parse::<ExactSum>(), Err(ExactSumParseError::NotHex));
        assert_eq!("+1".parse::<ExactSum>(), Err(ExactSumParseError::NotHex));
        let long = "1".repeat(LIMBS * 8);
        assert_eq!(long.parse::<ExactSum>(), Err(ExactSumParseError::TooLong));
        let s: ExactSum = "-000400".parse().unwrap();
        assert_eq!(s.value(), -1024.0 * f64::from_bits(1));
        assert_eq!(s.to_string(), "-400");
    }
}
