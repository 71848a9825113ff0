//! `naxle presets`: the robot, surface, scenario and torque presets.

use anyhow::Result;
use clap::Args;
use naxle_core::config::{ROBOT_PRESETS, SURFACE_PRESETS};
use naxle_core::simulate::TORQUE_PRESETS;
use naxle_core::SCENARIO_PRESETS;

use crate::Outcome;

/// Arguments of `naxle presets` (none).
#[derive(Debug, Args)]
pub struct PresetsArgs {}

/// `naxle presets`.
pub fn run(_args: PresetsArgs) -> Result<Outcome> {
    crate::output::print(&render_presets(&[
        ("robot presets (robot = \"NAME\")", ROBOT_PRESETS),
        (
            "surface presets (surface = \"NAME\", --surface NAME)",
            SURFACE_PRESETS,
        ),
        (
            "scenario presets (naxle run --preset NAME)",
            SCENARIO_PRESETS,
        ),
        ("torque presets (torque = \"NAME\")", TORQUE_PRESETS),
    ]))?;
    Ok(Outcome::Success)
}

/// Sections of `(name, description)` pairs as aligned text.
pub fn render_presets(sections: &[(&str, &[(&str, &str)])]) -> String {
    let width = sections
        .iter()
        .flat_map(|(_, t)| t.iter().map(|(n, _)| n.chars().count()))
        .max()
        .unwrap_or(0);
    let mut s = String::new();
    for (k, (title, table)) in sections.iter().enumerate() {
        if k > 0 {
            s.push('\n');
        }
        s.push_str(title);
        s.push_str(":\n");
        for (name, description) in table.iter() {
            s.push_str(&format!("  {name:<width$}  {description}\n"));
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sections_are_aligned() {
        let text = render_presets(&[
            ("robots", &[("a", "first"), ("long_name", "second")]),
            ("surfaces", &[("ice", "slippery")]),
        ]);
        assert_eq!(
            text,
            "robots:\n  a          first\n  long_name  second\n\nsurfaces:\n  ice        slippery\n"
        );
    }
}
