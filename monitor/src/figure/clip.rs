//! Clipping polylines and polygons to a rectangle (a figure's view), so nothing is drawn past
//! its axes.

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
pub(super) fn clip_segment(p: [f64; 2], q: [f64; 2], r: [f64; 4]) -> Option<([f64; 2], [f64; 2])> {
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

pub(super) fn inside(p: [f64; 2], r: [f64; 4]) -> bool {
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
