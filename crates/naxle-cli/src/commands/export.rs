//! `naxle export`: one CSV file per topic.

use std::collections::{BTreeMap, BTreeSet};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::PathBuf;

use anyhow::{anyhow, Context, Result};
use clap::Args;
use naxle_mcap::{visit_messages, McapError};
use serde_json::Value;

use crate::Outcome;

/// Arguments of `naxle export`.
#[derive(Debug, Args)]
pub struct ExportArgs {
    /// The MCAP recording.
    pub file: PathBuf,
    /// Directory for the CSV files (created if missing): `naxle_state.csv`, `tf.csv`, …
    #[arg(long, value_name = "DIR")]
    pub csv: PathBuf,
}

struct Table {
    path: PathBuf,
    out: BufWriter<File>,
    columns: Vec<String>,
    rows: u64,
}

/// A `/scene` update without the triangles and lines of its surface patches' entities
/// (`patch_<k>`).
fn without_patch_meshes(scene: &Value) -> Value {
    let mut scene = scene.clone();
    if let Some(entities) = scene.get_mut("entities").and_then(Value::as_array_mut) {
        for e in entities {
            let patch = e["id"].as_str().is_some_and(|id| id.starts_with("patch_"));
            if let (true, Some(e)) = (patch, e.as_object_mut()) {
                e.remove("triangles");
                e.remove("lines");
            }
        }
    }
    scene
}

/// `naxle export`.
pub fn run(args: ExportArgs) -> Result<Outcome> {
    // Read the file once before creating anything, so a bad file leaves no directory behind.
    let rec = naxle_mcap::read_recording(&args.file)?;
    // File names for the topics in channel order, so that the same recording always gives the
    // same names (topics first seen in the messages, if any, follow in message order).
    let mut names = CsvNames::default();
    for t in &rec.topics {
        if t.topic != naxle_mcap::TERRAIN_TOPIC {
            names.name(&t.topic);
        }
    }
    std::fs::create_dir_all(&args.csv)
        .with_context(|| format!("cannot create directory {}", args.csv.display()))?;
    let mut tables: BTreeMap<String, Table> = BTreeMap::new();
    let dir = args.csv.clone();
    visit_messages(&args.file, |topic, log_time, data| {
        // The terrain mesh (one message of thousands of vertices) is no table: its heights are
        // in the metadata's `terrain` and, under each wheel, in `naxle_wheels.csv`.
        if topic == naxle_mcap::TERRAIN_TOPIC {
            return Ok(());
        }
        // The exact record's blocks are written below as one table of the samples.
        if topic == naxle_mcap::TRAJECTORY_TOPIC {
            return Ok(());
        }
        let path = dir.join(names.name(topic));
        let io = |e: std::io::Error| McapError::Io {
            path: path.display().to_string(),
            source: e,
        };
        // The meshes of the surface patches in `/scene` (up to 65 536 triangles each) are no
        // table either: their entities keep their ids and metadata (kind, surfaces).
        let stripped;
        let value: &Value = if topic == "/scene" {
            stripped = without_patch_meshes(data);
            &stripped
        } else {
            data
        };
        let mut cells = Vec::new();
        flatten("", value, &mut cells);
        if !tables.contains_key(topic) {
            let file = File::create(&path).map_err(io)?;
            let columns: Vec<String> = cells.iter().map(|(k, _)| k.clone()).collect();
            let mut out = BufWriter::new(file);
            let header: Vec<String> = std::iter::once("log_time_ns".to_string())
                .chain(columns.iter().map(|c| csv_field(c)))
                .collect();
            writeln!(out, "{}", header.join(",")).map_err(io)?;
            tables.insert(
                topic.to_string(),
                Table {
                    path: path.clone(),
                    out,
                    columns,
                    rows: 0,
                },
            );
        }
        let table = tables.get_mut(topic).expect("inserted above");
        let row = csv_row(log_time, &table.columns, cells);
        writeln!(table.out, "{row}").map_err(io)?;
        table.rows += 1;
        Ok(())
    })?;
    let mut report = String::new();
    if rec
        .topics
        .iter()
        .any(|t| t.topic == naxle_mcap::TRAJECTORY_TOPIC)
    {
        let path = dir.join(names.name(naxle_mcap::TRAJECTORY_TOPIC));
        let rows = write_trajectory_table(&path, &rec)
            .with_context(|| format!("cannot write {}", path.display()))?;
        report.push_str(&format!(
            "{:<16} {rows:>8} rows → {} (every sample)\n",
            naxle_mcap::TRAJECTORY_TOPIC,
            path.display()
        ));
    }
    for (topic, mut t) in tables {
        t.out
            .flush()
            .with_context(|| format!("cannot write {}", t.path.display()))?;
        report.push_str(&format!(
            "{topic:<16} {:>8} rows → {}\n",
            t.rows,
            t.path.display()
        ));
    }
    if report.is_empty() {
        return Err(anyhow!(
            "{}: the recording has no messages",
            args.file.display()
        ));
    }
    crate::output::print(&report)?;
    Ok(Outcome::Success)
}

/// Writes the samples of `rec` (the exact record, with the recomputed per-wheel outputs) as one
/// table: `t`, `q.<name>`, `v.<name>`, `tau.<j>`, the energies and the balance residual, then
/// `<quantity>.<j>` for every per-wheel output; NaN as an empty cell. Returns the rows.
fn write_trajectory_table(path: &std::path::Path, rec: &naxle_mcap::Recording) -> Result<usize> {
    let t = &rec.trajectory;
    let name = |names: &[String], prefix: &str, k: usize| match names.get(k) {
        Some(n) => format!("{prefix}.{n}"),
        None => format!("{prefix}.{k}"),
    };
    let mut header = vec!["t".to_string()];
    header.extend((0..t.nq).map(|k| name(&rec.q_names, "q", k)));
    header.extend((0..t.nv).map(|k| name(&rec.v_names, "v", k)));
    header.extend((0..t.n_wheels).map(|j| format!("tau.{j}")));
    for e in [
        "kinetic",
        "potential",
        "input_work",
        "dissipated",
        "balance_residual",
    ] {
        header.push(e.into());
    }
    for q in naxle_core::WheelOutputs::QUANTITIES {
        header.extend((0..t.n_wheels).map(|j| format!("{}.{j}", q.name)));
    }
    let mut out = BufWriter::new(File::create(path)?);
    let header: Vec<String> = header.iter().map(|c| csv_field(c)).collect();
    writeln!(out, "{}", header.join(","))?;
    let cell = |x: f64| {
        if x.is_nan() {
            String::new()
        } else {
            format!("{x:?}")
        }
    };
    let w = t.n_wheels;
    for k in 0..t.len() {
        let mut row = vec![cell(t.t[k])];
        row.extend(t.q_at(k).iter().map(|&x| cell(x)));
        row.extend(t.v_at(k).iter().map(|&x| cell(x)));
        row.extend(t.tau[k * w..(k + 1) * w].iter().map(|&x| cell(x)));
        for x in [
            t.kinetic[k],
            t.potential[k],
            t.input_work[k],
            t.dissipated[k],
            rec.balance_residual[k],
        ] {
            row.push(cell(x));
        }
        for column in t.wheels.columns() {
            row.extend(column[k * w..(k + 1) * w].iter().map(|&x| cell(x)));
        }
        writeln!(out, "{}", row.join(","))?;
    }
    out.flush()?;
    Ok(t.len())
}

/// The longest stem [`csv_name`] gives, in bytes: with a `-N` suffix and `.csv`, a file name stays
/// under the 255 bytes file systems allow.
const MAX_STEM: usize = 200;

/// `/naxle/state` → `naxle_state.csv`: the topic without its leading `/`, every character but
/// ASCII letters, digits and `-` as `_` (so no name leaves the directory), at most [`MAX_STEM`]
/// bytes; `topic.csv` for an empty topic. Different topics may give one name: see [`CsvNames`].
pub fn csv_name(topic: &str) -> String {
    let stem: String = topic
        .trim_start_matches('/')
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' {
                c
            } else {
                '_'
            }
        })
        .take(MAX_STEM)
        .collect();
    format!("{}.csv", if stem.is_empty() { "topic" } else { &stem })
}

/// The CSV file name of each topic, unique within the directory: the topic's [`csv_name`], or,
/// when an earlier topic already has that name (`/naxle/state` and `/naxle_state` both give
/// `naxle_state.csv`), the name with `-2`, `-3`, … appended. Names are compared ignoring case,
/// so that no two files collide on a case-insensitive file system either. A topic keeps the name
/// it was given first, so the names depend only on the order topics are named in.
#[derive(Debug, Default)]
pub struct CsvNames {
    by_topic: BTreeMap<String, String>,
    /// The names given, lowercased.
    taken: BTreeSet<String>,
}

impl CsvNames {
    /// The file name of `topic` (the same on every call).
    pub fn name(&mut self, topic: &str) -> String {
        if let Some(name) = self.by_topic.get(topic) {
            return name.clone();
        }
        let first = csv_name(topic);
        let stem = first.trim_end_matches(".csv").to_string();
        let mut name = first;
        let mut k = 2u64;
        while self.taken.contains(&name.to_lowercase()) {
            name = format!("{stem}-{k}.csv");
            k += 1;
        }
        self.taken.insert(name.to_lowercase());
        self.by_topic.insert(topic.to_string(), name.clone());
        name
    }
}

/// Flattens a JSON value into `(column, text)` cells: objects as `a.b`, arrays as `q_0, q_1…`,
/// `null` (NaN) as an empty cell.
pub fn flatten(prefix: &str, v: &Value, out: &mut Vec<(String, String)>) {
    match v {
        Value::Object(map) => {
            for (k, x) in map {
                let name = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                flatten(&name, x, out);
            }
        }
        Value::Array(items) => {
            for (i, x) in items.iter().enumerate() {
                flatten(&format!("{prefix}_{i}"), x, out);
            }
        }
        Value::Null => out.push((prefix.into(), String::new())),
        Value::String(s) => out.push((prefix.into(), s.clone())),
        other => out.push((prefix.into(), other.to_string())),
    }
}

/// Quotes a CSV field when it needs it.
pub fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

fn csv_row(log_time: u64, columns: &[String], cells: Vec<(String, String)>) -> String {
    let mut by_name: BTreeMap<String, String> = cells.into_iter().collect();
    std::iter::once(log_time.to_string())
        .chain(
            columns
                .iter()
                .map(|c| csv_field(&by_name.remove(c).unwrap_or_default())),
        )
        .collect::<Vec<_>>()
        .join(",")
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn the_scene_table_has_no_patch_meshes() {
        let scene = json!({"entities": [
            {"id": "body", "cubes": [{"size": {"x": 1.0}}]},
            {"id": "patch_0", "metadata": [{"key": "kind", "value": "grid"}],
             "triangles": [{"points": [{"x": 1.0}]}], "lines": []},
        ]});
        let kept = without_patch_meshes(&scene);
        assert_eq!(kept["entities"][0], scene["entities"][0]);
        assert_eq!(
            kept["entities"][1],
            json!({"id": "patch_0", "metadata": [{"key": "kind", "value": "grid"}]})
        );
    }

    #[test]
    fn flattens_objects_and_arrays() {
        let mut cells = Vec::new();
        flatten(
            "",
            &json!({"t": 0.5, "q": [1.0, 2.0], "timestamp": {"sec": 0, "nsec": 5}, "x": null,
                    "wheels": [{"side": "right"}]}),
            &mut cells,
        );
        let names: Vec<&str> = cells.iter().map(|(k, _)| k.as_str()).collect();
        assert_eq!(
            names,
            [
                "q_0",
                "q_1",
                "t",
                "timestamp.nsec",
                "timestamp.sec",
                "wheels_0.side",
                "x"
            ]
        );
        assert_eq!(cells[0].1, "1.0");
        assert_eq!(cells[6].1, "");
    }

    #[test]
    fn names_and_quoting() {
        assert_eq!(csv_name("/naxle/state"), "naxle_state.csv");
        assert_eq!(csv_name("/tf"), "tf.csv");
        assert_eq!(csv_field("a,b"), "\"a,b\"");
        assert_eq!(csv_field("say \"hi\""), "\"say \"\"hi\"\"\"");
        let row = csv_row(7, &["a".into(), "b".into()], vec![("b".into(), "2".into())]);
        assert_eq!(row, "7,,2");
        assert_eq!(csv_name(""), "topic.csv");
        assert_eq!(csv_name("/../../etc/passwd"), "______etc_passwd.csv");
        assert_eq!(csv_name(&"x".repeat(1000)).len(), MAX_STEM + 4);
    }

    #[test]
    fn topics_that_sanitize_alike_get_distinct_names() {
        let mut names = CsvNames::default();
        assert_eq!(names.name("/naxle/state"), "naxle_state.csv");
        assert_eq!(names.name("/naxle_state"), "naxle_state-2.csv");
        assert_eq!(names.name("/naxle-state"), "naxle-state.csv");
        assert_eq!(names.name("naxle_state"), "naxle_state-3.csv");
        // A topic whose own name is a suffixed one, and one that differs only in case.
        assert_eq!(names.name("/naxle_state-2"), "naxle_state-2-2.csv");
        assert_eq!(names.name("/NAXLE/state"), "NAXLE_state-4.csv");
        // Asked again, a topic keeps its name.
        assert_eq!(names.name("/naxle_state"), "naxle_state-2.csv");
        assert_eq!(names.name(""), "topic.csv");
        assert_eq!(names.name("/"), "topic-2.csv");
    }
}
