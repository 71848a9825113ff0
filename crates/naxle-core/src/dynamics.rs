//! Forward dynamics: the reduced Euler–Lagrange equations (MODEL.md §7, the paper's Eqs. 23–31),
//! solved with the structure of `H̄`.
//!
//! With `q' = S(q) v`, the reduced mass matrix `H̄ = Sᵀ H S` is block-diagonal: a dense block
//! for the body velocities (`6 × 6`, or `3 × 3` for the rigid variant) and a diagonal for the
//! wheel spins (`I_wy`), motors (`J_r`) and particles (`m_L`). Every wheel couples to the body
//! only, so one evaluation costs `O(n)`: a loop over the wheels accumulates the body block
//! and its right-hand side, then a `6 × 6` Cholesky solve. The dense reference of
//! [`crate::dense`] assembles the full `H, A, S, c, …` and is used to test this path.

use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

use crate::energy::Power;
use crate::error::{check_vec, NaxleError, Result};
use crate::kinematics::{body_velocities, BodyKinematics, MountKinematics};
use crate::model::Model;
use crate::traction::{Contact, Surface};

/// Per-wheel outputs of the last evaluation, `W` values each.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct WheelOutputs {
    /// Normal load `N_j` [N] (MODEL.md §8.1).
    pub normal_load: Vec<f64>,
    /// Slip ratio `κ_j`.
    pub slip_ratio: Vec<f64>,
    /// Slip angle `α_j` [rad].
    pub slip_angle: Vec<f64>,
    /// Slip velocity `s_j = r θw'_j − ρ'_j` [m/s].
    pub slip_velocity: Vec<f64>,
    /// Longitudinal traction force `F_x,j` [N].
    pub force_x: Vec<f64>,
    /// Lateral traction force `F_y,j` [N].
    pub force_y: Vec<f64>,
    /// Rolling-resistance moment `M_j` [N·m].
    pub rolling_moment: Vec<f64>,
    /// Travel rate `ρ'_j` [m/s].
    pub rho_dot: Vec<f64>,
    /// Lateral rate `η'_j` [m/s].
    pub eta_dot: Vec<f64>,
    /// Upper spring compression `δ_u,j` [m].
    pub upper_compression: Vec<f64>,
    /// Lower spring compression `δ_l,j` [m].
    pub lower_compression: Vec<f64>,
}

impl WheelOutputs {
    fn new(w: usize) -> WheelOutputs {
        let z = || vec![0.0; w];
        WheelOutputs {
            normal_load: z(),
            slip_ratio: z(),
            slip_angle: z(),
            slip_velocity: z(),
            force_x: z(),
            force_y: z(),
            rolling_moment: z(),
            rho_dot: z(),
            eta_dot: z(),
            upper_compression: z(),
            lower_compression: z(),
        }
    }
}

/// Workspace of the algorithms: made once from a [`Model`], reused for every evaluation so that
/// nothing is allocated afterwards.
#[derive(Clone, Debug)]
pub struct Data {
    nq: usize,
    nv: usize,
    w: usize,
    /// Per-wheel outputs of the last evaluation.
    pub wheels: WheelOutputs,
    /// `v'` of the last forward dynamics (size `nv`).
    pub vdot: Vec<f64>,
    /// `q' = S v` of the last evaluation (size `nq`).
    pub qdot: Vec<f64>,
    /// The body block of `H̄` over the 6 body velocities (the rigid variant uses rows/columns
    /// `x, y, ψ`).
    pub body_mass_matrix: Matrix6<f64>,
    /// The body part of the reduced right-hand side `Sᵀ(Q − c − g − ∂D/∂q') − Sᵀ H S' v`.
    pub body_rhs: Vector6<f64>,
    /// The power terms of MODEL.md §10 of the last forward dynamics.
    pub power: Power,
}

impl Data {
    /// A workspace sized for `model`.
    pub fn new(model: &Model) -> Data {
        Data {
            nq: model.nq,
            nv: model.nv,
            w: model.n_wheels,
            wheels: WheelOutputs::new(model.n_wheels),
            vdot: vec![0.0; model.nv],
            qdot: vec![0.0; model.nq],
            body_mass_matrix: Matrix6::zeros(),
            body_rhs: Vector6::zeros(),
            power: Power::default(),
        }
    }

    fn check(&self, model: &Model) -> Result<()> {
        if self.nq != model.nq || self.nv != model.nv || self.w != model.n_wheels {
            return Err(NaxleError::DimensionMismatch {
                what: "Data (made for another model)".into(),
                expected: model.nq,
                found: self.nq,
            });
        }
        Ok(())
    }
}

/// Spring state of one wheel's suspension (MODEL.md §3): compressions, rates, and the stage forces
/// `f = K δ + C δ'` (compression positive).
#[derive(Clone, Copy, Debug)]
pub(crate) struct SpringState {
    pub upper_compression: f64,
    pub upper_rate: f64,
    pub lower_compression: f64,
    pub lower_rate: f64,
    pub upper_force: f64,
    pub lower_force: f64,
}

#[inline]
pub(crate) fn spring_state(
    model: &Model,
    j: usize,
    mount: &MountKinematics,
    h: f64,
    h_dot: f64,
) -> SpringState {
    let p = &model.wheels[j];
    let upper_compression = p.upper_free_length - (mount.height - h);
    let upper_rate = -(mount.height_rate - h_dot);
    let lower_compression = p.lower_free_length - (h - model.wheel_radius);
    let lower_rate = -h_dot;
    SpringState {
        upper_compression,
        upper_rate,
        lower_compression,
        lower_rate,
        upper_force: p.upper_stiffness * upper_compression + p.upper_damping * upper_rate,
        lower_force: p.lower_stiffness * lower_compression + p.lower_damping * lower_rate,
    }
}

/// Normal load of wheel `j` (MODEL.md §8.1; the static load for the rigid variant).
#[inline]
pub(crate) fn normal_load(model: &Model, j: usize, springs: &SpringState) -> f64 {
    if model.rigid {
        model.static_normal_load[j]
    } else {
        (springs.lower_force + model.wheel_mass * model.gravity).max(0.0)
    }
}

/// Particle height and rate of wheel `j` (held for the rigid variant).
#[inline]
pub(crate) fn particle(model: &Model, q: &[f64], v: &[f64], j: usize) -> (f64, f64) {
    let h = q[model.q_layout.height + j];
    match model.v_layout.height {
        Some(off) => (h, v[off + j]),
        None => (h, 0.0),
    }
}

/// Evaluates kinematics, contact and (if `tau` is given) the accelerations. Inputs unchecked.
/// Returns false if the body block could not be factorized (only for non-finite inputs).
pub(crate) fn evaluate(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    v: &[f64],
    tau: Option<&[f64]>,
    surface: Option<&Surface>,
) -> bool {
    let w = model.n_wheels;
    let ql = model.q_layout;
    let vl = model.v_layout;
    let vb = body_velocities(model, v);
    let bk = BodyKinematics::new(q, vb);
    let g = model.gravity;
    let r = model.wheel_radius;

    // Body block: translation, rotation (Eᵀ I E), wheel yaw inertia.
    let inertia = Matrix3::from_diagonal(&model.body_inertia);
    let rot_block = bk.e.transpose() * inertia * bk.e;
    let mut m = Matrix6::zeros();
    for k in 0..3 {
        m[(k, k)] = model.body_mass;
    }
    m.fixed_view_mut::<3, 3>(3, 3).copy_from(&rot_block);
    m[(5, 5)] += w as f64 * model.wheel_inertia_yaw;
    // Rotational velocity-product terms: Eᵀ (I Ė Θ' + ω × I ω).
    let iw = inertia * bk.omega_body;
    let rot_bias: Vector3<f64> =
        bk.e.transpose() * (inertia * bk.edot_rates + bk.omega_body.cross(&iw));
    let mut f = Vector6::new(
        0.0,
        0.0,
        -model.body_mass * g,
        -rot_bias.x,
        -rot_bias.y,
        -rot_bias.z,
    );
    let mut power = Power::default();

    for j in 0..w {
        let params = &model.wheels[j];
        let mk = MountKinematics::new(q, &bk, &params.mount);
        let (h, h_dot) = particle(model, q, v, j);
        let springs = spring_state(model, j, &mk, h, h_dot);
        let load = normal_load(model, j, &springs);
        let spin_rate = v[vl.spin + j];
        let contact = surface.map_or_else(Contact::default, |s| {
            s.contact(mk.rho_dot, mk.eta_dot, spin_rate, r, load)
        });

        let out = &mut data.wheels;
        out.normal_load[j] = load;
        out.slip_ratio[j] = contact.slip_ratio;
        out.slip_angle[j] = contact.slip_angle;
        out.slip_velocity[j] = r * spin_rate - mk.rho_dot;
        out.force_x[j] = contact.force_x;
        out.force_y[j] = contact.force_y;
        out.rolling_moment[j] = contact.rolling_moment;
        out.rho_dot[j] = mk.rho_dot;
        out.eta_dot[j] = mk.eta_dot;
        out.upper_compression[j] = springs.upper_compression;
        out.lower_compression[j] = springs.lower_compression;
        data.qdot[ql.eta + j] = mk.eta_dot;
        data.qdot[ql.rho + j] = mk.rho_dot;

        let Some(tau) = tau else { continue };
        let (g_rho, g_eta) = mk.constraint_rows(&bk);
        // Horizontal mass moving with the mount: particle and wheel.
        let m_h = params.particle_mass + model.wheel_mass;
        let [ax, ay] = mk.accel_vp;
        let jac = &mk.jac_angular;
        // Σ m_h J_hᵀ J_h with J_h = [I₂ 0 | jac].
        m[(0, 0)] += m_h;
        m[(1, 1)] += m_h;
        for k in 0..3 {
            m[(0, 3 + k)] += m_h * jac[0][k];
            m[(1, 3 + k)] += m_h * jac[1][k];
            m[(3 + k, 0)] += m_h * jac[0][k];
            m[(3 + k, 1)] += m_h * jac[1][k];
            for l in 0..3 {
                m[(3 + k, 3 + l)] += m_h * (jac[0][k] * jac[0][l] + jac[1][k] * jac[1][l]);
            }
        }
        // Generalized forces on the body: traction through the constraint rows, the upper
        // spring-damper through ∂P_z/∂q, minus the velocity-product terms: m_h J_hᵀ a_vp of the
        // horizontal masses, plus the wheel's ψ'(η' gρ − ρ' gη) from Sᵀ H S' v (MODEL.md §7).
        let gyro = model.wheel_mass * vb[5];
        for k in 0..6 {
            f[k] += contact.force_x * g_rho[k] + contact.force_y * g_eta[k]
                - gyro * (mk.eta_dot * g_rho[k] - mk.rho_dot * g_eta[k]);
        }
        f[0] -= m_h * ax;
        f[1] -= m_h * ay;
        for k in 0..3 {
            f[3 + k] -= m_h * (jac[0][k] * ax + jac[1][k] * ay);
        }
        f[2] += springs.upper_force;
        f[3] += springs.upper_force * mk.height_grad[0];
        f[4] += springs.upper_force * mk.height_grad[1];

        // Uncoupled coordinates: wheel spin, motor, particle.
        let e = q[ql.spin + j] - q[ql.motor + j];
        let e_dot = spin_rate - v[vl.motor + j];
        let joint = model.motor_stiffness * model.dead_zone(e) + model.motor_damping * e_dot;
        power.input += tau[j] * v[vl.motor + j];
        power.traction +=
            contact.force_x * (mk.rho_dot - r * spin_rate) + contact.force_y * mk.eta_dot;
        power.rolling += contact.rolling_moment * spin_rate;
        power.damping += params.upper_damping * springs.upper_rate * springs.upper_rate
            + params.lower_damping * springs.lower_rate * springs.lower_rate
            + model.motor_damping * e_dot * e_dot;
        data.vdot[vl.spin + j] =
            (-r * contact.force_x + contact.rolling_moment - joint) / model.wheel_inertia_spin;
        data.vdot[vl.motor + j] = (tau[j] + joint) / model.motor_inertia;
        if let Some(off) = vl.height {
            data.vdot[off + j] = (-params.particle_mass * g - springs.upper_force
                + springs.lower_force)
                / params.particle_mass;
        }
    }

    // q' = S v for the coordinates that are in v.
    data.qdot[..6].copy_from_slice(&vb);
    data.qdot[ql.spin..ql.spin + w].copy_from_slice(&v[vl.spin..vl.spin + w]);
    data.qdot[ql.motor..ql.motor + w].copy_from_slice(&v[vl.motor..vl.motor + w]);
    let heights = &mut data.qdot[ql.height..ql.height + w];
    match vl.height {
        Some(off) => heights.copy_from_slice(&v[off..off + w]),
        None => heights.fill(0.0),
    }
    let Some(_) = tau else { return true };
    power.total = power.input + power.traction + power.rolling - power.damping;
    data.power = power;

    data.body_mass_matrix = m;
    data.body_rhs = f;
    let solved = if model.rigid {
        let idx = [0usize, 1, 5];
        let m3 = std::array::from_fn(|a| std::array::from_fn(|b| m[(idx[a], idx[b])]));
        cholesky_solve::<3>(&m3, &[f[0], f[1], f[5]]).map(|a| data.vdot[..3].copy_from_slice(&a))
    } else {
        let m6 = std::array::from_fn(|a| std::array::from_fn(|b| m[(a, b)]));
        cholesky_solve::<6>(&m6, &f.into()).map(|a| data.vdot[..6].copy_from_slice(&a))
    };
    if solved.is_none() {
        data.vdot[..vl.body].fill(f64::NAN);
    }
    solved.is_some()
}

/// Solves `M x = f` for a small symmetric positive-definite `M` (the body block of `H̄`) by the
/// square-root-free Cholesky factorization `M = L D Lᵀ` (unit lower `L`), reading the lower
/// triangle. `None` if a pivot is not positive (only for non-finite inputs here). Fixed-size,
/// without the square roots whose latency dominated nalgebra's `cholesky().solve()` in the hot
/// path; the results agree with it to round-off.
#[inline]
fn cholesky_solve<const N: usize>(m: &[[f64; N]; N], f: &[f64; N]) -> Option<[f64; N]> {
    // l[i][k] for k < i holds L; ld[i][k] = l[i][k] d[k].
    let mut l = [[0.0; N]; N];
    let mut ld = [[0.0; N]; N];
    let mut inv_d = [0.0; N];
    for j in 0..N {
        let mut d = m[j][j];
        for k in 0..j {
            d -= ld[j][k] * l[j][k];
        }
        if !(d > 0.0) {
            return None;
        }
        inv_d[j] = 1.0 / d;
        for i in j + 1..N {
            let mut s = m[i][j];
            for k in 0..j {
                s -= ld[i][k] * l[j][k];
            }
            ld[i][j] = s;
            l[i][j] = s * inv_d[j];
        }
    }
    // L z = f, D y = z, Lᵀ x = y.
    let mut x = *f;
    for i in 0..N {
        for k in 0..i {
            x[i] -= l[i][k] * x[k];
        }
    }
    for i in 0..N {
        x[i] *= inv_d[i];
    }
    for i in (0..N).rev() {
        for k in i + 1..N {
            x[i] -= l[k][i] * x[k];
        }
    }
    Some(x)
}

fn check_state(model: &Model, data: &Data, q: &[f64], v: &[f64]) -> Result<()> {
    data.check(model)?;
    check_vec("q", q, model.nq)?;
    check_vec("v", v, model.nv)
}

/// Forward dynamics `v' = H̄⁻¹ (Sᵀ(Q − c − g − ∂D/∂q') − Sᵀ H S' v)` (MODEL.md §7).
///
/// `q`: size `nq`; `v`: size `nv`; `tau`: motor torques, size `W`. Also fills `data.qdot`
/// (`q' = S v`, size `nq`) and `data.wheels`. Returns `v'` (size `nv`). Allocates nothing.
pub fn forward_dynamics<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[f64],
    v: &[f64],
    tau: &[f64],
    surface: &Surface,
) -> Result<&'a [f64]> {
    check_state(model, data, q, v)?;
    check_vec("tau", tau, model.n_wheels)?;
    if !evaluate(model, data, q, v, Some(tau), Some(surface)) {
        return Err(NaxleError::Numerical {
            what: "factorization of the reduced mass matrix".into(),
            reason: "not positive definite".into(),
        });
    }
    Ok(&data.vdot)
}

/// `q' = S(q) v` (size `nq`) from `q` (size `nq`) and `v` (size `nv`).
pub fn velocity<'a>(model: &Model, data: &'a mut Data, q: &[f64], v: &[f64]) -> Result<&'a [f64]> {
    check_state(model, data, q, v)?;
    evaluate(model, data, q, v, None, None);
    Ok(&data.qdot)
}

/// Normal loads, slip and traction of every wheel for the state `(q, v)` (sizes `nq`, `nv`).
pub fn wheel_state<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[f64],
    v: &[f64],
    surface: &Surface,
) -> Result<&'a WheelOutputs> {
    check_state(model, data, q, v)?;
    evaluate(model, data, q, v, None, Some(surface));
    Ok(&data.wheels)
}
