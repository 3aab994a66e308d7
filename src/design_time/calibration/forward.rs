//! The readings the model predicts, and their derivatives, for one sample.
//!
//! A moving sample has the nuisance `x = (f, ω̇, ω)` (nine numbers); accelerometer `i`
//! predicts `k_iᵀ (f + ω̇ × r_i + W(ω) r_i) + b_i` with `W(ω) = ω ωᵀ − |ω|² I`, gyro
//! channel `m` of triad `j` predicts `G_j[m] · ω + c_j[m]` (`docs/calibration.md` §1).
//! A window at rest has `ω = ω̇ = 0` and one `f` with `|f| = g`.

use super::params::{PER_ACCEL, Params};
use nalgebra::{Matrix3, SVector, Vector3};

/// The nuisance of a moving sample: `f` (m/s²), `ω̇` (rad/s²), `ω` (rad/s).
pub(crate) type Nuisance = SVector<f64, 9>;

/// `W(ω) = ω ωᵀ − |ω|² I`, so that `ω × (ω × r) = W(ω) r`.
pub(crate) fn centripetal_matrix(w: &Vector3<f64>) -> Matrix3<f64> {
    w * w.transpose() - Matrix3::identity() * w.norm_squared()
}

/// The specific force at the nuisance's reference point, `f`.
pub(crate) fn force(x: &Nuisance) -> Vector3<f64> {
    Vector3::new(x[0], x[1], x[2])
}

/// The angular acceleration of the nuisance, `ω̇`.
pub(crate) fn angular_acceleration(x: &Nuisance) -> Vector3<f64> {
    Vector3::new(x[3], x[4], x[5])
}

/// The body rate of the nuisance, `ω`.
pub(crate) fn rate(x: &Nuisance) -> Vector3<f64> {
    Vector3::new(x[6], x[7], x[8])
}

/// One accelerometer reading of a moving sample, predicted and differentiated.
#[derive(Debug, Clone, Copy)]
pub(crate) struct AccelTerms {
    /// The predicted reading `kᵀ a + b`.
    pub predicted: f64,
    /// The derivative by the nuisance `(f, ω̇, ω)`.
    pub by_nuisance: Nuisance,
    /// The derivative by the sensor's parameters `(k, b, r)`, in flat order.
    pub by_params: [f64; PER_ACCEL],
}

/// The prediction and derivatives of accelerometer `i` at nuisance `x`.
pub(crate) fn accel_terms(
    p: &Params,
    i: usize,
    x: &Nuisance,
    w_matrix: &Matrix3<f64>,
) -> AccelTerms {
    let (k, r) = (&p.k[i], &p.r[i]);
    let (f, wd, w) = (force(x), angular_acceleration(x), rate(x));
    let a = f + wd.cross(r) + w_matrix * r;
    let predicted = k.dot(&a) + p.b[i];
    // kᵀ(ω̇ × r) = ω̇ · (r × k); kᵀ W r with W symmetric is (W k) · r
    let by_wd = r.cross(k);
    let by_w = k * w.dot(r) + r * w.dot(k) - w * (2.0 * k.dot(r));
    let by_r = k.cross(&wd) + w_matrix * k;
    let mut by_nuisance = Nuisance::zeros();
    by_nuisance.fixed_rows_mut::<3>(0).copy_from(k);
    by_nuisance.fixed_rows_mut::<3>(3).copy_from(&by_wd);
    by_nuisance.fixed_rows_mut::<3>(6).copy_from(&by_w);
    AccelTerms {
        predicted,
        by_nuisance,
        by_params: [a.x, a.y, a.z, 1.0, by_r.x, by_r.y, by_r.z],
    }
}

/// The predicted reading of gyro channel `m` of triad `j` at rate `w`.
pub(crate) fn gyro_predicted(p: &Params, j: usize, m: usize, w: &Vector3<f64>) -> f64 {
    p.g[j].row(m).transpose().dot(w) + p.c[j][m]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::transfer_to_point;

    fn params() -> Params {
        Params {
            k: vec![Vector3::new(0.3, -0.9, 0.2).normalize() * 1.01],
            b: vec![0.05],
            r: vec![Vector3::new(0.02, -0.01, 0.03)],
            g: vec![],
            c: vec![],
        }
    }

    #[test]
    fn prediction_matches_the_kinematics() {
        let p = params();
        let x = Nuisance::from_column_slice(&[0.1, 0.2, 9.8, 3.0, -2.0, 1.0, 0.5, -1.5, 2.5]);
        let t = accel_terms(&p, 0, &x, &centripetal_matrix(&rate(&x)));
        let a = transfer_to_point(&force(&x), &rate(&x), &angular_acceleration(&x), &p.r[0]);
        assert!((t.predicted - (p.k[0].dot(&a) + p.b[0])).abs() < 1e-12);
    }

    #[test]
    fn derivatives_match_differences() {
        let p = params();
        let x = Nuisance::from_column_slice(&[0.1, 0.2, 9.8, 3.0, -2.0, 1.0, 0.5, -1.5, 2.5]);
        let eval = |p: &Params, x: &Nuisance| {
            accel_terms(p, 0, x, &centripetal_matrix(&rate(x))).predicted
        };
        let t = accel_terms(&p, 0, &x, &centripetal_matrix(&rate(&x)));
        let h = 1e-6;
        for n in 0..9 {
            let mut xp = x;
            xp[n] += h;
            let mut xm = x;
            xm[n] -= h;
            let d = (eval(&p, &xp) - eval(&p, &xm)) / (2.0 * h);
            assert!(
                (d - t.by_nuisance[n]).abs() < 1e-6,
                "nuisance {n}: {d} vs {}",
                t.by_nuisance[n]
            );
        }
        let flat = p.to_flat();
        for n in 0..7 {
            let mut fp = flat.clone();
            fp[n] += h;
            let mut fm = flat.clone();
            fm[n] -= h;
            let d = (eval(&p.with_flat(&fp), &x) - eval(&p.with_flat(&fm), &x)) / (2.0 * h);
            assert!(
                (d - t.by_params[n]).abs() < 1e-6,
                "param {n}: {d} vs {}",
                t.by_params[n]
            );
        }
    }
}
