//! `simulate`, `simulate_many`, `scenario` and the `Trajectory` they return.
//!
//! A run is prepared with the GIL held (every Python object converted or validated), executed
//! with the GIL released, and turned back into Python objects (or an exception) at the end.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

use naxle_core::simulate::TorqueConfig;
use naxle_core::{
    simulate as core_simulate, Controller, Method, Model, NaxleError as CoreError, RunSummary,
    ScenarioConfig, SimOptions, SimOutput, SolverSettings, TorqueInput,
    TorqueSchedule as CoreSchedule, Trajectory as CoreTrajectory, World,
};
use naxle_mcap::{write_trajectory, RunInfo};
use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString, PyTuple};

use crate::convert::{array2, vec1};
use crate::errors::{config_error, core_err, guarded, new_err, panic_err, panic_message, Kind};
use crate::robot::{surface_arg, wheel_dict, Robot, Surface, TorqueSchedule};
use crate::terrain::{terrain_arg, world, Terrain};

/// The torque input of a prepared run.
enum Torque {
    Schedule(CoreSchedule),
    /// A Python callable `(t, q, v) -> tau`, held for `period` seconds.
    Callable {
        f: Py<PyAny>,
        period: f64,
    },
}

/// A run with every argument converted: it can execute without the GIL.
struct Job {
    model: Arc<Model>,
    world: Arc<World>,
    torque: Torque,
    options: SimOptions,
}

/// The keyword arguments of `simulate` (and the keys of a `simulate_many` job).
const KEYS: &[&str] = &[
    "robot",
    "surface",
    "terrain",
    "torque",
    "t_end",
    "q0",
    "v0",
    "dt_out",
    "rtol",
    "atol",
    "method",
    "max_steps",
    "control_period",
];

/// The arguments of one run as given.
struct Args<'a, 'py> {
    robot: &'a Robot,
    surface: &'a Bound<'py, PyAny>,
    terrain: Option<&'a Bound<'py, PyAny>>,
    torque: &'a Bound<'py, PyAny>,
    t_end: f64,
    q0: Option<&'a Bound<'py, PyAny>>,
    v0: Option<&'a Bound<'py, PyAny>>,
    dt_out: f64,
    rtol: f64,
    atol: f64,
    method: &'a str,
    max_steps: u64,
    control_period: Option<f64>,
}

fn parse_method(name: &str) -> PyResult<Method> {
    match name {
        "rk45" => Ok(Method::Rk45),
        "rk4" => Ok(Method::Rk4),
        _ => Err(config_error(format!(
            "unknown method `{name}`; expected one of: rk45, rk4"
        ))),
    }
}

fn parse_torque(
    torque: &Bound<'_, PyAny>,
    n_wheels: usize,
    control_period: Option<f64>,
) -> PyResult<Torque> {
    let callable = torque.is_callable() && torque.cast::<TorqueSchedule>().is_err();
    if !callable && control_period.is_some() {
        return Err(config_error(
            "`control_period` applies only to a callable torque (a controller)",
        ));
    }
    if let Ok(name) = torque.cast::<PyString>() {
        let config = TorqueConfig::Preset(name.to_str()?.to_owned());
        return Ok(Torque::Schedule(guarded(|| config.resolve(n_wheels))?));
    }
    if let Ok(s) = torque.cast::<TorqueSchedule>() {
        return Ok(Torque::Schedule(s.get().resolve(n_wheels)?));
    }
    if callable {
        let period = control_period.ok_or_else(|| {
            config_error(
                "a callable torque (a controller) needs `control_period` (seconds between calls)",
            )
        })?;
        return Ok(Torque::Callable {
            f: torque.clone().unbind(),
            period,
        });
    }
    TorqueSchedule::parse(torque)?
        .resolve(n_wheels)
        .map(Torque::Schedule)
}

fn prepare(a: &Args<'_, '_>) -> PyResult<Job> {
    let model = a.robot.model.clone();
    let world = Arc::new(world(&*surface_arg(a.surface)?, &*terrain_arg(a.terrain)?));
    let torque = parse_torque(a.torque, model.n_wheels, a.control_period)?;
    let mut options = SimOptions::new(a.t_end);
    options.solver.method = parse_method(a.method)?;
    options.solver.dt_out = a.dt_out;
    options.solver.rtol = a.rtol;
    options.solver.atol = a.atol;
    options.solver.max_steps = a.max_steps;
    options.q0 =
        a.q0.filter(|x| !x.is_none())
            .map(|x| vec1(x, "q0"))
            .transpose()?;
    options.v0 =
        a.v0.filter(|x| !x.is_none())
            .map(|x| vec1(x, "v0"))
            .transpose()?;
    Ok(Job {
        model,
        world,
        torque,
        options,
    })
}

/// A Python controller: calls `f(t, q, v)` with the GIL taken for each control tick. A Python
/// exception (or a result of the wrong size) is kept and re-raised as it is after the run.
struct PyController<'a> {
    f: &'a Py<PyAny>,
    n_wheels: usize,
    error: Option<PyErr>,
}

impl Controller for PyController<'_> {
    fn torques(&mut self, t: f64, q: &[f64], v: &[f64], tau: &mut [f64]) -> Result<(), String> {
        let result = Python::attach(|py| -> PyResult<Vec<f64>> {
            let out = self.f.call1(
                py,
                (t, PyArray1::from_slice(py, q), PyArray1::from_slice(py, v)),
            )?;
            let values = vec1(out.bind(py), "controller torques")?;
            if values.len() != self.n_wheels {
                return Err(config_error(format!(
                    "wrong size of `controller torques` at t = {t}: expected {}, got {}",
                    self.n_wheels,
                    values.len()
                )));
            }
            Ok(values)
        });
        match result {
            Ok(values) => {
                tau.copy_from_slice(&values);
                Ok(())
            }
            Err(e) => {
                self.error = Some(e);
                Err("the Python controller failed".into())
            }
        }
    }
}

/// How a run ended, before conversion to Python.
struct Outcome {
    result: Result<SimOutput, Failure>,
    /// An exception of the Python controller; it wins over everything else.
    controller_error: Option<PyErr>,
}

enum Failure {
    Core(CoreError),
    Panic(String),
}

/// Runs a prepared job; needs no GIL (a Python controller takes it for each call).
fn execute(job: &Job) -> Outcome {
    let mut controller_error = None;
    let result = catch_unwind(AssertUnwindSafe(|| match &job.torque {
        Torque::Schedule(s) => core_simulate(
            &job.model,
            &job.world,
            TorqueInput::Schedule(s),
            &job.options,
        ),
        Torque::Callable { f, period } => {
            let mut controller = PyController {
                f,
                n_wheels: job.model.n_wheels,
                error: None,
            };
            let r = core_simulate(
                &job.model,
                &job.world,
                TorqueInput::Controller {
                    controller: &mut controller,
                    period: *period,
                },
                &job.options,
            );
            controller_error = controller.error.take();
            r
        }
    }));
    let result = match result {
        Ok(Ok(out)) => Ok(out),
        Ok(Err(e)) => Err(Failure::Core(e)),
        Err(p) => Err(Failure::Panic(panic_message(p))),
    };
    Outcome {
        result,
        controller_error,
    }
}

/// The trajectory, or the exception of a failed run (with `.trajectory` attached when the run
/// started).
fn finish(py: Python<'_>, job: &Job, outcome: Outcome) -> PyResult<Py<Trajectory>> {
    if let Some(e) = outcome.controller_error {
        return Err(e);
    }
    let out = match outcome.result {
        Ok(out) => out,
        Err(Failure::Core(e)) => return Err(core_err(e)),
        Err(Failure::Panic(m)) => {
            return Err(new_err(
                Kind::Naxle,
                format!("internal error (Rust panic): {m}"),
            ))
        }
    };
    let error = out.summary.error.clone();
    let torque = match &job.torque {
        Torque::Schedule(s) => naxle_mcap::schedule_json(s),
        Torque::Callable { f, period } => {
            let name = f
                .bind(py)
                .repr()
                .map(|r| r.to_string())
                .unwrap_or_else(|_| "a Python callable".into());
            serde_json::json!({ "controller": name, "control_period": period })
        }
    };
    let trajectory = Py::new(
        py,
        Trajectory {
            model: job.model.clone(),
            world: job.world.clone(),
            trajectory: out.trajectory,
            summary: out.summary,
            torque,
            options: job.options.clone(),
        },
    )?;
    match error {
        None => Ok(trajectory),
        Some(e) => {
            let err = core_err(e);
            err.value(py).setattr("trajectory", trajectory)?;
            Err(err)
        }
    }
}

/// Simulates a robot from `t = 0` to `t_end`.
#[pyfunction]
#[pyo3(signature = (robot, surface, torque, t_end, *, terrain = None, q0 = None, v0 = None,
                    dt_out = 1e-3, rtol = 1e-6, atol = 1e-9, method = "rk45",
                    max_steps = 10_000_000, control_period = None))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn simulate(
    py: Python<'_>,
    robot: PyRef<'_, Robot>,
    surface: &Bound<'_, PyAny>,
    torque: &Bound<'_, PyAny>,
    t_end: f64,
    terrain: Option<&Bound<'_, PyAny>>,
    q0: Option<&Bound<'_, PyAny>>,
    v0: Option<&Bound<'_, PyAny>>,
    dt_out: f64,
    rtol: f64,
    atol: f64,
    method: &str,
    max_steps: u64,
    control_period: Option<f64>,
) -> PyResult<Py<Trajectory>> {
    let job = prepare(&Args {
        robot: &robot,
        surface,
        terrain,
        torque,
        t_end,
        q0,
        v0,
        dt_out,
        rtol,
        atol,
        method,
        max_steps,
        control_period,
    })?;
    let outcome = py.detach(|| execute(&job));
    finish(py, &job, outcome)
}

/// Reads the job dict `jobs[index]`.
fn job_from_dict(index: usize, d: &Bound<'_, PyAny>) -> PyResult<Job> {
    let d = d.cast::<PyDict>().map_err(|_| {
        config_error(format!(
            "jobs[{index}] must be a dict of simulate() arguments"
        ))
    })?;
    for key in d.keys() {
        let key: String = key.extract()?;
        if !KEYS.contains(&key.as_str()) {
            return Err(config_error(format!(
                "jobs[{index}]: unknown key `{key}`; expected one of: {}",
                KEYS.join(", ")
            )));
        }
    }
    let get = |k: &str| d.get_item(k);
    let required = |k: &str| -> PyResult<Bound<'_, PyAny>> {
        get(k)?.ok_or_else(|| config_error(format!("jobs[{index}]: missing key `{k}`")))
    };
    let note = |e: PyErr| -> PyErr {
        Python::attach(|py| {
            let _ = e
                .value(py)
                .call_method1("add_note", (format!("in simulate_many jobs[{index}]"),));
        });
        e
    };
    let robot_obj = required("robot")?;
    let robot = robot_obj
        .cast::<Robot>()
        .map_err(|_| config_error(format!("jobs[{index}]: `robot` must be a naxle.Robot")))?;
    let surface = required("surface")?;
    let terrain = get("terrain")?;
    let torque = required("torque")?;
    let t_end: f64 = required("t_end")?.extract().map_err(note)?;
    let float = |k: &str, default: f64| -> PyResult<f64> {
        get(k)?.map_or(Ok(default), |x| x.extract().map_err(note))
    };
    let q0 = get("q0")?;
    let v0 = get("v0")?;
    let method: String =
        get("method")?.map_or(Ok("rk45".to_owned()), |x| x.extract().map_err(note))?;
    let max_steps: u64 = get("max_steps")?.map_or(Ok(10_000_000), |x| x.extract().map_err(note))?;
    let control_period: Option<f64> =
        get("control_period")?.map_or(Ok(None), |x| x.extract().map_err(note))?;
    prepare(&Args {
        robot: robot.get(),
        surface: &surface,
        terrain: terrain.as_ref(),
        torque: &torque,
        t_end,
        q0: q0.as_ref(),
        v0: v0.as_ref(),
        dt_out: float("dt_out", 1e-3)?,
        rtol: float("rtol", 1e-6)?,
        atol: float("atol", 1e-9)?,
        method: &method,
        max_steps,
        control_period,
    })
    .map_err(note)
}

/// Runs `jobs` on `threads` OS threads with the GIL released; results in job order.
#[pyfunction]
#[pyo3(signature = (jobs, threads = None, return_exceptions = false))]
pub(crate) fn simulate_many<'py>(
    py: Python<'py>,
    jobs: &Bound<'py, PyAny>,
    threads: Option<usize>,
    return_exceptions: bool,
) -> PyResult<Bound<'py, PyList>> {
    let jobs: Vec<Job> = jobs
        .try_iter()
        .map_err(|_| config_error("`jobs` must be a list of dicts of simulate() arguments"))?
        .enumerate()
        .map(|(i, d)| job_from_dict(i, &d?))
        .collect::<PyResult<_>>()?;
    let n = jobs.len();
    let threads = match threads {
        Some(0) => return Err(config_error("`threads` must be >= 1 (or None)")),
        Some(t) => t,
        None => std::thread::available_parallelism().map_or(1, |p| p.get()),
    }
    .min(n.max(1));
    let outcomes: Vec<Outcome> = py.detach(|| {
        let next = AtomicUsize::new(0);
        let slots: Vec<Mutex<Option<Outcome>>> = (0..n).map(|_| Mutex::new(None)).collect();
        let run = catch_unwind(AssertUnwindSafe(|| {
            std::thread::scope(|s| {
                for _ in 0..threads {
                    s.spawn(|| loop {
                        let i = next.fetch_add(1, Ordering::Relaxed);
                        if i >= n {
                            break;
                        }
                        let outcome = execute(&jobs[i]);
                        if let Ok(mut slot) = slots[i].lock() {
                            *slot = Some(outcome);
                        }
                    });
                }
            })
        }));
        let lost = match run {
            Ok(()) => "a worker thread ended early".to_owned(),
            Err(p) => panic_message(p),
        };
        slots
            .into_iter()
            .map(|m| {
                m.into_inner().ok().flatten().unwrap_or_else(|| Outcome {
                    result: Err(Failure::Panic(lost.clone())),
                    controller_error: None,
                })
            })
            .collect()
    });
    let results = PyList::empty(py);
    let mut first_error: Option<PyErr> = None;
    for (job, outcome) in jobs.iter().zip(outcomes) {
        match finish(py, job, outcome) {
            Ok(t) => results.append(t)?,
            Err(e) if return_exceptions => results.append(e.into_value(py))?,
            Err(e) => {
                if first_error.is_none() {
                    first_error = Some(e);
                }
                results.append(py.None())?;
            }
        }
    }
    match first_error {
        Some(e) => Err(e),
        None => Ok(results),
    }
}

/// A scenario preset: the robot, surface, torque and end time (it unpacks as the 4-tuple
/// `robot, surface, torque, t_end = naxle.scenario(name)`), plus its terrain and solver
/// settings. `scenario.run()` simulates it with all of them.
#[pyclass(module = "naxle._naxle", frozen, sequence)]
pub struct Scenario {
    name: String,
    robot: Py<Robot>,
    surface: Py<Surface>,
    torque: Py<TorqueSchedule>,
    t_end: f64,
    terrain: Py<Terrain>,
    solver: SolverSettings,
}

impl Scenario {
    fn items(&self, py: Python<'_>) -> [Py<PyAny>; 4] {
        [
            self.robot.clone_ref(py).into_any(),
            self.surface.clone_ref(py).into_any(),
            self.torque.clone_ref(py).into_any(),
            self.t_end
                .into_pyobject(py)
                .map_or_else(|_| py.None(), |f| f.into_any().unbind()),
        ]
    }
}

#[pymethods]
impl Scenario {
    /// The preset's name.
    #[getter]
    fn name(&self) -> String {
        self.name.clone()
    }

    /// The robot.
    #[getter]
    fn robot(&self, py: Python<'_>) -> Py<Robot> {
        self.robot.clone_ref(py)
    }

    /// The surface.
    #[getter]
    fn surface(&self, py: Python<'_>) -> Py<Surface> {
        self.surface.clone_ref(py)
    }

    /// The torque schedule.
    #[getter]
    fn torque(&self, py: Python<'_>) -> Py<TorqueSchedule> {
        self.torque.clone_ref(py)
    }

    /// End time [s].
    #[getter]
    fn t_end(&self) -> f64 {
        self.t_end
    }

    /// The terrain (flat for the paper's cases).
    #[getter]
    fn terrain(&self, py: Python<'_>) -> Py<Terrain> {
        self.terrain.clone_ref(py)
    }

    /// The keyword arguments of `simulate` this scenario sets: `terrain`, `dt_out`, `rtol`,
    /// `atol`, `method`, `max_steps`.
    #[getter]
    fn options<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("terrain", self.terrain.clone_ref(py))?;
        d.set_item("dt_out", self.solver.dt_out)?;
        d.set_item("rtol", self.solver.rtol)?;
        d.set_item("atol", self.solver.atol)?;
        d.set_item(
            "method",
            match self.solver.method {
                Method::Rk45 => "rk45",
                Method::Rk4 => "rk4",
            },
        )?;
        d.set_item("max_steps", self.solver.max_steps)?;
        Ok(d)
    }

    /// Simulates the scenario: `simulate(robot, surface, torque, t_end, **options)` with the
    /// keyword arguments given here replacing those of `options` (e.g. `t_end=1.0`, `rtol=1e-8`).
    #[pyo3(signature = (**kwargs))]
    fn run<'py>(
        &self,
        py: Python<'py>,
        kwargs: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let opts = self.options(py)?;
        let mut t_end = self.t_end.into_pyobject(py)?.into_any();
        if let Some(kw) = kwargs {
            for (k, v) in kw.iter() {
                if k.extract::<String>()? == "t_end" {
                    t_end = v;
                } else {
                    opts.set_item(k, v)?;
                }
            }
        }
        let args = PyTuple::new(
            py,
            [
                self.robot.clone_ref(py).into_any().into_bound(py),
                self.surface.clone_ref(py).into_any().into_bound(py),
                self.torque.clone_ref(py).into_any().into_bound(py),
                t_end,
            ],
        )?;
        py.import("naxle._naxle")?
            .getattr("simulate")?
            .call(args, Some(&opts))
    }

    fn __len__(&self) -> usize {
        4
    }

    fn __getitem__(&self, py: Python<'_>, index: isize) -> PyResult<Py<PyAny>> {
        let i = if index < 0 { index + 4 } else { index };
        if !(0..4).contains(&i) {
            return Err(pyo3::exceptions::PyIndexError::new_err(
                "Scenario index out of range (it unpacks as robot, surface, torque, t_end)",
            ));
        }
        Ok(self.items(py)[i as usize].clone_ref(py))
    }

    fn __iter__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        PyTuple::new(py, self.items(py))?
            .try_iter()
            .map(|i| i.into_any())
    }

    fn __repr__(&self) -> String {
        format!(
            "Scenario({:?}, t_end={}, terrain={})",
            self.name,
            self.t_end,
            self.terrain.get().__repr__()
        )
    }
}

/// A scenario preset (see `scenarios()`): unpacks as `(robot, surface, torque, t_end)`; its
/// terrain and solver settings are `.terrain`, `.options`, and `.run()` simulates all of it.
#[pyfunction]
pub(crate) fn scenario(py: Python<'_>, name: &str) -> PyResult<Scenario> {
    let s = guarded(|| ScenarioConfig::preset(name)?.build())?;
    Ok(Scenario {
        name: name.to_owned(),
        robot: Py::new(py, Robot::from_model(Arc::new(s.model)))?,
        surface: Py::new(
            py,
            Surface {
                surface: Arc::new(s.world.surface),
            },
        )?,
        torque: Py::new(py, TorqueSchedule::from_core(&s.torque))?,
        t_end: s.options.t_end,
        terrain: Py::new(
            py,
            Terrain {
                terrain: Arc::new(s.world.terrain),
            },
        )?,
        solver: s.options.solver,
    })
}

/// Names of the scenario presets.
#[pyfunction]
pub(crate) fn scenarios() -> Vec<String> {
    naxle_core::SCENARIO_PRESETS
        .iter()
        .map(|(n, _)| n.to_string())
        .collect()
}

/// The result of a run: samples on the output grid, and how the run ended.
#[pyclass(module = "naxle._naxle", frozen)]
pub struct Trajectory {
    /// The robot simulated (its configuration is `model.config()`).
    pub(crate) model: Arc<Model>,
    /// The surface and terrain.
    pub(crate) world: Arc<World>,
    /// The samples.
    pub(crate) trajectory: CoreTrajectory,
    /// Solver statistics, final time, and the error that ended the run early.
    pub(crate) summary: RunSummary,
    /// The torque input as JSON (for the metadata of a recording).
    pub(crate) torque: serde_json::Value,
    /// The options of the run (end time, solver settings, initial state).
    pub(crate) options: SimOptions,
}

#[pymethods]
impl Trajectory {
    #[getter]
    fn t<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.trajectory.t.clone().into_pyarray(py)
    }

    #[getter]
    fn q<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let tr = &self.trajectory;
        array2(py, tr.len(), tr.nq, &tr.q)
    }

    #[getter]
    fn v<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let tr = &self.trajectory;
        array2(py, tr.len(), tr.nv, &tr.v)
    }

    #[getter]
    fn tau<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let tr = &self.trajectory;
        array2(py, tr.len(), tr.n_wheels, &tr.tau)
    }

    #[getter]
    fn wheels<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let tr = &self.trajectory;
        wheel_dict(py, &self.model, &tr.wheels, &tr.q, Some(tr.len()))
    }

    #[getter]
    fn energy<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let tr = &self.trajectory;
        let d = PyDict::new(py);
        d.set_item("kinetic", tr.kinetic.clone().into_pyarray(py))?;
        d.set_item("potential", tr.potential.clone().into_pyarray(py))?;
        d.set_item("input_work", tr.input_work.clone().into_pyarray(py))?;
        d.set_item("dissipated", tr.dissipated.clone().into_pyarray(py))?;
        d.set_item("balance_residual", tr.balance_residual().into_pyarray(py))?;
        Ok(d)
    }

    #[getter]
    fn stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = &self.summary.stats;
        let d = PyDict::new(py);
        d.set_item("rhs_evaluations", s.rhs_evaluations)?;
        d.set_item("accepted_steps", s.accepted_steps)?;
        d.set_item("rejected_steps", s.rejected_steps)?;
        Ok(d)
    }

    #[getter]
    fn error(&self) -> Option<String> {
        self.summary.error.as_ref().map(|e| e.to_string())
    }

    #[getter]
    fn t_final(&self) -> f64 {
        self.summary.t_final
    }

    #[getter]
    fn robot(&self) -> Robot {
        Robot::from_model(self.model.clone())
    }

    #[getter]
    fn surface(&self) -> Surface {
        Surface {
            surface: Arc::new(self.world.surface.clone()),
        }
    }

    /// The terrain of the run.
    #[getter]
    fn terrain(&self) -> Terrain {
        Terrain {
            terrain: Arc::new(self.world.terrain.clone()),
        }
    }

    #[getter]
    fn q_names(&self) -> Vec<String> {
        self.model.q_names()
    }

    #[getter]
    fn v_names(&self) -> Vec<String> {
        self.model.v_names()
    }

    fn __len__(&self) -> usize {
        self.trajectory.len()
    }

    /// Writes the trajectory to an MCAP file (the layout of `naxle run`).
    fn to_mcap(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        let info = RunInfo::from_parts(
            "python",
            &self.model,
            self.world.surface.config(),
            &self.world.terrain,
            self.torque.clone(),
            &self.options,
        );
        py.detach(|| {
            catch_unwind(AssertUnwindSafe(|| {
                write_trajectory(
                    &path,
                    &self.model,
                    &self.world.terrain,
                    info,
                    &self.trajectory,
                    &self.summary,
                )
            }))
        })
        .map_err(panic_err)?
        .map(|_| ())
        .map_err(crate::mcap::mcap_err)
    }

    fn __repr__(&self) -> String {
        format!(
            "Trajectory(samples={}, t_final={}, error={:?})",
            self.trajectory.len(),
            self.summary.t_final,
            self.error()
        )
    }
}
