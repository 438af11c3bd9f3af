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

enum Msg {
    Exited(usize, ExitStatus),
    Line(usize, String),
    Signal(i32),
}

struct Child {
    name: String,
    pid: libc::pid_t,
    log: PathBuf,
    status: Option<ExitStatus>,
}

/// Where the signal thread sends SIGINT/SIGTERM: the launch under way, if any.
static SIGNAL_SINK: std::sync::Mutex<Option<Sender<Msg>>> = std::sync::Mutex::new(None);

/// Blocks SIGINT and SIGTERM in this thread (and so in threads spawned after) and turns them into
/// messages to the current launch, from one thread started once per process (a process that
/// launches several runs, like `fleet experiment`, must not leave a stale thread that swallows
/// the next signal); children get the signals unblocked again before `exec`.
fn forward_signals(tx: Sender<Msg>) {
    static STARTED: std::sync::Once = std::sync::Once::new();
    if let Ok(mut sink) = SIGNAL_SINK.lock() {
        *sink = Some(tx);
    }
    // SAFETY: plain POSIX signal-mask calls on a zeroed, then filled, sigset_t.
    unsafe {
        let mut set: libc::sigset_t = std::mem::zeroed();
        libc::sigemptyset(&mut set);
        libc::sigaddset(&mut set, libc::SIGINT);
        libc::sigaddset(&mut set, libc::SIGTERM);
        libc::pthread_sigmask(libc::SIG_BLOCK, &set, std::ptr::null_mut());
        STARTED.call_once(|| {
            std::thread::spawn(move || loop {
                let mut sig: libc::c_int = 0;
                if libc::sigwait(&set, &mut sig) == 0 {
                    if let Ok(sink) = SIGNAL_SINK.lock() {
                        if let Some(tx) = sink.as_ref() {
                            let _ = tx.send(Msg::Signal(sig));
                        }
                    }
                }
            });
        });
    }
}

struct Processes {
    children: Vec<Child>,
    tx: Sender<Msg>,
    exe: PathBuf,
    log_dir: PathBuf,
}

impl Processes {
    fn spawn(&mut self, name: &str, subcommand: &str, args: &[String]) -> anyhow::Result<usize> {
        let log = self.log_dir.join(format!("{}.log", name.replace(' ', "-")));
        let log_file = std::fs::File::create(&log)
            .with_context(|| format!("cannot create {}", log.display()))?;
        let mut cmd = Command::new(&self.exe);
        cmd.arg(subcommand)
            .args(args)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::from(log_file));
        // SAFETY: only async-signal-safe calls between fork and exec.
        unsafe {
            cmd.pre_exec(|| {
                // Die with the launcher, however it dies.
                libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL);
                let mut set: libc::sigset_t = std::mem::zeroed();
                libc::sigemptyset(&mut set);
                libc::sigaddset(&mut set, libc::SIGINT);
                libc::sigaddset(&mut set, libc::SIGTERM);
                libc::pthread_sigmask(libc::SIG_UNBLOCK, &set, std::ptr::null_mut());
                Ok(())
            });
        }
        let mut child = cmd
            .spawn()
            .with_context(|| format!("cannot start {name} ({})", self.exe.display()))?;
        let idx = self.children.len();
        let stdout = child.stdout.take();
        let tx = self.tx.clone();
        if let Some(stdout) = stdout {
            let tx = tx.clone();
            std::thread::spawn(move || {
                for line in BufReader::new(stdout).lines() {
                    let Ok(line) = line else { break };
                    if tx.send(Msg::Line(idx, line)).is_err() {
                        break;
                    }
                }
            });
        }
        let pid = child.id() as libc::pid_t;
        std::thread::spawn(move || {
            if let Ok(status) = child.wait() {
                let _ = tx.send(Msg::Exited(idx, status));
            }
        });
        self.children.push(Child {
            name: name.to_string(),
            pid,
            log,
            status: None,
        });
        Ok(idx)
    }

    fn signal_all(&self, sig: libc::c_int) {
        for c in self.children.iter().filter(|c| c.status.is_none()) {
            // SAFETY: kill(2) on a child we spawned and have not yet reaped.
            unsafe {
                libc::kill(c.pid, sig);
            }
        }
    }

    fn running(&self) -> usize {
        self.children.iter().filter(|c| c.status.is_none()).count()
    }

    fn log_tail(&self, idx: usize) -> String {
        let text = std::fs::read_to_string(&self.children[idx].log).unwrap_or_default();
        let lines: Vec<&str> = text.lines().collect();
        lines[lines.len().saturating_sub(8)..].join("\n")
    }
}

impl Drop for Processes {
    /// Whatever path leaves the launcher, nothing it started keeps running.
    fn drop(&mut self) {
        if self.running() == 0 {
            return;
        }
        self.signal_all(libc::SIGTERM);
        let deadline = Instant::now() + Duration::from_secs(3);
        while self.running() > 0 && Instant::now() < deadline {
            for c in &mut self.children {
                if c.status.is_none() {
                    let mut status: libc::c_int = 0;
                    // SAFETY: non-blocking waitpid on our own child.
                    let r = unsafe { libc::waitpid(c.pid, &mut status, libc::WNOHANG) };
                    if r == c.pid || r < 0 {
                        c.status = Some(std::os::unix::process::ExitStatusExt::from_raw(status));
                    }
                }
            }
            // Polling a handful of pids while they shut down; nothing else is waited on here.
            std::thread::yield_now();
        }
        self.signal_all(libc::SIGKILL);
    }
}

fn describe(status: &ExitStatus) -> String {
    use std::os::unix::process::ExitStatusExt;
    match (status.code(), status.signal()) {
        (Some(code), _) => format!("exit code {code}"),
        (None, Some(sig)) => format!("signal {sig}"),
        _ => "unknown status".to_string(),
    }
}

/// Waits for child `idx` to print `ready` (plain or as a JSON line).
fn await_ready(
    procs: &mut Processes,
    rx: &Receiver<Msg>,
    idx: usize,
    timeout: Duration,
) -> anyhow::Result<()> {
    let deadline = Instant::now() + timeout;
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        match rx.recv_timeout(left) {
            Ok(Msg::Line(i, line)) if i == idx => {
                if line.trim() == "ready" || line.contains("\"type\":\"ready\"") {
                    return Ok(());
                }
            }
            Ok(Msg::Line(..)) => {}
            Ok(Msg::Exited(i, status)) => {
                procs.children[i].status = Some(status);
                bail!(
                    "{} exited during start-up ({}); its log {}:\n{}",
                    procs.children[i].name,
                    describe(&status),
                    procs.children[i].log.display(),
                    procs.log_tail(i)
                );
            }
            Ok(Msg::Signal(_)) => bail!("interrupted during start-up"),
            Err(RecvTimeoutError::Timeout) => bail!(
                "{} did not start within {timeout:?}",
                procs.children[idx].name
            ),
            Err(RecvTimeoutError::Disconnected) => {
                bail!("lost contact with {}", procs.children[idx].name)
            }
        }
    }
}

/// The progress bar's steps: per mille of the way the cars have come.
const PROGRESS_STEPS: u64 = 1000;

/// The run's progress on the terminal: how far the cars have come (the bar, and its ETA, follow
/// the monitor's `done`: the cars' share of the way to their goals, not the scenario's
/// `duration`, which is only a cut-off), cars at goal, and simulated seconds per wall second.
struct Progress {
    bar: Option<ProgressBar>,
    plain: bool,
    next_plain: f64,
    agents: usize,
    started: Instant,
}

impl Progress {
    fn new(mode: ProgressMode, agents: usize) -> Self {
        let terminal = std::io::stderr().is_terminal();
        let bar = (mode == ProgressMode::Auto && terminal).then(|| {
            let bar = ProgressBar::new(PROGRESS_STEPS);
            if let Ok(style) = ProgressStyle::with_template(
                "{spinner} {msg} [{bar:30}] {percent:>3}% {elapsed_precise}, ETA {eta}",
            ) {
                bar.set_style(style.progress_chars("=> "));
            }
            bar
        });
        Self {
            bar,
            plain: mode == ProgressMode::Plain || (mode == ProgressMode::Auto && !terminal),
            next_plain: 0.0,
            agents,
            started: Instant::now(),
        }
    }

    /// The monitor's progress line: simulated time, cars at goal, the share of the way done.
    fn update(&mut self, time: f64, at_goal: u64, done: f64) {
        let wall = self.started.elapsed().as_secs_f64();
        let pace = if wall > 0.0 { time / wall } else { 0.0 };
        if let Some(bar) = &self.bar {
            bar.set_position((done.clamp(0.0, 1.0) * PROGRESS_STEPS as f64).round() as u64);
            bar.set_message(format!(
                "sim {time:7.1} s, at goal {at_goal}/{}, x{pace:.1} real time",
                self.agents
            ));
        } else if self.plain && time + 1e-9 >= self.next_plain {
            self.next_plain = time + 10.0;
            eprintln!(
                "fleet: t = {time:7.1} s, {at_goal}/{} agents at goal, {:.0} % of the way, \
                 {pace:.1} simulated s per s",
                self.agents,
                100.0 * done.clamp(0.0, 1.0)
            );
        }
    }

    fn say(&self, line: &str) {
        match &self.bar {
            Some(bar) => bar.println(line),
            None => {
                if self.plain {
                    eprintln!("{line}");
                }
            }
        }
    }

    fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}

fn narrate(progress: &mut Progress, line: &str) {
    let Ok(v) = serde_json::from_str::<serde_json::Value>(line) else {
        return;
    };
    match v["type"].as_str() {
        Some("progress") => progress.update(
            v["time"].as_f64().unwrap_or(0.0),
            v["at_goal"].as_u64().unwrap_or(0),
            v["done"].as_f64().unwrap_or(0.0),
        ),
        Some("collision") => progress.say(&format!(
            "fleet: COLLISION at t = {:.2} s: agent {} with {} {} at ({:.2}, {:.2})",
            v["time"].as_f64().unwrap_or(0.0),
            v["agent"],
            v["other"]["kind"].as_str().unwrap_or("?"),
            if v["other"]["id"].is_null() {
                String::new()
            } else {
                v["other"]["id"].to_string()
            },
            v["x"].as_f64().unwrap_or(0.0),
            v["y"].as_f64().unwrap_or(0.0),
        )),
        Some("silent") => progress.say(&format!(
            "fleet: robot {} published no state for {:.1} s: declared dead (is its driver running?)",
            v["robot"],
            v["seconds"].as_f64().unwrap_or(0.0),
        )),
        Some("event") => {
            let kind = v["kind"].as_str().unwrap_or("?");
            if kind != "goal_reached" {
                progress.say(&format!(
                    "fleet: {kind} at t = {:.2} s: agent {}{} {}",
                    v["time"].as_f64().unwrap_or(0.0),
                    v["agent"],
                    if v["other"].is_null() {
                        String::new()
                    } else {
                        format!(" (other: agent {})", v["other"])
                    },
                    v["text"].as_str().unwrap_or("")
                ));
            }
        }
        _ => {}
    }
}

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

/// The time of a monitor's progress line, if `line` is one.
fn progress_time(line: &str) -> Option<f64> {
    let v: serde_json::Value = serde_json::from_str(line).ok()?;
    (v["type"] == "progress").then(|| v["time"].as_f64())?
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

/// The lock every taking and giving back of a run id holds (an exclusive `flock` on
/// `<temp dir>/fleet-runs/.claims.lock`, released when the file is dropped): looking at a pid
/// file, finding its launcher dead, removing it and creating one's own are then one step, so a
/// launcher taking an id a dead one left cannot have its fresh claim removed by another taker
/// (or by `fleet clean`) that looked a moment before.
fn claims_lock() -> anyhow::Result<std::fs::File> {
    let registry = registry_dir();
    std::fs::create_dir_all(&registry)
        .with_context(|| format!("cannot create {}", registry.display()))?;
    let path = registry.join(".claims.lock");
    let file = match std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .open(&path)
    {
        Ok(f) => f,
        // Another user's lock file: a lock needs no write access.
        Err(e) if e.kind() == std::io::ErrorKind::PermissionDenied => {
            std::fs::File::open(&path).with_context(|| format!("cannot open {}", path.display()))?
        }
        Err(e) => return Err(e).with_context(|| format!("cannot open {}", path.display())),
    };
    file.lock()
        .with_context(|| format!("cannot lock {}", path.display()))?;
    Ok(file)
}

/// A run id held by this launcher: `launcher.pid` in the run's registration directory
/// ([`registered_scenario`]), created exclusively under [`claims_lock`], so two launchers cannot
/// both hold the id. Dropping it removes the registration directory.
struct RunClaim {
    dir: PathBuf,
    /// Files of a dead holder's run removed when the id was taken.
    cleared: usize,
}

impl RunClaim {
    fn take(run: &RunId) -> anyhow::Result<Self> {
        let dir = registration_dir(run);
        let _lock = claims_lock()?;
        std::fs::create_dir_all(&dir)
            .with_context(|| format!("cannot create {}", dir.display()))?;
        let pid_path = registered_launcher(run);
        // Twice at most: a stale claim is removed once, then the id is taken.
        let mut cleared = 0;
        for _ in 0..2 {
            match std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(&pid_path)
            {
                Ok(mut f) => {
                    use std::io::Write as _;
                    write!(f, "{}", runtime::registration::launcher_record())
                        .with_context(|| format!("cannot write {}", pid_path.display()))?;
                    return Ok(Self { dir, cleared });
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    if let Some(pid) = live_launcher(run) {
                        bail!(
                            "run id {run} is in use by a live run (launcher pid {pid}); give \
                             this run another --run-id"
                        );
                    }
                    // The launcher that held it died without cleaning up (kill -9, say): its
                    // leftovers go, and the id is free.
                    let _ = std::fs::remove_file(&pid_path);
                    cleared += ipc_types::bus::remove_run_files(run);
                }
                Err(e) => {
                    return Err(e).with_context(|| format!("cannot create {}", pid_path.display()))
                }
            }
        }
        bail!(
            "cannot claim run id {run}: {} keeps reappearing",
            pid_path.display()
        )
    }
}

impl Drop for RunClaim {
    fn drop(&mut self) {
        // Under the lock, so a launcher taking the id next finds it wholly there or wholly gone.
        let _lock = claims_lock();
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// What [`clean`] did (or, dry, would do) with one registered run.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum CleanOutcome {
    /// Its launcher is gone: the registration and this many iceoryx2 files were removed.
    Removed(usize),
    /// Dry run: its launcher is gone, and it would be removed.
    WouldRemove,
    /// Its launcher (this pid) is alive: left alone.
    InUse(i32),
    /// Registered less than the minimum age ago: a launcher may be starting, so it is left
    /// alone.
    TooYoung,
    /// Not a directory of its own (a symbolic link, say): left alone.
    NotARegistration,
    /// Its launcher is gone, but it could not be removed (the reason).
    Failed(String),
}

/// Removes what runs whose launcher died without cleaning up (`kill -9`, a crash) left
/// behind: their registrations (`<temp dir>/fleet-runs/<id>`) and their iceoryx2 files in
/// `/dev/shm` and iceoryx2's root. Only the runs named in `only` (all registered ones when it
/// is empty), and never one whose launcher is alive, nor one registered less than `min_age`
/// ago (a launcher may be taking the id then), nor a symbolic link. A dead run is taken like a
/// launcher takes it ([`RunClaim`], under [`claims_lock`]), so a launcher starting with the same
/// id at that moment is refused rather than robbed. Returns each run looked at, in id order;
/// `Err` when the registry cannot be read.
pub fn clean(
    only: &[RunId],
    min_age: Duration,
    dry_run: bool,
) -> anyhow::Result<Vec<(RunId, CleanOutcome)>> {
    let registry = registry_dir();
    let mut runs: Vec<RunId> = if only.is_empty() {
        match std::fs::read_dir(&registry) {
            // The entry's own type, not what a symbolic link points at.
            Ok(entries) => entries
                .flatten()
                .filter(|e| e.file_type().is_ok_and(|t| t.is_dir()))
                .filter_map(|e| RunId::new(&e.file_name().to_string_lossy()).ok())
                .collect(),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Vec::new(),
            Err(e) => return Err(e).with_context(|| format!("cannot read {}", registry.display())),
        }
    } else {
        only.to_vec()
    };
    runs.sort_by(|a, b| a.as_str().cmp(b.as_str()));
    runs.dedup();
    let mut done = Vec::new();
    for run in runs {
        let dir = registration_dir(&run);
        match std::fs::symlink_metadata(&dir) {
            Err(_) => continue,
            Ok(m) if !m.is_dir() => {
                done.push((run, CleanOutcome::NotARegistration));
                continue;
            }
            Ok(_) => {}
        }
        if let Some(pid) = live_launcher(&run) {
            done.push((run, CleanOutcome::InUse(pid)));
            continue;
        }
        let pid_path = registered_launcher(&run);
        let age = |p: &Path| {
            std::fs::metadata(p)
                .and_then(|m| m.modified())
                .ok()
                .and_then(|t| t.elapsed().ok())
        };
        // A launcher between creating its pid file and writing its pid is inside the claims
        // lock, and `RunClaim::take` waits for it; an old empty pid file is a launcher that died
        // there.
        let young = match (age(&pid_path), age(&dir)) {
            (Some(a), _) | (None, Some(a)) => a < min_age,
            (None, None) => false,
        };
        if young {
            done.push((run, CleanOutcome::TooYoung));
            continue;
        }
        if dry_run {
            done.push((run, CleanOutcome::WouldRemove));
            continue;
        }
        match RunClaim::take(&run) {
            Ok(claim) => {
                // Held now: no launcher can take the id while its files go.
                let removed = claim.cleared + ipc_types::bus::remove_run_files(&run);
                drop(claim);
                done.push((run, CleanOutcome::Removed(removed)));
            }
            Err(e) => {
                let outcome = match live_launcher(&run) {
                    // Taken by a launcher since it was looked at.
                    Some(pid) => CleanOutcome::InUse(pid),
                    None => CleanOutcome::Failed(format!("{e:#}")),
                };
                done.push((run, outcome));
            }
        }
    }
    Ok(done)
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

/// The simulated world's real-time figures (how soon the commands came), merged into the report.
const TIMING_FILE: &str = "realtime.json";

/// Seconds the world waits for every agent's hello (the world's own default).
const WORLD_STARTUP_TIMEOUT: f64 = 60.0;

/// Simulated seconds between the monitor's progress lines, which the progress bar follows (the
/// monitor's own default).
const MONITOR_PROGRESS_EVERY: f64 = 1.0;

/// What this host's bridge forwarded, in the run's directory.
const BRIDGE_FILE: &str = "bridge.json";

/// `report` with the world's real-time figures from `out`'s [`TIMING_FILE`] as its `realtime`
/// section, written back to `report_path` (unchanged when there are none: lockstep, an external
/// world).
fn with_timing(mut report: serde_json::Value, out: &Path, report_path: &Path) -> serde_json::Value {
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
const RUN_FILES: [&str; 8] = [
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
fn remove_earlier_run(out: &Path) -> anyhow::Result<()> {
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
fn is_log_file(name: &str) -> bool {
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
struct TreeFile {
    edges: Vec<[f64; 4]>,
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
