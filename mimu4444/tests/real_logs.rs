//! The whole run on the real MIMU4444 logs, where the data set is found ([`data`]: CI has
//! it; a user's clone does not, and the test says so and passes): every
//! file is written, and the targets the calibration meets are checked (static residual at most
//! 1.1x the noise floor, ω̇ at rest within 0.7–1.5 of its budget, positions agreeing over the
//! four logs to 0.2 mm with a reported σ within 2x of that spread). The rest is printed.

use leverarm_mimu4444::report::{SIGMA_FACTOR, SPREAD_TARGET, STATIC_TARGET, WDOT_TARGET};
use leverarm_mimu4444::run::FILES;
use leverarm_mimu4444::{RunOptions, run};
use std::io::Write;
use std::path::PathBuf;

/// Where CI keeps the data set, relative to the repository's parent directory.
const CI_DATA: &str = "shared/datasets/mimu4444";

/// The directory of the four logs: the environment variable `MIMU4444_DATA`, else the data
/// set where CI keeps it beside the repository ([`CI_DATA`]).
fn data() -> Option<PathBuf> {
    let beside = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(CI_DATA);
    let named = std::env::var_os("MIMU4444_DATA").map(PathBuf::from);
    [named, Some(beside)]
        .into_iter()
        .flatten()
        .find(|d| d.join("exp_1.bin").is_file())
}

#[test]
fn the_four_logs_calibrate_and_cross_validate() {
    let Some(dir) = data() else {
        // straight to stderr, past the harness's capture, so that `cargo test` shows it
        let _ = writeln!(
            std::io::stderr(),
            "skipped: no MIMU4444 logs (set MIMU4444_DATA to their directory; CI has \
             the data set beside the repository; the test passes without it)"
        );
        return;
    };
    let root = tempfile::tempdir().unwrap();
    let out = root.path().join("out");
    let (s, dest) = run(&RunOptions {
        data: dir,
        out: out.clone(),
        csv: false,
    })
    .unwrap();
    assert_eq!(dest, out);
    for f in FILES.iter().filter(|f| !f.ends_with(".csv")) {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    eprintln!("{report}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(json["targets"].as_array().unwrap().len(), 4);
    // the readings: every log ends without a partial packet but exp_1 (83 bytes)
    assert_eq!(s.reads[0].trailing, 83);
    assert!(
        s.reads
            .iter()
            .all(|r| r.counter_gaps == 0 && r.packets > 30_000)
    );

    let static_ratio = s.overall(|t| t.static_ratio);
    assert!(static_ratio <= STATIC_TARGET, "static {static_ratio}");
    for t in &s.targets {
        for (k, r) in t.wdot_ratio.iter().enumerate() {
            assert!(
                (WDOT_TARGET.0..=WDOT_TARGET.1).contains(r),
                "ω̇ at rest, calibrated on {}, axis {k}: {r}",
                t.calibrated_on
            );
        }
    }
    let p = &s.positions;
    assert!(
        p.spread_rms <= SPREAD_TARGET,
        "position spread {} m",
        p.spread_rms
    );
    assert!(
        p.ratio <= SIGMA_FACTOR && p.ratio >= 1.0 / SIGMA_FACTOR,
        "spread / reported σ = {}",
        p.ratio
    );
    eprintln!(
        "not targets of this test: closure median {:.3}° (target 0.1°), motion / nominal {:.3} \
         (target 0.5)",
        s.overall(|t| t.closure_median_deg),
        s.overall(|t| t.motion_ratio)
    );
}
