//! A finished run in the formats other tools read.
//!
//! A run directory holds `recording.bin` (every truth frame, committed trajectory, command and
//! event, see [`monitor::recording`]) and `report.json` (the monitor's figures). Only Rust code
//! reads the first; [`csv`] writes both as plain tables for notebooks and spreadsheets,
//! [`replay`] as a page that plays the run in a browser, and (with the `rerun` feature)
//! `rerun` as a file for the Rerun viewer.

pub mod csv;
pub mod replay;
#[cfg(feature = "rerun")]
pub mod rerun;

use std::path::{Path, PathBuf};

/// Why a run could not be exported.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// The directory is not a run directory.
    #[error("{0}: not a run directory (it does not exist or is not a directory)")]
    NotARun(PathBuf),
    /// Its recording is missing or unreadable.
    #[error(transparent)]
    Recording(#[from] monitor::recording::RecordingError),
    /// Its report is missing or not the monitor's.
    #[error("{path}: {detail}")]
    Report {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        detail: String,
    },
    /// The Rerun file could not be written.
    #[error("{path}: {detail}")]
    Rerun {
        /// The file.
        path: PathBuf,
        /// Why.
        detail: String,
    },
    /// A file could not be written.
    #[error("{path}: {source}")]
    Write {
        /// The file or folder.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
}

/// An event's kind by the name the report uses, or `unknown N` for a number this build does
/// not know (a recording from a newer fleet).
pub(crate) fn event_kind(kind: u32) -> String {
    ipc_types::EventKind::from_u32(kind)
        .map_or_else(|| format!("unknown {kind}"), |k| k.name().to_string())
}

/// The scenario a recording carries (its own copy, as the run loaded it).
pub(crate) fn recorded_scenario(run: &Run) -> Result<scenarios::Scenario, ExportError> {
    scenarios::load_str(&run.recording.scenario, "recording.bin (its scenario)").map_err(|e| {
        ExportError::Report {
            path: "recording.bin".into(),
            detail: format!("its scenario does not load: {e}"),
        }
    })
}

/// A collision the monitor's report lists.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct ReportCollision {
    /// When, s.
    pub time: f64,
    /// The agent that collided.
    pub agent: u32,
    /// The other agent, 0 when it hit an obstacle or the bounds.
    pub other_agent: u32,
    /// Where, m.
    pub at: [f64; 2],
    /// What it touched, in words ("collides with obstacle 3").
    pub what: String,
}

/// The report's collisions (`{time, agent, other: {kind, id}, x, y}`); an entry missing a
/// field is left out.
pub(crate) fn report_collisions(report: &serde_json::Value) -> Vec<ReportCollision> {
    let one = |c: &serde_json::Value| {
        let other = &c["other"];
        let id = other["id"].as_u64().unwrap_or(0) as u32;
        let with = match other["kind"].as_str()? {
            "agent" => format!("agent {id}"),
            "obstacle" => format!("obstacle {id}"),
            _ => "the world's bounds".to_string(),
        };
        Some(ReportCollision {
            time: c["time"].as_f64()?,
            agent: c["agent"].as_u64()? as u32,
            other_agent: if other["kind"] == "agent" { id } else { 0 },
            at: [c["x"].as_f64()?, c["y"].as_f64()?],
            what: format!("collides with {with}"),
        })
    };
    report["collisions"]
        .as_array()
        .into_iter()
        .flatten()
        .filter_map(one)
        .collect()
}

/// A run directory's recording and report, read for export.
#[derive(Debug, Clone)]
pub struct Run {
    /// `recording.bin`.
    pub recording: monitor::recording::Recording,
    /// `report.json`.
    pub report: serde_json::Value,
}

impl Run {
    /// Reads `dir/recording.bin` and `dir/report.json`.
    pub fn read(dir: &Path) -> Result<Self, ExportError> {
        if !dir.is_dir() {
            return Err(ExportError::NotARun(dir.to_path_buf()));
        }
        let recording = monitor::recording::Recording::read(&dir.join("recording.bin"))?;
        let path = dir.join("report.json");
        let report = std::fs::read_to_string(&path)
            .map_err(|e| e.to_string())
            .and_then(|text| {
                serde_json::from_str::<serde_json::Value>(&text).map_err(|e| e.to_string())
            })
            .and_then(|v| match v.get("summary") {
                Some(s) if s.is_object() => Ok(v),
                _ => Err("no `summary` object: not a fleet report".to_string()),
            })
            .map_err(|detail| ExportError::Report {
                path: path.clone(),
                detail,
            })?;
        Ok(Self { recording, report })
    }
}
