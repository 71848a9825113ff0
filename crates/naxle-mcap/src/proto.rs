//! naxle's own protobuf messages (`naxle.State`, `naxle.Body`, `naxle.Wheels`, `naxle.Energy`):
//! their field lists ([`Spec`], the one home of each message's fields, numbers and types), the
//! schema each file carries (a `FileDescriptorSet` built from the spec), the wire encoding
//! ([`Out`]) and a decoder that turns a message back into the JSON value of the same shape
//! ([`decode`]: field names as keys, NaN and infinities as `null`, as v1's JSON messages).
//!
//! Field numbers are the 1-based positions in the spec and never change meaning: a field is
//! only ever appended. Every field is written, zeros and `-0.0` included (valid proto3: a
//! parser reads an explicit default like any value), so values round-trip bit for bit; repeated
//! doubles are packed.

use std::sync::OnceLock;

use naxle_core::{ChannelWidth, SensorKind, WheelOutputs};
use prost::encoding::{decode_key, decode_varint, encode_key, encode_varint, WireType};
use prost::Message as _;
use prost_types::field_descriptor_proto::{Label, Type};
use prost_types::{DescriptorProto, FieldDescriptorProto, FileDescriptorProto, FileDescriptorSet};
use serde_json::{Map, Number, Value};

/// The protobuf package of naxle's messages.
pub(crate) const PACKAGE: &str = "naxle";

/// The type of one field.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Kind {
    /// `double`.
    Double,
    /// `repeated double` (packed).
    Doubles,
    /// `uint32`.
    Uint32,
    /// `string`.
    Str,
    /// `bytes` (its length in the JSON form of [`decode`]).
    Bytes,
    /// `google.protobuf.Timestamp` (`{sec, nsec}` in the JSON form, as Foxglove writes it).
    Stamp,
    /// `repeated` of the nested message `nested[k]` of the spec.
    Messages(usize),
    /// The nested message `nested[k]` of the spec (one, not repeated).
    Message(usize),
}

/// One message: its name and its fields in field-number order.
#[derive(Clone, Debug)]
pub(crate) struct Spec {
    /// Message name (without the package).
    pub name: String,
    /// `(name, kind)`; field number = position + 1.
    pub fields: Vec<(String, Kind)>,
    /// Nested message types.
    pub nested: Vec<Spec>,
}

fn fields(list: &[(&str, Kind)]) -> Vec<(String, Kind)> {
    list.iter().map(|(n, k)| (n.to_string(), *k)).collect()
}

/// Timestamp and `t`, first in every naxle message.
const HEAD: [(&str, Kind); 2] = [("timestamp", Kind::Stamp), ("t", Kind::Double)];

/// The per-wheel fields of `naxle.Wheels.Wheel` before the quantities of
/// [`WheelOutputs::QUANTITIES`] (which follow, in that order).
pub(crate) const WHEEL_STATE_FIELDS: [&str; 9] = [
    "tau",
    "theta_w",
    "theta_m",
    "theta_w_dot",
    "theta_m_dot",
    "eta",
    "rho",
    "h",
    "h_dot",
];

/// The body pose and rate fields of `naxle.Body`, after the head.
pub(crate) const BODY_FIELDS: [&str; 14] = [
    "x",
    "y",
    "z",
    "roll",
    "pitch",
    "yaw",
    "x_dot",
    "y_dot",
    "z_dot",
    "roll_dot",
    "pitch_dot",
    "yaw_dot",
    "forward_speed",
    "lateral_speed",
];

/// The energy fields of `naxle.Energy`, after the head.
pub(crate) const ENERGY_FIELDS: [&str; 6] = [
    "kinetic",
    "potential",
    "total",
    "input_work",
    "dissipated",
    "balance_residual",
];

fn with_head(rest: impl IntoIterator<Item = (String, Kind)>) -> Vec<(String, Kind)> {
    let mut v = fields(&HEAD);
    v.extend(rest);
    v
}

fn doubles(names: &[&str]) -> Vec<(String, Kind)> {
    names
        .iter()
        .map(|n| (n.to_string(), Kind::Double))
        .collect()
}

/// `naxle.State`: the exact state of a sample.
pub(crate) fn state() -> &'static Spec {
    static S: OnceLock<Spec> = OnceLock::new();
    S.get_or_init(|| Spec {
        name: "State".into(),
        fields: with_head(fields(&[
            ("q", Kind::Doubles),
            ("v", Kind::Doubles),
            ("tau", Kind::Doubles),
        ])),
        nested: vec![],
    })
}

/// `naxle.Body`.
pub(crate) fn body() -> &'static Spec {
    static S: OnceLock<Spec> = OnceLock::new();
    S.get_or_init(|| Spec {
        name: "Body".into(),
        fields: with_head(doubles(&BODY_FIELDS)),
        nested: vec![],
    })
}

/// `naxle.Wheels` with its nested `Wheel`.
pub(crate) fn wheels() -> &'static Spec {
    static S: OnceLock<Spec> = OnceLock::new();
    S.get_or_init(|| {
        let mut wheel = fields(&[
            ("index", Kind::Uint32),
            ("axle", Kind::Uint32),
            ("side", Kind::Str),
        ]);
        wheel.extend(doubles(&WHEEL_STATE_FIELDS));
        wheel.extend(
            WheelOutputs::QUANTITIES
                .iter()
                .map(|q| (q.name.to_string(), Kind::Double)),
        );
        Spec {
            name: "Wheels".into(),
            fields: with_head(fields(&[("wheels", Kind::Messages(0))])),
            nested: vec![Spec {
                name: "Wheel".into(),
                fields: wheel,
                nested: vec![],
            }],
        }
    })
}

/// `naxle.Energy`.
pub(crate) fn energy() -> &'static Spec {
    static S: OnceLock<Spec> = OnceLock::new();
    S.get_or_init(|| Spec {
        name: "Energy".into(),
        fields: with_head(doubles(&ENERGY_FIELDS)),
        nested: vec![],
    })
}

/// `naxle.TrajectoryBlock`: consecutive samples of the exact record (`crate::blocks`).
pub(crate) fn trajectory_block() -> &'static Spec {
    static S: OnceLock<Spec> = OnceLock::new();
    S.get_or_init(|| Spec {
        name: "TrajectoryBlock".into(),
        fields: with_head(fields(&[
            ("samples", Kind::Uint32),
            ("columns", Kind::Uint32),
            ("order", Kind::Uint32),
            ("data", Kind::Bytes),
        ])),
        nested: vec![],
    })
}

/// The message of a measurement of a sensor of `kind` (`naxle.ImuMeasurement`, …), derived
/// from [`SensorKind::channels`], the one list of a kind's channels: `timestamp`, `t`, `truth`
/// (a nested `Truth` with the same channel fields, the ground truth), then one field per
/// channel, named as the channel (`double` for a channel of width 1, packed `repeated double`
/// otherwise). A channel appended to a kind is appended to both messages, so the numbers keep
/// their meaning.
pub(crate) fn sensor(kind: SensorKind) -> &'static Spec {
    static S: OnceLock<Vec<Spec>> = OnceLock::new();
    let all = S.get_or_init(|| {
        SensorKind::ALL
            .iter()
            .map(|&kind| {
                let channels: Vec<(String, Kind)> = kind
                    .channels()
                    .iter()
                    .map(|c| {
                        let k = if c.width == ChannelWidth::Fixed(1) {
                            Kind::Double
                        } else {
                            Kind::Doubles
                        };
                        (c.name.to_string(), k)
                    })
                    .collect();
                let mut fields = with_head([("truth".to_string(), Kind::Message(0))]);
                fields.extend(channels.iter().cloned());
                Spec {
                    name: sensor_message_name(kind),
                    fields,
                    nested: vec![Spec {
                        name: "Truth".into(),
                        fields: channels,
                        nested: vec![],
                    }],
                }
            })
            .collect()
    });
    let k = SensorKind::ALL.iter().position(|&k| k == kind).unwrap_or(0);
    &all[k]
}

/// `ImuMeasurement`, `MotorTorqueMeasurement`, …: the kind's name in CamelCase.
fn sensor_message_name(kind: SensorKind) -> String {
    let mut name: String = kind
        .name()
        .split('_')
        .map(|part| {
            let mut chars = part.chars();
            chars.next().map_or_else(String::new, |first| {
                first.to_ascii_uppercase().to_string() + chars.as_str()
            })
        })
        .collect();
    name.push_str("Measurement");
    name
}

/// The sensor kind whose measurement message is named `name` (`naxle.ImuMeasurement`, …).
pub(crate) fn sensor_kind_of_schema(name: &str) -> Option<SensorKind> {
    let short = name.strip_prefix("naxle.")?;
    SensorKind::ALL
        .into_iter()
        .find(|&k| sensor(k).name == short)
}

/// The spec of the naxle message named `name` (`naxle.State`, …, `naxle.ImuMeasurement`, …).
pub(crate) fn by_schema_name(name: &str) -> Option<&'static Spec> {
    let short = name.strip_prefix("naxle.")?;
    [state(), body(), wheels(), energy(), trajectory_block()]
        .into_iter()
        .chain(SensorKind::ALL.into_iter().map(sensor))
        .find(|s| s.name == short)
}

/// The file `google/protobuf/timestamp.proto`, taken from a Foxglove schema that depends on it.
fn timestamp_file() -> FileDescriptorProto {
    static F: OnceLock<FileDescriptorProto> = OnceLock::new();
    F.get_or_init(|| {
        use foxglove::Encode;
        let schema = foxglove::messages::FrameTransform::get_schema()
            .expect("a Foxglove message has a schema");
        FileDescriptorSet::decode(&*schema.data)
            .expect("Foxglove's descriptor decodes")
            .file
            .into_iter()
            .find(|f| f.name() == "google/protobuf/timestamp.proto")
            .expect("FrameTransform depends on google.protobuf.Timestamp")
    })
    .clone()
}

fn descriptor(spec: &Spec, scope: &str) -> DescriptorProto {
    let full = format!("{scope}.{}", spec.name);
    DescriptorProto {
        name: Some(spec.name.clone()),
        field: spec
            .fields
            .iter()
            .enumerate()
            .map(|(k, (name, kind))| {
                let (ty, label, type_name) = match kind {
                    Kind::Double => (Type::Double, Label::Optional, None),
                    Kind::Doubles => (Type::Double, Label::Repeated, None),
                    Kind::Uint32 => (Type::Uint32, Label::Optional, None),
                    Kind::Str => (Type::String, Label::Optional, None),
                    Kind::Bytes => (Type::Bytes, Label::Optional, None),
                    Kind::Stamp => (
                        Type::Message,
                        Label::Optional,
                        Some(".google.protobuf.Timestamp".to_string()),
                    ),
                    Kind::Messages(n) => (
                        Type::Message,
                        Label::Repeated,
                        Some(format!("{full}.{}", spec.nested[*n].name)),
                    ),
                    Kind::Message(n) => (
                        Type::Message,
                        Label::Optional,
                        Some(format!("{full}.{}", spec.nested[*n].name)),
                    ),
                };
                FieldDescriptorProto {
                    name: Some(name.clone()),
                    number: Some(k as i32 + 1),
                    label: Some(label as i32),
                    r#type: Some(ty as i32),
                    type_name,
                    json_name: Some(name.clone()),
                    ..Default::default()
                }
            })
            .collect(),
        nested_type: spec.nested.iter().map(|n| descriptor(n, &full)).collect(),
        ..Default::default()
    }
}

/// The schema of `spec`: name `naxle.<Name>`, encoding `protobuf`, data a serialized
/// `FileDescriptorSet` (`google/protobuf/timestamp.proto`, then `naxle/<Name>.proto`).
pub(crate) fn schema(spec: &Spec) -> (String, Vec<u8>) {
    let file = FileDescriptorProto {
        name: Some(format!("{PACKAGE}/{}.proto", spec.name)),
        package: Some(PACKAGE.to_string()),
        dependency: vec!["google/protobuf/timestamp.proto".to_string()],
        message_type: vec![descriptor(spec, &format!(".{PACKAGE}"))],
        syntax: Some("proto3".to_string()),
        ..Default::default()
    };
    let set = FileDescriptorSet {
        file: vec![timestamp_file(), file],
    };
    (format!("{PACKAGE}.{}", spec.name), set.encode_to_vec())
}

/// Appends fields to a message being encoded.
pub(crate) struct Out<'a>(pub &'a mut Vec<u8>);

impl Out<'_> {
    /// A `double` field.
    #[inline]
    pub fn double(&mut self, tag: u32, x: f64) {
        encode_key(tag, WireType::SixtyFourBit, self.0);
        self.0.extend_from_slice(&x.to_le_bytes());
    }
    /// A packed `repeated double` field.
    pub fn doubles(&mut self, tag: u32, xs: &[f64]) {
        encode_key(tag, WireType::LengthDelimited, self.0);
        encode_varint(8 * xs.len() as u64, self.0);
        for x in xs {
            self.0.extend_from_slice(&x.to_le_bytes());
        }
    }
    /// A `uint32` field.
    pub fn uint(&mut self, tag: u32, n: u32) {
        encode_key(tag, WireType::Varint, self.0);
        encode_varint(u64::from(n), self.0);
    }
    /// A length-delimited field (a string, or an already encoded message).
    pub fn bytes(&mut self, tag: u32, data: &[u8]) {
        encode_key(tag, WireType::LengthDelimited, self.0);
        encode_varint(data.len() as u64, self.0);
        self.0.extend_from_slice(data);
    }
    /// A `google.protobuf.Timestamp` field of `ns` nanoseconds.
    pub fn stamp(&mut self, tag: u32, ns: u64) {
        let (sec, nsec) = (ns / 1_000_000_000, ns % 1_000_000_000);
        let mut body = [0u8; 24];
        let mut inner: &mut [u8] = &mut body;
        let before = inner.len();
        encode_key(1, WireType::Varint, &mut inner);
        encode_varint(sec, &mut inner);
        encode_key(2, WireType::Varint, &mut inner);
        encode_varint(nsec, &mut inner);
        let used = before - inner.len();
        self.bytes(tag, &body[..used]);
    }
}

fn number(x: f64) -> Value {
    Number::from_f64(x).map_or(Value::Null, Value::Number)
}

/// Decodes a message of `spec` into its JSON form: an object with every field of the spec
/// (absent scalars as their proto3 default, 0 or `""`; absent repeated fields as `[]`), NaN and
/// infinities as `null`. Unknown fields are skipped (a newer writer's additions).
pub(crate) fn decode(spec: &Spec, mut data: &[u8]) -> Result<Value, String> {
    let mut out: Vec<Value> = spec
        .fields
        .iter()
        .map(|(_, kind)| match kind {
            Kind::Double => number(0.0),
            Kind::Uint32 => Value::from(0u32),
            Kind::Str => Value::String(String::new()),
            Kind::Bytes => Value::from(0u64),
            Kind::Stamp => serde_json::json!({ "sec": 0, "nsec": 0 }),
            Kind::Doubles | Kind::Messages(_) => Value::Array(Vec::new()),
            // The nested message's defaults (decoding nothing cannot fail).
            Kind::Message(n) => decode(&spec.nested[*n], &[]).unwrap_or(Value::Null),
        })
        .collect();
    let err = |e: prost::DecodeError| e.to_string();
    let fixed64 = |data: &mut &[u8]| -> Result<f64, String> {
        let (head, rest) = data
            .split_first_chunk::<8>()
            .ok_or("a double runs past the end of the message")?;
        *data = rest;
        Ok(f64::from_le_bytes(*head))
    };
    fn delimited<'a>(data: &mut &'a [u8]) -> Result<&'a [u8], String> {
        let len = decode_varint(data).map_err(|e| e.to_string())?;
        let len = usize::try_from(len)
            .ok()
            .filter(|&n| n <= data.len())
            .ok_or("a length-delimited field runs past the end of the message")?;
        let (head, rest) = data.split_at(len);
        *data = rest;
        Ok(head)
    }
    while !data.is_empty() {
        let (tag, wire) = decode_key(&mut data).map_err(err)?;
        let field = (tag as usize)
            .checked_sub(1)
            .and_then(|k| spec.fields.get(k).map(|f| (k, f.1)));
        let Some((k, kind)) = field else {
            prost::encoding::skip_field(
                wire,
                tag,
                &mut data,
                prost::encoding::DecodeContext::default(),
            )
            .map_err(err)?;
            continue;
        };
        let name = &spec.fields[k].0;
        let mismatch = || format!("field `{name}` (number {tag}) has wire type {wire:?}");
        match (kind, wire) {
            (Kind::Double, WireType::SixtyFourBit) => out[k] = number(fixed64(&mut data)?),
            (Kind::Doubles, WireType::SixtyFourBit) => {
                let x = fixed64(&mut data)?;
                if let Value::Array(a) = &mut out[k] {
                    a.push(number(x));
                }
            }
            (Kind::Doubles, WireType::LengthDelimited) => {
                let mut body = delimited(&mut data)?;
                if body.len() % 8 != 0 {
                    return Err(format!(
                        "packed field `{name}` is not a whole number of doubles"
                    ));
                }
                if let Value::Array(a) = &mut out[k] {
                    while !body.is_empty() {
                        a.push(number(fixed64(&mut body)?));
                    }
                }
            }
            (Kind::Uint32, WireType::Varint) => {
                let n = decode_varint(&mut data).map_err(err)?;
                out[k] = Value::from(n as u32);
            }
            (Kind::Str, WireType::LengthDelimited) => {
                let body = delimited(&mut data)?;
                out[k] = Value::String(
                    std::str::from_utf8(body)
                        .map_err(|_| format!("field `{name}` is not UTF-8"))?
                        .to_string(),
                );
            }
            (Kind::Bytes, WireType::LengthDelimited) => {
                // Its length only: a JSON array of the bytes would take 32 times their size (the
                // exact record's blocks are read by `crate::blocks`, not through this form).
                out[k] = Value::from(delimited(&mut data)?.len());
            }
            (Kind::Stamp, WireType::LengthDelimited) => {
                let mut body = delimited(&mut data)?;
                let (mut sec, mut nsec) = (0u64, 0u64);
                while !body.is_empty() {
                    let (t, w) = decode_key(&mut body).map_err(err)?;
                    match (t, w) {
                        (1, WireType::Varint) => sec = decode_varint(&mut body).map_err(err)?,
                        (2, WireType::Varint) => nsec = decode_varint(&mut body).map_err(err)?,
                        _ => prost::encoding::skip_field(
                            w,
                            t,
                            &mut body,
                            prost::encoding::DecodeContext::default(),
                        )
                        .map_err(err)?,
                    }
                }
                out[k] = serde_json::json!({ "sec": sec, "nsec": nsec });
            }
            (Kind::Messages(n), WireType::LengthDelimited) => {
                let body = delimited(&mut data)?;
                let inner = decode(&spec.nested[n], body)?;
                if let Value::Array(a) = &mut out[k] {
                    a.push(inner);
                }
            }
            (Kind::Message(n), WireType::LengthDelimited) => {
                let body = delimited(&mut data)?;
                out[k] = decode(&spec.nested[n], body)?;
            }
            _ => return Err(mismatch()),
        }
    }
    let object: Map<String, Value> = spec
        .fields
        .iter()
        .map(|(name, _)| name.clone())
        .zip(out)
        .collect();
    Ok(Value::Object(object))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn schemas_name_every_field_in_order() {
        for spec in [state(), body(), wheels(), energy()] {
            let (name, data) = schema(spec);
            assert_eq!(name, format!("naxle.{}", spec.name));
            let set = FileDescriptorSet::decode(&*data).unwrap();
            assert_eq!(set.file.len(), 2);
            let file = &set.file[1];
            assert_eq!(file.package(), "naxle");
            let message = &file.message_type[0];
            assert_eq!(message.name(), spec.name);
            let names: Vec<&str> = message.field.iter().map(|f| f.name()).collect();
            let expect: Vec<&str> = spec.fields.iter().map(|f| f.0.as_str()).collect();
            assert_eq!(names, expect);
            for (k, f) in message.field.iter().enumerate() {
                assert_eq!(f.number(), k as i32 + 1);
            }
        }
        // The wheel's quantities are the core's list, after the state fields.
        let wheel = &wheels().nested[0];
        let tail: Vec<&str> = wheel.fields[3 + WHEEL_STATE_FIELDS.len()..]
            .iter()
            .map(|f| f.0.as_str())
            .collect();
        let quantities: Vec<&str> = WheelOutputs::QUANTITIES.iter().map(|q| q.name).collect();
        assert_eq!(tail, quantities);
    }

    #[test]
    fn values_round_trip_bit_for_bit_and_bad_bytes_are_errors() {
        let spec = state();
        let xs = [0.0, -0.0, 1.5, f64::MIN_POSITIVE / 3.0, f64::MAX, -1e-300];
        let mut buf = Vec::new();
        let mut o = Out(&mut buf);
        o.stamp(1, 1_500_000_123);
        o.double(2, -0.0);
        o.doubles(3, &xs);
        o.doubles(4, &[]);
        o.doubles(5, &[f64::NAN]);
        let v = decode(spec, &buf).unwrap();
        assert_eq!(
            v["timestamp"],
            serde_json::json!({"sec": 1, "nsec": 500_000_123})
        );
        assert_eq!(v["t"].as_f64().unwrap().to_bits(), (-0.0f64).to_bits());
        let q: Vec<u64> = v["q"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap().to_bits())
            .collect();
        assert_eq!(q, xs.map(f64::to_bits));
        assert_eq!(v["v"], serde_json::json!([]));
        assert_eq!(v["tau"], serde_json::json!([null]));
        // Every truncation of a valid message is an error or a shorter message, never a panic.
        for n in 0..buf.len() {
            let _ = decode(spec, &buf[..n]);
        }
        assert!(
            decode(spec, &[0x1a, 0x03, 1, 2, 3]).is_err(),
            "3 bytes of doubles"
        );
        assert!(decode(spec, &[0x11, 1, 2]).is_err(), "a short double");
        assert!(decode(spec, &[0x10, 1]).is_err(), "t as a varint");
        // Unknown fields are skipped.
        let mut buf = Vec::new();
        Out(&mut buf).double(99, 1.0);
        Out(&mut buf).double(2, 2.0);
        assert_eq!(decode(spec, &buf).unwrap()["t"], 2.0);
    }
}
