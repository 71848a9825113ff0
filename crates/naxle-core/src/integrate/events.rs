//! Kink events: locating the instants where a non-smooth right-hand side switches branch.
//!
//! A system with kinks (a saturation, a `max`, a dead zone, a contact that opens) describes them
//! by *switching functions* ([`OdeSystem::switches`]): continuous functions `g_i(t, y)` whose sign
//! tells the branch, so that a sign change of a component between two states marks a kink
//! between them. An integrator that supports events ([`super::Dopri5`] and [`super::Rodas`];
//! the fixed-step methods not yet) compares the signs at both ends of every trial step and, where a component changed
//! sign, locates the earliest crossing on the step's continuous extension with
//! [`EventLocator::locate`] and ends the step just past it, so that no accepted step straddles a
//! kink. Nothing here knows what
//! the functions mean: the robot writes its own (`simulate::RobotOde`).
//!
//! The root finder is the Illinois variant of regula falsi on all components at once (the
//! earliest secant estimate among the components that changed sign, as in Hiebert & Shampine's
//! `CVODE` root finding), on the bracket `[t_a, t_b]`, until its width is below the tolerance;
//! the right end `t_b` is returned, a time at which the sign has already changed.
//!
//! # References
//! * K. L. Hiebert, L. F. Shampine, *Implicitly defined output points for solutions of ODEs*,
//!   Sandia report SAND80-0180, 1980 (the root finding of `CVODE`).
//! * M. Dowell, P. Jarratt, *A modified regula falsi method for computing the root of an
//!   equation*, BIT 11 (1971) 168–174 (the Illinois method).

use super::OdeSystem;

/// The location tolerance of an integrator's events, a fraction of the trial step.
pub(crate) const EVENT_TOL: f64 = 1e-9;

/// A crossing located within this fraction of the trial step from either end is left inside
/// the step (shortening the step would gain nothing).
pub(crate) const EVENT_MIN_FRACTION: f64 = 1e-3;

/// The most consecutive shortenings of one step (then the step is taken as the error test
/// says, kink or not).
pub(crate) const MAX_EVENT_RETAKES: u32 = 3;

/// Largest number of root-finding iterations per location (the bracket shrinks at least by
/// half every third iteration, so 1e-6 of a step takes far fewer).
const MAX_ITERATIONS: u32 = 100;

/// Whether the sign of `b` differs from that of a non-zero `a` (a zero `b` counts as a change:
/// the root is there). A component that is zero at the start has switched already.
#[inline]
fn changed(a: f64, b: f64) -> bool {
    (a < 0.0 && b >= 0.0) || (a > 0.0 && b <= 0.0)
}

/// Whether any component changed sign strictly between `g0` and `g1` (`g0 < 0 < g1` or
/// `g0 > 0 > g1`): a kink was crossed. A component that only reaches zero has not crossed yet.
pub fn crossed(g0: &[f64], g1: &[f64]) -> bool {
    g0.iter()
        .zip(g1)
        .any(|(&a, &b)| (a < 0.0 && b > 0.0) || (a > 0.0 && b < 0.0))
}

/// The switching functions of a system at the current state and the work space of
/// [`EventLocator::locate`], all allocated by [`EventLocator::new`]; locating allocates nothing.
#[derive(Clone, Debug)]
pub struct EventLocator {
    /// `g` at the current (last accepted) state.
    g_old: Vec<f64>,
    /// `g` at the end of the trial step.
    g_new: Vec<f64>,
    /// `g` at the left end of the bracket.
    g_lo: Vec<f64>,
    /// `g` at the right end of the bracket.
    g_hi: Vec<f64>,
    /// `g` at the probe point.
    g_mid: Vec<f64>,
    /// The interpolated state at the probe point.
    y_probe: Vec<f64>,
    /// Events located so far.
    located: u64,
}

impl EventLocator {
    /// Work space for `n` switching functions of a system of dimension `dim`.
    pub fn new(n: usize, dim: usize) -> EventLocator {
        let zeros = || vec![0.0; n];
        EventLocator {
            g_old: zeros(),
            g_new: zeros(),
            g_lo: zeros(),
            g_hi: zeros(),
            g_mid: zeros(),
            y_probe: vec![0.0; dim],
            located: 0,
        }
    }

    /// The locator an integration of `sys` (dimension `dim`) uses when events are `on` and the
    /// system has switching functions: `previous` when it fits, else a new one (allocated at the
    /// first call, or when the count changes); `None` otherwise.
    pub fn reuse<S: OdeSystem + ?Sized>(
        previous: Option<EventLocator>,
        on: bool,
        sys: &S,
        dim: usize,
    ) -> Option<EventLocator> {
        let n = sys.n_switches();
        if !on || n == 0 {
            return None;
        }
        match previous {
            Some(ev) if ev.len() == n && ev.y_probe.len() == dim => Some(ev),
            _ => Some(EventLocator::new(n, dim)),
        }
    }

    /// Number of switching functions.
    pub fn len(&self) -> usize {
        self.g_old.len()
    }

    /// Whether there are no switching functions (events are then never located).
    pub fn is_empty(&self) -> bool {
        self.g_old.is_empty()
    }

    /// Number of events located so far ([`EventLocator::locate`] calls).
    pub fn located(&self) -> u64 {
        self.located
    }

    /// Evaluate the switching functions at the current state `(t, y)`.
    pub fn start<S: OdeSystem + ?Sized>(&mut self, sys: &mut S, t: f64, y: &[f64]) {
        if !self.is_empty() {
            sys.switches(t, y, &mut self.g_old);
        }
    }

    /// Evaluate the switching functions at the end `(t, y)` of a trial step and return whether
    /// a kink was crossed since the current state ([`crossed`]).
    pub fn check<S: OdeSystem + ?Sized>(&mut self, sys: &mut S, t: f64, y: &[f64]) -> bool {
        if self.is_empty() {
            return false;
        }
        sys.switches(t, y, &mut self.g_new);
        crossed(&self.g_old, &self.g_new)
    }

    /// The trial step checked last is accepted: its end becomes the current state.
    pub fn accept(&mut self) {
        std::mem::swap(&mut self.g_old, &mut self.g_new);
    }

    /// The earliest time in `(t0, t1]` at which a switching function has changed sign, within
    /// `tol` (> 0): the right end of the final bracket, so at most `tol` past the kink. `t0` is
    /// the current state's time and `t1` that of the last [`EventLocator::check`]; `interp(s,
    /// out)` writes the state at `s` (the step's continuous extension). Returns `t1` when the
    /// signs do not bracket a root.
    pub fn locate<S, F>(&mut self, sys: &mut S, t0: f64, t1: f64, tol: f64, mut interp: F) -> f64
    where
        S: OdeSystem + ?Sized,
        F: FnMut(f64, &mut [f64]),
    {
        self.located += 1;
        let n = self.len();
        self.g_lo.copy_from_slice(&self.g_old);
        self.g_hi.copy_from_slice(&self.g_new);
        let (mut ta, mut tb) = (t0, t1);
        // Illinois weights of the two ends, and which end moved last (-1 left, +1 right).
        let (mut wa, mut wb) = (1.0, 1.0);
        let mut last_moved = 0i8;
        let tol = if tol.is_finite() && tol > 0.0 {
            tol
        } else {
            1e-9 * (t1 - t0).abs()
        };
        let mut width_before = tb - ta;
        for iteration in 0..MAX_ITERATIONS {
            let width = tb - ta;
            if width.is_nan() || width <= tol {
                break;
            }
            // The earliest secant estimate among the components that changed sign.
            let mut tm = f64::INFINITY;
            for i in 0..n {
                let (a, b) = (self.g_lo[i], self.g_hi[i]);
                if changed(a, b) {
                    let (a, b) = (a * wa, b * wb);
                    let s = ta + width * (a / (a - b));
                    if s < tm {
                        tm = s;
                    }
                }
            }
            if !tm.is_finite() {
                // No bracket (cannot happen after a crossing; NaN switching functions).
                break;
            }
            // Bisect when regula falsi stalls (every third iteration without halving).
            if iteration % 3 == 2 {
                if tb - ta > 0.5 * width_before {
                    tm = 0.5 * (ta + tb);
                }
                width_before = tb - ta;
            }
            let margin = 0.25 * tol.min(width);
            tm = tm.clamp(ta + margin, tb - margin);
            interp(tm, &mut self.y_probe);
            sys.switches(tm, &self.y_probe, &mut self.g_mid);
            let root_left = self
                .g_lo
                .iter()
                .zip(&self.g_mid)
                .any(|(&a, &b)| changed(a, b));
            if root_left {
                tb = tm;
                std::mem::swap(&mut self.g_hi, &mut self.g_mid);
                wb = 1.0;
                if last_moved == 1 {
                    wa *= 0.5;
                }
                last_moved = 1;
            } else {
                ta = tm;
                std::mem::swap(&mut self.g_lo, &mut self.g_mid);
                wa = 1.0;
                if last_moved == -1 {
                    wb *= 0.5;
                }
                last_moved = -1;
            }
        }
        tb
    }
}

/// A system with one kink, shared by the integrators' event tests: `y0' = −y0`,
/// `y1' = max(0.5 − y0, 0)` from `(1, 0)`: a kink of `f` at `t* = ln 2`, where `y0 = 0.5`; after
/// it `y1 = 0.5 (t − ln 2) + e^{−t} − 0.5`.
#[cfg(test)]
pub(crate) struct Kinked;

/// The tolerances of the integrators' event tests on [`Kinked`], with `events` on or off.
#[cfg(test)]
pub(crate) fn kinked_config(events: bool) -> super::SolverConfig {
    super::SolverConfig {
        rtol: 1e-6,
        atol: super::Tolerance::Scalar(1e-9),
        events,
        ..super::SolverConfig::default()
    }
}

/// Whether the accepted step `s` of [`Kinked`] straddles its kink: the switching function
/// `y0 − 0.5` of the step's continuous extension changes sign between `t_old + m` and `t − m`,
/// `m = EVENT_MIN_FRACTION h` (with events, the steps end within `m` of the kink of the
/// numerical solution, located on a trial step's extension).
#[cfg(test)]
pub(crate) fn straddles_kink(s: &super::AcceptedStep<'_>) -> bool {
    let (mut a, mut b) = ([0.0; 2], [0.0; 2]);
    let m = EVENT_MIN_FRACTION * s.h();
    s.interpolate(s.t_old() + m, &mut a);
    s.interpolate(s.t() - m, &mut b);
    (a[0] - 0.5).signum() != (b[0] - 0.5).signum()
}

#[cfg(test)]
impl OdeSystem for Kinked {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) {
        dy[0] = -y[0];
        dy[1] = (0.5 - y[0]).max(0.0);
    }
    fn n_switches(&self) -> usize {
        1
    }
    fn switches(&mut self, _t: f64, y: &[f64], g: &mut [f64]) {
        g[0] = y[0] - 0.5;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `g = ((s − 0.3) e^s, 0.7 − s, 1)` in `y = s`.
    struct Ramp;
    impl OdeSystem for Ramp {
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&mut self, _t: f64, _y: &[f64], dy: &mut [f64]) {
            dy[0] = 1.0;
        }
        fn n_switches(&self) -> usize {
            3
        }
        fn switches(&mut self, _t: f64, y: &[f64], g: &mut [f64]) {
            g[0] = (y[0] - 0.3) * y[0].exp();
            g[1] = 0.7 - y[0];
            g[2] = 1.0;
        }
    }

    #[test]
    fn locates_the_earliest_root_from_the_right() {
        let mut ev = EventLocator::new(3, 1);
        let mut sys = Ramp;
        ev.start(&mut sys, 0.0, &[0.0]);
        assert!(ev.check(&mut sys, 1.0, &[1.0]));
        let t = ev.locate(&mut sys, 0.0, 1.0, 1e-12, |s, out| out[0] = s);
        assert!(t >= 0.3 && t - 0.3 <= 1e-12, "{t}");
        assert_eq!(ev.located(), 1);
        // A root at a bracket's end: found there.
        ev.start(&mut sys, 0.0, &[0.0]);
        assert!(ev.check(&mut sys, 0.3 + 1e-13, &[0.3 + 1e-13]));
        let t = ev.locate(&mut sys, 0.0, 0.3 + 1e-13, 1e-15, |s, out| out[0] = s);
        assert!((t - 0.3).abs() <= 2e-13, "{t}");
        // Not crossed: only reaching zero.
        assert!(!crossed(&[1.0, -1.0], &[0.0, 0.0]));
        assert!(!crossed(&[1.0, 0.0], &[1.0, 1.0]));
        assert!(crossed(&[1.0, -1.0], &[1.0, 2.0]));
    }
}
