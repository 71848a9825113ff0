//! Tests of the generic ODE integrators (`naxle_core::integrate`).
// The counting global allocator below needs `unsafe impl GlobalAlloc`.
#![allow(unsafe_code)]

use naxle_core::integrate::{
    AcceptedStep, Dopri5, Integrator, Observer, OdeSystem, Rk4, SolverConfig, SolverError, Stats,
    Tolerance,
};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::f64::consts::PI;
use std::ops::ControlFlow;

// ---------------------------------------------------------------------------------------------
// Allocation counting (per thread, so that tests running in parallel do not disturb each other).

struct CountingAllocator;

thread_local! {
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

fn count_allocation() {
    // `try_with`: the thread-local may already be gone while a thread shuts down.
    let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
}

unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count_allocation();
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        count_allocation();
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count_allocation();
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

fn allocations_on_this_thread() -> u64 {
    ALLOCATIONS.with(Cell::get)
}

// ---------------------------------------------------------------------------------------------
// Test problems.

/// `y0' = y1, y1' = -w^2 y0`, exact `y0 = cos(w t), y1 = -w sin(w t)` from `(1, 0)`.
struct Harmonic {
    w: f64,
}

impl OdeSystem for Harmonic {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) {
        dy[0] = y[1];
        dy[1] = -self.w * self.w * y[0];
    }
}

fn harmonic_exact(w: f64, t: f64) -> [f64; 2] {
    [(w * t).cos(), -w * (w * t).sin()]
}

/// Nonlinear + non-autonomous, decoupled: logistic `y0' = y0 (1 - y0)` and forced
/// `y1' = -y1 + sin t`, from `(0.1, 1)`.
struct LogisticForced;

impl OdeSystem for LogisticForced {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) {
        dy[0] = y[0] * (1.0 - y[0]);
        dy[1] = -y[1] + t.sin();
    }
}

const LF_Y0: [f64; 2] = [0.1, 1.0];

fn logistic_forced_exact(t: f64) -> [f64; 2] {
    [
        1.0 / (1.0 + 9.0 * (-t).exp()),
        1.5 * (-t).exp() + 0.5 * (t.sin() - t.cos()),
    ]
}

/// Kepler problem `q'' = -q / |q|^3`, state `(q1, q2, p1, p2)`; period `2 pi` for `a = 1`.
struct Kepler;

impl OdeSystem for Kepler {
    fn dim(&self) -> usize {
        4
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) {
        let r2 = y[0] * y[0] + y[1] * y[1];
        let r3 = r2 * r2.sqrt();
        dy[0] = y[2];
        dy[1] = y[3];
        dy[2] = -y[0] / r3;
        dy[3] = -y[1] / r3;
    }
}

/// Pericentre of the orbit with semi-major axis 1 and eccentricity `e`.
fn kepler_y0(e: f64) -> [f64; 4] {
    [1.0 - e, 0.0, 0.0, ((1.0 + e) / (1.0 - e)).sqrt()]
}

/// Van der Pol oscillator `y0' = y1, y1' = mu (1 - y0^2) y1 - y0`.
struct VanDerPol {
    mu: f64,
}

impl OdeSystem for VanDerPol {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) {
        dy[0] = y[1];
        dy[1] = self.mu * (1.0 - y[0] * y[0]) * y[1] - y[0];
    }
}

/// The Arenstorf orbit of the restricted three-body problem (Hairer's `DR_DOP5` example).
struct Arenstorf;

const ARENSTORF_MU: f64 = 0.012277471;
const ARENSTORF_T: f64 = 17.065_216_560_157_962_558_891_720_624_9;
const ARENSTORF_Y0: [f64; 4] = [0.994, 0.0, 0.0, -2.001_585_106_379_082_4];

impl OdeSystem for Arenstorf {
    fn dim(&self) -> usize {
        4
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) {
        let (m, mp) = (ARENSTORF_MU, 1.0 - ARENSTORF_MU);
        let d1 = ((y[0] + m).powi(2) + y[1] * y[1]).powf(1.5);
        let d2 = ((y[0] - mp).powi(2) + y[1] * y[1]).powf(1.5);
        dy[0] = y[2];
        dy[1] = y[3];
        dy[2] = y[0] + 2.0 * y[3] - mp * (y[0] + m) / d1 - m * (y[0] - mp) / d2;
        dy[3] = y[1] - 2.0 * y[2] - mp * y[1] / d1 - m * y[1] / d2;
    }
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

fn dopri(dim: usize, rtol: f64, atol: f64) -> Dopri5 {
    let config = SolverConfig {
        rtol,
        atol: Tolerance::Scalar(atol),
        ..SolverConfig::default()
    };
    Dopri5::new(dim, config).expect("valid configuration")
}

/// Records `(t_old, t)` of every accepted step.
#[derive(Default)]
struct StepLog {
    steps: Vec<(f64, f64)>,
}

impl Observer for StepLog {
    fn on_step(&mut self, step: &AcceptedStep<'_>) -> ControlFlow<()> {
        self.steps.push((step.t_old(), step.t()));
        ControlFlow::Continue(())
    }
}

// ---------------------------------------------------------------------------------------------
// Accuracy.

#[test]
fn dopri5_harmonic_oscillator_ten_periods() {
    let w = 2.0;
    let t1 = 10.0 * 2.0 * PI / w;
    let mut solver = dopri(2, 1e-10, 1e-12);
    let mut y = [1.0, 0.0];
    solver
        .integrate(&mut Harmonic { w }, 0.0, t1, &mut y, &mut ())
        .expect("integration succeeds");
    let err = max_abs_diff(&y, &harmonic_exact(w, t1));
    assert!(err < 1e-8, "error {err:e}");
    // Not trivially accurate either: a tolerance this tight needs many steps.
    assert!(solver.stats().accepted_steps > 100, "{:?}", solver.stats());
}

#[test]
fn rk4_harmonic_oscillator() {
    let w = 2.0;
    let t1 = 10.0 * 2.0 * PI / w;
    let mut solver = Rk4::new(2, 1e-3).expect("valid dt");
    let mut y = [1.0, 0.0];
    solver
        .integrate(&mut Harmonic { w }, 0.0, t1, &mut y, &mut ())
        .expect("integration succeeds");
    let err = max_abs_diff(&y, &harmonic_exact(w, t1));
    assert!(err < 1e-9, "error {err:e}");
    let steps = (t1 / 1e-3).ceil() as u64;
    let stats = solver.stats();
    assert_eq!(stats.accepted_steps, steps);
    assert_eq!(stats.rejected_steps, 0);
    // 4 evaluations per step thanks to the reused end-of-step derivative, plus the first.
    assert_eq!(stats.rhs_evaluations, 4 * steps + 1);
}

/// Global error at `t1` of `n` fixed Dormand–Prince steps on the logistic/forced problem.
fn dopri5_fixed_step_error(n: u32, t1: f64) -> f64 {
    let mut solver = dopri(2, 1e-6, 1e-9);
    let h = t1 / f64::from(n);
    let mut y = LF_Y0;
    for i in 0..n {
        let t = f64::from(i) * h;
        solver
            .step_fixed(&mut LogisticForced, t, h, &mut y)
            .expect("finite step");
    }
    assert_eq!(solver.stats().accepted_steps, u64::from(n));
    max_abs_diff(&y, &logistic_forced_exact(t1))
}

#[test]
fn dopri5_fixed_steps_converge_with_order_5() {
    let t1 = 4.0;
    let errors: Vec<f64> = [20, 40, 80]
        .iter()
        .map(|&n| dopri5_fixed_step_error(n, t1))
        .collect();
    for pair in errors.windows(2) {
        let order = (pair[0] / pair[1]).log2();
        assert!(
            (order - 5.0).abs() < 0.3,
            "order {order}, errors {errors:?}"
        );
    }
}

#[test]
fn dopri5_step_fixed_error_estimate_is_fourth_order_local() {
    // The embedded estimate is a local error of the 4th-order solution: O(h^5).
    let mut est = Vec::new();
    for h in [0.2, 0.1] {
        let mut solver = dopri(2, 1e-6, 1e-9);
        let mut y = LF_Y0;
        est.push(
            solver
                .step_fixed(&mut LogisticForced, 0.0, h, &mut y)
                .expect("finite step"),
        );
    }
    let order = (est[0] / est[1]).log2();
    assert!((order - 5.0).abs() < 0.5, "estimate order {order}, {est:?}");
}

#[test]
fn rk4_converges_with_order_4() {
    let t1 = 4.0;
    let errors: Vec<f64> = [0.1, 0.05, 0.025]
        .iter()
        .map(|&dt| {
            let mut solver = Rk4::new(2, dt).expect("valid dt");
            let mut y = LF_Y0;
            solver
                .integrate(&mut LogisticForced, 0.0, t1, &mut y, &mut ())
                .expect("integration succeeds");
            max_abs_diff(&y, &logistic_forced_exact(t1))
        })
        .collect();
    for pair in errors.windows(2) {
        let order = (pair[0] / pair[1]).log2();
        assert!(
            (order - 4.0).abs() < 0.3,
            "order {order}, errors {errors:?}"
        );
    }
}

#[test]
fn dopri5_error_shrinks_with_rtol() {
    // Kepler orbit, e = 0.6, three periods: the exact state returns to the pericentre.
    let y0 = kepler_y0(0.6);
    let t1 = 3.0 * 2.0 * PI;
    let runs: Vec<(f64, f64, u64)> = [1e-4, 1e-6, 1e-8, 1e-10]
        .iter()
        .map(|&rtol| {
            let mut solver = dopri(4, rtol, rtol * 1e-2);
            let mut y = y0;
            solver
                .integrate(&mut Kepler, 0.0, t1, &mut y, &mut ())
                .expect("integration succeeds");
            (rtol, max_abs_diff(&y, &y0), solver.stats().accepted_steps)
        })
        .collect();
    for &(rtol, err, _) in &runs {
        // Tolerance proportionality, within a band.
        assert!(err < 1e4 * rtol && err > rtol, "rtol {rtol:e}: {runs:?}");
    }
    for pair in runs.windows(2) {
        let ((_, e0, n0), (_, e1, n1)) = (pair[0], pair[1]);
        // Each 100-fold decrease of rtol reduces the error at least 30-fold.
        assert!(e0 / e1 > 30.0, "{runs:?}");
        assert!(n1 > n0, "{runs:?}");
    }
}

// ---------------------------------------------------------------------------------------------
// Dense output.

/// Checks the continuous extension against the exact solution inside every step.
struct DenseCheck {
    max_err: f64,
    max_endpoint_err: f64,
    steps: u64,
    buf: [f64; 2],
}

impl DenseCheck {
    fn new() -> Self {
        DenseCheck {
            max_err: 0.0,
            max_endpoint_err: 0.0,
            steps: 0,
            buf: [0.0; 2],
        }
    }
}

impl Observer for DenseCheck {
    fn on_step(&mut self, step: &AcceptedStep<'_>) -> ControlFlow<()> {
        self.steps += 1;
        assert_eq!(step.dim(), 2);
        assert!((step.h() - (step.t() - step.t_old())).abs() == 0.0);
        // End points reproduce the states (to round-off).
        step.interpolate(step.t_old(), &mut self.buf);
        assert_eq!(self.buf.as_slice(), step.y_old());
        step.interpolate(step.t(), &mut self.buf);
        let tol = 4.0 * f64::EPSILON;
        for (u, y) in self.buf.iter().zip(step.y()) {
            let e = (u - y).abs() / y.abs().max(1.0);
            self.max_endpoint_err = self.max_endpoint_err.max(e);
            assert!(e <= tol, "end point {u} vs {y}");
        }
        for j in 1..16 {
            let s = step.t_old() + step.h() * f64::from(j) / 16.0;
            step.interpolate(s, &mut self.buf);
            let e = max_abs_diff(&self.buf, &logistic_forced_exact(s));
            self.max_err = self.max_err.max(e);
        }
        ControlFlow::Continue(())
    }
}

#[test]
fn dopri5_dense_output_is_accurate_inside_steps() {
    for rtol in [1e-5, 1e-8] {
        let mut solver = dopri(2, rtol, rtol);
        let mut check = DenseCheck::new();
        let mut y = LF_Y0;
        solver
            .integrate(&mut LogisticForced, 0.0, 10.0, &mut y, &mut check)
            .expect("integration succeeds");
        assert_eq!(check.steps, solver.stats().accepted_steps);
        assert!(check.steps > 5);
        let end_err = max_abs_diff(&y, &logistic_forced_exact(10.0));
        // The interpolant is as accurate as the step solution, to a small factor.
        assert!(
            check.max_err < 10.0 * rtol && check.max_err < 20.0 * end_err.max(rtol * 1e-2),
            "rtol {rtol:e}: dense error {:e}, end error {end_err:e}",
            check.max_err
        );
    }
}

/// Max interpolation error of a method run at a fixed step `h` on the logistic/forced problem.
fn dense_error_at_fixed_step<I: Integrator>(mut solver: I) -> f64 {
    let mut check = DenseCheck::new();
    let mut y = LF_Y0;
    solver
        .integrate(&mut LogisticForced, 0.0, 4.0, &mut y, &mut check)
        .expect("integration succeeds");
    assert_eq!(solver.stats().rejected_steps, 0);
    check.max_err
}

#[test]
fn dense_output_converges_with_the_order_of_the_method() {
    // Dopri5 forced to constant steps: h_init = h_max = h and a tolerance that accepts them all.
    let dopri_fixed = |h: f64| {
        let config = SolverConfig {
            rtol: 1e-1,
            atol: Tolerance::Scalar(1e-1),
            h_init: Some(h),
            h_max: h,
            ..SolverConfig::default()
        };
        Dopri5::new(2, config).expect("valid configuration")
    };
    let e1 = dense_error_at_fixed_step(dopri_fixed(0.2));
    let e2 = dense_error_at_fixed_step(dopri_fixed(0.1));
    // 4th-order continuous extension: local interpolation error O(h^5), like the global error.
    let order = (e1 / e2).log2();
    assert!(
        (4.5..5.6).contains(&order),
        "Dopri5 dense order {order}: {e1:e} {e2:e}"
    );

    let r1 = dense_error_at_fixed_step(Rk4::new(2, 0.2).expect("valid dt"));
    let r2 = dense_error_at_fixed_step(Rk4::new(2, 0.1).expect("valid dt"));
    let order = (r1 / r2).log2();
    assert!(
        (3.6..4.5).contains(&order),
        "Rk4 Hermite order {order}: {r1:e} {r2:e}"
    );
}

// ---------------------------------------------------------------------------------------------
// Segments, breakpoints, FSAL.

/// `y0' = u`, `y1' = -u y1`, with a piecewise-constant input `u`; records the range of the times
/// at which it is evaluated.
struct Switched {
    u: f64,
    t_min: f64,
    t_max: f64,
    calls: u64,
}

impl Switched {
    fn new(u: f64) -> Self {
        Switched {
            u,
            t_min: f64::INFINITY,
            t_max: f64::NEG_INFINITY,
            calls: 0,
        }
    }
    fn reset_range(&mut self) {
        self.t_min = f64::INFINITY;
        self.t_max = f64::NEG_INFINITY;
    }
}

impl OdeSystem for Switched {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) {
        self.calls += 1;
        self.t_min = self.t_min.min(t);
        self.t_max = self.t_max.max(t);
        dy[0] = self.u;
        dy[1] = -self.u * y[1];
    }
}

fn run_breakpoint_segments<I: Integrator>(solver: &mut I) -> (StepLog, [f64; 2]) {
    let mut sys = Switched::new(1.0);
    let mut log = StepLog::default();
    let mut y = [0.0, 1.0];
    solver
        .integrate(&mut sys, 0.0, 1.0, &mut y, &mut log)
        .expect("first segment");
    assert!(
        sys.t_min >= 0.0 && sys.t_max <= 1.0,
        "{} {}",
        sys.t_min,
        sys.t_max
    );
    // The input jumps at t = 1.
    sys.u = -2.0;
    sys.reset_range();
    solver.restart();
    let calls_before = sys.calls;
    solver
        .integrate(&mut sys, 1.0, 2.0, &mut y, &mut log)
        .expect("second segment");
    assert!(
        sys.t_min >= 1.0 && sys.t_max <= 2.0,
        "{} {}",
        sys.t_min,
        sys.t_max
    );
    assert!(sys.calls > calls_before);
    (log, y)
}

#[test]
fn breakpoints_are_honoured_after_restart() {
    // Exact: y0 = t, y1 = e^{-t} on [0, 1]; y0 = 1 - 2 (t - 1), y1 = e^{-1} e^{2 (t - 1)} after.
    let exact = [-1.0, (-1.0_f64).exp() * 2.0_f64.exp()];
    let mut dopri5 = dopri(2, 1e-9, 1e-12);
    let mut rk4 = Rk4::new(2, 0.1).expect("valid dt");
    let (log_d, y_d) = run_breakpoint_segments(&mut dopri5);
    let (log_r, y_r) = run_breakpoint_segments(&mut rk4);
    for log in [&log_d, &log_r] {
        assert!(log.steps.iter().any(|&(_, t)| t == 1.0));
        assert!(log.steps.iter().any(|&(t0, _)| t0 == 1.0));
        for &(t0, t1) in &log.steps {
            assert!(!(t0 < 1.0 && t1 > 1.0), "step [{t0}, {t1}] straddles 1");
            assert!(t1 > t0);
        }
    }
    assert!(max_abs_diff(&y_d, &exact) < 1e-8, "{y_d:?}");
    // RK4 with dt = 0.1 on an exponential: only moderately accurate.
    assert!(max_abs_diff(&y_r, &exact) < 1e-4, "{y_r:?}");
    // Rk4 grid: 10 steps on each segment.
    assert_eq!(log_r.steps.len(), 20);
}

#[test]
fn without_restart_the_fsal_derivative_is_reused() {
    let mut solver = dopri(2, 1e-8, 1e-10);
    let mut sys = LogisticForced;
    let mut y = LF_Y0;
    solver
        .integrate(&mut sys, 0.0, 1.0, &mut y, &mut ())
        .expect("first segment");
    let s1 = solver.stats();
    // First call: f(t0) + HINIT evaluation + 6 per attempted step.
    assert_eq!(
        s1.rhs_evaluations,
        2 + 6 * (s1.accepted_steps + s1.rejected_steps)
    );
    solver
        .integrate(&mut sys, 1.0, 2.0, &mut y, &mut ())
        .expect("second segment");
    let s2 = solver.stats();
    let steps2 = s2.accepted_steps + s2.rejected_steps - s1.accepted_steps - s1.rejected_steps;
    assert_eq!(s2.rhs_evaluations - s1.rhs_evaluations, 6 * steps2);
    // After restart one extra evaluation at t0.
    solver.restart();
    solver
        .integrate(&mut sys, 2.0, 3.0, &mut y, &mut ())
        .expect("third segment");
    let s3 = solver.stats();
    let steps3 = s3.accepted_steps + s3.rejected_steps - s2.accepted_steps - s2.rejected_steps;
    assert_eq!(s3.rhs_evaluations - s2.rhs_evaluations, 1 + 6 * steps3);
    // A changed state is detected even without restart: f is re-evaluated.
    y[0] += 1e-3;
    solver
        .integrate(&mut sys, 3.0, 4.0, &mut y, &mut ())
        .expect("fourth segment");
    let s4 = solver.stats();
    let steps4 = s4.accepted_steps + s4.rejected_steps - s3.accepted_steps - s3.rejected_steps;
    assert_eq!(s4.rhs_evaluations - s3.rhs_evaluations, 1 + 6 * steps4);
}

#[test]
fn segmented_integration_matches_one_call() {
    let mut whole = dopri(2, 1e-8, 1e-10);
    let mut y_whole = LF_Y0;
    whole
        .integrate(&mut LogisticForced, 0.0, 10.0, &mut y_whole, &mut ())
        .expect("one call");
    let mut seg = dopri(2, 1e-8, 1e-10);
    let mut y_seg = LF_Y0;
    for i in 0..100 {
        let t0 = f64::from(i) * 0.1;
        seg.integrate(&mut LogisticForced, t0, t0 + 0.1, &mut y_seg, &mut ())
            .expect("segment");
    }
    let exact = logistic_forced_exact(10.0);
    assert!(max_abs_diff(&y_whole, &exact) < 1e-7);
    assert!(max_abs_diff(&y_seg, &exact) < 1e-7);
    let s = seg.stats();
    assert!(s.accepted_steps >= 100);
    // Segments of 0.1 are shorter than the natural step: one step per segment, no tiny steps.
    let natural = whole.stats().accepted_steps;
    assert!(s.accepted_steps <= natural + 100, "{s:?} vs {natural}");
    let h = seg.next_step_size().expect("set after a call");
    assert!(h >= 0.1, "next step size {h}");
}

#[test]
fn many_short_segments_take_one_step_each() {
    let mut solver = dopri(2, 1e-6, 1e-9);
    let mut y = LF_Y0;
    let dt = 1e-3;
    let mut log = StepLog::default();
    for i in 0..1000 {
        let t0 = f64::from(i) * dt;
        solver
            .integrate(&mut LogisticForced, t0, t0 + dt, &mut y, &mut log)
            .expect("segment");
    }
    assert_eq!(solver.stats().accepted_steps, 1000);
    assert_eq!(solver.stats().rejected_steps, 0);
    assert!(max_abs_diff(&y, &logistic_forced_exact(1.0)) < 1e-8);
}

// ---------------------------------------------------------------------------------------------
// Errors.

/// `y' = y^2`, `y(0) = 1`: `y = 1 / (1 - t)` blows up at `t = 1`.
struct BlowUp;

impl OdeSystem for BlowUp {
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) {
        dy[0] = y[0] * y[0];
    }
}

#[test]
fn step_size_too_small_at_a_blow_up() {
    for h_min in [1e-6, 0.0] {
        let config = SolverConfig {
            h_min,
            ..SolverConfig::default()
        };
        let mut solver = Dopri5::new(1, config).expect("valid configuration");
        let mut y = [1.0];
        let err = solver
            .integrate(&mut BlowUp, 0.0, 2.0, &mut y, &mut ())
            .expect_err("blows up");
        let SolverError::StepSizeTooSmall { t, h } = err else {
            panic!("unexpected error {err:?}");
        };
        // The numerical blow-up time is 1 up to the global error.
        assert!((t - 1.0).abs() < 1e-5, "t = {t}");
        assert!(h < h_min.max(10.0 * f64::EPSILON * t.abs()), "h = {h}");
        // y holds the accepted state at t.
        assert!(y[0].is_finite());
        // Near the pole compare 1 / y with 1 - t (relative errors in y grow like 1 / (1 - t)).
        assert!(
            (1.0 / y[0] - (1.0 - t)).abs() < 1e-6,
            "y = {} at t = {t}",
            y[0]
        );
        assert!(err.to_string().starts_with("step size too small at t = "));
    }
}

#[test]
fn too_many_steps() {
    let config = SolverConfig {
        max_steps: 10,
        ..SolverConfig::default()
    };
    let mut solver = Dopri5::new(2, config).expect("valid configuration");
    let mut y = LF_Y0;
    let mut log = StepLog::default();
    let err = solver
        .integrate(&mut LogisticForced, 0.0, 100.0, &mut y, &mut log)
        .expect_err("needs more than 10 steps");
    let SolverError::TooManySteps { t, steps } = err else {
        panic!("unexpected error {err:?}");
    };
    assert_eq!(steps, 10);
    let stats = solver.stats();
    assert_eq!(stats.accepted_steps + stats.rejected_steps, 10);
    assert_eq!(log.steps.last().map(|s| s.1), Some(t));
    assert!(t > 0.0);
    assert!(max_abs_diff(&y, &logistic_forced_exact(t)) < 1e-5);

    let mut rk4 = Rk4::with_max_steps(2, 0.1, 10).expect("valid settings");
    let mut y = LF_Y0;
    let err = rk4
        .integrate(&mut LogisticForced, 0.0, 100.0, &mut y, &mut ())
        .expect_err("needs more than 10 steps");
    assert!(
        matches!(err, SolverError::TooManySteps { steps: 10, .. }),
        "{err:?}"
    );
    if let SolverError::TooManySteps { t, .. } = err {
        assert!((t - 1.0).abs() < 1e-12);
        assert!(max_abs_diff(&y, &logistic_forced_exact(t)) < 1e-5);
    }
}

/// `y_i' = -y_i`; component 1 of the derivative is NaN for `t > 0.5`.
struct NanAfterHalf;

impl OdeSystem for NanAfterHalf {
    fn dim(&self) -> usize {
        3
    }
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) {
        for (d, v) in dy.iter_mut().zip(y) {
            *d = -v;
        }
        if t > 0.5 {
            dy[1] = f64::NAN;
        }
    }
}

#[test]
fn non_finite_derivative_is_reported_with_its_index() {
    let mut solver = dopri(3, 1e-6, 1e-9);
    let mut y = [1.0, 1.0, 1.0];
    let err = solver
        .integrate(&mut NanAfterHalf, 0.0, 1.0, &mut y, &mut ())
        .expect_err("NaN");
    let SolverError::NonFinite { t, index, .. } = err else {
        panic!("unexpected error {err:?}");
    };
    assert_eq!(index, 1);
    assert!(t <= 0.5 && t > 0.4, "t = {t}");
    // The step sizes collapse onto the barrier t = 0.5 (non-finite trial steps shrink h by
    // fac_min; after each the next step may not grow); snapshot of this implementation.
    assert_eq!(
        solver.stats(),
        Stats {
            rhs_evaluations: 464,
            accepted_steps: 38,
            rejected_steps: 39,
        }
    );
    for v in y {
        assert!(v.is_finite());
        assert!((v - (-t).exp()).abs() < 1e-6);
    }

    let mut rk4 = Rk4::new(3, 0.01).expect("valid dt");
    let mut y = [1.0, 1.0, 1.0];
    let err = rk4
        .integrate(&mut NanAfterHalf, 0.0, 1.0, &mut y, &mut ())
        .expect_err("NaN");
    let SolverError::NonFinite { t, index, .. } = err else {
        panic!("unexpected error {err:?}");
    };
    assert_eq!(index, 1);
    assert!(
        (t - 0.49).abs() < 1e-12 || (t - 0.5).abs() < 1e-12,
        "t = {t}"
    );
    assert!(y.iter().all(|v| v.is_finite()));
}

#[test]
fn non_finite_initial_data_is_rejected() {
    let mut solver = dopri(3, 1e-6, 1e-9);
    let mut y = [1.0, 1.0, f64::INFINITY];
    assert_eq!(
        solver.integrate(&mut NanAfterHalf, 0.0, 1.0, &mut y, &mut ()),
        Err(SolverError::NonFinite {
            t: 0.0,
            index: 2,
            name: None
        })
    );
    // f(t0, y0) is NaN in component 1.
    let mut y = [1.0, 1.0, 1.0];
    assert_eq!(
        solver.integrate(&mut NanAfterHalf, 0.75, 1.0, &mut y, &mut ()),
        Err(SolverError::NonFinite {
            t: 0.75,
            index: 1,
            name: None
        })
    );
    assert_eq!(y, [1.0, 1.0, 1.0]);
    let mut rk4 = Rk4::new(3, 0.1).expect("valid dt");
    assert_eq!(
        rk4.integrate(&mut NanAfterHalf, 0.75, 1.0, &mut y, &mut ()),
        Err(SolverError::NonFinite {
            t: 0.75,
            index: 1,
            name: None
        })
    );
}

fn invalid_name(err: SolverError) -> &'static str {
    match err {
        SolverError::InvalidConfig {
            name,
            value,
            reason,
        } => {
            assert!(!value.is_empty() && !reason.is_empty());
            name
        }
        other => panic!("expected InvalidConfig, got {other:?}"),
    }
}

#[test]
fn invalid_settings_are_rejected() {
    let bad = |f: fn(&mut SolverConfig)| {
        let mut c = SolverConfig::default();
        f(&mut c);
        invalid_name(Dopri5::new(2, c).expect_err("invalid"))
    };
    assert_eq!(bad(|c| c.rtol = 0.0), "rtol");
    assert_eq!(bad(|c| c.rtol = -1e-6), "rtol");
    assert_eq!(bad(|c| c.rtol = f64::NAN), "rtol");
    assert_eq!(bad(|c| c.atol = Tolerance::Scalar(-1.0)), "atol");
    assert_eq!(
        bad(|c| c.atol = Tolerance::PerComponent(vec![1e-9; 3])),
        "atol"
    );
    assert_eq!(
        bad(|c| c.atol = Tolerance::PerComponent(vec![1e-9, f64::NAN])),
        "atol"
    );
    assert_eq!(bad(|c| c.h_init = Some(0.0)), "h_init");
    assert_eq!(bad(|c| c.h_max = 0.0), "h_max");
    assert_eq!(bad(|c| c.h_min = -1.0), "h_min");
    assert_eq!(bad(|c| c.max_steps = 0), "max_steps");
    assert_eq!(bad(|c| c.safety = 1.0), "safety");
    assert_eq!(bad(|c| c.fac_min = 1.0), "fac_min");
    assert_eq!(bad(|c| c.fac_max = 1.0), "fac_max");
    assert_eq!(bad(|c| c.beta = 0.2), "beta");
    assert_eq!(bad(|c| c.beta = -0.01), "beta");
    assert_eq!(
        invalid_name(Dopri5::new(0, SolverConfig::default()).expect_err("dim 0")),
        "dim"
    );
    // Per-component tolerances of the right length are fine.
    let ok = SolverConfig {
        atol: Tolerance::PerComponent(vec![1e-9, 0.0]),
        ..SolverConfig::default()
    };
    assert!(ok.validate(2).is_ok());
    assert!(SolverConfig::default().validate(7).is_ok());

    assert_eq!(invalid_name(Rk4::new(2, 0.0).expect_err("dt")), "dt");
    assert_eq!(invalid_name(Rk4::new(2, f64::NAN).expect_err("dt")), "dt");
    assert_eq!(
        invalid_name(Rk4::with_max_steps(2, 0.1, 0).expect_err("n")),
        "max_steps"
    );

    let msg = Dopri5::new(
        2,
        SolverConfig {
            rtol: -1.0,
            ..SolverConfig::default()
        },
    )
    .expect_err("invalid")
    .to_string();
    assert!(msg.contains("`rtol` = -1"), "{msg}");
}

#[test]
fn invalid_calls_are_rejected_without_touching_the_state() {
    let mut solver = dopri(2, 1e-6, 1e-9);
    let mut rk4 = Rk4::new(2, 0.1).expect("valid dt");
    let mut y = [0.1, 1.0];
    let mut y3 = [0.1, 1.0, 2.0];
    let sys = &mut LogisticForced;
    for (t0, t1) in [
        (1.0, 1.0),
        (1.0, 0.5),
        (0.0, f64::NAN),
        (f64::INFINITY, 1.0),
    ] {
        let e = solver
            .integrate(sys, t0, t1, &mut y, &mut ())
            .expect_err("bad interval");
        assert!(["t0", "t1"].contains(&invalid_name(e)));
        let e = rk4
            .integrate(sys, t0, t1, &mut y, &mut ())
            .expect_err("bad interval");
        assert!(["t0", "t1"].contains(&invalid_name(e)));
    }
    let e = solver
        .integrate(sys, 0.0, 1.0, &mut y3, &mut ())
        .expect_err("wrong length");
    assert_eq!(invalid_name(e), "y");
    let e = rk4
        .integrate(sys, 0.0, 1.0, &mut y3[..1], &mut ())
        .expect_err("wrong length");
    assert_eq!(invalid_name(e), "y");
    let e = solver
        .step_fixed(sys, 0.0, -0.1, &mut y)
        .expect_err("bad h");
    assert_eq!(invalid_name(e), "h");
    assert_eq!(y, [0.1, 1.0]);
    assert_eq!(y3, [0.1, 1.0, 2.0]);
    assert_eq!(solver.stats(), Stats::default());
    assert_eq!(rk4.stats(), Stats::default());
}

#[test]
fn observer_break_interrupts() {
    let mut solver = dopri(2, 1e-6, 1e-9);
    let mut y = LF_Y0;
    let mut seen = 0u32;
    let mut t_seen = f64::NAN;
    let mut y_seen = [0.0; 2];
    let mut stop_at_third = |step: &AcceptedStep<'_>| {
        seen += 1;
        t_seen = step.t();
        y_seen.copy_from_slice(step.y());
        if seen == 3 {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    };
    let err = solver
        .integrate(&mut LogisticForced, 0.0, 10.0, &mut y, &mut stop_at_third)
        .expect_err("interrupted");
    assert_eq!(err, SolverError::Interrupted { t: t_seen });
    assert_eq!(seen, 3);
    assert_eq!(y, y_seen);
    assert_eq!(solver.stats().accepted_steps, 3);
    // The integration can go on from there.
    let t = t_seen;
    solver
        .integrate(&mut LogisticForced, t, 10.0, &mut y, &mut ())
        .expect("continues");
    assert!(max_abs_diff(&y, &logistic_forced_exact(10.0)) < 1e-6);

    let mut rk4 = Rk4::new(2, 0.1).expect("valid dt");
    let mut y = LF_Y0;
    let mut n = 0;
    let mut stop = |_: &AcceptedStep<'_>| {
        n += 1;
        if n == 5 {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    };
    let err = rk4
        .integrate(&mut LogisticForced, 0.0, 10.0, &mut y, &mut stop)
        .expect_err("interrupted");
    let SolverError::Interrupted { t } = err else {
        panic!("unexpected error {err:?}");
    };
    assert!((t - 0.5).abs() < 1e-12);
}

// ---------------------------------------------------------------------------------------------
// Statistics snapshot.

#[test]
fn statistics_snapshot() {
    // Van der Pol, mu = 1, y(0) = (2, 0), [0, 10], rtol 1e-6, atol 1e-9, Hairer's defaults.
    // Hairer's Fortran DOPRI5 (through scipy.integrate.ode('dopri5', beta=0.04)) reports
    // NFCN = 668, NACCPT = 93, NREJCT = 18 on this problem.
    let mut solver = dopri(2, 1e-6, 1e-9);
    let mut y = [2.0, 0.0];
    solver
        .integrate(&mut VanDerPol { mu: 1.0 }, 0.0, 10.0, &mut y, &mut ())
        .expect("integration succeeds");
    assert_eq!(
        solver.stats(),
        Stats {
            rhs_evaluations: 668,
            accepted_steps: 93,
            rejected_steps: 18,
        }
    );
    assert!(
        max_abs_diff(&y, &[-2.008_340_52, 0.032_910_46]) < 1e-6,
        "{y:?}"
    );

    // Arenstorf orbit over one period, rtol = atol = 1e-7 (Hairer's DR_DOP5 driver): the Fortran
    // code reports NFCN = 1442, NSTEP = 240, NACCPT = 216, NREJCT = 22; it does not count the
    // rejections before the first accepted step (here 2), we do: 216 + 24 = NSTEP.
    let mut solver = dopri(4, 1e-7, 1e-7);
    let mut y = ARENSTORF_Y0;
    solver
        .integrate(&mut Arenstorf, 0.0, ARENSTORF_T, &mut y, &mut ())
        .expect("integration succeeds");
    assert_eq!(
        solver.stats(),
        Stats {
            rhs_evaluations: 1442,
            accepted_steps: 216,
            rejected_steps: 24,
        }
    );
    assert!((y[0] - 0.994_002_102).abs() < 1e-8, "{y:?}");
}

#[test]
fn per_component_tolerance_and_serde_forms() {
    let run = |atol: Tolerance| {
        let config = SolverConfig {
            atol,
            ..SolverConfig::default()
        };
        let mut solver = Dopri5::new(2, config).expect("valid configuration");
        let mut y = [2.0, 0.0];
        solver
            .integrate(&mut VanDerPol { mu: 1.0 }, 0.0, 10.0, &mut y, &mut ())
            .expect("integration succeeds");
        (solver.stats(), y)
    };
    let scalar = run(Tolerance::Scalar(1e-9));
    assert_eq!(run(Tolerance::PerComponent(vec![1e-9, 1e-9])), scalar);
    // A looser tolerance on one component changes the step sequence.
    let loose = run(Tolerance::PerComponent(vec![1e-9, 1e-3]));
    assert!(
        loose.0.accepted_steps < scalar.0.accepted_steps,
        "{loose:?} {scalar:?}"
    );

    let t: Tolerance = serde_json::from_str("1e-9").expect("scalar form");
    assert_eq!(t, Tolerance::Scalar(1e-9));
    let t: Tolerance = serde_json::from_str("[1e-9, 1e-6]").expect("list form");
    assert_eq!(t, Tolerance::PerComponent(vec![1e-9, 1e-6]));
    let stats = Stats {
        rhs_evaluations: 8,
        accepted_steps: 1,
        rejected_steps: 0,
    };
    let json = serde_json::to_string(&stats).expect("serialises");
    assert_eq!(serde_json::from_str::<Stats>(&json).expect("parses"), stats);
}

// ---------------------------------------------------------------------------------------------
// No allocation.

#[test]
fn integrate_allocates_nothing() {
    let mut solver = dopri(4, 1e-10, 1e-12);
    let mut rk4 = Rk4::new(4, 1e-3).expect("valid dt");
    let mut y = kepler_y0(0.3);
    let mut y_rk = y;
    let mut buf = [0.0; 4];
    let mut dense = |step: &AcceptedStep<'_>| {
        step.interpolate(0.5 * (step.t_old() + step.t()), &mut buf);
        ControlFlow::Continue(())
    };
    let before = allocations_on_this_thread();
    // Many segments, with restarts, the no-op observer and an interpolating one.
    for i in 0..200 {
        let t0 = f64::from(i) * 0.1;
        if i % 10 == 0 {
            solver.restart();
        }
        solver
            .integrate(&mut Kepler, t0, t0 + 0.1, &mut y, &mut ())
            .expect("segment");
        solver
            .integrate(&mut Kepler, t0 + 0.1, t0 + 0.1 + 1e-3, &mut y, &mut dense)
            .expect("segment");
        rk4.integrate(&mut Kepler, t0, t0 + 0.1, &mut y_rk, &mut dense)
            .expect("segment");
    }
    let mut y_fixed = kepler_y0(0.3);
    for i in 0..100 {
        let _ = solver.step_fixed(&mut Kepler, f64::from(i) * 0.01, 0.01, &mut y_fixed);
    }
    let after = allocations_on_this_thread();
    assert!(
        solver.stats().accepted_steps >= 1000,
        "{:?}",
        solver.stats()
    );
    assert_eq!(after - before, 0, "allocations during integration");
    // The counter works: an allocation is seen.
    let v = std::hint::black_box(vec![1u8; 16]);
    assert_eq!(allocations_on_this_thread() - after, 1);
    drop(v);
}
