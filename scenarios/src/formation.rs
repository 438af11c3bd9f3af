//! Formations (SPEC 7, the paper's section 10): a leader and followers whose slots are fixed in
//! the leader's frame and turn with its heading (a virtual structure).
//!
//! A slot is an offset `[dx, dy]` of the follower's rear axle from the leader's, in the leader's
//! frame (x ahead, y to the left). The isosceles triangle with legs `D` and apex angle `alpha`,
//! leader at the apex, puts the first follower at `(-D cos(alpha/2), +D sin(alpha/2))` and the
//! second at `(-D cos(alpha/2), -D sin(alpha/2))`; turned by the leader's heading `theta1` that is
//!
//! ```text
//! slot2 = p1 - D (cos(theta1 - alpha/2), sin(theta1 - alpha/2))
//! slot3 = p1 - D (cos(theta1 + alpha/2), sin(theta1 + alpha/2))
//! ```
//!
//! (the paper's eq. 37 at `theta1 = 0`; its eq. 38 means this rotation). More followers of a
//! triangle take the same two legs again, `k` times as long for the `k`-th pair, so the shape
//! stays a chevron. A line puts the followers in a column behind the leader, `spacing` apart.

use serde::Serialize;

/// The shape of a formation, as the scenario gives it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub enum FormationShape {
    /// `shape = "triangle"`: isosceles, leader at the apex.
    Triangle {
        /// `leg` (D, > 0), m.
        leg: f64,
        /// `apex_angle` (alpha, in (0, pi)), rad.
        apex_angle: f64,
    },
    /// `shape = "line"`: a column behind the leader.
    Line {
        /// `spacing` (> 0), m between rear axles.
        spacing: f64,
    },
    /// `shape = "slots"`: `slots = [[dx, dy], ...]`, one per follower, in the leader's frame.
    Slots,
}

/// `[formation]`: who leads, who follows, and every follower's slot.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Formation {
    /// `leader` (an agent id, not a follower).
    pub leader: u32,
    /// `followers` (agent ids, at least one, no repeats), in slot order.
    pub followers: Vec<u32>,
    /// `shape`: `"triangle"` (with `leg`, `apex_angle`), `"line"` (with `spacing`) or `"slots"`
    /// (with `slots`).
    pub shape: FormationShape,
    /// Each follower's slot `[dx, dy]` in the leader's frame, m, in `followers` order (derived
    /// from the shape, or as given). No two slots' footprints overlap, nor a slot and the leader.
    pub slots: Vec<[f64; 2]>,
}

impl Formation {
    /// The slot offsets `shape` gives `n` followers (for `Slots`, none: they are given).
    pub fn shape_slots(shape: &FormationShape, n: usize) -> Vec<[f64; 2]> {
        match *shape {
            FormationShape::Triangle { leg, apex_angle } => (0..n)
                .map(|k| {
                    let rank = (k / 2 + 1) as f64;
                    let side = if k % 2 == 0 { 1.0 } else { -1.0 };
                    let half = apex_angle / 2.0;
                    [-rank * leg * half.cos(), side * rank * leg * half.sin()]
                })
                .collect(),
            FormationShape::Line { spacing } => {
                (0..n).map(|k| [-((k + 1) as f64) * spacing, 0.0]).collect()
            }
            FormationShape::Slots => Vec::new(),
        }
    }

    /// The slot of `follower` (its index in `followers`), if it is one.
    pub fn slot_of(&self, follower: u32) -> Option<[f64; 2]> {
        let i = self.followers.iter().position(|&f| f == follower)?;
        self.slots.get(i).copied()
    }
}

/// Where a slot `[dx, dy]` (leader frame) is when the leader's rear axle is at `(x, y)` with
/// heading `theta`: the offset turned by `theta` (SPEC 7).
pub fn slot_position(leader: [f64; 3], slot: [f64; 2]) -> [f64; 2] {
    let [x, y, theta] = leader;
    let (s, c) = theta.sin_cos();
    [x + c * slot[0] - s * slot[1], y + s * slot[0] + c * slot[1]]
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, PI};

    fn close(a: [f64; 2], b: [f64; 2]) -> bool {
        (a[0] - b[0]).abs() < 1e-12 && (a[1] - b[1]).abs() < 1e-12
    }

    #[test]
    fn triangle_slots_follow_eq_37_at_heading_zero() {
        let (d, alpha) = (6.0, std::f64::consts::FRAC_PI_3);
        let slots = Formation::shape_slots(
            &FormationShape::Triangle {
                leg: d,
                apex_angle: alpha,
            },
            2,
        );
        let p1 = [10.0, 5.0, 0.0];
        // Eq. 37: x2 = x1 - D cos(a/2), y2 = y1 + D sin(a/2); x3 = x2, y3 = y1 - D sin(a/2).
        let (c, s) = ((alpha / 2.0).cos(), (alpha / 2.0).sin());
        assert!(close(
            slot_position(p1, slots[0]),
            [10.0 - d * c, 5.0 + d * s]
        ));
        assert!(close(
            slot_position(p1, slots[1]),
            [10.0 - d * c, 5.0 - d * s]
        ));
    }

    /// SPEC 7's rotated form, by hand, at headings 0, pi/2 and -3 pi/4.
    #[test]
    fn triangle_slots_turn_with_the_leaders_heading() {
        let (d, alpha) = (6.0, std::f64::consts::FRAC_PI_3);
        let slots = Formation::shape_slots(
            &FormationShape::Triangle {
                leg: d,
                apex_angle: alpha,
            },
            2,
        );
        for theta in [0.0, FRAC_PI_2, -3.0 * PI / 4.0] {
            let p1 = [-3.0, 7.0, theta];
            let slot2 = [
                -3.0 - d * (theta - alpha / 2.0).cos(),
                7.0 - d * (theta - alpha / 2.0).sin(),
            ];
            let slot3 = [
                -3.0 - d * (theta + alpha / 2.0).cos(),
                7.0 - d * (theta + alpha / 2.0).sin(),
            ];
            assert!(close(slot_position(p1, slots[0]), slot2), "theta {theta}");
            assert!(close(slot_position(p1, slots[1]), slot3), "theta {theta}");
        }
        // Heading north: the followers are behind (south of) the leader, follower 2 on its left
        // (west), follower 3 on its right (east).
        let p = slot_position([0.0, 0.0, FRAC_PI_2], slots[0]);
        assert!(p[1] < 0.0 && p[0] < 0.0, "{p:?}");
        let p = slot_position([0.0, 0.0, FRAC_PI_2], slots[1]);
        assert!(p[1] < 0.0 && p[0] > 0.0, "{p:?}");
    }

    #[test]
    fn a_line_is_a_column_behind_the_leader_and_more_triangle_followers_widen_the_chevron() {
        let line = Formation::shape_slots(&FormationShape::Line { spacing: 7.0 }, 3);
        assert_eq!(line, vec![[-7.0, 0.0], [-14.0, 0.0], [-21.0, 0.0]]);
        let p = slot_position([0.0, 0.0, PI], line[1]);
        assert!(close(p, [14.0, 0.0]), "{p:?}");
        let tri = Formation::shape_slots(
            &FormationShape::Triangle {
                leg: 5.0,
                apex_angle: FRAC_PI_2,
            },
            4,
        );
        assert!(close(tri[2], [2.0 * tri[0][0], 2.0 * tri[0][1]]));
        assert!(close(tri[3], [2.0 * tri[1][0], 2.0 * tri[1][1]]));
    }
}
