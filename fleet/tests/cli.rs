//! The `fleet` command line itself: listing, checking, and refusing bad input with exit 2.

use std::process::Command;

fn fleet(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_fleet"))
        .args(args)
        .output()
        .expect("fleet runs")
}

#[test]
fn list_names_every_built_in_scenario() {
    let out = fleet(&["list"]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    for name in scenarios::builtin_names() {
        assert!(
            text.lines().any(|l| l == name),
            "{name} missing from {text}"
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
    let out = fleet(&["run", "no_such_scenario", "--progress", "off"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("no_such_scenario") && err.contains("four_routes"),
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
