//! Ctrl-C for calls that run Rust code without the GIL.
//!
//! Python runs its signal handlers (SIGINT → `KeyboardInterrupt`) only on the main thread and
//! only when that thread runs Python code. A long `simulate`, `simulate_many` or `sweep` would
//! therefore not notice Ctrl-C until it had finished. [`run_interruptible`] runs the work on a
//! worker thread while the calling thread waits for it and, every [`POLL`], takes the GIL and
//! runs the pending signal handlers. When a handler raises, the work is told to stop through
//! its [`StopFlag`] (a run ends after its current step; a batch starts no new job), and the
//! exception is returned beside the work's partial result.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::mpsc::{channel, RecvTimeoutError};
use std::time::Duration;

use naxle_core::StopFlag;
use pyo3::prelude::*;

use crate::errors::panic_err;

/// How often the waiting thread runs the pending signal handlers (the delay between Ctrl-C and
/// the stop request; a run then stops within one integrator step).
pub(crate) const POLL: Duration = Duration::from_millis(20);

/// Runs `work` on a worker thread with the GIL released and returns its result, plus the
/// exception a signal handler raised while it ran (then `stop` was set and the result is the
/// partial one). A panic of `work` is a `NaxleError` ([`panic_err`]), never an abort.
///
/// With `inline`, for work known to be short, `work` runs on the calling thread instead (a
/// thread costs tens of microseconds, a large part of a short run); a Ctrl-C then raises
/// when the call returns to Python, moments later.
pub(crate) fn run_interruptible<R: Send>(
    py: Python<'_>,
    stop: &StopFlag,
    inline: bool,
    work: impl FnOnce() -> R + Send,
) -> PyResult<(R, Option<PyErr>)> {
    if inline {
        return catch_unwind(AssertUnwindSafe(|| py.detach(work)))
            .map(|r| (r, None))
            .map_err(panic_err);
    }
    py.detach(|| {
        std::thread::scope(|s| {
            let (done, finished) = channel::<()>();
            let worker = s.spawn(move || {
                let r = work();
                let _ = done.send(());
                r
            });
            let mut raised: Option<PyErr> = None;
            loop {
                match finished.recv_timeout(POLL) {
                    Ok(()) | Err(RecvTimeoutError::Disconnected) => break,
                    Err(RecvTimeoutError::Timeout) if raised.is_none() => {
                        if let Err(e) = Python::attach(|py| py.check_signals()) {
                            stop.stop();
                            raised = Some(e);
                        }
                    }
                    Err(RecvTimeoutError::Timeout) => {}
                }
            }
            match worker.join() {
                Ok(r) => Ok((r, raised)),
                Err(p) => Err(panic_err(p)),
            }
        })
    })
}
