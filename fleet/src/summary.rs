//! The summary table printed at the end of a run, from `report.json`.

use serde_json::Value;
use std::fmt::Write;

fn num(v: &Value, digits: usize) -> String {
    match v.as_f64() {
        // A value that rounds to zero is printed without a sign ("0.00", not "-0.00").
        Some(x) => format!(
            "{:.digits$}",
            if x.abs() < 0.5 * 10f64.powi(-(digits as i32)) {
                0.0
            } else {
                x
            }
        ),
        None => "-".to_string(),
    }
}

/// The table: one line per agent, then the run's figures (the paper's Tables 5 and 6).
pub fn render(report: &Value) -> String {
    let mut s = String::new();
    let summary = &report["summary"];
    let _ = writeln!(
        s,
        "run {} (seed {}, {} clock, {} world): {:.2} s simulated in {:.2} s",
        report["scenario"].as_str().unwrap_or("?"),
        report["seed"],
        report["clock"].as_str().unwrap_or("?"),
        report["world"].as_str().unwrap_or("?"),
        report["sim_time"].as_f64().unwrap_or(0.0),
        report["wall_time"].as_f64().unwrap_or(0.0),
    );
    let _ = writeln!(
        s,
        "{:>5} {:>4} {:<8} {:>7} {:>9} {:>9} {:>7} {:>6} {:>8} {:>5}",
        "agent",
        "prio",
        "mode",
        "reached",
        "time [s]",
        "path [m]",
        "e-stops",
        "yields",
        "warnings",
        "dead"
    );
    for a in report["agents"].as_array().into_iter().flatten() {
        let _ = writeln!(
            s,
            "{:>5} {:>4} {:<8} {:>7} {:>9} {:>9} {:>7} {:>6} {:>8} {:>5}",
            a["id"].to_string(),
            a["priority"].to_string(),
            a["mode"].as_str().unwrap_or("?"),
            if a["reached_goal"].as_bool() == Some(true) {
                "yes"
            } else {
                "NO"
            },
            num(&a["time_to_goal"], 2),
            num(&a["path_length"], 2),
            a["emergency_stops"].to_string(),
            a["yields"].to_string(),
            a["warnings"].to_string(),
            if a["dead"].as_bool() == Some(true) {
                "DEAD"
            } else {
                ""
            },
        );
    }
    let sep = &report["min_separation"];
    let separation = if sep.is_null() {
        "-".to_string()
    } else {
        format!(
            "{} m (agents {} and {}, t = {} s)",
            num(&sep["distance"], 2),
            sep["agent"],
            sep["other"]["id"],
            num(&sep["time"], 2)
        )
    };
    let _ = writeln!(
        s,
        "{}: at goal {}/{}; makespan {} s; sum of travel times {}; collisions {}; emergency stops {}; warnings {}; yields {}; stuck {}",
        if report["complete"].as_bool() == Some(false) {
            // Stopped before its end (Ctrl-C, a killed sweep): not a verdict on the planners.
            "INCOMPLETE (stopped early; figures so far)"
        } else if summary["success"].as_bool() == Some(true) {
            "success"
        } else {
            "FAILED"
        },
        summary["agents_at_goal"],
        summary["agents"],
        num(&summary["makespan"], 2),
        // Over the cars that arrived (none arrived: no sum, as no makespan); say so when that
        // is not all of them, or the sum reads as the run's.
        match (summary["agents_at_goal"].as_u64(), summary["agents"].as_u64()) {
            (Some(at), Some(all)) if at > 0 && at < all => format!(
                "{} s (the {at} that arrived)",
                num(&summary["sum_of_travel_times"], 2)
            ),
            _ => format!("{} s", num(&summary["sum_of_travel_times"], 2)),
        },
        summary["collisions"],
        summary["emergency_stops"],
        summary["warnings"],
        summary["yields"],
        // Cars frozen 10 s or more at a time (absent from reports that predate it).
        summary["stuck_agents"].as_u64().unwrap_or(0),
    );
    let _ = writeln!(s, "minimum separation: {separation}");
    // Only where the clearance was breached: most runs never come inside it.
    if let Some(approaches) = report["approaches"].as_array().filter(|a| !a.is_empty()) {
        let closest = approaches
            .iter()
            .filter_map(|a| a["distance"].as_f64())
            .fold(f64::INFINITY, f64::min);
        let _ = writeln!(
            s,
            "inside the planner's clearance of {} m: {} approaches to obstacles or walls, closest {:.1} mm",
            num(&report["clearance"], 2),
            approaches.len(),
            1000.0 * closest
        );
    }
    // Printed in millimetres: at the default (exact) prediction it is 0, and the interesting
    // values (a coarser prediction step, a real robot) are small.
    match report["max_tracking_error"]["distance"].as_f64() {
        Some(d) if d > 0.0 && d < 0.05e-3 => {
            let tracking = &report["max_tracking_error"];
            let _ = writeln!(
                s,
                "largest tracking error: under 0.05 mm, rounding only (agent {}, t = {} s: every car on its published trajectory)",
                tracking["agent"],
                num(&tracking["time"], 2)
            );
        }
        Some(d) if d > 0.0 => {
            let tracking = &report["max_tracking_error"];
            let _ = writeln!(
                s,
                "largest tracking error: {:.1} mm (agent {}, t = {} s: the car against its own published trajectory)",
                d * 1000.0,
                tracking["agent"],
                num(&tracking["time"], 2)
            );
        }
        Some(_) => {
            let _ = writeln!(
                s,
                "largest tracking error: 0 mm (every car exactly on its published trajectory)"
            );
        }
        None => {}
    }
    // Only when the bus lost something: then the figures above miss what it carried.
    let lost: Vec<String> = report["agents"]
        .as_array()
        .into_iter()
        .flatten()
        .filter_map(|a| {
            let n = a["messages_lost"].as_u64().filter(|n| *n > 0)?;
            Some(format!("agent {} {n}", a["id"]))
        })
        .collect();
    if !lost.is_empty() {
        let _ = writeln!(
            s,
            "MESSAGES LOST on the bus (the figures above miss what they carried; see the logs): {}",
            lost.join(", ")
        );
    }
    if let Some(line) = planning_line(report) {
        let _ = writeln!(s, "{line}");
    }
    if let Some(line) = realtime_line(report) {
        let _ = writeln!(s, "{line}");
    }
    for c in report["collisions"].as_array().into_iter().flatten() {
        let other = &c["other"];
        let _ = writeln!(
            s,
            "  collision at t = {} s (tick {}): agent {} with {}{} at ({}, {})",
            num(&c["time"], 2),
            c["tick"],
            c["agent"],
            other["kind"].as_str().unwrap_or("?"),
            if other["id"].is_null() {
                String::new()
            } else {
                format!(" {}", other["id"])
            },
            num(&c["x"], 2),
            num(&c["y"], 2),
        );
    }
    for e in report["emergency_stops"].as_array().into_iter().flatten() {
        let _ = writeln!(
            s,
            "  emergency stop at t = {} s: agent {} at ({}, {}), {} m/s{}, stops at ({}, {}): {} ({})",
            num(&e["time"], 2),
            e["agent"],
            num(&e["x"], 2),
            num(&e["y"], 2),
            num(&e["v"], 2),
            if e["other"].is_null() {
                String::new()
            } else {
                format!(", for agent {}", e["other"])
            },
            num(&e["values"][0], 2),
            num(&e["values"][1], 2),
            e["text"].as_str().unwrap_or(""),
            e["reason"].as_str().unwrap_or("?"),
        );
    }
    for a in report["agents"].as_array().into_iter().flatten() {
        let planning = &a["planning"];
        let cycles = planning["cycles"].as_u64().unwrap_or(0);
        // Not for an agent that died or a run stopped early: their planners were cut short.
        let cut_short =
            a["dead"].as_bool() == Some(true) || report["complete"].as_bool() == Some(false);
        if !cut_short
            && a["reached_goal"].as_bool() != Some(true)
            && cycles > 0
            && planning["cycles_without_goal_path"].as_u64() == Some(cycles)
        {
            // A goal the planner never reached in its tree: walled off, or too far for the run.
            let _ = writeln!(
                s,
                "  agent {} found no path to its goal in any of its {cycles} planning cycles",
                a["id"]
            );
        }
    }
    for e in report["warnings"].as_array().into_iter().flatten() {
        if e["kind"].as_str() != Some("collision_warning") {
            continue;
        }
        let _ = writeln!(
            s,
            "  collision warning at t = {} s: agent {} and agent {}, predicted separation {} m",
            num(&e["time"], 2),
            e["agent"],
            e["other"],
            num(&e["values"][0], 2),
        );
    }
    if let Some(f) = report["formation"].as_object() {
        let _ = writeln!(s, "formation (leader {}): error from slot, m", f["leader"]);
        for x in f["followers"].as_array().into_iter().flatten() {
            let _ = writeln!(
                s,
                "  follower {}: mean {}, p95 {}, max {}; after 10 s p95 {}; detours {}, longest re-form {} s; in formation at the end: {}",
                x["id"],
                num(&x["mean"], 2),
                num(&x["p95"], 2),
                num(&x["max"], 2),
                num(&x["p95_settled"], 2),
                x["detours"],
                num(&x["longest_reform_time"], 2),
                match x["in_formation_at_end"].as_bool() {
                    Some(true) => "yes",
                    Some(false) => "NO",
                    None => "-",
                },
            );
        }
    }
    if let Some(dead) = report["dead_agents"].as_array().filter(|d| !d.is_empty()) {
        let ids: Vec<String> = dead.iter().map(|d| d.to_string()).collect();
        let why = if report["world"].as_str() == Some("external") {
            "robots whose state stopped arriving"
        } else {
            "the world brakes a dead agent's car to rest"
        };
        let _ = writeln!(s, "dead agents ({why}): {}", ids.join(", "));
    }
    s
}

/// One line over the planning agents' `planning` figures (none: no agent plans): the worst
/// agent's figure where one matters, the sum where a count does. Cycle times are wall clock.
fn planning_line(report: &Value) -> Option<String> {
    let planners: Vec<(&Value, &Value)> = report["agents"]
        .as_array()?
        .iter()
        .filter(|a| a["planning"].is_object())
        .map(|a| (&a["id"], &a["planning"]))
        .collect();
    if planners.is_empty() {
        return None;
    }
    let worst = |key: &str| {
        planners
            .iter()
            .filter_map(|(id, p)| Some((p[key].as_f64()?, *id)))
            .max_by(|a, b| a.0.total_cmp(&b.0))
    };
    let sum = |key: &str| {
        planners
            .iter()
            .filter_map(|(_, p)| p[key].as_u64())
            .sum::<u64>()
    };
    let (p99, p99_agent) = worst("p99_cycle_ms")?;
    let (tree, tree_agent) = worst("max_tree_size")?;
    let cycles = sum("cycles");
    let mean_ms = planners
        .iter()
        .filter_map(|(_, p)| Some(p["mean_cycle_ms"].as_f64()? * p["cycles"].as_f64()?))
        .sum::<f64>()
        / cycles.max(1) as f64;
    Some(format!(
        "planning: {} ({cycles} cycles): mean cycle {mean_ms:.1} ms, worst p99 {p99:.1} ms \
         (agent {p99_agent}); largest tree {tree:.0} nodes (agent {tree_agent}); {} extensions; \
         replans for new obstacles {}; cycles with no plan {}",
        crate::table::count_of(planners.len() as u64, "planning agent"),
        sum("extensions"),
        sum("replans_new_obstacles"),
        sum("failed_cycles"),
    ))
}

/// One line of the real-time figures (none in lockstep): how soon the commands answered the
/// states (the world's `realtime` section) and what the planners dropped or passed over.
fn realtime_line(report: &Value) -> Option<String> {
    let rt = report["realtime"].as_object()?;
    let lat = &rt["latency_ms"];
    let sum = |key: &str| {
        report["agents"]
            .as_array()
            .into_iter()
            .flatten()
            .filter_map(|a| a["planning"][key].as_u64())
            .sum::<u64>()
    };
    Some(format!(
        "real time: state to command p50 {:.2} ms, p99 {:.2} ms, max {:.2} ms; {} states, {} \
         answered late, {} unanswered; planning cycles dropped as late {}, planning ticks \
         passed over {}",
        lat["p50"].as_f64().unwrap_or(0.0),
        lat["p99"].as_f64().unwrap_or(0.0),
        lat["max"].as_f64().unwrap_or(0.0),
        rt["states"].as_u64().unwrap_or(0),
        rt["late"].as_u64().unwrap_or(0),
        rt["unanswered"].as_u64().unwrap_or(0),
        sum("late_cycles"),
        sum("skipped_ticks"),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_real_time_run_says_how_soon_its_commands_came() {
        let r = serde_json::json!({
            "realtime": {"states": 100, "late": 2, "unanswered": 1,
                         "latency_ms": {"p50": 0.2, "p99": 1.5, "max": 3.25}},
            "agents": [{"planning": {"late_cycles": 1, "skipped_ticks": 3}},
                       {"planning": {"late_cycles": 2, "skipped_ticks": 0}}]
        });
        let line = realtime_line(&r).expect("a real-time run");
        assert!(
            line.contains("p50 0.20 ms, p99 1.50 ms, max 3.25 ms"),
            "{line}"
        );
        assert!(
            line.contains("100 states, 2 answered late, 1 unanswered"),
            "{line}"
        );
        assert!(
            line.contains("dropped as late 3, planning ticks passed over 3"),
            "{line}"
        );
        assert_eq!(realtime_line(&serde_json::json!({"agents": []})), None);
    }

    #[test]
    fn a_value_that_rounds_to_zero_has_no_sign() {
        assert_eq!(num(&serde_json::json!(-0.0), 2), "0.00");
        assert_eq!(num(&serde_json::json!(-0.001), 2), "0.00");
        assert_eq!(num(&serde_json::json!(-0.006), 2), "-0.01");
        assert_eq!(num(&serde_json::json!(1.234), 2), "1.23");
        assert_eq!(num(&serde_json::Value::Null, 2), "-");
    }

    fn report(complete: bool, at_goal: u64, tracking: f64) -> Value {
        serde_json::json!({
            "scenario": "s", "seed": 1, "clock": "lockstep", "world": "sim",
            "sim_time": 10.0, "wall_time": 1.0, "complete": complete,
            "agents": [],
            "summary": {
                "success": false, "agents_at_goal": at_goal, "agents": 1,
                "makespan": null, "sum_of_travel_times": null, "collisions": 0,
                "emergency_stops": 0, "warnings": 0, "yields": 0
            },
            "min_separation": null,
            "max_tracking_error": {"distance": tracking, "agent": 1, "time": 2.0},
        })
    }

    #[test]
    fn a_follower_line_says_whether_it_ended_in_formation() {
        let mut r = report(true, 1, 0.0);
        r["formation"] = serde_json::json!({"leader": 1, "followers": [
            {"id": 2, "mean": 0.2, "p95": 0.5, "max": 0.9, "p95_settled": 0.4, "detours": 0,
             "longest_reform_time": 0.0, "in_formation_at_end": true},
            {"id": 3, "mean": 0.2, "p95": 0.5, "max": 3.0, "p95_settled": 0.4, "detours": 1,
             "longest_reform_time": 4.0, "in_formation_at_end": false},
        ]});
        let text = render(&r);
        assert!(text.contains("in formation at the end: yes"), "{text}");
        assert!(text.contains("in formation at the end: NO"), "{text}");
    }

    #[test]
    fn approaches_inside_the_clearance_and_stuck_cars_are_counted() {
        let text = render(&report(true, 1, 0.0));
        assert!(!text.contains("inside the planner's clearance"), "{text}");
        assert!(text.contains("; stuck 0"), "{text}");
        let mut r = report(true, 1, 0.0);
        r["clearance"] = serde_json::json!(0.1);
        r["summary"]["stuck_agents"] = serde_json::json!(2);
        r["approaches"] = serde_json::json!([
            {"tick": 3, "time": 0.12, "agent": 1, "other": {"kind": "wall"}, "distance": 0.061,
             "closest_at": 0.2},
            {"tick": 9, "time": 0.36, "agent": 1, "other": {"kind": "obstacle", "id": 0},
             "distance": 0.0423, "closest_at": 0.4},
        ]);
        let text = render(&r);
        assert!(
            text.contains(
                "inside the planner's clearance of 0.10 m: 2 approaches to obstacles or walls, \
                 closest 42.3 mm"
            ),
            "{text}"
        );
        assert!(text.contains("; stuck 2"), "{text}");
    }

    #[test]
    fn messages_lost_on_the_bus_are_named_by_agent_and_only_then() {
        let mut r = report(true, 1, 0.0);
        assert!(!render(&r).contains("LOST"));
        r["agents"] = serde_json::json!([
            {"id": 1, "messages_lost": 0},
            {"id": 2, "messages_lost": 9},
        ]);
        let text = render(&r);
        assert!(text.contains("MESSAGES LOST on the bus"), "{text}");
        assert!(text.contains(": agent 2 9\n"), "{text}");
    }

    #[test]
    fn a_run_stopped_early_says_so_rather_than_failed() {
        let text = render(&report(false, 0, 0.0));
        assert!(text.contains("INCOMPLETE (stopped early"), "{text}");
        assert!(!text.contains("FAILED"), "{text}");
        let text = render(&report(true, 0, 0.0));
        assert!(text.contains("FAILED: at goal 0/1"), "{text}");
    }

    #[test]
    fn no_arrival_has_no_sum_of_travel_times_and_rounding_is_not_a_tracking_error() {
        let text = render(&report(true, 0, 4e-15));
        assert!(
            text.contains("makespan - s; sum of travel times - s"),
            "{text}"
        );
        assert!(text.contains("under 0.05 mm, rounding only"), "{text}");
        let text = render(&report(true, 0, 0.0284));
        assert!(text.contains("largest tracking error: 28.4 mm"), "{text}");
    }

    #[test]
    fn the_planning_agents_figures_are_summed_up_in_one_line() {
        let mut r = report(true, 1, 0.0);
        let agent = |id: u32, cycles: u64, mean: f64, p99: f64, tree: u64| {
            serde_json::json!({"id": id, "reached_goal": true, "planning": {
                "cycles": cycles, "mean_cycle_ms": mean, "p99_cycle_ms": p99,
                "extensions": 200 * cycles, "max_tree_size": tree, "replans_new_obstacles": 1,
                "failed_cycles": 0, "cycles_without_goal_path": 3}})
        };
        r["agents"] = serde_json::json!([
            agent(1, 100, 40.0, 60.0, 9000),
            agent(2, 300, 20.0, 90.0, 5000),
            {"id": 3, "reached_goal": true, "planning": null},
        ]);
        let text = render(&r);
        assert!(
            text.contains(
                "planning: 2 planning agents (400 cycles): mean cycle 25.0 ms, worst p99 90.0 ms \
                 (agent 2); largest tree 9000 nodes (agent 1); 80000 extensions; replans for new \
                 obstacles 2; cycles with no plan 0"
            ),
            "{text}"
        );
        // A run of route followers only has no such line.
        r["agents"] = serde_json::json!([{"id": 3, "reached_goal": true, "planning": null}]);
        assert!(!render(&r).contains("planning:"));
    }

    #[test]
    fn an_agent_that_never_had_a_path_to_its_goal_is_named() {
        let mut r = report(true, 0, 0.0);
        let agent = |id: u32, reached: bool, short: u64| {
            serde_json::json!({"id": id, "priority": id, "mode": "planner",
                "reached_goal": reached, "planning": {"cycles": 600,
                "cycles_without_goal_path": short}})
        };
        r["agents"] = serde_json::json!([agent(1, false, 600), agent(2, false, 12)]);
        let text = render(&r);
        assert!(
            text.contains("agent 1 found no path to its goal in any of its 600 planning cycles"),
            "{text}"
        );
        // One that had a path and lost it (or ran out of time) is not.
        assert!(!text.contains("agent 2 found"), "{text}");
        // Nor one that died (killed), nor any in a run stopped early.
        r["agents"][0]["dead"] = true.into();
        assert!(!render(&r).contains("found no path"), "{}", render(&r));
        r["agents"][0]["dead"] = false.into();
        r["complete"] = false.into();
        assert!(!render(&r).contains("found no path"), "{}", render(&r));
    }

    #[test]
    fn dead_agents_of_an_external_world_are_silent_robots() {
        let mut r = report(true, 0, 0.0);
        r["dead_agents"] = serde_json::json!([1]);
        assert!(render(&r).contains("dead agents (the world brakes"));
        r["world"] = "external".into();
        let text = render(&r);
        assert!(
            text.contains("dead agents (robots whose state stopped arriving): 1"),
            "{text}"
        );
    }

    #[test]
    fn a_sum_over_some_of_the_agents_says_over_which() {
        let mut r = report(true, 3, 0.0);
        r["summary"]["agents"] = 4.into();
        r["summary"]["sum_of_travel_times"] = 62.4.into();
        let text = render(&r);
        assert!(
            text.contains("sum of travel times 62.40 s (the 3 that arrived);"),
            "{text}"
        );
        r["summary"]["agents_at_goal"] = 4.into();
        let text = render(&r);
        assert!(text.contains("sum of travel times 62.40 s;"), "{text}");
    }
}
