//! The monitor's loop on the bus.
//!
//! Sources: with a simulated world, `world/truth` (every tick, in order, all cars at the same
//! time); with an external world, the robots' own `robot/<id>/state` topics, which arrive one
//! robot at a time and each on its driver's own stamps: they are brought to common instants of
//! the control grid first ([`crate::align`]), and each instant is checked once every robot still
//! publishing has reached it. In sync mode (the launcher's own monitor, lockstep) it
//! acknowledges every truth tick on `monitor/ack`, so the world never outruns it and no tick goes
//! unchecked. Collisions, events and progress go to stdout as JSON lines as they happen.

use crate::align::{AlignedTick, Aligner};
use crate::check::CarPose;
use crate::recording::Recording;
use crate::report::{clean_time, Recorder, Report};
use ipc_types::bus::{Bus, BusError, Wakeable};
use ipc_types::names::{registered_launcher, RunId};
use ipc_types::qos::buffer;
use ipc_types::{
    AgentEvent, ClockMode, ClockTick, Command, EventKind, Header, Inbox, MonitorAck, Outbox,
    PlanStats, RobotState, RunPhase, StateFlags, Trajectory, Truth, WaitOutcome,
};
use runtime::registration::{launcher_pid, live_launcher};
use scenarios::Scenario;
use serde_json::json;
use std::collections::BTreeSet;
use std::io::Write;
use std::time::{Duration, Instant};

/// Where the monitor reads the cars from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Source {
    /// `world/truth`, published by the simulated world.
    Truth,
    /// The robots' `robot/<id>/state` topics (a real robot or another simulator in the world's
    /// place), brought to common instants by their `sim_time` stamps.
    States,
}

impl Source {
    /// Its command-line spelling (`--source`).
    pub fn name(self) -> &'static str {
        match self {
            Source::Truth => "truth",
            Source::States => "states",
        }
    }
}

/// How the monitor runs.
#[derive(Debug, Clone)]
pub struct MonitorOptions {
    /// Where the cars come from.
    pub source: Source,
    /// Acknowledge every tick (lockstep, the launcher's own monitor).
    pub sync: bool,
    /// The run's clock, for the report (`None`: not known, a run not started by fleet, reported
    /// as `unknown`).
    pub clock: Option<ClockMode>,
    /// Label for the report: `simulated` or `external` (the world the run has, which an
    /// observer reading the state topics of a simulated run cannot tell from them).
    pub world: String,
    /// Print progress lines every this many simulated seconds (0: never).
    pub progress_every: f64,
    /// With [`Source::States`]: a robot that published a state and then none for this long
    /// (wall clock) is declared dead; nothing else would end a run whose driver went quiet.
    pub robot_timeout: Duration,
}

/// The tick of the monitor's hello on `monitor/ack`.
pub const HELLO_TICK: u64 = u64::MAX;

/// How often the monitor looks whether the run's launcher is still there: a file read and a
/// signal-0 probe, once a second rather than at every message.
const LAUNCHER_CHECK: Duration = Duration::from_secs(1);

fn emit(line: serde_json::Value) {
    let mut out = std::io::stdout().lock();
    // A closed stdout (the launcher went away) must not kill the monitor before it writes the report.
    let _ = writeln!(out, "{line}");
    let _ = out.flush();
}

/// Something that follows a run's recording as the monitor makes it (a live viewer): after
/// each pass over the bus it is shown the recording so far, and once more at the end.
pub trait Watcher {
    /// The recording has grown (frames, trajectories, commands and events are only appended
    /// while the run goes on).
    fn catch_up(&mut self, recording: &Recording);
    /// The run has ended; the recording is complete.
    fn finish(&mut self, recording: &Recording) {
        self.catch_up(recording);
    }
}

/// The clock as the report and the recording name it: `unknown` when it is not known.
fn clock_label(clock: Option<ClockMode>) -> &'static str {
    clock.map_or("unknown", ClockMode::as_str)
}

/// Watches run `run` of `scenario` until it ends (or a termination signal); returns the report
/// and the recording of everything seen. A `watcher` is shown the recording as it grows.
pub fn run(
    scenario: &Scenario,
    run: &RunId,
    options: &MonitorOptions,
    mut watcher: Option<&mut dyn Watcher>,
) -> Result<(Report, Recording), BusError> {
    let ids: Vec<u32> = scenario.agents.iter().map(|a| a.id).collect();
    let name = if options.sync {
        "monitor"
    } else {
        "monitor-observer"
    };
    let bus = Bus::open(run, ids.len(), name)?;
    let truth: Inbox<Truth> = bus.inbox(&run.world_truth(), buffer::TRUTH)?;
    let clock: Inbox<ClockTick> = bus.inbox(&run.clock(), buffer::CLOCK)?;
    let states: Vec<Inbox<RobotState>> = match options.source {
        Source::States => ids
            .iter()
            // The deepest buffer the service has, not an agent's (`buffer::STATE`, where only
            // the newest matters): every state is an instant of a car's motion to check, and a
            // lockstep world not paced by this monitor may publish many before it is scheduled
            // again. It costs no memory: the publisher's pool is sized for that depth anyway.
            .map(|id| bus.inbox(&run.robot_state(*id), bus.qos().max_buffer))
            .collect::<Result<_, _>>()?,
        Source::Truth => Vec::new(),
    };
    // Every message of an agent is recorded, so each stream gets the deepest buffer the service
    // has (as the states): one drained late loses nothing. The run's own lockstep monitor is
    // subscribed before any agent starts, so every sender's first message must be number 0.
    let events: Vec<Inbox<AgentEvent>> = ids
        .iter()
        .map(|id| agent_inbox(&bus, &run.agent_event(*id), options.sync))
        .collect::<Result<_, _>>()?;
    let trajectories: Vec<Inbox<Trajectory>> = ids
        .iter()
        .map(|id| agent_inbox(&bus, &run.agent_trajectory(*id), options.sync))
        .collect::<Result<_, _>>()?;
    let stats: Vec<Inbox<PlanStats>> = ids
        .iter()
        .map(|id| agent_inbox(&bus, &run.agent_stats(*id), options.sync))
        .collect::<Result<_, _>>()?;
    let commands: Vec<Inbox<Command>> = ids
        .iter()
        .map(|id| agent_inbox(&bus, &run.robot_command(*id), options.sync))
        .collect::<Result<_, _>>()?;
    let agents = AgentStreams {
        events,
        trajectories,
        stats,
        commands,
    };
    let mut recording = Recording::new(run.as_str(), clock_label(options.clock), &scenario.text);
    let mut ack: Option<Outbox<MonitorAck>> = if options.sync {
        Some(bus.outbox(&run.monitor_ack(), 0)?)
    } else {
        None
    };
    if let Some(ack) = ack.as_mut() {
        ack.send(&MonitorAck {
            header: Header {
                tick: HELLO_TICK,
                ..Header::default()
            },
        })?;
    }
    emit(json!({"type": "ready", "run_id": run.as_str()}));
    tracing::info!(run = %run, sync = options.sync, source = ?options.source, "monitor ready");

    let mut wakers: Vec<&dyn Wakeable> = vec![&truth, &clock];
    wakers.extend(agents.events.iter().map(|e| e as &dyn Wakeable));
    wakers.extend(states.iter().map(|e| e as &dyn Wakeable));
    let waiter = bus.waiter(&wakers)?;

    let started = Instant::now();
    let mut recorder = Recorder::new(scenario);
    // The tick of the world's last clock message, and whether the run ended normally there.
    let mut finished_at: Option<(u64, bool)> = None;
    // Whether a world ticks the clock (a simulated world, every tick, phase `Running`): then its
    // last phase ends the run. (With an external world the launcher publishes only that last
    // phase, once the run is over.)
    let mut world_ticks = false;
    let mut last_tick: Option<u64> = None;
    let mut next_progress = 0.0;
    // With `--source states`: every robot's recent states, brought to common instants.
    let mut aligner = Aligner::new(scenario.control_period(), options.robot_timeout, &ids);
    // Robots whose unusable states were logged.
    let mut refused: BTreeSet<u32> = BTreeSet::new();
    let mut complete = false;
    // The launcher registered for the run, if one is: when it is gone the run has ended, whether
    // or not a world said so (an external world's run says nothing when it is interrupted, and a
    // run whose launcher was killed says nothing at all). One already dead (its registration
    // left by `kill -9`) ends the watch at the first look.
    let launcher = launcher_pid(run);
    let mut launcher_checked = Instant::now();
    // Whether it went having removed the run's registration, and with it the run's bus files.
    let mut launcher_cleaned_up = false;
    loop {
        drain_agents(&agents, &ids, &mut recorder, &mut recording);
        while let Some(c) = clock.next_valid(&ids) {
            match c.phase() {
                Some(RunPhase::Finished) => finished_at = Some((c.header.tick, true)),
                Some(RunPhase::Interrupted) => finished_at = Some((c.header.tick, false)),
                Some(RunPhase::Running) => world_ticks = true,
                None => {}
            }
        }
        match options.source {
            Source::Truth => {
                while let Some(t) = truth.next_valid(&ids) {
                    if last_tick.is_some_and(|l| t.header.tick <= l) {
                        continue;
                    }
                    last_tick = Some(t.header.tick);
                    // The agents' streams before every tick, not once per wake-up: in lockstep the
                    // next truth can be queued by the time this one is acknowledged (the world
                    // was waiting only for the ack), and a monitor that went on acknowledging
                    // tick after tick here held the world and agents at full speed while their
                    // trajectories overflowed unread.
                    drain_agents(&agents, &ids, &mut recorder, &mut recording);
                    recording.push_truth(&t);
                    let cars: Vec<CarPose> = t
                        .valid_cars()
                        .iter()
                        .map(|c| CarPose {
                            id: c.id,
                            x: c.x,
                            y: c.y,
                            theta: c.theta,
                            v: c.v,
                            active: c.flags & StateFlags::ACTIVE != 0,
                        })
                        .collect();
                    let dead: Vec<u32> = t
                        .valid_cars()
                        .iter()
                        .filter(|c| c.flags & StateFlags::DEAD != 0)
                        .map(|c| c.id)
                        .collect();
                    observe_tick(
                        &mut recorder,
                        t.header.tick,
                        t.header.sim_time,
                        &cars,
                        &dead,
                        options,
                        &mut next_progress,
                    );
                    if let Some(ack) = ack.as_mut() {
                        ack.send(&MonitorAck {
                            header: Header {
                                tick: t.header.tick,
                                sim_time: t.header.sim_time,
                                ..Header::default()
                            },
                        })?;
                    }
                }
            }
            Source::States => {
                let now = Instant::now();
                for inbox in &states {
                    while let Some(s) = inbox.next_valid(&ids) {
                        if !aligner.push(s, now) && refused.insert(s.id) {
                            tracing::warn!(
                                robot = s.id,
                                sim_time = s.header.sim_time,
                                "a state stamped before the run's start or past any run's end is skipped (said once per robot)"
                            );
                        }
                    }
                }
                for (id, quiet) in aligner.quiet(now) {
                    if recorder.declare_silent(id) {
                        tracing::warn!(
                            robot = id,
                            seconds = quiet.as_secs_f64(),
                            "no state from the robot: declared dead"
                        );
                        emit(json!({
                            "type": "silent",
                            "robot": id,
                            "seconds": quiet.as_secs_f64(),
                            "time": clean_time(recorder.sim_time()),
                        }));
                    }
                }
                let frames =
                    std::iter::from_fn(|| aligner.next_tick(now, &|id| recorder.settled(id)))
                        .collect();
                if let Some(t) = observe_states(
                    frames,
                    &mut recorder,
                    &mut recording,
                    options,
                    &mut next_progress,
                ) {
                    last_tick = Some(t);
                }
                // Without a world ticking the clock the monitor ends the run itself. With one (a
                // simulated world's states) the clock's last tick ends it, as with the truth: the
                // world still publishes ticks after the last car settled, up to that one.
                if !world_ticks
                    && (recorder.agents_settled() == ids.len()
                        || recorder.sim_time() >= scenario.duration)
                {
                    // What a robot that went quiet at its goal held back is still to check.
                    let frames = aligner.flush(now, &|id| recorder.settled(id));
                    observe_states(
                        frames,
                        &mut recorder,
                        &mut recording,
                        options,
                        &mut next_progress,
                    );
                    complete = true;
                    break;
                }
            }
        }
        if let (Some((end, normal)), Some(last)) = (finished_at, last_tick) {
            if last >= end {
                complete = normal;
                break;
            }
        }
        if let Some(pid) = launcher.filter(|_| launcher_checked.elapsed() >= LAUNCHER_CHECK) {
            launcher_checked = Instant::now();
            if live_launcher(run) != Some(pid) {
                tracing::warn!(pid, "the run's launcher is gone: the run has ended");
                emit(json!({"type": "ended", "reason": "launcher_gone", "launcher_pid": pid}));
                launcher_cleaned_up = !registered_launcher(run).exists();
                break;
            }
        }
        if let Some(w) = watcher.as_deref_mut() {
            w.catch_up(&recording);
        }
        if waiter.wait(Duration::from_secs(1))? == WaitOutcome::Terminate {
            break;
        }
    }
    // Events, trajectories and commands sent just before the end are still queued.
    drain_agents(&agents, &ids, &mut recorder, &mut recording);
    for (i, id) in ids.iter().enumerate() {
        let lost = agents.events[i].lost()
            + agents.trajectories[i].lost()
            + agents.stats[i].lost()
            + agents.commands[i].lost();
        recorder.note_lost(*id, lost);
    }
    if let Some(w) = watcher {
        w.finish(&recording);
    }
    if launcher_cleaned_up {
        // The launcher removed the run's bus files on its way out: closing the ports would
        // remove them again, and iceoryx2 warns of a corrupted system for each one that is
        // already gone. The process ends next; nothing is left on disk.
        std::mem::forget(waiter);
        std::mem::forget(agents);
        std::mem::forget((truth, clock, states, ack, bus));
    }
    recording.normalise();
    tracing::info!(ticks = recording.frames.len(), complete, "monitor finished");
    Ok((
        recorder.finish(
            clock_label(options.clock),
            &options.world,
            complete,
            started.elapsed().as_secs_f64(),
        ),
        recording,
    ))
}

fn observe_tick(
    recorder: &mut Recorder,
    tick: u64,
    t: f64,
    cars: &[CarPose],
    dead: &[u32],
    options: &MonitorOptions,
    next_progress: &mut f64,
) {
    for c in recorder.on_tick(tick, t, cars, dead) {
        let mut line = serde_json::to_value(&c).unwrap_or_default();
        line["type"] = json!("collision");
        emit(line);
    }
    if options.progress_every > 0.0 && t + 1e-9 >= *next_progress {
        *next_progress = t + options.progress_every;
        emit(
            // Times as the report writes them: `tick * dt` to the nanosecond, not 4.6000000000000005.
            json!({"type": "progress", "time": clean_time(t), "tick": tick, "at_goal": recorder.agents_at_goal(), "agents": cars.len(), "done": (recorder.done_share() * 1000.0).round() / 1000.0}),
        );
    }
}

/// Records and checks instants of the robots' aligned states; the last one's tick.
fn observe_states(
    frames: Vec<AlignedTick>,
    recorder: &mut Recorder,
    recording: &mut Recording,
    options: &MonitorOptions,
    next_progress: &mut f64,
) -> Option<u64> {
    for frame in &frames {
        recording.push_states(frame.tick, frame.time, &frame.states);
        let cars: Vec<CarPose> = frame.states.iter().map(CarPose::from).collect();
        let dead: Vec<u32> = frame
            .states
            .iter()
            .filter(|s| s.flags & StateFlags::DEAD != 0)
            .map(|s| s.id)
            .collect();
        observe_tick(
            recorder,
            frame.tick,
            frame.time,
            &cars,
            &dead,
            options,
            next_progress,
        );
    }
    frames.last().map(|f| f.tick)
}

/// An inbox for an agent's stream the monitor records, with the deepest buffer the service has;
/// `from_start`: subscribed before anyone published on it.
fn agent_inbox<T: ipc_types::Message>(
    bus: &Bus,
    service: &str,
    from_start: bool,
) -> Result<Inbox<T>, BusError> {
    let inbox = bus.inbox(service, bus.qos().max_buffer)?;
    Ok(if from_start {
        inbox.counting_from_start()
    } else {
        inbox
    })
}

/// Every agent's streams the monitor records.
struct AgentStreams {
    events: Vec<Inbox<AgentEvent>>,
    trajectories: Vec<Inbox<Trajectory>>,
    stats: Vec<Inbox<PlanStats>>,
    commands: Vec<Inbox<Command>>,
}

/// Drains every agent stream into the recorder and the recording; events worth a line go to
/// stdout.
fn drain_agents(
    agents: &AgentStreams,
    ids: &[u32],
    recorder: &mut Recorder,
    recording: &mut Recording,
) {
    for (inbox, id) in agents.events.iter().zip(ids) {
        while let Some(e) = inbox.next_valid_of(ids, *id) {
            recording.push_event(&e);
            if let Some(record) = recorder.on_event(&e) {
                if matches!(
                    e.kind(),
                    Some(
                        EventKind::EmergencyStop
                            | EventKind::CollisionWarning
                            | EventKind::GoalReached
                            | EventKind::StabilityMargin
                    )
                ) {
                    let mut line = serde_json::to_value(&record).unwrap_or_default();
                    line["type"] = json!("event");
                    emit(line);
                }
            }
        }
    }
    for (inbox, id) in agents.trajectories.iter().zip(ids) {
        while let Some(t) = inbox.next_valid_of(ids, *id) {
            recorder.on_trajectory(*id, t.header.tick, t.valid_points());
            recording.push_trajectory(&t);
        }
    }
    for (inbox, id) in agents.stats.iter().zip(ids) {
        while let Some(st) = inbox.next_valid_of(ids, *id) {
            recorder.on_stats(&st);
        }
    }
    for inbox in &agents.commands {
        while let Some(c) = inbox.next_valid(ids) {
            if c.flags & Command::HELLO == 0 {
                recording.push_command(&c);
            }
        }
    }
}
