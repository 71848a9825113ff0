//! `naxle run --live`: a Foxglove WebSocket client connects, subscribes to `/tf` and receives
//! the run while it is recorded; the file still gets every sample.

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use prost::Message as _;
use serde_json::{json, Value};
use tungstenite::client::IntoClientRequest;

type Socket = tungstenite::WebSocket<tungstenite::stream::MaybeTlsStream<std::net::TcpStream>>;

/// Starts `naxle run ARGS --live --port 0 --realtime 1 -q -o OUT` and connects to its live view
/// as Foxglove does.
fn start_live(args: &[&str], out: &std::path::Path) -> (std::process::Child, Socket) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_naxle"))
        .args(args)
        .args(["--live", "--port", "0", "--realtime", "1", "-q", "-o"])
        .arg(out)
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stderr = BufReader::new(child.stderr.take().unwrap());
    let mut line = String::new();
    stderr.read_line(&mut line).unwrap();
    let port: u16 = line
        .split("ws://127.0.0.1:")
        .nth(1)
        .and_then(|rest| rest.split_whitespace().next())
        .and_then(|p| p.parse().ok())
        .unwrap_or_else(|| panic!("no address in {line:?}"));
    assert_ne!(port, 0);

    let mut request = format!("ws://127.0.0.1:{port}")
        .into_client_request()
        .unwrap();
    // Foxglove's SDK server speaks `foxglove.sdk.v1`.
    request
        .headers_mut()
        .insert("Sec-WebSocket-Protocol", "foxglove.sdk.v1".parse().unwrap());
    let (ws, response) = tungstenite::connect(request).unwrap();
    assert_eq!(
        response.headers()["sec-websocket-protocol"],
        "foxglove.sdk.v1"
    );
    (child, ws)
}

/// Reads the advertisements (one channel each, in no set order) until every topic of `wanted`
/// is advertised: the channel id and schema name of each.
fn advertised(ws: &mut Socket, wanted: &[&str], deadline: Instant) -> Vec<(u64, String)> {
    let mut found: Vec<Option<(u64, String)>> = vec![None; wanted.len()];
    let mut topics = Vec::new();
    while found.iter().any(Option::is_none) && Instant::now() < deadline {
        if let tungstenite::Message::Text(text) = ws.read().unwrap() {
            let v: Value = serde_json::from_str(&text).unwrap();
            if v["op"] == "advertise" {
                for c in v["channels"].as_array().unwrap() {
                    let topic = c["topic"].as_str().unwrap();
                    topics.push(topic.to_string());
                    if let Some(k) = wanted.iter().position(|w| *w == topic) {
                        assert_eq!(c["encoding"], "protobuf");
                        let schema = c["schemaName"].as_str().unwrap().to_string();
                        found[k] = Some((c["id"].as_u64().unwrap(), schema));
                    }
                }
            }
        }
    }
    // The exact record is the file's, not the viewer's.
    assert!(
        !topics.iter().any(|t| t == naxle_mcap::TRAJECTORY_TOPIC),
        "{topics:?}"
    );
    found
        .into_iter()
        .zip(wanted)
        .map(|(f, w)| f.unwrap_or_else(|| panic!("{w} was not advertised: {topics:?}")))
        .collect()
}

#[test]
fn a_foxglove_client_receives_tf_while_the_run_records() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("live.mcap");
    // 1 s of simulated time at 1x real time: the client has the whole second to subscribe.
    let (mut child, mut ws) = start_live(
        &[
            "run",
            "--preset",
            "paper-case1",
            "--t-end",
            "1",
            "--dt-out",
            "0.01",
        ],
        &out,
    );
    // serverInfo, then the advertisement of every channel.
    let deadline = Instant::now() + Duration::from_secs(30);
    let channels = advertised(&mut ws, &["/tf", "/naxle/wheels"], deadline);
    let (tf, schema) = channels[0].clone();
    assert_eq!(schema, "foxglove.FrameTransforms");
    let subscribe = json!({ "op": "subscribe", "subscriptions": [{ "id": 7, "channelId": tf }] });
    ws.send(tungstenite::Message::Text(subscribe.to_string().into()))
        .unwrap();
    // Binary frames: 0x01, u32 subscription id, u64 log time [ns], the protobuf message.
    let mut got = Vec::new();
    while got.len() < 5 && Instant::now() < deadline {
        if let tungstenite::Message::Binary(b) = ws.read().unwrap() {
            assert_eq!(b[0], 0x01);
            assert_eq!(u32::from_le_bytes(b[1..5].try_into().unwrap()), 7);
            let log_time = u64::from_le_bytes(b[5..13].try_into().unwrap());
            let msg = foxglove::messages::FrameTransforms::decode(&b[13..]).unwrap();
            assert_eq!(msg.transforms.len(), 5);
            assert_eq!(msg.transforms[0].child_frame_id, "base_link");
            got.push((log_time, msg.transforms[0].translation.unwrap().x));
        }
    }
    let _ = ws.close(None);
    assert!(got.len() >= 5, "{} /tf messages", got.len());
    assert!(got.windows(2).all(|w| w[1].0 > w[0].0), "{got:?}");
    let status = child.wait().unwrap();
    assert!(status.success(), "{status:?}");
    let rec = naxle_mcap::read_recording(&out).unwrap();
    assert_eq!(rec.len(), 101, "the file has every sample");
    // What the client received is what the file holds at those times.
    for (ns, x) in got {
        let k = (ns / 10_000_000) as usize;
        assert_eq!(rec.trajectory.q[k * rec.trajectory.nq], x);
    }
}

#[test]
fn a_foxglove_client_receives_the_odometry_pose_of_the_sensor_tables() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sensors.mcap");
    let scenario = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../examples/square_gravel_sensors.toml"
    );
    let (mut child, mut ws) = start_live(&["run", scenario, "--t-end", "1"], &out);
    let deadline = Instant::now() + Duration::from_secs(30);
    let topic = "/naxle/sensors/odo/pose";
    let channels = advertised(&mut ws, &[topic, "/naxle/sensors/imu"], deadline);
    let (id, schema) = channels[0].clone();
    assert_eq!(schema, "foxglove.PoseInFrame");
    assert_eq!(channels[1].1, "naxle.ImuMeasurement");
    let subscribe = json!({ "op": "subscribe", "subscriptions": [{ "id": 3, "channelId": id }] });
    ws.send(tungstenite::Message::Text(subscribe.to_string().into()))
        .unwrap();
    let mut got = Vec::new();
    while got.len() < 5 && Instant::now() < deadline {
        if let tungstenite::Message::Binary(b) = ws.read().unwrap() {
            assert_eq!(u32::from_le_bytes(b[1..5].try_into().unwrap()), 3);
            let log_time = u64::from_le_bytes(b[5..13].try_into().unwrap());
            let msg = foxglove::messages::PoseInFrame::decode(&b[13..]).unwrap();
            assert_eq!(msg.frame_id, "world");
            got.push((log_time, msg.pose.unwrap().position.unwrap().x));
        }
    }
    let _ = ws.close(None);
    assert!(got.len() >= 5, "{} poses", got.len());
    assert!(child.wait().unwrap().success());
    // What the client received is the odometry of the file (100 Hz: one pose per 10 ms).
    let rec = naxle_mcap::read_recording(&out).unwrap();
    let odo = rec.sensors.iter().find(|l| l.name == "odo").unwrap();
    assert_eq!(odo.len(), 101);
    let pose = odo.channel_index("pose").unwrap();
    for (ns, x) in got {
        let k = (ns / 10_000_000) as usize;
        assert_eq!(odo.value(pose, k)[0], x, "at {ns} ns");
    }
}
