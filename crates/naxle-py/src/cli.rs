//! The `naxle` command line inside the extension: what the `naxle` console script of the pip
//! package (`python/naxle/_cli.py`) runs, the same code as the cargo-built binary.

use std::ffi::OsString;

use pyo3::prelude::*;

/// The exit code of a Rust program that panicked, which the binary would have returned.
const PANIC_EXIT_CODE: u8 = 101;

/// Runs the `naxle` command line `argv` (program name first) without the GIL and returns its
/// exit code. It prints to the process's stdout and stderr, like the binary.
///
/// A panic (a bug) is caught here rather than unwinding into Python: the panic message is printed
/// by the panic hook, as in the binary, and the code is 101, the binary's exit code for a panic.
#[pyfunction]
fn _cli_main(py: Python<'_>, argv: Vec<OsString>) -> u8 {
    py.detach(|| {
        std::panic::catch_unwind(|| naxle_cli::main_from_args(argv)).unwrap_or(PANIC_EXIT_CODE)
    })
}

/// Adds `_cli_main` to the module, as a private name (not in `__all__`).
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(_cli_main, m)?)?;
    m.getattr("__all__")?
        .call_method1("remove", ("_cli_main",))?;
    Ok(())
}
