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

use crate::dual::Real;
use crate::error::{check_vec, NaxleError, Result};
use crate::kinematics::{body_velocities, BodyKinematics, MountKinematics};
use crate::model::Model;
use crate::outputs::Power;
use crate::patches::SurfacePatches;
use crate::terrain::{Terrain, World};
use crate::traction::{Contact, Surface};

pub use crate::outputs::WheelOutputs;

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
    /// Scratch for the delivered torques ([`Model::delivered_torques`]) of a sample or a
    /// linearization (size `W`).
    pub(crate) tau_delivered: Vec<f64>,
}

impl Data {
    /// A workspace sized for `model`.
    pub fn new(model: &Model) -> Data {
        Data {
            nq: model.nq,
            nv: model.nv,
            w: model.n_wheels,
            wheels: WheelOutputs::zeros(model.n_wheels),
            vdot: vec![0.0; model.nv],
            qdot: vec![0.0; model.nq],
            body_mass_matrix: Matrix6::zeros(),
            body_rhs: Vector6::zeros(),
            power: Power::default(),
            tau_delivered: vec![0.0; model.n_wheels],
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
/// Generic over the scalar ([`Real`]) for the analytic Jacobians.
#[derive(Clone, Copy, Debug)]
pub(crate) struct SpringState<T = f64> {
    pub upper_compression: T,
    pub upper_rate: T,
    pub lower_compression: T,
    pub lower_rate: T,
    pub upper_force: T,
    pub lower_force: T,
}

#[inline]
pub(crate) fn spring_state<T: Real>(
    model: &Model,
    j: usize,
    mount: &MountKinematics<T>,
    h: T,
    h_dot: T,
    ground: T,
    ground_rate: T,
) -> SpringState<T> {
    let p = &model.wheels[j];
    let upper_compression = T::cst(p.upper_free_length) - (mount.height - h);
    let upper_rate = -(mount.height_rate - h_dot);
    // l_l = h − r − f_j, δ_l' = −h' + ∇f(C_j) · C_j' (MODEL.md v2 §3).
    let lower_compression = T::cst(p.lower_free_length) - (h - model.wheel_radius - ground);
    let lower_rate = -h_dot + ground_rate;
    SpringState {
        upper_compression,
        upper_rate,
        lower_compression,
        lower_rate,
        upper_force: upper_compression * p.upper_stiffness + upper_rate * p.upper_damping,
        lower_force: lower_compression * p.lower_stiffness + lower_rate * p.lower_damping,
    }
}

/// The geometry of one wheel for a state: its mount, its contact point (the mount itself with
/// `traction_point = "mount"`), the terrain under the contact point and the suspension.
#[derive(Clone, Copy, Debug)]
pub(crate) struct WheelGeometry {
    pub mount: MountKinematics,
    pub contact: MountKinematics,
    /// `f_j = f(C_j.x, C_j.y)`.
    pub ground: f64,
    /// `∇f(C_j)`.
    pub ground_grad: [f64; 2],
    pub springs: SpringState,
}

#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn wheel_geometry(
    model: &Model,
    j: usize,
    q: &[f64],
    bk: &BodyKinematics,
    h: f64,
    h_dot: f64,
    terrain: &Terrain,
) -> WheelGeometry {
    let ground = ground_under(model, j, q, bk, terrain);
    wheel_geometry_on(model, j, q, bk, h, h_dot, ground)
}

/// `(f, ∇f)` of the terrain under the contact point of wheel `j` (the same arithmetic as the
/// contact point of [`MountKinematics`], so the result is bit-identical).
#[inline(always)]
pub(crate) fn ground_under(
    model: &Model,
    j: usize,
    q: &[f64],
    bk: &BodyKinematics,
    terrain: &Terrain,
) -> (f64, [f64; 2]) {
    if terrain.is_flat() {
        return (0.0, [0.0; 2]);
    }
    let c = bk.rot * model.wheels[j].contact;
    terrain.height_gradient(q[0] + c.x, q[1] + c.y)
}

/// [`wheel_geometry`] with the terrain under the contact point already evaluated.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn wheel_geometry_on(
    model: &Model,
    j: usize,
    q: &[f64],
    bk: &BodyKinematics,
    h: f64,
    h_dot: f64,
    (ground, ground_grad): (f64, [f64; 2]),
) -> WheelGeometry {
    let params = &model.wheels[j];
    let mount = MountKinematics::new(q, bk, &params.mount);
    let contact = if model.traction_at_mount {
        mount
    } else {
        MountKinematics::new(q, bk, &params.contact)
    };
    let ground_rate = ground_grad[0] * contact.velocity[0] + ground_grad[1] * contact.velocity[1];
    let springs = spring_state(model, j, &mount, h, h_dot, ground, ground_rate);
    WheelGeometry {
        mount,
        contact,
        ground,
        ground_grad,
        springs,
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

/// Switching functions per wheel of [`kink_switches`]: the contact law's
/// ([`Surface::N_SWITCHES`]), the contact `N = 0` and the backlash's dead zone.
pub(crate) const SWITCHES_PER_WHEEL: usize = Surface::N_SWITCHES + 2;

/// The switching functions of the right-hand side at `(q, v)` in `world` into `g` (size
/// `SWITCHES_PER_WHEEL · W`, wheel by wheel), for kink events (`integrate::events`): each is
/// continuous and changes sign exactly where a branch of the right-hand side switches. Per
/// wheel: the contact law's ([`Surface::switches`], with the wheel's contact speeds and load;
/// under a surface patch the base surface's, an approximation), then `F_l + m_w g` (the
/// contact opens where it crosses 0, [`normal_load`]; 0 for the rigid variant) and
/// `|θw − θm| − β/2` (the dead zone's edges, [`Model::dead_zone`]; 0 without backlash).
/// The motor envelope's corners are not described. Inputs unchecked; allocates nothing.
pub(crate) fn kink_switches(model: &Model, q: &[f64], v: &[f64], world: &World, g: &mut [f64]) {
    let w = model.n_wheels;
    let (ql, vl) = (model.q_layout, model.v_layout);
    let vb = body_velocities(model, v);
    let bk = BodyKinematics::new(q, vb);
    for (j, gj) in g.chunks_exact_mut(SWITCHES_PER_WHEEL).take(w).enumerate() {
        let (h, h_dot) = particle(model, q, v, j);
        let geo = wheel_geometry(model, j, q, &bk, h, h_dot, &world.terrain);
        let load = normal_load(model, j, &geo.springs);
        let spin_rate = v[vl.spin + j];
        let (contact, rest) = gj.split_at_mut(Surface::N_SWITCHES);
        world.surface.switches(
            geo.contact.rho_dot,
            geo.contact.eta_dot,
            spin_rate,
            model.wheel_radius,
            load,
            contact,
        );
        rest[0] = if model.rigid {
            0.0
        } else {
            geo.springs.lower_force + model.wheel_mass * model.gravity
        };
        rest[1] = if model.backlash == 0.0 {
            0.0
        } else {
            (q[ql.spin + j] - q[ql.motor + j]).abs() - 0.5 * model.backlash
        };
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
///
/// Fills `data.qdot`, `data.wheels` and, with `tau`, `data.vdot`, `data.power`,
/// `data.body_mass_matrix` and `data.body_rhs`.
pub(crate) fn evaluate(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    v: &[f64],
    tau: Option<&[f64]>,
    surface: Option<(&Surface, &SurfacePatches)>,
    terrain: &Terrain,
) -> bool {
    let Data {
        wheels,
        qdot,
        vdot,
        body_mass_matrix,
        body_rhs,
        power,
        ..
    } = data;
    let Some(body) =
        evaluate_impl::<true>(model, Some(wheels), qdot, vdot, q, v, tau, surface, terrain)
    else {
        return true;
    };
    *power = body.power;
    for a in 0..6 {
        for b in 0..6 {
            body_mass_matrix[(a, b)] = if b <= a { body.m[a][b] } else { body.m[b][a] };
        }
    }
    *body_rhs = Vector6::from(body.f);
    body.solved
}

/// [`evaluate`] in `world` (its surface and terrain).
#[inline]
pub(crate) fn evaluate_in(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    v: &[f64],
    tau: Option<&[f64]>,
    world: &World,
) -> bool {
    evaluate(
        model,
        data,
        q,
        v,
        tau,
        Some((&world.surface, &world.patches)),
        &world.terrain,
    )
}

/// The right-hand side of the integrator: `q' = S v` into `qdot` (size `nq`), `v'` into `vdot`
/// (size `nv`), and the power terms returned. The same arithmetic as [`evaluate`] with `tau`,
/// except that nothing else is stored (no `data.wheels`, no body block) and the slip angle is
/// computed only where the traction model needs it.
/// The first element is false if the body block could not be factorized (`v'` is then `NaN`).
/// Inputs unchecked; allocates nothing.
pub(crate) fn evaluate_rhs(
    model: &Model,
    qdot: &mut [f64],
    vdot: &mut [f64],
    q: &[f64],
    v: &[f64],
    tau: &[f64],
    world: &World,
) -> (bool, Power) {
    match evaluate_impl::<false>(
        model,
        None,
        qdot,
        vdot,
        q,
        v,
        Some(tau),
        Some((&world.surface, &world.patches)),
        &world.terrain,
    ) {
        Some(body) => (body.solved, body.power),
        None => (true, Power::default()),
    }
}

/// The body block of an evaluation with torques.
struct BodyBlock {
    /// The body block of `H̄`, lower triangle (the rigid variant uses rows/columns `x, y, ψ`).
    m: [[f64; 6]; 6],
    /// Its right-hand side.
    f: [f64; 6],
    power: Power,
    solved: bool,
}

/// The evaluation. `FULL`: the exact slip angle of every wheel (from [`Surface::contact`]);
/// otherwise it is computed only where the forces need it. The per-wheel outputs go to `out` if
/// given. `None` without `tau` (only `q'` and the wheel outputs).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn evaluate_impl<const FULL: bool>(
    model: &Model,
    mut out: Option<&mut WheelOutputs>,
    qdot: &mut [f64],
    vdot: &mut [f64],
    q: &[f64],
    v: &[f64],
    tau: Option<&[f64]>,
    surface: Option<(&Surface, &SurfacePatches)>,
    terrain: &Terrain,
) -> Option<BodyBlock> {
    let w = model.n_wheels;
    let ql = model.q_layout;
    let vl = model.v_layout;
    let vb = body_velocities(model, v);
    let bk = BodyKinematics::new(q, vb);
    let g = model.gravity;
    let r = model.wheel_radius;

    // Per-wheel slices (bounds checked once).
    let params = &model.wheels[..w];
    let q_spin = &q[ql.spin..ql.spin + w];
    let q_motor = &q[ql.motor..ql.motor + w];
    let (q_rho, q_eta) = (&q[ql.rho..ql.rho + w], &q[ql.eta..ql.eta + w]);
    let q_height = &q[ql.height..ql.height + w];
    let v_spin = &v[vl.spin..vl.spin + w];
    let v_motor = &v[vl.motor..vl.motor + w];
    let v_height = vl.height.map(|off| &v[off..off + w]);
    let tau = tau.map(|t| &t[..w]);

    // Body block (lower triangle): translation, rotation (Eᵀ I E), wheel yaw inertia.
    let (rot_block, rot_bias) = body_terms(model, &bk);
    let mut m = [[0.0; 6]; 6];
    for k in 0..3 {
        m[k][k] = model.body_mass;
        for l in 0..=k {
            m[3 + k][3 + l] = rot_block[(k, l)];
        }
    }
    m[5][5] += w as f64 * model.wheel_inertia_yaw;
    let mut f = [
        0.0,
        0.0,
        -model.body_mass * g,
        -rot_bias.x,
        -rot_bias.y,
        -rot_bias.z,
    ];
    let mut power = Power::default();
    let (c, s) = (bk.cos_yaw, bk.sin_yaw);
    let gyro = model.wheel_mass * vb[5];
    let inv_spin = 1.0 / model.wheel_inertia_spin;
    let inv_motor = 1.0 / model.motor_inertia;

    // The terrain under the wheels is evaluated a chunk of wheels at a time, ahead of the
    // wheels' long dependency chains, so that the evaluations overlap instead of adding their
    // latencies (no allocation: a fixed-size buffer).
    const CHUNK: usize = 8;
    let mut grounds = [(0.0, [0.0; 2]); CHUNK];
    let mut j0 = 0;
    while j0 < w {
        let j1 = (j0 + CHUNK).min(w);
        if !terrain.is_flat() {
            for j in j0..j1 {
                grounds[j - j0] = ground_under(model, j, q, &bk, terrain);
            }
        }
        for j in j0..j1 {
            let params = &params[j];
            let h = q_height[j];
            let h_dot = v_height.map_or(0.0, |vh| vh[j]);
            let geo = wheel_geometry_on(model, j, q, &bk, h, h_dot, grounds[j - j0]);
            let (mk, ck, springs) = (&geo.mount, &geo.contact, &geo.springs);
            let load = normal_load(model, j, springs);
            let spin_rate = v_spin[j];
            // The closure takes copies: a reference into `ck` would keep the kinematics in
            // memory instead of registers.
            let (rho_dot, eta_dot) = (ck.rho_dot, ck.eta_dot);
            let of = move |s: &Surface| {
                if FULL {
                    s.contact(rho_dot, eta_dot, spin_rate, r, load)
                } else {
                    s.contact_rhs(rho_dot, eta_dot, spin_rate, r, load)
                }
            };
            let (contact, surface_index) = match surface {
                None => (Contact::default(), 0),
                Some((s, patches)) if patches.is_empty() => (of(s), 0),
                Some((s, patches)) => {
                    // The surface under the contact point (where the terrain is evaluated).
                    let p = bk.rot * params.contact;
                    patches.contact(s, q[0] + p.x, q[1] + p.y, of)
                }
            };

            if let Some(out) = out.as_deref_mut() {
                out.normal_load[j] = load;
                out.slip_ratio[j] = contact.slip_ratio;
                out.slip_angle[j] = contact.slip_angle;
                out.slip_velocity[j] = r * spin_rate - ck.rho_dot;
                out.longitudinal_slip[j] = r * q_spin[j] - q_rho[j];
                out.lateral_slip[j] = q_eta[j];
                out.force_x[j] = contact.force_x;
                out.force_y[j] = contact.force_y;
                out.rolling_moment[j] = contact.rolling_moment;
                out.rho_dot[j] = ck.rho_dot;
                out.eta_dot[j] = ck.eta_dot;
                out.upper_compression[j] = springs.upper_compression;
                out.lower_compression[j] = springs.lower_compression;
                out.terrain_height[j] = geo.ground;
                out.surface[j] = surface_index as f64;
            }
            qdot[ql.eta + j] = ck.eta_dot;
            qdot[ql.rho + j] = ck.rho_dot;

            let Some(tau) = tau else { continue };
            // Generalized forces on the body: traction through the constraint rows
            // `gρ = [c, s, 0, c jx + s jy]`, `gη = [−s, c, 0, −s jx + c jy]` of the contact point,
            // with the wheel's ψ'(η' gρ − ρ' gη) from Sᵀ H S' v (MODEL.md §7), i.e. the world-frame
            // horizontal force `g` through `[I₂ 0 | jac]`, less the velocity-product terms
            // m J_hᵀ a_vp of the horizontal masses (the particle moves with the mount, the wheel
            // with the contact point); on a terrain, the lower stage and the wheel's weight push
            // along −∇f at the contact point: −(F_l + m_w g) ∇f (from ∂U/∂q and ∂D/∂q'). The upper
            // spring-damper acts through ∂P_z/∂q.
            add_wheel(
                model,
                j,
                (&mut m, &mut f),
                [contact.force_x, contact.force_y],
                gyro,
                (mk, ck),
                springs,
                geo.ground_grad,
                (c, s),
            );

            // Uncoupled coordinates: wheel spin, motor, particle.
            let motor_rate = v_motor[j];
            let e = q_spin[j] - q_motor[j];
            let e_dot = spin_rate - motor_rate;
            let joint = model.motor_stiffness * model.dead_zone(e) + model.motor_damping * e_dot;
            power.input += tau[j] * motor_rate;
            power.traction +=
                contact.force_x * (ck.rho_dot - r * spin_rate) + contact.force_y * ck.eta_dot;
            power.rolling += contact.rolling_moment * spin_rate;
            power.damping += params.upper_damping * springs.upper_rate * springs.upper_rate
                + params.lower_damping * springs.lower_rate * springs.lower_rate
                + model.motor_damping * e_dot * e_dot;
            vdot[vl.spin + j] = (-r * contact.force_x + contact.rolling_moment - joint) * inv_spin;
            vdot[vl.motor + j] = (tau[j] + joint) * inv_motor;
            if let Some(off) = vl.height {
                vdot[off + j] = (-params.particle_mass * g - springs.upper_force
                    + springs.lower_force)
                    / params.particle_mass;
            }
        }
        j0 = j1;
    }

    // q' = S v for the coordinates that are in v.
    qdot[..6].copy_from_slice(&vb);
    qdot[ql.spin..ql.spin + w].copy_from_slice(v_spin);
    qdot[ql.motor..ql.motor + w].copy_from_slice(v_motor);
    let heights = &mut qdot[ql.height..ql.height + w];
    match v_height {
        Some(vh) => heights.copy_from_slice(vh),
        None => heights.fill(0.0),
    }
    tau?;
    power.total = power.input + power.traction + power.rolling - power.damping;

    let solved = if model.rigid {
        body_solve_rigid(&m, &f).map(|a| vdot[..3].copy_from_slice(&a))
    } else {
        body_solve(&m, &f).map(|a| vdot[..6].copy_from_slice(&a))
    };
    if solved.is_none() {
        vdot[..vl.body].fill(f64::NAN);
    }
    Some(BodyBlock {
        m,
        f,
        power,
        solved: solved.is_some(),
    })
}

/// Adds wheel `j` to the body block and its right-hand side: the traction `force` (along and
/// across the heading) at the contact point through the constraint rows, with the wheel's
/// gyroscopic `ψ'(η' gρ − ρ' gη)` (`gyro = m_w ψ'`), the lower stage and the wheel's weight along
/// `−∇f`, the horizontal masses (the particle with the mount `mk`, the wheel with the contact
/// point `ck`; both at the mount with `traction_point = "mount"`) and the upper spring-damper
/// through `∂P_z/∂q`. Generic over the scalar: the right-hand side and its Jacobian.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn add_wheel<T: Real>(
    model: &Model,
    j: usize,
    (m, f): (&mut [[T; 6]; 6], &mut [T; 6]),
    force: [T; 2],
    gyro: T,
    (mk, ck): (&MountKinematics<T>, &MountKinematics<T>),
    springs: &SpringState<T>,
    ground_grad: [T; 2],
    (c, s): (T, T),
) {
    let params = &model.wheels[j];
    let m_w = model.wheel_mass;
    let along = force[0] - gyro * ck.eta_dot;
    let across = force[1] + gyro * ck.rho_dot;
    let lift = springs.lower_force + m_w * model.gravity;
    let gx = c * along - s * across - lift * ground_grad[0];
    let gy = s * along + c * across - lift * ground_grad[1];
    if model.traction_at_mount {
        // One point carries both horizontal masses.
        let m_h = params.particle_mass + m_w;
        let [ax, ay] = mk.accel_vp;
        add_point(m, f, m_h, &mk.jac_angular, gx - ax * m_h, gy - ay * m_h);
    } else {
        let [ax, ay] = ck.accel_vp;
        add_point(m, f, m_w, &ck.jac_angular, gx - ax * m_w, gy - ay * m_w);
        let m_l = params.particle_mass;
        let [ax, ay] = mk.accel_vp;
        add_point(m, f, m_l, &mk.jac_angular, -ax * m_l, -ay * m_l);
    }
    f[2] += springs.upper_force;
    f[3] += springs.upper_force * mk.height_grad[0];
    f[4] += springs.upper_force * mk.height_grad[1];
}

/// The rotational terms of the body block: `Eᵀ I E` (of `H̄`) and the velocity-product terms
/// `Eᵀ (I Ė Θ' + ω × I ω)` (of the right-hand side, with a minus sign).
#[inline(always)]
pub(crate) fn body_terms<T: Real>(
    model: &Model,
    bk: &BodyKinematics<T>,
) -> (Matrix3<T>, Vector3<T>) {
    let inertia = &model.body_inertia;
    let rot_block = T::congruence(&bk.e, inertia);
    let iw = T::diag_vec(inertia, &bk.omega_body);
    let rot_bias = T::mat_t_vec(
        &bk.e,
        &(T::diag_vec(inertia, &bk.edot_rates) + bk.omega_body.cross(&iw)),
    );
    (rot_block, rot_bias)
}

/// Adds a horizontal point mass `mass` moving with `[I₂ 0 | jac]` to the body block (lower
/// triangle, `Σ m J_hᵀ J_h`) and the world-frame horizontal force `(gx, gy)` at that point to the
/// body right-hand side (`J_hᵀ g`).
#[inline(always)]
pub(crate) fn add_point<T: Real>(
    m: &mut [[T; 6]; 6],
    f: &mut [T; 6],
    mass: f64,
    jac: &[[T; 3]; 2],
    gx: T,
    gy: T,
) {
    let [jx, jy] = jac;
    let mjx = [jx[0] * mass, jx[1] * mass, jx[2] * mass];
    let mjy = [jy[0] * mass, jy[1] * mass, jy[2] * mass];
    m[0][0] += T::cst(mass);
    m[1][1] += T::cst(mass);
    for k in 0..3 {
        m[3 + k][0] += mjx[k];
        m[3 + k][1] += mjy[k];
        for l in 0..=k {
            m[3 + k][3 + l] += mjx[k] * jx[l] + mjy[k] * jy[l];
        }
    }
    f[0] += gx;
    f[1] += gy;
    for k in 0..3 {
        f[3 + k] += gx * jx[k] + gy * jy[k];
    }
}

/// Whether a pivot of the factorization is usable (positive; false for NaN).
#[inline(always)]
fn pivot_ok(d: f64) -> bool {
    d.partial_cmp(&0.0) == Some(std::cmp::Ordering::Greater)
}

/// [`ldlt_solve`] of the 6 × 6 body block `m` (lower triangle) with its structure: `x` and `y`
/// are uncoupled from each other (`m[1][0] = 0`) and `z` from everything (`m[2][·] = 0`), since
/// every wheel couples to the body through `J_h = [I₂ 0 | jac]` only. The same operations as
/// [`ldlt_solve`] on that structure less the terms that are exactly zero, so the results agree
/// with it to the last bit (up to the sign of zeros), with a pivot chain of three divisions
/// instead of six.
#[inline(always)]
pub(crate) fn body_solve(m: &[[f64; 6]; 6], f: &[f64; 6]) -> Option<[f64; 6]> {
    debug_assert!(m[1][0] == 0.0 && m[2][0] == 0.0 && m[2][1] == 0.0);
    debug_assert!(m[3][2] == 0.0 && m[4][2] == 0.0 && m[5][2] == 0.0);
    let (d0, d1, d2) = (m[0][0], m[1][1], m[2][2]);
    if !(pivot_ok(d0) && pivot_ok(d1) && pivot_ok(d2)) {
        return None;
    }
    let (i0, i1, i2) = (1.0 / d0, 1.0 / d1, 1.0 / d2);
    // Columns 0 and 1 of L (rows 3..6); L D is m itself there.
    let l0 = [m[3][0] * i0, m[4][0] * i0, m[5][0] * i0];
    let l1 = [m[3][1] * i1, m[4][1] * i1, m[5][1] * i1];
    let d3 = m[3][3] - m[3][0] * l0[0] - m[3][1] * l1[0];
    if !pivot_ok(d3) {
        return None;
    }
    let i3 = 1.0 / d3;
    let ld43 = m[4][3] - m[4][0] * l0[0] - m[4][1] * l1[0];
    let ld53 = m[5][3] - m[5][0] * l0[0] - m[5][1] * l1[0];
    let (l43, l53) = (ld43 * i3, ld53 * i3);
    let d4 = m[4][4] - m[4][0] * l0[1] - m[4][1] * l1[1] - ld43 * l43;
    if !pivot_ok(d4) {
        return None;
    }
    let i4 = 1.0 / d4;
    let ld54 = m[5][4] - m[5][0] * l0[1] - m[5][1] * l1[1] - ld53 * l43;
    let l54 = ld54 * i4;
    let d5 = m[5][5] - m[5][0] * l0[2] - m[5][1] * l1[2] - ld53 * l53 - ld54 * l54;
    if !pivot_ok(d5) {
        return None;
    }
    let i5 = 1.0 / d5;
    // L z = f, D y = z, Lᵀ x = y.
    let (x0, x1, x2) = (f[0], f[1], f[2]);
    let x3 = f[3] - l0[0] * x0 - l1[0] * x1;
    let x4 = f[4] - l0[1] * x0 - l1[1] * x1 - l43 * x3;
    let x5 = f[5] - l0[2] * x0 - l1[2] * x1 - l53 * x3 - l54 * x4;
    let (x0, x1, x2, x3, x4, x5) = (x0 * i0, x1 * i1, x2 * i2, x3 * i3, x4 * i4, x5 * i5);
    let x4 = x4 - l54 * x5;
    let x3 = x3 - l43 * x4 - l53 * x5;
    let x1 = x1 - l1[0] * x3 - l1[1] * x4 - l1[2] * x5;
    let x0 = x0 - l0[0] * x3 - l0[1] * x4 - l0[2] * x5;
    Some([x0, x1, x2, x3, x4, x5])
}

/// [`body_solve`] of the rigid variant: rows/columns `x, y, ψ` (0, 1, 5) of the body block.
#[inline(always)]
pub(crate) fn body_solve_rigid(m: &[[f64; 6]; 6], f: &[f64; 6]) -> Option<[f64; 3]> {
    debug_assert!(m[1][0] == 0.0);
    let (d0, d1) = (m[0][0], m[1][1]);
    if !(pivot_ok(d0) && pivot_ok(d1)) {
        return None;
    }
    let (i0, i1) = (1.0 / d0, 1.0 / d1);
    let (l20, l21) = (m[5][0] * i0, m[5][1] * i1);
    let d2 = m[5][5] - m[5][0] * l20 - m[5][1] * l21;
    if !pivot_ok(d2) {
        return None;
    }
    let i2 = 1.0 / d2;
    let x2 = (f[5] - l20 * f[0] - l21 * f[1]) * i2;
    let x1 = f[1] * i1 - l21 * x2;
    let x0 = f[0] * i0 - l20 * x2;
    Some([x0, x1, x2])
}

/// Solves `M x = f` for a small symmetric positive-definite `M` (the body block of `H̄`) by the
/// square-root-free Cholesky factorization `M = L D Lᵀ` (unit lower `L`), reading the lower
/// triangle only. `None` if a pivot is not positive (only for non-finite inputs here).
/// Fixed-size, without the square roots whose latency dominated nalgebra's `cholesky().solve()`
/// in the hot path; the results agree with it to round-off. In place: `L` overwrites the strict
/// lower triangle of `a`, and `L D` (row `i`, column `k < i`) is kept at `a[k][i]`.
#[cfg(test)]
fn ldlt_solve<const N: usize>(mut a: [[f64; N]; N], f: [f64; N]) -> Option<[f64; N]> {
    let mut inv_d = [0.0; N];
    for j in 0..N {
        let mut d = a[j][j];
        for k in 0..j {
            d -= a[k][j] * a[j][k];
        }
        if !pivot_ok(d) {
            return None;
        }
        inv_d[j] = 1.0 / d;
        for i in j + 1..N {
            let mut s = a[i][j];
            for k in 0..j {
                s -= a[k][i] * a[j][k];
            }
            a[j][i] = s;
            a[i][j] = s * inv_d[j];
        }
    }
    // L z = f, D y = z, Lᵀ x = y.
    let mut x = f;
    for i in 0..N {
        for k in 0..i {
            x[i] -= a[i][k] * x[k];
        }
    }
    for i in 0..N {
        x[i] *= inv_d[i];
    }
    for i in (0..N).rev() {
        for k in i + 1..N {
            x[i] -= a[k][i] * x[k];
        }
    }
    Some(x)
}

fn check_state(model: &Model, data: &Data, q: &[f64], v: &[f64]) -> Result<()> {
    data.check(model)?;
    check_vec("q", q, model.nq)?;
    check_vec("v", v, model.nv)
}

/// Forward dynamics `v' = H̄⁻¹ (Sᵀ(Q − c − g − ∂D/∂q') − Sᵀ H S' v)` (MODEL.md §7) in `world`
/// (its surface and terrain; a rigid robot needs flat terrain).
///
/// `q`: size `nq`; `v`: size `nv`; `tau`: motor torques, size `W`. Also fills `data.qdot`
/// (`q' = S v`, size `nq`) and `data.wheels`. Returns `v'` (size `nv`). Allocates nothing.
pub fn forward_dynamics<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[f64],
    v: &[f64],
    tau: &[f64],
    world: &World,
) -> Result<&'a [f64]> {
    check_state(model, data, q, v)?;
    check_vec("tau", tau, model.n_wheels)?;
    world.check_model(model)?;
    if !evaluate_in(model, data, q, v, Some(tau), world) {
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
    evaluate(model, data, q, v, None, None, &Terrain::flat());
    Ok(&data.qdot)
}

/// Normal loads, slip and traction of every wheel for the state `(q, v)` (sizes `nq`, `nv`) in
/// `world`.
pub fn wheel_state<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[f64],
    v: &[f64],
    world: &World,
) -> Result<&'a WheelOutputs> {
    check_state(model, data, q, v)?;
    world.check_model(model)?;
    evaluate_in(model, data, q, v, None, world);
    Ok(&data.wheels)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A body block with the structure of [`evaluate`]'s (lower triangle), from a seed.
    fn block(seed: u64) -> ([[f64; 6]; 6], [f64; 6]) {
        let mut state = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let mut rnd = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let a = 20.0 + rnd();
        let mut m = [[0.0; 6]; 6];
        m[0][0] = a;
        m[1][1] = a;
        m[2][2] = 18.0 + rnd();
        for k in 3..6 {
            m[k][0] = rnd();
            m[k][1] = rnd();
            for l in 3..=k {
                m[k][l] = 0.1 * rnd();
            }
            m[k][k] = 1.0 + rnd().abs();
        }
        let f = std::array::from_fn(|_| 10.0 * rnd());
        (m, f)
    }

    /// The integrator's right-hand side agrees with the full evaluation (which reports the exact
    /// slip angle) for every traction model, with the table model's lateral force saturated on
    /// some wheels and not on others.
    #[test]
    fn rhs_only_evaluation_matches_the_full_one() {
        use crate::config::SurfaceConfig;
        let model = Model::preset("paper").unwrap();
        let ql = model.q_layout;
        let vl = model.v_layout;
        let w = model.n_wheels;
        let table = |v| Surface::new(&SurfaceConfig::from_json_value(v).unwrap()).unwrap();
        let surfaces = [
            Surface::preset("loose_gravel").unwrap(),
            Surface::preset("dry_asphalt").unwrap(),
            table(
                serde_json::json!({"model": "dugoff", "mu": 0.8, "Cx": 300.0, "Cy": 200.0,
                                     "rolling_resistance": 0.02}),
            ),
            table(serde_json::json!({"model": "linear", "Cx": 300.0, "Cy": 200.0})),
        ];
        let mut q = crate::equilibrium(&model, &crate::Terrain::flat(), 0.3, -0.2, 0.4).unwrap();
        q[3] += 0.01;
        q[4] -= 0.015;
        let mut data = Data::new(&model);
        let mut qdot = vec![0.0; model.nq];
        let mut vdot = vec![0.0; model.nv];
        let tau: Vec<f64> = (0..w).map(|j| 0.5 + 0.3 * j as f64).collect();
        let bumpy = Terrain::from_json_value(
            serde_json::json!([{"kind": "waves", "amplitude": 0.01, "wavelength": 0.5},
                               {"kind": "plane", "slope": [0.05, 0.02]}]),
            None,
        )
        .unwrap();
        for (yaw_rate, terrain) in [0.0, 0.02, 0.5, -3.0]
            .into_iter()
            .flat_map(|y| [(y, Terrain::flat()), (y, bumpy.clone())])
        {
            let mut v = vec![0.0; model.nv];
            v[..6].copy_from_slice(&[0.4, 0.05, -0.01, 0.05, -0.03, yaw_rate]);
            for j in 0..w {
                v[vl.spin + j] = (1.0 + 0.2 * j as f64) / model.wheel_radius;
                v[vl.motor + j] = v[vl.spin + j] * 1.01;
                q[ql.motor + j] = q[ql.spin + j] - 1e-3;
            }
            for surface in &surfaces {
                let world = World::new(surface.clone(), terrain.clone());
                let (ok, p) = evaluate_rhs(&model, &mut qdot, &mut vdot, &q, &v, &tau, &world);
                assert!(ok);
                assert!(evaluate(
                    &model,
                    &mut data,
                    &q,
                    &v,
                    Some(&tau),
                    Some((surface, &world.patches)),
                    &world.terrain,
                ));
                let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * (1.0 + b.abs());
                assert_eq!(qdot, data.qdot);
                for (a, b) in vdot.iter().zip(&data.vdot) {
                    assert!(
                        close(*a, *b),
                        "{a} vs {b} ({surface:?}, yaw rate {yaw_rate})"
                    );
                }
                let d = data.power;
                for (a, b) in [(p.input, d.input), (p.traction, d.traction)]
                    .into_iter()
                    .chain([(p.rolling, d.rolling), (p.damping, d.damping)])
                {
                    assert!(close(a, b), "{a} vs {b}");
                }
            }
        }
    }

    #[test]
    fn structured_body_solves_match_the_general_one_bit_for_bit() {
        for seed in 0..200 {
            let (m, f) = block(seed);
            let general = ldlt_solve::<6>(m, f).unwrap();
            assert_eq!(body_solve(&m, &f).unwrap(), general, "seed {seed}");
            let idx = [0usize, 1, 5];
            let m3 = std::array::from_fn(|a| std::array::from_fn(|b| m[idx[a]][idx[b]]));
            let general = ldlt_solve::<3>(m3, [f[0], f[1], f[5]]).unwrap();
            assert_eq!(body_solve_rigid(&m, &f).unwrap(), general, "seed {seed}");
        }
        let (mut m, f) = block(1);
        m[4][4] = f64::NAN;
        assert!(body_solve(&m, &f).is_none());
        m[0][0] = -1.0;
        assert!(body_solve(&m, &f).is_none() && body_solve_rigid(&m, &f).is_none());
    }
}
