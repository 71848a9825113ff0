//! The protobuf messages of one sample, the scene entities, and the geometry of the robot's
//! frames.
//!
//! [`Encoder`] writes each per-sample message into one reused byte buffer. The tests decode
//! every message (naxle's with [`crate::proto::decode`], `/tf` with Foxglove's own type) and
//! compare it with the `serde_json::Value` built the straightforward way.

use foxglove::messages::{
    line_primitive, ArrowPrimitive, Color, CubePrimitive, CylinderPrimitive, LinePrimitive, Point3,
    Pose, Quaternion, SceneEntity, SceneUpdate, Timestamp, Vector3,
};
use naxle_core::{Model, Sample, WheelOutputs};
use naxle_core::{QLayout, VLayout};
#[cfg(test)]
use serde_json::{json, Value};

use crate::proto::Out;

/// `{sec, nsec}` of a time in ns.
#[cfg(test)]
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

#[cfg(test)]
fn quat_json(q: Quat) -> Value {
    json!({ "x": q[0], "y": q[1], "z": q[2], "w": q[3] })
}

#[cfg(test)]
fn vec_json(v: [f64; 3]) -> Value {
    json!({ "x": v[0], "y": v[1], "z": v[2] })
}

/// What the message builders need of a model.
#[derive(Clone, Debug)]
pub(crate) struct Geometry {
    pub n_wheels: usize,
    pub q: QLayout,
    pub v: VLayout,
    pub body_dofs: &'static [usize],
    /// Body-frame contact points `c_j` (MODEL.md v2 §3; the mounts when traction is at them).
    pub contacts: Vec<[f64; 3]>,
    pub wheel_radius: f64,
    pub wheel_width: f64,
    pub body_size: [f64; 3],
}

impl Geometry {
    pub fn new(model: &Model) -> Geometry {
        let contacts = model
            .wheels
            .iter()
            .map(|w| [w.contact.x, w.contact.y, w.contact.z])
            .collect();
        let (lo, hi) = model
            .wheels
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), w| {
                (lo.min(w.mount.x), hi.max(w.mount.x))
            });
        let r = model.wheel_radius;
        let wheel_width = (0.6 * r).min(0.5 * model.half_width).max(1e-3);
        Geometry {
            n_wheels: model.n_wheels,
            q: model.q_layout,
            v: model.v_layout,
            body_dofs: model.body_dofs(),
            contacts,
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

/// The body's orientation and its heading (yaw alone) of configuration `q`.
pub(crate) fn body_frame(q: &[f64]) -> (Quat, Quat) {
    (body_quat(q[3], q[4], q[5]), quat_axis(2, q[5]))
}

/// Translation and rotation of `base_link → wheel_j`; `terrain_height` is `f_j`, the terrain
/// height under the wheel's contact point.
fn wheel_pose(
    g: &Geometry,
    q: &[f64],
    qb: Quat,
    heading: Quat,
    j: usize,
    terrain_height: f64,
) -> ([f64; 3], Quat) {
    // Wheel centre (MODEL.md v2 §3): horizontally at its contact point C_j = r_G + R c_j,
    // vertically at r + f_j (world), relative to G and then in body axes. On flat ground with
    // the traction at the mount (c_j = a_j, f_j = 0) this is v1's `r − z` exactly.
    let p = rotate(qb, g.contacts[j]);
    let centre_world_rel = [p[0], p[1], (g.wheel_radius + terrain_height) - q[2]];
    let local = rotate(conj(qb), centre_world_rel);
    let spin = quat_axis(1, q[g.q.spin + j]);
    let rot = quat_mul(conj(qb), quat_mul(heading, spin));
    (local, rot)
}

/// One output sample, owned: what the writer thread encodes (a copy of a [`Sample`], whose
/// buffers are reused from sample to sample).
#[derive(Clone, Debug, Default)]
pub(crate) struct SampleRecord {
    /// Log time [ns].
    pub ns: u64,
    pub t: f64,
    pub q: Vec<f64>,
    pub v: Vec<f64>,
    pub tau: Vec<f64>,
    pub wheels: WheelOutputs,
    pub kinetic: f64,
    pub potential: f64,
    pub input_work: f64,
    pub dissipated: f64,
    pub balance_residual: f64,
    /// The sensor measurements taken at this sample (`/naxle/sensors/<name>`).
    pub sensors: crate::sensors::Measurements,
}

impl SampleRecord {
    /// Copies `s`, logged at `ns`, with the energy balance against `initial_energy`.
    pub fn fill(&mut self, ns: u64, s: &Sample<'_>, initial_energy: f64) {
        self.ns = ns;
        self.t = s.t;
        for (dst, src) in [
            (&mut self.q, s.q),
            (&mut self.v, s.v),
            (&mut self.tau, s.tau),
        ] {
            dst.clear();
            dst.extend_from_slice(src);
        }
        for (dst, src) in self
            .wheels
            .columns_mut()
            .into_iter()
            .zip(s.wheels.columns())
        {
            dst.clear();
            dst.extend_from_slice(src);
        }
        self.kinetic = s.energy.kinetic;
        self.potential = s.energy.potential;
        self.input_work = s.input_work;
        self.dissipated = s.dissipated;
        self.balance_residual = s.balance_residual(initial_energy);
    }
}

/// Encodes the per-sample messages into reused buffers: naxle's own messages by their specs
/// ([`crate::proto`]), `/tf` as a `foxglove.FrameTransforms` written field by field (every field,
/// so `-0.0` survives; the tests decode it with Foxglove's own type). Nothing is allocated per
/// sample once the buffers have grown.
pub(crate) struct Encoder {
    /// The message being written.
    buf: Vec<u8>,
    /// A nested message being written.
    inner: Vec<u8>,
    /// A message nested in `inner`.
    inner2: Vec<u8>,
    /// Per wheel: its encoded `index`, `axle` and `side` fields.
    wheel_heads: Vec<Vec<u8>>,
    /// Child frame ids `wheel_j`.
    wheel_frames: Vec<String>,
}

/// Tag of the first field after the head (timestamp = 1, t = 2).
const FIRST: u32 = 3;

impl Encoder {
    pub fn new(g: &Geometry) -> Encoder {
        let wheel_heads = (0..g.n_wheels)
            .map(|j| {
                let mut b = Vec::new();
                let mut o = Out(&mut b);
                o.uint(1, j as u32);
                o.uint(2, (j / 2) as u32);
                o.bytes(3, if j % 2 == 0 { b"right" } else { b"left" });
                b
            })
            .collect();
        Encoder {
            buf: Vec::with_capacity(1 << 12),
            inner: Vec::with_capacity(1 << 9),
            inner2: Vec::with_capacity(1 << 7),
            wheel_heads,
            wheel_frames: (0..g.n_wheels).map(|j| format!("wheel_{j}")).collect(),
        }
    }

    fn start(&mut self, r: &SampleRecord) -> Out<'_> {
        self.buf.clear();
        let mut o = Out(&mut self.buf);
        o.stamp(1, r.ns);
        o.double(2, r.t);
        o
    }

    /// `/naxle/body`, fields in [`crate::proto::BODY_FIELDS`] order.
    pub fn body(&mut self, g: &Geometry, r: &SampleRecord) -> &[u8] {
        let q = &r.q;
        let vb = g.body_velocity(&r.v);
        let (sy, cy) = q[5].sin_cos();
        let mut o = self.start(r);
        let speeds = [cy * vb[0] + sy * vb[1], -sy * vb[0] + cy * vb[1]];
        for (tag, x) in (FIRST..).zip(q[..6].iter().chain(&vb).chain(&speeds)) {
            o.double(tag, *x);
        }
        &self.buf
    }

    /// `/naxle/wheels`: per wheel its index, axle, side, the fields of
    /// [`crate::proto::WHEEL_STATE_FIELDS`], then [`WheelOutputs::QUANTITIES`].
    pub fn wheels(&mut self, g: &Geometry, r: &SampleRecord) -> &[u8] {
        let (q, v) = (&r.q, &r.v);
        self.buf.clear();
        let mut o = Out(&mut self.buf);
        o.stamp(1, r.ns);
        o.double(2, r.t);
        for j in 0..g.n_wheels {
            self.inner.clear();
            self.inner.extend_from_slice(&self.wheel_heads[j]);
            let mut w = Out(&mut self.inner);
            let state = [
                r.tau[j],
                q[g.q.spin + j],
                q[g.q.motor + j],
                v[g.v.spin + j],
                v[g.v.motor + j],
                q[g.q.eta + j],
                q[g.q.rho + j],
                q[g.q.height + j],
                g.v.height.map_or(0.0, |h| v[h + j]),
            ];
            let quantities = r.wheels.columns().map(|column| column[j]);
            for (tag, x) in (4..).zip(state.into_iter().chain(quantities)) {
                w.double(tag, x);
            }
            Out(&mut self.buf).bytes(FIRST, &self.inner);
        }
        &self.buf
    }

    /// `/naxle/energy`, fields in [`crate::proto::ENERGY_FIELDS`] order.
    pub fn energy(&mut self, r: &SampleRecord) -> &[u8] {
        let values = [
            r.kinetic,
            r.potential,
            r.kinetic + r.potential,
            r.input_work,
            r.dissipated,
            r.balance_residual,
        ];
        let mut o = self.start(r);
        for (k, x) in values.into_iter().enumerate() {
            o.double(FIRST + k as u32, x);
        }
        &self.buf
    }

    /// Appends one `foxglove.FrameTransform` (field numbers of Foxglove's schema: timestamp 1,
    /// parent 2, child 3, translation 4 (`Vector3` x y z = 1 2 3), rotation 5 (`Quaternion`
    /// x y z w = 1 2 3 4)) to `buf` as field 1 of a `FrameTransforms`.
    fn transform(&mut self, ns: u64, parent: &str, child: &str, t: [f64; 3], r: Quat) {
        self.inner.clear();
        let mut o = Out(&mut self.inner);
        o.stamp(1, ns);
        o.bytes(2, parent.as_bytes());
        o.bytes(3, child.as_bytes());
        self.inner2.clear();
        let mut p = Out(&mut self.inner2);
        for (k, x) in t.into_iter().enumerate() {
            p.double(k as u32 + 1, x);
        }
        Out(&mut self.inner).bytes(4, &self.inner2);
        self.inner2.clear();
        let mut p = Out(&mut self.inner2);
        for (k, x) in r.into_iter().enumerate() {
            p.double(k as u32 + 1, x);
        }
        Out(&mut self.inner).bytes(5, &self.inner2);
        Out(&mut self.buf).bytes(1, &self.inner);
    }

    /// `/tf`: one `foxglove.FrameTransforms` with `world → base_link` and `base_link → wheel_j`
    /// for every wheel (the wheel centre over its contact point, at `r + f_j`).
    pub fn transforms(&mut self, g: &Geometry, r: &SampleRecord) -> &[u8] {
        let q = &r.q;
        let (qb, heading) = body_frame(q);
        self.buf.clear();
        self.transform(r.ns, "world", "base_link", [q[0], q[1], q[2]], qb);
        for j in 0..g.n_wheels {
            let f = r.wheels.terrain_height[j];
            let (t, rot) = wheel_pose(g, q, qb, heading, j, f);
            let frame = std::mem::take(&mut self.wheel_frames[j]);
            self.transform(r.ns, "base_link", &frame, t, rot);
            self.wheel_frames[j] = frame;
        }
        &self.buf
    }
}

fn fox_stamp(ns: u64) -> Option<Timestamp> {
    // Saturates past 2106: a simulated time that large is no timestamp anyway.
    let sec = u32::try_from(ns / 1_000_000_000).unwrap_or(u32::MAX);
    Some(Timestamp::new(sec, (ns % 1_000_000_000) as u32))
}

fn fox_vec(v: [f64; 3]) -> Option<Vector3> {
    Some(Vector3 {
        x: v[0],
        y: v[1],
        z: v[2],
    })
}

fn fox_pose(p: [f64; 3], q: Quat) -> Option<Pose> {
    Some(Pose {
        position: fox_vec(p),
        orientation: Some(Quaternion {
            x: q[0],
            y: q[1],
            z: q[2],
            w: q[3],
        }),
    })
}

pub(crate) fn fox_color(r: f64, g: f64, b: f64, a: f64) -> Option<Color> {
    Some(Color { r, g, b, a })
}

/// A scene entity with everything but its primitives.
pub(crate) fn fox_entity(ns: u64, id: &str, frame: &str, frame_locked: bool) -> SceneEntity {
    SceneEntity {
        timestamp: fox_stamp(ns),
        frame_id: frame.into(),
        id: id.into(),
        lifetime: Some(foxglove::messages::Duration::new(0, 0)),
        frame_locked,
        ..Default::default()
    }
}

/// `/scene`, written once per run: the body (a box in `base_link`) and the wheels (a cylinder
/// and a marker box in `wheel_j`), frame-locked, with no lifetime, so Foxglove moves them with
/// `/tf`.
pub(crate) fn scene(g: &Geometry, ns: u64) -> SceneUpdate {
    const ID: Quat = [0.0, 0.0, 0.0, 1.0];
    let mut body = fox_entity(ns, "body", "base_link", true);
    body.cubes.push(CubePrimitive {
        pose: fox_pose([0.0; 3], ID),
        size: fox_vec(g.body_size),
        color: fox_color(0.2, 0.45, 0.8, 0.8),
    });
    let mut entities = vec![body];
    // Foxglove cylinders run along z; the wheel axle is y.
    let axle = quat_axis(0, std::f64::consts::FRAC_PI_2);
    let (r, w) = (g.wheel_radius, g.wheel_width);
    for j in 0..g.n_wheels {
        let frame = format!("wheel_{j}");
        let mut e = fox_entity(ns, &frame, &frame, true);
        e.cubes.push(CubePrimitive {
            pose: fox_pose([0.0; 3], ID),
            size: fox_vec([1.9 * r, 1.05 * w, 0.25 * r]),
            color: fox_color(0.9, 0.6, 0.1, 1.0),
        });
        e.cylinders.push(CylinderPrimitive {
            pose: fox_pose([0.0; 3], axle),
            size: fox_vec([2.0 * r, 2.0 * r, w]),
            bottom_scale: 1.0,
            top_scale: 1.0,
            color: fox_color(0.15, 0.15, 0.15, 1.0),
        });
        entities.push(e);
    }
    SceneUpdate {
        deletions: vec![],
        entities,
    }
}

/// One segment of `/naxle/trail`: the path of `G` from `from` to `to`, an entity of its own
/// (`trail_<k>`, in `world`, no lifetime), so that the trail costs O(1) per update.
pub(crate) fn trail_segment(ns: u64, k: u64, from: [f64; 3], to: [f64; 3]) -> SceneUpdate {
    let mut e = fox_entity(ns, &format!("trail_{k}"), "world", false);
    let point = |p: [f64; 3]| Point3 {
        x: p[0],
        y: p[1],
        z: p[2],
    };
    e.lines.push(LinePrimitive {
        r#type: line_primitive::Type::LineStrip as i32,
        pose: fox_pose([0.0; 3], [0.0, 0.0, 0.0, 1.0]),
        thickness: 3.0,
        scale_invariant: true,
        points: vec![point(from), point(to)],
        color: fox_color(0.95, 0.3, 0.2, 1.0),
        ..Default::default()
    });
    SceneUpdate {
        deletions: vec![],
        entities: vec![e],
    }
}

/// Metres of arrow per newton of `/naxle/forces` (`1 / scale` newtons draw 1 m).
pub(crate) fn force_scale(model_weight: f64) -> f64 {
    // The robot's weight draws 0.5 m.
    if model_weight.is_finite() && model_weight > 0.0 {
        0.5 / model_weight
    } else {
        1e-3
    }
}

/// `/naxle/forces`: the horizontal traction force `(F_x, F_y)` of every wheel as an arrow at
/// its contact point, in `base_link` (frame-locked: it moves with the body between updates),
/// `scale` metres per newton; one entity `forces`, replaced by each update.
pub(crate) fn forces(g: &Geometry, ns: u64, r: &SampleRecord, scale: f64) -> SceneUpdate {
    let mut e = fox_entity(ns, "forces", "base_link", true);
    for j in 0..g.n_wheels {
        let (fx, fy) = (r.wheels.force_x[j], r.wheels.force_y[j]);
        let len = (fx.hypot(fy) * scale).min(5.0);
        if !len.is_finite() || len < 1e-4 {
            continue;
        }
        let yaw = fy.atan2(fx);
        e.arrows.push(ArrowPrimitive {
            pose: fox_pose(g.contacts[j], quat_axis(2, yaw)),
            shaft_length: 0.8 * len,
            shaft_diameter: 0.01,
            head_length: 0.2 * len,
            head_diameter: 0.03,
            color: fox_color(0.1, 0.8, 0.3, 1.0),
        });
    }
    SceneUpdate {
        deletions: vec![],
        entities: vec![e],
    }
}

#[cfg(test)]
mod reference {
    //! The messages built as `serde_json::Value`s, the straightforward way (the encoder's first
    //! form), to check [`super::Encoder`] against.
    use super::*;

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
                let mut entry = json!({
                    "index": j, "axle": j / 2, "side": if j % 2 == 0 { "right" } else { "left" },
                    "tau": s.tau[j],
                    "theta_w": q[g.q.spin + j], "theta_m": q[g.q.motor + j],
                    "theta_w_dot": v[g.v.spin + j], "theta_m_dot": v[g.v.motor + j],
                    "eta": q[g.q.eta + j], "rho": q[g.q.rho + j], "h": q[g.q.height + j],
                    "h_dot": g.v.height.map(|h| v[h + j]).unwrap_or(0.0),
                });
                let entry = entry.as_object_mut().expect("an object");
                for (quantity, values) in WheelOutputs::QUANTITIES.iter().zip(w.columns()) {
                    entry.insert(quantity.name.into(), json!(values[j]));
                }
                Value::Object(std::mem::take(entry))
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
        for (j, c) in g.contacts.iter().enumerate() {
            // Wheel centre (MODEL.md v2 §3): horizontally at the contact point, vertically at
            // r + f_j in the world.
            let p = rotate(qb, *c);
            let f = s.wheels.terrain_height[j];
            let centre_world_rel = [p[0], p[1], (g.wheel_radius + f) - q[2]];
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
    fn the_scene_has_the_body_and_every_wheel_frame_locked() {
        let model = Model::preset("paper").unwrap();
        let g = Geometry::new(&model);
        let s = scene(&g, 5);
        let ids: Vec<&str> = s.entities.iter().map(|e| e.id.as_str()).collect();
        assert_eq!(ids, ["body", "wheel_0", "wheel_1", "wheel_2", "wheel_3"]);
        assert!(s.entities.iter().all(|e| e.frame_locked));
        assert_eq!(s.entities[3].frame_id, "wheel_2");
        let t = trail_segment(9, 4, [0.0; 3], [1.0, 2.0, 3.0]);
        assert_eq!(t.entities[0].id, "trail_4");
        assert_eq!(t.entities[0].lines[0].points[1].y, 2.0);
    }

    #[test]
    fn force_arrows_point_along_the_traction_force() {
        let model = Model::preset("paper").unwrap();
        let g = Geometry::new(&model);
        let mut r = SampleRecord::default();
        let w = g.n_wheels;
        for c in r.wheels.columns_mut() {
            *c = vec![0.0; w];
        }
        r.wheels.force_x = vec![10.0, 0.0, -10.0, 0.0];
        r.wheels.force_y = vec![0.0, 10.0, 0.0, 0.0];
        let f = forces(&g, 0, &r, 0.01);
        let arrows = &f.entities[0].arrows;
        assert_eq!(arrows.len(), 3, "no arrow for a zero force");
        for (a, (fx, fy)) in arrows.iter().zip([(10.0, 0.0), (0.0, 10.0), (-10.0, 0.0)]) {
            let o = a.pose.unwrap().orientation.unwrap();
            let dir = rotate([o.x, o.y, o.z, o.w], [1.0, 0.0, 0.0]);
            assert!((dir[0] - fx / 10.0).abs() < 1e-12 && (dir[1] - fy / 10.0).abs() < 1e-12);
            assert!((a.shaft_length + a.head_length - 0.1).abs() < 1e-12);
        }
        assert_eq!(
            arrows[0].pose.unwrap().position.unwrap().x,
            g.contacts[0][0]
        );
    }

    #[test]
    fn stamp_splits_seconds() {
        assert_eq!(stamp(1_500_000_000), json!({"sec": 1, "nsec": 500_000_000}));
    }

    /// Deterministic awkward numbers: ordinary values of every magnitude, integers, signed
    /// zeros, subnormals, extremes, NaN and infinities.
    fn values(seed: u64, n: usize) -> Vec<f64> {
        const SPECIAL: [f64; 10] = [
            0.0,
            -0.0,
            1.0,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::MIN_POSITIVE / 3.0,
            f64::MAX,
            -1e-300,
            0.1,
        ];
        let mut x = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
        (0..n)
            .map(|k| {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                if k % 7 == 3 {
                    SPECIAL[(x % SPECIAL.len() as u64) as usize]
                } else {
                    let mantissa = (x >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
                    mantissa * 10f64.powi((x % 41) as i32 - 20)
                }
            })
            .collect()
    }

    fn check(model: &Model, seed: u64) {
        let g = Geometry::new(model);
        let (nq, nv, w) = (model.nq, model.nv, g.n_wheels);
        let mut q = values(seed, nq);
        // Keep the pose finite so the transforms are not all NaN (NaN is checked elsewhere).
        for x in &mut q[..6] {
            if !x.is_finite() {
                *x = 0.25;
            }
        }
        let v = values(seed + 1, nv);
        let tau = values(seed + 2, w);
        let vdot = vec![0.0; nv];
        let mut wheels = naxle_core::WheelOutputs::default();
        for (k, column) in wheels.columns_mut().into_iter().enumerate() {
            *column = values(seed + 10 + k as u64, w);
        }
        let e = values(seed + 30, 6);
        let s = Sample {
            t: e[0].abs(),
            q: &q,
            v: &v,
            vdot: &vdot,
            tau: &tau,
            wheels: &wheels,
            energy: naxle_core::Energy {
                kinetic: e[1],
                potential: e[2],
                dissipation: 0.0,
            },
            power: naxle_core::Power::default(),
            input_work: e[3],
            dissipated: e[4],
        };
        let e0 = e[5];
        let ns = 1_234_567_890_123 + seed;
        let mut r = SampleRecord::default();
        r.fill(ns, &s, e0);
        let decode = |spec: &crate::proto::Spec, bytes: &[u8]| -> Value {
            crate::proto::decode(spec, bytes).unwrap_or_else(|err| panic!("{err}"))
        };
        let mut enc = Encoder::new(&g);
        assert_eq!(
            decode(crate::proto::body(), enc.body(&g, &r)),
            reference::body(&g, ns, &s)
        );
        assert_eq!(
            decode(crate::proto::wheels(), enc.wheels(&g, &r)),
            reference::wheels(&g, ns, &s)
        );
        assert_eq!(
            decode(crate::proto::energy(), enc.energy(&r)),
            reference::energy(ns, &s, e0)
        );
        let tf =
            <foxglove::messages::FrameTransforms as prost::Message>::decode(enc.transforms(&g, &r))
                .unwrap();
        assert_eq!(
            serde_json::to_value(&tf).unwrap(),
            json!({ "transforms": reference::transforms(&g, ns, &s) })
        );
        // The translation of every transform, bit for bit too.
        for (k, t) in tf.transforms.iter().enumerate() {
            let want = reference::transforms(&g, ns, &s)[k]["translation"].clone();
            let got = t.translation.unwrap();
            for (axis, x) in [("x", got.x), ("y", got.y), ("z", got.z)] {
                if let Some(w) = want[axis].as_f64() {
                    assert_eq!(x.to_bits(), w.to_bits(), "transform {k} {axis}");
                }
            }
        }
    }

    /// `R = Rz(ψ) Ry(θ) Rx(φ)` as a matrix, written out (independent of the quaternions).
    fn rotation(roll: f64, pitch: f64, yaw: f64) -> [[f64; 3]; 3] {
        let (sf, cf) = roll.sin_cos();
        let (st, ct) = pitch.sin_cos();
        let (sp, cp) = yaw.sin_cos();
        [
            [cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf],
            [sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf],
            [-st, ct * sf, ct * cf],
        ]
    }

    fn apply(r: &[[f64; 3]; 3], v: [f64; 3]) -> [f64; 3] {
        [0, 1, 2].map(|i| r[i][0] * v[0] + r[i][1] * v[1] + r[i][2] * v[2])
    }

    fn poses(seed: u64, model: &Model) -> Vec<f64> {
        let mut q = values(seed, model.nq);
        let pose = values(seed + 100, 6);
        for (k, x) in pose.iter().enumerate() {
            // A finite pose with angles within ±0.5 rad.
            let x = if x.is_finite() {
                x.clamp(-1e3, 1e3)
            } else {
                0.1
            };
            q[k] = if k >= 3 { 0.5 * x.sin() } else { x };
        }
        q
    }

    #[test]
    fn on_flat_ground_with_traction_at_the_mount_the_wheel_frames_are_v1s() {
        let mut config = naxle_core::RobotConfig::preset("paper").unwrap();
        config.traction_point = naxle_core::TractionPoint::Mount;
        let model = Model::new(&config).unwrap();
        let g = Geometry::new(&model);
        for seed in 0..200 {
            let q = poses(seed, &model);
            let (qb, heading) = body_frame(&q);
            for (j, w) in model.wheels.iter().enumerate() {
                // v1: under its mount, at height r above the plane z = 0.
                let p = rotate(qb, [w.mount.x, w.mount.y, w.mount.z]);
                let local = rotate(conj(qb), [p[0], p[1], g.wheel_radius - q[2]]);
                let rot = quat_mul(conj(qb), quat_mul(heading, quat_axis(1, q[g.q.spin + j])));
                let (t, r) = wheel_pose(&g, &q, qb, heading, j, 0.0);
                assert_eq!(t.map(f64::to_bits), local.map(f64::to_bits), "seed {seed}");
                assert_eq!(r.map(f64::to_bits), rot.map(f64::to_bits), "seed {seed}");
            }
        }
    }

    #[test]
    fn the_wheel_centre_is_over_the_contact_point_at_r_plus_f() {
        let config = naxle_core::RobotConfig::preset("paper").unwrap();
        let model = Model::new(&config).unwrap();
        assert!(!model.traction_at_mount);
        let g = Geometry::new(&model);
        for seed in 0..200 {
            let q = poses(seed, &model);
            let (qb, heading) = body_frame(&q);
            let rm = rotation(q[3], q[4], q[5]);
            for (j, w) in model.wheels.iter().enumerate() {
                assert!(
                    w.contact.z < w.mount.z,
                    "the contact point is below the mount"
                );
                let f = 0.01 * (seed as f64 - 100.0) + 0.001 * j as f64;
                let (t, _) = wheel_pose(&g, &q, qb, heading, j, f);
                // base_link → world: r_G + R t.
                let rt = apply(&rm, t);
                let centre = [q[0] + rt[0], q[1] + rt[1], q[2] + rt[2]];
                let rc = apply(&rm, [w.contact.x, w.contact.y, w.contact.z]);
                let tol = 1e-9 * (1.0 + q[0].abs().max(q[1].abs()).max(q[2].abs()));
                assert!((centre[0] - (q[0] + rc[0])).abs() < tol, "seed {seed}");
                assert!((centre[1] - (q[1] + rc[1])).abs() < tol, "seed {seed}");
                assert!(
                    (centre[2] - (g.wheel_radius + f)).abs() < tol,
                    "seed {seed}"
                );
            }
        }
    }

    #[test]
    fn encoded_messages_equal_the_value_built_ones() {
        let mut config = naxle_core::RobotConfig::preset("paper").unwrap();
        let model = Model::new(&config).unwrap();
        for seed in 0..50 {
            check(&model, seed);
        }
        config.axles = vec![0.3, 0.1, -0.1, -0.3];
        config.suspension = naxle_core::SuspensionKind::Rigid;
        let rigid = Model::new(&config).unwrap();
        assert!(rigid.v_layout.height.is_none());
        for seed in 0..50 {
            check(&rigid, seed);
        }
    }
}
