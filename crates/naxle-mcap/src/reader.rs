//! Reading a recording back.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use mcap::Summary;
use naxle_core::{ChannelWidth, SensorKind, SensorLog, Trajectory, WheelOutputs, MAX_SENSORS};
use serde::Deserialize;
use serde_json::Value;

use crate::info::ScenarioFile;
use crate::{McapError, ERROR_METADATA_NAME, METADATA_NAME};

/// One topic of a recording.
#[derive(Clone, Debug, PartialEq)]
pub struct TopicInfo {
    /// Topic name.
    pub topic: String,
    /// Schema name (e.g. `naxle.State`), empty when there is none.
    pub schema: String,
    /// Message encoding (`json`).
    pub encoding: String,
    /// Number of messages.
    pub messages: u64,
}

/// A recording read back: the `naxle` metadata and the arrays of `/naxle/state`,
/// `/naxle/energy` and `/naxle/wheels`. Arrays are flattened row-major like
/// [`naxle_core::Trajectory`]: `q` is `T × nq`, per-wheel arrays are `T × W`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Recording {
    /// The file.
    pub path: PathBuf,
    /// The `naxle` metadata record, each value parsed as JSON where it is JSON (an object).
    pub metadata: Value,
    /// The `naxle.error` metadata record (`message`, `t`, `kind`) when the run failed.
    pub error: Option<BTreeMap<String, String>>,
    /// The samples of the run. From the exact record `/naxle/trajectory` when the file has one
    /// (every sample: `t`, `q`, `v`, `tau` and the energies bit for bit, the per-wheel outputs
    /// recomputed from the states in the recorded world, which gives the run's values bit for
    /// bit, or NaN with a [`Recording::warnings`] entry when the world cannot be rebuilt);
    /// otherwise (files written before the exact record) from `/naxle/state`, `/naxle/energy`
    /// and `/naxle/wheels` (per-wheel quantities absent from older files: `terrain_height` is 0
    /// in files written before v2, which were on flat ground, `surface` 0 in files written
    /// before surface patches, which had the base surface everywhere; any other is NaN).
    pub trajectory: Trajectory,
    /// Names of the entries of `q`.
    pub q_names: Vec<String>,
    /// Names of the entries of `v`.
    pub v_names: Vec<String>,
    /// Energy-balance residual, `T`.
    pub balance_residual: Vec<f64>,
    /// The logs of the sensors of the metadata's `sensors`, read from their topics
    /// `/naxle/sensors/<name>` (measurements and ground truth, NaN where the file has NaN);
    /// empty for a file without sensors.
    pub sensors: Vec<SensorLog>,
    /// Every channel with its message count, in channel-id order.
    pub topics: Vec<TopicInfo>,
    /// What could not be read as it should, though the rest could (e.g. per-wheel outputs that
    /// could not be recomputed); empty for a sound file.
    pub warnings: Vec<String>,
    /// Attachments (the scenario file, when the run had one).
    pub attachments: Vec<ScenarioFile>,
    /// Number of chunks.
    pub chunks: u64,
    /// First and last message time [ns].
    pub time_range_ns: (u64, u64),
}

impl Recording {
    /// The recorded robot, rebuilt from the metadata's `robot`; an error says why it cannot be
    /// (no valid configuration, or other sizes than the recording's).
    pub fn model(&self) -> Result<naxle_core::Model, String> {
        let mut robot = self.metadata["robot"].clone();
        if let Value::Object(map) = &mut robot {
            // The display name of a preset, beside its resolved configuration.
            map.remove("preset");
        }
        let config = naxle_core::RobotConfig::from_json_value(robot)
            .map_err(|e| format!("the metadata's `robot` is not a robot configuration ({e})"))?;
        let model = naxle_core::Model::new(&config)
            .map_err(|e| format!("the metadata's `robot` does not build ({e})"))?;
        let t = &self.trajectory;
        if (model.nq, model.nv, model.n_wheels) != (t.nq, t.nv, t.n_wheels) {
            return Err("the metadata's `robot` has other sizes than the recording".into());
        }
        Ok(model)
    }

    /// The recorded world, rebuilt from the metadata's `world` ([`naxle_core::World::to_json_value`]:
    /// written since the exact record `/naxle/trajectory`); an error says why it cannot be.
    pub fn world(&self) -> Result<naxle_core::World, String> {
        let world = &self.metadata["world"];
        if world.is_null() {
            return Err("the metadata has no `world`".into());
        }
        let attached;
        let world = match world["attachment"].as_str() {
            // A large world: its JSON, zstd-compressed, in an attachment.
            Some(name) => {
                let file = self
                    .attachments
                    .iter()
                    .find(|a| a.name == name)
                    .ok_or_else(|| format!("the world's attachment `{name}` is missing"))?;
                let mut text = Vec::new();
                let limit = MAX_WORLD_BYTES as u64;
                zstd::stream::read::Decoder::new(file.data.as_slice())
                    .and_then(|d| {
                        std::io::Read::read_to_end(
                            &mut std::io::Read::take(d, limit + 1),
                            &mut text,
                        )
                    })
                    .map_err(|e| format!("the world's attachment `{name}` is damaged ({e})"))?;
                if text.len() as u64 > limit {
                    return Err(format!(
                        "the world's attachment `{name}` holds more than {MAX_WORLD_BYTES} bytes"
                    ));
                }
                attached = serde_json::from_slice::<Value>(&text)
                    .map_err(|e| format!("the world's attachment `{name}` is no JSON ({e})"))?;
                &attached
            }
            None => world,
        };
        naxle_core::World::from_json_value(world)
            .map_err(|e| format!("the metadata's `world` does not build ({e})"))
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.trajectory.len()
    }

    /// Whether there are no samples.
    pub fn is_empty(&self) -> bool {
        self.trajectory.is_empty()
    }

    /// Message count of `topic` (0 if absent).
    pub fn count(&self, topic: &str) -> u64 {
        self.topics
            .iter()
            .find(|t| t.topic == topic)
            .map(|t| t.messages)
            .unwrap_or(0)
    }
}

#[derive(Deserialize)]
struct StateMsg {
    t: Option<f64>,
    q: Vec<Option<f64>>,
    v: Vec<Option<f64>>,
    tau: Vec<Option<f64>>,
}

#[derive(Deserialize)]
struct EnergyMsg {
    kinetic: Option<f64>,
    potential: Option<f64>,
    input_work: Option<f64>,
    dissipated: Option<f64>,
    balance_residual: Option<f64>,
}

/// The value of a per-wheel quantity absent from a message: files written before v2 lack
/// `terrain_height` (they were all on flat ground: 0), files written before surface patches lack
/// `surface` (the base surface everywhere: 0); anything else absent reads as NaN.
fn absent(quantity: &str) -> f64 {
    if quantity == "terrain_height" || quantity == "surface" {
        0.0
    } else {
        f64::NAN
    }
}

#[derive(Deserialize)]
struct WheelsMsg {
    wheels: Vec<serde_json::Map<String, Value>>,
}

/// JSON writes NaN and infinities as `null`; they come back as NaN.
fn num(x: Option<f64>) -> f64 {
    x.unwrap_or(f64::NAN)
}

fn extend(dst: &mut Vec<f64>, src: &[Option<f64>]) {
    dst.extend(src.iter().map(|x| num(*x)));
}

/// Reads a recording written by [`crate::McapRecorder`].
///
/// A recording read back is one consistent trajectory: every array has the length its sizes
/// (`nq`, `nv`, `n_wheels` of the metadata) and the number of samples give, `q_names` and
/// `v_names` are empty or name every entry. A file that is damaged, hostile or not a naxle
/// recording is an error ([`McapError`]), never a panic and never an allocation larger than
/// [`MAX_RECORD_BYTES`] per record.
pub fn read_recording(path: impl AsRef<Path>) -> Result<Recording, McapError> {
    let path = path.as_ref();
    let shown = path.display().to_string();
    let bytes = read_file(path)?;
    let mcap_err = |source| McapError::Mcap {
        path: shown.clone(),
        source,
    };
    let format = |reason: String| McapError::Format {
        path: shown.clone(),
        reason,
    };
    check_summary(&bytes).map_err(format)?;
    let summary = Summary::read(&bytes)
        .map_err(mcap_err)?
        .ok_or_else(|| format("no summary section: the file was not finished".into()))?;

    let mut rec = Recording {
        path: path.to_path_buf(),
        ..Default::default()
    };
    for mi in &summary.metadata_indexes {
        check_index(&bytes, mi.offset, mi.length, METADATA).map_err(format)?;
        let md = mcap::read::metadata(&bytes, mi).map_err(mcap_err)?;
        if md.name == METADATA_NAME {
            let object: serde_json::Map<String, Value> = md
                .metadata
                .iter()
                .map(|(k, v)| {
                    let parsed =
                        serde_json::from_str(v).unwrap_or_else(|_| Value::String(v.clone()));
                    (k.clone(), parsed)
                })
                .collect();
            rec.metadata = Value::Object(object);
        } else if md.name == ERROR_METADATA_NAME {
            rec.error = Some(md.metadata.clone());
        }
    }
    if rec.metadata.is_null() {
        return Err(format(format!(
            "no `{METADATA_NAME}` metadata record: not a naxle recording"
        )));
    }
    // A size is a whole number no larger than a message can hold entries (each takes at least
    // 2 bytes of JSON in a record of at most MAX_RECORD_BYTES): a consumer can then multiply it
    // by the number of samples, or shape an array with it, without overflow.
    let size = |key: &str| -> Result<usize, McapError> {
        match &rec.metadata[key] {
            Value::Null => Err(format(format!("metadata `{METADATA_NAME}` lacks `{key}`"))),
            value => value
                .as_u64()
                .and_then(|n| usize::try_from(n).ok())
                .filter(|&n| n <= MAX_RECORD_BYTES / 2)
                .ok_or_else(|| {
                    let shown: String = value.to_string().chars().take(40).collect();
                    format(format!(
                        "metadata `{METADATA_NAME}`: `{key}` = {shown} is not a size (a whole \
                         number from 0 to {})",
                        MAX_RECORD_BYTES / 2
                    ))
                }),
        }
    };
    let t = &mut rec.trajectory;
    t.nq = size("nq")?;
    t.nv = size("nv")?;
    t.n_wheels = size("n_wheels")?;
    // The names of the entries of `q` and `v`: absent from a file is no names; present, one per
    // entry (a consumer looks entries up by name, so a longer list would point past `q`).
    let names = |key: &str, n: usize| -> Result<Vec<String>, McapError> {
        match &rec.metadata[key] {
            Value::Null => Ok(Vec::new()),
            value => match serde_json::from_value::<Vec<String>>(value.clone()) {
                Ok(list) if list.len() == n => Ok(list),
                Ok(list) => Err(format(format!(
                    "metadata `{METADATA_NAME}` has {} `{key}` for {n} entries",
                    list.len()
                ))),
                Err(_) => Err(format(format!(
                    "metadata `{METADATA_NAME}`: `{key}` is not a list of names"
                ))),
            },
        }
    };
    rec.q_names = names("q_names", t.nq)?;
    rec.v_names = names("v_names", t.nv)?;
    let n_wheels = t.n_wheels;
    let mut sensors = sensor_logs(&rec.metadata, n_wheels).map_err(format)?;
    let sensor_topics: BTreeMap<String, usize> = sensors
        .iter()
        .enumerate()
        .map(|(i, (topic, _))| (topic.clone(), i))
        .collect();

    for ai in &summary.attachment_indexes {
        check_index(&bytes, ai.offset, ai.length, ATTACHMENT).map_err(format)?;
        let a = mcap::read::attachment(&bytes, ai).map_err(mcap_err)?;
        rec.attachments.push(ScenarioFile {
            name: a.name.clone(),
            media_type: a.media_type.clone(),
            data: a.data.into_owned(),
        });
    }

    let mut counts: BTreeMap<u16, u64> = BTreeMap::new();
    let (mut first, mut last) = (u64::MAX, 0u64);
    let (nq, nv, w) = (
        rec.trajectory.nq,
        rec.trajectory.nv,
        rec.trajectory.n_wheels,
    );
    // A file with the exact record (`/naxle/trajectory`) reads its trajectory from there; the
    // per-sample topics are then the viewer's copies, at the view rate.
    let exact = summary
        .channels
        .values()
        .any(|c| c.topic == crate::TRAJECTORY_TOPIC);
    let columns = crate::blocks::column_count(nq, nv, w);
    let mut blocks: Vec<crate::blocks::Block> = Vec::new();
    let traj = &mut rec.trajectory;
    let mut balance_residual = Vec::new();
    let mut wheel_messages = 0usize;
    for_each_message(&bytes, &shown, |m| {
        *counts.entry(m.channel_id).or_default() += 1;
        first = first.min(m.log_time);
        last = last.max(m.log_time);
        let topic = m.topic;
        let bad = |e: String| format(format!("bad {topic} message at {} ns: {e}", m.log_time));
        let value = || -> Result<Value, McapError> {
            m.value()
                .map_err(bad)?
                .ok_or_else(|| bad(format!("unknown encoding `{}`", m.encoding)))
        };
        fn parse<T: serde::de::DeserializeOwned>(v: Value) -> Result<T, String> {
            serde_json::from_value(v).map_err(|e| e.to_string())
        }
        match topic {
            crate::TRAJECTORY_TOPIC => {
                let block = crate::blocks::decode_block(m.data).map_err(bad)?;
                if block.columns != columns {
                    return Err(bad(format!(
                        "the block has {} columns; the metadata's sizes give {columns}",
                        block.columns
                    )));
                }
                blocks.push(block);
            }
            // The viewer's copies of samples of the exact record.
            "/naxle/state" | "/naxle/energy" | "/naxle/wheels" if exact => {}
            "/naxle/state" => {
                let s: StateMsg = parse(value()?).map_err(bad)?;
                if s.q.len() != nq || s.v.len() != nv || s.tau.len() != w {
                    return Err(format(format!(
                        "{topic} message at {} ns has sizes q {}, v {}, tau {}; expected {nq}, {nv}, {w}",
                        m.log_time,
                        s.q.len(),
                        s.v.len(),
                        s.tau.len()
                    )));
                }
                traj.t.push(num(s.t));
                extend(&mut traj.q, &s.q);
                extend(&mut traj.v, &s.v);
                extend(&mut traj.tau, &s.tau);
            }
            "/naxle/energy" => {
                let e: EnergyMsg = parse(value()?).map_err(bad)?;
                traj.kinetic.push(num(e.kinetic));
                traj.potential.push(num(e.potential));
                traj.input_work.push(num(e.input_work));
                traj.dissipated.push(num(e.dissipated));
                balance_residual.push(num(e.balance_residual));
            }
            "/naxle/wheels" => {
                let msg: WheelsMsg = parse(value()?).map_err(bad)?;
                if msg.wheels.len() != w {
                    return Err(format(format!(
                        "{topic} message at {} ns has {} wheels; expected {w}",
                        m.log_time,
                        msg.wheels.len()
                    )));
                }
                wheel_messages += 1;
                for x in &msg.wheels {
                    let columns = traj.wheels.columns_mut();
                    for (quantity, column) in WheelOutputs::QUANTITIES.iter().zip(columns) {
                        column.push(match x.get(quantity.name) {
                            Some(value) => value.as_f64().unwrap_or(f64::NAN),
                            None => absent(quantity.name),
                        });
                    }
                }
            }
            topic if sensor_topics.contains_key(topic) => {
                let Some((_, log)) = sensor_topics.get(topic).and_then(|&i| sensors.get_mut(i))
                else {
                    return Ok(());
                };
                let expected = crate::proto::sensor(log.kind);
                if crate::proto::sensor_kind_of_schema(m.schema) != Some(log.kind) {
                    return Err(format(format!(
                        "{topic} has the schema `{}`; the sensor `{}` of kind `{}` needs \
                         `naxle.{}`",
                        m.schema,
                        log.name,
                        log.kind.name(),
                        expected.name
                    )));
                }
                push_measurement(log, &value()?).map_err(bad)?;
            }
            _ => {}
        }
        Ok(())
    })?;
    if exact {
        let samples: usize = blocks.iter().map(|b| b.samples).sum();
        if let Some(declared) = rec.metadata["samples"].as_u64() {
            if declared != samples as u64 {
                return Err(format(format!(
                    "{samples} samples on {} but the metadata says {declared}: they disagree",
                    crate::TRAJECTORY_TOPIC
                )));
            }
        }
        // (The per-sample topics were skipped: `traj` is still empty.)
        fill_from_blocks(&blocks, traj);
        let initial = rec.metadata["initial_energy"].as_f64();
        if let Err(why) = derive_outputs(&mut rec) {
            rec.warnings.push(format!(
                "the per-wheel outputs and the kinetic and potential energies are NaN: they are \
                 recomputed from the exact states in the recorded world, and {why}"
            ));
        }
        balance_residual = rec.trajectory.balance_residual_against(initial);
    } else {
        // Every sample has one message on each of the three topics (the writer writes them
        // together): arrays of other lengths would not be one trajectory.
        let samples = traj.t.len();
        for (topic, n) in [
            ("/naxle/energy", balance_residual.len()),
            ("/naxle/wheels", wheel_messages),
        ] {
            if n != samples {
                return Err(format(format!(
                    "{samples} samples on /naxle/state but {n} on {topic}: the topics disagree"
                )));
            }
        }
    }
    rec.balance_residual = balance_residual;
    rec.sensors = sensors.into_iter().map(|(_, log)| log).collect();
    let mut ids: Vec<_> = summary.channels.keys().copied().collect();
    ids.sort_unstable();
    for id in ids {
        let ch = &summary.channels[&id];
        rec.topics.push(TopicInfo {
            topic: ch.topic.clone(),
            schema: ch
                .schema
                .as_ref()
                .map(|s| s.name.clone())
                .unwrap_or_default(),
            encoding: ch.message_encoding.clone(),
            messages: counts.get(&id).copied().unwrap_or(0),
        });
    }
    rec.chunks = summary
        .stats
        .as_ref()
        .map(|s| s.chunk_count as u64)
        .unwrap_or(0);
    rec.time_range_ns = if first == u64::MAX {
        (0, 0)
    } else {
        (first, last)
    };
    Ok(rec)
}

/// Appends the samples of the exact record's `blocks` (each column-major, with the columns of
/// `crate::blocks::column_count`) to `traj`; its per-wheel outputs and kinetic and potential
/// energies are NaN ([`derive_outputs`] recomputes them).
fn fill_from_blocks(blocks: &[crate::blocks::Block], traj: &mut Trajectory) {
    let (nq, nv, w) = (traj.nq, traj.nv, traj.n_wheels);
    for b in blocks {
        let col = |c: usize| &b.values[c * b.samples..(c + 1) * b.samples];
        let energy = 1 + nq + nv + w;
        traj.t.extend_from_slice(col(0));
        for i in 0..b.samples {
            traj.q.extend((0..nq).map(|c| col(1 + c)[i]));
            traj.v.extend((0..nv).map(|c| col(1 + nq + c)[i]));
            traj.tau.extend((0..w).map(|c| col(1 + nq + nv + c)[i]));
        }
        traj.input_work.extend_from_slice(col(energy));
        traj.dissipated.extend_from_slice(col(energy + 1));
    }
    let n = traj.t.len();
    traj.kinetic = vec![f64::NAN; n];
    traj.potential = vec![f64::NAN; n];
    for column in traj.wheels.columns_mut() {
        column.clear();
        column.resize(n * w, f64::NAN);
    }
}

/// The largest world JSON a reader decompresses from [`crate::WORLD_ATTACHMENT`] (the largest
/// height maps, 16.7 M heights, take about 320 MB).
const MAX_WORLD_BYTES: usize = 1 << 29;

/// Recomputes the per-wheel outputs and the kinetic and potential energies of `traj` from its
/// exact states, with the robot and in the world of the metadata ([`Recording::model`],
/// [`Recording::world`]), as the run computed them: the same function of the state
/// ([`naxle_core::replay`]), so the values are the run's, bit for bit. An error says why the
/// robot or the world cannot be rebuilt.
fn derive_outputs(rec: &mut Recording) -> Result<(), String> {
    let (model, world) = (rec.model()?, rec.world()?);
    let traj = &mut rec.trajectory;
    #[derive(Default)]
    struct Collect {
        wheels: WheelOutputs,
        kinetic: Vec<f64>,
        potential: Vec<f64>,
    }
    impl naxle_core::SampleObserver for Collect {
        fn on_sample(&mut self, s: &naxle_core::Sample<'_>) -> std::ops::ControlFlow<()> {
            self.wheels.extend_from(s.wheels);
            self.kinetic.push(s.energy.kinetic);
            self.potential.push(s.energy.potential);
            std::ops::ControlFlow::Continue(())
        }
    }
    let mut out = Collect {
        wheels: WheelOutputs::with_capacity(traj.t.len() * traj.n_wheels),
        ..Default::default()
    };
    naxle_core::replay(&model, &world, traj, &mut out)
        .map_err(|e| format!("replaying the states failed ({e})"))?;
    (traj.wheels, traj.kinetic, traj.potential) = (out.wheels, out.kinetic, out.potential);
    Ok(())
}

/// The empty logs of the sensors the metadata lists (`sensors`: name, kind, topic), with the
/// topic of each; none when the metadata has no `sensors`.
fn sensor_logs(metadata: &Value, n_wheels: usize) -> Result<Vec<(String, SensorLog)>, String> {
    let list = match &metadata["sensors"] {
        Value::Null => return Ok(Vec::new()),
        Value::Array(list) if list.len() <= MAX_SENSORS => list,
        _ => {
            return Err(format!(
                "metadata `{METADATA_NAME}`: `sensors` is not a list of at most {MAX_SENSORS} \
                 sensors"
            ))
        }
    };
    let mut out: Vec<(String, SensorLog)> = Vec::with_capacity(list.len());
    for (i, entry) in list.iter().enumerate() {
        let bad = |what: &str| format!("metadata `{METADATA_NAME}`: `sensors[{i}]` {what}");
        let name = entry["name"]
            .as_str()
            .filter(|n| !n.is_empty())
            .ok_or_else(|| bad("has no `name`"))?;
        let kind = entry["kind"]
            .as_str()
            .and_then(|k| SensorKind::ALL.into_iter().find(|x| x.name() == k))
            .ok_or_else(|| bad("has no known `kind`"))?;
        let topic = match &entry["topic"] {
            Value::Null => crate::sensors::topic(name),
            Value::String(t) => t.clone(),
            _ => return Err(bad("has a `topic` that is not a string")),
        };
        if out.iter().any(|(t, l)| *t == topic || l.name == name) {
            return Err(bad("repeats the name or topic of another sensor"));
        }
        let widths: Vec<usize> = kind
            .channels()
            .iter()
            .map(|c| match c.width {
                ChannelWidth::Fixed(n) => n,
                ChannelWidth::PerWheel => n_wheels,
            })
            .collect();
        let channels = widths.len();
        out.push((
            topic,
            SensorLog {
                name: name.to_string(),
                kind,
                widths,
                t: Vec::new(),
                values: vec![Vec::new(); channels],
                truth: vec![Vec::new(); channels],
            },
        ));
    }
    Ok(out)
}

/// Appends the measurement `m` (a decoded sensor message) to `log`: every channel with its
/// width, in the message and in its `truth`.
fn push_measurement(log: &mut SensorLog, m: &Value) -> Result<(), String> {
    fn values(v: &Value, w: usize, what: &str) -> Result<Vec<f64>, String> {
        let xs: Vec<f64> = match v {
            Value::Array(a) => a.iter().map(|x| x.as_f64().unwrap_or(f64::NAN)).collect(),
            Value::Null => vec![f64::NAN],
            x => vec![x
                .as_f64()
                .ok_or_else(|| format!("`{what}` is not a number"))?],
        };
        if xs.len() == w {
            Ok(xs)
        } else {
            Err(format!("`{what}` has {} values; expected {w}", xs.len()))
        }
    }
    let t = m["t"].as_f64().unwrap_or(f64::NAN);
    let truth = &m["truth"];
    let mut rows = Vec::with_capacity(log.widths.len());
    for (c, channel) in log.kind.channels().iter().enumerate() {
        let w = log.widths[c];
        let value = values(&m[channel.name], w, channel.name)?;
        let exact = values(&truth[channel.name], w, &format!("truth.{}", channel.name))?;
        rows.push((value, exact));
    }
    log.t.push(t);
    for (c, (value, exact)) in rows.into_iter().enumerate() {
        log.values[c].extend(value);
        log.truth[c].extend(exact);
    }
    Ok(())
}

/// Calls `f(topic, log_time_ns, message)` for every message of the file, in file order, with
/// the message as a JSON value of its schema's fields (protobuf messages of naxle's and
/// Foxglove's schemas decoded, JSON messages parsed; NaN and infinities are `null`). Messages of
/// other encodings or schemas are skipped. A message that does not decode is an error.
pub fn visit_messages<F>(path: impl AsRef<Path>, mut f: F) -> Result<(), McapError>
where
    F: FnMut(&str, u64, &Value) -> Result<(), McapError>,
{
    let path = path.as_ref();
    let shown = path.display().to_string();
    let bytes = read_file(path)?;
    for_each_message(&bytes, &shown, |m| {
        match m.value().map_err(|reason| McapError::Format {
            path: shown.clone(),
            reason: format!("bad {} message at {} ns: {reason}", m.topic, m.log_time),
        })? {
            Some(value) => f(m.topic, m.log_time, &value),
            None => Ok(()),
        }
    })
}

/// The largest size one record of a file may declare (a chunk, compressed or uncompressed, a
/// message, an attachment): 256 MiB. naxle writes chunks of about 1 MiB; a larger claim is a
/// damaged or hostile file, refused before anything is allocated for it.
pub const MAX_RECORD_BYTES: usize = 1 << 28;

// Opcodes of the MCAP records (https://mcap.dev/spec).
const HEADER: u8 = 0x01;
const FOOTER: u8 = 0x02;
const SCHEMA: u8 = 0x03;
const CHANNEL: u8 = 0x04;
const MESSAGE: u8 = 0x05;
const CHUNK: u8 = 0x06;
const MESSAGE_INDEX: u8 = 0x07;
const CHUNK_INDEX: u8 = 0x08;
const ATTACHMENT: u8 = 0x09;
const ATTACHMENT_INDEX: u8 = 0x0A;
const STATISTICS: u8 = 0x0B;
const METADATA: u8 = 0x0C;
const METADATA_INDEX: u8 = 0x0D;
const SUMMARY_OFFSET: u8 = 0x0E;

/// A field of a record's content, as far as the MCAP library's parser is concerned.
#[derive(Clone, Copy)]
enum Field {
    /// Fixed-size fields, `n` bytes in all.
    Fixed(usize),
    /// A string or bytes: a `u32` length, then the bytes.
    Bytes32,
    /// Bytes: a `u64` length, then the bytes.
    Bytes64,
    /// A map of strings to strings: a `u32` length in bytes, then key and value strings.
    StringMap,
    /// A map or list of fixed-size entries: a `u32` length in bytes, then the entries.
    Table,
}

/// The layout of the content of a record with `opcode`, up to its last field with a length
/// (none: a record of fixed size, or one the library does not parse).
fn fields(opcode: u8) -> &'static [Field] {
    use Field::*;
    match opcode {
        HEADER => &[Bytes32, Bytes32],
        SCHEMA => &[Fixed(2), Bytes32, Bytes32, Bytes32],
        CHANNEL => &[Fixed(4), Bytes32, Bytes32, StringMap],
        CHUNK => &[Fixed(28), Bytes32, Bytes64],
        MESSAGE_INDEX => &[Fixed(2), Table],
        CHUNK_INDEX => &[Fixed(32), Table, Fixed(8), Bytes32, Fixed(16)],
        ATTACHMENT => &[Fixed(16), Bytes32, Bytes32, Bytes64, Fixed(4)],
        ATTACHMENT_INDEX => &[Fixed(40), Bytes32, Bytes32],
        STATISTICS => &[Fixed(42), Table],
        METADATA => &[Bytes32, StringMap],
        METADATA_INDEX => &[Fixed(16), Bytes32],
        _ => &[],
    }
}

fn record_name(opcode: u8) -> String {
    let name = match opcode {
        HEADER => "header",
        FOOTER => "footer",
        SCHEMA => "schema",
        CHANNEL => "channel",
        MESSAGE => "message",
        CHUNK => "chunk",
        MESSAGE_INDEX => "message index",
        CHUNK_INDEX => "chunk index",
        ATTACHMENT => "attachment",
        ATTACHMENT_INDEX => "attachment index",
        STATISTICS => "statistics",
        METADATA => "metadata",
        METADATA_INDEX => "metadata index",
        SUMMARY_OFFSET => "summary offset",
        0x0F => "data end",
        _ => return format!("opcode 0x{opcode:02x}"),
    };
    name.to_string()
}

/// Checks that every length inside the content `body` of a record fits in the record, before the
/// MCAP library parses it: the library reserves the length a string declares before it reads
/// the string, so a record of a few bytes declaring a 4 GiB string would ask for 4 GiB.
fn check_record(opcode: u8, body: &[u8]) -> Result<(), String> {
    let mut at = 0usize;
    let bad = |claim: u64, at: usize| {
        format!(
            "a {} record of {} bytes declares a field of {claim} bytes at byte {at}, \
             past its end: the file is damaged",
            record_name(opcode),
            body.len()
        )
    };
    // Takes `n` bytes at `at`.
    let take = |at: &mut usize, n: u64| -> Result<(), String> {
        let left = (body.len() - *at) as u64;
        if n > left {
            return Err(bad(n, *at));
        }
        *at += n as usize;
        Ok(())
    };
    let length = |at: &mut usize, width: usize| -> Result<u64, String> {
        let start = *at;
        take(at, width as u64)?;
        let mut le = [0u8; 8];
        le[..width].copy_from_slice(&body[start..start + width]);
        Ok(u64::from_le_bytes(le))
    };
    for field in fields(opcode) {
        match *field {
            Field::Fixed(n) => take(&mut at, n as u64)?,
            Field::Bytes32 | Field::Table => {
                let n = length(&mut at, 4)?;
                take(&mut at, n)?;
            }
            Field::Bytes64 => {
                let n = length(&mut at, 8)?;
                take(&mut at, n)?;
            }
            Field::StringMap => {
                let n = length(&mut at, 4)?;
                let start = at;
                if n > (body.len() - at) as u64 {
                    return Err(bad(n, at));
                }
                // Entries as the library reads them: key and value strings while the map lasts.
                while ((at - start) as u64) < n {
                    for _ in 0..2 {
                        let len = length(&mut at, 4)?;
                        take(&mut at, len)?;
                    }
                }
            }
        }
    }
    Ok(())
}

/// The records of `bytes[start..end]`, as `(opcode, offset, content)`, up to the first that does
/// not fit (the MCAP library reports that one itself).
fn records(bytes: &[u8], start: usize, end: usize) -> impl Iterator<Item = (u8, usize, &[u8])> {
    let mut at = start;
    std::iter::from_fn(move || {
        let head = bytes.get(at..at.checked_add(9)?.min(end))?;
        if head.len() < 9 {
            return None;
        }
        let len = u64::from_le_bytes(head[1..9].try_into().ok()?);
        let content = at + 9;
        let stop = usize::try_from(len)
            .ok()
            .and_then(|len| content.checked_add(len))
            .filter(|&stop| stop <= end)?;
        let record = (head[0], at, &bytes[content..stop]);
        at = stop;
        Some(record)
    })
}

/// Checks the summary section before the MCAP library reads it: only the records the format
/// allows there (a chunk, whose records the library would decompress and parse unchecked, is
/// refused), each with lengths that fit ([`check_record`]).
fn check_summary(bytes: &[u8]) -> Result<(), String> {
    // The footer (opcode, length, summary start, summary offset start, CRC) and the magic end
    // the file; the library reports a file without them.
    let Some(footer) = bytes.len().checked_sub(8 + 29).filter(|&f| f >= 8) else {
        return Ok(());
    };
    if bytes[footer] != FOOTER {
        return Ok(());
    }
    let start = u64::from_le_bytes(bytes[footer + 9..footer + 17].try_into().unwrap_or([0; 8]));
    let Some(start) = usize::try_from(start)
        .ok()
        .filter(|&s| s != 0 && s < bytes.len())
    else {
        return Ok(());
    };
    for (opcode, offset, content) in records(bytes, start, bytes.len() - 8) {
        match opcode {
            SCHEMA | CHANNEL | CHUNK_INDEX | ATTACHMENT_INDEX | STATISTICS | METADATA_INDEX
            | SUMMARY_OFFSET | FOOTER => {}
            op if op >= 0x80 => {}
            op => {
                return Err(format!(
                    "a {} record in the summary section (at byte {offset}), where the format \
                     allows none: the file is damaged",
                    record_name(op)
                ))
            }
        }
        check_record(opcode, content)?;
    }
    Ok(())
}

/// Checks the record an index of the summary points to, `offset..offset + length`, before the
/// MCAP library reads it: it lies in the file (the library slices the file with it unchecked),
/// it is one record of the kind `opcode`, and its lengths fit ([`check_record`]).
fn check_index(bytes: &[u8], offset: u64, length: u64, opcode: u8) -> Result<(), String> {
    let what = record_name(opcode);
    let outside = || {
        format!(
            "the summary's index of a {what} record points outside the file ({length} bytes \
             at offset {offset}, in a file of {} bytes)",
            bytes.len()
        )
    };
    let end = offset
        .checked_add(length)
        .filter(|&end| end <= bytes.len() as u64)
        .ok_or_else(outside)?;
    let (offset, end) = (offset as usize, end as usize);
    let mut found = records(bytes, offset, end);
    match (found.next(), found.next()) {
        (Some((op, _, content)), None) if op == opcode && offset + 9 + content.len() == end => {
            check_record(opcode, content)
        }
        _ => Err(format!(
            "the summary's index of a {what} record at offset {offset} does not point to one \
             {what} record: the file is damaged"
        )),
    }
}

/// One message, as [`for_each_message`] hands it over.
struct Message<'a> {
    channel_id: u16,
    topic: &'a str,
    /// The channel's message encoding (`protobuf`, `json`).
    encoding: &'a str,
    /// The channel's schema name (empty without a schema).
    schema: &'a str,
    log_time: u64,
    data: &'a [u8],
}

impl Message<'_> {
    /// The message as a JSON value with the field names of its schema: a JSON message as it is,
    /// a protobuf message of naxle's or of Foxglove's schemas decoded (NaN and infinities as
    /// `null`, as the JSON files write them). `None` for a message of another encoding or an
    /// unknown protobuf schema.
    fn value(&self) -> Result<Option<Value>, String> {
        match self.encoding {
            "json" => serde_json::from_slice(self.data)
                .map(Some)
                .map_err(|e| e.to_string()),
            "protobuf" => {
                // A channel without a schema: naxle's topics name their message.
                let schema = match (self.schema, self.topic) {
                    ("", "/naxle/state") => "naxle.State",
                    ("", "/naxle/body") => "naxle.Body",
                    ("", "/naxle/wheels") => "naxle.Wheels",
                    ("", "/naxle/energy") => "naxle.Energy",
                    (schema, _) => schema,
                };
                if let Some(spec) = crate::proto::by_schema_name(schema) {
                    return crate::proto::decode(spec, self.data).map(Some);
                }
                fn fox<T: prost::Message + Default + serde::Serialize>(
                    data: &[u8],
                ) -> Result<Option<Value>, String> {
                    let m = T::decode(data).map_err(|e| e.to_string())?;
                    serde_json::to_value(m).map(Some).map_err(|e| e.to_string())
                }
                match schema {
                    "foxglove.FrameTransforms" => {
                        fox::<foxglove::messages::FrameTransforms>(self.data)
                    }
                    "foxglove.SceneUpdate" => fox::<foxglove::messages::SceneUpdate>(self.data),
                    "foxglove.PoseInFrame" => fox::<foxglove::messages::PoseInFrame>(self.data),
                    _ => Ok(None),
                }
            }
            _ => Ok(None),
        }
    }
}

/// Reads a whole file into memory, checking the MCAP magic first (so that a large file of
/// another kind is refused after 8 bytes) and allocating fallibly (so that a file larger than
/// the memory available is an error, not an abort).
fn read_file(path: &Path) -> Result<Vec<u8>, McapError> {
    use std::io::Read;
    let shown = path.display().to_string();
    let io = |source| McapError::Io {
        path: shown.clone(),
        source,
    };
    let mut file = std::fs::File::open(path).map_err(io)?;
    let mut magic = [0u8; 8];
    let mut got = 0;
    while got < magic.len() {
        match file.read(&mut magic[got..]).map_err(io)? {
            0 => break,
            n => got += n,
        }
    }
    if &magic[..got] != mcap::MAGIC {
        return Err(McapError::Format {
            path: shown,
            reason: "not an MCAP file (it does not start with the MCAP magic bytes)".into(),
        });
    }
    let size = file.metadata().map_err(io)?.len();
    let size = usize::try_from(size).unwrap_or(usize::MAX);
    let mut bytes = Vec::new();
    bytes
        .try_reserve_exact(size)
        .map_err(|_| McapError::Format {
            path: shown.clone(),
            reason: format!("the file ({size} bytes) does not fit in memory"),
        })?;
    bytes.extend_from_slice(&magic);
    file.read_to_end(&mut bytes).map_err(io)?;
    Ok(bytes)
}

/// Calls `f` for every message of an MCAP file in memory, in file order, with every check the
/// format offers: chunk CRCs (before any message of the chunk is handed over), the data and
/// summary section CRCs, and [`MAX_RECORD_BYTES`] on every record. A message on a channel that
/// was never declared is an error.
fn for_each_message<F>(bytes: &[u8], shown: &str, mut f: F) -> Result<(), McapError>
where
    F: FnMut(Message<'_>) -> Result<(), McapError>,
{
    use mcap::records::Record;
    use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
    let mcap_err = |source| McapError::Mcap {
        path: shown.to_string(),
        source,
    };
    let options = LinearReaderOptions::default()
        .with_prevalidate_chunk_crcs(true)
        .with_validate_data_section_crc(true)
        .with_validate_summary_section_crc(true)
        .with_record_length_limit(MAX_RECORD_BYTES);
    let mut reader = LinearReader::new_with_options(options);
    let mut rest = bytes;
    // Channel id → (topic, encoding, schema id); schema id → name.
    let mut topics: BTreeMap<u16, (String, String, u16)> = BTreeMap::new();
    let mut schemas: BTreeMap<u16, String> = BTreeMap::new();
    while let Some(event) = reader.next_event() {
        match event.map_err(mcap_err)? {
            LinearReadEvent::ReadRequest(need) => {
                let len = need.min(rest.len());
                reader.insert(len).copy_from_slice(&rest[..len]);
                reader.notify_read(len);
                rest = &rest[len..];
            }
            // Every record's lengths are checked; only channels and messages are parsed.
            LinearReadEvent::Record { data, opcode } => {
                check_record(opcode, data).map_err(|reason| McapError::Format {
                    path: shown.to_string(),
                    reason,
                })?;
                if opcode != CHANNEL && opcode != MESSAGE && opcode != SCHEMA {
                    continue;
                }
                match mcap::parse_record(opcode, data).map_err(mcap_err)? {
                    Record::Schema { header, .. } => {
                        schemas.insert(header.id, header.name);
                    }
                    Record::Channel(channel) => {
                        topics.insert(
                            channel.id,
                            (channel.topic, channel.message_encoding, channel.schema_id),
                        );
                    }
                    Record::Message { header, data } => {
                        let (topic, encoding, schema_id) =
                            topics.get(&header.channel_id).ok_or_else(|| {
                            McapError::Format {
                                path: shown.to_string(),
                                reason: format!(
                                    "a message at {} ns on channel {}, which the file never declares",
                                    header.log_time, header.channel_id
                                ),
                            }
                        })?;
                        f(Message {
                            channel_id: header.channel_id,
                            topic,
                            encoding,
                            schema: schemas.get(schema_id).map_or("", String::as_str),
                            log_time: header.log_time,
                            data: &data,
                        })?;
                    }
                    _ => {}
                }
            }
        }
    }
    Ok(())
}
