//! `summary.json` and `summary.md`: every number the paper states beside ours, the Monte
//! Carlo results beside their analytic predictions, the consistency checks, the settings and
//! the assumptions the paper leaves out.
//!
//! The JSON keys the reproduction promises are at the top level with plain numbers (rad/s², Hz):
//! `config2_high_dynamic_wdot_x_error_at_650s`, `config2_high_dynamic_gyro_induced_wdot_x_at_650s`,
//! `low_dynamic_rms_wdot_x_error` {`differentiation`, `config1`, `config2`},
//! `threshold_hz_by_amplitude_deg` {"1", "2", "5", "10"}, `vibration_rms_wdot_x_error`
//! {`config1`, `config2`: {Hz → value}}, `inner_arm_rms_wdot_x_error` {`config1`, `config2`:
//! {cm → value}}, then `seed`, `trials`, `assumptions`; the rest (`analytic`, `monte_carlo`,
//! `fig7`, `differentiation_ratio`, `paper`, `comparison`, `checks`, `settings`, `files`)
//! explains them. The file holds nothing that depends on the machine, the time or the output
//! path, so a seed gives the same bytes everywhere.

use super::Settings;
use super::Staging;
use super::centripetal::Fig6;
use super::common::Methods;
use super::ramps::{At650, Ramps, SingleRun};
use super::ratio::Ratio;
use super::vibration::Fig8;
use crate::PaperError;
use leverarm_tools::Num;
use leverarm_tools::json::pretty;
use serde::Serialize;
use serde::ser::{SerializeMap, Serializer};

/// A JSON object with its keys in insertion order.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Ordered(pub Vec<(String, f64)>);

impl Serialize for Ordered {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(Some(self.0.len()))?;
        for (k, v) in &self.0 {
            m.serialize_entry(k, &finite(*v))?;
        }
        m.end()
    }
}

fn finite(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

/// A key from a number: its shortest form (`1`, `2.5`).
fn key(v: f64) -> String {
    Num(v).to_string()
}

/// One number per configuration, each a map.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Configs {
    /// Configuration 1.
    pub config1: Ordered,
    /// Configuration 2.
    pub config2: Ordered,
}

#[derive(Debug, Clone, Serialize)]
struct MeanStd {
    mean: f64,
    std: f64,
}

#[derive(Debug, Clone, Serialize)]
struct Analytic {
    low_dynamic_rms_wdot_x_error: Methods,
    high_dynamic_rms_wdot_x_error: Methods,
    config2_high_dynamic_wdot_x_error_at_650s: MeanStd,
    threshold_hz_by_amplitude_deg_closed_form: Ordered,
    vibration_rms_wdot_x_error: Configs,
    inner_arm_rms_wdot_x_error: Configs,
}

#[derive(Debug, Clone, Serialize)]
struct McAt650 {
    mean: f64,
    std: f64,
    rms: f64,
    trials: usize,
}

#[derive(Debug, Clone, Serialize)]
struct MonteCarloExtra {
    high_dynamic_rms_wdot_x_error: Methods,
    config2_high_dynamic_wdot_x_error_at_650s: McAt650,
    config2_high_dynamic_gyro_induced_wdot_x_at_650s_simulated: f64,
    inner_arm_rms_wdot_x_error_5cm: TwoConfigs,
}

#[derive(Debug, Clone, Serialize)]
struct TwoConfigs {
    config1: f64,
    config2: f64,
}

#[derive(Debug, Clone, Serialize)]
struct SingleRunOut {
    seed: u64,
    trial: u64,
    rms_wdot_x_error: Methods,
    wdot_x_error_at_end: Methods,
}

#[derive(Debug, Clone, Serialize)]
struct Fig7 {
    low_dynamic: SingleRunOut,
    high_dynamic: SingleRunOut,
}

#[derive(Debug, Clone, Serialize)]
struct RatioOut {
    assumed_rate_hz: f64,
    assumed_gyro_noise_density_deg_s_sqrt_hz: f64,
    monte_carlo: f64,
    analytic: f64,
    rate_hz_for_ratio_10_by_density_deg_s_sqrt_hz: Ordered,
}

#[derive(Debug, Clone, Serialize)]
struct Checks {
    estimator_vs_closed_form_max_abs_deviation: f64,
    gyro_identical_across_arrays: bool,
    config1_error_minus_bias_effect_max_abs_deviation: f64,
    config2_650s_minus_bias_effect_and_gyro_term_abs_deviation: f64,
    config2_650s_gyro_part_simulated_minus_analytic: f64,
    fig6_low_pass_simulated_vs_analytic_max_relative_deviation: f64,
    fig6_mechanical_simulated_vs_analytic_max_relative_deviation: f64,
    fig6_threshold_strategy_over_better_method_max: f64,
    fig6_threshold_strategy_switches_while_averaging: usize,
    monte_carlo_vs_analytic_max_relative_deviation: Ordered,
    monte_carlo_statistical_tolerance_3_sigma: f64,
    config2_650s_mean_minus_gyro_part_in_standard_errors: f64,
}

/// One row of the comparison table.
#[derive(Debug, Clone, Serialize)]
pub struct Row {
    /// What is compared, with its unit.
    pub quantity: String,
    /// What the paper states ("—" when it states no number).
    pub paper: String,
    /// Ours.
    pub ours: String,
    /// How to read it.
    pub note: String,
}

#[derive(Debug, Clone, Serialize)]
struct Summary<'a> {
    title: &'static str,
    seed: u64,
    trials: usize,
    quick: bool,
    config2_high_dynamic_wdot_x_error_at_650s: f64,
    config2_high_dynamic_gyro_induced_wdot_x_at_650s: f64,
    low_dynamic_rms_wdot_x_error: Methods,
    threshold_hz_by_amplitude_deg: Ordered,
    vibration_rms_wdot_x_error: Configs,
    inner_arm_rms_wdot_x_error: Configs,
    analytic: Analytic,
    monte_carlo: MonteCarloExtra,
    fig7: Fig7,
    differentiation_ratio: RatioOut,
    paper: serde_json::Value,
    comparison: &'a [Row],
    checks: Checks,
    assumptions: &'a [String],
    settings: &'a Settings,
    files: Vec<&'static str>,
}

/// Every file a reproduction writes, in the order it writes them (the staging in `main.rs`
/// checks and swaps exactly these).
pub const FILES: [&str; 16] = [
    "fig2_attitude_error.csv",
    "fig2_attitude_error.svg",
    "fig6_centripetal_residual.csv",
    "fig6_centripetal_residual.svg",
    "fig7a_low_dynamic.csv",
    "fig7a_low_dynamic.svg",
    "fig7b_high_dynamic.csv",
    "fig7b_high_dynamic.svg",
    "fig9_inner_arm.csv",
    "fig9_inner_arm.svg",
    "fig8_vibration.csv",
    "fig8_vibration.svg",
    "fig_ratio_differentiation.csv",
    "fig_ratio_differentiation.svg",
    "summary.json",
    "summary.md",
];

/// A number to about four significant digits, for the tables.
pub fn sig(x: f64) -> String {
    if !x.is_finite() {
        return "—".to_owned();
    }
    if x == 0.0 {
        return "0".to_owned();
    }
    let e = x.abs().log10().floor() as i32;
    if (-4..6).contains(&e) {
        let d = (3 - e).max(0) as usize;
        format!("{x:.d$}")
    } else {
        format!("{x:.3e}")
    }
}

/// The assumptions behind the numbers (the paper states none of these).
pub fn assumptions(s: &Settings) -> Vec<String> {
    let sg = |f: f64| s.gyro_noise_std(f).to_degrees();
    vec![
        format!(
            "Gyro white noise (not in the paper): density N = {} °/s/√Hz (ARW {:.2} °/√h, a \
             mid-range MEMS gyro), sampled with the anti-alias bandwidth f_s/2, so the \
             per-sample std is N√(f_s/2): {:.4} °/s at {} Hz, {:.4} °/s at {} Hz. It is \
             added on top of the paper's constant 0.2 °/s in every simulated run except the \
             '650 s, paper settings' runs (config2_high_dynamic_* keys), which have no white \
             noise anywhere, as the paper states.",
            s.gyro_noise_density_deg_s_sqrt_hz,
            s.gyro_noise_density_deg_s_sqrt_hz * 60.0,
            sg(s.ramp_rate_hz),
            s.ramp_rate_hz,
            sg(s.vibration_rate_hz),
            s.vibration_rate_hz
        ),
        format!(
            "Sample rates (not in the paper): {} Hz for the 650 s ramps (4.2.1, 4.2.2), {} Hz \
             for the inner-lever-arm sweep (4.2.4, fig. 9: its errors are quasi-static), {} Hz \
             for the vibration runs (4.2.3; 20 samples per period at 20 Hz).",
            s.ramp_rate_hz, s.inner_arm_rate_hz, s.vibration_rate_hz
        ),
        "Gyro constant error: +0.2 °/s on every axis (the paper gives the magnitude; the \
         sign is taken positive)."
            .to_owned(),
        "Accelerometers: a constant bias per sensor drawn from N(0, 1e-4 g), g = 9.80665 \
         m/s², no white noise and no scale-factor error (the paper states only the bias)."
            .to_owned(),
        format!(
            "Inner lever arm l = {} cm (4.2.1–4.2.3), {} cm in fig. 9; outer lever arm r = 1 m \
             along body x (§1's example, fig. 6).",
            s.inner_arm_m * 100.0,
            s.inner_arms_cm
                .iter()
                .map(|c| key(*c))
                .collect::<Vec<_>>()
                .join(", ")
        ),
        "Estimators: the library's least-squares designs weighted with σ = 1e-4 g (gyro-free \
         for configuration 1, gyro-aided for configuration 2 with the gyro reading), checked \
         against the closed forms eq. 24 and eq. 26 (corrected, docs/discrepancies.md item 1) \
         at every sample; differentiation is the first difference of eq. 9."
            .to_owned(),
        "Errors are estimate − truth of ω̇x at the reference point, in rad/s² (the paper's \
         'tangential acceleration error' at its 1 m outer lever arm has the same number in \
         m/s²). RMS is over every sample after the first (the differentiator has no \
         predecessor at t = 0) and over the trials."
            .to_owned(),
        format!(
            "Randomness: base seed {}; trial i draws from ChaCha8 streams keyed by (seed, i). \
             Every sweep point and both configurations use the same {} trials (common random \
             numbers: the same gyro noise and the same standard-normal bias draw per sensor \
             index). Single-run figures are trial 0.",
            s.seed, s.trials
        ),
        format!(
            "Vibration (4.2.3, fig. 8): θm = γm = {}°, the exact Euler-angle rates of eq. 6, \
             1–20 Hz in 1 Hz steps (the paper's 0 Hz is the static case); {} s per run.",
            s.vibration_amplitude_deg, s.vibration_duration_s
        ),
        "Fig. 6: exact rate moments of eq. 6 (not the small-angle eq. 8); Ω* is where the \
         low-pass and mechanical DC residual norms are equal (docs/threshold.md). Simulated \
         strategies use a 2nd-order Butterworth low-pass at 0.05 Hz, f_s = max(20 f, 20 Hz), \
         400 s of settling, then an average over max(1, ⌈20 f⌉) whole periods; the threshold \
         strategy estimates the vibration online (τ = 100 s) with the gyro-error bound \
         0.2 °/s per axis."
            .to_owned(),
        "Fig. 2: eq. 4 at γ = 0 with g = 9.8 m/s² (eq. 3); each term's magnitude (the \
         centripetal term lies along x, docs/discrepancies.md item 8)."
            .to_owned(),
    ]
    .into_iter()
    .chain(s.quick.then(|| {
        "QUICK RUN: reduced sample rates, durations and trials; not a reproduction.".to_owned()
    }))
    .collect()
}

fn single(s: &Settings, r: &SingleRun) -> SingleRunOut {
    SingleRunOut {
        seed: s.seed,
        trial: 0,
        rms_wdot_x_error: r.rms,
        wdot_x_error_at_end: r.at_end,
    }
}

fn rel(mc: f64, an: f64) -> f64 {
    (mc / an - 1.0).abs()
}

/// The table of `summary.md`: every number the paper states (or implies) beside ours, one
/// row per quantity, in the order of the paper.
fn comparison(s: &Settings, fig6: &Fig6, ramps: &Ramps, fig8: &Fig8, ratio: &Ratio) -> Vec<Row> {
    let mut rows = ramp_rows(s, ramps);
    rows.extend(ratio_rows(s, ramps, ratio));
    rows.extend(threshold_rows(fig6));
    rows.extend(vibration_rows(fig8));
    rows.extend(arm_rows(ramps));
    rows
}

/// One row of the comparison.
fn row(q: &str, p: &str, o: String, n: String) -> Row {
    Row {
        quantity: q.to_owned(),
        paper: p.to_owned(),
        ours: o,
        note: n,
    }
}

/// The ramps (fig. 7): configuration 2 at 650 s, the true rate, the low-dynamic errors.
fn ramp_rows(s: &Settings, ramps: &Ramps) -> Vec<Row> {
    let a: &At650 = &ramps.at650;
    vec![
        row(
            "config 2 ω̇x error at t = 650 s, high dynamic (rad/s²)",
            "−0.042 (printed as m/s²)",
            sig(a.value),
            format!(
                "seed {} trial 0, paper settings. Gyro part {} plus a bias draw K b; over {} \
                 trials mean {} ± {} (analytic {} ± {}). −0.042 is a bias draw of {:+.2} σ.",
                s.seed,
                sig(a.gyro_induced),
                s.trials,
                sig(a.mc_mean),
                sig(a.mc_std),
                sig(a.gyro_induced),
                sig(a.bias_std),
                (-0.042 - a.gyro_induced) / a.bias_std
            ),
        ),
        row(
            "… its gyro part alone (rad/s²)",
            "—",
            sig(a.gyro_induced),
            format!(
                "−(2ωΔω + Δω²) at ω = 325 °/s, Δω = 0.2 °/s (budget::gyro_induced_error); \
                 simulated with ideal accelerometers: {}",
                sig(a.gyro_induced_simulated)
            ),
        ),
        row(
            "true rate per axis at 650 s, high dynamic (°/s)",
            "325",
            sig(a.true_rate_deg_s),
            "0.5 °/s² × 650 s".to_owned(),
        ),
        row(
            "low dynamic RMS ω̇x error, differentiation (rad/s²)",
            "— (fig. 7a only)",
            sig(ramps.low.differentiation),
            format!(
                "analytic √2σ_g/ΔT = {}; depends on the assumed gyro noise and rate",
                sig(ramps.low_analytic.differentiation)
            ),
        ),
        row(
            "low dynamic RMS ω̇x error, configuration 1 (rad/s²)",
            "— (fig. 7a only)",
            sig(ramps.low.config1),
            format!("analytic σ_b/(√2 l) = {}", sig(ramps.low_analytic.config1)),
        ),
        row(
            "low dynamic RMS ω̇x error, configuration 2 (rad/s²)",
            "— (\"acceptable\")",
            sig(ramps.low.config2),
            format!(
                "analytic {}: the bias term dominates, the gyro term reaches only 2ωΔω ≈ 8e-4 \
                 at 650 s",
                sig(ramps.low_analytic.config2)
            ),
        ),
    ]
}

/// Differentiation against the array estimators.
fn ratio_rows(s: &Settings, ramps: &Ramps, ratio: &Ratio) -> Vec<Row> {
    let a: &At650 = &ramps.at650;
    let mut rows = Vec::new();
    let ten = ratio
        .rate_for_ten
        .iter()
        .find(|(n, _)| *n == s.gyro_noise_density_deg_s_sqrt_hz)
        .map(|p| p.1);
    rows.push(row(
        "differentiation / configuration 1, low dynamic",
        "≈ 10 (\"an order of magnitude\")",
        sig(ramps.low.differentiation / ramps.low.config1),
        format!(
            "at {} Hz and N = {} °/s/√Hz; the ratio grows as N f_s^1.5 and reaches 10 above \
             {} Hz for this gyro (fig_ratio_differentiation)",
            s.ramp_rate_hz,
            s.gyro_noise_density_deg_s_sqrt_hz,
            ten.map_or("—".to_owned(), sig)
        ),
    ));
    rows.push(row(
        "config 2 at 650 s vs differentiation, high dynamic (rad/s²)",
        "similar (\"相仿\")",
        format!(
            "{} vs RMS {}",
            sig(a.value),
            sig(ramps.high.differentiation)
        ),
        "the differentiation error is white noise of the assumed gyro; its size is not in \
         the paper"
            .to_owned(),
    ));
    rows
}

/// The thresholds of fig. 6.
fn threshold_rows(fig6: &Fig6) -> Vec<Row> {
    let mut rows = Vec::new();
    for t in &fig6.thresholds {
        rows.push(row(
            &format!("threshold Ω*/2π at {}° (Hz)", key(t.amplitude_deg)),
            "— (falls quickly as the amplitude grows)",
            sig(t.numeric_hz),
            format!(
                "exact moments, root finding; small-angle closed form {}",
                sig(t.closed_form_hz)
            ),
        ));
    }
    rows
}

/// The vibration Monte Carlo of fig. 8 at its lowest and highest frequencies.
fn vibration_rows(fig8: &Fig8) -> Vec<Row> {
    let mut rows = Vec::new();
    if let (Some(lo), Some(hi)) = (fig8.points.first(), fig8.points.last()) {
        rows.push(row(
            &format!(
                "vibration RMS ω̇x error, configuration 1, {}→{} Hz (rad/s²)",
                key(lo.freq_hz),
                key(hi.freq_hz)
            ),
            "— (\"little effect of frequency\")",
            format!("{} → {}", sig(lo.mc.config1), sig(hi.mc.config1)),
            format!("analytic {} at every frequency", sig(lo.analytic.config1)),
        ));
        rows.push(row(
            &format!(
                "vibration RMS ω̇x error, configuration 2, {}→{} Hz (rad/s²)",
                key(lo.freq_hz),
                key(hi.freq_hz)
            ),
            "— (\"grows with frequency\")",
            format!("{} → {}", sig(lo.mc.config2), sig(hi.mc.config2)),
            format!(
                "analytic {} → {}: the gyro terms of eq. 27 grow with Ω",
                sig(lo.analytic.config2),
                sig(hi.analytic.config2)
            ),
        ));
    }
    rows
}

/// The inner lever arm of fig. 9.
fn arm_rows(ramps: &Ramps) -> Vec<Row> {
    let mut rows = Vec::new();
    let arms: Vec<_> = ramps.inner_arm.iter().filter(|p| p.cm <= 4.0).collect();
    if let (Some(lo), Some(hi)) = (arms.first(), arms.last()) {
        for (name, f, fa) in [
            (
                "configuration 1",
                lo.mc.config1 / hi.mc.config1,
                (lo.mc.config1, hi.mc.config1),
            ),
            (
                "configuration 2",
                lo.mc.config2 / hi.mc.config2,
                (lo.mc.config2, hi.mc.config2),
            ),
        ] {
            rows.push(row(
                &format!(
                    "inner arm RMS ω̇x error, {name}, l = {}→{} cm (rad/s²)",
                    key(lo.cm),
                    key(hi.cm)
                ),
                "— (\"falls as l grows\")",
                format!("{} → {}", sig(fa.0), sig(fa.1)),
                format!("ratio {}: the bias term scales as 1/l", sig(f)),
            ));
        }
    }
    rows
}

fn checks(s: &Settings, fig6: &Fig6, ramps: &Ramps, fig8: &Fig8) -> Checks {
    let mut groups = Vec::new();
    let max3 = |m: &Methods, a: &Methods| {
        rel(m.differentiation, a.differentiation)
            .max(rel(m.config1, a.config1))
            .max(rel(m.config2, a.config2))
    };
    groups.push((
        "low_dynamic".to_owned(),
        max3(&ramps.low, &ramps.low_analytic),
    ));
    groups.push((
        "high_dynamic".to_owned(),
        max3(&ramps.high, &ramps.high_analytic),
    ));
    groups.push((
        "config2_650s_std".to_owned(),
        rel(ramps.at650.mc_std, ramps.at650.bias_std),
    ));
    groups.push((
        "vibration".to_owned(),
        fig8.points
            .iter()
            .map(|p| {
                rel(p.mc.config1, p.analytic.config1).max(rel(p.mc.config2, p.analytic.config2))
            })
            .fold(0.0, f64::max),
    ));
    groups.push((
        "inner_arm".to_owned(),
        ramps
            .inner_arm
            .iter()
            .map(|p| {
                rel(p.mc.config1, p.analytic.config1).max(rel(p.mc.config2, p.analytic.config2))
            })
            .fold(0.0, f64::max),
    ));
    Checks {
        estimator_vs_closed_form_max_abs_deviation: ramps
            .closed_form_deviation
            .max(fig8.closed_form_deviation),
        gyro_identical_across_arrays: ramps.gyro_mismatch == 0.0 && fig8.gyro_mismatch == 0.0,
        config1_error_minus_bias_effect_max_abs_deviation: ramps
            .single_low
            .config1_bias_identity_deviation
            .max(ramps.single_high.config1_bias_identity_deviation),
        config2_650s_minus_bias_effect_and_gyro_term_abs_deviation: ramps.at650.identity_deviation,
        config2_650s_gyro_part_simulated_minus_analytic: ramps.at650.gyro_induced_simulated
            - ramps.at650.gyro_induced,
        fig6_low_pass_simulated_vs_analytic_max_relative_deviation: fig6
            .low_pass_max_relative_deviation,
        fig6_mechanical_simulated_vs_analytic_max_relative_deviation: fig6
            .mechanical_max_relative_deviation,
        fig6_threshold_strategy_over_better_method_max: fig6.threshold_strategy_max_over_best,
        fig6_threshold_strategy_switches_while_averaging: fig6.switches_while_averaging,
        monte_carlo_vs_analytic_max_relative_deviation: Ordered(groups),
        // the bias is one draw per trial: the RMS over n trials has a relative std ≈ 1/√(2n)
        monte_carlo_statistical_tolerance_3_sigma: 3.0 / (2.0 * s.trials as f64).sqrt(),
        config2_650s_mean_minus_gyro_part_in_standard_errors: (ramps.at650.mc_mean
            - ramps.at650.gyro_induced)
            / (ramps.at650.bias_std / (s.trials as f64).sqrt()),
    }
}

fn paper() -> serde_json::Value {
    serde_json::json!({
        "source": "Tan Qiangjun et al., Improved method of lever arm effect compensation for AHRS, J. Harbin Inst. Tech. 52(5), 2020, DOI 10.11918/201906153",
        "config2_high_dynamic_wdot_x_error_at_650s": -0.042,
        "high_dynamic_rate_at_650s_deg_s": 325.0,
        "config1_vs_differentiation": "an order of magnitude better (fig. 7a)",
        "config2_high_dynamic_vs_differentiation_at_650s": "similar (fig. 7b)",
        "threshold": "falls rapidly as the amplitude grows (fig. 6)",
        "vibration": "configuration 1 hardly depends on the frequency, configuration 2 grows with it (fig. 8)",
        "inner_arm": "both errors fall as l grows (fig. 9)",
        "settings": {
            "gyro_error_deg_s_per_axis": 0.2,
            "accel_bias_std_g": 1e-4,
            "inner_arm_cm": 5.0,
            "outer_lever_arm_m": 1.0,
            "ramp_duration_s": 650.0,
            "low_dynamic_deg_s2_per_axis": 0.01,
            "high_dynamic_deg_s2_per_axis": 0.5,
            "vibration_amplitude_deg": 10.0,
            "vibration_freq_hz": "0-20",
            "vibration_duration_s": 40.0,
            "inner_arm_range_cm": "1-4",
            "gyro_noise": null,
            "sample_rate_hz": null
        }
    })
}

fn configs<P>(
    points: &[P],
    x: impl Fn(&P) -> Option<f64>,
    c1: impl Fn(&P) -> f64,
    c2: impl Fn(&P) -> f64,
) -> Configs {
    let pick = |f: &dyn Fn(&P) -> f64| {
        Ordered(
            points
                .iter()
                .filter_map(|p| x(p).map(|k| (key(k), f(p))))
                .collect(),
        )
    };
    Configs {
        config1: pick(&c1),
        config2: pick(&c2),
    }
}

/// The Markdown summary.
fn markdown(s: &Settings, rows: &[Row], assumptions: &[String], checks: &Checks) -> String {
    let mut md = String::new();
    md.push_str("# Reproduction of Tan et al. (2020): summary\n\n");
    md.push_str(&format!(
        "Generated by `leverarm-paper --seed {} --trials {}{}`. Monte Carlo numbers are \
         RMS over samples and {} trials with common random numbers; single runs are trial 0 \
         of seed {}. All ω̇ errors are estimate − truth in rad/s². `docs/reproduction.md` \
         explains each figure.\n\n",
        s.seed,
        s.trials,
        if s.quick { " --quick" } else { "" },
        s.trials,
        s.seed
    ));
    md.push_str("| quantity | paper | ours | note |\n|---|---|---|---|\n");
    for r in rows {
        md.push_str(&format!(
            "| {} | {} | {} | {} |\n",
            r.quantity, r.paper, r.ours, r.note
        ));
    }
    md.push_str("\n## Assumptions (the paper states none of these)\n\n");
    for a in assumptions {
        md.push_str(&format!("- {a}\n"));
    }
    md.push_str("\n## Checks\n\n");
    md.push_str(&format!(
        "- least-squares estimators vs closed forms (eq. 24, 26), every sample: max |Δ| = {:.1e} rad/s²\n",
        checks.estimator_vs_closed_form_max_abs_deviation
    ));
    md.push_str(&format!(
        "- the same gyro draws in both arrays' runs of a trial: {}\n",
        checks.gyro_identical_across_arrays
    ));
    md.push_str(&format!(
        "- configuration 1 error − K b (this run's biases), every sample: max |Δ| = {:.1e} rad/s²\n",
        checks.config1_error_minus_bias_effect_max_abs_deviation
    ));
    md.push_str(&format!(
        "- configuration 2 at 650 s − (K b + gyro term of eq. 27): {:.1e} rad/s²; gyro part simulated − analytic: {:.1e} rad/s²\n",
        checks.config2_650s_minus_bias_effect_and_gyro_term_abs_deviation,
        checks.config2_650s_gyro_part_simulated_minus_analytic
    ));
    md.push_str(&format!(
        "- fig. 6, simulated vs analytic DC residual: low-pass {:.1e}, mechanical {:.1e} (relative); threshold strategy ≤ {:.3} × the better method, {} mode changes while averaging\n",
        checks.fig6_low_pass_simulated_vs_analytic_max_relative_deviation,
        checks.fig6_mechanical_simulated_vs_analytic_max_relative_deviation,
        checks.fig6_threshold_strategy_over_better_method_max,
        checks.fig6_threshold_strategy_switches_while_averaging
    ));
    md.push_str(&format!(
        "- Monte Carlo vs analytic (relative; 3σ statistical tolerance {:.3}):",
        checks.monte_carlo_statistical_tolerance_3_sigma
    ));
    for (k, v) in &checks.monte_carlo_vs_analytic_max_relative_deviation.0 {
        md.push_str(&format!(" {k} {v:.3};"));
    }
    md.push_str(&format!(
        " the mean of configuration 2 at 650 s is {:+.2} standard errors from the gyro part",
        checks.config2_650s_mean_minus_gyro_part_in_standard_errors
    ));
    md.push_str("\n\n## Files\n\n");
    for f in FILES {
        md.push_str(&format!("- `{f}`\n"));
    }
    md
}

/// Write `summary.json` and `summary.md`.
///
/// # Errors
/// Write or serialisation errors.
pub fn write(
    s: &Settings,
    fig6: &Fig6,
    ramps: &Ramps,
    fig8: &Fig8,
    ratio: &Ratio,
    staging: &mut Staging,
) -> Result<(), PaperError> {
    let rows = comparison(s, fig6, ramps, fig8, ratio);
    let assumptions = assumptions(s);
    let checks = checks(s, fig6, ramps, fig8);
    let thresholds = Ordered(
        fig6.thresholds
            .iter()
            .map(|t| (key(t.amplitude_deg), t.numeric_hz))
            .collect(),
    );
    let a = &ramps.at650;
    let summary = Summary {
        title: "Reproduction of Tan et al. (2020), Improved method of lever arm effect compensation for AHRS",
        seed: s.seed,
        trials: s.trials,
        quick: s.quick,
        config2_high_dynamic_wdot_x_error_at_650s: a.value,
        config2_high_dynamic_gyro_induced_wdot_x_at_650s: a.gyro_induced,
        low_dynamic_rms_wdot_x_error: ramps.low,
        threshold_hz_by_amplitude_deg: thresholds,
        vibration_rms_wdot_x_error: configs(
            &fig8.points,
            |p| Some(p.freq_hz),
            |p| p.mc.config1,
            |p| p.mc.config2,
        ),
        inner_arm_rms_wdot_x_error: configs(
            &ramps.inner_arm,
            fig9_key,
            |p| p.mc.config1,
            |p| p.mc.config2,
        ),
        analytic: analytic_part(fig6, ramps, fig8),
        monte_carlo: monte_carlo_part(s, ramps),
        fig7: Fig7 {
            low_dynamic: single(s, &ramps.single_low),
            high_dynamic: single(s, &ramps.single_high),
        },
        differentiation_ratio: ratio_part(s, ratio),
        paper: paper(),
        comparison: &rows,
        checks,
        assumptions: &assumptions,
        settings: s,
        files: FILES.to_vec(),
    };
    let mut json = pretty(&summary)?;
    json.push('\n');
    let md = markdown(s, &rows, &assumptions, &summary.checks);
    staging.write("summary.json", &json)?;
    staging.write("summary.md", &md)?;
    Ok(())
}

/// Fig. 9's key: the inner arm (cm), for the arms the paper shows.
fn fig9_key(p: &super::ramps::ArmPoint) -> Option<f64> {
    (p.cm <= 4.0).then_some(p.cm)
}

/// The `analytic` object of `summary.json`: the budgets' predictions.
fn analytic_part(fig6: &Fig6, ramps: &Ramps, fig8: &Fig8) -> Analytic {
    let a = &ramps.at650;
    let thresholds_closed = Ordered(
        fig6.thresholds
            .iter()
            .map(|t| (key(t.amplitude_deg), t.closed_form_hz))
            .collect(),
    );
    Analytic {
        low_dynamic_rms_wdot_x_error: ramps.low_analytic,
        high_dynamic_rms_wdot_x_error: ramps.high_analytic,
        config2_high_dynamic_wdot_x_error_at_650s: MeanStd {
            mean: a.gyro_induced,
            std: a.bias_std,
        },
        threshold_hz_by_amplitude_deg_closed_form: thresholds_closed,
        vibration_rms_wdot_x_error: configs(
            &fig8.points,
            |p| Some(p.freq_hz),
            |p| p.analytic.config1,
            |p| p.analytic.config2,
        ),
        inner_arm_rms_wdot_x_error: configs(
            &ramps.inner_arm,
            fig9_key,
            |p| p.analytic.config1,
            |p| p.analytic.config2,
        ),
    }
}

/// The `monte_carlo` object of `summary.json`: what only the Monte Carlo gives.
fn monte_carlo_part(s: &Settings, ramps: &Ramps) -> MonteCarloExtra {
    let a = &ramps.at650;
    let paper_arm = ramps
        .inner_arm
        .iter()
        .find(|p| (p.cm / 100.0 - s.inner_arm_m).abs() < 1e-12)
        .map_or(ramps.low, |p| p.mc);
    let paper_arm = TwoConfigs {
        config1: paper_arm.config1,
        config2: paper_arm.config2,
    };
    MonteCarloExtra {
        high_dynamic_rms_wdot_x_error: ramps.high,
        config2_high_dynamic_wdot_x_error_at_650s: McAt650 {
            mean: a.mc_mean,
            std: a.mc_std,
            rms: a.mc_rms,
            trials: s.trials,
        },
        config2_high_dynamic_gyro_induced_wdot_x_at_650s_simulated: a.gyro_induced_simulated,
        inner_arm_rms_wdot_x_error_5cm: paper_arm,
    }
}

/// The `differentiation_ratio` object of `summary.json`.
fn ratio_part(s: &Settings, ratio: &Ratio) -> RatioOut {
    RatioOut {
        assumed_rate_hz: s.ratio_assumed_rate_hz,
        assumed_gyro_noise_density_deg_s_sqrt_hz: s.gyro_noise_density_deg_s_sqrt_hz,
        monte_carlo: ratio.assumed.map_or(f64::NAN, |p| p.ratio()),
        analytic: ratio.assumed.map_or(f64::NAN, |p| p.analytic),
        rate_hz_for_ratio_10_by_density_deg_s_sqrt_hz: Ordered(
            ratio
                .rate_for_ten
                .iter()
                .map(|(n, f)| (key(*n), *f))
                .collect(),
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_and_keys_are_short() {
        assert_eq!(sig(-0.042131), "-0.04213");
        assert_eq!(sig(325.0), "325.0");
        assert_eq!(sig(0.0138696), "0.01387");
        assert_eq!(sig(1.23e-9), "1.230e-9");
        assert_eq!(key(10.0), "10");
        assert_eq!(key(2.5), "2.5");
        let o = Ordered(vec![("2".into(), 1.0), ("10".into(), f64::NAN)]);
        assert_eq!(
            serde_json::to_string(&o).unwrap(),
            "{\"2\":1.0,\"10\":null}"
        );
    }
}
