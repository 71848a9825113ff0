//! Energies, dissipation and power (MODEL.md §5, §10).
//!
//! These functions evaluate the definitions directly (not through the dynamics), so that tests
//! can audit the equations of motion against them.

use nalgebra::{Matrix3, Vector3};

use crate::dynamics::{evaluate_in, Data};
use crate::error::{check_vec, Result};
use crate::model::Model;
pub use crate::outputs::Power;
use crate::terrain::{check_terrain, Terrain, World};

fn rotation(q: &[f64]) -> (Matrix3<f64>, Matrix3<f64>) {
    let (sf, cf) = q[3].sin_cos();
    let (st, ct) = q[4].sin_cos();
    let (sp, cp) = q[5].sin_cos();
    let rz = Matrix3::new(cp, -sp, 0.0, sp, cp, 0.0, 0.0, 0.0, 1.0);
    let ry = Matrix3::new(ct, 0.0, st, 0.0, 1.0, 0.0, -st, 0.0, ct);
    let rx = Matrix3::new(1.0, 0.0, 0.0, 0.0, cf, -sf, 0.0, sf, cf);
    let e = Matrix3::new(1.0, 0.0, -st, 0.0, cf, sf * ct, 0.0, -sf, cf * ct);
    (rz * ry * rx, e)
}

/// Kinetic energy `T(q, q')` of MODEL.md §5 as a function of the *full* velocity `q'` (size `nq`,
/// the unconstrained coordinates: `ρ'`, `η'` are taken from `qdot`, not from the constraints).
pub fn kinetic_energy_full(model: &Model, q: &[f64], qdot: &[f64]) -> f64 {
    let (rot, e) = rotation(q);
    let omega = e * Vector3::new(qdot[3], qdot[4], qdot[5]);
    let r_dot = Vector3::new(qdot[0], qdot[1], qdot[2]);
    let ib = model.body_inertia;
    let mut t = 0.5 * model.body_mass * r_dot.norm_squared()
        + 0.5 * (ib.x * omega.x * omega.x + ib.y * omega.y * omega.y + ib.z * omega.z * omega.z);
    let l = model.q_layout;
    for (j, p) in model.wheels.iter().enumerate() {
        let mount_vel = r_dot + rot * omega.cross(&p.mount);
        let h_dot = qdot[l.height + j];
        t += 0.5
            * p.particle_mass
            * (mount_vel.x * mount_vel.x + mount_vel.y * mount_vel.y + h_dot * h_dot);
        let (rho_dot, eta_dot) = (qdot[l.rho + j], qdot[l.eta + j]);
        t += 0.5 * model.wheel_mass * (rho_dot * rho_dot + eta_dot * eta_dot);
        t += 0.5 * model.wheel_inertia_spin * qdot[l.spin + j].powi(2);
        t += 0.5 * model.wheel_inertia_yaw * qdot[5] * qdot[5];
        t += 0.5 * model.motor_inertia * qdot[l.motor + j].powi(2);
    }
    t
}

/// Potential energy `U(q)`: gravity (with the wheels' weight carried up the terrain), the
/// suspension springs and the motor joints (MODEL.md §5). `q`: size `nq`.
pub fn potential_energy(model: &Model, q: &[f64], terrain: &Terrain) -> f64 {
    let (rot, _) = rotation(q);
    let g = model.gravity;
    let l = model.q_layout;
    let mut u = model.body_mass * g * q[2];
    for (j, p) in model.wheels.iter().enumerate() {
        let h = q[l.height + j];
        let mount_z = q[2] + (rot * p.mount).z;
        let c = rot * p.contact;
        let ground = terrain.height(q[0] + c.x, q[1] + c.y);
        let du = p.upper_free_length - (mount_z - h);
        let dl = p.lower_free_length - (h - model.wheel_radius - ground);
        let joint = model.dead_zone(q[l.spin + j] - q[l.motor + j]);
        u += p.particle_mass * g * h
            + model.wheel_mass * g * ground
            + 0.5 * p.upper_stiffness * du * du
            + 0.5 * p.lower_stiffness * dl * dl
            + 0.5 * model.motor_stiffness * joint * joint;
    }
    u
}

/// Rayleigh dissipation `D(q, q')` (MODEL.md §5) of the full velocity `q'` (size `nq`); the
/// lower stage's rate `δ_l' = −h' + ∇f(C_j) · C_j'` follows the terrain under the contact point.
pub fn dissipation_full(model: &Model, q: &[f64], qdot: &[f64], terrain: &Terrain) -> f64 {
    let (rot, e) = rotation(q);
    let omega = e * Vector3::new(qdot[3], qdot[4], qdot[5]);
    let l = model.q_layout;
    let mut d = 0.0;
    for (j, p) in model.wheels.iter().enumerate() {
        let mount_z_rate = qdot[2] + (rot * omega.cross(&p.mount)).z;
        let h_dot = qdot[l.height + j];
        let du = -(mount_z_rate - h_dot);
        let c = rot * p.contact;
        let c_vel = rot * omega.cross(&p.contact);
        let (_, grad) = terrain.height_gradient(q[0] + c.x, q[1] + c.y);
        let dl = -h_dot + grad[0] * (qdot[0] + c_vel.x) + grad[1] * (qdot[1] + c_vel.y);
        let de = qdot[l.spin + j] - qdot[l.motor + j];
        d += 0.5
            * (p.upper_damping * du * du
                + p.lower_damping * dl * dl
                + model.motor_damping * de * de);
    }
    d
}

/// `T`, `U` and `D` of a state.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Energy {
    /// Kinetic energy `T` [J].
    pub kinetic: f64,
    /// Potential energy `U` [J].
    pub potential: f64,
    /// Rayleigh dissipation function `D` [W] (half the dissipated power).
    pub dissipation: f64,
}

/// `T`, `U` and `D` at `(q, v)` (sizes `nq`, `nv`) over `terrain` (a rigid robot needs flat
/// terrain).
pub fn energy(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    v: &[f64],
    terrain: &Terrain,
) -> Result<Energy> {
    check_terrain(model, terrain)?;
    let qdot = crate::dynamics::velocity(model, data, q, v)?;
    Ok(Energy {
        kinetic: kinetic_energy_full(model, q, qdot),
        potential: potential_energy(model, q, terrain),
        dissipation: dissipation_full(model, q, qdot, terrain),
    })
}

/// The power balance terms at `(q, v)` with torques `tau` (sizes `nq`, `nv`, `W`) in `world`.
pub fn power(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    v: &[f64],
    tau: &[f64],
    world: &World,
) -> Result<Power> {
    let e = energy(model, data, q, v, &world.terrain)?;
    check_vec("tau", tau, model.n_wheels)?;
    Ok(power_terms(model, data, q, v, tau, world, e.dissipation))
}

/// Power terms with the wheel outputs freshly evaluated (inputs unchecked).
pub(crate) fn power_terms(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    v: &[f64],
    tau: &[f64],
    world: &World,
    dissipation: f64,
) -> Power {
    evaluate_in(model, data, q, v, None, world);
    let vl = model.v_layout;
    let r = model.wheel_radius;
    let wh = &data.wheels;
    let mut p = Power {
        damping: 2.0 * dissipation,
        ..Default::default()
    };
    for j in 0..model.n_wheels {
        let spin = v[vl.spin + j];
        p.input += tau[j] * v[vl.motor + j];
        p.traction += wh.force_x[j] * (wh.rho_dot[j] - r * spin) + wh.force_y[j] * wh.eta_dot[j];
        p.rolling += wh.rolling_moment[j] * spin;
    }
    p.total = p.input + p.traction + p.rolling - p.damping;
    p
}
