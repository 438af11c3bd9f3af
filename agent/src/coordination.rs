//! Coordination between agents (SPEC 6), without the bus.
//!
//! Every agent publishes its committed timed trajectory each cycle; a [`Coordinator`] keeps the
//! latest one of every other agent ([`Coordinator::hear`]) and, each planning cycle:
//!
//! 1. decides whom the planner must plan around ([`Coordinator::refresh`]): scripted agents
//!    (routes: human-driven traffic that neither yields nor stops) and higher-priority agents
//!    always, as time-indexed obstacles; lower-priority ones only while they make an emergency
//!    stop or stand parked at their goal, or after this one had to stop for them
//!    ([`Coordinator::stopped_for`]), since the emergency-stop rules are the one way a
//!    lower-priority agent constrains a higher one. An agent whose trajectory is older than the
//!    stale timeout becomes a standing obstacle where full braking along its last trajectory
//!    would leave it (the world's watchdog brakes a silent car), and a [`Note::Stale`] says so
//!    once.
//! 2. checks the trajectory about to be committed against every other agent's over the two
//!    safety steps ([`Coordinator::assess`]): a conflict with an agent that outranks this one
//!    inside the outer horizon raises the security and angle flags (wider sampling next cycle),
//!    inside the inner one it also rejects the plan (emergency stop); a conflict with a
//!    lower-priority agent inside the inner horizon raises weaker flags and runs the
//!    higher-priority side of the decision ([`emergency_decision`]). When the planner found no
//!    safe plan at all there is nothing to assess: the stop itself is checked
//!    ([`Coordinator::stop_warnings`]), so a car braking too close to another still warns.
//!
//! Both agents of a pair run the same rules on the same published trajectories, so the
//! decentralised decisions agree without a message exchange.
//!
//! Two cars already closer than the safety distance (both stopped short after an emergency
//! stop, say) would see every plan of theirs, even one that drives apart, conflict at its first
//! step: they would stand there for ever. So between such a pair both the planner and the
//! check use what is left of the margin ([`residual_margin`]): a car inside another's safety
//! distance may move, but not closer than the gap the pair had when it came inside, less
//! [`MARGIN_SLACK`]. The margin is held from that cycle on ([`held_margin`]) until the pair is
//! the safety distance apart again; taken afresh from the gap every cycle, it would let a car
//! that drives on close in by the slack a cycle (a higher-priority car once passed a waiting
//! one at 1.61 m that way).
//!
//! A car cannot reverse, so a pair that stops at (or just outside) the margin it keeps, nose to
//! nose say, may have no way out that does not first come closer: both would stand there for
//! ever. A car stuck that way (standing, no plan that takes it anywhere, for a second) lowers
//! its margin to every standing car near it by [`MARGIN_SLACK`] ([`Coordinator::unstick`]):
//! first to the gap less the slack, then by the slack again each further second it stays
//! stuck, down to [`MIN_MARGIN`], until some way out keeps it (a turn out of a nose-to-nose
//! stop sweeps a corner a metre or more towards the other car). Every plan still keeps the
//! lowered margin from the other's published trajectory, and the other stands. Toward a
//! planning car of higher priority it waits [`OUTRANKED_EPISODES`] such seconds first: both
//! lowering at once, both would find a way out in the same cycle, each then block the other's
//! and stop again, for ever; this way the higher one moves first. The margin is
//! then held as above, and released only once the pair is [`MARGIN_SLACK`] beyond the safety
//! distance apart, so that the rule has no gap at the safety distance itself.

use crate::planner::{speed_at, trajectory_pose_at, Knowledge, OtherTrajectory};
use ipc_types::{StopReason, Trajectory, TrajectoryPoint, WATCHDOG_TIMEOUT};
use scenarios::geometry::{Footprint, PlacedFootprint};
use scenarios::{CoordinationSettings, OnGoal, Scenario, VehicleParams};
use std::borrow::Cow;
use std::collections::BTreeMap;

/// The unit of the safety steps, s (SPEC 6 counts the horizons in 0.04 s steps).
pub const SAFETY_STEP: f64 = 0.04;

/// Points between the poses [`Coordinator::yields`] compares (0.2 s at the control rate: a car
/// moves well under the safety distance in that time).
pub const YIELD_CHECK_STEPS: usize = 5;

/// How much later (s) than a higher-priority agent a plan may pass the same spot for the agent to
/// count as giving way to it.
pub const YIELD_WINDOW: f64 = 20.0;

/// How far beyond the safety distance (m) an agent this one stopped for must be before it is
/// no longer planned around: two seconds at 4 m/s.
pub const RELEASE_DISTANCE: f64 = 8.0;

/// Slack under the current gap, m.
pub const MARGIN_SLACK: f64 = 0.2;

/// The least margin ever used, m (footprint contact is a collision whatever the margin).
pub const MIN_MARGIN: f64 = 0.2;

/// Below this speed (m/s) another car counts as standing for [`Coordinator::unstick`].
const STANDING_SPEED: f64 = 0.05;

/// Stuck periods a car waits before it lowers its margin to a planning car of higher priority
/// ([`Coordinator::unstick`]): one more than that car needs to lower its own margin from the
/// safety distance to [`MIN_MARGIN`] at the default safety distance of 2 m.
pub const OUTRANKED_EPISODES: u32 = 10;

/// The safety distance to use between two cars `gap` metres apart now: the full `safety`
/// unless they are already closer, then the gap less [`MARGIN_SLACK`] (at least
/// [`MIN_MARGIN`]).
pub fn residual_margin(safety: f64, gap: f64) -> f64 {
    if gap >= safety {
        safety
    } else {
        release_margin(safety, gap)
    }
}

/// The margin a stuck car takes afresh ([`Coordinator::unstick`]): the gap less
/// [`MARGIN_SLACK`], between [`MIN_MARGIN`] and `safety`. Unlike [`residual_margin`] it is
/// below `safety` already from `safety + MARGIN_SLACK` on, continuous in the gap.
pub fn release_margin(safety: f64, gap: f64) -> f64 {
    (gap - MARGIN_SLACK).max(MIN_MARGIN).min(safety)
}

/// The safety distance between a pair `gap` metres apart now that was given `held` when it came
/// inside the safety distance: `held` while the gap has not shrunk below it, otherwise (no
/// margin held yet, or something other than a checked plan, a braking car say, brought them
/// closer) the [`residual_margin`] of the gap now.
pub fn held_margin(safety: f64, held: Option<f64>, gap: f64) -> f64 {
    match held {
        Some(h) if gap >= h => h,
        _ => residual_margin(safety, gap),
    }
}

/// Footprint-to-footprint distance (0 on contact), cheap for footprints far apart: beyond
/// their bounding discs' gap of 10 m the discs' gap is returned, a lower bound that is enough to
/// tell "far".
fn footprint_gap(a: &PlacedFootprint, b: &PlacedFootprint) -> f64 {
    let (ca, cb) = (a.center(), b.center());
    let gap = (ca[0] - cb[0]).hypot(ca[1] - cb[1]) - a.bounding_radius() - b.bounding_radius();
    if gap > 10.0 {
        return gap;
    }
    a.distance(b)
}

/// Every [`YIELD_CHECK_STEPS`]-th pose of a motion (and its last), placed.
fn sparse(m: &Motion) -> Vec<(f64, PlacedFootprint)> {
    let pts = m.points();
    pts.iter()
        .step_by(YIELD_CHECK_STEPS)
        .chain(std::iter::once(&pts[pts.len() - 1]))
        .map(|p| (p.t, m.footprint.at(p.x, p.y, p.theta)))
        .collect()
}

/// A car's motion: timed rear-axle poses (in time order, not empty) and its footprint.
#[derive(Debug, Clone)]
pub struct Motion {
    points: Vec<TrajectoryPoint>,
    footprint: Footprint,
}

impl Motion {
    /// The motion along `points` of a car with `vehicle`'s footprint; `None` when no point is
    /// finite. Non-finite points are dropped and the rest sorted by time.
    pub fn new(points: Vec<TrajectoryPoint>, vehicle: &VehicleParams) -> Option<Self> {
        Self::with_footprint(points, Footprint::new(vehicle))
    }

    fn with_footprint(mut points: Vec<TrajectoryPoint>, footprint: Footprint) -> Option<Self> {
        points.retain(|p| [p.t, p.x, p.y, p.theta, p.v].iter().all(|c| c.is_finite()));
        if points.is_empty() {
            return None;
        }
        points.sort_by(|a, b| a.t.total_cmp(&b.t));
        Some(Self { points, footprint })
    }

    /// The timed poses.
    pub fn points(&self) -> &[TrajectoryPoint] {
        &self.points
    }

    /// The rear-axle pose at `t` (held at the ends).
    pub fn pose_at(&self, t: f64) -> [f64; 3] {
        trajectory_pose_at(&self.points, t)
    }

    /// The speed at `t` (0 after the end).
    pub fn speed_at(&self, t: f64) -> f64 {
        speed_at(&self.points, t)
    }

    /// The footprint at `t`.
    pub fn placed_at(&self, t: f64) -> PlacedFootprint {
        let [x, y, theta] = self.pose_at(t);
        self.footprint.at(x, y, theta)
    }

    /// Footprint-to-footprint distance to `other` at `t` (0 on contact).
    pub fn distance_at(&self, other: &Motion, t: f64) -> f64 {
        footprint_gap(&self.placed_at(t), &other.placed_at(t))
    }

    /// The first safety step `k` in `0..=steps` at which the two cars, at `from + k` steps, come
    /// closer than `safety`.
    pub fn first_conflict(
        &self,
        other: &Motion,
        from: f64,
        steps: u32,
        safety: f64,
    ) -> Option<u32> {
        (0..=steps).find(|&k| self.distance_at(other, from + k as f64 * SAFETY_STEP) < safety)
    }

    /// The smallest distance to `other` over `0..=steps` safety steps from `from`, and the step.
    pub fn min_distance(&self, other: &Motion, from: f64, steps: u32) -> (f64, u32) {
        (0..=steps)
            .map(|k| (self.distance_at(other, from + k as f64 * SAFETY_STEP), k))
            .fold(
                (f64::INFINITY, 0),
                |best, d| if d.0 < best.0 { d } else { best },
            )
    }

    /// Full braking from the pose and speed at `from` along this motion's path (SPEC 6: the
    /// emergency-stop trajectory): the car keeps its speed for `lag` s (dead time and actuator
    /// lag), then decelerates at `decel` to rest, and never runs past the path's end.
    pub fn braking(&self, from: f64, decel: f64, lag: f64) -> Motion {
        let [x, y, theta] = self.pose_at(from);
        let v = self.speed_at(from).max(0.0);
        let mut path = vec![[x, y, theta]];
        path.extend(
            self.points
                .iter()
                .filter(|p| p.t > from)
                .map(|p| [p.x, p.y, p.theta]),
        );
        let mut arc = vec![0.0];
        for w in path.windows(2) {
            let last = arc[arc.len() - 1];
            arc.push(last + (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]));
        }
        let total = arc[arc.len() - 1];
        let decel = if decel.is_finite() && decel > 0.0 {
            decel
        } else {
            f64::MAX
        };
        let lag = if lag.is_finite() { lag.max(0.0) } else { 0.0 };
        let stop_time = if v > 0.0 { lag + v / decel } else { 0.0 };
        let travelled = |tau: f64| {
            let d = if tau < lag {
                v * tau
            } else {
                let b = (tau - lag).min(v / decel);
                v * lag + v * b - 0.5 * decel * b * b
            };
            d.min(total)
        };
        let pose_at_arc = |s: f64| {
            let i = arc
                .partition_point(|&a| a <= s)
                .clamp(1, path.len().max(2) - 1);
            if path.len() < 2 {
                return path[0];
            }
            let (a, b) = (path[i - 1], path[i]);
            let span = arc[i] - arc[i - 1];
            let f = if span > 0.0 {
                ((s - arc[i - 1]) / span).clamp(0.0, 1.0)
            } else {
                1.0
            };
            [
                a[0] + f * (b[0] - a[0]),
                a[1] + f * (b[1] - a[1]),
                a[2] + f * vehicle::wrap_angle(b[2] - a[2]),
            ]
        };
        let speed = |tau: f64| {
            if tau < lag {
                v
            } else {
                (v - decel * (tau - lag)).max(0.0)
            }
        };
        let mut points = Vec::new();
        let mut k = 0u32;
        loop {
            let tau = (k as f64 * SAFETY_STEP).min(stop_time);
            let [px, py, pt] = pose_at_arc(travelled(tau));
            let at_rest = tau >= stop_time;
            points.push(TrajectoryPoint {
                t: from + tau,
                x: px,
                y: py,
                theta: pt,
                v: if at_rest { 0.0 } else { speed(tau) },
            });
            if at_rest {
                break;
            }
            k += 1;
        }
        Motion {
            points,
            footprint: self.footprint,
        }
    }

    /// Where it ends (at rest, for a committed trajectory).
    pub fn end(&self) -> TrajectoryPoint {
        self.points[self.points.len() - 1]
    }
}

/// The higher-priority agent's side of an inner-horizon conflict (SPEC 6).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StopDecision {
    /// The lower-priority agent's emergency stop alone keeps them apart.
    Continue,
    /// The higher-priority agent must stop too; both stopping keeps them apart.
    StopsToo,
    /// Not even both stopping keeps the safety distance: both stop and a collision warning goes
    /// out before the collision. `separation`: the smallest predicted distance, m; `in_steps`:
    /// when, in safety steps from now.
    BothStop {
        /// Smallest distance of the two braking cars, m.
        separation: f64,
        /// When, in safety steps.
        in_steps: u32,
    },
}

/// SPEC 6's decision for the higher-priority agent, given the lower-priority agent's
/// emergency-stop motion (full braking from its state), the higher one's committed motion and
/// its own emergency-stop motion, compared at equal times over `steps` safety steps from `now`:
/// if the higher one going on stays `safety` away from the braking lower one it continues;
/// otherwise, if its own emergency stop keeps them `safety` apart it stops too; otherwise both
/// stop and warn.
///
/// The paper predicts the higher-priority agent "one step on" and compares with the lower one's
/// stop position; comparing whole timed motions over the outer horizon is the same test made
/// with everything both cars will do before they stand still, so a pass is a pass at every
/// instant and not only at one.
pub fn emergency_decision(
    lower_stop: &Motion,
    higher_plan: &Motion,
    higher_stop: &Motion,
    now: f64,
    steps: u32,
    safety: f64,
) -> StopDecision {
    if higher_plan
        .first_conflict(lower_stop, now, steps, safety)
        .is_none()
    {
        return StopDecision::Continue;
    }
    let (separation, in_steps) = higher_stop.min_distance(lower_stop, now, steps);
    if separation >= safety {
        StopDecision::StopsToo
    } else {
        StopDecision::BothStop {
            separation,
            in_steps,
        }
    }
}

/// The coordination flags' level (SPEC 6: the flags widen the next cycle's sampling, with
/// different strengths for the two agents of an inner conflict).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Default)]
pub enum Flags {
    /// No conflict: the scenario's sampling widths.
    #[default]
    Down,
    /// The higher-priority agent of an inner-horizon conflict: a little wider.
    HigherInner,
    /// The lower-priority agent, conflict inside the outer horizon only.
    Outer,
    /// The lower-priority agent, conflict inside the inner horizon.
    Inner,
}

impl Flags {
    /// `(sigma_theta factor, r factor)` for [`crate::planner::GaussianSampler::widen`]: the angle
    /// flag widens the angle spread, the security flag draws samples nearer the car, where a
    /// detour around the other car starts.
    pub fn sampling_factors(self) -> (f64, f64) {
        match self {
            Flags::Down => (1.0, 1.0),
            Flags::HigherInner => (1.25, 0.85),
            Flags::Outer => (1.6, 0.7),
            Flags::Inner => (2.2, 0.5),
        }
    }

    /// The [`Trajectory`] flag bits that publish them.
    pub fn trajectory_bits(self) -> u32 {
        match self {
            Flags::Down => 0,
            _ => Trajectory::SECURITY | Trajectory::ANGLE,
        }
    }
}

/// Why and for whom the agent must make an emergency stop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StopCall {
    /// The agent it stops for.
    pub other: u32,
    /// Why.
    pub reason: StopReason,
    /// Seconds from now to the predicted conflict.
    pub conflict_in: f64,
}

/// A collision warning: both stop and still come too close.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Warning {
    /// The other agent.
    pub other: u32,
    /// The smallest predicted distance of the two braking cars, m.
    pub separation: f64,
    /// Seconds from now to it.
    pub conflict_in: f64,
}

/// What [`Coordinator::assess`] makes of a trajectory about to be committed.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Assessment {
    /// The flags for the next cycle.
    pub flags: Flags,
    /// The plan must be rejected and the car stopped (the earliest conflict that asks for it).
    pub stop: Option<StopCall>,
    /// Collision warnings (both stop and still come too close).
    pub warnings: Vec<Warning>,
}

/// Something the coordinator noticed while refreshing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Note {
    /// Agent `other`'s trajectory is `age` seconds old: it is a standing obstacle from now on.
    Stale {
        /// The agent.
        other: u32,
        /// Age of its newest trajectory, s.
        age: f64,
    },
}

/// How a peer is entered in the planner's knowledge.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum KnownAs {
    /// Its timed trajectory.
    Trajectory,
    /// A standing obstacle where it would stop.
    Standing,
}

/// Another agent as last heard.
#[derive(Debug, Clone)]
struct Peer {
    priority: u32,
    flags: u32,
    tick: u64,
    heard_at: f64,
    motion: Motion,
    vehicle: VehicleParams,
    stale: bool,
    changed: bool,
    known_as: Option<KnownAs>,
    /// The safety distance the planner was last given for it.
    margin: f64,
    /// The margin held since the pair came inside the safety distance ([`held_margin`]).
    held: Option<f64>,
}

impl Peer {
    fn scripted(&self) -> bool {
        self.flags & Trajectory::SCRIPTED != 0
    }

    fn finished(&self) -> bool {
        self.flags & Trajectory::FINISHED != 0
    }

    /// Its motion as the others take it: its trajectory, or once stale its standing motion.
    fn seen(&self, control_dt: f64) -> Cow<'_, Motion> {
        if self.stale {
            Cow::Owned(self.standing(control_dt))
        } else {
            Cow::Borrowed(&self.motion)
        }
    }

    /// Its emergency stop from `now` (SPEC 6): full braking along `seen` after its lag.
    fn emergency_stop(&self, seen: &Motion, now: f64, control_dt: f64) -> Motion {
        let v = &self.vehicle;
        seen.braking(now, v.max_decel, lag(v, control_dt))
    }

    /// Its standing motion: where full braking from where it was last heard, after the
    /// watchdog's delay, leaves it along its last trajectory.
    fn standing(&self, control_dt: f64) -> Motion {
        let v = &self.vehicle;
        let stop = self
            .motion
            .braking(
                self.heard_at,
                v.max_decel,
                WATCHDOG_TIMEOUT + lag(v, control_dt),
            )
            .end();
        Motion {
            points: vec![TrajectoryPoint { v: 0.0, ..stop }],
            footprint: self.motion.footprint,
        }
    }
}

/// Whether `peer` outranks an agent of `priority`: scripted, higher priority, or standing still
/// for good (parked at its goal, or stale).
fn outranks(peer: &Peer, priority: u32) -> bool {
    peer.scripted() || peer.finished() || peer.stale || peer.priority < priority
}

/// Whether `peer` has left the environment on arrival.
fn gone(peer: &Peer, on_goal: OnGoal) -> bool {
    peer.finished() && on_goal == OnGoal::Leave
}

/// How long full braking takes to bite, s: the brake command goes out at the next control tick
/// and then waits out the longitudinal dead time (the plant's clamp makes full braking reach
/// `max_decel` at once, whatever the speed lag).
fn lag(v: &VehicleParams, control_dt: f64) -> f64 {
    v.dead_time + control_dt
}

/// One planning agent's view of the others (SPEC 6).
#[derive(Debug, Clone)]
pub struct Coordinator {
    id: u32,
    priority: u32,
    vehicle: VehicleParams,
    settings: CoordinationSettings,
    on_goal: OnGoal,
    control_dt: f64,
    fleet: BTreeMap<u32, VehicleParams>,
    peers: BTreeMap<u32, Peer>,
    /// Agents it is giving way to (reported once per episode).
    yielding: std::collections::BTreeSet<u32>,
    /// Lower-priority agents it had to stop for ([`Coordinator::stopped_for`]).
    stopped_for: std::collections::BTreeSet<u32>,
}

impl Coordinator {
    /// Agent `id`'s coordinator in `scenario`; `None` if the id is not in it.
    pub fn new(scenario: &Scenario, id: u32) -> Option<Self> {
        let me = scenario.agent(id)?;
        Some(Self {
            id,
            priority: me.priority,
            vehicle: me.vehicle,
            settings: scenario.coordination,
            on_goal: scenario.on_goal,
            control_dt: scenario.control_period(),
            fleet: scenario.agents.iter().map(|a| (a.id, a.vehicle)).collect(),
            peers: BTreeMap::new(),
            yielding: Default::default(),
            stopped_for: Default::default(),
        })
    }

    /// The settings in use.
    pub fn settings(&self) -> &CoordinationSettings {
        &self.settings
    }

    /// Takes another agent's published trajectory (already validated). Its own, an unknown
    /// agent's, one older than the one kept, or one without points are ignored.
    pub fn hear(&mut self, t: &Trajectory) {
        if t.agent == self.id {
            return;
        }
        let Some(vehicle) = self.fleet.get(&t.agent) else {
            return;
        };
        if let Some(p) = self.peers.get(&t.agent) {
            if t.header.tick < p.tick {
                return;
            }
        }
        // The footprint is the one it publishes: a real robot may differ from the scenario.
        let published = VehicleParams {
            length: t.length,
            width: t.width,
            rear_overhang: t.rear_overhang.min(t.length),
            ..*vehicle
        };
        let Some(motion) = Motion::new(t.valid_points().to_vec(), &published) else {
            return;
        };
        if !self.peers.contains_key(&t.agent) {
            tracing::info!(
                agent = self.id,
                other = t.agent,
                tick = t.header.tick,
                "first trajectory heard"
            );
        }
        let known_as = self.peers.get(&t.agent).and_then(|p| p.known_as);
        let (margin, held) = self
            .peers
            .get(&t.agent)
            .map_or((self.settings.safety_distance, None), |p| {
                (p.margin, p.held)
            });
        self.peers.insert(
            t.agent,
            Peer {
                priority: t.priority,
                flags: t.flags,
                tick: t.header.tick,
                heard_at: t.header.sim_time,
                motion,
                vehicle: published,
                stale: false,
                changed: true,
                known_as,
                margin,
                held,
            },
        );
    }

    fn outranked_by(&self, peer: &Peer) -> bool {
        outranks(peer, self.priority)
    }

    fn gone(&self, peer: &Peer) -> bool {
        gone(peer, self.on_goal)
    }

    /// Brings the planner's knowledge of the other agents up to time `now` (see the module
    /// doc), and reports agents that went stale.
    pub fn refresh(&mut self, now: f64, me: [f64; 3], knowledge: &mut Knowledge) -> Vec<Note> {
        let mut notes = Vec::new();
        let (priority, on_goal, settings, control_dt) =
            (self.priority, self.on_goal, self.settings, self.control_dt);
        let mine = Footprint::new(&self.vehicle).at(me[0], me[1], me[2]);
        for (&id, peer) in self.peers.iter_mut() {
            let age = now - peer.heard_at;
            let stale = !peer.finished() && age > settings.stale_timeout;
            if stale && !peer.stale {
                notes.push(Note::Stale { other: id, age });
            }
            peer.changed |= stale != peer.stale;
            peer.stale = stale;
            if self.stopped_for.contains(&id) {
                let gap = mine.distance(&peer.motion.placed_at(now));
                if gone(peer, on_goal) || gap > settings.safety_distance + RELEASE_DISTANCE {
                    self.stopped_for.remove(&id);
                }
            }
            let want = if gone(peer, on_goal) {
                None
            } else if peer.stale {
                Some(KnownAs::Standing)
            } else if outranks(peer, priority)
                || peer.flags & Trajectory::EMERGENCY != 0
                || self.stopped_for.contains(&id)
            {
                Some(KnownAs::Trajectory)
            } else {
                None
            };
            let motion = want.map(|how| match how {
                KnownAs::Trajectory => peer.motion.clone(),
                KnownAs::Standing => peer.standing(control_dt),
            });
            if gone(peer, on_goal) {
                peer.held = None;
            } else {
                let gap = footprint_gap(&mine, &peer.seen(control_dt).placed_at(now));
                let safety = settings.safety_distance;
                // Held from inside the safety distance, or from an unstick; released a slack
                // beyond it.
                let hold = gap < safety || (peer.held.is_some() && gap < safety + MARGIN_SLACK);
                peer.held = hold.then(|| held_margin(safety, peer.held, gap));
            }
            // Steps of a decimetre, so a pair inside the margin does not renew it every cycle.
            let margin = match (&motion, peer.held) {
                (Some(_), Some(left)) => (left * 10.0).floor() / 10.0,
                _ => settings.safety_distance,
            };
            let renew = peer.changed || margin != peer.margin;
            if want != peer.known_as || (renew && want.is_some()) {
                match motion {
                    None => knowledge.remove_other(id),
                    Some(motion) => {
                        knowledge.set_other(
                            id,
                            OtherTrajectory {
                                points: motion.points,
                                length: peer.vehicle.length,
                                width: peer.vehicle.width,
                                rear_overhang: peer.vehicle.rear_overhang,
                                safety_distance: margin,
                            },
                        );
                    }
                }
            }
            peer.known_as = want;
            peer.margin = margin;
            peer.changed = false;
        }
        notes
    }

    /// Called when this car at `me` has been stuck (standing, with no plan that takes it
    /// anywhere) for `episodes` periods of a second or so: the margin to every other car
    /// standing still from `now` on within [`MARGIN_SLACK`] of the safety distance becomes the
    /// smaller of the gap and the margin held, less [`MARGIN_SLACK`] (at least [`MIN_MARGIN`]),
    /// toward a planning car of higher priority only after [`OUTRANKED_EPISODES`] (see the
    /// module doc). Returns the agents whose margin it lowered, and the new margins.
    pub fn unstick(&mut self, now: f64, me: [f64; 3], episodes: u32) -> Vec<(u32, f64)> {
        let (safety, control_dt) = (self.settings.safety_distance, self.control_dt);
        let mine = Footprint::new(&self.vehicle).at(me[0], me[1], me[2]);
        let mut out = Vec::new();
        for (&id, peer) in self.peers.iter_mut() {
            if gone(peer, self.on_goal) {
                continue;
            }
            let planning_above = peer.priority < self.priority
                && !(peer.scripted() || peer.finished() || peer.stale);
            if planning_above && episodes <= OUTRANKED_EPISODES {
                continue;
            }
            let seen = peer.seen(control_dt);
            let standing = seen.speed_at(now).abs() < STANDING_SPEED
                && seen
                    .points()
                    .iter()
                    .filter(|p| p.t >= now)
                    .all(|p| p.v.abs() < STANDING_SPEED);
            let gap = footprint_gap(&mine, &seen.placed_at(now));
            if !standing || gap >= safety + MARGIN_SLACK {
                continue;
            }
            let margin = release_margin(safety, peer.held.map_or(gap, |h| h.min(gap)));
            if peer.held.is_none_or(|h| margin < h) {
                peer.held = Some(margin);
                out.push((id, margin));
            }
        }
        out
    }

    /// Records an emergency stop this agent makes: when it stops for a lower-priority agent
    /// (`stops_too`, `both_stop`), its planner plans around that agent from the next cycle on,
    /// until the two are [`RELEASE_DISTANCE`] beyond the safety distance apart. Otherwise the
    /// higher one, which plans as if the lower one were not there, would propose the same
    /// blocked plan every cycle and stop for it again, for as long as the lower one, which
    /// must keep clear of it, cannot move either.
    pub fn stopped_for(&mut self, call: &StopCall) {
        if matches!(call.reason, StopReason::StopsToo | StopReason::BothStop) {
            self.stopped_for.insert(call.other);
        }
    }

    /// Checks `own` (the trajectory about to be committed, from `now` on) against every other
    /// agent over the safety steps (see the module doc).
    pub fn assess(&self, own: &Motion, now: f64) -> Assessment {
        let c = &self.settings;
        let mut out = Assessment::default();
        let mut own_stop: Option<Motion> = None;
        let mut earliest = f64::INFINITY;
        for (&id, peer) in &self.peers {
            if self.gone(peer) {
                continue;
            }
            let other = peer.seen(self.control_dt);
            let margin = held_margin(c.safety_distance, peer.held, own.distance_at(&other, now));
            let Some(k) = own.first_conflict(&other, now, c.outer_steps, margin) else {
                continue;
            };
            let conflict_in = k as f64 * SAFETY_STEP;
            let inner = k <= c.inner_steps;
            let mut call = None;
            if self.outranked_by(peer) {
                out.flags = out
                    .flags
                    .max(if inner { Flags::Inner } else { Flags::Outer });
                if inner {
                    call = Some(if peer.stale {
                        StopReason::StaleAgent
                    } else {
                        StopReason::InnerConflict
                    });
                }
            } else if inner {
                out.flags = out.flags.max(Flags::HigherInner);
                let lower_stop = peer.emergency_stop(&other, now, self.control_dt);
                let mine = own_stop.get_or_insert_with(|| {
                    own.braking(
                        now,
                        self.vehicle.max_decel,
                        lag(&self.vehicle, self.control_dt),
                    )
                });
                match emergency_decision(&lower_stop, own, mine, now, c.outer_steps, margin) {
                    StopDecision::Continue => {}
                    StopDecision::StopsToo => call = Some(StopReason::StopsToo),
                    StopDecision::BothStop {
                        separation,
                        in_steps,
                    } => {
                        call = Some(StopReason::BothStop);
                        out.warnings.push(Warning {
                            other: id,
                            separation,
                            conflict_in: in_steps as f64 * SAFETY_STEP,
                        });
                    }
                }
            }
            if let Some(reason) = call {
                if conflict_in < earliest {
                    earliest = conflict_in;
                    out.stop = Some(StopCall {
                        other: id,
                        reason,
                        conflict_in,
                    });
                }
            }
        }
        out
    }

    /// Collision warnings for an emergency stop the priority rules did not call (no safe
    /// continuation found): every other agent that, braking fully from where it is now as
    /// well (a scripted car: driving on, as it does), still comes closer to `own_stop` than
    /// the safety distance within the outer safety step. [`Coordinator::assess`] warns the
    /// same way for the stops it calls (SPEC 6's both-stop branch); without this a car that
    /// found no way on and braked too close to another would say nothing before it.
    pub fn stop_warnings(&self, own_stop: &Motion, now: f64) -> Vec<Warning> {
        let c = &self.settings;
        let mut out = Vec::new();
        for (&id, peer) in &self.peers {
            if self.gone(peer) {
                continue;
            }
            let seen = peer.seen(self.control_dt);
            let theirs = if peer.stale || peer.scripted() {
                seen
            } else {
                Cow::Owned(peer.emergency_stop(&seen, now, self.control_dt))
            };
            let margin = held_margin(
                c.safety_distance,
                peer.held,
                own_stop.distance_at(&theirs, now),
            );
            let (separation, k) = own_stop.min_distance(&theirs, now, c.outer_steps);
            if separation < margin {
                out.push(Warning {
                    other: id,
                    separation,
                    conflict_in: k as f64 * SAFETY_STEP,
                });
            }
        }
        out
    }

    /// The agents this one starts giving way to (SPEC 6): those that outrank it and whose
    /// trajectory passes, up to [`YIELD_WINDOW`] seconds earlier, where `plan` (the plan about
    /// to be committed) will pass, closer than the safety distance: it lets them go first.
    /// Poses are compared every [`YIELD_CHECK_STEPS`] points. Each agent is reported once, until
    /// a cycle finds the plan no longer waiting for it. Returns `(agent, seconds the plan passes
    /// after it)`.
    pub fn yields(&mut self, plan: &Motion) -> Vec<(u32, f64)> {
        let safety = self.settings.safety_distance;
        let mine: Vec<(f64, PlacedFootprint)> = sparse(plan);
        let mut out = Vec::new();
        for (&id, peer) in &self.peers {
            if self.gone(peer) || peer.stale || peer.finished() || !self.outranked_by(peer) {
                self.yielding.remove(&id);
                continue;
            }
            let theirs = sparse(&peer.motion);
            let mut gap: Option<f64> = None;
            for (t, fp) in &mine {
                for (u, other) in &theirs {
                    let after = t - u;
                    if after <= 0.0 || after > YIELD_WINDOW || gap.is_some_and(|g| after >= g) {
                        continue;
                    }
                    let (a, b) = (fp.center(), other.center());
                    let reach = fp.bounding_radius() + other.bounding_radius() + safety;
                    let (dx, dy) = (a[0] - b[0], a[1] - b[1]);
                    if dx * dx + dy * dy > reach * reach {
                        continue;
                    }
                    if fp.distance(other) < safety {
                        gap = Some(after);
                    }
                }
            }
            match gap {
                Some(g) => {
                    if self.yielding.insert(id) {
                        out.push((id, g));
                    }
                }
                None => {
                    self.yielding.remove(&id);
                }
            }
        }
        out
    }

    /// Agent `id`'s latest trajectory as a motion, and whether it has finished (at its goal for
    /// good), if heard from and not stale.
    pub fn motion_of(&self, id: u32) -> Option<(&Motion, bool)> {
        self.peers
            .get(&id)
            .filter(|p| !p.stale)
            .map(|p| (&p.motion, p.finished()))
    }

    /// Ids of the agents heard from.
    pub fn heard(&self) -> impl Iterator<Item = u32> + '_ {
        self.peers.keys().copied()
    }
}

#[cfg(test)]
mod tests;
