//! Run-time and design-time costs of the angular-acceleration estimators.
//!
//! * `estimate_per_sample/{mode}/{f64|f32}/N={6,12,96}`: `Estimator::estimate` on one sample,
//!   looped over 1024 pre-drawn samples (throughput = samples, so criterion's time per
//!   element is the cost of one sample).
//! * Batches of 10⁶ samples against the stream floor are in `benches/batch.rs`.
//! * `design/{gyro_free|gyro_aided}/N={6,96,1000,10000}`: `Design::gyro_free` / `gyro_aided`
//!   on random generic layouts (N = 6 gyro-free is configuration 1: a generic 6-sensor layout
//!   is gyro-aided only), beside `design/thin_qr_Nx12/N={1000,10000}`, the same-run baseline:
//!   one faer Householder QR (R only) of a seeded N × 12 matrix, the least a gyro-free design
//!   of N sensors computes (the target: N = 1000 in ≤ 1 ms, `docs/performance.md`); `…_weighted/N=1000` are
//!   the same designs with per-sensor σ spread over three decades.
//!
//! Inputs are seeded (ChaCha8, fixed seeds): positions 0.02–0.5 m, random unit axes, noise
//! std 1e-3 m/s², readings ±50 m/s², rates ±10 rad/s.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use leverarm::array::{Accelerometer, Layout, config1};
use leverarm::design::{AccelNoise, Design};
use leverarm::solve::DynEstimator;
use leverarm::solve::Mode;
use nalgebra::{RealField, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use std::hint::black_box;
use std::time::Duration;

const NOISE: AccelNoise = AccelNoise::Uniform(1e-3);

fn unit(rng: &mut ChaCha8Rng) -> Vector3<f64> {
    loop {
        let v = Vector3::from_fn(|_, _| rng.sample::<f64, _>(StandardNormal));
        if v.norm() > 1e-3 {
            return v.normalize();
        }
    }
}

/// A random generic layout of `n` single-axis sensors.
fn random_layout(n: usize, seed: u64) -> Layout {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let sensors = (0..n)
        .map(|_| {
            let p = unit(&mut rng) * rng.random_range(0.02..0.5);
            Accelerometer::new(p, unit(&mut rng)).expect("finite, unit axis")
        })
        .collect();
    Layout::new(sensors).expect("continuous draws never coincide")
}

/// The layout benchmarked for `n` sensors in `mode`.
fn layout_for(n: usize, mode: Mode) -> Layout {
    if n == 6 && mode == Mode::GyroFree {
        config1(0.05).expect("valid arm")
    } else {
        random_layout(n, 1000 + n as u64)
    }
}

fn estimator(n: usize, mode: Mode) -> DynEstimator<f64> {
    Design::new(&layout_for(n, mode), &NOISE, mode, &Default::default())
        .expect("identifiable")
        .into_estimator()
}

/// `samples` seeded samples of `n` readings, row-major, and one gyro rate per sample.
fn inputs(n: usize, samples: usize, seed: u64) -> (Vec<f64>, Vec<Vector3<f64>>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let readings = (0..n * samples)
        .map(|_| rng.random_range(-50.0..50.0))
        .collect();
    let omegas = (0..samples)
        .map(|_| Vector3::from_fn(|_, _| rng.random_range(-10.0..10.0)))
        .collect();
    (readings, omegas)
}

fn type_name<T: 'static>() -> &'static str {
    if std::any::TypeId::of::<T>() == std::any::TypeId::of::<f32>() {
        "f32"
    } else {
        "f64"
    }
}

fn bench_per_sample_for<T: RealField + Copy + 'static>(
    c: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    est: &DynEstimator<T>,
    readings: &[T],
    omegas: &[Vector3<T>],
) {
    let n = est.sensors();
    let samples = omegas.len();
    c.throughput(Throughput::Elements(samples as u64));
    c.bench_function(
        BenchmarkId::new(
            format!("{}/{}", est.mode(), type_name::<T>()),
            format!("N={n}"),
        ),
        |b| {
            b.iter(|| {
                for (sample, w) in readings.chunks_exact(n).zip(omegas) {
                    black_box(est.estimate(black_box(sample), black_box(w)));
                }
            })
        },
    );
}

/// Per-sample `Estimator::estimate`, f64 and f32, both modes, N = 6, 12, 96.
fn per_sample(c: &mut Criterion) {
    const SAMPLES: usize = 1024;
    let mut g = c.benchmark_group("estimate_per_sample");
    g.measurement_time(Duration::from_secs(3))
        .warm_up_time(Duration::from_secs(1));
    for mode in [Mode::GyroFree, Mode::GyroAided] {
        for n in [6, 12, 96] {
            let est = estimator(n, mode);
            let (a, w) = inputs(n, SAMPLES, 7 + n as u64);
            bench_per_sample_for(&mut g, &est, &a, &w);
            let est32 = est.cast::<f32>();
            let a32: Vec<f32> = a.iter().map(|&x| x as f32).collect();
            let w32: Vec<Vector3<f32>> = w.iter().map(|v| v.cast()).collect();
            bench_per_sample_for(&mut g, &est32, &a32, &w32);
        }
    }
    g.finish();
}

/// Estimator design (faer QR and SVDs, gains, covariance) for N = 6, 96, 1000, 10 000, and
/// the thin-QR baseline for N = 1000 and 10 000.
fn design(c: &mut Criterion) {
    let mut g = c.benchmark_group("design");
    g.measurement_time(Duration::from_secs(3))
        .warm_up_time(Duration::from_secs(1))
        .throughput(Throughput::Elements(1));
    for n in [1000, 10_000] {
        g.sample_size(if n > 1000 { 10 } else { 20 });
        let mut rng = ChaCha8Rng::seed_from_u64(n as u64);
        let m = faer::Mat::<f64>::from_fn(n, 12, |_, _| rng.sample(StandardNormal));
        g.bench_function(BenchmarkId::new("thin_qr_Nx12", format!("N={n}")), |b| {
            b.iter(|| black_box(black_box(&m).qr().thin_R().to_owned()))
        });
    }
    g.sample_size(100);
    for n in [6, 96, 1000, 10_000] {
        if n >= 1000 {
            g.sample_size(if n > 1000 { 10 } else { 20 });
        }
        for mode in [Mode::GyroFree, Mode::GyroAided] {
            let layout = layout_for(n, mode);
            let name = match mode {
                Mode::GyroFree if n == 6 => "gyro_free(config1)".to_owned(),
                other => other.to_string().replace('-', "_"),
            };
            g.bench_function(BenchmarkId::new(&name, format!("N={n}")), |b| {
                b.iter(|| {
                    let d = Design::new(black_box(&layout), &NOISE, mode, &Default::default());
                    black_box(d.expect("identifiable"))
                })
            });
            if n == 1000 {
                // unequal weights: σ log-uniform over three decades (the rows really sort)
                let mut rng = ChaCha8Rng::seed_from_u64(77);
                let spread = AccelNoise::PerSensor(
                    (0..n)
                        .map(|_| 1e-3 * 10f64.powf(rng.random_range(0.0..3.0)))
                        .collect(),
                );
                g.bench_function(
                    BenchmarkId::new(format!("{name}_weighted"), "N=1000"),
                    |b| {
                        b.iter(|| {
                            let d =
                                Design::new(black_box(&layout), &spread, mode, &Default::default());
                            black_box(d.expect("identifiable"))
                        })
                    },
                );
            }
        }
    }
    g.finish();
}

criterion_group!(benches, per_sample, design);
criterion_main!(benches);
