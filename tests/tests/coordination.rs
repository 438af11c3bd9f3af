//! Many agents end to end (SPEC 6): the built-in multi-agent scenarios and generated ones through
//! the real processes in lockstep, each agent planning in its own process around the others'
//! published trajectories; the monitor must report no collision and every agent must arrive.
//! An agent killed with SIGKILL mid-run must be braked by the world, avoided by the others and
//! named in the report.
//!
//! Twenty seeds of everything would take close to an hour of a 2-core machine, far past the CI
//! budget of 20 minutes, so the suite runs seed 1 of the four-car scenarios (the corridor
//! twice, for reproducibility), one chosen seed of `intersection` (a dead-end brake) and seed 1
//! of the generated eight-car ones; `FLEET_E2E_SEEDS=20 cargo test -p tests --test lockstep
//! coordination::` runs 20 of each, and `fleet sweep SCENARIO --seeds 20` (or `fleet sweep
//! --agents 8 --seeds 20`) the same runs with a table.

use monitor::recording::Recording;
use std::io::BufReader;
use std::process::{Command, Stdio};
use tests::{
    assert_no_leftovers, fleet_exe, kill_agent_and_finish, read_until, run_id, seed_list, seeds,
    test_dir, test_path, without_wall_clock, KilledRun,
};

/// Seeds in `cargo test --workspace` of the scenarios with four cars or fewer.
const SEEDS: u64 = 1;

/// Seeds in `cargo test --workspace` of the generated eight-car scenarios.
const SEEDS_EIGHT: u64 = 1;

/// The `intersection` seed of `cargo test --workspace`: a car in it brakes for want of anything
/// but dead ends to stop in, and still gets home (the test asserts the brake, so that it says
/// when planner changes move it: then pick another seed from `fleet sweep intersection`).
const INTERSECTION_SEED: u64 = 2;

/// Runs `scenario` (a name or file) with seeds 1..=`seeds`, one after another, asserting exit 0,
/// no collision and every agent at its goal; returns the reports.
fn run_seeds(label: &str, scenario: &str, seeds: u64) -> Vec<serde_json::Value> {
    run_these_seeds(label, scenario, 1..=seeds)
}

/// [`run_seeds`] with the given seeds.
fn run_these_seeds(
    label: &str,
    scenario: &str,
    seeds: impl IntoIterator<Item = u64>,
) -> Vec<serde_json::Value> {
    seeds
        .into_iter()
        .map(|seed| {
            let test = format!("{label}-{seed}");
            let dir = test_dir(&test).join("run");
            let id = run_id(&test);
            let output = Command::new(fleet_exe())
                .args(["run", scenario, "--seed", &seed.to_string()])
                .args(["--progress", "off", "--run-id", &id, "--out"])
                .arg(&dir)
                .output()
                .expect("fleet runs");
            let report: serde_json::Value = std::fs::read_to_string(dir.join("report.json"))
                .ok()
                .and_then(|t| serde_json::from_str(&t).ok())
                .unwrap_or_else(|| {
                    panic!(
                        "{label} seed {seed}: no report: {}",
                        String::from_utf8_lossy(&output.stderr)
                    )
                });
            let stdout = String::from_utf8_lossy(&output.stdout);
            assert_eq!(
                report["summary"]["collisions"], 0,
                "{label} seed {seed}: collisions {:?}\n{stdout}",
                report["collisions"]
            );
            assert_eq!(
                output.status.code(),
                Some(0),
                "{label} seed {seed}: {stdout}\n{}",
                String::from_utf8_lossy(&output.stderr)
            );
            assert_eq!(report["summary"]["success"], true);
            // The Tables 5 and 6 figures are in the summary.
            for figure in [
                "makespan",
                "sum of travel times",
                "emergency stops",
                "warnings",
            ] {
                assert!(stdout.contains(figure), "{figure} missing from: {stdout}");
            }
            assert!(stdout.contains("minimum separation:"), "{stdout}");
            // The agents' model is the world's here (the default prediction step): every car
            // drives exactly the trajectory it published, emergency stops included.
            assert_eq!(
                report["max_tracking_error"]["distance"], 0.0,
                "{label} seed {seed}: {}",
                report["max_tracking_error"]
            );
            assert!(stdout.contains("largest tracking error: 0 mm"), "{stdout}");
            assert_no_leftovers(&id);
            report
        })
        .collect()
}

/// The recording of `label`'s run of `seed` by [`run_these_seeds`], without its run id.
fn recording_of(label: &str, seed: u64) -> Recording {
    let dir = test_path(&format!("{label}-{seed}")).join("run");
    let mut r = Recording::read(&dir.join("recording.bin")).expect("a recording");
    r.run_id.clear();
    r
}

/// Every agent planned and heard the others (it published trajectories each cycle).
fn assert_coordinated(reports: &[serde_json::Value]) {
    for r in reports {
        let agents = r["agents"].as_array().expect("agents");
        assert!(agents.len() >= 2);
        for a in agents {
            assert_eq!(a["mode"], "planner", "{a}");
            assert_eq!(a["reached_goal"], true, "{a}");
            assert!(a["trajectories"].as_u64().unwrap_or(0) > 10, "{a}");
            assert!(a["path_length"].as_f64().unwrap_or(0.0) > 10.0, "{a}");
        }
        // Cars never came within contact (the monitor's own footprint check).
        let sep = r["min_separation"]["distance"]
            .as_f64()
            .expect("a separation");
        assert!(sep > 0.0, "min separation {sep}");
    }
}

#[test]
fn four_agents_from_a_dense_start_cross_without_collision() {
    assert_coordinated(&run_seeds("four_agents", "four_agents", seeds(SEEDS)));
}

#[test]
fn four_agents_trade_places_without_collision() {
    assert_coordinated(&run_seeds(
        "four_agents_swap",
        "four_agents_swap",
        seeds(SEEDS),
    ));
}

/// In `cargo test --workspace`, [`INTERSECTION_SEED`] only: there a car finds only dead ends to
/// stop in and brakes instead of driving into one, and it must still get home. Without that
/// rule such a car can drive into a pocket it cannot leave (no reverse gear) and stand nose to
/// a building for the rest of the run. Which seed shows the brake moves with any change to the
/// motion; the assertion below says when to pick another.
#[test]
fn eight_cars_cross_the_intersection_without_collision() {
    let reports = run_these_seeds(
        "intersection",
        "intersection",
        seed_list(&[INTERSECTION_SEED]),
    );
    assert_coordinated(&reports);
    let seed = reports
        .iter()
        .find(|r| r["seed"] == INTERSECTION_SEED)
        .expect("the CI seed ran");
    let events = seed["events"].as_array().expect("events");
    assert!(
        events.iter().any(|e| e["kind"] == "emergency_stop"
            && e["reason"] == "no_safe_plan"
            && e["text"] == "no safe continuation but into a dead end"),
        "intersection seed {INTERSECTION_SEED} no longer brakes at a dead end, so this test no \
         longer exercises that rule: pick a seed that does (`fleet sweep intersection`): {events:?}"
    );
}

/// In the corridor the lower-priority car gives way: a yield or an emergency stop for car 1
/// appears in its events, with the fields filled in.
#[test]
fn in_the_corridor_the_lower_priority_car_gives_way() {
    let reports = run_seeds("corridor", "corridor", seeds(SEEDS));
    assert_coordinated(&reports);
    // Lockstep runs of planning agents that hear each other repeat: the same seed again gives
    // the same report, the planners' counters (cycles, extensions, steps, tree sizes) included,
    // wall-clock figures aside, and the same recording (every frame, trajectory, command and
    // event). Every agent subscribes before the world's first tick; the world waits for a
    // finishing agent's last command, not its goal event, so its last messages reach the
    // monitor; no agent answers the world's last tick, which the monitor does not wait for.
    let again = run_seeds("corridor-again", "corridor", 1);
    assert_eq!(
        without_wall_clock(&again[0]),
        without_wall_clock(&reports[0]),
        "corridor seed 1 run twice differs"
    );
    assert!(
        recording_of("corridor-again", 1) == recording_of("corridor", 1),
        "corridor seed 1 run twice: the recordings differ"
    );

    for r in &reports {
        let events = r["events"].as_array().expect("events");
        let gave_way: Vec<&serde_json::Value> = events
            .iter()
            .filter(|e| {
                e["agent"] == 2
                    && e["other"] == 1
                    && (e["kind"] == "yield" || e["kind"] == "emergency_stop")
            })
            .collect();
        assert!(
            !gave_way.is_empty(),
            "seed {}: car 2 never gave way to car 1: {events:?}",
            r["seed"]
        );
        for e in gave_way {
            assert!(e["time"].as_f64().is_some_and(|t| t > 0.0), "{e}");
            assert!(
                e["x"].as_f64().is_some() && e["v"].as_f64().is_some(),
                "{e}"
            );
            assert!(!e["text"].as_str().unwrap_or("").is_empty(), "{e}");
            if e["kind"] == "emergency_stop" {
                assert!(e["reason"].is_string(), "{e}");
            }
        }
        // Car 1, the higher priority, never gives way to car 2.
        assert!(
            !events
                .iter()
                .any(|e| e["agent"] == 1 && e["kind"] == "yield"),
            "seed {}: {events:?}",
            r["seed"]
        );
    }
}

/// Two cars stopped nose to nose 2.04 m apart (just outside the safety distance of 2 m), each
/// with its goal behind the other: a car cannot reverse, and every turn out of there first
/// brings a corner closer, so no plan keeps the safety distance. Each agent lowers its margin
/// to the other while they both stand (the higher priority first), and both get home, closer
/// than the safety distance on the way but never touching. Without it both stood there for the
/// whole run.
#[test]
fn two_cars_stopped_nose_to_nose_at_the_safety_distance_part_and_get_home() {
    let file = test_dir("nose-to-nose-scenario").join("nose_to_nose.toml");
    std::fs::write(
        &file,
        r#"name = "nose_to_nose"
seed = 1
duration = 60.0
on_goal = "leave"

[world]
bounds = [-40.0, -30.0, 40.0, 30.0]

[[agent]]
id = 1
start = { x = 0.0, y = 0.0, theta = 0.0 }
goal = { x = 30.0, y = 0.0 }

[[agent]]
id = 2
start = { x = 7.04, y = 0.0, theta = 3.141592653589793 }
goal = { x = -25.0, y = 0.0 }
"#,
    )
    .expect("writes the scenario");
    let reports = run_seeds("nose-to-nose", &file.to_string_lossy(), 1);
    assert_coordinated(&reports);
    let r = &reports[0];
    // They stand knotted while the margin comes down 0.2 m a second, about 11 s: the report
    // counts that as stuck (it is), and a knot that did not come undone would last the run.
    for a in r["agents"].as_array().expect("agents") {
        let stuck = a["longest_stuck"].as_f64().unwrap_or(f64::INFINITY);
        assert!(stuck < 15.0, "agent {} stood knotted {stuck} s", a["id"]);
    }
    let sep = r["min_separation"]["distance"].as_f64().unwrap_or(0.0);
    assert!(
        sep < 2.0,
        "the cars parted without coming inside the safety distance ({sep} m): the test no \
         longer poses the case it is about"
    );
}

#[test]
fn generated_scenarios_with_eight_agents_run_without_collision() {
    for seed in 1..=seeds(SEEDS_EIGHT) {
        let dir = test_dir(&format!("generated-{seed}"));
        std::fs::create_dir_all(&dir).expect("test dir");
        let file = dir.join("scenario.toml");
        let status = Command::new(fleet_exe())
            .args(["generate", "--agents", "8", "--obstacles", "10"])
            .args(["--seed", &seed.to_string(), "--out"])
            .arg(&file)
            .status()
            .expect("fleet generate runs");
        assert!(status.success());
        // The file's own seed is `seed`; run it with that one.
        let reports = run_seeds(
            &format!("generated-run-{seed}"),
            file.to_str().expect("utf-8 path"),
            1,
        );
        assert_coordinated(&reports);
    }
}

/// SIGKILL one agent mid-run: the world declares it dead after `--agent-timeout` and brakes its
/// car; the others find its trajectory stale, treat the car as a standing obstacle and still
/// arrive without collision; the report names the dead agent.
#[test]
fn a_killed_agent_is_braked_and_avoided_and_named_in_the_report() {
    let test = "kill_agent";
    let dir = test_dir(test).join("run");
    let id = run_id(test);
    let mut child = Command::new(fleet_exe())
        .args(["run", "four_agents_swap", "--progress", "plain"])
        .args(["--agent-timeout", "2", "--run-id", &id, "--out"])
        .arg(&dir)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("fleet starts");
    let mut err = BufReader::new(child.stderr.take().expect("piped"));
    // Progress lines come every 10 simulated seconds; agent 2 arrives at about 25 s, so at
    // 10 s it is on its way.
    read_until(&mut err, "t =    10.0 s", "fleet's progress");
    let KilledRun {
        code,
        stdout,
        stderr,
        report,
    } = kill_agent_and_finish(child, &mut err, &id, 2, &dir);
    // Agent 2 never arrives, so the run ends with exit 4 (no collision, a goal missed).
    assert_eq!(code, Some(4), "{stdout}\n{stderr}");
    assert_eq!(report["summary"]["collisions"], 0, "{stdout}");
    assert_eq!(report["dead_agents"], serde_json::json!([2]), "{stdout}");
    assert!(stdout.contains("dead agents"), "{stdout}");
    for a in report["agents"].as_array().expect("agents") {
        if a["id"] == 2 {
            assert_eq!(a["dead"], true);
            assert_eq!(a["reached_goal"], false);
        } else {
            assert_eq!(a["reached_goal"], true, "{a}");
        }
    }
    // Some other agent noticed the silence and said so.
    let stale: Vec<&serde_json::Value> = report["events"]
        .as_array()
        .expect("events")
        .iter()
        .filter(|e| e["kind"] == "stale_trajectory" && e["other"] == 2)
        .collect();
    assert!(!stale.is_empty(), "no stale-trajectory event: {stdout}");
    assert!(stale
        .iter()
        .all(|e| e["values"][0].as_f64().is_some_and(|age| age > 0.5)));
    assert_no_leftovers(&id);
}
