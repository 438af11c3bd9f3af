//! `fleet experiment paper`: every experiment the paper shows, rerun through the real processes,
//! with its figures and tables beside one line each on what the paper reports and what this run
//! shows.
//!
//! # What runs (lockstep clock, simulated world, each run's seed as its scenario gives it)
//!
//! | paper | here | writes |
//! |---|---|---|
//! | sections 5 and 7, Table 4, Figs 8 to 10 | `fleet experiment tracking` | `tracking/` (its own tables and figures) |
//! | section 8, Fig. 11 | `moving_obstacles` | `fig11_moving_obstacles.svg` |
//! | section 8.1, Figs 12 to 14 | `four_agents` | `fig12_…` every committed plan, `fig13_…` the cars at labelled instants and who gave way, `fig14_…` the gap of every pair over time |
//! | section 9, Fig. 16, Tables 5 and 6 | `four_agents_swap` | `fig16_…`, `table5.*` route lengths, `table6.*` travel times |
//! | section 10, Figs 20 and 21 | `formation_obstacles` | `fig20_…` the formation at instants, `fig21_…` each follower's distance from its slot |
//!
//! Each run keeps its own directory (`runs/<name>/`: recording, report, replay and logs), so
//! any figure can be redrawn or replayed. `index.md` and `index.html` put everything side by
//! side; the HTML needs nothing but a browser (figures are files beside it).
//!
//! The paper's own numbers for Tables 5 and 6 are not legible in the copy this implements, so
//! the index says what its text claims (no collision, the routes found in a dense start) and
//! sets this run's figures against that claim rather than against numbers.

use crate::exit;
use crate::experiment::{
    lockstep_options, prefixed_run_id, run_tracking, table_markdown, write_file, ExperimentOutcome,
    RunNumbers,
};
use crate::launcher::launch;
use crate::table::fixed_or_dash;
use anyhow::{bail, Context};
use ipc_types::names::RunId;
use ipc_types::StateFlags;
use monitor::check::{CarPose, Checker};
use monitor::plot::{
    self, series_colour, Aspect, Figure, LegendEntry, LineStyle, PathsExtra, PlansShown, Rgba,
    Shape,
};
use monitor::recording::Recording;
use scenarios::Scenario;
use serde::Serialize;
use serde_json::Value;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

mod index;
mod tables;

pub use index::{index_html, index_markdown, table_html};
use tables::separation_figure;
pub use tables::{agent_routes, pair_gaps, tables_5_6, AgentRoute, PairGaps};

/// One scenario run of the paper's, as it was launched and what it left.
pub struct PaperRun {
    /// The built-in scenario.
    pub scenario: Scenario,
    /// Its run directory.
    pub dir: PathBuf,
    /// `report.json`.
    pub report: Value,
    /// `recording.bin`.
    pub recording: Recording,
}

/// One section of the index: an experiment of the paper.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Section {
    /// Heading, with the paper's section and figures.
    pub title: String,
    /// What the paper reports, in a line.
    pub paper: String,
    /// What this run shows, in a line (computed from its report).
    pub shows: String,
    /// Figures: file name beside the index, caption.
    pub figures: Vec<(String, String)>,
    /// Tables: caption, Markdown table.
    pub tables: Vec<(String, String)>,
}

/// What `fleet experiment paper` did.
pub struct PaperOutcome {
    /// The index's sections, in the paper's order.
    pub sections: Vec<Section>,
    /// Collisions over every run.
    pub collisions: u64,
    /// Every car of every run reached its goal (the tracking runs: the route's end).
    pub all_reached: bool,
    /// SIGINT or SIGTERM cut it short.
    pub interrupted: bool,
}

/// The paper's scenario experiments after the tracking one: directory name, built-in scenario,
/// run id suffix.
const RUNS: [(&str, &str, &str); 4] = [
    ("moving_obstacles", "moving_obstacles", "mo"),
    ("four_agents", "four_agents", "fa"),
    ("four_agents_swap", "four_agents_swap", "sw"),
    ("formation_obstacles", "formation_obstacles", "fo"),
];

/// Runs every experiment into `out` (module doc); `prefix` starts every run's id.
pub fn run_paper(out: &Path, prefix: &str) -> anyhow::Result<PaperOutcome> {
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    // Every run id is checked before anything runs (the tracking ones add `-pi-pp` and alike).
    for (_, _, suffix) in RUNS {
        prefixed_run_id(prefix, suffix)?;
    }
    prefixed_run_id(prefix, "tr-fuzzy-los")?;
    let mut outcome = PaperOutcome {
        sections: Vec::new(),
        collisions: 0,
        all_reached: true,
        interrupted: false,
    };
    eprintln!("experiment paper: 1/5 the tracking comparison (4 runs)");
    let tracking = run_tracking(
        &scenarios::load_named("tracking")?,
        &out.join("tracking"),
        &format!("{prefix}-tr"),
    )?;
    if tracking.interrupted {
        outcome.interrupted = true;
        return Ok(outcome);
    }
    outcome.collisions += tracking
        .runs
        .iter()
        .map(|r| r.numbers.collisions)
        .sum::<u64>();
    outcome.all_reached &= tracking.runs.iter().all(|r| r.numbers.reached_end);
    outcome.sections.push(tracking_section(&tracking));

    let mut runs = Vec::new();
    for (k, (dir, name, suffix)) in RUNS.iter().enumerate() {
        let dir = out.join("runs").join(dir);
        eprintln!("experiment paper: {}/5 {name} ({})", k + 2, dir.display());
        match launch_scenario(name, &dir, prefixed_run_id(prefix, suffix)?)? {
            Some(run) => runs.push(run),
            None => {
                outcome.interrupted = true;
                return Ok(outcome);
            }
        }
    }
    for run in &runs {
        outcome.collisions += run.report["summary"]["collisions"].as_u64().unwrap_or(0);
        outcome.all_reached &= run.report["summary"]["success"].as_bool().unwrap_or(false);
    }
    let [moving, four, swap, formation] = &runs[..] else {
        bail!("expected {} runs, got {}", RUNS.len(), runs.len());
    };
    outcome.sections.push(moving_section(moving, out)?);
    outcome.sections.push(four_agents_section(four, out)?);
    outcome.sections.push(swap_section(swap, out)?);
    outcome.sections.push(formation_section(formation, out)?);
    write_file(&out.join("index.md"), &index_markdown(&outcome.sections))?;
    write_file(&out.join("index.html"), &index_html(&outcome.sections))?;
    Ok(outcome)
}

/// Launches the built-in `name` into `dir` and reads what it left; `None` when interrupted.
fn launch_scenario(name: &str, dir: &Path, run_id: RunId) -> anyhow::Result<Option<PaperRun>> {
    let scenario = scenarios::load_named(name)?;
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let result = launch(&lockstep_options(scenario.clone(), dir, run_id))?;
    if result.interrupted {
        return Ok(None);
    }
    if let Some((child, status)) = result.crashed.first() {
        bail!(
            "run {name}: {child} crashed ({status}); see {}",
            dir.join("logs").display()
        );
    }
    let Some(report) = result.report else {
        bail!(
            "run {name}: no report was written ({} missing)",
            result.report_path.display()
        );
    };
    let recording = Recording::read(&dir.join(plot::RECORDING_FILE))?;
    Ok(Some(PaperRun {
        scenario,
        dir: dir.to_path_buf(),
        report,
        recording,
    }))
}

/// A run's outcome in a line: cars home, time, collisions, closest approach, e-stops, yields.
pub fn outcome_line(report: &Value, safety_distance: f64) -> String {
    let s = &report["summary"];
    let n = |v: &Value| v.as_u64().unwrap_or(0);
    let closest = report["min_separation"]["distance"]
        .as_f64()
        .map_or(String::new(), |d| {
            format!(", closest two cars {d:.2} m apart (safety distance {safety_distance} m)")
        });
    format!(
        "{}/{} cars at their goal, the last at {:.1} s; {} collisions{closest}; {} emergency stops, {} yields",
        n(&s["agents_at_goal"]),
        n(&s["agents"]),
        s["makespan"].as_f64().unwrap_or(f64::NAN),
        n(&s["collisions"]),
        n(&s["emergency_stops"]),
        n(&s["yields"]),
    )
}

fn tracking_section(t: &ExperimentOutcome) -> Section {
    let rows: Vec<RunNumbers> = t.runs.iter().map(|r| r.numbers.clone()).collect();
    let worst = rows.iter().map(|r| r.max_distance).fold(0.0, f64::max);
    let reached = rows.iter().filter(|r| r.reached_end).count();
    Section {
        title: "Tracking a reference route: PI and fuzzy speed control (sections 5 and 7, Table 4, Figs 8 to 10)".into(),
        paper: "in every case the car follows the reference route well and reaches its end; the fuzzy controller is the more flexible of the two".into(),
        shows: format!(
            "{reached}/{} runs reach the route's end, none farther than {worst:.2} m from the route; the numbers per controller and guidance law are in Table 4, the laws alone (no feed-forward) in tracking/table4.md",
            rows.len()
        ),
        figures: vec![
            ("tracking/fig8_paths.svg".into(), "Fig. 8: the driven paths over the reference route".into()),
            ("tracking/fig9_speed.svg".into(), "Fig. 9: speed and commanded reference speed".into()),
            ("tracking/fig10_distance.svg".into(), "Fig. 10: distance from the reference route".into()),
        ],
        tables: vec![("Table 4: the four runs through the processes".into(), table_markdown(&rows))],
    }
}

/// Redraws `run`'s paths figure into `out/file` with `extra`.
fn paths_figure(run: &PaperRun, out: &Path, file: &str, extra: &PathsExtra) -> anyhow::Result<()> {
    plot::paths_svg(&run.recording, &run.scenario, &out.join(file), extra)
        .with_context(|| format!("cannot draw {file}"))
}

fn copy_figure(run: &PaperRun, from: &str, out: &Path, file: &str) -> anyhow::Result<()> {
    let src = run.dir.join(from);
    std::fs::copy(&src, out.join(file)).with_context(|| {
        format!(
            "cannot copy {} to {}",
            src.display(),
            out.join(file).display()
        )
    })?;
    Ok(())
}

fn safety(run: &PaperRun) -> f64 {
    run.scenario.coordination.safety_distance
}

fn moving_section(run: &PaperRun, out: &Path) -> anyhow::Result<Section> {
    let file = "fig11_moving_obstacles.svg";
    copy_figure(run, plot::PATHS_FILE, out, file)?;
    let clearance = run.report["min_obstacle_clearance"]["distance"]
        .as_f64()
        .map_or(String::new(), |d| {
            format!("; the car came within {d:.2} m of an obstacle at the closest")
        });
    Ok(Section {
        title: "Among moving obstacles (section 8, Fig. 11)".into(),
        paper: "the car takes a safe path among obstacles in straight-line motion whose speed and heading it measures".into(),
        shows: format!("{}{clearance}", outcome_line(&run.report, safety(run))),
        figures: vec![(file.into(), "Fig. 11: the driven path, the obstacles' tracks and where everything was at the labelled instants".into())],
        tables: Vec::new(),
    })
}

fn four_agents_section(run: &PaperRun, out: &Path) -> anyhow::Result<Section> {
    let (f12, f13, f14) = (
        "fig12_four_agents_plans.svg",
        "fig13_four_agents_passing.svg",
        "fig14_four_agents_separation.svg",
    );
    paths_figure(
        run,
        out,
        f12,
        &PathsExtra {
            plans: PlansShown::All,
            ..PathsExtra::default()
        },
    )?;
    paths_figure(
        run,
        out,
        f13,
        &PathsExtra {
            plans: PlansShown::None,
            ..PathsExtra::default()
        },
    )?;
    plot::write_figure(&separation_figure(run, "Fig. 14"), &out.join(f14))
        .with_context(|| format!("cannot draw {f14}"))?;
    Ok(Section {
        title: "Four agents from a dense start (section 8.1, Figs 12 to 14)".into(),
        paper: "from (0, 0), (0, 4), (0, 8) and (0, 12), priorities 1 to 4, the routes are found without any collision; the agents often change their intended course to keep clear of each other".into(),
        shows: outcome_line(&run.report, safety(run)),
        figures: vec![
            (f12.into(), "Fig. 12: driven paths and every committed plan (thin): how often each car changed its course".into()),
            (f13.into(), "Fig. 13: how the cars pass each other: footprints at labelled instants and, for each yield, where the car that gave way passed the other and how much later".into()),
            (f14.into(), "Fig. 14: the gap between the footprints of every pair over time, against the safety distance".into()),
        ],
        tables: Vec::new(),
    })
}

fn swap_section(run: &PaperRun, out: &Path) -> anyhow::Result<Section> {
    let f16 = "fig16_four_agents_swap.svg";
    paths_figure(
        run,
        out,
        f16,
        &PathsExtra {
            plans: PlansShown::All,
            ..PathsExtra::default()
        },
    )?;
    let rows = agent_routes(run);
    let (t5, t6) = tables_5_6(&rows);
    write_file(
        &out.join("table5.md"),
        &format!("# Table 5: route lengths\n\n{t5}"),
    )?;
    write_file(
        &out.join("table6.md"),
        &format!("# Table 6: travel times\n\n{t6}"),
    )?;
    write_file(
        &out.join("tables5_6.json"),
        &(serde_json::to_string_pretty(&rows)? + "\n"),
    )?;
    Ok(Section {
        title: "Four agents 10 m apart (section 9, Fig. 16, Tables 5 and 6)".into(),
        paper: "the paths are found without collision despite the density; the agents change their intended direction (thin lines) to avoid each other; Tables 5 and 6 give each agent's route length and travel time".into(),
        shows: outcome_line(&run.report, safety(run)),
        figures: vec![(f16.into(), "Fig. 16: designed (thin: every committed plan) and driven routes".into())],
        tables: vec![
            ("Table 5: route length per agent".into(), t5),
            ("Table 6: travel time per agent".into(), t6),
        ],
    })
}

fn formation_section(run: &PaperRun, out: &Path) -> anyhow::Result<Section> {
    let (f20, f21) = ("fig20_formation_paths.svg", "fig21_formation_error.svg");
    paths_figure(
        run,
        out,
        f20,
        &PathsExtra {
            snapshot_every: Some(4.0),
            ..PathsExtra::default()
        },
    )?;
    copy_figure(run, plot::FORMATION_FILE, out, f21)?;
    let mut shows = outcome_line(&run.report, safety(run));
    if let Some(followers) = run.report["formation"]["followers"].as_array() {
        for f in followers {
            let _ = write!(
                shows,
                "; follower {}: mean {:.2} m from its slot, {} detours, {}",
                f["id"],
                f["mean"].as_f64().unwrap_or(f64::NAN),
                f["detours"],
                if f["in_formation_at_end"].as_bool() == Some(true) {
                    "in formation at the end"
                } else {
                    "not in formation at the end"
                }
            );
        }
    }
    Ok(Section {
        title: "A triangle formation through obstacles (section 10, Figs 20 and 21)".into(),
        paper: "the followers leave their slots to pass the obstacles on their own and re-form the triangle behind the leader afterwards".into(),
        shows,
        figures: vec![
            (f20.into(), "Fig. 20: the cars every 4 s and the driven paths".into()),
            (f21.into(), "Fig. 21: each follower's distance from its slot over time".into()),
        ],
        tables: Vec::new(),
    })
}

/// `fleet experiment paper`: runs it, prints where the index is, exits 0 when every car of every
/// run reached its goal without a collision, 3 on a collision, 4 when a car did not arrive, 2 on
/// bad input or a failed run, 130 when interrupted.
pub fn main_with(out: Option<PathBuf>, run_prefix: Option<String>) -> ExitCode {
    let prefix = run_prefix.unwrap_or_else(|| crate::launcher::fresh_run_id().as_str().to_string());
    let out =
        out.unwrap_or_else(|| PathBuf::from("runs").join(format!("experiment-paper-{prefix}")));
    match run_paper(&out, &prefix) {
        Ok(o) if o.interrupted => {
            eprintln!("fleet: experiment interrupted");
            ExitCode::from(exit::INTERRUPTED)
        }
        Ok(o) => {
            let mut text = String::new();
            for s in &o.sections {
                let _ = writeln!(
                    text,
                    "{}\n  paper: {}\n  fleet: {}",
                    s.title, s.paper, s.shows
                );
            }
            let _ = writeln!(
                text,
                "index: {} (and index.md)",
                out.join("index.html").display()
            );
            if let Err(e) = crate::table::emit(&text) {
                eprintln!("fleet: error: {e:#}");
            }
            exit::for_outcome(o.collisions as u32, o.all_reached)
        }
        Err(e) => {
            eprintln!("fleet: error: {e:#}");
            ExitCode::from(exit::BAD_INPUT)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_markdown_table_becomes_an_html_table_without_its_alignment_row_and_escaped() {
        let html = table_html("| a | b<c |\n|---:|:---|\n| 1 | 2 & 3 |\n");
        assert_eq!(
            html,
            "<table>\n<tr><th>a</th><th>b&lt;c</th></tr>\n<tr><td>1</td><td>2 &amp; 3</td></tr>\n</table>\n"
        );
    }

    #[test]
    fn tables_5_and_6_give_each_agent_its_detour_and_mean_speed_and_a_dash_for_no_arrival() {
        let rows = [
            AgentRoute {
                agent: 1,
                priority: 1,
                straight_line: 20.0,
                path_length: 25.0,
                travel_time: Some(10.0),
                mean_speed: Some(2.5),
                yields: 0,
                emergency_stops: 0,
            },
            AgentRoute {
                agent: 2,
                priority: 2,
                straight_line: 20.0,
                path_length: 12.0,
                travel_time: None,
                mean_speed: None,
                yields: 3,
                emergency_stops: 1,
            },
        ];
        let (t5, t6) = tables_5_6(&rows);
        assert!(t5.contains("| 1 | 1 | 20.00 | 25.00 | 1.250 |"), "{t5}");
        assert!(t6.contains("| 1 | 1 | 10.00 | 2.50 | 0 | 0 |"), "{t6}");
        assert!(t6.contains("| 2 | 2 | - | - | 3 | 1 |"), "{t6}");
    }

    #[test]
    fn the_outcome_line_reads_the_report_and_names_the_safety_distance() {
        let report = serde_json::json!({
            "summary": {"agents_at_goal": 3, "agents": 4, "makespan": 21.04, "collisions": 0,
                        "emergency_stops": 2, "yields": 7},
            "min_separation": {"distance": 2.314, "agent": 1, "other": 2, "time": 3.0}
        });
        assert_eq!(
            outcome_line(&report, 2.0),
            "3/4 cars at their goal, the last at 21.0 s; 0 collisions, closest two cars 2.31 m apart (safety distance 2 m); 2 emergency stops, 7 yields"
        );
    }

    #[test]
    fn the_index_has_every_section_with_both_lines_its_figures_and_its_tables() {
        let s = Section {
            title: "T <1>".into(),
            paper: "said".into(),
            shows: "seen".into(),
            figures: vec![("f.svg".into(), "Fig. 1".into())],
            tables: vec![("Table 1".into(), "| a |\n|---|\n| 1 |\n".into())],
        };
        let md = index_markdown(std::slice::from_ref(&s));
        assert!(
            md.contains("## T <1>\n\n- **The paper:** said.\n- **fleet:** seen.\n"),
            "{md}"
        );
        assert!(
            md.contains("![Fig. 1](f.svg)") && md.contains("**Table 1**\n\n| a |"),
            "{md}"
        );
        let html = index_html(&[s]);
        assert!(html.contains("<h2>T &lt;1&gt;</h2>"), "{html}");
        assert!(
            html.contains("<img src=\"f.svg\" alt=\"Fig. 1\">"),
            "{html}"
        );
        assert!(html.contains("<tr><td>1</td></tr>"), "{html}");
    }
}
