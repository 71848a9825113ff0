//! The TOML examples of `docs/configuration.md` parse and validate, and the defaults and presets
//! that page documents are the ones in the code.
//!
//! Every ```toml block of the page starts with a marker comment naming its type: `# robot`
//! (a robot file: `RobotConfig::from_toml_str` + `Model::new`), `# surface` (the keys of a surface
//! table: `SurfaceTable` + `Surface::new`) or `# scenario` (a scenario file:
//! `ScenarioConfig::from_toml_str` + `build`, then a short run so that the solver settings and
//! the initial state are checked too).

use naxle_core::config::{SurfaceTable, ROBOT_PRESETS, SURFACE_PRESETS};
use naxle_core::{
    simulate, Model, RobotConfig, ScenarioConfig, SolverSettings, Surface, SurfaceConfig,
    TractionModel, SCENARIO_PRESETS,
};

fn read_doc(name: &str) -> String {
    let path = format!("{}/../../docs/{name}", env!("CARGO_MANIFEST_DIR"));
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("cannot read {path}: {e}"))
}

fn configuration() -> String {
    read_doc("configuration.md")
}

/// `(line number of the opening fence, body)` of every ```toml block.
fn toml_blocks(doc: &str) -> Vec<(usize, String)> {
    let mut blocks = Vec::new();
    let mut current: Option<(usize, String)> = None;
    for (k, line) in doc.lines().enumerate() {
        let trimmed = line.trim();
        match current.take() {
            None => {
                if trimmed == "```toml" {
                    current = Some((k + 1, String::new()));
                }
            }
            Some((start, mut body)) => {
                if trimmed == "```" {
                    blocks.push((start, body));
                } else {
                    body.push_str(line);
                    body.push('\n');
                    current = Some((start, body));
                }
            }
        }
    }
    assert!(current.is_none(), "unterminated ```toml block");
    blocks
}

/// The marker word of a block: its first line must be a comment `# <marker>`.
fn marker(body: &str) -> Option<&str> {
    let first = body.lines().find(|l| !l.trim().is_empty())?.trim();
    let rest = first.strip_prefix('#')?;
    rest.split_whitespace().next()
}

fn check_robot(body: &str) -> Result<(), String> {
    let config = RobotConfig::from_toml_str(body).map_err(|e| e.to_string())?;
    Model::new(&config).map_err(|e| e.to_string())?;
    Ok(())
}

fn check_surface(body: &str) -> Result<(), String> {
    let table: SurfaceTable = toml::from_str(body).map_err(|e| e.to_string())?;
    Surface::new(&SurfaceConfig::Table(Box::new(table))).map_err(|e| e.to_string())?;
    Ok(())
}

fn check_scenario(body: &str) -> Result<(), String> {
    let config =
        ScenarioConfig::from_toml_str(body, "configuration.md").map_err(|e| e.to_string())?;
    let scenario = config.build().map_err(|e| e.to_string())?;
    // A few milliseconds of simulated time validate the solver settings and the initial state.
    let mut options = scenario.options.clone();
    options.t_end = options.t_end.min(2e-3);
    let out = simulate(
        &scenario.model,
        &scenario.world,
        scenario.torque_input(),
        &options,
    )
    .map_err(|e| e.to_string())?;
    if let Some(e) = out.summary.error {
        return Err(format!("run failed: {e}"));
    }
    Ok(())
}

#[test]
fn every_toml_block_parses_and_validates() {
    let doc = configuration();
    let blocks = toml_blocks(&doc);
    let mut counts = [0usize; 3];
    let mut failures = Vec::new();
    for (line, body) in &blocks {
        let result = match marker(body) {
            Some("robot") => {
                counts[0] += 1;
                check_robot(body)
            }
            Some("surface") => {
                counts[1] += 1;
                check_surface(body)
            }
            Some("scenario") => {
                counts[2] += 1;
                check_scenario(body)
            }
            other => Err(format!(
                "unknown or missing marker {other:?}: the first line must be \
                 `# robot`, `# surface` or `# scenario`"
            )),
        };
        if let Err(e) = result {
            failures.push(format!("block at line {line}: {e}"));
        }
    }
    assert!(
        failures.is_empty(),
        "docs/configuration.md:\n{}",
        failures.join("\n")
    );
    let total: usize = counts.iter().sum();
    assert!(total >= 3, "only {total} TOML blocks checked");
    assert!(
        counts.iter().all(|&c| c >= 1),
        "want at least one robot, surface and scenario block, got {counts:?}"
    );
}

#[test]
fn the_marker_and_validation_checks_bite() {
    // A block that does not validate is caught, whatever its type.
    assert!(check_robot("axles = []\nhalf_width = 0.1\n").is_err());
    assert!(check_surface("model = \"table\"\nlat_peak = 4.0\n").is_err());
    assert!(check_surface("preset = \"ice\"\nB = 3.0\n").is_err());
    assert!(check_scenario(
        "robot = \"paper\"\nsurface = \"ice\"\ntorque = \"paper\"\nt_end = 0.0\n"
    )
    .is_err());
    assert!(check_scenario(
        "robot = \"paper\"\nsurface = \"ice\"\ntorque = \"paper\"\nt_end = 1.0\n[solver]\nrtol = -1.0\n"
    )
    .is_err());
    assert_eq!(marker("# robot\naxles = [1.0]\n"), Some("robot"));
    assert_eq!(marker("axles = [1.0]\n"), None);
    assert_eq!(marker("# robots\n"), Some("robots"));
}

/// The table row whose first cell is `field` ("| `field` | …"), which must be unique.
fn row<'a>(doc: &'a str, field: &str) -> &'a str {
    let prefix = format!("| `{field}` |");
    unique(doc, field, |l| l.trim_start().starts_with(&prefix))
}

/// The table row that has a cell `field` anywhere ("… | `field` | …"), which must be unique.
fn row_with_cell<'a>(doc: &'a str, field: &str) -> &'a str {
    let cell = format!("| `{field}` |");
    unique(doc, field, |l| l.contains(&cell))
}

fn unique<'a>(doc: &'a str, field: &str, pick: impl Fn(&str) -> bool) -> &'a str {
    let rows: Vec<&str> = doc.lines().filter(|l| pick(l)).collect();
    assert_eq!(
        rows.len(),
        1,
        "want one table row for `{field}`, found {rows:?}"
    );
    rows[0]
}

fn assert_row_has(doc: &str, field: &str, text: &str) {
    let r = row(doc, field);
    assert!(
        r.contains(text),
        "row of `{field}` should contain {text}: {r}"
    );
}

fn assert_param_row_has(doc: &str, field: &str, text: &str) {
    let r = row_with_cell(doc, field);
    assert!(
        r.contains(text),
        "row of `{field}` should contain {text}: {r}"
    );
}

/// The number after the first occurrence of `prefix` in `doc`.
fn doc_number(doc: &str, prefix: &str) -> f64 {
    let at = doc
        .find(prefix)
        .unwrap_or_else(|| panic!("no {prefix:?} in the document"));
    let rest = &doc[at + prefix.len()..];
    let end = rest
        .find(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-' || c == 'e'))
        .unwrap_or(rest.len());
    rest[..end]
        .parse()
        .unwrap_or_else(|e| panic!("{prefix:?} is not followed by a number: {e}"))
}

/// The row of `docs/configuration.md`'s `[solver]` table for each option is the core's
/// description of it (`naxle_core::SOLVER_OPTIONS`), with its default, cell for cell.
#[test]
fn solver_table_is_the_option_list() {
    let doc = configuration();
    let section = &doc[doc.find("## Solver").expect("a Solver section")..];
    let section = &section[..section[3..].find("\n## ").map_or(section.len(), |i| i + 3)];
    let rows: Vec<&str> = section.lines().filter(|l| l.starts_with("| `")).collect();
    assert_eq!(
        rows.len(),
        naxle_core::SOLVER_OPTIONS.len(),
        "one row per option: {rows:#?}"
    );
    for (row, o) in rows.iter().zip(naxle_core::SOLVER_OPTIONS) {
        let default = match o.default_value() {
            serde_json::Value::Null => o.unset.to_owned(),
            serde_json::Value::String(s) => format!("`{s}`"),
            serde_json::Value::Number(n) if n.is_f64() => format!("`{:e}`", n.as_f64().unwrap()),
            v => format!("`{v}`"),
        };
        let unit = if o.unit.is_empty() { "—" } else { o.unit };
        let want = format!(
            "| `{}` | {} | {unit} | {default} | {} |",
            o.name, o.kind, o.doc
        );
        assert_eq!(
            *row, want,
            "the row of `{}` (in the order of the list)",
            o.name
        );
    }
    // An empty [solver] table gives the defaults.
    let empty: SolverSettings = toml::from_str("").unwrap();
    assert_eq!(empty, SolverSettings::default());
}

#[test]
fn robot_defaults_match_the_code() {
    let doc = configuration();
    let minimal = r#"
axles = [0.2, -0.2]
half_width = 0.1
wheel_radius = 0.05
[body]
mass = 5.0
inertia = [0.1, 0.1, 0.1]
[wheel]
mass = 0.3
inertia_spin = 0.001
inertia_yaw = 0.0
[motor]
inertia = 1e-4
stiffness = 500.0
[particle]
mass = 0.02
[upper]
stiffness = 100.0
damping = 10.0
installed_length = 0.03
[lower]
stiffness = 100.0
damping = 10.0
free_length = 0.2
"#;
    let c = RobotConfig::from_toml_str(minimal).unwrap();
    Model::new(&c).unwrap();
    assert_row_has(&doc, "mount_z", &format!("`{}`", c.mount_z));
    assert_row_has(&doc, "gravity", &format!("`{}`", c.gravity));
    assert_eq!(c.suspension, naxle_core::SuspensionKind::TwoStage);
    assert_row_has(&doc, "suspension", "`two_stage`");
    assert_row_has(&doc, "motor.damping", &format!("`{}`", c.motor.damping));
    assert_row_has(&doc, "motor.backlash", &format!("`{}`", c.motor.backlash));

    // The documented rules: a few that the text states explicitly.
    let with = |from: &str, to: &str| {
        assert!(minimal.contains(from), "{from}");
        RobotConfig::from_toml_str(&minimal.replace(from, to))
            .map_err(|e| e.to_string())
            .and_then(|c| Model::new(&c).map(|_| ()).map_err(|e| e.to_string()))
    };
    // wheel.inertia_yaw = 0 is allowed (>= 0); motor.stiffness must be > 0.
    assert!(with("stiffness = 500.0", "stiffness = 0.0").is_err());
    // Exactly one of installed_length and free_length.
    assert!(with(
        "free_length = 0.2",
        "free_length = 0.2\ninstalled_length = 0.03"
    )
    .is_err());
    assert!(with("free_length = 0.2", "").is_err());
    // Per-wheel lists need W = 2n values.
    assert!(with("mass = 0.02", "mass = [0.02, 0.02]").is_err());
    assert!(with("mass = 0.02", "mass = [0.02, 0.02, 0.03, 0.03]").is_ok());
    // Two distinct axle positions for a robot with springs.
    assert!(with("axles = [0.2, -0.2]", "axles = [0.2, 0.2]").is_err());
    // gravity >= 0, mount_z finite.
    assert!(with("half_width = 0.1", "half_width = 0.1\ngravity = 0.0").is_ok());
    assert!(with("half_width = 0.1", "half_width = 0.1\ngravity = -1.0").is_err());
    // Unknown keys are rejected.
    assert!(with("half_width = 0.1", "half_width = 0.1\nhalfwidth = 0.1").is_err());
    // A rigid robot may omit particle and both stages, and then have a single axle.
    let rigid = "axles = [0.0]\nhalf_width = 0.1\nwheel_radius = 0.05\nsuspension = \"rigid\"\n\
        [body]\nmass = 5.0\ninertia = [0.1, 0.1, 0.1]\n\
        [wheel]\nmass = 0.3\ninertia_spin = 0.001\ninertia_yaw = 0.0\n\
        [motor]\ninertia = 1e-4\nstiffness = 500.0\n";
    let m = Model::new(&RobotConfig::from_toml_str(rigid).unwrap()).unwrap();
    assert_eq!(m.nv, 3 + 4 * m.n_axles);
}

#[test]
fn surface_defaults_match_the_code() {
    let doc = configuration();
    let table: SurfaceTable =
        toml::from_str("model = \"table\"\nlon_peak = 10.0\nlat_peak = 5.0\n").unwrap();
    let s = Surface::new(&SurfaceConfig::Table(Box::new(table))).unwrap();
    let TractionModel::Table(p) = s.model() else {
        panic!("table model expected");
    };
    assert_param_row_has(&doc, "lon_peak_slip", &format!("`{}`", p.lon_peak_slip));
    assert_param_row_has(
        &doc,
        "lat_peak_angle_deg",
        &format!("`{}`", p.lat_peak_angle_deg),
    );
    assert!(p.reference_load.is_none());
    assert_row_has(
        &doc,
        "rolling_resistance",
        &format!("`{}`", s.rolling_resistance),
    );
    assert_row_has(&doc, "v_eps", &format!("`{}`", s.v_eps));
    // lat_peak_angle_deg must be < 90; a preset's model cannot be changed.
    let bad: SurfaceTable = toml::from_str(
        "model = \"table\"\nlon_peak = 1.0\nlat_peak = 1.0\nlat_peak_angle_deg = 90.0\n",
    )
    .unwrap();
    assert!(Surface::new(&SurfaceConfig::Table(Box::new(bad))).is_err());
    let bad: SurfaceTable =
        toml::from_str("preset = \"ice\"\nmodel = \"dugoff\"\nmu = 0.1\nCx = 1.0\nCy = 1.0\n")
            .unwrap();
    assert!(Surface::new(&SurfaceConfig::Table(Box::new(bad))).is_err());
}

#[test]
fn presets_are_documented() {
    let doc = configuration();
    for (name, _) in ROBOT_PRESETS {
        row(&doc, name);
        Model::preset(name).unwrap();
    }
    for (name, _) in SURFACE_PRESETS {
        let r = row(&doc, name);
        let s = Surface::preset(name).unwrap();
        let cells: Vec<&str> = r.split('|').map(str::trim).collect();
        // | preset | model | parameters | rolling_resistance | v_eps |
        assert_eq!(cells[4], format!("{}", s.rolling_resistance), "{name}: {r}");
        assert_eq!(cells[5], format!("{}", s.v_eps), "{name}: {r}");
        assert_eq!(cells[2], s.model().name(), "{name}: {r}");
        match s.model() {
            TractionModel::Table(p) => {
                for (k, v) in [
                    ("lon_peak", p.lon_peak),
                    ("lon_peak_slip", p.lon_peak_slip),
                    ("lat_peak", p.lat_peak),
                    ("lat_peak_angle_deg", p.lat_peak_angle_deg),
                ] {
                    assert!(cells[3].contains(&format!("`{k} = {v}`")), "{k}: {r}");
                }
            }
            TractionModel::MagicFormula(p) => {
                for (k, v) in [("B", p.b), ("C", p.c), ("D", p.d), ("E", p.e)] {
                    let a = format!("`{k} = {v}`");
                    let b = format!("`{k} = {v:.1}`");
                    assert!(cells[3].contains(&a) || cells[3].contains(&b), "{k}: {r}");
                }
            }
            _ => panic!("{name}: unexpected model"),
        }
    }
    for (name, _) in SCENARIO_PRESETS {
        row(&doc, name);
        ScenarioConfig::preset(name).unwrap().build().unwrap();
    }
}

#[test]
fn model_doc_numbers_match_the_code() {
    let doc = read_doc("model.md");
    let m = Model::preset("paper").unwrap();
    assert_eq!(m.nq, 26);
    assert_eq!(m.nv, 18);
    assert_eq!(Model::preset("paper_rigid").unwrap().nv, 11);
    let w = &m.wheels[0];
    // model.md §9 states these, rounded: `F_u = 24.525 N`, `F_l = 24.917 N`, `L_u = …`, `L_l = …`.
    for (prefix, value, half_ulp) in [
        ("`F_u = ", w.static_upper_force, 0.5e-3),
        (
            "`F_l = ",
            w.static_upper_force + w.particle_mass * m.gravity,
            0.5e-3,
        ),
        ("`L_u = ", w.upper_free_length, 0.5e-4),
        ("`L_l = ", w.lower_free_length, 0.5e-4),
    ] {
        let stated = doc_number(&doc, prefix);
        assert!(
            (stated - value).abs() <= half_ulp + 1e-12,
            "model.md states {prefix}{stated}, the code gives {value}"
        );
    }
    let q = naxle_core::equilibrium(&m, &naxle_core::Terrain::flat(), 0.0, 0.0, 0.0).unwrap();
    assert!((q[2] - 0.10).abs() < 1e-12, "z at rest = {}", q[2]);
    assert!((q[m.q_layout.height] - 0.07).abs() < 1e-12);
}
