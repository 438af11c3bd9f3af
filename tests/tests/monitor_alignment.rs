//! The monitor reading the robots' state topics (`--source states`, what it does with real robots)
//! against the truth of the same run. A simulated world publishes every car's state each tick,
//! one car after another, as a driver of several robots does; an observer started before the run
//! reads those, the launcher's own monitor the world's truth. The lockstep world stamps every
//! state of a tick alike, so the observer's alignment error is zero: it must report the same
//! ticks, the same collision and the same figures, and record the truth's poses frame by frame.
//! Pairing each robot's newest state instead measured a car where it was a tick earlier whenever
//! the observer woke between two cars' states (up to 160 mm at 4 m/s).

use monitor::recording::Recording;
use serde_json::Value;
use std::io::BufReader;
use std::process::{Command, Stdio};
use tests::{assert_no_leftovers, finish_within_a_minute, fleet_exe, read_until, run_id, test_dir};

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
