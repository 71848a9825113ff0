//! Parameter sweeps: the Python face of `naxle_core::sweep`.
//!
//! `sweep` is implemented in `naxle/_sweep.py` (executors, result table); it calls the functions
//! here, which run the one Rust implementation (`naxle_core::sweep::run_sweep_with`) with the GIL
//! released. Everything crossing this boundary is JSON text or plain Python values.

use std::sync::Arc;

use naxle_core::sweep::{
    grid as core_grid, prepare_sweep, run_sweep_with, Metrics, SweepHooks, Variation, NOT_RUN,
};
use naxle_core::StopFlag;
use naxle_core::{NaxleError as CoreError, ScenarioConfig};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString, PyTuple};
use serde_json::Value;

use crate::convert::{from_json, to_json};
use crate::errors::{config_error, core_err, guarded, panic_err};
use crate::interrupt::run_interruptible;
use crate::sim::Trajectory;

fn parse_json(text: &str, what: &str) -> PyResult<Value> {
    serde_json::from_str(text).map_err(|e| config_error(format!("cannot parse {what}: {e}")))
}

/// Variations as JSON: a list of lists of `[path, value]` pairs (order kept).
fn parse_variations(text: &str) -> PyResult<Vec<Variation>> {
    let value = parse_json(text, "the sweep variations")?;
    let bad = || config_error("sweep variations must be a list of lists of [path, value] pairs");
    let rows = value.as_array().ok_or_else(bad)?;
    rows.iter()
        .map(|row| {
            row.as_array()
                .ok_or_else(bad)?
                .iter()
                .map(|pair| match pair.as_array().map(Vec::as_slice) {
                    Some([Value::String(p), v]) => Ok((p.clone(), v.clone())),
                    _ => Err(bad()),
                })
                .collect()
        })
        .collect()
}

fn metrics_dict<'py>(py: Python<'py>, m: &Metrics) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (name, x) in m.floats() {
        d.set_item(name, x)?;
    }
    for (name, n) in m.ints() {
        d.set_item(name, n)?;
    }
    d.set_item("error", m.error.clone())?;
    Ok(d)
}

/// Checks the base and every override path of a sweep; runs nothing.
#[pyfunction]
pub(crate) fn _sweep_check(base_json: &str, variations_json: &str) -> PyResult<()> {
    let base = parse_json(base_json, "the sweep base")?;
    let variations = parse_variations(variations_json)?;
    guarded(|| prepare_sweep(&base, &variations).map(|_| ()))
}

/// Runs a sweep from JSON (``variations_json``: a list of lists of ``[path, value]``):
/// ``[(metrics dict, Trajectory | None), ...]`` in the order of the variations.
#[pyfunction]
#[pyo3(signature = (base_json, variations_json, threads = None, trajectories = false))]
pub(crate) fn _sweep_run<'py>(
    py: Python<'py>,
    base_json: &str,
    variations_json: &str,
    threads: Option<usize>,
    trajectories: bool,
) -> PyResult<Bound<'py, PyList>> {
    let base = parse_json(base_json, "the sweep base")?;
    let variations = parse_variations(variations_json)?;
    let threads = match threads {
        Some(0) => return Err(config_error("`threads` must be >= 1 (or None)")),
        Some(t) => t,
        None => naxle_core::sweep::default_threads(),
    };
    let stop = StopFlag::new();
    let hooks = SweepHooks {
        stop: Some(&stop),
        ..SweepHooks::default()
    };
    let (rows, interrupt) = run_interruptible(py, &stop, false, || {
        std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            run_sweep_with(&base, &variations, threads, trajectories, hooks)
        }))
    })?;
    let rows = rows.map_err(panic_err)?.map_err(core_err)?;
    let out = PyList::empty(py);
    for row in rows {
        if interrupt.is_some() && row.metrics.error.as_deref() == Some(NOT_RUN) {
            out.append(py.None())?;
            continue;
        }
        let metrics = metrics_dict(py, &row.metrics)?;
        let traj: Option<Py<Trajectory>> = match row.run {
            Some(run) => {
                let run = *run;
                Some(Py::new(
                    py,
                    Trajectory {
                        model: Arc::new(run.model),
                        world: Arc::new(run.world),
                        trajectory: run.trajectory,
                        summary: run.summary,
                        sensors: None,
                        sensor_configs: Vec::new(),
                        torque: naxle_mcap::input_json(&run.input),
                        options: run.options,
                    },
                )?)
            }
            None => None,
        };
        out.append(PyTuple::new(
            py,
            [metrics.into_any(), traj.into_pyobject(py)?.into_any()],
        )?)?;
    }
    if let Some(e) = interrupt {
        // `naxle._sweep` turns these into `.result`, a table of the rows that ran.
        e.value(py).setattr("rows", out)?;
        return Err(e);
    }
    Ok(out)
}

/// The scenario configuration (JSON form) of a scenario preset.
#[pyfunction]
pub(crate) fn _scenario_config<'py>(py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyAny>> {
    let config = guarded(|| ScenarioConfig::preset(name))?;
    let value = serde_json::to_value(&config).map_err(|e| {
        core_err(CoreError::Parse {
            source_name: "scenario".into(),
            message: e.to_string(),
        })
    })?;
    from_json(py, &value)
}

/// The cartesian product of the axes, as a list of override dicts for ``sweep``. Keys are
/// dotted paths into the scenario configuration (pass them with ``**{"robot.body.mass":
/// [...]}``); the first axis varies slowest:
///
/// ```python
/// naxle.grid(surface=["ice", "loose_gravel"], **{"robot.body.mass": [10, 12]})
/// # [{"surface": "ice", "robot.body.mass": 10}, {"surface": "ice", ...: 12}, ...]
/// ```
#[pyfunction]
#[pyo3(signature = (**axes))]
pub(crate) fn grid<'py>(
    py: Python<'py>,
    axes: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyList>> {
    let mut parsed: Vec<(String, Vec<Value>)> = Vec::new();
    if let Some(axes) = axes {
        for (key, values) in axes.iter() {
            let key: String = key.extract()?;
            if values.cast::<PyString>().is_ok() || values.cast::<PyDict>().is_ok() {
                return Err(config_error(format!(
                    "grid axis `{key}` must be a list of values, not a single {}",
                    values.get_type().name()?
                )));
            }
            let items = values
                .try_iter()
                .map_err(|_| config_error(format!("grid axis `{key}` must be a list of values")))?
                .map(|v| to_json(&v?, &format!("a value of grid axis `{key}`")))
                .collect::<PyResult<Vec<Value>>>()?;
            parsed.push((key, items));
        }
    }
    let out = PyList::empty(py);
    for variation in core_grid(parsed).map_err(core_err)? {
        let d = PyDict::new(py);
        for (path, value) in &variation {
            d.set_item(path, from_json(py, value)?)?;
        }
        out.append(d)?;
    }
    Ok(out)
}

/// Runs ``base`` once per variation and returns a table with one row per run.
///
/// ``base``: a job dict as for ``simulate_many`` (``robot``: a ``Robot``, a configuration dict
/// or a preset name, default ``"paper"``; ``surface``: a ``Surface``, dict or preset name;
/// ``torque``: ``"paper"``, a ``TorqueSchedule`` or a list of ``(t_start, tau)`` — callables
/// are rejected; ``t_end``; the solver options of ``solver_options()`` as keys; ``q0``/``v0``;
/// also ``solver`` and ``initial`` tables as in a scenario file), or a scenario preset name
/// (``"paper-case1"``).
///
/// ``variations``: a list of override dicts ``{dotted path: value}`` applied in order to the
/// scenario configuration (``robot``, ``surface``, ``torque``, ``solver``, ``t_end``,
/// ``initial``), e.g. ``{"surface": "ice", "robot.body.mass": 12.0}``, or ``grid(...)``. A
/// path into a preset name expands the preset first (``robot.body.mass`` on ``"paper"``).
/// Every path is checked before anything runs: a path that is not in the configuration raises
/// ``ConfigError`` naming it.
///
/// Returns a ``SweepResult``: a dict of NumPy arrays with one column per override key, then
/// the metrics: final pose ``x y z roll pitch yaw``, ``distance`` (x–y path length),
/// ``heading_change``, ``lateral_deviation`` (largest distance from the initial heading line),
/// ``max_slip_ratio``, ``max_slip_angle``, ``energy_used`` (input work), ``dissipated``,
/// ``balance_residual``, ``wall_time`` [s] (float64), ``rhs_evaluations``, ``accepted_steps``,
/// ``rejected_steps`` (int64) and ``error`` (``str`` or ``None``). A failed run (an override
/// that makes the configuration invalid, or a solver failure) has its message in ``error`` and
/// NaN metrics; it never stops the sweep. ``metrics`` selects metric columns (``error`` is
/// always kept). ``.to_pandas()`` gives a DataFrame; ``as_frame=True`` returns one directly.
///
/// Without ``executor`` the runs go through the Rust sweep on ``threads`` threads (default:
/// the number of CPUs) with the GIL released. With an executor (any
/// ``concurrent.futures.Executor``, or a ``dask.distributed.Client``) the variations are sent
/// in chunks of ``chunk_size`` (default ``ceil(n / (2 * workers))``, or 8 when the number of
/// workers is unknown) to ``naxle._sweep_chunk`` as JSON text and dicts; results come back in
/// order. ``trajectories=True`` (local only) keeps every run's ``Trajectory`` in
/// ``result.trajectories``.
///
/// Ctrl-C (SIGINT) during a local sweep stops the running runs after their current step and
/// starts no other; the ``KeyboardInterrupt`` raised has ``.result``, the table of the runs
/// that ran (an interrupted one with ``error`` "interrupted at t = …"). With an executor,
/// Ctrl-C interrupts the wait for the results as Python does.
#[pyfunction]
#[pyo3(signature = (base, variations, *, metrics = None, executor = None, chunk_size = None,
                    threads = None, trajectories = false, as_frame = false))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn sweep<'py>(
    py: Python<'py>,
    base: &Bound<'py, PyAny>,
    variations: &Bound<'py, PyAny>,
    metrics: Option<&Bound<'py, PyAny>>,
    executor: Option<&Bound<'py, PyAny>>,
    chunk_size: Option<usize>,
    threads: Option<usize>,
    trajectories: bool,
    as_frame: bool,
) -> PyResult<Bound<'py, PyAny>> {
    let kwargs = PyDict::new(py);
    kwargs.set_item("metrics", metrics)?;
    kwargs.set_item("executor", executor)?;
    kwargs.set_item("chunk_size", chunk_size)?;
    kwargs.set_item("threads", threads)?;
    kwargs.set_item("trajectories", trajectories)?;
    kwargs.set_item("as_frame", as_frame)?;
    py.import("naxle._sweep")?
        .getattr("sweep")?
        .call((base, variations), Some(&kwargs))
}
