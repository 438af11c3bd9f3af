//! `fleet export DIR --csv OUTDIR`: a run as CSV tables, one file per stream, each with a
//! header row whose column names carry their units (`time_s`, `x_m`, `theta_rad`, `v_mps`).
//!
//! - `states.csv`: every car at every recorded tick (the truth, or with `--source states` the
//!   robots' states brought to each tick): rear-axle pose, speed, steering angle, state flags.
//! - `obstacles.csv`: the obstacles' centres by id (ids from 0, in the scenario's order); an
//!   obstacle that moves has a row at every tick, one that never moves a row at the first.
//! - `commands.csv`: every command, with the tick it answers.
//! - `trajectories.csv`: every committed trajectory, one row per point, with the tick and time
//!   it was committed at.
//! - `events.csv`: every agent event, its kind by name, the pose it happened at and its text.
//! - `summary.csv`: the report's summary, one row; `agents.csv`: the report's figures per
//!   agent, one row each (nested figures as `planning.cycles`).
//!
//! Numbers are written as Rust prints them (shortest round-trip form), so a value read back is
//! the recorded one bit for bit.

use crate::{ExportError, Run};
use serde_json::Value;
use std::path::{Path, PathBuf};

/// The files [`write`] makes, in the order it makes them.
pub const FILES: [&str; 7] = [
    "states.csv",
    "obstacles.csv",
    "commands.csv",
    "trajectories.csv",
    "events.csv",
    "summary.csv",
    "agents.csv",
];

/// Writes the tables of `run` into `out` (made if missing) and returns their paths.
pub fn write(run: &Run, out: &Path) -> Result<Vec<PathBuf>, ExportError> {
    std::fs::create_dir_all(out).map_err(|source| ExportError::Write {
        path: out.to_path_buf(),
        source,
    })?;
    let r = &run.recording;
    let mut written = Vec::with_capacity(FILES.len());
    let mut table = |name: &str, header: &[&str], rows: &mut dyn Iterator<Item = Vec<String>>| {
        let path = out.join(name);
        write_table(&path, header, rows)?;
        written.push(path);
        Ok::<_, ExportError>(())
    };

    table(
        "states.csv",
        &[
            "tick",
            "time_s",
            "agent",
            "x_m",
            "y_m",
            "theta_rad",
            "v_mps",
            "delta_rad",
            "flags",
        ],
        &mut r.frames.iter().flat_map(|f| {
            f.cars.iter().map(move |c| {
                let [x, y, theta, v, delta] = c.state;
                vec![
                    f.tick.to_string(),
                    num(f.time),
                    c.id.to_string(),
                    num(x),
                    num(y),
                    num(theta),
                    num(v),
                    num(delta),
                    c.flags.to_string(),
                ]
            })
        }),
    )?;

    let moving = moving_obstacles(r);
    table(
        "obstacles.csv",
        &["tick", "time_s", "obstacle", "x_m", "y_m", "moving"],
        &mut r.frames.iter().enumerate().flat_map(|(k, f)| {
            let moving = &moving;
            f.obstacles
                .iter()
                .enumerate()
                .filter(move |(id, _)| k == 0 || moving.get(*id).copied().unwrap_or(false))
                .map(move |(id, c)| {
                    vec![
                        f.tick.to_string(),
                        num(f.time),
                        id.to_string(),
                        num(c[0]),
                        num(c[1]),
                        u8::from(moving.get(id).copied().unwrap_or(false)).to_string(),
                    ]
                })
        }),
    )?;

    table(
        "commands.csv",
        &[
            "tick",
            "time_s",
            "agent",
            "steer_rad",
            "throttle",
            "v_ref_mps",
            "flags",
        ],
        &mut r.commands.iter().map(|c| {
            vec![
                c.tick.to_string(),
                num(c.time),
                c.robot.to_string(),
                num(c.steer),
                num(c.throttle),
                num(c.v_ref),
                c.flags.to_string(),
            ]
        }),
    )?;

    table(
        "trajectories.csv",
        &[
            "tick",
            "time_s",
            "agent",
            "flags",
            "point",
            "t_s",
            "x_m",
            "y_m",
            "theta_rad",
            "v_mps",
        ],
        &mut r.trajectories.iter().flat_map(|t| {
            t.points.iter().enumerate().map(move |(i, p)| {
                vec![
                    t.tick.to_string(),
                    num(t.time),
                    t.agent.to_string(),
                    t.flags.to_string(),
                    i.to_string(),
                    num(p[0]),
                    num(p[1]),
                    num(p[2]),
                    num(p[3]),
                    num(p[4]),
                ]
            })
        }),
    )?;

    table(
        "events.csv",
        &[
            "tick",
            "time_s",
            "agent",
            "kind",
            "other",
            "reason",
            "x_m",
            "y_m",
            "theta_rad",
            "v_mps",
            "value",
            "value2",
            "value3",
            "text",
        ],
        &mut r.events.iter().map(|e| {
            let kind = crate::event_kind(e.kind);
            let [x, y, theta, v] = e.pose;
            let [a, b, c] = e.values;
            vec![
                e.tick.to_string(),
                num(e.time),
                e.agent.to_string(),
                kind,
                e.other.to_string(),
                e.reason.to_string(),
                num(x),
                num(y),
                num(theta),
                num(v),
                num(a),
                num(b),
                num(c),
                e.text.clone(),
            ]
        }),
    )?;

    let summary = flatten(&run.report["summary"]);
    let header: Vec<&str> = summary.iter().map(|(k, _)| k.as_str()).collect();
    table(
        "summary.csv",
        &header,
        &mut std::iter::once(summary.iter().map(|(_, v)| v.clone()).collect()),
    )?;

    let agents: Vec<Vec<(String, String)>> = run.report["agents"]
        .as_array()
        .map(|a| a.iter().map(flatten).collect())
        .unwrap_or_default();
    // Every key any agent has, in first-seen order: a route follower has no `planning`.
    let mut columns: Vec<String> = Vec::new();
    for (k, _) in agents.iter().flatten() {
        if !columns.contains(k) {
            columns.push(k.clone());
        }
    }
    let header: Vec<&str> = columns.iter().map(String::as_str).collect();
    table(
        "agents.csv",
        &header,
        &mut agents.iter().map(|a| {
            columns
                .iter()
                .map(|c| {
                    a.iter()
                        .find(|(k, _)| k == c)
                        .map(|(_, v)| v.clone())
                        .unwrap_or_default()
                })
                .collect()
        }),
    )?;
    Ok(written)
}

fn write_table(
    path: &Path,
    header: &[&str],
    rows: &mut dyn Iterator<Item = Vec<String>>,
) -> Result<(), ExportError> {
    let fail = |e: ::csv::Error| ExportError::Write {
        path: path.to_path_buf(),
        source: std::io::Error::other(e),
    };
    let mut w = ::csv::Writer::from_path(path).map_err(fail)?;
    w.write_record(header).map_err(fail)?;
    for row in rows {
        w.write_record(&row).map_err(fail)?;
    }
    w.flush().map_err(|source| ExportError::Write {
        path: path.to_path_buf(),
        source,
    })
}

/// A number as Rust prints it: the shortest text that reads back as the same `f64`.
fn num(v: f64) -> String {
    v.to_string()
}

/// Which obstacle ids change their centre at some tick.
fn moving_obstacles(r: &monitor::recording::Recording) -> Vec<bool> {
    let Some(first) = r.frames.first() else {
        return Vec::new();
    };
    let mut moving = vec![false; first.obstacles.len()];
    for f in &r.frames[1..] {
        for (id, c) in f.obstacles.iter().enumerate() {
            if let (Some(m), Some(c0)) = (moving.get_mut(id), first.obstacles.get(id)) {
                *m |= c != c0;
            }
        }
    }
    moving
}

/// The unit suffix of a report figure that has one.
fn unit(key: &str) -> &'static str {
    match key {
        "makespan" | "sum_of_travel_times" | "time_to_goal" | "longest_stuck" | "time" => "_s",
        "final_goal_distance" | "max_tracking_error" | "path_length" | "distance" => "_m",
        _ => "",
    }
}

/// A report object's figures as (column, cell): nested objects as `outer.inner`, the final
/// pose as its three parts, other arrays as JSON text, `null` as an empty cell.
fn flatten(v: &Value) -> Vec<(String, String)> {
    let mut out = Vec::new();
    flatten_into("", v, &mut out);
    out
}

fn flatten_into(prefix: &str, v: &Value, out: &mut Vec<(String, String)>) {
    let Some(map) = v.as_object() else {
        return;
    };
    for (k, v) in map {
        let name = format!("{prefix}{k}");
        match v {
            Value::Object(_) => flatten_into(&format!("{name}."), v, out),
            Value::Array(a) if k == "final_pose" && a.len() == 3 => {
                for (part, x) in ["final_x_m", "final_y_m", "final_theta_rad"].iter().zip(a) {
                    out.push((format!("{prefix}{part}"), cell(x)));
                }
            }
            _ => out.push((format!("{name}{}", unit(k)), cell(v))),
        }
    }
}

fn cell(v: &Value) -> String {
    match v {
        Value::Null => String::new(),
        Value::String(s) => s.clone(),
        // Integers as written; floats in the shortest round-trip form, as the tables' own.
        Value::Number(n) if n.is_f64() => n.as_f64().map_or_else(|| n.to_string(), num),
        Value::Number(n) => n.to_string(),
        other => other.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ipc_types::EventKind;
    use monitor::recording::{
        CarRecord, CommandRecord, EventRecordRaw, Frame, Recording, TrajectoryRecord,
    };

    fn run() -> Run {
        let mut recording = Recording::new("csv-test", "lockstep", "name = \"t\"");
        for (tick, x) in [(0u64, 0.0), (1, 0.1)] {
            recording.frames.push(Frame {
                tick,
                time: tick as f64 * 0.04,
                cars: vec![
                    CarRecord {
                        id: 1,
                        flags: 0,
                        state: [x, 2.0, 0.5, 1.25, -0.1],
                    },
                    CarRecord {
                        id: 2,
                        flags: 1,
                        state: [5.0, 5.0, 0.0, 0.0, 0.0],
                    },
                ],
                // Obstacle 0 stands still, obstacle 1 moves.
                obstacles: vec![[3.0, 3.0], [1.0 + x, 0.0]],
            });
        }
        recording.commands.push(CommandRecord {
            tick: 0,
            time: 0.0,
            robot: 1,
            flags: 0,
            steer: 0.2,
            throttle: 30.0,
            v_ref: 2.0,
        });
        recording.trajectories.push(TrajectoryRecord {
            tick: 0,
            time: 0.0,
            agent: 1,
            flags: 0,
            points: vec![[0.0, 0.0, 2.0, 0.5, 1.25], [0.1, 0.125, 2.0, 0.5, 1.3]],
        });
        recording.events.push(EventRecordRaw {
            tick: 1,
            time: 0.04,
            agent: 1,
            kind: EventKind::Yield as u32,
            other: 2,
            reason: 0,
            pose: [0.1, 2.0, 0.5, 1.25],
            values: [1.5, 0.0, 0.0],
            text: "gives way to agent 2, \"then\" passes".to_string(),
        });
        let report = serde_json::json!({
            "summary": {"agents": 2, "makespan": 12.5, "success": true},
            "agents": [
                {"id": 1, "final_pose": [1.0, 2.0, 0.5], "path_length": 10.0,
                 "planning": {"cycles": 3}, "time_to_goal": null},
                {"id": 2, "final_pose": [5.0, 5.0, 0.0], "path_length": 0.0, "mode": "route"}
            ]
        });
        Run { recording, report }
    }

    fn read(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
        let mut r = ::csv::Reader::from_path(path).expect("readable");
        let header = r
            .headers()
            .expect("a header")
            .iter()
            .map(String::from)
            .collect();
        let rows = r
            .records()
            .map(|row| row.expect("a row").iter().map(String::from).collect())
            .collect();
        (header, rows)
    }

    fn out(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("fleet-export-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        dir
    }

    #[test]
    fn every_stream_becomes_a_table_with_units_in_its_header() {
        let dir = out("tables");
        let files = write(&run(), &dir).expect("written");
        assert_eq!(files.len(), FILES.len());

        let (header, rows) = read(&dir.join("states.csv"));
        assert_eq!(header[..5], ["tick", "time_s", "agent", "x_m", "y_m"]);
        assert_eq!(rows.len(), 4, "two cars at two ticks");
        assert_eq!(rows[2][..4], ["1", "0.04", "1", "0.1"]);
        assert_eq!(rows[0][6], "1.25");

        let (_, rows) = read(&dir.join("obstacles.csv"));
        let ids: Vec<(&str, &str)> = rows
            .iter()
            .map(|r| (r[0].as_str(), r[2].as_str()))
            .collect();
        assert_eq!(
            ids,
            [("0", "0"), ("0", "1"), ("1", "1")],
            "the still one once"
        );
        assert_eq!(rows[0][5], "0");
        assert_eq!(rows[2][3], "1.1");

        let (header, rows) = read(&dir.join("trajectories.csv"));
        assert_eq!(header[4..6], ["point", "t_s"]);
        assert_eq!(rows.len(), 2, "one row per point");
        assert_eq!(rows[1][4..7], ["1", "0.1", "0.125"]);

        let (_, rows) = read(&dir.join("commands.csv"));
        assert_eq!(rows, [["0", "0", "1", "0.2", "30", "2", "0"]]);

        let (header, rows) = read(&dir.join("events.csv"));
        assert_eq!(header.last().map(String::as_str), Some("text"));
        assert_eq!(rows[0][3], "yield");
        // Commas and quotes in the text survive the round trip.
        assert_eq!(rows[0][13], "gives way to agent 2, \"then\" passes");

        let (header, rows) = read(&dir.join("summary.csv"));
        assert_eq!(header, ["agents", "makespan_s", "success"]);
        assert_eq!(rows, [["2", "12.5", "true"]]);

        let (header, rows) = read(&dir.join("agents.csv"));
        assert_eq!(
            header,
            [
                "final_x_m",
                "final_y_m",
                "final_theta_rad",
                "id",
                "path_length_m",
                "planning.cycles",
                "time_to_goal_s",
                "mode"
            ]
        );
        assert_eq!(rows[0][5..7], ["3", ""]);
        assert_eq!(rows[1][5..], ["", "", "route"]);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_number_reads_back_as_the_recorded_value() {
        for v in [0.1 + 0.2, -1e-300, 12345.678901234567, f64::MIN_POSITIVE] {
            assert_eq!(num(v).parse::<f64>().expect("a number"), v);
        }
    }

    #[test]
    fn a_folder_that_cannot_be_made_is_named_in_the_error() {
        let dir = out("blocked");
        std::fs::write(&dir, "a file where the folder should go").expect("writes");
        let e = write(&run(), &dir.join("tables")).expect_err("not a folder");
        assert!(e.to_string().contains(&dir.display().to_string()), "{e}");
        let _ = std::fs::remove_file(&dir);
    }

    #[test]
    fn a_directory_without_a_run_is_refused_with_its_name() {
        let dir = out("empty");
        let e = Run::read(&dir).expect_err("no such directory");
        assert!(e.to_string().contains("not a run directory"), "{e}");
        std::fs::create_dir_all(&dir).expect("made");
        let e = Run::read(&dir).expect_err("no recording");
        assert!(e.to_string().contains("recording.bin"), "{e}");
        run()
            .recording
            .write(&dir.join("recording.bin"))
            .expect("written");
        std::fs::write(dir.join("report.json"), "{\"agents\": []}").expect("written");
        let e = Run::read(&dir).expect_err("not a report");
        assert!(e.to_string().contains("report.json: no `summary`"), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
