//! `Sim` and `SimBatch`: the stepping simulator of one robot and of a batch (thin wrappers of
//! `naxle_core::Sim` and `naxle_core::SimBatch`).

use std::sync::Arc;

use naxle_core::integrate::Stats;
use naxle_core::sweep::default_threads;
use naxle_core::{Model, NaxleError as CoreError, Sim as CoreSim, SimBatch as CoreBatch};
use naxle_core::{SolverSettings, World};
use numpy::ndarray::Array2;
use numpy::{AllowTypeChange, IntoPyArray, PyArray1, PyArray2, PyArrayLikeDyn};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyFloat, PyList, PyTuple};

use crate::convert::{array2, vec1};
use crate::errors::{config_error, guarded};
use crate::robot::{wheel_dict, Robot};
use crate::sim::solver_settings;
use crate::terrain::world_arg;

/// The solver settings of a `Sim`/`SimBatch`: the solver options of `simulate` but `dt`
/// (the step period here; the fixed-step methods' step is `rk4_dt`) and `dt_out` (no output grid).
#[allow(clippy::too_many_arguments)]
fn step_solver<'py>(
    method: Option<Bound<'py, PyAny>>,
    rtol: Option<Bound<'py, PyAny>>,
    atol: Option<Bound<'py, PyAny>>,
    h0: Option<Bound<'py, PyAny>>,
    h_max: Option<Bound<'py, PyAny>>,
    rk4_dt: Option<Bound<'py, PyAny>>,
    max_steps: Option<Bound<'py, PyAny>>,
) -> PyResult<SolverSettings> {
    solver_settings([
        ("method", method),
        ("rtol", rtol),
        ("atol", atol),
        ("h0", h0),
        ("h_max", h_max),
        ("dt", rk4_dt),
        ("max_steps", max_steps),
    ])
    .map_err(|e| {
        // The core names the fixed step `solver.dt`; here that keyword is `rk4_dt`.
        Python::attach(|py| {
            let msg = e.value(py).to_string();
            if msg.contains("solver.dt`") {
                let renamed = msg.replace("solver.dt`", "rk4_dt` (solver.dt)");
                crate::errors::new_err(crate::errors::Kind::Config, renamed)
            } else {
                e
            }
        })
    })
}

/// Two 1-D arrays (`q`, `v`).
type Pair1<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>);
/// Two 2-D arrays (`q`/`v` of a batch, or `A_d`/`B_d`).
type Pair2<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>);

fn dt_arg(dt: f64) -> PyResult<f64> {
    if dt.is_finite() && dt > 0.0 {
        Ok(dt)
    } else {
        Err(config_error(format!(
            "`dt` (the step period) must be finite and > 0, got {dt}"
        )))
    }
}

fn stats_dict<'py>(py: Python<'py>, s: Stats) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("rhs_evaluations", s.rhs_evaluations)?;
    d.set_item("accepted_steps", s.accepted_steps)?;
    d.set_item("rejected_steps", s.rejected_steps)?;
    Ok(d)
}

fn optional<'a, 'py>(x: Option<&'a Bound<'py, PyAny>>) -> Option<&'a Bound<'py, PyAny>> {
    x.filter(|x| !x.is_none())
}

/// A stepping simulator of one robot: ``reset`` it, then ``step(tau)`` advances exactly ``dt``
/// seconds with the torques ``tau`` (W,) held.
///
/// ``Sim(robot, surface, *, terrain=None, patches=None, dt, method=None, rtol=None, atol=None,
/// h0=None, h_max=None, rk4_dt=None, max_steps=None)``: ``patches`` as for ``simulate``; ``dt``
/// [s] is the step period; the solver options are those of ``simulate``
/// (``solver_options()``), except that the fixed step of ``rk4``/``implicit``/``implicit_euler``
/// is ``rk4_dt`` (``simulate``'s ``dt``) and there is no ``dt_out``; an RK4 step beyond its
/// stability limit gives a ``RuntimeWarning`` as in ``simulate``. The integrator restarts at every step boundary (adaptive inside
/// with RK45), so ``N`` steps with torques ``tau_k`` give what ``simulate`` gives with the
/// schedule ``[(k * dt, tau_k)]``. ``max_steps`` is a budget per step. Starts at the equilibrium
/// (``reset()``). Bad arguments raise ``ConfigError`` naming the argument.
///
/// ``sensors``: a list of sensor dicts (the ``[[sensor]]`` tables of a scenario file,
/// docs/sensors.md), measured after every reset and step on the step grid (each period an integer
/// multiple of ``dt``); ``seed`` (int) seeds their noise; ``measurements`` holds the latest.
#[pyclass(module = "naxle._naxle")]
pub struct Sim {
    sim: CoreSim,
}

#[pymethods]
impl Sim {
    #[new]
    #[pyo3(signature = (robot, surface, *, terrain = None, patches = None, dt, method = None,
                        rtol = None, atol = None, h0 = None, h_max = None, rk4_dt = None,
                        max_steps = None, sensors = None, seed = 0))]
    #[allow(clippy::too_many_arguments)]
    fn new<'py>(
        py: Python<'py>,
        robot: PyRef<'_, Robot>,
        surface: &Bound<'py, PyAny>,
        terrain: Option<&Bound<'py, PyAny>>,
        patches: Option<&Bound<'py, PyAny>>,
        dt: f64,
        method: Option<Bound<'py, PyAny>>,
        rtol: Option<Bound<'py, PyAny>>,
        atol: Option<Bound<'py, PyAny>>,
        h0: Option<Bound<'py, PyAny>>,
        h_max: Option<Bound<'py, PyAny>>,
        rk4_dt: Option<Bound<'py, PyAny>>,
        max_steps: Option<Bound<'py, PyAny>>,
        sensors: Option<&Bound<'py, PyAny>>,
        seed: u64,
    ) -> PyResult<Sim> {
        let dt = dt_arg(dt)?;
        let solver = step_solver(method, rtol, atol, h0, h_max, rk4_dt, max_steps)?;
        let world = Arc::new(world_arg(surface, terrain, patches)?);
        let model = robot.model.clone();
        let suite = crate::sensors::sensors_arg(sensors, &model, seed)?;
        crate::errors::warn_rk4(py, &model, &world, &solver)?;
        let mut sim = guarded(|| CoreSim::new(model, world, solver, dt))?;
        if suite.is_some() {
            guarded(|| {
                sim.set_sensors(suite)
                    .map_err(|e| e.renamed(crate::sensors::rename))
            })?;
        }
        Ok(Sim { sim })
    }

    /// Resets to ``t = 0`` at ``q0`` (nq,) (default: the equilibrium at the origin on the
    /// terrain) and ``v0`` (nv,) (default zero); the energy integrals and statistics restart.
    ///
    /// ``seed`` (int): restarts the sensors' noise streams from it first (Gymnasium's
    /// ``reset(seed=...)``); without it they go on. The sensors measure the new state.
    ///
    /// ``ConfigError`` naming ``q0``/``v0`` for a wrong size or a non-finite value.
    #[pyo3(signature = (q0 = None, v0 = None, seed = None))]
    fn reset(
        &mut self,
        q0: Option<&Bound<'_, PyAny>>,
        v0: Option<&Bound<'_, PyAny>>,
        seed: Option<u64>,
    ) -> PyResult<()> {
        let q0 = optional(q0).map(|x| vec1(x, "q0")).transpose()?;
        let v0 = optional(v0).map(|x| vec1(x, "v0")).transpose()?;
        if let Some(seed) = seed {
            self.sim.reseed(seed);
        }
        guarded(|| self.sim.reset(q0.as_deref(), v0.as_deref()))
    }

    /// The latest measurement of each sensor: a dict name → ``{"t": float, channel: (width,),
    /// ..., "truth": {channel: (width,), ...}}``, or ``None`` for a sensor that has not measured
    /// yet; empty without sensors.
    #[getter]
    fn measurements<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        crate::sensors::measurements_dict(py, self.sim.sensors())
    }

    /// Advances exactly ``dt`` with the torques ``tau`` (W,) [N·m] held (armature voltages [V]
    /// with ``motor.dc``); returns the new ``(q, v)`` (copies).
    ///
    /// ``ConfigError`` for a ``tau`` of the wrong size or with NaN/inf (nothing changes then).
    /// A failed integration raises the ``SolverError`` subclass (``TooManySteps``,
    /// ``StepSizeTooSmall``, ``NonFinite``) and leaves the state, ``t`` and the energies at the
    /// start of the failed step, so the caller may retry with other torques or ``reset``.
    fn step<'py>(&mut self, py: Python<'py>, tau: &Bound<'py, PyAny>) -> PyResult<Pair1<'py>> {
        let tau = vec1(tau, "tau")?;
        // One step is short (tens of µs): it runs with the GIL held.
        guarded(|| self.sim.step(&tau))?;
        Ok((
            PyArray1::from_slice(py, self.sim.q()),
            PyArray1::from_slice(py, self.sim.v()),
        ))
    }

    /// The pure transition ``(q, v, tau) -> (q', v')`` of one step in one call: ``reset(q, v)``
    /// then ``step(tau)``; returns the new ``(q, v)`` as lists of floats.
    ///
    /// For loops that step from states they hold themselves (``naxle.gym``): every call starts at
    /// ``t = 0`` with a fresh integrator, so equal arguments give equal results whatever came
    /// before, as ``reset`` + ``step`` do, without their two calls and four array conversions.
    /// ``q`` (nq,), ``v`` (nv,) and ``tau`` (W,) are array-likes (lists of floats are the fast
    /// path); lists come back because a caller reading a few entries in Python does so faster
    /// from a list than from an array (``numpy.asarray`` makes arrays of them). The simulator
    /// is left as ``step`` leaves it (``t = dt``; ``q``, ``v``, ``tau``, ``wheels``, ``energy``
    /// and ``measurements`` those of the transition).
    ///
    /// ``ConfigError`` naming ``q``/``v``/``tau`` for a wrong size or a NaN/inf (nothing changes
    /// then). A failed integration raises the ``SolverError`` subclass and leaves the simulator
    /// as ``reset(q, v)`` leaves it.
    fn transition<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
        tau: &Bound<'py, PyAny>,
    ) -> PyResult<(Bound<'py, PyList>, Bound<'py, PyList>)> {
        let (nq, nv, w) = {
            let m = self.sim.model();
            (m.nq, m.nv, m.n_wheels)
        };
        let q = floats(q, "q")?;
        let v = floats(v, "v")?;
        let tau = floats(tau, "tau")?;
        guarded(|| {
            check_floats("q", &q, nq)?;
            check_floats("v", &v, nv)?;
            check_floats("tau", &tau, w)?;
            self.sim.reset(Some(&q), Some(&v))?;
            self.sim.step(&tau)
        })?;
        Ok((
            PyList::new(py, self.sim.q())?,
            PyList::new(py, self.sim.v())?,
        ))
    }

    /// Sets the state to ``(q, v)`` without resetting ``t``, the energy integrals or the
    /// integrator's step-size proposal (``reset`` restarts all of them).
    fn set_state(&mut self, q: &Bound<'_, PyAny>, v: &Bound<'_, PyAny>) -> PyResult<()> {
        let (q, v) = (vec1(q, "q")?, vec1(v, "v")?);
        guarded(|| self.sim.set_state(&q, &v))
    }

    /// The discrete Jacobians ``(A_d, B_d)`` of one step from the current state with torques
    /// ``tau`` (W,): ``A_d`` (nq+nv, nq+nv) and ``B_d`` (nq+nv, W) of ``x+ = step(x, tau)`` with
    /// ``x = (q, v)``.
    ///
    /// Central finite differences with scaled steps ``h_i = eps**(1/3) * max(1, |x_i|)``
    /// (about 6e-6), on copies of the simulator (this one is unchanged); about 1e-10 relative
    /// for a smooth step map (RK4); with RK45 the adaptive step choice adds an error of about
    /// the local error estimate over ``h`` (use ``rtol <= 1e-8``). The travels ``eta_j, rho_j``
    /// of ``q`` are integrated constraint coordinates (their rates follow from ``v``; nothing
    /// depends on their values): their columns of ``A_d`` are unit vectors. Costs
    /// ``2 (nq + nv + W)`` steps.
    fn transition_jacobians<'py>(
        &self,
        py: Python<'py>,
        tau: &Bound<'py, PyAny>,
    ) -> PyResult<Pair2<'py>> {
        let tau = vec1(tau, "tau")?;
        let sim = &self.sim;
        let (a, b) = py.detach(|| guarded(|| sim.transition_jacobians(&tau)))?;
        let a = Array2::from_shape_fn((a.nrows(), a.ncols()), |(r, c)| a[(r, c)]);
        let b = Array2::from_shape_fn((b.nrows(), b.ncols()), |(r, c)| b[(r, c)]);
        Ok((a.into_pyarray(py), b.into_pyarray(py)))
    }

    /// Simulated time [s]: ``k * dt`` after ``k`` steps since the last reset.
    #[getter]
    fn t(&self) -> f64 {
        self.sim.t()
    }

    /// The step period [s].
    #[getter]
    fn dt(&self) -> f64 {
        self.sim.dt()
    }

    /// The configuration (nq,) (a copy).
    #[getter]
    fn q<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.sim.q())
    }

    /// The independent velocity (nv,) (a copy).
    #[getter]
    fn v<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.sim.v())
    }

    /// The torques of the last step (W,) (zero after a reset).
    #[getter]
    fn tau<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.sim.tau())
    }

    /// Per-wheel outputs at the current state, each (W,), keyed as ``wheel_quantities()`` lists
    /// them (evaluated with the torques of the last step).
    #[getter]
    fn wheels<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        wheel_dict(py, self.sim.model().n_wheels, self.sim.wheels(), None)
    }

    /// Energies [J]: ``kinetic``, ``potential`` (now), ``input_work``, ``dissipated`` (since the
    /// last reset) and ``balance_residual`` (``E − E(0) − (input_work − dissipated)``).
    #[getter]
    fn energy<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let e = self.sim.energy();
        let d = PyDict::new(py);
        d.set_item("kinetic", e.kinetic)?;
        d.set_item("potential", e.potential)?;
        d.set_item("input_work", e.input_work)?;
        d.set_item("dissipated", e.dissipated)?;
        let residual =
            e.kinetic + e.potential - self.sim.initial_energy() - (e.input_work - e.dissipated);
        d.set_item("balance_residual", residual)?;
        Ok(d)
    }

    /// Solver statistics since the last reset: ``rhs_evaluations``, ``accepted_steps``,
    /// ``rejected_steps``.
    #[getter]
    fn stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        stats_dict(py, self.sim.stats())
    }

    /// The robot.
    #[getter]
    fn robot(&self) -> Robot {
        Robot::from_model(self.sim.model().clone())
    }

    fn __repr__(&self) -> String {
        format!(
            "Sim(robot with {} wheels, dt={}, t={})",
            self.sim.model().n_wheels,
            self.sim.dt(),
            self.sim.t()
        )
    }
}

/// A 1-D float64 copy of `obj` as [`vec1`] gives it, with a fast path for a list of Python
/// floats (the lists `Sim.transition` returns); anything else goes through `vec1`.
fn floats(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<f64>> {
    if let Ok(list) = obj.cast::<PyList>() {
        let mut out = Vec::with_capacity(list.len());
        for item in list.iter() {
            match item.cast::<PyFloat>() {
                Ok(x) => out.push(x.value()),
                Err(_) => return vec1(obj, what),
            }
        }
        return Ok(out);
    }
    vec1(obj, what)
}

/// The size and finiteness of an argument of `Sim.transition`, as the core checks them but
/// naming the Python argument.
fn check_floats(what: &str, x: &[f64], expected: usize) -> naxle_core::Result<()> {
    if x.len() != expected {
        return Err(CoreError::DimensionMismatch {
            what: what.into(),
            expected,
            found: x.len(),
        });
    }
    if let Some((index, &value)) = x.iter().enumerate().find(|(_, x)| !x.is_finite()) {
        return Err(CoreError::NonFiniteInput {
            what: what.into(),
            index,
            value,
        });
    }
    Ok(())
}

/// A float64 array of shape `(n, m)` or `(m,)` (broadcast to `n` rows), flat row-major; `what`
/// names the argument.
fn rows_arg(obj: &Bound<'_, PyAny>, what: &str, n: usize, m: usize) -> PyResult<Vec<f64>> {
    let arr = obj
        .extract::<PyArrayLikeDyn<'_, f64, AllowTypeChange>>()
        .map_err(|e| config_error(format!("`{what}` must be an array of numbers: {e}")))?;
    let a = arr.as_array();
    let shape = a.shape().to_vec();
    let flat: Vec<f64> = a.iter().copied().collect();
    let out = match shape[..] {
        [k] if k == m => (0..n).flat_map(|_| flat.iter().copied()).collect(),
        [r, k] if r == n && k == m => flat,
        _ => {
            return Err(config_error(format!(
                "`{what}` must have shape ({n}, {m}) or ({m},), got {shape:?}"
            )))
        }
    };
    if let Some((i, x)) = out.iter().enumerate().find(|(_, x)| !x.is_finite()) {
        return Err(config_error(format!(
            "non-finite value in `{what}` at [{}, {}]: {x}",
            i / m,
            i % m
        )));
    }
    Ok(out)
}

/// ``n`` independent stepping simulators stepped together in Rust threads (the GIL released).
///
/// ``SimBatch(robots, n, surface, *, terrain=None, patches=None, dt, threads=None, **solver)``:
/// ``robots`` is one ``Robot`` (shared by all ``n``) or a list of ``n`` robots with the same
/// ``nq``, ``nv`` and ``W``; the other arguments as for ``Sim`` (``threads``: default the number
/// of CPUs, at most ``n``). ``step(tau)`` takes ``(n, W)`` torques (or ``(W,)`` for all) and returns the
/// stacked ``(q (n, nq), v (n, nv))``. A robot whose step fails is marked (``failed``,
/// ``errors``) and skipped until the next ``reset``; the others go on.
///
/// ``sensors`` and ``seed`` as for ``Sim``; robot ``i``'s noise is seeded with ``seed + i``;
/// ``measurements`` is a list of ``n`` dicts.
#[pyclass(module = "naxle._naxle")]
pub struct SimBatch {
    batch: CoreBatch,
    threads: usize,
}

impl SimBatch {
    fn stacked<'py>(&self, py: Python<'py>) -> Pair2<'py> {
        let (nq, nv, _) = self.batch.dims();
        let n = self.batch.len();
        (
            array2(py, n, nq, &self.batch.q()),
            array2(py, n, nv, &self.batch.v()),
        )
    }
}

#[pymethods]
impl SimBatch {
    #[new]
    #[pyo3(signature = (robots, n, surface, *, terrain = None, patches = None, dt,
                        threads = None, method = None, rtol = None, atol = None, h0 = None,
                        h_max = None, rk4_dt = None, max_steps = None, sensors = None,
                        seed = 0))]
    #[allow(clippy::too_many_arguments)]
    fn new<'py>(
        py: Python<'py>,
        robots: &Bound<'py, PyAny>,
        n: usize,
        surface: &Bound<'py, PyAny>,
        terrain: Option<&Bound<'py, PyAny>>,
        patches: Option<&Bound<'py, PyAny>>,
        dt: f64,
        threads: Option<usize>,
        method: Option<Bound<'py, PyAny>>,
        rtol: Option<Bound<'py, PyAny>>,
        atol: Option<Bound<'py, PyAny>>,
        h0: Option<Bound<'py, PyAny>>,
        h_max: Option<Bound<'py, PyAny>>,
        rk4_dt: Option<Bound<'py, PyAny>>,
        max_steps: Option<Bound<'py, PyAny>>,
        sensors: Option<&Bound<'py, PyAny>>,
        seed: u64,
    ) -> PyResult<SimBatch> {
        if n == 0 {
            return Err(config_error("`n` (the number of robots) must be >= 1"));
        }
        if threads == Some(0) {
            return Err(config_error(
                "`threads` must be >= 1 (or None for the CPU count)",
            ));
        }
        let dt = dt_arg(dt)?;
        let models: Vec<Arc<Model>> = if let Ok(r) = robots.cast::<Robot>() {
            vec![r.get().model.clone(); n]
        } else if robots.is_instance_of::<PyList>() || robots.is_instance_of::<PyTuple>() {
            let items: Vec<Bound<'py, PyAny>> = robots.try_iter()?.collect::<PyResult<_>>()?;
            if items.len() != n {
                return Err(config_error(format!(
                    "`robots` has {} robots but `n` = {n}",
                    items.len()
                )));
            }
            items
                .iter()
                .enumerate()
                .map(|(i, r)| {
                    r.cast::<Robot>()
                        .map(|r| r.get().model.clone())
                        .map_err(|_| config_error(format!("`robots[{i}]` must be a naxle.Robot")))
                })
                .collect::<PyResult<_>>()?
        } else {
            return Err(config_error(
                "`robots` must be a naxle.Robot or a list of n of them",
            ));
        };
        let solver = step_solver(method, rtol, atol, h0, h_max, rk4_dt, max_steps)?;
        let world = Arc::new(world_arg(surface, terrain, patches)?);
        let batch = py.detach(|| build_batch(&models, &world, &solver, dt));
        let batch = batch.map_err(|(i, e)| {
            let err = crate::errors::core_err(e);
            if let Some(i) = i {
                Python::attach(|py| {
                    let _ = err
                        .value(py)
                        .call_method1("add_note", (format!("for robots[{i}]"),));
                });
            }
            err
        })?;
        let mut batch = batch;
        // Validated once, for the first robot's model, to name `sensors[i]…`.
        if let Some(suite) = crate::sensors::sensors_arg(sensors, &models[0], seed)? {
            guarded(|| {
                batch
                    .set_sensors(suite.configs(), seed)
                    .map_err(|e| e.renamed(crate::sensors::rename))
            })?;
        }
        let threads = threads.unwrap_or_else(default_threads).clamp(1, n);
        Ok(SimBatch { batch, threads })
    }

    /// Resets every robot to ``t = 0`` and clears the failure marks: ``q0`` (nq,) for all or
    /// (n, nq) per robot (default: each robot's equilibrium), ``v0`` (nv,) or (n, nv) (default
    /// zero). ``ConfigError`` naming ``q0``/``v0`` for other shapes or non-finite values.
    ///
    /// ``seed`` (int): restarts the sensors' noise streams first, robot ``i``'s from ``seed + i``.
    #[pyo3(signature = (q0 = None, v0 = None, seed = None))]
    fn reset(
        &mut self,
        q0: Option<&Bound<'_, PyAny>>,
        v0: Option<&Bound<'_, PyAny>>,
        seed: Option<u64>,
    ) -> PyResult<()> {
        let (nq, nv, _) = self.batch.dims();
        let n = self.batch.len();
        let q0 = optional(q0).map(|x| rows_arg(x, "q0", n, nq)).transpose()?;
        let v0 = optional(v0).map(|x| rows_arg(x, "v0", n, nv)).transpose()?;
        if let Some(seed) = seed {
            self.batch.reseed(seed);
        }
        guarded(|| self.batch.reset(q0.as_deref(), v0.as_deref()))
    }

    /// The latest measurement of each sensor of each robot: a list of ``n`` dicts as
    /// ``Sim.measurements``.
    #[getter]
    fn measurements<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        self.batch
            .sims()
            .iter()
            .map(|sim| crate::sensors::measurements_dict(py, sim.sensors()))
            .collect()
    }

    /// Steps every robot that has not failed by ``dt`` with its row of ``tau`` ((n, W), or
    /// (W,) for all), in Rust threads with the GIL released; returns the stacked
    /// ``(q (n, nq), v (n, nv))`` (copies).
    ///
    /// ``ConfigError`` for another shape or a NaN/inf torque (then no robot moves). A robot
    /// whose integration fails is marked in ``failed`` with its message in ``errors``, keeps
    /// its last state and is skipped until ``reset``; the others go on.
    fn step<'py>(&mut self, py: Python<'py>, tau: &Bound<'py, PyAny>) -> PyResult<Pair2<'py>> {
        let (_, _, w) = self.batch.dims();
        let tau = rows_arg(tau, "tau", self.batch.len(), w)?;
        let threads = self.threads;
        let batch = &mut self.batch;
        py.detach(|| guarded(|| batch.step(&tau, threads)))?;
        Ok(self.stacked(py))
    }

    /// Number of robots.
    #[getter]
    fn n(&self) -> usize {
        self.batch.len()
    }

    /// Threads used by ``step``.
    #[getter]
    fn threads(&self) -> usize {
        self.threads
    }

    /// The step period [s].
    #[getter]
    fn dt(&self) -> f64 {
        self.batch.sims()[0].dt()
    }

    /// Times (n,) [s] (a failed robot stays at its last completed step).
    #[getter]
    fn t<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.batch.t().into_pyarray(py)
    }

    /// Configurations (n, nq) (a copy).
    #[getter]
    fn q<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        self.stacked(py).0
    }

    /// Velocities (n, nv) (a copy).
    #[getter]
    fn v<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        self.stacked(py).1
    }

    /// Whether each robot has failed since the last reset (n,) bool.
    #[getter]
    fn failed<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<bool>> {
        self.batch.failed().into_pyarray(py)
    }

    /// The error message of each robot's failed step since the last reset (``None`` where it
    /// has not failed).
    #[getter]
    fn errors(&self) -> Vec<Option<String>> {
        (0..self.batch.len())
            .map(|i| self.batch.error(i).map(ToString::to_string))
            .collect()
    }

    fn __len__(&self) -> usize {
        self.batch.len()
    }

    fn __repr__(&self) -> String {
        format!(
            "SimBatch(n={}, dt={}, threads={}, failed={})",
            self.batch.len(),
            self.dt(),
            self.threads,
            self.batch.failed().iter().filter(|f| **f).count()
        )
    }
}

/// The core batch of one simulator per model; on error, the index of the robot (when the
/// error is one robot's).
fn build_batch(
    models: &[Arc<Model>],
    world: &Arc<World>,
    solver: &SolverSettings,
    dt: f64,
) -> Result<CoreBatch, (Option<usize>, CoreError)> {
    let mut sims: Vec<CoreSim> = Vec::with_capacity(models.len());
    for (i, m) in models.iter().enumerate() {
        // Robots that share a model share its setup (the equilibrium is solved once).
        let reuse = i > 0 && Arc::ptr_eq(m, &models[i - 1]);
        let sim = if reuse {
            sims[i - 1].clone()
        } else {
            CoreSim::new(m.clone(), world.clone(), solver.clone(), dt).map_err(|e| (Some(i), e))?
        };
        sims.push(sim);
    }
    CoreBatch::new(sims).map_err(|e| (None, e))
}
