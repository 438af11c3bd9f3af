//! CL-RRT end to end: every built-in single-agent planning scenario through the real processes in
//! lockstep; the monitor must report no collision and the car must reach its goal. In
//! `unknown_map` the car must replan when obstacles come into view.
//!
//! Each scenario runs with seeds 1 to [`CI_SEEDS`], or to `FLEET_E2E_SEEDS` when set:
//! `FLEET_E2E_SEEDS=20 cargo test -p tests --test lockstep planning::` runs 20 of each (80 runs,
//! more than the CI budget leaves for this suite).

use std::process::Command;
use tests::{assert_no_leftovers, fleet_exe, run_id, seeds, test_dir};

/// Seeds per scenario in `cargo test --workspace`.
const CI_SEEDS: u64 = 2;

/// Runs `scenario` with seeds 1..=[`seeds`], two at a time, and returns the reports.
fn run_seeds(scenario: &str) -> Vec<serde_json::Value> {
    let mut reports = Vec::new();
    let seeds: Vec<u64> = (1..=seeds(CI_SEEDS)).collect();
    for pair in seeds.chunks(2) {
        let children: Vec<_> = pair
            .iter()
            .map(|seed| {
                let test = format!("{scenario}-{seed}");
                let dir = test_dir(&test).join("run");
                let id = run_id(&test);
                let child = Command::new(fleet_exe())
                    .args([
                        "run",
                        scenario,
                        "--seed",
                        &seed.to_string(),
                        "--progress",
                        "off",
                        "--run-id",
                        &id,
                        "--out",
                    ])
                    .arg(&dir)
                    .output();
                (seed, dir, id, child)
            })
            .collect();
        for (seed, dir, id, output) in children {
            let output = output.expect("fleet runs");
            let report: serde_json::Value = std::fs::read_to_string(dir.join("report.json"))
                .ok()
                .and_then(|t| serde_json::from_str(&t).ok())
                .unwrap_or_else(|| {
                    panic!(
                        "{scenario} seed {seed}: no report: {}",
                        String::from_utf8_lossy(&output.stderr)
                    )
                });
            assert_eq!(
                report["summary"]["collisions"], 0,
                "{scenario} seed {seed}: collisions {:?}",
                report["collisions"]
            );
            assert_eq!(
                output.status.code(),
                Some(0),
                "{scenario} seed {seed}: {}\n{}",
                String::from_utf8_lossy(&output.stdout),
                String::from_utf8_lossy(&output.stderr)
            );
            assert_no_leftovers(&id);
            reports.push(report);
        }
    }
    reports
}

fn assert_planned(reports: &[serde_json::Value]) {
    for r in reports {
        let planning = &r["agents"][0]["planning"];
        assert!(
            planning["cycles"].as_u64().unwrap_or(0) > 0,
            "the agent planned: {planning}"
        );
        assert_eq!(r["agents"][0]["mode"], "planner");
    }
}

#[test]
fn clutter_is_crossed_without_collision() {
    assert_planned(&run_seeds("clutter"));
}

#[test]
fn the_slalom_is_threaded_without_collision() {
    assert_planned(&run_seeds("slalom"));
}

#[test]
fn moving_obstacles_are_avoided() {
    assert_planned(&run_seeds("moving_obstacles"));
}

#[test]
fn in_an_unknown_map_the_car_replans_as_obstacles_come_into_view() {
    let reports = run_seeds("unknown_map");
    assert_planned(&reports);
    for r in &reports {
        let planning = &r["agents"][0]["planning"];
        assert!(
            planning["replans_new_obstacles"].as_u64().unwrap_or(0) > 0,
            "seed {}: no replan caused by a new obstacle: {planning}",
            r["seed"]
        );
        let replans = r["events"]
            .as_array()
            .into_iter()
            .flatten()
            .filter(|e| e["kind"] == "replan")
            .count();
        assert!(replans > 0, "seed {}: no replan event", r["seed"]);
    }
}

#[test]
fn draw_tree_puts_the_planners_final_tree_into_paths_svg() {
    let test = "draw_tree";
    let dir = test_dir(test).join("run");
    let id = run_id(test);
    let output = Command::new(fleet_exe())
        .args([
            "run",
            "moving_obstacles",
            "--draw-tree",
            "--progress",
            "off",
            "--run-id",
            &id,
            "--out",
        ])
        .arg(&dir)
        .output()
        .expect("fleet runs");
    assert_eq!(
        output.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let tree: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("tree-1.json")).expect("the agent wrote its tree"),
    )
    .expect("tree-1.json is JSON");
    // The final tree may be down to its root once the car is parked at its goal (the tree is
    // re-rooted on the committed path); when it has edges, they are drawn and in the legend.
    let edges = tree["edges"].as_array().expect("an edges array");
    assert!(edges
        .iter()
        .all(|e| e.as_array().is_some_and(|c| c.len() == 4)));
    let svg = std::fs::read_to_string(dir.join("paths.svg")).expect("paths.svg");
    if !edges.is_empty() {
        assert!(
            svg.contains("CL-RRT tree, agent 1"),
            "the tree is in the legend"
        );
    }
    assert_no_leftovers(&id);
    // `fleet plot` redraws the paths with the tree under them (one edge, so there is one to
    // draw whatever the run's final tree held).
    std::fs::write(
        dir.join("tree-1.json"),
        r#"{"edges": [[10.0, 10.0, 20.0, 20.0]]}"#,
    )
    .expect("writable");
    let plotted = Command::new(fleet_exe())
        .arg("plot")
        .arg(&dir)
        .arg("--png")
        .output()
        .expect("fleet plots");
    let fontless = String::from_utf8_lossy(&plotted.stderr).contains("no font on this system");
    if fontless {
        // A machine without a single font: the PNG is refused, with what to install.
        assert_eq!(plotted.status.code(), Some(2), "{plotted:?}");
        assert!(String::from_utf8_lossy(&plotted.stderr).contains("fonts-dejavu-core"));
    } else {
        assert_eq!(plotted.status.code(), Some(0), "{plotted:?}");
    }
    let svg = std::fs::read_to_string(dir.join("paths.svg")).expect("paths.svg");
    assert!(
        svg.contains("CL-RRT tree, agent 1"),
        "fleet plot drew no tree"
    );
    // `--png`: each plot beside its SVG, as PNG (its size is in the header: twice the SVG's).
    let listed = String::from_utf8_lossy(&plotted.stdout);
    for name in ["paths.png", "speed.png"].iter().filter(|_| !fontless) {
        let png = std::fs::read(dir.join(name)).expect(name);
        assert!(png.starts_with(b"\x89PNG\r\n\x1a\n"), "{name} is a PNG");
        assert!(listed.contains(name), "{listed}");
    }
    let png = std::fs::read(dir.join("paths.png")).unwrap_or_else(|_| vec![0; 24]);
    let width = u32::from_be_bytes([png[16], png[17], png[18], png[19]]);
    let svg_width: u32 = svg
        .split("width=\"")
        .nth(1)
        .and_then(|w| w.split('"').next())
        .and_then(|w| w.parse().ok())
        .expect("the SVG's width");
    assert!(
        fontless || width == 2 * svg_width,
        "{width} px for {svg_width}"
    );
    // An edge of three numbers is an error that names the file, not a line left out.
    std::fs::write(
        dir.join("tree-1.json"),
        r#"{"edges": [[10.0, 10.0, 20.0]]}"#,
    )
    .expect("writable");
    let refused = Command::new(fleet_exe())
        .arg("plot")
        .arg(&dir)
        .output()
        .expect("fleet plots");
    let err = String::from_utf8_lossy(&refused.stderr);
    assert_eq!(refused.status.code(), Some(2), "{err}");
    assert!(
        err.contains("tree-1.json") && err.contains("expected an array of length 4"),
        "{err}"
    );
}
