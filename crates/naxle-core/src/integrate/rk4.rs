//! The classical fixed-step Runge–Kutta method of order 4 with a cubic Hermite dense output.

use super::{
    check_call, first_non_finite, fixed_grid, hermite, invalid, start_derivative, FixedStep,
    Integrator, Observer, OdeSystem, SolverError, Stats,
};

/// Classical 4-stage Runge–Kutta method of order 4 with a constant step `dt`.
///
/// Each call to [`Integrator::integrate`] lays the grid `t0 + k dt` and shortens its last step to
/// end exactly at `t1` (one step if `t1 - t0 <= dt`). The derivative at the end of a step is
/// evaluated for the cubic Hermite dense output and reused as the first stage of the next step,
/// so a step costs 4 right-hand-side evaluations (plus one at the start of a call unless the FSAL
/// derivative is reused). All work space is allocated by the constructor.
#[derive(Clone, Debug)]
pub struct Rk4 {
    dim: usize,
    dt: f64,
    max_steps: u64,
    /// `k1..k4`, then `f(t_new, y_new)`; `k[0]` is `f(t, y)` at the current state.
    k: [Vec<f64>; 5],
    y_stage: Vec<f64>,
    y_new: Vec<f64>,
    /// Hermite coefficients `r0..r3` of the last accepted step, `4 * dim`.
    cont: Vec<f64>,
    y_last: Vec<f64>,
    t_last: f64,
    fsal_valid: bool,
    stats: Stats,
}

impl Rk4 {
    /// An RK4 integrator for systems of dimension `dim` (>= 1) with step `dt` (finite, > 0) and
    /// an unlimited step budget.
    ///
    /// # Errors
    /// [`SolverError::InvalidConfig`] for `dim == 0` or a bad `dt`.
    pub fn new(dim: usize, dt: f64) -> Result<Self, SolverError> {
        Self::with_max_steps(dim, dt, u64::MAX)
    }

    /// Like [`Rk4::new`], failing with [`SolverError::TooManySteps`] once `max_steps` (>= 1)
    /// steps have been taken over all calls.
    ///
    /// # Errors
    /// [`SolverError::InvalidConfig`] for `dim == 0`, a bad `dt` or `max_steps == 0`.
    pub fn with_max_steps(dim: usize, dt: f64, max_steps: u64) -> Result<Self, SolverError> {
        if dim == 0 {
            return Err(invalid("dim", dim, "must be >= 1"));
        }
        if !(dt.is_finite() && dt > 0.0) {
            return Err(invalid("dt", dt, "must be finite and > 0"));
        }
        if max_steps < 1 {
            return Err(invalid("max_steps", max_steps, "must be >= 1"));
        }
        let zeros = || vec![0.0; dim];
        Ok(Rk4 {
            dim,
            dt,
            max_steps,
            k: std::array::from_fn(|_| zeros()),
            y_stage: zeros(),
            y_new: zeros(),
            cont: vec![0.0; 4 * dim],
            y_last: zeros(),
            t_last: f64::NAN,
            fsal_valid: false,
            stats: Stats::default(),
        })
    }

    /// The step size.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Reset the statistics, and with them the step budget `max_steps`.
    pub fn reset_stats(&mut self) {
        self.stats = Stats::default();
    }

    /// Make `k[0] = f(t, y)`, reusing it when `(t, y)` is exactly where the last call ended.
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
        start_derivative(sys, t, y, &mut self.k[0], &mut self.stats)
    }

    /// One step of size `h` from `(t, y)` to `t_new`; on success `y_new` and `k[4] =
    /// f(t_new, y_new)` are finite. Returns the first non-finite component otherwise.
    fn step<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        t: f64,
        h: f64,
        t_new: f64,
        y: &[f64],
    ) -> Result<(), usize> {
        let half = 0.5 * h;
        let t_mid = (t + half).min(t_new);
        let [k1, k2, k3, k4, k5] = &mut self.k;
        for ((ys, yi), ki) in self.y_stage.iter_mut().zip(y).zip(k1.iter()) {
            *ys = yi + half * ki;
        }
        sys.rhs(t_mid, &self.y_stage, k2);
        for ((ys, yi), ki) in self.y_stage.iter_mut().zip(y).zip(k2.iter()) {
            *ys = yi + half * ki;
        }
        sys.rhs(t_mid, &self.y_stage, k3);
        for ((ys, yi), ki) in self.y_stage.iter_mut().zip(y).zip(k3.iter()) {
            *ys = yi + h * ki;
        }
        sys.rhs(t_new, &self.y_stage, k4);
        let sixth = h / 6.0;
        for (i, (yn, yi)) in self.y_new.iter_mut().zip(y).enumerate() {
            *yn = yi + sixth * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
        }
        self.stats.rhs_evaluations += 3;
        if let Some(i) = first_non_finite(&self.y_new) {
            return Err(i);
        }
        sys.rhs(t_new, &self.y_new, k5);
        self.stats.rhs_evaluations += 1;
        match first_non_finite(k5) {
            Some(i) => Err(i),
            None => Ok(()),
        }
    }

    /// Accept the step: Hermite coefficients, `y <- y_new`, `k[0] <- f(t_new, y_new)`.
    fn accept(&mut self, h: f64, y: &mut [f64]) {
        hermite(&mut self.cont, h, y, &self.y_new, &self.k[0], &self.k[4]);
        y.copy_from_slice(&self.y_new);
        self.k.swap(0, 4);
    }
}

impl FixedStep for Rk4 {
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
        self.step(sys, t, h, t_new, y)?;
        self.accept(h, y);
        Ok(())
    }

    fn dense(&self) -> &[f64] {
        &self.cont
    }
}

impl Integrator for Rk4 {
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
        self.fsal_valid = true;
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
