//! Stuck spells: stretches of a run in which a planning car stood short of its goal while every
//! other car near it stood too. A car waiting for another to pass is not stuck (the other moves
//! near it); cars frozen in a knot are, for as long as the knot lasts, whatever their plans say:
//! a car that publishes a plan every cycle and brakes before it has driven any of it (yielding
//! over and over) goes nowhere, as one with no plan does. Judged from the ticks the truth
//! carries, so identical runs give identical spells.

use std::collections::BTreeMap;

/// A car that stays within this (m) of where the spell began stands, and so does another car
/// that stays within it of where it was then. Wider than a standing car's jitter: cars that
/// start and brake again over and over creep by millimetres a try.
pub const STILL_RADIUS: f64 = 0.5;

/// Other cars farther than this (m, rear axle to rear axle) are not the traffic it waits for.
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
    /// It had reached its goal by this tick.
    pub home: bool,
}

/// The spell under way: where it began.
struct Spell {
    tick: u64,
    t: f64,
    at: [f64; 2],
}

/// The longest stuck spell (s) of the car driven as `own` (by tick), among the others' positions
/// by tick (`others`); 0 when it never was.
pub fn longest_spell(own: &BTreeMap<u64, Sample>, others: &[&BTreeMap<u64, [f64; 2]>]) -> f64 {
    let mut longest: f64 = 0.0;
    let mut spell: Option<Spell> = None;
    for (&tick, s) in own {
        if s.home {
            spell = None;
            continue;
        }
        let holds = spell.as_ref().is_some_and(|from| {
            dist(from.at, s.at) < STILL_RADIUS
                && others.iter().all(|o| match o.get(&tick) {
                    // Near it now, a car that was elsewhere when the spell began (or was not
                    // there at all) is traffic.
                    Some(&now) if dist(now, s.at) < NEAR => o
                        .get(&from.tick)
                        .is_some_and(|&then| dist(now, then) < STILL_RADIUS),
                    _ => true,
                })
        });
        if !holds {
            spell = Some(Spell {
                tick,
                t: s.t,
                at: s.at,
            });
        }
        if let Some(from) = &spell {
            longest = longest.max(s.t - from.t);
        }
    }
    longest
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT: f64 = 0.04;

    /// A car at `at(k)` for ticks `0..ticks`, never home.
    fn driven(ticks: u64, at: impl Fn(u64) -> [f64; 2]) -> BTreeMap<u64, Sample> {
        (0..ticks)
            .map(|k| {
                let s = Sample {
                    t: DT * k as f64,
                    at: at(k),
                    home: false,
                };
                (k, s)
            })
            .collect()
    }

    fn positions(ticks: u64, at: impl Fn(u64) -> [f64; 2]) -> BTreeMap<u64, [f64; 2]> {
        (0..ticks).map(|k| (k, at(k))).collect()
    }

    #[test]
    fn a_car_standing_among_standing_cars_is_stuck_for_as_long_as_it_stands() {
        let own = driven(501, |_| [0.0, 0.0]);
        let near = positions(501, |_| [3.0, 0.0]);
        assert!((longest_spell(&own, &[&near]) - 20.0).abs() < 1e-9);
        // Alone, too.
        assert!((longest_spell(&own, &[]) - 20.0).abs() < 1e-9);
    }

    #[test]
    fn cars_creeping_in_a_knot_are_stuck_whatever_they_publish() {
        // Three cars that start and brake again every few ticks, a third of a millimetre a
        // tick, for two minutes: a knot, though each publishes a plan that goes on every cycle.
        let creep = |x0: f64, dir: f64| move |k: u64| [x0 + dir * 3.5e-4 * k as f64, 0.0];
        let own = driven(3001, creep(0.0, -1.0));
        let (a, b) = (
            positions(3001, creep(6.0, -1.0)),
            positions(3001, creep(-6.0, 1.0)),
        );
        let spell = longest_spell(&own, &[&a, &b]);
        // It leaves the still radius after 0.5 / 3.5e-4 = 1429 ticks, and the others too.
        assert!((DT * 1428.0..=DT * 1430.0).contains(&spell), "{spell}");
        assert!(spell >= STUCK_SPELL);
    }

    #[test]
    fn waiting_while_a_car_passes_near_it_is_not_stuck() {
        let own = driven(501, |_| [0.0, 0.0]);
        // Another car drives by 5 m ahead at 1 m/s, across its path, the whole time.
        let passing = positions(501, |k| [5.0, -10.0 + DT * k as f64]);
        let spell = longest_spell(&own, &[&passing]);
        // It moves the still radius in 12.5 ticks: no spell outlasts that.
        assert!(spell <= DT * 13.0, "{spell}");
    }

    #[test]
    fn a_car_coming_toward_it_ends_the_spell() {
        let own = driven(501, |_| [0.0, 0.0]);
        // Another car drives toward it from 14 m for the first 100 ticks, then parks.
        let other = positions(501, |k| [14.0 - DT * k.min(100) as f64, 0.0]);
        let spell = longest_spell(&own, &[&other]);
        // The last spell began less than the still radius (13 ticks) before it parked.
        assert!(spell > DT * 400.0 && spell < DT * 413.0, "{spell}");
        // A car beyond the near radius is not traffic.
        let far = positions(501, |k| [40.0 - DT * k.min(100) as f64, 0.0]);
        assert!((longest_spell(&own, &[&far]) - 20.0).abs() < 1e-9);
    }

    #[test]
    fn a_car_that_moves_or_is_home_is_not_stuck() {
        let own = driven(501, |k| [0.05 * k as f64, 0.0]);
        assert!(longest_spell(&own, &[]) < 0.5);
        let mut home = driven(501, |_| [0.0, 0.0]);
        home.values_mut().for_each(|s| s.home = true);
        assert_eq!(longest_spell(&home, &[]), 0.0);
    }
}
