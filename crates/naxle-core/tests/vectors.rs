//! Every record of the independent reference vectors: shared/vectors/paper_robot.json (v1, with
//! `traction_point = "mount"`) and paper_robot_v2.json (contact points, terrain).

mod common_vectors;
use common_vectors::*;
use naxle_core::{
    dense, energy, equilibrium, forward_dynamics, power, wheel_state, Data, Model, RobotConfig,
    Surface, SurfaceConfig, Terrain, World,
};

fn setup(rec: &serde_json::Value) -> (Model, World) {
    let config = RobotConfig::from_json_value(rec["robot"].clone()).expect("robot config");
    let model = Model::new(&config).expect("model");
    let surface =
        Surface::new(&SurfaceConfig::from_json_value(rec["surface"].clone()).unwrap()).unwrap();
    let terrain = Terrain::from_json_value(rec["terrain"].clone(), None).expect("terrain");
    (model, World::new(surface, terrain))
}

#[test]
fn all_v1_records_reproduced_with_traction_at_the_mounts() {
    let records = load();
    assert_eq!(records.len(), 8);
    check_records("v1", &records);
}

#[test]
fn all_v2_records_reproduced() {
    let records = load_v2();
    assert_eq!(records.len(), 12);
    assert!(records[7]["terrain"].as_array().unwrap().len() == 4);
    check_records("v2", &records);
}

/// Record 0 (flat, contact points) and record 7 (terrain) of v2 are rest states: the equilibrium
/// at their `(x, y, ψ)` reproduces their `q`.
#[test]
fn v2_rest_states_are_the_equilibrium() {
    let records = load_v2();
    for i in [0, 7] {
        let (model, world) = setup(&records[i]);
        let q = floats(&records[i]["q"]);
        let got = equilibrium(&model, &world.terrain, q[0], q[1], q[5]).unwrap();
        assert_close(&format!("v2 record {i} rest state"), &got, &q);
    }
}

fn check_records(set: &str, records: &[serde_json::Value]) {
    for (i, rec) in records.iter().enumerate() {
        let i = format!("{set} {i}");
        let (model, world) = setup(rec);
        let surface = &world;
        let (q, v, tau) = (floats(&rec["q"]), floats(&rec["v"]), floats(&rec["tau"]));
        let mut data = Data::new(&model);
        let vdot = forward_dynamics(&model, &mut data, &q, &v, &tau, surface)
            .unwrap()
            .to_vec();
        assert_close(&format!("record {i} vdot"), &vdot, &floats(&rec["vdot"]));
        assert_close(
            &format!("record {i} qdot"),
            &data.qdot,
            &floats(&rec["qdot"]),
        );
        let e = energy(&model, &mut data, &q, &v, &world.terrain).unwrap();
        assert_close(
            &format!("record {i} kinetic"),
            &[e.kinetic],
            &[rec["kinetic"].as_f64().unwrap()],
        );
        assert_close(
            &format!("record {i} potential"),
            &[e.potential],
            &[rec["potential"].as_f64().unwrap()],
        );
        assert_close(
            &format!("record {i} dissipation"),
            &[e.dissipation],
            &[rec["dissipation"].as_f64().unwrap()],
        );
        let p = power(&model, &mut data, &q, &v, &tau, surface).unwrap();
        assert_close(
            &format!("record {i} power"),
            &[p.total],
            &[rec["power"].as_f64().unwrap()],
        );
        let hbar = dense::reduced_mass_matrix(&model, &q).unwrap();
        let want: Vec<Vec<f64>> = rec["reduced_mass_matrix"]
            .as_array()
            .unwrap()
            .iter()
            .map(floats)
            .collect();
        assert_eq!(want.len(), model.nv);
        for (r, row) in want.iter().enumerate() {
            let got: Vec<f64> = (0..model.nv).map(|c| hbar[(r, c)]).collect();
            assert_close(&format!("record {i} H̄ row {r}"), &got, row);
        }
        let wh = wheel_state(&model, &mut data, &q, &v, surface)
            .unwrap()
            .clone();
        let w = &rec["wheels"];
        assert_close(
            &format!("record {i} slip_ratio"),
            &wh.slip_ratio,
            &floats(&w["slip_ratio"]),
        );
        assert_close(
            &format!("record {i} slip_angle"),
            &wh.slip_angle,
            &floats(&w["slip_angle"]),
        );
        assert_close(
            &format!("record {i} normal_load"),
            &wh.normal_load,
            &floats(&w["normal_load"]),
        );
        assert_close(
            &format!("record {i} force_x"),
            &wh.force_x,
            &floats(&w["force_x"]),
        );
        assert_close(
            &format!("record {i} force_y"),
            &wh.force_y,
            &floats(&w["force_y"]),
        );
        assert_close(
            &format!("record {i} rolling_moment"),
            &wh.rolling_moment,
            &floats(&w["rolling_moment"]),
        );
    }
}
