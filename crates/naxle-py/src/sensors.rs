//! The sensors of `simulate(..., sensors=...)` and `Sim(..., sensors=...)`: the list of sensor
//! dicts converted into a core `SensorSuite`, and the logs converted into dicts whose keys are
//! the channels of `naxle_core::SensorKind::channels`.

use std::sync::Arc;

use naxle_core::{Model, SensorConfig, SensorLog, SensorSuite, MAX_SENSORS};
use numpy::IntoPyArray;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};

use crate::convert::{array2, to_json_finite_at};
use crate::errors::{config_error, guarded};

/// The suite of `sensors=` (a list of sensor dicts, the `[[sensor]]` tables of a scenario file)
/// seeded with `seed`; `None` for `None` or an empty list. Errors name `sensors[i].field`.
pub(crate) fn sensors_arg(
    obj: Option<&Bound<'_, PyAny>>,
    model: &Arc<Model>,
    seed: u64,
) -> PyResult<Option<SensorSuite>> {
    let Some(o) = obj.filter(|o| !o.is_none()) else {
        return Ok(None);
    };
    if !(o.is_instance_of::<PyList>() || o.is_instance_of::<PyTuple>()) {
        return Err(config_error(format!(
            "`sensors` must be a list of sensor dicts or None; got {}",
            o.get_type().name()?
        )));
    }
    // The count is checked before anything is converted.
    if o.len()? > MAX_SENSORS {
        return Err(config_error(format!(
            "invalid parameter `sensors` = {} sensors: at most {MAX_SENSORS} sensors",
            o.len()?
        )));
    }
    if o.len()? == 0 {
        return Ok(None);
    }
    let value = to_json_finite_at(o, "the sensors", "sensors")?;
    guarded(|| {
        let configs = SensorConfig::list_from_json(value, "sensors")?;
        SensorSuite::new(&configs, model.clone(), seed).map_err(|e| e.renamed(rename))
    })
    .map(Some)
}

/// `sensor[i]…` (the core's name, that of a scenario file) → `sensors[i]…` (the keyword's).
pub(crate) fn rename(name: &str) -> String {
    match name.strip_prefix("sensor[") {
        Some(rest) => format!("sensors[{rest}"),
        None => name.to_string(),
    }
}

/// One log as a dict: `"t"` (K,), each channel (K, width), `"truth"` a dict of the channels.
pub(crate) fn log_dict<'py>(py: Python<'py>, log: &SensorLog) -> PyResult<Bound<'py, PyDict>> {
    let k = log.len();
    let d = PyDict::new(py);
    d.set_item("t", log.t.clone().into_pyarray(py))?;
    let truth = PyDict::new(py);
    for (c, channel) in log.channels().iter().enumerate() {
        let w = log.widths[c];
        d.set_item(channel.name, array2(py, k, w, &log.values[c]))?;
        truth.set_item(channel.name, array2(py, k, w, &log.truth[c]))?;
    }
    d.set_item("truth", truth)?;
    Ok(d)
}

/// The latest measurement of a log as a dict (`"t"` a float, each channel (width,), `"truth"`),
/// or `None` before the first.
pub(crate) fn latest_dict<'py>(py: Python<'py>, log: &SensorLog) -> PyResult<Bound<'py, PyAny>> {
    let Some(last) = log.len().checked_sub(1) else {
        return Ok(py.None().into_bound(py));
    };
    let d = PyDict::new(py);
    d.set_item("t", log.t[last])?;
    let truth = PyDict::new(py);
    for (c, channel) in log.channels().iter().enumerate() {
        d.set_item(channel.name, log.value(c, last).to_vec().into_pyarray(py))?;
        truth.set_item(
            channel.name,
            log.truth_at(c, last).to_vec().into_pyarray(py),
        )?;
    }
    d.set_item("truth", truth)?;
    Ok(d.into_any())
}

/// Logs as a dict name → [`log_dict`].
pub(crate) fn logs_dict<'py, 'a>(
    py: Python<'py>,
    logs: impl Iterator<Item = &'a SensorLog>,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for log in logs {
        d.set_item(&log.name, log_dict(py, log)?)?;
    }
    Ok(d)
}

/// The latest measurements of a suite as a dict name → [`latest_dict`] (empty without one).
pub(crate) fn measurements_dict<'py>(
    py: Python<'py>,
    suite: Option<&SensorSuite>,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for log in suite.into_iter().flat_map(SensorSuite::logs) {
        d.set_item(&log.name, latest_dict(py, log)?)?;
    }
    Ok(d)
}
