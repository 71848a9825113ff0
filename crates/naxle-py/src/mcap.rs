//! `Trajectory.to_mcap` errors and `read_mcap` with the `Recording` it returns.

use std::path::PathBuf;
use std::sync::Arc;

use naxle_core::Model;
use naxle_mcap::{read_recording, McapError, Recording as CoreRecording};
use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{array2, from_json};
use crate::errors::{config_error, new_err, os_error, panic_err, Kind};
use crate::robot::{wheel_dict, Robot};

/// The Python exception of an MCAP error: `RecordingError` (an `OSError`) naming the file. An
/// error of the operating system (a missing directory, no space left, permission denied) keeps
/// its `errno`, its message as `strerror` and the file as `filename`, as Python's own `OSError`s
/// do: `[Errno 28] No space left on device: 'run.mcap'`.
pub(crate) fn mcap_err(e: McapError) -> PyErr {
    if let McapError::Invalid(m) = e {
        return config_error(m);
    }
    let os = e.io_error().and_then(|io| {
        let errno = io.raw_os_error()?;
        Some((errno, os_message(io)))
    });
    let path = match &e {
        McapError::Io { path, .. }
        | McapError::Mcap { path, .. }
        | McapError::Format { path, .. } => Some(path.clone()),
        McapError::Invalid(_) => None,
    };
    match (os, path) {
        (Some((errno, strerror)), Some(path)) => {
            os_error(Kind::Recording, errno, strerror, path, e.to_string())
        }
        _ => new_err(Kind::Recording, e.to_string()),
    }
}

/// The OS's text of an I/O error, without Rust's " (os error N)".
fn os_message(io: &std::io::Error) -> String {
    let text = io.to_string();
    match text.rfind(" (os error ") {
        Some(at) => text[..at].to_owned(),
        None => text,
    }
}

/// A recording read back by ``read_mcap``: the arrays of a ``Trajectory`` and the file's
/// metadata. Each attribute access returns new arrays.
#[pyclass(module = "naxle._naxle", frozen)]
pub struct Recording {
    rec: CoreRecording,
    /// The robot of the recording, when its configuration in the metadata is valid.
    model: Option<Arc<Model>>,
}

fn model_of(rec: &CoreRecording) -> Option<Arc<Model>> {
    rec.model().ok().map(Arc::new)
}

/// Reads an MCAP recording written by ``naxle run`` or ``Trajectory.to_mcap``. Raises
/// ``RecordingError`` (a ``NaxleError`` and an ``OSError``) naming the path when the file is
/// missing, unreadable, or not a finished naxle recording.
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
    /// The file.
    #[getter]
    fn path(&self) -> String {
        self.rec.path.display().to_string()
    }

    /// Sample times (T,) [s].
    #[getter]
    fn t<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.rec.trajectory.t.clone().into_pyarray(py)
    }

    /// Configurations (T, nq).
    #[getter]
    fn q<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        array2(
            py,
            self.rec.len(),
            self.rec.trajectory.nq,
            &self.rec.trajectory.q,
        )
    }

    /// Reduced velocities (T, nv).
    #[getter]
    fn v<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        array2(
            py,
            self.rec.len(),
            self.rec.trajectory.nv,
            &self.rec.trajectory.v,
        )
    }

    /// Motor torques in force (T, W) [N·m]: the delivered torques (the commanded ones clamped by
    /// the robot's ``motor.limits``, if any; with ``motor.dc`` the motors' torques for the
    /// commanded voltages).
    #[getter]
    fn tau<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        array2(
            py,
            self.rec.len(),
            self.rec.trajectory.n_wheels,
            &self.rec.trajectory.tau,
        )
    }

    /// Per-wheel outputs, each (T, W), with the keys of ``Trajectory.wheels`` (a quantity
    /// absent from an older file: ``terrain_height`` 0 before model v2, anything else NaN).
    #[getter]
    fn wheels<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let t = &self.rec.trajectory;
        wheel_dict(py, t.n_wheels, &t.wheels, Some(t.len()))
    }

    /// Energies, each (T,) [J]: ``kinetic``, ``potential``, ``input_work``, ``dissipated``,
    /// ``balance_residual``.
    #[getter]
    fn energy<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let r = &self.rec;
        let d = PyDict::new(py);
        d.set_item("kinetic", r.trajectory.kinetic.clone().into_pyarray(py))?;
        d.set_item("potential", r.trajectory.potential.clone().into_pyarray(py))?;
        d.set_item(
            "input_work",
            r.trajectory.input_work.clone().into_pyarray(py),
        )?;
        d.set_item(
            "dissipated",
            r.trajectory.dissipated.clone().into_pyarray(py),
        )?;
        d.set_item(
            "balance_residual",
            r.balance_residual.clone().into_pyarray(py),
        )?;
        Ok(d)
    }

    /// Solver statistics of the run (``rhs_evaluations``, ``accepted_steps``,
    /// ``rejected_steps``), from the metadata.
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

    /// The ``naxle`` metadata record; JSON values (``robot``, ``surface``, ``solver``,
    /// ``stats``, ...) parsed.
    #[getter]
    fn metadata<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        from_json(py, &self.rec.metadata)
    }

    /// The message of the ``naxle.error`` record of a failed run, else ``None``.
    #[getter]
    fn error(&self) -> Option<String> {
        self.rec.error.as_ref().map(|e| {
            e.get("message")
                .cloned()
                .unwrap_or_else(|| format!("{e:?}"))
        })
    }

    /// The sensor logs of the recording's ``/naxle/sensors/<name>`` topics, as
    /// ``Trajectory.sensors``: a dict name → ``{"t": (K,), channel: (K, width), ..., "truth":
    /// {channel: (K, width), ...}}``; empty for a recording without sensors.
    #[getter]
    fn sensors<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        crate::sensors::logs_dict(py, self.rec.sensors.iter())
    }

    /// Names of the columns of ``q``.
    #[getter]
    fn q_names(&self) -> Vec<String> {
        self.rec.q_names.clone()
    }

    /// Names of the columns of ``v``.
    #[getter]
    fn v_names(&self) -> Vec<String> {
        self.rec.v_names.clone()
    }

    /// The recorded robot, rebuilt from the metadata (``None`` if it cannot be).
    #[getter]
    fn robot(&self) -> Option<Robot> {
        self.model.clone().map(Robot::from_model)
    }

    /// What could not be read as it should though the rest could (for example per-wheel
    /// outputs that could not be recomputed from the exact record); empty for a sound file.
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.rec.warnings.clone()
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
