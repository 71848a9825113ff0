//! Every validation rule of robots, surfaces and inputs is rejected with a message that names the
//! field, the value and the rule; configurations round-trip through TOML and JSON.

use naxle_core::config::{ParticleConfig, PerWheel, SURFACE_PRESETS};
use naxle_core::{
    energy, forward_dynamics, power, velocity, wheel_state, Data, Model, NaxleError, RobotConfig,
    Surface, SurfaceConfig, SuspensionKind, TractionModel,
};

fn paper() -> RobotConfig {
    RobotConfig::preset("paper").unwrap()
}

/// Asserts that `cfg` is rejected with `InvalidParameter { name, value, reason ⊇ rule }` and that
/// the message shows all three.
fn assert_invalid(cfg: &RobotConfig, name: &str, value: &str, rule: &str) {
    let err = Model::new(cfg).expect_err(&format!("{name} = {value} should be rejected"));
    check_invalid(&err, name, value, rule);
}

fn check_invalid(err: &NaxleError, name: &str, value: &str, rule: &str) {
    match err {
        NaxleError::InvalidParameter {
            name: n,
            value: v,
            reason,
        } => {
            assert_eq!(n, name, "field name in {err:?}");
            assert_eq!(v, value, "value in {err:?}");
            assert!(reason.contains(rule), "rule `{rule}` not in {err:?}");
        }
        other => panic!("expected InvalidParameter for {name}, got {other:?}"),
    }
    let msg = err.to_string();
    for part in [name, value, rule] {
        assert!(msg.contains(part), "message `{msg}` lacks `{part}`");
    }
}

const POSITIVE: &str = "must be finite and > 0";
const NON_NEGATIVE: &str = "must be finite and >= 0";

fn check_positive(name: &str, set: fn(&mut RobotConfig, f64)) {
    // The paper robot is valid; each bad value is rejected with the field's name.
    let mut cfg = paper();
    Model::new(&cfg).unwrap();
    for (bad, text) in [
        (0.0, "0"),
        (-1.5, "-1.5"),
        (f64::NAN, "NaN"),
        (f64::INFINITY, "inf"),
        (f64::NEG_INFINITY, "-inf"),
    ] {
        set(&mut cfg, bad);
        assert_invalid(&cfg, name, text, POSITIVE);
    }
    // A small positive value is accepted again.
    set(&mut cfg, 1e-3);
    let ok = Model::new(&cfg);
    assert!(
        !matches!(&ok, Err(NaxleError::InvalidParameter { name: n, .. }) if n == name),
        "{name} = 1e-3 should pass its own rule: {ok:?}"
    );
}

macro_rules! positive_rule {
    ($test:ident, $name:literal, $set:expr) => {
        #[test]
        fn $test() {
            check_positive($name, $set);
        }
    };
}

positive_rule!(body_mass_must_be_positive, "body.mass", |c, v| c
    .body
    .mass =
    v);
positive_rule!(
    body_inertia_0_must_be_positive,
    "body.inertia[0]",
    |c, v| c.body.inertia[0] = v
);
positive_rule!(
    body_inertia_1_must_be_positive,
    "body.inertia[1]",
    |c, v| c.body.inertia[1] = v
);
positive_rule!(
    body_inertia_2_must_be_positive,
    "body.inertia[2]",
    |c, v| c.body.inertia[2] = v
);
positive_rule!(wheel_mass_must_be_positive, "wheel.mass", |c, v| c
    .wheel
    .mass =
    v);
positive_rule!(
    wheel_inertia_spin_must_be_positive,
    "wheel.inertia_spin",
    |c, v| c.wheel.inertia_spin = v
);
positive_rule!(motor_inertia_must_be_positive, "motor.inertia", |c, v| c
    .motor
    .inertia =
    v);
positive_rule!(
    motor_stiffness_must_be_positive,
    "motor.stiffness",
    |c, v| c.motor.stiffness = v
);
positive_rule!(half_width_must_be_positive, "half_width", |c, v| c
    .half_width =
    v);
positive_rule!(wheel_radius_must_be_positive, "wheel_radius", |c, v| c
    .wheel_radius =
    v);

#[test]
fn negative_motor_damping_rejected() {
    let mut cfg = paper();
    cfg.motor.damping = -0.25;
    assert_invalid(&cfg, "motor.damping", "-0.25", NON_NEGATIVE);
    cfg.motor.damping = 0.0;
    Model::new(&cfg).unwrap();
}

#[test]
fn negative_upper_damping_rejected_scalar_and_list() {
    let mut cfg = paper();
    cfg.upper.as_mut().unwrap().damping = PerWheel::Scalar(-5.0);
    assert_invalid(&cfg, "upper.damping", "-5", NON_NEGATIVE);
    cfg.upper.as_mut().unwrap().damping = PerWheel::List(vec![1.0, 2.0, -3.0, 4.0]);
    assert_invalid(&cfg, "upper.damping[2]", "-3", NON_NEGATIVE);
    cfg.upper.as_mut().unwrap().damping = PerWheel::List(vec![1.0, 2.0, 0.0, 4.0]);
    Model::new(&cfg).unwrap();
}

#[test]
fn negative_backlash_rejected() {
    let mut cfg = paper();
    cfg.motor.backlash = -0.01;
    assert_invalid(&cfg, "motor.backlash", "-0.01", NON_NEGATIVE);
}

#[test]
fn nan_values_rejected() {
    let mut cfg = paper();
    cfg.mount_z = f64::NAN;
    assert_invalid(&cfg, "mount_z", "NaN", "must be finite");
    let mut cfg = paper();
    cfg.axles[1] = f64::NAN;
    assert_invalid(&cfg, "axles[1]", "NaN", "must be finite");
    let mut cfg = paper();
    cfg.gravity = f64::NAN;
    assert_invalid(&cfg, "gravity", "NaN", NON_NEGATIVE);
    let mut cfg = paper();
    cfg.lower.as_mut().unwrap().stiffness = PerWheel::List(vec![185.0, 185.0, 185.0, f64::NAN]);
    assert_invalid(&cfg, "lower.stiffness[3]", "NaN", POSITIVE);
    let mut cfg = paper();
    cfg.wheel.inertia_yaw = f64::NAN;
    assert_invalid(&cfg, "wheel.inertia_yaw", "NaN", NON_NEGATIVE);
}

#[test]
fn per_wheel_list_of_wrong_length_names_w() {
    let mut cfg = paper();
    cfg.particle = Some(ParticleConfig {
        mass: PerWheel::List(vec![0.04; 3]),
    });
    assert_invalid(&cfg, "particle.mass", "a list of 3 values", "W = 2n = 4");
    let mut cfg = RobotConfig::preset("six_wheel").unwrap();
    cfg.upper.as_mut().unwrap().stiffness = PerWheel::List(vec![270.0; 4]);
    assert_invalid(&cfg, "upper.stiffness", "a list of 4 values", "W = 2n = 6");
}

#[test]
fn installed_and_free_length_together_rejected() {
    let mut cfg = paper();
    cfg.upper.as_mut().unwrap().free_length = Some(PerWheel::Scalar(0.1));
    assert_invalid(
        &cfg,
        "upper.installed_length",
        "given together with free_length",
        "give exactly one of installed_length and free_length",
    );
}

#[test]
fn neither_installed_nor_free_length_rejected() {
    let mut cfg = paper();
    cfg.lower.as_mut().unwrap().installed_length = None;
    assert_invalid(
        &cfg,
        "lower.installed_length",
        "(missing)",
        "give exactly one of installed_length and free_length",
    );
}

#[test]
fn two_stage_needs_particle_upper_and_lower() {
    let mut cfg = paper();
    cfg.particle = None;
    assert_invalid(
        &cfg,
        "particle",
        "(missing)",
        "a two_stage suspension needs [particle]",
    );
    let mut cfg = paper();
    cfg.upper = None;
    assert_invalid(
        &cfg,
        "upper",
        "(missing)",
        "a two_stage suspension needs [upper]",
    );
    let mut cfg = paper();
    cfg.lower = None;
    assert_invalid(
        &cfg,
        "lower",
        "(missing)",
        "a two_stage suspension needs [lower]",
    );
    // A rigid robot may omit all three, but not just one stage.
    let mut cfg = RobotConfig::preset("paper_rigid").unwrap();
    cfg.particle = None;
    cfg.upper = None;
    cfg.lower = None;
    let model = Model::new(&cfg).unwrap();
    assert_eq!(model.nv, 3 + 4 * 2);
    let mut cfg = RobotConfig::preset("paper_rigid").unwrap();
    cfg.lower = None;
    assert_invalid(&cfg, "lower", "(missing)", "both stages or neither");
}

#[test]
fn identical_axle_positions_rejected_for_suspended_robot() {
    let mut cfg = paper();
    cfg.axles = vec![0.1, 0.1];
    assert_invalid(
        &cfg,
        "axles",
        "[0.1, 0.1]",
        "two or more distinct axle positions",
    );
    // Also a single axle with springs, even for the rigid variant (the springs define its
    // geometry through a pitch balance).
    let mut cfg = RobotConfig::preset("paper_rigid").unwrap();
    cfg.axles = vec![0.0];
    assert_invalid(
        &cfg,
        "axles",
        "[0.0]",
        "two or more distinct axle positions",
    );
    // A rigid robot without springs works on one axle.
    cfg.particle = None;
    cfg.upper = None;
    cfg.lower = None;
    let model = Model::new(&cfg).unwrap();
    assert_eq!((model.n_wheels, model.nq, model.nv), (2, 16, 7));
}

#[test]
fn empty_axles_rejected() {
    let mut cfg = paper();
    cfg.axles = vec![];
    assert_invalid(&cfg, "axles", "[]", "give at least one axle position");
}

// ------------------------------------------------------------------------------------------
// Parsing.

fn parse_message(err: NaxleError, source: &str) -> String {
    let msg = err.to_string();
    match err {
        NaxleError::Parse {
            source_name,
            message,
        } => {
            assert_eq!(source_name, source);
            assert!(msg.contains(&message));
            message
        }
        other => panic!("expected Parse, got {other:?}"),
    }
}

#[test]
fn unknown_key_in_toml_rejected() {
    let text = toml::to_string(&paper()).unwrap();
    RobotConfig::from_toml_str(&text).unwrap();
    let bad = text.replace("[body]\nmass = 10.0", "[body]\nmas = 10.0");
    assert_ne!(
        bad, text,
        "the TOML text should have a [body] table with mass"
    );
    let msg = parse_message(RobotConfig::from_toml_str(&bad).unwrap_err(), "TOML");
    assert!(msg.contains("unknown field `mas`"), "{msg}");
    assert!(msg.contains("line"), "{msg}");
    // An unknown top-level key too.
    let bad = format!("colour = \"red\"\n{text}");
    let msg = parse_message(RobotConfig::from_toml_str(&bad).unwrap_err(), "TOML");
    assert!(msg.contains("unknown field `colour`"), "{msg}");
}

#[test]
fn unknown_key_in_json_rejected() {
    let mut value = paper().to_json_value();
    let body = value["body"].as_object_mut().unwrap();
    let mass = body.remove("mass").unwrap();
    body.insert("mas".into(), mass);
    let msg = parse_message(
        RobotConfig::from_json_str(&value.to_string()).unwrap_err(),
        "JSON",
    );
    assert!(msg.contains("unknown field `mas`"), "{msg}");
    let msg = parse_message(
        RobotConfig::from_json_value(value).unwrap_err(),
        "robot configuration",
    );
    assert!(msg.contains("unknown field `mas`"), "{msg}");
}

#[test]
fn toml_syntax_error_has_a_line_number() {
    let text = toml::to_string(&paper()).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let k = lines
        .iter()
        .position(|l| l.starts_with("half_width"))
        .unwrap();
    let mut broken: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
    broken[k] = "half_width = = 0.145".into();
    let msg = parse_message(
        RobotConfig::from_toml_str(&broken.join("\n")).unwrap_err(),
        "TOML",
    );
    assert!(
        msg.contains(&format!("line {}", k + 1)),
        "no `line {}` in {msg}",
        k + 1
    );
}

#[test]
fn toml_and_json_round_trip() {
    let mut lists = paper();
    lists.particle = Some(ParticleConfig {
        mass: PerWheel::List(vec![0.04, 0.05, 0.06, 0.07]),
    });
    lists.upper.as_mut().unwrap().stiffness = PerWheel::List(vec![180.0, 181.5, 182.25, 183.125]);
    lists.lower.as_mut().unwrap().installed_length = None;
    lists.lower.as_mut().unwrap().free_length =
        Some(PerWheel::List(vec![0.17, 0.171, 0.172, 0.173]));
    lists.motor.backlash = 0.01;
    lists.mount_z = -0.0125;
    let mut configs: Vec<RobotConfig> = ["paper", "paper_rigid", "six_wheel"]
        .iter()
        .map(|n| RobotConfig::preset(n).unwrap())
        .collect();
    configs.push(lists);
    for cfg in configs {
        let t = toml::to_string(&cfg).unwrap();
        assert_eq!(
            RobotConfig::from_toml_str(&t).unwrap(),
            cfg,
            "TOML round trip of\n{t}"
        );
        let j = serde_json::to_string(&cfg).unwrap();
        assert_eq!(
            RobotConfig::from_json_str(&j).unwrap(),
            cfg,
            "JSON round trip of {j}"
        );
        assert_eq!(
            RobotConfig::from_json_value(cfg.to_json_value()).unwrap(),
            cfg
        );
        // And the rebuilt model is the same model.
        assert_eq!(
            Model::new(&RobotConfig::from_toml_str(&t).unwrap()).unwrap(),
            Model::new(&cfg).unwrap()
        );
    }
    let rigid = RobotConfig::from_toml_str(
        &toml::to_string(&RobotConfig::preset("paper_rigid").unwrap()).unwrap(),
    )
    .unwrap();
    assert_eq!(rigid.suspension, SuspensionKind::Rigid);
    // Surfaces too.
    for sc in [
        SurfaceConfig::Preset("ice".into()),
        SurfaceConfig::from_json_value(
            serde_json::json!({"model": "dugoff", "mu": 0.7, "Cx": 100.0, "Cy": 90.0}),
        )
        .unwrap(),
    ] {
        assert_eq!(
            SurfaceConfig::from_json_value(sc.to_json_value()).unwrap(),
            sc
        );
    }
}

// ------------------------------------------------------------------------------------------
// Surfaces.

fn surface(value: serde_json::Value) -> naxle_core::Result<Surface> {
    Surface::new(&SurfaceConfig::from_json_value(value).unwrap())
}

#[test]
fn unknown_surface_preset_lists_the_presets() {
    for err in [
        Surface::preset("gravel").unwrap_err(),
        surface(serde_json::json!({"preset": "gravel"})).unwrap_err(),
    ] {
        match &err {
            NaxleError::UnknownName { kind, name, .. } => {
                assert_eq!(kind, "surface preset");
                assert_eq!(name, "gravel");
            }
            other => panic!("expected UnknownName, got {other:?}"),
        }
        let msg = err.to_string();
        assert!(msg.contains("`gravel`"), "{msg}");
        for (preset, _) in SURFACE_PRESETS {
            assert!(msg.contains(preset), "{msg} lacks {preset}");
        }
    }
    for (preset, _) in SURFACE_PRESETS {
        Surface::preset(preset).unwrap();
    }
}

#[test]
fn unknown_traction_model_rejected() {
    let err = surface(serde_json::json!({"model": "brush", "Cx": 1.0})).unwrap_err();
    assert!(
        matches!(&err, NaxleError::UnknownName { kind, name, .. } if kind == "traction model" && name == "brush"),
        "{err:?}"
    );
    let msg = err.to_string();
    for m in ["brush", "table", "magic_formula", "dugoff", "linear"] {
        assert!(msg.contains(m), "{msg} lacks {m}");
    }
    let err = surface(serde_json::json!({"Cx": 1.0, "Cy": 1.0})).unwrap_err();
    check_invalid(&err, "surface.model", "(missing)", "give `model`");
}

#[test]
fn parameter_of_another_model_rejected() {
    let err = surface(serde_json::json!({"model": "linear", "Cx": 100.0, "Cy": 80.0, "B": 10.0}))
        .unwrap_err();
    check_invalid(&err, "surface.B", "10", "not a parameter of model `linear`");
    let err = surface(serde_json::json!({"model": "magic_formula", "B": 10.0, "C": 1.9, "D": 1.0, "E": 0.97, "mu": 0.5})).unwrap_err();
    check_invalid(
        &err,
        "surface.mu",
        "0.5",
        "not a parameter of model `magic_formula`",
    );
    let err = surface(serde_json::json!({"preset": "ice", "B": 4.0})).unwrap_err();
    check_invalid(&err, "surface.B", "4", "not a parameter of model `table`");
}

#[test]
fn unknown_surface_key_or_non_number_rejected_when_read() {
    let err = SurfaceConfig::from_json_value(serde_json::json!({"preset": "ice", "grip": 1.0}))
        .unwrap_err()
        .to_string();
    assert!(err.contains("unknown field `grip` = 1.0"), "{err}");
    for key in [
        "preset",
        "model",
        "lon_peak",
        "B",
        "mu",
        "Cy",
        "rolling_resistance",
        "v_eps",
    ] {
        assert!(err.contains(&format!("`{key}`")), "{err} lacks {key}");
    }
    let err = SurfaceConfig::from_json_value(
        serde_json::json!({"model": "table", "lon_peak": "x", "lat_peak": 1.0}),
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("`lon_peak`: invalid type"), "{err}");
}

#[test]
fn missing_required_parameter_rejected() {
    let err = surface(serde_json::json!({"model": "dugoff", "mu": 0.8, "Cx": 100.0})).unwrap_err();
    check_invalid(
        &err,
        "surface.Cy",
        "(missing)",
        "required by model `dugoff`",
    );
    let err = surface(serde_json::json!({"model": "table", "lat_peak": 4.0})).unwrap_err();
    check_invalid(
        &err,
        "surface.lon_peak",
        "(missing)",
        "required by model `table`",
    );
    let err = surface(serde_json::json!({"model": "magic_formula", "B": 10.0, "C": 1.9, "D": 1.0}))
        .unwrap_err();
    check_invalid(
        &err,
        "surface.E",
        "(missing)",
        "required by model `magic_formula`",
    );
}

#[test]
fn non_positive_v_eps_rejected() {
    for (v, text) in [(0.0, "0"), (-0.1, "-0.1")] {
        let err = surface(serde_json::json!({"model": "linear", "Cx": 1.0, "Cy": 1.0, "v_eps": v}))
            .unwrap_err();
        check_invalid(&err, "surface.v_eps", text, "must be finite and > 0");
    }
    let s = surface(serde_json::json!({"model": "linear", "Cx": 1.0, "Cy": 1.0, "v_eps": 0.05}))
        .unwrap();
    assert_eq!(s.v_eps, 0.05);
}

#[test]
fn negative_rolling_resistance_rejected() {
    let err = surface(serde_json::json!({"preset": "loose_gravel", "rolling_resistance": -0.01}))
        .unwrap_err();
    check_invalid(
        &err,
        "surface.rolling_resistance",
        "-0.01",
        "must be finite and >= 0",
    );
}

#[test]
fn preset_with_override_changes_only_that_parameter() {
    let from_toml: SurfaceConfig = toml::from_str("preset = \"ice\"\nlon_peak = 5").unwrap();
    let from_json =
        SurfaceConfig::from_json_value(serde_json::json!({"preset": "ice", "lon_peak": 5}))
            .unwrap();
    let ice = Surface::preset("ice").unwrap();
    for sc in [from_toml, from_json] {
        let s = Surface::new(&sc).unwrap();
        assert_eq!(s.rolling_resistance, ice.rolling_resistance);
        assert_eq!(s.v_eps, ice.v_eps);
        match (s.model(), ice.model()) {
            (TractionModel::Table(p), TractionModel::Table(p0)) => {
                assert_eq!(p.lon_peak, 5.0);
                assert_ne!(p0.lon_peak, 5.0);
                let rest = |p: &naxle_core::TableParams| {
                    (
                        p.lon_peak_slip,
                        p.lat_peak,
                        p.lat_peak_angle_deg,
                        p.reference_load,
                    )
                };
                assert_eq!(rest(p), rest(p0));
            }
            other => panic!("expected table models, got {other:?}"),
        }
    }
    // A preset with another model is refused.
    let err = surface(serde_json::json!({"preset": "ice", "model": "linear"})).unwrap_err();
    check_invalid(
        &err,
        "surface.model",
        "linear",
        "preset `ice` uses model `table`",
    );
}

// ------------------------------------------------------------------------------------------
// Inputs of the dynamics.

#[test]
fn wrong_sizes_rejected_with_expected_and_found() {
    let model = Model::preset("paper").unwrap();
    let s = naxle_core::World::from(Surface::preset("loose_gravel").unwrap());
    let mut data = Data::new(&model);
    let (nq, nv, w) = (model.nq, model.nv, model.n_wheels);
    let q = naxle_core::equilibrium(&model, &naxle_core::Terrain::flat(), 0.0, 0.0, 0.0).unwrap();
    let v = vec![0.0; nv];
    let tau = vec![0.0; w];
    let check = |err: NaxleError, what: &str, expected: usize, found: usize| {
        assert_eq!(
            err,
            NaxleError::DimensionMismatch {
                what: what.into(),
                expected,
                found
            }
        );
        let msg = err.to_string();
        assert!(
            msg.contains(&format!("`{what}`"))
                && msg.contains(&format!("expected {expected}, got {found}")),
            "{msg}"
        );
    };
    check(
        forward_dynamics(&model, &mut data, &q[1..], &v, &tau, &s).unwrap_err(),
        "q",
        nq,
        nq - 1,
    );
    check(
        forward_dynamics(
            &model,
            &mut data,
            &q,
            &[v.clone(), vec![0.0]].concat(),
            &tau,
            &s,
        )
        .unwrap_err(),
        "v",
        nv,
        nv + 1,
    );
    check(
        forward_dynamics(&model, &mut data, &q, &v, &tau[..3], &s).unwrap_err(),
        "tau",
        w,
        3,
    );
    check(
        velocity(&model, &mut data, &q, &v[1..]).unwrap_err(),
        "v",
        nv,
        nv - 1,
    );
    check(
        wheel_state(&model, &mut data, &q[..5], &v, &s).unwrap_err(),
        "q",
        nq,
        5,
    );
    check(
        energy(&model, &mut data, &[], &v, &s.terrain).unwrap_err(),
        "q",
        nq,
        0,
    );
    check(
        power(&model, &mut data, &q, &v, &[1.0], &s).unwrap_err(),
        "tau",
        w,
        1,
    );
    // A workspace made for another model.
    let other = Model::preset("six_wheel").unwrap();
    let err = forward_dynamics(
        &other,
        &mut data,
        &vec![0.0; other.nq],
        &vec![0.0; other.nv],
        &[0.0; 6],
        &s,
    )
    .unwrap_err();
    assert!(
        matches!(err, NaxleError::DimensionMismatch { .. }),
        "{err:?}"
    );
    // The correct sizes work.
    assert_eq!(
        forward_dynamics(&model, &mut data, &q, &v, &tau, &s)
            .unwrap()
            .len(),
        nv
    );
}

#[test]
fn non_finite_inputs_rejected() {
    let model = Model::preset("paper").unwrap();
    let s = naxle_core::World::from(Surface::preset("loose_gravel").unwrap());
    let mut data = Data::new(&model);
    let q = naxle_core::equilibrium(&model, &naxle_core::Terrain::flat(), 0.0, 0.0, 0.0).unwrap();
    let v = vec![0.0; model.nv];
    let tau = vec![0.0; model.n_wheels];
    let mut bad_q = q.clone();
    bad_q[3] = f64::NAN;
    let err = forward_dynamics(&model, &mut data, &bad_q, &v, &tau, &s).unwrap_err();
    match &err {
        NaxleError::NonFiniteInput { what, index, value } => {
            assert_eq!((what.as_str(), *index), ("q", 3));
            assert!(value.is_nan());
        }
        other => panic!("expected NonFiniteInput, got {other:?}"),
    }
    assert!(err.to_string().contains("`q` at index 3: NaN"), "{err}");
    let mut bad_v = v.clone();
    bad_v[7] = f64::INFINITY;
    let err = forward_dynamics(&model, &mut data, &q, &bad_v, &tau, &s).unwrap_err();
    assert_eq!(
        err,
        NaxleError::NonFiniteInput {
            what: "v".into(),
            index: 7,
            value: f64::INFINITY
        }
    );
    assert!(err.to_string().contains("`v` at index 7: inf"), "{err}");
    let mut bad_tau = tau.clone();
    bad_tau[2] = f64::NEG_INFINITY;
    let err = forward_dynamics(&model, &mut data, &q, &v, &bad_tau, &s).unwrap_err();
    assert_eq!(
        err,
        NaxleError::NonFiniteInput {
            what: "tau".into(),
            index: 2,
            value: f64::NEG_INFINITY
        }
    );
    assert!(err.to_string().contains("`tau` at index 2: -inf"), "{err}");
    let err = naxle_core::equilibrium(&model, &naxle_core::Terrain::flat(), f64::NAN, 0.0, 0.0)
        .unwrap_err();
    assert!(
        matches!(err, NaxleError::NonFiniteInput { index: 0, .. }),
        "{err:?}"
    );
}

fn short_scenario() -> naxle_core::Scenario {
    let mut config = naxle_core::ScenarioConfig::preset("paper-case1").unwrap();
    config.t_end = 0.01;
    config.build().unwrap()
}

#[test]
fn an_output_grid_over_the_sample_limit_is_refused_before_the_run() {
    use naxle_core::simulate;
    use naxle_core::simulate::MAX_SAMPLES;
    let sc = short_scenario();
    let limit = MAX_SAMPLES.to_string();
    // t_end = 1e9 s on the 1 ms grid: 1e12 samples.
    let mut options = sc.options.clone();
    options.t_end = 1e9;
    let err =
        simulate(&sc.model, &sc.world, sc.torque_input(), &options).expect_err("1e12 samples");
    check_invalid(&err, "solver.dt_out", "0.001", "t_end");
    let msg = err.to_string();
    for part in ["1000000000", "1000000000002", &limit] {
        assert!(msg.contains(part), "`{part}` not in `{msg}`");
    }
    // The smallest subnormal output period: t_end / dt_out overflows.
    let mut options = sc.options.clone();
    options.solver.dt_out = 5e-324;
    let err = simulate(&sc.model, &sc.world, sc.torque_input(), &options)
        .expect_err("infinitely many samples");
    check_invalid(&err, "solver.dt_out", "5e-324", &limit);
    // One sample over the limit.
    let mut options = sc.options.clone();
    options.solver.dt_out = options.t_end / (MAX_SAMPLES - 1) as f64 * (1.0 - 1e-9);
    let err = simulate(&sc.model, &sc.world, sc.torque_input(), &options)
        .expect_err("just over the limit");
    assert!(err.to_string().contains(&limit), "{err}");
    // A sweep of the same options fails the same way, not by filling memory.
    let mut options = sc.options.clone();
    options.solver.dt_out = 1e-12;
    assert!(naxle_core::run(
        &sc.model,
        &sc.world,
        sc.torque_input(),
        &options,
        &mut naxle_core::Trajectory::with_capacity(&sc.model, 0),
    )
    .is_err());
}

#[test]
fn a_schedule_of_60000_breakpoints_runs_in_log_time_per_lookup() {
    use naxle_core::{simulate, TorqueInput, TorqueSchedule};
    let sc = short_scenario();
    let w = sc.model.n_wheels;
    let n = 60_000;
    // Breakpoints every 1 µs over [0, 0.06): the 0.05 s run crosses 50 000 of them.
    let segments = (0..n)
        .map(|i| (i as f64 * 1e-6, vec![if i % 2 == 0 { 1.0 } else { 0.5 }; w]))
        .collect();
    let schedule = TorqueSchedule::new(segments, w).unwrap();
    let mut options = sc.options.clone();
    options.t_end = 0.05;
    options.solver.dt_out = 0.01;
    let start = std::time::Instant::now();
    let out = simulate(
        &sc.model,
        &sc.world,
        TorqueInput::Schedule(&schedule),
        &options,
    )
    .unwrap();
    eprintln!(
        "60 000-breakpoint schedule, 0.05 s: {:.3} s wall",
        start.elapsed().as_secs_f64()
    );
    assert!(out.summary.error.is_none(), "{:?}", out.summary.error);
    assert_eq!(out.trajectory.len(), 6);
}
