//! Drawing a [`Figure`] with plotters into an SVG string or file: panels, axes, shapes, the
//! legend.

use super::*;

/// Drops points less than about a pixel from the last one kept (and non-finite ones), so long
/// traces do not bloat the file; the last point is always kept.
pub(super) fn decimate(points: &[[f64; 2]], sx: f64, sy: f64) -> Vec<(f64, f64)> {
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
pub(super) fn tick_count(pixels: u32) -> usize {
    ((pixels / 90) as usize).clamp(3, 12)
}

pub(super) fn label_formatter(span: f64) -> impl Fn(&f64) -> String {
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

pub(super) fn text_style(size: u32, colour: Rgba, pos: Pos) -> TextStyle<'static> {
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
pub(super) fn draw_panel(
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

pub(super) fn draw_shape(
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

pub(super) fn draw_legend(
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
