//! Figure 8 (paper §4.2.3): RMS ω̇x error of configurations 1 and 2 under the vibration of
//! eq. 5–6 (θ_m = γ_m = 10°) over 1–20 Hz, 40 s per run, inner lever arm 5 cm; a Monte Carlo
//! on the same trials at every frequency.
//!
//! Configuration 1 is gyro-free and exact but for the accelerometer biases: its RMS is
//! `σ_b/(√2 l)` at every frequency. Configuration 2 adds the gyro terms of eq. 27 with the
//! exact eq. 6 rates: the constant error Δω through `−K [c(ω + Δω) − c(ω)]`, which grows with
//! Ω, and the white noise through the sensitivity `−K J(ω)`. The analytic lines are
//! [`super::common::Arrays::config2_gyro_mean_square`] over the same samples.

use super::Settings;
use super::Staging;
use super::common::{Arrays, Methods, Pair, Progress, Squares, gyro, internal, stream};
use super::plot::{Axis, Legend, Mark, PALETTE, Panel, Series, render};
use super::points::Points;
use super::table::Table;
use crate::PaperError;
use leverarm::sim::{AccelErrorModel, GyroErrorModel, Sampling, Scenario};
use leverarm::tangential::GyroDifferentiator;
use rayon::prelude::*;

/// One frequency of fig. 8.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FreqPoint {
    /// Vibration frequency, Hz.
    pub freq_hz: f64,
    /// Monte Carlo RMS, rad/s² (`differentiation` unused: NaN).
    pub mc: Methods,
    /// Analytic RMS, rad/s² (`differentiation` unused: NaN).
    pub analytic: Methods,
}

/// What fig. 8 gives the summary.
#[derive(Debug, Clone, PartialEq)]
pub struct Fig8 {
    /// One point per frequency.
    pub points: Vec<FreqPoint>,
    /// Largest |estimator − closed form|, rad/s².
    pub closed_form_deviation: f64,
    /// Largest gyro mismatch between the two arrays' runs (0 expected).
    pub gyro_mismatch: f64,
}

/// The simulations of fig. 8, built once for its Monte Carlo point and its figure.
#[derive(Debug)]
pub struct Setup {
    /// Per-sample gyro noise, rad/s.
    sigma_g: f64,
    /// The arrays at the paper's inner lever arm.
    arrays: Arrays,
    /// One vibration per frequency through both arrays.
    pairs: Vec<Pair>,
    /// Their differentiators.
    diffs: Vec<GyroDifferentiator<f64>>,
}

impl Setup {
    /// The simulations `settings` ask for.
    ///
    /// # Errors
    /// Library errors (none for the fixed settings).
    pub fn new(settings: &Settings) -> Result<Self, PaperError> {
        let err = internal("vibration runs");
        let rate = settings.vibration_rate_hz;
        let sampling = Sampling::new(rate, settings.vibration_duration_s).map_err(&err)?;
        let sigma_g = settings.gyro_noise_std(rate);
        let arrays = Arrays::new(settings.inner_arm_m)?;
        let g = gyro(sigma_g)?;
        let pairs = settings
            .vibration_freqs_hz
            .iter()
            .map(|&f| {
                arrays.sims(
                    &Scenario::Vibration {
                        freq_hz: f,
                        amplitude_deg: settings.vibration_amplitude_deg,
                    },
                    sampling,
                    AccelErrorModel::from_paper(),
                    g,
                )
            })
            .collect::<Result<Vec<Pair>, _>>()?;
        let diffs = pairs
            .iter()
            .map(Pair::differentiator)
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Self {
            sigma_g,
            arrays,
            pairs,
            diffs,
        })
    }

    /// The Monte Carlo of every frequency, the point `fig8.vibration`: the squared ω̇x errors
    /// of both configurations (`None` in a shard).
    ///
    /// # Errors
    /// A merge's malformed parts.
    pub fn monte_carlo(
        &self,
        points: &Points,
        progress: &Progress,
    ) -> Result<Option<Vec<Squares>>, PaperError> {
        progress.stage("fig. 8: vibration Monte Carlo");
        let n = self.pairs.len();
        points.map_reduce(
            "fig8.vibration",
            |trial| {
                let mut out = vec![Squares::default(); n];
                for (j, (p, d)) in self.pairs.iter().zip(&self.diffs).enumerate() {
                    let sq = &mut out[j];
                    let s = stream(&self.arrays, p, d, trial, |step| {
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

    /// Fig. 8 from the Monte Carlo sums `sums` (one per frequency): writes
    /// `fig8_vibration.csv` and `.svg`.
    ///
    /// # Errors
    /// Write or drawing errors.
    pub fn finish(
        &self,
        settings: &Settings,
        sums: &[Squares],
        staging: &mut Staging,
    ) -> Result<Fig8, PaperError> {
        let (arrays, sigma_g) = (&self.arrays, self.sigma_g);
        let sb = AccelErrorModel::PAPER_BIAS_STD;
        let dw = GyroErrorModel::from_paper().constant_error();
        let b1 = Arrays::bias_std_x(&arrays.design1, sb);
        let b2 = Arrays::bias_std_x(&arrays.design2, sb);
        let gyro_ms: Vec<f64> = self
            .pairs
            .par_iter()
            .map(|p| arrays.config2_gyro_mean_square(p.rates_after_first(), &dw, sigma_g))
            .collect();
        let mut fig = Fig8 {
            points: Vec::new(),
            closed_form_deviation: 0.0,
            gyro_mismatch: 0.0,
        };
        for ((&f, s), gms) in settings.vibration_freqs_hz.iter().zip(sums).zip(&gyro_ms) {
            let mc = s.rms();
            fig.points.push(FreqPoint {
                freq_hz: f,
                mc: Methods {
                    differentiation: f64::NAN,
                    ..mc
                },
                analytic: Methods {
                    differentiation: f64::NAN,
                    config1: b1,
                    config2: (b2 * b2 + gms).sqrt(),
                },
            });
            fig.closed_form_deviation = fig.closed_form_deviation.max(s.closed_form_deviation);
            fig.gyro_mismatch = fig.gyro_mismatch.max(s.gyro_mismatch);
        }

        let svg = figure(settings, &fig)?;
        staging.write("fig8_vibration.csv", &table(settings, &fig).to_csv())?;
        staging.write("fig8_vibration.svg", &svg)?;
        Ok(fig)
    }
}

/// The CSV of the figure: one row per frequency.
fn table(settings: &Settings, fig: &Fig8) -> Table {
    let mut table = Table::new([
        "freq_hz",
        "config1",
        "config2",
        "config1_analytic",
        "config2_analytic",
        "trials",
        "seed",
    ]);
    for p in &fig.points {
        table.push(vec![
            p.freq_hz.into(),
            p.mc.config1.into(),
            p.mc.config2.into(),
            p.analytic.config1.into(),
            p.analytic.config2.into(),
            (settings.trials as u64).into(),
            settings.seed.into(),
        ]);
    }
    table
}

/// The figure: both configurations, analytic and Monte Carlo, against the frequency.
fn figure(settings: &Settings, fig: &Fig8) -> Result<String, PaperError> {
    let rate = settings.vibration_rate_hz;
    let pts = |f: fn(&FreqPoint) -> f64| fig.points.iter().map(|p| (p.freq_hz, f(p))).collect();
    let fmax = settings
        .vibration_freqs_hz
        .iter()
        .copied()
        .fold(1.0, f64::max);
    let panel = Panel {
        title: format!(
            "θm = γm = {}°, l = {} cm, {} s at {rate} Hz, {} trials, seed {}",
            settings.vibration_amplitude_deg,
            settings.inner_arm_m * 100.0,
            settings.vibration_duration_s,
            settings.trials,
            settings.seed
        ),
        x: Axis::linear("vibration frequency Ω/2π (Hz)").range(0.0, fmax + 1.0),
        y: Axis::linear("RMS ω̇x error (rad/s²)").range(0.0, {
            let hi = fig
                .points
                .iter()
                .map(|p| p.mc.config2.max(p.analytic.config2))
                .fold(0.0, f64::max);
            1.15 * hi
        }),
        series: vec![
            Series::line(
                "configuration 1, analytic",
                PALETTE[0],
                pts(|p| p.analytic.config1),
            ),
            Series::dashed(
                "configuration 2, analytic",
                PALETTE[1],
                pts(|p| p.analytic.config2),
            ),
            Series::points(
                "configuration 1, Monte Carlo",
                PALETTE[0],
                Mark::Circle,
                pts(|p| p.mc.config1),
            ),
            Series::points(
                "configuration 2, Monte Carlo",
                PALETTE[1],
                Mark::Triangle,
                pts(|p| p.mc.config2),
            ),
        ],
        legend: Legend::UpperLeft,
    };
    Ok(render(
        "Fig. 8 — ω̇x error under angular vibration (eq. 5–6), gyro 0.2 °/s + white noise",
        (1000, 650),
        (1, 1),
        &[panel],
    )?)
}
