//! Surface patches (friction zones) on whole runs and at single states: a patch over the whole
//! path is that surface, the traction blends continuously across a boundary, the energy balance
//! holds across boundaries, split-µ acceleration yaws the robot towards the icy side, and bad
//! patch input is a typed error naming the field.

mod common_robots;
use common_robots::invalid_name;

use naxle_core::sweep::apply_override;
use naxle_core::{
    equilibrium, forward_dynamics, simulate, Data, Model, RegionConfig, ScenarioConfig, Surface,
    SurfacePatches, Terrain, World,
};

fn patches(v: serde_json::Value, base: &Surface) -> SurfacePatches {
    SurfacePatches::from_json_value(&v, base, "patches").unwrap()
}

fn run(config: &ScenarioConfig) -> naxle_core::Trajectory {
    let sc = config.build().unwrap();
    let out = simulate(&sc.model, &sc.world, sc.torque_input(), &sc.options).unwrap();
    assert!(out.summary.error.is_none(), "{:?}", out.summary.error);
    out.trajectory
}

fn max_residual(tr: &naxle_core::Trajectory) -> (f64, f64) {
    let r = tr
        .balance_residual()
        .iter()
        .fold(0.0f64, |m, r| m.max(r.abs()));
    (r, *tr.input_work.last().unwrap())
}

/// A patch covering the whole path gives the trajectory of its surface alone, bit for bit: where
/// a patch has full weight its contact is used as it is.
#[test]
fn a_patch_over_the_whole_path_is_that_surface() {
    let mut ice = ScenarioConfig::preset("paper-case2").unwrap();
    ice.t_end = 1.5;
    let mut covered = ScenarioConfig::preset("paper-case1").unwrap();
    covered.t_end = 1.5;
    let patch: naxle_core::PatchConfig = serde_json::from_value(serde_json::json!({
        "surface": "ice",
        "region": {"kind": "rectangle", "corners": [-50.0, -50.0, 50.0, 50.0]}
    }))
    .unwrap();
    covered.patches = vec![patch];
    let (a, b) = (run(&ice), run(&covered));
    assert_eq!(a.t, b.t);
    assert_eq!(a.q, b.q);
    assert_eq!(a.v, b.v);
    // Every wheel reports patch 0's surface (index 1).
    assert!(b.wheels.surface.iter().all(|&s| s == 1.0));
    assert!(a.wheels.surface.iter().all(|&s| s == 0.0));
    // The same under a grid of one surface and a half-plane, stacked (the top one wins).
    let mut stacked = covered.clone();
    stacked.patches = serde_json::from_value(serde_json::json!([
        {"surface": "dry_asphalt", "region": {"kind": "half_plane", "point": [0.0, 0.0], "normal": [1.0, 0.0]}},
        {"region": {"kind": "grid", "origin": [-20.0, -20.0], "spacing": [4.0, 4.0],
            "surfaces": ["ice"], "index": vec![vec![0; 10]; 10]}}
    ]))
    .unwrap();
    let c = run(&stacked);
    assert_eq!(a.q, c.q);
}

/// The blend weight: later patches win, the weights sum to 1, grids blend between cells and let
/// the surface below show through −1 cells and beyond their edge.
#[test]
fn weights_layer_and_blend() {
    let base = Surface::preset("loose_gravel").unwrap();
    let p = patches(
        serde_json::json!([
            {"surface": "ice", "region": {"kind": "circle", "center": [0.0, 0.0], "radius": 1.0}, "blend": 0.2},
            {"surface": "dry_asphalt", "region": {"kind": "rectangle", "corners": [0.5, -1.0, 3.0, 1.0]}, "blend": 0.0},
            {"region": {"kind": "grid", "origin": [10.0, 0.0], "spacing": [1.0, 1.0],
                "surfaces": ["ice", "wet_asphalt"], "index": [[0, 1, -1]]}, "blend": 0.4}
        ]),
        &base,
    );
    assert_eq!(
        p.surface_labels(),
        ["loose_gravel", "ice", "dry_asphalt", "ice", "wet_asphalt"]
    );
    assert_eq!(p.weights_at(0.0, 0.0), vec![(1, 1.0)]);
    assert_eq!(p.weights_at(5.0, 5.0), vec![(0, 1.0)]);
    // On the circle's boundary (outside the rectangle): half ice, half gravel.
    assert_eq!(p.weights_at(-1.0, 0.0), vec![(1, 0.5), (0, 0.5)]);
    // Inside the rectangle (blend 0): asphalt on top of the circle.
    assert_eq!(p.weights_at(0.6, 0.0), vec![(2, 1.0)]);
    // The grid: cell 0 ice, cell 1 wet asphalt, cell 2 none; blends of 0.4 m at the boundaries.
    assert_eq!(p.weights_at(10.5, 0.5), vec![(3, 1.0)]);
    let w = p.weights_at(11.0, 0.5);
    assert_eq!(w, vec![(4, 0.5), (3, 0.5)]);
    let w = p.weights_at(12.05, 0.5);
    assert!(w.len() == 2 && w[0].0 == 4 && w[1].0 == 0, "{w:?}");
    assert!((w[0].1 + w[1].1 - 1.0).abs() < 1e-15 && w[0].1 < 0.5);
    assert_eq!(p.weights_at(12.5, 0.5), vec![(0, 1.0)]);
    // Below the grid's edge (y < 0): half grid, half gravel at y = 0.
    let w = p.weights_at(10.5, 0.0);
    assert_eq!(w, vec![(3, 0.5), (0, 0.5)]);
    for (x, y) in [(0.3, 0.95), (10.9, 0.9), (-0.7, 0.69), (11.95, 0.02)] {
        let s: f64 = p.weights_at(x, y).iter().map(|(_, w)| w).sum();
        assert!((s - 1.0).abs() < 1e-14, "({x}, {y}): {s}");
    }
}

/// The traction forces are continuous (and C¹) across a blended boundary: sliding the robot
/// across a gravel–ice boundary in 0.5 mm steps, no wheel force jumps; with `blend = 0` they do.
/// At the boundary itself the force is the mean of the two surfaces' forces.
#[test]
fn traction_blends_continuously_across_a_boundary() {
    let model = Model::preset("paper").unwrap();
    let gravel = Surface::preset("loose_gravel").unwrap();
    let ice = Surface::preset("ice").unwrap();
    let world_of = |blend: f64| {
        let p = patches(
            serde_json::json!([{"surface": "ice", "blend": blend,
                "region": {"kind": "half_plane", "point": [0.0, 0.0], "normal": [1.0, 0.0]}}]),
            &gravel,
        );
        World::flat(gravel.clone()).with_patches(p)
    };
    let tau = [0.4; 4];
    // Wheel 0 is on the front axle, at x = 0.24 from G.
    let forces = |world: &World, x: f64| {
        let q = equilibrium(&model, &Terrain::flat(), x - 0.24, 0.0, 0.0).unwrap();
        let mut v = vec![0.0; model.nv];
        v[0] = 0.3;
        for j in 0..4 {
            v[model.v_layout.spin + j] = 12.0;
            v[model.v_layout.motor + j] = 12.0;
        }
        let mut data = Data::new(&model);
        forward_dynamics(&model, &mut data, &q, &v, &tau, world).unwrap();
        (data.wheels.force_x[0], data.wheels.surface[0])
    };
    let blended = world_of(0.05);
    let (fg, _) = forces(&World::flat(gravel.clone()), 0.0);
    let (fi, _) = forces(&World::flat(ice.clone()), 0.0);
    assert!(fg - fi > 10.0, "gravel {fg} N, ice {fi} N");
    let (mid, _) = forces(&blended, 0.0);
    assert!((mid - 0.5 * (fg + fi)).abs() < 1e-9 * fg, "{mid}");
    let mut last = forces(&blended, -0.05).0;
    assert_eq!(last, fg);
    let mut biggest = 0.0f64;
    for k in 1..=200 {
        let x = -0.05 + 0.0005 * k as f64;
        let (f, s) = forces(&blended, x);
        biggest = biggest.max((f - last).abs());
        last = f;
        assert_eq!(s, if x < 0.0 { 0.0 } else { 1.0 }, "x = {x}");
    }
    assert_eq!(last, fi);
    // A C¹ ramp of 0.05 m: the largest step of 0.5 mm is 1.5 (Δx/b) |ΔF| at the middle.
    let bound = 1.5 * 0.01 * (fg - fi) * 1.0001;
    assert!(biggest <= bound, "largest step {biggest} N > {bound} N");
    assert!(biggest > 0.9 * bound, "largest step {biggest} N");
    // blend = 0: one jump of the full difference.
    let switch = world_of(0.0);
    assert_eq!(forces(&switch, -1e-9).0, fg);
    assert_eq!(forces(&switch, 1e-9).0, fi);
}

/// The blended forces are the forces that do the work: the energy balance holds through the
/// boundaries of both presets, blended and with `blend = 0`.
#[test]
fn energy_balance_holds_across_patch_boundaries() {
    for (name, blend) in [
        ("gravel-ice-turn", None),
        ("gravel-ice-turn", Some(0.0)),
        ("split-mu", None),
    ] {
        let mut config = ScenarioConfig::preset(name).unwrap();
        config.solver.rtol = 1e-9;
        config.solver.atol = 1e-12;
        if let Some(b) = blend {
            config.patches[0].blend = b;
        }
        let tr = run(&config);
        let (residual, work) = max_residual(&tr);
        let s = &tr.wheels.surface;
        let crossed = s.contains(&0.0) && s.contains(&1.0);
        eprintln!(
            "{name} blend {blend:?}: max |balance residual| {residual:.2e} J of {work:.3} J input"
        );
        assert!(crossed, "{name}: the wheels must see both surfaces");
        assert!(
            residual < 1e-6 * work.max(1.0),
            "{name}: residual {residual} J"
        );
    }
}

/// Split-µ acceleration: the wheels with grip (right, on asphalt) push harder than those on ice,
/// so the robot yaws to the left, towards the low-friction side. The yaw-moment budget at the
/// end: the traction difference drives, the lateral forces of the gripping wheels resist almost
/// all of it.
#[test]
fn split_mu_yaws_towards_the_icy_side() {
    let config = ScenarioConfig::preset("split-mu").unwrap();
    let sc = config.build().unwrap();
    let tr = run(&config);
    let w = 4;
    let k = tr.len() - 1;
    let q = tr.q_at(k);
    let at = |x: &[f64]| x[k * w..(k + 1) * w].to_vec();
    let (s, fx, fy) = (
        at(&tr.wheels.surface),
        at(&tr.wheels.force_x),
        at(&tr.wheels.force_y),
    );
    // Body-frame lever arms of the contact points.
    let arm = |j: usize| sc.model.wheels[j].contact;
    let driving: f64 = (0..w).map(|j| -arm(j).y * fx[j]).sum();
    let resisting: f64 = (0..w).map(|j| arm(j).x * fy[j]).sum();
    eprintln!(
        "split-mu at t = {} s: x {:.3} m, y {:.4} m, yaw {:.2}°, yaw rate {:.4} rad/s, \
         F_x {fx:.2?} N, F_y {fy:.2?} N, yaw moment of F_x {driving:.3} N·m, of F_y {resisting:.3} N·m",
        tr.t[k],
        q[0],
        q[1],
        q[5].to_degrees(),
        tr.v_at(k)[5],
    );
    // Wheels 1 and 3 (odd) are on the left, on the ice.
    assert_eq!(s, [0.0, 1.0, 0.0, 1.0]);
    assert!(fx[0] > 2.0 * fx[1] && fx[2] > 2.0 * fx[3], "{fx:?}");
    assert!(driving > 1.0, "{driving}");
    assert!(resisting < 0.0 && -resisting < driving, "{resisting}");
    assert!(q[5] > 0.02 && tr.v_at(k)[5] > 0.0, "yaw {} rad", q[5]);
    // Without the patch the robot runs straight.
    let mut uniform = config.clone();
    uniform.patches.clear();
    let tr = run(&uniform);
    assert!(tr.q_at(tr.len() - 1)[5].abs() < 1e-6);
}

#[test]
fn bad_patch_input_is_a_typed_error_naming_the_field() {
    let base = Surface::preset("loose_gravel").unwrap();
    let circle = r#""region": {"kind": "circle", "center": [0, 0], "radius": 1}"#;
    let cases = [
        (format!(r#"[{{"surface": "sand", {circle}}}]"#), "patches[0].surface"),
        (
            format!(r#"[{{"surface": {{"preset": "ice", "v_eps": -1}}, {circle}}}]"#),
            "patches[0].surface.v_eps",
        ),
        (format!(r#"[{{{circle}}}]"#), "patches[0].surface"),
        (
            format!(r#"[{{"surface": "ice", {circle}, "blend": -0.1}}]"#),
            "patches[0].blend",
        ),
        (
            r#"[{"surface": "ice", "region": {"kind": "circle", "center": [0, 0], "radius": 0}}]"#
                .into(),
            "patches[0].region.radius",
        ),
        (
            r#"[{"surface": "ice", "region": {"kind": "polygon", "points": [[0, 0], [1, 1], [2, 2]]}}]"#
                .into(),
            "patches[0].region.points",
        ),
        (
            r#"[{"surface": "ice", "region": {"kind": "polygon", "points": [[0, 0], [1, 0]]}}]"#
                .into(),
            "patches[0].region.points",
        ),
        (
            r#"[{"surface": "ice", "region": {"kind": "polygon", "points": [[0, 0], [1, 1], [1, 0], [0, 1]]}}]"#
                .into(),
            "patches[0].region.points",
        ),
        (
            r#"[{"surface": "ice", "region": {"kind": "polygon", "points": [[0, 0], [1, 0], [1, 0], [0, 1]]}}]"#
                .into(),
            "patches[0].region.points[2]",
        ),
        (
            r#"[{"surface": "ice", "region": {"kind": "rectangle", "corners": [0, 0, 0, 1]}}]"#
                .into(),
            "patches[0].region.corners[2]",
        ),
        (
            r#"[{"surface": "ice", "region": {"kind": "half_plane", "point": [0, 0], "normal": [0, 0]}}]"#
                .into(),
            "patches[0].region.normal",
        ),
        (
            r#"[{"surface": "ice", "region": {"kind": "hexagon"}}]"#.into(),
            "patches[0].region.kind",
        ),
        (
            r#"[{"surface": "ice", "region": {"kind": "circle", "center": [0, 0], "radius": 1, "colour": 2}}]"#
                .into(),
            "patches[0].region",
        ),
        (
            r#"[{"region": {"kind": "grid", "spacing": [1, 1], "surfaces": ["ice"], "index": [[0, 1]]}}]"#
                .into(),
            "patches[0].region.index[0][1]",
        ),
        (
            r#"[{"region": {"kind": "grid", "spacing": [1, 1], "surfaces": ["ice"], "index": [[0, 0], [0]]}}]"#
                .into(),
            "patches[0].region.index[1]",
        ),
        (
            r#"[{"region": {"kind": "grid", "spacing": [1, -1], "surfaces": ["ice"], "index": [[0]]}}]"#
                .into(),
            "patches[0].region.spacing[1]",
        ),
        (
            r#"[{"region": {"kind": "grid", "spacing": [1, 1], "surfaces": [], "index": [[0]]}}]"#
                .into(),
            "patches[0].region.surfaces",
        ),
        (
            r#"[{"region": {"kind": "grid", "spacing": [1, 1], "surfaces": ["mud"], "index": [[0]]}}]"#
                .into(),
            "patches[0].region.surfaces[0]",
        ),
        (
            r#"[{"surface": "ice", "region": {"kind": "grid", "spacing": [1, 1], "surfaces": ["ice"], "index": [[0]]}}]"#
                .into(),
            "patches[0].surface",
        ),
        (
            format!(r#"[{{"surface": "ice", {circle}}}, {{"surface": "ice", {circle}, "blend": "wide"}}]"#),
            "patches[1].blend",
        ),
    ];
    for (text, field) in cases {
        let value: serde_json::Value = serde_json::from_str(&text).unwrap();
        let e = SurfacePatches::from_json_value(&value, &base, "patches").unwrap_err();
        assert_eq!(invalid_name(&e), field, "{text}: {e}");
    }
    // Scenario files name `surface_patch[k]`.
    let mut config = ScenarioConfig::preset("split-mu").unwrap();
    config.patches[0].region = RegionConfig::Circle {
        center: [0.0, f64::NAN],
        radius: 1.0,
    };
    let e = config.build().unwrap_err();
    assert_eq!(invalid_name(&e), "surface_patch[0].region.center[1]", "{e}");
    // Too many patches: refused before anything is built.
    let many = serde_json::Value::Array(vec![serde_json::json!({}); 1025]);
    let e = SurfacePatches::from_json_value(&many, &base, "patches").unwrap_err();
    assert_eq!(invalid_name(&e), "patches");
}

/// Scenario files carry `[[surface_patch]]` tables, and sweeps reach into them by dotted paths.
#[test]
fn scenario_files_and_sweeps_carry_patches() {
    let text = r#"
robot = "paper"
surface = "loose_gravel"
t_end = 0.5
torque = "paper"

[[surface_patch]]
surface = "ice"
region = { kind = "rectangle", corners = [0.2, -1.0, 2.0, 1.0], angle_deg = 10.0 }
blend = 0.1

[[surface_patch]]
region = { kind = "grid", origin = [-1.0, -1.0], spacing = [0.5, 0.5], surfaces = ["dry_asphalt", { preset = "ice", lon_peak = 6.0 }], index = [[0, 1, -1], [1, 0, 0]] }
"#;
    let config = ScenarioConfig::from_toml_str(text, "patches.toml").unwrap();
    assert_eq!(config.patches.len(), 2);
    assert_eq!(config.patches[1].blend, 0.05);
    let sc = config.build().unwrap();
    assert_eq!(sc.world.patches.len(), 2);
    assert_eq!(
        sc.world.patches.surface_labels(),
        ["loose_gravel", "ice", "dry_asphalt", "ice (modified)",]
    );
    // The configuration serializes back to itself.
    let json = serde_json::to_value(&config).unwrap();
    assert_eq!(json["surface_patch"][0]["region"]["kind"], "rectangle");
    let back: ScenarioConfig = serde_json::from_value(json.clone()).unwrap();
    assert_eq!(back.patches, config.patches);
    // Sweep overrides reach into the patches.
    let mut v = json.clone();
    apply_override(&mut v, "surface_patch.0.blend", serde_json::json!(0.3)).unwrap();
    apply_override(
        &mut v,
        "surface_patch.0.surface",
        serde_json::json!("wet_asphalt"),
    )
    .unwrap();
    apply_override(
        &mut v,
        "surface_patch.1.region.spacing",
        serde_json::json!([0.4, 0.4]),
    )
    .unwrap();
    let swept: ScenarioConfig = serde_json::from_value(v).unwrap();
    assert_eq!(swept.patches[0].blend, 0.3);
    assert_eq!(
        swept.build().unwrap().world.patches.surface_labels()[1],
        "wet_asphalt"
    );
    let mut v = json;
    let e = apply_override(
        &mut v,
        "surface_patch.0.region.radius",
        serde_json::json!(1.0),
    )
    .unwrap_err();
    assert!(
        e.to_string().contains("surface_patch.0.region.radius"),
        "{e}"
    );
}
/// The gravel-to-ice transition during a turn: the turn goes on as on gravel until the first
/// wheel reaches the ice, and then the yaw rate collapses while the robot slides on.
#[test]
fn on_the_ice_the_turn_stops() {
    let config = ScenarioConfig::preset("gravel-ice-turn").unwrap();
    let tr = run(&config);
    let mut gravel = config.clone();
    gravel.patches.clear();
    let tr0 = run(&gravel);
    assert_eq!(tr.t, tr0.t);
    let w = 4;
    // The first sample with a wheel on the ice.
    let first = (0..tr.len())
        .find(|&k| tr.wheels.surface[k * w..(k + 1) * w].contains(&1.0))
        .unwrap();
    let k = tr.len() - 1;
    let (yaw, yaw0) = (tr.q_at(k)[5], tr0.q_at(k)[5]);
    eprintln!(
        "gravel-ice-turn: first wheel on ice at t = {} s, yaw there {:.1}°; end yaw {:.1}° (gravel only {:.1}°), end yaw rate {:.3} rad/s (gravel only {:.3})",
        tr.t[first],
        tr.q_at(first)[5].to_degrees(),
        yaw.to_degrees(),
        yaw0.to_degrees(),
        tr.v_at(k)[5],
        tr0.v_at(k)[5]
    );
    // Until the wheels reach the blend (0.05 m before the boundary) the runs agree.
    let before = tr.t.iter().position(|&t| t >= 0.8).unwrap();
    assert_eq!(tr.q_at(before), tr0.q_at(before));
    assert!(tr.t[first] > 0.5 && tr.q_at(first)[5] > 0.3);
    assert!(yaw0 - yaw > 0.5, "yaw {yaw} vs {yaw0}");
    assert!(tr.v_at(k)[5] < 0.5 * tr0.v_at(k)[5]);
}
