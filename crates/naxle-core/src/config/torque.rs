//! The torque input as written in a configuration (`[torque]`).
//!
//! [`TorqueConfig`] is read by a hand-written [`Deserialize`] (not an untagged enum, whose only
//! error is "data did not match any variant"): each mistake is named with its place, e.g.
//! ``unknown field `foo` in `torque`, expected `preset` or `schedule` `` or
//! ``invalid type: string "x", expected a number for `torque.schedule[2][1][0]` ``. The forms read
//! and written are `torque = "paper"`, `[torque] preset = "paper"` and
//! `[torque] schedule = [[t_start, [τ_0, …, τ_{W−1}]], …]`.

use std::fmt;

use serde::de::{self, DeserializeSeed, Deserializer, IgnoredAny, MapAccess, SeqAccess, Visitor};
use serde::{Deserialize, Serialize};

use crate::error::{invalid, Result};
use crate::simulate::TorqueSchedule;

/// A torque schedule as written in a configuration: a preset name (`"paper"`) or a table
/// `{ schedule = [[t_start, [τ_0 … τ_{W−1}]], …] }` (or `{ preset = "paper" }`).
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(untagged)]
pub enum TorqueConfig {
    /// A preset: `paper`.
    Preset(String),
    /// Explicit schedule.
    Table(TorqueTable),
}

/// The table form of [`TorqueConfig`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TorqueTable {
    /// Start from a preset (only `paper`); give either this or `schedule`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub preset: Option<String>,
    /// `(t_start, torques)` entries.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub schedule: Option<Vec<(f64, Vec<f64>)>>,
}

/// The keys of the table form.
const TABLE_KEYS: &[&str] = &["preset", "schedule"];

/// What a torque preset name is, for messages.
fn preset_names() -> String {
    TORQUE_PRESETS
        .iter()
        .map(|(n, _)| format!("`{n}`"))
        .collect::<Vec<_>>()
        .join(", ")
}

impl<'de> Deserialize<'de> for TorqueConfig {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = TorqueConfig;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                write!(
                    f,
                    "a torque preset name ({}) or a table with `preset` or `schedule` for \
                     `torque`",
                    preset_names()
                )
            }
            fn visit_str<E: de::Error>(self, s: &str) -> std::result::Result<TorqueConfig, E> {
                Ok(TorqueConfig::Preset(s.to_owned()))
            }
            fn visit_map<A: MapAccess<'de>>(
                self,
                map: A,
            ) -> std::result::Result<TorqueConfig, A::Error> {
                TableVisitor.visit_map(map).map(TorqueConfig::Table)
            }
        }
        d.deserialize_any(V)
    }
}

impl<'de> Deserialize<'de> for TorqueTable {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        d.deserialize_map(TableVisitor)
    }
}

/// The table form: `preset` and `schedule`, each at most once, nothing else.
struct TableVisitor;

impl<'de> Visitor<'de> for TableVisitor {
    type Value = TorqueTable;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a table with `preset` or `schedule` for `torque`")
    }
    fn visit_map<A: MapAccess<'de>>(
        self,
        mut map: A,
    ) -> std::result::Result<TorqueTable, A::Error> {
        let mut table = TorqueTable {
            preset: None,
            schedule: None,
        };
        while let Some(key) = map.next_key_seed(KeySeed)? {
            match key {
                Key::Preset => {
                    if table.preset.is_some() {
                        return Err(de::Error::custom("duplicate field `preset` in `torque`"));
                    }
                    table.preset = Some(map.next_value_seed(NameSeed)?);
                }
                Key::Schedule => {
                    if table.schedule.is_some() {
                        return Err(de::Error::custom("duplicate field `schedule` in `torque`"));
                    }
                    table.schedule = Some(map.next_value_seed(ScheduleSeed)?);
                }
            }
        }
        Ok(table)
    }
}

/// A key of the table form.
enum Key {
    Preset,
    Schedule,
}

/// Reads a key of the table form; an unknown key is an error raised while the key is read, so
/// that a TOML error points at the key.
struct KeySeed;

impl<'de> DeserializeSeed<'de> for KeySeed {
    type Value = Key;
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> std::result::Result<Key, D::Error> {
        d.deserialize_identifier(self)
    }
}

impl<'de> Visitor<'de> for KeySeed {
    type Value = Key;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a key of `torque`: `preset` or `schedule`")
    }
    fn visit_str<E: de::Error>(self, key: &str) -> std::result::Result<Key, E> {
        match key {
            "preset" => Ok(Key::Preset),
            "schedule" => Ok(Key::Schedule),
            other => Err(E::custom(format_args!(
                "unknown field `{other}` in `torque`, expected {}",
                TABLE_KEYS
                    .iter()
                    .map(|k| format!("`{k}`"))
                    .collect::<Vec<_>>()
                    .join(" or ")
            ))),
        }
    }
}

/// `torque.preset`: a name.
struct NameSeed;

impl<'de> DeserializeSeed<'de> for NameSeed {
    type Value = String;
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> std::result::Result<String, D::Error> {
        d.deserialize_str(self)
    }
}

impl<'de> Visitor<'de> for NameSeed {
    type Value = String;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        write!(
            f,
            "a torque preset name ({}) for `torque.preset`",
            preset_names()
        )
    }
    fn visit_str<E: de::Error>(self, s: &str) -> std::result::Result<String, E> {
        Ok(s.to_owned())
    }
}

/// `torque.schedule`: a list of entries.
struct ScheduleSeed;

impl<'de> DeserializeSeed<'de> for ScheduleSeed {
    type Value = Vec<(f64, Vec<f64>)>;
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> std::result::Result<Self::Value, D::Error> {
        d.deserialize_seq(self)
    }
}

impl<'de> Visitor<'de> for ScheduleSeed {
    type Value = Vec<(f64, Vec<f64>)>;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a list of entries [t_start, [τ_0, …, τ_(W−1)]] for `torque.schedule`")
    }
    fn visit_seq<A: SeqAccess<'de>>(
        self,
        mut seq: A,
    ) -> std::result::Result<Self::Value, A::Error> {
        // No capacity from the size hint: it may come from a hostile file.
        let mut entries = Vec::new();
        while let Some(entry) = seq.next_element_seed(EntrySeed {
            index: entries.len(),
        })? {
            entries.push(entry);
        }
        Ok(entries)
    }
}

/// `torque.schedule[index]`: `[t_start, [τ_0, …]]`.
struct EntrySeed {
    index: usize,
}

impl<'de> DeserializeSeed<'de> for EntrySeed {
    type Value = (f64, Vec<f64>);
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> std::result::Result<Self::Value, D::Error> {
        d.deserialize_seq(self)
    }
}

impl<'de> Visitor<'de> for EntrySeed {
    type Value = (f64, Vec<f64>);
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        write!(
            f,
            "an entry [t_start, [τ_0, …, τ_(W−1)]] for `torque.schedule[{}]`",
            self.index
        )
    }
    fn visit_seq<A: SeqAccess<'de>>(
        self,
        mut seq: A,
    ) -> std::result::Result<Self::Value, A::Error> {
        let i = self.index;
        let length = |n: usize| {
            de::Error::custom(format_args!(
                "`torque.schedule[{i}]` has {n} item{}; expected 2: [t_start, [τ_0, …, τ_(W−1)]]",
                if n == 1 { "" } else { "s" }
            ))
        };
        let t = seq
            .next_element_seed(NumberSeed {
                path: format!("torque.schedule[{i}][0]"),
                what: "t_start [s]",
            })?
            .ok_or_else(|| length(0))?;
        let torques = seq
            .next_element_seed(TorquesSeed { entry: i })?
            .ok_or_else(|| length(1))?;
        let mut n = 2;
        while seq.next_element::<IgnoredAny>()?.is_some() {
            n += 1;
        }
        if n != 2 {
            return Err(length(n));
        }
        Ok((t, torques))
    }
}

/// `torque.schedule[entry][1]`: the wheel torques.
struct TorquesSeed {
    entry: usize,
}

impl<'de> DeserializeSeed<'de> for TorquesSeed {
    type Value = Vec<f64>;
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> std::result::Result<Self::Value, D::Error> {
        d.deserialize_seq(self)
    }
}

impl<'de> Visitor<'de> for TorquesSeed {
    type Value = Vec<f64>;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        write!(
            f,
            "a list of wheel torques [N·m] for `torque.schedule[{}][1]`",
            self.entry
        )
    }
    fn visit_seq<A: SeqAccess<'de>>(
        self,
        mut seq: A,
    ) -> std::result::Result<Self::Value, A::Error> {
        let mut torques = Vec::new();
        while let Some(x) = seq.next_element_seed(NumberSeed {
            path: format!("torque.schedule[{}][1][{}]", self.entry, torques.len()),
            what: "a wheel torque [N·m]",
        })? {
            torques.push(x);
        }
        Ok(torques)
    }
}

/// A number at `path`.
struct NumberSeed {
    path: String,
    what: &'static str,
}

impl<'de> DeserializeSeed<'de> for NumberSeed {
    type Value = f64;
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> std::result::Result<f64, D::Error> {
        d.deserialize_f64(self)
    }
}

impl<'de> Visitor<'de> for NumberSeed {
    type Value = f64;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        write!(f, "a number ({}) for `{}`", self.what, self.path)
    }
    fn visit_f64<E: de::Error>(self, x: f64) -> std::result::Result<f64, E> {
        Ok(x)
    }
    fn visit_i64<E: de::Error>(self, x: i64) -> std::result::Result<f64, E> {
        Ok(x as f64)
    }
    fn visit_u64<E: de::Error>(self, x: u64) -> std::result::Result<f64, E> {
        Ok(x as f64)
    }
}

/// Names and descriptions of the torque presets.
pub const TORQUE_PRESETS: &[(&str, &str)] = &[(
    "paper",
    "the paper's schedule: all wheels 1 N·m on [0,1); left 2, right 0 on [1,2); 0 after",
)];

impl TorqueConfig {
    /// Resolves to a validated schedule for `n_wheels` wheels.
    pub fn resolve(&self, n_wheels: usize) -> Result<TorqueSchedule> {
        let preset = |name: &str| match name {
            "paper" => Ok(TorqueSchedule::paper(n_wheels)),
            _ => Err(crate::config::unknown(
                "torque preset",
                name,
                TORQUE_PRESETS,
            )),
        };
        match self {
            TorqueConfig::Preset(name) => preset(name),
            TorqueConfig::Table(TorqueTable {
                preset: Some(name),
                schedule: None,
            }) => preset(name),
            TorqueConfig::Table(TorqueTable {
                preset: None,
                schedule: Some(s),
            }) => TorqueSchedule::new(s.clone(), n_wheels),
            TorqueConfig::Table(_) => Err(invalid(
                "torque",
                "(table)",
                "give exactly one of `preset` and `schedule`",
            )),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn json_err(text: &str) -> String {
        match serde_json::from_str::<TorqueConfig>(text) {
            Ok(t) => panic!("{text} parsed as {t:?}"),
            Err(e) => e.to_string(),
        }
    }

    /// The error of a scenario-like TOML document `torque = ...` (the value given as text).
    fn toml_err(torque: &str) -> String {
        #[derive(Debug, Deserialize)]
        #[allow(dead_code)]
        struct Doc {
            torque: TorqueConfig,
        }
        match toml::from_str::<Doc>(&format!("torque = {torque}\n")) {
            Ok(d) => panic!("{torque} parsed as {d:?}"),
            Err(e) => e.to_string(),
        }
    }

    fn table(preset: Option<&str>, schedule: Option<Vec<(f64, Vec<f64>)>>) -> TorqueConfig {
        TorqueConfig::Table(TorqueTable {
            preset: preset.map(str::to_owned),
            schedule,
        })
    }

    #[test]
    fn the_accepted_forms_read_and_write_as_before() {
        let schedule = vec![(0.0, vec![1.0; 4]), (1.5, vec![2.0, 2.0, 0.0, -0.5])];
        let cases = [
            (r#""paper""#, TorqueConfig::Preset("paper".into())),
            (r#"{"preset": "paper"}"#, table(Some("paper"), None)),
            (
                r#"{"schedule": [[0, [1, 1, 1, 1]], [1.5, [2.0, 2, 0, -0.5]]]}"#,
                table(None, Some(schedule.clone())),
            ),
            ("{}", table(None, None)),
            (
                r#"{"preset": "paper", "schedule": []}"#,
                table(Some("paper"), Some(vec![])),
            ),
        ];
        for (text, expected) in cases {
            let got: TorqueConfig = serde_json::from_str(text).unwrap();
            assert_eq!(got, expected, "{text}");
            let back = serde_json::to_string(&got).unwrap();
            let again: TorqueConfig = serde_json::from_str(&back).unwrap();
            assert_eq!(again, expected, "{back}");
        }
        assert_eq!(
            serde_json::to_string(&TorqueConfig::Preset("paper".into())).unwrap(),
            r#""paper""#
        );
        assert_eq!(
            serde_json::to_string(&table(None, Some(vec![(0.0, vec![1.0, 2.0])]))).unwrap(),
            r#"{"schedule":[[0.0,[1.0,2.0]]]}"#
        );
        assert_eq!(
            serde_json::to_string(&table(Some("paper"), None)).unwrap(),
            r#"{"preset":"paper"}"#
        );
        // TOML: the three forms of a scenario file, and back.
        #[derive(Debug, PartialEq, Deserialize, Serialize)]
        struct Doc {
            torque: TorqueConfig,
        }
        for (text, expected) in [
            ("torque = \"paper\"\n", TorqueConfig::Preset("paper".into())),
            ("[torque]\npreset = \"paper\"\n", table(Some("paper"), None)),
            (
                "[torque]\nschedule = [[0.0, [1, 1, 1, 1]], [1.5, [2.0, 2, 0, -0.5]]]\n",
                table(None, Some(schedule.clone())),
            ),
        ] {
            let doc: Doc = toml::from_str(text).unwrap();
            assert_eq!(doc.torque, expected, "{text}");
            let back = toml::to_string(&doc).unwrap();
            assert_eq!(toml::from_str::<Doc>(&back).unwrap(), doc, "{back}");
        }
    }

    #[test]
    fn a_mistake_is_named_with_its_place() {
        let cases: &[(&str, &[&str])] = &[
            (
                r#"{"preset": "paper", "foo": 1}"#,
                &["unknown field `foo` in `torque`", "`preset` or `schedule`"],
            ),
            (
                r#"{"schedule": [[0, [1, 1]], [1, [1, 1]], [2, "x"]]}"#,
                &[
                    "string \"x\"",
                    "list of wheel torques",
                    "`torque.schedule[2][1]`",
                ],
            ),
            (
                r#"{"schedule": [[0, [1, 1]], [1, [1, "x"]]]}"#,
                &["string \"x\"", "a number", "`torque.schedule[1][1][1]`"],
            ),
            (
                r#"{"schedule": [["zero", [1, 1]]]}"#,
                &["string \"zero\"", "t_start", "`torque.schedule[0][0]`"],
            ),
            (
                r#"{"schedule": [[0, [1, 1]], 5]}"#,
                &["integer `5`", "an entry [t_start", "`torque.schedule[1]`"],
            ),
            (
                r#"{"schedule": [[0]]}"#,
                &["`torque.schedule[0]` has 1 item; expected 2"],
            ),
            (
                r#"{"schedule": [[0, [1], 2]]}"#,
                &["`torque.schedule[0]` has 3 items; expected 2"],
            ),
            (
                r#"{"schedule": "paper"}"#,
                &["string \"paper\"", "a list of entries", "`torque.schedule`"],
            ),
            (
                r#"{"preset": 3}"#,
                &[
                    "integer `3`",
                    "torque preset name (`paper`)",
                    "`torque.preset`",
                ],
            ),
            (
                "3",
                &[
                    "integer `3`",
                    "torque preset name (`paper`)",
                    "`preset` or `schedule`",
                ],
            ),
            (
                r#"{"preset": "a", "preset": "b"}"#,
                &["duplicate field `preset`"],
            ),
        ];
        for (text, needles) in cases {
            let e = json_err(text);
            assert!(!e.contains("untagged"), "{e}");
            for n in *needles {
                assert!(e.contains(n), "{text}: expected {n:?} in: {e}");
            }
        }
        // The same through TOML, which points at the line and column too.
        for (torque, needles) in [
            (
                "{ preset = \"paper\", foo = 1 }",
                &["unknown field `foo` in `torque`"][..],
            ),
            (
                "{ schedule = [[0.0, [1, 1]], [1.0, [1, 1]], [2.0, \"x\"]] }",
                &["`torque.schedule[2][1]`", "string \"x\"", "line 1"][..],
            ),
            (
                "{ schedule = [[0.0, [1, true]]] }",
                &["boolean `true`", "`torque.schedule[0][1][1]`"][..],
            ),
            ("{ preset = 3 }", &["integer `3`", "`torque.preset`"][..]),
            ("3", &["integer `3`", "torque preset name"][..]),
        ] {
            let e = toml_err(torque);
            assert!(!e.contains("untagged"), "{e}");
            for n in needles {
                assert!(e.contains(n), "{torque}: expected {n:?} in: {e}");
            }
        }
    }
}
