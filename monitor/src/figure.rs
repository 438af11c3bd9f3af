//! The figure toolkit: a plot described as a [`Figure`] (shapes in data coordinates, a legend,
//! axis names), then rendered with plotters into SVG ([`render_figure`], [`write_figure`], or
//! several stacked into one document with [`write_panels`]).
//!
//! A figure is either a map ([`Aspect::Equal`]: the plotting area has the same metres per pixel
//! along x and y, see [`map_layout`]) or a chart ([`Aspect::Free`]). Everything is clipped to the
//! plotting area ([`clip_polyline`], [`clip_polygon`]) and thinned to what a pixel can show, so a
//! figure of a long run stays small. The run's own figures are built from these parts in
//! [`crate::plot`]; other crates (the paper's experiments) build theirs the same way.
//!
//! ```
//! use monitor::figure::map_layout;
//! // A 100 m x 55 m world: the plotting area has one scale for both axes.
//! let layout = map_layout([-10.0, -10.0, 90.0, 45.0]);
//! let sx = layout.plot_size[0] as f64 / (layout.x_range[1] - layout.x_range[0]);
//! let sy = layout.plot_size[1] as f64 / (layout.y_range[1] - layout.y_range[0]);
//! assert!((sx - sy).abs() < 1e-9);
//! ```

use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;

/// Why a figure could not be drawn or written.
#[derive(Debug, thiserror::Error)]
pub enum FigureError {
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

pub(crate) fn shape_points(s: &Shape) -> Vec<[f64; 2]> {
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
pub fn render_figure(fig: &Figure, name: &str) -> Result<(String, Layout), FigureError> {
    let (svg, layouts) = render_panels(std::slice::from_ref(fig), name)?;
    let layout = layouts
        .first()
        .copied()
        .unwrap_or_else(|| figure_layout(fig));
    Ok((svg, layout))
}

/// Renders `figs` stacked top to bottom into one SVG document (e.g. a whole run and a zoom of
/// its start); returns it with each panel's layout.
pub fn render_panels(figs: &[Figure], name: &str) -> Result<(String, Vec<Layout>), FigureError> {
    let layouts: Vec<Layout> = figs.iter().map(figure_layout).collect();
    let width = layouts.iter().map(|l| l.size[0]).max().unwrap_or(1);
    let height = layouts.iter().map(|l| l.size[1]).sum::<u32>().max(1);
    let mut svg = String::new();
    let err = |e: &dyn std::fmt::Display| FigureError::Draw {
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
pub fn write_panels(figs: &[Figure], out: &Path) -> Result<Vec<Layout>, FigureError> {
    let (svg, layouts) = render_panels(figs, &out.display().to_string())?;
    std::fs::write(out, svg).map_err(|source| FigureError::Write {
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
pub fn write_figure(fig: &Figure, out: &Path) -> Result<Layout, FigureError> {
    let (svg, layout) = render_figure(fig, &out.display().to_string())?;
    std::fs::write(out, svg).map_err(|source| FigureError::Write {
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

#[cfg(test)]
mod tests {
    use super::*;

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
    fn axis_labels_stay_short_on_any_map() {
        assert_eq!(label_formatter(100.0)(&40.0), "40");
        assert_eq!(label_formatter(10.0)(&2.5), "2.5");
        assert_eq!(label_formatter(1.0)(&0.25), "0.25");
        assert_eq!(label_formatter(1e300)(&2e299), "2.000e299");
        assert_eq!(label_formatter(100.0)(&3e6), "3.000e6");
        assert_eq!(label_formatter(1e300)(&1e-10), "0.000e0");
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
