//! `[[obstacles]]`: circles, rectangles and polygons, static or moving.

use super::*;

impl Validator<'_> {
    pub(super) fn obstacle(&self, index: usize, raw: &Spanned<RawObstacle>) -> Result<Obstacle> {
        let prefix = format!("obstacle[{index}]");
        let header = raw.span();
        let o = raw.get_ref();
        let kind = *o.shape.get_ref();
        let kind_name = match kind {
            ShapeName::Circle => "circle",
            ShapeName::Rect => "rect",
            ShapeName::Polygon => "polygon",
        };
        let keys_of = match kind {
            ShapeName::Circle => "center, radius, velocity",
            ShapeName::Rect => "center, size, angle, velocity",
            ShapeName::Polygon => "points, velocity",
        };
        // Keys that belong to another shape.
        let foreign: [(&str, Option<Range<usize>>, bool); 5] = [
            ("center", span_of(&o.center), kind == ShapeName::Polygon),
            ("radius", span_of(&o.radius), kind != ShapeName::Circle),
            ("size", span_of(&o.size), kind != ShapeName::Rect),
            ("angle", span_of(&o.angle), kind != ShapeName::Rect),
            ("points", span_of(&o.points), kind != ShapeName::Polygon),
        ];
        if let Some((key, Some(span), _)) =
            foreign.into_iter().find(|(_, s, bad)| *bad && s.is_some())
        {
            return Err(self.err(
                span,
                join(&prefix, key),
                format!("`{key}` is not a key of a {kind_name} obstacle (it takes {keys_of})"),
            ));
        }
        let required = |key: &str| {
            self.err(
                header.clone(),
                join(&prefix, key),
                format!("missing required key `{key}` (a {kind_name} obstacle takes {keys_of})"),
            )
        };
        let velocity = match &o.velocity {
            Some(v) => self.numbers::<2>(v, &join(&prefix, "velocity"), "[vx, vy]")?,
            None => [0.0, 0.0],
        };
        let shape = match kind {
            ShapeName::Circle => {
                let center = o.center.as_ref().ok_or_else(|| required("center"))?;
                let radius = o.radius.as_ref().ok_or_else(|| required("radius"))?;
                ObstacleShape::Circle {
                    center: self.point(center, &join(&prefix, "center"))?,
                    radius: self.positive(radius, &join(&prefix, "radius"))?,
                }
            }
            ShapeName::Rect => {
                let center = o.center.as_ref().ok_or_else(|| required("center"))?;
                let size = o.size.as_ref().ok_or_else(|| required("size"))?;
                let field = join(&prefix, "size");
                let s = self.numbers::<2>(size, &field, "[length, width]")?;
                if s[0] <= 0.0 || s[1] <= 0.0 {
                    return Err(self.err(
                        size.span(),
                        field,
                        format!("both sides must be positive, got [{}, {}]", s[0], s[1]),
                    ));
                }
                ObstacleShape::Rect {
                    center: self.point(center, &join(&prefix, "center"))?,
                    size: s,
                    angle: match &o.angle {
                        Some(a) => self.finite(a, &join(&prefix, "angle"))?,
                        None => 0.0,
                    },
                }
            }
            ShapeName::Polygon => {
                let points = o.points.as_ref().ok_or_else(|| required("points"))?;
                ObstacleShape::Polygon {
                    points: self.polygon(points, &join(&prefix, "points"))?,
                }
            }
        };
        Ok(Obstacle {
            id: u32::try_from(index).unwrap_or(u32::MAX),
            shape,
            velocity,
        })
    }

    pub(super) fn polygon(&self, raw: &Spanned<Vec<Point>>, field: &str) -> Result<Vec<[f64; 2]>> {
        if raw.get_ref().len() > MAX_POLYGON_POINTS {
            return Err(self.err(
                raw.span(),
                field,
                format!(
                    "a polygon may have at most {MAX_POLYGON_POINTS} points, got {}",
                    raw.get_ref().len()
                ),
            ));
        }
        let mut pts = Vec::with_capacity(raw.get_ref().len());
        for (i, p) in raw.get_ref().iter().enumerate() {
            pts.push(self.point(p, &format!("{field}[{i}]"))?);
        }
        match polygon::check_simple(&pts) {
            Ok(()) => Ok(pts),
            Err(PolygonProblem::TooFewPoints) => Err(self.err(
                raw.span(),
                field,
                format!("a polygon needs at least 3 points, got {}", pts.len()),
            )),
            Err(PolygonProblem::Repeated(i, j)) => Err(self.err(
                raw.get_ref()[j].span(),
                format!("{field}[{j}]"),
                format!("repeats point {i}: polygon points must be distinct"),
            )),
            Err(PolygonProblem::Crossing(i, j)) => {
                let n = pts.len();
                Err(self.err(
                    raw.span(),
                    field,
                    format!(
                        "the polygon is not simple: edge {i}-{} and edge {j}-{} cross or touch",
                        (i + 1) % n,
                        (j + 1) % n
                    ),
                ))
            }
            Err(PolygonProblem::ZeroArea) => Err(self.err(
                raw.span(),
                field,
                "the polygon has zero area (all points on one line)",
            )),
        }
    }
}
