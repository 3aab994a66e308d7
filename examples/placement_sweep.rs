//! The placement's full sweep: for N = 6–24 sensors in a cube, a ball, a board and
//! two boards, gyro-free and gyro-aided, the ratio of the designed layout's tr Cov(ω̇) to the
//! information bound 9σ²/(N R²), beside the best of 100 random identifiable layouts and the
//! best fitting preset; it checks that the placement is never worse than either and prints the
//! Markdown tables of `docs/placement.md`.
//!
//! Run with `cargo run --release --example placement_sweep [-- N_MIN N_MAX [STARTS]]` (about
//! 40 s for the whole sweep with the default 12 random starts, release build, one core).
//!
//! `cargo run --release --example placement_sweep -- fused` prints the fused-mode tables of
//! `docs/placement.md` §7 instead: N = 6, 8 and 12 in a ball and a cube, a 0.01 rad/s gyro, the
//! design rate along (1, 2, 3)/√14 at 0, 5 and 20 rad/s; the gyro-aided optimum (ω exact)
//! evaluated fused beside the fused optimum, and at 20 rad/s the A-optimal fused layout beside
//! the one of `Criterion::WeightedTheta` with the weights of a lever arm (a few seconds).

use leverarm::array::{Accelerometer, Layout, Preset};
use leverarm::design::GyroTriad;
use leverarm::nalgebra::Vector3;
use leverarm::placement::{
    Criterion, Envelope, PlacementMode, PlacementProblem, PlacementResult, SensorSpec, Shape,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::time::Instant;

const L: f64 = 0.05;
const SIGMA: f64 = 1e-3;
const RANDOM: usize = 100;

fn unit(rng: &mut ChaCha8Rng) -> Vector3<f64> {
    loop {
        let v = Vector3::from_fn(|_, _| rng.random_range(-1.0..1.0));
        let n: f64 = v.norm();
        if n > 1e-3 && n <= 1.0 {
            return v / n;
        }
    }
}

fn random_position(shape: &Shape, rng: &mut ChaCha8Rng) -> Vector3<f64> {
    let mut u = || rng.random_range(-1.0..1.0);
    match shape {
        Shape::Box { half_extents: h } => Vector3::new(h.x * u(), h.y * u(), h.z * u()),
        Shape::Ball { radius } => loop {
            let v = Vector3::new(u(), u(), u());
            if v.norm() <= 1.0 {
                return v * *radius;
            }
        },
        Shape::Board { half_x, half_y } => Vector3::new(half_x * u(), half_y * u(), 0.0),
        Shape::TwoBoards {
            half_x,
            half_y,
            separation,
        } => {
            let z = if u() < 0.0 { -0.5 } else { 0.5 } * separation;
            Vector3::new(half_x * u(), half_y * u(), z)
        }
        _ => unreachable!("continuous envelopes"),
    }
}

/// The best ratio of `RANDOM` random identifiable layouts (`None` if none of `20 RANDOM`
/// draws was identifiable).
fn best_random(p: &PlacementProblem, n: usize, seed: u64) -> Option<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (mut best, mut found) = (f64::INFINITY, 0);
    for _ in 0..20 * RANDOM {
        let sensors: Vec<Accelerometer> = (0..n)
            .map(|_| {
                Accelerometer::new(
                    random_position(p.envelope.shape(), &mut rng),
                    unit(&mut rng),
                )
                .expect("finite")
            })
            .collect();
        if let Ok(e) = p.evaluate(&sensors) {
            best = best.min(e.ratio);
            found += 1;
            if found == RANDOM {
                break;
            }
        }
    }
    (found > 0).then_some(best)
}

/// The best preset of N sensors fitted to the envelope (configurations 1 and 2 with the
/// largest inner arm that fits, the tetrahedron on the cube's corners or the ball's surface).
fn best_preset(p: &PlacementProblem, n: usize) -> Option<f64> {
    let (arm, tetra) = match p.envelope.shape() {
        Shape::Box { half_extents } => (half_extents.min(), half_extents.min() * 3f64.sqrt()),
        Shape::Ball { radius } => (*radius, *radius),
        _ => return None,
    };
    let layouts: Vec<Layout> = vec![
        Preset::Config1.layout(arm).ok()?,
        Preset::Config2.layout(arm).ok()?,
        Preset::Tetrahedron.layout(tetra).ok()?,
    ];
    layouts
        .iter()
        .filter(|l| l.sensors().len() == n)
        .filter_map(|l| p.evaluate(l).ok().map(|e| e.ratio))
        .reduce(f64::min)
}

/// The fused-mode tables (`docs/placement.md` §7).
fn fused_tables() -> Result<(), Box<dyn std::error::Error>> {
    let gyro = GyroTriad::new(0.01)?;
    let dir = Vector3::new(1.0, 2.0, 3.0).normalize();
    let speeds = [0.0, 5.0, 20.0];
    let cases: Vec<(&str, Envelope, usize)> = vec![
        ("ball", Envelope::ball(L)?, 6),
        ("ball", Envelope::ball(L)?, 8),
        ("ball", Envelope::ball(L)?, 12),
        ("cube", Envelope::cube(L)?, 6),
        ("cube", Envelope::cube(L)?, 8),
        ("cube", Envelope::cube(L)?, 12),
    ];
    let problem = |env: &Envelope, n: usize, mode: PlacementMode| {
        PlacementProblem::new(SensorSpec::Count(n), env.clone())
            .with_mode(mode)
            .with_noise_std(SIGMA)
    };
    let omega = |r: &PlacementResult| {
        r.evaluation
            .omega_covariance
            .map_or(f64::NAN, |c| c.trace())
    };
    let mut first = String::from("| envelope, N | gyro-aided, ω exact |");
    for v in speeds {
        first.push_str(&format!(" {v} rad/s: gyro-aided optimum / fused optimum |"));
    }
    first.push('\n');
    first.push_str(&"|---".repeat(2 + speeds.len()));
    first.push_str("|\n");
    let mut second = String::from(
        "| envelope, N | criterion | ratio to its bound | tr Cov(ω̇) / 9σ²/(NR²) | tr Cov(ω), rad²/s² | tr Cov(ω̇) + 4\\|ω₀\\|² tr Cov(ω), rad²/s⁴ |\n|---|---|---|---|---|---|\n",
    );
    let mut times = Vec::new();
    for (name, env, n) in &cases {
        let t = Instant::now();
        let aided = problem(env, *n, PlacementMode::GyroAided).run()?;
        times.push(t.elapsed().as_secs_f64());
        first.push_str(&format!("| {name}, {n} | {:.4} |", aided.evaluation.ratio));
        for v in speeds {
            let rate = dir * v;
            let p = problem(env, *n, PlacementMode::fused(rate, gyro));
            let t = Instant::now();
            let r = p.run()?;
            times.push(t.elapsed().as_secs_f64());
            let a = p.evaluate(&aided.layout)?;
            assert!(r.evaluation.criterion <= a.criterion * (1.0 + 1e-9));
            first.push_str(&format!(" {:.4} / {:.4} |", a.ratio, r.evaluation.ratio));
            if v == 20.0 {
                let w2 = 4.0 * v * v;
                let weighted = Criterion::WeightedTheta {
                    omega: Vector3::repeat(w2),
                    wdot: Vector3::repeat(1.0),
                    force: 0.0,
                };
                let t = Instant::now();
                let rw = p.clone().with_criterion(weighted).run()?;
                times.push(t.elapsed().as_secs_f64());
                for (label, res) in [("A", &r), ("WeightedTheta", &rw)] {
                    let e = &res.evaluation;
                    second.push_str(&format!(
                        "| {name}, {n} | {label} | {:.4} | {:.4} | {:.3e} | {:.3e} |\n",
                        e.ratio,
                        e.trace / e.trace_bound,
                        omega(res),
                        e.trace + w2 * omega(res),
                    ));
                }
            }
        }
        first.push('\n');
    }
    println!("tr Cov(ω̇) over the bound 9σ²/(N R²), fused with a 0.01 rad/s gyro at the rate:\n");
    println!("{first}");
    println!("Fused at 20 rad/s, A against WeightedTheta (ω: (2|ω₀|)², ω̇: 1 per axis):\n");
    println!("{second}");
    let (min, max) = times
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), &t| (a.min(t), b.max(t)));
    eprintln!("{} designs, {min:.3} to {max:.3} s each", times.len());
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    if std::env::args().nth(1).as_deref() == Some("fused") {
        return fused_tables();
    }
    let args: Vec<usize> = std::env::args()
        .skip(1)
        .map(|a| a.parse())
        .collect::<Result<_, _>>()?;
    let (lo, hi, starts) = match args[..] {
        [a, b] => (a, b, None),
        [a, b, s] => (a, b, Some(s)),
        _ => (6, 24, None),
    };
    let columns: Vec<(&str, Envelope, PlacementMode)> = vec![
        (
            "cube, gyro-free",
            Envelope::cube(L)?,
            PlacementMode::GyroFree,
        ),
        (
            "cube, gyro-aided",
            Envelope::cube(L)?,
            PlacementMode::GyroAided,
        ),
        (
            "ball, gyro-free",
            Envelope::ball(L)?,
            PlacementMode::GyroFree,
        ),
        (
            "ball, gyro-aided",
            Envelope::ball(L)?,
            PlacementMode::GyroAided,
        ),
        (
            "board, gyro-aided",
            Envelope::board(L, L)?,
            PlacementMode::GyroAided,
        ),
        (
            "two boards, gyro-free",
            Envelope::two_boards(L, L, L)?,
            PlacementMode::GyroFree,
        ),
    ];
    let mut ratios = Vec::new();
    let mut comparisons = Vec::new();
    let mut times = Vec::new();
    let total = Instant::now();
    for n in lo..=hi {
        let (mut row, mut cmp, mut time) = (Vec::new(), Vec::new(), Vec::new());
        for (name, env, mode) in &columns {
            let mut p = PlacementProblem::new(SensorSpec::Count(n), env.clone())
                .with_mode(*mode)
                .with_noise_std(SIGMA);
            if let Some(s) = starts {
                p = p.with_starts(s);
            }
            let t = Instant::now();
            let result = p.run();
            let secs = t.elapsed().as_secs_f64();
            let random = best_random(&p, n, 1000 + n as u64);
            let preset = best_preset(&p, n);
            match result {
                Ok(r) => {
                    let ratio = r.evaluation.ratio;
                    for other in [random, preset].into_iter().flatten() {
                        assert!(ratio <= other, "{name}, N = {n}: {ratio} > {other}");
                    }
                    eprintln!(
                        "{name}, N = {n}: {ratio:.6} in {secs:.2} s (random {random:?}, preset {preset:?})"
                    );
                    row.push(format!("{ratio:.4}"));
                }
                Err(e) => {
                    assert!(random.is_none() && preset.is_none(), "{name}, N = {n}: {e}");
                    eprintln!("{name}, N = {n}: {e}");
                    row.push("—".to_owned());
                }
            }
            let fmt = |x: Option<f64>| x.map_or("—".to_owned(), |v| format!("{v:.3}"));
            cmp.push(format!("{} / {}", fmt(random), fmt(preset)));
            time.push(format!("{secs:.2}"));
        }
        ratios.push((n, row));
        comparisons.push((n, cmp));
        times.push((n, time));
    }
    let header = |title: &str| {
        let mut h = format!("| {title} |");
        for (name, _, _) in &columns {
            h.push_str(&format!(" {name} |"));
        }
        h.push('\n');
        h.push_str(&"|---".repeat(columns.len() + 1));
        h.push_str("|\n");
        h
    };
    let table = |title: &str, rows: &[(usize, Vec<String>)]| {
        let mut t = header(title);
        for (n, r) in rows {
            t.push_str(&format!("| {n} | {} |\n", r.join(" | ")));
        }
        t
    };
    println!("Ratio of the designed tr Cov(ω̇) to the bound 9σ²/(N R²):\n");
    println!("{}", table("N", &ratios));
    println!(
        "Best of {RANDOM} random identifiable layouts / best fitting preset (ratio to the bound):\n"
    );
    println!("{}", table("N", &comparisons));
    println!("Design time (s, release build, one core):\n");
    println!("{}", table("N", &times));
    eprintln!("total {:.1} s", total.elapsed().as_secs_f64());
    Ok(())
}
