//! `paths.svg`'s map layers: the world bounds, obstacles and their trails, extra line sets
//! (planner trees) and reference routes.

use super::super::*;
use super::*;

/// The world bounds.
pub(super) fn bounds(layers: &mut Layers, scenario: &Scenario) {
    let Layers { shapes, legend } = layers;
    let b = &scenario.world.bounds;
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
}

/// Obstacles: static ones filled grey, moving ones filled at their start with a fading
/// outline trail, each outline labelled with its time, and an arrow from start to end.
pub(super) fn obstacles(layers: &mut Layers, scenario: &Scenario, t_end: f64) {
    let Layers { shapes, legend } = layers;
    let b = &scenario.world.bounds;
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
}

/// Extra line sets, very thin: grey, or tinted with their agent's colour.
pub(super) fn line_sets(layers: &mut Layers, scenario: &Scenario, sets: &[LineSet]) {
    let Layers { shapes, legend } = layers;
    let grey = LineStyle::solid(Rgba(120, 120, 120, 0.45), 1);
    for set in sets {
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
}

/// Each route agent's reference route, dashed, its waypoints marked.
pub(super) fn routes(layers: &mut Layers, scenario: &Scenario) {
    let Layers { shapes, legend } = layers;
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
}
