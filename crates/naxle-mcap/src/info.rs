//! What a recording says about the run that made it.

use naxle_core::config::{SurfaceTable, ROBOT_PRESETS};
use naxle_core::{
    Model, NaxleError, RobotConfig, ScenarioConfig, SimOptions, SurfaceConfig, Terrain,
    TorqueConfig, TorqueSchedule,
};
use serde_json::{json, Value};

/// A scenario file to attach to a recording.
#[derive(Clone, Debug, PartialEq)]
pub struct ScenarioFile {
    /// File name (no directories), e.g. `case1.toml`.
    pub name: String,
    /// Media type, e.g. `application/toml`.
    pub media_type: String,
    /// The file's bytes.
    pub data: Vec<u8>,
}

/// The resolved configuration of a run, written to the `naxle` metadata record.
#[derive(Clone, Debug, PartialEq)]
pub struct RunInfo {
    /// Scenario name (a preset name or the scenario file's stem).
    pub name: String,
    /// The resolved robot configuration (`RobotConfig` as JSON).
    pub robot: Value,
    /// The surface: as given, plus the preset's full table when it is a preset name.
    pub surface: Value,
    /// The terrain: the JSON list of its components (`TerrainConfig`s; `[]` for flat ground).
    pub terrain: Value,
    /// The torque input (a preset name, a schedule, or a description of a controller).
    pub torque: Value,
    /// Solver settings (`SolverSettings` as JSON).
    pub solver: Value,
    /// End time [s].
    pub t_end: f64,
    /// The initial state as given (`null`: equilibrium at the origin, at rest).
    pub initial: Value,
    /// The scenario file, attached to the recording when present.
    pub scenario_file: Option<ScenarioFile>,
}

fn json_of<T: serde::Serialize>(x: &T) -> Value {
    serde_json::to_value(x).unwrap_or(Value::Null)
}

/// The surface as JSON; a preset name is expanded to `{ "preset": name, ...its table }`.
fn surface_json(surface: &SurfaceConfig) -> Value {
    match surface {
        SurfaceConfig::Preset(name) => match SurfaceTable::preset(name) {
            Ok(mut table) => {
                table.preset = Some(name.clone());
                json_of(&table)
            }
            Err(_) => json!(name),
        },
        SurfaceConfig::Table(_) => surface.to_json_value(),
    }
}

/// The torque input of a built scenario as JSON: [`schedule_json`] for a schedule, the drive
/// configuration (`{"controller": "twist", …}`) for a drive.
pub fn input_json(input: &naxle_core::ScenarioInput) -> Value {
    match input {
        naxle_core::ScenarioInput::Schedule(s) => schedule_json(s),
        naxle_core::ScenarioInput::Drive(d) => json_of(d.config()),
    }
}

/// A torque schedule as JSON: `{"schedule": [[t_start, [τ…]], …]}`.
pub fn schedule_json(schedule: &TorqueSchedule) -> Value {
    json!({ "schedule": schedule.segments() })
}

impl RunInfo {
    /// The information of a scenario file's configuration (the robot is resolved).
    pub fn from_scenario(name: &str, config: &ScenarioConfig) -> Result<RunInfo, NaxleError> {
        let robot: RobotConfig = config.robot.resolve()?;
        let mut robot_json = robot.to_json_value();
        if let (naxle_core::RobotSpec::Preset(p), Value::Object(map)) =
            (&config.robot, &mut robot_json)
        {
            if ROBOT_PRESETS.iter().any(|(n, _)| n == p) {
                map.insert("preset".into(), json!(p));
            }
        }
        Ok(RunInfo {
            name: name.into(),
            robot: robot_json,
            surface: surface_json(&config.surface),
            terrain: json_of(&config.terrain),
            torque: match (&config.torque, &config.drive) {
                (_, Some(drive)) => json_of(drive),
                (Some(torque), None) => torque_json(torque),
                (None, None) => Value::Null,
            },
            solver: json_of(&config.solver),
            t_end: config.t_end,
            initial: config.initial.as_ref().map(json_of).unwrap_or(Value::Null),
            scenario_file: None,
        })
    }

    /// The information of a run set up in code: a model, a surface, a terrain (its components
    /// as configured, [`Terrain::config`]), a torque description (e.g. [`schedule_json`], or
    /// `{"controller": "..."}`) and the options.
    pub fn from_parts(
        name: &str,
        model: &Model,
        surface: &SurfaceConfig,
        terrain: &Terrain,
        torque: Value,
        options: &SimOptions,
    ) -> RunInfo {
        RunInfo {
            name: name.into(),
            robot: model.config().to_json_value(),
            surface: surface_json(surface),
            terrain: json_of(&terrain.config()),
            torque,
            solver: json_of(&options.solver),
            t_end: options.t_end,
            initial: match (&options.q0, &options.v0) {
                (None, None) => Value::Null,
                (q, v) => json!({ "q": q, "v": v }),
            },
            scenario_file: None,
        }
    }

    /// Adds the scenario file to attach.
    pub fn with_scenario_file(mut self, file: ScenarioFile) -> RunInfo {
        self.scenario_file = Some(file);
        self
    }
}

fn torque_json(torque: &TorqueConfig) -> Value {
    json_of(torque)
}
