//! `fleet export`: a real run's recording and report as CSV tables, read back and checked
//! against the recording itself.

use monitor::recording::Recording;
use std::process::Command;
use tests::{fleet_exe, run, test_dir};

/// A CSV file's header and its number of data rows (no field holds a line break but events'
/// texts, and those have none in this run).
fn table(path: &std::path::Path) -> (Vec<String>, usize) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines();
    let header = lines
        .next()
        .expect("a header row")
        .split(',')
        .map(String::from)
        .collect();
    (header, lines.count())
}

#[test]
fn a_run_exports_every_stream_as_a_csv_table_with_a_row_per_record() {
    let r = run("export_csv", "four_agents", &[]);
    assert_eq!(r.code(), Some(0), "{}", r.transcript());
    // Every run writes its replay page and says where.
    let stdout = String::from_utf8_lossy(&r.output.stdout);
    let page = r.dir.join("replay.html");
    assert!(page.is_file(), "no {}", page.display());
    assert!(
        stdout.contains(&format!("replay: {}", page.display())),
        "{stdout}"
    );
    let out = test_dir("export_csv_tables");
    let done = Command::new(fleet_exe())
        .args(["export"])
        .arg(&r.dir)
        .arg("--csv")
        .arg(&out)
        .output()
        .expect("fleet starts");
    assert!(
        done.status.success(),
        "{}",
        String::from_utf8_lossy(&done.stderr)
    );
    let listed = String::from_utf8_lossy(&done.stdout);
    for name in [
        "states",
        "obstacles",
        "commands",
        "trajectories",
        "events",
        "summary",
        "agents",
    ] {
        assert!(listed.contains(&format!("{name}.csv")), "{listed}");
    }
    let rec = Recording::read(&r.dir.join("recording.bin")).expect("a recording");
    let cars: usize = rec.frames.iter().map(|f| f.cars.len()).sum();
    let points: usize = rec.trajectories.iter().map(|t| t.points.len()).sum();
    let (header, rows) = table(&out.join("states.csv"));
    assert_eq!(header[..4], ["tick", "time_s", "agent", "x_m"]);
    assert_eq!(rows, cars);
    assert_eq!(table(&out.join("trajectories.csv")).1, points);
    assert_eq!(table(&out.join("commands.csv")).1, rec.commands.len());
    assert!(!rec.events.is_empty());
    assert_eq!(table(&out.join("events.csv")).1, rec.events.len());
    let (header, rows) = table(&out.join("summary.csv"));
    assert!(header.contains(&"makespan_s".to_string()), "{header:?}");
    assert_eq!(rows, 1);
    assert_eq!(table(&out.join("agents.csv")).1, 4);
}

#[test]
fn exporting_a_folder_that_holds_no_run_fails_and_names_it() {
    let dir = test_dir("export_nothing");
    let done = Command::new(fleet_exe())
        .args(["export"])
        .arg(&dir)
        .arg("--csv")
        .arg(dir.join("out"))
        .output()
        .expect("fleet starts");
    assert_eq!(done.status.code(), Some(2));
    let err = String::from_utf8_lossy(&done.stderr);
    assert!(err.contains("recording.bin"), "{err}");
    assert!(
        !dir.join("out").exists(),
        "nothing written for a run that is not there"
    );
}
