//! The surface as written: a preset name or a table of traction parameters (`[surface]`).
//!
//! The parameters of each traction model — names, defaults, rules — are defined once, by the
//! model's struct in [`crate::traction`]; a table here is what the user wrote: an optional
//! preset, the model's name and numbers. Reading a table rejects a key that no model has;
//! [`crate::Surface::new`] checks that the keys belong to the model, and their values.

use std::collections::BTreeMap;
use std::convert::Infallible;
use std::fmt;
use std::sync::OnceLock;

use serde::de::{self, DeserializeSeed, Deserializer, MapAccess, Visitor};
use serde::{Deserialize, Serialize, Serializer};

use super::unknown;
use crate::error::{invalid, Result};
use crate::traction::{TractionModel, COMMON_KEYS};

/// A surface as written: a preset name, or a table of parameters (optionally on top of a preset).
#[derive(Clone, Debug, PartialEq)]
pub enum SurfaceConfig {
    /// One of [`SURFACE_PRESETS`].
    Preset(String),
    /// Explicit parameters.
    Table(Box<SurfaceTable>),
}

/// A surface table as written (MODEL.md §8.3): `preset` starts from a preset and overrides the
/// keys given; `model` names the traction model (`table`, `magic_formula`, `dugoff`, `linear`;
/// with a preset it may only repeat the preset's); every other key is a number: a parameter of
/// the model ([`crate::traction::TableParams`] and its siblings define them),
/// `rolling_resistance` or `v_eps`.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct SurfaceTable {
    /// Start from this preset.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub preset: Option<String>,
    /// The traction model.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub model: Option<String>,
    /// The numbers given, by key: the model's parameters, `rolling_resistance`, `v_eps`.
    #[serde(flatten)]
    pub params: BTreeMap<String, f64>,
}

/// Names and one-line descriptions of the surface presets (MODEL.md §8.4).
pub const SURFACE_PRESETS: &[(&str, &str)] = &[
    (
        "loose_gravel",
        "the paper's loose gravel: table model, F_lon = 56 N, F_lat = 4 N, mu_r = 0.06",
    ),
    (
        "ice",
        "the paper's ice: table model, F_lon = 4.25 N, F_lat = 4 N, mu_r = 0.06",
    ),
    (
        "dry_asphalt",
        "Magic Formula B=10 C=1.9 D=1.0 E=0.97, mu_r = 0.015",
    ),
    (
        "wet_asphalt",
        "Magic Formula B=12 C=2.3 D=0.82 E=1.0, mu_r = 0.015",
    ),
    ("snow", "Magic Formula B=5 C=2.0 D=0.3 E=1.0, mu_r = 0.03"),
    ("ice_mf", "Magic Formula B=4 C=2.0 D=0.1 E=1.0, mu_r = 0.01"),
];

/// Every key a surface table may have: `preset`, `model`, the parameters of every model (in the
/// order of [`TractionModel::catalogue`]), `rolling_resistance`, `v_eps`.
fn keys() -> &'static [&'static str] {
    static KEYS: OnceLock<Vec<&'static str>> = OnceLock::new();
    KEYS.get_or_init(|| {
        let mut keys = vec!["preset", "model"];
        let params = TractionModel::catalogue()
            .iter()
            .flat_map(|(_, p)| p.iter());
        for key in params.chain(&COMMON_KEYS) {
            if !keys.contains(key) {
                keys.push(key);
            }
        }
        keys
    })
}

impl SurfaceTable {
    /// The full table of a preset (MODEL.md §8.4).
    pub fn preset(name: &str) -> Result<SurfaceTable> {
        let table = |model: &str, params: &[(&str, f64)]| SurfaceTable {
            preset: None,
            model: Some(model.into()),
            params: params
                .iter()
                .chain(&[("v_eps", 0.1)])
                .map(|&(key, x)| (key.to_owned(), x))
                .collect(),
        };
        let paper = |lon: f64| {
            table(
                "table",
                &[
                    ("lon_peak", lon),
                    ("lon_peak_slip", 0.4),
                    ("lat_peak", 4.0),
                    ("lat_peak_angle_deg", 10.0),
                    ("rolling_resistance", 0.06),
                ],
            )
        };
        let mf = |b: f64, c: f64, d: f64, e: f64, mu_r: f64| {
            table(
                "magic_formula",
                &[
                    ("B", b),
                    ("C", c),
                    ("D", d),
                    ("E", e),
                    ("rolling_resistance", mu_r),
                ],
            )
        };
        match name {
            "loose_gravel" => Ok(paper(56.0)),
            "ice" => Ok(paper(4.25)),
            "dry_asphalt" => Ok(mf(10.0, 1.9, 1.0, 0.97, 0.015)),
            "wet_asphalt" => Ok(mf(12.0, 2.3, 0.82, 1.0, 0.015)),
            "snow" => Ok(mf(5.0, 2.0, 0.3, 1.0, 0.03)),
            "ice_mf" => Ok(mf(4.0, 2.0, 0.1, 1.0, 0.01)),
            _ => Err(unknown("surface preset", name, SURFACE_PRESETS)),
        }
    }
}

impl SurfaceConfig {
    /// Parses a JSON value: a string (preset name) or an object (table).
    pub fn from_json_value(value: serde_json::Value) -> Result<SurfaceConfig> {
        super::from_json(&value, "surface configuration", "")
    }

    /// The configuration as a JSON value.
    pub fn to_json_value(&self) -> serde_json::Value {
        serde_json::to_value(self).unwrap_or(serde_json::Value::Null)
    }

    /// The table this configuration stands for, without `preset`: a preset's table, or the
    /// table given laid over its preset's (the preset's keys, replaced by those given). A preset
    /// keeps its model: `model`, given with a preset, must be the preset's.
    pub fn resolve(&self) -> Result<SurfaceTable> {
        let table = match self {
            SurfaceConfig::Preset(name) => return SurfaceTable::preset(name),
            SurfaceConfig::Table(table) => table,
        };
        let Some(name) = &table.preset else {
            return Ok((**table).clone());
        };
        let mut base = SurfaceTable::preset(name)?;
        if let (Some(m), Some(bm)) = (&table.model, &base.model) {
            if m != bm {
                return Err(invalid(
                    "surface.model",
                    m,
                    format!(
                        "preset `{name}` uses model `{bm}`; drop `preset` to use another model"
                    ),
                ));
            }
        }
        base.params
            .extend(table.params.iter().map(|(k, x)| (k.clone(), *x)));
        Ok(base)
    }
}

impl Serialize for SurfaceConfig {
    fn serialize<S: Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        match self {
            SurfaceConfig::Preset(name) => s.serialize_str(name),
            SurfaceConfig::Table(t) => t.serialize(s),
        }
    }
}

impl<'de> Deserialize<'de> for SurfaceConfig {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = SurfaceConfig;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a surface preset name or a table of surface parameters")
            }
            fn visit_str<E: de::Error>(self, s: &str) -> std::result::Result<SurfaceConfig, E> {
                Ok(SurfaceConfig::Preset(s.to_owned()))
            }
            fn visit_map<A: MapAccess<'de>>(
                self,
                map: A,
            ) -> std::result::Result<SurfaceConfig, A::Error> {
                SurfaceTable::deserialize(de::value::MapAccessDeserializer::new(map))
                    .map(|t| SurfaceConfig::Table(Box::new(t)))
            }
        }
        d.deserialize_any(V)
    }
}

/// The number at key `.0` of a surface table; an error names the key.
struct Number<'a>(&'a str);

impl<'de> DeserializeSeed<'de> for Number<'_> {
    type Value = f64;
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> std::result::Result<f64, D::Error> {
        f64::deserialize(d).map_err(|e| de::Error::custom(format_args!("`{}`: {e}", self.0)))
    }
}

/// The value of an unknown key `.0` of a surface table: read (for the message), then refused,
/// so that the error carries the value's position in a file.
struct UnknownKey<'a>(&'a str);

impl<'de> DeserializeSeed<'de> for UnknownKey<'_> {
    type Value = Infallible;
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> std::result::Result<Infallible, D::Error> {
        let value = serde_json::Value::deserialize(d)?;
        let expected: Vec<String> = keys().iter().map(|k| format!("`{k}`")).collect();
        Err(de::Error::custom(format_args!(
            "unknown field `{}` = {value}, expected one of {}",
            self.0,
            expected.join(", ")
        )))
    }
}

impl<'de> Deserialize<'de> for SurfaceTable {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = SurfaceTable;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a table of surface parameters")
            }
            fn visit_map<A: MapAccess<'de>>(
                self,
                mut map: A,
            ) -> std::result::Result<SurfaceTable, A::Error> {
                let mut table = SurfaceTable::default();
                while let Some(key) = map.next_key::<String>()? {
                    let repeated = match key.as_str() {
                        "preset" => table.preset.replace(map.next_value()?).is_some(),
                        "model" => table.model.replace(map.next_value()?).is_some(),
                        k if keys().contains(&k) => {
                            let x = map.next_value_seed(Number(k))?;
                            table.params.insert(key.clone(), x).is_some()
                        }
                        _ => match map.next_value_seed(UnknownKey(&key))? {},
                    };
                    if repeated {
                        return Err(de::Error::custom(format_args!("duplicate field `{key}`")));
                    }
                }
                Ok(table)
            }
        }
        d.deserialize_map(V)
    }
}
