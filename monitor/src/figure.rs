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
//! This file holds what a figure is made of; `figure/layout.rs` where its parts go,
//! `figure/clip.rs` the clipping, `figure/render.rs` the drawing.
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

mod clip;
mod layout;
mod render;

use clip::inside;
pub use clip::{clip_polygon, clip_polyline};
pub use layout::{figure_layout, map_layout, Layout};
use layout::{FONT, GAP_RIGHT, LEGEND_ROW, TITLE_H, X_LABEL_H, Y_LABEL_W};
pub use render::{render_figure, render_panels, write_figure, write_panels};
#[cfg(test)]
use {
    layout::MAP_MAX,
    render::{decimate, label_formatter},
};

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

pub(crate) fn shape_points(s: &Shape) -> Vec<[f64; 2]> {
    match s {
        Shape::Line { points, .. } | Shape::Area { points, .. } => points.clone(),
        Shape::Marker { at, .. } | Shape::Label { at, .. } => vec![*at],
    }
}

type Chart<'a, 'b> = ChartContext<
    'a,
    SVGBackend<'b>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;
type DrawResult = Result<(), DrawingAreaErrorKind<std::io::Error>>;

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
