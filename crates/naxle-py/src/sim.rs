//! `simulate`, `simulate_many`, `scenario` and the `Trajectory` they return.
//!
//! A run is prepared with the GIL held (every Python object converted or validated), executed
//! with the GIL released, and turned back into Python objects (or an exception) at the end.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;
use std::sync::Arc;

use naxle_core::config::{Method, OptionValue};
use naxle_core::simulate::TorqueConfig;
use naxle_core::sweep::{default_threads, panic_message, parallel_map, JobResult};
use naxle_core::{
    simulate as core_simulate, Controller, Model, NaxleError as CoreError, RunSummary,
    ScenarioConfig, SimOptions, SimOutput, SolverSettings, StopFlag, TorqueInput,
    TorqueSchedule as CoreSchedule, Trajectory as CoreTrajectory, World, SOLVER_OPTIONS,
};
use naxle_mcap::RunInfo;
use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString, PyTuple};

use crate::convert::{array2, from_json, vec1};
use crate::errors::{config_error, core_err, guarded, new_err, panic_err, Kind};
use crate::interrupt::run_interruptible;
use crate::robot::{wheel_dict, Robot, Surface, TorqueSchedule};
use crate::terrain::{patches_list, world_arg, Terrain};

/// The torque input of a prepared run.
enum Torque {
    Schedule(CoreSchedule),
    /// A drive controller (a `{"controller": ...}` dict), run in Rust.
    Drive(Box<naxle_core::Drive>),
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
    /// The live view of `simulate(..., live=PORT)`: it observes the run beside the trajectory.
    live: Option<std::sync::Mutex<Option<naxle_mcap::McapRecorder>>>,
    /// The sensors of `simulate(..., sensors=...)`, checked against the output grid.
    sensors: Option<naxle_core::SensorSuite>,
}

/// The arguments of `simulate` (and keys of a `simulate_many` job) other than the solver
/// options, which are those of `naxle_core::SOLVER_OPTIONS`.
const RUN_KEYS: &[&str] = &[
    "robot",
    "surface",
    "terrain",
    "patches",
    "torque",
    "t_end",
    "q0",
    "v0",
    "control_period",
];

/// Every key of a `simulate_many` job: [`RUN_KEYS`], then the solver options.
fn job_keys() -> Vec<&'static str> {
    RUN_KEYS
        .iter()
        .copied()
        .chain(SOLVER_OPTIONS.iter().map(|o| o.name))
        .collect()
}

/// The solver settings of a run from the solver options given in Python, `(name, value)` with
/// `None` (or no entry) for the core's default. Each value is read as its option's kind
/// (`naxle_core::SolverOption::kind`), set through `SolverSettings::set` (the conversion of a
/// scenario file) and the whole checked by `SolverSettings::validate`: no default or rule here.
pub(crate) fn solver_settings<'py>(
    given: impl IntoIterator<Item = (&'static str, Option<Bound<'py, PyAny>>)>,
) -> PyResult<SolverSettings> {
    let mut settings = SolverSettings::default();
    for (name, value) in given {
        let Some(value) = value.filter(|v| !v.is_none()) else {
            continue;
        };
        let kind = SOLVER_OPTIONS
            .iter()
            .find(|o| o.name == name)
            .map_or("number", |o| o.kind);
        let wrong = |what: &str| {
            let type_name = value
                .get_type()
                .name()
                .map_or_else(|_| "?".to_owned(), |n| n.to_string());
            config_error(format!("`{name}` must be {what}, not {type_name}"))
        };
        let value = match kind {
            "string" => OptionValue::Text(value.extract().map_err(|_| wrong("a string"))?),
            "integer" => OptionValue::Integer(value.extract().map_err(|_| wrong("an integer"))?),
            _ => OptionValue::Number(value.extract().map_err(|_| wrong("a number"))?),
        };
        settings.set(name, value).map_err(core_err)?;
    }
    settings.validate().map_err(core_err)?;
    Ok(settings)
}

/// The arguments of one run as given.
struct Args<'a, 'py> {
    robot: &'a Robot,
    surface: &'a Bound<'py, PyAny>,
    terrain: Option<&'a Bound<'py, PyAny>>,
    patches: Option<&'a Bound<'py, PyAny>>,
    torque: &'a Bound<'py, PyAny>,
    t_end: f64,
    q0: Option<&'a Bound<'py, PyAny>>,
    v0: Option<&'a Bound<'py, PyAny>>,
    /// Converted and checked by [`solver_settings`].
    solver: SolverSettings,
    control_period: Option<f64>,
}

fn parse_torque(
    torque: &Bound<'_, PyAny>,
    model: &Model,
    control_period: Option<f64>,
) -> PyResult<Torque> {
    let n_wheels = model.n_wheels;
    let callable = torque.is_callable() && torque.cast::<TorqueSchedule>().is_err();
    if !callable && control_period.is_some() {
        return Err(config_error(
            "`control_period` applies only to a callable torque (a controller)",
        ));
    }
    if let Ok(d) = torque.cast::<PyDict>() {
        if d.contains("controller")? {
            // JSON has no NaN or infinity (they become `null`): name such a gain here.
            for key in ["kp", "ki", "tau_max", "chi", "period"] {
                if let Some(x) = d.get_item(key)?.and_then(|x| x.extract::<f64>().ok()) {
                    if !x.is_finite() {
                        return Err(core_err(naxle_core::NaxleError::InvalidParameter {
                            name: format!("torque.{key}"),
                            value: x.to_string(),
                            reason: "must be finite".into(),
                        }));
                    }
                }
            }
            let value = crate::convert::to_json(torque, "the drive configuration")?;
            let config: naxle_core::DriveConfig =
                naxle_core::config::from_json(&value, "the drive configuration", "torque")
                    .map_err(core_err)?;
            return Ok(Torque::Drive(Box::new(guarded(|| {
                config.build(model, "torque")
            })?)));
        }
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
    let world = Arc::new(world_arg(a.surface, a.terrain, a.patches)?);
    let torque = parse_torque(a.torque, &model, a.control_period)?;
    let mut options = SimOptions::new(a.t_end);
    options.solver = a.solver.clone();
    options.q0 =
        a.q0.filter(|x| !x.is_none())
            .map(|x| vec1(x, "q0"))
            .transpose()?;
    options.v0 =
        a.v0.filter(|x| !x.is_none())
            .map(|x| vec1(x, "v0"))
            .transpose()?;
    Ok(Job {
        live: None,
        sensors: None,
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
    // The live view, taken out of the job: it is finished (its queue served at its pace, its
    // server stopped) when the run ends.
    let mut live = job.live.as_ref().and_then(|m| {
        m.lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
            .take()
    });
    let mut core_simulate = |model: &Model,
                             world: &naxle_core::World,
                             input: TorqueInput<'_>,
                             options: &SimOptions|
     -> Result<SimOutput, CoreError> {
        match (live.take(), job.sensors.clone()) {
            (None, None) => core_simulate(model, world, input, options),
            (None, Some(suite)) => {
                naxle_core::simulate_with_sensors(model, world, input, options, suite)
            }
            (Some(mut view), mut suite) => {
                let mut trajectory =
                    naxle_core::Trajectory::with_capacity(model, options.expected_samples());
                if let Some(suite) = &mut suite {
                    suite.reserve(options.t_end);
                }
                let mut tee = naxle_core::simulate::Tee(&mut trajectory, &mut view);
                let summary = match &mut suite {
                    None => naxle_core::run(model, world, input, options, &mut tee)?,
                    Some(suite) => naxle_core::run(
                        model,
                        world,
                        input,
                        options,
                        &mut naxle_core::simulate::Tee(&mut tee, suite),
                    )?,
                };
                // A failure of the live view (a client gone) does not fail the run.
                let _ = view.finish(&summary);
                Ok(SimOutput {
                    trajectory,
                    summary,
                    sensors: suite.map(naxle_core::SensorSuite::into_logs),
                })
            }
        }
    };
    let result = catch_unwind(AssertUnwindSafe(|| match &job.torque {
        Torque::Schedule(s) => core_simulate(
            &job.model,
            &job.world,
            TorqueInput::Schedule(s),
            &job.options,
        ),
        Torque::Drive(d) => core_simulate(
            &job.model,
            &job.world,
            TorqueInput::Drive(Box::new(d.fresh())),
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
        Torque::Drive(d) => serde_json::to_value(d.config()).unwrap_or_default(),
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
            sensors: out.sensors,
            sensor_configs: job
                .sensors
                .as_ref()
                .map(|s| s.configs().to_vec())
                .unwrap_or_default(),
            torque,
            // The stop flag belongs to the call that ran, not to the trajectory.
            options: SimOptions {
                stop: None,
                ..job.options.clone()
            },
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

/// Whether a run is surely short (well under a millisecond of work, at about 0.1 µs per wheel
/// and stage of a step, 0.2 µs per wheel and sample): it then runs on the calling thread,
/// where a Ctrl-C is seen as soon as it returns ([`run_interruptible`]). Each estimate is a
/// floor of the work (RK45 takes steps of 0.4-0.5 ms on the paper's robot, often fewer).
fn is_short(job: &Job) -> bool {
    let settings = &job.options.solver;
    let t_end = job.options.t_end;
    // Right-hand-side evaluations per step: RK45's 6 (and rejections), RK4's 4, and the
    // implicit method's Jacobian columns plus 2.
    let (step, stages) = match settings.method {
        Method::Rk4 => (settings.dt, 7.0),
        Method::Rk45 => (settings.h_max.unwrap_or(f64::INFINITY).min(5e-4), 7.0),
        // RODAS's steps follow the accuracy; the floor assumes RK45's step and the Jacobian.
        Method::Rodas => (
            settings.h_max.unwrap_or(f64::INFINITY).min(5e-4),
            (job.model.nq + job.model.nv + 8) as f64,
        ),
        Method::Implicit | Method::ImplicitEuler => {
            (settings.dt, (job.model.nq + job.model.nv + 2) as f64)
        }
    };
    let wheels = job.model.n_wheels as f64;
    let micros = (t_end / step) * stages * (0.1 * wheels + 0.1)
        + (t_end / settings.dt_out) * (0.2 * wheels + 0.5);
    let controller = matches!(job.torque, Torque::Callable { .. });
    micros.is_finite() && micros < 1000.0 && !controller
}

/// Simulates ``robot`` on ``surface`` over ``terrain`` (a ``Terrain``, a component dict or
/// list of them; default flat) from ``t = 0`` to ``t_end`` [s].
///
/// ``patches``: surface patches (friction zones; docs/terrain.md, "Surface patches"), a patch
/// dict or a list of them (later ones on top; default none: ``surface`` everywhere). A patch is
/// ``{"surface": "ice" or a surface dict, "region": {...}, "blend": 0.05}`` with a region
/// ``{"kind": "rectangle", "corners": [x0, y0, x1, y1], "angle_deg": 0}``, ``{"kind": "circle",
/// "center": [x, y], "radius": r}``, ``{"kind": "polygon", "points": [[x, y], ...]}``,
/// ``{"kind": "half_plane", "point": [x, y], "normal": [nx, ny]}`` (the side the normal points
/// to) or a friction map ``{"kind": "grid", "origin": [x0, y0], "spacing": [dx, dy],
/// "surfaces": [...], "index": [[...], ...]}`` (rows along y of indices into ``surfaces``, -1
/// for none; a grid patch has no ``surface``); NumPy arrays are accepted for the lists. The
/// traction blends across a boundary over ``blend`` metres (0: a switch). A bad patch raises
/// ``ConfigError`` naming ``patches[k].<field>``. The per-wheel output ``surface`` is the index
/// of the surface under each wheel (``Trajectory.surface_labels``).
///
/// ``torque``: ``"paper"`` (the paper's schedule), a ``TorqueSchedule``, a list of
/// ``(t_start, tau)`` pairs, a drive controller run in Rust, or a controller: a callable
/// ``(t, q, v) -> tau`` (W,) called every ``control_period`` seconds from ``t = 0`` and held in
/// between (zero-order hold); ``control_period`` is required for a callable and rejected
/// otherwise. The integrator restarts at every breakpoint and control tick.
///
/// A drive controller is a dict with the keys of a scenario's ``[drive]`` table
/// (docs/control.md), called every ``period`` seconds inside the integration loop with no
/// Python call: ``{"controller": "twist", "kp": 0.05, "ki": 1.0, "tau_max": 1.5, "chi": 1.0,
/// "period": 0.001, "schedule": [(t_start, v, omega), ...]}`` (commanded forward speed [m/s]
/// and yaw rate [rad/s]; ``chi`` the ICR expansion factor, default 1; ``period`` default
/// 0.001 s) or ``{"controller": "wheel_speed", "kp", "ki", "tau_max", "period", "schedule":
/// [(t_start, [omega_0, ..., omega_{W-1}]), ...]}`` (wheel rates [rad/s]): a per-wheel PI
/// (gains ``kp`` [N·m·s/rad], ``ki`` [N·m/rad] ``>= 0``) with anti-windup and the torque limit
/// ``tau_max`` [N·m] ``> 0`` (with ``motor.dc`` the outputs and ``tau_max`` are volts, the gains
/// V·s/rad and V/rad). A bad value raises ``ConfigError`` naming ``torque.<field>``
/// (``torque.kp``, ``torque.schedule[1].t_start``).
///
/// ``q0`` (nq,): initial configuration (default: ``robot.equilibrium(terrain=terrain)``);
/// ``v0`` (nv,):
/// initial velocity (default zero).
///
/// The solver options are those of a scenario's ``[solver]`` table (``solver_options()``
/// lists them with their defaults): ``method`` (``"rk45"``, adaptive Dormand–Prince with
/// tolerances ``rtol``/``atol``, first step ``h0``, largest step ``h_max``; ``"rodas"``,
/// the adaptive L-stable Rosenbrock RODAS4 with the same options, for stiff runs; or
/// ``"rk4"``, ``"implicit"`` (ROS2) or ``"implicit_euler"``, fixed step ``dt``), ``max_steps`` (step
/// budget) and ``dt_out`` (output period, dense output). ``None`` (the default of each) means
/// the core's default. An RK4 ``dt`` beyond RK4's linear stability limit for the robot and
/// surface at standstill (0.1–0.8 ms for the paper robot, by surface) gives a
/// ``RuntimeWarning``.
///
/// ``live=PORT`` serves the run on a Foxglove WebSocket while it is simulated (on
/// ``live_host``, default ``127.0.0.1``; docs/recording.md), paced at ``realtime`` times real
/// time (``None``: as fast as possible): open ``ws://localhost:PORT`` in Foxglove. The call
/// returns when the live view has shown the whole run. A port in use raises ``RecordingError``;
/// ``realtime`` without ``live`` or not finite and > 0 raises ``ValueError``.
///
/// ``sensors``: a list of sensor dicts, the ``[[sensor]]`` tables of a scenario file
/// (docs/sensors.md: ``imu``, ``encoders``, ``motor_torque``, ``gnss``, ``odometry``), each
/// period an integer multiple of ``dt_out``; their noise is seeded by ``seed`` (int, default 0;
/// the same seed gives the same measurements). ``Trajectory.sensors`` holds their logs. A bad
/// sensor raises ``ConfigError`` naming ``sensors[i].<field>``.
///
/// The GIL is released while the simulation runs; a controller takes it back for each call.
/// Raises ``ConfigError`` for bad arguments, ``StepSizeTooSmall``/``TooManySteps``/
/// ``NonFinite`` (``SolverError``) when the integration fails, with the partial trajectory as
/// ``.trajectory``. An exception raised by the controller propagates unchanged; a controller
/// result of the wrong size raises ``ConfigError``. Ctrl-C (SIGINT) stops the run within one
/// integrator step and raises ``KeyboardInterrupt`` with the samples so far as
/// ``.trajectory``.
#[pyfunction]
#[pyo3(signature = (robot, surface, torque, t_end, *, terrain = None, patches = None,
                    q0 = None, v0 = None,
                    method = None, rtol = None, atol = None, h0 = None, h_max = None, dt = None,
                    max_steps = None, dt_out = None, control_period = None, live = None,
                    live_host = "127.0.0.1", realtime = None, sensors = None, seed = 0))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn simulate<'py>(
    py: Python<'py>,
    robot: PyRef<'_, Robot>,
    surface: &Bound<'py, PyAny>,
    torque: &Bound<'py, PyAny>,
    t_end: f64,
    terrain: Option<&Bound<'py, PyAny>>,
    patches: Option<&Bound<'py, PyAny>>,
    q0: Option<&Bound<'py, PyAny>>,
    v0: Option<&Bound<'py, PyAny>>,
    method: Option<Bound<'py, PyAny>>,
    rtol: Option<Bound<'py, PyAny>>,
    atol: Option<Bound<'py, PyAny>>,
    h0: Option<Bound<'py, PyAny>>,
    h_max: Option<Bound<'py, PyAny>>,
    dt: Option<Bound<'py, PyAny>>,
    max_steps: Option<Bound<'py, PyAny>>,
    dt_out: Option<Bound<'py, PyAny>>,
    control_period: Option<f64>,
    live: Option<u16>,
    live_host: &str,
    realtime: Option<f64>,
    sensors: Option<&Bound<'py, PyAny>>,
    seed: u64,
) -> PyResult<Py<Trajectory>> {
    // The names are the core's (`SOLVER_OPTIONS`); python/tests/test_solver_options.py checks
    // that this signature has every one of them.
    let solver = solver_settings([
        ("method", method),
        ("rtol", rtol),
        ("atol", atol),
        ("h0", h0),
        ("h_max", h_max),
        ("dt", dt),
        ("max_steps", max_steps),
        ("dt_out", dt_out),
    ])?;
    let mut job = prepare(&Args {
        robot: &robot,
        surface,
        terrain,
        patches,
        torque,
        t_end,
        q0,
        v0,
        solver,
        control_period,
    })?;
    crate::errors::warn_rk4(py, &job.model, &job.world, &job.options.solver)?;
    job.sensors = crate::sensors::sensors_arg(sensors, &job.model, seed)?;
    if let Some(suite) = &job.sensors {
        crate::errors::guarded(|| {
            suite
                .check_grid(job.options.solver.dt_out, "dt_out")
                .map_err(|e| e.renamed(crate::sensors::rename))
        })?;
    }
    match (live, realtime) {
        (Some(port), _) => {
            let options = live_options(
                Some(port),
                live_host,
                realtime,
                false,
                "sim",
                naxle_mcap::DEFAULT_VIEW_RATE,
            )?;
            let view = match &job.sensors {
                // The view measures with a copy of the suite: the same streams, the same values.
                Some(suite) => naxle_mcap::McapRecorder::live_only_with_sensors(
                    &job.model,
                    &job.world,
                    options,
                    suite.clone(),
                ),
                None => naxle_mcap::McapRecorder::live_only(&job.model, &job.world, options),
            }
            .map_err(crate::mcap::mcap_err)?;
            job.live = Some(std::sync::Mutex::new(Some(view)));
        }
        (None, Some(_)) => {
            return Err(pyo3::exceptions::PyValueError::new_err(
                "realtime paces the live view: give live=PORT too",
            ))
        }
        (None, None) => {}
    }
    let stop = StopFlag::new();
    job.options.stop = Some(stop.clone());
    let inline = is_short(&job) && job.live.is_none();
    let (outcome, interrupt) = run_interruptible(py, &stop, inline, || execute(&job))?;
    let result = finish(py, &job, outcome);
    match interrupt {
        None => result,
        Some(e) => {
            // The run stopped at its next step: its samples so far go with the exception.
            let partial = match &result {
                Ok(t) => Some(t.clone_ref(py).into_any()),
                Err(err) => err.value(py).getattr("trajectory").ok().map(Bound::unbind),
            };
            e.value(py).setattr("trajectory", partial)?;
            Err(e)
        }
    }
}

/// The recording options of the Python keywords (`live=PORT` on `host`, `realtime`, `forces`,
/// `time_base`, `view_rate`), checked: a bad value is a `ValueError` naming the keyword.
fn live_options(
    port: Option<u16>,
    host: &str,
    realtime: Option<f64>,
    forces: bool,
    time_base: &str,
    view_rate: f64,
) -> PyResult<naxle_mcap::RecordOptions> {
    let value_error =
        |e: naxle_mcap::McapError| pyo3::exceptions::PyValueError::new_err(e.to_string());
    let options = naxle_mcap::RecordOptions {
        time_base: naxle_mcap::TimeBase::from_name(time_base).map_err(value_error)?,
        forces,
        live: port.map(|port| naxle_mcap::LiveOptions {
            host: host.to_string(),
            port,
        }),
        realtime,
        view_rate,
    };
    options.check().map_err(value_error)?;
    Ok(options)
}

/// The error `e` of job `index` of `simulate_many`, marked with the job: a note
/// "in simulate_many jobs[index]" and the attribute `job_index`.
fn job_error(index: usize, e: PyErr) -> PyErr {
    Python::attach(|py| {
        let value = e.value(py);
        if value.getattr("job_index").is_err() {
            let _ = value.call_method1("add_note", (format!("in simulate_many jobs[{index}]"),));
            let _ = value.setattr("job_index", index);
        }
    });
    e
}

/// Reads the job dict `jobs[index]`.
fn job_from_dict(index: usize, d: &Bound<'_, PyAny>) -> PyResult<Job> {
    let d = d.cast::<PyDict>().map_err(|_| {
        config_error(format!(
            "jobs[{index}] must be a dict of simulate() arguments"
        ))
    })?;
    let keys = job_keys();
    for key in d.keys() {
        let key: String = key.extract()?;
        if !keys.contains(&key.as_str()) {
            return Err(config_error(format!(
                "jobs[{index}]: unknown key `{key}`; expected one of: {}",
                keys.join(", ")
            )));
        }
    }
    let get = |k: &str| d.get_item(k);
    let required = |k: &str| -> PyResult<Bound<'_, PyAny>> {
        get(k)?.ok_or_else(|| config_error(format!("jobs[{index}]: missing key `{k}`")))
    };
    let note = |e: PyErr| job_error(index, e);
    let robot_obj = required("robot")?;
    let robot = robot_obj
        .cast::<Robot>()
        .map_err(|_| config_error(format!("jobs[{index}]: `robot` must be a naxle.Robot")))?;
    let surface = required("surface")?;
    let terrain = get("terrain")?;
    let patches = get("patches")?;
    let torque = required("torque")?;
    let number = |k: &str, x: Bound<'_, PyAny>| -> PyResult<f64> {
        x.extract().map_err(|_| {
            let type_name = x
                .get_type()
                .name()
                .map_or_else(|_| "?".to_owned(), |n| n.to_string());
            config_error(format!(
                "jobs[{index}]: `{k}` must be a number, not {type_name}"
            ))
        })
    };
    let t_end = number("t_end", required("t_end")?).map_err(note)?;
    let q0 = get("q0")?;
    let v0 = get("v0")?;
    let solver = solver_settings(
        SOLVER_OPTIONS
            .iter()
            .map(|o| Ok((o.name, get(o.name)?)))
            .collect::<PyResult<Vec<_>>>()?,
    )
    .map_err(note)?;
    let control_period = get("control_period")?
        .filter(|x| !x.is_none())
        .map(|x| number("control_period", x).map_err(note))
        .transpose()?;
    prepare(&Args {
        robot: robot.get(),
        surface: &surface,
        terrain: terrain.as_ref(),
        patches: patches.as_ref(),
        torque: &torque,
        t_end,
        q0: q0.as_ref(),
        v0: v0.as_ref(),
        solver,
        control_period,
    })
    .map_err(note)
}

/// Runs several simulations in parallel on Rust threads with the GIL released.
///
/// Each job is a dict of ``simulate``'s arguments (``robot``, ``surface``, ``torque``,
/// ``t_end`` required; the keyword arguments optional; unknown keys raise ``ConfigError``).
/// ``threads``: number of worker threads (default: the number of CPUs, at most the number of
/// jobs). Results are in job order and equal those of serial ``simulate`` calls. Controllers
/// (callables) are allowed but take the GIL for each call, so they run one at a time.
///
/// Arguments are checked before anything runs. If a run fails, with
/// ``return_exceptions=False`` the first failure (in job order) is raised after every job has
/// finished; with ``True`` its entry in the list is the exception instance instead. Every
/// error of a job (a bad argument or a failed run) names it: its ``job_index`` attribute is the
/// job's index in ``jobs`` and a note says "in simulate_many jobs[i]".
///
/// Ctrl-C (SIGINT) stops every running job after its current step, starts no other, and
/// raises ``KeyboardInterrupt`` whose ``.results`` has one entry per job: the ``Trajectory``
/// of a job that finished, the exception of one that failed or was interrupted (its
/// ``.trajectory`` holds the samples so far), ``None`` for one that never started.
#[pyfunction]
#[pyo3(signature = (jobs, threads = None, return_exceptions = false))]
pub(crate) fn simulate_many<'py>(
    py: Python<'py>,
    jobs: &Bound<'py, PyAny>,
    threads: Option<Bound<'py, PyAny>>,
    return_exceptions: bool,
) -> PyResult<Bound<'py, PyList>> {
    let mut jobs: Vec<Job> = jobs
        .try_iter()
        .map_err(|_| config_error("`jobs` must be a list of dicts of simulate() arguments"))?
        .enumerate()
        .map(|(i, d)| {
            d.and_then(|d| job_from_dict(i, &d))
                .map_err(|e| job_error(i, e))
        })
        .collect::<PyResult<_>>()?;
    let threads = match threads.filter(|t| !t.is_none()) {
        None => default_threads(),
        Some(t) => match t.extract::<i64>() {
            Ok(n) if n >= 1 => usize::try_from(n).unwrap_or(usize::MAX),
            _ => {
                return Err(config_error(format!(
                    "`threads` must be an integer >= 1 (or None), got {}",
                    t.repr()?
                )))
            }
        },
    };
    let stop = StopFlag::new();
    for job in &mut jobs {
        job.options.stop = Some(stop.clone());
    }
    // The sweep's thread pool; `execute` catches a panic of its own run, the pool any other.
    let (outcomes, interrupt) = run_interruptible(py, &stop, false, || {
        parallel_map(
            jobs.len(),
            threads,
            &|i| execute(&jobs[i]),
            &|_| {},
            Some(&stop),
        )
    })?;
    let results = PyList::empty(py);
    let mut first_error: Option<PyErr> = None;
    for (index, (job, outcome)) in jobs.iter().zip(outcomes).enumerate() {
        let outcome = match outcome {
            JobResult::Done(outcome) => outcome,
            JobResult::Panicked(message) => Outcome {
                result: Err(Failure::Panic(message)),
                controller_error: None,
            },
            JobResult::NotStarted => {
                results.append(py.None())?;
                continue;
            }
        };
        match finish(py, job, outcome).map_err(|e| job_error(index, e)) {
            Err(e) if interrupt.is_some() => results.append(e.into_value(py))?,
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
    if let Some(e) = interrupt {
        e.value(py).setattr("results", results)?;
        return Err(e);
    }
    match first_error {
        Some(e) => Err(e),
        None => Ok(results),
    }
}

/// A scenario preset or file: unpacks as ``robot, surface, torque, t_end =
/// naxle.scenario(name)`` (as in naxle 0.1), and also carries its ``terrain``, surface
/// ``patches``, ``sensors`` and solver ``options``; ``scenario.run()`` simulates all of it.
#[pyclass(module = "naxle._naxle", frozen, sequence)]
pub struct Scenario {
    name: String,
    robot: Py<Robot>,
    surface: Py<Surface>,
    /// A `TorqueSchedule`, or the drive configuration as a dict.
    torque: Py<PyAny>,
    t_end: f64,
    terrain: Py<Terrain>,
    /// The surface patches (`[[surface_patch]]`).
    patches: naxle_core::SurfacePatches,
    solver: SolverSettings,
    /// The `[[sensor]]` tables.
    sensors: Vec<naxle_core::sensors::SensorConfig>,
    /// The initial state of a scenario file's `[initial]` table.
    q0: Option<Vec<f64>>,
    v0: Option<Vec<f64>>,
}

impl Scenario {
    /// The Python scenario of a built one, named `name`.
    fn from_core(py: Python<'_>, name: String, s: naxle_core::Scenario) -> PyResult<Scenario> {
        Ok(Scenario {
            name,
            robot: Py::new(py, Robot::from_model(Arc::new(s.model)))?,
            surface: Py::new(
                py,
                Surface {
                    surface: Arc::new(s.world.surface),
                },
            )?,
            torque: match &s.input {
                naxle_core::ScenarioInput::Schedule(t) => {
                    Py::new(py, TorqueSchedule::from_core(t))?.into_any()
                }
                naxle_core::ScenarioInput::Drive(d) => {
                    let value = serde_json::to_value(d.config()).unwrap_or_default();
                    from_json(py, &value)?.unbind()
                }
            },
            t_end: s.options.t_end,
            terrain: Py::new(
                py,
                Terrain {
                    terrain: Arc::new(s.world.terrain),
                },
            )?,
            patches: s.world.patches,
            solver: s.options.solver,
            sensors: s.config.sensors,
            q0: s.options.q0,
            v0: s.options.v0,
        })
    }

    fn items(&self, py: Python<'_>) -> [Py<PyAny>; 4] {
        [
            self.robot.clone_ref(py).into_any(),
            self.surface.clone_ref(py).into_any(),
            self.torque.clone_ref(py),
            self.t_end
                .into_pyobject(py)
                .map_or_else(|_| py.None(), |f| f.into_any().unbind()),
        ]
    }
}

#[pymethods]
impl Scenario {
    /// The preset's name (a file's stem for ``load_scenario``).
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

    /// The torque input: a ``TorqueSchedule``, or the drive controller as a dict
    /// (``{"controller": "twist", ...}``, the schema of a scenario's ``[drive]`` table).
    #[getter]
    fn torque(&self, py: Python<'_>) -> Py<PyAny> {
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

    /// The surface patches (the scenario's ``[[surface_patch]]`` tables) as a list of dicts, the
    /// schema of ``simulate``'s ``patches`` (empty for none).
    #[getter]
    fn patches<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        patches_list(py, &self.patches)
    }

    /// The sensors (the scenario's ``[[sensor]]`` tables) as a list of dicts, the schema of
    /// ``simulate``'s ``sensors`` (empty for none; every preset has none).
    #[getter]
    fn sensors<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let value = serde_json::to_value(&self.sensors)
            .map_err(|e| config_error(format!("the scenario's sensors: {e}")))?;
        from_json(py, &value)
    }

    /// The keyword arguments of ``simulate`` the scenario sets: ``terrain``, ``patches``,
    /// ``sensors`` (``None`` for none), ``q0`` and ``v0`` (a file's ``[initial]`` state, else
    /// ``None``) and every solver option of ``solver_options()`` (``None`` for one the scenario
    /// leaves unset).
    #[getter]
    fn options<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("terrain", self.terrain.clone_ref(py))?;
        d.set_item("patches", self.patches(py)?)?;
        if self.sensors.is_empty() {
            d.set_item("sensors", py.None())?;
        } else {
            d.set_item("sensors", self.sensors(py)?)?;
        }
        d.set_item("q0", self.q0.clone())?;
        d.set_item("v0", self.v0.clone())?;
        for o in SOLVER_OPTIONS {
            d.set_item(o.name, from_json(py, &self.solver.get(o.name))?)?;
        }
        Ok(d)
    }

    /// ``simulate(robot, surface, torque, t_end, **options)``; keyword arguments given here
    /// (``t_end=1.0``, ``rtol=1e-8``, ``terrain=...``, ``patches=...``) replace those of the
    /// scenario.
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
                self.torque.clone_ref(py).into_bound(py),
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
            "Scenario({:?}, t_end={}, terrain={}, patches={})",
            self.name,
            self.t_end,
            self.terrain.get().__repr__(),
            self.patches.len()
        )
    }
}

/// A scenario preset (``scenarios()``): unpacks as ``(robot, surface, torque, t_end)``,
/// ready for ``simulate(*naxle.scenario("paper-case1"))``; a terrain or surface-patch preset
/// runs with its terrain and patches by ``naxle.scenario("ridge").run()``.
#[pyfunction]
pub(crate) fn scenario(py: Python<'_>, name: &str) -> PyResult<Scenario> {
    let s = guarded(|| ScenarioConfig::preset(name)?.build())?;
    Scenario::from_core(py, name.to_owned(), s)
}

/// Reads a scenario file (the format of ``naxle run``: TOML, or JSON with a ``.json``
/// extension; docs/configuration.md): its robot, surface, torque input or drive controller,
/// terrain (grid files relative to the file), surface patches, sensors, initial state, solver
/// settings and end time, as a ``Scenario``; ``load_scenario(path).run()`` simulates what
/// ``naxle run path`` records. ``OSError`` if the file cannot be read, ``ConfigError`` naming
/// the file and the field if it does not parse or validate.
#[pyfunction]
pub(crate) fn load_scenario(py: Python<'_>, path: PathBuf) -> PyResult<Scenario> {
    let text = naxle_core::config::read_config_text(&path).map_err(PyErr::from)?;
    let s = guarded(|| ScenarioConfig::from_file_text(&path, &text)?.build())?;
    let name = path.file_stem().map_or_else(
        || "scenario".to_owned(),
        |n| n.to_string_lossy().into_owned(),
    );
    Scenario::from_core(py, name, s)
}

/// The solver options, in documentation order: ``{name: {"default", "kind", "unit", "unset",
/// "doc"}}``. They are the keyword arguments of ``simulate``, the solver keys of a
/// ``simulate_many`` job and of a sweep base, the sweep paths ``solver.<name>``, the keys of a
/// scenario's ``[solver]`` table and the flags of ``naxle run``; ``default`` is ``None`` where
/// ``unset`` says what no value means (``h0``: automatic, ``h_max``: unbounded).
#[pyfunction]
pub(crate) fn solver_options(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let out = PyDict::new(py);
    for o in SOLVER_OPTIONS {
        let d = PyDict::new(py);
        d.set_item("default", from_json(py, &o.default_value())?)?;
        d.set_item("kind", o.kind)?;
        d.set_item("unit", o.unit)?;
        d.set_item("unset", o.unset)?;
        d.set_item("doc", o.doc)?;
        out.set_item(o.name, d)?;
    }
    Ok(out)
}

/// Names of the scenario presets (``paper-case1`` … ``paper-case4``, the terrain presets
/// ``ridge``, ``grade``, ``washboard``, ``uneven-turn``, and the twist-driven squares
/// ``square-gravel``, ``square-ice``, and the surface-patch presets ``split-mu``,
/// ``gravel-ice-turn``).
#[pyfunction]
pub(crate) fn scenarios() -> Vec<String> {
    naxle_core::SCENARIO_PRESETS
        .iter()
        .map(|(n, _)| n.to_string())
        .collect()
}

/// The result of ``simulate``: ``T`` samples on the output grid ``0, dt_out, 2 dt_out, ...,
/// t_end`` (the end time is always included). Each attribute access returns new arrays.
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
    /// The sensor logs of a run with `sensors=`.
    pub(crate) sensors: Option<Vec<naxle_core::SensorLog>>,
    /// The configurations of those sensors (for the metadata of a recording: their rates).
    pub(crate) sensor_configs: Vec<naxle_core::SensorConfig>,
    /// The torque input as JSON (for the metadata of a recording).
    pub(crate) torque: serde_json::Value,
    /// The options of the run (end time, solver settings, initial state).
    pub(crate) options: SimOptions,
}

#[pymethods]
impl Trajectory {
    /// Sample times (T,) [s].
    #[getter]
    fn t<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.trajectory.t.clone().into_pyarray(py)
    }

    /// Configurations (T, nq).
    #[getter]
    fn q<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let tr = &self.trajectory;
        array2(py, tr.len(), tr.nq, &tr.q)
    }

    /// Reduced velocities (T, nv).
    #[getter]
    fn v<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let tr = &self.trajectory;
        array2(py, tr.len(), tr.nv, &tr.v)
    }

    /// Motor torques in force (T, W) [N·m]: the delivered torques (the commanded ones clamped by
    /// the robot's ``motor.limits``, if any; with ``motor.dc`` the motors' torques for the
    /// commanded voltages).
    #[getter]
    fn tau<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let tr = &self.trajectory;
        array2(py, tr.len(), tr.n_wheels, &tr.tau)
    }

    /// Per-wheel outputs, each (T, W), keyed as ``wheel_quantities()`` lists them (the keys
    /// of ``Robot.wheel_state``).
    #[getter]
    fn wheels<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let tr = &self.trajectory;
        wheel_dict(py, self.model.n_wheels, &tr.wheels, Some(tr.len()))
    }

    /// Energies, each (T,) [J]: ``kinetic``, ``potential``, ``input_work`` (cumulative motor
    /// work), ``dissipated`` (cumulative losses) and ``balance_residual``
    /// (``E(t) − E(0) − (input_work − dissipated)``, zero up to the solver tolerance).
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

    /// The sensor logs of a run with ``sensors=``: a dict name → ``{"t": (K,), channel: (K,
    /// width), ..., "truth": {channel: (K, width), ...}}`` (channels per kind: docs/sensors.md);
    /// empty without sensors.
    #[getter]
    fn sensors<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        crate::sensors::logs_dict(py, self.sensors.iter().flatten())
    }

    /// Solver statistics: ``rhs_evaluations``, ``accepted_steps``, ``rejected_steps``.
    #[getter]
    fn stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = &self.summary.stats;
        let d = PyDict::new(py);
        d.set_item("rhs_evaluations", s.rhs_evaluations)?;
        d.set_item("accepted_steps", s.accepted_steps)?;
        d.set_item("rejected_steps", s.rejected_steps)?;
        Ok(d)
    }

    /// ``None`` for a complete run; the message of the failure for the partial trajectory
    /// attached to a ``SolverError``.
    #[getter]
    fn error(&self) -> Option<String> {
        self.summary.error.as_ref().map(|e| e.to_string())
    }

    /// The time reached (``t_end`` for a complete run).
    #[getter]
    fn t_final(&self) -> f64 {
        self.summary.t_final
    }

    /// The robot simulated.
    #[getter]
    fn robot(&self) -> Robot {
        Robot::from_model(self.model.clone())
    }

    /// The surface simulated.
    #[getter]
    fn surface(&self) -> Surface {
        Surface {
            surface: Arc::new(self.world.surface.clone()),
        }
    }

    /// The terrain simulated.
    #[getter]
    fn terrain(&self) -> Terrain {
        Terrain {
            terrain: Arc::new(self.world.terrain.clone()),
        }
    }

    /// The surface patches simulated, as a list of dicts (the schema of ``simulate``'s
    /// ``patches``; empty for none).
    #[getter]
    fn patches<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        patches_list(py, &self.world.patches)
    }

    /// Labels of the surfaces by the index of the per-wheel output ``surface``: 0 the base
    /// ``surface``, then the surfaces of ``patches`` in order (a preset name, ``table``, or
    /// ``<preset> (modified)``).
    #[getter]
    fn surface_labels(&self) -> Vec<String> {
        self.world.surface_labels()
    }

    /// Names of the columns of ``q``.
    #[getter]
    fn q_names(&self) -> Vec<String> {
        self.model.q_names()
    }

    /// Names of the columns of ``v``.
    #[getter]
    fn v_names(&self) -> Vec<String> {
        self.model.v_names()
    }

    fn __len__(&self) -> usize {
        self.trajectory.len()
    }

    /// Writes the trajectory to an MCAP file at ``path``, in the layout of ``naxle run``
    /// (protobuf topics: the exact record ``/naxle/trajectory``, the viewer topics
    /// ``/naxle/body``, ``/naxle/wheels``, ``/naxle/energy`` and ``/tf``, the scene, the trail
    /// and the terrain; with ``sensors=``, one
    /// topic ``/naxle/sensors/<name>`` per sensor; a ``naxle`` metadata record with the robot,
    /// surface, torque and solver configuration; a ``naxle.error`` record for a failed run;
    /// ``docs/recording.md``). ``read_mcap`` reads it back with ``t``, ``q``, ``v`` and the
    /// sensor logs equal bit for bit. ``forces=True`` adds the traction arrows
    /// (``/naxle/forces``); ``time_base="wall"`` stamps the messages from now instead of 0.
    /// ``live=PORT`` serves the run on a Foxglove WebSocket (``live_host``, default
    /// ``127.0.0.1``) while it is written, at ``realtime`` times real time (``None``: as fast
    /// as possible). ``view_rate`` is the rate in Hz of the viewer topics (``/tf``,
    /// ``/naxle/body``, ``/naxle/wheels``, …; ``float("inf")``: every sample); the exact
    /// record ``/naxle/trajectory`` has every sample. Raises ``RecordingError`` (an
    /// ``OSError``) when the file cannot be written and ``ValueError`` for a bad option.
    #[pyo3(signature = (path, *, forces = false, time_base = "sim", live = None,
                        live_host = "127.0.0.1", realtime = None, view_rate = 25.0))]
    #[allow(clippy::too_many_arguments)] // Python keyword arguments
    fn to_mcap(
        &self,
        py: Python<'_>,
        path: PathBuf,
        forces: bool,
        time_base: &str,
        live: Option<u16>,
        live_host: &str,
        realtime: Option<f64>,
        view_rate: f64,
    ) -> PyResult<()> {
        let options = live_options(live, live_host, realtime, forces, time_base, view_rate)?;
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
                naxle_mcap::write_run(
                    &path,
                    &self.model,
                    &self.world,
                    info,
                    naxle_mcap::FinishedRun {
                        trajectory: &self.trajectory,
                        summary: &self.summary,
                        sensors: self.sensors.as_deref().unwrap_or(&[]),
                        sensor_configs: &self.sensor_configs,
                    },
                    options,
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
