//! The validity checker: is the car's footprint at a state clear of everything it knows?
//!
//! [`StateValidityChecker`] is what the planner asks; an [`Environment`] makes one for the
//! planner's footprint each cycle. Two of each:
//!
//! - [`KnowledgeChecker`] over an agent's [`Knowledge`]: cheap tests first, exact ones only
//!   when they cannot decide: the walls by the footprint's bounding disc (then its corners),
//!   static obstacles by the clearance map, then through the grid broad phase and bounding
//!   discs (then parry's exact footprint test, [`scenarios::geometry`]), moving obstacles at the
//!   state's time, and other agents at the state's time with their safety distance.
//! - [`ObstacleListChecker`] over a fixed [`ObstacleList`]: the exact test against every
//!   obstacle, no grid, no clearance map, no other agents. It answers as the first does, more
//!   slowly, so a planner given either grows the same tree (a test holds them to that).
//!
//! Touching counts as colliding, as in the monitor.

use super::knowledge::Knowledge;
use super::PlanState;
use scenarios::geometry::{Footprint, ObstacleGeometry, PlacedFootprint};
use scenarios::{Bounds, Obstacle};

/// Decides whether states (and motions, as sequences of states) are valid, OMPL's
/// `StateValidityChecker` and `MotionValidator` in one, in the parts the planner asks for
/// separately: the walls and static obstacles, the moving things at a time, the other agents.
pub trait StateValidityChecker {
    /// The footprint it places at a pose: the car's, grown by the planner's clearance.
    fn footprint(&self) -> &Footprint;

    /// The walls.
    fn bounds(&self) -> &Bounds;

    /// Whether the placed footprint is inside the walls and clear of the static obstacles (a
    /// non-finite pose is not).
    fn static_valid(&self, fp: &PlacedFootprint) -> bool;

    /// The static obstacles (where the narrow passages are, [`super::gaps`]).
    fn static_obstacles(&self) -> &[ObstacleGeometry];

    /// Whether the placed footprint is clear, at time `t`, of the moving obstacles and of the
    /// other agents (by their safety distance).
    fn dynamic_valid(&self, fp: &PlacedFootprint, t: f64) -> bool;

    /// Whether the placed footprint keeps the safety distance from every other agent at `t`.
    fn others_valid(&self, fp: &PlacedFootprint, t: f64) -> bool;

    /// The latest time another agent's trajectory reaches (`None`: no other agent).
    fn others_horizon(&self) -> Option<f64>;

    /// Whether other agents' trajectories constrain the car.
    fn has_others(&self) -> bool;

    /// Whether the time-dependent part matters at all (something moves).
    fn has_time_dependence(&self) -> bool;

    /// Changes whenever the static part changes: a kept tree is re-checked in full.
    fn static_revision(&self) -> u64;

    /// Changes whenever the time-dependent part changes: a kept tree is re-checked in time.
    fn dynamic_revision(&self) -> u64;

    /// Whether the rear-axle pose `(x, y, theta)` is valid at time `t`.
    #[inline]
    fn pose_valid(&self, x: f64, y: f64, theta: f64, t: f64) -> bool {
        let fp = self.footprint().at(x, y, theta);
        self.static_valid(&fp) && (!self.has_time_dependence() || self.dynamic_valid(&fp, t))
    }

    /// Whether the car at `s` (at time `s.t`) collides with nothing.
    fn is_valid(&self, s: &PlanState) -> bool {
        s.t.is_finite() && self.pose_valid(s.x, s.y, s.theta, s.t)
    }

    /// The index of the first invalid state of a motion, `None` if all are valid.
    fn first_invalid(&self, motion: &[PlanState]) -> Option<usize> {
        motion.iter().position(|s| !self.is_valid(s))
    }
}

/// What a planner checks its states against: it makes the [`StateValidityChecker`] for the
/// planner's footprint, once per cycle.
pub trait Environment {
    /// The checker it makes.
    type Checker<'a>: StateValidityChecker
    where
        Self: 'a;

    /// The checker of `footprint` against this environment.
    fn checker(&self, footprint: Footprint) -> Self::Checker<'_>;
}

impl Environment for Knowledge {
    type Checker<'a> = KnowledgeChecker<'a>;

    fn checker(&self, footprint: Footprint) -> KnowledgeChecker<'_> {
        KnowledgeChecker::new(self, footprint)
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
}

/// Whether the disc about `c` of radius `r` lies inside the bounds (`false` for a NaN centre).
#[inline]
fn disc_inside(b: &Bounds, c: [f64; 2], r: f64) -> bool {
    c[0] - r >= b.xmin && c[0] + r <= b.xmax && c[1] - r >= b.ymin && c[1] + r <= b.ymax
}

impl StateValidityChecker for KnowledgeChecker<'_> {
    fn footprint(&self) -> &Footprint {
        &self.footprint
    }

    fn bounds(&self) -> &Bounds {
        self.knowledge.bounds()
    }

    /// Whether the rear-axle pose `(x, y, theta)` is valid at time `t`.
    ///
    /// A disc about the rear axle covering every heading's footprint is tried first: far from
    /// walls and static obstacles it settles the static part without placing the footprint
    /// (a `sin_cos` a tick), and with nothing moving, the whole answer.
    #[inline]
    fn pose_valid(&self, x: f64, y: f64, theta: f64, t: f64) -> bool {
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
    fn static_valid(&self, fp: &PlacedFootprint) -> bool {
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
    fn dynamic_valid(&self, fp: &PlacedFootprint, t: f64) -> bool {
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
    fn others_valid(&self, fp: &PlacedFootprint, t: f64) -> bool {
        let c = fp.center();
        let r = fp.bounding_radius();
        self.knowledge.others().all(|o| o.clear_of(fp, c, r, t))
    }

    /// The latest time another agent's trajectory reaches ([`Knowledge::others_horizon`]).
    fn others_horizon(&self) -> Option<f64> {
        self.knowledge.others_horizon()
    }

    /// Whether the time-dependent part matters at all (something moves).
    fn has_time_dependence(&self) -> bool {
        self.knowledge.has_time_dependence()
    }

    fn has_others(&self) -> bool {
        self.knowledge.other_ids().next().is_some()
    }

    fn static_revision(&self) -> u64 {
        self.knowledge.static_revision()
    }

    fn static_obstacles(&self) -> &[ObstacleGeometry] {
        self.knowledge.statics()
    }

    fn dynamic_revision(&self) -> u64 {
        self.knowledge.dynamic_revision()
    }
}

/// A fixed list of obstacles inside walls, static or moving, with no other agents: what a test
/// or a benchmark plans against without an agent around the planner.
#[derive(Debug, Clone)]
pub struct ObstacleList {
    bounds: Bounds,
    statics: Vec<ObstacleGeometry>,
    moving: Vec<ObstacleGeometry>,
}

impl ObstacleList {
    /// `obstacles` inside `bounds` (a moving one at its position at time 0).
    pub fn new(bounds: Bounds, obstacles: &[Obstacle]) -> Self {
        let (moving, statics): (Vec<&Obstacle>, Vec<&Obstacle>) =
            obstacles.iter().partition(|o| o.is_moving());
        Self {
            bounds,
            statics: statics.into_iter().map(ObstacleGeometry::new).collect(),
            moving: moving.into_iter().map(ObstacleGeometry::new).collect(),
        }
    }
}

impl Environment for ObstacleList {
    type Checker<'a> = ObstacleListChecker<'a>;

    fn checker(&self, footprint: Footprint) -> ObstacleListChecker<'_> {
        ObstacleListChecker {
            list: self,
            footprint,
        }
    }
}

/// The checker of one footprint against an [`ObstacleList`]: every obstacle by parry's exact
/// test.
#[derive(Debug, Clone, Copy)]
pub struct ObstacleListChecker<'a> {
    list: &'a ObstacleList,
    footprint: Footprint,
}

impl StateValidityChecker for ObstacleListChecker<'_> {
    fn footprint(&self) -> &Footprint {
        &self.footprint
    }

    fn bounds(&self) -> &Bounds {
        &self.list.bounds
    }

    fn static_valid(&self, fp: &PlacedFootprint) -> bool {
        fp.inside(&self.list.bounds) && !self.list.statics.iter().any(|o| o.intersects(fp, 0.0))
    }

    fn dynamic_valid(&self, fp: &PlacedFootprint, t: f64) -> bool {
        !self.list.moving.iter().any(|o| o.intersects(fp, t))
    }

    fn others_valid(&self, _: &PlacedFootprint, _: f64) -> bool {
        true
    }

    fn others_horizon(&self) -> Option<f64> {
        None
    }

    fn has_others(&self) -> bool {
        false
    }

    fn has_time_dependence(&self) -> bool {
        !self.list.moving.is_empty()
    }

    // The list never changes: nothing a kept tree was checked against is new.
    fn static_revision(&self) -> u64 {
        0
    }

    fn static_obstacles(&self) -> &[ObstacleGeometry] {
        &self.list.statics
    }

    fn dynamic_revision(&self) -> u64 {
        0
    }
}
