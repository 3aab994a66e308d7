//! The non-vibrating scenarios (paper §4.2.1, 4.2.2, 4.2.4): figures 7(a), 7(b) and 9, the
//! low-dynamic RMS errors and configuration 2's error at 650 s.
//!
//! * **Fig. 7(a)/(b)**: one seeded run (trial 0) of 650 s at `ramp_rate_hz`, ω̇ = 0.01 or
//!   0.5 °/s² per axis from rest, inner lever arm 5 cm; the ω̇x error of the differentiated
//!   gyro, configuration 1 and configuration 2, beside the analytic prediction for the same
//!   draw: `K b` for configuration 1 (eq. 25 with this run's biases), `K b` plus the exact
//!   gyro-induced error of eq. 27 for configuration 2, `±√2 σ_g/ΔT` for differentiation
//!   (eq. 11).
//! * **Low- and high-dynamic Monte Carlo** (`low_dynamic_rms_wdot_x_error`): the RMS of
//!   fig. 7's errors over the trials.
//! * **Fig. 9**: a Monte Carlo of the low-dynamic scenario over the inner lever arms 1–4 cm
//!   and the paper's 5 cm on the same trials, at `inner_arm_rate_hz` (10 Hz): the errors of
//!   both configurations are quasi-static (a bias and a slowly growing gyro term), so the rate
//!   only sets the per-sample gyro noise, whose effect on configuration 2 stays below
//!   `√2 ω σ_g ≤ 1e-4` rad/s² here.
//! * **650 s, the paper's settings exactly** (no white noise anywhere, 1 Hz suffices because
//!   nothing is differentiated): configuration 2's ω̇x error at t = 650 s for trial 0 (the
//!   summary's key) and over all trials, and the gyro part alone (ideal accelerometers),
//!   beside [`leverarm::budget::gyro_induced_error`] and the bias spread
//!   [`leverarm::budget::bias_covariance`].

use super::Settings;
use super::Staging;
use super::common::{Arrays, Methods, Pair, Progress, Squares, decimation, gyro, internal, stream};
use super::plot::{Axis, GREY, INK, Legend, PALETTE, Panel, Series, render};
use super::points::Points;
use super::table::Table;
use crate::PaperError;
use leverarm::budget::{bias_effect, differentiation_variance, gyro_induced_error};
use leverarm::motion::AngularMotion;
use leverarm::sim::{AccelErrorModel, GyroErrorModel, Sampling, Scenario, Trial};
use nalgebra::Vector3;

/// One inner lever arm of the low-dynamic sweep.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmPoint {
    /// Inner lever arm, cm.
    pub cm: f64,
    /// Monte Carlo RMS of the ω̇x error, rad/s².
    pub mc: Methods,
    /// The analytic prediction, rad/s².
    pub analytic: Methods,
}

/// A single seeded run (figure 7).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SingleRun {
    /// RMS over the run's samples after the first, rad/s².
    pub rms: Methods,
    /// The errors at the last sample (t = duration), rad/s².
    pub at_end: Methods,
    /// Largest |configuration-1 error − K b| over the run (0 up to rounding: the gyro-free
    /// estimate is exact but for the biases), rad/s².
    pub config1_bias_identity_deviation: f64,
}

/// Configuration 2 at t = 650 s in the high-dynamic case.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct At650 {
    /// Trial 0, the paper's settings (gyro error 0.2 °/s per axis, biases N(0, 1e-4 g), no
    /// white noise), rad/s².
    pub value: f64,
    /// The same in fig. 7(b)'s run (with the assumed gyro white noise), rad/s².
    pub with_gyro_noise: f64,
    /// The differentiated gyro's error in fig. 7(b)'s run at 650 s, rad/s².
    pub differentiation_with_gyro_noise: f64,
    /// Mean over the trials (paper settings), rad/s².
    pub mc_mean: f64,
    /// Standard deviation over the trials (paper settings), rad/s².
    pub mc_std: f64,
    /// RMS over the trials, rad/s².
    pub mc_rms: f64,
    /// The gyro part alone, analytic: `−K [c(ω + Δω) − c(ω)]` at ω(650 s), rad/s².
    pub gyro_induced: f64,
    /// The gyro part alone, simulated (ideal accelerometers, trial 0), rad/s².
    pub gyro_induced_simulated: f64,
    /// The analytic spread of the bias part, `σ_b/(√2 l)`, rad/s².
    pub bias_std: f64,
    /// |trial-0 value − (K b + gyro part)|, rad/s².
    pub identity_deviation: f64,
    /// The true rate per axis at 650 s, °/s.
    pub true_rate_deg_s: f64,
}

/// Everything the ramps give the summary.
#[derive(Debug, Clone, PartialEq)]
pub struct Ramps {
    /// Low-dynamic Monte Carlo RMS at the paper's 5 cm.
    pub low: Methods,
    /// Its analytic prediction.
    pub low_analytic: Methods,
    /// High-dynamic Monte Carlo RMS at 5 cm.
    pub high: Methods,
    /// Its analytic prediction.
    pub high_analytic: Methods,
    /// The inner-lever-arm sweep (fig. 9), including 5 cm.
    pub inner_arm: Vec<ArmPoint>,
    /// Configuration 2 at 650 s.
    pub at650: At650,
    /// Fig. 7(a)'s run.
    pub single_low: SingleRun,
    /// Fig. 7(b)'s run.
    pub single_high: SingleRun,
    /// Largest |estimator − closed form| over every sample of every run, rad/s².
    pub closed_form_deviation: f64,
    /// Largest gyro difference between the two arrays' runs of a trial (0 expected).
    pub gyro_mismatch: f64,
}

fn delta_omega() -> Vector3<f64> {
    GyroErrorModel::from_paper().constant_error()
}

/// The analytic RMS of the three methods for `pair` (eq. 11, 25, 27).
fn analytic(arrays: &Arrays, pair: &Pair, sigma_g: f64) -> Result<Methods, PaperError> {
    let sb = AccelErrorModel::PAPER_BIAS_STD;
    let dt = pair.config1.sampling().dt();
    let b2 = Arrays::bias_std_x(&arrays.design2, sb);
    let g2 = arrays.config2_gyro_mean_square(pair.rates_after_first(), &delta_omega(), sigma_g);
    Ok(Methods {
        differentiation: differentiation_variance(sigma_g, dt)?.sqrt(),
        config1: Arrays::bias_std_x(&arrays.design1, sb),
        config2: (b2 * b2 + g2).sqrt(),
    })
}

/// Monte Carlo over `pairs` (one per inner lever arm) on the same trials, the point `key` of
/// `points`: the sums of squares of each (`None` in a shard).
fn sweep(
    key: &str,
    points: &Points,
    arrays: &[Arrays],
    pairs: &[Pair],
    progress: &Progress,
) -> Result<Option<Vec<Squares>>, PaperError> {
    let diffs = pairs
        .iter()
        .map(Pair::differentiator)
        .collect::<Result<Vec<_>, _>>()?;
    let n = pairs.len();
    points.map_reduce(
        key,
        |trial| {
            let mut out = vec![Squares::default(); n];
            for (j, ((a, p), d)) in arrays.iter().zip(pairs).zip(&diffs).enumerate() {
                let sq = &mut out[j];
                let s = stream(a, p, d, trial, |step| {
                    if step.k >= 1 {
                        sq.add(step);
                    }
                });
                sq.checks(&s);
                progress.inc(2 * p.config1.sampling().samples() as u64);
            }
            out
        },
        || vec![Squares::default(); n],
        |a, b| {
            a.into_iter()
                .zip(b)
                .map(|(x, y)| Squares::merge(x, y))
                .collect()
        },
    )
}

/// Fig. 7's single run, written as `{file}.csv` and `{file}.svg`.
#[allow(clippy::too_many_arguments)]
fn single_run(
    settings: &Settings,
    arrays: &Arrays,
    pair: &Pair,
    sigma_g: f64,
    title: &str,
    file: &str,
    legend: Legend,
    staging: &mut Staging,
    progress: &Progress,
) -> Result<(SingleRun, Squares), PaperError> {
    let trial = Trial::new(settings.seed, 0);
    let diff = pair.differentiator()?;
    let samples = pair.config1.sampling().samples();
    let step = decimation(samples, settings.plotted_rows);
    let e1 = pair.config1.sensors().draw_errors(&trial);
    let e2 = pair.config2.sensors().draw_errors(&trial);
    let kb1 = bias_effect(&arrays.design1, &e1.array_bias)?.x;
    let kb2 = bias_effect(&arrays.design2, &e2.array_bias)?.x;
    let dw = e2.gyro_constant_error;
    let band = differentiation_variance(sigma_g, pair.config1.sampling().dt())?.sqrt();

    let mut table = Table::new([
        "t",
        "seed",
        "trial",
        "differentiation",
        "config1",
        "config2",
        "config1_predicted",
        "config2_predicted",
        "differentiation_std_predicted",
    ]);
    let mut sq = Squares::default();
    let mut identity: f64 = 0.0;
    let mut last = None;
    let (mut d, mut c1, mut c2, mut p2) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let streamed = stream(arrays, pair, &diff, trial, |s| {
        identity = identity.max((s.config1.x - kb1).abs());
        if s.k == 0 {
            return;
        }
        sq.add(s);
        if s.k % step == 0 || s.k + 1 == samples {
            let pred2 = kb2 + gyro_induced_error(&arrays.design2, &s.truth.rate, &dw).x;
            table.push(vec![
                s.t.into(),
                settings.seed.into(),
                0u64.into(),
                s.diff.x.into(),
                s.config1.x.into(),
                s.config2.x.into(),
                kb1.into(),
                pred2.into(),
                band.into(),
            ]);
            d.push((s.t, s.diff.x));
            c1.push((s.t, s.config1.x));
            c2.push((s.t, s.config2.x));
            p2.push((s.t, pred2));
        }
        last = Some(*s);
    });
    sq.checks(&streamed);
    progress.inc(2 * samples as u64);
    let t_end = pair.config1.sampling().time(samples - 1);
    let at_end = last.map_or(
        Methods {
            differentiation: f64::NAN,
            config1: f64::NAN,
            config2: f64::NAN,
        },
        |s| Methods {
            differentiation: s.diff.x,
            config1: s.config1.x,
            config2: s.config2.x,
        },
    );

    let curves = Curves { d, c1, c2, p2 };
    let svg = single_figure(title, legend, t_end, band, kb1, curves)?;
    staging.write(&format!("{file}.csv"), &table.to_csv())?;
    staging.write(&format!("{file}.svg"), &svg)?;
    Ok((
        SingleRun {
            rms: sq.rms(),
            at_end,
            config1_bias_identity_deviation: identity,
        },
        sq,
    ))
}

/// The curves of fig. 7's single run: the ω̇x errors of the three methods, and the analytic
/// prediction of configuration 2, against time.
struct Curves {
    d: Vec<(f64, f64)>,
    c1: Vec<(f64, f64)>,
    c2: Vec<(f64, f64)>,
    p2: Vec<(f64, f64)>,
}

/// Fig. 7's two panels: all three methods with the differentiation band, then the two
/// configurations with their predictions for this draw (`kb1`: configuration 1's `K b`).
fn single_figure(
    title: &str,
    legend: Legend,
    t_end: f64,
    band: f64,
    kb1: f64,
    curves: Curves,
) -> Result<String, PaperError> {
    let Curves { d, c1, c2, p2 } = curves;
    let flat = |v: f64| vec![(0.0, v), (t_end, v)];
    let panels = [
        Panel {
            title: "(i) all three methods".into(),
            x: Axis::linear("time (s)").range(0.0, t_end),
            y: Axis::linear("ω̇x error (rad/s²)"),
            series: vec![
                Series::line("differentiated gyro (eq. 9)", PALETTE[2], d).width(1),
                Series::dashed("±√2σ_g/ΔT (eq. 11)", GREY, flat(band)).width(1),
                Series::dashed("", GREY, flat(-band)).width(1).unlabelled(),
                Series::line("configuration 1 (eq. 24)", PALETTE[0], c1.clone()),
                Series::line("configuration 2 (eq. 26)", PALETTE[1], c2.clone()),
            ],
            legend: Legend::LowerLeft,
        },
        Panel {
            title: "(ii) configurations 1 and 2, with the analytic prediction for this draw".into(),
            x: Axis::linear("time (s)").range(0.0, t_end),
            y: Axis::linear("ω̇x error (rad/s²)"),
            series: vec![
                Series::line("configuration 1", PALETTE[0], c1),
                Series::line("configuration 2", PALETTE[1], c2),
                Series::dashed("config. 1 predicted: K b (eq. 25)", INK, flat(kb1)).width(1),
                Series::dashed("config. 2 predicted: K b + gyro term (eq. 27)", INK, p2).width(1),
            ],
            legend,
        },
    ];
    Ok(render(title, (1200, 900), (2, 1), &panels)?)
}

/// The simulations of the ramps, built once for their Monte Carlo points and their figures.
#[derive(Debug)]
pub struct Setup {
    /// Per-sample gyro noise of the 650 s ramps, rad/s.
    sigma_g: f64,
    /// The arrays at the paper's inner lever arm.
    paper_arm: Arrays,
    /// Fig. 7(a)'s scenario through both arrays.
    low: Pair,
    /// Fig. 7(b)'s scenario through both arrays.
    high: Pair,
    /// The 650 s run under the paper's settings exactly (1 Hz, no white noise).
    at650: Pair,
    /// The same with ideal accelerometers (the gyro part alone).
    at650_gyro_only: Pair,
    /// Per-sample gyro noise of fig. 9's runs, rad/s.
    sigma9: f64,
    /// Fig. 9's arrays, one per inner lever arm.
    arms: Vec<Arrays>,
    /// Fig. 9's low-dynamic runs through them.
    arm_pairs: Vec<Pair>,
}

/// The Monte Carlo results of the ramps.
#[derive(Debug, Clone)]
pub struct Trials {
    /// Per trial: configuration 2's ω̇x error at 650 s and the closed-form deviation.
    at650: Vec<(f64, f64)>,
    /// The low-dynamic sums of squares at 5 cm.
    low: Squares,
    /// The high-dynamic ones.
    high: Squares,
    /// Fig. 9's, one per inner lever arm.
    arms: Vec<Squares>,
}

impl Setup {
    /// The simulations `settings` ask for.
    ///
    /// # Errors
    /// Library errors (none for the fixed settings).
    pub fn new(settings: &Settings) -> Result<Self, PaperError> {
        let err = internal("ramp runs");
        let rate = settings.ramp_rate_hz;
        let sampling = Sampling::new(rate, settings.ramp_duration_s).map_err(&err)?;
        let sigma_g = settings.gyro_noise_std(rate);
        let accel = AccelErrorModel::from_paper();
        let g = gyro(sigma_g)?;
        let paper_arm = Arrays::new(settings.inner_arm_m)?;
        let low = paper_arm.sims(&Scenario::LowDynamic, sampling, accel, g)?;
        let high = paper_arm.sims(&Scenario::HighDynamic, sampling, accel, g)?;
        let sampling650 = Sampling::new(1.0, settings.ramp_duration_s).map_err(&err)?;
        let at650 = paper_arm.sims(
            &Scenario::HighDynamic,
            sampling650,
            AccelErrorModel::from_paper(),
            GyroErrorModel::from_paper(),
        )?;
        let at650_gyro_only = paper_arm.sims(
            &Scenario::HighDynamic,
            sampling650,
            AccelErrorModel::ideal(),
            GyroErrorModel::from_paper(),
        )?;
        let rate9 = settings.inner_arm_rate_hz;
        let sampling9 = Sampling::new(rate9, settings.ramp_duration_s).map_err(&err)?;
        let sigma9 = settings.gyro_noise_std(rate9);
        let g9 = gyro(sigma9)?;
        let arms = settings
            .inner_arms_cm
            .iter()
            .map(|cm| Arrays::new(cm / 100.0))
            .collect::<Result<Vec<_>, _>>()?;
        let arm_pairs = arms
            .iter()
            .map(|a| a.sims(&Scenario::LowDynamic, sampling9, accel, g9))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Self {
            sigma_g,
            paper_arm,
            low,
            high,
            at650,
            at650_gyro_only,
            sigma9,
            arms,
            arm_pairs,
        })
    }

    /// The Monte Carlo points of the ramps (`None` in a shard): configuration 2 at 650 s
    /// per trial, the low- and high-dynamic runs at 5 cm, fig. 9's inner lever arms.
    ///
    /// # Errors
    /// A merge's malformed parts.
    pub fn monte_carlo(
        &self,
        points: &Points,
        progress: &Progress,
    ) -> Result<Option<Trials>, PaperError> {
        progress.stage("config. 2 at 650 s (paper settings)");
        let diff = self.at650.differentiator()?;
        let samples = self.at650.config1.sampling().samples() as u64;
        let at650 = points.map("ramps.config2_at_650s", |trial| {
            let (v, s) = last_config2(&self.paper_arm, &self.at650, &diff, trial);
            progress.inc(2 * samples);
            (v, s.closed_form_deviation)
        })?;
        progress.stage("4.2.1: low-dynamic Monte Carlo");
        let one = std::slice::from_ref(&self.paper_arm);
        let low = sweep(
            "ramps.low_dynamic",
            points,
            one,
            std::slice::from_ref(&self.low),
            progress,
        )?;
        progress.stage("fig. 7(b): high-dynamic Monte Carlo");
        let high = sweep(
            "ramps.high_dynamic",
            points,
            one,
            std::slice::from_ref(&self.high),
            progress,
        )?;
        progress.stage("fig. 9: inner-lever-arm Monte Carlo");
        let arms = sweep(
            "ramps.inner_arm",
            points,
            &self.arms,
            &self.arm_pairs,
            progress,
        )?;
        let (Some(at650), Some(low), Some(high), Some(arms)) = (at650, low, high, arms) else {
            return Ok(None);
        };
        let first = |v: Vec<Squares>| v.first().copied().unwrap_or_default();
        Ok(Some(Trials {
            at650,
            low: first(low),
            high: first(high),
            arms,
        }))
    }

    /// Figures 7(a), 7(b) and 9 and the ramps' numbers from the Monte Carlo results
    /// `trials`.
    ///
    /// # Errors
    /// Write or drawing errors.
    pub fn finish(
        &self,
        settings: &Settings,
        trials: Trials,
        staging: &mut Staging,
        progress: &Progress,
    ) -> Result<Ramps, PaperError> {
        let (sigma_g, paper_arm) = (self.sigma_g, &self.paper_arm);
        let seed = settings.seed;
        let rate = settings.ramp_rate_hz;
        let noise_note = format!(
            "gyro: 0.2 °/s + {:.3} °/s white noise, {rate} Hz",
            sigma_g.to_degrees()
        );

        progress.stage("fig. 7(a): low-dynamic run");
        let (single_low, sq_low) = single_run(
            settings,
            paper_arm,
            &self.low,
            sigma_g,
            &format!(
                "Fig. 7(a) — low dynamic (0.01 °/s² per axis), l = 5 cm, seed {seed} trial 0 ({noise_note})"
            ),
            "fig7a_low_dynamic",
            Legend::MiddleLeft,
            staging,
            progress,
        )?;
        progress.stage("fig. 7(b): high-dynamic run");
        let (single_high, sq_high) = single_run(
            settings,
            paper_arm,
            &self.high,
            sigma_g,
            &format!(
                "Fig. 7(b) — high dynamic (0.5 °/s² per axis), l = 5 cm, seed {seed} trial 0 ({noise_note})"
            ),
            "fig7b_high_dynamic",
            Legend::LowerLeft,
            staging,
            progress,
        )?;

        progress.stage("config. 2 at 650 s (paper settings)");
        let (p650, sq650) = self.at_650(settings, &trials.at650, progress)?;
        let low_analytic = analytic(paper_arm, &self.low, sigma_g)?;

        progress.stage("fig. 9: inner-lever-arm figure");
        let inner_arm = self.inner_arm(settings, &trials.arms, staging)?;

        let mut closed_form_deviation: f64 = 0.0;
        let mut gyro_mismatch: f64 = 0.0;
        for s in trials
            .arms
            .iter()
            .chain([&trials.low, &trials.high, &sq_low, &sq_high, &sq650])
        {
            closed_form_deviation = closed_form_deviation.max(s.closed_form_deviation);
            gyro_mismatch = gyro_mismatch.max(s.gyro_mismatch);
        }

        Ok(Ramps {
            low: trials.low.rms(),
            low_analytic,
            high: trials.high.rms(),
            high_analytic: analytic(paper_arm, &self.high, sigma_g)?,
            inner_arm,
            at650: At650 {
                value: p650.value,
                with_gyro_noise: single_high.at_end.config2,
                differentiation_with_gyro_noise: single_high.at_end.differentiation,
                mc_mean: p650.mc_mean,
                mc_std: p650.mc_std,
                mc_rms: p650.mc_rms,
                gyro_induced: p650.gyro_induced,
                gyro_induced_simulated: p650.gyro_induced_simulated,
                bias_std: p650.bias_std,
                identity_deviation: p650.identity_deviation,
                true_rate_deg_s: p650.true_rate_deg_s,
            },
            single_low,
            single_high,
            closed_form_deviation,
            gyro_mismatch,
        })
    }

    /// Configuration 2's error at 650 s under the paper's settings exactly, from the trials'
    /// `values` (error, closed-form deviation).
    fn at_650(
        &self,
        settings: &Settings,
        values: &[(f64, f64)],
        progress: &Progress,
    ) -> Result<(At650Partial, Squares), PaperError> {
        let arrays = &self.paper_arm;
        let paper = &self.at650;
        let diff = paper.differentiator()?;
        let sampling = paper.config1.sampling();
        let trial0 = Trial::new(settings.seed, 0);
        let (gyro_sim, s_gyro) = last_config2(arrays, &self.at650_gyro_only, &diff, trial0);
        progress.inc(2 * sampling.samples() as u64);
        let t = sampling.time(sampling.samples() - 1);
        let w = paper.config2.motion().rate(t);
        let gyro_induced = gyro_induced_error(&arrays.design2, &w, &delta_omega()).x;
        let bias0 = paper.config2.sensors().draw_errors(&trial0).array_bias;
        let kb = bias_effect(&arrays.design2, &bias0)?.x;
        let n = values.len() as f64;
        let mean = values.iter().map(|v| v.0).sum::<f64>() / n;
        let var = values.iter().map(|v| (v.0 - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
        let rms = (values.iter().map(|v| v.0 * v.0).sum::<f64>() / n).sqrt();
        let checks = Squares {
            closed_form_deviation: values
                .iter()
                .map(|v| v.1)
                .fold(s_gyro.closed_form_deviation, f64::max),
            ..Squares::default()
        };
        let value = values.first().map_or(f64::NAN, |v| v.0);
        Ok((
            At650Partial {
                value,
                mc_mean: mean,
                mc_std: var.sqrt(),
                mc_rms: rms,
                gyro_induced,
                gyro_induced_simulated: gyro_sim,
                bias_std: Arrays::bias_std_x(&arrays.design2, AccelErrorModel::PAPER_BIAS_STD),
                identity_deviation: (value - (kb + gyro_induced)).abs(),
                true_rate_deg_s: w.x.to_degrees(),
            },
            checks,
        ))
    }

    /// Fig. 9: the points (Monte Carlo from `sums`, one per inner lever arm, and analytic);
    /// writes the figure.
    fn inner_arm(
        &self,
        settings: &Settings,
        sums: &[Squares],
        staging: &mut Staging,
    ) -> Result<Vec<ArmPoint>, PaperError> {
        let mut inner_arm = Vec::new();
        for ((cm, a), (p, s)) in settings
            .inner_arms_cm
            .iter()
            .zip(&self.arms)
            .zip(self.arm_pairs.iter().zip(sums))
        {
            inner_arm.push(ArmPoint {
                cm: *cm,
                mc: s.rms(),
                analytic: analytic(a, p, self.sigma9)?,
            });
        }
        fig9(settings, &inner_arm, self.sigma9, staging)?;
        Ok(inner_arm)
    }
}

/// Configuration 2's ω̇x error at the last sample of `pair`'s run of `trial`, and what the
/// run leaves (the checks).
fn last_config2(
    arrays: &Arrays,
    pair: &Pair,
    diff: &leverarm::tangential::GyroDifferentiator<f64>,
    trial: Trial,
) -> (f64, super::common::Streamed) {
    let mut v = f64::NAN;
    let s = stream(arrays, pair, diff, trial, |s| v = s.config2.x);
    (v, s)
}

/// [`At650`] without the fig. 7(b) numbers.
#[derive(Debug, Clone, Copy)]
struct At650Partial {
    value: f64,
    mc_mean: f64,
    mc_std: f64,
    mc_rms: f64,
    gyro_induced: f64,
    gyro_induced_simulated: f64,
    bias_std: f64,
    identity_deviation: f64,
    true_rate_deg_s: f64,
}

/// Figure 9: RMS ω̇x error against the inner lever arm (low dynamic).
fn fig9(
    settings: &Settings,
    points: &[ArmPoint],
    sigma_g: f64,
    staging: &mut Staging,
) -> Result<(), PaperError> {
    let mut table = Table::new([
        "inner_arm_cm",
        "config1",
        "config2",
        "config1_analytic",
        "config2_analytic",
        "trials",
        "seed",
    ]);
    for p in points {
        table.push(vec![
            p.cm.into(),
            p.mc.config1.into(),
            p.mc.config2.into(),
            p.analytic.config1.into(),
            p.analytic.config2.into(),
            (settings.trials as u64).into(),
            settings.seed.into(),
        ]);
    }
    // the analytic curves between the points: K scales as 1/l; the gyro part of
    // configuration 2 does not depend on l
    let mut an1 = Vec::new();
    let mut an2 = Vec::new();
    if let (Some(first), Some(last)) = (points.first(), points.last()) {
        let gyro_ms = (first.analytic.config2.powi(2) - first.analytic.config1.powi(2)).max(0.0);
        for k in 0..=80 {
            let cm = first.cm + (last.cm - first.cm) * f64::from(k) / 80.0;
            let c1 = first.analytic.config1 * first.cm / cm;
            an1.push((cm, c1));
            an2.push((cm, (c1 * c1 + gyro_ms).sqrt()));
        }
    }
    let mc1 = points.iter().map(|p| (p.cm, p.mc.config1)).collect();
    let mc2 = points.iter().map(|p| (p.cm, p.mc.config2)).collect();
    let panel = Panel {
        title: format!(
            "{} trials, seed {}; {} Hz, gyro 0.2 °/s + {:.4} °/s white noise per sample",
            settings.trials,
            settings.seed,
            settings.inner_arm_rate_hz,
            sigma_g.to_degrees()
        ),
        x: Axis::linear("inner lever arm l (cm)"),
        y: Axis::log("RMS ω̇x error (rad/s²)"),
        series: vec![
            Series::line("configuration 1, analytic σ_b/(√2 l)", PALETTE[0], an1),
            Series::dashed("configuration 2, analytic", PALETTE[1], an2),
            Series::points(
                "configuration 1, Monte Carlo",
                PALETTE[0],
                super::plot::Mark::Circle,
                mc1,
            ),
            Series::points(
                "configuration 2, Monte Carlo",
                PALETTE[1],
                super::plot::Mark::Triangle,
                mc2,
            ),
        ],
        legend: Legend::UpperRight,
    };
    let svg = render(
        "Fig. 9 — inner lever arm vs ω̇x error, low dynamic (0.01 °/s² per axis, 650 s)",
        (1000, 650),
        (1, 1),
        &[panel],
    )?;
    staging.write("fig9_inner_arm.csv", &table.to_csv())?;
    staging.write("fig9_inner_arm.svg", &svg)?;
    Ok(())
}
