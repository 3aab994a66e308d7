//! End-to-end tests of `leverarm-paper` in `--quick` mode: every file is written, the
//! summary has every key, the simulated numbers agree with the analytic budget and with
//! independent formulas, a seed gives the same bytes, bad output paths leave nothing, and an
//! existing output directory is replaced whole or not at all.

mod common;

use common::{interrupt_once_staged, listing, paper, stderr};
use serde_json::Value;
use std::path::Path;
use std::process::Output;

const FILES: [&str; 16] = [
    "fig2_attitude_error.csv",
    "fig2_attitude_error.svg",
    "fig6_centripetal_residual.csv",
    "fig6_centripetal_residual.svg",
    "fig7a_low_dynamic.csv",
    "fig7a_low_dynamic.svg",
    "fig7b_high_dynamic.csv",
    "fig7b_high_dynamic.svg",
    "fig8_vibration.csv",
    "fig8_vibration.svg",
    "fig9_inner_arm.csv",
    "fig9_inner_arm.svg",
    "fig_ratio_differentiation.csv",
    "fig_ratio_differentiation.svg",
    "summary.json",
    "summary.md",
];

fn quick(dir: &Path, out: &str, extra: &[&str]) -> Output {
    let mut args = vec!["--quick", "--out", out];
    args.extend_from_slice(extra);
    let o = paper(dir, &args);
    assert!(
        o.status.success(),
        "exit {:?}, stderr: {}",
        o.status.code(),
        stderr(&o)
    );
    o
}

fn summary(dir: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

fn num(v: &Value, path: &[&str]) -> f64 {
    let mut x = v;
    for p in path {
        x = x
            .get(p)
            .unwrap_or_else(|| panic!("summary.json lacks {}", path.join(".")));
    }
    x.as_f64()
        .unwrap_or_else(|| panic!("{} is not a number: {x}", path.join(".")))
}

#[test]
fn quick_run_writes_every_file_and_key() {
    let dir = tempfile::tempdir().unwrap();
    let o = quick(dir.path(), "repro", &[]);
    // the progress bar is drawn only on a terminal; the file list goes to stdout
    assert!(stderr(&o).is_empty(), "{}", stderr(&o));
    let out = String::from_utf8(o.stdout).unwrap();
    assert!(
        out.starts_with("leverarm-paper: 16 files in repro"),
        "{out}"
    );
    let repro = dir.path().join("repro");
    let mut want: Vec<String> = FILES.iter().map(|s| (*s).to_owned()).collect();
    want.sort();
    assert_eq!(listing(&repro), want);
    // nothing else is left beside it (the staging directory is gone)
    assert_eq!(listing(dir.path()), ["repro"]);
    for f in FILES {
        let text = std::fs::read_to_string(repro.join(f)).unwrap();
        assert!(out.contains(f), "stdout does not list {f}");
        if f.ends_with(".svg") {
            assert!(text.starts_with("<svg"), "{f}");
            let units = ["(rad/s²)", "(°)", "(m/s²)", "(Hz)", "(s)", "(cm)"];
            assert!(
                units.iter().filter(|u| text.contains(*u)).count() >= 1,
                "{f}"
            );
            assert!(!text.contains("NaN"), "{f}");
        } else if f.ends_with(".csv") {
            let mut lines = text.lines();
            let n = lines.next().unwrap().split(',').count();
            let rows: Vec<&str> = lines.collect();
            assert!(!rows.is_empty(), "{f} is empty");
            assert!(
                rows.iter().all(|r| r.split(',').count() == n),
                "{f}: ragged"
            );
        }
    }

    let s = summary(&repro);
    for k in [
        "config2_high_dynamic_wdot_x_error_at_650s",
        "config2_high_dynamic_gyro_induced_wdot_x_at_650s",
        "seed",
        "trials",
    ] {
        num(&s, &[k]);
    }
    for m in ["differentiation", "config1", "config2"] {
        assert!(num(&s, &["low_dynamic_rms_wdot_x_error", m]) > 0.0);
    }
    for a in ["1", "2", "5", "10"] {
        assert!(num(&s, &["threshold_hz_by_amplitude_deg", a]) > 0.0);
    }
    for c in ["config1", "config2"] {
        let v = s["vibration_rms_wdot_x_error"][c].as_object().unwrap();
        // (serde_json::Value sorts keys; the file keeps them in frequency order)
        let mut keys: Vec<&String> = v.keys().collect();
        let mut want: Vec<String> = (1..=20).map(|f| f.to_string()).collect();
        keys.sort();
        want.sort();
        assert_eq!(keys, want.iter().collect::<Vec<_>>());
        let v = s["inner_arm_rms_wdot_x_error"][c].as_object().unwrap();
        assert_eq!(v.keys().collect::<Vec<_>>(), ["1", "2", "3", "4"]);
    }
    let assumptions = s["assumptions"].as_array().unwrap();
    assert!(assumptions.len() >= 10);
    assert!(
        assumptions
            .iter()
            .any(|a| a.as_str().unwrap().contains("°/s/√Hz"))
    );
    assert_eq!(s["seed"], 2020);
    assert_eq!(s["trials"], 16);
    assert_eq!(s["quick"], true);
    assert_eq!(
        num(&s, &["paper", "config2_high_dynamic_wdot_x_error_at_650s"]),
        -0.042
    );
    assert!(s["comparison"].as_array().unwrap().len() >= 10);
    let md = std::fs::read_to_string(repro.join("summary.md")).unwrap();
    assert!(md.contains("| quantity | paper | ours | note |"));
    assert!(md.contains("−0.042"));
}

#[test]
fn quick_numbers_agree_with_independent_formulas_and_the_budget() {
    let dir = tempfile::tempdir().unwrap();
    // 64 trials: the RMS of a constant bias draw has a relative std of 1/√128 = 8.8 %
    quick(dir.path(), "r", &["--trials", "64"]);
    let s = summary(&dir.path().join("r"));

    // the gyro part of configuration 2 at 650 s: −(2ωΔω + Δω²), ω = 325 °/s, Δω = 0.2 °/s
    let (w, d) = (325f64.to_radians(), 0.2f64.to_radians());
    let gyro = -(2.0 * w * d + d * d);
    let got = num(&s, &["config2_high_dynamic_gyro_induced_wdot_x_at_650s"]);
    assert!((got - gyro).abs() < 1e-12, "{got} vs {gyro}");
    assert!((got + 0.0396).abs() < 1e-4);
    // trial 0 = the gyro part plus one bias draw of std σ_b/(√2 l) = 0.0139
    let sb = 9.80665e-4 / (2f64.sqrt() * 0.05);
    let at650 = num(&s, &["config2_high_dynamic_wdot_x_error_at_650s"]);
    assert!((at650 - gyro).abs() < 4.0 * sb, "{at650}");
    assert!((num(&s, &["analytic", "low_dynamic_rms_wdot_x_error", "config1"]) - sb).abs() < 1e-12);

    // exact identities, sample by sample
    let c = &s["checks"];
    assert!(num(c, &["estimator_vs_closed_form_max_abs_deviation"]) < 1e-9);
    assert_eq!(c["gyro_identical_across_arrays"], true);
    assert!(num(c, &["config1_error_minus_bias_effect_max_abs_deviation"]) < 1e-11);
    assert!(
        num(
            c,
            &["config2_650s_minus_bias_effect_and_gyro_term_abs_deviation"]
        ) < 1e-11
    );
    assert!(num(c, &["config2_650s_gyro_part_simulated_minus_analytic"]).abs() < 1e-11);
    // fig. 6: the strategies simulated against the analysis
    assert!(
        num(
            c,
            &["fig6_low_pass_simulated_vs_analytic_max_relative_deviation"]
        ) < 1e-6
    );
    assert!(
        num(
            c,
            &["fig6_mechanical_simulated_vs_analytic_max_relative_deviation"]
        ) < 1e-6
    );
    assert!(num(c, &["fig6_threshold_strategy_over_better_method_max"]) < 1.1);
    assert_eq!(
        num(c, &["fig6_threshold_strategy_switches_while_averaging"]),
        0.0
    );
    // Monte Carlo against the analytic budget, within 3σ of the Monte Carlo's own spread
    let tol = num(c, &["monte_carlo_statistical_tolerance_3_sigma"]);
    assert!((tol - 3.0 / 128f64.sqrt()).abs() < 1e-12);
    for (k, v) in c["monte_carlo_vs_analytic_max_relative_deviation"]
        .as_object()
        .unwrap()
    {
        assert!(v.as_f64().unwrap() < tol, "{k}: {v} ≥ {tol}");
    }
    assert!(num(c, &["config2_650s_mean_minus_gyro_part_in_standard_errors"]).abs() < 4.0);

    // the thresholds: golden values of the centripetal tests (numpy), falling with amplitude
    let golden = [
        ("1", 0.07102),
        ("2", 0.03578),
        ("5", 0.01463),
        ("10", 0.00755),
    ];
    for (a, hz) in golden {
        let got = num(&s, &["threshold_hz_by_amplitude_deg", a]);
        assert!((got - hz).abs() < 5e-5, "{a}°: {got}");
    }
    // fig. 8: configuration 1 flat (the same draws at every frequency), configuration 2 rising
    let v1 = &s["vibration_rms_wdot_x_error"]["config1"];
    let v2 = &s["vibration_rms_wdot_x_error"]["config2"];
    assert!((num(v1, &["1"]) / num(v1, &["20"]) - 1.0).abs() < 1e-9);
    assert!(num(v2, &["20"]) > 3.0 * num(v2, &["1"]));
    // fig. 9: the error scales as 1/l
    let a1 = &s["inner_arm_rms_wdot_x_error"]["config1"];
    assert!((num(a1, &["1"]) / num(a1, &["4"]) - 4.0).abs() < 1e-9);
    // the differentiation ratio: the analytic rate for ×10 at 0.01 °/s/√Hz is
    // (10 σ_b/(√2 l N))^(2/3)
    let n = 0.01f64.to_radians();
    let f10 = (10.0 * sb / n).powf(2.0 / 3.0);
    let got = num(
        &s,
        &[
            "differentiation_ratio",
            "rate_hz_for_ratio_10_by_density_deg_s_sqrt_hz",
            "0.01",
        ],
    );
    assert!((got / f10 - 1.0).abs() < 1e-9, "{got} vs {f10}");
}

#[test]
fn a_seed_gives_the_same_bytes() {
    let dir = tempfile::tempdir().unwrap();
    quick(dir.path(), "a", &["--seed", "5"]);
    quick(dir.path(), "b", &["--seed", "5"]);
    quick(dir.path(), "c", &["--seed", "6"]);
    for f in FILES {
        let a = std::fs::read(dir.path().join("a").join(f)).unwrap();
        let b = std::fs::read(dir.path().join("b").join(f)).unwrap();
        assert!(a == b, "{f} differs between two runs of the same seed");
    }
    let a = std::fs::read(dir.path().join("a/summary.json")).unwrap();
    let c = std::fs::read(dir.path().join("c/summary.json")).unwrap();
    assert_ne!(a, c);
}

#[test]
fn an_existing_directory_keeps_its_other_files() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    std::fs::write(out.join("summary.md"), "old").unwrap();
    quick(dir.path(), "out", &[]);
    assert_eq!(
        std::fs::read_to_string(out.join("notes.txt")).unwrap(),
        "mine"
    );
    assert_ne!(
        std::fs::read_to_string(out.join("summary.md")).unwrap(),
        "old"
    );
    assert_eq!(listing(&out).len(), 17);
    assert_eq!(listing(dir.path()), ["out"]);
}

#[test]
fn bad_options_and_unwritable_outputs_fail_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("a_file"), "").unwrap();
    let cases: [(&[&str], i32, &str); 6] = [
        (
            &["--out", "missing/deeper/out", "--quick"],
            1,
            "does not exist",
        ),
        (&["--out", "a_file", "--quick"], 1, "not a directory"),
        (&["--out", "a_file/sub", "--quick"], 1, "a_file"),
        (&["--out", "x", "--trials", "10"], 2, "--trials"),
        (&["--out", "x", "--trials", "0", "--quick"], 2, "--trials"),
        (&["--trials", "200"], 2, "--out"),
    ];
    for (args, code, needle) in cases {
        let o = paper(dir.path(), args);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(code), "{args:?}: {err}");
        assert!(o.stdout.is_empty(), "{args:?}");
        assert!(
            err.starts_with("error: ") && err.trim_end().lines().count() == 1,
            "{err:?}"
        );
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!err.contains("panicked"));
        assert_eq!(
            listing(dir.path()),
            ["a_file"],
            "{args:?} left files behind"
        );
    }
}

#[test]
fn an_output_that_cannot_be_replaced_whole_is_refused_before_writing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    // a directory where summary.json would go: the old run's files must stay as they are
    std::fs::create_dir_all(out.join("summary.json")).unwrap();
    std::fs::write(out.join("summary.md"), "old").unwrap();
    std::fs::write(out.join("fig2_attitude_error.csv"), "old").unwrap();
    let o = paper(dir.path(), &["--quick", "--out", "out"]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("summary.json") && err.contains("directory"),
        "{err}"
    );
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    for f in ["summary.md", "fig2_attitude_error.csv"] {
        assert_eq!(std::fs::read_to_string(out.join(f)).unwrap(), "old", "{f}");
    }
    assert_eq!(
        listing(&out),
        ["fig2_attitude_error.csv", "summary.json", "summary.md"]
    );
    assert_eq!(listing(dir.path()), ["out"]);
}

#[test]
fn an_interrupted_run_leaves_no_staging_directory() {
    for signal in ["-INT", "-TERM"] {
        let dir = tempfile::tempdir().unwrap();
        interrupt_once_staged(dir.path(), &["--out", "out", "--trials", "400"], signal);
        assert_eq!(listing(dir.path()), Vec::<String>::new(), "{signal}");
    }
}
