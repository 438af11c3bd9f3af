//! A run for the Rerun viewer: `fleet export DIR --rerun FILE.rrd`.
//!
//! Everything is logged on one timeline, `sim_time` (the robots' clock, seconds), in the
//! scenario's own metres: in 3D at z = 0 with z up, so that a top-down view shows the map the
//! way `paths.svg` does (Rerun's 2D views put y downwards, as images have it). The entities:
//!
//! - `world/bounds`, `world/obstacles/<id>` (outlines; a moving one at its recorded centre in
//!   every frame), `world/goals/<agent>` (the goal regions), all but the moving obstacles
//!   static;
//! - `cars/<id>`: the footprint outline at every frame, labelled with the agent's number, in the
//!   colour the figures and the replay page give it; `cars/<id>/heading` an arrow along the
//!   heading; `cars/<id>/plan` the committed trajectory from each commit on; `cars/<id>/speed`
//!   the speed in m/s, a scalar series;
//! - `events/<kind>` (e.g. `events/emergency_stop`): each event a point where it happened,
//!   labelled with who and why; `events/collision` the report's collisions; and `log`, every
//!   event as a line of text (warnings and worse for stops, warnings and collisions).
//!
//! Frames are logged at most [`FRAME_HZ`] a second; events and commits never thinned.

use crate::{event_kind, ExportError, Run};
use ::rerun::{
    Arrows3D, Color, LineStrips3D, Points3D, RecordingStream, RecordingStreamBuilder, Scalars,
    TextLog, TextLogLevel, ViewCoordinates,
};
use ipc_types::{EventKind, Trajectory};
use monitor::recording::{EventRecordRaw, Frame, TrajectoryRecord};
use scenarios::geometry::Footprint;
use scenarios::Scenario;
use std::path::Path;

/// The most frames per simulated second written.
pub const FRAME_HZ: f64 = 25.0;

/// The timeline everything is on.
pub const TIMELINE: &str = "sim_time";

/// What was written.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Written {
    /// Frames logged.
    pub frames: usize,
    /// Committed trajectories logged.
    pub plans: usize,
    /// Events logged (the report's collisions among them).
    pub events: usize,
}

/// Writes `run` to the Rerun file `path`.
pub fn write(run: &Run, path: &Path) -> Result<Written, ExportError> {
    let failed = |detail: String| ExportError::Rerun {
        path: path.to_path_buf(),
        detail,
    };
    let scenario = crate::recorded_scenario(run)?;
    let rec = RecordingStreamBuilder::new("fleet")
        .recording_id(run.recording.run_id.clone())
        .save(path)
        .map_err(|e| failed(e.to_string()))?;
    let written = log_run(&rec, run, &scenario).map_err(|e| failed(e.to_string()))?;
    rec.flush_blocking().map_err(|e| failed(e.to_string()))?;
    Ok(written)
}

fn colour(i: usize) -> Color {
    let monitor::plot::Rgba(r, g, b, _) = monitor::plot::series_colour(i);
    Color::from_rgb(r, g, b)
}

/// A closed outline at z = 0.
fn outline(points: &[[f64; 2]]) -> Vec<[f32; 3]> {
    let mut out: Vec<[f32; 3]> = points
        .iter()
        .map(|p| [p[0] as f32, p[1] as f32, 0.0])
        .collect();
    if let Some(&first) = out.first() {
        out.push(first);
    }
    out
}

fn log_run(
    rec: &RecordingStream,
    run: &Run,
    scenario: &Scenario,
) -> Result<Written, ::rerun::RecordingStreamError> {
    let r = &run.recording;
    let log = RunLogger::new(rec.clone(), scenario)?;
    let mut written = Written::default();
    // Frames, at most FRAME_HZ a second (the last always).
    let dt = 1.0 / scenario.timing.control_hz;
    let stride = (1.0 / (FRAME_HZ * dt)).ceil().max(1.0) as usize;
    let last = r.frames.len().saturating_sub(1);
    for (k, f) in r.frames.iter().enumerate() {
        if k % stride == 0 || k == last {
            log.frame(f)?;
            written.frames += 1;
        }
    }
    for t in &r.trajectories {
        log.plan(t)?;
        written.plans += 1;
    }
    for e in &r.events {
        log.event(e)?;
        written.events += 1;
    }
    for c in crate::report_collisions(&run.report) {
        log.collision(c.time, c.at, &c.what)?;
        written.events += 1;
    }
    Ok(written)
}

/// Logs a run's parts as they come (module doc), from a recording or from a live run.
#[derive(Debug)]
pub struct RunLogger {
    rec: RecordingStream,
    /// Agent id, footprint and colour, in the scenario's order.
    agents: Vec<(u32, scenarios::VehicleParams, Color)>,
    moving: Vec<scenarios::Obstacle>,
}

impl RunLogger {
    /// A logger writing to `rec`; logs what does not change (bounds, still obstacles, goal
    /// regions) at once.
    pub fn new(
        rec: RecordingStream,
        scenario: &Scenario,
    ) -> Result<Self, ::rerun::RecordingStreamError> {
        rec.log_static("world", &ViewCoordinates::RIGHT_HAND_Z_UP())?;
        let b = scenario.world.bounds;
        rec.log_static(
            "world/bounds",
            &LineStrips3D::new([outline(&[
                [b.xmin, b.ymin],
                [b.xmax, b.ymin],
                [b.xmax, b.ymax],
                [b.xmin, b.ymax],
            ])])
            .with_colors([Color::from_rgb(0, 0, 0)]),
        )?;
        let grey = Color::from_rgb(110, 110, 110);
        for o in scenario.obstacles.iter().filter(|o| !o.is_moving()) {
            rec.log_static(
                format!("world/obstacles/{}", o.id),
                &LineStrips3D::new([outline(&monitor::plot::obstacle_outline(
                    &o.shape,
                    [0.0, 0.0],
                ))])
                .with_colors([grey]),
            )?;
        }
        for (i, a) in scenario.agents.iter().enumerate() {
            rec.log_static(
                format!("world/goals/{}", a.id),
                &LineStrips3D::new([outline(&monitor::plot::circle_points(
                    [a.goal.x, a.goal.y],
                    a.goal.radius,
                ))])
                .with_colors([colour(i)]),
            )?;
        }
        Ok(Self {
            rec,
            agents: scenario
                .agents
                .iter()
                .enumerate()
                .map(|(i, a)| (a.id, a.vehicle, colour(i)))
                .collect(),
            moving: scenario
                .obstacles
                .iter()
                .filter(|o| o.is_moving())
                .cloned()
                .collect(),
        })
    }

    fn colour_of(&self, agent: u32) -> Option<Color> {
        self.agents.iter().find(|a| a.0 == agent).map(|a| a.2)
    }

    /// One truth frame: every active car and every moving obstacle.
    pub fn frame(&self, f: &Frame) -> Result<(), ::rerun::RecordingStreamError> {
        let rec = &self.rec;
        rec.set_duration_secs(TIMELINE, f.time);
        for &(id, vehicle, colour) in &self.agents {
            let path = format!("cars/{id}");
            let Some(c) = f
                .cars
                .iter()
                .find(|c| c.id == id && c.flags & ipc_types::StateFlags::ACTIVE != 0)
            else {
                continue;
            };
            let [x, y, theta, v, _] = c.state;
            let fp = Footprint::new(&vehicle).at(x, y, theta);
            rec.log(
                path.as_str(),
                &LineStrips3D::new([outline(&fp.corners())])
                    .with_colors([colour])
                    .with_labels([id.to_string()]),
            )?;
            let ahead = vehicle.length.max(1.0);
            rec.log(
                format!("{path}/heading"),
                &Arrows3D::from_vectors([[
                    (ahead * theta.cos()) as f32,
                    (ahead * theta.sin()) as f32,
                    0.0,
                ]])
                .with_origins([[x as f32, y as f32, 0.0]])
                .with_colors([colour]),
            )?;
            rec.log(format!("{path}/speed"), &Scalars::single(v))?;
        }
        for o in &self.moving {
            let Some(now) = f.obstacles.get(o.id as usize) else {
                continue;
            };
            let start = o.center_at(0.0);
            let shift = [now[0] - start[0], now[1] - start[1]];
            rec.log(
                format!("world/obstacles/{}", o.id),
                &LineStrips3D::new([outline(&monitor::plot::obstacle_outline(&o.shape, shift))])
                    .with_colors([Color::from_rgb(139, 69, 19)]),
            )?;
        }
        Ok(())
    }

    /// A committed trajectory, from its commit on (red: an emergency stop's).
    pub fn plan(&self, t: &TrajectoryRecord) -> Result<(), ::rerun::RecordingStreamError> {
        let Some(colour) = self.colour_of(t.agent) else {
            return Ok(());
        };
        self.rec.set_duration_secs(TIMELINE, t.time);
        let strip: Vec<[f32; 3]> = t
            .points
            .iter()
            .map(|p| [p[1] as f32, p[2] as f32, 0.0])
            .collect();
        let colour = if t.flags & Trajectory::EMERGENCY != 0 {
            Color::from_rgb(220, 0, 0)
        } else {
            colour
        };
        self.rec.log(
            format!("cars/{}/plan", t.agent),
            &LineStrips3D::new([strip]).with_colors([colour]),
        )
    }

    /// An agent's event: a point where it happened, and a line of text.
    pub fn event(&self, e: &EventRecordRaw) -> Result<(), ::rerun::RecordingStreamError> {
        let kind = event_kind(e.kind);
        self.rec.set_duration_secs(TIMELINE, e.time);
        let about = if e.other != 0 {
            format!("agent {} ({} agent {}): {}", e.agent, kind, e.other, e.text)
        } else {
            format!("agent {} ({}): {}", e.agent, kind, e.text)
        };
        self.rec.log(
            format!("events/{kind}"),
            &Points3D::new([[e.pose[0] as f32, e.pose[1] as f32, 0.0]])
                .with_labels([about.clone()])
                .with_radii([0.4]),
        )?;
        let serious = matches!(
            EventKind::from_u32(e.kind),
            Some(EventKind::EmergencyStop | EventKind::CollisionWarning)
        );
        let level = if serious {
            TextLogLevel::WARN
        } else {
            TextLogLevel::INFO
        };
        self.rec.log("log", &TextLog::new(about).with_level(level))
    }

    /// A collision the monitor found, at time `time` and place `at`.
    pub fn collision(
        &self,
        time: f64,
        at: [f64; 2],
        what: &str,
    ) -> Result<(), ::rerun::RecordingStreamError> {
        self.rec.set_duration_secs(TIMELINE, time);
        let about = format!("collision: {what}");
        self.rec.log(
            "events/collision",
            &Points3D::new([[at[0] as f32, at[1] as f32, 0.0]])
                .with_labels([about.clone()])
                .with_radii([0.5])
                .with_colors([Color::from_rgb(0, 0, 0)]),
        )?;
        self.rec
            .log("log", &TextLog::new(about).with_level(TextLogLevel::ERROR))
    }
}

/// How long the end of a live run waits for the viewer to take what is still queued.
const LIVE_FLUSH: std::time::Duration = std::time::Duration::from_secs(3);

/// A live run streamed to a Rerun viewer the user started (`fleet run ... --rerun`): the
/// monitor shows it the recording as it grows ([`monitor::run::Watcher`]) and it logs what is
/// new, frames at most [`FRAME_HZ`] a second.
#[derive(Debug)]
pub struct LiveStream {
    log: RunLogger,
    url: String,
    /// How many frames, trajectories and events of the recording were looked at.
    seen: [usize; 3],
    /// The earliest time the next frame is logged at.
    next_frame: f64,
    /// A logging error was reported (once is enough).
    failed: bool,
}

impl LiveStream {
    /// Connects to the viewer at `url` (e.g. `rerun+http://127.0.0.1:9876/proxy`) for run
    /// `run_id` of `scenario`. The connection is made in the background: a viewer that is not
    /// there yet gets the run when it comes, and one that never does is said at the end.
    pub fn connect(url: &str, scenario: &Scenario, run_id: &str) -> Result<Self, ExportError> {
        let failed = |detail: String| ExportError::Rerun {
            path: url.into(),
            detail,
        };
        let rec = RecordingStreamBuilder::new("fleet")
            .recording_id(run_id.to_string())
            .connect_grpc_opts(url.to_string())
            .map_err(|e| failed(e.to_string()))?;
        let log = RunLogger::new(rec, scenario).map_err(|e| failed(e.to_string()))?;
        Ok(Self {
            log,
            url: url.to_string(),
            seen: [0; 3],
            next_frame: f64::NEG_INFINITY,
            failed: false,
        })
    }

    fn note(&mut self, r: Result<(), ::rerun::RecordingStreamError>) {
        if let Err(e) = r {
            if !self.failed {
                tracing::warn!("rerun: {e} (the run goes on)");
                self.failed = true;
            }
        }
    }
}

impl monitor::run::Watcher for LiveStream {
    fn catch_up(&mut self, r: &monitor::recording::Recording) {
        let [frames, plans, events] = self.seen;
        for f in r.frames.get(frames..).unwrap_or_default() {
            if f.time + 1e-9 >= self.next_frame {
                self.next_frame = f.time + 1.0 / FRAME_HZ;
                let done = self.log.frame(f);
                self.note(done);
            }
        }
        for t in r.trajectories.get(plans..).unwrap_or_default() {
            let done = self.log.plan(t);
            self.note(done);
        }
        for e in r.events.get(events..).unwrap_or_default() {
            let done = self.log.event(e);
            self.note(done);
        }
        self.seen = [r.frames.len(), r.trajectories.len(), r.events.len()];
    }

    fn finish(&mut self, r: &monitor::recording::Recording) {
        self.catch_up(r);
        if let Err(e) = self.log.rec.flush_with_timeout(LIVE_FLUSH) {
            tracing::warn!(
                "rerun: the viewer at {} did not take the whole run within {LIVE_FLUSH:?} (is \
                 it running?): {e}",
                self.url
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ::rerun::external::re_log_encoding::DecoderApp;
    use ::rerun::log::{Chunk, LogMsg};
    use std::collections::BTreeMap;

    /// Rows per entity path in an `.rrd` file, and the timelines its chunks carry.
    fn read_back(path: &Path) -> (BTreeMap<String, usize>, Vec<String>) {
        let file = std::fs::File::open(path).expect("the file was written");
        let mut rows = BTreeMap::new();
        let mut timelines = Vec::new();
        for msg in DecoderApp::decode_lazy(std::io::BufReader::new(file)) {
            let msg = msg.expect("a valid message");
            if let LogMsg::ArrowMsg(_, arrow) = msg {
                let chunk = Chunk::from_arrow_msg(&arrow).expect("a valid chunk");
                *rows.entry(chunk.entity_path().to_string()).or_insert(0) += chunk.num_rows();
                for name in chunk.timelines().keys() {
                    let name = name.to_string();
                    if !timelines.contains(&name) {
                        timelines.push(name);
                    }
                }
            }
        }
        (rows, timelines)
    }

    #[test]
    fn a_run_reads_back_as_one_entity_per_car_obstacle_and_event_kind_on_sim_time() {
        let mut run = crate::replay::tests::run(3.0);
        for f in &mut run.recording.frames {
            for c in &mut f.cars {
                c.flags = ipc_types::StateFlags::ACTIVE;
            }
        }
        let dir = std::env::temp_dir().join(format!("fleet-rerun-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        let path = dir.join("run.rrd");
        let written = write(&run, &path).expect("written");
        let frames = run.recording.frames.len();
        assert_eq!(written.frames, frames, "25 Hz: every frame");
        assert_eq!(written.plans, run.recording.trajectories.len());
        assert_eq!(written.events, 2, "the stop and the report's collision");
        let (rows, timelines) = read_back(&path);
        assert!(timelines.contains(&TIMELINE.to_string()), "{timelines:?}");
        for car in ["/cars/1", "/cars/2"] {
            assert_eq!(rows.get(car), Some(&frames), "{car}: {rows:?}");
            assert_eq!(rows.get(&format!("{car}/speed")), Some(&frames));
        }
        let plans_of_1 = run.recording.trajectories.iter().filter(|t| t.agent == 1);
        assert_eq!(rows.get("/cars/1/plan"), Some(&plans_of_1.count()));
        // The moving obstacle in every frame, the still one once.
        assert_eq!(rows.get("/world/obstacles/1"), Some(&frames));
        assert_eq!(rows.get("/world/obstacles/0"), Some(&1));
        assert_eq!(rows.get("/events/emergency_stop"), Some(&1));
        assert_eq!(rows.get("/events/collision"), Some(&1));
        assert_eq!(rows.get("/log"), Some(&2));
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn a_live_run_streams_to_the_viewer_address_it_was_given() {
        use monitor::run::Watcher;
        // A listener where a viewer would be: what arrives must open an HTTP/2 (gRPC)
        // connection, the way Rerun's SDK talks to its viewer.
        let listener = std::net::TcpListener::bind("127.0.0.1:0").expect("a free port");
        let port = listener.local_addr().expect("bound").port();
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            use std::io::Read;
            if let Ok((mut conn, _)) = listener.accept() {
                let mut preface = [0u8; 24];
                let got = conn.read_exact(&mut preface).map(|()| preface.to_vec());
                let _ = tx.send(got);
            }
        });
        let run = crate::replay::tests::run(1.0);
        let scenario = crate::recorded_scenario(&run).expect("its scenario");
        let url = format!("rerun+http://127.0.0.1:{port}/proxy");
        let mut live = LiveStream::connect(&url, &scenario, "live-test").expect("connects");
        live.catch_up(&run.recording);
        assert_eq!(
            live.seen,
            [
                run.recording.frames.len(),
                run.recording.trajectories.len(),
                run.recording.events.len()
            ]
        );
        live.finish(&run.recording);
        let got = rx
            .recv_timeout(std::time::Duration::from_secs(30))
            .expect("the stream connected")
            .expect("it sent its first bytes");
        assert_eq!(&got, b"PRI * HTTP/2.0\r\n\r\nSM\r\n\r\n");
    }

    #[test]
    fn an_unwritable_file_is_an_error_naming_it() {
        let run = crate::replay::tests::run(0.2);
        let path = Path::new("/nonexistent-fleet-dir/run.rrd");
        let e = write(&run, path).expect_err("no such folder");
        assert!(
            e.to_string().contains("/nonexistent-fleet-dir/run.rrd"),
            "{e}"
        );
    }
}
