//! Scheduling priorities for real time.
//!
//! A car's controller must answer its state within a bound whatever else the machine does: the
//! planners of every agent want more CPU than two cores have, and other programs may run too.
//! So a real-time control loop asks for the fixed-priority `SCHED_FIFO` class (a thread that
//! blocks on the bus between ticks, so it takes little CPU and gets it at once); where the
//! operating system refuses (no `CAP_SYS_NICE` and no `RLIMIT_RTPRIO`), it stays an ordinary
//! thread and says so once. A planner thread runs nicer than everything else of its process.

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
    let param = libc::sched_param { sched_priority: 0 };
    // SAFETY: as above; gettid, getpriority and setpriority take plain integers. Linux applies
    // PRIO_PROCESS with a thread id to that one thread.
    unsafe {
        if libc::sched_setscheduler(0, libc::SCHED_OTHER, &param) != 0 {
            return Err(io::Error::last_os_error());
        }
        let tid = libc::gettid() as libc::id_t;
        *libc::__errno_location() = 0;
        let now = libc::getpriority(libc::PRIO_PROCESS, 0);
        let target = (now + niceness).min(19);
        if libc::setpriority(libc::PRIO_PROCESS, tid, target) != 0 {
            return Err(io::Error::last_os_error());
        }
    }
    Ok(())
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
}
