//! Figs 8 to 10 of the tracking experiment: the driven paths over the route, speed against
//! time, and distance from the route against time.

use super::*;

/// One finished run: its variant, samples and numbers.
#[derive(Debug, Clone)]
pub struct RunData {
    /// The variant.
    pub variant: Variant,
    /// Its samples.
    pub samples: Vec<Sample>,
    /// Its numbers.
    pub numbers: RunNumbers,
}

/// Fig. 8: every run's driven path over the reference route, equal aspect.
pub fn fig8(route: &RefPath, scenario: &Scenario, runs: &[RunData]) -> Figure {
    let mut shapes = Vec::new();
    let mut legend = Vec::new();
    let (mut x0, mut y0, mut x1, mut y1) = (
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    );
    let driven = runs
        .iter()
        .flat_map(|r| r.samples.iter().map(|s| [s.x, s.y]));
    for p in route.points().iter().copied().chain(driven) {
        x0 = x0.min(p[0]);
        y0 = y0.min(p[1]);
        x1 = x1.max(p[0]);
        y1 = y1.max(p[1]);
    }
    let end = route.points().last().copied().unwrap_or([0.0, 0.0]);
    let reference = LineStyle::dashed(Rgba::BLACK, 2);
    shapes.push(Shape::Line {
        points: route.points().to_vec(),
        style: reference,
    });
    for p in route.points() {
        shapes.push(Shape::Marker {
            at: *p,
            kind: MarkerKind::Dot,
            size: 4,
            colour: Rgba::BLACK,
        });
    }
    legend.push(LegendEntry::line("reference route", reference));
    for (i, r) in runs.iter().enumerate() {
        let style = run_style(i, &r.variant);
        shapes.push(Shape::Line {
            points: r.samples.iter().map(|s| [s.x, s.y]).collect(),
            style,
        });
        legend.push(LegendEntry::line(r.variant.label(), style));
    }
    shapes.push(Shape::Area {
        points: plot::circle_points(end, END_RADIUS),
        fill: None,
        outline: Some(LineStyle::solid(Rgba::DARK, 1)),
    });
    legend.push(LegendEntry {
        label: format!("end region ({END_RADIUS} m)"),
        swatch: Swatch::Area {
            fill: None,
            outline: Some(LineStyle::solid(Rgba::DARK, 1)),
        },
    });
    if let [agent] = &scenario.agents[..] {
        let fp = scenarios::geometry::Footprint::new(&agent.vehicle).at(
            agent.start.x,
            agent.start.y,
            agent.start.theta,
        );
        shapes.push(Shape::Area {
            points: fp.corners().to_vec(),
            fill: Some(Rgba::GREY.alpha(0.4)),
            outline: Some(LineStyle::solid(Rgba::BLACK, 1)),
        });
        legend.push(LegendEntry {
            label: format!(
                "start ({}, {}), {:.2} rad, {} m/s",
                agent.start.x, agent.start.y, agent.start.theta, agent.start.speed
            ),
            swatch: Swatch::Area {
                fill: Some(Rgba::GREY.alpha(0.4)),
                outline: Some(LineStyle::solid(Rgba::BLACK, 1)),
            },
        });
    }
    let pad = 3.0;
    Figure {
        title: "Fig. 8: driven paths over the reference route".into(),
        x_desc: "x [m]".into(),
        y_desc: "y [m]".into(),
        aspect: Aspect::Equal {
            view: [x0 - pad, y0 - pad, x1 + pad, y1 + pad],
        },
        shapes,
        legend,
    }
}

/// How run `i` is drawn in the path and distance figures: PI solid and wide, fuzzy dashed and
/// narrower, so a fuzzy run drawn over its PI twin still shows both.
pub fn run_style(i: usize, v: &Variant) -> LineStyle {
    match v.controller {
        ControllerKind::Pi => LineStyle::solid(plot::series_colour(i), 3),
        ControllerKind::Fuzzy => LineStyle::dashed(plot::series_colour(i), 2),
    }
}

/// Fig. 9's panels: speed (solid) and commanded reference speed (dashed, thin) against time for
/// every run: the whole run, then its start (the rise, `0..start_s` seconds), then `detail`, a
/// window of the coast phase at a scale that shows the speed ripple.
pub fn fig9(runs: &[RunData], title: &str, start_s: f64, detail: Option<[f64; 2]>) -> Vec<Figure> {
    let mut shapes = Vec::new();
    let mut legend = Vec::new();
    let mut top: f64 = 0.5;
    for (i, r) in runs.iter().enumerate() {
        let colour = plot::series_colour(i);
        let v_ref: Vec<[f64; 2]> = r
            .samples
            .iter()
            .filter_map(|s| s.v_ref.map(|v| [s.t, v]))
            .collect();
        let v: Vec<[f64; 2]> = r.samples.iter().map(|s| [s.t, s.v]).collect();
        top = v.iter().chain(&v_ref).map(|p| p[1]).fold(top, f64::max);
        shapes.push(Shape::Line {
            points: v_ref,
            style: LineStyle::dashed(colour, 1),
        });
        shapes.push(Shape::Line {
            points: v,
            style: LineStyle::solid(colour, 2),
        });
        legend.push(LegendEntry::line(
            format!("{}: v", r.variant.label()),
            LineStyle::solid(colour, 2),
        ));
        legend.push(LegendEntry::line(
            format!("{}: v_ref", r.variant.label()),
            LineStyle::dashed(colour, 1),
        ));
    }
    let t_end = runs
        .iter()
        .filter_map(|r| r.samples.last().map(|s| s.t))
        .fold(1.0, f64::max);
    let whole = Figure {
        title: title.to_string(),
        x_desc: "time t [s]".into(),
        y_desc: "speed [m/s]".into(),
        aspect: Aspect::Free {
            plot_size: [900, 400],
            x_range: Some([0.0, t_end]),
            y_range: Some([0.0, 1.1 * top]),
        },
        shapes,
        legend,
    };
    let mut panels = vec![whole.clone()];
    panels.push(Figure {
        title: format!("(b) the start, 0 to {start_s} s"),
        aspect: Aspect::Free {
            plot_size: [900, 300],
            x_range: Some([0.0, start_s]),
            y_range: Some([0.0, 1.1 * top]),
        },
        legend: Vec::new(),
        ..whole.clone()
    });
    if let Some([a, b]) = detail {
        let v_c = runs.first().map_or(top, |r| r.numbers.v_coast);
        panels.push(Figure {
            title: format!("(c) coast phase detail, {a} to {b} s"),
            aspect: Aspect::Free {
                plot_size: [900, 300],
                x_range: Some([a, b]),
                y_range: Some([v_c - 0.05 * v_c.max(1.0), v_c + 0.05 * v_c.max(1.0)]),
            },
            legend: Vec::new(),
            ..whole
        });
    }
    panels
}

/// Fig. 10: distance from the reference route against time, every run.
pub fn fig10(runs: &[RunData]) -> Figure {
    let mut shapes = Vec::new();
    let mut legend = Vec::new();
    let mut top: f64 = 0.1;
    for (i, r) in runs.iter().enumerate() {
        let style = run_style(i, &r.variant);
        let d: Vec<[f64; 2]> = r.samples.iter().map(|s| [s.t, s.distance]).collect();
        top = d.iter().map(|p| p[1]).fold(top, f64::max);
        shapes.push(Shape::Line { points: d, style });
        legend.push(LegendEntry::line(r.variant.label(), style));
    }
    let t_end = runs
        .iter()
        .filter_map(|r| r.samples.last().map(|s| s.t))
        .fold(1.0, f64::max);
    Figure {
        title: "Fig. 10: distance from the reference route".into(),
        x_desc: "time t [s]".into(),
        y_desc: "distance [m]".into(),
        aspect: Aspect::Free {
            plot_size: [900, 440],
            x_range: Some([0.0, t_end]),
            y_range: Some([0.0, 1.1 * top]),
        },
        shapes,
        legend,
    }
}
