//! Reading a recording back.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use mcap::Summary;
use naxle_core::{Trajectory, WheelOutputs};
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
    /// The samples of `/naxle/state`, `/naxle/energy` and `/naxle/wheels` (per-wheel
    /// quantities absent from older files: `terrain_height` is 0 in files written before v2,
    /// which were on flat ground; any other is NaN).
    pub trajectory: Trajectory,
    /// Names of the entries of `q`.
    pub q_names: Vec<String>,
    /// Names of the entries of `v`.
    pub v_names: Vec<String>,
    /// Energy-balance residual, `T`.
    pub balance_residual: Vec<f64>,
    /// Every channel with its message count, in channel-id order.
    pub topics: Vec<TopicInfo>,
    /// Attachments (the scenario file, when the run had one).
    pub attachments: Vec<ScenarioFile>,
    /// Number of chunks.
    pub chunks: u64,
    /// First and last message time [ns].
    pub time_range_ns: (u64, u64),
}

impl Recording {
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
/// `terrain_height` (they were all on flat ground: 0); anything else absent reads as NaN.
fn absent(quantity: &str) -> f64 {
    if quantity == "terrain_height" {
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
    let summary = Summary::read(&bytes)
        .map_err(mcap_err)?
        .ok_or_else(|| format("no summary section: the file was not finished".into()))?;

    let mut rec = Recording {
        path: path.to_path_buf(),
        ..Default::default()
    };
    for mi in &summary.metadata_indexes {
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
    let size = |key: &str| -> Result<usize, McapError> {
        rec.metadata[key]
            .as_u64()
            .map(|n| n as usize)
            .ok_or_else(|| format(format!("metadata `{METADATA_NAME}` lacks `{key}`")))
    };
    let t = &mut rec.trajectory;
    t.nq = size("nq")?;
    t.nv = size("nv")?;
    t.n_wheels = size("n_wheels")?;
    let names = |key: &str| -> Vec<String> {
        serde_json::from_value(rec.metadata[key].clone()).unwrap_or_default()
    };
    rec.q_names = names("q_names");
    rec.v_names = names("v_names");

    for ai in &summary.attachment_indexes {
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
    let traj = &mut rec.trajectory;
    let mut balance_residual = Vec::new();
    for_each_message(&bytes, &shown, |m| {
        *counts.entry(m.channel_id).or_default() += 1;
        first = first.min(m.log_time);
        last = last.max(m.log_time);
        let topic = m.topic;
        let bad =
            |e: serde_json::Error| format(format!("bad {topic} message at {} ns: {e}", m.log_time));
        match topic {
            "/naxle/state" => {
                let s: StateMsg = serde_json::from_slice(m.data).map_err(bad)?;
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
                let e: EnergyMsg = serde_json::from_slice(m.data).map_err(bad)?;
                traj.kinetic.push(num(e.kinetic));
                traj.potential.push(num(e.potential));
                traj.input_work.push(num(e.input_work));
                traj.dissipated.push(num(e.dissipated));
                balance_residual.push(num(e.balance_residual));
            }
            "/naxle/wheels" => {
                let msg: WheelsMsg = serde_json::from_slice(m.data).map_err(bad)?;
                if msg.wheels.len() != w {
                    return Err(format(format!(
                        "{topic} message at {} ns has {} wheels; expected {w}",
                        m.log_time,
                        msg.wheels.len()
                    )));
                }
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
            _ => {}
        }
        Ok(())
    })?;
    rec.balance_residual = balance_residual;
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

/// Calls `f(topic, log_time_ns, json_bytes)` for every message of the file, in file order.
pub fn visit_messages<F>(path: impl AsRef<Path>, mut f: F) -> Result<(), McapError>
where
    F: FnMut(&str, u64, &[u8]) -> Result<(), McapError>,
{
    let path = path.as_ref();
    let shown = path.display().to_string();
    let bytes = read_file(path)?;
    for_each_message(&bytes, &shown, |m| f(m.topic, m.log_time, m.data))
}

/// The largest size one record of a file may declare (a chunk, compressed or uncompressed, a
/// message, an attachment): 256 MiB. naxle writes chunks of about 1 MiB; a larger claim is a
/// damaged or hostile file, refused before anything is allocated for it.
pub const MAX_RECORD_BYTES: usize = 1 << 28;

/// One message, as [`for_each_message`] hands it over.
struct Message<'a> {
    channel_id: u16,
    topic: &'a str,
    log_time: u64,
    data: &'a [u8],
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
    let mut topics: BTreeMap<u16, String> = BTreeMap::new();
    while let Some(event) = reader.next_event() {
        match event.map_err(mcap_err)? {
            LinearReadEvent::ReadRequest(need) => {
                let len = need.min(rest.len());
                reader.insert(len).copy_from_slice(&rest[..len]);
                reader.notify_read(len);
                rest = &rest[len..];
            }
            LinearReadEvent::Record { data, opcode } => {
                match mcap::parse_record(opcode, data).map_err(mcap_err)? {
                    Record::Channel(channel) => {
                        topics.insert(channel.id, channel.topic);
                    }
                    Record::Message { header, data } => {
                        let topic = topics.get(&header.channel_id).ok_or_else(|| {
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
