//! The broad phase for static obstacles: a uniform grid over the bounds (compressed rows: one
//! offset array and one index array, no allocation per query). Each obstacle is registered in
//! every cell its axis-aligned box, grown by [`GRID_MARGIN`], touches, so a car footprint whose
//! bounding disc is at most that margin needs only the one cell under its centre. A finer
//! clearance map over the same bounds holds, per small cell, a lower bound on the distance from
//! any point of the cell to any static obstacle (the gap to the obstacles' boxes, capped): a
//! footprint whose bounding disc is smaller than that is clear without an exact test, which is
//! where most of a tree's ticks are.

use scenarios::geometry::ObstacleGeometry;
use scenarios::Bounds;

/// How far (m) each static obstacle's box is grown when registered in the grid: a footprint
/// whose bounding disc is at most this is looked up in a single cell.
pub const GRID_MARGIN: f64 = 2.5;

/// Smallest grid cell, m.
const MIN_CELL: f64 = 4.0;

/// Most grid cells; a larger world gets larger cells.
const MAX_CELLS: f64 = 262_144.0;

/// Smallest clearance-map cell, m: half a metre makes the bound at most 0.7 m pessimistic.
const MIN_CLEARANCE_CELL: f64 = 0.5;

/// The largest clearance the map records, m: enough for a disc about a car's rear axle that
/// covers its footprint, so a pose far from everything is clear before its heading's sine
/// and cosine are computed.
pub const CLEARANCE_CAP: f64 = 5.0;

/// Most clearance-map cells (4 MiB of bounds); a larger world gets larger cells.
const MAX_CLEARANCE_CELLS: f64 = 524_288.0;

/// The cell, of `n` cells of side `cell` from 0, that holds `offset`, clamped to the row (NaN
/// maps to cell 0).
#[inline]
fn cell_index(offset: f64, cell: f64, n: usize) -> usize {
    clamped_cell(offset / cell, n)
}

/// The cell `v` (in cells from 0) falls in, clamped to `0..n` (NaN maps to cell 0).
///
/// Through `i64`, not `usize`: the signed conversion is one instruction on x86-64 and the
/// unsigned one several, and this runs for every footprint the clearance map is asked about.
#[inline]
fn clamped_cell(v: f64, n: usize) -> usize {
    // `as` saturates (NaN gives 0), so the bounds cover every input; no `clamp`, which
    // would panic for an empty row.
    (v as i64).min(n as i64 - 1).max(0) as usize
}

/// A uniform grid of static-obstacle indices in compressed rows.
#[derive(Debug, Clone, Default)]
pub(crate) struct Grid {
    origin: [f64; 2],
    cell: f64,
    nx: usize,
    ny: usize,
    /// `items[offsets[c]..offsets[c + 1]]` are the obstacles of cell `c = iy * nx + ix`.
    offsets: Vec<u32>,
    items: Vec<u32>,
    pub(crate) clearance: ClearanceMap,
}

impl Grid {
    pub(crate) fn build(bounds: &Bounds, obstacles: &[ObstacleGeometry]) -> Self {
        let (w, h) = (bounds.width().max(1e-6), bounds.height().max(1e-6));
        let cell = MIN_CELL.max((w * h / MAX_CELLS).sqrt());
        let nx = ((w / cell).ceil() as usize).max(1);
        let ny = ((h / cell).ceil() as usize).max(1);
        let origin = [bounds.xmin, bounds.ymin];
        let mut grid = Self {
            origin,
            cell,
            nx,
            ny,
            offsets: vec![0; nx * ny + 1],
            items: Vec::new(),
            clearance: ClearanceMap::build(bounds, w, h, obstacles),
        };
        if !(w.is_finite() && h.is_finite()) {
            return grid;
        }
        let ranges: Vec<_> = obstacles
            .iter()
            .map(|o| {
                let b = o.aabb_at(0.0);
                let (x0, y0) = grid.cell_of(b[0] - GRID_MARGIN, b[1] - GRID_MARGIN);
                let (x1, y1) = grid.cell_of(b[2] + GRID_MARGIN, b[3] + GRID_MARGIN);
                (x0, y0, x1, y1)
            })
            .collect();
        // Two passes (count, then fill) give the compressed rows without per-cell vectors.
        let mut counts = vec![0u32; nx * ny];
        for &(x0, y0, x1, y1) in &ranges {
            for iy in y0..=y1 {
                for ix in x0..=x1 {
                    counts[iy * nx + ix] += 1;
                }
            }
        }
        let mut acc = 0u32;
        for (c, n) in counts.iter().enumerate() {
            grid.offsets[c] = acc;
            acc += n;
        }
        grid.offsets[nx * ny] = acc;
        grid.items = vec![0; acc as usize];
        let mut fill: Vec<u32> = grid.offsets[..nx * ny].to_vec();
        for (i, &(x0, y0, x1, y1)) in ranges.iter().enumerate() {
            for iy in y0..=y1 {
                for ix in x0..=x1 {
                    let c = iy * nx + ix;
                    grid.items[fill[c] as usize] = i as u32;
                    fill[c] += 1;
                }
            }
        }
        grid
    }

    /// The cell of a point, clamped to the grid (NaN maps to cell 0).
    #[inline]
    fn cell_of(&self, x: f64, y: f64) -> (usize, usize) {
        (
            cell_index(x - self.origin[0], self.cell, self.nx),
            cell_index(y - self.origin[1], self.cell, self.ny),
        )
    }

    /// Calls `f` with every obstacle that may touch a disc about `c` of radius `r` (some more
    /// than once when `r` exceeds the margin); stops and returns `false` as soon as `f` does.
    #[inline]
    pub(crate) fn all_clear(&self, c: [f64; 2], r: f64, mut f: impl FnMut(u32) -> bool) -> bool {
        if self.items.is_empty() {
            return true;
        }
        if r <= GRID_MARGIN {
            // The common case: one cell.
            let (ix, iy) = self.cell_of(c[0], c[1]);
            let cell = iy * self.nx + ix;
            let (a, b) = (self.offsets[cell] as usize, self.offsets[cell + 1] as usize);
            return self.items[a..b].iter().all(|&i| f(i));
        }
        let extra = r - GRID_MARGIN;
        let (x0, y0) = self.cell_of(c[0] - extra, c[1] - extra);
        let (x1, y1) = self.cell_of(c[0] + extra, c[1] + extra);
        for iy in y0..=y1 {
            for ix in x0..=x1 {
                let cell = iy * self.nx + ix;
                let (a, b) = (self.offsets[cell] as usize, self.offsets[cell + 1] as usize);
                for &i in &self.items[a..b] {
                    if !f(i) {
                        return false;
                    }
                }
            }
        }
        true
    }
}

/// Per small cell, a lower bound on the distance from its points to every static obstacle, at
/// most [`CLEARANCE_CAP`] (module doc); kept squared, so neither building nor asking takes a
/// square root.
#[derive(Debug, Clone, Default)]
pub(crate) struct ClearanceMap {
    origin: [f64; 2],
    inv_cell: f64,
    nx: usize,
    ny: usize,
    /// Squared gaps, m², row-major (`iy * nx + ix`); empty when there are no static obstacles.
    gaps2: Vec<f64>,
}

impl ClearanceMap {
    fn build(bounds: &Bounds, w: f64, h: f64, obstacles: &[ObstacleGeometry]) -> Self {
        if obstacles.is_empty() || !(w.is_finite() && h.is_finite()) {
            return Self::default();
        }
        let cell = MIN_CLEARANCE_CELL.max((w * h / MAX_CLEARANCE_CELLS).sqrt());
        let nx = ((w / cell).ceil() as usize).max(1);
        let ny = ((h / cell).ceil() as usize).max(1);
        let origin = [bounds.xmin, bounds.ymin];
        let mut gaps2 = vec![CLEARANCE_CAP * CLEARANCE_CAP; nx * ny];
        let index = |v: f64, n: usize| cell_index(v, cell, n);
        // The squared gap along one axis between cell `i` (from `o`) and the interval `[lo, hi]`.
        let axis_gap2 = |i: usize, o: f64, lo: f64, hi: f64| {
            let (a, b) = (o + i as f64 * cell, o + (i + 1) as f64 * cell);
            let d = (lo - b).max(a - hi).max(0.0);
            d * d
        };
        let mut dx2 = Vec::new();
        for o in obstacles {
            let b = o.aabb_at(0.0);
            // A cell more on every side: rounding never leaves a nearer cell at the cap.
            let x0 = index(b[0] - CLEARANCE_CAP - origin[0], nx).saturating_sub(1);
            let x1 = (index(b[2] + CLEARANCE_CAP - origin[0], nx) + 1).min(nx - 1);
            let y0 = index(b[1] - CLEARANCE_CAP - origin[1], ny).saturating_sub(1);
            let y1 = (index(b[3] + CLEARANCE_CAP - origin[1], ny) + 1).min(ny - 1);
            dx2.clear();
            dx2.extend((x0..=x1).map(|ix| axis_gap2(ix, origin[0], b[0], b[2])));
            for iy in y0..=y1 {
                let dy2 = axis_gap2(iy, origin[1], b[1], b[3]);
                let row = &mut gaps2[iy * nx + x0..=iy * nx + x1];
                // Box to box: no point of the cell is nearer any point of the obstacle.
                for (g, &d) in row.iter_mut().zip(&dx2) {
                    *g = g.min(d + dy2);
                }
            }
        }
        Self {
            origin,
            inv_cell: 1.0 / cell,
            nx,
            ny,
            gaps2,
        }
    }

    /// Whether a disc about `c` (inside the bounds) of radius `r` certainly touches no static
    /// obstacle.
    #[inline]
    pub(crate) fn disc_clear(&self, c: [f64; 2], r: f64) -> bool {
        if self.gaps2.is_empty() {
            return true;
        }
        let ix = clamped_cell((c[0] - self.origin[0]) * self.inv_cell, self.nx);
        let iy = clamped_cell((c[1] - self.origin[1]) * self.inv_cell, self.ny);
        // Strictly (touching is colliding), and a nanometre short, for a point that rounding
        // puts in the next cell.
        let reach = r + 1e-9;
        self.gaps2
            .get(iy * self.nx + ix)
            .is_some_and(|&g2| reach * reach < g2)
    }
}
