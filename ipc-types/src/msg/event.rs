//! `fleet/<run-id>/agent/<id>/event`: what happened to an agent.
//!
//! Publisher: the agent (one). Subscribers: the monitor (records them all in the report), the
//! world (removes a car that left on arrival). Sent when it happens; never dropped on purpose
//! (buffer 256). `value`, `value2`, `value3` carry the numbers of the event, as listed on
//! [`EventKind`]; `text` is a short UTF-8 reason, NUL-padded.

use super::{finite, known, Header, MessageError, Validate};
use iceoryx2::prelude::ZeroCopySend;

/// Bytes of [`AgentEvent::text`].
pub const EVENT_TEXT_LEN: usize = 64;

/// What an event reports, as [`AgentEvent::kind`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u32)]
pub enum EventKind {
    /// The car stopped in its goal region (or entered it, with `on_goal = "leave"`). `value`: the
    /// distance to the goal centre.
    GoalReached = 1,
    /// The car left the environment on arrival.
    Left = 2,
    /// An emergency stop. `other`: the agent it stops for (0: an obstacle or none); `value`: the
    /// stop position's x, `value2`: its y, `value3`: seconds from now to the predicted conflict
    /// (0 when none was predicted); `reason` a [`StopReason`] and `text` the reason.
    EmergencyStop = 3,
    /// Both cars stop and a collision may still happen. `other`: the other agent; `value`: the
    /// predicted separation of the two braking cars, m; `value2`: seconds from now to the
    /// predicted conflict.
    CollisionWarning = 4,
    /// Another agent's trajectory is older than the stale timeout. `other`: that agent; `value`:
    /// its age, s.
    StaleTrajectory = 5,
    /// The pure-pursuit stability margin (SPEC eq. 12, L_fw > v tau - l_fw) is violated.
    /// `value`: L_fw, `value2`: v tau - l_fw.
    StabilityMargin = 6,
    /// The plan was invalidated by new knowledge and the agent replanned. `value`: obstacles newly
    /// sensed.
    Replan = 7,
    /// The agent is alive and about to drive; `value`: 1 if it plans, 0 if it tracks a route.
    Started = 8,
    /// The agent gives way (SPEC 6): its plan passes where `other` (a higher-priority or
    /// scripted agent) passes shortly before, closer than the safety distance: it lets it go
    /// first. `value`: how many seconds after it the plan passes there.
    Yield = 9,
}

impl EventKind {
    /// The kind for a number, if known.
    pub fn from_u32(v: u32) -> Option<Self> {
        use EventKind::*;
        [
            GoalReached,
            Left,
            EmergencyStop,
            CollisionWarning,
            StaleTrajectory,
            StabilityMargin,
            Replan,
            Started,
            Yield,
        ]
        .into_iter()
        .find(|k| *k as u32 == v)
    }

    /// The name used in reports and JSON lines.
    pub fn name(self) -> &'static str {
        match self {
            EventKind::GoalReached => "goal_reached",
            EventKind::Left => "left",
            EventKind::EmergencyStop => "emergency_stop",
            EventKind::CollisionWarning => "collision_warning",
            EventKind::StaleTrajectory => "stale_trajectory",
            EventKind::StabilityMargin => "stability_margin",
            EventKind::Replan => "replan",
            EventKind::Started => "started",
            EventKind::Yield => "yield",
        }
    }
}

/// Why an agent makes an emergency stop, as [`AgentEvent::reason`] of an
/// [`EventKind::EmergencyStop`] (SPEC 6).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u32)]
pub enum StopReason {
    /// The planner found no safe continuation (obstacles, walls).
    NoSafePlan = 1,
    /// A higher-priority (or scripted) agent's trajectory conflicts inside the inner safety
    /// step: the lower-priority agent's plan is rejected.
    InnerConflict = 2,
    /// The higher-priority agent: the lower one's emergency stop alone does not keep them
    /// apart, its own does.
    StopsToo = 3,
    /// The higher-priority agent: not even both stopping keeps the safety distance; a
    /// [`EventKind::CollisionWarning`] goes out with it.
    BothStop = 4,
    /// An agent whose trajectory went stale (treated as a standing obstacle) is in the way.
    StaleAgent = 5,
}

impl StopReason {
    /// The reason for a number, if known.
    pub fn from_u32(v: u32) -> Option<Self> {
        use StopReason::*;
        [NoSafePlan, InnerConflict, StopsToo, BothStop, StaleAgent]
            .into_iter()
            .find(|k| *k as u32 == v)
    }

    /// The name used in reports and JSON lines.
    pub fn name(self) -> &'static str {
        match self {
            StopReason::NoSafePlan => "no_safe_plan",
            StopReason::InnerConflict => "inner_conflict",
            StopReason::StopsToo => "stops_too",
            StopReason::BothStop => "both_stop",
            StopReason::StaleAgent => "stale_agent",
        }
    }
}

/// One event.
///
/// | offset | field | type | meaning |
/// |---|---|---|---|
/// | 0 | `header` | [`Header`] | when |
/// | 32 | `agent` | u32 | who |
/// | 36 | `kind` | u32 | [`EventKind`] |
/// | 40 | `other` | u32 | the other agent, 0 for none |
/// | 44 | `reason` | u32 | kind-specific code |
/// | 48 | `x`, `y`, `theta`, `v` | 4 x f64 | where and how fast, m, rad, m/s |
/// | 80 | `value`, `value2`, `value3` | 3 x f64 | kind-specific numbers |
/// | 104 | `text` | [u8; 64] | UTF-8 reason, NUL-padded |
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("fleet::AgentEvent")]
#[repr(C)]
pub struct AgentEvent {
    /// Header.
    pub header: Header,
    /// Who.
    pub agent: u32,
    /// [`EventKind`] as a number.
    pub kind: u32,
    /// The other agent, 0 for none.
    pub other: u32,
    /// Kind-specific code.
    pub reason: u32,
    /// Rear-axle x, m.
    pub x: f64,
    /// Rear-axle y, m.
    pub y: f64,
    /// Heading, rad.
    pub theta: f64,
    /// Speed, m/s.
    pub v: f64,
    /// First number of the event.
    pub value: f64,
    /// Second number.
    pub value2: f64,
    /// Third number.
    pub value3: f64,
    /// Short reason, UTF-8, NUL-padded.
    pub text: [u8; EVENT_TEXT_LEN],
}

impl Default for AgentEvent {
    fn default() -> Self {
        Self {
            header: Header::default(),
            agent: 0,
            kind: 0,
            other: 0,
            reason: 0,
            x: 0.0,
            y: 0.0,
            theta: 0.0,
            v: 0.0,
            value: 0.0,
            value2: 0.0,
            value3: 0.0,
            text: [0; EVENT_TEXT_LEN],
        }
    }
}

impl AgentEvent {
    /// The kind, if known.
    pub fn kind(&self) -> Option<EventKind> {
        EventKind::from_u32(self.kind)
    }

    /// Stores `text`, cut at a character boundary to fit.
    pub fn set_text(&mut self, text: &str) {
        self.text = [0; EVENT_TEXT_LEN];
        let mut end = text.len().min(EVENT_TEXT_LEN);
        while !text.is_char_boundary(end) {
            end -= 1;
        }
        self.text[..end].copy_from_slice(&text.as_bytes()[..end]);
    }

    /// The text, up to the first NUL; invalid UTF-8 is replaced.
    pub fn text(&self) -> String {
        let end = self
            .text
            .iter()
            .position(|b| *b == 0)
            .unwrap_or(EVENT_TEXT_LEN);
        String::from_utf8_lossy(&self.text[..end]).into_owned()
    }
}

impl Validate for AgentEvent {
    fn validate(&self, known_ids: &[u32]) -> Result<(), MessageError> {
        const M: &str = "AgentEvent";
        self.header.validate(M, known_ids)?;
        known(M, "agent", self.agent, known_ids)?;
        if self.kind().is_none() {
            return Err(MessageError::Unknown {
                message: M,
                field: "kind",
                value: self.kind as u64,
            });
        }
        if self.other != 0 {
            known(M, "other", self.other, known_ids)?;
        }
        if self.kind == EventKind::EmergencyStop as u32
            && StopReason::from_u32(self.reason).is_none()
        {
            return Err(MessageError::Unknown {
                message: M,
                field: "reason",
                value: self.reason as u64,
            });
        }
        for (field, value) in [
            ("x", self.x),
            ("y", self.y),
            ("theta", self.theta),
            ("v", self.v),
            ("value", self.value),
            ("value2", self.value2),
            ("value3", self.value3),
        ] {
            finite(M, field, value)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn event_text_is_cut_at_a_character_boundary() {
        let mut e = AgentEvent::default();
        let long = "é".repeat(40);
        e.set_text(&long);
        assert_eq!(e.text(), "é".repeat(32));
        e.set_text("blocked");
        assert_eq!(e.text(), "blocked");
    }

    #[test]
    fn event_kinds_round_trip_through_their_numbers() {
        for v in 1..=9 {
            assert_eq!(EventKind::from_u32(v).map(|k| k as u32), Some(v));
        }
        assert_eq!(EventKind::from_u32(0), None);
        assert_eq!(EventKind::from_u32(99), None);
        for v in 1..=5 {
            assert_eq!(StopReason::from_u32(v).map(|k| k as u32), Some(v));
        }
        assert_eq!(StopReason::from_u32(0), None);
    }
}
