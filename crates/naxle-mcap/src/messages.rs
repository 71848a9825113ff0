//! The JSON messages of one sample, and the geometry of the robot's frames.

use naxle_core::model::{QLayout, VLayout};
use naxle_core::{Model, Sample};
use serde_json::{json, Value};

/// `{sec, nsec}` of a time in ns.
pub(crate) fn stamp(ns: u64) -> Value {
    json!({ "sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000 })
}

type Quat = [f64; 4]; // x, y, z, w

fn quat_mul(a: Quat, b: Quat) -> Quat {
    let [ax, ay, az, aw] = a;
    let [bx, by, bz, bw] = b;
    [
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    ]
}

fn quat_axis(axis: usize, angle: f64) -> Quat {
    let (s, c) = (0.5 * angle).sin_cos();
    let mut q = [0.0, 0.0, 0.0, c];
    q[axis] = s;
    q
}

fn conj(q: Quat) -> Quat {
    [-q[0], -q[1], -q[2], q[3]]
}

fn rotate(q: Quat, v: [f64; 3]) -> [f64; 3] {
    let p = quat_mul(quat_mul(q, [v[0], v[1], v[2], 0.0]), conj(q));
    [p[0], p[1], p[2]]
}

/// `R = Rz(ψ) Ry(θ) Rx(φ)` as a quaternion.
fn body_quat(roll: f64, pitch: f64, yaw: f64) -> Quat {
    quat_mul(
        quat_mul(quat_axis(2, yaw), quat_axis(1, pitch)),
        quat_axis(0, roll),
    )
}

fn quat_json(q: Quat) -> Value {
    json!({ "x": q[0], "y": q[1], "z": q[2], "w": q[3] })
}

fn vec_json(v: [f64; 3]) -> Value {
    json!({ "x": v[0], "y": v[1], "z": v[2] })
}

/// What the message builders need of a model.
#[derive(Clone, Debug)]
pub(crate) struct Geometry {
    pub n_wheels: usize,
    pub nq: usize,
    pub nv: usize,
    pub q: QLayout,
    pub v: VLayout,
    pub body_dofs: &'static [usize],
    pub mounts: Vec<[f64; 3]>,
    pub wheel_radius: f64,
    pub wheel_width: f64,
    pub body_size: [f64; 3],
}

impl Geometry {
    pub fn new(model: &Model) -> Geometry {
        let mounts: Vec<[f64; 3]> = model
            .wheels
            .iter()
            .map(|w| [w.mount.x, w.mount.y, w.mount.z])
            .collect();
        let (lo, hi) = mounts
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), m| {
                (lo.min(m[0]), hi.max(m[0]))
            });
        let r = model.wheel_radius;
        let wheel_width = (0.6 * r).min(0.5 * model.half_width).max(1e-3);
        Geometry {
            n_wheels: model.n_wheels,
            nq: model.nq,
            nv: model.nv,
            q: model.q_layout,
            v: model.v_layout,
            body_dofs: model.body_dofs(),
            mounts,
            wheel_radius: r,
            wheel_width,
            body_size: [
                (hi - lo).max(0.0) + 2.0 * r,
                (2.0 * model.half_width - wheel_width).max(0.01),
                (1.5 * r).max(0.01),
            ],
        }
    }

    /// The six body velocities `(x', y', z', φ', θ', ψ')` (zeros where `v` has none).
    pub fn body_velocity(&self, v: &[f64]) -> [f64; 6] {
        let mut vb = [0.0; 6];
        for (k, &dof) in self.body_dofs.iter().enumerate() {
            vb[dof] = v[k];
        }
        vb
    }
}

pub(crate) fn state(ns: u64, s: &Sample<'_>) -> Value {
    json!({ "timestamp": stamp(ns), "t": s.t, "q": s.q, "v": s.v, "tau": s.tau })
}

pub(crate) fn body(g: &Geometry, ns: u64, s: &Sample<'_>) -> Value {
    let q = s.q;
    let vb = g.body_velocity(s.v);
    let (sy, cy) = q[5].sin_cos();
    json!({
        "timestamp": stamp(ns), "t": s.t,
        "x": q[0], "y": q[1], "z": q[2], "roll": q[3], "pitch": q[4], "yaw": q[5],
        "x_dot": vb[0], "y_dot": vb[1], "z_dot": vb[2],
        "roll_dot": vb[3], "pitch_dot": vb[4], "yaw_dot": vb[5],
        "forward_speed": cy * vb[0] + sy * vb[1],
        "lateral_speed": -sy * vb[0] + cy * vb[1],
    })
}

pub(crate) fn wheels(g: &Geometry, ns: u64, s: &Sample<'_>) -> Value {
    let (q, v, w) = (s.q, s.v, s.wheels);
    let entries: Vec<Value> = (0..g.n_wheels)
        .map(|j| {
            let theta_w = q[g.q.spin + j];
            let rho = q[g.q.rho + j];
            let eta = q[g.q.eta + j];
            json!({
                "index": j, "axle": j / 2, "side": if j % 2 == 0 { "right" } else { "left" },
                "tau": s.tau[j],
                "theta_w": theta_w, "theta_m": q[g.q.motor + j],
                "theta_w_dot": v[g.v.spin + j], "theta_m_dot": v[g.v.motor + j],
                "eta": eta, "rho": rho, "h": q[g.q.height + j],
                "h_dot": g.v.height.map(|h| v[h + j]).unwrap_or(0.0),
                "longitudinal_slip": g.wheel_radius * theta_w - rho,
                "lateral_slip": eta,
                "normal_load": w.normal_load[j], "slip_ratio": w.slip_ratio[j],
                "slip_angle": w.slip_angle[j], "slip_velocity": w.slip_velocity[j],
                "force_x": w.force_x[j], "force_y": w.force_y[j],
                "rolling_moment": w.rolling_moment[j],
                "rho_dot": w.rho_dot[j], "eta_dot": w.eta_dot[j],
                "upper_compression": w.upper_compression[j],
                "lower_compression": w.lower_compression[j],
            })
        })
        .collect();
    json!({ "timestamp": stamp(ns), "t": s.t, "wheels": entries })
}

pub(crate) fn energy(ns: u64, s: &Sample<'_>, initial_energy: f64) -> Value {
    let e = s.energy;
    json!({
        "timestamp": stamp(ns), "t": s.t,
        "kinetic": e.kinetic, "potential": e.potential, "total": e.kinetic + e.potential,
        "input_work": s.input_work, "dissipated": s.dissipated,
        "balance_residual": s.balance_residual(initial_energy),
    })
}

fn transform(ns: u64, parent: &str, child: &str, t: [f64; 3], r: Quat) -> Value {
    json!({
        "timestamp": stamp(ns), "parent_frame_id": parent, "child_frame_id": child,
        "translation": vec_json(t), "rotation": quat_json(r),
    })
}

/// `world → base_link`, then `base_link → wheel_j` for every wheel.
pub(crate) fn transforms(g: &Geometry, ns: u64, s: &Sample<'_>) -> Vec<Value> {
    let q = s.q;
    let qb = body_quat(q[3], q[4], q[5]);
    let mut out = Vec::with_capacity(1 + g.n_wheels);
    out.push(transform(ns, "world", "base_link", [q[0], q[1], q[2]], qb));
    let heading = quat_axis(2, q[5]);
    for (j, a) in g.mounts.iter().enumerate() {
        // Wheel centre (MODEL.md §3): under its mount, at height r above the ground.
        let p = rotate(qb, *a);
        let centre_world_rel = [p[0], p[1], g.wheel_radius - q[2]];
        let local = rotate(conj(qb), centre_world_rel);
        let spin = quat_axis(1, q[g.q.spin + j]);
        let rot = quat_mul(conj(qb), quat_mul(heading, spin));
        out.push(transform(
            ns,
            "base_link",
            &format!("wheel_{j}"),
            local,
            rot,
        ));
    }
    out
}

fn entity(ns: u64, id: &str, frame: &str, cubes: Vec<Value>, cylinders: Vec<Value>) -> Value {
    json!({
        "timestamp": stamp(ns), "frame_id": frame, "id": id,
        "lifetime": { "sec": 0, "nsec": 0 }, "frame_locked": true, "metadata": [],
        "arrows": [], "cubes": cubes, "spheres": [], "cylinders": cylinders,
        "lines": [], "triangles": [], "texts": [], "models": [],
    })
}

fn color(r: f64, g: f64, b: f64, a: f64) -> Value {
    json!({ "r": r, "g": g, "b": b, "a": a })
}

/// A box for the body and a cylinder (with a spoke, so spin shows) per wheel, each locked to
/// its frame of `/tf`.
pub(crate) fn scene(g: &Geometry, ns: u64) -> Value {
    let identity =
        json!({ "position": vec_json([0.0; 3]), "orientation": quat_json([0.0, 0.0, 0.0, 1.0]) });
    let mut entities = vec![entity(
        ns,
        "body",
        "base_link",
        vec![json!({ "pose": identity, "size": vec_json(g.body_size),
                     "color": color(0.2, 0.45, 0.8, 0.8) })],
        vec![],
    )];
    // Foxglove cylinders run along z; the wheel axle is y.
    let axle = json!({ "position": vec_json([0.0; 3]),
                       "orientation": quat_json(quat_axis(0, std::f64::consts::FRAC_PI_2)) });
    let (r, w) = (g.wheel_radius, g.wheel_width);
    for j in 0..g.n_wheels {
        let frame = format!("wheel_{j}");
        entities.push(entity(
            ns,
            &frame,
            &frame,
            vec![
                json!({ "pose": identity, "size": vec_json([1.9 * r, 1.05 * w, 0.25 * r]),
                         "color": color(0.9, 0.6, 0.1, 1.0) }),
            ],
            vec![
                json!({ "pose": axle, "size": vec_json([2.0 * r, 2.0 * r, w]),
                         "bottom_scale": 1.0, "top_scale": 1.0,
                         "color": color(0.15, 0.15, 0.15, 1.0) }),
            ],
        ));
    }
    json!({ "deletions": [], "entities": entities })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn body_quaternion_is_zyx() {
        // Yaw 90° maps body x onto world y.
        let q = body_quat(0.0, 0.0, std::f64::consts::FRAC_PI_2);
        let v = rotate(q, [1.0, 0.0, 0.0]);
        assert!((v[0]).abs() < 1e-12 && (v[1] - 1.0).abs() < 1e-12);
        // Pitch then roll compose as Rz Ry Rx: rotate x by pitch 90° gives -z.
        let q = body_quat(0.3, std::f64::consts::FRAC_PI_2, 0.0);
        let v = rotate(q, [1.0, 0.0, 0.0]);
        assert!((v[2] + 1.0).abs() < 1e-12);
    }

    #[test]
    fn stamp_splits_seconds() {
        assert_eq!(stamp(1_500_000_000), json!({"sec": 1, "nsec": 500_000_000}));
    }
}
