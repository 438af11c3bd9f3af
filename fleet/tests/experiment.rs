//! `fleet experiment tracking`, `fleet experiment paper` and `fleet plot DIR` through the real
//! executable: every run is the world, monitor and agent processes in lockstep, with a run id
//! unique to the test.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn fleet(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_fleet"))
        .args(args)
        .output()
        .expect("fleet runs")
}

/// A run id unique to this test process and test.
fn run_id(test: &str) -> String {
    format!("t{}-{test}", std::process::id())
}

/// A fresh, empty directory for one test.
fn test_dir(test: &str) -> PathBuf {
    let dir = std::env::temp_dir()
        .join("fleet-experiment-tests")
        .join(run_id(test));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir is writable");
    dir
}

fn describe(out: &Output) -> String {
    format!(
        "status {:?}\nstdout:\n{}\nstderr:\n{}",
        out.status.code(),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

fn read_json(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[test]
fn the_tracking_experiment_runs_four_cars_to_the_end_close_to_the_reference_and_writes_table_4_and_figs_8_to_10(
) {
    let dir = test_dir("exp");
    let out_dir = dir.join("out");
    let out = fleet(&[
        "experiment",
        "tracking",
        "--out",
        &out_dir.display().to_string(),
        "--run-id",
        &run_id("exp"),
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", describe(&out));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("| pi + pure pursuit |") && stdout.contains("| fuzzy + los |"),
        "{stdout}"
    );

    let table = read_json(&out_dir.join("table4.json"));
    let runs = table["runs"].as_array().expect("runs");
    assert_eq!(runs.len(), 4);
    for r in runs {
        let name = r["run"].as_str().unwrap_or("?");
        assert_eq!(r["reached_end"], true, "{name} did not reach the end");
        assert_eq!(r["collisions"], 0, "{name} collided");
        // The car starts on the route heading pi/3 (8 degrees right of its first leg) and both
        // laws cut the corners of the polyline at 4 m/s: measured, the largest distance is
        // 1.78 m (pure pursuit, at the 65-degree turn at (15, 20), where its lookahead is 9 m)
        // and 1.59 m (LOS), the RMS 0.62 to 0.67 m. 3 m and 1 m leave room for tuning of the
        // laws and still fail a car that leaves the route (the next leg is 5 m or more away).
        let max = r["max_distance"].as_f64().expect("number");
        let rms = r["rms_distance"].as_f64().expect("number");
        assert!(max < 3.0, "{name}: max distance {max} m");
        assert!(rms < 1.0, "{name}: RMS distance {rms} m");
        // Every number of the step exists: the coast speed was reached and held.
        let step = &r["step"];
        for key in ["rise_time", "steady_state_error"] {
            assert!(step[key].as_f64().is_some(), "{name}: no {key}");
        }
        assert!(
            out_dir.join(name).join("recording.bin").is_file(),
            "{name}: no recording"
        );
        assert!(
            out_dir.join(name).join("scenario.toml").is_file(),
            "{name}: no scenario"
        );
    }
    for file in [
        "table4.md",
        "fig8_paths.svg",
        "fig9_speed.svg",
        "fig10_distance.svg",
    ] {
        let path = out_dir.join(file);
        let text =
            std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert!(!text.is_empty(), "{file} is empty");
        if file.ends_with(".svg") {
            assert!(
                text.starts_with("<svg") && text.contains("fuzzy + los"),
                "{file} has no legend"
            );
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_paper_experiment_reruns_every_experiment_and_indexes_each_figure_and_table_beside_the_paper()
{
    let dir = test_dir("paper");
    let out_dir = dir.join("out");
    let out = fleet(&[
        "experiment",
        "paper",
        "--out",
        &out_dir.display().to_string(),
        "--run-id",
        &run_id("paper"),
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", describe(&out));
    let html = std::fs::read_to_string(out_dir.join("index.html")).expect("index.html");
    let md = std::fs::read_to_string(out_dir.join("index.md")).expect("index.md");
    // One section per experiment, each with the paper's line and this run's.
    assert_eq!(html.matches("<section>").count(), 5, "{html}");
    assert_eq!(html.matches("<strong>The paper:</strong>").count(), 5);
    assert_eq!(md.matches("- **fleet:** ").count(), 5, "{md}");
    for figure in [
        "tracking/fig8_paths.svg",
        "tracking/fig9_speed.svg",
        "tracking/fig10_distance.svg",
        "fig11_moving_obstacles.svg",
        "fig12_four_agents_plans.svg",
        "fig13_four_agents_passing.svg",
        "fig14_four_agents_separation.svg",
        "fig16_four_agents_swap.svg",
        "fig20_formation_paths.svg",
        "fig21_formation_error.svg",
    ] {
        assert!(
            html.contains(&format!("<img src=\"{figure}\""))
                && md.contains(&format!("]({figure})")),
            "{figure} is not in the index"
        );
        let text = std::fs::read_to_string(out_dir.join(figure))
            .unwrap_or_else(|e| panic!("{figure}: {e}"));
        assert!(text.starts_with("<svg"), "{figure} is not an SVG");
    }
    let gaps =
        std::fs::read_to_string(out_dir.join("fig14_four_agents_separation.svg")).expect("written");
    assert!(gaps.contains("agents 1 and 2") && gaps.contains("safety distance 2 m"));
    // Tables 4, 5 and 6 in the page, and 5 and 6 as data: every car of the swap arrived, on a
    // path no shorter than most of the straight line to its goal (its goal region's radius
    // aside) and not several times longer.
    for caption in ["Table 4", "Table 5", "Table 6"] {
        assert!(
            html.contains(&format!("<h3>{caption}")),
            "{caption} is not in the page"
        );
    }
    let rows = read_json(&out_dir.join("tables5_6.json"));
    let rows = rows.as_array().expect("rows");
    assert_eq!(rows.len(), 4);
    for r in rows {
        let (straight, path) = (
            r["straight_line"].as_f64().expect("number"),
            r["path_length"].as_f64().expect("number"),
        );
        assert!(
            path > 0.8 * straight && path < 2.0 * straight,
            "agent {}: {path} m against {straight} m",
            r["agent"]
        );
        assert!(r["travel_time"].as_f64().is_some_and(|t| t > 0.0));
    }
    // Every run keeps its own directory, replay included.
    for run in [
        "moving_obstacles",
        "four_agents",
        "four_agents_swap",
        "formation_obstacles",
    ] {
        assert!(
            out_dir.join("runs").join(run).join("replay.html").is_file(),
            "{run}: no replay"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_paper_experiment_refuses_a_scenario_of_its_own() {
    let out = fleet(&["experiment", "paper", "--scenario", "four_agents"]);
    assert_eq!(out.status.code(), Some(2), "{}", describe(&out));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("--scenario is for `tracking`"),
        "{}",
        describe(&out)
    );
}

#[test]
fn fleet_plot_redraws_the_plots_of_a_run_from_its_recording() {
    let dir = test_dir("plot");
    let run_dir = dir.join("run");
    let run_dir_arg = run_dir.display().to_string();
    let out = fleet(&[
        "run",
        "tracking",
        "--out",
        &run_dir_arg,
        "--run-id",
        &run_id("plot"),
        "--progress",
        "off",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", describe(&out));
    for file in ["paths.svg", "speed.svg"] {
        let path = run_dir.join(file);
        assert!(path.is_file(), "the monitor did not write {file}");
        std::fs::remove_file(&path).expect("removable");
    }
    let out = fleet(&["plot", &run_dir_arg]);
    assert_eq!(out.status.code(), Some(0), "{}", describe(&out));
    for file in ["paths.svg", "speed.svg"] {
        let text =
            std::fs::read_to_string(run_dir.join(file)).unwrap_or_else(|e| panic!("{file}: {e}"));
        assert!(
            text.starts_with("<svg") && text.contains("agent 1"),
            "{file} is not a plot"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn fleet_plot_of_a_missing_directory_exits_2_naming_it() {
    let out = fleet(&["plot", "/nonexistent"]);
    assert_eq!(out.status.code(), Some(2), "{}", describe(&out));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("/nonexistent"),
        "{}",
        describe(&out)
    );
}

#[test]
fn fleet_plot_of_a_broken_recording_exits_2_naming_the_file() {
    let dir = test_dir("broken");
    std::fs::write(dir.join("recording.bin"), b"not a recording").expect("writable");
    let out = fleet(&["plot", &dir.display().to_string()]);
    assert_eq!(out.status.code(), Some(2), "{}", describe(&out));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("recording.bin"),
        "{}",
        describe(&out)
    );
    let _ = std::fs::remove_dir_all(&dir);
}
