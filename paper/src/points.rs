//! The Monte Carlo points of one reproduction ([`Points`]), run in one of three ways: whole,
//! as one shard's share (`--shard K/N`), or folded from the shards' partial results
//! (`leverarm-paper merge`); `docs/scale-out.md`, *The paper reproduction*.
//!
//! A point is one call of the Monte Carlo runner: a reduction
//! ([`leverarm::sim::MonteCarlo::map_reduce`], folded in blocks of
//! [`MonteCarlo::BLOCK_TRIALS`] trials) or per-trial values
//! ([`leverarm::sim::MonteCarlo::map`]). A shard holds whole blocks, the same ones at every
//! point, and records each block's accumulator (or each trial's value) exactly, as the bits
//! of its `f64`s ([`Bits`]); the merge folds the blocks of all shards left to right from the
//! identity, which is what the whole run does, so every output keeps its bits. No point's
//! parameters depend on another point's result (they all follow from the settings), so a
//! shard knows every point it runs; each is recorded under its key, in the order the
//! reproduction runs them, and the merge refuses parts whose points differ from its own.

use crate::common::Squares;
use crate::{PaperError, Settings};
use leverarm::sim::{MeanSquare, MonteCarlo, Trial};
use leverarm_tools::shard::Shard;
use serde::{Deserialize, Serialize};
use std::cell::RefCell;
use std::collections::VecDeque;
use std::ops::Range;
use std::path::PathBuf;

/// A value written to a partial result exactly: the bits of its `f64`s in a fixed order.
pub trait Bits: Sized {
    /// Append the bits of `self`.
    fn put(&self, out: &mut Vec<u64>);
    /// Read one value back from the front of `bits`; `None` when they run out.
    fn take(bits: &mut std::slice::Iter<'_, u64>) -> Option<Self>;
}

impl Bits for f64 {
    fn put(&self, out: &mut Vec<u64>) {
        out.push(self.to_bits());
    }
    fn take(bits: &mut std::slice::Iter<'_, u64>) -> Option<Self> {
        bits.next().map(|b| f64::from_bits(*b))
    }
}

impl Bits for MeanSquare {
    fn put(&self, out: &mut Vec<u64>) {
        self.count().put(out);
        self.sum_of_squares().put(out);
    }
    fn take(bits: &mut std::slice::Iter<'_, u64>) -> Option<Self> {
        Some(MeanSquare::from_parts(f64::take(bits)?, f64::take(bits)?))
    }
}

/// Its three mean squares, then its two checks.
impl Bits for Squares {
    fn put(&self, out: &mut Vec<u64>) {
        self.diff.put(out);
        self.config1.put(out);
        self.config2.put(out);
        self.closed_form_deviation.put(out);
        self.gyro_mismatch.put(out);
    }
    fn take(bits: &mut std::slice::Iter<'_, u64>) -> Option<Self> {
        Some(Squares {
            diff: MeanSquare::take(bits)?,
            config1: MeanSquare::take(bits)?,
            config2: MeanSquare::take(bits)?,
            closed_form_deviation: f64::take(bits)?,
            gyro_mismatch: f64::take(bits)?,
        })
    }
}

impl<A: Bits, B: Bits> Bits for (A, B) {
    fn put(&self, out: &mut Vec<u64>) {
        self.0.put(out);
        self.1.put(out);
    }
    fn take(bits: &mut std::slice::Iter<'_, u64>) -> Option<Self> {
        Some((A::take(bits)?, B::take(bits)?))
    }
}

impl<T: Bits> Bits for [T; 2] {
    fn put(&self, out: &mut Vec<u64>) {
        self[0].put(out);
        self[1].put(out);
    }
    fn take(bits: &mut std::slice::Iter<'_, u64>) -> Option<Self> {
        Some([T::take(bits)?, T::take(bits)?])
    }
}

/// Its length, then its elements.
impl<T: Bits> Bits for Vec<T> {
    fn put(&self, out: &mut Vec<u64>) {
        out.push(self.len() as u64);
        for x in self {
            x.put(out);
        }
    }
    fn take(bits: &mut std::slice::Iter<'_, u64>) -> Option<Self> {
        let n = usize::try_from(*bits.next()?).ok()?;
        // no more elements than bits left: a malformed length cannot allocate much
        let mut v = Vec::with_capacity(n.min(bits.len()));
        for _ in 0..n {
            v.push(T::take(bits)?);
        }
        Some(v)
    }
}

/// What a point records per entry.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Per {
    /// A block's accumulator ([`MonteCarlo::map_reduce_blocks`]).
    Block,
    /// A trial's value ([`MonteCarlo::map_range_with_progress`]).
    Trial,
}

/// One point in a partial result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PointPart {
    /// The point's key (`ramps.low_dynamic`, `fig8.vibration`, ...).
    pub key: String,
    /// Whether `values` holds block accumulators or trial values.
    pub per: Per,
    /// One entry per block or trial of the shard, in order: the bits of its `f64`s
    /// ([`Bits`]).
    pub values: Vec<Vec<u64>>,
}

/// The `result` of a `paper` partial result: the shard's trials and its points.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PartResult {
    /// The trials the shard ran (whole blocks; the last may be short).
    pub trials: Range<usize>,
    /// Every Monte Carlo point of the reproduction, in the order it runs them.
    pub points: Vec<PointPart>,
}

/// The blocks of shard `shard` of a run of `trials` trials: its share of the blocks of
/// [`MonteCarlo::map_reduce`] ([`Shard::range`] over the blocks).
pub fn shard_blocks(trials: usize, shard: Shard) -> Range<usize> {
    shard.range(MonteCarlo::new(0, trials).blocks())
}

/// The trials of `blocks` in a run of `trials` trials.
pub fn block_range_trials(trials: usize, blocks: &Range<usize>) -> Range<usize> {
    let at = |b: usize| (b * MonteCarlo::BLOCK_TRIALS).min(trials);
    at(blocks.start)..at(blocks.end)
}

/// One point of a merge: its key, kind, and each part's entries with the file they came from.
#[derive(Debug)]
struct Merged {
    key: String,
    per: Per,
    parts: Vec<(PathBuf, Vec<Vec<u64>>)>,
}

#[derive(Debug)]
enum Mode {
    /// Every trial of every point.
    Whole,
    /// The blocks of one shard, recorded.
    Shard {
        blocks: Range<usize>,
        recorded: RefCell<Vec<PointPart>>,
    },
    /// The points read from the parts, in order, taken as the reproduction reaches them.
    Merge { points: RefCell<VecDeque<Merged>> },
}

/// The Monte Carlo points of one reproduction (module docs).
#[derive(Debug)]
pub struct Points {
    mc: MonteCarlo,
    mode: Mode,
}

impl Points {
    /// Every point computed whole.
    pub fn whole(settings: &Settings) -> Self {
        Self {
            mc: MonteCarlo::new(settings.seed, settings.trials),
            mode: Mode::Whole,
        }
    }

    /// Shard `shard`'s blocks of every point, recorded for [`Points::into_part`].
    pub fn shard(settings: &Settings, shard: Shard) -> Self {
        Self {
            mc: MonteCarlo::new(settings.seed, settings.trials),
            mode: Mode::Shard {
                blocks: shard_blocks(settings.trials, shard),
                recorded: RefCell::new(Vec::new()),
            },
        }
    }

    /// The points of the parts `parts` (every shard of this run, in shard order, each with
    /// its file), checked: each holds the trials its shard should, and the same points as the
    /// first.
    ///
    /// # Errors
    /// [`PaperError::compute`] naming the file whose trials or points differ.
    pub fn merged(
        settings: &Settings,
        parts: Vec<(PathBuf, PartResult)>,
    ) -> Result<Self, PaperError> {
        let count = parts.len();
        let mut points: Vec<Merged> = Vec::new();
        for (k, (path, part)) in parts.into_iter().enumerate() {
            let file = path.display().to_string();
            let bad = |what: String| PaperError::compute(format!("merge: `{file}`: {what}"));
            let shard = Shard {
                index: k + 1,
                count,
            };
            let want = block_range_trials(settings.trials, &shard_blocks(settings.trials, shard));
            if part.trials != want {
                return Err(bad(format!(
                    "it holds trials {:?}, shard {shard} of this run holds {want:?}",
                    part.trials
                )));
            }
            if k == 0 {
                points = part
                    .points
                    .iter()
                    .map(|p| Merged {
                        key: p.key.clone(),
                        per: p.per,
                        parts: Vec::new(),
                    })
                    .collect();
            } else if part.points.len() != points.len() {
                return Err(bad(format!(
                    "it has {} Monte Carlo points, the first part {}",
                    part.points.len(),
                    points.len()
                )));
            }
            for (m, p) in points.iter_mut().zip(part.points) {
                if p.key != m.key || p.per != m.per {
                    return Err(bad(format!(
                        "its point `{}` is not the first part's `{}`",
                        p.key, m.key
                    )));
                }
                m.parts.push((path.clone(), p.values));
            }
        }
        Ok(Self {
            mc: MonteCarlo::new(settings.seed, settings.trials),
            mode: Mode::Merge {
                points: RefCell::new(points.into()),
            },
        })
    }

    /// The trials this process runs per point.
    pub fn trials_run(&self) -> usize {
        match &self.mode {
            Mode::Whole => self.mc.trials(),
            Mode::Shard { blocks, .. } => block_range_trials(self.mc.trials(), blocks).len(),
            Mode::Merge { .. } => 0,
        }
    }

    /// The point `key` of `per`, taken from a merge's parts: checked against the key the
    /// reproduction expects here.
    fn next_merged(
        &self,
        points: &RefCell<VecDeque<Merged>>,
        key: &str,
        per: Per,
    ) -> Result<Merged, PaperError> {
        let next = points.borrow_mut().pop_front();
        match next {
            Some(m) if m.key == key && m.per == per => Ok(m),
            Some(m) => Err(PaperError::compute(format!(
                "merge: the parts' next Monte Carlo point is `{}`, this reproduction's is \
                 `{key}` (parts of another version)",
                m.key
            ))),
            None => Err(PaperError::compute(format!(
                "merge: the parts lack the Monte Carlo point `{key}` (parts of another version)"
            ))),
        }
    }

    /// The point `key`: `f` mapped over the trials and folded as
    /// [`MonteCarlo::map_reduce_with_progress`] does. `None` in a shard, which records its
    /// blocks instead.
    ///
    /// # Errors
    /// In a merge, a part whose entries for `key` are malformed, or whose next point is not
    /// `key`.
    pub fn map_reduce<T, F, I, R>(
        &self,
        key: &str,
        f: F,
        identity: I,
        reduce: R,
    ) -> Result<Option<T>, PaperError>
    where
        T: Bits + Send,
        F: Fn(Trial) -> T + Sync,
        I: Fn() -> T + Sync,
        R: Fn(T, T) -> T + Sync,
    {
        let none = |_: usize, _: usize| {};
        match &self.mode {
            Mode::Whole => Ok(Some(
                self.mc.map_reduce_with_progress(f, identity, reduce, none),
            )),
            Mode::Shard { blocks, recorded } => {
                let acc = self
                    .mc
                    .map_reduce_blocks(blocks.clone(), f, identity, reduce, none);
                recorded.borrow_mut().push(PointPart {
                    key: key.to_owned(),
                    per: Per::Block,
                    values: acc.iter().map(encode).collect(),
                });
                Ok(None)
            }
            Mode::Merge { points } => {
                let m = self.next_merged(points, key, Per::Block)?;
                let mut blocks = Vec::with_capacity(self.mc.blocks());
                for (path, values) in &m.parts {
                    for (j, v) in values.iter().enumerate() {
                        blocks
                            .push(decode::<T>(v).ok_or_else(|| malformed(path, key, "block", j))?);
                    }
                }
                if blocks.len() != self.mc.blocks() {
                    return Err(PaperError::compute(format!(
                        "merge: the parts hold {} blocks of `{key}`, the run has {}",
                        blocks.len(),
                        self.mc.blocks()
                    )));
                }
                Ok(Some(MonteCarlo::fold_blocks(blocks, identity, reduce)))
            }
        }
    }

    /// The point `key`: `f`'s value at every trial, in trial order, as [`MonteCarlo::map`].
    /// `None` in a shard, which records its trials' values instead.
    ///
    /// # Errors
    /// As [`Points::map_reduce`].
    pub fn map<T, F>(&self, key: &str, f: F) -> Result<Option<Vec<T>>, PaperError>
    where
        T: Bits + Send,
        F: Fn(Trial) -> T + Sync,
    {
        let none = |_: usize, _: usize| {};
        match &self.mode {
            Mode::Whole => Ok(Some(self.mc.map(f))),
            Mode::Shard { blocks, recorded } => {
                let range = block_range_trials(self.mc.trials(), blocks);
                let values = self.mc.map_range_with_progress(range, f, none);
                recorded.borrow_mut().push(PointPart {
                    key: key.to_owned(),
                    per: Per::Trial,
                    values: values.iter().map(encode).collect(),
                });
                Ok(None)
            }
            Mode::Merge { points } => {
                let m = self.next_merged(points, key, Per::Trial)?;
                let mut out = Vec::with_capacity(self.mc.trials());
                for (path, values) in &m.parts {
                    for (j, v) in values.iter().enumerate() {
                        out.push(decode::<T>(v).ok_or_else(|| malformed(path, key, "trial", j))?);
                    }
                }
                if out.len() != self.mc.trials() {
                    return Err(PaperError::compute(format!(
                        "merge: the parts hold {} trials of `{key}`, the run has {}",
                        out.len(),
                        self.mc.trials()
                    )));
                }
                Ok(Some(out))
            }
        }
    }

    /// A shard's partial result: its trials and every point it recorded; `None` for a whole
    /// run or a merge.
    pub fn into_part(self) -> Option<PartResult> {
        match self.mode {
            Mode::Shard { blocks, recorded } => Some(PartResult {
                trials: block_range_trials(self.mc.trials(), &blocks),
                points: recorded.into_inner(),
            }),
            _ => None,
        }
    }

    /// In a merge, check that the reproduction used every point of the parts.
    ///
    /// # Errors
    /// [`PaperError::compute`] naming the first point left over.
    pub fn finish(&self) -> Result<(), PaperError> {
        if let Mode::Merge { points } = &self.mode
            && let Some(m) = points.borrow().front()
        {
            return Err(PaperError::compute(format!(
                "merge: the parts hold the Monte Carlo point `{}`, which this reproduction \
                 does not run (parts of another version)",
                m.key
            )));
        }
        Ok(())
    }
}

fn encode<T: Bits>(x: &T) -> Vec<u64> {
    let mut v = Vec::new();
    x.put(&mut v);
    v
}

/// The value of `bits`, which it must use up.
fn decode<T: Bits>(bits: &[u64]) -> Option<T> {
    let mut it = bits.iter();
    let x = T::take(&mut it)?;
    it.next().is_none().then_some(x)
}

fn malformed(path: &std::path::Path, key: &str, what: &str, j: usize) -> PaperError {
    PaperError::compute(format!(
        "merge: `{}`: {what} {j} of the point `{key}` is malformed",
        path.display()
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bits_round_trip_exactly() {
        let mut m = MeanSquare::default();
        m.add(0.1);
        m.add(-3e-300);
        let v = vec![(m, [m, MeanSquare::default()]); 3];
        let x: (Vec<(MeanSquare, [MeanSquare; 2])>, f64) = (v, f64::NAN);
        let bits = encode(&x);
        let back: (Vec<(MeanSquare, [MeanSquare; 2])>, f64) = decode(&bits).unwrap();
        assert_eq!(back.0, x.0);
        assert_eq!(back.1.to_bits(), x.1.to_bits());
        assert!(decode::<(f64, f64)>(&bits[..1]).is_none());
        assert!(decode::<f64>(&[1, 2]).is_none());
        assert!(decode::<Vec<f64>>(&[u64::MAX, 1]).is_none());
    }

    #[test]
    fn shards_hold_whole_blocks_and_cover_the_trials() {
        for (trials, n) in [(200, 8), (120, 3), (16, 1), (17, 2)] {
            let mut next = 0;
            for k in 1..=n {
                let r =
                    block_range_trials(trials, &shard_blocks(trials, Shard { index: k, count: n }));
                assert_eq!(r.start, next);
                assert!(r.start.is_multiple_of(16));
                next = r.end;
            }
            assert_eq!(next, trials);
        }
    }
}
