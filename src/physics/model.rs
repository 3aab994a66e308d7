//! The single-axis measurement model (*) and its regressors (`docs/model.md`).
//!
//! Accelerometer `i` at position `l_i` with unit axis `u_i` reads
//!
//! ```text
//! A_i = u_iᵀ f + (l_i × u_i)ᵀ ω̇ + u_iᵀ W(ω) l_i + b_i + n_i,    W(ω) = ω ωᵀ − |ω|² I
//! ```
//!
//! which is the projection of eq. 1 on the sensing axis. Stacked over N sensors it is linear
//! in the unknowns: `A = F f + T ω̇ + C w + b + n` with rows `F_i = u_iᵀ`,
//! `T_i = (l_i × u_i)ᵀ`, `C_i = [u_x l_x, u_y l_y, u_z l_z, u_x l_y + u_y l_x,
//! u_x l_z + u_z l_x, u_y l_z + u_z l_y]` and the centripetal vector
//! `w = [W_xx, W_yy, W_zz, W_xy, W_xz, W_yz]` ([`centripetal_vector`]). The paper's missing
//! eq. (23) is this model for its two configurations.

use crate::array::{AccelArray, Accelerometer};
use crate::kinematics;
#[cfg(feature = "std")]
use nalgebra::DMatrix;
use nalgebra::{RealField, SMatrix, SVector, Vector3};

/// The centripetal vector `w(ω) = [W_xx, W_yy, W_zz, W_xy, W_xz, W_yz]` of
/// `W(ω) = ω ωᵀ − |ω|² I`, so that `C_i · w = u_iᵀ W(ω) l_i`. Of ω in the body frame.
#[inline]
pub fn centripetal_vector<T: RealField + Copy>(omega: &Vector3<T>) -> SVector<T, 6> {
    let (x, y, z) = (omega.x, omega.y, omega.z);
    SVector::<T, 6>::from([
        -(y * y + z * z),
        -(x * x + z * z),
        -(x * x + y * y),
        x * y,
        x * z,
        y * z,
    ])
}

/// The Jacobian `∂w/∂ω` (6×3) of [`centripetal_vector`]. Of ω in the body frame.
#[inline]
pub fn centripetal_vector_jacobian<T: RealField + Copy>(omega: &Vector3<T>) -> SMatrix<T, 6, 3> {
    let (x, y, z) = (omega.x, omega.y, omega.z);
    let zero = T::zero();
    let two = T::one() + T::one();
    SMatrix::<T, 6, 3>::from_row_slice(&[
        zero,
        -two * y,
        -two * z,
        -two * x,
        zero,
        -two * z,
        -two * x,
        -two * y,
        zero,
        y,
        x,
        zero,
        z,
        zero,
        x,
        zero,
        z,
        y,
    ])
}

/// One sensor's three regressor rows of model (*).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RegressorRow {
    /// `F_i = u_iᵀ`, multiplies the specific force f at the reference point (dimensionless).
    /// Body frame.
    pub force: Vector3<f64>,
    /// `T_i = (l_i × u_i)ᵀ`, multiplies ω̇ (m). Body frame.
    pub tangential: Vector3<f64>,
    /// `C_i`, multiplies the centripetal vector `w(ω)` (m).
    pub centripetal: SVector<f64, 6>,
}

impl RegressorRow {
    /// The rows of sensor `s`.
    pub fn of(s: &Accelerometer) -> Self {
        let u = s.axis().into_inner();
        let l = s.position();
        Self {
            force: u,
            tangential: s.moment_arm(),
            centripetal: SVector::<f64, 6>::from([
                u.x * l.x,
                u.y * l.y,
                u.z * l.z,
                u.x * l.y + u.y * l.x,
                u.x * l.z + u.z * l.x,
                u.y * l.z + u.z * l.y,
            ]),
        }
    }
}

/// The stacked regressors `F` (N×3), `T` (N×3) and `C` (N×6) of model (*) (feature `std`).
#[cfg(feature = "std")]
#[derive(Debug, Clone, PartialEq)]
pub struct Regressor {
    /// `F`, rows `u_iᵀ`.
    pub force: DMatrix<f64>,
    /// `T`, rows `(l_i × u_i)ᵀ`.
    pub tangential: DMatrix<f64>,
    /// `C`, rows `C_i`.
    pub centripetal: DMatrix<f64>,
}

#[cfg(feature = "std")]
impl Regressor {
    /// The regressors of `array`, row `i` for sensor `i`.
    pub fn of<A: AccelArray + ?Sized>(array: &A) -> Self {
        let sensors = array.accelerometers();
        let n = sensors.len();
        let rows: Vec<RegressorRow> = sensors.iter().map(RegressorRow::of).collect();
        Self {
            force: DMatrix::from_fn(n, 3, |i, j| rows[i].force[j]),
            tangential: DMatrix::from_fn(n, 3, |i, j| rows[i].tangential[j]),
            centripetal: DMatrix::from_fn(n, 6, |i, j| rows[i].centripetal[j]),
        }
    }

    /// Number of sensors N.
    pub fn sensors(&self) -> usize {
        self.force.nrows()
    }
}

/// The gyro Jacobian row `J_i = ∂(u_iᵀ W(ω) l_i)/∂ω
/// = (ω·l_i) u_iᵀ + (ω·u_i) l_iᵀ − 2 (u_i·l_i) ωᵀ` (`docs/model.md`, error propagation).
/// Body frame.
pub fn gyro_jacobian_row(s: &Accelerometer, omega: &Vector3<f64>) -> Vector3<f64> {
    let u = s.axis().into_inner();
    let l = *s.position();
    u * omega.dot(&l) + l * omega.dot(&u) - omega * (2.0 * u.dot(&l))
}

/// The noise-free reading of one sensor, straight from eq. 1: `uᵀ (f + ω×(ω×l) + ω̇×l)`.
///
/// `f` is the specific force at the reference point (m/s²), `omega` the body rate (rad/s),
/// `omega_dot` the angular acceleration (rad/s²); the result is in m/s².
#[inline]
pub fn reading(
    s: &Accelerometer,
    f: &Vector3<f64>,
    omega: &Vector3<f64>,
    omega_dot: &Vector3<f64>,
) -> f64 {
    s.axis().dot(&kinematics::transfer_to_point(
        f,
        omega,
        omega_dot,
        s.position(),
    ))
}

/// Write the noise-free readings of every sensor of `array` into `out` (the forward model).
///
/// # Panics
/// When `out.len()` differs from the number of sensors.
pub fn readings_into<A: AccelArray + ?Sized>(
    array: &A,
    f: &Vector3<f64>,
    omega: &Vector3<f64>,
    omega_dot: &Vector3<f64>,
    out: &mut [f64],
) {
    let sensors = array.accelerometers();
    assert_eq!(out.len(), sensors.len(), "one output slot per sensor");
    for (o, s) in out.iter_mut().zip(sensors) {
        *o = reading(s, f, omega, omega_dot);
    }
}

/// The noise-free readings of every sensor of `array` (the forward model), in reading order
/// (feature `std`; [`readings_into`] writes into a slice without it).
#[cfg(feature = "std")]
pub fn readings<A: AccelArray + ?Sized>(
    array: &A,
    f: &Vector3<f64>,
    omega: &Vector3<f64>,
    omega_dot: &Vector3<f64>,
) -> Vec<f64> {
    let mut out = vec![0.0; array.len()];
    readings_into(array, f, omega, omega_dot, &mut out);
    out
}

#[cfg(all(test, feature = "std"))]
mod tests {
    use super::*;
    use crate::array::{Layout, config1, config2};
    use approx::assert_relative_eq;
    use nalgebra::DVector;

    fn random_layout() -> Layout {
        Layout::from_arrays(
            &[
                [0.1, -0.2, 0.3],
                [-0.05, 0.4, 0.0],
                [0.2, 0.2, -0.1],
                [0.0, 0.0, 0.0],
            ],
            &[
                [1.0, 2.0, -0.5],
                [0.3, -1.0, 0.2],
                [0.0, 0.0, 1.0],
                [1.0, 1.0, 1.0],
            ],
        )
        .unwrap()
    }

    #[test]
    fn stacked_model_equals_eq1_projection() {
        let layout = random_layout();
        let reg = Regressor::of(&layout);
        let f = Vector3::new(0.3, -9.7, 1.1);
        let w = Vector3::new(1.2, -0.4, 2.5);
        let wd = Vector3::new(-3.0, 0.7, 0.2);
        let stacked = &reg.force * DVector::from_column_slice(f.as_slice())
            + &reg.tangential * DVector::from_column_slice(wd.as_slice())
            + &reg.centripetal * DVector::from_column_slice(centripetal_vector(&w).as_slice());
        let direct = readings(&layout, &f, &w, &wd);
        for i in 0..layout.len() {
            assert_relative_eq!(stacked[i], direct[i], epsilon = 1e-12);
        }
    }

    #[test]
    fn centripetal_vector_is_w_entries() {
        let w = Vector3::new(0.7, -1.3, 0.4);
        let m = kinematics::centripetal_matrix(&w);
        let v = centripetal_vector(&w);
        let expect = [
            m[(0, 0)],
            m[(1, 1)],
            m[(2, 2)],
            m[(0, 1)],
            m[(0, 2)],
            m[(1, 2)],
        ];
        for k in 0..6 {
            assert_relative_eq!(v[k], expect[k], epsilon = 1e-14);
        }
    }

    #[test]
    fn jacobians_match_finite_differences() {
        let layout = random_layout();
        let w = Vector3::new(0.7, -1.3, 0.4);
        let h = 1e-6;
        let jw = centripetal_vector_jacobian(&w);
        for k in 0..3 {
            let mut wp = w;
            wp[k] += h;
            let mut wm = w;
            wm[k] -= h;
            let d = (centripetal_vector(&wp) - centripetal_vector(&wm)) / (2.0 * h);
            for r in 0..6 {
                assert_relative_eq!(jw[(r, k)], d[r], epsilon = 1e-8);
            }
            for s in layout.sensors() {
                let z = Vector3::zeros();
                let d = (reading(s, &z, &wp, &z) - reading(s, &z, &wm, &z)) / (2.0 * h);
                assert_relative_eq!(gyro_jacobian_row(s, &w)[k], d, epsilon = 1e-8);
            }
        }
    }

    #[test]
    fn paper_configurations_have_no_diagonal_centripetal_terms() {
        // every axis of configs 1 and 2 is perpendicular to its position, so W_xx, W_yy, W_zz
        // never appear
        for layout in [config1(0.05).unwrap(), config2(0.05).unwrap()] {
            let reg = Regressor::of(&layout);
            for i in 0..6 {
                for k in 0..3 {
                    assert_eq!(reg.centripetal[(i, k)], 0.0);
                }
            }
        }
    }
}
