//! `naxle check`: validate a scenario and print its resolved configuration.

use std::path::PathBuf;

use anyhow::{anyhow, Result};
use clap::Args;
use naxle_core::{RobotSpec, ScenarioConfig};

use crate::scenario::{self, Source};
use crate::Outcome;

/// Arguments of `naxle check`.
#[derive(Debug, Args)]
pub struct CheckArgs {
    /// Scenario file (TOML, or JSON with a .json extension).
    pub scenario: Option<PathBuf>,
    /// Check a scenario preset instead of a file.
    #[arg(long, value_name = "NAME")]
    pub preset: Option<String>,
}

/// `naxle check`.
pub fn run(args: CheckArgs) -> Result<Outcome> {
    let loaded = scenario::load(Source::new(args.scenario, args.preset)?)?;
    let sc = loaded.build()?;
    let text =
        render_resolved(&loaded.config).map_err(|e| anyhow!("{}: {e}", loaded.source.label()))?;
    let m = &sc.model;
    crate::output::print(&format!(
        "# {}: valid ({} axles, {} wheels, nq = {}, nv = {})\n{text}",
        loaded.source.label(),
        m.n_axles,
        m.n_wheels,
        m.nq,
        m.nv
    ))?;
    Ok(Outcome::Success)
}

/// The configuration with the robot preset expanded, as TOML.
pub fn render_resolved(config: &ScenarioConfig) -> Result<String> {
    let mut resolved = config.clone();
    resolved.robot = RobotSpec::Config(Box::new(config.robot.resolve()?));
    Ok(toml::to_string(&resolved)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resolved_toml_parses_back_to_the_same_scenario() {
        let mut config = ScenarioConfig::preset("paper-case1").unwrap();
        config.robot = RobotSpec::Preset("paper".into());
        let text = render_resolved(&config).unwrap();
        assert!(text.contains("[robot.body]"), "{text}");
        let back = ScenarioConfig::from_toml_str(&text, "resolved").unwrap();
        assert_eq!(
            back.robot.resolve().unwrap(),
            config.robot.resolve().unwrap()
        );
        assert_eq!(back.t_end, config.t_end);
        assert_eq!(back.solver, config.solver);
    }
}
