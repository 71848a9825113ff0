//! `Robot`, `Surface` and `TorqueSchedule`: thin wrappers of the core's validated types.

use std::path::PathBuf;
use std::sync::Arc;

use naxle_core::config::ROBOT_PRESETS;
use naxle_core::{
    dense, energy, equilibrium, forward_dynamics, linearize, power, velocity, wheel_state, Data,
    Model, RobotConfig, Surface as CoreSurface, TorqueSchedule as CoreSchedule, WheelOutputs,
};
use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple, PyType};

use crate::convert::{array2, from_json, matrix, robot_config, surface_config, vec1};
use crate::errors::{config_error, core_err, guarded};
use crate::terrain::{terrain_arg, world_arg};

/// A validated, immutable robot model (MODEL.md §1–3).
///
/// ``Robot()`` is the paper's robot (preset ``"paper"``); ``Robot("six_wheel")`` another preset
/// (see ``Robot.presets()``); ``Robot(config)`` a dict of the configuration schema (the same as
/// the TOML/JSON files; unknown keys are rejected). Robots compare equal, and pickle, by their
/// configuration.
///
/// Builds and validates a robot. Raises ``ConfigError`` on an unknown preset, an unknown
/// or missing key, or a parameter out of range (e.g. a negative mass).
#[pyclass(module = "naxle._naxle", frozen, eq)]
pub struct Robot {
    pub(crate) model: Arc<Model>,
}

impl PartialEq for Robot {
    fn eq(&self, other: &Self) -> bool {
        self.model.config() == other.model.config()
    }
}

impl Robot {
    fn from_config(config: &RobotConfig) -> PyResult<Robot> {
        let model = guarded(|| Model::new(config))?;
        Ok(Robot {
            model: Arc::new(model),
        })
    }

    pub(crate) fn from_model(model: Arc<Model>) -> Robot {
        Robot { model }
    }

    fn state(&self, q: &Bound<'_, PyAny>, v: &Bound<'_, PyAny>) -> PyResult<(Vec<f64>, Vec<f64>)> {
        Ok((vec1(q, "q")?, vec1(v, "v")?))
    }
}

/// A configuration file, read with the core's size bound (a path to `/dev/zero` or a huge
/// file is an `OSError`, not an exhausted memory).
fn read_file(path: &std::path::Path) -> PyResult<String> {
    naxle_core::config::read_config_text(path).map_err(PyErr::from)
}

#[pymethods]
impl Robot {
    #[new]
    #[pyo3(signature = (config = None))]
    fn new(config: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        Robot::from_config(&robot_config(config)?)
    }

    /// Reads a robot configuration file (TOML). ``OSError`` if it cannot be read,
    /// ``ConfigError`` if it does not parse or validate.
    #[staticmethod]
    fn from_toml(path: PathBuf) -> PyResult<Robot> {
        let text = read_file(&path)?;
        let config = RobotConfig::from_toml_str(&text).map_err(core_err)?;
        Robot::from_config(&config)
    }

    /// Reads a robot configuration file (JSON). Errors as ``from_toml``.
    #[staticmethod]
    fn from_json(path: PathBuf) -> PyResult<Robot> {
        let text = read_file(&path)?;
        let config = RobotConfig::from_json_str(&text).map_err(core_err)?;
        Robot::from_config(&config)
    }

    /// Names of the robot presets.
    #[staticmethod]
    fn presets() -> Vec<String> {
        ROBOT_PRESETS.iter().map(|(n, _)| n.to_string()).collect()
    }

    /// The configuration as a dict; ``Robot(robot.to_dict()) == robot``.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        from_json(py, &self.model.config().to_json_value())
    }

    /// Number of axles ``n``.
    #[getter]
    fn n_axles(&self) -> usize {
        self.model.n_axles
    }

    /// Number of wheels ``W = 2n``.
    #[getter]
    fn n_wheels(&self) -> usize {
        self.model.n_wheels
    }

    /// Size of the configuration ``q`` (``6 + 10n``).
    #[getter]
    fn nq(&self) -> usize {
        self.model.nq
    }

    /// Size of the reduced velocity ``v`` (``6 + 6n``; ``3 + 4n`` for a rigid suspension).
    #[getter]
    fn nv(&self) -> usize {
        self.model.nv
    }

    /// Names of the entries of ``q`` (``x, y, z, roll, pitch, yaw, eta_j, rho_j, theta_w_j,
    /// theta_m_j, h_j``).
    #[getter]
    fn q_names(&self) -> Vec<String> {
        self.model.q_names()
    }

    /// Names of the entries of ``v``.
    #[getter]
    fn v_names(&self) -> Vec<String> {
        self.model.v_names()
    }

    /// The static equilibrium configuration ``q`` (nq,) at planar position ``(x, y)`` and
    /// heading ``yaw``, on ``terrain`` (default flat: the rest state of the suspension there;
    /// ``x, y, yaw`` are not solved for). ``NumericalError`` if the search fails;
    /// ``ConfigError`` for a rigid robot on a non-flat terrain.
    #[pyo3(signature = (x = 0.0, y = 0.0, yaw = 0.0, *, terrain = None))]
    fn equilibrium<'py>(
        &self,
        py: Python<'py>,
        x: f64,
        y: f64,
        yaw: f64,
        terrain: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let terrain = terrain_arg(terrain)?;
        Ok(guarded(|| equilibrium(&self.model, &terrain, x, y, yaw))?.into_pyarray(py))
    }

    /// The acceleration ``v'`` (nv,) for ``q`` (nq,), ``v`` (nv,) and motor torques
    /// ``tau`` (W,) on ``surface`` over ``terrain`` (default flat; MODEL.md §7), with the surface
    /// ``patches`` (default none; as for ``simulate``). ``tau`` is the delivered torque: no motor
    /// model (``motor.limits``, ``motor.dc``) is applied here.
    #[pyo3(signature = (q, v, tau, surface, terrain = None, *, patches = None))]
    #[allow(clippy::too_many_arguments)] // Python arguments
    fn forward_dynamics<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
        tau: &Bound<'py, PyAny>,
        surface: &Bound<'py, PyAny>,
        terrain: Option<&Bound<'py, PyAny>>,
        patches: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (q, v) = self.state(q, v)?;
        let tau = vec1(tau, "tau")?;
        let world = world_arg(surface, terrain, patches)?;
        let mut data = Data::new(&self.model);
        let vdot = guarded(|| {
            forward_dynamics(&self.model, &mut data, &q, &v, &tau, &world).map(|x| x.to_vec())
        })?;
        Ok(vdot.into_pyarray(py))
    }

    /// The linearization ``(A, B)`` of the continuous dynamics ``x' = f(x, tau)`` at
    /// ``x = (q, v)`` and torques ``tau`` on ``surface`` over ``terrain`` (default flat) with the
    /// surface ``patches`` (default none): ``A = df/dx`` (nq+nv, nq+nv), ``B = df/dtau``
    /// (nq+nv, W); ``tau`` is the commanded torque, taken through the robot's ``motor.limits``
    /// (a saturated wheel's column is ~0), or the armature voltage [V] with ``motor.dc`` (then
    /// ``B`` is per volt).
    ///
    /// The state ``x`` is ``q`` (nq,) followed by ``v`` (nv,), in the order of ``q_names()`` and
    /// ``v_names()``: the pose ``x, y, z, roll, pitch, yaw``; the lateral and longitudinal
    /// travels ``eta_j``, ``rho_j`` (integrated constraint coordinates: their rates follow from
    /// the body velocities, nothing depends on their values, their columns of ``A`` are zero);
    /// the wheel and motor angles ``theta_w_j``, ``theta_m_j``; the particle heights ``h_j``;
    /// then the independent velocities. ``f = (q', v')`` with ``q' = S(q) v`` (``velocity``) and
    /// ``v'`` the forward dynamics. The energy accumulators of a simulation are not part of
    /// ``x``. Central finite differences with steps ``eps**(1/3) * max(1, |x_i|)``; at a kink of
    /// the dynamics (traction table saturation, backlash dead zone) they average the one-sided
    /// slopes. ``ConfigError`` naming ``q``, ``v`` or ``tau`` for a wrong size or a non-finite
    /// entry.
    #[pyo3(signature = (q, v, tau, surface, terrain = None, *, patches = None))]
    #[allow(clippy::type_complexity, clippy::too_many_arguments)]
    fn linearize<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
        tau: &Bound<'py, PyAny>,
        surface: &Bound<'py, PyAny>,
        terrain: Option<&Bound<'py, PyAny>>,
        patches: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<(Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>)> {
        let q = vec1(q, "q")?;
        let v = vec1(v, "v")?;
        let tau = vec1(tau, "tau")?;
        let world = world_arg(surface, terrain, patches)?;
        let lin = guarded(|| linearize(&self.model, &world, &q, &v, &tau))?;
        // The core's matrices are column-major: their transposes' storage is row-major.
        let a = array2(
            py,
            lin.a.nrows(),
            lin.a.ncols(),
            lin.a.transpose().as_slice(),
        );
        let b = array2(
            py,
            lin.b.nrows(),
            lin.b.ncols(),
            lin.b.transpose().as_slice(),
        );
        Ok((a, b))
    }

    /// The analytic Jacobians of the right-hand side at ``(q, v)`` with the motor inputs
    /// ``tau`` on ``surface`` over ``terrain`` (default flat) with the surface ``patches``
    /// (default none): a dict of NumPy arrays ``dqdot_dq`` (nq, nq), ``dqdot_dv`` (nq, nv),
    /// ``dvdot_dq`` (nv, nq), ``dvdot_dv`` (nv, nv) and ``dvdot_dtau`` (nv, W), rows and columns
    /// in the order of ``q_names()`` and ``v_names()``.
    ///
    /// Exact to round-off (forward-mode derivatives of the same formulas the right-hand side
    /// evaluates, with the model's structure: O(W) work), where ``linearize`` differences. At a
    /// kink of the dynamics (traction-table saturation, the slip ratio's ``max``, a wheel
    /// leaving the ground, the backlash dead zone, the motor envelope) the derivative of the
    /// branch taken at this point, not an average. ``tau`` is the commanded input, as in
    /// ``linearize``. ``ConfigError`` naming ``q``, ``v`` or ``tau`` for a wrong size or a
    /// non-finite entry.
    #[pyo3(signature = (q, v, tau, surface, terrain = None, *, patches = None))]
    #[allow(clippy::too_many_arguments)]
    fn jacobians<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
        tau: &Bound<'py, PyAny>,
        surface: &Bound<'py, PyAny>,
        terrain: Option<&Bound<'py, PyAny>>,
        patches: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let q = vec1(q, "q")?;
        let v = vec1(v, "v")?;
        let tau = vec1(tau, "tau")?;
        let world = world_arg(surface, terrain, patches)?;
        let j = guarded(|| naxle_core::jacobians(&self.model, &world, &q, &v, &tau))?;
        let d = PyDict::new(py);
        for (name, m) in [
            ("dqdot_dq", &j.dqdot_dq),
            ("dqdot_dv", &j.dqdot_dv),
            ("dvdot_dq", &j.dvdot_dq),
            ("dvdot_dv", &j.dvdot_dv),
            ("dvdot_dtau", &j.dvdot_dtau),
        ] {
            // Column-major in the core: the transpose's storage is row-major.
            d.set_item(
                name,
                array2(py, m.nrows(), m.ncols(), m.transpose().as_slice()),
            )?;
        }
        Ok(d)
    }

    /// ``q' = S(q) v`` (nq,) for ``q`` (nq,) and ``v`` (nv,).
    fn velocity<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (q, v) = self.state(q, v)?;
        let mut data = Data::new(&self.model);
        let qdot = guarded(|| velocity(&self.model, &mut data, &q, &v).map(|x| x.to_vec()))?;
        Ok(qdot.into_pyarray(py))
    }

    /// The mass matrix ``H(q)`` (nq, nq) of the unconstrained coordinates.
    fn mass_matrix<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let q = vec1(q, "q")?;
        Ok(matrix(
            py,
            &guarded(|| dense::mass_matrix(&self.model, &q))?,
        ))
    }

    /// The reduced mass matrix ``H̄ = Sᵀ H S`` (nv, nv), symmetric positive definite.
    fn reduced_mass_matrix<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let q = vec1(q, "q")?;
        Ok(matrix(
            py,
            &guarded(|| dense::reduced_mass_matrix(&self.model, &q))?,
        ))
    }

    /// The null-space basis ``S(q)`` (nq, nv) of the constraints: ``A S = 0``.
    fn null_space<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let q = vec1(q, "q")?;
        Ok(matrix(py, &guarded(|| dense::null_space(&self.model, &q))?))
    }

    /// The constraint matrix ``A(q)`` (rows, nq) of the nonholonomic constraints
    /// ``A q' = 0``.
    fn constraint_matrix<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let q = vec1(q, "q")?;
        Ok(matrix(
            py,
            &guarded(|| dense::constraint_matrix(&self.model, &q))?,
        ))
    }

    /// Energies at ``(q, v)`` over ``terrain`` (default flat) as floats: ``kinetic`` ``T``,
    /// ``potential`` ``U`` (springs, gravity, motor joints) and ``dissipation`` (the Rayleigh
    /// function ``D``).
    #[pyo3(signature = (q, v, terrain = None))]
    fn energy<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
        terrain: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let (q, v) = self.state(q, v)?;
        let terrain = terrain_arg(terrain)?;
        let mut data = Data::new(&self.model);
        let e = guarded(|| energy(&self.model, &mut data, &q, &v, &terrain))?;
        let d = PyDict::new(py);
        d.set_item("kinetic", e.kinetic)?;
        d.set_item("potential", e.potential)?;
        d.set_item("dissipation", e.dissipation)?;
        Ok(d)
    }

    /// ``dE/dt`` of MODEL.md §10 (``E = T + U``) at ``(q, v)`` with torques ``tau`` (on
    /// ``surface`` over ``terrain`` with the surface ``patches``, defaults flat and none):
    /// ``input + traction + rolling - damping``. The terms are in ``power_terms``.
    #[pyo3(signature = (q, v, tau, surface, terrain = None, *, patches = None))]
    fn power(
        &self,
        q: &Bound<'_, PyAny>,
        v: &Bound<'_, PyAny>,
        tau: &Bound<'_, PyAny>,
        surface: &Bound<'_, PyAny>,
        terrain: Option<&Bound<'_, PyAny>>,
        patches: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<f64> {
        Ok(self
            .power_struct(q, v, tau, surface, terrain, patches)?
            .total)
    }

    /// The power balance terms as floats [W]: ``input`` (``Σ τ θm'``), ``traction``
    /// (``≤ 0``), ``rolling`` (rolling resistance), ``damping`` (``2D``) and ``total``
    /// (``= power(...)``).
    #[pyo3(signature = (q, v, tau, surface, terrain = None, *, patches = None))]
    #[allow(clippy::too_many_arguments)] // Python arguments
    fn power_terms<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
        tau: &Bound<'py, PyAny>,
        surface: &Bound<'py, PyAny>,
        terrain: Option<&Bound<'py, PyAny>>,
        patches: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let p = self.power_struct(q, v, tau, surface, terrain, patches)?;
        let d = PyDict::new(py);
        d.set_item("input", p.input)?;
        d.set_item("traction", p.traction)?;
        d.set_item("rolling", p.rolling)?;
        d.set_item("damping", p.damping)?;
        d.set_item("total", p.total)?;
        Ok(d)
    }

    /// Per-wheel quantities at ``(q, v)``, each a (W,) array, keyed as ``wheel_quantities()``
    /// lists them (with units and meanings): ``normal_load`` [N], ``slip_ratio``,
    /// ``slip_angle`` [rad], ``slip_velocity`` [m/s], ``longitudinal_slip`` (``r θw − ρ`` [m]),
    /// ``lateral_slip`` (``η`` [m]), ``force_x``, ``force_y`` [N], ``rolling_moment`` [N·m],
    /// ``rho_dot``, ``eta_dot`` [m/s], ``upper_compression``, ``lower_compression`` [m],
    /// ``terrain_height`` (the terrain under the contact point [m]), ``surface`` (the index of
    /// the surface of largest weight under it: 0 ``surface``, then those of ``patches`` in
    /// order, as ``Trajectory.surface_labels`` lists them).
    #[pyo3(signature = (q, v, surface, terrain = None, *, patches = None))]
    fn wheel_state<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
        surface: &Bound<'py, PyAny>,
        terrain: Option<&Bound<'py, PyAny>>,
        patches: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let (q, v) = self.state(q, v)?;
        let world = world_arg(surface, terrain, patches)?;
        let mut data = Data::new(&self.model);
        let wheels = guarded(|| wheel_state(&self.model, &mut data, &q, &v, &world).cloned())?;
        wheel_dict(py, self.model.n_wheels, &wheels, None)
    }

    /// Pickles by configuration.
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyType>, (Bound<'py, PyAny>,))> {
        let d = slf.get().to_dict(slf.py())?;
        Ok((slf.get_type(), (d,)))
    }

    fn __repr__(&self) -> String {
        let m = &self.model;
        format!(
            "Robot(n_axles={}, n_wheels={}, nq={}, nv={}, rigid={})",
            m.n_axles,
            m.n_wheels,
            m.nq,
            m.nv,
            if m.rigid { "True" } else { "False" }
        )
    }
}

impl Robot {
    fn power_struct(
        &self,
        q: &Bound<'_, PyAny>,
        v: &Bound<'_, PyAny>,
        tau: &Bound<'_, PyAny>,
        surface: &Bound<'_, PyAny>,
        terrain: Option<&Bound<'_, PyAny>>,
        patches: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<naxle_core::Power> {
        let (q, v) = self.state(q, v)?;
        let tau = vec1(tau, "tau")?;
        let world = world_arg(surface, terrain, patches)?;
        let mut data = Data::new(&self.model);
        guarded(|| power(&self.model, &mut data, &q, &v, &tau, &world))
    }
}

/// The per-wheel output quantities, in the order of every per-wheel dict (``Robot.wheel_state``,
/// ``Trajectory.wheels``, ``Recording.wheels``), of the ``/naxle/wheels`` message fields and of
/// the per-wheel columns of ``naxle export``: ``{name: {"unit", "doc"}}``.
#[pyfunction]
pub(crate) fn wheel_quantities(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let out = PyDict::new(py);
    for q in WheelOutputs::QUANTITIES {
        let d = PyDict::new(py);
        d.set_item("unit", q.unit)?;
        d.set_item("doc", q.doc)?;
        out.set_item(q.name, d)?;
    }
    Ok(out)
}

/// Per-wheel outputs as a dict of arrays, one entry per quantity of the core's list
/// (`WheelOutputs::QUANTITIES`): `(T, W)` for `samples = Some(T)` (a trajectory), `(W,)` for
/// `None` (one state).
pub(crate) fn wheel_dict<'py>(
    py: Python<'py>,
    n_wheels: usize,
    wheels: &WheelOutputs,
    samples: Option<usize>,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (quantity, values) in WheelOutputs::QUANTITIES.iter().zip(wheels.columns()) {
        match samples {
            None => d.set_item(quantity.name, values.to_vec().into_pyarray(py))?,
            Some(n) => d.set_item(
                quantity.name,
                crate::convert::array2(py, n, n_wheels, values),
            )?,
        }
    }
    Ok(d)
}

/// A validated surface: traction model, rolling resistance, regularization speed.
///
/// ``Surface("loose_gravel")`` is a preset (``Surface.presets()``); ``Surface(dict)`` a table
/// of parameters as in the configuration files (``{"preset": "ice", "rolling_resistance":
/// 0.02}`` starts from a preset). Surfaces compare equal, and pickle, by their configuration.
///
/// Builds and validates a surface; ``ConfigError`` on an unknown preset (the message
/// lists the presets), an unknown key or a parameter out of range.
#[pyclass(module = "naxle._naxle", frozen, eq)]
pub struct Surface {
    pub(crate) surface: Arc<CoreSurface>,
}

impl PartialEq for Surface {
    fn eq(&self, other: &Self) -> bool {
        self.surface.config() == other.surface.config()
    }
}

/// A surface from a `Surface`, a preset name or a dict.
pub(crate) fn surface_arg(obj: &Bound<'_, PyAny>) -> PyResult<Arc<CoreSurface>> {
    if let Ok(s) = obj.cast::<Surface>() {
        return Ok(s.get().surface.clone());
    }
    let config = surface_config(obj)?;
    Ok(Arc::new(guarded(|| CoreSurface::new(&config))?))
}

#[pymethods]
impl Surface {
    #[new]
    fn new(config: &Bound<'_, PyAny>) -> PyResult<Self> {
        Ok(Surface {
            surface: surface_arg(config)?,
        })
    }

    /// Names of the surface presets (MODEL.md §8.4).
    #[staticmethod]
    fn presets() -> Vec<String> {
        CoreSurface::presets()
            .iter()
            .map(|(n, _)| n.to_string())
            .collect()
    }

    /// The configuration: a preset name or a dict; ``Surface(s.config) == s``.
    #[getter]
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        from_json(py, &self.surface.config().to_json_value())
    }

    /// Rolling-resistance coefficient ``μ_r``.
    #[getter]
    fn rolling_resistance(&self) -> f64 {
        self.surface.rolling_resistance
    }

    /// Regularization speed ``v_ε`` [m/s] of the slip ratio and angle.
    #[getter]
    fn v_eps(&self) -> f64 {
        self.surface.v_eps
    }

    /// Pickles by configuration.
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyType>, (Bound<'py, PyAny>,))> {
        let c = slf.get().config(slf.py())?;
        Ok((slf.get_type(), (c,)))
    }

    fn __repr__(&self) -> String {
        format!("Surface({})", self.surface.config().to_json_value())
    }
}

/// A piecewise-constant torque schedule: ``TorqueSchedule([(t0, tau0), (t1, tau1), ...])``
/// with start times strictly increasing and every ``tau`` of the same length ``W``; ``tau_k``
/// holds on ``[t_k, t_{k+1})``, the last one to the end, and the torque is zero before ``t0``.
/// The length is checked against the robot when simulated.
///
/// Validates the schedule; ``ConfigError`` on decreasing times, unequal lengths, NaN.
#[pyclass(module = "naxle._naxle", frozen, eq)]
#[derive(PartialEq)]
pub struct TorqueSchedule {
    pub(crate) segments: Vec<(f64, Vec<f64>)>,
}

impl TorqueSchedule {
    /// The core schedule for a robot with `n_wheels` wheels.
    pub(crate) fn resolve(&self, n_wheels: usize) -> PyResult<CoreSchedule> {
        guarded(|| CoreSchedule::new(self.segments.clone(), n_wheels))
    }

    pub(crate) fn from_core(s: &CoreSchedule) -> TorqueSchedule {
        TorqueSchedule {
            segments: s.segments().to_vec(),
        }
    }

    /// Reads `[(t_start, torques), ...]`.
    pub(crate) fn parse(obj: &Bound<'_, PyAny>) -> PyResult<TorqueSchedule> {
        let mut segments = Vec::new();
        let iter = obj.try_iter().map_err(|_| {
            config_error("a torque schedule must be a list of (t_start, torques) pairs")
        })?;
        for (i, item) in iter.enumerate() {
            let item = item?;
            let pair = item.extract::<(f64, Bound<'_, PyAny>)>().map_err(|_| {
                config_error(format!(
                    "torque schedule entry {i} must be a pair (t_start, torques)"
                ))
            })?;
            segments.push((
                pair.0,
                vec1(&pair.1, &format!("torque schedule entry {i}"))?,
            ));
        }
        let n_wheels = segments.first().map(|s| s.1.len()).unwrap_or(0);
        guarded(|| CoreSchedule::new(segments.clone(), n_wheels))?;
        Ok(TorqueSchedule { segments })
    }
}

#[pymethods]
impl TorqueSchedule {
    #[new]
    fn new(segments: &Bound<'_, PyAny>) -> PyResult<Self> {
        TorqueSchedule::parse(segments)
    }

    /// The paper's schedule (MODEL.md §11): all wheels 1 N·m on [0, 1); left wheels 2,
    /// right wheels 0 on [1, 2); 0 after.
    #[staticmethod]
    #[pyo3(signature = (n_wheels = 4))]
    fn paper(n_wheels: usize) -> TorqueSchedule {
        TorqueSchedule::from_core(&CoreSchedule::paper(n_wheels))
    }

    /// The ``(t_start, tau)`` entries.
    #[getter]
    fn segments<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let items = self
            .segments
            .iter()
            .map(|(t, tau)| {
                PyTuple::new(
                    py,
                    [
                        t.into_pyobject(py)?.into_any(),
                        tau.clone().into_pyarray(py).into_any(),
                    ],
                )
            })
            .collect::<PyResult<Vec<_>>>()?;
        PyList::new(py, items)
    }

    /// Length ``W`` of each torque vector.
    #[getter]
    fn n_wheels(&self) -> usize {
        self.segments.first().map(|s| s.1.len()).unwrap_or(0)
    }

    /// The torques (W,) in force at time ``t``.
    fn at<'py>(&self, py: Python<'py>, t: f64) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let s = self.resolve(self.n_wheels())?;
        Ok(s.at(t).to_vec().into_pyarray(py))
    }

    fn __len__(&self) -> usize {
        self.segments.len()
    }

    /// Pickles by its segments.
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyType>, (Bound<'py, PyList>,))> {
        let s = slf.get().segments(slf.py())?;
        Ok((slf.get_type(), (s,)))
    }

    fn __repr__(&self) -> String {
        format!("TorqueSchedule({:?})", self.segments)
    }
}
