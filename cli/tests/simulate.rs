//! End-to-end tests of `leverarm simulate`: columns, seeded determinism, the physics of the
//! columns (gyro error, finite differences, the triad's lever-arm terms), the round trip
//! into `leverarm solve` within the analytic error budget, and bad input.

use std::path::Path;
use std::process::Output;

mod common;
use common::{files, leverarm, parse_csv};

/// σ_b = 1e-4 g, the paper's accelerometer bias std (m/s²).
const SIGMA_B: f64 = 9.80665e-4;
/// The paper's gyro error, 0.2 °/s in rad/s.
const DW: f64 = 0.2 * std::f64::consts::PI / 180.0;

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn ok(o: &Output) {
    assert!(
        o.status.success(),
        "exit {:?}, stderr: {}",
        o.status.code(),
        stderr(o)
    );
    assert!(stderr(o).is_empty(), "stderr: {}", stderr(o));
}

/// A failure with exit code `code`: one line `error: …` on stderr containing every needle.
fn fails(o: &Output, code: i32, needles: &[&str]) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(code), "stderr: {err}");
    assert!(o.stdout.is_empty());
    assert!(!err.contains("panicked"), "{err}");
    assert!(err.starts_with("error: "), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "not one line: {err:?}");
    for n in needles {
        assert!(err.contains(n), "stderr lacks {n:?}: {err}");
    }
}

fn strs(v: &[String]) -> Vec<&str> {
    v.iter().map(String::as_str).collect()
}

/// A CSV as its header and rows of numbers.
fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    parse_csv(&std::fs::read_to_string(path).unwrap())
}

fn col(header: &[String], name: &str) -> usize {
    header
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name}"))
}

fn simulate(dir: &Path, out: &str, extra: &[&str]) {
    let mut args = vec![
        "simulate", "--preset", "config1", "--arm", "0.05", "--seed", "7", "--output", out,
    ];
    args.extend_from_slice(extra);
    ok(&leverarm(dir, &args));
}

#[test]
fn columns_and_row_count() {
    let dir = tempfile::tempdir().unwrap();
    simulate(
        dir.path(),
        "s.csv",
        &[
            "--scenario",
            "low-dynamic",
            "--duration",
            "2",
            "--rate",
            "50",
        ],
    );
    let (h, rows) = read_csv(&dir.path().join("s.csv"));
    let want = "t,wx,wy,wz,a1,a2,a3,a4,a5,a6,fx,fy,fz,true_wx,true_wy,true_wz,true_wdx,\
                true_wdy,true_wdz,true_fx,true_fy,true_fz";
    assert_eq!(h.join(","), want);
    assert_eq!(rows.len(), 101);
    assert_eq!(rows[100][0], 2.0);
    assert_eq!(files(dir.path()), ["s.csv"]);
}

#[test]
fn same_seed_same_bytes_other_seed_other_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let args = [
        "--scenario",
        "vibration",
        "--freq",
        "3",
        "--duration",
        "1",
        "--rate",
        "200",
        "--gyro-noise",
        "1e-3",
        "--accel-noise",
        "1e-3",
    ];
    simulate(dir.path(), "a.csv", &args);
    simulate(dir.path(), "b.csv", &args);
    let a = std::fs::read(dir.path().join("a.csv")).unwrap();
    let b = std::fs::read(dir.path().join("b.csv")).unwrap();
    assert_eq!(a, b);
    let mut other = vec![
        "simulate", "--preset", "config1", "--arm", "0.05", "--seed", "8", "--output", "c.csv",
    ];
    other.extend_from_slice(&args);
    ok(&leverarm(dir.path(), &other));
    assert_ne!(a, std::fs::read(dir.path().join("c.csv")).unwrap());
}

#[test]
fn columns_obey_the_error_models_and_the_kinematics() {
    let dir = tempfile::tempdir().unwrap();
    simulate(
        dir.path(),
        "v.csv",
        &[
            "--scenario",
            "vibration",
            "--freq",
            "2",
            "--amplitude",
            "10",
            "--duration",
            "1",
            "--rate",
            "1000",
            "--lever-arm=-0.5,0.3,0.2",
        ],
    );
    let (h, rows) = read_csv(&dir.path().join("v.csv"));
    let c = |n: &str| col(&h, n);
    let r = [-0.5, 0.3, 0.2];
    let mut triad_bias: Option<[f64; 3]> = None;
    for (k, row) in rows.iter().enumerate() {
        let w = [row[c("true_wx")], row[c("true_wy")], row[c("true_wz")]];
        let wd = [row[c("true_wdx")], row[c("true_wdy")], row[c("true_wdz")]];
        let f = [row[c("true_fx")], row[c("true_fy")], row[c("true_fz")]];
        // the paper's gyro: +0.2 °/s on every axis, no noise
        for (i, g) in ["wx", "wy", "wz"].iter().enumerate() {
            assert!((row[c(g)] - w[i] - DW).abs() < 1e-12, "row {k} {g}");
        }
        // the specific force at the (non-translating) reference point is gravity
        let norm = f.iter().map(|v| v * v).sum::<f64>().sqrt();
        assert!((norm - 9.80665).abs() < 1e-9);
        // the triad reads f + ω×(ω×r) + ω̇×r + a constant bias per axis
        let cross = |a: [f64; 3], b: [f64; 3]| {
            [
                a[1] * b[2] - a[2] * b[1],
                a[2] * b[0] - a[0] * b[2],
                a[0] * b[1] - a[1] * b[0],
            ]
        };
        let cen = cross(w, cross(w, r));
        let tan = cross(wd, r);
        let b: Vec<f64> = ["fx", "fy", "fz"]
            .iter()
            .enumerate()
            .map(|(i, n)| row[c(n)] - (f[i] + cen[i] + tan[i]))
            .collect();
        match triad_bias {
            None => triad_bias = Some([b[0], b[1], b[2]]),
            Some(b0) => {
                for i in 0..3 {
                    assert!(
                        (b[i] - b0[i]).abs() < 1e-12,
                        "row {k}: the triad bias drifts"
                    );
                }
            }
        }
        // ω̇ is the derivative of ω: central differences, O(h²) = 1e-6 relative here
        if k > 0 && k + 1 < rows.len() {
            let dt = rows[k + 1][0] - rows[k - 1][0];
            for (i, n) in ["true_wx", "true_wy", "true_wz"].iter().enumerate() {
                let d = (rows[k + 1][c(n)] - rows[k - 1][c(n)]) / dt;
                assert!(
                    (d - wd[i]).abs() < 2e-3 * (1.0 + wd[i].abs()),
                    "row {k} {n}"
                );
            }
        }
    }
    let b = triad_bias.unwrap();
    assert!(
        b.iter().all(|v| v.abs() < 5.0 * SIGMA_B && *v != 0.0),
        "{b:?}"
    );
}

#[test]
fn dc_of_the_simulated_centripetal_term_matches_eq8_for_small_amplitudes() {
    // the triad at r = x̂ without bias reads f + ω×(ω×r) + ω̇×r; the DC of the centripetal
    // part over whole periods is −(Σyy + Σzz) = −(γm²Ω²/2 + 3γm²θm²Ω²/8) (eq. 8)
    let dir = tempfile::tempdir().unwrap();
    simulate(
        dir.path(),
        "c.csv",
        &[
            "--scenario",
            "vibration",
            "--freq",
            "2",
            "--amplitude",
            "1",
            "--duration",
            "2",
            "--rate",
            "1000",
            "--accel-bias",
            "0",
        ],
    );
    let (h, rows) = read_csv(&dir.path().join("c.csv"));
    let c = |n: &str| col(&h, n);
    // samples 0 … 1999: exactly four periods
    let n = rows.len() - 1;
    let mut dc = [0.0; 3];
    for row in &rows[..n] {
        let wd = [row[c("true_wdx")], row[c("true_wdy")], row[c("true_wdz")]];
        // ω̇ × x̂ = (0, ω̇z, −ω̇y)
        let tan = [0.0, wd[2], -wd[1]];
        for (i, a) in ["x", "y", "z"].iter().enumerate() {
            dc[i] += row[c(&format!("f{a}"))] - row[c(&format!("true_f{a}"))] - tan[i];
        }
    }
    let dc = dc.map(|v| v / n as f64);
    let (g, w) = (1f64.to_radians(), std::f64::consts::TAU * 2.0);
    let eq8 = -(g * g * w * w / 2.0 + 3.0 * g * g * g * g * w * w / 8.0);
    assert!((dc[0] / eq8 - 1.0).abs() < 1e-3, "{} vs {eq8}", dc[0]);
    // the off-axis DCs are second order smaller (the mean rate is along z)
    assert!(
        dc[1].abs() < 1e-3 * eq8.abs() && dc[2].abs() < 2e-2 * eq8.abs(),
        "{dc:?}"
    );
}

#[test]
fn gyro_noise_option_adds_white_noise_of_that_std() {
    let dir = tempfile::tempdir().unwrap();
    simulate(
        dir.path(),
        "n.csv",
        &[
            "--scenario",
            "high-dynamic",
            "--duration",
            "20",
            "--rate",
            "100",
            "--gyro-noise",
            "0.002",
            "--gyro-error=0,0,-0.01",
        ],
    );
    let (h, rows) = read_csv(&dir.path().join("n.csv"));
    let (g, t) = (col(&h, "wz"), col(&h, "true_wz"));
    let e: Vec<f64> = rows.iter().map(|r| r[g] - r[t]).collect();
    let n = e.len() as f64;
    let mean = e.iter().sum::<f64>() / n;
    let std = (e.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    // 2001 samples: the std of the mean is 4.5e-5, of the std 1.6 %
    assert!((mean + 0.01).abs() < 2e-4, "{mean}");
    assert!((std / 0.002 - 1.0).abs() < 0.07, "{std}");
}

/// Simulate with `extra`, solve with `solve_args`, and return the ω̇x errors (wdx − true_wdx)
/// row by row.
fn round_trip(preset: &str, extra: &[&str], solve_args: &[&str]) -> Vec<[f64; 3]> {
    let dir = tempfile::tempdir().unwrap();
    let mut args = vec![
        "simulate", "--preset", preset, "--arm", "0.05", "--seed", "11", "--output", "s.csv",
    ];
    args.extend_from_slice(extra);
    ok(&leverarm(dir.path(), &args));
    let mut solve = vec![
        "solve", "--preset", preset, "--arm", "0.05", "--input", "s.csv", "--output", "w.csv",
    ];
    solve.extend_from_slice(solve_args);
    ok(&leverarm(dir.path(), &solve));
    let (hs, sim) = read_csv(&dir.path().join("s.csv"));
    let (hw, est) = read_csv(&dir.path().join("w.csv"));
    assert_eq!(sim.len(), est.len());
    let tw = [
        col(&hs, "true_wdx"),
        col(&hs, "true_wdy"),
        col(&hs, "true_wdz"),
    ];
    let ew = [col(&hw, "wdx"), col(&hw, "wdy"), col(&hw, "wdz")];
    sim.iter()
        .zip(&est)
        .map(|(s, e)| {
            assert_eq!(s[0], e[col(&hw, "t")]);
            [0, 1, 2].map(|i| e[ew[i]] - s[tw[i]])
        })
        .collect()
}

#[test]
fn simulate_then_solve_gyro_free_is_within_the_bias_budget() {
    // paper error models: the gyro-free estimate is exact but for K b, a constant whose std
    // per axis is σ_b/(√2 l) (eq. 25)
    let budget = SIGMA_B / (2f64.sqrt() * 0.05);
    let e = round_trip(
        "config1",
        &[
            "--scenario",
            "vibration",
            "--freq",
            "5",
            "--duration",
            "2",
            "--rate",
            "400",
        ],
        &[],
    );
    let first = e[0];
    for (k, v) in e.iter().enumerate() {
        for i in 0..3 {
            assert!(
                (v[i] - first[i]).abs() < 1e-9,
                "row {k}: the error must be the constant K b"
            );
        }
    }
    assert!(first.iter().all(|v| v.abs() < 5.0 * budget), "{first:?}");
    assert!(
        first.iter().any(|v| v.abs() > 1e-6),
        "the biases were applied"
    );

    // with accelerometer white noise σ the error spreads by σ/(√2 l) around K b
    let sigma = 2e-3;
    let e = round_trip(
        "config1",
        &[
            "--scenario",
            "low-dynamic",
            "--duration",
            "40",
            "--rate",
            "100",
            "--accel-noise",
            "2e-3",
        ],
        &[],
    );
    let n = e.len() as f64;
    for i in 0..3 {
        let mean = e.iter().map(|v| v[i]).sum::<f64>() / n;
        let std = (e.iter().map(|v| (v[i] - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        let want = sigma / (2f64.sqrt() * 0.05);
        // 4001 samples: the std's relative std is 1.1 %
        assert!((std / want - 1.0).abs() < 0.05, "axis {i}: {std} vs {want}");
        assert!(mean.abs() < 5.0 * budget);
    }
}

#[test]
fn simulate_then_solve_gyro_aided_matches_eq27() {
    // configuration 2, high dynamic, paper errors: ω̇x error = K b − (ωyΔωz + ωzΔωy + ΔωyΔωz)
    // with ω = α t on every axis; the bias part is constant, the gyro part is known exactly
    let e = round_trip(
        "config2",
        &[
            "--scenario",
            "high-dynamic",
            "--duration",
            "100",
            "--rate",
            "10",
        ],
        &["--mode", "gyro-aided"],
    );
    let alpha = 0.5f64.to_radians();
    let gyro = |t: f64| -(2.0 * alpha * t * DW + DW * DW);
    let bias = e[0][0] - gyro(0.0);
    assert!(bias.abs() < 5.0 * SIGMA_B / (2f64.sqrt() * 0.05));
    for (k, v) in e.iter().enumerate() {
        let t = k as f64 / 10.0;
        assert!(
            (v[0] - bias - gyro(t)).abs() < 1e-9,
            "row {k}: {} vs {}",
            v[0],
            bias + gyro(t)
        );
    }
}

#[test]
fn simulate_output_feeds_compensate_unchanged() {
    // ideal accelerometers, the paper's gyro: mechanical compensation with the array's ω̇
    // leaves only the gyro-error residual W(ω) r − W(ω + Δω) r, at most 2|ω||Δω| + |Δω|² per
    // axis (here exactly 4ωΔω + 2Δω² on x, with ω = ω (1,1,1), Δω = Δω (1,1,1), r = x̂)
    let dir = tempfile::tempdir().unwrap();
    simulate(
        dir.path(),
        "s.csv",
        &[
            "--scenario",
            "high-dynamic",
            "--duration",
            "20",
            "--rate",
            "100",
            "--accel-bias",
            "0",
        ],
    );
    ok(&leverarm(
        dir.path(),
        &[
            "compensate",
            "--lever-arm",
            "1,0,0",
            "--rate",
            "100",
            "--centripetal",
            "mechanical",
            "--tangential",
            "array",
            "--preset",
            "config1",
            "--arm",
            "0.05",
            "--input",
            "s.csv",
            "--output",
            "c.csv",
        ],
    ));
    let (hs, sim) = read_csv(&dir.path().join("s.csv"));
    let text = std::fs::read_to_string(dir.path().join("c.csv")).unwrap();
    let mut lines = text.lines();
    let hc: Vec<&str> = lines.next().unwrap().split(',').collect();
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), sim.len());
    let at = |n: &str| hc.iter().position(|h| *h == n).unwrap();
    for (k, (s, c)) in sim.iter().zip(&rows).enumerate() {
        let w = s[col(&hs, "true_wx")];
        let bound = 6.0 * w * DW + 3.0 * DW * DW + 1e-9;
        for a in ["x", "y", "z"] {
            let f: f64 = c[at(&format!("f{a}"))].parse().unwrap();
            let t = s[col(&hs, &format!("true_f{a}"))];
            assert!((f - t).abs() <= bound, "row {k} f{a}: {f} vs {t}");
        }
        let fx: f64 = c[at("fx")].parse().unwrap();
        let want = 4.0 * w * DW + 2.0 * DW * DW;
        assert!(
            (fx - s[col(&hs, "true_fx")] - want).abs() < 1e-9,
            "row {k}: x residual {} vs {want}",
            fx - s[col(&hs, "true_fx")]
        );
    }
}

#[test]
fn bad_input_exits_non_zero_with_one_line_and_no_output() {
    let dir = tempfile::tempdir().unwrap();
    let base = [
        "simulate", "--preset", "config1", "--arm", "0.05", "--seed", "1",
    ];
    let run = |extra: &[&str]| {
        let mut a: Vec<&str> = base.to_vec();
        a.extend_from_slice(extra);
        a.extend_from_slice(&["--output", "out.csv"]);
        leverarm(dir.path(), &a)
    };
    let ramp = ["--duration", "1", "--rate", "10"];
    let with = |s: &[&str]| -> Vec<String> {
        s.iter()
            .chain(ramp.iter())
            .map(|s| (*s).to_owned())
            .collect()
    };

    fails(
        &run(&strs(&with(&["--scenario", "spinning"]))),
        2,
        &["spinning"],
    );
    fails(
        &run(&[
            "--scenario",
            "low-dynamic",
            "--duration",
            "1",
            "--rate",
            "0",
        ]),
        2,
        &["--rate"],
    );
    fails(
        &run(&[
            "--scenario",
            "low-dynamic",
            "--duration",
            "1",
            "--rate",
            "-5",
        ]),
        2,
        &["--rate"],
    );
    fails(
        &run(&[
            "--scenario",
            "low-dynamic",
            "--duration",
            "0",
            "--rate",
            "10",
        ]),
        2,
        &["--duration"],
    );
    fails(
        &run(&[
            "--scenario",
            "low-dynamic",
            "--duration",
            "nan",
            "--rate",
            "10",
        ]),
        2,
        &["--duration"],
    );
    fails(
        &run(&strs(&with(&["--scenario", "vibration"]))),
        2,
        &["--freq", "required"],
    );
    fails(
        &run(&strs(&with(&["--scenario", "low-dynamic", "--freq", "2"]))),
        2,
        &["--freq", "vibration"],
    );
    fails(
        &run(&strs(&with(&["--scenario", "vibration", "--freq", "0"]))),
        2,
        &["--freq"],
    );
    fails(
        &run(&strs(&with(&[
            "--scenario",
            "low-dynamic",
            "--gyro-noise",
            "-1",
        ]))),
        2,
        &["--gyro-noise"],
    );
    fails(
        &run(&strs(&with(&[
            "--scenario",
            "low-dynamic",
            "--lever-arm",
            "1,2",
        ]))),
        2,
        &["--lever-arm"],
    );
    fails(
        &run(&[
            "--scenario",
            "low-dynamic",
            "--duration",
            "1e9",
            "--rate",
            "1e3",
        ]),
        2,
        &["--duration", "exceeds"],
    );
    // no layout
    let o = leverarm(
        dir.path(),
        &[
            "simulate",
            "--scenario",
            "low-dynamic",
            "--duration",
            "1",
            "--rate",
            "10",
            "--seed",
            "1",
            "--output",
            "out.csv",
        ],
    );
    fails(&o, 2, &["--layout"]);
    assert!(files(dir.path()).is_empty(), "{:?}", files(dir.path()));
    // an unwritable output: the directory does not exist
    let o = leverarm(
        dir.path(),
        &[
            "simulate",
            "--preset",
            "config1",
            "--arm",
            "0.05",
            "--scenario",
            "low-dynamic",
            "--duration",
            "1",
            "--rate",
            "10",
            "--seed",
            "1",
            "--output",
            "missing/out.csv",
        ],
    );
    fails(&o, 1, &["out.csv"]);
    assert!(files(dir.path()).is_empty(), "{:?}", files(dir.path()));
}
