//! A run stopped by a signal — Ctrl-C (SIGINT), `timeout`/a batch scheduler (SIGTERM), a closed
//! terminal (SIGHUP) — still leaves a complete, readable recording, and exits 130.

#![cfg(unix)]

use std::path::Path;
use std::process::{Command, Stdio};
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
    let line = text
        .lines()
        .find(|l| l.contains("/naxle/state"))
        .unwrap_or_else(|| panic!("no /naxle/state in: {text}"));
    line.split_whitespace()
        .filter_map(|w| w.parse::<usize>().ok())
        .next()
        .unwrap_or(0)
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
