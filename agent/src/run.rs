//! The agent's loop on the bus.
//!
//! Start-up: open its services, then say hello on its command topic (the lockstep world waits for
//! every hello before tick 0). Then, for each state message: process the tick and publish what it
//! decided. In lockstep every state is answered (but the world's last, which the world does not
//! wait for), and the tick's events and trajectory go out before its command, so that when the
//! world sees the command everything the agent decided at that tick is already on the bus. In
//! real time only the newest queued state is answered (the others are already the past), and
//! its command goes out first: the car is waiting for it, while the rest can wait the few
//! microseconds, and so can reading the other agents' new trajectories (they reach the planner
//! at its next request either way). It stops when the world says the run is finished, when its
//! car is removed or declared dead, when it reached its goal, or on SIGINT/SIGTERM.

use crate::node::{Agent, TickInput};
use ipc_types::bus::{Bus, BusError};
use ipc_types::names::RunId;
use ipc_types::qos::buffer;
use ipc_types::{
    is_plan_tick, AgentEvent, ClockMode, ClockTick, Command, Header, Inbox, Outbox, Perception,
    PlanStats, RobotState, RunPhase, StateFlags, Trajectory, WaitOutcome,
};
use scenarios::Scenario;
use std::time::Duration;
use vehicle::CarState;

/// How the agent's loop ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AgentExit {
    /// It reached its goal.
    GoalReached,
    /// The world finished the run first.
    RunFinished,
    /// Its car was declared dead or removed by the world.
    Removed,
    /// A termination signal.
    Terminated,
}

/// Runs agent `id` of `scenario` on run `run` until it is done.
pub fn run(
    scenario: &Scenario,
    run: &RunId,
    id: u32,
    clock_mode: ClockMode,
    agent: &mut Agent,
) -> Result<AgentExit, BusError> {
    let ids: Vec<u32> = scenario.agents.iter().map(|a| a.id).collect();
    if clock_mode == ClockMode::Realtime {
        // The controller answers every state before anything else on the machine runs; the
        // planner thread, started with the agent, stays ordinary and nice.
        runtime::sched::control_loop(&format!("agent {id}'s controller"));
    }
    let bus = Bus::open(run, ids.len(), &format!("agent-{id}"))?;
    let states: Inbox<RobotState> = bus.inbox(&run.robot_state(id), buffer::STATE)?;
    let clock: Inbox<ClockTick> = bus.inbox(&run.clock(), buffer::CLOCK)?;
    let perception: Inbox<Perception> = bus.inbox(&run.robot_perception(id), buffer::PERCEPTION)?;
    let mut stats: Outbox<PlanStats> = bus.outbox(&run.agent_stats(id), id)?;
    let mut commands: Outbox<Command> = bus.outbox(&run.robot_command(id), id)?;
    let mut trajectory: Outbox<Trajectory> = bus.outbox(&run.agent_trajectory(id), id)?;
    let mut events: Outbox<AgentEvent> = bus.outbox(&run.agent_event(id), id)?;
    // A planning agent reads every other agent's trajectory (SPEC 6); a route tracker reads none.
    // Subscribed before the hello: the lockstep world starts tick 0 only after every hello, so
    // every subscriber exists before anyone publishes and no run misses a first trajectory.
    // Each other agent's trajectory topic, with the agent it belongs to.
    let peers: Vec<(u32, Inbox<Trajectory>)> = if agent.plans() {
        ids.iter()
            .filter(|&&other| other != id)
            .map(|&other| {
                bus.inbox(&run.agent_trajectory(other), buffer::TRAJECTORY)
                    .map(|inbox| (other, inbox))
            })
            .collect::<Result<_, _>>()?
    } else {
        Vec::new()
    };
    // Trajectories received but not yet handed to the agent. In lockstep a trajectory is handed
    // over at the first tick after the one it was published at: the others' trajectories of the
    // same tick may or may not have arrived yet, and taking them only sometimes would make runs
    // differ.
    let mut heard: Vec<Trajectory> = Vec::new();
    let hello = Command {
        robot: id,
        flags: Command::HELLO,
        ..Command::default()
    };
    commands.send(&hello)?;
    tracing::info!(agent = id, run = %run, "agent ready");
    // Until the first state: a hello can be lost on the way to a world on another host (sent
    // before the link was up), and the world would wait for it for ever.
    let mut heard_state = false;

    let waiter = bus.waiter(&[&states, &clock])?;
    let (control_hz, plan_hz) = (scenario.timing.control_hz, scenario.timing.plan_hz);
    // Set once the agent said DONE: it lingers until the world has moved past that tick, so the
    // world has certainly taken the DONE command before this process (and its ports) go away.
    let mut finished_at: Option<u64> = None;
    // The newest perception not yet handed to a planning tick.
    let mut sensed: Option<(Vec<scenarios::Obstacle>, f64)> = None;
    loop {
        match waiter.wait(Duration::from_secs(1))? {
            WaitOutcome::Terminate => return Ok(AgentExit::Terminated),
            WaitOutcome::Timeout if !heard_state => commands.send(&hello)?,
            _ => {}
        }
        let mut queued = Vec::new();
        while let Some(s) = states.next_valid(&ids) {
            if s.id == id {
                queued.push(s);
            }
        }
        // Perception of a tick is published before its state, so it is here by now.
        while let Some(p) = perception.next_valid_with(&ids, |p| {
            (p.robot == id).then(|| (crate::perception::obstacles(p), p.header.sim_time))
        }) {
            sensed = p.or(sensed);
        }
        if clock_mode == ClockMode::Lockstep {
            for (other, inbox) in &peers {
                while let Some(t) = inbox.next_valid_of(&ids, *other) {
                    heard.push(t);
                }
            }
        }
        heard_state |= !queued.is_empty();
        if clock_mode == ClockMode::Realtime && queued.len() > 1 {
            queued.drain(..queued.len() - 1);
        }
        // The clock after the states: the world publishes a tick's clock before its states, so
        // the clock of every state drained above is here by now.
        let mut end = end_of_run(&clock, &ids);
        // In lockstep the world's last tick (phase Finished) is not answered: the world takes no
        // command for it and the monitor writes its report once it has that tick's truth. Whether
        // the agent saw the tick's state before the clock said it was the last was a matter of
        // wake-up order, so its planning cycle there (stats, trajectory, events, command) ran in
        // some runs and not in others, and reached the monitor or not as the two raced.
        if clock_mode == ClockMode::Lockstep {
            if let Some((RunPhase::Finished, last)) = end {
                let before = queued.len();
                queued.retain(|s| s.header.tick < last);
                if queued.len() < before {
                    tracing::debug!(tick = last, "the world's last tick: not answered");
                }
            }
        }
        for s in queued {
            if let Some(done) = finished_at {
                if s.header.tick > done {
                    return Ok(AgentExit::GoalReached);
                }
                continue;
            }
            if s.flags & StateFlags::ACTIVE == 0 || s.flags & StateFlags::DEAD != 0 {
                // Say which: a driver that leaves ACTIVE unset stops its agent at once.
                tracing::warn!(
                    tick = s.header.tick,
                    flags = s.flags,
                    "the car's state says {}: the agent stops",
                    if s.flags & StateFlags::DEAD != 0 {
                        "DEAD (flag 4): the world declared this agent dead"
                    } else {
                        "not ACTIVE (flag 1 clear): it left the run, or its driver does not set ACTIVE"
                    }
                );
                return Ok(AgentExit::Removed);
            }
            let input = TickInput {
                tick: s.header.tick,
                time: s.header.sim_time,
                state: CarState {
                    x: s.x,
                    y: s.y,
                    theta: s.theta,
                    v: s.v,
                    delta: s.delta,
                },
                plan_due: is_plan_tick(s.header.tick, control_hz, plan_hz),
                perception: None,
            };
            let mut input = input;
            if input.plan_due {
                input.perception = sensed.take();
            }
            heard.retain(|t| {
                let due = t.header.tick < input.tick;
                if due {
                    agent.hear(t);
                }
                !due
            });
            let out = agent.process(&input);
            let header = Header {
                sim_time: input.time,
                tick: input.tick,
                ..Header::default()
            };
            let command = match out.command {
                _ if out.finished => Some(Command {
                    header,
                    robot: id,
                    flags: Command::DONE,
                    ..Command::default()
                }),
                Some((actuation, v_ref)) => Some(Command {
                    header,
                    robot: id,
                    flags: 0,
                    steer: actuation.steer,
                    throttle: actuation.throttle,
                    v_ref,
                }),
                None => None,
            };
            // A DONE command goes after the events in both clocks: the world parks the car on it.
            let command_first = clock_mode == ClockMode::Realtime && !out.finished;
            if command_first {
                if let Some(c) = &command {
                    commands.send(c)?;
                }
            }
            for e in &out.events {
                events.send(e)?;
            }
            if let Some(t) = &out.trajectory {
                trajectory.send(t)?;
            }
            if let Some(st) = &out.stats {
                stats.send(st)?;
            }
            if !command_first {
                if let Some(c) = &command {
                    commands.send(c)?;
                }
            }
            if out.finished {
                finished_at = Some(input.tick);
            }
        }
        if clock_mode == ClockMode::Realtime {
            for (other, inbox) in &peers {
                while let Some(t) = inbox.next_valid_of(&ids, *other) {
                    agent.hear(&t);
                }
            }
        }
        // An end that came while it answered ends it now too, as before.
        end = end.or_else(|| end_of_run(&clock, &ids));
        if end.is_some() {
            return Ok(if finished_at.is_some() {
                AgentExit::GoalReached
            } else {
                AgentExit::RunFinished
            });
        }
    }
}

/// The end of the run, if a clock message queued on `clock` says so: its phase and tick.
fn end_of_run(clock: &Inbox<ClockTick>, ids: &[u32]) -> Option<(RunPhase, u64)> {
    let mut end = None;
    while let Some(c) = clock.next_valid(ids) {
        if let Some(phase) = c.phase().filter(|p| p.is_end()) {
            end = Some((phase, c.header.tick));
        }
    }
    end
}
