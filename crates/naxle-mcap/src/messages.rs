//! The JSON messages of one sample, and the geometry of the robot's frames.
//!
//! [`Encoder`] writes each message straight into one reused byte buffer: numbers go through
//! serde_json's own formatter (shortest round-trip floats, `null` for NaN and infinities, exactly
//! what `serde_json::to_vec` of the equivalent `Value` writes), and every constant part — keys,
//! frame ids, the whole `/scene` apart from its timestamps — is serialized once, by serde_json,
//! when the recorder is created. The tests check every message against the `serde_json::Value`
//! built the straightforward way.

use naxle_core::{Model, Sample, WheelOutputs};
use naxle_core::{QLayout, VLayout};
use serde_json::ser::{CompactFormatter, Formatter};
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
            nq: model.nq,
            nv: model.nv,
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

/// Appends `x` as serde_json writes an `f64`: shortest round-trip form, `null` when not finite.
#[inline]
fn num(buf: &mut Vec<u8>, x: f64) {
    if x.is_finite() {
        // Writing into a `Vec` cannot fail.
        let _ = CompactFormatter.write_f64(buf, x);
    } else {
        buf.extend_from_slice(b"null");
    }
}

#[inline]
fn uint(buf: &mut Vec<u8>, n: u64) {
    let _ = CompactFormatter.write_u64(buf, n);
}

/// Appends `key` (a pre-quoted `,"name":`) and the number `x`.
#[inline]
fn field(buf: &mut Vec<u8>, key: &[u8], x: f64) {
    buf.extend_from_slice(key);
    num(buf, x);
}

fn vec3(buf: &mut Vec<u8>, v: [f64; 3]) {
    field(buf, b"{\"x\":", v[0]);
    field(buf, b",\"y\":", v[1]);
    field(buf, b",\"z\":", v[2]);
    buf.push(b'}');
}

fn quat(buf: &mut Vec<u8>, q: Quat) {
    field(buf, b"{\"x\":", q[0]);
    field(buf, b",\"y\":", q[1]);
    field(buf, b",\"z\":", q[2]);
    field(buf, b",\"w\":", q[3]);
    buf.push(b'}');
}

/// An object serialized by serde_json, without its closing brace (so that fields can follow).
fn open_object(value: &Value) -> Vec<u8> {
    let mut bytes = serde_json::to_vec(value).expect("a JSON value serializes");
    assert_eq!(bytes.pop(), Some(b'}'));
    bytes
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

/// Writes the messages of a sample into one reused buffer (see the module docs).
///
/// [`Encoder::begin`] formats `t`, `q`, `v` and `tau` once; the messages that repeat them (the
/// body pose and rates, the per-wheel angles, travels and rates, the base transform) copy the
/// formatted text instead of formatting the number again.
pub(crate) struct Encoder {
    /// The message being written.
    buf: Vec<u8>,
    /// `{"timestamp":{"sec":…,"nsec":…},"t":…` of the current sample.
    head: Vec<u8>,
    /// Length of the `{"timestamp":{…}` part of `head`.
    stamp_len: usize,
    /// `q`, `v`, `tau` of the current sample, formatted and comma-separated, in that order.
    nums: Vec<u8>,
    /// Where each entry of `nums` lies: `q` at `0..nq`, `v` at `nq..nq+nv`, `tau` after.
    spans: Vec<(u32, u32)>,
    nq: usize,
    nv: usize,
    /// Entry of `nums` holding the body velocity of each of the six dofs (`None`: zero).
    body_v: [Option<usize>; 6],
    /// Per wheel: `{"axle":…,"index":…,"side":"…","tau":`.
    wheel_heads: Vec<Vec<u8>>,
    /// `,"<name>":` of every per-wheel quantity, in [`WheelOutputs::QUANTITIES`] order.
    wheel_keys: Vec<Vec<u8>>,
    /// Per transform (base, then wheels): `,"child_frame_id":…,"parent_frame_id":…,"translation":`.
    tf_heads: Vec<Vec<u8>>,
    /// Per scene entity: the entity without its timestamp and opening brace.
    scene_entities: Vec<Vec<u8>>,
}

/// Appends `key` and the already formatted number `k` of `nums`.
#[inline]
fn cached(buf: &mut Vec<u8>, key: &[u8], nums: &[u8], spans: &[(u32, u32)], k: usize) {
    let (a, b) = spans[k];
    buf.extend_from_slice(key);
    buf.extend_from_slice(&nums[a as usize..b as usize]);
}

/// Appends the entries `range` of `nums` as a JSON array (one copy: they are comma-separated).
fn cached_array(
    buf: &mut Vec<u8>,
    nums: &[u8],
    spans: &[(u32, u32)],
    range: std::ops::Range<usize>,
) {
    buf.push(b'[');
    if !range.is_empty() {
        let (a, b) = (spans[range.start].0, spans[range.end - 1].1);
        buf.extend_from_slice(&nums[a as usize..b as usize]);
    }
    buf.push(b']');
}

impl Encoder {
    pub fn new(g: &Geometry) -> Encoder {
        let wheel_heads = (0..g.n_wheels)
            .map(|j| {
                let mut b = open_object(&json!({
                    "index": j, "axle": j / 2, "side": if j % 2 == 0 { "right" } else { "left" },
                }));
                b.extend_from_slice(b",\"tau\":");
                b
            })
            .collect();
        let tf_head = |parent: &str, child: &str| {
            let mut b = open_object(&json!({ "parent_frame_id": parent, "child_frame_id": child }));
            b[0] = b',';
            b.extend_from_slice(b",\"translation\":");
            b
        };
        let mut tf_heads = vec![tf_head("world", "base_link")];
        tf_heads.extend((0..g.n_wheels).map(|j| tf_head("base_link", &format!("wheel_{j}"))));
        let template = scene(g, 0);
        let scene_entities = template["entities"]
            .as_array()
            .expect("entities")
            .iter()
            .map(|e| {
                let mut e = e.clone();
                e.as_object_mut().expect("an entity").remove("timestamp");
                let mut b = serde_json::to_vec(&e).expect("a JSON value serializes");
                b.remove(0);
                b
            })
            .collect();
        let mut body_v = [None; 6];
        for (k, &dof) in g.body_dofs.iter().enumerate() {
            body_v[dof] = Some(g.nq + k);
        }
        let n = g.nq + g.nv + g.n_wheels;
        Encoder {
            buf: Vec::with_capacity(1 << 14),
            head: Vec::with_capacity(96),
            stamp_len: 0,
            nums: Vec::with_capacity(32 * n),
            spans: Vec::with_capacity(n),
            nq: g.nq,
            nv: g.nv,
            body_v,
            wheel_heads,
            wheel_keys: WheelOutputs::QUANTITIES
                .iter()
                .map(|q| format!(",\"{}\":", q.name).into_bytes())
                .collect(),
            tf_heads,
            scene_entities,
        }
    }

    /// Starts sample `s` at `ns` (its timestamp): formats its time, `q`, `v` and `tau`.
    pub fn begin(&mut self, ns: u64, s: &Sample<'_>) {
        let h = &mut self.head;
        h.clear();
        h.extend_from_slice(b"{\"timestamp\":{\"sec\":");
        uint(h, ns / 1_000_000_000);
        h.extend_from_slice(b",\"nsec\":");
        uint(h, ns % 1_000_000_000);
        h.push(b'}');
        self.stamp_len = h.len();
        field(h, b",\"t\":", s.t);
        self.nums.clear();
        self.spans.clear();
        for &x in s.q.iter().chain(s.v).chain(s.tau) {
            if !self.nums.is_empty() {
                self.nums.push(b',');
            }
            let a = self.nums.len() as u32;
            num(&mut self.nums, x);
            self.spans.push((a, self.nums.len() as u32));
        }
    }

    fn start(&mut self, with_t: bool) {
        self.buf.clear();
        let head = if with_t {
            &self.head[..]
        } else {
            &self.head[..self.stamp_len]
        };
        self.buf.extend_from_slice(head);
    }

    /// `/naxle/state`.
    pub fn state(&mut self) -> &[u8] {
        self.start(true);
        let (nq, nv) = (self.nq, self.nv);
        let Encoder {
            buf, nums, spans, ..
        } = self;
        buf.extend_from_slice(b",\"q\":");
        cached_array(buf, nums, spans, 0..nq);
        buf.extend_from_slice(b",\"v\":");
        cached_array(buf, nums, spans, nq..nq + nv);
        buf.extend_from_slice(b",\"tau\":");
        cached_array(buf, nums, spans, nq + nv..spans.len());
        buf.push(b'}');
        buf
    }

    /// `/naxle/body`.
    pub fn body(&mut self, g: &Geometry, s: &Sample<'_>) -> &[u8] {
        let q = s.q;
        let vb = g.body_velocity(s.v);
        let (sy, cy) = q[5].sin_cos();
        self.start(true);
        let Encoder {
            buf: b,
            nums,
            spans,
            body_v,
            ..
        } = self;
        const POSE: [&[u8]; 6] = [
            b",\"x\":",
            b",\"y\":",
            b",\"z\":",
            b",\"roll\":",
            b",\"pitch\":",
            b",\"yaw\":",
        ];
        const RATES: [&[u8]; 6] = [
            b",\"x_dot\":",
            b",\"y_dot\":",
            b",\"z_dot\":",
            b",\"roll_dot\":",
            b",\"pitch_dot\":",
            b",\"yaw_dot\":",
        ];
        for (k, key) in POSE.iter().enumerate() {
            cached(b, key, nums, spans, k);
        }
        for (k, key) in RATES.iter().enumerate() {
            match body_v[k] {
                Some(i) => cached(b, key, nums, spans, i),
                None => field(b, key, vb[k]),
            }
        }
        field(b, b",\"forward_speed\":", cy * vb[0] + sy * vb[1]);
        field(b, b",\"lateral_speed\":", -sy * vb[0] + cy * vb[1]);
        b.push(b'}');
        b
    }

    /// `/naxle/wheels`.
    pub fn wheels(&mut self, g: &Geometry, s: &Sample<'_>) -> &[u8] {
        let w = s.wheels;
        self.start(true);
        let nq = self.nq;
        let tau0 = nq + self.nv;
        let Encoder {
            buf: b,
            nums,
            spans,
            wheel_heads,
            wheel_keys,
            ..
        } = self;
        b.extend_from_slice(b",\"wheels\":[");
        for j in 0..g.n_wheels {
            if j > 0 {
                b.push(b',');
            }
            b.extend_from_slice(&wheel_heads[j]);
            cached(b, b"", nums, spans, tau0 + j);
            cached(b, b",\"theta_w\":", nums, spans, g.q.spin + j);
            cached(b, b",\"theta_m\":", nums, spans, g.q.motor + j);
            cached(b, b",\"theta_w_dot\":", nums, spans, nq + g.v.spin + j);
            cached(b, b",\"theta_m_dot\":", nums, spans, nq + g.v.motor + j);
            cached(b, b",\"eta\":", nums, spans, g.q.eta + j);
            cached(b, b",\"rho\":", nums, spans, g.q.rho + j);
            cached(b, b",\"h\":", nums, spans, g.q.height + j);
            match g.v.height {
                Some(h) => cached(b, b",\"h_dot\":", nums, spans, nq + h + j),
                None => field(b, b",\"h_dot\":", 0.0),
            }
            for (key, values) in wheel_keys.iter().zip(w.columns()) {
                field(b, key, values[j]);
            }
            b.push(b'}');
        }
        b.extend_from_slice(b"]}");
        b
    }

    /// `/naxle/energy`.
    pub fn energy(&mut self, s: &Sample<'_>, initial_energy: f64) -> &[u8] {
        let e = s.energy;
        self.start(true);
        let b = &mut self.buf;
        field(b, b",\"kinetic\":", e.kinetic);
        field(b, b",\"potential\":", e.potential);
        field(b, b",\"total\":", e.kinetic + e.potential);
        field(b, b",\"input_work\":", s.input_work);
        field(b, b",\"dissipated\":", s.dissipated);
        field(
            b,
            b",\"balance_residual\":",
            s.balance_residual(initial_energy),
        );
        b.push(b'}');
        b
    }

    /// `/tf`, `world → base_link`; `qb` from [`body_frame`].
    pub fn base_transform(&mut self, qb: Quat) -> &[u8] {
        self.start(false);
        let Encoder {
            buf: b,
            nums,
            spans,
            tf_heads,
            ..
        } = self;
        b.extend_from_slice(&tf_heads[0]);
        cached(b, b"{\"x\":", nums, spans, 0);
        cached(b, b",\"y\":", nums, spans, 1);
        cached(b, b",\"z\":", nums, spans, 2);
        b.extend_from_slice(b"},\"rotation\":");
        quat(b, qb);
        b.push(b'}');
        b
    }

    /// `/tf`, `base_link → wheel_j`; `qb` and `heading` from [`body_frame`], `terrain_height`
    /// the terrain height `f_j` under the wheel's contact point.
    pub fn wheel_transform(
        &mut self,
        g: &Geometry,
        q: &[f64],
        (qb, heading): (Quat, Quat),
        j: usize,
        terrain_height: f64,
    ) -> &[u8] {
        let (t, r) = wheel_pose(g, q, qb, heading, j, terrain_height);
        self.start(false);
        let b = &mut self.buf;
        b.extend_from_slice(&self.tf_heads[1 + j]);
        vec3(b, t);
        b.extend_from_slice(b",\"rotation\":");
        quat(b, r);
        b.push(b'}');
        b
    }

    /// `/scene`: constant apart from its timestamps.
    pub fn scene(&mut self) -> &[u8] {
        let Encoder {
            buf,
            head,
            stamp_len,
            scene_entities,
            ..
        } = self;
        buf.clear();
        buf.extend_from_slice(b"{\"deletions\":[],\"entities\":[");
        for (k, rest) in scene_entities.iter().enumerate() {
            if k > 0 {
                buf.push(b',');
            }
            buf.extend_from_slice(&head[..*stamp_len]);
            buf.push(b',');
            buf.extend_from_slice(rest);
        }
        buf.extend_from_slice(b"]}");
        buf
    }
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

/// (The template of [`Encoder::scene`]; the tests compare it with every `/scene` message.)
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
mod reference {
    //! The messages built as `serde_json::Value`s, the straightforward way (the encoder's first
    //! form), to check [`super::Encoder`] against.
    use super::*;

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
        let (nq, nv, w) = (g.nq, g.nv, g.n_wheels);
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
        let parse = |bytes: &[u8]| -> Value {
            serde_json::from_slice(bytes)
                .unwrap_or_else(|err| panic!("{err}: {}", String::from_utf8_lossy(bytes)))
        };
        let mut enc = Encoder::new(&g);
        enc.begin(ns, &s);
        assert_eq!(parse(enc.state()), reference::state(ns, &s));
        assert_eq!(parse(enc.body(&g, &s)), reference::body(&g, ns, &s));
        assert_eq!(parse(enc.wheels(&g, &s)), reference::wheels(&g, ns, &s));
        assert_eq!(parse(enc.energy(&s, e0)), reference::energy(ns, &s, e0));
        let tfs = reference::transforms(&g, ns, &s);
        let frame = body_frame(s.q);
        assert_eq!(parse(enc.base_transform(frame.0)), tfs[0]);
        for j in 0..w {
            let f = s.wheels.terrain_height[j];
            assert_eq!(parse(enc.wheel_transform(&g, s.q, frame, j, f)), tfs[1 + j]);
        }
        assert_eq!(parse(enc.scene()), scene(&g, ns));
        // Bit for bit, signed zeros included (`Value` equality compares -0.0 == 0.0).
        let state: Value = parse(enc.state());
        let bits = |key: &str| -> Vec<Option<u64>> {
            state[key]
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().map(f64::to_bits))
                .collect()
        };
        let expect = |xs: &[f64]| -> Vec<Option<u64>> {
            xs.iter()
                .map(|x| x.is_finite().then(|| x.to_bits()))
                .collect()
        };
        assert_eq!(bits("q"), expect(s.q));
        assert_eq!(bits("v"), expect(s.v));
        assert_eq!(bits("tau"), expect(s.tau));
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
