//! The `monitor` command line.
//!
//! `monitor --run-id R` attaches to a run that is already going (its scenario is found where the
//! launcher registered it) and prints collisions, events and progress as JSON lines until the run
//! ends. The launcher's own monitor also gets `--sync` and `--out DIR` and writes `report.json`,
//! `recording.bin` and the plots (`paths.svg`, `speed.svg`, see [`crate::plot`]).

use crate::run::{run, MonitorOptions, Source, Watcher};
use anyhow::Context;
use clap::Parser;
use ipc_types::names::{registered_clock, registered_scenario, registered_world, RunId};
use ipc_types::ClockMode;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

/// The fleet monitor: checks every footprint at every tick and reports collisions.
#[derive(Debug, Clone, PartialEq, Parser)]
#[command(name = "monitor", version)]
pub struct MonitorArgs {
    /// Run id of the run to watch.
    #[arg(long)]
    pub run_id: String,
    /// Scenario file or built-in name; by default the one the launcher registered for the run.
    #[arg(long)]
    pub scenario: Option<String>,
    /// Write `report.json`, `recording.bin` and the plots into this directory at the end.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Acknowledge every tick so a lockstep world waits for this monitor: what the launcher
    /// starts its own monitor with, so hidden from the help (an observer must not pace a run).
    #[arg(long, hide = true)]
    pub sync: bool,
    /// Where the cars come from: the world's truth, or the robots' state topics. With `states`,
    /// each robot's states are interpolated (by their own `sim_time` stamps) to common instants
    /// every control period, and an instant is checked once every robot still publishing has
    /// reached it: cars are compared at the same time whatever order or phase their drivers
    /// publish in (a robot that left holds nothing back; one gone quiet holds the others back
    /// for `--robot-timeout`, or for half a second if it is at its goal).
    #[arg(long, value_enum, default_value = "truth")]
    pub source: Source,
    /// Clock mode of the run, for the report (`lockstep` or `realtime`); by default the one the
    /// launcher registered for the run (`unknown` for a run not started by fleet).
    #[arg(long, value_enum)]
    pub clock: Option<ClockMode>,
    /// Simulated seconds between progress lines (0 for none).
    #[arg(long, allow_negative_numbers = true, default_value_t = 1.0)]
    pub progress_every: f64,
    /// With `--source states`: wall-clock seconds after which a robot whose state stopped
    /// arriving (its driver gone quiet) is declared dead, so the run can end [default: 10].
    /// Refused with `--source truth`, where the world declares a silent agent dead.
    #[arg(long, allow_negative_numbers = true)]
    pub robot_timeout: Option<f64>,
    /// Which committed trajectories `paths.svg` draws (with `--out`).
    #[arg(long, value_enum, default_value = "final")]
    pub plans: crate::plot::PlansShown,
    /// Stream the run as it goes to the Rerun viewer at this address (one the user started,
    /// e.g. `rerun+http://127.0.0.1:9876/proxy`, what `rerun` listens on by default); needs a
    /// fleet built with `--features rerun`.
    #[arg(long, value_name = "URL")]
    pub rerun: Option<String>,
}

impl MonitorArgs {
    /// The arguments that parse back into `self` (how the launcher starts its monitor).
    pub fn to_args(&self) -> Vec<String> {
        let Self {
            run_id,
            scenario,
            out,
            sync,
            source,
            clock,
            progress_every,
            robot_timeout,
            plans,
            rerun,
        } = self;
        runtime::command_line::CommandLine::new()
            .value("--run-id", run_id)
            .option("--scenario", scenario.as_ref())
            .option("--out", out.as_ref().map(|p| p.display()))
            .switch("--sync", *sync)
            .value("--source", source.name())
            .option("--clock", clock.as_ref())
            .value("--progress-every", progress_every)
            .option("--robot-timeout", robot_timeout.as_ref())
            .value("--plans", plans.name())
            .option("--rerun", rerun.as_ref())
            .into_vec()
    }
}

/// Makes the [`Watcher`] for `--rerun URL`, given the run's scenario and id (the launcher's
/// binary supplies it: the monitor does not build the Rerun SDK itself).
pub type WatcherFactory =
    dyn Fn(&str, &scenarios::Scenario, &RunId) -> anyhow::Result<Box<dyn Watcher>>;

/// `--robot-timeout` when not given, s.
const DEFAULT_ROBOT_TIMEOUT: f64 = 10.0;

/// Runs with parsed arguments; exit 0 when the report was written (or the watch ended), 2 on
/// bad input or a failed start.
pub fn main_with(args: MonitorArgs) -> ExitCode {
    main_watched(args, None)
}

/// [`main_with`], with what makes the watcher `--rerun` asks for (none: `--rerun` is refused).
pub fn main_watched(args: MonitorArgs, watchers: Option<&WatcherFactory>) -> ExitCode {
    runtime::logging::init();
    match run_args(&args, watchers) {
        Ok(()) => {
            runtime::logging::log_peak_memory();
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("monitor: error: {e:#}");
            ExitCode::from(2)
        }
    }
}

fn run_args(args: &MonitorArgs, watchers: Option<&WatcherFactory>) -> anyhow::Result<()> {
    let run_id = RunId::new(&args.run_id)?;
    let robot_timeout = match (args.source, args.robot_timeout) {
        (Source::Truth, Some(_)) => anyhow::bail!(
            "--robot-timeout applies to --source states only: with the world's truth the world \
             declares a silent agent dead (the launcher's --agent-timeout)"
        ),
        (_, t) => t.unwrap_or(DEFAULT_ROBOT_TIMEOUT),
    };
    anyhow::ensure!(
        robot_timeout.is_finite() && robot_timeout > 0.0,
        "--robot-timeout must be a positive number of seconds, got {robot_timeout}"
    );
    let scenario = match &args.scenario {
        Some(s) => scenarios::load_named(s)?,
        None => {
            let path = registered_scenario(&run_id);
            anyhow::ensure!(
                path.exists(),
                "no run {run_id} is registered (looked for {}); pass --scenario for a run not started by fleet",
                path.display()
            );
            scenarios::load(&path)?
        }
    };
    anyhow::ensure!(
        args.progress_every.is_finite() && args.progress_every >= 0.0,
        "--progress-every must be a number >= 0, got {}",
        args.progress_every
    );
    let options = MonitorOptions {
        source: args.source,
        sync: args.sync,
        clock: args.clock.or_else(|| {
            std::fs::read_to_string(registered_clock(&run_id))
                .ok()
                .and_then(|c| c.trim().parse().ok())
        }),
        // A run not started by fleet: the source tells (states stand for a world of robots).
        world: std::fs::read_to_string(registered_world(&run_id))
            .map(|w| w.trim().to_string())
            .unwrap_or_else(|_| match args.source {
                Source::Truth => "simulated".to_string(),
                Source::States => "external".to_string(),
            }),
        progress_every: args.progress_every,
        robot_timeout: Duration::try_from_secs_f64(robot_timeout).map_err(|_| {
            anyhow::anyhow!(
                "--robot-timeout must be a positive number of seconds a clock can hold, got {robot_timeout:?}"
            )
        })?,
    };
    let mut watcher = match (&args.rerun, watchers) {
        (None, _) => None,
        (Some(url), Some(make)) => Some(make(url, &scenario, &run_id)?),
        (Some(_), None) => anyhow::bail!(
            "--rerun: this fleet was built without Rerun support; build it with `cargo build \
             --release --features rerun`"
        ),
    };
    let watching: Option<&mut dyn Watcher> = match watcher.as_mut() {
        Some(w) => Some(w.as_mut()),
        None => None,
    };
    let (report, recording) = run(&scenario, &run_id, &options, watching)?;
    if let Some(dir) = &args.out {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        let path = dir.join("report.json");
        let text = serde_json::to_string_pretty(&report)?;
        std::fs::write(&path, text + "\n")
            .with_context(|| format!("cannot write {}", path.display()))?;
        recording.write(&dir.join("recording.bin"))?;
        // The report and the recording are what the run is judged by; a plot that cannot be
        // drawn is a warning, and `fleet plot DIR` can draw it again from the recording.
        if let Err(e) = crate::plot::write_run_plots(&recording, &scenario, dir, args.plans) {
            tracing::warn!("plots not written: {e}");
        }
        println!(
            "{}",
            serde_json::json!({"type": "finished", "report": path.display().to_string(), "complete": report.complete})
        );
    } else {
        println!(
            "{}",
            serde_json::json!({"type": "finished", "report": null, "complete": report.complete})
        );
    }
    Ok(())
}

/// `main` of the `monitor` binary.
pub fn main() -> ExitCode {
    main_with(MonitorArgs::parse())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plot::PlansShown;

    fn round_trip(args: &MonitorArgs) -> Result<MonitorArgs, String> {
        MonitorArgs::try_parse_from(std::iter::once("monitor".into()).chain(args.to_args()))
            .map_err(|e| e.to_string())
    }

    #[test]
    fn the_arguments_written_parse_back_into_the_same_struct() {
        let full = MonitorArgs {
            run_id: "r-1".into(),
            scenario: Some("four_agents".into()),
            out: Some("/tmp/run dir".into()),
            sync: true,
            source: Source::States,
            clock: Some(ClockMode::Realtime),
            progress_every: 0.5,
            robot_timeout: Some(3.0),
            plans: PlansShown::All,
            rerun: Some("rerun+http://127.0.0.1:9876/proxy".into()),
        };
        assert_eq!(round_trip(&full), Ok(full.clone()));
        let bare = MonitorArgs {
            scenario: None,
            out: None,
            sync: false,
            source: Source::Truth,
            clock: None,
            robot_timeout: None,
            plans: PlansShown::None,
            rerun: None,
            ..full
        };
        assert_eq!(round_trip(&bare), Ok(bare));
    }
}
