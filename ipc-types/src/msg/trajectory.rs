//! `fleet/<run-id>/agent/<id>/trajectory`: an agent's committed timed trajectory.
//!
//! Publisher: the agent (one). Subscribers: every other agent (to plan around it), the monitor
//! (to record it and draw it). Rate: once per planning cycle (10 Hz by default), and whenever the
//! agent commits anew (an emergency stop). Points are in time order at the control period, from
//! the commit time on, and the last point is at rest: a car that hears nothing more from its
//! planner can always stop on it. The footprint sizes let others check against it.

use super::{finite, known, within, Header, MessageError, Validate};
use iceoryx2::prelude::ZeroCopySend;

/// Most points a trajectory holds: 512 points at 0.04 s are 20 s of motion.
pub const TRAJECTORY_CAPACITY: usize = 512;

/// One timed state of a trajectory (40 bytes: `t`, `x`, `y`, `theta`, `v`, each f64; s, m, m,
/// rad, m/s).
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct TrajectoryPoint {
    /// Simulated time, s.
    pub t: f64,
    /// Rear-axle x, m.
    pub x: f64,
    /// Rear-axle y, m.
    pub y: f64,
    /// Heading, rad.
    pub theta: f64,
    /// Speed, m/s.
    pub v: f64,
}

/// A committed trajectory.
///
/// | offset | field | type | meaning |
/// |---|---|---|---|
/// | 0 | `header` | [`Header`] | `tick`, `sim_time` of the commit |
/// | 32 | `agent` | u32 | robot id |
/// | 36 | `priority` | u32 | lower is more important |
/// | 40 | `count` | u32 | valid points, <= 512 |
/// | 44 | `flags` | u32 | [`Trajectory::SCRIPTED`], [`Trajectory::EMERGENCY`], [`Trajectory::FINISHED`], [`Trajectory::SECURITY`], [`Trajectory::ANGLE`] |
/// | 48 | `length` | f64 | footprint length, m |
/// | 56 | `width` | f64 | footprint width, m |
/// | 64 | `rear_overhang` | f64 | rear bumper to rear axle, m |
/// | 72 | `points` | [[`TrajectoryPoint`]; 512] | |
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("fleet::Trajectory")]
#[repr(C)]
pub struct Trajectory {
    /// Header.
    pub header: Header,
    /// Robot id.
    pub agent: u32,
    /// Priority, lower is more important.
    pub priority: u32,
    /// Valid points.
    pub count: u32,
    /// Flag bits.
    pub flags: u32,
    /// Footprint length, m.
    pub length: f64,
    /// Footprint width, m.
    pub width: f64,
    /// Rear bumper to rear axle, m.
    pub rear_overhang: f64,
    /// The points; only the first `count` are valid.
    pub points: [TrajectoryPoint; TRAJECTORY_CAPACITY],
}

impl Default for Trajectory {
    fn default() -> Self {
        Self {
            header: Header::default(),
            agent: 0,
            priority: 0,
            count: 0,
            flags: 0,
            length: 0.0,
            width: 0.0,
            rear_overhang: 0.0,
            points: [TrajectoryPoint::default(); TRAJECTORY_CAPACITY],
        }
    }
}

impl Trajectory {
    /// The agent tracks a scripted route: it neither yields nor stops for anyone.
    pub const SCRIPTED: u32 = 1;
    /// The trajectory is an emergency stop.
    pub const EMERGENCY: u32 = 2;
    /// The agent is at its goal and will not move again.
    pub const FINISHED: u32 = 4;
    /// The agent's security flag is up (SPEC 6): a conflict inside the safety steps; its
    /// sampling radius is shortened.
    pub const SECURITY: u32 = 8;
    /// The agent's angle flag is up (SPEC 6): its sampling angle is widened.
    pub const ANGLE: u32 = 16;

    /// The valid points (clamped to the capacity, so a bad `count` cannot index out of bounds).
    pub fn valid_points(&self) -> &[TrajectoryPoint] {
        &self.points[..(self.count as usize).min(TRAJECTORY_CAPACITY)]
    }

    /// Replaces the points by `points` (truncated to the capacity, keeping the last point so the
    /// trajectory still ends where it ends).
    pub fn set_points(&mut self, points: &[TrajectoryPoint]) {
        let n = points.len().min(TRAJECTORY_CAPACITY);
        self.points[..n].copy_from_slice(&points[..n]);
        if points.len() > TRAJECTORY_CAPACITY {
            self.points[TRAJECTORY_CAPACITY - 1] = points[points.len() - 1];
        }
        self.count = n as u32;
    }
}

impl Validate for Trajectory {
    fn validate(&self, known_ids: &[u32]) -> Result<(), MessageError> {
        const M: &str = "Trajectory";
        self.header.validate(M, known_ids)?;
        known(M, "agent", self.agent, known_ids)?;
        within(M, "count", self.count as usize, TRAJECTORY_CAPACITY)?;
        for (field, value) in [
            ("length", self.length),
            ("width", self.width),
            ("rear_overhang", self.rear_overhang),
        ] {
            finite(M, field, value)?;
            if value < 0.0 {
                return Err(MessageError::OutOfRange {
                    message: M,
                    field,
                    value,
                });
            }
        }
        let mut last_t = f64::NEG_INFINITY;
        for p in self.valid_points() {
            for (field, value) in [
                ("points.t", p.t),
                ("points.x", p.x),
                ("points.y", p.y),
                ("points.theta", p.theta),
                ("points.v", p.v),
            ] {
                finite(M, field, value)?;
            }
            if p.t < last_t {
                return Err(MessageError::OutOfRange {
                    message: M,
                    field: "points.t",
                    value: p.t,
                });
            }
            last_t = p.t;
        }
        Ok(())
    }
}
