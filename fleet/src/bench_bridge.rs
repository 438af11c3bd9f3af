//! `fleet bench bridge`: what `fleet bridge` adds to a message, against the same message on
//! shared memory.
//!
//! Per agent count, twice at the run's pace (states at `control_hz`, one full-size trajectory
//! every fifth tick, the peers taking turns, as `fleet bench bus` measures them): once with
//! every peer on this process's bus, once with the peers in another fleet domain (their own
//! shared memory, as on another host) joined to this one by two `fleet bridge` processes over
//! Zenoh on the loopback interface. States go from this process to the peers, through the
//! bridges; the peers' trajectories come back through them. Every message carries its send
//! time (CLOCK_MONOTONIC) in `header.sim_time`, so latency is one-way. Drops are messages sent
//! in the measured ticks that never arrived. Nothing here asserts on time: the machine is
//! shared; the target (issue 31: under 1 ms added to a state's p99 at 16 agents) is printed
//! beside the figures.

use crate::bench::{lanes_scenario, now, percentiles, Latency, Peer, MEASURED_FROM, STOP_FLAG};
use crate::launcher::fresh_run_id;
use crate::table::emit;
use anyhow::{bail, Context};
use ipc_types::bus::Bus;
use ipc_types::names::RunId;
use ipc_types::{Header, Inbox, Outbox, RobotState, Trajectory, WaitOutcome};
use serde::Serialize;
use std::fmt::Write as _;
use std::io::{BufRead, BufReader};
use std::mem::size_of;
use std::path::Path;
use std::process::{Child, Stdio};
use std::time::{Duration, Instant};

/// The fleet domain the bridged peers run in (this process stays in the caller's).
const REMOTE_DOMAIN: &str = "benchbridge";

/// Control ticks per second: the rate states are sent at (a scenario's default).
const CONTROL_HZ: f64 = 25.0;

/// How long the warm-up may take before the bridge is declared not to carry the topics.
const WARM_UP_LIMIT: Duration = Duration::from_secs(30);

/// How long after the last measured tick trajectories still in flight are waited for.
const DRAIN: Duration = Duration::from_secs(1);

/// One message kind's figures at one agent count.
#[derive(Debug, Clone, Serialize)]
pub struct BridgeRow {
    /// Agents.
    pub agents: usize,
    /// `state` or `trajectory`.
    pub message: &'static str,
    /// On shared memory.
    pub shm: Option<Latency>,
    /// Through the two bridges.
    pub bridge: Option<Latency>,
    /// Messages per second through the bridge.
    pub messages_per_s: f64,
    /// Bytes per second through the bridge.
    pub bytes_per_s: f64,
    /// Sent in the measured ticks and never received, through the bridge.
    pub drops: u64,
}

/// Runs the benchmark and prints its table (or JSON).
pub fn bridge(agent_counts: &[usize], seconds: f64, json: bool) -> anyhow::Result<Vec<BridgeRow>> {
    anyhow::ensure!(
        !agent_counts.is_empty() && agent_counts.iter().all(|n| (2..=64).contains(n)),
        "--agents takes counts from 2 to 64 (trajectories need someone to go to), got {agent_counts:?}"
    );
    anyhow::ensure!(
        seconds.is_finite() && (1.0..=600.0).contains(&seconds),
        "--seconds must be between 1 and 600, got {seconds}"
    );
    let ticks = (seconds * CONTROL_HZ).round() as u64;
    let exe = std::env::current_exe().context("cannot find the fleet executable")?;
    let mut rows = Vec::new();
    for &n in agent_counts {
        eprintln!("fleet bench bridge: {n} agents on shared memory, {seconds} s ...");
        let shm = on_shared_memory(&exe, n, ticks)?;
        eprintln!("fleet bench bridge: {n} agents through the bridge, {seconds} s ...");
        let bridged = through_bridge(&exe, n, ticks)?;
        let per_s = bridged.seconds.max(1e-9).recip();
        let kinds = [
            (
                "state",
                shm.0,
                bridged.state,
                bridged.state_drops,
                size_of::<RobotState>(),
            ),
            (
                "trajectory",
                shm.1,
                bridged.trajectory,
                bridged.trajectory_drops,
                size_of::<Trajectory>(),
            ),
        ];
        for (message, shm, through, drops, size) in kinds {
            let messages_per_s = through.len() as f64 * per_s;
            rows.push(BridgeRow {
                agents: n,
                message,
                shm: percentiles(n, shm),
                bridge: percentiles(n, through),
                messages_per_s,
                bytes_per_s: messages_per_s * size as f64,
                drops,
            });
        }
    }
    let text = if json {
        format!("{}\n", serde_json::to_string_pretty(&rows)?)
    } else {
        render(&rows, seconds)
    };
    emit(&text)?;
    Ok(rows)
}

/// Sends `ticks` states to every peer at the control rate, from tick `first`; between ticks,
/// `until_next` waits until the instant it is given, and says whether to go on.
fn send_states(
    outs: &mut [Outbox<RobotState>],
    ids: &[u32],
    first: u64,
    ticks: u64,
    mut until_next: impl FnMut(Instant) -> anyhow::Result<bool>,
) -> anyhow::Result<()> {
    let period = Duration::from_secs_f64(1.0 / CONTROL_HZ);
    let mut next = Instant::now();
    for tick in first..first + ticks {
        for (out, id) in outs.iter_mut().zip(ids) {
            out.send(&RobotState {
                header: Header {
                    sim_time: now(),
                    tick,
                    ..Header::default()
                },
                id: *id,
                flags: 1,
                ..RobotState::default()
            })?;
        }
        next += period;
        if !until_next(next)? {
            return Ok(());
        }
    }
    Ok(())
}

fn stop_peers(outs: &mut [Outbox<RobotState>], ids: &[u32]) -> anyhow::Result<()> {
    for (out, id) in outs.iter_mut().zip(ids) {
        out.send(&RobotState {
            id: *id,
            flags: STOP_FLAG,
            ..RobotState::default()
        })?;
    }
    Ok(())
}

/// The same load with every peer on this bus: state and trajectory latencies, s.
fn on_shared_memory(exe: &Path, agents: usize, ticks: u64) -> anyhow::Result<(Vec<f64>, Vec<f64>)> {
    let run = fresh_run_id();
    let ids: Vec<u32> = (1..=agents as u32).collect();
    let bus = Bus::open(&run, agents, "bench-world")?;
    let mut outs = state_outboxes(&bus, &run, &ids)?;
    let peers = ids
        .iter()
        .map(|id| Peer::start(exe, &run, *id, agents, None))
        .collect::<anyhow::Result<Vec<_>>>()?;
    send_states(&mut outs, &ids, MEASURED_FROM, ticks, |until| {
        if bus.sleep(until.saturating_duration_since(Instant::now())) == WaitOutcome::Terminate {
            bail!("interrupted");
        }
        Ok(true)
    })?;
    stop_peers(&mut outs, &ids)?;
    let (mut state, mut traj) = (Vec::new(), Vec::new());
    for p in peers {
        let r = p.finish()?;
        state.extend(r.state);
        traj.extend(r.trajectory);
    }
    drop(outs);
    drop(bus);
    ipc_types::bus::remove_run_files(&run);
    Ok((state, traj))
}

fn state_outboxes(bus: &Bus, run: &RunId, ids: &[u32]) -> anyhow::Result<Vec<Outbox<RobotState>>> {
    Ok(ids
        .iter()
        .map(|id| bus.outbox(&run.robot_state(*id), 0))
        .collect::<Result<_, _>>()?)
}

/// What crossed the bridges.
struct Bridged {
    state: Vec<f64>,
    trajectory: Vec<f64>,
    state_drops: u64,
    trajectory_drops: u64,
    /// The measured ticks' wall time.
    seconds: f64,
}

/// A `fleet bridge` process, stopped (SIGINT) when dropped.
struct BridgeProcess(Child);

impl BridgeProcess {
    fn start(
        exe: &Path,
        run: &RunId,
        scenario: &Path,
        link: [&str; 2],
        domain: Option<&str>,
    ) -> anyhow::Result<Self> {
        let mut child = crate::bench::fleet_in(exe, domain)
            .args(["bridge", "--run-id", run.as_str(), "--scenario"])
            .arg(scenario)
            .args(link)
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .context("cannot start fleet bridge")?;
        let mut line = String::new();
        BufReader::new(child.stdout.take().context("bridge stdout")?).read_line(&mut line)?;
        let process = Self(child);
        if line.trim() != "ready" {
            bail!("fleet bridge did not start (it printed {line:?})");
        }
        Ok(process)
    }
}

impl Drop for BridgeProcess {
    fn drop(&mut self) {
        // SAFETY: a plain signal to our own child.
        unsafe { libc::kill(self.0.id() as i32, libc::SIGINT) };
        let _ = self.0.wait();
    }
}

/// The load with the peers in another domain, through two bridges.
fn through_bridge(exe: &Path, agents: usize, ticks: u64) -> anyhow::Result<Bridged> {
    let run = fresh_run_id();
    let ids: Vec<u32> = (1..=agents as u32).collect();
    let scenario = std::env::temp_dir().join(format!("fleet-bench-bridge-{run}.toml"));
    std::fs::write(&scenario, lanes_scenario(agents))
        .with_context(|| format!("writing {}", scenario.display()))?;
    let endpoint = format!("tcp/127.0.0.1:{}", crate::bench_delay::free_port()?);
    let result = (|| {
        let bus = Bus::open(&run, agents, "bench-world")?;
        let mut outs = state_outboxes(&bus, &run, &ids)?;
        let trajectories: Vec<Inbox<Trajectory>> = ids
            .iter()
            .map(|id| bus.inbox(&run.agent_trajectory(*id), 64))
            .collect::<Result<_, _>>()?;
        let here = BridgeProcess::start(exe, &run, &scenario, ["--listen", &endpoint], None)?;
        let there = BridgeProcess::start(
            exe,
            &run,
            &scenario,
            ["--connect", &endpoint],
            Some(REMOTE_DOMAIN),
        )?;
        let peers = ids
            .iter()
            .map(|id| Peer::start(exe, &run, *id, agents, Some(REMOTE_DOMAIN)))
            .collect::<anyhow::Result<Vec<_>>>()?;
        let mut received = Vec::new();
        let wakeables: Vec<&dyn ipc_types::bus::Wakeable> = trajectories
            .iter()
            .map(|t| t as &dyn ipc_types::bus::Wakeable)
            .collect();
        let waiter = bus.waiter(&wakeables)?;
        // Woken by each trajectory's event, as an agent is, until `until`.
        let take = |received: &mut Vec<f64>,
                    heard: &mut Vec<bool>,
                    until: Instant|
         -> anyhow::Result<()> {
            loop {
                for (i, inbox) in trajectories.iter().enumerate() {
                    while let Some(t) = inbox.receive(&ids)? {
                        heard[i] = true;
                        if t.header.tick >= MEASURED_FROM {
                            received.push(now() - t.header.sim_time);
                        }
                    }
                }
                let left = until.saturating_duration_since(Instant::now());
                if left.is_zero() {
                    return Ok(());
                }
                if waiter.wait(left)? == WaitOutcome::Terminate {
                    bail!("interrupted");
                }
            }
        };
        // Warm-up: until a trajectory of every peer came back, the link carries every topic
        // both ways (a sample sent before the other side subscribed is gone).
        let mut heard = vec![false; agents];
        let warm = Instant::now();
        send_states(&mut outs, &ids, 0, u64::MAX / 4, |until| {
            take(&mut received, &mut heard, until)?;
            if warm.elapsed() > WARM_UP_LIMIT {
                bail!("after {WARM_UP_LIMIT:?} the bridge still had not carried a trajectory of every peer");
            }
            Ok(!heard.iter().all(|h| *h))
        })?;
        received.clear();
        let measured = Instant::now();
        send_states(&mut outs, &ids, MEASURED_FROM, ticks, |until| {
            take(&mut received, &mut heard, until)?;
            Ok(true)
        })?;
        let seconds = measured.elapsed().as_secs_f64();
        take(&mut received, &mut heard, Instant::now() + DRAIN)?;
        stop_peers(&mut outs, &ids)?;
        let (mut state, mut published) = (Vec::new(), 0);
        for p in peers {
            let r = p.finish()?;
            state.extend(r.state);
            published += r.published;
        }
        drop((here, there));
        let sent = ticks * agents as u64;
        Ok(Bridged {
            state_drops: sent.saturating_sub(state.len() as u64),
            trajectory_drops: published.saturating_sub(received.len() as u64),
            state,
            trajectory: received,
            seconds,
        })
    })();
    let _ = std::fs::remove_file(&scenario);
    ipc_types::bus::remove_run_files(&run);
    // What the peers and the far bridge's nodes leave in their domain (node records).
    ipc_types::bus::remove_run_files_in(&run, Some(REMOTE_DOMAIN));
    result
}

fn render(rows: &[BridgeRow], seconds: f64) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "fleet bench bridge: one-way latency on shared memory and through two fleet bridges on \
         loopback ({seconds} s at {CONTROL_HZ} Hz per count)"
    );
    let _ = writeln!(
        s,
        "{:>6} {:<10} | {:>20} | {:>20} | {:>13} | {:>9} {:>10} {:>6}",
        "agents",
        "message",
        "shm p50/p99 [us]",
        "bridge p50/p99 [us]",
        "added p99 [us]",
        "msg/s",
        "kB/s",
        "drops"
    );
    let pair = |l: &Option<Latency>| match l {
        Some(l) => format!("{:>9.1} / {:>8.1}", l.p50_us, l.p99_us),
        None => format!("{:>20}", "-"),
    };
    for r in rows {
        let added = match (&r.shm, &r.bridge) {
            (Some(a), Some(b)) => format!("{:.1}", b.p99_us - a.p99_us),
            _ => "-".into(),
        };
        let _ = writeln!(
            s,
            "{:>6} {:<10} | {} | {} | {:>13} | {:>9.0} {:>10.1} {:>6}",
            r.agents,
            r.message,
            pair(&r.shm),
            pair(&r.bridge),
            added,
            r.messages_per_s,
            r.bytes_per_s / 1e3,
            r.drops
        );
    }
    let _ = writeln!(
        s,
        "target: the bridge adds < 1 ms (1000 us) to a state's p99 at 16 agents"
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_shows_what_the_bridge_adds_and_a_missing_figure_as_a_dash() {
        let lat = |p50, p99| {
            Some(Latency {
                agents: 4,
                samples: 100,
                p50_us: p50,
                p99_us: p99,
            })
        };
        let rows = [
            BridgeRow {
                agents: 4,
                message: "state",
                shm: lat(10.0, 20.0),
                bridge: lat(100.0, 250.5),
                messages_per_s: 100.0,
                bytes_per_s: 20_000.0,
                drops: 0,
            },
            BridgeRow {
                agents: 4,
                message: "trajectory",
                shm: lat(30.0, 60.0),
                bridge: None,
                messages_per_s: 0.0,
                bytes_per_s: 0.0,
                drops: 7,
            },
        ];
        let table = render(&rows, 10.0);
        assert!(table.contains("230.5"), "{table}");
        let traj = table.lines().find(|l| l.contains("trajectory")).unwrap();
        assert!(traj.contains(" - ") && traj.ends_with('7'), "{traj}");
    }
}
