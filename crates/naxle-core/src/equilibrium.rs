//! Static equilibrium (MODEL.md §9): `∂U/∂q = 0` for `z, φ, θ, h_j` by Newton's method.
//!
//! Both solvers use the structure of the Hessian of `U` over `u = (z, φ, θ, h_0 … h_{W−1})`: each
//! particle height `h_j` interacts only with the body coordinates and never with another particle,
//! so the Hessian is an *arrow* matrix: a dense 3×3 body block `A`, a 3×W coupling `B` and a
//! diagonal W×W block `D`. It is stored in O(W) memory (`Arrow`) and factored by the Schur
//! complement of `D` in O(W) time; nothing of size O(W²) is allocated.

use nalgebra::{Matrix3, Vector3};

use crate::error::{check_vec, NaxleError, Result};
use crate::kinematics::{BodyKinematics, MountKinematics};
use crate::model::Model;
use crate::terrain::{check_terrain, Terrain};

/// A symmetric arrow matrix of size `3 + W`:
/// `H = [[A, B], [Bᵀ, diag(D)]]` with `A` 3×3, `B` 3×W and `D` of size W.
#[derive(Clone, Debug)]
struct Arrow {
    /// The body block `A = ∂²U/∂(z, φ, θ)²` (row-major, symmetric).
    a: [[f64; 3]; 3],
    /// Column `j` of the coupling `B`: `∂²U/∂(z, φ, θ)∂h_j`.
    b: Vec<[f64; 3]>,
    /// The diagonal `D_j = ∂²U/∂h_j²`.
    d: Vec<f64>,
}

impl Arrow {
    /// A zero arrow matrix for `w` particles.
    fn zeros(w: usize) -> Arrow {
        Arrow {
            a: [[0.0; 3]; 3],
            b: vec![[0.0; 3]; w],
            d: vec![0.0; w],
        }
    }

    /// The Schur complement `S = A − B D⁻¹ Bᵀ` (3×3); `None` where some `D_j = 0`.
    fn schur(&self) -> Option<Matrix3<f64>> {
        let mut s = Matrix3::from_fn(|r, c| self.a[r][c]);
        for (bj, &dj) in self.b.iter().zip(&self.d) {
            if dj == 0.0 {
                return None;
            }
            for r in 0..3 {
                let f = bj[r] / dj;
                for c in 0..3 {
                    s[(r, c)] -= f * bj[c];
                }
            }
        }
        Some(s)
    }

    /// Solves `H s = g` into `step` by the Schur complement:
    /// `s_body = S⁻¹ (g_b − B D⁻¹ g_h)`, `s_h = D⁻¹ (g_h − Bᵀ s_body)`. `None` where `H` is
    /// singular (some `D_j = 0`, or `S` singular).
    fn solve(&self, g: &[f64], step: &mut [f64]) -> Option<()> {
        let s = self.schur()?;
        let mut rhs = Vector3::new(g[0], g[1], g[2]);
        for (j, (bj, &dj)) in self.b.iter().zip(&self.d).enumerate() {
            let f = g[3 + j] / dj;
            for r in 0..3 {
                rhs[r] -= bj[r] * f;
            }
        }
        let body = s.lu().solve(&rhs)?;
        step[..3].copy_from_slice(body.as_slice());
        for (j, (bj, &dj)) in self.b.iter().zip(&self.d).enumerate() {
            let coupling = bj[0] * body[0] + bj[1] * body[1] + bj[2] * body[2];
            step[3 + j] = (g[3 + j] - coupling) / dj;
        }
        Some(())
    }

    /// Whether `H` is positive definite: every `D_j > 0` and `S` positive definite (Sylvester's
    /// criterion on the block factorization `H = Lᵀ diag(S, D) L`).
    fn is_positive_definite(&self) -> bool {
        if !self.d.iter().all(|&dj| dj > 0.0) {
            return false;
        }
        match self.schur() {
            Some(s) => s.iter().all(|x| x.is_finite()) && s.cholesky().is_some(),
            None => false,
        }
    }
}

/// The largest `|x_k|`; NaN where some entry is NaN (so that a NaN never passes a tolerance).
fn amax(x: &[f64]) -> f64 {
    x.iter().fold(0.0, |m: f64, v| {
        if m.is_nan() || v.is_nan() {
            f64::NAN
        } else {
            m.max(v.abs())
        }
    })
}

/// Gradient and Hessian of `U` over `u = (z, φ, θ, h_0 … h_{W−1})` (motor joints relaxed).
fn gradient_hessian(model: &Model, u: &[f64], grad: &mut [f64], hess: &mut Arrow) {
    let g = model.gravity;
    let (z, phi, theta) = (u[0], u[1], u[2]);
    let (sf, cf) = phi.sin_cos();
    let (st, ct) = theta.sin_cos();
    grad.fill(0.0);
    hess.a = [[0.0; 3]; 3];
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
                hess.a[r][c] += ku * (dp[r] * dp[c] - du * second[r][c]);
            }
            hess.b[j][r] = -ku * dp[r];
        }
        hess.d[j] = ku + kl;
    }
}

/// A stationary point is a rest state only if it is a minimum of `U` (positive definite Hessian)
/// with the body upright (|roll|, |pitch| < π/2); Newton's method also finds saddles and
/// upside-down states of robots that cannot stand.
fn accept(u: &[f64], hess: &Arrow) -> Result<([f64; 3], Vec<f64>)> {
    let upright =
        u[1].abs() < std::f64::consts::FRAC_PI_2 && u[2].abs() < std::f64::consts::FRAC_PI_2;
    if !upright || !hess.is_positive_definite() {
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

/// Solves for the rest geometry `([z, φ, θ], h)` of a robot with springs (O(W) time and memory).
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
    let mut grad = vec![0.0; n];
    let mut hess = Arrow::zeros(w);
    let mut step = vec![0.0; n];
    let scale = model.body_mass * g.max(1e-300) + 1.0;
    for _ in 0..100 {
        gradient_hessian(model, &u, &mut grad, &mut hess);
        if amax(&grad) <= 1e-13 * scale {
            return accept(&u, &hess);
        }
        hess.solve(&grad, &mut step)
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
/// terrain under the contact points (MODEL.md v2 §3, §5). `grad[3 + j]` depends on `z, φ, θ` and
/// `h_j` only (not on the other heights): [`terrain_hessian`] relies on it.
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

/// Work vectors of [`terrain_hessian`] (each of size `3 + W`).
struct FdBuffers {
    x: Vec<f64>,
    gp: Vec<f64>,
    gm: Vec<f64>,
}

/// The arrow Hessian of `U` on the terrain at `u` by central differences of
/// [`terrain_gradient`], with 4 pairs of gradient evaluations (O(W) time) and per-coordinate steps
/// `e_k = 1e-7 (1 + |u_k|)`:
/// - each body coordinate `z, φ, θ` alone: its column gives `A` (then symmetrized) and, through
///   the rows `3 + j`, the coupling `B` (`∂²U/∂h_j∂b = ∂²U/∂b∂h_j`);
/// - all the heights at once, `h_j ± e_j`: as `grad[3 + j]` depends on `h_j` alone among the
///   heights, row `3 + j` of that difference is `D_j`, exactly as with `h_j` perturbed alone. The
///   body rows of that difference mix the couplings of every wheel, so they are not used: `B`
///   comes from the body columns only (the dense scheme averaged both estimates of `B`; either
///   is a central difference of the same smooth `U`, and Newton's method converges to the zero of
///   the exact gradient whichever is used).
fn terrain_hessian(
    model: &Model,
    terrain: &Terrain,
    pose: [f64; 3],
    u: &[f64],
    hess: &mut Arrow,
    buf: &mut FdBuffers,
) {
    let w = model.n_wheels;
    let FdBuffers { x, gp, gm } = buf;
    x.copy_from_slice(u);
    for c in 0..3 {
        let e = 1e-7 * (1.0 + u[c].abs());
        x[c] = u[c] + e;
        terrain_gradient(model, terrain, pose, x, gp);
        x[c] = u[c] - e;
        terrain_gradient(model, terrain, pose, x, gm);
        x[c] = u[c];
        for r in 0..3 {
            hess.a[r][c] = (gp[r] - gm[r]) / (2.0 * e);
        }
        for j in 0..w {
            hess.b[j][c] = (gp[3 + j] - gm[3 + j]) / (2.0 * e);
        }
    }
    // Symmetrize (U is smooth: its Hessian is symmetric).
    for r in 0..3 {
        for c in 0..r {
            let a = 0.5 * (hess.a[r][c] + hess.a[c][r]);
            hess.a[r][c] = a;
            hess.a[c][r] = a;
        }
    }
    for j in 0..w {
        x[3 + j] = u[3 + j] + 1e-7 * (1.0 + u[3 + j].abs());
    }
    terrain_gradient(model, terrain, pose, x, gp);
    for j in 0..w {
        x[3 + j] = u[3 + j] - 1e-7 * (1.0 + u[3 + j].abs());
    }
    terrain_gradient(model, terrain, pose, x, gm);
    for j in 0..w {
        let e = 1e-7 * (1.0 + u[3 + j].abs());
        hess.d[j] = (gp[3 + j] - gm[3 + j]) / (2.0 * e);
    }
}

/// The rest state of the suspension on a terrain by Newton's method, with the Hessian by central
/// differences of the analytic gradient (O(W) time and memory per iteration).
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
    let mut grad = vec![0.0; n];
    let mut hess = Arrow::zeros(w);
    let mut step = vec![0.0; n];
    let mut buf = FdBuffers {
        x: vec![0.0; n],
        gp: vec![0.0; n],
        gm: vec![0.0; n],
    };
    let scale = model.body_mass * model.gravity.max(1e-300) + 1.0;
    for _ in 0..100 {
        terrain_gradient(model, terrain, pose, &u, &mut grad);
        terrain_hessian(model, terrain, pose, &u, &mut hess, &mut buf);
        if amax(&grad) <= 1e-12 * scale {
            let (body, heights) = accept(&u, &hess)?;
            let mut q = vec![0.0; model.nq];
            q[0] = pose[0];
            q[1] = pose[1];
            q[2..5].copy_from_slice(&body);
            q[5] = pose[2];
            q[model.q_layout.height..].copy_from_slice(&heights);
            return Ok(q);
        }
        hess.solve(&grad, &mut step)
            .ok_or_else(|| NaxleError::Numerical {
                what: "static equilibrium on the terrain".into(),
                reason: "singular stiffness matrix".into(),
            })?;
        if !step.iter().all(|s| s.is_finite()) {
            break;
        }
        // Damp very large steps (a terrain much rougher than the suspension's travel).
        let largest = amax(&step);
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

/// The dense implementation that the structured one replaced (a (3+W)×(3+W) Hessian, LU and
/// Cholesky: O(W³) time, O(W²) memory), kept as the oracle of the tests below.
#[cfg(test)]
mod dense_reference {
    use nalgebra::{DMatrix, DVector};

    use super::terrain_gradient;
    use crate::error::{NaxleError, Result};
    use crate::kinematics::{BodyKinematics, MountKinematics};
    use crate::model::Model;
    use crate::terrain::Terrain;

    /// The dense Hessian by central differences of every coordinate (the old `fill_hessian`).
    pub(super) fn fill_hessian(
        model: &Model,
        terrain: &Terrain,
        pose: [f64; 3],
        u: &[f64],
        hess: &mut DMatrix<f64>,
        gp: &mut [f64],
        gm: &mut [f64],
    ) {
        let n = 3 + model.n_wheels;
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
    }

    /// Gradient and Hessian of `U` over `u = (z, φ, θ, h_0 … h_{W−1})` (motor joints relaxed).
    pub(super) fn gradient_hessian(
        model: &Model,
        u: &[f64],
        grad: &mut DVector<f64>,
        hess: &mut DMatrix<f64>,
    ) {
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
    pub(super) fn accept(u: &[f64], hess: &DMatrix<f64>) -> Result<([f64; 3], Vec<f64>)> {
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
    pub(super) fn static_geometry(model: &Model) -> Result<([f64; 3], Vec<f64>)> {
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

    /// The rest state of the suspension on a terrain by Newton's method, with the Hessian by central
    /// differences of the analytic gradient.
    pub(super) fn terrain_rest(
        model: &Model,
        terrain: &Terrain,
        pose: [f64; 3],
    ) -> Result<Vec<f64>> {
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
        for _ in 0..100 {
            terrain_gradient(model, terrain, pose, &u, grad.as_mut_slice());
            fill_hessian(model, terrain, pose, &u, &mut hess, &mut gp, &mut gm);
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
}

#[cfg(test)]
mod tests {
    use nalgebra::{DMatrix, DVector};

    use super::*;
    use crate::config::{PerWheel, RobotConfig, TractionPoint};
    use crate::terrain::TerrainConfig;

    /// A deterministic value in `[-1, 1)` for wheel `j` (no RNG needed).
    fn wiggle(j: usize, k: f64) -> f64 {
        ((j as f64 + 1.0) * k).sin()
    }

    /// `cfg` with free spring lengths: the installed design of MODEL.md §9 perturbed by up to
    /// `mm` millimetres per wheel, so that the robot rests tilted.
    fn free_lengths(mut cfg: RobotConfig, mm: f64) -> RobotConfig {
        let w = 2 * cfg.axles.len();
        let g = cfg.gravity;
        let f_u = crate::model::static_upper_forces(&cfg.axles, cfg.body.mass * g);
        let m_l: Vec<f64> = (0..w)
            .map(|j| cfg.particle.as_ref().unwrap().mass.get(j))
            .collect();
        for (lower, stage) in [(false, &mut cfg.upper), (true, &mut cfg.lower)] {
            let s = stage.as_mut().unwrap();
            let installed = s.installed_length.take().unwrap();
            let k = if lower { 1.7 } else { 0.9 };
            s.free_length = Some(PerWheel::List(
                (0..w)
                    .map(|j| {
                        let force = if lower { f_u[j] + m_l[j] * g } else { f_u[j] };
                        installed.get(j) + force / s.stiffness.get(j) + 1e-3 * mm * wiggle(j, k)
                    })
                    .collect(),
            ));
        }
        cfg
    }

    fn per_wheel(w: usize, lo: f64, hi: f64, k: f64) -> PerWheel {
        PerWheel::List(
            (0..w)
                .map(|j| lo + (hi - lo) * 0.5 * (1.0 + wiggle(j, k)))
                .collect(),
        )
    }

    /// The test robots: presets, the paper's robot tilted, robots with unequal axles, per-wheel
    /// stiffnesses and masses, 2 and 12 axles.
    fn robots() -> Vec<(String, Model)> {
        let mut out: Vec<(String, RobotConfig)> = Vec::new();
        for name in ["paper", "six_wheel", "paper_stiff"] {
            out.push((name.into(), RobotConfig::preset(name).unwrap()));
        }
        out.push((
            "paper tilted".into(),
            free_lengths(RobotConfig::preset("paper").unwrap(), 4.0),
        ));
        let mut two = RobotConfig::preset("paper").unwrap();
        two.axles = vec![0.31, -0.17];
        two.mount_z = 0.02;
        two.traction_point = TractionPoint::Mount;
        two.particle.as_mut().unwrap().mass = per_wheel(4, 0.02, 0.08, 1.3);
        two.upper.as_mut().unwrap().stiffness = per_wheel(4, 150.0, 230.0, 0.7);
        two.lower.as_mut().unwrap().stiffness = per_wheel(4, 160.0, 260.0, 2.1);
        out.push(("2 axles unequal".into(), free_lengths(two, 3.0)));
        let mut twelve = RobotConfig::preset("paper_stiff").unwrap();
        twelve.axles = (0..12)
            .map(|i| 0.9 - 0.16 * i as f64 + 0.02 * wiggle(i, 2.3))
            .collect();
        twelve.body.mass = 60.0;
        twelve.mount_z = -0.015;
        twelve.upper.as_mut().unwrap().stiffness = per_wheel(24, 2500.0, 5000.0, 0.45);
        twelve.lower.as_mut().unwrap().stiffness = per_wheel(24, 12000.0, 25000.0, 1.9);
        twelve.particle.as_mut().unwrap().mass = per_wheel(24, 0.03, 0.06, 0.8);
        out.push(("12 axles unequal".into(), free_lengths(twelve.clone(), 2.0)));
        out.push(("12 axles installed".into(), twelve));
        out.into_iter()
            .map(|(name, cfg)| {
                let model = Model::new(&cfg).unwrap_or_else(|e| panic!("{name}: {e}"));
                (name, model)
            })
            .collect()
    }

    fn terrains() -> Vec<(&'static str, Terrain)> {
        let one = |c: TerrainConfig| Terrain::new(&[c], None).unwrap();
        let waves = TerrainConfig::Waves {
            amplitude: 0.008,
            wavelength: 0.7,
            direction_deg: 20.0,
            phase: 0.3,
        };
        let ridge = TerrainConfig::Ridge {
            position: 0.2,
            width: 0.5,
            height: 0.02,
            direction_deg: 5.0,
        };
        let bump = TerrainConfig::Bump {
            center: [0.15, -0.1],
            radius: 0.4,
            height: 0.015,
        };
        vec![
            ("waves", one(waves.clone())),
            ("ridge", one(ridge.clone())),
            ("bump", one(bump.clone())),
            ("all", Terrain::new(&[waves, ridge, bump], None).unwrap()),
        ]
    }

    fn assert_close(what: &str, got: &[f64], want: &[f64], rel: f64, abs: f64) {
        assert_eq!(got.len(), want.len(), "{what}: length");
        for (i, (g, w)) in got.iter().zip(want).enumerate() {
            assert!(
                (g - w).abs() <= rel * g.abs().max(w.abs()) + abs,
                "{what}[{i}]: got {g:e}, want {w:e} (diff {:e})",
                g - w
            );
        }
    }

    /// The structured gradient and Hessian equal the dense ones entry by entry, away from rest.
    #[test]
    fn flat_hessian_is_the_dense_one() {
        for (name, model) in robots() {
            let w = model.n_wheels;
            let n = 3 + w;
            let mut u = vec![model.held_body[0] + 0.01, 0.05, -0.07];
            u.extend((0..w).map(|j| model.held_heights[j] + 0.003 * wiggle(j, 0.6)));
            let (mut grad, mut hess) = (vec![0.0; n], Arrow::zeros(w));
            gradient_hessian(&model, &u, &mut grad, &mut hess);
            let (mut dg, mut dh) = (DVector::zeros(n), DMatrix::zeros(n, n));
            dense_reference::gradient_hessian(&model, &u, &mut dg, &mut dh);
            assert_eq!(grad.as_slice(), dg.as_slice(), "{name}: gradient");
            for r in 0..3 {
                for c in 0..3 {
                    assert_eq!(hess.a[r][c], dh[(r, c)], "{name}: A[{r}][{c}]");
                }
            }
            for j in 0..w {
                assert_eq!(hess.d[j], dh[(3 + j, 3 + j)], "{name}: D[{j}]");
                for r in 0..3 {
                    assert_eq!(hess.b[j][r], dh[(r, 3 + j)], "{name}: B[{r}][{j}]");
                    assert_eq!(hess.b[j][r], dh[(3 + j, r)], "{name}: Bᵀ[{j}][{r}]");
                }
                for k in 0..w {
                    if k != j {
                        assert_eq!(dh[(3 + j, 3 + k)], 0.0, "{name}: not an arrow");
                    }
                }
            }
        }
    }

    /// `Model::new` (structured Newton) gives the dense solver's rest geometry.
    #[test]
    fn flat_rest_geometry_matches_the_dense_solver() {
        for (name, model) in robots() {
            let (body, heights) = dense_reference::static_geometry(&model).unwrap();
            assert_close(
                &format!("{name}: body"),
                &model.held_body,
                &body,
                1e-12,
                1e-15,
            );
            assert_close(
                &format!("{name}: heights"),
                &model.held_heights,
                &heights,
                1e-12,
                1e-15,
            );
            let again = static_geometry(&model).unwrap();
            assert_eq!(again.0, model.held_body, "{name}");
        }
        // The tilted robots are tilted: the comparison is not only of level start states.
        let tilted = robots()
            .into_iter()
            .filter(|(_, m)| m.held_body[1].abs() > 1e-4 && m.held_body[2].abs() > 1e-4)
            .count();
        assert!(tilted >= 2, "{tilted}");
    }

    /// The structured finite-difference Hessian on a terrain equals the dense one: `A` and `D`
    /// bit for bit (the same differences), `B` to the finite-difference error (the dense one
    /// averaged it with the heights' columns).
    #[test]
    fn terrain_hessian_matches_the_dense_one() {
        let pose = [0.1, -0.05, 0.4];
        for (name, model) in robots() {
            for (tname, terrain) in terrains() {
                let w = model.n_wheels;
                let n = 3 + w;
                let mut u = vec![model.held_body[0] + 0.004, 0.03, -0.02];
                u.extend((0..w).map(|j| model.held_heights[j] + 0.002 * wiggle(j, 1.1)));
                let mut hess = Arrow::zeros(w);
                let mut buf = FdBuffers {
                    x: vec![0.0; n],
                    gp: vec![0.0; n],
                    gm: vec![0.0; n],
                };
                terrain_hessian(&model, &terrain, pose, &u, &mut hess, &mut buf);
                let mut dh = DMatrix::zeros(n, n);
                let (mut gp, mut gm) = (vec![0.0; n], vec![0.0; n]);
                dense_reference::fill_hessian(
                    &model, &terrain, pose, &u, &mut dh, &mut gp, &mut gm,
                );
                let what = format!("{name} on {tname}");
                for r in 0..3 {
                    for c in 0..3 {
                        assert_eq!(hess.a[r][c], dh[(r, c)], "{what}: A[{r}][{c}]");
                    }
                }
                let bscale = (0..w)
                    .flat_map(|j| hess.b[j])
                    .fold(0.0_f64, |m, x| m.max(x.abs()));
                for j in 0..w {
                    assert_eq!(hess.d[j], dh[(3 + j, 3 + j)], "{what}: D[{j}]");
                    for r in 0..3 {
                        let (got, want) = (hess.b[j][r], dh[(r, 3 + j)]);
                        assert!(
                            (got - want).abs() <= 1e-6 * bscale,
                            "{what}: B[{r}][{j}] = {got:e}, dense {want:e}"
                        );
                    }
                    for k in 0..w {
                        if k != j {
                            assert!(
                                dh[(3 + j, 3 + k)].abs() <= 1e-6 * hess.d[j],
                                "{what}: not an arrow at ({j}, {k}): {:e}",
                                dh[(3 + j, 3 + k)]
                            );
                        }
                    }
                }
            }
        }
    }

    /// The structured terrain rest state matches the dense solver's to the Newton tolerance.
    #[test]
    fn terrain_rest_matches_the_dense_solver() {
        let poses = [[0.0, 0.0, 0.0], [0.25, -0.1, 0.7], [-0.4, 0.3, -2.0]];
        let mut compared = 0;
        for (name, model) in robots() {
            for (tname, terrain) in terrains() {
                for pose in poses {
                    let what = format!("{name} on {tname} at {pose:?}");
                    let got = equilibrium(&model, &terrain, pose[0], pose[1], pose[2]);
                    let want = dense_reference::terrain_rest(&model, &terrain, pose);
                    match (got, want) {
                        (Ok(got), Ok(want)) => {
                            assert_close(&what, &got, &want, 1e-11, 1e-13);
                            compared += 1;
                        }
                        (Err(a), Err(b)) => assert_eq!(a.to_string(), b.to_string(), "{what}"),
                        (a, b) => panic!("{what}: structured {a:?}, dense {b:?}"),
                    }
                }
            }
        }
        assert_eq!(compared, 7 * 4 * 3);
    }

    /// Terrains far rougher than the suspension's travel: the structured solver fails exactly
    /// like the dense one (Newton's method does not converge; it converges to a saddle).
    #[test]
    fn rough_terrain_fails_like_the_dense_solver() {
        let model = Model::preset("paper").unwrap();
        let cases = [
            (
                0.5,
                0.5,
                "static equilibrium on the terrain",
                "did not converge",
            ),
            (
                0.1,
                0.25,
                "static equilibrium",
                "no stable upright rest state",
            ),
        ];
        for (amplitude, wavelength, what_want, reason_want) in cases {
            let terrain = Terrain::new(
                &[TerrainConfig::Waves {
                    amplitude,
                    wavelength,
                    direction_deg: 30.0,
                    phase: 0.0,
                }],
                None,
            )
            .unwrap();
            let pose = [0.1, 0.0, 0.3];
            let got = equilibrium(&model, &terrain, pose[0], pose[1], pose[2]).unwrap_err();
            let want = dense_reference::terrain_rest(&model, &terrain, pose).unwrap_err();
            assert_eq!(got.to_string(), want.to_string());
            match got {
                NaxleError::Numerical { what, reason } => {
                    assert_eq!(what, what_want);
                    assert!(reason.contains(reason_want), "{reason}");
                }
                e => panic!("{e:?}"),
            }
        }
    }

    /// A robot whose springs cannot carry it (the centre of mass ahead of both axles, soft
    /// springs) is refused by `Model::new` with the dense solver's error.
    #[test]
    fn a_robot_that_cannot_stand_gives_the_numerical_error() {
        let mut c = RobotConfig::preset("paper").unwrap();
        c.axles = vec![-0.05, -0.4];
        for stage in [&mut c.upper, &mut c.lower] {
            let s = stage.as_mut().unwrap();
            s.installed_length = None;
            s.free_length = Some(PerWheel::Scalar(0.05));
            s.stiffness = PerWheel::Scalar(20.0);
        }
        let err = Model::new(&c).unwrap_err();
        let (what, reason) = match &err {
            NaxleError::Numerical { what, reason } => (what.clone(), reason.clone()),
            e => panic!("{e:?}"),
        };
        assert_eq!(what, "static equilibrium");
        // The dense solver on the same model (built stiff, then softened: static_geometry reads
        // only the mounts, masses, stiffnesses and free lengths).
        let mut stiff = c.clone();
        for stage in [&mut stiff.upper, &mut stiff.lower] {
            stage.as_mut().unwrap().stiffness = PerWheel::Scalar(5000.0);
        }
        let mut model = Model::new(&stiff).unwrap();
        for p in &mut model.wheels {
            p.upper_stiffness = 20.0;
            p.lower_stiffness = 20.0;
        }
        let structured = static_geometry(&model).unwrap_err();
        assert_eq!(structured.to_string(), err.to_string());
        // Newton's method wanders (the pitch winds through several turns before it stops at a
        // saddle), so the rounding of the two factorizations shows in the last digits of the
        // angles: compare the error without them.
        let dense = dense_reference::static_geometry(&model).unwrap_err();
        let strip = |e: &NaxleError| match e {
            NaxleError::Numerical { what, reason } => (
                what.clone(),
                reason.split(" (found").next().unwrap_or("").to_string(),
                reason.split("rad); ").nth(1).unwrap_or("").to_string(),
            ),
            e => panic!("{e:?}"),
        };
        assert_eq!(strip(&structured), strip(&dense));
        assert!(
            reason.starts_with("no stable upright rest state")
                && reason.ends_with("are the springs able to carry the robot?"),
            "{reason}"
        );
    }

    /// Schur-complement solve and positive-definiteness test against dense LU and Cholesky on
    /// random arrow matrices, definite and indefinite.
    #[test]
    fn arrow_solve_and_definiteness_match_dense_algebra() {
        let mut seed = 0x2545_F491_4F6C_DD1D_u64;
        let mut rand = move || {
            seed ^= seed >> 12;
            seed ^= seed << 25;
            seed ^= seed >> 27;
            (seed.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64 * 2.0
                - 1.0
        };
        let mut definite = 0;
        let mut indefinite = 0;
        for case in 0..200 {
            let w = 1 + case % 9;
            let n = 3 + w;
            let mut m = Arrow::zeros(w);
            for r in 0..3 {
                for c in 0..=r {
                    let x = rand();
                    m.a[r][c] = x;
                    m.a[c][r] = x;
                }
                m.a[r][r] += 2.0 + 2.0 * rand();
            }
            for j in 0..w {
                m.b[j] = [0.5 * rand(), 0.5 * rand(), 0.5 * rand()];
                m.d[j] = if case % 7 == 3 && j == 0 {
                    -0.5
                } else {
                    1.0 + 0.9 * rand()
                };
            }
            let mut dense = DMatrix::zeros(n, n);
            for r in 0..3 {
                for c in 0..3 {
                    dense[(r, c)] = m.a[r][c];
                }
            }
            for j in 0..w {
                dense[(3 + j, 3 + j)] = m.d[j];
                for r in 0..3 {
                    dense[(r, 3 + j)] = m.b[j][r];
                    dense[(3 + j, r)] = m.b[j][r];
                }
            }
            let pd = dense.clone().cholesky().is_some();
            assert_eq!(m.is_positive_definite(), pd, "case {case}");
            if pd {
                definite += 1;
            } else {
                indefinite += 1;
            }
            let g: Vec<f64> = (0..n).map(|_| rand()).collect();
            let want = dense.lu().solve(&DVector::from_vec(g.clone())).unwrap();
            let mut got = vec![0.0; n];
            m.solve(&g, &mut got).unwrap();
            assert_close(&format!("case {case}"), &got, want.as_slice(), 1e-9, 1e-12);
        }
        assert!(definite > 20 && indefinite > 20, "{definite} {indefinite}");
        // A zero diagonal entry is reported as singular, not divided by.
        let mut m = Arrow::zeros(2);
        m.a = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        m.d = [1.0, 0.0].to_vec();
        assert!(m.solve(&[1.0; 5], &mut [0.0; 5]).is_none());
        assert!(!m.is_positive_definite());
    }
}
