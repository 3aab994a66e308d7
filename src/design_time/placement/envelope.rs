//! Where the designed sensors may go: a box, a ball, one or two boards, or a finite list of
//! candidate sensors, placed in the body frame by a rotation and a centre.
//!
//! The placement works in the envelope's own frame, with positions measured from the
//! envelope's centre and divided by its radius R; the maps here take the optimiser's free
//! parameters to such positions, smoothly and onto the whole region (boundary included), so
//! that an optimum on the boundary is an ordinary stationary point.

use super::PlacementError;
use crate::array::{AccelArray, Accelerometer, Layout};
#[cfg(test)]
use crate::error::ParameterError;
use crate::error::Requirement;
use nalgebra::{Matrix3, Rotation3, Vector3};

/// The region of an [`Envelope`], in the envelope's own frame (origin at its centre).
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum Shape {
    /// The box `|x| ≤ hx, |y| ≤ hy, |z| ≤ hz` (m).
    Box {
        /// The half-extents `(hx, hy, hz)` (m), each finite and positive.
        half_extents: Vector3<f64>,
    },
    /// The ball `|p| ≤ radius` (m).
    Ball {
        /// The radius (m), finite and positive.
        radius: f64,
    },
    /// A board: the rectangle `|x| ≤ half_x, |y| ≤ half_y` in the plane `z = 0` (m).
    Board {
        /// Half-extent along x (m).
        half_x: f64,
        /// Half-extent along y (m).
        half_y: f64,
    },
    /// Two parallel boards: the rectangle `|x| ≤ half_x, |y| ≤ half_y` in the planes
    /// `z = ±separation/2` (m); each sensor goes on one of them.
    TwoBoards {
        /// Half-extent along x (m).
        half_x: f64,
        /// Half-extent along y (m).
        half_y: f64,
        /// Distance between the boards (m).
        separation: f64,
    },
    /// A finite list of candidate sensors (footprints): positions and sensing axes in the
    /// envelope's frame. The placement picks among them (with [`super::Axes::Set`] or
    /// [`super::Axes::Triads`] it picks among their positions instead, each with the set's
    /// axes or a triad).
    Candidates(Vec<Accelerometer>),
}

/// How to draw an envelope (body frame, m): what the CLI's orthographic views need.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum Outline {
    /// Straight edges, each a pair of end points (a box: 12, a board: 4, two boards: 8).
    Edges(Vec<[Vector3<f64>; 2]>),
    /// A ball: its silhouette in any orthographic view is the circle of this radius about the
    /// projected centre.
    Sphere {
        /// Centre (m).
        centre: Vector3<f64>,
        /// Radius (m).
        radius: f64,
    },
    /// Candidate positions.
    Points(Vec<Vector3<f64>>),
}

/// The region the designed sensors may occupy: a [`Shape`] in its own frame, turned by
/// `rotation` and moved to `centre` (both in the body frame): a point `q` of the shape is the
/// body position `centre + rotation · q`, and an axis `a` of the shape's frame (e.g. a board's
/// x) is the body axis `rotation · a`.
#[derive(Debug, Clone, PartialEq)]
pub struct Envelope {
    shape: Shape,
    rotation: Rotation3<f64>,
    centre: Vector3<f64>,
}

fn positive(field: &'static str, v: f64) -> Result<f64, PlacementError> {
    Ok(Requirement::Positive.check(field, v)?)
}

impl Envelope {
    fn of(shape: Shape) -> Self {
        Self {
            shape,
            rotation: Rotation3::identity(),
            centre: Vector3::zeros(),
        }
    }

    /// The box of half-extents `half_extents` (m, body frame) about the reference point: the
    /// centre to a face along each axis, half the side. `Vector3::new(0.05, 0.04, 0.03)` is a
    /// 10 × 8 × 6 cm box; its full sides would make a box twice as large, whose bound is four
    /// times lower (`docs/placement.md`).
    ///
    /// # Errors
    /// [`PlacementError::Parameter`] (`half_extents`, with the component) unless every
    /// half-extent is finite and positive (a flat box is a [`Envelope::board`]).
    pub fn cuboid(half_extents: Vector3<f64>) -> Result<Self, PlacementError> {
        Requirement::Positive.check_all("half_extents", half_extents.iter().copied())?;
        Ok(Self::of(Shape::Box { half_extents }))
    }

    /// The cube of half-side `half_side` (m) about the reference point.
    ///
    /// # Errors
    /// [`PlacementError::Parameter`] (`half_side`) unless it is finite and positive.
    pub fn cube(half_side: f64) -> Result<Self, PlacementError> {
        let h = positive("half_side", half_side)?;
        Self::cuboid(Vector3::repeat(h))
    }

    /// The ball of radius `radius` (m) about the reference point.
    ///
    /// # Errors
    /// [`PlacementError::Parameter`] (`radius`) unless it is finite and positive.
    pub fn ball(radius: f64) -> Result<Self, PlacementError> {
        Ok(Self::of(Shape::Ball {
            radius: positive("radius", radius)?,
        }))
    }

    /// A board: the rectangle `|x| ≤ half_x, |y| ≤ half_y` at `z = 0` (m).
    ///
    /// # Errors
    /// [`PlacementError::Parameter`] (`half_x`, `half_y`) unless finite and positive.
    pub fn board(half_x: f64, half_y: f64) -> Result<Self, PlacementError> {
        Ok(Self::of(Shape::Board {
            half_x: positive("half_x", half_x)?,
            half_y: positive("half_y", half_y)?,
        }))
    }

    /// Two boards: the rectangle `|x| ≤ half_x, |y| ≤ half_y` at `z = ±separation/2` (m).
    ///
    /// # Errors
    /// [`PlacementError::Parameter`] (`half_x`, `half_y`, `separation`) unless finite and
    /// positive.
    pub fn two_boards(half_x: f64, half_y: f64, separation: f64) -> Result<Self, PlacementError> {
        Ok(Self::of(Shape::TwoBoards {
            half_x: positive("half_x", half_x)?,
            half_y: positive("half_y", half_y)?,
            separation: positive("separation", separation)?,
        }))
    }

    /// A finite list of candidate sensors (positions and axes in the envelope's frame), e.g.
    /// the sensors of a layout file; their own noise stds, if any, are kept.
    ///
    /// # Errors
    /// [`PlacementError::Layout`] for an empty list or two candidates with the same position
    /// and axis.
    pub fn candidates(candidates: Vec<Accelerometer>) -> Result<Self, PlacementError> {
        candidates.validate()?;
        Ok(Self::of(Shape::Candidates(candidates)))
    }

    /// The sensors of `layout` as candidates (see [`Envelope::candidates`]).
    pub fn candidates_from(layout: &Layout) -> Self {
        Self::of(Shape::Candidates(layout.sensors().to_vec()))
    }

    /// The same envelope turned by `rotation` (applied after any rotation it had, about the
    /// body's reference point: the centre turns too).
    pub fn rotated(mut self, rotation: &Rotation3<f64>) -> Self {
        self.rotation = rotation * self.rotation;
        self.centre = rotation * self.centre;
        self
    }

    /// The same envelope with its centre at `centre` (m, body frame).
    ///
    /// # Errors
    /// [`PlacementError::Parameter`] (`centre`, with the component) for a non-finite
    /// component.
    pub fn with_centre(mut self, centre: Vector3<f64>) -> Result<Self, PlacementError> {
        Requirement::Finite.check_all("centre", centre.iter().copied())?;
        self.centre = centre;
        Ok(self)
    }

    /// The shape, in the envelope's frame.
    pub fn shape(&self) -> &Shape {
        &self.shape
    }

    /// The rotation from the envelope's frame to the body frame.
    pub fn rotation(&self) -> &Rotation3<f64> {
        &self.rotation
    }

    /// Where the envelope's origin is in the body frame (m).
    pub fn centre(&self) -> &Vector3<f64> {
        &self.centre
    }

    /// The point (envelope frame, m) about which [`Envelope::radius`] is measured: the origin
    /// of the envelope's frame, or for candidates the centre of their bounding box when that
    /// is closer to all of them.
    pub fn bound_centre(&self) -> Vector3<f64> {
        match &self.shape {
            Shape::Candidates(c) => {
                let (lo, hi) = bounding_box(c.iter().map(|s| *s.position()));
                let mid = (lo + hi) / 2.0;
                let about = |o: &Vector3<f64>| {
                    c.iter()
                        .map(|s| crate::numeric::norm3(&(s.position() - o)))
                        .fold(0.0, f64::max)
                };
                if about(&mid) < about(&Vector3::zeros()) {
                    mid
                } else {
                    Vector3::zeros()
                }
            }
            _ => Vector3::zeros(),
        }
    }

    /// The radius R of the information bound (m): the largest distance of a point of the
    /// envelope from its centre (the box's half-diagonal, the ball's radius, the board's
    /// half-diagonal; for candidates, from the point of [`Envelope::bound_centre`]). The ω̇
    /// covariance does not depend on the reference point (`docs/placement.md`), so the bound
    /// may measure distances from the envelope's centre rather than from the body's reference
    /// point.
    pub fn radius(&self) -> f64 {
        match &self.shape {
            Shape::Box { half_extents } => crate::numeric::norm3(half_extents),
            Shape::Ball { radius } => *radius,
            Shape::Board { half_x, half_y } => crate::numeric::norm([*half_x, *half_y]),
            Shape::TwoBoards {
                half_x,
                half_y,
                separation,
            } => crate::numeric::norm([*half_x, *half_y, separation / 2.0]),
            Shape::Candidates(c) => {
                let o = self.bound_centre();
                c.iter()
                    .map(|s| crate::numeric::norm3(&(s.position() - o)))
                    .fold(0.0, f64::max)
            }
        }
    }

    /// A body-frame position `p` (m) in the envelope's frame.
    pub fn to_local(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.rotation.inverse() * (p - self.centre)
    }

    /// An envelope-frame position `q` (m) in the body frame.
    pub fn to_body(&self, q: &Vector3<f64>) -> Vector3<f64> {
        self.centre + self.rotation * q
    }

    /// Whether the body-frame position `p` lies in the envelope, to `tol` times its radius
    /// (candidates: whether it is one of the candidate positions, to the same tolerance).
    pub fn contains(&self, p: &Vector3<f64>, tol: f64) -> bool {
        let q = self.to_local(p);
        let t = tol * self.radius();
        let in_rect = |hx: f64, hy: f64| q.x.abs() <= hx + t && q.y.abs() <= hy + t;
        match &self.shape {
            Shape::Box { half_extents } => (0..3).all(|k| q[k].abs() <= half_extents[k] + t),
            Shape::Ball { radius } => q.norm() <= radius + t,
            Shape::Board { half_x, half_y } => in_rect(*half_x, *half_y) && q.z.abs() <= t,
            Shape::TwoBoards {
                half_x,
                half_y,
                separation,
            } => in_rect(*half_x, *half_y) && (q.z.abs() - separation / 2.0).abs() <= t,
            Shape::Candidates(c) => c.iter().any(|s| (s.position() - q).norm() <= t),
        }
    }

    /// The envelope's outline in the body frame, for drawing.
    pub fn outline(&self) -> Outline {
        let body = |q: Vector3<f64>| self.to_body(&q);
        let rect = |hx: f64, hy: f64, z: f64| -> Vec<[Vector3<f64>; 2]> {
            let c = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)];
            (0..4)
                .map(|k| {
                    let (a, b) = (c[k], c[(k + 1) % 4]);
                    [
                        body(Vector3::new(a.0 * hx, a.1 * hy, z)),
                        body(Vector3::new(b.0 * hx, b.1 * hy, z)),
                    ]
                })
                .collect()
        };
        match &self.shape {
            Shape::Box { half_extents: h } => {
                let mut edges = Vec::with_capacity(12);
                for axis in 0..3 {
                    for s1 in [-1.0, 1.0] {
                        for s2 in [-1.0, 1.0] {
                            let (i, j) = ((axis + 1) % 3, (axis + 2) % 3);
                            let mut a = Vector3::zeros();
                            a[i] = s1 * h[i];
                            a[j] = s2 * h[j];
                            let mut b = a;
                            a[axis] = -h[axis];
                            b[axis] = h[axis];
                            edges.push([body(a), body(b)]);
                        }
                    }
                }
                Outline::Edges(edges)
            }
            Shape::Ball { radius } => Outline::Sphere {
                centre: self.centre,
                radius: *radius,
            },
            Shape::Board { half_x, half_y } => Outline::Edges(rect(*half_x, *half_y, 0.0)),
            Shape::TwoBoards {
                half_x,
                half_y,
                separation,
            } => {
                let mut e = rect(*half_x, *half_y, -separation / 2.0);
                e.extend(rect(*half_x, *half_y, separation / 2.0));
                Outline::Edges(e)
            }
            Shape::Candidates(c) => {
                Outline::Points(c.iter().map(|s| body(*s.position())).collect())
            }
        }
    }

    /// The smallest axis-aligned box (body frame, m) that holds the envelope, as
    /// `(min, max)` corners: the extent of the CLI's views.
    pub fn bounds(&self) -> (Vector3<f64>, Vector3<f64>) {
        match self.outline() {
            Outline::Edges(e) => bounding_box(e.iter().flat_map(|[a, b]| [*a, *b])),
            Outline::Sphere { centre, radius } => (
                centre - Vector3::repeat(radius),
                centre + Vector3::repeat(radius),
            ),
            Outline::Points(p) => bounding_box(p.into_iter()),
        }
    }

    /// The map from the optimiser's position parameters to scaled envelope-frame positions,
    /// `None` for candidates.
    pub(crate) fn position_map(&self) -> Option<PositionMap> {
        let r = self.radius();
        Some(match &self.shape {
            Shape::Box { half_extents } => PositionMap::Box {
                half: half_extents / r,
            },
            Shape::Ball { radius } => PositionMap::Ball { radius: radius / r },
            Shape::Board { half_x, half_y } => PositionMap::Planes {
                half_x: half_x / r,
                half_y: half_y / r,
                heights: vec![0.0],
            },
            Shape::TwoBoards {
                half_x,
                half_y,
                separation,
            } => PositionMap::Planes {
                half_x: half_x / r,
                half_y: half_y / r,
                heights: vec![-separation / 2.0 / r, separation / 2.0 / r],
            },
            Shape::Candidates(_) => return None,
        })
    }
}

fn bounding_box<I: Iterator<Item = Vector3<f64>>>(points: I) -> (Vector3<f64>, Vector3<f64>) {
    let mut lo = Vector3::repeat(f64::INFINITY);
    let mut hi = Vector3::repeat(f64::NEG_INFINITY);
    for p in points {
        lo = lo.inf(&p);
        hi = hi.sup(&p);
    }
    (lo, hi)
}

/// `sin(ρ)/ρ` and `(ρ cos ρ − sin ρ)/ρ³` (the radial factor of the ball map and its
/// derivative over ρ), by series near zero.
fn sinc_terms(rho: f64) -> (f64, f64) {
    if rho < 1e-4 {
        let r2 = rho * rho;
        (1.0 - r2 / 6.0, -1.0 / 3.0 + r2 / 30.0)
    } else {
        let (s, c) = rho.sin_cos();
        (s / rho, (rho * c - s) / (rho * rho * rho))
    }
}

/// Positions of a continuous envelope as smooth functions of unconstrained parameters, in
/// units of the envelope's radius, each onto the whole region with a stationary point on the
/// boundary: `h sin z` per coordinate of a box or a board, `r sin(|z|) z/|z|` in a ball.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum PositionMap {
    /// Half-extents over R.
    Box { half: Vector3<f64> },
    /// Radius over R (1).
    Ball { radius: f64 },
    /// Rectangles at the given heights (over R), one plane per board.
    Planes {
        half_x: f64,
        half_y: f64,
        heights: Vec<f64>,
    },
}

impl PositionMap {
    /// Number of parameters of one position.
    pub(crate) fn dim(&self) -> usize {
        match self {
            PositionMap::Box { .. } | PositionMap::Ball { .. } => 3,
            PositionMap::Planes { .. } => 2,
        }
    }

    /// Number of planes a position can be on (1 but for two boards).
    pub(crate) fn planes(&self) -> usize {
        match self {
            PositionMap::Planes { heights, .. } => heights.len(),
            _ => 1,
        }
    }

    /// The position of parameters `z` (on plane `plane`) and its Jacobian `∂p/∂z` (columns
    /// beyond [`PositionMap::dim`] are zero).
    pub(crate) fn eval(&self, z: &[f64], plane: usize) -> (Vector3<f64>, Matrix3<f64>) {
        match self {
            PositionMap::Box { half } => {
                let mut p = Vector3::zeros();
                let mut j = Matrix3::zeros();
                for k in 0..3 {
                    let (s, c) = z[k].sin_cos();
                    p[k] = half[k] * s;
                    j[(k, k)] = half[k] * c;
                }
                (p, j)
            }
            PositionMap::Ball { radius } => {
                let v = Vector3::new(z[0], z[1], z[2]);
                let (f, g) = sinc_terms(v.norm());
                (
                    v * (f * radius),
                    (Matrix3::identity() * f + v * v.transpose() * g) * *radius,
                )
            }
            PositionMap::Planes {
                half_x,
                half_y,
                heights,
            } => {
                let (sx, cx) = z[0].sin_cos();
                let (sy, cy) = z[1].sin_cos();
                let mut j = Matrix3::zeros();
                j[(0, 0)] = half_x * cx;
                j[(1, 1)] = half_y * cy;
                (Vector3::new(half_x * sx, half_y * sy, heights[plane]), j)
            }
        }
    }

    /// The region's vertices (scaled), with their planes: a box's 8 corners, a board's 4 (on
    /// each board); none for a ball.
    pub(crate) fn vertices(&self) -> Vec<(Vector3<f64>, usize)> {
        let mut out = Vec::new();
        let signs = [-1.0, 1.0];
        match self {
            PositionMap::Box { half } => {
                for a in signs {
                    for b in signs {
                        for c in signs {
                            out.push((Vector3::new(a * half.x, b * half.y, c * half.z), 0));
                        }
                    }
                }
            }
            PositionMap::Ball { .. } => {}
            PositionMap::Planes {
                half_x,
                half_y,
                heights,
            } => {
                for (plane, &h) in heights.iter().enumerate() {
                    for a in signs {
                        for b in signs {
                            out.push((Vector3::new(a * half_x, b * half_y, h), plane));
                        }
                    }
                }
            }
        }
        out
    }

    /// A position on the region's boundary drawn at random (uniform in the region, pushed out
    /// to the boundary from the centre for a ball), with its plane.
    pub(crate) fn sample_boundary(
        &self,
        rng: &mut super::rng::SplitMix64,
    ) -> (Vector3<f64>, usize) {
        match self {
            PositionMap::Ball { radius } => (rng.unit_vector() * *radius, 0),
            _ => {
                let (z, plane) = self.sample(rng);
                (self.eval(&z, plane).0, plane)
            }
        }
    }

    /// Parameters (and plane) of a scaled position `p`, `None` when it is outside the region
    /// (beyond rounding).
    pub(crate) fn invert(&self, p: &Vector3<f64>) -> Option<([f64; 3], usize)> {
        let asin = |x: f64, h: f64| -> Option<f64> {
            let t = x / h;
            if t.abs() > 1.0 + 1e-12 {
                None
            } else {
                Some(t.clamp(-1.0, 1.0).asin())
            }
        };
        match self {
            PositionMap::Box { half } => Some((
                [asin(p.x, half.x)?, asin(p.y, half.y)?, asin(p.z, half.z)?],
                0,
            )),
            PositionMap::Ball { radius } => {
                let n = p.norm();
                if n == 0.0 {
                    return Some(([0.0; 3], 0));
                }
                let rho = asin(n, *radius)?;
                let v = p * (rho / n);
                Some(([v.x, v.y, v.z], 0))
            }
            PositionMap::Planes {
                half_x,
                half_y,
                heights,
            } => {
                let plane = heights
                    .iter()
                    .position(|h| (p.z - h).abs() <= 1e-12 * (1.0 + h.abs()))?;
                Some(([asin(p.x, *half_x)?, asin(p.y, *half_y)?, 0.0], plane))
            }
        }
    }

    /// Parameters of a position drawn uniformly from the region, and its plane.
    pub(crate) fn sample(&self, rng: &mut super::rng::SplitMix64) -> ([f64; 3], usize) {
        match self {
            PositionMap::Box { half } => {
                let p = Vector3::from_fn(|k, _| half[k] * rng.range(-1.0, 1.0));
                self.invert(&p).expect("inside by construction")
            }
            PositionMap::Ball { radius } => {
                let p = rng.in_unit_ball() * *radius;
                self.invert(&p).expect("inside by construction")
            }
            PositionMap::Planes {
                half_x,
                half_y,
                heights,
            } => {
                let plane = rng.below(heights.len());
                let p = Vector3::new(
                    half_x * rng.range(-1.0, 1.0),
                    half_y * rng.range(-1.0, 1.0),
                    heights[plane],
                );
                self.invert(&p).expect("inside by construction")
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::placement::rng::SplitMix64;

    #[test]
    fn maps_cover_the_region_and_have_the_right_jacobian() {
        let maps = [
            PositionMap::Box {
                half: Vector3::new(0.3, 0.5, 0.8),
            },
            PositionMap::Ball { radius: 1.0 },
            PositionMap::Planes {
                half_x: 0.6,
                half_y: 0.8,
                heights: vec![-0.1, 0.1],
            },
        ];
        let mut rng = SplitMix64::new(3);
        for m in &maps {
            for _ in 0..50 {
                let (z, plane) = m.sample(&mut rng);
                let (p, j) = m.eval(&z, plane);
                let (z2, plane2) = m.invert(&p).unwrap();
                assert_eq!(plane, plane2);
                assert!((m.eval(&z2, plane2).0 - p).norm() < 1e-12);
                let h = 1e-6;
                for k in 0..m.dim() {
                    let (mut zp, mut zm) = (z, z);
                    zp[k] += h;
                    zm[k] -= h;
                    let d = (m.eval(&zp, plane).0 - m.eval(&zm, plane).0) / (2.0 * h);
                    assert!((d - j.column(k)).norm() < 1e-8, "{m:?} {k}");
                }
            }
        }
        // the ball map never leaves the ball and is smooth through the origin
        let b = PositionMap::Ball { radius: 1.0 };
        for t in [0.0, 1e-9, 1.0, 1.5, 2.5, 3.1, 7.0] {
            assert!(b.eval(&[t, 0.3 * t, 0.0], 0).0.norm() <= 1.0 + 1e-15);
        }
    }

    #[test]
    fn radius_outline_and_containment() {
        let e = Envelope::cuboid(Vector3::new(0.1, 0.2, 0.2)).unwrap();
        assert!((e.radius() - 0.3).abs() < 1e-15);
        let Outline::Edges(edges) = e.outline() else {
            panic!()
        };
        assert_eq!(edges.len(), 12);
        for [a, b] in &edges {
            assert!((a - b).norm() > 0.19);
            assert!(e.contains(a, 1e-12) && e.contains(b, 1e-12));
        }
        let r = Rotation3::from_euler_angles(0.3, -0.2, 1.1);
        let turned = Envelope::board(0.03, 0.04)
            .unwrap()
            .with_centre(Vector3::new(0.0, 0.0, 0.01))
            .unwrap()
            .rotated(&r);
        assert!((turned.radius() - 0.05).abs() < 1e-15);
        let corner = r * Vector3::new(0.03, -0.04, 0.01);
        assert!(turned.contains(&corner, 1e-9));
        assert!(!turned.contains(&(corner * 1.01), 1e-9));
        let (lo, hi) = turned.bounds();
        assert!(
            corner
                .iter()
                .zip(lo.iter().zip(hi.iter()))
                .all(|(c, (l, h))| l <= c && c <= h)
        );
        assert!(matches!(
            Envelope::ball(-1.0),
            Err(PlacementError::Parameter(ParameterError {
                field: "radius",
                ..
            }))
        ));
        assert!(matches!(
            Envelope::cuboid(Vector3::new(0.1, 0.0, 0.1)),
            Err(PlacementError::Parameter(ParameterError {
                field: "half_extents",
                component: Some(1),
                ..
            }))
        ));
        assert!(Envelope::candidates(vec![]).is_err());
    }
}
