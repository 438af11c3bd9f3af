//! The validity checker: is the car's footprint at a state clear of everything it knows?
//!
//! Cheap tests first, exact ones only when they cannot decide: the walls by the footprint's
//! bounding disc (then its corners), static obstacles by the clearance map, then through the
//! grid broad phase and bounding discs (then parry's exact footprint test,
//! [`scenarios::geometry`]), moving obstacles at the state's time, and other agents at the
//! state's time with their safety distance. Touching counts as colliding, as in the monitor.

use super::knowledge::Knowledge;
use super::PlanState;
use scenarios::geometry::{Footprint, PlacedFootprint};
use scenarios::Bounds;

/// Decides whether states (and motions, as sequences of states) are valid, OMPL's
/// `StateValidityChecker` and `MotionValidator` in one.
pub trait StateValidityChecker {
    /// Whether the car at `s` (at time `s.t`) collides with nothing.
    fn is_valid(&self, s: &PlanState) -> bool;

    /// The index of the first invalid state of a motion, `None` if all are valid.
    fn first_invalid(&self, motion: &[PlanState]) -> Option<usize> {
        motion.iter().position(|s| !self.is_valid(s))
    }
}

/// The checker of one car's footprint against a [`Knowledge`].
#[derive(Debug, Clone, Copy)]
pub struct KnowledgeChecker<'a> {
    knowledge: &'a Knowledge,
    footprint: Footprint,
}

impl<'a> KnowledgeChecker<'a> {
    /// Checks `footprint` against `knowledge`.
    pub fn new(knowledge: &'a Knowledge, footprint: Footprint) -> Self {
        Self {
            knowledge,
            footprint,
        }
    }

    /// What it checks against.
    pub fn knowledge(&self) -> &'a Knowledge {
        self.knowledge
    }

    /// The car's footprint.
    pub fn footprint(&self) -> &Footprint {
        &self.footprint
    }

    /// Whether the rear-axle pose `(x, y, theta)` is valid at time `t`.
    ///
    /// A disc about the rear axle covering every heading's footprint is tried first: far from
    /// walls and static obstacles it settles the static part without placing the footprint
    /// (a `sin_cos` a tick), and with nothing moving, the whole answer.
    #[inline]
    pub fn pose_valid(&self, x: f64, y: f64, theta: f64, t: f64) -> bool {
        let r = self.footprint.bounding_radius() + self.footprint.offset().abs();
        // A NaN position fails the disc test and takes the full one.
        let statics_clear =
            disc_inside(self.knowledge.bounds(), [x, y], r) && self.knowledge.disc_clear([x, y], r);
        if statics_clear && !self.knowledge.has_time_dependence() {
            return true;
        }
        let fp = self.footprint.at(x, y, theta);
        (statics_clear || self.static_valid(&fp)) && self.dynamic_valid(&fp, t)
    }

    /// Whether the placed footprint is inside the walls and clear of the static obstacles (a
    /// non-finite pose is not).
    #[inline]
    pub fn static_valid(&self, fp: &PlacedFootprint) -> bool {
        let c = fp.center();
        let r = fp.bounding_radius();
        let b = self.knowledge.bounds();
        // A NaN centre fails the disc test, and inside() refuses non-finite poses.
        if !disc_inside(b, c, r) && !fp.inside(b) {
            return false;
        }
        self.knowledge.grid_clear(c, r, |o| !o.intersects(fp, 0.0))
    }

    /// Whether the placed footprint is clear, at time `t`, of the moving obstacles and of the
    /// other agents (by their safety distance).
    #[inline]
    pub fn dynamic_valid(&self, fp: &PlacedFootprint, t: f64) -> bool {
        let moving = self.knowledge.moving();
        if !moving.is_empty() && moving.iter().any(|o| o.intersects(fp, t)) {
            return false;
        }
        let c = fp.center();
        let r = fp.bounding_radius();
        self.knowledge.others().all(|o| o.clear_of(fp, c, r, t))
    }

    /// Whether the placed footprint keeps the safety distance from every other agent at `t`.
    #[inline]
    pub fn others_valid(&self, fp: &PlacedFootprint, t: f64) -> bool {
        let c = fp.center();
        let r = fp.bounding_radius();
        self.knowledge.others().all(|o| o.clear_of(fp, c, r, t))
    }

    /// The latest time another agent's trajectory reaches ([`Knowledge::others_horizon`]).
    pub fn others_horizon(&self) -> Option<f64> {
        self.knowledge.others_horizon()
    }

    /// Whether the time-dependent part matters at all (something moves).
    pub fn has_time_dependence(&self) -> bool {
        self.knowledge.has_time_dependence()
    }
}

/// Whether the disc about `c` of radius `r` lies inside the bounds (`false` for a NaN centre).
#[inline]
fn disc_inside(b: &Bounds, c: [f64; 2], r: f64) -> bool {
    c[0] - r >= b.xmin && c[0] + r <= b.xmax && c[1] - r >= b.ymin && c[1] + r <= b.ymax
}

impl StateValidityChecker for KnowledgeChecker<'_> {
    fn is_valid(&self, s: &PlanState) -> bool {
        s.t.is_finite() && self.pose_valid(s.x, s.y, s.theta, s.t)
    }
}
