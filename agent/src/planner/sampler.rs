//! Where the tree grows toward: the Gaussian sampler of SPEC eq. 35, mixed with goal samples and
//! uniform samples over the bounds, and the agent's seeded random generator.
//!
//! ```text
//! s = (x0, y0) + r (cos t, sin t),   r = sigma_r |n_r| + r0,   t = sigma_t n_t + theta0
//! ```
//!
//! with `n_r, n_t` standard normal and `(x0, y0, theta0)` the root's pose: samples cluster ahead
//! of the car, a few metres out, where a car can actually go next. While the tree knows no path
//! to the goal (and no other agent constrains it: the planner decides, see `ClRrt::cycle_from`),
//! a `frontier_share` of these Gaussian samples centre instead on the tree's node nearest the
//! goal (its pose and heading, or the bearing to the goal when that is more than a right angle
//! off the heading; the rest, about the root, take the same rule, so a car facing a dead end
//! does not grow its tree into it): a car that drives on carries the Gaussian forward,
//! but one searching from where it stands (a first plan, a car stopped behind walls) would
//! otherwise sample only the space it can already reach. A `goal_bias` share of the
//! samples lies in the goal region (within half its radius of the centre, so a leg braking to it
//! stops well inside), a `uniform_share` share anywhere in the bounds (so the tree also explores
//! behind and beside the car). The coordination flags widen `sigma_t` and shorten `r` at run
//! time through [`GaussianSampler::widen`].

use super::PlanState;
use rand::rngs::ChaCha12Rng;
use rand::{RngExt, SeedableRng};
use rand_distr::StandardNormal;
use scenarios::{Bounds, Goal, PlannerSettings};

/// The agent's random generator: ChaCha12 (the algorithm of rand's `StdRng`) seeded from the
/// scenario seed and the agent id, so every agent draws its own reproducible stream.
///
/// Unlike `StdRng` it can be cloned: the clone continues the same stream from the same place.
#[derive(Debug)]
pub struct PlannerRng {
    seed: u64,
    rng: ChaCha12Rng,
}

impl PlannerRng {
    /// The generator of agent `agent_id` in a scenario seeded `scenario_seed`.
    pub fn new(scenario_seed: u64, agent_id: u32) -> Self {
        let seed = splitmix64(scenario_seed ^ splitmix64(u64::from(agent_id).wrapping_add(0x5EED)));
        Self {
            seed,
            rng: ChaCha12Rng::seed_from_u64(seed),
        }
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        self.rng.random::<f64>()
    }

    /// Standard normal.
    pub fn normal(&mut self) -> f64 {
        self.rng.sample(StandardNormal)
    }
}

impl Clone for PlannerRng {
    fn clone(&self) -> Self {
        let mut rng = ChaCha12Rng::seed_from_u64(self.seed);
        rng.set_word_pos(self.rng.get_word_pos());
        Self {
            seed: self.seed,
            rng,
        }
    }
}

/// SplitMix64's finaliser: spreads nearby seeds (agent 1, 2, ...) over the whole seed space.
fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Which part of the mixture a sample came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SampleKind {
    /// In the goal region.
    Goal,
    /// Eq. 35 about the root or the tree's frontier.
    Gaussian,
    /// Uniform over the bounds.
    Uniform,
}

/// A point to grow toward.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// The point, m.
    pub point: [f64; 2],
    /// Where it came from.
    pub kind: SampleKind,
}

/// The mixture of the module doc.
#[derive(Debug, Clone, PartialEq)]
pub struct GaussianSampler {
    sigma_r: f64,
    r0: f64,
    sigma_theta: f64,
    goal_bias: f64,
    uniform_share: f64,
    frontier_share: f64,
    theta_factor: f64,
    r_factor: f64,
    /// Only goal samples (a follower with a free way to its slot).
    direct: bool,
    goal: Goal,
    bounds: Bounds,
}

impl GaussianSampler {
    /// The sampler with the scenario's `[planner]` settings for a goal inside `bounds`.
    pub fn new(settings: &PlannerSettings, goal: Goal, bounds: Bounds) -> Self {
        let share = |x: f64| {
            if x.is_finite() {
                x.clamp(0.0, 1.0)
            } else {
                0.0
            }
        };
        let nonneg = |x: f64| if x.is_finite() { x.max(0.0) } else { 0.0 };
        Self {
            sigma_r: nonneg(settings.sigma_r),
            r0: nonneg(settings.r0),
            sigma_theta: nonneg(settings.sigma_theta),
            goal_bias: share(settings.goal_bias),
            uniform_share: share(settings.uniform_share),
            frontier_share: share(settings.frontier_share),
            theta_factor: 1.0,
            r_factor: 1.0,
            direct: false,
            goal,
            bounds,
        }
    }

    /// Sets the coordination flags' effect (SPEC 6): `sigma_theta` times `sigma_theta_factor`
    /// and `r` times `r_factor`. The factors replace the previous ones rather than compound, so
    /// a flag raised every cycle does not run away; `widen(1.0, 1.0)` restores the scenario's
    /// widths. A non-finite or non-positive factor reads as 1.
    pub fn widen(&mut self, sigma_theta_factor: f64, r_factor: f64) {
        let factor = |f: f64| if f.is_finite() && f > 0.0 { f } else { 1.0 };
        self.theta_factor = factor(sigma_theta_factor);
        self.r_factor = factor(r_factor);
    }

    /// The factors in use: `(sigma_theta_factor, r_factor)`.
    pub fn factors(&self) -> (f64, f64) {
        (self.theta_factor, self.r_factor)
    }

    /// Aims at another goal (a formation follower's slot moves with its leader).
    pub fn set_goal(&mut self, goal: Goal) {
        self.goal = goal;
    }

    /// Samples only the goal while `direct` is set (SPEC 7: a follower whose straight way to
    /// its slot is free takes the slot itself as the sample), the scenario's mix otherwise.
    pub fn set_direct(&mut self, direct: bool) {
        self.direct = direct;
    }

    /// The goal it samples.
    pub fn goal(&self) -> &Goal {
        &self.goal
    }

    /// The disc every goal sample lies in: its centre and radius (half the goal region's).
    pub fn goal_disc(&self) -> ([f64; 2], f64) {
        ([self.goal.x, self.goal.y], 0.5 * self.goal.radius)
    }
}

impl GaussianSampler {
    /// The angle the samples about a node (the frontier, or the root while no path is known)
    /// spread about: the node's heading, or, with the goal behind it (more than a right angle
    /// off), the bearing to the goal: samples ahead of a node facing away lead the tree away,
    /// and the turn toward the goal is what it lacks.
    fn facing_goal(&self, f: &PlanState) -> f64 {
        let bearing = (self.goal.y - f.y).atan2(self.goal.x - f.x);
        if vehicle::wrap_angle(bearing - f.theta).abs() > std::f64::consts::FRAC_PI_2 {
            bearing
        } else {
            f.theta
        }
    }

    /// One sample; `origin` is the root of the tree, `frontier` its node nearest the goal while
    /// no path to the goal is known (`None` once one is).
    pub fn sample(
        &mut self,
        rng: &mut PlannerRng,
        origin: &PlanState,
        frontier: Option<&PlanState>,
    ) -> Sample {
        let u = rng.uniform();
        if self.direct || u < self.goal_bias {
            // Uniform in a disc of half the goal radius: sqrt for an even spread over the area.
            let (rho, phi) = (
                self.goal_disc().1 * rng.uniform().sqrt(),
                std::f64::consts::TAU * rng.uniform(),
            );
            return Sample {
                point: [self.goal.x + rho * phi.cos(), self.goal.y + rho * phi.sin()],
                kind: SampleKind::Goal,
            };
        }
        if u < self.goal_bias + self.uniform_share {
            let b = &self.bounds;
            return Sample {
                point: [
                    b.xmin + rng.uniform() * b.width(),
                    b.ymin + rng.uniform() * b.height(),
                ],
                kind: SampleKind::Uniform,
            };
        }
        let (origin, theta0) = match frontier {
            Some(f) if rng.uniform() < self.frontier_share => (f, self.facing_goal(f)),
            // While no path is known the root's samples turn toward a goal behind it too.
            Some(_) => (origin, self.facing_goal(origin)),
            None => (origin, origin.theta),
        };
        let r = (self.sigma_r * rng.normal().abs() + self.r0) * self.r_factor;
        let t = self.sigma_theta * self.theta_factor * rng.normal() + theta0;
        Sample {
            point: [origin.x + r * t.cos(), origin.y + r * t.sin()],
            kind: SampleKind::Gaussian,
        }
    }
}
