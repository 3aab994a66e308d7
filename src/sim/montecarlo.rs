//! Seeded trials and the parallel Monte Carlo runner.
//!
//! # Seeding
//!
//! Every random draw of trial `i` under base seed `s` comes from ChaCha8 keyed by
//! `ChaCha8Rng::seed_from_u64(s)` on the cipher's stream `i` (ChaCha's 64-bit stream id, so
//! trials never share a keystream). Inside a trial each purpose has its own sub-stream, a
//! disjoint block of 2⁶⁴ words of that keystream: gyro constants, triad constants,
//! accelerometer biases, accelerometer scale factors, gyro noise, array noise, triad noise and
//! one for the caller ([`Trial::user_rng`]). A trial's draws therefore depend only on
//! `(s, i)` — not on the number of trials, the thread count or the order in which trials run
//! — and switching one error source off (or adding a triad) leaves the draws of the others
//! unchanged, so sweeps see common random numbers.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};

/// The purpose of a random sub-stream within a trial.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Substream {
    GyroConstants = 0,
    TriadConstants = 1,
    ArrayBias = 2,
    ArrayScaleFactor = 3,
    GyroNoise = 4,
    ArrayNoise = 5,
    TriadNoise = 6,
    User = 7,
    CalibrationTruth = 8,
    CalibrationNoise = 9,
}

/// One Monte Carlo trial: the base seed and the trial index, from which all its random draws
/// derive (module docs, *Seeding*). A single simulation run is trial 0 of its seed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Trial {
    base_seed: u64,
    index: u64,
}

impl Trial {
    /// Trial `index` under `base_seed`.
    pub const fn new(base_seed: u64, index: u64) -> Self {
        Self { base_seed, index }
    }

    /// The base seed.
    pub const fn base_seed(&self) -> u64 {
        self.base_seed
    }

    /// The trial index.
    pub const fn index(&self) -> u64 {
        self.index
    }

    /// The generator of one of the trial's sub-streams.
    pub(crate) fn rng(&self, substream: Substream) -> ChaCha8Rng {
        let mut rng = ChaCha8Rng::seed_from_u64(self.base_seed);
        rng.set_stream(self.index);
        rng.set_word_pos((substream as u128) << 64);
        rng
    }

    /// A generator for the caller's own draws in this trial (e.g. a random lever arm),
    /// independent of every draw the simulator makes. Derive further generators from it
    /// (`ChaCha8Rng::from_rng(&mut rng)`) when one is not enough.
    pub fn user_rng(&self) -> ChaCha8Rng {
        self.rng(Substream::User)
    }
}

/// A seeded, parallel Monte Carlo over `trials` trials `Trial::new(base_seed, i)`,
/// `i = 0 … trials − 1`.
///
/// Trials run on the current rayon thread pool (install a pool to choose the thread count).
/// Results are bit-identical whatever the thread count: each trial's draws depend only on
/// `(base_seed, i)`, [`MonteCarlo::map`] returns results in trial order, and
/// [`MonteCarlo::map_reduce`] combines them in a fixed order.
///
/// ```
/// use leverarm::sim::MonteCarlo;
/// use rand::Rng;
///
/// let mc = MonteCarlo::new(7, 100);
/// // the mean of one uniform draw per trial
/// let sum = mc.map_reduce(|trial| trial.user_rng().random::<f64>(), || 0.0, |a, b| a + b);
/// assert!((sum / 100.0 - 0.5).abs() < 0.15);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MonteCarlo {
    base_seed: u64,
    trials: usize,
}

impl MonteCarlo {
    /// Trials per block of [`MonteCarlo::map_reduce`]: each block is reduced in trial order,
    /// then the blocks in block order, so the grouping never depends on the thread count.
    pub const BLOCK_TRIALS: usize = 16;

    /// `trials` trials under `base_seed`.
    pub const fn new(base_seed: u64, trials: usize) -> Self {
        Self { base_seed, trials }
    }

    /// The base seed.
    pub const fn base_seed(&self) -> u64 {
        self.base_seed
    }

    /// The number of trials.
    pub const fn trials(&self) -> usize {
        self.trials
    }

    /// Trial `index`.
    pub const fn trial(&self, index: usize) -> Trial {
        Trial::new(self.base_seed, index as u64)
    }

    /// Run `f` on every trial in parallel; the results in trial order.
    pub fn map<T, F>(&self, f: F) -> Vec<T>
    where
        T: Send,
        F: Fn(Trial) -> T + Sync,
    {
        self.map_with_progress(f, |_, _| {})
    }

    /// As [`MonteCarlo::map`], calling `progress(done, total)` after each trial completes
    /// (from whichever thread ran it; `done` counts up to `total` = the number of trials).
    /// A command line drives a progress bar from it.
    pub fn map_with_progress<T, F, P>(&self, f: F, progress: P) -> Vec<T>
    where
        T: Send,
        F: Fn(Trial) -> T + Sync,
        P: Fn(usize, usize) + Sync,
    {
        self.map_range_with_progress(0..self.trials, f, progress)
    }

    /// Map every trial with `f` and combine the results with `reduce`, starting from
    /// `identity()`; 0 trials give `identity()`.
    ///
    /// `reduce` should be associative with `identity()` as its neutral element (a sum, a
    /// running-moments merge); the grouping is fixed (blocks of
    /// [`MonteCarlo::BLOCK_TRIALS`] consecutive trials, each folded in order, then the blocks
    /// folded in order), so even a floating-point sum is bit-identical for any thread count.
    /// It is [`MonteCarlo::map_reduce_blocks`] over every block followed by
    /// [`MonteCarlo::fold_blocks`].
    pub fn map_reduce<T, F, I, R>(&self, f: F, identity: I, reduce: R) -> T
    where
        T: Send,
        F: Fn(Trial) -> T + Sync,
        I: Fn() -> T + Sync,
        R: Fn(T, T) -> T + Sync,
    {
        self.map_reduce_with_progress(f, identity, reduce, |_, _| {})
    }

    /// As [`MonteCarlo::map_reduce`], with the progress callback of
    /// [`MonteCarlo::map_with_progress`].
    pub fn map_reduce_with_progress<T, F, I, R, P>(
        &self,
        f: F,
        identity: I,
        reduce: R,
        progress: P,
    ) -> T
    where
        T: Send,
        F: Fn(Trial) -> T + Sync,
        I: Fn() -> T + Sync,
        R: Fn(T, T) -> T + Sync,
        P: Fn(usize, usize) + Sync,
    {
        let blocks = self.map_reduce_blocks(0..self.blocks(), f, &identity, &reduce, progress);
        Self::fold_blocks(blocks, identity, reduce)
    }

    /// The number of blocks of [`MonteCarlo::map_reduce`]: `⌈trials / BLOCK_TRIALS⌉`.
    pub const fn blocks(&self) -> usize {
        self.trials.div_ceil(Self::BLOCK_TRIALS)
    }

    /// The trials of block `block`: `16 b .. min(16 (b + 1), trials)`.
    pub fn block_trials(&self, block: usize) -> core::ops::Range<usize> {
        let start = (block * Self::BLOCK_TRIALS).min(self.trials);
        start..((block + 1) * Self::BLOCK_TRIALS).min(self.trials)
    }

    /// The first half of [`MonteCarlo::map_reduce`] for the blocks `blocks` only: each block's
    /// trials mapped with `f` and folded in trial order from `identity()` with `reduce`; the
    /// block accumulators in block order. `progress(done, total)` as in
    /// [`MonteCarlo::map_with_progress`], `total` = the trials of these blocks.
    ///
    /// Folding the accumulators of all blocks, in order, with [`MonteCarlo::fold_blocks`] is
    /// [`MonteCarlo::map_reduce`] bit for bit, however the blocks were split into calls (or
    /// processes: the shards of `docs/scale-out.md`).
    ///
    /// # Panics
    /// When `blocks` reaches beyond [`MonteCarlo::blocks`].
    pub fn map_reduce_blocks<T, F, I, R, P>(
        &self,
        blocks: core::ops::Range<usize>,
        f: F,
        identity: I,
        reduce: R,
        progress: P,
    ) -> Vec<T>
    where
        T: Send,
        F: Fn(Trial) -> T + Sync,
        I: Fn() -> T + Sync,
        R: Fn(T, T) -> T + Sync,
        P: Fn(usize, usize) + Sync,
    {
        assert!(
            blocks.end <= self.blocks(),
            "blocks {blocks:?} of {}",
            self.blocks()
        );
        let done = AtomicUsize::new(0);
        let total = blocks.clone().map(|b| self.block_trials(b).len()).sum();
        blocks
            .into_par_iter()
            .map(|b| {
                let mut acc = identity();
                for i in self.block_trials(b) {
                    acc = reduce(acc, f(self.trial(i)));
                    progress(done.fetch_add(1, Ordering::Relaxed) + 1, total);
                }
                acc
            })
            .collect()
    }

    /// The second half of [`MonteCarlo::map_reduce`]: the block accumulators folded left to
    /// right from `identity()` with `reduce`.
    pub fn fold_blocks<T, I, R>(blocks: impl IntoIterator<Item = T>, identity: I, reduce: R) -> T
    where
        I: Fn() -> T,
        R: Fn(T, T) -> T,
    {
        blocks.into_iter().fold(identity(), reduce)
    }

    /// As [`MonteCarlo::map_with_progress`] for the trials of `range` only: the results in
    /// trial order, so the ranges of a split concatenated are [`MonteCarlo::map`].
    ///
    /// # Panics
    /// When `range` reaches beyond the trials.
    pub fn map_range_with_progress<T, F, P>(
        &self,
        range: core::ops::Range<usize>,
        f: F,
        progress: P,
    ) -> Vec<T>
    where
        T: Send,
        F: Fn(Trial) -> T + Sync,
        P: Fn(usize, usize) + Sync,
    {
        assert!(
            range.end <= self.trials,
            "trials {range:?} of {}",
            self.trials
        );
        let done = AtomicUsize::new(0);
        let total = range.len();
        range
            .into_par_iter()
            .map(|i| {
                let r = f(self.trial(i));
                progress(done.fetch_add(1, Ordering::Relaxed) + 1, total);
                r
            })
            .collect()
    }
}

impl MonteCarlo {
    /// Fold the trials of `range` into accumulators: blocks of 1024 consecutive trials, each
    /// folded in trial order from `identity()` with `fold`, then the blocks combined in block
    /// order with `merge`; `progress(done, total)` as in [`MonteCarlo::map_with_progress`],
    /// `total = range.len()`. The grouping is fixed, so the result is bit-identical for any
    /// thread count; an accumulator whose `merge` is exact ([`crate::sim::ExactSum`]) gives
    /// the same bits for any split of the trials into ranges (shards, `docs/scale-out.md`).
    /// Unlike [`MonteCarlo::map_reduce`], a trial adds to a running accumulator instead of
    /// making one of its own.
    ///
    /// # Panics
    /// When `range` reaches beyond the trials.
    pub fn fold_range_with_progress<A, I, F, R, P>(
        &self,
        range: core::ops::Range<usize>,
        identity: I,
        fold: F,
        merge: R,
        progress: P,
    ) -> A
    where
        A: Send,
        I: Fn() -> A + Sync,
        F: Fn(&mut A, Trial) + Sync,
        R: Fn(A, A) -> A + Sync,
        P: Fn(usize, usize) + Sync,
    {
        assert!(
            range.end <= self.trials,
            "trials {range:?} of {}",
            self.trials
        );
        let done = AtomicUsize::new(0);
        let start = range.start;
        let total = range.len();
        let blocks = total.div_ceil(FOLD_BLOCK);
        let partial: Vec<A> = (0..blocks)
            .into_par_iter()
            .map(|b| {
                let end = ((b + 1) * FOLD_BLOCK).min(total);
                let mut acc = identity();
                for i in b * FOLD_BLOCK..end {
                    fold(&mut acc, self.trial(start + i));
                    progress(done.fetch_add(1, Ordering::Relaxed) + 1, total);
                }
                acc
            })
            .collect();
        partial.into_iter().fold(identity(), &merge)
    }
}

/// Trials per block of [`MonteCarlo::fold_range_with_progress`].
const FOLD_BLOCK: usize = 1024;

/// A running mean square `Σ e² / n` of errors over samples and trials, to merge across
/// Monte Carlo trials ([`MonteCarlo::map_reduce`]) in a fixed order: the sums are plain
/// `f64` additions, so a fixed merge order gives bit-identical results.
///
/// ```
/// use leverarm::sim::MeanSquare;
///
/// let mut a = MeanSquare::default();
/// a.add(3.0);
/// let mut b = MeanSquare::default();
/// b.add(-4.0);
/// let m = MeanSquare::merge(a, b);
/// assert_eq!(m.count(), 2.0);
/// assert_eq!(m.mean_square(), 12.5);
/// assert_eq!(MeanSquare::default().rms().is_nan(), true);
/// ```
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct MeanSquare {
    n: f64,
    sum: f64,
}

impl MeanSquare {
    /// Add one error.
    pub fn add(&mut self, e: f64) {
        self.n += 1.0;
        self.sum += e * e;
    }

    /// The merge of two partial accumulators (`a` first).
    pub fn merge(a: Self, b: Self) -> Self {
        Self {
            n: a.n + b.n,
            sum: a.sum + b.sum,
        }
    }

    /// The accumulator of `count` errors whose squares sum to `sum_of_squares`: the inverse of
    /// [`MeanSquare::count`] and [`MeanSquare::sum_of_squares`], so an accumulator written out
    /// exactly (a shard's partial result, `docs/scale-out.md`) is read back bit for bit.
    pub const fn from_parts(count: f64, sum_of_squares: f64) -> Self {
        Self {
            n: count,
            sum: sum_of_squares,
        }
    }

    /// Number of errors added.
    pub fn count(&self) -> f64 {
        self.n
    }

    /// `Σ e²`.
    pub fn sum_of_squares(&self) -> f64 {
        self.sum
    }

    /// `Σ e² / n`; NaN when empty.
    pub fn mean_square(&self) -> f64 {
        if self.n > 0.0 {
            self.sum / self.n
        } else {
            f64::NAN
        }
    }

    /// The root mean square `√(Σ e² / n)`; NaN when empty.
    pub fn rms(&self) -> f64 {
        self.mean_square().sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    #[test]
    fn substreams_are_distinct_and_reproducible() {
        let t = Trial::new(1, 2);
        let draw = |s: Substream| t.rng(s).random::<u64>();
        let all = [
            Substream::GyroConstants,
            Substream::TriadConstants,
            Substream::ArrayBias,
            Substream::ArrayScaleFactor,
            Substream::GyroNoise,
            Substream::ArrayNoise,
            Substream::TriadNoise,
            Substream::User,
        ];
        let v: Vec<u64> = all.iter().map(|&s| draw(s)).collect();
        for i in 0..v.len() {
            for j in 0..i {
                assert_ne!(v[i], v[j]);
            }
        }
        assert_eq!(draw(Substream::ArrayBias), v[2]);
        assert_ne!(
            Trial::new(1, 3).rng(Substream::ArrayBias).random::<u64>(),
            v[2]
        );
        assert_ne!(
            Trial::new(2, 2).rng(Substream::ArrayBias).random::<u64>(),
            v[2]
        );
    }

    #[test]
    fn map_keeps_trial_order_and_progress_counts() {
        let mc = MonteCarlo::new(3, 37);
        let calls = AtomicUsize::new(0);
        let out = mc.map_with_progress(
            |t| t.index(),
            |done, total| {
                assert!(done >= 1 && done <= total && total == 37);
                calls.fetch_add(1, Ordering::Relaxed);
            },
        );
        assert_eq!(out, (0..37).collect::<Vec<u64>>());
        assert_eq!(calls.load(Ordering::Relaxed), 37);
        assert_eq!(mc.map_reduce(|t| t.index(), || 0, |a, b| a + b), 666);
        assert_eq!(
            MonteCarlo::new(3, 0).map_reduce(|_| 1, || 5, |a, b| a + b),
            5
        );
        let sum = |r: core::ops::Range<usize>| {
            mc.fold_range_with_progress(r, || 0, |a, t| *a += t.index(), |a, b| a + b, |_, _| {})
        };
        assert_eq!(sum(0..20) + sum(20..37), 666);
        assert_eq!(sum(5..5), 0);
        let big = MonteCarlo::new(3, 5000);
        let order = big.fold_range_with_progress(
            0..5000,
            Vec::new,
            |v, t| v.push(t.index()),
            |mut a, b| {
                a.extend(b);
                a
            },
            |_, _| {},
        );
        assert_eq!(order, (0..5000).collect::<Vec<u64>>());
    }

    #[test]
    fn blocks_split_anyhow_fold_to_map_reduce_bit_for_bit() {
        // a floating-point sum whose value depends on the grouping
        let draw = |t: Trial| t.user_rng().random::<f64>() * 10f64.powi((t.index() % 17) as i32);
        for trials in [0, 1, 15, 16, 17, 100, 203] {
            let mc = MonteCarlo::new(11, trials);
            assert_eq!(mc.blocks(), trials.div_ceil(16));
            let whole = mc.map_reduce(draw, || 0.0, |a, b| a + b);
            let blocks = mc.blocks();
            for cuts in [
                vec![],
                vec![blocks / 2],
                vec![1.min(blocks), blocks / 3, blocks],
            ] {
                let mut acc = Vec::new();
                let mut start = 0;
                for end in cuts.into_iter().chain([blocks]) {
                    let end = end.max(start);
                    acc.extend(mc.map_reduce_blocks(
                        start..end,
                        draw,
                        || 0.0,
                        |a, b| a + b,
                        |_, _| {},
                    ));
                    start = end;
                }
                assert_eq!(acc.len(), blocks);
                let folded = MonteCarlo::fold_blocks(acc, || 0.0, |a, b| a + b);
                assert_eq!(folded.to_bits(), whole.to_bits(), "{trials} trials");
            }
            let covered: usize = (0..blocks).map(|b| mc.block_trials(b).len()).sum();
            assert_eq!(covered, trials);
            let values = mc.map(draw);
            let mut split = mc.map_range_with_progress(0..trials / 3, draw, |_, _| {});
            split.extend(mc.map_range_with_progress(trials / 3..trials, draw, |_, _| {}));
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&split), bits(&values));
        }
        let m = MeanSquare::from_parts(3.0, 14.0);
        assert_eq!((m.count(), m.sum_of_squares()), (3.0, 14.0));
    }

    #[test]
    fn mean_square_merges_in_order() {
        let mut a = MeanSquare::default();
        for e in [1.0, -2.0] {
            a.add(e);
        }
        let mut b = MeanSquare::default();
        b.add(3.0);
        let m = MeanSquare::merge(a, b);
        assert_eq!((m.count(), m.sum_of_squares()), (3.0, 14.0));
        assert_eq!(m.mean_square(), 14.0 / 3.0);
        assert_eq!(m.rms(), (14.0f64 / 3.0).sqrt());
        assert!(MeanSquare::default().mean_square().is_nan());
    }
}
