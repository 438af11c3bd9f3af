//! `paths.svg`'s car layers: committed plans, footprint snapshots, driven paths with the
//! footprints at labelled instants, goal regions and start footprints, and the agents' legend.

use super::super::*;
use super::*;

/// Each agent's committed trajectories as `plans` asks, thin and faded in its colour.
pub(super) fn plans(layers: &mut Layers, rec: &Recording, scenario: &Scenario, plans: PlansShown) {
    let Layers { shapes, legend } = layers;
    for (i, a) in scenario.agents.iter().enumerate() {
        let colour = series_colour(i);
        let mine: Vec<_> = rec
            .trajectories
            .iter()
            .filter(|t| t.agent == a.id && t.points.len() >= 2)
            .collect();
        let drawn: Vec<_> = match plans {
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
    let plans_label = match plans {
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
}

/// Every agent's footprint every `every` seconds (to show a formation), in place of the
/// labelled instants.
pub(super) fn snapshots(
    layers: &mut Layers,
    rec: &Recording,
    scenario: &Scenario,
    every: f64,
    t_end: f64,
) {
    let Layers { shapes, legend } = layers;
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

/// Each agent's driven path, thick in its colour; its footprint at the trail times, each
/// labelled (when `instants`); its goal region and its start footprint with its id.
pub(super) fn cars(
    layers: &mut Layers,
    rec: &Recording,
    scenario: &Scenario,
    instants: bool,
    t_end: f64,
) {
    let Layers { shapes, legend } = layers;
    let mut any_instant = false;
    for (i, a) in scenario.agents.iter().enumerate() {
        let colour = series_colour(i);
        shapes.push(Shape::Line {
            points: driven_path(rec, a.id),
            style: LineStyle::solid(colour, DRIVEN_WIDTH),
        });
        if instants {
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
}

/// One legend entry per agent, in its colour.
pub(super) fn agent_legend(layers: &mut Layers, scenario: &Scenario) {
    for (i, a) in scenario.agents.iter().enumerate() {
        layers.legend.push(LegendEntry::line(
            format!("agent {}", a.id),
            LineStyle::solid(series_colour(i), DRIVEN_WIDTH),
        ));
    }
}
