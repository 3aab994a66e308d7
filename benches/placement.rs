//! The sensor placement: one design of N = 12 single-axis sensors in a box.
//!
//! * `design_N12_box/{gyro_free|gyro_aided|fused_20rad_s}`: [`PlacementProblem::run`] with the
//!   defaults (criterion A, any axis, 12 random starts plus the presets that fit, seed 0) for
//!   twelve sensors in a 10 × 8 × 6 cm box (half-extents 5, 4, 3 cm), accelerometer noise
//!   1e-3 m/s²; fused at 20 rad/s about (1, 2, 3)/√14 with a 0.01 rad/s gyro. Each iteration
//!   is a whole search: starts, refinement, and the final check against `Design::new` (fused:
//!   `FusedDesign::new` and `FusedBudget::new`).
//!
//! Run briefly with `cargo bench -p leverarm --bench placement -- --quick`.

use criterion::{Criterion, criterion_group, criterion_main};
use leverarm::design::GyroTriad;
use leverarm::placement::{Envelope, PlacementMode, PlacementProblem, SensorSpec};
use nalgebra::Vector3;
use std::hint::black_box;
use std::time::Duration;

fn design(c: &mut Criterion) {
    let mut g = c.benchmark_group("design_N12_box");
    g.sample_size(10)
        .measurement_time(Duration::from_secs(20))
        .warm_up_time(Duration::from_secs(1));
    let envelope = Envelope::cuboid(Vector3::new(0.05, 0.04, 0.03)).expect("positive half-extents");
    let rate = Vector3::new(1.0, 2.0, 3.0).normalize() * 20.0;
    let gyro = GyroTriad::new(0.01).expect("a positive noise std");
    for (name, mode) in [
        ("gyro_free", PlacementMode::GyroFree),
        ("gyro_aided", PlacementMode::GyroAided),
        ("fused_20rad_s", PlacementMode::fused(rate, gyro)),
    ] {
        let problem = PlacementProblem::new(SensorSpec::Count(12), envelope.clone())
            .with_mode(mode)
            .with_noise_std(1e-3);
        g.bench_function(name, |b| {
            b.iter(|| black_box(problem.run().expect("an identifiable layout")))
        });
    }
    g.finish();
}

criterion_group!(benches, design);
criterion_main!(benches);
