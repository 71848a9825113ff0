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
    /// Torque–speed envelope of the motor (default: none, an ideal torque source; an extension
    /// beyond MODEL.md, see `docs/model.md`, "Motor limits").
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub limits: Option<MotorLimitsConfig>,
    /// Voltage-driven DC motor (default: none; exclusive with `limits`): every input of the
    /// wheel is then the armature voltage [V] (`docs/model.md`, "Motor limits").
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dc: Option<DcMotorConfig>,
}

/// The torque–speed envelope of a DC motor with a current limit and an optional power limit:
/// the delivered torque is the commanded one clamped to `|τ| ≤ min(τ_s, P/|θm'|)` and to the
/// voltage band `−τ_s (1 + θm'/ω_0) ≤ τ ≤ τ_s (1 − θm'/ω_0)` (`docs/model.md`, "Motor limits").
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotorLimitsConfig {
    /// Stall torque `τ_s` [N·m] (> 0), scalar or per wheel.
    pub stall_torque: PerWheel,
    /// No-load speed `ω_0` of the rotor [rad/s] (> 0), scalar or per wheel.
    pub no_load_speed: PerWheel,
    /// Mechanical power limit `P` [W] (> 0; default none): `|τ θm'| ≤ P`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub power_limit: Option<PerWheel>,
}

/// A voltage-driven DC motor with a gearbox (quasi-static armature, no inductance): the input of
/// the wheel is the armature voltage `u` [V], and the torque delivered on the gearbox output side
/// `θm` is `τ = G k_t i`, `i = clamp((clamp(u, −V_s, V_s) − k_e G θm') / R, −i_max, i_max)`
/// (`docs/model.md`, "Motor limits"). `motor.inertia` is then the inertia reflected to `θm`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DcMotorConfig {
    /// Torque constant `k_t` [N·m/A] (> 0), scalar or per wheel.
    pub torque_constant: PerWheel,
    /// Back-EMF constant `k_e` [V·s/rad] (> 0), scalar or per wheel.
    pub back_emf_constant: PerWheel,
    /// Winding (armature) resistance `R` [Ω] (> 0), scalar or per wheel.
    pub resistance: PerWheel,
    /// Gear ratio `G` (> 0, default 1): motor shaft rate over `θm'`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gear_ratio: Option<PerWheel>,
    /// Current limit `i_max` [A] (> 0; default none): `|i| ≤ i_max`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub current_limit: Option<PerWheel>,
    /// Supply voltage `V_s` [V] (> 0; default none): the input is clamped to `|u| ≤ V_s`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub supply_voltage: Option<PerWheel>,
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
                limits: None,
                dc: None,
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
            message: toml_message(&e),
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
        from_json(&value, "robot configuration", "")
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

/// The largest configuration file naxle reads as text (a scenario, sweep, robot or terrain
/// file, TOML or JSON): 64 MiB. Height grids belong in `.npy` files, which have their own limit.
pub const MAX_CONFIG_FILE_BYTES: u64 = 64 << 20;

/// Reads at most `limit` bytes of the file at `path`. A file that holds more (also a pipe or a
/// device such as `/dev/zero`, whose size is not known up front) is an error of kind
/// `InvalidData` after `limit + 1` bytes have been read, never more: nothing a path points at can
/// fill the memory.
pub fn read_bounded(path: &std::path::Path, limit: u64) -> std::io::Result<Vec<u8>> {
    use std::io::Read;
    let file = std::fs::File::open(path)?;
    let mut bytes = Vec::new();
    file.take(limit.saturating_add(1)).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > limit {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("larger than the limit of {limit} bytes"),
        ));
    }
    Ok(bytes)
}

/// Reads a file of a list of tables named `key`, of at most `limit` bytes: TOML `[[key]]` tables
/// (no other key), or JSON (a list of objects, one object, or an object with a `key` list). The
/// items' errors name `key[k]` and the file; `what` (`"terrain"`) and `hint` go into the message
/// of a file that cannot be read.
pub(crate) fn read_list_file<T: serde::de::DeserializeOwned>(
    path: &std::path::Path,
    key: &str,
    limit: u64,
    what: &str,
    hint: &str,
) -> Result<Vec<T>> {
    let name = path.display().to_string();
    let text = read_bounded(path, limit)
        .and_then(|b| {
            String::from_utf8(b)
                .map_err(|_| std::io::Error::new(std::io::ErrorKind::InvalidData, "not UTF-8 text"))
        })
        .map_err(|e| NaxleError::Parse {
            source_name: name.clone(),
            message: format!("cannot read the {what} file: {e}{hint}"),
        })?;
    let parse_err = |message: String| NaxleError::Parse {
        source_name: name.clone(),
        message,
    };
    if !path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("json"))
    {
        let mut tables = toml::from_str::<std::collections::BTreeMap<String, Vec<T>>>(&text)
            .map_err(|e| parse_err(toml_message(&e)))?;
        if let Some(other) = tables.keys().find(|k| k.as_str() != key) {
            return Err(parse_err(format!(
                "unknown key `{other}`: a {what} file holds only `[[{key}]]` tables"
            )));
        }
        return Ok(tables.remove(key).unwrap_or_default());
    }
    let value: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| parse_err(e.to_string()))?;
    let list = match value {
        serde_json::Value::Object(mut m) if m.contains_key(key) => {
            m.remove(key).unwrap_or_default()
        }
        other => other,
    };
    let items = match list {
        serde_json::Value::Array(items) => items,
        other => vec![other],
    };
    items
        .iter()
        .enumerate()
        .map(|(k, item)| from_json(item, &name, &format!("{key}[{k}]")))
        .collect()
}

/// [`read_bounded`] for a UTF-8 text file of at most [`MAX_CONFIG_FILE_BYTES`].
pub fn read_config_text(path: &std::path::Path) -> std::io::Result<String> {
    String::from_utf8(read_bounded(path, MAX_CONFIG_FILE_BYTES)?)
        .map_err(|_| std::io::Error::new(std::io::ErrorKind::InvalidData, "not UTF-8 text"))
}

/// The message of a TOML parse error, with every line of it cut to 200 characters: the error
/// quotes the source line, which may be a 500 kB one.
pub fn toml_message(e: &toml::de::Error) -> String {
    const MAX: usize = 200;
    let text = e.to_string();
    let mut out = String::with_capacity(text.len().min(4096));
    for (i, line) in text.lines().enumerate() {
        if i > 0 {
            out.push('\n');
        }
        match line.char_indices().nth(MAX) {
            Some((cut, _)) => {
                out.push_str(&line[..cut]);
                out.push_str(" …");
            }
            None => out.push_str(line),
        }
    }
    out
}

/// Deserializes a configuration given as a JSON value (Python dicts, sweep rows, JSON files).
/// A failure is a [`NaxleError::Parse`] from `source_name` whose message starts with the
/// dotted path of the failing field under `root` (`` `motor.stiffness`: invalid type: … ``,
/// `` `terrain[0].amplitude`: … ``).
///
/// The path is tracked while deserializing. Inside an internally tagged enum (`kind = …`,
/// `model = …`) serde buffers the content and the path stops at the enum; the field is then
/// found in the value: the one leaf below that point whose JSON type is the unexpected one
/// named by the error (when exactly one matches).
pub fn from_json<T: serde::de::DeserializeOwned>(
    value: &serde_json::Value,
    source_name: &str,
    root: &str,
) -> Result<T> {
    let err = match serde_path_to_error::deserialize::<_, T>(value) {
        Ok(t) => return Ok(t),
        Err(e) => e,
    };
    let err_last = err.path().iter().next_back().cloned();
    let mut path = root.to_owned();
    let mut at = Some(value);
    for segment in err.path().iter() {
        use serde_path_to_error::Segment;
        match segment {
            Segment::Seq { index } => {
                path.push_str(&format!("[{index}]"));
                at = at.and_then(|v| v.get(index));
            }
            Segment::Map { key } | Segment::Enum { variant: key } => {
                push_key(&mut path, key);
                at = at.and_then(|v| v.get(key.as_str()));
            }
            Segment::Unknown => at = None,
        }
    }
    let mut message = err.into_inner().to_string();
    // Some fields name themselves in their own errors (for TOML, where no path is tracked):
    // the path says it already.
    if let Some(serde_path_to_error::Segment::Map { key }) = err_last.as_ref() {
        if let Some(rest) = message.strip_prefix(&format!("`{key}`: ")) {
            message = rest.to_owned();
        }
    }
    if let (Some(at), Some(unexpected)) = (at, unexpected_part(&message)) {
        let mut found = Vec::new();
        let mut budget = 100_000;
        find_leaves(
            at,
            unexpected,
            &mut String::new(),
            0,
            &mut found,
            &mut budget,
        );
        if let ([one], true) = (found.as_slice(), budget > 0) {
            path.push_str(one);
        }
    }
    if let Some(p) = path.strip_prefix('.') {
        path = p.to_owned();
    }
    // A deserializer that names its own field paths (the torque table's) is not named twice.
    let message = if path.is_empty() || message.contains(&format!("`{path}")) {
        message
    } else {
        format!("`{path}`: {message}")
    };
    Err(NaxleError::Parse {
        source_name: source_name.into(),
        message,
    })
}

fn push_key(path: &mut String, key: &str) {
    if !path.is_empty() {
        path.push('.');
    }
    path.push_str(key);
}

/// `string "big"` of `invalid type: string "big", expected f64` (also `invalid value: …`).
fn unexpected_part(message: &str) -> Option<&str> {
    let rest = message
        .strip_prefix("invalid type: ")
        .or_else(|| message.strip_prefix("invalid value: "))?;
    rest.rsplit_once(", expected ").map(|(u, _)| u)
}

/// How serde names a JSON value in an "invalid type" error (`string "big"`, `integer `3``,
/// `sequence`, `map`): the same words, from serde_json itself.
fn describe(value: &serde_json::Value) -> Option<String> {
    match value {
        serde_json::Value::Array(_) => Some("sequence".into()),
        serde_json::Value::Object(_) => Some("map".into()),
        scalar => {
            // A unit struct accepts no JSON scalar but `null`; its error names the value.
            #[derive(Debug, serde::Deserialize)]
            struct Nothing;
            let e = serde_json::from_value::<Nothing>(scalar.clone()).err()?;
            unexpected_part(&e.to_string()).map(str::to_owned)
        }
    }
}

/// Every place below `value` (relative paths, `.key` / `[i]`) whose description is
/// `unexpected`. The search is bounded in depth and in the number of values looked at (a
/// large height grid is not scanned to its end for an error message); it stops at a second
/// match.
fn find_leaves(
    value: &serde_json::Value,
    unexpected: &str,
    path: &mut String,
    depth: usize,
    found: &mut Vec<String>,
    budget: &mut usize,
) {
    if depth > 64 || found.len() > 1 || *budget == 0 {
        return;
    }
    *budget -= 1;
    if depth > 0 && describe(value).as_deref() == Some(unexpected) {
        found.push(path.clone());
    }
    let len = path.len();
    match value {
        serde_json::Value::Object(map) => {
            for (k, v) in map {
                path.push('.');
                path.push_str(k);
                find_leaves(v, unexpected, path, depth + 1, found, budget);
                path.truncate(len);
            }
        }
        serde_json::Value::Array(items) => {
            for (i, v) in items.iter().enumerate() {
                path.push_str(&format!("[{i}]"));
                find_leaves(v, unexpected, path, depth + 1, found, budget);
                path.truncate(len);
            }
        }
        _ => {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::ScenarioConfig;
    use crate::terrain::TerrainConfig;
    use serde_json::json;

    fn message<T: serde::de::DeserializeOwned + fmt::Debug>(v: serde_json::Value) -> String {
        from_json::<T>(&v, "test", "").unwrap_err().to_string()
    }

    #[test]
    fn errors_name_the_field_path() {
        let m = message::<RobotConfig>(json!({"motor": {"stiffness": "stiff"}}));
        assert!(m.contains("`motor.stiffness`: invalid type"), "{m}");
        // A field that names itself in its error is not named twice.
        let m = message::<ScenarioConfig>(json!({"surface": {"preset": "ice", "lon_peak": "x"}}));
        assert!(m.contains("`surface.lon_peak`: invalid type"), "{m}");
        assert!(!m.contains("`lon_peak`: "), "{m}");
        // The torque table names its own paths.
        let m = message::<ScenarioConfig>(json!({"torque": {"schedule": [[0.0, [1, "a"]]]}}));
        assert_eq!(m.matches("torque.schedule").count(), 1, "{m}");
    }

    #[test]
    fn errors_inside_tagged_enums_are_located_in_the_value() {
        let m = message::<TerrainConfig>(
            json!({"kind": "waves", "amplitude": "big", "wavelength": 1.0}),
        );
        assert!(m.contains("`amplitude`: invalid type"), "{m}");
        let m = message::<Vec<TerrainConfig>>(json!([
            {"kind": "flat"},
            {"kind": "grid", "origin": [0, 0], "spacing": [1, 1], "heights": [[0, 1], [1, "a"]]}
        ]));
        assert!(m.contains("`[1].heights[1][1]`: invalid type"), "{m}");
        // Two candidates: no guess, the path stops at the enum.
        let m = message::<Vec<TerrainConfig>>(json!([
            {"kind": "waves", "amplitude": "x", "wavelength": "x"}
        ]));
        assert!(m.contains("`[0]`: invalid type"), "{m}");
        // With a root, as the terrain reader gives it.
        let v = json!({"kind": "bump", "center": [0, 0], "radius": 1, "height": true});
        let e = from_json::<TerrainConfig>(&v, "terrain", "terrain[3]").unwrap_err();
        assert!(e.to_string().contains("`terrain[3].height`"), "{e}");
    }

    #[test]
    fn toml_errors_do_not_echo_long_lines() {
        let text = format!("robot = \"paper\"\nsurface = [{}\n", "1, ".repeat(200_000));
        let e = crate::scenario::ScenarioConfig::from_toml_str(&text, "long.toml").unwrap_err();
        let m = e.to_string();
        assert!(m.len() < 2000, "{} bytes", m.len());
        assert!(m.contains("long.toml") && m.contains('…'), "{m}");
    }

    #[test]
    fn bounded_reads_stop_at_the_limit() {
        let dir = std::env::temp_dir().join(format!("naxle-bounded-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("ten.txt");
        std::fs::write(&f, "0123456789").unwrap();
        assert_eq!(read_bounded(&f, 10).unwrap().len(), 10);
        let e = read_bounded(&f, 9).unwrap_err();
        assert_eq!(e.kind(), std::io::ErrorKind::InvalidData);
        assert!(e.to_string().contains("limit of 9 bytes"), "{e}");
        // A device that never ends is read up to the limit only.
        if std::path::Path::new("/dev/zero").exists() {
            let e = read_bounded(std::path::Path::new("/dev/zero"), 1 << 20).unwrap_err();
            assert_eq!(e.kind(), std::io::ErrorKind::InvalidData);
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_huge_value_is_not_scanned_to_its_end() {
        let heights: Vec<Vec<f64>> = vec![vec![0.0; 1000]; 200];
        let mut v = json!({"kind": "grid", "origin": [0, 0], "spacing": [1, 1],
                           "heights": heights});
        v["heights"][199][999] = json!("a");
        let m = message::<TerrainConfig>(v);
        assert!(m.contains("invalid type: string \"a\""), "{m}");
    }
}
