//! The run's child processes: started with their logs, watched from one channel (their exits,
//! their first lines, the launcher's signals), stopped together however the launcher ends.

use super::*;

pub(super) enum Msg {
    Exited(usize, ExitStatus),
    Line(usize, String),
    Signal(i32),
}

pub(super) struct Child {
    pub(super) name: String,
    pub(super) pid: libc::pid_t,
    pub(super) log: PathBuf,
    pub(super) status: Option<ExitStatus>,
}

/// Blocks SIGINT and SIGTERM in this thread (and so in threads spawned after) and turns them into
/// messages to the current launch, from one thread started once per process (a process that
/// launches several runs, like `fleet experiment`, must not leave a stale thread that swallows
/// the next signal); children get the signals unblocked again before `exec`.
pub(super) fn forward_signals(tx: Sender<Msg>) {
    static STARTED: std::sync::Once = std::sync::Once::new();
    if let Ok(mut sink) = SIGNAL_SINK.lock() {
        *sink = Some(tx);
    }
    // SAFETY: plain POSIX signal-mask calls on a zeroed, then filled, sigset_t.
    unsafe {
        let mut set: libc::sigset_t = std::mem::zeroed();
        libc::sigemptyset(&mut set);
        libc::sigaddset(&mut set, libc::SIGINT);
        libc::sigaddset(&mut set, libc::SIGTERM);
        libc::pthread_sigmask(libc::SIG_BLOCK, &set, std::ptr::null_mut());
        STARTED.call_once(|| {
            std::thread::spawn(move || loop {
                let mut sig: libc::c_int = 0;
                if libc::sigwait(&set, &mut sig) == 0 {
                    if let Ok(sink) = SIGNAL_SINK.lock() {
                        if let Some(tx) = sink.as_ref() {
                            let _ = tx.send(Msg::Signal(sig));
                        }
                    }
                }
            });
        });
    }
}

pub(super) struct Processes {
    pub(super) children: Vec<Child>,
    pub(super) tx: Sender<Msg>,
    pub(super) exe: PathBuf,
    pub(super) log_dir: PathBuf,
}

impl Processes {
    pub(super) fn spawn(
        &mut self,
        name: &str,
        subcommand: &str,
        args: &[String],
    ) -> anyhow::Result<usize> {
        let log = self.log_dir.join(format!("{}.log", name.replace(' ', "-")));
        let log_file = std::fs::File::create(&log)
            .with_context(|| format!("cannot create {}", log.display()))?;
        let mut cmd = Command::new(&self.exe);
        cmd.arg(subcommand)
            .args(args)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::from(log_file));
        // SAFETY: only async-signal-safe calls between fork and exec.
        unsafe {
            cmd.pre_exec(|| {
                // Die with the launcher, however it dies.
                libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL);
                let mut set: libc::sigset_t = std::mem::zeroed();
                libc::sigemptyset(&mut set);
                libc::sigaddset(&mut set, libc::SIGINT);
                libc::sigaddset(&mut set, libc::SIGTERM);
                libc::pthread_sigmask(libc::SIG_UNBLOCK, &set, std::ptr::null_mut());
                Ok(())
            });
        }
        let mut child = cmd
            .spawn()
            .with_context(|| format!("cannot start {name} ({})", self.exe.display()))?;
        let idx = self.children.len();
        let stdout = child.stdout.take();
        let tx = self.tx.clone();
        if let Some(stdout) = stdout {
            let tx = tx.clone();
            std::thread::spawn(move || {
                for line in BufReader::new(stdout).lines() {
                    let Ok(line) = line else { break };
                    if tx.send(Msg::Line(idx, line)).is_err() {
                        break;
                    }
                }
            });
        }
        let pid = child.id() as libc::pid_t;
        std::thread::spawn(move || {
            if let Ok(status) = child.wait() {
                let _ = tx.send(Msg::Exited(idx, status));
            }
        });
        self.children.push(Child {
            name: name.to_string(),
            pid,
            log,
            status: None,
        });
        Ok(idx)
    }

    pub(super) fn signal_all(&self, sig: libc::c_int) {
        for c in self.children.iter().filter(|c| c.status.is_none()) {
            // SAFETY: kill(2) on a child we spawned and have not yet reaped.
            unsafe {
                libc::kill(c.pid, sig);
            }
        }
    }

    pub(super) fn running(&self) -> usize {
        self.children.iter().filter(|c| c.status.is_none()).count()
    }

    pub(super) fn log_tail(&self, idx: usize) -> String {
        let text = std::fs::read_to_string(&self.children[idx].log).unwrap_or_default();
        let lines: Vec<&str> = text.lines().collect();
        lines[lines.len().saturating_sub(8)..].join("\n")
    }
}

impl Drop for Processes {
    /// Whatever path leaves the launcher, nothing it started keeps running.
    fn drop(&mut self) {
        if self.running() == 0 {
            return;
        }
        self.signal_all(libc::SIGTERM);
        let deadline = Instant::now() + Duration::from_secs(3);
        while self.running() > 0 && Instant::now() < deadline {
            for c in &mut self.children {
                if c.status.is_none() {
                    let mut status: libc::c_int = 0;
                    // SAFETY: non-blocking waitpid on our own child.
                    let r = unsafe { libc::waitpid(c.pid, &mut status, libc::WNOHANG) };
                    if r == c.pid || r < 0 {
                        c.status = Some(std::os::unix::process::ExitStatusExt::from_raw(status));
                    }
                }
            }
            // Polling a handful of pids while they shut down; nothing else is waited on here.
            std::thread::yield_now();
        }
        self.signal_all(libc::SIGKILL);
    }
}

pub(super) fn describe(status: &ExitStatus) -> String {
    use std::os::unix::process::ExitStatusExt;
    match (status.code(), status.signal()) {
        (Some(code), _) => format!("exit code {code}"),
        (None, Some(sig)) => format!("signal {sig}"),
        _ => "unknown status".to_string(),
    }
}

/// Waits for child `idx` to print `ready` (plain or as a JSON line).
pub(super) fn await_ready(
    procs: &mut Processes,
    rx: &Receiver<Msg>,
    idx: usize,
    timeout: Duration,
) -> anyhow::Result<()> {
    let deadline = Instant::now() + timeout;
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        match rx.recv_timeout(left) {
            Ok(Msg::Line(i, line)) if i == idx => {
                if line.trim() == "ready" || line.contains("\"type\":\"ready\"") {
                    return Ok(());
                }
            }
            Ok(Msg::Line(..)) => {}
            Ok(Msg::Exited(i, status)) => {
                procs.children[i].status = Some(status);
                bail!(
                    "{} exited during start-up ({}); its log {}:\n{}",
                    procs.children[i].name,
                    describe(&status),
                    procs.children[i].log.display(),
                    procs.log_tail(i)
                );
            }
            Ok(Msg::Signal(_)) => bail!("interrupted during start-up"),
            Err(RecvTimeoutError::Timeout) => bail!(
                "{} did not start within {timeout:?}",
                procs.children[idx].name
            ),
            Err(RecvTimeoutError::Disconnected) => {
                bail!("lost contact with {}", procs.children[idx].name)
            }
        }
    }
}
