//! Starting, watching and stopping the processes of one run.
//!
//! Order matters and is fixed: the world first (it prints `ready` once its subscribers exist),
//! then the monitor (it prints a `ready` JSON line), then the agents, whose hellos the world is
//! waiting for. The monitor's stdout is a stream of JSON lines (progress, collisions, events)
//! that drives the progress display. No child outlives the launcher: every child gets
//! `PR_SET_PDEATHSIG = SIGKILL`, SIGINT/SIGTERM are forwarded, and whatever is still running
//! after the run is terminated, then killed.
//!
//! The run's end reaches every process that holds its ports before its files go. With an
//! external world no world publishes the clock's last phase, so the launcher does: a final
//! `ClockTick` on `fleet/<run-id>/clock` with phase `Finished` (the monitor wrote a complete
//! report) or `Interrupted` (a signal, or a monitor that ended without one), published when the
//! monitor has ended and before anything is stopped. Then, with every child gone, it waits up to
//! [`PORT_HOLDERS_GRACE`] for the run's other live iceoryx2 nodes (a robot's driver, attached
//! monitors) to leave, and only then removes the run's files.
//!
//! This file holds the run's order from start to end (about 620 lines); the parts it orders
//! are under `launcher/`: the child processes, the progress display, the run id's claim and the
//! run's files.

use crate::exit;
use anyhow::{bail, Context};
use indicatif::{ProgressBar, ProgressStyle};
use ipc_types::bus::{Bus, Outbox};
use ipc_types::names::{
    registered_clock, registered_launcher, registered_scenario, registered_world, registration_dir,
    registry_dir, RunId,
};
use ipc_types::{ClockMode, ClockTick, Header, RunPhase};
use monitor::run::Source;
use runtime::registration::live_launcher;
use scenarios::Scenario;
use std::io::{BufRead, BufReader, IsTerminal};
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitStatus, Stdio};
use std::sync::mpsc::{channel, Receiver, RecvTimeoutError, Sender};
use std::time::{Duration, Instant};

mod claim;
mod files;
mod processes;
mod progress;

use claim::RunClaim;
pub use claim::{clean, CleanOutcome};
pub use files::{draw_trees, is_tree_file};
use files::{remove_earlier_run, with_timing, BRIDGE_FILE, TIMING_FILE};
use processes::{await_ready, describe, forward_signals, Msg, Processes};
use progress::{narrate, progress_time, Progress};

/// Where the robots' states come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum WorldSource {
    /// The simulated `world` process.
    Sim,
    /// Something else publishes the state and perception topics (a real robot's driver, another
    /// simulator): no world is started, the clock is real time.
    External,
}

/// How progress is shown.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ProgressMode {
    /// A bar on a terminal, plain lines otherwise.
    Auto,
    /// Plain log lines.
    Plain,
    /// Nothing but the summary.
    Off,
}

/// What `fleet run` was asked to do.
#[derive(Debug, Clone)]
pub struct LaunchOptions {
    /// The loaded scenario.
    pub scenario: Scenario,
    /// Output directory.
    pub out: PathBuf,
    /// Lockstep or real time.
    pub clock: ipc_types::ClockMode,
    /// The run id.
    pub run_id: RunId,
    /// Simulated or external world.
    pub world: WorldSource,
    /// Progress display.
    pub progress: ProgressMode,
    /// Seconds of silence after which the world declares an agent dead (either clock).
    pub agent_timeout: f64,
    /// Planning agents write their final tree and `paths.svg` is redrawn with it.
    pub draw_tree: bool,
    /// Which committed trajectories `paths.svg` draws.
    pub plans: monitor::plot::PlansShown,
    /// The Rerun viewer the monitor streams the run to as it goes (`--rerun URL`).
    pub rerun: Option<String>,
    /// Which of the run's processes this host starts (all of them, unless the run is split
    /// across hosts).
    pub part: RunPart,
}

/// The part of a run one host starts: a run split across hosts starts each process on one of
/// them, and a bridge on each joins their buses.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RunPart {
    /// The agents started here (`None`: every agent of the scenario).
    pub agents: Option<Vec<u32>>,
    /// The simulated world runs on another host.
    pub no_world: bool,
    /// The monitor runs on another host (no report is written here).
    pub no_monitor: bool,
    /// How this host's bridge joins the others; `None`: no bridge.
    pub bridge: Option<BridgeLink>,
}

/// What `fleet run --bridge ...` gives this host's bridge (see `fleet bridge --help`).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct BridgeLink {
    /// Zenoh endpoints to listen on.
    pub listen: Vec<String>,
    /// Zenoh endpoints to connect to.
    pub connect: Vec<String>,
    /// `--inject-delay MS[,JITTER]`, for measurements.
    pub inject_delay: Option<String>,
    /// `--delay-topics`: the topics the delay applies to (every topic when empty).
    pub delay_topics: Vec<String>,
}

impl RunPart {
    /// Whether agent `id` is started here.
    pub fn has_agent(&self, id: u32) -> bool {
        self.agents.as_ref().is_none_or(|a| a.contains(&id))
    }
}

impl LaunchOptions {
    /// A lockstep run of `scenario` into `out` with a fresh run id, the simulated world, no
    /// progress display and the default agent timeout: what the benchmarks and sweeps launch.
    pub fn quiet_lockstep(scenario: Scenario, out: PathBuf) -> Self {
        Self {
            scenario,
            out,
            clock: ipc_types::ClockMode::Lockstep,
            run_id: fresh_run_id(),
            world: WorldSource::Sim,
            progress: ProgressMode::Off,
            agent_timeout: 10.0,
            draw_tree: false,
            plans: monitor::plot::PlansShown::default(),
            rerun: None,
            part: RunPart::default(),
        }
    }
}

/// How a run ended.
#[derive(Debug)]
pub struct LaunchResult {
    /// `report.json`, if the monitor wrote one.
    pub report: Option<serde_json::Value>,
    /// Path of `report.json`.
    pub report_path: PathBuf,
    /// Children that crashed (name, status), in the order they did.
    pub crashed: Vec<(String, String)>,
    /// SIGINT or SIGTERM cut the run short.
    pub interrupted: bool,
    /// The monitor runs on another host (`--no-monitor`): the report is written there.
    pub reported_elsewhere: bool,
}

/// Where the signal thread sends SIGINT/SIGTERM: the launch under way, if any.
static SIGNAL_SINK: std::sync::Mutex<Option<Sender<Msg>>> = std::sync::Mutex::new(None);

/// How long the launcher waits, once every child has ended, for the run's other processes (a
/// robot's driver, attached monitors) to close their ports before it removes the run's files.
/// A driver that reads the clock sees the final phase within a control period; one that does
/// not is waited for this long, then its ports lose their files (and its iceoryx2 warns).
pub const PORT_HOLDERS_GRACE: Duration = Duration::from_secs(5);

/// How often the launcher looks whether the run's other processes have left (iceoryx2 has no
/// event for a node that goes).
const PORT_HOLDERS_POLL: Duration = Duration::from_millis(20);

/// An external world's run end: the launcher's node on the run's bus and the clock's publisher,
/// which no world holds in such a run.
struct RunEnd {
    clock: Outbox<ClockTick>,
    control_dt: f64,
    sent: bool,
    // Dropped last: the outbox's ports belong to this node.
    bus: Bus,
}

impl RunEnd {
    fn open(run: &RunId, scenario: &Scenario) -> anyhow::Result<Self> {
        let bus = Bus::open(run, scenario.agents.len(), "launcher")
            .context("cannot join the run's bus")?;
        let clock = bus
            .outbox(&run.clock(), 0)
            .context("cannot publish the run's clock")?;
        Ok(Self {
            clock,
            control_dt: scenario.control_period(),
            sent: false,
            bus,
        })
    }

    /// Publishes the run's final clock phase (once; later calls do nothing): `sim_time` is the
    /// robots' time the run ended at, its tick `round(sim_time / control_dt)`.
    fn announce(&mut self, phase: RunPhase, sim_time: f64) {
        if self.sent {
            return;
        }
        self.sent = true;
        let sim_time = if sim_time.is_finite() && sim_time > 0.0 {
            sim_time
        } else {
            0.0
        };
        let tick = ClockTick {
            header: Header {
                sim_time,
                tick: (sim_time / self.control_dt).round() as u64,
                ..Header::default()
            },
            phase: phase as u32,
            live_agents: 0,
            control_dt: self.control_dt,
        };
        if let Err(e) = self.clock.send(&tick) {
            eprintln!("fleet: cannot publish the run's end on the clock: {e}");
        }
    }
}

/// The final phase and time of a run whose monitor has ended, from the report in `out`:
/// `Finished` at its `sim_time` when the report says the run is complete, `Interrupted`
/// otherwise (at `last_time`, the latest progress the monitor printed, without a report).
fn run_end_of(out: &Path, last_time: f64) -> (RunPhase, f64) {
    let report: Option<serde_json::Value> = std::fs::read_to_string(out.join("report.json"))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok());
    match report {
        Some(r) => (
            if r["complete"].as_bool() == Some(true) {
                RunPhase::Finished
            } else {
                RunPhase::Interrupted
            },
            r["sim_time"].as_f64().unwrap_or(last_time),
        ),
        None => (RunPhase::Interrupted, last_time),
    }
}

/// Waits up to [`PORT_HOLDERS_GRACE`] until no live iceoryx2 node of run `run` is left but
/// `own`'s, or a second signal arrives on `rx`; says which are left if some are.
fn await_port_holders(run: &RunId, own: Option<&Bus>, rx: &Receiver<Msg>) {
    let deadline = Instant::now() + PORT_HOLDERS_GRACE;
    loop {
        let left = ipc_types::bus::live_nodes(run, own);
        if left.is_empty() {
            return;
        }
        let now = Instant::now();
        if now >= deadline {
            eprintln!(
                "fleet: {} still {} ports of run {run} {:.0} s after the run ended; removing the \
                 run's files anyway (a robot driver should leave when the clock says the run is \
                 over)",
                left.join(", "),
                if left.len() == 1 { "holds" } else { "hold" },
                PORT_HOLDERS_GRACE.as_secs_f64()
            );
            return;
        }
        match rx.recv_timeout(PORT_HOLDERS_POLL.min(deadline - now)) {
            Ok(Msg::Signal(_)) => return,
            Ok(_) | Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => return,
        }
    }
}

/// Runs one scenario end to end: start, watch, stop, collect the report.
pub fn launch(options: &LaunchOptions) -> anyhow::Result<LaunchResult> {
    let scenario = &options.scenario;
    let run = &options.run_id;
    // First, before anything is written: a run id in use by a live run is refused, not shared
    // (two runs on one id read each other's topics, and the second one's cleanup removed the
    // first one's registration).
    let claim = RunClaim::take(run)?;
    if options.out.join("report.json").exists() {
        // Nothing is lost silently: the user reused a directory on purpose or by a typo. Said
        // here, once the run id is ours, so a refused run does not claim to have removed it.
        eprintln!(
            "fleet: warning: {} holds an earlier run; its files (report, recording, plots, logs, trees) are removed and this run's written in their place",
            options.out.display()
        );
    }
    std::fs::create_dir_all(&options.out)
        .with_context(|| format!("cannot create {}", options.out.display()))?;
    let log_dir = options.out.join("logs");
    std::fs::create_dir_all(&log_dir)
        .with_context(|| format!("cannot create {}", log_dir.display()))?;
    // A reused directory loses what an earlier run wrote there, and only that: its trees would
    // be drawn over this run's paths, its formation plot and other agents' logs would sit
    // beside this run's files as if they were this run's.
    remove_earlier_run(&options.out)?;
    // The children read the scenario from the run's own copy, so the run is self-contained and a
    // built-in name resolves the same way everywhere.
    let scenario_path = options.out.join("scenario.toml");
    std::fs::write(&scenario_path, &scenario.text)
        .with_context(|| format!("cannot write {}", scenario_path.display()))?;
    let registered = registered_scenario(run);
    std::fs::write(&registered, &scenario.text)
        .with_context(|| format!("cannot write {}", registered.display()))?;
    let clock_path = registered_clock(run);
    std::fs::write(&clock_path, run_clock(options).as_str())
        .with_context(|| format!("cannot write {}", clock_path.display()))?;
    let world_path = registered_world(run);
    let world_name = match options.world {
        WorldSource::Sim => "simulated",
        WorldSource::External => "external",
    };
    std::fs::write(&world_path, world_name)
        .with_context(|| format!("cannot write {}", world_path.display()))?;
    let result = launch_registered(options, &scenario_path, &log_dir);
    ipc_types::bus::remove_run_files(run);
    drop(claim);
    result
}

/// The clock the run's processes keep: an external world is always real time.
fn run_clock(options: &LaunchOptions) -> ipc_types::ClockMode {
    match options.world {
        WorldSource::External => ipc_types::ClockMode::Realtime,
        WorldSource::Sim => options.clock,
    }
}

fn launch_registered(
    options: &LaunchOptions,
    scenario_path: &Path,
    log_dir: &Path,
) -> anyhow::Result<LaunchResult> {
    let scenario = &options.scenario;
    let run = options.run_id.as_str().to_string();
    let (tx, rx) = channel();
    forward_signals(tx.clone());
    let exe = std::env::current_exe().context("cannot find the fleet executable")?;
    let mut procs = Processes {
        children: Vec::new(),
        tx,
        exe,
        log_dir: log_dir.to_path_buf(),
    };
    let scenario_arg = scenario_path.display().to_string();
    let clock = run_clock(options);
    let startup = Duration::from_secs(60);

    let mut bridge_idx = None;
    if let Some(link) = &options.part.bridge {
        // First, so that what the other hosts publish from the start reaches this host's
        // processes (a lockstep world waits for every agent's hello).
        let BridgeLink {
            listen,
            connect,
            inject_delay,
            delay_topics,
        } = link.clone();
        let args = bridge::cli::BridgeArgs {
            run_id: run.clone(),
            scenario: Some(scenario_arg.clone()),
            listen,
            connect,
            zenoh_config: None,
            multicast: false,
            report: Some(options.out.join(BRIDGE_FILE)),
            inject_delay,
            delay_topics,
        };
        let idx = procs.spawn("bridge", "bridge", &args.to_args())?;
        await_ready(&mut procs, &rx, idx, startup)?;
        bridge_idx = Some(idx);
    }
    let world_idx = if options.world == WorldSource::Sim && !options.part.no_world {
        let lockstep = clock == ClockMode::Lockstep;
        let args = world::cli::WorldArgs {
            scenario: scenario_arg.clone(),
            run_id: run.clone(),
            clock,
            agent_timeout: options.agent_timeout,
            startup_timeout: WORLD_STARTUP_TIMEOUT,
            monitor_sync: lockstep,
            timing_out: (!lockstep).then(|| options.out.join(TIMING_FILE)),
        };
        let idx = procs.spawn("world", "world", &args.to_args())?;
        await_ready(&mut procs, &rx, idx, startup)?;
        Some(idx)
    } else {
        None
    };
    // No world publishes the clock of an external world's run: the launcher says when it ends.
    let mut run_end = if options.world == WorldSource::External && !options.part.no_monitor {
        Some(RunEnd::open(&options.run_id, scenario)?)
    } else {
        None
    };
    let source = if options.world == WorldSource::Sim {
        Source::Truth
    } else {
        Source::States
    };
    let monitor_idx = if options.part.no_monitor {
        None
    } else {
        let args = monitor::cli::MonitorArgs {
            run_id: run.clone(),
            scenario: Some(scenario_arg.clone()),
            out: Some(options.out.clone()),
            sync: clock == ClockMode::Lockstep && world_idx.is_some(),
            source,
            clock: Some(clock),
            progress_every: MONITOR_PROGRESS_EVERY,
            // No world to declare a silent agent dead: the monitor declares a silent robot so.
            robot_timeout: (source == Source::States).then_some(options.agent_timeout),
            plans: options.plans,
            rerun: options.rerun.clone(),
        };
        let idx = procs.spawn("monitor", "monitor", &args.to_args())?;
        await_ready(&mut procs, &rx, idx, startup)?;
        Some(idx)
    };
    for a in scenario
        .agents
        .iter()
        .filter(|a| options.part.has_agent(a.id))
    {
        let args = agent::cli::AgentArgs {
            scenario: scenario_arg.clone(),
            id: a.id,
            run_id: run.clone(),
            clock,
            tree_out: options.draw_tree.then(|| options.out.clone()),
        };
        procs.spawn(&format!("agent {}", a.id), "agent", &args.to_args())?;
    }
    if options.world == WorldSource::External {
        // Nothing moves until the robots publish: say what the run is waiting for.
        eprintln!(
            "fleet: no simulated world: waiting for the robots' state and perception on run id \
             {run} (fleet/{run}/...; see docs/contract.md)"
        );
    }

    let mut progress = Progress::new(options.progress, scenario.agents.len());
    let mut crashed = Vec::new();
    let mut interrupted = false;
    let mut wind_down: Option<Instant> = None;
    // The robots' time of the monitor's latest progress line.
    let mut last_time = 0.0;
    while procs.running() > 0 {
        let timeout = match wind_down {
            Some(deadline) => deadline.saturating_duration_since(Instant::now()),
            None => Duration::from_secs(3600),
        };
        match rx.recv_timeout(timeout) {
            Ok(Msg::Line(i, line)) if Some(i) == monitor_idx => {
                if let Some(t) = progress_time(&line) {
                    last_time = t;
                }
                narrate(&mut progress, &line)
            }
            Ok(Msg::Line(..)) => {}
            Ok(Msg::Exited(i, status)) => {
                procs.children[i].status = Some(status);
                let name = procs.children[i].name.clone();
                let states_from_elsewhere =
                    options.world == WorldSource::Sim && world_idx.is_none();
                if Some(i) == bridge_idx
                    && states_from_elsewhere
                    && !status.success()
                    && wind_down.is_none()
                    && !interrupted
                {
                    // Cut off from the world's host, this host's agents would wait for states
                    // for ever: its part ends, and the world's host sees them go silent and
                    // declares them dead. A host with the world goes on without the others.
                    progress.say(&format!(
                        "fleet: the bridge failed ({}): this host's part of the run stops",
                        describe(&status)
                    ));
                    procs.signal_all(libc::SIGTERM);
                    wind_down = Some(Instant::now() + Duration::from_secs(10));
                }
                if !status.success() && !interrupted {
                    progress.say(&format!(
                        "fleet: {name} crashed ({}); its log {}:\n{}",
                        describe(&status),
                        procs.children[i].log.display(),
                        procs.log_tail(i)
                    ));
                    crashed.push((name.clone(), describe(&status)));
                    // Without the world or the monitor the run cannot go on; a dead agent is a
                    // robot gone quiet: the world brakes its car and the run continues.
                    if Some(i) == world_idx || Some(i) == monitor_idx {
                        procs.signal_all(libc::SIGTERM);
                        wind_down.get_or_insert(Instant::now() + Duration::from_secs(10));
                    }
                }
                if Some(i) == monitor_idx {
                    // The report is written: the run is over for everyone, and a robot's driver
                    // hears it first.
                    if let Some(end) = run_end.as_mut() {
                        let (phase, time) = run_end_of(&options.out, last_time);
                        end.announce(
                            if interrupted {
                                RunPhase::Interrupted
                            } else {
                                phase
                            },
                            time,
                        );
                    }
                    procs.signal_all(libc::SIGTERM);
                    wind_down.get_or_insert(Instant::now() + Duration::from_secs(10));
                }
            }
            Ok(Msg::Signal(sig)) => {
                if !interrupted {
                    interrupted = true;
                    progress.say(&format!("fleet: signal {sig}: stopping the run"));
                    if let Some(end) = run_end.as_mut() {
                        end.announce(RunPhase::Interrupted, last_time);
                    }
                    procs.signal_all(libc::SIGTERM);
                    wind_down = Some(Instant::now() + Duration::from_secs(10));
                }
            }
            Err(RecvTimeoutError::Timeout) => {
                progress.say("fleet: processes still running after the run ended: killing them");
                procs.signal_all(libc::SIGKILL);
                wind_down = Some(Instant::now() + Duration::from_secs(5));
            }
            Err(RecvTimeoutError::Disconnected) => break,
        }
    }
    progress.finish();
    if let Some(end) = run_end.as_mut() {
        // However the loop ended, the run is over.
        end.announce(RunPhase::Interrupted, last_time);
    }
    await_port_holders(&options.run_id, run_end.as_ref().map(|end| &end.bus), &rx);
    drop(run_end);
    if options.draw_tree {
        if let Err(e) = draw_trees(&options.out, options.plans) {
            eprintln!("fleet: cannot draw the trees: {e:#}");
        }
    }
    let report_path = options.out.join("report.json");
    let report = std::fs::read_to_string(&report_path)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .map(|r| with_timing(r, &options.out, &report_path));
    if report.is_some() {
        // The page reads the report's summary, so it comes after the real-time figures.
        if let Err(e) = export::replay::write_for(&options.out) {
            eprintln!("fleet: cannot write replay.html: {e}");
        }
    }
    Ok(LaunchResult {
        report,
        report_path,
        crashed,
        interrupted,
        reported_elsewhere: options.part.no_monitor,
    })
}

/// Seconds the world waits for every agent's hello (the world's own default).
const WORLD_STARTUP_TIMEOUT: f64 = 60.0;

/// Simulated seconds between the monitor's progress lines, which the progress bar follows (the
/// monitor's own default).
const MONITOR_PROGRESS_EVERY: f64 = 1.0;

/// A fresh run id: `f<pid>-<microseconds since the epoch, last 9 digits>`.
pub fn fresh_run_id() -> RunId {
    let micros = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_micros() % 1_000_000_000)
        .unwrap_or(0);
    RunId::new(&format!("f{}-{micros}", std::process::id())).unwrap_or_else(|_| fallback_run_id())
}

fn fallback_run_id() -> RunId {
    // "f" followed by digits and a dash is always a valid run id; this is never reached.
    RunId::new("f0").expect("constant run id is valid")
}

/// The exit code for a finished launch.
pub fn exit_code(result: &LaunchResult) -> std::process::ExitCode {
    if result.interrupted {
        return std::process::ExitCode::from(exit::INTERRUPTED);
    }
    let Some(report) = &result.report else {
        // The monitor ran on another host: this host's part went well if nothing crashed.
        if result.reported_elsewhere && result.crashed.is_empty() {
            return std::process::ExitCode::SUCCESS;
        }
        return std::process::ExitCode::from(exit::BAD_INPUT);
    };
    let infra_crash = result
        .crashed
        .iter()
        .any(|(name, _)| name == "world" || name == "monitor");
    if infra_crash {
        return std::process::ExitCode::from(exit::BAD_INPUT);
    }
    let collisions = report["summary"]["collisions"].as_u64().unwrap_or(0) as u32;
    let all = report["summary"]["agents_at_goal"].as_u64() == report["summary"]["agents"].as_u64();
    exit::for_outcome(collisions, all)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_reused_run_directory_loses_what_a_run_wrote_and_nothing_else() {
        let dir = std::env::temp_dir().join(format!("fleet-reuse-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("logs")).unwrap();
        let ours = [
            "tree-1.json",
            "tree-12.json",
            "report.json",
            "recording.bin",
            "scenario.toml",
            "paths.svg",
            "speed.svg",
            "formation.svg",
            "replay.html",
            "logs/agent-2.log",
            "logs/agent-14.log",
            "logs/world.log",
            "logs/monitor.log",
        ];
        let theirs = [
            "tree-.json",
            "tree-a.json",
            "notes.txt",
            "report.json.bak",
            "logs/agent-.log",
            "logs/mine.log",
        ];
        for f in ours.iter().chain(&theirs) {
            std::fs::write(dir.join(f), "{}").unwrap();
        }
        remove_earlier_run(&dir).unwrap();
        let present = |f: &&str| dir.join(f).exists();
        let (kept, removed): (Vec<&str>, Vec<&str>) = (
            theirs.iter().copied().filter(present).collect(),
            ours.iter().copied().filter(present).collect(),
        );
        std::fs::remove_dir_all(&dir).unwrap();
        assert_eq!(kept, theirs);
        assert!(removed.is_empty(), "left behind: {removed:?}");
        // A directory without logs yet is fine.
        let fresh = std::env::temp_dir().join(format!("fleet-fresh-{}", std::process::id()));
        std::fs::create_dir_all(&fresh).unwrap();
        let made = remove_earlier_run(&fresh);
        std::fs::remove_dir_all(&fresh).unwrap();
        assert!(made.is_ok(), "{made:?}");
    }
}
