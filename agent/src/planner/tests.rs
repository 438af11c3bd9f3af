//! Tests of the planner: validity against hand-computed cases, the propagator against the world's
//! plant, planning on small hand-made problems (driven in closed loop with the executor on a
//! plant, as the world would), properties of every committed plan, and the benchmark.

use super::*;
use crate::executor::PlanExecutor;
use proptest::prelude::*;
use scenarios::geometry::ObstacleGeometry;
use scenarios::{Bounds, Obstacle, ObstacleShape, Scenario};
use std::time::Duration;
use vehicle::{Actuation, Plant, VehicleParams};

pub(crate) fn load(text: &str) -> Scenario {
    match scenarios::load_str(text, "test.toml") {
        Ok(s) => s,
        Err(e) => panic!("test scenario does not load: {e}"),
    }
}

/// A scenario with one agent from `start` (heading east) to `goal`, in `bounds`, with extra
/// TOML (obstacles) appended.
/// One agent's scenario whose prediction steps at the world's 0.01 s, so that what the car does
/// equals what was predicted bit for bit and a test can demand it (an off-by-one tick in the
/// hand-over from plan to plan shows as a mismatch, not as noise).
pub(crate) fn one_agent(
    bounds: [f64; 4],
    start: [f64; 2],
    goal: [f64; 2],
    extra: &str,
) -> Scenario {
    one_agent_timed(
        bounds,
        start,
        goal,
        extra,
        "[timing]\nprediction_dt = 0.01\n",
    )
}

/// [`one_agent`] with `timing` as its `[timing]` table ("" for the defaults).
pub(crate) fn one_agent_timed(
    bounds: [f64; 4],
    start: [f64; 2],
    goal: [f64; 2],
    extra: &str,
    timing: &str,
) -> Scenario {
    load(&format!(
        "name = \"t\"\nseed = 3\nduration = 60.0\n{timing}[world]\nbounds = [{}, {}, {}, {}]\n\
         [[agent]]\nid = 1\nstart = {{ x = {}, y = {}, theta = 0.0 }}\ngoal = {{ x = {}, y = {} }}\n{extra}",
        bounds[0], bounds[1], bounds[2], bounds[3], start[0], start[1], goal[0], goal[1]
    ))
}

fn bounds(xmin: f64, ymin: f64, xmax: f64, ymax: f64) -> Bounds {
    Bounds {
        xmin,
        ymin,
        xmax,
        ymax,
    }
}

pub(crate) fn circle(id: u32, center: [f64; 2], radius: f64, velocity: [f64; 2]) -> Obstacle {
    Obstacle {
        id,
        shape: ObstacleShape::Circle { center, radius },
        velocity,
    }
}

pub(crate) fn rect(id: u32, center: [f64; 2], size: [f64; 2]) -> Obstacle {
    Obstacle {
        id,
        shape: ObstacleShape::Rect {
            center,
            size,
            angle: 0.0,
        },
        velocity: [0.0, 0.0],
    }
}

fn at(x: f64, y: f64, theta: f64, t: f64) -> PlanState {
    PlanState {
        x,
        y,
        theta,
        v: 0.0,
        delta: 0.0,
        t,
    }
}

/// The default car's checker: 3.0 x 1.6 with the rear axle 0.5 from the rear bumper, so at the
/// origin facing +x it covers x in [-0.5, 2.5], y in [-0.8, 0.8].
fn checker(k: &Knowledge) -> KnowledgeChecker<'_> {
    KnowledgeChecker::new(
        k,
        scenarios::geometry::Footprint::new(&VehicleParams::default()),
    )
}

fn field() -> Knowledge {
    Knowledge::new(bounds(-50.0, -50.0, 50.0, 50.0))
}

// ---- validity ----

#[test]
fn a_rectangle_obstacle_touching_the_footprint_is_invalid_and_one_just_apart_is_valid() {
    let mut k = field();
    k.set_obstacles(vec![rect(0, [3.5, 0.0], [2.0, 2.0])], 0.0);
    assert!(!checker(&k).is_valid(&at(0.0, 0.0, 0.0, 0.0)));
    let mut k = field();
    k.set_obstacles(vec![rect(0, [3.51, 0.0], [2.0, 2.0])], 0.0);
    assert!(checker(&k).is_valid(&at(0.0, 0.0, 0.0, 0.0)));
    // Turned to face north the car's front is at y = 2.5 and the square is beside it.
    assert!(checker(&k).is_valid(&at(0.0, 0.0, std::f64::consts::FRAC_PI_2, 0.0)));
}

#[test]
fn a_circle_obstacle_touching_the_footprint_is_invalid_and_one_just_apart_is_valid() {
    let mut k = field();
    k.set_obstacles(vec![circle(0, [3.5, 0.0], 1.0, [0.0, 0.0])], 0.0);
    assert!(!checker(&k).is_valid(&at(0.0, 0.0, 0.0, 0.0)));
    let mut k = field();
    k.set_obstacles(vec![circle(0, [3.51, 0.0], 1.0, [0.0, 0.0])], 0.0);
    assert!(checker(&k).is_valid(&at(0.0, 0.0, 0.0, 0.0)));
    // Off the front left corner (2.5, 0.8) along the diagonal: touching at distance 1.
    let d = 1.0 / 2f64.sqrt();
    let mut k = field();
    k.set_obstacles(
        vec![circle(0, [2.5 + d, 0.8 + d], 1.0 - 1e-9, [0.0, 0.0])],
        0.0,
    );
    assert!(checker(&k).is_valid(&at(0.0, 0.0, 0.0, 0.0)));
    let mut k = field();
    k.set_obstacles(
        vec![circle(0, [2.5 + d, 0.8 + d], 1.0 + 1e-9, [0.0, 0.0])],
        0.0,
    );
    assert!(!checker(&k).is_valid(&at(0.0, 0.0, 0.0, 0.0)));
}

#[test]
fn a_polygon_obstacle_is_tested_exactly_not_by_its_bounding_box() {
    // The triangle's corner (2.5, -1) lies 0.2 below the car's front right corner (2.5, -0.8);
    // its hypotenuse passes below the front edge: apart, although the boxes overlap.
    let tri = |dx: f64| Obstacle {
        id: 0,
        shape: ObstacleShape::Polygon {
            points: vec![[2.5 + dx, -1.0], [5.0 + dx, -1.0], [5.0 + dx, 1.0]],
        },
        velocity: [0.0, 0.0],
    };
    let mut k = field();
    k.set_obstacles(vec![tri(0.0)], 0.0);
    assert!(checker(&k).is_valid(&at(0.0, 0.0, 0.0, 0.0)));
    let mut k = field();
    k.set_obstacles(vec![tri(-0.5)], 0.0);
    assert!(!checker(&k).is_valid(&at(0.0, 0.0, 0.0, 0.0)));
}

#[test]
fn a_moving_obstacle_is_in_the_way_only_while_it_passes_and_is_anchored_in_absolute_time() {
    // A disc of radius 1 rising along x = 1 at 1 m/s, sensed at t = 5 at (1, -5): at absolute
    // time t it is at (1, t - 10). It touches the car's right side (y = -0.8) at t = 8.2 and
    // leaves its left side at t = 11.8.
    let mut k = field();
    assert_eq!(
        k.set_obstacles(vec![circle(7, [1.0, -5.0], 1.0, [0.0, 1.0])], 5.0),
        1
    );
    let c = checker(&k);
    for (t, valid) in [
        (0.0, true),
        (8.19, true),
        (8.21, false),
        (10.0, false),
        (11.79, false),
        (11.81, true),
    ] {
        assert_eq!(c.is_valid(&at(0.0, 0.0, 0.0, t)), valid, "t = {t}");
    }
    // Sensed again later at its new place: the same track, not a new obstacle.
    assert_eq!(
        k.set_obstacles(vec![circle(7, [1.0, 2.0], 1.0, [0.0, 1.0])], 12.0),
        0
    );
    assert!(!checker(&k).is_valid(&at(0.0, 0.0, 0.0, 10.0)));
}

#[test]
fn an_other_agents_trajectory_is_in_the_way_only_at_some_times_and_stays_at_its_last_point() {
    // The other car drives along y = 0 from x = -20 (t = 0) to x = 20 (t = 40) at 1 m/s.
    let points: Vec<_> = (0..=40)
        .map(|i| ipc_types::TrajectoryPoint {
            t: i as f64,
            x: -20.0 + i as f64,
            y: 0.0,
            theta: 0.0,
            v: 1.0,
        })
        .collect();
    let other = |points: Vec<ipc_types::TrajectoryPoint>| OtherTrajectory {
        points,
        length: 3.0,
        width: 1.6,
        rear_overhang: 0.5,
        safety_distance: 2.0,
    };
    let mut k = field();
    k.set_other(2, other(points.clone()));
    // Our car at y = 3: its right side y = 2.2 is 1.4 from the other's left side y = 0.8.
    let c = checker(&k);
    assert!(c.is_valid(&at(0.0, 3.0, 0.0, 0.0)), "far away at t = 0");
    assert!(
        !c.is_valid(&at(0.0, 3.0, 0.0, 20.0)),
        "alongside at t = 20, closer than 2 m"
    );
    assert!(
        c.is_valid(&at(0.0, 3.0, 0.0, 45.0)),
        "stays at x = 20 after its end"
    );
    // Just beyond and just within the safety distance when alongside.
    // (At y = 3.6 our right side y = 2.8 is exactly 2 m from theirs.)
    assert!(c.is_valid(&at(0.0, 3.6 + 0.01, 0.0, 20.0)));
    assert!(!c.is_valid(&at(0.0, 3.6 - 0.01, 0.0, 20.0)));
    // A trajectory that ends at x = 0 (t = 20) blocks the spot for ever after.
    k.set_other(2, other(points[..=20].to_vec()));
    assert!(!checker(&k).is_valid(&at(0.0, 3.0, 0.0, 100.0)));
    k.remove_other(2);
    assert!(checker(&k).is_valid(&at(0.0, 3.0, 0.0, 100.0)));
}

#[test]
fn the_bounds_are_walls_no_footprint_may_cross() {
    let k = Knowledge::new(bounds(0.0, -5.0, 20.0, 5.0));
    let c = checker(&k);
    assert!(
        c.is_valid(&at(0.5, 0.0, 0.0, 0.0)),
        "rear bumper touching the wall at x = 0"
    );
    assert!(!c.is_valid(&at(0.49, 0.0, 0.0, 0.0)));
    assert!(c.is_valid(&at(10.0, 4.2, 0.0, 0.0)));
    assert!(!c.is_valid(&at(10.0, 4.21, 0.0, 0.0)));
    assert!(
        !c.is_valid(&at(10.0, 3.8, 0.5, 0.0)),
        "turned, a corner pokes out"
    );
    assert!(!c.is_valid(&at(f64::NAN, 0.0, 0.0, 0.0)));
}

#[test]
fn set_obstacles_counts_only_new_ids_and_keeps_obstacles_out_of_range() {
    let mut k = field();
    assert_eq!(
        k.set_obstacles(
            vec![
                circle(1, [10.0, 0.0], 1.0, [0.0, 0.0]),
                circle(2, [20.0, 0.0], 1.0, [0.0, 0.0])
            ],
            0.0
        ),
        2
    );
    let rev = k.static_revision();
    assert_eq!(
        k.set_obstacles(vec![circle(1, [10.0, 0.0], 1.0, [0.0, 0.0])], 1.0),
        0
    );
    assert_eq!(k.static_revision(), rev, "nothing changed");
    assert_eq!(
        k.obstacles().count(),
        2,
        "obstacle 2 is out of range, not gone"
    );
    assert_eq!(
        k.set_obstacles(vec![circle(3, [f64::NAN, 0.0], 1.0, [0.0, 0.0])], 1.0),
        0,
        "garbage is ignored"
    );
}

// ---- propagator ----

#[test]
fn the_propagator_matches_the_worlds_plant_under_the_same_commands_over_five_seconds() {
    // At the world's own step (the default) the two agree bit for bit; at a 0.04 s prediction
    // step (the control period, one model step a tick) within 1 mm and 1 mrad.
    for (timing, tolerance) in [("", 1e-9), ("[timing]\nprediction_dt = 0.04\n", 1e-3)] {
        let scenario = one_agent_timed(
            [0.0, -20.0, 60.0, 20.0],
            [2.0, 0.0],
            [50.0, 0.0],
            "",
            timing,
        );
        let err = propagator_against_world(&scenario);
        assert!(
            err <= tolerance,
            "{timing:?}: world and prediction differ by {err}"
        );
    }
}

/// The largest difference of any state component over 5 s between the planner's propagator
/// and the world's plant driven by the commands the propagator issued.
fn propagator_against_world(scenario: &Scenario) -> f64 {
    let spec = &scenario.agents[0];
    let (guidance, speed) = match crate::planner::controllers(spec, &scenario.control) {
        Ok(c) => c,
        Err(e) => panic!("{e}"),
    };
    let dt = scenario.control_period();
    let prop = ClosedLoopPropagator::new(
        spec.vehicle,
        ControllerMemory { guidance, speed },
        dt,
        scenario.timing.prediction_dt,
        0.5,
    );
    let root = PlanState {
        x: 2.0,
        y: 0.0,
        theta: 0.3,
        v: 1.0,
        delta: 0.1,
        t: 0.0,
    };
    let memory = prop.fresh_memory(&root);
    let Some(leg) = prop.leg_to([2.0, 0.0], [30.0, 8.0], 1.0) else {
        panic!("a leg")
    };
    let mut predicted = Vec::new();
    let mut commands = Vec::new();
    let ticks = (5.0 / dt).round() as usize;
    let ran = prop.rollout(&memory, &leg, true).run(ticks, |s, step| {
        predicted.push(*s);
        commands.push(step.actuation);
        true
    });
    assert_eq!(ran, ticks);
    // The world: its own plant, the same commands, held for its substeps.
    let mut world = Plant::new(spec.vehicle, root.car(), scenario.timing.physics_dt);
    let substeps = scenario.physics_steps_per_control();
    let mut worst = 0.0f64;
    for (cmd, want) in commands.iter().zip(&predicted) {
        for _ in 0..substeps {
            world.step(*cmd);
        }
        let got = world.state();
        worst = [
            got.x - want.x,
            got.y - want.y,
            got.theta - want.theta,
            got.v - want.v,
            got.delta - want.delta,
        ]
        .iter()
        .fold(worst, |m, e| m.max(e.abs()));
    }
    assert!(
        world.state().x > 10.0,
        "the car drove: x = {}",
        world.state().x
    );
    worst
}

// ---- closed-loop driving: planner + executor + a plant as the world ----

/// What a drive did.
pub(crate) struct Drive {
    pub(crate) reached: bool,
    pub(crate) time: f64,
    /// The smallest clearance of the true car from the true obstacles and walls (0 on contact).
    pub(crate) collided: bool,
    pub(crate) plans: usize,
    pub(crate) statuses: Vec<PlannerStatus>,
    /// Ticks where the executed state differed from the committed prediction by more than 1e-9.
    pub(crate) mismatches: usize,
    /// The largest such difference (position or speed), m or m/s.
    pub(crate) max_mismatch: f64,
}

/// Drives agent 1 of `scenario` to its goal: each planning tick the planner roots at the
/// executor's prediction a planning period ahead (the measured state on the first cycle), with
/// every obstacle sensed at its current place; the world integrates a plant from the commands.
pub(crate) fn drive(scenario: &Scenario, budget: u32, max_time: f64) -> Drive {
    let spec = &scenario.agents[0];
    let mut planner = match ClRrt::new(spec, scenario) {
        Ok(p) => p,
        Err(e) => panic!("{e}"),
    };
    let (guidance, speed) = match crate::planner::controllers(spec, &scenario.control) {
        Ok(c) => c,
        Err(e) => panic!("{e}"),
    };
    let dt = scenario.control_period();
    let mut executor = PlanExecutor::new(guidance, speed, dt);
    let start = vehicle::CarState {
        x: spec.start.x,
        y: spec.start.y,
        theta: spec.start.theta,
        ..Default::default()
    };
    let mut world = Plant::new(spec.vehicle, start, scenario.timing.physics_dt);
    let substeps = scenario.physics_steps_per_control();
    let mut knowledge = Knowledge::new(scenario.world.bounds);
    let footprint = scenarios::geometry::Footprint::new(&spec.vehicle);
    let geometry: Vec<ObstacleGeometry> = scenario
        .obstacles
        .iter()
        .map(ObstacleGeometry::new)
        .collect();
    let mut out = Drive {
        reached: false,
        time: 0.0,
        collided: false,
        plans: 0,
        statuses: Vec::new(),
        mismatches: 0,
        max_mismatch: 0.0,
    };
    let ticks = (max_time / dt).round() as u64;
    for tick in 0..ticks {
        let t = tick as f64 * dt;
        let s = world.state();
        if let Some(p) = executor.predicted_state_at(t) {
            if executor.current_plan().is_some() {
                let err = (p.x - s.x)
                    .abs()
                    .max((p.y - s.y).abs())
                    .max((p.v - s.v).abs());
                if err > 1e-9 {
                    out.mismatches += 1;
                }
                out.max_mismatch = out.max_mismatch.max(err);
            }
        }
        let fp = footprint.at(s.x, s.y, s.theta);
        if !fp.inside(&scenario.world.bounds) || geometry.iter().any(|o| o.intersects(&fp, t)) {
            out.collided = true;
        }
        let g = &spec.goal;
        if (s.x - g.x).hypot(s.y - g.y) <= g.radius && s.v < 0.05 {
            out.reached = true;
            out.time = t;
            break;
        }
        if ipc_types::is_plan_tick(tick, scenario.timing.control_hz, scenario.timing.plan_hz) {
            let sensed: Vec<Obstacle> = scenario
                .obstacles
                .iter()
                .map(|o| {
                    let c = o.center_at(t);
                    let d = [c[0] - o.shape.center()[0], c[1] - o.shape.center()[1]];
                    o.translated(d)
                })
                .collect();
            knowledge.set_obstacles(sensed, t);
            let root = executor
                .predicted_state_at(t + scenario.plan_period())
                .unwrap_or_else(|| PlanState::from_car(&s, t));
            let result = planner.cycle(root, &knowledge, &ExtensionBudget(budget));
            out.statuses.push(result.status);
            match result.plan {
                Some(plan) => {
                    check_plan(&plan, &root, &knowledge, &spec.vehicle);
                    executor.commit(plan);
                    out.plans += 1;
                }
                None => {
                    let plan = planner.emergency_stop_plan(PlanState::from_car(&s, t), None);
                    executor.commit(plan);
                }
            }
        }
        let step = executor.command(t, &s);
        for _ in 0..substeps {
            world.step(step.actuation);
        }
    }
    out
}

/// The invariants of a committed plan, checked independently of the planner's checker: it
/// starts at the root, is a tick apart, fits the capacity, ends at rest, and every footprint is
/// inside the bounds and clear of every known obstacle at its time.
pub(crate) fn check_plan(
    plan: &Plan,
    root: &PlanState,
    knowledge: &Knowledge,
    car: &VehicleParams,
) {
    let traj = &plan.trajectory;
    assert!(
        !traj.is_empty() && traj.len() <= PLAN_CAPACITY,
        "{} points",
        traj.len()
    );
    assert_eq!(traj.len(), plan.steering.len());
    let first = traj[0];
    assert!(
        (first.t - root.t).abs() < 1e-9 && first.x == root.x && first.y == root.y,
        "starts at the root"
    );
    assert_eq!(traj[traj.len() - 1].v, 0.0, "ends at rest");
    for w in traj.windows(2) {
        assert!((w[1].t - w[0].t - 0.04).abs() < 1e-6, "a tick apart");
    }
    let footprint = scenarios::geometry::Footprint::new(car);
    let geometry: Vec<ObstacleGeometry> =
        knowledge.obstacles().map(ObstacleGeometry::new).collect();
    for p in traj.iter().skip(1) {
        let fp = footprint.at(p.x, p.y, p.theta);
        assert!(fp.inside(knowledge.bounds()), "leaves the bounds at {p:?}");
        for o in &geometry {
            assert!(!o.intersects(&fp, p.t), "hits obstacle {} at {p:?}", o.id());
        }
    }
    if let Some(legs_end) = plan.legs.last() {
        assert_eq!(legs_end.steps, None, "the last leg runs to rest");
    }
    let ticks: usize = plan.legs.iter().filter_map(|l| l.steps).sum();
    assert!(ticks < traj.len().max(1), "leg steps fit the trajectory");
}

#[test]
fn a_car_in_an_open_field_plans_and_drives_to_its_goal() {
    let scenario = one_agent([0.0, -15.0, 60.0, 15.0], [3.0, 0.0], [50.0, 4.0], "");
    let d = drive(&scenario, 100, 40.0);
    assert!(d.reached, "statuses {:?}", d.statuses);
    assert!(!d.collided);
    assert_eq!(d.mismatches, 0, "the car did what was predicted");
    assert!(d.time < 25.0, "took {} s", d.time);
}

/// The open road of the prediction-step tests, predicted at the control period (0.04 s).
fn coarse_road() -> Scenario {
    one_agent_timed(
        [0.0, -15.0, 60.0, 15.0],
        [3.0, 0.0],
        [50.0, 4.0],
        "",
        "[timing]\nprediction_dt = 0.04\n",
    )
}

#[test]
fn the_checked_footprint_keeps_the_scenarios_clearance_and_a_coarser_prediction_its_floor() {
    let mut exact = one_agent([0.0, -15.0, 60.0, 15.0], [3.0, 0.0], [50.0, 4.0], "");
    let mut coarse = coarse_road();
    let car = scenarios::geometry::Footprint::new(&exact.agents[0].vehicle);
    let grown_by = |s: &Scenario| match ClRrt::new(&s.agents[0], s) {
        Ok(p) => {
            let [hx, hy] = p.checked_footprint().half_extents();
            let [cx, cy] = car.half_extents();
            assert!(
                (hx - cx - (hy - cy)).abs() < 1e-12,
                "grown alike on every side"
            );
            hx - cx
        }
        Err(e) => panic!("{e}"),
    };
    // The scenario's clearance, whatever the prediction step...
    for s in [&exact, &coarse] {
        assert!((grown_by(s) - scenarios::DEFAULT_CLEARANCE).abs() < 1e-12);
    }
    // ...and with none asked for, the exact prediction keeps none, a coarser one its floor.
    exact.planner.clearance = 0.0;
    coarse.planner.clearance = 0.0;
    assert_eq!(grown_by(&exact), 0.0);
    assert!((grown_by(&coarse) - Tuning::DEFAULT.prediction_clearance).abs() < 1e-12);
}

#[test]
fn at_a_control_period_prediction_step_the_car_stays_within_a_millimetre_of_every_prediction() {
    let scenario = coarse_road();
    assert_eq!(scenario.timing.prediction_dt, scenario.control_period());
    let d = drive(&scenario, 100, 40.0);
    assert!(d.reached && !d.collided, "statuses {:?}", d.statuses);
    assert!(d.mismatches > 0, "a coarser model is not bit-exact");
    assert!(d.max_mismatch < 1e-3, "off by {}", d.max_mismatch);
}

#[test]
fn a_car_finds_the_gap_in_a_wall_and_drives_through_it() {
    // A wall across the field at x = 25 with a 5 m gap from y = 4 to y = 9, off the straight
    // line from the start to the goal.
    let wall = "[[obstacle]]\nshape = \"rect\"\ncenter = [25.0, -5.5]\nsize = [1.0, 19.0]\n\
                [[obstacle]]\nshape = \"rect\"\ncenter = [25.0, 12.0]\nsize = [1.0, 6.0]\n";
    let scenario = one_agent([0.0, -15.0, 60.0, 15.0], [3.0, 0.0], [50.0, 0.0], wall);
    let d = drive(&scenario, 100, 60.0);
    assert!(d.reached, "statuses {:?}", d.statuses);
    assert!(!d.collided);
    assert_eq!(d.mismatches, 0);
}

#[test]
fn a_car_lets_a_crossing_obstacle_pass_or_goes_around_it() {
    // A disc of radius 1.5 crossing the straight line at x = 25 at 1.5 m/s, on the line at
    // t = 8 s, about when the car would get there.
    let crossing = "[[obstacle]]\nshape = \"circle\"\ncenter = [25.0, -12.0]\nradius = 1.5\nvelocity = [0.0, 1.5]\n";
    let scenario = one_agent([0.0, -15.0, 60.0, 15.0], [3.0, 0.0], [50.0, 0.0], crossing);
    let d = drive(&scenario, 100, 60.0);
    assert!(d.reached, "statuses {:?}", d.statuses);
    assert!(!d.collided);
    assert_eq!(d.mismatches, 0);
}

#[test]
fn a_goal_further_than_one_plan_reaches_is_driven_to_plan_by_plan() {
    // 130 m at 4 m/s is more than the 20 s a trajectory holds.
    let scenario = one_agent([0.0, -10.0, 140.0, 10.0], [3.0, 0.0], [133.0, 0.0], "");
    let d = drive(&scenario, 100, 90.0);
    assert!(d.reached, "statuses {:?}", d.statuses);
    assert!(!d.collided);
    assert_eq!(d.mismatches, 0);
}

/// The built-in scenario `name`.
pub(crate) fn builtin(name: &str) -> scenarios::Scenario {
    match scenarios::load_named(name) {
        Ok(s) => s,
        Err(e) => panic!("{e}"),
    }
}

/// Plans for the only car of `name` from its start, the whole map known and the car
/// standing, in cycles of the scenario's budget as the planner benchmark runs them, for
/// each of `seeds`; each must find a path to the goal within `cycles` cycles, and its plan
/// is checked independently of the planner.
pub(crate) fn seeds_plan_within(name: &str, seeds: std::ops::RangeInclusive<u64>, cycles: usize) {
    let s = builtin(name);
    let mut k = Knowledge::new(s.world.bounds);
    k.set_obstacles(s.obstacles.clone(), 0.0);
    let budget = AnyOf(ExtensionBudget(s.planner.extensions), FirstSolution);
    for seed in seeds {
        let Ok(mut p) = ClRrt::with_seed(&s.agents[0], &s, seed) else {
            panic!("planner")
        };
        let found = (0..cycles).find_map(|_| {
            let r = p.cycle(start_of(&s), &k, &budget);
            (r.status == PlannerStatus::ExactSolution).then_some(r.plan)
        });
        let Some(Some(plan)) = found else {
            panic!("{name}, seed {seed}: no plan in {cycles} cycles")
        };
        check_plan(&plan, &start_of(&s), &k, &s.agents[0].vehicle);
    }
}

#[test]
fn goal_samples_still_leave_from_nodes_that_can_stop_once_legs_cross_the_goal_at_speed() {
    // Out of the U-turn bay, legs pass over the goal at speed in all directions: its nearest
    // 48 nodes are then all too near to brake in, and only a wider ring finds one that can
    // stop there (seed 3 needed three cycles of 200 extensions without it).
    seeds_plan_within("narrow_uturn", 1..=20, 2);
}

// ---- cycle semantics ----

pub(crate) fn planner_for(scenario: &Scenario) -> ClRrt {
    match ClRrt::new(&scenario.agents[0], scenario) {
        Ok(p) => p,
        Err(e) => panic!("{e}"),
    }
}

pub(crate) fn start_of(scenario: &Scenario) -> PlanState {
    let s = scenario.agents[0].start;
    PlanState {
        x: s.x,
        y: s.y,
        theta: s.theta,
        v: s.speed,
        delta: 0.0,
        t: 0.0,
    }
}

#[test]
fn the_same_seed_gives_the_same_plans_and_another_seed_other_ones() {
    // A wall across the straight line (which the direct chain alone would drive, whatever the
    // seed), with a gap to find.
    let wall = "[[obstacle]]\nshape = \"rect\"\ncenter = [25.0, -5.5]\nsize = [1.0, 19.0]\n\
                [[obstacle]]\nshape = \"rect\"\ncenter = [25.0, 12.0]\nsize = [1.0, 6.0]\n";
    let scenario = one_agent([0.0, -15.0, 60.0, 15.0], [3.0, 0.0], [50.0, 0.0], wall);
    let mut k = Knowledge::new(scenario.world.bounds);
    k.set_obstacles(scenario.obstacles.clone(), 0.0);
    let run = |seed: u64| {
        let Ok(mut p) = ClRrt::with_seed(&scenario.agents[0], &scenario, seed) else {
            panic!("planner")
        };
        (0..3)
            .map(|_| p.cycle(start_of(&scenario), &k, &ExtensionBudget(60)).plan)
            .collect::<Vec<_>>()
    };
    assert_eq!(run(5), run(5));
    assert_ne!(run(5), run(6));
}

#[test]
fn with_no_extensions_the_committed_plan_survives_the_next_cycle() {
    let scenario = one_agent([0.0, -15.0, 60.0, 15.0], [3.0, 0.0], [50.0, 4.0], "");
    let k = Knowledge::new(scenario.world.bounds);
    let mut planner = planner_for(&scenario);
    let first = planner.cycle(start_of(&scenario), &k, &ExtensionBudget(200));
    let Some(plan) = first.plan else {
        panic!("no first plan: {:?}", first.status)
    };
    // Root three ticks on, where the car will be; nothing new is grown.
    let Some(root) = plan.state(3) else {
        panic!("short plan")
    };
    let second = planner.cycle(root, &k, &ExtensionBudget(0));
    let Some(next) = second.plan else {
        panic!("the plan did not survive: {:?}", second.status)
    };
    assert_eq!(second.stats.pruned, 0);
    // The committed plan's tail, tick for tick, unless the direct chain from the new root
    // (tried every cycle, whatever the budget) arrives sooner (here it does, by 4 ticks).
    let tail = &plan.trajectory[3..];
    if next.trajectory.as_slice() != tail {
        let arrival = |t: &[ipc_types::TrajectoryPoint]| t.last().map(|p| p.t);
        assert!(
            arrival(&next.trajectory) < arrival(tail),
            "a different plan that arrives no sooner: {:?} against {:?}",
            arrival(&next.trajectory),
            arrival(tail)
        );
    }
}

#[test]
fn a_new_obstacle_on_the_committed_path_is_pruned_and_the_next_plan_avoids_it() {
    let scenario = one_agent([0.0, -15.0, 60.0, 15.0], [3.0, 0.0], [30.0, 0.0], "");
    let mut k = Knowledge::new(scenario.world.bounds);
    let mut planner = planner_for(&scenario);
    let mut plan = None;
    for _ in 0..10 {
        let r = planner.cycle(start_of(&scenario), &k, &ExtensionBudget(200));
        if r.status == PlannerStatus::ExactSolution {
            plan = r.plan;
            break;
        }
    }
    let Some(plan) = plan else {
        panic!("no plan to the goal")
    };
    // A disc right on the committed trajectory, halfway.
    let mid = plan.trajectory[plan.trajectory.len() / 2];
    k.set_obstacles(vec![circle(9, [mid.x, mid.y], 1.0, [0.0, 0.0])], 0.0);
    let Some(root) = plan.state(3) else {
        panic!("short plan")
    };
    let r = planner.cycle(root, &k, &ExtensionBudget(200));
    assert!(r.stats.pruned > 0, "nothing was pruned");
    let Some(next) = r.plan else {
        panic!("no plan around the new obstacle: {:?}", r.status)
    };
    check_plan(&next, &root, &k, &scenario.agents[0].vehicle);
}

#[test]
fn a_root_inside_an_obstacle_is_an_invalid_start_without_a_plan() {
    let scenario = one_agent([0.0, -15.0, 60.0, 15.0], [3.0, 0.0], [50.0, 0.0], "");
    let mut k = Knowledge::new(scenario.world.bounds);
    k.set_obstacles(vec![circle(0, [4.0, 0.0], 1.0, [0.0, 0.0])], 0.0);
    let mut planner = planner_for(&scenario);
    let r = planner.cycle(start_of(&scenario), &k, &ExtensionBudget(50));
    assert_eq!(r.status, PlannerStatus::InvalidStart);
    assert!(r.needs_emergency_stop());
    let r = planner.cycle(
        PlanState {
            x: f64::NAN,
            ..start_of(&scenario)
        },
        &k,
        &ExtensionBudget(50),
    );
    assert_eq!(r.status, PlannerStatus::InvalidStart);
}

#[test]
fn a_car_boxed_in_at_rest_holds_where_it_stands() {
    // Walls all around, a little more than the car's size.
    // The car covers x in [1, 4], y in [-0.8, 0.8]; the walls leave 0.2 m all round.
    let box_walls = "[[obstacle]]\nshape = \"rect\"\ncenter = [3.0, 1.5]\nsize = [6.0, 1.0]\n\
                     [[obstacle]]\nshape = \"rect\"\ncenter = [3.0, -1.5]\nsize = [6.0, 1.0]\n\
                     [[obstacle]]\nshape = \"rect\"\ncenter = [4.7, 0.0]\nsize = [1.0, 2.0]\n";
    let scenario = one_agent([0.0, -15.0, 60.0, 15.0], [1.5, 0.0], [50.0, 0.0], box_walls);
    let mut k = Knowledge::new(scenario.world.bounds);
    k.set_obstacles(scenario.obstacles.clone(), 0.0);
    let mut planner = planner_for(&scenario);
    let r = planner.cycle(start_of(&scenario), &k, &ExtensionBudget(100));
    let Some(plan) = r.plan else {
        panic!("no hold plan: {:?}", r.status)
    };
    assert_eq!(r.status, PlannerStatus::Timeout);
    assert!(plan.legs.is_empty(), "it holds");
    assert_eq!(plan.trajectory.len(), 1);
}

/// A lane 3 m wide from x = 0 to `end` (a wall across it there when `closed`), too narrow
/// for the car to turn in.
pub(crate) fn lane(end: f64, closed: bool) -> String {
    let mut walls = format!(
        "[[obstacle]]\nshape = \"rect\"\ncenter = [{c}, 2.0]\nsize = [{end}, 1.0]\n\
         [[obstacle]]\nshape = \"rect\"\ncenter = [{c}, -2.0]\nsize = [{end}, 1.0]\n",
        c = end / 2.0
    );
    if closed {
        walls.push_str(&format!(
            "[[obstacle]]\nshape = \"rect\"\ncenter = [{}, 0.0]\nsize = [1.0, 5.0]\n",
            end + 0.5
        ));
    }
    walls
}

#[test]
fn a_moving_car_whose_every_safe_end_is_a_dead_end_gets_no_plan_and_brakes() {
    // Driving at 3 m/s up a blind lane, its front 7.5 m from the end wall: wherever it comes to
    // rest it can neither go straight on nor turn (no reverse gear), so every rest spot the tree
    // finds is a dead end. It must brake where it is, not drive on to the wall.
    let moving = |x: f64, v: f64, closed: bool| {
        let scenario = one_agent(
            [0.0, -15.0, 60.0, 15.0],
            [x, 0.0],
            [50.0, 0.0],
            &lane(24.0, closed),
        );
        let mut k = Knowledge::new(scenario.world.bounds);
        k.set_obstacles(scenario.obstacles.clone(), 0.0);
        let mut planner = planner_for(&scenario);
        let root = PlanState {
            v,
            ..start_of(&scenario)
        };
        planner.cycle(root, &k, &ExtensionBudget(300))
    };
    let blind = moving(14.0, 3.0, true);
    assert!(
        blind.plan.is_none(),
        "a plan into the dead end: {:?}",
        blind.status
    );
    assert!(blind.stats.dead_end);
    assert!(blind.needs_emergency_stop());
    // The same lane open at its end: the car drives on.
    let open = moving(14.0, 3.0, false);
    assert!(
        open.plan.is_some(),
        "no plan up the open lane: {:?}",
        open.status
    );
    assert!(!open.stats.dead_end);
    // At full speed 1.5 m from the wall it cannot stop short at all: no safe end, which is
    // not a dead end.
    let late = moving(20.0, 4.0, true);
    assert!(late.plan.is_none());
    assert!(!late.stats.dead_end);
}

#[test]
fn an_extension_budget_and_a_wall_clock_budget_both_end_a_cycle() {
    let scenario = one_agent([0.0, -15.0, 60.0, 15.0], [3.0, 0.0], [50.0, 4.0], "");
    let k = Knowledge::new(scenario.world.bounds);
    let mut planner = planner_for(&scenario);
    let r = planner.cycle(start_of(&scenario), &k, &ExtensionBudget(17));
    assert!(
        (17..=18).contains(&r.stats.extensions),
        "{} extensions",
        r.stats.extensions
    );
    let budget = WallClockBudget(Duration::from_millis(30));
    let r = planner.cycle(start_of(&scenario), &k, &budget);
    assert!(
        r.stats.elapsed < Duration::from_millis(500),
        "took {:?}",
        r.stats.elapsed
    );
    assert!(r.stats.extensions > 0);
    let r = planner.cycle(
        start_of(&scenario),
        &k,
        &AnyOf(ExtensionBudget(1_000_000), FirstSolution),
    );
    assert_eq!(r.status, PlannerStatus::ExactSolution);
}

#[test]
fn widening_the_sampler_spreads_its_angles_and_shortens_its_radii() {
    let settings = scenarios::PlannerSettings {
        goal_bias: 0.0,
        uniform_share: 0.0,
        ..Default::default()
    };
    let goal = scenarios::Goal {
        x: 50.0,
        y: 0.0,
        radius: 1.5,
    };
    let mut sampler = GaussianSampler::new(&settings, goal, bounds(-100.0, -100.0, 100.0, 100.0));
    let origin = PlanState::default();
    let spread = |sampler: &mut GaussianSampler| {
        let mut rng = PlannerRng::new(1, 1);
        let samples: Vec<Sample> = (0..4000)
            .map(|_| sampler.sample(&mut rng, &origin, None))
            .collect();
        let angle = samples
            .iter()
            .map(|s| s.point[1].atan2(s.point[0]).abs())
            .sum::<f64>()
            / 4000.0;
        let radius = samples
            .iter()
            .map(|s| s.point[0].hypot(s.point[1]))
            .sum::<f64>()
            / 4000.0;
        assert!(samples.iter().all(|s| s.kind == SampleKind::Gaussian));
        (angle, radius)
    };
    let (a0, r0) = spread(&mut sampler);
    // E|sigma n| = sigma sqrt(2 / pi); E r = sigma_r sqrt(2 / pi) + r0.
    assert!(
        (a0 - 0.6 * (2.0 / std::f64::consts::PI).sqrt()).abs() < 0.05,
        "mean |angle| {a0}"
    );
    assert!(
        (r0 - (8.0 * (2.0 / std::f64::consts::PI).sqrt() + 2.0)).abs() < 0.4,
        "mean radius {r0}"
    );
    sampler.widen(2.0, 0.5);
    let (a1, r1) = spread(&mut sampler);
    assert!(a1 > 1.6 * a0 && (r1 - 0.5 * r0).abs() < 0.3, "{a1} {r1}");
    sampler.widen(1.0, 1.0);
    assert_eq!(spread(&mut sampler), (a0, r0));
}

/// Settings whose samples are all Gaussian, `share` of them about the frontier.
fn gaussian_only(frontier_share: f64) -> scenarios::PlannerSettings {
    scenarios::PlannerSettings {
        goal_bias: 0.0,
        uniform_share: 0.0,
        frontier_share,
        ..Default::default()
    }
}

#[test]
fn while_unsolved_the_frontier_share_of_gaussian_samples_centres_on_the_frontier() {
    let settings = gaussian_only(0.3);
    let goal = scenarios::Goal {
        x: 90.0,
        y: 0.0,
        radius: 1.5,
    };
    let mut sampler = GaussianSampler::new(&settings, goal, bounds(-100.0, -100.0, 200.0, 100.0));
    let root = PlanState::default();
    // 100 m east, facing north: its samples lie north of it, the root's east of the root.
    let frontier = PlanState {
        x: 100.0,
        theta: std::f64::consts::FRAC_PI_2,
        ..PlanState::default()
    };
    let mut rng = PlannerRng::new(1, 1);
    let near_frontier = |s: &Sample| s.point[0] > 50.0;
    let with: Vec<Sample> = (0..5000)
        .map(|_| sampler.sample(&mut rng, &root, Some(&frontier)))
        .collect();
    let share = with.iter().filter(|s| near_frontier(s)).count() as f64 / 5000.0;
    assert!(
        (share - 0.3).abs() < 0.03,
        "share about the frontier {share}"
    );
    let north = with
        .iter()
        .filter(|s| near_frontier(s))
        .filter(|s| s.point[1] > 0.0)
        .count() as f64
        / with.iter().filter(|s| near_frontier(s)).count() as f64;
    assert!(north > 0.9, "ahead of the frontier's heading: {north}");
    // Solved (no frontier): all about the root.
    let without: Vec<Sample> = (0..2000)
        .map(|_| sampler.sample(&mut rng, &root, None))
        .collect();
    assert!(without.iter().all(|s| !near_frontier(s)));
}

/// The Gaussian-only sampler (`frontier_share`) with its goal 30 m behind and to the left of
/// a car at the origin facing east (a U-turn bay).
fn sampler_with_goal_behind(frontier_share: f64) -> GaussianSampler {
    let goal = scenarios::Goal {
        x: -20.0,
        y: 20.0,
        radius: 1.5,
    };
    GaussianSampler::new(
        &gaussian_only(frontier_share),
        goal,
        bounds(-100.0, -100.0, 200.0, 100.0),
    )
}

/// The mean bearing from `from` of 4000 samples with root `root` and frontier `frontier`.
fn mean_bearing(
    sampler: &mut GaussianSampler,
    rng: &mut PlannerRng,
    root: &PlanState,
    frontier: Option<&PlanState>,
    from: &PlanState,
) -> f64 {
    let (mut sx, mut sy) = (0.0, 0.0);
    for _ in 0..4000 {
        let s = sampler.sample(rng, root, frontier);
        let a = (s.point[1] - from.y).atan2(s.point[0] - from.x);
        sx += a.cos();
        sy += a.sin();
    }
    sy.atan2(sx)
}

#[test]
fn a_frontier_facing_away_from_the_goal_samples_toward_it() {
    // Every Gaussian sample about the frontier node, at the origin facing east: they spread
    // about the bearing to the goal.
    let mut sampler = sampler_with_goal_behind(1.0);
    let away = PlanState::default();
    let mut rng = PlannerRng::new(1, 1);
    let toward_goal = 3.0 * std::f64::consts::FRAC_PI_4;
    let a = mean_bearing(&mut sampler, &mut rng, &away, Some(&away), &away);
    assert!((a - toward_goal).abs() < 0.1, "{a}");
    // Facing the goal's side (less than a right angle off), they spread about its heading.
    let north = PlanState {
        theta: std::f64::consts::FRAC_PI_2,
        ..PlanState::default()
    };
    let a = mean_bearing(&mut sampler, &mut rng, &away, Some(&north), &north);
    assert!((a - std::f64::consts::FRAC_PI_2).abs() < 0.1, "{a}");
}

#[test]
fn a_root_facing_away_from_the_goal_samples_toward_it_until_a_path_is_known() {
    // No frontier share: every Gaussian sample is about the root (a car facing a dead end).
    let mut sampler = sampler_with_goal_behind(0.0);
    let root = PlanState::default();
    let mut rng = PlannerRng::new(1, 1);
    // While no path is known (a frontier is given) they spread about the bearing to the goal.
    let a = mean_bearing(&mut sampler, &mut rng, &root, Some(&root), &root);
    assert!((a - 3.0 * std::f64::consts::FRAC_PI_4).abs() < 0.1, "{a}");
    // Once one is, about the car's heading, as eq. 35 has them.
    let a = mean_bearing(&mut sampler, &mut rng, &root, None, &root);
    assert!(a.abs() < 0.1, "{a}");
}

#[test]
fn goal_and_uniform_samples_come_in_their_shares() {
    let settings = scenarios::PlannerSettings {
        goal_bias: 0.2,
        uniform_share: 0.3,
        ..Default::default()
    };
    let goal = scenarios::Goal {
        x: 50.0,
        y: 0.0,
        radius: 2.0,
    };
    let b = bounds(0.0, -10.0, 60.0, 10.0);
    let mut sampler = GaussianSampler::new(&settings, goal, b);
    let mut rng = PlannerRng::new(1, 2);
    let samples: Vec<Sample> = (0..5000)
        .map(|_| sampler.sample(&mut rng, &PlanState::default(), None))
        .collect();
    let share = |k: SampleKind| samples.iter().filter(|s| s.kind == k).count() as f64 / 5000.0;
    assert!((share(SampleKind::Goal) - 0.2).abs() < 0.03);
    assert!((share(SampleKind::Uniform) - 0.3).abs() < 0.03);
    for s in &samples {
        match s.kind {
            SampleKind::Goal => assert!((s.point[0] - 50.0).hypot(s.point[1]) <= 1.0 + 1e-9),
            SampleKind::Uniform => assert!(b.contains(s.point[0], s.point[1])),
            SampleKind::Gaussian => {}
        }
    }
    // A clone continues the same stream.
    let mut a = PlannerRng::new(3, 4);
    let _ = a.uniform();
    let mut b2 = a.clone();
    assert_eq!(a.uniform(), b2.uniform());
}

// ---- properties of every committed plan ----

/// A small random scenario: a 40 m by 30 m field, a few discs (one of them perhaps moving), a
/// goal somewhere on the right.
fn small_scenario(
    discs: &[(f64, f64, f64)],
    moving: Option<(f64, f64, f64)>,
    goal: (f64, f64),
) -> Option<Scenario> {
    let mut extra = String::new();
    for (x, y, r) in discs {
        extra += &format!("[[obstacle]]\nshape = \"circle\"\ncenter = [{x}, {y}]\nradius = {r}\n");
    }
    if let Some((x, vy, r)) = moving {
        extra += &format!("[[obstacle]]\nshape = \"circle\"\ncenter = [{x}, -12.0]\nradius = {r}\nvelocity = [0.0, {vy}]\n");
    }
    let text = format!(
        "name = \"p\"\nseed = 9\nduration = 60.0\n[timing]\nprediction_dt = 0.01\n[world]\nbounds = [0.0, -15.0, 40.0, 15.0]\n\
         [[agent]]\nid = 1\nstart = {{ x = 3.0, y = 0.0, theta = 0.0 }}\ngoal = {{ x = {}, y = {} }}\n{extra}",
        goal.0, goal.1
    );
    scenarios::load_str(&text, "p.toml").ok()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 6, ..ProptestConfig::default() })]

    #[test]
    fn every_committed_trajectory_ends_at_rest_and_is_clear_of_what_was_known(
        discs in proptest::collection::vec((8.0f64..38.0, -13.0f64..13.0, 0.5f64..2.5), 0..5),
        moving in proptest::option::of((10.0f64..35.0, 0.5f64..2.0, 0.5f64..1.5)),
        goal in (25.0f64..37.0, -10.0f64..10.0),
    ) {
        let Some(scenario) = small_scenario(&discs, moving, goal) else {
            return Err(TestCaseError::reject("the scenario does not validate"));
        };
        // drive() checks every committed plan (check_plan) against the knowledge it was made
        // with: starts at the root, a tick apart, within the capacity, at rest at its end, and
        // every footprint inside the walls and clear of every known obstacle at its time.
        let d = drive(&scenario, 60, 12.0);
        prop_assert!(d.plans > 0);
        prop_assert_eq!(d.mismatches, 0);
    }
}

// ---- helpers shared with the executor's tests ----

pub(crate) fn executor_for(scenario: &Scenario) -> PlanExecutor {
    match crate::planner::controllers(&scenario.agents[0], &scenario.control) {
        Ok((g, s)) => PlanExecutor::new(g, s, scenario.control_period()),
        Err(e) => panic!("{e}"),
    }
}

pub(crate) fn world_for(scenario: &Scenario, s: &PlanState) -> Plant {
    Plant::new(
        scenario.agents[0].vehicle,
        s.car(),
        scenario.timing.physics_dt,
    )
}

pub(crate) fn tick(world: &mut Plant, scenario: &Scenario, a: Actuation) {
    for _ in 0..scenario.physics_steps_per_control() {
        world.step(a);
    }
}

pub(crate) fn first_plan(scenario: &Scenario, k: &Knowledge, planner: &mut ClRrt) -> Plan {
    for _ in 0..10 {
        let r = planner.cycle(start_of(scenario), k, &ExtensionBudget(200));
        if let (PlannerStatus::ExactSolution, Some(p)) = (r.status, r.plan) {
            return p;
        }
    }
    panic!("no plan to the goal");
}

#[test]
fn a_rejected_plan_can_be_discarded_and_the_older_one_continues_exactly() {
    let scenario = one_agent([0.0, -15.0, 60.0, 15.0], [3.0, 0.0], [45.0, 5.0], "");
    let k = Knowledge::new(scenario.world.bounds);
    let mut planner = planner_for(&scenario);
    let a = first_plan(&scenario, &k, &mut planner);
    let dt = scenario.control_period();
    let mut exec = executor_for(&scenario);
    let mut world = world_for(&scenario, &start_of(&scenario));
    exec.commit(a.clone());
    // Plan B is made on A but rejected (never committed to the executor).
    let Some(root_b) = a.state(3) else {
        panic!("short")
    };
    let b = planner.cycle(root_b, &k, &ExtensionBudget(100));
    assert!(b.plan.is_some());
    planner.discard_last_plan();
    for i in 0..5 {
        let step = exec.command(i as f64 * dt, &world.state());
        tick(&mut world, &scenario, step.actuation);
    }
    let Some(root_c) = exec.predicted_state_at(5.0 * dt) else {
        panic!("no prediction")
    };
    let r = planner.cycle(root_c, &k, &ExtensionBudget(100));
    let Some(c) = r.plan else { panic!("no plan") };
    exec.commit(c.clone());
    for i in 5..5 + c.trajectory.len() - 1 {
        let step = exec.command(i as f64 * dt, &world.state());
        tick(&mut world, &scenario, step.actuation);
        let (s, Some(want)) = (world.state(), c.state(i + 1 - 5)) else {
            panic!("short")
        };
        assert!(
            (s.x - want.x).abs() < 1e-9
                && (s.y - want.y).abs() < 1e-9
                && (s.v - want.v).abs() < 1e-9,
            "tick {i}"
        );
    }
}

#[test]
fn in_the_open_the_first_plan_is_the_straight_line_to_the_goal_whatever_the_seed() {
    // 40 m ahead and 10 m to the left: the direct chain turns once and drives straight, where
    // random samples alone only approximate the line.
    let scenario = one_agent([0.0, -15.0, 60.0, 25.0], [3.0, 0.0], [43.0, 10.0], "");
    let k = Knowledge::new(scenario.world.bounds);
    for seed in [1, 2, 3] {
        let Ok(mut p) = ClRrt::with_seed(&scenario.agents[0], &scenario, seed) else {
            panic!("planner")
        };
        let r = p.cycle(start_of(&scenario), &k, &ExtensionBudget(20));
        assert_eq!(r.status, PlannerStatus::ExactSolution, "seed {seed}");
        let path = r.goal_path.expect("a path to the goal");
        let straight = 40.0f64.hypot(10.0);
        assert!(
            path.length < straight * 1.03,
            "seed {seed}: {} m for {straight} m",
            path.length
        );
    }
}

#[test]
fn no_leg_branches_from_a_node_whose_leg_is_braking() {
    let scenario = match cluttered_scenario(3, 40) {
        Ok(s) => s,
        Err(e) => panic!("{e}"),
    };
    let k = {
        let mut k = Knowledge::new(scenario.world.bounds);
        k.set_obstacles(scenario.obstacles.clone(), 0.0);
        k
    };
    let mut p = planner_for(&scenario);
    let r = p.cycle(start_of(&scenario), &k, &ExtensionBudget(300));
    assert!(r.plan.is_some());
    let tree = p.tree();
    let mut branches = 0;
    for n in &tree.nodes[1..] {
        let parent = &tree.nodes[n.parent as usize];
        // A node that starts a new leg from a parent that is not the root.
        if n.leg != parent.leg && n.parent != 0 {
            branches += 1;
            assert!(!parent.braking, "a leg branches from a braking node");
        }
    }
    assert!(branches > 10, "only {branches} branches");
    // And braking nodes exist (every leg brakes to rest at its end).
    assert!(tree.nodes.iter().any(|n| n.braking));
}

#[test]
fn a_clear_guide_is_the_plan_and_a_blocked_one_is_not() {
    // The guide swings 3 m to the left and back (a leg that fits the 12 s horizon); the goal
    // is at its end. Pure pursuit cuts its corners by half a metre or so.
    let guide = Guide {
        path: vec![[9.0, 3.0], [15.0, 3.0], [20.0, 0.0]],
        speed: 2.5,
    };
    let on_guide = |plan: &Plan| {
        plan.trajectory
            .iter()
            .any(|q| (q.x - 12.0).abs() < 1.0 && (q.y - 3.0).abs() < 1.0)
    };
    let open = one_agent([0.0, -15.0, 60.0, 15.0], [3.0, 0.0], [20.0, 0.0], "");
    let k = Knowledge::new(open.world.bounds);
    let mut p = planner_for(&open);
    p.set_guides(vec![guide.clone()]);
    let plan = p
        .cycle(start_of(&open), &k, &ExtensionBudget(50))
        .plan
        .expect("a plan");
    assert!(
        on_guide(&plan),
        "the plan does not follow the guide: {:?}",
        plan.trajectory
            .iter()
            .step_by(10)
            .map(|q| (q.x, q.y))
            .collect::<Vec<_>>()
    );
    let end = plan.trajectory.last().expect("points");
    assert!((end.x - 20.0).hypot(end.y) < 0.8, "ends at {end:?}");
    assert!(plan.reaches_goal);
    assert!(
        plan.trajectory.iter().all(|q| q.v <= 2.5 + 0.1),
        "the speed cap"
    );
    // A disc on the guide: the guide's leg collides, the plan comes from the tree.
    let disc = "[[obstacle]]\nshape = \"circle\"\ncenter = [12.0, 3.0]\nradius = 1.0\n";
    let blocked = one_agent([0.0, -15.0, 60.0, 15.0], [3.0, 0.0], [20.0, 0.0], disc);
    let mut k = Knowledge::new(blocked.world.bounds);
    k.set_obstacles(blocked.obstacles.clone(), 0.0);
    let mut p = planner_for(&blocked);
    p.set_guides(vec![guide]);
    let plan = p
        .cycle(start_of(&blocked), &k, &ExtensionBudget(50))
        .plan
        .expect("a plan");
    assert!(!on_guide(&plan));
    check_plan(&plan, &start_of(&blocked), &k, &blocked.agents[0].vehicle);
}

#[test]
fn frontier_sampling_is_off_while_another_agent_constrains_the_car() {
    // A wall with a gap between the car and its goal that 30 extensions do not get through
    // (6 m: too wide to count as a narrow passage, which gate legs would cross at once): the
    // tree is unsolved, so frontier sampling would apply; a standing agent far from everything
    // is known.
    let scenario = |share: f64| {
        one_agent(
            [0.0, -15.0, 60.0, 15.0],
            [3.0, 0.0],
            [50.0, 0.0],
            &format!(
                "[planner]\nfrontier_share = {share}\n[[obstacle]]\nshape = \"rect\"\n\
                 center = [25.0, -5.5]\nsize = [1.0, 19.0]\n[[obstacle]]\nshape = \"rect\"\n\
                 center = [25.0, 12.5]\nsize = [1.0, 5.0]\n"
            ),
        )
    };
    let standing = OtherTrajectory {
        points: vec![ipc_types::TrajectoryPoint {
            t: 0.0,
            x: 55.0,
            y: -12.0,
            theta: 0.0,
            v: 0.0,
        }],
        length: 3.0,
        width: 1.6,
        rear_overhang: 0.5,
        safety_distance: 2.0,
    };
    let grow = |share: f64, other: bool| {
        let s = scenario(share);
        let mut k = Knowledge::new(s.world.bounds);
        k.set_obstacles(s.obstacles.clone(), 0.0);
        if other {
            k.set_other(2, standing.clone());
        }
        let mut planner = planner_for(&s);
        // Few enough extensions that no run finds the goal (the frontier is off once one
        // does): 6 (at 8 the run among others does).
        let r = planner.cycle(start_of(&s), &k, &ExtensionBudget(6));
        assert_ne!(
            r.status,
            PlannerStatus::ExactSolution,
            "solved: no frontier"
        );
        let end = r.plan.and_then(|p| p.trajectory.last().copied());
        (planner.tree_size(), end.map(|p| [p.x, p.y]))
    };
    assert_ne!(
        grow(0.0, false),
        grow(0.5, false),
        "alone, the frontier is sampled"
    );
    assert_eq!(grow(0.0, true), grow(0.5, true), "among others it is not");
}

#[test]
fn a_grown_tree_benchmark_repeats_and_grows_past_the_first_path() {
    let scenario = match cluttered_scenario(3, 40) {
        Ok(s) => s,
        Err(e) => panic!("{e}"),
    };
    let agent = scenario.agents[0].id;
    let first = bench_first_solution(&scenario, agent, 7, 200);
    assert!(first.success);
    // Two whole cycles more than the first path took.
    let cycles = first.cycles + 2;
    let grown = |seed| bench_grown_tree(&scenario, agent, seed, cycles).expect("agent 1 plans");
    let (a, b) = (grown(7), grown(7));
    assert_eq!(a.cycles, cycles);
    // Whole cycles: at least the budget's extensions each time, whether or not a path was
    // found (a cycle without a path also tries the goal once from its best node).
    assert!(a.extensions >= u64::from(cycles) * u64::from(scenario.planner.extensions));
    assert!(a.samples >= a.extensions);
    assert!(a.steps_checked > first.steps_checked);
    // The same seed, the same tree.
    assert_eq!(
        (a.steps_checked, a.samples, a.tree_size),
        (b.steps_checked, b.samples, b.tree_size)
    );
    assert!(bench_grown_tree(&scenario, agent + 1, 7, 3).is_none());
}

#[test]
fn a_planner_on_another_planners_memory_plans_as_a_fresh_one() {
    // A slalom: trees of thousands of nodes, so the memory handed on held a k-d tree.
    let scenario = match slalom_scenario(20.0, 4.0) {
        Ok(s) => s,
        Err(e) => panic!("{e}"),
    };
    let agent = scenario.agents[0].id;
    // What a run plans, without its timing.
    let plan = |s: &BenchSample| {
        (
            s.success,
            s.length,
            s.steps_checked,
            s.probes,
            s.extensions,
            s.cycles,
        )
    };
    let mut arenas = None;
    for seed in [5, 7, 9] {
        let fresh = bench_first_solution(&scenario, agent, seed, 200);
        let reusing = bench_first_solution_reusing(&scenario, agent, seed, 200, &mut arenas);
        assert!(fresh.success);
        assert_eq!(plan(&fresh), plan(&reusing), "seed {seed}");
        assert!(arenas.is_some(), "the planner is left for the next");
    }
}

#[test]
fn the_drawn_tree_holds_each_line_once_and_every_node_it_reaches() {
    let wall = "[[obstacle]]\nshape = \"rect\"\ncenter = [25.0, -5.5]\nsize = [1.0, 19.0]\n";
    let scenario = one_agent([0.0, -15.0, 60.0, 15.0], [3.0, 0.0], [50.0, 0.0], wall);
    let mut k = Knowledge::new(scenario.world.bounds);
    k.set_obstacles(scenario.obstacles.clone(), 0.0);
    let mut planner = planner_for(&scenario);
    for _ in 0..3 {
        planner.cycle(start_of(&scenario), &k, &ExtensionBudget(200));
    }
    let edges = planner.tree_edges();
    let tree = planner.tree();
    let bits = |(a, b): &([f64; 2], [f64; 2])| [a[0], a[1], b[0], b[1]].map(f64::to_bits);
    let distinct: std::collections::HashSet<_> = edges.iter().map(bits).collect();
    assert_eq!(distinct.len(), edges.len(), "an edge drawn twice");
    assert!(edges.iter().all(|(a, b)| a != b), "a zero-length edge");
    // Every node off its parent's spot ends some drawn line, so nothing is lost.
    for n in &tree.nodes[1..] {
        let p = tree.nodes[n.parent as usize].pos();
        if p != n.pos() {
            assert!(distinct.contains(&bits(&(p, n.pos()))));
        }
    }
    // Fewer lines than nodes: the clusters and the parked nodes are drawn once.
    assert!(edges.len() < tree.nodes.len() - 1, "{} edges", edges.len());
}
