//! Who holds a run: the launcher whose pid is in the run's registration
//! ([`crate::names::registered_launcher`]), and whether that process still exists. The launcher
//! reads it to take over an id a dead launcher left; an attached monitor reads it to notice that
//! the run it watches has ended.

use crate::names::{registered_launcher, RunId};

/// The pid in the run's `launcher.pid`, if the file is there and holds one.
pub fn launcher_pid(run: &RunId) -> Option<i32> {
    std::fs::read_to_string(registered_launcher(run))
        .ok()
        .and_then(|t| t.trim().parse::<i32>().ok())
}

/// The pid of the live launcher holding `run`, if there is one.
pub fn live_launcher(run: &RunId) -> Option<i32> {
    launcher_pid(run).filter(|&pid| process_alive(pid))
}

/// Whether process `pid` exists (signal 0 tests without sending; `EPERM` means it exists but
/// belongs to someone else).
pub fn process_alive(pid: i32) -> bool {
    if pid <= 0 {
        return false;
    }
    // SAFETY: kill with signal 0 sends nothing; it only reports whether the process exists.
    let r = unsafe { libc::kill(pid, 0) };
    r == 0 || std::io::Error::last_os_error().raw_os_error() == Some(libc::EPERM)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn this_process_is_alive_and_an_exited_one_is_not() {
        assert!(process_alive(std::process::id() as i32));
        let mut child = std::process::Command::new("true")
            .spawn()
            .expect("true runs");
        let pid = child.id() as i32;
        child.wait().expect("true exits");
        assert!(!process_alive(pid));
        assert!(!process_alive(0));
        assert!(!process_alive(-1));
    }

    #[test]
    fn an_unregistered_run_has_no_launcher() {
        let run = RunId::new(&format!("nolauncher{}", std::process::id())).expect("valid id");
        assert_eq!(launcher_pid(&run), None);
        assert_eq!(live_launcher(&run), None);
    }
}
