//! Numbers as text: [`Num`], the shortest form of an `f64` that parses back to the same bits,
//! so that the CSV of the command line and of the paper reproduction read alike.

use std::fmt;

/// An `f64` displayed in its shortest form that parses back to the same bits: Rust's `{}`
/// (plain decimal) for `1e-5 ≤ |x| < 1e16` and zero, `{:e}` (e.g. `1.5e-7`) outside, so that
/// tiny and huge values stay short. Both are shortest round-trip representations; never fixed
/// decimals.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Num(pub f64);

impl fmt::Display for Num {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let x = self.0;
        let a = x.abs();
        if a == 0.0 || (1e-5..1e16).contains(&a) || !x.is_finite() {
            write!(f, "{x}")
        } else {
            write!(f, "{x:e}")
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn num_round_trips_and_is_short() {
        for x in [
            0.0,
            -0.0,
            1.0,
            -1.0,
            0.1,
            1.0 / 3.0,
            0.013869_f64,
            1e-5,
            9.99999e-6,
            1e-300,
            5e-324,
            f64::MIN_POSITIVE,
            1e16,
            123456789012345.67,
            f64::MAX,
            -2.5e-12,
            std::f64::consts::PI * 1e20,
        ] {
            let s = Num(x).to_string();
            let back: f64 = s.parse().unwrap();
            assert_eq!(back.to_bits(), x.to_bits(), "{x} -> {s}");
            assert!(s.len() <= 25, "{s}");
        }
        assert_eq!(Num(0.05).to_string(), "0.05");
        assert_eq!(Num(1e-7).to_string(), "1e-7");
        assert_eq!(Num(2.0).to_string(), "2");
    }
}
