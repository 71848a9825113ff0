//! Parity of the solver options across the command-line front ends: every option of
//! `naxle_core::SOLVER_OPTIONS` is set to a non-default value through a scenario file, a
//! `naxle run` flag, a sweep's `[base]` table and a sweep's `[grid]` path `solver.<name>`, and
//! each time the run must come out different from the same run without it (the value reached
//! the integrator, not only the configuration). The Python front ends have the same test in
//! `python/tests/test_solver_options.py`.

mod common;

use std::path::Path;
use std::process::Output;

use common::naxle;
use naxle_core::{ScenarioConfig, SOLVER_OPTIONS};
use serde_json::{json, Value};

const T_END: f64 = 0.05;

/// How to show that option `name` reached the run: the settings it needs to take effect
/// (`dt` is a step of RK4 only), a non-default value, and a check of the run with it against the
/// run without it.
struct Case {
    context: Settings,
    value: Value,
    check: fn(&Observed, &Observed),
}

fn case(name: &str) -> Case {
    let rk45 = Vec::new;
    match name {
        "method" => Case {
            context: rk45(),
            value: json!("rk4"),
            // The fixed step 1e-4 s: 500 steps, 4 evaluations each and one at the start.
            check: |_, got| assert_eq!((got.accepted, got.rhs), (500, 2001), "{got:?}"),
        },
        "rtol" => Case {
            context: rk45(),
            value: json!(1e-9),
            check: |base, got| assert!(got.accepted > base.accepted, "{base:?} {got:?}"),
        },
        "atol" => Case {
            context: rk45(),
            value: json!(1e-14),
            check: |base, got| assert!(got.accepted > base.accepted, "{base:?} {got:?}"),
        },
        "h0" => Case {
            context: rk45(),
            value: json!(1e-9),
            // No automatic initial step: its right-hand-side evaluation is saved, and the tiny
            // first step changes the step sequence.
            check: |base, got| assert_ne!(got, base),
        },
        "h_max" => Case {
            context: rk45(),
            value: json!(1e-4),
            check: |base, got| {
                assert!(
                    got.accepted >= 500 && got.accepted > base.accepted,
                    "{got:?}"
                )
            },
        },
        "dt" => Case {
            context: vec![("method", json!("rk4"))],
            value: json!(2.5e-4),
            check: |_, got| assert_eq!((got.accepted, got.rhs), (200, 801), "{got:?}"),
        },
        "max_steps" => Case {
            context: rk45(),
            value: json!(10),
            check: |base, got| {
                assert!(base.error.is_none(), "{base:?}");
                let e = got.error.as_deref().unwrap_or("");
                assert!(e.contains("too many steps"), "{got:?}");
            },
        },
        "dt_out" => Case {
            context: rk45(),
            value: json!(0.01),
            check: |base, got| {
                assert_eq!(got.accepted, base.accepted, "the output grid moves no step");
                match (got.samples, base.samples) {
                    (Some(g), Some(b)) => assert_eq!((g, b), (6, 51)),
                    // A sweep row has no sample count; the grid shows in the maxima over samples.
                    _ => assert_ne!(got.metrics, base.metrics),
                }
            },
        },
        other => panic!(
            "solver option `{other}` has no parity case in {}: add one",
            file!()
        ),
    }
}

/// Solver settings `(name, value)`.
type Settings = Vec<(&'static str, Value)>;

/// What a run shows of itself.
#[derive(Debug, PartialEq)]
struct Observed {
    samples: Option<usize>,
    accepted: u64,
    rejected: u64,
    rhs: u64,
    error: Option<String>,
    /// A sweep row's float metrics but `wall_time`, as text.
    metrics: Vec<String>,
}

/// The end-of-run summary of `naxle run` (exit 0, or 1 for a failed run).
fn observe_run(o: &Output) -> Observed {
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    let code = o.status.code();
    assert!(code == Some(0) || code == Some(1), "{code:?}: {err}");
    let samples = err
        .split(" samples)")
        .next()
        .and_then(|head| head.rsplit('(').next())
        .and_then(|n| n.trim().parse().ok());
    let line = err
        .lines()
        .find(|l| l.trim_start().starts_with("solver "))
        .unwrap_or_else(|| panic!("no solver line in: {err}"));
    let numbers: Vec<u64> = line
        .split(|c: char| !c.is_ascii_digit())
        .filter_map(|w| w.parse().ok())
        .collect();
    assert_eq!(numbers.len(), 3, "{line}");
    Observed {
        samples,
        accepted: numbers[0],
        rejected: numbers[1],
        rhs: numbers[2],
        error: (code == Some(1)).then(|| err.lines().next().unwrap_or("").to_owned()),
        metrics: Vec::new(),
    }
}

/// The one row of a sweep's CSV.
fn observe_sweep(dir: &Path, sweep_file: &str) -> Observed {
    let o = naxle(dir, &["sweep", sweep_file, "-o", "rows.csv", "--quiet"]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let text = std::fs::read_to_string(dir.join("rows.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let row: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert!(lines.next().is_none(), "one row: {text}");
    let col = |name: &str| {
        let i = header.iter().position(|h| *h == name).unwrap();
        row[i]
    };
    let int = |name: &str| col(name).parse::<u64>().unwrap();
    let error = col("error");
    Observed {
        samples: None,
        accepted: int("accepted_steps"),
        rejected: int("rejected_steps"),
        rhs: int("rhs_evaluations"),
        error: (!error.is_empty()).then(|| error.to_owned()),
        metrics: naxle_core::sweep::FLOAT_METRICS
            .iter()
            .filter(|m| **m != "wall_time")
            .map(|m| col(m).to_owned())
            .collect(),
    }
}

/// The short paper-case1 scenario (JSON form) with `settings` in its `[solver]` table.
fn scenario(settings: &[(&str, Value)]) -> Value {
    let mut config = ScenarioConfig::preset("paper-case1").unwrap();
    config.t_end = T_END;
    let mut value = serde_json::to_value(&config).unwrap();
    for (name, v) in settings {
        value["solver"][*name] = v.clone();
    }
    value
}

fn toml_text(value: &Value) -> String {
    toml::to_string(value).unwrap()
}

fn flag_value(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// The run of every command-line front end with `settings` (a scenario file, flags, a sweep's
/// `[base]`, a sweep's `[grid]` over the base without them), each observed.
fn front_ends(
    dir: &Path,
    context: &[(&str, Value)],
    extra: Option<(&str, &Value)>,
) -> Vec<(&'static str, Observed)> {
    let mut all: Vec<(&str, Value)> = context.to_vec();
    if let Some((name, v)) = extra {
        all.push((name, v.clone()));
    }
    // A scenario file.
    std::fs::write(dir.join("file.toml"), toml_text(&scenario(&all))).unwrap();
    let file = observe_run(&naxle(dir, &["run", "file.toml", "-o", "file.mcap"]));
    // Flags over a file without them.
    std::fs::write(dir.join("plain.toml"), toml_text(&scenario(&[]))).unwrap();
    let mut args: Vec<String> = ["run", "plain.toml", "-o", "flags.mcap"]
        .map(String::from)
        .to_vec();
    for (name, v) in &all {
        args.push(format!("--{}", name.replace('_', "-")));
        args.push(flag_value(v));
    }
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let flags = observe_run(&naxle(dir, &args));
    // A sweep's [base] table, one empty-valued grid axis.
    let base = json!({ "base": scenario(&all), "grid": { "t_end": [T_END] } });
    std::fs::write(dir.join("base_sweep.toml"), toml_text(&base)).unwrap();
    let sweep_base = observe_sweep(dir, "base_sweep.toml");
    // A sweep's grid paths `solver.<name>` over a base file without them.
    let mut grid = serde_json::Map::new();
    grid.insert("t_end".into(), json!([T_END]));
    for (name, v) in &all {
        grid.insert(format!("solver.{name}"), json!([v]));
    }
    let paths = json!({ "base": "plain.toml", "grid": grid });
    std::fs::write(dir.join("path_sweep.toml"), toml_text(&paths)).unwrap();
    let sweep_path = observe_sweep(dir, "path_sweep.toml");
    vec![
        ("scenario file", file),
        ("naxle run flag", flags),
        ("sweep [base]", sweep_base),
        ("sweep grid path", sweep_path),
    ]
}

#[test]
fn every_solver_option_reaches_the_run_from_every_cli_front_end() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // The runs without the option, per context (settings the option needs, e.g. rk4 for `dt`).
    let mut baselines: Vec<(Settings, Vec<(&str, Observed)>)> = Vec::new();
    for option in SOLVER_OPTIONS {
        let case = case(option.name);
        assert_ne!(
            case.value,
            option.default_value(),
            "{}: the test value must not be the default",
            option.name
        );
        if !baselines.iter().any(|(c, _)| *c == case.context) {
            let observed = front_ends(d, &case.context, None);
            baselines.push((case.context.clone(), observed));
        }
        let (_, base) = baselines.iter().find(|(c, _)| *c == case.context).unwrap();
        let got = front_ends(d, &case.context, Some((option.name, &case.value)));
        for ((front, b), (_, g)) in base.iter().zip(&got) {
            eprintln!("{} via {front}: {g:?} (without it: {b:?})", option.name);
            (case.check)(b, g);
        }
        // The runs agree across the front ends (the sweeps have no sample count).
        for (front, g) in &got[1..] {
            let first = &got[0].1;
            assert_eq!(
                (g.accepted, g.rejected, g.rhs, g.error.is_some()),
                (
                    first.accepted,
                    first.rejected,
                    first.rhs,
                    first.error.is_some()
                ),
                "{} via {front} differs from the scenario file",
                option.name
            );
        }
    }
}

#[test]
fn every_solver_option_has_a_flag_with_the_cores_help() {
    let o = naxle(Path::new("."), &["run", "--help"]);
    let help = String::from_utf8_lossy(&o.stdout).into_owned();
    assert_eq!(o.status.code(), Some(0));
    for option in SOLVER_OPTIONS {
        let flag = option.flag();
        assert!(help.contains(&format!("{flag} <")), "no {flag} in: {help}");
    }
    assert!(help.contains("an automatic initial step"), "{help}");
}

#[test]
fn invalid_solver_values_are_rejected_by_the_one_check() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("plain.toml"), toml_text(&scenario(&[]))).unwrap();
    for (flag, value, needle) in [
        (
            "--rtol",
            "0",
            "invalid parameter `solver.rtol` = 0: must be finite and > 0",
        ),
        (
            "--atol",
            "-1",
            "invalid parameter `solver.atol` = -1: must be finite and >= 0",
        ),
        (
            "--h0",
            "0",
            "invalid parameter `solver.h0` = 0: must be finite and > 0",
        ),
        (
            "--h-max",
            "-0.1",
            "invalid parameter `solver.h_max` = -0.1: must be > 0",
        ),
        (
            "--dt",
            "0",
            "invalid parameter `solver.dt` = 0: must be finite and > 0",
        ),
        (
            "--max-steps",
            "0",
            "invalid parameter `solver.max_steps` = 0: must be >= 1",
        ),
        (
            "--dt-out",
            "-1",
            "invalid parameter `solver.dt_out` = -1: must be finite and > 0",
        ),
        (
            "--method",
            "euler",
            "unknown method `euler`; expected one of: rk45, rk4, implicit, implicit_euler, rodas",
        ),
    ] {
        let arg = format!("{flag}={value}");
        let o = naxle(d, &["run", "plain.toml", "-o", "x.mcap", &arg]);
        let err = String::from_utf8_lossy(&o.stderr).into_owned();
        assert_eq!(o.status.code(), Some(2), "{flag}: {err}");
        assert!(err.contains(needle), "{flag}: {err}");
        assert!(!d.join("x.mcap").exists(), "{flag}: no file written");
        // The same value in a file: the same message, from `naxle check` too.
        let name = flag.trim_start_matches("--").replace('-', "_");
        let v: Value = serde_json::from_str(value).unwrap_or(json!(value));
        std::fs::write(d.join("bad.toml"), toml_text(&scenario(&[(&name, v)]))).unwrap();
        let o = naxle(d, &["check", "bad.toml"]);
        let err = String::from_utf8_lossy(&o.stderr).into_owned();
        assert_eq!(o.status.code(), Some(2), "{flag}: {err}");
        assert!(err.contains(needle), "{flag} in a file: {err}");
    }
}

#[test]
fn an_rk4_step_beyond_the_stability_limit_is_warned_about() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let run = |dt: &str| {
        let o = naxle(
            d,
            &[
                "run",
                "--preset",
                "paper-case2",
                "--t-end",
                "0.01",
                "--method",
                "rk4",
                "--dt",
                dt,
                "-o",
                "x.mcap",
            ],
        );
        let err = String::from_utf8_lossy(&o.stderr).into_owned();
        (o.status.code(), err)
    };
    // Ice: the limit is 0.81 ms (the motor torsion).
    let (code, err) = run("0.001");
    assert!(
        err.contains(
            "warning: the RK4 step dt = 1 ms exceeds its linear stability limit of 0.81 ms"
        ),
        "{code:?} {err}"
    );
    let (code, err) = run("0.0001");
    assert_eq!(code, Some(0), "{err}");
    assert!(!err.contains("warning"), "{err}");
}
