//! `replay.html`: a run that plays in any browser, from one self-contained file.
//!
//! The page ([`PAGE`], its script included) carries the run as JSON in a `<script
//! type="application/json">` element: the scenario's bounds, obstacles, cars' footprints and
//! goal regions, the cars' and the moving obstacles' poses over time, each car's committed
//! trajectories, every event and the report's summary. Nothing is fetched, so it opens from a
//! file with no network.
//!
//! A long run with many cars is thinned so that the page stays quick to open and to play:
//! frames to at most [`FRAME_HZ`] and the car poses to [`Budget::PAGE`], committed
//! trajectories to its points (every commit that starts or ends an emergency stop kept),
//! coordinates to the millimetre. Events are never thinned.

use crate::{ExportError, Run};
use ipc_types::Trajectory;
use scenarios::Scenario;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::Path;

/// The page's name in a run directory.
pub const FILE: &str = "replay.html";

/// The page, with `/*RUN*/` where the run's JSON goes.
pub const PAGE: &str = include_str!("replay.html");

/// The most frames per simulated second the page keeps.
pub const FRAME_HZ: f64 = 10.0;

/// How much of a run the page keeps.
#[derive(Debug, Clone, Copy)]
pub struct Budget {
    /// The most car poses, over all frames and cars.
    pub car_samples: usize,
    /// The most committed-trajectory points, over all commits.
    pub trajectory_points: usize,
}

impl Budget {
    /// What a browser opens in well under a second and plays smoothly.
    pub const PAGE: Budget = Budget {
        car_samples: 200_000,
        trajectory_points: 200_000,
    };
}

/// The most points one committed trajectory keeps (its first and last among them).
const POINTS_PER_TRAJECTORY: usize = 24;

/// What the page is given.
#[derive(Debug, Serialize)]
struct ReplayData<'a> {
    name: &'a str,
    run_id: &'a str,
    clock: &'a str,
    bounds: [f64; 4],
    obstacles: &'a [scenarios::Obstacle],
    agents: Vec<AgentData>,
    /// The kept frames' times, s.
    times: Vec<f64>,
    /// Per car id: x, y, theta, v at each kept frame (`null` where the car is not in it).
    cars: BTreeMap<u32, Vec<Option<[f64; 4]>>>,
    /// Per moving obstacle id: its centre at each kept frame.
    moving: BTreeMap<u32, Vec<[f64; 2]>>,
    /// Per car id: its committed trajectories, oldest first.
    plans: BTreeMap<u32, Vec<PlanData>>,
    events: Vec<EventData>,
    summary: &'a serde_json::Value,
}

#[derive(Debug, Serialize)]
struct AgentData {
    id: u32,
    /// Its colour in `paths.svg` and `speed.svg` too, `#rrggbb`.
    colour: String,
    length: f64,
    width: f64,
    rear_overhang: f64,
    goal: [f64; 3],
    route: bool,
}

#[derive(Debug, Serialize)]
struct PlanData {
    /// When it was committed, s.
    t: f64,
    emergency: bool,
    /// x, y of its kept points.
    points: Vec<[f64; 2]>,
}

#[derive(Debug, Serialize)]
struct EventData {
    t: f64,
    agent: u32,
    kind: String,
    other: u32,
    x: f64,
    y: f64,
    text: String,
}

/// Rounds to the millimetre (shorter JSON; far below what a screen shows).
fn mm(v: f64) -> f64 {
    (v * 1000.0).round() / 1000.0
}

/// The page for `run`, its scenario read from the recording's own copy.
pub fn page(run: &Run) -> Result<String, ExportError> {
    page_within(run, Budget::PAGE)
}

/// The page for `run` within `budget`.
pub fn page_within(run: &Run, budget: Budget) -> Result<String, ExportError> {
    let scenario = crate::recorded_scenario(run)?;
    let data = data(run, &scenario, budget);
    // `</` would end the script element early.
    let json = serde_json::to_string(&data)
        .map_err(|e| ExportError::Report {
            path: "replay.html".into(),
            detail: e.to_string(),
        })?
        .replace("</", "<\\/");
    Ok(PAGE.replacen("/*RUN*/", &json, 1))
}

/// Writes [`FILE`] for the run directory `dir` into it, and returns its path.
pub fn write_for(dir: &Path) -> Result<std::path::PathBuf, ExportError> {
    let run = Run::read(dir)?;
    let html = page(&run)?;
    let path = dir.join(FILE);
    std::fs::write(&path, html).map_err(|source| ExportError::Write {
        path: path.clone(),
        source,
    })?;
    Ok(path)
}

fn data<'a>(run: &'a Run, scenario: &'a Scenario, budget: Budget) -> ReplayData<'a> {
    let r = &run.recording;
    let b = scenario.world.bounds;
    let agents = scenario
        .agents
        .iter()
        .enumerate()
        .map(|(i, a)| AgentData {
            id: a.id,
            colour: {
                let monitor::plot::Rgba(r, g, b, _) = monitor::plot::series_colour(i);
                format!("#{r:02x}{g:02x}{b:02x}")
            },
            length: a.vehicle.length,
            width: a.vehicle.width,
            rear_overhang: a.vehicle.rear_overhang,
            goal: [a.goal.x, a.goal.y, a.goal.radius],
            route: a.route.is_some(),
        })
        .collect();

    // Frames: at most FRAME_HZ a second and the budget's poses, the last frame always.
    let cars_per_frame = scenario.agents.len().max(1);
    let dt = 1.0 / scenario.timing.control_hz;
    let by_rate = (1.0 / (FRAME_HZ * dt)).ceil().max(1.0) as usize;
    let by_size = (r.frames.len() * cars_per_frame)
        .div_ceil(budget.car_samples.max(1))
        .max(1);
    let stride = by_rate.max(by_size);
    let mut kept: Vec<usize> = (0..r.frames.len()).step_by(stride).collect();
    if let Some(last) = r.frames.len().checked_sub(1) {
        if kept.last() != Some(&last) {
            kept.push(last);
        }
    }
    let times = kept.iter().map(|&k| mm(r.frames[k].time)).collect();
    let mut cars: BTreeMap<u32, Vec<Option<[f64; 4]>>> = scenario
        .agents
        .iter()
        .map(|a| (a.id, Vec::with_capacity(kept.len())))
        .collect();
    let moving_ids: Vec<u32> = scenario
        .obstacles
        .iter()
        .filter(|o| o.is_moving())
        .map(|o| o.id)
        .collect();
    let mut moving: BTreeMap<u32, Vec<[f64; 2]>> =
        moving_ids.iter().map(|&id| (id, Vec::new())).collect();
    for &k in &kept {
        let f = &r.frames[k];
        for (id, poses) in cars.iter_mut() {
            let pose = f.cars.iter().find(|c| c.id == *id).map(|c| {
                let [x, y, theta, v, _] = c.state;
                [mm(x), mm(y), mm(theta), mm(v)]
            });
            poses.push(pose);
        }
        for (id, centres) in moving.iter_mut() {
            if let Some(c) = f.obstacles.get(*id as usize) {
                centres.push([mm(c[0]), mm(c[1])]);
            } else if let Some(prev) = centres.last().copied() {
                centres.push(prev);
            }
        }
    }

    // Committed trajectories: every m-th commit of each car (and every one that starts or ends
    // an emergency stop), each down to POINTS_PER_TRAJECTORY points.
    let total: usize = r
        .trajectories
        .iter()
        .map(|t| t.points.len().min(POINTS_PER_TRAJECTORY))
        .sum();
    let every = total.div_ceil(budget.trajectory_points.max(1)).max(1);
    let mut plans: BTreeMap<u32, Vec<PlanData>> = BTreeMap::new();
    let mut counts: BTreeMap<u32, (usize, bool)> = BTreeMap::new();
    for t in &r.trajectories {
        let emergency = t.flags & Trajectory::EMERGENCY != 0;
        let (n, was_emergency) = counts.entry(t.agent).or_insert((0, false));
        let keep = *n % every == 0 || emergency != *was_emergency;
        *n += 1;
        *was_emergency = emergency;
        if !keep || t.points.is_empty() {
            continue;
        }
        let step = t.points.len().div_ceil(POINTS_PER_TRAJECTORY - 1).max(1);
        let mut points: Vec<[f64; 2]> = t
            .points
            .iter()
            .step_by(step)
            .map(|p| [mm(p[1]), mm(p[2])])
            .collect();
        if let Some(last) = t.points.last() {
            let end = [mm(last[1]), mm(last[2])];
            if points.last() != Some(&end) {
                points.push(end);
            }
        }
        plans.entry(t.agent).or_default().push(PlanData {
            t: mm(t.time),
            emergency,
            points,
        });
    }

    let mut events: Vec<EventData> = r
        .events
        .iter()
        .map(|e| EventData {
            t: mm(e.time),
            agent: e.agent,
            kind: crate::event_kind(e.kind),
            other: e.other,
            x: mm(e.pose[0]),
            y: mm(e.pose[1]),
            text: e.text.clone(),
        })
        .collect();
    // Collisions are the monitor's, in the report, not an agent's event.
    events.extend(
        crate::report_collisions(&run.report)
            .into_iter()
            .map(|c| EventData {
                t: mm(c.time),
                agent: c.agent,
                kind: "collision".to_string(),
                other: c.other_agent,
                x: mm(c.at[0]),
                y: mm(c.at[1]),
                text: c.what,
            }),
    );
    events.sort_by(|a, b| a.t.total_cmp(&b.t));

    ReplayData {
        name: &scenario.name,
        run_id: &r.run_id,
        clock: &r.clock,
        bounds: [b.xmin, b.ymin, b.xmax, b.ymax],
        obstacles: &scenario.obstacles,
        agents,
        times,
        cars,
        moving,
        plans,
        events,
        summary: &run.report["summary"],
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use ipc_types::EventKind;
    use monitor::recording::{CarRecord, EventRecordRaw, Frame, Recording, TrajectoryRecord};

    const SCENARIO: &str = r#"
name = "replay-test"
seed = 1
duration = 600.0
[world]
bounds = [-10.0, -10.0, 60.0, 60.0]
[[obstacle]]
shape = "circle"
center = [5.0, 5.0]
radius = 1.0
[[obstacle]]
shape = "circle"
center = [20.0, 5.0]
radius = 1.0
velocity = [0.5, 0.0]
[[agent]]
id = 1
start = { x = 0.0, y = 0.0, theta = 0.0 }
goal = { x = 50.0, y = 0.0 }
[[agent]]
id = 2
start = { x = 0.0, y = 20.0, theta = 0.0 }
goal = { x = 50.0, y = 20.0 }
"#;

    /// `seconds` of a run at 25 Hz: two cars driving along x, a trajectory per car every
    /// 0.1 s, one event whose text would end a script element.
    pub(crate) fn run(seconds: f64) -> Run {
        let mut recording = Recording::new("replay-test", "lockstep", SCENARIO);
        let ticks = (seconds * 25.0) as u64;
        for tick in 0..=ticks {
            let t = tick as f64 * 0.04;
            recording.frames.push(Frame {
                tick,
                time: t,
                cars: [1u32, 2]
                    .iter()
                    .map(|&id| CarRecord {
                        id,
                        flags: 0,
                        state: [t, 20.0 * (id - 1) as f64, 0.0, 1.0, 0.0],
                    })
                    .collect(),
                obstacles: vec![[5.0, 5.0], [20.0 + 0.5 * t, 5.0]],
            });
            if tick % 3 == 0 {
                for id in [1, 2] {
                    recording.trajectories.push(TrajectoryRecord {
                        tick,
                        time: t,
                        agent: id,
                        flags: if tick == 30 { Trajectory::EMERGENCY } else { 0 },
                        points: (0..60)
                            .map(|i| [t + 0.1 * i as f64, t + 0.1 * i as f64, 0.0, 0.0, 1.0])
                            .collect(),
                    });
                }
            }
        }
        recording.events.push(EventRecordRaw {
            tick: 30,
            time: 1.2,
            agent: 1,
            kind: EventKind::EmergencyStop as u32,
            other: 2,
            reason: 1,
            pose: [1.2, 0.0, 0.0, 1.0],
            values: [0.0; 3],
            text: "stops </script><b>".to_string(),
        });
        let report = serde_json::json!({
            "summary": {"agents": 2, "success": true},
            "collisions": [{"tick": 10, "time": 0.4, "agent": 1,
                            "other": {"kind": "obstacle", "id": 0}, "x": 4.0, "y": 4.5}]
        });
        Run { recording, report }
    }

    /// The JSON inside a page.
    fn embedded(page: &str) -> serde_json::Value {
        let start = page.find("id=\"run\"").expect("the data element");
        let open = start + page[start..].find('>').expect("its tag ends") + 1;
        let close = open + page[open..].find("</script>").expect("its end");
        serde_json::from_str(&page[open..close]).expect("valid JSON")
    }

    #[test]
    fn the_page_holds_the_run_as_json_that_cannot_end_its_script_early() {
        let page = page(&run(20.0)).expect("a page");
        assert!(!page.contains("/*RUN*/"));
        let data = embedded(&page);
        assert_eq!(data["name"], "replay-test");
        // The figures' colours: tab10 blue, then orange.
        assert_eq!(data["agents"][0]["colour"], "#1f77b4");
        assert_eq!(data["agents"][1]["colour"], "#ff7f0e");
        // The report's collision among the agents' events, in time order.
        assert_eq!(data["events"][0]["kind"], "collision");
        assert_eq!(data["events"][0]["text"], "collides with obstacle 0");
        assert_eq!(data["events"][1]["text"], "stops </script><b>");
        assert_eq!(data["events"][1]["kind"], "emergency_stop");
        // 25 Hz thinned to 10 Hz or less, the last frame kept.
        let times = data["times"].as_array().expect("times");
        assert_eq!(times.len(), 168, "every third frame of 501, and the last");
        assert_eq!(times.last().and_then(|t| t.as_f64()), Some(20.0));
        assert_eq!(data["cars"]["1"].as_array().map(Vec::len), Some(168));
        // Only the moving obstacle has a track; both are in the scenario.
        assert_eq!(data["obstacles"].as_array().map(Vec::len), Some(2));
        assert!(data["moving"]["0"].is_null());
        assert_eq!(data["moving"]["1"][1][0].as_f64(), Some(20.06));
        // A trajectory keeps its first and last points.
        let plan = &data["plans"]["1"][0]["points"];
        let n = plan.as_array().map(Vec::len).expect("points");
        assert!(n <= POINTS_PER_TRAJECTORY, "{n}");
        assert_eq!(plan[n - 1][0].as_f64(), Some(5.9));
    }

    #[test]
    fn a_long_run_is_thinned_to_its_budgets_and_keeps_every_event_and_stop() {
        // 2 cars x 25 Hz x 200 s = 10 000 poses and 3 334 trajectories of 60 points, against
        // budgets of 1 000 poses and 2 000 points.
        let budget = Budget {
            car_samples: 1_000,
            trajectory_points: 2_000,
        };
        let mut r = run(200.0);
        for k in 0..500 {
            let mut e = r.recording.events[0].clone();
            e.time = k as f64;
            r.recording.events.push(e);
        }
        let data = embedded(&page_within(&r, budget).expect("a page"));
        let frames = data["times"].as_array().map(Vec::len).expect("times");
        assert!(frames * 2 <= 1_000 + 2, "{frames} frames");
        assert!(
            frames * 2 > 900,
            "{frames} frames: thinned more than it needed"
        );
        let points: usize = ["1", "2"]
            .iter()
            .flat_map(|id| data["plans"][id].as_array().expect("plans").iter())
            .map(|p| p["points"].as_array().map(Vec::len).unwrap_or(0))
            .sum();
        assert!((1_500..=2_200).contains(&points), "{points} points");
        assert_eq!(
            data["events"].as_array().map(Vec::len),
            Some(502),
            "and the collision"
        );
        // The emergency stop's commits (tick 30) are kept however thin the rest.
        let stops = data["plans"]["1"]
            .as_array()
            .expect("plans")
            .iter()
            .filter(|p| p["emergency"] == true)
            .count();
        assert_eq!(stops, 1);
    }
}
