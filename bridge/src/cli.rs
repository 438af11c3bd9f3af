//! `fleet bridge`'s command line.

use crate::link::LinkOptions;
use crate::{BridgeOptions, BridgeReport};
use ipc_types::names::{registered_scenario, RunId};
use std::path::PathBuf;
use std::process::ExitCode;

/// Join one run's topics on this host to Zenoh, both ways.
#[derive(Debug, Clone, PartialEq, clap::Args)]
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

impl BridgeArgs {
    /// The arguments that parse back into `self` (how the launcher starts a bridge).
    pub fn to_args(&self) -> Vec<String> {
        let Self {
            run_id,
            scenario,
            listen,
            connect,
            zenoh_config,
            multicast,
            report,
            inject_delay,
            delay_topics,
        } = self;
        runtime::command_line::CommandLine::new()
            .value("--run-id", run_id)
            .option("--scenario", scenario.as_ref())
            .each("--listen", listen)
            .each("--connect", connect)
            .option("--zenoh-config", zenoh_config.as_ref().map(|p| p.display()))
            .switch("--multicast", *multicast)
            .option("--report", report.as_ref().map(|p| p.display()))
            .option("--inject-delay", inject_delay.as_ref())
            .joined("--delay-topics", delay_topics)
            .into_vec()
    }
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

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Debug, Parser)]
    struct Command {
        #[command(flatten)]
        args: BridgeArgs,
    }

    fn round_trip(args: &BridgeArgs) -> Result<BridgeArgs, String> {
        Command::try_parse_from(std::iter::once("bridge".into()).chain(args.to_args()))
            .map(|c| c.args)
            .map_err(|e| e.to_string())
    }

    #[test]
    fn the_arguments_written_parse_back_into_the_same_struct() {
        let full = BridgeArgs {
            run_id: "r-1".into(),
            scenario: Some("four_agents".into()),
            listen: vec!["tcp/0.0.0.0:7447".into(), "udp/0.0.0.0:7448".into()],
            connect: vec!["tcp/10.0.0.2:7447".into()],
            zenoh_config: Some("/etc/zenoh.json5".into()),
            multicast: true,
            report: Some("/tmp/run/bridge.json".into()),
            inject_delay: Some("100,20".into()),
            delay_topics: vec!["trajectory".into(), "event".into()],
        };
        assert_eq!(round_trip(&full), Ok(full.clone()));
        let bare = BridgeArgs {
            scenario: None,
            listen: Vec::new(),
            connect: Vec::new(),
            zenoh_config: None,
            multicast: false,
            report: None,
            inject_delay: None,
            delay_topics: Vec::new(),
            ..full
        };
        assert_eq!(round_trip(&bare), Ok(bare));
    }
}
