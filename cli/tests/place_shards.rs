//! `leverarm place --shard K/N` and `leverarm merge` of its parts: the layout, the picture
//! and the summary of the merged search are the bytes of the search in one piece (N = 1, 3,
//! 8; a continuous envelope and a candidate list), and parts that do not belong together
//! are refused.

mod common;

use common::{files, input_error, leverarm, ok, stderr, stdout, write};
use std::path::Path;

/// The layout, SVG and summary of `place args` (the SVG only when `svg`).
fn whole(d: &Path, args: &[&str], tag: &str) -> (Vec<u8>, Vec<u8>, String) {
    let (out, svg) = (format!("{tag}.json"), format!("{tag}.svg"));
    let mut a = vec!["place"];
    a.extend_from_slice(args);
    a.extend(["--output", &out, "--svg", &svg]);
    let summary = ok(&leverarm(d, &a));
    (
        std::fs::read(d.join(&out)).unwrap(),
        std::fs::read(d.join(&svg)).unwrap(),
        summary,
    )
}

/// Run the `n` shards of `place args`, last first, and return the part names.
fn shards(d: &Path, args: &[&str], n: usize, tag: &str) -> Vec<String> {
    (1..=n)
        .rev()
        .map(|k| {
            let name = format!("{tag}-{k}-of-{n}.json");
            let shard = format!("{k}/{n}");
            let mut a = vec!["place"];
            a.extend_from_slice(args);
            a.extend(["--shard", &shard, "--output", &name]);
            let o = leverarm(d, &a);
            assert!(o.status.success(), "{}", stderr(&o));
            assert!(o.stdout.is_empty(), "a shard prints no summary");
            name
        })
        .collect()
}

fn merge(d: &Path, parts: &[String], tag: &str) -> std::process::Output {
    let (out, svg) = (format!("{tag}.json"), format!("{tag}.svg"));
    let mut a = vec!["merge"];
    a.extend(parts.iter().map(String::as_str));
    a.extend(["--output", &out, "--svg", &svg]);
    leverarm(d, &a)
}

const BOX: &[&str] = &[
    "--sensors",
    "6",
    "--envelope",
    "box:0.05,0.04,0.03",
    "--starts",
    "7",
    "--seed",
    "3",
];

/// Twelve footprints on a 10 cm cube with mixed axes.
fn candidates(d: &Path) {
    write(d, "cand.json", &common::data::cube_candidates_json());
}

const CANDIDATES: &[&str] = &[
    "--sensors",
    "6",
    "--mode",
    "gyro-aided",
    "--envelope",
    "candidates:cand.json",
    "--starts",
    "5",
];

#[test]
fn merged_searches_are_the_bytes_of_the_whole_search() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    candidates(d);
    for (tag, args) in [("box", BOX), ("picked", CANDIDATES)] {
        let (layout, svg, summary) = whole(d, args, tag);
        for n in [1, 3, 8] {
            let parts = shards(d, args, n, tag);
            let m = format!("{tag}-merged-{n}");
            let o = merge(d, &parts, &m);
            assert!(o.status.success(), "{}", stderr(&o));
            assert_eq!(stdout(&o), summary, "{tag}, {n} shards: the summary");
            assert!(
                std::fs::read(d.join(format!("{m}.json"))).unwrap() == layout,
                "{tag}, {n} shards: the layout"
            );
            assert!(
                std::fs::read(d.join(format!("{m}.svg"))).unwrap() == svg,
                "{tag}, {n} shards: the picture"
            );
        }
    }
}

#[test]
fn parts_of_other_searches_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let parts = shards(d, BOX, 3, "a");
    let mut more = BOX.to_vec();
    more[5] = "8";
    let foreign = shards(d, &more, 3, "b");
    let before = files(d);
    let refused = |list: Vec<String>, needle: &str| {
        let o = merge(d, &list, "out");
        assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
        assert!(stderr(&o).contains(needle), "{} lacks {needle}", stderr(&o));
        assert_eq!(files(d), before, "nothing is written");
    };
    refused(
        vec![parts[0].clone(), parts[1].clone()],
        "1 of the 3 shards missing: 1/3",
    );
    refused(
        vec![parts[0].clone(), parts[1].clone(), foreign[2].clone()],
        "option `starts` differs",
    );
    // a tampered part: a solution outside the search space
    let text = std::fs::read_to_string(d.join(&parts[2])).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let found = v["result"]["found"].as_array_mut().unwrap();
    assert!(!found.is_empty(), "{text}");
    found[0]["x"] = serde_json::json!([1.0]);
    std::fs::write(d.join("tampered.json"), v.to_string()).unwrap();
    let before = files(d);
    let o = merge(
        d,
        &[
            parts[0].clone(),
            parts[1].clone(),
            "tampered.json".to_owned(),
        ],
        "out",
    );
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("do not fit this problem"),
        "{}",
        stderr(&o)
    );
    assert_eq!(files(d), before);
    // a shard draws nothing and has no time limit
    for extra in [["--svg", "x.svg"], ["--max-time", "5"]] {
        let mut a = vec!["place"];
        a.extend_from_slice(BOX);
        a.extend(["--shard", "1/2", "--output", "p.json"]);
        a.extend(extra);
        input_error(&leverarm(d, &a), &[extra[0], "does not apply to a shard"]);
    }
}
