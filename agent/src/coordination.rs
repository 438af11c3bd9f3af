//! Coordination between agents (SPEC 6), without the bus.
//!
//! Every agent publishes its committed timed trajectory each cycle; a [`Coordinator`] keeps the
//! latest one of every other agent ([`Coordinator::hear`]) and, each planning cycle:
//!
//! 1. decides whom the planner must plan around ([`Coordinator::refresh`]): scripted agents
//!    (routes: human-driven traffic that neither yields nor stops) and higher-priority agents
//!    always, as time-indexed obstacles; lower-priority ones only while they make an emergency
//!    stop or stand parked at their goal, or after this one had to stop for them
//!    ([`Coordinator::stopped_for`], [`Coordinator::stopped_without_plan`]), since the
//!    emergency-stop rules are the one way a lower-priority agent constrains a higher one. An
//!    agent whose trajectory is older than the stale timeout becomes a standing obstacle where
//!    full braking along its last trajectory would leave it (the world's watchdog brakes a
//!    silent car), and a [`Note::Stale`] says so once.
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
//!
//! | file | what |
//! |---|---|
//! | `coordination.rs` | the [`Coordinator`]: whom to plan around, stale and gone peers, yields |
//! | `coordination/emergency.rs` | the emergency-stop rules: [`Coordinator::assess`], [`emergency_decision`], the collision warnings |
//! | `coordination/margin.rs` | the margin kept between cars already too close, and [`Coordinator::unstick`] |
//! | `coordination/motion.rs` | a car's timed [`Motion`] and the distance tests between two |

use crate::planner::{speed_at, trajectory_pose_at, Knowledge, OtherTrajectory};
use ipc_types::{StopReason, Trajectory, TrajectoryPoint, WATCHDOG_TIMEOUT};
use scenarios::geometry::{Footprint, PlacedFootprint};
use scenarios::{CoordinationSettings, OnGoal, Scenario, VehicleParams};
use std::borrow::Cow;
use std::collections::BTreeMap;

mod emergency;
mod margin;
mod motion;

pub use emergency::{emergency_decision, Assessment, StopCall, StopDecision, Warning};
pub use margin::{held_margin, release_margin, residual_margin};
pub use motion::Motion;
use motion::{footprint_gap, sparse};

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
