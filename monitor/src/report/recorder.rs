//! [`Recorder`]: builds a run's [`Report`] as the run goes, from what the monitor checks and
//! hears each tick (collisions, approaches, separations, events, tracking errors, planning
//! statistics).

use super::*;

#[derive(Debug, Clone, Default)]
pub(super) struct AgentTrack {
    last: Option<[f64; 2]>,
    path_length: f64,
    pose: [f64; 3],
    reached: Option<f64>,
    emergency_stops: u32,
    warnings: u32,
    yields: u32,
    stale_reports: u32,
    dead: bool,
    trajectories: u64,
    messages_lost: u64,
    /// Where the car was at each tick it drove: tick, t, x, y.
    driven: Vec<(u64, f64, f64, f64)>,
    /// Its published trajectories: the tick each was committed at, and its points (t, x, y).
    published: Vec<(u64, Vec<[f64; 3]>)>,
    stats: Vec<PlanStats>,
}

impl AgentTrack {
    /// The largest distance of the car from the trajectory it had published by each tick (the
    /// latest committed at or before it), and when. Computed from the ticks the messages carry,
    /// not from when they arrived, so identical runs give identical figures.
    pub(super) fn tracking(&self) -> Option<(f64, f64)> {
        let mut published: Vec<&(u64, Vec<[f64; 3]>)> = self.published.iter().collect();
        published.sort_by_key(|(tick, _)| *tick);
        let mut worst: Option<(f64, f64)> = None;
        let mut next = 0;
        let mut current: Option<&[[f64; 3]]> = None;
        for &(tick, t, x, y) in &self.driven {
            while let Some((k, points)) = published.get(next) {
                if *k > tick {
                    break;
                }
                current = Some(points.as_slice());
                next += 1;
            }
            let Some(at) = current.and_then(|p| position_at(p, t)) else {
                continue;
            };
            let d = (at[0] - x).hypot(at[1] - y);
            if worst.is_none_or(|(w, _)| d > w) {
                worst = Some((d, t));
            }
        }
        worst
    }
}

/// Where `points` (t, x, y, in time order) put the car at `t`, linearly between points; `None`
/// outside their time span.
pub(super) fn position_at(points: &[[f64; 3]], t: f64) -> Option<[f64; 2]> {
    const EPS: f64 = 1e-9;
    let (first, last) = (points.first()?, points.last()?);
    if t < first[0] - EPS || t > last[0] + EPS {
        return None;
    }
    let i = points.partition_point(|p| p[0] < t - EPS);
    let b = points.get(i)?;
    if i == 0 || (b[0] - t).abs() <= EPS {
        return Some([b[1], b[2]]);
    }
    let a = points[i - 1];
    let f = ((t - a[0]) / (b[0] - a[0])).clamp(0.0, 1.0);
    Some([a[1] + f * (b[1] - a[1]), a[2] + f * (b[2] - a[2])])
}

/// Accumulates a run.
pub struct Recorder {
    checker: Checker,
    scenario: Scenario,
    touching: BTreeSet<(u32, Other)>,
    /// Approaches under way: the index of each in `approaches`.
    near: BTreeMap<(u32, Other), usize>,
    approaches: Vec<ApproachRecord>,
    tracks: BTreeMap<u32, AgentTrack>,
    collisions: Vec<CollisionRecord>,
    events: Vec<EventRecord>,
    min_separation: Option<Separation>,
    min_clearance: Option<Separation>,
    ticks: u64,
    first_tick: Option<u64>,
    sim_time: f64,
    formation: Option<crate::formation::FormationMeter>,
}

impl Recorder {
    /// A recorder for `scenario`.
    pub fn new(scenario: &Scenario) -> Self {
        Self {
            checker: Checker::new(scenario),
            scenario: scenario.clone(),
            touching: BTreeSet::new(),
            near: BTreeMap::new(),
            approaches: Vec::new(),
            tracks: scenario
                .agents
                .iter()
                .map(|a| (a.id, AgentTrack::default()))
                .collect(),
            collisions: Vec::new(),
            events: Vec::new(),
            min_separation: None,
            min_clearance: None,
            ticks: 0,
            first_tick: None,
            sim_time: 0.0,
            formation: scenario
                .formation
                .as_ref()
                .map(crate::formation::FormationMeter::new),
        }
    }

    /// Takes tick `tick` at time `t`; returns the collisions that began at this tick. `dead` lists
    /// the cars flagged dead by the world.
    pub fn on_tick(
        &mut self,
        tick: u64,
        t: f64,
        cars: &[CarPose],
        dead: &[u32],
    ) -> Vec<CollisionRecord> {
        self.ticks += 1;
        self.first_tick.get_or_insert(tick);
        let t = clean_time(t);
        self.sim_time = t;
        for car in cars {
            if let Some(track) = self.tracks.get_mut(&car.id) {
                if dead.contains(&car.id) {
                    track.dead = true;
                }
                if car.active {
                    if let Some([x, y]) = track.last {
                        track.path_length += (car.x - x).hypot(car.y - y);
                    }
                    // A dead agent's car is braked by the world, not driven along what the
                    // agent last published: it no longer counts for the tracking error.
                    if !track.dead {
                        track.driven.push((tick, t, car.x, car.y));
                    }
                    track.last = Some([car.x, car.y]);
                    track.pose = [car.x, car.y, car.theta];
                }
            }
        }
        if let Some(meter) = &mut self.formation {
            meter.on_tick(t, cars);
        }
        let check = self.checker.check(cars, t);
        if let Some((d, a, b)) = check.min_separation {
            if self.min_separation.as_ref().is_none_or(|m| d < m.distance) {
                self.min_separation = Some(Separation {
                    distance: d,
                    agent: a,
                    other: Other::Agent(b),
                    time: t,
                });
            }
        }
        if let Some((d, a, o)) = check.min_clearance {
            if self.min_clearance.as_ref().is_none_or(|m| d < m.distance) {
                self.min_clearance = Some(Separation {
                    distance: d,
                    agent: a,
                    other: Other::Obstacle(o),
                    time: t,
                });
            }
        }
        let now: BTreeSet<(u32, Other)> =
            check.contacts.iter().map(|c| (c.agent, c.other)).collect();
        let mut started = Vec::new();
        for contact in &check.contacts {
            if !self.touching.contains(&(contact.agent, contact.other)) {
                let record = CollisionRecord {
                    tick,
                    time: t,
                    agent: contact.agent,
                    other: contact.other,
                    x: contact.at[0],
                    y: contact.at[1],
                };
                self.collisions.push(record.clone());
                started.push(record);
            }
        }
        self.touching = now;
        let mut near = BTreeMap::new();
        for &(agent, other, d) in &check.approaches {
            let i = match self.near.get(&(agent, other)) {
                Some(&i) => {
                    let a = &mut self.approaches[i];
                    if d < a.distance {
                        a.distance = d;
                        a.closest_at = t;
                    }
                    i
                }
                None => {
                    self.approaches.push(ApproachRecord {
                        tick,
                        time: t,
                        agent,
                        other,
                        distance: d,
                        closest_at: t,
                    });
                    self.approaches.len() - 1
                }
            };
            near.insert((agent, other), i);
        }
        self.near = near;
        started
    }

    /// Records an agent event; returns it as the report lists it.
    pub fn on_event(&mut self, e: &AgentEvent) -> Option<EventRecord> {
        let kind = e.kind()?;
        let record = EventRecord {
            tick: e.header.tick,
            time: clean_time(e.header.sim_time),
            agent: e.agent,
            kind: kind.name(),
            other: (e.other != 0).then_some(e.other),
            x: e.x,
            y: e.y,
            v: e.v,
            values: [e.value, e.value2, e.value3],
            reason: (kind == EventKind::EmergencyStop)
                .then(|| StopReason::from_u32(e.reason).map(StopReason::name))
                .flatten(),
            text: e.text(),
        };
        if let Some(track) = self.tracks.get_mut(&e.agent) {
            match kind {
                EventKind::GoalReached => track.reached = track.reached.or(Some(record.time)),
                EventKind::EmergencyStop => track.emergency_stops += 1,
                EventKind::CollisionWarning => track.warnings += 1,
                EventKind::Yield => track.yields += 1,
                EventKind::StaleTrajectory => track.stale_reports += 1,
                _ => {}
            }
        }
        self.events.push(record.clone());
        Some(record)
    }

    /// Takes a trajectory `agent` committed at tick `tick`: counted, and from that tick on the
    /// one its car is measured against (a trajectory whose times do not increase is counted
    /// only).
    pub fn on_trajectory(&mut self, agent: u32, tick: u64, points: &[TrajectoryPoint]) {
        if let Some(track) = self.tracks.get_mut(&agent) {
            track.trajectories += 1;
            if points.windows(2).all(|w| w[1].t > w[0].t) {
                track
                    .published
                    .push((tick, points.iter().map(|p| [p.t, p.x, p.y]).collect()));
            }
        }
    }

    /// How many of agent `agent`'s messages never reached the monitor, in all (gaps in their
    /// sequence numbers, over its streams), set once the run is over.
    pub fn note_lost(&mut self, agent: u32, lost: u64) {
        if let Some(track) = self.tracks.get_mut(&agent) {
            track.messages_lost = lost;
        }
    }

    /// Takes one planning cycle's figures.
    pub fn on_stats(&mut self, s: &PlanStats) {
        if let Some(track) = self.tracks.get_mut(&s.agent) {
            track.stats.push(*s);
        }
    }

    /// Agents at their goal so far.
    pub fn agents_at_goal(&self) -> usize {
        self.tracks.values().filter(|t| t.reached.is_some()).count()
    }

    /// How much of the way to their goals the cars have come, 0 to 1: the mean over the agents
    /// of the share of the straight-line distance from the start to the goal region covered
    /// (1 at the goal, or dead). For a progress bar's rate and ETA, not a figure of the run.
    pub fn done_share(&self) -> f64 {
        let n = self.scenario.agents.len();
        if n == 0 {
            return 1.0;
        }
        let share: f64 = self
            .scenario
            .agents
            .iter()
            .map(|a| {
                let Some(track) = self.tracks.get(&a.id) else {
                    return 0.0;
                };
                if track.reached.is_some() || track.dead {
                    return 1.0;
                }
                let to_goal = |x: f64, y: f64| a.goal.distance_outside(x, y);
                let whole = to_goal(a.start.x, a.start.y);
                let Some([x, y]) = track.last else {
                    return 0.0;
                };
                if whole <= 1e-9 {
                    return 1.0;
                }
                (1.0 - to_goal(x, y) / whole).clamp(0.0, 1.0)
            })
            .sum();
        share / n as f64
    }

    /// Declares agent `id` dead because its robot's state stopped arriving; `false` when it
    /// already is settled (at its goal or dead) or unknown, so nothing changed.
    pub fn declare_silent(&mut self, id: u32) -> bool {
        match self.tracks.get_mut(&id) {
            Some(t) if t.reached.is_none() && !t.dead => {
                t.dead = true;
                true
            }
            _ => false,
        }
    }

    /// Whether agent `id` reached its goal or is dead.
    pub fn settled(&self, id: u32) -> bool {
        self.tracks
            .get(&id)
            .is_some_and(|t| t.reached.is_some() || t.dead)
    }

    /// Agents that reached their goal or are dead: nothing more will happen to them.
    pub fn agents_settled(&self) -> usize {
        self.tracks.keys().filter(|&&id| self.settled(id)).count()
    }

    /// Simulated time of the last tick.
    pub fn sim_time(&self) -> f64 {
        self.sim_time
    }

    /// The report.
    pub fn finish(&self, clock: &str, world: &str, complete: bool, wall_time: f64) -> Report {
        let tracking: BTreeMap<u32, (f64, f64)> = self
            .tracks
            .iter()
            .filter_map(|(&id, t)| t.tracking().map(|e| (id, e)))
            .collect();
        let positions = self.positions();
        let agents: Vec<AgentReport> = self
            .scenario
            .agents
            .iter()
            .map(|a| {
                let t = self.tracks.get(&a.id).cloned().unwrap_or_default();
                AgentReport {
                    id: a.id,
                    priority: a.priority,
                    mode: if a.route.is_some() {
                        "route"
                    } else if self
                        .scenario
                        .formation
                        .as_ref()
                        .is_some_and(|f| f.followers.contains(&a.id))
                    {
                        "follower"
                    } else {
                        "planner"
                    },
                    reached_goal: t.reached.is_some(),
                    time_to_goal: t.reached,
                    path_length: t.path_length,
                    emergency_stops: t.emergency_stops,
                    yields: t.yields,
                    stale_reports: t.stale_reports,
                    warnings: t.warnings,
                    dead: t.dead,
                    final_pose: t.pose,
                    final_goal_distance: (t.pose[0] - a.goal.x).hypot(t.pose[1] - a.goal.y),
                    trajectories: t.trajectories,
                    messages_lost: t.messages_lost,
                    max_tracking_error: tracking.get(&a.id).map(|&(d, _)| d),
                    planning: planning(&t.stats),
                    longest_stuck: if a.route.is_some() {
                        0.0
                    } else {
                        self.longest_stuck(a.id, &positions)
                    },
                }
            })
            .collect();
        // Agents' events arrive in whatever order the OS schedules them; the report lists them in
        // simulated order so identical runs give identical reports.
        let mut events = self.events.clone();
        events.sort_by_key(|e| (e.tick, e.agent));
        let by_kind = |k: &[&str]| -> Vec<EventRecord> {
            events
                .iter()
                .filter(|e| k.contains(&e.kind))
                .cloned()
                .collect()
        };
        let emergency_stops = by_kind(&["emergency_stop"]);
        let warnings = by_kind(&["collision_warning", "stability_margin"]);
        let at_goal = agents.iter().filter(|a| a.reached_goal).count() as u32;
        let all_reached = at_goal as usize == agents.len();
        let summary = RunSummary {
            success: all_reached && self.collisions.is_empty(),
            agents_at_goal: at_goal,
            agents: agents.len() as u32,
            makespan: if all_reached {
                agents
                    .iter()
                    .filter_map(|a| a.time_to_goal)
                    .reduce(f64::max)
            } else {
                None
            },
            sum_of_travel_times: agents
                .iter()
                .filter_map(|a| a.time_to_goal)
                .reduce(|sum, t| sum + t)
                .map(clean_time),
            collisions: self.collisions.len() as u32,
            emergency_stops: emergency_stops.len() as u32,
            warnings: by_kind(&["collision_warning"]).len() as u32,
            yields: by_kind(&["yield"]).len() as u32,
            approaches: self.approaches.len() as u32,
            stuck_agents: agents
                .iter()
                .filter(|a| a.longest_stuck >= crate::stuck::STUCK_SPELL)
                .count() as u32,
        };
        Report {
            scenario: self.scenario.name.clone(),
            origin: self.scenario.origin.clone(),
            seed: self.scenario.seed,
            clock: clock.to_string(),
            world: world.to_string(),
            complete,
            ticks: self.ticks,
            first_tick: self.first_tick,
            sim_time: self.sim_time,
            wall_time,
            summary,
            dead_agents: agents.iter().filter(|a| a.dead).map(|a| a.id).collect(),
            agents,
            collisions: self.collisions.clone(),
            clearance: self.scenario.planner.clearance,
            approaches: self.approaches.clone(),
            emergency_stops,
            warnings,
            events,
            min_separation: self.min_separation.clone(),
            min_obstacle_clearance: self.min_clearance.clone(),
            max_tracking_error: tracking
                .iter()
                .map(|(&agent, &(distance, time))| TrackingError {
                    distance,
                    agent,
                    time,
                })
                .reduce(|a, b| if b.distance > a.distance { b } else { a }),
            formation: self.formation.as_ref().map(|m| m.report()),
        }
    }
}

impl Recorder {
    /// Where every car was at each tick it drove, by agent.
    pub(super) fn positions(&self) -> BTreeMap<u32, BTreeMap<u64, [f64; 2]>> {
        self.tracks
            .iter()
            .map(|(&id, t)| {
                (
                    id,
                    t.driven.iter().map(|&(k, _, x, y)| (k, [x, y])).collect(),
                )
            })
            .collect()
    }

    /// Agent `id`'s longest stuck spell, s ([`crate::stuck`]), from the ticks its car drove,
    /// among the others' `positions`.
    pub(super) fn longest_stuck(
        &self,
        id: u32,
        positions: &BTreeMap<u32, BTreeMap<u64, [f64; 2]>>,
    ) -> f64 {
        let Some(track) = self.tracks.get(&id) else {
            return 0.0;
        };
        let own: BTreeMap<u64, crate::stuck::Sample> = track
            .driven
            .iter()
            .map(|&(tick, t, x, y)| {
                let home = track.reached.is_some_and(|r| r <= t);
                (
                    tick,
                    crate::stuck::Sample {
                        t,
                        at: [x, y],
                        home,
                    },
                )
            })
            .collect();
        let others: Vec<&BTreeMap<u64, [f64; 2]>> = positions
            .iter()
            .filter(|(&other, _)| other != id)
            .map(|(_, p)| p)
            .collect();
        crate::stuck::longest_spell(&own, &others)
    }
}

pub(super) fn planning(stats: &[PlanStats]) -> Option<PlanningReport> {
    if stats.is_empty() {
        return None;
    }
    let mut times: Vec<f64> = stats.iter().map(|s| s.cycle_time * 1e3).collect();
    times.sort_by(f64::total_cmp);
    let p99 = times[((times.len() - 1) as f64 * 0.99).round() as usize];
    Some(PlanningReport {
        cycles: stats.len() as u32,
        mean_cycle_ms: times.iter().sum::<f64>() / times.len() as f64,
        p99_cycle_ms: p99,
        extensions: stats.iter().map(|s| u64::from(s.extensions)).sum(),
        steps_simulated: stats.iter().map(|s| s.steps_simulated).sum(),
        max_tree_size: stats.iter().map(|s| s.tree_size).max().unwrap_or(0),
        final_tree_size: stats.last().map(|s| s.tree_size).unwrap_or(0),
        replans_new_obstacles: stats.iter().filter(|s| s.replanned != 0).count() as u32,
        failed_cycles: stats
            .iter()
            .filter(|s| s.plan_status() == Some(ipc_types::PlanStatus::InvalidStart))
            .count() as u32,
        cycles_without_goal_path: stats.iter().filter(|s| s.reaches_goal == 0).count() as u32,
        late_cycles: stats.iter().filter(|s| s.late != 0).count() as u32,
        skipped_ticks: stats.iter().map(|s| s.skipped).sum(),
        mean_budget_ms: stats.iter().map(|s| s.budget * 1e3).sum::<f64>() / stats.len() as f64,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn planning_counts_the_cycles_whose_plan_falls_short_of_the_goal() {
        let cycle = |status: u32, reaches_goal: u32| PlanStats {
            status,
            reaches_goal,
            cycle_time: 0.01,
            ..PlanStats::default()
        };
        // Two cycles short of the goal (one of them with no plan), then two reaching it.
        let report = planning(&[cycle(1, 0), cycle(3, 0), cycle(4, 1), cycle(4, 1)])
            .expect("cycles were reported");
        assert_eq!(report.cycles, 4);
        assert_eq!(report.failed_cycles, 1);
        assert_eq!(report.cycles_without_goal_path, 2);
        assert!(planning(&[]).is_none());
    }

    fn recorder() -> Recorder {
        let s = scenarios::load_str(
            r#"
name = "t"
seed = 1
duration = 10.0
[world]
bounds = [-20.0, -20.0, 20.0, 20.0]
[[agent]]
id = 1
start = { x = 0.0, y = 0.0, theta = 0.0 }
goal = { x = 15.0, y = 0.0 }
[[agent]]
id = 2
start = { x = 0.0, y = 5.0, theta = 0.0 }
goal = { x = 15.0, y = 5.0 }
"#,
            "t",
        )
        .expect("valid");
        Recorder::new(&s)
    }

    fn car(id: u32, x: f64, y: f64) -> CarPose {
        CarPose {
            id,
            x,
            y,
            theta: 0.0,
            v: 1.0,
            active: true,
        }
    }

    #[test]
    fn the_share_of_the_way_done_counts_each_car_from_its_start_to_its_goal_region() {
        let mut r = recorder();
        assert_eq!(r.done_share(), 0.0);
        // Car 1 halfway from its start to the edge of its goal region; car 2 not seen yet.
        let edge = 15.0 - r.scenario.agents[0].goal.radius;
        r.on_tick(0, 0.0, &[car(1, edge / 2.0, 0.0)], &[]);
        assert!((r.done_share() - 0.25).abs() < 1e-12, "{}", r.done_share());
        // A car declared dead is settled: all of its way counts.
        r.on_tick(1, 0.04, &[car(1, edge / 2.0, 0.0), car(2, 0.0, 5.0)], &[2]);
        assert!((r.done_share() - 0.75).abs() < 1e-12, "{}", r.done_share());
        // Past the edge of the region, not further than all of it.
        r.on_tick(2, 0.08, &[car(1, 14.0, 0.0), car(2, 0.0, 5.0)], &[2]);
        assert_eq!(r.done_share(), 1.0);
    }

    #[test]
    fn a_car_inside_the_wall_clearance_for_several_ticks_is_one_approach_at_its_closest() {
        let mut r = recorder();
        // Car 2's side (0.8 m from its rear axle) 6, 3, 5 cm from the top wall, then out of
        // the 10 cm clearance, then in again.
        for (k, y) in [19.14, 19.17, 19.15, 19.0, 19.12].into_iter().enumerate() {
            let t = 0.04 * k as f64;
            r.on_tick(k as u64, t, &[car(1, 0.0, 0.0), car(2, 0.0, y)], &[]);
        }
        let report = r.finish("lockstep", "simulated", true, 1.0);
        assert_eq!(report.summary.approaches, 2, "{:?}", report.approaches);
        let first = &report.approaches[0];
        assert_eq!((first.tick, first.agent, first.other), (0, 2, Other::Wall));
        assert!((first.distance - 0.03).abs() < 1e-9, "{first:?}");
        assert!((first.closest_at - 0.04).abs() < 1e-9, "{first:?}");
        assert_eq!(report.approaches[1].tick, 4);
        assert!(report.summary.collisions == 0);
        assert_eq!(report.clearance, scenarios::DEFAULT_CLEARANCE);
    }

    #[test]
    fn a_contact_lasting_several_ticks_is_one_collision_at_its_first_tick() {
        let mut r = recorder();
        assert!(r
            .on_tick(0, 0.0, &[car(1, 0.0, 0.0), car(2, 0.0, 5.0)], &[])
            .is_empty());
        let first = r.on_tick(1, 0.04, &[car(1, 0.0, 0.0), car(2, 0.0, 1.0)], &[]);
        assert_eq!(first.len(), 1);
        assert_eq!(
            (first[0].tick, first[0].agent, first[0].other),
            (1, 1, Other::Agent(2))
        );
        assert!(r
            .on_tick(2, 0.08, &[car(1, 0.0, 0.0), car(2, 0.0, 1.0)], &[])
            .is_empty());
        // Apart, then touching again: a second collision.
        r.on_tick(3, 0.12, &[car(1, 0.0, 0.0), car(2, 0.0, 5.0)], &[]);
        assert_eq!(
            r.on_tick(4, 0.16, &[car(1, 0.0, 0.0), car(2, 0.0, 1.0)], &[])
                .len(),
            1
        );
        let report = r.finish("lockstep", "simulated", true, 0.0);
        assert_eq!(report.summary.collisions, 2);
        assert!(!report.summary.success);
        assert_eq!(report.min_separation.unwrap().distance, 0.0);
    }

    #[test]
    fn a_monitor_that_attached_late_says_where_it_started_and_a_silent_robot_is_dead() {
        let mut r = recorder();
        r.on_tick(417, 16.68, &[car(1, 0.0, 0.0), car(2, 0.0, 5.0)], &[]);
        r.on_tick(418, 16.72, &[car(1, 0.1, 0.0), car(2, 0.1, 5.0)], &[]);
        assert!(r.declare_silent(2));
        assert!(!r.declare_silent(2), "already dead");
        assert!(!r.declare_silent(9), "not in the run");
        assert_eq!(r.agents_settled(), 1);
        let report = r.finish("realtime", "external", true, 0.0);
        assert_eq!((report.first_tick, report.ticks), (Some(417), 2));
        assert_eq!(report.dead_agents, vec![2]);
        assert_eq!(report.summary.sum_of_travel_times, None);
    }

    fn point(t: f64, x: f64, y: f64) -> TrajectoryPoint {
        TrajectoryPoint {
            t,
            x,
            y,
            theta: 0.0,
            v: 1.0,
        }
    }

    #[test]
    fn a_car_is_measured_against_its_latest_trajectory_between_its_points() {
        let mut r = recorder();
        r.on_tick(0, 0.0, &[car(1, 0.0, 0.0), car(2, 0.0, 5.0)], &[]);
        r.on_trajectory(1, 0, &[point(0.0, 0.0, 0.0), point(0.08, 1.0, 0.0)]);
        // Halfway between the points in time: the trajectory says x = 0.5.
        r.on_tick(1, 0.04, &[car(1, 0.5, 0.3), car(2, 0.0, 5.0)], &[]);
        r.on_tick(2, 0.08, &[car(1, 1.0, 0.1), car(2, 0.0, 5.0)], &[]);
        // Past the trajectory's end: not measured.
        r.on_tick(3, 0.12, &[car(1, 9.0, 9.0), car(2, 0.0, 5.0)], &[]);
        // A newer trajectory replaces it from the tick it was committed at, whenever it arrives.
        r.on_tick(4, 0.16, &[car(1, 9.0, 9.5), car(2, 0.0, 5.0)], &[]);
        r.on_trajectory(1, 4, &[point(0.16, 9.0, 9.0), point(0.2, 9.0, 9.0)]);
        let report = r.finish("lockstep", "simulated", true, 0.0);
        let e = report.max_tracking_error.expect("measured");
        assert!((e.distance - 0.5).abs() < 1e-12, "{e:?}");
        assert_eq!((e.agent, e.time), (1, 0.16));
        let agent = report.agents[0]
            .max_tracking_error
            .expect("agent 1 measured");
        assert!((agent - 0.5).abs() < 1e-12);
        assert_eq!(report.agents[1].max_tracking_error, None);
    }

    #[test]
    fn a_dead_agents_car_is_not_measured_against_what_it_last_published() {
        let mut r = recorder();
        r.on_tick(0, 0.0, &[car(1, 0.0, 0.0), car(2, 0.0, 5.0)], &[]);
        r.on_trajectory(1, 0, &[point(0.0, 0.0, 0.0), point(0.16, 2.0, 0.0)]);
        r.on_tick(1, 0.04, &[car(1, 0.5, 0.1), car(2, 0.0, 5.0)], &[]);
        // Dead from tick 2: braked where it was, far from its trajectory, and not measured.
        r.on_tick(2, 0.08, &[car(1, 0.6, 0.0), car(2, 0.0, 5.0)], &[1]);
        r.on_tick(3, 0.12, &[car(1, 0.6, 0.0), car(2, 0.0, 5.0)], &[1]);
        let report = r.finish("lockstep", "simulated", true, 0.0);
        let e = report.max_tracking_error.expect("measured");
        assert!((e.distance - 0.1).abs() < 1e-12, "{e:?}");
        assert_eq!(report.dead_agents, [1]);
    }

    #[test]
    fn path_length_and_goal_times_are_accumulated() {
        let mut r = recorder();
        r.on_tick(0, 0.0, &[car(1, 0.0, 0.0), car(2, 0.0, 5.0)], &[]);
        r.on_tick(1, 0.04, &[car(1, 3.0, 4.0), car(2, 0.0, 5.0)], &[]);
        let mut e = AgentEvent {
            agent: 1,
            kind: EventKind::GoalReached as u32,
            ..Default::default()
        };
        e.header.sim_time = 0.04;
        r.on_event(&e);
        let report = r.finish("lockstep", "simulated", true, 1.0);
        assert_eq!(report.agents[0].path_length, 5.0);
        assert_eq!(report.agents[0].time_to_goal, Some(0.04));
        assert!(!report.agents[1].reached_goal);
        assert_eq!(report.summary.makespan, None);
        assert_eq!(report.summary.agents_at_goal, 1);
    }

    #[test]
    fn times_in_the_report_are_to_the_nanosecond() {
        let dt = 0.04;
        let noisy = 303.0 * dt;
        assert_ne!(noisy, 12.12, "the case this guards against");
        let mut r = recorder();
        r.on_tick(303, noisy, &[car(1, 0.0, 0.0), car(2, 0.0, 5.0)], &[]);
        for (agent, tick) in [(1, 303u64), (2, 170)] {
            let mut e = AgentEvent {
                agent,
                kind: EventKind::GoalReached as u32,
                ..Default::default()
            };
            e.header.tick = tick;
            e.header.sim_time = tick as f64 * dt;
            r.on_event(&e);
        }
        let report = r.finish("lockstep", "simulated", true, 1.0);
        assert_eq!(report.sim_time, 12.12);
        let first = report.events.iter().find(|e| e.agent == 1).expect("listed");
        assert_eq!(first.time, 12.12);
        assert_eq!(report.agents[0].time_to_goal, Some(12.12));
        assert_eq!(report.agents[1].time_to_goal, Some(6.8));
        // 12.12 + 6.8 is 18.919999999999998 in floating point.
        assert_eq!(report.summary.sum_of_travel_times, Some(18.92));
        assert_eq!(report.min_separation.expect("measured").time, 12.12);
        // Nothing past a million seconds is touched.
        assert_eq!(clean_time(1e300), 1e300);
        assert_eq!(clean_time(0.123_456_789_4), 0.123_456_789);
    }

    #[test]
    fn each_agent_is_named_by_how_it_moves() {
        let report = recorder().finish("lockstep", "simulated", true, 1.0);
        assert_eq!(
            (report.agents[0].mode, report.agents[1].mode),
            ("planner", "planner")
        );
        let s = scenarios::load_named("formation_open").expect("built-in");
        let f = s.formation.clone().expect("a formation");
        let report = Recorder::new(&s).finish("lockstep", "simulated", true, 1.0);
        for a in &report.agents {
            let want = if f.followers.contains(&a.id) {
                "follower"
            } else {
                "planner"
            };
            assert_eq!(a.mode, want, "agent {}", a.id);
        }
        let s = scenarios::load_named("one_route").expect("built-in");
        let report = Recorder::new(&s).finish("lockstep", "simulated", true, 1.0);
        assert_eq!(report.agents[0].mode, "route");
    }
}
