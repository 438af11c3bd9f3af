//! `fleet run`: its flags, the checks between them, and the launch.

use super::commands::viewer_address;
use super::*;

/// `fleet run`.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// Scenario file, or the name of a built-in scenario (`fleet list`).
    pub scenario: String,
    /// Output directory (default: runs/<scenario>-<run id>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Clock: lockstep (reproducible, as fast as possible) or realtime (wall-clock rates);
    /// default lockstep, and realtime with `--world external` (the only clock it can keep).
    #[arg(long, value_enum)]
    pub clock: Option<ipc_types::ClockMode>,
    /// Run id (default: a fresh one); concurrent runs need different ids.
    #[arg(long)]
    pub run_id: Option<String>,
    /// sim: start the simulated world; external: something else publishes the robots' state and
    /// perception topics (see docs/contract.md), in real time.
    #[arg(long, value_enum, default_value = "sim")]
    pub world: WorldSource,
    /// Progress display.
    #[arg(long, value_enum, default_value = "auto")]
    pub progress: ProgressMode,
    /// Seconds of wall-clock time an agent may stay silent before it is declared dead, in
    /// either clock (in real time the watchdog already brakes a car whose commands are 0.2 s
    /// old); with `--world external`, how long a robot's state may stop arriving before the
    /// monitor declares it dead.
    #[arg(long, allow_negative_numbers = true, default_value_t = 10.0)]
    pub agent_timeout: f64,
    /// Run with this seed instead of the scenario's (each agent derives its own from it).
    #[arg(long, allow_negative_numbers = true)]
    pub seed: Option<u64>,
    /// Draw each planning agent's final CL-RRT tree under the paths in `paths.svg`.
    #[arg(long)]
    pub draw_tree: bool,
    /// Which committed trajectories `paths.svg` draws, thin: none, each agent's final one, or
    /// all of them (where each car meant to go, cycle by cycle).
    #[arg(long, value_enum, default_value = "final")]
    pub plans: monitor::plot::PlansShown,
    /// Stream the run as it goes to a Rerun viewer you started (`rerun`), at this address;
    /// without one, the viewer's default on this machine. Needs a fleet built with `--features
    /// rerun`.
    #[arg(long, value_name = "URL", num_args = 0..=1, value_parser = viewer_address,
          default_missing_value = "rerun+http://127.0.0.1:9876/proxy")]
    pub rerun: Option<String>,
    /// Start only these agents (ids, comma-separated): a run split across hosts starts the
    /// others elsewhere, with the same scenario and run id, joined by `--bridge`.
    #[arg(long, value_delimiter = ',', conflicts_with = "no_agents")]
    pub agents: Option<Vec<u32>>,
    /// Start no agent here: a host of a split run with only the world or the monitor.
    #[arg(long)]
    pub no_agents: bool,
    /// Do not start the simulated world here: it runs on another host of a split run.
    #[arg(long)]
    pub no_world: bool,
    /// Do not start the monitor here: it runs on another host of a split run, and writes the
    /// report there (this host exits 0 when its processes ended well).
    #[arg(long)]
    pub no_monitor: bool,
    /// Join this host's part of the run to the others through `fleet bridge`: `listen=ENDPOINT`
    /// or `connect=ENDPOINT`, as Zenoh spells endpoints (`tcp/0.0.0.0:7447`); repeatable. For
    /// measurements, `delay=MS[,JITTER]` and `delay-topics=KIND[,KIND]` pass the bridge's
    /// `--inject-delay` and `--delay-topics` (e.g. `delay=100,20`,
    /// `delay-topics=trajectory,event`).
    #[arg(long)]
    pub bridge: Vec<String>,
}

/// The bridge of `fleet run --bridge listen=EP --bridge connect=EP ...` (`None` without one).
pub(super) fn bridge_args(specs: &[String]) -> Result<Option<BridgeLink>, String> {
    if specs.is_empty() {
        return Ok(None);
    }
    let mut link = BridgeLink::default();
    for spec in specs {
        match spec.split_once('=') {
            Some(("listen", ep)) if !ep.is_empty() => link.listen.push(ep.into()),
            Some(("connect", ep)) if !ep.is_empty() => link.connect.push(ep.into()),
            Some(("delay", d)) if !d.is_empty() => {
                d.parse::<InjectedDelay>()
                    .map_err(|e| format!("--bridge {spec:?}: {e}"))?;
                link.inject_delay = Some(d.into());
            }
            Some(("delay-topics", t)) if !t.is_empty() => {
                let names: Vec<String> = t.split(',').map(str::to_string).collect();
                InjectedDelay::from_str("0")
                    .and_then(|d| d.only(&names))
                    .map_err(|e| format!("--bridge {spec:?}: {e}"))?;
                link.delay_topics = names;
            }
            _ => {
                return Err(format!(
                    "--bridge {spec:?}: give listen=ENDPOINT, connect=ENDPOINT, delay=MS[,JITTER] \
                     or delay-topics=KIND[,KIND], e.g. listen=tcp/0.0.0.0:7447"
                ))
            }
        }
    }
    Ok(Some(link))
}

pub(super) fn run_scenario(args: &RunArgs) -> ExitCode {
    let loaded = scenarios::load_named(&args.scenario).and_then(|s| match args.seed {
        Some(seed) => s.with_seed(seed),
        None => Ok(s),
    });
    let scenario = match loaded {
        Ok(s) => s,
        Err(e) => {
            eprintln!("fleet: error: {e}");
            return ExitCode::from(exit::BAD_INPUT);
        }
    };
    let run_id = match &args.run_id {
        Some(id) => match RunId::new(id) {
            Ok(r) => r,
            Err(e) => {
                eprintln!("fleet: error: --run-id: {e}");
                return ExitCode::from(exit::BAD_INPUT);
            }
        },
        None => fresh_run_id(),
    };
    // (A duration too long for a clock, 1e300 say, is refused here: the world would fail on it.)
    if !(args.agent_timeout > 0.0
        && std::time::Duration::try_from_secs_f64(args.agent_timeout).is_ok())
    {
        eprintln!(
            "fleet: error: --agent-timeout must be a positive number of seconds a clock can hold, got {:?}",
            args.agent_timeout
        );
        return ExitCode::from(exit::BAD_INPUT);
    }
    let clock = match (args.world, args.clock) {
        (WorldSource::External, Some(ipc_types::ClockMode::Lockstep)) => {
            eprintln!(
                "fleet: error: --clock lockstep needs the simulated world: with --world external \
                 the robots keep their own time, and the run is real time"
            );
            return ExitCode::from(exit::BAD_INPUT);
        }
        (WorldSource::External, _) => ipc_types::ClockMode::Realtime,
        (WorldSource::Sim, clock) => clock.unwrap_or(ipc_types::ClockMode::Lockstep),
    };
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("runs").join(run_dir_name(&scenario.name, &run_id)));
    if let Some(ids) = &args.agents {
        if let Some(bad) = ids
            .iter()
            .find(|id| !scenario.agents.iter().any(|a| a.id == **id))
        {
            let known: Vec<String> = scenario.agents.iter().map(|a| a.id.to_string()).collect();
            eprintln!(
                "fleet: error: --agents {bad}: scenario {} has agents {}",
                scenario.name,
                known.join(", ")
            );
            return ExitCode::from(exit::BAD_INPUT);
        }
    }
    if args.rerun.is_some() && rerun_watchers().is_none() {
        eprintln!(
            "fleet: error: --rerun: this fleet was built without Rerun support; build it with \
             `cargo build --release --features rerun`"
        );
        return ExitCode::from(exit::BAD_INPUT);
    }
    if args.rerun.is_some() && args.no_monitor {
        eprintln!(
            "fleet: error: --rerun streams what the monitor sees, and --no-monitor starts none \
             here: pass --rerun on the host that runs the monitor"
        );
        return ExitCode::from(exit::BAD_INPUT);
    }
    let bridge = match bridge_args(&args.bridge) {
        Ok(b) => b,
        Err(e) => {
            eprintln!("fleet: error: {e}");
            return ExitCode::from(exit::BAD_INPUT);
        }
    };
    let split = args.agents.is_some() || args.no_agents || args.no_world || args.no_monitor;
    if split && bridge.is_none() {
        eprintln!(
            "fleet: error: --agents, --no-agents, --no-world and --no-monitor start part of a \
             run: give \
             --bridge listen=ENDPOINT or connect=ENDPOINT to join it to the other hosts"
        );
        return ExitCode::from(exit::BAD_INPUT);
    }
    let options = LaunchOptions {
        scenario,
        out,
        clock,
        run_id,
        world: args.world,
        progress: args.progress,
        agent_timeout: args.agent_timeout,
        draw_tree: args.draw_tree,
        plans: args.plans,
        rerun: args.rerun.clone(),
        part: crate::launcher::RunPart {
            agents: if args.no_agents {
                Some(Vec::new())
            } else {
                args.agents.clone()
            },
            no_world: args.no_world,
            no_monitor: args.no_monitor,
            bridge,
        },
    };
    match launch(&options) {
        Ok(result) => {
            match &result.report {
                Some(report) => {
                    say(&crate::summary::render(report));
                }
                None if result.reported_elsewhere => eprintln!(
                    "fleet: this host's part of the run is over; the monitor's host writes the report"
                ),
                None => eprintln!(
                    "fleet: no report was written ({} missing)",
                    result.report_path.display()
                ),
            }
            for (name, status) in &result.crashed {
                eprintln!("fleet: {name} crashed ({status})");
            }
            if result.interrupted {
                // The summary above says INCOMPLETE: say on stderr too why the run ended.
                eprintln!(
                    "fleet: interrupted: every process stopped; the report covers the run so far"
                );
            }
            if !result.reported_elsewhere {
                say(&format!("report: {}\n", result.report_path.display()));
                let replay = options.out.join(export::replay::FILE);
                if replay.is_file() {
                    say(&format!("replay: {}\n", replay.display()));
                }
            }
            exit_code(&result)
        }
        Err(e) => {
            eprintln!("fleet: error: {e:#}");
            ExitCode::from(exit::BAD_INPUT)
        }
    }
}

/// The default run directory's name under `runs/`: `<scenario name>-<run id>`, the name cut
/// down to letters, digits, `-`, `_` and inner dots (a name is free text: `/tmp/x` or `../x`
/// must not choose where a run writes).
pub(super) fn run_dir_name(name: &str, run_id: &RunId) -> String {
    let safe: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.') {
                c
            } else {
                '_'
            }
        })
        .collect();
    let safe = safe.trim_start_matches('.');
    if safe.is_empty() {
        format!("run-{run_id}")
    } else {
        format!("{safe}-{run_id}")
    }
}
