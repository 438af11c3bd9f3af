//! The `fleet` command line itself: listing, checking, and refusing bad input with exit 2.

use std::process::Command;

fn fleet(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_fleet"))
        .args(args)
        .output()
        .expect("fleet runs")
}

/// Runs fleet, asserts it refused with exit 2, and returns what it printed on stderr.
fn refused(args: &[&str]) -> String {
    let out = fleet(args);
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
    err
}

/// [`refused`] for a monitor attached to a run that never started, with `extra` flags.
fn refused_monitor(extra: &[&str]) -> String {
    let mut args = vec![
        "monitor",
        "--run-id",
        "never-started",
        "--scenario",
        "one_route",
    ];
    args.extend_from_slice(extra);
    refused(&args)
}

#[test]
fn list_names_every_built_in_scenario() {
    let out = fleet(&["list"]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    for name in scenarios::builtin_names() {
        assert!(
            text.lines()
                .any(|l| l.split_whitespace().next() == Some(name)),
            "{name} missing from {text}"
        );
    }
}

#[test]
fn list_says_what_each_built_in_is() {
    let out = fleet(&["list"]);
    let text = String::from_utf8_lossy(&out.stdout);
    let clutter = text
        .lines()
        .find(|l| l.starts_with("clutter "))
        .expect("a clutter line");
    assert!(
        clutter.ends_with("one car crosses with CL-RRT (the planner's standard test)"),
        "{clutter}"
    );
    // Every built-in has a description after its name.
    for line in text.lines() {
        assert!(
            line.split_whitespace().count() > 1,
            "no description: {line}"
        );
    }
}

#[test]
fn check_accepts_a_built_in_scenario_by_name_from_any_directory() {
    let out = Command::new(env!("CARGO_BIN_EXE_fleet"))
        .args(["check", "four_routes"])
        .current_dir(std::env::temp_dir())
        .output()
        .expect("fleet runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("4 agents"));
}

#[test]
fn an_unknown_scenario_name_exits_2_and_lists_the_built_ins() {
    let err = refused(&["run", "no_such_scenario", "--progress", "off"]);
    assert!(
        err.contains("no_such_scenario") && err.contains("four_routes"),
        "{err}"
    );
}

#[test]
fn a_misspelt_built_in_name_gets_a_suggestion() {
    let err = refused(&["run", "cluter", "--progress", "off"]);
    assert!(err.contains("(did you mean `clutter`?)"), "{err}");
}

#[test]
fn a_run_into_a_directory_that_holds_a_run_says_it_replaces_it() {
    let dir = std::env::temp_dir().join(format!("fleet-reused-out-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    std::fs::write(dir.join("report.json"), "an earlier run's report").expect("writable");
    // What a four-agent formation run left that this one-agent run does not write.
    std::fs::create_dir_all(dir.join("logs")).expect("temp dir");
    std::fs::write(dir.join("formation.svg"), "<svg/>").expect("writable");
    std::fs::write(dir.join("logs/agent-4.log"), "old").expect("writable");
    std::fs::write(dir.join("notes.txt"), "mine").expect("writable");
    let run_id = format!("reuse{}", std::process::id());
    let run_into = |out: &std::path::Path| {
        Command::new(env!("CARGO_BIN_EXE_fleet"))
            .args(["run", "one_route", "--progress", "off", "--run-id", &run_id])
            .arg("--out")
            .arg(out)
            .output()
            .expect("fleet runs")
    };
    let out = run_into(&dir);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{err}");
    assert!(
        err.contains(
            "holds an earlier run; its files (report, recording, plots, logs, trees) are removed"
        ),
        "{err}"
    );
    let report = std::fs::read_to_string(dir.join("report.json")).expect("report.json");
    assert!(
        report.trim_start().starts_with('{'),
        "not replaced: {report}"
    );
    assert!(!dir.join("formation.svg").exists());
    assert!(!dir.join("logs/agent-4.log").exists());
    assert!(dir.join("logs/agent-1.log").exists());
    assert!(dir.join("notes.txt").exists(), "not a run's file: kept");
    // A fresh directory gets no warning.
    let out = run_into(&dir.join("fresh"));
    assert_eq!(out.status.code(), Some(0));
    assert!(!String::from_utf8_lossy(&out.stderr).contains("earlier run"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_run_id_held_by_a_live_launcher_is_refused_and_a_dead_ones_is_taken_over() {
    let run_id = format!("held{}", std::process::id());
    let dir = std::env::temp_dir().join("fleet-runs").join(&run_id);
    std::fs::create_dir_all(&dir).expect("registration dir");
    let out = std::env::temp_dir().join(format!("fleet-held-out-{}", std::process::id()));
    let run = || {
        Command::new(env!("CARGO_BIN_EXE_fleet"))
            .args(["run", "one_route", "--progress", "off", "--run-id", &run_id])
            .arg("--out")
            .arg(&out)
            .output()
            .expect("fleet runs")
    };
    // This test process stands for a live launcher holding the id.
    std::fs::write(dir.join("launcher.pid"), std::process::id().to_string()).expect("pid");
    std::fs::write(dir.join("scenario.toml"), "the live run's").expect("scenario");
    // An earlier run's report in the output folder: a refused run neither removes it nor says
    // it does.
    std::fs::create_dir_all(&out).expect("out dir");
    std::fs::write(out.join("report.json"), "earlier").expect("writable");
    let refused = run();
    let err = String::from_utf8_lossy(&refused.stderr);
    assert_eq!(refused.status.code(), Some(2), "{err}");
    assert!(!err.contains("earlier run"), "{err}");
    assert_eq!(
        std::fs::read_to_string(out.join("report.json"))
            .ok()
            .as_deref(),
        Some("earlier")
    );
    assert!(
        err.contains(&format!(
            "run id {run_id} is in use by a live run (launcher pid {})",
            std::process::id()
        )),
        "{err}"
    );
    // The live run's registration is left alone.
    assert_eq!(
        std::fs::read_to_string(dir.join("scenario.toml"))
            .ok()
            .as_deref(),
        Some("the live run's")
    );
    // A launcher that died without cleaning up: a process that has exited.
    let mut gone = Command::new("true").spawn().expect("true runs");
    let dead = gone.id();
    gone.wait().expect("true exits");
    std::fs::write(dir.join("launcher.pid"), dead.to_string()).expect("pid");
    let taken = run();
    assert_eq!(
        taken.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&taken.stderr)
    );
    assert!(
        !dir.exists(),
        "the run removes its registration when it ends"
    );
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn an_external_world_refuses_the_lockstep_clock_instead_of_ignoring_it() {
    let err = refused(&[
        "run",
        "one_route",
        "--world",
        "external",
        "--clock",
        "lockstep",
        "--progress",
        "off",
    ]);
    assert!(
        err.contains("--clock lockstep needs the simulated world"),
        "{err}"
    );
}

#[test]
fn a_bad_run_id_exits_2_naming_the_flag() {
    let out = fleet(&[
        "run",
        "one_route",
        "--run-id",
        "bad/id",
        "--progress",
        "off",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--run-id"));
}

#[test]
fn bench_planner_repeats_each_seed_and_counts_the_same_planning() {
    let run = |repeat: &str| {
        let out = fleet(&[
            "bench", "planner", "clutter", "--seeds", "2", "--repeat", repeat, "--json",
        ]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let rows: serde_json::Value =
            serde_json::from_slice(&out.stdout).expect("--json prints JSON");
        rows[0].clone()
    };
    let (once, thrice) = (run("1"), run("3"));
    assert_eq!((&once["repeat"], &thrice["repeat"]), (&1.into(), &3.into()));
    // The fastest of three runs of a seed is a run of the same planning, not their sum.
    for field in ["steps_checked", "success_rate", "length_m"] {
        assert_eq!(once[field], thrice[field], "{field}: {once} / {thrice}");
    }
}

#[test]
fn bench_planner_grow_prints_the_cost_of_a_grown_tree() {
    let out = fleet(&[
        "bench", "planner", "clutter", "--seeds", "1", "--grow", "3", "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let rows: serde_json::Value = serde_json::from_slice(&out.stdout).expect("--json prints JSON");
    let row = &rows[0];
    assert_eq!(row["scenario"], "clutter", "{rows}");
    assert_eq!(row["cycles"], 3, "{rows}");
    // Three whole cycles of 200 extensions: far more than the first-path benchmark's tree.
    assert!(
        row["tree_size"].as_f64().is_some_and(|n| n > 1000.0),
        "{rows}"
    );
    let share = row["no_leg_share"].as_f64().expect("no_leg_share");
    assert!((0.0..1.0).contains(&share), "{rows}");
    assert!(
        row["steps_checked"].as_u64().is_some_and(|n| n > 0),
        "{rows}"
    );
}

#[test]
fn bench_planner_grow_refuses_zero_cycles() {
    let out = fleet(&["bench", "planner", "clutter", "--grow", "0"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--grow"));
}

#[test]
fn check_counts_in_words_and_a_huge_duration_in_an_exponent() {
    let path = std::env::temp_dir().join(format!("fleet-huge-{}.toml", std::process::id()));
    std::fs::write(
        &path,
        "name = \"huge\"\nseed = 1\nduration = 1e300\n[world]\nbounds = [0.0, 0.0, 50.0, 20.0]\n\
         [[agent]]\nid = 1\nstart = { x = 5.0, y = 5.0, theta = 0.0 }\ngoal = { x = 40.0, y = 5.0 }\n",
    )
    .expect("writable");
    let out = fleet(&["check", &path.to_string_lossy()]);
    let _ = std::fs::remove_file(&path);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}");
    assert!(
        text.contains("ok: 1 agent (0 on routes), 0 obstacles (0 moving), duration 1e300 s"),
        "{text}"
    );
}

#[test]
fn bench_bus_refuses_too_few_ticks() {
    let err = refused(&["bench", "bus", "--ticks", "0"]);
    assert!(err.contains("--ticks must be at least 100"), "{err}");
}

#[test]
fn bench_bus_measures_one_agent_and_removes_its_scratch_runs() {
    let child = Command::new(env!("CARGO_BIN_EXE_fleet"))
        .args(["bench", "bus", "--agents", "1", "--ticks", "100", "--json"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("fleet runs");
    let scratch = std::env::temp_dir().join(format!("fleet-bench-{}", child.id()));
    let out = child.wait_with_output().expect("fleet ends");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let rows: serde_json::Value = serde_json::from_slice(&out.stdout).expect("--json prints JSON");
    let row = &rows[0];
    assert_eq!(row["state_latency"]["agents"], 1, "{rows}");
    assert_eq!(row["state_latency"]["samples"], 100, "{rows}");
    for figure in ["sim_per_wall", "world_kib", "agent_kib", "shm_bytes"] {
        assert!(
            row["run"][figure].as_f64().is_some_and(|x| x > 0.0),
            "{figure} in {rows}"
        );
    }
    assert!(!scratch.exists(), "{} left behind", scratch.display());
}

#[test]
fn sweep_refuses_bad_generator_options_before_making_its_folder() {
    let dir = std::env::temp_dir().join(format!("fleet-sweep-zero-{}", std::process::id()));
    let err = refused(&[
        "sweep",
        "--agents",
        "0",
        "--seeds",
        "1",
        "--out",
        &dir.to_string_lossy(),
    ]);
    assert!(err.contains("agent"), "{err}");
    assert!(!dir.exists(), "{} was made", dir.display());
    // Nor a seed range past the last seed there is.
    let err = refused(&[
        "sweep",
        "one_route",
        "--first-seed",
        "18446744073709551615",
        "--seeds",
        "2",
        "--out",
        &dir.to_string_lossy(),
    ]);
    assert!(err.contains("overflows"), "{err}");
    assert!(!dir.exists(), "{} was made", dir.display());
}

#[test]
fn timeouts_too_long_for_a_clock_are_refused_not_a_panic() {
    let err = refused(&[
        "run",
        "one_route",
        "--agent-timeout",
        "1e300",
        "--progress",
        "off",
    ]);
    // The number as written, not 300 digits.
    assert!(err.contains("can hold, got 1e300"), "{err}");
    let err = refused_monitor(&["--source", "states", "--robot-timeout", "1e300"]);
    assert!(err.contains("--robot-timeout must be"), "{err}");
    assert!(err.contains("got 1e300"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn a_robot_timeout_without_the_state_topics_is_refused_not_ignored() {
    // With the world's truth the world declares silent agents dead; the flag would do nothing.
    let err = refused_monitor(&["--robot-timeout", "5"]);
    assert!(
        err.contains("--robot-timeout applies to --source states only"),
        "{err}"
    );
}

#[test]
fn bench_planner_labels_rows_as_asked_and_prints_a_dash_where_no_seed_found_a_path() {
    // A wall across the whole map: no seed finds a path, so there is no median to print.
    let path = std::env::temp_dir().join(format!("fleet-walled-{}.toml", std::process::id()));
    std::fs::write(
        &path,
        "name = \"t\"\nseed = 1\nduration = 30.0\n[world]\nbounds = [0.0, 0.0, 40.0, 20.0]\n\
         [[agent]]\nid = 1\nstart = { x = 4.0, y = 10.0, theta = 0.0 }\ngoal = { x = 36.0, y = 10.0 }\n\
         [[obstacle]]\nshape = \"rect\"\ncenter = [20.0, 10.0]\nsize = [2.0, 20.0]\n",
    )
    .expect("writable");
    let file = path.to_string_lossy().into_owned();
    let out = fleet(&["bench", "planner", &file, "--seeds", "1", "--repeat", "1"]);
    let _ = std::fs::remove_file(&path);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(text.contains("(1 seed;"), "{text}");
    let row = text
        .lines()
        .find(|l| l.starts_with(file.as_str()))
        .unwrap_or_else(|| panic!("no row labelled {file}: {text}"));
    let cells: Vec<&str> = row[file.len()..].split_whitespace().collect();
    // success and within the budget, then median, p90, length and duration: none.
    assert_eq!(cells[..6], ["0%", "0%", "-", "-", "-", "-"], "{row}");
    assert!(!text.contains("NaN"), "{text}");
}

#[test]
fn output_into_a_closed_pipe_ends_quietly() {
    use std::process::Stdio;
    for args in [
        &["bench", "planner", "clutter", "--seeds", "1", "--json"][..],
        &["list"],
        &["check", "clutter", "--explain"],
        &["generate", "--agents", "3"],
    ] {
        let mut child = Command::new(env!("CARGO_BIN_EXE_fleet"))
            .args(args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("fleet runs");
        // The reader goes away before anything is written (`fleet list | head -0`).
        drop(child.stdout.take());
        let out = child.wait_with_output().expect("fleet ends");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{args:?}: {:?}: {err}", out.status);
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
}

#[test]
fn bench_planner_refuses_a_scenario_where_no_agent_plans() {
    // `one_route`'s only car tracks its route: there is no planner to measure.
    let err = refused(&["bench", "planner", "one_route", "--seeds", "1"]);
    assert!(err.contains("every agent follows a route"), "{err}");
}

#[test]
fn clean_removes_what_a_dead_launcher_left_and_leaves_live_young_and_linked_runs_alone() {
    let me = std::process::id();
    let registry = std::env::temp_dir().join("fleet-runs");
    let (dead, live, empty, linked) = (
        format!("cleandead{me}"),
        format!("cleanlive{me}"),
        format!("cleanempty{me}"),
        format!("cleanlink{me}"),
    );
    // A launcher killed with kill -9: its pid names no process, its files stay.
    let mut gone = Command::new("true").spawn().expect("true runs");
    let gone_pid = gone.id();
    gone.wait().expect("true exits");
    // A launcher that died between creating its pid file and writing its pid leaves it empty.
    for (id, pid) in [
        (&dead, gone_pid.to_string()),
        (&live, me.to_string()),
        (&empty, String::new()),
    ] {
        let dir = registry.join(id);
        std::fs::create_dir_all(&dir).expect("registry writable");
        std::fs::write(dir.join("launcher.pid"), pid).expect("pid file writable");
    }
    // Not a registration: a link to some other directory, which must stay as it is.
    let elsewhere = std::env::temp_dir().join(format!("fleet-clean-target-{me}"));
    std::fs::create_dir_all(&elsewhere).expect("temp writable");
    let _ = std::fs::remove_file(registry.join(&linked));
    std::os::unix::fs::symlink(&elsewhere, registry.join(&linked)).expect("symlink");
    let shm = std::path::Path::new("/dev/shm").join(format!("fleet_{dead}_leftover"));
    std::fs::write(&shm, b"x").expect("/dev/shm writable");
    // Whatever the test made goes when it ends, failed or not.
    let _tidy = Tidy(vec![
        registry.join(&dead),
        registry.join(&live),
        registry.join(&empty),
        registry.join(&linked),
        elsewhere.clone(),
        shm.clone(),
    ]);
    let clean = |ids: &[&str], extra: &[&str]| {
        let mut args = vec!["clean"];
        args.extend_from_slice(ids);
        args.extend_from_slice(extra);
        let out = fleet(&args);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8_lossy(&out.stdout).into_owned()
    };
    let all = [
        dead.as_str(),
        live.as_str(),
        empty.as_str(),
        linked.as_str(),
    ];

    // The line `fleet clean` printed for run `id`.
    let says = |out: &str, id: &str, what: &str| {
        assert!(
            out.contains(&format!("{id}: {what}")),
            "{id}: {what}?\n{out}"
        );
    };

    let dry = clean(&all, &["--dry-run", "--min-age", "0"]);
    says(&dry, &dead, "launcher gone: would be removed");
    says(&dry, &live, &format!("in use (launcher pid {me})"));
    says(&dry, &empty, "launcher gone: would be removed");
    says(&dry, &linked, "not a directory of its own");
    assert!(
        shm.exists() && registry.join(&dead).exists(),
        "a dry run removed something"
    );

    // Registered within the minimum age: a launcher may be starting.
    let recent = clean(&all, &["--min-age", "3600"]);
    says(&recent, &dead, "registered moments ago");
    says(&recent, &empty, "registered moments ago");
    assert!(shm.exists());

    let done = clean(&all, &["--min-age", "0"]);
    says(
        &done,
        &dead,
        "launcher gone: removed its registration and 1 iceoryx2 file",
    );
    says(&done, &empty, "launcher gone: removed");
    assert!(!shm.exists(), "the leftover is still in /dev/shm");
    assert!(
        !registry.join(&dead).exists(),
        "the dead run is still registered"
    );
    assert!(
        !registry.join(&empty).exists(),
        "the empty claim is still registered"
    );
    assert!(
        registry.join(&live).join("launcher.pid").exists(),
        "a live run was touched"
    );
    assert!(registry.join(&linked).exists(), "the link was removed");
    assert!(
        std::fs::read_dir(&elsewhere).is_ok_and(|mut d| d.next().is_none()),
        "something was written through the link"
    );
}

/// Removes its paths (files, links or directories) when dropped.
struct Tidy(Vec<std::path::PathBuf>);

impl Drop for Tidy {
    fn drop(&mut self) {
        for p in &self.0 {
            // A link or a file goes itself; a directory with what it holds (not through a link).
            if std::fs::remove_file(p).is_err() {
                let _ = std::fs::remove_dir_all(p);
            }
        }
    }
}
