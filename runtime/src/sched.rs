//! Scheduling priorities for real time.
//!
//! A car's controller must answer its state within a bound whatever else the machine does: the
//! planners of every agent want more CPU than two cores have, and other programs may run too.
//! So a real-time control loop asks for the fixed-priority `SCHED_FIFO` class (a thread that
//! blocks on the bus between ticks, so it takes little CPU and gets it at once); where the
//! operating system refuses (no `CAP_SYS_NICE` and no `RLIMIT_RTPRIO`), it stays an ordinary
//! thread and says so once. A planner thread runs nicer than everything else of its process,
//! and where it may, it grows its tree in the idle class and finishes each cycle in the
//! ordinary one ([`PlannerPriority`]).

use std::io;

/// The `SCHED_FIFO` priority of control loops: low in the 1-99 range, above every ordinary
/// thread, below the kernel's own real-time threads.
pub const CONTROL_PRIORITY: i32 = 10;

/// Puts the calling thread in `SCHED_FIFO` at `priority`.
pub fn raise_to_realtime(priority: i32) -> io::Result<()> {
    let param = libc::sched_param {
        sched_priority: priority,
    };
    // SAFETY: sched_setscheduler reads the sched_param we own; pid 0 is the calling thread.
    let r = unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) };
    if r == 0 {
        Ok(())
    } else {
        Err(io::Error::last_os_error())
    }
}

/// [`raise_to_realtime`] at [`CONTROL_PRIORITY`] for the control loop `what`, logging the
/// outcome; true if it took.
pub fn control_loop(what: &str) -> bool {
    match raise_to_realtime(CONTROL_PRIORITY) {
        Ok(()) => {
            tracing::info!("{what}: SCHED_FIFO priority {CONTROL_PRIORITY}");
            true
        }
        Err(e) => {
            tracing::info!(
                "{what}: stays an ordinary thread ({e}: SCHED_FIFO needs CAP_SYS_NICE or an \
                 RLIMIT_RTPRIO of at least {CONTROL_PRIORITY}); its answers may wait on a \
                 loaded machine"
            );
            false
        }
    }
}

/// Puts the calling thread in the ordinary class (`SCHED_OTHER`, whatever its creator had) at
/// `niceness` steps nicer than its process's.
pub fn lower_priority(niceness: i32) -> io::Result<()> {
    set_policy(libc::SCHED_OTHER)?;
    // SAFETY: gettid, getpriority and setpriority take plain integers. Linux applies
    // PRIO_PROCESS with a thread id to that one thread.
    unsafe {
        let tid = libc::gettid() as libc::id_t;
        let now = libc::getpriority(libc::PRIO_PROCESS, 0);
        let target = (now + niceness).min(19);
        if libc::setpriority(libc::PRIO_PROCESS, tid, target) != 0 {
            return Err(io::Error::last_os_error());
        }
    }
    Ok(())
}

/// Puts the calling thread in the non-real-time `policy` (`SCHED_OTHER`, `SCHED_IDLE`), keeping
/// its nice value.
fn set_policy(policy: libc::c_int) -> io::Result<()> {
    let param = libc::sched_param { sched_priority: 0 };
    // SAFETY: sched_setscheduler reads the sched_param we own; pid 0 is the calling thread.
    if unsafe { libc::sched_setscheduler(0, policy, &param) } != 0 {
        return Err(io::Error::last_os_error());
    }
    Ok(())
}

/// A planner thread's two priorities: growing its tree, which may use whatever CPU is spare,
/// and finishing a cycle (selecting, checking and handing over the plan), which is due at the
/// planning tick.
///
/// With more busy planners than cores, every planner's growth stops in the same milliseconds
/// before the common planning tick; a planner that stopped waits its turn behind the others
/// still growing, and its plan comes late. So where it may, a planner grows in `SCHED_IDLE`
/// (it runs only when no ordinary thread wants the core) and finishes as an ordinary thread,
/// which preempts the growing ones at once. Going back from `SCHED_IDLE` needs `CAP_SYS_NICE`
/// or an `RLIMIT_NICE` that allows the thread's nice value; without it the planner stays an
/// ordinary nice thread throughout.
#[derive(Debug)]
pub struct PlannerPriority {
    shifts: bool,
    growing: std::cell::Cell<bool>,
}

impl PlannerPriority {
    /// Lowers the calling thread by `niceness` ([`lower_priority`]) and finds out whether it may
    /// shift between the two classes.
    pub fn for_this_thread(niceness: i32) -> io::Result<Self> {
        lower_priority(niceness)?;
        // The same permission as leaving SCHED_IDLE at this nice value: lowering it by one.
        // SAFETY: plain integer calls on the calling thread.
        let shifts = unsafe {
            let tid = libc::gettid() as libc::id_t;
            let now = libc::getpriority(libc::PRIO_PROCESS, tid);
            let lowered = libc::setpriority(libc::PRIO_PROCESS, tid, now - 1) == 0;
            lowered && libc::setpriority(libc::PRIO_PROCESS, tid, now) == 0
        };
        Ok(Self {
            shifts,
            growing: std::cell::Cell::new(false),
        })
    }

    /// Whether growth runs in the idle class.
    pub fn shifts(&self) -> bool {
        self.shifts
    }

    /// The thread starts growing its tree.
    pub fn growing(&self) {
        if self.shifts && !self.growing.get() && set_policy(libc::SCHED_IDLE).is_ok() {
            self.growing.set(true);
        }
    }

    /// The thread stops growing: the rest of the cycle runs as an ordinary thread again.
    pub fn finishing(&self) {
        if self.growing.get() {
            if let Err(e) = set_policy(libc::SCHED_OTHER) {
                tracing::warn!("a planner thread cannot leave SCHED_IDLE: {e}");
            }
            self.growing.set(false);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_lowered_thread_is_nicer_and_ordinary() {
        let handle = std::thread::spawn(|| {
            // SAFETY: plain integer calls on the calling thread.
            let before = unsafe { libc::getpriority(libc::PRIO_PROCESS, libc::gettid() as u32) };
            lower_priority(5).expect("lowering a thread's priority needs no privilege");
            // SAFETY: as above.
            let (after, policy) = unsafe {
                (
                    libc::getpriority(libc::PRIO_PROCESS, libc::gettid() as u32),
                    libc::sched_getscheduler(0),
                )
            };
            (before, after, policy)
        });
        let (before, after, policy) = handle.join().expect("the thread ends");
        assert_eq!(after, (before + 5).min(19));
        assert_eq!(policy, libc::SCHED_OTHER);
    }

    #[test]
    fn a_planner_grows_idle_and_finishes_ordinary_where_it_may() {
        let handle = std::thread::spawn(|| {
            let p = PlannerPriority::for_this_thread(10).expect("lowering needs no privilege");
            // SAFETY: a plain call on the calling thread.
            let policy = || unsafe { libc::sched_getscheduler(0) };
            p.growing();
            let grown = policy();
            p.finishing();
            (p.shifts(), grown, policy())
        });
        let (shifts, grown, finished) = handle.join().expect("the thread ends");
        let expected = if shifts {
            libc::SCHED_IDLE
        } else {
            libc::SCHED_OTHER
        };
        assert_eq!(grown, expected);
        assert_eq!(finished, libc::SCHED_OTHER);
    }
}
