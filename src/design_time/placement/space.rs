//! The search space of a continuous envelope: the free units (single sensors or triads),
//! their parameters, and the chain rule from the criterion's row gradients to them.
//!
//! A unit's parameters are its position parameters ([`PositionMap`]) followed, when any axis
//! is allowed, by an unnormalised axis `a` (`u = a/|a|`). Discrete choices (an axis from a
//! set, a board of two) are kept beside the continuous parameters in a [`Point`].

use super::envelope::PositionMap;
use super::objective::{Gradient, Row};
use super::rng::SplitMix64;
use nalgebra::{Matrix3, SMatrix, Vector3};

/// How the axes of the free units may point (envelope frame).
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum AxisFreedom {
    /// Any unit vector.
    Any,
    /// One of these unit axes.
    Set(Vec<Vector3<f64>>),
    /// A triad along the envelope's x, y, z.
    Triad,
}

/// The free units of a continuous envelope, after the fixed rows.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Space {
    pub map: PositionMap,
    pub axes: AxisFreedom,
    pub units: usize,
    pub fixed: Vec<Row>,
    /// The weight of every free row.
    pub weight: f64,
}

/// A point of the search space.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Point {
    /// Continuous parameters, unit after unit.
    pub x: Vec<f64>,
    /// Axis index in the set, per unit ([`AxisFreedom::Set`]; 0 otherwise).
    pub choice: Vec<usize>,
    /// Board, per unit (0 but for two boards).
    pub plane: Vec<usize>,
}

/// How one free row depends on its unit's parameters.
#[derive(Debug, Clone, Copy)]
pub(crate) struct RowJacobian {
    /// First parameter of the unit.
    pub offset: usize,
    /// `∂p/∂z` (3 × position parameters, padded with zeros).
    pub dp: Matrix3<f64>,
    /// `∂u/∂a` (3 × 3), [`AxisFreedom::Any`] only.
    pub du: Option<Matrix3<f64>>,
}

const TRIAD: [Vector3<f64>; 3] = [
    Vector3::new(1.0, 0.0, 0.0),
    Vector3::new(0.0, 1.0, 0.0),
    Vector3::new(0.0, 0.0, 1.0),
];

impl Space {
    /// Parameters per unit.
    pub(crate) fn unit_params(&self) -> usize {
        self.map.dim() + usize::from(self.axes == AxisFreedom::Any) * 3
    }

    /// Rows per unit (3 for a triad).
    pub(crate) fn rows_per_unit(&self) -> usize {
        if self.axes == AxisFreedom::Triad {
            3
        } else {
            1
        }
    }

    /// Number of rows, fixed and free.
    pub(crate) fn n_rows(&self) -> usize {
        self.fixed.len() + self.units * self.rows_per_unit()
    }

    /// Number of discrete alternatives of one unit (axes × boards).
    pub(crate) fn alternatives(&self) -> usize {
        let axes = match &self.axes {
            AxisFreedom::Set(s) => s.len(),
            _ => 1,
        };
        axes * self.map.planes()
    }

    /// The rows of `pt` (fixed first) and, with `jac`, the Jacobian of every free row.
    pub(crate) fn rows_with(&self, pt: &Point, mut jac: Option<&mut Vec<RowJacobian>>) -> Vec<Row> {
        let mut rows = self.fixed.clone();
        rows.reserve(self.units * self.rows_per_unit());
        if let Some(j) = jac.as_deref_mut() {
            j.clear();
        }
        let (d, m) = (self.map.dim(), self.unit_params());
        for k in 0..self.units {
            let off = k * m;
            let (p, dp) = self.map.eval(&pt.x[off..off + d], pt.plane[k]);
            match &self.axes {
                AxisFreedom::Any => {
                    let a = Vector3::new(pt.x[off + d], pt.x[off + d + 1], pt.x[off + d + 2]);
                    let n = a.norm();
                    let u = a / n;
                    rows.push(Row {
                        u,
                        p,
                        w: self.weight,
                    });
                    if let Some(j) = jac.as_deref_mut() {
                        j.push(RowJacobian {
                            offset: off,
                            dp,
                            du: Some((Matrix3::identity() - u * u.transpose()) / n),
                        });
                    }
                }
                AxisFreedom::Set(set) => {
                    rows.push(Row {
                        u: set[pt.choice[k]],
                        p,
                        w: self.weight,
                    });
                    if let Some(j) = jac.as_deref_mut() {
                        j.push(RowJacobian {
                            offset: off,
                            dp,
                            du: None,
                        });
                    }
                }
                AxisFreedom::Triad => {
                    for u in TRIAD {
                        rows.push(Row {
                            u,
                            p,
                            w: self.weight,
                        });
                        if let Some(j) = jac.as_deref_mut() {
                            j.push(RowJacobian {
                                offset: off,
                                dp,
                                du: None,
                            });
                        }
                    }
                }
            }
        }
        rows
    }

    /// The rows of `pt`, fixed first.
    pub(crate) fn rows(&self, pt: &Point) -> Vec<Row> {
        self.rows_with(pt, None)
    }

    /// `∂v/∂x` from the row gradient `grad` (Jacobians from [`Space::rows_with`]).
    pub(crate) fn chain(&self, jac: &[RowJacobian], grad: &Gradient, out: &mut [f64]) {
        out.iter_mut().for_each(|v| *v = 0.0);
        let d = self.map.dim();
        let nf = self.fixed.len();
        for (r, j) in jac.iter().enumerate() {
            let gp = j.dp.transpose() * grad.p[nf + r];
            for k in 0..d {
                out[j.offset + k] += gp[k];
            }
            if let Some(du) = &j.du {
                let gu = du.transpose() * grad.u[nf + r];
                for k in 0..3 {
                    out[j.offset + d + k] += gu[k];
                }
            }
        }
    }

    /// `∂(row i's nuisance)/∂(its unit's parameters)`, 9 × unit parameters, for the free
    /// row with Jacobian `j`.
    pub(crate) fn nuisance_jacobian(&self, row: &Row, j: &RowJacobian) -> SMatrix<f64, 9, 6> {
        let (nu, np) = row.nuisance_jacobians();
        let d = self.map.dim();
        let mut out = SMatrix::<f64, 9, 6>::zeros();
        let a = np * j.dp;
        for k in 0..d {
            out.set_column(k, &a.column(k));
        }
        if let Some(du) = &j.du {
            let b = nu * du;
            for k in 0..3 {
                out.set_column(d + k, &b.column(k));
            }
        }
        out
    }

    /// A point drawn uniformly: positions uniform in the region, axes uniform on the sphere
    /// or in the set, boards at random.
    pub(crate) fn random_point(&self, rng: &mut SplitMix64) -> Point {
        let m = self.unit_params();
        let mut pt = Point {
            x: vec![0.0; self.units * m],
            choice: vec![0; self.units],
            plane: vec![0; self.units],
        };
        for k in 0..self.units {
            let (z, plane) = self.map.sample(rng);
            let off = k * m;
            pt.x[off..off + self.map.dim()].copy_from_slice(&z[..self.map.dim()]);
            pt.plane[k] = plane;
            match &self.axes {
                AxisFreedom::Any => {
                    let u = rng.unit_vector();
                    pt.x[off + self.map.dim()..off + m].copy_from_slice(u.as_slice());
                }
                AxisFreedom::Set(s) => pt.choice[k] = rng.below(s.len()),
                AxisFreedom::Triad => {}
            }
        }
        pt
    }

    /// Rescale every free axis parameter to unit length (the criterion does not depend on
    /// it).
    pub(crate) fn normalize(&self, pt: &mut Point) {
        if self.axes != AxisFreedom::Any {
            return;
        }
        let (d, m) = (self.map.dim(), self.unit_params());
        for k in 0..self.units {
            let a = &mut pt.x[k * m + d..k * m + m];
            let n = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
            if n > 0.0 {
                a.iter_mut().for_each(|v| *v /= n);
            }
        }
    }

    /// Set the discrete alternative `alt` (of [`Space::alternatives`]) of unit `k`.
    pub(crate) fn set_alternative(&self, pt: &mut Point, k: usize, alt: usize) {
        let planes = self.map.planes();
        pt.plane[k] = alt % planes;
        pt.choice[k] = alt / planes;
    }

    /// The discrete alternative of unit `k`.
    pub(crate) fn alternative(&self, pt: &Point, k: usize) -> usize {
        pt.choice[k] * self.map.planes() + pt.plane[k]
    }
}

/// Whether two rows are the same sensor (position to `1e-12` of R, axis to `1e-9` up to
/// sign), which a [`crate::array::Layout`] rejects.
pub(crate) fn same_sensor(a: &Row, b: &Row) -> bool {
    (a.p - b.p).amax() <= 1e-12 && ((a.u - b.u).amax() <= 1e-9 || (a.u + b.u).amax() <= 1e-9)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::placement::objective::{FusedSpec, Kind, Nuisance, Spec, Stage, evaluate};
    use crate::solve::Mode;

    fn spaces() -> Vec<Space> {
        let fixed = vec![Row {
            u: Vector3::new(0.0, 0.6, 0.8),
            p: Vector3::new(0.2, -0.1, 0.3),
            w: 0.5,
        }];
        vec![
            Space {
                map: PositionMap::Box {
                    half: Vector3::new(0.5, 0.6, 0.62),
                },
                axes: AxisFreedom::Any,
                units: 12,
                fixed: fixed.clone(),
                weight: 1.0,
            },
            Space {
                map: PositionMap::Ball { radius: 1.0 },
                axes: AxisFreedom::Triad,
                units: 4,
                fixed: vec![],
                weight: 1.0,
            },
            Space {
                map: PositionMap::Planes {
                    half_x: 0.6,
                    half_y: 0.5,
                    heights: vec![-0.3, 0.3],
                },
                axes: AxisFreedom::Set(vec![Vector3::x(), Vector3::y(), Vector3::z()]),
                units: 13,
                fixed,
                weight: 0.8,
            },
        ]
    }

    /// The analytic gradient of the criterion through the parametrisation agrees with
    /// central differences, in both modes, for every criterion and smoothing.
    #[test]
    fn chained_gradient_matches_finite_differences() {
        let mut rng = SplitMix64::new(11);
        for space in spaces() {
            let n = space.n_rows();
            // fused at 7 rad/s (scaled units: |p| ≤ 1) with a gyro prior of the size of the
            // array's information about ω
            let fused = FusedSpec {
                rate: Vector3::new(3.0, -2.0, 6.0),
                prior: Matrix3::new(40.0, 3.0, 0.0, 3.0, 25.0, -2.0, 0.0, -2.0, 60.0),
            };
            for (mode, fused) in [
                (Mode::GyroAided, None),
                (Mode::GyroFree, None),
                (Mode::GyroAided, Some(fused)),
            ] {
                for kind in [Kind::A, Kind::D, Kind::E, Kind::Weighted] {
                    for (stage, cases) in [
                        (
                            Stage {
                                nuisance: Nuisance::Regularized(3.0),
                                e_power: 6.0,
                                robust_power: 1.0,
                            },
                            vec![(0..n).collect::<Vec<_>>()],
                        ),
                        (
                            Stage {
                                nuisance: Nuisance::Exact(1e-9),
                                e_power: 20.0,
                                robust_power: 9.0,
                            },
                            (0..3)
                                .map(|r| (0..n).filter(|&i| i != r).collect())
                                .collect(),
                        ),
                    ] {
                        let spec = Spec {
                            mode,
                            kind,
                            wdot_weight: Matrix3::new(2.0, 0.3, 0.0, 0.3, 1.0, 0.1, 0.0, 0.1, 0.5),
                            force_weight: if mode == Mode::GyroAided { 0.7 } else { 0.0 },
                            omega_weight: if fused.is_some() {
                                Matrix3::new(0.5, 0.1, 0.0, 0.1, 0.2, 0.0, 0.0, 0.0, 0.9)
                            } else {
                                Matrix3::zeros()
                            },
                            fused,
                            cases,
                        };
                        let pt = space.random_point(&mut rng);
                        let mut jac = Vec::new();
                        let rows = space.rows_with(&pt, Some(&mut jac));
                        let mut g = Gradient::zeros(n);
                        let Some(v) = evaluate(&rows, &spec, &stage, Some(&mut g)) else {
                            continue;
                        };
                        let mut gx = vec![0.0; pt.x.len()];
                        space.chain(&jac, &g, &mut gx);
                        let h = 1e-6;
                        for (k, &analytic) in gx.iter().enumerate() {
                            let (mut a, mut b) = (pt.clone(), pt.clone());
                            a.x[k] += h;
                            b.x[k] -= h;
                            let fa = evaluate(&space.rows(&a), &spec, &stage, None).unwrap();
                            let fb = evaluate(&space.rows(&b), &spec, &stage, None).unwrap();
                            let fd = (fa - fb) / (2.0 * h);
                            assert!(
                                (fd - analytic).abs() <= 1e-6 * v.abs().max(1.0) + 1e-5 * fd.abs(),
                                "{mode} fused {} {kind:?} {stage:?} param {k}: fd {fd} analytic {analytic}",
                                fused.is_some()
                            );
                        }
                    }
                }
            }
        }
    }
}
