//! The output of a run: samples, observers, and the in-memory trajectory.

use std::ops::ControlFlow;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use super::RunSummary;
use crate::dynamics::WheelOutputs;
use crate::energy::Energy;
use crate::error::{NaxleError, Result};
use crate::model::Model;
use crate::outputs::Power;

/// One output sample, handed to [`SampleObserver`]s.
#[derive(Clone, Copy, Debug)]
pub struct Sample<'a> {
    /// Simulated time [s].
    pub t: f64,
    /// Configuration (size `nq`).
    pub q: &'a [f64],
    /// Velocity (size `nv`).
    pub v: &'a [f64],
    /// Acceleration `v'` (size `nv`).
    pub vdot: &'a [f64],
    /// Torques in force (size `W`).
    pub tau: &'a [f64],
    /// Per-wheel outputs.
    pub wheels: &'a WheelOutputs,
    /// `T`, `U`, `D`.
    pub energy: Energy,
    /// Power terms.
    pub power: Power,
    /// Cumulative motor input work [J].
    pub input_work: f64,
    /// Cumulative dissipated energy [J].
    pub dissipated: f64,
}

impl Sample<'_> {
    /// `E(t) − E(0) − (W_in − W_diss)` given `E(0)`: the energy-balance residual [J].
    pub fn balance_residual(&self, initial_energy: f64) -> f64 {
        self.energy.kinetic + self.energy.potential
            - initial_energy
            - (self.input_work - self.dissipated)
    }
}

/// Receives the output of a run: samples on the output grid and, optionally, every accepted step.
pub trait SampleObserver {
    /// Called for every output sample, in time order. `Break` stops the run
    /// ([`SolverError::Interrupted`]).
    fn on_sample(&mut self, sample: &Sample<'_>) -> ControlFlow<()>;
    /// Called after every accepted integrator step `[t_old, t]`.
    fn on_step(&mut self, _t_old: f64, _t: f64) -> ControlFlow<()> {
        ControlFlow::Continue(())
    }
}

/// A request to stop, shared between threads: a signal handler or a supervising thread calls
/// [`StopFlag::stop`], and every run whose [`SimOptions::stop`](super::SimOptions::stop) is
/// this flag (or a clone of it) ends after its current step with
/// [`SolverError::Interrupted`](crate::integrate::SolverError::Interrupted). Sweeps and
/// [`parallel_map`](crate::sweep::parallel_map) also start no new job once it is set. Clones
/// share one flag; two flags are equal when they are the same flag.
#[derive(Clone, Debug, Default)]
pub struct StopFlag(Arc<AtomicBool>);

impl StopFlag {
    /// A new flag, not set.
    pub fn new() -> StopFlag {
        StopFlag::default()
    }
    /// Requests the stop (safe from a signal handler: one atomic store).
    pub fn stop(&self) {
        self.0.store(true, Ordering::Relaxed);
    }
    /// Whether the stop was requested.
    pub fn is_set(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }
}

impl PartialEq for StopFlag {
    fn eq(&self, other: &StopFlag) -> bool {
        Arc::ptr_eq(&self.0, &other.0)
    }
}

/// Two observers in one.
pub struct Tee<'a>(
    pub &'a mut dyn SampleObserver,
    pub &'a mut dyn SampleObserver,
);

impl SampleObserver for Tee<'_> {
    fn on_sample(&mut self, s: &Sample<'_>) -> ControlFlow<()> {
        let a = self.0.on_sample(s);
        let b = self.1.on_sample(s);
        if a.is_break() || b.is_break() {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    }
    fn on_step(&mut self, t_old: f64, t: f64) -> ControlFlow<()> {
        let a = self.0.on_step(t_old, t);
        let b = self.1.on_step(t_old, t);
        if a.is_break() || b.is_break() {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    }
}

/// A trajectory in memory: every output sample, arrays flattened row-major (`T × size`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Trajectory {
    /// Size of `q`.
    pub nq: usize,
    /// Size of `v`.
    pub nv: usize,
    /// Number of wheels.
    pub n_wheels: usize,
    /// Sample times, `T`.
    pub t: Vec<f64>,
    /// Configurations, `T × nq`.
    pub q: Vec<f64>,
    /// Velocities, `T × nv`.
    pub v: Vec<f64>,
    /// Torques, `T × W`.
    pub tau: Vec<f64>,
    /// Per-wheel outputs, each `T × W`.
    pub wheels: WheelOutputs,
    /// Kinetic energy, `T`.
    pub kinetic: Vec<f64>,
    /// Potential energy, `T`.
    pub potential: Vec<f64>,
    /// Cumulative input work, `T`.
    pub input_work: Vec<f64>,
    /// Cumulative dissipated energy, `T`.
    pub dissipated: Vec<f64>,
}

impl Trajectory {
    /// An empty trajectory for `model`.
    pub fn new(model: &Model) -> Trajectory {
        Trajectory {
            nq: model.nq,
            nv: model.nv,
            n_wheels: model.n_wheels,
            ..Default::default()
        }
    }

    /// An empty trajectory with room for `samples` samples (no reallocation while recording).
    pub fn with_capacity(model: &Model, samples: usize) -> Trajectory {
        let (w, k) = (model.n_wheels, samples);
        Trajectory {
            nq: model.nq,
            nv: model.nv,
            n_wheels: w,
            t: Vec::with_capacity(k),
            q: Vec::with_capacity(k * model.nq),
            v: Vec::with_capacity(k * model.nv),
            tau: Vec::with_capacity(k * w),
            wheels: WheelOutputs::with_capacity(k * w),
            kinetic: Vec::with_capacity(k),
            potential: Vec::with_capacity(k),
            input_work: Vec::with_capacity(k),
            dissipated: Vec::with_capacity(k),
        }
    }

    /// Checks that the trajectory was made for `model` and that every array has `len()` rows.
    ///
    /// # Errors
    /// [`NaxleError::DimensionMismatch`] naming the first array of the wrong size.
    pub fn check(&self, model: &Model) -> Result<()> {
        let dims = [
            ("trajectory nq", self.nq, model.nq),
            ("trajectory nv", self.nv, model.nv),
            ("trajectory n_wheels", self.n_wheels, model.n_wheels),
        ];
        for (what, found, expected) in dims {
            if found != expected {
                return Err(mismatch(what, expected, found));
            }
        }
        let n = self.len();
        let rows = [
            ("trajectory q", &self.q, n * self.nq),
            ("trajectory v", &self.v, n * self.nv),
            ("trajectory tau", &self.tau, n * self.n_wheels),
            ("trajectory kinetic", &self.kinetic, n),
            ("trajectory potential", &self.potential, n),
            ("trajectory input_work", &self.input_work, n),
            ("trajectory dissipated", &self.dissipated, n),
        ];
        for (what, values, expected) in rows {
            if values.len() != expected {
                return Err(mismatch(what, expected, values.len()));
            }
        }
        for (quantity, values) in WheelOutputs::QUANTITIES.iter().zip(self.wheels.columns()) {
            if values.len() != n * self.n_wheels {
                let what = format!("trajectory wheels.{}", quantity.name);
                return Err(mismatch(&what, n * self.n_wheels, values.len()));
            }
        }
        Ok(())
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// Whether there are no samples.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// `q` of sample `k`.
    pub fn q_at(&self, k: usize) -> &[f64] {
        &self.q[k * self.nq..(k + 1) * self.nq]
    }

    /// `v` of sample `k`.
    pub fn v_at(&self, k: usize) -> &[f64] {
        &self.v[k * self.nv..(k + 1) * self.nv]
    }

    /// `E(t) − E(0) − (W_in − W_diss)` of every sample: the energy-balance residual.
    pub fn balance_residual(&self) -> Vec<f64> {
        self.balance_residual_against(None)
    }

    /// `E(t) − E_0 − (W_in − W_diss)` of every sample against the initial energy `E_0`
    /// (`None`: the first sample's energy, [`Trajectory::balance_residual`]); the formula of
    /// [`Sample::balance_residual`], so a recorded residual comes back bit for bit.
    pub fn balance_residual_against(&self, initial_energy: Option<f64>) -> Vec<f64> {
        let e0 = initial_energy.unwrap_or_else(|| {
            self.kinetic.first().copied().unwrap_or(0.0)
                + self.potential.first().copied().unwrap_or(0.0)
        });
        (0..self.len().min(self.kinetic.len()))
            .map(|k| {
                self.kinetic[k] + self.potential[k] - e0 - (self.input_work[k] - self.dissipated[k])
            })
            .collect()
    }
}

impl SampleObserver for Trajectory {
    fn on_sample(&mut self, s: &Sample<'_>) -> ControlFlow<()> {
        self.t.push(s.t);
        self.q.extend_from_slice(s.q);
        self.v.extend_from_slice(s.v);
        self.tau.extend_from_slice(s.tau);
        self.wheels.extend_from(s.wheels);
        self.kinetic.push(s.energy.kinetic);
        self.potential.push(s.energy.potential);
        self.input_work.push(s.input_work);
        self.dissipated.push(s.dissipated);
        ControlFlow::Continue(())
    }
}

/// The result of [`simulate`]: the trajectory, the solver statistics, and the error that ended
/// the run early (if any).
#[derive(Clone, Debug)]
pub struct SimOutput {
    /// The samples.
    pub trajectory: Trajectory,
    /// How the run ended.
    pub summary: RunSummary,
    /// The sensor logs, in the order of the configurations, when the run had sensors
    /// ([`super::simulate_with_sensors`]; `None` from [`super::simulate`]).
    pub sensors: Option<Vec<crate::sensors::SensorLog>>,
}

fn mismatch(what: &str, expected: usize, found: usize) -> NaxleError {
    NaxleError::DimensionMismatch {
        what: what.into(),
        expected,
        found,
    }
}
