//! Parameter sweeps: one base scenario, many variations of it, run in parallel, one row of
//! summary [`Metrics`] per run.
//!
//! A scenario is handled in its JSON form (a [`ScenarioConfig`] as a [`serde_json::Value`]:
//! `robot`, `surface`, `torque`, `solver`, `t_end`, `initial`). A variation is a list of
//! overrides `(dotted path, value)`, applied in order by [`apply_override`]: `surface = "ice"`,
//! `robot.body.mass = 12`, `solver.rtol = 1e-8`, `robot.axles.0 = 0.25`. A path that goes into a
//! preset name (`robot = "paper"`, `surface = "ice"`, `torque = "paper"`) first expands the preset
//! into its full table, so `robot.body.mass` works on the `paper` robot. Optional fields of the
//! schema that are absent (`surface.reference_load`, `robot.mount_z`, `solver.h_max`,
//! `initial.yaw`) can be set; a path that is not in the schema is an error naming the path.
//!
//! [`run_sweep`] checks every path of every variation before anything runs, then runs the jobs on
//! worker threads; a run that fails (a configuration made invalid by an override, or a solver
//! failure) gives a row with its error and NaN metrics and never stops the sweep.
//!
//! ```
//! use naxle_core::sweep::{grid, run_sweep};
//! use serde_json::json;
//! let base = json!({"robot": "paper", "surface": "loose_gravel", "torque": "paper",
//!                   "t_end": 0.05, "solver": {"dt_out": 0.01}});
//! let variations = grid(vec![
//!     ("surface".into(), vec![json!("loose_gravel"), json!("ice")]),
//!     ("robot.body.mass".into(), vec![json!(10.0), json!(-1.0)]),
//! ])
//! .unwrap();
//! let rows = run_sweep(&base, &variations, 2, false).unwrap();
//! assert_eq!(rows.len(), 4);
//! assert!(rows[0].metrics.error.is_none() && rows[0].metrics.x.is_finite());
//! assert!(rows[1].metrics.error.as_deref().unwrap().contains("body.mass"));
//! assert!(rows[1].metrics.x.is_nan());
//! ```

use std::ops::ControlFlow;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use serde::Serialize;
use serde_json::{Map, Value};

use crate::config::{RobotConfig, SurfaceTable};
use crate::error::{NaxleError, Result};
use crate::model::Model;
use crate::scenario::{ScenarioConfig, ScenarioInput};
use crate::simulate::{
    run, Figures, RunSummary, Sample, SampleObserver, SimOptions, StopFlag, Tee, Trajectory,
};
use crate::terrain::World;

/// One variation: overrides `(dotted path, value)`, applied in order.
pub type Variation = Vec<(String, Value)>;

fn path_error(path: &str, value: &Value, reason: impl Into<String>) -> NaxleError {
    NaxleError::InvalidParameter {
        name: path.into(),
        value: value.to_string(),
        reason: reason.into(),
    }
}

/// Expands a preset name at `key` of the top level into its table, so that a path can go into
/// it. Returns `Ok(false)` when `key` has no presets.
fn expand_preset(key: &str, node: &mut Value) -> Result<bool> {
    let Value::String(name) = node else {
        return Ok(false);
    };
    let table = match key {
        "robot" => RobotConfig::preset(name)?.to_json_value(),
        "surface" => serde_json::to_value(SurfaceTable::preset(name)?).unwrap_or(Value::Null),
        "torque" => serde_json::json!({ "preset": name }),
        _ => return Ok(false),
    };
    *node = table;
    Ok(true)
}

/// The name of the field of an `unknown field `name`` message of serde.
fn unknown_field(message: &str) -> Option<&str> {
    let rest = message.split("unknown field `").nth(1)?;
    rest.split('`').next()
}

/// Checks `config` against the schema after an override at `path`: an unknown key on the path is
/// an error naming the path; other problems (a value of the wrong type or out of range) are left
/// to the run, which reports them in its row.
fn check_schema(config: &Value, path: &str, segments: &[&str], value: &Value) -> Result<()> {
    if let Some(Value::Object(torque)) = config.get("torque") {
        for key in torque.keys() {
            if key != "preset" && key != "schedule" {
                return Err(path_error(
                    path,
                    value,
                    format!("`torque` has no key `{key}`; expected one of: preset, schedule"),
                ));
            }
        }
    }
    if let Err(e) = serde_json::from_value::<ScenarioConfig>(config.clone()) {
        let message = e.to_string();
        if let Some(field) = unknown_field(&message) {
            if segments.contains(&field) {
                return Err(path_error(
                    path,
                    value,
                    format!("no such configuration key: {message}"),
                ));
            }
        }
    }
    Ok(())
}

/// Sets the field at `path` (dotted; list entries by index, `robot.axles.0`) of a scenario
/// configuration to `value`. A path into a preset name expands the preset first. Errors:
/// [`NaxleError::InvalidParameter`] with `name` = the path when the path is empty, goes through
/// something that is not a table (or list), or names a key the schema does not have (the reason
/// lists the keys available); [`NaxleError::UnknownName`] for an unknown preset on the way.
pub fn apply_override(config: &mut Value, path: &str, value: Value) -> Result<()> {
    let segments: Vec<&str> = path.split('.').collect();
    if path.is_empty() || segments.iter().any(|s| s.is_empty()) {
        return Err(path_error(
            path,
            &value,
            "an override path is a dotted list of keys, e.g. `robot.body.mass`",
        ));
    }
    if !config.is_object() {
        return Err(path_error(
            path,
            &value,
            "the base configuration is not a table",
        ));
    }
    let last = segments.len() - 1;
    {
        let mut node: &mut Value = config;
        for (i, seg) in segments.iter().enumerate() {
            let here = segments[..i].join(".");
            let here = if here.is_empty() {
                "the configuration".to_owned()
            } else {
                format!("`{here}`")
            };
            if i == 1 {
                expand_preset(segments[0], node)?;
            }
            match node {
                Value::Object(map) => {
                    if i == last {
                        if i == 1 && segments[0] == "torque" {
                            // `preset` and `schedule` exclude each other.
                            map.remove(if *seg == "schedule" {
                                "preset"
                            } else {
                                "schedule"
                            });
                        }
                        map.insert((*seg).to_owned(), value.clone());
                        break;
                    }
                    // A missing table that the schema allows (e.g. `initial`, `solver`,
                    // `robot.particle`) is created; the schema check below catches the rest.
                    node = map
                        .entry((*seg).to_owned())
                        .or_insert_with(|| Value::Object(Map::new()));
                }
                Value::Array(list) => {
                    let len = list.len();
                    let index = seg.parse::<usize>().ok().filter(|k| *k < len).ok_or_else(|| {
                        path_error(
                            path,
                            &value,
                            format!("{here} is a list of {len} entries; `{seg}` is not an index 0..{len}"),
                        )
                    })?;
                    if i == last {
                        list[index] = value.clone();
                        break;
                    }
                    node = &mut list[index];
                }
                other => {
                    return Err(path_error(
                        path,
                        &value,
                        format!(
                            "{here} is {}, not a table: it has no key `{seg}`",
                            match other {
                                Value::String(s) => format!("the string {s:?}"),
                                v => format!("the value {v}"),
                            }
                        ),
                    ));
                }
            }
        }
    }
    check_schema(config, path, &segments, &value)
}

/// Applies every override of a variation to a copy of `base`.
pub fn apply_variation(base: &Value, variation: &[(String, Value)]) -> Result<Value> {
    let mut config = base.clone();
    for (path, value) in variation {
        apply_override(&mut config, path, value.clone())?;
    }
    Ok(config)
}

/// The most runs of one sweep: a grid whose cartesian product is larger is refused by
/// [`grid`] before anything is allocated, and [`prepare_sweep`] (so [`run_sweep`]) refuses
/// more variations. Each run of a sweep holds its full configuration in memory (kilobytes), so a
/// million runs are already gigabytes; split a larger study into several sweeps.
pub const MAX_SWEEP_RUNS: usize = 1_000_000;

/// The number of variations of the grid of `axes`, checked against [`MAX_SWEEP_RUNS`] with
/// overflow-checked multiplication (an axis without values makes it 0).
///
/// # Errors
/// [`NaxleError::InvalidParameter`] named `grid`, whose message lists the axes with their sizes
/// and the product.
pub fn grid_size(axes: &[(String, Vec<Value>)]) -> Result<usize> {
    if axes.iter().any(|(_, values)| values.is_empty()) {
        return Ok(0);
    }
    let count = axes
        .iter()
        .try_fold(1usize, |n, (_, values)| n.checked_mul(values.len()));
    match count {
        Some(n) if n <= MAX_SWEEP_RUNS => Ok(n),
        _ => {
            let factors = axes
                .iter()
                .map(|(path, values)| format!("`{path}` ({})", values.len()))
                .collect::<Vec<_>>()
                .join(" × ");
            let count =
                count.map_or_else(|| format!("more than {}", usize::MAX), |n| n.to_string());
            Err(NaxleError::InvalidParameter {
                name: "grid".into(),
                value: format!("{count} runs"),
                reason: format!(
                    "the axes {factors} give {count} runs, more than the limit of \
                     {MAX_SWEEP_RUNS} (MAX_SWEEP_RUNS) of one sweep; use fewer axes or values"
                ),
            })
        }
    }
}

/// The cartesian product of the axes `(path, values)`, first axis slowest. No axes give one empty
/// variation (the base itself); an axis without values gives none. The size is checked by
/// [`grid_size`] before anything is allocated.
///
/// # Errors
/// [`NaxleError::InvalidParameter`] when the product is over [`MAX_SWEEP_RUNS`].
pub fn grid(axes: Vec<(String, Vec<Value>)>) -> Result<Vec<Variation>> {
    if grid_size(&axes)? == 0 {
        return Ok(Vec::new());
    }
    let mut out: Vec<Variation> = vec![Vec::new()];
    for (path, values) in axes {
        let mut next = Vec::with_capacity(out.len() * values.len());
        for prefix in &out {
            for v in &values {
                let mut row = prefix.clone();
                row.push((path.clone(), v.clone()));
                next.push(row);
            }
        }
        out = next;
    }
    Ok(out)
}

/// Summary figures of one run. Float figures are NaN for a run that failed.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Metrics {
    /// Final `x` [m].
    pub x: f64,
    /// Final `y` [m].
    pub y: f64,
    /// Final `z` [m].
    pub z: f64,
    /// Final roll [rad].
    pub roll: f64,
    /// Final pitch [rad].
    pub pitch: f64,
    /// Final yaw [rad].
    pub yaw: f64,
    /// Length of the x–y path over the output samples [m].
    pub distance: f64,
    /// `yaw_end − yaw_0` [rad].
    pub heading_change: f64,
    /// Largest `|distance|` of the x–y position from the line through the start point along the
    /// initial heading [m].
    pub lateral_deviation: f64,
    /// Largest `|κ_j|` over all wheels and samples.
    pub max_slip_ratio: f64,
    /// Largest `|α_j|` over all wheels and samples [rad].
    pub max_slip_angle: f64,
    /// Motor input work at the end [J].
    pub energy_used: f64,
    /// Dissipated energy at the end [J].
    pub dissipated: f64,
    /// Energy-balance residual `E(t) − E(0) − (W_in − W_diss)` at the end [J].
    pub balance_residual: f64,
    /// Right-hand-side evaluations.
    pub rhs_evaluations: u64,
    /// Accepted steps.
    pub accepted_steps: u64,
    /// Rejected steps.
    pub rejected_steps: u64,
    /// Wall time of the run [s].
    pub wall_time: f64,
    /// Why the run failed, `None` for a complete run.
    pub error: Option<String>,
}

/// Names of the float metrics, in [`Metrics::floats`] order.
pub const FLOAT_METRICS: &[&str] = &[
    "x",
    "y",
    "z",
    "roll",
    "pitch",
    "yaw",
    "distance",
    "heading_change",
    "lateral_deviation",
    "max_slip_ratio",
    "max_slip_angle",
    "energy_used",
    "dissipated",
    "balance_residual",
    "wall_time",
];

/// Names of the integer metrics (solver statistics), in [`Metrics::ints`] order.
pub const INT_METRICS: &[&str] = &["rhs_evaluations", "accepted_steps", "rejected_steps"];

impl Metrics {
    /// Metrics of a run that did not produce any: NaN figures, zero statistics.
    pub fn failed(error: String, wall_time: f64) -> Metrics {
        Metrics {
            x: f64::NAN,
            y: f64::NAN,
            z: f64::NAN,
            roll: f64::NAN,
            pitch: f64::NAN,
            yaw: f64::NAN,
            distance: f64::NAN,
            heading_change: f64::NAN,
            lateral_deviation: f64::NAN,
            max_slip_ratio: f64::NAN,
            max_slip_angle: f64::NAN,
            energy_used: f64::NAN,
            dissipated: f64::NAN,
            balance_residual: f64::NAN,
            rhs_evaluations: 0,
            accepted_steps: 0,
            rejected_steps: 0,
            wall_time,
            error: Some(error),
        }
    }

    /// The float metrics, named as in [`FLOAT_METRICS`].
    pub fn floats(&self) -> [(&'static str, f64); 15] {
        [
            ("x", self.x),
            ("y", self.y),
            ("z", self.z),
            ("roll", self.roll),
            ("pitch", self.pitch),
            ("yaw", self.yaw),
            ("distance", self.distance),
            ("heading_change", self.heading_change),
            ("lateral_deviation", self.lateral_deviation),
            ("max_slip_ratio", self.max_slip_ratio),
            ("max_slip_angle", self.max_slip_angle),
            ("energy_used", self.energy_used),
            ("dissipated", self.dissipated),
            ("balance_residual", self.balance_residual),
            ("wall_time", self.wall_time),
        ]
    }

    /// The solver statistics, named as in [`INT_METRICS`].
    pub fn ints(&self) -> [(&'static str, u64); 3] {
        [
            ("rhs_evaluations", self.rhs_evaluations),
            ("accepted_steps", self.accepted_steps),
            ("rejected_steps", self.rejected_steps),
        ]
    }
}

/// A [`SampleObserver`] that accumulates [`Metrics`] without storing the trajectory: the run's
/// [`Figures`], which the metrics are read from.
#[derive(Clone, Debug, Default)]
pub struct MetricsObserver {
    figures: Figures,
}

impl SampleObserver for MetricsObserver {
    fn on_sample(&mut self, s: &Sample<'_>) -> ControlFlow<()> {
        self.figures.add(s);
        ControlFlow::Continue(())
    }
}

impl MetricsObserver {
    /// The metrics of the run that ended with `summary` (NaN figures when it failed or emitted
    /// no sample).
    pub fn finish(&self, summary: &RunSummary, wall_time: f64) -> Metrics {
        let error = summary.error.as_ref().map(|e| e.to_string());
        let stats = summary.stats;
        let f = &self.figures;
        let mut m = match (&error, f.samples) {
            (None, n) if n > 0 => {
                let p = f.final_pose;
                Metrics {
                    x: p[0],
                    y: p[1],
                    z: p[2],
                    roll: p[3],
                    pitch: p[4],
                    yaw: p[5],
                    distance: f.distance,
                    heading_change: f.heading_change,
                    lateral_deviation: f.max_abs_lateral_deviation,
                    max_slip_ratio: f.max_abs_slip_ratio,
                    max_slip_angle: f.max_abs_slip_angle,
                    energy_used: f.input_work,
                    dissipated: f.dissipated,
                    balance_residual: f.final_balance_residual,
                    rhs_evaluations: 0,
                    accepted_steps: 0,
                    rejected_steps: 0,
                    wall_time,
                    error: None,
                }
            }
            (e, _) => Metrics::failed(
                e.clone()
                    .unwrap_or_else(|| "the run produced no samples".into()),
                wall_time,
            ),
        };
        m.rhs_evaluations = stats.rhs_evaluations;
        m.accepted_steps = stats.accepted_steps;
        m.rejected_steps = stats.rejected_steps;
        m
    }
}

/// A run of a sweep kept in full (see `keep_trajectories` of [`run_sweep`]).
#[derive(Clone, Debug)]
pub struct SweepRun {
    /// The configuration run (the base with the overrides applied).
    pub config: ScenarioConfig,
    /// The robot.
    pub model: Model,
    /// The world: surface and terrain.
    pub world: World,
    /// The torque input: schedule or drive controller.
    pub input: ScenarioInput,
    /// The run options (end time, solver settings, initial state).
    pub options: SimOptions,
    /// Every output sample (up to the failure for a failed run).
    pub trajectory: Trajectory,
    /// How the run ended.
    pub summary: RunSummary,
}

/// One row of a sweep: the overrides of the run and its metrics.
#[derive(Clone, Debug)]
pub struct SweepRow {
    /// The overrides, as given.
    pub overrides: Variation,
    /// The summary figures (`metrics.error` is set for a failed run).
    pub metrics: Metrics,
    /// The full run, when trajectories were requested and the configuration was valid.
    pub run: Option<Box<SweepRun>>,
}

/// The message of a caught panic (the payload of [`std::panic::catch_unwind`]'s `Err`).
pub fn panic_message(p: Box<dyn std::any::Any + Send>) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "unknown panic".into()
    }
}

/// The number of worker threads when none is asked for: the number of CPUs (1 if unknown).
pub fn default_threads() -> usize {
    std::thread::available_parallelism().map_or(1, |p| p.get())
}

/// What became of one job of [`parallel_map`].
#[derive(Debug)]
pub enum JobResult<R> {
    /// The job ran to its end and returned this.
    Done(R),
    /// The job panicked: the panic's message ([`panic_message`]).
    Panicked(String),
    /// The job was never started: the [`StopFlag`] was set first.
    NotStarted,
}

/// The thread pool of sweeps and of Python's `simulate_many`: runs `job(i)` for every
/// `i in 0..n` on `threads` worker threads (at least 1, at most `n`), each taking the next index
/// when it is free, and returns the results in index order. `progress(done)` is called after
/// each finished job (from the worker threads). A job that panics gives
/// [`JobResult::Panicked`] in its place; the other jobs still run. Once `stop` is set no job
/// starts ([`JobResult::NotStarted`]); the running ones stop themselves if they watch the same
/// flag (through [`SimOptions::stop`]).
pub fn parallel_map<R: Send>(
    n: usize,
    threads: usize,
    job: &(dyn Fn(usize) -> R + Sync),
    progress: &(dyn Fn(usize) + Sync),
    stop: Option<&StopFlag>,
) -> Vec<JobResult<R>> {
    let threads = threads.max(1).min(n.max(1));
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let slots: Vec<Mutex<Option<JobResult<R>>>> = (0..n).map(|_| Mutex::new(None)).collect();
    let pool = catch_unwind(AssertUnwindSafe(|| {
        std::thread::scope(|s| {
            for _ in 0..threads {
                s.spawn(|| loop {
                    if stop.is_some_and(StopFlag::is_set) {
                        break;
                    }
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    if i >= n {
                        break;
                    }
                    let out = match catch_unwind(AssertUnwindSafe(|| job(i))) {
                        Ok(r) => JobResult::Done(r),
                        Err(p) => JobResult::Panicked(panic_message(p)),
                    };
                    if let Ok(mut slot) = slots[i].lock() {
                        *slot = Some(out);
                    }
                    progress(done.fetch_add(1, Ordering::Relaxed) + 1);
                });
            }
        })
    }));
    // A slot stays empty when the stop came first, or after a panic outside a job (in
    // `progress`).
    let lost = match pool {
        Ok(()) => None,
        Err(p) => Some(panic_message(p)),
    };
    slots
        .into_iter()
        .map(|slot| match slot.into_inner().ok().flatten() {
            Some(r) => r,
            None => match (&lost, stop.is_some_and(StopFlag::is_set)) {
                (_, true) => JobResult::NotStarted,
                (Some(m), false) => JobResult::Panicked(m.clone()),
                (None, false) => JobResult::Panicked("a worker thread ended early".into()),
            },
        })
        .collect()
}

/// The metrics of a run and, when kept, the run.
type RunOutcome = (Metrics, Option<Box<SweepRun>>);

/// Runs one configuration; never fails (a failure is in `metrics.error`).
fn run_one(
    i: usize,
    config: &Value,
    keep: bool,
    stop: Option<&StopFlag>,
    observer: Option<ObserverFactory<'_>>,
) -> RunOutcome {
    let start = Instant::now();
    let result = catch_unwind(AssertUnwindSafe(|| -> Result<RunOutcome> {
        let config: ScenarioConfig =
            crate::config::from_json(config, "the sweep configuration", "")?;
        let mut sc = config.build()?;
        sc.options.stop = stop.cloned();
        let mut metrics = MetricsObserver::default();
        let input = sc.torque_input();
        if let Some(make) = observer {
            let mut extra = match make(i, &config, &sc) {
                Ok(extra) => extra,
                Err(e) => return Ok((Metrics::failed(e, start.elapsed().as_secs_f64()), None)),
            };
            let summary = {
                let mut tee = Tee(&mut metrics, &mut *extra);
                run(&sc.model, &sc.world, input, &sc.options, &mut tee)?
            };
            let mut m = metrics.finish(&summary, start.elapsed().as_secs_f64());
            if let Err(e) = extra.end(&summary) {
                m.error = Some(match m.error.take() {
                    Some(run) => format!("{run}; {e}"),
                    None => e,
                });
            }
            return Ok((m, None));
        }
        if keep {
            let mut trajectory = Trajectory::new(&sc.model);
            let summary = {
                let mut tee = Tee(&mut metrics, &mut trajectory);
                run(&sc.model, &sc.world, input, &sc.options, &mut tee)?
            };
            let m = metrics.finish(&summary, start.elapsed().as_secs_f64());
            Ok((
                m,
                Some(Box::new(SweepRun {
                    config,
                    model: sc.model,
                    world: sc.world,
                    input: sc.input.clone(),
                    options: sc.options,
                    trajectory,
                    summary,
                })),
            ))
        } else {
            let summary = run(&sc.model, &sc.world, input, &sc.options, &mut metrics)?;
            Ok((
                metrics.finish(&summary, start.elapsed().as_secs_f64()),
                None,
            ))
        }
    }));
    let wall = || start.elapsed().as_secs_f64();
    match result {
        Ok(Ok(out)) => out,
        Ok(Err(e)) => (Metrics::failed(e.to_string(), wall()), None),
        Err(p) => (
            Metrics::failed(
                format!("internal error (Rust panic): {}", panic_message(p)),
                wall(),
            ),
            None,
        ),
    }
}

/// Checks the base and every override path of every variation, and returns the configurations
/// to run. Nothing runs. The error of a bad path names the variation and the path.
pub fn prepare_sweep(base: &Value, variations: &[Variation]) -> Result<Vec<Value>> {
    if variations.len() > MAX_SWEEP_RUNS {
        return Err(NaxleError::InvalidParameter {
            name: "variations".into(),
            value: format!("{} runs", variations.len()),
            reason: format!(
                "more than the limit of {MAX_SWEEP_RUNS} (MAX_SWEEP_RUNS) runs of one sweep"
            ),
        });
    }
    crate::config::from_json::<ScenarioConfig>(base, "the base scenario of the sweep", "")?;
    variations
        .iter()
        .enumerate()
        .map(|(i, v)| {
            apply_variation(base, v).map_err(|e| match e {
                NaxleError::InvalidParameter {
                    name,
                    value,
                    reason,
                } => NaxleError::InvalidParameter {
                    reason: format!("{reason} (in variation {i})"),
                    name,
                    value,
                },
                other => other,
            })
        })
        .collect()
}

/// A callback with the index of a run and its row.
pub type RowCallback<'a> = &'a (dyn Fn(usize, &SweepRow) + Sync);

/// An observer of one whole run of a sweep (a recording of it, say): it sees every sample, then
/// the run's summary. An error of `end` (a file that could not be written) becomes the row's
/// error.
pub trait RunObserver: crate::SampleObserver + Send {
    /// The run has ended as `summary` says.
    fn end(&mut self, summary: &crate::RunSummary) -> std::result::Result<(), String>;
}

/// Makes the [`RunObserver`] of run `i` of a sweep from its configuration and the scenario
/// built from it (called on the worker thread, before the run). An `Err` is the row's error and
/// the run does not start.
pub type ObserverFactory<'a> = &'a (dyn Fn(
    usize,
    &ScenarioConfig,
    &crate::Scenario,
) -> std::result::Result<Box<dyn RunObserver>, String>
         + Sync);

/// What a caller of [`run_sweep_with`] can watch and control. The default watches nothing.
#[derive(Clone, Copy, Default)]
pub struct SweepHooks<'a> {
    /// Called with the number of finished runs after each run (from the worker threads).
    pub progress: Option<&'a (dyn Fn(usize) + Sync)>,
    /// Called with the index of each run and its row as soon as the run has finished (from the
    /// worker threads, in the order the runs finish): to write rows as they come.
    pub on_row: Option<RowCallback<'a>>,
    /// Stops the sweep: the running runs end as interrupted (their rows say so), and no new
    /// run starts (those rows say "not run").
    pub stop: Option<&'a StopFlag>,
    /// An extra observer of each run (`naxle sweep --record DIR`: one MCAP file per run).
    pub observer: Option<ObserverFactory<'a>>,
}

/// The error of a row whose run was never started because the sweep was stopped.
pub const NOT_RUN: &str = "not run: the sweep was stopped first";

/// [`run_sweep`] with [`SweepHooks`]: progress, each row as it finishes, and a stop flag.
pub fn run_sweep_with(
    base: &Value,
    variations: &[Variation],
    threads: usize,
    keep_trajectories: bool,
    hooks: SweepHooks<'_>,
) -> Result<Vec<SweepRow>> {
    let configs = prepare_sweep(base, variations)?;
    let row = |i: usize, (metrics, run): RunOutcome| SweepRow {
        overrides: variations[i].clone(),
        metrics,
        run,
    };
    let outcomes = parallel_map(
        configs.len(),
        threads,
        &|i| {
            let r = row(
                i,
                run_one(
                    i,
                    &configs[i],
                    keep_trajectories,
                    hooks.stop,
                    hooks.observer,
                ),
            );
            if let Some(on_row) = hooks.on_row {
                on_row(i, &r);
            }
            r
        },
        hooks.progress.unwrap_or(&|_| {}),
        hooks.stop,
    );
    Ok(outcomes
        .into_iter()
        .enumerate()
        .map(|(i, outcome)| match outcome {
            JobResult::Done(r) => r,
            JobResult::Panicked(message) => row(
                i,
                (
                    Metrics::failed(format!("internal error (Rust panic): {message}"), f64::NAN),
                    None,
                ),
            ),
            JobResult::NotStarted => row(i, (Metrics::failed(NOT_RUN.into(), 0.0), None)),
        })
        .collect())
}

/// Runs `base` with each variation applied, on `threads` worker threads (at least 1); rows in the
/// order of `variations`. Every path is checked first ([`prepare_sweep`]): a bad path, or a base
/// that is not a scenario configuration, is an `Err` and nothing runs. A run that fails gives a
/// row with `metrics.error` set. With `keep_trajectories`, each row also holds the full run.
pub fn run_sweep(
    base: &Value,
    variations: &[Variation],
    threads: usize,
    keep_trajectories: bool,
) -> Result<Vec<SweepRow>> {
    run_sweep_with(
        base,
        variations,
        threads,
        keep_trajectories,
        SweepHooks::default(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn base() -> Value {
        json!({"robot": "paper", "surface": "loose_gravel", "torque": "paper", "t_end": 0.05,
               "solver": {"dt_out": 0.01}})
    }

    #[test]
    fn override_expands_presets() {
        let mut c = base();
        apply_override(&mut c, "robot.body.mass", json!(12.0)).unwrap();
        assert_eq!(c["robot"]["body"]["mass"], json!(12.0));
        assert_eq!(c["robot"]["half_width"], json!(0.145));
        apply_override(&mut c, "surface.lon_peak", json!(30.0)).unwrap();
        assert_eq!(c["surface"]["lon_peak"], json!(30.0));
        assert_eq!(c["surface"]["model"], json!("table"));
        apply_override(&mut c, "surface", json!("ice")).unwrap();
        assert_eq!(c["surface"], json!("ice"));
    }

    #[test]
    fn absent_optional_fields_can_be_set() {
        let mut c = base();
        for (p, v) in [
            ("surface.reference_load", json!(25.0)),
            ("robot.mount_z", json!(0.01)),
            ("solver.h_max", json!(0.01)),
            ("initial.yaw", json!(0.3)),
            ("robot.axles.0", json!(0.25)),
            ("t_end", json!(0.02)),
        ] {
            apply_override(&mut c, p, v).unwrap_or_else(|e| panic!("{p}: {e}"));
        }
        assert_eq!(c["robot"]["axles"][0], json!(0.25));
        let c2: ScenarioConfig = serde_json::from_value(c).unwrap();
        assert_eq!(c2.solver.h_max, Some(0.01));
    }

    #[test]
    fn bad_paths_name_the_path() {
        for p in [
            "robot.body.mas",
            "robot.bodyy.mass",
            "surfce",
            "surface.lon_peak.x",
            "surface.grip",
            "t_end.x",
            "torque.foo",
            "robot.axles.7",
            "",
            "robot..mass",
        ] {
            let mut c = base();
            match apply_override(&mut c, p, json!(1.0)) {
                Err(NaxleError::InvalidParameter { name, reason, .. }) => {
                    assert_eq!(name, p, "{reason}")
                }
                other => panic!("{p}: {other:?}"),
            }
        }
        let e = apply_override(&mut base(), "robot.body.mas", json!(1.0)).unwrap_err();
        assert!(e.to_string().contains("mass"), "{e}");
        let e = apply_override(&mut json!({"robot": "nope"}), "robot.body.mass", json!(1.0));
        assert!(matches!(e, Err(NaxleError::UnknownName { .. })));
    }

    #[test]
    fn grid_is_a_cartesian_product_first_axis_slowest() {
        let g = grid(vec![
            ("a".into(), vec![json!(1), json!(2)]),
            ("b".into(), vec![json!("x"), json!("y"), json!("z")]),
        ])
        .unwrap();
        assert_eq!(g.len(), 6);
        assert_eq!(g[0], vec![("a".into(), json!(1)), ("b".into(), json!("x"))]);
        assert_eq!(g[1][1].1, json!("y"));
        assert_eq!(g[3][0].1, json!(2));
        assert_eq!(grid(vec![]).unwrap().len(), 1);
    }

    #[test]
    fn a_grid_over_the_run_limit_is_refused_before_allocating() {
        let axis = |k: usize| (format!("axis{k}"), (0..100).map(|i| json!(i)).collect());
        // 6 axes of 100 values: 10^12 runs.
        let e = grid((0..6).map(axis).collect()).unwrap_err();
        let msg = e.to_string();
        for part in [
            "`axis0` (100)",
            "`axis5` (100)",
            "1000000000000 runs",
            "1000000",
        ] {
            assert!(msg.contains(part), "`{part}` not in `{msg}`");
        }
        assert!(matches!(e, NaxleError::InvalidParameter { ref name, .. } if name == "grid"));
        // 20 axes of 100 values overflow usize; an empty axis makes any grid empty.
        let e = grid((0..20).map(axis).collect()).unwrap_err();
        assert!(e.to_string().contains("more than"), "{e}");
        let mut axes: Vec<_> = (0..20).map(axis).collect();
        axes.push(("empty".into(), vec![]));
        assert_eq!(grid(axes).unwrap().len(), 0);
        // At the limit exactly the size is accepted (not built here).
        let at_limit: Vec<_> = (0..3).map(axis).collect();
        assert_eq!(grid_size(&at_limit).unwrap(), MAX_SWEEP_RUNS);
        let over: Vec<(String, Vec<Value>)> = vec![
            axis(0),
            axis(1),
            axis(2),
            ("b".into(), vec![json!(0), json!(1)]),
        ];
        assert!(grid_size(&over).is_err());
    }

    #[test]
    fn sweep_validates_paths_before_running() {
        let vars = vec![
            vec![("robot.body.mass".to_owned(), json!(11.0))],
            vec![("robot.body.weight".to_owned(), json!(11.0))],
        ];
        let e = run_sweep(&base(), &vars, 2, false).unwrap_err();
        assert!(e.to_string().contains("robot.body.weight"), "{e}");
        assert!(e.to_string().contains("variation 1"), "{e}");
    }

    #[test]
    fn failed_runs_are_rows() {
        let vars = vec![
            vec![("robot.body.mass".to_owned(), json!(11.0))],
            vec![("robot.body.mass".to_owned(), json!(-1.0))],
            vec![("solver.max_steps".to_owned(), json!(3))],
            vec![("robot.body.mass".to_owned(), json!("heavy"))],
        ];
        let rows = run_sweep(&base(), &vars, 3, true).unwrap();
        assert_eq!(rows.len(), 4);
        let ok = &rows[0].metrics;
        assert!(ok.error.is_none());
        assert!(ok.x > 0.0 && ok.distance >= ok.x * 0.99 && ok.energy_used > 0.0);
        assert!(ok.accepted_steps > 0 && ok.max_slip_ratio > 0.0);
        assert!(ok.balance_residual.abs() < 1e-3);
        assert!(rows[0].run.as_ref().unwrap().trajectory.len() == 6);
        for r in &rows[1..] {
            assert!(r.metrics.error.is_some());
            assert!(r.metrics.x.is_nan());
        }
        assert!(rows[1].metrics.error.as_deref().unwrap().contains("mass"));
        assert!(rows[2].metrics.accepted_steps > 0);
        assert!(rows[2].run.is_some());
    }

    #[test]
    fn parallel_map_keeps_order_and_contains_panics() {
        let done = AtomicUsize::new(0);
        let out = parallel_map(
            7,
            3,
            &|i| {
                if i == 4 {
                    panic!("job {i} failed");
                }
                i * i
            },
            &|_| {
                done.fetch_add(1, Ordering::Relaxed);
            },
            None,
        );
        assert_eq!(done.load(Ordering::Relaxed), 7);
        for (i, r) in out.iter().enumerate() {
            match r {
                JobResult::Done(v) => assert_eq!(*v, i * i),
                JobResult::Panicked(m) => assert_eq!((i, m.as_str()), (4, "job 4 failed")),
                JobResult::NotStarted => panic!("job {i} not started"),
            }
        }
        assert!(matches!(out[4], JobResult::Panicked(_)));
        assert!(parallel_map(0, 4, &|i| i, &|_| {}, None).is_empty());
    }

    #[test]
    fn parallel_map_starts_nothing_after_a_stop() {
        let stop = StopFlag::new();
        // One thread: job 2 sets the flag, so jobs 3.. never start.
        let out = parallel_map(
            6,
            1,
            &|i| {
                if i == 2 {
                    stop.stop();
                }
                i
            },
            &|_| {},
            Some(&stop),
        );
        for (i, r) in out.iter().enumerate() {
            match (i, r) {
                (0..=2, JobResult::Done(v)) => assert_eq!(*v, i),
                (3.., JobResult::NotStarted) => {}
                _ => panic!("job {i}: {r:?}"),
            }
        }
    }

    #[test]
    fn a_stopped_sweep_interrupts_its_runs_and_streams_the_rows() {
        let vars = grid(vec![(
            "surface".into(),
            vec![json!("loose_gravel"), json!("ice"), json!("snow")],
        )])
        .unwrap();
        let mut long = base();
        long["t_end"] = json!(1000.0);
        long["solver"]["dt_out"] = json!(1.0);
        let stop = StopFlag::new();
        let seen = Mutex::new(Vec::new());
        // The first run stops the sweep from its progress bar's thread after some steps.
        let rows = std::thread::scope(|s| {
            s.spawn(|| {
                std::thread::sleep(std::time::Duration::from_millis(200));
                stop.stop();
            });
            run_sweep_with(
                &long,
                &vars,
                1,
                false,
                SweepHooks {
                    on_row: Some(&|i, r: &SweepRow| {
                        seen.lock().unwrap().push((i, r.metrics.clone()))
                    }),
                    stop: Some(&stop),
                    ..SweepHooks::default()
                },
            )
            .unwrap()
        });
        assert_eq!(rows.len(), 3);
        let first = rows[0].metrics.error.as_deref().unwrap();
        assert!(first.contains("interrupted"), "{first}");
        assert!(rows[0].metrics.accepted_steps > 0);
        for r in &rows[1..] {
            assert_eq!(r.metrics.error.as_deref(), Some(NOT_RUN));
        }
        let seen = seen.into_inner().unwrap();
        assert_eq!(seen.len(), 1, "only the run that ran is streamed");
        assert_eq!(seen[0].0, 0);
        assert_eq!(seen[0].1.error, rows[0].metrics.error);
    }

    #[test]
    fn threads_do_not_change_results() {
        let vars = grid(vec![(
            "surface".into(),
            vec![json!("loose_gravel"), json!("ice"), json!("snow")],
        )])
        .unwrap();
        let a = run_sweep(&base(), &vars, 1, false).unwrap();
        let b = run_sweep(&base(), &vars, 3, false).unwrap();
        for (x, y) in a.iter().zip(&b) {
            let (mut mx, mut my) = (x.metrics.clone(), y.metrics.clone());
            mx.wall_time = 0.0;
            my.wall_time = 0.0;
            assert_eq!(mx, my);
        }
    }

    #[test]
    fn lateral_deviation_of_a_turn() {
        let mut b = base();
        b["t_end"] = json!(2.0);
        b["solver"]["dt_out"] = json!(0.05);
        let rows = run_sweep(&b, &[vec![]], 1, false).unwrap();
        let m = &rows[0].metrics;
        assert!(m.error.is_none(), "{:?}", m.error);
        assert!(m.heading_change.abs() > 0.01);
        assert!(m.lateral_deviation > 0.0);
        assert!(m.lateral_deviation >= m.y.abs() - 1e-12);
    }
}
