//! Analytic Jacobians of the right-hand side `x' = f(x, τ)`, `x = (q, v)`: `∂(q', v')/∂(q, v)`
//! and `∂v'/∂τ`, exact to round-off, with the structure of the model.
//!
//! # The method
//!
//! Every wheel couples to the body only (MODEL.md §7): its contribution depends on the 12 body
//! coordinates and rates `(x, y, z, φ, θ, ψ, x', …, ψ')` and on its own 6 (`h_j, θw_j, θm_j, h'_j,
//! θw'_j, θm'_j`). One pass over the wheels evaluates each wheel's part of the right-hand side
//! with forward-mode dual numbers over those 18 inputs ([`crate::dual`]), through the same
//! generic kinematics, suspension and force assembly that the right-hand side runs with `f64`.
//! The pieces that stay `f64` enter by the chain rule with their own exact derivatives: the
//! traction law (dual numbers over `(ρ', η', θw', N)`: [`Surface::contact_partials`]), the terrain
//! (height, gradient and Hessian: [`Terrain::height_gradient_hessian`]), the motor envelope
//! ([`Model::delivered_partials`]) and the backlash dead zone. The body accelerations follow
//! from `H̄_b a = f_b`: `∂a = H̄_b⁻¹ (∂f_b − ∂H̄_b a)`, one `6 × 6` factorization and one solve per
//! column. The cost is `O(W)` (plus the `O(n²)` zeroing of the dense result); nothing is
//! allocated after [`JacobianWork::new`].
//!
//! At a kink of `f` (the traction table's saturation, the `max(|r θw'|, |ρ'|, v_ε)` of the slip
//! ratio, `N = 0`, the dead-zone edges, the motor envelope's corners) the result is the
//! derivative of the branch the right-hand side takes at `x` (a one-sided derivative), never a
//! blend. The one approximation: with surface patches, the derivative of the blend weights with
//! respect to the contact point's position is a central difference of the blend (`10⁻⁶ m`),
//! the rest of the patches' contact exact.

use nalgebra::{DMatrix, Matrix3, Matrix6, Vector3, Vector6};
use num_traits::Zero;

use crate::dual::{Dual, Real};
use crate::dynamics::{add_wheel, body_solve, body_solve_rigid, body_terms, spring_state};
use crate::error::{check_vec, NaxleError, Result};
use crate::kinematics::{body_velocities, BodyKinematics, MountKinematics};
use crate::model::Model;
use crate::terrain::World;
use crate::traction::ContactPartials;

/// The tangents of one wheel's evaluation: the 12 body inputs, then the wheel's own 6.
const NT: usize = 18;
type D = Dual<NT>;
/// Tangent of `q[0..6]` (`x, y, z, φ, θ, ψ`): `0..6`; of the body velocities: `6..12`.
const T_VB: usize = 6;
const T_HEIGHT: usize = 12;
const T_SPIN: usize = 13;
const T_MOTOR: usize = 14;
const T_HEIGHT_RATE: usize = 15;
const T_SPIN_RATE: usize = 16;
const T_MOTOR_RATE: usize = 17;

/// Workspace of the analytic Jacobians ([`jacobians_into`]): made once per model, reused, so
/// that an evaluation allocates nothing.
#[derive(Clone, Debug)]
pub struct JacobianWork {
    /// `∂f_b/∂(local tangent k)` of each wheel: `[wheel][k][row]`.
    local_f: Vec<[[f64; 6]; 6]>,
}

impl JacobianWork {
    /// A workspace for `model`.
    pub fn new(model: &Model) -> JacobianWork {
        JacobianWork {
            local_f: vec![[[0.0; 6]; 6]; model.n_wheels],
        }
    }
}

/// The column of `x = (q, v)` of body tangent `k` (`None`: a held rate of the rigid variant).
#[inline(always)]
fn body_column(model: &Model, k: usize) -> Option<usize> {
    if k < T_VB {
        return Some(k);
    }
    let r = k - T_VB;
    match (model.rigid, r) {
        (false, _) => Some(model.nq + r),
        (true, 0 | 1) => Some(model.nq + r),
        (true, 5) => Some(model.nq + 2),
        (true, _) => None,
    }
}

/// The column of `x` of local tangent `k` (`12..18`) of wheel `j`.
#[inline(always)]
fn local_column(model: &Model, j: usize, k: usize) -> Option<usize> {
    let (ql, vl, nq) = (model.q_layout, model.v_layout, model.nq);
    match k {
        T_HEIGHT => Some(ql.height + j),
        T_SPIN => Some(ql.spin + j),
        T_MOTOR => Some(ql.motor + j),
        T_HEIGHT_RATE => vl.height.map(|o| nq + o + j),
        T_SPIN_RATE => Some(nq + vl.spin + j),
        _ => Some(nq + vl.motor + j),
    }
}

/// `a` with derivatives `Σ_k a_k d(in_k)`: the chain rule through an `f64` function.
#[inline(always)]
fn chain<const K: usize>(v: f64, slopes: [f64; K], inputs: [&D; K]) -> D {
    let mut d = [0.0; NT];
    for (s, x) in slopes.iter().zip(inputs) {
        if *s != 0.0 {
            for (a, b) in d.iter_mut().zip(&x.d) {
                *a += s * b;
            }
        }
    }
    Dual { v, d }
}

/// Writes into `jac` (row-major, `dim × dim`) `∂g/∂y` and into `jtau` (row-major, `dim × W`)
/// `∂g/∂τ_cmd` of `g = (q', v')` over `y = (q, v)`, `dim = nq + nv`; with `energy`, also the rows
/// of the power terms `(P_in, P_diss)` of the simulation state `y = (q, v, W_in, W_diss)` (its
/// right-hand side, [`crate::simulate`]), `dim = nq + nv + 2` (their columns are zero). `tau_cmd`
/// is the commanded input (through [`Model::delivered_torques`]). Only the entries of the
/// model's sparsity pattern are written (`O(W)` of them, every one on each call): the caller
/// zeroes the buffers once. Inputs unchecked; returns false when the body block is not positive
/// definite or a result is not finite.
#[allow(clippy::too_many_arguments)]
pub(crate) fn jacobian_into(
    model: &Model,
    world: &World,
    q: &[f64],
    v: &[f64],
    tau_cmd: &[f64],
    work: &mut JacobianWork,
    jac: &mut [f64],
    mut jtau: Option<&mut [f64]>,
    energy: bool,
) -> bool {
    let (nq, nv, w) = (model.nq, model.nv, model.n_wheels);
    let (ql, vl) = (model.q_layout, model.v_layout);
    let dim = nq + nv + if energy { 2 } else { 0 };
    let jac = &mut jac[..dim * dim];
    let (e_in, e_diss) = (nq + nv, nq + nv + 1);
    if energy {
        // The power rows accumulate over the wheels.
        jac[e_in * dim..].fill(0.0);
    }
    let g = model.gravity;
    let r = model.wheel_radius;
    let m_w = model.wheel_mass;
    let surface = &world.surface;
    let patches = &world.patches;
    let terrain = &world.terrain;

    // The body, over the body tangents.
    let vb = body_velocities(model, v);
    let angles = [D::var(q[3], 3), D::var(q[4], 4), D::var(q[5], 5)];
    let vbd: [D; 6] = std::array::from_fn(|k| D::var(vb[k], T_VB + k));
    let bk = BodyKinematics::from_angles(angles, vbd);
    let (rot_block, rot_bias) = body_terms(model, &bk);
    let mut m = [[D::zero(); 6]; 6];
    for k in 0..3 {
        m[k][k] = D::cst(model.body_mass);
        for l in 0..=k {
            m[3 + k][3 + l] = rot_block[(k, l)];
        }
    }
    m[5][5] += D::cst(w as f64 * model.wheel_inertia_yaw);
    let mut f = [
        D::zero(),
        D::zero(),
        D::cst(-model.body_mass * g),
        -rot_bias.x,
        -rot_bias.y,
        -rot_bias.z,
    ];
    let (c, s) = (bk.cos_yaw, bk.sin_yaw);
    let gyro = vbd[5] * m_w;
    let z = D::var(q[2], 2);
    let (x0, y0) = (D::var(q[0], 0), D::var(q[1], 1));

    // Writes (or adds, with `add`) the derivatives of `d` to row `row`: the body tangents to
    // the body's columns, wheel `j`'s local tangents to its columns.
    let scatter = |jac: &mut [f64], row: usize, j: usize, d: &D, add: bool| {
        let base = row * dim;
        for (k, dk) in d.d.iter().enumerate() {
            let col = if k < T_HEIGHT {
                body_column(model, k)
            } else {
                local_column(model, j, k)
            };
            if let Some(col) = col {
                let e = &mut jac[base + col];
                *e = if add { *e + dk } else { *dk };
            }
        }
    };

    for j in 0..w {
        let params = &model.wheels[j];
        for fr in f.iter_mut() {
            fr.d[T_HEIGHT..].fill(0.0);
        }
        let h = D::var(q[ql.height + j], T_HEIGHT);
        let h_dot = match vl.height {
            Some(off) => D::var(v[off + j], T_HEIGHT_RATE),
            None => D::zero(),
        };
        let mk = MountKinematics::at(z, &bk, &params.mount);
        let ck = if model.traction_at_mount {
            mk
        } else {
            MountKinematics::at(z, &bk, &params.contact)
        };
        // The contact point (where the terrain and the patches are looked up).
        let (cx, cy) = (x0 + ck.offset.x, y0 + ck.offset.y);
        let (ground, grad) = if terrain.is_flat() {
            (D::zero(), [D::zero(); 2])
        } else {
            let (f0, g0, hs) = terrain.height_gradient_hessian(cx.v, cy.v);
            (
                chain(f0, [g0[0], g0[1]], [&cx, &cy]),
                [
                    chain(g0[0], [hs[0], hs[1]], [&cx, &cy]),
                    chain(g0[1], [hs[1], hs[2]], [&cx, &cy]),
                ],
            )
        };
        let ground_rate = grad[0] * ck.velocity[0] + grad[1] * ck.velocity[1];
        let springs = spring_state(model, j, &mk, h, h_dot, ground, ground_rate);
        let load = if model.rigid {
            D::cst(model.static_normal_load[j])
        } else {
            (springs.lower_force + m_w * g).max(D::zero())
        };
        let spin_rate = D::var(v[vl.spin + j], T_SPIN_RATE);
        let (rho_dot, eta_dot) = (ck.rho_dot, ck.eta_dot);
        let of = |s: &crate::traction::Surface| {
            s.contact_partials(rho_dot.v, eta_dot.v, spin_rate.v, r, load.v)
        };
        let (cp, spatial): (ContactPartials, [[f64; 2]; 3]) = if patches.is_empty() {
            (of(surface), [[0.0; 2]; 3])
        } else {
            let cp = patches.contact(surface, cx.v, cy.v, of).0;
            // The blend weights' gradient in the contact point: a central difference.
            let at = |x: f64, y: f64| {
                let k = patches
                    .contact(surface, x, y, |s| {
                        s.contact_rhs(rho_dot.v, eta_dot.v, spin_rate.v, r, load.v)
                    })
                    .0;
                [k.force_x, k.force_y, k.rolling_moment]
            };
            let e = 1e-6;
            let (xp, xm) = (at(cx.v + e, cy.v), at(cx.v - e, cy.v));
            let (yp, ym) = (at(cx.v, cy.v + e), at(cx.v, cy.v - e));
            let sp =
                std::array::from_fn(|i| [(xp[i] - xm[i]) / (2.0 * e), (yp[i] - ym[i]) / (2.0 * e)]);
            (cp, sp)
        };
        let inputs = [&rho_dot, &eta_dot, &spin_rate, &load, &cx, &cy];
        let slopes = |i: usize| {
            let d = cp.d[i];
            [d[0], d[1], d[2], d[3], spatial[i][0], spatial[i][1]]
        };
        let force_x = chain(cp.contact.force_x, slopes(0), inputs);
        let force_y = chain(cp.contact.force_y, slopes(1), inputs);
        let moment = chain(cp.contact.rolling_moment, slopes(2), inputs);

        add_wheel(
            model,
            j,
            (&mut m, &mut f),
            [force_x, force_y],
            gyro,
            (&mk, &ck),
            &springs,
            grad,
            (c, s),
        );
        for (k, col) in work.local_f[j].iter_mut().enumerate() {
            for (row, fr) in col.iter_mut().zip(&f) {
                *row = fr.d[T_HEIGHT + k];
            }
        }

        // The wheel's own rows.
        let spin = D::var(q[ql.spin + j], T_SPIN);
        let motor = D::var(q[ql.motor + j], T_MOTOR);
        let motor_rate = D::var(v[vl.motor + j], T_MOTOR_RATE);
        let e = spin - motor;
        let dz = Dual {
            v: model.dead_zone(e.v),
            d: e.d.map(|d| d * model.dead_zone_slope(e.v)),
        };
        let e_dot = spin_rate - motor_rate;
        let joint = dz * model.motor_stiffness + e_dot * model.motor_damping;
        let (tau_v, dtau_cmd, dtau_rate) = if model.has_motor_model() {
            model.delivered_partials(j, tau_cmd[j], motor_rate.v)
        } else {
            (tau_cmd[j], 1.0, 0.0)
        };
        let tau = chain(tau_v, [dtau_rate], [&motor_rate]);
        let inv_spin = 1.0 / model.wheel_inertia_spin;
        let inv_motor = 1.0 / model.motor_inertia;
        let spin_acc = (moment - force_x * r - joint) * inv_spin;
        let motor_acc = (tau + joint) * inv_motor;
        scatter(jac, nq + vl.spin + j, j, &spin_acc, false);
        scatter(jac, nq + vl.motor + j, j, &motor_acc, false);
        if let Some(off) = vl.height {
            let h_acc = (springs.lower_force - springs.upper_force - params.particle_mass * g)
                / params.particle_mass;
            scatter(jac, nq + off + j, j, &h_acc, false);
        }
        scatter(jac, ql.eta + j, j, &eta_dot, false);
        scatter(jac, ql.rho + j, j, &rho_dot, false);
        if let Some(jt) = jtau.as_deref_mut() {
            jt[(nq + vl.motor + j) * w + j] = dtau_cmd * inv_motor;
            if energy {
                jt[e_in * w + j] = dtau_cmd * motor_rate.v;
            }
        }
        if energy {
            let input = tau * motor_rate;
            let traction = force_x * (rho_dot - spin_rate * r) + force_y * eta_dot;
            let rolling = moment * spin_rate;
            let damping = springs.upper_rate * springs.upper_rate * params.upper_damping
                + springs.lower_rate * springs.lower_rate * params.lower_damping
                + e_dot * e_dot * model.motor_damping;
            scatter(jac, e_in, j, &input, true);
            scatter(jac, e_diss, j, &(damping - traction - rolling), true);
        }
    }

    // q' = S v: rows of the identity for the coordinates in v.
    let body_rows: &[usize] = if model.rigid {
        &[0, 1, 5]
    } else {
        &[0, 1, 2, 3, 4, 5]
    };
    for (i, &row) in body_rows.iter().enumerate() {
        jac[row * dim + nq + i] = 1.0;
    }
    for j in 0..w {
        jac[(ql.spin + j) * dim + nq + vl.spin + j] = 1.0;
        jac[(ql.motor + j) * dim + nq + vl.motor + j] = 1.0;
        if let Some(off) = vl.height {
            jac[(ql.height + j) * dim + nq + off + j] = 1.0;
        }
    }

    // The body accelerations: ∂a = H̄_b⁻¹ (∂f_b − ∂H̄_b a).
    let mv: [[f64; 6]; 6] = std::array::from_fn(|a| std::array::from_fn(|b| m[a][b].v));
    let fv: [f64; 6] = std::array::from_fn(|a| f[a].v);
    let nb = body_rows.len();
    // The accelerations exactly as the right-hand side solves for them (the rigid variant's
    // `x, y, ψ` scattered to their rows).
    let acc = if model.rigid {
        let Some(a) = body_solve_rigid(&mv, &fv) else {
            return false;
        };
        let mut acc = [0.0; 6];
        for (i, &row) in body_rows.iter().enumerate() {
            acc[row] = a[i];
        }
        acc
    } else {
        let Some(a) = body_solve(&mv, &fv) else {
            return false;
        };
        a
    };
    let Some(factor) = BodyFactor::new(&mv, body_rows) else {
        return false;
    };
    let sym = |a: usize, b: usize| if b <= a { m[a][b] } else { m[b][a] };
    let mut rhs = [0.0; 6];
    for k in 0..T_HEIGHT {
        let Some(col) = body_column(model, k) else {
            continue;
        };
        for (i, &ra) in body_rows.iter().enumerate() {
            let mut x = f[ra].d[k];
            if (3..6).contains(&k) {
                for &cb in body_rows {
                    x -= sym(ra, cb).d[k] * acc[cb];
                }
            }
            rhs[i] = x;
        }
        let sol = factor.solve(&rhs[..nb]);
        for i in 0..nb {
            jac[(nq + i) * dim + col] = sol[i];
        }
    }
    for j in 0..w {
        for k in 0..6 {
            let Some(col) = local_column(model, j, T_HEIGHT + k) else {
                continue;
            };
            let lf = &work.local_f[j][k];
            for (i, &ra) in body_rows.iter().enumerate() {
                rhs[i] = lf[ra];
            }
            let sol = factor.solve(&rhs[..nb]);
            for i in 0..nb {
                jac[(nq + i) * dim + col] = sol[i];
            }
        }
    }
    jac.iter().all(|x| x.is_finite())
}

/// The Cholesky factor of the body block of `H̄` over `rows` (6, or `x, y, ψ` for the rigid
/// variant).
#[allow(clippy::large_enum_variant)] // one on the stack per call
enum BodyFactor {
    Full(nalgebra::Cholesky<f64, nalgebra::Const<6>>),
    Rigid(nalgebra::Cholesky<f64, nalgebra::Const<3>>),
}

impl BodyFactor {
    fn new(m: &[[f64; 6]; 6], rows: &[usize]) -> Option<BodyFactor> {
        let sym = |a: usize, b: usize| if b <= a { m[a][b] } else { m[b][a] };
        if rows.len() == 6 {
            Matrix6::from_fn(sym).cholesky().map(BodyFactor::Full)
        } else {
            Matrix3::from_fn(|a, b| sym(rows[a], rows[b]))
                .cholesky()
                .map(BodyFactor::Rigid)
        }
    }

    fn solve(&self, rhs: &[f64]) -> [f64; 6] {
        let mut out = [0.0; 6];
        match self {
            BodyFactor::Full(c) => {
                let mut x = Vector6::from_column_slice(rhs);
                c.solve_mut(&mut x);
                out.copy_from_slice(x.as_slice());
            }
            BodyFactor::Rigid(c) => {
                let mut x = Vector3::from_column_slice(rhs);
                c.solve_mut(&mut x);
                out[..3].copy_from_slice(x.as_slice());
            }
        }
        out
    }
}

/// The analytic Jacobians of `q' = S(q) v` and of the forward dynamics `v'` at one point (see
/// [`jacobians`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Jacobians {
    /// `∂q'/∂q`, `nq × nq` (the rows of `η_j`, `ρ_j`: the constraint rows' dependence on the
    /// pose; every other row is zero).
    pub dqdot_dq: DMatrix<f64>,
    /// `∂q'/∂v = S(q)`, `nq × nv`.
    pub dqdot_dv: DMatrix<f64>,
    /// `∂v'/∂q`, `nv × nq`.
    pub dvdot_dq: DMatrix<f64>,
    /// `∂v'/∂v`, `nv × nv`.
    pub dvdot_dv: DMatrix<f64>,
    /// `∂v'/∂τ`, `nv × W` (the commanded input: through `motor.limits` or `motor.dc` when the
    /// model has them).
    pub dvdot_dtau: DMatrix<f64>,
}

/// [`jacobians`] without allocating: `∂(q', v')/∂(q, v)` into `jac` (row-major, `(nq + nv)²`,
/// rows and columns in the order of `x = (q, v)`, as [`crate::linearize`]'s `A`) and `∂(q',
/// v')/∂τ` into `jtau` (row-major, `(nq + nv) × W`), with the workspace `work` made for `model`.
/// Only the `O(W)` entries of the model's sparsity pattern are written, all of them on every call:
/// zero the buffers once before the first call (the other entries are structurally zero).
///
/// # Errors
/// As [`jacobians`]; [`NaxleError::DimensionMismatch`] naming `jac`, `jtau` or `work` for buffers
/// of the wrong size.
#[allow(clippy::too_many_arguments)]
pub fn jacobians_into(
    model: &Model,
    world: &World,
    q: &[f64],
    v: &[f64],
    tau: &[f64],
    work: &mut JacobianWork,
    jac: &mut [f64],
    jtau: &mut [f64],
) -> Result<()> {
    let (nq, nv, w) = (model.nq, model.nv, model.n_wheels);
    check_vec("q", q, nq)?;
    check_vec("v", v, nv)?;
    check_vec("tau", tau, w)?;
    world.check_model(model)?;
    let n = nq + nv;
    for (what, len, want) in [
        ("jac", jac.len(), n * n),
        ("jtau", jtau.len(), n * w),
        ("work (made for another model)", work.local_f.len(), w),
    ] {
        if len != want {
            return Err(NaxleError::DimensionMismatch {
                what: what.into(),
                expected: want,
                found: len,
            });
        }
    }
    if !jacobian_into(model, world, q, v, tau, work, jac, Some(jtau), false) {
        return Err(NaxleError::Numerical {
            what: "analytic Jacobian".into(),
            reason: "the reduced mass matrix is not positive definite or a derivative is not \
                     finite"
                .into(),
        });
    }
    Ok(())
}

/// The analytic Jacobians of the right-hand side at `(q, v)` (sizes `nq`, `nv`) with the motor
/// inputs `tau` (size `W`) in `world`: `∂q'/∂q`, `∂q'/∂v`, `∂v'/∂q`, `∂v'/∂v` and `∂v'/∂τ`, in the
/// orders of [`crate::QLayout`] and [`crate::VLayout`]. Exact to round-off; at a kink of the
/// dynamics (traction-table saturation, the slip ratio's `max`, `N = 0`, the dead zone, the motor
/// envelope) the derivative of the branch taken at this point. `O(W)` work per call besides the
/// dense results (the module documentation of `jacobian.rs` gives the method).
///
/// # Errors
/// [`NaxleError::DimensionMismatch`] / [`NaxleError::NonFiniteInput`] naming `q`, `v` or `tau`;
/// [`NaxleError::InvalidParameter`] when `world` does not suit the model; [`NaxleError::Numerical`]
/// when the reduced mass matrix is not positive definite or a derivative is not finite.
pub fn jacobians(
    model: &Model,
    world: &World,
    q: &[f64],
    v: &[f64],
    tau: &[f64],
) -> Result<Jacobians> {
    let (nq, nv, w) = (model.nq, model.nv, model.n_wheels);
    let n = nq + nv;
    // Sizes checked before allocating.
    check_vec("q", q, nq)?;
    check_vec("v", v, nv)?;
    check_vec("tau", tau, w)?;
    let mut work = JacobianWork::new(model);
    let mut jac = vec![0.0; n * n];
    let mut jtau = vec![0.0; n * w];
    jacobians_into(model, world, q, v, tau, &mut work, &mut jac, &mut jtau)?;
    let block = |r0: usize, nr: usize, c0: usize, nc: usize| {
        DMatrix::from_fn(nr, nc, |i, k| jac[(r0 + i) * n + c0 + k])
    };
    Ok(Jacobians {
        dqdot_dq: block(0, nq, 0, nq),
        dqdot_dv: block(0, nq, nq, nv),
        dvdot_dq: block(nq, nv, 0, nq),
        dvdot_dv: block(nq, nv, nq, nv),
        dvdot_dtau: DMatrix::from_fn(nv, w, |i, k| jtau[(nq + i) * w + k]),
    })
}
