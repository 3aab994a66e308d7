//! Batch ω̇ over 10⁶ samples against the stream floor, measured in the same run (issue 11,
//! target 1: a batch at ≥ 0.9× the floor).
//!
//! Groups `batch_{f64|f32}_N{6|12}_{gyro_free|gyro_aided}`, each over one seeded buffer of
//! 10⁶ samples (row-major, N readings per sample; readings ±50 m/s², rates ±10 rad/s):
//!
//! * `floor`: the stream floor — read every sample once (its N readings, and its gyro rate
//!   gyro-aided) and write three numbers for it (each the sum of every third reading, plus the
//!   rate gyro-aided: N additions, no multiplications), into a caller-provided
//!   `[Vector3<T>]`. Nothing that reads and writes the same data can be much faster.
//! * `floor_6` (gyro-aided): the same, writing six numbers (ω̇ and f) into two slices.
//! * `estimate_batch`: `Estimator::estimate_batch` as it was before issue 11 (one
//!   `Estimate` with an `Option` per sample).
//! * `fixed_per_sample`: a loop of `FixedEstimator::angular_acceleration` per sample into a
//!   `[Vector3<T>]`.
//!
//! The ratio floor / batch is what the issue asks for (≥ 0.9); absolute times on the shared
//! machines vary by up to 2×.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use leverarm::Mode;
use leverarm::array::{Accelerometer, Layout, config1};
use leverarm::solve::{AccelNoise, Design, Estimate, Estimator, FixedEstimator};
use nalgebra::{RealField, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use simba::scalar::SupersetOf;
use std::hint::black_box;
use std::time::Duration;

const SAMPLES: usize = 1_000_000;
const NOISE: AccelNoise = AccelNoise::Default(1e-3);

fn unit(rng: &mut ChaCha8Rng) -> Vector3<f64> {
    loop {
        let v = Vector3::from_fn(|_, _| rng.sample::<f64, _>(StandardNormal));
        if v.norm() > 1e-3 {
            return v.normalize();
        }
    }
}

/// The layout benchmarked: configuration 1 for N = 6 gyro-free (a generic 6-sensor layout
/// is gyro-aided only), else a seeded generic layout.
fn layout(n: usize, mode: Mode) -> Layout {
    if n == 6 && mode == Mode::GyroFree {
        return config1(0.05).expect("valid arm");
    }
    let mut rng = ChaCha8Rng::seed_from_u64(1000 + n as u64);
    let sensors = (0..n)
        .map(|_| {
            let p = unit(&mut rng) * rng.random_range(0.02..0.5);
            Accelerometer::new(p, unit(&mut rng)).expect("finite, unit axis")
        })
        .collect();
    Layout::new(sensors).expect("continuous draws never coincide")
}

fn estimator(n: usize, mode: Mode) -> Estimator<f64> {
    Design::new(&layout(n, mode), &NOISE, mode, &Default::default())
        .expect("identifiable")
        .into_estimator()
}

/// 10⁶ seeded samples of `n` readings, row-major, and one gyro rate per sample.
fn inputs(n: usize) -> (Vec<f64>, Vec<Vector3<f64>>) {
    let mut rng = ChaCha8Rng::seed_from_u64(11 + n as u64);
    let readings = (0..n * SAMPLES)
        .map(|_| rng.random_range(-50.0..50.0))
        .collect();
    let omegas = (0..SAMPLES)
        .map(|_| Vector3::from_fn(|_, _| rng.random_range(-10.0..10.0)))
        .collect();
    (readings, omegas)
}

/// The floor: every sample read once, three numbers written for it.
#[inline(never)]
fn floor<T: RealField + Copy, const N: usize>(
    readings: &[T],
    omegas: Option<&[Vector3<T>]>,
    out: &mut [Vector3<T>],
) {
    let (samples, _) = readings.as_chunks::<N>();
    match omegas {
        None => {
            for (a, o) in samples.iter().zip(out.iter_mut()) {
                let mut s = [T::zero(); 3];
                for (i, &x) in a.iter().enumerate() {
                    s[i % 3] += x;
                }
                *o = Vector3::from(s);
            }
        }
        Some(w) => {
            for ((a, w), o) in samples.iter().zip(w).zip(out.iter_mut()) {
                let mut s = [w.x, w.y, w.z];
                for (i, &x) in a.iter().enumerate() {
                    s[i % 3] += x;
                }
                *o = Vector3::from(s);
            }
        }
    }
}

/// The gyro-aided floor with six numbers out: every sample and rate read once, three numbers
/// into each of two slices.
#[inline(never)]
fn floor_6<T: RealField + Copy, const N: usize>(
    readings: &[T],
    omegas: &[Vector3<T>],
    out: &mut [Vector3<T>],
    out_f: &mut [Vector3<T>],
) {
    let (samples, _) = readings.as_chunks::<N>();
    for (((a, w), o), of) in samples
        .iter()
        .zip(omegas)
        .zip(out.iter_mut())
        .zip(out_f.iter_mut())
    {
        let mut s = [w.x, w.y, w.z];
        for (i, &x) in a.iter().enumerate() {
            s[i % 3] += x;
        }
        *o = Vector3::from(s);
        *of = Vector3::new(s[2], s[0], s[1]);
    }
}

#[inline(never)]
fn fixed_per_sample<T: RealField + Copy, const N: usize>(
    est: &FixedEstimator<T, N>,
    readings: &[T],
    omegas: &[Vector3<T>],
    out: &mut [Vector3<T>],
) {
    let (samples, _) = readings.as_chunks::<N>();
    for ((a, w), o) in samples.iter().zip(omegas).zip(out.iter_mut()) {
        *o = est.angular_acceleration(a, w);
    }
}

fn type_name<T: 'static>() -> &'static str {
    if std::any::TypeId::of::<T>() == std::any::TypeId::of::<f32>() {
        "f32"
    } else {
        "f64"
    }
}

fn bench_one<T: RealField + Copy + SupersetOf<f64> + 'static, const N: usize>(
    c: &mut Criterion,
    mode: Mode,
    readings64: &[f64],
    omegas64: &[Vector3<f64>],
) {
    let readings: Vec<T> = readings64.iter().map(|&x| nalgebra::convert(x)).collect();
    let omegas: Vec<Vector3<T>> = omegas64.iter().map(|w| w.cast()).collect();
    let heap = estimator(N, mode).cast::<T>();
    let fixed: FixedEstimator<T, N> = heap.to_fixed().expect("N sensors");
    let mut out = vec![Vector3::<T>::zeros(); SAMPLES];
    let mut out_f = vec![Vector3::<T>::zeros(); SAMPLES];
    let aided = mode == Mode::GyroAided;

    let name = format!(
        "batch_{}_N{N}_{}",
        type_name::<T>(),
        mode.to_string().replace('-', "_")
    );
    let mut g = c.benchmark_group(name);
    g.throughput(Throughput::Elements(SAMPLES as u64))
        .sample_size(10)
        .measurement_time(Duration::from_secs(3))
        .warm_up_time(Duration::from_secs(1));

    g.bench_function("floor", |b| {
        b.iter(|| {
            floor::<T, N>(
                black_box(&readings),
                aided.then_some(black_box(&omegas[..])),
                &mut out,
            );
            black_box(&mut out);
        })
    });
    if aided {
        g.bench_function("floor_6", |b| {
            b.iter(|| {
                floor_6::<T, N>(
                    black_box(&readings),
                    black_box(&omegas),
                    &mut out,
                    &mut out_f,
                );
                black_box((&mut out, &mut out_f));
            })
        });
    }
    drop(out_f);
    g.bench_function("fixed_per_sample", |b| {
        b.iter(|| {
            fixed_per_sample(&fixed, black_box(&readings), black_box(&omegas), &mut out);
            black_box(&mut out);
        })
    });
    drop(out);
    let zero = Estimate {
        angular_acceleration: Vector3::zeros(),
        force: None,
    };
    let mut structs = vec![zero; SAMPLES];
    g.bench_function("estimate_batch", |b| {
        b.iter(|| {
            heap.estimate_batch(black_box(&readings), black_box(&omegas), &mut structs)
                .expect("shapes fit");
            black_box(&mut structs);
        })
    });
    g.finish();
}

fn benches(c: &mut Criterion) {
    let (a6, w6) = inputs(6);
    for mode in [Mode::GyroFree, Mode::GyroAided] {
        bench_one::<f64, 6>(c, mode, &a6, &w6);
        bench_one::<f32, 6>(c, mode, &a6, &w6);
    }
    drop(a6);
    let (a12, w12) = inputs(12);
    for mode in [Mode::GyroFree, Mode::GyroAided] {
        bench_one::<f64, 12>(c, mode, &a12, &w12);
        bench_one::<f32, 12>(c, mode, &a12, &w12);
    }
}

criterion_group!(batch_benches, benches);
criterion_main!(batch_benches);
