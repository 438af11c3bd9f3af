//! `fleet/<run-id>/robot/<id>/perception`: the obstacles a robot can sense.
//!
//! Publisher: the world, or a real robot's perception in its place (one). Subscriber: the robot's
//! agent. Rate: planner rate (10 Hz by default). Content: every obstacle whose shape comes within
//! `sensing_range` of the robot (all of them when the range is unlimited), with its position at
//! `header.sim_time` and its velocity (moving obstacles move in straight lines at constant speed).
//! The world's sensing: an obstacle is within range when its bounding disc (about `center`) comes
//! within `sensing_range` of the robot's rear-axle centre; obstacle ids are the scenario's
//! `[[obstacle]]` indices, from 0. The agent keeps every obstacle by `id` until that `id` comes
//! again, and does not filter by `sensing_range`.

use super::{finite, known, within, Header, MessageError, Validate};
use iceoryx2::prelude::ZeroCopySend;

/// Most obstacles one perception message holds.
pub const MAX_OBSTACLES: usize = 256;
/// Most vertices of one polygon obstacle.
pub const MAX_POLYGON_VERTICES: usize = 16;

/// The shape of an obstacle, as [`ObstacleMsg::kind`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum ObstacleKind {
    /// A disc: `center`, `radius`.
    Circle = 1,
    /// An oriented rectangle: `center`, `size` (full lengths), `angle`.
    Rect = 2,
    /// A simple polygon: `vertices[..n_vertices]`, absolute, counter-clockwise or not.
    Polygon = 3,
}

/// One sensed obstacle.
///
/// | offset | field | type | meaning |
/// |---|---|---|---|
/// | 0 | `id` | u32 | obstacle id, stable over the run |
/// | 4 | `kind` | u32 | 1 circle, 2 rect, 3 polygon |
/// | 8 | `n_vertices` | u32 | polygon vertices used |
/// | 12 | `_pad` | u32 | zero |
/// | 16 | `center` | [f64; 2] | m, at `header.sim_time` (polygons: the area centroid, unused by agents) |
/// | 32 | `velocity` | [f64; 2] | m/s |
/// | 48 | `radius` | f64 | m, circles |
/// | 56 | `size` | [f64; 2] | m, rects: full length along `angle`, full width |
/// | 72 | `angle` | f64 | rad, rects |
/// | 80 | `vertices` | [[f64; 2]; 16] | m, polygons, absolute at `header.sim_time` |
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct ObstacleMsg {
    /// Obstacle id.
    pub id: u32,
    /// [`ObstacleKind`] as a number.
    pub kind: u32,
    /// Polygon vertices used.
    pub n_vertices: u32,
    /// Zero.
    pub _pad: u32,
    /// Centre at the message time, m.
    pub center: [f64; 2],
    /// Velocity, m/s.
    pub velocity: [f64; 2],
    /// Radius of a circle, m.
    pub radius: f64,
    /// Full size of a rect, m.
    pub size: [f64; 2],
    /// Orientation of a rect, rad.
    pub angle: f64,
    /// Polygon vertices at the message time, m.
    pub vertices: [[f64; 2]; MAX_POLYGON_VERTICES],
}

impl ObstacleMsg {
    /// The kind, if the number is known.
    pub fn kind(&self) -> Option<ObstacleKind> {
        match self.kind {
            1 => Some(ObstacleKind::Circle),
            2 => Some(ObstacleKind::Rect),
            3 => Some(ObstacleKind::Polygon),
            _ => None,
        }
    }

    fn validate(&self) -> Result<(), MessageError> {
        const M: &str = "Perception";
        let kind = self.kind().ok_or(MessageError::Unknown {
            message: M,
            field: "obstacles.kind",
            value: self.kind as u64,
        })?;
        for (field, value) in [
            ("obstacles.center", self.center[0]),
            ("obstacles.center", self.center[1]),
            ("obstacles.velocity", self.velocity[0]),
            ("obstacles.velocity", self.velocity[1]),
        ] {
            finite(M, field, value)?;
        }
        match kind {
            ObstacleKind::Circle => positive(M, "obstacles.radius", self.radius),
            ObstacleKind::Rect => {
                positive(M, "obstacles.size", self.size[0])?;
                positive(M, "obstacles.size", self.size[1])?;
                finite(M, "obstacles.angle", self.angle)
            }
            ObstacleKind::Polygon => {
                within(
                    M,
                    "obstacles.n_vertices",
                    self.n_vertices as usize,
                    MAX_POLYGON_VERTICES,
                )?;
                if self.n_vertices < 3 {
                    return Err(MessageError::OutOfRange {
                        message: M,
                        field: "obstacles.n_vertices",
                        value: self.n_vertices as f64,
                    });
                }
                for v in &self.vertices[..self.n_vertices as usize] {
                    finite(M, "obstacles.vertices", v[0])?;
                    finite(M, "obstacles.vertices", v[1])?;
                }
                Ok(())
            }
        }
    }
}

fn positive(message: &'static str, field: &'static str, value: f64) -> Result<(), MessageError> {
    finite(message, field, value)?;
    if value > 0.0 {
        Ok(())
    } else {
        Err(MessageError::OutOfRange {
            message,
            field,
            value,
        })
    }
}

/// What one robot senses.
///
/// | offset | field | type | meaning |
/// |---|---|---|---|
/// | 0 | `header` | [`Header`] | |
/// | 32 | `robot` | u32 | robot id |
/// | 36 | `count` | u32 | valid obstacles, <= 256 |
/// | 40 | `sensing_range` | f64 | m; negative: unlimited (everything is known) |
/// | 48 | `obstacles` | [[`ObstacleMsg`]; 256] | |
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("fleet::Perception")]
#[repr(C)]
pub struct Perception {
    /// Header.
    pub header: Header,
    /// Robot id.
    pub robot: u32,
    /// Valid obstacles.
    pub count: u32,
    /// Sensing range, m; negative for unlimited.
    pub sensing_range: f64,
    /// The obstacles; only the first `count` are valid.
    pub obstacles: [ObstacleMsg; MAX_OBSTACLES],
}

impl Default for Perception {
    fn default() -> Self {
        Self {
            header: Header::default(),
            robot: 0,
            count: 0,
            sensing_range: -1.0,
            obstacles: [ObstacleMsg::default(); MAX_OBSTACLES],
        }
    }
}

impl Perception {
    /// The valid obstacles (clamped to the capacity).
    pub fn valid_obstacles(&self) -> &[ObstacleMsg] {
        &self.obstacles[..(self.count as usize).min(MAX_OBSTACLES)]
    }
}

impl Validate for Perception {
    fn validate(&self, known_ids: &[u32]) -> Result<(), MessageError> {
        const M: &str = "Perception";
        self.header.validate(M, known_ids)?;
        known(M, "robot", self.robot, known_ids)?;
        within(M, "count", self.count as usize, MAX_OBSTACLES)?;
        finite(M, "sensing_range", self.sensing_range)?;
        self.valid_obstacles()
            .iter()
            .try_for_each(ObstacleMsg::validate)
    }
}
