//! Collision geometry: car footprints and obstacles, on parry2d-f64.
//!
//! The monitor's collision checks and the planner's validity checker both go through here, so
//! the same question gets the same answer everywhere.
//!
//! - A [`Footprint`] is built once per car from its [`VehicleParams`]: a rectangle `length` by
//!   `width` whose centre lies [`VehicleParams::footprint_offset`] ahead of the rear axle.
//!   [`Footprint::at`] places it at a rear-axle pose and gives a [`PlacedFootprint`], a small
//!   `Copy` value.
//! - An [`ObstacleGeometry`] is built once per [`Obstacle`]: a ball, a cuboid, a convex polygon,
//!   or for a concave polygon a compound of convex parts (ear-clipping triangulation merged by
//!   Hertel-Mehlhorn, so the parts cover the polygon exactly). Moving obstacles are translated
//!   by `velocity * t`; queries take the time `t`.
//!
//! Conventions: shapes that touch (distance 0) intersect. `distance` is 0 for intersecting
//! shapes (it is a separation, not a penetration depth). Every query first rejects pairs whose
//! bounding discs are apart, so far-away pairs cost a few multiplications. A query on
//! non-finite poses answers conservatively (intersecting, distance 0), as does the unreachable
//! case of parry not supporting a shape pair.
//!
//! ```
//! use scenarios::geometry::Footprint;
//! use vehicle::VehicleParams;
//!
//! let car = Footprint::new(&VehicleParams::default()); // 3.0 x 1.6, rear overhang 0.5
//! let a = car.at(0.0, 0.0, 0.0); // covers x in [-0.5, 2.5], y in [-0.8, 0.8]
//! let b = car.at(3.5, 0.0, 0.0); // covers x in [3.0, 6.0]
//! assert!(!a.intersects(&b));
//! assert!((a.distance(&b) - 0.5).abs() < 1e-9);
//! ```

pub(crate) mod polygon;

use parry2d_f64::math::{Pose, Rot2, Vector};
use parry2d_f64::query;
use parry2d_f64::shape::{Ball, ConvexPolygon, Cuboid, Shape, SharedShape};
use parry2d_f64::transformation::hertel_mehlhorn;
use vehicle::VehicleParams;

use crate::model::{Bounds, Obstacle, ObstacleShape};

pub use polygon::centroid;

/// The shape of one car, ready to be placed at poses.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Footprint {
    cuboid: Cuboid,
    offset: f64,
    radius: f64,
}

impl Footprint {
    /// The footprint of a car with these parameters.
    pub fn new(p: &VehicleParams) -> Self {
        let hx = finite_or_zero(p.length).max(0.0) / 2.0;
        let hy = finite_or_zero(p.width).max(0.0) / 2.0;
        Self {
            cuboid: Cuboid::new(Vector::new(hx, hy)),
            offset: finite_or_zero(p.footprint_offset()),
            radius: hx.hypot(hy),
        }
    }

    /// The footprint of a car whose rear-axle centre is at `(x, y)` with heading `theta`.
    pub fn at(&self, x: f64, y: f64, theta: f64) -> PlacedFootprint {
        let (s, c) = theta.sin_cos();
        let center = Vector::new(x + self.offset * c, y + self.offset * s);
        PlacedFootprint {
            pose: Pose::from_parts(center, Rot2::from_cos_sin_unchecked(c, s)),
            cuboid: self.cuboid,
            radius: self.radius,
        }
    }

    /// This footprint grown by `margin` (m, >= 0; anything else is 0) on every side, about the
    /// same centre: a rectangle that covers every point within `margin` of it.
    pub fn grown(&self, margin: f64) -> Self {
        let m = if margin.is_finite() {
            margin.max(0.0)
        } else {
            0.0
        };
        let (hx, hy) = (
            self.cuboid.half_extents.x + m,
            self.cuboid.half_extents.y + m,
        );
        Self {
            cuboid: Cuboid::new(Vector::new(hx, hy)),
            offset: self.offset,
            radius: hx.hypot(hy),
        }
    }

    /// Half the length and half the width.
    pub fn half_extents(&self) -> [f64; 2] {
        [self.cuboid.half_extents.x, self.cuboid.half_extents.y]
    }

    /// Distance from the rear axle to the footprint's centre, along the heading.
    pub fn offset(&self) -> f64 {
        self.offset
    }

    /// Radius of the disc about the footprint's centre that covers it.
    pub fn bounding_radius(&self) -> f64 {
        self.radius
    }
}

/// A footprint at a pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlacedFootprint {
    pose: Pose,
    cuboid: Cuboid,
    radius: f64,
}

impl PlacedFootprint {
    /// The rectangle's centre (not the rear axle).
    pub fn center(&self) -> [f64; 2] {
        [self.pose.translation.x, self.pose.translation.y]
    }

    /// The heading, radians in (-pi, pi].
    pub fn heading(&self) -> f64 {
        self.pose.rotation.angle()
    }

    /// Radius of the disc about [`PlacedFootprint::center`] that covers it.
    pub fn bounding_radius(&self) -> f64 {
        self.radius
    }

    fn is_finite(&self) -> bool {
        self.pose.translation.is_finite() && self.pose.rotation.is_finite()
    }

    /// The four corners, counter-clockwise from the rear right one.
    pub fn corners(&self) -> [[f64; 2]; 4] {
        let h = self.cuboid.half_extents;
        [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)].map(|(sx, sy)| {
            let p = self.pose.transform_point(Vector::new(sx * h.x, sy * h.y));
            [p.x, p.y]
        })
    }

    /// Whether the two footprints overlap or touch.
    pub fn intersects(&self, other: &PlacedFootprint) -> bool {
        if !(self.is_finite() && other.is_finite()) {
            return true;
        }
        if discs_apart(self.center(), self.radius, other.center(), other.radius) {
            return false;
        }
        match query::intersection_test(&self.pose, &self.cuboid, &other.pose, &other.cuboid) {
            Ok(r) => r.intersecting,
            Err(_) => true,
        }
    }

    /// The gap between the two footprints; 0 when they overlap or touch.
    pub fn distance(&self, other: &PlacedFootprint) -> f64 {
        if !(self.is_finite() && other.is_finite()) {
            return 0.0;
        }
        shape_distance(&self.pose, &self.cuboid, &other.pose, &other.cuboid)
    }

    /// Whether the whole footprint lies inside the bounds (touching the edge counts as inside).
    pub fn inside(&self, b: &Bounds) -> bool {
        self.is_finite() && self.corners().iter().all(|c| b.contains(c[0], c[1]))
    }
}

/// The collision shape of one obstacle and its motion.
#[derive(Debug, Clone)]
pub struct ObstacleGeometry {
    id: u32,
    shape: SharedShape,
    /// The shape's centre at t = 0 (the origin of its local frame).
    center: [f64; 2],
    angle: f64,
    velocity: [f64; 2],
    radius: f64,
    /// World AABB at t = 0: `[xmin, ymin, xmax, ymax]`.
    aabb: [f64; 4],
}

impl ObstacleGeometry {
    /// The geometry of an obstacle. Built for a validated obstacle; for one that did not pass
    /// validation it is a best effort that never panics (non-finite numbers are taken as 0, a
    /// polygon that is not simple becomes its convex hull).
    pub fn new(o: &Obstacle) -> Self {
        let velocity = o.velocity.map(finite_or_zero);
        let (shape, center, angle) = match &o.shape {
            ObstacleShape::Circle { center, radius } => (
                SharedShape::ball(finite_or_zero(*radius).max(0.0)),
                center.map(finite_or_zero),
                0.0,
            ),
            ObstacleShape::Rect {
                center,
                size,
                angle,
            } => (
                SharedShape::cuboid(
                    finite_or_zero(size[0]).max(0.0) / 2.0,
                    finite_or_zero(size[1]).max(0.0) / 2.0,
                ),
                center.map(finite_or_zero),
                finite_or_zero(*angle),
            ),
            ObstacleShape::Polygon { points } => {
                let pts: Vec<[f64; 2]> = points.iter().map(|p| p.map(finite_or_zero)).collect();
                let c = polygon::centroid(&pts);
                let local: Vec<[f64; 2]> = pts.iter().map(|p| [p[0] - c[0], p[1] - c[1]]).collect();
                (polygon_shape(&local), c, 0.0)
            }
        };
        let pose = Pose::new(Vector::new(center[0], center[1]), angle);
        let bb = shape.compute_aabb(&pose);
        let radius = shape.compute_local_bounding_sphere().radius;
        Self {
            id: o.id,
            shape,
            center,
            angle,
            velocity,
            radius,
            aabb: [bb.mins.x, bb.mins.y, bb.maxs.x, bb.maxs.y],
        }
    }

    /// The obstacle's id.
    pub fn id(&self) -> u32 {
        self.id
    }

    /// Whether it moves.
    pub fn is_moving(&self) -> bool {
        self.velocity != [0.0, 0.0]
    }

    /// Its velocity, m/s.
    pub fn velocity(&self) -> [f64; 2] {
        self.velocity
    }

    /// The origin of its shape at time `t` (see [`Obstacle::center_at`]).
    pub fn center_at(&self, t: f64) -> [f64; 2] {
        [
            self.center[0] + self.velocity[0] * t,
            self.center[1] + self.velocity[1] * t,
        ]
    }

    /// Radius of a disc about [`ObstacleGeometry::center_at`] that covers the shape.
    pub fn bounding_radius(&self) -> f64 {
        self.radius
    }

    fn pose_at(&self, t: f64) -> Pose {
        let c = self.center_at(t);
        Pose::new(Vector::new(c[0], c[1]), self.angle)
    }

    /// Whether the footprint overlaps or touches the obstacle at time `t`.
    pub fn intersects(&self, f: &PlacedFootprint, t: f64) -> bool {
        if !(f.is_finite() && t.is_finite()) {
            return true;
        }
        if discs_apart(self.center_at(t), self.radius, f.center(), f.radius) {
            return false;
        }
        match query::intersection_test(&self.pose_at(t), &*self.shape, &f.pose, &f.cuboid) {
            Ok(r) => r.intersecting,
            Err(_) => true,
        }
    }

    /// The gap between the footprint and the obstacle at time `t`; 0 when they overlap or touch.
    pub fn distance(&self, f: &PlacedFootprint, t: f64) -> f64 {
        if !(f.is_finite() && t.is_finite()) {
            return 0.0;
        }
        shape_distance(&self.pose_at(t), &*self.shape, &f.pose, &f.cuboid)
    }

    /// The closest points of two obstacles as placed at t = 0 (on `self`, on `other`) when
    /// they are apart by more than 0 and at most `max_dist`; `None` when they touch, overlap,
    /// lie further apart, or parry cannot answer for the pair.
    pub fn closest_points(&self, other: &Self, max_dist: f64) -> Option<([f64; 2], [f64; 2])> {
        match query::closest_points(
            &self.pose_at(0.0),
            &*self.shape,
            &other.pose_at(0.0),
            &*other.shape,
            max_dist,
        ) {
            Ok(query::ClosestPoints::WithinMargin(a, b)) => Some(([a.x, a.y], [b.x, b.y])),
            _ => None,
        }
    }

    /// The distance from point `p` to the obstacle as placed at t = 0; 0 inside it.
    pub fn distance_to_point(&self, p: [f64; 2]) -> f64 {
        self.shape
            .distance_to_point(&self.pose_at(0.0), Vector::new(p[0], p[1]), true)
            .max(0.0)
    }

    /// The four walls of `bounds` as obstacles: slabs `thickness` deep just outside each side,
    /// overlapping at the corners (left, right, bottom, top).
    pub fn walls(bounds: &Bounds, thickness: f64) -> [Self; 4] {
        let (w, h) = (bounds.xmax - bounds.xmin, bounds.ymax - bounds.ymin);
        let (cx, cy) = (
            0.5 * (bounds.xmin + bounds.xmax),
            0.5 * (bounds.ymin + bounds.ymax),
        );
        let t = thickness;
        let slab = |center: [f64; 2], size: [f64; 2]| {
            Self::new(&Obstacle {
                id: u32::MAX,
                shape: ObstacleShape::Rect {
                    center,
                    size,
                    angle: 0.0,
                },
                velocity: [0.0, 0.0],
            })
        };
        [
            slab([bounds.xmin - 0.5 * t, cy], [t, h + 2.0 * t]),
            slab([bounds.xmax + 0.5 * t, cy], [t, h + 2.0 * t]),
            slab([cx, bounds.ymin - 0.5 * t], [w + 2.0 * t, t]),
            slab([cx, bounds.ymax + 0.5 * t], [w + 2.0 * t, t]),
        ]
    }

    /// The axis-aligned box `[xmin, ymin, xmax, ymax]` covering the obstacle at time `t`.
    pub fn aabb_at(&self, t: f64) -> [f64; 4] {
        let dx = self.velocity[0] * t;
        let dy = self.velocity[1] * t;
        [
            self.aabb[0] + dx,
            self.aabb[1] + dy,
            self.aabb[2] + dx,
            self.aabb[3] + dy,
        ]
    }
}

fn finite_or_zero(x: f64) -> f64 {
    if x.is_finite() {
        x
    } else {
        0.0
    }
}

/// Whether two discs are strictly apart.
fn discs_apart(a: [f64; 2], ra: f64, b: [f64; 2], rb: f64) -> bool {
    let dx = a[0] - b[0];
    let dy = a[1] - b[1];
    let r = ra + rb;
    dx * dx + dy * dy > r * r
}

fn shape_distance(p1: &Pose, s1: &dyn Shape, p2: &Pose, s2: &dyn Shape) -> f64 {
    match query::distance(p1, s1, p2, s2) {
        Ok(d) => d.distance.max(0.0),
        Err(_) => 0.0,
    }
}

fn to_vectors(points: &[[f64; 2]]) -> Vec<Vector> {
    points.iter().map(|p| Vector::new(p[0], p[1])).collect()
}

/// The parry shape of a polygon given in its local frame: one convex polygon when it is convex,
/// otherwise a compound of convex parts; the convex hull for input that is not a simple polygon.
fn polygon_shape(points: &[[f64; 2]]) -> SharedShape {
    let hull = || {
        ConvexPolygon::from_convex_polyline(to_vectors(&polygon::convex_hull(points)))
            .map(SharedShape::new)
            .unwrap_or_else(|| {
                // Degenerate (a point or a line): a disc over the corners.
                let r = points.iter().map(|p| p[0].hypot(p[1])).fold(0.0, f64::max);
                SharedShape::new(Ball::new(r))
            })
    };
    if polygon::check_simple(points).is_err() {
        return hull();
    }
    let ccw = polygon::ccw_without_collinear(points);
    if polygon::is_convex_ccw(&ccw) {
        return match ConvexPolygon::from_convex_polyline(to_vectors(&ccw)) {
            Some(p) => SharedShape::new(p),
            None => hull(),
        };
    }
    let Some(triangles) = polygon::triangulate_ccw(&ccw) else {
        return hull();
    };
    let parts: Vec<(Pose, SharedShape)> = hertel_mehlhorn(&to_vectors(&ccw), &triangles)
        .into_iter()
        .filter_map(ConvexPolygon::from_convex_polyline)
        .map(|p| (Pose::IDENTITY, SharedShape::new(p)))
        .collect();
    if parts.is_empty() {
        hull()
    } else {
        SharedShape::compound(parts)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn car() -> Footprint {
        // 3.0 x 1.6, rear overhang 0.5: at the origin facing +x it covers
        // x in [-0.5, 2.5], y in [-0.8, 0.8].
        Footprint::new(&VehicleParams::default())
    }

    fn obstacle(shape: ObstacleShape, velocity: [f64; 2]) -> ObstacleGeometry {
        ObstacleGeometry::new(&Obstacle {
            id: 0,
            shape,
            velocity,
        })
    }

    fn rect(center: [f64; 2], size: [f64; 2], angle: f64) -> ObstacleGeometry {
        obstacle(
            ObstacleShape::Rect {
                center,
                size,
                angle,
            },
            [0.0, 0.0],
        )
    }

    #[test]
    fn geometry_values_can_be_shared_between_threads() {
        fn shareable<T: Send + Sync + Clone + 'static>() {}
        shareable::<Footprint>();
        shareable::<PlacedFootprint>();
        shareable::<ObstacleGeometry>();
    }

    #[test]
    fn footprint_centre_is_ahead_of_the_rear_axle() {
        let f = car().at(1.0, 2.0, std::f64::consts::FRAC_PI_2);
        let c = f.center();
        assert!((c[0] - 1.0).abs() < 1e-12 && (c[1] - 3.0).abs() < 1e-12);
        let corners = f.corners();
        // Rear right corner: 0.5 behind the axle, 0.8 to the right (east when facing north).
        assert!((corners[0][0] - 1.8).abs() < 1e-12 && (corners[0][1] - 1.5).abs() < 1e-12);
    }

    #[test]
    fn a_grown_footprint_reaches_the_margin_on_every_side_about_the_same_centre() {
        let g = car().grown(0.02);
        let [hx, hy] = g.half_extents();
        assert!(
            (hx - 1.52).abs() < 1e-12 && (hy - 0.82).abs() < 1e-12,
            "{hx} {hy}"
        );
        assert_eq!(g.offset(), car().offset());
        assert!((g.bounding_radius() - 1.52f64.hypot(0.82)).abs() < 1e-12);
        // A disc 1 cm beside the car's side: clear of the car, inside the grown footprint.
        let beside = ObstacleGeometry::new(&crate::Obstacle {
            id: 0,
            shape: crate::ObstacleShape::Circle {
                center: [1.0, 0.8 + 0.01 + 0.5],
                radius: 0.5,
            },
            velocity: [0.0, 0.0],
        });
        assert!(!beside.intersects(&car().at(0.0, 0.0, 0.0), 0.0));
        assert!(beside.intersects(&g.at(0.0, 0.0, 0.0), 0.0));
        assert_eq!(car().grown(f64::NAN).half_extents(), car().half_extents());
    }

    #[test]
    fn rect_against_rect_touching_intersects_and_just_apart_does_not() {
        let f = car().at(0.0, 0.0, 0.0);
        // A 2 x 2 square whose left side is x = 2.5, the car's front.
        let touching = rect([3.5, 0.0], [2.0, 2.0], 0.0);
        assert!(touching.intersects(&f, 0.0));
        assert_eq!(touching.distance(&f, 0.0), 0.0);
        let apart = rect([3.51, 0.0], [2.0, 2.0], 0.0);
        assert!(!apart.intersects(&f, 0.0));
        assert!((apart.distance(&f, 0.0) - 0.01).abs() < 1e-9);
    }

    #[test]
    fn rotated_rect_distance_matches_the_hand_computation() {
        let f = car().at(0.0, 0.0, 0.0);
        // A 2 x 2 square turned by 45 degrees, centred at (5, 0): its left corner is at
        // x = 5 - sqrt(2), facing the car's front edge x = 2.5.
        let r = rect([5.0, 0.0], [2.0, 2.0], std::f64::consts::FRAC_PI_4);
        let expected = 5.0 - 2f64.sqrt() - 2.5;
        assert!((r.distance(&f, 0.0) - expected).abs() < 1e-9);
        assert!(!r.intersects(&f, 0.0));
        // Moved left by more than the gap, it overlaps.
        let r = rect(
            [5.0 - expected - 0.01, 0.0],
            [2.0, 2.0],
            std::f64::consts::FRAC_PI_4,
        );
        assert!(r.intersects(&f, 0.0));
    }

    #[test]
    fn footprint_against_footprint_at_right_angles_overlapping_and_just_apart() {
        let a = car().at(0.0, 0.0, 0.0);
        // Facing north with its rear axle at (1, 1.3 + e): its rear edge is y = 0.8 + e, the
        // first car's left side is y = 0.8; x spans [0.2, 1.8], inside the first car's.
        let overlapping = car().at(1.0, 1.29, std::f64::consts::FRAC_PI_2);
        assert!(a.intersects(&overlapping));
        assert!(overlapping.intersects(&a));
        assert_eq!(a.distance(&overlapping), 0.0);
        let apart = car().at(1.0, 1.32, std::f64::consts::FRAC_PI_2);
        assert!(!a.intersects(&apart));
        assert!((a.distance(&apart) - 0.02).abs() < 1e-9);
    }

    #[test]
    fn rect_against_circle_touching_and_apart() {
        let f = car().at(0.0, 0.0, 0.0);
        let c = |x: f64| {
            obstacle(
                ObstacleShape::Circle {
                    center: [x, 0.0],
                    radius: 1.0,
                },
                [0.0, 0.0],
            )
        };
        assert!(c(3.5).intersects(&f, 0.0));
        assert!(!c(3.51).intersects(&f, 0.0));
        assert!((c(3.51).distance(&f, 0.0) - 0.01).abs() < 1e-9);
        // Off the corner (2.5, 0.8): the gap is |centre - corner| - radius.
        let corner = obstacle(
            ObstacleShape::Circle {
                center: [5.5, 4.8],
                radius: 1.0,
            },
            [0.0, 0.0],
        );
        assert!((corner.distance(&f, 0.0) - 4.0).abs() < 1e-9);
    }

    #[test]
    fn rect_against_convex_polygon() {
        let f = car().at(0.0, 0.0, 0.0);
        let tri = |dx: f64| {
            obstacle(
                ObstacleShape::Polygon {
                    points: vec![[2.5 + dx, -1.0], [5.0 + dx, -1.0], [5.0 + dx, 1.0]],
                },
                [0.0, 0.0],
            )
        };
        // The triangle's corner (2.5, -1) lies below the car's front right corner (2.5, -0.8)
        // and its hypotenuse y = -1 + 0.8 (x - 2.5) passes below the front edge.
        assert!(!tri(0.0).intersects(&f, 0.0));
        assert!((tri(0.0).distance(&f, 0.0) - 0.2 / 0.8f64.hypot(1.0)).abs() < 1e-9);
        assert!(tri(-0.5).intersects(&f, 0.0));
    }

    #[test]
    fn concave_polygon_leaves_its_notch_free() {
        // An L whose notch is x > 1, y > 1; the car sits in the notch, inside the convex hull.
        let l = obstacle(
            ObstacleShape::Polygon {
                points: vec![
                    [0.0, 0.0],
                    [10.0, 0.0],
                    [10.0, 1.0],
                    [1.0, 1.0],
                    [1.0, 10.0],
                    [0.0, 10.0],
                ],
            },
            [0.0, 0.0],
        );
        let in_notch = car().at(2.5, 2.5, 0.0); // x in [2, 5], y in [1.7, 3.3]
        assert!(!l.intersects(&in_notch, 0.0));
        assert!((l.distance(&in_notch, 0.0) - 0.7).abs() < 1e-9);
        let on_arm = car().at(2.5, 1.5, 0.0); // y in [0.7, 2.3]: overlaps the lower arm
        assert!(l.intersects(&on_arm, 0.0));
        let bb = l.aabb_at(0.0);
        for (got, want) in bb.iter().zip([0.0, 0.0, 10.0, 10.0]) {
            assert!((got - want).abs() < 1e-9, "{bb:?}");
        }
    }

    #[test]
    fn clockwise_polygon_is_the_same_obstacle() {
        let ccw = [[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [0.0, 4.0]];
        let mut cw = ccw;
        cw.reverse();
        let f = car().at(5.5, 2.0, 0.0); // x in [5, 8]: 1 m right of the square
        for points in [ccw, cw] {
            let o = obstacle(
                ObstacleShape::Polygon {
                    points: points.to_vec(),
                },
                [0.0, 0.0],
            );
            assert!((o.distance(&f, 0.0) - 1.0).abs() < 1e-9);
        }
    }

    #[test]
    fn moving_obstacle_is_in_the_way_only_while_it_passes() {
        // A circle of radius 1 rising along x = 1 at 1 m/s from y = -10.
        let o = obstacle(
            ObstacleShape::Circle {
                center: [1.0, -10.0],
                radius: 1.0,
            },
            [0.0, 1.0],
        );
        let f = car().at(0.0, 0.0, 0.0); // y in [-0.8, 0.8]
        assert!(o.is_moving());
        assert!(!o.intersects(&f, 0.0));
        // It touches the car's right side at y = -1.8, i.e. t = 8.2, and leaves at t = 11.8.
        assert!(!o.intersects(&f, 8.19));
        assert!(o.intersects(&f, 8.21));
        assert!(o.intersects(&f, 10.0));
        assert!(!o.intersects(&f, 11.81));
        assert!((o.distance(&f, 5.0) - 3.2).abs() < 1e-9);
        assert_eq!(o.center_at(4.0), [1.0, -6.0]);
        assert_eq!(o.aabb_at(10.0), [0.0, -1.0, 2.0, 1.0]);
    }

    #[test]
    fn footprint_partly_outside_the_bounds_is_not_inside() {
        let b = Bounds {
            xmin: 0.0,
            ymin: -5.0,
            xmax: 20.0,
            ymax: 5.0,
        };
        // The rear axle is inside, the rear bumper at x = -0.5 is not.
        assert!(b.contains(0.0, 0.0));
        assert!(!car().at(0.0, 0.0, 0.0).inside(&b));
        assert!(car().at(0.5, 0.0, 0.0).inside(&b));
        // Turned, a corner pokes out of the top.
        assert!(car().at(10.0, 3.8, 0.0).inside(&b));
        assert!(!car().at(10.0, 3.8, 0.5).inside(&b));
        assert!(!car().at(f64::NAN, 0.0, 0.0).inside(&b));
    }

    #[test]
    fn non_finite_poses_answer_conservatively() {
        let f = car().at(f64::NAN, 0.0, 0.0);
        let g = car().at(100.0, 0.0, 0.0);
        assert!(f.intersects(&g));
        assert_eq!(f.distance(&g), 0.0);
        let o = rect([50.0, 0.0], [1.0, 1.0], 0.0);
        assert!(o.intersects(&f, 0.0));
    }

    #[test]
    fn invalid_obstacles_do_not_panic() {
        for shape in [
            ObstacleShape::Circle {
                center: [f64::NAN, 0.0],
                radius: -1.0,
            },
            ObstacleShape::Polygon { points: vec![] },
            ObstacleShape::Polygon {
                points: vec![[0.0, 0.0], [f64::INFINITY, 1.0]],
            },
            ObstacleShape::Polygon {
                points: vec![[0.0, 0.0], [2.0, 2.0], [2.0, 0.0], [0.0, 2.0]],
            },
        ] {
            let o = obstacle(shape, [f64::NAN, 0.0]);
            let f = car().at(0.0, 0.0, 0.0);
            let _ = o.intersects(&f, 1.0);
            let _ = o.distance(&f, 1.0);
        }
    }
}
