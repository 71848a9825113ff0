//! Fixed-step, L-stable, linearly implicit (Rosenbrock) methods: the two-stage ROS2 of order 2
//! and the linearly implicit Euler method of order 1.
//!
//! For `y' = f(y)` and a step `h`, with `J ≈ ∂f/∂y` at `y_n`, ROS2 ([`Scheme::Ros2`], `γ = 1 +
//! 1/√2`) is
//!
//! ```text
//! (I − γ h J) k₁ = f(y_n)
//! (I − γ h J) k₂ = f(y_n + h k₁) − 2 k₁
//! y_{n+1} = y_n + h (3/2 k₁ + 1/2 k₂)
//! ```
//!
//! and the linearly implicit Euler method ([`Scheme::Euler`]) is its first stage with `γ = 1`:
//! `(I − h J) k₁ = f(y_n)`, `y_{n+1} = y_n + h k₁`.
//!
//! ROS2 is of order 2 for *any* matrix `J` (a W-method), so a finite-difference Jacobian costs no
//! order; both are L-stable with the exact Jacobian: stiff modes (the motor-joint torsion, the
//! particle dampers, the slip modes at standstill) are damped at any step instead of limiting it,
//! which is what a real-time or reinforcement-learning loop at a fixed `dt` of milliseconds needs.
//! The difference shows on non-smooth systems at large steps: ROS2 is the accurate one (second
//! order where the right-hand side is smooth), but a step that crosses a switch of the traction
//! law with the Jacobian of the other side can add energy; the Euler method damps more, is only
//! first-order accurate, and in naxle's measurements never added energy (docs/performance.md).
//! No Newton iteration: two right-hand-side evaluations and two solves with `I − γ h J` per
//! ROS2 step, one and one per Euler step. The Jacobian is the system's own where it has one
//! ([`OdeSystem::jacobian`]: naxle's robot has the analytic one of `crate::jacobian`), else a
//! forward difference, one evaluation per column; columns that [`OdeSystem::enters_rhs`] marks
//! as not entering `f` are skipped (zero). Since the order holds
//! for any `J`, the Jacobian may be kept for `jacobian_every` steps (and across calls: a new
//! segment's input changes it little); its LU factors are kept while `h` and `J` are unchanged,
//! so a step with a kept Jacobian costs two evaluations and two triangular solves. A kept
//! Jacobian trades some stability near the switches of a non-smooth system for speed; the
//! default recomputes it every step.
//!
//! The dense output is the cubic Hermite interpolant of the step's end values and derivatives
//! (as for [`super::Rk4`]); the derivative at a step's end is the next step's `f(y_n)`.
//!
//! A non-autonomous system gets the time derivative `f_t = ∂f/∂t` (a forward difference, one
//! more evaluation per step) as the method on the system augmented by `t' = 1` prescribes:
//! `+ γ h f_t` on the first stage's right-hand side, `− γ h f_t` on the second's. Without it the
//! method loses its accuracy on stiff forced problems. Systems that declare themselves
//! autonomous ([`OdeSystem::is_autonomous`]: naxle's robot, whose inputs are held over a
//! segment) skip it.
//!
//! # Reference
//!
//! J. G. Verwer, E. J. Spee, J. G. Blom, W. Hundsdorfer, *A second-order Rosenbrock method
//! applied to photochemical dispersion problems*, SIAM J. Sci. Comput. 20 (1999) 1456–1480,
//! Sec. 2 (the method, its W-method order and L-stability).

use super::linear::{JacobianSource, ShiftedLu};
use super::{
    check_call, first_non_finite, fixed_grid, hermite, invalid, start_derivative, FixedStep,
    Integrator, Observer, OdeSystem, SolverError, Stats,
};

/// `γ = 1 + 1/√2`: ROS2's L-stable choice.
const GAMMA: f64 = 1.0 + std::f64::consts::FRAC_1_SQRT_2;

/// Which linearly implicit formula a [`Rosenbrock`] integrator steps with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scheme {
    /// The two-stage ROS2 of Verwer et al., order 2, L-stable (`γ = 1 + 1/√2`).
    Ros2,
    /// The linearly implicit Euler method, order 1, L-stable.
    Euler,
}

impl Scheme {
    /// The diagonal coefficient `γ` of `I − γ h J`.
    fn gamma(self) -> f64 {
        match self {
            Scheme::Ros2 => GAMMA,
            Scheme::Euler => 1.0,
        }
    }
}

/// A fixed-step linearly implicit method ([`Scheme::Ros2`] or [`Scheme::Euler`]) with a
/// finite-difference Jacobian (see the [module documentation](self)). All work space (`O(dim²)`
/// for the matrix) is allocated by the constructor; a step allocates nothing.
#[derive(Clone, Debug)]
pub struct Rosenbrock {
    scheme: Scheme,
    dim: usize,
    dt: f64,
    max_steps: u64,
    /// `f(t, y)` at the current state.
    f0: Vec<f64>,
    /// `f` at the end of the last trial step.
    f_new: Vec<f64>,
    k1: Vec<f64>,
    k2: Vec<f64>,
    y_stage: Vec<f64>,
    y_new: Vec<f64>,
    /// Recompute the Jacobian every this many steps (>= 1).
    jacobian_every: u32,
    /// The Jacobian `∂f/∂y`, row-major (valid when `jac_age` is `Some`).
    jac: Vec<f64>,
    /// Steps taken with the current Jacobian; `None`: no valid Jacobian.
    jac_age: Option<u32>,
    /// The factors of `I − γ h J` (block-structured where the system declares blocks,
    /// [`OdeSystem::jacobian_blocks`]) for `h = lu_h` (NaN: none).
    lu: ShiftedLu,
    lu_h: f64,
    /// Where the Jacobian comes from (the system's own, or differences).
    source: JacobianSource,
    /// `∂f/∂t` with the Jacobian (zero for an autonomous system).
    ft: Vec<f64>,
    /// Hermite coefficients of the last accepted step, `4 * dim`.
    cont: Vec<f64>,
    y_last: Vec<f64>,
    t_last: f64,
    fsal_valid: bool,
    stats: Stats,
}

impl Rosenbrock {
    /// An integrator of `scheme` for systems of dimension `dim` (>= 1, at most 4096) with step
    /// `dt` (finite, > 0), failing with [`SolverError::TooManySteps`] once `max_steps` (>= 1)
    /// steps have been taken over all calls.
    ///
    /// # Errors
    /// [`SolverError::InvalidConfig`] for a bad `dim`, `dt` or `max_steps`.
    pub fn with_max_steps(
        scheme: Scheme,
        dim: usize,
        dt: f64,
        max_steps: u64,
    ) -> Result<Self, SolverError> {
        Self::with_jacobian_every(scheme, dim, dt, max_steps, 1)
    }

    /// Like [`Rosenbrock::with_max_steps`], recomputing the Jacobian every `jacobian_every`
    /// (>= 1) steps (see the [module documentation](self)).
    ///
    /// # Errors
    /// [`SolverError::InvalidConfig`] for a bad `dim`, `dt`, `max_steps` or `jacobian_every`.
    pub fn with_jacobian_every(
        scheme: Scheme,
        dim: usize,
        dt: f64,
        max_steps: u64,
        jacobian_every: u32,
    ) -> Result<Self, SolverError> {
        if jacobian_every < 1 {
            return Err(invalid("jacobian_every", jacobian_every, "must be >= 1"));
        }
        if dim == 0 || dim > 4096 {
            return Err(invalid("dim", dim, "must lie in 1..=4096"));
        }
        if !(dt.is_finite() && dt > 0.0) {
            return Err(invalid("dt", dt, "must be finite and > 0"));
        }
        if max_steps < 1 {
            return Err(invalid("max_steps", max_steps, "must be >= 1"));
        }
        let zeros = || vec![0.0; dim];
        Ok(Rosenbrock {
            scheme,
            dim,
            dt,
            max_steps,
            f0: zeros(),
            f_new: zeros(),
            k1: zeros(),
            k2: zeros(),
            y_stage: zeros(),
            y_new: zeros(),
            jacobian_every,
            jac: vec![0.0; dim * dim],
            jac_age: None,
            lu: ShiftedLu::new(dim),
            lu_h: f64::NAN,
            source: JacobianSource::new(dim),
            ft: zeros(),
            cont: vec![0.0; 4 * dim],
            y_last: zeros(),
            t_last: f64::NAN,
            fsal_valid: false,
            stats: Stats::default(),
        })
    }

    /// Difference `f` for the Jacobian even where the system has its own
    /// ([`OdeSystem::jacobian`]): for comparisons.
    pub fn with_finite_differences(mut self) -> Self {
        self.source.use_system = false;
        self
    }

    /// The number of Jacobians evaluated since construction (each costs `dim` evaluations of
    /// `f` when differenced; the `rhs_evaluations` of [`Integrator::stats`] count those).
    pub fn jacobian_evaluations(&self) -> u64 {
        self.source.evaluations
    }

    /// The step size.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// The formula.
    pub fn scheme(&self) -> Scheme {
        self.scheme
    }

    /// Reset the statistics, and with them the step budget `max_steps`.
    pub fn reset_stats(&mut self) {
        self.stats = Stats::default();
    }

    /// Make `f0 = f(t, y)`, reusing it when `(t, y)` is exactly where the last call ended.
    fn prepare_fsal<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        t: f64,
        y: &[f64],
    ) -> Result<(), SolverError> {
        self.source.learn(sys, &mut self.lu);
        if self.fsal_valid && t == self.t_last && y == self.y_last.as_slice() {
            return Ok(());
        }
        self.fsal_valid = false;
        start_derivative(sys, t, y, &mut self.f0, &mut self.stats)
    }

    /// Makes `lu` the factors of `I − γ h J` for this step: a new forward-difference `J` at
    /// `(t, y)` (`f0 = f(t, y)`) when the kept one is too old or absent (using `y_stage` and
    /// `f_new` as scratch), a new factorisation when `J` or `h` changed. Returns the first
    /// non-finite component (of a perturbed derivative, or the column of a singular pivot).
    fn factorise<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        t: f64,
        h: f64,
        y: &[f64],
    ) -> Result<(), usize> {
        let fresh = match self.jac_age {
            Some(age) if age < self.jacobian_every => false,
            _ => {
                self.jacobian(sys, t, y)?;
                true
            }
        };
        // The steps of a grid differ from `dt` by round-off: that needs no new factorisation.
        let same_h = (h - self.lu_h).abs() <= 1e-9 * h;
        if fresh || !same_h {
            self.lu_h = f64::NAN;
            self.lu.factorise(&self.jac, -self.scheme.gamma() * h)?;
            self.lu_h = h;
        }
        self.jac_age = self.jac_age.map(|a| a + 1);
        Ok(())
    }

    /// `jac = ∂f/∂y` and `ft = ∂f/∂t` at `(t, y)` ([`JacobianSource::evaluate`]).
    fn jacobian<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        t: f64,
        y: &[f64],
    ) -> Result<(), usize> {
        self.jac_age = None;
        self.source.evaluate(
            sys,
            t,
            y,
            &self.f0,
            &mut self.jac,
            &mut self.ft,
            &mut self.stats,
        )?;
        self.jac_age = Some(0);
        Ok(())
    }

    /// One step of size `h` from `(t, y)` (with `f0 = f(t, y)`) to `t_new`; on success `y_new`
    /// and `f_new = f(t_new, y_new)` are finite. Returns the first non-finite component otherwise.
    fn step<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        t: f64,
        h: f64,
        t_new: f64,
        y: &[f64],
    ) -> Result<(), usize> {
        self.factorise(sys, t, h, y)?;
        let c = self.scheme.gamma() * h;
        for ((k1, f0), ft) in self.k1.iter_mut().zip(&self.f0).zip(&self.ft) {
            *k1 = f0 + c * ft;
        }
        self.lu.solve(&mut self.k1);
        if self.scheme == Scheme::Euler {
            for ((yn, yi), k) in self.y_new.iter_mut().zip(y).zip(&self.k1) {
                *yn = yi + h * k;
            }
            return self.finish(sys, t_new);
        }
        for ((ys, yi), k) in self.y_stage.iter_mut().zip(y).zip(&self.k1) {
            *ys = yi + h * k;
        }
        sys.rhs(t_new, &self.y_stage, &mut self.k2);
        self.stats.rhs_evaluations += 1;
        for ((k2, k1), ft) in self.k2.iter_mut().zip(&self.k1).zip(&self.ft) {
            *k2 -= 2.0 * k1 + c * ft;
        }
        self.lu.solve(&mut self.k2);
        for (i, yn) in self.y_new.iter_mut().enumerate() {
            *yn = y[i] + h * (1.5 * self.k1[i] + 0.5 * self.k2[i]);
        }
        self.finish(sys, t_new)
    }

    /// Checks `y_new` and evaluates `f_new = f(t_new, y_new)`.
    fn finish<S: OdeSystem + ?Sized>(&mut self, sys: &mut S, t_new: f64) -> Result<(), usize> {
        if let Some(i) = first_non_finite(&self.y_new) {
            return Err(i);
        }
        sys.rhs(t_new, &self.y_new, &mut self.f_new);
        self.stats.rhs_evaluations += 1;
        match first_non_finite(&self.f_new) {
            Some(i) => Err(i),
            None => Ok(()),
        }
    }

    /// Accept the step: Hermite coefficients, `y <- y_new`, `f0 <- f(t_new, y_new)`.
    fn accept(&mut self, h: f64, y: &mut [f64]) {
        hermite(&mut self.cont, h, y, &self.y_new, &self.f0, &self.f_new);
        y.copy_from_slice(&self.y_new);
        std::mem::swap(&mut self.f0, &mut self.f_new);
    }
}

impl FixedStep for Rosenbrock {
    fn grid(&self) -> (f64, u64) {
        (self.dt, self.max_steps)
    }

    fn stats_mut(&mut self) -> &mut Stats {
        &mut self.stats
    }

    fn advance<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        t: f64,
        h: f64,
        t_new: f64,
        y: &mut [f64],
    ) -> Result<(), usize> {
        if let Err(index) = self.step(sys, t, h, t_new, y) {
            // A retry (a shorter step, other inputs) starts with a new Jacobian.
            self.jac_age = None;
            return Err(index);
        }
        self.accept(h, y);
        Ok(())
    }

    fn dense(&self) -> &[f64] {
        &self.cont
    }
}

impl Integrator for Rosenbrock {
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
        let (result, t) = fixed_grid(self, sys, t0, t1, y, obs);
        self.y_last.copy_from_slice(y);
        self.t_last = t;
        // After a failed step `f0` still belongs to the last accepted state.
        self.fsal_valid = true;
        result
    }

    /// Forgets the FSAL derivative; the Jacobian is kept for the rest of its `jacobian_every`
    /// steps (with the default 1 it is recomputed at the next step anyway).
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
    use super::*;
    use crate::integrate::AcceptedStep;
    use std::ops::ControlFlow;

    /// Prothero–Robinson: `y' = λ (y − cos t) − sin t`, exact `y = cos t` from `y(0) = 1`.
    struct Prothero(f64);

    impl OdeSystem for Prothero {
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) {
            dy[0] = self.0 * (y[0] - t.cos()) - t.sin();
        }
    }

    /// A stiff damped oscillator (`ω = 3000 s⁻¹`, `ζ = 0.002`) driven by a slow force, plus a
    /// component that enters nothing (its column is skipped).
    struct StiffOscillator;

    impl OdeSystem for StiffOscillator {
        fn dim(&self) -> usize {
            3
        }
        fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) {
            let w = 3000.0_f64;
            dy[0] = y[1];
            dy[1] = -w * w * (y[0] - (2.0 * t).sin()) - 2.0 * 0.002 * w * y[1];
            dy[2] = y[0];
        }
        fn enters_rhs(&self, j: usize) -> bool {
            j != 2
        }
    }

    /// The oscillator, declared autonomous although it is not: the time derivative is skipped.
    struct Autonomous(StiffOscillator);

    impl OdeSystem for Autonomous {
        fn dim(&self) -> usize {
            3
        }
        fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) {
            self.0.rhs(t, y, dy)
        }
        fn enters_rhs(&self, j: usize) -> bool {
            self.0.enters_rhs(j)
        }
        fn is_autonomous(&self) -> bool {
            true
        }
    }

    fn error_at(h: f64, lambda: f64) -> f64 {
        let mut m = Rosenbrock::with_max_steps(Scheme::Ros2, 1, h, u64::MAX).unwrap();
        let mut y = [1.0];
        m.integrate(&mut Prothero(lambda), 0.0, 1.0, &mut y, &mut ())
            .unwrap();
        (y[0] - 1.0_f64.cos()).abs()
    }

    #[test]
    fn second_order_on_a_mildly_stiff_problem() {
        let (e1, e2) = (error_at(0.02, -2.0), error_at(0.01, -2.0));
        let order = (e1 / e2).log2();
        assert!((1.8..2.3).contains(&order), "order {order}: {e1} {e2}");
    }

    #[test]
    fn stable_and_accurate_far_beyond_an_explicit_limit() {
        // |h λ| = 1e5: an explicit method diverges at once; ROS2 follows the slow solution, with
        // its second order kept in the stiff limit (thanks to the time derivative).
        let (e1, e2) = (error_at(0.1, -1e6), error_at(0.05, -1e6));
        let order = (e1 / e2).log2();
        assert!(e1 < 5e-3 && (1.7..2.3).contains(&order), "{e1} {e2}");
    }

    #[test]
    fn damps_a_stiff_oscillation_and_skips_inert_columns() {
        let h = 5e-3; // 15 periods of the fast mode per step
        let mut m = Rosenbrock::with_max_steps(Scheme::Ros2, 3, h, u64::MAX).unwrap();
        let mut y = [0.1, 0.0, 0.0];
        m.integrate(&mut StiffOscillator, 0.0, 1.0, &mut y, &mut ())
            .unwrap();
        // The fast mode is gone; the slow forced response is followed (y ≈ sin 2t).
        assert!((y[0] - 2.0_f64.sin()).abs() < 5e-3, "{y:?}");
        let s = m.stats();
        assert_eq!(s.accepted_steps, 200);
        // Per step: 2 Jacobian columns (the third is skipped), f_t, 2 stages; plus the first f.
        assert_eq!(s.rhs_evaluations, 1 + 200 * 5);
        // Declared autonomous: no f_t, one evaluation less per step, and (here, wrongly) less
        // accurate on this forced problem.
        let mut m = Rosenbrock::with_max_steps(Scheme::Ros2, 3, h, u64::MAX).unwrap();
        let mut z = [0.1, 0.0, 0.0];
        m.integrate(&mut Autonomous(StiffOscillator), 0.0, 1.0, &mut z, &mut ())
            .unwrap();
        assert_eq!(m.stats().rhs_evaluations, 1 + 200 * 4);
        assert!((z[0] - 2.0_f64.sin()).abs() > 10.0 * (y[0] - 2.0_f64.sin()).abs());
    }

    #[test]
    fn the_euler_scheme_is_first_order_and_damps_more() {
        let run = |scheme: Scheme, h: f64| {
            let mut m = Rosenbrock::with_max_steps(scheme, 1, h, u64::MAX).unwrap();
            let mut y = [1.0];
            m.integrate(&mut Prothero(-2.0), 0.0, 1.0, &mut y, &mut ())
                .unwrap();
            ((y[0] - 1.0_f64.cos()).abs(), m.stats().rhs_evaluations)
        };
        let ((e1, n1), (e2, _)) = (run(Scheme::Euler, 0.02), run(Scheme::Euler, 0.01));
        let order = (e1 / e2).log2();
        assert!((0.8..1.3).contains(&order), "order {order}: {e1} {e2}");
        // Per step: the Jacobian (1 column + f_t) and one stage; plus the first f.
        assert_eq!(n1, 1 + 50 * 3);
        let ros2 = run(Scheme::Ros2, 0.02).0;
        assert!(ros2 < 0.2 * e1, "{ros2} {e1}");
        // The stiff oscillator: both damp the fast mode and follow the slow response.
        let mut m = Rosenbrock::with_max_steps(Scheme::Euler, 3, 5e-3, u64::MAX).unwrap();
        let mut y = [0.1, 0.0, 0.0];
        m.integrate(&mut StiffOscillator, 0.0, 1.0, &mut y, &mut ())
            .unwrap();
        assert!((y[0] - 2.0_f64.sin()).abs() < 5e-3, "{y:?}");
        assert_eq!(m.scheme(), Scheme::Euler);
    }

    #[test]
    fn a_kept_jacobian_keeps_the_order_and_saves_its_evaluations() {
        let run = |h: f64, every: u32| {
            let mut m =
                Rosenbrock::with_jacobian_every(Scheme::Ros2, 1, h, u64::MAX, every).unwrap();
            let mut y = [1.0];
            m.integrate(&mut Prothero(-50.0), 0.0, 1.0, &mut y, &mut ())
                .unwrap();
            ((y[0] - 1.0_f64.cos()).abs(), m.stats().rhs_evaluations)
        };
        let ((e1, n1), (e2, _)) = (run(0.02, 10), run(0.01, 10));
        // At least second order (measured 2.7: the kept time derivative's error term still
        // dominates at these steps).
        let order = (e1 / e2).log2();
        assert!((1.7..3.0).contains(&order), "order {order}: {e1} {e2}");
        // 50 steps: 2 stages each, the Jacobian (1 column + f_t) 5 times, the first f.
        assert_eq!(n1, 1 + 50 * 2 + 5 * 2);
        assert_eq!(run(0.02, 1).1, 1 + 50 * 4);
        assert!(Rosenbrock::with_jacobian_every(Scheme::Ros2, 1, 0.1, 1, 0).is_err());
    }

    #[test]
    fn dense_output_interpolates_the_step_ends() {
        let mut m = Rosenbrock::with_max_steps(Scheme::Ros2, 1, 0.1, u64::MAX).unwrap();
        let mut y = [1.0];
        let mut seen = Vec::new();
        let mut obs = |s: &AcceptedStep<'_>| {
            let mut a = [0.0];
            let mut b = [0.0];
            s.interpolate(s.t_old(), &mut a);
            s.interpolate(s.t(), &mut b);
            seen.push((a[0] - s.y_old()[0], b[0] - s.y()[0]));
            ControlFlow::Continue(())
        };
        m.integrate(&mut Prothero(-5.0), 0.0, 0.35, &mut y, &mut obs)
            .unwrap();
        assert_eq!(seen.len(), 4);
        for (a, b) in seen {
            assert!(a.abs() < 1e-15 && b.abs() < 1e-15, "{a} {b}");
        }
    }

    #[test]
    fn bad_settings_and_budgets_are_errors() {
        assert!(Rosenbrock::with_max_steps(Scheme::Ros2, 0, 0.1, 1).is_err());
        assert!(Rosenbrock::with_max_steps(Scheme::Ros2, 1, 0.0, 1).is_err());
        assert!(Rosenbrock::with_max_steps(Scheme::Ros2, 1, f64::NAN, 1).is_err());
        assert!(Rosenbrock::with_max_steps(Scheme::Ros2, 1, 0.1, 0).is_err());
        let mut m = Rosenbrock::with_max_steps(Scheme::Ros2, 1, 0.1, 3).unwrap();
        let mut y = [1.0];
        let e = m
            .integrate(&mut Prothero(-1.0), 0.0, 1.0, &mut y, &mut ())
            .unwrap_err();
        assert!(
            matches!(e, SolverError::TooManySteps { steps: 3, .. }),
            "{e}"
        );
        let mut y = [f64::NAN];
        let e = m
            .integrate(&mut Prothero(-1.0), 0.0, 1.0, &mut y, &mut ())
            .unwrap_err();
        assert!(matches!(e, SolverError::NonFinite { index: 0, .. }), "{e}");
    }
}
