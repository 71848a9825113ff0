//! The file-format schema: everything a user writes in a scenario file, a JSON document or a
//! Python dict — the robot (here), the surface ([`surface`]), the torque input ([`torque`]), the
//! solver ([`solver`]); the scenario that holds them is [`crate::scenario::ScenarioConfig`].
//!
//! These types describe *what the user wrote*; [`crate::Model::new`] and
//! [`crate::Surface::new`] validate them once and build the immutable objects the dynamics uses.
//! Unknown keys are rejected so that a typo never passes silently.

use std::fmt;

use serde::de::{self, Deserializer, SeqAccess, Visitor};
use serde::{Deserialize, Serialize, Serializer};

use crate::error::{NaxleError, Result};

pub mod scenario;
pub mod solver;
pub mod surface;
pub mod torque;

pub use solver::{
    Method, MethodIntegrator, OptionValue, SolverOption, SolverSettings, SOLVER_OPTIONS,
};
pub use surface::{SurfaceConfig, SurfaceTable, SURFACE_PRESETS};
pub use torque::{TorqueConfig, TorqueTable, TORQUE_PRESETS};

/// A per-wheel parameter: one value for every wheel, or a list of `W = 2n` values
/// (wheel `j` belongs to axle `j / 2`; even `j` right, odd `j` left).
#[derive(Clone, Debug, PartialEq)]
pub enum PerWheel {
    /// The same value for every wheel.
    Scalar(f64),
    /// One value per wheel.
    List(Vec<f64>),
}

impl PerWheel {
    /// The value of wheel `j` (a list must already have been checked to have `W` entries).
    pub fn get(&self, j: usize) -> f64 {
        match self {
            PerWheel::Scalar(x) => *x,
            PerWheel::List(v) => v.get(j).copied().unwrap_or(f64::NAN),
        }
    }

    /// Expands to `w` values, checking a list's length; `name` names the field in the error.
    pub fn expand(&self, name: &str, w: usize) -> Result<Vec<f64>> {
        match self {
            PerWheel::Scalar(x) => Ok(vec![*x; w]),
            PerWheel::List(v) if v.len() == w => Ok(v.clone()),
            PerWheel::List(v) => Err(NaxleError::InvalidParameter {
                name: name.into(),
                value: format!("a list of {} values", v.len()),
                reason: format!(
                    "a per-wheel list needs exactly W = 2n = {w} values (or give one number)"
                ),
            }),
        }
    }
}

impl From<f64> for PerWheel {
    fn from(x: f64) -> Self {
        PerWheel::Scalar(x)
    }
}

impl Serialize for PerWheel {
    fn serialize<S: Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        match self {
            PerWheel::Scalar(x) => s.serialize_f64(*x),
            PerWheel::List(v) => v.serialize(s),
        }
    }
}

impl<'de> Deserialize<'de> for PerWheel {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = PerWheel;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a number or a list of numbers (one per wheel)")
            }
            fn visit_f64<E: de::Error>(self, x: f64) -> std::result::Result<PerWheel, E> {
                Ok(PerWheel::Scalar(x))
            }
            fn visit_i64<E: de::Error>(self, x: i64) -> std::result::Result<PerWheel, E> {
                Ok(PerWheel::Scalar(x as f64))
            }
            fn visit_u64<E: de::Error>(self, x: u64) -> std::result::Result<PerWheel, E> {
                Ok(PerWheel::Scalar(x as f64))
            }
            fn visit_seq<A: SeqAccess<'de>>(
                self,
                mut seq: A,
            ) -> std::result::Result<PerWheel, A::Error> {
                let mut v = Vec::new();
                while let Some(x) = seq.next_element::<f64>()? {
                    v.push(x);
                }
                Ok(PerWheel::List(v))
            }
        }
        d.deserialize_any(V)
    }
}

/// The suspension variant (MODEL.md §9).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SuspensionKind {
    /// Spring-damper, intermediate particle, spring-damper on every wheel.
    #[default]
    TwoStage,
    /// No suspension dynamics: `z, φ, θ, h_j` held at equilibrium, static normal loads.
    Rigid,
}

/// Where the traction acts (MODEL.md v2 §3, §4).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TractionPoint {
    /// At the contact point `C_j` under each wheel, a depth `d_j` below the mount (v2).
    #[default]
    Contact,
    /// At the suspension mount `P_j`, as in the paper (v1).
    Mount,
}

/// Body (chassis) inertia.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodyConfig {
    /// Body mass `m_b` [kg].
    pub mass: f64,
    /// Principal inertia `[I_bx, I_by, I_bz]` about the centre of mass [kg·m²].
    pub inertia: [f64; 3],
}

/// Wheel inertia (the same for every wheel).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WheelConfig {
    /// Wheel mass `m_w` [kg].
    pub mass: f64,
    /// Spin inertia `I_wy` [kg·m²].
    pub inertia_spin: f64,
    /// Yaw inertia `I_wz` [kg·m²].
    pub inertia_yaw: f64,
}

/// Flexible-joint motor (the same for every wheel).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotorConfig {
    /// Rotor inertia `J_r` [kg·m²].
    pub inertia: f64,
    /// Joint torsion stiffness `K_t` [N·m/rad].
    pub stiffness: f64,
    /// Joint damping `C_t` [N·m·s/rad] (default 0).
    #[serde(default)]
    pub damping: f64,
    /// Total free play `β` of the joint [rad] (default 0).
    #[serde(default)]
    pub backlash: f64,
}

/// The intermediate suspension mass of every wheel.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParticleConfig {
    /// Particle mass `m_L` [kg], scalar or per wheel.
    pub mass: PerWheel,
}

/// One spring-damper stage. Exactly one of `installed_length` and `free_length` is given.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StageConfig {
    /// Stiffness `K` [N/m], scalar or per wheel.
    pub stiffness: PerWheel,
    /// Damping `C` [N·s/m], scalar or per wheel.
    pub damping: PerWheel,
    /// Length in the static state of the level robot [m] (MODEL.md §9).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub installed_length: Option<PerWheel>,
    /// Unloaded length [m].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub free_length: Option<PerWheel>,
}

fn default_gravity() -> f64 {
    9.81
}

/// A robot configuration (see the crate docs for the schema and the `paper` preset).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotConfig {
    /// Body-frame `x` of every axle [m], forward positive; `n ≥ 1` entries.
    pub axles: Vec<f64>,
    /// Half the track width `b` [m].
    pub half_width: f64,
    /// Wheel radius `r` [m].
    pub wheel_radius: f64,
    /// Body-frame `z` of the suspension mounts relative to the centre of mass [m] (default 0).
    #[serde(default)]
    pub mount_z: f64,
    /// Gravitational acceleration [m/s²] (default 9.81).
    #[serde(default = "default_gravity")]
    pub gravity: f64,
    /// Suspension variant (default `two_stage`).
    #[serde(default)]
    pub suspension: SuspensionKind,
    /// Body inertia.
    pub body: BodyConfig,
    /// Wheel inertia.
    pub wheel: WheelConfig,
    /// Motor joint.
    pub motor: MotorConfig,
    /// Suspension particles (required for `two_stage`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub particle: Option<ParticleConfig>,
    /// Upper stage: body mount → particle (required for `two_stage`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub upper: Option<StageConfig>,
    /// Lower stage: particle → wheel centre (required for `two_stage`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lower: Option<StageConfig>,
    /// Where the traction acts: `contact` (default, v2) or `mount` (v1, the paper's reading).
    #[serde(default)]
    pub traction_point: TractionPoint,
}

/// Names and one-line descriptions of the robot presets.
pub const ROBOT_PRESETS: &[(&str, &str)] = &[
    (
        "paper",
        "the seed paper's four-wheel robot (Table 1), two-stage suspension of case 1",
    ),
    (
        "paper_rigid",
        "the paper's robot without suspension dynamics (Table 2, case 4)",
    ),
    (
        "six_wheel",
        "a three-axle, six-wheel variant of the paper's robot (axles at +0.3, 0, -0.3 m)",
    ),
    (
        "paper_stiff",
        "the paper's robot with springs for rough ground: upper 4000 N/m, 80 N·s/m, 0.05 m; lower 20000 N/m, 120 N·s/m, 0.03 m",
    ),
];

impl RobotConfig {
    /// The robot preset `name` (see [`ROBOT_PRESETS`]).
    pub fn preset(name: &str) -> Result<RobotConfig> {
        let stage = |k: f64, c: f64| StageConfig {
            stiffness: k.into(),
            damping: c.into(),
            installed_length: Some(0.03.into()),
            free_length: None,
        };
        let paper = RobotConfig {
            axles: vec![0.24, -0.24],
            half_width: 0.145,
            wheel_radius: 0.04,
            mount_z: 0.0,
            gravity: 9.81,
            suspension: SuspensionKind::TwoStage,
            body: BodyConfig {
                mass: 10.0,
                inertia: [0.0708, 0.3007, 0.3701],
            },
            wheel: WheelConfig {
                mass: 0.5,
                inertia_spin: 0.0004,
                inertia_yaw: 0.0002,
            },
            motor: MotorConfig {
                inertia: 1e-4,
                stiffness: 1000.0,
                damping: 0.0,
                backlash: 0.0,
            },
            particle: Some(ParticleConfig { mass: 0.04.into() }),
            upper: Some(stage(180.0, 55.0)),
            lower: Some(stage(185.0, 60.0)),
            traction_point: TractionPoint::Contact,
        };
        match name {
            "paper" => Ok(paper),
            "paper_rigid" => Ok(RobotConfig {
                suspension: SuspensionKind::Rigid,
                ..paper
            }),
            "six_wheel" => Ok(RobotConfig {
                axles: vec![0.3, 0.0, -0.3],
                body: BodyConfig {
                    mass: 15.0,
                    inertia: [0.106, 0.55, 0.63],
                },
                upper: Some(stage(270.0, 55.0)),
                lower: Some(stage(280.0, 60.0)),
                ..paper
            }),
            "paper_stiff" => Ok(RobotConfig {
                upper: Some(StageConfig {
                    installed_length: Some(0.05.into()),
                    ..stage(4000.0, 80.0)
                }),
                lower: Some(stage(20000.0, 120.0)),
                ..paper
            }),
            _ => Err(unknown("robot preset", name, ROBOT_PRESETS)),
        }
    }

    /// Parses a TOML document.
    pub fn from_toml_str(text: &str) -> Result<RobotConfig> {
        toml::from_str(text).map_err(|e| NaxleError::Parse {
            source_name: "TOML".into(),
            message: e.to_string(),
        })
    }

    /// Parses a JSON document.
    pub fn from_json_str(text: &str) -> Result<RobotConfig> {
        serde_json::from_str(text).map_err(|e| NaxleError::Parse {
            source_name: "JSON".into(),
            message: e.to_string(),
        })
    }

    /// Parses a JSON value (e.g. converted from a Python dict).
    pub fn from_json_value(value: serde_json::Value) -> Result<RobotConfig> {
        serde_json::from_value(value).map_err(|e| NaxleError::Parse {
            source_name: "robot configuration".into(),
            message: e.to_string(),
        })
    }

    /// The configuration as a JSON value.
    pub fn to_json_value(&self) -> serde_json::Value {
        serde_json::to_value(self).unwrap_or(serde_json::Value::Null)
    }
}

pub(crate) fn unknown(kind: &str, name: &str, table: &[(&str, &str)]) -> NaxleError {
    NaxleError::UnknownName {
        kind: kind.into(),
        name: name.into(),
        allowed: table.iter().map(|(n, _)| *n).collect::<Vec<_>>().join(", "),
    }
}
