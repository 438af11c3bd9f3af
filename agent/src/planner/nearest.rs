//! The nearest-node index of a tree: which nodes a leg may start from lie nearest a sample.
//!
//! Queries go through a kiddo k-d tree. kiddo's mutable tree trips an internal assertion when
//! it rebuilds itself after many spatially correlated insertions (nodes along legs are exactly
//! that), so the index is an immutable k-d tree over the older nodes, rebuilt when the newer
//! ones, searched linearly, exceed an eighth of it (amortised O(log n) per insertion, at most a
//! few hundred linear distance tests per query). Only nodes a leg may start from are indexed:
//! braking ones, about half of a grown tree, never are. Beside it, the nodes near the goal's
//! sampling disc are binned by position (the focus), so a goal sample with more nodes close by
//! than a query asks for (none of them far enough to leave from) is told apart without a query.

use super::PlanState;
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use std::num::NonZeroUsize;

/// What a sample's nearest-node query reports of a node: the state a leg's start is scored by,
/// copied beside the node's position in the index. Scoring the 48 nodes nearest a sample then
/// reads one compact array instead of 48 scattered nodes (a node carries its closed loop's
/// memory and is several hundred bytes), and the heading's sine and cosine are taken once per
/// node, not once per sample that finds it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Brief {
    /// The node's id.
    pub id: u32,
    /// Control ticks from the root.
    pub ticks: u32,
    /// Rear-axle position, m.
    pub x: f64,
    pub y: f64,
    /// Heading, rad, with its sine and cosine.
    pub theta: f64,
    pub sin: f64,
    pub cos: f64,
    /// Speed, m/s.
    pub v: f64,
    /// Time, s.
    pub t: f64,
}

impl Brief {
    /// The brief of node `id`, `ticks` from the root, at `s`.
    pub fn new(id: u32, ticks: u32, s: &PlanState) -> Self {
        let (sin, cos) = s.theta.sin_cos();
        Self {
            id,
            ticks,
            x: s.x,
            y: s.y,
            theta: s.theta,
            sin,
            cos,
            v: s.v,
            t: s.t,
        }
    }

    /// Whether `target` lies inside one of the node's minimum turning circles (radius
    /// `r_min`): not reachable without reversing.
    #[inline]
    pub fn turns_short_of(&self, target: [f64; 2], r_min: f64) -> bool {
        let inside = |side: f64| {
            let (cx, cy) = (
                self.x - side * r_min * self.sin,
                self.y + side * r_min * self.cos,
            );
            let (ex, ey) = (target[0] - cx, target[1] - cy);
            ex * ex + ey * ey < r_min * r_min
        };
        inside(1.0) || inside(-1.0)
    }
}

/// The nodes a leg may start from (not braking, at a finite position), for nearest-node
/// queries: a k-d tree over `points[..indexed]`, the rest searched linearly. Braking nodes
/// (about half of a grown tree: every leg brakes to rest) are never asked for, so they are not
/// indexed at all. Entries are pushed in id order, so an entry's position orders like its id.
#[derive(Default)]
pub(super) struct Index {
    /// Rear-axle positions (what the k-d tree and the linear scan read)...
    pub(super) points: Vec<[f64; 2]>,
    /// ...and, at the same positions, the nodes' briefs.
    pub(super) briefs: Vec<Brief>,
    /// Its items are positions in `points`.
    tree: Option<ImmutableKdTree<f64, 2>>,
    indexed: usize,
    /// The entries near the goal's sampling disc, once asked for.
    focus: Option<Focus>,
}

/// The entries near a disc (the goal's sampling disc), binned in a grid of square cells over
/// the square around it, kept up to date as entries are pushed: enough to tell cheaply whether
/// a point of the disc has many entries close by ([`Index::focus_on`] says why).
struct Focus {
    centre: [f64; 2],
    radius: f64,
    /// Every entry within `radius + near` of the centre is a member, so every entry within
    /// `near` of a point of the disc is.
    near: f64,
    /// `radius + near`, widened: the members' bound.
    reach: f64,
    /// The grid's lower-left corner (`centre - reach`), its cell side and cells per side.
    origin: [f64; 2],
    cell: f64,
    side: usize,
    /// The members' positions, by cell (row-major, `side * side` of them).
    cells: Vec<Vec<[f64; 2]>>,
}

/// A relative margin on the focus's bounds, far above the rounding of any distance, so that
/// the bounds hold for the computed distances too.
const FOCUS_MARGIN: f64 = 1e-9;

/// Cells per `near` of the focus's grid: a cell of half the shortest leg lies wholly within a
/// leg's length of a sample for most of the cells around it, so those count without a test.
const FOCUS_CELLS_PER_NEAR: f64 = 2.0;

/// The most cells per side of the focus's grid.
const FOCUS_MAX_SIDE: usize = 64;

/// `x` a little larger (for an upper bound).
fn widened(x: f64) -> f64 {
    x * (1.0 + FOCUS_MARGIN) + FOCUS_MARGIN
}

/// `x` a little smaller (for a lower bound).
fn narrowed(x: f64) -> f64 {
    x * (1.0 - FOCUS_MARGIN) - FOCUS_MARGIN
}

impl Focus {
    /// An empty focus on the disc about `centre` of `radius`, for distances up to `near`
    /// (all finite, not negative).
    fn new(centre: [f64; 2], radius: f64, near: f64) -> Self {
        let reach = widened(radius + near);
        let side = if near > 0.0 {
            let n = (2.0 * reach * FOCUS_CELLS_PER_NEAR / near).ceil();
            (n as usize).clamp(1, FOCUS_MAX_SIDE)
        } else {
            1
        };
        Self {
            centre,
            radius,
            near,
            reach,
            origin: [centre[0] - reach, centre[1] - reach],
            cell: 2.0 * reach / side as f64,
            side,
            cells: vec![Vec::new(); side * side],
        }
    }

    /// The column (or row) of the cells that holds coordinate `v` of axis `axis`, clamped to
    /// the grid (NaN maps to 0).
    fn column(&self, v: f64, axis: usize) -> usize {
        let c = ((v - self.origin[axis]) / self.cell).floor();
        if c >= 0.0 {
            (c as usize).min(self.side - 1)
        } else {
            0
        }
    }

    /// Adds the entry at `q` if it is near enough.
    fn offer(&mut self, q: [f64; 2]) {
        if dist2(q, self.centre).sqrt() <= self.reach {
            let at = self.column(q[1], 1) * self.side + self.column(q[0], 0);
            self.cells[at].push(q);
        }
    }

    /// The number of members.
    #[cfg(test)]
    fn len(&self) -> usize {
        self.cells.iter().map(Vec::len).sum()
    }

    /// Whether at least `k` members lie nearer `p` than `r` (the square root of the squared
    /// distance below `r`, as `candidates` judges a leg's start too near). The members are
    /// some of the entries, so a yes holds for the whole index; for `p` in the disc and `r` up
    /// to `near` the answer is exact.
    fn crowded(&self, p: [f64; 2], r: f64, k: usize) -> bool {
        let reach = widened(r);
        let (x0, x1) = (self.column(p[0] - reach, 0), self.column(p[0] + reach, 0));
        let (y0, y1) = (self.column(p[1] - reach, 1), self.column(p[1] + reach, 1));
        // A cell whose farthest corner is nearer than r (by the margin, which covers how the
        // members were binned) has every member nearer: counted whole.
        let inner = narrowed(r).max(0.0);
        let whole = |cx: usize, cy: usize| {
            let lo = [
                self.origin[0] + cx as f64 * self.cell,
                self.origin[1] + cy as f64 * self.cell,
            ];
            let far =
                |axis: usize, l: f64| (p[axis] - l).abs().max((p[axis] - l - self.cell).abs());
            let (fx, fy) = (far(0, lo[0]), far(1, lo[1]));
            fx * fx + fy * fy < inner * inner
        };
        let mut count = 0;
        for cy in y0..=y1 {
            for cx in x0..=x1 {
                if whole(cx, cy) {
                    count += self.cells[cy * self.side + cx].len();
                }
            }
        }
        if count >= k {
            return true;
        }
        let quick = widened(r * r);
        for cy in y0..=y1 {
            for cx in x0..=x1 {
                if whole(cx, cy) {
                    continue;
                }
                for &q in &self.cells[cy * self.side + cx] {
                    let d2 = dist2(q, p);
                    if d2 <= quick && d2.sqrt() < r {
                        count += 1;
                        if count >= k {
                            return true;
                        }
                    }
                }
            }
        }
        false
    }
}

/// Squared distance between two positions: one formula for every query, so that an entry's
/// distance (and a tie) is the same wherever the entry is held.
pub(super) fn dist2(q: [f64; 2], p: [f64; 2]) -> f64 {
    (q[0] - p[0]) * (q[0] - p[0]) + (q[1] - p[1]) * (q[1] - p[1])
}

/// The linear tail is re-indexed once it exceeds this or an eighth of the indexed nodes.
const MIN_LINEAR_TAIL: usize = 512;

impl Index {
    /// Whether at least `k` entries lie nearer `p` than `r`, when the focus
    /// ([`Index::focus_on`]) can tell cheaply (exact for `p` in its disc and `r` up to its
    /// `near`); `false` when it cannot.
    pub(super) fn crowded(&self, p: [f64; 2], r: f64, k: usize) -> bool {
        match &self.focus {
            Some(f) if dist2(p, f.centre) <= f.radius * f.radius => f.crowded(p, r, k),
            _ => false,
        }
    }

    /// Appends a node to the linear tail (a non-finite position, never nearest, is left out);
    /// [`Index::reindex_if_long`] moves the tail into the k-d tree, so a caller adding many
    /// nodes at once rebuilds it once, not again and again.
    pub(super) fn push_unindexed(&mut self, brief: Brief) {
        if brief.x.is_finite() && brief.y.is_finite() {
            let q = [brief.x, brief.y];
            if let Some(f) = &mut self.focus {
                f.offer(q);
            }
            self.points.push(q);
            self.briefs.push(brief);
        }
    }

    /// No entries, keeping the memory of the lists.
    pub(super) fn clear(&mut self) {
        self.points.clear();
        self.briefs.clear();
        self.tree = None;
        self.indexed = 0;
        self.focus = None;
    }

    /// Rebuilds the k-d tree over every entry once the linear tail is long.
    pub(super) fn reindex_if_long(&mut self) {
        if self.points.len() - self.indexed > MIN_LINEAR_TAIL.max(self.indexed / 8) {
            self.tree =
                ImmutableKdTree::new_from_source(&self.points, |q, axis| q[axis], |i, _| i as u32)
                    .ok();
            self.indexed = if self.tree.is_some() {
                self.points.len()
            } else {
                0
            };
        }
    }

    /// Keeps, from now on, the entries within `near` of any point within `radius` of
    /// `centre` binned in a grid about it, so that [`Focus::crowded`] answers for points of
    /// that disc by counting a few cells. The goal's samples are such points: a
    /// formation follower with a free way to its slot samples nothing else, thousands of times
    /// a cycle, most of them where its tree is thickest, and a k-d query for each cost more
    /// than all the rest of a sample that gives no leg. Nothing changes if already focused so.
    pub(super) fn focus_on(&mut self, centre: [f64; 2], radius: f64, near: f64) {
        if let Some(f) = &self.focus {
            if f.centre == centre && f.radius == radius && f.near == near {
                return;
            }
        }
        self.focus = None;
        let finite = centre[0].is_finite() && centre[1].is_finite();
        if !(finite && radius.is_finite() && near.is_finite() && radius >= 0.0 && near >= 0.0) {
            return;
        }
        let mut focus = Focus::new(centre, radius, near);
        let reach = focus.reach;
        let within: Vec<u32> = match &self.tree {
            Some(t) => t
                .query(&centre)
                .within::<SquaredEuclidean<f64>>(widened(reach * reach))
                .execute()
                .iter()
                .map(|r| r.item)
                .collect(),
            None => Vec::new(),
        };
        for i in within
            .into_iter()
            .chain(self.indexed as u32..self.points.len() as u32)
        {
            if let Some(&q) = self.points.get(i as usize) {
                focus.offer(q);
            }
        }
        self.focus = Some(focus);
    }

    /// The positions (in `points`) of the `k` nodes nearest `p`, nearest first, ties by id.
    pub(super) fn nearest(&self, p: [f64; 2], k: NonZeroUsize) -> Vec<u32> {
        let kk = k.get();
        let d2 = |q: [f64; 2]| dist2(q, p);
        // The k best so far as [`rank`] keys: by squared distance, then position (that is,
        // id): the id breaks ties (a parked node sits where its parent stopped), so the answer
        // does not depend on which nodes the k-d tree holds and which the tail.
        let mut best: Vec<u128> = Vec::with_capacity(4 * kk + 1);
        if let Some(t) = &self.tree {
            // One more than asked: the k-d tree picks among nodes tied at the k-th place as
            // it likes, and an equal (k + 1)-th distance shows such a tie; then every node
            // within the k-th distance is taken, so the id decides.
            let mut found = t
                .query(&p)
                .nearest_n::<SquaredEuclidean<f64>>(k.saturating_add(1))
                .unsorted()
                .execute();
            if found.len() > kk {
                // The k-th and (k + 1)-th distances, without sorting: `best` is sorted below.
                let (_, kth, rest) =
                    found.select_nth_unstable_by(kk - 1, |a, b| a.distance.total_cmp(&b.distance));
                let kth = kth.distance;
                let next = rest
                    .iter()
                    .map(|r| r.distance)
                    .fold(f64::INFINITY, f64::min);
                if next == kth {
                    // kiddo's radius query leaves out what lies at exactly the radius (a
                    // cluster of nodes at the k-th distance, all of the tie): ask a little
                    // further, the sort below cuts what is beyond.
                    found = t
                        .query(&p)
                        .within::<SquaredEuclidean<f64>>(widened(kth))
                        .execute();
                } else {
                    found.truncate(kk);
                }
            }
            best.extend(found.iter().filter_map(|r| {
                let q = self.points.get(r.item as usize)?;
                Some(rank(d2(*q), r.item))
            }));
            // One small sort, not an insertion per node.
            best.sort_unstable();
            best.truncate(kk);
        }
        // The tail's positions all come after the k-d tree's, so a tail node tied with the
        // k-th is not among the k: only a strictly nearer one gets in (a smaller key). The
        // tail, up to [`MIN_LINEAR_TAIL`] or an eighth of the index long (all of a young
        // tree's), is gathered unsorted and cut back to the k best each time 4k are held:
        // keeping the k sorted as nodes came in cost a shifting insertion for every one nearer
        // than the k-th.
        let mut worst = if best.len() == kk {
            best[kk - 1]
        } else {
            u128::MAX
        };
        for (i, q) in self.points[self.indexed..].iter().enumerate() {
            let key = rank(d2(*q), (self.indexed + i) as u32);
            if key >= worst {
                continue;
            }
            best.push(key);
            if best.len() == 4 * kk {
                best.select_nth_unstable(kk - 1);
                best.truncate(kk);
                worst = best[kk - 1];
            }
        }
        if best.len() > kk {
            best.select_nth_unstable(kk - 1);
            best.truncate(kk);
        }
        best.sort_unstable();
        best.into_iter().map(|key| key as u32).collect()
    }
}

/// The order every query answers in (nearest first, ties by position, that is, by id) as one
/// integer: the squared distance's bits above the position. A squared distance is `+0`,
/// positive or NaN (never `-0`), and for those the bits order as `total_cmp` does.
fn rank(d2: f64, position: u32) -> u128 {
    (u128::from(d2.to_bits()) << 32) | u128::from(position)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planner::PlannerRng;

    /// Pushes an entry at `p`.
    fn push_at(index: &mut Index, p: [f64; 2]) {
        index.push_unindexed(Brief {
            id: index.points.len() as u32,
            ticks: 0,
            x: p[0],
            y: p[1],
            theta: 0.0,
            sin: 0.0,
            cos: 1.0,
            v: 0.0,
            t: 0.0,
        });
    }

    /// An index of `n` points in a 50 m square where every point has a twin at the same spot (as
    /// a parked node has its parent's position), built node by node or all at once.
    fn twins(n: usize, at_once: bool) -> Index {
        let mut rng = PlannerRng::new(11, 3);
        let mut index = Index::default();
        for _ in 0..n / 2 {
            let p = [50.0 * rng.uniform(), 50.0 * rng.uniform()];
            for _ in 0..2 {
                push_at(&mut index, p);
                if !at_once {
                    index.reindex_if_long();
                }
            }
        }
        index.reindex_if_long();
        index
    }

    /// Brute force: the positions of the `k` entries nearest `p`, ties by position.
    fn brute(index: &Index, p: [f64; 2], k: usize) -> Vec<u32> {
        let mut all: Vec<(f64, u32)> = (0..index.points.len() as u32)
            .map(|i| (dist2(index.points[i as usize], p), i))
            .collect();
        all.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        all.iter().take(k).map(|x| x.1).collect()
    }

    #[test]
    fn nearest_finds_the_k_nearest_among_clusters() {
        // Legs toward different targets from one node share their first nodes exactly, so a
        // grown tree holds clusters of tens of nodes at one spot: a tie at the k-th place then
        // spans many nodes, some of them in the k-d tree and some in the tail.
        let mut rng = PlannerRng::new(3, 3);
        let mut index = Index::default();
        for c in 0..3000 {
            let p = [50.0 * rng.uniform(), 50.0 * rng.uniform()];
            for _ in 0..if c % 100 == 0 { 10 + c / 50 } else { 1 } {
                push_at(&mut index, p);
                index.reindex_if_long();
            }
        }
        assert!(index.tree.is_some() && index.indexed < index.points.len());
        let k = NonZeroUsize::new(48).expect("nonzero");
        for _ in 0..5000 {
            let p = [50.0 * rng.uniform(), 50.0 * rng.uniform()];
            assert_eq!(index.nearest(p, k), brute(&index, p, 48), "query {p:?}");
        }
        // A query at a cluster: a tie at distance zero.
        let at = index.points[0];
        assert_eq!(index.nearest(at, k), brute(&index, at, 48));
    }

    #[test]
    fn a_young_index_without_a_k_d_tree_finds_the_k_nearest_too() {
        // Up to MIN_LINEAR_TAIL entries are searched linearly, cut back to the k best as they
        // come: clusters there as well, so the cuts fall inside ties.
        let mut rng = PlannerRng::new(5, 1);
        let mut index = Index::default();
        while index.points.len() + 12 <= MIN_LINEAR_TAIL {
            let p = [20.0 * rng.uniform(), 20.0 * rng.uniform()];
            let copies = if rng.uniform() < 0.1 { 12 } else { 1 };
            for _ in 0..copies {
                push_at(&mut index, p);
            }
        }
        index.reindex_if_long();
        assert!(index.tree.is_none(), "all in the tail");
        for k in [1, 5, 48, 200] {
            let nk = NonZeroUsize::new(k).expect("nonzero");
            for _ in 0..500 {
                let p = [22.0 * rng.uniform() - 1.0, 22.0 * rng.uniform() - 1.0];
                assert_eq!(
                    index.nearest(p, nk),
                    brute(&index, p, k),
                    "k {k}, query {p:?}"
                );
            }
            let at = index.points[7];
            assert_eq!(
                index.nearest(at, nk),
                brute(&index, at, k),
                "k {k} at a node"
            );
        }
    }

    #[test]
    fn a_focused_index_tells_a_crowded_point_as_a_count_does() {
        let mut index = twins(3000, false);
        let (centre, radius, near) = ([25.0, 25.0], 0.75, 0.5);
        index.focus_on(centre, radius, near);
        let mut rng = PlannerRng::new(7, 2);
        let in_disc = |rng: &mut PlannerRng, r: f64| {
            let (rho, phi) = (
                r * rng.uniform().sqrt(),
                std::f64::consts::TAU * rng.uniform(),
            );
            [centre[0] + rho * phi.cos(), centre[1] + rho * phi.sin()]
        };
        let (mut yes, mut no) = (0, 0);
        for round in 0..40 {
            let f = index.focus.as_ref().expect("focused");
            // A small part of the index: the point of it.
            assert!(f.len() * 4 < index.points.len(), "round {round}");
            for _ in 0..100 {
                let p = in_disc(&mut rng, radius);
                for (r, k) in [(0.5, 48), (0.5, 6), (0.2, 3)] {
                    let count = (0..index.points.len())
                        .filter(|&i| dist2(index.points[i], p).sqrt() < r)
                        .count();
                    let crowded = f.crowded(p, r, k);
                    assert_eq!(crowded, count >= k, "{p:?} {r} {k}: {count}");
                    if crowded {
                        yes += 1;
                    } else {
                        no += 1;
                    }
                }
            }
            // New entries crowd the disc in clusters, as legs toward a slot share their first
            // nodes, some beyond the focus's reach.
            for _ in 0..3 {
                let p = in_disc(&mut rng, 3.0 * radius);
                for _ in 0..6 {
                    push_at(&mut index, p);
                }
                index.reindex_if_long();
            }
        }
        assert!(yes > 500 && no > 500, "{yes} {no}");
    }

    #[test]
    fn a_focused_index_counts_exactly_at_cell_edges_and_at_exactly_the_distance() {
        // Entries on a lattice of the grid's own spacing (cell corners and edges), queried at
        // lattice points with r a multiple of it: many entries at exactly r (not nearer), and
        // cells whose far corner lies at exactly r (not wholly nearer).
        let (centre, radius, near) = ([10.0, 10.0], 0.75, 0.5);
        let mut index = Index::default();
        index.focus_on(centre, radius, near);
        let step = index.focus.as_ref().expect("focused").cell / 2.0;
        for i in -20i32..=20 {
            for j in -20i32..=20 {
                let q = [centre[0] + i as f64 * step, centre[1] + j as f64 * step];
                for _ in 0..1 + (i + j).rem_euclid(3) {
                    push_at(&mut index, q);
                }
            }
        }
        let f = index.focus.as_ref().expect("focused");
        let mut checked = 0;
        for i in -6..=6 {
            for j in -6..=6 {
                let p = [centre[0] + i as f64 * step, centre[1] + j as f64 * step];
                if dist2(p, centre) > radius * radius {
                    continue;
                }
                for r in [near, 4.0 * step, 2.0 * step, 3.0 * step] {
                    let count = (0..index.points.len())
                        .filter(|&e| dist2(index.points[e], p).sqrt() < r)
                        .count();
                    for k in [count.saturating_sub(1).max(1), count, count + 1] {
                        assert_eq!(f.crowded(p, r, k), count >= k, "{p:?} {r} {k}: {count}");
                        checked += 1;
                    }
                }
            }
        }
        assert!(checked > 300, "{checked}");
    }

    #[test]
    fn nearest_finds_the_k_nearest_whatever_the_k_d_tree_holds() {
        let (grown, at_once) = (twins(3000, false), twins(3000, true));
        // The two hold different splits between the k-d tree and the linear tail.
        assert_ne!(grown.indexed, at_once.indexed);
        let mut rng = PlannerRng::new(5, 1);
        let k = NonZeroUsize::new(9).expect("nonzero");
        for _ in 0..2000 {
            let p = [50.0 * rng.uniform(), 50.0 * rng.uniform()];
            let a = grown.nearest(p, k);
            // Nearest first, twins by id.
            let d2 = |i: u32| {
                let q = grown.points[i as usize];
                (q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2)
            };
            assert!(a.windows(2).all(|w| (d2(w[0]), w[0]) < (d2(w[1]), w[1])));
            // The k nearest of all, by brute force, twins by id: exactly, even when the 9th
            // and 10th are twins (the k-d tree alone may pick either).
            assert_eq!(a, brute(&grown, p, 9), "query {p:?}");
            assert_eq!(a, at_once.nearest(p, k), "query {p:?}");
        }
    }
}
