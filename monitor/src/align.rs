//! Robot states brought to common instants (`--source states`).
//!
//! Each robot's driver stamps its states with its own `sim_time` and publishes them when it
//! likes: one robot after another, at different phases, some late. The checks compare cars *at
//! the same time*, so pairing each robot's newest state would compare a car with where another
//! was up to a control period earlier (at 4 m/s and 25 Hz, 16 cm of separation or tracking
//! error that is not there, moving from robot to robot with the order of publication).
//!
//! [`Aligner`] keeps a short history of each robot's states, ordered by `sim_time`, and gives the
//! instants of the control grid (`k * control period`) one at a time, each only once every robot
//! it waits for has a state at or past it, with every robot's pose there: its state at that time
//! if it has one, else the interpolation between the two states around it (position, speed and
//! steering linearly, heading the short way round the circle). The result does not depend on the
//! order or phase in which the states arrived, only on their stamps.
//!
//! It waits for every robot heard from within the robot timeout whose newest state is active; a
//! robot that has left (its last state has no `ACTIVE` flag) or went quiet holds nothing back,
//! and is kept at its newest pose, and one settled at its goal (or dead) that stopped publishing
//! holds the others back for [`PARKED_QUIET`] only. A robot not heard from yet is waited for
//! during one timeout from the first state of any robot (drivers start their robots one after
//! another), then no longer (it may never come). An instant every robot was silent through (no
//! two of its states around it within [`MAX_FILL`] periods) is skipped rather than invented, and
//! the grid resumes at the next state. When the run ends with every car settled,
//! [`Aligner::flush`] gives the instants still held back, with the settled cars where they
//! stopped.

use ipc_types::{Header, RobotState, StateFlags};
use std::collections::{BTreeMap, VecDeque};
use std::time::{Duration, Instant};

/// Two stamps this close (s) are the same instant: float noise of `tick * dt` computed in
/// different ways, far below anything a car moves in.
pub const SAME_INSTANT: f64 = 1e-6;

/// An instant at which every robot's two states around it are further apart than this many
/// control periods (every robot silent through it) is skipped, not invented.
pub const MAX_FILL: u64 = 4;

/// The latest `sim_time` a state may carry, s (about 32 years): past it no run is that long, and
/// grid indices would lose their exactness.
pub const LATEST_STAMP: f64 = 1e9;

/// Wall-clock quiet after which a settled robot (at its goal, or dead) is no longer waited for:
/// a parked car's driver may stop publishing without a last inactive state (and a settled robot
/// is never declared dead for it), which would hold every other car's checks back for the whole
/// robot timeout. A dozen control periods at 25 Hz.
pub const PARKED_QUIET: Duration = Duration::from_millis(500);

/// States kept per robot at most (a robot far ahead of one being waited for): 40 s at 25 Hz. The
/// oldest go first.
const MAX_HISTORY: usize = 1000;

/// The cars at one instant of the control grid.
#[derive(Debug, Clone, PartialEq)]
pub struct AlignedTick {
    /// The grid index: `time / control period`.
    pub tick: u64,
    /// `tick * control period`, s.
    pub time: f64,
    /// Every robot with a state at or before `time`, by id, brought to `time`; its header has
    /// this tick and time.
    pub states: Vec<RobotState>,
}

#[derive(Debug, Default)]
struct History {
    /// By `sim_time`, no two at the same instant.
    states: VecDeque<RobotState>,
    /// When the newest arrived (wall clock).
    heard: Option<Instant>,
}

impl History {
    fn newest(&self) -> Option<&RobotState> {
        self.states.back()
    }

    fn insert(&mut self, s: RobotState) {
        let t = s.header.sim_time;
        let i = self
            .states
            .partition_point(|o| o.header.sim_time < t - SAME_INSTANT);
        match self.states.get(i) {
            // A state sent again (a driver repeating a tick until it is answered): the later copy.
            Some(o) if (o.header.sim_time - t).abs() <= SAME_INSTANT => self.states[i] = s,
            _ => self.states.insert(i, s),
        }
        if self.states.len() > MAX_HISTORY {
            self.states.pop_front();
        }
    }

    /// The state at `t`, interpolated between the two around it, or the newest one held when `t`
    /// is past it; `None` before its first.
    fn at(&self, t: f64) -> Option<RobotState> {
        let i = self
            .states
            .partition_point(|s| s.header.sim_time <= t + SAME_INSTANT);
        let a = self.states.get(i.checked_sub(1)?)?;
        match self.states.get(i) {
            Some(b) if (a.header.sim_time - t).abs() > SAME_INSTANT => Some(interpolate(a, b, t)),
            _ => Some(*a),
        }
    }

    /// Drops the states no instant from `t` on needs: all before the last one at or before `t`.
    fn prune(&mut self, t: f64) {
        while self
            .states
            .get(1)
            .is_some_and(|s| s.header.sim_time <= t + SAME_INSTANT)
        {
            self.states.pop_front();
        }
    }
}

/// The angle `a` to `b` the short way round, in (-pi, pi].
fn angle_diff(a: f64, b: f64) -> f64 {
    let d = (b - a).rem_euclid(std::f64::consts::TAU);
    if d > std::f64::consts::PI {
        d - std::f64::consts::TAU
    } else {
        d
    }
}

/// `a` and `b` (with `a` before `b`) brought to `t` between them; the flags are `a`'s (the state
/// in force until `b`).
fn interpolate(a: &RobotState, b: &RobotState, t: f64) -> RobotState {
    let span = b.header.sim_time - a.header.sim_time;
    let f = ((t - a.header.sim_time) / span).clamp(0.0, 1.0);
    let lerp = |p: f64, q: f64| p + f * (q - p);
    RobotState {
        x: lerp(a.x, b.x),
        y: lerp(a.y, b.y),
        // From `a`'s heading the short way to `b`'s (3.1 to -3.1 turns 0.08, not -6.2), so in
        // `a`'s convention, wrapped or not.
        theta: a.theta + f * angle_diff(a.theta, b.theta),
        v: lerp(a.v, b.v),
        delta: lerp(a.delta, b.delta),
        ..*a
    }
}

/// Brings asynchronous robot states to common instants; see the module docs.
#[derive(Debug)]
pub struct Aligner {
    dt: f64,
    timeout: Duration,
    robots: BTreeMap<u32, History>,
    /// When the first state of any robot arrived (wall clock).
    first_heard: Option<Instant>,
    /// The next instant to give, once started.
    next: Option<u64>,
}

impl Aligner {
    /// An aligner for robots `ids` on the grid of `control_period` seconds; a robot heard from
    /// last `timeout` ago is no longer waited for.
    pub fn new(control_period: f64, timeout: Duration, ids: &[u32]) -> Self {
        Self {
            dt: control_period,
            timeout,
            robots: ids.iter().map(|&id| (id, History::default())).collect(),
            first_heard: None,
            next: None,
        }
    }

    /// The grid index of the first instant at or after `t`.
    fn grid_from(&self, t: f64) -> u64 {
        ((t - SAME_INSTANT) / self.dt).ceil().max(0.0) as u64
    }

    fn time_of(&self, k: u64) -> f64 {
        k as f64 * self.dt
    }

    /// Takes a (validated) state that arrived at `now`. A state stamped before the run's start
    /// (negative `sim_time`) or past [`LATEST_STAMP`] has no instant on the grid and is refused
    /// (`false`).
    pub fn push(&mut self, s: RobotState, now: Instant) -> bool {
        if !(-SAME_INSTANT..=LATEST_STAMP).contains(&s.header.sim_time) {
            return false;
        }
        let h = self.robots.entry(s.id).or_default();
        h.insert(s);
        h.heard = Some(now);
        self.first_heard.get_or_insert(now);
        true
    }

    /// Every robot heard from and quiet since for at least the timeout, with how long.
    pub fn quiet(&self, now: Instant) -> Vec<(u32, Duration)> {
        self.robots
            .iter()
            .filter_map(|(&id, h)| {
                let q = now.saturating_duration_since(h.heard?);
                (q >= self.timeout).then_some((id, q))
            })
            .collect()
    }

    /// Whether the instants wait for this robot: heard within the timeout, and active; or not
    /// heard yet, within the timeout of the first robot heard.
    fn waited_for(&self, h: &History, now: Instant) -> bool {
        let recent = |at: Option<Instant>| {
            at.is_some_and(|at| now.saturating_duration_since(at) < self.timeout)
        };
        match h.newest() {
            Some(s) => recent(h.heard) && s.flags & StateFlags::ACTIVE != 0,
            None => recent(self.first_heard),
        }
    }

    /// Whether some robot has a state at `t` or two around it at most [`MAX_FILL`] periods
    /// apart: an instant of observed motion, not a gap every robot was silent through.
    fn observed(&self, t: f64) -> bool {
        self.robots.values().any(|h| {
            let i = h
                .states
                .partition_point(|s| s.header.sim_time <= t + SAME_INSTANT);
            let Some(a) = i.checked_sub(1).and_then(|i| h.states.get(i)) else {
                return false;
            };
            (a.header.sim_time - t).abs() <= SAME_INSTANT
                || h.states.get(i).is_some_and(|b| {
                    b.header.sim_time - a.header.sim_time
                        <= MAX_FILL as f64 * self.dt + SAME_INSTANT
                })
        })
    }

    /// The next instant, if every robot waited for has reached it (at `now`, wall clock); call it
    /// until `None` after each batch of states. A robot for which `settled` is true (at its goal,
    /// or dead) that has been quiet for [`PARKED_QUIET`] is not waited for: it is parked, and
    /// where it stopped is where it is.
    pub fn next_tick(
        &mut self,
        now: Instant,
        settled: &dyn Fn(u32) -> bool,
    ) -> Option<AlignedTick> {
        let parked: Vec<u32> = self
            .robots
            .iter()
            .filter(|(&id, h)| {
                settled(id)
                    && h.heard
                        .is_some_and(|at| now.saturating_duration_since(at) >= PARKED_QUIET)
            })
            .map(|(&id, _)| id)
            .collect();
        self.next_instant(now, &|id| parked.contains(&id))
    }

    /// At the run's end: the instants still held back by robots for which `settled` is true (a
    /// car parked at its goal that went quiet without a last inactive state, say), as far as
    /// the others reached, with those kept at their newest pose.
    pub fn flush(&mut self, now: Instant, settled: &dyn Fn(u32) -> bool) -> Vec<AlignedTick> {
        std::iter::from_fn(|| self.next_instant(now, settled)).collect()
    }

    /// The next instant, waiting as of `now` for every robot waited for but those `held`.
    fn next_instant(&mut self, now: Instant, held: &dyn Fn(u32) -> bool) -> Option<AlignedTick> {
        let mut k = match self.next {
            Some(k) => k,
            None => {
                let first = self
                    .robots
                    .values()
                    .filter_map(|h| h.states.front())
                    .map(|s| s.header.sim_time)
                    .reduce(f64::min)?;
                self.grid_from(first)
            }
        };
        let t = loop {
            let t = self.time_of(k);
            let reached = |h: &History| {
                h.newest()
                    .is_some_and(|s| s.header.sim_time >= t - SAME_INSTANT)
            };
            if !self.robots.values().any(reached)
                || self
                    .robots
                    .iter()
                    .any(|(&id, h)| self.waited_for(h, now) && !held(id) && !reached(h))
            {
                return None;
            }
            if self.observed(t) {
                break t;
            }
            // Every robot silent around it: resume at the first state after it.
            let resume = self
                .robots
                .values()
                .filter_map(|h| {
                    h.states
                        .iter()
                        .find(|s| s.header.sim_time > t + SAME_INSTANT)
                })
                .map(|s| s.header.sim_time)
                .reduce(f64::min)?;
            k = self.grid_from(resume).max(k + 1);
        };
        let header = Header {
            tick: k,
            sim_time: t,
            ..Header::default()
        };
        let states = self
            .robots
            .values()
            .filter_map(|h| h.at(t))
            .map(|s| RobotState {
                header: Header {
                    sender: s.header.sender,
                    ..header
                },
                ..s
            })
            .collect();
        for h in self.robots.values_mut() {
            h.prune(t);
        }
        self.next = Some(k + 1);
        Some(AlignedTick {
            tick: k,
            time: t,
            states,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check::CarPose;
    use crate::report::{Recorder, Report};
    use ipc_types::TrajectoryPoint;
    use std::f64::consts::PI;

    const DT: f64 = 0.04;
    /// Robot 2's stamps lag the grid by this much (s): its driver ticks on its own phase.
    const PHASE: f64 = 0.013;
    const TICKS: u64 = 200;

    fn scenario() -> scenarios::Scenario {
        scenarios::load_str(
            r#"
name = "align"
seed = 1
duration = 20.0
[world]
bounds = [-20.0, -40.0, 60.0, 40.0]
[[agent]]
id = 1
start = { x = 0.0, y = 0.0, theta = 0.0 }
goal = { x = 50.0, y = 0.0 }
[[agent]]
id = 2
start = { x = 30.0, y = 0.0, theta = 0.0 }
goal = { x = 30.0, y = -30.0 }
"#,
            "align",
        )
        .expect("valid")
    }

    /// The true motion: car 1 east along y = 0 at 4 m/s, weaving 3 cm off the straight line it
    /// publishes; car 2 at 4 m/s counter-clockwise round a circle of radius 10 (its heading
    /// crosses +-pi near t = 1.07 s), through the crossing point (20, 0) at `5 + delay`, exactly
    /// along the circle it publishes. `[x, y, theta, v]`.
    fn truth(id: u32, t: f64, delay: f64) -> [f64; 4] {
        if id == 1 {
            let y = 0.03 * (2.0 * t).sin();
            let theta = (0.06 * (2.0 * t).cos()).atan2(4.0);
            [4.0 * t, y, theta, 4.0]
        } else {
            let phi = PI + 0.4 * (t - 5.0 - delay);
            let theta = (phi + PI / 2.0 + PI).rem_euclid(2.0 * PI) - PI;
            [30.0 + 10.0 * phi.cos(), 10.0 * phi.sin(), theta, 4.0]
        }
    }

    /// What car `id` publishes as its trajectory: its straight line (car 1) or circle (car 2),
    /// at its own stamps.
    fn published(id: u32, delay: f64) -> Vec<TrajectoryPoint> {
        (0..=TICKS + 1)
            .map(|k| {
                let t = stamp(id, k);
                let [x, y, theta, v] = truth(id, t, delay);
                let y = if id == 1 { 0.0 } else { y };
                TrajectoryPoint { t, x, y, theta, v }
            })
            .collect()
    }

    fn stamp(id: u32, k: u64) -> f64 {
        k as f64 * DT + if id == 2 { PHASE } else { 0.0 }
    }

    fn state(id: u32, k: u64, delay: f64) -> RobotState {
        let t = stamp(id, k);
        let [x, y, theta, v] = truth(id, t, delay);
        RobotState {
            header: Header {
                sim_time: t,
                tick: k,
                sender: id,
                ..Header::default()
            },
            id,
            flags: StateFlags::ACTIVE,
            x,
            y,
            theta,
            v,
            delta: 0.0,
        }
    }

    fn recorder(delay: f64) -> Recorder {
        let mut r = Recorder::new(&scenario());
        for id in [1, 2] {
            r.on_trajectory(id, 0, &published(id, delay));
        }
        r
    }

    /// The figures of the cars' true poses at every instant of the grid.
    fn true_report(delay: f64) -> Report {
        let mut r = recorder(delay);
        for k in 0..=TICKS {
            let t = k as f64 * DT;
            let cars: Vec<CarPose> = [1, 2]
                .iter()
                .map(|&id| {
                    let [x, y, theta, v] = truth(id, t, delay);
                    CarPose {
                        id,
                        x,
                        y,
                        theta,
                        v,
                        active: true,
                    }
                })
                .collect();
            r.on_tick(k, t, &cars, &[]);
        }
        r.finish("realtime", "external", true, 0.0)
    }

    /// The figures of an aligner fed `order`, asked for instants after every state.
    fn aligned_report(order: &[RobotState], delay: f64) -> Report {
        let now = Instant::now();
        let mut a = Aligner::new(DT, Duration::from_secs(10), &[1, 2]);
        let mut r = recorder(delay);
        for s in order {
            assert!(a.push(*s, now));
            while let Some(f) = a.next_tick(now, &|_| false) {
                let cars: Vec<CarPose> = f.states.iter().map(CarPose::from).collect();
                r.on_tick(f.tick, f.time, &cars, &[]);
            }
        }
        r.finish("realtime", "external", true, 0.0)
    }

    /// What the monitor did before: at each newer tick, each robot's newest state.
    fn newest_state_report(order: &[RobotState], delay: f64) -> Report {
        let mut r = recorder(delay);
        let mut newest: BTreeMap<u32, RobotState> = BTreeMap::new();
        let mut last: Option<u64> = None;
        for s in order {
            newest.insert(s.id, *s);
            if last.is_none_or(|l| s.header.tick > l) {
                last = Some(s.header.tick);
                let cars: Vec<CarPose> = newest.values().map(CarPose::from).collect();
                r.on_tick(s.header.tick, s.header.sim_time, &cars, &[]);
            }
        }
        r.finish("realtime", "external", true, 0.0)
    }

    /// Three deliveries of the same states: robot 1 then 2 at each tick, 2 then 1, and
    /// shuffled over windows of two ticks (a robot's own states stay in order, as one driver's
    /// would).
    fn deliveries(delay: f64) -> Vec<(&'static str, Vec<RobotState>)> {
        let one_then_two: Vec<RobotState> = (0..=TICKS)
            .flat_map(|k| [state(1, k, delay), state(2, k, delay)])
            .collect();
        let two_then_one: Vec<RobotState> = (0..=TICKS)
            .flat_map(|k| [state(2, k, delay), state(1, k, delay)])
            .collect();
        let mut shuffled = Vec::new();
        let mut seed: u64 = 12345;
        let mut next = [0u64, 0u64];
        while next.iter().any(|&k| k <= TICKS) {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let mut pick = ((seed >> 33) % 2) as usize;
            // Never more than two ticks apart, and each robot to its end.
            if next[pick] > TICKS || next[pick] > next[1 - pick] + 1 {
                pick = 1 - pick;
            }
            shuffled.push(state(pick as u32 + 1, next[pick], delay));
            next[pick] += 1;
        }
        vec![
            ("1 then 2", one_then_two),
            ("2 then 1", two_then_one),
            ("shuffled", shuffled),
        ]
    }

    fn collisions(r: &Report) -> Vec<(u64, u32, crate::check::Other)> {
        r.collisions
            .iter()
            .map(|c| (c.tick, c.agent, c.other))
            .collect()
    }

    /// Tracking errors per agent, and the run's minimum separation.
    fn figures(r: &Report) -> (Vec<Option<f64>>, f64) {
        (
            r.agents.iter().map(|a| a.max_tracking_error).collect(),
            r.min_separation.as_ref().expect("two cars").distance,
        )
    }

    #[test]
    fn robots_publishing_in_any_order_and_phase_give_the_same_figures_as_the_truth() {
        // Car 2 through the crossing at 5 s (a collision with car 1) and 1.4 s later (a near
        // miss).
        for delay in [0.0, 1.4] {
            let truth = true_report(delay);
            let (true_tracking, true_separation) = figures(&truth);
            let mut seen = None;
            for (name, order) in deliveries(delay) {
                let report = aligned_report(&order, delay);
                let (tracking, separation) = figures(&report);
                // Not one instant dropped or counted twice: 0 .. TICKS, robot 2 joining at 1.
                assert_eq!(
                    (report.first_tick, report.ticks),
                    (Some(0), TICKS + 1),
                    "{name}"
                );
                for (got, want) in tracking.iter().zip(&true_tracking) {
                    let (got, want) = (got.expect("measured"), want.expect("measured"));
                    assert!(
                        (got - want).abs() < 1e-3,
                        "{name}: tracking {got} vs {want}"
                    );
                }
                assert!(
                    (separation - true_separation).abs() < 1e-3,
                    "{name}: separation {separation} vs {true_separation}"
                );
                assert_eq!(collisions(&report), collisions(&truth), "{name}");
                eprintln!("delay {delay}, {name}: aligned tracking {tracking:?} separation {separation}; truth {true_tracking:?} {true_separation}; collisions {:?}", collisions(&report));
                // Whatever the order, the same figures to the bit.
                let these = (tracking, separation, collisions(&report));
                match &seen {
                    None => seen = Some(these),
                    Some(first) => assert_eq!(&these, first, "{name}"),
                }
            }
            if delay == 0.0 {
                assert_eq!(collisions(&truth).len(), 1, "the case has a collision");
            } else {
                assert!(truth.collisions.is_empty() && true_separation > 0.1);
            }
            // What pairing the newest states gave: a car measured where it was up to a period
            // earlier (27 ms of car 2, 108 mm, when car 1 comes first; 53 ms of car 1, 212 mm,
            // the other way round): errors that are not there, moving with the order.
            let [first, second] = [0, 1].map(|i| {
                let (_, order) = &deliveries(delay)[i];
                let tracking = figures(&newest_state_report(order, delay)).0;
                tracking
                    .iter()
                    .map(|e| e.expect("measured"))
                    .collect::<Vec<_>>()
            });
            eprintln!("delay {delay}: newest states, tracking per agent: {first:?} (1 then 2), {second:?} (2 then 1); truth {true_tracking:?}");
            let worst = |e: &[f64]| e.iter().copied().fold(0.0, f64::max);
            let true_worst = worst(&true_tracking.iter().map(|e| e.unwrap()).collect::<Vec<_>>());
            assert!(
                worst(&first) > true_worst + 0.05 && worst(&second) > true_worst + 0.05,
                "newest states: {first:?} and {second:?}"
            );
            assert!(
                (first[0] - second[0]).abs() > 0.05 && (first[1] - second[1]).abs() > 0.05,
                "newest states: {first:?} and {second:?}"
            );
        }
    }

    #[test]
    fn a_quiet_robot_holds_the_instants_back_until_its_timeout_and_a_departed_one_not_at_all() {
        let timeout = Duration::from_secs(10);
        let t0 = Instant::now();
        let mut a = Aligner::new(DT, timeout, &[1, 2]);
        for k in 0..=10 {
            a.push(state(1, k, 0.0), t0);
            a.push(state(2, k, 0.0), t0);
        }
        for k in 11..=20 {
            a.push(state(1, k, 0.0), t0);
        }
        let given = |a: &mut Aligner, now| {
            std::iter::from_fn(|| a.next_tick(now, &|_| false))
                .map(|f| f.tick)
                .collect::<Vec<_>>()
        };
        assert_eq!(given(&mut a, t0), (0..=10).collect::<Vec<_>>());
        // Robot 2 quiet for 9 s: still waited for.
        assert!(given(&mut a, t0 + Duration::from_secs(9)).is_empty());
        assert!(a.quiet(t0 + Duration::from_secs(9)).is_empty());
        let late = t0 + timeout;
        assert_eq!(a.quiet(late).len(), 2, "both quiet by then");
        // Past it nobody is waited for: the instants robot 1 reached, robot 2 held where it was.
        let frames: Vec<AlignedTick> =
            std::iter::from_fn(|| a.next_tick(late, &|_| false)).collect();
        assert_eq!(
            frames.iter().map(|f| f.tick).collect::<Vec<_>>(),
            (11..=20).collect::<Vec<_>>()
        );
        let held = state(2, 10, 0.0);
        let two = frames[9].states.iter().find(|s| s.id == 2).expect("held");
        assert_eq!((two.x, two.y, two.header.tick), (held.x, held.y, 20));

        // A car that left (its last state not active) is not waited for.
        let mut a = Aligner::new(DT, timeout, &[1, 2]);
        for k in 0..=5 {
            a.push(state(1, k, 0.0), t0);
            let mut s = state(2, k, 0.0);
            if k == 5 {
                s.flags = 0;
            }
            a.push(s, t0);
        }
        for k in 6..=8 {
            a.push(state(1, k, 0.0), t0);
        }
        assert_eq!(given(&mut a, t0), (0..=8).collect::<Vec<_>>());
    }

    #[test]
    fn a_quiet_robot_at_its_goal_holds_the_others_back_briefly_and_not_at_the_end() {
        let t0 = Instant::now();
        let mut a = Aligner::new(DT, Duration::from_secs(10), &[1, 2]);
        // Robot 1 parks at tick 10 and says nothing more (no last inactive state); robot 2 drives
        // on and arrives at tick 20: the run is over before robot 1 counts as quiet.
        for k in 0..=20 {
            if k <= 10 {
                a.push(state(1, k, 0.0), t0);
            }
            a.push(state(2, k, 0.0), t0);
        }
        let held: Vec<u64> = std::iter::from_fn(|| a.next_tick(t0, &|_| false))
            .map(|f| f.tick)
            .collect();
        assert_eq!(held, (0..=10).collect::<Vec<_>>());
        // Robot 1 at its goal: waited for while it has been quiet for less than PARKED_QUIET,
        // not after.
        let soon = t0 + PARKED_QUIET / 2;
        assert!(a.next_tick(soon, &|id| id == 1).is_none());
        let later = t0 + PARKED_QUIET;
        assert_eq!(
            a.next_tick(later, &|id| id == 2),
            None,
            "robot 2 is not the parked one"
        );
        let mut b = Aligner::new(DT, Duration::from_secs(10), &[1, 2]);
        for k in 0..=20 {
            if k <= 10 {
                b.push(state(1, k, 0.0), t0);
            }
            b.push(state(2, k, 0.0), later);
        }
        let parked: Vec<u64> = std::iter::from_fn(|| b.next_tick(later, &|id| id == 1))
            .map(|f| f.tick)
            .collect();
        assert_eq!(parked, (0..=20).collect::<Vec<_>>());
        // Nothing while robot 1 is not settled.
        assert!(a.flush(t0, &|_| false).is_empty());
        let rest = a.flush(t0, &|id| id == 1);
        // Robot 2's last state is at tick 20 + its phase: instant 20 is its last one.
        assert_eq!(
            rest.iter().map(|f| f.tick).collect::<Vec<_>>(),
            (11..=20).collect::<Vec<_>>()
        );
        let parked = state(1, 10, 0.0);
        for f in &rest {
            let one = f.states.iter().find(|s| s.id == 1).expect("kept");
            assert_eq!((one.x, one.y), (parked.x, parked.y));
        }
        assert!(a.flush(t0, &|_| true).is_empty());
    }

    #[test]
    fn jittered_and_repeated_stamps_give_every_instant_once() {
        let t0 = Instant::now();
        let mut a = Aligner::new(DT, Duration::from_secs(10), &[1, 2]);
        let mut ticks = Vec::new();
        let mut seed: u64 = 7;
        for k in 0..=100u64 {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            // Up to 0.45 of a period early or late.
            let jitter = (((seed >> 33) % 1000) as f64 / 1000.0 - 0.5) * 0.9 * DT;
            let mut s = state(1, k, 0.0);
            s.header.sim_time = (k as f64 * DT + jitter).max(0.0);
            a.push(s, t0);
            // Sent twice, as a driver repeating an unanswered tick does.
            a.push(s, t0);
            a.push(state(2, k, 0.0), t0);
            ticks.extend(std::iter::from_fn(|| a.next_tick(t0, &|_| false)).map(|f| f.tick));
        }
        // The last instant waits for the state after it.
        let want: Vec<u64> = (0..100).collect();
        assert_eq!(&ticks[..ticks.len().min(100)], &want[..]);
        assert!(ticks.len() <= 101, "{ticks:?}");
    }

    #[test]
    fn a_silence_of_a_few_periods_is_interpolated_and_a_longer_one_skipped() {
        let t0 = Instant::now();
        let mut a = Aligner::new(DT, Duration::from_secs(10), &[1, 2]);
        let push = |a: &mut Aligner, k| {
            a.push(state(1, k, 0.0), t0);
            a.push(state(2, k, 0.0), t0);
        };
        for k in 0..=10 {
            push(&mut a, k);
        }
        // Three ticks lost, then twenty.
        for k in 14..=20 {
            push(&mut a, k);
        }
        for k in 41..=45 {
            push(&mut a, k);
        }
        let ticks: Vec<u64> = std::iter::from_fn(|| a.next_tick(t0, &|_| false))
            .map(|f| f.tick)
            .collect();
        let want: Vec<u64> = (0..=20).chain(41..=45).collect();
        assert_eq!(ticks, want);
    }

    #[test]
    fn headings_are_interpolated_the_short_way_round() {
        let mut a = state(1, 0, 0.0);
        let mut b = state(1, 1, 0.0);
        (a.theta, b.theta) = (3.1, -3.1);
        let mid = interpolate(&a, &b, DT / 2.0);
        assert!(
            (mid.theta - (3.1 + (2.0 * PI - 6.2) / 2.0)).abs() < 1e-12,
            "{}",
            mid.theta
        );
        assert!((mid.x - (a.x + b.x) / 2.0).abs() < 1e-12);
    }

    #[test]
    fn a_state_stamped_before_the_start_or_beyond_any_run_is_refused() {
        let mut a = Aligner::new(DT, Duration::from_secs(10), &[1, 2]);
        let mut s = state(1, 0, 0.0);
        for t in [-1.0, 1e300] {
            s.header.sim_time = t;
            assert!(!a.push(s, Instant::now()));
        }
        assert!(a.next_tick(Instant::now(), &|_| false).is_none());
        s.header.sim_time = 0.0;
        assert!(a.push(s, Instant::now()));
    }
}
