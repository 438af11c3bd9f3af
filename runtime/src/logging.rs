//! The one logging setup every fleet process uses: `tracing` to stderr, filtered by `RUST_LOG`
//! (`info` by default), without colour codes when stderr is not a terminal (the launcher sends
//! each child's stderr to a log file).

use std::io::IsTerminal;

/// Installs the subscriber; a second call does nothing.
pub fn init() {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info"));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(std::io::stderr().is_terminal())
        .with_target(false)
        .try_init();
}

/// This process's peak resident memory (`VmHWM` of `/proc/self/status`), in KiB; `None` where the
/// kernel does not say.
pub fn peak_resident_kib() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// Logs the peak resident memory at the end of a process, in the form `fleet bench bus` reads
/// back from the run's logs: `peak resident memory: <KiB> KiB`.
pub fn log_peak_memory() {
    if let Some(kib) = peak_resident_kib() {
        tracing::info!("peak resident memory: {kib} KiB");
    }
}
