//! `LeverArmCompensator::step`, ns per sample, for each centripetal strategy with the
//! accelerometer-array source (paper configuration 1, N = 6, gyro-free) and with the
//! differentiated gyro (eq. 9), in f64 and f32.
//!
//! The strategies filter with a 4th-order Butterworth low-pass at 0.5 Hz (as
//! `benches/centripetal.rs`); `frequency_threshold_order2` repeats the threshold strategy with
//! the CLI's default order 2, beside `mechanical_low_pass_order2`, the strategy it runs above
//! the threshold with the same filter. Inputs are a seeded buffer of 4096 samples: the eq. 5–6 vibration (10°, 2 Hz) at 200 Hz,
//! perfect readings of configuration 1 (l = 5 cm) and of a triad at r = (1, 0.2, −0.1) m from
//! the forward model, plus seeded white noise on the gyro (1e-3 rad/s), the triad (1e-2 m/s²)
//! and the array (1e-3 m/s²), and a 0.2 °/s gyro bias. Each benchmark runs the whole buffer
//! through one state, so the reported time divided by 4096 is the cost per sample (criterion
//! prints it as throughput). Two baselines in the same run: `baseline/read` reads the same
//! buffer and sums it (the floor any per-sample function pays), `baseline/level` levels every
//! triad reading (eq. 3: two `atan2` and a square root), the cost that
//! `CompensatorOutput::level` adds on demand; `…/array_config1+level` is a step followed by
//! levelling its output. `paired/…` alternates `frequency_threshold_order2` and
//! `mechanical_low_pass_order2` (array source) pass by pass, as in the conical group below.
//!
//! Group `compensate_conical_{f64|f32}`: the threshold switch in the motion it is for, beside
//! the strategy it runs there. A 2 Hz conical vibration, ω = (0.3 sin 4πt, 0.3 cos 4πt, 0.01)
//! rad/s at 200 Hz (ω̇ its derivative, no gyro error), the triad at r = (1, 0.2, −0.1) m and
//! configuration 1 (l = 5 cm, gyro-free) from the forward model, order-2 low-pass at 0.5 Hz,
//! gyro error bound 0.2 °/s: `mechanical_low_pass_order2/array_config1` and
//! `frequency_threshold_order2/array_config1` (which decides mechanical + low-pass here). A
//! cache-resident buffer of 4096 samples runs through one state per iteration, the samples
//! read straight from it (no `black_box` per sample: the loop a caller writes), so
//! `iterations × 4096` samples pass through one state. `paired/…` runs the two alternately,
//! pass by pass, each timed on its own, and prints the median ratio of the threshold's time
//! to mechanical + low-pass's over criterion's batches: the ratio under the same load.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use leverarm::array::config1;
use leverarm::centripetal::{
    BuildCentripetal, CentripetalStrategy, FrequencyThresholdConfig, LowPassConfig,
    MechanicalConfig, MechanicalLowPassConfig,
};
use leverarm::compensate::{CompensatorSample, LeverArmCompensator};
use leverarm::design::AccelNoise;
use leverarm::filter::LowPassSpec;
use leverarm::kinematics::{BodyAxes, level, transfer_to_point};
use leverarm::model::readings_into;
use leverarm::motion::{AngularMotion, AngularVibration};
use leverarm::process::Process;
use leverarm::solve::DynEstimator;
use leverarm::stream::Stream;
use leverarm::tangential::{ArraySolved, DifferentiatedConfig, TangentialSource};
use nalgebra::{RealField, Vector3};
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use simba::scalar::SupersetOf;
use std::hint::black_box;
use std::time::{Duration, Instant};

/// Samples per buffer.
const SAMPLES: usize = 4096;
/// Sample rate, Hz.
const FS: f64 = 200.0;
/// Sensors of configuration 1.
const N: usize = 6;

/// The seeded buffer in f64: gyro, triad, array (row-major, N per sample).
struct Buffer<T> {
    gyro: Vec<Vector3<T>>,
    force: Vec<Vector3<T>>,
    array: Vec<T>,
}

fn lever_arm() -> Vector3<f64> {
    Vector3::new(1.0, 0.2, -0.1)
}

fn buffer() -> Buffer<f64> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0xc0_4e5a7e);
    let unit = Normal::new(0.0, 1.0).expect("valid normal");
    let layout = config1(0.05).expect("valid arm");
    let v = AngularVibration::from_degrees_hz(10.0, 10.0, 2.0);
    let bias = Vector3::repeat(0.2f64.to_radians());
    let g = Vector3::new(0.0, 0.0, 9.80665);
    let mut b = Buffer {
        gyro: Vec::with_capacity(SAMPLES),
        force: Vec::with_capacity(SAMPLES),
        array: Vec::with_capacity(SAMPLES * N),
    };
    let mut row = vec![0.0; N];
    for k in 0..SAMPLES {
        let t = k as f64 / FS;
        let (w, wd) = (v.rate(t), v.angular_acceleration(t));
        let mut n3 = || Vector3::from_fn(|_, _| unit.sample(&mut rng));
        b.gyro.push(w + bias + n3() * 1e-3);
        b.force
            .push(transfer_to_point(&g, &w, &wd, &lever_arm()) + n3() * 1e-2);
        readings_into(&layout, &g, &w, &wd, &mut row);
        b.array
            .extend(row.iter().map(|a| a + 1e-3 * unit.sample(&mut rng)));
    }
    b
}

fn cast<T: RealField + Copy + SupersetOf<f64>>(b: &Buffer<f64>) -> Buffer<T> {
    Buffer {
        gyro: b.gyro.iter().map(|v| v.cast()).collect(),
        force: b.force.iter().map(|v| v.cast()).collect(),
        array: b.array.iter().map(|&a| nalgebra::convert(a)).collect(),
    }
}

/// The conical vibration of the `compensate_conical_…` group (module docs), noise-free.
fn conical_buffer() -> Buffer<f64> {
    let layout = config1(0.05).expect("valid arm");
    let g = Vector3::new(0.0, 0.0, 9.80665);
    let w4 = 4.0 * core::f64::consts::PI;
    let mut b = Buffer {
        gyro: Vec::with_capacity(SAMPLES),
        force: Vec::with_capacity(SAMPLES),
        array: Vec::with_capacity(SAMPLES * N),
    };
    let mut row = vec![0.0; N];
    for k in 0..SAMPLES {
        let t = k as f64 / FS;
        let (s, c) = (w4 * t).sin_cos();
        let w = Vector3::new(0.3 * s, 0.3 * c, 0.01);
        let wd = Vector3::new(0.3 * w4 * c, -0.3 * w4 * s, 0.0);
        b.gyro.push(w);
        b.force.push(transfer_to_point(&g, &w, &wd, &lever_arm()));
        readings_into(&layout, &g, &w, &wd, &mut row);
        b.array.extend_from_slice(&row);
    }
    b
}

/// Run the whole buffer through `c` with the samples read straight from it (no `black_box`
/// per sample), summing the outputs.
fn run_plain<T, C, S>(
    c: &LeverArmCompensator<T, C, S>,
    state: &mut leverarm::compensate::StateOf<T, C, S>,
    b: &Buffer<T>,
) -> Vector3<T>
where
    T: RealField + Copy,
    C: CentripetalStrategy<T>,
    S: TangentialSource<T>,
{
    let n = c.array_len();
    let mut acc = Vector3::zeros();
    for (k, (w, f)) in b.gyro.iter().zip(&b.force).enumerate() {
        let a = &b.array[k * n..(k + 1) * n];
        acc += c.step(state, CompensatorSample::new(*w, *f, a)).force;
    }
    acc
}

/// Run the whole buffer through `c`, summing the outputs so nothing is optimised away.
fn run<T, C, S>(
    c: &LeverArmCompensator<T, C, S>,
    state: &mut leverarm::compensate::StateOf<T, C, S>,
    b: &Buffer<T>,
) -> Vector3<T>
where
    T: RealField + Copy,
    C: CentripetalStrategy<T>,
    S: TangentialSource<T>,
{
    let n = c.array_len();
    let mut acc = Vector3::zeros();
    for (k, (w, f)) in b.gyro.iter().zip(&b.force).enumerate() {
        let a = &b.array[k * n..(k + 1) * n];
        let out = c.step(state, black_box(CompensatorSample::new(*w, *f, a)));
        acc += out.force;
    }
    acc
}

/// [`run`] plus the levelling of every output (eq. 3), the whole cost of a levelled sample.
fn run_level<T, C, S>(
    c: &LeverArmCompensator<T, C, S>,
    state: &mut leverarm::compensate::StateOf<T, C, S>,
    b: &Buffer<T>,
) -> Vector3<T>
where
    T: RealField + Copy,
    C: CentripetalStrategy<T>,
    S: TangentialSource<T>,
{
    let n = c.array_len();
    let mut acc = Vector3::zeros();
    for (k, (w, f)) in b.gyro.iter().zip(&b.force).enumerate() {
        let a = &b.array[k * n..(k + 1) * n];
        let out = c.step(state, black_box(CompensatorSample::new(*w, *f, a)));
        let l = out.level(BodyAxes::RightForwardUp);
        acc += out.force;
        acc.x += l.roll;
        acc.y += l.pitch;
    }
    acc
}

/// Benchmark one strategy with both sources.
fn pair<T, C>(
    g: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    name: &str,
    strategy: C,
    array: &ArraySolved<DynEstimator<T>>,
    bufs: (&Buffer<T>, &Buffer<T>),
) where
    T: RealField + Copy + SupersetOf<f64>,
    C: BuildCentripetal<T> + Clone,
{
    let stream = Stream::new(lever_arm().cast::<T>(), FS).expect("valid stream");
    let c = LeverArmCompensator::new(stream, strategy.clone(), array.clone())
        .expect("consistent configuration");
    g.bench_function(BenchmarkId::new(name, "array_config1"), |bch| {
        let mut st = c.init();
        bch.iter(|| run(&c, &mut st, bufs.0))
    });
    g.bench_function(BenchmarkId::new(name, "array_config1+level"), |bch| {
        let mut st = c.init();
        bch.iter(|| run_level(&c, &mut st, bufs.0))
    });
    let c = LeverArmCompensator::new(stream, strategy, DifferentiatedConfig)
        .expect("consistent configuration");
    g.bench_function(BenchmarkId::new(name, "differentiate"), |bch| {
        let mut st = c.init();
        bch.iter(|| run(&c, &mut st, bufs.1))
    });
}

fn bench_type<T: RealField + Copy + SupersetOf<f64>>(c: &mut Criterion, name: &str) {
    let with_array = cast::<T>(&buffer());
    let without_array = Buffer {
        gyro: with_array.gyro.clone(),
        force: with_array.force.clone(),
        array: Vec::new(),
    };
    let lpf = LowPassSpec::new(4, 0.5).expect("valid filter");
    let layout = config1(0.05).expect("valid arm");
    let est = DynEstimator::<f64>::gyro_free(&layout, &AccelNoise::default()).expect("gyro-free");
    let array = ArraySolved::new(est.cast::<T>());

    let mut g = c.benchmark_group(format!("compensate_step_{name}"));
    g.throughput(Throughput::Elements(SAMPLES as u64));
    g.bench_function(BenchmarkId::new("baseline", "read"), |b| {
        b.iter(|| {
            let mut acc = Vector3::<T>::zeros();
            for (k, (w, f)) in with_array.gyro.iter().zip(&with_array.force).enumerate() {
                acc += black_box(w) + black_box(f);
                for a in &with_array.array[k * N..(k + 1) * N] {
                    acc.x += *black_box(a);
                }
            }
            acc
        })
    });
    g.bench_function(BenchmarkId::new("baseline", "level"), |b| {
        b.iter(|| {
            let mut acc = Vector3::<T>::zeros();
            for f in &with_array.force {
                let l = level(black_box(f), BodyAxes::RightForwardUp);
                acc.x += l.roll;
                acc.y += l.pitch;
            }
            acc
        })
    });

    let bufs = (&with_array, &without_array);
    pair(&mut g, "low_pass", LowPassConfig::new(lpf), &array, bufs);
    pair(&mut g, "mechanical", MechanicalConfig, &array, bufs);
    pair(
        &mut g,
        "mechanical_low_pass",
        MechanicalLowPassConfig::new(lpf),
        &array,
        bufs,
    );
    let cfg = FrequencyThresholdConfig::from_degrees(lpf, 0.2);
    pair(&mut g, "frequency_threshold", cfg, &array, bufs);
    // the CLI's default filter order (2): half the filtering of the order-4 runs above, and
    // the strategy that the threshold runs above Ω* with the same filter (the switch's own
    // cost is the difference)
    let lpf2 = LowPassSpec::new(2, 0.5).expect("valid filter");
    let mut cfg2 = cfg;
    cfg2.low_pass = lpf2;
    pair(&mut g, "frequency_threshold_order2", cfg2, &array, bufs);
    pair(
        &mut g,
        "mechanical_low_pass_order2",
        MechanicalLowPassConfig::new(lpf2),
        &array,
        bufs,
    );
    let stream = Stream::new(lever_arm().cast::<T>(), FS).expect("valid stream");
    let thr =
        LeverArmCompensator::new(stream, cfg2, array.clone()).expect("consistent configuration");
    let mech = LeverArmCompensator::new(stream, MechanicalLowPassConfig::new(lpf2), array)
        .expect("consistent configuration");
    let (mut st_t, mut st_m) = (thr.init(), mech.init());
    paired(
        &mut g,
        &format!("compensate_step_{name}"),
        || run(&thr, &mut st_t, &with_array),
        || run(&mech, &mut st_m, &with_array),
    );
    g.finish();
}

/// The `compensate_conical_…` group (module docs).
fn bench_conical<T: RealField + Copy + SupersetOf<f64>>(c: &mut Criterion, name: &str) {
    let buf = cast::<T>(&conical_buffer());
    let layout = config1(0.05).expect("valid arm");
    let est = DynEstimator::<f64>::gyro_free(&layout, &AccelNoise::default()).expect("gyro-free");
    let array = ArraySolved::new(est.cast::<T>());
    let stream = Stream::new(lever_arm().cast::<T>(), FS).expect("valid stream");
    let lpf2 = LowPassSpec::new(2, 0.5).expect("valid filter");
    let mut g = c.benchmark_group(format!("compensate_conical_{name}"));
    g.throughput(Throughput::Elements(SAMPLES as u64));
    let mech = LeverArmCompensator::new(stream, MechanicalLowPassConfig::new(lpf2), array.clone())
        .expect("consistent configuration");
    g.bench_function(
        BenchmarkId::new("mechanical_low_pass_order2", "array_config1"),
        |bch| {
            let mut st = mech.init();
            bch.iter(|| run_plain(&mech, &mut st, &buf))
        },
    );
    let cfg = FrequencyThresholdConfig::from_degrees(lpf2, 0.2);
    let thr = LeverArmCompensator::new(stream, cfg, array).expect("consistent configuration");
    g.bench_function(
        BenchmarkId::new("frequency_threshold_order2", "array_config1"),
        |bch| {
            let mut st = thr.init();
            bch.iter(|| run_plain(&thr, &mut st, &buf))
        },
    );
    let (mut st_m, mut st_t) = (mech.init(), thr.init());
    paired(
        &mut g,
        &format!("compensate_conical_{name}"),
        || run_plain(&thr, &mut st_t, &buf),
        || run_plain(&mech, &mut st_m, &buf),
    );
    g.finish();
}

/// `paired/threshold_then_mechanical_low_pass`: the threshold's pass (`threshold`) and
/// mechanical + low-pass's (`mechanical_low_pass`) run alternately, each timed on its own,
/// so that the load of a shared machine hits both alike; prints the median ratio of the
/// threshold's time to mechanical + low-pass's over criterion's batches.
fn paired<T: RealField + Copy>(
    g: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    group: &str,
    mut threshold: impl FnMut() -> Vector3<T>,
    mut mechanical_low_pass: impl FnMut() -> Vector3<T>,
) {
    let mut ratios = Vec::new();
    g.bench_function(
        BenchmarkId::new("paired", "threshold_then_mechanical_low_pass"),
        |bch| {
            bch.iter_custom(|iters| {
                let (mut tm, mut tt) = (Duration::ZERO, Duration::ZERO);
                for _ in 0..iters {
                    let t0 = Instant::now();
                    black_box(threshold());
                    let t1 = Instant::now();
                    black_box(mechanical_low_pass());
                    tt += t1 - t0;
                    tm += t1.elapsed();
                }
                ratios.push(tt.as_secs_f64() / tm.as_secs_f64());
                tt + tm
            })
        },
    );
    ratios.sort_by(f64::total_cmp);
    if let (Some(lo), Some(hi)) = (ratios.first(), ratios.last()) {
        println!(
            "{group}/paired: threshold ÷ mechanical + low-pass, median {:.3} \
             (min {lo:.3}, max {hi:.3}, {} batches of passes)",
            ratios[ratios.len() / 2],
            ratios.len()
        );
    }
}

fn benches(c: &mut Criterion) {
    bench_conical::<f64>(c, "f64");
    bench_conical::<f32>(c, "f32");
    bench_type::<f64>(c, "f64");
    bench_type::<f32>(c, "f32");
}

criterion_group!(compensate_benches, benches);
criterion_main!(compensate_benches);
