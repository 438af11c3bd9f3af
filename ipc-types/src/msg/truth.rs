//! `fleet/<run-id>/world/truth`: the whole world at one tick, for the monitor.
//!
//! Publisher: the world (one). Subscribers: the monitor and observers. Rate: every control tick,
//! after the tick's states. Agents never read it: it is what they cannot know.

use super::{finite, known, within, Header, MessageError, Validate, MAX_AGENTS, MAX_OBSTACLES};
use iceoryx2::prelude::ZeroCopySend;

/// One car in the truth (48 bytes): `id` u32, `flags` u32 ([`super::StateFlags`]), then `x`, `y`,
/// `theta`, `v`, `delta` as f64.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct TruthCar {
    /// Robot id.
    pub id: u32,
    /// [`super::StateFlags`] bits.
    pub flags: u32,
    /// Rear-axle x, m.
    pub x: f64,
    /// Rear-axle y, m.
    pub y: f64,
    /// Heading, rad.
    pub theta: f64,
    /// Speed, m/s.
    pub v: f64,
    /// Steering angle, rad.
    pub delta: f64,
}

/// The truth of one tick.
///
/// | offset | field | type | meaning |
/// |---|---|---|---|
/// | 0 | `header` | [`Header`] | the tick |
/// | 32 | `n_cars` | u32 | valid cars |
/// | 36 | `n_obstacles` | u32 | valid obstacle centres |
/// | 40 | `cars` | [[`TruthCar`]; 64] | |
/// | 3112 | `obstacle_centers` | [[f64; 2]; 256] | every scenario obstacle's centre now, by id |
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("fleet::Truth")]
#[repr(C)]
pub struct Truth {
    /// Header.
    pub header: Header,
    /// Valid cars.
    pub n_cars: u32,
    /// Valid obstacle centres.
    pub n_obstacles: u32,
    /// The cars.
    pub cars: [TruthCar; MAX_AGENTS],
    /// Obstacle centres at this tick, indexed by obstacle id.
    pub obstacle_centers: [[f64; 2]; MAX_OBSTACLES],
}

impl Default for Truth {
    fn default() -> Self {
        Self {
            header: Header::default(),
            n_cars: 0,
            n_obstacles: 0,
            cars: [TruthCar::default(); MAX_AGENTS],
            obstacle_centers: [[0.0; 2]; MAX_OBSTACLES],
        }
    }
}

impl Truth {
    /// The valid cars.
    pub fn valid_cars(&self) -> &[TruthCar] {
        &self.cars[..(self.n_cars as usize).min(MAX_AGENTS)]
    }
    /// The valid obstacle centres.
    pub fn valid_obstacles(&self) -> &[[f64; 2]] {
        &self.obstacle_centers[..(self.n_obstacles as usize).min(MAX_OBSTACLES)]
    }
}

impl Validate for Truth {
    fn validate(&self, known_ids: &[u32]) -> Result<(), MessageError> {
        const M: &str = "Truth";
        self.header.validate(M, known_ids)?;
        within(M, "n_cars", self.n_cars as usize, MAX_AGENTS)?;
        within(M, "n_obstacles", self.n_obstacles as usize, MAX_OBSTACLES)?;
        for c in self.valid_cars() {
            known(M, "cars.id", c.id, known_ids)?;
            for (field, value) in [
                ("cars.x", c.x),
                ("cars.y", c.y),
                ("cars.theta", c.theta),
                ("cars.v", c.v),
                ("cars.delta", c.delta),
            ] {
                finite(M, field, value)?;
            }
        }
        for o in self.valid_obstacles() {
            finite(M, "obstacle_centers", o[0])?;
            finite(M, "obstacle_centers", o[1])?;
        }
        Ok(())
    }
}
