//! The stepping simulator: [`Sim`] advances one robot by a fixed period `dt` per call with the
//! torques held, for control loops (MPC, reinforcement learning); [`SimBatch`] steps `n`
//! independent robots in parallel.
//!
//! The state integrated is the driver's `y = (q, v, W_in, W_diss)` (see [`crate::simulate`]).
//! Every [`Sim::step`] is one segment of a run: the integrator restarts at each step boundary
//! (the torques change there), integrates adaptively (RK45) or with its fixed step (RK4) inside,
//! and ends exactly at `t + dt`. Stepping `N` times with torques `τ_k` gives the same numbers as
//! [`crate::simulate`] with the schedule `(k dt, τ_k)`, whose breakpoints are the step
//! boundaries (tested to 1e-12).
//!
//! # The state `x = (q, v)` of [`Sim::transition_jacobians`]
//!
//! `x` is the configuration `q` (size `nq`, layout [`crate::QLayout`], docs/model.md §2)
//! followed by the independent velocity `v` (size `nv`, layout [`crate::VLayout`]). `q` holds the
//! body pose `(x, y, z, φ, θ, ψ)`, the lateral and longitudinal travels `η_j` (from
//! `QLayout::eta`) and `ρ_j` (from `QLayout::rho`), the wheel and motor angles and the particle
//! heights. The travels `η_j, ρ_j` are *integrated constraint coordinates*: their rates are not
//! independent velocities but follow from `v` through the nonholonomic constraints (`q' = S(q)
//! v`), and nothing in the dynamics depends on their values, so their columns of `A_d` are the
//! unit vectors `e_i` (each travel carries over; nothing else depends on it), while their rows
//! are not trivial. For the rigid variant `z, φ, θ, h_j` stay at their held values (rows
//! and columns of an identity). The energy integrals `W_in, W_diss` are not part of `x`.

use std::sync::Arc;

use nalgebra::DMatrix;

use super::evaluate_sample;
use crate::config::solver::MethodIntegrator;
use crate::dynamics::Data;
use crate::error::{check_vec, invalid, NaxleError, Result};
use crate::integrate::{Integrator, OdeSystem, Stats};
use crate::jacobian::JacobianWork;
use crate::model::Model;
use crate::outputs::WheelOutputs;
use crate::sensors::SensorSuite;
use crate::terrain::World;
use crate::SolverSettings;

/// The energies of a [`Sim`]'s current state.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SimEnergy {
    /// Kinetic energy `T` [J].
    pub kinetic: f64,
    /// Potential energy `U` [J].
    pub potential: f64,
    /// Motor input work since the last reset, `W_in = ∫ Σ τ_j θm'_j dt` [J].
    pub input_work: f64,
    /// Energy dissipated since the last reset, `W_diss` [J]; `T + U − (T₀ + U₀) = W_in − W_diss`
    /// to the solver's tolerance.
    pub dissipated: f64,
}

/// The robot ODE with borrowed torques (the driver's right-hand side, without owning `τ`).
struct StepOde<'a> {
    model: &'a Model,
    world: &'a World,
    tau: &'a [f64],
    delivered: &'a mut [f64],
    jac_work: &'a mut JacobianWork,
}

impl OdeSystem for StepOde<'_> {
    fn dim(&self) -> usize {
        self.model.nq + self.model.nv + 2
    }

    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) {
        super::robot_rhs(self.model, self.world, self.tau, self.delivered, y, dy);
    }

    fn enters_rhs(&self, j: usize) -> bool {
        super::enters_rhs(self.model, j)
    }

    fn n_switches(&self) -> usize {
        super::n_switches(self.model)
    }

    fn switches(&mut self, _t: f64, y: &[f64], g: &mut [f64]) {
        super::robot_switches(self.model, self.world, y, g);
    }

    fn jacobian_blocks(&self) -> Option<Vec<Vec<usize>>> {
        Some(super::jacobian_blocks(self.model))
    }

    fn is_autonomous(&self) -> bool {
        true
    }

    fn jacobian(&mut self, _t: f64, y: &[f64], jac: &mut [f64]) -> Option<bool> {
        Some(super::robot_jacobian(
            self.model,
            self.world,
            self.tau,
            self.jac_work,
            y,
            jac,
        ))
    }
}

/// A stepping simulator of one robot: `reset`, then `step(τ)` advances exactly `dt` with `τ`
/// held.
///
/// The step budget `max_steps` of the solver settings applies to each [`Sim::step`] (the
/// integrator's counters restart at each step; [`Sim::stats`] adds them up since the last
/// reset). After construction, [`Sim::step`] allocates nothing.
///
/// ```
/// use naxle_core::{Model, Sim, SolverSettings, Surface, World};
/// let model = Model::preset("paper").unwrap();
/// let world = World::flat(Surface::preset("loose_gravel").unwrap());
/// let mut sim = Sim::new(model, world, SolverSettings::default(), 0.01).unwrap();
/// for _ in 0..10 {
///     sim.step(&[1.0, 1.5, 1.0, 1.5]).unwrap();
/// }
/// assert!((sim.t() - 0.1).abs() < 1e-15 && sim.q()[0] > 0.0);
/// let (a, b) = sim.transition_jacobians(&[1.0; 4]).unwrap();
/// assert_eq!((a.nrows(), b.ncols()), (sim.q().len() + sim.v().len(), 4));
/// ```
#[derive(Clone, Debug)]
pub struct Sim {
    model: Arc<Model>,
    world: Arc<World>,
    solver: SolverSettings,
    dt: f64,
    integrator: MethodIntegrator,
    /// `(q, v, W_in, W_diss)`.
    y: Vec<f64>,
    /// The state at the start of the current step (restored when a step fails).
    y_start: Vec<f64>,
    /// The torques of the last step (zero after a reset).
    tau: Vec<f64>,
    /// Scratch for the delivered torques of the right-hand side (size `W`).
    delivered: Vec<f64>,
    /// Workspace of the analytic Jacobian (the implicit methods).
    jac_work: JacobianWork,
    /// Steps taken since the last reset: `t = k dt`.
    k: u64,
    data: Data,
    energy0: f64,
    kinetic: f64,
    potential: f64,
    stats: Stats,
    /// The sensors observing the state after every reset and step (keeping the latest
    /// measurement of each).
    sensors: Option<Box<SensorSuite>>,
}

impl Sim {
    /// A simulator of `model` in `world` stepping by `dt` [s] with `solver` (its `dt_out` is not
    /// used; with RK4 its `dt` is the integrator's step inside each period), reset to the default
    /// state ([`Sim::reset`] with `None, None`).
    ///
    /// # Errors
    /// [`NaxleError::InvalidParameter`] naming `dt` (not finite and > 0) or the solver field;
    /// the errors of [`World::check_model`] and of the equilibrium.
    pub fn new(
        model: impl Into<Arc<Model>>,
        world: impl Into<Arc<World>>,
        solver: SolverSettings,
        dt: f64,
    ) -> Result<Sim> {
        let (model, world) = (model.into(), world.into());
        if !(dt.is_finite() && dt > 0.0) {
            return Err(invalid("dt", dt, "must be finite and > 0"));
        }
        solver.validate()?;
        world.check_model(&model)?;
        let dim = model.nq + model.nv + 2;
        let integrator = solver.integrator(dim)?;
        let mut sim = Sim {
            data: Data::new(&model),
            tau: vec![0.0; model.n_wheels],
            delivered: vec![0.0; model.n_wheels],
            jac_work: JacobianWork::new(&model),
            y: vec![0.0; dim],
            y_start: vec![0.0; dim],
            model,
            world,
            solver,
            dt,
            integrator,
            k: 0,
            energy0: 0.0,
            kinetic: 0.0,
            potential: 0.0,
            stats: Stats::default(),
            sensors: None,
        };
        sim.reset(None, None)?;
        Ok(sim)
    }

    /// Resets to `t = 0` at `q0` (size `nq`; default: the static equilibrium at the origin on the
    /// world's terrain) and `v0` (size `nv`; default zero); the torques, energy integrals and
    /// statistics restart at zero, the integrator anew (its first step chosen as in a new run).
    /// The sensors, if any, are reset ([`SensorSuite::reset`]: their noise streams go on; see
    /// [`Sim::reseed`]) and measure the new state.
    ///
    /// # Errors
    /// [`NaxleError::DimensionMismatch`] / [`NaxleError::NonFiniteInput`] naming `q0` or `v0`,
    /// an equilibrium failure; the simulator is unchanged then.
    pub fn reset(&mut self, q0: Option<&[f64]>, v0: Option<&[f64]>) -> Result<()> {
        let (nq, nv) = (self.model.nq, self.model.nv);
        if let Some(q0) = q0 {
            check_vec("q0", q0, nq)?;
        }
        if let Some(v0) = v0 {
            check_vec("v0", v0, nv)?;
        }
        match q0 {
            Some(q0) => self.y[..nq].copy_from_slice(q0),
            None => {
                let q = crate::equilibrium::equilibrium(
                    &self.model,
                    &self.world.terrain,
                    0.0,
                    0.0,
                    0.0,
                )?;
                self.y[..nq].copy_from_slice(&q);
            }
        }
        match v0 {
            Some(v0) => self.y[nq..nq + nv].copy_from_slice(v0),
            None => self.y[nq..nq + nv].fill(0.0),
        }
        self.y[nq + nv..].fill(0.0);
        self.tau.fill(0.0);
        self.k = 0;
        self.stats = Stats::default();
        self.integrator = self.solver.integrator(self.y.len())?;
        self.evaluate_current();
        self.energy0 = self.kinetic + self.potential;
        if let Some(sensors) = &mut self.sensors {
            sensors.reset();
        }
        self.observe();
        Ok(())
    }

    /// The simulator with `sensors` observing the current state and the state after every
    /// reset and step, each keeping its latest measurement ([`Sim::sensors`]); measurements
    /// fall on the step grid `k dt`. The suite is reset first (its noise streams go on).
    ///
    /// # Errors
    /// [`NaxleError::InvalidParameter`] naming `sensor[i].rate` when a sensor's period is not an
    /// integer multiple of `dt` ([`SensorSuite::check_grid`]).
    pub fn with_sensors(mut self, sensors: SensorSuite) -> Result<Sim> {
        self.set_sensors(Some(sensors))?;
        Ok(self)
    }

    /// Sets (or, with `None`, removes) the sensors, as [`Sim::with_sensors`]: the current state
    /// is measured at once.
    ///
    /// # Errors
    /// Those of [`Sim::with_sensors`]; the simulator is unchanged then.
    pub fn set_sensors(&mut self, sensors: Option<SensorSuite>) -> Result<()> {
        match sensors {
            None => self.sensors = None,
            Some(mut suite) => {
                suite.check_grid(self.dt, "dt")?;
                suite.set_history(false);
                suite.reset();
                self.sensors = Some(Box::new(suite));
                self.observe();
            }
        }
        Ok(())
    }

    /// Restarts the sensors' noise streams from `seed` ([`SensorSuite::reseed`]; nothing
    /// without sensors). Call it before [`Sim::reset`] (Gymnasium's `reset(seed=…)`): the reset
    /// then measures the initial state with the new streams.
    pub fn reseed(&mut self, seed: u64) {
        if let Some(sensors) = &mut self.sensors {
            sensors.reseed(seed);
        }
    }

    /// The sensors (their logs hold the latest measurement of each), if any.
    pub fn sensors(&self) -> Option<&SensorSuite> {
        self.sensors.as_deref()
    }

    /// Lets the sensors measure the current state (evaluated by `evaluate_current`).
    fn observe(&mut self) {
        let Some(sensors) = &mut self.sensors else {
            return;
        };
        let (nq, nv) = (self.model.nq, self.model.nv);
        let sample = super::Sample {
            t: self.k as f64 * self.dt,
            q: &self.y[..nq],
            v: &self.y[nq..nq + nv],
            vdot: &self.data.vdot,
            tau: &self.data.tau_delivered,
            wheels: &self.data.wheels,
            energy: crate::energy::Energy {
                kinetic: self.kinetic,
                potential: self.potential,
                dissipation: 0.5 * self.data.power.damping,
            },
            power: self.data.power,
            input_work: self.y[nq + nv],
            dissipated: self.y[nq + nv + 1],
        };
        sensors.observe(&sample);
    }

    /// Per-wheel outputs and energies at the current state with the current torques.
    fn evaluate_current(&mut self) {
        let (nq, nv) = (self.model.nq, self.model.nv);
        let e = evaluate_sample(
            &self.model,
            &self.world,
            &mut self.data,
            &self.y[..nq],
            &self.y[nq..nq + nv],
            &self.tau,
            true,
        );
        self.kinetic = e.kinetic;
        self.potential = e.potential;
    }

    /// Advances the state by exactly `dt` with the torques `tau` (size `W`) held.
    ///
    /// The integrator restarts at the step's start (the torques may have changed) and
    /// integrates to `t + dt`. Allocates nothing.
    ///
    /// # Errors
    /// [`NaxleError::DimensionMismatch`] / [`NaxleError::NonFiniteInput`] naming `tau` (nothing
    /// changes then); [`NaxleError::Solver`] when the integration fails: the state, `t` and the
    /// energies are then those at the start of the failed step (the last completed step), so
    /// the caller may retry (another `τ`) or reset.
    pub fn step(&mut self, tau: &[f64]) -> Result<()> {
        check_vec("tau", tau, self.model.n_wheels)?;
        self.tau.copy_from_slice(tau);
        self.y_start.copy_from_slice(&self.y);
        let t0 = self.t();
        let t1 = (self.k + 1) as f64 * self.dt;
        let mut ode = StepOde {
            model: &self.model,
            world: &self.world,
            tau: &self.tau,
            delivered: &mut self.delivered,
            jac_work: &mut self.jac_work,
        };
        self.integrator.restart();
        let result = self
            .integrator
            .integrate(&mut ode, t0, t1, &mut self.y, &mut ());
        let s = self.integrator.stats();
        self.stats.rhs_evaluations += s.rhs_evaluations;
        self.stats.accepted_steps += s.accepted_steps;
        self.stats.rejected_steps += s.rejected_steps;
        self.integrator.reset_stats();
        match result {
            Ok(()) => {
                self.k += 1;
                self.evaluate_current();
                self.observe();
                Ok(())
            }
            Err(e) => {
                self.y.copy_from_slice(&self.y_start);
                // The step-size proposal of the failed attempt is of no use to a retry.
                self.integrator.restart();
                Err(NaxleError::Solver(super::named(e, &self.model)))
            }
        }
    }

    /// Simulated time [s]: `k dt` after `k` completed steps since the last reset.
    pub fn t(&self) -> f64 {
        self.k as f64 * self.dt
    }

    /// Number of completed steps since the last reset.
    pub fn steps(&self) -> u64 {
        self.k
    }

    /// The step period [s].
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// The configuration `q` (size `nq`).
    pub fn q(&self) -> &[f64] {
        &self.y[..self.model.nq]
    }

    /// The independent velocity `v` (size `nv`).
    pub fn v(&self) -> &[f64] {
        let nq = self.model.nq;
        &self.y[nq..nq + self.model.nv]
    }

    /// The torques of the last step (zero after a reset).
    pub fn tau(&self) -> &[f64] {
        &self.tau
    }

    /// The per-wheel outputs at the current state with the torques of the last step (zero after
    /// a reset).
    pub fn wheels(&self) -> &WheelOutputs {
        &self.data.wheels
    }

    /// The energies at the current state and the energy integrals since the last reset.
    pub fn energy(&self) -> SimEnergy {
        let n = self.model.nq + self.model.nv;
        SimEnergy {
            kinetic: self.kinetic,
            potential: self.potential,
            input_work: self.y[n],
            dissipated: self.y[n + 1],
        }
    }

    /// `T + U` at the last reset [J].
    pub fn initial_energy(&self) -> f64 {
        self.energy0
    }

    /// Solver statistics summed over the steps since the last reset (failed steps included).
    pub fn stats(&self) -> Stats {
        self.stats
    }

    /// The model.
    pub fn model(&self) -> &Arc<Model> {
        &self.model
    }

    /// The world (surface and terrain).
    pub fn world(&self) -> &Arc<World> {
        &self.world
    }

    /// The solver settings.
    pub fn solver(&self) -> &SolverSettings {
        &self.solver
    }

    /// Sets the state to `(q, v)` (sizes `nq`, `nv`) without touching `t`, the torques, the
    /// energy integrals or the integrator's step-size proposal (unlike [`Sim::reset`]); the
    /// per-wheel outputs and energies are evaluated anew.
    ///
    /// # Errors
    /// [`NaxleError::DimensionMismatch`] / [`NaxleError::NonFiniteInput`] naming `q` or `v`.
    pub fn set_state(&mut self, q: &[f64], v: &[f64]) -> Result<()> {
        let (nq, nv) = (self.model.nq, self.model.nv);
        check_vec("q", q, nq)?;
        check_vec("v", v, nv)?;
        self.y[..nq].copy_from_slice(q);
        self.y[nq..nq + nv].copy_from_slice(v);
        self.evaluate_current();
        Ok(())
    }

    /// Sets `x = (q, v)` (size `nq + nv`) as [`Sim::set_state`], unchecked and without evaluating.
    fn set_x(&mut self, x: &[f64]) {
        let n = self.model.nq + self.model.nv;
        self.y[..n].copy_from_slice(&x[..n]);
    }

    /// The discrete Jacobians `(A_d, B_d)` of one step at the current state with torques `tau`:
    /// `x⁺ = Φ(x, τ)` with `x = (q, v)` (size `nq + nv`, see the module documentation), `A_d =
    /// ∂Φ/∂x` (`(nq+nv) × (nq+nv)`), `B_d = ∂Φ/∂τ` (`(nq+nv) × W`). The simulator is unchanged.
    ///
    /// Central finite differences of the step map, each column from two steps of a copy of this
    /// simulator (same `t`, same integrator state) at `x ± h_i e_i`, with the scaled step
    /// `h_i = ε^(1/3) max(1, |x_i|)` (`ε` the machine epsilon, `h ≈ 6e-6`). The truncation error
    /// is `O(h²)` times the third derivative of `Φ`, the round-off `O(ε/h)` times `|Φ|`: about
    /// 1e-10 relative for a smooth step map. With RK45 the step map includes the adaptive step
    /// selection, which varies with `x`; the differences then carry an extra error of the order
    /// of the local error estimate over `h` (keep `rtol` ≤ 1e-8 for Jacobians accurate to about
    /// 1e-6, or use RK4, whose step map is smooth). Costs `2 (nq + nv + W)` steps.
    ///
    /// # Errors
    /// `tau` of the wrong size or non-finite (naming `tau`); a solver failure of a perturbed
    /// step.
    pub fn transition_jacobians(&self, tau: &[f64]) -> Result<(DMatrix<f64>, DMatrix<f64>)> {
        let (nq, nv, w) = (self.model.nq, self.model.nv, self.model.n_wheels);
        check_vec("tau", tau, w)?;
        let n = nq + nv;
        let x0: Vec<f64> = self.y[..n].to_vec();
        let h_rel = f64::EPSILON.cbrt();
        let mut a = DMatrix::zeros(n, n);
        let mut b = DMatrix::zeros(n, w);
        let mut work = self.clone();
        // The perturbed steps are no measurements.
        work.sensors = None;
        let mut x = x0.clone();
        let mut tau_p = tau.to_vec();
        let mut plus = vec![0.0; n];
        let run = |work: &mut Sim, x: &[f64], tau: &[f64], out: &mut [f64]| -> Result<()> {
            work.clone_from_state(self);
            work.set_x(x);
            work.step(tau)?;
            out.copy_from_slice(&work.y[..n]);
            Ok(())
        };
        let mut minus = vec![0.0; n];
        for i in 0..n {
            let h = h_rel * x0[i].abs().max(1.0);
            x[i] = x0[i] + h;
            let hp = x[i] - x0[i];
            run(&mut work, &x, tau, &mut plus)?;
            x[i] = x0[i] - h;
            let hm = x0[i] - x[i];
            run(&mut work, &x, tau, &mut minus)?;
            x[i] = x0[i];
            for r in 0..n {
                a[(r, i)] = (plus[r] - minus[r]) / (hp + hm);
            }
        }
        for j in 0..w {
            let h = h_rel * tau[j].abs().max(1.0);
            tau_p[j] = tau[j] + h;
            let hp = tau_p[j] - tau[j];
            run(&mut work, &x0, &tau_p, &mut plus)?;
            tau_p[j] = tau[j] - h;
            let hm = tau[j] - tau_p[j];
            run(&mut work, &x0, &tau_p, &mut minus)?;
            tau_p[j] = tau[j];
            for r in 0..n {
                b[(r, j)] = (plus[r] - minus[r]) / (hp + hm);
            }
        }
        Ok((a, b))
    }

    /// Copies the mutable state of `other` (same model and settings) into `self` without
    /// allocating.
    fn clone_from_state(&mut self, other: &Sim) {
        self.y.copy_from_slice(&other.y);
        self.tau.copy_from_slice(&other.tau);
        self.k = other.k;
        self.integrator.clone_from(&other.integrator);
        self.stats = other.stats;
    }
}

/// `n` independent [`Sim`]s stepped together, in parallel on `threads` threads.
///
/// A robot whose step fails is marked with its error ([`SimBatch::error`]) and skipped by later
/// steps until the next [`SimBatch::reset`]; the others go on. The state of a failed robot stays
/// at its last completed step.
#[derive(Clone, Debug)]
pub struct SimBatch {
    sims: Vec<Sim>,
    errors: Vec<Option<NaxleError>>,
    nq: usize,
    nv: usize,
    w: usize,
}

impl SimBatch {
    /// A batch of the given simulators; they must all have the same `nq`, `nv` and `W`
    /// (one model shared, or one per robot with the same number of axles and suspension kind).
    ///
    /// # Errors
    /// [`NaxleError::InvalidParameter`] naming `sims` for an empty list or different sizes.
    pub fn new(sims: Vec<Sim>) -> Result<SimBatch> {
        let Some(first) = sims.first() else {
            return Err(invalid("sims", "[]", "give at least one simulator"));
        };
        let (nq, nv, w) = (first.model.nq, first.model.nv, first.model.n_wheels);
        if let Some(i) = sims
            .iter()
            .position(|s| (s.model.nq, s.model.nv, s.model.n_wheels) != (nq, nv, w))
        {
            let m = &sims[i].model;
            return Err(invalid(
                format!("sims[{i}]"),
                format!("nq = {}, nv = {}, W = {}", m.nq, m.nv, m.n_wheels),
                format!("every robot of a batch needs nq = {nq}, nv = {nv}, W = {w} as the first"),
            ));
        }
        let errors = vec![None; sims.len()];
        Ok(SimBatch {
            sims,
            errors,
            nq,
            nv,
            w,
        })
    }

    /// `n` copies of one simulator setup (`model` shared).
    ///
    /// # Errors
    /// Those of [`Sim::new`]; `n = 0` names `n`.
    pub fn uniform(
        n: usize,
        model: impl Into<Arc<Model>>,
        world: impl Into<Arc<World>>,
        solver: SolverSettings,
        dt: f64,
    ) -> Result<SimBatch> {
        if n == 0 {
            return Err(invalid("n", 0, "must be >= 1"));
        }
        let sim = Sim::new(model, world, solver, dt)?;
        SimBatch::new(vec![sim; n])
    }

    /// Number of robots.
    pub fn len(&self) -> usize {
        self.sims.len()
    }

    /// Always false (a batch has at least one robot).
    pub fn is_empty(&self) -> bool {
        self.sims.is_empty()
    }

    /// `(nq, nv, W)` of every robot.
    pub fn dims(&self) -> (usize, usize, usize) {
        (self.nq, self.nv, self.w)
    }

    /// The simulators.
    pub fn sims(&self) -> &[Sim] {
        &self.sims
    }

    /// Resets every robot (clearing the failure marks): `q0` is `None` (each robot's
    /// equilibrium), one configuration (`nq`, for all) or `n × nq` row-major; `v0` likewise.
    ///
    /// # Errors
    /// [`NaxleError::DimensionMismatch`] naming `q0`/`v0` for other sizes, the errors of
    /// [`Sim::reset`] (naming the robot: `q0[i]`); robots before the failing one are reset.
    pub fn reset(&mut self, q0: Option<&[f64]>, v0: Option<&[f64]>) -> Result<()> {
        let n = self.sims.len();
        let rows = |what: &str, x: Option<&[f64]>, m: usize| -> Result<bool> {
            match x {
                None => Ok(false),
                Some(x) if x.len() == m => Ok(false),
                Some(x) if x.len() == n * m => Ok(true),
                Some(x) => Err(NaxleError::DimensionMismatch {
                    what: format!("{what} (either {m} values or n × {m} = {})", n * m),
                    expected: n * m,
                    found: x.len(),
                }),
            }
        };
        let q_rows = rows("q0", q0, self.nq)?;
        let v_rows = rows("v0", v0, self.nv)?;
        let (nq, nv) = (self.nq, self.nv);
        for (i, sim) in self.sims.iter_mut().enumerate() {
            let qi = q0.map(|x| if q_rows { &x[i * nq..(i + 1) * nq] } else { x });
            let vi = v0.map(|x| if v_rows { &x[i * nv..(i + 1) * nv] } else { x });
            sim.reset(qi, vi).map_err(|e| match e {
                NaxleError::DimensionMismatch { .. } | NaxleError::NonFiniteInput { .. } => {
                    rename(e, i)
                }
                other => other,
            })?;
            self.errors[i] = None;
        }
        Ok(())
    }

    /// Steps every robot that has not failed by `dt` with its row of `tau` (`n × W` row-major),
    /// on `threads` threads (the robots split into `threads` contiguous chunks; `threads ≤ 1`
    /// steps on the calling thread). A robot whose step fails is marked and its error kept; the
    /// others go on. Returns the number of robots that failed in this call.
    ///
    /// # Errors
    /// `tau` of the wrong size or with a non-finite value (naming `tau` and the index): then no
    /// robot moves.
    pub fn step(&mut self, tau: &[f64], threads: usize) -> Result<usize> {
        let (n, w) = (self.sims.len(), self.w);
        if tau.len() != n * w {
            return Err(NaxleError::DimensionMismatch {
                what: format!("tau (n × W = {n} × {w}, row-major)"),
                expected: n * w,
                found: tau.len(),
            });
        }
        check_vec("tau", tau, n * w)?;
        let threads = threads.clamp(1, n);
        let mut pairs: Vec<(&mut Sim, &mut Option<NaxleError>)> =
            self.sims.iter_mut().zip(self.errors.iter_mut()).collect();
        let step_chunk = |chunk: &mut [(&mut Sim, &mut Option<NaxleError>)], first: usize| {
            let mut failed = 0;
            for (k, (sim, err)) in chunk.iter_mut().enumerate() {
                if err.is_some() {
                    continue;
                }
                let i = first + k;
                if let Err(e) = sim.step(&tau[i * w..(i + 1) * w]) {
                    **err = Some(e);
                    failed += 1;
                }
            }
            failed
        };
        if threads == 1 {
            return Ok(step_chunk(&mut pairs, 0));
        }
        let size = n.div_ceil(threads);
        let failed = std::thread::scope(|s| {
            let handles: Vec<_> = pairs
                .chunks_mut(size)
                .enumerate()
                .map(|(c, chunk)| s.spawn(move || step_chunk(chunk, c * size)))
                .collect();
            handles
                .into_iter()
                .map(|h| h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)))
                .sum()
        });
        Ok(failed)
    }

    /// Gives every robot the sensors `configs` (each validated for its robot's model, as
    /// [`Sim::with_sensors`]), robot `i`'s noise streams seeded with `seed + i` (the seeding of
    /// Gymnasium's vector environments); an empty list removes them.
    ///
    /// # Errors
    /// Those of [`SensorSuite::new`] and [`Sim::set_sensors`] (naming `sensor[k].field`); the
    /// robots before the failing one have their sensors then.
    pub fn set_sensors(
        &mut self,
        configs: &[crate::sensors::SensorConfig],
        seed: u64,
    ) -> Result<()> {
        for (i, sim) in self.sims.iter_mut().enumerate() {
            if configs.is_empty() {
                sim.set_sensors(None)?;
                continue;
            }
            let seed = seed.wrapping_add(i as u64);
            let suite = SensorSuite::new(configs, sim.model.clone(), seed)?;
            sim.set_sensors(Some(suite))?;
        }
        Ok(())
    }

    /// Restarts the sensors' noise streams, robot `i`'s from `seed + i` ([`Sim::reseed`]); call
    /// it before [`SimBatch::reset`].
    pub fn reseed(&mut self, seed: u64) {
        for (i, sim) in self.sims.iter_mut().enumerate() {
            sim.reseed(seed.wrapping_add(i as u64));
        }
    }

    /// The error of robot `i` if its step failed since the last reset.
    pub fn error(&self, i: usize) -> Option<&NaxleError> {
        self.errors.get(i).and_then(Option::as_ref)
    }

    /// Whether each robot has failed since the last reset.
    pub fn failed(&self) -> Vec<bool> {
        self.errors.iter().map(Option::is_some).collect()
    }

    /// The times of the robots (a failed robot stays at its last completed step).
    pub fn t(&self) -> Vec<f64> {
        self.sims.iter().map(Sim::t).collect()
    }

    /// Stacked configurations, `n × nq` row-major.
    pub fn q(&self) -> Vec<f64> {
        let mut out = Vec::with_capacity(self.sims.len() * self.nq);
        self.sims.iter().for_each(|s| out.extend_from_slice(s.q()));
        out
    }

    /// Stacked velocities, `n × nv` row-major.
    pub fn v(&self) -> Vec<f64> {
        let mut out = Vec::with_capacity(self.sims.len() * self.nv);
        self.sims.iter().for_each(|s| out.extend_from_slice(s.v()));
        out
    }
}

/// Names robot `i` in an input error of [`Sim::reset`].
fn rename(e: NaxleError, i: usize) -> NaxleError {
    match e {
        NaxleError::DimensionMismatch {
            what,
            expected,
            found,
        } => NaxleError::DimensionMismatch {
            what: format!("{what}[{i}]"),
            expected,
            found,
        },
        NaxleError::NonFiniteInput { what, index, value } => NaxleError::NonFiniteInput {
            what: format!("{what}[{i}]"),
            index,
            value,
        },
        other => other,
    }
}
