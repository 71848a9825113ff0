//! `Robot`, `Surface` and `TorqueSchedule`: thin wrappers of the core's validated types.

use std::path::PathBuf;
use std::sync::Arc;

use naxle_core::config::ROBOT_PRESETS;
use naxle_core::{
    dense, energy, equilibrium, forward_dynamics, power, velocity, wheel_state, Data, Model,
    RobotConfig, Surface as CoreSurface, TorqueSchedule as CoreSchedule, WheelOutputs,
};
use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple, PyType};

use crate::convert::{from_json, matrix, robot_config, surface_config, vec1};
use crate::errors::{config_error, core_err, guarded};
use crate::terrain::{terrain_arg, world};

/// A validated robot model (immutable).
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

fn read_file(path: &PathBuf) -> PyResult<String> {
    std::fs::read_to_string(path).map_err(PyErr::from)
}

#[pymethods]
impl Robot {
    #[new]
    #[pyo3(signature = (config = None))]
    fn new(config: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        Robot::from_config(&robot_config(config)?)
    }

    #[staticmethod]
    fn from_toml(path: PathBuf) -> PyResult<Robot> {
        let text = read_file(&path)?;
        let config = RobotConfig::from_toml_str(&text).map_err(core_err)?;
        Robot::from_config(&config)
    }

    #[staticmethod]
    fn from_json(path: PathBuf) -> PyResult<Robot> {
        let text = read_file(&path)?;
        let config = RobotConfig::from_json_str(&text).map_err(core_err)?;
        Robot::from_config(&config)
    }

    #[staticmethod]
    fn presets() -> Vec<String> {
        ROBOT_PRESETS.iter().map(|(n, _)| n.to_string()).collect()
    }

    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        from_json(py, &self.model.config().to_json_value())
    }

    #[getter]
    fn n_axles(&self) -> usize {
        self.model.n_axles
    }

    #[getter]
    fn n_wheels(&self) -> usize {
        self.model.n_wheels
    }

    #[getter]
    fn nq(&self) -> usize {
        self.model.nq
    }

    #[getter]
    fn nv(&self) -> usize {
        self.model.nv
    }

    #[getter]
    fn q_names(&self) -> Vec<String> {
        self.model.q_names()
    }

    #[getter]
    fn v_names(&self) -> Vec<String> {
        self.model.v_names()
    }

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

    #[pyo3(signature = (q, v, tau, surface, terrain = None))]
    fn forward_dynamics<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
        tau: &Bound<'py, PyAny>,
        surface: &Bound<'py, PyAny>,
        terrain: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (q, v) = self.state(q, v)?;
        let tau = vec1(tau, "tau")?;
        let world = world(&*surface_arg(surface)?, &*terrain_arg(terrain)?);
        let mut data = Data::new(&self.model);
        let vdot = guarded(|| {
            forward_dynamics(&self.model, &mut data, &q, &v, &tau, &world).map(|x| x.to_vec())
        })?;
        Ok(vdot.into_pyarray(py))
    }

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

    fn null_space<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let q = vec1(q, "q")?;
        Ok(matrix(py, &guarded(|| dense::null_space(&self.model, &q))?))
    }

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

    #[pyo3(signature = (q, v, tau, surface, terrain = None))]
    fn power(
        &self,
        q: &Bound<'_, PyAny>,
        v: &Bound<'_, PyAny>,
        tau: &Bound<'_, PyAny>,
        surface: &Bound<'_, PyAny>,
        terrain: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<f64> {
        Ok(self.power_struct(q, v, tau, surface, terrain)?.total)
    }

    #[pyo3(signature = (q, v, tau, surface, terrain = None))]
    fn power_terms<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
        tau: &Bound<'py, PyAny>,
        surface: &Bound<'py, PyAny>,
        terrain: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let p = self.power_struct(q, v, tau, surface, terrain)?;
        let d = PyDict::new(py);
        d.set_item("input", p.input)?;
        d.set_item("traction", p.traction)?;
        d.set_item("rolling", p.rolling)?;
        d.set_item("damping", p.damping)?;
        d.set_item("total", p.total)?;
        Ok(d)
    }

    #[pyo3(signature = (q, v, surface, terrain = None))]
    fn wheel_state<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
        surface: &Bound<'py, PyAny>,
        terrain: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let (q, v) = self.state(q, v)?;
        let world = world(&*surface_arg(surface)?, &*terrain_arg(terrain)?);
        let mut data = Data::new(&self.model);
        let wheels = guarded(|| wheel_state(&self.model, &mut data, &q, &v, &world).cloned())?;
        wheel_dict(py, &self.model, &wheels, &q, None)
    }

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
    ) -> PyResult<naxle_core::Power> {
        let (q, v) = self.state(q, v)?;
        let tau = vec1(tau, "tau")?;
        let world = world(&*surface_arg(surface)?, &*terrain_arg(terrain)?);
        let mut data = Data::new(&self.model);
        guarded(|| power(&self.model, &mut data, &q, &v, &tau, &world))
    }
}

/// Per-wheel outputs as a dict of arrays: `(T, W)` for `samples = Some(T)` (a trajectory), `(W,)`
/// for `None` (one state). The slips `r θw − ρ` and `η` are computed from `q`.
pub(crate) fn wheel_dict<'py>(
    py: Python<'py>,
    model: &Model,
    wheels: &WheelOutputs,
    q: &[f64],
    samples: Option<usize>,
) -> PyResult<Bound<'py, PyDict>> {
    let w = model.n_wheels;
    let (single, samples) = (samples.is_none(), samples.unwrap_or(1));
    let (nq, ql, r) = (model.nq, model.q_layout, model.wheel_radius);
    let mut longitudinal = Vec::with_capacity(samples * w);
    let mut lateral = Vec::with_capacity(samples * w);
    for k in 0..samples {
        let qk = &q[k * nq..(k + 1) * nq];
        for j in 0..w {
            longitudinal.push(r * qk[ql.spin + j] - qk[ql.rho + j]);
            lateral.push(qk[ql.eta + j]);
        }
    }
    let d = PyDict::new(py);
    let fields: [(&str, &[f64]); 12] = [
        ("normal_load", &wheels.normal_load),
        ("slip_ratio", &wheels.slip_ratio),
        ("slip_angle", &wheels.slip_angle),
        ("slip_velocity", &wheels.slip_velocity),
        ("longitudinal_slip", &longitudinal),
        ("lateral_slip", &lateral),
        ("force_x", &wheels.force_x),
        ("force_y", &wheels.force_y),
        ("rolling_moment", &wheels.rolling_moment),
        ("upper_compression", &wheels.upper_compression),
        ("lower_compression", &wheels.lower_compression),
        ("terrain_height", &wheels.terrain_height),
    ];
    for (name, values) in fields {
        if single {
            d.set_item(name, values.to_vec().into_pyarray(py))?;
        } else {
            d.set_item(name, crate::convert::array2(py, samples, w, values))?;
        }
    }
    Ok(d)
}

/// A validated surface (immutable): traction model, rolling resistance, regularization speed.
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

    #[staticmethod]
    fn presets() -> Vec<String> {
        CoreSurface::presets()
            .iter()
            .map(|(n, _)| n.to_string())
            .collect()
    }

    #[getter]
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        from_json(py, &self.surface.config().to_json_value())
    }

    #[getter]
    fn rolling_resistance(&self) -> f64 {
        self.surface.rolling_resistance
    }

    #[getter]
    fn v_eps(&self) -> f64 {
        self.surface.v_eps
    }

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

/// A piecewise-constant torque schedule (validated against a robot when simulated).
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

    #[staticmethod]
    #[pyo3(signature = (n_wheels = 4))]
    fn paper(n_wheels: usize) -> TorqueSchedule {
        TorqueSchedule::from_core(&CoreSchedule::paper(n_wheels))
    }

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

    #[getter]
    fn n_wheels(&self) -> usize {
        self.segments.first().map(|s| s.1.len()).unwrap_or(0)
    }

    fn at<'py>(&self, py: Python<'py>, t: f64) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let s = self.resolve(self.n_wheels())?;
        Ok(s.at(t).to_vec().into_pyarray(py))
    }

    fn __len__(&self) -> usize {
        self.segments.len()
    }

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
