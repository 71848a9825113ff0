//! Loading a scenario from a file or a preset, with the command-line overrides.

use std::path::PathBuf;

use anyhow::{anyhow, Context, Result};
use naxle_core::{Method, Scenario, ScenarioConfig, SolverSettings, SurfaceConfig};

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
            let text = naxle_core::config::read_config_text(path)
                .with_context(|| format!("cannot read scenario file {}", path.display()))?;
            let config = ScenarioConfig::from_file_text(path, &text).map_err(|e| anyhow!("{e}"))?;
            Ok(Loaded {
                source,
                config,
                text: Some(text),
            })
        }
    }
}

/// The solver flags of `naxle run`, one per option of [`naxle_core::SOLVER_OPTIONS`] (a test
/// checks that none is missing), each replacing the scenario's `[solver]` value. Their help is
/// the option's description in the core; they are checked, with the rest of the scenario, by
/// `SolverSettings::validate` alone.
#[derive(Clone, Debug, Default, clap::Args)]
pub struct SolverFlags {
    #[arg(long, value_name = "NAME", help = option_help("method"))]
    pub method: Option<Method>,
    #[arg(long, help = option_help("rtol"))]
    pub rtol: Option<f64>,
    #[arg(long, help = option_help("atol"))]
    pub atol: Option<f64>,
    #[arg(long, value_name = "SECONDS", help = option_help("h0"))]
    pub h0: Option<f64>,
    #[arg(long, value_name = "SECONDS", help = option_help("h_max"))]
    pub h_max: Option<f64>,
    #[arg(long, value_name = "SECONDS", help = option_help("dt"))]
    pub dt: Option<f64>,
    #[arg(long, value_name = "N", help = option_help("max_steps"))]
    pub max_steps: Option<u64>,
    #[arg(long, value_name = "SECONDS", help = option_help("dt_out"))]
    pub dt_out: Option<f64>,
}

/// The help of the flag of solver option `name`: its description and default from the core.
fn option_help(name: &str) -> String {
    let Some(o) = naxle_core::SOLVER_OPTIONS.iter().find(|o| o.name == name) else {
        return String::new();
    };
    let default = match o.default_value() {
        serde_json::Value::Null => o.unset.to_owned(),
        serde_json::Value::String(s) => s,
        v => v.to_string(),
    };
    let unit = if o.unit.is_empty() {
        String::new()
    } else {
        format!(" [{}]", o.unit)
    };
    format!(
        "{}{unit}. Replaces the scenario's value (default: {default})",
        o.doc
    )
}

impl SolverFlags {
    /// Sets the options given on the command line.
    pub fn apply(&self, s: &mut SolverSettings) {
        let SolverFlags {
            method,
            rtol,
            atol,
            h0,
            h_max,
            dt,
            max_steps,
            dt_out,
        } = self;
        if let Some(m) = method {
            s.method = *m;
        }
        if let Some(x) = rtol {
            s.rtol = *x;
        }
        if let Some(x) = atol {
            s.atol = *x;
        }
        if h0.is_some() {
            s.h0 = *h0;
        }
        if h_max.is_some() {
            s.h_max = *h_max;
        }
        if let Some(x) = dt {
            s.dt = *x;
        }
        if let Some(n) = max_steps {
            s.max_steps = *n;
        }
        if let Some(x) = dt_out {
            s.dt_out = *x;
        }
    }
}

/// Command-line values that replace the scenario's.
#[derive(Clone, Debug, Default)]
pub struct Overrides {
    /// Surface preset.
    pub surface: Option<String>,
    /// A terrain file (TOML `[[terrain]]` tables or JSON), replacing the scenario's terrain.
    pub terrain: Option<PathBuf>,
    /// A patches file (TOML `[[surface_patch]]` tables or JSON), replacing the scenario's
    /// surface patches.
    pub patches: Option<PathBuf>,
    /// End time [s].
    pub t_end: Option<f64>,
    /// Solver options.
    pub solver: SolverFlags,
}

impl Overrides {
    /// Applies the overrides to `config`; fails if the terrain or patches file cannot be read.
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
        if let Some(path) = &self.patches {
            config.patches = naxle_core::patches::read_patches_file(path)
                .map_err(|e| anyhow!("--patches: {e}"))?;
        }
        if let Some(t) = self.t_end {
            config.t_end = t;
        }
        self.solver.apply(&mut config.solver);
        Ok(())
    }
}

impl Loaded {
    /// Validates everything (robot, surface, torque, solver, initial state), before any output
    /// file exists.
    pub fn build(&self) -> Result<Scenario> {
        self.config
            .build()
            .map_err(|e| anyhow!("{}: {e}", self.source.label()))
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
