//! `leverarm budget` end to end: the keys in order, σ/(√2 l) for configuration 1, the
//! optional terms, the noise a sensor's own std overrides, negative vectors, and a layout
//! that is not identifiable (exit 0 with nulls).

mod common;

use leverarm::array::{Layout, config1};

use common::data::*;
use common::{leverarm, ok, write};

// ------------------------------------------------------------------------------------------
// budget
// ------------------------------------------------------------------------------------------

const KEYS: [&str; 17] = [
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
    "gyro_noise_wdot_std",
    "total_wdot_rms",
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

#[test]
fn budget_gyro_noise_joins_the_total_gyro_aided() {
    let dir = tempfile::tempdir().unwrap();
    let (sigma_g, l) = (1e-3, 0.05);
    let text = ok(&leverarm(
        dir.path(),
        &[
            "budget",
            "--preset",
            "config2",
            "--arm",
            "0.05",
            "--mode",
            "gyro-aided",
            "--omega=0,0,3",
            "--gyro-noise",
            "1e-3",
        ],
    ));
    let v = check_keys(&text);
    // configuration 2 at ω = (0, 0, 3): the ω̇ error rows of ∂ω̂̇/∂ω are (0, −3, 0), (−3, 0, 0)
    // and 0 (eq. 27 with the gyro error a white noise)
    let g = vec3(&v["gyro_noise_wdot_std"]);
    let w = vec3(&v["wdot_std"]);
    let total = vec3(&v["total_wdot_rms"]);
    // the default accelerometer σ, 1e-4 g, over √2 l (eq. 25 holds for configuration 2 too)
    let sw = 1e-4 * 9.80665 / (2f64.sqrt() * l);
    for (k, expected) in [3.0 * sigma_g, 3.0 * sigma_g, 0.0].into_iter().enumerate() {
        assert!((g[k] - expected).abs() <= 1e-12, "{g:?}");
        assert!(close(w[k], sw, 1e-9), "{w:?}");
        assert!(
            close(total[k], (sw * sw + expected * expected).sqrt(), 1e-12),
            "{total:?}"
        );
    }
    // gyro-free the gyro noise serves only the differentiation baseline: it needs --dt
    let o = leverarm(
        dir.path(),
        &[
            "budget",
            "--preset",
            "config1",
            "--arm",
            "0.05",
            "--gyro-noise",
            "1e-3",
        ],
    );
    common::input_error(&o, &["--gyro-noise", "--dt"]);
}
