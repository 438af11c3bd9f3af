//! `paths.svg`: every car's driven path over the map, with its labelled instants, the
//! committed plans (`--plans`), the planners' trees, collisions and who gave way to whom.

use super::*;

mod cars;
mod events;
mod map;

pub use events::collision_points;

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

/// A car that moved less than this since its last footprint drawn at an instant is not drawn
/// again, m.
pub(super) const INSTANT_MOVED: f64 = 0.5;

/// A time as marked on `paths.svg`.
pub(super) fn time_mark(t: f64) -> String {
    format!("{t:.1} s")
}

/// Most committed trajectories drawn per agent; above this every k-th one is drawn.
pub(super) const MAX_TRAJECTORIES_DRAWN: usize = 80;

/// What a figure's layers add to: shapes back to front and the legend's entries in order.
pub(super) struct Layers {
    pub(super) shapes: Vec<Shape>,
    pub(super) legend: Vec<LegendEntry>,
}

/// The figure of `paths.svg` (module doc), without writing it: its layers back to front.
pub fn paths_figure(rec: &Recording, scenario: &Scenario, extra: &PathsExtra) -> Figure {
    let b = &scenario.world.bounds;
    let pad = 0.02 * b.width().max(b.height());
    let view = [b.xmin - pad, b.ymin - pad, b.xmax + pad, b.ymax + pad];
    let t_end = end_time(rec);
    let mut layers = Layers {
        shapes: Vec::new(),
        legend: Vec::new(),
    };
    let l = &mut layers;
    map::bounds(l, scenario);
    map::obstacles(l, scenario, t_end);
    map::line_sets(l, scenario, &extra.line_sets);
    map::routes(l, scenario);
    cars::plans(l, rec, scenario, extra.plans);
    let snapshot_every = extra.snapshot_every.filter(|e| e.is_finite() && *e > 0.0);
    if let Some(every) = snapshot_every {
        cars::snapshots(l, rec, scenario, every, t_end);
    }
    cars::cars(l, rec, scenario, snapshot_every.is_none(), t_end);
    events::stops_and_warnings(l, rec);
    events::who_gave_way(l, rec, scenario);
    events::collisions(l, rec, scenario);
    events::formation(l, rec, scenario);
    cars::agent_legend(l, scenario);

    Figure {
        title: format!("{}: paths", scenario.name),
        x_desc: "x [m]".into(),
        y_desc: "y [m]".into(),
        aspect: Aspect::Equal { view },
        shapes: layers.shapes,
        legend: layers.legend,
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
