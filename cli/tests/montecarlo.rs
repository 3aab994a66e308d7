//! `leverarm montecarlo` and `leverarm merge` end to end: the keys, the statistics against
//! the analytic budget, shards that merge to the bytes of the whole run (N = 1, 3, 8, in
//! every mode), and the parts `merge` refuses: missing, repeated, foreign, cut short, left by
//! a killed shard.

mod common;

use common::{files, input_error, leverarm, ok, stderr};
use std::path::Path;

/// Run `montecarlo` with `args` plus `--output out` in `dir` and return the file's bytes.
fn run(dir: &Path, args: &[&str], out: &str) -> Vec<u8> {
    let mut all = vec!["montecarlo"];
    all.extend_from_slice(args);
    all.extend(["--output", out]);
    ok(&leverarm(dir, &all));
    std::fs::read(dir.join(out)).unwrap()
}

/// Run every shard of `n` and return the part names, last shard first.
fn shards(dir: &Path, args: &[&str], n: usize, tag: &str) -> Vec<String> {
    let mut names = Vec::new();
    for k in (1..=n).rev() {
        let name = format!("{tag}-{k}-of-{n}.json");
        let shard = format!("{k}/{n}");
        let mut a = args.to_vec();
        a.extend(["--shard", &shard]);
        run(dir, &a, &name);
        names.push(name);
    }
    names
}

fn merge(dir: &Path, parts: &[String], out: &str) -> std::process::Output {
    let mut all = vec!["merge"];
    all.extend(parts.iter().map(String::as_str));
    all.extend(["--output", out]);
    leverarm(dir, &all)
}

const GYRO_FREE: &[&str] = &[
    "--preset", "config1", "--arm", "0.05", "--trials", "203", "--seed", "11",
];
const GYRO_AIDED: &[&str] = &[
    "--preset",
    "config2",
    "--arm",
    "0.05",
    "--mode",
    "gyro-aided",
    "--omega=0.5,-1,2",
    "--gyro-error=0.003,0.003,-0.003",
    "--trials",
    "203",
    "--seed",
    "12",
];
const FUSED: &[&str] = &[
    "--preset",
    "tetrahedron",
    "--arm",
    "0.1",
    "--mode",
    "fused",
    "--accel-noise",
    "0.01",
    "--gyro-noise",
    "0.01",
    "--omega=5,10,15",
    "--trials",
    "101",
    "--seed",
    "13",
];

#[test]
fn shards_merge_to_the_bytes_of_the_whole_run() {
    let dir = tempfile::tempdir().unwrap();
    for (tag, args) in [("free", GYRO_FREE), ("aided", GYRO_AIDED), ("fused", FUSED)] {
        let whole = run(dir.path(), args, &format!("{tag}.json"));
        for n in [1, 3, 8] {
            let parts = shards(dir.path(), args, n, tag);
            let out = format!("{tag}-merged-{n}.json");
            ok(&merge(dir.path(), &parts, &out));
            let merged = std::fs::read(dir.path().join(&out)).unwrap();
            assert!(
                merged == whole,
                "{tag}, {n} shards:\n{}\nvs the whole run:\n{}",
                String::from_utf8_lossy(&merged),
                String::from_utf8_lossy(&whole)
            );
        }
    }
}

const KEYS: [&str; 9] = [
    "mean",
    "mean_se",
    "mean_budget",
    "covariance",
    "std",
    "std_se",
    "std_budget",
    "std_ratio",
    "std_ratio_se",
];

fn vec3(v: &serde_json::Value) -> [f64; 3] {
    let a = v.as_array().expect("an array");
    assert_eq!(a.len(), 3);
    [0, 1, 2].map(|i| a[i].as_f64().unwrap())
}

#[test]
fn statistics_agree_with_the_budget() {
    let dir = tempfile::tempdir().unwrap();
    let layout = [
        "--preset",
        "config2",
        "--arm",
        "0.05",
        "--mode",
        "gyro-aided",
    ];
    let rate = ["--omega=1,-2,0.5", "--gyro-error=0.01,0,-0.02"];
    let mut args = layout.to_vec();
    args.extend(rate);
    args.extend(["--trials", "4000", "--seed", "3"]);
    let text = String::from_utf8(run(dir.path(), &args, "stats.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    // the top-level keys in the order written (serde_json's map would sort them)
    let keys: Vec<&str> = text
        .lines()
        .filter_map(|l| l.strip_prefix("  \"")?.split_once('"').map(|k| k.0))
        .collect();
    let mut expected = vec!["mode", "sensors", "trials", "seed", "unconverged"];
    let grouped: Vec<String> = ["wdot", "force", "omega"]
        .iter()
        .flat_map(|q| KEYS.iter().map(move |k| format!("{q}_{k}")))
        .collect();
    expected.extend(grouped.iter().map(String::as_str));
    assert_eq!(keys, expected, "{text}");
    assert_eq!(v["trials"], 4000);
    assert!(v["omega_std"].is_null() && !v["force_std"].is_null());

    let mut budget_args = vec!["budget"];
    budget_args.extend(layout);
    budget_args.extend(rate);
    let budget: serde_json::Value =
        serde_json::from_str(&ok(&leverarm(dir.path(), &budget_args))).unwrap();
    let bias = vec3(&budget["gyro_induced_wdot_error"]);
    let wdot_std = vec3(&budget["wdot_std"]);
    for i in 0..3 {
        // the noise-free error is the budget's exact gyro-induced error (to the rounding of
        // readings of order g)
        let m0 = vec3(&v["wdot_mean_budget"])[i];
        let scale = bias.iter().fold(0.0f64, |m, b| m.max(b.abs()));
        assert!(scale > 1e-3, "the case has a gyro-induced error: {bias:?}");
        assert!(
            (m0 - bias[i]).abs() <= 1e-9 * scale + 1e-12,
            "{m0} vs {bias:?}"
        );
        assert_eq!(vec3(&v["wdot_std_budget"])[i], wdot_std[i]);
        // the sample agrees with the budget within five standard errors
        for q in ["wdot", "force"] {
            let ratio = vec3(&v[format!("{q}_std_ratio")])[i];
            let se = vec3(&v[format!("{q}_std_ratio_se")])[i];
            assert!((ratio - 1.0).abs() < 5.0 * se, "{q} ratio {ratio} ± {se}");
            let mean = vec3(&v[format!("{q}_mean")])[i];
            let mean0 = vec3(&v[format!("{q}_mean_budget")])[i];
            let mse = vec3(&v[format!("{q}_mean_se")])[i];
            assert!(
                (mean - mean0).abs() < 5.0 * mse,
                "{q} mean {mean} vs {mean0} ± {mse}"
            );
        }
    }
}

#[test]
fn the_fused_estimator_meets_its_bound() {
    let dir = tempfile::tempdir().unwrap();
    let mut args = FUSED.to_vec();
    args.truncate(FUSED.len() - 4);
    args.extend(["--trials", "1500", "--seed", "5"]);
    let text = String::from_utf8(run(dir.path(), &args, "fused.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(v["unconverged"], 0, "{text}");
    for q in ["wdot", "force", "omega"] {
        let ratio = vec3(&v[format!("{q}_std_ratio")]);
        let se = vec3(&v[format!("{q}_std_ratio_se")]);
        for i in 0..3 {
            // efficient to first order: within five standard errors and 10 % of the bound
            assert!(
                (ratio[i] - 1.0).abs() < 5.0 * se[i] + 0.1,
                "{q} ratio {ratio:?} ± {se:?}"
            );
        }
    }
}

#[test]
fn merge_refuses_parts_that_do_not_belong() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let parts = shards(d, GYRO_FREE, 3, "a");
    let mut other_seed = GYRO_FREE.to_vec();
    other_seed[GYRO_FREE.len() - 1] = "99";
    let foreign = shards(d, &other_seed, 3, "b");
    let two = shards(d, GYRO_FREE, 2, "c");
    let before = files(d);
    let refused = |list: &[&String], needles: &[&str]| {
        let list: Vec<String> = list.iter().map(|s| (*s).clone()).collect();
        let o = merge(d, &list, "out.json");
        assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
        let err = stderr(&o);
        for n in needles {
            assert!(err.contains(n), "{err} lacks {n}");
        }
        assert_eq!(files(d), before, "nothing is written");
    };
    // parts are last shard first: parts[2] is 1/3
    refused(&[&parts[0], &parts[2]], &["1 of the 3 shards missing: 2/3"]);
    refused(
        &[&parts[0], &parts[1], &parts[2], &parts[1]],
        &["shard 2/3 is given twice"],
    );
    refused(
        &[&parts[0], &parts[1], &foreign[2]],
        &["option `seed` differs"],
    );
    refused(&[&parts[0], &parts[1], &two[1]], &["of 2 shards, not 3"]);
    let text = std::fs::read_to_string(d.join(&parts[1])).unwrap();
    std::fs::write(d.join("cut.json"), &text[..text.len() / 2]).unwrap();
    let mut budget = ["budget"].to_vec();
    budget.extend(&GYRO_FREE[..4]);
    std::fs::write(d.join("budget.json"), ok(&leverarm(d, &budget))).unwrap();
    let before = files(d);
    let refused = |list: &[&str], needles: &[&str]| {
        let list: Vec<String> = list.iter().map(|s| (*s).to_owned()).collect();
        let o = merge(d, &list, "out.json");
        assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
        for n in needles {
            assert!(stderr(&o).contains(n), "{} lacks {n}", stderr(&o));
        }
        assert_eq!(files(d), before, "nothing is written");
    };
    refused(
        &[&parts[0], "cut.json", &parts[2]],
        &["`cut.json` is not a whole partial result"],
    );
    refused(
        &["budget.json"],
        &["`budget.json` is not a whole partial result"],
    );
    let o = merge(d, &[parts[0].clone()], &parts[0]);
    input_error(&o, &["--output", "same file as PARTS"]);
}

#[test]
fn a_killed_shard_leaves_nothing_merge_accepts() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let long = [
        "montecarlo",
        "--preset",
        "config1",
        "--arm",
        "0.05",
        "--trials",
        "2000000000",
        "--shard",
        "1/2",
        "--output",
        "p1.json",
    ];
    for signal in ["TERM", "KILL"] {
        let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_leverarm"))
            .args(long)
            .current_dir(d)
            .spawn()
            .unwrap();
        std::thread::sleep(std::time::Duration::from_millis(800));
        let status = std::process::Command::new("kill")
            .args([&format!("-{signal}"), &child.id().to_string()])
            .status()
            .unwrap();
        assert!(status.success());
        let end = child.wait().unwrap();
        assert!(!end.success());
        assert!(!d.join("p1.json").exists(), "{signal}: no partial result");
        let left = files(d);
        if signal == "TERM" {
            assert!(
                left.is_empty(),
                "SIGTERM removes its temporary file: {left:?}"
            );
        }
        // whatever SIGKILL left is refused
        for f in left {
            let o = merge(d, std::slice::from_ref(&f), "out.json");
            assert_eq!(o.status.code(), Some(1), "{f}: {}", stderr(&o));
            assert!(!d.join("out.json").exists());
        }
    }
}

#[test]
fn options_are_checked_before_any_trial() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let base = ["montecarlo", "--preset", "config1", "--arm", "0.05"];
    let cases: [(&[&str], &[&str]); 5] = [
        (&["--trials", "1"], &["--trials", "from 2"]),
        (&["--trials", "10", "--shard", "0/3"], &["--shard", "K/N"]),
        (&["--trials", "10", "--shard", "4/3"], &["--shard"]),
        (
            &["--trials", "10", "--gyro-noise", "0.01"],
            &["--gyro-noise", "only applies to --mode fused"],
        ),
        (&["--trials", "10", "--gyro-range", "10"], &["--gyro-range"]),
    ];
    for (extra, needles) in cases {
        let mut a = base.to_vec();
        a.extend_from_slice(extra);
        a.extend(["--output", "s.json"]);
        input_error(&leverarm(d, &a), needles);
    }
    let o = leverarm(
        d,
        &[
            "montecarlo",
            "--preset",
            "config2",
            "--arm",
            "0.05",
            "--trials",
            "10",
            "--output",
            "s.json",
        ],
    );
    input_error(&o, &["gyro-aided"]);
    assert!(files(d).is_empty(), "{:?}", files(d));
}

#[test]
fn merge_sends_the_paper_reproductions_parts_to_leverarm_paper() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // the envelope of a `leverarm-paper --shard 1/1` part (its result is not read here)
    let part = serde_json::json!({
        "format": "leverarm-partial/1",
        "command": "paper",
        "options": {"seed": 2020, "trials": 200, "quick": false},
        "shard": {"index": 1, "count": 1},
        "result": {"trials": {"start": 0, "end": 200}, "points": []}
    });
    std::fs::write(d.join("paper-1.json"), part.to_string()).unwrap();
    let before = files(d);
    let o = merge(d, &["paper-1.json".to_owned()], "out.json");
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(
        err.contains("`paper-1.json`") && err.contains("leverarm-paper merge PARTS... --out DIR"),
        "{err}"
    );
    assert_eq!(files(d), before, "nothing is written");
}
