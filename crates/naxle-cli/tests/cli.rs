//! End-to-end tests of the real `naxle` binary: exit codes, messages and the files it writes.

mod common;

use common::{naxle, stderr};
use std::path::{Path, PathBuf};
use std::process::Output;

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn examples() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples")
}

/// Asserts exit code 2 with a single `error: ` message containing every `needle`, no panic, and
/// no file left in `dir` other than the scenario files the test wrote.
fn assert_usage_error(o: &Output, needles: &[&str]) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(2), "stderr: {err}");
    assert!(err.starts_with("error: "), "{err}");
    assert_eq!(err.matches("error: ").count(), 1, "{err}");
    assert!(
        !err.contains("panicked") && !err.contains("backtrace"),
        "{err}"
    );
    for n in needles {
        assert!(err.contains(n), "expected {n:?} in: {err}");
    }
}

fn mcap_files(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".mcap") || n.ends_with(".tmp"))
        .collect()
}

#[test]
fn run_preset_writes_a_recording_and_a_summary() {
    let dir = tempfile::tempdir().unwrap();
    let o = naxle(
        dir.path(),
        &[
            "run",
            "--preset",
            "paper-case1",
            "--t-end",
            "0.2",
            "--dt-out",
            "0.01",
        ],
    );
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(0), "{err}");
    // Default output name: <scenario>.mcap in the working directory.
    assert!(dir.path().join("paper-case1.mcap").is_file());
    assert_eq!(mcap_files(dir.path()), ["paper-case1.mcap"]);
    for needle in [
        "final pose",
        "distance",
        "heading change",
        "max |slip ratio|",
        "energy balance",
        "accepted",
        "wall time",
        "real time",
    ] {
        assert!(err.contains(needle), "{needle:?} missing from: {err}");
    }
    let rec = naxle_mcap::read_recording(dir.path().join("paper-case1.mcap")).unwrap();
    assert_eq!(rec.len(), 21);
    assert_eq!(rec.metadata["status"], "ok");
    assert_eq!(rec.metadata["scenario"], "paper-case1");
    assert!(rec.attachments.is_empty());
    // The exact record in one block; the viewer topics at 25 Hz: t = 0, 0.04, …, 0.2.
    assert_eq!(rec.count(naxle_mcap::TRAJECTORY_TOPIC), 1);
    for topic in naxle_mcap::TOPICS {
        assert_eq!(rec.count(topic), 6, "{topic}");
    }
    assert_eq!(rec.count("/scene"), 1);
}

#[test]
fn run_file_with_overrides_attaches_the_scenario() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = examples().join("paper_case1.toml");
    let o = naxle(
        dir.path(),
        &[
            "run",
            scenario.to_str().unwrap(),
            "-o",
            "out.mcap",
            "--surface",
            "ice",
            "--t-end",
            "0.1",
            "--rtol",
            "1e-5",
            "--atol",
            "1e-8",
            "--dt-out",
            "0.02",
            "--method",
            "rk45",
            "--quiet",
        ],
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(
        stderr(&o).is_empty(),
        "--quiet prints nothing: {}",
        stderr(&o)
    );
    let rec = naxle_mcap::read_recording(dir.path().join("out.mcap")).unwrap();
    assert_eq!(rec.trajectory.t, [0.0, 0.02, 0.04, 0.06, 0.08, 0.1]);
    assert_eq!(rec.metadata["surface"]["preset"], "ice");
    assert_eq!(rec.metadata["solver"]["rtol"], 1e-5);
    assert_eq!(rec.metadata["t_end"], 0.1);
    assert_eq!(rec.attachments.len(), 1);
    assert_eq!(rec.attachments[0].name, "paper_case1.toml");
    assert_eq!(
        rec.attachments[0].data,
        std::fs::read(&scenario).unwrap(),
        "the attachment is the scenario file"
    );
}

#[test]
fn every_example_checks_and_runs() {
    let dir = tempfile::tempdir().unwrap();
    let mut seen = 0;
    for entry in std::fs::read_dir(examples()).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "toml") {
            continue;
        }
        // Sweep files (`naxle sweep`) have their own tests in tests/sweep.rs.
        if path
            .file_name()
            .is_some_and(|n| n.to_string_lossy().starts_with("sweep_"))
        {
            continue;
        }
        seen += 1;
        let p = path.to_str().unwrap();
        let o = naxle(dir.path(), &["check", p]);
        assert_eq!(o.status.code(), Some(0), "check {p}: {}", stderr(&o));
        assert!(
            stdout(&o).contains("[robot"),
            "check prints the resolved robot"
        );
        let o = naxle(
            dir.path(),
            &["run", p, "--t-end", "0.05", "-q", "-o", "e.mcap"],
        );
        assert_eq!(o.status.code(), Some(0), "run {p}: {}", stderr(&o));
        let rec = naxle_mcap::read_recording(dir.path().join("e.mcap")).unwrap();
        assert_eq!(*rec.trajectory.t.last().unwrap(), 0.05, "{p}");
    }
    assert!(seen >= 3, "examples/ has scenario files");
}

#[test]
fn check_prints_a_resolved_configuration_that_parses_back() {
    let dir = tempfile::tempdir().unwrap();
    let o = naxle(dir.path(), &["check", "--preset", "paper-case4"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let text = stdout(&o);
    assert!(text.contains("valid"), "{text}");
    assert!(text.contains("suspension = \"rigid\""), "{text}");
    std::fs::write(dir.path().join("resolved.toml"), &text).unwrap();
    let o = naxle(dir.path(), &["check", "resolved.toml"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
}

#[test]
fn presets_lists_every_kind() {
    let dir = tempfile::tempdir().unwrap();
    let o = naxle(dir.path(), &["presets"]);
    assert_eq!(o.status.code(), Some(0));
    let text = stdout(&o);
    for needle in [
        "robot presets",
        "surface presets",
        "scenario presets",
        "torque presets",
        "paper-case1",
        "loose_gravel",
        "six_wheel",
    ] {
        assert!(text.contains(needle), "{needle:?} missing: {text}");
    }
}

#[test]
fn info_export_and_plot_read_a_recording() {
    let dir = tempfile::tempdir().unwrap();
    let o = naxle(
        dir.path(),
        &[
            "run",
            "--preset",
            "paper-case1",
            "--t-end",
            "0.2",
            "-q",
            "-o",
            "r.mcap",
        ],
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));

    let o = naxle(dir.path(), &["info", "r.mcap"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let text = stdout(&o);
    for needle in [
        "paper-case1",
        "201 samples",
        "/naxle/trajectory",
        "/tf",
        "/scene",
        "accepted",
        "distance",
    ] {
        assert!(text.contains(needle), "{needle:?} missing: {text}");
    }

    let o = naxle(dir.path(), &["export", "r.mcap", "--csv", "csv"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    // The exact record: one row per sample, every value as recorded (shortest round-trip
    // decimal), the recomputed per-wheel outputs beside the state.
    let samples = std::fs::read_to_string(dir.path().join("csv/naxle_trajectory.csv")).unwrap();
    let mut lines = samples.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header[0], "t");
    for column in [
        "q.x",
        "q.h_3",
        "v.h_dot_3",
        "tau.3",
        "dissipated",
        "slip_ratio.3",
    ] {
        assert!(header.contains(&column), "{column}: {header:?}");
    }
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 201);
    let rec = naxle_mcap::read_recording(dir.path().join("r.mcap")).unwrap();
    let x = header.iter().position(|&c| c == "q.x").unwrap();
    for (k, row) in rows.iter().enumerate() {
        assert_eq!(row[x].parse::<f64>().unwrap(), rec.trajectory.q_at(k)[0]);
    }
    // The viewer topics at 25 Hz (0, 40, …, 200 ms).
    for name in ["naxle_body", "naxle_wheels", "naxle_energy", "tf"] {
        let text = std::fs::read_to_string(dir.path().join(format!("csv/{name}.csv"))).unwrap();
        assert_eq!(text.lines().count(), 1 + 6, "{name}");
    }
    // One FrameTransforms per viewer sample, with every frame; the scene once.
    let tf = std::fs::read_to_string(dir.path().join("csv/tf.csv")).unwrap();
    assert!(tf
        .lines()
        .next()
        .unwrap()
        .contains("transforms_4.translation.z"));
    let scene = std::fs::read_to_string(dir.path().join("csv/scene.csv")).unwrap();
    assert_eq!(scene.lines().count(), 2, "a header and one row");
    let wheels = std::fs::read_to_string(dir.path().join("csv/naxle_wheels.csv")).unwrap();
    assert!(wheels
        .lines()
        .next()
        .unwrap()
        .contains("wheels_3.slip_ratio"));

    let o = naxle(dir.path(), &["plot", "r.mcap", "-o", "plots"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let names = [
        "wheel_angles",
        "motor_angles",
        "wheel_rates",
        "motor_rates",
        "path_xy",
        "height_z",
        "lateral_slip",
        "longitudinal_slip",
        "slip_velocity",
        "normal_loads",
        "energy",
        "energy_residual",
    ];
    for name in names {
        let bytes = std::fs::read(dir.path().join(format!("plots/{name}.png"))).unwrap();
        assert!(bytes.len() > 5_000, "{name}.png is {} bytes", bytes.len());
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{name}.png signature");
        // IHDR: width and height, big-endian, at bytes 16..24.
        let width = u32::from_be_bytes(bytes[16..20].try_into().unwrap());
        let height = u32::from_be_bytes(bytes[20..24].try_into().unwrap());
        assert_eq!((width, height), (900, 560), "{name}.png size");
    }
}

#[test]
fn a_failed_run_exits_1_and_leaves_a_readable_partial_file() {
    let dir = tempfile::tempdir().unwrap();
    let o = naxle(
        dir.path(),
        &[
            "run",
            "--preset",
            "paper-case1",
            "--t-end",
            "1",
            "--max-steps",
            "100",
            "-o",
            "f.mcap",
        ],
    );
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("FAILED") && err.contains("too many steps"),
        "{err}"
    );
    assert_eq!(mcap_files(dir.path()), ["f.mcap"], "no temporary file left");
    let rec = naxle_mcap::read_recording(dir.path().join("f.mcap")).unwrap();
    assert_eq!(rec.metadata["status"], "failed");
    let error = rec.error.clone().expect("an error record");
    assert_eq!(error["kind"], "too_many_steps");
    assert!(error["message"].contains("too many steps"));
    assert!(!rec.is_empty() && *rec.trajectory.t.last().unwrap() < 1.0);
    // The last sample is the last accepted state, at the failure time.
    let t_fail: f64 = error["t"].parse().unwrap();
    assert_eq!(*rec.trajectory.t.last().unwrap(), t_fail);
    assert_eq!(rec.metadata["samples"], rec.len());
}

fn write(dir: &Path, name: &str, text: &str) -> String {
    std::fs::write(dir.join(name), text).unwrap();
    name.to_string()
}

fn custom_robot_with(from: &str, to: &str) -> String {
    let text = std::fs::read_to_string(examples().join("custom_robot.toml")).unwrap();
    assert!(text.contains(from), "{from}");
    text.replacen(from, to, 1)
}

#[test]
fn invalid_inputs_exit_2_with_one_clear_message_and_no_file() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let cases: Vec<(String, Vec<&str>)> =
        vec![
        ("missing.toml".to_string(), vec!["missing.toml", "No such file"]),
        (
            write(d, "syntax.toml", "robot = \"paper\"\nsurface = \nt_end = 1\n"),
            vec!["syntax.toml", "line 2"],
        ),
        (
            write(
                d,
                "unknown_key.toml",
                "robot = \"paper\"\nsurface = \"ice\"\ntorque = \"paper\"\nt_end = 1\ncolour = 3\n",
            ),
            vec!["unknown_key.toml", "unknown field `colour`", "line 5"],
        ),
        (
            write(d, "negative_mass.toml", &custom_robot_with("mass = 12.0", "mass = -12.0")),
            vec!["negative_mass.toml", "body.mass", "-12", "> 0"],
        ),
        (
            write(
                d,
                "unknown_preset.toml",
                "robot = \"paper\"\nsurface = \"glass\"\ntorque = \"paper\"\nt_end = 1\n",
            ),
            vec!["unknown_preset.toml", "unknown surface preset `glass`", "loose_gravel"],
        ),
        (
            write(
                d,
                "short_list.toml",
                &custom_robot_with("[200.0, 200.0, 180.0, 180.0]", "[200.0, 180.0, 180.0]"),
            ),
            vec!["short_list.toml", "upper.stiffness", "3 values", "W = 2n = 4"],
        ),
    ];
    for (file, needles) in &cases {
        for sub in ["run", "check"] {
            let mut args = vec![sub, file.as_str()];
            if sub == "run" {
                args.extend(["-o", "never.mcap"]);
            }
            let o = naxle(d, &args);
            assert_usage_error(&o, needles);
        }
    }
    let o = naxle(d, &["run", "--preset", "paper-case9"]);
    assert_usage_error(
        &o,
        &["unknown scenario preset `paper-case9`", "paper-case1"],
    );
    let o = naxle(d, &["run", "--preset", "paper-case1", "--surface", "glass"]);
    assert_usage_error(&o, &["unknown surface preset `glass`"]);
    let o = naxle(
        d,
        &["run", "--preset", "paper-case1", "-o", "no/such/dir/x.mcap"],
    );
    assert_usage_error(&o, &["does not exist"]);
    let o = naxle(d, &["info", "missing.mcap"]);
    assert_usage_error(&o, &["missing.mcap"]);
    // clap's own usage errors also exit 2.
    let o = naxle(d, &["run", "--t-end", "abc", "--preset", "paper-case1"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        mcap_files(d).is_empty(),
        "nothing written: {:?}",
        mcap_files(d)
    );
}

#[test]
fn terrain_presets_and_terrain_files_run() {
    let dir = tempfile::tempdir().unwrap();
    let o = naxle(dir.path(), &["presets"]);
    for name in ["ridge", "grade", "washboard", "uneven-turn", "paper_stiff"] {
        assert!(stdout(&o).contains(name), "{name} in {}", stdout(&o));
    }
    let o = naxle(
        dir.path(),
        &[
            "run",
            "--preset",
            "ridge",
            "--t-end",
            "0.3",
            "-o",
            "ridge.mcap",
        ],
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(dir.path().join("ridge.mcap").is_file());
    // A terrain file replaces the scenario's terrain; its grid file is relative to it.
    let sub = dir.path().join("maps");
    std::fs::create_dir_all(&sub).unwrap();
    std::fs::write(sub.join("hm.csv"), "0 0 0\n0 0.02 0\n0 0 0\n").unwrap();
    std::fs::write(
        sub.join("ground.toml"),
        "[[terrain]]\nkind = \"grid\"\norigin = [-0.5, -0.5]\nspacing = [0.5, 0.5]\nfile = \"hm.csv\"\n\n[[terrain]]\nkind = \"plane\"\nslope = [0.02, 0.0]\n",
    )
    .unwrap();
    let o = naxle(
        dir.path(),
        &[
            "run",
            "--preset",
            "paper-case1",
            "--terrain",
            "maps/ground.toml",
            "--t-end",
            "0.1",
            "-o",
            "grid.mcap",
        ],
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let info = naxle(dir.path(), &["info", "grid.mcap"]);
    assert_eq!(info.status.code(), Some(0), "{}", stderr(&info));
    // `check` shows the terrain of the scenario.
    let o = naxle(dir.path(), &["check", "--preset", "washboard"]);
    assert!(
        stdout(&o).contains("[[terrain]]") && stdout(&o).contains("waves"),
        "{}",
        stdout(&o)
    );
}

#[test]
fn bad_terrain_exits_2_naming_the_field() {
    let dir = tempfile::tempdir().unwrap();
    write(
        dir.path(),
        "bad.toml",
        "[[terrain]]\nkind = \"plane\"\nslope = [0.0, 0.0]\n\n[[terrain]]\nkind = \"waves\"\namplitude = 0.01\nwavelength = 0.0\n",
    );
    let o = naxle(
        dir.path(),
        &[
            "run",
            "--preset",
            "paper-case1",
            "--terrain",
            "bad.toml",
            "-o",
            "x.mcap",
        ],
    );
    assert_usage_error(&o, &["terrain[1].wavelength"]);
    assert!(mcap_files(dir.path()).is_empty());
    let o = naxle(
        dir.path(),
        &[
            "run",
            "--preset",
            "paper-case1",
            "--terrain",
            "missing.toml",
            "-o",
            "x.mcap",
        ],
    );
    assert_usage_error(&o, &["missing.toml"]);
    write(dir.path(), "hill.toml", "[[terrain]]\nkind = \"hill\"\n");
    let o = naxle(
        dir.path(),
        &[
            "run",
            "--preset",
            "paper-case1",
            "--terrain",
            "hill.toml",
            "-o",
            "x.mcap",
        ],
    );
    assert_usage_error(&o, &["hill"]);
    // A rigid robot on a slope.
    write(
        dir.path(),
        "slope.toml",
        "[[terrain]]\nkind = \"plane\"\nslope = [0.1, 0.0]\n",
    );
    let o = naxle(
        dir.path(),
        &[
            "run",
            "--preset",
            "paper-case4",
            "--terrain",
            "slope.toml",
            "-o",
            "x.mcap",
        ],
    );
    assert_usage_error(&o, &["terrain", "rigid"]);
    // A scenario whose grid file is missing, relative to the scenario file.
    write(
        dir.path(),
        "scn.toml",
        "robot = \"paper_stiff\"\nsurface = \"ice\"\ntorque = \"paper\"\nt_end = 0.1\n\n[[terrain]]\nkind = \"grid\"\nspacing = [1.0, 1.0]\nfile = \"nothere.npy\"\n",
    );
    let o = naxle(dir.path(), &["run", "scn.toml", "-o", "x.mcap"]);
    assert_usage_error(&o, &["terrain[0].file", "nothere.npy"]);
    assert!(mcap_files(dir.path()).is_empty());
}

#[test]
fn an_output_grid_over_the_sample_limit_exits_2_before_running() {
    let dir = tempfile::tempdir().unwrap();
    let o = naxle(
        dir.path(),
        &[
            "run",
            "--preset",
            "paper-case1",
            "--dt-out",
            "1e-12",
            "--quiet",
        ],
    );
    assert_usage_error(&o, &["solver.dt_out", "1e-12", "t_end", "100000000"]);
    assert!(
        mcap_files(dir.path()).is_empty(),
        "{:?}",
        mcap_files(dir.path())
    );
    // `check` refuses it too, with the same message.
    std::fs::write(
        dir.path().join("fine.toml"),
        "robot = \"paper\"\nsurface = \"ice\"\ntorque = \"paper\"\nt_end = 4.0\n[solver]\ndt_out = 1e-12\n",
    )
    .unwrap();
    let o = naxle(dir.path(), &["check", "fine.toml"]);
    assert_usage_error(&o, &["solver.dt_out", "1e-12", "t_end", "100000000"]);
}

#[test]
fn an_output_that_is_an_input_file_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let scenario = std::fs::read_to_string(examples().join("paper_case1.toml")).unwrap();
    write(d, "s.toml", &scenario);
    // The same file by its name, another spelling, an absolute path and a symbolic link.
    std::os::unix::fs::symlink(d.join("s.toml"), d.join("alias.mcap")).unwrap();
    let absolute = d.join("s.toml").to_string_lossy().into_owned();
    for output in ["s.toml", "./s.toml", absolute.as_str(), "alias.mcap"] {
        let o = naxle(
            d,
            &["run", "s.toml", "-o", output, "--t-end", "0.01", "--quiet"],
        );
        assert_usage_error(&o, &["scenario file", "s.toml"]);
        assert_eq!(std::fs::read_to_string(d.join("s.toml")).unwrap(), scenario);
    }
    // A hard link to the terrain file is the same file.
    write(
        d,
        "t.toml",
        "[[terrain]]\nkind = \"plane\"\nslope = [0.0, 0.0]\n",
    );
    std::fs::hard_link(d.join("t.toml"), d.join("link.mcap")).unwrap();
    let o = naxle(
        d,
        &[
            "run",
            "s.toml",
            "--terrain",
            "t.toml",
            "-o",
            "link.mcap",
            "--quiet",
        ],
    );
    assert_usage_error(&o, &["terrain file", "t.toml"]);

    let sweep = "preset = \"paper-case1\"\n[grid]\nt_end = [0.01]\n";
    write(d, "sw.toml", sweep);
    let o = naxle(d, &["sweep", "sw.toml", "-o", "sw.toml", "--quiet"]);
    assert_usage_error(&o, &["sweep file", "sw.toml"]);
    assert_eq!(std::fs::read_to_string(d.join("sw.toml")).unwrap(), sweep);
    write(d, "sw2.toml", "base = \"s.toml\"\n[grid]\nt_end = [0.01]\n");
    let o = naxle(d, &["sweep", "sw2.toml", "-o", "./s.toml", "--quiet"]);
    assert_usage_error(&o, &["base scenario file", "s.toml"]);
    assert_eq!(std::fs::read_to_string(d.join("s.toml")).unwrap(), scenario);
}

#[test]
fn a_sweep_grid_over_the_run_limit_exits_2_before_allocating() {
    let dir = tempfile::tempdir().unwrap();
    let values = (0..100)
        .map(|i| format!("{}", 1.0 + i as f64 * 1e-3))
        .collect::<Vec<_>>()
        .join(", ");
    let axes = [
        "t_end",
        "solver.rtol",
        "solver.atol",
        "robot.body.mass",
        "initial.yaw",
        "solver.dt_out",
    ];
    let mut text = String::from("preset = \"paper-case1\"\n[grid]\n");
    for a in axes {
        text.push_str(&format!("\"{a}\" = [{values}]\n"));
    }
    write(dir.path(), "big.toml", &text);
    let o = naxle(dir.path(), &["sweep", "big.toml", "--quiet"]);
    assert_usage_error(
        &o,
        &[
            "`t_end` (100)",
            "`solver.dt_out` (100)",
            "1000000000000 runs",
        ],
    );
    assert!(!dir.path().join("big.csv").exists());
}

#[test]
fn torque_mistakes_are_named_by_check_and_run() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let head = "robot = \"paper\"\nsurface = \"ice\"\nt_end = 0.1\n";
    let cases: &[(&str, &[&str])] = &[
        (
            "[torque]\npreset = \"paper\"\nfoo = 1\n",
            &[
                "unknown field `foo` in `torque`",
                "`preset` or `schedule`",
                "line 6",
                "foo = 1",
            ],
        ),
        (
            "[torque]\nschedule = [[0.0, [1, 1, 1, 1]], [1.0, [1, 1, 1, 1]], [2.0, \"x\"]]\n",
            &[
                "`torque.schedule[2][1]`",
                "string \"x\"",
                "list of wheel torques",
            ],
        ),
        (
            "[torque]\nschedule = [[0.0, [1, 1, \"a\", 1]]]\n",
            &["`torque.schedule[0][1][2]`", "string \"a\"", "a number"],
        ),
        (
            "[torque]\nschedule = [[0.0]]\n",
            &["`torque.schedule[0]` has 1 item; expected 2"],
        ),
        (
            "torque = 7\n",
            &["integer `7`", "torque preset name (`paper`)"],
        ),
        (
            "[torque]\npreset = 7\n",
            &["integer `7`", "`torque.preset`"],
        ),
    ];
    for (i, (torque, needles)) in cases.iter().enumerate() {
        let file = write(d, &format!("t{i}.toml"), &format!("{head}{torque}"));
        for sub in ["check", "run"] {
            let o = naxle(
                d,
                &[sub, &file, "-o", "never.mcap"][..if sub == "run" { 4 } else { 2 }],
            );
            assert_usage_error(&o, needles);
            assert!(!stderr(&o).contains("untagged"), "{}", stderr(&o));
        }
    }
    assert!(mcap_files(d).is_empty());
    // The accepted forms still run.
    for torque in [
        "torque = \"paper\"\n",
        "[torque]\npreset = \"paper\"\n",
        "[torque]\nschedule = [[0.0, [1, 1, 1, 1]], [0.05, [2.0, 2.0, 0.0, 0.0]]]\n",
    ] {
        let file = write(d, "ok.toml", &format!("{head}{torque}"));
        let o = naxle(d, &["check", &file]);
        assert_eq!(o.status.code(), Some(0), "{torque}: {}", stderr(&o));
    }
}

#[test]
fn check_refuses_the_initial_state_that_run_refuses_with_the_same_message() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let head = "robot = \"paper\"\nsurface = \"ice\"\ntorque = \"paper\"\nt_end = 0.1\n[initial]\n";
    for (i, (initial, needles)) in [
        ("q = [0.0, 0.0, 0.1]\n", &["`initial.q`", "got 3"][..]),
        ("v = [0.0]\n", &["`initial.v`", "got 1"][..]),
        (
            "q = [0.0, 0.0, 0.1, 0.0, 0.0, nan, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]\n",
            &["`initial.q`"][..],
        ),
    ]
    .into_iter()
    .enumerate()
    {
        let file = write(d, &format!("i{i}.toml"), &format!("{head}{initial}"));
        let check = naxle(d, &["check", &file]);
        let run = naxle(d, &["run", &file, "-o", "never.mcap", "--quiet"]);
        assert_usage_error(&check, needles);
        assert_usage_error(&run, needles);
        assert_eq!(stderr(&check), stderr(&run), "the same message");
        for o in [&check, &run] {
            assert!(!stderr(o).contains("q0") && !stderr(o).contains("v0"), "{}", stderr(o));
        }
    }
    assert!(mcap_files(d).is_empty());
}

#[test]
fn drive_scenarios_run_check_and_refuse_bad_gains() {
    let dir = tempfile::tempdir().unwrap();
    let o = naxle(dir.path(), &["presets"]);
    for name in ["square-gravel", "square-ice"] {
        assert!(stdout(&o).contains(name), "{name} in {}", stdout(&o));
    }
    let text = "robot = \"paper\"\nsurface = \"loose_gravel\"\nt_end = 0.2\n\n[drive]\n\
                controller = \"twist\"\nkp = 0.05\nki = 1.0\ntau_max = 1.5\nchi = 1.2\n\
                schedule = [[0.0, 0.5, 0.0], [0.1, 0.0, 1.0]]\n";
    let p = write(dir.path(), "drive.toml", text);
    let o = naxle(dir.path(), &["check", &p]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let printed = stdout(&o);
    assert!(
        printed.contains("[drive]") && printed.contains("controller = \"twist\""),
        "{printed}"
    );
    let o = naxle(dir.path(), &["run", &p, "-q", "-o", "drive.mcap"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let rec = naxle_mcap::read_recording(dir.path().join("drive.mcap")).unwrap();
    assert_eq!(
        rec.metadata["torque"]["controller"], "twist",
        "{}",
        rec.metadata
    );
    assert_eq!(rec.metadata["torque"]["chi"], 1.2);
    // The controller's torques are recorded and within the limit.
    assert!(rec.trajectory.tau.iter().all(|t| t.abs() <= 1.5));
    assert!(rec.trajectory.tau.iter().any(|t| t.abs() > 0.0));
    let o = naxle(
        dir.path(),
        &[
            "run",
            "--preset",
            "square-gravel",
            "--t-end",
            "0.1",
            "-q",
            "-o",
            "sq.mcap",
        ],
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));

    let bad = write(
        dir.path(),
        "bad.toml",
        &text.replace("kp = 0.05", "kp = -0.05"),
    );
    for cmd in ["check", "run"] {
        let o = naxle(
            dir.path(),
            &[cmd, &bad, "-o", "bad.mcap"][..if cmd == "run" { 4 } else { 2 }],
        );
        assert_usage_error(&o, &["`drive.kp`", "-0.05"]);
    }
    assert!(!dir.path().join("bad.mcap").exists());
    let both = write(
        dir.path(),
        "both.toml",
        &text.replace("t_end = 0.2", "t_end = 0.2\ntorque = \"paper\""),
    );
    assert_usage_error(
        &naxle(dir.path(), &["check", &both]),
        &["`torque` or `drive`"],
    );
}

/// `--patches FILE` replaces the scenario's surface patches (TOML `[[surface_patch]]` tables or
/// JSON); a bad patch exits 2 naming the field, and nothing is written.
#[test]
fn patches_files_replace_the_scenarios_patches() {
    let dir = tempfile::tempdir().unwrap();
    write(
        dir.path(),
        "ice.toml",
        "[[surface_patch]]\nsurface = \"ice\"\nregion = { kind = \"half_plane\", point = [0.0, 0.0], normal = [0.0, 1.0] }\n",
    );
    write(
        dir.path(),
        "ice.json",
        r#"[{"surface": "ice", "region": {"kind": "circle", "center": [0.5, 0.0], "radius": 0.3}}]"#,
    );
    for file in ["ice.toml", "ice.json"] {
        let o = naxle(
            dir.path(),
            &[
                "run",
                "--preset",
                "ridge",
                "--patches",
                file,
                "--t-end",
                "0.2",
                "-o",
                "p.mcap",
            ],
        );
        assert_eq!(o.status.code(), Some(0), "{file}: {}", stderr(&o));
        assert!(dir.path().join("p.mcap").is_file());
    }
    write(
        dir.path(),
        "bad.toml",
        "[[surface_patch]]\nsurface = \"ice\"\nregion = { kind = \"circle\", center = [0.0, 0.0], radius = -1.0 }\n",
    );
    let o = naxle(
        dir.path(),
        &[
            "run",
            "--preset",
            "ridge",
            "--patches",
            "bad.toml",
            "-o",
            "x.mcap",
        ],
    );
    assert_usage_error(&o, &["surface_patch[0].region.radius"]);
    write(
        dir.path(),
        "sand.json",
        r#"{"surface_patch": [{"surface": "sand", "region": {"kind": "circle", "center": [0, 0], "radius": 1}}]}"#,
    );
    let o = naxle(
        dir.path(),
        &[
            "run",
            "--preset",
            "ridge",
            "--patches",
            "sand.json",
            "-o",
            "x.mcap",
        ],
    );
    assert_usage_error(&o, &["surface_patch[0].surface", "sand"]);
    assert!(!dir.path().join("x.mcap").exists());
}

#[test]
fn run_records_the_sensor_tables_on_their_topics() {
    let dir = tempfile::tempdir().unwrap();
    let text = r#"robot = "paper"
surface = "loose_gravel"
torque = "paper"
t_end = 0.2

[solver]
dt_out = 0.01

[[sensor]]
kind = "imu"
name = "imu"
rate = 100.0
gyro_noise_density = 0.0007

[[sensor]]
kind = "encoders"
name = "enc"
rate = 50.0
ticks_per_rev = 4096

[[sensor]]
kind = "odometry"
name = "odo"
encoders = "enc"

[[sensor]]
kind = "gnss"
name = "gps"
rate = 20.0
noise_horizontal = 0.02
outages = [[0.05, 0.1]]
"#;
    let scenario = write(dir.path(), "sensors.toml", text);
    let o = naxle(
        dir.path(),
        &["run", &scenario, "-o", "s.mcap", "--seed", "3", "--quiet"],
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let rec = naxle_mcap::read_recording(dir.path().join("s.mcap")).unwrap();
    // The run in memory with the same tables and seed measures the same, bit for bit.
    let config = naxle_core::ScenarioConfig::from_toml_str(text, "sensors.toml").unwrap();
    let sc = config.build().unwrap();
    let suite = sc.sensor_suite(3).unwrap().unwrap();
    let out = naxle_core::simulate_with_sensors(
        &sc.model,
        &sc.world,
        sc.torque_input(),
        &sc.options,
        suite,
    )
    .unwrap();
    let logs = out.sensors.unwrap();
    assert_eq!(rec.sensors.len(), 4);
    for (got, want) in rec.sensors.iter().zip(&logs) {
        assert_eq!(got.name, want.name);
        let bits = |xs: &[f64]| xs.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&got.t), bits(&want.t), "{}", got.name);
        for c in 0..want.values.len() {
            assert_eq!(bits(&got.values[c]), bits(&want.values[c]), "{}", got.name);
            assert_eq!(bits(&got.truth[c]), bits(&want.truth[c]), "{}", got.name);
        }
        let topic = format!("/naxle/sensors/{}", want.name);
        assert_eq!(rec.count(&topic), want.len() as u64, "{topic}");
    }
    assert_eq!(rec.count("/naxle/sensors/imu"), 21);
    assert_eq!(rec.count("/naxle/sensors/gps"), 5);
    assert_eq!(rec.count("/naxle/sensors/odo/pose"), 11);
    assert_eq!(rec.metadata["sensors"][1]["kind"], "encoders");
    // Another seed, other noise.
    let o = naxle(
        dir.path(),
        &["run", &scenario, "-o", "t.mcap", "--seed", "4", "--quiet"],
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let other = naxle_mcap::read_recording(dir.path().join("t.mcap")).unwrap();
    assert_ne!(other.sensors[0].values, rec.sensors[0].values);
    // A sensor period off the output grid is bad input, before anything is written.
    let off = write(
        dir.path(),
        "off.toml",
        &text.replace("rate = 20.0", "rate = 30.0"),
    );
    let o = naxle(dir.path(), &["run", &off, "-o", "off.mcap", "--quiet"]);
    assert_usage_error(&o, &["sensor[3].rate", "dt_out"]);
    assert!(!dir.path().join("off.mcap").exists());
}
