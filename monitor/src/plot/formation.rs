//! `formation.svg`: a formation's footprints at regular instants, for formation scenarios.

use super::*;

/// Car `id` of a truth frame, while it is in the environment.
pub(super) fn active_car(
    frame: &crate::recording::Frame,
    id: u32,
) -> Option<&crate::recording::CarRecord> {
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
