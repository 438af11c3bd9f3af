//! [`Commitment`]: the plan committed last, the few before it, and where the committed plan
//! ends in the tree. A cycle re-roots on the committed plan, an emergency stop brakes along
//! whichever of them is being driven, and a rejected plan gives way to the one before.

use crate::planner::propagator::NodeMemory;
use crate::planner::Plan;
use std::collections::VecDeque;

/// Earlier committed plans kept for braking along (the newest first).
const HISTORY: usize = 4;

/// A committed plan, with what re-deriving states on it needs.
#[derive(Debug, Clone)]
pub(super) struct Committed {
    /// The root's memory (where the plan starts).
    pub(super) memory: NodeMemory,
    /// The plan as returned.
    pub(super) plan: Plan,
    /// The tree nodes of the plan, root first, when the tree still holds them.
    pub(super) chain: Option<Vec<u32>>,
    /// Whether the first leg is a new one at the root (else it continues the leg the car is
    /// already on, and the executor does not reset the steering law).
    pub(super) first_leg_new: bool,
}

/// What the planner has committed to.
#[derive(Debug, Clone, Default)]
pub(super) struct Commitment {
    /// The plan committed last.
    current: Option<Committed>,
    /// Earlier committed plans, newest first, for braking along whichever is being driven.
    history: VecDeque<Committed>,
    /// The committed plan's end node in the current tree.
    pub(super) endpoint: Option<u32>,
    /// The goal end whose path the committed plan follows, in the current tree.
    pub(super) goal_end: Option<u32>,
}

impl Commitment {
    /// The plan committed last.
    pub(super) fn current(&self) -> Option<&Committed> {
        self.current.as_ref()
    }

    /// The plan committed last, as returned.
    pub(super) fn plan(&self) -> Option<&Plan> {
        self.current.as_ref().map(|c| &c.plan)
    }

    /// The committed plan, then the ones before it, newest first.
    pub(super) fn newest_first(&self) -> impl Iterator<Item = &Committed> {
        self.current.iter().chain(self.history.iter())
    }

    /// The tree nodes of the committed plan, root first, while the tree holds them.
    pub(super) fn chain(&self) -> Option<&[u32]> {
        self.current.as_ref()?.chain.as_deref()
    }

    /// The last node of the committed chain.
    pub(super) fn chain_end(&self) -> Option<u32> {
        self.chain()?.last().copied()
    }

    /// Commits `c`; the plan before it joins the history (its chain no longer needed).
    pub(super) fn commit(&mut self, c: Committed) {
        if let Some(old) = self.current.replace(c) {
            self.history.push_front(Committed { chain: None, ..old });
            self.history.truncate(HISTORY);
        }
    }

    /// Forgets the plan committed last: the one before it is the committed one again.
    pub(super) fn discard_last(&mut self) {
        self.current = self.history.pop_front();
        self.forget_ends();
    }

    /// The tree the chain's ids name is gone (re-rooted or reset).
    pub(super) fn forget_chain(&mut self) {
        if let Some(c) = self.current.as_mut() {
            c.chain = None;
        }
    }

    /// The committed ends no longer stand for the plan to keep (a new goal, a new tree).
    pub(super) fn forget_ends(&mut self) {
        self.endpoint = None;
        self.goal_end = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planner::propagator::ClosedLoopPropagator;
    use crate::planner::PlanState;

    fn committed(tag: f64, chain: Option<Vec<u32>>) -> Committed {
        let scenario =
            crate::planner::tests::load(scenarios::builtin_text("one_route").expect("a built-in"));
        let spec = &scenario.agents[0];
        let (guidance, speed) = crate::planner::controllers(spec, &scenario.control).unwrap();
        let propagator = ClosedLoopPropagator::new(
            spec.vehicle,
            crate::planner::ControllerMemory { guidance, speed },
            0.04,
            0.04,
            0.5,
        );
        let root = PlanState {
            x: tag,
            ..PlanState::default()
        };
        Committed {
            memory: propagator.fresh_memory(&root),
            plan: Plan {
                legs: Vec::new(),
                trajectory: vec![root.point()],
                steering: vec![0.0],
                reaches_goal: false,
            },
            chain,
            first_leg_new: true,
        }
    }

    fn tag(c: &Committed) -> f64 {
        c.plan.trajectory[0].x
    }

    #[test]
    fn a_commit_keeps_the_plans_before_it_newest_first_without_their_chains() {
        let mut c = Commitment::default();
        for k in 0..6 {
            c.commit(committed(k as f64, Some(vec![0, k])));
        }
        let tags: Vec<f64> = c.newest_first().map(tag).collect();
        assert_eq!(tags, [5.0, 4.0, 3.0, 2.0, 1.0]);
        assert_eq!(c.chain_end(), Some(5));
        assert!(c.newest_first().skip(1).all(|p| p.chain.is_none()));
    }

    #[test]
    fn discarding_the_last_plan_restores_the_one_before_and_forgets_the_ends() {
        let mut c = Commitment::default();
        c.commit(committed(1.0, Some(vec![0, 1])));
        c.commit(committed(2.0, Some(vec![0, 2])));
        c.endpoint = Some(2);
        c.goal_end = Some(2);
        c.discard_last();
        assert_eq!(c.current().map(tag), Some(1.0));
        assert_eq!((c.endpoint, c.goal_end), (None, None));
        // The restored plan's chain named an older tree: it is not taken for the current one.
        assert_eq!(c.chain(), None);
        c.discard_last();
        assert!(c.plan().is_none());
    }
}
