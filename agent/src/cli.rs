//! The `agent` command line: `agent --scenario S --id N --run-id R [--clock lockstep|realtime]`.

use crate::node::{Agent, Budget};
use crate::run::run;
use clap::Parser;
use ipc_types::names::RunId;
use ipc_types::ClockMode;
use std::process::ExitCode;

/// One fleet robot: drives its car over the bus.
#[derive(Debug, Clone, PartialEq, Parser)]
#[command(name = "agent", version)]
pub struct AgentArgs {
    /// Scenario file, or the name of a built-in scenario.
    #[arg(long)]
    pub scenario: String,
    /// This robot's id in the scenario.
    #[arg(long, allow_negative_numbers = true)]
    pub id: u32,
    /// Run id: namespaces every service and shared-memory file of the run.
    #[arg(long)]
    pub run_id: String,
    /// Lockstep answers every tick; real time answers the newest.
    #[arg(long, value_enum, default_value = "lockstep")]
    pub clock: ClockMode,
    /// Write this agent's final planner tree to `DIR/tree-<id>.json` when it stops.
    #[arg(long)]
    pub tree_out: Option<std::path::PathBuf>,
}

impl AgentArgs {
    /// The arguments that parse back into `self` (how the launcher starts an agent).
    pub fn to_args(&self) -> Vec<String> {
        let Self {
            scenario,
            id,
            run_id,
            clock,
            tree_out,
        } = self;
        runtime::command_line::CommandLine::new()
            .value("--scenario", scenario)
            .value("--id", id)
            .value("--run-id", run_id)
            .value("--clock", clock)
            .option("--tree-out", tree_out.as_ref().map(|p| p.display()))
            .into_vec()
    }
}

/// Runs with parsed arguments; exit 0 when the agent ended normally, 2 on bad input or a
/// failed start.
pub fn main_with(args: AgentArgs) -> ExitCode {
    runtime::logging::init();
    let result = (|| -> anyhow::Result<()> {
        let scenario = scenarios::load_named(&args.scenario)?;
        let run_id = RunId::new(&args.run_id)?;
        let budget = Budget::for_scenario(&scenario, args.clock == ClockMode::Lockstep);
        let agent = Agent::start(&scenario, args.id, budget)?;
        let mut agent = agent;
        let exit = run(&scenario, &run_id, args.id, args.clock, &mut agent)?;
        if let (Some(dir), true) = (&args.tree_out, agent.plans()) {
            let edges: Vec<[f64; 4]> = agent
                .tree_edges()
                .iter()
                .map(|(a, b)| [a[0], a[1], b[0], b[1]])
                .collect();
            let path = dir.join(format!("tree-{}.json", args.id));
            let text = format!("{{\"agent\": {}, \"edges\": {:?}}}\n", args.id, edges);
            std::fs::write(&path, text)
                .map_err(|e| anyhow::anyhow!("cannot write {}: {e}", path.display()))?;
        }
        tracing::info!(agent = args.id, ?exit, "agent stopped");
        Ok(())
    })();
    match result {
        Ok(()) => {
            runtime::logging::log_peak_memory();
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("agent {}: error: {e:#}", args.id);
            ExitCode::from(2)
        }
    }
}

/// `main` of the `agent` binary.
pub fn main() -> ExitCode {
    main_with(AgentArgs::parse())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_arguments_written_parse_back_into_the_same_struct() {
        let args = AgentArgs {
            scenario: "four_agents".into(),
            id: 3,
            run_id: "r-1".into(),
            clock: ClockMode::Realtime,
            tree_out: Some("/tmp/out dir".into()),
        };
        let parsed =
            AgentArgs::try_parse_from(std::iter::once("agent".into()).chain(args.to_args()));
        assert_eq!(parsed.map_err(|e| e.to_string()), Ok(args.clone()));
        let bare = AgentArgs {
            tree_out: None,
            clock: ClockMode::Lockstep,
            ..args
        };
        let parsed =
            AgentArgs::try_parse_from(std::iter::once("agent".into()).chain(bare.to_args()));
        assert_eq!(parsed.map_err(|e| e.to_string()), Ok(bare));
    }
}
