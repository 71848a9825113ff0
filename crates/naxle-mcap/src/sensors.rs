//! The sensor topics: one `/naxle/sensors/<name>` per sensor (its measurements and their ground
//! truth, in the message of its kind, [`crate::proto::sensor`]) and, for an odometry,
//! `/naxle/sensors/<name>/pose` and `/naxle/sensors/<name>/truth_pose` (`foxglove.PoseInFrame`
//! in `world`, so that Foxglove's 3D panel draws the odometry beside the true pose).
//!
//! The measurements come from a [`SensorSuite`] the recorder feeds with every sample (a run being
//! recorded) or from the [`SensorLog`]s of a finished run ([`crate::write_run`]). The simulation
//! thread copies each new measurement into the sample's record ([`Measurements`], buffers reused:
//! nothing is allocated per sample once they have grown); the writer thread encodes it.

use naxle_core::{Sample, SensorConfig, SensorKind, SensorLog, SensorSuite};
use serde_json::{json, Value};

use crate::proto::{self, Kind, Out};
use crate::time_ns;

/// The prefix of the sensor topics: `/naxle/sensors/<name>`.
pub const SENSOR_TOPIC_PREFIX: &str = "/naxle/sensors/";

/// The topic of sensor `name`.
pub(crate) fn topic(name: &str) -> String {
    format!("{SENSOR_TOPIC_PREFIX}{name}")
}

/// One sensor of a recording: what both threads need to lay out and encode its measurements.
#[derive(Clone, Debug)]
pub(crate) struct Layout {
    pub name: String,
    pub kind: SensorKind,
    /// The width of each channel ([`SensorKind::channels`] order).
    pub widths: Vec<usize>,
    /// Its rate [Hz], when known (the metadata's `rate`).
    pub rate: Option<f64>,
}

impl Layout {
    /// Values of one measurement (or of its truth): the sum of the widths.
    fn row(&self) -> usize {
        self.widths.iter().sum()
    }

    /// Whether it has the `/pose` and `/truth_pose` topics (an odometry).
    pub fn has_pose(&self) -> bool {
        self.kind == SensorKind::Odometry
    }

    /// The metadata entry: `name`, `kind`, `rate` (null when unknown) and `topic`.
    pub fn metadata(&self) -> Value {
        json!({
            "name": self.name,
            "kind": self.kind.name(),
            "rate": self.rate,
            "topic": topic(&self.name),
        })
    }
}

/// The rate of sensor `i` of `configs` (an odometry: its encoders').
fn config_rate(configs: &[SensorConfig], i: usize) -> Option<f64> {
    match configs.get(i)? {
        SensorConfig::Imu(c) => Some(c.rate),
        SensorConfig::Encoders(c) => Some(c.rate),
        SensorConfig::MotorTorque(c) => Some(c.rate),
        SensorConfig::Gnss(c) => Some(c.rate),
        SensorConfig::Odometry(c) => c.rate.or_else(|| {
            configs.iter().find_map(|e| match e {
                SensorConfig::Encoders(e) if e.name == c.encoders => Some(e.rate),
                _ => None,
            })
        }),
    }
}

/// The layouts of `logs`, their rates from `configs` where a configuration of the same name and
/// kind is there.
pub(crate) fn layouts<'a>(
    logs: impl Iterator<Item = &'a SensorLog>,
    configs: &[SensorConfig],
) -> Vec<Layout> {
    logs.map(|log| {
        let rate = configs
            .iter()
            .position(|c| c.name() == log.name && c.kind() == log.kind)
            .and_then(|i| config_rate(configs, i));
        Layout {
            name: log.name.clone(),
            kind: log.kind,
            widths: log.widths.clone(),
            rate,
        }
    })
    .collect()
}

/// The measurements taken at one sample, flat: per measurement its sensor, log time and time,
/// and in `data` its values then its truth, channel by channel.
#[derive(Clone, Debug, Default)]
pub(crate) struct Measurements {
    pub sensor: Vec<usize>,
    pub ns: Vec<u64>,
    pub t: Vec<f64>,
    pub data: Vec<f64>,
}

impl Measurements {
    fn clear(&mut self) {
        self.sensor.clear();
        self.ns.clear();
        self.t.clear();
        self.data.clear();
    }

    fn push(&mut self, sensor: usize, ns: u64, log: &SensorLog, k: usize) {
        self.sensor.push(sensor);
        self.ns.push(ns);
        self.t.push(log.t[k]);
        for c in 0..log.widths.len() {
            self.data.extend_from_slice(log.value(c, k));
        }
        for c in 0..log.widths.len() {
            self.data.extend_from_slice(log.truth_at(c, k));
        }
    }
}

/// Where a recorder's measurements come from (on the simulation thread).
pub(crate) enum Feed {
    /// A suite measuring the samples as they come; per sensor, the time of the last measurement
    /// passed on (its logs keep only the latest measurement).
    Suite(Box<SensorSuite>, Vec<Option<u64>>),
    /// The logs of a finished run (with the configurations known of them); per log, its next
    /// row.
    Logs(Vec<SensorLog>, Vec<SensorConfig>, Vec<usize>),
}

impl Feed {
    /// A feed measuring with `suite` (reset, and keeping only the latest measurement of each
    /// sensor: the recorder passes each on as it is taken).
    pub fn suite(mut suite: SensorSuite) -> Feed {
        suite.reset();
        suite.set_history(false);
        let n = suite.len();
        Feed::Suite(Box::new(suite), vec![None; n])
    }

    /// A feed replaying `logs` (`configs`: the configurations known of them, may be empty).
    pub fn logs(logs: Vec<SensorLog>, configs: Vec<SensorConfig>) -> Feed {
        let n = logs.len();
        Feed::Logs(logs, configs, vec![0; n])
    }

    /// The layouts of its sensors.
    pub fn layouts(&self) -> Vec<Layout> {
        match self {
            Feed::Suite(suite, _) => layouts(suite.logs(), suite.configs()),
            Feed::Logs(logs, configs, _) => layouts(logs.iter(), configs),
        }
    }

    /// Observes sample `s` (logged at `ns`; `offset_ns` is the time base's offset) and puts the
    /// measurements it brings into `out` (cleared first).
    pub fn sample(&mut self, s: &Sample<'_>, ns: u64, offset_ns: u64, out: &mut Measurements) {
        out.clear();
        match self {
            Feed::Suite(suite, last) => {
                suite.observe(s);
                for ((i, log), last) in suite.logs().enumerate().zip(last.iter_mut()) {
                    let Some(k) = log.len().checked_sub(1) else {
                        continue;
                    };
                    // Every measurement of a sensor has a later time than the one before.
                    let bits = log.t[k].to_bits();
                    if *last != Some(bits) {
                        *last = Some(bits);
                        out.push(i, ns, log, k);
                    }
                }
            }
            Feed::Logs(logs, _, next) => {
                for (i, (log, next)) in logs.iter().zip(next.iter_mut()).enumerate() {
                    while *next < log.len() && log.t[*next] <= s.t {
                        let m_ns = time_ns(log.t[*next]).saturating_add(offset_ns);
                        out.push(i, m_ns, log, *next);
                        *next += 1;
                    }
                }
            }
        }
    }
}

/// Encodes the measurements of a sample on the writer thread, into reused buffers.
pub(crate) struct SensorEncoder {
    layouts: Vec<Layout>,
    buf: Vec<u8>,
    inner: Vec<u8>,
    inner2: Vec<u8>,
}

/// The tag of `truth` in a measurement message (timestamp 1, t 2).
const TRUTH: u32 = 3;

impl SensorEncoder {
    pub fn new(layouts: Vec<Layout>) -> SensorEncoder {
        SensorEncoder {
            layouts,
            buf: Vec::with_capacity(1 << 9),
            inner: Vec::with_capacity(1 << 8),
            inner2: Vec::with_capacity(1 << 6),
        }
    }

    /// Encodes every measurement of `m`, calling `put(k, ns, message)` with `k` the topic's
    /// number among the sensor topics (see [`sensor_topics`]).
    pub fn encode<E>(
        &mut self,
        m: &Measurements,
        mut put: impl FnMut(usize, u64, &[u8]) -> Result<(), E>,
    ) -> Result<(), E> {
        let mut at = 0;
        for (j, &i) in m.sensor.iter().enumerate() {
            let Some(layout) = self.layouts.get(i) else {
                continue;
            };
            let row = layout.row();
            let Some(data) = m.data.get(at..at + 2 * row) else {
                return Ok(());
            };
            at += 2 * row;
            let (values, truth) = data.split_at(row);
            let (ns, t) = (m.ns[j], m.t[j]);
            let spec = proto::sensor(layout.kind);
            let fields = &spec.nested[0].fields;
            // The truth, then the message around it.
            self.inner.clear();
            write_channels(&mut Out(&mut self.inner), 1, fields, &layout.widths, truth);
            self.buf.clear();
            let mut o = Out(&mut self.buf);
            o.stamp(1, ns);
            o.double(2, t);
            o.bytes(TRUTH, &self.inner);
            write_channels(&mut o, TRUTH + 1, fields, &layout.widths, values);
            let topic = topic_index(&self.layouts, i);
            put(topic, ns, &self.buf)?;
            if layout.has_pose() {
                let pose = layout
                    .kind
                    .channels()
                    .iter()
                    .position(|c| c.name == "pose")
                    .map_or(0, |c| layout.widths[..c].iter().sum());
                for (k, src) in [values, truth].into_iter().enumerate() {
                    let p = src.get(pose..pose + 3).unwrap_or(&[0.0; 3]);
                    pose_in_frame(&mut self.buf, &mut self.inner, &mut self.inner2, ns, p);
                    put(topic + 1 + k, ns, &self.buf)?;
                }
            }
        }
        Ok(())
    }
}

/// Writes the channels of `data` (laid out by `widths`) as fields `first, first + 1, …`.
fn write_channels(
    o: &mut Out<'_>,
    first: u32,
    fields: &[(String, Kind)],
    widths: &[usize],
    data: &[f64],
) {
    let mut at = 0;
    for (c, ((_, kind), &w)) in fields.iter().zip(widths).enumerate() {
        let xs = &data[at..at + w];
        at += w;
        let tag = first + c as u32;
        match (kind, xs) {
            (Kind::Double, [x]) => o.double(tag, *x),
            _ => o.doubles(tag, xs),
        }
    }
}

/// A `foxglove.PoseInFrame` (timestamp 1, frame_id 2, pose 3: position 1 (`Vector3` x y z =
/// 1 2 3), orientation 2 (`Quaternion` x y z w = 1 2 3 4)) of the planar pose `x, y, ψ` at
/// `z = 0` in `world`, every field written (so `-0.0` survives), into `buf`.
fn pose_in_frame(
    buf: &mut Vec<u8>,
    inner: &mut Vec<u8>,
    inner2: &mut Vec<u8>,
    ns: u64,
    pose: &[f64],
) {
    let (x, y, yaw) = (pose[0], pose[1], pose[2]);
    let (s, c) = (0.5 * yaw).sin_cos();
    inner.clear();
    inner2.clear();
    let mut v = Out(inner2);
    v.double(1, x);
    v.double(2, y);
    v.double(3, 0.0);
    Out(inner).bytes(1, inner2);
    inner2.clear();
    let mut q = Out(inner2);
    q.double(1, 0.0);
    q.double(2, 0.0);
    q.double(3, s);
    q.double(4, c);
    Out(inner).bytes(2, inner2);
    buf.clear();
    let mut o = Out(buf);
    o.stamp(1, ns);
    o.bytes(2, b"world");
    o.bytes(3, inner);
}

/// The number of the message topic of sensor `i` among the sensor topics.
fn topic_index(layouts: &[Layout], i: usize) -> usize {
    layouts[..i]
        .iter()
        .map(|l| if l.has_pose() { 3 } else { 1 })
        .sum()
}

/// The sensor topics of `layouts`, in order: `(topic, schema name, schema data)`.
pub(crate) fn sensor_topics(layouts: &[Layout]) -> Vec<(String, String, Vec<u8>)> {
    use foxglove::Encode;
    let mut out = Vec::new();
    for l in layouts {
        let (name, data) = proto::schema(proto::sensor(l.kind));
        out.push((topic(&l.name), name, data));
        if l.has_pose() {
            if let Some(s) = foxglove::messages::PoseInFrame::get_schema() {
                for suffix in ["pose", "truth_pose"] {
                    out.push((
                        format!("{}/{suffix}", topic(&l.name)),
                        s.name.clone(),
                        s.data.clone().into_owned(),
                    ));
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn message_names_follow_the_kinds() {
        let names: Vec<String> = SensorKind::ALL
            .iter()
            .map(|&k| proto::sensor(k).name.clone())
            .collect();
        assert_eq!(
            names,
            [
                "ImuMeasurement",
                "EncodersMeasurement",
                "MotorTorqueMeasurement",
                "GnssMeasurement",
                "OdometryMeasurement"
            ]
        );
        for kind in SensorKind::ALL {
            let spec = proto::sensor(kind);
            let channels: Vec<&str> = kind.channels().iter().map(|c| c.name).collect();
            let fields: Vec<&str> = spec.fields[3..].iter().map(|f| f.0.as_str()).collect();
            assert_eq!(fields, channels);
            let truth: Vec<&str> = spec.nested[0].fields.iter().map(|f| f.0.as_str()).collect();
            assert_eq!(truth, channels);
            assert_eq!(
                proto::sensor_kind_of_schema(&format!("naxle.{}", spec.name)),
                Some(kind)
            );
        }
    }

    #[test]
    fn a_measurement_decodes_back_and_truncations_never_panic() {
        let layout = Layout {
            name: "gps".into(),
            kind: SensorKind::Gnss,
            widths: vec![3, 1],
            rate: Some(10.0),
        };
        let mut m = Measurements::default();
        m.sensor.push(0);
        m.ns.push(1_500_000_000);
        m.t.push(1.5);
        // Values (an outage: NaN, valid 0), then the truth.
        m.data
            .extend([f64::NAN, f64::NAN, f64::NAN, 0.0, 1.0, -0.0, 2.5, 1.0]);
        let mut encoder = SensorEncoder::new(vec![layout]);
        let mut written = Vec::new();
        encoder
            .encode(&m, |k, ns, data| {
                written.push((k, ns, data.to_vec()));
                Ok::<(), ()>(())
            })
            .unwrap();
        assert_eq!(written.len(), 1);
        let (k, ns, data) = &written[0];
        assert_eq!((*k, *ns), (0, 1_500_000_000));
        let spec = proto::sensor(SensorKind::Gnss);
        let v = proto::decode(spec, data).unwrap();
        assert_eq!(v["t"], 1.5);
        assert_eq!(v["position"], json!([null, null, null]));
        assert_eq!(v["valid"], 0.0);
        assert_eq!(v["truth"]["position"], json!([1.0, -0.0, 2.5]));
        assert_eq!(v["truth"]["valid"], 1.0);
        for n in 0..data.len() {
            let _ = proto::decode(spec, &data[..n]);
        }
    }
}
