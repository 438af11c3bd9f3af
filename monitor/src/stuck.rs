//! Stuck spells: stretches of a run in which a planning car stood still short of its goal, with
//! no plan that takes it anywhere, while no other car came toward it. A car waiting for another
//! to pass is not stuck (the other comes toward it or its plan goes on after the wait); two cars
//! frozen at each other's margin are, for as long as the freeze lasts. Computed from the ticks
//! the truth and the trajectories carry, so identical runs give identical spells.

use std::collections::BTreeMap;

/// A car that stays within this (m) of where the spell began stands still.
pub const STILL_RADIUS: f64 = 0.1;

/// A plan that ends within this (m) of the car takes it nowhere (the agent's own test for a
/// stuck car uses the same radius).
pub const NOWHERE_RADIUS: f64 = 0.5;

/// Other cars farther than this (m, rear axle to rear axle) do not count as coming toward it.
pub const NEAR: f64 = 15.0;

/// A spell at least this long (s) makes the car count as stuck in the summary.
pub const STUCK_SPELL: f64 = 10.0;

/// What a car did at one tick, as the spells need it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Simulated time, s.
    pub t: f64,
    /// Rear-axle position, m.
    pub at: [f64; 2],
    /// Where the trajectory it had published by this tick ends, if any.
    pub plan_end: Option<[f64; 2]>,
    /// It had reached its goal by this tick.
    pub home: bool,
}

/// The longest stuck spell (s) of the car driven as `own` (by tick), among the others' positions
/// by tick (`others`); 0 when it never was.
pub fn longest_spell(own: &BTreeMap<u64, Sample>, others: &[&BTreeMap<u64, [f64; 2]>]) -> f64 {
    let mut longest: f64 = 0.0;
    // The spell's start: tick time and position.
    let mut spell: Option<(f64, [f64; 2])> = None;
    let mut previous: Option<(u64, [f64; 2])> = None;
    for (&tick, s) in own {
        let nowhere = s.plan_end.is_some_and(|e| dist(e, s.at) < NOWHERE_RADIUS);
        let approached = previous.is_some_and(|(k, was)| {
            others.iter().any(|o| match (o.get(&k), o.get(&tick)) {
                (Some(&a), Some(&b)) => dist(b, s.at) < NEAR && dist(b, s.at) < dist(a, was) - 1e-3,
                _ => false,
            })
        });
        let still = spell.is_none_or(|(_, from)| dist(from, s.at) < STILL_RADIUS);
        if s.home || !nowhere || approached || !still {
            spell = None;
        }
        if !s.home && nowhere && !approached {
            let (from, _) = *spell.get_or_insert((s.t, s.at));
            longest = longest.max(s.t - from);
        }
        previous = Some((tick, s.at));
    }
    longest
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn standing(ticks: u64, plan_end: [f64; 2]) -> BTreeMap<u64, Sample> {
        (0..ticks)
            .map(|k| {
                let s = Sample {
                    t: 0.04 * k as f64,
                    at: [0.0, 0.0],
                    plan_end: Some(plan_end),
                    home: false,
                };
                (k, s)
            })
            .collect()
    }

    #[test]
    fn a_car_standing_with_a_plan_that_goes_nowhere_is_stuck_for_as_long_as_it_stands() {
        let own = standing(501, [0.2, 0.0]);
        let far: BTreeMap<u64, [f64; 2]> = (0..501).map(|k| (k, [3.0, 0.0])).collect();
        assert!((longest_spell(&own, &[&far]) - 20.0).abs() < 1e-9);
    }

    #[test]
    fn waiting_with_a_plan_that_goes_on_is_not_stuck() {
        let own = standing(501, [30.0, 0.0]);
        assert_eq!(longest_spell(&own, &[]), 0.0);
    }

    #[test]
    fn a_car_coming_toward_it_ends_the_spell() {
        let own = standing(501, [0.0, 0.0]);
        // Another car drives toward it from 14 m for the first 100 ticks, then parks.
        let other: BTreeMap<u64, [f64; 2]> = (0..501)
            .map(|k| (k, [14.0 - 0.04 * k.min(100) as f64, 0.0]))
            .collect();
        let spell = longest_spell(&own, &[&other]);
        // From tick 101, the first it did not come closer, to tick 500.
        assert!((spell - 0.04 * 399.0).abs() < 1e-9, "{spell}");
    }

    #[test]
    fn a_car_that_moves_or_is_home_is_not_stuck() {
        let mut own = standing(501, [0.0, 0.0]);
        for (k, s) in own.iter_mut() {
            s.at = [0.05 * *k as f64, 0.0];
            s.plan_end = Some(s.at);
        }
        assert!(longest_spell(&own, &[]) < 0.1);
        let mut home = standing(501, [0.0, 0.0]);
        home.values_mut().for_each(|s| s.home = true);
        assert_eq!(longest_spell(&home, &[]), 0.0);
    }
}
