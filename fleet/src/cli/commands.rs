//! The subcommands that work on scenario files and finished runs: `check`, `clean`, `plot`,
//! `replay`, `export` and `generate`.

use super::*;

pub(super) fn check(name: &str, explain: bool) -> ExitCode {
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
pub(super) fn clean(run_ids: &[String], min_age: f64, dry_run: bool) -> ExitCode {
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
pub(super) fn plot_dir(
    dir: &std::path::Path,
    plans: monitor::plot::PlansShown,
    png: bool,
) -> ExitCode {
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
pub(super) fn replay(dir: &std::path::Path, open: bool) -> ExitCode {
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
pub(super) fn export_run(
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
pub(super) fn viewer_address(url: &str) -> Result<String, String> {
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
pub(super) fn rerun_watchers() -> Option<&'static monitor::cli::WatcherFactory> {
    Some(&|url, scenario, run| {
        let live = export::rerun::LiveStream::connect(url, scenario, run.as_str())?;
        Ok(Box::new(live) as Box<dyn monitor::run::Watcher>)
    })
}

/// A fleet built without the `rerun` feature: the monitor refuses `--rerun`.
#[cfg(not(feature = "rerun"))]
pub(super) fn rerun_watchers() -> Option<&'static monitor::cli::WatcherFactory> {
    None
}

/// `fleet export --rerun`: writes the file and says what it holds.
#[cfg(feature = "rerun")]
pub(super) fn write_rerun(run: &export::Run, path: &std::path::Path) -> Result<String, String> {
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
pub(super) fn write_rerun(_: &export::Run, path: &std::path::Path) -> Result<String, String> {
    Err(format!(
        "{}: this fleet was built without Rerun support; build it with `cargo build --release \
         --features rerun` (it adds the Rerun SDK to the build)",
        path.display()
    ))
}

/// `fleet generate`.
pub(super) fn generate(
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
pub(super) fn say(text: &str) -> bool {
    match emit(text) {
        Ok(()) => true,
        Err(e) => {
            eprintln!("fleet: error: {e:#}");
            false
        }
    }
}

/// The exit status of a command whose work is its output.
pub(super) fn written(ok: bool) -> ExitCode {
    if ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    }
}
