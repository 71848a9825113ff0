//! Python bindings of naxle.
use pyo3::prelude::*;

/// The compiled part of the `naxle` Python package.
#[pymodule]
fn _naxle(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
