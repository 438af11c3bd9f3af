//! The simulation itself, without the bus: cars, obstacles, sensing, watchdog.

use ipc_types::{
    Header, ObstacleKind, ObstacleMsg, Perception, RobotState, StateFlags, Truth, TruthCar,
    MAX_AGENTS, MAX_OBSTACLES, MAX_POLYGON_VERTICES,
};
use scenarios::{Obstacle, ObstacleShape, OnGoal, Scenario};
use vehicle::{Actuation, CarState, Plant};

/// Seconds without a fresh command after which the world brakes a car (DESIGN: watchdog).
pub use ipc_types::WATCHDOG_TIMEOUT;

/// Why a car is being braked or is gone.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CarStatus {
    /// Driven by its agent's commands.
    Driven,
    /// Its agent finished (goal reached, parked): held at rest.
    Parked,
    /// It left the environment on arrival: no longer simulated.
    Left,
    /// Its agent was declared dead: braked to rest and held.
    Dead,
}

/// One simulated car.
#[derive(Debug, Clone)]
pub struct Car {
    /// Robot id.
    pub id: u32,
    /// The plant.
    pub plant: Plant,
    /// The latest command.
    pub command: Actuation,
    /// Simulated time of the tick the latest command answered; `None` before the first.
    pub command_time: Option<f64>,
    /// What drives it.
    pub status: CarStatus,
    /// True while the watchdog brakes it.
    pub watchdog: bool,
}

/// The world: every car and obstacle at the current tick.
#[derive(Debug, Clone)]
pub struct Sim {
    obstacles: Vec<Obstacle>,
    cars: Vec<Car>,
    tick: u64,
    control_dt: f64,
    substeps: u32,
    sensing_range: Option<f64>,
    on_goal: OnGoal,
}

impl Sim {
    /// The world at tick 0 of `scenario`.
    pub fn new(scenario: &Scenario) -> Self {
        let dt = scenario.timing.physics_dt;
        let cars = scenario
            .agents
            .iter()
            .map(|a| {
                let state = CarState {
                    x: a.start.x,
                    y: a.start.y,
                    theta: a.start.theta,
                    v: a.start.speed,
                    delta: 0.0,
                };
                let mut plant = Plant::new(a.vehicle, state, dt);
                // A car that starts moving keeps its speed until its agent speaks, not a dead time's
                // worth of braking.
                plant.fill_delay_line(vehicle::throttle_for_accel(&a.vehicle, a.start.speed, 0.0));
                Car {
                    id: a.id,
                    plant,
                    command: Actuation {
                        steer: 0.0,
                        throttle: vehicle::throttle_for_accel(&a.vehicle, a.start.speed, 0.0),
                    },
                    command_time: None,
                    status: CarStatus::Driven,
                    watchdog: false,
                }
            })
            .collect();
        Self {
            obstacles: scenario.obstacles.clone(),
            cars,
            tick: 0,
            control_dt: scenario.control_period(),
            substeps: scenario.physics_steps_per_control(),
            sensing_range: scenario.world.sensing_range,
            on_goal: scenario.on_goal,
        }
    }

    /// The current tick.
    pub fn tick(&self) -> u64 {
        self.tick
    }

    /// Simulated time of the current tick.
    pub fn time(&self) -> f64 {
        self.tick as f64 * self.control_dt
    }

    /// The cars.
    pub fn cars(&self) -> &[Car] {
        &self.cars
    }

    fn car_mut(&mut self, id: u32) -> Option<&mut Car> {
        self.cars.iter_mut().find(|c| c.id == id)
    }

    /// Applies a command answering the current tick.
    pub fn command(&mut self, id: u32, actuation: Actuation) {
        let now = self.time();
        if let Some(car) = self.car_mut(id) {
            if car.status == CarStatus::Driven {
                car.command = actuation;
                car.command_time = Some(now);
            }
        }
    }

    /// The agent of `id` finished at its goal: park the car, or remove it if the scenario says
    /// `on_goal = "leave"`.
    pub fn finish(&mut self, id: u32) {
        let leave = self.on_goal == OnGoal::Leave;
        if let Some(car) = self.car_mut(id) {
            if matches!(car.status, CarStatus::Driven) {
                car.status = if leave {
                    CarStatus::Left
                } else {
                    CarStatus::Parked
                };
            }
        }
    }

    /// The agent of `id` is dead: brake the car to rest and hold it.
    pub fn kill(&mut self, id: u32) {
        if let Some(car) = self.car_mut(id) {
            if car.status == CarStatus::Driven {
                car.status = CarStatus::Dead;
            }
        }
    }

    /// Ids of cars still driven by a live agent.
    pub fn driven(&self) -> Vec<u32> {
        self.cars
            .iter()
            .filter(|c| c.status == CarStatus::Driven)
            .map(|c| c.id)
            .collect()
    }

    /// Integrates one control period and moves to the next tick. A car whose latest command is
    /// older than [`WATCHDOG_TIMEOUT`] (or that never got one), or that is parked or dead, is
    /// braked at full deceleration with its steering held.
    pub fn advance(&mut self) {
        let now = self.time();
        for car in &mut self.cars {
            let stale = match car.command_time {
                Some(t) => now - t > WATCHDOG_TIMEOUT + 1e-9,
                None => false,
            };
            let actuation = match car.status {
                CarStatus::Left => continue,
                CarStatus::Driven if !stale => car.command,
                _ => Actuation::full_brake(car.plant.state().delta),
            };
            car.watchdog = stale && car.status == CarStatus::Driven;
            for _ in 0..self.substeps {
                car.plant.step(actuation);
            }
        }
        self.tick += 1;
    }

    fn flags(car: &Car) -> u32 {
        let mut flags = 0;
        if car.status != CarStatus::Left {
            flags |= StateFlags::ACTIVE;
        }
        if car.watchdog {
            flags |= StateFlags::WATCHDOG;
        }
        if car.status == CarStatus::Dead {
            flags |= StateFlags::DEAD;
        }
        flags
    }

    fn header(&self) -> Header {
        Header {
            sim_time: self.time(),
            tick: self.tick,
            ..Header::default()
        }
    }

    /// The state message of every car.
    pub fn states(&self) -> Vec<RobotState> {
        self.cars
            .iter()
            .map(|car| {
                let s = car.plant.state();
                RobotState {
                    header: self.header(),
                    id: car.id,
                    flags: Self::flags(car),
                    x: s.x,
                    y: s.y,
                    theta: s.theta,
                    v: s.v,
                    delta: s.delta,
                }
            })
            .collect()
    }

    /// What robot `id` senses now: every obstacle whose bounding disc comes within the sensing
    /// range of the rear axle (everything when the range is unlimited), at its current position.
    pub fn perception(&self, id: u32, out: &mut Perception) {
        out.header = self.header();
        out.robot = id;
        out.sensing_range = self.sensing_range.unwrap_or(-1.0);
        out.count = 0;
        let Some(car) = self.cars.iter().find(|c| c.id == id) else {
            return;
        };
        let s = car.plant.state();
        let t = self.time();
        for o in &self.obstacles {
            let c = o.center_at(t);
            if let Some(range) = self.sensing_range {
                if (c[0] - s.x).hypot(c[1] - s.y) - o.bounding_radius() > range {
                    continue;
                }
            }
            if (out.count as usize) < MAX_OBSTACLES {
                out.obstacles[out.count as usize] = obstacle_msg(o, t);
                out.count += 1;
            }
        }
    }

    /// The truth of the current tick.
    pub fn truth(&self, out: &mut Truth) {
        out.header = self.header();
        out.n_cars = self.cars.len().min(MAX_AGENTS) as u32;
        for (slot, car) in out.cars.iter_mut().zip(&self.cars) {
            let s = car.plant.state();
            *slot = TruthCar {
                id: car.id,
                flags: Self::flags(car),
                x: s.x,
                y: s.y,
                theta: s.theta,
                v: s.v,
                delta: s.delta,
            };
        }
        let t = self.time();
        out.n_obstacles = self.obstacles.len().min(MAX_OBSTACLES) as u32;
        for (slot, o) in out.obstacle_centers.iter_mut().zip(&self.obstacles) {
            *slot = o.center_at(t);
        }
    }
}

/// The bus form of obstacle `o` at time `t`.
pub fn obstacle_msg(o: &Obstacle, t: f64) -> ObstacleMsg {
    let shift = [o.velocity[0] * t, o.velocity[1] * t];
    let mut msg = ObstacleMsg {
        id: o.id,
        center: o.center_at(t),
        velocity: o.velocity,
        ..ObstacleMsg::default()
    };
    match &o.shape {
        ObstacleShape::Circle { radius, .. } => {
            msg.kind = ObstacleKind::Circle as u32;
            msg.radius = *radius;
        }
        ObstacleShape::Rect { size, angle, .. } => {
            msg.kind = ObstacleKind::Rect as u32;
            msg.size = *size;
            msg.angle = *angle;
        }
        ObstacleShape::Polygon { points } => {
            msg.kind = ObstacleKind::Polygon as u32;
            let n = points.len().min(MAX_POLYGON_VERTICES);
            msg.n_vertices = n as u32;
            for (slot, p) in msg.vertices.iter_mut().zip(points.iter().take(n)) {
                *slot = [p[0] + shift[0], p[1] + shift[1]];
            }
        }
    }
    msg
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_valid_scenario_fits_the_messages() {
        // Validation refuses what a message could not carry, so nothing is cut off here.
        assert_eq!(scenarios::MAX_OBSTACLES, MAX_OBSTACLES);
        assert_eq!(scenarios::MAX_POLYGON_POINTS, MAX_POLYGON_VERTICES);
        assert_eq!(scenarios::MAX_AGENTS as usize, MAX_AGENTS);
    }

    fn scenario(extra: &str) -> Scenario {
        let text = format!(
            r#"
name = "t"
seed = 1
duration = 10.0
{extra}
[world]
bounds = [-50.0, -50.0, 50.0, 50.0]
sensing_range = 10.0

[[obstacle]]
shape = "circle"
center = [5.0, 20.0]
radius = 1.0

[[obstacle]]
shape = "circle"
center = [30.0, 0.0]
radius = 1.0
velocity = [-1.0, 0.0]

[[agent]]
id = 1
start = {{ x = 0.0, y = 0.0, theta = 0.0, speed = 2.0 }}
goal = {{ x = 40.0, y = 0.0 }}
"#
        );
        scenarios::load_str(&text, "test").expect("test scenario is valid")
    }

    #[test]
    fn a_car_without_commands_is_braked_by_the_watchdog() {
        let mut sim = Sim::new(&scenario(""));
        sim.command(
            1,
            Actuation {
                steer: 0.0,
                throttle: 0.0,
            },
        );
        let v0 = sim.states()[0].v;
        // 0.2 s of fresh commands would keep it going; beyond that the watchdog brakes.
        for _ in 0..20 {
            sim.advance();
        }
        let s = &sim.states()[0];
        assert!(s.v < v0 - 1.0, "braked: {} -> {}", v0, s.v);
        assert_ne!(s.flags & StateFlags::WATCHDOG, 0);
    }

    #[test]
    fn a_dead_agents_car_comes_to_rest_and_is_flagged() {
        let mut sim = Sim::new(&scenario(""));
        sim.kill(1);
        for _ in 0..50 {
            sim.advance();
        }
        let s = &sim.states()[0];
        assert!(s.v.abs() < 1e-9);
        assert_ne!(s.flags & StateFlags::DEAD, 0);
        assert!(sim.driven().is_empty());
    }

    #[test]
    fn a_car_that_leaves_is_inactive_and_no_longer_moves() {
        let mut sim = Sim::new(&scenario("on_goal = \"leave\""));
        sim.finish(1);
        let before = sim.states()[0];
        sim.advance();
        let after = sim.states()[0];
        assert_eq!((before.x, after.flags & StateFlags::ACTIVE), (after.x, 0));
    }

    #[test]
    fn perception_holds_only_obstacles_within_range_at_their_current_position() {
        let mut sim = Sim::new(&scenario(""));
        let mut p = Perception::default();
        sim.perception(1, &mut p);
        assert_eq!(p.count, 0, "both obstacles start out of range");
        // The moving obstacle comes towards the car at 1 m/s: at t = 20 s its centre is at x = 10.
        sim.kill(1);
        for _ in 0..500 {
            sim.advance();
        }
        sim.perception(1, &mut p);
        assert_eq!(p.count, 1);
        assert_eq!(p.obstacles[0].id, 1);
        assert!((p.obstacles[0].center[0] - 10.0).abs() < 1e-9);
    }

    #[test]
    fn truth_lists_every_car_and_obstacle() {
        let sim = Sim::new(&scenario(""));
        let mut t = Truth::default();
        sim.truth(&mut t);
        assert_eq!((t.n_cars, t.n_obstacles), (1, 2));
        assert_eq!(t.obstacle_centers[1], [30.0, 0.0]);
    }
}
