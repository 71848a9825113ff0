//! The torque input as written in a configuration (`[torque]`).

use serde::{Deserialize, Serialize};

use crate::error::{invalid, Result};
use crate::simulate::TorqueSchedule;

/// A torque schedule as written in a configuration: a preset name (`"paper"`) or a table
/// `{ schedule = [[t_start, [τ_0 … τ_{W−1}]], …] }`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum TorqueConfig {
    /// A preset: `paper`.
    Preset(String),
    /// Explicit schedule.
    Table(TorqueTable),
}

/// The table form of [`TorqueConfig`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TorqueTable {
    /// Start from a preset (only `paper`); give either this or `schedule`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub preset: Option<String>,
    /// `(t_start, torques)` entries.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub schedule: Option<Vec<(f64, Vec<f64>)>>,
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
