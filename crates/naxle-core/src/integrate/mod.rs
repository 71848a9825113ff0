//! Generic explicit integrators for first-order ODE systems `y' = f(t, y)`.
//!
//! Four methods share one interface, [`Integrator`]:
//!
//! * [`Dopri5`]: the adaptive Dormand–Prince 5(4) pair with FSAL, PI step-size control, Hairer's
//!   automatic initial step and the 4th-order continuous extension (dense output). It follows the
//!   Fortran code `DOPRI5` of Hairer & Wanner step by step.
//! * [`Rk4`]: the classical fixed-step Runge–Kutta method of order 4 with a cubic Hermite dense
//!   output.
//! * [`Rosenbrock`]: fixed-step, L-stable, linearly implicit methods, the two-stage ROS2 of
//!   order 2 or the linearly implicit Euler method ([`rosenbrock::Scheme`]), for stiff systems
//!   at a fixed step (real-time and reinforcement-learning loops).
//! * [`Rodas`]: the adaptive, L-stable Rosenbrock method RODAS4 (order 4, embedded order 3,
//!   error-controlled), for stiff systems at the accuracy asked for.
//!
//! The implicit methods use the system's Jacobian ([`OdeSystem::jacobian`]; forward
//! differences for systems without one) and its block structure
//! ([`OdeSystem::jacobian_blocks`]) for their linear solves (`linear.rs`).
//!
//! All integrate in place, allocate all their work space in their constructors and allocate
//! nothing while integrating. An [`Observer`] sees every accepted step ([`AcceptedStep`]) and can
//! evaluate the continuous extension on it or stop the integration.
//!
//! A call to [`Integrator::integrate`] assumes that the right-hand side is smooth on `[t0, t1]`:
//! known discontinuities (a new control input, an impact) belong at segment ends. Kinks that
//! depend on the state (a saturation, a contact that opens) can be described by switching
//! functions ([`OdeSystem::switches`]); with [`SolverConfig::events`], [`Dopri5`] and [`Rodas`] then end their
//! steps at them ([`events`]). Consecutive calls
//! continue where the last one stopped, reusing the last step-size proposal and (when `t0` and `y`
//! are exactly where the previous call left them) the FSAL derivative; after a discontinuous change
//! of the system at `t0`, call [`Integrator::restart`] first so that the derivative is evaluated
//! anew with the new system.
//!
//! # References
//!
//! * E. Hairer, S. P. Nørsett, G. Wanner, *Solving Ordinary Differential Equations I: Nonstiff
//!   Problems*, 2nd ed., Springer, 1993: Sec. II.4 (step-size control, automatic initial step),
//!   Sec. II.5 (the Dormand–Prince pair, Table 5.2), Sec. II.6 (dense output), and the Fortran code
//!   `DOPRI5` (version of 11 December 2004) with its functions `HINIT` and `CONTD5`.
//! * J. R. Dormand, P. J. Prince, *A family of embedded Runge–Kutta formulae*, J. Comput. Appl. Math.
//!   6 (1980) 19–26.

use std::ops::ControlFlow;

pub mod events;
pub(crate) mod linear;
pub mod rk4;
pub mod rk45;
pub mod rodas;
pub mod rosenbrock;

pub use events::EventLocator;
pub use rk4::Rk4;
pub use rk45::Dopri5;
pub use rodas::Rodas;
pub use rosenbrock::{Rosenbrock, Scheme};

/// A first-order ODE system `y' = f(t, y)`.
///
/// Implementations write the derivative in place and must not allocate, so that an integration
/// allocates nothing at all.
pub trait OdeSystem {
    /// State dimension.
    fn dim(&self) -> usize;
    /// Evaluate `dy = f(t, y)`; `y.len() == dy.len() == dim()`.
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]);
    /// Whether component `j` of `y` may enter `f` (default: every component). Implicit methods
    /// skip the Jacobian columns of components that do not (an accumulated integral, a
    /// coordinate nothing depends on); a wrong `false` makes their Jacobian wrong.
    fn enters_rhs(&self, _j: usize) -> bool {
        true
    }
    /// Whether `f` does not depend on `t` (default `false`). Implicit methods then skip the time
    /// derivative `∂f/∂t`; a wrong `true` costs them accuracy on forced problems.
    fn is_autonomous(&self) -> bool {
        false
    }
    /// The Jacobian `∂f/∂y` at `(t, y)` into `jac` (row-major, `dim × dim`) when the system has
    /// it in closed form: `Some(true)`, or `Some(false)` when it cannot be evaluated there.
    /// `None` (the default): it has none, and implicit methods difference `f` instead.
    fn jacobian(&mut self, _t: f64, _y: &[f64], _jac: &mut [f64]) -> Option<bool> {
        None
    }
    /// Number of switching functions of [`OdeSystem::switches`] (default 0: `f` is smooth, or
    /// its kinks are not described).
    fn n_switches(&self) -> usize {
        0
    }
    /// The switching functions at `(t, y)` into `g` (`g.len() == n_switches()`): continuous
    /// functions whose sign tells which branch of a non-smooth `f` applies (a saturation, a
    /// `max`, a contact that opens), so that a sign change marks a kink of `f`. With events on
    /// ([`SolverConfig::events`]) [`Dopri5`] and [`Rodas`] end their steps just past every kink ([`events`]). Must not allocate. A component that is zero, or that changes sign where
    /// `f` has no kink, costs only a shortened step. The default writes nothing.
    fn switches(&mut self, _t: f64, _y: &[f64], _g: &mut [f64]) {}
    /// The block structure of `∂f/∂y`, when it has one: disjoint sets of indices of `y`
    /// ("blocks") whose rows and columns couple only to themselves and to the indices in no
    /// block (the "border"), never to another block — a robot's wheels, coupled only through
    /// its body. Implicit methods then solve their linear systems block by block, in time
    /// linear in the number of blocks (`integrate::linear`); entries of the Jacobian that
    /// couple two blocks are ignored. Called once per integrator, at its first step. `None`
    /// (the default): dense solves.
    fn jacobian_blocks(&self) -> Option<Vec<Vec<usize>>> {
        None
    }
}

/// Absolute tolerance: one value for all components or one per component.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(untagged)]
pub enum Tolerance {
    /// The same absolute tolerance for every component.
    Scalar(f64),
    /// One absolute tolerance per state component (length = state dimension).
    PerComponent(Vec<f64>),
}

impl Default for Tolerance {
    fn default() -> Self {
        Tolerance::Scalar(1e-9)
    }
}

/// Settings of the adaptive step-size controller of [`Dopri5`].
///
/// The defaults are those of Hairer's `DOPRI5`, except for the tolerances (`rtol = 1e-6`,
/// `atol = 1e-9`) and `h_max` (unbounded here; `DOPRI5` uses `xend - x`).
#[derive(Clone, Debug, PartialEq)]
pub struct SolverConfig {
    /// Relative tolerance (> 0). Default `1e-6`.
    pub rtol: f64,
    /// Absolute tolerance (>= 0). Default `Scalar(1e-9)`.
    pub atol: Tolerance,
    /// First step size of the first call; `None` selects Hairer's automatic initial step
    /// (`HINIT`, one extra right-hand-side evaluation). Default `None`.
    pub h_init: Option<f64>,
    /// Largest step size (> 0, may be infinite). Default `f64::INFINITY`.
    pub h_max: f64,
    /// Smallest step size (>= 0) below which the integration fails with
    /// [`SolverError::StepSizeTooSmall`]; a step `h < 10 * f64::EPSILON * |t|` fails too.
    /// Default `0.0`.
    pub h_min: f64,
    /// Largest number of attempted (accepted + rejected) steps, counted over all calls.
    /// Default `10_000_000`.
    pub max_steps: u64,
    /// Safety factor of the step-size prediction, in `(0, 1)`. Default `0.9`.
    pub safety: f64,
    /// Smallest step-size ratio `h_new / h`, in `(0, 1)`. Default `0.2`.
    pub fac_min: f64,
    /// Largest step-size ratio `h_new / h`, `> 1`. Default `10.0`.
    pub fac_max: f64,
    /// Exponent of the PI (Lund) stabilisation, in `[0, 0.2)`; `0` gives the classical controller.
    /// Default `0.04`.
    pub beta: f64,
    /// Kink events: end every step just past the first sign change of the system's switching
    /// functions ([`OdeSystem::switches`], located by [`events::EventLocator`]), so that no
    /// accepted step straddles a kink of the right-hand side. Default `false`.
    pub events: bool,
}

impl Default for SolverConfig {
    fn default() -> Self {
        SolverConfig {
            rtol: 1e-6,
            atol: Tolerance::Scalar(1e-9),
            h_init: None,
            h_max: f64::INFINITY,
            h_min: 0.0,
            max_steps: 10_000_000,
            safety: 0.9,
            fac_min: 0.2,
            fac_max: 10.0,
            beta: 0.04,
            events: false,
        }
    }
}

/// Builds an [`SolverError::InvalidConfig`].
pub(crate) fn invalid(name: &'static str, value: impl ToString, reason: &str) -> SolverError {
    SolverError::InvalidConfig {
        name,
        value: value.to_string(),
        reason: reason.to_string(),
    }
}

impl SolverConfig {
    /// Check every setting for a system of dimension `dim`.
    ///
    /// # Errors
    /// [`SolverError::InvalidConfig`] naming the first offending field, its value and the rule.
    pub fn validate(&self, dim: usize) -> Result<(), SolverError> {
        if !(self.rtol.is_finite() && self.rtol > 0.0) {
            return Err(invalid("rtol", self.rtol, "must be finite and > 0"));
        }
        match &self.atol {
            Tolerance::Scalar(a) => {
                if !(a.is_finite() && *a >= 0.0) {
                    return Err(invalid("atol", a, "must be finite and >= 0"));
                }
            }
            Tolerance::PerComponent(v) => {
                if v.len() != dim {
                    return Err(invalid(
                        "atol",
                        format!("{v:?}"),
                        &format!(
                            "needs one value per state component ({dim}), has {}",
                            v.len()
                        ),
                    ));
                }
                if let Some((i, a)) = v
                    .iter()
                    .enumerate()
                    .find(|(_, a)| !(a.is_finite() && **a >= 0.0))
                {
                    return Err(invalid(
                        "atol",
                        a,
                        &format!("component {i} must be finite and >= 0"),
                    ));
                }
            }
        }
        if let Some(h) = self.h_init {
            if !(h.is_finite() && h > 0.0) {
                return Err(invalid("h_init", h, "must be finite and > 0"));
            }
        }
        if self.h_max.is_nan() || self.h_max <= 0.0 {
            return Err(invalid("h_max", self.h_max, "must be > 0"));
        }
        if !(self.h_min.is_finite() && self.h_min >= 0.0) {
            return Err(invalid("h_min", self.h_min, "must be finite and >= 0"));
        }
        if self.h_min > self.h_max {
            return Err(invalid("h_min", self.h_min, "must not exceed h_max"));
        }
        if self.max_steps < 1 {
            return Err(invalid("max_steps", self.max_steps, "must be >= 1"));
        }
        if !(self.safety > 0.0 && self.safety < 1.0) {
            return Err(invalid("safety", self.safety, "must lie in (0, 1)"));
        }
        if !(self.fac_min > 0.0 && self.fac_min < 1.0) {
            return Err(invalid("fac_min", self.fac_min, "must lie in (0, 1)"));
        }
        if !(self.fac_max.is_finite() && self.fac_max > 1.0) {
            return Err(invalid("fac_max", self.fac_max, "must be finite and > 1"));
        }
        if !(self.beta >= 0.0 && self.beta < 0.2) {
            return Err(invalid("beta", self.beta, "must lie in [0, 0.2)"));
        }
        Ok(())
    }
}

/// Counters of an integrator, accumulated over all calls.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Stats {
    /// Number of right-hand-side evaluations (including the one of the automatic initial step).
    pub rhs_evaluations: u64,
    /// Number of accepted steps.
    pub accepted_steps: u64,
    /// Number of rejected steps (error too large, or a non-finite value in the trial step).
    /// Unlike `NREJCT` of `DOPRI5`, rejections before the first accepted step are counted too, so
    /// `accepted_steps + rejected_steps` is the number of attempted steps (`NSTEP`).
    pub rejected_steps: u64,
}

/// Failure of an integration.
///
/// The state passed to [`Integrator::integrate`] then holds the last accepted state, at the time
/// `t` carried by the error (for [`SolverError::InvalidConfig`] it is left untouched).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SolverError {
    /// The step size fell below `h_min` or below the round-off floor `10 * eps * |t|`.
    #[error("step size too small at t = {t}: h = {h:e}")]
    StepSizeTooSmall {
        /// Time of the last accepted state.
        t: f64,
        /// The step size that was too small.
        h: f64,
    },
    /// The step budget `max_steps` is spent.
    #[error("too many steps: {steps} steps reached at t = {t}")]
    TooManySteps {
        /// Time of the last accepted state.
        t: f64,
        /// Steps attempted so far (accepted + rejected, all calls).
        steps: u64,
    },
    /// A state component (or its derivative) became NaN or infinite and shrinking the step did not
    /// help; `index` is the first offending component, `name` its name where the system has
    /// names (the robot's: `theta_m_3`, `yaw_dot`, …; `None` from the generic integrators).
    #[error("non-finite value in {} at t = {t}", component(*index, name.as_deref()))]
    NonFinite {
        /// Time of the last accepted (finite) state.
        t: f64,
        /// First non-finite component.
        index: usize,
        /// Its name, where known.
        name: Option<String>,
    },
    /// A setting or an argument is out of range.
    #[error("invalid solver setting `{name}` = {value}: {reason}")]
    InvalidConfig {
        /// Name of the setting or argument.
        name: &'static str,
        /// Its value, as text.
        value: String,
        /// The rule it breaks.
        reason: String,
    },
    /// An [`Observer`] returned [`ControlFlow::Break`]; the state is the one of that step.
    #[error("interrupted at t = {t} (a stop request or an observer ended the run)")]
    Interrupted {
        /// End time of the step whose observer stopped the integration.
        t: f64,
    },
}

/// `` `theta_m_3` (state component 21)`` or `state component 21`.
fn component(index: usize, name: Option<&str>) -> String {
    match name {
        Some(n) => format!("`{n}` (state component {index})"),
        None => format!("state component {index}"),
    }
}

/// One accepted step `[t_old, t]`, handed to observers, with its continuous extension.
///
/// The dense-output data are stored in Hairer's `CONTD5` form: for `θ = (s - t_old) / h`,
/// `u(s) = r0 + θ (r1 + (1-θ) (r2 + θ (r3 + (1-θ) r4)))`, with `r4 = 0` for the cubic Hermite
/// interpolant of [`Rk4`].
#[derive(Clone, Copy, Debug)]
pub struct AcceptedStep<'a> {
    t_old: f64,
    t: f64,
    y: &'a [f64],
    /// `r0..r3` (and `r4` for a 4th-order extension), each `dim` long, one after the other.
    cont: &'a [f64],
}

impl<'a> AcceptedStep<'a> {
    /// Assemble a step; `cont` holds 4 or 5 blocks of `y.len()` values.
    pub(crate) fn new(t_old: f64, t: f64, y: &'a [f64], cont: &'a [f64]) -> Self {
        AcceptedStep { t_old, t, y, cont }
    }

    /// Start time of the step.
    pub fn t_old(&self) -> f64 {
        self.t_old
    }

    /// End time of the step (the time of [`AcceptedStep::y`]).
    pub fn t(&self) -> f64 {
        self.t
    }

    /// Step size `t - t_old`.
    pub fn h(&self) -> f64 {
        self.t - self.t_old
    }

    /// State dimension.
    pub fn dim(&self) -> usize {
        self.y.len()
    }

    /// State at the end of the step, time [`AcceptedStep::t`].
    pub fn y(&self) -> &[f64] {
        self.y
    }

    /// State at the start of the step, time [`AcceptedStep::t_old`].
    pub fn y_old(&self) -> &[f64] {
        let n = self.y.len();
        self.cont.get(..n).unwrap_or(&[])
    }

    /// Continuous extension at `t_old <= s <= t`: 4th order for [`Dopri5`], cubic Hermite for
    /// [`Rk4`]. Writes the first `min(out.len(), dim)` components of `out` (normally `dim`);
    /// allocates nothing. Outside `[t_old, t]` the polynomial is extrapolated.
    pub fn interpolate(&self, s: f64, out: &mut [f64]) {
        let n = self.y.len();
        let theta = (s - self.t_old) / self.h();
        let theta1 = 1.0 - theta;
        let block = |b: usize| self.cont.get(b * n..(b + 1) * n).unwrap_or(&[]);
        let (r0, r1, r2, r3) = (block(0), block(1), block(2), block(3));
        let r4 = block(4);
        if r4.len() == n {
            let coeffs = r0.iter().zip(r1).zip(r2).zip(r3).zip(r4);
            for (o, ((((a, b), c), d), e)) in out.iter_mut().zip(coeffs) {
                *o = a + theta * (b + theta1 * (c + theta * (d + theta1 * e)));
            }
        } else {
            for ((((o, a), b), c), d) in out.iter_mut().zip(r0).zip(r1).zip(r2).zip(r3) {
                *o = a + theta * (b + theta1 * (c + theta * d));
            }
        }
    }
}

/// Receives the accepted steps of an integration.
pub trait Observer {
    /// Called after every accepted step. Returning [`ControlFlow::Break`] stops the integration
    /// with [`SolverError::Interrupted`]; the state then holds [`AcceptedStep::y`].
    fn on_step(&mut self, step: &AcceptedStep<'_>) -> ControlFlow<()>;
}

/// The no-op observer.
impl Observer for () {
    fn on_step(&mut self, _step: &AcceptedStep<'_>) -> ControlFlow<()> {
        ControlFlow::Continue(())
    }
}

/// Any closure `FnMut(&AcceptedStep) -> ControlFlow<()>` is an observer.
impl<F> Observer for F
where
    F: FnMut(&AcceptedStep<'_>) -> ControlFlow<()>,
{
    fn on_step(&mut self, step: &AcceptedStep<'_>) -> ControlFlow<()> {
        self(step)
    }
}

/// Common interface of the integrators, so that a driver can be generic over the method.
pub trait Integrator {
    /// Integrate `y` from `t0` to exactly `t1 > t0`; on success `y` holds `y(t1)`.
    ///
    /// The right-hand side is assumed smooth on `[t0, t1]` and is never evaluated outside it:
    /// callers put known discontinuities at segment ends. Consecutive calls continue from where the
    /// last one stopped, reusing the last step-size proposal as the first guess; if the system
    /// changed discontinuously at `t0` (new input), call [`Integrator::restart`] first (it drops the
    /// FSAL derivative), so that no step ever straddles a discontinuity.
    ///
    /// # Errors
    /// [`SolverError::InvalidConfig`] for a wrong `y` length or an invalid interval (then `y` is
    /// untouched); otherwise, on failure, `y` holds the last accepted state at the error's `t`.
    fn integrate<S: OdeSystem + ?Sized, O: Observer + ?Sized>(
        &mut self,
        sys: &mut S,
        t0: f64,
        t1: f64,
        y: &mut [f64],
        obs: &mut O,
    ) -> Result<(), SolverError>;

    /// Forget the FSAL derivative: the next call re-evaluates `f` at its `t0`.
    fn restart(&mut self);

    /// Statistics accumulated over all calls.
    fn stats(&self) -> Stats;

    /// State dimension this integrator was built for.
    fn dim(&self) -> usize;
}

/// A remainder `t1 - (t0 + k dt)` below this fraction of `dt` is merged into the previous step of
/// a fixed-step method instead of becoming a step of round-off size.
const MERGE_FRACTION: f64 = 1e-9;

/// A fixed-step method as the shared grid loop [`fixed_grid`] drives it.
pub(crate) trait FixedStep {
    /// The step `dt` and the step budget `max_steps`.
    fn grid(&self) -> (f64, u64);
    /// The counters (the loop counts accepted steps).
    fn stats_mut(&mut self) -> &mut Stats;
    /// One step of size `h` from `(t, y)` to `t_new`: on success `y` holds the new state and
    /// [`FixedStep::dense`] the step's dense-output data; otherwise `y` is unchanged and the
    /// error is the first non-finite component.
    fn advance<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        t: f64,
        h: f64,
        t_new: f64,
        y: &mut [f64],
    ) -> Result<(), usize>;
    /// The dense-output data of the last accepted step ([`AcceptedStep`]'s layout).
    fn dense(&self) -> &[f64];
}

/// The grid loop of the fixed-step methods: steps `t0 + k dt`, the last one shortened to end at
/// `t1` (merged with a round-off remainder), the step budget, the observer. Returns the result
/// and the time reached.
pub(crate) fn fixed_grid<M: FixedStep, S: OdeSystem + ?Sized, O: Observer + ?Sized>(
    m: &mut M,
    sys: &mut S,
    t0: f64,
    t1: f64,
    y: &mut [f64],
    obs: &mut O,
) -> (Result<(), SolverError>, f64) {
    let (dt, max_steps) = m.grid();
    let mut t = t0;
    let mut k: u64 = 0;
    let result = loop {
        let steps = m.stats_mut().accepted_steps;
        if steps >= max_steps {
            break Err(SolverError::TooManySteps { t, steps });
        }
        let mut t_new = t0 + (k + 1) as f64 * dt;
        let last = t1 - t_new <= MERGE_FRACTION * dt;
        if last {
            t_new = t1;
        }
        let h = t_new - t;
        if h.is_nan() || h <= 0.0 {
            break Err(SolverError::StepSizeTooSmall { t, h });
        }
        if let Err(index) = m.advance(sys, t, h, t_new, y) {
            break Err(SolverError::NonFinite {
                t,
                index,
                name: None,
            });
        }
        m.stats_mut().accepted_steps += 1;
        let t_old = t;
        t = t_new;
        let step = AcceptedStep::new(t_old, t, y, m.dense());
        if let ControlFlow::Break(()) = obs.on_step(&step) {
            break Err(SolverError::Interrupted { t });
        }
        if last {
            break Ok(());
        }
        k += 1;
    };
    (result, t)
}

/// `f = f(t, y)` at the start of a call of a fixed-step method (counted in `stats`), failing with
/// [`SolverError::NonFinite`] when `y` or `f` is not finite.
pub(crate) fn start_derivative<S: OdeSystem + ?Sized>(
    sys: &mut S,
    t: f64,
    y: &[f64],
    f: &mut [f64],
    stats: &mut Stats,
) -> Result<(), SolverError> {
    let non_finite = |index| SolverError::NonFinite {
        t,
        index,
        name: None,
    };
    if let Some(index) = first_non_finite(y) {
        return Err(non_finite(index));
    }
    sys.rhs(t, y, f);
    stats.rhs_evaluations += 1;
    match first_non_finite(f) {
        Some(index) => Err(non_finite(index)),
        None => Ok(()),
    }
}

/// The cubic Hermite dense output of a step of size `h` from `y0` to `y1` with the end
/// derivatives `f0`, `f1`, written into `cont` in [`AcceptedStep`]'s layout (`r0..r3`, each
/// `y0.len()` long).
pub(crate) fn hermite(cont: &mut [f64], h: f64, y0: &[f64], y1: &[f64], f0: &[f64], f1: &[f64]) {
    let n = y0.len();
    let (r0, rest) = cont.split_at_mut(n);
    let (r1, rest) = rest.split_at_mut(n);
    let (r2, r3) = rest.split_at_mut(n);
    for i in 0..n {
        let ydiff = y1[i] - y0[i];
        let bspl = h * f0[i] - ydiff;
        r0[i] = y0[i];
        r1[i] = ydiff;
        r2[i] = bspl;
        r3[i] = -h * f1[i] + ydiff - bspl;
    }
}

/// Checks shared by the integrators at the start of a call.
pub(crate) fn check_call(dim: usize, t0: f64, t1: f64, y: &[f64]) -> Result<(), SolverError> {
    if y.len() != dim {
        return Err(invalid(
            "y",
            format!("length {}", y.len()),
            &format!("must have the integrator's dimension {dim}"),
        ));
    }
    if !t0.is_finite() {
        return Err(invalid("t0", t0, "must be finite"));
    }
    if !t1.is_finite() {
        return Err(invalid("t1", t1, "must be finite"));
    }
    if t1 <= t0 {
        return Err(invalid(
            "t1",
            t1,
            &format!("must be greater than t0 = {t0}"),
        ));
    }
    Ok(())
}

/// Index of the first non-finite value, if any.
pub(crate) fn first_non_finite(v: &[f64]) -> Option<usize> {
    v.iter().position(|x| !x.is_finite())
}
