//! The CL-RRT step of a planning cycle: where the new plan is rooted (the measured state, or
//! where the committed plan puts the car when the new one starts), the tree grown within the
//! cycle's budget, the new plan checked against the other agents over the safety steps
//! (SPEC 6) and committed, or an emergency stop called; and a car that stands still with plans
//! going nowhere counted as stuck, which widens its sampling and lowers its margin.

use super::*;

/// A plan ending within this (m) of a car at rest takes it nowhere.
const STUCK_RADIUS: f64 = 0.5;

/// Planning cycles going nowhere after which a car counts as stuck (1 s at 10 Hz).
const STUCK_CYCLES: u32 = 10;

/// Sampling widths of a stuck car, as factors of the scenario's (`sigma_theta`, `r`): samples
/// all around and further out.
const STUCK_WIDEN: [f64; 2] = [4.0, 1.5];

/// What [`plan_cycle`] decided.
pub(super) struct CycleDecision {
    pub(super) result: CycleResult,
    pub(super) stop: Option<StopCall>,
    pub(super) warnings: Vec<crate::coordination::Warning>,
    pub(super) commits: Vec<Plan>,
    pub(super) urgent: bool,
}

/// One CL-RRT cycle: rooted at the measured state the first time, then where the committed plan
/// puts the car at `next_plan_time` (`[next planning tick, new plan's start]`; the two differ
/// under communication delay, and an emergency stop starts at the first). The new plan is checked against the other agents
/// over the safety steps (SPEC 6) and committed, or rejected: then the car brakes along its
/// committed path. Returns the cycle, why the car stops (if it does) and any collision warnings.
pub(super) fn plan_cycle(
    p: &mut Planning,
    executor: &mut PlanExecutor,
    input: &TickInput,
    [next_plan_time, plan_start]: [f64; 2],
    budget: &dyn TerminationCondition,
) -> CycleDecision {
    let mut commits = Vec::new();
    let s = input.state;
    let measured_now = PlanState {
        x: s.x,
        y: s.y,
        theta: s.theta,
        v: s.v,
        delta: s.delta,
        t: input.time,
    };
    // What a plan that cannot continue the committed one starts from, and with which
    // controllers: in lockstep the measured state now, since the plan is committed at this tick;
    // in real time where the car will be when the plan is applied, at the next planning tick,
    // driving on from the measured state (a plan rooted now would start from a state the car
    // has left by then, and lag its own trajectory by the planning time).
    let (measured, measured_memory) = if p.realtime {
        drive_on(&p.planner, executor, measured_now, next_plan_time)
    } else {
        (measured_now, executor.controller_snapshot())
    };
    // Each plan roots where the committed one puts the car, so a car that does not do what its
    // model predicts (a coarser prediction step, a real robot) would carry the error into every
    // later plan: once it is off by more than RESYNC_DISTANCE, this cycle roots at the
    // measured state instead, with the controllers the car holds.
    let drift = executor
        .predicted_state_at(input.time)
        .map_or(0.0, |q| (q.x - s.x).hypot(q.y - s.y));
    // Except in the final stop (the plan being driven ends at rest in the goal region, and the
    // car is in it): a plan from the measured state starts the stop over, a braking distance
    // further on, so a car slower to stop than its model crept past its goal cycle after
    // cycle. There the car brakes where it is instead (at the end of this function). A
    // follower's goal is its slot, which moves until the leader is done.
    let goal = p.planner.goal();
    let final_stop = (p.follower.is_none() || p.leader_done)
        && goal.contains(s.x, s.y)
        && executor
            .current_plan()
            .is_some_and(|plan| plan.reaches_goal);
    let prediction = executor
        .predicted_state_at(plan_start)
        .filter(|_| p.planned && (drift <= RESYNC_DISTANCE || final_stop));
    let (root, memory) = match prediction {
        Some(predicted) => (predicted, None),
        None => {
            if p.planned {
                tracing::debug!(
                    drift,
                    t = input.time,
                    "off the prediction: planning from the measured state"
                );
            }
            if plan_start > next_plan_time {
                // A new plan starts later still (under communication delay): driven on to then.
                let (root, memory) = drive_on(&p.planner, executor, measured_now, plan_start);
                (root, Some(memory))
            } else {
                (measured, Some(measured_memory.clone()))
            }
        }
    };
    let result = p
        .planner
        .cycle_from(root, memory.as_ref(), &p.knowledge, budget);
    p.planned = true;
    // Once, when the car starts braking for it: while it brakes every cycle may say the same.
    if result.stats.dead_end && !p.stopping {
        tracing::info!(
            t = input.time,
            x = root.x,
            y = root.y,
            v = root.v,
            "the best safe ends are all dead ends: braking instead"
        );
    }
    let mut warnings = Vec::new();
    let stop = match &result.plan {
        Some(plan) if !result.needs_emergency_stop() => {
            // The executor holds the current plan up to the new one's start: check the whole
            // motion from now on, as the others will see it.
            let previous = executor.clone();
            executor.commit(plan.clone());
            commits.push(plan.clone());
            let own = Motion::new(
                executor.committed_trajectory_from(input.time),
                &p.spec.vehicle,
            );
            let verdict = own.map(|m| p.coordinator.assess(&m, input.time));
            let verdict = verdict.unwrap_or_default();
            p.flags = verdict.flags;
            warnings = verdict.warnings;
            if let Some(call) = &verdict.stop {
                p.coordinator.stopped_for(call);
                p.planner.discard_last_plan();
                *executor = previous;
                commits.pop();
            }
            verdict.stop
        }
        _ => Some(StopCall {
            other: 0,
            reason: StopReason::NoSafePlan,
            conflict_in: 0.0,
        }),
    };
    // A car standing still whose plan goes nowhere is stuck (the goal behind it or inside its
    // turning circles: it cannot reverse): widen the sampling, as the angle flag does, until it
    // moves, so the tree finds the loop out.
    let standing = input.state.v < AT_REST
        && result.plan.as_ref().is_none_or(|plan| {
            !plan.reaches_goal
                && plan
                    .trajectory
                    .last()
                    .is_none_or(|e| (e.x - s.x).hypot(e.y - s.y) < STUCK_RADIUS)
        });
    p.stuck_cycles = if standing { p.stuck_cycles + 1 } else { 0 };
    let (mut sigma_theta, mut r) = p.flags.sampling_factors();
    if p.stuck_cycles >= STUCK_CYCLES {
        sigma_theta = sigma_theta.max(STUCK_WIDEN[0]);
        r = r.max(STUCK_WIDEN[1]);
    }
    // Standing just at the margin of another standing car, every way out may come closer
    // first: lower the margin, every STUCK_CYCLES cycles stuck (coordination's module doc).
    if p.stuck_cycles > 0 && p.stuck_cycles.is_multiple_of(STUCK_CYCLES) {
        for (other, margin) in p.coordinator.unstick(
            input.time,
            [s.x, s.y, s.theta],
            p.stuck_cycles / STUCK_CYCLES,
        ) {
            tracing::info!(
                agent = p.spec.id,
                other,
                margin,
                t = input.time,
                "stuck beside a standing car: lowers the margin to it"
            );
        }
    }
    p.planner.sampler_mut().widen(sigma_theta, r);
    let mut urgent = false;
    match stop {
        Some(call) => {
            // Every cycle's reason, where the monitor's events say only when a stop begins.
            tracing::debug!(
                t = input.time,
                other = call.other,
                reason = ?call.reason,
                conflict_in = call.conflict_in,
                "braking"
            );
            if call.reason == StopReason::NoSafePlan {
                // The plan being driven, before the stop replaces it.
                let held = Motion::new(
                    executor.committed_trajectory_from(input.time),
                    &p.spec.vehicle,
                );
                if let Some(held) = &held {
                    p.coordinator
                        .stopped_without_plan(held, input.time, input.state.v);
                }
            }
            let plan = p
                .planner
                .emergency_stop_plan(measured, Some(&measured_memory));
            executor.commit(plan.clone());
            commits.push(plan);
            p.stopping = true;
            if call.reason == StopReason::NoSafePlan {
                // No plan, so no assessment warned: warn for the stop itself.
                let own = Motion::new(
                    executor.committed_trajectory_from(input.time),
                    &p.spec.vehicle,
                );
                if let Some(own) = own {
                    warnings = p.coordinator.stop_warnings(&own, input.time);
                }
            }
        }
        None => {
            p.stopping = false;
            if final_stop && drift > RESYNC_DISTANCE {
                // Inside the goal region and behind or ahead of its stop: stop now, from the
                // measured state with the car's controllers. Full braking is the same in any
                // model (the deceleration limit), so what it publishes is what it drives.
                let plan = p
                    .planner
                    .emergency_stop_plan(measured, Some(&measured_memory));
                executor.commit(plan.clone());
                commits.push(plan);
                urgent = true;
            }
        }
    }
    CycleDecision {
        result,
        stop,
        warnings,
        commits,
        urgent: urgent || stop.is_some(),
    }
}

/// Where the car will be at `t` (a later control tick) driving on from its measured state
/// `from` with the executor's plans and controllers on the agent's prediction model, and the
/// controllers' memory then.
fn drive_on(
    planner: &ClRrt,
    executor: &PlanExecutor,
    from: PlanState,
    t: f64,
) -> (PlanState, ControllerMemory) {
    let mut executor = executor.clone();
    let (mut plant, steps) = planner.prediction_plant(&from.car());
    let dt = planner.control_dt();
    let ticks = ((t - from.t) / dt).round().max(0.0) as usize;
    for k in 0..ticks {
        let step = executor.command(from.t + k as f64 * dt, &plant.state());
        plant.step_held(step.actuation, steps);
    }
    let s = plant.state();
    let at = PlanState {
        x: s.x,
        y: s.y,
        theta: s.theta,
        v: s.v,
        delta: s.delta,
        t: from.t + ticks as f64 * dt,
    };
    (at, executor.controller_snapshot())
}
