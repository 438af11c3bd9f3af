//! `fleet bench delay`: split runs across two fleet domains on this machine, joined by
//! `fleet bridge` on the loopback interface with an injected one-way delay, and how the
//! coordination rules hold up under it.
//!
//! Each run puts the world, the monitor and the first half of the scenario's agents in one
//! domain, the other half in another (as two hosts would be; neither sees the other's shared
//! memory), and delays what crosses between them by each of `--delays` (plus up to
//! `--jitter`). By default only the agents' trajectories are delayed: what the coordination
//! rules work on, while each robot's own state and commands would stay on its own computer
//! (here they cross the link too, since one simulated world drives every car). Events are not
//! delayed by default because the monitor counts a car home by its event, and one still held
//! when the run ends is missed. Per scenario and delay: collisions, the closest approach of
//! two cars against the safety distance, emergency stops and cars home, from the monitor's
//! report.

use crate::launcher::fresh_run_id;
use anyhow::Context;
use scenarios::generate::{generate, GenerateOptions};
use serde::Serialize;
use serde_json::Value;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

/// Disc obstacles in a generated scenario (as `fleet sweep --agents N` has by default).
const OBSTACLES: u32 = 10;

/// How long past its scenario's duration a run may take before it is stopped as hung.
const GRACE: Duration = Duration::from_secs(60);

/// The two domains, as two hosts.
const DOMAINS: [&str; 2] = ["delaybase", "delayremote"];

/// What to sweep.
#[derive(Debug, Clone)]
pub struct DelayOptions {
    /// Scenario files or built-in names.
    pub scenarios: Vec<String>,
    /// Agents of the generated scenario added to them (0: none).
    pub generated: u32,
    /// One-way delays, ms.
    pub delays_ms: Vec<f64>,
    /// Extra delay, uniform from 0 to this, ms.
    pub jitter_ms: f64,
    /// The topics delayed.
    pub topics: Vec<String>,
    /// The generated scenario's seed.
    pub seed: u64,
    /// Where the runs are written (default: a temp dir).
    pub out: Option<PathBuf>,
    /// JSON instead of the table.
    pub json: bool,
}

/// One split run's figures.
#[derive(Debug, Clone, Serialize)]
pub struct DelayRow {
    /// The scenario as given (or `generated-N`).
    pub scenario: String,
    /// Agents.
    pub agents: u64,
    /// The injected one-way delay, ms.
    pub delay_ms: f64,
    /// Its jitter, ms.
    pub jitter_ms: f64,
    /// Collisions the monitor saw.
    pub collisions: u64,
    /// The closest two cars came (footprint gap), m.
    pub min_separation: Option<f64>,
    /// The scenario's safety distance, m.
    pub safety_distance: f64,
    /// Emergency stops.
    pub emergency_stops: u64,
    /// Cars at their goal.
    pub at_goal: u64,
    /// The two hosts' exit codes (base, remote).
    pub exit: [Option<i32>; 2],
    /// The run's directory.
    pub dir: PathBuf,
}

/// Runs the sweep and prints its table (or JSON).
pub fn delay(options: &DelayOptions) -> anyhow::Result<Vec<DelayRow>> {
    anyhow::ensure!(
        !options.delays_ms.is_empty()
            && options
                .delays_ms
                .iter()
                .all(|d| d.is_finite() && (0.0..=10_000.0).contains(d)),
        "--delays takes milliseconds from 0 to 10000, got {:?}",
        options.delays_ms
    );
    anyhow::ensure!(
        options.jitter_ms.is_finite() && (0.0..=10_000.0).contains(&options.jitter_ms),
        "--jitter takes milliseconds from 0 to 10000, got {}",
        options.jitter_ms
    );
    "0".parse::<bridge::delay::InjectedDelay>()
        .and_then(|d| d.only(&options.topics))?;
    let out = options.out.clone().unwrap_or_else(|| {
        std::env::temp_dir().join(format!("fleet-bench-delay-{}", fresh_run_id()))
    });
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let mut scenarios: Vec<(String, String)> = options
        .scenarios
        .iter()
        .map(|s| (s.clone(), s.clone()))
        .collect();
    if options.generated > 0 {
        let n = options.generated;
        let text = generate(&GenerateOptions {
            agents: n,
            obstacles: OBSTACLES,
            seed: options.seed,
            size: None,
            duration: None,
        })?;
        let path = out.join(format!("generated-{n}.toml"));
        std::fs::write(&path, &text).with_context(|| format!("writing {}", path.display()))?;
        scenarios.push((format!("generated-{n}"), path.display().to_string()));
    }
    anyhow::ensure!(!scenarios.is_empty(), "no scenario to run");
    let exe = std::env::current_exe().context("finding the fleet executable")?;
    let mut rows = Vec::new();
    for (label, arg) in &scenarios {
        let scenario = scenarios::load_named(arg)?;
        anyhow::ensure!(
            scenario.agents.len() >= 2,
            "{label}: a split run needs at least two agents"
        );
        for &d in &options.delays_ms {
            eprintln!(
                "fleet bench delay: {label}, {d} ms (+ up to {} ms) ...",
                options.jitter_ms
            );
            let dir = out.join(format!("{}-{d}ms", label.replace(['/', '.'], "_")));
            rows.push(split_run(&exe, label, arg, &scenario, d, options, dir)?);
        }
    }
    let text = if options.json {
        format!("{}\n", serde_json::to_string_pretty(&rows)?)
    } else {
        render(&rows)
    };
    crate::table::emit(&text)?;
    Ok(rows)
}

/// A free TCP port on the loopback interface (bound, then released for the bridge).
pub(crate) fn free_port() -> anyhow::Result<u16> {
    Ok(std::net::TcpListener::bind("127.0.0.1:0")?
        .local_addr()?
        .port())
}

/// One split run: the remote half first (its agents wait for the world's states), then the
/// base with the world and the monitor.
fn split_run(
    exe: &Path,
    label: &str,
    arg: &str,
    scenario: &scenarios::Scenario,
    delay_ms: f64,
    options: &DelayOptions,
    dir: PathBuf,
) -> anyhow::Result<DelayRow> {
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let ids: Vec<String> = scenario.agents.iter().map(|a| a.id.to_string()).collect();
    let (base_ids, remote_ids) = ids.split_at(ids.len().div_ceil(2));
    let endpoint = format!("tcp/127.0.0.1:{}", free_port()?);
    let run = fresh_run_id();
    let mut delayed = Vec::new();
    if delay_ms > 0.0 || options.jitter_ms > 0.0 {
        delayed.extend([
            "--bridge".to_string(),
            format!("delay={delay_ms},{}", options.jitter_ms),
        ]);
        if !options.topics.is_empty() {
            delayed.extend([
                "--bridge".to_string(),
                format!("delay-topics={}", options.topics.join(",")),
            ]);
        }
    }
    let start = |domain: &str, part: &[&str], name: &str| -> anyhow::Result<Child> {
        let log = std::fs::File::create(dir.join(format!("{name}.log")))?;
        Command::new(exe)
            .env("FLEET_DOMAIN", domain)
            .args(["run", arg, "--clock", "realtime", "--progress", "off"])
            .args(["--run-id", run.as_str()])
            .arg("--out")
            .arg(dir.join(name))
            .args(part)
            .args(&delayed)
            .stdout(log.try_clone()?)
            .stderr(log)
            .stdin(Stdio::null())
            .spawn()
            .with_context(|| format!("starting {}", exe.display()))
    };
    let remote_agents = remote_ids.join(",");
    let connect = format!("connect={endpoint}");
    let remote = start(
        DOMAINS[1],
        &[
            "--agents",
            &remote_agents,
            "--no-world",
            "--no-monitor",
            "--bridge",
            &connect,
        ],
        "remote",
    )?;
    let base_agents = base_ids.join(",");
    let listen = format!("listen={endpoint}");
    let base = start(
        DOMAINS[0],
        &["--agents", &base_agents, "--bridge", &listen],
        "base",
    )?;
    let limit = Duration::from_secs_f64(scenario.duration) + GRACE;
    let started = Instant::now();
    let base_status = wait(base, started + limit)?;
    let remote_status = wait(remote, started + limit + GRACE)?;
    let path = dir.join("base").join("report.json");
    let report: Value =
        serde_json::from_str(&std::fs::read_to_string(&path).with_context(|| {
            format!("{label} at {delay_ms} ms: no report at {}", path.display())
        })?)
        .with_context(|| format!("reading {}", path.display()))?;
    Ok(row(
        label,
        &report,
        delay_ms,
        options.jitter_ms,
        scenario.coordination.safety_distance,
        [base_status.code(), remote_status.code()],
        dir,
    ))
}

/// How long a stopped run gets to stop its processes and clean up before it is killed.
const STOP_GRACE: Duration = Duration::from_secs(5);

/// Waits for `child` until `until`, then stops it (a hung run is a result too): SIGINT first,
/// so the launcher stops its processes and cleans up, SIGKILL after [`STOP_GRACE`].
fn wait(mut child: Child, until: Instant) -> anyhow::Result<ExitStatus> {
    use std::sync::mpsc::RecvTimeoutError;
    let pid = child.id() as i32;
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(child.wait());
    });
    // SAFETY (both signals): a plain signal to our own child, not yet reaped, since its
    // waiter has not answered.
    let status = match rx.recv_timeout(until.saturating_duration_since(Instant::now())) {
        Err(RecvTimeoutError::Timeout) => {
            unsafe { libc::kill(pid, libc::SIGINT) };
            match rx.recv_timeout(STOP_GRACE) {
                Err(RecvTimeoutError::Timeout) => {
                    unsafe { libc::kill(pid, libc::SIGKILL) };
                    rx.recv()?
                }
                other => other?,
            }
        }
        other => other?,
    };
    Ok(status?)
}

/// The figures of one run's report.
fn row(
    label: &str,
    report: &Value,
    delay_ms: f64,
    jitter_ms: f64,
    safety_distance: f64,
    exit: [Option<i32>; 2],
    dir: PathBuf,
) -> DelayRow {
    let u = |v: &Value| v.as_u64().unwrap_or(0);
    let summary = &report["summary"];
    DelayRow {
        scenario: label.to_string(),
        agents: u(&summary["agents"]),
        delay_ms,
        jitter_ms,
        collisions: u(&summary["collisions"]),
        min_separation: report["min_separation"]["distance"].as_f64(),
        safety_distance,
        emergency_stops: u(&summary["emergency_stops"]),
        at_goal: u(&summary["agents_at_goal"]),
        exit,
        dir,
    }
}

fn render(rows: &[DelayRow]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "split runs across two domains joined by fleet bridge on loopback, one-way delay injected"
    );
    let _ = writeln!(
        s,
        "{:<16} {:>6} {:>9} {:>10} {:>10} {:>11} {:>10} {:>8} {:>7} {:>6}",
        "scenario",
        "agents",
        "delay ms",
        "jitter ms",
        "collisions",
        "closest [m]",
        "safety [m]",
        "e-stops",
        "home",
        "exit"
    );
    for r in rows {
        let code = |c: Option<i32>| c.map_or("-".to_string(), |c| c.to_string());
        let _ = writeln!(
            s,
            "{:<16} {:>6} {:>9} {:>10} {:>10} {:>11} {:>10.2} {:>8} {:>3}/{:<3} {:>6}",
            r.scenario,
            r.agents,
            r.delay_ms,
            r.jitter_ms,
            r.collisions,
            crate::table::fixed_or_dash(r.min_separation, 2),
            r.safety_distance,
            r.emergency_stops,
            r.at_goal,
            r.agents,
            format!("{}/{}", code(r.exit[0]), code(r.exit[1]))
        );
    }
    let _ = writeln!(
        s,
        "closest: the smallest footprint gap between two cars; target: no collision and no \
         closer than the safety distance at 200 ms"
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_row_reads_the_monitors_report_and_renders_what_it_found() {
        let report = serde_json::json!({
            "summary": {"agents": 4, "collisions": 1, "emergency_stops": 3, "agents_at_goal": 3},
            "min_separation": {"distance": 1.25}
        });
        let r = row(
            "four_agents",
            &report,
            100.0,
            20.0,
            2.0,
            [Some(3), Some(0)],
            PathBuf::from("x"),
        );
        assert_eq!(
            (r.agents, r.collisions, r.emergency_stops, r.at_goal),
            (4, 1, 3, 3)
        );
        assert_eq!(r.min_separation, Some(1.25));
        let table = render(&[r]);
        assert!(table.contains("1.25") && table.contains("3/0"), "{table}");
        let empty = row(
            "x",
            &serde_json::json!({}),
            0.0,
            0.0,
            2.0,
            [None, None],
            "y".into(),
        );
        assert_eq!((empty.min_separation, empty.collisions), (None, 0));
        assert!(render(&[empty]).contains(" -/-"));
    }
}
