//! Per-sample cost of fused maximum-likelihood estimation (`docs/fused.md`).
//!
//! * `fused_per_sample/{form}/{f64|f32}/N={12,24}`: one fused solve (ω, ω̇, f from the array
//!   and one gyro triad), looped over 1024 pre-drawn noisy samples (throughput = samples, so
//!   criterion's time per element is the cost of one sample); `form` is the heap
//!   `FusedEstimator`, the fixed-size `FixedFusedEstimator`, or `gyro_free` (no gyro, warm
//!   start and sign from the previous estimate: the tracking case).
//! * `baseline_gyro_aided/{f64|f32}/N={12,24}`: the linear gyro-aided `Estimator::estimate`
//!   on the same samples, measured in the same run.
//!
//! Inputs are seeded (ChaCha8): N = 12 is the tetrahedron preset (10 cm), N = 24 a random
//! layout of single-axis sensors in a 10 cm cube; accelerometer noise 0.01 m/s², gyro noise
//! 0.01 rad/s, |ω| uniform in 0–30 rad/s, |ω̇| up to 50 rad/s², gravity plus 0–2 m/s².
//! The mean number of Gauss–Newton iterations on these inputs is printed once.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use leverarm::array::{Accelerometer, Layout, tetrahedron};
use leverarm::design::{AccelNoise, FusedDesign, FusedOptions, GyroTriad};
use leverarm::solve::{DynFusedEstimator, FixedFusedEstimator};
use nalgebra::{RealField, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use std::hint::black_box;
use std::time::Duration;

const SAMPLES: usize = 1024;
const SIGMA_A: f64 = 0.01;
const SIGMA_G: f64 = 0.01;

fn unit(rng: &mut ChaCha8Rng) -> Vector3<f64> {
    loop {
        let v = Vector3::from_fn(|_, _| rng.sample::<f64, _>(StandardNormal));
        if v.norm() > 1e-3 {
            return v.normalize();
        }
    }
}

fn layout(n: usize) -> Layout {
    if n == 12 {
        return tetrahedron(0.1).expect("valid arm");
    }
    let mut rng = ChaCha8Rng::seed_from_u64(2400 + n as u64);
    let sensors = (0..n)
        .map(|_| {
            let p = Vector3::from_fn(|_, _| rng.random_range(-0.05..0.05));
            Accelerometer::new(p, unit(&mut rng)).expect("finite, unit axis")
        })
        .collect();
    Layout::new(sensors).expect("continuous draws never coincide")
}

/// `SAMPLES` noisy samples of `layout`: readings (row-major), gyro readings, true rates.
fn inputs(layout: &Layout, seed: u64) -> (Vec<f64>, Vec<Vector3<f64>>, Vec<Vector3<f64>>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (mut a, mut y, mut w) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..SAMPLES {
        let omega = unit(&mut rng) * rng.random_range(0.0..30.0);
        let wd = unit(&mut rng) * rng.random_range(0.0..50.0);
        let f = Vector3::new(0.0, 0.0, 9.8) + unit(&mut rng) * rng.random_range(0.0..2.0);
        for r in leverarm::model::readings(layout, &f, &omega, &wd) {
            a.push(r + SIGMA_A * rng.sample::<f64, _>(StandardNormal));
        }
        y.push(omega + unit(&mut rng) * SIGMA_G * rng.sample::<f64, _>(StandardNormal).abs());
        w.push(omega);
    }
    (a, y, w)
}

fn type_name<T: 'static>() -> &'static str {
    if std::any::TypeId::of::<T>() == std::any::TypeId::of::<f32>() {
        "f32"
    } else {
        "f64"
    }
}

/// The estimators of one layout in one scalar type: fused with the gyro, gyro-free, and the
/// gyro-aided baseline.
struct Estimators<T: RealField + Copy> {
    fused: DynFusedEstimator<T>,
    free: DynFusedEstimator<T>,
    aided: leverarm::solve::DynEstimator<T>,
}

/// One layout's samples in one scalar type: readings (row-major), gyro readings, true rates.
struct Samples<T: RealField + Copy> {
    a: Vec<T>,
    y: Vec<Vector3<T>>,
    w: Vec<Vector3<T>>,
}

fn bench_type<T: RealField + Copy + 'static>(
    g: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    n: usize,
    e: &Estimators<T>,
    s: &Samples<T>,
) {
    let (fused, free, aided) = (&e.fused, &e.free, &e.aided);
    let (a, y, w) = (&s.a[..], &s.y[..], &s.w[..]);
    let ty = type_name::<T>();
    let id = |what: &str| BenchmarkId::new(format!("{what}/{ty}"), format!("N={n}"));
    g.bench_function(id("baseline_gyro_aided"), |b| {
        b.iter(|| {
            for (s, yk) in a.chunks_exact(n).zip(y) {
                black_box(aided.estimate(black_box(s), black_box(yk)));
            }
        })
    });
    g.bench_function(id("fused_heap"), |b| {
        b.iter(|| {
            for (s, yk) in a.chunks_exact(n).zip(y) {
                black_box(fused.estimate(black_box(s), core::slice::from_ref(black_box(yk)), None));
            }
        })
    });
    if n == 12 {
        let fixed: FixedFusedEstimator<T, 12, 1> = fused.to_fixed().expect("12 sensors, 1 triad");
        g.bench_function(id("fused_fixed"), |b| {
            b.iter(|| {
                for (s, yk) in a.chunks_exact(12).zip(y) {
                    let s: &[T; 12] = s.try_into().expect("12 readings");
                    black_box(fixed.estimate(black_box(s), &[*black_box(yk)], None));
                }
            })
        });
    }
    // tracking without a gyro: the previous estimate is the true rate of the sample before
    // (a stream at a high rate), which sets the sign
    g.bench_function(id("fused_gyro_free"), |b| {
        b.iter(|| {
            for (s, wk) in a.chunks_exact(n).zip(w) {
                black_box(free.estimate(black_box(s), &[], Some(black_box(wk))));
            }
        })
    });
}

fn per_sample(c: &mut Criterion) {
    let mut g = c.benchmark_group("fused_per_sample");
    g.throughput(Throughput::Elements(SAMPLES as u64))
        .measurement_time(Duration::from_secs(2))
        .warm_up_time(Duration::from_millis(500));
    for n in [12, 24] {
        let layout = layout(n);
        let noise = AccelNoise::Uniform(SIGMA_A);
        let gyro = GyroTriad::new(SIGMA_G).expect("positive");
        let d = FusedDesign::new(&layout, &noise, &[gyro], &FusedOptions::default())
            .expect("identifiable");
        let free = FusedDesign::gyro_free(&layout, &noise).expect("identifiable");
        let (a, y, w) = inputs(&layout, 77 + n as u64);
        let iterations: u32 = a
            .chunks_exact(n)
            .zip(&y)
            .map(|(s, yk)| d.estimator().estimate(s, &[*yk], None).report.iterations)
            .sum();
        eprintln!(
            "N = {n}: {:.2} Gauss–Newton iterations per sample (with the gyro)",
            f64::from(iterations) / SAMPLES as f64
        );
        let e64 = Estimators {
            fused: d.estimator().clone(),
            free: free.estimator().clone(),
            aided: d.linear().estimator().clone(),
        };
        let s32 = Samples {
            a: a.iter().map(|&x| x as f32).collect(),
            y: y.iter().map(|v| v.cast()).collect(),
            w: w.iter().map(|v| v.cast()).collect(),
        };
        bench_type(&mut g, n, &e64, &Samples { a, y, w });
        let e32 = Estimators {
            fused: e64.fused.cast::<f32>(),
            free: e64.free.cast::<f32>(),
            aided: e64.aided.cast::<f32>(),
        };
        bench_type(&mut g, n, &e32, &s32);
    }
    g.finish();
}

criterion_group!(benches, per_sample);
criterion_main!(benches);
