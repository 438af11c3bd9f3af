//! The turn onto a passage's axis that a gate leg's reference takes: a straight line from the
//! tree node, tangent to a circle that touches the axis at the entry point, then that circle's
//! arc to the entry (a Dubins-like "straight, then turn" path).
//!
//! Pure pursuit tracks a circle of radius `R` exactly once settled (the steady state of its
//! law on a circle is that circle, for a lookahead under `2 R`), whereas a corner in the
//! reference is cut by about a lookahead and overshot after: a 90-degree turn into a parking
//! slot from an aisle is too short an approach for the overshoot to die out.

use std::f64::consts::{PI, TAU};

/// A reference's turn onto an axis (module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Fillet {
    /// Where the straight part meets the circle.
    pub tangent: [f64; 2],
    /// The circle's centre.
    pub centre: [f64; 2],
    /// The circle's radius, m.
    pub radius: f64,
    /// The tangent point's angle about the centre, rad.
    pub start: f64,
    /// The arc's sweep, rad, in `[0, pi]`: counter-clockwise for `side > 0`, clockwise else.
    pub sweep: f64,
    /// +1 for a left turn onto the axis, -1 for a right one.
    pub side: f64,
}

impl Fillet {
    /// The turn from `from` onto the line through `entry` along the unit vector `dir`,
    /// reaching `entry` heading along `dir` on a circle of `radius`: the circle lies on
    /// `from`'s side of the axis. `None` when `from` lies inside that circle (no tangent), or
    /// the arc would sweep more than half a turn (the car would have to loop round).
    pub fn onto(from: [f64; 2], entry: [f64; 2], dir: [f64; 2], radius: f64) -> Option<Self> {
        if !(radius.is_finite() && radius > 0.0) {
            return None;
        }
        // The axis's left normal, and the side of the axis `from` lies on.
        let left = [-dir[1], dir[0]];
        let (px, py) = (from[0] - entry[0], from[1] - entry[1]);
        let side = if px * left[0] + py * left[1] >= 0.0 {
            1.0
        } else {
            -1.0
        };
        let centre = [
            entry[0] + side * radius * left[0],
            entry[1] + side * radius * left[1],
        ];
        let (wx, wy) = (from[0] - centre[0], from[1] - centre[1]);
        let d = wx.hypot(wy);
        if d.is_nan() || d <= radius * (1.0 + 1e-9) {
            return None;
        }
        // The tangent points lie at +-beta about the direction to `from`, cos(beta) = r / d:
        // that direction turned by beta either way, by rotation rather than angles (a gate leg
        // weighs dozens of candidates, each with two fillets, and the trigonometry was most of
        // the cost).
        let (ux, uy) = (wx / d, wy / d);
        let cos_b = radius / d;
        let sin_b = (1.0 - cos_b * cos_b).max(0.0).sqrt();
        let turned = |sign: f64| {
            let s = sign * sin_b;
            [ux * cos_b - uy * s, uy * cos_b + ux * s]
        };
        // Of the two tangent points, the one the car reaches driving forward from `from` and
        // then turns on in the arc's direction.
        let at = [turned(1.0), turned(-1.0)]
            .into_iter()
            .find(|u| {
                let t = [centre[0] + radius * u[0], centre[1] + radius * u[1]];
                let velocity = [-side * u[1], side * u[0]];
                (t[0] - from[0]) * velocity[0] + (t[1] - from[1]) * velocity[1] >= 0.0
            })
            .unwrap_or_else(|| turned(side));
        let start = at[1].atan2(at[0]);
        let end = (entry[1] - centre[1]).atan2(entry[0] - centre[0]);
        let mut sweep = (side * (end - start)).rem_euclid(TAU);
        if sweep > TAU - 1e-9 {
            sweep = 0.0;
        }
        if sweep > PI {
            return None;
        }
        Some(Self {
            tangent: [centre[0] + radius * at[0], centre[1] + radius * at[1]],
            centre,
            radius,
            start,
            sweep,
            side,
        })
    }

    /// The arc's length, m.
    pub fn arc_length(&self) -> f64 {
        self.radius * self.sweep
    }

    /// The heading of the straight part (of the arc at its start where the straight part has
    /// no length), rad.
    pub fn heading_at_tangent(&self) -> f64 {
        self.start + self.side * 0.5 * PI
    }

    /// Points along the arc from the tangent point (excluded) to the end (included), at most
    /// `step` metres apart.
    pub fn arc_points(&self, step: f64) -> impl Iterator<Item = [f64; 2]> + '_ {
        let n = (self.arc_length() / step.max(1e-3)).ceil().max(1.0) as usize;
        (1..=n).map(move |k| {
            let phi = self.start + self.side * self.sweep * k as f64 / n as f64;
            let (s, c) = phi.sin_cos();
            [
                self.centre[0] + self.radius * c,
                self.centre[1] + self.radius * s,
            ]
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: [f64; 2], b: [f64; 2]) -> bool {
        (a[0] - b[0]).hypot(a[1] - b[1]) < 1e-9
    }

    #[test]
    fn a_node_on_the_axis_behind_the_entry_drives_straight_in() {
        let f =
            Fillet::onto([0.0, -5.0], [0.0, 0.0], [0.0, 1.0], 3.0).expect("a turn onto the axis");
        assert!(f.sweep.abs() < 1e-9, "{f:?}");
        assert!(close(f.tangent, [0.0, 0.0]), "{f:?}");
    }

    #[test]
    fn a_car_in_the_aisle_turns_a_quarter_circle_left_into_the_slot() {
        // The slot's axis points north from (20, 5); the car is far to the west, level with
        // the circle's bottom: a straight east, then a quarter turn to the left.
        let f =
            Fillet::onto([0.0, 2.0], [20.0, 5.0], [0.0, 1.0], 3.0).expect("a turn onto the axis");
        assert_eq!(f.side, 1.0);
        assert!(close(f.centre, [17.0, 5.0]), "{f:?}");
        assert!(close(f.tangent, [17.0, 2.0]), "{f:?}");
        assert!((f.sweep - 0.5 * PI).abs() < 1e-9, "{f:?}");
        assert!(f.heading_at_tangent().abs() < 1e-9, "{f:?}");
        let last = f.arc_points(0.25).last().expect("an arc has points");
        assert!(close(last, [20.0, 5.0]), "{last:?}");
        // Every arc point is on the circle, and they are no more than the step apart.
        let mut prev = f.tangent;
        for p in f.arc_points(0.25) {
            assert!(((p[0] - 17.0).hypot(p[1] - 5.0) - 3.0).abs() < 1e-9);
            assert!((p[0] - prev[0]).hypot(p[1] - prev[1]) <= 0.25 + 1e-9);
            prev = p;
        }
    }

    #[test]
    fn a_car_on_the_right_turns_right_and_the_mirror_image_holds() {
        let l =
            Fillet::onto([-10.0, -4.0], [0.0, 0.0], [0.0, 1.0], 3.0).expect("a turn onto the axis");
        let r =
            Fillet::onto([10.0, -4.0], [0.0, 0.0], [0.0, 1.0], 3.0).expect("a turn onto the axis");
        assert_eq!((l.side, r.side), (1.0, -1.0));
        assert!((l.sweep - r.sweep).abs() < 1e-9);
        assert!(
            close(r.tangent, [-l.tangent[0], l.tangent[1]]),
            "{l:?} {r:?}"
        );
        // The straight part is tangent to the circle at the tangent point.
        let h = r.heading_at_tangent();
        let (dx, dy) = (r.tangent[0] - 10.0, r.tangent[1] + 4.0);
        let off = (dy.atan2(dx) - h).rem_euclid(TAU);
        assert!(off.min(TAU - off) < 1e-9, "{h} {r:?}");
    }

    #[test]
    fn no_fillet_from_inside_the_circle_or_round_more_than_half_a_turn() {
        // Beside the entry, nearer than the radius to the circle's centre.
        assert!(Fillet::onto([-2.0, 0.5], [0.0, 0.0], [0.0, 1.0], 3.0).is_none());
        // Ahead of the entry, just beside the axis: reaching it heading north means looping.
        assert!(Fillet::onto([-1.0, 8.0], [0.0, 0.0], [0.0, 1.0], 3.0).is_none());
        assert!(Fillet::onto([0.0, -5.0], [0.0, 0.0], [0.0, 1.0], f64::NAN).is_none());
    }
}
