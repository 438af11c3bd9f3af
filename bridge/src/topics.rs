//! The run's services as the bridge carries them: for each, a [`Tap`] that reads what this
//! host's processes publish, a [`Feed`] that publishes what other hosts did, and the kind of
//! message, for the counts and for noticing the run's end.

use ipc_types::bus::{Bus, BusError, Wakeable};
use ipc_types::names::RunId;
use ipc_types::qos::buffer;
use ipc_types::relay::{Feed, FeedId, Tap, Tapped};
use ipc_types::wire::{self, WireError};
use ipc_types::{
    AgentEvent, ClockTick, Command, Message, MessageError, MonitorAck, Perception, PlanStats,
    RobotState, Trajectory, Truth,
};

/// The kind of message a service carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum TopicKind {
    /// `clock`
    Clock,
    /// `robot/<id>/state`
    State,
    /// `robot/<id>/perception`
    Perception,
    /// `robot/<id>/command`
    Command,
    /// `agent/<id>/trajectory`
    Trajectory,
    /// `agent/<id>/event`
    Event,
    /// `agent/<id>/stats`
    Stats,
    /// `world/truth`
    Truth,
    /// `monitor/ack`
    Ack,
}

impl TopicKind {
    /// Every kind, in the contract's order.
    pub const ALL: [TopicKind; 9] = [
        Self::Clock,
        Self::State,
        Self::Perception,
        Self::Command,
        Self::Trajectory,
        Self::Event,
        Self::Stats,
        Self::Truth,
        Self::Ack,
    ];

    /// The topic's name in the contract.
    pub fn name(self) -> &'static str {
        match self {
            Self::Clock => "clock",
            Self::State => "state",
            Self::Perception => "perception",
            Self::Command => "command",
            Self::Trajectory => "trajectory",
            Self::Event => "event",
            Self::Stats => "stats",
            Self::Truth => "truth",
            Self::Ack => "ack",
        }
    }

    /// Its Zenoh priority: what a car's control loop waits for first (clock, states, commands,
    /// acknowledgements), then what plans are made of (trajectories, events), then the bulk
    /// (perception, truth, statistics). Each priority has its own queue on the link, so a
    /// perception's tens of kilobytes never hold a state back.
    pub fn priority(self) -> zenoh::qos::Priority {
        use zenoh::qos::Priority;
        match self {
            Self::Clock | Self::State | Self::Command | Self::Ack => Priority::RealTime,
            Self::Trajectory | Self::Event => Priority::InteractiveHigh,
            Self::Perception | Self::Truth | Self::Stats => Priority::Data,
        }
    }
}

/// Every service of run `run` for robots `ids`: its name and kind.
pub fn services(run: &RunId, ids: &[u32]) -> Vec<(String, TopicKind)> {
    let mut v = vec![
        (run.clock(), TopicKind::Clock),
        (run.world_truth(), TopicKind::Truth),
        (run.monitor_ack(), TopicKind::Ack),
    ];
    for &id in ids {
        v.extend([
            (run.robot_state(id), TopicKind::State),
            (run.robot_perception(id), TopicKind::Perception),
            (run.robot_command(id), TopicKind::Command),
            (run.agent_trajectory(id), TopicKind::Trajectory),
            (run.agent_event(id), TopicKind::Event),
            (run.agent_stats(id), TopicKind::Stats),
        ]);
    }
    v
}

/// What a tap handed over.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Taken {
    /// A valid message published on this host: its bytes.
    Local(Vec<u8>),
    /// An invalid one (logged), skipped.
    Invalid,
    /// One the bridge brought in itself, skipped.
    Echo,
}

/// A service read on this host, whatever its message type.
pub trait LocalSide {
    /// The next queued sample, if any.
    fn take(&self, ids: &[u32], feeds: &[FeedId]) -> Option<Taken>;
    /// What wakes the bridge for it.
    fn wakeable(&self) -> &dyn Wakeable;
}

/// Why bytes from another host were not published here.
#[derive(Debug, thiserror::Error)]
pub enum ForwardError {
    /// Not the size of the service's message.
    #[error(transparent)]
    Wire(#[from] WireError),
    /// The message failed validation.
    #[error(transparent)]
    Invalid(#[from] MessageError),
    /// The bus refused it.
    #[error(transparent)]
    Bus(#[from] BusError),
}

/// What a feed published: the header's sender and sequence number, and whether the message
/// ends the run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Forwarded {
    /// Header `sender`.
    pub sender: u32,
    /// Header `seq`.
    pub seq: u64,
    /// A clock message saying the run is over.
    pub ends_run: bool,
}

/// A service published on this host for others, whatever its message type.
pub trait RemoteSide {
    /// Validates `bytes` as the service's message and publishes it as it is.
    fn forward(&mut self, bytes: &[u8], ids: &[u32]) -> Result<Forwarded, ForwardError>;
    /// The feed's publisher id.
    fn id(&self) -> FeedId;
}

impl<T: Message> LocalSide for Tap<T> {
    fn take(&self, ids: &[u32], feeds: &[FeedId]) -> Option<Taken> {
        Some(match self.next(ids, feeds)? {
            Tapped::Local(msg) => Taken::Local(wire::as_bytes(&msg).to_vec()),
            Tapped::Invalid => Taken::Invalid,
            Tapped::Echo => Taken::Echo,
        })
    }

    fn wakeable(&self) -> &dyn Wakeable {
        self
    }
}

impl<T: Message + MaybeClock> RemoteSide for Feed<T> {
    fn forward(&mut self, bytes: &[u8], ids: &[u32]) -> Result<Forwarded, ForwardError> {
        let msg: T = wire::from_bytes(bytes)?;
        msg.validate(ids)?;
        Feed::forward(self, &msg)?;
        Ok(Forwarded {
            sender: msg.header().sender,
            seq: msg.header().seq,
            ends_run: msg.ends_run(),
        })
    }

    fn id(&self) -> FeedId {
        Feed::id(self)
    }
}

/// Whether a message is the clock's last.
pub trait MaybeClock {
    /// True for a clock tick whose phase ends the run.
    fn ends_run(&self) -> bool {
        false
    }
}

impl MaybeClock for ClockTick {
    fn ends_run(&self) -> bool {
        self.phase().is_some_and(|p| p.is_end())
    }
}

impl MaybeClock for RobotState {}
impl MaybeClock for Perception {}
impl MaybeClock for Command {}
impl MaybeClock for Trajectory {}
impl MaybeClock for AgentEvent {}
impl MaybeClock for PlanStats {}
impl MaybeClock for Truth {}
impl MaybeClock for MonitorAck {}

/// A tap on `service` of `kind`.
pub fn tap(bus: &Bus, service: &str, kind: TopicKind) -> Result<Box<dyn LocalSide>, BusError> {
    Ok(match kind {
        TopicKind::Clock => Box::new(bus.tap::<ClockTick>(service, buffer::CLOCK)?),
        TopicKind::State => Box::new(bus.tap::<RobotState>(service, buffer::STATE)?),
        TopicKind::Perception => Box::new(bus.tap::<Perception>(service, buffer::PERCEPTION)?),
        TopicKind::Command => Box::new(bus.tap::<Command>(service, buffer::COMMAND)?),
        TopicKind::Trajectory => Box::new(bus.tap::<Trajectory>(service, buffer::TRAJECTORY)?),
        TopicKind::Event => Box::new(bus.tap::<AgentEvent>(service, buffer::EVENT)?),
        TopicKind::Stats => Box::new(bus.tap::<PlanStats>(service, buffer::STATS)?),
        TopicKind::Truth => Box::new(bus.tap::<Truth>(service, buffer::TRUTH)?),
        TopicKind::Ack => Box::new(bus.tap::<MonitorAck>(service, buffer::ACK)?),
    })
}

/// A feed on `service` of `kind`.
pub fn feed(bus: &Bus, service: &str, kind: TopicKind) -> Result<Box<dyn RemoteSide>, BusError> {
    Ok(match kind {
        TopicKind::Clock => Box::new(bus.feed::<ClockTick>(service)?),
        TopicKind::State => Box::new(bus.feed::<RobotState>(service)?),
        TopicKind::Perception => Box::new(bus.feed::<Perception>(service)?),
        TopicKind::Command => Box::new(bus.feed::<Command>(service)?),
        TopicKind::Trajectory => Box::new(bus.feed::<Trajectory>(service)?),
        TopicKind::Event => Box::new(bus.feed::<AgentEvent>(service)?),
        TopicKind::Stats => Box::new(bus.feed::<PlanStats>(service)?),
        TopicKind::Truth => Box::new(bus.feed::<Truth>(service)?),
        TopicKind::Ack => Box::new(bus.feed::<MonitorAck>(service)?),
    })
}
