//! What an agent knows about its surroundings: sensed obstacles (static and moving), the world
//! bounds, and the other agents' timed trajectories; with the broad phase the checker uses.
//!
//! Static obstacles sit in a uniform grid over the bounds (compressed rows: one offset array and
//! one index array, no allocation per query). Each obstacle is registered in every cell its
//! axis-aligned box, grown by [`GRID_MARGIN`], touches, so a car footprint whose bounding disc is
//! at most that margin needs only the one cell under its centre. A finer clearance map over
//! the same bounds holds, per small cell, a lower bound on the distance from any point of the
//! cell to any static obstacle (the gap to the obstacles' boxes, capped): a footprint whose
//! bounding disc is smaller than that is clear without an exact test, which is where most of a
//! tree's ticks are. Moving obstacles and other agents are few and
//! time-indexed: they are tested one by one, each first by bounding discs.

use scenarios::geometry::{Footprint, ObstacleGeometry, PlacedFootprint};
use scenarios::{Bounds, Obstacle, ObstacleShape, VehicleParams};
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicU64, Ordering};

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

/// Revisions are unique across all `Knowledge` values, so a planner can tell "the same
/// knowledge as last cycle" without comparing it.
static NEXT_REVISION: AtomicU64 = AtomicU64::new(1);

fn next_revision() -> u64 {
    NEXT_REVISION.fetch_add(1, Ordering::Relaxed)
}

/// Another agent's committed trajectory, as received on the bus, with its footprint and the
/// distance to keep from it.
#[derive(Debug, Clone, PartialEq)]
pub struct OtherTrajectory {
    /// Timed rear-axle poses in time order (absolute time).
    pub points: Vec<ipc_types::TrajectoryPoint>,
    /// Footprint length, m.
    pub length: f64,
    /// Footprint width, m.
    pub width: f64,
    /// Rear bumper to rear axle, m.
    pub rear_overhang: f64,
    /// Footprints closer than this (m) at the same time conflict (SPEC 6).
    pub safety_distance: f64,
}

/// How much the cheap tests of [`PreparedOther::clear_of`] add to their bounds for rounding, m:
/// far above the error of a few float operations on coordinates of a few km, far below anything
/// that matters to a car.
const ROUNDING_MARGIN: f64 = 1e-6;

/// An other agent ready for time-indexed queries.
///
/// Most states a planner checks are far from most other agents, so [`PreparedOther::clear_of`]
/// tries two cheap tests before interpolating a pose: the box around everything the other car's
/// bounding disc covers over its whole trajectory, then the disc between the two points around
/// the query time. Both only ever answer "clear" when the exact test would, so they change
/// nothing but the cost.
#[derive(Debug, Clone)]
pub(crate) struct PreparedOther {
    points: Vec<ipc_types::TrajectoryPoint>,
    /// The bounding disc's centre at each point, computed as the exact test computes it.
    centres: Vec<[f64; 2]>,
    /// Per interval `i` (points `i` and `i + 1`): how far the disc centre at a time inside it
    /// can be from the straight line between the two centres. The centre is the rear axle plus
    /// `offset` along the heading; the axle moves on that line, the heading turns by `dtheta`,
    /// and a unit vector turned by `s dtheta` is within `dtheta^2 / 8` of the chord (the bound on
    /// linear interpolation with a second derivative of at most `dtheta^2`).
    bends: Vec<f64>,
    /// `[xmin, ymin, xmax, ymax]` of every centre and interval, bends and rounding included.
    reach_box: [f64; 4],
    footprint: Footprint,
    safety: f64,
}

impl PreparedOther {
    /// Keeps the finite points in time order; `None` when none is left.
    fn new(traj: OtherTrajectory) -> Option<Self> {
        let mut points: Vec<_> = traj
            .points
            .into_iter()
            .filter(|p| [p.t, p.x, p.y, p.theta, p.v].iter().all(|c| c.is_finite()))
            .collect();
        if points.is_empty() {
            return None;
        }
        points.sort_by(|a, b| a.t.total_cmp(&b.t));
        let size = |x: f64| if x.is_finite() && x > 0.0 { x } else { 0.0 };
        let length = size(traj.length);
        let params = VehicleParams {
            length,
            width: size(traj.width),
            rear_overhang: size(traj.rear_overhang).min(length),
            ..VehicleParams::default()
        };
        let footprint = Footprint::new(&params);
        let off = footprint.offset();
        let centres: Vec<[f64; 2]> = points
            .iter()
            .map(|p| {
                let (s, c) = p.theta.sin_cos();
                [p.x + off * c, p.y + off * s]
            })
            .collect();
        let bends: Vec<f64> = points
            .windows(2)
            .map(|w| {
                let dtheta = vehicle::wrap_angle(w[1].theta - w[0].theta);
                off.abs() * dtheta * dtheta / 8.0 + ROUNDING_MARGIN
            })
            .collect();
        let grow = bends.iter().copied().fold(ROUNDING_MARGIN, f64::max);
        let mut reach_box = [f64::INFINITY, f64::INFINITY, -f64::INFINITY, -f64::INFINITY];
        for c in &centres {
            reach_box = [
                reach_box[0].min(c[0]),
                reach_box[1].min(c[1]),
                reach_box[2].max(c[0]),
                reach_box[3].max(c[1]),
            ];
        }
        let reach_box = [
            reach_box[0] - grow,
            reach_box[1] - grow,
            reach_box[2] + grow,
            reach_box[3] + grow,
        ];
        Some(Self {
            points,
            centres,
            bends,
            reach_box,
            footprint,
            safety: size(traj.safety_distance),
        })
    }

    /// The rear-axle pose at `t` ([`pose_at`]).
    #[inline]
    pub(crate) fn pose_at(&self, t: f64) -> [f64; 3] {
        pose_at(&self.points, t)
    }

    /// The time of its last point: it stays there after.
    pub(crate) fn end_time(&self) -> f64 {
        self.points[self.points.len() - 1].t
    }

    /// Whether `fp` (bounding disc about `c` of radius `r`) keeps the safety distance from this
    /// agent at time `t`.
    #[inline]
    pub(crate) fn clear_of(&self, fp: &PlacedFootprint, c: [f64; 2], r: f64, t: f64) -> bool {
        let reach = r + self.footprint.bounding_radius() + self.safety;
        // The cheap tests (see the type's doc); NaN coordinates fall through to the exact one.
        let b = &self.reach_box;
        if c[0] < b[0] - reach || c[0] > b[2] + reach || c[1] < b[1] - reach || c[1] > b[3] + reach
        {
            return true;
        }
        let (first, last) = (self.points[0].t, self.points[self.points.len() - 1].t);
        if t > first && t < last {
            let (i, s) = bracket_index(&self.points, t);
            let (ca, cb) = (self.centres[i], self.centres[i + 1]);
            let (dx, dy) = (
                c[0] - (ca[0] + s * (cb[0] - ca[0])),
                c[1] - (ca[1] + s * (cb[1] - ca[1])),
            );
            let far = reach + self.bends[i];
            if dx * dx + dy * dy > far * far {
                return true;
            }
        }
        self.clear_of_exactly(fp, c, reach, t)
    }

    /// [`PreparedOther::clear_of`] without the cheap tests (`reach`: the distance between disc
    /// centres beyond which the footprints are clear).
    #[inline]
    fn clear_of_exactly(&self, fp: &PlacedFootprint, c: [f64; 2], reach: f64, t: f64) -> bool {
        let [x, y, theta] = self.pose_at(t);
        let (s, co) = theta.sin_cos();
        let off = self.footprint.offset();
        let oc = [x + off * co, y + off * s];
        let (dx, dy) = (c[0] - oc[0], c[1] - oc[1]);
        if dx * dx + dy * dy > reach * reach {
            return true;
        }
        let other = self.footprint.at(x, y, theta);
        if self.safety > 0.0 {
            // distance() is 0 for overlapping footprints, so this also rules out overlap.
            fp.distance(&other) >= self.safety
        } else {
            !fp.intersects(&other)
        }
    }
}

/// The rear-axle pose at `t` along timed points in time order: interpolated between points, the
/// first point before they start and the last one after they end (a car stays where it
/// stopped). `points` must not be empty.
pub(crate) fn pose_at(pts: &[ipc_types::TrajectoryPoint], t: f64) -> [f64; 3] {
    let (first, last) = (pts[0], pts[pts.len() - 1]);
    if t.is_nan() || t <= first.t {
        return [first.x, first.y, first.theta];
    }
    if t >= last.t {
        return [last.x, last.y, last.theta];
    }
    let (a, b, s) = bracket(pts, t);
    let dtheta = vehicle::wrap_angle(b.theta - a.theta);
    [
        a.x + s * (b.x - a.x),
        a.y + s * (b.y - a.y),
        a.theta + s * dtheta,
    ]
}

/// The speed at `t` along timed points (as [`pose_at`]; 0 after the end).
pub(crate) fn speed_at(pts: &[ipc_types::TrajectoryPoint], t: f64) -> f64 {
    let (first, last) = (pts[0], pts[pts.len() - 1]);
    if t.is_nan() || t <= first.t {
        return first.v;
    }
    if t >= last.t {
        return 0.0;
    }
    let (a, b, s) = bracket(pts, t);
    a.v + s * (b.v - a.v)
}

/// The two points around `t` (strictly inside the span) and the fraction between them.
fn bracket(
    pts: &[ipc_types::TrajectoryPoint],
    t: f64,
) -> (ipc_types::TrajectoryPoint, ipc_types::TrajectoryPoint, f64) {
    let (i, s) = bracket_index(pts, t);
    (pts[i], pts[i + 1], s)
}

/// The index `i` of the interval `[pts[i].t, pts[i + 1].t]` around `t` (strictly inside the
/// span: the last `i` with `pts[i].t <= t`) and the fraction of it at `t`.
#[inline]
fn bracket_index(pts: &[ipc_types::TrajectoryPoint], t: f64) -> (usize, f64) {
    let (first, last) = (pts[0], pts[pts.len() - 1]);
    // Points are (nearly always) evenly spaced: guess, then walk to the right interval.
    let n = pts.len();
    let guess = ((t - first.t) / (last.t - first.t) * (n - 1) as f64) as usize;
    let mut i = guess.min(n - 2);
    while i > 0 && pts[i].t > t {
        i -= 1;
    }
    while i + 2 < n && pts[i + 1].t <= t {
        i += 1;
    }
    let (a, b) = (pts[i], pts[i + 1]);
    let span = b.t - a.t;
    let s = if span > 0.0 {
        ((t - a.t) / span).clamp(0.0, 1.0)
    } else {
        1.0
    };
    (i, s)
}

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
    clearance: ClearanceMap,
}

impl Grid {
    fn build(bounds: &Bounds, obstacles: &[ObstacleGeometry]) -> Self {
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
    fn all_clear(&self, c: [f64; 2], r: f64, mut f: impl FnMut(u32) -> bool) -> bool {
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
struct ClearanceMap {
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
    fn disc_clear(&self, c: [f64; 2], r: f64) -> bool {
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

/// A known obstacle: as sensed (with positions moved back to t = 0) and its geometry.
#[derive(Debug, Clone)]
struct Known {
    obstacle: Obstacle,
    geometry: ObstacleGeometry,
}

/// What the agent knows (SPEC 5 step 1): the obstacles its sensing has revealed (kept once seen;
/// moving ones extrapolated along their straight line), the world bounds (walls), and the other
/// agents' timed trajectories (time-indexed obstacles, the coordination hook).
///
/// All times are absolute (the simulation clock).
#[derive(Debug, Clone)]
pub struct Knowledge {
    bounds: Bounds,
    known: BTreeMap<u32, Known>,
    statics: Vec<ObstacleGeometry>,
    moving: Vec<ObstacleGeometry>,
    grid: Grid,
    others: BTreeMap<u32, PreparedOther>,
    static_revision: u64,
    dynamic_revision: u64,
}

impl Knowledge {
    /// Knows only the bounds: unknown space is free.
    pub fn new(bounds: Bounds) -> Self {
        let mut k = Self {
            bounds,
            known: BTreeMap::new(),
            statics: Vec::new(),
            moving: Vec::new(),
            grid: Grid::default(),
            others: BTreeMap::new(),
            static_revision: next_revision(),
            dynamic_revision: next_revision(),
        };
        k.grid = Grid::build(&bounds, &[]);
        k
    }

    /// Merges sensed obstacles, whose positions are as seen at `t_sensed` (absolute time) and
    /// which keep their velocities; returns how many ids were not known before.
    ///
    /// Obstacles not in `obstacles` stay known (out of sensing range is not gone); one with a
    /// known id replaces the old record (a moving obstacle's track is re-anchored). Obstacles
    /// with non-finite numbers are ignored, as is a non-finite `t_sensed` for moving ones.
    pub fn set_obstacles(&mut self, obstacles: Vec<Obstacle>, t_sensed: f64) -> usize {
        let mut new = 0;
        let (mut static_changed, mut moving_changed) = (false, false);
        for o in obstacles {
            if !obstacle_is_finite(&o) {
                continue;
            }
            let anchored = if o.is_moving() {
                if !t_sensed.is_finite() {
                    continue;
                }
                o.translated([-o.velocity[0] * t_sensed, -o.velocity[1] * t_sensed])
            } else {
                o
            };
            match self.known.get(&anchored.id) {
                Some(k) if k.obstacle == anchored => continue,
                Some(k) => {
                    static_changed |= !k.obstacle.is_moving() || !anchored.is_moving();
                    moving_changed |= k.obstacle.is_moving() || anchored.is_moving();
                }
                None => {
                    new += 1;
                    static_changed |= !anchored.is_moving();
                    moving_changed |= anchored.is_moving();
                }
            }
            let geometry = ObstacleGeometry::new(&anchored);
            self.known.insert(
                anchored.id,
                Known {
                    obstacle: anchored,
                    geometry,
                },
            );
        }
        if static_changed {
            self.statics = self
                .known
                .values()
                .filter(|k| !k.obstacle.is_moving())
                .map(|k| k.geometry.clone())
                .collect();
            self.grid = Grid::build(&self.bounds, &self.statics);
            self.static_revision = next_revision();
        }
        if moving_changed {
            self.moving = self
                .known
                .values()
                .filter(|k| k.obstacle.is_moving())
                .map(|k| k.geometry.clone())
                .collect();
            self.dynamic_revision = next_revision();
        }
        new
    }

    /// Replaces agent `id`'s trajectory; one without a finite point is removed instead.
    pub fn set_other(&mut self, id: u32, traj: OtherTrajectory) {
        match PreparedOther::new(traj) {
            Some(p) => {
                self.others.insert(id, p);
            }
            None => {
                self.others.remove(&id);
            }
        }
        self.dynamic_revision = next_revision();
    }

    /// Forgets agent `id` (it left, or its trajectory went stale).
    pub fn remove_other(&mut self, id: u32) {
        if self.others.remove(&id).is_some() {
            self.dynamic_revision = next_revision();
        }
    }

    /// The world bounds.
    pub fn bounds(&self) -> &Bounds {
        &self.bounds
    }

    /// The known obstacles, by id, with positions at t = 0 (a moving one's `center_at(t)` is
    /// where it is at absolute time `t`).
    pub fn obstacles(&self) -> impl Iterator<Item = &Obstacle> {
        self.known.values().map(|k| &k.obstacle)
    }

    /// Ids of the agents whose trajectories are known.
    pub fn other_ids(&self) -> impl Iterator<Item = u32> + '_ {
        self.others.keys().copied()
    }

    /// The latest time any other agent's trajectory reaches (after it, every other agent stands
    /// still), if one is known.
    pub fn others_horizon(&self) -> Option<f64> {
        self.others.values().map(|o| o.end_time()).reduce(f64::max)
    }

    /// Whether anything known moves (moving obstacles or other agents).
    pub fn has_time_dependence(&self) -> bool {
        !self.moving.is_empty() || !self.others.is_empty()
    }

    /// Changes whenever the static part (static obstacles) changes; unique across all
    /// `Knowledge` values.
    pub fn static_revision(&self) -> u64 {
        self.static_revision
    }

    /// Changes whenever the time-dependent part (moving obstacles, other agents) changes.
    pub fn dynamic_revision(&self) -> u64 {
        self.dynamic_revision
    }

    /// Whether the clearance map alone shows a disc about `c` (inside the bounds) of radius `r`
    /// clear of every static obstacle (`false`: it cannot tell).
    #[inline]
    pub(crate) fn disc_clear(&self, c: [f64; 2], r: f64) -> bool {
        self.grid.clearance.disc_clear(c, r)
    }

    /// Calls `f` with every static obstacle that may touch a disc about `c` (inside the bounds)
    /// of radius `r`, unless the clearance map already says none can; stops and returns
    /// `false` as soon as `f` does.
    pub(crate) fn grid_clear(
        &self,
        c: [f64; 2],
        r: f64,
        mut f: impl FnMut(&ObstacleGeometry) -> bool,
    ) -> bool {
        self.grid.clearance.disc_clear(c, r)
            || self
                .grid
                .all_clear(c, r, |i| self.statics.get(i as usize).is_none_or(&mut f))
    }

    pub(crate) fn moving(&self) -> &[ObstacleGeometry] {
        &self.moving
    }

    pub(crate) fn others(&self) -> impl Iterator<Item = &PreparedOther> {
        self.others.values()
    }
}

fn obstacle_is_finite(o: &Obstacle) -> bool {
    let shape_ok = match &o.shape {
        ObstacleShape::Circle { center, radius } => {
            center.iter().all(|c| c.is_finite()) && radius.is_finite()
        }
        ObstacleShape::Rect {
            center,
            size,
            angle,
        } => center.iter().chain(size.iter()).all(|c| c.is_finite()) && angle.is_finite(),
        ObstacleShape::Polygon { points } => points.iter().flatten().all(|c| c.is_finite()),
    };
    shape_ok && o.velocity.iter().all(|c| c.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planner::PlannerRng;
    use ipc_types::TrajectoryPoint;

    /// A car that turns hard between its points (up to 0.6 rad a point, so the bends matter),
    /// with `safety` kept from it.
    fn swerving_other(rng: &mut PlannerRng, safety: f64) -> PreparedOther {
        let (mut x, mut y, mut theta) = (0.0, 0.0, 0.0);
        let points = (0..40)
            .map(|k| {
                theta = vehicle::wrap_angle(theta + 1.2 * (rng.uniform() - 0.5));
                let step = 3.0 * rng.uniform();
                x += step * theta.cos();
                y += step * theta.sin();
                TrajectoryPoint {
                    t: 0.04 * k as f64,
                    x,
                    y,
                    theta,
                    v: 2.0,
                }
            })
            .collect();
        PreparedOther::new(OtherTrajectory {
            points,
            length: 4.5,
            width: 1.8,
            rear_overhang: 0.5,
            safety_distance: safety,
        })
        .expect("finite points")
    }

    #[test]
    fn the_cheap_tests_never_change_the_answer() {
        let mut rng = PlannerRng::new(7, 1);
        let own = Footprint::new(&VehicleParams::default());
        let (mut clear, mut blocked) = (0, 0);
        for safety in [0.0, 2.0] {
            for _ in 0..50 {
                let other = swerving_other(&mut rng, safety);
                for _ in 0..400 {
                    // A time inside the trajectory, before it or after it.
                    let t = -0.2 + 1.8 * rng.uniform();
                    // A pose whose disc centre is near the edge of the other's reach at `t`,
                    // where a wrong cheap test would answer differently from the exact one.
                    let [ox, oy, otheta] = other.pose_at(t);
                    let reach = 2.0 * own.bounding_radius() + safety;
                    let (dist, dir) = (reach + 0.2 * (rng.uniform() - 0.5), 6.3 * rng.uniform());
                    let theta = 6.3 * rng.uniform();
                    let centre_x = ox + other.footprint.offset() * otheta.cos() + dist * dir.cos();
                    let centre_y = oy + other.footprint.offset() * otheta.sin() + dist * dir.sin();
                    let fp = own.at(
                        centre_x - own.offset() * theta.cos(),
                        centre_y - own.offset() * theta.sin(),
                        theta,
                    );
                    let (c, r) = (fp.center(), fp.bounding_radius());
                    let exact = other.clear_of_exactly(
                        &fp,
                        c,
                        r + other.footprint.bounding_radius() + other.safety,
                        t,
                    );
                    assert_eq!(other.clear_of(&fp, c, r, t), exact, "t = {t}, centre {c:?}");
                    if exact {
                        clear += 1;
                    } else {
                        blocked += 1;
                    }
                }
            }
        }
        // Both answers came up often, so the edge was actually probed.
        assert!(
            clear > 5000 && blocked > 5000,
            "clear {clear}, blocked {blocked}"
        );
    }

    #[test]
    fn the_bend_bound_covers_the_centre_between_two_points() {
        // Without the bend term the interval test would answer "clear" for a footprint that
        // touches the other car's disc between two points where it turns.
        let mut rng = PlannerRng::new(3, 2);
        let other = swerving_other(&mut rng, 0.0);
        let off = other.footprint.offset();
        let mut worst: f64 = 0.0;
        for i in 0..other.points.len() - 1 {
            for k in 1..20 {
                let s = k as f64 / 20.0;
                let t = other.points[i].t + s * (other.points[i + 1].t - other.points[i].t);
                let [x, y, theta] = other.pose_at(t);
                let exact = [x + off * theta.cos(), y + off * theta.sin()];
                let (ca, cb) = (other.centres[i], other.centres[i + 1]);
                let line = [ca[0] + s * (cb[0] - ca[0]), ca[1] + s * (cb[1] - ca[1])];
                let stray = (exact[0] - line[0]).hypot(exact[1] - line[1]);
                assert!(stray <= other.bends[i], "interval {i}, s {s}: {stray} m");
                worst = worst.max(stray);
            }
        }
        assert!(
            worst > 0.01,
            "the trajectory turned too little to test the bound: {worst}"
        );
    }

    #[test]
    fn the_clearance_map_and_the_grid_answer_as_a_test_against_every_obstacle() {
        use scenarios::ObstacleShape;
        let mut rng = PlannerRng::new(11, 3);
        let bounds = Bounds {
            xmin: -30.0,
            ymin: -20.0,
            xmax: 50.0,
            ymax: 40.0,
        };
        let mut k = Knowledge::new(bounds);
        let mut u = |lo: f64, hi: f64| lo + (hi - lo) * rng.uniform();
        let obstacles: Vec<Obstacle> = (0..40)
            .map(|id| {
                let center = [u(-30.0, 50.0), u(-20.0, 40.0)];
                let shape = match id % 3 {
                    0 => ObstacleShape::Circle {
                        center,
                        radius: u(0.3, 3.0),
                    },
                    1 => ObstacleShape::Rect {
                        center,
                        size: [u(0.5, 6.0), u(0.5, 6.0)],
                        angle: u(-3.0, 3.0),
                    },
                    _ => ObstacleShape::Polygon {
                        points: vec![
                            [center[0] - 2.0, center[1] - 1.0],
                            [center[0] + 2.5, center[1] - 0.5],
                            [center[0], center[1] + 2.0],
                        ],
                    },
                };
                Obstacle {
                    id,
                    shape,
                    velocity: [0.0, 0.0],
                }
            })
            .collect();
        k.set_obstacles(obstacles, 0.0);
        let own = Footprint::new(&VehicleParams::default());
        let (mut shortcut, mut clear, mut blocked) = (0, 0, 0);
        for _ in 0..20_000 {
            let fp = own.at(u(-30.0, 50.0), u(-20.0, 40.0), u(-3.2, 3.2));
            let (c, r) = (fp.center(), fp.bounding_radius());
            if !bounds.contains(c[0], c[1]) {
                continue;
            }
            let exact = k.statics.iter().all(|o| !o.intersects(&fp, 0.0));
            assert_eq!(
                k.grid_clear(c, r, |o| !o.intersects(&fp, 0.0)),
                exact,
                "centre {c:?}"
            );
            shortcut += usize::from(k.grid.clearance.disc_clear(c, r));
            if exact {
                clear += 1;
            } else {
                blocked += 1;
            }
        }
        // The shortcut decides most clear poses, and both answers came up often.
        assert!(shortcut > clear / 2, "shortcut {shortcut} of {clear} clear");
        assert!(
            blocked > 1000 && clear > 5000,
            "clear {clear}, blocked {blocked}"
        );
        // The checker's pose test, which tries a disc about the rear axle first, agrees with
        // the exact test too, walls included.
        use crate::planner::StateValidityChecker;
        let checker = crate::planner::KnowledgeChecker::new(&k, own);
        let mut axle_shortcut = 0;
        for _ in 0..20_000 {
            let (x, y, theta) = (u(-32.0, 52.0), u(-22.0, 42.0), u(-3.2, 3.2));
            let fp = own.at(x, y, theta);
            let exact = fp.inside(&bounds) && k.statics.iter().all(|o| !o.intersects(&fp, 0.0));
            assert_eq!(
                checker.pose_valid(x, y, theta, 0.0),
                exact,
                "({x}, {y}, {theta})"
            );
            let axle_r = own.bounding_radius() + own.offset().abs();
            axle_shortcut += usize::from(k.disc_clear([x, y], axle_r));
        }
        assert!(axle_shortcut > 1000, "axle shortcut {axle_shortcut}");
        // Never for a disc it does not cover: a pose touching an obstacle.
        for o in &k.statics {
            let [x, y] = o.center_at(0.0);
            assert!(!k.grid.clearance.disc_clear([x, y], 0.01));
        }
    }
}
