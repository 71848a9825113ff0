//! Reading a recording back.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use mcap::{MessageStream, Summary};
use naxle_core::WheelOutputs;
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
    /// Size of `q`.
    pub nq: usize,
    /// Size of `v`.
    pub nv: usize,
    /// Number of wheels `W`.
    pub n_wheels: usize,
    /// Names of the entries of `q`.
    pub q_names: Vec<String>,
    /// Names of the entries of `v`.
    pub v_names: Vec<String>,
    /// Sample times [s], `T`.
    pub t: Vec<f64>,
    /// Configurations, `T × nq`.
    pub q: Vec<f64>,
    /// Velocities, `T × nv`.
    pub v: Vec<f64>,
    /// Torques, `T × W`.
    pub tau: Vec<f64>,
    /// Per-wheel outputs of `/naxle/wheels`, each `T × W` (`terrain_height` is 0 in files
    /// written before v2, which lack it).
    pub wheels: WheelOutputs,
    /// Kinetic energy, `T`.
    pub kinetic: Vec<f64>,
    /// Potential energy, `T`.
    pub potential: Vec<f64>,
    /// Cumulative input work, `T`.
    pub input_work: Vec<f64>,
    /// Cumulative dissipated energy, `T`.
    pub dissipated: Vec<f64>,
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
        self.t.len()
    }

    /// Whether there are no samples.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// `q` of sample `k`.
    pub fn q_at(&self, k: usize) -> &[f64] {
        &self.q[k * self.nq..(k + 1) * self.nq]
    }

    /// `v` of sample `k`.
    pub fn v_at(&self, k: usize) -> &[f64] {
        &self.v[k * self.nv..(k + 1) * self.nv]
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

#[derive(Deserialize)]
struct WheelMsg {
    normal_load: Option<f64>,
    slip_ratio: Option<f64>,
    slip_angle: Option<f64>,
    slip_velocity: Option<f64>,
    force_x: Option<f64>,
    force_y: Option<f64>,
    rolling_moment: Option<f64>,
    rho_dot: Option<f64>,
    eta_dot: Option<f64>,
    upper_compression: Option<f64>,
    lower_compression: Option<f64>,
    /// Absent in files written before v2, which were all on flat ground: 0 then. (`null`, a
    /// non-finite value, reads as NaN like every other field.)
    #[serde(default = "flat_ground")]
    terrain_height: Option<f64>,
}

fn flat_ground() -> Option<f64> {
    Some(0.0)
}

#[derive(Deserialize)]
struct WheelsMsg {
    wheels: Vec<WheelMsg>,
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
    let bytes = std::fs::read(path).map_err(|source| McapError::Io {
        path: shown.clone(),
        source,
    })?;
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
    rec.nq = size("nq")?;
    rec.nv = size("nv")?;
    rec.n_wheels = size("n_wheels")?;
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
    let (nq, nv, w) = (rec.nq, rec.nv, rec.n_wheels);
    for message in MessageStream::new(&bytes).map_err(mcap_err)? {
        let m = message.map_err(mcap_err)?;
        *counts.entry(m.channel.id).or_default() += 1;
        first = first.min(m.log_time);
        last = last.max(m.log_time);
        let topic = m.channel.topic.as_str();
        let bad =
            |e: serde_json::Error| format(format!("bad {topic} message at {} ns: {e}", m.log_time));
        match topic {
            "/naxle/state" => {
                let s: StateMsg = serde_json::from_slice(&m.data).map_err(bad)?;
                if s.q.len() != nq || s.v.len() != nv || s.tau.len() != w {
                    return Err(format(format!(
                        "{topic} message at {} ns has sizes q {}, v {}, tau {}; expected {nq}, {nv}, {w}",
                        m.log_time,
                        s.q.len(),
                        s.v.len(),
                        s.tau.len()
                    )));
                }
                rec.t.push(num(s.t));
                extend(&mut rec.q, &s.q);
                extend(&mut rec.v, &s.v);
                extend(&mut rec.tau, &s.tau);
            }
            "/naxle/energy" => {
                let e: EnergyMsg = serde_json::from_slice(&m.data).map_err(bad)?;
                rec.kinetic.push(num(e.kinetic));
                rec.potential.push(num(e.potential));
                rec.input_work.push(num(e.input_work));
                rec.dissipated.push(num(e.dissipated));
                rec.balance_residual.push(num(e.balance_residual));
            }
            "/naxle/wheels" => {
                let msg: WheelsMsg = serde_json::from_slice(&m.data).map_err(bad)?;
                if msg.wheels.len() != w {
                    return Err(format(format!(
                        "{topic} message at {} ns has {} wheels; expected {w}",
                        m.log_time,
                        msg.wheels.len()
                    )));
                }
                let o = &mut rec.wheels;
                for x in &msg.wheels {
                    o.normal_load.push(num(x.normal_load));
                    o.slip_ratio.push(num(x.slip_ratio));
                    o.slip_angle.push(num(x.slip_angle));
                    o.slip_velocity.push(num(x.slip_velocity));
                    o.force_x.push(num(x.force_x));
                    o.force_y.push(num(x.force_y));
                    o.rolling_moment.push(num(x.rolling_moment));
                    o.rho_dot.push(num(x.rho_dot));
                    o.eta_dot.push(num(x.eta_dot));
                    o.upper_compression.push(num(x.upper_compression));
                    o.lower_compression.push(num(x.lower_compression));
                    o.terrain_height.push(num(x.terrain_height));
                }
            }
            _ => {}
        }
    }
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
    let bytes = std::fs::read(path).map_err(|source| McapError::Io {
        path: shown.clone(),
        source,
    })?;
    let mcap_err = |source| McapError::Mcap {
        path: shown.clone(),
        source,
    };
    for message in MessageStream::new(&bytes).map_err(mcap_err)? {
        let m = message.map_err(mcap_err)?;
        f(&m.channel.topic, m.log_time, &m.data)?;
    }
    Ok(())
}
