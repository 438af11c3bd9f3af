//! `fleet sweep`: one scenario (or freshly generated ones) over many seeds, through the real
//! processes (in lockstep unless `--clock realtime`), and the figures of the paper's Tables 5
//! and 6 over all of them: success rate, collisions, emergency stops, warnings, goals missed,
//! makespan; the runs in which a car was stuck (frozen short of its goal among frozen cars);
//! and for a formation the followers' error from their slots.

use crate::launcher::{fresh_run_id, launch, LaunchOptions};
use anyhow::Context;
use indicatif::{ProgressBar, ProgressStyle};
use scenarios::generate::{generate, GenerateOptions};
use serde::Serialize;
use std::path::PathBuf;

/// `fleet sweep`.
#[derive(Debug, clap::Args)]
pub struct SweepArgs {
    /// Scenario file or built-in name; omit it and give `--agents` to sweep generated
    /// scenarios (one per seed, `fleet generate` with that seed).
    pub scenario: Option<String>,
    /// How many seeds: `--first-seed` to `--first-seed + N - 1`.
    #[arg(long, allow_negative_numbers = true, default_value_t = 20, value_parser = clap::value_parser!(u64).range(1..))]
    pub seeds: u64,
    /// The first seed (to split a sweep over machines or cores: `--first-seed 11 --seeds 10`
    /// runs seeds 11 to 20, the same runs a whole sweep makes of them).
    #[arg(long, allow_negative_numbers = true, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..))]
    pub first_seed: u64,
    /// Generated scenarios: agents per scenario.
    #[arg(long, allow_negative_numbers = true)]
    pub agents: Option<u32>,
    /// Generated scenarios: disc obstacles per scenario.
    #[arg(
        long,
        allow_negative_numbers = true,
        default_value_t = 10,
        conflicts_with = "scenario"
    )]
    pub obstacles: u32,
    /// Generated scenarios: world side, m (default: from the agent count).
    #[arg(long, allow_negative_numbers = true, conflicts_with = "scenario")]
    pub size: Option<f64>,
    /// Where the runs are written (default: runs/sweep-<run id>); each seed in its own folder.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Clock of every run: lockstep (reproducible) or realtime (wall-clock rates, as a real
    /// robot runs; the planners get what CPU the machine has).
    #[arg(long, value_enum, default_value_t = ipc_types::ClockMode::Lockstep)]
    pub clock: ipc_types::ClockMode,
    /// Print JSON instead of the table.
    #[arg(long)]
    pub json: bool,
}

/// Where each seed's scenario comes from.
enum Source {
    /// One scenario, run with each seed.
    File(Box<scenarios::Scenario>),
    /// A fresh scenario of this many agents per seed.
    Generated(u32),
}

/// One seed's figures.
#[derive(Debug, Clone, Serialize)]
pub struct SeedResult {
    /// The seed.
    pub seed: u64,
    /// Every agent at its goal, no collision.
    pub success: bool,
    /// Agents at their goal.
    pub at_goal: u64,
    /// Agents.
    pub agents: u64,
    /// Collisions.
    pub collisions: u64,
    /// Emergency stops.
    pub emergency_stops: u64,
    /// Collision warnings.
    pub warnings: u64,
    /// Cars stuck 10 s or more at a time (standing short of the goal while every car near
    /// them stood too).
    pub stuck: u64,
    /// Makespan, s (all arrived).
    pub makespan: Option<f64>,
    /// Smallest car-to-car distance, m.
    pub min_separation: Option<f64>,
    /// Smallest distance from a car to an obstacle or wall, m.
    pub min_obstacle_clearance: Option<f64>,
    /// Largest distance of a car from its published trajectory, m.
    pub max_tracking_error: Option<f64>,
    /// Wall-clock seconds of the run.
    pub wall_time: f64,
    /// With a formation: the largest of the followers' 95th-percentile errors after the first
    /// 10 s, m.
    pub formation_p95: Option<f64>,
    /// With a formation: every follower in formation (under 1 m from its slot) at the end.
    pub formed_at_end: Option<bool>,
    /// The run directory.
    pub dir: PathBuf,
}

/// All seeds' figures.
#[derive(Debug, Clone, Serialize)]
pub struct SweepResult {
    /// What was swept.
    pub scenario: String,
    /// Per seed.
    pub runs: Vec<SeedResult>,
    /// Share of successful runs.
    pub success_rate: f64,
    /// Runs with at least one collision.
    pub runs_with_collision: u64,
    /// Collisions, all runs.
    pub collisions: u64,
    /// Emergency stops, all runs.
    pub emergency_stops: u64,
    /// Warnings, all runs.
    pub warnings: u64,
    /// Agents that did not reach their goal, all runs.
    pub goals_missed: u64,
    /// Runs in which a car was stuck 10 s or more at a time.
    pub runs_with_stuck_car: u64,
    /// Median makespan of the runs that succeeded (every car home, no collision; of an even
    /// number, the upper one: a makespan some run had), s.
    pub median_makespan: Option<f64>,
    /// Smallest car-to-car distance over all runs, m.
    pub min_separation: Option<f64>,
    /// Smallest car-to-obstacle distance over all runs, m.
    pub min_obstacle_clearance: Option<f64>,
    /// Largest tracking error over all runs, m.
    pub max_tracking_error: Option<f64>,
    /// With a formation: the largest follower p95 error after 10 s over all runs, m.
    pub worst_formation_p95: Option<f64>,
    /// With a formation: runs that ended with every follower in formation.
    pub runs_formed_at_end: Option<u64>,
}

/// A sweep stopped by SIGINT or SIGTERM during the run of `seed` (whose partial run is in
/// `dir`); the seeds before it were printed.
#[derive(Debug)]
pub struct Interrupted {
    /// The seed whose run was interrupted.
    pub seed: u64,
    /// Its run directory.
    pub dir: PathBuf,
}

impl std::fmt::Display for Interrupted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "interrupted at seed {} (its partial run is in {})",
            self.seed,
            self.dir.display()
        )
    }
}

impl std::error::Error for Interrupted {}

/// Runs the sweep and prints its table (or JSON). Errors are bad input, a failed launch, or
/// [`Interrupted`].
pub fn sweep(args: &SweepArgs) -> anyhow::Result<SweepResult> {
    let seeds = args.seeds;
    let label = match (&args.scenario, args.agents) {
        (Some(s), None) => s.clone(),
        (None, Some(n)) => format!("generated: {n} agents, {} obstacles", args.obstacles),
        (Some(_), Some(_)) => anyhow::bail!("give a scenario or --agents, not both"),
        (None, None) => anyhow::bail!("give a scenario, or --agents N for generated ones"),
    };
    let base = match &args.scenario {
        Some(name) => Source::File(Box::new(scenarios::load_named(name)?)),
        None => Source::Generated(args.agents.unwrap_or(1)),
    };
    if let Source::Generated(agents) = base {
        // Bad options are refused before the output folder is made.
        generate(&GenerateOptions {
            agents,
            obstacles: args.obstacles,
            seed: args.first_seed,
            size: args.size,
            duration: None,
        })?;
    }
    // Refused before the output folder is made, as bad generator options are.
    let last = args
        .first_seed
        .checked_add(seeds.saturating_sub(1))
        .context("--first-seed plus --seeds overflows")?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("runs").join(format!("sweep-{}", fresh_run_id())));
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let bar = ProgressBar::new(seeds);
    bar.set_style(
        ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} seeds ({elapsed})")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.set_prefix(label.clone());
    let mut runs = Vec::new();
    for seed in args.first_seed..=last {
        let scenario = match &base {
            Source::File(s) => s.with_seed(seed)?,
            &Source::Generated(agents) => {
                let text = generate(&GenerateOptions {
                    agents,
                    obstacles: args.obstacles,
                    seed,
                    size: args.size,
                    duration: None,
                })?;
                let path = out.join(format!("generated-{seed}.toml"));
                std::fs::write(&path, &text)
                    .with_context(|| format!("writing {}", path.display()))?;
                scenarios::load(&path)?
            }
        };
        let dir = out.join(format!("seed-{seed}"));
        let started = std::time::Instant::now();
        let options = LaunchOptions {
            clock: args.clock,
            ..LaunchOptions::quiet_lockstep(scenario, dir.clone())
        };
        let result = launch(&options)?;
        if result.interrupted {
            bar.finish_and_clear();
            // The seeds that finished are not lost: their table, then the interruption.
            if !runs.is_empty() {
                print_result(
                    &summarize(format!("{label} (interrupted)"), runs),
                    args.json,
                )?;
            }
            return Err(Interrupted { seed, dir }.into());
        }
        let report = result
            .report
            .with_context(|| format!("seed {seed}: no report in {}", dir.display()))?;
        let s = &report["summary"];
        let n = |v: &serde_json::Value| v.as_u64().unwrap_or(0);
        let followers = report["formation"]["followers"].as_array();
        let formation_p95 = followers.map(|fs| {
            fs.iter()
                .filter_map(|f| f["p95_settled"].as_f64())
                .fold(0.0, f64::max)
        });
        let formed_at_end = followers.map(|fs| {
            fs.iter()
                .all(|f| f["in_formation_at_end"].as_bool() == Some(true))
        });
        runs.push(SeedResult {
            seed,
            success: s["success"].as_bool() == Some(true),
            at_goal: n(&s["agents_at_goal"]),
            agents: n(&s["agents"]),
            collisions: n(&s["collisions"]),
            emergency_stops: n(&s["emergency_stops"]),
            warnings: n(&s["warnings"]),
            stuck: n(&s["stuck_agents"]),
            makespan: s["makespan"].as_f64(),
            min_separation: report["min_separation"]["distance"].as_f64(),
            min_obstacle_clearance: report["min_obstacle_clearance"]["distance"].as_f64(),
            max_tracking_error: report["max_tracking_error"]["distance"].as_f64(),
            wall_time: started.elapsed().as_secs_f64(),
            formation_p95,
            formed_at_end,
            dir,
        });
        bar.inc(1);
    }
    bar.finish_and_clear();
    let result = summarize(label, runs);
    print_result(&result, args.json)?;
    Ok(result)
}

/// Prints the table, or the JSON with `--json`.
fn print_result(result: &SweepResult, json: bool) -> anyhow::Result<()> {
    if json {
        crate::table::emit(&format!("{}\n", serde_json::to_string_pretty(result)?))
    } else {
        crate::table::emit(&render(result))
    }
}

/// The totals over `runs`.
fn summarize(scenario: String, runs: Vec<SeedResult>) -> SweepResult {
    // Of the runs that succeeded: every car home and no collision (a run whose cars collided
    // and then arrived has a makespan, but not one to quote).
    let mut makespans: Vec<f64> = runs
        .iter()
        .filter(|r| r.success)
        .filter_map(|r| r.makespan)
        .collect();
    makespans.sort_by(f64::total_cmp);
    SweepResult {
        scenario,
        success_rate: runs.iter().filter(|r| r.success).count() as f64 / runs.len().max(1) as f64,
        runs_with_collision: runs.iter().filter(|r| r.collisions > 0).count() as u64,
        collisions: runs.iter().map(|r| r.collisions).sum(),
        emergency_stops: runs.iter().map(|r| r.emergency_stops).sum(),
        warnings: runs.iter().map(|r| r.warnings).sum(),
        goals_missed: runs.iter().map(|r| r.agents - r.at_goal).sum(),
        runs_with_stuck_car: runs.iter().filter(|r| r.stuck > 0).count() as u64,
        median_makespan: makespans.get(makespans.len() / 2).copied(),
        min_separation: runs
            .iter()
            .filter_map(|r| r.min_separation)
            .reduce(f64::min),
        min_obstacle_clearance: runs
            .iter()
            .filter_map(|r| r.min_obstacle_clearance)
            .reduce(f64::min),
        max_tracking_error: runs
            .iter()
            .filter_map(|r| r.max_tracking_error)
            .reduce(f64::max),
        worst_formation_p95: runs.iter().filter_map(|r| r.formation_p95).reduce(f64::max),
        runs_formed_at_end: runs.iter().any(|r| r.formed_at_end.is_some()).then(|| {
            runs.iter()
                .filter(|r| r.formed_at_end == Some(true))
                .count() as u64
        }),
        runs,
    }
}

fn render(r: &SweepResult) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let seeds = r.runs.len();
    let _ = writeln!(
        s,
        "sweep {}: {}",
        r.scenario,
        crate::table::count_of(seeds as u64, "seed")
    );
    let _ = writeln!(
        s,
        "{:>5} {:>7} {:>8} {:>10} {:>7} {:>8} {:>5} {:>12} {:>11} {:>14} {:>14} {:>8}",
        "seed",
        "success",
        "at goal",
        "collisions",
        "e-stops",
        "warnings",
        "stuck",
        "makespan [s]",
        "min sep [m]",
        "clearance [mm]",
        "track err [mm]",
        "wall [s]"
    );
    let opt = |v: Option<f64>| crate::table::fixed_or_dash(v, 2);
    // Millimetres: a lockstep plan passes obstacles by a few (the exact prediction keeps no
    // margin), which in metres all read 0.00.
    let mm =
        |v: Option<f64>, digits: usize| crate::table::fixed_or_dash(v.map(|x| 1000.0 * x), digits);
    for run in &r.runs {
        let _ = writeln!(
            s,
            "{:>5} {:>7} {:>8} {:>10} {:>7} {:>8} {:>5} {:>12} {:>11} {:>14} {:>14} {:>8.1}",
            run.seed,
            if run.success { "yes" } else { "NO" },
            format!("{}/{}", run.at_goal, run.agents),
            run.collisions,
            run.emergency_stops,
            run.warnings,
            run.stuck,
            opt(run.makespan),
            opt(run.min_separation),
            mm(run.min_obstacle_clearance, 1),
            mm(run.max_tracking_error, 0),
            run.wall_time
        );
    }
    let _ = writeln!(
        s,
        "success rate {:.0}%; runs with a collision {}; collisions {}; emergency stops {}; \
         warnings {}; goals missed {}; runs with a stuck car {}; median makespan {} s",
        100.0 * r.success_rate,
        r.runs_with_collision,
        r.collisions,
        r.emergency_stops,
        r.warnings,
        r.goals_missed,
        r.runs_with_stuck_car,
        opt(r.median_makespan)
    );
    // Over all seeds: "none" when no seed measured it (no other car, no obstacle).
    let total = |v: Option<f64>, scale: f64, digits: usize, unit: &str| {
        v.map_or("none".to_string(), |x| {
            format!("{:.digits$} {unit}", scale * x)
        })
    };
    let _ = writeln!(
        s,
        "closest cars {}; closest to an obstacle {}; largest tracking error {}",
        total(r.min_separation, 1.0, 2, "m"),
        total(r.min_obstacle_clearance, 1000.0, 1, "mm"),
        total(r.max_tracking_error, 1000.0, 0, "mm")
    );
    if let (Some(worst), Some(formed)) = (r.worst_formation_p95, r.runs_formed_at_end) {
        let p95s: Vec<String> = r.runs.iter().map(|run| opt(run.formation_p95)).collect();
        let _ = writeln!(
            s,
            "formation: worst follower p95 error after 10 s {worst:.2} m (per seed: {}); \
             in formation at the end {formed}/{}",
            p95s.join(" "),
            r.runs.len()
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn seed(seed: u64, formation: Option<(f64, bool)>) -> SeedResult {
        SeedResult {
            seed,
            success: true,
            at_goal: 3,
            agents: 3,
            collisions: 0,
            emergency_stops: 1,
            warnings: 0,
            stuck: 0,
            makespan: Some(40.0 + seed as f64),
            min_separation: Some(3.0 + seed as f64),
            min_obstacle_clearance: Some(0.5 / seed as f64),
            max_tracking_error: Some(0.001 * seed as f64),
            wall_time: 10.0,
            formation_p95: formation.map(|f| f.0),
            formed_at_end: formation.map(|f| f.1),
            dir: PathBuf::from("x"),
        }
    }

    #[test]
    fn the_table_has_a_row_per_seed_and_the_totals() {
        let text = render(&summarize("s".into(), vec![seed(1, None), seed(2, None)]));
        assert_eq!(text.lines().count(), 6, "{text}");
        assert!(text.starts_with("sweep s: 2 seeds\n"), "{text}");
        assert!(text.contains("success rate 100%"), "{text}");
        assert!(
            text.contains(
                "closest cars 4.00 m; closest to an obstacle 250.0 mm; largest tracking error 2 mm"
            ),
            "{text}"
        );
        assert!(text.contains("emergency stops 2"), "{text}");
        assert!(!text.contains("formation"), "{text}");
    }

    #[test]
    fn the_median_makespan_leaves_out_runs_with_a_collision() {
        let mut collided = seed(3, None);
        collided.success = false;
        collided.collisions = 1;
        let r = summarize("s".into(), vec![seed(1, None), collided]);
        // Seed 1's 41 s, not seed 3's 43 s (the upper of two).
        assert_eq!(r.median_makespan, Some(41.0));
        let r = summarize(
            "s".into(),
            vec![{
                let mut c = seed(1, None);
                c.success = false;
                c
            }],
        );
        assert_eq!(r.median_makespan, None);
    }

    #[test]
    fn one_seed_is_one_seed() {
        let text = render(&summarize("s".into(), vec![seed(1, None)]));
        assert!(text.starts_with("sweep s: 1 seed\n"), "{text}");
    }

    #[test]
    fn a_formation_sweep_adds_the_worst_follower_error_and_the_shapes_at_the_end() {
        let text = render(&summarize(
            "s".into(),
            vec![seed(1, Some((0.42, true))), seed(2, Some((1.37, false)))],
        ));
        let line = text
            .lines()
            .find(|l| l.starts_with("formation:"))
            .unwrap_or_default();
        assert!(line.contains("after 10 s 1.37 m"), "{line}");
        assert!(line.contains("per seed: 0.42 1.37"), "{line}");
        assert!(line.contains("in formation at the end 1/2"), "{line}");
    }
}
