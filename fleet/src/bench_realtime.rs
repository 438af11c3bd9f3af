//! `fleet bench realtime`: real-time runs of generated scenarios with the simulated world, one
//! per agent count, and what a robot would feel of them.
//!
//! Per count: how soon each state got its command (the world times it: median, 99th
//! percentile, largest), the share of states no command answered and of commands that came
//! after the next state, the planning cycles that missed their tick (dropped as late, or passed
//! over because the cycle before was still running), extensions per cycle, the largest
//! tracking error, collisions and cars home. Everything shares this machine's cores: the world,
//! the monitor and every agent. Targets (issue 29): state-to-command p99 under 2 ms at 8 agents
//! and under 5 ms at 16, no state without a command and no missed tick at any count. Nothing
//! here asserts on time.

use crate::launcher::{fresh_run_id, launch, LaunchOptions};
use anyhow::Context;
use scenarios::generate::{generate, GenerateOptions};
use serde::Serialize;
use serde_json::Value;
use std::fmt::Write as _;
use std::path::PathBuf;

/// Disc obstacles in each generated scenario (as `fleet sweep --agents N` has by default).
const OBSTACLES: u32 = 10;

/// One agent count's figures.
#[derive(Debug, Clone, Serialize)]
pub struct RealtimeRow {
    /// Agents.
    pub agents: u32,
    /// The generated scenario's seed.
    pub seed: u64,
    /// Simulated seconds the run lasted.
    pub sim_time: f64,
    /// States the world published to driven cars.
    pub states: u64,
    /// State-to-command latency, ms.
    pub p50_ms: f64,
    /// 99th percentile, ms.
    pub p99_ms: f64,
    /// Largest, ms.
    pub max_ms: f64,
    /// Share of states no command answered.
    pub unanswered_share: f64,
    /// Share of states whose command came after the next state.
    pub late_share: f64,
    /// Planning cycles whose plan came after its start (dropped).
    pub late_cycles: u64,
    /// Planning ticks passed over because a cycle was still running.
    pub skipped_ticks: u64,
    /// Planning cycles, all agents.
    pub cycles: u64,
    /// Mean extensions per planning cycle.
    pub extensions_per_cycle: f64,
    /// Largest distance of a car from its own published trajectory, m.
    pub max_tracking_error: Option<f64>,
    /// Collisions.
    pub collisions: u64,
    /// Cars at their goal.
    pub at_goal: u64,
    /// The run directory.
    pub dir: PathBuf,
}

/// Runs the benchmark and prints its table (or JSON).
pub fn realtime(
    agents: &[u32],
    seconds: f64,
    seed: u64,
    json: bool,
    out: Option<PathBuf>,
) -> anyhow::Result<Vec<RealtimeRow>> {
    anyhow::ensure!(
        !agents.is_empty() && agents.iter().all(|n| (1..=64).contains(n)),
        "--agents takes counts from 1 to 64, got {agents:?}"
    );
    anyhow::ensure!(
        seconds.is_finite() && (1.0..=3600.0).contains(&seconds),
        "--seconds must be between 1 and 3600, got {seconds}"
    );
    let out = out.unwrap_or_else(|| {
        std::env::temp_dir().join(format!("fleet-bench-realtime-{}", fresh_run_id()))
    });
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let mut rows = Vec::new();
    for &n in agents {
        eprintln!("fleet bench realtime: {n} agents, {seconds} s of real time ...");
        let text = generate(&GenerateOptions {
            agents: n,
            obstacles: OBSTACLES,
            seed,
            size: None,
            duration: Some(seconds),
        })?;
        let path = out.join(format!("generated-{n}.toml"));
        std::fs::write(&path, &text).with_context(|| format!("writing {}", path.display()))?;
        let scenario = scenarios::load(&path)?;
        let dir = out.join(format!("agents-{n}"));
        let mut options = LaunchOptions::quiet_lockstep(scenario, dir.clone());
        options.clock = ipc_types::ClockMode::Realtime;
        let result = launch(&options)?;
        anyhow::ensure!(!result.interrupted, "interrupted");
        let report = result
            .report
            .with_context(|| format!("{n} agents: no report in {}", dir.display()))?;
        rows.push(row(n, seed, &report, dir)?);
    }
    let text = if json {
        format!("{}\n", serde_json::to_string_pretty(&rows)?)
    } else {
        render(&rows)
    };
    crate::table::emit(&text)?;
    Ok(rows)
}

/// The figures of one run's report.
fn row(agents: u32, seed: u64, report: &Value, dir: PathBuf) -> anyhow::Result<RealtimeRow> {
    let rt = report["realtime"]
        .as_object()
        .context("the report has no real-time figures (the world wrote none)")?;
    let u = |v: &Value| v.as_u64().unwrap_or(0);
    let states = u(&rt["states"]);
    let share = |key: &str| u(&rt[key]) as f64 / states.max(1) as f64;
    let planning: Vec<&Value> = report["agents"]
        .as_array()
        .into_iter()
        .flatten()
        .map(|a| &a["planning"])
        .filter(|p| p.is_object())
        .collect();
    let sum = |key: &str| planning.iter().map(|p| u(&p[key])).sum::<u64>();
    let cycles = sum("cycles");
    Ok(RealtimeRow {
        agents,
        seed,
        sim_time: report["sim_time"].as_f64().unwrap_or(0.0),
        states,
        p50_ms: rt["latency_ms"]["p50"].as_f64().unwrap_or(0.0),
        p99_ms: rt["latency_ms"]["p99"].as_f64().unwrap_or(0.0),
        max_ms: rt["latency_ms"]["max"].as_f64().unwrap_or(0.0),
        unanswered_share: share("unanswered"),
        late_share: share("late"),
        late_cycles: sum("late_cycles"),
        skipped_ticks: sum("skipped_ticks"),
        cycles,
        extensions_per_cycle: sum("extensions") as f64 / cycles.max(1) as f64,
        max_tracking_error: report["max_tracking_error"]["distance"].as_f64(),
        collisions: u(&report["summary"]["collisions"]),
        at_goal: u(&report["summary"]["agents_at_goal"]),
        dir,
    })
}

fn render(rows: &[RealtimeRow]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "state to command, real time, simulated world (world, monitor and agents share this machine)"
    );
    let _ = writeln!(
        s,
        "{:>6} {:>7} {:>8} {:>8} {:>8} {:>11} {:>9} {:>12} {:>10} {:>9} {:>13} {:>10} {:>7}",
        "agents",
        "states",
        "p50 ms",
        "p99 ms",
        "max ms",
        "no command",
        "late cmd",
        "missed ticks",
        "cycles",
        "ext/cycle",
        "tracking [mm]",
        "collisions",
        "home"
    );
    for r in rows {
        let _ = writeln!(
            s,
            "{:>6} {:>7} {:>8.2} {:>8.2} {:>8.2} {:>10.2}% {:>8.2}% {:>12} {:>10} {:>9.0} {:>13} {:>10} {:>3}/{:<3}",
            r.agents,
            r.states,
            r.p50_ms,
            r.p99_ms,
            r.max_ms,
            100.0 * r.unanswered_share,
            100.0 * r.late_share,
            r.late_cycles + r.skipped_ticks,
            r.cycles,
            r.extensions_per_cycle,
            crate::table::fixed_or_dash(r.max_tracking_error.map(|e| e * 1e3), 1),
            r.collisions,
            r.at_goal,
            r.agents
        );
    }
    let _ = writeln!(
        s,
        "missed ticks: planning cycles dropped as late plus planning ticks passed over; home: \
         cars in their goal region when the run ended (after --seconds, or sooner when every car \
         was home)\ntargets: p99 < 2 ms at 8 agents, < 5 ms at 16, no state without a command, \
         no missed tick"
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_row_reads_the_worlds_timing_and_the_planners_figures() {
        let report = serde_json::json!({
            "sim_time": 12.0,
            "realtime": {"states": 200, "late": 2, "unanswered": 4,
                         "latency_ms": {"p50": 0.3, "p99": 1.2, "max": 4.0}},
            "agents": [
                {"planning": {"cycles": 10, "extensions": 1000, "late_cycles": 1, "skipped_ticks": 2}},
                {"planning": null},
                {"planning": {"cycles": 30, "extensions": 1000, "late_cycles": 0, "skipped_ticks": 1}}
            ],
            "max_tracking_error": {"distance": 0.012},
            "summary": {"collisions": 0, "agents_at_goal": 3}
        });
        let r = row(3, 1, &report, PathBuf::from("x")).expect("a real-time report");
        assert_eq!(
            (r.states, r.cycles, r.late_cycles, r.skipped_ticks),
            (200, 40, 1, 3)
        );
        assert_eq!(r.extensions_per_cycle, 50.0);
        assert_eq!((r.unanswered_share, r.late_share), (0.02, 0.01));
        assert_eq!((r.p99_ms, r.at_goal), (1.2, 3));
        let table = render(&[r]);
        assert!(table.contains("2.00%"), "{table}");
        let lockstep = serde_json::json!({"agents": []});
        assert!(row(1, 1, &lockstep, PathBuf::new()).is_err());
    }
}
