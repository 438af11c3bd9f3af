//! `paths.svg`: every car's driven path over the map, with its labelled instants, the
//! committed plans (`--plans`), the planners' trees, collisions and who gave way to whom.

use super::*;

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
pub(super) const COMMITTED_ALPHA: f64 = 0.35;

/// Opacity of a planner tree (a [`LineSet`] of an agent), fainter than its committed paths,
/// which are drawn over it in the same colour and width: at the same opacity the two could not
/// be told apart.
pub(super) const TREE_ALPHA: f64 = 0.15;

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
pub(super) fn end_time(rec: &Recording) -> f64 {
    rec.frames.last().map_or(0.0, |f| f.time)
}

/// The car state of `id` in the frame nearest to time `t`.
pub(super) fn state_near(rec: &Recording, id: u32, t: f64) -> Option<[f64; 5]> {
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
pub(super) const TRAIL_MARKS: usize = 4;

/// The time of the `k`-th trail outline (0: the start).
pub(super) fn trail_time(t_end: f64, k: usize) -> f64 {
    t_end * k as f64 / TRAIL_MARKS as f64
}

/// Seconds between the samples of two driven paths that [`passing_point`] compares.
pub(super) const PASSING_SAMPLE: f64 = 0.2;

/// Paths farther apart than this everywhere do not meet, m.
pub(super) const PASSING_RANGE: f64 = 3.0;

/// Where car `by` came closest to a place car `to` had been at earlier, if within
/// [`PASSING_RANGE`]: that place on `by`'s path, and how many seconds later `by` came.
pub(super) fn passing_point(rec: &Recording, by: u32, to: u32) -> Option<([f64; 2], f64)> {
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
pub(super) const INSTANT_MOVED: f64 = 0.5;

/// A time as marked on `paths.svg`.
pub(super) fn time_mark(t: f64) -> String {
    format!("{t:.1} s")
}

/// Most committed trajectories drawn per agent; above this every k-th one is drawn.
pub(super) const MAX_TRAJECTORIES_DRAWN: usize = 80;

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
