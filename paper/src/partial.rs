//! A shard's partial result (`docs/scale-out.md`, *The paper reproduction*): the envelope of
//! every shardable command ([`leverarm_tools::shard::Partial`], format [`FORMAT`]) with
//! command [`COMMAND`], the run's [`Settings`] and the program's version as its options (the
//! seed, the trials, `quick` and every parameter that follows from them: all that changes a
//! result) and the shard's Monte Carlo points ([`PartResult`]). [`read_set`] reads and checks the parts of a merge.

use crate::points::PartResult;
use crate::{PaperError, Settings};
use leverarm_tools::shard::{FORMAT, Partial, ReadPartError, Shard, check_set, read_part};
use std::path::{Path, PathBuf};

/// The `command` of the reproduction's partial results.
pub const COMMAND: &str = "paper";

/// The partial result of shard `shard` of the run of `settings`, as JSON text.
///
/// # Errors
/// [`PaperError::compute`] if it cannot be serialised (a bug).
pub fn to_text(
    settings: &Settings,
    shard: Shard,
    result: PartResult,
) -> Result<String, PaperError> {
    let part = Partial {
        format: FORMAT.to_owned(),
        command: COMMAND.to_owned(),
        options: options_of(settings)?,
        shard,
        result,
    };
    Ok(format!("{}\n", leverarm_tools::json::pretty(&part)?))
}

/// The options of a part: the settings and the program's version.
fn options_of(settings: &Settings) -> Result<serde_json::Value, PaperError> {
    let mut options = serde_json::to_value(settings)
        .map_err(|e| PaperError::compute(format!("settings: {e}")))?;
    if let Some(map) = options.as_object_mut() {
        map.insert("version".to_owned(), env!("CARGO_PKG_VERSION").into());
    }
    Ok(options)
}

/// Read one partial result ([`read_part`]) of the paper reproduction.
fn read(path: &Path) -> Result<Partial<serde_json::Value>, PaperError> {
    let file = path.display();
    let part = read_part(path).map_err(|e| match e {
        ReadPartError::Io(e) => PaperError::compute(format!(
            "merge: cannot read the partial result `{file}`: {e}"
        )),
        e => PaperError::compute(format!("merge: `{file}` {e}")),
    })?;
    if part.command != COMMAND {
        return Err(PaperError::compute(format!(
            "merge: `{file}` is a partial result of `{}`, not of the paper reproduction: \
             merge it with `leverarm merge`",
            leverarm_tools::text::quote(&part.command)
        )));
    }
    Ok(part)
}

/// Read the parts `paths` and check that they are every shard of one run of this version:
/// the same settings (the first that differs named), every shard once (the missing ones
/// named), settings that this version would use for their seed, trials and `quick`. Returns
/// the settings and the parts' results in shard order.
///
/// # Errors
/// [`PaperError::compute`] naming the file at fault and what is wrong.
pub fn read_set(paths: &[PathBuf]) -> Result<(Settings, Vec<(PathBuf, PartResult)>), PaperError> {
    let parts = paths
        .iter()
        .map(|p| Ok((p.clone(), read(p)?)))
        .collect::<Result<Vec<_>, PaperError>>()?;
    let options = parts
        .first()
        .map(|p| p.1.options.clone())
        .unwrap_or_default();
    let parts = check_set(parts)?;
    let first = parts
        .first()
        .map(|p| p.0.display().to_string())
        .unwrap_or_default();
    let field = |key: &str| options.get(key).cloned().unwrap_or_default();
    let run = (
        serde_json::from_value::<u64>(field("seed")),
        serde_json::from_value::<usize>(field("trials")),
        serde_json::from_value::<bool>(field("quick")),
    );
    let (Ok(seed), Ok(trials), Ok(quick)) = run else {
        return Err(PaperError::compute(format!(
            "merge: `{first}`: its options lack the seed, trials or quick of a reproduction"
        )));
    };
    let settings = if quick {
        Settings::quick(seed, trials)
    } else {
        Settings::full(seed, trials)
    };
    let mine = options_of(&settings)?;
    if mine != options {
        let key = match (&mine, &options) {
            (serde_json::Value::Object(a), serde_json::Value::Object(b)) => a
                .iter()
                .find(|(k, v)| b.get(*k) != Some(v))
                .map(|(k, _)| k.clone())
                .or_else(|| b.keys().find(|k| !a.contains_key(*k)).cloned()),
            _ => None,
        }
        .unwrap_or_default();
        return Err(PaperError::compute(format!(
            "merge: `{first}` was written by another version of leverarm-paper: its option \
             `{key}` differs from this version's for seed {seed}, {trials} trials{}",
            if quick { ", quick" } else { "" }
        )));
    }
    let results = parts
        .into_iter()
        .map(|(path, value)| {
            let r: PartResult = serde_json::from_value(value).map_err(|e| {
                PaperError::compute(format!(
                    "merge: `{}`: not a paper reproduction's result: {e}",
                    path.display()
                ))
            })?;
            Ok((path, r))
        })
        .collect::<Result<Vec<_>, PaperError>>()?;
    Ok((settings, results))
}
