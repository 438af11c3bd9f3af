//! Real time: the planning side on a thread of its own, so the controller never waits for it.
//!
//! The controller submits a [`PlanRequest`] at a planning tick and goes on answering states with
//! commands from its committed plan; it polls for the [`PlanOutcome`] at every later tick. One
//! cycle is in flight at a time: a planning tick that comes while a cycle is still running is
//! passed over (and counted in the next cycle's figures).
//!
//! The thread runs at a lower scheduling priority than the controller (a higher nice value), so
//! on a machine with fewer cores than busy planners the controllers still get the CPU at once.

use crate::cycle::{PlanOutcome, PlanRequest, Planning};
use runtime::sched::PlannerPriority;
use std::sync::mpsc::{self, Receiver, Sender, TryRecvError};
use std::thread::JoinHandle;

/// How much nicer than the controller the planner thread runs (Linux nice steps).
const PLANNER_NICENESS: i32 = 10;

/// The planning side running on its own thread.
#[derive(Debug)]
pub struct PlannerThread {
    requests: Option<Sender<PlanRequest>>,
    outcomes: Receiver<PlanOutcome>,
    handle: Option<JoinHandle<Box<Planning>>>,
    busy: bool,
}

/// Why the planner thread could not be started or stopped.
#[derive(Debug, thiserror::Error)]
pub enum PlannerThreadError {
    /// The operating system refused a thread.
    #[error("cannot start the planner thread: {0}")]
    Spawn(std::io::Error),
    /// The planning side panicked.
    #[error("the planner thread panicked")]
    Panicked,
}

impl PlannerThread {
    /// Moves `planning` onto a new thread.
    pub fn spawn(mut planning: Box<Planning>, agent: u32) -> Result<Self, PlannerThreadError> {
        let (request_tx, request_rx) = mpsc::channel::<PlanRequest>();
        let (outcome_tx, outcome_rx) = mpsc::channel::<PlanOutcome>();
        let handle = std::thread::Builder::new()
            .name(format!("planner-{agent}"))
            .spawn(move || {
                planning.set_priority(lower_priority());
                while let Ok(request) = request_rx.recv() {
                    if outcome_tx.send(planning.cycle(request)).is_err() {
                        break;
                    }
                }
                // Cycles after this one run inline, on the controller's thread.
                planning.set_priority(None);
                planning
            })
            .map_err(PlannerThreadError::Spawn)?;
        Ok(Self {
            requests: Some(request_tx),
            outcomes: outcome_rx,
            handle: Some(handle),
            busy: false,
        })
    }

    /// Whether a cycle is running.
    pub fn busy(&self) -> bool {
        self.busy
    }

    /// Starts a cycle. False if one is running (the request is not taken) or the thread is gone.
    pub fn submit(&mut self, request: PlanRequest) -> bool {
        if self.busy {
            return false;
        }
        let sent = self
            .requests
            .as_ref()
            .is_some_and(|tx| tx.send(request).is_ok());
        self.busy = sent;
        sent
    }

    /// The finished cycle's outcome, if one finished since the last poll.
    pub fn poll(&mut self) -> Option<PlanOutcome> {
        match self.outcomes.try_recv() {
            Ok(outcome) => {
                self.busy = false;
                Some(outcome)
            }
            Err(TryRecvError::Empty) => None,
            Err(TryRecvError::Disconnected) => {
                self.busy = false;
                None
            }
        }
    }

    /// Stops the thread (after the cycle it may be running) and hands the planning side back.
    pub fn join(mut self) -> Result<Box<Planning>, PlannerThreadError> {
        self.requests = None;
        match self.handle.take() {
            Some(handle) => handle.join().map_err(|_| PlannerThreadError::Panicked),
            None => Err(PlannerThreadError::Panicked),
        }
    }
}

impl Drop for PlannerThread {
    fn drop(&mut self) {
        // Closing the channel ends the thread's loop; wait for it so no cycle outlives the agent.
        self.requests = None;
        if let Some(handle) = self.handle.take() {
            let _ = handle.join();
        }
    }
}

/// Lowers the calling thread's scheduling priority by [`PLANNER_NICENESS`] (and out of the
/// controller's real-time class, which it may have been spawned in), and gives it its growing
/// and finishing priorities. Failing is harmless (the planner then competes with the
/// controller as an equal), so it is only logged.
fn lower_priority() -> Option<PlannerPriority> {
    match PlannerPriority::for_this_thread(PLANNER_NICENESS) {
        Ok(p) => {
            if p.shifts() {
                tracing::info!("planner thread: grows in SCHED_IDLE, finishes each cycle at nice +{PLANNER_NICENESS}");
            } else {
                tracing::info!(
                    "planner thread: nice +{PLANNER_NICENESS} throughout (growing in SCHED_IDLE \
                     and finishing ordinary needs CAP_SYS_NICE or an RLIMIT_NICE of at least \
                     {}); its plans may come late on a loaded machine",
                    21 - PLANNER_NICENESS
                );
            }
            Some(p)
        }
        Err(e) => {
            tracing::warn!("cannot lower the planner thread's priority: {e}");
            None
        }
    }
}
