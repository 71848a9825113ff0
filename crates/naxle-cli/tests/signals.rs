//! A run stopped by a signal — Ctrl-C (SIGINT), `timeout`/a batch scheduler (SIGTERM), a closed
//! terminal (SIGHUP) — still leaves a complete, readable recording, and exits 130. A sweep
//! streams its CSV as rows finish, and a stopped sweep leaves the CSV of the rows that ran.

#![cfg(unix)]

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn stop_with(signal: &str) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("long.mcap");
    // 1000 s of simulated time: minutes of work, far longer than the test waits.
    let child = Command::new(env!("CARGO_BIN_EXE_naxle"))
        .args([
            "run",
            "--preset",
            "paper-case3",
            "--t-end",
            "1000",
            "--dt-out",
            "0.01",
            "-o",
        ])
        .arg(&out)
        .current_dir(dir.path())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Wait until the run is recording (its temporary file exists), then a little longer.
    let started = Instant::now();
    let recording = |d: &Path| {
        std::fs::read_dir(d)
            .unwrap()
            .any(|e| e.unwrap().file_name().to_string_lossy().ends_with(".tmp"))
    };
    while !recording(dir.path()) {
        assert!(
            started.elapsed() < Duration::from_secs(60),
            "the run never started"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(300));
    let pid = child.id().to_string();
    let sent = Command::new("kill").args([signal, &pid]).status().unwrap();
    assert!(sent.success());
    let output = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(130), "{signal}: {err}");
    let rec = naxle_mcap_read(&out);
    assert!(rec > 1, "{signal}: the recording holds {rec} samples");
    let left: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(left, vec!["long.mcap".to_string()], "{signal}");
}

/// Samples in a recording, through `naxle info` (the file must be complete to be read).
fn naxle_mcap_read(path: &Path) -> usize {
    let o = Command::new(env!("CARGO_BIN_EXE_naxle"))
        .arg("info")
        .arg(path)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    // "duration   0 s → 44.4 s of t_end = 100 s, 44471 samples"
    let line = text
        .lines()
        .find(|l| l.starts_with("duration"))
        .unwrap_or_else(|| panic!("no duration in: {text}"));
    let words: Vec<&str> = line.split_whitespace().collect();
    let at = words.iter().position(|&w| w == "samples").unwrap();
    words[at - 1].parse().unwrap()
}

#[test]
fn sigint_finalizes_the_recording() {
    stop_with("-INT");
}

#[test]
fn sigterm_finalizes_the_recording() {
    stop_with("-TERM");
}

#[test]
fn sighup_finalizes_the_recording() {
    stop_with("-HUP");
}

/// A sweep of four runs of `paper-case1`, taken in this order by one thread: two of 0.05 s, then
/// two of 10⁵ s (hours of work, far longer than the tests wait).
const LONG_SWEEP: &str = "preset = \"paper-case1\"\n[grid]\nt_end = [0.05, 0.05, 100000.0, 100000.0]\n\"solver.dt_out\" = [1.0]\n";

fn spawn_sweep(dir: &Path, sweep: &str, threads: &str) -> Child {
    std::fs::write(dir.join("sweep.toml"), sweep).unwrap();
    Command::new(env!("CARGO_BIN_EXE_naxle"))
        .args(["sweep", "sweep.toml", "-o", "out.csv", "--threads", threads])
        .current_dir(dir)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// The temporary file of the CSV being written, if there is one.
fn temporary_csv(dir: &Path) -> Option<PathBuf> {
    std::fs::read_dir(dir).unwrap().find_map(|e| {
        let e = e.unwrap();
        let name = e.file_name().to_string_lossy().into_owned();
        (name.starts_with(".naxle-") && name.ends_with(".tmp")).then(|| e.path())
    })
}

/// Waits (at most 60 s) until the temporary CSV holds at least `lines` complete lines, while the
/// sweep still runs and the final file does not exist yet; returns its text.
fn wait_for_lines(dir: &Path, child: &mut Child, lines: usize) -> String {
    let started = Instant::now();
    loop {
        assert!(
            child.try_wait().unwrap().is_none(),
            "the sweep ended before its file held {lines} lines"
        );
        assert!(
            !dir.join("out.csv").exists(),
            "the final name appears only at the end"
        );
        if let Some(text) = temporary_csv(dir).and_then(|p| std::fs::read_to_string(p).ok()) {
            if text.ends_with('\n') && text.lines().count() >= lines {
                return text;
            }
        }
        assert!(
            started.elapsed() < Duration::from_secs(60),
            "the temporary file never held {lines} lines"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// The CSV's header and rows (the fields checked here hold no commas).
fn csv_rows(text: &str) -> (Vec<String>, Vec<Vec<String>>) {
    let mut lines = text.lines();
    let split = |l: &str| l.split(',').map(str::to_owned).collect::<Vec<_>>();
    let header = split(lines.next().expect("a header"));
    let rows: Vec<Vec<String>> = lines.map(split).collect();
    for r in &rows {
        assert_eq!(r.len(), header.len(), "every row is complete: {r:?}");
    }
    (header, rows)
}

fn col(header: &[String], name: &str) -> usize {
    header.iter().position(|h| h == name).unwrap()
}

fn signal(child: &Child, signal: &str) {
    let sent = Command::new("kill")
        .args([signal, &child.id().to_string()])
        .status()
        .unwrap();
    assert!(sent.success());
}

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

fn stop_sweep_with(sig: &str) {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let mut child = spawn_sweep(d, LONG_SWEEP, "1");
    // The header is written at once, each row as its run ends: the two short runs' rows are in
    // the file while the third run goes on.
    let header = wait_for_lines(d, &mut child, 1);
    assert!(header.starts_with("t_end,solver.dt_out,x,"), "{header}");
    let text = wait_for_lines(d, &mut child, 3);
    let (_, early) = csv_rows(&text);
    assert_eq!(early.len(), 2, "{text}");
    // Let the third run start, then stop the sweep.
    std::thread::sleep(Duration::from_millis(300));
    signal(&child, sig);
    let output = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(130), "{sig}: {err}");
    assert!(err.contains("stopped by a signal"), "{sig}: {err}");
    // The CSV of the rows that ran, in order: the two short runs, complete, then the run that
    // was going on, marked interrupted; the fourth never started and has no row.
    let text = std::fs::read_to_string(d.join("out.csv")).unwrap();
    let (header, rows) = csv_rows(&text);
    let (t_end, x, error) = (
        col(&header, "t_end"),
        col(&header, "x"),
        col(&header, "error"),
    );
    assert_eq!(rows.len(), 3, "{sig}: {text}");
    for r in &rows[..2] {
        assert_eq!(r[t_end], "0.05");
        assert_eq!(r[error], "", "{r:?}");
        assert!(r[x].parse::<f64>().unwrap() > 0.0, "{r:?}");
    }
    assert_eq!(rows[2][t_end], "100000.0");
    assert!(
        rows[2][error].starts_with("interrupted at t = "),
        "{:?}",
        rows[2]
    );
    assert_eq!(
        names(d),
        ["out.csv", "sweep.toml"],
        "{sig}: no temporary file remains"
    );
}

#[test]
fn sigint_leaves_the_csv_of_the_rows_that_ran() {
    stop_sweep_with("-INT");
}

#[test]
fn sigterm_leaves_the_csv_of_the_rows_that_ran() {
    stop_sweep_with("-TERM");
}

#[test]
fn sighup_leaves_the_csv_of_the_rows_that_ran() {
    stop_sweep_with("-HUP");
}

#[test]
fn rows_that_finish_early_wait_for_the_rows_before_them() {
    // Two threads: the first run takes hours, the two after it end at once. Their rows are held
    // back while the first runs (the file holds the header only), and the CSV keeps the grid's
    // order.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sweep = "preset = \"paper-case1\"\n[grid]\nt_end = [100000.0, 0.05, 0.02]\n\"solver.dt_out\" = [1.0]\n";
    let mut child = spawn_sweep(d, sweep, "2");
    let header = wait_for_lines(d, &mut child, 1);
    std::thread::sleep(Duration::from_millis(1500));
    let text = wait_for_lines(d, &mut child, 1);
    assert_eq!(
        text, header,
        "nothing but the header while the first run goes on"
    );
    signal(&child, "-INT");
    let output = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(130), "{err}");
    let text = std::fs::read_to_string(d.join("out.csv")).unwrap();
    let (header, rows) = csv_rows(&text);
    let (t_end, error) = (col(&header, "t_end"), col(&header, "error"));
    let order: Vec<&str> = rows.iter().map(|r| r[t_end].as_str()).collect();
    assert_eq!(order, ["100000.0", "0.05", "0.02"], "{text}");
    assert!(
        rows[0][error].starts_with("interrupted at t = "),
        "{:?}",
        rows[0]
    );
}
