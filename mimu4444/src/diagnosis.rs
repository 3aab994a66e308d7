//! The diagnosis of what the calibrated model leaves in motion (`docs/calibration.md` §9):
//! candidate effects fitted one by one on top of a calibration, each reported as the residual
//! in motion it leaves, with same-run controls; the chips' sampling asynchrony measured from
//! the gyros; and what bounds the tilt closure.
//!
//! **The baseline.** Over the moving samples whose gyro channels are all in range, ω from
//! the calibrated triads ([`DynGyroCombination`]), the centripetal term of each sensor
//! `k_iᵀ ω × (ω × r_i)` subtracted with its bias, and `(f, ω̇)` fitted per sample by least
//! squares on `A = [k_iᵀ, (r_i × k_i)ᵀ]` (unweighted, so that every effect below is compared
//! with the same fit). An effect with global parameters (a time offset per chip, a
//! non-linearity per sensor) is fitted jointly over all samples after each sample's
//! projection on `A`; an effect with per-sample parameters (the jerk nuisance) is added to
//! `A` sample by sample.
//!
//! **The asynchrony.** Each chip's own rate `ω_j = G_j⁻¹ (g_j − c_j)` departs from the
//! combined `ω` by `e_j`; if chip `j` samples `δ_j` late, `e_j ≈ δ_j ω̇`. The share of
//! `Σ |e_j|²` along `ω̇` (a third by chance), the per-sample `δ_j = e_jᵀ ω̇ / |ω̇|²` where
//! `|ω̇|` exceeds [`DELAY_MIN_WDOT`], their period (the strongest line of each chip's
//! periodogram, fitted with a sawtooth), the correlation of the accelerometer residual's
//! dominant per-chip pattern with them, and the residual left when a per-sample jerk `j`
//! enters each sensor as `δ_chip k_iᵀ j` (a sensor sampled `δ` late reads `k_iᵀ (a + δ ȧ)`).

use crate::board::chip_axes;
use crate::error::MimuError;
use crate::evaluate::{median, rms};
use leverarm::array::Layout;
use leverarm::calibration::{CalibrationLog, RestSummary};
use leverarm::correction::{DynGyroCombination, TriadModel};
use nalgebra::{DMatrix, DVector, Matrix3, Rotation3, SMatrix, Vector3};
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

/// Samples whose `|ω̇|` (rad/s²) is below this give no per-sample delay.
pub const DELAY_MIN_WDOT: f64 = 200.0;
/// A reading within this fraction of its range counts as clipped (as the library counts it).
pub const CLIP_MARGIN: f64 = 1e-3;
/// Cut-off frequencies tried for the chips' low-pass filters (Hz).
pub const LOW_PASS_HZ: [f64; 4] = [5.0, 10.0, 20.0, 30.0];
/// The seed of the controls' shuffles and random weights.
pub const SEED: u64 = 16;
/// Seconds of gravity averaged at each end of a transition.
pub const CLOSURE_WINDOW: f64 = 1.0;
/// Longest transition closed (s).
pub const MAX_TRANSITION: f64 = 10.0;

/// One effect fitted on top of the calibration.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Effect {
    /// What was fitted, in words.
    pub effect: String,
    /// Parameters fitted (global), or per sample.
    pub parameters: String,
    /// RMS residual in motion after it (m/s²).
    pub rms: f64,
    /// The share of the baseline's residual energy it removes (`1 − (rms/base)²`).
    pub explained: f64,
}

/// The sampling asynchrony of the chips, from their gyros.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Asynchrony {
    /// RMS over samples and chips of `|e_j|` (rad/s), the chips' disagreement in motion.
    pub disagreement: f64,
    /// The mean gyro noise at rest of a triad's three channels together (rad/s), `√3 σ`.
    pub noise: f64,
    /// Share of the disagreement's energy along ω̇.
    pub along_wdot: f64,
    /// Samples with `|ω̇|` above [`DELAY_MIN_WDOT`].
    pub delay_samples: usize,
    /// 5 % and 95 % quantiles of the delays relative to the chips' mean (ms).
    pub delay_quantiles_ms: [f64; 2],
    /// Per chip, the period of its delays (reads) and the sawtooth's peak-to-peak (ms) and
    /// share of variance explained.
    pub periods: Vec<ChipPeriod>,
    /// Median over samples of `|corr|` between the accelerometer residual's dominant
    /// per-chip pattern and the delays.
    pub residual_delay_corr: f64,
    /// The same with the delays of a random other sample.
    pub residual_delay_corr_shuffled: f64,
    /// Residual in motion over the delay samples, the baseline (m/s²).
    pub jerk_base_rms: f64,
    /// With a per-sample jerk entering each chip by its delay.
    pub jerk_rms: f64,
    /// Control: the delays shuffled in time.
    pub jerk_shuffled_rms: f64,
    /// Control: random per-chip weights.
    pub jerk_random_rms: f64,
    /// The share of the residual energy the jerk nuisance removes.
    pub jerk_explained: f64,
}

/// The period of one chip's delays.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ChipPeriod {
    /// Chip (1-based).
    pub chip: usize,
    /// Period (reads).
    pub period: f64,
    /// Sawtooth peak-to-peak (ms).
    pub peak_to_peak_ms: f64,
    /// Share of the delays' variance the sawtooth explains.
    pub explained: f64,
}

/// What bounds the tilt closure.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ClosureBound {
    /// Per transition: closure error with the combined gyros (degrees).
    pub observed_deg: Vec<f64>,
    /// Per transition: RMS over chips of each chip's closure error vector about their
    /// mean (degrees), how well the chips agree.
    pub chip_spread_deg: Vec<f64>,
    /// Per transition: the largest step of the rate between two samples (°/s).
    pub largest_step_deg_s: Vec<f64>,
    /// Per transition: the closure σ predicted by the steps' unknown timing (degrees).
    pub predicted_deg: Vec<f64>,
    /// RMS of `observed_deg`.
    pub observed_rms_deg: f64,
    /// RMS of `predicted_deg`.
    pub predicted_rms_deg: f64,
    /// Correlation of observed and predicted over the transitions.
    pub correlation: f64,
}

/// The diagnosis of one log with its own calibration.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Diagnosis {
    /// The log.
    pub log: String,
    /// Moving samples with every gyro channel in range.
    pub samples: usize,
    /// Moving samples with a clipped gyro channel.
    pub clipped_samples: usize,
    /// The baseline's RMS residual in motion (m/s²).
    pub base_rms: f64,
    /// The baseline's RMS over the samples with a clipped gyro channel (ω from the channels
    /// in range).
    pub clipped_rms: f64,
    /// The effects, one by one.
    pub effects: Vec<Effect>,
    /// The asynchrony.
    pub asynchrony: Asynchrony,
    /// Relative delays of chips 1–4 (ms) over 200 consecutive reads with |ω̇| large, for the
    /// figure: `(read, [δ_1..δ_4])`, NaN where a read gives no delay.
    pub delay_trace: Vec<(usize, [f64; 4])>,
    /// The closure's bound.
    pub closure: ClosureBound,
}

type Row = SMatrix<f64, 24, 1>;

/// The calibrated model, as plain arrays.
struct Model {
    k: Vec<Vector3<f64>>,
    b: Vec<f64>,
    r: Vec<Vector3<f64>>,
    gain: Vec<Matrix3<f64>>,
    gain_inv: Vec<Matrix3<f64>>,
    c: Vec<Vector3<f64>>,
    gyro_range: Vec<f64>,
    gyro_noise: Vec<f64>,
    /// `A = [k, r × k]`, 24 × 6.
    a: SMatrix<f64, 24, 6>,
    /// `I − A (AᵀA)⁻¹ Aᵀ`.
    p: SMatrix<f64, 24, 24>,
    /// `(AᵀA)⁻¹ Aᵀ`.
    pinv: SMatrix<f64, 6, 24>,
}

impl Model {
    fn of(layout: &Layout) -> Result<Self, MimuError> {
        let s = layout.sensors();
        if s.len() != 24 || layout.gyros().len() != 8 {
            return Err(MimuError::compute(
                "the diagnosis needs 24 accelerometers and 8 gyros",
            ));
        }
        let k: Vec<Vector3<f64>> = s
            .iter()
            .map(|a| a.axis().into_inner() * a.scale())
            .collect();
        let r: Vec<Vector3<f64>> = s.iter().map(|a| *a.position()).collect();
        let mut a = SMatrix::<f64, 24, 6>::zeros();
        for i in 0..24 {
            let m = r[i].cross(&k[i]);
            for c in 0..3 {
                a[(i, c)] = k[i][c];
                a[(i, 3 + c)] = m[c];
            }
        }
        let ata = (a.transpose() * a)
            .try_inverse()
            .ok_or_else(|| MimuError::compute("the calibrated array does not determine f and ω̇"))?;
        let pinv = ata * a.transpose();
        let p = SMatrix::<f64, 24, 24>::identity() - a * pinv;
        let g = layout.gyros();
        let gain: Vec<Matrix3<f64>> = g.iter().map(|t| *t.gain()).collect();
        let gain_inv = gain
            .iter()
            .map(|m| m.try_inverse())
            .collect::<Option<Vec<_>>>()
            .ok_or_else(|| MimuError::compute("a gyro gain is singular"))?;
        Ok(Self {
            b: s.iter().map(|a| a.bias()).collect(),
            k,
            r,
            gain,
            gain_inv,
            c: g.iter().map(|t| *t.bias()).collect(),
            gyro_range: g
                .iter()
                .map(|t| t.range().unwrap_or(f64::INFINITY))
                .collect(),
            gyro_noise: g
                .iter()
                .map(|t| t.noise_std().unwrap_or(f64::NAN))
                .collect(),
            a,
            p,
            pinv,
        })
    }

    /// `y − b − k_iᵀ ω × (ω × r_i)` of one sample.
    fn reduced(&self, y: &[f64], w: &Vector3<f64>) -> Row {
        Row::from_fn(|i, _| y[i] - self.b[i] - self.k[i].dot(&w.cross(&w.cross(&self.r[i]))))
    }

    fn clipped(&self, g: &[f64]) -> bool {
        g.iter()
            .enumerate()
            .any(|(ch, v)| v.abs() >= self.gyro_range[ch / 3] * (1.0 - CLIP_MARGIN))
    }

    fn chip_rate(&self, g: &[f64], j: usize) -> Vector3<f64> {
        self.gain_inv[j] * (Vector3::new(g[3 * j], g[3 * j + 1], g[3 * j + 2]) - self.c[j])
    }
}

fn triads(g: &[f64]) -> Vec<[f64; 3]> {
    g.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect()
}

/// Sum of squares of a residual row.
fn energy(e: &Row) -> f64 {
    e.norm_squared()
}

/// Joint fit of global parameters: the residual energy left when `x` (24 × p per sample,
/// each projected by `P`) explains the projected residuals `e`.
fn global_fit(p: &SMatrix<f64, 24, 24>, e: &[Row], x: &[DMatrix<f64>]) -> f64 {
    let q = x[0].ncols();
    let mut xtx = DMatrix::<f64>::zeros(q, q);
    let mut xte = DVector::<f64>::zeros(q);
    let mut ee = 0.0;
    let pd = DMatrix::from_fn(24, 24, |i, j| p[(i, j)]);
    for (et, xt) in e.iter().zip(x) {
        let px = &pd * xt;
        let ev = DVector::from_column_slice(et.as_slice());
        xtx += px.transpose() * &px;
        xte += px.transpose() * ev;
        ee += energy(et);
    }
    // tiny ridge: a column that is identically zero leaves the rest alone
    let scale = (0..q).map(|c| xtx[(c, c)]).fold(0.0, f64::max).max(1e-300);
    for c in 0..q {
        xtx[(c, c)] += 1e-12 * scale;
    }
    match xtx.clone().cholesky() {
        Some(ch) => {
            let beta = ch.solve(&xte);
            (ee - beta.dot(&xte)).max(0.0)
        }
        None => ee,
    }
}

/// Residual energy of one sample with per-sample extra columns `x` (24 × 3) added to `A`.
fn per_sample_fit(a: &SMatrix<f64, 24, 6>, y: &Row, x: &SMatrix<f64, 24, 3>) -> f64 {
    let mut m = SMatrix::<f64, 24, 9>::zeros();
    m.fixed_columns_mut::<6>(0).copy_from(a);
    m.fixed_columns_mut::<3>(6).copy_from(x);
    let mut n = m.transpose() * m;
    let scale = n.diagonal().max().max(1e-300);
    for c in 0..9 {
        n[(c, c)] += 1e-12 * scale;
    }
    match n.cholesky() {
        Some(ch) => {
            let beta = ch.solve(&(m.transpose() * y));
            (y - m * beta).norm_squared()
        }
        None => y.norm_squared(),
    }
}

fn rms_of(energy: f64, rows: usize) -> f64 {
    (energy / (24 * rows).max(1) as f64).sqrt()
}

/// Diagnose `log` with its calibrated `layout` (`rest`: where the calibration found it at
/// rest).
///
/// # Errors
/// A [`MimuError`] when the layout is not the board's or its gyros do not combine.
pub fn diagnose(
    name: &str,
    layout: &Layout,
    log: &CalibrationLog,
    rest: &RestSummary,
) -> Result<Diagnosis, MimuError> {
    let m = Model::of(layout)?;
    let gyros = DynGyroCombination::from_layout(layout)?;
    let n = log.len();
    let t = log.time();
    let mut at_rest = vec![false; n];
    for &(a, b) in &rest.intervals {
        at_rest[a..b].iter_mut().for_each(|x| *x = true);
    }
    // ω of every sample (the previous one where the channels in range do not determine it)
    let mut omega = Vec::with_capacity(n);
    let mut last = Vector3::zeros();
    for s in 0..n {
        if let Some(w) = gyros.rate(&triads(log.gyro(s))) {
            last = w;
        }
        omega.push(last);
    }
    let moving: Vec<usize> = (1..n - 1)
        .filter(|&s| !at_rest[s] && !m.clipped(log.gyro(s)))
        .collect();
    let clipped: Vec<usize> = (1..n - 1)
        .filter(|&s| !at_rest[s] && m.clipped(log.gyro(s)))
        .collect();
    if moving.len() < 100 {
        return Err(MimuError::compute(format!(
            "{name}: {} moving samples in range, too few to diagnose",
            moving.len()
        )));
    }
    let reduced: Vec<Row> = moving
        .iter()
        .map(|&s| m.reduced(log.accel(s), &omega[s]))
        .collect();
    let base: Vec<Row> = reduced.iter().map(|y| m.p * y).collect();
    let base_energy: f64 = base.iter().map(energy).sum();
    let rows = moving.len();
    let base_rms = rms_of(base_energy, rows);
    let clipped_energy: f64 = clipped
        .iter()
        .map(|&s| energy(&(m.p * m.reduced(log.accel(s), &omega[s]))))
        .sum();
    let effect = |effect: &str, parameters: String, e: f64| Effect {
        effect: effect.to_owned(),
        parameters,
        rms: rms_of(e, rows),
        explained: 1.0 - e / base_energy,
    };
    let chip = |i: usize| i / 3;
    let mut effects = Vec::new();

    // per-chip constant time offsets: y_i(t + τ_chip) ≈ y_i + τ ẏ_i
    let x: Vec<DMatrix<f64>> = moving
        .iter()
        .map(|&s| {
            let (yp, ym) = (log.accel(s + 1), log.accel(s - 1));
            let dt = t[s + 1] - t[s - 1];
            let mut x = DMatrix::zeros(24, 8);
            for i in 0..24 {
                x[(i, chip(i))] = (yp[i] - ym[i]) / dt;
            }
            x
        })
        .collect();
    effects.push(effect(
        "constant time offset per chip",
        "8".into(),
        global_fit(&m.p, &base, &x),
    ));

    // the gyros' gain and misalignment: the nominal mountings with the calibrated biases
    let nominal_triads: Vec<TriadModel<f64>> = (0..8)
        .map(|j| {
            let g = chip_axes(j);
            TriadModel {
                gain: core::array::from_fn(|r| core::array::from_fn(|c| g[(r, c)])),
                bias: m.c[j].into(),
                weight: 1.0,
                range: Some(m.gyro_range[j]),
            }
        })
        .collect();
    let nominal_gyros = DynGyroCombination::new(&nominal_triads)?;
    let e: f64 = moving
        .iter()
        .map(|&s| {
            let w = nominal_gyros.rate(&triads(log.gyro(s))).unwrap_or(omega[s]);
            energy(&(m.p * m.reduced(log.accel(s), &w)))
        })
        .sum();
    effects.push(effect(
        "gyro gains and misalignments: nominal instead of calibrated",
        "−(the 72 calibrated)".into(),
        e,
    ));

    // g-sensitivity of the gyros: g_j − c_j − G_j ω = S_j f per chip, fitted, then removed
    let forces: Vec<Vector3<f64>> = reduced
        .iter()
        .map(|y| (m.pinv * y).fixed_rows::<3>(0).into_owned())
        .collect();
    let mut corrected: Vec<Vec<f64>> = moving.iter().map(|&s| log.gyro(s).to_vec()).collect();
    for j in 0..8 {
        let mut ftf = Matrix3::zeros();
        let mut fte = Matrix3::zeros();
        for (q, &s) in moving.iter().enumerate() {
            let g = log.gyro(s);
            let e =
                Vector3::new(g[3 * j], g[3 * j + 1], g[3 * j + 2]) - m.c[j] - m.gain[j] * omega[s];
            ftf += forces[q] * forces[q].transpose();
            fte += forces[q] * e.transpose();
        }
        let Some(inv) = ftf.try_inverse() else {
            continue;
        };
        let sj = (inv * fte).transpose();
        for (q, g) in corrected.iter_mut().enumerate() {
            let d = sj * forces[q];
            for c in 0..3 {
                g[3 * j + c] -= d[c];
            }
        }
    }
    let e: f64 = moving
        .iter()
        .zip(&corrected)
        .map(|(&s, g)| {
            let w = gyros.rate(&triads(g)).unwrap_or(omega[s]);
            energy(&(m.p * m.reduced(log.accel(s), &w)))
        })
        .sum();
    effects.push(effect("gyro g-sensitivity", "72 (9 per chip)".into(), e));

    // the chips' low-pass filters: the centripetal term through a first-order low-pass
    let centripetal: Vec<Row> = omega
        .iter()
        .map(|w| Row::from_fn(|i, _| m.k[i].dot(&w.cross(&w.cross(&m.r[i])))))
        .collect();
    let dt = crate::evaluate::median(&t.windows(2).map(|w| w[1] - w[0]).collect::<Vec<_>>());
    for fc in LOW_PASS_HZ {
        let alpha = (-2.0 * std::f64::consts::PI * fc * dt).exp();
        let mut filtered = Vec::with_capacity(n);
        let mut state = centripetal[0];
        for c in &centripetal {
            state = state * alpha + c * (1.0 - alpha);
            filtered.push(state);
        }
        let e: f64 = moving
            .iter()
            .map(|&s| {
                let y = log.accel(s);
                let row = Row::from_fn(|i, _| y[i] - m.b[i] - filtered[s][i]);
                energy(&(m.p * row))
            })
            .sum();
        effects.push(effect(
            &format!("centripetal term through a first-order low-pass at {fc} Hz"),
            "0 (fixed cut-off)".into(),
            e,
        ));
    }

    // accelerometer non-linearity: y² (and y³) per sensor
    for (label, powers) in [("quadratic", 1usize), ("quadratic and cubic", 2)] {
        let x: Vec<DMatrix<f64>> = moving
            .iter()
            .map(|&s| {
                let y = log.accel(s);
                let mut x = DMatrix::zeros(24, 24 * powers);
                for i in 0..24 {
                    x[(i, i)] = y[i] * y[i];
                    if powers == 2 {
                        x[(i, 24 + i)] = y[i] * y[i] * y[i];
                    }
                }
                x
            })
            .collect();
        effects.push(effect(
            &format!("accelerometer non-linearity, {label}"),
            format!("{}", 24 * powers),
            global_fit(&m.p, &base, &x),
        ));
    }

    let asynchrony = asynchrony(&m, log, &moving, &omega, &base, &reduced);
    let delay_trace = delay_trace(&m, log, &moving, &omega);
    let closure = closure_bound(&m, log, rest, &omega);
    Ok(Diagnosis {
        log: name.to_owned(),
        samples: rows,
        clipped_samples: clipped.len(),
        base_rms,
        clipped_rms: rms_of(clipped_energy, clipped.len()),
        effects,
        asynchrony: asynchrony?,
        delay_trace,
        closure,
    })
}

/// ω̇ at sample `s` by central difference.
fn wdot(omega: &[Vector3<f64>], t: &[f64], s: usize) -> Vector3<f64> {
    (omega[s + 1] - omega[s - 1]) / (t[s + 1] - t[s - 1])
}

/// The per-chip delays of sample `s` (s), or `None` where `|ω̇|` is small.
fn delays(m: &Model, log: &CalibrationLog, omega: &[Vector3<f64>], s: usize) -> Option<[f64; 8]> {
    let wd = wdot(omega, log.time(), s);
    let nn = wd.norm_squared();
    if nn < DELAY_MIN_WDOT * DELAY_MIN_WDOT {
        return None;
    }
    let g = log.gyro(s);
    Some(core::array::from_fn(|j| {
        (m.chip_rate(g, j) - omega[s]).dot(&wd) / nn
    }))
}

fn centred(v: &[f64; 8]) -> [f64; 8] {
    let mean = v.iter().sum::<f64>() / 8.0;
    v.map(|x| x - mean)
}

fn abs_corr(a: &[f64; 8], b: &[f64; 8]) -> f64 {
    let (a, b) = (centred(a), centred(b));
    let dot: f64 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
    let na = a.iter().map(|x| x * x).sum::<f64>().sqrt();
    let nb = b.iter().map(|x| x * x).sum::<f64>().sqrt();
    (dot / (na * nb)).abs()
}

fn asynchrony(
    m: &Model,
    log: &CalibrationLog,
    moving: &[usize],
    omega: &[Vector3<f64>],
    base: &[Row],
    reduced: &[Row],
) -> Result<Asynchrony, MimuError> {
    let t = log.time();
    let (mut ee, mut along, mut count) = (0.0, 0.0, 0usize);
    for &s in moving {
        let wd = wdot(omega, t, s);
        let g = log.gyro(s);
        for j in 0..8 {
            let e = m.chip_rate(g, j) - omega[s];
            ee += e.norm_squared();
            if wd.norm() > 0.0 {
                along += e.dot(&wd.normalize()).powi(2);
            }
        }
        count += 8;
    }
    // the samples with a delay, and their delays
    let mut idx = Vec::new();
    let mut del = Vec::new();
    for (q, &s) in moving.iter().enumerate() {
        if let Some(d) = delays(m, log, omega, s) {
            idx.push(q);
            del.push(d);
        }
    }
    if del.len() < 50 {
        return Err(MimuError::compute(format!(
            "{} samples with |ω̇| above {DELAY_MIN_WDOT} rad/s², too few for the delays",
            del.len()
        )));
    }
    let mut rel: Vec<f64> = del.iter().flat_map(centred).collect();
    rel.sort_by(f64::total_cmp);
    let quant = |p: f64| rel[((rel.len() - 1) as f64 * p).round() as usize] * 1e3;
    let reads: Vec<f64> = idx.iter().map(|&q| moving[q] as f64).collect();
    let periods = (0..8)
        .map(|j| {
            let d: Vec<f64> = del.iter().map(|d| centred(d)[j]).collect();
            chip_period(j + 1, &reads, &d)
        })
        .collect();
    // the accelerometer residual's dominant per-chip pattern against the delays
    let mut rng = ChaCha8Rng::seed_from_u64(SEED);
    let mut perm: Vec<usize> = (0..del.len()).collect();
    perm.shuffle(&mut rng);
    let (mut corr, mut corr_shuffled) = (Vec::new(), Vec::new());
    for (n, &q) in idx.iter().enumerate() {
        let mut e = SMatrix::<f64, 8, 3>::zeros();
        for j in 0..8 {
            let kj = Matrix3::from_rows(&[
                m.k[3 * j].transpose(),
                m.k[3 * j + 1].transpose(),
                m.k[3 * j + 2].transpose(),
            ]);
            let ej = Vector3::new(base[q][3 * j], base[q][3 * j + 1], base[q][3 * j + 2]);
            let body = kj.try_inverse().map_or(Vector3::zeros(), |k| k * ej);
            e.set_row(j, &body.transpose());
        }
        let svd = e.svd(true, false);
        let Some(u) = svd.u else { continue };
        let (mut best, mut at) = (0.0, 0);
        for (c, s) in svd.singular_values.iter().enumerate() {
            if *s > best {
                best = *s;
                at = c;
            }
        }
        let pattern: [f64; 8] = core::array::from_fn(|j| u[(j, at)] * best);
        corr.push(abs_corr(&pattern, &del[n]));
        corr_shuffled.push(abs_corr(&pattern, &del[perm[n]]));
    }
    // the jerk nuisance, with the controls
    let jerk = |weights: &dyn Fn(usize) -> [f64; 8]| -> f64 {
        idx.iter()
            .enumerate()
            .map(|(n, &q)| {
                let w = weights(n);
                let x = SMatrix::<f64, 24, 3>::from_fn(|i, c| w[i / 3] * m.k[i][c]);
                per_sample_fit(&m.a, &reduced[q], &x)
            })
            .sum()
    };
    let random: Vec<[f64; 8]> = (0..del.len())
        .map(|_| core::array::from_fn(|_| rng.random::<f64>() - 0.5))
        .collect();
    let base_e: f64 = idx.iter().map(|&q| energy(&base[q])).sum();
    let rows = idx.len();
    let jerk_e = jerk(&|n| del[n]);
    let noise = rms(&m.gyro_noise) * 3f64.sqrt();
    Ok(Asynchrony {
        disagreement: (ee / count as f64).sqrt(),
        noise,
        along_wdot: along / ee,
        delay_samples: rows,
        delay_quantiles_ms: [quant(0.05), quant(0.95)],
        periods,
        residual_delay_corr: median(&corr),
        residual_delay_corr_shuffled: median(&corr_shuffled),
        jerk_base_rms: rms_of(base_e, rows),
        jerk_rms: rms_of(jerk_e, rows),
        jerk_shuffled_rms: rms_of(jerk(&|n| del[perm[n]]), rows),
        jerk_random_rms: rms_of(jerk(&|n| random[n]), rows),
        jerk_explained: 1.0 - jerk_e / base_e,
    })
}

/// The strongest line of the delays `d` at reads `n` (a periodogram over 0.005–0.5 cycles
/// per read, refined around its peak), fitted with a sawtooth of that frequency.
fn chip_period(chip: usize, n: &[f64], d: &[f64]) -> ChipPeriod {
    let power = |nu: f64| {
        let (mut re, mut im) = (0.0, 0.0);
        for (x, v) in n.iter().zip(d) {
            let (s, c) = (2.0 * std::f64::consts::PI * nu * x).sin_cos();
            re += v * c;
            im -= v * s;
        }
        (re * re + im * im, im.atan2(re))
    };
    let (lo, hi, steps) = (0.005, 0.5, 2000);
    let grid = |a: f64, b: f64, k: usize| (0..=k).map(move |i| a + (b - a) * i as f64 / k as f64);
    let best = |g: Vec<f64>| {
        g.into_iter()
            .map(|nu| (nu, power(nu).0))
            .fold((lo, -1.0), |acc, x| if x.1 > acc.1 { x } else { acc })
            .0
    };
    let coarse = best(grid(lo, hi, steps).collect());
    let step = (hi - lo) / steps as f64;
    let nu = best(grid(coarse - step, coarse + step, 200).collect());
    let phase = power(nu).1;
    let total: f64 = {
        let mean = d.iter().sum::<f64>() / d.len() as f64;
        d.iter().map(|v| (v - mean).powi(2)).sum()
    };
    let mut fit = (0.0, 0.0);
    for q in [std::f64::consts::FRAC_PI_2, -std::f64::consts::FRAC_PI_2] {
        let theta: Vec<f64> = n
            .iter()
            .map(|x| (nu * x + (phase + q) / (2.0 * std::f64::consts::PI)).rem_euclid(1.0) - 0.5)
            .collect();
        let x = DMatrix::from_fn(n.len(), 2, |r, c| if c == 0 { theta[r] } else { 1.0 });
        let y = DVector::from_column_slice(d);
        let Ok(beta) = (x.transpose() * &x)
            .cholesky()
            .ok_or(())
            .map(|ch| ch.solve(&(x.transpose() * &y)))
        else {
            continue;
        };
        let res = (&y - &x * &beta).norm_squared();
        let explained = 1.0 - res / total;
        if explained > fit.0 {
            fit = (explained, beta[0].abs());
        }
    }
    ChipPeriod {
        chip,
        period: 1.0 / nu,
        peak_to_peak_ms: fit.1 * 1e3,
        explained: fit.0,
    }
}

/// Relative delays of chips 1–4 over the 200 reads with the most delays.
fn delay_trace(
    m: &Model,
    log: &CalibrationLog,
    moving: &[usize],
    omega: &[Vector3<f64>],
) -> Vec<(usize, [f64; 4])> {
    let has: Vec<bool> = {
        let mut v = vec![false; log.len()];
        for &s in moving {
            v[s] = delays(m, log, omega, s).is_some();
        }
        v
    };
    let span = 200.min(log.len());
    let mut count: usize = has[..span].iter().filter(|x| **x).count();
    let (mut best, mut at) = (count, 0);
    for s in span..log.len() {
        count += usize::from(has[s]);
        count -= usize::from(has[s - span]);
        if count > best {
            best = count;
            at = s + 1 - span;
        }
    }
    (at..at + span)
        .map(|s| {
            let d = if has[s] {
                delays(m, log, omega, s).map(|d| centred(&d))
            } else {
                None
            };
            let v = d.map_or([f64::NAN; 4], |d| core::array::from_fn(|j| d[j] * 1e3));
            (s, v)
        })
        .collect()
}

/// Gravity direction over samples `a..b` of the corrected accelerometers (least squares on
/// the gains, at rest).
fn gravity(m: &Model, log: &CalibrationLog, a: usize, b: usize) -> Vector3<f64> {
    let mut mean = [0.0; 24];
    for s in a..b {
        for (x, y) in mean.iter_mut().zip(log.accel(s)) {
            *x += y / (b - a) as f64;
        }
    }
    let mut ktk = Matrix3::zeros();
    let mut kty = Vector3::zeros();
    for ((k, y), b) in m.k.iter().zip(&mean).zip(&m.b) {
        ktk += k * k.transpose();
        kty += k * (y - b);
    }
    ktk.try_inverse()
        .map_or(Vector3::z(), |k| k * kty)
        .normalize()
}

fn closure_bound(
    m: &Model,
    log: &CalibrationLog,
    rest: &RestSummary,
    omega: &[Vector3<f64>],
) -> ClosureBound {
    let t = log.time();
    let dt = median(&t.windows(2).map(|w| w[1] - w[0]).collect::<Vec<_>>());
    let half = ((CLOSURE_WINDOW / dt).round() as usize).max(2);
    let mut out = ClosureBound {
        observed_deg: Vec::new(),
        chip_spread_deg: Vec::new(),
        largest_step_deg_s: Vec::new(),
        predicted_deg: Vec::new(),
        observed_rms_deg: f64::NAN,
        predicted_rms_deg: f64::NAN,
        correlation: f64::NAN,
    };
    for w in rest.intervals.windows(2) {
        let ((a0, b0), (a1, b1)) = (w[0], w[1]);
        if t[a1] - t[b0 - 1] > MAX_TRANSITION || b0 - a0 < half || b1 - a1 < half {
            continue;
        }
        let (s0, s1) = (b0 - half / 2, a1 + half / 2);
        if (s0..s1).any(|s| m.clipped(log.gyro(s))) {
            continue;
        }
        let f0 = gravity(m, log, b0 - half, b0);
        let f1 = gravity(m, log, a1, a1 + half);
        let integrate = |rate: &dyn Fn(usize) -> Vector3<f64>| {
            let mut r = Rotation3::identity();
            let mut path = Vec::with_capacity(s1 - s0);
            for s in s0..s1 {
                path.push(r);
                r *= Rotation3::new(rate(s) * (t[s + 1] - t[s]));
            }
            (r, path)
        };
        let (r, path) = integrate(&|s| omega[s]);
        let err = f1.cross(&(r.transpose() * f0));
        let chips: Vec<Vector3<f64>> = (0..8)
            .map(|j| {
                let (rj, _) = integrate(&|s| m.chip_rate(log.gyro(s), j));
                f1.cross(&(rj.transpose() * f0))
            })
            .collect();
        let mean = chips.iter().sum::<Vector3<f64>>() / 8.0;
        let spread = (chips.iter().map(|c| (c - mean).norm_squared()).sum::<f64>() / 8.0).sqrt();
        // each step Δω at an unknown time within its sample: σ² = |Δω Δt|² / 12 per step,
        // the part across gravity at the end, in the end frame
        let (mut var, mut largest) = (0.0, 0.0f64);
        for (q, s) in (s0..s1 - 1).enumerate() {
            let step = omega[s + 1] - omega[s];
            largest = largest.max(step.norm());
            let e = r.transpose() * path[q + 1] * (step * (t[s + 1] - t[s]));
            let perp = e - f1 * e.dot(&f1);
            var += perp.norm_squared() / 12.0;
        }
        out.observed_deg
            .push(err.norm().clamp(0.0, 1.0).asin().to_degrees());
        out.chip_spread_deg.push(spread.to_degrees());
        out.largest_step_deg_s.push(largest.to_degrees());
        out.predicted_deg.push(var.sqrt().to_degrees());
    }
    out.observed_rms_deg = rms(&out.observed_deg);
    out.predicted_rms_deg = rms(&out.predicted_deg);
    out.correlation = correlation(&out.observed_deg, &out.predicted_deg);
    out
}

/// Pearson correlation of two equally long series (NaN for fewer than three points).
pub fn correlation(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len() as f64;
    if a.len() < 3 {
        return f64::NAN;
    }
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let cov: f64 = a.iter().zip(b).map(|(x, y)| (x - ma) * (y - mb)).sum();
    let va: f64 = a.iter().map(|x| (x - ma).powi(2)).sum();
    let vb: f64 = b.iter().map(|y| (y - mb).powi(2)).sum();
    cov / (va * vb).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sawtooth_is_found_with_its_period_and_amplitude() {
        let n: Vec<f64> = (0..3000).filter(|k| k % 3 != 0).map(f64::from).collect();
        let d: Vec<f64> = n
            .iter()
            .map(|x| 0.9e-3 * ((x / 37.0).rem_euclid(1.0) - 0.5))
            .collect();
        let p = chip_period(1, &n, &d);
        assert!((p.period - 37.0).abs() < 0.05, "{p:?}");
        assert!((p.peak_to_peak_ms - 0.9).abs() < 0.05, "{p:?}");
        assert!(p.explained > 0.95, "{p:?}");
    }

    #[test]
    fn correlation_of_a_line_is_one() {
        assert!((correlation(&[1.0, 2.0, 3.0], &[2.0, 4.0, 6.5]) - 0.998).abs() < 1e-2);
        assert!(correlation(&[1.0, 2.0], &[1.0, 2.0]).is_nan());
        let a = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0];
        assert!((abs_corr(&a, &a.map(|x| -2.0 * x)) - 1.0).abs() < 1e-12);
    }
}
