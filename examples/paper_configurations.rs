//! The paper's two six-accelerometer configurations side by side: identifiability, the closed
//! forms against the general solver, and the error budget of each (eq. 24–27).
//!
//! Run with `cargo run --example paper_configurations`.

use leverarm::array::{config1, config2};
use leverarm::budget::{BudgetInputs, ErrorBudget};
use leverarm::design::{AccelNoise, Design, DesignOptions};
use leverarm::model::readings;
use leverarm::nalgebra::Vector3;
use leverarm::solve::Mode;
use leverarm::solve::{Config1ClosedForm, Config2ClosedForm};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let l = 0.05; // inner lever arm, m (paper 4.2)
    let noise = AccelNoise::uniform_from_g(1e-4); // paper 4.2: 1e-4 g
    let gyro_error = Vector3::repeat(0.2_f64.to_radians()); // paper 4.1: 0.2 °/s per axis
    let omega = Vector3::repeat(325_f64.to_radians()); // 4.2.2 at 650 s

    // a sample of truth
    let f = Vector3::new(0.1, -0.3, 9.7);
    let wd = Vector3::repeat(0.5_f64.to_radians());

    for (name, layout) in [("config1", config1(l)?), ("config2", config2(l)?)] {
        println!("== {name} (l = {l} m)");
        for mode in [Mode::GyroFree, Mode::GyroAided] {
            let obs = Design::analyse(&layout, &noise, mode, &DesignOptions::default())?;
            println!(
                "  {mode:>10}: identifiable {}, observable rank {}, rank of nuisance {}, condition {:.3}",
                obs.is_identifiable(),
                obs.observable_rank,
                obs.nuisance_rank,
                obs.condition_number
            );
        }
        let a: [f64; 6] = readings(&layout, &f, &omega, &wd)
            .try_into()
            .expect("six sensors");
        let (design, closed) = if name == "config1" {
            let d = Design::gyro_free(&layout, &noise)?;
            (d, Config1ClosedForm::new(l)?.angular_acceleration(&a))
        } else {
            let d = Design::gyro_aided(&layout, &noise)?;
            (
                d,
                Config2ClosedForm::new(l)?.angular_acceleration(&a, &omega),
            )
        };
        let general = design.estimator().angular_acceleration(&a, &omega);
        println!("  true ω̇      {:?}", wd.as_slice());
        println!("  closed form {:?}", closed.as_slice());
        println!("  general WLS {:?}", general.as_slice());
        let budget = ErrorBudget::new(
            &design,
            &BudgetInputs::default()
                .at_rate(omega)
                .with_gyro_error(gyro_error)
                .with_lever_arm(Vector3::new(1.0, 0.0, 0.0))
                .with_differentiation(0.01, 1e-3)
                .with_accel_bias_std(1e-4 * leverarm::kinematics::STANDARD_GRAVITY),
        )?;
        println!(
            "  ω̇ noise std (rad/s²)          {:?}",
            budget.wdot_std.as_slice()
        );
        println!(
            "  ω̇ bias spread (rad/s²)        {:?}",
            budget.bias_wdot_std.unwrap().as_slice()
        );
        println!(
            "  gyro-induced ω̇ error (rad/s²) {:?}",
            budget.gyro_induced_wdot_error.as_slice()
        );
        println!(
            "  differentiation std (rad/s²)  {:.4}",
            budget.differentiation_wdot_std.unwrap()
        );
        println!("  attains the Cramér–Rao bound  {}", budget.attains_crb);
    }
    Ok(())
}
