//! The Dormand–Prince 5(4) method with adaptive step size, after Hairer & Wanner's `DOPRI5`.
//!
//! The step is the 7-stage FSAL pair of Dormand & Prince (Hairer–Nørsett–Wanner, *Solving ODEs I*,
//! Table II.5.2): the 5th-order solution is propagated (local extrapolation), the embedded
//! 4th-order one only estimates the error. The controller, the automatic initial step (`HINIT`)
//! and the dense output (`CONTD5`) are those of the Fortran code `DOPRI5`; see the module
//! [`crate::integrate`] for the references. Stiffness detection of `DOPRI5` is not implemented.

use super::events::{EVENT_MIN_FRACTION, EVENT_TOL, MAX_EVENT_RETAKES};
use super::{
    check_call, first_non_finite, invalid, AcceptedStep, EventLocator, Integrator, Observer,
    OdeSystem, SolverConfig, SolverError, Stats, Tolerance,
};
use std::ops::ControlFlow;

/// Nodes `c_i`.
const C: [f64; 7] = [0.0, 0.2, 0.3, 0.8, 8.0 / 9.0, 1.0, 1.0];

/// Coefficients `a_ij`; row `i` uses its first `i` entries. Row 7 equals the 5th-order weights
/// (FSAL).
const A: [[f64; 6]; 7] = [
    [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [0.2, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
    [
        19372.0 / 6561.0,
        -25360.0 / 2187.0,
        64448.0 / 6561.0,
        -212.0 / 729.0,
        0.0,
        0.0,
    ],
    [
        9017.0 / 3168.0,
        -355.0 / 33.0,
        46732.0 / 5247.0,
        49.0 / 176.0,
        -5103.0 / 18656.0,
        0.0,
    ],
    [
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
    ],
];

/// Error coefficients `e_i = b_i - b̂_i` (5th- minus 4th-order weights), Hairer's `E1..E7`.
const E: [f64; 7] = [
    71.0 / 57600.0,
    0.0,
    -71.0 / 16695.0,
    71.0 / 1920.0,
    -17253.0 / 339200.0,
    22.0 / 525.0,
    -1.0 / 40.0,
];

/// Coefficients of the 4th-order continuous extension, Hairer's `D1..D7` (`D2 = 0`).
const D: [f64; 7] = [
    -12715105075.0 / 11282082432.0,
    0.0,
    87487479700.0 / 32700410799.0,
    -10690763975.0 / 1880347072.0,
    701980252875.0 / 199316789632.0,
    -1453857185.0 / 822651844.0,
    69997945.0 / 29380423.0,
];

/// Consecutive trial steps with a non-finite result (each shrinking `h` by `fac_min`) before the
/// integration fails with [`SolverError::NonFinite`].
const MAX_NON_FINITE_RETRIES: u32 = 5;

/// Initial value of the PI controller's memory `facold` (as in `DOPRI5`).
const FACOLD_INIT: f64 = 1e-4;

/// `x / sk`, with `0 / 0 = 0` (a zero tolerance on an exactly zero quantity contributes nothing).
fn scaled(x: f64, sk: f64) -> f64 {
    if x == 0.0 {
        0.0
    } else {
        x / sk
    }
}

/// Adaptive Dormand–Prince 5(4) integrator (Hairer's `DOPRI5`).
///
/// All work space (7 stages, trial states, error vector, the `5 * dim` dense-output coefficients)
/// is allocated by [`Dopri5::new`]; [`Integrator::integrate`] and [`Dopri5::step_fixed`] allocate
/// nothing.
///
/// Step control (per attempted step of size `h` with error norm `err`):
/// `fac11 = err^(0.2 - 0.75 beta)`, `fac = clamp(fac11 / facold^beta / safety, 1/fac_max,
/// 1/fac_min)`, `h_new = h / fac`. An accepted step (`err <= 1`) sets `facold = max(err, 1e-4)`,
/// caps `h_new` by `h_max` and, right after a rejection, by `h`; a rejected step retries with
/// `h / min(1/fac_min, fac11 / safety)`. A step that would end within `1.01 h` of `t1` is
/// stretched or shortened to end exactly at `t1`; the unshortened proposal is kept for the next
/// call.
///
/// With kink events ([`SolverConfig::events`]) and a system with switching functions
/// ([`OdeSystem::switches`]), every finite trial step is checked for a sign change; a kink
/// located (on the trial's continuous extension, [`EventLocator::locate`]) more than `1e-3 h`
/// from either end, and for a step that failed the error test nearer than the retry the
/// controller would propose, is the end of a retaken step (at most three times per step; each
/// discarded trial counts as rejected and in [`Dopri5::event_steps`]). The next step's size is the
/// controller's proposal from the shortened step. The event work space is allocated at the
/// first such call.
#[derive(Clone, Debug)]
pub struct Dopri5 {
    dim: usize,
    config: SolverConfig,
    /// Absolute tolerance expanded to one value per component.
    atol: Vec<f64>,
    /// Stage derivatives `k1..k7`; `k[0]` is `f(t, y)` at the current state when `fsal_valid`.
    k: [Vec<f64>; 7],
    /// Argument of the intermediate stages.
    y_stage: Vec<f64>,
    /// 5th-order trial state (also the argument of stage 7).
    y_new: Vec<f64>,
    /// Local error estimate `h * sum e_i k_i`.
    err: Vec<f64>,
    /// Dense-output coefficients `r0..r4` of the last accepted step, `5 * dim`.
    cont: Vec<f64>,
    /// Copy of the state at which `k[0]` was evaluated (validates FSAL reuse across calls).
    y_last: Vec<f64>,
    /// Time of `y_last`.
    t_last: f64,
    /// Whether `k[0] = f(t_last, y_last)`.
    fsal_valid: bool,
    /// Step-size proposal for the next step; `None` before the first call.
    h: Option<f64>,
    /// PI controller memory (`FACOLD`).
    facold: f64,
    /// Whether the last attempted step was rejected (`REJECT`).
    reject: bool,
    stats: Stats,
    /// Kink events: the switching functions and the root finder's work space, allocated at the
    /// first call with events on ([`SolverConfig::events`]) for a system with switching
    /// functions.
    events: Option<EventLocator>,
    /// Trial steps shortened to end just past a located kink (each also counted as rejected).
    event_steps: u64,
}

impl Dopri5 {
    /// A Dormand–Prince integrator for systems of dimension `dim` (>= 1).
    ///
    /// # Errors
    /// [`SolverError::InvalidConfig`] if `dim == 0` or [`SolverConfig::validate`] fails.
    pub fn new(dim: usize, config: SolverConfig) -> Result<Self, SolverError> {
        if dim == 0 {
            return Err(invalid("dim", dim, "must be >= 1"));
        }
        config.validate(dim)?;
        let atol = match &config.atol {
            Tolerance::Scalar(a) => vec![*a; dim],
            Tolerance::PerComponent(v) => v.clone(),
        };
        let zeros = || vec![0.0; dim];
        Ok(Dopri5 {
            dim,
            config,
            atol,
            k: std::array::from_fn(|_| zeros()),
            y_stage: zeros(),
            y_new: zeros(),
            err: zeros(),
            cont: vec![0.0; 5 * dim],
            y_last: zeros(),
            t_last: f64::NAN,
            fsal_valid: false,
            h: None,
            facold: FACOLD_INIT,
            reject: false,
            stats: Stats::default(),
            events: None,
            event_steps: 0,
        })
    }

    /// Trial steps shortened to end just past a kink located with events on
    /// ([`SolverConfig::events`]); each is also counted in [`Stats::rejected_steps`] (it was
    /// attempted and discarded), so the rejections of the error test are the difference.
    pub fn event_steps(&self) -> u64 {
        self.event_steps
    }

    /// The controller settings.
    pub fn config(&self) -> &SolverConfig {
        &self.config
    }

    /// Step size the next adaptive step will try first (`None` before the first call, when the
    /// initial step is still to be chosen).
    pub fn next_step_size(&self) -> Option<f64> {
        self.h
    }

    /// Reset the statistics, and with them the step budget `max_steps`.
    pub fn reset_stats(&mut self) {
        self.stats = Stats::default();
        self.event_steps = 0;
    }

    /// One Dormand–Prince step of fixed size `h > 0` from `(t, y)`, without error control: on
    /// success `y` holds the 5th-order solution at `t + h` and the scaled error-estimate norm
    /// `sqrt(mean((err_i / sc_i)^2))` is returned (the adaptive controller accepts `<= 1`).
    ///
    /// Meant for convergence studies and fixed-step use; it counts as an accepted step in
    /// [`Integrator::stats`], reuses/updates the FSAL derivative like
    /// [`Integrator::integrate`], and leaves the adaptive step-size proposal untouched.
    /// Allocates nothing.
    ///
    /// # Errors
    /// [`SolverError::InvalidConfig`] for a wrong `y` length, non-finite `t` or a bad `h`;
    /// [`SolverError::NonFinite`] if `y`, `f(t, y)` or the step result is not finite (then `y` is
    /// unchanged).
    pub fn step_fixed<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        t: f64,
        h: f64,
        y: &mut [f64],
    ) -> Result<f64, SolverError> {
        if !(h.is_finite() && h > 0.0) {
            return Err(invalid("h", h, "must be finite and > 0"));
        }
        let t_new = t + h;
        check_call(self.dim, t, t_new, y)?;
        self.prepare_fsal(sys, t, y)?;
        self.stages(sys, t, h, t_new, y);
        self.stats.rhs_evaluations += 6;
        let result = match self.error_norm(y) {
            Err(index) => Err(SolverError::NonFinite {
                t,
                index,
                name: None,
            }),
            Ok(err) => {
                self.accept(h, y);
                self.stats.accepted_steps += 1;
                Ok(err)
            }
        };
        let t_end = if result.is_ok() { t_new } else { t };
        self.remember(t_end, y);
        result
    }

    /// Make `k[0] = f(t, y)`: reuse it when `(t, y)` is exactly where the last call ended,
    /// otherwise evaluate it (checking `y` and the derivative for non-finite values).
    fn prepare_fsal<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        t: f64,
        y: &[f64],
    ) -> Result<(), SolverError> {
        if self.fsal_valid && t == self.t_last && y == self.y_last.as_slice() {
            return Ok(());
        }
        self.fsal_valid = false;
        if let Some(index) = first_non_finite(y) {
            return Err(SolverError::NonFinite {
                t,
                index,
                name: None,
            });
        }
        sys.rhs(t, y, &mut self.k[0]);
        self.stats.rhs_evaluations += 1;
        if let Some(index) = first_non_finite(&self.k[0]) {
            return Err(SolverError::NonFinite {
                t,
                index,
                name: None,
            });
        }
        Ok(())
    }

    /// Record that `k[0] = f(t, y)` (called on every exit once `k[0]` is valid).
    fn remember(&mut self, t: f64, y: &[f64]) {
        self.y_last.copy_from_slice(y);
        self.t_last = t;
        self.fsal_valid = true;
    }

    /// Stages 2..7 of a step of size `h` from `(t, y)` with `k[0] = f(t, y)`; fills `k[1..7]`,
    /// `y_new` (5th-order solution) and `err`. Stage times never exceed `t_new`.
    fn stages<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        t: f64,
        h: f64,
        t_new: f64,
        y: &[f64],
    ) {
        // One call per stage, with the stage index a constant: the sums unroll and the
        // coefficients fold, and the loops run over pre-sliced stages without bounds checks.
        self.stage::<1, S>(sys, t, h, t_new, y);
        self.stage::<2, S>(sys, t, h, t_new, y);
        self.stage::<3, S>(sys, t, h, t_new, y);
        self.stage::<4, S>(sys, t, h, t_new, y);
        self.stage::<5, S>(sys, t, h, t_new, y);
        self.stage::<6, S>(sys, t, h, t_new, y);
        let n = self.dim;
        let k: [&[f64]; 7] = std::array::from_fn(|j| &self.k[j][..n]);
        for (i, e) in self.err[..n].iter_mut().enumerate() {
            // Summed in the order j = 0..7 from 0.0, as the step-count snapshots were taken.
            let mut acc = 0.0;
            for j in 0..7 {
                acc += E[j] * k[j][i];
            }
            *e = acc * h;
        }
    }

    /// Stage `J` (1..=6): its argument `y + h Σ_{j<J} a_Jj k_j` (in `y_stage`, or `y_new` for
    /// `J = 6`), then `k[J] = f(t + c_J h, ·)`. The sum runs in the order `j = 0, 1, …, J−1`,
    /// zero coefficients included, so that the result is bit-for-bit that of a plain loop.
    #[inline(always)]
    fn stage<const J: usize, S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        t: f64,
        h: f64,
        t_new: f64,
        y: &[f64],
    ) {
        let n = self.dim;
        let (done, rest) = self.k.split_at_mut(J);
        let a = &A[J];
        let arg = if J == 6 {
            &mut self.y_new[..n]
        } else {
            &mut self.y_stage[..n]
        };
        let y = &y[..n];
        let k: [&[f64]; J] = std::array::from_fn(|j| &done[j][..n]);
        for i in 0..n {
            let mut acc = a[0] * k[0][i];
            for j in 1..J {
                acc += a[j] * k[j][i];
            }
            arg[i] = y[i] + h * acc;
        }
        let ts = if C[J] == 1.0 {
            t_new
        } else {
            (t + C[J] * h).min(t_new)
        };
        sys.rhs(ts, arg, &mut rest[0]);
    }

    /// Scaled RMS norm of `err` with `sc_i = atol_i + rtol * max(|y_i|, |y_new_i|)`, or the first
    /// component where `y_new` or `err` is not finite.
    fn error_norm(&self, y: &[f64]) -> Result<f64, usize> {
        let n = self.dim;
        let rtol = self.config.rtol;
        let (err, atol, y, y_new) = (&self.err[..n], &self.atol[..n], &y[..n], &self.y_new[..n]);
        // One pass: the sum, and whether anything was not finite (then the first offending
        // component is looked up, `y_new` before `err`, as before).
        let mut sum = 0.0;
        let mut finite = true;
        for i in 0..n {
            let (e, yn) = (err[i], y_new[i]);
            finite &= e.is_finite() & yn.is_finite();
            let sk = atol[i] + rtol * y[i].abs().max(yn.abs());
            let r = scaled(e, sk);
            sum += r * r;
        }
        if !finite {
            return Err(first_non_finite(y_new)
                .or_else(|| first_non_finite(err))
                .unwrap_or(0));
        }
        Ok((sum / self.dim as f64).sqrt())
    }

    /// Accept the trial step of size `h`: dense-output coefficients, `y <- y_new`, FSAL swap.
    fn accept(&mut self, h: f64, y: &mut [f64]) {
        self.fill_cont(h, y);
        y.copy_from_slice(&self.y_new);
        self.k.swap(0, 6);
    }

    /// The dense-output coefficients `r0..r4` of the trial step of size `h` from `y`.
    fn fill_cont(&mut self, h: f64, y: &[f64]) {
        let n = self.dim;
        let (r0, rest) = self.cont.split_at_mut(n);
        let (r1, rest) = rest.split_at_mut(n);
        let (r2, rest) = rest.split_at_mut(n);
        let (r3, r4) = rest.split_at_mut(n);
        let k: [&[f64]; 7] = std::array::from_fn(|j| &self.k[j][..n]);
        let (r0, r1, r2, r3, r4) = (
            &mut r0[..n],
            &mut r1[..n],
            &mut r2[..n],
            &mut r3[..n],
            &mut r4[..n],
        );
        let (y_new, y) = (&self.y_new[..n], &y[..n]);
        for i in 0..n {
            let mut acc = 0.0;
            for j in 0..7 {
                acc += D[j] * k[j][i];
            }
            r4[i] = h * acc;
            let y0 = y[i];
            let ydiff = y_new[i] - y0;
            let bspl = h * k[0][i] - ydiff;
            r0[i] = y0;
            r1[i] = ydiff;
            r2[i] = bspl;
            r3[i] = -h * k[6][i] + ydiff - bspl;
        }
    }

    /// Hairer's `HINIT` (order 5), with `k[0] = f(t, y)`; uses `k[1]`, `k[2]` as work space and
    /// one right-hand-side evaluation at `t + h`, `h <= min(h_max, t_end - t)`.
    fn initial_step<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        t: f64,
        t_end: f64,
        y: &[f64],
    ) -> f64 {
        let h_max = self.config.h_max.min(t_end - t);
        let rtol = self.config.rtol;
        let (f0, rest) = self.k.split_at_mut(1);
        let f0 = &f0[0];
        let (f1, rest) = rest.split_at_mut(1);
        let f1 = &mut f1[0];
        let y1 = &mut rest[0];
        let (mut dnf, mut dny) = (0.0, 0.0);
        for ((fi, yi), a) in f0.iter().zip(y).zip(&self.atol) {
            let sk = a + rtol * yi.abs();
            dnf += scaled(*fi, sk).powi(2);
            dny += scaled(*yi, sk).powi(2);
        }
        let mut h = if dnf <= 1e-10 || dny <= 1e-10 {
            1e-6
        } else {
            (dny / dnf).sqrt() * 0.01
        };
        h = h.min(h_max);
        for ((y1i, yi), fi) in y1.iter_mut().zip(y).zip(f0.iter()) {
            *y1i = yi + h * fi;
        }
        sys.rhs((t + h).min(t_end), y1, f1);
        self.stats.rhs_evaluations += 1;
        let mut der2 = 0.0;
        for (((f1i, f0i), yi), a) in f1.iter().zip(f0.iter()).zip(y).zip(&self.atol) {
            let sk = a + rtol * yi.abs();
            der2 += scaled(f1i - f0i, sk).powi(2);
        }
        let der2 = der2.sqrt() / h;
        let der12 = der2.abs().max(dnf.sqrt());
        let h1 = if der12 <= 1e-15 {
            (h * 1e-3).max(1e-6)
        } else {
            (0.01 / der12).powf(0.2)
        };
        let h = (100.0 * h).min(h1).min(h_max);
        if h.is_finite() && h > 0.0 {
            h
        } else {
            1e-6_f64.min(h_max)
        }
    }
}

impl Integrator for Dopri5 {
    fn integrate<S: OdeSystem + ?Sized, O: Observer + ?Sized>(
        &mut self,
        sys: &mut S,
        t0: f64,
        t1: f64,
        y: &mut [f64],
        obs: &mut O,
    ) -> Result<(), SolverError> {
        check_call(self.dim, t0, t1, y)?;
        self.prepare_fsal(sys, t0, y)?;
        let cfg = &self.config;
        let (safety, beta, h_max, h_min) = (cfg.safety, cfg.beta, cfg.h_max, cfg.h_min);
        let (facc1, facc2) = (1.0 / cfg.fac_min, 1.0 / cfg.fac_max);
        let expo1 = 0.2 - beta * 0.75;
        let max_steps = cfg.max_steps;
        let mut h = match (self.h, cfg.h_init) {
            (Some(h), _) => h,
            (None, Some(h)) => h,
            (None, None) => self.initial_step(sys, t0, t1, y),
        }
        .min(h_max);

        // Kink events: the switching functions at the start, and the state of the step being
        // shortened to a kink (`forced`: its size was set by the event, not the controller; the
        // controller's proposal from the shortened step is kept for the next one, which
        // measured fewer rejections than restoring the longer step tried before the event).
        let mut events = EventLocator::reuse(self.events.take(), self.config.events, sys, self.dim);
        if let Some(ev) = events.as_mut() {
            ev.start(sys, t0, y);
        }
        let mut event_retakes = 0u32;
        let mut forced = false;

        let mut t = t0;
        // Index of the last non-finite trial step, while no finite step has followed it.
        let mut pending_non_finite: Option<usize> = None;
        let mut non_finite_retries = 0u32;
        let result = loop {
            let steps = self.stats.accepted_steps + self.stats.rejected_steps;
            if steps >= max_steps {
                break Err(SolverError::TooManySteps { t, steps });
            }
            if h.is_nan() || h <= 0.0 || h < h_min.max(10.0 * f64::EPSILON * t.abs()) {
                break Err(match pending_non_finite {
                    Some(index) => SolverError::NonFinite {
                        t,
                        index,
                        name: None,
                    },
                    None => SolverError::StepSizeTooSmall { t, h },
                });
            }
            let h_unshortened = h;
            let last = if forced {
                t + h >= t1
            } else {
                t + 1.01 * h - t1 > 0.0
            };
            if last {
                h = t1 - t;
            }
            let t_new = if last { t1 } else { t + h };

            self.stages(sys, t, h, t_new, y);
            self.stats.rhs_evaluations += 6;
            let err = match self.error_norm(y) {
                Ok(err) => err,
                Err(index) => {
                    self.stats.rejected_steps += 1;
                    non_finite_retries += 1;
                    if non_finite_retries > MAX_NON_FINITE_RETRIES {
                        break Err(SolverError::NonFinite {
                            t,
                            index,
                            name: None,
                        });
                    }
                    pending_non_finite = Some(index);
                    self.reject = true;
                    forced = false;
                    h *= self.config.fac_min;
                    continue;
                }
            };
            pending_non_finite = None;
            non_finite_retries = 0;

            let fac11 = err.powf(expo1);
            if let Some(ev) = events.as_mut() {
                if ev.check(sys, t_new, &self.y_new) && event_retakes < MAX_EVENT_RETAKES {
                    // A kink inside the step: locate it on the step's continuous extension and
                    // take the step again to end just past it, unless the kink is nearer an
                    // end than `margin` or, for a step that fails the error test, farther than
                    // the retry the controller proposes (which then ends before the kink).
                    self.fill_cont(h, y);
                    let (y_new, cont) = (&self.y_new, &self.cont);
                    let t_star = ev.locate(sys, t, t_new, EVENT_TOL * h, |s, out| {
                        AcceptedStep::new(t, t_new, y_new, cont).interpolate(s, out)
                    });
                    let margin = EVENT_MIN_FRACTION * h;
                    let h_retry = if err <= 1.0 {
                        h
                    } else {
                        h / facc1.min(fac11 / safety)
                    };
                    if t_star > t + margin && t_star < t_new - margin && t_star - t < h_retry {
                        event_retakes += 1;
                        self.event_steps += 1;
                        self.stats.rejected_steps += 1;
                        forced = true;
                        h = t_star - t;
                        continue;
                    }
                }
            }

            // Lund stabilisation; we require fac_min <= h_new / h <= fac_max.
            let fac = (fac11 / self.facold.powf(beta) / safety)
                .min(facc1)
                .max(facc2);
            let mut h_new = h / fac;
            if err <= 1.0 {
                self.facold = err.max(1e-4);
                self.stats.accepted_steps += 1;
                self.accept(h, y);
                if let Some(ev) = events.as_mut() {
                    ev.accept();
                }
                let t_old = t;
                t = t_new;
                h_new = h_new.min(h_max);
                if self.reject {
                    h_new = h_new.min(h);
                }
                if last {
                    // Do not let a step shortened to hit t1 shrink the next call's first step.
                    h_new = h_new.max(h_unshortened).min(h_max);
                }
                forced = false;
                event_retakes = 0;
                self.reject = false;
                h = h_new;
                let step = AcceptedStep::new(t_old, t, y, &self.cont);
                if let ControlFlow::Break(()) = obs.on_step(&step) {
                    break Err(SolverError::Interrupted { t });
                }
                if last {
                    break Ok(());
                }
            } else {
                h /= facc1.min(fac11 / safety);
                self.reject = true;
                forced = false;
                self.stats.rejected_steps += 1;
            }
        };
        self.events = events;
        self.h = Some(h);
        self.remember(t, y);
        result
    }

    fn restart(&mut self) {
        self.fsal_valid = false;
    }

    fn stats(&self) -> Stats {
        self.stats
    }

    fn dim(&self) -> usize {
        self.dim
    }
}

#[cfg(test)]
mod tests {
    use super::super::events::{kinked_config, straddles_kink, Kinked};
    use super::*;

    /// An integration of [`Kinked`] over `[0, 2]`: the steps `(t_old, t)`, the number of them
    /// that straddle the kink (the switching function `y0 − 0.5` of the continuous extension
    /// changes sign between `t_old + m` and `t − m`, `m = EVENT_MIN_FRACTION h`: the steps end
    /// within `m` of the kink of the numerical solution, located on a trial step's extension),
    /// the result and the integrator.
    fn kinked(events: bool) -> (Vec<(f64, f64)>, usize, [f64; 2], Dopri5) {
        let mut solver = Dopri5::new(2, kinked_config(events)).unwrap();
        let mut y = [1.0, 0.0];
        let mut steps = Vec::new();
        let mut straddling = 0;
        let mut obs = |s: &AcceptedStep<'_>| {
            steps.push((s.t_old(), s.t()));
            straddling += usize::from(straddles_kink(s));
            ControlFlow::Continue(())
        };
        solver
            .integrate(&mut Kinked, 0.0, 2.0, &mut y, &mut obs)
            .unwrap();
        (steps, straddling, y, solver)
    }

    #[test]
    fn events_end_a_step_just_past_the_kink() {
        let t_star = 2f64.ln();
        let exact = 0.5 * (2.0 - t_star) + (-2f64).exp() - 0.5;
        let (_, straddling, y, solver) = kinked(false);
        assert_eq!(straddling, 1, "without events one step straddles the kink");
        assert_eq!(solver.event_steps(), 0);
        let error_off = (y[1] - exact).abs();

        let (steps, straddling, y, solver) = kinked(true);
        assert_eq!(straddling, 0, "{steps:?}");
        let events = solver.event_steps();
        assert!((1..=2).contains(&events), "{events} event steps");
        // The step that ends at the event: at the kink of the numerical solution, which is
        // within the solution's error (rtol 1e-6) of the analytic one.
        let (_, t_event) = *steps
            .iter()
            .find(|(_, b)| *b >= t_star - 1e-6)
            .expect("a step ends past the kink");
        assert!(
            (t_event - t_star).abs() < 1e-7,
            "event at {t_event}, kink at {t_star}"
        );
        let error_on = (y[1] - exact).abs();
        assert!(error_on < 1e-7, "{error_on}");
        assert!(error_on < error_off, "{error_on} vs {error_off}");
    }

    /// A system without switching functions integrates bit for bit as without events.
    #[test]
    fn events_without_switching_functions_change_nothing() {
        struct Smooth;
        impl OdeSystem for Smooth {
            fn dim(&self) -> usize {
                1
            }
            fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) {
                dy[0] = -y[0] + t.sin();
            }
        }
        let run = |events| {
            let config = SolverConfig {
                events,
                ..SolverConfig::default()
            };
            let mut solver = Dopri5::new(1, config).unwrap();
            let mut y = [1.0];
            solver
                .integrate(&mut Smooth, 0.0, 3.0, &mut y, &mut ())
                .unwrap();
            (y, solver.stats())
        };
        assert_eq!(run(false), run(true));
    }

    #[test]
    fn tableau_is_consistent() {
        for s in 0..7 {
            let row: f64 = A[s].iter().sum();
            assert!((row - C[s]).abs() < 1e-14, "row {s}");
        }
        let b: f64 = A[6].iter().sum();
        assert!((b - 1.0).abs() < 1e-14);
        // b̂ (4th order) from Hairer's Table 5.2, e = b - b̂.
        let bhat = [
            5179.0 / 57600.0,
            0.0,
            7571.0 / 16695.0,
            393.0 / 640.0,
            -92097.0 / 339200.0,
            187.0 / 2100.0,
            1.0 / 40.0,
        ];
        for i in 0..7 {
            let b5 = if i < 6 { A[6][i] } else { 0.0 };
            assert!((b5 - bhat[i] - E[i]).abs() < 1e-16, "e{i}");
        }
        // The continuous extension is exact for constant derivatives: sum d = 0.
        assert!(D.iter().sum::<f64>().abs() < 1e-12);
        // 5th-order conditions of b: sum b c^q = 1/(q+1).
        for q in 0..5 {
            let s: f64 = (0..6).map(|j| A[6][j] * C[j].powi(q)).sum();
            assert!((s - 1.0 / f64::from(q + 1)).abs() < 1e-14, "q = {q}");
        }
    }
}
