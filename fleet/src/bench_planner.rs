//! `fleet bench planner [SCENARIO ...] [--seeds N] [--grow CYCLES] [--json]`: CL-RRT alone, one
//! core, no bus.
//!
//! For each scenario (any file or built-in) it plans from the start of its first planning agent
//! (the first without a `route`) to its goal with every obstacle known, once per seed
//! ([`agent::planner::bench_first_solution_reusing`]: each seed on the tree memory of the one
//! before, as an agent plans every cycle in the same memory; `--repeat N`, 3 by default, plans
//! each seed N times and keeps its fastest time, since the planning is deterministic and on a
//! shared machine interference only adds time), and prints the success rate, the time to the
//! first feasible path to the goal region (median, p90), that path's length and duration,
//! closed-loop steps simulated and checked per second, footprint probes off the closed loop per
//! second (the straight-line tests that choose which node to extend; not counted as checked
//! steps), and extensions per second. Targets (issue 4, on a 2-core machine): >= 3 million
//! checked steps per second on `clutter`; median time to a first path under 10 ms on
//! `clutter`, under 40 ms on `slalom`. Build with `--release` for meaningful numbers.
//!
//! With `--grow CYCLES` it does not stop at the first path but grows the tree for that many
//! whole cycles ([`agent::planner::bench_grown_tree`]): the cost of the 10 000-node trees of
//! whole runs, where most samples give no leg.
//!
//! Beside the first-path figures: the share of seeds whose first path came within `--budget-ms`
//! (10 ms by default; a planning cycle's share of a core in real time), and the yardstick, a
//! naive closed loop of the same car and controllers ([`agent::planner::bench_naive_loop`]) timed
//! in the same run, so that checked steps per second also read as a ratio to it.

use crate::table::{count_of, emit, fixed_or_dash};
use agent::planner::{
    bench_first_solution_reusing, bench_grown_tree, bench_naive_loop, BenchSample, GrowSample,
    NaiveSample,
};
use anyhow::Context;
use std::fmt::Write as _;

/// The first column's width: as wide as the longest label (a file's path, say), at least 18.
fn label_width<'a>(labels: impl Iterator<Item = &'a str>) -> usize {
    labels.map(str::len).max().unwrap_or(0).max(18)
}

/// A figure of the table, right-aligned in `width` with `decimals`, or `-` where there is none
/// (no seed found a path: the JSON says `null`).
fn cell(v: f64, width: usize, decimals: usize) -> String {
    format!(
        "{:>width$}",
        fixed_or_dash(v.is_finite().then_some(v), decimals)
    )
}

/// One scenario's row.
#[derive(Debug, Clone, serde::Serialize)]
pub struct PlannerRow {
    /// Scenario name.
    pub scenario: String,
    /// Seeds run.
    pub seeds: u64,
    /// Runs of each seed, of which the fastest counts (`--repeat`).
    pub repeat: u32,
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
    /// The wall-clock budget of `within_budget`, ms (`--budget-ms`).
    pub budget_ms: f64,
    /// Share of seeds whose first path came within `budget_ms`.
    pub within_budget: f64,
    /// The naive closed loop's steps per second (the yardstick), timed in the same run.
    pub naive_steps_per_s: f64,
    /// `steps_checked_per_s` over `naive_steps_per_s`.
    pub checked_vs_naive: f64,
    /// Closed-loop states checked, all seeds together (with `planning_s`, the rate's parts: an
    /// instruction count divided by this is the cost of a step).
    pub steps_checked: u64,
    /// Wall-clock time of planning, all seeds together, s.
    pub planning_s: f64,
    /// Each seed's own figures, in seed order (which seeds make the tail).
    pub per_seed: Vec<SeedRow>,
}

/// One seed's figures in a [`PlannerRow`].
#[derive(Debug, Clone, serde::Serialize)]
pub struct SeedRow {
    /// The planner's seed.
    pub seed: u64,
    /// A path to the goal was found.
    pub success: bool,
    /// Time to the first path (the whole time on failure), ms.
    pub ms: f64,
    /// Cycles of the scenario's extension budget it took.
    pub cycles: u32,
    /// Extensions attempted.
    pub extensions: u64,
}

fn quantile(mut v: Vec<f64>, q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

/// Seconds of planning, all seeds together (never 0, so rates stay finite).
fn planning_secs(elapsed: impl Iterator<Item = std::time::Duration>) -> f64 {
    elapsed.map(|e| e.as_secs_f64()).sum::<f64>().max(1e-12)
}

fn row(
    name: &str,
    samples: &[BenchSample],
    repeat: u32,
    budget_ms: f64,
    naive: &NaiveSample,
) -> PlannerRow {
    let ok: Vec<&BenchSample> = samples.iter().filter(|s| s.success).collect();
    let secs = planning_secs(samples.iter().map(|s| s.elapsed));
    let checked_per_s = samples.iter().map(|s| s.steps_checked as f64).sum::<f64>() / secs;
    let naive_per_s = naive.steps_per_s();
    let times: Vec<f64> = ok
        .iter()
        .map(|s| s.time_to_first_solution.as_secs_f64() * 1e3)
        .collect();
    let in_budget = times.iter().filter(|&&ms| ms <= budget_ms).count();
    PlannerRow {
        scenario: name.to_string(),
        seeds: samples.len() as u64,
        repeat,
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
        steps_checked_per_s: checked_per_s,
        probes_per_s: samples.iter().map(|s| s.probes as f64).sum::<f64>() / secs,
        extensions_per_s: samples.iter().map(|s| s.extensions as f64).sum::<f64>() / secs,
        budget_ms,
        within_budget: in_budget as f64 / samples.len().max(1) as f64,
        naive_steps_per_s: naive_per_s,
        checked_vs_naive: if naive_per_s > 0.0 {
            checked_per_s / naive_per_s
        } else {
            f64::NAN
        },
        steps_checked: samples.iter().map(|s| s.steps_checked).sum(),
        planning_s: secs,
        per_seed: samples
            .iter()
            .zip(1..)
            .map(|(s, seed)| SeedRow {
                seed,
                success: s.success,
                ms: s.time_to_first_solution.as_secs_f64() * 1e3,
                cycles: s.cycles,
                extensions: s.extensions,
            })
            .collect(),
    }
}

/// Steps of one timing of the naive loop: about a tenth of a second on this project's 2-core
/// test machine.
const NAIVE_STEPS: u64 = 250_000;

/// The naive loop of `agent`, the fastest of `repeat` timings (as the planner's seeds are).
fn naive_yardstick(
    label: &str,
    scenario: &scenarios::Scenario,
    agent: u32,
    repeat: u32,
) -> anyhow::Result<NaiveSample> {
    let mut fastest: Option<NaiveSample> = None;
    for _ in 0..repeat {
        let sample = bench_naive_loop(scenario, agent, NAIVE_STEPS)
            .with_context(|| format!("{label}: no naive loop for agent {agent}"))?;
        if fastest.is_none_or(|f| sample.elapsed < f.elapsed) {
            fastest = Some(sample);
        }
    }
    fastest.with_context(|| format!("{label}: the naive loop never ran"))
}

/// Whether two runs of one seed planned the same (all but their timing).
fn same_planning(a: &BenchSample, b: &BenchSample) -> bool {
    (
        a.success,
        a.steps_checked,
        a.steps_simulated,
        a.probes,
        a.extensions,
        a.cycles,
    ) == (
        b.success,
        b.steps_checked,
        b.steps_simulated,
        b.probes,
        b.extensions,
        b.cycles,
    ) && a.length.to_bits() == b.length.to_bits()
}

/// One scenario's row of `--grow`.
#[derive(Debug, Clone, serde::Serialize)]
pub struct GrowRow {
    /// Scenario name.
    pub scenario: String,
    /// Seeds run.
    pub seeds: u64,
    /// Cycles per seed.
    pub cycles: u32,
    /// Median tree size after the last cycle, nodes.
    pub tree_size: f64,
    /// Samples drawn, all seeds together.
    pub samples: u64,
    /// Share of the samples that gave no leg (no node near them could extend toward them).
    pub no_leg_share: f64,
    /// Milliseconds of planning per cycle (mean).
    pub ms_per_cycle: f64,
    /// Extensions per second of planning.
    pub extensions_per_s: f64,
    /// Samples per second of planning.
    pub samples_per_s: f64,
    /// Closed-loop states checked per second of planning.
    pub steps_checked_per_s: f64,
    /// Closed-loop states checked, all seeds together.
    pub steps_checked: u64,
    /// Wall-clock time of planning, all seeds together, s.
    pub planning_s: f64,
}

fn grow_row(name: &str, cycles: u32, samples: &[GrowSample]) -> GrowRow {
    let secs = planning_secs(samples.iter().map(|s| s.elapsed));
    let drawn: u64 = samples.iter().map(|s| s.samples).sum();
    let extensions: u64 = samples.iter().map(|s| s.extensions).sum();
    let steps_checked: u64 = samples.iter().map(|s| s.steps_checked).sum();
    let cycles_run: u32 = samples.iter().map(|s| s.cycles).sum();
    GrowRow {
        scenario: name.to_string(),
        seeds: samples.len() as u64,
        cycles,
        tree_size: quantile(samples.iter().map(|s| s.tree_size as f64).collect(), 0.5),
        samples: drawn,
        no_leg_share: 1.0 - extensions as f64 / drawn.max(1) as f64,
        ms_per_cycle: secs * 1e3 / f64::from(cycles_run.max(1)),
        extensions_per_s: extensions as f64 / secs,
        samples_per_s: drawn as f64 / secs,
        steps_checked_per_s: steps_checked as f64 / secs,
        steps_checked,
        planning_s: secs,
    }
}

/// What `fleet bench planner` runs when no scenario is named.
pub const DEFAULT_SCENARIOS: [&str; 4] = ["clutter", "slalom", "moving_obstacles", "narrow"];

/// The built-ins `narrow` stands for: gaps of 1.5, 1.25 and 1.1 car widths, a U-turn bay and a
/// parking slot.
pub const NARROW: [&str; 5] = [
    "narrow_gap_150",
    "narrow_gap_125",
    "narrow_gap_110",
    "narrow_uturn",
    "narrow_parking",
];

/// The scenarios asked for (default: [`DEFAULT_SCENARIOS`]; `narrow` is the [`NARROW`]
/// family), each with its label (as asked for), loaded, with its first planning agent's id.
fn load(scenarios: &[String]) -> anyhow::Result<Vec<(String, scenarios::Scenario, u32)>> {
    let asked: Vec<&str> = if scenarios.is_empty() {
        DEFAULT_SCENARIOS.to_vec()
    } else {
        scenarios.iter().map(String::as_str).collect()
    };
    let names: Vec<String> = asked
        .iter()
        .flat_map(|name| match *name {
            "narrow" => NARROW.iter().map(|n| n.to_string()).collect(),
            _ => vec![name.to_string()],
        })
        .collect();
    names
        .iter()
        .map(|name| {
            let scenario = scenarios::load_named(name)?;
            // An agent on a route only tracks it in a run: its planner would be measured for
            // nothing it ever does.
            let agent = scenario
                .agents
                .iter()
                .find(|a| a.route.is_none())
                .with_context(|| {
                    format!("{name}: every agent follows a route; none plans, so there is nothing to measure")
                })?
                .id;
            // Rows are labelled as the scenario was asked for: two files may share a `name`.
            Ok((name.clone(), scenario, agent))
        })
        .collect()
}

/// Runs the planner benchmark on `scenarios` (default: [`DEFAULT_SCENARIOS`]):
/// time to a first path, each seed `repeat` times keeping its fastest, or with `grow` the cost
/// of growing whole runs' trees.
pub fn planner(
    scenarios: &[String],
    seeds: u64,
    grow: Option<u32>,
    repeat: u32,
    budget_ms: f64,
    json: bool,
) -> anyhow::Result<()> {
    anyhow::ensure!(
        budget_ms.is_finite() && budget_ms > 0.0,
        "--budget-ms: {budget_ms} is not a positive number of milliseconds"
    );
    let loaded = load(scenarios)?;
    if let Some(cycles) = grow {
        return grown(&loaded, seeds, cycles, json);
    }
    let mut rows = Vec::new();
    for (label, scenario, agent) in &loaded {
        // One planner's memory from seed to seed, as an agent's from cycle to cycle.
        let mut arenas = None;
        let mut samples = Vec::new();
        for seed in 1..=seeds {
            let mut fastest =
                bench_first_solution_reusing(scenario, *agent, seed, 200, &mut arenas);
            for _ in 1..repeat {
                let again = bench_first_solution_reusing(scenario, *agent, seed, 200, &mut arenas);
                anyhow::ensure!(
                    same_planning(&again, &fastest),
                    "{label}: seed {seed} planned differently when repeated (a bug: planning is \
                     deterministic)"
                );
                if again.elapsed < fastest.elapsed {
                    fastest = again;
                }
            }
            samples.push(fastest);
        }
        let naive = naive_yardstick(label, scenario, *agent, repeat)?;
        rows.push(row(label, &samples, repeat, budget_ms, &naive));
    }
    if json {
        return emit(&format!("{}\n", serde_json::to_string_pretty(&rows)?));
    }
    let mut out = String::new();
    let w = label_width(rows.iter().map(|r| r.scenario.as_str()));
    writeln!(
        out,
        "fleet bench planner ({}{}; one core, no bus, whole map known)",
        count_of(seeds, "seed"),
        if repeat > 1 {
            format!(", the fastest of {repeat} runs of each")
        } else {
            String::new()
        }
    )?;
    writeln!(
        out,
        "{:<w$} {:>7} {:>9} {:>11} {:>9} {:>8} {:>7} {:>14} {:>14} {:>9} {:>12} {:>10}",
        "scenario",
        "success",
        format!("<={budget_ms} ms"),
        "median [ms]",
        "p90 [ms]",
        "len [m]",
        "dur [s]",
        "sim steps/s",
        "checked/s",
        "x naive",
        "probes/s",
        "ext/s"
    )?;
    for r in &rows {
        writeln!(
            out,
            "{:<w$} {:>6.0}% {:>8.0}% {} {} {} {} {} {} {} {} {}",
            r.scenario,
            r.success_rate * 100.0,
            r.within_budget * 100.0,
            cell(r.median_ms, 11, 2),
            cell(r.p90_ms, 9, 2),
            cell(r.length_m, 8, 1),
            cell(r.duration_s, 7, 1),
            cell(r.steps_simulated_per_s, 14, 0),
            cell(r.steps_checked_per_s, 14, 0),
            cell(r.checked_vs_naive, 9, 2),
            cell(r.probes_per_s, 12, 0),
            cell(r.extensions_per_s, 10, 0)
        )?;
    }
    let naive = rows.first().map_or(f64::NAN, |r| r.naive_steps_per_s);
    writeln!(
        out,
        "x naive: checked steps/s over a naive closed loop of the same car and controllers timed \
         in this run ({} Euler substeps per {} s step, trig on each, {} discs, no tree; {} \
         steps/s on the first scenario's car)",
        agent::planner::NAIVE_SUBSTEPS,
        agent::planner::NAIVE_STEP,
        agent::planner::NAIVE_DISCS,
        fixed_or_dash(naive.is_finite().then_some(naive), 0)
    )?;
    writeln!(
        out,
        "targets: slalom median first path <= 7 ms and p90 <= twice its median; every narrow \
         built-in 20 of 20 seeds within 100 ms; >= 95 % within 10 ms on clutter, slalom and \
         narrow; checked steps/s >= 2.5 x naive"
    )?;
    emit(&out)
}

/// `--grow CYCLES`: each scenario's tree grown for `cycles` whole cycles per seed.
fn grown(
    loaded: &[(String, scenarios::Scenario, u32)],
    seeds: u64,
    cycles: u32,
    json: bool,
) -> anyhow::Result<()> {
    let mut rows = Vec::new();
    for (label, scenario, agent) in loaded {
        let samples = (1..=seeds)
            .map(|seed| {
                bench_grown_tree(scenario, *agent, seed, cycles)
                    .with_context(|| format!("{label}: no planner for agent {agent}"))
            })
            .collect::<anyhow::Result<Vec<GrowSample>>>()?;
        rows.push(grow_row(label, cycles, &samples));
    }
    if json {
        return emit(&format!("{}\n", serde_json::to_string_pretty(&rows)?));
    }
    let mut out = String::new();
    let w = label_width(rows.iter().map(|r| r.scenario.as_str()));
    writeln!(
        out,
        "fleet bench planner --grow {cycles} ({}; one core, no bus, whole map known, \
         the car standing at its start)",
        count_of(seeds, "seed")
    )?;
    writeln!(
        out,
        "{:<w$} {:>10} {:>10} {:>8} {:>10} {:>10} {:>12} {:>14}",
        "scenario", "tree", "samples", "no leg", "ms/cycle", "ext/s", "samples/s", "checked/s"
    )?;
    writeln!(out, "{:<w$} {:>10} {:>10}", "", "(median)", "(all seeds)")?;
    for r in &rows {
        writeln!(
            out,
            "{:<w$} {} {:>10} {}% {} {} {} {}",
            r.scenario,
            cell(r.tree_size, 10, 0),
            r.samples,
            cell(r.no_leg_share * 100.0, 7, 0),
            cell(r.ms_per_cycle, 10, 1),
            cell(r.extensions_per_s, 10, 0),
            cell(r.samples_per_s, 12, 0),
            cell(r.steps_checked_per_s, 14, 0)
        )?;
    }
    emit(&out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    fn sample(success: bool, ms: u64, steps_checked: u64) -> BenchSample {
        BenchSample {
            success,
            time_to_first_solution: Duration::from_millis(ms),
            steps_checked,
            elapsed: Duration::from_millis(ms),
            ..BenchSample::default()
        }
    }

    #[test]
    fn the_budget_counts_first_paths_in_time_and_the_rate_reads_against_the_naive_loop() {
        let samples = [
            sample(true, 4, 1_000),
            sample(true, 10, 1_000),
            sample(true, 30, 1_000),
            sample(false, 6, 1_000),
        ];
        let naive = NaiveSample {
            steps: 10_000,
            elapsed: Duration::from_millis(100),
            ..NaiveSample::default()
        };
        let r = row("x", &samples, 1, 10.0, &naive);
        // Two of four seeds found their first path within 10 ms (the failed one does not count,
        // however quick).
        assert_eq!(r.within_budget, 0.5);
        assert_eq!(r.budget_ms, 10.0);
        // Seeds are numbered from 1, as the planner is seeded.
        let per_seed: Vec<(u64, bool, f64)> = r
            .per_seed
            .iter()
            .map(|s| (s.seed, s.success, s.ms))
            .collect();
        assert_eq!(
            per_seed,
            [
                (1, true, 4.0),
                (2, true, 10.0),
                (3, true, 30.0),
                (4, false, 6.0)
            ]
        );
        // 4 000 steps in 50 ms against 10 000 in 100 ms.
        assert!((r.naive_steps_per_s - 100_000.0).abs() < 1e-6);
        assert!(
            (r.checked_vs_naive - 0.8).abs() < 1e-9,
            "{}",
            r.checked_vs_naive
        );
    }

    #[test]
    fn by_default_the_narrow_family_runs_beside_the_standard_maps() {
        let labels: Vec<String> = load(&[]).unwrap().into_iter().map(|(l, _, _)| l).collect();
        assert_eq!(
            labels,
            [
                "clutter",
                "slalom",
                "moving_obstacles",
                "narrow_gap_150",
                "narrow_gap_125",
                "narrow_gap_110",
                "narrow_uturn",
                "narrow_parking"
            ]
        );
        // Asked for by name, the family is the same five; other names pass through.
        let asked = load(&["narrow".into(), "clutter".into()]).unwrap();
        assert_eq!(asked.len(), 6);
        assert_eq!(asked[5].0, "clutter");
    }

    #[test]
    fn a_budget_that_is_not_a_positive_time_is_refused() {
        for bad in [0.0, -1.0, f64::NAN] {
            let e = planner(&["clutter".into()], 1, None, 1, bad, true).unwrap_err();
            assert!(e.to_string().contains("--budget-ms"), "{e}");
        }
    }
}
