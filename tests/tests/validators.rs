//! Invalid messages fed to running processes: each process must log the message with its
//! service and field, skip it and go on (docs/contract.md: "an invalid message is logged with
//! its service and field and skipped").
//!
//! A robot driver, a buggy agent or an intruder on the bus can publish anything a topic's type
//! can hold: NaN coordinates, a negative speed, trajectory times out of order, counts past a
//! message's capacity, ids no robot of the run has. Every validator of `ipc-types` (RobotState,
//! Perception, Command, Trajectory, AgentEvent, PlanStats, Truth, ClockTick) gets such messages
//! on the real services of a real run, at the processes that subscribe to them:
//!
//! - `--world external`, the test being the robot driver: bad states (agent and monitor) and
//!   bad perception (agent) among the good ones, bad trajectories, events, statistics and
//!   commands (monitor) and bad clock ticks (agent and monitor). The car must still get home.
//! - a lockstep run with a planning agent and a route tracker, the test a second publisher on
//!   their topics: bad commands and events (world and monitor), bad truth (monitor) and bad
//!   trajectories (the planning agent and the monitor), and an event on agent 1's topic about
//!   agent 2 (world and monitor: it passes the validator, but taken it parked car 2 at its
//!   start and reported it at its goal). Every car must still get home.
//!
//! Each case names the field its validator must blame, and the test checks the process's log in
//! the run directory (`logs/<process>.log`) for the exact line it writes.

use ipc_types::bus::{Bus, Waiter};
use ipc_types::names::RunId;
use ipc_types::{
    is_plan_tick, AgentEvent, ClockTick, Command, EventKind, Header, Inbox, Message, MessageError,
    ObstacleKind, ObstacleMsg, Outbox, Perception, PlanStats, RobotState, RunPhase, StateFlags,
    Trajectory, TrajectoryPoint, Truth,
};
use std::path::Path;
use std::process::{Child, Command as Process, Stdio};
use std::time::{Duration, Instant};
use tests::{assert_no_leftovers, fleet_exe, run_id, test_dir, Watchdog};
use vehicle::{Actuation, CarState, Plant};

/// How long any one thing the test waits for may take: generous for a loaded 2-core machine.
const PATIENCE: Duration = Duration::from_secs(90);

/// A way of spoiling a valid message, and the field its validator must then name.
type Case<T> = (&'static str, fn(&mut T));

/// A publisher on one of the run's services, with the `sender` its headers carry.
struct Port<T: Message> {
    out: Outbox<T>,
    sender: u32,
}

impl<T: Message> Port<T> {
    fn open(bus: &Bus, service: &str, sender: u32) -> Self {
        Self {
            out: bus.outbox(service, sender).expect("a publisher slot"),
            sender,
        }
    }

    fn send(&mut self, msg: &T) {
        self.out.send(msg).expect("sent");
    }
}

/// The bad messages sent so far and the log lines they must produce.
struct Injector {
    /// The robot ids of the run, as the processes validate with.
    known: Vec<u32>,
    /// (process log, line it must hold).
    expected: Vec<(&'static str, String)>,
}

impl Injector {
    /// Sends `good` spoilt by each case on `port`; the processes `readers` must log each.
    fn send<T: Message>(
        &mut self,
        port: &mut Port<T>,
        good: &T,
        cases: &[Case<T>],
        readers: &[&'static str],
    ) {
        for (field, spoil) in cases {
            let mut msg = *good;
            spoil(&mut msg);
            msg.header_mut().sender = port.sender;
            let error = msg
                .validate(&self.known)
                .expect_err("the case must make the message invalid");
            assert_eq!(field_of(&error), *field, "{error}");
            port.send(&msg);
            let line = format!("invalid message on {}: {error}", port.out.service());
            for reader in readers {
                self.expected.push((reader, line.clone()));
            }
        }
    }

    /// The expected lines that the logs in `dir` do not hold (yet).
    fn missing(&self, dir: &Path) -> Vec<String> {
        self.expected
            .iter()
            .filter(|(log, line)| !read_log(dir, log).contains(line.as_str()))
            .map(|(log, line)| format!("{log}.log: {line}"))
            .collect()
    }
}

/// A stranger's message: valid but for its sender (the port's, 99).
fn stranger<T>() -> Case<T> {
    ("header.sender", |_| {})
}

/// Who reads what: the processes whose logs must name a bad message.
const AGENT: &[&str] = &["agent-1"];
const MONITOR: &[&str] = &["monitor"];
const AGENT_MONITOR: &[&str] = &["agent-1", "monitor"];
const WORLD_MONITOR: &[&str] = &["world", "monitor"];

fn field_of(error: &MessageError) -> &'static str {
    match error {
        MessageError::NotFinite { field, .. }
        | MessageError::OverCapacity { field, .. }
        | MessageError::Unknown { field, .. }
        | MessageError::OutOfRange { field, .. } => field,
        MessageError::ForeignAgent { .. } => "agent",
    }
}

fn read_log(dir: &Path, name: &str) -> String {
    std::fs::read_to_string(dir.join("logs").join(format!("{name}.log"))).unwrap_or_default()
}

/// The launcher, stopped with SIGTERM (its children with it) if the test fails while it runs.
struct Launched(Child);

impl Launched {
    fn start(scenario: &str, id: &str, dir: &Path, extra: &[&str]) -> Self {
        let child = Process::new(fleet_exe())
            .args(["run", scenario, "--run-id", id, "--progress", "off"])
            .args(extra)
            .arg("--out")
            .arg(dir)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("fleet starts");
        Self(child)
    }

    fn assert_running(&mut self, what: &str) {
        if let Some(status) = self.0.try_wait().expect("waitable") {
            panic!("fleet ended ({status}) {what}");
        }
    }

    /// Waits for the launcher's exit, which must say the run succeeded; its report.
    fn succeed(mut self, dir: &Path) -> serde_json::Value {
        let watchdog = Watchdog::new(&self.0, PATIENCE);
        let status = self.0.wait().expect("fleet ends");
        assert!(!watchdog.fired(), "fleet did not end");
        assert_eq!(status.code(), Some(0), "{}", read_log(dir, "monitor"));
        let text = std::fs::read_to_string(dir.join("report.json")).expect("report.json");
        serde_json::from_str(&text).expect("a JSON report")
    }
}

impl Drop for Launched {
    fn drop(&mut self) {
        if let Ok(None) = self.0.try_wait() {
            // SAFETY: signals the launcher this test started.
            unsafe { libc::kill(self.0.id() as i32, libc::SIGTERM) };
            let _ = self.0.wait();
        }
    }
}

/// A valid two-point trajectory of `agent`, at rest.
fn trajectory(agent: u32) -> Trajectory {
    let mut t = Trajectory {
        agent,
        length: 3.0,
        width: 1.6,
        rear_overhang: 0.5,
        ..Trajectory::default()
    };
    let at = |t| TrajectoryPoint {
        t,
        ..TrajectoryPoint::default()
    };
    t.set_points(&[at(0.0), at(0.04)]);
    t
}

/// Bad trajectories: times out of order, too many points, NaN, a negative size, a stranger.
const TRAJECTORIES: [Case<Trajectory>; 5] = [
    ("points.t", |t| t.points[1].t = -1.0),
    ("count", |t| t.count = 513),
    ("points.x", |t| t.points[0].x = f64::NAN),
    ("width", |t| t.width = -1.6),
    ("agent", |t| t.agent = 9),
];

/// The robot's side of the contract for `one_route`: its topics and its model of the car.
struct Driver {
    scenario: scenarios::Scenario,
    spec: scenarios::AgentSpec,
    car: Plant,
    tick: u64,
    /// Whether the agent has answered a state yet (before that it may still be starting).
    answered: bool,
    state_out: Port<RobotState>,
    perception_out: Port<Perception>,
}

impl Driver {
    fn new(bus: &Bus, run: &RunId) -> Self {
        let scenario = scenarios::load_named("one_route").expect("built-in");
        let spec = scenario.agents[0].clone();
        let start = CarState {
            x: spec.start.x,
            y: spec.start.y,
            theta: spec.start.theta,
            v: spec.start.speed,
            delta: 0.0,
        };
        Self {
            state_out: Port::open(bus, &run.robot_state(spec.id), 0),
            perception_out: Port::open(bus, &run.robot_perception(spec.id), 0),
            car: Plant::new(spec.vehicle, start, scenario.timing.physics_dt),
            scenario,
            spec,
            tick: 0,
            answered: false,
        }
    }

    fn header(&self) -> Header {
        Header {
            sim_time: self.tick as f64 * self.scenario.control_period(),
            tick: self.tick,
            ..Header::default()
        }
    }

    /// The car's state of this tick.
    fn state(&self) -> RobotState {
        let s = self.car.state();
        RobotState {
            header: self.header(),
            id: self.spec.id,
            flags: StateFlags::ACTIVE,
            x: s.x,
            y: s.y,
            theta: s.theta,
            v: s.v,
            delta: s.delta,
        }
    }

    /// What the robot senses this tick: nothing (`one_route` has no obstacles).
    fn perception(&self) -> Perception {
        Perception {
            header: self.header(),
            robot: self.spec.id,
            ..Perception::default()
        }
    }

    /// One tick: the perception on a planning tick, the state, then the agent's answer applied
    /// to the car. Until the agent first answers (it may still be starting) the state is sent
    /// again every second; later a state is sent once. True once the agent says it is done.
    fn step(&mut self, commands: &Inbox<Command>, waiter: &Waiter, fleet: &mut Launched) -> bool {
        let timing = self.scenario.timing;
        if is_plan_tick(self.tick, timing.control_hz, timing.plan_hz) {
            let p = self.perception();
            self.perception_out.send(&p);
        }
        let (state, started, tick) = (self.state(), Instant::now(), self.tick);
        let mut sent: Option<Instant> = None;
        let command = loop {
            if sent.is_none_or(|at| !self.answered && at.elapsed() >= Duration::from_secs(1)) {
                self.state_out.send(&state);
                sent = Some(Instant::now());
            }
            // Invalid commands (the test's own, on this topic) are skipped.
            let answer = std::iter::from_fn(|| commands.next_valid(&[self.spec.id]))
                .filter(|c| c.flags & Command::HELLO == 0)
                .filter(|c| c.header.tick == tick || c.flags & Command::DONE != 0)
                .last();
            if let Some(c) = answer {
                break c;
            }
            assert!(started.elapsed() < PATIENCE, "no answer to tick {tick}");
            fleet.assert_running("before the car arrived");
            let _ = waiter.wait(Duration::from_millis(100)).unwrap();
        };
        self.answered = true;
        if command.flags & Command::DONE != 0 {
            return true;
        }
        for _ in 0..self.scenario.physics_steps_per_control() {
            self.car.step(Actuation {
                steer: command.steer,
                throttle: command.throttle,
            });
        }
        self.tick += 1;
        false
    }
}

/// `p` with one obstacle: a valid circle changed by `o`'s fields.
fn one(p: &mut Perception, o: fn(&mut ObstacleMsg)) {
    p.count = 1;
    p.obstacles[0] = ObstacleMsg {
        kind: ObstacleKind::Circle as u32,
        center: [-8.0, -8.0],
        radius: 0.5,
        ..ObstacleMsg::default()
    };
    o(&mut p.obstacles[0]);
}

/// Bad perception, one a tick (an agent keeps two): over capacity, NaN, a negative radius, an
/// unknown shape, too many vertices, a stranger's, no range.
const PERCEPTIONS: [Case<Perception>; 7] = [
    ("count", |p| p.count = 300),
    ("obstacles.center", |p| one(p, |o| o.center[0] = f64::NAN)),
    ("obstacles.radius", |p| one(p, |o| o.radius = -1.0)),
    ("obstacles.kind", |p| one(p, |o| o.kind = 7)),
    ("obstacles.n_vertices", |p| {
        one(p, |o| {
            (o.kind, o.n_vertices) = (ObstacleKind::Polygon as u32, 40)
        })
    }),
    ("robot", |p| p.robot = 9),
    ("sensing_range", |p| p.sensing_range = f64::NAN),
];

/// Bad states, one a tick: a negative speed, NaN, infinity, a stranger's, no time.
const STATES: [Case<RobotState>; 5] = [
    ("v", |s| s.v = -1.0),
    ("x", |s| s.x = f64::NAN),
    ("theta", |s| s.theta = f64::INFINITY),
    ("id", |s| s.id = 9),
    ("header.sim_time", |s| s.header.sim_time = f64::NAN),
];

#[test]
fn bad_states_perception_and_agent_messages_are_logged_and_skipped_and_the_car_gets_home() {
    let test = "validators_external";
    let (id, dir) = (run_id(test), test_dir(test).join("run"));
    let run = RunId::new(&id).unwrap();
    let bus = Bus::open(&run, 1, "robot-driver").unwrap();
    let mut driver = Driver::new(&bus, &run);
    let commands: Inbox<Command> = bus.inbox(&run.robot_command(1), 16).unwrap();
    let clock: Inbox<ClockTick> = bus.inbox(&run.clock(), 16).unwrap();
    let waiter = bus.waiter(&[&commands, &clock]).unwrap();
    // The second publisher of each topic: a stranger's states and perception (sender 99), a
    // buggy agent 1's trajectories, events, statistics and commands, a bad clock.
    let mut stranger_state = Port::open(&bus, &run.robot_state(1), 99);
    let mut stranger_perception = Port::open(&bus, &run.robot_perception(1), 99);
    let mut trajectories = Port::open(&bus, &run.agent_trajectory(1), 1);
    let mut events = Port::open(&bus, &run.agent_event(1), 1);
    let mut stats = Port::open(&bus, &run.agent_stats(1), 1);
    let mut bad_commands = Port::open(&bus, &run.robot_command(1), 1);
    let mut bad_clock = Port::open(&bus, &run.clock(), 0);
    // The monitor declares a robot dead after this long without a state: the driver pauses
    // while it waits for the logs.
    let mut fleet = Launched::start(
        "one_route",
        &id,
        &dir,
        &["--world", "external", "--agent-timeout", "600"],
    );
    let mut inject = Injector {
        known: vec![1],
        expected: vec![],
    };
    // The agent is up and answering (and the monitor, started before it, too).
    while driver.tick < 5 {
        assert!(!driver.step(&commands, &waiter, &mut fleet), "arrived");
    }
    // Sent before the good messages of a tick, so the agent has read them by its answer.
    for i in 0..PERCEPTIONS.len() {
        let (p, s) = (driver.perception(), driver.state());
        inject.send(&mut driver.perception_out, &p, &PERCEPTIONS[i..=i], AGENT);
        if let Some(case) = STATES.get(i) {
            inject.send(&mut driver.state_out, &s, &[*case], AGENT_MONITOR);
        }
        assert!(!driver.step(&commands, &waiter, &mut fleet), "arrived");
    }
    // A stranger's (sender 99), otherwise valid.
    let (p, s) = (driver.perception(), driver.state());
    inject.send(&mut stranger_perception, &p, &[stranger()], AGENT);
    inject.send(&mut stranger_state, &s, &[stranger()], AGENT_MONITOR);
    inject.send(&mut trajectories, &trajectory(1), &TRAJECTORIES, MONITOR);
    let event = AgentEvent {
        agent: 1,
        kind: EventKind::Replan as u32,
        ..AgentEvent::default()
    };
    let event_cases: [Case<AgentEvent>; 4] = [
        ("kind", |e| e.kind = 42),
        ("value", |e| e.value = f64::NAN),
        ("other", |e| e.other = 9),
        ("reason", |e| e.kind = EventKind::EmergencyStop as u32),
    ];
    inject.send(&mut events, &event, &event_cases, MONITOR);
    let stat = PlanStats {
        agent: 1,
        status: 4,
        ..PlanStats::default()
    };
    let stats_cases: [Case<PlanStats>; 4] = [
        ("cycle_time", |s| s.cycle_time = f64::NAN),
        ("status", |s| s.status = 9),
        ("agent", |s| s.agent = 9),
        ("budget", |s| s.budget = f64::INFINITY),
    ];
    inject.send(&mut stats, &stat, &stats_cases, MONITOR);
    let command = Command {
        header: driver.header(),
        robot: 1,
        ..Command::default()
    };
    let command_cases: [Case<Command>; 2] = [
        ("steer", |c| c.steer = f64::NAN),
        ("robot", |c| c.robot = 9),
    ];
    inject.send(&mut bad_commands, &command, &command_cases, MONITOR);
    let tick = ClockTick {
        header: driver.header(),
        phase: RunPhase::Running as u32,
        control_dt: driver.scenario.control_period(),
        ..ClockTick::default()
    };
    // The second would end the run if it were taken.
    let clock_cases: [Case<ClockTick>; 2] = [
        ("phase", |c| c.phase = 9),
        ("header.sim_time", |c| {
            c.phase = RunPhase::Finished as u32;
            c.header.sim_time = f64::NAN;
        }),
    ];
    inject.send(&mut bad_clock, &tick, &clock_cases, AGENT_MONITOR);
    assert!(!driver.step(&commands, &waiter, &mut fleet), "arrived");
    // The agent has read all of it by now; the monitor reads its inboxes at least every second.
    let started = Instant::now();
    while !inject.missing(&dir).is_empty() && started.elapsed() < PATIENCE {
        fleet.assert_running("before the bad messages were logged");
        let _ = waiter.wait(Duration::from_millis(50)).unwrap();
    }
    assert_eq!(inject.missing(&dir), Vec::<String>::new(), "not logged");
    // Then home, as if nothing had happened.
    let limit = (driver.scenario.duration / driver.scenario.control_period()) as u64;
    let mut done = false;
    while !done && driver.tick < limit {
        done = driver.step(&commands, &waiter, &mut fleet);
    }
    assert!(done, "the agent never said it reached its goal");
    // The launcher says the end on the clock; a driver leaves then, so it need not wait.
    let started = Instant::now();
    'end: while started.elapsed() < PATIENCE {
        while let Some(c) = clock.next_valid(&[1]) {
            if c.phase().is_some_and(RunPhase::is_end) {
                break 'end;
            }
        }
        let _ = waiter.wait(Duration::from_millis(100)).unwrap();
    }
    drop(waiter);
    drop((commands, clock, stranger_state, stranger_perception));
    drop((trajectories, events, stats, bad_commands, bad_clock));
    drop((driver, bus));
    let report = fleet.succeed(&dir);
    assert_eq!(report["agents"][0]["reached_goal"], true, "{report}");
    ipc_types::bus::remove_run_files(&run);
    assert_no_leftovers(&id);
}

/// Agent 1 plans to its goal; agent 2 tracks a route 20 m away. Nothing stands in between.
const TWO_CARS: &str = r#"name = "validators"
seed = 1
duration = 60.0
[world]
bounds = [-10.0, -10.0, 40.0, 30.0]
[[agent]]
id = 1
start = { x = 0.0, y = 0.0, theta = 0.0 }
goal = { x = 20.0, y = 0.0 }
[[agent]]
id = 2
start = { x = 0.0, y = 20.0, theta = 0.0 }
goal = { x = 20.0, y = 20.0 }
route = [[20.0, 20.0]]
"#;

/// Waits until the world has published the truth of a tick at least `tick`; the newest tick
/// published by then.
fn truth_at(tick: u64, truth: &Inbox<Truth>, waiter: &Waiter, fleet: &mut Launched) -> u64 {
    let (mut seen, started) = (None, Instant::now());
    loop {
        let queued = std::iter::from_fn(|| truth.next_valid(&[1, 2])).map(|t| t.header.tick);
        seen = queued.chain(seen).max();
        match seen {
            Some(newest) if newest >= tick => return newest,
            _ => assert!(started.elapsed() < PATIENCE, "stuck at tick {seen:?}"),
        }
        fleet.assert_running(&format!("at tick {seen:?}, before tick {tick}"));
        let _ = waiter.wait(Duration::from_millis(100)).unwrap();
    }
}

#[test]
fn bad_commands_events_truth_and_trajectories_are_logged_and_skipped_in_a_lockstep_run() {
    let test = "validators_lockstep";
    let (id, root) = (run_id(test), test_dir(test));
    let (scenario, dir) = (root.join("two_cars.toml"), root.join("run"));
    std::fs::write(&scenario, TWO_CARS).expect("writable");
    let run = RunId::new(&id).unwrap();
    // Joined before the launcher starts (every process opens the services with the same
    // limits), so the test sees the truth from tick 0 and its publishers are there from the
    // start: by the first truth every subscriber of the run exists (the world waits for them).
    let bus = Bus::open(&run, 2, "intruder").unwrap();
    let truth_in: Inbox<Truth> = bus.inbox(&run.world_truth(), 256).unwrap();
    let waiter = bus.waiter(&[&truth_in]).unwrap();
    let mut commands = Port::open(&bus, &run.robot_command(1), 1);
    let mut strange = Port::open(&bus, &run.robot_command(2), 99);
    let mut events = Port::open(&bus, &run.agent_event(1), 1);
    let mut truth_out = Port::open(&bus, &run.world_truth(), 0);
    let mut trajectories = Port::open(&bus, &run.agent_trajectory(2), 2);
    let mut fleet = Launched::start(scenario.to_str().expect("UTF-8"), &id, &dir, &[]);
    truth_at(0, &truth_in, &waiter, &mut fleet);
    let mut inject = Injector {
        known: vec![1, 2],
        expected: vec![],
    };
    let command = Command {
        robot: 1,
        ..Command::default()
    };
    let command_cases: [Case<Command>; 3] = [
        ("throttle", |c| c.throttle = f64::NAN),
        ("v_ref", |c| c.v_ref = f64::INFINITY),
        ("robot", |c| c.robot = 9),
    ];
    inject.send(&mut commands, &command, &command_cases, WORLD_MONITOR);
    let command = Command {
        robot: 2,
        ..command
    };
    inject.send(&mut strange, &command, &[stranger()], WORLD_MONITOR);
    // A goal reached that the world would act on if it took it.
    let event = AgentEvent {
        agent: 1,
        kind: EventKind::GoalReached as u32,
        ..AgentEvent::default()
    };
    let event_cases: [Case<AgentEvent>; 2] = [("kind", |e| e.kind = 0), ("x", |e| e.x = f64::NAN)];
    inject.send(&mut events, &event, &event_cases, WORLD_MONITOR);
    // Valid, but on agent 1's topic and about agent 2: taken, it parked car 2 where it stood
    // and put agent 2 in the report as at its goal.
    events.send(&AgentEvent { agent: 2, ..event });
    let line = format!(
        "invalid message on {}: AgentEvent: agent = 2 is not the topic's agent 1",
        events.out.service()
    );
    inject
        .expected
        .extend(WORLD_MONITOR.iter().map(|log| (*log, line.clone())));
    let mut truth = Truth {
        n_cars: 1,
        ..Truth::default()
    };
    truth.cars[0].id = 1;
    let truth_cases: [Case<Truth>; 5] = [
        ("n_cars", |t| t.n_cars = 70),
        ("n_obstacles", |t| t.n_obstacles = 300),
        ("cars.id", |t| t.cars[0].id = 9),
        ("cars.y", |t| t.cars[0].y = f64::NAN),
        ("obstacle_centers", |t| {
            t.n_obstacles = 1;
            t.obstacle_centers[0] = [0.0, f64::INFINITY];
        }),
    ];
    inject.send(&mut truth_out, &truth, &truth_cases, MONITOR);
    inject.send(
        &mut trajectories,
        &trajectory(2),
        &TRAJECTORIES,
        AGENT_MONITOR,
    );
    // Valid, but on agent 2's topic and in agent 1's name: the monitor would record it as
    // agent 1's.
    trajectories.send(&trajectory(1));
    let line = format!(
        "invalid message on {}: Trajectory: agent = 1 is not the topic's agent 2",
        trajectories.out.service()
    );
    inject
        .expected
        .extend(MONITOR.iter().map(|log| (*log, line.clone())));
    // Tick m + 1 came after the sends. Truth m + 3 proves the world took commands and events
    // after them (at ticks m + 1 and m + 2), agent 1 read its peers' trajectories after them
    // (answering the state of m + 2) and the monitor read the truth after them (acknowledging
    // m + 1); the monitor reads the agents' topics to the end, whatever it had read by then.
    let m = truth_at(0, &truth_in, &waiter, &mut fleet);
    truth_at(m + 3, &truth_in, &waiter, &mut fleet);
    // Gone before the run ends, so the launcher need not wait for the test's ports.
    drop(waiter);
    drop((truth_in, commands, strange, events, truth_out));
    drop((trajectories, bus));
    let report = fleet.succeed(&dir);
    assert_eq!(report["summary"]["collisions"], 0, "{report}");
    let two_cars = scenarios::load_str(TWO_CARS, "validators").expect("a valid scenario");
    for a in report["agents"].as_array().expect("agents") {
        let spec = two_cars
            .agent(a["id"].as_u64().unwrap() as u32)
            .expect("an agent");
        let distance = a["final_goal_distance"].as_f64().expect("a distance");
        assert!(
            a["reached_goal"] == true && distance <= spec.goal.radius,
            "{a}"
        );
    }
    assert_eq!(inject.missing(&dir), Vec::<String>::new(), "not logged");
    ipc_types::bus::remove_run_files(&run);
    assert_no_leftovers(&id);
}
