//! `fleet bench planner [SCENARIO ...] [--seeds N] [--json]`: CL-RRT alone, one core, no bus.
//!
//! For each scenario (any file or built-in) it plans from the first agent's start to its goal
//! with every obstacle known, once per seed ([`agent::planner::bench_first_solution`]), and
//! prints the success rate, the time to the first feasible path to the goal region (median,
//! p90), that path's length and duration, closed-loop steps simulated and checked per second,
//! footprint probes off the closed loop per second (the straight-line tests that choose which
//! node to extend; not counted as checked steps), and extensions per second. Targets (issue 4, this 2-core machine): >= 3 million checked steps
//! per second on `clutter`; median time to a first path under 10 ms on `clutter`, under 40 ms on
//! `slalom`. Build with `--release` for meaningful numbers.

use agent::planner::{bench_first_solution, BenchSample};
use anyhow::Context;

/// One scenario's row.
#[derive(Debug, Clone, serde::Serialize)]
pub struct PlannerRow {
    /// Scenario name.
    pub scenario: String,
    /// Seeds run.
    pub seeds: u64,
    /// Share of seeds that found a path to the goal.
    pub success_rate: f64,
    /// Median time to the first path, ms (successful seeds).
    pub median_ms: f64,
    /// 90th percentile, ms.
    pub p90_ms: f64,
    /// Median length of the first path, m.
    pub length_m: f64,
    /// Median duration of the first path, s.
    pub duration_s: f64,
    /// Closed-loop steps simulated per second of planning.
    pub steps_simulated_per_s: f64,
    /// Closed-loop states checked per second of planning.
    pub steps_checked_per_s: f64,
    /// Footprint tests off the closed loop (line probes) per second of planning.
    pub probes_per_s: f64,
    /// Extensions per second of planning.
    pub extensions_per_s: f64,
    /// Closed-loop states checked, all seeds together (with `planning_s`, the rate's parts: an
    /// instruction count divided by this is the cost of a step).
    pub steps_checked: u64,
    /// Wall-clock time of planning, all seeds together, s.
    pub planning_s: f64,
}

fn quantile(mut v: Vec<f64>, q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

fn row(name: &str, samples: &[BenchSample]) -> PlannerRow {
    let ok: Vec<&BenchSample> = samples.iter().filter(|s| s.success).collect();
    let secs: f64 = samples
        .iter()
        .map(|s| s.elapsed.as_secs_f64())
        .sum::<f64>()
        .max(1e-12);
    let times: Vec<f64> = ok
        .iter()
        .map(|s| s.time_to_first_solution.as_secs_f64() * 1e3)
        .collect();
    PlannerRow {
        scenario: name.to_string(),
        seeds: samples.len() as u64,
        success_rate: ok.len() as f64 / samples.len().max(1) as f64,
        median_ms: quantile(times.clone(), 0.5),
        p90_ms: quantile(times, 0.9),
        length_m: quantile(ok.iter().map(|s| s.length).collect(), 0.5),
        duration_s: quantile(ok.iter().map(|s| s.duration).collect(), 0.5),
        steps_simulated_per_s: samples
            .iter()
            .map(|s| s.steps_simulated as f64)
            .sum::<f64>()
            / secs,
        steps_checked_per_s: samples.iter().map(|s| s.steps_checked as f64).sum::<f64>() / secs,
        probes_per_s: samples.iter().map(|s| s.probes as f64).sum::<f64>() / secs,
        extensions_per_s: samples.iter().map(|s| s.extensions as f64).sum::<f64>() / secs,
        steps_checked: samples.iter().map(|s| s.steps_checked).sum(),
        planning_s: secs,
    }
}

/// Runs the planner benchmark on `scenarios` (default: clutter, slalom, moving_obstacles).
pub fn planner(scenarios: &[String], seeds: u64, json: bool) -> anyhow::Result<()> {
    let names: Vec<String> = if scenarios.is_empty() {
        ["clutter", "slalom", "moving_obstacles"]
            .iter()
            .map(|s| s.to_string())
            .collect()
    } else {
        scenarios.to_vec()
    };
    let mut rows = Vec::new();
    for name in &names {
        let scenario = scenarios::load_named(name)?;
        let agent = scenario
            .agents
            .first()
            .context("the scenario has no agent")?
            .id;
        let samples: Vec<BenchSample> = (1..=seeds)
            .map(|seed| bench_first_solution(&scenario, agent, seed, 200))
            .collect();
        rows.push(row(&scenario.name, &samples));
    }
    if json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
        return Ok(());
    }
    println!("fleet bench planner ({seeds} seeds; one core, no bus, whole map known)");
    println!(
        "{:<18} {:>7} {:>11} {:>9} {:>8} {:>7} {:>14} {:>14} {:>12} {:>10}",
        "scenario",
        "success",
        "median [ms]",
        "p90 [ms]",
        "len [m]",
        "dur [s]",
        "sim steps/s",
        "checked/s",
        "probes/s",
        "ext/s"
    );
    for r in &rows {
        println!(
            "{:<18} {:>6.0}% {:>11.2} {:>9.2} {:>8.1} {:>7.1} {:>14.0} {:>14.0} {:>12.0} {:>10.0}",
            r.scenario,
            r.success_rate * 100.0,
            r.median_ms,
            r.p90_ms,
            r.length_m,
            r.duration_s,
            r.steps_simulated_per_s,
            r.steps_checked_per_s,
            r.probes_per_s,
            r.extensions_per_s
        );
    }
    println!("targets: >= 3e6 checked steps/s on clutter; median first path < 10 ms on clutter, < 40 ms on slalom");
    Ok(())
}
