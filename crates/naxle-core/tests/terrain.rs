//! MODEL.md v2 §13 on whole runs: quasi-static load transfer at the contact points, a grid
//! sampled from a plane drives like the plane, the suspension works on terrain presets, and bad
//! terrain input gets a typed error naming the field.

mod common_robots;
use common_robots::invalid_name;

use naxle_core::config::PerWheel;
use naxle_core::{
    equilibrium, forward_dynamics, simulate, Data, Model, RobotConfig, ScenarioConfig, SimOptions,
    Surface, Terrain, TerrainConfig, TorqueInput, TorqueSchedule, TractionPoint, World,
};

fn stiff() -> RobotConfig {
    let mut c = RobotConfig::preset("paper_stiff").unwrap();
    // Damp the motor joints so that their torsion mode does not modulate the traction.
    c.motor.damping = 0.05;
    c
}

/// Axle loads (rear − front) and the body's forward acceleration at the end of a run of equal
/// torques on dry asphalt.
fn accelerating(cfg: &RobotConfig, tau: f64, t_end: f64) -> (f64, f64, Model) {
    let model = Model::new(cfg).unwrap();
    let world = World::from(Surface::preset("dry_asphalt").unwrap());
    let schedule = TorqueSchedule::new(vec![(0.0, vec![tau; 4])], 4).unwrap();
    let mut options = SimOptions::new(t_end);
    options.solver.rtol = 1e-9;
    options.solver.atol = 1e-12;
    let out = simulate(&model, &world, TorqueInput::Schedule(&schedule), &options).unwrap();
    assert!(out.summary.error.is_none());
    let tr = &out.trajectory;
    let k = tr.len() - 1;
    let mut data = Data::new(&model);
    let vdot = forward_dynamics(&model, &mut data, tr.q_at(k), tr.v_at(k), &[tau; 4], &world)
        .unwrap()
        .to_vec();
    let n = &data.wheels.normal_load;
    // Axle 0 (wheels 0, 1) is the front one (x = +0.24).
    let diff = (n[2] + n[3]) - (n[0] + n[1]);
    (diff, vdot[0], model)
}

/// MODEL.md §13: accelerating at `a`, the rear axle gains and the front axle loses
/// `m_s a d / L`; with the traction at the mounts (`m_z = 0`) no load moves.
#[test]
fn quasi_static_load_transfer_within_two_percent() {
    let cfg = stiff();
    let (diff, a, model) = accelerating(&cfg, 0.25, 1.5);
    let m_s = model.body_mass + model.wheels.iter().map(|w| w.particle_mass).sum::<f64>();
    let d = model.wheels[0].contact_depth;
    let l = 0.48;
    let want = 2.0 * m_s * a * d / l;
    eprintln!(
        "load transfer: a = {a:.4} m/s², rear − front = {diff:.4} N, 2 m_s a d / L = {want:.4} N"
    );
    assert!(a > 1.0, "the robot should accelerate (a = {a})");
    assert!(
        (diff - want).abs() <= 0.02 * want,
        "rear − front = {diff} N, expected {want} N"
    );
    // v1: traction at the mounts, at the height of G: no transfer.
    let mut mount = cfg;
    mount.traction_point = TractionPoint::Mount;
    let (diff, a, _) = accelerating(&mount, 0.25, 1.5);
    assert!(a > 1.0);
    assert!(diff.abs() < 1e-3 * want, "mount: rear − front = {diff} N");
}

/// MODEL.md §13: a grid sampled from a plane gives the plane's dynamics inside the grid.
#[test]
fn grid_sampled_from_a_plane_drives_like_the_plane() {
    let model = Model::new(&stiff()).unwrap();
    let (sx, sy, h0) = (0.06, -0.03, 0.02);
    let plane = Terrain::new(
        &[TerrainConfig::Plane {
            slope: [sx, sy],
            height: h0,
        }],
        None,
    )
    .unwrap();
    let (x0, y0, dx, dy, nx, ny) = (-2.0, -3.0, 0.25, 0.2, 41, 31);
    let heights: Vec<f64> = (0..ny)
        .flat_map(|k| {
            (0..nx).map(move |i| h0 + sx * (x0 + dx * i as f64) + sy * (y0 + dy * k as f64))
        })
        .collect();
    let grid = Terrain::grid([x0, y0], [dx, dy], nx, ny, heights).unwrap();
    let schedule = TorqueSchedule::new(
        vec![(0.0, vec![0.3, 0.5, 0.3, 0.5]), (0.5, vec![0.1; 4])],
        4,
    )
    .unwrap();
    let surface = Surface::preset("dry_asphalt").unwrap();
    let run = |terrain: &Terrain| {
        let world = World::new(surface.clone(), terrain.clone());
        let mut options = SimOptions::new(1.0);
        options.q0 = Some(equilibrium(&model, terrain, 0.0, 0.0, 0.2).unwrap());
        simulate(&model, &world, TorqueInput::Schedule(&schedule), &options).unwrap()
    };
    let a = run(&plane);
    let b = run(&grid);
    assert_eq!(a.trajectory.len(), b.trajectory.len());
    let k = a.trajectory.len() - 1;
    let (qa, qb) = (a.trajectory.q_at(k), b.trajectory.q_at(k));
    assert!(qa[0] > 0.3, "the robot should have moved: x = {}", qa[0]);
    for (i, (u, w)) in qa.iter().zip(qb).enumerate() {
        assert!((u - w).abs() < 1e-8, "q[{i}]: plane {u}, grid {w}");
    }
    // The run climbed the plane: the wheels followed the terrain.
    let f = &a.trajectory.wheels.terrain_height;
    assert!(f[f.len() - 4..].iter().all(|h| (h - h0).abs() > 1e-3));
}

/// Every terrain preset runs, moves the suspension, and keeps the energy balance.
#[test]
fn terrain_presets_move_the_suspension() {
    for name in ["ridge", "grade", "washboard", "uneven-turn"] {
        let mut config = ScenarioConfig::preset(name).unwrap();
        config.t_end = config.t_end.min(2.5);
        let sc = config.build().unwrap();
        assert!(!sc.world.terrain.is_flat(), "{name}");
        let out = simulate(&sc.model, &sc.world, sc.torque_input(), &sc.options).unwrap();
        assert!(
            out.summary.error.is_none(),
            "{name}: {:?}",
            out.summary.error
        );
        let tr = &out.trajectory;
        let (z_min, z_max) = (0..tr.len())
            .map(|k| tr.q_at(k)[2])
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), z| {
                (a.min(z), b.max(z))
            });
        let pitch = (0..tr.len())
            .map(|k| tr.q_at(k)[4].abs())
            .fold(0.0, f64::max);
        let loads = &tr.wheels.normal_load;
        let (n_min, n_max) = loads
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &n| {
                (a.min(n), b.max(n))
            });
        let residual = tr
            .balance_residual()
            .iter()
            .fold(0.0f64, |m, r| m.max(r.abs()));
        eprintln!(
            "{name}: z in [{z_min:.4}, {z_max:.4}] m, max |pitch| {:.3}°, loads in [{n_min:.2}, {n_max:.2}] N, max |balance residual| {residual:.2e} J",
            pitch.to_degrees()
        );
        assert!(z_max - z_min > 2e-3, "{name}: z range {}", z_max - z_min);
        assert!(pitch > 1e-3, "{name}: pitch {pitch}");
        assert!(n_max - n_min > 5.0, "{name}: loads {n_min}..{n_max}");
        assert!(
            residual < 1e-3,
            "{name}: energy balance residual {residual}"
        );
    }
}

#[test]
fn bad_terrain_input_is_a_typed_error_naming_the_field() {
    let cases = [
        (
            r#"[{"kind": "waves", "amplitude": 0.1, "wavelength": -1}]"#,
            "terrain[0].wavelength",
        ),
        (
            r#"[{"kind": "flat"}, {"kind": "ridge", "position": 0, "width": 0, "height": 1}]"#,
            "terrain[1].width",
        ),
        (
            r#"[{"kind": "bump", "center": [0, 0], "radius": 0, "height": 1}]"#,
            "terrain[0].radius",
        ),
        (
            r#"[{"kind": "grid", "spacing": [0, 1], "heights": [[0, 0], [0, 0]]}]"#,
            "terrain[0].spacing[0]",
        ),
        (
            r#"[{"kind": "grid", "spacing": [1, 1], "heights": [[0, 0], [0]]}]"#,
            "terrain[0].heights[1]",
        ),
        (
            r#"[{"kind": "grid", "spacing": [1, 1], "heights": [[0, 0]]}]"#,
            "terrain[0].heights",
        ),
        (
            r#"[{"kind": "grid", "spacing": [1, 1], "file": "/nonexistent.csv"}]"#,
            "terrain[0].file",
        ),
        (
            r#"[{"kind": "grid", "spacing": [1, 1]}]"#,
            "terrain[0].heights",
        ),
        (r#"[{"kind": "plane"}]"#, "terrain[0]"),
        (
            r#"[{"kind": "plane", "slope": [0, 0]}, {"kind": "volcano"}]"#,
            "terrain[1].kind",
        ),
        (
            r#"[{"kind": "plane", "slope": [0, 0], "tilt": 3}]"#,
            "terrain[0]",
        ),
    ];
    for (json, field) in cases {
        let e = Terrain::from_json_value(serde_json::from_str(json).unwrap(), None).unwrap_err();
        assert_eq!(invalid_name(&e), field, "{json}: {e}");
    }
    // NaN heights (not expressible in JSON) through the grid constructor.
    let e = Terrain::grid([0.0, 0.0], [1.0, 1.0], 2, 2, vec![0.0, f64::NAN, 0.0, 0.0]).unwrap_err();
    assert_eq!(invalid_name(&e), "terrain[0].heights[0][1]", "{e}");
    // A rigid robot needs flat ground.
    let mut config = ScenarioConfig::preset("paper-case4").unwrap();
    config.terrain = vec![TerrainConfig::Waves {
        amplitude: 0.01,
        wavelength: 1.0,
        direction_deg: 0.0,
        phase: 0.0,
    }];
    let e = config.build().unwrap_err();
    assert_eq!(invalid_name(&e), "terrain", "{e}");
    let model = Model::preset("paper_rigid").unwrap();
    let terrain = Terrain::from_json_value(
        serde_json::json!([{"kind": "plane", "slope": [0.1, 0.0]}]),
        None,
    )
    .unwrap();
    assert!(equilibrium(&model, &terrain, 0.0, 0.0, 0.0).is_err());
    let mut data = Data::new(&model);
    let q = equilibrium(&model, &Terrain::flat(), 0.0, 0.0, 0.0).unwrap();
    let world = World::new(Surface::preset("ice").unwrap(), terrain);
    let e = forward_dynamics(
        &model,
        &mut data,
        &q,
        &vec![0.0; model.nv],
        &[0.0; 4],
        &world,
    )
    .unwrap_err();
    assert_eq!(invalid_name(&e), "terrain");
}

/// A scenario file's `[[terrain]]` tables, with a grid file relative to the scenario's folder.
#[test]
fn scenario_files_carry_terrain_and_grid_files() {
    let dir = std::env::temp_dir().join(format!("naxle-scn-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("hm.csv"), "0,0,0\n0,0.01,0\n0,0,0\n").unwrap();
    let text = r#"
robot = "paper_stiff"
surface = "dry_asphalt"
torque = "paper"
t_end = 0.1

[[terrain]]
kind = "waves"
amplitude = 0.005
wavelength = 0.5

[[terrain]]
kind = "grid"
origin = [-1.0, -1.0]
spacing = [1.0, 1.0]
file = "hm.csv"
"#;
    let mut config = ScenarioConfig::from_toml_str(text, "s.toml").unwrap();
    assert_eq!(config.terrain.len(), 2);
    assert!(
        config.build().is_err(),
        "hm.csv is not in the working directory"
    );
    config.base_dir = Some(dir.clone());
    let sc = config.build().unwrap();
    assert_eq!(sc.world.terrain.grids().count(), 1);
    let q0 = sc.options.q0.clone();
    assert!(q0.is_none());
    // The per-wheel lists survive with a terrain.
    let mut cfg = stiff();
    cfg.upper.as_mut().unwrap().stiffness = PerWheel::List(vec![4000.0, 4100.0, 3900.0, 4000.0]);
    assert!(Model::new(&cfg).is_ok());
    std::fs::remove_dir_all(&dir).ok();
}
