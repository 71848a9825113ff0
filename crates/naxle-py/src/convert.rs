//! Conversions between Python objects and the core's types.

use naxle_core::{RobotConfig, SurfaceConfig};
use numpy::ndarray::Array2;
use numpy::{AllowTypeChange, IntoPyArray, PyArray2, PyArrayLike1};
use pyo3::prelude::*;
use pyo3::types::PyString;

use crate::errors::config_error;

/// A 1-D float64 copy of an array-like (`numpy.asarray` semantics); `what` names the argument.
pub(crate) fn vec1(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<f64>> {
    let arr = obj
        .extract::<PyArrayLike1<'_, f64, AllowTypeChange>>()
        .map_err(|e| config_error(format!("`{what}` must be a 1-D array of numbers: {e}")))?;
    Ok(arr.as_array().to_vec())
}

/// A Python object (dict, list, str, numbers) as JSON.
pub(crate) fn to_json(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<serde_json::Value> {
    pythonize::depythonize::<serde_json::Value>(obj)
        .map_err(|e| config_error(format!("cannot read {what}: {e}")))
}

/// A JSON value as a Python object.
pub(crate) fn from_json<'py>(
    py: Python<'py>,
    value: &serde_json::Value,
) -> PyResult<Bound<'py, PyAny>> {
    pythonize::pythonize(py, value)
        .map_err(|e| crate::errors::new_err(crate::errors::Kind::Naxle, e.to_string()))
}

/// A robot configuration from `None` (preset `paper`), a preset name, or a dict.
pub(crate) fn robot_config(obj: Option<&Bound<'_, PyAny>>) -> PyResult<RobotConfig> {
    let result = match obj {
        None => RobotConfig::preset("paper"),
        Some(o) if o.is_none() => RobotConfig::preset("paper"),
        Some(o) => match o.cast::<PyString>() {
            Ok(name) => RobotConfig::preset(name.to_str()?),
            Err(_) => RobotConfig::from_json_value(to_json(o, "the robot configuration")?),
        },
    };
    result.map_err(crate::errors::core_err)
}

/// A surface configuration from a preset name or a dict.
pub(crate) fn surface_config(obj: &Bound<'_, PyAny>) -> PyResult<SurfaceConfig> {
    match obj.cast::<PyString>() {
        Ok(name) => Ok(SurfaceConfig::Preset(name.to_str()?.to_owned())),
        Err(_) => SurfaceConfig::from_json_value(to_json(obj, "the surface configuration")?)
            .map_err(crate::errors::core_err),
    }
}

/// A dense core matrix as a NumPy array.
pub(crate) fn matrix<'py>(py: Python<'py>, m: &faer::Mat<f64>) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_fn((m.nrows(), m.ncols()), |(r, c)| m[(r, c)]).into_pyarray(py)
}

/// A flat row-major `rows × cols` buffer as a 2-D NumPy array.
pub(crate) fn array2<'py>(
    py: Python<'py>,
    rows: usize,
    cols: usize,
    flat: &[f64],
) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_fn((rows, cols), |(r, c)| flat[r * cols + c]).into_pyarray(py)
}
