//! `fleet experiment tracking`: the paper's PI-versus-fuzzy comparison (SPEC 3 end, SPEC 8;
//! the paper's Table 4 and Figs 8 to 10).
//!
//! # What runs
//!
//! One car starts at (10, 0), heading pi/3, steering 0, speed 1 m/s, and follows the reference
//! route of the built-in `tracking` scenario (straight parts and turns); the run ends when the
//! car is within [`END_RADIUS`] of the route's end. The scenario is run four times, once per
//! [`VARIANTS`] entry (PI and fuzzy speed control, each with pure pursuit and with LOS
//! guidance): the variant is made by editing the scenario text's `controller` and `guidance`
//! keys ([`variant_text`]), written to `DIR/<run>/scenario.toml` and launched through the real
//! processes (world, monitor, agent; lockstep clock) with [`crate::launcher::launch`]. Every
//! figure below comes from the run's `recording.bin` alone.
//!
//! # The numbers (Table 4), defined
//!
//! Samples are the truth frames (one per control tick, 0.04 s) of the car while it is active,
//! from t = 0 to the end time `t_end` (the first sample within [`END_RADIUS`] of the route's end;
//! the last sample if it never got there). `v_ref` is the reference speed of the command that
//! answered the same tick.
//! - reached: some sample is within [`END_RADIUS`] of the route's end; time: `t_end`.
//! - distance from the reference: `control::RefPath::distance_to` of the rear axle to the
//!   route polyline including the start point; max and RMS over the samples.
//! - the step: the car starts at `v0` (the start speed) and is asked for the coast speed `v_c`,
//!   the coast speed of the accelerate-coast-brake profile the tracker plans over the whole
//!   route at t = 0 (SPEC 4; `control::SpeedProfile::plan` with the tracker's limits). The coast
//!   phase is `[t_cs, t_ce]`, the first and the last tick whose commanded `v_ref` is `v_c`;
//!   braking starts after `t_ce`, so the step response is judged on `[0, t_ce]` only.
//! - peak speed `v_pk`: the largest speed on `[0, t_ce]`. overshoot: `(v_pk - v_c) / (v_c - v0)`
//!   (0 if negative), the fraction of the step as in `control::metrics`.
//! - rise time: from the first sample at or above `v0 + 10 %` of the step to the first at or above
//!   `v0 + 90 %` (`control::metrics::step_response`).
//! - settling time: the earliest time after which every sample up to `t_ce` stays within
//!   +-2 % of `v_c` (none if the last one is outside).
//! - steady-state error: the mean of `|v - v_c|` over the second half of the coast phase; ripple:
//!   the largest minus the smallest speed there.
//! - smoothness: RMS longitudinal acceleration, RMS jerk and RMS steering rate over `[0, t_end]`,
//!   by forward differences of the sampled speed and steering angle (the actual angle, not the
//!   command).
//!
//! # The supplement: the controllers' laws alone
//!
//! In the process runs the agent re-plans its speed profile from the measured speed every
//! planning cycle and feeds the profile's acceleration forward to the speed controller, so the
//! feed-forward, not the PI or fuzzy law, does most of the work. To compare the two laws as the
//! paper does, the same four variants are also simulated offline ([`offline_samples`]): the
//! closed loop of `control` on a `vehicle::Plant` with the scenario's car, the whole route as
//! one reference, one profile planned at t = 0, no re-planning and no feed-forward. Its numbers
//! are computed the same way and reported in a second table.
//!
//! # What it writes (`DIR`)
//!
//! `DIR/<run>/` for each run (the run's own directory: `scenario.toml`, `report.json`,
//! `recording.bin`, `paths.svg`, `speed.svg`, `logs/`, and `tracking.csv` with the samples);
//! `table4.json` and `table4.md` with the numbers; `fig8_paths.svg` (every run's driven path over
//! the reference route, equal aspect), `fig9_speed.svg` (speed and commanded `v_ref` against
//! time), `fig10_distance.svg` (distance from the reference route against time) and
//! `supplement_speed.svg` (the offline runs' speed against time).

use crate::exit;
use crate::launcher::{fresh_run_id, launch, LaunchOptions, ProgressMode, WorldSource};
use crate::table::fixed_or_dash;
use anyhow::{bail, Context};
use control::RefPath;
use ipc_types::names::RunId;
use ipc_types::StateFlags;
use monitor::plot::{
    self, Aspect, Figure, LegendEntry, LineStyle, MarkerKind, Rgba, Shape, Swatch,
};
use monitor::recording::Recording;
use scenarios::{ControllerKind, GuidanceKind, Scenario};
use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

mod figures;
mod numbers;
mod variants;

pub use figures::{fig10, fig8, fig9, run_style, RunData};
pub use numbers::{
    derivative, end_index, reference_route, rms, run_numbers, samples, step_numbers,
    table_markdown, RunNumbers, Sample, StepNumbers, Table4, DEFINITIONS,
};
pub use variants::{
    controller_name, guidance_name, set_agent_key, variant_text, Variant, VariantEditError,
    VARIANTS,
};

/// The run ends when the car's rear axle is this close to the route's end, m (SPEC 3).
pub const END_RADIUS: f64 = 1.5;
/// The settling band, as a fraction of the coast speed.
pub const SETTLING_BAND: f64 = 0.02;

/// The experiments `fleet experiment` knows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ExperimentName {
    /// The paper's tracking comparison: PI and fuzzy, each with pure pursuit and LOS.
    Tracking,
    /// Every experiment the paper shows, with an index.html and index.md of their figures and
    /// tables beside what the paper reports.
    Paper,
}

/// `fleet experiment`.
#[derive(Debug, clap::Args)]
pub struct ExperimentArgs {
    /// Which experiment.
    #[arg(value_enum)]
    pub name: ExperimentName,
    /// Output directory (default: runs/experiment-NAME-ID, ID the run id prefix).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Run id prefix (default: a fresh one); each run's id is `<prefix>-<variant>`, at most 32
    /// characters in all.
    #[arg(long)]
    pub run_id: Option<String>,
    /// The base scenario of `tracking` (file or built-in name): one agent with a route.
    /// `paper` runs the built-ins and refuses this.
    #[arg(long, default_value = "tracking")]
    pub scenario: String,
}

pub(crate) fn write_file(path: &Path, text: &str) -> anyhow::Result<()> {
    std::fs::write(path, text).with_context(|| format!("cannot write {}", path.display()))
}

fn samples_csv(samples: &[Sample]) -> String {
    let mut s = String::from("t,x,y,theta,v,delta,v_ref,distance\n");
    for p in samples {
        let _ = writeln!(
            s,
            "{:.2},{:.4},{:.4},{:.5},{:.5},{:.5},{},{:.4}",
            p.t,
            p.x,
            p.y,
            p.theta,
            p.v,
            p.delta,
            p.v_ref.map_or(String::new(), |v| format!("{v:.5}")),
            p.distance
        );
    }
    s
}

/// The samples of a variant's car simulated offline (module doc, "The supplement"): from its
/// start until it is at rest within [`END_RADIUS`] of the route's end, or for the scenario's
/// duration.
pub fn offline_samples(scenario: &Scenario, route: &RefPath) -> anyhow::Result<Vec<Sample>> {
    let [spec] = &scenario.agents[..] else {
        bail!(
            "{}: the experiment needs exactly one agent",
            scenario.origin
        )
    };
    let (guidance, speed) = agent::planner::controllers(spec, &scenario.control)
        .with_context(|| format!("{}: agent {}", scenario.origin, spec.id))?;
    let (a_accel, a_decel) = agent::tracking::profile_limits(&spec.vehicle);
    let profile = control::SpeedProfile::plan(
        route.length(),
        spec.start.speed,
        spec.vehicle.max_speed,
        a_accel,
        a_decel,
        scenario.control.min_coast_time,
    );
    let dt = scenario.control_period();
    let mut cl = control::ClosedLoop::new(guidance, speed, route.clone(), profile, dt)
        .with_context(|| format!("{}: control period", scenario.origin))?
        .with_accel_feedforward(false);
    let start = vehicle::CarState {
        x: spec.start.x,
        y: spec.start.y,
        theta: spec.start.theta,
        v: spec.start.speed,
        delta: 0.0,
    };
    let mut plant = vehicle::Plant::new(spec.vehicle, start, scenario.timing.physics_dt);
    let end = route.points().last().copied().unwrap_or([0.0, 0.0]);
    let steps = (scenario.duration / dt).ceil().max(1.0) as usize;
    let mut out = Vec::with_capacity(steps);
    let mut before = start;
    control::simulate_with(&mut cl, &mut plant, steps, |after, step| {
        // The command of tick k answers the state before it, as in the process runs.
        let s = before;
        out.push(Sample {
            t: out.len() as f64 * dt,
            x: s.x,
            y: s.y,
            theta: s.theta,
            v: s.v,
            delta: s.delta,
            v_ref: Some(step.v_ref),
            distance: route.distance_to(s.x, s.y),
        });
        before = *after;
        let at_end = (after.x - end[0]).hypot(after.y - end[1]) <= END_RADIUS;
        // Done at rest at the end, or at rest once the profile has come down to 0 (a loop
        // without feed-forward can stop beyond the end region).
        !((at_end || step.v_ref <= 0.0) && after.v < agent::node::AT_REST)
    });
    Ok(out)
}

/// How the experiment ended.
#[derive(Debug)]
pub struct ExperimentOutcome {
    /// The runs through the processes, in [`VARIANTS`] order.
    pub runs: Vec<RunData>,
    /// The supplement's offline runs, in [`VARIANTS`] order.
    pub offline: Vec<RunData>,
    /// What the terminal shows: both tables.
    pub table: String,
    /// A run was cut short by SIGINT or SIGTERM.
    pub interrupted: bool,
}

/// What one variant's launch gave.
enum Launched {
    /// The run finished; its data.
    Done(Box<RunData>),
    /// SIGINT or SIGTERM cut it short.
    Interrupted,
}

/// The numbers every run is compared against.
struct Reference {
    route: RefPath,
    id: u32,
    v0: f64,
    v_coast: f64,
}

/// How an experiment's run is launched: the whole scenario into `dir`, lockstep, the simulated
/// world, no progress bar.
pub(crate) fn lockstep_options(scenario: Scenario, dir: &Path, run_id: RunId) -> LaunchOptions {
    LaunchOptions {
        scenario,
        out: dir.to_path_buf(),
        clock: ipc_types::ClockMode::Lockstep,
        run_id,
        world: WorldSource::Sim,
        progress: ProgressMode::Off,
        agent_timeout: 10.0,
        draw_tree: false,
        plans: monitor::plot::PlansShown::default(),
        rerun: None,
        part: crate::launcher::RunPart::default(),
    }
}

/// The run id `<prefix>-<suffix>`, checked (the `--run-id` a user gave starts it).
pub(crate) fn prefixed_run_id(prefix: &str, suffix: &str) -> anyhow::Result<RunId> {
    let id = format!("{prefix}-{suffix}");
    RunId::new(&id).with_context(|| {
        format!("--run-id: {id} is not a usable run id (at most 32 letters, digits and -)")
    })
}

/// Runs one variant through the processes into `dir` and reads its recording.
fn launch_variant(
    variant: &Variant,
    scenario: Scenario,
    dir: &Path,
    run_id: RunId,
    r: &Reference,
) -> anyhow::Result<Launched> {
    let result = launch(&lockstep_options(scenario, dir, run_id))?;
    if result.interrupted {
        return Ok(Launched::Interrupted);
    }
    if let Some((name, status)) = result
        .crashed
        .iter()
        .find(|(n, _)| n == "world" || n == "monitor")
    {
        bail!(
            "run {}: {name} crashed ({status}); see {}",
            variant.name,
            dir.join("logs").display()
        );
    }
    let Some(report) = result.report else {
        bail!(
            "run {}: no report was written ({} missing)",
            variant.name,
            result.report_path.display()
        )
    };
    let rec = Recording::read(&dir.join(plot::RECORDING_FILE))?;
    let samples = samples(&rec, r.id, &r.route);
    write_file(&dir.join("tracking.csv"), &samples_csv(&samples))?;
    let mut numbers = run_numbers(variant, &samples, &r.route, r.v0, r.v_coast);
    numbers.collisions = report["summary"]["collisions"].as_u64().unwrap_or(0);
    Ok(Launched::Done(Box::new(RunData {
        variant: *variant,
        samples,
        numbers,
    })))
}

/// Runs the tracking experiment into `out` (module doc); `run_prefix` starts every run's id.
pub fn run_tracking(
    base: &Scenario,
    out: &Path,
    run_prefix: &str,
) -> anyhow::Result<ExperimentOutcome> {
    let route = reference_route(base)?;
    let agent = &base.agents[0];
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let (a_accel, a_decel) = agent::tracking::profile_limits(&agent.vehicle);
    let v0 = agent.start.speed;
    let v_coast = control::SpeedProfile::plan(
        route.length(),
        v0,
        agent.vehicle.max_speed,
        a_accel,
        a_decel,
        base.control.min_coast_time,
    )
    .v_coast;
    // Every run id is checked before anything runs.
    let run_ids = VARIANTS
        .iter()
        .map(|v| prefixed_run_id(run_prefix, v.id_suffix))
        .collect::<anyhow::Result<Vec<RunId>>>()?;
    let reference = Reference {
        route,
        id: agent.id,
        v0,
        v_coast,
    };
    let mut runs = Vec::new();
    let mut offline = Vec::new();
    for (k, variant) in VARIANTS.iter().enumerate() {
        let dir = out.join(variant.name);
        std::fs::create_dir_all(&dir)
            .with_context(|| format!("cannot create {}", dir.display()))?;
        let text = variant_text(&base.text, variant).with_context(|| {
            format!("{}: cannot make the {} variant", base.origin, variant.name)
        })?;
        let path = dir.join("scenario.toml");
        write_file(&path, &text)?;
        let scenario = scenarios::load_str(&text, &path.display().to_string())?;
        let spec = &scenario.agents[0];
        anyhow::ensure!(
            spec.controller == variant.controller && spec.guidance == variant.guidance,
            "{}: the edited scenario does not select {}",
            path.display(),
            variant.label()
        );
        eprintln!(
            "experiment: run {}/{}: {} ({})",
            k + 1,
            VARIANTS.len(),
            variant.label(),
            dir.display()
        );
        let alone = offline_samples(&scenario, &reference.route)?;
        let numbers = run_numbers(variant, &alone, &reference.route, v0, v_coast);
        offline.push(RunData {
            variant: *variant,
            samples: alone,
            numbers,
        });
        match launch_variant(variant, scenario, &dir, run_ids[k].clone(), &reference)? {
            Launched::Done(run) => runs.push(*run),
            Launched::Interrupted => {
                return Ok(ExperimentOutcome {
                    runs,
                    offline,
                    table: String::new(),
                    interrupted: true,
                });
            }
        }
    }
    let rows: Vec<RunNumbers> = runs.iter().map(|r| r.numbers.clone()).collect();
    let offline_rows: Vec<RunNumbers> = offline.iter().map(|r| r.numbers.clone()).collect();
    let table = table_markdown(&rows);
    let offline_table = table_markdown(&offline_rows);
    let mut md = format!(
        "# Table 4: PI and fuzzy speed control, pure pursuit and LOS guidance\n\n\
         Scenario {} ({}): start ({}, {}), heading {:.4} rad, speed {} m/s; coast speed v_c = {:.3} m/s; \
         route length {:.2} m. Every run: world, monitor and agent processes, lockstep clock.\n\n",
        base.name,
        base.origin,
        agent.start.x,
        agent.start.y,
        agent.start.theta,
        v0,
        v_coast,
        reference.route.length()
    );
    md.push_str(&table);
    md.push_str(
        "\n## Supplement: the speed controllers' laws alone\n\n\
         The same variants simulated offline with the closed loop of `control`: one profile planned at t = 0, \
         no re-planning, no acceleration feed-forward (see the doc of `fleet::experiment`).\n\n",
    );
    md.push_str(&offline_table);
    md.push_str("\n## Definitions\n\n");
    for (name, text) in DEFINITIONS {
        let _ = writeln!(md, "- {name}: {text}");
    }
    write_file(&out.join("table4.md"), &md)?;
    let json = Table4 {
        scenario: base.origin.clone(),
        definitions: DEFINITIONS.to_vec(),
        runs: rows,
        offline: offline_rows,
    };
    write_file(
        &out.join("table4.json"),
        &(serde_json::to_string_pretty(&json)? + "\n"),
    )?;
    plot::write_figure(
        &fig8(&reference.route, base, &runs),
        &out.join("fig8_paths.svg"),
    )?;
    let title = "Fig. 9: speed and commanded reference speed";
    plot::write_panels(
        &fig9(&runs, title, 6.0, Some([8.0, 10.0])),
        &out.join("fig9_speed.svg"),
    )?;
    plot::write_figure(&fig10(&runs), &out.join("fig10_distance.svg"))?;
    let title = "Supplement: speed, the controllers' laws alone (offline, no feed-forward)";
    plot::write_panels(
        &fig9(&offline, title, 10.0, None),
        &out.join("supplement_speed.svg"),
    )?;
    let mut shown = format!("Table 4 (processes, lockstep):\n\n{table}");
    let _ = write!(shown, "\nSupplement, the controllers' laws alone (offline, no re-planning, no feed-forward):\n\n{offline_table}");
    let _ = writeln!(
        shown,
        "\nv_c = {v_coast:.3} m/s from v0 = {v0} m/s; definitions in {}",
        out.join("table4.md").display()
    );
    Ok(ExperimentOutcome {
        runs,
        offline,
        table: shown,
        interrupted: false,
    })
}

/// `fleet experiment`: runs it, prints Table 4, exits 0 when every run reached the end without
/// a collision, 4 when one did not reach it, 3 on a collision, 2 on bad input or a failed run,
/// 130 when interrupted.
pub fn main_with(args: &ExperimentArgs) -> ExitCode {
    if args.name == ExperimentName::Paper {
        if args.scenario != "tracking" {
            eprintln!(
                "fleet: error: --scenario is for `tracking`; `paper` runs the paper's built-in scenarios"
            );
            return ExitCode::from(exit::BAD_INPUT);
        }
        return crate::paper::main_with(args.out.clone(), args.run_id.clone());
    }
    let base = match scenarios::load_named(&args.scenario) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("fleet: error: {e}");
            return ExitCode::from(exit::BAD_INPUT);
        }
    };
    let prefix = match &args.run_id {
        Some(p) => p.clone(),
        None => fresh_run_id().as_str().to_string(),
    };
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("runs").join(format!("experiment-tracking-{prefix}")));
    match run_tracking(&base, &out, &prefix) {
        Ok(outcome) if outcome.interrupted => {
            eprintln!("fleet: experiment interrupted");
            ExitCode::from(exit::INTERRUPTED)
        }
        Ok(outcome) => {
            // The figures are written whatever becomes of stdout (`| head`).
            if let Err(e) =
                crate::table::emit(&format!("{}figures: {}\n", outcome.table, out.display()))
            {
                eprintln!("fleet: error: {e:#}");
            }
            let collisions: u64 = outcome.runs.iter().map(|r| r.numbers.collisions).sum();
            let all = outcome.runs.iter().all(|r| r.numbers.reached_end);
            exit::for_outcome(collisions as u32, all)
        }
        Err(e) => {
            eprintln!("fleet: error: {e:#}");
            ExitCode::from(exit::BAD_INPUT)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_first_order_step_has_no_overshoot_and_the_textbook_rise_and_settling_times() {
        // v = v0 + (v_c - v0)(1 - exp(-t / tau)), sampled every 1 ms for 20 tau.
        let (v0, v_c, tau, dt) = (1.0, 4.0, 2.0, 0.001);
        let t: Vec<f64> = (0..40_000).map(|k| k as f64 * dt).collect();
        let v: Vec<f64> = t
            .iter()
            .map(|t| v0 + (v_c - v0) * (1.0 - (-t / tau).exp()))
            .collect();
        let n = step_numbers(&t, &v, v0, v_c, [10.0, 39.999]);
        assert_eq!(n.overshoot, 0.0);
        assert!(
            (n.rise_time.unwrap_or(0.0) - tau * 9f64.ln()).abs() < 2e-3,
            "{:?}",
            n.rise_time
        );
        // Within 2 % of v_c = 0.08 m/s, 8/300 of the step: t = tau ln(300 / 8).
        let settle = tau * (300.0f64 / 8.0).ln();
        assert!(
            (n.settling_time.unwrap_or(0.0) - settle).abs() < 2e-3,
            "{:?} vs {settle}",
            n.settling_time
        );
        assert!(n.steady_state_error.unwrap_or(1.0) < 1e-3);
        assert!((n.peak - v_c).abs() < 1e-3);
    }

    #[test]
    fn a_step_with_overshoot_and_ripple_gives_its_peak_and_its_mean_error() {
        // Rise to 4.4 (10 % of the 4 m/s step over), then a +-0.1 m/s ripple about 4.0.
        let t: Vec<f64> = (0..200).map(|k| k as f64 * 0.1).collect();
        let v: Vec<f64> = t
            .iter()
            .map(|&t| {
                if t < 2.0 {
                    2.2 * t
                } else if t < 4.0 {
                    4.4
                } else {
                    4.0 + 0.1 * (t * 10.0).round().rem_euclid(2.0) * 2.0 - 0.1
                }
            })
            .collect();
        let n = step_numbers(&t, &v, 0.0, 4.0, [2.0, 19.9]);
        assert!((n.peak - 4.4).abs() < 1e-12);
        assert!((n.overshoot - 0.1).abs() < 1e-12);
        assert!((n.steady_state_error.unwrap_or(0.0) - 0.1).abs() < 1e-9);
        assert!((n.ripple.unwrap_or(0.0) - 0.2).abs() < 1e-9);
        // A 0.1 m/s ripple is outside 2 % (0.08 m/s): it never settles.
        assert_eq!(n.settling_time, None);
    }

    #[test]
    fn samples_after_the_coast_phase_are_not_part_of_the_step() {
        let t: Vec<f64> = (0..100).map(|k| k as f64 * 0.1).collect();
        let v: Vec<f64> = t.iter().map(|&t| if t < 5.0 { 2.0 } else { 9.0 }).collect();
        let n = step_numbers(&t, &v, 2.0, 2.0, [0.0, 4.9]);
        assert_eq!(n.peak, 2.0);
        assert_eq!(n.overshoot, 0.0);
    }

    #[test]
    fn rms_and_derivatives_of_known_signals() {
        assert_eq!(rms([3.0, -3.0, 3.0, -3.0]), 3.0);
        assert_eq!(rms(std::iter::empty()), 0.0);
        let t: Vec<f64> = (0..11).map(|k| k as f64 * 0.5).collect();
        let x: Vec<f64> = t.iter().map(|t| 2.0 * t + 1.0).collect();
        let (tt, dx) = derivative(&t, &x);
        assert_eq!(tt.len(), 10);
        assert!(dx.iter().all(|d| (d - 2.0).abs() < 1e-12));
        let (_, ddx) = derivative(&tt, &dx);
        assert!(ddx.iter().all(|d| d.abs() < 1e-12));
    }

    #[test]
    fn the_agent_keys_are_replaced_in_place_or_added_and_comments_are_kept() {
        let base = "name = \"x\"\n[control]\nfuzzy_rules = [\n  [0, 1],\n]\n[[agent]]\nid = 1\ncontroller = \"pi\"   # or \"fuzzy\"\nroute = [[1.0, 2.0]]\n[agent.vehicle]\nguidance_note = 1\n";
        let out = set_agent_key(base, "controller", "\"fuzzy\"").expect("one agent");
        assert!(
            out.contains("controller = \"fuzzy\"  # or \"fuzzy\"\n"),
            "{out}"
        );
        assert!(!out.contains("\"pi\""));
        let out = set_agent_key(&out, "guidance", "\"los\"").expect("one agent");
        assert!(
            out.contains("[[agent]]\nguidance = \"los\"\nid = 1"),
            "{out}"
        );
        assert!(out.ends_with("guidance_note = 1\n"));
        let two = format!("{base}[[agent]]\nid = 2\n");
        assert_eq!(
            set_agent_key(&two, "controller", "\"pi\""),
            Err(VariantEditError::AgentCount(2))
        );
    }

    #[test]
    fn every_variant_of_the_built_in_tracking_scenario_selects_its_controller_and_guidance() {
        let base = scenarios::load_named("tracking").expect("built-in");
        for v in VARIANTS {
            let text = variant_text(&base.text, &v).expect("one agent");
            let s = scenarios::load_str(&text, v.name).expect("still valid");
            assert_eq!(
                (s.agents[0].controller, s.agents[0].guidance),
                (v.controller, v.guidance),
                "{}",
                v.name
            );
            assert_eq!(s.agents[0].route, base.agents[0].route);
        }
    }

    #[test]
    fn run_numbers_of_a_straight_drive_find_the_end_and_the_distance() {
        let route = RefPath::new(vec![[0.0, 0.0], [10.0, 0.0]]).expect("valid");
        let samples: Vec<Sample> = (0..=60)
            .map(|k| {
                let t = k as f64 * 0.2;
                let x = t;
                Sample {
                    t,
                    x,
                    y: 0.5,
                    theta: 0.0,
                    v: 1.0,
                    delta: 0.0,
                    v_ref: Some(1.0),
                    distance: route.distance_to(x, 0.5),
                }
            })
            .collect();
        let n = run_numbers(&VARIANTS[0], &samples, &route, 1.0, 1.0);
        assert!(n.reached_end);
        // First within 1.5 m of (10, 0) at y = 0.5: x >= 10 - sqrt(1.5^2 - 0.5^2) = 8.586.
        assert!((n.time - 8.6).abs() < 1e-9, "{}", n.time);
        assert!((n.max_distance - 0.5).abs() < 1e-12 && (n.rms_distance - 0.5).abs() < 1e-12);
        assert_eq!(n.rms_accel, 0.0);
        let [cs, ce] = n.coast_phase.expect("v_ref is v_c throughout");
        assert!(cs == 0.0 && (ce - 12.0).abs() < 1e-9);
    }
}
