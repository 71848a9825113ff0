//! Scenarios: a robot, a surface, a torque input, solver settings and an end time — the paper's
//! four cases of MODEL.md §11 as presets, and the scenario file format of the CLI.

use std::fmt;

use serde::de::{self, Deserializer, MapAccess, Visitor};
use serde::{Deserialize, Serialize, Serializer};

use crate::config::{unknown, RobotConfig, StageConfig, SurfaceConfig, SuspensionKind};
use crate::error::{NaxleError, Result};
use crate::model::Model;
use crate::simulate::{SimOptions, SolverSettings, TorqueConfig, TorqueSchedule};
use crate::traction::Surface;

/// A robot as written in a scenario: a preset name or a full configuration table.
#[derive(Clone, Debug, PartialEq)]
pub enum RobotSpec {
    /// One of [`crate::config::ROBOT_PRESETS`].
    Preset(String),
    /// A configuration.
    Config(Box<RobotConfig>),
}

impl RobotSpec {
    /// The resolved configuration.
    pub fn resolve(&self) -> Result<RobotConfig> {
        match self {
            RobotSpec::Preset(name) => RobotConfig::preset(name),
            RobotSpec::Config(c) => Ok((**c).clone()),
        }
    }
}

impl Serialize for RobotSpec {
    fn serialize<S: Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        match self {
            RobotSpec::Preset(name) => s.serialize_str(name),
            RobotSpec::Config(c) => c.serialize(s),
        }
    }
}

impl<'de> Deserialize<'de> for RobotSpec {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = RobotSpec;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a robot preset name or a robot configuration table")
            }
            fn visit_str<E: de::Error>(self, s: &str) -> std::result::Result<RobotSpec, E> {
                Ok(RobotSpec::Preset(s.to_owned()))
            }
            fn visit_map<A: MapAccess<'de>>(
                self,
                map: A,
            ) -> std::result::Result<RobotSpec, A::Error> {
                RobotConfig::deserialize(de::value::MapAccessDeserializer::new(map))
                    .map(|c| RobotSpec::Config(Box::new(c)))
            }
        }
        d.deserialize_any(V)
    }
}

/// Initial state of a scenario: a pose for the equilibrium, or a full `(q, v)`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitialState {
    /// Start position `x` [m] of the equilibrium (default 0).
    #[serde(default)]
    pub x: f64,
    /// Start position `y` [m] (default 0).
    #[serde(default)]
    pub y: f64,
    /// Start heading [rad] (default 0).
    #[serde(default)]
    pub yaw: f64,
    /// Full configuration (size `nq`), instead of the equilibrium.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub q: Option<Vec<f64>>,
    /// Initial velocity (size `nv`, default zero).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub v: Option<Vec<f64>>,
}

/// A scenario file (TOML or JSON).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioConfig {
    /// The robot.
    pub robot: RobotSpec,
    /// The surface.
    pub surface: SurfaceConfig,
    /// The torque schedule.
    pub torque: TorqueConfig,
    /// Solver settings.
    #[serde(default)]
    pub solver: SolverSettings,
    /// End time [s].
    pub t_end: f64,
    /// Initial state (default: equilibrium at the origin, at rest).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub initial: Option<InitialState>,
}

/// A scenario with every part validated and ready to run.
#[derive(Clone, Debug)]
pub struct Scenario {
    /// The configuration it was built from.
    pub config: ScenarioConfig,
    /// The robot.
    pub model: Model,
    /// The surface.
    pub surface: Surface,
    /// The torque schedule.
    pub torque: TorqueSchedule,
    /// Run options (end time, solver, initial state).
    pub options: SimOptions,
}

/// Names and descriptions of the scenario presets (the paper's Table 2).
pub const SCENARIO_PRESETS: &[(&str, &str)] = &[
    (
        "paper-case1",
        "paper Table 2 case 1: loose gravel, K = 180/185 N/m, C = 55/60 N·s/m, 4 s",
    ),
    (
        "paper-case2",
        "paper Table 2 case 2: ice, K = 180/185 N/m, C = 55/60 N·s/m, 4 s",
    ),
    (
        "paper-case3",
        "paper Table 2 case 3: loose gravel, K = 180/185 N/m, C = 50/55 N·s/m, 4 s",
    ),
    (
        "paper-case4",
        "paper Table 2 case 4: loose gravel, rigid suspension (no suspension), 4 s",
    ),
];

impl ScenarioConfig {
    /// A scenario preset.
    pub fn preset(name: &str) -> Result<ScenarioConfig> {
        let mut robot = RobotConfig::preset("paper")?;
        let mut surface = "loose_gravel";
        match name {
            "paper-case1" => {}
            "paper-case2" => surface = "ice",
            "paper-case3" => {
                let set = |s: &mut Option<StageConfig>, c: f64| {
                    if let Some(stage) = s {
                        stage.damping = c.into();
                    }
                };
                set(&mut robot.upper, 50.0);
                set(&mut robot.lower, 55.0);
            }
            "paper-case4" => robot.suspension = SuspensionKind::Rigid,
            _ => return Err(unknown("scenario preset", name, SCENARIO_PRESETS)),
        }
        Ok(ScenarioConfig {
            robot: RobotSpec::Config(Box::new(robot)),
            surface: SurfaceConfig::Preset(surface.into()),
            torque: TorqueConfig::Preset("paper".into()),
            solver: SolverSettings::default(),
            t_end: 4.0,
            initial: None,
        })
    }

    /// Parses TOML; `source_name` (a file name) appears in errors.
    pub fn from_toml_str(text: &str, source_name: &str) -> Result<ScenarioConfig> {
        toml::from_str(text).map_err(|e| NaxleError::Parse {
            source_name: source_name.into(),
            message: e.to_string(),
        })
    }

    /// Parses JSON.
    pub fn from_json_str(text: &str, source_name: &str) -> Result<ScenarioConfig> {
        serde_json::from_str(text).map_err(|e| NaxleError::Parse {
            source_name: source_name.into(),
            message: e.to_string(),
        })
    }

    /// Validates every part.
    pub fn build(&self) -> Result<Scenario> {
        let model = Model::new(&self.robot.resolve()?)?;
        let surface = Surface::new(&self.surface)?;
        let torque = self.torque.resolve(model.n_wheels)?;
        let mut options = SimOptions {
            t_end: self.t_end,
            solver: self.solver.clone(),
            q0: None,
            v0: None,
        };
        if let Some(init) = &self.initial {
            options.q0 = Some(match &init.q {
                Some(q) => q.clone(),
                None => crate::equilibrium::equilibrium(&model, init.x, init.y, init.yaw)?,
            });
            options.v0 = init.v.clone();
        }
        if !(self.t_end.is_finite() && self.t_end > 0.0) {
            return Err(crate::error::invalid(
                "t_end",
                self.t_end,
                "must be finite and > 0",
            ));
        }
        Ok(Scenario {
            config: self.clone(),
            model,
            surface,
            torque,
            options,
        })
    }
}
