//! Shards and partial results (`docs/scale-out.md`): `--shard K/N` ([`Shard`]) gives a run
//! its share of the trials or starts ([`Shard::range`]); it then writes a [`Partial`], a small
//! self-describing JSON file (which command, its options, the shard, the sufficient
//! statistics), and `leverarm merge` checks that a set of them belongs together
//! ([`check_set`]) before it merges them.

use crate::Error;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::ops::Range;
use std::path::{Path, PathBuf};

/// The `format` of every partial result: the name and its version.
pub const FORMAT: &str = "leverarm-partial/1";

/// The largest partial result [`read_part`] reads, bytes (a part of `montecarlo` is a few
/// tens of kB, of the paper reproduction up to a few MB).
pub const MAX_PART_BYTES: u64 = 64 << 20;

/// The most shards of one run.
pub const MAX_SHARDS: usize = 1_000_000;

/// Shard `index` of `count` (1-based, as `SLURM_ARRAY_TASK_ID` usually is): `--shard K/N`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub struct Shard {
    /// K, in `1..=count`.
    pub index: usize,
    /// N, in `1..=MAX_SHARDS`.
    pub count: usize,
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl Shard {
    /// The clap value parser of `--shard K/N`.
    ///
    /// # Errors
    /// A message naming the form and the range of K and N.
    pub fn parse(s: &str) -> Result<Self, String> {
        let bad = || {
            format!(
                "expected K/N with 1 ≤ K ≤ N ≤ {MAX_SHARDS} (shard K of N, 1-based), got `{}`",
                s.chars().take(40).collect::<String>()
            )
        };
        let (k, n) = s.trim().split_once('/').ok_or_else(bad)?;
        let (Ok(index), Ok(count)) = (k.trim().parse::<usize>(), n.trim().parse::<usize>()) else {
            return Err(bad());
        };
        if index == 0 || index > count || count > MAX_SHARDS {
            return Err(bad());
        }
        Ok(Self { index, count })
    }

    /// The share of `0..total` of this shard: `⌊(K−1)·total/N⌋ .. ⌊K·total/N⌋`. The shards of
    /// one N cover `0..total` once, in order, and differ in length by at most one.
    pub fn range(&self, total: usize) -> Range<usize> {
        let at = |k: usize| ((k as u128 * total as u128) / self.count as u128) as usize;
        at(self.index - 1)..at(self.index)
    }
}

/// A partial result: the envelope every shardable command writes under `--shard`, with its
/// own sufficient statistics in `result`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Partial<T> {
    /// [`FORMAT`].
    pub format: String,
    /// The command that wrote it (`montecarlo`, ...).
    pub command: String,
    /// The options of the run as a JSON object: every option that changes the result
    /// (inputs by content, not by path), none that does not (`--shard`, `--output`).
    pub options: serde_json::Value,
    /// Which shard.
    pub shard: Shard,
    /// The command's sufficient statistics.
    pub result: T,
}

/// Why a file is not a partial result ([`read_part`]); the message follows the file's name.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ReadPartError {
    /// The file cannot be read.
    #[error("cannot be read: {0}")]
    Io(#[from] std::io::Error),
    /// Larger than [`MAX_PART_BYTES`].
    #[error("has {size} bytes, more than a partial result ({MAX_PART_BYTES})")]
    TooLarge {
        /// The file's size, bytes.
        size: u64,
    },
    /// Not the JSON of a whole partial result.
    #[error("is not a whole partial result (an unfinished or killed shard leaves none): {0}")]
    NotWhole(serde_json::Error),
    /// Another `format` than [`FORMAT`].
    #[error("has format `{}`, expected `{FORMAT}`", crate::text::quote(.found))]
    Format {
        /// The file's `format`.
        found: String,
    },
}

/// Read the partial result in `path`: at most [`MAX_PART_BYTES`], the whole file one
/// [`Partial`] of [`FORMAT`]; its result left as JSON for the command's own merge.
///
/// # Errors
/// [`ReadPartError`]: the file unreadable, too large, not a whole partial result, or of
/// another format.
pub fn read_part(path: &Path) -> Result<Partial<serde_json::Value>, ReadPartError> {
    let size = std::fs::metadata(path)?.len();
    if size > MAX_PART_BYTES {
        return Err(ReadPartError::TooLarge { size });
    }
    let text = std::fs::read_to_string(path)?;
    let part: Partial<serde_json::Value> =
        serde_json::from_str(&text).map_err(ReadPartError::NotWhole)?;
    if part.format != FORMAT {
        return Err(ReadPartError::Format { found: part.format });
    }
    Ok(part)
}

/// Check that `parts` (each with the file it came from) are the shards of one run: the same
/// command, options and shard count, every shard exactly once. Returns the parts in shard
/// order.
///
/// # Errors
/// [`Error::Compute`] naming the file at fault and what differs: the command, the first
/// option that differs, the shard count, a shard given twice, the shards missing.
pub fn check_set<T>(mut parts: Vec<(PathBuf, Partial<T>)>) -> Result<Vec<(PathBuf, T)>, Error> {
    let Some((first_path, first)) = parts.first() else {
        return Err(Error::Compute("merge: no partial results given".to_owned()));
    };
    let name = |p: &Path| p.display().to_string();
    for (path, p) in &parts[1..] {
        let differs = |what: String| {
            Error::Compute(format!(
                "merge: `{}` is not a shard of the run of `{}`: {what}",
                name(path),
                name(first_path)
            ))
        };
        if p.command != first.command {
            return Err(differs(format!(
                "it is of `{}`, not `{}`",
                p.command, first.command
            )));
        }
        if let Some(key) = first_difference(&first.options, &p.options) {
            return Err(differs(format!("option `{key}` differs")));
        }
        if p.shard.count != first.shard.count {
            return Err(differs(format!(
                "it is shard {} (of {} shards, not {})",
                p.shard, p.shard.count, first.shard.count
            )));
        }
    }
    parts.sort_by_key(|(_, p)| p.shard.index);
    for pair in parts.windows(2) {
        if pair[0].1.shard.index == pair[1].1.shard.index {
            return Err(Error::Compute(format!(
                "merge: shard {} is given twice, `{}` and `{}`",
                pair[0].1.shard,
                name(&pair[0].0),
                name(&pair[1].0)
            )));
        }
    }
    let count = parts[0].1.shard.count;
    if parts.len() != count {
        let have: Vec<usize> = parts.iter().map(|(_, p)| p.shard.index).collect();
        let missing: Vec<String> = (1..=count)
            .filter(|k| have.binary_search(k).is_err())
            .take(8)
            .map(|k| format!("{k}/{count}"))
            .collect();
        let more = count - parts.len();
        return Err(Error::Compute(format!(
            "merge: {more} of the {count} shards missing: {}{}",
            missing.join(", "),
            if more > missing.len() { ", …" } else { "" }
        )));
    }
    Ok(parts
        .into_iter()
        .map(|(path, p)| (path, p.result))
        .collect())
}

/// The first key (dotted path) at which two option objects differ; `None` when they are
/// equal.
fn first_difference(a: &serde_json::Value, b: &serde_json::Value) -> Option<String> {
    use serde_json::Value;
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            for (k, v) in x {
                match y.get(k) {
                    None => return Some(k.clone()),
                    Some(w) => {
                        if let Some(inner) = first_difference(v, w) {
                            return Some(if inner.is_empty() {
                                k.clone()
                            } else {
                                format!("{k}.{inner}")
                            });
                        }
                    }
                }
            }
            y.keys().find(|k| !x.contains_key(*k)).cloned()
        }
        _ if a == b => None,
        _ => Some(String::new()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parts_are_read_whole_and_of_the_format() {
        let root = tempfile::tempdir().unwrap();
        let part = Partial {
            format: FORMAT.to_owned(),
            command: "montecarlo".to_owned(),
            options: serde_json::json!({"seed": 1}),
            shard: Shard { index: 2, count: 3 },
            result: serde_json::json!([1.5, 2]),
        };
        let text = serde_json::to_string(&part).unwrap();
        let write = |name: &str, body: &str| {
            let p = root.path().join(name);
            std::fs::write(&p, body).unwrap();
            p
        };
        assert_eq!(read_part(&write("whole.json", &text)).unwrap(), part);
        let cut = read_part(&write("cut.json", &text[..text.len() / 2])).unwrap_err();
        assert!(matches!(cut, ReadPartError::NotWhole(_)), "{cut}");
        assert!(
            cut.to_string().starts_with("is not a whole partial result"),
            "{cut}"
        );
        let other = text.replace(FORMAT, "other\\nformat");
        let e = read_part(&write("other.json", &other)).unwrap_err();
        assert_eq!(
            e.to_string(),
            format!("has format `other\\nformat`, expected `{FORMAT}`")
        );
        let missing = read_part(&root.path().join("none.json")).unwrap_err();
        assert!(matches!(missing, ReadPartError::Io(_)), "{missing}");
    }

    #[test]
    fn shards_parse_and_cover_the_range_once() {
        assert_eq!(Shard::parse("3/8"), Ok(Shard { index: 3, count: 8 }));
        for bad in ["0/8", "9/8", "8", "a/b", "1/0", "1/2000000", "-1/2"] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
        for (total, n) in [(0, 1), (10, 3), (100_000, 8), (5, 8), (1_000_000, 7)] {
            let mut next = 0;
            for k in 1..=n {
                let r = Shard { index: k, count: n }.range(total);
                assert_eq!(r.start, next);
                assert!(r.len() <= total / n + 1);
                next = r.end;
            }
            assert_eq!(next, total);
        }
    }

    fn part(k: usize, n: usize, seed: u64) -> (PathBuf, Partial<u32>) {
        (
            PathBuf::from(format!("p{k}.json")),
            Partial {
                format: FORMAT.to_owned(),
                command: "montecarlo".to_owned(),
                options: serde_json::json!({"seed": seed, "mode": {"name": "gyro-free"}}),
                shard: Shard { index: k, count: n },
                result: k as u32,
            },
        )
    }

    #[test]
    fn a_set_is_checked_whole() {
        let ok = check_set(vec![part(2, 3, 1), part(1, 3, 1), part(3, 3, 1)]).unwrap();
        assert_eq!(ok.iter().map(|p| p.1).collect::<Vec<_>>(), [1, 2, 3]);
        let e = check_set(vec![part(1, 3, 1), part(3, 3, 1)]).unwrap_err();
        assert_eq!(e.to_string(), "merge: 1 of the 3 shards missing: 2/3");
        let e = check_set(vec![part(1, 3, 1), part(1, 3, 1), part(3, 3, 1)]).unwrap_err();
        assert!(e.to_string().contains("shard 1/3 is given twice"), "{e}");
        let e = check_set(vec![part(1, 2, 1), part(2, 2, 2)]).unwrap_err();
        assert!(e.to_string().contains("option `seed` differs"), "{e}");
        let e = check_set(vec![part(1, 2, 1), part(2, 3, 1)]).unwrap_err();
        assert!(e.to_string().contains("of 3 shards, not 2"), "{e}");
        let mut other = part(2, 2, 1);
        other.1.options["mode"]["name"] = serde_json::json!("fused");
        let e = check_set(vec![part(1, 2, 1), other]).unwrap_err();
        assert!(e.to_string().contains("option `mode.name` differs"), "{e}");
        let mut other = part(2, 2, 1);
        other.1.command = "place".to_owned();
        let e = check_set(vec![part(1, 2, 1), other]).unwrap_err();
        assert!(e.to_string().contains("it is of `place`"), "{e}");
        assert!(check_set::<u32>(vec![]).is_err());
    }
}
