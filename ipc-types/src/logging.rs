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
