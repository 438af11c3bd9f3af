//! `speed.svg`: each car's speed and commanded reference speed against time, a panel per car
//! on one scale.

use super::*;

/// One agent's speed against time from the truth frames: (t, v) while the car is active.
pub fn speed_trace(rec: &Recording, id: u32) -> Vec<[f64; 2]> {
    active_samples(rec, id, |t, c| [t, c.state[3]])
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
pub(super) const SPEED_PANEL_HEIGHT: u32 = 150;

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
