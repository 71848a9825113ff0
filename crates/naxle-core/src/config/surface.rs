//! The surface as written: a preset name or a table of traction parameters (`[surface]`).

use std::fmt;

use serde::de::{self, Deserializer, MapAccess, Visitor};
use serde::{Deserialize, Serialize, Serializer};

use super::unknown;
use crate::error::{NaxleError, Result};

/// A surface as written: a preset name, or a table of parameters (optionally on top of a preset).
#[derive(Clone, Debug, PartialEq)]
pub enum SurfaceConfig {
    /// One of [`SURFACE_PRESETS`].
    Preset(String),
    /// Explicit parameters.
    Table(Box<SurfaceTable>),
}

/// The parameters of a surface table. Which ones apply depends on `model`
/// (MODEL.md §8.3); `preset` starts from a preset and overrides the fields given.
#[allow(non_snake_case)]
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SurfaceTable {
    /// Start from this preset.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub preset: Option<String>,
    /// `table`, `magic_formula`, `dugoff` or `linear`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<String>,
    /// table: peak longitudinal force `F_lon` [N].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lon_peak: Option<f64>,
    /// table: slip ratio `κ_p` at which `F_lon` is reached (default 0.4).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lon_peak_slip: Option<f64>,
    /// table: peak lateral force `F_lat` [N].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lat_peak: Option<f64>,
    /// table: slip angle `α_p` at which `F_lat` is reached [deg] (default 10).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lat_peak_angle_deg: Option<f64>,
    /// table: optional reference load `N_ref` [N]; forces scale with `N / N_ref`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reference_load: Option<f64>,
    /// magic_formula: stiffness factor `B`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub B: Option<f64>,
    /// magic_formula: shape factor `C`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub C: Option<f64>,
    /// magic_formula: peak friction coefficient `D`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub D: Option<f64>,
    /// magic_formula: curvature factor `E`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub E: Option<f64>,
    /// dugoff: friction coefficient `μ`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mu: Option<f64>,
    /// dugoff, linear: longitudinal stiffness `C_x` [N per unit slip ratio].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub Cx: Option<f64>,
    /// dugoff, linear: cornering stiffness `C_y` [N/rad].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub Cy: Option<f64>,
    /// Rolling-resistance coefficient `μ_r` (default 0 for a table without preset).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rolling_resistance: Option<f64>,
    /// Regularization speed `v_ε` [m/s] (default 0.1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub v_eps: Option<f64>,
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

impl SurfaceTable {
    /// The full table of a preset.
    pub fn preset(name: &str) -> Result<SurfaceTable> {
        let table = |lon: f64| SurfaceTable {
            model: Some("table".into()),
            lon_peak: Some(lon),
            lon_peak_slip: Some(0.4),
            lat_peak: Some(4.0),
            lat_peak_angle_deg: Some(10.0),
            rolling_resistance: Some(0.06),
            v_eps: Some(0.1),
            ..Default::default()
        };
        let mf = |b: f64, c: f64, d: f64, e: f64, mu_r: f64| SurfaceTable {
            model: Some("magic_formula".into()),
            B: Some(b),
            C: Some(c),
            D: Some(d),
            E: Some(e),
            rolling_resistance: Some(mu_r),
            v_eps: Some(0.1),
            ..Default::default()
        };
        match name {
            "loose_gravel" => Ok(table(56.0)),
            "ice" => Ok(table(4.25)),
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
        serde_json::from_value(value).map_err(|e| NaxleError::Parse {
            source_name: "surface configuration".into(),
            message: e.to_string(),
        })
    }

    /// The configuration as a JSON value.
    pub fn to_json_value(&self) -> serde_json::Value {
        serde_json::to_value(self).unwrap_or(serde_json::Value::Null)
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
