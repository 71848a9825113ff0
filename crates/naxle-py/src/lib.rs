//! Python bindings of naxle: the compiled module `naxle._naxle`.
//!
//! A thin layer over `naxle-core`: it converts NumPy arrays and dicts, releases the GIL around
//! simulations, and maps core errors onto the `naxle.NaxleError` hierarchy. The documentation of
//! the Python API lives in `python/naxle/_naxle.pyi`.

use pyo3::prelude::*;

mod cli;
mod convert;
mod errors;
mod interrupt;
mod mcap;
mod robot;
mod sensors;
mod sim;
mod step;
mod sweep;
mod terrain;

/// The compiled part of the `naxle` Python package.
#[pymodule]
fn _naxle(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    errors::register(m)?;
    m.add_class::<robot::Robot>()?;
    m.add_class::<robot::Surface>()?;
    m.add_class::<terrain::Terrain>()?;
    m.add_class::<robot::TorqueSchedule>()?;
    m.add_class::<sim::Trajectory>()?;
    m.add_class::<sim::Scenario>()?;
    m.add_class::<step::Sim>()?;
    m.add_class::<step::SimBatch>()?;
    m.add_function(wrap_pyfunction!(sim::simulate, m)?)?;
    m.add_function(wrap_pyfunction!(sim::simulate_many, m)?)?;
    m.add_function(wrap_pyfunction!(sim::scenario, m)?)?;
    m.add_function(wrap_pyfunction!(sim::load_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(sim::scenarios, m)?)?;
    m.add_function(wrap_pyfunction!(sim::solver_options, m)?)?;
    m.add_function(wrap_pyfunction!(robot::wheel_quantities, m)?)?;
    m.add_class::<mcap::Recording>()?;
    m.add_function(wrap_pyfunction!(mcap::read_mcap, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::grid, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::sweep, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::_sweep_run, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::_sweep_check, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::_scenario_config, m)?)?;
    cli::register(m)?;
    // The metric names of a sweep row come from the core, so that Python cannot drift from it.
    m.add("_FLOAT_METRICS", naxle_core::sweep::FLOAT_METRICS.to_vec())?;
    m.add("_INT_METRICS", naxle_core::sweep::INT_METRICS.to_vec())?;
    // The helpers of `naxle._sweep` are private: not part of `__all__`.
    let all = m.getattr("__all__")?;
    for name in [
        "_sweep_run",
        "_sweep_check",
        "_scenario_config",
        "_FLOAT_METRICS",
        "_INT_METRICS",
    ] {
        all.call_method1("remove", (name,))?;
    }
    Ok(())
}
