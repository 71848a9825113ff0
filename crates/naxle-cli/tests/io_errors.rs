//! I/O failures — a full disk, permission denied — exit 3 with the OS message, distinct from bad
//! input (2). `/dev/full` stands in for a full disk: every write to it fails with ENOSPC, as
//! root too. An output that is a device is written in place (a rename would replace the
//! device node), so `-o /dev/full` reaches the write that fails.

#![cfg(unix)]

mod common;

use common::{naxle, stderr};
use std::path::Path;
use std::process::{Command, Output};

fn assert_io_failure(o: &Output, needles: &[&str]) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(3), "stderr: {err}");
    assert!(err.starts_with("error: "), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    for n in needles {
        assert!(err.contains(n), "expected {n:?} in: {err}");
    }
    assert_eq!(
        err.matches("(os error").count(),
        1,
        "the OS message once: {err}"
    );
}

fn is_device(path: &str) -> bool {
    use std::os::unix::fs::FileTypeExt;
    std::fs::metadata(path)
        .unwrap()
        .file_type()
        .is_char_device()
}

/// No temporary file of the process `pid` in `dir`.
fn no_temporary_of(dir: &Path, pid: u32) {
    let prefix = format!(".naxle-{pid}-");
    let left: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(&prefix))
        .collect();
    assert!(left.is_empty(), "{left:?} in {}", dir.display());
}

#[test]
fn a_full_disk_exits_3_with_the_os_message() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let child = Command::new(env!("CARGO_BIN_EXE_naxle"))
        .args(["run", "--preset", "paper-case1", "--t-end", "0.05"])
        .args(["-o", "/dev/full"])
        .current_dir(d)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let pid = child.id();
    let o = child.wait_with_output().unwrap();
    assert_io_failure(&o, &["/dev/full", "No space left on device"]);
    assert!(is_device("/dev/full"), "the device is still there");
    no_temporary_of(Path::new("/dev"), pid);

    std::fs::write(
        d.join("s.toml"),
        "preset = \"paper-case1\"\n[grid]\nt_end = [0.02, 0.03]\n",
    )
    .unwrap();
    let o = naxle(d, &["sweep", "s.toml", "-o", "/dev/full", "--quiet"]);
    assert_io_failure(&o, &["cannot write /dev/full", "No space left on device"]);
    assert!(is_device("/dev/full"));

    // `naxle export` writes its CSV files in place: links to /dev/full make them full.
    let o = naxle(
        d,
        &[
            "run",
            "--preset",
            "paper-case1",
            "--t-end",
            "0.5",
            "-o",
            "r.mcap",
            "--quiet",
        ],
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let csv = d.join("csv");
    std::fs::create_dir(&csv).unwrap();
    for topic in naxle_topics() {
        std::os::unix::fs::symlink("/dev/full", csv.join(topic)).unwrap();
    }
    let o = naxle(d, &["export", "r.mcap", "--csv", "csv"]);
    assert_io_failure(&o, &["No space left on device"]);
}

/// The CSV names of `naxle export` for the topics of a recording.
fn naxle_topics() -> Vec<String> {
    [
        "naxle_state",
        "naxle_body",
        "naxle_wheels",
        "naxle_energy",
        "tf",
        "scene",
    ]
    .iter()
    .map(|s| format!("{s}.csv"))
    .collect()
}

#[test]
fn an_unwritable_directory_exits_3_and_a_wrong_path_exits_2() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(
        d.join("s.toml"),
        "preset = \"paper-case1\"\n[grid]\nt_end = [0.02]\n",
    )
    .unwrap();
    // A path under a regular file, or in a directory that does not exist, is a wrong argument.
    std::fs::write(d.join("file"), "").unwrap();
    for output in ["file/x.mcap", "missing/x.mcap"] {
        let o = naxle(d, &["run", "--preset", "paper-case1", "-o", output]);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(stderr(&o).contains("does not exist"), "{}", stderr(&o));
        let csv = output.replace(".mcap", ".csv");
        let o = naxle(d, &["sweep", "s.toml", "-o", &csv]);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    }

    let ro = d.join("ro");
    std::fs::create_dir(&ro).unwrap();
    std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o555)).unwrap();
    // As root the mode does not block writes: run the command as `nobody` (with setpriv) then.
    let privileged = std::fs::write(ro.join("probe"), "").is_ok();
    let _ = std::fs::remove_file(ro.join("probe"));
    std::fs::set_permissions(d, std::fs::Permissions::from_mode(0o755)).unwrap();
    let unwritable = |args: &[&str]| -> Option<Output> {
        let mut command = if privileged {
            let mut c = Command::new("setpriv");
            c.args(["--reuid=65534", "--regid=65534", "--clear-groups"])
                .arg(env!("CARGO_BIN_EXE_naxle"));
            c
        } else {
            Command::new(env!("CARGO_BIN_EXE_naxle"))
        };
        match command.args(args).current_dir(d).output() {
            // setpriv itself failed (not there, or not allowed): untested here.
            Ok(o) if privileged && o.status.code() == Some(127) => None,
            Ok(o) => Some(o),
            Err(_) => None,
        }
    };
    let run = [
        "run",
        "--preset",
        "paper-case1",
        "--t-end",
        "0.02",
        "-o",
        "ro/x.mcap",
    ];
    let Some(o) = unwritable(&run) else {
        eprintln!("cannot drop root's privileges here: the EACCES case is not tested");
        return;
    };
    assert_io_failure(&o, &["ro/x.mcap", "Permission denied"]);
    let o = unwritable(&["sweep", "s.toml", "-o", "ro/x.csv"]).unwrap();
    assert_io_failure(&o, &["ro/x.csv", "Permission denied"]);
    assert_eq!(std::fs::read_dir(&ro).unwrap().count(), 0);
}

#[test]
fn an_output_linked_to_a_device_is_written_through_not_replaced() {
    // A symbolic link to /dev/full is a device output: written in place (and failing), the
    // link is not replaced by a file, and nothing else appears in the directory.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(
        d.join("s.toml"),
        "preset = \"paper-case1\"\n[grid]\nt_end = [0.02, 0.02]\n",
    )
    .unwrap();
    std::os::unix::fs::symlink("/dev/full", d.join("full.csv")).unwrap();
    let o = naxle(d, &["sweep", "s.toml", "-o", "full.csv", "--quiet"]);
    assert_io_failure(&o, &["full.csv", "No space left on device"]);
    assert!(std::fs::symlink_metadata(d.join("full.csv"))
        .unwrap()
        .file_type()
        .is_symlink());
    let mut names: Vec<String> = std::fs::read_dir(d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["full.csv", "s.toml"]);
}

#[test]
fn a_sweep_streams_into_a_named_pipe() {
    // An output that is not a regular file is written in place: the rows of a sweep can be
    // read from a FIFO as they come.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let fifo = d.join("rows.csv");
    let made = Command::new("mkfifo").arg(&fifo).status();
    if !made.is_ok_and(|s| s.success()) {
        eprintln!("no mkfifo here: not tested");
        return;
    }
    std::fs::write(
        d.join("s.toml"),
        "preset = \"paper-case1\"\n[grid]\nt_end = [0.02, 0.03, 0.04]\n",
    )
    .unwrap();
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || std::fs::read_to_string(fifo).unwrap())
    };
    let o = naxle(
        d,
        &[
            "sweep",
            "s.toml",
            "-o",
            "rows.csv",
            "--quiet",
            "--threads",
            "2",
        ],
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let text = reader.join().unwrap();
    let t_end: Vec<&str> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap())
        .collect();
    assert_eq!(t_end, ["0.02", "0.03", "0.04"], "{text}");
    assert_eq!(
        std::fs::read_dir(d).unwrap().count(),
        2,
        "the FIFO and s.toml"
    );
}
