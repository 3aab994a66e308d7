//! A user geometry as its own type: a circuit board described by the footprints of its
//! accelerometer chips, implementing `AccelArray` so that every analysis of the crate —
//! identifiability, the estimator design, the error budget — works on it directly.
//!
//! Each footprint is a chip at a board position, rotated in the board plane, with some of its
//! sensing axes populated (a 3-axis part, or a 2-axis part mounted flat). The board is
//! mounted with its centre `offset` from the body's reference point.
//!
//! What it shows: a flat board is never gyro-free, whatever its parts: with every sensor in one
//! plane only the rotation about the board's normal survives the nuisance projection; with the
//! gyro the same board gives all of ω̇ and f.
//!
//! Run with `cargo run --example custom_board`.

use leverarm::array::{AccelArray, Accelerometer};
use leverarm::budget::{BudgetInputs, ErrorBudget};
use leverarm::design::{AccelNoise, Design, DesignOptions};
use leverarm::nalgebra::{Rotation3, Vector3};
use leverarm::solve::Mode;

/// Which axes of a chip are populated.
#[derive(Debug, Clone, Copy)]
enum Part {
    /// x, y and z.
    ThreeAxis,
    /// x and y (in the board plane).
    TwoAxis,
}

/// One chip on the board.
#[derive(Debug, Clone, Copy)]
struct Footprint {
    /// Position on the board, m (board frame, z = 0 is the board's surface).
    x: f64,
    y: f64,
    /// Rotation of the chip about the board's normal, degrees.
    yaw_deg: f64,
    part: Part,
}

/// A board: footprints, mounted at `offset` (m) from the reference point, its own sensors
/// generated once.
struct Board {
    sensors: Vec<Accelerometer>,
}

impl Board {
    fn new(
        footprints: &[Footprint],
        offset: Vector3<f64>,
        noise_std: f64,
    ) -> Result<Self, Box<dyn std::error::Error>> {
        let mut sensors = Vec::new();
        for f in footprints {
            let yaw = Rotation3::from_axis_angle(&Vector3::z_axis(), f.yaw_deg.to_radians());
            let axes: &[Vector3<f64>] = match f.part {
                Part::ThreeAxis => &[Vector3::x(), Vector3::y(), Vector3::z()],
                Part::TwoAxis => &[Vector3::x(), Vector3::y()],
            };
            for a in axes {
                let p = offset + Vector3::new(f.x, f.y, 0.0);
                sensors.push(Accelerometer::new(p, yaw * a)?.with_noise_std(noise_std)?);
            }
        }
        Ok(Self { sensors })
    }
}

impl AccelArray for Board {
    fn accelerometers(&self) -> &[Accelerometer] {
        &self.sensors
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // four chips near the corners of a 60 mm board and one in the middle
    let footprints = [
        Footprint {
            x: 0.03,
            y: 0.03,
            yaw_deg: 0.0,
            part: Part::ThreeAxis,
        },
        Footprint {
            x: -0.03,
            y: 0.03,
            yaw_deg: 45.0,
            part: Part::ThreeAxis,
        },
        Footprint {
            x: -0.03,
            y: -0.03,
            yaw_deg: 90.0,
            part: Part::TwoAxis,
        },
        Footprint {
            x: 0.03,
            y: -0.03,
            yaw_deg: 30.0,
            part: Part::ThreeAxis,
        },
        Footprint {
            x: 0.0,
            y: 0.0,
            yaw_deg: 0.0,
            part: Part::ThreeAxis,
        },
    ];
    let noise = AccelNoise::uniform_from_g(1e-4);
    let options = DesignOptions::default();
    for offset in [Vector3::zeros(), Vector3::new(0.0, 0.0, 0.02)] {
        let board = Board::new(&footprints, offset, 2e-3)?;
        board.validate()?; // the collection rules of `Layout::new`, for any `AccelArray`
        println!(
            "board of {} sensors, centre {} mm above the reference point:",
            board.len(),
            offset.z * 1e3
        );
        for mode in [Mode::GyroFree, Mode::GyroAided] {
            let obs = Design::analyse(&board, &noise, mode, &options)?;
            if !obs.is_identifiable() {
                println!(
                    "  {mode}: not identifiable, ω̇ observable along {:?}",
                    obs.observable_directions
                        .iter()
                        .map(|d| [d.x, d.y, d.z].map(|c| (c * 1e3).round() / 1e3))
                        .collect::<Vec<_>>()
                );
                continue;
            }
            let design = Design::new(&board, &noise, mode, &options)?;
            let budget = ErrorBudget::new(&design, &BudgetInputs::default())?;
            println!(
                "  {mode}: κ = {:.1}, ω̇ std [{:.3}, {:.3}, {:.3}] rad/s² (CRB attained: {})",
                obs.condition_number,
                budget.wdot_std.x,
                budget.wdot_std.y,
                budget.wdot_std.z,
                budget.attains_crb
            );
        }
    }
    Ok(())
}
