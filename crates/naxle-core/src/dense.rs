//! The dense reference path: the full matrices and vectors of MODEL.md §7 in the unconstrained
//! coordinates `q` (size `nq`), assembled explicitly with faer.
//!
//! These are the definitions written out — `H = ∂²T/∂q'²`, `A`, `S`, `S' v`, `c`, `g`, `∂D/∂q'`,
//! `Q` — and the two textbook ways of solving them: the projected system
//! `Sᵀ H S v' = Sᵀ(Q − c − g − ∂D/∂q') − Sᵀ H S' v`, and the multiplier (KKT) form
//! `H q'' − Aᵀ λ = Q − c − g − ∂D/∂q'`, `A q'' = −A' q'`. They cost `O(n³)` and allocate; the
//! structured solver of [`crate::dynamics`] is tested against them.

use faer::linalg::solvers::Solve;
use faer::Mat;
use nalgebra::{Matrix3, Vector3};

use crate::dynamics::{normal_load, particle, wheel_geometry};
use crate::error::{check_vec, NaxleError, Result};
use crate::kinematics::{body_velocities, BodyKinematics, MountKinematics};
use crate::model::Model;
use crate::terrain::{Terrain, World};

fn mat_from_fn(r: usize, c: usize, f: impl Fn(usize, usize) -> f64) -> Mat<f64> {
    Mat::from_fn(r, c, f)
}

fn col(v: &[f64]) -> Mat<f64> {
    Mat::from_fn(v.len(), 1, |i, _| v[i])
}

fn to_vec(m: &Mat<f64>) -> Vec<f64> {
    (0..m.nrows()).map(|i| m[(i, 0)]).collect()
}

fn checked(model: &Model, q: &[f64]) -> Result<()> {
    check_vec("q", q, model.nq)
}

/// Body kinematics at `q` for the body velocities `vb`.
fn body(q: &[f64], vb: [f64; 6]) -> BodyKinematics {
    BodyKinematics::new(q, vb)
}

/// The full mass matrix `H(q) = ∂²T/∂q'²` (`nq × nq`).
pub fn mass_matrix(model: &Model, q: &[f64]) -> Result<Mat<f64>> {
    checked(model, q)?;
    let nq = model.nq;
    let l = model.q_layout;
    let bk = body(q, [0.0; 6]);
    let mut h = Mat::<f64>::zeros(nq, nq);
    for k in 0..3 {
        h[(k, k)] = model.body_mass;
    }
    let rot = bk.e.transpose() * Matrix3::from_diagonal(&model.body_inertia) * bk.e;
    for a in 0..3 {
        for b in 0..3 {
            h[(3 + a, 3 + b)] = rot[(a, b)];
        }
    }
    for (j, p) in model.wheels.iter().enumerate() {
        let mk = MountKinematics::new(q, &bk, &p.mount);
        // Particle: horizontal velocity J_h q_b' with J_h = [I₂ 0 | jac].
        let jh = |row: usize, k: usize| -> f64 {
            match k {
                0 | 1 => f64::from(u8::from(row == k)),
                2 => 0.0,
                _ => mk.jac_angular[row][k - 3],
            }
        };
        for a in 0..6 {
            for b in 0..6 {
                h[(a, b)] += p.particle_mass * (jh(0, a) * jh(0, b) + jh(1, a) * jh(1, b));
            }
        }
        h[(5, 5)] += model.wheel_inertia_yaw;
        h[(l.eta + j, l.eta + j)] = model.wheel_mass;
        h[(l.rho + j, l.rho + j)] = model.wheel_mass;
        h[(l.spin + j, l.spin + j)] = model.wheel_inertia_spin;
        h[(l.motor + j, l.motor + j)] = model.motor_inertia;
        h[(l.height + j, l.height + j)] = p.particle_mass;
    }
    Ok(h)
}

/// The constraint matrix `A(q)` (`2W × nq`, MODEL.md §4, at the contact points): row `2j` is `ρ'_j − gρ_j · q_b' = 0`,
/// row `2j+1` is `η'_j − gη_j · q_b' = 0`.
pub fn constraint_matrix(model: &Model, q: &[f64]) -> Result<Mat<f64>> {
    checked(model, q)?;
    let l = model.q_layout;
    let bk = body(q, [0.0; 6]);
    let mut a = Mat::<f64>::zeros(2 * model.n_wheels, model.nq);
    for (j, p) in model.wheels.iter().enumerate() {
        let mk = MountKinematics::new(q, &bk, &p.contact);
        let (g_rho, g_eta) = mk.constraint_rows(&bk);
        a[(2 * j, l.rho + j)] = 1.0;
        a[(2 * j + 1, l.eta + j)] = 1.0;
        for k in 0..6 {
            a[(2 * j, k)] = -g_rho[k];
            a[(2 * j + 1, k)] = -g_eta[k];
        }
    }
    Ok(a)
}

/// The null-space basis `S(q)` (`nq × nv`) with `q' = S v` and `A S = 0`.
pub fn null_space(model: &Model, q: &[f64]) -> Result<Mat<f64>> {
    checked(model, q)?;
    let l = model.q_layout;
    let vl = model.v_layout;
    let dofs = model.body_dofs();
    let bk = body(q, [0.0; 6]);
    let mut s = Mat::<f64>::zeros(model.nq, model.nv);
    for (c, &k) in dofs.iter().enumerate() {
        s[(k, c)] = 1.0;
    }
    for (j, p) in model.wheels.iter().enumerate() {
        let mk = MountKinematics::new(q, &bk, &p.contact);
        let (g_rho, g_eta) = mk.constraint_rows(&bk);
        for (c, &k) in dofs.iter().enumerate() {
            s[(l.rho + j, c)] = g_rho[k];
            s[(l.eta + j, c)] = g_eta[k];
        }
        s[(l.spin + j, vl.spin + j)] = 1.0;
        s[(l.motor + j, vl.motor + j)] = 1.0;
        if let Some(off) = vl.height {
            s[(l.height + j, off + j)] = 1.0;
        }
    }
    Ok(s)
}

/// `S' v` (size `nq`): the rate of the null-space basis applied to `v`.
pub fn null_space_rate_times_v(model: &Model, q: &[f64], v: &[f64]) -> Result<Vec<f64>> {
    checked(model, q)?;
    check_vec("v", v, model.nv)?;
    let l = model.q_layout;
    let bk = body(q, body_velocities(model, v));
    let mut out = vec![0.0; model.nq];
    for (j, p) in model.wheels.iter().enumerate() {
        let mk = MountKinematics::new(q, &bk, &p.contact);
        let (rho, eta) = mk.constraint_bias(&bk);
        out[l.rho + j] = rho;
        out[l.eta + j] = eta;
    }
    Ok(out)
}

/// The full velocity `q' = S v` (size `nq`).
fn full_velocity(model: &Model, q: &[f64], v: &[f64]) -> Result<Vec<f64>> {
    let s = null_space(model, q)?;
    Ok(to_vec(&(&s * col(v))))
}

/// The velocity-product vector `c(q, q') = (∂(H q')/∂q) q' − ∂T/∂q` (size `nq`) at `q' = S v`.
pub fn coriolis(model: &Model, q: &[f64], v: &[f64]) -> Result<Vec<f64>> {
    checked(model, q)?;
    check_vec("v", v, model.nv)?;
    let bk = body(q, body_velocities(model, v));
    let inertia = Matrix3::from_diagonal(&model.body_inertia);
    let iw = inertia * bk.omega_body;
    let rot: Vector3<f64> = bk.e.transpose() * (inertia * bk.edot_rates + bk.omega_body.cross(&iw));
    let mut c = vec![0.0; model.nq];
    c[3] = rot.x;
    c[4] = rot.y;
    c[5] = rot.z;
    for p in &model.wheels {
        let mk = MountKinematics::new(q, &bk, &p.mount);
        let [ax, ay] = mk.accel_vp;
        c[0] += p.particle_mass * ax;
        c[1] += p.particle_mass * ay;
        for k in 0..3 {
            c[3 + k] += p.particle_mass * (mk.jac_angular[0][k] * ax + mk.jac_angular[1][k] * ay);
        }
    }
    Ok(c)
}

/// Generalized forces of the potential, `g(q) = ∂U/∂q` (size `nq`), and of the dissipation,
/// `∂D/∂q'` at `q' = S v` (size `nq`), over `terrain`.
pub fn potential_and_damping_forces(
    model: &Model,
    q: &[f64],
    v: &[f64],
    terrain: &Terrain,
) -> Result<(Vec<f64>, Vec<f64>)> {
    checked(model, q)?;
    check_vec("v", v, model.nv)?;
    let l = model.q_layout;
    let vl = model.v_layout;
    let bk = body(q, body_velocities(model, v));
    let mut g = vec![0.0; model.nq];
    let mut d = vec![0.0; model.nq];
    g[2] = model.body_mass * model.gravity;
    for (j, p) in model.wheels.iter().enumerate() {
        let (h, h_dot) = particle(model, q, v, j);
        let geo = wheel_geometry(model, j, q, &bk, h, h_dot, terrain);
        let (mk, s) = (&geo.mount, &geo.springs);
        let ku_du = p.upper_stiffness * s.upper_compression;
        let kl_dl = p.lower_stiffness * s.lower_compression;
        let cu_du = p.upper_damping * s.upper_rate;
        let cl_dl = p.lower_damping * s.lower_rate;
        let grad = [1.0, mk.height_grad[0], mk.height_grad[1]];
        for k in 0..3 {
            g[2 + k] -= ku_du * grad[k];
            d[2 + k] -= cu_du * grad[k];
        }
        // δ_l = L_l − h + r + f(C_j): ∂δ_l/∂q_b = ∇f · ∂C_j/∂q_b, and m_w g f(C_j).
        let jc = &geo.contact.jac_angular;
        let fg = geo.ground_grad;
        let dc = [
            fg[0],
            fg[1],
            0.0,
            fg[0] * jc[0][0] + fg[1] * jc[1][0],
            fg[0] * jc[0][1] + fg[1] * jc[1][1],
            fg[0] * jc[0][2] + fg[1] * jc[1][2],
        ];
        for k in 0..6 {
            g[k] += (kl_dl + model.wheel_mass * model.gravity) * dc[k];
            d[k] += cl_dl * dc[k];
        }
        g[l.height + j] = p.particle_mass * model.gravity + ku_du - kl_dl;
        d[l.height + j] = cu_du - cl_dl;
        let joint = model.motor_stiffness * model.dead_zone(q[l.spin + j] - q[l.motor + j]);
        let joint_rate = model.motor_damping * (v[vl.spin + j] - v[vl.motor + j]);
        g[l.spin + j] = joint;
        g[l.motor + j] = -joint;
        d[l.spin + j] = joint_rate;
        d[l.motor + j] = -joint_rate;
    }
    Ok((g, d))
}

/// The applied generalized forces `Q` (size `nq`, MODEL.md §6): motor torques and traction.
pub fn applied_forces(
    model: &Model,
    q: &[f64],
    v: &[f64],
    tau: &[f64],
    world: &World,
) -> Result<Vec<f64>> {
    checked(model, q)?;
    check_vec("v", v, model.nv)?;
    check_vec("tau", tau, model.n_wheels)?;
    let l = model.q_layout;
    let vl = model.v_layout;
    let bk = body(q, body_velocities(model, v));
    let mut out = vec![0.0; model.nq];
    for j in 0..model.n_wheels {
        let (h, h_dot) = particle(model, q, v, j);
        let geo = wheel_geometry(model, j, q, &bk, h, h_dot, &world.terrain);
        let load = normal_load(model, j, &geo.springs);
        let p = bk.rot * model.wheels[j].contact;
        let (c, _) = world
            .patches
            .contact(&world.surface, q[0] + p.x, q[1] + p.y, |s| {
                s.contact(
                    geo.contact.rho_dot,
                    geo.contact.eta_dot,
                    v[vl.spin + j],
                    model.wheel_radius,
                    load,
                )
            });
        out[l.rho + j] = c.force_x;
        out[l.eta + j] = c.force_y;
        out[l.spin + j] = -model.wheel_radius * c.force_x + c.rolling_moment;
        out[l.motor + j] = tau[j];
    }
    Ok(out)
}

/// The reduced mass matrix `H̄ = Sᵀ H S` (`nv × nv`), by dense products.
pub fn reduced_mass_matrix(model: &Model, q: &[f64]) -> Result<Mat<f64>> {
    let h = mass_matrix(model, q)?;
    let s = null_space(model, q)?;
    Ok(s.transpose() * &h * &s)
}

/// The reduced right-hand side `Sᵀ(Q − c − g − ∂D/∂q') − Sᵀ H S' v` (size `nv`).
pub fn reduced_rhs(
    model: &Model,
    q: &[f64],
    v: &[f64],
    tau: &[f64],
    world: &World,
) -> Result<Vec<f64>> {
    let (rhs, _, _) = full_terms(model, q, v, tau, world)?;
    let s = null_space(model, q)?;
    let h = mass_matrix(model, q)?;
    let sdv = col(&null_space_rate_times_v(model, q, v)?);
    let out = s.transpose() * (col(&rhs) - &h * &sdv);
    Ok(to_vec(&out))
}

/// `Q − c − g − ∂D/∂q'` and the pieces `(A, S' v)` used by the solvers.
fn full_terms(
    model: &Model,
    q: &[f64],
    v: &[f64],
    tau: &[f64],
    world: &World,
) -> Result<(Vec<f64>, Mat<f64>, Vec<f64>)> {
    let qf = applied_forces(model, q, v, tau, world)?;
    let c = coriolis(model, q, v)?;
    let (g, d) = potential_and_damping_forces(model, q, v, &world.terrain)?;
    let rhs = (0..model.nq).map(|i| qf[i] - c[i] - g[i] - d[i]).collect();
    Ok((
        rhs,
        constraint_matrix(model, q)?,
        null_space_rate_times_v(model, q, v)?,
    ))
}

/// Forward dynamics by the dense projected system (faer Cholesky of `H̄`).
pub fn forward_dynamics_dense(
    model: &Model,
    q: &[f64],
    v: &[f64],
    tau: &[f64],
    world: &World,
) -> Result<Vec<f64>> {
    let hbar = reduced_mass_matrix(model, q)?;
    let rhs = col(&reduced_rhs(model, q, v, tau, world)?);
    let llt = hbar
        .llt(faer::Side::Lower)
        .map_err(|e| NaxleError::Numerical {
            what: "Cholesky factorization of the reduced mass matrix".into(),
            reason: format!("{e:?}"),
        })?;
    Ok(to_vec(&llt.solve(&rhs)))
}

/// Forward dynamics by the multiplier form: solves the KKT system
/// `[H −Aᵀ; A 0] [q''; λ] = [Q − c − g − ∂D/∂q'; A q''_target]` with `A q'' = −A' q'`
/// (`−A' q'` = the `ρ, η` rows of `S' v`), then returns `v'` = the entries of `q''` that are in `v`.
/// Also returns the multipliers `λ` (the constraint forces, size `2W`).
pub fn forward_dynamics_multiplier(
    model: &Model,
    q: &[f64],
    v: &[f64],
    tau: &[f64],
    world: &World,
) -> Result<(Vec<f64>, Vec<f64>)> {
    let (rhs, a, sdv) = full_terms(model, q, v, tau, world)?;
    let h = mass_matrix(model, q)?;
    let nq = model.nq;
    let m = a.nrows();
    let l = model.q_layout;
    // The rigid variant also holds z, φ, θ, h_j: add them as constraints q''_k = 0.
    let held: Vec<usize> = if model.rigid {
        let mut k = vec![2, 3, 4];
        k.extend((0..model.n_wheels).map(|j| l.height + j));
        k
    } else {
        vec![]
    };
    let mh = m + held.len();
    let kkt = mat_from_fn(nq + mh, nq + mh, |r, c| {
        if r < nq && c < nq {
            h[(r, c)]
        } else if r < nq {
            let row = c - nq;
            if row < m {
                -a[(row, r)]
            } else {
                -f64::from(u8::from(held[row - m] == r))
            }
        } else if c < nq {
            let row = r - nq;
            if row < m {
                a[(row, c)]
            } else {
                f64::from(u8::from(held[row - m] == c))
            }
        } else {
            0.0
        }
    });
    let mut b = Mat::<f64>::zeros(nq + mh, 1);
    for i in 0..nq {
        b[(i, 0)] = rhs[i];
    }
    for j in 0..model.n_wheels {
        b[(nq + 2 * j, 0)] = sdv[l.rho + j];
        b[(nq + 2 * j + 1, 0)] = sdv[l.eta + j];
    }
    let x = kkt.partial_piv_lu().solve(&b);
    let qdd = to_vec(&x);
    let mut vdot = Vec::with_capacity(model.nv);
    vdot.extend(model.body_dofs().iter().map(|&k| qdd[k]));
    vdot.extend((0..model.n_wheels).map(|j| qdd[l.spin + j]));
    vdot.extend((0..model.n_wheels).map(|j| qdd[l.motor + j]));
    if model.v_layout.height.is_some() {
        vdot.extend((0..model.n_wheels).map(|j| qdd[l.height + j]));
    }
    let lambda = (0..m).map(|i| qdd[nq + i]).collect();
    Ok((vdot, lambda))
}

/// `q' = S v` by the dense basis (reference for [`crate::dynamics::velocity`]).
pub fn velocity_dense(model: &Model, q: &[f64], v: &[f64]) -> Result<Vec<f64>> {
    checked(model, q)?;
    check_vec("v", v, model.nv)?;
    full_velocity(model, q, v)
}
