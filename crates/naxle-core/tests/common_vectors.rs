//! Loads `shared/vectors/paper_robot.json` (v1) and `paper_robot_v2.json` (the copies in
//! tests/data when shared/ is not beside the checkout).
#![allow(dead_code, missing_docs)]

use serde_json::Value;

/// The v1 records, with `traction_point = "mount"` added to each robot (MODEL.md v2: v1 is v2
/// with the traction at the mounts, on flat ground).
pub fn load() -> Vec<Value> {
    let mut records = load_file("paper_robot.json");
    for r in &mut records {
        r["robot"]["traction_point"] = Value::from("mount");
    }
    records
}

/// The v2 records (each with a `terrain` list).
pub fn load_v2() -> Vec<Value> {
    load_file("paper_robot_v2.json")
}

fn load_file(name: &str) -> Vec<Value> {
    let dir = env!("CARGO_MANIFEST_DIR");
    let shared = format!("{dir}/../../../shared/vectors/{name}");
    let local = format!("{dir}/tests/data/{name}");
    let text = std::fs::read_to_string(&shared)
        .or_else(|_| std::fs::read_to_string(&local))
        .expect("reference vectors");
    serde_json::from_str::<Vec<Value>>(&text).expect("vectors parse")
}

pub fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect()
}

pub fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * b.abs().max(1.0)
}

pub fn assert_close(what: &str, got: &[f64], want: &[f64]) {
    assert_eq!(got.len(), want.len(), "{what}: length");
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert!(
            close(*g, *w),
            "{what}[{i}]: got {g:e}, want {w:e} (diff {:e})",
            g - w
        );
    }
}
