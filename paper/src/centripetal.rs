//! Figure 6: the DC residual that each centripetal strategy leaves under the vibration of
//! eq. 5 (paper §4.1: r = 1 m, Δω = 0.2 °/s per axis, θ_m = γ_m = 1, 2, 5, 10°), over
//! 0.01–20 Hz, with the angular-frequency threshold Ω\* of the improved method.
//!
//! The curves are the analytic residuals of [`leverarm::rectification::ThresholdProblem`]
//! with the exact rate moments of eq. 6: low-pass filtering leaves `⟨W(ω)⟩ r` (eq. 8
//! generalised), mechanical compensation (with or without low-pass) `⟨W(ω) − W(ω_g)⟩ r`, and
//! the improved method the first below Ω\* and the second above. Ω\* is the numeric root of
//! [`ThresholdProblem::numeric`] (the closed form is reported beside it). The markers are the
//! library's strategies run over the simulated vibration
//! ([`leverarm::rectification::simulate_dc_residual`]): `LowPass`, `MechanicalLowPass` and the
//! `FrequencyThreshold` strategy, which estimates the vibration online from the gyro and
//! switches by itself (its gyro-error bound is the paper's 0.2 °/s per axis).

use super::Settings;
use super::Staging;
use super::plot::{Axis, GREY, INK, Legend, Mark, PALETTE, Panel, Series, render};
use super::table::{Cell, Table};
use crate::PaperError;
use leverarm::centripetal::{
    CentripetalMode, FrequencyThresholdConfig, LowPassConfig, MechanicalLowPassConfig,
};
use leverarm::filter::LowPassSpec;
use leverarm::rectification::{SimulationSettings, ThresholdProblem, simulate_dc_residual};
use nalgebra::Vector3;
use rayon::prelude::*;
use std::f64::consts::TAU;

/// Analytic points per curve.
const GRID: usize = 241;
/// Lowest and highest frequency, Hz (the paper's 0.01–20 Hz, extended down to show the
/// 10° threshold at 0.0075 Hz).
const F_MIN: f64 = 0.005;
const F_MAX: f64 = 20.0;
/// The simulation's low-pass filter: order and cutoff (Hz).
const LPF_ORDER: usize = 2;
const LPF_CUTOFF_HZ: f64 = 0.05;
/// Settling time before averaging, s: four periods at the lowest simulated frequency,
/// 0.01 Hz (the threshold strategy decides after about three, then the filter settles).
pub const SETTLE_S: f64 = 400.0;

/// The threshold of one amplitude.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Threshold {
    /// θ_m = γ_m, degrees.
    pub amplitude_deg: f64,
    /// Ω\*/2π from the exact residuals (root finding), Hz.
    pub numeric_hz: f64,
    /// Ω\*/2π from the small-angle closed form, Hz.
    pub closed_form_hz: f64,
}

/// What fig. 6 gives the summary.
#[derive(Debug, Clone, PartialEq)]
pub struct Fig6 {
    /// One per amplitude, in the order of the settings.
    pub thresholds: Vec<Threshold>,
    /// Largest |simulated − analytic| / analytic of the low-pass residual.
    pub low_pass_max_relative_deviation: f64,
    /// The same for mechanical + low-pass.
    pub mechanical_max_relative_deviation: f64,
    /// Largest (threshold strategy's residual) / min(low-pass, mechanical).
    pub threshold_strategy_max_over_best: f64,
    /// Simulated points.
    pub simulated_points: usize,
    /// Mode changes of the threshold strategy inside an averaging window (0 for clean
    /// measurements), summed over the points.
    pub switches_while_averaging: usize,
}

/// One simulated point.
#[derive(Debug, Clone, Copy)]
struct Simulated {
    low_pass: f64,
    mechanical: f64,
    threshold: f64,
    mode: CentripetalMode,
    switches_while_averaging: usize,
}

fn problem(amplitude_deg: f64, settings: &Settings) -> Result<ThresholdProblem, PaperError> {
    let [x, y, z] = settings.outer_lever_arm_m;
    ThresholdProblem::from_degrees(
        amplitude_deg,
        amplitude_deg,
        Vector3::new(x, y, z),
        Vector3::repeat(settings.gyro_constant_error_deg_s),
    )
    .map_err(|e| PaperError::compute(format!("fig. 6: {e}")))
}

fn simulate(p: &ThresholdProblem, hz: f64) -> Result<Simulated, PaperError> {
    let err = |e: &dyn std::fmt::Display| PaperError::compute(format!("fig. 6 at {hz} Hz: {e}"));
    let fs = (20.0 * hz).max(20.0);
    let filter = LowPassSpec::new(LPF_ORDER, LPF_CUTOFF_HZ).map_err(|e| err(&e))?;
    let r = *p.lever_arm();
    let dw = *p.gyro_error();
    let bound = dw.abs();
    let vibration = p.vibration(TAU * hz);
    let set = SimulationSettings::new(fs, SETTLE_S, (20.0 * hz).ceil().max(1.0) as u32);
    let lp = simulate_dc_residual::<f64, _>(&LowPassConfig::new(filter), &vibration, &r, &dw, &set)
        .map_err(|e| err(&e))?;
    let ml = MechanicalLowPassConfig::new(filter);
    let me = simulate_dc_residual::<f64, _>(&ml, &vibration, &r, &dw, &set).map_err(|e| err(&e))?;
    let th = FrequencyThresholdConfig::new(filter, bound);
    let t = simulate_dc_residual::<f64, _>(&th, &vibration, &r, &dw, &set).map_err(|e| err(&e))?;
    Ok(Simulated {
        low_pass: lp.dc.norm(),
        mechanical: me.dc.norm(),
        threshold: t.dc.norm(),
        mode: t.final_mode,
        switches_while_averaging: t.switches_while_averaging,
    })
}

/// Write `fig6_centripetal_residual.csv` and `.svg`.
///
/// # Errors
/// Write or drawing errors.
pub fn run(settings: &Settings, staging: &mut Staging) -> Result<Fig6, PaperError> {
    let amps = &settings.fig6_amplitudes_deg;
    let problems = amps
        .iter()
        .map(|&a| problem(a, settings))
        .collect::<Result<Vec<_>, _>>()?;
    let thresholds: Vec<Threshold> = problems
        .iter()
        .zip(amps)
        .map(|(p, &a)| Threshold {
            amplitude_deg: a,
            numeric_hz: p.numeric().unwrap_or(f64::NAN) / TAU,
            closed_form_hz: p.closed_form().unwrap_or(f64::NAN) / TAU,
        })
        .collect();

    // the simulated points, in parallel (deterministic: no random draws)
    let jobs: Vec<(usize, f64)> = (0..amps.len())
        .flat_map(|i| {
            settings
                .fig6_simulated_freqs_hz
                .iter()
                .map(move |&f| (i, f))
        })
        .collect();
    let sims: Vec<Simulated> = jobs
        .par_iter()
        .map(|&(i, f)| simulate(&problems[i], f))
        .collect::<Result<_, _>>()?;

    let grid: Vec<f64> = (0..GRID)
        .map(|k| F_MIN * (F_MAX / F_MIN).powf(k as f64 / (GRID - 1) as f64))
        .collect();
    let mut table = Table::new([
        "amplitude_deg",
        "freq_hz",
        "low_pass",
        "mechanical",
        "improved",
        "low_pass_simulated",
        "mechanical_low_pass_simulated",
        "threshold_strategy_simulated",
        "threshold_strategy_mode",
        "threshold_hz",
    ]);
    let mut fig = Fig6 {
        thresholds: thresholds.clone(),
        low_pass_max_relative_deviation: 0.0,
        mechanical_max_relative_deviation: 0.0,
        threshold_strategy_max_over_best: 0.0,
        simulated_points: sims.len(),
        switches_while_averaging: sims.iter().map(|s| s.switches_while_averaging).sum(),
    };
    let mut panels = Vec::new();
    for (i, (p, th)) in problems.iter().zip(&thresholds).enumerate() {
        let mut rows: Vec<(f64, Option<Simulated>)> = grid.iter().map(|&f| (f, None)).collect();
        for (j, &(ai, f)) in jobs.iter().enumerate() {
            if ai == i {
                rows.push((f, Some(sims[j])));
            }
        }
        rows.sort_by(|a, b| a.0.total_cmp(&b.0));
        panels.push(amplitude(p, th, &rows, &mut table, &mut fig));
    }
    let svg = render(
        "Fig. 6 — centripetal DC residual vs vibration frequency (r = 1 m along x, Δω = 0.2 °/s per axis)",
        (1300, 1000),
        (2, 2),
        &panels,
    )?;
    staging.write("fig6_centripetal_residual.csv", &table.to_csv())?;
    staging.write("fig6_centripetal_residual.svg", &svg)?;
    Ok(fig)
}

/// One amplitude of fig. 6: its rows of the CSV (`rows`: the grid and the simulated
/// frequencies, each with its simulation if any), the largest deviations of the simulations
/// from the analytic residuals into `fig`, and its panel.
fn amplitude(
    p: &ThresholdProblem,
    th: &Threshold,
    rows: &[(f64, Option<Simulated>)],
    table: &mut Table,
    fig: &mut Fig6,
) -> Panel {
    let star = th.numeric_hz * TAU;
    let norms = |hz: f64| {
        let n = p.residual_norms(TAU * hz);
        let improved = if TAU * hz < star {
            n.low_pass
        } else {
            n.mechanical
        };
        (n.low_pass, n.mechanical, improved)
    };
    let (mut lp, mut me, mut im) = (Vec::new(), Vec::new(), Vec::new());
    let (mut slp, mut sme, mut sth) = (Vec::new(), Vec::new(), Vec::new());
    for (f, s) in rows {
        let (a, b, c) = norms(*f);
        let mut row: Vec<Cell> = vec![th.amplitude_deg.into(), (*f).into()];
        row.extend([a.into(), b.into(), c.into()]);
        match s {
            Some(s) => {
                row.extend([s.low_pass.into(), s.mechanical.into(), s.threshold.into()]);
                row.push(s.mode.as_str().into());
                slp.push((*f, s.low_pass));
                sme.push((*f, s.mechanical));
                sth.push((*f, s.threshold));
                fig.low_pass_max_relative_deviation = fig
                    .low_pass_max_relative_deviation
                    .max((s.low_pass - a).abs() / a);
                fig.mechanical_max_relative_deviation = fig
                    .mechanical_max_relative_deviation
                    .max((s.mechanical - b).abs() / b);
                fig.threshold_strategy_max_over_best = fig
                    .threshold_strategy_max_over_best
                    .max(s.threshold / a.min(b));
            }
            None => {
                lp.push((*f, a));
                me.push((*f, b));
                im.push((*f, c));
                row.extend([Cell::Empty, Cell::Empty, Cell::Empty, Cell::Empty]);
            }
        }
        row.push(th.numeric_hz.into());
        table.push(row);
    }
    let lo = im
        .iter()
        .chain(&lp)
        .map(|p| p.1)
        .fold(f64::INFINITY, f64::min);
    let hi = lp.iter().chain(&me).map(|p| p.1).fold(0.0, f64::max);
    Panel {
        title: format!("θm = γm = {}°", th.amplitude_deg),
        x: Axis::log("vibration frequency Ω/2π (Hz)").range(F_MIN, F_MAX),
        y: Axis::log("DC residual |Δf| (m/s²)"),
        series: vec![
            Series::line("improved (threshold), analytic", RGBA_LIGHT, im).width(7),
            Series::line("low-pass, analytic", PALETTE[0], lp),
            Series::dashed("mechanical (+LP), analytic", PALETTE[1], me),
            Series::points("low-pass, simulated", PALETTE[0], Mark::Circle, slp),
            Series::points("mechanical+LP, simulated", PALETTE[1], Mark::Triangle, sme),
            Series::points("threshold strategy, simulated", INK, Mark::Cross, sth),
            Series::dashed(
                format!("Ω*/2π = {:.4} Hz", th.numeric_hz),
                GREY,
                vec![(th.numeric_hz, lo / 1.25), (th.numeric_hz, hi * 1.25)],
            )
            .width(1),
        ],
        legend: Legend::UpperLeft,
    }
}

/// A light grey for the thick line under the improved method.
const RGBA_LIGHT: plotters::style::RGBColor = plotters::style::RGBColor(190, 190, 190);
