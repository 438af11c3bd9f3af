//! The plan executor: drives committed [`Plan`]s on the real car, one control tick at a time.
//!
//! It owns the car's closed loop (the same guidance and speed controller the planner simulates)
//! and runs a plan's legs in order, switching after each leg's step count with
//! `ClosedLoop::set_reference` (the steering law restarts, the speed controller carries on),
//! exactly as the planner's propagator did. After the last leg, once the predicted ticks are
//! driven and the car is at rest, it *holds*: full brake with the wheel held where it is, so the
//! car's state stays exactly the plan's last point.
//!
//! # Commit timing
//!
//! A plan starts at its root, the trajectory's first point, which lies a planning period ahead
//! of the tick that planned it. [`PlanExecutor::commit`] therefore queues the plan;
//! [`PlanExecutor::command`] takes the tick's time and switches to the newest queued plan whose
//! start is at most half a tick away, so the plan takes over exactly at its root tick. Until then
//! the current plan keeps driving (and may itself have been queued by an earlier cycle). A plan
//! committed with a start at or before an already queued one replaces it and the later ones.
//! When a plan's first leg is the leg the car is already on (the planner continued it), the
//! executor does not restart the steering law, as the planner did not.
//!
//! With the plant equal to the prediction model (the same step: `timing.prediction_dt =
//! physics_dt`, the default), the executed motion equals the predicted trajectory exactly: same
//! commands from the same states through the same controllers. At a coarser prediction step
//! they drift apart by millimetres to centimetres, and the agent re-roots at the measured state
//! (`crate::node`).

use crate::planner::{ControllerMemory, Leg, Plan, PlanState};
use control::{
    AnyGuidance, AnySpeedController, ClosedLoop, ControlStep, Guidance, Projection, RefPath,
    SpeedProfile,
};
use ipc_types::TrajectoryPoint;
use vehicle::{Actuation, CarState};

/// Half a tick's worth of tolerance on times, as a fraction of the control period.
const TIME_SLACK: f64 = 0.5;

/// The plan being driven and where in it the car is.
#[derive(Debug, Clone)]
struct Running {
    plan: Plan,
    leg: usize,
    leg_ticks: usize,
    ticks: usize,
    holding: bool,
}

/// Drives committed plans (module doc).
#[derive(Debug, Clone)]
pub struct PlanExecutor {
    template: ControllerMemory,
    control_dt: f64,
    cl: Option<ClosedLoop>,
    /// Whether the loop's current leg is a full-braking one.
    braking_leg: bool,
    running: Option<Running>,
    /// Plans waiting for their start, in start order.
    pending: Vec<Plan>,
}

impl PlanExecutor {
    /// An executor for the car's controllers (fresh ones, as [`crate::planner::controllers`]
    /// builds them) ticking every `control_dt` seconds (a non-positive or non-finite period
    /// reads as 0.04 s).
    pub fn new(guidance: AnyGuidance, speed: AnySpeedController, control_dt: f64) -> Self {
        let control_dt = if control_dt.is_finite() && control_dt > 0.0 {
            control_dt
        } else {
            0.04
        };
        Self {
            template: ControllerMemory { guidance, speed },
            control_dt,
            cl: None,
            braking_leg: false,
            running: None,
            pending: Vec::new(),
        }
    }

    /// Queues `plan`; it takes over at the [`PlanExecutor::command`] whose time reaches its start
    /// (module doc). A plan without points is ignored.
    pub fn commit(&mut self, plan: Plan) {
        let Some(start) = plan.start_time().filter(|t| t.is_finite()) else {
            return;
        };
        let slack = TIME_SLACK * self.control_dt;
        self.pending
            .retain(|p| p.start_time().is_some_and(|s| s < start - slack));
        self.pending.push(plan);
    }

    /// Whether a plan starting at `start`, committed at the tick at `t`, still takes over at its
    /// root tick (that tick has not been driven yet).
    pub fn can_start(&self, start: f64, t: f64) -> bool {
        start >= t - TIME_SLACK * self.control_dt
    }

    /// The command for the tick at time `t` with the car in `state`: runs the current leg,
    /// switching legs after their step counts; after the last leg the reference is rest, and at
    /// rest the car holds. With nothing committed it holds too (full brake).
    pub fn command(&mut self, t: f64, state: &CarState) -> ControlStep {
        self.promote(t);
        let Some(run) = self.running.as_mut() else {
            return hold(state);
        };
        if run.holding || run.plan.legs.is_empty() {
            run.holding = run.holding || state.v <= 0.0;
            return hold(state);
        }
        // Switch legs once the current one has had its ticks (legs of zero ticks are skipped).
        let mut switch_to = None;
        while let Some(n) = run.plan.legs[run.leg].steps {
            if run.leg_ticks < n || run.leg + 1 >= run.plan.legs.len() {
                break;
            }
            run.leg += 1;
            run.leg_ticks = 0;
            switch_to = Some(run.leg);
        }
        if let Some(i) = switch_to {
            let leg = run.plan.legs[i].clone();
            self.set_leg(&leg);
        }
        let Some(run) = self.running.as_mut() else {
            return hold(state);
        };
        let last = run.leg + 1 >= run.plan.legs.len();
        if last && run.ticks + 1 >= run.plan.trajectory.len() && state.v <= 0.0 {
            run.holding = true;
            return hold(state);
        }
        let full_brake = run.plan.legs[run.leg].full_brake;
        run.leg_ticks += 1;
        run.ticks += 1;
        let Some(cl) = self.cl.as_mut() else {
            return hold(state);
        };
        let mut step = cl.command(state);
        if full_brake {
            crate::planner::brake_override(&mut step);
        }
        step
    }

    /// The predicted state at the first control tick at or after `t`, from the newest committed
    /// plan that has started by then (queued ones included), for rooting the next cycle. Past a
    /// plan's end the car holds its last point. `None` when nothing committed covers `t`.
    ///
    /// The time is snapped to a tick rather than interpolated: plans switch on ticks, so the
    /// next plan must start at a state the car has at a tick.
    pub fn predicted_state_at(&self, t: f64) -> Option<PlanState> {
        if !t.is_finite() {
            return None;
        }
        let dt = self.control_dt;
        let plan = self
            .plans()
            .filter(|p| p.start_time().is_some_and(|s| s <= t + 1e-6))
            .last()?;
        let start = plan.start_time()?;
        let k = ((t - start) / dt - 1e-6).ceil().max(0.0) as usize;
        let mut s = plan.state(k)?;
        if k >= plan.trajectory.len() {
            s.t = start + k as f64 * dt;
            s.v = 0.0;
        }
        Some(s)
    }

    /// The controllers' memory now (what a plan started from the car's measured state should
    /// continue from; see [`crate::planner::ClRrt::cycle_from`]).
    pub fn controller_snapshot(&self) -> ControllerMemory {
        match &self.cl {
            Some(cl) => ControllerMemory {
                guidance: cl.guidance().clone(),
                speed: cl.speed_controller().clone(),
            },
            None => self.template.clone(),
        }
    }

    /// Emergency stop: from the next tick, full braking along the leg being driven (straight
    /// ahead if none); queued plans are dropped. The executor has no model, so
    /// [`PlanExecutor::predicted_state_at`] knows nothing until the next commit: committing
    /// [`crate::planner::ClRrt::emergency_stop_plan`] instead does the same braking with its
    /// prediction.
    pub fn brake_along_committed(&mut self, state: &CarState) {
        self.pending.clear();
        let path = self.cl.as_ref().map(|cl| cl.path().clone()).or_else(|| {
            let (s, c) = state.theta.sin_cos();
            RefPath::new(vec![[state.x, state.y], [state.x + c, state.y + s]]).ok()
        });
        let Some(path) = path else {
            self.running = None;
            return;
        };
        let leg = Leg {
            path,
            profile: SpeedProfile::plan(0.0, 0.0, 0.0, 1.0, 1.0, 0.0),
            steps: None,
            full_brake: true,
        };
        self.set_leg(&leg);
        let plan = Plan {
            legs: vec![leg],
            trajectory: Vec::new(),
            steering: Vec::new(),
            reaches_goal: false,
        };
        self.running = Some(Running {
            plan,
            leg: 0,
            leg_ticks: 0,
            ticks: 0,
            holding: false,
        });
    }

    /// The plan being driven, if any.
    pub fn current_plan(&self) -> Option<&Plan> {
        self.running.as_ref().map(|r| &r.plan)
    }

    /// Whether the car holds at rest (the plan is done, or there is none).
    pub fn is_holding(&self) -> bool {
        self.running.as_ref().is_none_or(|r| r.holding)
    }

    /// What the car is committed to from `t` on: the current plan until the first queued one
    /// starts, then that one, and so on; for publishing. Past the end, the last point at `t`.
    pub fn committed_trajectory_from(&self, t: f64) -> Vec<TrajectoryPoint> {
        let plans: Vec<&Plan> = self.plans().collect();
        let eps = 1e-6;
        let mut out = Vec::new();
        for (i, plan) in plans.iter().enumerate() {
            let until = plans
                .get(i + 1)
                .and_then(|p| p.start_time())
                .unwrap_or(f64::INFINITY);
            out.extend(
                plan.trajectory
                    .iter()
                    .filter(|p| p.t >= t - eps && p.t < until - eps)
                    .copied(),
            );
        }
        if out.is_empty() {
            let held = plans
                .iter()
                .rev()
                .find(|p| p.start_time().is_some_and(|s| s <= t + eps))
                .and_then(|p| p.trajectory.last().copied());
            out.extend(held.map(|p| TrajectoryPoint { t, v: 0.0, ..p }));
        }
        out
    }

    /// The start times of the plans queued behind the one being driven.
    #[cfg(test)]
    pub(crate) fn pending_starts(&self) -> Vec<f64> {
        self.pending.iter().filter_map(Plan::start_time).collect()
    }

    fn plans(&self) -> impl Iterator<Item = &Plan> {
        self.running
            .iter()
            .map(|r| &r.plan)
            .chain(self.pending.iter())
    }

    /// Switches to the newest queued plan whose start has come.
    fn promote(&mut self, t: f64) {
        let slack = TIME_SLACK * self.control_dt;
        let due = self
            .pending
            .iter()
            .rposition(|p| p.start_time().is_some_and(|s| s <= t + slack));
        let Some(i) = due else { return };
        let plan = self.pending.remove(i);
        self.pending.drain(..i);
        if let Some(first) = plan.legs.first().cloned() {
            self.set_leg(&first);
        }
        self.running = Some(Running {
            plan,
            leg: 0,
            leg_ticks: 0,
            ticks: 0,
            holding: false,
        });
    }

    /// Puts the closed loop on `leg`: continues when it already is on it (same path, profile
    /// and braking), otherwise switches reference as a leg switch does.
    fn set_leg(&mut self, leg: &Leg) {
        match self.cl.as_mut() {
            Some(cl)
                if cl.path() == &leg.path
                    && cl.profile() == &leg.profile
                    && self.braking_leg == leg.full_brake => {}
            Some(cl) => cl.set_reference(leg.path.clone(), leg.profile),
            None => {
                let mut guidance = self.template.guidance.clone();
                guidance.reset();
                self.cl = ClosedLoop::new(
                    guidance,
                    self.template.speed.clone(),
                    leg.path.clone(),
                    leg.profile,
                    self.control_dt,
                )
                .ok();
            }
        }
        self.braking_leg = leg.full_brake;
    }
}

/// Holding at rest: full brake, the wheel held at its angle (so nothing moves at all).
fn hold(state: &CarState) -> ControlStep {
    ControlStep {
        actuation: Actuation::full_brake(state.delta),
        v_ref: 0.0,
        progress: Projection::default(),
        margin: None,
    }
}

#[cfg(test)]
mod tests {
    //! The executor on a plant standing in for the world: plans are reproduced exactly, legs
    //! switch on their step counts, plans take over at their root tick, braking stops on the
    //! path.

    use super::*;
    use crate::planner::tests::{
        drive, executor_for, first_plan, one_agent, planner_for, start_of, tick, world_for,
    };
    use crate::planner::{ClRrt, ClosedLoopPropagator, ExtensionBudget, Knowledge};
    use vehicle::Plant;

    #[test]
    fn executing_a_committed_plan_on_a_plant_reproduces_its_trajectory_and_holds_at_its_end() {
        let scenario = one_agent([0.0, -15.0, 60.0, 15.0], [3.0, 0.0], [30.0, 6.0], "");
        let k = Knowledge::new(scenario.world.bounds);
        let mut planner = planner_for(&scenario);
        let plan = first_plan(&scenario, &k, &mut planner);
        assert!(!plan.legs.is_empty());
        let mut exec = executor_for(&scenario);
        let root = start_of(&scenario);
        let mut world = world_for(&scenario, &root);
        let dt = scenario.control_period();
        exec.commit(plan.clone());
        let n = plan.trajectory.len();
        for i in 0..n + 50 {
            let s = world.state();
            let want = plan.state(i).unwrap_or(root);
            for (got, want) in [
                (s.x, want.x),
                (s.y, want.y),
                (s.theta, want.theta),
                (s.v, want.v),
                (s.delta, want.delta),
            ] {
                assert!((got - want).abs() <= 1e-9, "tick {i}: {s:?} vs {want:?}");
            }
            let step = exec.command(i as f64 * dt, &s);
            tick(&mut world, &scenario, step.actuation);
        }
        assert!(exec.is_holding());
    }

    #[test]
    fn replanning_every_cycle_keeps_the_executed_motion_on_the_predictions() {
        let scenario = one_agent([0.0, -15.0, 60.0, 15.0], [3.0, 0.0], [50.0, 6.0], "");
        let d = drive(&scenario, 100, 30.0);
        assert!(d.plans > 20, "{} plans", d.plans);
        assert_eq!(d.mismatches, 0);
    }

    #[test]
    fn the_executor_switches_legs_after_their_step_counts() {
        let scenario = one_agent([0.0, -15.0, 60.0, 15.0], [3.0, 0.0], [50.0, 0.0], "");
        let spec = &scenario.agents[0];
        let Ok((guidance, speed)) = crate::planner::controllers(spec, &scenario.control) else {
            panic!("controllers")
        };
        let dt = scenario.control_period();
        let prop = ClosedLoopPropagator::new(
            spec.vehicle,
            ControllerMemory {
                guidance: guidance.clone(),
                speed: speed.clone(),
            },
            dt,
            0.01,
            0.5,
        );
        let (Some(first), Some(second)) = (
            prop.leg_to([0.0, 0.0], [20.0, 0.0], 0.0),
            prop.leg_to([5.0, 0.0], [20.0, 10.0], 2.0),
        ) else {
            panic!("legs")
        };
        let plan = Plan {
            legs: vec![
                Leg {
                    steps: Some(40),
                    ..first.clone()
                },
                second.clone(),
            ],
            trajectory: vec![PlanState::default().point(); 400],
            steering: vec![0.0; 400],
            reaches_goal: false,
        };
        let mut exec = PlanExecutor::new(guidance.clone(), speed.clone(), dt);
        exec.commit(plan);
        // The same by hand: a closed loop on the first leg, switched to the second after 40 ticks.
        let Ok(mut by_hand) =
            control::ClosedLoop::new(guidance, speed, first.path, first.profile, dt)
        else {
            panic!("loop")
        };
        let mut a = world_for(&scenario, &PlanState::default());
        let mut b = world_for(&scenario, &PlanState::default());
        for i in 0..200 {
            if i == 40 {
                by_hand.set_reference(second.path.clone(), second.profile);
            }
            let sa = exec.command(i as f64 * dt, &a.state());
            let sb = by_hand.command(&b.state());
            assert_eq!(sa.actuation, sb.actuation, "tick {i}");
            tick(&mut a, &scenario, sa.actuation);
            tick(&mut b, &scenario, sb.actuation);
        }
        assert!(
            a.state().y > 1.0,
            "it turned toward the second leg: {:?}",
            a.state()
        );
    }

    #[test]
    fn a_plan_committed_for_a_later_tick_takes_over_exactly_at_its_root() {
        let scenario = one_agent([0.0, -15.0, 60.0, 15.0], [3.0, 0.0], [40.0, -5.0], "");
        let k = Knowledge::new(scenario.world.bounds);
        let mut planner = planner_for(&scenario);
        let plan = first_plan(&scenario, &k, &mut planner);
        let dt = scenario.control_period();
        let mut exec = executor_for(&scenario);
        let mut world = world_for(&scenario, &start_of(&scenario));
        exec.commit(plan.clone());
        for i in 0..10 {
            let step = exec.command(i as f64 * dt, &world.state());
            tick(&mut world, &scenario, step.actuation);
        }
        // Plan at t = 0.40 for the first tick at or after 0.50, as the agent would.
        let Some(root) = exec.predicted_state_at(10.0 * dt + 0.1) else {
            panic!("no prediction")
        };
        assert!((root.t - 13.0 * dt).abs() < 1e-9, "root at {}", root.t);
        let r = planner.cycle(root, &k, &ExtensionBudget(200));
        let Some(next) = r.plan else {
            panic!("no plan")
        };
        exec.commit(next.clone());
        for i in 10..13 {
            let step = exec.command(i as f64 * dt, &world.state());
            tick(&mut world, &scenario, step.actuation);
        }
        let s = world.state();
        assert!(
            (s.x - root.x).abs() < 1e-9 && (s.y - root.y).abs() < 1e-9,
            "at the root when it takes over"
        );
        for i in 13..13 + next.trajectory.len() - 1 {
            let step = exec.command(i as f64 * dt, &world.state());
            tick(&mut world, &scenario, step.actuation);
            let (s, Some(want)) = (world.state(), next.state(i + 1 - 13)) else {
                panic!("short")
            };
            assert!(
                (s.x - want.x).abs() < 1e-9 && (s.y - want.y).abs() < 1e-9,
                "tick {i}"
            );
        }
    }

    /// Drives the committed plan from t = 0 until the car reaches `v` (at most 500 ticks);
    /// returns the ticks driven.
    fn up_to_speed(
        exec: &mut PlanExecutor,
        world: &mut Plant,
        scenario: &scenarios::Scenario,
        v: f64,
    ) -> usize {
        let dt = scenario.control_period();
        let mut i = 0;
        while world.state().v < v && i < 500 {
            let step = exec.command(i as f64 * dt, &world.state());
            tick(world, scenario, step.actuation);
            i += 1;
        }
        i
    }

    #[test]
    fn after_an_emergency_stop_off_the_prediction_the_car_drives_what_the_next_plan_predicts() {
        // The car a millimetre off its plan when it must stop (as with a model that is not
        // exact): the stop plan is predicted from the controllers the car holds, so the plan
        // rooted on it afterwards predicts what the car then drives. From fresh controllers
        // the speed loop's integrator differs and the car drives off its trajectories.
        let scenario = one_agent([0.0, -15.0, 80.0, 15.0], [3.0, 0.0], [70.0, 8.0], "");
        let k = Knowledge::new(scenario.world.bounds);
        let mut planner = planner_for(&scenario);
        let plan = first_plan(&scenario, &k, &mut planner);
        let dt = scenario.control_period();
        let mut exec = executor_for(&scenario);
        let mut world = world_for(&scenario, &start_of(&scenario));
        exec.commit(plan);
        let mut i = up_to_speed(&mut exec, &mut world, &scenario, 3.0);
        let mut off = world.state();
        off.x += 1e-3;
        let mut world = Plant::new(scenario.agents[0].vehicle, off, scenario.timing.physics_dt);
        let now = PlanState::from_car(&off, i as f64 * dt);
        let controllers = exec.controller_snapshot();
        exec.commit(planner.emergency_stop_plan(now, Some(&controllers)));
        // Braking for a planning period, and then the way is free again: the next plan roots
        // where the stop plan puts the car a period later, while it still moves.
        let period = scenario.plan_period();
        let Some(root) = exec.predicted_state_at(now.t + period) else {
            panic!("nothing predicted")
        };
        assert!(root.v > 1.0, "still moving");
        while (i as f64) * dt < root.t - 1e-9 {
            let step = exec.command(i as f64 * dt, &world.state());
            tick(&mut world, &scenario, step.actuation);
            i += 1;
        }
        let r = planner.cycle(root, &k, &ExtensionBudget(200));
        let Some(next) = r.plan else {
            panic!("no plan after the stop: {:?}", r.status)
        };
        exec.commit(next.clone());
        let mut worst: f64 = 0.0;
        for j in 0..next.trajectory.len().min(250) - 1 {
            let step = exec.command((i + j) as f64 * dt, &world.state());
            tick(&mut world, &scenario, step.actuation);
            let (s, Some(want)) = (world.state(), next.state(j + 1)) else {
                panic!("short")
            };
            worst = worst.max((s.x - want.x).hypot(s.y - want.y));
        }
        // The model is the plant here, so from the stop on the prediction is exact again.
        assert!(worst < 1e-9, "{worst} m off the plan");
    }

    #[test]
    fn braking_along_the_committed_path_ends_at_rest_on_the_path() {
        let scenario = one_agent([0.0, -15.0, 60.0, 15.0], [3.0, 0.0], [50.0, 8.0], "");
        let k = Knowledge::new(scenario.world.bounds);
        let mut planner = planner_for(&scenario);
        let plan = first_plan(&scenario, &k, &mut planner);
        let dt = scenario.control_period();
        let run = |emergency_plan: bool, planner: &mut ClRrt| {
            let mut exec = executor_for(&scenario);
            let mut world = world_for(&scenario, &start_of(&scenario));
            exec.commit(plan.clone());
            let i = up_to_speed(&mut exec, &mut world, &scenario, 3.0);
            let s = world.state();
            let now = PlanState::from_car(&s, i as f64 * dt);
            let predicted = if emergency_plan {
                let p = planner.emergency_stop_plan(now, None);
                exec.commit(p.clone());
                Some(p)
            } else {
                exec.brake_along_committed(&s);
                None
            };
            let path = match exec.current_plan() {
                Some(p) if !emergency_plan => p.legs[0].path.clone(),
                _ => match &predicted {
                    Some(p) => p.legs[0].path.clone(),
                    None => panic!("no braking leg"),
                },
            };
            let v0 = s.v;
            let start = [s.x, s.y];
            let mut states = Vec::new();
            for j in 0..100 {
                let step = exec.command((i + j) as f64 * dt, &world.state());
                tick(&mut world, &scenario, step.actuation);
                states.push(world.state());
            }
            let end = world.state();
            assert_eq!(end.v, 0.0, "at rest");
            let travelled = (end.x - start[0]).hypot(end.y - start[1]);
            let full_brake = v0 * v0 / (2.0 * scenario.agents[0].vehicle.max_decel);
            assert!(
                travelled <= full_brake + v0 * dt + 0.05,
                "braked over {travelled} m from {v0} m/s"
            );
            assert!(
                path.distance_to(end.x, end.y) < 0.3,
                "off the path by {}",
                path.distance_to(end.x, end.y)
            );
            if let Some(p) = predicted {
                for (k, s) in states.iter().enumerate().take(p.trajectory.len() - 1) {
                    let Some(want) = p.state(k + 1) else {
                        panic!("short")
                    };
                    assert!(
                        (s.x - want.x).abs() < 1e-9 && (s.y - want.y).abs() < 1e-9,
                        "tick {k}"
                    );
                }
                assert_eq!(p.trajectory.last().map(|q| q.v), Some(0.0));
            }
        };
        run(false, &mut planner);
        run(true, &mut planner);
    }
}
