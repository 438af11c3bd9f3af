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

mod commands;
mod run;

#[cfg(all(test, not(feature = "rerun")))]
use commands::write_rerun;
use commands::{
    check, clean, export_run, generate, plot_dir, replay, rerun_watchers, say, written,
};
use run::run_scenario;
pub use run::RunArgs;
#[cfg(test)]
use run::{bridge_args, run_dir_name};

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
        /// Scenario files or built-in names; `narrow` is the narrow-passage family (gaps of
        /// 1.5, 1.25 and 1.1 car widths, a U-turn bay, a parking slot). Default: clutter,
        /// slalom, moving_obstacles, narrow.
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
        /// The real-time question: also give the share of seeds whose first path came within
        /// this many milliseconds of wall-clock planning (a cycle's share of a core).
        #[arg(
            long,
            allow_negative_numbers = true,
            default_value_t = 10.0,
            conflicts_with = "grow"
        )]
        budget_ms: f64,
        /// Print JSON instead of the table (with each seed's time, cycles and extensions).
        #[arg(long)]
        json: bool,
    },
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
            budget_ms,
            json,
        }) => bench_exit(crate::bench_planner::planner(
            &scenarios, seeds, grow, repeat, budget_ms, json,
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
        FleetCommand::Export { dir, csv, rerun } => {
            export_run(&dir, csv.as_deref(), rerun.as_deref())
        }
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
