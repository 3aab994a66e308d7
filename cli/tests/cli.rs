//! End-to-end tests of the `leverarm` binary: each runs the built executable in a temporary
//! directory and checks its stdout, stderr, exit code and the files it leaves.

use leverarm::array::{AccelArray, Layout, config1, config2, tetrahedron};
use leverarm::model::readings;
use nalgebra::Vector3;

mod common;
use common::{files, input_error, leverarm, ok, parse_csv, write};

/// σ = 1e-4 g, the CLI's default accelerometer noise (m/s²).
const SIGMA: f64 = 9.80665e-4;

/// A body motion at sample k: specific force, rate, angular acceleration.
fn motion(k: usize) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
    let t = k as f64 * 0.01;
    let f = Vector3::new(
        0.3 * (2.1 * t).sin(),
        -0.2 + 0.1 * (0.7 * t).cos(),
        -9.8 + 0.5 * (3.0 * t).sin(),
    );
    let w = Vector3::new(
        1.5 * (1.3 * t + 0.2).sin(),
        -2.0 * (0.9 * t).cos(),
        0.7 + 0.4 * (2.7 * t).sin(),
    );
    let wd = Vector3::new(
        4.0 * (1.1 * t).cos(),
        -3.0 * (2.3 * t + 1.0).sin(),
        2.5 * (0.5 * t).sin() - 1.0,
    );
    (f, w, wd)
}

const ROWS: usize = 60;

/// A CSV of noise-free readings of `layout` for [`motion`]: columns in a scrambled order
/// with an extra column, `t` and `wx,wy,wz` included. `corrupt` replaces one cell
/// (line number, column name, text).
fn readings_csv(layout: &Layout, corrupt: Option<(usize, &str, &str)>) -> String {
    let n = layout.len();
    let mut names: Vec<String> = (1..=n).rev().map(|i| format!("a{i}")).collect();
    names.insert(1, "wz".into());
    names.insert(2, "t".into());
    names.insert(3, "note".into());
    names.push("wx".into());
    names.insert(4, "wy".into());
    let mut text = names.join(",") + "\n";
    for k in 0..ROWS {
        let (f, w, wd) = motion(k);
        let a = readings(layout, &f, &w, &wd);
        let line = k + 2;
        let cells: Vec<String> = names
            .iter()
            .map(|name| {
                if let Some((l, c, v)) = corrupt
                    && l == line
                    && c == name
                {
                    return v.to_owned();
                }
                match name.as_str() {
                    "t" => format!("{}", k as f64 * 0.01),
                    "note" => "x".to_owned(),
                    "wx" => format!("{}", w.x),
                    "wy" => format!("{}", w.y),
                    "wz" => format!("{}", w.z),
                    a_i => {
                        let i: usize = a_i[1..].parse().unwrap();
                        format!("{:e}", a[i - 1])
                    }
                }
            })
            .collect();
        text += &cells.join(",");
        text += "\n";
    }
    text
}

fn json(text: &str) -> serde_json::Value {
    serde_json::from_str(text).unwrap_or_else(|e| panic!("not JSON ({e}): {text}"))
}

fn vec3(v: &serde_json::Value) -> [f64; 3] {
    let a = v.as_array().unwrap_or_else(|| panic!("not an array: {v}"));
    assert_eq!(a.len(), 3);
    [0, 1, 2].map(|k| a[k].as_f64().unwrap())
}

fn mat3(v: &serde_json::Value) -> [[f64; 3]; 3] {
    let a = v.as_array().unwrap_or_else(|| panic!("not an array: {v}"));
    assert_eq!(a.len(), 3);
    [0, 1, 2].map(|r| vec3(&a[r]))
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * b.abs().max(a.abs())
}

// ------------------------------------------------------------------------------------------
// layout
// ------------------------------------------------------------------------------------------

#[test]
fn layout_json_round_trips_through_layout_option() {
    let dir = tempfile::tempdir().unwrap();
    for (preset, layout) in [
        ("config1", config1(0.05).unwrap()),
        ("config2", config2(0.05).unwrap()),
        ("tetrahedron", tetrahedron(0.05).unwrap()),
    ] {
        let printed = ok(&leverarm(
            dir.path(),
            &["layout", "--preset", preset, "--arm", "0.05"],
        ));
        let parsed: Layout = serde_json::from_str(&printed).unwrap();
        assert_eq!(parsed, layout, "{preset}: bit-for-bit equal");

        // JSON file → the same output
        write(dir.path(), "l.json", &printed);
        let again = ok(&leverarm(dir.path(), &["layout", "--layout", "l.json"]));
        assert_eq!(again, printed, "{preset} via JSON");

        // TOML file, and a file without an extension holding TOML, → the same output
        let toml_text = toml::to_string(&layout).unwrap();
        write(dir.path(), "l.toml", &toml_text);
        write(dir.path(), "l", &toml_text);
        for name in ["l.toml", "l"] {
            let out = ok(&leverarm(dir.path(), &["layout", "--layout", name]));
            assert_eq!(out, printed, "{preset} via {name}");
        }
    }
}

#[test]
fn layout_file_normalises_axes_and_keeps_noise() {
    let dir = tempfile::tempdir().unwrap();
    write(
        dir.path(),
        "l.json",
        r#"{"accelerometers":[{"position":[0,0,0],"axis":[0,3,4],"noise_std":0.002},
            {"position":[1,0,0],"axis":[0,0,-2]}]}"#,
    );
    let printed = ok(&leverarm(dir.path(), &["layout", "--layout", "l.json"]));
    let v = json(&printed);
    assert_eq!(vec3(&v["accelerometers"][0]["axis"]), [0.0, 0.6, 0.8]);
    assert_eq!(v["accelerometers"][0]["noise_std"].as_f64(), Some(0.002));
    assert_eq!(vec3(&v["accelerometers"][1]["axis"]), [0.0, 0.0, -1.0]);
    assert!(v["accelerometers"][1].get("noise_std").is_none());
}

#[test]
fn layout_numbers_round_trip_bit_for_bit() {
    // numbers whose shortest decimal form is long, and that a fast float parser mis-rounds
    let xs = [
        0.1 + 0.2,
        7.850462293418881e-16,
        1.0 / 3.0,
        -2.0f64.sqrt() / 7.0,
    ];
    let dir = tempfile::tempdir().unwrap();
    let text = format!(
        r#"{{"accelerometers":[{{"position":[{:?},{:?},{:?}],"axis":[0,0,1]}},{{"position":[{:?},0,0],"axis":[1,0,0]}}]}}"#,
        xs[0], xs[1], xs[2], xs[3]
    );
    write(dir.path(), "l.json", &text);
    let v = json(&ok(&leverarm(
        dir.path(),
        &["layout", "--layout", "l.json"],
    )));
    let p0 = vec3(&v["accelerometers"][0]["position"]);
    let p1 = vec3(&v["accelerometers"][1]["position"]);
    for (got, want) in [p0[0], p0[1], p0[2], p1[0]].iter().zip(xs) {
        assert_eq!(got.to_bits(), want.to_bits(), "{got:?} vs {want:?}");
    }
}

// ------------------------------------------------------------------------------------------
// solve
// ------------------------------------------------------------------------------------------

#[test]
fn solve_config1_gyro_free_recovers_wdot() {
    let dir = tempfile::tempdir().unwrap();
    let layout = config1(0.05).unwrap();
    write(dir.path(), "in.csv", &readings_csv(&layout, None));
    let args = [
        "solve", "--preset", "config1", "--arm", "0.05", "--input", "in.csv",
    ];
    let out = ok(&leverarm(
        dir.path(),
        &[&args[..], &["--output", "out.csv"]].concat(),
    ));
    assert!(out.is_empty(), "nothing on stdout with --output: {out}");
    let text = std::fs::read_to_string(dir.path().join("out.csv")).unwrap();
    let (header, rows) = parse_csv(&text);
    assert_eq!(header, ["t", "wdx", "wdy", "wdz"]);
    assert_eq!(rows.len(), ROWS);
    let mut worst: f64 = 0.0;
    for (k, row) in rows.iter().enumerate() {
        let (_, _, wd) = motion(k);
        assert_eq!(row[0], k as f64 * 0.01, "t copied exactly");
        for j in 0..3 {
            worst = worst.max((row[1 + j] - wd[j]).abs());
        }
    }
    assert!(worst < 1e-9, "worst ω̇ error {worst}");
    // the explicit mode and stdout give the same bytes
    let stdout_run = ok(&leverarm(
        dir.path(),
        &[&args[..], &["--mode", "gyro-free"]].concat(),
    ));
    assert_eq!(stdout_run, text);
    assert_eq!(files(dir.path()), ["in.csv", "out.csv"]);
}

#[test]
fn solve_config2_gyro_aided_recovers_wdot_and_force() {
    let dir = tempfile::tempdir().unwrap();
    let layout = config2(0.05).unwrap();
    write(dir.path(), "in.csv", &readings_csv(&layout, None));
    ok(&leverarm(
        dir.path(),
        &[
            "solve",
            "--preset",
            "config2",
            "--arm",
            "0.05",
            "--mode",
            "gyro-aided",
            "--input",
            "in.csv",
            "--output",
            "out.csv",
        ],
    ));
    let (header, rows) = parse_csv(&std::fs::read_to_string(dir.path().join("out.csv")).unwrap());
    assert_eq!(header, ["t", "wdx", "wdy", "wdz", "fx", "fy", "fz"]);
    assert_eq!(rows.len(), ROWS);
    for (k, row) in rows.iter().enumerate() {
        let (f, _, wd) = motion(k);
        for j in 0..3 {
            assert!((row[1 + j] - wd[j]).abs() < 1e-9, "row {k} ω̇ {j}: {row:?}");
            assert!((row[4 + j] - f[j]).abs() < 1e-9, "row {k} f {j}: {row:?}");
        }
    }
}

#[test]
fn solve_without_t_column_and_from_a_layout_file() {
    let dir = tempfile::tempdir().unwrap();
    let layout = tetrahedron(0.1).unwrap();
    write(
        dir.path(),
        "tet.json",
        &serde_json::to_string(&layout).unwrap(),
    );
    // only the a-columns, in order, no t
    let mut text: String = (1..=12)
        .map(|i| format!("a{i}"))
        .collect::<Vec<_>>()
        .join(",");
    text += "\n";
    for k in 0..5 {
        let (f, w, wd) = motion(k);
        let a = readings(&layout, &f, &w, &wd);
        text += &a
            .iter()
            .map(|v| v.to_string())
            .collect::<Vec<_>>()
            .join(",");
        text += "\n";
    }
    write(dir.path(), "in.csv", &text);
    let out = ok(&leverarm(
        dir.path(),
        &["solve", "--layout", "tet.json", "--input", "in.csv"],
    ));
    let (header, rows) = parse_csv(&out);
    assert_eq!(header, ["wdx", "wdy", "wdz"]);
    for (k, row) in rows.iter().enumerate() {
        let (_, _, wd) = motion(k);
        for j in 0..3 {
            assert!((row[j] - wd[j]).abs() < 1e-9, "row {k}: {row:?}");
        }
    }
    assert_eq!(rows.len(), 5);
}

#[test]
fn solve_config2_gyro_free_fails_suggesting_gyro_aided() {
    let dir = tempfile::tempdir().unwrap();
    write(
        dir.path(),
        "in.csv",
        &readings_csv(&config2(0.05).unwrap(), None),
    );
    let o = leverarm(
        dir.path(),
        &[
            "solve", "--preset", "config2", "--arm", "0.05", "--input", "in.csv", "--output",
            "out.csv",
        ],
    );
    input_error(&o, &["gyro-aided", "not identifiable"]);
    assert_eq!(files(dir.path()), ["in.csv"]);
}

// ------------------------------------------------------------------------------------------
// budget
// ------------------------------------------------------------------------------------------

const KEYS: [&str; 15] = [
    "mode",
    "sensors",
    "identifiable",
    "observable_rank",
    "condition_number",
    "wdot_covariance",
    "wdot_std",
    "force_covariance",
    "gyro_sensitivity",
    "gyro_induced_wdot_error",
    "tangential_error_std",
    "differentiation_wdot_std",
    "crb_wdot_std",
    "attains_crb",
    "observable_directions",
];

/// Every key, exactly these, in this order.
fn check_keys(text: &str) -> serde_json::Value {
    let v = json(text);
    let obj = v.as_object().expect("one JSON object");
    assert_eq!(obj.len(), KEYS.len(), "{text}");
    let mut last = 0;
    for k in KEYS {
        assert!(obj.contains_key(k), "missing key {k}: {text}");
        let at = text.find(&format!("\"{k}\":")).unwrap();
        assert!(at >= last, "key {k} out of order");
        last = at;
    }
    v
}

#[test]
fn budget_config1_matches_sigma_over_root2_l() {
    let dir = tempfile::tempdir().unwrap();
    let text = ok(&leverarm(
        dir.path(),
        &["budget", "--preset", "config1", "--arm", "0.05"],
    ));
    let v = check_keys(&text);
    let expect = SIGMA / (2f64.sqrt() * 0.05);
    assert_eq!(v["mode"], "gyro-free");
    assert_eq!(v["sensors"], 6);
    assert_eq!(v["identifiable"], true);
    assert_eq!(v["observable_rank"], 3);
    assert!(close(v["condition_number"].as_f64().unwrap(), 1.0, 1e-9));
    for s in vec3(&v["wdot_std"]) {
        assert!(close(s, expect, 1e-9), "{s} vs {expect}");
    }
    for s in vec3(&v["crb_wdot_std"]) {
        assert!(close(s, expect, 1e-9), "{s} vs {expect}");
    }
    let cov = mat3(&v["wdot_covariance"]);
    for (r, row) in cov.iter().enumerate() {
        for (c, &x) in row.iter().enumerate() {
            let want = if r == c { expect * expect } else { 0.0 };
            assert!((x - want).abs() <= 1e-9 * expect * expect, "cov {r}{c} {x}");
        }
    }
    assert_eq!(v["attains_crb"], true);
    assert!(v["force_covariance"].is_null());
    assert_eq!(mat3(&v["gyro_sensitivity"]), [[0.0; 3]; 3]);
    assert_eq!(vec3(&v["gyro_induced_wdot_error"]), [0.0; 3]);
    assert!(v["tangential_error_std"].is_null());
    assert!(v["differentiation_wdot_std"].is_null());
    assert!(v["observable_directions"].is_null());
}

#[test]
fn budget_optional_terms() {
    let dir = tempfile::tempdir().unwrap();
    let l = 0.05;
    let sw = SIGMA / (2f64.sqrt() * l);
    let text = ok(&leverarm(
        dir.path(),
        &[
            "budget",
            "--preset",
            "config1",
            "--arm",
            "0.05",
            "--lever-arm=0.1,0,0",
            "--dt",
            "0.01",
            "--gyro-noise",
            "1e-3",
        ],
    ));
    let v = check_keys(&text);
    let t = vec3(&v["tangential_error_std"]);
    assert!(t[0].abs() < 1e-12 * sw, "{t:?}");
    assert!(
        close(t[1], 0.1 * sw, 1e-9) && close(t[2], 0.1 * sw, 1e-9),
        "{t:?}"
    );
    let d = v["differentiation_wdot_std"].as_f64().unwrap();
    assert!(close(d, 2f64.sqrt() * 1e-3 / 0.01, 1e-12), "{d}");
}

#[test]
fn budget_noise_own_std_wins_over_default_and_option() {
    let dir = tempfile::tempdir().unwrap();
    let l = 0.05;
    // --accel-noise sets the default
    let text = ok(&leverarm(
        dir.path(),
        &[
            "budget",
            "--preset",
            "config1",
            "--arm",
            "0.05",
            "--accel-noise",
            "1e-3",
        ],
    ));
    for s in vec3(&check_keys(&text)["wdot_std"]) {
        assert!(close(s, 1e-3 / (2f64.sqrt() * l), 1e-9), "{s}");
    }
    // sensors with their own noise_std ignore both the default and --accel-noise
    let own = config1(l).unwrap().with_noise_std(2e-3).unwrap();
    write(
        dir.path(),
        "own.json",
        &serde_json::to_string(&own).unwrap(),
    );
    for extra in [&[][..], &["--accel-noise", "1e-3"][..]] {
        let text = ok(&leverarm(
            dir.path(),
            &[&["budget", "--layout", "own.json"][..], extra].concat(),
        ));
        for s in vec3(&check_keys(&text)["wdot_std"]) {
            assert!(close(s, 2e-3 / (2f64.sqrt() * l), 1e-9), "{s}");
        }
    }
}

#[test]
fn budget_config2_gyro_aided_negative_omega_parses() {
    let dir = tempfile::tempdir().unwrap();
    let base = [
        "budget",
        "--preset",
        "config2",
        "--arm",
        "0.05",
        "--mode",
        "gyro-aided",
    ];
    let eq = ok(&leverarm(
        dir.path(),
        &[
            &base[..],
            &["--omega=-1,2,3", "--gyro-error=1e-3,-2e-3,3e-3"],
        ]
        .concat(),
    ));
    let sep = ok(&leverarm(
        dir.path(),
        &[
            &base[..],
            &["--omega", "-1,2,3", "--gyro-error", "1e-3,-2e-3,3e-3"],
        ]
        .concat(),
    ));
    assert_eq!(eq, sep, "`--omega=-1,2,3` and `--omega -1,2,3` agree");
    let v = check_keys(&eq);
    assert_eq!(v["mode"], "gyro-aided");
    assert_eq!(v["identifiable"], true);
    let (wx, wy, wz) = (-1.0, 2.0, 3.0);
    // eq. 27 linear part: ∂ω̂̇/∂ω = −[[0, ωz, ωy], [ωz, 0, ωx], [ωy, ωx, 0]]
    let want = [[0.0, -wz, -wy], [-wz, 0.0, -wx], [-wy, -wx, 0.0]];
    let got = mat3(&v["gyro_sensitivity"]);
    for r in 0..3 {
        for c in 0..3 {
            assert!((got[r][c] - want[r][c]).abs() < 1e-9, "{got:?}");
        }
    }
    // eq. 27 exact: −[ωy Δz + ωz Δy + Δy Δz, ωz Δx + ωx Δz + Δz Δx, ωx Δy + ωy Δx + Δx Δy]
    let (dx, dy, dz) = (1e-3, -2e-3, 3e-3);
    let want = [
        -(wy * dz + wz * dy + dy * dz),
        -(wz * dx + wx * dz + dz * dx),
        -(wx * dy + wy * dx + dx * dy),
    ];
    let got = vec3(&v["gyro_induced_wdot_error"]);
    for k in 0..3 {
        assert!((got[k] - want[k]).abs() < 1e-12, "{got:?} vs {want:?}");
    }
    let fcov = mat3(&v["force_covariance"]);
    assert!(fcov[0][0] > 0.0 && fcov[1][1] > 0.0 && fcov[2][2] > 0.0);
    let expect = SIGMA / (2f64.sqrt() * 0.05);
    for s in vec3(&v["wdot_std"]) {
        assert!(close(s, expect, 1e-9), "{s}");
    }
}

#[test]
fn budget_not_identifiable_exits_zero_with_nulls() {
    let dir = tempfile::tempdir().unwrap();
    let text = ok(&leverarm(
        dir.path(),
        &[
            "budget",
            "--preset",
            "config2",
            "--arm",
            "0.05",
            "--dt",
            "0.01",
            "--gyro-noise",
            "1e-3",
        ],
    ));
    let v = check_keys(&text);
    assert_eq!(v["mode"], "gyro-free");
    assert_eq!(v["identifiable"], false);
    assert_eq!(v["observable_rank"], 0);
    assert!(v["condition_number"].is_null());
    assert_eq!(v["observable_directions"], serde_json::json!([]));
    for k in [
        "wdot_covariance",
        "wdot_std",
        "force_covariance",
        "gyro_sensitivity",
        "gyro_induced_wdot_error",
        "tangential_error_std",
        "crb_wdot_std",
        "attains_crb",
    ] {
        assert!(v[k].is_null(), "{k} should be null: {text}");
    }
    // the differentiation baseline does not depend on the layout
    assert!(v["differentiation_wdot_std"].as_f64().is_some());

    // a planar layout observes only ω̇ about its normal: rank 1, direction ±z
    let planar = Layout::from_arrays(
        &[
            [0.1, 0.0, 0.0],
            [-0.1, 0.0, 0.0],
            [0.0, 0.1, 0.0],
            [0.0, -0.1, 0.0],
            [0.1, 0.1, 0.0],
        ],
        &[
            [0.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, -1.0, 0.0],
        ],
    )
    .unwrap();
    write(
        dir.path(),
        "planar.json",
        &serde_json::to_string(&planar).unwrap(),
    );
    let text = ok(&leverarm(
        dir.path(),
        &["budget", "--layout", "planar.json", "--mode", "gyro-aided"],
    ));
    let v = check_keys(&text);
    assert_eq!(v["identifiable"], false);
    let dirs = v["observable_directions"].as_array().unwrap();
    assert_eq!(dirs.len(), v["observable_rank"].as_u64().unwrap() as usize);
    assert_eq!(dirs.len(), 1, "{text}");
    let d = vec3(&dirs[0]);
    assert!((d[2].abs() - 1.0).abs() < 1e-9, "{d:?}");
    assert!(v["wdot_std"].is_null());
}

// ------------------------------------------------------------------------------------------
// bad input: exit 2, one line naming the field, no output file
// ------------------------------------------------------------------------------------------

/// Run a failing solve in a fresh directory holding `files_in` and check that it reports
/// `needles` and leaves no output (nor temporary) file.
fn solve_fails(files_in: &[(&str, &str)], args: &[&str], needles: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    for (name, text) in files_in {
        write(dir.path(), name, text);
    }
    let o = leverarm(
        dir.path(),
        &[&["solve"][..], args, &["--output", "out.csv"]].concat(),
    );
    input_error(&o, needles);
    let mut expect: Vec<String> = files_in.iter().map(|(n, _)| n.to_string()).collect();
    expect.sort();
    assert_eq!(files(dir.path()), expect, "no output file left");
}

fn good_csv() -> String {
    readings_csv(&config1(0.05).unwrap(), None)
}

const PRESET: [&str; 4] = ["--preset", "config1", "--arm", "0.05"];

#[test]
fn bad_layout_files() {
    let csv = good_csv();
    let input = ["--input", "in.csv"];
    // missing file
    solve_fails(
        &[("in.csv", &csv)],
        &["--layout", "missing.json", "--input", "in.csv"],
        &["missing.json", "cannot read"],
    );
    // malformed JSON: line and column
    solve_fails(
        &[
            ("in.csv", &csv),
            (
                "bad.json",
                "{\"accelerometers\": [\n  {\"position\": [0, 0, 0], \"axis\": [1, 0 0]}]}",
            ),
        ],
        &[&["--layout", "bad.json"][..], &input].concat(),
        &["bad.json", "line 2, column"],
    );
    // malformed TOML: line and column
    solve_fails(
        &[
            ("in.csv", &csv),
            (
                "bad.toml",
                "[[accelerometers]]\nposition = [0, 0, 0]\naxis = [1, 0, =]\n",
            ),
        ],
        &[&["--layout", "bad.toml"][..], &input].concat(),
        &["bad.toml", "line 3, column"],
    );
    // a zero sensing axis names the sensor
    solve_fails(
        &[
            ("in.csv", &csv),
            (
                "zero.json",
                r#"{"accelerometers":[{"position":[0,0,0],"axis":[1,0,0]},{"position":[1,0,0],"axis":[0,0,0]}]}"#,
            ),
        ],
        &[&["--layout", "zero.json"][..], &input].concat(),
        &[
            "zero.json",
            "sensor a2",
            "axis must have a length of at least 1e-9",
        ],
    );
    // an unknown field (deny_unknown_fields) is named
    solve_fails(
        &[
            ("in.csv", &csv),
            (
                "gain.toml",
                "[[accelerometers]]\nposition = [0, 0, 0]\naxis = [1, 0, 0]\ngain = 2\n",
            ),
        ],
        &[&["--layout", "gain.toml"][..], &input].concat(),
        &["gain.toml", "gain"],
    );
}

#[test]
fn bad_csv_inputs() {
    let layout = config1(0.05).unwrap();
    let args = [&PRESET[..], &["--input", "in.csv"]].concat();
    // missing input file
    solve_fails(&[], &args, &["in.csv", "cannot read"]);
    // missing column a3 (renamed in the header)
    let csv = good_csv().replacen("a3", "a9", 1);
    solve_fails(&[("in.csv", &csv)], &args, &["in.csv", "missing column a3"]);
    // gyro-aided needs wz
    let csv = readings_csv(&config2(0.05).unwrap(), None).replacen("wz", "w_z", 1);
    solve_fails(
        &[("in.csv", &csv)],
        &[
            "--preset",
            "config2",
            "--arm",
            "0.05",
            "--mode",
            "gyro-aided",
            "--input",
            "in.csv",
        ],
        &["missing column wz"],
    );
    // a line with a field too few, late in the file (earlier rows were already solved)
    let mut lines: Vec<String> = good_csv().lines().map(str::to_owned).collect();
    let cut = lines[40].rfind(',').unwrap();
    lines[40].truncate(cut);
    let csv = lines.join("\n") + "\n";
    solve_fails(
        &[("in.csv", &csv)],
        &args,
        &["in.csv", "line 41", "expected 11 fields", "found 10"],
    );
    // unparsable value at line/column
    let csv = readings_csv(&layout, Some((30, "a2", "1.2.3")));
    solve_fails(
        &[("in.csv", &csv)],
        &args,
        &["in.csv", "line 30", "column `a2`", "1.2.3"],
    );
    // NaN and infinity are errors
    for bad in ["NaN", "inf", "-1e400"] {
        let csv = readings_csv(&layout, Some((55, "a5", bad)));
        solve_fails(
            &[("in.csv", &csv)],
            &args,
            &["line 55", "column `a5`", "not finite"],
        );
    }
    // empty cell
    let csv = readings_csv(&layout, Some((3, "a1", "")));
    solve_fails(
        &[("in.csv", &csv)],
        &args,
        &["line 3", "column `a1`", "empty"],
    );
    // empty file
    solve_fails(&[("in.csv", "")], &args, &["in.csv", "header"]);
    // `t` is checked when present, ignored columns are not
    let csv = readings_csv(&layout, Some((7, "t", "soon")));
    solve_fails(&[("in.csv", &csv)], &args, &["line 7", "column `t`"]);
}

#[test]
fn ignored_columns_may_hold_anything_and_trailing_newline_is_fine() {
    let dir = tempfile::tempdir().unwrap();
    // wx is not read gyro-free, `note` never: junk there does not matter
    let csv = readings_csv(&config1(0.05).unwrap(), Some((9, "wx", "junk")));
    write(dir.path(), "in.csv", &(csv + "\n"));
    let out = ok(&leverarm(
        dir.path(),
        &[&["solve"][..], &PRESET, &["--input", "in.csv"]].concat(),
    ));
    assert_eq!(parse_csv(&out).1.len(), ROWS);
}

#[test]
fn failed_solve_leaves_an_existing_output_untouched() {
    let dir = tempfile::tempdir().unwrap();
    let csv = readings_csv(&config1(0.05).unwrap(), Some((50, "a6", "oops")));
    write(dir.path(), "in.csv", &csv);
    write(dir.path(), "out.csv", "previous\n");
    let o = leverarm(
        dir.path(),
        &[
            &["solve"][..],
            &PRESET,
            &["--input", "in.csv", "--output", "out.csv"],
        ]
        .concat(),
    );
    input_error(&o, &["line 50", "column `a6`"]);
    assert_eq!(
        std::fs::read_to_string(dir.path().join("out.csv")).unwrap(),
        "previous\n"
    );
    assert_eq!(files(dir.path()), ["in.csv", "out.csv"]);
}

#[test]
fn bad_option_values() {
    let dir = tempfile::tempdir().unwrap();
    let csv = good_csv();
    write(dir.path(), "in.csv", &csv);
    let cases: Vec<(Vec<&str>, Vec<&str>)> = vec![
        (
            vec!["budget", "--preset", "config1", "--arm", "-0.05"],
            vec!["--arm", "must be in [1e-6, 1000] m"],
        ),
        (
            vec!["budget", "--preset", "config1", "--arm=-0.05"],
            vec!["--arm", "must be in [1e-6, 1000] m"],
        ),
        (
            vec!["budget", "--preset", "config1", "--arm", "0"],
            vec!["--arm"],
        ),
        (
            vec!["layout", "--preset", "config1", "--arm", "nan"],
            vec!["--arm", "not finite"],
        ),
        (
            vec![
                "budget",
                "--preset",
                "config1",
                "--arm",
                "0.05",
                "--accel-noise",
                "0",
            ],
            vec!["--accel-noise", "must be in"],
        ),
        (
            vec![
                "budget",
                "--preset",
                "config1",
                "--arm",
                "0.05",
                "--omega=1,2",
            ],
            vec!["--omega", "3 comma-separated", "found 2"],
        ),
        (
            vec![
                "budget",
                "--preset",
                "config1",
                "--arm",
                "0.05",
                "--lever-arm=1,x,3",
            ],
            vec!["--lever-arm", "component y"],
        ),
        (
            vec![
                "budget", "--preset", "config1", "--arm", "0.05", "--dt", "0.01",
            ],
            vec!["--gyro-noise"],
        ),
        (
            vec![
                "budget",
                "--preset",
                "config1",
                "--arm",
                "0.05",
                "--dt",
                "-1",
                "--gyro-noise",
                "1",
            ],
            vec!["--dt", "must be in"],
        ),
        (
            vec!["budget", "--preset", "config3", "--arm", "0.05"],
            vec!["--preset", "config3"],
        ),
        (vec!["layout", "--preset", "config1"], vec!["--arm"]),
        (
            vec![
                "layout", "--layout", "x.json", "--preset", "config1", "--arm", "1",
            ],
            vec!["--layout", "--preset"],
        ),
        (
            vec![
                "budget", "--preset", "config1", "--arm", "0.05", "--mode", "gyro",
            ],
            vec!["--mode", "gyro-aided"],
        ),
    ];
    for (args, needles) in cases {
        let o = leverarm(dir.path(), &args);
        input_error(&o, &needles);
    }
    // the same through solve leaves no output file
    for (bad, needle) in [
        (&["--preset", "config1", "--arm", "-0.05"][..], "--arm"),
        (
            &["--preset", "config1", "--arm", "0.05", "--accel-noise", "0"][..],
            "--accel-noise",
        ),
        (&["--preset", "config3", "--arm", "0.05"][..], "--preset"),
    ] {
        solve_fails(
            &[("in.csv", &csv)],
            &[bad, &["--input", "in.csv"]].concat(),
            &[needle],
        );
    }
}

#[test]
fn zero_noise_std_in_a_layout_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let zero = config1(0.05).unwrap().with_noise_std(0.0).unwrap();
    write(dir.path(), "z.json", &serde_json::to_string(&zero).unwrap());
    let o = leverarm(dir.path(), &["budget", "--layout", "z.json"]);
    input_error(&o, &["sensor a1", "noise"]);
}
