//! Prototype for naxle issue 14: write N samples of /tf (FrameTransforms, 5 transforms),
//! /naxle/wheels (derived protobuf) and /naxle/state (derived protobuf) through
//! (i) the foxglove SDK's McapWriter and (ii) the plain `mcap` crate with foxglove encoding,
//! and (iii) (ii) on a writer thread behind a bounded queue.
//!
//! Data: `synthetic` (the brief: 4 wheels x 14 f64, state of 30 f64) or `real` (paper case 1
//! recorded by naxle v1 JSON: 4 wheels x 26 fields, state of 48 f64, plus /naxle/body and
//! /naxle/energy).
//!
//! Usage: bench <synthetic|real> <out_dir> [reps]

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::sync::mpsc::sync_channel;
use std::time::Instant;

use foxglove::messages::{FrameTransform, FrameTransforms, Quaternion, Timestamp, Vector3};
use foxglove::{Encode, FoxgloveError, Schema};

// ---------------------------------------------------------------------------------------------
// naxle's own messages, derived.

/// Synthetic wheel: the 14 `WheelOutputs::QUANTITIES`, in that order.
#[derive(foxglove::Encode, Clone, Default)]
pub struct Wheel {
    pub normal_load: f64,
    pub slip_ratio: f64,
    pub slip_angle: f64,
    pub slip_velocity: f64,
    pub longitudinal_slip: f64,
    pub lateral_slip: f64,
    pub force_x: f64,
    pub force_y: f64,
    pub rolling_moment: f64,
    pub rho_dot: f64,
    pub eta_dot: f64,
    pub upper_compression: f64,
    pub lower_compression: f64,
    pub terrain_height: f64,
}

#[derive(foxglove::Encode, Clone, Default)]
pub struct Wheels {
    pub timestamp: Timestamp,
    pub t: f64,
    pub wheels: Vec<Wheel>,
}

/// The v1 wheel record, all 26 fields (index, axle, side, 9 state-derived, 14 quantities).
#[derive(foxglove::Encode, Clone, Default)]
pub struct FullWheel {
    pub index: u32,
    pub axle: u32,
    pub side: &'static str,
    pub tau: f64,
    pub theta_w: f64,
    pub theta_m: f64,
    pub theta_w_dot: f64,
    pub theta_m_dot: f64,
    pub eta: f64,
    pub rho: f64,
    pub h: f64,
    pub h_dot: f64,
    pub longitudinal_slip: f64,
    pub lateral_slip: f64,
    pub normal_load: f64,
    pub slip_ratio: f64,
    pub slip_angle: f64,
    pub slip_velocity: f64,
    pub force_x: f64,
    pub force_y: f64,
    pub rolling_moment: f64,
    pub rho_dot: f64,
    pub eta_dot: f64,
    pub upper_compression: f64,
    pub lower_compression: f64,
    pub terrain_height: f64,
}

#[derive(foxglove::Encode, Clone, Default)]
pub struct FullWheels {
    pub timestamp: Timestamp,
    pub t: f64,
    pub wheels: Vec<FullWheel>,
}

#[derive(foxglove::Encode, Clone, Default)]
pub struct State {
    pub timestamp: Timestamp,
    pub t: f64,
    pub q: Vec<f64>,
    pub v: Vec<f64>,
    pub tau: Vec<f64>,
}

#[derive(foxglove::Encode, Clone, Default)]
pub struct Body {
    pub timestamp: Timestamp,
    pub t: f64,
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub roll: f64,
    pub pitch: f64,
    pub yaw: f64,
    pub x_dot: f64,
    pub y_dot: f64,
    pub z_dot: f64,
    pub roll_dot: f64,
    pub pitch_dot: f64,
    pub yaw_dot: f64,
    pub forward_speed: f64,
    pub lateral_speed: f64,
}

#[derive(foxglove::Encode, Clone, Default)]
pub struct Energy {
    pub timestamp: Timestamp,
    pub t: f64,
    pub kinetic: f64,
    pub potential: f64,
    pub total: f64,
    pub input_work: f64,
    pub dissipated: f64,
    pub balance_residual: f64,
}

// ---------------------------------------------------------------------------------------------
// Renaming the derived schema's package: the derive names a struct `Wheels` `wheels.Wheels`
// (package = lowercased struct name, not configurable); naxle's v1 files say `naxle.Wheels`.

/// `schema` (a derived protobuf schema) with its main file's package replaced by `package`.
pub fn with_package(schema: Schema, package: &str) -> Schema {
    use prost::Message;
    let mut fds = prost_types_fds(&schema.data);
    let main = fds.file.last_mut().expect("a derived schema has its own file last");
    let message = main.message_type[0].name.clone().unwrap();
    main.package = Some(package.to_string());
    main.name = Some(format!("{package}/{message}.proto"));
    Schema::new(format!("{package}.{message}"), "protobuf", fds.encode_to_vec())
}

fn prost_types_fds(data: &[u8]) -> foxglove::prost_types::FileDescriptorSet {
    use prost::Message;
    foxglove::prost_types::FileDescriptorSet::decode(data).expect("a FileDescriptorSet")
}

/// A derived message under the `naxle` package: same bytes, renamed schema.
pub struct Naxle<T>(pub T);

impl<T: Encode<Error = FoxgloveError>> Encode for Naxle<T> {
    type Error = FoxgloveError;
    fn get_schema() -> Option<Schema> {
        // (cache it in a OnceLock per T in real code; called once per channel here)
        T::get_schema().map(|s| with_package(s, "naxle"))
    }
    fn get_message_encoding() -> String {
        T::get_message_encoding()
    }
    fn encode(&self, buf: &mut impl foxglove::bytes::BufMut) -> Result<(), FoxgloveError> {
        self.0.encode(buf)
    }
    fn encoded_len(&self) -> Option<usize> {
        self.0.encoded_len()
    }
}

// ---------------------------------------------------------------------------------------------
// Data.

struct Sample {
    ns: u64,
    t: f64,
    /// 5 transforms: translation (3), rotation (4).
    tf: [[f64; 7]; 5],
    wheels: Vec<[f64; 23]>, // real: 23 f64 per wheel; synthetic: first 14 used
    q: Vec<f64>,
    v: Vec<f64>,
    tau: Vec<f64>,
    body: [f64; 14],
    energy: [f64; 6],
}

fn synthetic(n: usize) -> Vec<Sample> {
    (0..n)
        .map(|k| {
            let t = k as f64 * 1e-3;
            let s = |a: f64, f: f64| a * (f * t + a).sin();
            let mut tf = [[0.0; 7]; 5];
            tf[0] = [s(1.0, 0.3), s(2.0, 0.2), 0.1 + s(0.01, 5.0), 0.0, 0.0, (0.5 * t).sin(), (0.5 * t).cos()];
            for j in 1..5 {
                let a = 10.0 * t + j as f64;
                tf[j] = [0.14 * if j < 3 { 1.0 } else { -1.0 }, 0.15 * if j % 2 == 0 { 1.0 } else { -1.0 }, -0.03 + s(0.002, 7.0),
                         0.0, (0.5 * a).sin(), 0.0, (0.5 * a).cos()];
            }
            let wheels = (0..4)
                .map(|j| {
                    let mut w = [0.0; 23];
                    for (i, x) in w.iter_mut().enumerate().take(14) {
                        // a few constant (terrain height 0, etc.), the rest smooth
                        *x = match i {
                            13 => 0.0,
                            11 | 12 => 0.136,
                            _ => s(1.0 + i as f64, 1.0 + j as f64 + 0.1 * i as f64),
                        };
                    }
                    w
                })
                .collect();
            Sample {
                ns: (t * 1e9).round() as u64,
                t,
                tf,
                wheels,
                q: (0..14).map(|i| s(1.0, 0.5 + i as f64)).collect(),
                v: (0..12).map(|i| s(2.0, 0.7 + i as f64)).collect(),
                tau: (0..4).map(|i| s(3.0, 0.1 + i as f64)).collect(),
                body: [0.0; 14],
                energy: [0.0; 6],
            }
        })
        .collect()
}

/// The samples of a naxle v1 (JSON) recording.
fn real(path: &str) -> Vec<Sample> {
    use serde_json::Value;
    let bytes = std::fs::read(path).unwrap();
    let mut by_time: BTreeMap<u64, Sample> = BTreeMap::new();
    let f = |v: &Value| v.as_f64().unwrap_or(0.0);
    let v3 = |v: &Value| [f(&v["x"]), f(&v["y"]), f(&v["z"])];
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let topic = m.channel.topic.as_str();
        if topic == "/scene" || topic == "/terrain" {
            continue;
        }
        let v: Value = serde_json::from_slice(&m.data).unwrap();
        let s = by_time.entry(m.log_time).or_insert_with(|| Sample {
            ns: m.log_time,
            t: 0.0,
            tf: [[0.0; 7]; 5],
            wheels: vec![[0.0; 23]; 4],
            q: vec![],
            v: vec![],
            tau: vec![],
            body: [0.0; 14],
            energy: [0.0; 6],
        });
        match topic {
            "/tf" => {
                let child = v["child_frame_id"].as_str().unwrap();
                let j = if child == "base_link" { 0 } else { 1 + child[6..].parse::<usize>().unwrap() };
                let tr = v3(&v["translation"]);
                let r = &v["rotation"];
                s.tf[j] = [tr[0], tr[1], tr[2], f(&r["x"]), f(&r["y"]), f(&r["z"]), f(&r["w"])];
            }
            "/naxle/state" => {
                s.t = f(&v["t"]);
                let arr = |k: &str| v[k].as_array().unwrap().iter().map(f).collect::<Vec<_>>();
                s.q = arr("q");
                s.v = arr("v");
                s.tau = arr("tau");
            }
            "/naxle/wheels" => {
                for (j, w) in v["wheels"].as_array().unwrap().iter().enumerate() {
                    for (i, name) in FULL_WHEEL_F64.iter().enumerate() {
                        s.wheels[j][i] = f(&w[*name]);
                    }
                }
            }
            "/naxle/body" => {
                for (i, name) in BODY.iter().enumerate() {
                    s.body[i] = f(&v[*name]);
                }
            }
            "/naxle/energy" => {
                for (i, name) in ENERGY.iter().enumerate() {
                    s.energy[i] = f(&v[*name]);
                }
            }
            _ => {}
        }
    }
    by_time.into_values().collect()
}

const FULL_WHEEL_F64: [&str; 23] = [
    "tau", "theta_w", "theta_m", "theta_w_dot", "theta_m_dot", "eta", "rho", "h", "h_dot",
    "longitudinal_slip", "lateral_slip", "normal_load", "slip_ratio", "slip_angle",
    "slip_velocity", "force_x", "force_y", "rolling_moment", "rho_dot", "eta_dot",
    "upper_compression", "lower_compression", "terrain_height",
];
const BODY: [&str; 14] = [
    "x", "y", "z", "roll", "pitch", "yaw", "x_dot", "y_dot", "z_dot", "roll_dot", "pitch_dot",
    "yaw_dot", "forward_speed", "lateral_speed",
];
const ENERGY: [&str; 6] = ["kinetic", "potential", "total", "input_work", "dissipated", "balance_residual"];

fn stamp(ns: u64) -> Timestamp {
    Timestamp::new((ns / 1_000_000_000) as u32, (ns % 1_000_000_000) as u32)
}

const FRAMES: [(&str, &str); 5] = [
    ("world", "base_link"),
    ("base_link", "wheel_0"),
    ("base_link", "wheel_1"),
    ("base_link", "wheel_2"),
    ("base_link", "wheel_3"),
];

fn tf_msg(s: &Sample) -> FrameTransforms {
    FrameTransforms {
        transforms: FRAMES
            .iter()
            .zip(&s.tf)
            .map(|((p, c), x)| FrameTransform {
                timestamp: Some(stamp(s.ns)),
                parent_frame_id: p.to_string(),
                child_frame_id: c.to_string(),
                translation: Some(Vector3 { x: x[0], y: x[1], z: x[2] }),
                rotation: Some(Quaternion { x: x[3], y: x[4], z: x[5], w: x[6] }),
            })
            .collect(),
    }
}

fn wheels_msg(s: &Sample) -> Wheels {
    Wheels {
        timestamp: stamp(s.ns),
        t: s.t,
        wheels: s
            .wheels
            .iter()
            .map(|w| Wheel {
                normal_load: w[0],
                slip_ratio: w[1],
                slip_angle: w[2],
                slip_velocity: w[3],
                longitudinal_slip: w[4],
                lateral_slip: w[5],
                force_x: w[6],
                force_y: w[7],
                rolling_moment: w[8],
                rho_dot: w[9],
                eta_dot: w[10],
                upper_compression: w[11],
                lower_compression: w[12],
                terrain_height: w[13],
            })
            .collect(),
    }
}

fn full_wheels_msg(s: &Sample) -> FullWheels {
    FullWheels {
        timestamp: stamp(s.ns),
        t: s.t,
        wheels: s
            .wheels
            .iter()
            .enumerate()
            .map(|(j, w)| FullWheel {
                index: j as u32,
                axle: (j / 2) as u32,
                side: if j % 2 == 0 { "right" } else { "left" },
                tau: w[0],
                theta_w: w[1],
                theta_m: w[2],
                theta_w_dot: w[3],
                theta_m_dot: w[4],
                eta: w[5],
                rho: w[6],
                h: w[7],
                h_dot: w[8],
                longitudinal_slip: w[9],
                lateral_slip: w[10],
                normal_load: w[11],
                slip_ratio: w[12],
                slip_angle: w[13],
                slip_velocity: w[14],
                force_x: w[15],
                force_y: w[16],
                rolling_moment: w[17],
                rho_dot: w[18],
                eta_dot: w[19],
                upper_compression: w[20],
                lower_compression: w[21],
                terrain_height: w[22],
            })
            .collect(),
    }
}

fn state_msg(s: &Sample) -> State {
    State { timestamp: stamp(s.ns), t: s.t, q: s.q.clone(), v: s.v.clone(), tau: s.tau.clone() }
}

fn body_msg(s: &Sample) -> Body {
    let b = &s.body;
    Body {
        timestamp: stamp(s.ns),
        t: s.t,
        x: b[0], y: b[1], z: b[2], roll: b[3], pitch: b[4], yaw: b[5],
        x_dot: b[6], y_dot: b[7], z_dot: b[8], roll_dot: b[9], pitch_dot: b[10], yaw_dot: b[11],
        forward_speed: b[12], lateral_speed: b[13],
    }
}

fn energy_msg(s: &Sample) -> Energy {
    let e = &s.energy;
    Energy {
        timestamp: stamp(s.ns),
        t: s.t,
        kinetic: e[0], potential: e[1], total: e[2], input_work: e[3], dissipated: e[4],
        balance_residual: e[5],
    }
}

// ---------------------------------------------------------------------------------------------
// Writers.

#[derive(Clone, Copy, PartialEq)]
enum Data {
    Synthetic,
    Real,
}

fn options(comp: &str) -> mcap::WriteOptions {
    let base = mcap::WriteOptions::new()
        .chunk_size(Some(256 << 10))
        .compression_threads(0)
        .profile("");
    match comp {
        "zstd1" => base.compression(Some(mcap::Compression::Zstd)).compression_level(1),
        "zstd3" => base.compression(Some(mcap::Compression::Zstd)).compression_level(3),
        "lz4" => base.compression(Some(mcap::Compression::Lz4)),
        "none" => base.compression(None),
        "zstd1-nocrc" => base.compression(Some(mcap::Compression::Zstd)).compression_level(1).calculate_chunk_crcs(false).calculate_data_section_crc(false),
        "none-nocrc" => base.compression(None).calculate_chunk_crcs(false).calculate_data_section_crc(false),
        "zstd19" => base.compression(Some(mcap::Compression::Zstd)).compression_level(19),
        "zstd1-1M" => base.compression(Some(mcap::Compression::Zstd)).compression_level(1).chunk_size(Some(4 << 20)),
        _ => panic!("{comp}"),
    }
}

fn metadata() -> BTreeMap<String, String> {
    BTreeMap::from([("format".to_string(), "2".to_string()), ("scenario".into(), "proto".into())])
}

/// (i) The SDK: one Context per file, typed channels, log_with_time.
fn write_sdk(path: &str, data: &[Sample], kind: Data, comp: &str) {
    let ctx = foxglove::Context::new();
    let file = BufWriter::new(File::create(path).unwrap());
    let mcap = ctx.mcap_writer_with_options(options(comp)).create(file).unwrap();
    let tf = ctx.channel_builder("/tf").build::<FrameTransforms>();
    let state = ctx.channel_builder("/naxle/state").build::<Naxle<State>>();
    match kind {
        Data::Synthetic => {
            let wheels = ctx.channel_builder("/naxle/wheels").build::<Naxle<Wheels>>();
            for s in data {
                tf.log_with_time(&tf_msg(s), s.ns);
                wheels.log_with_time(&Naxle(wheels_msg(s)), s.ns);
                state.log_with_time(&Naxle(state_msg(s)), s.ns);
            }
        }
        Data::Real => {
            let wheels = ctx.channel_builder("/naxle/wheels").build::<Naxle<FullWheels>>();
            let body = ctx.channel_builder("/naxle/body").build::<Naxle<Body>>();
            let energy = ctx.channel_builder("/naxle/energy").build::<Naxle<Energy>>();
            for s in data {
                state.log_with_time(&Naxle(state_msg(s)), s.ns);
                body.log_with_time(&Naxle(body_msg(s)), s.ns);
                wheels.log_with_time(&Naxle(full_wheels_msg(s)), s.ns);
                energy.log_with_time(&Naxle(energy_msg(s)), s.ns);
                tf.log_with_time(&tf_msg(s), s.ns);
            }
        }
    }
    mcap.write_metadata("naxle", metadata()).unwrap();
    mcap.attach(&foxglove::McapAttachment {
        log_time: 0,
        create_time: 0,
        name: "scenario.toml".into(),
        media_type: "application/toml".into(),
        data: std::borrow::Cow::Borrowed(b"name = \"proto\"\n"),
    })
    .unwrap();
    mcap.close().unwrap();
}

/// (ii) The `mcap` crate, encoding with foxglove's types into one reused buffer.
struct Plain {
    w: mcap::Writer<BufWriter<File>>,
    buf: Vec<u8>,
    seq: u32,
}

impl Plain {
    fn new(path: &str, comp: &str) -> Plain {
        let w = options(comp)
            .library(format!("naxle-proto {}", mcap::LIBRARY_IDENTIFIER))
            .create(BufWriter::new(File::create(path).unwrap()))
            .unwrap();
        Plain { w, buf: Vec::with_capacity(4096), seq: 0 }
    }
    fn channel<T: Encode>(&mut self, topic: &str) -> u16 {
        let s = T::get_schema().unwrap();
        let id = self.w.add_schema(&s.name, &s.encoding, &s.data).unwrap();
        self.w.add_channel(id, topic, &T::get_message_encoding(), &BTreeMap::new()).unwrap()
    }
    #[inline]
    fn put<T: Encode>(&mut self, ch: u16, ns: u64, msg: &T) {
        self.buf.clear();
        msg.encode(&mut self.buf).unwrap();
        self.seq += 1;
        let h = mcap::records::MessageHeader { channel_id: ch, sequence: self.seq, log_time: ns, publish_time: ns };
        self.w.write_to_known_channel(&h, &self.buf).unwrap();
    }
    fn finish(mut self) {
        self.w
            .write_metadata(&mcap::records::Metadata { name: "naxle".into(), metadata: metadata() })
            .unwrap();
        self.w.finish().unwrap();
    }
}

struct PlainChannels {
    tf: u16,
    state: u16,
    wheels: u16,
    body: u16,
    energy: u16,
}

fn plain_channels(p: &mut Plain, kind: Data) -> PlainChannels {
    let tf = p.channel::<FrameTransforms>("/tf");
    let state = p.channel::<Naxle<State>>("/naxle/state");
    match kind {
        Data::Synthetic => PlainChannels { tf, state, wheels: p.channel::<Naxle<Wheels>>("/naxle/wheels"), body: 0, energy: 0 },
        Data::Real => PlainChannels {
            tf,
            state,
            wheels: p.channel::<Naxle<FullWheels>>("/naxle/wheels"),
            body: p.channel::<Naxle<Body>>("/naxle/body"),
            energy: p.channel::<Naxle<Energy>>("/naxle/energy"),
        },
    }
}

fn plain_sample(p: &mut Plain, c: &PlainChannels, s: &Sample, kind: Data) {
    match kind {
        Data::Synthetic => {
            p.put(c.tf, s.ns, &tf_msg(s));
            p.put(c.wheels, s.ns, &wheels_msg(s));
            p.put(c.state, s.ns, &state_msg(s));
        }
        Data::Real => {
            p.put(c.state, s.ns, &state_msg(s));
            p.put(c.body, s.ns, &body_msg(s));
            p.put(c.wheels, s.ns, &full_wheels_msg(s));
            p.put(c.energy, s.ns, &energy_msg(s));
            p.put(c.tf, s.ns, &tf_msg(s));
        }
    }
}

fn write_plain(path: &str, data: &[Sample], kind: Data, comp: &str) {
    let mut p = Plain::new(path, comp);
    let c = plain_channels(&mut p, kind);
    for s in data {
        plain_sample(&mut p, &c, s, kind);
    }
    p.finish();
}

/// (iii) = (ii) on a writer thread; the producer copies the sample into a bounded queue
/// (back-pressure, no drops). Returns the producer's time [s].
fn write_threaded(path: &str, data: &[Sample], kind: Data, comp: &str) -> f64 {
    let (tx, rx) = sync_channel::<Sample>(1024);
    let path = path.to_string();
    let comp = comp.to_string();
    let writer = std::thread::spawn(move || {
        let mut p = Plain::new(&path, &comp);
        let c = plain_channels(&mut p, kind);
        for s in rx {
            plain_sample(&mut p, &c, &s, kind);
        }
        p.finish();
    });
    let t0 = Instant::now();
    for s in data {
        let copy = Sample {
            ns: s.ns,
            t: s.t,
            tf: s.tf,
            wheels: s.wheels.clone(),
            q: s.q.clone(),
            v: s.v.clone(),
            tau: s.tau.clone(),
            body: s.body,
            energy: s.energy,
        };
        tx.send(copy).unwrap();
    }
    let producer = t0.elapsed().as_secs_f64();
    drop(tx);
    writer.join().unwrap();
    producer
}

/// Encoding alone (no MCAP), bytes per sample of each topic.
fn encode_only(data: &[Sample], kind: Data) -> (f64, Vec<(&'static str, usize)>) {
    let mut buf = Vec::with_capacity(4096);
    let mut sizes: Vec<(&'static str, usize)> = vec![];
    let mut add = |name: &'static str, n: usize, sizes: &mut Vec<(&'static str, usize)>| {
        match sizes.iter_mut().find(|(k, _)| *k == name) {
            Some(e) => e.1 += n,
            None => sizes.push((name, n)),
        }
    };
    let t0 = Instant::now();
    for s in data {
        macro_rules! enc {
            ($name:literal, $m:expr) => {{
                buf.clear();
                $m.encode(&mut buf).unwrap();
                add($name, buf.len(), &mut sizes);
            }};
        }
        match kind {
            Data::Synthetic => {
                enc!("/tf", tf_msg(s));
                enc!("/naxle/wheels", wheels_msg(s));
                enc!("/naxle/state", state_msg(s));
            }
            Data::Real => {
                enc!("/naxle/state", state_msg(s));
                enc!("/naxle/body", body_msg(s));
                enc!("/naxle/wheels", full_wheels_msg(s));
                enc!("/naxle/energy", energy_msg(s));
                enc!("/tf", tf_msg(s));
            }
        }
    }
    (t0.elapsed().as_secs_f64(), sizes)
}

/// Each topic alone in a file (mcap crate): compressed bytes per sample.
fn per_topic(out: &str, data: &[Sample], kind: Data) {
    let topics: &[&str] = match kind {
        Data::Synthetic => &["/tf", "/naxle/wheels", "/naxle/state"],
        Data::Real => &["/tf", "/naxle/wheels", "/naxle/state", "/naxle/body", "/naxle/energy"],
    };
    for comp in ["zstd1", "zstd19", "zstd1-1M"] {
        let mut line = format!("per topic {comp:<9}");
        let mut sum = 0.0;
        for topic in topics {
            let path = format!("{out}/topic.mcap");
            let mut p = Plain::new(&path, comp);
            let c = plain_channels(&mut p, kind);
            for s in data {
                match *topic {
                    "/tf" => p.put(c.tf, s.ns, &tf_msg(s)),
                    "/naxle/state" => p.put(c.state, s.ns, &state_msg(s)),
                    "/naxle/body" => p.put(c.body, s.ns, &body_msg(s)),
                    "/naxle/energy" => p.put(c.energy, s.ns, &energy_msg(s)),
                    _ if kind == Data::Real => p.put(c.wheels, s.ns, &full_wheels_msg(s)),
                    _ => p.put(c.wheels, s.ns, &wheels_msg(s)),
                }
            }
            p.finish();
            let b = std::fs::metadata(&path).unwrap().len() as f64 / data.len() as f64;
            sum += b;
            line += &format!(" {topic} {b:.0}");
        }
        println!("{line}  (sum {sum:.0} B/sample, incl. ~per-file overhead)");
    }
}

fn spin(us: f64) {
    let t0 = Instant::now();
    while t0.elapsed().as_secs_f64() * 1e6 < us {
        std::hint::spin_loop();
    }
}

/// A stand-in simulation costing `us` per sample: wall time without recording, with inline
/// recording (SDK, mcap crate) and with the mcap crate on a writer thread (bounded queue).
fn overhead(out: &str, data: &[Sample], kind: Data, us: f64, reps: usize) {
    let n = data.len() as f64;
    let none = best(reps, || {
        let t0 = Instant::now();
        for _ in data {
            spin(us);
        }
        t0.elapsed().as_secs_f64()
    });
    let path = format!("{out}/overhead.mcap");
    let sdk = best(reps, || {
        let ctx = foxglove::Context::new();
        let mcap = ctx.mcap_writer_with_options(options("zstd1")).create(BufWriter::new(File::create(&path).unwrap())).unwrap();
        let tf = ctx.channel_builder("/tf").build::<FrameTransforms>();
        let state = ctx.channel_builder("/naxle/state").build::<Naxle<State>>();
        let wheels = ctx.channel_builder("/naxle/wheels").build::<Naxle<FullWheels>>();
        let body = ctx.channel_builder("/naxle/body").build::<Naxle<Body>>();
        let energy = ctx.channel_builder("/naxle/energy").build::<Naxle<Energy>>();
        let t0 = Instant::now();
        for s in data {
            spin(us);
            state.log_with_time(&Naxle(state_msg(s)), s.ns);
            body.log_with_time(&Naxle(body_msg(s)), s.ns);
            wheels.log_with_time(&Naxle(full_wheels_msg(s)), s.ns);
            energy.log_with_time(&Naxle(energy_msg(s)), s.ns);
            tf.log_with_time(&tf_msg(s), s.ns);
        }
        mcap.close().unwrap();
        t0.elapsed().as_secs_f64()
    });
    let inline = best(reps, || {
        let mut p = Plain::new(&path, "zstd1");
        let c = plain_channels(&mut p, kind);
        let t0 = Instant::now();
        for s in data {
            spin(us);
            plain_sample(&mut p, &c, s, kind);
        }
        p.finish();
        t0.elapsed().as_secs_f64()
    });
    let threaded = best(reps, || {
        let (tx, rx) = sync_channel::<Sample>(1024);
        let path = path.clone();
        let t0 = Instant::now();
        let writer = std::thread::spawn(move || {
            let mut p = Plain::new(&path, "zstd1");
            let c = plain_channels(&mut p, kind);
            for s in rx {
                plain_sample(&mut p, &c, &s, kind);
            }
            p.finish();
        });
        for s in data {
            spin(us);
            tx.send(Sample { ns: s.ns, t: s.t, tf: s.tf, wheels: s.wheels.clone(), q: s.q.clone(), v: s.v.clone(), tau: s.tau.clone(), body: s.body, energy: s.energy }).unwrap();
        }
        drop(tx);
        writer.join().unwrap();
        t0.elapsed().as_secs_f64()
    });
    println!("stand-in simulation of {us} us/sample, {} samples, zstd1, wall [ms] (ratio to no recording):", data.len());
    for (k, v) in [("no recording", none), ("SDK McapWriter inline", sdk), ("mcap crate inline", inline), ("mcap crate, writer thread", threaded)] {
        println!("    {k:<28} {:8.1} ms  x{:.2}   (+{:.2} us/sample)", v * 1e3, v / none, (v - none) / n * 1e6);
    }
}

fn best<F: FnMut() -> f64>(reps: usize, mut f: F) -> f64 {
    (0..reps).map(|_| f()).fold(f64::INFINITY, f64::min)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let kind = match args.get(1).map(String::as_str) {
        Some("real") => Data::Real,
        _ => Data::Synthetic,
    };
    let out = args.get(2).cloned().unwrap_or_else(|| "/tmp/fox14/out".into());
    let reps: usize = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(3);
    std::fs::create_dir_all(&out).unwrap();
    let data = match kind {
        Data::Synthetic => synthetic(4000),
        Data::Real => real(args.get(4).map(String::as_str).unwrap_or("/tmp/fox14/case1-v1.mcap")),
    };
    let n = data.len() as f64;
    let tag = if kind == Data::Real { "real" } else { "synthetic" };
    println!("data: {tag}, {} samples, best of {reps}", data.len());

    let (enc_s, sizes) = encode_only(&data, kind);
    let enc_s = best(reps, || encode_only(&data, kind).0).min(enc_s);
    let total: usize = sizes.iter().map(|s| s.1).sum();
    println!("encode only: {:.2} us/sample; uncompressed payload {:.0} B/sample:", enc_s / n * 1e6, total as f64 / n);
    for (k, v) in &sizes {
        println!("    {k:<15} {:>6.0} B/msg", *v as f64 / n);
    }
    println!("{:<28} {:>10} {:>12} {:>12}", "writer", "us/sample", "B/sample", "MB/sim-s");
    let sim_s = data.last().unwrap().t.max(1e-9);
    let report = |name: &str, secs: f64, path: &str| {
        let bytes = std::fs::metadata(path).unwrap().len() as f64;
        println!(
            "{name:<28} {:>10.2} {:>12.0} {:>12.3}",
            secs / n * 1e6,
            bytes / n,
            if kind == Data::Real { bytes / sim_s / 1e6 } else { bytes / (n * 1e-3) / 1e6 }
        );
    };
    if let Ok(us) = std::env::var("BUSY_US") {
        overhead(&out, &data, kind, us.parse().unwrap(), reps);
        return;
    }
    if std::env::var("PER_TOPIC").is_ok() {
        per_topic(&out, &data, kind);
        return;
    }
    let comps: Vec<String> = std::env::var("COMPS").map(|s| s.split(',').map(String::from).collect()).unwrap_or_else(|_| ["zstd1", "zstd3", "lz4", "none"].map(String::from).to_vec());
    for comp in comps.iter().map(String::as_str) {
        let p = format!("{out}/{tag}-sdk-{comp}.mcap");
        let secs = best(reps, || {
            let _ = std::fs::remove_file(&p);
            let t0 = Instant::now();
            write_sdk(&p, &data, kind, comp);
            t0.elapsed().as_secs_f64()
        });
        report(&format!("(i) sdk McapWriter {comp}"), secs, &p);
        let p = format!("{out}/{tag}-mcap-{comp}.mcap");
        let secs = best(reps, || {
            let t0 = Instant::now();
            write_plain(&p, &data, kind, comp);
            t0.elapsed().as_secs_f64()
        });
        report(&format!("(ii) mcap crate {comp}"), secs, &p);
    }
    let p = format!("{out}/{tag}-thread-zstd1.mcap");
    let mut total_best = f64::INFINITY;
    let prod = best(reps, || {
        let t0 = Instant::now();
        let prod = write_threaded(&p, &data, kind, "zstd1");
        total_best = total_best.min(t0.elapsed().as_secs_f64());
        prod
    });
    report("(iii) thread zstd1 producer", prod, &p);
    report("(iii) thread zstd1 total", total_best, &p);
}
