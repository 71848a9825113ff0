//! Scenarios: a robot, a surface, a torque input, solver settings and an end time — the paper's
//! four cases of MODEL.md §11 as presets, and the scenario file format of the CLI.

use std::fmt;
use std::path::PathBuf;

use serde::de::{self, Deserializer, MapAccess, Visitor};
use serde::{Deserialize, Serialize, Serializer};

use crate::config::{unknown, RobotConfig, StageConfig, SurfaceConfig, SuspensionKind};
use crate::error::{check_vec, NaxleError, Result};
use crate::model::Model;
use crate::patches::{PatchConfig, RegionConfig, SurfacePatches};
use crate::simulate::{
    Drive, DriveConfig, SimOptions, SolverSettings, TorqueConfig, TorqueInput, TorqueSchedule,
    TwistConfig,
};
use crate::terrain::{Terrain, TerrainConfig, World};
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
    /// The terrain components (`[[terrain]]` tables; none: flat ground).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub terrain: Vec<TerrainConfig>,
    /// The surface patches (`[[surface_patch]]` tables; none: the surface everywhere), later
    /// ones on top.
    #[serde(
        default,
        rename = "surface_patch",
        skip_serializing_if = "Vec::is_empty"
    )]
    pub patches: Vec<PatchConfig>,
    /// The torque schedule (give this or `drive`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub torque: Option<TorqueConfig>,
    /// A drive controller (`[drive]`, tagged by `controller`), instead of `torque`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub drive: Option<DriveConfig>,
    /// Solver settings.
    #[serde(default)]
    pub solver: SolverSettings,
    /// End time [s].
    pub t_end: f64,
    /// Initial state (default: equilibrium at the origin, at rest).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub initial: Option<InitialState>,
    /// The sensors (`[[sensor]]` tables, tagged by `kind`; docs/sensors.md); none: no sensor
    /// logs.
    #[serde(default, rename = "sensor", skip_serializing_if = "Vec::is_empty")]
    pub sensors: Vec<crate::sensors::SensorConfig>,
    /// The folder relative grid files are read from (the scenario file's folder; not part of the
    /// file format).
    #[serde(skip)]
    pub base_dir: Option<PathBuf>,
}

/// A scenario with every part validated and ready to run.
#[derive(Clone, Debug)]
pub struct Scenario {
    /// The configuration it was built from.
    pub config: ScenarioConfig,
    /// The robot.
    pub model: Model,
    /// The world: surface and terrain.
    pub world: World,
    /// The torque input: a schedule or a drive controller.
    pub input: ScenarioInput,
    /// Run options (end time, solver, initial state).
    pub options: SimOptions,
}

/// The validated torque input of a scenario: `[torque]` or `[drive]`.
#[derive(Clone, Debug, PartialEq)]
pub enum ScenarioInput {
    /// A torque schedule (`[torque]`).
    Schedule(TorqueSchedule),
    /// A drive controller (`[drive]`).
    Drive(Box<Drive>),
}

impl ScenarioInput {
    /// The input of a run: the schedule by reference, or a fresh copy of the drive (integrators
    /// cleared), so that every run starts alike.
    pub fn torque_input(&self) -> TorqueInput<'_> {
        match self {
            ScenarioInput::Schedule(s) => TorqueInput::Schedule(s),
            ScenarioInput::Drive(d) => TorqueInput::Drive(Box::new(d.fresh())),
        }
    }

    /// The schedule, for a `[torque]` scenario.
    pub fn schedule(&self) -> Option<&TorqueSchedule> {
        match self {
            ScenarioInput::Schedule(s) => Some(s),
            ScenarioInput::Drive(_) => None,
        }
    }

    /// The drive, for a `[drive]` scenario.
    pub fn drive(&self) -> Option<&Drive> {
        match self {
            ScenarioInput::Drive(d) => Some(d.as_ref()),
            ScenarioInput::Schedule(_) => None,
        }
    }
}

impl Scenario {
    /// The torque input of a run of this scenario ([`ScenarioInput::torque_input`]): the one
    /// place where runs of a scenario get their input.
    pub fn torque_input(&self) -> TorqueInput<'_> {
        self.input.torque_input()
    }

    /// The sensors of the scenario (`[[sensor]]`, validated by [`ScenarioConfig::build`]) with
    /// their noise streams seeded from `seed`; `None` when it has none.
    ///
    /// # Errors
    /// Those of [`crate::SensorSuite::new`] (not after a successful `build`).
    pub fn sensor_suite(&self, seed: u64) -> Result<Option<crate::sensors::SensorSuite>> {
        if self.config.sensors.is_empty() {
            return Ok(None);
        }
        crate::sensors::SensorSuite::new(&self.config.sensors, self.model.clone(), seed).map(Some)
    }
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
    (
        "ridge",
        "paper_stiff robot crossing a 3 cm speed bump (ridge 0.4 m wide at x = 1 m, steepest slope 13°) at about 1 m/s on dry asphalt, 3 s",
    ),
    (
        "grade",
        "paper_stiff robot climbing a 10 % grade from rest on dry asphalt, 3 s",
    ),
    (
        "washboard",
        "paper_stiff robot on a washboard track (waves of 5 mm, 0.25 m wavelength) at about 1 m/s on dry asphalt, 3 s",
    ),
    (
        "uneven-turn",
        "paper_stiff robot on uneven gravel (crossed waves, a bump and a dip) under the paper's torques: straight, then spinning to the right, 4 s",
    ),
    (
        "square-gravel",
        "paper robot driven by the twist controller around a 0.5 m square on loose gravel: 1 s at 0.5 m/s, a quarter turn on the spot (1 rad/s for 1.67 s), four times, 11.68 s",
    ),
    (
        "square-ice",
        "the twist-driven square of square-gravel on ice: the robot hardly turns and slides on, 11.68 s",
    ),
    (
        "split-mu",
        "split-µ straight-line acceleration: paper_stiff robot, left wheels on ice (half-plane y > 0), right wheels on dry asphalt, equal torques of 0.5 N·m from rest; the gripping side pushes harder and the robot yaws to the left, 1 s",
    ),
    (
        "gravel-ice-turn",
        "gravel-to-ice transition during a turn: paper robot driven by the twist controller on an arc (0.3 m/s, 0.6 rad/s) on loose gravel into ice beyond x = 0.6 m (blend 0.1 m): the front wheels reach it after a 30° turn, and on the ice the robot stops turning and slides on, 4 s",
    ),
];

/// Duration [s] of each quarter turn (at 1 rad/s) of the square presets.
pub const SQUARE_TURN: f64 = 1.67;

/// The twist drive of the square presets: four times 1 s straight at 0.5 m/s, then a quarter
/// turn on the spot (1 rad/s for [`SQUARE_TURN`] s), then stop.
fn square_drive() -> DriveConfig {
    let leg = 1.0 + SQUARE_TURN;
    let mut schedule = Vec::new();
    for k in 0..4 {
        let t0 = k as f64 * leg;
        schedule.push((t0, 0.5, 0.0));
        schedule.push((t0 + 1.0, 0.0, 1.0));
    }
    schedule.push((4.0 * leg, 0.0, 0.0));
    DriveConfig::Twist(TwistConfig {
        kp: 0.05,
        ki: 1.0,
        tau_max: 1.5,
        chi: 1.0,
        period: 0.001,
        schedule,
    })
}

/// A torque schedule that brings the paper's robot to about 1 m/s on dry asphalt in 0.4 s and
/// then holds a torque that balances the rolling resistance.
fn cruise(torque: f64) -> TorqueConfig {
    TorqueConfig::Table(crate::simulate::TorqueTable {
        preset: None,
        schedule: Some(vec![(0.0, vec![torque; 4]), (0.4, vec![0.02; 4])]),
    })
}

impl ScenarioConfig {
    /// A scenario preset.
    pub fn preset(name: &str) -> Result<ScenarioConfig> {
        let mut robot = RobotConfig::preset("paper")?;
        let mut surface = "loose_gravel";
        let mut terrain = Vec::new();
        let mut patches = Vec::new();
        let mut torque = Some(TorqueConfig::Preset("paper".into()));
        let mut drive = None;
        let mut t_end = 4.0;
        let mut solver = SolverSettings::default();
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
            "square-gravel" | "square-ice" => {
                if name == "square-ice" {
                    surface = "ice";
                }
                torque = None;
                drive = Some(square_drive());
                t_end = 4.0 * (1.0 + SQUARE_TURN) + 1.0;
                solver.dt_out = 0.01;
            }
            "split-mu" => {
                robot = RobotConfig::preset("paper_stiff")?;
                surface = "dry_asphalt";
                t_end = 1.0;
                solver.dt_out = 0.002;
                patches.push(PatchConfig {
                    surface: Some(SurfaceConfig::Preset("ice".into())),
                    region: RegionConfig::HalfPlane {
                        point: [0.0, 0.0],
                        normal: [0.0, 1.0],
                    },
                    blend: crate::patches::DEFAULT_BLEND,
                });
                torque = Some(TorqueConfig::Table(crate::simulate::TorqueTable {
                    preset: None,
                    schedule: Some(vec![(0.0, vec![0.5; 4])]),
                }));
            }
            "gravel-ice-turn" => {
                t_end = 4.0;
                solver.dt_out = 0.005;
                patches.push(PatchConfig {
                    surface: Some(SurfaceConfig::Preset("ice".into())),
                    region: RegionConfig::HalfPlane {
                        point: [0.6, 0.0],
                        normal: [1.0, 0.0],
                    },
                    blend: 0.1,
                });
                torque = None;
                drive = Some(DriveConfig::Twist(TwistConfig {
                    kp: 0.05,
                    ki: 1.0,
                    tau_max: 1.5,
                    chi: 1.0,
                    period: 0.001,
                    schedule: vec![(0.0, 0.3, 0.6)],
                }));
            }
            "ridge" | "grade" | "washboard" | "uneven-turn" => {
                robot = RobotConfig::preset("paper_stiff")?;
                surface = "dry_asphalt";
                t_end = 3.0;
                solver.dt_out = 0.002;
                match name {
                    "ridge" => {
                        terrain.push(TerrainConfig::Ridge {
                            position: 1.0,
                            width: 0.4,
                            height: 0.03,
                            direction_deg: 0.0,
                        });
                        torque = Some(cruise(0.3));
                    }
                    "grade" => {
                        terrain.push(TerrainConfig::Plane {
                            slope: [0.1, 0.0],
                            height: 0.0,
                        });
                        torque = Some(TorqueConfig::Table(crate::simulate::TorqueTable {
                            preset: None,
                            schedule: Some(vec![(0.0, vec![0.3; 4])]),
                        }));
                    }
                    "washboard" => {
                        terrain.push(TerrainConfig::Waves {
                            amplitude: 0.005,
                            wavelength: 0.25,
                            direction_deg: 0.0,
                            phase: 0.0,
                        });
                        torque = Some(cruise(0.3));
                    }
                    _ => {
                        surface = "loose_gravel";
                        t_end = 4.0;
                        terrain.extend([
                            TerrainConfig::Waves {
                                amplitude: 0.008,
                                wavelength: 0.9,
                                direction_deg: 30.0,
                                phase: 0.0,
                            },
                            TerrainConfig::Waves {
                                amplitude: 0.006,
                                wavelength: 0.6,
                                direction_deg: -60.0,
                                phase: 1.0,
                            },
                            TerrainConfig::Bump {
                                center: [0.6, 0.1],
                                radius: 0.25,
                                height: 0.025,
                            },
                            TerrainConfig::Bump {
                                center: [0.9, 0.5],
                                radius: 0.2,
                                height: -0.02,
                            },
                        ]);
                    }
                }
            }
            _ => return Err(unknown("scenario preset", name, SCENARIO_PRESETS)),
        }
        Ok(ScenarioConfig {
            robot: RobotSpec::Config(Box::new(robot)),
            surface: SurfaceConfig::Preset(surface.into()),
            terrain,
            patches,
            torque,
            drive,
            solver,
            t_end,
            initial: None,
            sensors: Vec::new(),
            base_dir: None,
        })
    }

    /// The scenario of the file at `path` whose text is `text` (read by the caller, e.g. with
    /// [`crate::config::read_config_text`]): JSON when the extension is `.json` (any case),
    /// TOML otherwise; the terrain's grid files are looked up relative to the file's directory
    /// (`base_dir`). The one reader of scenario files for `naxle run` and Python's
    /// `naxle.load_scenario`.
    ///
    /// # Errors
    /// [`NaxleError::Parse`] naming the file for text that does not parse.
    pub fn from_file_text(path: &std::path::Path, text: &str) -> Result<ScenarioConfig> {
        let label = path.display().to_string();
        let json = path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("json"));
        let mut config = if json {
            ScenarioConfig::from_json_str(text, &label)?
        } else {
            ScenarioConfig::from_toml_str(text, &label)?
        };
        config.base_dir = Some(
            path.parent()
                .filter(|d| !d.as_os_str().is_empty())
                .map_or_else(|| PathBuf::from("."), std::path::Path::to_path_buf),
        );
        Ok(config)
    }

    /// Parses TOML; `source_name` (a file name) appears in errors.
    pub fn from_toml_str(text: &str, source_name: &str) -> Result<ScenarioConfig> {
        toml::from_str(text).map_err(|e| NaxleError::Parse {
            source_name: source_name.into(),
            message: crate::config::toml_message(&e),
        })
    }

    /// Parses JSON.
    pub fn from_json_str(text: &str, source_name: &str) -> Result<ScenarioConfig> {
        serde_json::from_str(text).map_err(|e| NaxleError::Parse {
            source_name: source_name.into(),
            message: e.to_string(),
        })
    }

    /// Validates every part (robot, surface, terrain, torque, solver settings, end time,
    /// initial state).
    pub fn build(&self) -> Result<Scenario> {
        let model = Model::new(&self.robot.resolve()?)?;
        let surface = Surface::new(&self.surface)?;
        let terrain = Terrain::new(&self.terrain, self.base_dir.as_deref())?;
        let patches = SurfacePatches::new(&self.patches, &surface, "surface_patch")?;
        let world = World::new(surface, terrain).with_patches(patches);
        world.check_model(&model)?;
        let input = match (&self.torque, &self.drive) {
            (Some(torque), None) => ScenarioInput::Schedule(torque.resolve(model.n_wheels)?),
            (None, Some(drive)) => ScenarioInput::Drive(Box::new(drive.build(&model, "drive")?)),
            (Some(_), Some(_)) => {
                return Err(crate::error::invalid(
                    "drive",
                    "a table",
                    "give either `torque` or `drive`, not both",
                ))
            }
            (None, None) => {
                return Err(crate::error::invalid(
                    "torque",
                    "missing",
                    "give a torque schedule (`torque`) or a drive controller (`drive`)",
                ))
            }
        };
        self.solver.validate()?;
        let mut options = SimOptions {
            t_end: self.t_end,
            solver: self.solver.clone(),
            q0: None,
            v0: None,
            stop: None,
        };
        if let Some(init) = &self.initial {
            // Checked here, under the names of the file, so that `naxle check` refuses what a
            // run would (the run checks `q0`/`v0` again, for callers that set them directly).
            if let Some(q) = &init.q {
                check_vec("initial.q", q, model.nq)?;
            }
            if let Some(v) = &init.v {
                check_vec("initial.v", v, model.nv)?;
            }
            options.q0 = Some(match &init.q {
                Some(q) => q.clone(),
                None => crate::equilibrium::equilibrium(
                    &model,
                    &world.terrain,
                    init.x,
                    init.y,
                    init.yaw,
                )?,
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
        // The limit `run` applies, so that `naxle check` refuses what `naxle run` would.
        crate::simulate::check_sample_count(self.t_end, self.solver.dt_out)?;
        if !self.sensors.is_empty() {
            crate::sensors::SensorSuite::new(&self.sensors, model.clone(), 0)?
                .check_grid(self.solver.dt_out, "solver.dt_out")?;
        }
        Ok(Scenario {
            config: self.clone(),
            model,
            world,
            input,
            options,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn with_initial(initial: &str) -> Result<Scenario> {
        let text = format!(
            "robot = \"paper\"\nsurface = \"ice\"\ntorque = \"paper\"\nt_end = 1\n[initial]\n{initial}\n"
        );
        ScenarioConfig::from_toml_str(&text, "s.toml")?.build()
    }

    #[test]
    fn the_initial_state_is_checked_under_its_own_names() {
        let nq = Model::new(&RobotConfig::preset("paper").unwrap())
            .unwrap()
            .nq;
        let nv = Model::new(&RobotConfig::preset("paper").unwrap())
            .unwrap()
            .nv;
        let zeros = |n: usize| vec!["0.0"; n].join(", ");
        for (initial, needles) in [
            (
                "q = [0.0, 0.0]".to_string(),
                vec!["`initial.q`".to_string(), format!("expected {nq}, got 2")],
            ),
            (
                format!("q = [{}, nan]", zeros(nq - 1)),
                vec![
                    "`initial.q`".to_string(),
                    format!("index {}", nq - 1),
                    "NaN".into(),
                ],
            ),
            (
                "v = [1.0]".to_string(),
                vec!["`initial.v`".to_string(), format!("expected {nv}, got 1")],
            ),
            (
                format!("v = [inf, {}]", zeros(nv - 1)),
                vec!["`initial.v`".to_string(), "index 0".into(), "inf".into()],
            ),
        ] {
            let e = with_initial(&initial).unwrap_err().to_string();
            for n in &needles {
                assert!(e.contains(n.as_str()), "{initial}: expected {n:?} in: {e}");
            }
            assert!(!e.contains("q0") && !e.contains("v0"), "{e}");
        }
        let ok = with_initial(&format!("v = [{}]", zeros(nv))).unwrap();
        assert_eq!(ok.options.v0.as_deref().map(<[f64]>::len), Some(nv));
    }
}
