//! The progress of a run as the monitor's lines tell it: a bar on a terminal, lines otherwise.

use super::*;

/// The progress bar's steps: per mille of the way the cars have come.
pub(super) const PROGRESS_STEPS: u64 = 1000;

/// The run's progress on the terminal: how far the cars have come (the bar, and its ETA, follow
/// the monitor's `done`: the cars' share of the way to their goals, not the scenario's
/// `duration`, which is only a cut-off), cars at goal, and simulated seconds per wall second.
pub(super) struct Progress {
    pub(super) bar: Option<ProgressBar>,
    pub(super) plain: bool,
    pub(super) next_plain: f64,
    pub(super) agents: usize,
    pub(super) started: Instant,
}

impl Progress {
    pub(super) fn new(mode: ProgressMode, agents: usize) -> Self {
        let terminal = std::io::stderr().is_terminal();
        let bar = (mode == ProgressMode::Auto && terminal).then(|| {
            let bar = ProgressBar::new(PROGRESS_STEPS);
            if let Ok(style) = ProgressStyle::with_template(
                "{spinner} {msg} [{bar:30}] {percent:>3}% {elapsed_precise}, ETA {eta}",
            ) {
                bar.set_style(style.progress_chars("=> "));
            }
            bar
        });
        Self {
            bar,
            plain: mode == ProgressMode::Plain || (mode == ProgressMode::Auto && !terminal),
            next_plain: 0.0,
            agents,
            started: Instant::now(),
        }
    }

    /// The monitor's progress line: simulated time, cars at goal, the share of the way done.
    pub(super) fn update(&mut self, time: f64, at_goal: u64, done: f64) {
        let wall = self.started.elapsed().as_secs_f64();
        let pace = if wall > 0.0 { time / wall } else { 0.0 };
        if let Some(bar) = &self.bar {
            bar.set_position((done.clamp(0.0, 1.0) * PROGRESS_STEPS as f64).round() as u64);
            bar.set_message(format!(
                "sim {time:7.1} s, at goal {at_goal}/{}, x{pace:.1} real time",
                self.agents
            ));
        } else if self.plain && time + 1e-9 >= self.next_plain {
            self.next_plain = time + 10.0;
            eprintln!(
                "fleet: t = {time:7.1} s, {at_goal}/{} agents at goal, {:.0} % of the way, \
                 {pace:.1} simulated s per s",
                self.agents,
                100.0 * done.clamp(0.0, 1.0)
            );
        }
    }

    pub(super) fn say(&self, line: &str) {
        match &self.bar {
            Some(bar) => bar.println(line),
            None => {
                if self.plain {
                    eprintln!("{line}");
                }
            }
        }
    }

    pub(super) fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}

pub(super) fn narrate(progress: &mut Progress, line: &str) {
    let Ok(v) = serde_json::from_str::<serde_json::Value>(line) else {
        return;
    };
    match v["type"].as_str() {
        Some("progress") => progress.update(
            v["time"].as_f64().unwrap_or(0.0),
            v["at_goal"].as_u64().unwrap_or(0),
            v["done"].as_f64().unwrap_or(0.0),
        ),
        Some("collision") => progress.say(&format!(
            "fleet: COLLISION at t = {:.2} s: agent {} with {} {} at ({:.2}, {:.2})",
            v["time"].as_f64().unwrap_or(0.0),
            v["agent"],
            v["other"]["kind"].as_str().unwrap_or("?"),
            if v["other"]["id"].is_null() {
                String::new()
            } else {
                v["other"]["id"].to_string()
            },
            v["x"].as_f64().unwrap_or(0.0),
            v["y"].as_f64().unwrap_or(0.0),
        )),
        Some("silent") => progress.say(&format!(
            "fleet: robot {} published no state for {:.1} s: declared dead (is its driver running?)",
            v["robot"],
            v["seconds"].as_f64().unwrap_or(0.0),
        )),
        Some("event") => {
            let kind = v["kind"].as_str().unwrap_or("?");
            if kind != "goal_reached" {
                progress.say(&format!(
                    "fleet: {kind} at t = {:.2} s: agent {}{} {}",
                    v["time"].as_f64().unwrap_or(0.0),
                    v["agent"],
                    if v["other"].is_null() {
                        String::new()
                    } else {
                        format!(" (other: agent {})", v["other"])
                    },
                    v["text"].as_str().unwrap_or("")
                ));
            }
        }
        _ => {}
    }
}

/// The time of a monitor's progress line, if `line` is one.
pub(super) fn progress_time(line: &str) -> Option<f64> {
    let v: serde_json::Value = serde_json::from_str(line).ok()?;
    (v["type"] == "progress").then(|| v["time"].as_f64())?
}
