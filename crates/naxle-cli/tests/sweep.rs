//! End-to-end tests of `naxle sweep`.

mod common;

use common::{naxle, stderr};
use std::path::{Path, PathBuf};
use std::process::Output;

fn examples() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples")
}

fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_owned)
        .collect();
    // The tests' error messages are kept free of commas by the fields they check.
    let rows = lines
        .map(|l| l.split(',').map(str::to_owned).collect())
        .collect();
    (header, rows)
}

fn column(header: &[String], name: &str) -> usize {
    header
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name} in {header:?}"))
}

fn assert_usage_error(o: &Output, needles: &[&str]) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(2), "stderr: {err}");
    assert!(err.starts_with("error: "), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    for n in needles {
        assert!(err.contains(n), "expected {n:?} in: {err}");
    }
}

#[test]
fn example_sweep_writes_one_row_per_run() {
    let dir = tempfile::tempdir().unwrap();
    // The example with a shorter end time, to keep the test fast.
    let text = std::fs::read_to_string(examples().join("sweep_surfaces.toml"))
        .unwrap()
        .replace("t_end = 2.0", "t_end = 0.2");
    let sweep = dir.path().join("sweep.toml");
    std::fs::write(&sweep, text).unwrap();
    let o = naxle(
        dir.path(),
        &["sweep", "sweep.toml", "-o", "out.csv", "--threads", "2"],
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(stderr(&o).contains("9 runs (0 failed)"), "{}", stderr(&o));
    let (header, rows) = read_csv(&dir.path().join("out.csv"));
    assert_eq!(header[0], "surface");
    assert_eq!(header[1], "robot.body.mass");
    for m in [
        "x",
        "distance",
        "heading_change",
        "lateral_deviation",
        "max_slip_ratio",
        "max_slip_angle",
        "energy_used",
        "accepted_steps",
        "wall_time",
        "error",
    ] {
        column(&header, m);
    }
    assert_eq!(rows.len(), 9);
    assert_eq!(rows[0][0], "loose_gravel");
    assert_eq!(rows[3][0], "ice");
    assert_eq!(rows[1][1], "10.0");
    let (x, err) = (column(&header, "x"), column(&header, "error"));
    for r in &rows {
        assert!(r[x].parse::<f64>().unwrap() > 0.0, "{r:?}");
        assert_eq!(r[err], "");
    }
}

#[test]
fn the_unchanged_example_is_valid() {
    // Runs the example file as shipped, with a one-value grid override of t_end appended.
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(examples().join("sweep_surfaces.toml")).unwrap();
    let sweep = dir.path().join("s.toml");
    std::fs::write(&sweep, format!("{text}t_end = [0.05]\n")).unwrap();
    let o = naxle(dir.path(), &["sweep", "s.toml", "--quiet"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(stderr(&o).is_empty());
    let (_, rows) = read_csv(&dir.path().join("s.csv"));
    assert_eq!(rows.len(), 9);
}

#[test]
fn failed_runs_are_rows_and_exit_zero() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("scenario.toml"),
        "robot = \"paper\"\nsurface = \"ice\"\ntorque = \"paper\"\nt_end = 0.1\n",
    )
    .unwrap();
    std::fs::write(
        dir.path().join("s.toml"),
        // An unquoted dotted key is a nested table in TOML; it works as a path too.
        "base = \"scenario.toml\"\n[grid]\nrobot.body.mass = [10, -1]\n",
    )
    .unwrap();
    let o = naxle(dir.path(), &["sweep", "s.toml", "-o", "r.csv", "--quiet"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let (header, rows) = read_csv(&dir.path().join("r.csv"));
    assert_eq!(header[0], "robot.body.mass");
    assert_eq!(rows[1][0], "-1");
    let (x, err) = (column(&header, "x"), column(&header, "error"));
    assert_eq!(rows[0][err], "");
    let residual = column(&header, "balance_residual");
    assert!(rows[0][residual].parse::<f64>().unwrap().abs() < 1e-3);
    assert!(rows[1][err].contains("body.mass"), "{:?}", rows[1]);
    assert_eq!(rows[1][x], "NaN");
}

#[test]
fn bad_paths_and_files_exit_two_before_running() {
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, text: &str| std::fs::write(dir.path().join(name), text).unwrap();
    write(
        "badpath.toml",
        "preset = \"paper-case1\"\n[grid]\n\"robot.body.weight\" = [1.0]\n",
    );
    let o = naxle(dir.path(), &["sweep", "badpath.toml", "-o", "x.csv"]);
    assert_usage_error(&o, &["badpath.toml", "robot.body.weight", "mass"]);
    assert!(!dir.path().join("x.csv").exists());

    let o = naxle(dir.path(), &["sweep", "missing.toml"]);
    assert_usage_error(&o, &["missing.toml"]);

    write("syntax.toml", "preset = \"paper-case1\"\n[grid\n");
    let o = naxle(dir.path(), &["sweep", "syntax.toml"]);
    assert_usage_error(&o, &["syntax.toml", "line 2"]);

    write("nobase.toml", "[grid]\nsurface = [\"ice\"]\n");
    assert_usage_error(
        &naxle(dir.path(), &["sweep", "nobase.toml"]),
        &["no base scenario"],
    );

    write(
        "notlist.toml",
        "preset = \"paper-case1\"\n[grid]\nsurface = \"ice\"\n",
    );
    assert_usage_error(
        &naxle(dir.path(), &["sweep", "notlist.toml"]),
        &["surface", "list"],
    );

    write(
        "badbase.toml",
        "[base]\nrobot = \"paper\"\nsurface = \"ice\"\ntorque = \"paper\"\nt_end = 1\nspeed = 2\n[grid]\nsurface = [\"ice\"]\n",
    );
    assert_usage_error(
        &naxle(dir.path(), &["sweep", "badbase.toml"]),
        &["badbase.toml", "speed"],
    );

    write(
        "unknownkey.toml",
        "preset = \"paper-case1\"\nruns = 3\n[grid]\nsurface = [\"ice\"]\n",
    );
    assert_usage_error(&naxle(dir.path(), &["sweep", "unknownkey.toml"]), &["runs"]);
}

#[test]
fn rows_are_in_grid_order_and_replace_the_old_output_at_the_end() {
    // Runs of different lengths on three threads finish out of order; the CSV is in grid order.
    // The old file is replaced by the complete new one, and no temporary file is left.
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("s.toml"),
        "preset = \"paper-case1\"\n[grid]\nt_end = [0.4, 0.01, 0.2, 0.02, 0.1, 0.03]\n",
    )
    .unwrap();
    std::fs::write(dir.path().join("out.csv"), "old\n").unwrap();
    let o = naxle(
        dir.path(),
        &[
            "sweep",
            "s.toml",
            "-o",
            "out.csv",
            "--threads",
            "3",
            "--quiet",
        ],
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let (header, rows) = read_csv(&dir.path().join("out.csv"));
    let t_end = column(&header, "t_end");
    let order: Vec<&str> = rows.iter().map(|r| r[t_end].as_str()).collect();
    assert_eq!(order, ["0.4", "0.01", "0.2", "0.02", "0.1", "0.03"]);
    for r in &rows {
        assert_eq!(r.len(), header.len());
        assert_eq!(r[column(&header, "error")], "");
    }
    let mut names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["out.csv", "s.toml"]);
}

#[test]
fn record_writes_one_recording_per_run_that_matches_its_row() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("s.toml"),
        "preset = \"paper-case1\"\n[grid]\nsurface = [\"loose_gravel\", \"ice\", \"snow\"]\n\
         t_end = [0.2]\n\"solver.dt_out\" = [0.01]\n",
    )
    .unwrap();
    let o = naxle(
        dir.path(),
        &[
            "sweep",
            "s.toml",
            "--record",
            "runs",
            "--threads",
            "2",
            "-q",
        ],
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let (header, rows) = read_csv(&dir.path().join("s.csv"));
    let (x, err) = (column(&header, "x"), column(&header, "error"));
    let mut names: Vec<String> = std::fs::read_dir(dir.path().join("runs"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["run-0000.mcap", "run-0001.mcap", "run-0002.mcap"]);
    for (k, row) in rows.iter().enumerate() {
        assert_eq!(row[err], "", "{row:?}");
        let rec =
            naxle_mcap::read_recording(dir.path().join(format!("runs/{}", names[k]))).unwrap();
        assert_eq!(rec.metadata["surface"]["preset"], row[0].as_str());
        assert_eq!(rec.len(), 21);
        // The row's final x is the recording's last sample.
        let last = rec.trajectory.q_at(rec.len() - 1)[0];
        let csv_x: f64 = row[x].parse().unwrap();
        assert!(
            (last - csv_x).abs() <= 1e-9 * (1.0 + last.abs()),
            "{last} vs {csv_x}"
        );
    }
    // A directory that cannot be created: no run, an error naming it.
    std::fs::write(dir.path().join("file"), "x").unwrap();
    let o = naxle(
        dir.path(),
        &["sweep", "s.toml", "--record", "file/runs", "-q"],
    );
    assert_ne!(o.status.code(), Some(0));
    assert!(stderr(&o).contains("file/runs"), "{}", stderr(&o));
}
