//! Random multi-agent scenarios (`fleet generate`): N planning agents whose paths cross, M disc
//! obstacles between them, from a seed.
//!
//! Starts lie on a circle about the world's centre, spread evenly with a random twist, each car
//! facing the centre; each goal lies across the circle (the opposite point turned by up to
//! ±0.5 rad) and a little inside it, so every path crosses the middle and no goal sits on a
//! start. Obstacles are discs in the inner part, kept clear of every start and goal and far
//! enough from each other that a car fits between any two. The text is loaded and validated
//! before it is returned, so a generated scenario is always a valid one.

use crate::{load_str, ScenarioError};
use rand::rngs::ChaCha12Rng;
use rand::{RngExt, SeedableRng};
use std::f64::consts::{PI, TAU};
use std::fmt::Write;

/// Smallest distance (m) between two neighbouring starts on the circle.
const START_SPACING: f64 = 9.0;

/// Clearance (m) of an obstacle's edge from every start and goal.
const OBSTACLE_CLEARANCE: f64 = 6.0;

/// Gap (m) between two obstacles' edges: a car (1.6 m wide) with room to spare either side.
const OBSTACLE_GAP: f64 = 5.0;

/// Placement attempts per obstacle.
const TRIES: usize = 2000;

/// What to generate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GenerateOptions {
    /// Agents, 1 to 64.
    pub agents: u32,
    /// Disc obstacles, up to 256.
    pub obstacles: u32,
    /// The seed (also the scenario's seed).
    pub seed: u64,
    /// World side, m; `None`: large enough for the agents' starts to be [`START_SPACING`] apart.
    pub size: Option<f64>,
    /// The run's duration, s; `None`: long enough to drive across at a third of the top speed,
    /// with room for waiting.
    pub duration: Option<f64>,
}

/// Why a scenario could not be generated.
#[derive(Debug, thiserror::Error)]
pub enum GenerateError {
    /// A count or size out of range.
    #[error("{0}")]
    Options(String),
    /// The obstacles do not fit.
    #[error(
        "only {placed} of {wanted} obstacles fit in a {size} m world with {agents} agents \
         (try fewer obstacles or a larger --size)"
    )]
    Crowded {
        /// Placed.
        placed: u32,
        /// Asked for.
        wanted: u32,
        /// World side, m.
        size: f64,
        /// Agents.
        agents: u32,
    },
    /// The generated text did not validate (a bug in the generator).
    #[error("the generated scenario does not validate: {0}")]
    Invalid(#[from] ScenarioError),
}

/// The default world side for `agents` agents, m.
pub fn default_size(agents: u32) -> f64 {
    let radius = (agents as f64 * START_SPACING / TAU).max(30.0);
    (2.0 * radius / 0.8).ceil()
}

/// The largest world side `--size` takes, m.
pub const MAX_SIZE: f64 = 10_000.0;

/// A random scenario as TOML text (already validated).
pub fn generate(o: &GenerateOptions) -> Result<String, GenerateError> {
    if !(1..=64).contains(&o.agents) {
        return Err(GenerateError::Options(format!(
            "--agents must be 1 to 64, got {}",
            o.agents
        )));
    }
    if o.obstacles as usize > crate::MAX_OBSTACLES {
        return Err(GenerateError::Options(format!(
            "--obstacles must be at most {}, got {}",
            crate::MAX_OBSTACLES,
            o.obstacles
        )));
    }
    let size = o.size.unwrap_or_else(|| default_size(o.agents));
    if !(size.is_finite() && size > 0.0) {
        return Err(GenerateError::Options(format!(
            "--size must be a positive number of metres, got {size}"
        )));
    }
    if size > MAX_SIZE {
        return Err(GenerateError::Options(format!(
            "--size must be at most {MAX_SIZE} m (the duration grows with it: a run across a \
             larger world takes hours), got {size}"
        )));
    }
    if let Some(d) = o.duration.filter(|d| !(d.is_finite() && *d > 0.0)) {
        return Err(GenerateError::Options(format!(
            "the duration must be a positive number of seconds, got {d}"
        )));
    }
    let radius = 0.4 * size;
    if TAU * radius / (o.agents as f64) < START_SPACING {
        // The smallest size that spaces the starts, rounded up to a decimetre.
        let least = (START_SPACING * o.agents as f64 / (TAU * 0.4) * 10.0).ceil() / 10.0;
        return Err(GenerateError::Options(format!(
            "--size {size} is too small for {} agents: starts on a circle of {radius:.1} m \
             would be closer than {START_SPACING} m (at least {least} m; the default is {} m)",
            o.agents,
            default_size(o.agents)
        )));
    }
    let mut rng = ChaCha12Rng::seed_from_u64(o.seed);
    let half = size / 2.0;
    let twist = rng.random::<f64>() * TAU;
    let mut starts = Vec::new();
    let mut goals = Vec::new();
    for i in 0..o.agents {
        let a = twist + TAU * i as f64 / o.agents as f64;
        let start = [radius * a.cos(), radius * a.sin()];
        let g = a + PI + (rng.random::<f64>() - 0.5);
        let goal = [0.85 * radius * g.cos(), 0.85 * radius * g.sin()];
        starts.push((start, vehicle::wrap_angle(a + PI)));
        goals.push(goal);
    }
    // Goals of neighbours may land close together; pull a crowded one back to its mirror point.
    for i in 0..goals.len() {
        let crowded = (0..i).any(|j| dist(goals[i], goals[j]) < START_SPACING);
        if crowded {
            let (s, _) = starts[i];
            goals[i] = [-0.85 * s[0], -0.85 * s[1]];
        }
    }
    let keep_clear: Vec<[f64; 2]> = starts
        .iter()
        .map(|(s, _)| *s)
        .chain(goals.clone())
        .collect();
    let mut discs: Vec<([f64; 2], f64)> = Vec::new();
    let mut tries = 0;
    while (discs.len() as u32) < o.obstacles && tries < TRIES * o.obstacles as usize {
        tries += 1;
        let r = 1.0 + 1.5 * rng.random::<f64>();
        let rho = 0.9 * radius * rng.random::<f64>().sqrt();
        let phi = TAU * rng.random::<f64>();
        let c = [rho * phi.cos(), rho * phi.sin()];
        let clear = keep_clear
            .iter()
            .all(|p| dist(*p, c) >= r + OBSTACLE_CLEARANCE)
            && discs
                .iter()
                .all(|(d, dr)| dist(*d, c) >= r + dr + OBSTACLE_GAP);
        if clear {
            discs.push((c, r));
        }
    }
    if (discs.len() as u32) < o.obstacles {
        return Err(GenerateError::Crowded {
            placed: discs.len() as u32,
            wanted: o.obstacles,
            size,
            agents: o.agents,
        });
    }
    let mut t = String::new();
    let _ = writeln!(
        t,
        "# Generated by `fleet generate --agents {} --obstacles {} --seed {} --size {size}`:\n\
         # starts on a circle facing its centre, goals across it, so every path crosses the\n\
         # middle; disc obstacles between. Priorities are the ids.\n",
        o.agents, o.obstacles, o.seed
    );
    let _ = writeln!(
        t,
        "name = \"generated-{}-{}-{}\"\nseed = {}\nduration = {:?}\non_goal = \"leave\"\n",
        o.agents,
        o.obstacles,
        o.seed,
        o.seed,
        // Time to drive across at a third of the top speed, with room for waiting.
        o.duration.unwrap_or((60.0 + 3.0 * size).round())
    );
    let _ = writeln!(
        t,
        "[world]\nbounds = [{}, {}, {}, {}]\n",
        -half, -half, half, half
    );
    for (i, ((s, theta), g)) in starts.iter().zip(&goals).enumerate() {
        let _ = writeln!(
            t,
            "[[agent]]\nid = {}\nstart = {{ x = {:.3}, y = {:.3}, theta = {:.6} }}\n\
             goal = {{ x = {:.3}, y = {:.3} }}\n",
            i + 1,
            s[0],
            s[1],
            theta,
            g[0],
            g[1]
        );
    }
    for (c, r) in &discs {
        let _ = writeln!(
            t,
            "[[obstacle]]\nshape = \"circle\"\ncenter = [{:.3}, {:.3}]\nradius = {:.3}\n",
            c[0], c[1], r
        );
    }
    load_str(&t, &format!("generated (seed {})", o.seed))?;
    Ok(t)
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn generated_scenarios_validate_and_depend_only_on_the_seed() {
        for agents in [1, 2, 8, 16, 32, 64] {
            for seed in 0..5 {
                let o = GenerateOptions {
                    agents,
                    obstacles: 10,
                    seed,
                    size: None,
                    duration: None,
                };
                let text = generate(&o).expect("generates");
                let s = load_str(&text, "gen").expect("valid");
                assert_eq!(s.agents.len(), agents as usize);
                assert_eq!(s.obstacles.len(), 10);
                assert_eq!(s.seed, seed);
                assert_eq!(generate(&o).expect("again"), text, "same seed, same text");
                // Every path crosses near the middle: the goal is across from the start.
                for a in &s.agents {
                    let (sx, sy, gx, gy) = (a.start.x, a.start.y, a.goal.x, a.goal.y);
                    assert!(sx * gx + sy * gy < 0.0, "agent {} goal is across", a.id);
                }
            }
        }
        let other = generate(&GenerateOptions {
            agents: 8,
            obstacles: 10,
            seed: 99,
            size: None,
            duration: None,
        })
        .expect("generates");
        let first = generate(&GenerateOptions {
            agents: 8,
            obstacles: 10,
            seed: 0,
            size: None,
            duration: None,
        })
        .expect("generates");
        assert_ne!(other, first);
        // A duration given is the run's; the default is the drive across.
        let timed = generate(&GenerateOptions {
            agents: 8,
            obstacles: 10,
            seed: 0,
            size: None,
            duration: Some(20.25),
        })
        .expect("generates");
        assert_eq!(load_str(&timed, "gen").expect("valid").duration, 20.25);
        let size = default_size(8);
        let s = load_str(&first, "gen").expect("valid");
        assert_eq!(s.duration, (60.0 + 3.0 * size).round());
    }

    #[test]
    fn impossible_requests_are_refused_with_the_reason() {
        let o = |agents, obstacles, size| GenerateOptions {
            agents,
            obstacles,
            seed: 1,
            size,
            duration: None,
        };
        let e = generate(&o(0, 0, None)).expect_err("no agents");
        assert!(e.to_string().contains("--agents"), "{e}");
        let e = generate(&o(32, 0, Some(30.0))).expect_err("too small");
        assert!(e.to_string().contains("--size"), "{e}");
        // The least size it names is enough (and a decimetre less is not).
        let e = generate(&o(4, 0, Some(5.0))).expect_err("too small");
        assert!(e.to_string().contains("(at least 14.4 m;"), "{e}");
        assert!(generate(&o(4, 0, Some(14.4))).is_ok());
        assert!(generate(&o(4, 0, Some(14.3))).is_err());
        for bad in [-5.0, 0.0, f64::NAN] {
            let e = generate(&o(3, 0, Some(bad))).expect_err("not a size");
            assert!(e.to_string().contains("--size must be a positive"), "{e}");
        }
        // A world too large to drive across in a run (1e20 was written as an integer TOML
        // could not read back).
        for huge in [MAX_SIZE + 1.0, 1e20, 1e308] {
            let e = generate(&o(8, 0, Some(huge))).expect_err("too large");
            assert!(
                e.to_string().contains("--size must be at most 10000 m"),
                "{e}"
            );
        }
        assert!(generate(&o(8, 0, Some(MAX_SIZE))).is_ok());
        for bad in [-1.0, 0.0, f64::NAN, f64::INFINITY] {
            let e = generate(&GenerateOptions {
                duration: Some(bad),
                ..o(3, 0, None)
            })
            .expect_err("not a duration");
            assert!(e.to_string().contains("duration must be a positive"), "{e}");
        }
        let e = generate(&o(8, 200, None)).expect_err("crowded");
        assert!(e.to_string().contains("obstacles fit"), "{e}");
    }
}
