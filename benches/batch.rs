//! Batch ω̇ over 10⁶ samples against the stream floor, measured in the same run (the
//! target: a batch at ≥ 0.9× the floor, `docs/performance.md`).
//!
//! Groups `batch_{f64|f32}_N{6|12}_{gyro_free|gyro_aided}`, each over one seeded buffer of
//! 10⁶ samples (readings ±50 m/s², rates ±10 rad/s) held in both layouts:
//!
//! Rows (`readings[k N + i]`, rates and outputs `[Vector3<T>]`):
//! * `floor`: the stream floor — read every sample once (its N readings, and its rate
//!   gyro-aided) and write three numbers for it: output `j` of the flat output is the sum of
//!   the N/3 consecutive readings from `j N/3` (plus rate component `j` gyro-aided), one
//!   pass, no multiplications, the loop the compiler vectorises best.
//! * `floor_4streams`: the same sums over four quarters of the buffer at once (four
//!   sequential streams instead of one: more memory parallelism on these machines, for
//!   reference — the batch does not do this).
//! * `floor_6` (gyro-aided): the floor writing six numbers (ω̇ and f) into two slices.
//! * `batch_rows`: `FixedEstimator::angular_acceleration_batch`; `heap_batch_rows`:
//!   `Estimator::angular_acceleration_batch`; `estimate_rows` (gyro-aided):
//!   `FixedEstimator::estimate_batch` (ω̇ and f).
//! * `per_sample_structs`: the per-sample API in a loop, `Estimator::estimate` into one
//!   `Estimate` (with an `Option` force) per sample;
//!   `fixed_per_sample`: a loop of `FixedEstimator::angular_acceleration` into
//!   `[Vector3<T>]`.
//!
//! Columns (structure of arrays: `readings[i S + k]`, rates and outputs as x, y, z slices):
//! * `floor_columns`: output component c of sample k is the sum of the readings of the
//!   sensors `i ≡ c (mod 3)` (plus rate component c gyro-aided), one pass over the samples;
//! * `batch_columns`: `FixedEstimator::angular_acceleration_batch_soa`;
//!   `estimate_columns` (gyro-aided): `FixedEstimator::estimate_batch_soa` (beside
//!   `floor_columns_6`, the column floor writing six slices).
//!
//! `paired/{batch}` runs a batch and its floor alternately, pass by pass, and prints the median
//! floor ÷ batch: the ratio under the same load, which on the shared machines is steadier than
//! two separate measurements. `paired/batch_rows_cached` and `paired/estimate_rows_cached`
//! run the row batch over the first 8000 samples 125 times, the same number of samples from
//! the caches, against the same floor from memory: the most the batch could reach if its
//! memory traffic cost nothing (below 0.9, its arithmetic alone misses the target).
//!
//! Groups `batch_avx2_…` hold the batches to at most AVX2 (`solve::set_batch_simd(
//! BatchSimd::Avx2)`: what a processor without AVX-512 runs), groups `batch_baseline_…` to
//! the baseline instruction set (`BatchSimd::Baseline`: SSE2 on the default x86-64 target,
//! what a processor without AVX2 runs); both run the batches' `paired/…` against the same
//! floors.
//!
//! Report floor / batch per layout (≥ 0.9 is the target); absolute times on the shared
//! machines vary by up to 2×.

use criterion::measurement::WallTime;
use criterion::{BenchmarkGroup, Criterion, Throughput, criterion_group, criterion_main};
use leverarm::array::{Accelerometer, Layout, config1};
use leverarm::design::{AccelNoise, Design};
use leverarm::solve::{BatchSimd, DynEstimator, Mode, set_batch_simd};
use leverarm::solve::{Estimate, FixedEstimator};
use nalgebra::{RealField, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use simba::scalar::SupersetOf;
use std::hint::black_box;
use std::time::{Duration, Instant};

const SAMPLES: usize = 1_000_000;
/// Samples of the `…_cached` batches' window: 0.3–1.4 MB with its rates and outputs, within
/// this machine's 2 MB of L2 per core; a divisor of [`SAMPLES`].
const CACHED: usize = 8000;
const NOISE: AccelNoise = AccelNoise::Uniform(1e-3);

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

fn estimator(n: usize, mode: Mode) -> DynEstimator<f64> {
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

/// The sum of `m` consecutive readings (`m` = 2 or 4 for N = 6, 12), in a form that
/// vectorises.
#[inline(always)]
fn sum_of<T: RealField + Copy>(a: &[T]) -> T {
    match a.len() {
        2 => a[0] + a[1],
        4 => (a[0] + a[1]) + (a[2] + a[3]),
        _ => a.iter().fold(T::zero(), |s, &x| s + x),
    }
}

/// The row floor over one stream: flat output `j` = Σ of the N/3 readings from `j N/3`
/// (+ flat rate `j`).
#[inline(always)]
fn floor_stream<T: RealField + Copy, const M: usize>(
    readings: &[T],
    omegas: Option<&[T]>,
    out: &mut [T],
) {
    let (groups, _) = readings.as_chunks::<M>();
    match omegas {
        None => {
            for (o, a) in out.iter_mut().zip(groups) {
                *o = sum_of(a);
            }
        }
        Some(w) => {
            for ((o, a), w) in out.iter_mut().zip(groups).zip(w) {
                *o = *w + sum_of(a);
            }
        }
    }
}

#[inline(never)]
fn floor<T: RealField + Copy, const M: usize>(readings: &[T], omegas: Option<&[T]>, out: &mut [T]) {
    floor_stream::<T, M>(readings, omegas, out);
}

#[inline(never)]
fn floor_4streams<T: RealField + Copy, const M: usize>(
    readings: &[T],
    omegas: Option<&[T]>,
    out: &mut [T],
) {
    let q = out.len() / 12 * 3;
    let (o0, rest) = out.split_at_mut(q);
    let (o1, rest) = rest.split_at_mut(q);
    let (o2, o3) = rest.split_at_mut(q);
    let r = |p: usize| &readings[p * M * q..(p + 1) * M * q];
    let w = |p: usize| omegas.map(|w| &w[p * q..(p + 1) * q]);
    let (r0, r1, r2, r3) = (r(0), r(1), r(2), r(3));
    let (w0, w1, w2, w3) = (w(0), w(1), w(2), w(3));
    let one = |r: &[T], w: Option<&[T]>, j: usize| {
        let s = sum_of(&r[j * M..(j + 1) * M]);
        w.map_or(s, |w| w[j] + s)
    };
    for j in 0..q {
        o0[j] = one(r0, w0, j);
        o1[j] = one(r1, w1, j);
        o2[j] = one(r2, w2, j);
        o3[j] = one(r3, w3, j);
    }
}

#[inline(never)]
fn floor_6<T: RealField + Copy, const M: usize>(
    readings: &[T],
    omegas: &[T],
    out: &mut [T],
    out_f: &mut [T],
) {
    let (groups, _) = readings.as_chunks::<M>();
    for (((o, f), a), w) in out.iter_mut().zip(out_f.iter_mut()).zip(groups).zip(omegas) {
        let s = sum_of(a);
        *o = *w + s;
        *f = s;
    }
}

/// The column floor: component c of sample k = Σ of the columns i ≡ c (mod 3) at k
/// (+ rate component c), one pass over the samples.
#[inline(never)]
fn floor_columns<T: RealField + Copy, const N: usize>(
    readings: &[T],
    omegas: Option<[&[T]; 3]>,
    out: [&mut [T]; 3],
) {
    let s = readings.len() / N;
    let cols: [&[T]; N] = std::array::from_fn(|i| &readings[i * s..(i + 1) * s]);
    let [x, y, z] = out;
    let (x, y, z) = (&mut x[..s], &mut y[..s], &mut z[..s]);
    match omegas {
        None => {
            for k in 0..s {
                let mut a = [T::zero(); 3];
                for (i, col) in cols.iter().enumerate() {
                    a[i % 3] += col[k];
                }
                (x[k], y[k], z[k]) = (a[0], a[1], a[2]);
            }
        }
        Some([wx, wy, wz]) => {
            let (wx, wy, wz) = (&wx[..s], &wy[..s], &wz[..s]);
            for k in 0..s {
                let mut a = [wx[k], wy[k], wz[k]];
                for (i, col) in cols.iter().enumerate() {
                    a[i % 3] += col[k];
                }
                (x[k], y[k], z[k]) = (a[0], a[1], a[2]);
            }
        }
    }
}

/// The column floor writing six slices (ω̇ with the rates, f without).
#[inline(never)]
fn floor_columns_6<T: RealField + Copy, const N: usize>(
    readings: &[T],
    omegas: [&[T]; 3],
    out: [&mut [T]; 3],
    out_f: [&mut [T]; 3],
) {
    let s = readings.len() / N;
    let cols: [&[T]; N] = std::array::from_fn(|i| &readings[i * s..(i + 1) * s]);
    let [wx, wy, wz] = omegas;
    let (wx, wy, wz) = (&wx[..s], &wy[..s], &wz[..s]);
    let [x, y, z] = out;
    let (x, y, z) = (&mut x[..s], &mut y[..s], &mut z[..s]);
    let [fx, fy, fz] = out_f;
    let (fx, fy, fz) = (&mut fx[..s], &mut fy[..s], &mut fz[..s]);
    for k in 0..s {
        let mut a = [T::zero(); 3];
        for (i, col) in cols.iter().enumerate() {
            a[i % 3] += col[k];
        }
        (fx[k], fy[k], fz[k]) = (a[0], a[1], a[2]);
        (x[k], y[k], z[k]) = (a[0] + wx[k], a[1] + wy[k], a[2] + wz[k]);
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

/// The per-sample API in a loop: one `Estimate` per sample.
#[inline(never)]
fn per_sample_structs<T: RealField + Copy>(
    est: &DynEstimator<T>,
    readings: &[T],
    omegas: &[Vector3<T>],
    out: &mut [Estimate<T>],
) {
    let n = est.sensors();
    for ((a, w), o) in readings.chunks_exact(n).zip(omegas).zip(out.iter_mut()) {
        *o = est.estimate(a, w);
    }
}

fn type_name<T: 'static>() -> &'static str {
    if std::any::TypeId::of::<T>() == std::any::TypeId::of::<f32>() {
        "f32"
    } else {
        "f64"
    }
}

/// `paired/{what}`: the floor and the batch alternately, pass by pass, each timed on its own;
/// prints the median of floor ÷ batch over criterion's batches of passes (warm-up included):
/// the ratio under the same load.
fn paired(
    g: &mut BenchmarkGroup<'_, WallTime>,
    group: &str,
    what: &str,
    mut floor: impl FnMut(),
    mut batch: impl FnMut(),
) {
    let mut ratios = Vec::new();
    g.bench_function(format!("paired/{what}"), |b| {
        b.iter_custom(|iters| {
            let (mut tf, mut tb) = (Duration::ZERO, Duration::ZERO);
            for _ in 0..iters {
                let t0 = Instant::now();
                floor();
                let t1 = Instant::now();
                batch();
                tf += t1 - t0;
                tb += t1.elapsed();
            }
            ratios.push(tf.as_secs_f64() / tb.as_secs_f64());
            tf + tb
        })
    });
    ratios.sort_by(f64::total_cmp);
    if let (Some(lo), Some(hi)) = (ratios.first(), ratios.last()) {
        println!(
            "{group}/paired/{what}: floor ÷ batch, median {:.3} (min {lo:.3}, max {hi:.3}, {} \
             batches of passes)",
            ratios[ratios.len() / 2],
            ratios.len()
        );
    }
}

/// What a group measures: every benchmark on the detected instruction set, or the batches
/// (each paired with its floor) on at most AVX2, what a processor without AVX-512 runs, or on
/// the baseline a processor without AVX2 runs.
#[derive(Clone, Copy, PartialEq)]
enum Set {
    Detected,
    Avx2,
    Baseline,
}

fn bench_rows<T: RealField + Copy + 'static, const N: usize, const M: usize>(
    g: &mut BenchmarkGroup<'_, WallTime>,
    group: &str,
    set: Set,
    heap: &DynEstimator<T>,
    readings: &[T],
    omegas: &[Vector3<T>],
) {
    let fixed: FixedEstimator<T, N> = heap.to_fixed().expect("N sensors");
    let aided = heap.mode() == Mode::GyroAided;
    // the floors read and write the same bytes as flat scalars: [Vector3<T>] cannot be viewed
    // as [T] without `unsafe`
    let flat_rates: Vec<T> = omegas.iter().flat_map(|w| [w.x, w.y, w.z]).collect();
    let rates = aided.then_some(&flat_rates[..]);
    let mut flat = vec![T::zero(); 3 * SAMPLES];
    let mut flat_f = vec![T::zero(); 3 * SAMPLES];
    let mut out = vec![Vector3::<T>::zeros(); SAMPLES];
    let mut out_f = vec![Vector3::<T>::zeros(); SAMPLES];
    let floor_3 = |flat: &mut [T]| {
        floor::<T, M>(black_box(readings), rates.map(black_box), flat);
        black_box(flat);
    };
    let floor_6 = |flat: &mut [T], flat_f: &mut [T]| {
        floor_6::<T, M>(black_box(readings), black_box(&flat_rates), flat, flat_f);
        black_box((flat, flat_f));
    };
    // the batches over `a` and `w`: the whole buffer, or the first CACHED samples
    let batch_rows_of = |a: &[T], w: &[Vector3<T>], out: &mut [Vector3<T>]| {
        fixed
            .angular_acceleration_batch(black_box(a), black_box(w), out)
            .expect("shapes fit");
        black_box(out);
    };
    let estimate_rows_of = |a: &[T], w: &[Vector3<T>], out: &mut [Vector3<T>], f: &mut [_]| {
        fixed
            .estimate_batch(black_box(a), black_box(w), out, f)
            .expect("shapes fit");
        black_box((out, f));
    };
    let batch_rows = |out: &mut [Vector3<T>]| batch_rows_of(readings, omegas, out);
    let heap_batch_rows = |out: &mut [Vector3<T>]| {
        heap.angular_acceleration_batch(black_box(readings), black_box(omegas), out)
            .expect("shapes fit");
        black_box(out);
    };
    let estimate_rows = |out: &mut [Vector3<T>], out_f: &mut [Vector3<T>]| {
        estimate_rows_of(readings, omegas, out, out_f)
    };
    // SAMPLES / CACHED passes over the first CACHED samples: the loop with its data in cache
    let (window, window_rates) = (&readings[..N * CACHED], &omegas[..CACHED]);
    let batch_rows_cached = |out: &mut [Vector3<T>]| {
        for _ in 0..SAMPLES / CACHED {
            batch_rows_of(window, window_rates, &mut out[..CACHED]);
        }
    };
    let estimate_rows_cached = |out: &mut [Vector3<T>], out_f: &mut [Vector3<T>]| {
        for _ in 0..SAMPLES / CACHED {
            estimate_rows_of(
                window,
                window_rates,
                &mut out[..CACHED],
                &mut out_f[..CACHED],
            );
        }
    };
    if set == Set::Detected {
        g.bench_function("floor", |b| b.iter(|| floor_3(&mut flat)));
        g.bench_function("floor_4streams", |b| {
            b.iter(|| {
                floor_4streams::<T, M>(black_box(readings), rates.map(black_box), &mut flat);
                black_box(&mut flat);
            })
        });
        if aided {
            g.bench_function("floor_6", |b| b.iter(|| floor_6(&mut flat, &mut flat_f)));
        }
        g.bench_function("batch_rows", |b| b.iter(|| batch_rows(&mut out)));
        g.bench_function("heap_batch_rows", |b| b.iter(|| heap_batch_rows(&mut out)));
        if aided {
            g.bench_function("estimate_rows", |b| {
                b.iter(|| estimate_rows(&mut out, &mut out_f))
            });
        }
    }
    paired(
        g,
        group,
        "batch_rows",
        || floor_3(&mut flat),
        || batch_rows(&mut out),
    );
    paired(
        g,
        group,
        "heap_batch_rows",
        || floor_3(&mut flat),
        || heap_batch_rows(&mut out),
    );
    if aided {
        paired(
            g,
            group,
            "estimate_rows",
            || floor_6(&mut flat, &mut flat_f),
            || estimate_rows(&mut out, &mut out_f),
        );
    }
    if set == Set::Detected {
        paired(
            g,
            group,
            "batch_rows_cached",
            || floor_3(&mut flat),
            || batch_rows_cached(&mut out),
        );
        if aided {
            paired(
                g,
                group,
                "estimate_rows_cached",
                || floor_6(&mut flat, &mut flat_f),
                || estimate_rows_cached(&mut out, &mut out_f),
            );
        }
    }
    drop((flat, flat_f, out_f));
    if set != Set::Detected {
        return;
    }
    g.bench_function("fixed_per_sample", |b| {
        b.iter(|| {
            fixed_per_sample(&fixed, black_box(readings), black_box(omegas), &mut out);
            black_box(&mut out);
        })
    });
    drop(out);
    let zero = Estimate {
        angular_acceleration: Vector3::zeros(),
        force: None,
    };
    let mut structs = vec![zero; SAMPLES];
    g.bench_function("per_sample_structs", |b| {
        b.iter(|| {
            per_sample_structs(heap, black_box(readings), black_box(omegas), &mut structs);
            black_box(&mut structs);
        })
    });
}

/// Three slices of `SAMPLES`.
fn three<T: RealField + Copy>() -> [Vec<T>; 3] {
    std::array::from_fn(|_| vec![T::zero(); SAMPLES])
}

fn bench_columns<T: RealField + Copy + 'static, const N: usize>(
    g: &mut BenchmarkGroup<'_, WallTime>,
    group: &str,
    set: Set,
    heap: &DynEstimator<T>,
    readings: &[T],
    omegas: &[Vector3<T>],
) {
    let fixed: FixedEstimator<T, N> = heap.to_fixed().expect("N sensors");
    let aided = heap.mode() == Mode::GyroAided;
    let soa: Vec<T> = (0..N)
        .flat_map(|i| readings.chunks_exact(N).map(move |a| a[i]))
        .collect();
    let w: [Vec<T>; 3] = std::array::from_fn(|c| omegas.iter().map(|w| w[c]).collect());
    let w = [&w[0][..], &w[1][..], &w[2][..]];
    // the floors' outputs, and the batches'
    let (mut fo, mut ff, mut o, mut f) = (three::<T>(), three::<T>(), three::<T>(), three::<T>());
    let floor_3 = |o: &mut [Vec<T>; 3]| {
        let [x, y, z] = o;
        floor_columns::<T, N>(black_box(&soa), aided.then_some(w), [x, y, z]);
        black_box(o);
    };
    let batch_columns = |o: &mut [Vec<T>; 3]| {
        let [x, y, z] = o;
        fixed
            .angular_acceleration_batch_soa(black_box(&soa), black_box(w), [x, y, z])
            .expect("shapes fit");
        black_box(o);
    };
    let floor_6 = |o: &mut [Vec<T>; 3], f: &mut [Vec<T>; 3]| {
        let [x, y, z] = o;
        let [fx, fy, fz] = f;
        floor_columns_6::<T, N>(black_box(&soa), w, [x, y, z], [fx, fy, fz]);
        black_box((o, f));
    };
    let estimate_columns = |o: &mut [Vec<T>; 3], f: &mut [Vec<T>; 3]| {
        let [x, y, z] = o;
        let [fx, fy, fz] = f;
        fixed
            .estimate_batch_soa(black_box(&soa), black_box(w), [x, y, z], [fx, fy, fz])
            .expect("shapes fit");
        black_box((o, f));
    };
    if set == Set::Detected {
        g.bench_function("floor_columns", |b| b.iter(|| floor_3(&mut fo)));
        g.bench_function("batch_columns", |b| b.iter(|| batch_columns(&mut o)));
        if aided {
            g.bench_function("floor_columns_6", |b| b.iter(|| floor_6(&mut fo, &mut ff)));
            g.bench_function("estimate_columns", |b| {
                b.iter(|| estimate_columns(&mut o, &mut f))
            });
        }
    }
    paired(
        g,
        group,
        "batch_columns",
        || floor_3(&mut fo),
        || batch_columns(&mut o),
    );
    if aided {
        paired(
            g,
            group,
            "estimate_columns",
            || floor_6(&mut fo, &mut ff),
            || estimate_columns(&mut o, &mut f),
        );
    }
}

fn bench_one<T: RealField + Copy + SupersetOf<f64> + 'static, const N: usize, const M: usize>(
    c: &mut Criterion,
    set: Set,
    mode: Mode,
    readings64: &[f64],
    omegas64: &[Vector3<f64>],
) {
    let readings: Vec<T> = readings64.iter().map(|&x| nalgebra::convert(x)).collect();
    let omegas: Vec<Vector3<T>> = omegas64.iter().map(|w| w.cast()).collect();
    let heap = estimator(N, mode).cast::<T>();
    let name = format!(
        "batch_{}{}_N{N}_{}",
        match set {
            Set::Detected => "",
            Set::Avx2 => "avx2_",
            Set::Baseline => "baseline_",
        },
        type_name::<T>(),
        mode.to_string().replace('-', "_")
    );
    set_batch_simd(match set {
        Set::Detected => BatchSimd::Detected,
        Set::Avx2 => BatchSimd::Avx2,
        Set::Baseline => BatchSimd::Baseline,
    });
    let mut g = c.benchmark_group(&name);
    g.throughput(Throughput::Elements(SAMPLES as u64))
        .sample_size(10)
        .measurement_time(Duration::from_secs(3))
        .warm_up_time(Duration::from_secs(1));
    bench_rows::<T, N, M>(&mut g, &name, set, &heap, &readings, &omegas);
    bench_columns::<T, N>(&mut g, &name, set, &heap, &readings, &omegas);
    g.finish();
    set_batch_simd(BatchSimd::Detected);
}

fn benches(c: &mut Criterion) {
    let (a6, w6) = inputs(6);
    for set in [Set::Detected, Set::Avx2, Set::Baseline] {
        for mode in [Mode::GyroFree, Mode::GyroAided] {
            bench_one::<f64, 6, 2>(c, set, mode, &a6, &w6);
            bench_one::<f32, 6, 2>(c, set, mode, &a6, &w6);
        }
    }
    drop((a6, w6));
    let (a12, w12) = inputs(12);
    for set in [Set::Detected, Set::Avx2, Set::Baseline] {
        for mode in [Mode::GyroFree, Mode::GyroAided] {
            bench_one::<f64, 12, 4>(c, set, mode, &a12, &w12);
            bench_one::<f32, 12, 4>(c, set, mode, &a12, &w12);
        }
    }
}

criterion_group!(batch_benches, benches);
criterion_main!(batch_benches);
