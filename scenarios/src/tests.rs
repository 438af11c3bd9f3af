//! Tests of loading: the contract file, every default, and bad input located to the character.

use super::*;

/// A valid scenario, one line per entry (line numbers are index + 1), followed by `extra`.
///
/// ```text
/// 1 name = "t"
/// 2 seed = 3
/// 3 duration = 60.0
/// 4 [world]
/// 5 bounds = [0.0, 0.0, 100.0, 50.0]
/// 6 [[agent]]
/// 7 id = 1
/// 8 start = { x = 10.0, y = 10.0, theta = 0.0 }
/// 9 goal = { x = 90.0, y = 10.0 }
/// ```
fn base_with(extra: &[&str]) -> String {
    let mut lines = vec![
        r#"name = "t""#,
        "seed = 3",
        "duration = 60.0",
        "[world]",
        "bounds = [0.0, 0.0, 100.0, 50.0]",
        "[[agent]]",
        "id = 1",
        "start = { x = 10.0, y = 10.0, theta = 0.0 }",
        "goal = { x = 90.0, y = 10.0 }",
    ];
    lines.extend_from_slice(extra);
    lines.join("\n") + "\n"
}

fn ok(text: &str) -> Scenario {
    match load_str(text, "test.toml") {
        Ok(s) => s,
        Err(e) => panic!("expected to load, got {e}\n--- text ---\n{text}"),
    }
}

fn bad(text: &str) -> ScenarioError {
    match load_str(text, "test.toml") {
        Ok(_) => panic!("expected an error\n--- text ---\n{text}"),
        Err(e) => e,
    }
}

#[track_caller]
fn assert_at(e: &ScenarioError, line: usize, column: usize, field: &str) {
    assert_eq!(
        (e.origin.as_str(), e.line, e.column, e.field.as_str()),
        ("test.toml", line, column, field),
        "{e}"
    );
}

#[test]
fn contract_example_loads_exactly_as_written() {
    let s = load_named("contract_example").expect("the contract example loads");
    assert_eq!(s.name, "contract-example");
    assert_eq!(s.origin, "builtin:contract_example");
    assert_eq!(s.text, builtin_text("contract_example").expect("built in"));
    assert_eq!(s.seed, 7);
    assert_eq!(s.duration, 120.0);
    assert_eq!(s.on_goal, OnGoal::Park);
    assert_eq!(
        s.timing,
        Timing {
            plan_hz: 10.0,
            control_hz: 25.0,
            physics_dt: 0.01,
            prediction_dt: 0.01
        }
    );
    assert_eq!(
        s.world.bounds,
        Bounds {
            xmin: -10.0,
            ymin: -20.0,
            xmax: 90.0,
            ymax: 30.0
        }
    );
    assert_eq!(s.world.sensing_range, Some(25.0));
    let v = VehicleParams {
        wheelbase: 2.0,
        length: 3.0,
        width: 1.6,
        max_steer: 0.6,
        max_speed: 4.0,
        max_accel: 3.0,
        max_decel: 5.0,
        // Not written: the defaults, and (length - wheelbase) / 2 for the overhang.
        rear_overhang: 0.5,
        ..VehicleParams::default()
    };
    assert_eq!(s.vehicle, v);

    assert_eq!(
        s.obstacles,
        vec![
            Obstacle {
                id: 0,
                shape: ObstacleShape::Circle {
                    center: [25.0, 3.0],
                    radius: 2.5
                },
                velocity: [0.0, 0.0]
            },
            Obstacle {
                id: 1,
                shape: ObstacleShape::Rect {
                    center: [45.0, -6.0],
                    size: [4.0, 10.0],
                    angle: 0.3
                },
                velocity: [0.0, 0.0]
            },
            Obstacle {
                id: 2,
                shape: ObstacleShape::Polygon {
                    points: vec![[60.0, 18.0], [66.0, 18.0], [63.0, 24.0]]
                },
                velocity: [0.0, 0.0]
            },
            Obstacle {
                id: 3,
                shape: ObstacleShape::Circle {
                    center: [35.0, -18.0],
                    radius: 1.0
                },
                velocity: [0.0, 1.0]
            },
        ]
    );
    assert!(!s.obstacles[0].is_moving() && s.obstacles[3].is_moving());
    assert_eq!(s.obstacles[3].center_at(2.0), [35.0, -16.0]);
    let c = s.obstacles[2].center_at(0.0);
    assert!((c[0] - 63.0).abs() < 1e-12 && (c[1] - 20.0).abs() < 1e-12);

    assert_eq!(
        s.agents,
        vec![
            AgentSpec {
                id: 1,
                priority: 1,
                start: StartState {
                    x: 0.0,
                    y: 0.0,
                    theta: 0.0,
                    speed: 1.0
                },
                goal: Goal {
                    x: 80.0,
                    y: 0.0,
                    radius: 1.5
                },
                controller: ControllerKind::Pi,
                guidance: GuidanceKind::PurePursuit,
                route: None,
                vehicle: v,
            },
            AgentSpec {
                id: 2,
                priority: 3,
                start: StartState {
                    x: 0.0,
                    y: 10.0,
                    theta: 0.0,
                    speed: 0.0
                },
                goal: Goal {
                    x: 80.0,
                    y: 10.0,
                    radius: 1.5
                },
                controller: ControllerKind::Pi,
                guidance: GuidanceKind::PurePursuit,
                route: Some(vec![[20.0, 12.0], [50.0, 12.0], [80.0, 10.0]]),
                vehicle: VehicleParams {
                    max_speed: 3.0,
                    ..v
                },
            },
        ]
    );
    assert_eq!(s.agent(2).map(|a| a.priority), Some(3));
    assert!(s.agent(3).is_none());
    assert_eq!(s.control, ControlSettings::default());
    assert_eq!(s.planner, PlannerSettings::default());
    assert_eq!(s.coordination, CoordinationSettings::default());
    assert!((s.control_period() - 0.04).abs() < 1e-15);
    assert!((s.plan_period() - 0.1).abs() < 1e-15);
    assert_eq!(s.physics_steps_per_control(), 4);
}

#[test]
fn omitted_sections_and_keys_take_their_defaults() {
    let s = ok(&base_with(&[
        "[[obstacle]]",
        r#"shape = "rect""#,
        "center = [50.0, 30.0]",
        "size = [2.0, 3.0]",
    ]));
    assert_eq!(s.on_goal, OnGoal::Park);
    assert_eq!(s.timing, Timing::default());
    assert_eq!(s.world.sensing_range, None);
    assert_eq!(s.vehicle, VehicleParams::default());
    assert_eq!(s.control, ControlSettings::default());
    assert_eq!(s.control.fuzzy_rules, DEFAULT_FUZZY_RULES);
    assert_eq!(s.planner, PlannerSettings::default());
    assert_eq!(s.coordination, CoordinationSettings::default());
    let a = &s.agents[0];
    assert_eq!(a.priority, 1, "priority defaults to the id");
    assert_eq!(a.start.speed, 0.0);
    assert_eq!(a.goal.radius, 1.5);
    assert_eq!(a.controller, ControllerKind::Pi);
    assert_eq!(a.guidance, GuidanceKind::PurePursuit);
    assert_eq!(a.route, None);
    assert_eq!(a.vehicle, VehicleParams::default());
    let o = &s.obstacles[0];
    assert_eq!(o.velocity, [0.0, 0.0]);
    assert_eq!(
        o.shape,
        ObstacleShape::Rect {
            center: [50.0, 30.0],
            size: [2.0, 3.0],
            angle: 0.0
        }
    );
}

#[test]
fn defaults_have_the_documented_values() {
    assert_eq!(
        Timing::default(),
        Timing {
            plan_hz: 10.0,
            control_hz: 25.0,
            physics_dt: 0.01,
            prediction_dt: 0.01
        }
    );
    let c = ControlSettings::default();
    assert_eq!(
        (
            c.kp,
            c.ki,
            c.anchor,
            c.los_factor,
            c.los_switch_radius,
            c.min_coast_time
        ),
        (0.2, 0.04, 1.0, 2.0, 2.0, 0.5)
    );
    let p = PlannerSettings::default();
    assert_eq!(
        (p.extensions, p.budget_ms, p.goal_bias, p.uniform_share),
        (200, 70.0, 0.1, 0.05)
    );
    assert_eq!(
        (p.sigma_r, p.r0, p.sigma_theta, p.horizon),
        (8.0, 2.0, 0.6, 12.0)
    );
    let k = CoordinationSettings::default();
    assert_eq!(
        (
            k.outer_steps,
            k.inner_steps,
            k.safety_distance,
            k.stale_timeout
        ),
        (50, 20, 2.0, 0.5)
    );
    assert_eq!(OnGoal::default(), OnGoal::Park);
}

#[test]
fn agent_vehicle_overrides_merge_field_by_field_over_the_scenario_vehicle() {
    let s = ok(&base_with(&[
        "[agent.vehicle]",
        "width = 2.0",
        "[vehicle]",
        "max_speed = 5.0",
        "dead_time = 0.1",
        "[[agent]]",
        "id = 2",
        "start = { x = 10.0, y = 30.0, theta = 0.0 }",
        "goal = { x = 90.0, y = 30.0 }",
    ]));
    let base = VehicleParams {
        max_speed: 5.0,
        dead_time: 0.1,
        ..VehicleParams::default()
    };
    assert_eq!(s.vehicle, base);
    assert_eq!(s.agents[0].vehicle, VehicleParams { width: 2.0, ..base });
    assert_eq!(s.agents[1].vehicle, base);
}

#[test]
fn rear_overhang_follows_a_new_length_or_wheelbase_unless_given() {
    let s = ok(&base_with(&[
        "[agent.vehicle]",
        "length = 2.4",
        "wheelbase = 2.2",
        "[vehicle]",
        "length = 4.0",
        "wheelbase = 2.5",
        "[[agent]]",
        "id = 2",
        "start = { x = 10.0, y = 30.0, theta = 0.0 }",
        "goal = { x = 90.0, y = 30.0 }",
        "[agent.vehicle]",
        "length = 5.0",
        "rear_overhang = 1.0",
        "[[agent]]",
        "id = 3",
        "start = { x = 30.0, y = 30.0, theta = 0.0 }",
        "goal = { x = 90.0, y = 40.0 }",
        "[agent.vehicle]",
        "width = 1.0",
    ]));
    assert_eq!(s.vehicle.rear_overhang, 0.75);
    assert!((s.agents[0].vehicle.rear_overhang - 0.1).abs() < 1e-12);
    assert_eq!(s.agents[1].vehicle.rear_overhang, 1.0);
    // Neither changed: inherited from [vehicle].
    assert_eq!(s.agents[2].vehicle.rear_overhang, 0.75);
}

#[test]
fn start_heading_is_normalised_into_minus_pi_to_pi() {
    let s = ok(&base_with(&[
        "[[agent]]",
        "id = 2",
        "start = { x = 10.0, y = 30.0, theta = 4.0 }",
        "goal = { x = 90.0, y = 30.0 }",
        "[[agent]]",
        "id = 3",
        "start = { x = 30.0, y = 30.0, theta = -3.141592653589793 }",
        "goal = { x = 90.0, y = 40.0 }",
    ]));
    assert!((s.agents[1].start.theta - (4.0 - 2.0 * std::f64::consts::PI)).abs() < 1e-12);
    assert_eq!(s.agents[2].start.theta, std::f64::consts::PI);
}

#[test]
fn optional_sections_accept_every_documented_key() {
    let text = format!(
        "on_goal = \"leave\"\n{}",
        base_with(&[
            "[control]",
            "kp = 0.3",
            "ki = 0.0",
            "anchor = 0.0",
            "los_factor = 1.0",
            "los_switch_radius = 3.0",
            "min_coast_time = 0.0",
            "fuzzy_rules = [[0, 0, 0, 0, 0], [1, 1, 1, 1, 1], [2, 2, 2, 2, 2], [-1, -1, -1, -1, -1], [-2, -2, -2, -2, -2]]",
            "[planner]",
            "extensions = 1",
            "budget_ms = 199.0",
            "goal_bias = 0.5",
            "uniform_share = 0.5",
            "frontier_share = 0.0",
            "sigma_r = 1.0",
            "r0 = 0.0",
            "sigma_theta = 0.1",
            "horizon = 5.0",
            "clearance = 0.25",
            "[coordination]",
            "outer_steps = 2",
            "inner_steps = 1",
            "safety_distance = 1.0",
            "stale_timeout = 2.0",
            "[timing]",
            "plan_hz = 5",
            "control_hz = 50",
            "physics_dt = 0.005",
        ])
    );
    let s = ok(&text);
    assert_eq!(s.on_goal, OnGoal::Leave);
    assert_eq!(
        s.control,
        ControlSettings {
            kp: 0.3,
            ki: 0.0,
            anchor: 0.0,
            los_factor: 1.0,
            los_switch_radius: 3.0,
            min_coast_time: 0.0,
            fuzzy_rules: [[0; 5], [1; 5], [2; 5], [-1; 5], [-2; 5]],
        }
    );
    assert_eq!(
        s.planner,
        PlannerSettings {
            extensions: 1,
            budget_ms: 199.0,
            goal_bias: 0.5,
            uniform_share: 0.5,
            frontier_share: 0.0,
            sigma_r: 1.0,
            r0: 0.0,
            sigma_theta: 0.1,
            horizon: 5.0,
            clearance: 0.25,
        }
    );
    assert_eq!(
        s.coordination,
        CoordinationSettings {
            outer_steps: 2,
            inner_steps: 1,
            safety_distance: 1.0,
            stale_timeout: 2.0,
        }
    );
    assert_eq!(
        s.timing,
        Timing {
            plan_hz: 5.0,
            control_hz: 50.0,
            physics_dt: 0.005,
            // Defaults to the world's step.
            prediction_dt: 0.005
        }
    );
    assert_eq!(s.physics_steps_per_control(), 4);
}

#[test]
fn a_top_level_key_after_a_table_header_is_an_unknown_key_of_that_table() {
    let e = bad(&base_with(&[r#"on_goal = "leave""#]));
    assert_at(&e, 10, 1, "agent[id=1].on_goal");
    assert!(e.message.starts_with("unknown field `on_goal`"), "{e}");
}

// ---- bad input, each located ------------------------------------------------------------

#[test]
fn a_run_shorter_than_one_planning_period_is_refused() {
    let e = bad(&base_with(&[]).replace("duration = 60.0", "duration = 1e-9"));
    assert_at(&e, 3, 12, "duration");
    assert!(e.message.contains("one planning period"), "{e}");
    // Exactly one period (the default 10 Hz) is a run.
    let s = crate::load_str(
        &base_with(&[]).replace("duration = 60.0", "duration = 0.1"),
        "t",
    )
    .expect("one period is enough");
    assert_eq!(s.duration, 0.1);
}

#[test]
fn a_start_heading_beyond_a_whole_turn_is_refused_as_likely_degrees() {
    let e = bad(&base_with(&[]).replace("theta = 0.0", "theta = 100.0"));
    assert_eq!(e.field, "agent[id=1].start.theta");
    assert!(
        e.message.contains("radians") && e.message.contains("1.7453"),
        "{e}"
    );
    // Within a turn it is wrapped, as before.
    let s = crate::load_str(&base_with(&[]).replace("theta = 0.0", "theta = -6.0"), "t")
        .expect("within a turn");
    assert!((s.agents[0].start.theta - (-6.0 + std::f64::consts::TAU)).abs() < 1e-12);
}

#[test]
fn non_finite_numbers_are_rejected_where_they_are_written() {
    let e = bad(&base_with(&[]).replace("duration = 60.0", "duration = nan"));
    assert_at(&e, 3, 12, "duration");
    assert_eq!(e.message, "must be a finite number, got NaN");

    let e = bad(&base_with(&["[agent.vehicle]", "max_speed = inf"]));
    assert_at(&e, 11, 13, "agent[id=1].vehicle.max_speed");
    assert!(e.message.contains("finite"), "{e}");

    let e = bad(&base_with(&[]).replace("bounds = [0.0, 0.0, 100.0", "bounds = [0.0, -inf, 100.0"));
    assert_at(&e, 5, 16, "world.bounds[1]");

    let e = bad(&base_with(&[]).replace("theta = 0.0", "theta = -nan"));
    assert_at(&e, 8, 39, "agent[id=1].start.theta");
}

#[test]
fn negative_radius_points_at_the_radius() {
    let e = bad(&base_with(&[
        "[[obstacle]]",
        r#"shape = "circle""#,
        "center = [50.0, 30.0]",
        "radius = -1.0",
    ]));
    assert_at(&e, 13, 10, "obstacle[0].radius");
    assert_eq!(e.message, "must be positive, got -1");
    assert_eq!(
        e.to_string(),
        "test.toml:13:10: obstacle[0].radius: must be positive, got -1"
    );
}

#[test]
fn bounds_with_xmin_not_below_xmax_point_at_the_bounds() {
    let e = bad(&base_with(&[]).replace("[0.0, 0.0, 100.0, 50.0]", "[100.0, 0.0, 100.0, 50.0]"));
    assert_at(&e, 5, 10, "world.bounds");
    assert!(e.message.contains("xmin < xmax"), "{e}");

    let e = bad(&base_with(&[]).replace("[0.0, 0.0, 100.0, 50.0]", "[0.0, 0.0, 100.0]"));
    assert_at(&e, 5, 10, "world.bounds");
    assert!(e.message.contains("exactly 4 numbers"), "{e}");
}

#[test]
fn duplicate_agent_id_points_at_the_second() {
    let e = bad(&base_with(&[
        "[[agent]]",
        "id = 1",
        "start = { x = 10.0, y = 30.0, theta = 0.0 }",
        "goal = { x = 90.0, y = 30.0 }",
    ]));
    assert_at(&e, 11, 6, "agent[id=1].id");
    assert!(e.message.contains("duplicate agent id 1"), "{e}");
}

#[test]
fn duplicate_priority_points_at_the_second_and_says_where_a_default_came_from() {
    let e = bad(&base_with(&[
        "priority = 2",
        "[[agent]]",
        "id = 2",
        "start = { x = 10.0, y = 30.0, theta = 0.0 }",
        "goal = { x = 90.0, y = 30.0 }",
    ]));
    assert_at(&e, 12, 6, "agent[id=2].id");
    assert!(
        e.message.contains("priority 2 is already taken by agent 1"),
        "{e}"
    );

    let e = bad(&base_with(&[
        "[[agent]]",
        "id = 2",
        "priority = 1",
        "start = { x = 10.0, y = 30.0, theta = 0.0 }",
        "goal = { x = 90.0, y = 30.0 }",
    ]));
    assert_at(&e, 12, 12, "agent[id=2].priority");
}

#[test]
fn agent_id_outside_one_to_sixty_four_is_rejected() {
    let e = bad(&base_with(&[]).replace("id = 1", "id = 65"));
    assert_at(&e, 7, 6, "agent[0].id");
    assert!(e.message.contains("1..=64"), "{e}");
    let e = bad(&base_with(&[]).replace("id = 1", "id = 0"));
    assert_at(&e, 7, 6, "agent[0].id");
}

#[test]
fn zero_agents_is_an_error() {
    let text = "name = \"t\"\nseed = 3\nduration = 60.0\n[world]\nbounds = [0.0, 0.0, 1.0, 1.0]\n";
    let e = bad(text);
    assert_at(&e, 1, 1, "agent");
}

#[test]
fn a_goal_the_car_cannot_stop_in_points_at_the_goal() {
    // The whole goal region under a disc.
    let e = bad(&base_with(&[
        "[[obstacle]]",
        r#"shape = "circle""#,
        "center = [90.0, 10.0]",
        "radius = 3.5",
    ]));
    assert_at(&e, 9, 8, "agent[id=1].goal");
    assert!(e.message.contains("cannot stop in its goal region"), "{e}");
    // A corner no footprint fits into with its rear axle within the region.
    let e = bad(&base_with(&[
        "[[agent]]",
        "id = 2",
        "start = { x = 10.0, y = 30.0, theta = 0.0 }",
        "goal = { x = 99.9, y = 49.9, radius = 0.5 }",
    ]));
    assert_at(&e, 13, 8, "agent[id=2].goal");
    // A region whose centre is covered but whose rim is free is reachable...
    ok(&base_with(&[
        "[[obstacle]]",
        r#"shape = "circle""#,
        "center = [90.0, 10.0]",
        "radius = 0.5",
    ]));
    // ...and a moving obstacle over the goal at t = 0 moves on.
    ok(&base_with(&[
        "[[obstacle]]",
        r#"shape = "circle""#,
        "center = [90.0, 10.0]",
        "radius = 3.5",
        "velocity = [0.0, 1.0]",
    ]));
}

#[test]
fn start_inside_an_obstacle_points_at_the_start() {
    let e = bad(&base_with(&[
        "[[obstacle]]",
        r#"shape = "circle""#,
        "center = [12.0, 10.0]",
        "radius = 1.0",
    ]));
    assert_at(&e, 8, 9, "agent[id=1].start");
    assert!(e.message.contains("overlaps obstacle 0"), "{e}");
}

#[test]
fn start_overlapping_a_moving_obstacle_at_time_zero_is_rejected() {
    // The rectangle drives away, but at t = 0 it covers the car's nose.
    let e = bad(&base_with(&[
        "[[obstacle]]",
        r#"shape = "rect""#,
        "center = [13.0, 10.0]",
        "size = [2.0, 2.0]",
        "velocity = [5.0, 0.0]",
    ]));
    assert_at(&e, 8, 9, "agent[id=1].start");
    assert!(e.message.contains("t = 0"), "{e}");
}

#[test]
fn start_inside_another_agent_points_at_the_later_start() {
    let e = bad(&base_with(&[
        "[[agent]]",
        "id = 2",
        "start = { x = 11.0, y = 11.0, theta = 1.0 }",
        "goal = { x = 90.0, y = 30.0 }",
    ]));
    assert_at(&e, 12, 9, "agent[id=2].start");
    assert!(e.message.contains("start footprint of agent 1"), "{e}");
}

#[test]
fn start_footprint_partly_outside_the_bounds_is_rejected() {
    // The rear axle is inside; the rear bumper, 0.5 m behind it, is not.
    let e = bad(&base_with(&[]).replace("x = 10.0, y = 10.0", "x = 0.2, y = 10.0"));
    assert_at(&e, 8, 9, "agent[id=1].start");
    assert!(e.message.contains("not entirely inside the bounds"), "{e}");
}

#[test]
fn goal_outside_the_bounds_points_at_the_goal() {
    let e = bad(&base_with(&[]).replace("goal = { x = 90.0", "goal = { x = 100.5"));
    assert_at(&e, 9, 8, "agent[id=1].goal");
    assert!(e.message.contains("outside the bounds"), "{e}");
}

#[test]
fn route_point_outside_the_bounds_or_empty_route_is_rejected() {
    let e = bad(&base_with(&["route = [[20.0, 10.0], [30.0, 60.0]]"]));
    assert_at(&e, 10, 24, "agent[id=1].route[1]");
    let e = bad(&base_with(&["route = []"]));
    assert_at(&e, 10, 9, "agent[id=1].route");
    let e = bad(&base_with(&["route = [[20.0, 10.0], [20.0, 10.0]]"]));
    assert_at(&e, 10, 24, "agent[id=1].route[1]");
}

#[test]
fn non_simple_polygon_points_at_its_points() {
    let e = bad(&base_with(&[
        "[[obstacle]]",
        r#"shape = "polygon""#,
        "points = [[50.0, 30.0], [60.0, 40.0], [60.0, 30.0], [50.0, 40.0]]",
    ]));
    assert_at(&e, 12, 10, "obstacle[0].points");
    assert!(e.message.contains("not simple"), "{e}");
}

#[test]
fn polygon_with_too_few_or_repeated_points_is_rejected() {
    let e = bad(&base_with(&[
        "[[obstacle]]",
        r#"shape = "polygon""#,
        "points = [[50.0, 30.0], [60.0, 40.0]]",
    ]));
    assert_at(&e, 12, 10, "obstacle[0].points");
    assert!(e.message.contains("at least 3 points"), "{e}");
    let e = bad(&base_with(&[
        "[[obstacle]]",
        r#"shape = "polygon""#,
        "points = [[50.0, 30.0], [60.0, 40.0], [50.0, 30.0], [40.0, 40.0]]",
    ]));
    assert_at(&e, 12, 39, "obstacle[0].points[2]");
    assert!(e.message.contains("repeats point 0"), "{e}");
}

#[test]
fn rect_with_a_non_positive_side_is_rejected() {
    let e = bad(&base_with(&[
        "[[obstacle]]",
        r#"shape = "rect""#,
        "center = [50.0, 30.0]",
        "size = [2.0, 0.0]",
    ]));
    assert_at(&e, 13, 8, "obstacle[0].size");
}

#[test]
fn keys_of_another_shape_and_missing_shape_keys_are_rejected() {
    let e = bad(&base_with(&[
        "[[obstacle]]",
        r#"shape = "circle""#,
        "center = [50.0, 30.0]",
        "radius = 1.0",
        "size = [1.0, 1.0]",
    ]));
    assert_at(&e, 14, 8, "obstacle[0].size");
    assert!(e.message.contains("not a key of a circle obstacle"), "{e}");
    let e = bad(&base_with(&[
        "[[obstacle]]",
        r#"shape = "circle""#,
        "center = [50.0, 30.0]",
    ]));
    assert_at(&e, 10, 1, "obstacle[0].radius");
    assert!(e.message.contains("missing required key `radius`"), "{e}");
}

#[test]
fn unknown_shape_lists_the_allowed_names() {
    let e = bad(&base_with(&[
        "[[obstacle]]",
        r#"shape = "triangle""#,
        "points = [[1.0, 1.0]]",
    ]));
    assert_at(&e, 11, 9, "obstacle[0].shape");
    assert_eq!(
        e.message,
        "unknown variant `triangle`, expected one of `circle`, `rect`, `polygon`"
    );
}

#[test]
fn unknown_controller_lists_the_allowed_names() {
    let e = bad(&base_with(&[r#"controller = "pid""#]));
    assert_at(&e, 10, 14, "agent[id=1].controller");
    assert_eq!(e.message, "unknown variant `pid`, expected `pi` or `fuzzy`");
}

#[test]
fn unknown_guidance_lists_the_allowed_names() {
    let e = bad(&base_with(&[r#"guidance = "stanley""#]));
    assert_at(&e, 10, 12, "agent[id=1].guidance");
    assert_eq!(
        e.message,
        "unknown variant `stanley`, expected `pure_pursuit` or `los`"
    );
}

#[test]
fn unknown_on_goal_lists_the_allowed_names() {
    let e = bad(&format!("on_goal = \"stop\"\n{}", base_with(&[])));
    assert_at(&e, 1, 11, "on_goal");
    assert_eq!(
        e.message,
        "unknown variant `stop`, expected `park` or `leave`"
    );
}

#[test]
fn unknown_key_points_at_the_key_and_lists_the_known_ones() {
    let e = bad(&base_with(&["[agent.vehicle]", "max_sped = 3.0"]));
    assert_at(&e, 11, 1, "agent[id=1].vehicle.max_sped");
    assert!(
        e.message
            .starts_with("unknown field `max_sped`, expected one of"),
        "{e}"
    );
    assert!(e.message.contains("`max_speed`"), "{e}");

    let e = bad(&base_with(&[]).replace("theta = 0.0 }", "theta = 0.0, v = 1.0 }"));
    assert_at(&e, 8, 44, "agent[id=1].start.v");
}

#[test]
fn wrong_type_points_at_the_value() {
    let e = bad(&base_with(&["[agent.vehicle]", r#"max_speed = "fast""#]));
    assert_at(&e, 11, 13, "agent[id=1].vehicle.max_speed");
    assert_eq!(e.message, "invalid type: string \"fast\", expected f64");

    let e = bad(&base_with(&[]).replace("seed = 3", "seed = 3.5"));
    assert_at(&e, 2, 8, "seed");
}

#[test]
fn missing_required_keys_are_located_at_their_table() {
    let e = bad(&base_with(&[]).replace("name = \"t\"\n", ""));
    assert_at(&e, 1, 1, "name");
    assert_eq!(e.message, "missing required key `name`");

    let e = bad(&base_with(&[]).replace("goal = { x = 90.0, y = 10.0 }\n", ""));
    assert_at(&e, 6, 1, "agent[id=1].goal");

    let e = bad(&base_with(&[]).replace(", theta = 0.0 }", " }"));
    assert_at(&e, 8, 9, "agent[id=1].start.theta");
    assert_eq!(e.message, "missing required key `theta`");

    let e = bad(&base_with(&[]).replace("bounds = [0.0, 0.0, 100.0, 50.0]\n", ""));
    assert_at(&e, 4, 1, "world.bounds");
}

#[test]
fn toml_syntax_errors_are_located() {
    let e = bad(&base_with(&["[agent.vehicle]", "max_speed = "]));
    assert_eq!(
        (e.line, e.field.as_str()),
        (11, "agent[0].vehicle.max_speed"),
        "{e}"
    );
}

#[test]
fn invalid_vehicle_parameters_map_to_the_agent_vehicle_path() {
    let e = bad(&base_with(&["[agent.vehicle]", "max_speed = 0.0"]));
    assert_at(&e, 11, 13, "agent[id=1].vehicle.max_speed");
    assert_eq!(e.message, "must be positive, got 0");

    // A wheelbase longer than the car with no rear_overhang: not clamped quietly.
    let e = bad(&base_with(&[
        "[agent.vehicle]",
        "length = 2.4",
        "wheelbase = 2.6",
    ]));
    assert_at(&e, 12, 13, "agent[id=1].vehicle.wheelbase");
    assert!(e.message.contains("give rear_overhang"), "{e}");
    // Given, it is the user's call.
    ok(&base_with(&[
        "[agent.vehicle]",
        "length = 2.4",
        "wheelbase = 2.3",
        "rear_overhang = 0.0",
    ]));

    // An overhang as long as the car, checked by VehicleParams::validate.
    let e = bad(&base_with(&["[agent.vehicle]", "rear_overhang = 3.0"]));
    assert_at(&e, 11, 17, "agent[id=1].vehicle.rear_overhang");

    let e = bad(&base_with(&["[vehicle]", "max_steer = 2.0"]));
    assert_at(&e, 11, 13, "vehicle.max_steer");
}

#[test]
fn start_speed_above_max_speed_is_rejected() {
    let e = bad(&base_with(&[]).replace("theta = 0.0 }", "theta = 0.0, speed = 9.0 }"));
    assert_at(&e, 8, 52, "agent[id=1].start.speed");
}

#[test]
fn timing_rules_are_checked() {
    let e = bad(&base_with(&["[timing]", "physics_dt = 0.007"]));
    assert_at(&e, 11, 14, "timing.physics_dt");
    assert!(e.message.contains("whole steps"), "{e}");
    // The physics step at its default: control_hz is the key at fault, at its place.
    let e = bad(&base_with(&[
        "[timing]",
        "control_hz = 200.0",
        "plan_hz = 10.0",
    ]));
    assert_at(&e, 11, 14, "timing.control_hz");
    assert!(
        e.message.contains("shorter than one step of `physics_dt`"),
        "{e}"
    );
    let e = bad(&base_with(&["[timing]", "control_hz = 30.0"]));
    assert_at(&e, 11, 14, "timing.control_hz");
    assert!(e.message.contains("not a whole number of steps"), "{e}");
    let e = bad(&base_with(&[
        "[timing]",
        "control_hz = 50.0",
        "physics_dt = 0.04",
    ]));
    assert_at(&e, 12, 14, "timing.physics_dt");
    let e = bad(&base_with(&["[timing]", "physics_dt = 0.02"]));
    assert_at(&e, 11, 14, "timing.physics_dt");
    assert!(e.message.contains("at most 0.01"), "{e}");
    let e = bad(&base_with(&["[timing]", "plan_hz = 30.0"]));
    assert_at(&e, 11, 11, "timing.plan_hz");
    let e = bad(&base_with(&["[timing]", "control_hz = 0.0"]));
    assert_at(&e, 11, 14, "timing.control_hz");
    let e = bad(&base_with(&["[timing]", "prediction_dt = 0.03"]));
    assert_at(&e, 11, 17, "timing.prediction_dt");
    assert!(e.message.contains("whole steps"), "{e}");
    let e = bad(&base_with(&["[timing]", "prediction_dt = 0.08"]));
    assert_at(&e, 11, 17, "timing.prediction_dt");
    assert!(e.message.contains("must not exceed"), "{e}");
    let s = ok(&base_with(&["[timing]", "prediction_dt = 0.04"]));
    assert_eq!(s.timing.prediction_dt, 0.04);
}

#[test]
fn planner_and_coordination_rules_are_checked() {
    let e = bad(&base_with(&["[planner]", "budget_ms = 100.0"]));
    assert_at(&e, 11, 13, "planner.budget_ms");
    let e = bad(&base_with(&["[timing]", "plan_hz = 20.0"]));
    // The default 70 ms budget no longer fits a 50 ms cycle: blamed on plan_hz.
    assert_at(&e, 11, 11, "planner.budget_ms");
    let e = bad(&base_with(&[
        "[planner]",
        "goal_bias = 0.9",
        "uniform_share = 0.2",
    ]));
    assert_at(&e, 12, 17, "planner.uniform_share");
    let e = bad(&base_with(&["[planner]", "frontier_share = 1.5"]));
    assert_at(&e, 11, 18, "planner.frontier_share");
    let e = bad(&base_with(&["[planner]", "clearance = -0.05"]));
    assert_at(&e, 11, 13, "planner.clearance");
    let e = bad(&base_with(&["[planner]", "clearance = nan"]));
    assert_at(&e, 11, 13, "planner.clearance");
    let e = bad(&base_with(&["[planner]", "extensions = 0"]));
    assert_at(&e, 11, 14, "planner.extensions");
    let e = bad(&base_with(&["[planner]", "extensions = -3"]));
    assert_at(&e, 11, 14, "planner.extensions");
    let e = bad(&base_with(&["[planner]", "extensions = 100000000"]));
    assert_at(&e, 11, 14, "planner.extensions");
    assert!(e.to_string().contains("at most 100000"), "{e}");
    ok(&base_with(&["[planner]", "extensions = 100000"]));
    let e = bad(&base_with(&["[coordination]", "inner_steps = 50"]));
    assert_at(&e, 11, 15, "coordination.inner_steps");
}

#[test]
fn control_rules_are_checked() {
    let e = bad(&base_with(&["[control]", "los_switch_radius = 7.0"]));
    assert_at(&e, 11, 21, "control.los_switch_radius");
    assert!(e.message.contains("eq. 4"), "{e}");
    let e = bad(&base_with(&["[control]", "los_factor = 0.5"]));
    assert_at(&e, 11, 14, "control.los_factor");
    let e = bad(&base_with(&[
        "[control]",
        "fuzzy_rules = [[0, 0, 0, 0, 0], [0, 0, 3, 0, 0], [0, 0, 0, 0, 0], [0, 0, 0, 0, 0], [0, 0, 0, 0, 0]]",
    ]));
    assert_at(&e, 11, 40, "control.fuzzy_rules[1][2]");
    let e = bad(&base_with(&[
        "[control]",
        "fuzzy_rules = [[0, 0, 0, 0, 0]]",
    ]));
    assert_at(&e, 11, 15, "control.fuzzy_rules");
    // A short car using LOS breaks eq. 4 for that agent only.
    let e = bad(&base_with(&[
        r#"guidance = "los""#,
        "[agent.vehicle]",
        "length = 0.9",
        "wheelbase = 0.6",
    ]));
    assert_at(&e, 12, 10, "agent[id=1].vehicle.length");
}

#[test]
fn load_reports_an_unreadable_path() {
    let e = load(Path::new("/nonexistent/dir/x.toml")).unwrap_err();
    assert_eq!((e.line, e.column, e.field.as_str()), (1, 1, "file"));
    assert_eq!(e.origin, "/nonexistent/dir/x.toml");
    // No text to point into: no line and column in the message.
    assert!(
        e.to_string()
            .starts_with("/nonexistent/dir/x.toml: cannot read the scenario file"),
        "{e}"
    );
}

#[test]
fn load_named_takes_a_builtin_name_or_a_path_and_lists_builtins_otherwise() {
    let s = load_named("four_routes").expect("built in");
    assert_eq!(s.agents.len(), 4);
    assert_eq!(
        load_named("four_routes.toml").map(|s| s.name),
        Ok(s.name.clone())
    );
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("builtin/crossing.toml");
    let from_file = load_named(&path.to_string_lossy()).expect("a file");
    assert_eq!(from_file.origin, path.display().to_string());
    assert_eq!(from_file.name, "crossing");

    let e = load_named("no/such/four_routs").unwrap_err();
    assert_eq!(e.origin, "no/such/four_routs");
    assert!(
        e.message
            .starts_with("no such file, and not the name of a built-in scenario"),
        "{e}"
    );
    let dir = load_named(env!("CARGO_MANIFEST_DIR")).unwrap_err();
    assert!(
        dir.message.starts_with("is a directory, not a file,"),
        "{dir}"
    );
    for name in builtin_names() {
        assert!(e.message.contains(name), "{e}");
    }
    // A path is not second-guessed...
    assert!(!e.message.contains("did you mean"), "{e}");
    // ...a misspelt name is.
    for (typo, meant) in [
        ("cluter", "clutter"),
        ("slalum", "slalom"),
        ("four_routs", "four_routes"),
        ("formation-line", "formation_line"),
    ] {
        let e = load_named(typo).unwrap_err();
        assert!(
            e.message.contains(&format!("(did you mean `{meant}`?)")),
            "{typo}: {e}"
        );
    }
    let e = load_named("zzqqxx").unwrap_err();
    assert!(!e.message.contains("did you mean"), "{e}");
}

#[test]
fn builtin_scenarios_have_what_they_promise() {
    let one = load_named("one_route").expect("loads");
    assert_eq!(one.agents.len(), 1);
    assert!(one.obstacles.is_empty());
    let route = one.agents[0].route.as_ref().expect("a route");
    assert!((35.0..=50.0).contains(&path_length(one.agents[0].start, route)));

    let four = load_named("four_routes").expect("loads");
    assert_eq!(four.agents.len(), 4);
    assert!(!four.obstacles.is_empty());
    for (i, a) in four.agents.iter().enumerate() {
        let ra = a.route.as_ref().expect("a route");
        assert!((45.0..=55.0).contains(&path_length(a.start, ra)));
        for b in &four.agents[i + 1..] {
            let rb = b.route.as_ref().expect("a route");
            let gap = polyline_gap(&with_start(a.start, ra), &with_start(b.start, rb));
            // Footprints (bounding radius 1.7) stay more than 4 m apart.
            assert!(
                gap - 2.0 * a.vehicle.bounding_radius() > 4.0,
                "{} {} {gap}",
                a.id,
                b.id
            );
        }
        for o in &four.obstacles {
            let g = polyline_point_gap(&with_start(a.start, ra), o.center_at(0.0));
            assert!(
                g - o.bounding_radius() - a.vehicle.bounding_radius() > 1.0,
                "{gap}",
                gap = g
            );
        }
    }

    let x = load_named("crossing").expect("loads");
    let (a, b) = (&x.agents[0], &x.agents[1]);
    let to_cross = |s: StartState| (s.x - 20.0).hypot(s.y);
    assert_eq!(to_cross(a.start), to_cross(b.start));
    assert_eq!(a.vehicle, b.vehicle);
    assert!(x.obstacles.is_empty());
    assert_eq!(a.route.as_ref().map(|r| r[0]), Some([20.0, 0.0]));
    assert_eq!(b.route.as_ref().map(|r| r[0]), Some([20.0, 0.0]));

    let t = load_named("tracking").expect("loads");
    let a = &t.agents[0];
    assert_eq!((a.start.x, a.start.y, a.start.speed), (10.0, 0.0, 1.0));
    assert!((a.start.theta - std::f64::consts::FRAC_PI_3).abs() < 1e-9);
    let end = *a.route.as_ref().and_then(|r| r.last()).expect("a route");
    assert_eq!((a.goal.x, a.goal.y, a.goal.radius), (end[0], end[1], 1.5));
}

fn with_start(s: StartState, route: &[[f64; 2]]) -> Vec<[f64; 2]> {
    std::iter::once([s.x, s.y])
        .chain(route.iter().copied())
        .collect()
}

fn path_length(s: StartState, route: &[[f64; 2]]) -> f64 {
    with_start(s, route)
        .windows(2)
        .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
        .sum()
}

fn point_segment_gap(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 {
        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p[0] - a[0] - t * dx).hypot(p[1] - a[1] - t * dy)
}

fn polyline_point_gap(line: &[[f64; 2]], p: [f64; 2]) -> f64 {
    line.windows(2)
        .map(|w| point_segment_gap(p, w[0], w[1]))
        .fold(f64::INFINITY, f64::min)
}

/// Smallest distance between two polylines that do not cross.
fn polyline_gap(a: &[[f64; 2]], b: &[[f64; 2]]) -> f64 {
    let ab = a.iter().map(|&p| polyline_point_gap(b, p));
    let ba = b.iter().map(|&p| polyline_point_gap(a, p));
    ab.chain(ba).fold(f64::INFINITY, f64::min)
}

#[test]
fn points_with_the_wrong_number_of_coordinates_are_rejected() {
    let e = bad(&base_with(&[
        "[[obstacle]]",
        r#"shape = "circle""#,
        "center = [50.0, 30.0, 1.0]",
        "radius = 1.0",
    ]));
    assert_at(&e, 12, 10, "obstacle[0].center");
    assert_eq!(e.message, "must be 2 numbers [x, y], got 3");
    let e = bad(&base_with(&["route = [[20.0, 10.0], [30.0]]"]));
    assert_at(&e, 10, 24, "agent[id=1].route[1]");
    let e = bad(&base_with(&["[vehicle]", "kn = [1.0, 2.0, 3.0, 4.0]"]));
    assert_at(&e, 11, 6, "vehicle.kn");
}

#[test]
fn a_loaded_scenario_serializes() {
    let s = load_named("contract_example").expect("loads");
    let text = toml::to_string(&s).expect("serializes");
    assert!(text.contains("shape = \"polygon\""), "{text}");
}

#[test]
fn a_scenario_can_be_given_another_seed() {
    let s = crate::load_named("one_route").expect("built-in");
    let t = s.with_seed(42).expect("same scenario, new seed");
    assert_eq!(t.seed, 42);
    assert!(t.text.contains("seed = 42"));
    assert_eq!(t.agents, s.agents);
    assert_eq!(
        t.with_seed(s.seed).expect("and back").text.trim_end(),
        s.text.trim_end()
    );
}

#[test]
fn a_seed_written_any_way_toml_allows_is_replaced() {
    for (written, hint) in [
        ("\"seed\" = 1", "quoted key"),
        ("'seed'=1 # the first", "literal key, comment"),
        ("seed = 0x1", "hexadecimal"),
        ("  seed   =   1", "indented"),
    ] {
        let text = format!(
            "name = \"s\"\n{written}\nduration = 20.0\n[world]\nbounds = [0.0, 0.0, 40.0, 20.0]\n\
             [[agent]]\nid = 1\nstart = {{ x = 5.0, y = 5.0, theta = 0.0 }}\ngoal = {{ x = 30.0, y = 5.0 }}\n"
        );
        let s = load_str(&text, "t").expect(hint);
        assert_eq!(s.seed, 1, "{hint}");
        let t = s.with_seed(99).expect(hint);
        assert_eq!(t.seed, 99, "{hint}: {}", t.text);
        // Only the value changed.
        assert_eq!(t.text.lines().count(), text.lines().count(), "{hint}");
    }
}

/// Three agents (ids 1 to 3), then `extra` lines.
fn three_with(extra: &[&str]) -> String {
    let mut lines = vec![
        "[[agent]]",
        "id = 2",
        "start = { x = 10.0, y = 20.0, theta = 0.0 }",
        "goal = { x = 90.0, y = 20.0 }",
        "[[agent]]",
        "id = 3",
        "start = { x = 10.0, y = 30.0, theta = 0.0 }",
        "goal = { x = 90.0, y = 30.0 }",
    ];
    lines.extend_from_slice(extra);
    base_with(&lines)
}

#[test]
fn formations_load_with_their_slots() {
    let s = ok(&three_with(&[
        "[formation]",
        "leader = 1",
        "followers = [2, 3]",
        r#"shape = "triangle""#,
        "leg = 6.0",
        "apex_angle = 1.0472",
    ]));
    let f = s.formation.expect("a formation");
    assert_eq!((f.leader, f.followers.clone()), (1, vec![2, 3]));
    let crate::formation::FormationShape::Triangle { leg, apex_angle } = f.shape else {
        panic!("a triangle: {:?}", f.shape)
    };
    assert_eq!(leg, 6.0);
    let (c, sn) = ((apex_angle / 2.0).cos(), (apex_angle / 2.0).sin());
    assert!((f.slots[0][0] + 6.0 * c).abs() < 1e-12 && (f.slots[0][1] - 6.0 * sn).abs() < 1e-12);
    assert!((f.slots[1][1] + 6.0 * sn).abs() < 1e-12);
    assert_eq!(f.slot_of(3), Some(f.slots[1]));
    assert_eq!(f.slot_of(1), None);
    let s = ok(&three_with(&[
        "[formation]",
        "leader = 2",
        "followers = [3, 1]",
        r#"shape = "line""#,
        "spacing = 7.0",
    ]));
    assert_eq!(
        s.formation.expect("line").slots,
        vec![[-7.0, 0.0], [-14.0, 0.0]]
    );
    let s = ok(&three_with(&[
        "[formation]",
        "leader = 1",
        "followers = [2, 3]",
        r#"shape = "slots""#,
        "slots = [[-5.0, 4.0], [-10.0, -4.0]]",
    ]));
    assert_eq!(
        s.formation.expect("slots").slots,
        vec![[-5.0, 4.0], [-10.0, -4.0]]
    );
    assert_eq!(ok(&base_with(&[])).formation, None);
}

#[test]
fn formation_rules_are_checked_where_they_are_written() {
    let f = |lines: &[&str]| {
        let mut all = vec!["[formation]"];
        all.extend_from_slice(lines);
        bad(&three_with(&all))
    };
    // Line 19 is the first line after `[formation]`.
    let e = f(&[
        "leader = 9",
        "followers = [2]",
        r#"shape = "line""#,
        "spacing = 7.0",
    ]);
    assert_at(&e, 19, 10, "formation.leader");
    let e = f(&[
        "leader = 1",
        "followers = [2, 1]",
        r#"shape = "line""#,
        "spacing = 7.0",
    ]);
    assert_at(&e, 20, 17, "formation.followers");
    assert!(e.message.contains("leader"), "{e}");
    let e = f(&[
        "leader = 1",
        "followers = [2, 2]",
        r#"shape = "line""#,
        "spacing = 7.0",
    ]);
    assert!(e.message.contains("twice"), "{e}");
    // Agent 3 (the last table before the formation) with a route.
    let e = bad(&three_with(&[
        "route = [[50.0, 30.0], [90.0, 30.0]]",
        "[formation]",
        "leader = 1",
        "followers = [2, 3]",
        r#"shape = "line""#,
        "spacing = 7.0",
    ]));
    assert_at(&e, 21, 17, "formation.followers");
    assert!(e.message.contains("agent 3 has a `route`"), "{e}");
    let e = f(&[
        "leader = 1",
        "followers = [4]",
        r#"shape = "line""#,
        "spacing = 7.0",
    ]);
    assert!(e.message.contains("not in the scenario"), "{e}");
    let e = f(&[
        "leader = 1",
        "followers = []",
        r#"shape = "line""#,
        "spacing = 7.0",
    ]);
    assert_at(&e, 20, 13, "formation.followers");
    let e = f(&[
        "leader = 1",
        "followers = [2]",
        r#"shape = "triangle""#,
        "leg = 6.0",
    ]);
    assert_at(&e, 21, 9, "formation.apex_angle");
    let e = f(&[
        "leader = 1",
        "followers = [2]",
        r#"shape = "triangle""#,
        "leg = 6.0",
        "apex_angle = 3.5",
    ]);
    assert_at(&e, 23, 14, "formation.apex_angle");
    let e = f(&[
        "leader = 1",
        "followers = [2]",
        r#"shape = "line""#,
        "spacing = 7.0",
        "leg = 3.0",
    ]);
    assert_at(&e, 23, 7, "formation.leg");
    let e = f(&[
        "leader = 1",
        "followers = [2, 3]",
        r#"shape = "slots""#,
        "slots = [[-5.0, 0.0]]",
    ]);
    assert_at(&e, 22, 9, "formation.slots");
    // Two slots 1 m apart: 3 m long cars overlap.
    let e = f(&[
        "leader = 1",
        "followers = [2, 3]",
        r#"shape = "slots""#,
        "slots = [[-6.0, 0.0], [-7.0, 0.0]]",
    ]);
    assert_at(&e, 22, 23, "formation.slots");
    assert!(e.message.contains("overlaps follower 2"), "{e}");
    let e = f(&[
        "leader = 1",
        "followers = [2]",
        r#"shape = "line""#,
        "spacing = 1.0",
    ]);
    assert!(e.message.contains("overlaps the leader"), "{e}");
    let e = f(&["leader = 1", "followers = [2]", r#"shape = "square""#]);
    assert_eq!(e.field, "formation.shape");
}

#[test]
fn the_kinds_names_are_the_ones_scenario_files_use() {
    for k in [ControllerKind::Pi, ControllerKind::Fuzzy] {
        assert_eq!(toml::Value::try_from(k), Ok(toml::Value::from(k.name())));
    }
    for k in [GuidanceKind::PurePursuit, GuidanceKind::Los] {
        assert_eq!(toml::Value::try_from(k), Ok(toml::Value::from(k.name())));
    }
}

#[test]
fn more_obstacles_than_a_perception_message_carries_are_refused_at_the_first_extra_one() {
    let disc = |i: usize| {
        format!(
            "[[obstacle]]\nshape = \"circle\"\ncenter = [{}.0, 40.0]\nradius = 0.1",
            i % 90 + 5
        )
    };
    let tables: Vec<String> = (0..MAX_OBSTACLES).map(disc).collect();
    let refs: Vec<&str> = tables.iter().map(String::as_str).collect();
    assert_eq!(ok(&base_with(&refs)).obstacles.len(), MAX_OBSTACLES);
    let mut tables = tables;
    tables.push(disc(MAX_OBSTACLES));
    let refs: Vec<&str> = tables.iter().map(String::as_str).collect();
    let e = bad(&base_with(&refs));
    // Each table is 4 lines after the 9 of the base: the 257th opens on line 9 + 4 * 256 + 1.
    assert_at(&e, 9 + 4 * MAX_OBSTACLES + 1, 1, "obstacle[256]");
    assert!(e.message.contains("at most 256 obstacles"), "{e}");
    assert!(e.message.contains("got 257"), "{e}");
}

#[test]
fn a_static_obstacle_wholly_outside_the_bounds_is_refused_and_a_moving_one_may_enter() {
    // The base's bounds are [0, 0, 100, 50].
    let e = bad(&base_with(&[
        "[[obstacle]]",
        r#"shape = "circle""#,
        "center = [150.0, 10.0]",
        "radius = 2.0",
    ]));
    assert_at(&e, 10, 1, "obstacle[0]");
    assert!(e.message.contains("wholly outside the world bounds"), "{e}");
    // Half in: fine (the part inside is a wall's bite).
    ok(&base_with(&[
        "[[obstacle]]",
        r#"shape = "circle""#,
        "center = [101.0, 10.0]",
        "radius = 2.0",
    ]));
    ok(&base_with(&[
        "[[obstacle]]",
        r#"shape = "circle""#,
        "center = [110.0, 40.0]",
        "radius = 1.0",
        "velocity = [-1.0, 0.0]",
    ]));
}

#[test]
fn a_throttle_gain_that_turns_negative_below_the_top_speed_is_refused() {
    // Kn(0) = 0.5 > 0 but Kn(4) = -2.7: gas brakes the car at speed.
    let e = bad(&base_with(&["[vehicle]", "kn = [-0.2, 0.0, 0.5]"]));
    assert_at(&e, 11, 6, "vehicle.kn");
    assert!(e.message.contains("Kn(4) = -2.7"), "{e}");
    // Negative only past the top speed: fine.
    ok(&base_with(&["[vehicle]", "kn = [-0.2, 0.0, 4.0]"]));
}

#[test]
fn a_stale_timeout_under_two_planning_periods_is_refused() {
    let e = bad(&base_with(&["[coordination]", "stale_timeout = 0.01"]));
    assert_at(&e, 11, 17, "coordination.stale_timeout");
    assert!(e.message.contains("two planning periods"), "{e}");
    assert_eq!(
        ok(&base_with(&["[coordination]", "stale_timeout = 0.2"]))
            .coordination
            .stale_timeout,
        0.2
    );
    // Unwritten, it follows a slow planner: five periods at 2 Hz.
    for extra in [
        &["[timing]", "plan_hz = 2.0"][..],
        &[
            "[timing]",
            "plan_hz = 2.0",
            "[coordination]",
            "safety_distance = 2.0",
        ],
    ] {
        assert_eq!(ok(&base_with(extra)).coordination.stale_timeout, 2.5);
    }
}

#[test]
fn a_route_that_ends_outside_its_goal_region_is_refused() {
    let e = bad(&base_with(&["route = [[50.0, 10.0], [80.0, 10.0]]"]));
    assert_at(&e, 10, 24, "agent[id=1].route[1]");
    assert!(e.message.contains("10.00 m from the goal centre"), "{e}");
    ok(&base_with(&["route = [[50.0, 10.0], [89.0, 10.5]]"]));
}

#[test]
fn a_goal_region_wider_than_the_world_is_refused() {
    // The base world is 100 m by 50 m: its diagonal is 111.8 m.
    let text = base_with(&[]).replace(
        "goal = { x = 90.0, y = 10.0 }",
        "goal = { x = 90.0, y = 10.0, radius = 1e9 }",
    );
    let e = bad(&text);
    assert_at(&e, 9, 39, "agent[id=1].goal.radius");
    assert!(e.message.contains("diagonal, 111.803 m"), "{e}");
    let text = base_with(&[]).replace(
        "goal = { x = 90.0, y = 10.0 }",
        "goal = { x = 90.0, y = 10.0, radius = 111.0 }",
    );
    assert_eq!(ok(&text).agents[0].goal.radius, 111.0);
}

#[test]
fn the_goal_region_holds_its_edge_and_says_how_far_a_point_outside_is() {
    let g = Goal {
        x: 10.0,
        y: -2.0,
        radius: 1.5,
    };
    assert!(g.contains(10.0, -2.0) && g.contains(11.5, -2.0) && g.contains(10.75, -0.75));
    assert!(!g.contains(11.51, -2.0) && !g.contains(11.1, -0.9));
    assert_eq!(g.distance_outside(10.5, -2.0), 0.0);
    assert!((g.distance_outside(14.0, 1.0) - 3.5).abs() < 1e-12);
}
