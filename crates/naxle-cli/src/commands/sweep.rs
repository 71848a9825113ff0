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

use std::fmt::Write as _;
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{anyhow, bail, Context, Result};
use clap::Args;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use naxle_core::sweep::{grid, run_sweep_with_progress, SweepRow, FLOAT_METRICS, INT_METRICS};
use naxle_core::ScenarioConfig;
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
            let text = std::fs::read_to_string(&scenario).with_context(|| {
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

/// The CSV text: a header row, then one row per run.
fn render_csv(keys: &[String], rows: &[SweepRow]) -> String {
    let mut out = String::new();
    let header: Vec<String> = keys
        .iter()
        .map(|k| csv_field(k))
        .chain(FLOAT_METRICS.iter().map(|m| m.to_string()))
        .chain(INT_METRICS.iter().map(|m| m.to_string()))
        .chain(["error".to_string()])
        .collect();
    let _ = writeln!(out, "{}", header.join(","));
    for row in rows {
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
        let _ = writeln!(out, "{}", fields.join(","));
    }
    out
}

/// `naxle sweep`.
pub fn run(args: SweepArgs) -> Result<Outcome> {
    let path = &args.sweep;
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read sweep file {}", path.display()))?;
    let file: SweepFile =
        toml::from_str(&text).map_err(|e| anyhow!("cannot parse {}: {e}", path.display()))?;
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
    super::run::check_output_not_input(&output, &inputs)?;
    let mut out = std::fs::File::create(&output)
        .with_context(|| format!("cannot create {}", output.display()))?;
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
    let rows = run_sweep_with_progress(&base, &variations, threads, false, &|done| {
        bar.set_position(done as u64)
    })
    .map_err(|e| anyhow!("{}: {e}", path.display()))?;
    bar.finish_and_clear();
    out.write_all(render_csv(&keys, &rows).as_bytes())
        .and_then(|_| out.flush())
        .with_context(|| format!("cannot write {}", output.display()))?;
    if !args.quiet {
        let failed = rows.iter().filter(|r| r.metrics.error.is_some()).count();
        eprintln!(
            "{n} runs ({failed} failed) on {} threads in {:.2} s; wrote {}",
            threads.min(n.max(1)),
            start.elapsed().as_secs_f64(),
            output.display()
        );
    }
    Ok(Outcome::Success)
}
