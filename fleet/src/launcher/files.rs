//! The files a run writes into its directory besides the monitor's: the real-time timing, the
//! bridge's counts, the planners' trees, and what a new run in the same directory replaces.

use super::*;

/// The simulated world's real-time figures (how soon the commands came), merged into the report.
pub(super) const TIMING_FILE: &str = "realtime.json";

/// What this host's bridge forwarded, in the run's directory.
pub(super) const BRIDGE_FILE: &str = "bridge.json";

/// `report` with the world's real-time figures from `out`'s [`TIMING_FILE`] as its `realtime`
/// section, written back to `report_path` (unchanged when there are none: lockstep, an external
/// world).
pub(super) fn with_timing(
    mut report: serde_json::Value,
    out: &Path,
    report_path: &Path,
) -> serde_json::Value {
    let Some(timing) = std::fs::read_to_string(out.join(TIMING_FILE))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
    else {
        return report;
    };
    report["realtime"] = timing;
    let written = serde_json::to_string_pretty(&report)
        .map_err(anyhow::Error::from)
        .and_then(|text| std::fs::write(report_path, text + "\n").map_err(anyhow::Error::from));
    if let Err(e) = written {
        eprintln!(
            "fleet: cannot add the real-time figures to {}: {e}",
            report_path.display()
        );
    }
    report
}

/// The files a run writes into its directory, besides the trees and the logs.
pub(super) const RUN_FILES: [&str; 8] = [
    TIMING_FILE,
    export::replay::FILE,
    "report.json",
    "recording.bin",
    "scenario.toml",
    monitor::plot::PATHS_FILE,
    monitor::plot::SPEED_FILE,
    monitor::plot::FORMATION_FILE,
];

/// Removes from run directory `out` the files a run writes there ([`RUN_FILES`], the trees
/// `tree-<id>.json`, and the processes' logs `logs/<name>.log`); nothing else.
pub(super) fn remove_earlier_run(out: &Path) -> anyhow::Result<()> {
    let remove = |dir: &Path, is_ours: &dyn Fn(&str) -> bool| -> anyhow::Result<()> {
        let entries = match std::fs::read_dir(dir) {
            Ok(entries) => entries,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
            Err(e) => return Err(e).with_context(|| format!("cannot read {}", dir.display())),
        };
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if e.path().is_file() && is_ours(&name) {
                std::fs::remove_file(e.path())
                    .with_context(|| format!("cannot remove {}", e.path().display()))?;
            }
        }
        Ok(())
    };
    remove(out, &|name| RUN_FILES.contains(&name) || is_tree_file(name))?;
    remove(&out.join("logs"), &is_log_file)
}

/// Whether a file of a run's `logs/` is a process's log: `world.log`, `monitor.log` or
/// `agent-<id>.log`.
pub(super) fn is_log_file(name: &str) -> bool {
    match name.strip_suffix(".log") {
        Some("world" | "monitor") => true,
        Some(stem) => stem
            .strip_prefix("agent-")
            .is_some_and(|id| !id.is_empty() && id.bytes().all(|b| b.is_ascii_digit())),
        None => false,
    }
}

/// Whether a run directory's file `name` is a planning agent's tree (`tree-<id>.json`).
pub fn is_tree_file(name: &str) -> bool {
    name.strip_prefix("tree-")
        .and_then(|rest| rest.strip_suffix(".json"))
        .is_some_and(|id| !id.is_empty() && id.bytes().all(|b| b.is_ascii_digit()))
}

/// A planning agent's `tree-<id>.json`: its final tree's edges, each `[x0, y0, x1, y1]`.
#[derive(serde::Deserialize)]
pub(super) struct TreeFile {
    pub(super) edges: Vec<[f64; 4]>,
}

/// Redraws `paths.svg` of run directory `out` with the planning agents' final trees (the
/// `tree-<id>.json` files they wrote at exit) under the paths.
pub fn draw_trees(out: &Path, plans: monitor::plot::PlansShown) -> anyhow::Result<()> {
    let recording_path = out.join("recording.bin");
    let rec = monitor::recording::Recording::read(&recording_path)?;
    let scenario = scenarios::load_str(&rec.scenario, &recording_path.display().to_string())?;
    let mut extra = monitor::plot::PathsExtra {
        plans,
        ..monitor::plot::PathsExtra::default()
    };
    for a in &scenario.agents {
        let path = out.join(format!("tree-{}.json", a.id));
        let text = match std::fs::read_to_string(&path) {
            Ok(text) => text,
            // An agent that wrote no tree (it follows a route, or the run drew none).
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => continue,
            Err(e) => anyhow::bail!("cannot read {}: {e}", path.display()),
        };
        // Strictly: an edge that is not four numbers is an error, not a line left out.
        let tree: TreeFile = serde_json::from_str(&text).with_context(|| {
            format!(
                "{}: not a tree file ({{\"edges\": [[x0, y0, x1, y1], ...]}})",
                path.display()
            )
        })?;
        let lines: Vec<Vec<[f64; 2]>> = tree
            .edges
            .iter()
            .map(|c| vec![[c[0], c[1]], [c[2], c[3]]])
            .collect();
        extra.line_sets.push(monitor::plot::LineSet {
            label: format!("CL-RRT tree, agent {}", a.id),
            lines,
            agent: Some(a.id),
        });
    }
    monitor::plot::paths_svg(&rec, &scenario, &out.join("paths.svg"), &extra)?;
    Ok(())
}
