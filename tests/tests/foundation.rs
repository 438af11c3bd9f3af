//! End-to-end tests of the foundation: real world, monitor and agent processes on iceoryx2.

use monitor::recording::Recording;
use scenarios::geometry::Footprint;
use std::io::BufReader;
use std::path::PathBuf;
use std::process::{Command, Stdio};
use tests::{
    assert_no_leftovers, fleet_exe, kill_agent_and_finish, processes_of, read_until, run, run_id,
    test_dir, without_wall_clock, KilledRun,
};

#[test]
fn one_car_on_a_route_reaches_its_goal() {
    let r = run("one_route", "one_route", &[]);
    assert_eq!(r.code(), Some(0), "{}", r.transcript());
    let agent = &r.report()["agents"][0];
    assert_eq!(agent["reached_goal"], true);
    assert!(agent["final_goal_distance"].as_f64().unwrap() <= 1.5);
    assert!(r.dir.join("recording.bin").exists());
}

#[test]
fn in_real_time_four_planning_agents_get_home_and_their_states_get_commands() {
    // The planners grow their trees on their own threads while the controllers answer the
    // states. The world times each command (the report's `realtime`). A controller that waited
    // for its planner left a fifth to two fifths of the states unanswered; the bounds are wide
    // for a machine that other tests load too.
    let r = run("realtime_planners", "four_agents", &["--clock", "realtime"]);
    assert_eq!(r.code(), Some(0), "{}", r.transcript());
    let report = r.report();
    assert_eq!(report["summary"]["agents_at_goal"], 4, "{}", r.transcript());
    assert_eq!(report["summary"]["collisions"], 0);
    let rt = &report["realtime"];
    let states = rt["states"].as_u64().expect("the world timed its states");
    assert!(states > 1000, "{rt}");
    let share = |key: &str| rt[key].as_u64().expect("a count") as f64 / states as f64;
    assert!(share("unanswered") < 0.1, "{rt}");
    assert!(share("late") < 0.1, "{rt}");
    for a in report["agents"].as_array().expect("agents") {
        let planning = &a["planning"];
        assert!(planning["extensions"].as_u64().unwrap_or(0) > 0, "{a}");
        assert!(
            planning["mean_budget_ms"].as_f64().unwrap_or(0.0) > 0.0,
            "{a}"
        );
        // Each cycle is handed over before its plan starts, or dropped: most make it.
        let cycles = planning["cycles"].as_u64().unwrap_or(0);
        let late = planning["late_cycles"].as_u64().unwrap_or(u64::MAX);
        assert!(cycles > 50 && late * 4 < cycles, "{a}");
    }
}

#[test]
fn a_real_time_run_cut_off_by_its_duration_leaves_no_state_unanswered() {
    // The states of the run's last tick end it: no command is asked for, and none counts as
    // missing (one per car still driving was counted so).
    let text = std::fs::read_to_string(
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../scenarios/builtin/one_route.toml"),
    )
    .expect("the built-in scenario");
    let cut = text.replace("duration = 120.0", "duration = 2.0");
    assert_ne!(cut, text, "one_route's duration line");
    let path = test_dir("cut_short_scenario").join("one_route_2s.toml");
    std::fs::write(&path, cut).expect("writes");
    let r = run(
        "cut_short",
        path.to_str().expect("a UTF-8 path"),
        &["--clock", "realtime"],
    );
    assert_eq!(r.code(), Some(4), "{}", r.transcript());
    let rt = &r.report()["realtime"];
    assert!(rt["states"].as_u64().expect("timed") >= 40, "{rt}");
    assert_eq!(rt["unanswered"], 0, "{rt}");
}

#[test]
fn four_cars_on_separate_routes_all_reach_their_goals_as_separate_processes() {
    let r = run("four_routes", "four_routes", &[]);
    assert_eq!(r.code(), Some(0), "{}", r.transcript());
    let report = r.report();
    assert_eq!(report["summary"]["agents_at_goal"], 4);
    assert_eq!(report["summary"]["collisions"], 0);
    assert!(report["min_separation"]["distance"].as_f64().unwrap() > 2.0);
    // One log per process: each wrote its own.
    for name in [
        "world", "monitor", "agent-1", "agent-2", "agent-3", "agent-4",
    ] {
        let log = std::fs::read_to_string(r.dir.join("logs").join(format!("{name}.log")))
            .unwrap_or_default();
        assert!(
            log.contains("ready") || log.contains("stopped") || log.contains("finished"),
            "{name}.log: {log}"
        );
    }
    let stdout = String::from_utf8_lossy(&r.output.stdout);
    assert!(stdout.contains("at goal 4/4"), "summary: {stdout}");
}

/// Whether the two cars' footprints overlap in a recorded frame.
fn footprints_touch(rec: &Recording, frame: usize, scenario: &scenarios::Scenario) -> bool {
    let f = &rec.frames[frame];
    let placed: Vec<_> = f
        .cars
        .iter()
        .map(|c| {
            let spec = scenario.agent(c.id).expect("known id");
            Footprint::new(&spec.vehicle).at(c.state[0], c.state[1], c.state[2])
        })
        .collect();
    placed[0].intersects(&placed[1])
}

#[test]
fn crossing_cars_collide_and_the_monitor_reports_it_at_the_first_tick_of_contact() {
    let r = run("crossing", "crossing", &[]);
    assert_eq!(r.code(), Some(3), "{}", r.transcript());
    let collisions = r.report()["collisions"]
        .as_array()
        .expect("collision list")
        .clone();
    let cars: Vec<_> = collisions
        .iter()
        .filter(|c| c["other"]["kind"] == "agent")
        .collect();
    assert_eq!(cars.len(), 1, "{collisions:?}");
    assert_eq!(
        (cars[0]["agent"].as_u64(), cars[0]["other"]["id"].as_u64()),
        (Some(1), Some(2))
    );
    // Independently of the monitor: the footprints are apart one tick before the reported tick
    // and overlap at it.
    let rec = Recording::read(&r.dir.join("recording.bin")).expect("recording");
    let scenario =
        scenarios::load_str(&rec.scenario, "recording").expect("recorded scenario loads");
    let tick = cars[0]["tick"].as_u64().unwrap();
    let at = rec
        .frames
        .iter()
        .position(|f| f.tick == tick)
        .expect("the frame of the collision is recorded");
    assert!(
        at > 0 && !footprints_touch(&rec, at - 1, &scenario),
        "already touching a tick earlier"
    );
    assert!(footprints_touch(&rec, at, &scenario));
    let stdout = String::from_utf8_lossy(&r.output.stdout);
    assert!(
        stdout.contains("collision at t ="),
        "the summary lists it: {stdout}"
    );
}

#[test]
fn the_same_scenario_twice_in_lockstep_gives_the_same_report() {
    let a = run("determinism_a", "four_routes", &[]);
    let b = run("determinism_b", "four_routes", &[]);
    // A message lost on the bus would make the reports differ for a reason of the machine's,
    // not the run's: say so first.
    for r in [&a, &b] {
        for agent in r.report()["agents"].as_array().expect("agents") {
            assert_eq!(
                agent["messages_lost"],
                0,
                "{}: agent {} lost messages on the bus; the logs' warnings:\n{}",
                r.dir.display(),
                agent["id"],
                r.log_warnings()
            );
        }
    }
    assert_eq!(
        without_wall_clock(a.report()),
        without_wall_clock(b.report()),
        "the logs' warnings, first run:\n{}second run:\n{}",
        a.log_warnings(),
        b.log_warnings()
    );
    let (mut ra, mut rb) = (
        Recording::read(&a.dir.join("recording.bin")).unwrap(),
        Recording::read(&b.dir.join("recording.bin")).unwrap(),
    );
    ra.run_id.clear();
    rb.run_id.clear();
    assert!(ra == rb, "recordings differ");
}

#[test]
fn two_runs_at_once_with_different_run_ids_do_not_interfere() {
    let spawn = |test: &str, scenario: &str| {
        let dir = test_dir(test).join("run");
        let child = Command::new(fleet_exe())
            .args(["run", scenario, "--out"])
            .arg(&dir)
            .args(["--run-id", &run_id(test), "--progress", "off"])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("fleet starts");
        (child, dir)
    };
    let (mut a, dir_a) = spawn("parallel_a", "four_routes");
    let (mut b, dir_b) = spawn("parallel_b", "crossing");
    let (sa, sb) = (a.wait().unwrap(), b.wait().unwrap());
    assert_eq!((sa.code(), sb.code()), (Some(0), Some(3)));
    let read = |d: &std::path::Path| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(d.join("report.json")).unwrap()).unwrap()
    };
    let (ra, rb) = (read(&dir_a), read(&dir_b));
    assert_eq!(
        (ra["scenario"].as_str(), rb["scenario"].as_str()),
        (Some("four-routes"), Some("crossing"))
    );
    assert_eq!(ra["agents"].as_array().unwrap().len(), 4);
    assert_eq!(rb["agents"].as_array().unwrap().len(), 2);
    assert_eq!(ra["summary"]["collisions"], 0);
    assert_no_leftovers(&run_id("parallel_a"));
    assert_no_leftovers(&run_id("parallel_b"));
}

/// Starts a real-time run and returns it once the monitor reported progress (the processes are
/// all up and ticking), with its stderr reader and its run directory.
fn start_realtime(
    test: &str,
    scenario: &str,
) -> (
    std::process::Child,
    String,
    BufReader<std::process::ChildStderr>,
    PathBuf,
) {
    start_realtime_with(test, scenario, &[], Stdio::null())
}

/// [`start_realtime`] with more flags and the launcher's stdout.
fn start_realtime_with(
    test: &str,
    scenario: &str,
    flags: &[&str],
    stdout: Stdio,
) -> (
    std::process::Child,
    String,
    BufReader<std::process::ChildStderr>,
    PathBuf,
) {
    let dir = test_dir(test).join("run");
    let id = run_id(test);
    let mut child = Command::new(fleet_exe())
        .args([
            "run",
            scenario,
            "--clock",
            "realtime",
            "--progress",
            "plain",
            "--out",
        ])
        .arg(&dir)
        .args(["--run-id", &id])
        .args(flags)
        .stdout(stdout)
        .stderr(Stdio::piped())
        .spawn()
        .expect("fleet starts");
    let mut err = BufReader::new(child.stderr.take().expect("piped"));
    read_until(&mut err, "agents at goal", "fleet's progress");
    (child, id, err, dir)
}

#[test]
fn ctrl_c_stops_every_process_of_the_run() {
    let (mut child, id, mut err, dir) = start_realtime("ctrl_c", "one_route");
    assert!(
        processes_of(&id).len() >= 3,
        "world, monitor and agent are running"
    );
    // SAFETY: signalling our own child.
    unsafe {
        libc::kill(child.id() as i32, libc::SIGINT);
    }
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(130));
    // The launcher says why the run ended, beside the summary's INCOMPLETE.
    let mut rest = String::new();
    std::io::Read::read_to_string(&mut err, &mut rest).expect("stderr");
    assert!(rest.contains("fleet: interrupted"), "{rest}");
    assert_no_leftovers(&id);
    // What was recorded is kept, and says the run was cut short.
    let report = dir.join("report.json");
    let text = std::fs::read_to_string(&report).expect("the monitor wrote its report");
    let report: serde_json::Value = serde_json::from_str(&text).expect("report.json parses");
    assert_eq!(report["complete"], serde_json::json!(false), "{text}");
}

#[test]
fn ctrl_c_stops_a_sweep_with_the_interrupted_status_and_says_where() {
    let out = test_dir("sweep_ctrl_c");
    let child = Command::new(fleet_exe())
        .args(["sweep", "moving_obstacles", "--seeds", "2", "--out"])
        .arg(&out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("fleet starts");
    // The agent is the last process a run starts, after the launcher's signal handling: once its
    // log exists, the first seed's run is going.
    let agent_log = out.join("seed-1/logs/agent-1.log");
    let started = std::time::Instant::now();
    while !agent_log.exists() {
        assert!(
            started.elapsed() < std::time::Duration::from_secs(120),
            "the first seed's agent never started"
        );
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    // SAFETY: signalling our own child.
    unsafe {
        libc::kill(child.id() as i32, libc::SIGINT);
    }
    let output = child.wait_with_output().expect("fleet exits");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(130), "{stderr}");
    assert!(
        stderr.contains("fleet: interrupted at seed 1 (its partial run is in"),
        "{stderr}"
    );
    assert!(
        out.join("seed-1/report.json").exists(),
        "the partial run is kept"
    );
}

/// In real time too an agent that dies is declared dead after `--agent-timeout` of silence:
/// the run does not wait out its duration for the car, and the report names the agent.
#[test]
fn in_real_time_a_killed_agent_is_declared_dead_and_named_in_the_report() {
    let (child, id, mut err, dir) = start_realtime_with(
        "realtime_kill",
        "one_route",
        &["--agent-timeout", "1"],
        Stdio::piped(),
    );
    let KilledRun {
        code,
        stdout,
        stderr,
        report,
    } = kill_agent_and_finish(child, &mut err, &id, 1, &dir);
    assert_eq!(code, Some(4), "{stdout}\n{stderr}");
    assert_eq!(report["dead_agents"], serde_json::json!([1]), "{stdout}");
    assert_eq!(report["agents"][0]["dead"], true, "{stdout}");
    assert_eq!(report["agents"][0]["reached_goal"], false, "{stdout}");
    // Ended by the death (no car driven any more), not by the scenario's 120 s.
    let ended = report["sim_time"].as_f64().expect("sim_time");
    assert!(ended < 60.0, "ran to {ended} s: {stdout}");
    assert!(stdout.contains("dead agents"), "{stdout}");
    assert_no_leftovers(&id);
}

#[test]
fn a_crashed_world_ends_the_run_with_a_message_naming_it() {
    let (mut child, id, mut err, _dir) = start_realtime("world_crash", "one_route");
    let world = processes_of(&id)
        .into_iter()
        .find(|(_, cmd)| cmd.contains(" world "))
        .expect("a world process");
    // SAFETY: killing a process of our own test run.
    unsafe {
        libc::kill(world.0, libc::SIGKILL);
    }
    let status = child.wait().unwrap();
    let mut rest = String::new();
    std::io::Read::read_to_string(&mut err, &mut rest).unwrap();
    assert_eq!(status.code(), Some(2), "{rest}");
    assert!(rest.contains("world crashed (signal 9)"), "{rest}");
    assert_no_leftovers(&id);
}

#[test]
fn an_attached_monitor_streams_the_collision_of_a_running_run_as_json_lines() {
    let (mut run, id, _err, dir) = start_realtime("attach", "crossing");
    // The run is ticking: attach an observer by run id alone (it finds the registered scenario
    // and clock).
    let observed = dir.join("observer");
    let observer = Command::new(fleet_exe())
        .args([
            "monitor",
            "--run-id",
            &id,
            "--progress-every",
            "0.2",
            "--out",
        ])
        .arg(&observed)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("the observer starts");
    // A second one reads the robots' state topics, as it would a real robot's.
    let from_states = dir.join("observer-states");
    let states_observer = Command::new(fleet_exe())
        .args(["monitor", "--run-id", &id, "--progress-every", "0"])
        .args(["--source", "states", "--out"])
        .arg(&from_states)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("the second observer starts");
    let output = observer.wait_with_output().unwrap();
    let states_exit = states_observer
        .wait_with_output()
        .expect("the states observer ends");
    assert!(states_exit.status.success());
    assert_eq!(run.wait().unwrap().code(), Some(3));
    let states_report: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(from_states.join("report.json")).expect("its report"),
    )
    .expect("JSON");
    // The run's world is simulated, whatever topics the observer read the cars from; and the
    // motion it saw is in its recording.
    assert_eq!(states_report["world"], "simulated", "{states_report}");
    let rec = Recording::read(&from_states.join("recording.bin")).expect("its recording");
    assert_eq!(
        Some(rec.frames.len() as u64),
        states_report["ticks"].as_u64(),
        "a frame per tick it saw"
    );
    // (Its first frames may lack a car whose first state had not arrived yet.)
    assert!(rec.frames.iter().filter(|f| f.cars.len() == 2).count() > 10);
    let stdout = String::from_utf8_lossy(&output.stdout);
    let collisions: Vec<serde_json::Value> = stdout
        .lines()
        .filter_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
        .filter(|v| v["type"] == "collision")
        .collect();
    assert!(!collisions.is_empty(), "no collision line in: {stdout}");
    // Progress lines carry times as the report writes them (to the nanosecond, no 0.1 + 0.2
    // noise).
    let times: Vec<f64> = stdout
        .lines()
        .filter_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
        .filter(|v| v["type"] == "progress")
        .filter_map(|v| v["time"].as_f64())
        .collect();
    assert!(!times.is_empty(), "no progress line in: {stdout}");
    for t in times {
        assert_eq!(t, (t * 1e9).round() / 1e9, "{t}");
    }
    assert_eq!(
        (
            collisions[0]["agent"].as_u64(),
            collisions[0]["other"]["id"].as_u64()
        ),
        (Some(1), Some(2))
    );
    let report: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(observed.join("report.json")).expect("the observer's report"),
    )
    .expect("JSON");
    assert_eq!(report["clock"], "realtime", "the observer's report label");
    assert_no_leftovers(&id);
}
