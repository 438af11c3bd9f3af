//! The `fleet` command line; `run() -> ExitCode` maps every outcome to an exit code in one place.

use crate::exit;
use crate::launcher::{
    exit_code, fresh_run_id, launch, BridgeLink, LaunchOptions, ProgressMode, WorldSource,
};
use crate::table::{count_of, emit};
use bridge::delay::InjectedDelay;
use clap::{Parser, Subcommand};
use ipc_types::names::RunId;
use std::path::PathBuf;
use std::process::ExitCode;
use std::str::FromStr;

/// The fewest state ticks `fleet bench bus` sends: a 99th percentile of fewer says nothing.
const MIN_BENCH_TICKS: u64 = 100;

/// fleet: decentralized multi-robot motion planning for car-like robots.
///
/// Each robot is an agent process growing its own closed-loop RRT online; a simulated world (or
/// your robots) and a monitor join them over iceoryx2 shared memory.
#[derive(Debug, Parser)]
#[command(
    name = "fleet",
    version,
    after_help = concat!(
        "Examples:\n",
        "  fleet run four_agents           run a built-in scenario; then open\n",
        "                                  runs/four_agents-<run id>/paths.svg\n",
        "  fleet check my.toml --explain   validate a scenario file and explain its controllers",
    )
)]
pub struct FleetArgs {
    /// What to do.
    #[command(subcommand)]
    pub command: FleetCommand,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum FleetCommand {
    /// Run a scenario: world, monitor and one agent process per robot.
    ///
    /// Exit status: 0 every agent reached its goal without a collision; 3 a collision happened;
    /// 4 no collision but a goal was not reached within `duration`; 2 bad input or a failed
    /// start; 130 interrupted.
    Run(RunArgs),
    /// Validate a scenario and say what is in it.
    ///
    /// Exit status: 0 valid; 2 invalid (the message names the file, line, column and key).
    Check {
        /// Scenario file, or the name of a built-in scenario.
        scenario: String,
        /// Also explain each agent's control: the PI closed-loop poles for the gains in use
        /// (SPEC 3, eq. 19) and the pure-pursuit lookahead and stability margin (SPEC 2, eq. 12).
        #[arg(long)]
        explain: bool,
    },
    /// List the built-in scenarios, each with what it is.
    List,
    /// Redraw a run directory's plots from its recording.bin.
    ///
    /// paths.svg and speed.svg (and formation.svg for a formation), with the planners' trees
    /// under the paths when the run drew them (`--draw-tree`). Exit status: 0 drawn; 2 the directory, its recording or a plot file is unusable.
    Plot {
        /// The run directory (what `fleet run --out` wrote).
        dir: PathBuf,
        /// Which committed trajectories `paths.svg` draws, thin: none, each agent's final one,
        /// or all of them.
        #[arg(long, value_enum, default_value = "final")]
        plans: monitor::plot::PlansShown,
        /// Also write each plot as a PNG beside its SVG, at twice its size (for slides).
        #[arg(long)]
        png: bool,
    },
    /// Write (again) a run directory's replay.html, the run playing in a browser.
    ///
    /// Every run writes one; this makes it for a run from before, or after its recording was
    /// replaced. One self-contained file, nothing fetched. Exit status: 0 written; 2 the
    /// directory, its recording or report is unusable, or the page could not be written.
    Replay {
        /// The run directory (what `fleet run --out` wrote).
        dir: PathBuf,
        /// Then open it in the desktop's browser (`xdg-open`).
        #[arg(long)]
        open: bool,
    },
    /// Write a run directory's recording and report as plain data for other tools.
    ///
    /// `--csv OUTDIR`: states.csv, obstacles.csv, commands.csv, trajectories.csv (one row per
    /// point), events.csv, summary.csv and agents.csv, each with a header row whose column
    /// names carry their units. `--rerun FILE.rrd`: the run for the Rerun viewer, on a
    /// `sim_time` timeline (a fleet built with `--features rerun`). Exit status: 0 written; 2
    /// the directory, its recording or report is unusable, or a file could not be written.
    #[command(group = clap::ArgGroup::new("format").required(true).multiple(true))]
    Export {
        /// The run directory (what `fleet run --out` wrote).
        dir: PathBuf,
        /// Write the CSV tables into this folder (made if missing).
        #[arg(long, value_name = "OUTDIR", group = "format")]
        csv: Option<PathBuf>,
        /// Write the run as a Rerun recording to this file (`rerun FILE.rrd` opens it).
        #[arg(long, value_name = "FILE.rrd", group = "format")]
        rerun: Option<PathBuf>,
    },
    /// Run the paper's experiments and write their tables and figures.
    ///
    /// `tracking`: PI and fuzzy speed control, each with pure pursuit and LOS guidance (Table 4,
    /// Figs 8 to 10). `paper`: that and every other experiment the paper shows (Figs 11 to 14,
    /// 16, 20 and 21, Tables 5 and 6), with an index.html and index.md setting each beside what
    /// the paper reports. Exit status: 0 every run reached its end without a collision; 3 a
    /// collision; 4 a run did not reach its end; 2 bad input or a failed run; 130 interrupted.
    Experiment(crate::experiment::ExperimentArgs),
    /// Write a random valid multi-agent scenario.
    ///
    /// Starts on a circle, goals across it (so the paths cross), disc obstacles between. Exit
    /// status: 0 written; 2 impossible request.
    Generate {
        /// Agents, 1 to 64.
        #[arg(long, allow_negative_numbers = true)]
        agents: u32,
        /// Disc obstacles.
        #[arg(long, allow_negative_numbers = true, default_value_t = 10)]
        obstacles: u32,
        /// Seed (also the scenario's seed).
        #[arg(long, allow_negative_numbers = true, default_value_t = 1)]
        seed: u64,
        /// World side, m, at most 10 000 (default: room for the agents' starts 9 m apart).
        #[arg(long, allow_negative_numbers = true)]
        size: Option<f64>,
        /// Write to this file instead of standard output.
        #[arg(long, short)]
        out: Option<PathBuf>,
    },
    /// Run a scenario, or generated ones, over many seeds and tabulate the outcomes.
    ///
    /// Seeds 1 to N (or from `--first-seed`), in lockstep, through the real processes; prints
    /// the success rate, collisions, emergency stops, warnings and makespans. Exit status: 0
    /// every run succeeded; 3 a run had a collision; 4 no collision but a goal was missed; 2 bad
    /// input; 130 interrupted.
    Sweep(crate::sweep::SweepArgs),
    /// Benchmarks: the planner alone, the bus, real time.
    ///
    /// `fleet bench planner` runs the CL-RRT alone (one core, no bus), `fleet bench bus` the
    /// processes and topics, `fleet bench realtime` real-time runs with the simulated world; each
    /// prints a table, or JSON with `--json`. Exit status: 0 done; 2 bad input or a failed run.
    #[command(subcommand)]
    Bench(BenchCommand),
    /// One peer of `fleet bench bus` (started by it).
    #[command(hide = true)]
    BenchPeer {
        /// Run id of the benchmark.
        #[arg(long)]
        run_id: String,
        /// This peer's robot id.
        #[arg(long, allow_negative_numbers = true)]
        id: u32,
        /// Peers in the benchmark.
        #[arg(long, allow_negative_numbers = true)]
        agents: usize,
    },
    /// The world process (started by `fleet run`).
    #[command(hide = true)]
    World(world::cli::WorldArgs),
    /// An agent process (started by `fleet run`).
    #[command(hide = true)]
    Agent(agent::cli::AgentArgs),
    /// Attach to a running run and stream its events as JSON lines.
    ///
    /// `fleet monitor --run-id ID` watches the run without holding it up and prints one JSON
    /// object a line (ready, progress, collisions, events, finished). Exit status: 0 the run
    /// ended (whatever happened in it); 2 bad input or a failed start.
    Monitor(monitor::cli::MonitorArgs),
    /// Join one run's topics on this host to Zenoh and back, so a run spans several hosts.
    ///
    /// `fleet bridge --run-id ID --listen tcp/0.0.0.0:7447` on one host and `--connect
    /// tcp/HOST:7447` on another: what this host's processes publish goes out, what others
    /// publish comes in, as the contract's exact bytes under the service names. It stops a
    /// second after the run ends. Exit status: 0 the run ended or a signal stopped it; 2 bad
    /// input or a failure.
    Bridge(bridge::cli::BridgeArgs),
    /// Remove what killed or crashed runs left behind.
    ///
    /// Runs whose launcher was killed (`kill -9`) or crashed leave their registrations and their
    /// iceoryx2 files (shared memory and its records). A run
    /// whose launcher is alive is never touched, nor one registered in the last `--min-age`
    /// seconds (a launcher may be starting). It prints one line per run it looked at. Exit
    /// status: 0 done; 2 bad input, an unreadable registry or a dead run that could not be
    /// removed.
    Clean {
        /// Only these run ids (default: every registered run).
        run_ids: Vec<String>,
        /// Say what would be removed, and remove nothing.
        #[arg(long)]
        dry_run: bool,
        /// Leave runs registered less than this long ago, s.
        #[arg(long, default_value_t = 10.0, allow_negative_numbers = true)]
        min_age: f64,
    },
}

/// `fleet bench ...`.
#[derive(Debug, Subcommand)]
pub enum BenchCommand {
    /// The bus: latency, lockstep speed and memory for a few agent counts.
    ///
    /// Latency of states (world to agent) and trajectories (agent to all), lockstep ticks per
    /// second, resident and shared memory, for each count in `--agents` (4 and 16 by default).
    Bus {
        /// Agent counts to measure.
        #[arg(long, value_delimiter = ',', default_value = "4,16")]
        agents: Vec<usize>,
        /// State ticks sent per agent count for the latency figures (at least 100).
        #[arg(long, allow_negative_numbers = true, default_value_t = 2000)]
        ticks: u64,
        /// Print JSON instead of the table.
        #[arg(long)]
        json: bool,
        /// Where the benchmark's runs are written (default: a temp dir).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Real-time runs with the simulated world: how soon commands answer states.
    ///
    /// One generated scenario per count in `--agents` (as `fleet generate --agents N`), run in
    /// real time for `--seconds`: state-to-command latency p50 / p99 / max as the world measures
    /// it, the share of states with no command and of commands after the next state, planning
    /// cycles that missed their tick, extensions per cycle, the largest tracking error,
    /// collisions and cars home.
    Realtime {
        /// Agent counts to measure.
        #[arg(long, value_delimiter = ',', default_value = "1,4,8,16")]
        agents: Vec<u32>,
        /// Real-time seconds per run (a run ends sooner when every car is home).
        #[arg(long, allow_negative_numbers = true, default_value_t = 30.0)]
        seconds: f64,
        /// The generated scenarios' seed.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Print JSON instead of the table.
        #[arg(long)]
        json: bool,
        /// Where the runs are written (default: a temp dir).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// What `fleet bridge` adds to a message, against the same message on shared memory.
    ///
    /// Per count in `--agents`: states to every peer at 25 Hz and the peers' full-size
    /// trajectories, once on this bus and once with the peers in another fleet domain joined
    /// by two bridges over Zenoh on loopback: one-way latency p50 / p99, what the bridge adds
    /// to the p99, messages and bytes per second, and drops.
    Bridge {
        /// Agent counts to measure (at least 2).
        #[arg(long, value_delimiter = ',', default_value = "4,16")]
        agents: Vec<usize>,
        /// Seconds of measured ticks per count and transport.
        #[arg(long, allow_negative_numbers = true, default_value_t = 10.0)]
        seconds: f64,
        /// Print JSON instead of the table.
        #[arg(long)]
        json: bool,
    },
    /// Split runs under communication delay: two domains joined by `fleet bridge` on loopback.
    ///
    /// For each scenario and each one-way delay in `--delays`, a real-time run split in two
    /// (the world, the monitor and the first half of the agents in one fleet domain, the rest
    /// in another, as two hosts), the bridges holding what crosses by the delay plus up to
    /// `--jitter`: collisions, the closest two cars came against the safety distance,
    /// emergency stops and cars home.
    Delay {
        /// Scenario files or built-in names.
        #[arg(
            long,
            value_delimiter = ',',
            default_value = "four_agents,intersection"
        )]
        scenarios: Vec<String>,
        /// Agents of a generated crossing scenario run as well (0: none).
        #[arg(long, default_value_t = 8)]
        generated: u32,
        /// One-way delays, milliseconds.
        #[arg(long, value_delimiter = ',', default_value = "0,50,100,200")]
        delays: Vec<f64>,
        /// Up to this much more delay per message, uniform, milliseconds.
        #[arg(long, default_value_t = 0.0)]
        jitter: f64,
        /// The topics delayed (contract names): by default the trajectories the agents plan
        /// around; `all` delays states, commands and events as well.
        #[arg(long, value_delimiter = ',', default_value = "trajectory")]
        topics: Vec<String>,
        /// The generated scenario's seed.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Print JSON instead of the table.
        #[arg(long)]
        json: bool,
        /// Where the runs are written (default: a temp dir).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// The CL-RRT alone (one core, no bus): success, time to a first path, steps per second.
    Planner {
        /// Scenario files or built-in names (default: clutter, slalom, moving_obstacles).
        scenarios: Vec<String>,
        /// Seeds per scenario.
        #[arg(long, allow_negative_numbers = true, default_value_t = 20, value_parser = clap::value_parser!(u64).range(1..))]
        seeds: u64,
        /// Instead of stopping at the first path, grow the tree for this many whole cycles of
        /// the scenario's extension budget (the car standing at its start), as trees grow in
        /// whole runs, and print the cost of that: extensions, samples and the share that gave
        /// no leg, tree size, steps per second.
        #[arg(long, allow_negative_numbers = true, value_name = "CYCLES", value_parser = clap::value_parser!(u32).range(1..))]
        grow: Option<u32>,
        /// Plan each seed this many times and keep its fastest time: the planning is the same
        /// every time, and on a shared machine interference only adds time. 1: one pass.
        #[arg(long, allow_negative_numbers = true, default_value_t = 3, conflicts_with = "grow", value_parser = clap::value_parser!(u32).range(1..=100))]
        repeat: u32,
        /// Print JSON instead of the table.
        #[arg(long)]
        json: bool,
    },
}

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
fn bridge_args(specs: &[String]) -> Result<Option<BridgeLink>, String> {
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

/// A benchmark's exit: 0 when it ran, 2 (bad input) with its error otherwise.
fn bench_exit<T>(result: anyhow::Result<T>) -> ExitCode {
    match result {
        Ok(_) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("fleet: error: {e:#}");
            ExitCode::from(exit::BAD_INPUT)
        }
    }
}

fn run_scenario(args: &RunArgs) -> ExitCode {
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

fn check(name: &str, explain: bool) -> ExitCode {
    match scenarios::load_named(name) {
        Ok(s) => {
            let mut text = if explain {
                crate::explain::render(&s)
            } else {
                String::new()
            };
            let moving = s.obstacles.iter().filter(|o| o.is_moving()).count();
            let routes = s.agents.iter().filter(|a| a.route.is_some()).count();
            text += &format!(
                "{}: ok: {} ({} on routes), {} ({} moving), duration {} s, seed {}\n",
                s.origin,
                count_of(s.agents.len() as u64, "agent"),
                routes,
                count_of(s.obstacles.len() as u64, "obstacle"),
                moving,
                // Display never uses an exponent: 1e300 would print 301 digits.
                if s.duration >= 1e9 {
                    format!("{:e}", s.duration)
                } else {
                    s.duration.to_string()
                },
                s.seed
            );
            written(say(&text))
        }
        Err(e) => {
            eprintln!("fleet: error: {e}");
            ExitCode::from(exit::BAD_INPUT)
        }
    }
}

/// `fleet clean`: see [`crate::launcher::clean`].
fn clean(run_ids: &[String], min_age: f64, dry_run: bool) -> ExitCode {
    use crate::launcher::CleanOutcome;
    let Ok(min_age) = std::time::Duration::try_from_secs_f64(min_age) else {
        eprintln!(
            "fleet: error: --min-age must be a number of seconds, 0 or more (and finite), got \
             {min_age:?}"
        );
        return ExitCode::from(exit::BAD_INPUT);
    };
    let mut only = Vec::new();
    for id in run_ids {
        match ipc_types::names::RunId::new(id) {
            Ok(run) => only.push(run),
            Err(e) => {
                eprintln!("fleet: error: {e}");
                return ExitCode::from(exit::BAD_INPUT);
            }
        }
    }
    let done = match crate::launcher::clean(&only, min_age, dry_run) {
        Ok(d) => d,
        Err(e) => {
            eprintln!("fleet: error: {e:#}");
            return ExitCode::from(exit::BAD_INPUT);
        }
    };
    if done.is_empty() {
        println!("no registered runs to clean");
    }
    let mut failed = false;
    for (run, outcome) in done {
        let what = match outcome {
            CleanOutcome::Removed(files) => format!(
                "launcher gone: removed its registration and {}",
                crate::table::count_of(files as u64, "iceoryx2 file")
            ),
            CleanOutcome::WouldRemove => "launcher gone: would be removed".to_string(),
            CleanOutcome::InUse(pid) => format!("in use (launcher pid {pid}): left alone"),
            CleanOutcome::TooYoung => {
                "registered moments ago (a launcher may be starting): left alone".to_string()
            }
            CleanOutcome::NotARegistration => {
                "not a directory of its own (a symbolic link?): left alone".to_string()
            }
            CleanOutcome::Failed(why) => {
                failed = true;
                format!("launcher gone, but could not be removed: {why}")
            }
        };
        println!("{run}: {what}");
    }
    if failed {
        ExitCode::from(exit::BAD_INPUT)
    } else {
        ExitCode::SUCCESS
    }
}

/// `fleet plot DIR`.
fn plot_dir(dir: &std::path::Path, plans: monitor::plot::PlansShown, png: bool) -> ExitCode {
    if !dir.is_dir() {
        eprintln!(
            "fleet: error: {}: not a run directory (it does not exist or is not a directory)",
            dir.display()
        );
        return ExitCode::from(exit::BAD_INPUT);
    }
    match monitor::plot::redraw(dir, plans) {
        Ok(files) => {
            // A `--draw-tree` run's trees are drawn again under its paths.
            let trees = std::fs::read_dir(dir)
                .into_iter()
                .flatten()
                .flatten()
                .any(|e| crate::launcher::is_tree_file(&e.file_name().to_string_lossy()));
            if trees {
                if let Err(e) = crate::launcher::draw_trees(dir, plans) {
                    eprintln!("fleet: error: cannot draw the trees: {e:#}");
                    return ExitCode::from(exit::BAD_INPUT);
                }
            }
            let mut files = files;
            if png {
                let svgs: Vec<PathBuf> = files
                    .iter()
                    .filter(|f| f.extension().is_some_and(|e| e == "svg"))
                    .cloned()
                    .collect();
                for svg in svgs {
                    match monitor::png::write_beside(&svg) {
                        Ok(p) => files.push(p),
                        Err(e) => {
                            eprintln!("fleet: error: {e}");
                            return ExitCode::from(exit::BAD_INPUT);
                        }
                    }
                }
            }
            let listed: String = files.iter().map(|f| format!("{}\n", f.display())).collect();
            written(say(&listed))
        }
        Err(e) => {
            eprintln!("fleet: error: {e}");
            ExitCode::from(exit::BAD_INPUT)
        }
    }
}

/// `fleet replay`.
fn replay(dir: &std::path::Path, open: bool) -> ExitCode {
    let path = match export::replay::write_for(dir) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("fleet: error: {e}");
            return ExitCode::from(exit::BAD_INPUT);
        }
    };
    if !say(&format!("{}\n", path.display())) {
        return ExitCode::FAILURE;
    }
    if open {
        match std::process::Command::new("xdg-open").arg(&path).status() {
            Ok(s) if s.success() => {}
            Ok(s) => eprintln!(
                "fleet: xdg-open exited with {s}: open {} yourself",
                path.display()
            ),
            Err(e) => eprintln!(
                "fleet: cannot run xdg-open ({e}): open {} yourself",
                path.display()
            ),
        }
    }
    ExitCode::SUCCESS
}

/// `fleet export`.
fn export(
    dir: &std::path::Path,
    csv: Option<&std::path::Path>,
    rerun: Option<&std::path::Path>,
) -> ExitCode {
    let done = export::Run::read(dir)
        .map_err(|e| e.to_string())
        .and_then(|run| {
            let mut listed = String::new();
            if let Some(csv) = csv {
                let files = export::csv::write(&run, csv).map_err(|e| e.to_string())?;
                listed.extend(files.iter().map(|f| format!("{}\n", f.display())));
            }
            if let Some(rrd) = rerun {
                listed.push_str(&write_rerun(&run, rrd)?);
            }
            Ok(listed)
        });
    match done {
        Ok(listed) => written(say(&listed)),
        Err(e) => {
            eprintln!("fleet: error: {e}");
            ExitCode::from(exit::BAD_INPUT)
        }
    }
}

/// `--rerun URL`: a Rerun viewer's gRPC address.
fn viewer_address(url: &str) -> Result<String, String> {
    if (url.starts_with("rerun+http://") || url.starts_with("rerun+https://"))
        && url.ends_with("/proxy")
    {
        Ok(url.to_string())
    } else {
        Err(format!(
            "not a Rerun viewer's address: expected rerun+http://HOST:PORT/proxy (the viewer's \
             default is rerun+http://127.0.0.1:9876/proxy), got `{url}`"
        ))
    }
}

/// What makes the monitor's `--rerun` viewer stream.
#[cfg(feature = "rerun")]
fn rerun_watchers() -> Option<&'static monitor::cli::WatcherFactory> {
    Some(&|url, scenario, run| {
        let live = export::rerun::LiveStream::connect(url, scenario, run.as_str())?;
        Ok(Box::new(live) as Box<dyn monitor::run::Watcher>)
    })
}

/// A fleet built without the `rerun` feature: the monitor refuses `--rerun`.
#[cfg(not(feature = "rerun"))]
fn rerun_watchers() -> Option<&'static monitor::cli::WatcherFactory> {
    None
}

/// `fleet export --rerun`: writes the file and says what it holds.
#[cfg(feature = "rerun")]
fn write_rerun(run: &export::Run, path: &std::path::Path) -> Result<String, String> {
    let w = export::rerun::write(run, path).map_err(|e| e.to_string())?;
    Ok(format!(
        "{}: {} frames, {} committed trajectories, {} events on the `{}` timeline\n",
        path.display(),
        w.frames,
        w.plans,
        w.events,
        export::rerun::TIMELINE
    ))
}

/// `fleet export --rerun` in a fleet built without the `rerun` feature.
#[cfg(not(feature = "rerun"))]
fn write_rerun(_: &export::Run, path: &std::path::Path) -> Result<String, String> {
    Err(format!(
        "{}: this fleet was built without Rerun support; build it with `cargo build --release \
         --features rerun` (it adds the Rerun SDK to the build)",
        path.display()
    ))
}

/// `fleet generate`.
fn generate(
    agents: u32,
    obstacles: u32,
    seed: u64,
    size: Option<f64>,
    out: Option<PathBuf>,
) -> ExitCode {
    let options = scenarios::generate::GenerateOptions {
        agents,
        obstacles,
        seed,
        size,
        duration: None,
    };
    let text = match scenarios::generate::generate(&options) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("fleet: error: {e}");
            return ExitCode::from(exit::BAD_INPUT);
        }
    };
    match out {
        Some(path) => match std::fs::write(&path, text) {
            Ok(()) => written(say(&format!("{}\n", path.display()))),
            Err(e) => {
                eprintln!("fleet: error: writing {}: {e}", path.display());
                ExitCode::from(exit::BAD_INPUT)
            }
        },
        None => written(say(&text)),
    }
}

/// Prints `text` on stdout ([`emit`]: quietly not, once the reader has gone); an error
/// writing it is said on stderr. Returns whether it was written or not wanted.
fn say(text: &str) -> bool {
    match emit(text) {
        Ok(()) => true,
        Err(e) => {
            eprintln!("fleet: error: {e:#}");
            false
        }
    }
}

/// The exit status of a command whose work is its output.
fn written(ok: bool) -> ExitCode {
    if ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    }
}

/// Parses the command line and runs it.
pub fn main() -> ExitCode {
    let args = FleetArgs::parse();
    if let Ok(d) = std::env::var(ipc_types::names::DOMAIN_VAR) {
        if let Err(e) = ipc_types::names::check_domain(&d) {
            eprintln!("fleet: error: {e}");
            return ExitCode::from(exit::BAD_INPUT);
        }
    }
    match args.command {
        FleetCommand::Run(run) => run_scenario(&run),
        FleetCommand::Check { scenario, explain } => check(&scenario, explain),
        FleetCommand::List => {
            // The name first on every line, so `fleet list | cut -d' ' -f1` gives the names.
            let text: String = scenarios::builtin_names()
                .iter()
                .map(|name| match scenarios::builtin_summary(name) {
                    Some(what) => format!("{name:<20} {what}\n"),
                    None => format!("{name}\n"),
                })
                .collect();
            written(say(&text))
        }
        FleetCommand::Bench(BenchCommand::Bus {
            agents,
            ticks,
            json,
            out,
        }) => {
            if agents.iter().any(|n| *n == 0 || *n > 64) {
                eprintln!("fleet: error: --agents takes counts from 1 to 64, got {agents:?}");
                return ExitCode::from(exit::BAD_INPUT);
            }
            if ticks < MIN_BENCH_TICKS {
                eprintln!(
                    "fleet: error: --ticks must be at least {MIN_BENCH_TICKS} (a p99 needs 100 samples), got {ticks}"
                );
                return ExitCode::from(exit::BAD_INPUT);
            }
            bench_exit(crate::bench::bus(&agents, ticks, json, out))
        }
        FleetCommand::Bench(BenchCommand::Planner {
            scenarios,
            seeds,
            grow,
            repeat,
            json,
        }) => bench_exit(crate::bench_planner::planner(
            &scenarios, seeds, grow, repeat, json,
        )),
        FleetCommand::Bench(BenchCommand::Realtime {
            agents,
            seconds,
            seed,
            json,
            out,
        }) => bench_exit(crate::bench_realtime::realtime(
            &agents, seconds, seed, json, out,
        )),
        FleetCommand::Bench(BenchCommand::Bridge {
            agents,
            seconds,
            json,
        }) => bench_exit(crate::bench_bridge::bridge(&agents, seconds, json)),
        FleetCommand::Bench(BenchCommand::Delay {
            scenarios,
            generated,
            delays,
            jitter,
            topics,
            seed,
            json,
            out,
        }) => {
            let options = crate::bench_delay::DelayOptions {
                scenarios,
                generated,
                delays_ms: delays,
                jitter_ms: jitter,
                topics: if topics == ["all"] {
                    Vec::new()
                } else {
                    topics
                },
                seed,
                out,
                json,
            };
            bench_exit(crate::bench_delay::delay(&options))
        }
        FleetCommand::BenchPeer { run_id, id, agents } => {
            match crate::bench::peer(&run_id, id, agents) {
                Ok(()) => ExitCode::SUCCESS,
                Err(e) => {
                    eprintln!("fleet bench-peer {id}: error: {e:#}");
                    ExitCode::from(exit::BAD_INPUT)
                }
            }
        }
        FleetCommand::Plot { dir, plans, png } => plot_dir(&dir, plans, png),
        FleetCommand::Export { dir, csv, rerun } => export(&dir, csv.as_deref(), rerun.as_deref()),
        FleetCommand::Replay { dir, open } => replay(&dir, open),
        FleetCommand::Clean {
            run_ids,
            dry_run,
            min_age,
        } => clean(&run_ids, min_age, dry_run),
        FleetCommand::Generate {
            agents,
            obstacles,
            seed,
            size,
            out,
        } => generate(agents, obstacles, seed, size, out),
        FleetCommand::Sweep(a) => match crate::sweep::sweep(&a) {
            Ok(r) => {
                let all_arrived = r.goals_missed == 0;
                exit::for_outcome(r.collisions as u32, all_arrived)
            }
            Err(e) if e.is::<crate::sweep::Interrupted>() => {
                eprintln!("fleet: {e:#}");
                ExitCode::from(exit::INTERRUPTED)
            }
            Err(e) => {
                eprintln!("fleet: error: {e:#}");
                ExitCode::from(exit::BAD_INPUT)
            }
        },
        FleetCommand::Experiment(a) => crate::experiment::main_with(&a),
        FleetCommand::World(a) => world::cli::main_with(a),
        FleetCommand::Agent(a) => agent::cli::main_with(a),
        FleetCommand::Monitor(a) => monitor::cli::main_watched(a, rerun_watchers()),
        FleetCommand::Bridge(a) => bridge::cli::main_with(a),
    }
}

/// The default run directory's name under `runs/`: `<scenario name>-<run id>`, the name cut
/// down to letters, digits, `-`, `_` and inner dots (a name is free text: `/tmp/x` or `../x`
/// must not choose where a run writes).
fn run_dir_name(name: &str, run_id: &RunId) -> String {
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

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[test]
    fn bridge_specs_become_bridge_flags_and_bad_ones_are_named() {
        let specs = [
            "listen=tcp/127.0.0.1:7447",
            "delay=100,20",
            "delay-topics=trajectory,event",
        ]
        .map(String::from);
        assert_eq!(
            bridge_args(&specs).unwrap(),
            Some(BridgeLink {
                listen: vec!["tcp/127.0.0.1:7447".into()],
                connect: Vec::new(),
                inject_delay: Some("100,20".into()),
                delay_topics: vec!["trajectory".into(), "event".into()],
            })
        );
        assert_eq!(bridge_args(&[]).unwrap(), None);
        let e = bridge_args(&["delay=soon".into()]).unwrap_err();
        assert!(e.contains("delay=soon") && e.contains("MS,JITTER"), "{e}");
        let e = bridge_args(&["delay-topics=state,trajectories".into()]).unwrap_err();
        assert!(e.contains("no topic \"trajectories\""), "{e}");
        let e = bridge_args(&["listen".into()]).unwrap_err();
        assert!(e.contains("listen=ENDPOINT"), "{e}");
    }

    #[test]
    fn rerun_takes_a_viewer_address_or_the_default_and_export_needs_a_format() {
        let rerun = |args: &[&str]| match parses(args).map(|a| a.command) {
            Ok(FleetCommand::Run(r)) => Ok(r.rerun),
            Ok(_) => panic!("a run"),
            Err(e) => Err(e.to_string()),
        };
        assert_eq!(rerun(&["run", "four_agents"]), Ok(None));
        assert_eq!(
            rerun(&["run", "four_agents", "--rerun"]),
            Ok(Some("rerun+http://127.0.0.1:9876/proxy".into()))
        );
        assert_eq!(
            rerun(&[
                "run",
                "four_agents",
                "--rerun",
                "rerun+http://10.0.0.1:9876/proxy"
            ]),
            Ok(Some("rerun+http://10.0.0.1:9876/proxy".into()))
        );
        let e = rerun(&["run", "--rerun", "four_agents"]).unwrap_err();
        assert!(e.contains("not a Rerun viewer's address"), "{e}");
        let e = parses(&["export", "runs/x"])
            .expect_err("no format")
            .to_string();
        assert!(e.contains("--csv") && e.contains("--rerun"), "{e}");
        assert!(parses(&["export", "runs/x", "--rerun", "x.rrd"]).is_ok());
    }

    #[cfg(not(feature = "rerun"))]
    #[test]
    fn a_fleet_without_the_rerun_feature_says_how_to_get_it() {
        assert!(rerun_watchers().is_none());
        let run = export::Run {
            recording: monitor::recording::Recording::new("r", "lockstep", ""),
            report: serde_json::json!({"summary": {}}),
        };
        let e = write_rerun(&run, std::path::Path::new("x.rrd")).expect_err("refused");
        assert!(
            e.starts_with("x.rrd: ") && e.contains("--features rerun"),
            "{e}"
        );
    }

    #[test]
    fn a_scenario_name_does_not_choose_where_a_run_writes() {
        let id = RunId::new("r1").expect("valid id");
        assert_eq!(run_dir_name("clutter", &id), "clutter-r1");
        assert_eq!(run_dir_name("/tmp/abs", &id), "_tmp_abs-r1");
        assert_eq!(run_dir_name("../../escaped", &id), "_.._escaped-r1");
        assert_eq!(run_dir_name("a b/c", &id), "a_b_c-r1");
        assert_eq!(run_dir_name("..", &id), "run-r1");
        assert_eq!(run_dir_name("", &id), "run-r1");
        for name in ["/tmp/abs", "../../escaped", "..", "a/../../b"] {
            let dir = PathBuf::from("runs").join(run_dir_name(name, &id));
            assert_eq!(dir.components().count(), 2, "{name}: {}", dir.display());
            assert!(!dir
                .components()
                .any(|c| matches!(c, std::path::Component::ParentDir)));
        }
    }

    fn parses(args: &[&str]) -> Result<FleetArgs, clap::Error> {
        FleetArgs::try_parse_from(std::iter::once("fleet").chain(args.iter().copied()))
    }

    #[test]
    fn zero_seeds_are_refused_not_run_as_one() {
        assert!(parses(&["sweep", "one_route", "--seeds", "0"]).is_err());
        assert!(parses(&["bench", "planner", "clutter", "--seeds", "0"]).is_err());
        assert!(parses(&["sweep", "one_route", "--seeds", "1"]).is_ok());
        assert!(parses(&["bench", "planner", "clutter", "--seeds", "1"]).is_ok());
        assert!(parses(&["bench", "planner", "clutter", "--repeat", "0"]).is_err());
        assert!(parses(&["bench", "planner", "clutter", "--repeat", "1"]).is_ok());
        assert!(parses(&["bench", "planner", "clutter", "--repeat", "2", "--grow", "3"]).is_err());
    }

    #[test]
    fn a_negative_number_is_read_as_the_flags_value_and_refused_or_checked_as_such() {
        // Not clap's "unexpected argument '-1'" with its `-- -1` tip, which does not work for a
        // flag's value: the value itself is named.
        for args in [
            &["run", "clutter", "--seed", "-1"][..],
            &["sweep", "one_route", "--seeds", "-3"],
            &["generate", "--agents", "-2"],
            &["bench", "planner", "clutter", "--seeds", "-1"],
        ] {
            let e = parses(args).unwrap_err().to_string();
            assert!(e.contains("invalid value '-"), "{args:?}: {e}");
        }
        // A signed number parses, and its own check refuses it later with the flag's name.
        let Ok(FleetArgs {
            command: FleetCommand::Run(run),
        }) = parses(&["run", "clutter", "--agent-timeout", "-5"])
        else {
            panic!("--agent-timeout -5 should parse");
        };
        assert_eq!(run.agent_timeout, -5.0);
    }

    #[test]
    fn the_generated_scenarios_flags_are_refused_beside_a_scenario() {
        for flag in [["--obstacles", "3"], ["--size", "50"]] {
            let mut with = vec!["sweep", "crossing"];
            with.extend(flag);
            assert!(parses(&with).is_err(), "{flag:?}");
            let mut generated = vec!["sweep", "--agents", "3"];
            generated.extend(flag);
            assert!(parses(&generated).is_ok(), "{flag:?}");
        }
        assert!(parses(&["sweep", "crossing"]).is_ok());
    }
}
