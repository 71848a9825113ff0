//! Body and wheel kinematics (MODEL.md §1, §3, §4): rotation, angular velocity, mount
//! velocities, the constraint rows `gρ_j, gη_j` and the velocity-product accelerations.

use nalgebra::{Matrix3, Vector3};

use crate::dual::Real;
use crate::model::Model;

/// Kinematics of the body for one state: everything the wheels share. Generic over the scalar
/// ([`Real`]): `f64` for the right-hand side, a dual number for its Jacobian.
#[derive(Clone, Copy, Debug)]
pub(crate) struct BodyKinematics<T: Real = f64> {
    /// Body velocities `(x', y', z', φ', θ', ψ')` (zeros for the held rates of the rigid variant).
    pub(crate) vb: [T; 6],
    /// `cos ψ`, `sin ψ`.
    pub(crate) cos_yaw: T,
    /// `sin ψ`.
    pub(crate) sin_yaw: T,
    /// `sin φ, cos φ, sin θ, cos θ`.
    pub(crate) trig: [T; 4],
    /// Rotation body → world, `R = Rz(ψ) Ry(θ) Rx(φ)`.
    pub(crate) rot: Matrix3<T>,
    /// Map of Euler rates to body angular velocity, `ω_B = E Θ'`.
    pub(crate) e: Matrix3<T>,
    /// Body angular velocity in body axes `ω_B`.
    pub(crate) omega_body: Vector3<T>,
    /// World angular velocity `R ω_B`.
    pub(crate) omega_world: Vector3<T>,
    /// `Ė Θ'` (body axes): the velocity-product part of the angular acceleration.
    pub(crate) edot_rates: Vector3<T>,
    /// `R Ė Θ'`.
    pub(crate) alpha_world: Vector3<T>,
}

impl BodyKinematics<f64> {
    /// Computes the body kinematics from `q` (size `nq`) and the body velocities `vb`.
    #[inline(always)]
    pub(crate) fn new(q: &[f64], vb: [f64; 6]) -> BodyKinematics {
        BodyKinematics::from_angles([q[3], q[4], q[5]], vb)
    }
}

impl<T: Real> BodyKinematics<T> {
    /// Computes the body kinematics from the Euler angles `(φ, θ, ψ)` and the body velocities.
    #[inline(always)]
    pub(crate) fn from_angles([phi, theta, psi]: [T; 3], vb: [T; 6]) -> BodyKinematics<T> {
        let (sf, cf) = phi.sin_cos();
        let (st, ct) = theta.sin_cos();
        let (sp, cp) = psi.sin_cos();
        let rot = Matrix3::new(
            cp * ct,
            cp * st * sf - sp * cf,
            cp * st * cf + sp * sf,
            sp * ct,
            sp * st * sf + cp * cf,
            sp * st * cf - cp * sf,
            -st,
            ct * sf,
            ct * cf,
        );
        let (zero, one) = (T::zero(), T::one());
        let e = Matrix3::new(one, zero, -st, zero, cf, sf * ct, zero, -sf, cf * ct);
        let rates = Vector3::new(vb[3], vb[4], vb[5]);
        let omega_body = T::mat_vec(&e, &rates);
        let (fd, td, pd) = (vb[3], vb[4], vb[5]);
        let edot_rates = Vector3::new(
            -ct * td * pd,
            -sf * fd * td + (cf * ct * fd - sf * st * td) * pd,
            -cf * fd * td - (sf * ct * fd + cf * st * td) * pd,
        );
        BodyKinematics {
            vb,
            cos_yaw: cp,
            sin_yaw: sp,
            trig: [sf, cf, st, ct],
            rot,
            e,
            omega_body,
            omega_world: T::mat_vec(&rot, &omega_body),
            edot_rates,
            alpha_world: T::mat_vec(&rot, &edot_rates),
        }
    }
}

/// Kinematics of a body-fixed point of one wheel: its suspension mount `P_j`, or its contact
/// point `C_j` (MODEL.md v2 §3).
#[derive(Clone, Copy, Debug)]
pub(crate) struct MountKinematics<T: Real = f64> {
    /// World-frame offset `R a_j` of the mount from `G`.
    pub(crate) offset: Vector3<T>,
    /// Travel rate `ρ'_j` (MODEL.md §4).
    pub(crate) rho_dot: T,
    /// Lateral rate `η'_j`.
    pub(crate) eta_dot: T,
    /// Horizontal world velocity of the point `(x', y')`.
    pub(crate) velocity: [T; 2],
    /// World height of the mount `P_j.z`.
    pub(crate) height: T,
    /// Its rate `P_j.z'`.
    pub(crate) height_rate: T,
    /// `∂P_j.z/∂φ`, `∂P_j.z/∂θ`.
    pub(crate) height_grad: [T; 2],
    /// Horizontal world Jacobian of the mount w.r.t. the Euler rates: rows x, y; columns φ', θ', ψ'.
    pub(crate) jac_angular: [[T; 3]; 2],
    /// Horizontal world velocity-product acceleration of the mount.
    pub(crate) accel_vp: [T; 2],
}

impl MountKinematics<f64> {
    /// Kinematics of the mount at body-frame point `a`.
    #[inline(always)]
    pub(crate) fn new(q: &[f64], bk: &BodyKinematics, a: &Vector3<f64>) -> MountKinematics {
        MountKinematics::at(q[2], bk, a)
    }
}

impl<T: Real> MountKinematics<T> {
    /// Kinematics of the body-frame point `a`, the body's centre at height `z`.
    #[inline(always)]
    pub(crate) fn at(z: T, bk: &BodyKinematics<T>, a: &Vector3<f64>) -> MountKinematics<T> {
        let p = T::mat_vec_const(&bk.rot, a);
        let w = bk.omega_world;
        let wxp = w.cross(&p);
        let vx = bk.vb[0] + wxp.x;
        let vy = bk.vb[1] + wxp.y;
        let acc = w.cross(&wxp) + bk.alpha_world.cross(&p);
        let [sf, cf, st, ct] = bk.trig;
        // Columns `u_k × p` with the columns `u_k` of `R E` in closed form: `R e_x =
        // (cψ cθ, sψ cθ, −sθ)`, `Rz(ψ) e_y = (−sψ, cψ, 0)` and `e_z`.
        let (cp, sp) = (bk.cos_yaw, bk.sin_yaw);
        let (cpct, spct) = (bk.rot[(0, 0)], bk.rot[(1, 0)]);
        let jac = [
            [spct * p.z + st * p.y, cp * p.z, -p.y],
            [-st * p.x - cpct * p.z, sp * p.z, p.x],
        ];
        let dphi = ct * cf * a.y - ct * sf * a.z;
        let dtheta = -ct * a.x - st * sf * a.y - st * cf * a.z;
        MountKinematics {
            offset: p,
            rho_dot: bk.cos_yaw * vx + bk.sin_yaw * vy,
            eta_dot: -bk.sin_yaw * vx + bk.cos_yaw * vy,
            velocity: [vx, vy],
            height: z + p.z,
            height_rate: bk.vb[2] + dphi * bk.vb[3] + dtheta * bk.vb[4],
            height_grad: [dphi, dtheta],
            jac_angular: jac,
            accel_vp: [acc.x, acc.y],
        }
    }

    /// Constraint rows `(gρ, gη)`: `ρ' = gρ · vb`, `η' = gη · vb` over the 6 body velocities.
    #[inline(always)]
    pub(crate) fn constraint_rows(&self, bk: &BodyKinematics<T>) -> ([T; 6], [T; 6]) {
        let (c, s) = (bk.cos_yaw, bk.sin_yaw);
        let j = &self.jac_angular;
        let g_rho = [
            c,
            s,
            T::zero(),
            c * j[0][0] + s * j[1][0],
            c * j[0][1] + s * j[1][1],
            c * j[0][2] + s * j[1][2],
        ];
        let g_eta = [
            -s,
            c,
            T::zero(),
            -s * j[0][0] + c * j[1][0],
            -s * j[0][1] + c * j[1][1],
            -s * j[0][2] + c * j[1][2],
        ];
        (g_rho, g_eta)
    }

    /// `(ġρ · vb, ġη · vb)`: the rates of the constraint rows applied to the body velocities,
    /// i.e. `ρ''` and `η''` at zero body acceleration.
    #[inline]
    pub(crate) fn constraint_bias(&self, bk: &BodyKinematics<T>) -> (T, T) {
        let (c, s) = (bk.cos_yaw, bk.sin_yaw);
        let [ax, ay] = self.accel_vp;
        let yaw_rate = bk.vb[5];
        (
            c * ax + s * ay + yaw_rate * self.eta_dot,
            -s * ax + c * ay - yaw_rate * self.rho_dot,
        )
    }
}

/// Body velocities `(x', y', z', φ', θ', ψ')` from `v` (size `nv`).
#[inline]
pub(crate) fn body_velocities(model: &Model, v: &[f64]) -> [f64; 6] {
    if model.rigid {
        [v[0], v[1], 0.0, 0.0, 0.0, v[2]]
    } else {
        [v[0], v[1], v[2], v[3], v[4], v[5]]
    }
}
