//! The emergency-stop rules (SPEC 6): the check of a plan against every other agent's over the
//! two safety steps ([`Coordinator::assess`]), the higher-priority side of an inner-horizon
//! conflict ([`emergency_decision`]), and the collision warnings of a car that stops anyway
//! ([`Coordinator::stop_warnings`]).

use super::*;

/// Below this speed (m/s) a car that finds no safe plan had only just moved off
/// ([`Coordinator::stopped_without_plan`]).
pub const KNOT_SPEED: f64 = 0.5;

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

impl Coordinator {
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

    /// Records a stop for want of any safe plan, made at `speed`. A car that had only just
    /// moved off (below [`KNOT_SPEED`]) plans around, as after [`Coordinator::stopped_for`],
    /// every braking lower-priority agent whose stop comes within the safety distance of `held`
    /// (the plan it was driving, from `now` to its end): that agent took the plan away. Without
    /// this the higher car plans through where the lower one stands as soon as the lower one's
    /// next plan is a normal one, and both stop again, cycle after cycle (cars knotted in a
    /// crossing did so for minutes). From speed nothing is recorded: planning around lower cars
    /// that move on only held it up.
    pub fn stopped_without_plan(&mut self, held: &Motion, now: f64, speed: f64) {
        // A NaN speed records nothing either.
        if speed.is_nan() || speed >= KNOT_SPEED {
            return;
        }
        let steps = ((held.end().t - now) / SAFETY_STEP).ceil().max(0.0) as u32;
        for (&id, peer) in &self.peers {
            if outranks(peer, self.priority)
                || gone(peer, self.on_goal)
                || peer.flags & Trajectory::EMERGENCY == 0
            {
                continue;
            }
            let other = peer.seen(self.control_dt);
            let margin = self.margin_to(peer, held, &other, now);
            if held.first_conflict(&other, now, steps, margin).is_some() {
                self.stopped_for.insert(id);
            }
        }
    }

    /// The distance `own` must keep from `theirs` (`peer`'s motion): the safety distance, or
    /// what is left of it for a pair already inside it ([`held_margin`]), as they stand at `now`.
    fn margin_to(&self, peer: &Peer, own: &Motion, theirs: &Motion, now: f64) -> f64 {
        held_margin(
            self.settings.safety_distance,
            peer.held,
            own.distance_at(theirs, now),
        )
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
            let margin = self.margin_to(peer, own, &other, now);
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
            let margin = self.margin_to(peer, own_stop, &theirs, now);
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
}
