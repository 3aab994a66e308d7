//! The calibration parameters θ and their flat layout.
//!
//! Accelerometer `i` reads `y_i = k_iᵀ a(r_i) + b_i`, with the gain vector `k_i = s_i u_i`
//! (scale times unit axis), the bias `b_i` and the position `r_i`; gyro triad `j` reads
//! `g_j = G_j ω + c_j` (`docs/calibration.md` §1). In the flat vector, accelerometer `i`
//! holds seven entries from `7 i` (`k` x, y, z, `b`, `r` x, y, z) and gyro `j` twelve from
//! `7 N + 12 j` (`G` row by row, then `c`).

use nalgebra::{Matrix3, Vector3};

/// Entries per accelerometer in the flat vector.
pub(crate) const PER_ACCEL: usize = 7;
/// Entries per gyro triad in the flat vector.
pub(crate) const PER_GYRO: usize = 12;

/// The calibration parameters of an array.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Params {
    /// Gain vectors `k_i = s_i u_i`.
    pub k: Vec<Vector3<f64>>,
    /// Biases `b_i` (m/s²).
    pub b: Vec<f64>,
    /// Positions `r_i` (m).
    pub r: Vec<Vector3<f64>>,
    /// Gyro gains `G_j`: reading = `G_j ω + c_j`.
    pub g: Vec<Matrix3<f64>>,
    /// Gyro biases `c_j` (rad/s).
    pub c: Vec<Vector3<f64>>,
}

impl Params {
    /// Number of accelerometers.
    pub fn accels(&self) -> usize {
        self.k.len()
    }

    /// Number of gyro triads.
    pub fn gyros(&self) -> usize {
        self.g.len()
    }

    /// Length of the flat vector.
    pub fn dim(&self) -> usize {
        PER_ACCEL * self.accels() + PER_GYRO * self.gyros()
    }

    /// First flat index of accelerometer `i`.
    pub fn accel_base(i: usize) -> usize {
        PER_ACCEL * i
    }

    /// First flat index of gyro `j`, for an array of `accels` accelerometers.
    pub fn gyro_base(accels: usize, j: usize) -> usize {
        PER_ACCEL * accels + PER_GYRO * j
    }

    /// The parameters as one flat vector.
    pub fn to_flat(&self) -> Vec<f64> {
        let mut v = Vec::with_capacity(self.dim());
        for i in 0..self.accels() {
            v.extend(self.k[i].iter());
            v.push(self.b[i]);
            v.extend(self.r[i].iter());
        }
        for j in 0..self.gyros() {
            for row in 0..3 {
                for col in 0..3 {
                    v.push(self.g[j][(row, col)]);
                }
            }
            v.extend(self.c[j].iter());
        }
        v
    }

    /// Parameters of the same shape as `self` with the values of a flat vector.
    pub fn with_flat(&self, v: &[f64]) -> Self {
        let n = self.accels();
        let mut out = self.clone();
        for i in 0..n {
            let o = Self::accel_base(i);
            out.k[i] = Vector3::new(v[o], v[o + 1], v[o + 2]);
            out.b[i] = v[o + 3];
            out.r[i] = Vector3::new(v[o + 4], v[o + 5], v[o + 6]);
        }
        for j in 0..self.gyros() {
            let o = Self::gyro_base(n, j);
            out.g[j] = Matrix3::from_row_slice(&v[o..o + 9]);
            out.c[j] = Vector3::new(v[o + 9], v[o + 10], v[o + 11]);
        }
        out
    }

    /// `self + step` (flat).
    pub fn stepped(&self, step: &[f64]) -> Self {
        let mut v = self.to_flat();
        for (x, d) in v.iter_mut().zip(step) {
            *x += d;
        }
        self.with_flat(&v)
    }

    /// The same body described in a frame rotated by `q` (vectors `x ↦ q x`): gains and
    /// positions turn, gyro gains become `G qᵀ` so that the readings stay the same.
    pub fn rotated(&self, q: &Matrix3<f64>) -> Self {
        Self {
            k: self.k.iter().map(|k| q * k).collect(),
            b: self.b.clone(),
            r: self.r.iter().map(|r| q * r).collect(),
            g: self.g.iter().map(|g| g * q.transpose()).collect(),
            c: self.c.clone(),
        }
    }

    /// The scale gauge: positions times `λ²`, gyro gains times `λ` (rates then read `ω/λ`,
    /// angular accelerations `ω̇/λ²`, and every reading is unchanged).
    pub fn scaled(&self, lambda: f64) -> Self {
        Self {
            r: self.r.iter().map(|r| r * (lambda * lambda)).collect(),
            g: self.g.iter().map(|g| g * lambda).collect(),
            ..self.clone()
        }
    }

    /// Every position moved by `t`.
    pub fn translated(&self, t: &Vector3<f64>) -> Self {
        Self {
            r: self.r.iter().map(|r| r + t).collect(),
            ..self.clone()
        }
    }

    /// The centroid of the positions.
    pub fn centroid(&self) -> Vector3<f64> {
        self.r.iter().fold(Vector3::zeros(), |s, r| s + r) / self.accels() as f64
    }

    /// The gyro gain scale `exp(mean_j log |det G_j| / 3)` (1 for no gyros).
    pub fn gyro_scale(&self) -> f64 {
        if self.g.is_empty() {
            return 1.0;
        }
        let mean = self
            .g
            .iter()
            .map(|g| g.determinant().abs().ln() / 3.0)
            .sum::<f64>()
            / self.gyros() as f64;
        mean.exp()
    }

    /// The root-mean-square distance of the positions from their centroid (m).
    pub fn spread(&self) -> f64 {
        let c = self.centroid();
        (self.r.iter().map(|r| (r - c).norm_squared()).sum::<f64>() / self.accels() as f64).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Params {
        Params {
            k: vec![Vector3::new(1.0, 0.01, -0.02), Vector3::new(0.0, 0.99, 0.0)],
            b: vec![0.1, -0.2],
            r: vec![
                Vector3::new(0.01, 0.02, 0.03),
                Vector3::new(-0.01, 0.0, 0.002),
            ],
            g: vec![Matrix3::new(1.0, 0.1, 0.2, 0.3, 1.1, 0.4, 0.5, 0.6, 0.9)],
            c: vec![Vector3::new(0.01, 0.02, 0.03)],
        }
    }

    #[test]
    fn flat_round_trip_and_indices() {
        let p = sample();
        let v = p.to_flat();
        assert_eq!(v.len(), p.dim());
        assert_eq!(v.len(), 2 * 7 + 12);
        assert_eq!(p.with_flat(&v), p);
        assert_eq!(v[Params::accel_base(1) + 3], -0.2);
        assert_eq!(v[Params::gyro_base(2, 0) + 3], 0.3); // G row 1, column 0
        assert_eq!(v[Params::gyro_base(2, 0) + 11], 0.03);
    }

    #[test]
    fn gauge_maps_keep_their_invariants() {
        let p = sample();
        let s = p.scaled(1.1);
        assert!((s.gyro_scale() / p.gyro_scale() - 1.1).abs() < 1e-12);
        assert!((s.spread() / p.spread() - 1.21).abs() < 1e-12);
        let t = p.translated(&Vector3::new(1.0, 2.0, 3.0));
        assert!((t.spread() - p.spread()).abs() < 1e-15);
    }
}
