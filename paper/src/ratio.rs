//! The ratio figure: RMS ω̇x error of the differentiated gyro over that of configuration 1,
//! against the sample rate and the gyro noise (paper §4.2.1 claims "an order of magnitude"
//! but states neither).
//!
//! With a gyro of white-noise density N (rad/s/√Hz) sampled at f_s with the anti-alias
//! bandwidth f_s/2, the per-sample noise is `σ_g = N √(f_s/2)` and first differences have
//! the std `√2 σ_g f_s = N f_s^{3/2}` (eq. 11); configuration 1's error is the bias term
//! `σ_b/(√2 l)` (eq. 25), independent of f_s. The ratio `N f_s^{3/2} √2 l / σ_b` reaches 10
//! at `f_s = (10 σ_b / (√2 l N))^{2/3}`. The markers are a Monte Carlo of the low-dynamic
//! scenario through configuration 1 with the library's differentiator and estimator.

use super::Settings;
use super::Staging;
use super::common::{Arrays, Progress, gyro, gyro_noise_std, internal};
use super::plot::{Axis, GREY, INK, Legend, Mark, PALETTE, Panel, Series, render};
use super::points::Points;
use super::table::{Cell, Table};
use crate::PaperError;
use leverarm::process::Process;
use leverarm::sim::{AccelErrorModel, MeanSquare, Sampling, Scenario, SensorModel, Simulation};
use leverarm::tangential::GyroDifferentiator;

/// One (density, rate) point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RatioPoint {
    /// Gyro noise density, °/s/√Hz.
    pub density: f64,
    /// Sample rate, Hz.
    pub rate_hz: f64,
    /// Monte Carlo RMS of the differentiated gyro, rad/s².
    pub differentiation: f64,
    /// Monte Carlo RMS of configuration 1, rad/s².
    pub config1: f64,
    /// The analytic ratio.
    pub analytic: f64,
}

impl RatioPoint {
    /// The Monte Carlo ratio.
    pub fn ratio(&self) -> f64 {
        self.differentiation / self.config1
    }
}

/// What the ratio figure gives the summary.
#[derive(Debug, Clone, PartialEq)]
pub struct Ratio {
    /// Every point, density-major.
    pub points: Vec<RatioPoint>,
    /// Per density (°/s/√Hz): the sample rate (Hz) above which the analytic ratio exceeds 10.
    pub rate_for_ten: Vec<(f64, f64)>,
    /// The point of the assumed gyro and rate, if on the grid.
    pub assumed: Option<RatioPoint>,
}

/// The analytic ratio at density `n_deg` (°/s/√Hz) and rate `fs` (Hz) for configuration 1's
/// bias std `c1` (rad/s²).
fn analytic(n_deg: f64, fs: f64, c1: f64) -> f64 {
    2f64.sqrt() * gyro_noise_std(n_deg, fs) * fs / c1
}

/// One (density, rate) point's simulation: density (°/s/√Hz), rate (Hz), the low-dynamic
/// run through configuration 1, its differentiator.
type GridPoint = (f64, f64, Simulation, GyroDifferentiator<f64>);

/// The simulations of the ratio figure, built once for its Monte Carlo point and its figure.
#[derive(Debug)]
pub struct Setup {
    /// The arrays at the paper's inner lever arm.
    arrays: Arrays,
    /// Configuration 1's analytic bias std, rad/s².
    c1_analytic: f64,
    /// Every (density, rate) point, density-major.
    grid: Vec<GridPoint>,
}

impl Setup {
    /// The simulations `settings` ask for.
    ///
    /// # Errors
    /// Library errors (none for the fixed settings).
    pub fn new(settings: &Settings) -> Result<Self, PaperError> {
        let err = internal("ratio runs");
        let arrays = Arrays::new(settings.inner_arm_m)?;
        let c1_analytic = Arrays::bias_std_x(&arrays.design1, AccelErrorModel::PAPER_BIAS_STD);
        let mut grid = Vec::new();
        for &n in &settings.ratio_densities_deg_s_sqrt_hz {
            for &fs in &settings.ratio_rates_hz {
                let sampling = Sampling::new(fs, settings.ratio_duration_s).map_err(&err)?;
                let sensors = SensorModel::new(
                    &arrays.layout1,
                    AccelErrorModel::from_paper(),
                    gyro(gyro_noise_std(n, fs))?,
                )
                .map_err(&err)?;
                let sim = Simulation::from_scenario(&Scenario::LowDynamic, sampling, sensors)
                    .map_err(&err)?;
                let diff = GyroDifferentiator::<f64>::new(sampling.dt())?;
                grid.push((n, fs, sim, diff));
            }
        }
        Ok(Self {
            arrays,
            c1_analytic,
            grid,
        })
    }

    /// The Monte Carlo of every (density, rate) point, the point `ratio`: the mean squares
    /// of the ω̇x error of differentiation and of configuration 1 over the low-dynamic
    /// scenario (`None` in a shard).
    ///
    /// # Errors
    /// A merge's malformed parts.
    pub fn monte_carlo(
        &self,
        points: &Points,
        progress: &Progress,
    ) -> Result<Option<Vec<[MeanSquare; 2]>>, PaperError> {
        progress.stage("ratio: sample rate, gyro noise");
        let est = self.arrays.design1.estimator();
        let m = self.grid.len();
        points.map_reduce(
            "ratio.differentiation",
            |trial| {
                let mut out = vec![[MeanSquare::default(); 2]; m];
                for (j, (_, _, sim, diff)) in self.grid.iter().enumerate() {
                    let mut state = diff.init();
                    let mut sampler = sim.sampler(trial);
                    while let Some(s) = sampler.next_sample() {
                        let wd = s.truth.angular_acceleration.x;
                        let d = diff.step(&mut state, s.gyro);
                        let c = est.angular_acceleration(s.array, &s.gyro).x - wd;
                        // from sample 1 on: the first has no difference yet
                        if let Some(d) = d {
                            out[j][0].add(d.x - wd);
                            out[j][1].add(c);
                        }
                    }
                    progress.inc(sim.sampling().samples() as u64);
                }
                out
            },
            || vec![[MeanSquare::default(); 2]; m],
            |a, b| {
                a.into_iter()
                    .zip(b)
                    .map(|(x, y)| [MeanSquare::merge(x[0], y[0]), MeanSquare::merge(x[1], y[1])])
                    .collect()
            },
        )
    }

    /// The ratio figure from the Monte Carlo sums `sums` (one per grid point): writes
    /// `fig_ratio_differentiation.csv` and `.svg`.
    ///
    /// # Errors
    /// Write or drawing errors.
    pub fn finish(
        &self,
        settings: &Settings,
        sums: &[[MeanSquare; 2]],
        staging: &mut Staging,
    ) -> Result<Ratio, PaperError> {
        let c1_analytic = self.c1_analytic;
        let points: Vec<RatioPoint> = self
            .grid
            .iter()
            .zip(sums)
            .map(|((n, fs, _, _), s)| RatioPoint {
                density: *n,
                rate_hz: *fs,
                differentiation: s[0].rms(),
                config1: s[1].rms(),
                analytic: analytic(*n, *fs, c1_analytic),
            })
            .collect();
        let rate_for_ten: Vec<(f64, f64)> = settings
            .ratio_densities_deg_s_sqrt_hz
            .iter()
            .map(|&n| {
                // N f^{3/2} = 10 c1  ⇒  f = (10 c1 / N)^{2/3}
                (n, (10.0 * c1_analytic / n.to_radians()).powf(2.0 / 3.0))
            })
            .collect();
        let assumed = points
            .iter()
            .find(|p| {
                p.density == settings.gyro_noise_density_deg_s_sqrt_hz
                    && p.rate_hz == settings.ratio_assumed_rate_hz
            })
            .copied();

        let svg = figure(settings, &points, assumed.as_ref(), c1_analytic)?;
        staging.write(
            "fig_ratio_differentiation.csv",
            &table(settings, &points).to_csv(),
        )?;
        staging.write("fig_ratio_differentiation.svg", &svg)?;
        Ok(Ratio {
            points,
            rate_for_ten,
            assumed,
        })
    }
}

/// The CSV of the figure: one row per point.
fn table(settings: &Settings, points: &[RatioPoint]) -> Table {
    let mut table = Table::new([
        "gyro_noise_density_deg_s_sqrt_hz",
        "rate_hz",
        "gyro_noise_std_deg_s",
        "differentiation_rms",
        "config1_rms",
        "ratio",
        "ratio_analytic",
        "trials",
        "seed",
    ]);
    for p in points {
        table.push(vec![
            p.density.into(),
            p.rate_hz.into(),
            gyro_noise_std(p.density, p.rate_hz).to_degrees().into(),
            p.differentiation.into(),
            p.config1.into(),
            p.ratio().into(),
            p.analytic.into(),
            Cell::from(settings.trials as u64),
            settings.seed.into(),
        ]);
    }

    table
}

/// The figure: the analytic ratio per density against the rate, the Monte Carlo points, the
/// ×10 and ×1 lines and the assumed gyro.
fn figure(
    settings: &Settings,
    points: &[RatioPoint],
    assumed: Option<&RatioPoint>,
    c1_analytic: f64,
) -> Result<String, PaperError> {
    let (lo, hi) = settings
        .ratio_rates_hz
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), &r| (a.min(r), b.max(r)));
    let mut series = Vec::new();
    for (i, &n) in settings.ratio_densities_deg_s_sqrt_hz.iter().enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        let line = (0..=60)
            .map(|k| {
                let fs = lo * (hi / lo).powf(f64::from(k) / 60.0);
                (fs, analytic(n, fs, c1_analytic))
            })
            .collect();
        series.push(Series::line(
            format!("N = {n} °/s/√Hz, analytic"),
            color,
            line,
        ));
        let mc = points
            .iter()
            .filter(|p| p.density == n)
            .map(|p| (p.rate_hz, p.ratio()))
            .collect();
        series.push(Series::points("", color, Mark::Circle, mc).unlabelled());
    }
    series.push(
        Series::dashed(
            "×10: \"an order of magnitude\"",
            INK,
            vec![(lo, 10.0), (hi, 10.0)],
        )
        .width(1),
    );
    series.push(Series::dashed("×1", GREY, vec![(lo, 1.0), (hi, 1.0)]).width(1));
    if let Some(a) = assumed {
        series.push(Series::points(
            format!(
                "assumed: {} Hz, {} °/s/√Hz (Monte Carlo ratio {:.1})",
                a.rate_hz,
                a.density,
                a.ratio()
            ),
            INK,
            Mark::Cross,
            vec![(a.rate_hz, a.ratio())],
        ));
    }
    series.push(Series::points(
        "Monte Carlo",
        GREY,
        Mark::Circle,
        Vec::new(),
    ));
    let panel = Panel {
        title: format!(
            "low dynamic, l = {} cm, σ_b = 1e-4 g; {} trials, seed {}",
            settings.inner_arm_m * 100.0,
            settings.trials,
            settings.seed
        ),
        x: Axis::log("sample rate f_s (Hz)").range(lo / 1.2, hi * 1.2),
        y: Axis::log("RMS ω̇x error: differentiation / configuration 1"),
        series,
        legend: Legend::UpperLeft,
    };
    Ok(render(
        "Differentiated gyro vs configuration 1 — where \"an order of magnitude\" holds",
        (1000, 700),
        (1, 1),
        &[panel],
    )?)
}
