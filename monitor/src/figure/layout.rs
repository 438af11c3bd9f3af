//! Where a figure's parts go: the plot area, the title, the axis labels and the legend panel,
//! from the data's range (or a map's view, at equal aspect).

use super::*;

/// Pixels of the title strip above the plotting area.
pub(super) const TITLE_H: u32 = 44;

/// Space left of the plotting area for the y tick labels and the y axis name.
pub(super) const Y_LABEL_W: u32 = 78;

/// Space under the plotting area for the x tick labels and the x axis name.
pub(super) const X_LABEL_H: u32 = 62;

/// Gap between the plotting area and the legend panel.
pub(super) const GAP_RIGHT: u32 = 18;

/// Legend panel width.
pub(super) const LEGEND_W: u32 = 270;

/// Legend row height.
pub(super) const LEGEND_ROW: u32 = 24;

/// Padding under the figure.
pub(super) const PAD_BOTTOM: u32 = 8;

/// Largest plotting area of a map: the scale is the largest that fits both.
pub(super) const MAP_MAX: [u32; 2] = [960, 720];

/// Font family of every text.
pub(super) const FONT: &str = "sans-serif";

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
    pub(super) fn with_legend(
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
pub(super) fn sane_range(lo: f64, hi: f64) -> [f64; 2] {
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

pub(super) fn map_layout_with_legend(view: [f64; 4], legend_rows: usize) -> Layout {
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

/// The data range of the shapes along axis `k`, padded by 4 % (and from 0 if `from_zero`).
pub(super) fn data_range(shapes: &[Shape], k: usize, from_zero: bool) -> [f64; 2] {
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
