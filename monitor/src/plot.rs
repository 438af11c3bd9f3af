//! Plots of a run, as SVG: `paths.svg` (the map) and `speed.svg` (speed against time).
//!
//! The only inputs are a [`Recording`] and the [`Scenario`] it carries (parse
//! `recording.scenario` with `scenarios::load_str`), so the monitor draws them at the end of a
//! run and `fleet plot DIR` redraws them from `DIR/recording.bin` alone ([`redraw`]).
//!
//! Each figure is described as a [`Figure`] of the toolkit in [`crate::figure`] (re-exported
//! here) and written by it: [`paths_svg`] (`plot/paths.rs`), [`speed_svg`] (`plot/speed.rs`)
//! and the formation's figure (`plot/formation.rs`) are the run's standard figures; this file
//! holds what they share and writes them all.
//!
//! What `paths.svg` shows, back to front: the world bounds; obstacles (static ones filled grey;
//! moving ones filled at their start, a fading outline trail of where they went during the run
//! and an arrow from start to end); [`PathsExtra`] line sets (very thin, grey); each route
//! agent's reference route (dashed, waypoints marked); each agent's committed trajectories (thin,
//! its colour, faded: by [`PlansShown`], its last one, all or none) and the path it drove
//! (thick, its colour); its footprint at the moving obstacles' trail times (a quarter of the
//! run apart), each labelled with its time, or the optional footprint snapshots instead;
//! the start footprint and the goal region (a circle of the goal's radius); then the events
//! where they happened: for each pair of agents that a yield names, where the one that gave way
//! passed closest to where the other had been, labelled "2 → 1 +3.1 s" (agent 2 came there
//! 3.1 s after agent 1), collision warnings, emergency stops and collisions. The legend sits in
//! a panel right of the map, so it never hides a path.
//!
//! `speed.svg` shows each agent's speed (solid, from the truth frames) and the reference speed
//! `v_ref` its controller tracked (dashed, from its commands) against simulated time, a panel
//! per agent on one time and speed scale, so that cars driving the same speeds do not hide
//! each other.

use crate::check::{CarPose, Checker, Other};
use crate::figure::shape_points;
pub use crate::figure::{
    arrow, circle_points, clip_polygon, clip_polyline, figure_layout, map_layout, render_figure,
    render_panels, series_colour, write_figure, write_panels, Aspect, Figure, FigureError, Layout,
    LegendEntry, LineStyle, MarkerKind, Rgba, Shape, Swatch,
};
use crate::recording::{Recording, RecordingError};
use ipc_types::{Command, EventKind, StateFlags};
use scenarios::geometry::Footprint;
use scenarios::{ObstacleShape, Scenario, ScenarioError};
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

mod formation;
mod paths;
mod speed;

use formation::active_car;
pub use formation::{formation_figure, formation_marks};
use paths::end_time;
pub use paths::{collision_points, paths_figure, paths_svg, LineSet, PathsExtra, DRIVEN_WIDTH};
#[cfg(test)]
use paths::{time_mark, COMMITTED_ALPHA, TREE_ALPHA};
pub use speed::{speed_figure, speed_figures, speed_svg, speed_trace, v_ref_trace};

/// The map a run directory gets.
pub const PATHS_FILE: &str = "paths.svg";
/// The speed chart a run directory gets.
pub const SPEED_FILE: &str = "speed.svg";
/// The formation error plot, for scenarios with a `[formation]`.
pub const FORMATION_FILE: &str = "formation.svg";

/// Seconds between the formation shapes `paths.svg` marks.
pub const FORMATION_MARK_EVERY: f64 = 5.0;
/// The recording [`redraw`] reads.
pub const RECORDING_FILE: &str = "recording.bin";

/// Why a plot could not be made.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The recording could not be read (the message names the file).
    #[error(transparent)]
    Recording(#[from] RecordingError),
    /// The scenario stored in the recording is not valid (its origin names the recording).
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// Drawing or writing a figure failed.
    #[error(transparent)]
    Figure(#[from] FigureError),
}

/// The outline of an obstacle's shape moved by `shift`.
pub fn obstacle_outline(shape: &ObstacleShape, shift: [f64; 2]) -> Vec<[f64; 2]> {
    let mut pts = match shape {
        ObstacleShape::Circle { center, radius } => circle_points(*center, *radius),
        ObstacleShape::Rect {
            center,
            size,
            angle,
        } => {
            let (s, c) = angle.sin_cos();
            let (hx, hy) = (size[0] / 2.0, size[1] / 2.0);
            [(-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy)]
                .iter()
                .map(|&(x, y)| [center[0] + c * x - s * y, center[1] + s * x + c * y])
                .collect()
        }
        ObstacleShape::Polygon { points } => points.clone(),
    };
    for p in &mut pts {
        p[0] += shift[0];
        p[1] += shift[1];
    }
    pts
}

/// Which committed trajectories `paths.svg` draws (`--plans`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum PlansShown {
    /// None: the driven paths alone.
    None,
    /// Each agent's last committed trajectory, where it meant to stop.
    #[default]
    Final,
    /// Every committed trajectory (every k-th past a few hundred an agent): where each car
    /// meant to go, cycle by cycle.
    All,
}

impl PlansShown {
    /// The name `--plans` takes.
    pub fn name(self) -> &'static str {
        match self {
            Self::None => "none",
            Self::Final => "final",
            Self::All => "all",
        }
    }
}

/// One agent's driven path from the truth frames: rear-axle (x, y) while the car is active.
pub fn driven_path(rec: &Recording, id: u32) -> Vec<[f64; 2]> {
    active_samples(rec, id, |_, c| [c.state[0], c.state[1]])
}

/// `pick(time, car)` for every truth frame in which agent `id` is active.
fn active_samples(
    rec: &Recording,
    id: u32,
    pick: impl Fn(f64, &crate::recording::CarRecord) -> [f64; 2],
) -> Vec<[f64; 2]> {
    let pick = &pick;
    rec.frames
        .iter()
        .flat_map(|f| {
            f.cars
                .iter()
                .filter(|c| c.id == id && c.flags & StateFlags::ACTIVE != 0)
                .map(move |c| pick(f.time, c))
        })
        .collect()
}

/// Writes every plot of a run into `dir` (`paths.svg`, `speed.svg`, and `formation.svg` for a
/// formation); returns their paths.
pub fn write_run_plots(
    rec: &Recording,
    scenario: &Scenario,
    dir: &Path,
    plans: PlansShown,
) -> Result<Vec<PathBuf>, PlotError> {
    let paths = dir.join(PATHS_FILE);
    let extra = PathsExtra {
        plans,
        ..PathsExtra::default()
    };
    paths_svg(rec, scenario, &paths, &extra)?;
    let speed = dir.join(SPEED_FILE);
    speed_svg(rec, scenario, &speed)?;
    let mut written = vec![paths, speed];
    if let Some(fig) = formation_figure(rec, scenario) {
        let out = dir.join(FORMATION_FILE);
        write_figure(&fig, &out)?;
        written.push(out);
    }
    Ok(written)
}

/// The scenario a recording carries; errors name the recording file.
pub fn recorded_scenario(rec: &Recording, recording_path: &Path) -> Result<Scenario, PlotError> {
    Ok(scenarios::load_str(
        &rec.scenario,
        &format!("{} (its scenario)", recording_path.display()),
    )?)
}

/// Redraws every plot of run directory `dir` from `dir/recording.bin`; returns the files written.
pub fn redraw(dir: &Path, plans: PlansShown) -> Result<Vec<PathBuf>, PlotError> {
    let path = dir.join(RECORDING_FILE);
    let rec = Recording::read(&path)?;
    let scenario = recorded_scenario(&rec, &path)?;
    write_run_plots(&rec, &scenario, dir, plans)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::recording::{CarRecord, CommandRecord, EventRecordRaw, Frame, TrajectoryRecord};

    const SCENARIO: &str = r#"
name = "plot-test"
seed = 1
duration = 10.0
[world]
bounds = [0.0, -10.0, 40.0, 10.0]
[[obstacle]]
shape = "circle"
center = [20.0, 6.0]
radius = 2.0
[[obstacle]]
shape = "rect"
center = [30.0, -6.0]
size = [4.0, 2.0]
angle = 0.5
[[obstacle]]
shape = "polygon"
points = [[10.0, -8.0], [14.0, -8.0], [12.0, -5.0]]
velocity = [0.0, 0.5]
[[agent]]
id = 1
start = { x = 2.0, y = 0.0, theta = 0.0 }
goal = { x = 35.0, y = 0.0 }
route = [[35.0, 0.0]]
[[agent]]
id = 2
start = { x = 2.0, y = 4.0, theta = 0.0 }
goal = { x = 35.0, y = 4.0 }
"#;

    /// Two cars driving east at 1 and 2 m/s for 5 s, a trajectory and commands each tick.
    fn recording() -> (Recording, Scenario) {
        let scenario = scenarios::load_str(SCENARIO, "plot-test").expect("valid scenario");
        let mut rec = Recording::new("r", "lockstep", SCENARIO);
        for k in 0..=125u64 {
            let t = k as f64 * 0.04;
            rec.frames.push(Frame {
                tick: k,
                time: t,
                cars: vec![
                    CarRecord {
                        id: 1,
                        flags: StateFlags::ACTIVE,
                        state: [2.0 + t, 0.0, 0.0, 1.0, 0.0],
                    },
                    CarRecord {
                        id: 2,
                        flags: StateFlags::ACTIVE,
                        state: [2.0 + 2.0 * t, 4.0, 0.0, 2.0, 0.0],
                    },
                ],
                obstacles: vec![],
            });
            for id in [1, 2] {
                rec.commands.push(CommandRecord {
                    tick: k,
                    time: t,
                    robot: id,
                    flags: 0,
                    steer: 0.0,
                    throttle: 0.0,
                    v_ref: id as f64,
                });
            }
            if k % 25 == 0 {
                rec.trajectories.push(TrajectoryRecord {
                    tick: k,
                    time: t,
                    agent: 1,
                    flags: 0,
                    points: (0..10)
                        .map(|j| [t + j as f64, 2.0 + t + j as f64, 0.1, 0.0, 1.0])
                        .collect(),
                });
            }
        }
        (rec, scenario)
    }

    fn temp_dir(test: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("fleet-plot-{}-{test}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("temp dir is writable");
        dir
    }

    fn attr(svg: &str, name: &str) -> Option<u32> {
        let head = svg.split('>').next()?;
        let start = head.find(&format!("{name}=\""))? + name.len() + 2;
        head[start..].split('"').next()?.parse().ok()
    }

    #[test]
    fn paths_svg_draws_one_thick_path_per_agent_with_a_legend_and_an_equal_aspect_size() {
        let (rec, scenario) = recording();
        let dir = temp_dir("paths");
        let out = dir.join(PATHS_FILE);
        paths_svg(&rec, &scenario, &out, &PathsExtra::default()).expect("drawn");
        let svg = std::fs::read_to_string(&out).expect("written");
        std::fs::remove_dir_all(&dir).expect("removed");
        let thick = svg
            .matches(&format!("stroke-width=\"{DRIVEN_WIDTH}\""))
            .count();
        // One driven path per agent plus the driven-path legend swatch and one per agent.
        assert_eq!(thick, 2 + 1 + 2, "{thick} thick strokes");
        for text in [
            "agent 1",
            "agent 2",
            "world bounds",
            "reference route",
            "goal region",
            "x [m]",
            "y [m]",
        ] {
            assert!(
                svg.contains(&format!(">{text}")) || svg.contains(text),
                "{text} missing"
            );
        }
        let layout = figure_layout(&paths_figure(&rec, &scenario, &PathsExtra::default()));
        assert_eq!(attr(&svg, "width"), Some(layout.size[0]));
        assert_eq!(attr(&svg, "height"), Some(layout.size[1]));
        assert!(svg.contains(&format!(
            "viewBox=\"0 0 {} {}\"",
            layout.size[0], layout.size[1]
        )));
        let sx = layout.plot_size[0] as f64 / (layout.x_range[1] - layout.x_range[0]);
        let sy = layout.plot_size[1] as f64 / (layout.y_range[1] - layout.y_range[0]);
        assert!((sx - sy).abs() < 1e-9 * sx);
    }

    #[test]
    fn moving_obstacles_trails_and_the_cars_carry_the_same_time_marks() {
        let (rec, scenario) = recording();
        let fig = paths_figure(&rec, &scenario, &PathsExtra::default());
        let labels: Vec<(&str, [f64; 2])> = fig
            .shapes
            .iter()
            .filter_map(|s| match s {
                Shape::Label { text, at, .. } => Some((text.as_str(), *at)),
                _ => None,
            })
            .collect();
        // The run ends at 5 s: the trail's outlines at 1.25, 2.5, 3.75 and 5 s, and each car's
        // footprint at those times, labelled beside it (car 1 at x = 2 + t, car 2 at
        // x = 2 + 2t).
        let footprints = |fig: &Figure| {
            fig.shapes
                .iter()
                .filter(|s| {
                    matches!(s, Shape::Area { fill: Some(f), .. } if (f.3 - 0.22).abs() < 1e-12)
                })
                .count()
        };
        for t in [1.25, 2.5, 3.75, 5.0] {
            let mark = time_mark(t);
            let at: Vec<[f64; 2]> = labels
                .iter()
                .filter(|(text, _)| *text == mark)
                .map(|(_, at)| *at)
                .collect();
            assert_eq!(at.len(), 3, "{mark}: {at:?}");
            for x in [2.0 + t, 2.0 + 2.0 * t] {
                assert!(
                    at.iter().any(|p| p[0] > x && p[0] < x + 6.0),
                    "{mark} beside x = {x}: {at:?}"
                );
            }
        }
        assert_eq!(footprints(&fig), 8);
        assert!(fig
            .legend
            .iter()
            .any(|e| e.label == "footprint at the time beside it"));
        // Without moving obstacles the cars are still drawn at those times.
        let still = scenarios::load_str(
            &SCENARIO.replace("velocity = [0.0, 0.5]\n", ""),
            "plot-test",
        )
        .expect("valid scenario");
        let fig = paths_figure(&rec, &still, &PathsExtra::default());
        assert_eq!(footprints(&fig), 8);
        // Snapshots take their place.
        let snapshots = PathsExtra {
            snapshot_every: Some(2.0),
            ..PathsExtra::default()
        };
        assert_eq!(footprints(&paths_figure(&rec, &still, &snapshots)), 0);
    }

    #[test]
    fn each_pair_that_yielded_is_marked_where_one_came_after_the_other() {
        let (mut rec, scenario) = recording();
        let event = |time: f64, agent: u32, other: u32, kind: EventKind| EventRecordRaw {
            tick: (time / 0.04).round() as u64,
            time,
            agent,
            kind: kind as u32,
            other,
            reason: 0,
            pose: [2.0 + 2.0 * time, 4.0, 0.0, 2.0],
            values: [0.0; 3],
            text: String::new(),
        };
        rec.events.push(event(1.0, 2, 1, EventKind::Yield));
        rec.events.push(event(1.2, 2, 1, EventKind::Yield));
        rec.events.push(event(2.0, 1, 2, EventKind::Yield));
        rec.events
            .push(event(3.0, 2, 1, EventKind::CollisionWarning));
        let labels = |fig: &Figure| -> Vec<(String, [f64; 2])> {
            fig.shapes
                .iter()
                .filter_map(|s| match s {
                    Shape::Label { text, at, .. } if text.contains('→') => {
                        Some((text.clone(), *at))
                    }
                    _ => None,
                })
                .collect()
        };
        let fig = paths_figure(&rec, &scenario, &PathsExtra::default());
        let said = labels(&fig);
        // Their paths are 4 m apart: each label where the yield was decided.
        assert_eq!(said.len(), 2, "{said:?}");
        assert_eq!(said[0].0, "2 → 1 (from 1.0 s)");
        assert!((said[0].1[0] - 4.5).abs() < 1e-9, "beside where it was");
        assert_eq!(said[1].0, "1 → 2 (from 2.0 s)");
        let legend: Vec<&str> = fig.legend.iter().map(|e| e.label.as_str()).collect();
        assert!(legend.contains(&"A → B: A gave way to B (3)"));
        assert!(legend.contains(&"collision warning (1)"));
        // Car 2 a metre beside car 1's lane and ahead of it: car 1 comes where car 2 was,
        // later, so its mark is on its own path there.
        for f in &mut rec.frames {
            f.cars[1].state[1] = 1.0;
        }
        let said = labels(&paths_figure(&rec, &scenario, &PathsExtra::default()));
        assert!(said[1].0.starts_with("1 → 2 +0."), "{said:?}");
        assert!(said[1].0.ends_with(" s"), "{said:?}");
        assert!(
            (said[1].1[1] - 0.7).abs() < 1e-9,
            "on car 1's lane: {said:?}"
        );
    }

    #[test]
    fn plans_draws_no_committed_trajectory_each_agents_last_or_all_of_them() {
        let (rec, scenario) = recording();
        let thin = |plans: PlansShown| {
            let fig = paths_figure(
                &rec,
                &scenario,
                &PathsExtra {
                    plans,
                    ..PathsExtra::default()
                },
            );
            let lines = fig
                .shapes
                .iter()
                .filter(|s| {
                    matches!(s, Shape::Line { style, .. }
                        if style.width == 1 && (style.colour.3 - COMMITTED_ALPHA).abs() < 1e-12)
                })
                .count();
            let labelled = fig.legend.iter().any(|e| e.label.contains("(thin)"));
            (lines, labelled)
        };
        let per_agent = |id| rec.trajectories.iter().filter(|t| t.agent == id).count();
        // Agent 1 committed a trajectory every tick, agent 2 none.
        assert!(per_agent(1) > 1 && per_agent(2) == 0);
        assert_eq!(thin(PlansShown::None), (0, false));
        assert_eq!(thin(PlansShown::Final), (1, true), "agent 1's last");
        assert_eq!(thin(PlansShown::All), (per_agent(1), true));
        assert_eq!(PathsExtra::default().plans, PlansShown::Final);
    }

    #[test]
    fn paths_svg_draws_extra_line_sets_and_snapshots_when_asked() {
        let (rec, scenario) = recording();
        let extra = PathsExtra {
            line_sets: vec![
                LineSet {
                    label: "planner tree".into(),
                    lines: vec![vec![[5.0, 5.0], [6.0, 6.0]]],
                    agent: None,
                },
                LineSet {
                    label: "tree of agent 2".into(),
                    lines: vec![vec![[7.0, 5.0], [8.0, 6.0]]],
                    agent: Some(scenario.agents[1].id),
                },
            ],
            snapshot_every: Some(2.0),
            ..PathsExtra::default()
        };
        let fig = paths_figure(&rec, &scenario, &extra);
        assert!(fig.legend.iter().any(|e| e.label == "planner tree"));
        // An agent's tree is tinted with its colour, line and legend alike; the other is grey.
        let style_of = |label: &str| {
            fig.legend
                .iter()
                .find(|e| e.label == label)
                .map(|e| e.swatch.clone())
        };
        let tinted = LineStyle::solid(series_colour(1).alpha(TREE_ALPHA), 1);
        // Not the style of the same agent's committed paths, which are drawn over it.
        assert_ne!(
            tinted,
            LineStyle::solid(series_colour(1).alpha(COMMITTED_ALPHA), 1)
        );
        assert_eq!(style_of("tree of agent 2"), Some(Swatch::Line(tinted)));
        assert_ne!(style_of("planner tree"), style_of("tree of agent 2"));
        assert!(fig.shapes.iter().any(
            |s| matches!(s, Shape::Line { points, style } if points[0] == [7.0, 5.0] && *style == tinted)
        ));
        assert!(fig.legend.iter().any(|e| e.label == "footprint every 2 s"));
        // Snapshots at 0, 2 and 4 s for both agents: four-corner areas in the agents' colours.
        let snapshots = fig
            .shapes
            .iter()
            .filter(|s| matches!(s, Shape::Area { points, fill: Some(f), .. } if points.len() == 4 && (f.3 - 0.15).abs() < 1e-9))
            .count();
        assert_eq!(snapshots, 6);
        let (svg, _) = render_figure(&fig, "test").expect("drawn");
        assert!(svg.contains("planner tree"));
    }

    #[test]
    fn a_formation_gets_its_error_plot_and_shape_marks_and_other_runs_do_not() {
        let (rec, scenario) = recording();
        assert!(formation_figure(&rec, &scenario).is_none());
        let text = format!(
            "{SCENARIO}[formation]\nleader = 1\nfollowers = [2]\nshape = \"slots\"\nslots = [[0.0, 4.0]]\n"
        );
        let with = scenarios::load_str(&text, "plot-test").expect("valid formation");
        let fig = formation_figure(&rec, &with).expect("a formation figure");
        // One error trace and the threshold line.
        let lines: Vec<&Shape> = fig
            .shapes
            .iter()
            .filter(|s| matches!(s, Shape::Line { .. }))
            .collect();
        assert_eq!(lines.len(), 2);
        let f = with.formation.as_ref().expect("formation");
        // Car 2 starts exactly in its slot (4 m to the leader's left) and drives faster.
        if let Shape::Line { points, .. } = lines[0] {
            assert!(points[0][1].abs() < 1e-9, "{:?}", points[0]);
            assert!(points.last().expect("points")[1] > 1.0);
        }
        let marks = formation_marks(&rec, f);
        assert_eq!(marks.len(), 2, "t = 0 and 5 s");
        assert_eq!(marks[0].len(), 2);
        let dir = temp_dir("formation");
        let written = write_run_plots(&rec, &with, &dir, PlansShown::Final).expect("drawn");
        assert!(written.iter().any(|p| p.ends_with(FORMATION_FILE)));
        let svg = std::fs::read_to_string(dir.join(FORMATION_FILE)).expect("written");
        let paths = std::fs::read_to_string(dir.join(PATHS_FILE)).expect("written");
        std::fs::remove_dir_all(&dir).expect("removed");
        assert!(svg.contains("distance from slot [m]") && svg.contains("follower 2"));
        assert!(paths.contains("formation every 5 s"));
    }

    #[test]
    fn speed_svg_has_a_speed_and_a_reference_line_per_agent_with_units() {
        let (rec, scenario) = recording();
        let fig = speed_figure(&rec, &scenario);
        let lines = fig
            .shapes
            .iter()
            .filter(|s| matches!(s, Shape::Line { .. }))
            .count();
        assert_eq!(lines, 4);
        // A panel per agent, each with its own speed and reference, on the same scales.
        let panels = speed_figures(&rec, &scenario);
        assert_eq!(panels.len(), 2);
        for (p, id) in panels.iter().zip([1, 2]) {
            assert_eq!(p.shapes.len(), 2);
            assert!(
                p.title.ends_with(&format!("agent {id} speed")),
                "{}",
                p.title
            );
            assert!(p.legend[0].label.starts_with(&format!("agent {id}:")));
        }
        assert_eq!(
            panels[0].aspect, panels[1].aspect,
            "one time and speed scale"
        );
        let dir = temp_dir("speed");
        let out = dir.join(SPEED_FILE);
        speed_svg(&rec, &scenario, &out).expect("drawn");
        let svg = std::fs::read_to_string(&out).expect("written");
        std::fs::remove_dir_all(&dir).expect("removed");
        for text in [
            "time t [s]",
            "speed [m/s]",
            "agent 1: speed v",
            "agent 2: reference v_ref",
        ] {
            assert!(svg.contains(text), "{text} missing");
        }
    }

    #[test]
    fn the_traces_come_from_active_cars_and_real_commands_only() {
        let (mut rec, _) = recording();
        rec.frames[0].cars[0].flags = 0;
        rec.commands.push(CommandRecord {
            tick: 200,
            time: 8.0,
            robot: 1,
            flags: Command::DONE,
            steer: 0.0,
            throttle: 0.0,
            v_ref: 0.0,
        });
        assert_eq!(driven_path(&rec, 1).len(), 125);
        assert_eq!(speed_trace(&rec, 2).len(), 126);
        assert_eq!(v_ref_trace(&rec, 1).len(), 126);
    }

    #[test]
    fn a_contact_over_several_frames_is_marked_once_where_it_began() {
        let (mut rec, scenario) = recording();
        assert!(collision_points(&rec, &scenario).is_empty());
        for f in &mut rec.frames[50..60] {
            let car1 = f.cars[0].state;
            f.cars[1].state = [car1[0], car1[1] + 1.0, 0.0, 1.0, 0.0];
        }
        let points = collision_points(&rec, &scenario);
        assert_eq!(points.len(), 1, "{points:?}");
        let fig = paths_figure(&rec, &scenario, &PathsExtra::default());
        assert!(fig.legend.iter().any(|e| e.label == "collision (1)"));
    }

    #[test]
    fn redraw_names_the_missing_recording() {
        let dir = temp_dir("missing");
        let err = redraw(&dir, PlansShown::Final)
            .expect_err("no recording")
            .to_string();
        std::fs::remove_dir_all(&dir).expect("removed");
        assert!(err.contains("recording.bin"), "{err}");
    }

    #[test]
    fn a_plot_into_a_missing_directory_fails_naming_the_file() {
        let (rec, scenario) = recording();
        let out = std::env::temp_dir()
            .join(format!("fleet-plot-no-such-dir-{}", std::process::id()))
            .join("paths.svg");
        let err = paths_svg(&rec, &scenario, &out, &PathsExtra::default())
            .expect_err("no directory")
            .to_string();
        assert!(err.contains("paths.svg"), "{err}");
    }

    #[test]
    fn stacked_panels_make_one_document_as_tall_as_both() {
        let (rec, scenario) = recording();
        let full = speed_figure(&rec, &scenario);
        let mut zoom = full.clone();
        zoom.aspect = Aspect::Free {
            plot_size: [900, 300],
            x_range: Some([0.0, 1.0]),
            y_range: None,
        };
        let (svg, layouts) = render_panels(&[full, zoom], "test").expect("drawn");
        assert_eq!(layouts.len(), 2);
        assert_eq!(
            attr(&svg, "height"),
            Some(layouts[0].size[1] + layouts[1].size[1])
        );
    }
}
