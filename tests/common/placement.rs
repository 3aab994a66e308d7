//! What the placement tests share (`tests/placement_*.rs`): problems, random layouts in an
//! envelope, the presets fitted to it.

use leverarm::array::{Accelerometer, Layout, Preset};
use leverarm::placement::{Envelope, PlacementMode, PlacementProblem, SensorSpec, Shape};
use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

pub const SIGMA: f64 = 1e-3;
pub const L: f64 = 0.05;

pub fn problem(n: usize, envelope: Envelope, mode: PlacementMode) -> PlacementProblem {
    PlacementProblem::new(SensorSpec::Count(n), envelope)
        .with_mode(mode)
        .with_noise_std(SIGMA)
}

pub fn unit(rng: &mut ChaCha8Rng) -> Vector3<f64> {
    loop {
        let v = Vector3::from_fn(|_, _| rng.random_range(-1.0..1.0));
        let n: f64 = v.norm();
        if n > 1e-3 && n <= 1.0 {
            return v / n;
        }
    }
}

/// A point uniform in the envelope's shape (envelope frame).
pub fn random_position(shape: &Shape, rng: &mut ChaCha8Rng) -> Vector3<f64> {
    match shape {
        Shape::Box { half_extents } => {
            Vector3::from_fn(|k, _| half_extents[k] * rng.random_range(-1.0..1.0))
        }
        Shape::Ball { radius } => loop {
            let v = Vector3::from_fn(|_, _| rng.random_range(-1.0..1.0));
            if v.norm() <= 1.0 {
                return v * *radius;
            }
        },
        Shape::Board { half_x, half_y } => Vector3::new(
            half_x * rng.random_range(-1.0..1.0),
            half_y * rng.random_range(-1.0..1.0),
            0.0,
        ),
        _ => unreachable!("continuous envelopes only"),
    }
}

/// The best ratio of `count` random identifiable layouts (positions uniform in the envelope,
/// axes uniform on the sphere), and how many draws were identifiable; `None` when none of
/// `10 count` draws was.
pub fn best_random(
    p: &PlacementProblem,
    n: usize,
    count: usize,
    seed: u64,
) -> (Option<f64>, usize) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (mut best, mut feasible) = (f64::INFINITY, 0);
    for _ in 0..10 * count {
        let sensors: Vec<Accelerometer> = (0..n)
            .map(|_| {
                let q = random_position(p.envelope.shape(), &mut rng);
                Accelerometer::new(
                    p.envelope.to_body(&q),
                    p.envelope.rotation() * unit(&mut rng),
                )
                .unwrap()
            })
            .collect();
        if let Ok(e) = p.evaluate(&sensors) {
            best = best.min(e.ratio);
            feasible += 1;
            if feasible == count {
                break;
            }
        }
    }
    (best.is_finite().then_some(best), feasible)
}

/// The presets fitted to an envelope (a cube of half-side `h` or a ball of radius `h`):
/// configurations 1 and 2 with inner arm `h`, the tetrahedron on the cube's corners or the
/// ball's surface.
pub fn fitted_presets(shape: &Shape) -> Vec<Layout> {
    let (arm, tetra) = match shape {
        Shape::Box { half_extents } => (half_extents.min(), half_extents.min() * 3f64.sqrt()),
        Shape::Ball { radius } => (*radius, *radius),
        _ => return Vec::new(),
    };
    vec![
        Preset::Config1.layout(arm).unwrap(),
        Preset::Config2.layout(arm).unwrap(),
        Preset::Tetrahedron.layout(tetra).unwrap(),
    ]
}
