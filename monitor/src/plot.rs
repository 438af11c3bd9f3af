//! Plots of a run, as SVG: `paths.svg` (the map) and `speed.svg` (speed against time).
//!
//! The only inputs are a [`Recording`] and the [`Scenario`] it carries (parse
//! `recording.scenario` with `scenarios::load_str`), so the monitor draws them at the end of a
//! run and `fleet plot DIR` redraws them from `DIR/recording.bin` alone ([`redraw`]).
//!
//! Each figure is described as a [`Figure`] of the toolkit in [`crate::figure`] (re-exported
//! here) and written by it: [`paths_svg`], [`speed_svg`] and the formation's error plot are the
//! run's standard figures.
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

/// Extra things [`paths_svg`] can draw.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PathsExtra {
    /// Which committed trajectories to draw.
    pub plans: PlansShown,
    /// Extra line sets (e.g. a planner tree), drawn very thin under the agents' paths (grey, or
    /// tinted with their agent's colour), each with a legend entry.
    pub line_sets: Vec<LineSet>,
    /// Draw every agent's footprint at t = 0, N, 2N, ... seconds (e.g. to show a formation).
    pub snapshot_every: Option<f64>,
}

/// A labelled set of polylines.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LineSet {
    /// Legend text.
    pub label: String,
    /// The polylines, in metres.
    pub lines: Vec<Vec<[f64; 2]>>,
    /// The agent it belongs to (a planner tree): drawn in a faint tint of that agent's colour
    /// rather than grey, so each agent's tree can be told from the others'.
    pub agent: Option<u32>,
}

/// Width of a driven path in `paths.svg`, pixels.
pub const DRIVEN_WIDTH: u32 = 3;

/// Opacity of the committed paths in `paths.svg`, over the agent's colour.
const COMMITTED_ALPHA: f64 = 0.35;

/// Opacity of a planner tree (a [`LineSet`] of an agent), fainter than its committed paths,
/// which are drawn over it in the same colour and width: at the same opacity the two could not
/// be told apart.
const TREE_ALPHA: f64 = 0.15;

/// One agent's driven path from the truth frames: rear-axle (x, y) while the car is active.
pub fn driven_path(rec: &Recording, id: u32) -> Vec<[f64; 2]> {
    rec.frames
        .iter()
        .flat_map(|f| {
            f.cars
                .iter()
                .filter(|c| c.id == id && c.flags & StateFlags::ACTIVE != 0)
        })
        .map(|c| [c.state[0], c.state[1]])
        .collect()
}

/// One agent's speed against time from the truth frames: (t, v) while the car is active.
pub fn speed_trace(rec: &Recording, id: u32) -> Vec<[f64; 2]> {
    rec.frames
        .iter()
        .flat_map(|f| {
            f.cars
                .iter()
                .filter(|c| c.id == id && c.flags & StateFlags::ACTIVE != 0)
                .map(move |c| [f.time, c.state[3]])
        })
        .collect()
}

/// One agent's commanded reference speed against time: (t, v_ref) of its commands (not its
/// hello or its final "done").
pub fn v_ref_trace(rec: &Recording, id: u32) -> Vec<[f64; 2]> {
    rec.commands
        .iter()
        .filter(|c| c.robot == id && c.flags & (Command::HELLO | Command::DONE) == 0)
        .map(|c| [c.time, c.v_ref])
        .collect()
}

/// Where collisions began: the monitor's own checks ([`crate::check::Checker`]) replayed over
/// the recorded frames, one point per contact at its first tick (as `report.json` lists them).
pub fn collision_points(rec: &Recording, scenario: &Scenario) -> Vec<[f64; 2]> {
    let checker = Checker::new(scenario);
    let mut touching: BTreeSet<(u32, Other)> = BTreeSet::new();
    let mut out = Vec::new();
    for f in &rec.frames {
        let cars: Vec<CarPose> = f
            .cars
            .iter()
            .map(|c| CarPose {
                id: c.id,
                x: c.state[0],
                y: c.state[1],
                theta: c.state[2],
                v: c.state[3],
                active: c.flags & StateFlags::ACTIVE != 0,
            })
            .collect();
        let check = checker.check(&cars, f.time);
        let now: BTreeSet<(u32, Other)> =
            check.contacts.iter().map(|c| (c.agent, c.other)).collect();
        out.extend(
            check
                .contacts
                .iter()
                .filter(|c| !touching.contains(&(c.agent, c.other)))
                .map(|c| c.at),
        );
        touching = now;
    }
    out
}

/// The last simulated time of the recording (0 if it has no frames).
fn end_time(rec: &Recording) -> f64 {
    rec.frames.last().map_or(0.0, |f| f.time)
}

/// The car state of `id` in the frame nearest to time `t`.
fn state_near(rec: &Recording, id: u32, t: f64) -> Option<[f64; 5]> {
    let k = rec.frames.partition_point(|f| f.time < t);
    let candidates = [k.checked_sub(1), Some(k)];
    candidates
        .iter()
        .flatten()
        .filter_map(|&i| rec.frames.get(i))
        .min_by(|a, b| (a.time - t).abs().total_cmp(&(b.time - t).abs()))
        .and_then(|f| {
            f.cars
                .iter()
                .find(|c| c.id == id && c.flags & StateFlags::ACTIVE != 0)
        })
        .map(|c| c.state)
}

/// Outlines drawn along a moving obstacle's trail, at even times up to the run's end.
const TRAIL_MARKS: usize = 4;

/// The time of the `k`-th trail outline (0: the start).
fn trail_time(t_end: f64, k: usize) -> f64 {
    t_end * k as f64 / TRAIL_MARKS as f64
}

/// Seconds between the samples of two driven paths that [`passing_point`] compares.
const PASSING_SAMPLE: f64 = 0.2;

/// Paths farther apart than this everywhere do not meet, m.
const PASSING_RANGE: f64 = 3.0;

/// Where car `by` came closest to a place car `to` had been at earlier, if within
/// [`PASSING_RANGE`]: that place on `by`'s path, and how many seconds later `by` came.
fn passing_point(rec: &Recording, by: u32, to: u32) -> Option<([f64; 2], f64)> {
    let sampled = |id: u32| {
        let mut out: Vec<(f64, [f64; 2])> = Vec::new();
        for f in &rec.frames {
            if out.last().is_some_and(|(t, _)| f.time - t < PASSING_SAMPLE) {
                continue;
            }
            if let Some(c) = active_car(f, id) {
                out.push((f.time, [c.state[0], c.state[1]]));
            }
        }
        out
    };
    let (mine, theirs) = (sampled(by), sampled(to));
    let mut best: Option<(f64, [f64; 2], f64)> = None;
    for &(t, p) in &mine {
        for &(u, q) in theirs.iter().take_while(|(u, _)| *u < t) {
            let d = (p[0] - q[0]).hypot(p[1] - q[1]);
            if d < PASSING_RANGE && best.is_none_or(|b| d < b.0) {
                best = Some((d, p, t - u));
            }
        }
    }
    best.map(|(_, at, later)| (at, later))
}

/// A car that moved less than this since its last footprint drawn at an instant is not drawn
/// again, m.
const INSTANT_MOVED: f64 = 0.5;

/// A time as marked on `paths.svg`.
fn time_mark(t: f64) -> String {
    format!("{t:.1} s")
}

/// Most committed trajectories drawn per agent; above this every k-th one is drawn.
const MAX_TRAJECTORIES_DRAWN: usize = 80;

/// The figure of `paths.svg` (module doc), without writing it.
pub fn paths_figure(rec: &Recording, scenario: &Scenario, extra: &PathsExtra) -> Figure {
    let b = &scenario.world.bounds;
    let pad = 0.02 * b.width().max(b.height());
    let view = [b.xmin - pad, b.ymin - pad, b.xmax + pad, b.ymax + pad];
    let t_end = end_time(rec);
    let mut shapes = Vec::new();
    let mut legend = Vec::new();

    shapes.push(Shape::Area {
        points: vec![
            [b.xmin, b.ymin],
            [b.xmax, b.ymin],
            [b.xmax, b.ymax],
            [b.xmin, b.ymax],
        ],
        fill: None,
        outline: Some(LineStyle::solid(Rgba::BLACK, 2)),
    });
    legend.push(LegendEntry::line(
        "world bounds",
        LineStyle::solid(Rgba::BLACK, 2),
    ));

    let obstacle_fill = Rgba(150, 150, 150, 0.85);
    let obstacle_edge = LineStyle::solid(Rgba(70, 70, 70, 1.0), 1);
    let moving_fill = Rgba(205, 133, 63, 0.75);
    let moving_edge = LineStyle::solid(Rgba(139, 69, 19, 1.0), 1);
    let head = 0.02 * b.width().max(b.height());
    let mut any_static = false;
    let mut any_moving = false;
    for o in &scenario.obstacles {
        if o.is_moving() {
            any_moving = true;
            for k in 1..=TRAIL_MARKS {
                let t = trail_time(t_end, k);
                let shift = [o.velocity[0] * t, o.velocity[1] * t];
                let a = 0.75 - 0.1 * k as f64;
                shapes.push(Shape::Area {
                    points: obstacle_outline(&o.shape, shift),
                    fill: None,
                    outline: Some(LineStyle::dashed(moving_edge.colour.alpha(a), 1)),
                });
                // Its time, to match against the cars' marks at the same times: a driven
                // path crossing a trail is only a collision if the times agree.
                let c = o.center_at(t);
                shapes.push(Shape::Label {
                    at: [c[0] + o.bounding_radius(), c[1]],
                    text: time_mark(t),
                    colour: moving_edge.colour,
                    size: 11,
                });
            }
            shapes.push(Shape::Area {
                points: obstacle_outline(&o.shape, [0.0, 0.0]),
                fill: Some(moving_fill),
                outline: Some(moving_edge),
            });
            shapes.extend(arrow(
                o.center_at(0.0),
                o.center_at(t_end),
                head,
                LineStyle::solid(moving_edge.colour, 2),
            ));
        } else {
            any_static = true;
            shapes.push(Shape::Area {
                points: obstacle_outline(&o.shape, [0.0, 0.0]),
                fill: Some(obstacle_fill),
                outline: Some(obstacle_edge),
            });
        }
    }
    if any_static {
        legend.push(LegendEntry {
            label: "obstacle".into(),
            swatch: Swatch::Area {
                fill: Some(obstacle_fill),
                outline: Some(obstacle_edge),
            },
        });
    }
    if any_moving {
        legend.push(LegendEntry {
            label: "moving obstacle at t = 0".into(),
            swatch: Swatch::Area {
                fill: Some(moving_fill),
                outline: Some(moving_edge),
            },
        });
        legend.push(LegendEntry {
            label: format!("its trail to t = {t_end:.0} s"),
            swatch: Swatch::Area {
                fill: None,
                outline: Some(LineStyle::dashed(moving_edge.colour.alpha(0.6), 1)),
            },
        });
    }

    let grey = LineStyle::solid(Rgba(120, 120, 120, 0.45), 1);
    for set in &extra.line_sets {
        let extra_style = set
            .agent
            .and_then(|id| scenario.agents.iter().position(|a| a.id == id))
            .map_or(grey, |i| {
                LineStyle::solid(series_colour(i).alpha(TREE_ALPHA), 1)
            });
        for line in &set.lines {
            shapes.push(Shape::Line {
                points: line.clone(),
                style: extra_style,
            });
        }
        legend.push(LegendEntry::line(set.label.clone(), extra_style));
    }

    let route_style = LineStyle::dashed(Rgba::DARK, 1);
    let mut any_route = false;
    for a in &scenario.agents {
        if let Some(route) = &a.route {
            any_route = true;
            let mut pts = vec![[a.start.x, a.start.y]];
            pts.extend(route.iter().copied());
            shapes.push(Shape::Line {
                points: pts.clone(),
                style: route_style,
            });
            for p in &pts[1..] {
                shapes.push(Shape::Marker {
                    at: *p,
                    kind: MarkerKind::Dot,
                    size: 3,
                    colour: Rgba::DARK,
                });
            }
        }
    }
    if any_route {
        legend.push(LegendEntry::line("reference route", route_style));
    }

    for (i, a) in scenario.agents.iter().enumerate() {
        let colour = series_colour(i);
        let mine: Vec<_> = rec
            .trajectories
            .iter()
            .filter(|t| t.agent == a.id && t.points.len() >= 2)
            .collect();
        let drawn: Vec<_> = match extra.plans {
            PlansShown::None => Vec::new(),
            PlansShown::Final => mine.last().into_iter().collect(),
            PlansShown::All => {
                let every = mine.len().div_ceil(MAX_TRAJECTORIES_DRAWN).max(1);
                mine.iter().step_by(every).collect()
            }
        };
        for t in drawn {
            let pts: Vec<[f64; 2]> = t.points.iter().map(|p| [p[1], p[2]]).collect();
            shapes.push(Shape::Line {
                points: pts,
                style: LineStyle::solid(colour.alpha(COMMITTED_ALPHA), 1),
            });
        }
    }
    // Line kinds in grey: each agent's are drawn in its colour (its own entry below).
    let plans_label = match extra.plans {
        PlansShown::None => None,
        PlansShown::Final => Some("final committed plan (thin)"),
        PlansShown::All => Some("committed paths (thin)"),
    };
    if let Some(label) = plans_label.filter(|_| !rec.trajectories.is_empty()) {
        legend.push(LegendEntry::line(
            label,
            LineStyle::solid(Rgba::DARK.alpha(0.5), 1),
        ));
    }
    legend.push(LegendEntry::line(
        "driven path (thick)",
        LineStyle::solid(Rgba::DARK, DRIVEN_WIDTH),
    ));

    if let Some(every) = extra.snapshot_every.filter(|e| e.is_finite() && *e > 0.0) {
        let n = ((t_end / every).floor() as usize).min(500);
        for (i, a) in scenario.agents.iter().enumerate() {
            let fp = Footprint::new(&a.vehicle);
            for k in 0..=n {
                if let Some(s) = state_near(rec, a.id, k as f64 * every) {
                    shapes.push(Shape::Area {
                        points: fp.at(s[0], s[1], s[2]).corners().to_vec(),
                        fill: Some(series_colour(i).alpha(0.15)),
                        outline: Some(LineStyle::solid(series_colour(i), 1)),
                    });
                }
            }
        }
        legend.push(LegendEntry {
            label: format!("footprint every {every} s"),
            swatch: Swatch::Area {
                fill: Some(Rgba::GREY.alpha(0.15)),
                outline: Some(LineStyle::solid(Rgba::DARK, 1)),
            },
        });
    }

    let mut any_instant = false;
    for (i, a) in scenario.agents.iter().enumerate() {
        let colour = series_colour(i);
        shapes.push(Shape::Line {
            points: driven_path(rec, a.id),
            style: LineStyle::solid(colour, DRIVEN_WIDTH),
        });
        if extra
            .snapshot_every
            .is_none_or(|e| !(e.is_finite() && e > 0.0))
        {
            // The car at the instants the moving obstacles' outlines are drawn at, each
            // labelled with its time: who was where when (a still car is drawn once).
            let fp = Footprint::new(&a.vehicle);
            let mut last: Option<[f64; 2]> = Some([a.start.x, a.start.y]);
            for k in 1..=TRAIL_MARKS {
                let t = trail_time(t_end, k);
                let Some(s) = state_near(rec, a.id, t) else {
                    continue;
                };
                if last.is_some_and(|p| (p[0] - s[0]).hypot(p[1] - s[1]) < INSTANT_MOVED) {
                    continue;
                }
                last = Some([s[0], s[1]]);
                let at = fp.at(s[0], s[1], s[2]);
                shapes.push(Shape::Area {
                    points: at.corners().to_vec(),
                    fill: Some(colour.alpha(0.22)),
                    outline: Some(LineStyle::solid(colour, 1)),
                });
                let c = at.center();
                shapes.push(Shape::Label {
                    at: [c[0] + at.bounding_radius() + 0.2, c[1]],
                    text: time_mark(t),
                    colour,
                    size: 11,
                });
                any_instant = true;
            }
        }
        shapes.push(Shape::Area {
            points: circle_points([a.goal.x, a.goal.y], a.goal.radius),
            fill: Some(colour.alpha(0.12)),
            outline: Some(LineStyle::dashed(colour, 2)),
        });
        shapes.push(Shape::Marker {
            at: [a.goal.x, a.goal.y],
            kind: MarkerKind::Cross,
            size: 4,
            colour,
        });
        let fp = Footprint::new(&a.vehicle).at(a.start.x, a.start.y, a.start.theta);
        shapes.push(Shape::Area {
            points: fp.corners().to_vec(),
            fill: Some(colour.alpha(0.45)),
            outline: Some(LineStyle::solid(Rgba::BLACK, 1)),
        });
        let c = fp.center();
        shapes.push(Shape::Label {
            at: [c[0] + fp.bounding_radius() + 0.3, c[1]],
            text: a.id.to_string(),
            colour: Rgba::BLACK,
            size: 14,
        });
    }
    if any_instant {
        legend.push(LegendEntry {
            label: "footprint at the time beside it".into(),
            swatch: Swatch::Area {
                fill: Some(Rgba::GREY.alpha(0.22)),
                outline: Some(LineStyle::solid(Rgba::DARK, 1)),
            },
        });
    }
    legend.push(LegendEntry {
        label: "start footprint".into(),
        swatch: Swatch::Area {
            fill: Some(Rgba::GREY.alpha(0.45)),
            outline: Some(LineStyle::solid(Rgba::BLACK, 1)),
        },
    });
    legend.push(LegendEntry {
        label: "goal region".into(),
        swatch: Swatch::Area {
            fill: Some(Rgba::GREY.alpha(0.12)),
            outline: Some(LineStyle::dashed(Rgba::DARK, 2)),
        },
    });
    let marked = [
        (
            EventKind::CollisionWarning,
            Rgba(230, 120, 0, 1.0),
            "collision warning",
        ),
        (
            EventKind::EmergencyStop,
            Rgba(20, 20, 20, 1.0),
            "emergency stop",
        ),
    ];
    for (kind, colour, name) in marked {
        let at: Vec<[f64; 2]> = rec
            .events
            .iter()
            .filter(|e| e.kind == kind as u32)
            .map(|e| [e.pose[0], e.pose[1]])
            .collect();
        shapes.extend(at.iter().map(|&at| Shape::Marker {
            at,
            kind: MarkerKind::Triangle,
            size: 7,
            colour,
        }));
        if !at.is_empty() {
            legend.push(LegendEntry {
                label: format!("{name} ({})", at.len()),
                swatch: Swatch::Marker {
                    kind: MarkerKind::Triangle,
                    colour,
                },
            });
        }
    }
    // Who gave way to whom: for each pair that a yield names, the place where the car that
    // gave way passed closest to where the other had been before it, in its colour and
    // labelled with how much later it came there (the yield's own pose, at the time it was
    // decided, when their paths never meet).
    let mut pairs: Vec<(u32, u32)> = Vec::new();
    let mut yields = 0;
    for e in rec
        .events
        .iter()
        .filter(|e| e.kind == EventKind::Yield as u32)
    {
        yields += 1;
        if !pairs.contains(&(e.agent, e.other)) {
            pairs.push((e.agent, e.other));
        }
    }
    for (k, &(by, to)) in pairs.iter().enumerate() {
        let colour = scenario
            .agents
            .iter()
            .position(|a| a.id == by)
            .map_or(Rgba::DARK, series_colour);
        let (at, text) =
            match passing_point(rec, by, to) {
                Some((at, later)) => (at, format!("{by} → {to} +{later:.1} s")),
                None => {
                    let Some(e) = rec.events.iter().find(|e| {
                        e.kind == EventKind::Yield as u32 && e.agent == by && e.other == to
                    }) else {
                        continue;
                    };
                    (
                        [e.pose[0], e.pose[1]],
                        format!("{by} → {to} (from {})", time_mark(e.time)),
                    )
                }
            };
        shapes.push(Shape::Marker {
            at,
            kind: MarkerKind::Dot,
            size: 5,
            colour,
        });
        // Alternately below and above the mark, as crossings crowd together.
        let dy = if k % 2 == 0 { -0.7 } else { 0.7 };
        shapes.push(Shape::Label {
            at: [at[0] + 0.5, at[1] + dy],
            text,
            colour,
            size: 11,
        });
    }
    if !pairs.is_empty() {
        legend.push(LegendEntry {
            label: format!("A → B: A gave way to B ({yields})"),
            swatch: Swatch::Marker {
                kind: MarkerKind::Dot,
                colour: Rgba::DARK,
            },
        });
    }
    let collisions = collision_points(rec, scenario);
    let collision_colour = Rgba(220, 0, 0, 1.0);
    for at in &collisions {
        shapes.push(Shape::Marker {
            at: *at,
            kind: MarkerKind::Cross,
            size: 8,
            colour: collision_colour,
        });
    }
    if !collisions.is_empty() {
        legend.push(LegendEntry {
            label: format!("collision ({})", collisions.len()),
            swatch: Swatch::Marker {
                kind: MarkerKind::Cross,
                colour: collision_colour,
            },
        });
    }
    if let Some(f) = &scenario.formation {
        let style = LineStyle::dashed(Rgba(40, 40, 40, 0.8), 1);
        let shapes_before = shapes.len();
        for pts in formation_marks(rec, f) {
            shapes.push(Shape::Line { points: pts, style });
        }
        if shapes.len() > shapes_before {
            legend.push(LegendEntry::line(
                format!("formation every {FORMATION_MARK_EVERY} s"),
                style,
            ));
        }
    }
    for (i, a) in scenario.agents.iter().enumerate() {
        legend.push(LegendEntry::line(
            format!("agent {}", a.id),
            LineStyle::solid(series_colour(i), DRIVEN_WIDTH),
        ));
    }

    Figure {
        title: format!("{}: paths", scenario.name),
        x_desc: "x [m]".into(),
        y_desc: "y [m]".into(),
        aspect: Aspect::Equal { view },
        shapes,
        legend,
    }
}

/// Draws `paths.svg` (module doc) to `out`.
pub fn paths_svg(
    rec: &Recording,
    scenario: &Scenario,
    out: &Path,
    extra: &PathsExtra,
) -> Result<(), PlotError> {
    write_figure(&paths_figure(rec, scenario, extra), out)?;
    Ok(())
}

/// The figure of `speed.svg`, without writing it.
pub fn speed_figure(rec: &Recording, scenario: &Scenario) -> Figure {
    let mut shapes = Vec::new();
    let mut legend = Vec::new();
    for (i, a) in scenario.agents.iter().enumerate() {
        let colour = series_colour(i);
        let v = LineStyle::solid(colour, 2);
        let v_ref = LineStyle::dashed(colour, 1);
        shapes.push(Shape::Line {
            points: v_ref_trace(rec, a.id),
            style: v_ref,
        });
        shapes.push(Shape::Line {
            points: speed_trace(rec, a.id),
            style: v,
        });
        legend.push(LegendEntry::line(format!("agent {}: speed v", a.id), v));
        legend.push(LegendEntry::line(
            format!("agent {}: reference v_ref", a.id),
            v_ref,
        ));
    }
    let v_top = shapes
        .iter()
        .flat_map(shape_points)
        .map(|p| p[1])
        .filter(|v| v.is_finite())
        .fold(0.0, f64::max);
    let t_end = end_time(rec).max(1e-3);
    Figure {
        title: format!("{}: speed", scenario.name),
        x_desc: "time t [s]".into(),
        y_desc: "speed [m/s]".into(),
        aspect: Aspect::Free {
            plot_size: [900, 420],
            x_range: Some([0.0, t_end]),
            y_range: Some([0.0, (1.1 * v_top).max(0.5)]),
        },
        shapes,
        legend,
    }
}

/// Height of one agent's panel in `speed.svg`, pixels.
const SPEED_PANEL_HEIGHT: u32 = 150;

/// [`speed_figure`] as one panel per agent, each with its own two lines and legend, all on
/// the same axes' ranges.
pub fn speed_figures(rec: &Recording, scenario: &Scenario) -> Vec<Figure> {
    let all = speed_figure(rec, scenario);
    let Aspect::Free {
        x_range, y_range, ..
    } = all.aspect
    else {
        return vec![all];
    };
    // speed_figure pushes two lines and two legend entries per agent, in agent order.
    scenario
        .agents
        .iter()
        .enumerate()
        .map(|(i, a)| Figure {
            title: format!("{}: agent {} speed", scenario.name, a.id),
            x_desc: all.x_desc.clone(),
            y_desc: all.y_desc.clone(),
            aspect: Aspect::Free {
                plot_size: [900, SPEED_PANEL_HEIGHT],
                x_range,
                y_range,
            },
            shapes: all.shapes[2 * i..2 * i + 2].to_vec(),
            legend: all.legend[2 * i..2 * i + 2].to_vec(),
        })
        .collect()
}

/// Draws `speed.svg` (module doc) to `out`: each agent's speed and reference speed against
/// time, a panel each.
pub fn speed_svg(rec: &Recording, scenario: &Scenario, out: &Path) -> Result<(), PlotError> {
    write_panels(&speed_figures(rec, scenario), out)?;
    Ok(())
}

/// Car `id` of a truth frame, while it is in the environment.
fn active_car(frame: &crate::recording::Frame, id: u32) -> Option<&crate::recording::CarRecord> {
    frame
        .cars
        .iter()
        .find(|c| c.id == id && c.flags & StateFlags::ACTIVE != 0)
}

/// The shape of the formation every [`FORMATION_MARK_EVERY`] s: a polyline from the first
/// follower through the leader to the others, at the cars' true positions (where all are in the
/// environment).
pub fn formation_marks(rec: &Recording, f: &scenarios::formation::Formation) -> Vec<Vec<[f64; 2]>> {
    let mut next = 0.0;
    let mut marks = Vec::new();
    for frame in &rec.frames {
        if frame.time + 1e-9 < next {
            continue;
        }
        let at = |id: u32| active_car(frame, id).map(|c| [c.state[0], c.state[1]]);
        let (Some(leader), Some(followers)) = (
            at(f.leader),
            f.followers
                .iter()
                .map(|&id| at(id))
                .collect::<Option<Vec<_>>>(),
        ) else {
            continue;
        };
        next = frame.time + FORMATION_MARK_EVERY;
        let mut line = Vec::new();
        for (k, p) in followers.iter().enumerate() {
            if k % 2 == 0 {
                line.push(*p);
            }
        }
        line.reverse();
        line.push(leader);
        for (k, p) in followers.iter().enumerate() {
            if k % 2 == 1 {
                line.push(*p);
            }
        }
        marks.push(line);
    }
    marks
}

/// Each follower's formation error against time, from the truth frames (`formation.svg`).
pub fn formation_figure(rec: &Recording, scenario: &Scenario) -> Option<Figure> {
    let f = scenario.formation.as_ref()?;
    let mut shapes = Vec::new();
    let mut legend = Vec::new();
    for (k, &id) in f.followers.iter().enumerate() {
        let trace: Vec<[f64; 2]> = rec
            .frames
            .iter()
            .filter_map(|frame| {
                let (l, me) = (
                    active_car(frame, f.leader)?.state,
                    active_car(frame, id)?.state,
                );
                let e = crate::formation::formation_error(
                    [l[0], l[1], l[2]],
                    [me[0], me[1]],
                    f.slots[k],
                );
                Some([frame.time, e])
            })
            .collect();
        let i = scenario.agents.iter().position(|a| a.id == id).unwrap_or(k);
        let style = LineStyle::solid(series_colour(i), 2);
        shapes.push(Shape::Line {
            points: trace,
            style,
        });
        legend.push(LegendEntry::line(format!("follower {id}"), style));
    }
    let t_end = end_time(rec).max(1e-3);
    let threshold = LineStyle::dashed(Rgba::BLACK, 1);
    shapes.push(Shape::Line {
        points: vec![
            [0.0, crate::formation::REFORM_THRESHOLD],
            [t_end, crate::formation::REFORM_THRESHOLD],
        ],
        style: threshold,
    });
    legend.push(LegendEntry::line(
        format!(
            "in formation below {} m",
            crate::formation::REFORM_THRESHOLD
        ),
        threshold,
    ));
    let top = shapes
        .iter()
        .flat_map(shape_points)
        .map(|p| p[1])
        .filter(|v| v.is_finite())
        .fold(0.0, f64::max);
    Some(Figure {
        title: format!("{}: formation error", scenario.name),
        x_desc: "time t [s]".into(),
        y_desc: "distance from slot [m]".into(),
        aspect: Aspect::Free {
            plot_size: [900, 420],
            x_range: Some([0.0, t_end]),
            y_range: Some([0.0, (1.1 * top).max(1.5)]),
        },
        shapes,
        legend,
    })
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
