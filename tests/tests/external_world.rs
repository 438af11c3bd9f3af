//! `fleet run --world external`: no simulated world; this test plays the robot's driver,
//! publishing the state and perception topics by the contract of docs/contract.md and applying the agent's
//! commands to its own model of the car, as a real robot's driver would.

use ipc_types::bus::{Bus, Waiter};
use ipc_types::names::RunId;
use ipc_types::{
    is_plan_tick, Command, Header, Inbox, Outbox, Perception, RobotState, StateFlags, WaitOutcome,
};
use monitor::recording::Recording;
use std::io::BufReader;
use std::process::{Command as Process, Stdio};
use std::time::Duration;
use tests::{assert_no_leftovers, finish_within_a_minute, fleet_exe, read_until, run_id, test_dir};
use vehicle::{Actuation, CarState, Plant};

/// The robot's side of the contract: its topics and its model of the car.
struct Driver {
    scenario: scenarios::Scenario,
    spec: scenarios::AgentSpec,
    state_out: Outbox<RobotState>,
    perception_out: Outbox<Perception>,
    car: Plant,
    tick: u64,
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
            state_out: bus.outbox(&run.robot_state(spec.id), 0).unwrap(),
            perception_out: bus.outbox(&run.robot_perception(spec.id), 0).unwrap(),
            car: Plant::new(spec.vehicle, start, scenario.timing.physics_dt),
            scenario,
            spec,
            tick: 0,
        }
    }

    /// Publishes the next tick's perception and state until the agent answers it (it may still
    /// be starting up), then applies the command; `true` once the agent says it is done.
    fn step(
        &mut self,
        commands: &Inbox<Command>,
        waiter: &Waiter<'_>,
        fleet: &mut std::process::Child,
    ) -> bool {
        let (scenario, id) = (&self.scenario, self.spec.id);
        let header = Header {
            sim_time: self.tick as f64 * scenario.control_period(),
            tick: self.tick,
            ..Header::default()
        };
        let s = self.car.state();
        let command = loop {
            if is_plan_tick(
                self.tick,
                scenario.timing.control_hz,
                scenario.timing.plan_hz,
            ) {
                self.perception_out
                    .send(&Perception {
                        header,
                        robot: id,
                        ..Perception::default()
                    })
                    .unwrap();
            }
            let state = RobotState {
                header,
                id,
                flags: StateFlags::ACTIVE,
                x: s.x,
                y: s.y,
                theta: s.theta,
                v: s.v,
                delta: s.delta,
            };
            self.state_out.send(&state).unwrap();
            let mut answer = None;
            for _ in 0..50 {
                if let Some(c) = commands
                    .receive(&[id])
                    .unwrap()
                    .filter(|c| c.header.tick == self.tick || c.flags & Command::DONE != 0)
                {
                    answer = Some(c);
                    break;
                }
                if waiter.wait(Duration::from_millis(100)).unwrap() == WaitOutcome::Terminate {
                    panic!("interrupted");
                }
            }
            if let Some(c) = answer {
                break c;
            }
            assert!(
                fleet.try_wait().unwrap().is_none(),
                "fleet ended before the car arrived"
            );
        };
        if command.flags & Command::DONE != 0 {
            return true;
        }
        for _ in 0..scenario.physics_steps_per_control() {
            self.car.step(Actuation {
                steer: command.steer,
                throttle: command.throttle,
            });
        }
        self.tick += 1;
        false
    }
}

/// `fleet run one_route --world external --progress PROGRESS` with `extra` flags, writing into
/// `dir`.
fn launch(id: &str, dir: &std::path::Path, progress: &str, extra: &[&str]) -> std::process::Child {
    Process::new(fleet_exe())
        .args([
            "run",
            "one_route",
            "--world",
            "external",
            "--progress",
            progress,
            "--run-id",
            id,
        ])
        .args(extra)
        .arg("--out")
        .arg(dir)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("fleet starts")
}

/// A test's run id, the driver's bus and ports on it, and the run directory.
fn driver_side(
    test: &str,
) -> (
    String,
    RunId,
    Bus,
    Driver,
    Inbox<Command>,
    std::path::PathBuf,
) {
    let id = run_id(test);
    let run = RunId::new(&id).unwrap();
    let bus = Bus::open(&run, 1, "robot-driver").unwrap();
    let driver = Driver::new(&bus, &run);
    let commands: Inbox<Command> = bus.inbox(&run.robot_command(driver.spec.id), 16).unwrap();
    let dir = test_dir(test).join("run");
    (id, run, bus, driver, commands, dir)
}

#[test]
fn a_robot_driver_in_the_worlds_place_drives_the_car_to_its_goal() {
    let (id, run, bus, mut driver, commands, dir) = driver_side("external_world");
    let waiter = bus.waiter(&[&commands]).unwrap();
    let mut fleet = launch(&id, &dir, "off", &[]);
    let limit = (driver.scenario.duration / driver.scenario.control_period()) as u64;
    let mut done = false;
    while !done && driver.tick < limit {
        done = driver.step(&commands, &waiter, &mut fleet);
    }
    assert!(done, "the agent never said it reached its goal");
    let (end, goal) = (driver.car.state(), driver.spec.goal);
    // The driver is done: it closes its ports, so the launcher need not wait for it to go
    // before it removes the run's files.
    drop(waiter);
    drop((driver, commands, bus));
    let status = fleet.wait().unwrap();
    assert_eq!(status.code(), Some(0));
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap()).unwrap();
    assert_eq!(report["world"], "external");
    assert_eq!(report["agents"][0]["reached_goal"], true);
    assert!((end.x - goal.x).hypot(end.y - goal.y) <= goal.radius);
    // The recording holds the driven motion, from the states (there is no truth): a frame per
    // tick, the last one where the driver left the car.
    let rec = Recording::read(&dir.join("recording.bin")).expect("recording");
    let ticks = report["ticks"].as_u64().expect("ticks");
    assert_eq!(
        rec.frames.len() as u64,
        ticks,
        "one frame per observed tick"
    );
    let last = rec.frames.last().expect("frames").cars[0].state;
    assert!(
        (last[0] - end.x).hypot(last[1] - end.y) < 1e-9,
        "{last:?} vs {end:?}"
    );
    ipc_types::bus::remove_run_files(&run);
    assert_no_leftovers(&id);
}

#[test]
fn a_robot_whose_driver_goes_quiet_is_declared_dead_and_the_run_ends() {
    let (id, run, bus, mut driver, commands, dir) = driver_side("external_quiet");
    let waiter = bus.waiter(&[&commands]).unwrap();
    // Plain progress: the launcher's lines (what it says of the robot) go to stderr.
    let mut fleet = launch(&id, &dir, "plain", &["--agent-timeout", "1"]);
    // A second of driving, then the driver stops publishing (it crashed, say).
    while driver.tick < 25 {
        assert!(
            !driver.step(&commands, &waiter, &mut fleet),
            "arrived in a second"
        );
    }
    // The driver is gone (crashed, say): its ports with it.
    drop(waiter);
    drop((driver, commands, bus));
    // Without the watchdog the run waited for ever: bound the wait (the timeout is 1 s).
    let pid = fleet.id() as i32;
    let mut pipe = fleet.stderr.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(fleet.wait());
    });
    let Ok(status) = rx.recv_timeout(Duration::from_secs(60)) else {
        // SAFETY: kills the launcher this test started.
        unsafe { libc::kill(pid, libc::SIGKILL) };
        panic!("the run did not end within 60 s of the robot going quiet");
    };
    let status = status.unwrap();
    let mut stderr = String::new();
    std::io::Read::read_to_string(&mut pipe, &mut stderr).unwrap();
    assert_eq!(status.code(), Some(4), "{stderr}");
    assert!(
        stderr.contains("robot 1 published no state for"),
        "{stderr}"
    );
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap()).unwrap();
    assert_eq!(report["dead_agents"], serde_json::json!([1]));
    assert_eq!(report["agents"][0]["reached_goal"], false);
    ipc_types::bus::remove_run_files(&run);
    assert_no_leftovers(&id);
}

/// `fleet monitor` attached to run `id`, reading the robots' state topics and writing into
/// `out`, its stdout and stderr piped.
fn states_observer(id: &str, out: &std::path::Path) -> std::process::Child {
    Process::new(fleet_exe())
        .args(["monitor", "--run-id", id, "--source", "states", "--out"])
        .arg(out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the observer starts")
}

#[test]
fn an_attached_monitor_ends_when_an_external_world_run_is_interrupted() {
    // No world publishes a last clock phase here, so nothing on the bus tells an observer the
    // run ended: it watches the launcher holding the run instead.
    let test = "external_attach";
    let (id, dir) = (run_id(test), test_dir(test));
    let mut fleet = launch(&id, &dir.join("run"), "plain", &[]);
    let mut err = BufReader::new(fleet.stderr.take().expect("piped"));
    read_until(&mut err, "waiting for the robots' state", "the launcher");
    let mut observer = states_observer(&id, &dir.join("observer"));
    let mut out = BufReader::new(observer.stdout.take().expect("piped"));
    read_until(&mut out, "\"ready\"", "the observer");
    // No robot ever publishes; the user stops the run.
    // SAFETY: signals the launcher this test started.
    unsafe { libc::kill(fleet.id() as i32, libc::SIGINT) };
    fleet.wait().expect("the launcher ends");
    // The observer must notice that the launcher is gone, not wait for ever.
    let (status, rest) = finish_within_a_minute(&mut observer, &mut out);
    assert!(status.success(), "{status:?}: {rest}");
    let lines: Vec<serde_json::Value> = rest
        .lines()
        .filter_map(|l| serde_json::from_str(l).ok())
        .collect();
    assert!(
        lines
            .iter()
            .any(|l| l["type"] == "ended" && l["reason"] == "launcher_gone"),
        "{rest}"
    );
    assert!(
        lines
            .iter()
            .any(|l| l["type"] == "finished" && l["complete"] == false),
        "{rest}"
    );
    let mut observer_err = String::new();
    std::io::Read::read_to_string(
        &mut observer.stderr.take().expect("piped"),
        &mut observer_err,
    )
    .expect("readable");
    // Closing ports whose files the launcher had removed made iceoryx2 warn of a corrupted
    // system, once per service.
    assert!(!observer_err.contains("corrupted"), "{observer_err}");
    assert!(dir.join("observer/report.json").exists());
    assert_no_leftovers(&id);
}

#[test]
fn a_monitor_attached_to_a_run_whose_launcher_was_killed_ends_at_once() {
    // What `kill -9` of a launcher leaves: its registration, naming a process that is gone.
    let test = "external_ghost";
    let (id, dir) = (run_id(test), test_dir(test));
    let run = RunId::new(&id).expect("valid id");
    let registered = ipc_types::names::registered_scenario(&run);
    let registration = ipc_types::names::registration_dir(&run);
    std::fs::create_dir_all(&registration).expect("registration dir");
    let scenario = scenarios::load_named("one_route").expect("built-in");
    std::fs::write(&registered, &scenario.text).expect("scenario");
    let mut gone = Process::new("true").spawn().expect("true runs");
    let dead = gone.id();
    gone.wait().expect("true exits");
    std::fs::write(
        ipc_types::names::registered_launcher(&run),
        dead.to_string(),
    )
    .expect("pid");
    let mut observer = states_observer(&id, &dir.join("observer"));
    // It must see that the registered launcher is dead, not wait for ever.
    let mut stdout = observer.stdout.take().expect("piped");
    let (status, out) = finish_within_a_minute(&mut observer, &mut stdout);
    assert!(status.success(), "{status:?}: {out}");
    assert!(
        out.contains(&format!("\"launcher_pid\":{dead}")) && out.contains("launcher_gone"),
        "{out}"
    );
    let _ = std::fs::remove_dir_all(&registration);
    ipc_types::bus::remove_run_files(&run);
    assert_no_leftovers(&id);
}
