//! Python bindings of naxle: the compiled module `naxle._naxle`.
//!
//! A thin layer over `naxle-core`: it converts NumPy arrays and dicts, releases the GIL around
//! simulations, and maps core errors onto the `naxle.NaxleError` hierarchy. The documentation of
//! the Python API lives in `python/naxle/_naxle.pyi`.

use pyo3::prelude::*;

mod convert;
mod errors;
mod robot;
mod sim;

/// The compiled part of the `naxle` Python package.
#[pymodule]
fn _naxle(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    errors::register(m)?;
    m.add_class::<robot::Robot>()?;
    m.add_class::<robot::Surface>()?;
    m.add_class::<robot::TorqueSchedule>()?;
    m.add_class::<sim::Trajectory>()?;
    m.add_function(wrap_pyfunction!(sim::simulate, m)?)?;
    m.add_function(wrap_pyfunction!(sim::simulate_many, m)?)?;
    m.add_function(wrap_pyfunction!(sim::scenario, m)?)?;
    m.add_function(wrap_pyfunction!(sim::scenarios, m)?)?;
    Ok(())
}
