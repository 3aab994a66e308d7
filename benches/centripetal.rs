//! `step` of each centripetal strategy, ns per sample, f32 and f64 (paper §2–3 strategies).
//!
//! Inputs are a seeded buffer of 4096 samples: the eq. 5–6 vibration (10°, 2 Hz) at 200 Hz
//! with gyro bias 0.2 °/s and seeded white noise, the triad at r = (1, 0.2, −0.1) m. Each
//! benchmark runs the whole buffer through one state, so the reported time divided by 4096
//! is the cost per sample; `baseline/read` reads the same buffer and sums it, the floor any
//! per-sample function pays.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use leverarm::centripetal::{
    BuildCentripetal, CentripetalInput, CentripetalStrategy, FrequencyThresholdConfig,
    LowPassConfig, MechanicalConfig, MechanicalLowPassConfig,
};
use leverarm::filter::LowPassSpec;
use leverarm::kinematics::centripetal;
use leverarm::motion::{AngularMotion, AngularVibration};
use leverarm::process::Process;
use leverarm::stream::Stream;
use nalgebra::{RealField, Vector3};
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use std::hint::black_box;

const N: usize = 4096;
const FS: f64 = 200.0;

/// Seeded samples `(f_p, ω_gyro)` in f64.
fn samples() -> Vec<(Vector3<f64>, Vector3<f64>)> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x1e7e_0a2d);
    let noise = Normal::new(0.0, 1e-3).expect("valid normal");
    let v = AngularVibration::from_degrees_hz(10.0, 10.0, 2.0);
    let r = Vector3::new(1.0, 0.2, -0.1);
    let bias = Vector3::repeat(0.2f64.to_radians());
    (0..N)
        .map(|k| {
            let w = v.rate(k as f64 / FS);
            let f = Vector3::new(0.0, 0.0, 9.80665) + centripetal(&w, &r);
            let n = Vector3::from_fn(|_, _| noise.sample(&mut rng));
            (f + n * 10.0, w + bias + n)
        })
        .collect()
}

fn cast<T: RealField + Copy>(s: &[(Vector3<f64>, Vector3<f64>)]) -> Vec<(Vector3<T>, Vector3<T>)> {
    s.iter()
        .map(|(f, w)| {
            (
                f.map(|x| nalgebra::convert::<f64, T>(x)),
                w.map(|x| nalgebra::convert::<f64, T>(x)),
            )
        })
        .collect()
}

fn run<T: RealField + Copy, S: CentripetalStrategy<T>>(
    s: &S,
    state: &mut S::State,
    buf: &[(Vector3<T>, Vector3<T>)],
) -> Vector3<T> {
    let mut acc = Vector3::zeros();
    for (f, w) in buf {
        acc += s.step(
            state,
            CentripetalInput {
                f_p: *black_box(f),
                omega_gyro: *black_box(w),
            },
        );
    }
    acc
}

fn bench_type<T: RealField + Copy>(c: &mut Criterion, name: &str) {
    let buf = cast::<T>(&samples());
    let r: Vector3<T> = Vector3::new(1.0, 0.2, -0.1).map(|x| nalgebra::convert(x));
    let stream = Stream::new(r, FS).expect("valid stream");
    let lpf = LowPassSpec::new(4, 0.5).expect("valid filter");
    let mut g = c.benchmark_group(format!("centripetal_step_{name}"));
    g.throughput(Throughput::Elements(N as u64));

    g.bench_function(BenchmarkId::new("baseline", "read"), |b| {
        b.iter(|| {
            let mut acc = Vector3::<T>::zeros();
            for (f, w) in &buf {
                acc += black_box(f) + black_box(w);
            }
            acc
        })
    });

    let lp = LowPassConfig::new(lpf).build(&stream).expect("valid");
    g.bench_function(BenchmarkId::new("low_pass", "order4"), |b| {
        let mut st = lp.init();
        b.iter(|| run(&lp, &mut st, &buf))
    });
    let lp2 = LowPassConfig::new(LowPassSpec::new(2, 0.5).expect("valid filter"))
        .build(&stream)
        .expect("valid");
    g.bench_function(BenchmarkId::new("low_pass", "order2"), |b| {
        let mut st = lp2.init();
        b.iter(|| run(&lp2, &mut st, &buf))
    });

    let me = MechanicalConfig.build(&stream).expect("valid");
    g.bench_function(BenchmarkId::new("mechanical", "-"), |b| {
        // stateless: its state is `()`
        b.iter(|| run(&me, &mut (), &buf))
    });

    let ml = MechanicalLowPassConfig::new(lpf)
        .build(&stream)
        .expect("valid");
    g.bench_function(BenchmarkId::new("mechanical_low_pass", "order4"), |b| {
        let mut st = ml.init();
        b.iter(|| run(&ml, &mut st, &buf))
    });

    let cfg = FrequencyThresholdConfig::from_degrees(lpf, 0.2);
    let ft = cfg.build(&stream).expect("valid config");
    g.bench_function(BenchmarkId::new("frequency_threshold", "order4"), |b| {
        let mut st = ft.init();
        b.iter(|| run(&ft, &mut st, &buf))
    });
    g.finish();
}

fn benches(c: &mut Criterion) {
    bench_type::<f64>(c, "f64");
    bench_type::<f32>(c, "f32");
}

criterion_group!(centripetal_benches, benches);
criterion_main!(centripetal_benches);
