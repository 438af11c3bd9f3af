//! The yardstick `fleet bench planner` times beside the planner: a naive closed loop of the same
//! car and controllers, so that checked steps per second can be read as a ratio that means the
//! same on a slow host and a fast one.
//!
//! Naive on purpose: each control step of [`NAIVE_STEP`] seconds asks the agent's own steering
//! law and speed controller for a command, integrates the car's model with [`NAIVE_SUBSTEPS`]
//! explicit Euler substeps (its derivative, with the sine, cosine and tangent it needs, computed
//! afresh on every substep), and tests the footprint, the same rectangle the planner checks,
//! against each of [`NAIVE_DISCS`] discs (the disc's centre in the car's frame, the closest point
//! of the rectangle to it); no tree, no grid, nothing carried from step to step. The car drives a straight line
//! from its start toward its goal and starts again from its start when it stops there.

use super::super::controllers;
use control::{ClosedLoop, RefPath, SpeedProfile};
use scenarios::Scenario;
use std::time::{Duration, Instant};
use vehicle::{derivative, wrap_angle, CarState};

/// Seconds of one control step of the yardstick.
pub const NAIVE_STEP: f64 = 0.04;
/// Euler substeps per control step.
pub const NAIVE_SUBSTEPS: usize = 4;
/// Discs every step is tested against.
pub const NAIVE_DISCS: usize = 120;

/// One timing of [`bench_naive_loop`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct NaiveSample {
    /// Control steps simulated and tested.
    pub steps: u64,
    /// Steps whose footprint touched a disc (kept so that the tests cannot be optimised away;
    /// the discs lie beside the line, so it stays small).
    pub hits: u64,
    /// Times the car stopped at the line's end and started again.
    pub restarts: u64,
    /// Wall-clock time of the loop.
    pub elapsed: Duration,
}

impl NaiveSample {
    /// Steps per second of wall-clock time (0 for an empty sample).
    pub fn steps_per_s(&self) -> f64 {
        let secs = self.elapsed.as_secs_f64();
        if secs > 0.0 {
            self.steps as f64 / secs
        } else {
            0.0
        }
    }
}

/// [`NAIVE_DISCS`] discs of 0.5 m radius in two rows 6 m either side of the line from `a` to
/// `b`, evenly along it: `(x, y, radius)`.
fn discs_beside(a: [f64; 2], b: [f64; 2]) -> Vec<[f64; 3]> {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len = dx.hypot(dy).max(1e-9);
    let (ux, uy) = (dx / len, dy / len);
    (0..NAIVE_DISCS)
        .map(|i| {
            let along = len * (i / 2) as f64 / (NAIVE_DISCS / 2) as f64;
            let side = if i % 2 == 0 { 6.0 } else { -6.0 };
            [
                a[0] + ux * along - uy * side,
                a[1] + uy * along + ux * side,
                0.5,
            ]
        })
        .collect()
}

/// Times `steps` control steps of the naive closed loop of agent `agent_id` of `scenario` (its
/// car and its limits, its steering law and speed controller; it starts at rest, facing its
/// goal); `None` for an unknown agent, controllers that cannot be built, or a goal at the start.
pub fn bench_naive_loop(scenario: &Scenario, agent_id: u32, steps: u64) -> Option<NaiveSample> {
    let spec = scenario.agent(agent_id)?;
    let (guidance, speed) = controllers(spec, &scenario.control).ok()?;
    let p = spec.vehicle;
    let a = [spec.start.x, spec.start.y];
    let b = [spec.goal.x, spec.goal.y];
    let line = RefPath::new(vec![a, b]).ok()?;
    let profile = SpeedProfile::plan(
        line.length(),
        0.0,
        p.max_speed,
        p.max_accel,
        p.max_decel,
        scenario.control.min_coast_time,
    );
    let mut cl = ClosedLoop::new(guidance, speed, line, profile, NAIVE_STEP).ok()?;
    let discs = discs_beside(a, b);
    let offset = p.footprint_offset();
    let (half_l, half_w) = (0.5 * p.length, 0.5 * p.width);
    let at_start = CarState {
        x: a[0],
        y: a[1],
        theta: (b[1] - a[1]).atan2(b[0] - a[0]),
        ..CarState::default()
    };
    let h = NAIVE_STEP / NAIVE_SUBSTEPS as f64;
    let mut s = at_start;
    let mut sample = NaiveSample::default();
    let mut moved = false;
    let started = Instant::now();
    for _ in 0..steps {
        let cmd = cl.command(&s).actuation;
        for _ in 0..NAIVE_SUBSTEPS {
            let d = derivative(&p, &s, cmd);
            s.x += d.x * h;
            s.y += d.y * h;
            s.theta = wrap_angle(s.theta + d.theta * h);
            s.v = (s.v + d.v * h).max(0.0);
            s.delta = (s.delta + d.delta * h).clamp(-p.max_steer, p.max_steer);
        }
        let (sin, cos) = s.theta.sin_cos();
        let (cx, cy) = (s.x + offset * cos, s.y + offset * sin);
        for &[x, y, r] in &discs {
            let (ex, ey) = (x - cx, y - cy);
            // The disc's centre in the car's frame, and its distance from the rectangle.
            let along = (ex * cos + ey * sin).abs() - half_l;
            let across = (ey * cos - ex * sin).abs() - half_w;
            let (ox, oy) = (along.max(0.0), across.max(0.0));
            if ox * ox + oy * oy < r * r {
                sample.hits += 1;
            }
        }
        sample.steps += 1;
        moved |= s.v > 0.1;
        if moved && s.v < 1e-3 {
            s = at_start;
            cl.reset();
            moved = false;
            sample.restarts += 1;
        }
    }
    sample.elapsed = started.elapsed();
    Some(sample)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_naive_car_drives_its_line_to_the_end_and_starts_again() {
        let scenario = scenarios::load_named("clutter").unwrap();
        let agent = scenario.agents[0].id;
        let sample = bench_naive_loop(&scenario, agent, 20_000).unwrap();
        assert_eq!(sample.steps, 20_000);
        // 800 simulated seconds: the car must reach the end of its line and stop there many
        // times over, and the discs 6 m beside the line must stay clear of it.
        assert!(sample.restarts >= 5, "{sample:?}");
        assert_eq!(sample.hits, 0, "{sample:?}");
    }

    #[test]
    fn an_unknown_agent_has_no_naive_loop() {
        let scenario = scenarios::load_named("clutter").unwrap();
        assert!(bench_naive_loop(&scenario, 999, 10).is_none());
    }
}
