//! How a robot's driver learns that an external world's run is over: the launcher publishes the
//! clock's final phase, then waits for the driver's ports to close before it removes the run's
//! files (docs/contract.md, "The end of a run").

use ipc_types::bus::{Bus, Waiter};
use ipc_types::names::RunId;
use ipc_types::{
    is_plan_tick, ClockTick, Header, Inbox, Outbox, Perception, RobotState, RunPhase, StateFlags,
    WaitOutcome,
};
use std::io::Read;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// One car on a route, cut off after `duration` seconds of the robots' time.
fn scenario(duration: f64) -> String {
    format!(
        r#"
name = "run-end"
seed = 1
duration = {duration}
[world]
bounds = [-10.0, -10.0, 40.0, 35.0]
[[agent]]
id = 1
start = {{ x = 0.0, y = 0.0, theta = 0.0 }}
goal = {{ x = 25.0, y = 22.0, radius = 1.5 }}
route = [[15.0, 0.0], [25.0, 10.0], [25.0, 22.0]]
"#
    )
}

/// A test's run id and a fresh directory for it.
fn setup(test: &str) -> (RunId, std::path::PathBuf) {
    let id = format!("{test}-{}", std::process::id());
    let dir = std::env::temp_dir().join(format!("fleet-test-{id}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("test dir");
    (RunId::new(&id).expect("valid id"), dir)
}

/// `fleet run SCENARIO --world external` on `run`, its stderr piped.
fn launch(run: &RunId, dir: &std::path::Path, scenario: &str) -> Child {
    let path = dir.join("scenario.toml");
    std::fs::write(&path, scenario).expect("scenario written");
    Command::new(env!("CARGO_BIN_EXE_fleet"))
        .arg("run")
        .arg(&path)
        .args(["--world", "external", "--progress", "plain", "--run-id"])
        .arg(run.as_str())
        .arg("--out")
        .arg(dir.join("run"))
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("fleet starts")
}

/// How many of the run's iceoryx2 files are in /dev/shm.
fn run_files(run: &RunId) -> usize {
    std::fs::read_dir("/dev/shm")
        .map(|d| {
            d.flatten()
                .filter(|e| {
                    e.file_name()
                        .to_string_lossy()
                        .starts_with(&run.file_prefix())
                })
                .count()
        })
        .unwrap_or(0)
}

/// The first end phase on `clock`, waiting on `waiter` at most `timeout`; between waits
/// `between` runs (the driver's tick).
fn await_end(
    clock: &Inbox<ClockTick>,
    waiter: &Waiter<'_>,
    timeout: Duration,
    mut between: impl FnMut(),
) -> Option<ClockTick> {
    let deadline = Instant::now() + timeout;
    while Instant::now() < deadline {
        while let Some(c) = clock.next_valid(&[1]) {
            if c.phase().is_some_and(RunPhase::is_end) {
                return Some(c);
            }
        }
        between();
        // A control period: the driver's pace, and a bound on how late the end is seen.
        if waiter.wait(Duration::from_millis(40)).expect("wait") == WaitOutcome::Terminate {
            panic!("interrupted");
        }
    }
    None
}

/// Waits at most a minute for `child` to exit (then kills it and fails); its status.
fn exit_of(child: Child) -> std::process::ExitStatus {
    let pid = child.id() as i32;
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let mut child = child;
        let _ = tx.send(child.wait());
    });
    match rx.recv_timeout(Duration::from_secs(60)) {
        Ok(status) => status.expect("the launcher's status"),
        Err(_) => {
            // SAFETY: kills the launcher this test started.
            unsafe { libc::kill(pid, libc::SIGKILL) };
            panic!("the launcher did not exit within a minute");
        }
    }
}

/// Reads what is left of `err` once the process writing it has ended.
fn rest_of(mut err: impl Read) -> String {
    let mut text = String::new();
    err.read_to_string(&mut text).expect("readable");
    text
}

#[test]
fn a_driver_hears_the_runs_end_on_the_clock_and_the_files_go_after_it_left() {
    let (run, dir) = setup("run-end");
    let bus = Bus::open(&run, 1, "robot-driver").expect("bus");
    let clock: Inbox<ClockTick> = bus.inbox(&run.clock(), 16).expect("clock");
    let mut state: Outbox<RobotState> = bus.outbox(&run.robot_state(1), 0).expect("state");
    let mut perception: Outbox<Perception> =
        bus.outbox(&run.robot_perception(1), 0).expect("perception");
    let mut fleet = launch(&run, &dir, &scenario(1.0));
    let waiter = bus.waiter(&[&clock]).expect("waiter");
    // The car stands at its start; the run ends when the robots' time reaches its duration.
    let mut tick = 0u64;
    let end = await_end(&clock, &waiter, Duration::from_secs(60), || {
        let header = Header {
            sim_time: tick as f64 * 0.04,
            tick,
            ..Header::default()
        };
        if is_plan_tick(tick, 25.0, 10.0) {
            perception
                .send(&Perception {
                    header,
                    robot: 1,
                    ..Perception::default()
                })
                .expect("perception sent");
        }
        state
            .send(&RobotState {
                header,
                id: 1,
                flags: StateFlags::ACTIVE,
                ..RobotState::default()
            })
            .expect("state sent");
        tick += 1;
    });
    let Some(end) = end else {
        let _ = fleet.kill();
        panic!("no final clock phase within a minute (tick {tick})");
    };
    // Heard while the run's files are still there: the launcher waits for this node.
    let files = run_files(&run);
    let running = fleet.try_wait().expect("try_wait").is_none();
    assert_eq!(end.phase(), Some(RunPhase::Finished), "{end:?}");
    assert_eq!(end.header.sender, 0);
    assert_eq!(end.live_agents, 0);
    // The duration was reached at tick 25 (1.0 s at 25 Hz).
    assert_eq!(end.header.tick, 25, "{end:?}");
    assert!((end.header.sim_time - 1.0).abs() < 1e-9, "{end:?}");
    assert!(running, "the launcher ended before the driver left");
    assert!(files > 0, "the run's files went before the driver left");
    drop(waiter);
    drop((clock, state, perception, bus));
    let err = fleet.stderr.take().expect("piped");
    let status = exit_of(fleet);
    let err = rest_of(err);
    // The car never reached its goal.
    assert_eq!(status.code(), Some(4), "{err}");
    assert!(!err.contains("still holds ports"), "{err}");
    assert_eq!(run_files(&run), 0, "files left behind");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_interrupted_runs_driver_hears_it_and_one_that_stays_is_waited_for_a_bounded_time() {
    let (run, dir) = setup("run-end-int");
    let bus = Bus::open(&run, 1, "robot-driver").expect("bus");
    let clock: Inbox<ClockTick> = bus.inbox(&run.clock(), 16).expect("clock");
    let mut fleet = launch(&run, &dir, &scenario(60.0));
    let mut err = std::io::BufReader::new(fleet.stderr.take().expect("piped"));
    let mut seen = String::new();
    while !seen.contains("waiting for the robots") {
        let mut line = String::new();
        let n = std::io::BufRead::read_line(&mut err, &mut line).expect("readable");
        assert!(
            n > 0,
            "the launcher ended before the agents started: {seen}"
        );
        seen.push_str(&line);
    }
    // The user stops the run before any robot published.
    // SAFETY: signals the launcher this test started.
    unsafe { libc::kill(fleet.id() as i32, libc::SIGINT) };
    let waiter = bus.waiter(&[&clock]).expect("waiter");
    let end = await_end(&clock, &waiter, Duration::from_secs(60), || {});
    let Some(end) = end else {
        let _ = fleet.kill();
        panic!("no final clock phase within a minute of SIGINT");
    };
    assert_eq!(end.phase(), Some(RunPhase::Interrupted), "{end:?}");
    // This driver stays: the launcher waits for it, then removes the files all the same.
    let stayed = Instant::now();
    let status = exit_of(fleet);
    let waited = stayed.elapsed();
    let rest = rest_of(err);
    assert_eq!(status.code(), Some(130), "{rest}");
    assert!(
        rest.contains("robot-driver still holds ports of run"),
        "{rest}"
    );
    assert!(
        waited >= fleet::launcher::PORT_HOLDERS_GRACE - Duration::from_millis(500),
        "{waited:?}"
    );
    assert_eq!(run_files(&run), 0, "files left behind");
    // The files are gone: closing the ports would warn of a corrupted system for each.
    std::mem::forget(waiter);
    std::mem::forget((clock, bus));
    ipc_types::bus::remove_run_files(&run);
    let _ = std::fs::remove_dir_all(&dir);
}
