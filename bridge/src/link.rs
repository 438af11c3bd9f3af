//! The Zenoh side: a session configured from the command line or a Zenoh configuration file.
//!
//! By default a peer with multicast scouting off, so it meets exactly the endpoints it is told
//! (`--listen`, `--connect`) and a test never finds another test's bridge.

use std::path::{Path, PathBuf};

/// How the bridge joins Zenoh.
#[derive(Debug, Clone, Default)]
pub struct LinkOptions {
    /// Endpoints to listen on, as Zenoh spells them (`tcp/0.0.0.0:7447`, `udp/...`).
    pub listen: Vec<String>,
    /// Endpoints to connect to.
    pub connect: Vec<String>,
    /// A Zenoh configuration file (JSON5), read first; the endpoints above are added to it.
    pub config: Option<PathBuf>,
    /// Find other peers by multicast scouting as well.
    pub multicast: bool,
}

/// Why the Zenoh configuration could not be built.
#[derive(Debug, thiserror::Error)]
pub enum LinkError {
    /// The configuration file could not be read or parsed.
    #[error("zenoh configuration {path}: {detail}")]
    ConfigFile {
        /// The file.
        path: PathBuf,
        /// Zenoh's reason.
        detail: String,
    },
    /// An endpoint or setting was refused.
    #[error("{what}: {detail}")]
    Setting {
        /// What was being set, as the command line names it.
        what: String,
        /// Zenoh's reason.
        detail: String,
    },
    /// Neither endpoints, a file, nor multicast: the bridge would meet nobody.
    #[error(
        "the bridge meets nobody: give --listen ENDPOINT, --connect ENDPOINT (tcp/HOST:PORT), \
         --zenoh-config FILE or --multicast"
    )]
    Nowhere,
}

impl LinkOptions {
    /// The Zenoh configuration these options describe.
    pub fn zenoh_config(&self) -> Result<zenoh::Config, LinkError> {
        if self.listen.is_empty()
            && self.connect.is_empty()
            && self.config.is_none()
            && !self.multicast
        {
            return Err(LinkError::Nowhere);
        }
        let mut config = match &self.config {
            Some(path) => from_file(path)?,
            None => zenoh::Config::default(),
        };
        let set = |config: &mut zenoh::Config, key: &str, value: String, what: &str| {
            config
                .insert_json5(key, &value)
                .map_err(|e| LinkError::Setting {
                    what: what.to_string(),
                    detail: e.to_string(),
                })
        };
        if self.config.is_none() {
            set(&mut config, "mode", "\"peer\"".into(), "mode")?;
            set(
                &mut config,
                "scouting/multicast/enabled",
                self.multicast.to_string(),
                "--multicast",
            )?;
        }
        for (flag, key, endpoints) in [
            ("--listen", "listen/endpoints", &self.listen),
            ("--connect", "connect/endpoints", &self.connect),
        ] {
            if endpoints.is_empty() {
                continue;
            }
            for e in endpoints {
                check_endpoint(e).map_err(|detail| LinkError::Setting {
                    what: format!("{flag} {e}"),
                    detail,
                })?;
            }
            let v = serde_json::to_string(endpoints).unwrap_or_default();
            set(&mut config, key, v, flag)?;
        }
        Ok(config)
    }
}

/// The links this build of fleet has: Zenoh would only refuse another when it opens.
const PROTOCOLS: [&str; 2] = ["tcp", "udp"];

/// Whether `e` is an endpoint Zenoh can parse, on a link this build has.
fn check_endpoint(e: &str) -> Result<(), String> {
    let parsed = zenoh::config::EndPoint::try_from(e.to_string()).map_err(|err| err.to_string())?;
    let protocol = parsed.protocol();
    if PROTOCOLS.contains(&protocol.as_str()) {
        Ok(())
    } else {
        Err(format!(
            "no {} link in this build (it has {}); an endpoint is PROTOCOL/HOST:PORT, e.g. \
             tcp/10.0.0.2:7447",
            protocol.as_str(),
            PROTOCOLS.join(" and ")
        ))
    }
}

fn from_file(path: &Path) -> Result<zenoh::Config, LinkError> {
    zenoh::Config::from_file(path).map_err(|e| LinkError::ConfigFile {
        path: path.to_path_buf(),
        detail: e.to_string(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_bridge_told_nothing_is_refused_and_a_bad_endpoint_named() {
        assert!(matches!(
            LinkOptions::default().zenoh_config(),
            Err(LinkError::Nowhere)
        ));
        let ok = LinkOptions {
            listen: vec!["tcp/127.0.0.1:0".into()],
            ..LinkOptions::default()
        };
        assert!(ok.zenoh_config().is_ok());
        let bad = LinkOptions {
            connect: vec!["carrier-pigeon/here".into()],
            ..LinkOptions::default()
        };
        match bad.zenoh_config() {
            Err(LinkError::Setting { what, .. }) => assert!(what.contains("carrier-pigeon")),
            other => panic!("expected the endpoint refused, got {other:?}"),
        }
        let missing = LinkOptions {
            config: Some("/nonexistent/zenoh.json5".into()),
            ..LinkOptions::default()
        };
        match missing.zenoh_config() {
            Err(LinkError::ConfigFile { path, .. }) => {
                assert_eq!(path, PathBuf::from("/nonexistent/zenoh.json5"))
            }
            other => panic!("expected the file named, got {other:?}"),
        }
    }
}
