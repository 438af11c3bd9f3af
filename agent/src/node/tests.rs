//! The agent's tick loop against a simulated car whose dynamics are not the agent's model.

use super::*;
use crate::coordination::StopCall;
use crate::cycle::{coordination_events, RESYNC_DISTANCE};
use crate::planner::tests::{lane, load, one_agent_timed};
use ipc_types::StopReason;
use ipc_types::TrajectoryPoint;
use vehicle::{Plant, VehicleParams};

/// What a run of one agent did.
struct Run {
    reached: bool,
    /// Largest distance of the car from the latest trajectory it published, at the same time.
    max_tracking_error: f64,
    /// The events it published, with their ticks.
    events: Vec<(u64, AgentEvent)>,
    /// The car's state at the end.
    last: CarState,
    /// The car's highest speed, m/s.
    top_speed: f64,
}

/// Runs agent 1 of `scenario` to its goal in lockstep against a plant with parameters `car`
/// (the agent's own model may differ), sensing the scenario's obstacles where they start (these
/// tests have static ones only).
fn run(scenario: &Scenario, car: VehicleParams, max_time: f64) -> Run {
    drive(scenario, car, max_time, |_, _, _| {})
}

/// [`run`], calling `before` with the agent, the tick and the car's state before each tick
/// (to make it hear other agents).
fn drive(
    scenario: &Scenario,
    car: VehicleParams,
    max_time: f64,
    mut before: impl FnMut(&mut Agent, u64, &CarState),
) -> Run {
    let spec = &scenario.agents[0];
    let mut agent = match Agent::start(scenario, spec.id, Budget::Extensions(100)) {
        Ok(a) => a,
        Err(e) => panic!("{e}"),
    };
    let start = CarState {
        x: spec.start.x,
        y: spec.start.y,
        theta: spec.start.theta,
        ..Default::default()
    };
    let mut world = Plant::new(car, start, scenario.timing.physics_dt);
    let dt = scenario.control_period();
    let mut published: Vec<TrajectoryPoint> = Vec::new();
    let mut out = Run {
        reached: false,
        max_tracking_error: 0.0,
        events: Vec::new(),
        last: start,
        top_speed: 0.0,
    };
    for tick in 0..(max_time / dt).round() as u64 {
        let time = tick as f64 * dt;
        let s = world.state();
        out.last = s;
        out.top_speed = out.top_speed.max(s.v);
        before(&mut agent, tick, &s);
        if let Some(p) = published.iter().find(|p| (p.t - time).abs() < 1e-9) {
            let e = (p.x - s.x).hypot(p.y - s.y);
            out.max_tracking_error = out.max_tracking_error.max(e);
        }
        let input = TickInput {
            tick,
            time,
            state: s,
            plan_due: ipc_types::is_plan_tick(
                tick,
                scenario.timing.control_hz,
                scenario.timing.plan_hz,
            ),
            perception: Some((scenario.obstacles.clone(), time)),
        };
        let o = agent.process(&input);
        out.events.extend(o.events.iter().map(|e| (tick, *e)));
        if o.finished {
            out.reached = true;
            break;
        }
        if let Some(t) = &o.trajectory {
            published = t.valid_points().to_vec();
        }
        let Some((actuation, _)) = o.command else {
            break;
        };
        for _ in 0..scenario.physics_steps_per_control() {
            world.step(actuation);
        }
    }
    out
}

fn open_road(timing: &str) -> Scenario {
    one_agent_timed(
        [0.0, -15.0, 80.0, 15.0],
        [3.0, 0.0],
        [70.0, 6.0],
        "",
        timing,
    )
}

/// Runs the open road with a car whose speed lag is `lag` times and whose drive gain `Kn` is
/// `gain` times the agent's model's.
fn run_unlike_its_model(lag: f64, gain: f64) -> Run {
    let scenario = open_road("");
    let mut car = scenario.agents[0].vehicle;
    car.speed_tau *= lag;
    car.kn = car.kn.map(|k| k * gain);
    run(&scenario, car, 60.0)
}

#[test]
fn a_car_that_is_its_model_drives_exactly_what_it_published() {
    let scenario = open_road("");
    let r = run(&scenario, scenario.agents[0].vehicle, 60.0);
    assert!(r.reached);
    assert_eq!(r.max_tracking_error, 0.0);
}

#[test]
fn a_car_unlike_its_model_stays_within_centimetres_of_what_it_published() {
    // A real car: a slower speed response and a stronger drive than the agent's model. Plans
    // rooted on predictions alone would run ahead of (or behind) the car by metres over a run;
    // re-rooting at the measured state once it is RESYNC_DISTANCE off keeps what the others
    // see within a cycle's drift of that.
    let r = run_unlike_its_model(1.3, 1.1);
    assert!(r.reached);
    assert!(r.max_tracking_error > 0.0, "the car is not its model");
    assert!(
        r.max_tracking_error < 2.0 * RESYNC_DISTANCE,
        "{} m off its published trajectory",
        r.max_tracking_error
    );
}

#[test]
fn at_a_coarser_prediction_step_the_car_stays_within_centimetres_of_what_it_published() {
    let scenario = open_road("[timing]\nprediction_dt = 0.04\n");
    let r = run(&scenario, scenario.agents[0].vehicle, 60.0);
    assert!(r.reached);
    assert!(
        r.max_tracking_error < 2.0 * RESYNC_DISTANCE,
        "{} m off its published trajectory",
        r.max_tracking_error
    );
}

#[test]
fn a_car_much_slower_to_stop_than_its_model_still_stops_in_its_goal() {
    // Twice the speed lag: it runs well past every stop its model predicts. Planning its
    // final stop afresh from where it is each cycle moved the stop on by a braking distance
    // every time, and the car crept through its goal region and circled; it brakes in the
    // goal region instead.
    let r = run_unlike_its_model(2.0, 1.2);
    assert!(r.reached);
    // About what a car this far off its model drifts in a planning period (5 cm measured).
    assert!(
        r.max_tracking_error < 0.08,
        "{} m off its published trajectory",
        r.max_tracking_error
    );
}

#[test]
fn a_car_that_finds_no_way_on_warns_the_car_it_brakes_too_close_to() {
    // Agent 2 (lower priority) stands in agent 1's lane after an emergency stop of its own,
    // 3 m ahead of agent 1's front: agent 1 can neither swerve nor stop 2 m short.
    let scenario = load(
        "name = \"t\"\nseed = 3\nduration = 60.0\n[world]\nbounds = [0.0, -15.0, 80.0, 15.0]\n\
         [[agent]]\nid = 1\nstart = { x = 3.0, y = 0.0, theta = 0.0 }\ngoal = { x = 70.0, y = 0.0 }\n\
         [[agent]]\nid = 2\nstart = { x = 10.0, y = -12.0, theta = 0.0 }\ngoal = { x = 60.0, y = -12.0 }\n",
    );
    let car = scenario.agents[0].vehicle;
    let dt = scenario.control_period();
    let timing = scenario.timing;
    let mut injected_at = None;
    let r = drive(&scenario, car, 12.0, |agent, tick, s| {
        let time = tick as f64 * dt;
        let next_plans = ipc_types::is_plan_tick(tick + 1, timing.control_hz, timing.plan_hz);
        if injected_at.is_some() || time < 5.0 || !next_plans {
            return;
        }
        // Heard this tick, used from the next: its rear 3 m beyond agent 1's front.
        let ahead = (car.length - car.rear_overhang) + 3.0 + car.rear_overhang;
        let (sin, cos) = s.theta.sin_cos();
        let at = |t: f64| TrajectoryPoint {
            t,
            x: s.x + ahead * cos,
            y: s.y + ahead * sin,
            theta: s.theta,
            v: 0.0,
        };
        let mut t = Trajectory {
            header: Header {
                tick,
                sim_time: time,
                ..Header::default()
            },
            agent: 2,
            priority: 2,
            flags: Trajectory::EMERGENCY,
            length: car.length,
            width: car.width,
            rear_overhang: car.rear_overhang,
            ..Trajectory::default()
        };
        t.set_points(&[at(time), at(time + dt)]);
        agent.hear(&t);
        injected_at = Some((tick, s.v));
    });
    let (injected, speed) = injected_at.expect("the car was driving at 5 s");
    assert!(speed > 2.0, "at {speed} m/s it could stop short");
    let after = |kind| {
        r.events
            .iter()
            .find(|(tick, e)| *tick > injected && e.kind() == Some(kind))
            .copied()
    };
    let (stop_tick, stop) = after(EventKind::EmergencyStop).expect("it stops");
    assert_eq!(stop.reason, StopReason::NoSafePlan as u32);
    let (warn_tick, warning) = after(EventKind::CollisionWarning).expect("and warns");
    assert_eq!((warn_tick, warning.other), (stop_tick, 2));
    // `value`: the smallest predicted distance of the two, under the safety distance.
    assert!(warning.value < 2.0, "{warning:?}");
}

#[test]
fn a_car_up_a_blind_lane_stops_where_it_can_still_drive_on() {
    // The goal lies beyond the wall that closes the lane, and a car cannot reverse: every spot
    // within a turn's length of the wall is a dead end. Driving on into one (its rest spot the
    // best of its partial plans, each a dead end) left it nose to the wall for good; it drives
    // to the last rest spot it committed that is not a dead end instead, and waits there.
    let scenario = one_agent_timed(
        [0.0, -15.0, 60.0, 15.0],
        [3.0, 0.0],
        [50.0, 0.0],
        &lane(24.0, true),
        "",
    );
    let car = scenario.agents[0].vehicle;
    let r = run(&scenario, car, 40.0);
    assert!(!r.reached);
    assert!(r.last.v.abs() < 1e-3, "still moving: {:?}", r.last);
    // It can still drive on from where it waits: straight ahead the lane is clear for two
    // of its turn radii (the escape test), 7 m, in front of it.
    let front = r.last.x + car.length - car.rear_overhang;
    let room = 2.0 * 1.2 * car.wheelbase / car.max_steer.tan();
    assert!(
        front + room <= 24.0,
        "waits {:.2} m short of the wall: a dead end",
        24.0 - front
    );
    // Nor does it stop short for nothing: it drove up the lane (its front started at 5.5 m) to
    // within 1.5 m of the last spot it can drive on from (16.1 m, measured).
    assert!(
        front >= 24.0 - room - 1.5,
        "waits {:.2} m short of the wall: further back than it need",
        24.0 - front
    );
    // And it got there on plans, without braking out of one.
    let stops: Vec<_> = r
        .events
        .iter()
        .filter(|(_, e)| e.kind() == Some(EventKind::EmergencyStop))
        .collect();
    assert!(stops.is_empty(), "{stops:?}");
}

#[test]
fn a_stop_for_want_of_anything_but_dead_ends_says_so() {
    let input = TickInput {
        tick: 5,
        time: 0.2,
        state: CarState::default(),
        plan_due: true,
        perception: None,
    };
    let call = StopCall {
        other: 0,
        reason: StopReason::NoSafePlan,
        conflict_in: 0.0,
    };
    let text = |dead_end: bool| {
        let events = coordination_events(&input, &[], &[], Some(call), &[], dead_end);
        assert_eq!(events.len(), 1);
        assert_eq!(events[0].kind, EventKind::EmergencyStop);
        events[0].text.clone()
    };
    assert_eq!(text(true), "no safe continuation but into a dead end");
    assert_eq!(text(false), "no safe continuation found");
}

#[test]
fn a_car_turning_onto_a_new_leg_does_not_speed_up_past_its_top_speed() {
    // A wall across the way: the car swerves round it, and at 14 s a new plan turns it
    // through about 115 degrees onto a leg whose reference ramps up from its speed. Its rear
    // axle stays behind that leg's start for most of a second; the ramp's feed-forward pushed
    // on all that time and took the car to 4.9 m/s (top speed 4).
    let scenario = load(
        "name = \"wall\"\nseed = 1\nduration = 60.0\n[world]\nbounds = [0.0, 0.0, 100.0, 40.0]\n\
         [[agent]]\nid = 1\nstart = { x = 5.0, y = 5.0, theta = 0.0 }\ngoal = { x = 95.0, y = 5.0 }\n\
         [[obstacle]]\nshape = \"rect\"\ncenter = [50.0, 10.0]\nsize = [1.0, 20.0]\nangle = 0.0\n",
    );
    let top = scenario.agents[0].vehicle.max_speed;
    let r = run(&scenario, scenario.agents[0].vehicle, 60.0);
    assert!(r.reached);
    // Nor past it at all: the speed governor (`control::speed::top_accel`) also stops the PI's
    // overshoot after the launch from rest (4.04 m/s before it).
    assert!(
        r.top_speed <= top,
        "top speed {} m/s, limit {top} m/s",
        r.top_speed
    );
}

#[test]
fn the_planner_keeps_the_scenarios_clearance_in_either_clock() {
    let clearance = |scenario: &Scenario, budget| match Agent::start(scenario, 1, budget) {
        Ok(mut agent) => match agent.planning() {
            Some(p) => p.planner().clearance(),
            None => panic!("agent 1 plans"),
        },
        Err(e) => panic!("{e}"),
    };
    let default = open_road("");
    let realtime = Budget::WallClock(Duration::from_millis(70));
    for budget in [Budget::Extensions(10), realtime] {
        assert_eq!(clearance(&default, budget), scenarios::DEFAULT_CLEARANCE);
    }
    let mut none = open_road("");
    none.planner.clearance = 0.0;
    assert_eq!(clearance(&none, Budget::Extensions(10)), 0.0);
    assert_eq!(clearance(&none, realtime), 0.0);
    // A coarser prediction than the world's step keeps its own floor.
    let mut coarse = open_road("[timing]\nprediction_dt = 0.04\n");
    coarse.planner.clearance = 0.0;
    assert_eq!(
        clearance(&coarse, Budget::Extensions(10)),
        crate::planner::Tuning::DEFAULT.prediction_clearance
    );
}

/// The start of each plan committed in a run of the open road where another agent's
/// trajectories arrive `lag` seconds after they were published (a real-time agent's hearing
/// delay on), against the tick it was committed at: `(tick time, start)`.
fn plan_starts_when_heard(lag: f64) -> (Run, Vec<(f64, f64)>) {
    let scenario = open_road("");
    let dt = scenario.control_period();
    let mut seen: Vec<f64> = Vec::new();
    let mut starts = Vec::new();
    let run = drive(
        &scenario,
        scenario.agents[0].vehicle,
        60.0,
        |agent, tick, _| {
            let Mode::Plan(d) = &mut agent.mode else {
                panic!("agent 1 plans");
            };
            let now = tick as f64 * dt;
            if tick == 0 {
                d.hearing = Some(HearingDelay::new(dt, 0.5));
            }
            // What process() committed at the tick before this one.
            for s in d.executor.pending_starts() {
                if !seen.iter().any(|&x| (x - s).abs() < 1e-9) {
                    seen.push(s);
                    starts.push((now - dt, s));
                }
            }
            // Agent 2, standing far off the road, published at `now - lag`.
            let points: Vec<TrajectoryPoint> = (0..10)
                .map(|i| TrajectoryPoint {
                    t: now - lag + f64::from(i) * dt,
                    x: 40.0,
                    y: 14.0,
                    theta: 0.0,
                    v: 0.0,
                })
                .collect();
            let mut t = Trajectory {
                agent: 2,
                priority: 2,
                ..Trajectory::default()
            };
            t.set_points(&points);
            agent.hear(&t);
        },
    );
    (run, starts)
}

#[test]
fn heard_late_a_car_drives_no_plan_before_the_others_can_have_heard_it() {
    let dt = open_road("").control_period();
    let lag = 0.2;
    let (r, starts) = plan_starts_when_heard(lag);
    assert!(r.reached);
    assert_eq!(r.max_tracking_error, 0.0, "it drives what it published");
    assert!(starts.len() > 20, "{} plans", starts.len());
    // Committed at a tick, a plan starts no sooner than the next tick and the lag after it:
    // what the others have heard by then is what the car drives.
    for &(at, start) in &starts {
        assert!(
            start - at >= dt + lag - 1e-9,
            "a plan committed at {at:.2} s starts at {start:.2} s"
        );
    }
    // Heard at once (one host), plans start at the next planning tick as they always have.
    let (r, starts) = plan_starts_when_heard(0.0);
    assert!(r.reached);
    let soonest = 1.0 / open_road("").timing.plan_hz + dt;
    assert!(starts
        .iter()
        .all(|&(at, start)| start - at <= soonest + 1e-9));
}
