//! A tiny seeded generator for the placement's multi-start: SplitMix64 (Steele, Lea & Flood
//! 2014, the seeding generator of the xoshiro family), so that design time needs no `rand`
//! crate. Every start draws from its own stream, derived from the problem's seed and the
//! start's index, so a start's result does not depend on how many starts ran before it.

use nalgebra::Vector3;

/// SplitMix64: a 64-bit state advanced by the golden-ratio increment and finalised by a
/// variant of MurmurHash3's mixer. Passes BigCrush; plenty for drawing start points.
#[derive(Debug, Clone)]
pub(crate) struct SplitMix64 {
    state: u64,
}

const GOLDEN_GAMMA: u64 = 0x9E37_79B9_7F4A_7C15;

fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl SplitMix64 {
    /// The generator with the given seed (its first output is `mix(seed + γ)`).
    pub(crate) fn new(seed: u64) -> Self {
        Self { state: seed }
    }

    /// The stream of start `index` of a run seeded with `seed`: the seed and the index are
    /// both mixed, so neighbouring seeds and neighbouring starts give unrelated streams.
    pub(crate) fn for_start(seed: u64, index: u64) -> Self {
        Self::new(mix(
            seed ^ mix(index.wrapping_add(1).wrapping_mul(GOLDEN_GAMMA))
        ))
    }

    /// The next 64 random bits.
    pub(crate) fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(GOLDEN_GAMMA);
        mix(self.state)
    }

    /// Uniform in `[0, 1)`, 53 random bits.
    pub(crate) fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform in `[lo, hi)`.
    pub(crate) fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }

    /// Uniform integer in `0..n` (`n > 0`), by rejection so that it is unbiased.
    pub(crate) fn below(&mut self, n: usize) -> usize {
        let n = n as u64;
        let zone = u64::MAX - u64::MAX % n;
        loop {
            let x = self.next_u64();
            if x < zone {
                return (x % n) as usize;
            }
        }
    }

    /// A point uniform in the unit ball (by rejection from the cube).
    pub(crate) fn in_unit_ball(&mut self) -> Vector3<f64> {
        loop {
            let v = Vector3::new(
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
            );
            if v.norm_squared() <= 1.0 {
                return v;
            }
        }
    }

    /// A direction uniform on the unit sphere.
    pub(crate) fn unit_vector(&mut self) -> Vector3<f64> {
        loop {
            let v = self.in_unit_ball();
            let n = v.norm();
            if n > 1e-3 {
                return v / n;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reference_outputs() {
        // the published SplitMix64 sequence for seed 1234567
        let mut g = SplitMix64::new(1_234_567);
        let want = [
            6_457_827_717_110_365_317u64,
            3_203_168_211_198_807_973,
            9_817_491_932_198_370_423,
            4_593_380_528_125_082_431,
            16_408_922_859_458_223_821,
        ];
        for w in want {
            assert_eq!(g.next_u64(), w);
        }
    }

    #[test]
    fn draws_are_in_range_and_streams_differ() {
        let mut g = SplitMix64::for_start(7, 0);
        for _ in 0..1000 {
            let u = g.uniform();
            assert!((0.0..1.0).contains(&u));
            assert!(g.below(5) < 5);
            assert!((g.unit_vector().norm() - 1.0).abs() < 1e-12);
            assert!(g.in_unit_ball().norm() <= 1.0);
        }
        let a = SplitMix64::for_start(7, 0).next_u64();
        let b = SplitMix64::for_start(7, 1).next_u64();
        let c = SplitMix64::for_start(8, 0).next_u64();
        assert!(a != b && a != c && b != c);
    }
}
