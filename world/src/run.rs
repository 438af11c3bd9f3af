//! The world's loop on the bus: publish a tick, collect the commands, advance.
//!
//! Start-up: open every service, print `ready` (the launcher waits for it before starting the
//! others), then wait until every agent has said hello (and the monitor, when `monitor_sync`).
//! Each tick k: clock, perception (planning ticks only), states, truth; then, in lockstep, wait
//! until every driven car's agent has commanded tick k and the monitor has acknowledged it. An
//! agent silent for `agent_timeout` is declared dead and its car braked. In real time the tick is
//! paced by the wall clock and whatever commands arrived are used; an agent none of whose
//! commands arrived for `agent_timeout` is declared dead the same way (the world's watchdog has
//! been braking its car since its commands went stale). The run ends when no car is
//! driven any more or `duration` has passed; a final clock message says so.

use crate::sim::Sim;
use crate::timing::{CommandTiming, TimingReport};
use ipc_types::bus::{Bus, BusError, Waiter, Wakeable};
use ipc_types::names::RunId;
use ipc_types::qos::buffer;
use ipc_types::ClockMode;
use ipc_types::{
    is_plan_tick, AgentEvent, ClockTick, Command, EventKind, Header, Inbox, MonitorAck, Outbox,
    Perception, RobotState, RunPhase, Truth, WaitOutcome,
};
use scenarios::Scenario;
use std::collections::BTreeSet;
use std::time::{Duration, Instant};
use vehicle::Actuation;

/// How the world runs.
#[derive(Debug, Clone)]
pub struct WorldOptions {
    /// Lockstep or real time.
    pub clock: ClockMode,
    /// How long an agent may stay silent before it counts as dead (wall-clock time, in either
    /// clock mode).
    pub agent_timeout: Duration,
    /// How long to wait for every agent's hello at start-up.
    pub startup_timeout: Duration,
    /// Wait for the monitor's acknowledgement of every tick (the launcher's own monitor).
    pub monitor_sync: bool,
}

/// Why the world stopped early.
#[derive(Debug, thiserror::Error)]
pub enum WorldError {
    /// The bus failed.
    #[error(transparent)]
    Bus(#[from] BusError),
    /// Not every agent said hello in time.
    #[error("agents {missing:?} did not start within {timeout:?}")]
    Startup {
        /// The silent agents.
        missing: Vec<u32>,
        /// How long the world waited.
        timeout: Duration,
    },
    /// The monitor did not say hello or stopped acknowledging.
    #[error("the monitor did not acknowledge tick {tick} within {timeout:?}")]
    Monitor {
        /// The tick.
        tick: u64,
        /// How long the world waited.
        timeout: Duration,
    },
}

/// How a run ended, from the world's side.
#[derive(Debug, Clone, PartialEq)]
pub struct WorldSummary {
    /// Ticks simulated.
    pub ticks: u64,
    /// Simulated seconds.
    pub sim_time: f64,
    /// Real time: how soon the commands answered the states (`None` in lockstep).
    pub timing: Option<TimingReport>,
    /// Agents declared dead.
    pub dead: Vec<u32>,
    /// True if a termination signal cut the run short.
    pub interrupted: bool,
}

struct Outputs {
    clock: Outbox<ClockTick>,
    states: Vec<Outbox<RobotState>>,
    perception: Vec<Outbox<Perception>>,
    truth: Outbox<Truth>,
}

struct Ports {
    commands: Vec<Inbox<Command>>,
    events: Vec<Inbox<AgentEvent>>,
    ack: Inbox<MonitorAck>,
}

/// The tick the monitor's hello carries.
pub const HELLO_TICK: u64 = u64::MAX;

/// Runs the world for `scenario` on run `run` until the run ends.
pub fn run(
    scenario: &Scenario,
    run: &RunId,
    options: &WorldOptions,
) -> Result<WorldSummary, WorldError> {
    let ids: Vec<u32> = scenario.agents.iter().map(|a| a.id).collect();
    if options.clock == ClockMode::Realtime {
        // The world stands in for the robots: their ticks keep time, whatever else runs.
        runtime::sched::control_loop("the world's tick loop");
    }
    let bus = Bus::open(run, ids.len(), "world")?;
    let mut out = Outputs {
        clock: bus.outbox(&run.clock(), 0)?,
        states: ids
            .iter()
            .map(|id| bus.outbox(&run.robot_state(*id), 0))
            .collect::<Result<_, _>>()?,
        perception: ids
            .iter()
            .map(|id| bus.outbox(&run.robot_perception(*id), 0))
            .collect::<Result<_, _>>()?,
        truth: bus.outbox(&run.world_truth(), 0)?,
    };
    let ports = Ports {
        commands: ids
            .iter()
            .map(|id| bus.inbox(&run.robot_command(*id), buffer::COMMAND))
            .collect::<Result<_, _>>()?,
        events: ids
            .iter()
            .map(|id| bus.inbox(&run.agent_event(*id), buffer::EVENT))
            .collect::<Result<_, _>>()?,
        ack: bus.inbox(&run.monitor_ack(), buffer::ACK)?,
    };
    // The launcher starts the others only after this line: every subscriber of ours exists now,
    // so no hello can be missed.
    println!("ready");
    tracing::info!(run = %run, agents = ids.len(), clock = ?options.clock, "world ready");

    let mut wakers: Vec<&dyn Wakeable> =
        ports.commands.iter().map(|c| c as &dyn Wakeable).collect();
    wakers.extend(ports.events.iter().map(|e| e as &dyn Wakeable));
    wakers.push(&ports.ack);
    let waiter = bus.waiter(&wakers)?;

    let mut sim = Sim::new(scenario);
    if !await_hellos(&waiter, &ports, &ids, options)? {
        return Ok(WorldSummary {
            ticks: 0,
            sim_time: 0.0,
            timing: None,
            dead: vec![],
            interrupted: true,
        });
    }

    // Every process of the run has opened its ports by now: this is what the run holds.
    let (bytes, files) = ipc_types::bus::run_shared_memory(run);
    tracing::info!("shared memory of the run: {bytes} bytes in {files} files");
    let control_dt = scenario.control_period();
    let mut perception = Box::<Perception>::default();
    let mut truth = Box::<Truth>::default();
    let mut dead = Vec::new();
    let mut interrupted = false;
    let started = Instant::now();
    // Real time: when each agent was last heard from (a command of any tick).
    let mut last_heard = vec![started; ids.len()];
    let mut timing = (options.clock == ClockMode::Realtime).then(|| CommandTiming::new(&ids));
    loop {
        let tick = sim.tick();
        let finished = sim.driven().is_empty() || sim.time() >= scenario.duration - 1e-9;
        let clock = ClockTick {
            header: Header {
                sim_time: sim.time(),
                tick,
                ..Header::default()
            },
            phase: if finished {
                RunPhase::Finished
            } else {
                RunPhase::Running
            } as u32,
            live_agents: sim.driven().len() as u32,
            control_dt,
        };
        out.clock.send(&clock)?;
        if is_plan_tick(tick, scenario.timing.control_hz, scenario.timing.plan_hz) {
            for (i, id) in ids.iter().enumerate() {
                sim.perception(*id, &mut perception);
                out.perception[i].send(&perception)?;
            }
        }
        for (i, state) in sim.states().iter().enumerate() {
            out.states[i].send(state)?;
        }
        // The last tick's states ask for no command: the run ends with them.
        if let Some(timing) = timing.as_mut().filter(|_| !finished) {
            let driven = sim.driven();
            let at = (0..ids.len()).filter(|&i| driven.contains(&ids[i]));
            timing.published(tick, Instant::now(), at);
        }
        sim.truth(&mut truth);
        out.truth.send(&truth)?;
        if finished {
            // The monitor records the last tick too.
            if options.monitor_sync && options.clock == ClockMode::Lockstep {
                await_ack(&waiter, &ports, tick, options)?;
            }
            break;
        }

        match options.clock {
            ClockMode::Lockstep => {
                let outcome = collect_lockstep(&waiter, &ports, &mut sim, &ids, tick, options)?;
                dead.extend(outcome.newly_dead);
                if outcome.terminate {
                    interrupted = true;
                    break;
                }
                if options.monitor_sync {
                    await_ack(&waiter, &ports, tick, options)?;
                }
            }
            ClockMode::Realtime => {
                let due = started + Duration::from_secs_f64((tick + 1) as f64 * control_dt);
                // Commands are taken as they come, so each one's arrival is timed; the car is
                // stepped with the newest at the end of the period either way.
                let mut heard = BTreeSet::new();
                loop {
                    drain_commands(
                        &ports,
                        &mut sim,
                        &ids,
                        tick,
                        false,
                        &mut heard,
                        timing.as_mut(),
                    );
                    let now = Instant::now();
                    if now >= due {
                        break;
                    }
                    if waiter.wait(due - now)? == WaitOutcome::Terminate {
                        interrupted = true;
                        break;
                    }
                }
                if interrupted {
                    break;
                }
                let newly_dead =
                    silent_in_realtime(&mut sim, &ids, &heard, &mut last_heard, options);
                dead.extend(newly_dead);
            }
        }
        drain_events(&ports, &mut sim, &ids);
        sim.advance();
    }
    if interrupted {
        let clock = ClockTick {
            header: Header {
                sim_time: sim.time(),
                tick: sim.tick(),
                ..Header::default()
            },
            phase: RunPhase::Interrupted as u32,
            live_agents: 0,
            control_dt,
        };
        out.clock.send(&clock)?;
    }
    Ok(WorldSummary {
        ticks: sim.tick(),
        sim_time: sim.time(),
        timing: timing.map(|t| t.report()),
        dead,
        interrupted,
    })
}

/// Waits for every agent's hello (and the monitor's, with `monitor_sync`). False on a
/// termination signal.
fn await_hellos(
    waiter: &Waiter,
    ports: &Ports,
    ids: &[u32],
    options: &WorldOptions,
) -> Result<bool, WorldError> {
    let deadline = Instant::now() + options.startup_timeout;
    let mut waiting: BTreeSet<u32> = ids.iter().copied().collect();
    let mut monitor_waiting = options.monitor_sync;
    while !waiting.is_empty() || monitor_waiting {
        for (i, id) in ids.iter().enumerate() {
            while let Some(cmd) = ports.commands[i].next_valid(ids) {
                if cmd.flags & Command::HELLO != 0 {
                    waiting.remove(id);
                }
            }
        }
        while let Some(ack) = ports.ack.next_valid(ids) {
            if ack.header.tick == HELLO_TICK {
                monitor_waiting = false;
            }
        }
        if waiting.is_empty() && !monitor_waiting {
            break;
        }
        let now = Instant::now();
        if now >= deadline {
            if !waiting.is_empty() {
                return Err(WorldError::Startup {
                    missing: waiting.into_iter().collect(),
                    timeout: options.startup_timeout,
                });
            }
            return Err(WorldError::Monitor {
                tick: 0,
                timeout: options.startup_timeout,
            });
        }
        if waiter.wait(deadline - now)? == WaitOutcome::Terminate {
            return Ok(false);
        }
    }
    Ok(true)
}

struct LockstepOutcome {
    newly_dead: Vec<u32>,
    terminate: bool,
}

/// Collects every driven car's command for `tick`; agents silent past the timeout are killed.
fn collect_lockstep(
    waiter: &Waiter,
    ports: &Ports,
    sim: &mut Sim,
    ids: &[u32],
    tick: u64,
    options: &WorldOptions,
) -> Result<LockstepOutcome, WorldError> {
    let mut answered = BTreeSet::new();
    let deadline = Instant::now() + options.agent_timeout;
    loop {
        // An agent that finished says so with its last command (DONE), sent after everything
        // else it had to say for the tick; it is not waited for again. Its goal-reached event
        // is not taken as that answer: acting on it let the run end before the agent's last
        // event and trajectory reached the monitor.
        drain_commands(ports, sim, ids, tick, true, &mut answered, None);
        let missing: Vec<u32> = sim
            .driven()
            .into_iter()
            .filter(|id| !answered.contains(id))
            .collect();
        if missing.is_empty() {
            return Ok(LockstepOutcome {
                newly_dead: vec![],
                terminate: false,
            });
        }
        let now = Instant::now();
        if now >= deadline {
            for id in &missing {
                declare_dead(sim, *id, options);
            }
            return Ok(LockstepOutcome {
                newly_dead: missing,
                terminate: false,
            });
        }
        if waiter.wait(deadline - now)? == WaitOutcome::Terminate {
            return Ok(LockstepOutcome {
                newly_dead: vec![],
                terminate: true,
            });
        }
    }
}

/// In real time: records who was `heard` (sent a command) now, and kills the driven cars whose
/// agents have not been heard for the timeout; returns those.
fn silent_in_realtime(
    sim: &mut Sim,
    ids: &[u32],
    heard: &BTreeSet<u32>,
    last_heard: &mut [Instant],
    options: &WorldOptions,
) -> Vec<u32> {
    let now = Instant::now();
    for (i, id) in ids.iter().enumerate() {
        if heard.contains(id) {
            last_heard[i] = now;
        }
    }
    let driven = sim.driven();
    let mut newly_dead = Vec::new();
    for (i, id) in ids.iter().enumerate() {
        if driven.contains(id) && now.duration_since(last_heard[i]) >= options.agent_timeout {
            declare_dead(sim, *id, options);
            newly_dead.push(*id);
        }
    }
    newly_dead
}

/// Agent `id` was silent for the timeout: its car is braked to rest and held, and the log says
/// why (either clock).
fn declare_dead(sim: &mut Sim, id: u32, options: &WorldOptions) {
    tracing::warn!(
        agent = id,
        tick = sim.tick(),
        "agent silent for {:?}: declared dead, braking its car",
        options.agent_timeout
    );
    sim.kill(id);
}

/// Applies every queued command. Commands for an older tick are stale in lockstep and only
/// update the car in real time; `answered` collects the agents that commanded `tick` (with
/// `exact` false, that sent any command, as in real time).
fn drain_commands(
    ports: &Ports,
    sim: &mut Sim,
    ids: &[u32],
    tick: u64,
    exact: bool,
    answered: &mut BTreeSet<u32>,
    mut timing: Option<&mut CommandTiming>,
) {
    for (i, id) in ids.iter().enumerate() {
        while let Some(cmd) = ports.commands[i].next_valid(ids) {
            if cmd.robot != *id || cmd.flags & Command::HELLO != 0 {
                continue;
            }
            if let Some(timing) = timing.as_deref_mut() {
                timing.command(i, cmd.header.tick, Instant::now());
            }
            if cmd.flags & Command::DONE != 0 {
                sim.finish(*id);
                answered.insert(*id);
                continue;
            }
            if cmd.header.tick == tick || !exact {
                answered.insert(*id);
            }
            if cmd.header.tick <= tick {
                sim.command(
                    *id,
                    Actuation {
                        steer: cmd.steer,
                        throttle: cmd.throttle,
                    },
                );
            }
        }
    }
}

/// Handles agent events the world acts on: a car that reached its goal is parked or removed.
/// An event on one agent's topic about another is refused: it would park the other's car.
fn drain_events(ports: &Ports, sim: &mut Sim, ids: &[u32]) {
    for (inbox, id) in ports.events.iter().zip(ids) {
        while let Some(event) = inbox.next_valid_of(ids, *id) {
            if event.kind() == Some(EventKind::GoalReached) {
                sim.finish(event.agent);
            }
        }
    }
}

fn await_ack(
    waiter: &Waiter,
    ports: &Ports,
    tick: u64,
    options: &WorldOptions,
) -> Result<(), WorldError> {
    let deadline = Instant::now() + options.agent_timeout;
    loop {
        while let Some(ack) = ports.ack.next_valid(&[]) {
            if ack.header.tick == tick {
                return Ok(());
            }
        }
        let now = Instant::now();
        if now >= deadline {
            return Err(WorldError::Monitor {
                tick,
                timeout: options.agent_timeout,
            });
        }
        if waiter.wait(deadline - now)? == WaitOutcome::Terminate {
            return Ok(());
        }
    }
}
