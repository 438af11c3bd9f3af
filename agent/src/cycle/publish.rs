//! What a planning cycle publishes besides its trajectory: the events it says (new obstacles,
//! no plan, the coordination's stops, yields and warnings) and its planning statistics.

use super::*;

/// A replan event when new obstacles invalidated part of the tree.
pub(super) fn cycle_events(result: &CycleResult, new_obstacles: usize) -> Vec<EventParts> {
    let mut events = Vec::new();
    if new_obstacles > 0 && result.stats.pruned > 0 {
        events.push(EventParts {
            kind: EventKind::Replan,
            other: 0,
            reason: 0,
            text: format!(
                "{new_obstacles} new obstacle(s) pruned {} node(s)",
                result.stats.pruned
            ),
            values: [new_obstacles as f64, result.stats.pruned as f64, 0.0],
        });
    }
    events
}

/// Events of the coordination rules: stale trajectories, the emergency stop (once per stop:
/// `stop` is given only when the car was not stopping already; `dead_end` when the planner's
/// only safe ends were dead ends) and collision warnings.
pub(crate) fn coordination_events(
    input: &TickInput,
    committed: &[TrajectoryPoint],
    notes: &[Note],
    stop: Option<StopCall>,
    warnings: &[crate::coordination::Warning],
    dead_end: bool,
) -> Vec<EventParts> {
    let mut events = Vec::new();
    for note in notes {
        let Note::Stale { other, age } = *note;
        events.push(EventParts {
            kind: EventKind::StaleTrajectory,
            other,
            reason: 0,
            text: format!("agent {other} silent for {age:.2} s: a standing obstacle"),
            values: [age, 0.0, 0.0],
        });
    }
    if let Some(stop) = stop {
        let end = committed
            .last()
            .map(|q| [q.x, q.y])
            .unwrap_or([input.state.x, input.state.y]);
        let why = match stop.reason {
            StopReason::NoSafePlan if dead_end => {
                "no safe continuation but into a dead end".to_string()
            }
            StopReason::NoSafePlan => "no safe continuation found".to_string(),
            StopReason::InnerConflict => format!(
                "agent {} (higher priority) inside the inner safety step",
                stop.other
            ),
            StopReason::StopsToo => {
                format!("agent {} stopping is not enough: stops too", stop.other)
            }
            StopReason::BothStop => format!("both stop, agent {} too close", stop.other),
            StopReason::StaleAgent => format!("silent agent {} in the way", stop.other),
        };
        events.push(EventParts {
            kind: EventKind::EmergencyStop,
            other: stop.other,
            reason: stop.reason as u32,
            text: why,
            values: [end[0], end[1], stop.conflict_in],
        });
    }
    for w in warnings {
        events.push(EventParts {
            kind: EventKind::CollisionWarning,
            other: w.other,
            reason: 0,
            text: format!(
                "collision warning: agent {} within {:.2} m",
                w.other, w.separation
            ),
            values: [w.separation, w.conflict_in, 0.0],
        });
    }
    events
}

pub(super) fn stats_message(
    agent: u32,
    input: &TickInput,
    r: &CycleResult,
    new_obstacles: usize,
    replanned: bool,
) -> PlanStats {
    PlanStats {
        header: Header {
            sim_time: input.time,
            tick: input.tick,
            ..Header::default()
        },
        agent,
        status: r.status.wire(),
        extensions: r.stats.extensions,
        tree_size: r.stats.tree_size as u32,
        pruned: r.stats.pruned as u32,
        new_obstacles: new_obstacles as u32,
        steps_simulated: r.stats.steps_simulated,
        steps_checked: r.stats.steps_checked,
        cycle_time: r.stats.elapsed.as_secs_f64(),
        replanned: u32::from(replanned),
        reaches_goal: u32::from(r.plan.as_ref().is_some_and(|pl| pl.reaches_goal)),
        ..PlanStats::default()
    }
}
