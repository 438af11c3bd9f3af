//! What an agent knows about its surroundings: sensed obstacles (static and moving), the world
//! bounds, and the other agents' timed trajectories ([`super::others`]); with the broad phase
//! the checker uses for the static obstacles ([`super::grid`]). Moving obstacles and other
//! agents are few and time-indexed: they are tested one by one, each first by bounding discs.

use super::grid::Grid;
use super::others::PreparedOther;
use super::OtherTrajectory;
use scenarios::geometry::ObstacleGeometry;
use scenarios::{Bounds, Obstacle, ObstacleShape};
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicU64, Ordering};

/// Revisions are unique across all `Knowledge` values, so a planner can tell "the same
/// knowledge as last cycle" without comparing it.
static NEXT_REVISION: AtomicU64 = AtomicU64::new(1);

fn next_revision() -> u64 {
    NEXT_REVISION.fetch_add(1, Ordering::Relaxed)
}

/// A known obstacle: as sensed (with positions moved back to t = 0) and its geometry.
#[derive(Debug, Clone)]
struct Known {
    obstacle: Obstacle,
    geometry: ObstacleGeometry,
}

/// What the agent knows (SPEC 5 step 1): the obstacles its sensing has revealed (kept once seen;
/// moving ones extrapolated along their straight line), the world bounds (walls), and the other
/// agents' timed trajectories (time-indexed obstacles, the coordination hook).
///
/// All times are absolute (the simulation clock).
#[derive(Debug, Clone)]
pub struct Knowledge {
    bounds: Bounds,
    known: BTreeMap<u32, Known>,
    statics: Vec<ObstacleGeometry>,
    moving: Vec<ObstacleGeometry>,
    grid: Grid,
    others: BTreeMap<u32, PreparedOther>,
    static_revision: u64,
    dynamic_revision: u64,
}

impl Knowledge {
    /// Knows only the bounds: unknown space is free.
    pub fn new(bounds: Bounds) -> Self {
        let mut k = Self {
            bounds,
            known: BTreeMap::new(),
            statics: Vec::new(),
            moving: Vec::new(),
            grid: Grid::default(),
            others: BTreeMap::new(),
            static_revision: next_revision(),
            dynamic_revision: next_revision(),
        };
        k.grid = Grid::build(&bounds, &[]);
        k
    }

    /// Merges sensed obstacles, whose positions are as seen at `t_sensed` (absolute time) and
    /// which keep their velocities; returns how many ids were not known before.
    ///
    /// Obstacles not in `obstacles` stay known (out of sensing range is not gone); one with a
    /// known id replaces the old record (a moving obstacle's track is re-anchored). Obstacles
    /// with non-finite numbers are ignored, as is a non-finite `t_sensed` for moving ones.
    pub fn set_obstacles(&mut self, obstacles: Vec<Obstacle>, t_sensed: f64) -> usize {
        let mut new = 0;
        let (mut static_changed, mut moving_changed) = (false, false);
        for o in obstacles {
            if !obstacle_is_finite(&o) {
                continue;
            }
            let anchored = if o.is_moving() {
                if !t_sensed.is_finite() {
                    continue;
                }
                o.translated([-o.velocity[0] * t_sensed, -o.velocity[1] * t_sensed])
            } else {
                o
            };
            match self.known.get(&anchored.id) {
                Some(k) if k.obstacle == anchored => continue,
                Some(k) => {
                    static_changed |= !k.obstacle.is_moving() || !anchored.is_moving();
                    moving_changed |= k.obstacle.is_moving() || anchored.is_moving();
                }
                None => {
                    new += 1;
                    static_changed |= !anchored.is_moving();
                    moving_changed |= anchored.is_moving();
                }
            }
            let geometry = ObstacleGeometry::new(&anchored);
            self.known.insert(
                anchored.id,
                Known {
                    obstacle: anchored,
                    geometry,
                },
            );
        }
        if static_changed {
            self.statics = self
                .known
                .values()
                .filter(|k| !k.obstacle.is_moving())
                .map(|k| k.geometry.clone())
                .collect();
            self.grid = Grid::build(&self.bounds, &self.statics);
            self.static_revision = next_revision();
        }
        if moving_changed {
            self.moving = self
                .known
                .values()
                .filter(|k| k.obstacle.is_moving())
                .map(|k| k.geometry.clone())
                .collect();
            self.dynamic_revision = next_revision();
        }
        new
    }

    /// Replaces agent `id`'s trajectory; one without a finite point is removed instead.
    pub fn set_other(&mut self, id: u32, traj: OtherTrajectory) {
        match PreparedOther::new(traj) {
            Some(p) => {
                self.others.insert(id, p);
            }
            None => {
                self.others.remove(&id);
            }
        }
        self.dynamic_revision = next_revision();
    }

    /// Forgets agent `id` (it left, or its trajectory went stale).
    pub fn remove_other(&mut self, id: u32) {
        if self.others.remove(&id).is_some() {
            self.dynamic_revision = next_revision();
        }
    }

    /// The static obstacles' geometry.
    pub fn statics(&self) -> &[ObstacleGeometry] {
        &self.statics
    }

    /// The world bounds.
    pub fn bounds(&self) -> &Bounds {
        &self.bounds
    }

    /// The known obstacles, by id, with positions at t = 0 (a moving one's `center_at(t)` is
    /// where it is at absolute time `t`).
    pub fn obstacles(&self) -> impl Iterator<Item = &Obstacle> {
        self.known.values().map(|k| &k.obstacle)
    }

    /// Ids of the agents whose trajectories are known.
    pub fn other_ids(&self) -> impl Iterator<Item = u32> + '_ {
        self.others.keys().copied()
    }

    /// The latest time any other agent's trajectory reaches (after it, every other agent stands
    /// still), if one is known.
    pub fn others_horizon(&self) -> Option<f64> {
        self.others.values().map(|o| o.end_time()).reduce(f64::max)
    }

    /// Whether anything known moves (moving obstacles or other agents).
    pub fn has_time_dependence(&self) -> bool {
        !self.moving.is_empty() || !self.others.is_empty()
    }

    /// Changes whenever the static part (static obstacles) changes; unique across all
    /// `Knowledge` values.
    pub fn static_revision(&self) -> u64 {
        self.static_revision
    }

    /// Changes whenever the time-dependent part (moving obstacles, other agents) changes.
    pub fn dynamic_revision(&self) -> u64 {
        self.dynamic_revision
    }

    /// Whether the clearance map alone shows a disc about `c` (inside the bounds) of radius `r`
    /// clear of every static obstacle (`false`: it cannot tell).
    #[inline]
    pub(crate) fn disc_clear(&self, c: [f64; 2], r: f64) -> bool {
        self.grid.clearance.disc_clear(c, r)
    }

    /// Calls `f` with every static obstacle that may touch a disc about `c` (inside the bounds)
    /// of radius `r`, unless the clearance map already says none can; stops and returns
    /// `false` as soon as `f` does.
    pub(crate) fn grid_clear(
        &self,
        c: [f64; 2],
        r: f64,
        mut f: impl FnMut(&ObstacleGeometry) -> bool,
    ) -> bool {
        self.grid.clearance.disc_clear(c, r)
            || self
                .grid
                .all_clear(c, r, |i| self.statics.get(i as usize).is_none_or(&mut f))
    }

    pub(crate) fn moving(&self) -> &[ObstacleGeometry] {
        &self.moving
    }

    pub(crate) fn others(&self) -> impl Iterator<Item = &PreparedOther> {
        self.others.values()
    }
}

fn obstacle_is_finite(o: &Obstacle) -> bool {
    let shape_ok = match &o.shape {
        ObstacleShape::Circle { center, radius } => {
            center.iter().all(|c| c.is_finite()) && radius.is_finite()
        }
        ObstacleShape::Rect {
            center,
            size,
            angle,
        } => center.iter().chain(size.iter()).all(|c| c.is_finite()) && angle.is_finite(),
        ObstacleShape::Polygon { points } => points.iter().flatten().all(|c| c.is_finite()),
    };
    shape_ok && o.velocity.iter().all(|c| c.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planner::PlannerRng;
    use scenarios::geometry::Footprint;
    use scenarios::VehicleParams;

    #[test]
    fn the_clearance_map_and_the_grid_answer_as_a_test_against_every_obstacle() {
        use scenarios::ObstacleShape;
        let mut rng = PlannerRng::new(11, 3);
        let bounds = Bounds {
            xmin: -30.0,
            ymin: -20.0,
            xmax: 50.0,
            ymax: 40.0,
        };
        let mut k = Knowledge::new(bounds);
        let mut u = |lo: f64, hi: f64| lo + (hi - lo) * rng.uniform();
        let obstacles: Vec<Obstacle> = (0..40)
            .map(|id| {
                let center = [u(-30.0, 50.0), u(-20.0, 40.0)];
                let shape = match id % 3 {
                    0 => ObstacleShape::Circle {
                        center,
                        radius: u(0.3, 3.0),
                    },
                    1 => ObstacleShape::Rect {
                        center,
                        size: [u(0.5, 6.0), u(0.5, 6.0)],
                        angle: u(-3.0, 3.0),
                    },
                    _ => ObstacleShape::Polygon {
                        points: vec![
                            [center[0] - 2.0, center[1] - 1.0],
                            [center[0] + 2.5, center[1] - 0.5],
                            [center[0], center[1] + 2.0],
                        ],
                    },
                };
                Obstacle {
                    id,
                    shape,
                    velocity: [0.0, 0.0],
                }
            })
            .collect();
        k.set_obstacles(obstacles, 0.0);
        let own = Footprint::new(&VehicleParams::default());
        let (mut shortcut, mut clear, mut blocked) = (0, 0, 0);
        for _ in 0..20_000 {
            let fp = own.at(u(-30.0, 50.0), u(-20.0, 40.0), u(-3.2, 3.2));
            let (c, r) = (fp.center(), fp.bounding_radius());
            if !bounds.contains(c[0], c[1]) {
                continue;
            }
            let exact = k.statics.iter().all(|o| !o.intersects(&fp, 0.0));
            assert_eq!(
                k.grid_clear(c, r, |o| !o.intersects(&fp, 0.0)),
                exact,
                "centre {c:?}"
            );
            shortcut += usize::from(k.grid.clearance.disc_clear(c, r));
            if exact {
                clear += 1;
            } else {
                blocked += 1;
            }
        }
        // The shortcut decides most clear poses, and both answers came up often.
        assert!(shortcut > clear / 2, "shortcut {shortcut} of {clear} clear");
        assert!(
            blocked > 1000 && clear > 5000,
            "clear {clear}, blocked {blocked}"
        );
        // The checker's pose test, which tries a disc about the rear axle first, agrees with
        // the exact test too, walls included.
        use crate::planner::StateValidityChecker;
        let checker = crate::planner::KnowledgeChecker::new(&k, own);
        let mut axle_shortcut = 0;
        for _ in 0..20_000 {
            let (x, y, theta) = (u(-32.0, 52.0), u(-22.0, 42.0), u(-3.2, 3.2));
            let fp = own.at(x, y, theta);
            let exact = fp.inside(&bounds) && k.statics.iter().all(|o| !o.intersects(&fp, 0.0));
            assert_eq!(
                checker.pose_valid(x, y, theta, 0.0),
                exact,
                "({x}, {y}, {theta})"
            );
            let axle_r = own.bounding_radius() + own.offset().abs();
            axle_shortcut += usize::from(k.disc_clear([x, y], axle_r));
        }
        assert!(axle_shortcut > 1000, "axle shortcut {axle_shortcut}");
        // Never for a disc it does not cover: a pose touching an obstacle.
        for o in &k.statics {
            let [x, y] = o.center_at(0.0);
            assert!(!k.grid.clearance.disc_clear([x, y], 0.01));
        }
    }
}
