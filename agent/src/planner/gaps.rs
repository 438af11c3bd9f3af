//! Narrow passages: where two static obstacles, or an obstacle and a wall, come within a few car
//! widths of each other and the car fits between them.
//!
//! A gap is the midpoint of the two shapes' closest points, crossed along the normal to the
//! segment joining them (its *axis*); where the two shapes face each other along the axis for
//! a while (a corridor, a parking slot between two cars), the gap is that whole stretch, its
//! centre the stretch's middle. This is what the bridge test (Hsu et al., "The bridge test
//! for sampling narrow passages with probabilistic roadmap planners", 2003) finds by sampling
//! pairs of colliding points around a free midpoint; with the obstacles known as shapes, their
//! closest points give those midpoints at once and without misses. The planner samples gaps and
//! extends toward one with a *gate* leg, a reference that runs through the gap along its axis
//! (`ClRrt::grow_through_gap`), so the car arrives aligned with the passage rather than at
//! whatever angle the straight line from a tree node would give it: a uniform or Gaussian sample
//! lands in a gap of 1.1 car widths almost never, and a leg toward it from the side clips a
//! wall almost always.

use scenarios::geometry::{Footprint, ObstacleGeometry};
use scenarios::Bounds;

/// One narrow passage.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gap {
    /// The midpoint between the two shapes, m.
    pub centre: [f64; 2],
    /// The unit direction the passage is crossed in (either way along it).
    pub axis: [f64; 2],
    /// The distance between the two shapes, m.
    pub width: f64,
    /// How far along the axis the two shapes stay that close, m (a thin wall's thickness, a
    /// corridor's length).
    pub depth: f64,
}

impl Gap {
    /// `p` in the gap's frame along `dir` (the axis either way): how far along `dir` past the
    /// centre, and how far to the right of the line through it.
    pub fn coordinates(&self, p: [f64; 2], dir: [f64; 2]) -> (f64, f64) {
        let (dx, dy) = (p[0] - self.centre[0], p[1] - self.centre[1]);
        (dx * dir[0] + dy * dir[1], dx * dir[1] - dy * dir[0])
    }

    /// The axis pointing away from `p`'s side of the gap: the way a car at `p` crosses it.
    pub fn crossing_from(&self, p: [f64; 2]) -> [f64; 2] {
        if self.coordinates(p, self.axis).0 <= 0.0 {
            self.axis
        } else {
            [-self.axis[0], -self.axis[1]]
        }
    }

    /// The point `d` metres from the centre along `dir`.
    pub fn along(&self, dir: [f64; 2], d: f64) -> [f64; 2] {
        [self.centre[0] + d * dir[0], self.centre[1] + d * dir[1]]
    }
}

/// The gaps among `statics` inside `bounds` no wider than `widest` metres that `footprint` fits
/// through: placed at the gap's centre facing along its axis, `fits` accepts it (the planner
/// passes its static validity test, so a gap blocked by a third obstacle is no gap).
///
/// Pairs whose bounding boxes lie further apart than `widest` are skipped before any exact
/// query, so a map of a few hundred obstacles costs a few milliseconds once per change of the
/// static map.
pub fn find_gaps(
    statics: &[ObstacleGeometry],
    bounds: &Bounds,
    footprint: &Footprint,
    widest: f64,
    fits: impl Fn([f64; 2], f64) -> bool,
) -> Vec<Gap> {
    let narrowest = 2.0 * footprint.half_extents()[1];
    if !(widest.is_finite() && widest > narrowest) {
        return Vec::new();
    }
    let walls = ObstacleGeometry::walls(bounds, widest + 1.0);
    let wall_boxes = walls.each_ref().map(|w| w.aabb_at(0.0));
    let boxes: Vec<[f64; 4]> = statics.iter().map(|o| o.aabb_at(0.0)).collect();
    let apart = |a: &[f64; 4], b: &[f64; 4]| {
        a[0] - b[2] > widest || b[0] - a[2] > widest || a[1] - b[3] > widest || b[1] - a[3] > widest
    };
    let mut gaps = Vec::new();
    let mut offer = |a: &ObstacleGeometry, b: &ObstacleGeometry| {
        let Some((p, q)) = a.closest_points(b, widest) else {
            return;
        };
        let (dx, dy) = (q[0] - p[0], q[1] - p[1]);
        let width = dx.hypot(dy);
        if !(width > narrowest && width <= widest) {
            return;
        }
        let axis = [-dy / width, dx / width];
        let mid = [0.5 * (p[0] + q[0]), 0.5 * (p[1] + q[1])];
        let (back, ahead) = (
            stretch(a, b, mid, width, [-axis[0], -axis[1]]),
            stretch(a, b, mid, width, axis),
        );
        let centre = [
            mid[0] + 0.5 * (ahead - back) * axis[0],
            mid[1] + 0.5 * (ahead - back) * axis[1],
        ];
        let heading = axis[1].atan2(axis[0]);
        let fits_either = fits(centre, heading) || fits(centre, heading + std::f64::consts::PI);
        if bounds.contains(centre[0], centre[1]) && fits_either {
            gaps.push(Gap {
                centre,
                axis,
                width,
                depth: back + ahead,
            });
        }
    };
    for (i, a) in statics.iter().enumerate() {
        for (j, b) in statics.iter().enumerate().skip(i + 1) {
            if !apart(&boxes[i], &boxes[j]) {
                offer(a, b);
            }
        }
        for (wall, wall_box) in walls.iter().zip(&wall_boxes) {
            if !apart(&boxes[i], wall_box) {
                offer(a, wall);
            }
        }
    }
    gaps
}

/// How far from `mid` along `dir` both `a` and `b` stay within half of `width` (and a millimetre)
/// of the line through `mid` along `dir`: the stretch over which they face each other. Stepped
/// every 5 cm, up to 20 m.
fn stretch(
    a: &ObstacleGeometry,
    b: &ObstacleGeometry,
    mid: [f64; 2],
    width: f64,
    dir: [f64; 2],
) -> f64 {
    const STEP: f64 = 0.05;
    let near = 0.5 * width + 1e-3;
    let mut s = 0.0;
    while s < 20.0 {
        let p = [mid[0] + (s + STEP) * dir[0], mid[1] + (s + STEP) * dir[1]];
        if a.distance_to_point(p) > near || b.distance_to_point(p) > near {
            break;
        }
        s += STEP;
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use vehicle::VehicleParams;

    fn rect(id: u32, center: [f64; 2], size: [f64; 2]) -> ObstacleGeometry {
        ObstacleGeometry::new(&crate::planner::tests::rect(id, center, size))
    }

    fn bounds() -> Bounds {
        Bounds {
            xmin: 0.0,
            ymin: 0.0,
            xmax: 60.0,
            ymax: 30.0,
        }
    }

    /// A wall across the map at x = 30 with a 2 m door from y = 18 to 20.
    fn door() -> [ObstacleGeometry; 2] {
        [
            rect(0, [30.0, 9.0], [0.4, 18.0]),
            rect(1, [30.0, 25.0], [0.4, 10.0]),
        ]
    }

    /// The gaps up to 4.8 m wide for the default car, `fits` answering for the footprint.
    fn gaps_in(statics: &[ObstacleGeometry], fits: bool) -> Vec<Gap> {
        let fp = Footprint::new(&VehicleParams::default());
        find_gaps(statics, &bounds(), &fp, 4.8, |_, _| fits)
    }

    #[test]
    fn a_wall_with_a_door_has_one_gap_in_the_door_crossed_along_x() {
        let gaps = gaps_in(&door(), true);
        assert_eq!(gaps.len(), 1, "{gaps:?}");
        let g = gaps[0];
        assert!((g.width - 2.0).abs() < 1e-9);
        assert!((g.centre[1] - 19.0).abs() < 1e-9 && (g.centre[0] - 30.0).abs() <= 0.2);
        assert!(g.axis[0].abs() > 0.999, "{g:?}");
        assert!((g.depth - 0.4).abs() <= 0.1, "{g:?}");
        assert!((g.centre[0] - 30.0).abs() <= 0.05, "{g:?}");
        assert_eq!(g.crossing_from([5.0, 15.0])[0].signum(), 1.0);
        assert_eq!(g.crossing_from([55.0, 15.0])[0].signum(), -1.0);
    }

    #[test]
    fn too_narrow_too_wide_or_blocked_is_no_gap() {
        // A door of 1.5 m: narrower than the car (1.6 m).
        let narrow = [
            rect(0, [30.0, 9.0], [0.4, 18.0]),
            rect(1, [30.0, 24.75], [0.4, 10.5]),
        ];
        assert!(gaps_in(&narrow, true).is_empty());
        // A door of 8 m: wider than the widest counted.
        let wide = [
            rect(0, [30.0, 5.0], [0.4, 10.0]),
            rect(1, [30.0, 24.0], [0.4, 12.0]),
        ];
        assert!(gaps_in(&wide, true).is_empty());
        // The checker refuses the footprint there (a third obstacle in the door, say).
        assert!(gaps_in(&door(), false).is_empty());
    }

    #[test]
    fn a_parking_slot_is_one_gap_as_deep_as_the_slot_centred_in_it() {
        // Two parked cars 2.4 m apart, 4.6 m long, from y = 8.5 to 13.1.
        let statics = [
            rect(0, [18.0, 10.8], [1.8, 4.6]),
            rect(1, [22.2, 10.8], [1.8, 4.6]),
        ];
        let gaps = gaps_in(&statics, true);
        assert_eq!(gaps.len(), 1, "{gaps:?}");
        let g = gaps[0];
        assert!((g.width - 2.4).abs() < 1e-9, "{g:?}");
        assert!((g.depth - 4.6).abs() <= 0.1, "{g:?}");
        assert!((g.centre[0] - 20.1).abs() < 1e-9 && (g.centre[1] - 10.8).abs() <= 0.05);
        assert!(g.axis[1].abs() > 0.999, "{g:?}");
    }

    #[test]
    fn an_obstacle_near_a_wall_leaves_a_gap_against_it() {
        // A block 3 m from the bottom wall.
        let gaps = gaps_in(&[rect(0, [30.0, 5.0], [4.0, 4.0])], true);
        assert_eq!(gaps.len(), 1, "{gaps:?}");
        assert!((gaps[0].width - 3.0).abs() < 1e-9);
        assert!((gaps[0].centre[1] - 1.5).abs() < 1e-9);
        assert!(gaps[0].axis[1].abs() < 1e-9);
    }
}
