//! The monitor reading the robots' state topics (`--source states`, what it does with real robots)
//! against the truth of the same run. A simulated world publishes every car's state each tick,
//! one car after another, as a driver of several robots does; an observer started before the run
//! reads those, the launcher's own monitor the world's truth. The lockstep world stamps every
//! state of a tick alike, so the observer's alignment error is zero: it must report the same
//! ticks, the same collision and the same figures, and record the truth's poses frame by frame.
//! Pairing each robot's newest state instead measured a car where it was a tick earlier whenever
//! the observer woke between two cars' states (up to 160 mm at 4 m/s).
//!
//! A real robots' driver also stamps each robot on its own phase: here the test is that driver,
//! publishing two cars' states 13 ms apart in stamp, in either order, to a monitor process, and
//! computes the truth's figures itself from the cars' true motion.

use ipc_types::bus::Bus;
use ipc_types::names::RunId;
use ipc_types::{ClockTick, Header, RobotState, RunPhase, StateFlags, Trajectory, TrajectoryPoint};
use monitor::check::CarPose;
use monitor::recording::Recording;
use monitor::report::Recorder;
use serde_json::Value;
use std::io::BufReader;
use std::process::{Command, Stdio};
use std::time::Duration;
use tests::{
    assert_no_leftovers, finish_within_a_minute, fleet_exe, read_until, run_id, test_dir, Watchdog,
};

/// Within this (m) a figure from the states is the truth's: float noise, no alignment error.
const SAME: f64 = 1e-6;

/// What one lockstep run of `scenario` gave: the launcher's exit code, its report (from the
/// truth), the observer's (from the states), and both recordings.
struct Observed {
    code: Option<i32>,
    truth: Value,
    states: Value,
    truth_recording: Recording,
    states_recording: Recording,
}

fn observe(test: &str, scenario: &str) -> Observed {
    let (id, dir) = (run_id(test), test_dir(test));
    let log = std::fs::File::create(dir.join("observer.log")).expect("log file");
    // Before the run, so it sees every tick from the first: the scenario and clock are given,
    // since nothing is registered yet.
    let mut observer = Command::new(fleet_exe())
        .args(["monitor", "--run-id", &id, "--scenario", scenario])
        .args(["--clock", "lockstep", "--source", "states"])
        .args(["--progress-every", "0", "--out"])
        .arg(dir.join("observer"))
        .stdout(Stdio::piped())
        .stderr(log)
        .spawn()
        .expect("the observer starts");
    let mut out = BufReader::new(observer.stdout.take().expect("piped"));
    // Its subscriptions exist once it says it is ready: no state of the run can pass it by.
    read_until(&mut out, "\"ready\"", "the observer");
    let run = Command::new(fleet_exe())
        .args(["run", scenario, "--out"])
        .arg(dir.join("run"))
        .args(["--run-id", &id, "--progress", "off"])
        .output()
        .expect("fleet starts");
    let (status, rest) = finish_within_a_minute(&mut observer, &mut out);
    let observer_log = std::fs::read_to_string(dir.join("observer.log")).unwrap_or_default();
    assert!(status.success(), "{status:?}: {rest}\n{observer_log}");
    assert!(
        rest.contains("\"complete\":true"),
        "the observer saw the run end: {rest}\n{observer_log}"
    );
    let report = |d: &str| -> Value {
        let path = dir.join(d).join("report.json");
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap_or_else(|e| {
            panic!(
                "{}: {e}\n{}",
                path.display(),
                String::from_utf8_lossy(&run.stderr)
            )
        }))
        .expect("JSON")
    };
    let recording = |d: &str| Recording::read(&dir.join(d).join("recording.bin")).expect("read");
    let observed = Observed {
        code: run.status.code(),
        truth: report("run"),
        states: report("observer"),
        truth_recording: recording("run"),
        states_recording: recording("observer"),
    };
    assert_no_leftovers(&id);
    observed
}

fn close(a: &Value, b: &Value, what: &str) {
    let (x, y) = (a.as_f64(), b.as_f64());
    assert!(
        matches!((x, y), (Some(x), Some(y)) if (x - y).abs() <= SAME),
        "{what}: {a} from the states, {b} from the truth"
    );
}

/// The observer's figures are the truth's, and so is every pose it recorded.
fn assert_states_agree_with_the_truth(o: &Observed) {
    let (s, t) = (&o.states, &o.truth);
    // Every tick, each once.
    assert_eq!(s["first_tick"], 0, "{s}");
    assert_eq!(s["ticks"], t["ticks"]);
    assert_eq!(s["sim_time"], t["sim_time"]);
    // The same collisions, at the same first tick and place.
    let collisions = |r: &Value| r["collisions"].as_array().expect("a list").clone();
    let (sc, tc) = (collisions(s), collisions(t));
    assert_eq!(sc.len(), tc.len(), "{sc:?} vs {tc:?}");
    for (a, b) in sc.iter().zip(&tc) {
        for key in ["tick", "agent", "other"] {
            assert_eq!(a[key], b[key], "{sc:?} vs {tc:?}");
        }
        close(&a["x"], &b["x"], "collision x");
        close(&a["y"], &b["y"], "collision y");
    }
    for figure in ["min_separation", "min_obstacle_clearance"] {
        let (a, b) = (&s[figure], &t[figure]);
        assert_eq!(a.is_null(), b.is_null(), "{figure}: {a} vs {b}");
        if !a.is_null() {
            close(&a["distance"], &b["distance"], figure);
            assert_eq!(
                (&a["agent"], &a["other"]),
                (&b["agent"], &b["other"]),
                "{figure}"
            );
        }
    }
    close(
        &s["max_tracking_error"]["distance"],
        &t["max_tracking_error"]["distance"],
        "max_tracking_error",
    );
    let agents = |r: &Value| r["agents"].as_array().expect("agents").clone();
    for (a, b) in agents(s).iter().zip(&agents(t)) {
        close(
            &a["max_tracking_error"],
            &b["max_tracking_error"],
            &format!("agent {}'s tracking error", a["id"]),
        );
        for key in ["reached_goal", "time_to_goal"] {
            assert_eq!(a[key], b[key], "agent {}: {key}", a["id"]);
        }
        close(&a["path_length"], &b["path_length"], "path_length");
    }
    // Frame by frame, every car where the truth has it at that tick.
    let (sf, tf) = (&o.states_recording.frames, &o.truth_recording.frames);
    assert_eq!(sf.len(), tf.len());
    for (a, b) in sf.iter().zip(tf) {
        assert_eq!((a.tick, a.time), (b.tick, b.time));
        assert_eq!(a.cars.len(), b.cars.len(), "tick {}", a.tick);
        for (ca, cb) in a.cars.iter().zip(&b.cars) {
            assert_eq!((ca.id, ca.flags), (cb.id, cb.flags), "tick {}", a.tick);
            let off = (ca.state[0] - cb.state[0]).hypot(ca.state[1] - cb.state[1]);
            assert!(
                off <= SAME,
                "tick {}: car {} {off} m from the truth",
                a.tick,
                ca.id
            );
        }
    }
}

#[test]
fn a_monitor_on_the_state_topics_reports_the_truths_collision_and_figures() {
    // Two scripted cars meet at a crossing: a collision, and 4 m/s at the first contact.
    let o = observe("align_crossing", "crossing");
    assert_eq!(o.code, Some(3), "the crossing collides");
    assert_eq!(o.truth["collisions"].as_array().map(Vec::len), Some(1));
    assert_states_agree_with_the_truth(&o);
}

#[test]
fn a_monitor_on_the_state_topics_reports_the_truths_separation_of_four_cars() {
    // Four scripted cars, no contact: the smallest separation is a distance to get right.
    let o = observe("align_four_routes", "four_routes");
    assert_eq!(o.code, Some(0));
    let separation = o.truth["min_separation"]["distance"].as_f64();
    assert!(separation.is_some_and(|d| d > 0.0), "{}", o.truth);
    assert_states_agree_with_the_truth(&o);
}

/// The cars' true motion on `crossing`'s roads, at 4 m/s: car 1 east from (0, 0), weaving 3 cm off
/// the line it publishes; car 2 north from (20, -20), weaving 2 cm. They meet at the crossing.
/// `[x, y, theta]`.
fn true_pose(id: u32, t: f64) -> [f64; 3] {
    if id == 1 {
        let y = 0.03 * (2.0 * t).sin();
        [4.0 * t, y, (0.06 * (2.0 * t).cos()).atan2(4.0)]
    } else {
        let x = 20.0 + 0.02 * (3.0 * t).sin();
        [x, -20.0 + 4.0 * t, 4.0f64.atan2(0.06 * (3.0 * t).cos())]
    }
}

const DT: f64 = 0.04;
const TICKS: u64 = 200;

/// Car 2's driver ticks 13 ms after car 1's.
fn stamp(id: u32, k: u64) -> f64 {
    k as f64 * DT + if id == 2 { 0.013 } else { 0.0 }
}

/// What each car publishes as its trajectory (once, for the whole run): its road, at its stamps.
fn road(id: u32) -> Vec<TrajectoryPoint> {
    (0..=TICKS + 1)
        .map(|k| {
            let t = stamp(id, k);
            let [x, y, _] = true_pose(id, t);
            let (x, y, theta) = if id == 1 {
                (x, 0.0, 0.0)
            } else {
                (20.0, y, std::f64::consts::FRAC_PI_2)
            };
            TrajectoryPoint {
                t,
                x,
                y,
                theta,
                v: 4.0,
            }
        })
        .collect()
}

/// The truth's report: the cars' true poses at every tick, measured as the monitor measures.
fn true_report(scenario: &scenarios::Scenario) -> Value {
    let mut r = Recorder::new(scenario);
    for id in [1, 2] {
        r.on_trajectory(id, 0, &road(id));
    }
    for k in 0..=TICKS {
        let t = k as f64 * DT;
        let cars: Vec<CarPose> = [1, 2]
            .map(|id| {
                let [x, y, theta] = true_pose(id, t);
                CarPose {
                    id,
                    x,
                    y,
                    theta,
                    v: 4.0,
                    active: true,
                }
            })
            .to_vec();
        r.on_tick(k, t, &cars, &[]);
    }
    serde_json::to_value(r.finish("realtime", "external", true, 0.0)).expect("JSON")
}

/// A monitor process on the state topics of run `test`, fed by this test as the two robots'
/// driver, car `first` publishing before the other at every tick; its report.
fn drive(test: &str, first: u32) -> Value {
    let (id, dir) = (run_id(test), test_dir(test));
    let run = RunId::new(&id).expect("valid id");
    let mut monitor = Command::new(fleet_exe())
        .args(["monitor", "--run-id", &id, "--scenario", "crossing"])
        .args([
            "--clock",
            "realtime",
            "--source",
            "states",
            "--robot-timeout",
            "60",
        ])
        .args(["--progress-every", "1", "--out"])
        .arg(dir.join("monitor"))
        .stdout(Stdio::piped())
        .stderr(std::fs::File::create(dir.join("monitor.log")).expect("log"))
        .spawn()
        .expect("the monitor starts");
    // The whole drive takes a second or two; a monitor that stopped checking would otherwise
    // leave the test waiting for its progress for ever.
    let watchdog = Watchdog::new(&monitor, Duration::from_secs(180));
    let mut out = BufReader::new(monitor.stdout.take().expect("piped"));
    read_until(&mut out, "\"ready\"", "the monitor");
    let bus = Bus::open(&run, 2, "robot-driver").expect("bus");
    let mut states = [1, 2].map(|i| bus.outbox(&run.robot_state(i), i).expect("state"));
    // Each port stays open until the monitor has ended: a sample whose publisher is gone may
    // never be delivered.
    let trajectories = [1, 2].map(|i| {
        let mut t = Trajectory {
            agent: i,
            ..Trajectory::default()
        };
        t.set_points(&road(i));
        let mut out = bus.outbox(&run.agent_trajectory(i), i).expect("trajectory");
        out.send(&t).expect("sent");
        out
    });
    let mut clock = bus.outbox(&run.clock(), 0).expect("clock");
    let order = if first == 1 { [1u32, 2] } else { [2, 1] };
    for k in 0..=TICKS {
        for i in order {
            let t = stamp(i, k);
            let [x, y, theta] = true_pose(i, t);
            states[i as usize - 1]
                .send(&RobotState {
                    header: Header {
                        sim_time: t,
                        tick: k,
                        ..Header::default()
                    },
                    id: i,
                    flags: StateFlags::ACTIVE,
                    x,
                    y,
                    theta,
                    v: 4.0,
                    delta: 0.0,
                })
                .expect("sent");
        }
        // A second of states at a time, once the monitor has checked the one before: it never
        // has more queued than its buffer holds, however slowly it is scheduled.
        if k % 25 == 24 && k < TICKS {
            let s = k / 25;
            let progress = format!("\"tick\":{},\"time\":{s}.0,\"type\":\"progress\"", s * 25);
            read_until(&mut out, &progress, "the monitor's progress");
        }
    }
    // The run's end, as the launcher announces it with an external world.
    clock
        .send(&ClockTick {
            header: Header {
                tick: TICKS,
                sim_time: TICKS as f64 * DT,
                ..Header::default()
            },
            phase: RunPhase::Finished as u32,
            live_agents: 0,
            control_dt: DT,
        })
        .expect("sent");
    let (status, rest) = finish_within_a_minute(&mut monitor, &mut out);
    assert!(!watchdog.fired(), "the monitor hung");
    let log = std::fs::read_to_string(dir.join("monitor.log")).unwrap_or_default();
    assert!(
        status.success() && rest.contains("\"complete\":true"),
        "{rest}\n{log}"
    );
    drop((states, trajectories, clock, bus));
    ipc_types::bus::remove_run_files(&run);
    assert_no_leftovers(&id);
    let text = std::fs::read_to_string(dir.join("monitor/report.json")).expect("report");
    serde_json::from_str(&text).expect("JSON")
}

#[test]
fn robots_published_in_either_order_on_their_own_phases_give_the_truths_figures() {
    let scenario = scenarios::load_named("crossing").expect("built-in");
    let truth = true_report(&scenario);
    assert_eq!(truth["collisions"].as_array().map(Vec::len), Some(1));
    let reports = [drive("align_phase_12", 1), drive("align_phase_21", 2)];
    // Within the interpolation error (chords of a 3 cm weave): under a millimetre.
    let near = |a: &Value, b: &Value, what: &str| {
        let (x, y) = (a.as_f64().expect(what), b.as_f64().expect(what));
        assert!(
            (x - y).abs() < 1e-3,
            "{what}: {x} from the states, {y} true"
        );
    };
    for r in &reports {
        assert_eq!(
            (r["first_tick"].as_u64(), r["ticks"].as_u64()),
            (Some(0), Some(TICKS + 1))
        );
        let (c, tc) = (&r["collisions"][0], &truth["collisions"][0]);
        assert_eq!(r["collisions"].as_array().map(Vec::len), Some(1), "{r}");
        assert_eq!(
            (&c["tick"], &c["agent"], &c["other"]),
            (&tc["tick"], &tc["agent"], &tc["other"])
        );
        near(&c["x"], &tc["x"], "collision x");
        near(&c["y"], &tc["y"], "collision y");
        for (a, b) in r["agents"]
            .as_array()
            .unwrap()
            .iter()
            .zip(truth["agents"].as_array().unwrap())
        {
            near(
                &a["max_tracking_error"],
                &b["max_tracking_error"],
                "tracking error",
            );
        }
        near(
            &r["max_tracking_error"]["distance"],
            &truth["max_tracking_error"]["distance"],
            "max tracking error",
        );
    }
    // And the two orders the same figures to the bit.
    let figures = |r: &Value| {
        let tracking: Vec<Value> = r["agents"]
            .as_array()
            .unwrap()
            .iter()
            .map(|a| a["max_tracking_error"].clone())
            .collect();
        (
            r["collisions"].clone(),
            r["min_separation"].clone(),
            tracking,
        )
    };
    assert_eq!(figures(&reports[0]), figures(&reports[1]));
}
