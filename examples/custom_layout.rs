//! Describe your own accelerometer layout, check what it can observe, design its estimator,
//! ship it as `f32`, and read its error budget.
//!
//! Run with `cargo run --example custom_layout`.

use leverarm::array::{Layout, tetrahedron, triad};
use leverarm::budget::{BudgetInputs, ErrorBudget};
use leverarm::design::{AccelNoise, Design, DesignOptions};
use leverarm::nalgebra::{Rotation3, Vector3};
use leverarm::solve::Mode;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let noise = AccelNoise::Uniform(2e-3); // m/s², white, per sample
    let options = DesignOptions::default();

    // Four triads on a square in the xy plane: coplanar, so not gyro-free.
    let id = Rotation3::identity();
    let mut square = triad(Vector3::new(0.08, 0.0, 0.0), &id)?;
    for p in [[-0.08, 0.0, 0.0], [0.0, 0.08, 0.0], [0.0, -0.08, 0.0]] {
        square = square.concat(&triad(Vector3::from(p), &id)?)?;
    }
    let obs = Design::analyse(&square, &noise, Mode::GyroFree, &options)?;
    println!(
        "square of triads, gyro-free: observable rank {} along {:?}",
        obs.observable_rank,
        obs.observable_directions
            .iter()
            .map(|d| d.as_slice().to_vec())
            .collect::<Vec<_>>()
    );
    match Design::gyro_free(&square, &noise) {
        Err(e) => println!("  -> {e}"),
        Ok(_) => unreachable!("coplanar triads are not gyro-free"),
    }

    // Lift one triad out of the plane: a tetrahedron-like layout is gyro-free.
    let layout: Layout = tetrahedron(0.08)?;
    let design = Design::gyro_free(&layout, &noise)?;
    println!(
        "tetrahedron of triads, gyro-free: condition number {:.3}",
        design.observability().condition_number
    );
    let budget = ErrorBudget::new(&design, &BudgetInputs::default())?;
    println!("  ω̇ std (rad/s²): {:?}", budget.wdot_std.as_slice());
    println!("  Cramér–Rao std: {:?}", budget.crb_wdot_std.as_slice());

    // Ship the run-time estimator as f32 (e.g. to a microcontroller).
    let est32 = design.estimator().cast::<f32>();
    let readings = vec![0.0_f32; est32.sensors()];
    let wdot = est32.angular_acceleration(&readings, &Vector3::zeros());
    println!("  f32 estimator on zero readings: {:?}", wdot.as_slice());
    Ok(())
}
