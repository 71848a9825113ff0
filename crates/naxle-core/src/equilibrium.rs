//! Static equilibrium (MODEL.md §9): `∂U/∂q = 0` for `z, φ, θ, h_j` by Newton's method.

use nalgebra::{DMatrix, DVector};

use crate::error::{check_vec, NaxleError, Result};
use crate::kinematics::{BodyKinematics, MountKinematics};
use crate::model::Model;
use crate::terrain::{check_terrain, Terrain};

/// Gradient and Hessian of `U` over `u = (z, φ, θ, h_0 … h_{W−1})` (motor joints relaxed).
fn gradient_hessian(model: &Model, u: &[f64], grad: &mut DVector<f64>, hess: &mut DMatrix<f64>) {
    let g = model.gravity;
    let (z, phi, theta) = (u[0], u[1], u[2]);
    let (sf, cf) = phi.sin_cos();
    let (st, ct) = theta.sin_cos();
    grad.fill(0.0);
    hess.fill(0.0);
    grad[0] = model.body_mass * g;
    for (j, p) in model.wheels.iter().enumerate() {
        let a = p.mount;
        let pz = -st * a.x + ct * sf * a.y + ct * cf * a.z;
        let d_phi = ct * cf * a.y - ct * sf * a.z;
        let d_theta = -ct * a.x - st * sf * a.y - st * cf * a.z;
        let d_phiphi = -ct * sf * a.y - ct * cf * a.z;
        let d_thth = st * a.x - ct * sf * a.y - ct * cf * a.z;
        let d_phith = -st * cf * a.y + st * sf * a.z;
        let h = u[3 + j];
        let (ku, kl) = (p.upper_stiffness, p.lower_stiffness);
        let du = p.upper_free_length - (z + pz - h);
        let dl = p.lower_free_length - (h - model.wheel_radius);
        grad[0] -= ku * du;
        grad[1] -= ku * du * d_phi;
        grad[2] -= ku * du * d_theta;
        grad[3 + j] = p.particle_mass * g + ku * du - kl * dl;
        let dp = [1.0, d_phi, d_theta];
        let second = [
            [0.0, 0.0, 0.0],
            [0.0, d_phiphi, d_phith],
            [0.0, d_phith, d_thth],
        ];
        for r in 0..3 {
            for c in 0..3 {
                hess[(r, c)] += ku * (dp[r] * dp[c] - du * second[r][c]);
            }
            hess[(r, 3 + j)] = -ku * dp[r];
            hess[(3 + j, r)] = -ku * dp[r];
        }
        hess[(3 + j, 3 + j)] = ku + kl;
    }
}

/// A stationary point is a rest state only if it is a minimum of `U` (positive definite Hessian)
/// with the body upright (|roll|, |pitch| < π/2); Newton's method also finds saddles and
/// upside-down states of robots that cannot stand.
fn accept(u: &[f64], hess: &DMatrix<f64>) -> Result<([f64; 3], Vec<f64>)> {
    let upright =
        u[1].abs() < std::f64::consts::FRAC_PI_2 && u[2].abs() < std::f64::consts::FRAC_PI_2;
    if !upright || hess.clone().cholesky().is_none() {
        return Err(NaxleError::Numerical {
            what: "static equilibrium".into(),
            reason: format!(
                "no stable upright rest state (found roll = {:.4} rad, pitch = {:.4} rad); are the springs able to carry the robot?",
                u[1], u[2]
            ),
        });
    }
    Ok(([u[0], u[1], u[2]], u[3..].to_vec()))
}

/// Solves for the rest geometry `([z, φ, θ], h)` of a robot with springs.
pub(crate) fn static_geometry(model: &Model) -> Result<([f64; 3], Vec<f64>)> {
    let w = model.n_wheels;
    let g = model.gravity;
    let mut u = vec![0.0; 3 + w];
    // Start from the level state with every spring carrying its static force: exact for
    // installed lengths.
    let mut z_sum = 0.0;
    for (j, p) in model.wheels.iter().enumerate() {
        let f_u = p.static_upper_force;
        let f_l = f_u + p.particle_mass * g;
        let h = model.wheel_radius + p.lower_free_length - f_l / p.lower_stiffness;
        u[3 + j] = h;
        z_sum += h + p.upper_free_length - f_u / p.upper_stiffness - model.mount_z;
    }
    u[0] = z_sum / w as f64;
    let n = 3 + w;
    let mut grad = DVector::zeros(n);
    let mut hess = DMatrix::zeros(n, n);
    let scale = model.body_mass * g.max(1e-300) + 1.0;
    for _ in 0..100 {
        gradient_hessian(model, &u, &mut grad, &mut hess);
        if grad.amax() <= 1e-13 * scale {
            return accept(&u, &hess);
        }
        let step = hess
            .clone()
            .lu()
            .solve(&grad)
            .ok_or_else(|| NaxleError::Numerical {
                what: "static equilibrium".into(),
                reason: "singular stiffness matrix".into(),
            })?;
        let mut largest: f64 = 0.0;
        for k in 0..n {
            u[k] -= step[k];
            largest = largest.max(step[k].abs());
        }
        if !largest.is_finite() {
            break;
        }
        if largest < 1e-15 {
            gradient_hessian(model, &u, &mut grad, &mut hess);
            return accept(&u, &hess);
        }
    }
    Err(NaxleError::Numerical {
        what: "static equilibrium".into(),
        reason: "Newton's method did not converge in 100 iterations (are the springs able to carry the robot?)".into(),
    })
}

/// Gradient of `U` over `u = (z, φ, θ, h_0 … h_{W−1})` at ground position `(x, y)` and heading
/// `yaw` on `terrain` (motor joints relaxed): the lower stages and the wheels' weight follow the
/// terrain under the contact points (MODEL.md v2 §3, §5).
fn terrain_gradient(model: &Model, terrain: &Terrain, pose: [f64; 3], u: &[f64], grad: &mut [f64]) {
    let g = model.gravity;
    let w = model.n_wheels;
    let mut q = [0.0; 6];
    q[0] = pose[0];
    q[1] = pose[1];
    q[2] = u[0];
    q[3] = u[1];
    q[4] = u[2];
    q[5] = pose[2];
    let bk = BodyKinematics::new(&q, [0.0; 6]);
    grad[..3 + w].fill(0.0);
    grad[0] = model.body_mass * g;
    for (j, p) in model.wheels.iter().enumerate() {
        let mk = MountKinematics::new(&q, &bk, &p.mount);
        let ck = MountKinematics::new(&q, &bk, &p.contact);
        let (f, fg) = terrain.height_gradient(q[0] + ck.offset.x, q[1] + ck.offset.y);
        let h = u[3 + j];
        let ku_du = p.upper_stiffness * (p.upper_free_length - (mk.height - h));
        let kl_dl = p.lower_stiffness * (p.lower_free_length - (h - model.wheel_radius - f));
        let lift = kl_dl + model.wheel_mass * g;
        grad[0] -= ku_du;
        for k in 0..2 {
            let dc = fg[0] * ck.jac_angular[0][k] + fg[1] * ck.jac_angular[1][k];
            grad[1 + k] += -ku_du * mk.height_grad[k] + lift * dc;
        }
        grad[3 + j] = p.particle_mass * g + ku_du - kl_dl;
    }
}

/// The rest state of the suspension on a terrain by Newton's method, with the Hessian by central
/// differences of the analytic gradient.
fn terrain_rest(model: &Model, terrain: &Terrain, pose: [f64; 3]) -> Result<Vec<f64>> {
    let w = model.n_wheels;
    let n = 3 + w;
    // Start from the level rest state lifted by the terrain under each contact point.
    let level = {
        let mut q = vec![0.0; model.nq];
        q[0] = pose[0];
        q[1] = pose[1];
        q[2] = model.held_body[0];
        q[5] = pose[2];
        q
    };
    let bk = BodyKinematics::new(&level, [0.0; 6]);
    let mut u = vec![0.0; n];
    let mut lift = 0.0;
    for (j, p) in model.wheels.iter().enumerate() {
        let ck = MountKinematics::new(&level, &bk, &p.contact);
        let f = terrain.height(pose[0] + ck.offset.x, pose[1] + ck.offset.y);
        u[3 + j] = model.held_heights[j] + f;
        lift += f / w as f64;
    }
    u[0] = model.held_body[0] + lift;
    let mut grad = DVector::zeros(n);
    let mut hess = DMatrix::zeros(n, n);
    let mut gp = vec![0.0; n];
    let mut gm = vec![0.0; n];
    let scale = model.body_mass * model.gravity.max(1e-300) + 1.0;
    let fill_hessian = |u: &[f64], hess: &mut DMatrix<f64>, gp: &mut [f64], gm: &mut [f64]| {
        let mut x = u.to_vec();
        for c in 0..n {
            let e = 1e-7 * (1.0 + u[c].abs());
            x[c] = u[c] + e;
            terrain_gradient(model, terrain, pose, &x, gp);
            x[c] = u[c] - e;
            terrain_gradient(model, terrain, pose, &x, gm);
            x[c] = u[c];
            for r in 0..n {
                hess[(r, c)] = (gp[r] - gm[r]) / (2.0 * e);
            }
        }
        // Symmetrize (U is smooth: its Hessian is symmetric).
        for r in 0..n {
            for c in 0..r {
                let a = 0.5 * (hess[(r, c)] + hess[(c, r)]);
                hess[(r, c)] = a;
                hess[(c, r)] = a;
            }
        }
    };
    for _ in 0..100 {
        terrain_gradient(model, terrain, pose, &u, grad.as_mut_slice());
        fill_hessian(&u, &mut hess, &mut gp, &mut gm);
        if grad.amax() <= 1e-12 * scale {
            let (body, heights) = accept(&u, &hess)?;
            let mut q = vec![0.0; model.nq];
            q[0] = pose[0];
            q[1] = pose[1];
            q[2..5].copy_from_slice(&body);
            q[5] = pose[2];
            q[model.q_layout.height..].copy_from_slice(&heights);
            return Ok(q);
        }
        let step = hess
            .clone()
            .lu()
            .solve(&grad)
            .ok_or_else(|| NaxleError::Numerical {
                what: "static equilibrium on the terrain".into(),
                reason: "singular stiffness matrix".into(),
            })?;
        if !step.iter().all(|s| s.is_finite()) {
            break;
        }
        // Damp very large steps (a terrain much rougher than the suspension's travel).
        let largest = step.amax();
        let factor = if largest > 0.05 { 0.05 / largest } else { 1.0 };
        for k in 0..n {
            u[k] -= factor * step[k];
        }
    }
    Err(NaxleError::Numerical {
        what: "static equilibrium on the terrain".into(),
        reason: format!(
            "Newton's method did not converge in 100 iterations at (x, y, yaw) = ({}, {}, {}): is the terrain there too rough for the suspension?",
            pose[0], pose[1], pose[2]
        ),
    })
}

/// The static equilibrium at ground position `(x, y)` and heading `yaw` on `terrain` (MODEL.md
/// §9): the full `q` (size `nq`) with `z, φ, θ, h_j` at rest, `θm_j = θw_j = 0`, `η = ρ = 0`.
/// On flat ground with installed lengths this is the installed configuration; on a terrain it is
/// the rest state of the suspension at that pose (`x, y, yaw` are not solved for: on a slope
/// nothing holds the robot still). Use zero velocities with it. A rigid robot needs flat terrain.
pub fn equilibrium(model: &Model, terrain: &Terrain, x: f64, y: f64, yaw: f64) -> Result<Vec<f64>> {
    check_vec("equilibrium pose (x, y, yaw)", &[x, y, yaw], 3)?;
    check_terrain(model, terrain)?;
    if !terrain.is_flat() {
        return terrain_rest(model, terrain, [x, y, yaw]);
    }
    let mut q = vec![0.0; model.nq];
    q[0] = x;
    q[1] = y;
    q[2] = model.held_body[0];
    q[3] = model.held_body[1];
    q[4] = model.held_body[2];
    q[5] = yaw;
    q[model.q_layout.height..].copy_from_slice(&model.held_heights);
    Ok(q)
}
