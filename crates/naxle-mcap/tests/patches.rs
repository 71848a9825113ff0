//! Surface patches in a recording: the wheels' `surface` comes back as it was computed, the
//! patches are drawn on the ground in `/scene`, the metadata names the surfaces.

use naxle_core::simulate::Tee;
use naxle_core::{
    run, PatchConfig, RegionConfig, ScenarioConfig, SurfaceConfig, TerrainConfig, Trajectory,
};
use naxle_mcap::{read_recording, visit_messages, McapRecorder, RunInfo};
use serde_json::{json, Value};

fn preset(name: &str) -> SurfaceConfig {
    SurfaceConfig::Preset(name.into())
}

/// paper-case1 (loose gravel) driven straight ahead by equal torques, starting on a friction map
/// of alternating dry and wet asphalt columns 0.1 m wide (`x` from −1 m to 0.3 m) into ice (a
/// rectangle beyond `x` = 0.3 m).
fn two_patches() -> ScenarioConfig {
    let mut config = ScenarioConfig::preset("paper-case1").unwrap();
    config.t_end = 1.0;
    config.solver.dt_out = 0.005;
    config.torque = Some(naxle_core::simulate::TorqueConfig::Table(
        naxle_core::simulate::TorqueTable {
            preset: None,
            schedule: Some(vec![(0.0, vec![0.3; 4])]),
        },
    ));
    config.patches = vec![
        PatchConfig {
            surface: Some(preset("ice")),
            region: RegionConfig::Rectangle {
                corners: [0.3, -1.0, 3.0, 1.0],
                angle_deg: 0.0,
            },
            blend: 0.05,
        },
        PatchConfig {
            surface: None,
            region: RegionConfig::Grid {
                origin: [-1.0, -1.0],
                spacing: [0.1, 1.0],
                surfaces: vec![preset("dry_asphalt"), preset("wet_asphalt")],
                index: vec![(0..13).map(|i| i % 2).collect(); 2],
            },
            blend: 0.02,
        },
    ];
    config
}

/// Records `config` to `path` and keeps it in memory.
fn record(path: &std::path::Path, config: &ScenarioConfig) -> (naxle_core::Scenario, Trajectory) {
    let sc = config.build().unwrap();
    let info = RunInfo::from_scenario("patches", config).unwrap();
    // The viewer topics at every sample: the checks compare them with the samples one by one.
    let options = naxle_mcap::RecordOptions {
        view_rate: f64::INFINITY,
        ..Default::default()
    };
    let mut recorder =
        McapRecorder::create_with(path, &sc.model, &sc.world, info, options).unwrap();
    let mut trajectory = Trajectory::new(&sc.model);
    let summary = run(
        &sc.model,
        &sc.world,
        sc.torque_input(),
        &sc.options,
        &mut Tee(&mut recorder, &mut trajectory),
    )
    .unwrap();
    assert!(summary.error.is_none(), "{:?}", summary.error);
    recorder.finish(&summary).unwrap();
    (sc, trajectory)
}

/// The one `/scene` message.
fn scene(path: &std::path::Path) -> Value {
    let mut scenes = Vec::new();
    visit_messages(path, |topic, _, m| {
        if topic == "/scene" {
            scenes.push(m.clone());
        }
        Ok(())
    })
    .unwrap();
    assert_eq!(scenes.len(), 1);
    scenes.pop().unwrap()
}

fn entity<'a>(scene: &'a Value, id: &str) -> &'a Value {
    scene["entities"]
        .as_array()
        .unwrap()
        .iter()
        .find(|e| e["id"] == id)
        .unwrap_or_else(|| panic!("no entity {id} in /scene"))
}

fn rgba(c: &Value) -> [f64; 4] {
    ["r", "g", "b", "a"].map(|k| c[k].as_f64().unwrap_or(0.0))
}

fn points(primitive: &Value) -> Vec<[f64; 3]> {
    primitive["points"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| ["x", "y", "z"].map(|k| p[k].as_f64().unwrap_or(0.0)))
        .collect()
}

#[test]
fn the_wheels_surface_and_the_labels_come_back() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("patches.mcap");
    let config = two_patches();
    let (sc, trajectory) = record(&path, &config);
    let rec = read_recording(&path).unwrap();
    assert_eq!(rec.trajectory, trajectory);
    let surface = &rec.trajectory.wheels.surface;
    assert_eq!(surface, &trajectory.wheels.surface);
    // Every wheel is on a patch: the map at first, front wheels (axle 0 at x = 0.24 m) in a
    // dry column (12: x in [0.2, 0.3]), rear wheels in a wet one (7); then on the ice.
    let w = rec.trajectory.n_wheels;
    assert_eq!(surface.len(), w * rec.trajectory.len());
    assert_eq!(surface[..w], [2.0, 2.0, 3.0, 3.0]);
    assert!(
        surface.iter().all(|s| [1.0, 2.0, 3.0].contains(s)),
        "{surface:?}"
    );
    for s in [1.0, 2.0, 3.0] {
        assert!(surface.contains(&s), "no sample on surface {s}");
    }
    let labels = json!(["loose_gravel", "ice", "dry_asphalt", "wet_asphalt"]);
    assert_eq!(json!(sc.world.patches.surface_labels()), labels);
    assert_eq!(rec.metadata["surface_labels"], labels);
    assert_eq!(rec.metadata["surface_patches"], 2);
    // `naxle export` reads the same values.
    let mut exported = Vec::new();
    visit_messages(&path, |topic, _, m| {
        if topic == "/naxle/wheels" {
            for wheel in m["wheels"].as_array().unwrap() {
                exported.push(wheel["surface"].as_f64().unwrap());
            }
        }
        Ok(())
    })
    .unwrap();
    assert_eq!(&exported, surface);
}

#[test]
fn the_scene_draws_each_patch_on_the_ground_in_its_surfaces_colour() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("patches.mcap");
    record(&path, &two_patches());
    let scene = scene(&path);
    let ids: Vec<&str> = scene["entities"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|e| e["id"].as_str().filter(|id| id.starts_with("patch_")))
        .collect();
    assert_eq!(ids, ["patch_0", "patch_1"]);

    // The ice rectangle: one pale blue, semi-transparent fill 5 mm above the flat ground, inside
    // the rectangle, and its outline.
    let ice = entity(&scene, "patch_0");
    assert_eq!(ice["frame_id"], "world");
    assert_eq!(ice["frame_locked"], false);
    let fills = ice["triangles"].as_array().unwrap();
    assert_eq!(fills.len(), 1);
    let [r, g, b, a] = rgba(&fills[0]["color"]);
    assert!(b > r && b >= g && r > 0.5, "pale blue: {r} {g} {b}");
    assert!(a > 0.0 && a < 1.0, "semi-transparent: {a}");
    let pts = points(&fills[0]);
    assert_eq!(pts.len(), 4);
    for p in &pts {
        assert!(
            (0.3..=3.0).contains(&p[0]) && (-1.0..=1.0).contains(&p[1]),
            "{p:?}"
        );
        assert!(
            p[2] > 0.0 && p[2] < 0.02,
            "a few mm above the ground: {p:?}"
        );
    }
    assert_eq!(fills[0]["indices"].as_array().unwrap().len(), 6);
    let outline = &ice["lines"][0];
    assert_eq!(points(outline).len(), 8, "4 edges as a line list");
    let meta: Vec<(String, String)> = ice["metadata"]
        .as_array()
        .unwrap()
        .iter()
        .map(|kv| {
            (
                kv["key"].as_str().unwrap().to_string(),
                kv["value"].as_str().unwrap().to_string(),
            )
        })
        .collect();
    assert!(
        meta.contains(&("kind".into(), "rectangle".into())),
        "{meta:?}"
    );
    assert!(
        meta.contains(&("surfaces".into(), "[1]".into())),
        "{meta:?}"
    );

    // The friction map: one fill per surface, one rectangle (two triangles) per cell (each
    // cell is a run of its own), no outline, within the grid.
    let grid = entity(&scene, "patch_1");
    let fills = grid["triangles"].as_array().unwrap();
    assert_eq!(fills.len(), 2);
    let colours: Vec<[f64; 4]> = fills.iter().map(|f| rgba(&f["color"])).collect();
    assert_ne!(colours[0], colours[1]);
    // 13 columns of 2 rows: 7 dry and 6 wet columns, each cell a run of its own.
    for (f, cells) in fills.iter().zip([14, 12]) {
        assert_eq!(f["indices"].as_array().unwrap().len(), 3 * 2 * cells);
        for p in points(f) {
            assert!((-1.0..=0.3 + 1e-9).contains(&p[0]) && (-1.0..=1.0).contains(&p[1]));
            assert!(p[2] > 0.0 && p[2] < 0.02, "{p:?}");
        }
    }
    assert!(grid["lines"].as_array().is_none_or(|l| l.is_empty()));
    // Dry asphalt is dark grey.
    let [r, g, b, _] = colours[0];
    assert!(
        r < 0.4 && (r - g).abs() < 0.05 && (r - b).abs() < 0.05,
        "{r} {g} {b}"
    );
}

#[test]
fn a_half_plane_on_terrain_is_clipped_and_follows_the_ground() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("half.mcap");
    let mut config = ScenarioConfig::preset("paper-case1").unwrap();
    config.t_end = 0.05;
    config.solver.dt_out = 0.01;
    config.terrain = vec![TerrainConfig::Waves {
        amplitude: 0.01,
        wavelength: 2.0,
        direction_deg: 0.0,
        phase: 0.0,
    }];
    config.patches = vec![PatchConfig {
        surface: Some(SurfaceConfig::Preset("ice".into())),
        region: RegionConfig::HalfPlane {
            point: [0.5, 0.0],
            normal: [1.0, 0.0],
        },
        blend: 0.05,
    }];
    let (sc, trajectory) = record(&path, &config);
    let start = [trajectory.q[0], trajectory.q[1]];
    let patch = entity(&scene(&path), "patch_0").clone();
    let fill = &patch["triangles"][0];
    let pts = points(fill);
    let triangles = fill["indices"].as_array().unwrap().len() / 3;
    assert!(triangles > 1000 && triangles <= 65_536, "{triangles}");
    for p in &pts {
        // The part x ≥ 0.5 of the box start ± 20 m.
        assert!(
            p[0] >= 0.5 - 1e-9 && p[0] <= start[0] + 20.0 + 1e-9,
            "{p:?}"
        );
        assert!((p[1] - start[1]).abs() <= 20.0 + 1e-9, "{p:?}");
        let lift = p[2] - sc.world.terrain.height(p[0], p[1]);
        assert!((lift - 0.005).abs() < 1e-9, "{p:?}: {lift}");
    }
    // The outline is the boundary line x = 0.5 alone (not the box's edges).
    let outline = points(&patch["lines"][0]);
    assert!(!outline.is_empty());
    assert!(
        outline.iter().all(|p| (p[0] - 0.5).abs() < 1e-9),
        "{outline:?}"
    );
}
