//! Who owns a run id on this host: the claim a launcher holds while its run lives, and
//! `fleet clean`, which removes what dead runs left behind.

use super::*;

/// The lock every taking and giving back of a run id holds (an exclusive `flock` on
/// `<temp dir>/fleet-runs/.claims.lock`, released when the file is dropped): looking at a pid
/// file, finding its launcher dead, removing it and creating one's own are then one step, so a
/// launcher taking an id a dead one left cannot have its fresh claim removed by another taker
/// (or by `fleet clean`) that looked a moment before.
pub(super) fn claims_lock() -> anyhow::Result<std::fs::File> {
    let registry = registry_dir();
    std::fs::create_dir_all(&registry)
        .with_context(|| format!("cannot create {}", registry.display()))?;
    let path = registry.join(".claims.lock");
    let file = match std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .open(&path)
    {
        Ok(f) => f,
        // Another user's lock file: a lock needs no write access.
        Err(e) if e.kind() == std::io::ErrorKind::PermissionDenied => {
            std::fs::File::open(&path).with_context(|| format!("cannot open {}", path.display()))?
        }
        Err(e) => return Err(e).with_context(|| format!("cannot open {}", path.display())),
    };
    file.lock()
        .with_context(|| format!("cannot lock {}", path.display()))?;
    Ok(file)
}

/// A run id held by this launcher: `launcher.pid` in the run's registration directory
/// ([`registered_scenario`]), created exclusively under [`claims_lock`], so two launchers cannot
/// both hold the id. Dropping it removes the registration directory.
pub(super) struct RunClaim {
    pub(super) dir: PathBuf,
    /// Files of a dead holder's run removed when the id was taken.
    pub(super) cleared: usize,
}

impl RunClaim {
    pub(super) fn take(run: &RunId) -> anyhow::Result<Self> {
        let dir = registration_dir(run);
        let _lock = claims_lock()?;
        std::fs::create_dir_all(&dir)
            .with_context(|| format!("cannot create {}", dir.display()))?;
        let pid_path = registered_launcher(run);
        // Twice at most: a stale claim is removed once, then the id is taken.
        let mut cleared = 0;
        for _ in 0..2 {
            match std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(&pid_path)
            {
                Ok(mut f) => {
                    use std::io::Write as _;
                    write!(f, "{}", runtime::registration::launcher_record())
                        .with_context(|| format!("cannot write {}", pid_path.display()))?;
                    return Ok(Self { dir, cleared });
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    if let Some(pid) = live_launcher(run) {
                        bail!(
                            "run id {run} is in use by a live run (launcher pid {pid}); give \
                             this run another --run-id"
                        );
                    }
                    // The launcher that held it died without cleaning up (kill -9, say): its
                    // leftovers go, and the id is free.
                    let _ = std::fs::remove_file(&pid_path);
                    cleared += ipc_types::bus::remove_run_files(run);
                }
                Err(e) => {
                    return Err(e).with_context(|| format!("cannot create {}", pid_path.display()))
                }
            }
        }
        bail!(
            "cannot claim run id {run}: {} keeps reappearing",
            pid_path.display()
        )
    }
}

impl Drop for RunClaim {
    fn drop(&mut self) {
        // Under the lock, so a launcher taking the id next finds it wholly there or wholly gone.
        let _lock = claims_lock();
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// What [`clean`] did (or, dry, would do) with one registered run.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum CleanOutcome {
    /// Its launcher is gone: the registration and this many iceoryx2 files were removed.
    Removed(usize),
    /// Dry run: its launcher is gone, and it would be removed.
    WouldRemove,
    /// Its launcher (this pid) is alive: left alone.
    InUse(i32),
    /// Registered less than the minimum age ago: a launcher may be starting, so it is left
    /// alone.
    TooYoung,
    /// Not a directory of its own (a symbolic link, say): left alone.
    NotARegistration,
    /// Its launcher is gone, but it could not be removed (the reason).
    Failed(String),
}

/// Removes what runs whose launcher died without cleaning up (`kill -9`, a crash) left
/// behind: their registrations (`<temp dir>/fleet-runs/<id>`) and their iceoryx2 files in
/// `/dev/shm` and iceoryx2's root. Only the runs named in `only` (all registered ones when it
/// is empty), and never one whose launcher is alive, nor one registered less than `min_age`
/// ago (a launcher may be taking the id then), nor a symbolic link. A dead run is taken like a
/// launcher takes it ([`RunClaim`], under [`claims_lock`]), so a launcher starting with the same
/// id at that moment is refused rather than robbed. Returns each run looked at, in id order;
/// `Err` when the registry cannot be read.
pub fn clean(
    only: &[RunId],
    min_age: Duration,
    dry_run: bool,
) -> anyhow::Result<Vec<(RunId, CleanOutcome)>> {
    let registry = registry_dir();
    let mut runs: Vec<RunId> = if only.is_empty() {
        match std::fs::read_dir(&registry) {
            // The entry's own type, not what a symbolic link points at.
            Ok(entries) => entries
                .flatten()
                .filter(|e| e.file_type().is_ok_and(|t| t.is_dir()))
                .filter_map(|e| RunId::new(&e.file_name().to_string_lossy()).ok())
                .collect(),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Vec::new(),
            Err(e) => return Err(e).with_context(|| format!("cannot read {}", registry.display())),
        }
    } else {
        only.to_vec()
    };
    runs.sort_by(|a, b| a.as_str().cmp(b.as_str()));
    runs.dedup();
    let mut done = Vec::new();
    for run in runs {
        let dir = registration_dir(&run);
        match std::fs::symlink_metadata(&dir) {
            Err(_) => continue,
            Ok(m) if !m.is_dir() => {
                done.push((run, CleanOutcome::NotARegistration));
                continue;
            }
            Ok(_) => {}
        }
        if let Some(pid) = live_launcher(&run) {
            done.push((run, CleanOutcome::InUse(pid)));
            continue;
        }
        let pid_path = registered_launcher(&run);
        let age = |p: &Path| {
            std::fs::metadata(p)
                .and_then(|m| m.modified())
                .ok()
                .and_then(|t| t.elapsed().ok())
        };
        // A launcher between creating its pid file and writing its pid is inside the claims
        // lock, and `RunClaim::take` waits for it; an old empty pid file is a launcher that died
        // there.
        let young = match (age(&pid_path), age(&dir)) {
            (Some(a), _) | (None, Some(a)) => a < min_age,
            (None, None) => false,
        };
        if young {
            done.push((run, CleanOutcome::TooYoung));
            continue;
        }
        if dry_run {
            done.push((run, CleanOutcome::WouldRemove));
            continue;
        }
        match RunClaim::take(&run) {
            Ok(claim) => {
                // Held now: no launcher can take the id while its files go.
                let removed = claim.cleared + ipc_types::bus::remove_run_files(&run);
                drop(claim);
                done.push((run, CleanOutcome::Removed(removed)));
            }
            Err(e) => {
                let outcome = match live_launcher(&run) {
                    // Taken by a launcher since it was looked at.
                    Some(pid) => CleanOutcome::InUse(pid),
                    None => CleanOutcome::Failed(format!("{e:#}")),
                };
                done.push((run, outcome));
            }
        }
    }
    Ok(done)
}
