//! Conversions between Python objects and the core's types.

use naxle_core::{RobotConfig, SurfaceConfig};
use numpy::ndarray::Array2;
use numpy::{
    AllowTypeChange, IntoPyArray, PyArray2, PyArrayDescrMethods, PyArrayLike1, PyUntypedArray,
    PyUntypedArrayMethods,
};
use pyo3::prelude::*;
use pyo3::types::{
    PyBool, PyByteArray, PyBytes, PyComplex, PyFloat, PyFrozenSet, PyInt, PyList, PyMapping,
    PySequence, PySet, PyString, PyTuple,
};
use serde_json::Value;

use crate::errors::config_error;

/// A 1-D float64 copy of an array-like (`numpy.asarray` semantics); `what` names the argument.
/// Complex values are rejected (NumPy would drop their imaginary part with only a warning).
pub(crate) fn vec1(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<f64>> {
    reject_complex(obj, what)?;
    let arr = obj
        .extract::<PyArrayLike1<'_, f64, AllowTypeChange>>()
        .map_err(|e| config_error(format!("`{what}` must be a 1-D array of numbers: {e}")))?;
    Ok(arr.as_array().to_vec())
}

/// Whether `obj` is a complex number: Python's `complex` or a NumPy complex scalar.
fn is_complex(obj: &Bound<'_, PyAny>) -> bool {
    if obj.is_instance_of::<PyComplex>() {
        return true;
    }
    if obj.is_instance_of::<PyFloat>() || obj.is_instance_of::<PyInt>() {
        return false;
    }
    dtype_kind(obj) == Some('c')
}

/// The `dtype.kind` of a NumPy array or scalar; `None` for anything else.
fn dtype_kind(obj: &Bound<'_, PyAny>) -> Option<char> {
    if let Ok(a) = obj.cast::<PyUntypedArray>() {
        return Some(a.dtype().kind() as char);
    }
    let kind = obj.getattr("dtype").ok()?.getattr("kind").ok()?;
    kind.extract::<String>().ok()?.chars().next()
}

/// `ConfigError` when the array-like `obj` (an array, or a list/tuple of numbers) is complex.
fn reject_complex(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<()> {
    let complex = |at: String| {
        config_error(format!(
            "`{what}` must be real numbers, got a complex number{at}"
        ))
    };
    if obj.cast::<PyUntypedArray>().is_ok() || is_complex(obj) {
        return match dtype_kind(obj) {
            Some('c') => Err(complex(String::new())),
            _ if obj.is_instance_of::<PyComplex>() => Err(complex(String::new())),
            _ => Ok(()),
        };
    }
    if obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>() {
        for (i, item) in obj.try_iter()?.enumerate() {
            if is_complex(&item?) {
                return Err(complex(format!(" at index {i}")));
            }
        }
    }
    Ok(())
}

/// How deeply a Python value given as configuration may nest (dicts and lists). Deeper values,
/// and values that contain themselves, are rejected rather than converted by recursion without
/// bound (which overflows the stack and kills the interpreter).
pub(crate) const MAX_DEPTH: usize = 64;

/// A Python object (dict, list, str, numbers) as JSON; the one conversion of configuration
/// values given in Python. `what` names the value in error messages, which also name the path
/// of the offending item (`motor.stiffness`, `axles[1]`).
///
/// `None`, `bool`, `int` (64-bit), `float` (NaN and infinities become JSON `null`, as JSON has
/// no form for them), `str`, dicts with string keys (any mapping), lists and tuples (any
/// sequence), NumPy arrays and scalars. Rejected with `ConfigError`: complex numbers (their
/// imaginary part would be lost), sets (they have no order), nesting deeper than
/// [`MAX_DEPTH`] levels or a value that contains itself, and any other type.
pub(crate) fn to_json(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<serde_json::Value> {
    let mut reader = JsonReader {
        what,
        path: String::new(),
        open: Vec::new(),
        finite: false,
    };
    reader.value(obj)
}

/// [`to_json`] of a value found at `path` (`patches`), whose floats must be finite (a NaN or an
/// infinity is a `ConfigError` here, not a JSON `null` that the schema would reject without
/// naming the field); its errors name the items under `path` (`patches[1].region.points`).
pub(crate) fn to_json_finite_at(
    obj: &Bound<'_, PyAny>,
    what: &str,
    path: &str,
) -> PyResult<serde_json::Value> {
    let mut reader = JsonReader {
        what,
        path: path.to_owned(),
        open: Vec::new(),
        finite: true,
    };
    reader.value(obj)
}

/// The state of [`to_json`]: the path to the item being read and the containers open on it.
struct JsonReader<'a> {
    what: &'a str,
    path: String,
    open: Vec<*mut pyo3::ffi::PyObject>,
    /// Whether a non-finite float is an error (else it becomes `null`).
    finite: bool,
}

impl JsonReader<'_> {
    fn fail(&self, msg: impl std::fmt::Display) -> PyErr {
        if self.path.is_empty() {
            config_error(format!("cannot read {}: the value {msg}", self.what))
        } else {
            config_error(format!("cannot read {}: `{}` {msg}", self.what, self.path))
        }
    }

    fn type_name(obj: &Bound<'_, PyAny>) -> String {
        obj.get_type()
            .name()
            .map_or_else(|_| "?".to_owned(), |n| n.to_string())
    }

    /// Reads the item at `path` + `segment` (`.key` or `[i]`).
    fn child(&mut self, obj: &Bound<'_, PyAny>, segment: &str) -> PyResult<Value> {
        let len = self.path.len();
        self.path.push_str(segment);
        let r = self.value(obj);
        self.path.truncate(len);
        r
    }

    /// Enters a container: checks the depth and cycles.
    fn enter(&mut self, obj: &Bound<'_, PyAny>) -> PyResult<()> {
        if self.open.contains(&obj.as_ptr()) {
            return Err(self.fail("contains itself (a cycle)"));
        }
        if self.open.len() >= MAX_DEPTH {
            return Err(config_error(format!(
                "cannot read {}: nested deeper than {MAX_DEPTH} levels (a cycle?)",
                self.what
            )));
        }
        self.open.push(obj.as_ptr());
        Ok(())
    }

    fn value(&mut self, obj: &Bound<'_, PyAny>) -> PyResult<Value> {
        if obj.is_none() {
            return Ok(Value::Null);
        }
        if let Ok(b) = obj.cast::<PyBool>() {
            return Ok(Value::Bool(b.is_true()));
        }
        if obj.is_instance_of::<PyInt>() {
            if let Ok(n) = obj.extract::<i64>() {
                return Ok(n.into());
            }
            if let Ok(n) = obj.extract::<u64>() {
                return Ok(n.into());
            }
            return Err(self.fail(format!(
                "= {} is out of the range of a 64-bit integer",
                obj.str().map_or_else(|_| "?".to_owned(), |s| s.to_string())
            )));
        }
        if let Ok(x) = obj.cast::<PyFloat>() {
            if self.finite && !x.value().is_finite() {
                return Err(self.fail(format!("= {}: must be finite", x.value())));
            }
            return Ok(serde_json::Number::from_f64(x.value()).map_or(Value::Null, Value::Number));
        }
        if let Ok(s) = obj.cast::<PyString>() {
            return Ok(Value::String(s.to_str()?.to_owned()));
        }
        if is_complex(obj) {
            return Err(self.fail(format!(
                "= {} is a complex number; expected a real number",
                obj.repr()
                    .map_or_else(|_| "?".to_owned(), |s| s.to_string())
            )));
        }
        if obj.is_instance_of::<PySet>() || obj.is_instance_of::<PyFrozenSet>() {
            return Err(self.fail("is a set, which has no order; give a list"));
        }
        if obj.is_instance_of::<PyBytes>() || obj.is_instance_of::<PyByteArray>() {
            return Err(self.fail(format!("has unsupported type {}", Self::type_name(obj))));
        }
        if dtype_kind(obj).is_some() && obj.hasattr("tolist")? {
            // A NumPy array or scalar: its plain Python form (checked like any other value).
            let plain = obj.call_method0("tolist")?;
            if plain.as_ptr() != obj.as_ptr() {
                return self.value(&plain);
            }
        }
        if let Ok(d) = obj.cast::<PyMapping>() {
            self.enter(obj)?;
            let r = self.mapping(d);
            self.open.pop();
            return r;
        }
        if obj.is_instance_of::<PyList>()
            || obj.is_instance_of::<PyTuple>()
            || obj.cast::<PySequence>().is_ok()
        {
            self.enter(obj)?;
            let r = self.sequence(obj);
            self.open.pop();
            return r;
        }
        Err(self.fail(format!("has unsupported type {}", Self::type_name(obj))))
    }

    fn mapping(&mut self, d: &Bound<'_, PyMapping>) -> PyResult<Value> {
        let mut out = serde_json::Map::new();
        for item in d.items()?.try_iter()? {
            let (key, value) = item?.extract::<(Bound<'_, PyAny>, Bound<'_, PyAny>)>()?;
            let key = match key.cast::<PyString>() {
                Ok(k) => k.to_str()?.to_owned(),
                Err(_) => {
                    return Err(self.fail(format!(
                        "has a key of type {} ({}); keys must be strings",
                        Self::type_name(&key),
                        key.repr()
                            .map_or_else(|_| "?".to_owned(), |s| s.to_string())
                    )))
                }
            };
            let segment = if self.path.is_empty() {
                key.clone()
            } else {
                format!(".{key}")
            };
            let v = self.child(&value, &segment)?;
            out.insert(key, v);
        }
        Ok(Value::Object(out))
    }

    fn sequence(&mut self, obj: &Bound<'_, PyAny>) -> PyResult<Value> {
        let mut out = Vec::new();
        for (i, item) in obj.try_iter()?.enumerate() {
            let v = self.child(&item?, &format!("[{i}]"))?;
            out.push(v);
        }
        Ok(Value::Array(out))
    }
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
            Err(_) => {
                let value = to_json(o, "the robot configuration")?;
                RobotConfig::from_json_value(value)
            }
        },
    };
    result.map_err(crate::errors::core_err)
}

/// A surface configuration from a preset name or a dict.
pub(crate) fn surface_config(obj: &Bound<'_, PyAny>) -> PyResult<SurfaceConfig> {
    match obj.cast::<PyString>() {
        Ok(name) => Ok(SurfaceConfig::Preset(name.to_str()?.to_owned())),
        Err(_) => {
            let value = to_json(obj, "the surface configuration")?;
            SurfaceConfig::from_json_value(value).map_err(crate::errors::core_err)
        }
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
