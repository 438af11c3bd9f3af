//! The emergency-stop decision (SPEC 6) from constructed states, and the coordinator's rules.

use super::*;
use crate::planner::{Knowledge, KnowledgeChecker, StateValidityChecker};
use ipc_types::Header;

/// A pose of one's own far from everyone (the full safety distance applies).
const FAR_AWAY: [f64; 3] = [90.0, 90.0, 0.0];

fn car() -> VehicleParams {
    VehicleParams {
        length: 4.0,
        width: 2.0,
        rear_overhang: 1.0,
        max_decel: 5.0,
        ..VehicleParams::default()
    }
}

/// A car at `(x, y)` heading `theta` at constant speed `v` for `secs`, points every 0.04 s
/// from `t0`, then at rest (the trajectory ends at rest, as committed ones do).
fn straight(x: f64, y: f64, theta: f64, v: f64, t0: f64, secs: f64) -> Motion {
    let n = (secs / SAFETY_STEP).round() as usize;
    let (s, c) = theta.sin_cos();
    let mut pts: Vec<TrajectoryPoint> = (0..=n)
        .map(|k| {
            let tau = k as f64 * SAFETY_STEP;
            TrajectoryPoint {
                t: t0 + tau,
                x: x + v * tau * c,
                y: y + v * tau * s,
                theta,
                v,
            }
        })
        .collect();
    let last = *pts.last().expect("points");
    pts.push(TrajectoryPoint {
        t: last.t + SAFETY_STEP,
        v: 0.0,
        ..last
    });
    Motion::new(pts, &car()).expect("finite")
}

fn lag_of(v: &VehicleParams) -> f64 {
    lag(v, SAFETY_STEP)
}

#[test]
fn braking_stops_where_the_kinematics_say_and_never_past_the_path_end() {
    let v = car();
    let m = straight(0.0, 0.0, 0.0, 4.0, 0.0, 10.0);
    let stop = m.braking(0.0, v.max_decel, 0.2).end();
    // 0.2 s at 4 m/s, then 4^2 / (2 * 5) = 1.6 m.
    assert!((stop.x - 2.4).abs() < 1e-9, "{stop:?}");
    assert_eq!(stop.v, 0.0);
    assert!((stop.t - (0.2 + 0.8)).abs() < 1e-9);
    let short = straight(0.0, 0.0, 0.0, 4.0, 0.0, 0.2);
    let stop = short.braking(0.0, v.max_decel, 0.2).end();
    assert!(stop.x <= 0.8 + 1e-9, "{stop:?}");
    let resting = straight(3.0, 1.0, 0.5, 0.0, 0.0, 1.0);
    let stop = resting.braking(0.0, v.max_decel, 0.2);
    assert_eq!(stop.points().len(), 1);
    assert_eq!((stop.end().x, stop.end().y), (3.0, 1.0));
}

/// Each branch of SPEC 6 for the higher-priority agent, from constructed states: the lower
/// agent brakes fully from its state; the higher one continues, stops too, or both stop.
#[test]
fn the_emergency_stop_decision_takes_every_branch_of_spec_6() {
    let v = car();
    let lag = lag_of(&v);
    struct Case {
        name: &'static str,
        lower: Motion,
        higher: Motion,
        expect: &'static str,
    }
    let cases = [
        Case {
            // The lower car crosses the higher one's lane far ahead, and stops before it.
            name: "continue: the lower car stops short of the higher one's path",
            lower: straight(20.0, -12.0, std::f64::consts::FRAC_PI_2, 3.0, 0.0, 8.0),
            higher: straight(0.0, 0.0, 0.0, 3.0, 0.0, 8.0),
            expect: "continue",
        },
        Case {
            // Head-on in one lane, rear axles 13 m apart (bumpers 7 m): each brakes in about
            // 1 m, so the higher car going on for the 2 s horizon would reach the stopped
            // lower one, but its own emergency stop leaves about 5 m.
            name: "stops too: head-on, both stop in time",
            lower: straight(13.0, 0.0, std::f64::consts::PI, 3.0, 0.0, 8.0),
            higher: straight(0.0, 0.0, 0.0, 3.0, 0.0, 8.0),
            expect: "stops_too",
        },
        Case {
            // Head-on, rear axles 9 m apart (bumpers 3 m) at 4 m/s each: each needs about
            // 1.8 m to stop, so even both stopping ends in contact.
            name: "both stop and warn: head-on, too close",
            lower: straight(9.0, 0.0, std::f64::consts::PI, 4.0, 0.0, 8.0),
            higher: straight(0.0, 0.0, 0.0, 4.0, 0.0, 8.0),
            expect: "both_stop",
        },
        Case {
            // The higher car is already past the lower one's stop position.
            name: "continue: the higher car has already passed",
            lower: straight(-8.0, -6.0, std::f64::consts::FRAC_PI_2, 2.0, 0.0, 8.0),
            higher: straight(0.0, 0.0, 0.0, 4.0, 0.0, 8.0),
            expect: "continue",
        },
    ];
    for c in &cases {
        let lower_stop = c.lower.braking(0.0, v.max_decel, lag);
        let higher_stop = c.higher.braking(0.0, v.max_decel, lag);
        let d = emergency_decision(&lower_stop, &c.higher, &higher_stop, 0.0, 50, 2.0);
        let got = match d {
            StopDecision::Continue => "continue",
            StopDecision::StopsToo => "stops_too",
            StopDecision::BothStop { .. } => "both_stop",
        };
        assert_eq!(got, c.expect, "{}: {d:?}", c.name);
        if let StopDecision::BothStop {
            separation,
            in_steps,
        } = d
        {
            assert!((0.0..2.0).contains(&separation), "{}: {separation}", c.name);
            assert!(in_steps <= 50);
        }
    }
}

fn scenario(agents: &[(u32, u32, bool)]) -> Scenario {
    let mut text = String::from(
        "name = \"coord\"\nseed = 1\nduration = 60.0\non_goal = \"park\"\n\
         [world]\nbounds = [-100.0, -100.0, 100.0, 100.0]\n",
    );
    for (i, (id, priority, scripted)) in agents.iter().enumerate() {
        let y = 20.0 * i as f64 - 40.0;
        text.push_str(&format!(
            "[[agent]]\nid = {id}\npriority = {priority}\nstart = {{ x = -80.0, y = {y}, theta = 0.0 }}\n\
             goal = {{ x = 80.0, y = {y} }}\n"
        ));
        if *scripted {
            text.push_str(&format!("route = [[80.0, {y}]]\n"));
        }
    }
    scenarios::load_str(&text, "coord.toml").expect("valid")
}

fn published(agent: u32, priority: u32, flags: u32, tick: u64, m: &Motion) -> Trajectory {
    let mut t = Trajectory {
        header: Header {
            tick,
            sim_time: m.points()[0].t,
            ..Header::default()
        },
        agent,
        priority,
        flags,
        length: 4.0,
        width: 2.0,
        rear_overhang: 1.0,
        ..Trajectory::default()
    };
    t.set_points(m.points());
    t
}

#[test]
fn a_lower_priority_agent_plans_around_higher_and_scripted_ones_only() {
    let s = scenario(&[(1, 1, false), (2, 2, false), (3, 3, false), (4, 4, true)]);
    let bounds = s.world.bounds;
    let mut c = Coordinator::new(&s, 2).expect("agent 2");
    let m = straight(0.0, 0.0, 0.0, 3.0, 0.0, 4.0);
    c.hear(&published(1, 1, 0, 0, &m));
    c.hear(&published(3, 3, 0, 0, &m));
    c.hear(&published(4, 4, Trajectory::SCRIPTED, 0, &m));
    let mut k = Knowledge::new(bounds);
    assert!(c.refresh(0.1, FAR_AWAY, &mut k).is_empty());
    assert_eq!(k.other_ids().collect::<Vec<_>>(), vec![1, 4]);
    // The lower one enters the knowledge while it makes an emergency stop, and leaves after.
    c.hear(&published(3, 3, Trajectory::EMERGENCY, 1, &m));
    c.refresh(0.1, FAR_AWAY, &mut k);
    assert_eq!(k.other_ids().collect::<Vec<_>>(), vec![1, 3, 4]);
    c.hear(&published(3, 3, 0, 2, &m));
    c.refresh(0.1, FAR_AWAY, &mut k);
    assert_eq!(k.other_ids().collect::<Vec<_>>(), vec![1, 4]);
    // An older trajectory than the one kept is ignored.
    c.hear(&published(3, 3, Trajectory::EMERGENCY, 1, &m));
    c.refresh(0.1, FAR_AWAY, &mut k);
    assert_eq!(k.other_ids().collect::<Vec<_>>(), vec![1, 4]);
}

#[test]
fn a_stale_agent_becomes_a_standing_obstacle_and_is_reported_once() {
    let s = scenario(&[(1, 1, false), (2, 2, false)]);
    let mut c = Coordinator::new(&s, 1).expect("agent 1");
    let m = straight(0.0, 0.0, 0.0, 3.0, 0.0, 4.0);
    c.hear(&published(2, 2, 0, 0, &m));
    let mut k = Knowledge::new(s.world.bounds);
    assert!(c.refresh(0.4, FAR_AWAY, &mut k).is_empty());
    assert_eq!(
        k.other_ids().count(),
        0,
        "a lower-priority agent is not planned around"
    );
    let notes = c.refresh(0.6, FAR_AWAY, &mut k);
    assert_eq!(notes.len(), 1);
    let Note::Stale { other, age } = notes[0];
    assert_eq!(other, 2);
    assert!((age - 0.6).abs() < 1e-9);
    assert!(c.refresh(0.7, FAR_AWAY, &mut k).is_empty(), "reported once");
    assert_eq!(k.other_ids().collect::<Vec<_>>(), vec![2]);
    // Standing where braking after the watchdog leaves it: 3 m/s for the watchdog and a
    // control tick (0.72 m), then 0.9 m of braking, so its front is at 4.6 m; not where its old
    // trajectory goes on to (12 m).
    let own = straight(4.0, 0.0, 0.0, 0.0, 0.7, 3.0);
    let a = c.assess(&own, 0.7);
    let stop = a.stop.expect("it stands in the way");
    assert_eq!((stop.other, stop.reason), (2, StopReason::StaleAgent));
    let far = straight(9.0, 0.0, 0.0, 0.0, 0.7, 3.0);
    assert_eq!(c.assess(&far, 0.7).stop, None);
    // A new trajectory makes it fresh again.
    c.hear(&published(
        2,
        2,
        0,
        30,
        &straight(0.0, 0.0, 0.0, 3.0, 1.2, 4.0),
    ));
    assert!(c.refresh(1.3, FAR_AWAY, &mut k).is_empty());
    assert_eq!(k.other_ids().count(), 0);
}

#[test]
fn conflicts_raise_flags_outside_the_inner_step_and_stop_the_lower_agent_inside_it() {
    let s = scenario(&[(1, 1, false), (2, 2, false)]);
    let mut lower = Coordinator::new(&s, 2).expect("agent 2");
    let mut higher = Coordinator::new(&s, 1).expect("agent 1");
    // Agent 1 heads east along y = 0; agent 2 heads west towards it in the same lane.
    let one = straight(0.0, 0.0, 0.0, 3.0, 0.0, 8.0);
    let far = straight(20.0, 0.0, std::f64::consts::PI, 3.0, 0.0, 8.0);
    lower.hear(&published(1, 1, 0, 0, &one));
    higher.hear(&published(2, 2, 0, 0, &far));
    // 20 m apart closing at 6 m/s: they come within 2 m (plus 4 m of car) in about 2.3 s,
    // outside the 2 s outer step.
    assert_eq!(lower.assess(&far, 0.0), Assessment::default());
    let mid = straight(15.0, 0.0, std::f64::consts::PI, 3.0, 0.0, 8.0);
    let a = lower.assess(&mid, 0.0);
    assert_eq!((a.flags, a.stop), (Flags::Outer, None));
    let near = straight(8.0, 0.0, std::f64::consts::PI, 3.0, 0.0, 8.0);
    let a = lower.assess(&near, 0.0);
    assert_eq!(a.flags, Flags::Inner);
    let stop = a.stop.expect("inner conflict stops the lower agent");
    assert_eq!((stop.other, stop.reason), (1, StopReason::InnerConflict));
    assert!(stop.conflict_in <= 20.0 * SAFETY_STEP);
    // The higher one, seeing the near lower car, stops too or both stop with a warning.
    higher.hear(&published(2, 2, 0, 1, &near));
    let a = higher.assess(&one, 0.0);
    assert_eq!(a.flags, Flags::HigherInner);
    let stop = a.stop.expect("too close to go on");
    assert_eq!(stop.other, 2);
    assert_eq!(stop.reason, StopReason::BothStop);
    assert_eq!(a.warnings.len(), 1);
    assert!(a.warnings[0].separation < 2.0);
}

#[test]
fn scripted_agents_outrank_even_a_higher_priority_planner() {
    let s = scenario(&[(1, 1, false), (2, 2, true)]);
    let mut c = Coordinator::new(&s, 1).expect("agent 1");
    let route = straight(8.0, 0.0, std::f64::consts::PI, 3.0, 0.0, 8.0);
    c.hear(&published(2, 2, Trajectory::SCRIPTED, 0, &route));
    let mut k = Knowledge::new(s.world.bounds);
    c.refresh(0.0, FAR_AWAY, &mut k);
    assert_eq!(k.other_ids().collect::<Vec<_>>(), vec![2]);
    let own = straight(0.0, 0.0, 0.0, 3.0, 0.0, 8.0);
    let stop = c.assess(&own, 0.0).stop.expect("it must give way");
    assert_eq!(stop.reason, StopReason::InnerConflict);
}

#[test]
fn cars_already_inside_the_safety_distance_may_drive_apart_but_not_closer() {
    assert_eq!(residual_margin(2.0, 3.0), 2.0);
    assert!((residual_margin(2.0, 1.2) - 1.0).abs() < 1e-12);
    assert_eq!(residual_margin(2.0, 0.1), MIN_MARGIN);
    let s = scenario(&[(1, 1, false), (2, 2, false)]);
    let mut c = Coordinator::new(&s, 2).expect("agent 2");
    // Agent 1 (2 m wide as published) stands at the origin; agent 2 (1.6 m wide) stopped 3 m
    // to its left: 1.2 m apart, inside the 2 m safety distance.
    c.hear(&published(
        1,
        1,
        0,
        0,
        &straight(0.0, 0.0, 0.0, 0.0, 0.0, 4.0),
    ));
    let mut k = Knowledge::new(s.world.bounds);
    c.refresh(0.1, [0.0, 3.0, 0.0], &mut k);
    let checker = KnowledgeChecker::new(&k, Footprint::new(&VehicleParams::default()));
    assert!(checker.pose_valid(0.0, 3.0, 0.0, 0.2), "where it stands");
    assert!(checker.pose_valid(0.0, 4.0, 0.0, 0.2), "further away");
    assert!(!checker.pose_valid(0.0, 2.7, 0.0, 0.2), "closer");
    // Far away the full distance holds again.
    c.refresh(0.1, FAR_AWAY, &mut k);
    let checker = KnowledgeChecker::new(&k, Footprint::new(&VehicleParams::default()));
    assert!(!checker.pose_valid(0.0, 3.0, 0.0, 0.2));
    // The check of a plan (own footprint 2 m wide here: 1 m apart) agrees: standing or
    // driving away is no conflict, driving closer is.
    let stay = straight(0.0, 3.0, 0.0, 0.0, 0.1, 3.0);
    assert_eq!(c.assess(&stay, 0.1).stop, None);
    let away = straight(0.0, 3.0, std::f64::consts::FRAC_PI_2, 1.0, 0.1, 3.0);
    assert_eq!(c.assess(&away, 0.1).stop, None);
    let closer = straight(0.0, 3.0, -std::f64::consts::FRAC_PI_2, 1.0, 0.1, 3.0);
    let stop = c
        .assess(&closer, 0.1)
        .stop
        .expect("closing in is a conflict");
    assert_eq!((stop.other, stop.reason), (1, StopReason::InnerConflict));
}

#[test]
fn after_stopping_for_a_lower_priority_agent_it_plans_around_it_until_they_part() {
    let s = scenario(&[(1, 1, false), (2, 2, false)]);
    let mut c = Coordinator::new(&s, 1).expect("agent 1");
    c.hear(&published(
        2,
        2,
        0,
        0,
        &straight(0.0, 0.0, 0.0, 0.0, 0.0, 4.0),
    ));
    let mut k = Knowledge::new(s.world.bounds);
    let me = [0.0, 5.0, 0.0];
    c.refresh(0.1, me, &mut k);
    assert_eq!(
        k.other_ids().count(),
        0,
        "a lower-priority agent is not planned around"
    );
    // Stopping for an inner conflict with it (as the higher one) puts it in the knowledge...
    for (reason, planned_around) in [
        (StopReason::InnerConflict, false),
        (StopReason::StopsToo, true),
    ] {
        c.stopped_for(&StopCall {
            other: 2,
            reason,
            conflict_in: 0.2,
        });
        c.refresh(0.1, me, &mut k);
        assert_eq!(k.other_ids().count() == 1, planned_around, "{reason:?}");
    }
    // ...and it stays there while they are near each other, then leaves.
    c.refresh(0.2, [0.0, 9.0, 0.0], &mut k);
    assert_eq!(k.other_ids().collect::<Vec<_>>(), vec![2]);
    c.refresh(0.3, [0.0, 30.0, 0.0], &mut k);
    assert_eq!(k.other_ids().count(), 0);
}

#[test]
fn after_a_stop_without_a_plan_it_plans_around_the_braking_lower_agents_that_blocked_it() {
    let s = scenario(&[(1, 1, false), (2, 2, false), (3, 3, false)]);
    let mut c = Coordinator::new(&s, 1).expect("agent 1");
    // Both lower-priority agents brake to a stand: agent 2 on the line agent 1 was driving
    // (9 m ahead, reached in about 5 s, beyond the outer horizon), agent 3 beside it, 6 m off
    // the line (both within the release distance).
    let standing = |x: f64, y: f64| straight(x, y, 0.0, 0.0, 0.0, 8.0);
    c.hear(&published(
        2,
        2,
        Trajectory::EMERGENCY,
        0,
        &standing(9.0, 0.0),
    ));
    c.hear(&published(
        3,
        3,
        Trajectory::EMERGENCY,
        0,
        &standing(9.0, 6.0),
    ));
    let mut k = Knowledge::new(s.world.bounds);
    let me = [0.0, 0.0, 0.0];
    c.refresh(0.0, me, &mut k);
    assert_eq!(k.other_ids().collect::<Vec<_>>(), vec![2, 3]);
    let held = straight(0.0, 0.0, 0.0, 1.0, 0.0, 8.0);
    // Stopping from speed, it records nothing; from a crawl, the one in the way.
    c.stopped_without_plan(&held, 0.0, 1.0);
    assert!(c.stopped_for.is_empty());
    c.stopped_without_plan(&held, 0.0, 0.1);
    // Their next plans are normal ones: the one in the way stays planned around, the other not.
    c.hear(&published(2, 2, 0, 1, &standing(9.0, 0.0)));
    c.hear(&published(3, 3, 0, 1, &standing(9.0, 6.0)));
    c.refresh(0.1, me, &mut k);
    assert_eq!(k.other_ids().collect::<Vec<_>>(), vec![2]);
    // Until they part.
    c.refresh(0.2, [0.0, 40.0, 0.0], &mut k);
    assert_eq!(k.other_ids().count(), 0);
    // A higher-priority agent is planned around anyway: nothing is recorded for it.
    let mut lower = Coordinator::new(&s, 2).expect("agent 2");
    lower.hear(&published(
        1,
        1,
        Trajectory::EMERGENCY,
        0,
        &standing(9.0, 0.0),
    ));
    lower.stopped_without_plan(&held, 0.0, 0.1);
    assert!(lower.stopped_for.is_empty());
}

#[test]
fn a_stop_without_a_plan_warns_the_cars_that_braking_cannot_keep_away() {
    use std::f64::consts::PI;
    let s = scenario(&[(1, 1, false), (2, 2, false), (3, 3, true)]);
    let mut c = Coordinator::new(&s, 1).expect("agent 1");
    // Agent 1 brakes from 4 m/s eastwards: it stands 1.76 m on, its front at x = 4.76.
    let own = straight(0.0, 0.0, 0.0, 4.0, 0.0, 8.0).braking(0.0, car().max_decel, lag_of(&car()));
    // A planning car 16 m away head-on stops 1.76 m on too: 6.5 m between fronts.
    c.hear(&published(
        2,
        2,
        0,
        0,
        &straight(16.0, 0.0, PI, 4.0, 0.0, 8.0),
    ));
    // A scripted car in the next lane, same distance: it drives on.
    c.hear(&published(
        3,
        3,
        Trajectory::SCRIPTED,
        0,
        &straight(16.0, 1.0, PI, 4.0, 0.0, 8.0),
    ));
    let w = c.stop_warnings(&own, 0.0);
    assert_eq!(w.iter().map(|w| w.other).collect::<Vec<_>>(), vec![3]);
    // In 2 s (the outer step) it drives 8 m: its front 0.24 m short of agent 1's, a lane over.
    assert!(w[0].separation < 2.0, "{w:?}");
    assert!((w[0].conflict_in - 2.0).abs() < 1e-9, "{w:?}");
    // The planning car 9 m away: even both braking, their fronts meet.
    c.hear(&published(
        2,
        2,
        0,
        1,
        &straight(9.0, 0.0, PI, 4.0, 0.0, 8.0),
    ));
    let w = c.stop_warnings(&own, 0.0);
    assert_eq!(w.iter().map(|w| w.other).collect::<Vec<_>>(), vec![2, 3]);
    assert!(w[0].separation < 0.5, "{w:?}");
}

/// Agent 1's own motion (the scenario's default car) from `(0, y)` heading east: sideways by
/// `dy` over 0.1 s, then standing for 3 s.
fn sidestep(y: f64, dy: f64, t0: f64) -> Motion {
    let pts = (0..=77)
        .map(|k| {
            let tau = k as f64 * SAFETY_STEP;
            TrajectoryPoint {
                t: t0 + tau,
                x: 0.0,
                y: y + dy * (tau / 0.1).min(1.0),
                theta: 0.0,
                v: 0.0,
            }
        })
        .collect();
    Motion::new(pts, &VehicleParams::default()).expect("finite")
}

#[test]
fn a_car_inside_the_safety_distance_cannot_close_in_a_little_every_cycle() {
    let s = scenario(&[(1, 1, false), (2, 2, false)]);
    let mut c = Coordinator::new(&s, 1).expect("agent 1");
    let standing = straight(0.0, 0.0, 0.0, 0.0, 0.0, 30.0);
    c.hear(&published(2, 2, 0, 0, &standing));
    let theirs = Footprint::new(&car()).at(0.0, 0.0, 0.0);
    let gap = |y: f64| {
        Footprint::new(&VehicleParams::default())
            .at(0.0, y, 0.0)
            .distance(&theirs)
    };
    let mut k = Knowledge::new(s.world.bounds);
    // Agent 1 is 1.9 m from the lower-priority car standing there, inside the 2 m safety
    // distance; each cycle it would creep 0.1 m closer, less than the 0.2 m slack.
    let mut y = 3.7;
    assert!((gap(y) - 1.9).abs() < 1e-9);
    let mut stopped = None;
    for cycle in 0..15 {
        let t = 0.1 * cycle as f64;
        c.refresh(t, [0.0, y, 0.0], &mut k);
        if let Some(stop) = c.assess(&sidestep(y, -0.1, t), t).stop {
            stopped = Some((cycle, stop));
            break;
        }
        y -= 0.1;
    }
    let (cycle, stop) = stopped.expect("closing in cycle by cycle is stopped");
    assert_eq!(stop.other, 2);
    // The margin held from the first cycle is 1.7 m: one step to 1.8 m is allowed, the next
    // (to 1.7 m) is not, and the gap never went under 1.7 m.
    assert_eq!(cycle, 1, "{stop:?}");
    assert!(gap(y) > 1.7, "{}", gap(y));
    // Standing or stepping away is still fine.
    assert_eq!(c.assess(&sidestep(y, 0.0, 0.1), 0.1).stop, None);
    assert_eq!(c.assess(&sidestep(y, 0.5, 0.1), 0.1).stop, None);
    // Brought closer some other way (braking short, say), the pair gets a new residue, so
    // neither stands there for ever.
    let y = 2.8;
    c.refresh(0.2, [0.0, y, 0.0], &mut k);
    assert_eq!(c.assess(&sidestep(y, 0.0, 0.2), 0.2).stop, None);
    assert_eq!(c.assess(&sidestep(y, 0.5, 0.2), 0.2).stop, None);
    assert!(c.assess(&sidestep(y, -0.3, 0.2), 0.2).stop.is_some());
    // Apart by the safety distance, the held margin (0.8 m) is let go: coming inside again at
    // 1.8 m holds 1.6 m, not the 0.8 m of before.
    c.refresh(0.3, [0.0, 4.0, 0.0], &mut k);
    c.refresh(0.4, [0.0, 3.6, 0.0], &mut k);
    assert_eq!(c.assess(&sidestep(3.6, -0.15, 0.4), 0.4).stop, None);
    assert!(c.assess(&sidestep(3.6, -0.5, 0.4), 0.4).stop.is_some());
}

/// Two cars standing 2.1 m apart, just outside the safety distance: a stuck car lowers its
/// margin to the other, by the slack each time it is still stuck, toward a higher-priority
/// planner only after waiting; never toward a car that moves; and the margin goes once the
/// pair has parted.
#[test]
fn a_stuck_car_lowers_its_margin_to_a_standing_one_just_outside_the_safety_distance() {
    let s = scenario(&[(1, 1, false), (2, 2, false)]);
    // Agent 1 (4 m by 2 m as published, 1 m of it behind the rear axle) stands at the origin;
    // agent 2 (the default 1.6 m wide car) stands with its side 2.1 m from agent 1's.
    let me = [0.0, 3.9, 0.0];
    let standing = straight(0.0, 0.0, 0.0, 0.0, 0.0, 4.0);
    let mut lower = Coordinator::new(&s, 2).expect("agent 2");
    lower.hear(&published(1, 1, 0, 0, &standing));
    for episodes in 1..=OUTRANKED_EPISODES {
        assert!(
            lower.unstick(0.1, me, episodes).is_empty(),
            "waits for agent 1"
        );
    }
    let lowered = lower.unstick(0.1, me, OUTRANKED_EPISODES + 1);
    assert_eq!(lowered.len(), 1);
    assert_eq!(lowered[0].0, 1);
    assert!((lowered[0].1 - 1.9).abs() < 1e-9, "{lowered:?}");
    let again = lower.unstick(0.1, me, OUTRANKED_EPISODES + 2);
    assert!((again[0].1 - 1.7).abs() < 1e-9, "{again:?}");
    // The planner now keeps 1.7 m from agent 1, not 2 m.
    let mut k = Knowledge::new(s.world.bounds);
    lower.refresh(0.1, me, &mut k);
    let checker = KnowledgeChecker::new(&k, Footprint::new(&VehicleParams::default()));
    assert!(checker.pose_valid(0.0, 3.6, 0.0, 0.2), "1.8 m from agent 1");
    assert!(
        !checker.pose_valid(0.0, 3.4, 0.0, 0.2),
        "1.6 m from agent 1"
    );
    // Parted by more than the slack beyond the safety distance: the full distance again.
    lower.refresh(0.1, FAR_AWAY, &mut k);
    lower.refresh(0.1, me, &mut k);
    let checker = KnowledgeChecker::new(&k, Footprint::new(&VehicleParams::default()));
    assert!(!checker.pose_valid(0.0, 3.6, 0.0, 0.2));

    // The higher-priority car does not wait; toward a moving car nobody lowers anything.
    let mut higher = Coordinator::new(&s, 1).expect("agent 1");
    higher.hear(&published(
        2,
        2,
        0,
        0,
        &straight(0.0, 3.9, 0.0, 0.0, 0.0, 4.0),
    ));
    assert_eq!(higher.unstick(0.1, [0.0, 0.0, 0.0], 1).len(), 1);
    let mut beside_a_mover = Coordinator::new(&s, 1).expect("agent 1");
    let driving = straight(0.0, 3.9, 0.0, 2.0, 0.0, 4.0);
    beside_a_mover.hear(&published(2, 2, 0, 0, &driving));
    assert!(beside_a_mover.unstick(0.1, [0.0, 0.0, 0.0], 20).is_empty());
    // Nor toward one further off than the slack beyond the safety distance.
    let mut far = Coordinator::new(&s, 1).expect("agent 1");
    far.hear(&published(
        2,
        2,
        0,
        0,
        &straight(0.0, 4.3, 0.0, 0.0, 0.0, 4.0),
    ));
    assert!(far.unstick(0.1, [0.0, 0.0, 0.0], 20).is_empty());
}
