//! Table 4's numbers (defined in the module doc of [`super`]): the samples of a run, the step
//! response, the smoothness, and the table.

use super::*;

/// One tick of the car.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Sample {
    /// Simulated time, s.
    pub t: f64,
    /// Rear-axle x, m.
    pub x: f64,
    /// Rear-axle y, m.
    pub y: f64,
    /// Heading, rad.
    pub theta: f64,
    /// Speed, m/s.
    pub v: f64,
    /// Steering angle, rad.
    pub delta: f64,
    /// The reference speed commanded at this tick, m/s (none after the agent finished).
    pub v_ref: Option<f64>,
    /// Distance from the reference route, m.
    pub distance: f64,
}

/// The reference route of the scenario's only agent: its start, then its route.
pub fn reference_route(scenario: &Scenario) -> anyhow::Result<RefPath> {
    let [agent] = &scenario.agents[..] else {
        bail!(
            "{}: the experiment needs exactly one agent",
            scenario.origin
        )
    };
    let Some(route) = &agent.route else {
        bail!(
            "{}: agent {} has no route to track",
            scenario.origin,
            agent.id
        )
    };
    let mut pts = vec![[agent.start.x, agent.start.y]];
    pts.extend(route.iter().copied());
    RefPath::new(pts).with_context(|| format!("{}: agent {}'s route", scenario.origin, agent.id))
}

/// The samples of agent `id` in a recording, with their distance from `route`.
pub fn samples(rec: &Recording, id: u32, route: &RefPath) -> Vec<Sample> {
    let v_ref: std::collections::BTreeMap<u64, f64> = rec
        .commands
        .iter()
        .filter(|c| {
            c.robot == id && c.flags & (ipc_types::Command::HELLO | ipc_types::Command::DONE) == 0
        })
        .map(|c| (c.tick, c.v_ref))
        .collect();
    rec.frames
        .iter()
        .filter_map(|f| {
            let c = f
                .cars
                .iter()
                .find(|c| c.id == id && c.flags & StateFlags::ACTIVE != 0)?;
            let [x, y, theta, v, delta] = c.state;
            Some(Sample {
                t: f.time,
                x,
                y,
                theta,
                v,
                delta,
                v_ref: v_ref.get(&f.tick).copied(),
                distance: route.distance_to(x, y),
            })
        })
        .collect()
}

/// The index of the first sample within `radius` of `end`.
pub fn end_index(samples: &[Sample], end: [f64; 2], radius: f64) -> Option<usize> {
    samples
        .iter()
        .position(|s| (s.x - end[0]).hypot(s.y - end[1]) <= radius)
}

/// Root mean square (0 for none).
pub fn rms(values: impl IntoIterator<Item = f64>) -> f64 {
    let (n, sum) = values
        .into_iter()
        .fold((0usize, 0.0), |(n, s), x| (n + 1, s + x * x));
    if n == 0 {
        0.0
    } else {
        (sum / n as f64).sqrt()
    }
}

/// Forward differences `(x[k+1] - x[k]) / (t[k+1] - t[k])`, at the earlier time; pairs with a
/// non-positive time step are skipped.
pub fn derivative(t: &[f64], x: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let mut times = Vec::with_capacity(t.len());
    let mut rates = Vec::with_capacity(t.len());
    for k in 0..t.len().min(x.len()).saturating_sub(1) {
        let dt = t[k + 1] - t[k];
        if dt > 0.0 {
            times.push(t[k]);
            rates.push((x[k + 1] - x[k]) / dt);
        }
    }
    (times, rates)
}

/// The speed step's numbers (module doc). Times in seconds; `None` where undefined.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StepNumbers {
    /// Largest speed before braking, m/s.
    pub peak: f64,
    /// `(peak - v_c) / (v_c - v0)`, at least 0.
    pub overshoot: f64,
    /// 10 % to 90 % of the step, s.
    pub rise_time: Option<f64>,
    /// Into +-2 % of `v_c` for good, s.
    pub settling_time: Option<f64>,
    /// Mean `|v - v_c|` over the second half of the coast phase, m/s.
    pub steady_state_error: Option<f64>,
    /// Largest minus smallest speed over the second half of the coast phase, m/s.
    pub ripple: Option<f64>,
}

/// Step numbers of the speed trace `(t, v)` (uniformly sampled from t = 0) for a step from `v0`
/// to `v_c`, with the coast phase `coast` = `[t_cs, t_ce]` (module doc). Samples after `t_ce`
/// (braking) are not looked at.
pub fn step_numbers(t: &[f64], v: &[f64], v0: f64, v_c: f64, coast: [f64; 2]) -> StepNumbers {
    let n = t
        .iter()
        .take_while(|&&ti| ti <= coast[1] + 1e-9)
        .count()
        .min(v.len());
    let (t, v) = (&t[..n], &v[..n]);
    let dt = if n >= 2 {
        (t[n - 1] - t[0]) / (n - 1) as f64
    } else {
        0.0
    };
    let step = v_c - v0;
    let band = if step.abs() > 1e-9 {
        SETTLING_BAND * v_c.abs() / step.abs()
    } else {
        SETTLING_BAND
    };
    let r = control::metrics::step_response(v, dt, v0, v_c, band);
    let peak = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let half = 0.5 * (coast[0] + coast[1]);
    let tail_v: Vec<f64> = t
        .iter()
        .zip(v)
        .filter(|(&ti, _)| ti >= half)
        .map(|(_, &vi)| vi)
        .collect();
    let tail: Vec<f64> = tail_v.iter().map(|vi| (vi - v_c).abs()).collect();
    let ripple = tail_v.iter().copied().fold(f64::NEG_INFINITY, f64::max)
        - tail_v.iter().copied().fold(f64::INFINITY, f64::min);
    StepNumbers {
        peak: if peak.is_finite() { peak } else { 0.0 },
        overshoot: if step.abs() > 1e-9 {
            ((peak - v_c) / step.abs()).max(0.0)
        } else {
            0.0
        },
        rise_time: r.rise_time,
        settling_time: if n > 0 {
            r.settling_time.map(|s| s + t[0])
        } else {
            None
        },
        steady_state_error: (!tail.is_empty())
            .then(|| tail.iter().sum::<f64>() / tail.len() as f64),
        ripple: ripple.is_finite().then_some(ripple),
    }
}

/// One line of Table 4.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunNumbers {
    /// Run directory name.
    pub run: String,
    /// `pi` or `fuzzy`.
    pub controller: String,
    /// `pure_pursuit` or `los`.
    pub guidance: String,
    /// Got within [`END_RADIUS`] of the route's end.
    pub reached_end: bool,
    /// When, s (the last sample's time if not).
    pub time: f64,
    /// Largest distance from the reference route, m.
    pub max_distance: f64,
    /// RMS distance from the reference route, m.
    pub rms_distance: f64,
    /// Start speed, m/s.
    pub v0: f64,
    /// Coast speed asked for, m/s.
    pub v_coast: f64,
    /// Coast phase `[t_cs, t_ce]`, s (none if `v_ref` never reached `v_coast`).
    pub coast_phase: Option<[f64; 2]>,
    /// The speed step (none without a coast phase).
    pub step: Option<StepNumbers>,
    /// RMS longitudinal acceleration, m/s^2.
    pub rms_accel: f64,
    /// RMS jerk, m/s^3.
    pub rms_jerk: f64,
    /// RMS steering rate, rad/s.
    pub rms_steer_rate: f64,
    /// Collisions the monitor saw.
    pub collisions: u64,
}

/// Table 4's numbers of one run's samples (module doc).
pub fn run_numbers(
    v: &Variant,
    samples: &[Sample],
    route: &RefPath,
    v0: f64,
    v_coast: f64,
) -> RunNumbers {
    let end = route.points().last().copied().unwrap_or([0.0, 0.0]);
    let end_k = end_index(samples, end, END_RADIUS);
    let used = &samples[..end_k.map_or(samples.len(), |k| k + 1)];
    let t: Vec<f64> = used.iter().map(|s| s.t).collect();
    let speed: Vec<f64> = used.iter().map(|s| s.v).collect();
    let delta: Vec<f64> = used.iter().map(|s| s.delta).collect();
    let coasting: Vec<f64> = samples
        .iter()
        .filter(|s| {
            s.v_ref
                .is_some_and(|r| r >= v_coast - 1e-6 * v_coast.max(1.0))
        })
        .map(|s| s.t)
        .collect();
    let coast_phase = match (coasting.first(), coasting.last()) {
        (Some(&a), Some(&b)) => Some([a, b]),
        _ => None,
    };
    let all_t: Vec<f64> = samples.iter().map(|s| s.t).collect();
    let all_v: Vec<f64> = samples.iter().map(|s| s.v).collect();
    let step = coast_phase.map(|c| step_numbers(&all_t, &all_v, v0, v_coast, c));
    let (ta, accel) = derivative(&t, &speed);
    let (_, jerk) = derivative(&ta, &accel);
    let (_, steer_rate) = derivative(&t, &delta);
    RunNumbers {
        run: v.name.to_string(),
        controller: controller_name(v.controller).to_string(),
        guidance: guidance_name(v.guidance).to_string(),
        reached_end: end_k.is_some(),
        time: used.last().map_or(0.0, |s| s.t),
        max_distance: used.iter().map(|s| s.distance).fold(0.0, f64::max),
        rms_distance: rms(used.iter().map(|s| s.distance)),
        v0,
        v_coast,
        coast_phase,
        step,
        rms_accel: rms(accel),
        rms_jerk: rms(jerk),
        rms_steer_rate: rms(steer_rate),
        collisions: 0,
    }
}

/// Table 4 as a Markdown table (also what the terminal shows).
pub fn table_markdown(rows: &[RunNumbers]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "| run | reached | time [s] | max d [m] | RMS d [m] | v_pk [m/s] | overshoot [%] | rise [s] | settling [s] | ss error [m/s] | ripple [m/s] | RMS a [m/s^2] | RMS jerk [m/s^3] | RMS steer rate [rad/s] |"
    );
    let _ = writeln!(
        s,
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
    );
    for r in rows {
        let step = r.step.as_ref();
        let _ = writeln!(
            s,
            "| {} + {} | {} | {:.2} | {:.2} | {:.3} | {} | {} | {} | {} | {} | {} | {:.3} | {:.2} | {:.3} |",
            r.controller,
            r.guidance.replace('_', " "),
            if r.reached_end { "yes" } else { "NO" },
            r.time,
            r.max_distance,
            r.rms_distance,
            fixed_or_dash(step.map(|s| s.peak), 3),
            fixed_or_dash(step.map(|s| 100.0 * s.overshoot), 2),
            fixed_or_dash(step.and_then(|s| s.rise_time), 2),
            fixed_or_dash(step.and_then(|s| s.settling_time), 2),
            fixed_or_dash(step.and_then(|s| s.steady_state_error), 4),
            fixed_or_dash(step.and_then(|s| s.ripple), 3),
            r.rms_accel,
            r.rms_jerk,
            r.rms_steer_rate,
        );
    }
    s
}

/// `table4.json`.
#[derive(Debug, Clone, Serialize)]
pub struct Table4 {
    /// Base scenario.
    pub scenario: String,
    /// What each number means.
    pub definitions: Vec<(&'static str, &'static str)>,
    /// The runs through the processes.
    pub runs: Vec<RunNumbers>,
    /// The supplement's offline runs (module doc).
    pub offline: Vec<RunNumbers>,
}

/// The definitions written into `table4.json` and `table4.md`.
pub const DEFINITIONS: [(&str, &str); 9] = [
    ("reached / time", "first sample with the rear axle within 1.5 m of the route's end, and its time"),
    ("max d / RMS d", "distance of the rear axle from the reference route (start point included), sampled every control tick up to that time"),
    ("v_c", "coast speed of the accelerate-coast-brake profile planned over the whole route at t = 0; the coast phase is from the first to the last tick whose commanded v_ref is v_c"),
    ("v_pk", "largest speed from t = 0 to the end of the coast phase"),
    ("overshoot", "(v_pk - v_c) / (v_c - v0), v0 the start speed; 0 if negative"),
    ("rise", "time from 10 % to 90 % of the step v0 -> v_c"),
    ("settling", "earliest time after which the speed stays within 2 % of v_c up to the end of the coast phase"),
    ("ss error / ripple", "mean |v - v_c|, and largest minus smallest v, over the second half of the coast phase"),
    ("RMS a / jerk / steer rate", "RMS of the forward differences of the sampled speed (a), of a (jerk) and of the actual steering angle, up to the end time"),
];
