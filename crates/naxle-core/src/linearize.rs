//! Linearization of the continuous dynamics `x' = f(x, τ)` by central finite differences.
//!
//! # The state
//!
//! `x = (q, v)` has `nq + nv` entries: `q` (size `nq = 6 + 5W`) first, then `v` (size `nv`).
//!
//! - `q` ([`crate::QLayout`]): `x, y, z` (position of `G`, world) and `φ, θ, ψ` (roll, pitch,
//!   yaw) at `0..6`; the lateral travels `η_j` at `eta..eta + W`; the longitudinal travels `ρ_j`
//!   at `rho..rho + W`; the wheel spin angles `θw_j` at `spin..spin + W`; the motor angles `θm_j`
//!   at `motor..motor + W`; the suspension particle heights `h_j` at `height..height + W`.
//!   `η_j` and `ρ_j` are **integrated constraint coordinates**: their rates are fixed by the
//!   nonholonomic constraints (`η'_j, ρ'_j = g_j(q) · v_body`), they are not in `v`, and nothing
//!   in the dynamics depends on their values, so their columns of `A` are zero.
//! - `v` ([`crate::VLayout`]): the independent velocities — the body rates (`x', y', z', φ', θ',
//!   ψ'`, or `x', y', ψ'` for the rigid variant), the wheel spin rates `θw'_j`, the motor rates
//!   `θm'_j`, the particle rates `h'_j` (two-stage only).
//!
//! `f = (q', v')`: `q' = S(q) v` ([`crate::velocity`]), `v'` from [`crate::forward_dynamics`].
//! The rigid variant keeps the full `q`; its held entries (`z, φ, θ, h_j`) have zero rows (their
//! rate is zero); the columns of `z` and `h_j` are zero, those of `φ, θ` are not in general (the
//! rigid dynamics reads the held roll and pitch in the contact geometry).
//!
//! The energy accumulators of the simulation state (`W_in`, `W_diss` of
//! [`crate::simulate`]) are **not** part of `x`: they are outputs, not state of the dynamics.
//!
//! # The method
//!
//! Column `i` of `[A | B]` is `(f(x + h_i e_i) − f(x − h_i e_i)) / (2 h_i)` with the scaled step
//! `h_i = ε^{1/3} · max(1, |x_i|)` (`ε` the machine epsilon, so `h_i ≈ 6.1·10⁻⁶`), rounded so that
//! `x_i ± h_i` are exact. The truncation error is `O(h²)`, the round-off `O(ε / h)`, both about
//! `ε^{2/3} ≈ 4·10⁻¹¹` relative to the scale of `f` and its derivatives; the tests measure the
//! agreement with a Richardson-extrapolated difference (docs/control.md gives the numbers).
//! `2 (nq + nv + W)` evaluations of the `O(n)` dynamics; the work buffers are allocated once.
//!
//! At a non-smooth point of `f` (a kink of the traction table where the slip reaches its peak
//! value, the `max(|r θw'|, |ρ'|, v_ε)` of the slip ratio, the edges of the backlash dead zone)
//! the central difference returns the **average of the two one-sided slopes** (when the kink
//! lies within `h_i` of `x`: a blend of them). Analytic Jacobians may replace the differences
//! later; the API stays.

use nalgebra::DMatrix;

use crate::dynamics::{evaluate_in, Data};
use crate::error::{check_vec, NaxleError, Result};
use crate::model::Model;
use crate::terrain::World;

/// The Jacobians of `x' = f(x, τ)` at one point, `x = (q, v)` (see [`linearize`] for the
/// layout).
#[derive(Clone, Debug, PartialEq)]
pub struct Linearization {
    /// `A = ∂f/∂x`, `(nq + nv) × (nq + nv)`; rows and columns in the order of `x = (q, v)`.
    pub a: DMatrix<f64>,
    /// `B = ∂f/∂τ`, `(nq + nv) × W`; column `j` is the motor torque of wheel `j` (the commanded
    /// torque: with `motor.limits`, through the motor envelope, so a saturated wheel's column
    /// is ~0; with `motor.dc`, the armature voltage, through the DC motor).
    pub b: DMatrix<f64>,
}

/// The relative step of the central differences, `ε^{1/3}`.
fn relative_step() -> f64 {
    f64::EPSILON.cbrt()
}

/// Evaluates `f = (q', v')` at `x = (q, v)` with torques `tau` into `out` (size `nq + nv`).
fn eval_f(
    model: &Model,
    world: &World,
    data: &mut Data,
    x: &[f64],
    tau: &[f64],
    out: &mut [f64],
) -> bool {
    let nq = model.nq;
    let (q, v) = x.split_at(nq);
    // The motor model maps the inputs to the delivered torques: B = ∂f/∂τ_cmd (∂f/∂u with
    // motor.dc), and A includes the back-EMF's ∂τ/∂θm'.
    let mut delivered = std::mem::take(&mut data.tau_delivered);
    model.delivered_torques(tau, v, &mut delivered);
    let ok = evaluate_in(model, data, q, v, Some(&delivered), world);
    data.tau_delivered = delivered;
    if !ok {
        return false;
    }
    out[..nq].copy_from_slice(&data.qdot);
    out[nq..].copy_from_slice(&data.vdot);
    out.iter().all(|y| y.is_finite())
}

/// The linearization `A = ∂f/∂x`, `B = ∂f/∂τ` of the continuous dynamics `x' = f(x, τ)` at
/// `x = (q, v)`, `τ = tau`, in `world`, by central finite differences with scaled steps.
///
/// `x = (q, v)`: `q` (size `nq`) in the order of [`crate::QLayout`] — pose `x, y, z, φ, θ, ψ`,
/// the integrated constraint coordinates `η_j`, `ρ_j`, wheel angles `θw_j`, motor angles `θm_j`,
/// particle heights `h_j` — then `v` (size `nv`) in the order of [`crate::VLayout`]. `f = (q', v')`
/// with `q' = S(q) v` and `v'` the forward dynamics. The energy accumulators of a simulation are
/// not part of `x`. Column `i` uses the step `h_i = ε^{1/3} max(1, |x_i|)` (`h_j` for `τ_j`
/// likewise); the error is `O(h²)` truncation plus `≈ ε |f_r| / h_i` round-off in row `r`. At a
/// kink of `f` (traction table saturation, the slip ratio's `max(|r θw'|, |ρ'|, v_ε)`, the edges
/// of the backlash dead zone) the result is the average of the one-sided slopes. The rigid
/// variant keeps the full `q`; the rows of its held entries (`z, φ, θ, h_j`) are zero.
/// `docs/control.md` gives the accuracy measured and the invariants tested.
///
/// # Errors
/// [`NaxleError::DimensionMismatch`] / [`NaxleError::NonFiniteInput`] naming `q`, `v` or `tau`
/// for a wrong size or a NaN/infinite entry; [`NaxleError::InvalidParameter`] when `world` does
/// not suit the model (a rigid robot on non-flat terrain); [`NaxleError::Numerical`] when the
/// dynamics cannot be evaluated at `x` or at a perturbed point (naming the column).
pub fn linearize(
    model: &Model,
    world: &World,
    q: &[f64],
    v: &[f64],
    tau: &[f64],
) -> Result<Linearization> {
    let (nq, nv, w) = (model.nq, model.nv, model.n_wheels);
    check_vec("q", q, nq)?;
    check_vec("v", v, nv)?;
    check_vec("tau", tau, w)?;
    world.check_model(model)?;
    let n = nq + nv;
    // Work buffers, allocated once per call.
    let mut data = Data::new(model);
    let mut x: Vec<f64> = q.iter().chain(v).copied().collect();
    let mut u = tau.to_vec();
    let mut f_plus = vec![0.0; n];
    let mut f_minus = vec![0.0; n];
    let mut a = DMatrix::zeros(n, n);
    let mut b = DMatrix::zeros(n, w);
    let failed = |what: String| NaxleError::Numerical {
        what: format!("linearization ({what})"),
        reason: "the dynamics could not be evaluated (reduced mass matrix not positive \
                 definite or a non-finite result)"
            .into(),
    };
    if !eval_f(model, world, &mut data, &x, &u, &mut f_plus) {
        return Err(failed("at the given state".into()));
    }
    let rel = relative_step();
    for i in 0..n + w {
        let xi = if i < n { x[i] } else { u[i - n] };
        let h_raw = rel * xi.abs().max(1.0);
        let (xp, xm) = (xi + h_raw, xi - h_raw);
        // The steps actually taken (exact in floating point).
        let denom = xp - xm;
        let ok = if i < n {
            x[i] = xp;
            let ok_p = eval_f(model, world, &mut data, &x, &u, &mut f_plus);
            x[i] = xm;
            let ok_m = eval_f(model, world, &mut data, &x, &u, &mut f_minus);
            x[i] = xi;
            ok_p && ok_m
        } else {
            let j = i - n;
            u[j] = xp;
            let ok_p = eval_f(model, world, &mut data, &x, &u, &mut f_plus);
            u[j] = xm;
            let ok_m = eval_f(model, world, &mut data, &x, &u, &mut f_minus);
            u[j] = xi;
            ok_p && ok_m
        };
        if !ok {
            let what = if i < nq {
                format!("column {i}: q[{i}]")
            } else if i < n {
                format!("column {i}: v[{}]", i - nq)
            } else {
                format!("column {}: tau[{}]", i - n, i - n)
            };
            return Err(failed(what));
        }
        let mut col = if i < n {
            a.column_mut(i)
        } else {
            b.column_mut(i - n)
        };
        for r in 0..n {
            col[r] = (f_plus[r] - f_minus[r]) / denom;
        }
    }
    Ok(Linearization { a, b })
}

/// The linear stability limit of classical RK4 for a robot: the largest step with which RK4
/// damps every stable mode of the linearized dynamics at the standstill equilibrium on the
/// world's terrain (zero velocity and torque), and the eigenvalue that sets it. At standstill the
/// slip modes are at their stiffest (≈ −5 800 s⁻¹ for the paper robot, from the regularization
/// `v_ε` of the slip ratio), with the motor-joint torsion (≈ ±3 300j s⁻¹), so for the paper robot
/// the limit is about 0.5 ms: a run with a larger RK4 step may diverge (it does at 1 ms on ice).
/// Moving states have other eigenvalues; the limit is a guide, not a guarantee.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StabilityLimit {
    /// The largest stable RK4 step [s].
    pub dt_max: f64,
    /// The eigenvalue `(re, im)` [1/s] that sets it.
    pub eigenvalue: (f64, f64),
}

/// `|R(z)|` of RK4, `R(z) = 1 + z + z²/2 + z³/6 + z⁴/24`.
fn rk4_amplification(re: f64, im: f64) -> f64 {
    let z = nalgebra::Complex::new(re, im);
    let r = nalgebra::Complex::new(1.0, 0.0) + z * (1.0 + z * (0.5 + z * (1.0 / 6.0 + z / 24.0)));
    r.norm()
}

/// The largest `s` with `|R(s λ)| ≤ 1` on `(0, s]` for one eigenvalue `λ` (`None` for a mode RK4
/// damps at no step: an unstable or neutral one).
fn rk4_limit_for(re: f64, im: f64) -> Option<f64> {
    let norm = re.hypot(im);
    if !(norm > 0.0 && re.is_finite() && im.is_finite()) {
        return None;
    }
    // RK4's region lies within |z| < 3; scan the ray for the first step out of it, then bisect.
    let hi = 3.5 / norm;
    let n = 700;
    let mut lo = 0.0;
    let mut out = None;
    for k in 1..=n {
        let s = hi * k as f64 / n as f64;
        if rk4_amplification(s * re, s * im) > 1.0 + 1e-12 {
            out = Some(s);
            break;
        }
        lo = s;
    }
    let mut hi = out?;
    if lo == 0.0 {
        return None; // outside the region at once: an unstable (or neutral) mode
    }
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if rk4_amplification(mid * re, mid * im) > 1.0 + 1e-12 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    Some(lo)
}

/// RK4's linear stability limit for `model` in `world` ([`StabilityLimit`]): the eigenvalues of
/// [`linearize`]'s `A` at the standstill equilibrium at the origin, zero torque.
///
/// # Errors
/// Those of [`crate::equilibrium`] and [`linearize`]; [`NaxleError::Numerical`] when the
/// eigenvalues cannot be computed.
pub fn rk4_stability_limit(model: &Model, world: &World) -> Result<StabilityLimit> {
    let q = crate::equilibrium::equilibrium(model, &world.terrain, 0.0, 0.0, 0.0)?;
    let v = vec![0.0; model.nv];
    let tau = vec![0.0; model.n_wheels];
    let a = linearize(model, world, &q, &v, &tau)?.a;
    let schur =
        nalgebra::Schur::try_new(a, f64::EPSILON, 10_000).ok_or_else(|| NaxleError::Numerical {
            what: "the eigenvalues of the linearization (RK4 stability limit)".into(),
            reason: "the Schur iteration did not converge".into(),
        })?;
    let mut best = StabilityLimit {
        dt_max: f64::INFINITY,
        eigenvalue: (0.0, 0.0),
    };
    for l in schur.complex_eigenvalues().iter() {
        if let Some(s) = rk4_limit_for(l.re, l.im) {
            if s < best.dt_max {
                best = StabilityLimit {
                    dt_max: s,
                    eigenvalue: (l.re, l.im),
                };
            }
        }
    }
    Ok(best)
}

/// The warning of a run with RK4 whose step exceeds [`rk4_stability_limit`] (`None` for another
/// method or a step within the limit): the one text the CLI prints and Python warns with.
///
/// # Errors
/// Those of [`rk4_stability_limit`].
pub fn rk4_warning(
    model: &Model,
    world: &World,
    settings: &crate::SolverSettings,
) -> Result<Option<String>> {
    if settings.method != crate::Method::Rk4 {
        return Ok(None);
    }
    let limit = rk4_stability_limit(model, world)?;
    if settings.dt <= limit.dt_max {
        return Ok(None);
    }
    let (re, im) = limit.eigenvalue;
    Ok(Some(format!(
        "the RK4 step dt = {} ms exceeds its linear stability limit of {:.2} ms for this robot \
         and surface at standstill (eigenvalue {:.0}{:+.0}j 1/s); the run may diverge while the \
         robot is at or near rest: use a smaller dt, or method \"implicit\" or \"rk45\"",
        settings.dt * 1e3,
        limit.dt_max * 1e3,
        re,
        im
    )))
}

#[cfg(test)]
mod stability_tests {
    use super::*;

    #[test]
    fn rk4_limits_on_the_axes_are_the_textbook_values() {
        // Negative real axis: 2.785; imaginary axis: 2√2.
        let real = rk4_limit_for(-1.0, 0.0).unwrap();
        assert!((real - 2.785).abs() < 1e-3, "{real}");
        let imag = rk4_limit_for(-1e-9, 1.0).unwrap();
        assert!((imag - 8f64.sqrt()).abs() < 1e-3, "{imag}");
        assert_eq!(rk4_limit_for(1.0, 0.0), None);
        assert_eq!(rk4_limit_for(0.0, 0.0), None);
    }
}
