//! `fleet bench bus`: what the bus and the processes cost, as a table.
//!
//! * Latency: this process plays the world and publishes states to N peer processes (`fleet
//!   bench-peer`, hidden), each of which also publishes trajectories that all the others receive.
//!   Every message carries its send time (CLOCK_MONOTONIC, shared by all processes of the
//!   machine) in `header.sim_time`; receivers measure one-way latency, woken by the paired event
//!   service as in a real run.
//! * Lockstep speed, resident memory and shared memory: a real `fleet run` of N cars on parallel
//!   routes, read back from its report and its processes' logs.
//!
//! Targets (issue 2): state latency p99 under 0.2 ms at 16 agents; lockstep at least 50
//! simulated seconds per wall second for four cars; an agent process under 32 MiB resident. They
//! are printed next to the figures; nothing here asserts on time (the machine is shared).

use crate::launcher::{fresh_run_id, launch, LaunchOptions};
use crate::table::emit;
use anyhow::{bail, Context};
use ipc_types::bus::Bus;
use ipc_types::names::RunId;
use ipc_types::{Header, Inbox, Outbox, RobotState, Trajectory, TrajectoryPoint, WaitOutcome};
use std::fmt::Write as _;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

/// Monotonic time in seconds, comparable between processes of one machine.
pub(crate) fn now() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes into the timespec we own.
    unsafe {
        libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts);
    }
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

/// A state with this flag ends the peers.
pub(crate) const STOP_FLAG: u32 = 1 << 31;

/// The first measured tick: states and trajectories of earlier ticks (a warm-up, until a
/// bridge carries every topic) are not counted.
pub(crate) const MEASURED_FROM: u64 = 1_000_000;

/// One latency measurement.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Latency {
    /// Agents in the run.
    pub agents: usize,
    /// Samples.
    pub samples: usize,
    /// Median, microseconds.
    pub p50_us: f64,
    /// 99th percentile, microseconds.
    pub p99_us: f64,
}

/// The latency figures of samples in seconds; `None` when there are none.
pub(crate) fn percentiles(agents: usize, mut v: Vec<f64>) -> Option<Latency> {
    v.sort_by(f64::total_cmp);
    let last = v.len().checked_sub(1)?;
    let at = |q: f64| v[(last as f64 * q).round() as usize] * 1e6;
    Some(Latency {
        agents,
        samples: v.len(),
        p50_us: at(0.5),
        p99_us: at(0.99),
    })
}

/// The peer side (`fleet bench-peer`): receives states, publishes a trajectory when it is its
/// turn, receives the others' trajectories, prints its latencies (of measured ticks, from
/// [`MEASURED_FROM`] on) and how many trajectories it published then as one JSON line at the
/// end.
pub fn peer(run: &str, id: u32, agents: usize) -> anyhow::Result<()> {
    let run = RunId::new(run)?;
    let ids: Vec<u32> = (1..=agents as u32).collect();
    let bus = Bus::open(&run, agents, &format!("bench-peer-{id}"))?;
    let states: Inbox<RobotState> = bus.inbox(&run.robot_state(id), 8)?;
    let mut mine: Outbox<Trajectory> = bus.outbox(&run.agent_trajectory(id), id)?;
    let others: Vec<Inbox<Trajectory>> = ids
        .iter()
        .filter(|o| **o != id)
        .map(|o| bus.inbox(&run.agent_trajectory(*o), 8))
        .collect::<Result<_, _>>()?;
    println!("ready");
    let mut traj = Trajectory {
        agent: id,
        length: 3.0,
        width: 1.6,
        ..Trajectory::default()
    };
    traj.set_points(&[TrajectoryPoint::default(); 250]);
    let (mut state_lat, mut traj_lat) = (Vec::new(), Vec::new());
    let mut published = 0u64;
    let mut wakers: Vec<&dyn ipc_types::bus::Wakeable> = vec![&states];
    wakers.extend(others.iter().map(|o| o as &dyn ipc_types::bus::Wakeable));
    let waiter = bus.waiter(&wakers)?;
    'run: loop {
        if waiter.wait(Duration::from_secs(10))? != WaitOutcome::Notified {
            break;
        }
        while let Some(s) = states.receive(&ids)? {
            let t = now();
            if s.flags & STOP_FLAG != 0 {
                break 'run;
            }
            let measured = s.header.tick >= MEASURED_FROM;
            if measured {
                state_lat.push(t - s.header.sim_time);
            }
            // Every 5th tick one agent, in turn, publishes a full-size trajectory to all others.
            if s.header.tick % 5 == 0 && (s.header.tick / 5) % agents as u64 == (id - 1) as u64 {
                traj.header = Header {
                    sim_time: now(),
                    tick: s.header.tick,
                    ..Header::default()
                };
                mine.send(&traj)?;
                published += u64::from(measured);
            }
        }
        for o in &others {
            while let Some(t) = o.receive(&ids)? {
                if t.header.tick >= MEASURED_FROM {
                    traj_lat.push(now() - t.header.sim_time);
                }
            }
        }
    }
    println!(
        "{}",
        serde_json::json!({"state": state_lat, "trajectory": traj_lat, "published": published})
    );
    Ok(())
}

/// Latency of states (world to agent) and trajectories (agent to all others) with `agents` peers;
/// a single agent has nobody to send its trajectory to, so no trajectory figure.
fn latency(agents: usize, ticks: u64) -> anyhow::Result<(Latency, Option<Latency>)> {
    let run = fresh_run_id();
    let ids: Vec<u32> = (1..=agents as u32).collect();
    let exe = std::env::current_exe().context("cannot find the fleet executable")?;
    let bus = Bus::open(&run, agents, "bench-world")?;
    let mut outs: Vec<Outbox<RobotState>> = ids
        .iter()
        .map(|id| bus.outbox(&run.robot_state(*id), 0))
        .collect::<Result<_, _>>()?;
    let peers = ids
        .iter()
        .map(|id| Peer::start(&exe, &run, *id, agents, None))
        .collect::<anyhow::Result<Vec<_>>>()?;
    for tick in MEASURED_FROM..MEASURED_FROM + ticks {
        for (i, out) in outs.iter_mut().enumerate() {
            let msg = RobotState {
                header: Header {
                    sim_time: now(),
                    tick,
                    ..Header::default()
                },
                id: ids[i],
                flags: 1,
                ..RobotState::default()
            };
            out.send(&msg)?;
        }
        // Pacing at 1 kHz, well above the 25 Hz of a run, so the run is short; the peers are
        // woken by events, not by this interval.
        if bus.sleep(Duration::from_millis(1)) == WaitOutcome::Terminate {
            bail!("interrupted");
        }
    }
    for (i, out) in outs.iter_mut().enumerate() {
        out.send(&RobotState {
            id: ids[i],
            flags: STOP_FLAG,
            ..RobotState::default()
        })?;
    }
    let (mut state, mut traj) = (Vec::new(), Vec::new());
    for peer in peers {
        let r = peer.finish()?;
        state.extend(r.state);
        traj.extend(r.trajectory);
    }
    drop(outs);
    drop(bus);
    ipc_types::bus::remove_run_files(&run);
    let state = percentiles(agents, state).context("the bench peers received no state")?;
    let traj = percentiles(agents, traj);
    if traj.is_none() && agents > 1 {
        bail!("the bench peers received no trajectory");
    }
    Ok((state, traj))
}

/// The fleet executable `exe` as a command, in fleet domain `domain` if given.
pub(crate) fn fleet_in(exe: &Path, domain: Option<&str>) -> Command {
    let mut command = Command::new(exe);
    if let Some(d) = domain {
        command.env("FLEET_DOMAIN", d);
    }
    command
}

/// A running `fleet bench-peer`.
pub(crate) struct Peer {
    child: std::process::Child,
    out: BufReader<std::process::ChildStdout>,
}

/// What a peer measured.
pub(crate) struct PeerReport {
    /// State latencies, s.
    pub state: Vec<f64>,
    /// Latencies of the other peers' trajectories, s.
    pub trajectory: Vec<f64>,
    /// Trajectories it published in the measured ticks.
    pub published: u64,
}

impl Peer {
    /// Starts peer `id` of `agents` on run `run` (in fleet domain `domain`, if given) and waits
    /// until its ports are open.
    pub(crate) fn start(
        exe: &Path,
        run: &RunId,
        id: u32,
        agents: usize,
        domain: Option<&str>,
    ) -> anyhow::Result<Self> {
        let mut child = fleet_in(exe, domain)
            .args(["bench-peer", "--run-id", run.as_str(), "--id"])
            .args([id.to_string(), "--agents".into(), agents.to_string()])
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .context("cannot start a bench peer")?;
        let mut out = BufReader::new(child.stdout.take().context("peer stdout")?);
        let mut line = String::new();
        out.read_line(&mut line)?;
        if line.trim() != "ready" {
            bail!("bench peer {id} did not start: {line}");
        }
        Ok(Self { child, out })
    }

    /// Its figures, once a stop state reached it.
    pub(crate) fn finish(mut self) -> anyhow::Result<PeerReport> {
        let mut line = String::new();
        self.out.read_line(&mut line)?;
        let v: serde_json::Value = serde_json::from_str(&line).context("bench peer report")?;
        let seconds = |key: &str| -> Vec<f64> {
            v[key]
                .as_array()
                .into_iter()
                .flatten()
                .filter_map(|x| x.as_f64())
                .collect()
        };
        let report = PeerReport {
            state: seconds("state"),
            trajectory: seconds("trajectory"),
            published: v["published"].as_u64().unwrap_or(0),
        };
        self.child.wait()?;
        Ok(report)
    }
}

/// `agents` cars on parallel straight routes 5 m apart, 40 m long.
pub(crate) fn lanes_scenario(agents: usize) -> String {
    let mut s = format!(
        "name = \"bench-{agents}-lanes\"\nseed = 1\nduration = 60.0\n\n[world]\nbounds = [-10.0, -10.0, 60.0, {}]\n",
        5.0 * agents as f64 + 5.0
    );
    for i in 0..agents {
        let y = 5.0 * i as f64;
        s.push_str(&format!(
            "\n[[agent]]\nid = {}\nstart = {{ x = 0.0, y = {y}, theta = 0.0 }}\ngoal = {{ x = 40.0, y = {y} }}\nroute = [[40.0, {y}]]\n",
            i + 1
        ));
    }
    s
}

/// What a real lockstep run of `agents` cars costs.
#[derive(Debug, Clone, serde::Serialize)]
pub struct RunCost {
    /// Agents.
    pub agents: usize,
    /// Simulated seconds per wall-clock second (the monitor's wall time).
    pub sim_per_wall: f64,
    /// Peak resident memory of the world, KiB.
    pub world_kib: u64,
    /// Peak resident memory of the monitor, KiB.
    pub monitor_kib: u64,
    /// Largest peak resident memory of an agent, KiB.
    pub agent_kib: u64,
    /// Shared memory the run held once every process was up, bytes.
    pub shm_bytes: u64,
}

/// The first number after `label` on a line of the log at `path`, largest if several; an error
/// naming the log when it has none (a figure of 0 would read as a measurement).
fn figure_from_log(path: &Path, label: &str) -> anyhow::Result<u64> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read the bench run's log {}", path.display()))?;
    text.lines()
        .filter_map(|l| l.split(label).nth(1))
        .filter_map(|rest| rest.split_whitespace().next()?.parse().ok())
        .max()
        .with_context(|| format!("{} has no line with \"{label}\"", path.display()))
}

fn peak_from_log(path: &Path) -> anyhow::Result<u64> {
    figure_from_log(path, "peak resident memory: ")
}

fn run_cost(agents: usize, dir: &Path) -> anyhow::Result<RunCost> {
    let text = lanes_scenario(agents);
    let scenario = scenarios::load_str(&text, &format!("bench-{agents}-lanes"))?;
    let out = dir.join(format!("lanes-{agents}"));
    let options = LaunchOptions::quiet_lockstep(scenario, out.clone());
    let result = launch(&options)?;
    let report = result.report.context("the bench run wrote no report")?;
    let logs = out.join("logs");
    let seconds = |field: &str| {
        report[field]
            .as_f64()
            .filter(|t| t.is_finite() && *t > 0.0)
            .with_context(|| format!("the bench run's report has no positive {field}"))
    };
    let mut agent_kib = 0;
    for i in 1..=agents {
        agent_kib = agent_kib.max(peak_from_log(&logs.join(format!("agent-{i}.log")))?);
    }
    Ok(RunCost {
        agents,
        sim_per_wall: seconds("sim_time")? / seconds("wall_time")?,
        world_kib: peak_from_log(&logs.join("world.log"))?,
        monitor_kib: peak_from_log(&logs.join("monitor.log"))?,
        agent_kib,
        shm_bytes: figure_from_log(&logs.join("world.log"), "shared memory of the run: ")?,
    })
}

/// Runs the bus benchmark and prints its table (or JSON).
pub fn bus(
    agent_counts: &[usize],
    ticks: u64,
    json: bool,
    dir: Option<PathBuf>,
) -> anyhow::Result<()> {
    // Without `--out` the runs are scratch: removed when the benchmark ends, failed or not.
    let (dir, scratch) = match dir {
        Some(dir) => (dir, None),
        None => {
            let dir = std::env::temp_dir().join(format!("fleet-bench-{}", std::process::id()));
            (dir.clone(), Some(ScratchDir(dir)))
        }
    };
    let mut rows = Vec::new();
    for &n in agent_counts {
        let (state, traj) = latency(n, ticks)?;
        let cost = run_cost(n, &dir)?;
        rows.push((state, traj, cost));
    }
    if json {
        let v: Vec<_> = rows
            .iter()
            .map(|(s, t, c)| serde_json::json!({"state_latency": s, "trajectory_latency": t, "run": c}))
            .collect();
        return emit(&format!("{}\n", serde_json::to_string_pretty(&v)?));
    }
    let mut out = String::new();
    writeln!(
        out,
        "fleet bench bus ({ticks} state ticks per agent count; targets below the table)"
    )?;
    writeln!(
        out,
        "{:>6} | {:>22} | {:>22} | {:>14} | {:>8} {:>8} {:>13} | {:>9}",
        "agents",
        "state p50/p99 [us]",
        "traj p50/p99 [us]",
        "lockstep [x]",
        "world",
        "monitor",
        "agent [MiB]",
        "shm [MiB]"
    )?;
    for (s, t, c) in &rows {
        let traj = match t {
            Some(t) => format!("{:>10.1} / {:>9.1}", t.p50_us, t.p99_us),
            None => format!("{:>22}", "- (one agent)"),
        };
        writeln!(
            out,
            "{:>6} | {:>10.1} / {:>9.1} | {traj} | {:>14.0} | {:>8.1} {:>8.1} {:>13.1} | {:>9.1}",
            s.agents,
            s.p50_us,
            s.p99_us,
            c.sim_per_wall,
            c.world_kib as f64 / 1024.0,
            c.monitor_kib as f64 / 1024.0,
            c.agent_kib as f64 / 1024.0,
            c.shm_bytes as f64 / (1024.0 * 1024.0),
        )?;
    }
    writeln!(
        out,
        "targets: state p99 < 200 us at 16 agents; lockstep >= 50x for 4 cars; agent < 32 MiB resident"
    )?;
    if scratch.is_none() {
        writeln!(out, "runs written to {}", dir.display())?;
    }
    emit(&out)
}

/// A directory removed when dropped.
struct ScratchDir(PathBuf);

impl Drop for ScratchDir {
    fn drop(&mut self) {
        // Nothing to report if it was never made.
        let _ = std::fs::remove_dir_all(&self.0);
    }
}
