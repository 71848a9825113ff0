//! Loads `shared/vectors/paper_robot.json` (the copy in tests/data when shared/ is not beside the
//! checkout).
#![allow(dead_code, missing_docs)]

use serde_json::Value;

pub fn load() -> Vec<Value> {
    let dir = env!("CARGO_MANIFEST_DIR");
    let shared = format!("{dir}/../../../shared/vectors/paper_robot.json");
    let local = format!("{dir}/tests/data/paper_robot.json");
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
