//! Tables 5 and 6 (each swap car's straight-line and driven route, travel time, speed, yields
//! and e-stops), and each pair's footprint gap over time (Fig. 14).

use super::*;

/// Two agents and the gap between their footprints over time, `[t, gap]` (0 on contact).
pub type PairGaps = ((u32, u32), Vec<[f64; 2]>);

/// The gap between the footprints of every pair of active cars over time.
pub fn pair_gaps(run: &PaperRun) -> Vec<PairGaps> {
    let checker = Checker::new(&run.scenario);
    let ids: Vec<u32> = run.scenario.agents.iter().map(|a| a.id).collect();
    let mut out: Vec<PairGaps> = Vec::new();
    for (i, &a) in ids.iter().enumerate() {
        for &b in &ids[i + 1..] {
            out.push(((a, b), Vec::new()));
        }
    }
    for frame in &run.recording.frames {
        let pose = |id: u32| {
            frame
                .cars
                .iter()
                .find(|c| c.id == id && c.flags & StateFlags::ACTIVE != 0)
                .map(|c| CarPose {
                    id,
                    x: c.state[0],
                    y: c.state[1],
                    theta: c.state[2],
                    v: c.state[3],
                    active: true,
                })
        };
        for ((a, b), points) in &mut out {
            if let (Some(pa), Some(pb)) = (pose(*a), pose(*b)) {
                if let Some((d, _, _)) = checker.check(&[pa, pb], frame.time).min_separation {
                    points.push([frame.time, d]);
                }
            }
        }
    }
    out
}

pub(super) fn separation_figure(run: &PaperRun, fig: &str) -> Figure {
    let gaps = pair_gaps(run);
    let mut shapes = Vec::new();
    let mut legend = Vec::new();
    let t_end = run.recording.frames.last().map_or(1.0, |f| f.time.max(1.0));
    // The interesting part is near the safety distance: far-apart pairs are cut at the top.
    let top = 4.0 * safety(run);
    for (k, ((a, b), points)) in gaps.into_iter().enumerate() {
        let style = LineStyle::solid(series_colour(k), 2);
        legend.push(LegendEntry::line(format!("agents {a} and {b}"), style));
        // Drawing clips each line to the plotting area, so far-apart pairs leave it at the top.
        shapes.push(Shape::Line { points, style });
    }
    let line = LineStyle::dashed(Rgba::BLACK, 2);
    shapes.push(Shape::Line {
        points: vec![[0.0, safety(run)], [t_end, safety(run)]],
        style: line,
    });
    legend.push(LegendEntry::line(
        format!("safety distance {} m", safety(run)),
        line,
    ));
    Figure {
        title: format!("{fig}: the gap between every two cars' footprints (pairs farther apart than {top:.0} m not drawn)"),
        x_desc: "time t [s]".into(),
        y_desc: "footprint gap [m]".into(),
        aspect: Aspect::Free {
            plot_size: [900, 440],
            x_range: Some([0.0, t_end]),
            y_range: Some([0.0, top]),
        },
        shapes,
        legend,
    }
}

/// One agent's row of Tables 5 and 6.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct AgentRoute {
    /// Agent.
    pub agent: u32,
    /// Priority (1 the highest).
    pub priority: u32,
    /// Straight-line distance from the start to the goal, m.
    pub straight_line: f64,
    /// Length of the driven path, m.
    pub path_length: f64,
    /// Time to the goal, s (`None`: never reached).
    pub travel_time: Option<f64>,
    /// Mean speed on the way, m/s.
    pub mean_speed: Option<f64>,
    /// Times it gave way to another.
    pub yields: u64,
    /// Emergency stops.
    pub emergency_stops: u64,
}

/// Tables 5 and 6 of `run` (its report and scenario).
pub fn agent_routes(run: &PaperRun) -> Vec<AgentRoute> {
    let agents = run.report["agents"].as_array().cloned().unwrap_or_default();
    run.scenario
        .agents
        .iter()
        .filter_map(|a| {
            let r = agents
                .iter()
                .find(|r| r["id"].as_u64() == Some(u64::from(a.id)))?;
            let path_length = r["path_length"].as_f64().unwrap_or(0.0);
            let travel_time = r["time_to_goal"].as_f64();
            Some(AgentRoute {
                agent: a.id,
                priority: a.priority,
                straight_line: (a.goal.x - a.start.x).hypot(a.goal.y - a.start.y),
                path_length,
                travel_time,
                mean_speed: travel_time.filter(|t| *t > 0.0).map(|t| path_length / t),
                yields: r["yields"].as_u64().unwrap_or(0),
                emergency_stops: r["emergency_stops"].as_u64().unwrap_or(0),
            })
        })
        .collect()
}

/// Table 5 (route lengths) and Table 6 (travel times), as Markdown.
pub fn tables_5_6(rows: &[AgentRoute]) -> (String, String) {
    let mut t5 = String::from(
        "| agent | priority | straight line [m] | driven path [m] | path / straight line |\n|---:|---:|---:|---:|---:|\n",
    );
    let mut t6 = String::from(
        "| agent | priority | travel time [s] | mean speed [m/s] | yields | emergency stops |\n|---:|---:|---:|---:|---:|---:|\n",
    );
    for r in rows {
        let _ = writeln!(
            t5,
            "| {} | {} | {:.2} | {:.2} | {} |",
            r.agent,
            r.priority,
            r.straight_line,
            r.path_length,
            fixed_or_dash(
                (r.straight_line > 0.0).then(|| r.path_length / r.straight_line),
                3
            )
        );
        let _ = writeln!(
            t6,
            "| {} | {} | {} | {} | {} | {} |",
            r.agent,
            r.priority,
            fixed_or_dash(r.travel_time, 2),
            fixed_or_dash(r.mean_speed, 2),
            r.yields,
            r.emergency_stops
        );
    }
    (t5, t6)
}
