//! `fleet/<run-id>/agent/<id>/stats`: one planning cycle's figures.
//!
//! Publisher: a planning agent (one), once per planning cycle. Subscribers: the monitor, which
//! sums them into the report (cycles, mean and p99 cycle time, extensions, tree size, replans
//! caused by new obstacles).

use super::{finite, known, Header, MessageError, Validate};
use iceoryx2::prelude::ZeroCopySend;

/// One planning cycle.
///
/// | offset | field | type | meaning |
/// |---|---|---|---|
/// | 0 | `header` | [`Header`] | the planning tick |
/// | 32 | `agent` | u32 | robot id |
/// | 36 | `status` | u32 | a [`PlanStatus`]: 1 invalid start, 2 timeout, 3 approximate, 4 exact solution |
/// | 40 | `extensions` | u32 | tree extensions this cycle |
/// | 44 | `tree_size` | u32 | nodes after the cycle |
/// | 48 | `pruned` | u32 | nodes pruned by the re-check |
/// | 52 | `new_obstacles` | u32 | obstacles sensed for the first time this cycle |
/// | 56 | `steps_simulated` | u64 | closed-loop steps simulated |
/// | 64 | `steps_checked` | u64 | states checked for validity |
/// | 72 | `cycle_time` | f64 | wall-clock seconds the cycle took |
/// | 80 | `replanned` | u32 | 1 if new obstacles changed the plan |
/// | 84 | `reaches_goal` | u32 | 1 if the committed plan ends in the goal region |
/// | 88 | `skipped` | u32 | planning ticks passed over before this cycle because the one before was still running (real time) |
/// | 92 | `late` | u32 | 1 if the cycle's plan came after its start and was not driven (real time) |
/// | 96 | `budget` | f64 | wall-clock seconds the tree was allowed to grow (real time; 0 in lockstep) |
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("fleet::PlanStats")]
#[repr(C)]
pub struct PlanStats {
    /// Header.
    pub header: Header,
    /// Robot id.
    pub agent: u32,
    /// How the cycle ended, a [`PlanStatus`] as its number ([`PlanStats::plan_status`]).
    pub status: u32,
    /// Extensions this cycle.
    pub extensions: u32,
    /// Tree nodes after the cycle.
    pub tree_size: u32,
    /// Nodes pruned by the re-check.
    pub pruned: u32,
    /// Obstacles sensed for the first time.
    pub new_obstacles: u32,
    /// Closed-loop steps simulated.
    pub steps_simulated: u64,
    /// States checked.
    pub steps_checked: u64,
    /// Wall-clock seconds of the cycle.
    pub cycle_time: f64,
    /// 1 if new obstacles changed the plan.
    pub replanned: u32,
    /// 1 if the committed plan ends in the goal region.
    pub reaches_goal: u32,
    /// Planning ticks passed over before this cycle because the one before was still running.
    pub skipped: u32,
    /// 1 if the plan came after its start and was not driven.
    pub late: u32,
    /// Wall-clock seconds the tree was allowed to grow (0 in lockstep).
    pub budget: f64,
}

/// How a planning cycle ended, as OMPL's planner status; on the wire its number, in
/// [`PlanStats::status`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u32)]
pub enum PlanStatus {
    /// The car's own state is not valid (it collides, or is not finite): no plan.
    InvalidStart = 1,
    /// No path to the goal is known and the plan, if any, does not end nearer to it.
    Timeout = 2,
    /// No path to the goal is known yet, but the plan ends nearer to it.
    ApproximateSolution = 3,
    /// A feasible path to the goal region is known and the plan follows it.
    ExactSolution = 4,
}

impl PlanStatus {
    /// Every status, in the order of their numbers.
    pub const ALL: [PlanStatus; 4] = [
        PlanStatus::InvalidStart,
        PlanStatus::Timeout,
        PlanStatus::ApproximateSolution,
        PlanStatus::ExactSolution,
    ];

    /// Its number on the wire.
    pub fn wire(self) -> u32 {
        self as u32
    }

    /// The status a wire number stands for, if any.
    pub fn from_wire(n: u32) -> Option<Self> {
        Self::ALL.into_iter().find(|s| s.wire() == n)
    }
}

impl PlanStats {
    /// The cycle's status (`None` for a number no status has, which validation refuses).
    pub fn plan_status(&self) -> Option<PlanStatus> {
        PlanStatus::from_wire(self.status)
    }
}

impl Validate for PlanStats {
    fn validate(&self, known_ids: &[u32]) -> Result<(), MessageError> {
        const M: &str = "PlanStats";
        self.header.validate(M, known_ids)?;
        known(M, "agent", self.agent, known_ids)?;
        finite(M, "cycle_time", self.cycle_time)?;
        finite(M, "budget", self.budget)?;
        if self.plan_status().is_none() {
            return Err(MessageError::Unknown {
                message: M,
                field: "status",
                value: self.status as u64,
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_status_travels_as_its_number_and_no_other_number_validates() {
        for s in PlanStatus::ALL {
            assert_eq!(PlanStatus::from_wire(s.wire()), Some(s));
        }
        assert_eq!(PlanStatus::ExactSolution.wire(), 4);
        let stats = |status| PlanStats {
            agent: 1,
            status,
            ..PlanStats::default()
        };
        assert!(stats(1).validate(&[1]).is_ok());
        for n in [0, 5, u32::MAX] {
            assert_eq!(stats(n).plan_status(), None);
            assert!(stats(n).validate(&[1]).is_err(), "{n}");
        }
    }
}
