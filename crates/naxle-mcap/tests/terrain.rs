//! Recordings on a terrain (MODEL.md v2): the terrain height under each contact point, the wheel
//! frames over the contact points at `r + f_j`, the `/terrain` mesh, the v2 metadata, and files
//! written before v2.

use std::path::Path;

use naxle_core::simulate::Tee;
use naxle_core::{run, Model, ScenarioConfig, Trajectory};
use naxle_mcap::{
    input_json, read_recording, visit_messages, McapRecorder, Recording, RunInfo, MODEL_VERSION,
    TERRAIN_TOPIC,
};
use serde_json::Value;

/// `R = Rz(ψ) Ry(θ) Rx(φ)`, written out.
fn rotation(q: &[f64]) -> [[f64; 3]; 3] {
    let (sf, cf) = q[3].sin_cos();
    let (st, ct) = q[4].sin_cos();
    let (sp, cp) = q[5].sin_cos();
    [
        [cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf],
        [sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf],
        [-st, ct * sf, ct * cf],
    ]
}

fn apply(r: &[[f64; 3]; 3], v: [f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|i| r[i][0] * v[0] + r[i][1] * v[1] + r[i][2] * v[2])
}

/// World position of the contact point `C_j = r_G + R c_j` of sample `q`.
fn contact_point(model: &Model, q: &[f64], j: usize) -> [f64; 3] {
    let c = model.wheels[j].contact;
    let rc = apply(&rotation(q), [c.x, c.y, c.z]);
    [q[0] + rc[0], q[1] + rc[1], q[2] + rc[2]]
}

/// The `uneven-turn` preset (crossed waves and two bumps) shortened to 0.3 s.
fn uneven(t_end: f64) -> (ScenarioConfig, naxle_core::Scenario) {
    let mut config = ScenarioConfig::preset("uneven-turn").unwrap();
    config.t_end = t_end;
    config.solver.dt_out = 0.01;
    let sc = config.build().unwrap();
    assert!(!sc.world.terrain.is_flat());
    (config, sc)
}

/// Records `sc` live (and into a trajectory).
fn record(
    path: &Path,
    config: &ScenarioConfig,
    sc: &naxle_core::Scenario,
) -> (Trajectory, naxle_core::RunSummary) {
    let info = RunInfo::from_scenario("test", config).unwrap();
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
    (trajectory, summary)
}

/// Every message of `topic`: (log time, JSON).
fn messages(path: &Path, topic: &str) -> Vec<(u64, Value)> {
    let mut out = Vec::new();
    visit_messages(path, |t, ns, data| {
        if t == topic {
            out.push((ns, data.clone()));
        }
        Ok(())
    })
    .unwrap();
    out
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("{v} is not a number"))
}

/// Checks the `/tf` wheel frames of `rec` against the contact points and `r + f_j`.
fn check_wheel_frames(path: &Path, rec: &Recording, model: &Model) {
    let w = model.n_wheels;
    // One `FrameTransforms` per sample: world → base_link, then base_link → wheel_j.
    let tfs = messages(path, "/tf");
    assert_eq!(tfs.len(), rec.len());
    for (k, (_, message)) in tfs.iter().enumerate() {
        let chunk = message["transforms"].as_array().unwrap();
        assert_eq!(chunk.len(), 1 + w);
        let q = rec.trajectory.q_at(k);
        let rm = rotation(q);
        assert_eq!(chunk[0]["child_frame_id"], "base_link");
        for j in 0..w {
            let tf = &chunk[1 + j];
            assert_eq!(tf["parent_frame_id"], "base_link");
            assert_eq!(tf["child_frame_id"], format!("wheel_{j}"));
            let t = &tf["translation"];
            let rt = apply(&rm, [f(&t["x"]), f(&t["y"]), f(&t["z"])]);
            let centre = [q[0] + rt[0], q[1] + rt[1], q[2] + rt[2]];
            let c = contact_point(model, q, j);
            let fj = rec.trajectory.wheels.terrain_height[k * w + j];
            assert!((centre[0] - c[0]).abs() < 1e-12, "sample {k} wheel {j}");
            assert!((centre[1] - c[1]).abs() < 1e-12, "sample {k} wheel {j}");
            assert!(
                (centre[2] - (model.wheel_radius + fj)).abs() < 1e-12,
                "sample {k} wheel {j}: z {} vs r + f = {}",
                centre[2],
                model.wheel_radius + fj
            );
        }
    }
}

/// The one `/terrain` message of `path`: checks its form and returns (log time, triangles).
fn terrain_message(path: &Path) -> (u64, Value) {
    let msgs = messages(path, TERRAIN_TOPIC);
    assert_eq!(msgs.len(), 1, "one /terrain message per run");
    let (ns, msg) = msgs.into_iter().next().unwrap();
    assert_eq!(msg["deletions"], serde_json::json!([]));
    let entities = msg["entities"].as_array().unwrap();
    assert_eq!(entities.len(), 1);
    let e = &entities[0];
    assert_eq!(e["id"], "terrain");
    assert_eq!(e["frame_id"], "world");
    assert_eq!(e["frame_locked"], false);
    assert_eq!(e["lifetime"], serde_json::json!({"sec": 0, "nsec": 0}));
    assert_eq!(e["timestamp"]["sec"].as_u64().unwrap(), ns / 1_000_000_000);
    assert_eq!(e["triangles"].as_array().unwrap().len(), 1);
    (ns, e["triangles"][0].clone())
}

#[test]
fn a_run_on_terrain_records_heights_wheel_frames_mesh_and_metadata() {
    let (config, sc) = uneven(0.3);
    let model = &sc.model;
    let terrain = &sc.world.terrain;
    let w = model.n_wheels;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("uneven.mcap");
    let (trajectory, summary) = record(&path, &config, &sc);
    let rec = read_recording(&path).unwrap();
    assert_eq!(rec.len(), 31);
    assert_eq!(
        rec.trajectory.wheels, trajectory.wheels,
        "every wheel column reloads exactly"
    );

    // terrain_height is f at the contact points, recomputed from q.
    assert_eq!(rec.trajectory.wheels.terrain_height.len(), rec.len() * w);
    let mut distinct = Vec::new();
    for k in 0..rec.len() {
        for j in 0..w {
            let c = contact_point(model, rec.trajectory.q_at(k), j);
            let fj = rec.trajectory.wheels.terrain_height[k * w + j];
            let expected = terrain.height(c[0], c[1]);
            assert!(
                (fj - expected).abs() < 1e-12,
                "sample {k} wheel {j}: {fj} vs {expected}"
            );
            distinct.push(fj);
        }
    }
    distinct.sort_by(f64::total_cmp);
    assert!(
        distinct[distinct.len() - 1] - distinct[0] > 1e-3,
        "the wheels see different heights: {distinct:?}"
    );

    check_wheel_frames(&path, &rec, model);

    // The mesh: one message, at the first sample's time, over the path plus 1 m, heights exact.
    let (ns, tri) = terrain_message(&path);
    assert_eq!(ns, 0);
    assert_eq!(rec.time_range_ns, (0, 300_000_000));
    let points = tri["points"].as_array().unwrap();
    assert!(points.len() > 4 && points.len() <= 120 * 120);
    let xs: Vec<f64> = points.iter().map(|p| f(&p["x"])).collect();
    let ys: Vec<f64> = points.iter().map(|p| f(&p["y"])).collect();
    for (p, (x, y)) in points.iter().zip(xs.iter().zip(&ys)) {
        assert_eq!(f(&p["z"]), terrain.height(*x, *y), "vertex ({x}, {y})");
    }
    let min = |v: &[f64]| v.iter().copied().fold(f64::INFINITY, f64::min);
    let max = |v: &[f64]| v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    for k in 0..rec.len() {
        let q = rec.trajectory.q_at(k);
        assert!(min(&xs) <= q[0] - 1.0 && max(&xs) >= q[0] + 1.0);
        assert!(min(&ys) <= q[1] - 1.0 && max(&ys) >= q[1] + 1.0);
    }
    let mut grid_x = xs.clone();
    grid_x.sort_by(f64::total_cmp);
    grid_x.dedup();
    assert!(grid_x.windows(2).all(|p| p[1] - p[0] >= 0.02 - 1e-12));
    let indices = tri["indices"].as_array().unwrap();
    assert_eq!(indices.len() % 3, 0);
    assert!(indices
        .iter()
        .all(|i| (i.as_u64().unwrap() as usize) < points.len()));
    let colors = tri["colors"].as_array().unwrap();
    assert_eq!(colors.len(), points.len(), "per-vertex colours");
    assert_ne!(colors.first(), colors.last());

    // Metadata.
    let m = &rec.metadata;
    assert_eq!(m["model_version"], MODEL_VERSION);
    assert_eq!(m["model_version"], 2);
    assert_eq!(m["traction_point"], "contact");
    assert_eq!(m["terrain"], serde_json::to_value(&config.terrain).unwrap());
    assert_eq!(m["terrain"].as_array().unwrap().len(), 4);
    assert_eq!(m["terrain"][3]["kind"], "bump");

    // The same run replayed from memory: the same wheels and the same mesh.
    let replayed = dir.path().join("replayed.mcap");
    let info = RunInfo::from_parts(
        "replay",
        model,
        &config.surface,
        terrain,
        input_json(&sc.input),
        &sc.options,
    );
    let every_sample = naxle_mcap::RecordOptions {
        view_rate: f64::INFINITY,
        ..Default::default()
    };
    naxle_mcap::write_trajectory_with(
        &replayed,
        model,
        &sc.world,
        info,
        &trajectory,
        &summary,
        every_sample,
    )
    .unwrap();
    let again = read_recording(&replayed).unwrap();
    assert_eq!(again.trajectory, rec.trajectory);
    assert_eq!(again.topics, rec.topics);
    assert_eq!(again.metadata["terrain"], m["terrain"]);
    assert_eq!(again.metadata["traction_point"], "contact");
    assert_eq!(terrain_message(&replayed), terrain_message(&path));
    check_wheel_frames(&replayed, &again, model);
}

#[test]
fn flat_ground_with_traction_at_the_mount() {
    let mut config = ScenarioConfig::preset("paper-case1").unwrap();
    let mut robot = config.robot.resolve().unwrap();
    robot.traction_point = naxle_core::TractionPoint::Mount;
    config.robot = naxle_core::RobotSpec::Config(Box::new(robot));
    config.t_end = 0.05;
    config.solver.dt_out = 0.01;
    let sc = config.build().unwrap();
    assert!(sc.world.terrain.is_flat() && sc.model.traction_at_mount);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("flat.mcap");
    record(&path, &config, &sc);
    let rec = read_recording(&path).unwrap();
    assert!(rec
        .trajectory
        .wheels
        .terrain_height
        .iter()
        .all(|&h| h == 0.0));
    assert_eq!(rec.metadata["traction_point"], "mount");
    assert_eq!(rec.metadata["terrain"], serde_json::json!([]));
    check_wheel_frames(&path, &rec, &sc.model);
    let (ns, tri) = terrain_message(&path);
    assert_eq!(ns, 0);
    let points = tri["points"].as_array().unwrap();
    assert_eq!(points.len(), 4, "one quad");
    assert!(points.iter().all(|p| p["z"] == 0.0));
    assert_eq!(tri["indices"], serde_json::json!([0, 1, 2, 0, 2, 3]));
    assert_eq!(tri["colors"], serde_json::json!([]));
}

#[test]
fn the_ridge_preset_mesh_stays_small() {
    let mut config = ScenarioConfig::preset("ridge").unwrap();
    config.t_end = 0.3;
    let sc = config.build().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("ridge.mcap");
    record(&path, &config, &sc);
    // The encoded size of the one /terrain message, read with the MCAP library.
    let file = std::fs::read(&path).unwrap();
    let bytes: usize = mcap::MessageStream::new(&file)
        .unwrap()
        .map(Result::unwrap)
        .filter(|m| m.channel.topic == TERRAIN_TOPIC)
        .map(|m| m.data.len())
        .sum();
    assert!(bytes > 0 && bytes < 1 << 20, "/terrain is {bytes} bytes");
    let (_, tri) = terrain_message(&path);
    let points = tri["points"].as_array().unwrap();
    // The crest of the ridge (3 cm at x = 1 m) is in the mesh.
    let top = points.iter().map(|p| f(&p["z"])).fold(0.0, f64::max);
    assert!((top - 0.03).abs() < 1e-3, "highest vertex {top}");
}

/// A file written by naxle-mcap before v2 (paper-case1 with `traction_point = "mount"`, 0.02 s,
/// 3 samples): no `terrain_height`, no `/terrain`, no `model_version`.
#[test]
fn a_file_written_before_v2_still_reads() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/v1-paper-case1.mcap");
    let rec = read_recording(&path).unwrap();
    assert_eq!(rec.len(), 3);
    assert_eq!(rec.trajectory.n_wheels, 4);
    assert_eq!(rec.metadata["status"], "ok");
    assert!(rec.metadata["model_version"].is_null());
    assert_eq!(rec.count(TERRAIN_TOPIC), 0);
    assert_eq!(
        rec.trajectory.wheels.terrain_height,
        vec![0.0; 12],
        "flat ground"
    );
    assert_eq!(rec.trajectory.wheels.normal_load.len(), 12);
    assert!(rec.trajectory.wheels.normal_load.iter().all(|n| *n > 0.0));
    assert_eq!(rec.trajectory.q.len(), 3 * rec.trajectory.nq);
    // Every quantity of the core's list comes back: the old file has all of them but the
    // terrain height; the accumulated slips agree with q.
    let t = &rec.trajectory;
    for (quantity, column) in naxle_core::WheelOutputs::QUANTITIES
        .iter()
        .zip(t.wheels.columns())
    {
        assert_eq!(column.len(), 12, "{}", quantity.name);
        assert!(column.iter().all(|x| x.is_finite()), "{}", quantity.name);
    }
    let model = naxle_core::Model::preset("paper").unwrap();
    let l = model.q_layout;
    for k in 0..3 {
        let q = t.q_at(k);
        for j in 0..4 {
            let slip = model.wheel_radius * q[l.spin + j] - q[l.rho + j];
            assert!((t.wheels.longitudinal_slip[k * 4 + j] - slip).abs() < 1e-15);
            assert_eq!(t.wheels.lateral_slip[k * 4 + j], q[l.eta + j]);
        }
    }
}

#[test]
fn a_run_without_samples_still_gets_its_terrain_and_malformed_samples_are_refused() {
    let (config, sc) = uneven(0.01);
    let (nq, nv, w) = (sc.model.nq, sc.model.nv, sc.model.n_wheels);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("empty.mcap");
    let info = RunInfo::from_scenario("empty", &config).unwrap();
    let mut recorder = McapRecorder::create(&path, &sc.model, &sc.world, info).unwrap();
    // A sample whose per-wheel outputs lack the terrain height.
    let column = vec![0.0; w];
    let mut wheels = naxle_core::WheelOutputs::zeros(w);
    wheels.terrain_height = vec![];
    let (q, v) = (vec![0.0; nq], vec![0.0; nv]);
    let sample = naxle_core::Sample {
        t: 0.0,
        q: &q,
        v: &v,
        vdot: &v,
        tau: &column,
        wheels: &wheels,
        energy: naxle_core::Energy::default(),
        power: naxle_core::Power::default(),
        input_work: 0.0,
        dissipated: 0.0,
    };
    let err = recorder.write_sample(&sample).unwrap_err();
    assert!(matches!(err, naxle_mcap::McapError::Invalid(_)), "{err}");
    let summary = naxle_core::RunSummary {
        stats: Default::default(),
        t_final: 0.0,
        samples: 0,
        initial_energy: 0.0,
        error: None,
    };
    recorder.finish(&summary).unwrap();
    let rec = read_recording(&path).unwrap();
    assert!(rec.is_empty());
    let (ns, tri) = terrain_message(&path);
    assert_eq!(ns, 0);
    // Around the origin, ±1 m.
    let xs: Vec<f64> = tri["points"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| f(&p["x"]))
        .collect();
    let lo = xs.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = xs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    assert!(
        lo <= -1.0 && lo > -1.1 && (1.0..1.1).contains(&hi),
        "{lo} {hi}"
    );
}

/// A world too large for the metadata record (a 300 × 300 height map: about 1.8 MB of JSON) is
/// attached, zstd-compressed, and the reader rebuilds it from there: the per-wheel outputs come
/// back bit for bit.
#[test]
fn a_large_height_map_travels_in_an_attachment() {
    let mut config = ScenarioConfig::preset("paper-case1").unwrap();
    config.t_end = 0.05;
    config.solver.dt_out = 0.01;
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let rows: Vec<Vec<f64>> = (0..300)
        .map(|_| {
            (0..300)
                .map(|_| {
                    state ^= state << 13;
                    state ^= state >> 7;
                    state ^= state << 17;
                    (state >> 11) as f64 / (1u64 << 53) as f64 * 1e-3
                })
                .collect()
        })
        .collect();
    config.terrain = vec![naxle_core::TerrainConfig::Grid {
        origin: [-7.5, -7.5],
        spacing: [0.05, 0.05],
        heights: Some(rows),
        file: None,
    }];
    let sc = config.build().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("grid.mcap");
    let (trajectory, _) = record(&path, &config, &sc);
    let rec = read_recording(&path).unwrap();
    assert!(rec.warnings.is_empty(), "{:?}", rec.warnings);
    assert_eq!(
        rec.metadata["world"]["attachment"],
        naxle_mcap::WORLD_ATTACHMENT
    );
    let attached = rec
        .attachments
        .iter()
        .find(|a| a.name == naxle_mcap::WORLD_ATTACHMENT)
        .expect("the world's attachment");
    assert!(attached.data.len() < 2_000_000, "{}", attached.data.len());
    assert!(trajectory.wheels.terrain_height.iter().any(|&h| h != 0.0));
    assert_eq!(rec.trajectory, trajectory);
}
