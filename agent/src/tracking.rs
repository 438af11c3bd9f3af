//! Route tracking: the car follows a fixed reference path with its closed loop.
//!
//! The speed profile (SPEC 4) is planned over the route from the car's speed and followed by arc
//! length; when it has brought the reference to rest with the car still short of the route's end
//! (the car lagged, or was held), the reference is re-rooted at the car's projection and a new
//! profile planned over what remains. A profile that is still valid is kept: re-planning it
//! every cycle from the measured speed turns every small speed error into a new ramp whose
//! feed-forward acceleration overshoots (a 5 Hz chatter of the speed).
//! The committed trajectory is the closed loop simulated forward on the agent's own prediction
//! model until the car is at rest.

use control::{ClosedLoop, ConfigError, ControlStep, RefPath, SpeedProfile};
use ipc_types::{TrajectoryPoint, TRAJECTORY_CAPACITY};
use scenarios::{AgentSpec, ControlSettings};
use vehicle::{CarState, Plant, VehicleParams};

/// Below this remaining distance the route counts as driven: the reference is rest.
const END_TOLERANCE: f64 = 0.05;

/// The accelerations a speed profile is shaped with: the car's limits, halved, so the sluggish
/// longitudinal channel (tau_v = 12 s) can follow the reference instead of saturating.
pub fn profile_limits(p: &VehicleParams) -> (f64, f64) {
    (0.5 * p.max_accel, 0.5 * p.max_decel)
}

/// A car following a fixed route.
#[derive(Debug, Clone)]
pub struct RouteTracker {
    route: RefPath,
    closed_loop: ClosedLoop,
    params: VehicleParams,
    physics_dt: f64,
    min_coast_time: f64,
    hint: usize,
    /// The reference speed of the latest command, where the next profile starts.
    last_v_ref: Option<f64>,
}

impl RouteTracker {
    /// Tracks `points` (the car's start first) with the spec's controllers.
    pub fn new(
        spec: &AgentSpec,
        settings: &ControlSettings,
        points: Vec<[f64; 2]>,
        control_dt: f64,
        physics_dt: f64,
    ) -> Result<Self, TrackerError> {
        let route = RefPath::new(points).map_err(|e| TrackerError::Route(e.to_string()))?;
        let (guidance, speed) = crate::planner::controllers(spec, settings)?;
        let profile = SpeedProfile::plan(
            0.0,
            0.0,
            spec.vehicle.max_speed,
            1.0,
            1.0,
            settings.min_coast_time,
        );
        let closed_loop = ClosedLoop::new(guidance, speed, route.clone(), profile, control_dt)?;
        Ok(Self {
            route,
            closed_loop,
            params: spec.vehicle,
            physics_dt,
            min_coast_time: settings.min_coast_time,
            hint: 0,
            last_v_ref: None,
        })
    }

    /// The whole route.
    pub fn route(&self) -> &RefPath {
        &self.route
    }

    /// Distance left along the route from `state`'s projection.
    pub fn remaining(&mut self, state: &CarState) -> f64 {
        let p = self.route.project(state.x, state.y, self.hint);
        self.hint = p.segment;
        (self.route.length() - p.s).max(0.0)
    }

    /// Keeps the reference while it still leads the car to the route's end; plans it anew (rooted
    /// at the car, over what remains) on the first call and whenever the profile has ended with
    /// the car still short of the end. Re-planning a profile that is still valid would only turn
    /// small speed errors into new ramps.
    pub fn replan(&mut self, state: &CarState) {
        if self.last_v_ref.is_some_and(|v| v > 0.0) {
            return;
        }
        if self.last_v_ref.is_some() && self.remaining(state) < END_TOLERANCE {
            return;
        }
        let p = self.route.project(state.x, state.y, self.hint);
        self.hint = p.segment;
        let remaining = (self.route.length() - p.s).max(0.0);
        let mut points = vec![p.point];
        points.extend(
            self.route.points()[p.segment + 1..]
                .iter()
                .copied()
                .filter(|q| (q[0] - p.point[0]).hypot(q[1] - p.point[1]) > 1e-6),
        );
        let (path, distance) = if remaining < END_TOLERANCE || points.len() < 2 {
            // At the end: hold a short stub along the last direction and a profile of rest.
            let d = self.route.direction(self.route.segment_count() - 1);
            (vec![p.point, [p.point[0] + d[0], p.point[1] + d[1]]], 0.0)
        } else {
            (points, remaining)
        };
        let Ok(path) = RefPath::new(path) else { return };
        let (a_accel, a_decel) = profile_limits(&self.params);
        let profile = SpeedProfile::plan(
            distance,
            self.last_v_ref.unwrap_or(state.v),
            self.params.max_speed,
            a_accel,
            a_decel,
            self.min_coast_time,
        );
        self.closed_loop.set_reference(path, profile);
    }

    /// One control tick.
    pub fn command(&mut self, state: &CarState) -> ControlStep {
        let step = self.closed_loop.command(state);
        self.last_v_ref = Some(step.v_ref);
        step
    }

    /// The committed trajectory from `state` at time `t0`: the closed loop simulated on the
    /// prediction model at the control period until the car is at rest (at most the message
    /// capacity). The first point is `state` itself.
    pub fn predict(&self, state: &CarState, t0: f64, out: &mut Vec<TrajectoryPoint>) {
        out.clear();
        let dt = self.closed_loop.dt_control();
        out.push(point(state, t0));
        let mut cl = self.closed_loop.clone();
        let mut model = Plant::new(self.params, *state, self.physics_dt);
        let mut k = 0usize;
        control::simulate_with(&mut cl, &mut model, TRAJECTORY_CAPACITY - 1, |s, step| {
            k += 1;
            out.push(point(s, t0 + k as f64 * dt));
            !(step.v_ref <= 0.0 && s.v < 1e-3)
        });
        // The trajectory ends at rest even if the capacity ran out first: the last point is
        // where the car would be held.
        if let Some(last) = out.last_mut() {
            last.v = 0.0;
        }
    }
}

fn point(s: &CarState, t: f64) -> TrajectoryPoint {
    TrajectoryPoint {
        t,
        x: s.x,
        y: s.y,
        theta: s.theta,
        v: s.v,
    }
}

/// Why a tracker could not be built.
#[derive(Debug, thiserror::Error)]
pub enum TrackerError {
    /// The route is not a usable polyline.
    #[error("route: {0}")]
    Route(String),
    /// A controller setting is invalid.
    #[error(transparent)]
    Config(#[from] ConfigError),
}
