//! Static equilibrium (MODEL.md §9): `∂U/∂q = 0` for `z, φ, θ, h_j` by Newton's method.

use nalgebra::{DMatrix, DVector};

use crate::error::{check_vec, NaxleError, Result};
use crate::model::Model;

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

/// The static equilibrium at ground position `(x, y)` and heading `yaw` (MODEL.md §9): the full
/// `q` (size `nq`) with `z, φ, θ, h_j` at rest, `θm_j = θw_j = 0`, `η = ρ = 0`. With installed
/// lengths this is the installed configuration. Use zero velocities with it.
pub fn equilibrium(model: &Model, x: f64, y: f64, yaw: f64) -> Result<Vec<f64>> {
    check_vec("equilibrium pose (x, y, yaw)", &[x, y, yaw], 3)?;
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
