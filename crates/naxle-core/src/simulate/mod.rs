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

mod drive;
mod figures;
mod input;
mod output;
mod step;

use std::ops::ControlFlow;

pub use drive::{
    Drive, DriveConfig, DriveController, TwistConfig, TwistController, WheelSpeedPi,
    WheelSpeedPiConfig,
};
pub use figures::Figures;
pub use input::{Controller, SetpointSchedule, TorqueInput, TorqueSchedule};
pub use output::{Sample, SampleObserver, SimOutput, StopFlag, Tee, Trajectory};
pub use step::{Sim, SimBatch, SimEnergy};
// The schema types of the torque and solver tables live in `config`; re-exported here for the
// paths used before the split.
pub use crate::config::{Method, SolverSettings, TorqueConfig, TorqueTable, TORQUE_PRESETS};

use input::{next_break, set_torques};

use crate::dynamics::{evaluate, evaluate_in, evaluate_rhs, Data};
use crate::energy::{kinetic_energy_full, potential_energy, Energy};
use crate::error::{check_vec, invalid, NaxleError, Result};
use crate::integrate::{AcceptedStep, Integrator, Observer, OdeSystem, SolverError, Stats};
use crate::jacobian::{jacobian_into, JacobianWork};
use crate::model::Model;
use crate::terrain::World;

/// The most output samples one run may have: `t_end / solver.dt_out + 2` (the grid
/// `0, dt_out, 2 dt_out, …` up to `t_end`, plus `t_end` itself, plus one for round-off) must not
/// exceed it. [`run`] (and so [`simulate`], a sweep, `naxle run`) refuses a longer grid with
/// [`NaxleError::InvalidParameter`] before anything runs, instead of filling memory or a disk for
/// hours: 10⁸ samples are 27.8 hours of simulated time at the default 1 ms output period.
pub const MAX_SAMPLES: u64 = 100_000_000;

/// Checks the size of the output grid of a run against [`MAX_SAMPLES`]; `t_end` and `dt_out` are
/// finite and > 0 (checked before).
pub(crate) fn check_sample_count(t_end: f64, dt_out: f64) -> Result<()> {
    let count = t_end / dt_out + 2.0;
    if count.is_finite() && count <= MAX_SAMPLES as f64 {
        return Ok(());
    }
    let count_text = if count.is_finite() {
        format!("{count:.0}")
    } else {
        "infinitely many".to_string()
    };
    Err(invalid(
        "solver.dt_out",
        format!("{dt_out:?}"),
        format!(
            "with `t_end` = {t_end:?} the run would have t_end / dt_out + 2 = {count_text} \
             output samples, more than the limit of {MAX_SAMPLES} (MAX_SAMPLES) for one run; \
             raise `solver.dt_out` or lower `t_end`"
        ),
    ))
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
    /// A stop request from another thread (Ctrl-C, a cancelled job): checked after every
    /// accepted step; once set, the run ends with [`SolverError::Interrupted`] in
    /// [`RunSummary::error`], the samples until then delivered. `None`: nothing stops the run.
    pub stop: Option<StopFlag>,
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
            stop: None,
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

/// A solver error with the failing state component named (`theta_m_3` rather than component 21;
/// `y = (q, v, W_in, W_diss)`, [`Model::state_name`]).
pub(crate) fn named(e: SolverError, model: &Model) -> SolverError {
    match e {
        SolverError::NonFinite { t, index, name: _ } => SolverError::NonFinite {
            t,
            index,
            name: model.state_name(index),
        },
        other => other,
    }
}

/// The ODE of the robot, `y = (q, v, W_in, W_diss)` with the torques held: the right-hand side
/// [`run`] and [`Sim::step`] integrate (no per-wheel outputs, no sampling). Public so that the
/// bare integration work of a step can be measured on its own (`benches/benches/step.rs`): an
/// [`Integrator`] from [`SolverSettings::integrator`] over `[t, t + dt]` on it is what
/// [`Sim::step`] does inside.
pub struct RobotOde<'a> {
    model: &'a Model,
    world: &'a World,
    tau: Vec<f64>,
    /// Scratch for the delivered torques (size `W`).
    delivered: Vec<f64>,
    /// Workspace of the analytic Jacobian.
    jac_work: JacobianWork,
}

impl<'a> RobotOde<'a> {
    /// The ODE of `model` in `world` with the commanded torques `tau` (size `W`) held.
    ///
    /// # Errors
    /// [`NaxleError::DimensionMismatch`] / [`NaxleError::NonFiniteInput`] naming `tau`;
    /// [`NaxleError::InvalidParameter`] when `world` does not suit the model.
    pub fn new(model: &'a Model, world: &'a World, tau: &[f64]) -> Result<RobotOde<'a>> {
        check_vec("tau", tau, model.n_wheels)?;
        world.check_model(model)?;
        Ok(RobotOde {
            model,
            world,
            tau: tau.to_vec(),
            delivered: vec![0.0; model.n_wheels],
            jac_work: JacobianWork::new(model),
        })
    }
}

impl OdeSystem for RobotOde<'_> {
    fn dim(&self) -> usize {
        self.model.nq + self.model.nv + 2
    }

    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) {
        robot_rhs(
            self.model,
            self.world,
            &self.tau,
            &mut self.delivered,
            y,
            dy,
        );
    }

    fn enters_rhs(&self, j: usize) -> bool {
        enters_rhs(self.model, j)
    }

    fn n_switches(&self) -> usize {
        n_switches(self.model)
    }

    fn switches(&mut self, _t: f64, y: &[f64], g: &mut [f64]) {
        robot_switches(self.model, self.world, y, g);
    }

    fn jacobian_blocks(&self) -> Option<Vec<Vec<usize>>> {
        Some(jacobian_blocks(self.model))
    }

    fn is_autonomous(&self) -> bool {
        true
    }

    fn jacobian(&mut self, _t: f64, y: &[f64], jac: &mut [f64]) -> Option<bool> {
        Some(robot_jacobian(
            self.model,
            self.world,
            &self.tau,
            &mut self.jac_work,
            y,
            jac,
        ))
    }
}

/// The analytic Jacobian of [`robot_rhs`] over `y = (q, v, W_in, W_diss)` (row-major, `dim ×
/// dim`), the commanded torques `tau` held: the one definition for the driver and [`Sim`].
pub(crate) fn robot_jacobian(
    model: &Model,
    world: &World,
    tau: &[f64],
    work: &mut JacobianWork,
    y: &[f64],
    jac: &mut [f64],
) -> bool {
    let (nq, nv) = (model.nq, model.nv);
    jacobian_into(
        model,
        world,
        &y[..nq],
        &y[nq..nq + nv],
        tau,
        work,
        jac,
        None,
        true,
    )
}

/// The wheels' blocks of the Jacobian of [`robot_rhs`] over `y = (q, v, W_in, W_diss)`
/// ([`OdeSystem::jacobian_blocks`]): wheel `j`'s coordinates and rates (`h_j, θw_j, θm_j, η_j,
/// ρ_j` and their rates in `v`) couple only to themselves and to the body's (MODEL.md §7), so
/// the implicit methods solve block by block.
pub(crate) fn jacobian_blocks(model: &Model) -> Vec<Vec<usize>> {
    let (ql, vl, nq) = (model.q_layout, model.v_layout, model.nq);
    (0..model.n_wheels)
        .map(|j| {
            let mut b = vec![
                ql.height + j,
                ql.spin + j,
                ql.motor + j,
                ql.eta + j,
                ql.rho + j,
                nq + vl.spin + j,
                nq + vl.motor + j,
            ];
            b.extend(vl.height.map(|o| nq + o + j));
            b
        })
        .collect()
}

/// Number of switching functions of [`robot_switches`] ([`OdeSystem::n_switches`]).
pub(crate) fn n_switches(model: &Model) -> usize {
    crate::dynamics::SWITCHES_PER_WHEEL * model.n_wheels
}

/// The switching functions of [`robot_rhs`] at `y = (q, v, W_in, W_diss)` into `g` (size
/// [`n_switches`]), for kink events ([`OdeSystem::switches`]): the traction table's saturations,
/// the slip ratio's `max`, `N = 0` and the dead zone's edges of every wheel
/// (`dynamics::kink_switches`). Allocates nothing.
pub(crate) fn robot_switches(model: &Model, world: &World, y: &[f64], g: &mut [f64]) {
    let (nq, nv) = (model.nq, model.nv);
    crate::dynamics::kink_switches(model, &y[..nq], &y[nq..nq + nv], world, g);
}

/// Whether component `j` of `y = (q, v, W_in, W_diss)` enters the right-hand side: all but the
/// travels `η_j, ρ_j` (integrated constraint coordinates nothing depends on) and the two energy
/// integrals. The implicit method skips their Jacobian columns.
pub(crate) fn enters_rhs(model: &Model, j: usize) -> bool {
    let (l, w) = (&model.q_layout, model.n_wheels);
    let travel = |first: usize| (first..first + w).contains(&j);
    !(travel(l.eta) || travel(l.rho) || j >= model.nq + model.nv)
}

/// The right-hand side of the simulation state `y = (q, v, W_in, W_diss)` with the commanded
/// torques `tau` held: `(q', v', P_in, P_diss)`. The one definition, used by the driver ([`run`])
/// and by the stepping simulator ([`Sim`]). The motors deliver [`Model::delivered_torques`]
/// (computed into `delivered`, size `W`; the commanded torques themselves without
/// `motor.limits` or `motor.dc`, whose inputs are voltages), and `P_in = Σ τ_delivered θm'`. The integrator needs only q', v' and the
/// power terms: no per-wheel outputs are computed.
pub(crate) fn robot_rhs(
    model: &Model,
    world: &World,
    tau: &[f64],
    delivered: &mut [f64],
    y: &[f64],
    dy: &mut [f64],
) {
    let (nq, nv) = (model.nq, model.nv);
    let (q, v) = (&y[..nq], &y[nq..nq + nv]);
    let (qdot, rest) = dy.split_at_mut(nq);
    let (vdot, energy) = rest.split_at_mut(nv);
    let tau = if model.has_motor_model() {
        model.delivered_torques(tau, v, delivered);
        &*delivered
    } else {
        tau
    };
    let (_, p) = evaluate_rhs(model, qdot, vdot, q, v, tau, world);
    energy[0] = p.input;
    energy[1] = p.damping - p.traction - p.rolling;
}

/// Evaluates everything a [`Sample`] reports at `(q, v, τ)` into `data` (`v'`, `q'`, the
/// per-wheel outputs, the power terms) and returns the energies: the one definition of a
/// sample's content, used by the driver and by [`replay`]. `tau` is the commanded torque;
/// the delivered one ([`Model::delivered_torques`], what a sample records) is left in
/// `data.tau_delivered`. [`replay`] passes recorded (delivered) torques with `limit = false`.
pub(crate) fn evaluate_sample(
    model: &Model,
    world: &World,
    data: &mut Data,
    q: &[f64],
    v: &[f64],
    tau: &[f64],
    limit: bool,
) -> Energy {
    let mut delivered = std::mem::take(&mut data.tau_delivered);
    if limit {
        model.delivered_torques(tau, v, &mut delivered);
    } else {
        delivered.copy_from_slice(tau);
    }
    evaluate_in(model, data, q, v, Some(&delivered), world);
    data.tau_delivered = delivered;
    Energy {
        kinetic: kinetic_energy_full(model, q, &data.qdot),
        potential: potential_energy(model, q, &world.terrain),
        dissipation: 0.5 * data.power.damping,
    }
}

/// Sends the samples of a finished `trajectory` of `model` in `world` to `observer`, as the run
/// sent them: the quantities a [`Trajectory`] does not store (`v'`, the power terms) are
/// recomputed from each sample's `(q, v, τ)`, the per-wheel outputs and energies too, so that
/// an observer (an MCAP recorder, say) sees the same samples as it would have seen live.
///
/// # Errors
/// [`NaxleError::DimensionMismatch`] when the trajectory was not made for `model` or its arrays
/// have inconsistent lengths; [`NaxleError::InvalidParameter`] when `world` does not suit the
/// model. `Ok(false)` when the observer stopped the replay early.
pub fn replay(
    model: &Model,
    world: &World,
    trajectory: &Trajectory,
    observer: &mut dyn SampleObserver,
) -> Result<bool> {
    trajectory.check(model)?;
    world.check_model(model)?;
    let (nq, nv, w) = (model.nq, model.nv, model.n_wheels);
    let mut data = Data::new(model);
    for k in 0..trajectory.len() {
        let (q, v) = (trajectory.q_at(k), trajectory.v_at(k));
        let tau = &trajectory.tau[k * w..(k + 1) * w];
        let energy = evaluate_sample(model, world, &mut data, q, v, tau, false);
        let sample = Sample {
            t: trajectory.t[k],
            q,
            v,
            vdot: &data.vdot,
            tau,
            wheels: &data.wheels,
            energy,
            power: data.power,
            input_work: trajectory.input_work[k],
            dissipated: trajectory.dissipated[k],
        };
        debug_assert!(q.len() == nq && v.len() == nv);
        if observer.on_sample(&sample).is_break() {
            return Ok(false);
        }
    }
    Ok(true)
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
    stop: Option<&'a StopFlag>,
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
        let energy = evaluate_sample(
            self.model,
            self.world,
            &mut self.data,
            q,
            v,
            &self.tau,
            true,
        );
        let sample = Sample {
            t,
            q,
            v,
            vdot: &self.data.vdot,
            tau: &self.data.tau_delivered,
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
        if self.stop.is_some_and(StopFlag::is_set) {
            return ControlFlow::Break(());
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
    check_sample_count(t_end, settings.dt_out)?;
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
        tau: vec![0.0; w],
        delivered: vec![0.0; w],
        jac_work: JacobianWork::new(model),
    };
    let mut integrator = settings.integrator(ode.dim())?;
    integrate_segments(
        &mut integrator,
        &mut ode,
        &mut input,
        &mut y,
        options,
        observer,
    )
}

/// The loop of [`run`]: integrates from breakpoint to breakpoint of the input (schedule
/// entries, control ticks), restarting the integrator at each, and samples on the way.
fn integrate_segments<I: Integrator>(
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
        stop: options.stop.as_ref(),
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
            let e = named(e, model);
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
        sensors: None,
    })
}

/// Runs a simulation into memory with the sensors of `sensors` observing every sample (see
/// [`run`]): the output's [`SimOutput::sensors`] holds their logs. The suite is reset first (its
/// noise streams go on; [`SensorSuite::reseed`](crate::SensorSuite::reseed) restarts them) and
/// keeps every measurement.
///
/// # Errors
/// Those of [`run`]; [`NaxleError::InvalidParameter`] naming `sensor[i].rate` when a sensor's
/// period is not an integer multiple of `solver.dt_out`
/// ([`SensorSuite::check_grid`](crate::SensorSuite::check_grid)).
pub fn simulate_with_sensors(
    model: &Model,
    world: &World,
    input: TorqueInput<'_>,
    options: &SimOptions,
    mut sensors: crate::sensors::SensorSuite,
) -> Result<SimOutput> {
    sensors.check_grid(options.solver.dt_out, "solver.dt_out")?;
    sensors.reset();
    sensors.set_history(true);
    sensors.reserve(options.t_end);
    let mut trajectory = Trajectory::with_capacity(model, options.expected_samples());
    let summary = run(
        model,
        world,
        input,
        options,
        &mut Tee(&mut trajectory, &mut sensors),
    )?;
    Ok(SimOutput {
        trajectory,
        summary,
        sensors: Some(sensors.into_logs()),
    })
}
