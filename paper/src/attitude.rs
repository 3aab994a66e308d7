//! Figure 2: the attitude error that each lever-arm term causes when levelling (paper §1).
//!
//! The paper's example: ω and ω̇ about z only, the accelerometer at `r = r x̂`. The centripetal
//! term `ω × (ω × r)` has magnitude `ω² r` and the tangential term `ω̇ × r` magnitude `ω̇ r`;
//! through eq. 4 at γ = 0 (`Δγ = Δf / (g cos γ)`, g = 9.8 m/s² as eq. 3 states) they give
//! `Δγ₁ = ω² r / g` and `Δγ₂ = ω̇ r / g`. (With this geometry the centripetal term lies along
//! x, not y as the text says — `docs/discrepancies.md` item 8 — so fig. 2 is read as the error
//! of each term's magnitude.) The terms come from [`leverarm::kinematics::centripetal`] and
//! [`leverarm::kinematics::tangential`], the error from
//! [`leverarm::kinematics::attitude_error`].

use super::Settings;
use super::Staging;
use super::plot::{Axis, Legend, PALETTE, Panel, Series, render};
use super::table::{Cell, Table};
use crate::PaperError;
use leverarm::kinematics::{attitude_error, centripetal, tangential};
use nalgebra::Vector3;

/// g of the paper's eq. 3, m/s².
pub const PAPER_G: f64 = 9.8;

/// Largest rate (°/s) and angular acceleration (°/s²) of the figure.
const X_MAX: f64 = 100.0;

/// `(Δγ₁, Δγ₂)` in degrees at rate `x` °/s and angular acceleration `x` °/s², lever arm
/// `r` m.
pub fn errors_deg(x: f64, r: f64) -> (f64, f64) {
    let axis = Vector3::z() * x.to_radians();
    let arm = Vector3::x() * r;
    let d1 = centripetal(&axis, &arm).norm();
    let d2 = tangential(&axis, &arm).norm();
    (
        attitude_error(0.0, d1, PAPER_G).to_degrees(),
        attitude_error(0.0, d2, PAPER_G).to_degrees(),
    )
}

/// Write `fig2_attitude_error.csv` and `.svg`.
///
/// # Errors
/// Write or drawing errors.
pub fn run(settings: &Settings, staging: &mut Staging) -> Result<(), PaperError> {
    let arms = &settings.fig2_lever_arms_m;
    let mut header = vec!["x".to_owned()];
    header.extend(arms.iter().map(|r| format!("dgamma1_deg_r{r}m")));
    header.extend(arms.iter().map(|r| format!("dgamma2_deg_r{r}m")));
    let mut table = Table::new(header);
    let xs: Vec<f64> = (0..=100).map(|i| X_MAX * f64::from(i) / 100.0).collect();
    let mut c1: Vec<Vec<(f64, f64)>> = vec![Vec::new(); arms.len()];
    let mut c2 = c1.clone();
    for &x in &xs {
        let mut row: Vec<Cell> = vec![x.into()];
        let mut second = Vec::new();
        for (j, &r) in arms.iter().enumerate() {
            let (a, b) = errors_deg(x, r);
            row.push(a.into());
            second.push(b.into());
            c1[j].push((x, a));
            c2[j].push((x, b));
        }
        row.extend(second);
        table.push(row);
    }
    let series = |curves: &[Vec<(f64, f64)>]| -> Vec<Series> {
        curves
            .iter()
            .zip(arms)
            .enumerate()
            .map(|(j, (c, r))| Series::line(format!("r = {r} m"), PALETTE[j % 8], c.clone()))
            .collect()
    };
    let panels = [
        Panel {
            title: "(a) centripetal term: Δγ₁ = ω²r/g".into(),
            x: Axis::linear("angular rate ω about z (°/s)").range(0.0, X_MAX),
            y: Axis::linear("roll error Δγ₁ (°)"),
            series: series(&c1),
            legend: Legend::UpperLeft,
        },
        Panel {
            title: "(b) tangential term: Δγ₂ = ω̇r/g".into(),
            x: Axis::linear("angular acceleration ω̇ about z (°/s²)").range(0.0, X_MAX),
            y: Axis::linear("roll error Δγ₂ (°)"),
            series: series(&c2),
            legend: Legend::UpperLeft,
        },
    ];
    let svg = render(
        "Fig. 2 — attitude error caused by the lever-arm effect (eq. 4, γ = 0, g = 9.8 m/s²)",
        (1200, 520),
        (1, 2),
        &panels,
    )?;
    staging.write("fig2_attitude_error.csv", &table.to_csv())?;
    staging.write("fig2_attitude_error.svg", &svg)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errors_are_omega_squared_r_over_g() {
        let (a, b) = errors_deg(57.29577951308232, 1.0); // 1 rad/s, 1 rad/s²
        assert!((a - (1.0 / PAPER_G).to_degrees()).abs() < 1e-12);
        assert!((b - (1.0 / PAPER_G).to_degrees()).abs() < 1e-12);
        let (a, b) = errors_deg(30.0, 0.5);
        let w = 30f64.to_radians();
        assert!((a - (w * w * 0.5 / PAPER_G).to_degrees()).abs() < 1e-12);
        assert!((b - (w * 0.5 / PAPER_G).to_degrees()).abs() < 1e-12);
    }
}
