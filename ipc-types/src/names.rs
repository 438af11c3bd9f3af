//! Service names and run ids.
//!
//! Every service of a run is named `fleet/<run-id>/<topic>`. The run id is also the iceoryx2 file
//! prefix (see [`crate::bus::config_for_run`]), so runs are isolated twice over.

use std::fmt;

/// Longest accepted run id: iceoryx2 file names must stay short.
pub const MAX_RUN_ID_LEN: usize = 32;

/// A validated run id: 1 to 32 characters of `[A-Za-z0-9-]`.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct RunId(String);

/// Why a string is not a run id.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("invalid run id {id:?}: use 1 to {MAX_RUN_ID_LEN} characters of A-Z a-z 0-9 -")]
pub struct RunIdError {
    /// The rejected text.
    pub id: String,
}

impl RunId {
    /// Checks and wraps a run id.
    pub fn new(id: &str) -> Result<Self, RunIdError> {
        let ok = !id.is_empty()
            && id.len() <= MAX_RUN_ID_LEN
            && id
                .bytes()
                // No `_`: the run's files carry the prefix `fleet_<id>_`, and with `_` in ids
                // one run's prefix would begin another's (`a` and `a_b`), so removing one run's
                // files removed the other's.
                .all(|b| b.is_ascii_alphanumeric() || b == b'-');
        if ok {
            Ok(Self(id.to_string()))
        } else {
            Err(RunIdError { id: id.to_string() })
        }
    }

    /// The id as text.
    pub fn as_str(&self) -> &str {
        &self.0
    }

    /// `fleet/<run-id>/clock`
    pub fn clock(&self) -> String {
        format!("fleet/{}/clock", self.0)
    }
    /// `fleet/<run-id>/robot/<id>/state`
    pub fn robot_state(&self, id: u32) -> String {
        format!("fleet/{}/robot/{id}/state", self.0)
    }
    /// `fleet/<run-id>/robot/<id>/perception`
    pub fn robot_perception(&self, id: u32) -> String {
        format!("fleet/{}/robot/{id}/perception", self.0)
    }
    /// `fleet/<run-id>/robot/<id>/command`
    pub fn robot_command(&self, id: u32) -> String {
        format!("fleet/{}/robot/{id}/command", self.0)
    }
    /// `fleet/<run-id>/agent/<id>/trajectory`
    pub fn agent_trajectory(&self, id: u32) -> String {
        format!("fleet/{}/agent/{id}/trajectory", self.0)
    }
    /// `fleet/<run-id>/agent/<id>/event`
    pub fn agent_event(&self, id: u32) -> String {
        format!("fleet/{}/agent/{id}/event", self.0)
    }
    /// `fleet/<run-id>/agent/<id>/stats`
    pub fn agent_stats(&self, id: u32) -> String {
        format!("fleet/{}/agent/{id}/stats", self.0)
    }
    /// `fleet/<run-id>/world/truth`
    pub fn world_truth(&self) -> String {
        format!("fleet/{}/world/truth", self.0)
    }
    /// `fleet/<run-id>/monitor/ack`
    pub fn monitor_ack(&self) -> String {
        format!("fleet/{}/monitor/ack", self.0)
    }
    /// The iceoryx2 file prefix of this run: `fleet_<run-id>_`, or `fleet<domain>_<run-id>_`
    /// with [`DOMAIN_VAR`] set.
    pub fn file_prefix(&self) -> String {
        self.file_prefix_in(domain().as_deref())
    }

    /// The iceoryx2 file prefix of this run in fleet domain `domain` (`None`: none).
    pub fn file_prefix_in(&self, domain: Option<&str>) -> String {
        format!("fleet{}_{}_", domain.unwrap_or_default(), self.0)
    }
}

impl fmt::Display for RunId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

/// The environment variable that gives this host's fleet processes a domain of their own: a
/// run's files and registrations carry it, so processes of another domain on the same machine
/// cannot see them (with [`DOMAIN_VAR`]`=a`, the file prefix `fleeta_<run-id>_` and the registry
/// `<temp dir>/fleet-runs-a`). It stands in for a separate computer: two domains on one machine
/// share nothing but what a bridge carries between them.
pub const DOMAIN_VAR: &str = "FLEET_DOMAIN";

/// Longest accepted domain.
pub const MAX_DOMAIN_LEN: usize = 16;

/// Why `FLEET_DOMAIN` is refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "invalid {DOMAIN_VAR} {0:?}: use 1 to {MAX_DOMAIN_LEN} letters and digits, or leave it unset"
)]
pub struct DomainError(pub String);

/// The domain `FLEET_DOMAIN` names, if it is set (and valid: see [`check_domain`]).
pub fn domain() -> Option<String> {
    let d = std::env::var(DOMAIN_VAR).ok()?;
    check_domain(&d).ok().map(|()| d)
}

/// Whether `d` is a valid domain: 1 to 16 of `[A-Za-z0-9]` (no `_`, which ends the prefix).
pub fn check_domain(d: &str) -> Result<(), DomainError> {
    let ok =
        !d.is_empty() && d.len() <= MAX_DOMAIN_LEN && d.bytes().all(|b| b.is_ascii_alphanumeric());
    if ok {
        Ok(())
    } else {
        Err(DomainError(d.to_string()))
    }
}

/// The directory holding every run's registration: `<temp dir>/fleet-runs` (with a domain,
/// `fleet-runs-<domain>`).
pub fn registry_dir() -> std::path::PathBuf {
    match domain() {
        Some(d) => std::env::temp_dir().join(format!("fleet-runs-{d}")),
        None => std::env::temp_dir().join("fleet-runs"),
    }
}

/// A run's registration: `<temp dir>/fleet-runs/<run-id>`, holding the files below.
pub fn registration_dir(run: &RunId) -> std::path::PathBuf {
    registry_dir().join(run.as_str())
}

/// Where the launcher leaves a copy of a running scenario, so `monitor --run-id ID` can attach
/// without being told the scenario: `<temp dir>/fleet-runs/<run-id>/scenario.toml`.
pub fn registered_scenario(run: &RunId) -> std::path::PathBuf {
    registration_dir(run).join("scenario.toml")
}

/// Beside [`registered_scenario`], the run's clock mode (`lockstep` or `realtime`), so an
/// attached monitor labels its report as the run is.
pub fn registered_clock(run: &RunId) -> std::path::PathBuf {
    registered_scenario(run).with_file_name("clock")
}

/// Beside [`registered_scenario`], the run's world (`simulated` or `external`), so an attached
/// monitor reading the robots' state topics still labels a simulated run's report as such.
pub fn registered_world(run: &RunId) -> std::path::PathBuf {
    registered_scenario(run).with_file_name("world")
}

/// Beside [`registered_scenario`], the pid of the launcher holding the run id, created
/// exclusively when it takes the id (so two launchers cannot both hold it) and removed, with
/// the whole registration, when its run ends.
pub fn registered_launcher(run: &RunId) -> std::path::PathBuf {
    registered_scenario(run).with_file_name("launcher.pid")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn domains_are_short_letters_and_digits_only() {
        assert!(check_domain("a").is_ok());
        assert!(check_domain("robot7").is_ok());
        assert!(check_domain(&"x".repeat(MAX_DOMAIN_LEN)).is_ok());
        for bad in ["", "a_b", "a-b", "a/b", "é"] {
            assert!(check_domain(bad).is_err(), "{bad:?} accepted");
        }
        assert!(check_domain(&"x".repeat(MAX_DOMAIN_LEN + 1)).is_err());
    }

    #[test]
    fn run_ids_accept_the_documented_alphabet_only() {
        assert!(RunId::new("t-1-A").is_ok());
        // One run's file prefix must never begin another's: `fleet_a_` and `fleet_a_b_`.
        assert!(RunId::new("t_1").is_err());
        assert!(RunId::new("").is_err());
        assert!(RunId::new("a/b").is_err());
        assert!(RunId::new("a b").is_err());
        assert!(RunId::new(&"x".repeat(33)).is_err());
    }

    #[test]
    fn service_names_start_with_the_run_id() {
        let r = RunId::new("r1").unwrap();
        assert_eq!(r.robot_state(3), "fleet/r1/robot/3/state");
        assert_eq!(r.agent_trajectory(12), "fleet/r1/agent/12/trajectory");
        assert_eq!(r.file_prefix(), "fleet_r1_");
        assert_eq!(r.file_prefix_in(Some("b")), "fleetb_r1_");
        assert_eq!(r.file_prefix_in(None), "fleet_r1_");
    }
}
