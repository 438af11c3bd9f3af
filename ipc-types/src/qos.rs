//! Service limits, from one place.
//!
//! iceoryx2 fixes a service's limits when it is first created; a later opener only checks that
//! what it asks for fits. Every process therefore asks for exactly these values, computed from
//! the number of agents in the scenario, so whoever comes first creates the same service.

/// The limits of every service of a run with `agents` robots.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Qos {
    /// Publishers per service: the owner, a bridge bringing in what another host published,
    /// and one spare, so a restarted process can re-open before the dead one is cleaned up.
    pub max_publishers: usize,
    /// Subscribers per service: every agent (trajectories are read by all), the monitor, the
    /// world, the launcher and a few attached observers (`monitor --run-id`).
    pub max_subscribers: usize,
    /// Nodes per service: every process of the run plus observers.
    pub max_nodes: usize,
    /// Notifiers per event service: as many as publishers.
    pub max_notifiers: usize,
    /// Listeners per event service: as many as subscribers.
    pub max_listeners: usize,
    /// History kept by publishers and delivered to late subscribers.
    pub history: usize,
    /// Largest subscriber buffer a service allows.
    pub max_buffer: usize,
}

/// How many observers (attached monitors, tools) may join a run besides its own processes.
pub const OBSERVERS: usize = 4;

impl Qos {
    /// The limits for a run with `agents` robots.
    pub fn for_agents(agents: usize) -> Self {
        // Agents, world, monitor, launcher, and a bridge to other hosts (two nodes).
        let processes = agents + 5;
        Self {
            max_publishers: 3,
            max_subscribers: processes + OBSERVERS,
            max_nodes: processes + OBSERVERS + 2,
            max_notifiers: processes + OBSERVERS,
            max_listeners: processes + OBSERVERS,
            history: 1,
            max_buffer: 256,
        }
    }
}

/// The subscriber buffer each topic asks for. Safe overflow is on everywhere: a full buffer drops
/// its oldest sample rather than blocking the publisher (a dead subscriber must never stall a run).
pub mod buffer {
    /// Clock ticks: one per control tick; the lockstep world waits for everyone, so few queue.
    pub const CLOCK: usize = 16;
    /// Robot states: the newest matters, a few may queue while an agent plans.
    pub const STATE: usize = 8;
    /// Perception: the newest matters.
    pub const PERCEPTION: usize = 2;
    /// Commands: the world must see every one of a tick.
    pub const COMMAND: usize = 16;
    /// Trajectories: the newest matters; lockstep keeps the latest stamped before the tick.
    pub const TRAJECTORY: usize = 8;
    /// Events must not be lost.
    pub const EVENT: usize = 256;
    /// Truth: the lockstep world waits for the monitor's ack, real time may queue.
    pub const TRUTH: usize = 64;
    /// Planning statistics: the monitor sums them all.
    pub const STATS: usize = 64;
    /// Acks.
    pub const ACK: usize = 16;
}
