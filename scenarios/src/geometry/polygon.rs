//! Plain polygon arithmetic: area, centroid, the simplicity check of validation, and the
//! ear-clipping triangulation the obstacle geometry decomposes concave polygons with.
//!
//! Polygons are slices of `[x, y]` corners, closed implicitly (the last corner joins the
//! first), in either winding unless a function says otherwise.

/// Twice the signed area: positive for counter-clockwise corners.
pub(crate) fn twice_signed_area(points: &[[f64; 2]]) -> f64 {
    let n = points.len();
    (0..n)
        .map(|i| {
            let a = points[i];
            let b = points[(i + 1) % n];
            a[0] * b[1] - b[0] * a[1]
        })
        .sum()
}

/// The area centroid; the mean of the corners when the area is (nearly) zero; the origin for no
/// corners.
pub fn centroid(points: &[[f64; 2]]) -> [f64; 2] {
    let n = points.len();
    if n == 0 {
        return [0.0, 0.0];
    }
    // Relative to the first corner, for precision far from the origin.
    let o = points[0];
    let rel: Vec<[f64; 2]> = points.iter().map(|p| [p[0] - o[0], p[1] - o[1]]).collect();
    let a2 = twice_signed_area(&rel);
    let scale = rel
        .iter()
        .map(|p| p[0].abs().max(p[1].abs()))
        .fold(0.0, f64::max);
    if n >= 3 && a2.abs() > 1e-12 * scale * scale {
        let (mut cx, mut cy) = (0.0, 0.0);
        for i in 0..n {
            let a = rel[i];
            let b = rel[(i + 1) % n];
            let cross = a[0] * b[1] - b[0] * a[1];
            cx += (a[0] + b[0]) * cross;
            cy += (a[1] + b[1]) * cross;
        }
        [o[0] + cx / (3.0 * a2), o[1] + cy / (3.0 * a2)]
    } else {
        let sx: f64 = points.iter().map(|p| p[0]).sum();
        let sy: f64 = points.iter().map(|p| p[1]).sum();
        [sx / n as f64, sy / n as f64]
    }
}

/// `(b - a) x (c - a)`: positive when `a, b, c` turn counter-clockwise.
pub(crate) fn cross(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
}

/// Whether `p`, known to be collinear with `a` and `b`, lies on the closed segment `a b`.
fn on_segment(a: [f64; 2], b: [f64; 2], p: [f64; 2]) -> bool {
    p[0] >= a[0].min(b[0])
        && p[0] <= a[0].max(b[0])
        && p[1] >= a[1].min(b[1])
        && p[1] <= a[1].max(b[1])
}

/// Whether the closed segments `a b` and `c d` share a point.
pub(crate) fn segments_touch(a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2]) -> bool {
    let d1 = cross(c, d, a);
    let d2 = cross(c, d, b);
    let d3 = cross(a, b, c);
    let d4 = cross(a, b, d);
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0))
        && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
    {
        return true;
    }
    (d1 == 0.0 && on_segment(c, d, a))
        || (d2 == 0.0 && on_segment(c, d, b))
        || (d3 == 0.0 && on_segment(a, b, c))
        || (d4 == 0.0 && on_segment(a, b, d))
}

/// Why a list of corners is not a simple polygon.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum PolygonProblem {
    /// Fewer than 3 corners.
    TooFewPoints,
    /// Corner `.1` repeats corner `.0`.
    Repeated(usize, usize),
    /// Edge `.0` (from corner `.0` to the next) crosses or touches edge `.1`, or folds back
    /// onto it.
    Crossing(usize, usize),
    /// All corners on one line.
    ZeroArea,
}

/// Checks that finite `points` form a simple polygon: at least 3 distinct corners, no two edges
/// sharing a point other than the corner between neighbours, no edge folding back onto its
/// neighbour, and non-zero area. Corners on a straight edge are allowed.
pub(crate) fn check_simple(points: &[[f64; 2]]) -> Result<(), PolygonProblem> {
    let n = points.len();
    if n < 3 {
        return Err(PolygonProblem::TooFewPoints);
    }
    for j in 1..n {
        if let Some(i) = (0..j).find(|&i| points[i] == points[j]) {
            return Err(PolygonProblem::Repeated(i, j));
        }
    }
    let edge = |i: usize| (points[i], points[(i + 1) % n]);
    for i in 0..n {
        for j in (i + 1)..n {
            let (a, b) = edge(i);
            let (c, d) = edge(j);
            let adjacent = j == i + 1 || (i == 0 && j == n - 1);
            if adjacent {
                // They share one corner; they must not overlap along a line from it.
                let (prev, shared, next) = if j == i + 1 { (a, b, d) } else { (c, a, b) };
                let back = (prev[0] - shared[0]) * (next[0] - shared[0])
                    + (prev[1] - shared[1]) * (next[1] - shared[1]);
                if cross(prev, shared, next) == 0.0 && back > 0.0 {
                    return Err(PolygonProblem::Crossing(i, j));
                }
            } else if segments_touch(a, b, c, d) {
                return Err(PolygonProblem::Crossing(i, j));
            }
        }
    }
    if twice_signed_area(points) == 0.0 {
        return Err(PolygonProblem::ZeroArea);
    }
    Ok(())
}

/// The corners of a simple polygon in counter-clockwise order, without corners that lie on a
/// straight edge.
pub(crate) fn ccw_without_collinear(points: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut pts: Vec<[f64; 2]> = points.to_vec();
    if twice_signed_area(&pts) < 0.0 {
        pts.reverse();
    }
    let mut i = 0;
    while pts.len() > 3 && i < pts.len() {
        let n = pts.len();
        let prev = pts[(i + n - 1) % n];
        let next = pts[(i + 1) % n];
        if cross(prev, pts[i], next) == 0.0 {
            pts.remove(i);
            i = i.saturating_sub(1);
        } else {
            i += 1;
        }
    }
    pts
}

/// Whether counter-clockwise corners make a convex polygon.
pub(crate) fn is_convex_ccw(points: &[[f64; 2]]) -> bool {
    let n = points.len();
    (0..n).all(|i| cross(points[i], points[(i + 1) % n], points[(i + 2) % n]) >= 0.0)
}

/// The convex hull, counter-clockwise, without collinear corners (Andrew's monotone chain).
/// Fewer than 3 corners come back for degenerate input (none, one point, points on a line).
pub(crate) fn convex_hull(points: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut pts: Vec<[f64; 2]> = points
        .iter()
        .copied()
        .filter(|p| p[0].is_finite() && p[1].is_finite())
        .collect();
    pts.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    pts.dedup();
    if pts.len() < 3 {
        return pts;
    }
    let mut hull: Vec<[f64; 2]> = Vec::with_capacity(2 * pts.len());
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &[f64; 2]>> = if pass == 0 {
            Box::new(pts.iter())
        } else {
            Box::new(pts.iter().rev())
        };
        for &p in iter {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0
            {
                hull.pop();
            }
            hull.push(p);
        }
        // The last point of each chain is the first of the next.
        hull.pop();
    }
    hull
}

fn in_triangle_closed(p: [f64; 2], a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> bool {
    cross(a, b, p) >= 0.0 && cross(b, c, p) >= 0.0 && cross(c, a, p) >= 0.0
}

/// Ear-clipping triangulation of a simple counter-clockwise polygon: counter-clockwise
/// triangles of corner indices. `None` when no ear can be found (which for a simple polygon
/// only happens through rounding on nearly degenerate corners).
pub(crate) fn triangulate_ccw(points: &[[f64; 2]]) -> Option<Vec<[u32; 3]>> {
    let mut idx: Vec<usize> = (0..points.len()).collect();
    let mut tris = Vec::with_capacity(points.len().saturating_sub(2));
    while idx.len() > 3 {
        let m = idx.len();
        let ear = (0..m).find(|&k| {
            let (a, b, c) = (idx[(k + m - 1) % m], idx[k], idx[(k + 1) % m]);
            let (pa, pb, pc) = (points[a], points[b], points[c]);
            cross(pa, pb, pc) > 0.0
                && !idx.iter().any(|&v| {
                    v != a && v != b && v != c && in_triangle_closed(points[v], pa, pb, pc)
                })
        })?;
        let (a, b, c) = (idx[(ear + m - 1) % m], idx[ear], idx[(ear + 1) % m]);
        tris.push([a as u32, b as u32, c as u32]);
        idx.remove(ear);
    }
    if idx.len() == 3 && cross(points[idx[0]], points[idx[1]], points[idx[2]]) > 0.0 {
        tris.push([idx[0] as u32, idx[1] as u32, idx[2] as u32]);
    }
    Some(tris)
}

#[cfg(test)]
mod tests {
    use super::*;

    const L_SHAPE: [[f64; 2]; 6] = [
        [0.0, 0.0],
        [4.0, 0.0],
        [4.0, 1.0],
        [1.0, 1.0],
        [1.0, 4.0],
        [0.0, 4.0],
    ];

    #[test]
    fn centroid_of_a_square_is_its_middle_in_either_winding() {
        let sq = [[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]];
        assert_eq!(centroid(&sq), [1.0, 1.0]);
        let mut cw = sq;
        cw.reverse();
        assert_eq!(centroid(&cw), [1.0, 1.0]);
    }

    #[test]
    fn simplicity_check_accepts_concave_and_rejects_bow_ties_and_repeats() {
        assert_eq!(check_simple(&L_SHAPE), Ok(()));
        let bow = [[0.0, 0.0], [2.0, 2.0], [2.0, 0.0], [0.0, 2.0]];
        assert_eq!(check_simple(&bow), Err(PolygonProblem::Crossing(0, 2)));
        let rep = [[0.0, 0.0], [1.0, 0.0], [0.0, 0.0], [0.0, 1.0]];
        assert_eq!(check_simple(&rep), Err(PolygonProblem::Repeated(0, 2)));
        let line = [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]];
        assert!(check_simple(&line).is_err());
        let spike = [[0.0, 0.0], [2.0, 0.0], [1.0, 0.0], [1.0, 1.0]];
        assert!(check_simple(&spike).is_err());
        // A corner on a straight edge is fine.
        let on_edge = [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [1.0, 1.0]];
        assert_eq!(check_simple(&on_edge), Ok(()));
    }

    #[test]
    fn convex_hull_drops_inner_and_collinear_points() {
        let pts = [
            [0.0, 0.0],
            [1.0, 0.0],
            [2.0, 0.0],
            [1.0, 1.0],
            [2.0, 2.0],
            [0.0, 2.0],
        ];
        assert_eq!(
            convex_hull(&pts),
            vec![[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]]
        );
        assert_eq!(convex_hull(&[[1.0, 1.0], [1.0, 1.0]]), vec![[1.0, 1.0]]);
        assert_eq!(convex_hull(&[[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]).len(), 2);
    }

    #[test]
    fn triangulation_covers_the_area_of_a_concave_polygon() {
        let pts = ccw_without_collinear(&L_SHAPE);
        assert!(!is_convex_ccw(&pts));
        let tris = triangulate_ccw(&pts).expect("an L is triangulable");
        assert_eq!(tris.len(), 4);
        let area: f64 = tris
            .iter()
            .map(|t| cross(pts[t[0] as usize], pts[t[1] as usize], pts[t[2] as usize]) / 2.0)
            .sum();
        assert!((area - 7.0).abs() < 1e-12);
    }
}
