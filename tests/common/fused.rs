//! What the fused-estimation tests share (`tests/fused_*.rs`, `docs/fused.md`): random and
//! cube layouts, designs with a gyro, the noise of the Monte Carlo and the tolerances of its
//! statistics (`tests/fused_efficiency.rs`).

use leverarm::array::{Accelerometer, Layout, tetrahedron, triad};
use leverarm::design::{AccelNoise, FusedDesign, FusedOptions, GyroTriad};
use nalgebra::{Rotation3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

pub type V3 = Vector3<f64>;

/// Accelerometer white noise of the Monte Carlo and saturation tests, m/s².
pub const SIGMA_A: f64 = 0.01;
/// Gyro white noise per sample and axis, rad/s.
pub const SIGMA_G: f64 = 0.01;
/// Allowed relative excess (or shortfall) of the covariance over the bound.
pub const EFFICIENCY: f64 = 0.10;
/// Allowed deviation of the mean, in standard errors.
pub const MEAN_SIGMAS: f64 = 5.0;

pub fn gauss(rng: &mut ChaCha8Rng) -> f64 {
    rng.sample(StandardNormal)
}

pub fn gauss3(rng: &mut ChaCha8Rng) -> V3 {
    V3::new(gauss(rng), gauss(rng), gauss(rng))
}

pub fn unit(rng: &mut ChaCha8Rng) -> V3 {
    loop {
        let v = gauss3(rng);
        if v.norm() > 1e-3 {
            return v.normalize();
        }
    }
}

/// `n` single-axis sensors at random positions in the cube `[−h, h]³` with random axes.
pub fn random_layout(rng: &mut ChaCha8Rng, n: usize, h: f64) -> Layout {
    let sensors = (0..n)
        .map(|_| {
            let p = V3::from_fn(|_, _| rng.random_range(-h..h));
            Accelerometer::new(p, unit(rng)).unwrap()
        })
        .collect();
    Layout::new(sensors).unwrap()
}

/// Four triads on four corners of a 10 cm cube (not a regular tetrahedron), each turned by
/// its own seeded random rotation.
pub fn cube_triads() -> Layout {
    let mut rng = ChaCha8Rng::seed_from_u64(44);
    let h = 0.05;
    let corners = [
        V3::new(h, h, h),
        V3::new(-h, h, h),
        V3::new(h, -h, h),
        V3::new(h, h, -h),
    ];
    let mut sensors = Vec::new();
    for c in corners {
        let r = Rotation3::from_scaled_axis(unit(&mut rng) * rng.random_range(0.0..3.0));
        sensors.extend(triad(c, &r).unwrap().sensors().iter().cloned());
    }
    Layout::new(sensors).unwrap()
}

/// The three layouts of the Monte Carlo: the tetrahedron preset (circumradius 10 cm), four
/// triads in a 10 cm cube, twelve random single-axis sensors in a 10 cm cube.
pub fn mc_layouts() -> Vec<(&'static str, Layout)> {
    vec![
        ("tetrahedron", tetrahedron(0.1).unwrap()),
        ("4 triads in a 10 cm cube", cube_triads()),
        (
            "12 random single-axis",
            random_layout(&mut ChaCha8Rng::seed_from_u64(12), 12, 0.05),
        ),
    ]
}

pub fn design(layout: &Layout, gyros: &[GyroTriad]) -> FusedDesign {
    FusedDesign::new(
        layout,
        &AccelNoise::Uniform(SIGMA_A),
        gyros,
        &FusedOptions::default(),
    )
    .unwrap()
}

pub fn gyro() -> GyroTriad {
    GyroTriad::new(SIGMA_G).unwrap()
}

/// `|a − b| ≤ tol · (|b| + floor)`.
pub fn close(what: &str, a: &V3, b: &V3, tol: f64, floor: f64) {
    let err = (a - b).norm();
    assert!(
        err <= tol * (b.norm() + floor),
        "{what}: got {a:?}, expected {b:?} (error {err:e})"
    );
}
