//! Who holds a run: the launcher whose pid is in the run's registration
//! ([`ipc_types::names::registered_launcher`]), and whether that process still exists. The launcher
//! reads it to take over an id a dead launcher left; an attached monitor reads it to notice that
//! the run it watches has ended.

use ipc_types::names::{registered_launcher, RunId};

/// What a launcher writes into the `launcher.pid` of the run it takes: its pid and its start
/// time ([`process_start_time`]), `"<pid> <start>"`; the pid alone where the start time cannot
/// be read.
pub fn launcher_record() -> String {
    let pid = std::process::id();
    match process_start_time(pid as i32) {
        Some(start) => format!("{pid} {start}"),
        None => pid.to_string(),
    }
}

/// The pid in the run's `launcher.pid` and the start time beside it (absent in a file that
/// gives only the pid), if the file is there and holds a pid.
fn launcher_entry(run: &RunId) -> Option<(i32, Option<u64>)> {
    let text = std::fs::read_to_string(registered_launcher(run)).ok()?;
    let mut words = text.split_whitespace();
    let pid = words.next()?.parse::<i32>().ok()?;
    Some((pid, words.next().and_then(|w| w.parse::<u64>().ok())))
}

/// The pid in the run's `launcher.pid`, if the file is there and holds one.
pub fn launcher_pid(run: &RunId) -> Option<i32> {
    launcher_entry(run).map(|(pid, _)| pid)
}

/// The pid of the live launcher holding `run`, if there is one: a process with that pid that,
/// where the file records the launcher's start time, started then (a pid the kernel has since
/// given to another process does not hold the run).
pub fn live_launcher(run: &RunId) -> Option<i32> {
    let (pid, start) = launcher_entry(run)?;
    if !process_alive(pid) {
        return None;
    }
    match (start, process_start_time(pid)) {
        (Some(recorded), Some(now)) if recorded != now => None,
        _ => Some(pid),
    }
}

/// When process `pid` started, in clock ticks since boot (field 22 of `/proc/<pid>/stat`):
/// with the pid it names one process for as long as the machine is up. `None` when it cannot
/// be read (no such process, no `/proc`).
pub fn process_start_time(pid: i32) -> Option<u64> {
    if pid <= 0 {
        return None;
    }
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // The command name, in parentheses, may hold spaces and parentheses: count fields from the
    // last ')', after which field 3 (the state) comes first.
    let after = &stat[stat.rfind(')')? + 1..];
    after.split_whitespace().nth(19)?.parse().ok()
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
    fn a_launcher_is_known_by_its_pid_and_start_time_so_a_reused_pid_holds_nothing() {
        let run = RunId::new(&format!("reused{}", std::process::id())).expect("valid id");
        let file = registered_launcher(&run);
        std::fs::create_dir_all(file.parent().expect("a directory")).expect("registry");
        let me = std::process::id() as i32;
        let start = process_start_time(me).expect("this process's start time");
        // Written as a launcher writes it, for this process: live.
        assert_eq!(launcher_record(), format!("{me} {start}"));
        std::fs::write(&file, launcher_record()).expect("writable");
        assert_eq!(
            (launcher_pid(&run), live_launcher(&run)),
            (Some(me), Some(me))
        );
        // The same pid, another start: the launcher is gone and its pid now someone else's.
        std::fs::write(&file, format!("{me} {}", start + 1)).expect("writable");
        assert_eq!((launcher_pid(&run), live_launcher(&run)), (Some(me), None));
        // A pid alone (an older launcher's file): judged by the pid.
        std::fs::write(&file, me.to_string()).expect("writable");
        assert_eq!(live_launcher(&run), Some(me));
        let _ = std::fs::remove_dir_all(file.parent().expect("a directory"));
    }

    #[test]
    fn an_unregistered_run_has_no_launcher() {
        let run = RunId::new(&format!("nolauncher{}", std::process::id())).expect("valid id");
        assert_eq!(launcher_pid(&run), None);
        assert_eq!(live_launcher(&run), None);
    }
}
