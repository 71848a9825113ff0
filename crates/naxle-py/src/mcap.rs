//! `Trajectory.to_mcap` errors and `read_mcap` with the `Recording` it returns.

use std::path::PathBuf;
use std::sync::Arc;

use naxle_core::{Model, RobotConfig};
use naxle_mcap::{read_recording, McapError, Recording as CoreRecording};
use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{array2, from_json};
use crate::errors::{config_error, new_err, panic_err, Kind};
use crate::robot::{wheel_dict, Robot};

/// The Python exception of an MCAP error: `RecordingError` (an `OSError`) naming the file.
pub(crate) fn mcap_err(e: McapError) -> PyErr {
    match e {
        McapError::Invalid(m) => config_error(m),
        other => new_err(Kind::Recording, other.to_string()),
    }
}

/// A recording read back from an MCAP file: the arrays of a `Trajectory` and the metadata.
#[pyclass(module = "naxle._naxle", frozen)]
pub struct Recording {
    rec: CoreRecording,
    /// The robot of the recording, when its configuration in the metadata is valid.
    model: Option<Arc<Model>>,
}

fn model_of(rec: &CoreRecording) -> Option<Arc<Model>> {
    let mut robot = rec.metadata.get("robot")?.clone();
    if let Some(map) = robot.as_object_mut() {
        map.remove("preset");
    }
    let config = RobotConfig::from_json_value(robot).ok()?;
    let model = Model::new(&config).ok()?;
    (model.nq == rec.nq && model.nv == rec.nv && model.n_wheels == rec.n_wheels)
        .then(|| Arc::new(model))
}

/// Reads a recording written by `naxle run` or `Trajectory.to_mcap`.
#[pyfunction]
pub(crate) fn read_mcap(py: Python<'_>, path: PathBuf) -> PyResult<Recording> {
    let rec = py
        .detach(|| std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| read_recording(&path))))
        .map_err(panic_err)?
        .map_err(mcap_err)?;
    let model = model_of(&rec);
    Ok(Recording { rec, model })
}

#[pymethods]
impl Recording {
    #[getter]
    fn path(&self) -> String {
        self.rec.path.display().to_string()
    }

    #[getter]
    fn t<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.rec.t.clone().into_pyarray(py)
    }

    #[getter]
    fn q<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        array2(py, self.rec.len(), self.rec.nq, &self.rec.q)
    }

    #[getter]
    fn v<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        array2(py, self.rec.len(), self.rec.nv, &self.rec.v)
    }

    #[getter]
    fn tau<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        array2(py, self.rec.len(), self.rec.n_wheels, &self.rec.tau)
    }

    #[getter]
    fn wheels<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let r = &self.rec;
        let (n, w) = (r.len(), r.n_wheels);
        if let Some(model) = &self.model {
            return wheel_dict(py, model, &r.wheels, &r.q, Some(n));
        }
        let o = &r.wheels;
        let d = PyDict::new(py);
        let fields: [(&str, &[f64]); 10] = [
            ("normal_load", &o.normal_load),
            ("slip_ratio", &o.slip_ratio),
            ("slip_angle", &o.slip_angle),
            ("slip_velocity", &o.slip_velocity),
            ("force_x", &o.force_x),
            ("force_y", &o.force_y),
            ("rolling_moment", &o.rolling_moment),
            ("upper_compression", &o.upper_compression),
            ("lower_compression", &o.lower_compression),
            ("terrain_height", &o.terrain_height),
        ];
        for (name, values) in fields {
            d.set_item(name, array2(py, n, w, values))?;
        }
        Ok(d)
    }

    #[getter]
    fn energy<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let r = &self.rec;
        let d = PyDict::new(py);
        d.set_item("kinetic", r.kinetic.clone().into_pyarray(py))?;
        d.set_item("potential", r.potential.clone().into_pyarray(py))?;
        d.set_item("input_work", r.input_work.clone().into_pyarray(py))?;
        d.set_item("dissipated", r.dissipated.clone().into_pyarray(py))?;
        d.set_item(
            "balance_residual",
            r.balance_residual.clone().into_pyarray(py),
        )?;
        Ok(d)
    }

    #[getter]
    fn stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let stats = self
            .rec
            .metadata
            .get("stats")
            .cloned()
            .unwrap_or_else(|| serde_json::json!({}));
        from_json(py, &stats)
    }

    #[getter]
    fn metadata<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        from_json(py, &self.rec.metadata)
    }

    #[getter]
    fn error(&self) -> Option<String> {
        self.rec.error.as_ref().map(|e| {
            e.get("message")
                .cloned()
                .unwrap_or_else(|| format!("{e:?}"))
        })
    }

    #[getter]
    fn q_names(&self) -> Vec<String> {
        self.rec.q_names.clone()
    }

    #[getter]
    fn v_names(&self) -> Vec<String> {
        self.rec.v_names.clone()
    }

    #[getter]
    fn robot(&self) -> Option<Robot> {
        self.model.clone().map(Robot::from_model)
    }

    fn __len__(&self) -> usize {
        self.rec.len()
    }

    fn __repr__(&self) -> String {
        format!(
            "Recording(path={:?}, samples={}, error={:?})",
            self.rec.path.display().to_string(),
            self.rec.len(),
            self.error()
        )
    }
}
