//! The end-to-end harness: runs the real `fleet` executable (which starts the world, monitor and
//! agent processes) in a fresh directory with a fresh run id, and inspects what it left.
//!
//! Every helper here is for tests; a failure panics with the command's output, so the test
//! report says what happened.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The `fleet` executable of this build: next to the test binary's `deps` folder. `cargo test
/// --workspace` builds it (the fleet crate has integration tests of its own); when only this
/// crate is tested it is built here once.
pub fn fleet_exe() -> PathBuf {
    let exe = std::env::current_exe().expect("the test binary knows its path");
    let profile_dir = exe
        .parent()
        .and_then(Path::parent)
        .expect("test binaries live in target/<profile>/deps");
    let fleet = profile_dir.join("fleet");
    if !fleet.exists() {
        let release = profile_dir.ends_with("release");
        let mut cmd = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()));
        cmd.args(["build", "--bin", "fleet"]);
        if release {
            cmd.arg("--release");
        }
        let status = cmd.status().expect("cargo runs");
        assert!(status.success(), "building the fleet binary failed");
    }
    fleet
}

/// How many seeds (1 to N) an end-to-end suite runs: `FLEET_E2E_SEEDS` when set (a whole
/// number of at least 1; anything else stops the test with a message), else `ci`, the count that
/// keeps `cargo test --workspace` inside the CI budget. `FLEET_E2E_SEEDS=20` runs the issues'
/// full sets.
pub fn seeds(ci: u64) -> u64 {
    match std::env::var("FLEET_E2E_SEEDS") {
        Ok(v) => match v.trim().parse::<u64>() {
            Ok(n) if n >= 1 => n,
            _ => panic!("FLEET_E2E_SEEDS must be a whole number of at least 1, got {v:?}"),
        },
        Err(_) => ci,
    }
}

/// The seeds an end-to-end suite runs: the listed `ci` ones (a seed that once failed, say),
/// and with `FLEET_E2E_SEEDS` set (as [`seeds`]) 1 to that number as well, in order, each once.
pub fn seed_list(ci: &[u64]) -> Vec<u64> {
    let mut list = ci.to_vec();
    if std::env::var_os("FLEET_E2E_SEEDS").is_some() {
        list.extend(1..=seeds(1));
        list.sort_unstable();
        list.dedup();
    }
    list
}

/// A unique run id for a test: its name and this process's id.
pub fn run_id(test: &str) -> String {
    let short: String = test
        .chars()
        .filter(|c| c.is_ascii_alphanumeric())
        .take(16)
        .collect();
    format!("t{}-{short}", std::process::id())
}

/// Where [`test_dir`] puts `test`'s directory (as it is: neither created nor emptied).
pub fn test_path(test: &str) -> PathBuf {
    std::env::temp_dir().join("fleet-e2e").join(run_id(test))
}

/// A fresh, empty directory for one test.
pub fn test_dir(test: &str) -> PathBuf {
    let dir = test_path(test);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir is writable");
    dir
}

/// What one `fleet run` left.
#[derive(Debug)]
pub struct RunOutcome {
    /// The run's directory.
    pub dir: PathBuf,
    /// Its run id.
    pub run_id: String,
    /// The process output.
    pub output: Output,
    /// `report.json`, parsed, if written.
    pub report: Option<serde_json::Value>,
}

impl RunOutcome {
    /// The exit code (None if killed by a signal).
    pub fn code(&self) -> Option<i32> {
        self.output.status.code()
    }

    /// stdout and stderr, for assertion messages.
    pub fn transcript(&self) -> String {
        format!(
            "exit {:?}\n--- stdout\n{}\n--- stderr\n{}",
            self.output.status,
            String::from_utf8_lossy(&self.output.stdout),
            String::from_utf8_lossy(&self.output.stderr)
        )
    }

    /// The warning and error lines of the run's process logs (`logs/*.log`), each after its
    /// file's name: what a failed comparison prints, so CI's output says what the bus reported.
    pub fn log_warnings(&self) -> String {
        let mut out = String::new();
        let mut logs: Vec<PathBuf> = std::fs::read_dir(self.dir.join("logs"))
            .into_iter()
            .flatten()
            .flatten()
            .map(|e| e.path())
            .collect();
        logs.sort();
        for log in logs {
            let text = std::fs::read_to_string(&log).unwrap_or_default();
            for line in text
                .lines()
                .filter(|l| l.contains("WARN") || l.contains("ERROR"))
            {
                let name = log.file_name().unwrap_or_default().to_string_lossy();
                out.push_str(&format!("{name}: {line}\n"));
            }
        }
        out
    }

    /// The parsed report; panics with the transcript if there is none.
    pub fn report(&self) -> &serde_json::Value {
        self.report
            .as_ref()
            .unwrap_or_else(|| panic!("no report.json:\n{}", self.transcript()))
    }
}

/// `fleet run SCENARIO --out DIR --run-id ID --progress off [extra]` for test `test`.
pub fn run(test: &str, scenario: &str, extra: &[&str]) -> RunOutcome {
    let dir = test_dir(test).join("run");
    let id = run_id(test);
    let output = Command::new(fleet_exe())
        .args(["run", scenario, "--out"])
        .arg(&dir)
        .args(["--run-id", &id, "--progress", "off"])
        .args(extra)
        .output()
        .expect("fleet starts");
    let report = std::fs::read_to_string(dir.join("report.json"))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok());
    assert_no_leftovers(&id);
    RunOutcome {
        dir,
        run_id: id,
        output,
        report,
    }
}

/// No process of run `id` is alive and no shared-memory file of it is left.
pub fn assert_no_leftovers(id: &str) {
    let files = shared_memory_files(&format!("fleet_{id}_"));
    assert!(
        files.is_empty(),
        "shared-memory files of run {id} left behind: {files:?}"
    );
    let alive = processes_of(id);
    assert!(
        alive.is_empty(),
        "processes of run {id} still alive: {alive:?}"
    );
}

/// The names of the files in `/dev/shm` that start with `prefix`.
pub fn shared_memory_files(prefix: &str) -> Vec<String> {
    std::fs::read_dir("/dev/shm")
        .map(|d| {
            d.flatten()
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| n.starts_with(prefix))
                .collect()
        })
        .unwrap_or_default()
}

/// Pids (and command lines) of live processes whose command line names run `id`.
pub fn processes_of(id: &str) -> Vec<(i32, String)> {
    let mut found = Vec::new();
    let Ok(entries) = std::fs::read_dir("/proc") else {
        return found;
    };
    for e in entries.flatten() {
        let Ok(pid) = e.file_name().to_string_lossy().parse::<i32>() else {
            continue;
        };
        let Ok(raw) = std::fs::read(e.path().join("cmdline")) else {
            continue;
        };
        let cmdline = String::from_utf8_lossy(&raw).replace('\0', " ");
        // Zombies have an empty command line; a process being reaped is not alive.
        if cmdline.contains("--run-id")
            && cmdline.split_whitespace().any(|w| w == id)
            && !is_zombie(&e.path())
        {
            found.push((pid, cmdline));
        }
    }
    found
}

fn is_zombie(proc_dir: &Path) -> bool {
    std::fs::read_to_string(proc_dir.join("stat"))
        .map(|s| {
            s.rsplit(')')
                .next()
                .is_some_and(|rest| rest.trim_start().starts_with('Z'))
        })
        .unwrap_or(false)
}

/// The report without the fields that name the machine rather than the run (`wall_time`, and
/// `origin`, the path of the run directory's scenario copy), for comparing two runs.
pub fn without_wall_clock(report: &serde_json::Value) -> serde_json::Value {
    let mut r = report.clone();
    if let Some(obj) = r.as_object_mut() {
        obj.remove("wall_time");
        obj.remove("origin");
    }
    // Planning cycle times are wall clock too.
    for a in r["agents"].as_array_mut().into_iter().flatten() {
        if let Some(p) = a["planning"].as_object_mut() {
            p.remove("mean_cycle_ms");
            p.remove("p99_cycle_ms");
        }
    }
    r
}

/// Reads `reader` line by line until a line contains `needle`; panics naming `what` if it ends
/// first.
pub fn read_until(reader: &mut impl std::io::BufRead, needle: &str, what: &str) {
    let mut line = String::new();
    loop {
        line.clear();
        let n = reader.read_line(&mut line).expect("readable");
        assert!(n > 0, "{what}: ended before a line with {needle:?}");
        if line.contains(needle) {
            return;
        }
    }
}

/// What a run whose agent was killed left: the launcher's exit code, its stdout and the rest of
/// its stderr, and the report.
pub struct KilledRun {
    /// The launcher's exit code.
    pub code: Option<i32>,
    /// Its standard output.
    pub stdout: String,
    /// Its standard error after what the test had read.
    pub stderr: String,
    /// `report.json`.
    pub report: serde_json::Value,
}

/// Kills agent `agent` of run `id` with SIGKILL, waits for the launcher `child` (whose stderr
/// the test reads through `err`) and reads the report from `dir`.
pub fn kill_agent_and_finish(
    child: std::process::Child,
    mut err: impl std::io::Read,
    id: &str,
    agent: u32,
    dir: &Path,
) -> KilledRun {
    let needle = format!("--id {agent}");
    let pid = processes_of(id)
        .into_iter()
        .find(|(_, cmd)| cmd.contains(" agent ") && cmd.contains(&needle))
        .unwrap_or_else(|| panic!("agent {agent} is running"))
        .0;
    // SAFETY: killing a process of our own test run.
    unsafe {
        libc::kill(pid, libc::SIGKILL);
    }
    let output = child.wait_with_output().expect("fleet ends");
    let mut stderr = String::new();
    err.read_to_string(&mut stderr).expect("stderr");
    let stdout = String::from_utf8_lossy(&output.stdout).into_owned();
    let report = std::fs::read_to_string(dir.join("report.json"))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or_else(|| panic!("no report: {stdout}\n{stderr}"));
    KilledRun {
        code: output.status.code(),
        stdout,
        stderr,
        report,
    }
}

/// Kills a process of the test's that is still running after a time limit, so a hang fails the
/// test (whatever reads its output sees it end) instead of stopping the suite for ever.
pub struct Watchdog {
    done: std::sync::mpsc::Sender<()>,
    thread: std::thread::JoinHandle<bool>,
}

impl Watchdog {
    /// Watches `child` for `limit`.
    pub fn new(child: &std::process::Child, limit: std::time::Duration) -> Self {
        let (done, ended) = std::sync::mpsc::channel::<()>();
        let pid = child.id() as i32;
        let thread = std::thread::spawn(move || {
            let hung = ended.recv_timeout(limit).is_err();
            if hung {
                // SAFETY: signals the process this test started.
                unsafe { libc::kill(pid, libc::SIGKILL) };
            }
            hung
        });
        Self { done, thread }
    }

    /// Stops watching; whether it had to kill the process.
    pub fn fired(self) -> bool {
        let _ = self.done.send(());
        self.thread.join().expect("watchdog")
    }
}

/// Reads the rest of `child`'s stdout from `out` and waits for it to exit; a watchdog kills it
/// after a minute, and then the test fails (what would otherwise hang for ever).
pub fn finish_within_a_minute(
    child: &mut std::process::Child,
    out: &mut impl std::io::Read,
) -> (std::process::ExitStatus, String) {
    let watchdog = Watchdog::new(child, std::time::Duration::from_secs(60));
    let mut rest = String::new();
    out.read_to_string(&mut rest).expect("readable");
    let status = child.wait().expect("the process ends");
    assert!(!watchdog.fired(), "it hung: {rest}");
    (status, rest)
}
