//! Collision and separation checks of one tick, without the bus.

use scenarios::geometry::{Footprint, ObstacleGeometry, PlacedFootprint};
use scenarios::{Bounds, Scenario};
use serde::Serialize;

/// One car as the checks see it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CarPose {
    /// Robot id.
    pub id: u32,
    /// Rear-axle x, m.
    pub x: f64,
    /// Rear-axle y, m.
    pub y: f64,
    /// Heading, rad.
    pub theta: f64,
    /// Speed, m/s.
    pub v: f64,
    /// Still in the environment (not left on arrival).
    pub active: bool,
}

impl From<&ipc_types::RobotState> for CarPose {
    /// A robot's state as the checks see it (active unless it left on arrival).
    fn from(s: &ipc_types::RobotState) -> Self {
        Self {
            id: s.id,
            x: s.x,
            y: s.y,
            theta: s.theta,
            v: s.v,
            active: s.flags & ipc_types::StateFlags::ACTIVE != 0,
        }
    }
}

/// What a car touched.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
#[serde(tag = "kind", content = "id", rename_all = "snake_case")]
pub enum Other {
    /// Another car.
    Agent(u32),
    /// A scenario obstacle, by id.
    Obstacle(u32),
    /// The world bounds.
    Wall,
}

/// A contact between car `agent` and `other` at one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Contact {
    /// The car (the lower id, for car-car contacts).
    pub agent: u32,
    /// What it touched.
    pub other: Other,
    /// Where (the midpoint of the two centres, or the car's centre).
    pub at: [f64; 2],
}

/// The result of checking one tick.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TickCheck {
    /// Every contact this tick.
    pub contacts: Vec<Contact>,
    /// Smallest footprint-to-footprint distance between active cars (0 on contact); `None` with
    /// fewer than two active cars.
    pub min_separation: Option<(f64, u32, u32)>,
    /// Smallest footprint-to-obstacle distance; `None` without obstacles.
    pub min_clearance: Option<(f64, u32, u32)>,
    /// Every car closer to an obstacle or a wall than the planner's clearance without touching
    /// it: the car, what it came close to, the distance.
    pub approaches: Vec<(u32, Other, f64)>,
}

/// The fixed geometry of a scenario: footprints per agent, obstacle shapes, bounds.
pub struct Checker {
    footprints: Vec<(u32, Footprint)>,
    obstacles: Vec<ObstacleGeometry>,
    bounds: Bounds,
    clearance: f64,
}

impl Checker {
    /// Builds the shapes of `scenario` once.
    pub fn new(scenario: &Scenario) -> Self {
        Self {
            footprints: scenario
                .agents
                .iter()
                .map(|a| (a.id, Footprint::new(&a.vehicle)))
                .collect(),
            obstacles: scenario
                .obstacles
                .iter()
                .map(ObstacleGeometry::new)
                .collect(),
            bounds: scenario.world.bounds,
            clearance: scenario.planner.clearance,
        }
    }

    fn place(&self, car: &CarPose) -> Option<PlacedFootprint> {
        self.footprints
            .iter()
            .find(|(id, _)| *id == car.id)
            .map(|(_, f)| f.at(car.x, car.y, car.theta))
    }

    /// Checks every active car at time `t` against the others, the obstacles and the walls.
    pub fn check(&self, cars: &[CarPose], t: f64) -> TickCheck {
        let placed: Vec<(u32, PlacedFootprint)> = cars
            .iter()
            .filter(|c| c.active)
            .filter_map(|c| self.place(c).map(|p| (c.id, p)))
            .collect();
        let mut out = TickCheck::default();
        for (i, (a, fa)) in placed.iter().enumerate() {
            for (b, fb) in &placed[i + 1..] {
                let d = if fa.intersects(fb) {
                    0.0
                } else {
                    fa.distance(fb)
                };
                if d <= 0.0 {
                    let (ca, cb) = (fa.center(), fb.center());
                    out.contacts.push(Contact {
                        agent: (*a).min(*b),
                        other: Other::Agent((*a).max(*b)),
                        at: [(ca[0] + cb[0]) / 2.0, (ca[1] + cb[1]) / 2.0],
                    });
                }
                if out.min_separation.is_none_or(|(m, _, _)| d < m) {
                    out.min_separation = Some((d, (*a).min(*b), (*a).max(*b)));
                }
            }
            for o in &self.obstacles {
                let d = if o.intersects(fa, t) {
                    0.0
                } else {
                    o.distance(fa, t)
                };
                if d <= 0.0 {
                    out.contacts.push(Contact {
                        agent: *a,
                        other: Other::Obstacle(o.id()),
                        at: fa.center(),
                    });
                }
                if out.min_clearance.is_none_or(|(m, _, _)| d < m) {
                    out.min_clearance = Some((d, *a, o.id()));
                }
                if d > 0.0 && d < self.clearance {
                    out.approaches.push((*a, Other::Obstacle(o.id()), d));
                }
            }
            if !fa.inside(&self.bounds) {
                out.contacts.push(Contact {
                    agent: *a,
                    other: Other::Wall,
                    at: fa.center(),
                });
            } else {
                // The footprint and the bounds are convex: its nearest point to their edge is
                // a corner.
                let b = &self.bounds;
                let d = fa
                    .corners()
                    .iter()
                    .map(|c| {
                        (c[0] - b.xmin)
                            .min(b.xmax - c[0])
                            .min(c[1] - b.ymin)
                            .min(b.ymax - c[1])
                    })
                    .fold(f64::INFINITY, f64::min);
                if d > 0.0 && d < self.clearance {
                    out.approaches.push((*a, Other::Wall, d));
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scenario() -> Scenario {
        scenarios::load_str(
            r#"
name = "t"
seed = 1
duration = 10.0
[world]
bounds = [-20.0, -20.0, 20.0, 20.0]
[[obstacle]]
shape = "circle"
center = [10.0, 0.0]
radius = 1.0
[[obstacle]]
shape = "circle"
center = [0.0, 15.0]
radius = 1.0
velocity = [0.0, -1.0]
[[agent]]
id = 1
start = { x = 0.0, y = 0.0, theta = 0.0 }
goal = { x = 15.0, y = 0.0 }
[[agent]]
id = 2
start = { x = 0.0, y = 5.0, theta = 0.0 }
goal = { x = 15.0, y = 5.0 }
"#,
            "test",
        )
        .expect("valid")
    }

    fn car(id: u32, x: f64, y: f64, theta: f64) -> CarPose {
        CarPose {
            id,
            x,
            y,
            theta,
            v: 0.0,
            active: true,
        }
    }

    #[test]
    fn cars_apart_have_no_contact_and_their_separation_is_measured() {
        let c = Checker::new(&scenario());
        // Default footprint: 3 m x 1.6 m, its centre 1 m ahead of the rear axle.
        let r = c.check(&[car(1, 0.0, 0.0, 0.0), car(2, 0.0, 5.0, 0.0)], 0.0);
        assert!(r.contacts.is_empty());
        let (d, a, b) = r.min_separation.unwrap();
        assert!(
            (d - 3.4).abs() < 1e-9,
            "5 m between axles minus 1.6 m of width: {d}"
        );
        assert_eq!((a, b), (1, 2));
    }

    #[test]
    fn overlapping_cars_are_a_contact_naming_both() {
        let c = Checker::new(&scenario());
        let r = c.check(&[car(2, 0.0, 1.0, 0.0), car(1, 0.0, 0.0, 0.0)], 0.0);
        assert_eq!(r.contacts.len(), 1);
        assert_eq!(
            (r.contacts[0].agent, r.contacts[0].other),
            (1, Other::Agent(2))
        );
        assert_eq!(r.min_separation.unwrap().0, 0.0);
    }

    #[test]
    fn a_moving_obstacle_is_checked_where_it_is_at_that_time() {
        let c = Checker::new(&scenario());
        // Obstacle 1 starts at (0, 15) and moves down at 1 m/s: at t = 10 s it sits at (0, 5).
        let cars = [car(1, -1.0, 5.0, 0.0), car(2, 15.0, -15.0, 0.0)];
        assert!(c.check(&cars, 0.0).contacts.is_empty());
        let r = c.check(&cars, 10.0);
        assert_eq!(r.contacts.len(), 1);
        assert_eq!(r.contacts[0].other, Other::Obstacle(1));
    }

    #[test]
    fn a_footprint_over_the_bounds_touches_the_wall() {
        let c = Checker::new(&scenario());
        let r = c.check(&[car(1, 18.5, 0.0, 0.0), car(2, 0.0, 5.0, 0.0)], 0.0);
        assert!(r
            .contacts
            .iter()
            .any(|k| k.agent == 1 && k.other == Other::Wall));
    }

    #[test]
    fn a_car_inside_the_clearance_of_an_obstacle_or_a_wall_is_an_approach_not_a_contact() {
        let c = Checker::new(&scenario());
        // The default clearance is 10 cm. Car 1's nose (2.5 m ahead of its rear axle) 5 cm
        // from the disc at (10, 0) of radius 1 (obstacle 0); car 2's side 4 cm from the top wall (y = 20).
        let cars = [car(1, 6.45, 0.0, 0.0), car(2, 0.0, 19.16, 0.0)];
        let r = c.check(&cars, 0.0);
        assert!(r.contacts.is_empty(), "{:?}", r.contacts);
        assert_eq!(r.approaches.len(), 2, "{:?}", r.approaches);
        let (a, other, d) = r.approaches[0];
        assert_eq!((a, other), (1, Other::Obstacle(0)));
        assert!((d - 0.05).abs() < 1e-9, "{d}");
        let (a, other, d) = r.approaches[1];
        assert_eq!((a, other), (2, Other::Wall));
        assert!((d - 0.04).abs() < 1e-9, "{d}");
        // Further off, nothing.
        let far = [car(1, 6.0, 0.0, 0.0), car(2, 0.0, 5.0, 0.0)];
        assert!(c.check(&far, 0.0).approaches.is_empty());
    }

    #[test]
    fn a_car_that_left_is_not_checked() {
        let c = Checker::new(&scenario());
        let mut gone = car(2, 0.0, 1.0, 0.0);
        gone.active = false;
        assert!(c
            .check(&[car(1, 0.0, 0.0, 0.0), gone], 0.0)
            .contacts
            .is_empty());
    }
}
