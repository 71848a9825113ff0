//! `naxle sweep`: run a grid of variations of a scenario in parallel and write one CSV row of
//! summary metrics per run.
//!
//! A sweep file (TOML) holds the base scenario — a `[base]` table in the format of `naxle run`
//! files, `base = "scenario.toml"` (relative to the sweep file), or `preset = "paper-case1"` —
//! and a `[grid]` table of dotted configuration paths to lists of values:
//!
//! ```toml
//! preset = "paper-case1"
//! [grid]
//! surface = ["loose_gravel", "ice"]
//! "robot.body.mass" = [10.0, 12.0]
//! ```
//!
//! The runs are the cartesian product of the axes (first axis slowest). Exit 2 for an invalid
//! file or a path that is not in the configuration (nothing runs); a run that fails is a row
//! with its `error` and NaN metrics, and the exit code stays 0.
//!
//! The CSV is streamed: the header is written at once, each row as soon as it and the rows
//! before it have finished (in variation order), to a temporary file in the output's directory
//! ([`OutputFile`]) that is renamed into place at the end. SIGINT, SIGTERM and SIGHUP stop the
//! sweep: the running runs end as rows whose `error` says "interrupted at t = …", no new run
//! starts, the file (header and the rows that ran, a prefix of the grid) is renamed into place,
//! and the exit code is 130. A write error (a full disk) stops the sweep too: the temporary
//! file is removed and the exit code is 3.

use std::collections::BTreeMap;
use std::io::{BufWriter, IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Instant;

use anyhow::{anyhow, bail, Context, Result};
use clap::Args;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use naxle_core::sweep::{
    grid, run_sweep_with, SweepHooks, SweepRow, FLOAT_METRICS, INT_METRICS, NOT_RUN,
};
use naxle_core::{ScenarioConfig, StopFlag};
use naxle_mcap::OutputFile;
use serde::Deserialize;
use serde_json::Value;

use crate::Outcome;

/// Arguments of `naxle sweep`.
#[derive(Debug, Args)]
pub struct SweepArgs {
    /// Sweep file (TOML): `[base]` / `base = "file.toml"` / `preset = "..."`, and `[grid]`.
    pub sweep: PathBuf,
    /// Output CSV file [default: <sweep file stem>.csv in the current directory].
    #[arg(short, long, value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// Record every run to an MCAP file in this directory (created if missing): `run-<k>.mcap`
    /// for the CSV's row `k` (0-based, grid order), written in parallel like the runs.
    #[arg(long, value_name = "DIR")]
    pub record: Option<PathBuf>,
    /// Number of worker threads [default: the number of CPUs].
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
    pub threads: Option<u64>,
    /// No progress bar and no summary.
    #[arg(short, long)]
    pub quiet: bool,
}

/// The sweep file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SweepFile {
    /// A scenario table, or the path of a scenario file.
    base: Option<toml::Value>,
    /// A scenario preset.
    preset: Option<String>,
    /// Dotted paths to lists of values.
    #[serde(default)]
    grid: toml::Table,
}

/// The position in `text` of every leaf key of the `[grid]` table (dotted path → byte offset),
/// to keep the axes in file order (the parsed table sorts its keys).
fn grid_positions(text: &str) -> Vec<(String, usize)> {
    fn walk(t: &toml::de::DeTable<'_>, prefix: &str, out: &mut Vec<(String, usize)>) {
        for (k, v) in t.iter() {
            let path = if prefix.is_empty() {
                k.get_ref().to_string()
            } else {
                format!("{prefix}.{}", k.get_ref())
            };
            match v.get_ref() {
                toml::de::DeValue::Table(sub) => walk(sub, &path, out),
                _ => out.push((path, k.span().start)),
            }
        }
    }
    let mut out = Vec::new();
    if let Ok(doc) = toml::de::DeTable::parse(text) {
        for (k, v) in doc.get_ref().iter() {
            if k.get_ref() == "grid" {
                if let toml::de::DeValue::Table(t) = v.get_ref() {
                    walk(t, "", &mut out);
                }
            }
        }
    }
    out
}

/// Flattens nested tables of `[grid]` (an unquoted dotted key `robot.body.mass = [...]` is a
/// nested table in TOML) into dotted paths.
fn flatten(t: &toml::Table, prefix: &str, out: &mut Vec<(String, toml::Value)>) {
    for (k, v) in t {
        let path = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            toml::Value::Table(sub) => flatten(sub, &path, out),
            other => out.push((path, other.clone())),
        }
    }
}

fn to_json(v: &toml::Value) -> Value {
    serde_json::to_value(v).unwrap_or(Value::Null)
}

/// The base scenario as JSON, validated against the schema.
fn load_base(file: &SweepFile, path: &Path) -> Result<Value> {
    let label = path.display();
    let config: ScenarioConfig = match (&file.base, &file.preset) {
        (Some(_), Some(_)) => bail!("{label}: give `base` or `preset`, not both"),
        (None, None) => bail!(
            "{label}: no base scenario; give a [base] table, base = \"scenario.toml\", or \
             preset = \"NAME\" (see `naxle presets`)"
        ),
        (None, Some(name)) => {
            ScenarioConfig::preset(name).map_err(|e| anyhow!("{label}: `preset`: {e}"))?
        }
        (Some(toml::Value::String(file_name)), None) => {
            let scenario = path
                .parent()
                .unwrap_or_else(|| Path::new("."))
                .join(file_name);
            let text = naxle_core::config::read_config_text(&scenario).with_context(|| {
                format!(
                    "{label}: cannot read the base scenario file {}",
                    scenario.display()
                )
            })?;
            let shown = scenario.display().to_string();
            if scenario.extension().is_some_and(|e| e == "json") {
                ScenarioConfig::from_json_str(&text, &shown)
            } else {
                ScenarioConfig::from_toml_str(&text, &shown)
            }
            .map_err(|e| anyhow!("{e}"))?
        }
        (Some(table @ toml::Value::Table(_)), None) => {
            serde_json::from_value(to_json(table)).map_err(|e| anyhow!("{label}: [base]: {e}"))?
        }
        (Some(other), None) => bail!(
            "{label}: `base` must be a scenario table or the path of a scenario file, not {}",
            other.type_str()
        ),
    };
    config
        .build()
        .map_err(|e| anyhow!("{label}: the base scenario is invalid: {e}"))?;
    serde_json::to_value(&config).map_err(|e| anyhow!("{label}: {e}"))
}

fn axes(file: &SweepFile, path: &Path, text: &str) -> Result<Vec<(String, Vec<Value>)>> {
    let label = path.display();
    let mut entries = Vec::new();
    flatten(&file.grid, "", &mut entries);
    let positions = grid_positions(text);
    let position = |key: &str| {
        positions
            .iter()
            .find(|(p, _)| p == key)
            .map_or(usize::MAX, |(_, at)| *at)
    };
    entries.sort_by_key(|(key, _)| position(key));
    if entries.is_empty() {
        bail!("{label}: [grid] is missing or empty; give dotted paths with lists of values");
    }
    entries
        .iter()
        .map(|(key, values)| match values {
            toml::Value::Array(list) if !list.is_empty() => {
                Ok((key.clone(), list.iter().map(to_json).collect()))
            }
            toml::Value::Array(_) => bail!("{label}: [grid] `{key}` has no values"),
            other => bail!(
                "{label}: [grid] `{key}` must be a list of values, not a {}",
                other.type_str()
            ),
        })
        .collect()
}

/// A CSV field, quoted when needed.
fn csv_field(text: &str) -> String {
    if text.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_owned()
    }
}

fn value_text(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// A float in the shortest text that reads back to the same value; exponent form for very small
/// or large magnitudes, `NaN` for NaN.
fn number(x: f64) -> String {
    if x != 0.0 && x.is_finite() && (x.abs() < 1e-4 || x.abs() >= 1e16) {
        format!("{x:e}")
    } else {
        x.to_string()
    }
}

/// The header line of the CSV: the grid's paths, the metrics, `error`.
fn header_line(keys: &[String]) -> String {
    let header: Vec<String> = keys
        .iter()
        .map(|k| csv_field(k))
        .chain(FLOAT_METRICS.iter().map(|m| m.to_string()))
        .chain(INT_METRICS.iter().map(|m| m.to_string()))
        .chain(["error".to_string()])
        .collect();
    format!("{}\n", header.join(","))
}

/// The CSV line of one run.
fn row_line(keys: &[String], row: &SweepRow) -> String {
    let mut fields: Vec<String> = keys
        .iter()
        .map(|k| {
            row.overrides
                .iter()
                .find(|(p, _)| p == k)
                .map(|(_, v)| csv_field(&value_text(v)))
                .unwrap_or_default()
        })
        .collect();
    let m = &row.metrics;
    fields.extend(m.floats().iter().map(|(_, x)| number(*x)));
    fields.extend(m.ints().iter().map(|(_, n)| n.to_string()));
    fields.push(m.error.as_deref().map(csv_field).unwrap_or_default());
    format!("{}\n", fields.join(","))
}

/// Whether a row is one of a run that never started (the sweep was stopped first): such rows
/// are left out of the CSV.
fn never_ran(row: &SweepRow) -> bool {
    row.metrics.error.as_deref() == Some(NOT_RUN)
}

/// The CSV as it is written: the header at once, then the rows in variation order, each as soon
/// as it and every row before it have finished (runs finish out of order on several threads:
/// a row is held until the rows before it are written). Each batch is flushed to the file.
/// The first write error stops the sweep (`stop`) and is kept for the end.
struct CsvStream<'a> {
    keys: &'a [String],
    stop: &'a StopFlag,
    state: Mutex<StreamState>,
}

struct StreamState {
    out: BufWriter<OutputFile>,
    /// The index of the next row to write.
    next: usize,
    /// Rows that finished before a row ahead of them.
    held: BTreeMap<usize, String>,
    /// Rows written.
    written: usize,
    /// The first write error.
    error: Option<std::io::Error>,
}

impl StreamState {
    /// Writes the held rows from `next` on, as far as they go, and flushes.
    fn write_ready(&mut self) {
        if self.error.is_some() {
            return;
        }
        let mut wrote = false;
        while let Some(line) = self.held.remove(&self.next) {
            self.next += 1;
            if line.is_empty() {
                continue; // a run that never started
            }
            if let Err(e) = self.out.write_all(line.as_bytes()) {
                self.error = Some(e);
                return;
            }
            self.written += 1;
            wrote = true;
        }
        if wrote {
            if let Err(e) = self.out.flush() {
                self.error = Some(e);
            }
        }
    }
}

impl<'a> CsvStream<'a> {
    /// Creates the output (under a temporary name) and writes the header.
    fn create(output: &Path, keys: &'a [String], stop: &'a StopFlag) -> std::io::Result<Self> {
        let mut out = BufWriter::new(OutputFile::create(output)?);
        out.write_all(header_line(keys).as_bytes())?;
        out.flush()?;
        Ok(CsvStream {
            keys,
            stop,
            state: Mutex::new(StreamState {
                out,
                next: 0,
                held: BTreeMap::new(),
                written: 0,
                error: None,
            }),
        })
    }

    fn state(&self) -> std::sync::MutexGuard<'_, StreamState> {
        // A panic while the lock was held cannot leave the state half-changed in a way that
        // matters here: go on with it.
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Row `i` has finished (from a worker thread).
    fn row(&self, i: usize, row: &SweepRow) {
        let line = if never_ran(row) {
            String::new()
        } else {
            row_line(self.keys, row)
        };
        let mut state = self.state();
        state.held.insert(i, line);
        state.write_ready();
        if state.error.is_some() {
            self.stop.stop();
        }
    }

    /// Writes the rows that did not come through [`CsvStream::row`] (never started, or lost to
    /// a panic), in order, and moves the file into place. Returns the path and the number of
    /// rows written.
    fn finish(self, rows: &[SweepRow]) -> std::io::Result<(PathBuf, usize)> {
        let mut state = self.state.into_inner().unwrap_or_else(|p| p.into_inner());
        let keys = self.keys;
        for (i, row) in rows.iter().enumerate().skip(state.next) {
            state.held.entry(i).or_insert_with(|| {
                if never_ran(row) {
                    String::new()
                } else {
                    row_line(keys, row)
                }
            });
        }
        state.write_ready();
        if let Some(e) = state.error.take() {
            return Err(e);
        }
        let written = state.written;
        let file = state.out.into_inner().map_err(|e| e.into_error())?;
        Ok((file.persist()?, written))
    }
}

/// `naxle sweep`.
pub fn run(args: SweepArgs) -> Result<Outcome> {
    let path = &args.sweep;
    let text = naxle_core::config::read_config_text(path)
        .with_context(|| format!("cannot read sweep file {}", path.display()))?;
    let file: SweepFile = toml::from_str(&text).map_err(|e| {
        anyhow!(
            "cannot parse {}: {}",
            path.display(),
            naxle_core::config::toml_message(&e)
        )
    })?;
    let base = load_base(&file, path)?;
    let axes = axes(&file, path, &text)?;
    let keys: Vec<String> = axes.iter().map(|(k, _)| k.clone()).collect();
    let variations = grid(axes).map_err(|e| anyhow!("{}: {e}", path.display()))?;
    // Check every path before the output file is created or anything runs.
    naxle_core::sweep::prepare_sweep(&base, &variations)
        .map_err(|e| anyhow!("{}: {e}", path.display()))?;

    let output = args.output.clone().unwrap_or_else(|| {
        let stem = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "sweep".into());
        PathBuf::from(format!("{stem}.csv"))
    });
    let base_file = match &file.base {
        Some(toml::Value::String(name)) => {
            Some(path.parent().unwrap_or_else(|| Path::new(".")).join(name))
        }
        _ => None,
    };
    let mut inputs = vec![("sweep file", path.as_path())];
    if let Some(base_file) = &base_file {
        inputs.push(("base scenario file", base_file.as_path()));
    }
    super::run::check_output_dir(&output)?;
    super::run::check_output_not_input(&output, &inputs)?;
    // SIGINT, SIGTERM and SIGHUP stop the sweep: the running runs end as interrupted rows, no
    // new run starts, and the CSV of the rows that ran is moved into place.
    let stop = crate::stop_on_signals();
    let csv = CsvStream::create(&output, &keys, &stop)
        .with_context(|| format!("cannot write {}", output.display()))?;
    let threads = args
        .threads
        .map_or_else(naxle_core::sweep::default_threads, |t| t as usize);
    let n = variations.len();
    let bar = if args.quiet || !std::io::stderr().is_terminal() {
        ProgressBar::hidden()
    } else {
        let bar = ProgressBar::with_draw_target(Some(n as u64), ProgressDrawTarget::stderr());
        bar.set_style(
            ProgressStyle::with_template("{bar:40} {pos}/{len} runs, {elapsed} elapsed, ETA {eta}")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        bar
    };
    let start = Instant::now();
    let progress = |done: usize| bar.set_position(done as u64);
    let on_row = |i: usize, row: &SweepRow| csv.row(i, row);
    if let Some(dir) = &args.record {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("cannot create directory {}", dir.display()))?;
    }
    let digits = n.saturating_sub(1).to_string().len().max(4);
    let name = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "sweep".into());
    let record = |i: usize,
                  config: &ScenarioConfig,
                  sc: &naxle_core::Scenario|
     -> Result<Box<dyn naxle_core::sweep::RunObserver>, String> {
        let dir = args.record.as_deref().unwrap_or(Path::new("."));
        let file = dir.join(format!("run-{i:0digits$}.mcap"));
        let info = naxle_mcap::RunInfo::from_scenario(&format!("{name} run {i}"), config)
            .map_err(|e| format!("recording: {e}"))?;
        let recorder = naxle_mcap::McapRecorder::create(&file, &sc.model, &sc.world, info)
            .map_err(|e| format!("recording: {e}"))?;
        Ok(Box::new(recorder))
    };
    let rows = run_sweep_with(
        &base,
        &variations,
        threads,
        false,
        SweepHooks {
            progress: Some(&progress),
            on_row: Some(&on_row),
            stop: Some(&stop),
            observer: args.record.is_some().then_some(&record as _),
        },
    )
    .map_err(|e| anyhow!("{}: {e}", path.display()))?;
    bar.finish_and_clear();
    let (written_to, written) = csv
        .finish(&rows)
        .with_context(|| format!("cannot write {}", output.display()))?;
    let failed = rows
        .iter()
        .filter(|r| r.metrics.error.is_some() && !never_ran(r))
        .count();
    if stop.is_set() {
        eprintln!(
            "sweep stopped by a signal: {written} of {n} runs ran ({failed} failed or \
             interrupted); wrote them to {}",
            written_to.display()
        );
        return Ok(Outcome::Interrupted);
    }
    if !args.quiet {
        eprintln!(
            "{n} runs ({failed} failed) on {} threads in {:.2} s; wrote {}",
            threads.min(n.max(1)),
            start.elapsed().as_secs_f64(),
            written_to.display()
        );
    }
    Ok(Outcome::Success)
}
