//! The `world` command line: `world --scenario S --run-id R [--clock lockstep|realtime]`.

use crate::run::{run, WorldOptions};
use clap::Parser;
use ipc_types::names::RunId;
use ipc_types::ClockMode;
use std::process::ExitCode;
use std::time::Duration;

/// The fleet world: simulates every car and obstacle of a scenario and publishes their states.
#[derive(Debug, Clone, PartialEq, Parser)]
#[command(name = "world", version)]
pub struct WorldArgs {
    /// Scenario file, or the name of a built-in scenario.
    #[arg(long)]
    pub scenario: String,
    /// Run id: namespaces every service and shared-memory file of the run.
    #[arg(long)]
    pub run_id: String,
    /// Clock mode.
    #[arg(long, value_enum, default_value = "lockstep")]
    pub clock: ClockMode,
    /// Seconds of wall-clock time an agent may stay silent before it is declared dead, in
    /// either clock (in real time the watchdog already brakes a car whose commands are 0.2 s
    /// old).
    #[arg(long, allow_negative_numbers = true, default_value_t = 10.0)]
    pub agent_timeout: f64,
    /// Seconds to wait for every agent's hello at start-up.
    #[arg(long, allow_negative_numbers = true, default_value_t = 60.0)]
    pub startup_timeout: f64,
    /// Wait for the monitor's acknowledgement of every lockstep tick.
    #[arg(long)]
    pub monitor_sync: bool,
    /// Real time: write how soon each robot's commands answered its states (on time, late,
    /// unanswered, latency percentiles) to this JSON file at the end.
    #[arg(long)]
    pub timing_out: Option<std::path::PathBuf>,
}

impl WorldArgs {
    /// The arguments that parse back into `self` (how the launcher starts the world).
    pub fn to_args(&self) -> Vec<String> {
        let Self {
            scenario,
            run_id,
            clock,
            agent_timeout,
            startup_timeout,
            monitor_sync,
            timing_out,
        } = self;
        runtime::command_line::CommandLine::new()
            .value("--scenario", scenario)
            .value("--run-id", run_id)
            .value("--clock", clock)
            .value("--agent-timeout", agent_timeout)
            .value("--startup-timeout", startup_timeout)
            .switch("--monitor-sync", *monitor_sync)
            .option("--timing-out", timing_out.as_ref().map(|p| p.display()))
            .into_vec()
    }
}

fn seconds(name: &str, value: f64) -> anyhow::Result<Duration> {
    let refused = || {
        anyhow::anyhow!(
            "--{name} must be a positive number of seconds a clock can hold, got {value:?}"
        )
    };
    anyhow::ensure!(value > 0.0, refused());
    Duration::try_from_secs_f64(value).map_err(|_| refused())
}

/// Parses the arguments and runs; exit 0 on a completed run, 2 on bad input or a failed start.
pub fn main_with(args: WorldArgs) -> ExitCode {
    runtime::logging::init();
    match run_args(&args) {
        Ok(()) => {
            runtime::logging::log_peak_memory();
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("world: error: {e:#}");
            ExitCode::from(2)
        }
    }
}

fn run_args(args: &WorldArgs) -> anyhow::Result<()> {
    let scenario = scenarios::load_named(&args.scenario)?;
    let run_id = RunId::new(&args.run_id)?;
    let options = WorldOptions {
        clock: args.clock,
        agent_timeout: seconds("agent-timeout", args.agent_timeout)?,
        startup_timeout: seconds("startup-timeout", args.startup_timeout)?,
        monitor_sync: args.monitor_sync,
    };
    let summary = run(&scenario, &run_id, &options)?;
    if let (Some(path), Some(timing)) = (&args.timing_out, &summary.timing) {
        let text = serde_json::to_string_pretty(timing)?;
        std::fs::write(path, text + "\n")
            .map_err(|e| anyhow::anyhow!("cannot write {}: {e}", path.display()))?;
    }
    if let Some(t) = &summary.timing {
        tracing::info!(
            states = t.states,
            on_time = t.on_time,
            late = t.late,
            unanswered = t.unanswered,
            p50_ms = t.latency_ms.p50,
            p99_ms = t.latency_ms.p99,
            max_ms = t.latency_ms.max,
            "state-to-command latency"
        );
    }
    // The last tick stepped to; the monitor's `ticks` counts frames, tick 0 included: one more.
    tracing::info!(last_tick = summary.ticks, sim_time = summary.sim_time, dead = ?summary.dead, "world finished");
    Ok(())
}

/// `main` of the `world` binary.
pub fn main() -> ExitCode {
    main_with(WorldArgs::parse())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn round_trip(args: &WorldArgs) -> Result<WorldArgs, String> {
        WorldArgs::try_parse_from(std::iter::once("world".into()).chain(args.to_args()))
            .map_err(|e| e.to_string())
    }

    #[test]
    fn the_arguments_written_parse_back_into_the_same_struct() {
        let args = WorldArgs {
            scenario: "/tmp/a scenario.toml".into(),
            run_id: "r-1".into(),
            clock: ClockMode::Realtime,
            agent_timeout: 2.5,
            startup_timeout: 0.1 + 0.2,
            monitor_sync: false,
            timing_out: Some("/tmp/timing.json".into()),
        };
        assert_eq!(round_trip(&args), Ok(args.clone()));
        let lockstep = WorldArgs {
            clock: ClockMode::Lockstep,
            monitor_sync: true,
            timing_out: None,
            ..args
        };
        assert_eq!(round_trip(&lockstep), Ok(lockstep));
    }
}
