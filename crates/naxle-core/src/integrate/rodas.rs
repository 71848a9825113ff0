//! An adaptive, L-stable Rosenbrock method of order 4 with an embedded error estimate: Hairer
//! and Wanner's RODAS (six stages, stiffly accurate, embedded order 3).
//!
//! For `y' = f(t, y)`, a step `h` from `(t, y)` with `J = ∂f/∂y` at `(t, y)` and `γ = 1/4`
//! solves six linear systems with the one matrix `I − γ h J` (one factorisation per step):
//!
//! ```text
//! (I/(γh) − J) K_i = f(t + α_i h, y + Σ_{j<i} a_ij K_j) + Σ_{j<i} (c_ij / h) K_j + γ_i h f_t
//! y_new = y + Σ m_j K_j,    err = K_6
//! ```
//!
//! (the formulation of Sandu et al.'s Rosenbrock codes, coefficients of RODAS4 from Hairer &
//! Wanner's `rodas.f`). The method is of order 4 only with the exact Jacobian: naxle's robot has
//! the analytic one ([`OdeSystem::jacobian`]); other systems get forward differences. The linear
//! solves use the system's block structure where it declares one ([`OdeSystem::jacobian_blocks`]:
//! the robot's wheels, `integrate::linear`). Stiff modes — the motor-joint torsion, the particle
//! dampers, the slip modes at standstill — no longer limit the step, so the step follows the
//! accuracy asked for.
//!
//! Step control: `err` is the scaled RMS norm of the estimate (as for [`super::Dopri5`]),
//! `h_new = h · clamp(safety · err^(-1/4), fac_min, fac_max)`, no increase right after a
//! rejection; a non-finite trial step or a singular matrix is a rejection with `h · fac_min`.
//! The first step is `h_init`, or `min(0.01 ‖y‖/‖f‖, h_max)` (`10⁻⁶` s when either norm is
//! tiny). The dense output is `rodas.f`'s continuous extension of order 3 built from the stages,
//! `u(t + s h) = (1 − s) y + s (y_new + (1 − s)(Σ d2_j K_j + s Σ d3_j K_j))`: unlike a Hermite
//! interpolant of the end derivatives it does not carry the stiff modes' large derivatives
//! into the step (with steps of tens of milliseconds over the robot's 2 ms torsion period, the
//! Hermite interpolant's energies between the step ends were off by tens of joules). Per step:
//! one Jacobian, one factorisation, six solves and six evaluations of `f` (one more for `f_t`
//! when the system is not autonomous); the last evaluation, at the step's end, is the next
//! step's first stage.
//!
//! # References
//!
//! * E. Hairer, G. Wanner, *Solving Ordinary Differential Equations II: Stiff and
//!   Differential-Algebraic Problems*, 2nd ed., Springer, 1996, Sec. IV.7 (Rosenbrock methods,
//!   RODAS) and the Fortran code `rodas.f`.
//! * A. Sandu, J. G. Verwer, J. G. Blom, E. J. Spee, G. R. Carmichael, F. A. Potra, *Benchmarking
//!   stiff ODE solvers for atmospheric chemistry problems II: Rosenbrock solvers*, Atmos. Environ.
//!   31 (1997) 3459–3472 (the formulation above).

use std::ops::ControlFlow;

use super::events::{EVENT_MIN_FRACTION, EVENT_TOL, MAX_EVENT_RETAKES};
use super::linear::{JacobianSource, ShiftedLu};
use super::{
    check_call, first_non_finite, invalid, start_derivative, AcceptedStep, EventLocator,
    Integrator, Observer, OdeSystem, SolverConfig, SolverError, Stats, Tolerance,
};

/// Stages of RODAS4.
const STAGES: usize = 6;
/// `γ`, the diagonal of the method.
const GAMMA: f64 = 0.25;
/// `α_i`: the stage times `t + α_i h`.
const ALPHA: [f64; STAGES] = [0.0, 0.386, 0.21, 0.63, 1.0, 1.0];
/// `γ_i = Σ_j γ_ij`: the stages' factors of `h f_t`.
const GAMMA_I: [f64; STAGES] = [0.25, -0.1043, 0.1035, -0.036_200_000_000_000_23, 0.0, 0.0];
/// `a_ij` (`j < i`), row by row.
const A: [[f64; STAGES - 1]; STAGES] = [
    [0.0; 5],
    [1.544, 0.0, 0.0, 0.0, 0.0],
    [
        0.946_678_528_081_582_6,
        0.255_701_169_898_328_4,
        0.0,
        0.0,
        0.0,
    ],
    [
        3.314_825_187_068_521,
        2.896_124_015_972_201,
        0.998_641_913_997_781_7,
        0.0,
        0.0,
    ],
    [
        1.221_224_509_226_641,
        6.019_134_481_288_629,
        12.537_083_329_320_87,
        -0.687_886_036_105_895,
        0.0,
    ],
    [
        1.221_224_509_226_641,
        6.019_134_481_288_629,
        12.537_083_329_320_87,
        -0.687_886_036_105_895,
        1.0,
    ],
];
/// `c_ij` (`j < i`), row by row.
const C: [[f64; STAGES - 1]; STAGES] = [
    [0.0; 5],
    [-5.6688, 0.0, 0.0, 0.0, 0.0],
    [
        -2.430_093_356_833_875,
        -0.206_359_915_709_191_5,
        0.0,
        0.0,
        0.0,
    ],
    [
        -0.107_352_905_815_137_5,
        -9.594_562_251_023_355,
        -20.470_286_148_096_16,
        0.0,
        0.0,
    ],
    [
        7.496_443_313_967_647,
        -10.246_804_314_643_52,
        -33.999_903_528_199_05,
        11.708_908_932_061_6,
        0.0,
    ],
    [
        8.083_246_795_921_522,
        -7.981_132_988_064_893,
        -31.521_594_328_743_71,
        16.319_305_431_231_36,
        -6.058_818_238_834_054,
    ],
];
/// `m_j`: the solution's weights (the last row of `a`, and 1 for the last stage: stiffly
/// accurate).
const M: [f64; STAGES] = [
    1.221_224_509_226_641,
    6.019_134_481_288_629,
    12.537_083_329_320_87,
    -0.687_886_036_105_895,
    1.0,
    1.0,
];
/// The continuous extension's `d2_j`, `d3_j` (`j = 1..5`).
const D: [[f64; STAGES - 1]; 2] = [
    [
        10.126_235_083_445_86,
        -7.487_995_877_610_167,
        -34.800_918_615_557_47,
        -7.992_771_707_568_823,
        1.025_137_723_295_662,
    ],
    [
        -0.676_280_339_280_125_3,
        6.087_714_651_680_015,
        16.430_843_208_924_78,
        24.767_225_114_183_86,
        -6.594_389_125_716_872,
    ],
];
/// Retries with a smaller step after a non-finite trial step or a singular matrix, before the
/// integration fails.
const MAX_RETRIES: u32 = 8;

/// The adaptive Rosenbrock integrator RODAS4 (see the [module documentation](self)). All work
/// space (`O(dim²)` for the Jacobian and the dense factors) is allocated by [`Rodas::new`]; an
/// integration allocates nothing.
#[derive(Clone, Debug)]
pub struct Rodas {
    dim: usize,
    config: SolverConfig,
    atol: Vec<f64>,
    /// `f(t, y)` at the current state (valid when `fsal_valid`).
    f0: Vec<f64>,
    /// `f` at the end of the accepted trial step.
    f_new: Vec<f64>,
    /// The stages `K_1..K_6`.
    k: [Vec<f64>; STAGES],
    y_stage: Vec<f64>,
    y_new: Vec<f64>,
    /// `J` at the current state (valid when `jac_fresh`), row-major.
    jac: Vec<f64>,
    ft: Vec<f64>,
    jac_fresh: bool,
    source: JacobianSource,
    lu: ShiftedLu,
    /// Dense-output coefficients of the last accepted step, `4 * dim` ([`AcceptedStep`]'s
    /// layout: `y`, `y_new − y`, `Σ d2_j K_j`, `Σ d3_j K_j`).
    cont: Vec<f64>,
    y_last: Vec<f64>,
    t_last: f64,
    fsal_valid: bool,
    /// Step-size proposal for the next step (`None` before the first call).
    h: Option<f64>,
    reject: bool,
    stats: Stats,
    /// Kink events ([`SolverConfig::events`]): the switching functions and the root finder's
    /// work space, allocated at the first call with events on for a system that has them.
    events: Option<EventLocator>,
    /// Trial steps shortened to end just past a kink (each also counted as rejected).
    event_steps: u64,
}

impl Rodas {
    /// A RODAS4 integrator for systems of dimension `dim` (1..=4096) with the tolerances, step
    /// bounds, step budget, controller factors and kink events of `config` (its `beta` is not
    /// used).
    ///
    /// # Errors
    /// [`SolverError::InvalidConfig`] for a bad `dim` or when [`SolverConfig::validate`] fails.
    pub fn new(dim: usize, config: SolverConfig) -> Result<Self, SolverError> {
        if dim == 0 || dim > 4096 {
            return Err(invalid("dim", dim, "must lie in 1..=4096"));
        }
        config.validate(dim)?;
        let atol = match &config.atol {
            Tolerance::Scalar(a) => vec![*a; dim],
            Tolerance::PerComponent(v) => v.clone(),
        };
        let zeros = || vec![0.0; dim];
        Ok(Rodas {
            dim,
            config,
            atol,
            f0: zeros(),
            f_new: zeros(),
            k: std::array::from_fn(|_| zeros()),
            y_stage: zeros(),
            y_new: zeros(),
            jac: vec![0.0; dim * dim],
            ft: zeros(),
            jac_fresh: false,
            source: JacobianSource::new(dim),
            lu: ShiftedLu::new(dim),
            cont: vec![0.0; 4 * dim],
            y_last: zeros(),
            t_last: f64::NAN,
            fsal_valid: false,
            h: None,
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

    /// Difference `f` for the Jacobian even where the system has its own
    /// ([`OdeSystem::jacobian`]): for comparisons (the method then loses its order).
    pub fn with_finite_differences(mut self) -> Self {
        self.source.use_system = false;
        self
    }

    /// Jacobians evaluated so far (one per accepted step, plus the retries after a failed
    /// evaluation).
    pub fn jacobian_evaluations(&self) -> u64 {
        self.source.evaluations
    }

    /// The controller settings.
    pub fn config(&self) -> &SolverConfig {
        &self.config
    }

    /// Resets the statistics, and with them the step budget `max_steps`.
    pub fn reset_stats(&mut self) {
        self.stats = Stats::default();
    }

    /// The first step: `min(0.01 ‖y‖ / ‖f‖, h_max, t_end − t)` in the scaled norms.
    fn initial_step(&self, t: f64, t_end: f64, y: &[f64]) -> f64 {
        let rtol = self.config.rtol;
        let (mut dnf, mut dny) = (0.0, 0.0);
        for ((fi, yi), a) in self.f0.iter().zip(y).zip(&self.atol) {
            let sk = a + rtol * yi.abs();
            if sk > 0.0 {
                dnf += (fi / sk).powi(2);
                dny += (yi / sk).powi(2);
            }
        }
        let h = if dnf <= 1e-10 || dny <= 1e-10 {
            1e-6
        } else {
            (dny / dnf).sqrt() * 0.01
        };
        let h = h.min(self.config.h_max).min(t_end - t);
        if h.is_finite() && h > 0.0 {
            h
        } else {
            1e-6_f64.min(t_end - t)
        }
    }

    /// The six stages of a trial step of size `h` from `(t, y)` into `y_new` and `k[5]` (the
    /// error estimate), with `f0`, `jac`, `ft` at `(t, y)`. Returns the first non-finite
    /// component, or `usize::MAX` for a singular matrix.
    fn trial<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        t: f64,
        h: f64,
        y: &[f64],
    ) -> Result<(), usize> {
        let n = self.dim;
        let gh = GAMMA * h;
        self.lu.factorise(&self.jac, -gh).map_err(|_| usize::MAX)?;
        for i in 0..STAGES {
            let (done, rest) = self.k.split_at_mut(i);
            let ki = &mut rest[0];
            if i == 0 {
                ki.copy_from_slice(&self.f0);
            } else {
                self.y_stage.copy_from_slice(y);
                for (j, kj) in done.iter().enumerate() {
                    let a = A[i][j];
                    if a != 0.0 {
                        for (ys, kv) in self.y_stage.iter_mut().zip(kj) {
                            *ys += a * kv;
                        }
                    }
                }
                sys.rhs(t + ALPHA[i] * h, &self.y_stage, ki);
                self.stats.rhs_evaluations += 1;
                if let Some(bad) = first_non_finite(ki) {
                    return Err(bad);
                }
            }
            for (j, kj) in done.iter().enumerate() {
                let c = C[i][j] / h;
                for (kv, kjv) in ki.iter_mut().zip(kj) {
                    *kv += c * kjv;
                }
            }
            let g = GAMMA_I[i] * h;
            if g != 0.0 {
                for (kv, d) in ki.iter_mut().zip(&self.ft) {
                    *kv += g * d;
                }
            }
            // (I/(γh) − J) K = r  ⇔  (I − γ h J) K = γ h r.
            for kv in ki.iter_mut() {
                *kv *= gh;
            }
            self.lu.solve(ki);
        }
        for i in 0..n {
            let mut acc = y[i];
            for (m, kj) in M.iter().zip(&self.k) {
                acc += m * kj[i];
            }
            self.y_new[i] = acc;
        }
        match first_non_finite(&self.y_new).or_else(|| first_non_finite(&self.k[STAGES - 1])) {
            Some(bad) => Err(bad),
            None => Ok(()),
        }
    }

    /// The continuous extension of the accepted trial step from `y`.
    fn fill_cont(&mut self, y: &[f64]) {
        let n = self.dim;
        let (r0, rest) = self.cont.split_at_mut(n);
        let (r1, rest) = rest.split_at_mut(n);
        let (r2, r3) = rest.split_at_mut(n);
        for i in 0..n {
            r0[i] = y[i];
            r1[i] = self.y_new[i] - y[i];
            let (mut d2, mut d3) = (0.0, 0.0);
            for j in 0..STAGES - 1 {
                d2 += D[0][j] * self.k[j][i];
                d3 += D[1][j] * self.k[j][i];
            }
            r2[i] = d2;
            r3[i] = d3;
        }
    }

    /// The scaled RMS norm of the estimate `k[5]`.
    fn error_norm(&self, y: &[f64]) -> f64 {
        let rtol = self.config.rtol;
        let mut sum = 0.0;
        for i in 0..self.dim {
            let e = self.k[STAGES - 1][i];
            let sk = self.atol[i] + rtol * y[i].abs().max(self.y_new[i].abs());
            if e != 0.0 {
                sum += (e / sk).powi(2);
            }
        }
        (sum / self.dim as f64).sqrt()
    }
}

impl Integrator for Rodas {
    fn integrate<S: OdeSystem + ?Sized, O: Observer + ?Sized>(
        &mut self,
        sys: &mut S,
        t0: f64,
        t1: f64,
        y: &mut [f64],
        obs: &mut O,
    ) -> Result<(), SolverError> {
        check_call(self.dim, t0, t1, y)?;
        self.source.learn(sys, &mut self.lu);
        if !(self.fsal_valid && t0 == self.t_last && y == self.y_last.as_slice()) {
            self.fsal_valid = false;
            self.jac_fresh = false;
            start_derivative(sys, t0, y, &mut self.f0, &mut self.stats)?;
        }
        let cfg = &self.config;
        let (safety, h_max, h_min) = (cfg.safety, cfg.h_max, cfg.h_min);
        let (fac_min, fac_max, max_steps) = (cfg.fac_min, cfg.fac_max, cfg.max_steps);
        let mut h = match (self.h, cfg.h_init) {
            (Some(h), _) => h,
            (None, Some(h)) => h,
            (None, None) => self.initial_step(t0, t1, y),
        }
        .min(h_max);
        // Kink events, as in `Dopri5`: the switching functions at the start; a step shortened
        // to a kink is `forced` (its size set by the event, not the controller). A retake keeps
        // the Jacobian of the step's start and refactors only the shifted matrix.
        let mut events = EventLocator::reuse(self.events.take(), self.config.events, sys, self.dim);
        if let Some(ev) = events.as_mut() {
            ev.start(sys, t0, y);
        }
        let (mut event_retakes, mut forced) = (0u32, false);
        let mut t = t0;
        let mut retries = 0u32;
        let mut pending: Option<usize> = None;
        let result = loop {
            let steps = self.stats.accepted_steps + self.stats.rejected_steps;
            if steps >= max_steps {
                break Err(SolverError::TooManySteps { t, steps });
            }
            if h.is_nan() || h <= 0.0 || h < h_min.max(10.0 * f64::EPSILON * t.abs()) {
                break Err(match pending {
                    Some(index) => SolverError::NonFinite {
                        t,
                        index,
                        name: None,
                    },
                    None => SolverError::StepSizeTooSmall { t, h },
                });
            }
            if !self.jac_fresh {
                if let Err(index) = self.source.evaluate(
                    sys,
                    t,
                    y,
                    &self.f0,
                    &mut self.jac,
                    &mut self.ft,
                    &mut self.stats,
                ) {
                    break Err(SolverError::NonFinite {
                        t,
                        index,
                        name: None,
                    });
                }
                self.jac_fresh = true;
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
            let trial = self.trial(sys, t, h, y).and_then(|()| {
                sys.rhs(t_new, &self.y_new, &mut self.f_new);
                self.stats.rhs_evaluations += 1;
                first_non_finite(&self.f_new).map_or(Ok(()), Err)
            });
            if let Err(index) = trial {
                self.stats.rejected_steps += 1;
                retries += 1;
                if retries > MAX_RETRIES {
                    break Err(if index == usize::MAX {
                        SolverError::StepSizeTooSmall { t, h }
                    } else {
                        SolverError::NonFinite {
                            t,
                            index,
                            name: None,
                        }
                    });
                }
                pending = (index != usize::MAX).then_some(index);
                self.reject = true;
                forced = false;
                h *= fac_min;
                continue;
            }
            pending = None;
            retries = 0;
            let err = self.error_norm(y);
            let fac = (safety * err.max(1e-10).powf(-0.25)).clamp(fac_min, fac_max);
            if let Some(ev) = events.as_mut() {
                if ev.check(sys, t_new, &self.y_new) && event_retakes < MAX_EVENT_RETAKES {
                    // A kink inside the step: located on the trial's continuous extension, the
                    // step is taken again to end just past it (unless the kink lies within
                    // `margin` of an end, or, for a failed step, beyond the controller's retry).
                    self.fill_cont(y);
                    let (y_new, cont) = (&self.y_new, &self.cont);
                    let t_star = ev.locate(sys, t, t_new, EVENT_TOL * h, |s, out| {
                        AcceptedStep::new(t, t_new, y_new, cont).interpolate(s, out)
                    });
                    let margin = EVENT_MIN_FRACTION * h;
                    let h_retry = if err <= 1.0 { h } else { h * fac.min(1.0) };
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
            if err <= 1.0 {
                self.stats.accepted_steps += 1;
                if let Some(ev) = events.as_mut() {
                    ev.accept();
                }
                (event_retakes, forced) = (0, false);
                self.fill_cont(y);
                y.copy_from_slice(&self.y_new);
                std::mem::swap(&mut self.f0, &mut self.f_new);
                self.jac_fresh = false;
                let t_old = t;
                t = t_new;
                let mut h_new = (h * fac).min(h_max);
                if self.reject {
                    h_new = h_new.min(h);
                }
                if last {
                    h_new = h_new.max(h_unshortened).min(h_max);
                }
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
                self.stats.rejected_steps += 1;
                self.reject = true;
                forced = false;
                h *= fac.min(1.0);
            }
        };
        self.events = events;
        self.h = Some(h);
        self.y_last.copy_from_slice(y);
        self.t_last = t;
        // After a failure `f0` still belongs to the last accepted state.
        self.fsal_valid = true;
        result
    }

    /// Forgets the FSAL derivative and the Jacobian: the next call evaluates both anew.
    fn restart(&mut self) {
        self.fsal_valid = false;
        self.jac_fresh = false;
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
    use super::*;

    /// Prothero–Robinson, `y' = λ (y − cos t) − sin t`, exact `y = cos t` from `y(0) = 1`;
    /// analytic Jacobian `λ`; non-autonomous.
    struct Prothero(f64);

    impl OdeSystem for Prothero {
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) {
            dy[0] = self.0 * (y[0] - t.cos()) - t.sin();
        }
        fn jacobian(&mut self, _t: f64, _y: &[f64], jac: &mut [f64]) -> Option<bool> {
            jac[0] = self.0;
            Some(true)
        }
    }

    /// A nonlinear, non-stiff test: the pendulum `θ'' = −sin θ` (autonomous, differenced
    /// Jacobian).
    struct Pendulum;

    impl OdeSystem for Pendulum {
        fn dim(&self) -> usize {
            2
        }
        fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) {
            dy[0] = y[1];
            dy[1] = -y[0].sin();
        }
        fn is_autonomous(&self) -> bool {
            true
        }
    }

    fn config(rtol: f64, atol: f64) -> SolverConfig {
        SolverConfig {
            rtol,
            atol: Tolerance::Scalar(atol),
            ..SolverConfig::default()
        }
    }

    #[test]
    fn the_tableau_is_consistent() {
        // To first order in h, K_i = b_i h f with b_i = γ (1 + Σ_j c_ij b_j): the stage times
        // are α_i = Σ_j a_ij b_j, the solution is consistent (Σ m_j b_j = 1) and the error
        // estimate K_6 vanishes at first order (b_6 = 0). Catches a mistyped coefficient.
        let mut b = [0.0; STAGES];
        for i in 0..STAGES {
            b[i] = GAMMA * (1.0 + (0..i).map(|j| C[i][j] * b[j]).sum::<f64>());
            let alpha: f64 = (0..i).map(|j| A[i][j] * b[j]).sum();
            assert!((alpha - ALPHA[i]).abs() < 1e-14, "stage {i}: {alpha}");
        }
        let consistency: f64 = M.iter().zip(&b).map(|(m, b)| m * b).sum();
        assert!((consistency - 1.0).abs() < 1e-14, "{consistency}");
        assert!(b[STAGES - 1].abs() < 1e-14, "{}", b[STAGES - 1]);
        // Stiffly accurate: the solution is the last stage's argument plus K_6.
        for j in 0..STAGES - 1 {
            assert_eq!(A[STAGES - 1][j], M[j]);
        }
    }

    #[test]
    fn fourth_order_at_fixed_steps_on_a_smooth_problem() {
        // The local error of a step from rest must scale as h^5: with tolerances so loose that
        // every step is accepted, halve a single step and compare.
        let run = |h: f64| {
            let mut m = Rodas::new(
                2,
                SolverConfig {
                    h_init: Some(h),
                    h_max: h,
                    ..config(1e3, 1e3)
                },
            )
            .unwrap();
            let mut y = [1.0, 0.0];
            m.integrate(&mut Pendulum, 0.0, 1.0, &mut y, &mut ())
                .unwrap();
            y
        };
        let reference = {
            let mut m = Rodas::new(2, config(1e-12, 1e-14)).unwrap();
            let mut y = [1.0, 0.0];
            m.integrate(&mut Pendulum, 0.0, 1.0, &mut y, &mut ())
                .unwrap();
            y
        };
        let err = |h: f64| {
            let y = run(h);
            (y[0] - reference[0]).hypot(y[1] - reference[1])
        };
        let (e1, e2) = (err(0.1), err(0.05));
        let order = (e1 / e2).log2();
        assert!(
            order > 3.5 && order < 5.0,
            "observed order {order} ({e1:e}, {e2:e})"
        );
    }

    #[test]
    fn meets_its_tolerance_on_a_stiff_problem_at_steps_far_beyond_explicit_limits() {
        let mut steps = Vec::new();
        for lambda in [-1e3, -1e6] {
            let mut m = Rodas::new(1, config(1e-6, 1e-9)).unwrap();
            let mut y = [1.0];
            let mut max_err = 0.0_f64;
            let mut obs = |s: &AcceptedStep<'_>| {
                max_err = max_err.max((s.y()[0] - s.t().cos()).abs());
                ControlFlow::Continue(())
            };
            m.integrate(&mut Prothero(lambda), 0.0, 10.0, &mut y, &mut obs)
                .unwrap();
            assert!(max_err < 1e-5, "λ = {lambda}: max error {max_err:e}");
            // One Jacobian per accepted step (a rejection reuses it).
            assert_eq!(m.jacobian_evaluations(), m.stats().accepted_steps);
            steps.push(m.stats().accepted_steps);
        }
        // The step follows the accuracy, not the stiffness: an explicit method would need
        // |λ| h < ~3, more than 3 000 steps at λ = −10³ and 3 million at λ = −10⁶.
        assert!(steps[0] < 1000, "{steps:?}");
        assert!(steps[1] as f64 <= 1.2 * steps[0] as f64, "{steps:?}");
    }

    #[test]
    fn tighter_tolerances_give_smaller_errors_and_dense_output_interpolates() {
        let mut errs = Vec::new();
        for rtol in [1e-4, 1e-7, 1e-10] {
            let mut m = Rodas::new(2, config(rtol, rtol * 1e-2)).unwrap();
            let mut y = [1.0, 0.0];
            let mut reference = Rodas::new(2, config(1e-13, 1e-15)).unwrap();
            let mut yr = [1.0, 0.0];
            reference
                .integrate(&mut Pendulum, 0.0, 5.0, &mut yr, &mut ())
                .unwrap();
            let mut ends_ok = true;
            let mut obs = |s: &AcceptedStep<'_>| {
                let mut out = [0.0; 2];
                s.interpolate(s.t(), &mut out);
                ends_ok &= (out[0] - s.y()[0]).abs() < 1e-14 && (out[1] - s.y()[1]).abs() < 1e-14;
                s.interpolate(s.t_old(), &mut out);
                ends_ok &= (out[0] - s.y_old()[0]).abs() < 1e-15;
                ControlFlow::Continue(())
            };
            m.integrate(&mut Pendulum, 0.0, 5.0, &mut y, &mut obs)
                .unwrap();
            assert!(ends_ok);
            errs.push((y[0] - yr[0]).hypot(y[1] - yr[1]));
        }
        assert!(
            errs[0] > 10.0 * errs[1] && errs[1] > 10.0 * errs[2],
            "{errs:?}"
        );
        assert!(errs[1] < 1e-5, "{errs:?}");
    }

    #[test]
    fn bad_settings_budgets_and_non_finite_states_are_errors() {
        assert!(matches!(
            Rodas::new(0, SolverConfig::default()),
            Err(SolverError::InvalidConfig { name: "dim", .. })
        ));
        assert!(matches!(
            Rodas::new(1, config(-1.0, 0.0)),
            Err(SolverError::InvalidConfig { name: "rtol", .. })
        ));
        let mut m = Rodas::new(
            1,
            SolverConfig {
                max_steps: 3,
                ..config(1e-10, 1e-12)
            },
        )
        .unwrap();
        let mut y = [1.0];
        let e = m
            .integrate(&mut Prothero(-1.0), 0.0, 10.0, &mut y, &mut ())
            .unwrap_err();
        assert!(
            matches!(e, SolverError::TooManySteps { steps: 3, .. }),
            "{e}"
        );
        let mut m = Rodas::new(1, SolverConfig::default()).unwrap();
        let mut y = [f64::NAN];
        let e = m
            .integrate(&mut Prothero(-1.0), 0.0, 1.0, &mut y, &mut ())
            .unwrap_err();
        assert!(matches!(e, SolverError::NonFinite { index: 0, .. }), "{e}");
    }

    /// Kink events: with them no accepted step straddles the kink of [`Kinked`] (its switching
    /// function on a step's continuous extension keeps its sign between `t_old + m` and `t − m`,
    /// `m = EVENT_MIN_FRACTION h`) and a step ends at the kink; without them one step straddles
    /// it.
    #[test]
    fn events_end_a_step_just_past_the_kink() {
        use super::super::events::{kinked_config, straddles_kink, Kinked};
        let run = |events| {
            let mut solver = Rodas::new(2, kinked_config(events)).unwrap();
            let mut y = [1.0, 0.0];
            let (mut straddling, mut ends) = (0, Vec::new());
            let mut obs = |s: &AcceptedStep<'_>| {
                straddling += usize::from(straddles_kink(s));
                ends.push(s.t());
                ControlFlow::Continue(())
            };
            solver
                .integrate(&mut Kinked, 0.0, 2.0, &mut y, &mut obs)
                .unwrap();
            (straddling, ends, y, solver.event_steps())
        };
        let t_star = 2f64.ln();
        let exact = 0.5 * (2.0 - t_star) + (-2f64).exp() - 0.5;
        let (straddling, _, y_off, steps) = run(false);
        assert_eq!(
            (straddling, steps),
            (1, 0),
            "without events one step straddles"
        );
        let (straddling, ends, y_on, steps) = run(true);
        assert_eq!(straddling, 0, "{ends:?}");
        assert!((1..=3).contains(&steps), "{steps} event steps");
        assert!(
            ends.iter().any(|t| (t - t_star).abs() < 1e-6),
            "no step ends at the kink {t_star}: {ends:?}"
        );
        // Both meet the tolerance (RODAS's error estimate already caught the kink's error).
        for (y, what) in [(y_off, "without"), (y_on, "with")] {
            let e = (y[1] - exact).abs();
            assert!(e < 1e-6, "error {what} events: {e:e}");
        }
    }
}
