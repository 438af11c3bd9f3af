//! The margin two cars keep once they are closer than the safety distance, and the rule that
//! lowers it for a car stuck without a way out (the module doc of [`super`] says why).

use super::*;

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

impl Coordinator {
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
}
