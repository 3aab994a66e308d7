//! `leverarm-paper --shard K/N` and `leverarm-paper merge` end to end, in `--quick` mode: the
//! shards of N = 1, 3 and 8 merge to a directory byte-identical to the run in one piece,
//! every file; missing, repeated, foreign and cut-short parts are refused with nothing
//! written; bad `--shard` values and combinations are option errors; an interrupted or
//! killed shard leaves nothing `merge` accepts.

mod common;

use common::{interrupt_once_staged, listing, paper, stderr};
use std::path::Path;
use std::process::Output;

/// Trials of the runs here: 8 blocks of 16, the last one short (8 trials).
const TRIALS: &str = "120";

fn ok(o: Output) -> Output {
    assert!(
        o.status.success(),
        "exit {:?}, stderr: {}",
        o.status.code(),
        stderr(&o)
    );
    o
}

/// The shards `1/n … n/n` of the quick run with `extra` options, as `{tag}-{k}.json`.
fn shards(dir: &Path, extra: &[&str], n: usize, tag: &str) -> Vec<String> {
    (1..=n)
        .map(|k| {
            let file = format!("{tag}-{k}.json");
            let shard = format!("{k}/{n}");
            let mut args = vec!["--quick", "--shard", &shard, "--out", &file];
            args.extend_from_slice(extra);
            ok(paper(dir, &args));
            file
        })
        .collect()
}

fn merge(dir: &Path, parts: &[&str], out: &str) -> Output {
    let mut args = vec!["merge"];
    args.extend_from_slice(parts);
    args.extend(["--out", out]);
    paper(dir, &args)
}

/// Every file of `a` and `b`, compared byte for byte (the same names, the same bytes).
fn same_tree(a: &Path, b: &Path) {
    let names = listing(a);
    assert_eq!(names, listing(b), "the file lists differ");
    assert_eq!(names.len(), 16);
    for f in names {
        let (x, y) = (
            std::fs::read(a.join(&f)).unwrap(),
            std::fs::read(b.join(&f)).unwrap(),
        );
        assert!(x == y, "{f} differs between {a:?} and {b:?}");
    }
}

#[test]
fn shards_merge_to_the_bytes_of_the_whole_run() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ok(paper(d, &["--quick", "--trials", TRIALS, "--out", "whole"]));
    for n in [1, 3, 8] {
        let parts = shards(d, &["--trials", TRIALS], n, &format!("n{n}"));
        let parts: Vec<&str> = parts.iter().rev().map(String::as_str).collect();
        let out = format!("merged{n}");
        let o = ok(merge(d, &parts, &out));
        let text = String::from_utf8(o.stdout).unwrap();
        assert!(
            text.starts_with(&format!("leverarm-paper: 16 files in {out}")),
            "{text}"
        );
        same_tree(&d.join("whole"), &d.join(&out));
    }
    // the parts are plain JSON of the common envelope, and name their trials
    let part: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("n8-8.json")).unwrap()).unwrap();
    assert_eq!(part["format"], "leverarm-partial/1");
    assert_eq!(part["command"], "paper");
    assert_eq!(part["options"]["trials"], 120);
    assert_eq!(part["options"]["quick"], true);
    assert_eq!(part["shard"], serde_json::json!({"index": 8, "count": 8}));
    assert_eq!(
        part["result"]["trials"],
        serde_json::json!({"start": 112, "end": 120})
    );
    let keys: Vec<&str> = part["result"]["points"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["key"].as_str().unwrap())
        .collect();
    assert_eq!(
        keys,
        [
            "ramps.config2_at_650s",
            "ramps.low_dynamic",
            "ramps.high_dynamic",
            "ramps.inner_arm",
            "fig8.vibration",
            "ratio.differentiation"
        ]
    );
}

#[test]
fn merge_refuses_parts_that_do_not_belong_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let parts = shards(d, &["--trials", "48"], 3, "a");
    let seed = shards(d, &["--trials", "48", "--seed", "7"], 3, "seed");
    let trials = shards(d, &["--trials", "64"], 3, "trials");
    let text = std::fs::read_to_string(d.join(&parts[1])).unwrap();
    std::fs::write(d.join("cut.json"), &text[..text.len() / 2]).unwrap();
    let before = listing(d);
    let refused = |list: &[&str], needles: &[&str]| {
        let o = merge(d, list, "out");
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{list:?}: {err}");
        assert!(o.stdout.is_empty());
        assert!(err.starts_with("error: merge: "), "{err}");
        for n in needles {
            assert!(err.contains(n), "{err} lacks {n}");
        }
        assert_eq!(listing(d), before, "{list:?}: nothing is written");
    };
    let (p1, p2, p3) = (&*parts[0], &*parts[1], &*parts[2]);
    refused(&[p1, p3], &["1 of the 3 shards missing: 2/3"]);
    refused(&[p1, p2, p2, p3], &["shard 2/3 is given twice"]);
    refused(
        &[p1, p2, &seed[2]],
        &["`seed-3.json`", "option `seed` differs"],
    );
    refused(
        &[p1, &trials[1], p3],
        &["`trials-2.json`", "option `trials` differs"],
    );
    refused(
        &[p1, "cut.json", p3],
        &["`cut.json` is not a whole partial result"],
    );
    refused(&["no-such.json"], &["no-such.json"]);
    // another command's part; another version's parts (every one of them)
    let mut other: serde_json::Value = serde_json::from_str(&text).unwrap();
    other["command"] = "montecarlo".into();
    std::fs::write(d.join("montecarlo.json"), other.to_string()).unwrap();
    let mut old = Vec::new();
    for (k, p) in parts.iter().enumerate() {
        let mut v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(d.join(p)).unwrap()).unwrap();
        v["options"]["version"] = "0.0.1".into();
        let name = format!("old-{}.json", k + 1);
        std::fs::write(d.join(&name), v.to_string()).unwrap();
        old.push(name);
    }
    let before = listing(d);
    let refused = |list: &[&str], needles: &[&str]| {
        let o = merge(d, list, "out");
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{list:?}: {err}");
        for n in needles {
            assert!(err.contains(n), "{err} lacks {n}");
        }
        assert_eq!(listing(d), before, "{list:?}: nothing is written");
    };
    refused(
        &["montecarlo.json"],
        &["of `montecarlo`", "merge it with `leverarm merge`"],
    );
    refused(
        &[&old[0], &old[1], &old[2]],
        &["another version", "option `version` differs"],
    );
    // a part edited to another version's points
    let edited = text.replace("ramps.inner_arm", "ramps.other");
    std::fs::write(d.join("edited.json"), edited).unwrap();
    let before = listing(d);
    let o = merge(d, &[p1, "edited.json", p3], "out");
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("`edited.json`"), "{}", stderr(&o));
    assert_eq!(listing(d), before);
}

#[test]
fn bad_shard_options_are_refused_naming_them() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let cases: [(&[&str], i32, &[&str]); 7] = [
        (
            &["--quick", "--shard", "0/3", "--out", "p.json"],
            2,
            &["--shard", "K/N"],
        ),
        (
            &["--quick", "--shard", "4/3", "--out", "p.json"],
            2,
            &["--shard"],
        ),
        (
            &["--quick", "--shard", "x", "--out", "p.json"],
            2,
            &["--shard"],
        ),
        // 16 trials are one block: one shard at most
        (
            &["--quick", "--shard", "1/2", "--out", "p.json"],
            2,
            &["--shard: ", "at most 1"],
        ),
        (
            &["--quick", "--shard", "1/1", "--out", "."],
            1,
            &["directory"],
        ),
        (
            &["merge", "a.json", "--out", "o", "--shard", "1/2"],
            2,
            &["--shard"],
        ),
        (&["--quick", "merge", "a.json", "--out", "o"], 2, &["merge"]),
    ];
    for (args, code, needles) in cases {
        let o = paper(d, args);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(code), "{args:?}: {err}");
        assert!(o.stdout.is_empty(), "{args:?}");
        assert!(
            err.starts_with("error: ") && err.trim_end().lines().count() == 1,
            "{err:?}"
        );
        for n in needles {
            assert!(err.contains(n), "{args:?}: {err} lacks {n}");
        }
        assert!(listing(d).is_empty(), "{args:?} left files behind");
    }
}

#[test]
fn an_interrupted_or_killed_shard_leaves_nothing_merge_accepts() {
    for signal in ["-INT", "-TERM", "-KILL"] {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        interrupt_once_staged(
            d,
            &["--trials", "400", "--shard", "1/2", "--out", "p.json"],
            signal,
        );
        assert!(!d.join("p.json").exists(), "{signal}: no partial result");
        let left = listing(d);
        if signal != "-KILL" {
            assert!(left.is_empty(), "{signal} leaves {left:?}");
        }
        // what SIGKILL left (its empty staging file) is refused
        for f in &left {
            let o = merge(d, &[f.as_str()], "out");
            assert_eq!(o.status.code(), Some(1), "{f}: {}", stderr(&o));
            assert!(stderr(&o).contains("not a whole partial result"));
            assert!(!d.join("out").exists());
        }
    }
}
