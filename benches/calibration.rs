//! The cost of a self-calibration (`docs/calibration.md`).
//!
//! * `calibrate/mimu4444_like/10min`: one simulated 10-minute log of a board like the
//!   MIMU4444 (eight chips, 24 accelerometer axes and 8 gyro triads at ±9.45 mm, ±1 mm),
//!   62.5 Hz: twenty poses at rest of 24 s with 1 s turns, then 100 s of brisk motion,
//!   37 431 samples in all. The target: under 3 s on 2 cores.
//! * `reduced_normal_baseline/m_mt`: the same-run floor of one Gauss–Newton step's
//!   dominant work, a faer product of a 264 × (9 · moving samples) matrix with its
//!   transpose (the rank-9 update per moving sample that the Schur complement
//!   accumulates), to read the calibration's cost in units of steps.
//!
//! Inputs are seeded: the array's errors and the noise come from fixed trials.

use criterion::{Criterion, criterion_group, criterion_main};
use leverarm::array::{Accelerometer, GyroTriad, Layout};
use leverarm::calibration::{CalibrationLog, CalibrationOptions, calibrate};
use leverarm::sim::Trial;
use leverarm::sim::calibration::{ArrayErrors, ArrayTruth, CalibrationSession};
use nalgebra::{Matrix3, Rotation3, Vector3};
use std::hint::black_box;
use std::time::Duration;

/// Eight chips at the corners of an 18.9 mm square, alternately on top (axes along the
/// board's) and bottom (turned 180° about (1, −1, 0)/√2), as the MIMU4444's.
fn board() -> Layout {
    let h = 0.00945;
    let bottom = Matrix3::new(0.0, -1.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, -1.0);
    let mut accelerometers = Vec::new();
    let mut gyros = Vec::new();
    for chip in 0..8 {
        let x = if chip < 4 { -h } else { h };
        let y = if chip % 4 < 2 { h } else { -h };
        let top = chip % 2 == 0;
        let z = if top { 0.001 } else { -0.001 };
        let axes = if top { Matrix3::identity() } else { bottom };
        for m in 0..3 {
            let a = Accelerometer::new(Vector3::new(x, y, z), axes.row(m).transpose())
                .expect("unit axis");
            accelerometers.push(a.with_range(16.0 * 9.806_65).expect("positive"));
        }
        let g = GyroTriad::new(axes).expect("a rotation");
        gyros.push(g.with_range(2000f64.to_radians()).expect("positive"));
    }
    Layout::new(accelerometers)
        .expect("distinct sensors")
        .with_gyros(gyros)
}

/// Twenty orientations spread over the sphere of gravity directions.
fn poses() -> Vec<Rotation3<f64>> {
    (0..20)
        .map(|p| {
            let a = p as f64 * 2.399_963; // the golden angle
            Rotation3::from_euler_angles(a.sin() * 2.5, a.cos() * 1.4, 0.3 * p as f64)
        })
        .collect()
}

fn session() -> CalibrationSession {
    let mut s = CalibrationSession::default();
    s.rate = 62.5;
    s.poses = poses();
    s.rest = 24.0;
    s.turn = 1.0;
    s.motion = 100.0;
    s.motion_rate = 12.0;
    s.motion_acceleration = 10.0;
    s.accel_noise = 0.04;
    s.gyro_noise = 0.004;
    s
}

fn log(nominal: &Layout) -> CalibrationLog {
    let truth = ArrayTruth::perturbed(nominal, &ArrayErrors::default(), Trial::new(4444, 0))
        .expect("valid errors");
    session()
        .simulate(nominal, &truth, Trial::new(4444, 1))
        .expect("valid session")
}

fn bench_calibrate(c: &mut Criterion) {
    let nominal = board();
    let log = log(&nominal);
    let options = CalibrationOptions::default();
    let mut g = c.benchmark_group("calibrate");
    g.sample_size(10).measurement_time(Duration::from_secs(30));
    g.bench_function("mimu4444_like/10min", |b| {
        b.iter(|| {
            black_box(calibrate(&nominal, &log, &options, &mut |_| true).expect("calibrates"))
        })
    });
    g.finish();
    let mut g = c.benchmark_group("reduced_normal_baseline");
    g.sample_size(10);
    let m = faer::Mat::<f64>::from_fn(264, 9 * log.len(), |r, c| {
        ((r * 31 + c * 17) % 97) as f64 / 97.0
    });
    g.bench_function("m_mt/264x(9x37431)", |b| {
        b.iter(|| black_box(&m * m.transpose()))
    });
    g.finish();
}

criterion_group!(benches, bench_calibrate);
criterion_main!(benches);
