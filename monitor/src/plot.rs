//! Plots of a run, as SVG: `paths.svg` (the map) and `speed.svg` (speed against time).
//!
//! The only inputs are a [`Recording`] and the [`Scenario`] it carries (parse
//! `recording.scenario` with `scenarios::load_str`), so the monitor draws them at the end of a
//! run and `fleet plot DIR` redraws them from `DIR/recording.bin` alone ([`redraw`]).
//!
//! Drawing goes in two steps: a plot is first described as a [`Figure`] (shapes in data
//! coordinates, a legend, axis names), then [`write_figure`] renders it with plotters into an
//! SVG string and writes the file. A figure is either a map ([`Aspect::Equal`]: the plotting
//! area has the same metres per pixel along x and y, see [`map_layout`]) or a chart
//! ([`Aspect::Free`]). [`paths_svg`] and [`speed_svg`] build the two standard figures; other
//! crates (the tracking experiment's Figs 8 to 10) build their own figures from the same parts.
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
//! 3.1 s after agent 1), collision warnings, emergency stops and collisions. The legend sits in a panel right of the
//! map, so it never hides a path.
//!
//! `speed.svg` shows each agent's speed (solid, from the truth frames) and the reference speed
//! `v_ref` its controller tracked (dashed, from its commands) against simulated time, a panel
//! per agent on one time and speed scale, so that cars driving the same speeds do not hide
//! each other.
//!
//! ```
//! use monitor::plot::map_layout;
//! // A 100 m x 55 m world: the plotting area has one scale for both axes.
//! let layout = map_layout([-10.0, -10.0, 90.0, 45.0]);
//! let sx = layout.plot_size[0] as f64 / (layout.x_range[1] - layout.x_range[0]);
//! let sy = layout.plot_size[1] as f64 / (layout.y_range[1] - layout.y_range[0]);
//! assert!((sx - sy).abs() < 1e-9);
//! ```

use crate::check::{CarPose, Checker, Other};
use crate::recording::{Recording, RecordingError};
use ipc_types::{Command, EventKind, StateFlags};
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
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
    /// plotters failed while drawing.
    #[error("{path}: cannot draw the plot: {detail}")]
    Draw {
        /// The file being drawn.
        path: String,
        /// What plotters said.
        detail: String,
    },
    /// The SVG could not be written.
    #[error("{path}: cannot write the plot: {source}")]
    Write {
        /// The file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
}

/// A colour with its opacity (0 transparent, 1 opaque).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rgba(pub u8, pub u8, pub u8, pub f64);

impl Rgba {
    /// Black.
    pub const BLACK: Rgba = Rgba(0, 0, 0, 1.0);
    /// A dark grey for reference lines and text.
    pub const DARK: Rgba = Rgba(60, 60, 60, 1.0);
    /// A mid grey.
    pub const GREY: Rgba = Rgba(128, 128, 128, 1.0);

    /// The same colour with opacity `a`.
    pub fn alpha(self, a: f64) -> Rgba {
        Rgba(self.0, self.1, self.2, a)
    }

    fn plotters(self) -> RGBAColor {
        RGBAColor(self.0, self.1, self.2, self.3.clamp(0.0, 1.0))
    }
}

/// The colour of series `i` (agent or run), from the ten-colour "tab10" palette.
pub fn series_colour(i: usize) -> Rgba {
    const TAB10: [(u8, u8, u8); 10] = [
        (31, 119, 180),
        (255, 127, 14),
        (44, 160, 44),
        (214, 39, 40),
        (148, 103, 189),
        (140, 86, 75),
        (227, 119, 194),
        (127, 127, 127),
        (188, 189, 34),
        (23, 190, 207),
    ];
    let (r, g, b) = TAB10[i % TAB10.len()];
    Rgba(r, g, b, 1.0)
}

/// How a line is stroked.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineStyle {
    /// Colour.
    pub colour: Rgba,
    /// Width, pixels.
    pub width: u32,
    /// Dashed instead of solid.
    pub dashed: bool,
}

impl LineStyle {
    /// A solid line.
    pub fn solid(colour: Rgba, width: u32) -> Self {
        Self {
            colour,
            width,
            dashed: false,
        }
    }

    /// A dashed line.
    pub fn dashed(colour: Rgba, width: u32) -> Self {
        Self {
            colour,
            width,
            dashed: true,
        }
    }

    fn shape(&self) -> ShapeStyle {
        ShapeStyle {
            color: self.colour.plotters(),
            filled: false,
            stroke_width: self.width,
        }
    }
}

/// A point marker's form.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MarkerKind {
    /// A filled disc.
    Dot,
    /// A cross.
    Cross,
    /// A filled triangle.
    Triangle,
}

/// One thing drawn in a figure, in data coordinates.
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// An open polyline.
    Line {
        /// Its points.
        points: Vec<[f64; 2]>,
        /// Its stroke.
        style: LineStyle,
    },
    /// A closed polygon, filled, outlined or both.
    Area {
        /// Its corners (not repeated at the end).
        points: Vec<[f64; 2]>,
        /// Fill colour.
        fill: Option<Rgba>,
        /// Outline.
        outline: Option<LineStyle>,
    },
    /// A marker whose size is in pixels.
    Marker {
        /// Where.
        at: [f64; 2],
        /// Which form.
        kind: MarkerKind,
        /// Size, pixels.
        size: u32,
        /// Colour.
        colour: Rgba,
    },
    /// A text label, its left end vertically centred on the point.
    Label {
        /// Where.
        at: [f64; 2],
        /// The text.
        text: String,
        /// Colour.
        colour: Rgba,
        /// Font size, pixels.
        size: u32,
    },
}

/// What a legend entry shows beside its text.
#[derive(Debug, Clone, PartialEq)]
pub enum Swatch {
    /// A short line.
    Line(LineStyle),
    /// A small box.
    Area {
        /// Fill colour.
        fill: Option<Rgba>,
        /// Outline.
        outline: Option<LineStyle>,
    },
    /// A marker.
    Marker {
        /// Which form.
        kind: MarkerKind,
        /// Colour.
        colour: Rgba,
    },
}

/// One line of a legend.
#[derive(Debug, Clone, PartialEq)]
pub struct LegendEntry {
    /// The text.
    pub label: String,
    /// What it stands for.
    pub swatch: Swatch,
}

impl LegendEntry {
    /// An entry for a line style.
    pub fn line(label: impl Into<String>, style: LineStyle) -> Self {
        Self {
            label: label.into(),
            swatch: Swatch::Line(style),
        }
    }
}

/// How the plotting area's two scales relate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Aspect {
    /// A map: the same metres per pixel along x and y; `view` (xmin, ymin, xmax, ymax) is
    /// widened along one axis to fill the plotting area ([`map_layout`]).
    Equal {
        /// The region to show.
        view: [f64; 4],
    },
    /// A chart of a fixed plotting-area size; ranges from the data unless given.
    Free {
        /// Plotting area width and height, pixels.
        plot_size: [u32; 2],
        /// x range; `None`: the data's, padded.
        x_range: Option<[f64; 2]>,
        /// y range; `None`: the data's, padded.
        y_range: Option<[f64; 2]>,
    },
}

/// A plot, described before it is drawn.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// Title, drawn above the plotting area.
    pub title: String,
    /// x axis name with its unit, e.g. `x [m]`.
    pub x_desc: String,
    /// y axis name with its unit.
    pub y_desc: String,
    /// Map or chart.
    pub aspect: Aspect,
    /// What is drawn, back to front.
    pub shapes: Vec<Shape>,
    /// The legend, in the panel right of the plotting area.
    pub legend: Vec<LegendEntry>,
}

/// Pixels of the title strip above the plotting area.
const TITLE_H: u32 = 44;
/// Space left of the plotting area for the y tick labels and the y axis name.
const Y_LABEL_W: u32 = 78;
/// Space under the plotting area for the x tick labels and the x axis name.
const X_LABEL_H: u32 = 62;
/// Gap between the plotting area and the legend panel.
const GAP_RIGHT: u32 = 18;
/// Legend panel width.
const LEGEND_W: u32 = 270;
/// Legend row height.
const LEGEND_ROW: u32 = 24;
/// Padding under the figure.
const PAD_BOTTOM: u32 = 8;
/// Largest plotting area of a map: the scale is the largest that fits both.
const MAP_MAX: [u32; 2] = [960, 720];
/// Font family of every text.
const FONT: &str = "sans-serif";

/// Where everything of a figure lies, in pixels, and the data ranges of its plotting area.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Layout {
    /// Width and height of the whole SVG.
    pub size: [u32; 2],
    /// Width and height of the plotting area.
    pub plot_size: [u32; 2],
    /// x range shown across the plotting area.
    pub x_range: [f64; 2],
    /// y range shown up the plotting area.
    pub y_range: [f64; 2],
}

impl Layout {
    fn with_legend(
        plot_size: [u32; 2],
        x_range: [f64; 2],
        y_range: [f64; 2],
        legend_rows: usize,
    ) -> Self {
        let legend_h = 16 + LEGEND_ROW * legend_rows as u32;
        let width = Y_LABEL_W + plot_size[0] + GAP_RIGHT + LEGEND_W;
        let height = TITLE_H + (plot_size[1] + X_LABEL_H).max(legend_h) + PAD_BOTTOM;
        Self {
            size: [width, height],
            plot_size,
            x_range,
            y_range,
        }
    }
}

/// Replaces a non-finite or empty range with a usable one.
fn sane_range(lo: f64, hi: f64) -> [f64; 2] {
    if !(lo.is_finite() && hi.is_finite()) {
        return [0.0, 1.0];
    }
    if hi - lo > 1e-9 {
        [lo, hi]
    } else {
        [lo - 0.5, lo + 0.5]
    }
}

/// The equal-aspect layout of a map showing `view` = (xmin, ymin, xmax, ymax), with no legend:
/// the scale is the largest that fits a 960 x 720 pixel plotting area, the plotting area is
/// the view at that scale rounded to whole pixels, and the shorter side's range is widened by
/// the rounding so both axes have exactly the same metres per pixel.
pub fn map_layout(view: [f64; 4]) -> Layout {
    map_layout_with_legend(view, 0)
}

fn map_layout_with_legend(view: [f64; 4], legend_rows: usize) -> Layout {
    let [x0, x1] = sane_range(view[0].min(view[2]), view[0].max(view[2]));
    let [y0, y1] = sane_range(view[1].min(view[3]), view[1].max(view[3]));
    let (w, h) = (x1 - x0, y1 - y0);
    let scale = (MAP_MAX[0] as f64 / w).min(MAP_MAX[1] as f64 / h);
    let pw = ((w * scale).round() as u32).clamp(1, MAP_MAX[0]);
    let ph = ((h * scale).round() as u32).clamp(1, MAP_MAX[1]);
    let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    let (hw, hh) = (pw as f64 / scale / 2.0, ph as f64 / scale / 2.0);
    Layout::with_legend(
        [pw, ph],
        [cx - hw, cx + hw],
        [cy - hh, cy + hh],
        legend_rows,
    )
}

fn shape_points(s: &Shape) -> Vec<[f64; 2]> {
    match s {
        Shape::Line { points, .. } | Shape::Area { points, .. } => points.clone(),
        Shape::Marker { at, .. } | Shape::Label { at, .. } => vec![*at],
    }
}

/// The data range of the shapes along axis `k`, padded by 4 % (and from 0 if `from_zero`).
fn data_range(shapes: &[Shape], k: usize, from_zero: bool) -> [f64; 2] {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for p in shapes.iter().flat_map(shape_points) {
        if p[k].is_finite() {
            lo = lo.min(p[k]);
            hi = hi.max(p[k]);
        }
    }
    if !(lo.is_finite() && hi.is_finite()) {
        return [0.0, 1.0];
    }
    if from_zero {
        lo = lo.min(0.0);
    }
    let pad = 0.04 * (hi - lo).max(1e-6);
    let lo = if from_zero && lo >= 0.0 { lo } else { lo - pad };
    sane_range(lo, hi + pad)
}

/// The layout [`write_figure`] gives `fig`.
pub fn figure_layout(fig: &Figure) -> Layout {
    match fig.aspect {
        Aspect::Equal { view } => map_layout_with_legend(view, fig.legend.len()),
        Aspect::Free {
            plot_size,
            x_range,
            y_range,
        } => {
            let xr = x_range
                .map(|r| sane_range(r[0], r[1]))
                .unwrap_or_else(|| data_range(&fig.shapes, 0, false));
            let yr = y_range
                .map(|r| sane_range(r[0], r[1]))
                .unwrap_or_else(|| data_range(&fig.shapes, 1, false));
            Layout::with_legend(
                [plot_size[0].max(1), plot_size[1].max(1)],
                xr,
                yr,
                fig.legend.len(),
            )
        }
    }
}

/// Drops points less than about a pixel from the last one kept (and non-finite ones), so long
/// traces do not bloat the file; the last point is always kept.
fn decimate(points: &[[f64; 2]], sx: f64, sy: f64) -> Vec<(f64, f64)> {
    let finite: Vec<[f64; 2]> = points
        .iter()
        .copied()
        .filter(|p| p[0].is_finite() && p[1].is_finite())
        .collect();
    let mut out: Vec<(f64, f64)> = Vec::with_capacity(finite.len().min(4096));
    let mut last: Option<[f64; 2]> = None;
    for (i, p) in finite.iter().enumerate() {
        let keep = match last {
            None => true,
            Some(q) => {
                i + 1 == finite.len() || ((p[0] - q[0]) * sx).hypot((p[1] - q[1]) * sy) >= 0.75
            }
        };
        if keep {
            out.push((p[0], p[1]));
            last = Some(*p);
        }
    }
    out
}

/// A "nice" tick count for an axis of `pixels` pixels.
fn tick_count(pixels: u32) -> usize {
    ((pixels / 90) as usize).clamp(3, 12)
}

fn label_formatter(span: f64) -> impl Fn(&f64) -> String {
    move |v: &f64| {
        let v = if v.abs() < 1e-9 * span.max(1.0) {
            0.0
        } else {
            *v
        };
        if span >= 1e6 || v.abs() >= 1e6 {
            // A map kilometres wide or far out: every digit of 1e300 ran into its neighbours.
            format!("{v:.3e}")
        } else if span >= 20.0 {
            format!("{v:.0}")
        } else if span >= 2.0 {
            format!("{v:.1}")
        } else {
            format!("{v:.2}")
        }
    }
}

fn text_style(size: u32, colour: Rgba, pos: Pos) -> TextStyle<'static> {
    TextStyle {
        font: (FONT, size as f64).into_font(),
        color: colour.plotters().to_backend_color(),
        pos,
    }
}

/// Renders `fig` into an SVG document; returns it with its layout. `name` is what errors call
/// the figure.
pub fn render_figure(fig: &Figure, name: &str) -> Result<(String, Layout), PlotError> {
    let (svg, layouts) = render_panels(std::slice::from_ref(fig), name)?;
    let layout = layouts
        .first()
        .copied()
        .unwrap_or_else(|| figure_layout(fig));
    Ok((svg, layout))
}

/// Renders `figs` stacked top to bottom into one SVG document (e.g. a whole run and a zoom of
/// its start); returns it with each panel's layout.
pub fn render_panels(figs: &[Figure], name: &str) -> Result<(String, Vec<Layout>), PlotError> {
    let layouts: Vec<Layout> = figs.iter().map(figure_layout).collect();
    let width = layouts.iter().map(|l| l.size[0]).max().unwrap_or(1);
    let height = layouts.iter().map(|l| l.size[1]).sum::<u32>().max(1);
    let mut svg = String::new();
    let err = |e: &dyn std::fmt::Display| PlotError::Draw {
        path: name.to_string(),
        detail: e.to_string(),
    };
    {
        let root = SVGBackend::with_string(&mut svg, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let mut top = 0;
        for (fig, layout) in figs.iter().zip(&layouts) {
            let panel = root
                .clone()
                .shrink((0, top), (layout.size[0], layout.size[1]));
            draw_panel(&panel, fig, layout).map_err(|e| err(&e))?;
            top += layout.size[1];
        }
        root.present().map_err(|e| err(&e))?;
    }
    Ok((svg, layouts))
}

/// Draws one figure on its panel, whose size is `layout.size`.
fn draw_panel(
    panel: &DrawingArea<SVGBackend<'_>, plotters::coord::Shift>,
    fig: &Figure,
    layout: &Layout,
) -> DrawResult {
    panel.draw(&Text::new(
        fig.title.clone(),
        (
            (Y_LABEL_W + layout.plot_size[0] / 2) as i32,
            (TITLE_H / 2) as i32,
        ),
        text_style(20, Rgba::BLACK, Pos::new(HPos::Center, VPos::Center)),
    ))?;
    let chart_area = panel.clone().shrink(
        (0, TITLE_H),
        (
            Y_LABEL_W + layout.plot_size[0],
            layout.plot_size[1] + X_LABEL_H,
        ),
    );
    let [x0, x1] = layout.x_range;
    let [y0, y1] = layout.y_range;
    let mut chart = ChartBuilder::on(&chart_area)
        .x_label_area_size(X_LABEL_H)
        .y_label_area_size(Y_LABEL_W)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    // The label areas are exact, so the plotting area is `plot_size` and a map keeps one scale.
    debug_assert_eq!(
        chart.plotting_area().dim_in_pixel(),
        (layout.plot_size[0], layout.plot_size[1])
    );
    let x_fmt = label_formatter(x1 - x0);
    let y_fmt = label_formatter(y1 - y0);
    chart
        .configure_mesh()
        .x_desc(fig.x_desc.as_str())
        .y_desc(fig.y_desc.as_str())
        .x_labels(tick_count(layout.plot_size[0]))
        .y_labels(tick_count(layout.plot_size[1]))
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&y_fmt)
        .label_style((FONT, 15).into_font())
        .axis_desc_style((FONT, 17).into_font())
        .bold_line_style(RGBAColor(0, 0, 0, 0.12))
        .light_line_style(RGBAColor(0, 0, 0, 0.0))
        .axis_style(BLACK)
        .draw()?;
    let sx = layout.plot_size[0] as f64 / (x1 - x0);
    let sy = layout.plot_size[1] as f64 / (y1 - y0);
    let view = [x0, y0, x1, y1];
    for shape in &fig.shapes {
        draw_shape(&mut chart, shape, view, sx, sy)?;
    }
    // A frame around the plotting area, as in a printed figure.
    chart.draw_series(std::iter::once(PathElement::new(
        vec![(x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0)],
        ShapeStyle {
            color: BLACK.to_rgba(),
            filled: false,
            stroke_width: 1,
        },
    )))?;
    let legend_x = (Y_LABEL_W + layout.plot_size[0] + GAP_RIGHT) as i32;
    draw_legend(panel, &fig.legend, legend_x, TITLE_H as i32)
}

/// Writes `figs` stacked top to bottom into one SVG file (see [`render_panels`]).
pub fn write_panels(figs: &[Figure], out: &Path) -> Result<Vec<Layout>, PlotError> {
    let (svg, layouts) = render_panels(figs, &out.display().to_string())?;
    std::fs::write(out, svg).map_err(|source| PlotError::Write {
        path: out.display().to_string(),
        source,
    })?;
    Ok(layouts)
}

/// The parts of a polyline inside the rectangle `r` = (xmin, ymin, xmax, ymax): plotters does
/// not clip, so a line leaving the plotting area would be drawn over the axes.
pub fn clip_polyline(points: &[[f64; 2]], r: [f64; 4]) -> Vec<Vec<[f64; 2]>> {
    let mut parts: Vec<Vec<[f64; 2]>> = Vec::new();
    let mut open = false;
    for w in points.windows(2) {
        let Some((a, b)) = clip_segment(w[0], w[1], r) else {
            open = false;
            continue;
        };
        match parts.last_mut() {
            Some(part) if open && part.last() == Some(&a) => part.push(b),
            _ => parts.push(vec![a, b]),
        }
        // The part goes on only if the segment ended inside (was not cut at its end).
        open = b == w[1];
    }
    parts
}

/// Liang-Barsky: the part of segment `p -> q` inside `r`, if any.
fn clip_segment(p: [f64; 2], q: [f64; 2], r: [f64; 4]) -> Option<([f64; 2], [f64; 2])> {
    if !(p.iter().chain(&q).all(|v| v.is_finite())) {
        return None;
    }
    let (dx, dy) = (q[0] - p[0], q[1] - p[1]);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (den, num) in [
        (-dx, p[0] - r[0]),
        (dx, r[2] - p[0]),
        (-dy, p[1] - r[1]),
        (dy, r[3] - p[1]),
    ] {
        if den == 0.0 {
            if num < 0.0 {
                return None;
            }
        } else {
            let t = num / den;
            if den < 0.0 {
                t0 = t0.max(t);
            } else {
                t1 = t1.min(t);
            }
        }
    }
    if t0 > t1 {
        return None;
    }
    let at = |t: f64| {
        if t == 0.0 {
            p
        } else if t == 1.0 {
            q
        } else {
            [p[0] + t * dx, p[1] + t * dy]
        }
    };
    Some((at(t0), at(t1)))
}

fn inside(p: [f64; 2], r: [f64; 4]) -> bool {
    p[0] >= r[0] && p[0] <= r[2] && p[1] >= r[1] && p[1] <= r[3]
}

/// Sutherland-Hodgman: the polygon `points` cut to the rectangle `r`.
pub fn clip_polygon(points: &[[f64; 2]], r: [f64; 4]) -> Vec<[f64; 2]> {
    // Each edge of the rectangle as (axis, bound, keep the side above the bound).
    let edges = [
        (0, r[0], true),
        (0, r[2], false),
        (1, r[1], true),
        (1, r[3], false),
    ];
    let mut poly = points.to_vec();
    for (axis, bound, above) in edges {
        let keep = |p: &[f64; 2]| {
            if above {
                p[axis] >= bound
            } else {
                p[axis] <= bound
            }
        };
        let mut out = Vec::with_capacity(poly.len() + 4);
        for (i, cur) in poly.iter().enumerate() {
            let prev = poly[(i + poly.len() - 1) % poly.len()];
            let cross = |a: [f64; 2], b: [f64; 2]| {
                let t = (bound - a[axis]) / (b[axis] - a[axis]);
                [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]
            };
            match (keep(&prev), keep(cur)) {
                (true, true) => out.push(*cur),
                (true, false) => out.push(cross(prev, *cur)),
                (false, true) => {
                    out.push(cross(prev, *cur));
                    out.push(*cur);
                }
                (false, false) => {}
            }
        }
        poly = out;
        if poly.is_empty() {
            break;
        }
    }
    poly
}

type Chart<'a, 'b> = ChartContext<
    'a,
    SVGBackend<'b>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;
type DrawResult = Result<(), DrawingAreaErrorKind<std::io::Error>>;

fn draw_shape(
    chart: &mut Chart<'_, '_>,
    shape: &Shape,
    view: [f64; 4],
    sx: f64,
    sy: f64,
) -> DrawResult {
    match shape {
        Shape::Line { points, style } => {
            for part in clip_polyline(points, view) {
                let pts = decimate(&part, sx, sy);
                if pts.len() < 2 {
                    continue;
                }
                if style.dashed {
                    let dash = 4 + 2 * style.width;
                    chart.draw_series(DashedLineSeries::new(
                        pts,
                        dash,
                        dash * 2 / 3 + 2,
                        style.shape(),
                    ))?;
                } else {
                    chart.draw_series(std::iter::once(PathElement::new(pts, style.shape())))?;
                }
            }
        }
        Shape::Area {
            points,
            fill,
            outline,
        } => {
            let finite: Vec<[f64; 2]> = points
                .iter()
                .copied()
                .filter(|p| p[0].is_finite() && p[1].is_finite())
                .collect();
            if finite.len() < 3 {
                return Ok(());
            }
            if let Some(fill) = fill {
                let clipped = clip_polygon(&finite, view);
                if clipped.len() >= 3 {
                    let pts: Vec<(f64, f64)> = clipped.iter().map(|p| (p[0], p[1])).collect();
                    chart.draw_series(std::iter::once(Polygon::new(
                        pts,
                        fill.plotters().filled(),
                    )))?;
                }
            }
            if let Some(outline) = outline {
                let mut closed = finite.clone();
                closed.push(finite[0]);
                draw_shape(
                    chart,
                    &Shape::Line {
                        points: closed,
                        style: *outline,
                    },
                    view,
                    sx,
                    sy,
                )?;
            }
        }
        Shape::Marker { at, .. } | Shape::Label { at, .. } if !inside(*at, view) => {}
        Shape::Marker {
            at,
            kind,
            size,
            colour,
        } => {
            if !(at[0].is_finite() && at[1].is_finite()) {
                return Ok(());
            }
            let c = (at[0], at[1]);
            let style = colour.plotters();
            match kind {
                MarkerKind::Dot => {
                    chart.draw_series(std::iter::once(Circle::new(c, *size, style.filled())))?
                }
                MarkerKind::Cross => chart.draw_series(std::iter::once(Cross::new(
                    c,
                    *size,
                    style.stroke_width(2),
                )))?,
                MarkerKind::Triangle => chart.draw_series(std::iter::once(TriangleMarker::new(
                    c,
                    *size,
                    style.filled(),
                )))?,
            };
        }
        Shape::Label {
            at,
            text,
            colour,
            size,
        } => {
            if !(at[0].is_finite() && at[1].is_finite()) {
                return Ok(());
            }
            let style = text_style(*size, *colour, Pos::new(HPos::Left, VPos::Center));
            chart.draw_series(std::iter::once(Text::new(
                text.clone(),
                (at[0], at[1]),
                style,
            )))?;
        }
    }
    Ok(())
}

fn draw_legend(
    root: &DrawingArea<SVGBackend<'_>, plotters::coord::Shift>,
    entries: &[LegendEntry],
    x: i32,
    y: i32,
) -> DrawResult {
    for (i, entry) in entries.iter().enumerate() {
        let cy = y + 14 + (LEGEND_ROW as i32) * i as i32;
        let (sx0, sx1) = (x + 4, x + 40);
        match &entry.swatch {
            Swatch::Line(style) => {
                if style.dashed {
                    root.draw(&DashedPathElement::new(
                        vec![(sx0, cy), (sx1, cy)],
                        7,
                        5,
                        style.shape(),
                    ))?;
                } else {
                    root.draw(&PathElement::new(vec![(sx0, cy), (sx1, cy)], style.shape()))?;
                }
            }
            Swatch::Area { fill, outline } => {
                let corners = [(sx0 + 6, cy - 7), (sx1 - 6, cy + 7)];
                if let Some(fill) = fill {
                    root.draw(&Rectangle::new(corners, fill.plotters().filled()))?;
                }
                if let Some(outline) = outline {
                    let [a, b] = corners;
                    let ring = vec![a, (b.0, a.1), b, (a.0, b.1), a];
                    if outline.dashed {
                        root.draw(&DashedPathElement::new(ring, 5, 4, outline.shape()))?;
                    } else {
                        root.draw(&PathElement::new(ring, outline.shape()))?;
                    }
                }
            }
            Swatch::Marker { kind, colour } => {
                let c = ((sx0 + sx1) / 2, cy);
                let style = colour.plotters();
                match kind {
                    MarkerKind::Dot => root.draw(&Circle::new(c, 5, style.filled()))?,
                    MarkerKind::Cross => root.draw(&Cross::new(c, 5, style.stroke_width(2)))?,
                    MarkerKind::Triangle => {
                        root.draw(&TriangleMarker::new(c, 6, style.filled()))?
                    }
                }
            }
        }
        root.draw(&Text::new(
            entry.label.clone(),
            (sx1 + 10, cy),
            text_style(15, Rgba::BLACK, Pos::new(HPos::Left, VPos::Center)),
        ))?;
    }
    Ok(())
}

/// Renders `fig` and writes it to `out`; returns its layout.
pub fn write_figure(fig: &Figure, out: &Path) -> Result<Layout, PlotError> {
    let (svg, layout) = render_figure(fig, &out.display().to_string())?;
    std::fs::write(out, svg).map_err(|source| PlotError::Write {
        path: out.display().to_string(),
        source,
    })?;
    Ok(layout)
}

/// A polyline approximating the circle of `radius` about `c`.
pub fn circle_points(c: [f64; 2], radius: f64) -> Vec<[f64; 2]> {
    (0..72)
        .map(|k| {
            let a = k as f64 * std::f64::consts::TAU / 72.0;
            [c[0] + radius * a.cos(), c[1] + radius * a.sin()]
        })
        .collect()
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

/// An arrow from `a` to `b` as shapes: the shaft and a filled head `head` metres long.
pub fn arrow(a: [f64; 2], b: [f64; 2], head: f64, style: LineStyle) -> Vec<Shape> {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len = dx.hypot(dy);
    if !(len.is_finite() && len > 1e-9) {
        return Vec::new();
    }
    let (ux, uy) = (dx / len, dy / len);
    let h = head.min(0.5 * len);
    let base = [b[0] - ux * h, b[1] - uy * h];
    let w = 0.45 * h;
    vec![
        Shape::Line {
            points: vec![a, base],
            style,
        },
        Shape::Area {
            points: vec![
                b,
                [base[0] - uy * w, base[1] + ux * w],
                [base[0] + uy * w, base[1] - ux * w],
            ],
            fill: Some(style.colour),
            outline: None,
        },
    ]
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
    write_figure(&paths_figure(rec, scenario, extra), out).map(|_| ())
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
    write_panels(&speed_figures(rec, scenario), out).map(|_| ())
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
    fn a_map_layout_has_one_scale_for_both_axes_whatever_the_shape_of_the_view() {
        for view in [
            [-10.0, -10.0, 90.0, 45.0],
            [0.0, 0.0, 10.0, 200.0],
            [0.0, 0.0, 3.0, 3.0],
            [5.0, 5.0, 5.0, 5.0],
        ] {
            let l = map_layout(view);
            let sx = l.plot_size[0] as f64 / (l.x_range[1] - l.x_range[0]);
            let sy = l.plot_size[1] as f64 / (l.y_range[1] - l.y_range[0]);
            assert!((sx - sy).abs() < 1e-9 * sx, "{view:?}: {sx} != {sy}");
            assert!(
                l.x_range[0] <= view[0] + 1e-9 && l.x_range[1] >= view[2] - 1e-9,
                "{view:?} not covered"
            );
            assert!(
                l.y_range[0] <= view[1] + 1e-9 && l.y_range[1] >= view[3] - 1e-9,
                "{view:?} not covered"
            );
            assert!(l.plot_size[0] <= MAP_MAX[0] && l.plot_size[1] <= MAP_MAX[1]);
        }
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
    fn axis_labels_stay_short_on_any_map() {
        assert_eq!(label_formatter(100.0)(&40.0), "40");
        assert_eq!(label_formatter(10.0)(&2.5), "2.5");
        assert_eq!(label_formatter(1.0)(&0.25), "0.25");
        assert_eq!(label_formatter(1e300)(&2e299), "2.000e299");
        assert_eq!(label_formatter(100.0)(&3e6), "3.000e6");
        assert_eq!(label_formatter(1e300)(&1e-10), "0.000e0");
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
    fn lines_and_areas_are_cut_to_the_plotting_area() {
        let r = [0.0, 0.0, 10.0, 10.0];
        // In, out over the right edge, back in: two parts, cut at x = 10.
        let parts = clip_polyline(&[[5.0, 5.0], [15.0, 5.0], [15.0, 8.0], [5.0, 8.0]], r);
        assert_eq!(
            parts,
            vec![vec![[5.0, 5.0], [10.0, 5.0]], vec![[10.0, 8.0], [5.0, 8.0]]]
        );
        assert!(clip_polyline(&[[20.0, 20.0], [30.0, 30.0]], r).is_empty());
        let square = clip_polygon(&[[5.0, 5.0], [15.0, 5.0], [15.0, 15.0], [5.0, 15.0]], r);
        let area: f64 = (0..square.len())
            .map(|i| {
                let (a, b) = (square[i], square[(i + 1) % square.len()]);
                a[0] * b[1] - b[0] * a[1]
            })
            .sum::<f64>()
            / 2.0;
        assert!((area - 25.0).abs() < 1e-9, "{square:?}");
        assert!(clip_polygon(&[[20.0, 20.0], [30.0, 20.0], [25.0, 30.0]], r).is_empty());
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

    #[test]
    fn decimation_keeps_the_ends_and_drops_sub_pixel_steps_and_non_finite_points() {
        let pts: Vec<[f64; 2]> = (0..=100)
            .map(|k| [k as f64 * 0.01, 0.0])
            .chain([[f64::NAN, 1.0]])
            .collect();
        let kept = decimate(&pts, 10.0, 10.0);
        assert_eq!(kept.first(), Some(&(0.0, 0.0)));
        assert_eq!(kept.last(), Some(&(1.0, 0.0)));
        assert!(kept.len() <= 15, "{}", kept.len());
    }
}
