//! `naxle info`: what a recording holds.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use naxle_mcap::{read_recording, Recording};
use serde_json::Value;

use crate::Outcome;

/// Arguments of `naxle info`.
#[derive(Debug, Args)]
pub struct InfoArgs {
    /// The MCAP recording.
    pub file: PathBuf,
}

/// `naxle info`.
pub fn run(args: InfoArgs) -> Result<Outcome> {
    let rec = read_recording(&args.file)?;
    crate::output::print(&render_info(&rec))?;
    Ok(Outcome::Success)
}

fn compact(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        Value::Null => "-".into(),
        other => other.to_string(),
    }
}

fn figure(v: &Value, key: &str) -> f64 {
    v[key].as_f64().unwrap_or(f64::NAN)
}

/// The report of `naxle info`.
pub fn render_info(rec: &Recording) -> String {
    let m = &rec.metadata;
    let mut s = String::new();
    s.push_str(&format!("file       {}\n", rec.path.display()));
    s.push_str(&format!(
        "scenario   {} (naxle {})\n",
        compact(&m["scenario"]),
        compact(&m["version"])
    ));
    s.push_str(&format!("status     {}\n", compact(&m["status"])));
    if let Some(e) = &rec.error {
        s.push_str(&format!(
            "error      {} (at t = {})\n",
            e.get("message").map(String::as_str).unwrap_or("?"),
            e.get("t").map(String::as_str).unwrap_or("?")
        ));
    }
    let robot = &m["robot"];
    let axles = robot["axles"].as_array().map(|a| a.len()).unwrap_or(0);
    s.push_str(&format!(
        "robot      {}{} axles, {} wheels, suspension {}, nq = {}, nv = {}\n",
        robot["preset"]
            .as_str()
            .map(|p| format!("{p}: "))
            .unwrap_or_default(),
        axles,
        rec.trajectory.n_wheels,
        compact(&robot["suspension"]),
        rec.trajectory.nq,
        rec.trajectory.nv
    ));
    s.push_str(&format!(
        "model      v{}, traction at the {}\n",
        m.get("model_version").map_or("1".into(), compact),
        match m.get("traction_point").and_then(|v| v.as_str()) {
            Some("contact") => "contact points",
            Some("mount") => "mounts",
            _ => "mounts (a v1 file)",
        }
    ));
    s.push_str(&format!("surface    {}\n", compact(&m["surface"])));
    // Surface patches: how many, and the surfaces the wheels' `surface` index names.
    let patches = m
        .get("surface_patches")
        .and_then(Value::as_u64)
        .unwrap_or(0);
    if patches > 0 {
        let labels: Vec<String> = m["surface_labels"]
            .as_array()
            .map(|list| {
                list.iter()
                    .enumerate()
                    .map(|(k, l)| format!("{k} {}", compact(l)))
                    .collect()
            })
            .unwrap_or_default();
        s.push_str(&format!(
            "patches    {patches} (surfaces: {})\n",
            labels.join(", ")
        ));
    }
    let terrain = m.get("terrain").and_then(|t| t.as_array());
    s.push_str(&format!(
        "terrain    {}\n",
        match terrain {
            Some(list) if !list.is_empty() => list
                .iter()
                .map(|c| c["kind"].as_str().unwrap_or("?").to_string())
                .collect::<Vec<_>>()
                .join(" + "),
            _ => "flat".into(),
        }
    ));
    s.push_str(&format!("torque     {}\n", compact(&m["torque"])));
    s.push_str(&format!("solver     {}\n", compact(&m["solver"])));
    let t0 = rec.trajectory.t.first().copied().unwrap_or(0.0);
    let t1 = rec.trajectory.t.last().copied().unwrap_or(0.0);
    s.push_str(&format!(
        "duration   {} s → {} s of t_end = {} s, {} samples\n",
        t0,
        t1,
        m["t_end"].as_f64().unwrap_or(f64::NAN),
        rec.len()
    ));
    let st = &m["stats"];
    s.push_str(&format!(
        "solver run {} accepted, {} rejected steps, {} RHS evaluations\n",
        compact(&st["accepted_steps"]),
        compact(&st["rejected_steps"]),
        compact(&st["rhs_evaluations"])
    ));
    let f = &m["figures"];
    if f.is_object() {
        let p: Vec<f64> = serde_json::from_value(f["final_pose"].clone()).unwrap_or_default();
        if p.len() == 6 {
            s.push_str(&format!(
                "final pose x = {:.4} m, y = {:.4} m, z = {:.4} m, yaw = {:.3}°\n",
                p[0],
                p[1],
                p[2],
                p[5].to_degrees()
            ));
        }
        s.push_str(&format!(
            "figures    distance {:.4} m, heading change {:.3}°, max |slip ratio| {:.4}, max |energy residual| {:.3e} J\n",
            figure(f, "distance"),
            figure(f, "heading_change").to_degrees(),
            figure(f, "max_abs_slip_ratio"),
            figure(f, "max_abs_balance_residual")
        ));
    }
    s.push_str(&format!("chunks     {}\n", rec.chunks));
    s.push_str("topics\n");
    let width = rec.topics.iter().map(|t| t.topic.len()).max().unwrap_or(0);
    for t in &rec.topics {
        s.push_str(&format!(
            "  {:<width$}  {:>8} msgs  {} ({})\n",
            t.topic, t.messages, t.schema, t.encoding
        ));
    }
    for a in &rec.attachments {
        s.push_str(&format!(
            "attachment {} ({}, {} bytes)\n",
            a.name,
            a.media_type,
            a.data.len()
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use naxle_mcap::TopicInfo;
    use serde_json::json;

    #[test]
    fn info_lists_configuration_topics_and_figures() {
        let rec = Recording {
            path: "run.mcap".into(),
            metadata: json!({
                "scenario": "paper-case1", "version": "0.1.0", "status": "ok",
                "robot": {"preset": "paper", "axles": [0.24, -0.24], "suspension": "two_stage"},
                "surface": "ice", "surface_patches": 2,
                "surface_labels": ["ice", "dry_asphalt", "table"], "torque": "paper", "solver": {"method": "rk45"}, "t_end": 4.0,
                "stats": {"accepted_steps": 10, "rejected_steps": 1, "rhs_evaluations": 70},
                "figures": {"final_pose": [1.0, 2.0, 0.1, 0.0, 0.0, 0.0], "distance": 2.5,
                            "heading_change": 0.0, "max_abs_slip_ratio": 0.1,
                            "max_abs_balance_residual": 1e-8},
            }),
            topics: vec![TopicInfo {
                topic: "/naxle/state".into(),
                schema: "naxle.State".into(),
                encoding: "json".into(),
                messages: 2,
            }],
            trajectory: naxle_core::Trajectory {
                n_wheels: 4,
                nq: 46,
                nv: 30,
                t: vec![0.0, 4.0],
                ..Default::default()
            },
            ..Default::default()
        };
        let text = render_info(&rec);
        assert!(
            text.contains("scenario   paper-case1 (naxle 0.1.0)"),
            "{text}"
        );
        assert!(
            text.contains(
                "robot      paper: 2 axles, 4 wheels, suspension two_stage, nq = 46, nv = 30"
            ),
            "{text}"
        );
        assert!(text.contains("surface    ice"), "{text}");
        assert!(
            text.contains("patches    2 (surfaces: 0 ice, 1 dry_asphalt, 2 table)"),
            "{text}"
        );
        assert!(
            text.contains("duration   0 s → 4 s of t_end = 4 s, 2 samples"),
            "{text}"
        );
        assert!(
            text.contains("10 accepted, 1 rejected steps, 70 RHS evaluations"),
            "{text}"
        );
        assert!(text.contains("distance 2.5000 m"), "{text}");
        assert!(
            text.contains("  /naxle/state         2 msgs  naxle.State (json)"),
            "{text}"
        );
    }
}
