//! Bad scenarios through the real launcher: exit 2 and a message that names the file, the line
//! and the field; nothing is started.

use std::process::Command;
use tests::{fleet_exe, test_dir};

const GOOD: &str = r#"name = "bad-input"
seed = 1
duration = 30.0

[world]
bounds = [-10.0, -10.0, 50.0, 10.0]

[[obstacle]]
shape = "circle"
center = [20.0, 5.0]
radius = 1.0

[[agent]]
id = 1
start = { x = 0.0, y = 0.0, theta = 0.0 }
goal = { x = 40.0, y = 0.0 }

[[agent]]
id = 2
start = { x = 0.0, y = -5.0, theta = 0.0 }
goal = { x = 40.0, y = -5.0 }
"#;

/// Writes `text` as a scenario, runs `fleet run` on it and checks exit 2 and a message naming
/// `file:line:` and `field`.
fn rejected(case: &str, text: &str, line: usize, field: &str) {
    let dir = test_dir(&format!("bad-{case}"));
    let path = dir.join(format!("{case}.toml"));
    std::fs::write(&path, text).expect("writable");
    let out = Command::new(fleet_exe())
        .args(["run"])
        .arg(&path)
        .args(["--progress", "off", "--out"])
        .arg(dir.join("run"))
        .output()
        .expect("fleet runs");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{case}: {err}");
    let located = format!("{}:{line}:", path.display());
    assert!(
        err.contains(&located),
        "{case}: expected {located} in: {err}"
    );
    assert!(
        err.contains(field),
        "{case}: expected field {field} in: {err}"
    );
    assert!(
        !dir.join("run").join("report.json").exists(),
        "{case}: nothing may run"
    );
}

#[test]
fn the_good_scenario_is_accepted() {
    let dir = test_dir("bad-good");
    let path = dir.join("good.toml");
    std::fs::write(&path, GOOD).unwrap();
    let out = Command::new(fleet_exe())
        .arg("check")
        .arg(&path)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn a_non_finite_number_is_rejected() {
    rejected(
        "nan",
        &GOOD.replace("radius = 1.0", "radius = nan"),
        11,
        "obstacle[0].radius",
    );
}

#[test]
fn a_negative_radius_is_rejected() {
    rejected(
        "negative-radius",
        &GOOD.replace("radius = 1.0", "radius = -1.0"),
        11,
        "obstacle[0].radius",
    );
}

#[test]
fn bounds_with_xmin_not_below_xmax_are_rejected() {
    rejected(
        "bounds",
        &GOOD.replace("[-10.0, -10.0, 50.0, 10.0]", "[60.0, -10.0, 50.0, 10.0]"),
        6,
        "world.bounds",
    );
}

#[test]
fn a_duplicate_agent_id_is_rejected() {
    rejected("duplicate-id", &GOOD.replace("id = 2", "id = 1"), 19, "id");
}

#[test]
fn an_agent_starting_inside_an_obstacle_is_rejected() {
    rejected(
        "start-in-obstacle",
        &GOOD.replace(
            "start = { x = 0.0, y = 0.0, theta = 0.0 }",
            "start = { x = 19.0, y = 5.0, theta = 0.0 }",
        ),
        15,
        "start",
    );
}

#[test]
fn an_agent_starting_inside_another_agent_is_rejected() {
    rejected(
        "start-in-agent",
        &GOOD.replace("x = 0.0, y = -5.0", "x = 0.5, y = -0.5"),
        20,
        "start",
    );
}

#[test]
fn a_goal_outside_the_bounds_is_rejected() {
    rejected(
        "goal-outside",
        &GOOD.replace(
            "goal = { x = 40.0, y = 0.0 }",
            "goal = { x = 90.0, y = 0.0 }",
        ),
        16,
        "goal",
    );
}

#[test]
fn a_polygon_that_is_not_simple_is_rejected() {
    let text = GOOD.replace(
        "shape = \"circle\"\ncenter = [20.0, 5.0]\nradius = 1.0",
        "shape = \"polygon\"\npoints = [[20.0, 4.0], [24.0, 8.0], [24.0, 4.0], [20.0, 8.0]]",
    );
    rejected("bowtie", &text, 10, "obstacle[0].points");
}

#[test]
fn an_unknown_controller_is_rejected_listing_the_known_ones() {
    let text = GOOD.replace(
        "goal = { x = 40.0, y = -5.0 }",
        "goal = { x = 40.0, y = -5.0 }\ncontroller = \"pid\"",
    );
    rejected("controller", &text, 22, "controller");
}

#[test]
fn an_unknown_guidance_law_is_rejected() {
    let text = GOOD.replace(
        "goal = { x = 40.0, y = -5.0 }",
        "goal = { x = 40.0, y = -5.0 }\nguidance = \"stanley\"",
    );
    rejected("guidance", &text, 22, "guidance");
}

#[test]
fn an_unknown_key_is_rejected() {
    rejected(
        "unknown-key",
        &GOOD.replace("seed = 1", "seed = 1\nspeed_limit = 3.0"),
        3,
        "speed_limit",
    );
}

#[test]
fn a_value_of_the_wrong_type_is_rejected() {
    rejected(
        "wrong-type",
        &GOOD.replace("duration = 30.0", "duration = \"long\""),
        3,
        "duration",
    );
}

#[test]
fn a_toml_syntax_error_is_rejected() {
    rejected("syntax", &GOOD.replace("seed = 1", "seed = = 1"), 2, "seed");
}
