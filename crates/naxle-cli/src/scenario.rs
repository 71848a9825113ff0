//! Loading a scenario from a file or a preset, with the command-line overrides.

use std::path::{Path, PathBuf};

use anyhow::{anyhow, Context, Result};
use naxle_core::{Method, Scenario, ScenarioConfig, SurfaceConfig};

/// Where a scenario comes from.
#[derive(Clone, Debug)]
pub enum Source {
    /// A TOML (or `.json`) file.
    File(PathBuf),
    /// A scenario preset.
    Preset(String),
}

impl Source {
    /// From the positional file and `--preset`: exactly one must be given.
    pub fn new(file: Option<PathBuf>, preset: Option<String>) -> Result<Source> {
        match (file, preset) {
            (Some(f), None) => Ok(Source::File(f)),
            (None, Some(p)) => Ok(Source::Preset(p)),
            (Some(_), Some(_)) => Err(anyhow!("give a scenario file or --preset, not both")),
            (None, None) => Err(anyhow!(
                "give a scenario file or --preset NAME (see `naxle presets`)"
            )),
        }
    }

    /// A short name: the preset name or the file's stem.
    pub fn name(&self) -> String {
        match self {
            Source::Preset(p) => p.clone(),
            Source::File(f) => f
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "run".into()),
        }
    }

    /// How errors name this source: the file path, or `preset NAME`.
    pub fn label(&self) -> String {
        match self {
            Source::File(f) => f.display().to_string(),
            Source::Preset(p) => format!("preset `{p}`"),
        }
    }
}

/// A loaded scenario file: its text (to attach) and its parsed configuration.
pub struct Loaded {
    /// The source.
    pub source: Source,
    /// The configuration (after overrides).
    pub config: ScenarioConfig,
    /// The file's bytes, when it is a file.
    pub text: Option<String>,
}

/// Reads and parses a scenario.
pub fn load(source: Source) -> Result<Loaded> {
    match &source {
        Source::Preset(name) => {
            let config = ScenarioConfig::preset(name).map_err(|e| anyhow!("{e}"))?;
            Ok(Loaded {
                source,
                config,
                text: None,
            })
        }
        Source::File(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("cannot read scenario file {}", path.display()))?;
            let label = path.display().to_string();
            let config = if is_json(path) {
                ScenarioConfig::from_json_str(&text, &label)
            } else {
                ScenarioConfig::from_toml_str(&text, &label)
            }
            .map_err(|e| anyhow!("{e}"))?;
            // Grid files of the terrain are relative to the scenario file.
            let mut config = config;
            config.base_dir = Some(
                path.parent()
                    .filter(|d| !d.as_os_str().is_empty())
                    .map_or_else(|| PathBuf::from("."), Path::to_path_buf),
            );
            Ok(Loaded {
                source,
                config,
                text: Some(text),
            })
        }
    }
}

fn is_json(path: &Path) -> bool {
    path.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("json"))
}

/// Command-line values that replace the scenario's.
#[derive(Clone, Debug, Default)]
pub struct Overrides {
    /// Surface preset.
    pub surface: Option<String>,
    /// A terrain file (TOML `[[terrain]]` tables or JSON), replacing the scenario's terrain.
    pub terrain: Option<PathBuf>,
    /// End time [s].
    pub t_end: Option<f64>,
    /// RK45 relative tolerance.
    pub rtol: Option<f64>,
    /// RK45 absolute tolerance.
    pub atol: Option<f64>,
    /// Output period [s].
    pub dt_out: Option<f64>,
    /// RK4 step [s].
    pub dt: Option<f64>,
    /// Method.
    pub method: Option<Method>,
    /// Step budget.
    pub max_steps: Option<u64>,
}

impl Overrides {
    /// Applies the overrides to `config`; fails if the terrain file cannot be read.
    pub fn apply(&self, config: &mut ScenarioConfig) -> Result<()> {
        if let Some(s) = &self.surface {
            config.surface = SurfaceConfig::Preset(s.clone());
        }
        if let Some(path) = &self.terrain {
            let (terrain, dir) = naxle_core::terrain::read_terrain_file(path)
                .map_err(|e| anyhow!("--terrain: {e}"))?;
            config.terrain = terrain;
            config.base_dir = Some(dir);
        }
        if let Some(t) = self.t_end {
            config.t_end = t;
        }
        let solver = &mut config.solver;
        if let Some(x) = self.rtol {
            solver.rtol = x;
        }
        if let Some(x) = self.atol {
            solver.atol = x;
        }
        if let Some(x) = self.dt_out {
            solver.dt_out = x;
        }
        if let Some(x) = self.dt {
            solver.dt = x;
        }
        if let Some(m) = self.method {
            solver.method = m;
        }
        if let Some(n) = self.max_steps {
            solver.max_steps = n;
        }
        Ok(())
    }
}

impl Loaded {
    /// Validates everything (robot, surface, torque, solver, initial state).
    pub fn build(&self) -> Result<Scenario> {
        let scenario = self
            .config
            .build()
            .map_err(|e| anyhow!("{}: {e}", self.source.label()))?;
        validate_solver(&self.config).map_err(|e| anyhow!("{}: {e}", self.source.label()))?;
        Ok(scenario)
    }
}

/// The solver rules `naxle_core::run` checks only when it starts; checked here so that invalid
/// input fails before the output file exists.
fn validate_solver(config: &ScenarioConfig) -> Result<()> {
    let s = &config.solver;
    let positive = |name: &str, v: f64| {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(anyhow!(
                "invalid parameter `solver.{name}` = {v}: must be finite and > 0"
            ))
        }
    };
    positive("rtol", s.rtol)?;
    positive("dt", s.dt)?;
    positive("dt_out", s.dt_out)?;
    if !(s.atol.is_finite() && s.atol >= 0.0) {
        return Err(anyhow!(
            "invalid parameter `solver.atol` = {}: must be finite and >= 0",
            s.atol
        ));
    }
    if s.max_steps == 0 {
        return Err(anyhow!(
            "invalid parameter `solver.max_steps` = 0: must be >= 1"
        ));
    }
    if let Some(h) = s.h_max {
        if h.is_nan() || h <= 0.0 {
            return Err(anyhow!(
                "invalid parameter `solver.h_max` = {h}: must be > 0"
            ));
        }
    }
    Ok(())
}

/// Parses `--method`.
pub fn parse_method(s: &str) -> std::result::Result<Method, String> {
    match s {
        "rk45" => Ok(Method::Rk45),
        "rk4" => Ok(Method::Rk4),
        _ => Err(format!("unknown method `{s}`; expected one of: rk45, rk4")),
    }
}

/// Parses a finite positive number.
pub fn positive_f64(s: &str) -> std::result::Result<f64, String> {
    match s.parse::<f64>() {
        Ok(x) if x.is_finite() && x > 0.0 => Ok(x),
        Ok(x) => Err(format!("{x} is not a finite number > 0")),
        Err(e) => Err(format!("`{s}` is not a number: {e}")),
    }
}

/// Parses a finite non-negative number.
pub fn non_negative_f64(s: &str) -> std::result::Result<f64, String> {
    match s.parse::<f64>() {
        Ok(x) if x.is_finite() && x >= 0.0 => Ok(x),
        Ok(x) => Err(format!("{x} is not a finite number >= 0")),
        Err(e) => Err(format!("`{s}` is not a number: {e}")),
    }
}
