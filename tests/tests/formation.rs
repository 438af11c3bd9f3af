//! Formations end to end (SPEC 7): the three built-in formation scenarios through the real
//! processes in lockstep, the leader and every follower planning in its own process.
//!
//! One formation run takes tens of seconds of a 2-core machine, so twenty seeds of each would
//! take most of the CI budget on their own. The suite runs seed 1 of each
//! (`FLEET_E2E_SEEDS=20` runs 20 of `formation_open`); `fleet sweep formation_open --seeds 20`
//! runs the full set with a table (docs/benchmarks.md has today's figures).

use tests::{run, seeds};

/// Runs a formation scenario with `seed`: exit 0, no collision, every agent at its goal, the
/// formation plot written; returns the report's `formation` section.
fn run_formation(scenario: &str, seed: u64) -> serde_json::Value {
    let test = format!("{scenario}-{seed}");
    let out = run(&test, scenario, &["--seed", &seed.to_string()]);
    let report = out.report();
    assert_eq!(
        report["summary"]["collisions"],
        0,
        "{test}: {:?}\n{}",
        report["collisions"],
        out.transcript()
    );
    assert_eq!(out.code(), Some(0), "{test}: {}", out.transcript());
    for a in report["agents"].as_array().expect("agents") {
        assert_eq!(a["reached_goal"], true, "{test}: {a}");
    }
    for plot in ["paths.svg", "formation.svg"] {
        let svg = std::fs::read_to_string(out.dir.join(plot)).unwrap_or_default();
        assert!(svg.contains("<svg"), "{test}: {plot} not written");
    }
    let stdout = String::from_utf8_lossy(&out.output.stdout);
    assert!(stdout.contains("formation (leader 1)"), "{stdout}");
    report["formation"].clone()
}

fn followers(formation: &serde_json::Value) -> &Vec<serde_json::Value> {
    formation["followers"].as_array().expect("followers")
}

fn figure(follower: &serde_json::Value, key: &str) -> f64 {
    follower[key]
        .as_f64()
        .unwrap_or_else(|| panic!("{key} in {follower}"))
}

#[test]
fn in_the_open_the_followers_hold_their_slots_within_a_metre() {
    for seed in 1..=seeds(1) {
        let f = run_formation("formation_open", seed);
        assert_eq!(followers(&f).len(), 2);
        for follower in followers(&f) {
            // After the first 10 s (the start, when the leader turns away from the followers'
            // line) the error stays under 1 m 95 % of the time, and the shape is whole at the
            // end, each follower parked at its final slot.
            assert!(
                figure(follower, "p95_settled") < 1.0,
                "seed {seed}: {follower}"
            );
            assert_eq!(
                follower["in_formation_at_end"], true,
                "seed {seed}: {follower}"
            );
        }
    }
}

#[test]
fn through_the_obstacle_field_the_followers_part_and_re_form() {
    let f = run_formation("formation_obstacles", 1);
    for follower in followers(&f) {
        // The posts force every follower out of its slot by more than a car width...
        assert!(figure(follower, "max_settled") > 2.0, "{follower}");
        assert!(follower["detours"].as_u64().unwrap_or(0) >= 1, "{follower}");
        // ...and each comes back: in formation at the end, parked at its final slot.
        assert_eq!(follower["in_formation_at_end"], true, "{follower}");
    }
}

#[test]
fn a_column_of_five_threads_the_slalom() {
    let f = run_formation("formation_line", 1);
    assert_eq!(followers(&f).len(), 4);
}
