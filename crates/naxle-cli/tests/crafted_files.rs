//! Crafted recordings through `naxle info`, `naxle export` and `naxle plot`: files whose
//! metadata and messages disagree (per-wheel arrays against `n_wheels`, names against `nq`,
//! topics with different sample counts) are refused with exit 2 and a message; odd but
//! consistent files (no coordinates, a single sample, no time span, NaN, infinite and huge
//! values, more wheels than a figure draws, no samples) are shown, exported and plotted; no
//! command ever panics. `export` gives topics whose names sanitize alike distinct files.
//!
//! The files are written by the small MCAP writer below (unchunked, without CRCs: the format
//! allows both), from messages made here or read back from a real recording.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use naxle_core::{run, ScenarioConfig};
use naxle_mcap::{read_recording, visit_messages, McapRecorder, RunInfo};
use serde_json::{json, Value};

// ---------------------------------------------------------------------------------------------
// A minimal MCAP writer.

/// A recording to write: topics (channel `i + 1`), messages `(topic index, log time, JSON)`,
/// metadata records `(name, entries)`.
#[derive(Clone, Debug, Default)]
struct Crafted {
    topics: Vec<String>,
    messages: Vec<(usize, u64, Vec<u8>)>,
    metadata: Vec<(String, BTreeMap<String, String>)>,
}

fn record(out: &mut Vec<u8>, opcode: u8, content: &[u8]) {
    out.push(opcode);
    out.extend_from_slice(&(content.len() as u64).to_le_bytes());
    out.extend_from_slice(content);
}

fn string(out: &mut Vec<u8>, s: &str) {
    out.extend_from_slice(&(s.len() as u32).to_le_bytes());
    out.extend_from_slice(s.as_bytes());
}

fn map(out: &mut Vec<u8>, entries: &BTreeMap<String, String>) {
    let mut body = Vec::new();
    for (k, v) in entries {
        string(&mut body, k);
        string(&mut body, v);
    }
    out.extend_from_slice(&(body.len() as u32).to_le_bytes());
    out.extend_from_slice(&body);
}

fn channel(out: &mut Vec<u8>, id: u16, topic: &str) {
    let mut c = Vec::new();
    c.extend_from_slice(&id.to_le_bytes());
    c.extend_from_slice(&0u16.to_le_bytes()); // no schema
    string(&mut c, topic);
    string(&mut c, "json");
    map(&mut c, &BTreeMap::new());
    record(out, 0x04, &c);
}

impl Crafted {
    /// The MCAP file: magic, header, channels, messages, metadata, data end; a summary section
    /// with the channels and the metadata indexes; footer, magic.
    fn bytes(&self) -> Vec<u8> {
        const MAGIC: &[u8] = b"\x89MCAP0\r\n";
        let mut out = MAGIC.to_vec();
        let mut header = Vec::new();
        string(&mut header, "");
        string(&mut header, "crafted");
        record(&mut out, 0x01, &header);
        for (i, topic) in self.topics.iter().enumerate() {
            channel(&mut out, i as u16 + 1, topic);
        }
        for (seq, (topic, log_time, data)) in self.messages.iter().enumerate() {
            let mut m = Vec::new();
            m.extend_from_slice(&(*topic as u16 + 1).to_le_bytes());
            m.extend_from_slice(&(seq as u32).to_le_bytes());
            m.extend_from_slice(&log_time.to_le_bytes());
            m.extend_from_slice(&log_time.to_le_bytes());
            m.extend_from_slice(data);
            record(&mut out, 0x05, &m);
        }
        let mut indexes = Vec::new();
        for (name, entries) in &self.metadata {
            let offset = out.len() as u64;
            let mut m = Vec::new();
            string(&mut m, name);
            map(&mut m, entries);
            record(&mut out, 0x0C, &m);
            indexes.push((offset, out.len() as u64 - offset, name.clone()));
        }
        record(&mut out, 0x0F, &0u32.to_le_bytes()); // data end, no CRC
        let summary_start = out.len() as u64;
        for (i, topic) in self.topics.iter().enumerate() {
            channel(&mut out, i as u16 + 1, topic);
        }
        for (offset, length, name) in indexes {
            let mut m = Vec::new();
            m.extend_from_slice(&offset.to_le_bytes());
            m.extend_from_slice(&length.to_le_bytes());
            string(&mut m, &name);
            record(&mut out, 0x0D, &m);
        }
        let mut footer = Vec::new();
        footer.extend_from_slice(&summary_start.to_le_bytes());
        footer.extend_from_slice(&0u64.to_le_bytes());
        footer.extend_from_slice(&0u32.to_le_bytes());
        record(&mut out, 0x02, &footer);
        out.extend_from_slice(MAGIC);
        out
    }

    fn topic(&mut self, name: &str) -> usize {
        match self.topics.iter().position(|t| t == name) {
            Some(i) => i,
            None => {
                self.topics.push(name.into());
                self.topics.len() - 1
            }
        }
    }

    fn push(&mut self, topic: &str, log_time: u64, message: &Value) {
        let i = self.topic(topic);
        self.messages
            .push((i, log_time, message.to_string().into_bytes()));
    }

    fn naxle_metadata(&mut self) -> &mut BTreeMap<String, String> {
        if !self.metadata.iter().any(|(n, _)| n == "naxle") {
            self.metadata.push(("naxle".into(), BTreeMap::new()));
        }
        let i = self
            .metadata
            .iter()
            .position(|(n, _)| n == "naxle")
            .unwrap();
        &mut self.metadata[i].1
    }

    fn set(&mut self, key: &str, value: Value) {
        let text = match value {
            Value::String(s) => s,
            other => other.to_string(),
        };
        self.naxle_metadata().insert(key.into(), text);
    }

    /// Removes the `n`-th message of `topic`.
    fn drop_message(&mut self, topic: &str, n: usize) {
        let t = self.topic(topic);
        let i = self
            .messages
            .iter()
            .enumerate()
            .filter(|(_, m)| m.0 == t)
            .nth(n)
            .map(|(i, _)| i)
            .unwrap();
        self.messages.remove(i);
    }

    /// Edits the JSON of the `n`-th message of `topic`.
    fn edit_message(&mut self, topic: &str, n: usize, edit: impl FnOnce(&mut Value)) {
        let t = self.topic(topic);
        let m = self
            .messages
            .iter_mut()
            .filter(|m| m.0 == t)
            .nth(n)
            .unwrap();
        let mut v: Value = serde_json::from_slice(&m.2).unwrap();
        edit(&mut v);
        m.2 = v.to_string().into_bytes();
    }
}

/// A naxle recording made here: `nq`, `nv`, `w` entries, named `q_i`/`theta_w_j`-style, one
/// sample per time of `ts`, value `value(k, i)` for entry `i` of sample `k` (`None`: `null`,
/// which the reader takes as NaN).
fn synthetic(
    q_names: Vec<String>,
    v_names: Vec<String>,
    w: usize,
    ts: &[Option<f64>],
    value: impl Fn(usize, usize) -> Option<f64>,
) -> Crafted {
    let (nq, nv) = (q_names.len(), v_names.len());
    let mut c = Crafted::default();
    c.set("scenario", json!("crafted"));
    c.set("nq", json!(nq));
    c.set("nv", json!(nv));
    c.set("n_wheels", json!(w));
    c.set("q_names", json!(q_names));
    c.set("v_names", json!(v_names));
    let row = |k: usize, n: usize, off: usize| -> Vec<Option<f64>> {
        (0..n).map(|i| value(k, off + i)).collect()
    };
    for (k, t) in ts.iter().enumerate() {
        let ns = t.map_or(0, naxle_mcap::time_ns);
        c.push(
            "/naxle/state",
            ns,
            &json!({"t": t, "q": row(k, nq, 0), "v": row(k, nv, nq), "tau": row(k, w, nq + nv)}),
        );
        c.push(
            "/naxle/energy",
            ns,
            &json!({"kinetic": value(k, 0), "potential": value(k, 1), "input_work": value(k, 2),
                    "dissipated": value(k, 3), "balance_residual": value(k, 4)}),
        );
        let wheels: Vec<Value> = (0..w)
            .map(|j| {
                json!({"normal_load": value(k, j), "lateral_slip": value(k, j + 1),
                       "longitudinal_slip": value(k, j + 2), "slip_velocity": value(k, j + 3)})
            })
            .collect();
        c.push("/naxle/wheels", ns, &json!({ "wheels": wheels }));
    }
    c
}

fn names(prefix: &str, n: usize) -> Vec<String> {
    (0..n).map(|i| format!("{prefix}_{i}")).collect()
}

/// A real recording (paper-case1, 5 samples), as a [`Crafted`] to edit: its messages and its
/// metadata read back with naxle's reader.
fn real() -> Crafted {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    let mut config = ScenarioConfig::preset("paper-case1").unwrap();
    config.t_end = 0.02;
    config.solver.dt_out = 0.005;
    let sc = config.build().unwrap();
    let info = RunInfo::from_scenario("paper-case1", &config).unwrap();
    // The viewer topics at every sample, and `/naxle/state` (the JSON files' exact record) from
    // the exact record of the recording: the layout of format 1, in JSON.
    let options = naxle_mcap::RecordOptions {
        view_rate: f64::INFINITY,
        ..Default::default()
    };
    let mut recorder =
        McapRecorder::create_with(&path, &sc.model, &sc.world, info, options).unwrap();
    let input = sc.torque_input();
    let summary = run(&sc.model, &sc.world, input, &sc.options, &mut recorder).unwrap();
    recorder.finish(&summary).unwrap();
    let rec = read_recording(&path).unwrap();
    let mut c = Crafted::default();
    let state = c.topic("/naxle/state");
    for t in &rec.topics {
        if t.topic != naxle_mcap::TRAJECTORY_TOPIC {
            c.topic(&t.topic);
        }
    }
    let tr = &rec.trajectory;
    let w = tr.n_wheels;
    for k in 0..tr.len() {
        let ns = (tr.t[k] * 1e9).round() as u64;
        let m = json!({
            "timestamp": {"sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000},
            "t": tr.t[k], "q": tr.q_at(k), "v": tr.v_at(k), "tau": &tr.tau[k * w..(k + 1) * w],
        });
        c.messages
            .push((state, ns, serde_json::to_vec(&m).unwrap()));
    }
    visit_messages(&path, |topic, log_time, data| {
        if topic != naxle_mcap::TRAJECTORY_TOPIC {
            let i = c.topic(topic);
            c.messages
                .push((i, log_time, serde_json::to_vec(data).unwrap()));
        }
        Ok(())
    })
    .unwrap();
    c.messages.sort_by_key(|m| m.1);
    // The metadata of a file without the exact record.
    let mut metadata = rec.metadata.clone();
    if let Some(m) = metadata.as_object_mut() {
        m.remove("world");
        m.remove("trajectory_columns");
    }
    for (k, v) in metadata.as_object().unwrap() {
        c.set(k, v.clone());
    }
    c
}

// ---------------------------------------------------------------------------------------------
// Running the commands.

struct Outcome {
    code: i32,
    stdout: String,
    stderr: String,
}

fn naxle(args: &[&str]) -> Outcome {
    let out = Command::new(env!("CARGO_BIN_EXE_naxle"))
        .args(args)
        .output()
        .unwrap();
    Outcome {
        code: out.status.code().unwrap_or(-1),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

fn write(dir: &Path, name: &str, c: &Crafted) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, c.bytes()).unwrap();
    path
}

/// What each command should do with a file.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Expect {
    /// Exit 0.
    Ok,
    /// Exit 2 with an `error:` line on stderr that contains the text.
    Refused(&'static str),
}

/// Runs `info`, `export` and `plot` on the file and checks each against its expectation, and
/// that none panicked.
fn check(dir: &Path, name: &str, c: &Crafted, expect: [Expect; 3]) {
    let file = write(dir, &format!("{name}.mcap"), c);
    let file = file.to_str().unwrap();
    let csv = dir.join(format!("{name}-csv"));
    let png = dir.join(format!("{name}-png"));
    let runs = [
        ("info", naxle(&["info", file])),
        (
            "export",
            naxle(&["export", file, "--csv", csv.to_str().unwrap()]),
        ),
        ("plot", naxle(&["plot", file, "-o", png.to_str().unwrap()])),
    ];
    for ((command, out), expect) in runs.iter().zip(expect) {
        let context = format!(
            "{name}: naxle {command}: exit {}\nstdout: {}\nstderr: {}",
            out.code, out.stdout, out.stderr
        );
        assert!(!out.stderr.contains("panicked"), "{context}");
        match expect {
            Expect::Ok => assert_eq!(out.code, 0, "{context}"),
            Expect::Refused(text) => {
                assert_eq!(out.code, 2, "{context}");
                assert!(out.stderr.starts_with("error: "), "{context}");
                assert!(out.stderr.contains(text), "{context}");
            }
        }
    }
    if expect[2] == Expect::Ok {
        let pngs = std::fs::read_dir(&png).unwrap().count();
        assert_eq!(pngs, 12, "{name}: {pngs} figures");
    }
}

const ALL_OK: [Expect; 3] = [Expect::Ok, Expect::Ok, Expect::Ok];

fn refused(text: &'static str) -> [Expect; 3] {
    [Expect::Refused(text); 3]
}

// ---------------------------------------------------------------------------------------------
// The cases.

#[test]
fn a_real_recording_rewritten_by_the_crafting_writer_is_read_as_it_was() {
    let dir = tempfile::tempdir().unwrap();
    let c = real();
    check(dir.path(), "real", &c, ALL_OK);
    let info = naxle(&["info", dir.path().join("real.mcap").to_str().unwrap()]);
    assert!(info.stdout.contains("5 samples"), "{}", info.stdout);
}

#[test]
fn recordings_whose_metadata_and_messages_disagree_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let base = real();
    let mut cases: Vec<(&str, Crafted, &'static str)> = Vec::new();

    // More names than entries of q: a name's index would point past q (the panic of `plot`).
    let mut c = base.clone();
    let mut q_names: Vec<String> = serde_json::from_str(&c.naxle_metadata()["q_names"]).unwrap();
    q_names.push("theta_w_4".into());
    c.set("q_names", json!(q_names));
    cases.push(("names_beyond_nq", c, "q_names"));

    let mut c = base.clone();
    c.set("v_names", json!(["x_dot"]));
    cases.push(("too_few_v_names", c, "v_names"));

    let mut c = base.clone();
    c.set("q_names", json!("theta_w_0"));
    cases.push(("names_not_a_list", c, "q_names"));

    // Per-wheel arrays against n_wheels.
    let mut c = base.clone();
    c.set("n_wheels", json!(1000));
    cases.push(("more_wheels_than_the_messages", c, "expected"));

    let mut c = base.clone();
    c.edit_message("/naxle/wheels", 2, |v| {
        v["wheels"].as_array_mut().unwrap().pop();
    });
    cases.push(("a_wheels_message_short_of_a_wheel", c, "wheels"));

    let mut c = base.clone();
    c.edit_message("/naxle/state", 1, |v| {
        v["q"].as_array_mut().unwrap().truncate(3);
    });
    cases.push(("a_state_message_with_a_short_q", c, "sizes"));

    // Topics with different sample counts.
    let mut c = base.clone();
    c.drop_message("/naxle/energy", 4);
    cases.push(("a_sample_without_its_energy", c, "disagree"));

    let mut c = base.clone();
    c.drop_message("/naxle/wheels", 0);
    cases.push(("a_sample_without_its_wheels", c, "disagree"));

    let mut c = base.clone();
    c.drop_message("/naxle/state", 2);
    cases.push(("energy_without_its_state", c, "disagree"));

    // Sizes that are no sizes, a message that is no JSON, no naxle metadata.
    let mut c = base.clone();
    c.set("nq", json!(-1));
    cases.push(("a_negative_nq", c, "nq"));

    let mut c = base.clone();
    c.set("nv", json!(1e300));
    cases.push(("a_huge_nv", c, "nv"));

    let mut c = base.clone();
    let t = c.topic("/naxle/state");
    c.messages.iter_mut().find(|m| m.0 == t).unwrap().2 = b"{\"t\": 0.0, \"q\": [".to_vec();
    cases.push((
        "a_state_message_that_is_not_json",
        c,
        "bad /naxle/state message",
    ));

    let mut c = base.clone();
    c.metadata[0].0 = "something.else".into();
    cases.push(("no_naxle_metadata", c, "not a naxle recording"));

    for (name, c, text) in &cases {
        check(dir.path(), name, c, refused(text));
    }
}

#[test]
fn odd_but_consistent_recordings_are_shown_exported_and_plotted() {
    let dir = tempfile::tempdir().unwrap();
    let ts3 = [Some(0.0), Some(0.5), Some(1.0)];
    let x = |k: usize, i: usize| Some((k * 7 + i) as f64 * 0.1);

    // No coordinates at all, and fewer than x, y, z (the path figure once indexed q[0..3]).
    let c = synthetic(vec![], vec![], 0, &ts3, x);
    check(dir.path(), "no_coordinates", &c, ALL_OK);
    let c = synthetic(vec!["x".into(), "y".into()], vec![], 1, &ts3, x);
    check(dir.path(), "two_coordinates", &c, ALL_OK);

    // Names absent: nothing to look up by name, the positions still plot.
    let mut c = synthetic(names("q", 6), names("v", 6), 2, &ts3, x);
    c.naxle_metadata().remove("q_names");
    c.naxle_metadata().remove("v_names");
    check(dir.path(), "no_names", &c, ALL_OK);

    // A single sample; no time span; times that are NaN.
    let c = synthetic(names("q", 6), vec![], 2, &[Some(0.25)], x);
    check(dir.path(), "one_sample", &c, ALL_OK);
    let c = synthetic(names("q", 6), vec![], 2, &[Some(1.0); 4], x);
    check(dir.path(), "no_time_span", &c, ALL_OK);
    let c = synthetic(names("q", 6), vec![], 2, &[None, Some(1.0), None], x);
    check(dir.path(), "nan_times", &c, ALL_OK);

    // NaN (null), the largest and smallest floats, huge spans and tiny ones.
    let extreme = |k: usize, i: usize| match (k + i) % 6 {
        0 => None,
        1 => Some(f64::MAX),
        2 => Some(-f64::MAX),
        3 => Some(1e300),
        4 => Some(5e-324),
        _ => Some(-1e-300),
    };
    let c = synthetic(
        names("theta_w", 6),
        names("theta_w_dot", 6),
        6,
        &ts3,
        extreme,
    );
    check(dir.path(), "extreme_values", &c, ALL_OK);
    let tiny = |k: usize, i: usize| Some(1e-300 * (1.0 + (k + i) as f64));
    let c = synthetic(names("q", 6), vec![], 2, &ts3, tiny);
    check(dir.path(), "tiny_values", &c, ALL_OK);
    let c = synthetic(
        names("q", 6),
        vec![],
        2,
        &[Some(1e15), Some(1e15 + 0.125)],
        |_, _| Some(1e15),
    );
    check(dir.path(), "large_offsets", &c, ALL_OK);
    // Every value NaN.
    let c = synthetic(names("q", 6), names("v", 6), 2, &ts3, |_, _| None);
    check(dir.path(), "all_nan", &c, ALL_OK);

    // More wheels than a figure draws.
    let c = synthetic(names("theta_w", 70), vec![], 70, &ts3, x);
    check(dir.path(), "seventy_wheels", &c, ALL_OK);
}

#[test]
fn recordings_without_samples_or_messages_are_told_apart() {
    let dir = tempfile::tempdir().unwrap();
    // Metadata only: shown; nothing to export or plot.
    let c = synthetic(names("q", 6), vec![], 2, &[], |_, _| Some(0.0));
    check(
        dir.path(),
        "no_messages",
        &c,
        [
            Expect::Ok,
            Expect::Refused("no messages"),
            Expect::Refused("no samples"),
        ],
    );
    // Messages of other topics only: exported; nothing to plot.
    let mut c = synthetic(names("q", 6), vec![], 2, &[], |_, _| Some(0.0));
    c.push("/tf", 5, &json!({"x": 1.0}));
    check(
        dir.path(),
        "no_samples",
        &c,
        [Expect::Ok, Expect::Ok, Expect::Refused("no samples")],
    );
}

#[test]
fn export_gives_topics_whose_names_sanitize_alike_files_of_their_own() {
    let dir = tempfile::tempdir().unwrap();
    let mut c = synthetic(names("q", 2), vec![], 1, &[Some(0.0), Some(1.0)], |k, _| {
        Some(k as f64)
    });
    c.push("/naxle_state", 7, &json!({"other": "a"}));
    c.push("/naxle_state", 8, &json!({"other": "b"}));
    c.push("/naxle_state", 9, &json!({"other": "c"}));
    c.push("/NAXLE/state", 10, &json!({"shouting": 1}));
    c.push("", 11, &json!({"empty": 1}));
    c.push("/", 12, &json!({"slash": 1}));
    let long = format!("/{}", "x".repeat(400));
    c.push(&long, 13, &json!({"long": 1}));
    let file = write(dir.path(), "collide.mcap", &c);
    let csv = dir.path().join("csv");
    let out = naxle(&[
        "export",
        file.to_str().unwrap(),
        "--csv",
        csv.to_str().unwrap(),
    ]);
    assert_eq!(out.code, 0, "{}", out.stderr);
    assert!(!out.stderr.contains("panicked"));
    let read = |name: &str| {
        std::fs::read_to_string(csv.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
    };
    // The first topic in channel order keeps the plain name, the others get -2, -3, ….
    let state = read("naxle_state.csv");
    assert!(state.starts_with("log_time_ns,q_0,q_1,t,"), "{state}");
    assert_eq!(state.lines().count(), 3, "{state}");
    let other = read("naxle_state-2.csv");
    assert_eq!(other, "log_time_ns,other\n7,a\n8,b\n9,c\n");
    assert_eq!(read("NAXLE_state-3.csv"), "log_time_ns,shouting\n10,1\n");
    assert_eq!(read("topic.csv"), "log_time_ns,empty\n11,1\n");
    assert_eq!(read("topic-2.csv"), "log_time_ns,slash\n12,1\n");
    assert_eq!(
        read(&format!("{}.csv", "x".repeat(200))),
        "log_time_ns,long\n13,1\n"
    );
    // Every table is listed with its file, and no file holds two topics.
    for name in [
        "naxle_state.csv",
        "naxle_state-2.csv",
        "NAXLE_state-3.csv",
        "topic-2.csv",
    ] {
        assert!(out.stdout.contains(name), "{name}: {}", out.stdout);
    }
    let files = std::fs::read_dir(&csv).unwrap().count();
    assert_eq!(files, 8, "{}", out.stdout); // 3 naxle topics, 5 others
                                            // The same file exports to the same names again.
    let again = naxle(&[
        "export",
        file.to_str().unwrap(),
        "--csv",
        csv.to_str().unwrap(),
    ]);
    assert_eq!(again.stdout, out.stdout);
}
