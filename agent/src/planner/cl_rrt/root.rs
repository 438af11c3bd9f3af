//! Steps 1 and 2 of a cycle: the root, the re-root on the committed plan, the re-check of what
//! was kept.

use super::*;

/// Where the new root lies on the committed chain.
pub(super) enum Located {
    /// Exactly on chain node `node`.
    AtNode(u32),
    /// Between two chain nodes, before `next`, on `next`'s leg.
    Between { next: u32, leg: u32 },
    /// At or after the end of the plan: the car holds at the end node.
    Parked { node: u32 },
}

impl ClRrt {
    /// Roots the tree at `root`: re-rooted on the committed plan when the root lies on it,
    /// fresh otherwise; then re-checks what was kept.
    pub(super) fn prepare_root(
        &mut self,
        root: PlanState,
        memory: Option<&ControllerMemory>,
        checker: &impl StateValidityChecker,
        stats: &mut CycleStats,
    ) {
        let located = self.locate(&root);
        let static_changed = checker.static_revision() != self.checked_static;
        let dynamic_changed = checker.dynamic_revision() != self.checked_dynamic;
        self.checked_static = checker.static_revision();
        self.checked_dynamic = checker.dynamic_revision();
        let (derived, located) = match located {
            Some((derived, Some(located))) => (derived, located),
            Some((derived, None)) => {
                // On the committed plan, but the tree no longer holds it (after an emergency
                // plan or a cycle without a plan): a fresh tree from the exact memory.
                self.reset_tree(root_node(root, derived, NONE));
                return;
            }
            None => {
                let memory = match memory {
                    Some(m) => self.propagator.memory_with(&root, m),
                    None => self.propagator.fresh_memory(&root),
                };
                self.reset_tree(root_node(root, memory, NONE));
                return;
            }
        };
        let time_shift = match located {
            Located::Parked { node } => self
                .tree
                .nodes
                .get(node as usize)
                .is_some_and(|n| n.state.t != root.t),
            _ => false,
        };
        let full = static_changed;
        let dynamic = full || dynamic_changed || (time_shift && checker.has_time_dependence());
        let same_root = match located {
            Located::AtNode(0) => true,
            Located::Parked { node: 0 } => !time_shift,
            _ => false,
        };
        let crowded = self.tree.poses.len() > self.crowded_poses;
        if same_root && !dynamic && !crowded {
            // The same root and nothing new to check against: the tree stands as it is.
            self.commitment.endpoint = self.commitment.chain_end();
            self.recompute_solved();
            return;
        }
        let spare = std::mem::replace(&mut self.spare, Tree::empty());
        let old = &self.tree;
        let parked = matches!(located, Located::Parked { .. });
        let (root_node_, seeds, shift) = match located {
            Located::AtNode(n) => {
                let src = &old.nodes[n as usize];
                (
                    Node {
                        parent: NONE,
                        poses: (0, 0),
                        ticks: 0,
                        ..src.clone()
                    },
                    old.children_of(n),
                    0.0,
                )
            }
            Located::Between { next, leg } => (root_node(root, derived, leg), vec![next], 0.0),
            Located::Parked { node } => {
                let src = &old.nodes[node as usize];
                let shift = root.t - src.state.t;
                let mut n = Node {
                    parent: NONE,
                    poses: (0, 0),
                    ticks: 0,
                    ..src.clone()
                };
                n.state.t = root.t;
                (n, old.children_of(node), shift)
            }
        };
        let endpoint = self.commitment.chain_end();
        let goal_end = self.commitment.goal_end;
        let mut protect = vec![false; old.nodes.len()];
        if let Some(chain) = self.commitment.chain() {
            for &n in chain {
                if let Some(p) = protect.get_mut(n as usize) {
                    *p = true;
                }
            }
        }
        let goal = self.goal;
        let in_goal = move |p: &PlanState| goal.contains(p.x, p.y);
        let dt = self.control_dt;
        let tuning = self.tuning;
        let mut checked = 0u64;
        // A tree too big to keep whole keeps its most promising subtrees.
        let priority = crowded.then(|| self.subtree_promise());
        let how = Reroot {
            root: root_node_,
            seeds: &seeds,
            shift,
            max_poses: self.keep_poses,
            protect: &protect,
            priority: priority.as_deref(),
        };
        let (tree, remap, pruned) = old.rebuilt(spare, how, in_goal, |node, poses| {
            if !dynamic {
                return Verdict {
                    valid: true,
                    park_ok: node.park_ok,
                };
            }
            checked += poses.len() as u64;
            let fp = checker.footprint();
            let valid = poses.iter().all(|p| {
                let placed = fp.at(p.x, p.y, p.theta);
                (!full || checker.static_valid(&placed)) && checker.dynamic_valid(&placed, p.t)
            });
            let park_ok = node.rest && valid && {
                checked += self.tuning.park_ticks as u64;
                park_clear(checker, &node.state, dt, &tuning)
            };
            Verdict { valid, park_ok }
        });
        stats.steps_checked += checked;
        stats.pruned = pruned;
        // The committed chain in the new ids, as far as it survived.
        let map = |n: u32| remap.get(n as usize).copied().unwrap_or(NONE);
        // Parked, the committed end is the new root itself.
        self.commitment.endpoint = if parked {
            Some(0)
        } else {
            endpoint.map(map).filter(|&n| n != NONE)
        };
        self.commitment.goal_end = goal_end.map(map).filter(|&n| n != NONE);
        self.spare = std::mem::replace(&mut self.tree, tree);
        // The chain's ids were the old tree's; the cycle commits a new one (or none).
        self.commitment.forget_chain();
        self.recompute_solved();
    }

    /// Per node, the best estimated arrival time at the goal over its subtree (its own: its
    /// time plus the travel time of the straight distance to the goal from its speed). Parents
    /// have smaller ids than their children, so one pass from the last id back suffices.
    pub(super) fn subtree_promise(&self) -> Vec<f64> {
        let g = [self.goal.x, self.goal.y];
        let nodes = &self.tree.nodes;
        let mut best: Vec<f64> = nodes
            .iter()
            .map(|n| {
                let d = (n.state.x - g[0]).hypot(n.state.y - g[1]);
                n.state.t + self.travel_time(d, n.state.v)
            })
            .collect();
        for i in (1..nodes.len()).rev() {
            let p = nodes[i].parent as usize;
            if p < i {
                best[p] = best[p].min(best[i]);
            }
        }
        best
    }

    pub(super) fn reset_tree(&mut self, root: Node) {
        std::mem::swap(&mut self.tree, &mut self.spare);
        self.tree.reset(root);
        self.commitment.forget_ends();
        self.solved = false;
        self.commitment.forget_chain();
    }

    pub(super) fn recompute_solved(&mut self) {
        self.solved = self.tree.ends().any(|(_, n)| self.is_exact_end(n));
    }

    /// Whether `root` is a tick of the committed plan (within the tolerances); then its full
    /// memory (re-derived by re-simulating the plan) and where it lies on the chain.
    pub(super) fn locate(&self, root: &PlanState) -> Option<(NodeMemory, Option<Located>)> {
        let c = self.commitment.current()?;
        let start = c.plan.start_time()?;
        let kf = (root.t - start) / self.control_dt;
        let k = kf.round();
        if k.is_nan()
            || k < 0.0
            || (root.t - (start + k * self.control_dt)).abs() > ROOT_TIME_TOLERANCE
        {
            return None;
        }
        let k = k as usize;
        let derived = self.derive(c, k);
        let s = derived.state();
        let close = |a: f64, b: f64| (a - b).abs() <= ROOT_STATE_TOLERANCE;
        let dtheta = vehicle::wrap_angle(s.theta - root.theta).abs();
        let same = close(s.x, root.x)
            && close(s.y, root.y)
            && dtheta <= ROOT_STATE_TOLERANCE
            && close(s.v, root.v)
            && close(s.delta, root.delta);
        if !same {
            return None;
        }
        let located = c.chain.as_ref().and_then(|chain| self.on_chain(chain, k));
        Some((derived, located))
    }

    /// Where tick `k` of the committed plan lies on its chain of tree nodes.
    pub(super) fn on_chain(&self, chain: &[u32], k: usize) -> Option<Located> {
        let nodes = &self.tree.nodes;
        let last = *chain.last()?;
        let end_ticks = nodes.get(last as usize)?.ticks as usize;
        if k >= end_ticks {
            return Some(Located::Parked { node: last });
        }
        let i = chain
            .iter()
            .rposition(|&n| nodes.get(n as usize).is_some_and(|x| x.ticks as usize <= k))?;
        let here = chain[i];
        if nodes[here as usize].ticks as usize == k {
            return Some(Located::AtNode(here));
        }
        let next = *chain.get(i + 1)?;
        Some(Located::Between {
            next,
            leg: nodes[next as usize].leg,
        })
    }

    /// The memory at tick `k` of a committed plan: re-simulated from its root along its legs,
    /// as the executor drives them; past the end the car holds.
    pub(super) fn derive(&self, c: &Committed, k: usize) -> NodeMemory {
        let total = c.plan.trajectory.len().saturating_sub(1);
        let mut left = k.min(total);
        let mut memory = c.memory.clone();
        for (i, leg) in c.plan.legs.iter().enumerate() {
            if left == 0 {
                break;
            }
            let run = leg.steps.unwrap_or(usize::MAX).min(left);
            let new_leg = i > 0 || c.first_leg_new;
            let mut r = self.propagator.rollout(&memory, leg, new_leg);
            let ran = r.run(run, |_, _| true);
            memory = r.memory();
            left -= ran;
            if ran < run {
                break;
            }
        }
        memory
    }

    /// The memory at `s` if it is a tick of the committed plan.
    pub(super) fn memory_at(&self, s: &PlanState) -> Option<NodeMemory> {
        self.locate(s).map(|(m, _)| m)
    }
}

/// A root node at `s` with `memory`, on leg `leg`.
pub(super) fn root_node(s: PlanState, memory: NodeMemory, leg: u32) -> Node {
    Node {
        parent: NONE,
        leg,
        poses: (0, 0),
        state: s,
        memory,
        ticks: 0,
        rest: false,
        park_ok: false,
        goal_entry: None,
        goal_tried: false,
        stop_tried: false,
        is_stop: false,
        braking: false,
    }
}
