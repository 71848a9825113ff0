//! The exception hierarchy of `naxle` and the one mapping from core errors to it.
//!
//! The classes are made at import time with `type(name, bases, namespace)` because several have
//! two bases (`ConfigError` is a `NaxleError` and a `ValueError`), which `create_exception!`
//! cannot express.

use std::any::Any;
use std::panic::{catch_unwind, AssertUnwindSafe};

use naxle_core::integrate::SolverError as CoreSolverError;
use naxle_core::sweep::panic_message;
use naxle_core::NaxleError as CoreError;
use pyo3::exceptions::{PyException, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyTuple, PyType};

/// The kinds of exception raised by the module.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Kind {
    Naxle,
    Config,
    Numerical,
    Solver,
    StepSizeTooSmall,
    TooManySteps,
    NonFinite,
    Recording,
}

/// One exception class: `(kind, name, parent kind or None, extra built-in base, docstring)`.
type ClassSpec = (
    Kind,
    &'static str,
    Option<Kind>,
    Option<&'static str>,
    &'static str,
);

/// The classes, parents first.
const CLASSES: &[ClassSpec] = &[
    (
        Kind::Naxle,
        "NaxleError",
        None,
        None,
        "Base class of every error raised by naxle (a Rust panic, should one happen, arrives as \
         a plain ``NaxleError`` too).",
    ),
    (
        Kind::Config,
        "ConfigError",
        Some(Kind::Naxle),
        Some("ValueError"),
        "Invalid input: a parameter out of range (\"invalid parameter `body.mass` = -1: ...\"), \
         a parse error or unknown key (\"unknown field `foo`, expected one of ...\"), an unknown \
         preset or option (the message lists the allowed names), an array of the wrong size \
         (\"expected N, got M\", naming the argument), or a NaN/infinite value (naming the \
         argument and index).",
    ),
    (
        Kind::Numerical,
        "NumericalError",
        Some(Kind::Naxle),
        Some("ArithmeticError"),
        "A numerical procedure failed (equilibrium search, factorization of the mass matrix).",
    ),
    (
        Kind::Solver,
        "SolverError",
        Some(Kind::Naxle),
        Some("RuntimeError"),
        "The time integration failed. The message names the time; ``.trajectory`` (a \
         ``Trajectory``) holds the samples up to the failure, with ``.error`` set.",
    ),
    (
        Kind::StepSizeTooSmall,
        "StepSizeTooSmall",
        Some(Kind::Solver),
        None,
        "The adaptive step size fell below its floor (message: time and step).",
    ),
    (
        Kind::TooManySteps,
        "TooManySteps",
        Some(Kind::Solver),
        None,
        "``max_steps`` steps were spent before ``t_end`` (message: steps and time).",
    ),
    (
        Kind::NonFinite,
        "NonFinite",
        Some(Kind::Solver),
        None,
        "The state became NaN or infinite (message: time and state component).",
    ),
    (
        Kind::Recording,
        "RecordingError",
        Some(Kind::Naxle),
        Some("OSError"),
        "An MCAP recording could not be written or read: a missing or unreadable file, or a \
         file that is not a finished naxle recording. The message names the file. For an error \
         of the operating system (no such directory, no space left on the device, permission \
         denied) ``errno``, ``strerror`` (the OS message) and ``filename`` are set, and the \
         message reads ``[Errno 28] No space left on device: 'run.mcap'``.",
    ),
];

static TYPES: PyOnceLock<Vec<(Kind, Py<PyType>)>> = PyOnceLock::new();

fn builtin<'py>(py: Python<'py>, name: &str) -> Bound<'py, PyType> {
    match name {
        "ValueError" => py.get_type::<PyValueError>(),
        "RuntimeError" => py.get_type::<PyRuntimeError>(),
        "ArithmeticError" => py.get_type::<pyo3::exceptions::PyArithmeticError>(),
        "OSError" => py.get_type::<pyo3::exceptions::PyOSError>(),
        _ => py.get_type::<PyException>(),
    }
}

fn types(py: Python<'_>) -> PyResult<&Vec<(Kind, Py<PyType>)>> {
    TYPES.get_or_try_init(py, || {
        let mut made: Vec<(Kind, Py<PyType>)> = Vec::new();
        for &(kind, name, parent, extra, doc) in CLASSES {
            let mut bases: Vec<Bound<'_, PyType>> = Vec::new();
            match parent {
                Some(p) => {
                    let found = made.iter().find(|(k, _)| *k == p).map(|(_, t)| t.bind(py));
                    if let Some(t) = found {
                        bases.push(t.clone());
                    }
                }
                None => bases.push(py.get_type::<PyException>()),
            }
            if let Some(extra) = extra {
                bases.push(builtin(py, extra));
            }
            let ns = PyDict::new(py);
            ns.set_item("__module__", "naxle._naxle")?;
            ns.set_item("__doc__", doc)?;
            if kind == Kind::Solver {
                // Set on each instance raised by a run; the class default says "none attached".
                ns.set_item("trajectory", py.None())?;
            }
            let ty = py
                .get_type::<PyType>()
                .call1((name, PyTuple::new(py, bases)?, ns))?
                .cast_into::<PyType>()?;
            made.push((kind, ty.unbind()));
        }
        Ok(made)
    })
}

/// Adds the exception classes to the module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    for (kind, ty) in types(py)? {
        let name = CLASSES
            .iter()
            .find(|c| c.0 == *kind)
            .map(|c| c.1)
            .unwrap_or("NaxleError");
        m.add(name, ty.bind(py))?;
    }
    Ok(())
}

/// A new exception of `kind` with message `msg`.
pub(crate) fn new_err(kind: Kind, msg: impl Into<String>) -> PyErr {
    let msg = msg.into();
    Python::attach(|py| match types(py) {
        Ok(all) => match all.iter().find(|(k, _)| *k == kind) {
            Some((_, ty)) => PyErr::from_type(ty.bind(py).clone(), msg),
            None => PyRuntimeError::new_err(msg),
        },
        Err(e) => e,
    })
}

/// An exception of `kind` (an `OSError` subclass) for an error of the operating system:
/// built as `kind(errno, strerror, filename)`, so that `errno`, `strerror` and `filename` are
/// set and `str()` is Python's `[Errno N] strerror: 'filename'`. `fallback` is the message
/// when the class cannot be called so.
pub(crate) fn os_error(
    kind: Kind,
    errno: i32,
    strerror: String,
    filename: String,
    fallback: String,
) -> PyErr {
    Python::attach(|py| {
        let made = types(py).ok().and_then(|all| {
            let (_, ty) = all.iter().find(|(k, _)| *k == kind)?;
            ty.bind(py).call1((errno, strerror, filename)).ok()
        });
        match made {
            Some(value) => PyErr::from_value(value),
            None => new_err(kind, fallback),
        }
    })
}

/// `ConfigError(msg)`.
pub(crate) fn config_error(msg: impl Into<String>) -> PyErr {
    new_err(Kind::Config, msg)
}

/// The exception kind of a core error.
fn kind_of(e: &CoreError) -> Kind {
    match e {
        CoreError::InvalidParameter { .. }
        | CoreError::DimensionMismatch { .. }
        | CoreError::NonFiniteInput { .. }
        | CoreError::UnknownName { .. }
        | CoreError::Parse { .. } => Kind::Config,
        CoreError::Numerical { .. } => Kind::Numerical,
        CoreError::Controller { .. } => Kind::Naxle,
        CoreError::Solver(s) => match s {
            CoreSolverError::StepSizeTooSmall { .. } => Kind::StepSizeTooSmall,
            CoreSolverError::TooManySteps { .. } => Kind::TooManySteps,
            CoreSolverError::NonFinite { .. } => Kind::NonFinite,
            CoreSolverError::InvalidConfig { .. } => Kind::Config,
            _ => Kind::Solver,
        },
    }
}

/// The Python exception of a core error (the one mapping of the module).
pub(crate) fn core_err(e: CoreError) -> PyErr {
    new_err(kind_of(&e), e.to_string())
}

/// `NaxleError` for a Rust panic: it must never cross into Python as an abort or a
/// `PanicException` (a `BaseException`).
pub(crate) fn panic_err(p: Box<dyn Any + Send>) -> PyErr {
    new_err(
        Kind::Naxle,
        format!("internal error (Rust panic): {}", panic_message(p)),
    )
}

/// Runs a core computation, mapping its error and any panic.
pub(crate) fn guarded<T>(f: impl FnOnce() -> naxle_core::Result<T>) -> PyResult<T> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(r) => r.map_err(core_err),
        Err(p) => Err(panic_err(p)),
    }
}

/// Issues the core's RK4 stability warning ([`naxle_core::rk4_warning`]) as a Python
/// `RuntimeWarning` when the settings' RK4 step exceeds the limit. A failure to compute the
/// limit is no error of the run: it only leaves the warning out.
pub(crate) fn warn_rk4(
    py: pyo3::Python<'_>,
    model: &naxle_core::Model,
    world: &naxle_core::World,
    settings: &naxle_core::SolverSettings,
) -> PyResult<()> {
    let warning = catch_unwind(AssertUnwindSafe(|| {
        naxle_core::rk4_warning(model, world, settings)
    }));
    if let Ok(Ok(Some(message))) = warning {
        let category = py.get_type::<pyo3::exceptions::PyRuntimeWarning>();
        py.import("warnings")?
            .call_method1("warn", (message, category, 2))?;
    }
    Ok(())
}
