//! `naxle run --live`: a Foxglove WebSocket client connects, subscribes to `/tf` and receives
//! the run while it is recorded; the file still gets every sample.

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use prost::Message as _;
use serde_json::{json, Value};
use tungstenite::client::IntoClientRequest;

#[test]
fn a_foxglove_client_receives_tf_while_the_run_records() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("live.mcap");
    // 1 s of simulated time at 1x real time: the client has the whole second to subscribe.
    let mut child = Command::new(env!("CARGO_BIN_EXE_naxle"))
        .args([
            "run",
            "--preset",
            "paper-case1",
            "--t-end",
            "1",
            "--dt-out",
            "0.01",
        ])
        .args(["--live", "--port", "0", "--realtime", "1", "-q", "-o"])
        .arg(&out)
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
    let (mut ws, response) = tungstenite::connect(request).unwrap();
    assert_eq!(
        response.headers()["sec-websocket-protocol"],
        "foxglove.sdk.v1"
    );
    // serverInfo, then the advertisement of every channel.
    let mut tf = None;
    let mut topics = Vec::new();
    let deadline = Instant::now() + Duration::from_secs(30);
    while tf.is_none() && Instant::now() < deadline {
        if let tungstenite::Message::Text(text) = ws.read().unwrap() {
            let v: Value = serde_json::from_str(&text).unwrap();
            if v["op"] == "advertise" {
                for c in v["channels"].as_array().unwrap() {
                    topics.push(c["topic"].as_str().unwrap().to_string());
                    if c["topic"] == "/tf" {
                        assert_eq!(c["encoding"], "protobuf");
                        assert_eq!(c["schemaName"], "foxglove.FrameTransforms");
                        tf = c["id"].as_u64();
                    }
                }
            }
        }
    }
    assert!(topics.iter().any(|t| t == "/naxle/wheels"), "{topics:?}");
    let subscribe =
        json!({ "op": "subscribe", "subscriptions": [{ "id": 7, "channelId": tf.unwrap() }] });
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
