//! The tree's storage: nodes, the simulated states between them, the legs they drive, and the
//! nearest-node index over them ([`super::nearest`]); plus the copy that re-roots it between
//! cycles.
//!
//! Node `0` is always the root. Each other node owns the control ticks simulated from its parent
//! to itself (a range of the pose arena), so an edge can be re-checked against new knowledge
//! without re-simulating it, and a plan's trajectory is the concatenation of its nodes' ranges.

use super::nearest::{Brief, Index};
use super::propagator::NodeMemory;
use super::tuning::Tuning;
use super::{Leg, PlanState};
use std::num::NonZeroUsize;

/// "No node" / "no leg".
pub(crate) const NONE: u32 = u32::MAX;

/// One node of the tree.
#[derive(Debug, Clone)]
pub(crate) struct Node {
    /// The parent, [`NONE`] for the root.
    pub parent: u32,
    /// The leg driven from the parent to here ([`NONE`] for a root that is on no leg).
    pub leg: u32,
    /// `poses[start..end]`: the ticks after the parent up to and including this node.
    pub poses: (u32, u32),
    /// The state here (the last of its poses; the root's own state).
    pub state: PlanState,
    /// The closed loop's memory here.
    pub memory: NodeMemory,
    /// Control ticks from the root.
    pub ticks: u32,
    /// At rest at the end of its leg: a possible plan end.
    pub rest: bool,
    /// For a rest node: it also stays clear of moving things for the parking check.
    pub park_ok: bool,
    /// When the path root -> here first enters the goal region, if it does.
    pub goal_entry: Option<f64>,
    /// A direct leg to the goal was already tried from here.
    pub goal_tried: bool,
    /// A stop branch was already tried from here.
    pub stop_tried: bool,
    /// The end of a stop branch (a leg that only brings the car to rest).
    pub is_stop: bool,
    /// Its leg's reference is braking here (and it is not at rest): no leg branches from it,
    /// so no path slows down at the end of one leg only to speed up again on the next, the
    /// stop-and-go that made paths through the tree slow. A plan still ends by braking, at its
    /// last leg's end or along a stop branch; rest nodes stay open for a car that must wait.
    pub braking: bool,
}

impl Node {
    /// The rear-axle position.
    pub fn pos(&self) -> [f64; 2] {
        [self.state.x, self.state.y]
    }

    /// The number of ticks this node owns.
    pub fn pose_count(&self) -> usize {
        (self.poses.1 - self.poses.0) as usize
    }
}

/// How [`Tree::rebuilt`] re-roots a tree.
pub(crate) struct Reroot<'a> {
    /// The new root.
    pub root: Node,
    /// The old nodes that become its children, with their subtrees.
    pub seeds: &'a [u32],
    /// Every copied time moves by this (s); poses at or before the root's time are dropped
    /// (the part of an edge the car has already driven).
    pub shift: f64,
    /// Beyond this many poses only nodes flagged in `protect` (the committed chain) are copied.
    pub max_poses: usize,
    /// Per old node: always keep.
    pub protect: &'a [bool],
    /// Per old node, when given: the order of copying, lowest first, so that the most
    /// promising subtrees are the ones kept within `max_poses` (a parent always comes before
    /// its children, which are only queued once it is copied). `None`: breadth first.
    pub priority: Option<&'a [f64]>,
}

/// What a re-check says about a copied node.
pub(crate) struct Verdict {
    /// Its edge is still collision-free.
    pub valid: bool,
    /// For a rest node: the parking check passes.
    pub park_ok: bool,
}

/// The tree (module doc).
pub(crate) struct Tree {
    pub nodes: Vec<Node>,
    pub poses: Vec<PlanState>,
    pub legs: Vec<Leg>,
    /// The nodes pushed at rest (possible plan ends), in push order.
    pub rest_ids: Vec<u32>,
    index: Index,
}

/// Nodes a new tree has room for before its arenas grow.
const INITIAL_NODES: usize = 2048;

impl Clone for Tree {
    /// kiddo's trees are not all `Clone`: the clone re-indexes the nodes.
    fn clone(&self) -> Self {
        let mut t = Self {
            nodes: Vec::with_capacity(self.nodes.len()),
            poses: self.poses.clone(),
            legs: self.legs.clone(),
            rest_ids: Vec::new(),
            index: Index::default(),
        };
        for n in &self.nodes {
            t.push_unindexed(n.clone());
        }
        t.index.reindex_if_long();
        t
    }
}

impl std::fmt::Debug for Tree {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Tree")
            .field("nodes", &self.nodes.len())
            .field("poses", &self.poses.len())
            .field("legs", &self.legs.len())
            .finish()
    }
}

impl Tree {
    /// A tree of one root.
    pub fn with_root(root: Node) -> Self {
        let mut t = Self::empty();
        t.reset(root);
        t
    }

    /// No nodes at all, and no memory taken: arenas for [`Tree::reset`] to fill.
    pub fn empty() -> Self {
        Self {
            nodes: Vec::new(),
            poses: Vec::new(),
            legs: Vec::new(),
            rest_ids: Vec::new(),
            index: Index::default(),
        }
    }

    /// Makes this a tree of one root, keeping the memory its arenas hold. A planner reuses two
    /// trees' arenas in turn (the copy of a re-root goes into the other), because memory taken
    /// afresh each cycle costs a page fault per 4 KiB as it is first written, and that was a
    /// twentieth of the planner's time.
    pub fn reset(&mut self, root: Node) {
        self.nodes.clear();
        self.poses.clear();
        self.legs.clear();
        self.rest_ids.clear();
        self.index.clear();
        // Room for a first cycle's growth, so the arenas are not copied as they double.
        self.nodes.reserve(INITIAL_NODES);
        self.poses
            .reserve(INITIAL_NODES * Tuning::DEFAULT.node_spacing_ticks);
        self.legs.reserve(INITIAL_NODES / 8);
        self.index.points.reserve(INITIAL_NODES);
        self.index.briefs.reserve(INITIAL_NODES);
        self.push(root);
    }

    /// Adds a node (its parent must be in the tree) and indexes it; returns its id.
    pub fn push(&mut self, node: Node) -> u32 {
        let id = self.push_unindexed(node);
        self.index.reindex_if_long();
        id
    }

    /// [`Tree::push`] without rebuilding the index: the caller calls
    /// [`Index::reindex_if_long`] when it has added all its nodes.
    fn push_unindexed(&mut self, node: Node) -> u32 {
        let id = self.nodes.len() as u32;
        if !node.braking {
            self.index
                .push_unindexed(Brief::new(id, node.ticks, &node.state));
        }
        if node.rest {
            self.rest_ids.push(id);
        }
        self.nodes.push(node);
        id
    }

    /// The root and the rest nodes (the possible plan ends), with their ids.
    pub fn ends(&self) -> impl Iterator<Item = (u32, &Node)> {
        std::iter::once(0)
            .chain(self.rest_ids.iter().copied().filter(|&i| i != 0))
            .filter_map(|i| self.nodes.get(i as usize).map(|n| (i, n)))
            .filter(|(_, n)| n.rest)
    }

    /// The ids of up to `k` nodes nearest `p`, nearest first (ties by id), among those a leg
    /// may start from (not braking).
    pub fn nearest(&self, p: [f64; 2], k: usize) -> Vec<u32> {
        self.nearest_briefs(p, k)
            .into_iter()
            .map(|b| b.id)
            .collect()
    }

    /// Prepares [`Tree::crowded`] for points within `radius` of `centre` and distances up to
    /// `near` (`Index::focus_on`).
    pub fn focus_on(&mut self, centre: [f64; 2], radius: f64, near: f64) {
        self.index.focus_on(centre, radius, near);
    }

    /// Whether at least `k` of the nodes a leg may start from lie nearer `p` than `r`, when the
    /// focus ([`Tree::focus_on`]) can tell cheaply (exact for `p` in its disc and `r` up to its
    /// `near`); `false` when it cannot.
    pub fn crowded(&self, p: [f64; 2], r: f64, k: usize) -> bool {
        self.index.crowded(p, r, k)
    }

    /// [`Tree::nearest`], with each node's [`Brief`] (by reference: a ring of 48 copied was a
    /// 3 KiB copy a sample).
    pub fn nearest_briefs(&self, p: [f64; 2], k: usize) -> Vec<&Brief> {
        match NonZeroUsize::new(k) {
            Some(k) => {
                let at = self.index.nearest(p, k);
                // Sized up front: collecting from `filter_map` grows the vector four or five
                // times for a ring of 48.
                let mut briefs = Vec::with_capacity(at.len());
                briefs.extend(
                    at.into_iter()
                        .filter_map(|i| self.index.briefs.get(i as usize)),
                );
                briefs
            }
            None => Vec::new(),
        }
    }

    /// The node ids from the root to `end`, root first.
    pub fn path_to(&self, end: u32) -> Vec<u32> {
        let mut chain = Vec::new();
        let mut n = end;
        while n != NONE && (n as usize) < self.nodes.len() {
            chain.push(n);
            n = self.nodes[n as usize].parent;
        }
        chain.reverse();
        chain
    }

    /// The poses a node owns.
    pub fn poses_of(&self, n: &Node) -> &[PlanState] {
        &self.poses[n.poses.0 as usize..n.poses.1 as usize]
    }

    /// Children lists in compressed rows: `list[offsets[i]..offsets[i + 1]]` are node i's.
    fn children(&self) -> (Vec<u32>, Vec<u32>) {
        let n = self.nodes.len();
        let mut offsets = vec![0u32; n + 1];
        for node in &self.nodes {
            if node.parent != NONE {
                offsets[node.parent as usize + 1] += 1;
            }
        }
        for i in 0..n {
            offsets[i + 1] += offsets[i];
        }
        let mut fill = offsets.clone();
        let mut list = vec![0u32; offsets[n] as usize];
        for (i, node) in self.nodes.iter().enumerate() {
            if node.parent != NONE {
                let slot = &mut fill[node.parent as usize];
                list[*slot as usize] = i as u32;
                *slot += 1;
            }
        }
        (offsets, list)
    }

    /// The ids of `n`'s children.
    pub fn children_of(&self, n: u32) -> Vec<u32> {
        self.nodes
            .iter()
            .enumerate()
            .filter(|(_, c)| c.parent == n)
            .map(|(i, _)| i as u32)
            .collect()
    }

    /// A new tree rooted at `how.root` with copies of the subtrees of `how.seeds` (old ids)
    /// hanging under it (see [`Reroot`]), built in the arenas of `out` (whatever it held is
    /// cleared). `check` re-checks each copied node (its new poses); a node that fails is
    /// dropped with its subtree.
    ///
    /// Returns the tree, the old -> new id map ([`NONE`] for dropped nodes) and the number of
    /// nodes dropped by `check`, descendants included.
    pub fn rebuilt(
        &self,
        mut out: Tree,
        how: Reroot<'_>,
        in_goal: impl Fn(&PlanState) -> bool,
        mut check: impl FnMut(&Node, &[PlanState]) -> Verdict,
    ) -> (Tree, Vec<u32>, usize) {
        let Reroot {
            root,
            seeds,
            shift,
            max_poses,
            protect,
            priority,
        } = how;
        let (offsets, list) = self.children();
        out.reset(root);
        // Room for the copy and a cycle's growth after it: a node is several hundred bytes, and
        // doubling a full arena mid-cycle copied every one of them.
        let room = |n: usize| n + n / 2;
        out.nodes.reserve(room(self.nodes.len()));
        out.poses.reserve(room(self.poses.len().min(max_poses)));
        out.index.points.reserve(room(self.index.points.len()));
        out.index.briefs.reserve(room(self.index.briefs.len()));
        let mut remap = vec![NONE; self.nodes.len()];
        let mut leg_map = vec![NONE; self.legs.len()];
        let root_leg = out.nodes[0].leg;
        if let Some(slot) = leg_map.get_mut(root_leg as usize) {
            // The root keeps the leg it is on; it is copied first, so it gets new id 0.
            *slot = out.legs.len() as u32;
            out.legs.push(self.legs[root_leg as usize].clone());
        }
        out.nodes[0].leg = leg_map.get(root_leg as usize).copied().unwrap_or(NONE);
        let t_root = out.nodes[0].state.t;
        let mut pruned = 0usize;
        let mut queue = CopyQueue::new(priority);
        for &seed in seeds {
            queue.push(seed, 0);
        }
        while let Some((old, parent)) = queue.pop() {
            let Some(src) = self.nodes.get(old as usize) else {
                continue;
            };
            let protected = protect.get(old as usize).copied().unwrap_or(false);
            if out.poses.len() >= max_poses && !protected {
                continue;
            }
            let start = out.poses.len();
            out.poses.extend(
                self.poses_of(src)
                    .iter()
                    .map(|p| PlanState {
                        t: p.t + shift,
                        ..*p
                    })
                    .filter(|p| p.t > t_root + 1e-9),
            );
            let end = out.poses.len();
            if end == start {
                // Nothing left of this edge (cannot happen for a seed after the root tick).
                continue;
            }
            let parent_node = &out.nodes[parent as usize];
            let goal_entry = parent_node.goal_entry.or_else(|| {
                out.poses[start..end]
                    .iter()
                    .find(|p| in_goal(p))
                    .map(|p| p.t)
            });
            let ticks = parent_node.ticks + (end - start) as u32;
            let mut node = Node {
                parent,
                leg: NONE,
                poses: (start as u32, end as u32),
                state: PlanState {
                    t: src.state.t + shift,
                    ..src.state
                },
                memory: src.memory.clone(),
                ticks,
                rest: src.rest,
                park_ok: src.park_ok,
                goal_entry,
                goal_tried: src.goal_tried,
                // Retried after a re-root: the stop branch may have been pruned, or the
                // knowledge changed.
                stop_tried: false,
                is_stop: src.is_stop,
                braking: src.braking,
            };
            let verdict = check(&node, &out.poses[start..end]);
            if !verdict.valid {
                out.poses.truncate(start);
                pruned += 1 + descendants(old, &offsets, &list);
                continue;
            }
            node.park_ok = verdict.park_ok;
            if let Some(slot) = leg_map.get_mut(src.leg as usize) {
                if *slot == NONE {
                    *slot = out.legs.len() as u32;
                    out.legs.push(self.legs[src.leg as usize].clone());
                }
                node.leg = *slot;
            }
            let id = out.push_unindexed(node);
            remap[old as usize] = id;
            let (a, b) = (
                offsets[old as usize] as usize,
                offsets[old as usize + 1] as usize,
            );
            for &c in &list[a..b] {
                queue.push(c, id);
            }
        }
        // One k-d tree over the copy, not one every few hundred nodes as it grew.
        out.index.reindex_if_long();
        (out, remap, pruned)
    }
}

/// The nodes waiting to be copied, with their new parents: first in first out, or by priority.
enum CopyQueue<'a> {
    Fifo(std::collections::VecDeque<(u32, u32)>),
    Best {
        priority: &'a [f64],
        heap: std::collections::BinaryHeap<Queued>,
    },
}

/// A node in the priority queue; the heap is a max-heap, so the order is reversed.
struct Queued {
    priority: f64,
    old: u32,
    parent: u32,
}

impl PartialEq for Queued {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == std::cmp::Ordering::Equal
    }
}

impl Eq for Queued {}

impl PartialOrd for Queued {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Queued {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        // Lowest priority value first; ties by id, so the order is deterministic.
        other
            .priority
            .total_cmp(&self.priority)
            .then_with(|| other.old.cmp(&self.old))
    }
}

impl<'a> CopyQueue<'a> {
    fn new(priority: Option<&'a [f64]>) -> Self {
        match priority {
            Some(priority) => Self::Best {
                priority,
                heap: std::collections::BinaryHeap::new(),
            },
            None => Self::Fifo(std::collections::VecDeque::new()),
        }
    }

    fn push(&mut self, old: u32, parent: u32) {
        match self {
            Self::Fifo(q) => q.push_back((old, parent)),
            Self::Best { priority, heap } => heap.push(Queued {
                priority: priority.get(old as usize).copied().unwrap_or(f64::INFINITY),
                old,
                parent,
            }),
        }
    }

    fn pop(&mut self) -> Option<(u32, u32)> {
        match self {
            Self::Fifo(q) => q.pop_front(),
            Self::Best { heap, .. } => heap.pop().map(|q| (q.old, q.parent)),
        }
    }
}

/// How many nodes lie below `n`.
fn descendants(n: u32, offsets: &[u32], list: &[u32]) -> usize {
    let mut count = 0;
    let mut stack = vec![n];
    while let Some(x) = stack.pop() {
        let (a, b) = (
            offsets[x as usize] as usize,
            offsets[x as usize + 1] as usize,
        );
        count += b - a;
        stack.extend_from_slice(&list[a..b]);
    }
    count
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_node_holds_the_loops_state_not_its_parameters() {
        // Nodes are copied whenever the tree is re-rooted: with the plant's parameters and the
        // controllers' gains in each (as before NodeMemory kept only the state) one was 664
        // bytes.
        let size = std::mem::size_of::<Node>();
        assert!(size <= 320, "a node is {size} bytes");
    }
}
