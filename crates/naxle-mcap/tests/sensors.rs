//! The sensor topics: one `/naxle/sensors/<name>` per sensor, holding the measurements of the
//! in-memory run bit for bit, at their times; odometry poses as `foxglove.PoseInFrame`.

use naxle_core::{run, simulate_with_sensors, ScenarioConfig, SensorKind, SensorLog};
use naxle_mcap::{
    read_recording, time_ns, visit_messages, write_run, FinishedRun, McapRecorder, RunInfo,
};
use serde_json::json;

/// Paper case 1 for 0.3 s at a 10 ms grid with an IMU, encoders, an odometry, a GNSS with an
/// outage and the motor torques.
fn scenario() -> (ScenarioConfig, naxle_core::Scenario) {
    let mut config = ScenarioConfig::preset("paper-case1").unwrap();
    config.t_end = 0.3;
    config.solver.dt_out = 0.01;
    config.sensors = naxle_core::SensorConfig::list_from_json(
        json!([
            {"kind": "imu", "name": "imu", "rate": 100.0, "accel_noise_density": 0.004,
             "gyro_noise_density": 0.0007, "gyro_bias_random_walk": 0.001},
            {"kind": "encoders", "name": "enc", "rate": 50.0, "ticks_per_rev": 4096},
            {"kind": "odometry", "name": "odo", "encoders": "enc", "icr_factor": 1.5},
            {"kind": "gnss", "name": "gps", "rate": 20.0, "noise_horizontal": 0.02,
             "noise_vertical": 0.05, "outages": [[0.1, 0.2]]},
            {"kind": "motor_torque", "name": "tau", "rate": 25.0, "noise": 0.1},
        ]),
        "sensor",
    )
    .unwrap();
    let sc = config.build().unwrap();
    (config, sc)
}

fn bits(xs: &[f64]) -> Vec<u64> {
    xs.iter().map(|x| x.to_bits()).collect()
}

/// `a` and `b` hold the same measurements, bit for bit (NaN included).
fn assert_logs_equal(a: &[SensorLog], b: &[SensorLog]) {
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(b) {
        assert_eq!((&x.name, x.kind, &x.widths), (&y.name, y.kind, &y.widths));
        assert_eq!(bits(&x.t), bits(&y.t), "{}: t", x.name);
        for c in 0..x.widths.len() {
            assert_eq!(bits(&x.values[c]), bits(&y.values[c]), "{} {c}", x.name);
            assert_eq!(bits(&x.truth[c]), bits(&y.truth[c]), "{} truth {c}", x.name);
        }
    }
}

/// The logs of the run in memory (`simulate_with_sensors`, seed 7).
fn in_memory(sc: &naxle_core::Scenario) -> naxle_core::SimOutput {
    let suite = sc.sensor_suite(7).unwrap().unwrap();
    simulate_with_sensors(&sc.model, &sc.world, sc.torque_input(), &sc.options, suite).unwrap()
}

/// Every message of the sensor topics has its measurement's time as log time and timestamp;
/// the odometry's poses are those of its log, as `foxglove.PoseInFrame` in `world`.
fn check_messages(path: &std::path::Path, logs: &[SensorLog]) {
    let mut seen: std::collections::BTreeMap<String, usize> = Default::default();
    let odo = logs
        .iter()
        .find(|l| l.kind == SensorKind::Odometry)
        .unwrap();
    let pose_c = odo.channel_index("pose").unwrap();
    visit_messages(path, |topic, ns, m| {
        let Some(name) = topic.strip_prefix("/naxle/sensors/") else {
            return Ok(());
        };
        let (sensor, sub) = name.split_once('/').unwrap_or((name, ""));
        let log = logs.iter().find(|l| l.name == sensor).unwrap();
        let k = seen.entry(topic.to_string()).or_default();
        assert_eq!(ns, time_ns(log.t[*k]), "{topic} #{k}");
        match sub {
            "" => {
                assert_eq!(m["t"].as_f64().unwrap().to_bits(), log.t[*k].to_bits());
                let stamp = m["timestamp"]["sec"].as_u64().unwrap() * 1_000_000_000
                    + m["timestamp"]["nsec"].as_u64().unwrap();
                assert_eq!(stamp, ns);
            }
            "pose" | "truth_pose" => {
                assert_eq!(m["frame_id"], "world");
                let p = if sub == "pose" {
                    odo.value(pose_c, *k)
                } else {
                    odo.truth_at(pose_c, *k)
                };
                let pos = &m["pose"]["position"];
                let x = pos["x"].as_f64().unwrap_or(0.0);
                let y = pos["y"].as_f64().unwrap_or(0.0);
                assert_eq!((x.to_bits(), y.to_bits()), (p[0].to_bits(), p[1].to_bits()));
                let o = &m["pose"]["orientation"];
                let (qz, qw) = (o["z"].as_f64().unwrap_or(0.0), o["w"].as_f64().unwrap());
                let yaw = 2.0 * qz.atan2(qw);
                let d = (yaw - p[2]).rem_euclid(std::f64::consts::TAU);
                assert!(
                    d.min(std::f64::consts::TAU - d) < 1e-12,
                    "{yaw} vs {}",
                    p[2]
                );
            }
            other => panic!("unexpected topic {topic} ({other})"),
        }
        *k += 1;
        Ok(())
    })
    .unwrap();
    for log in logs {
        let topic = format!("/naxle/sensors/{}", log.name);
        assert_eq!(seen.get(&topic).copied().unwrap_or(0), log.len(), "{topic}");
    }
}

#[test]
fn a_recording_streams_every_measurement_bit_for_bit() {
    let (config, sc) = scenario();
    let expected = in_memory(&sc);
    let logs = expected.sensors.clone().unwrap();
    // The scenario has measurements of every kind, and the GNSS has an outage in it.
    let gps = logs.iter().find(|l| l.name == "gps").unwrap();
    assert_eq!(gps.len(), 7);
    assert!(gps.values[1].contains(&0.0) && gps.values[0].iter().any(|x| x.is_nan()));

    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("sensors.mcap");
    let info = RunInfo::from_scenario("sensors", &config).unwrap();
    let suite = sc.sensor_suite(7).unwrap().unwrap();
    let mut recorder = McapRecorder::create_with_sensors(
        &path,
        &sc.model,
        &sc.world,
        info,
        Default::default(),
        suite,
    )
    .unwrap();
    let summary = run(
        &sc.model,
        &sc.world,
        sc.torque_input(),
        &sc.options,
        &mut recorder,
    )
    .unwrap();
    recorder.finish(&summary).unwrap();

    let rec = read_recording(&path).unwrap();
    assert_logs_equal(&rec.sensors, &logs);
    for log in &logs {
        let topic = format!("/naxle/sensors/{}", log.name);
        assert_eq!(rec.count(&topic), log.len() as u64, "{topic}");
        let schema = &rec.topics.iter().find(|t| t.topic == topic).unwrap().schema;
        assert!(schema.starts_with("naxle.") && schema.ends_with("Measurement"));
    }
    assert_eq!(rec.count("/naxle/sensors/odo/pose"), 16);
    assert_eq!(rec.count("/naxle/sensors/odo/truth_pose"), 16);
    let listed = &rec.metadata["sensors"];
    assert_eq!(
        listed[2],
        json!({"name": "odo", "kind": "odometry", "rate": 50.0, "topic": "/naxle/sensors/odo"})
    );
    assert_eq!(listed[3]["rate"], 20.0);
    check_messages(&path, &logs);
    // The samples are those of a recording without sensors.
    assert_eq!(rec.trajectory, expected.trajectory);
}

#[test]
fn a_finished_run_writes_its_logs() {
    let (config, sc) = scenario();
    let out = in_memory(&sc);
    let logs = out.sensors.clone().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("written.mcap");
    let info = RunInfo::from_scenario("sensors", &config).unwrap();
    let run = FinishedRun {
        trajectory: &out.trajectory,
        summary: &out.summary,
        sensors: &logs,
        sensor_configs: &config.sensors,
    };
    write_run(
        &path,
        &sc.model,
        &sc.world,
        info.clone(),
        run,
        Default::default(),
    )
    .unwrap();
    let rec = read_recording(&path).unwrap();
    assert_logs_equal(&rec.sensors, &logs);
    assert_eq!(rec.metadata["sensors"][0]["rate"], 100.0);
    check_messages(&path, &logs);

    // Without configurations the rates are unknown (null); a log that does not fit its
    // widths, or two of one name, are refused.
    let bare = FinishedRun {
        sensor_configs: &[],
        ..run
    };
    write_run(
        &path,
        &sc.model,
        &sc.world,
        info.clone(),
        bare,
        Default::default(),
    )
    .unwrap();
    let rec = read_recording(&path).unwrap();
    assert!(rec.metadata["sensors"][0]["rate"].is_null());
    let mut broken = logs.clone();
    broken[0].values[0].pop();
    let e = write_run(
        dir.path().join("broken.mcap"),
        &sc.model,
        &sc.world,
        info.clone(),
        FinishedRun {
            sensors: &broken,
            ..run
        },
        Default::default(),
    )
    .unwrap_err();
    assert!(e.to_string().contains("sensor log `imu`"), "{e}");
    let twice = [logs[0].clone(), logs[0].clone()];
    let e = write_run(
        dir.path().join("twice.mcap"),
        &sc.model,
        &sc.world,
        info,
        FinishedRun {
            sensors: &twice,
            ..run
        },
        Default::default(),
    )
    .unwrap_err();
    assert!(e.to_string().contains("unique"), "{e}");
}

#[test]
fn a_recording_without_sensors_has_no_sensor_topics() {
    let (mut config, _) = scenario();
    config.sensors.clear();
    config.t_end = 0.02;
    let sc = config.build().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("plain.mcap");
    let info = RunInfo::from_scenario("plain", &config).unwrap();
    let mut recorder = McapRecorder::create(&path, &sc.model, &sc.world, info).unwrap();
    let summary = run(
        &sc.model,
        &sc.world,
        sc.torque_input(),
        &sc.options,
        &mut recorder,
    )
    .unwrap();
    recorder.finish(&summary).unwrap();
    let rec = read_recording(&path).unwrap();
    assert!(rec.sensors.is_empty());
    assert_eq!(rec.metadata["sensors"], json!([]));
    assert!(!rec
        .topics
        .iter()
        .any(|t| t.topic.starts_with("/naxle/sensors")));
}
