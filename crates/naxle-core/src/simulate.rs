//! The simulation driver: a robot, a surface and a torque input in, a trajectory out.
//!
//! The state integrated is `y = (q, v, W_in, W_diss)`: `q' = S(q) v`, `v'` from
//! [`crate::forward_dynamics`], and two energy integrals — the motor input work
//! `W_in = ∫ Σ τ_j θm'_j dt` and the dissipated energy `W_diss = ∫ (2D − P_traction − P_rolling) dt`
//! — so that `E(t) − E(0) = W_in − W_diss` holds to the solver's tolerance (MODEL.md §10).
//!
//! Inputs are piecewise constant: a [`TorqueSchedule`] or a [`Controller`] sampled at a fixed
//! period (zero-order hold). The integrator restarts exactly at every breakpoint and control tick,
//! so no step straddles a discontinuity of the input. Output goes to a [`SampleObserver`] on a
//! fixed grid (dense output; steps are never shortened for it); [`Trajectory`] is the in-memory
//! one.

use std::ops::ControlFlow;

use serde::{Deserialize, Serialize};

use crate::dynamics::{evaluate, evaluate_in, evaluate_rhs, Data, WheelOutputs};
use crate::energy::{kinetic_energy_full, potential_energy, Energy, Power};
use crate::error::{check_vec, invalid, NaxleError, Result};
use crate::integrate::{
    AcceptedStep, Dopri5, Integrator, Observer, OdeSystem, Rk4, SolverConfig, SolverError, Stats,
    Tolerance,
};
use crate::model::Model;
use crate::terrain::World;

/// A validated piecewise-constant torque schedule: `(t_start, τ)` pairs, `t_start` strictly
/// increasing; `τ` (size `W`) holds from its `t_start` to the next one. Before the first
/// `t_start` the torque is zero.
#[derive(Clone, Debug, PartialEq)]
pub struct TorqueSchedule {
    segments: Vec<(f64, Vec<f64>)>,
    zero: Vec<f64>,
}

impl TorqueSchedule {
    /// Validates a schedule for a robot with `n_wheels` wheels.
    pub fn new(segments: Vec<(f64, Vec<f64>)>, n_wheels: usize) -> Result<TorqueSchedule> {
        if segments.is_empty() {
            return Err(invalid(
                "torque.schedule",
                "[]",
                "give at least one (t_start, torques) entry",
            ));
        }
        for (i, (t, tau)) in segments.iter().enumerate() {
            if !t.is_finite() {
                return Err(invalid(
                    format!("torque.schedule[{i}].t_start"),
                    t,
                    "must be finite",
                ));
            }
            if i > 0 && *t <= segments[i - 1].0 {
                return Err(invalid(
                    format!("torque.schedule[{i}].t_start"),
                    t,
                    "start times must increase strictly",
                ));
            }
            check_vec(&format!("torque.schedule[{i}] torques"), tau, n_wheels)?;
        }
        Ok(TorqueSchedule {
            segments,
            zero: vec![0.0; n_wheels],
        })
    }

    /// The paper's schedule (MODEL.md §11) for any number of wheels: all wheels 1 N·m on
    /// `[0, 1)`; right wheels (even `j`) 0 and left wheels (odd `j`) 2 N·m on `[1, 2)`; 0 after.
    pub fn paper(n_wheels: usize) -> TorqueSchedule {
        let turn = (0..n_wheels)
            .map(|j| if j % 2 == 0 { 0.0 } else { 2.0 })
            .collect();
        TorqueSchedule {
            segments: vec![
                (0.0, vec![1.0; n_wheels]),
                (1.0, turn),
                (2.0, vec![0.0; n_wheels]),
            ],
            zero: vec![0.0; n_wheels],
        }
    }

    /// The `(t_start, τ)` entries.
    pub fn segments(&self) -> &[(f64, Vec<f64>)] {
        &self.segments
    }

    /// The torques in force at time `t`.
    pub fn at(&self, t: f64) -> &[f64] {
        match self.segments.iter().rposition(|(ts, _)| *ts <= t) {
            Some(i) => &self.segments[i].1,
            None => &self.zero,
        }
    }

    /// The first breakpoint strictly after `t`, if any.
    pub fn next_breakpoint(&self, t: f64) -> Option<f64> {
        self.segments.iter().map(|(ts, _)| *ts).find(|ts| *ts > t)
    }
}

/// A torque schedule as written in a configuration: a preset name (`"paper"`) or a table
/// `{ schedule = [[t_start, [τ_0 … τ_{W−1}]], …] }`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum TorqueConfig {
    /// A preset: `paper`.
    Preset(String),
    /// Explicit schedule.
    Table(TorqueTable),
}

/// The table form of [`TorqueConfig`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TorqueTable {
    /// Start from a preset (only `paper`); give either this or `schedule`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub preset: Option<String>,
    /// `(t_start, torques)` entries.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub schedule: Option<Vec<(f64, Vec<f64>)>>,
}

/// Names and descriptions of the torque presets.
pub const TORQUE_PRESETS: &[(&str, &str)] = &[(
    "paper",
    "the paper's schedule: all wheels 1 N·m on [0,1); left 2, right 0 on [1,2); 0 after",
)];

impl TorqueConfig {
    /// Resolves to a validated schedule for `n_wheels` wheels.
    pub fn resolve(&self, n_wheels: usize) -> Result<TorqueSchedule> {
        let preset = |name: &str| match name {
            "paper" => Ok(TorqueSchedule::paper(n_wheels)),
            _ => Err(crate::config::unknown(
                "torque preset",
                name,
                TORQUE_PRESETS,
            )),
        };
        match self {
            TorqueConfig::Preset(name) => preset(name),
            TorqueConfig::Table(TorqueTable {
                preset: Some(name),
                schedule: None,
            }) => preset(name),
            TorqueConfig::Table(TorqueTable {
                preset: None,
                schedule: Some(s),
            }) => TorqueSchedule::new(s.clone(), n_wheels),
            TorqueConfig::Table(_) => Err(invalid(
                "torque",
                "(table)",
                "give exactly one of `preset` and `schedule`",
            )),
        }
    }
}

/// A feedback controller sampled every control period (zero-order hold).
pub trait Controller {
    /// Writes the torques (size `W`) to hold from `t` until the next tick, from the state `q`
    /// (size `nq`) and `v` (size `nv`). An `Err` stops the run with [`NaxleError::Controller`].
    fn torques(
        &mut self,
        t: f64,
        q: &[f64],
        v: &[f64],
        tau: &mut [f64],
    ) -> std::result::Result<(), String>;
}

impl<F> Controller for F
where
    F: FnMut(f64, &[f64], &[f64], &mut [f64]) -> std::result::Result<(), String>,
{
    fn torques(
        &mut self,
        t: f64,
        q: &[f64],
        v: &[f64],
        tau: &mut [f64],
    ) -> std::result::Result<(), String> {
        self(t, q, v, tau)
    }
}

/// The torque input of a run.
pub enum TorqueInput<'a> {
    /// A fixed schedule.
    Schedule(&'a TorqueSchedule),
    /// A controller called every `period` seconds from `t = 0`.
    Controller {
        /// The controller.
        controller: &'a mut dyn Controller,
        /// Control period [s] (> 0).
        period: f64,
    },
}

/// Integration method.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Adaptive Dormand–Prince 5(4).
    #[default]
    Rk45,
    /// Fixed-step classical Runge–Kutta 4 (step `dt`), for real-time loops.
    Rk4,
}

fn default_rtol() -> f64 {
    1e-6
}
fn default_atol() -> f64 {
    1e-9
}
fn default_dt_out() -> f64 {
    1e-3
}
fn default_max_steps() -> u64 {
    10_000_000
}
fn default_rk4_dt() -> f64 {
    1e-4
}

/// Solver settings as written in a scenario's `[solver]` table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SolverSettings {
    /// `rk45` (default) or `rk4`.
    #[serde(default)]
    pub method: Method,
    /// Relative tolerance of RK45 (default 1e-6).
    #[serde(default = "default_rtol")]
    pub rtol: f64,
    /// Absolute tolerance of RK45 (default 1e-9).
    #[serde(default = "default_atol")]
    pub atol: f64,
    /// Step of RK4 [s] (default 1e-4).
    #[serde(default = "default_rk4_dt")]
    pub dt: f64,
    /// Output period [s] (default 1e-3); the end time is always included.
    #[serde(default = "default_dt_out")]
    pub dt_out: f64,
    /// Largest number of steps (default 10 000 000).
    #[serde(default = "default_max_steps")]
    pub max_steps: u64,
    /// Largest RK45 step [s] (default unbounded).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub h_max: Option<f64>,
}

impl Default for SolverSettings {
    fn default() -> Self {
        SolverSettings {
            method: Method::Rk45,
            rtol: default_rtol(),
            atol: default_atol(),
            dt: default_rk4_dt(),
            dt_out: default_dt_out(),
            max_steps: default_max_steps(),
            h_max: None,
        }
    }
}

impl SolverSettings {
    fn validate(&self) -> Result<()> {
        let pos = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(invalid(
                    format!("solver.{name}"),
                    v,
                    "must be finite and > 0",
                ))
            }
        };
        pos("rtol", self.rtol)?;
        if !(self.atol.is_finite() && self.atol >= 0.0) {
            return Err(invalid("solver.atol", self.atol, "must be finite and >= 0"));
        }
        pos("dt", self.dt)?;
        pos("dt_out", self.dt_out)?;
        if self.max_steps == 0 {
            return Err(invalid("solver.max_steps", 0, "must be >= 1"));
        }
        if let Some(h) = self.h_max {
            if h.is_nan() || h <= 0.0 {
                return Err(invalid("solver.h_max", h, "must be > 0"));
            }
        }
        Ok(())
    }
}

/// Options of a run.
#[derive(Clone, Debug, PartialEq)]
pub struct SimOptions {
    /// End time [s] (> 0); the run starts at `t = 0`.
    pub t_end: f64,
    /// Solver settings.
    pub solver: SolverSettings,
    /// Initial configuration (size `nq`); default: the static equilibrium at the origin.
    pub q0: Option<Vec<f64>>,
    /// Initial velocity (size `nv`); default zero.
    pub v0: Option<Vec<f64>>,
}

impl SimOptions {
    /// The number of output samples of a complete run (the grid `0, dt_out, …` plus `t_end`),
    /// capped so that a huge grid does not reserve memory up front.
    pub fn expected_samples(&self) -> usize {
        let n = (self.t_end / self.solver.dt_out).ceil();
        if n.is_finite() && n >= 0.0 {
            (n as usize).saturating_add(2).min(1 << 20)
        } else {
            0
        }
    }

    /// Options with the default solver settings.
    pub fn new(t_end: f64) -> SimOptions {
        SimOptions {
            t_end,
            solver: SolverSettings::default(),
            q0: None,
            v0: None,
        }
    }
}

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

/// How a run ended.
#[derive(Clone, Debug, PartialEq)]
pub struct RunSummary {
    /// Solver statistics.
    pub stats: Stats,
    /// Time reached (the end time on success).
    pub t_final: f64,
    /// Number of samples emitted.
    pub samples: usize,
    /// `E(0)` [J].
    pub initial_energy: f64,
    /// The error that ended the run early, if any; the samples before it were delivered.
    pub error: Option<NaxleError>,
}

/// The ODE of the robot, with the held torques.
struct RobotOde<'a> {
    model: &'a Model,
    world: &'a World,
    /// `tan α_p` of the surface's table model (see [`crate::Surface::table_tan_peak`]).
    tan_peak: f64,
    tau: Vec<f64>,
}

impl OdeSystem for RobotOde<'_> {
    fn dim(&self) -> usize {
        self.model.nq + self.model.nv + 2
    }

    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) {
        let (nq, nv) = (self.model.nq, self.model.nv);
        let (q, v) = (&y[..nq], &y[nq..nq + nv]);
        let (qdot, rest) = dy.split_at_mut(nq);
        let (vdot, energy) = rest.split_at_mut(nv);
        // The integrator needs only q', v' and the power terms: no per-wheel outputs.
        let (_, p) = evaluate_rhs(
            self.model,
            qdot,
            vdot,
            q,
            v,
            &self.tau,
            self.world,
            self.tan_peak,
        );
        energy[0] = p.input;
        energy[1] = p.damping - p.traction - p.rolling;
    }
}

/// Emits samples on the output grid from accepted steps.
struct Sampler<'a, 'o> {
    model: &'a Model,
    world: &'a World,
    data: Data,
    buf: Vec<f64>,
    tau: Vec<f64>,
    dt_out: f64,
    t_end: f64,
    next_k: u64,
    /// Grid points at or after this time wait for the driver (a segment end).
    seg_end: f64,
    samples: usize,
    last_t: f64,
    user: &'o mut dyn SampleObserver,
}

impl Sampler<'_, '_> {
    fn grid_time(&self, k: u64) -> f64 {
        (k as f64 * self.dt_out).min(self.t_end)
    }

    fn done(&self) -> bool {
        self.last_t >= self.t_end
    }

    /// Time of the next grid point, snapping the last one onto `t_end`.
    fn next_time(&self) -> f64 {
        let t = self.grid_time(self.next_k);
        if self.t_end - t <= 1e-9 * self.dt_out {
            self.t_end
        } else {
            t
        }
    }

    fn emit(&mut self, t: f64, y: &[f64]) -> ControlFlow<()> {
        let (nq, nv) = (self.model.nq, self.model.nv);
        let (q, v) = (&y[..nq], &y[nq..nq + nv]);
        evaluate_in(
            self.model,
            &mut self.data,
            q,
            v,
            Some(&self.tau),
            self.world,
        );
        let energy = Energy {
            kinetic: kinetic_energy_full(self.model, q, &self.data.qdot),
            potential: potential_energy(self.model, q, &self.world.terrain),
            dissipation: 0.5 * self.data.power.damping,
        };
        let sample = Sample {
            t,
            q,
            v,
            vdot: &self.data.vdot,
            tau: &self.tau,
            wheels: &self.data.wheels,
            energy,
            power: self.data.power,
            input_work: y[nq + nv],
            dissipated: y[nq + nv + 1],
        };
        self.samples += 1;
        self.last_t = t;
        self.user.on_sample(&sample)
    }

    /// Emits every pending grid point at or before `t` (within round-off) from state `y`.
    fn emit_at(&mut self, t: f64, y: &[f64]) -> ControlFlow<()> {
        while !self.done() && self.next_time() <= t + 1e-12 * self.dt_out.max(t.abs()) {
            let s = self.next_time();
            self.next_k += 1;
            if s <= self.last_t && self.samples > 0 {
                continue;
            }
            self.emit(s, y)?;
        }
        ControlFlow::Continue(())
    }
}

impl Observer for Sampler<'_, '_> {
    fn on_step(&mut self, step: &AcceptedStep<'_>) -> ControlFlow<()> {
        let guard = 1e-12 * self.dt_out.max(self.seg_end.abs());
        while !self.done() {
            let s = self.next_time();
            if s > step.t() || s >= self.seg_end - guard {
                break;
            }
            self.next_k += 1;
            let mut buf = std::mem::take(&mut self.buf);
            step.interpolate(s, &mut buf);
            let flow = self.emit(s, &buf);
            self.buf = buf;
            flow?;
        }
        self.user.on_step(step.t_old(), step.t())
    }
}

/// Runs a simulation, sending samples to `observer`. Errors in the inputs are returned as `Err`
/// before anything runs; a failure during the run ends it early and is reported in
/// [`RunSummary::error`] (the samples until then were delivered).
pub fn run(
    model: &Model,
    world: &World,
    mut input: TorqueInput<'_>,
    options: &SimOptions,
    observer: &mut dyn SampleObserver,
) -> Result<RunSummary> {
    let (nq, nv, w) = (model.nq, model.nv, model.n_wheels);
    let t_end = options.t_end;
    if !(t_end.is_finite() && t_end > 0.0) {
        return Err(invalid("t_end", t_end, "must be finite and > 0"));
    }
    let settings = &options.solver;
    settings.validate()?;
    world.check_model(model)?;
    if let TorqueInput::Controller { period, .. } = &input {
        if !(period.is_finite() && *period > 0.0) {
            return Err(invalid("control_period", period, "must be finite and > 0"));
        }
    }
    let mut y = vec![0.0; nq + nv + 2];
    match &options.q0 {
        Some(q0) => {
            check_vec("q0", q0, nq)?;
            y[..nq].copy_from_slice(q0);
        }
        None => y[..nq].copy_from_slice(&crate::equilibrium::equilibrium(
            model,
            &world.terrain,
            0.0,
            0.0,
            0.0,
        )?),
    }
    if let Some(v0) = &options.v0 {
        check_vec("v0", v0, nv)?;
        y[nq..nq + nv].copy_from_slice(v0);
    }
    let mut ode = RobotOde {
        model,
        world,
        tan_peak: world.surface.table_tan_peak(),
        tau: vec![0.0; w],
    };
    let dim = ode.dim();
    match settings.method {
        Method::Rk45 => {
            let config = SolverConfig {
                rtol: settings.rtol,
                atol: Tolerance::Scalar(settings.atol),
                max_steps: settings.max_steps,
                h_max: settings.h_max.unwrap_or(f64::INFINITY),
                ..SolverConfig::default()
            };
            let mut integrator = Dopri5::new(dim, config)?;
            drive(
                &mut integrator,
                &mut ode,
                &mut input,
                &mut y,
                options,
                observer,
            )
        }
        Method::Rk4 => {
            let mut integrator = Rk4::with_max_steps(dim, settings.dt, settings.max_steps)?;
            drive(
                &mut integrator,
                &mut ode,
                &mut input,
                &mut y,
                options,
                observer,
            )
        }
    }
}

fn set_torques(
    input: &mut TorqueInput<'_>,
    t: f64,
    y: &[f64],
    nq: usize,
    nv: usize,
    tau: &mut [f64],
) -> Result<()> {
    match input {
        TorqueInput::Schedule(s) => {
            tau.copy_from_slice(s.at(t));
            Ok(())
        }
        TorqueInput::Controller { controller, .. } => {
            controller
                .torques(t, &y[..nq], &y[nq..nq + nv], tau)
                .map_err(|message| NaxleError::Controller { t, message })?;
            if let Some((index, &value)) = tau.iter().enumerate().find(|(_, x)| !x.is_finite()) {
                return Err(NaxleError::NonFiniteInput {
                    what: format!("controller torques at t = {t}"),
                    index,
                    value,
                });
            }
            Ok(())
        }
    }
}

fn next_break(input: &TorqueInput<'_>, t: f64, t_end: f64) -> f64 {
    let b = match input {
        TorqueInput::Schedule(s) => s.next_breakpoint(t).unwrap_or(f64::INFINITY),
        TorqueInput::Controller { period, .. } => {
            // The tick after t, robust to round-off in t.
            let k = (t / *period + 1e-9).floor() + 1.0;
            k * *period
        }
    };
    if b >= t_end - 1e-12 * t_end {
        t_end
    } else {
        b
    }
}

fn drive<I: Integrator>(
    integrator: &mut I,
    ode: &mut RobotOde<'_>,
    input: &mut TorqueInput<'_>,
    y: &mut [f64],
    options: &SimOptions,
    observer: &mut dyn SampleObserver,
) -> Result<RunSummary> {
    let model = ode.model;
    let (nq, nv) = (model.nq, model.nv);
    let t_end = options.t_end;
    set_torques(input, 0.0, y, nq, nv, &mut ode.tau)?;
    let mut sampler = Sampler {
        model,
        world: ode.world,
        data: Data::new(model),
        buf: vec![0.0; y.len()],
        tau: ode.tau.clone(),
        dt_out: options.solver.dt_out,
        t_end,
        next_k: 0,
        seg_end: 0.0,
        samples: 0,
        last_t: f64::NEG_INFINITY,
        user: observer,
    };
    let initial_energy = {
        let q = &y[..nq];
        let mut data = Data::new(model);
        let terrain = &ode.world.terrain;
        evaluate(model, &mut data, q, &y[nq..nq + nv], None, None, terrain);
        kinetic_energy_full(model, q, &data.qdot) + potential_energy(model, q, terrain)
    };
    let summary =
        |sampler: &Sampler<'_, '_>, integrator: &I, t: f64, error: Option<NaxleError>| RunSummary {
            stats: integrator.stats(),
            t_final: t,
            samples: sampler.samples,
            initial_energy,
            error,
        };
    if sampler.emit_at(0.0, y).is_break() {
        return Ok(summary(
            &sampler,
            integrator,
            0.0,
            Some(SolverError::Interrupted { t: 0.0 }.into()),
        ));
    }
    let mut t = 0.0;
    while t < t_end {
        let t_next = next_break(input, t, t_end);
        sampler.seg_end = t_next;
        sampler.tau.copy_from_slice(&ode.tau);
        if let Err(e) = integrator.integrate(ode, t, t_next, y, &mut sampler) {
            let t_fail = match e {
                SolverError::StepSizeTooSmall { t, .. }
                | SolverError::TooManySteps { t, .. }
                | SolverError::NonFinite { t, .. }
                | SolverError::Interrupted { t } => t,
                SolverError::InvalidConfig { .. } => t,
            };
            // Deliver the last accepted state so that a recording ends where the run did.
            if t_fail > sampler.last_t
                && y.iter().all(|x| x.is_finite())
                && !matches!(e, SolverError::Interrupted { .. })
            {
                let _ = sampler.emit(t_fail, y);
            }
            return Ok(summary(&sampler, integrator, t_fail, Some(e.into())));
        }
        t = t_next;
        if t < t_end {
            if let Err(e) = set_torques(input, t, y, nq, nv, &mut ode.tau) {
                return Ok(summary(&sampler, integrator, t, Some(e)));
            }
            integrator.restart();
        } else if let TorqueInput::Schedule(s) = input {
            ode.tau.copy_from_slice(s.at(t));
        }
        sampler.tau.copy_from_slice(&ode.tau);
        if sampler.emit_at(t, y).is_break() {
            return Ok(summary(
                &sampler,
                integrator,
                t,
                Some(SolverError::Interrupted { t }.into()),
            ));
        }
    }
    Ok(summary(&sampler, integrator, t_end, None))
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
        let per_wheel = || Vec::with_capacity(k * w);
        Trajectory {
            nq: model.nq,
            nv: model.nv,
            n_wheels: w,
            t: Vec::with_capacity(k),
            q: Vec::with_capacity(k * model.nq),
            v: Vec::with_capacity(k * model.nv),
            tau: Vec::with_capacity(k * w),
            wheels: WheelOutputs {
                normal_load: per_wheel(),
                slip_ratio: per_wheel(),
                slip_angle: per_wheel(),
                slip_velocity: per_wheel(),
                force_x: per_wheel(),
                force_y: per_wheel(),
                rolling_moment: per_wheel(),
                rho_dot: per_wheel(),
                eta_dot: per_wheel(),
                upper_compression: per_wheel(),
                lower_compression: per_wheel(),
                terrain_height: per_wheel(),
            },
            kinetic: Vec::with_capacity(k),
            potential: Vec::with_capacity(k),
            input_work: Vec::with_capacity(k),
            dissipated: Vec::with_capacity(k),
        }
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
        let e0 = self.kinetic.first().copied().unwrap_or(0.0)
            + self.potential.first().copied().unwrap_or(0.0);
        (0..self.len())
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
        let (src, dst) = (s.wheels, &mut self.wheels);
        dst.normal_load.extend_from_slice(&src.normal_load);
        dst.slip_ratio.extend_from_slice(&src.slip_ratio);
        dst.slip_angle.extend_from_slice(&src.slip_angle);
        dst.slip_velocity.extend_from_slice(&src.slip_velocity);
        dst.force_x.extend_from_slice(&src.force_x);
        dst.force_y.extend_from_slice(&src.force_y);
        dst.rolling_moment.extend_from_slice(&src.rolling_moment);
        dst.rho_dot.extend_from_slice(&src.rho_dot);
        dst.eta_dot.extend_from_slice(&src.eta_dot);
        dst.upper_compression
            .extend_from_slice(&src.upper_compression);
        dst.lower_compression
            .extend_from_slice(&src.lower_compression);
        dst.terrain_height.extend_from_slice(&src.terrain_height);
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
}

/// Runs a simulation into memory. See [`run`].
pub fn simulate(
    model: &Model,
    world: &World,
    input: TorqueInput<'_>,
    options: &SimOptions,
) -> Result<SimOutput> {
    let mut trajectory = Trajectory::with_capacity(model, options.expected_samples());
    let summary = run(model, world, input, options, &mut trajectory)?;
    Ok(SimOutput {
        trajectory,
        summary,
    })
}
