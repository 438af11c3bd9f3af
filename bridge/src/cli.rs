//! `fleet bridge`'s command line.

use crate::link::LinkOptions;
use crate::{BridgeOptions, BridgeReport};
use ipc_types::names::{registered_scenario, RunId};
use std::path::PathBuf;
use std::process::ExitCode;

/// Join one run's topics on this host to Zenoh, both ways.
#[derive(Debug, Clone, clap::Args)]
pub struct BridgeArgs {
    /// Run id of the run to bridge (the same on every host).
    #[arg(long)]
    pub run_id: String,
    /// Scenario file or built-in name (its robots name the services); by default the one the
    /// launcher registered for the run on this host.
    #[arg(long)]
    pub scenario: Option<String>,
    /// Zenoh endpoint to listen on, e.g. `tcp/0.0.0.0:7447` (repeatable).
    #[arg(long)]
    pub listen: Vec<String>,
    /// Zenoh endpoint to connect to, e.g. `tcp/10.0.0.2:7447` (repeatable).
    #[arg(long)]
    pub connect: Vec<String>,
    /// A Zenoh configuration file (JSON5), for anything the flags do not cover.
    #[arg(long)]
    pub zenoh_config: Option<PathBuf>,
    /// Also find peers by Zenoh's multicast scouting (off by default: a bridge meets only the
    /// endpoints it is given).
    #[arg(long)]
    pub multicast: bool,
    /// Write what it forwarded as JSON to this file on exit.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// For tests and measurements: hold what arrives from other hosts for MS milliseconds
    /// plus up to JITTER more (uniform, seeded), in arrival order.
    #[arg(long, value_name = "MS[,JITTER]")]
    pub inject_delay: Option<String>,
    /// The topics `--inject-delay` applies to (contract names, comma-separated: `trajectory,
    /// event` for what robots tell each other); default every topic.
    #[arg(long, value_delimiter = ',', requires = "inject_delay")]
    pub delay_topics: Vec<String>,
}

/// Runs with parsed arguments: exit 0 when the run ended or a signal stopped it, 2 on bad
/// input or a failure.
pub fn main_with(args: BridgeArgs) -> ExitCode {
    runtime::logging::init();
    match run_args(&args) {
        Ok(report) => {
            eprintln!(
                "bridge: {} after {:.1} s\n{}",
                if report.run_ended {
                    "the run ended"
                } else {
                    "stopped"
                },
                report.seconds,
                report.counts.table()
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("bridge: error: {e:#}");
            ExitCode::from(2)
        }
    }
}

fn run_args(args: &BridgeArgs) -> anyhow::Result<BridgeReport> {
    let run = RunId::new(&args.run_id)?;
    let scenario = match &args.scenario {
        Some(s) => scenarios::load_named(s)?,
        None => {
            let path = registered_scenario(&run);
            anyhow::ensure!(
                path.exists(),
                "no run {run} is registered on this host (looked for {}); pass --scenario",
                path.display()
            );
            scenarios::load(&path)?
        }
    };
    let inject_delay = match &args.inject_delay {
        Some(spec) => Some(
            spec.parse::<crate::delay::InjectedDelay>()?
                .only(&args.delay_topics)?,
        ),
        None => None,
    };
    let options = BridgeOptions {
        run,
        ids: scenario.agents.iter().map(|a| a.id).collect(),
        link: LinkOptions {
            listen: args.listen.clone(),
            connect: args.connect.clone(),
            config: args.zenoh_config.clone(),
            multicast: args.multicast,
        },
        inject_delay,
    };
    let report = crate::run(&options)?;
    if let Some(path) = &args.report {
        let json = serde_json::to_string_pretty(&report)?;
        std::fs::write(path, json)
            .map_err(|e| anyhow::anyhow!("cannot write {}: {e}", path.display()))?;
    }
    Ok(report)
}
