//! `recording.bin`: what crossed the bus during a run, enough to redraw and analyse it.
//!
//! It holds the scenario text, every truth frame (every control tick; with `--source states`,
//! a frame of the robots' states brought to each common tick instead, see [`crate::align`]),
//! every committed
//! trajectory, every command and every agent event, each with its tick and simulated time.
//! Perception is not stored: it is a function of the scenario and the truth. The file is one
//! [`Recording`] encoded with bincode 2 (standard configuration, serde); [`Recording::read`] and
//! [`Recording::write`] are the only ways in and out, and `version` says which layout it is.

use ipc_types::{AgentEvent, Command, RobotState, Trajectory, Truth};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The layout version written by this build.
pub const RECORDING_VERSION: u32 = 1;

/// One car in a frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CarRecord {
    /// Robot id.
    pub id: u32,
    /// `ipc_types::StateFlags` bits.
    pub flags: u32,
    /// Rear-axle x, y (m), heading (rad), speed (m/s), steering angle (rad).
    pub state: [f64; 5],
}

/// The truth at one tick.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Frame {
    /// Tick.
    pub tick: u64,
    /// Simulated time, s.
    pub time: f64,
    /// The cars.
    pub cars: Vec<CarRecord>,
    /// Obstacle centres by id, m.
    pub obstacles: Vec<[f64; 2]>,
}

/// One committed trajectory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrajectoryRecord {
    /// Tick of the commit.
    pub tick: u64,
    /// Time of the commit, s.
    pub time: f64,
    /// Robot id.
    pub agent: u32,
    /// `Trajectory` flag bits.
    pub flags: u32,
    /// Points: t, x, y, theta, v.
    pub points: Vec<[f64; 5]>,
}

/// One command.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CommandRecord {
    /// Tick it answers.
    pub tick: u64,
    /// Its time, s.
    pub time: f64,
    /// Robot id.
    pub robot: u32,
    /// Flag bits.
    pub flags: u32,
    /// Steering command, rad.
    pub steer: f64,
    /// Throttle u.
    pub throttle: f64,
    /// Reference speed, m/s.
    pub v_ref: f64,
}

/// One agent event, with the fields of `ipc_types::AgentEvent`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EventRecordRaw {
    /// Tick.
    pub tick: u64,
    /// Time, s.
    pub time: f64,
    /// Who.
    pub agent: u32,
    /// `EventKind` number.
    pub kind: u32,
    /// The other agent, 0 for none.
    pub other: u32,
    /// Kind-specific code.
    pub reason: u32,
    /// x, y, theta, v.
    pub pose: [f64; 4],
    /// value, value2, value3.
    pub values: [f64; 3],
    /// The text.
    pub text: String,
}

/// A whole run.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Recording {
    /// [`RECORDING_VERSION`].
    pub version: u32,
    /// The run id.
    pub run_id: String,
    /// `lockstep` or `realtime`.
    pub clock: String,
    /// The scenario's TOML text.
    pub scenario: String,
    /// Every truth frame.
    pub frames: Vec<Frame>,
    /// Every committed trajectory.
    pub trajectories: Vec<TrajectoryRecord>,
    /// Every command.
    pub commands: Vec<CommandRecord>,
    /// Every event.
    pub events: Vec<EventRecordRaw>,
}

/// Why a recording could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    /// File system.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// Not a recording of this layout.
    #[error("{path}: not a fleet recording: {detail}")]
    Format {
        /// The file.
        path: String,
        /// Why.
        detail: String,
    },
}

/// What a failed decode says, in words (bincode's own text for a short file is its debug form).
fn decode_detail(e: &bincode::error::DecodeError) -> String {
    match e {
        bincode::error::DecodeError::UnexpectedEnd { additional } => {
            format!("the file ends early ({additional} more bytes expected): truncated, or not a recording")
        }
        other => other.to_string(),
    }
}

impl Recording {
    /// An empty recording of a run.
    pub fn new(run_id: &str, clock: &str, scenario: &str) -> Self {
        Self {
            version: RECORDING_VERSION,
            run_id: run_id.to_string(),
            clock: clock.to_string(),
            scenario: scenario.to_string(),
            ..Self::default()
        }
    }

    /// Adds a truth frame.
    pub fn push_truth(&mut self, t: &Truth) {
        self.frames.push(Frame {
            tick: t.header.tick,
            time: t.header.sim_time,
            cars: t
                .valid_cars()
                .iter()
                .map(|c| CarRecord {
                    id: c.id,
                    flags: c.flags,
                    state: [c.x, c.y, c.theta, c.v, c.delta],
                })
                .collect(),
            obstacles: t.valid_obstacles().to_vec(),
        });
    }

    /// Adds a frame made of robot states (`--source states`: there is no truth): each robot's
    /// state at the frame's time, no obstacles (the monitor does not see what a real robot
    /// senses).
    pub fn push_states<'a>(
        &mut self,
        tick: u64,
        time: f64,
        states: impl IntoIterator<Item = &'a RobotState>,
    ) {
        self.frames.push(Frame {
            tick,
            time,
            cars: states
                .into_iter()
                .map(|s| CarRecord {
                    id: s.id,
                    flags: s.flags,
                    state: [s.x, s.y, s.theta, s.v, s.delta],
                })
                .collect(),
            obstacles: Vec::new(),
        });
    }

    /// Adds a trajectory.
    pub fn push_trajectory(&mut self, t: &Trajectory) {
        self.trajectories.push(TrajectoryRecord {
            tick: t.header.tick,
            time: t.header.sim_time,
            agent: t.agent,
            flags: t.flags,
            points: t
                .valid_points()
                .iter()
                .map(|p| [p.t, p.x, p.y, p.theta, p.v])
                .collect(),
        });
    }

    /// Adds a command.
    pub fn push_command(&mut self, c: &Command) {
        self.commands.push(CommandRecord {
            tick: c.header.tick,
            time: c.header.sim_time,
            robot: c.robot,
            flags: c.flags,
            steer: c.steer,
            throttle: c.throttle,
            v_ref: c.v_ref,
        });
    }

    /// Adds an event.
    pub fn push_event(&mut self, e: &AgentEvent) {
        self.events.push(EventRecordRaw {
            tick: e.header.tick,
            time: e.header.sim_time,
            agent: e.agent,
            kind: e.kind,
            other: e.other,
            reason: e.reason,
            pose: [e.x, e.y, e.theta, e.v],
            values: [e.value, e.value2, e.value3],
            text: e.text(),
        });
    }

    /// Sorts the streams that arrive from several processes into simulated order, so identical
    /// runs give identical files.
    pub fn normalise(&mut self) {
        self.trajectories.sort_by_key(|t| (t.tick, t.agent));
        self.commands.sort_by_key(|c| (c.tick, c.robot, c.flags));
        self.events.sort_by_key(|e| (e.tick, e.agent, e.kind));
    }

    /// Writes the recording to `path`.
    pub fn write(&self, path: &Path) -> Result<(), RecordingError> {
        let bytes =
            bincode::serde::encode_to_vec(self, bincode::config::standard()).map_err(|e| {
                RecordingError::Format {
                    path: path.display().to_string(),
                    detail: e.to_string(),
                }
            })?;
        std::fs::write(path, bytes).map_err(|source| RecordingError::Io {
            path: path.display().to_string(),
            source,
        })
    }

    /// Reads a recording from `path`.
    pub fn read(path: &Path) -> Result<Self, RecordingError> {
        let bytes = std::fs::read(path).map_err(|source| RecordingError::Io {
            path: path.display().to_string(),
            source,
        })?;
        let (rec, _): (Recording, usize) =
            bincode::serde::decode_from_slice(&bytes, bincode::config::standard()).map_err(
                |e| RecordingError::Format {
                    path: path.display().to_string(),
                    detail: decode_detail(&e),
                },
            )?;
        if rec.version != RECORDING_VERSION {
            return Err(RecordingError::Format {
                path: path.display().to_string(),
                detail: format!(
                    "layout version {}, this build reads {RECORDING_VERSION}",
                    rec.version
                ),
            });
        }
        Ok(rec)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ipc_types::{TrajectoryPoint, TruthCar};

    #[test]
    fn a_recording_round_trips_through_its_file() {
        let mut rec = Recording::new("r", "lockstep", "name = \"x\"");
        let mut truth = Truth {
            n_cars: 1,
            ..Truth::default()
        };
        truth.cars[0] = TruthCar {
            id: 1,
            x: 2.0,
            ..TruthCar::default()
        };
        rec.push_truth(&truth);
        let mut traj = Trajectory {
            agent: 1,
            ..Trajectory::default()
        };
        traj.set_points(&[TrajectoryPoint {
            t: 0.5,
            x: 1.0,
            ..TrajectoryPoint::default()
        }]);
        rec.push_trajectory(&traj);
        rec.push_command(&Command {
            robot: 1,
            v_ref: 2.0,
            ..Command::default()
        });
        let dir = std::env::temp_dir().join(format!("fleet-rec-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("recording.bin");
        rec.write(&path).unwrap();
        let back = Recording::read(&path).unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
        assert_eq!(back, rec);
    }

    #[test]
    fn a_file_that_is_not_a_recording_is_refused_with_its_name() {
        let dir = std::env::temp_dir().join(format!("fleet-rec-bad-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("junk.bin");
        std::fs::write(&path, b"\xff\xff\xff").unwrap();
        let err = Recording::read(&path).unwrap_err().to_string();
        std::fs::remove_dir_all(&dir).unwrap();
        assert!(err.contains("junk.bin"), "{err}");
    }

    #[test]
    fn a_truncated_recording_is_refused_in_words() {
        let dir = std::env::temp_dir().join(format!("fleet-rec-short-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("short.bin");
        Recording::new("short", "lockstep", "one_route")
            .write(&path)
            .unwrap();
        let bytes = std::fs::read(&path).unwrap();
        std::fs::write(&path, &bytes[..bytes.len() / 2]).unwrap();
        let err = Recording::read(&path).unwrap_err().to_string();
        std::fs::remove_dir_all(&dir).unwrap();
        assert!(
            err.contains("short.bin") && err.contains("ends early"),
            "{err}"
        );
        assert!(!err.contains("UnexpectedEnd"), "{err}");
    }
}
