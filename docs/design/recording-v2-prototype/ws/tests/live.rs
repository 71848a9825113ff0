//! A minimal foxglove WebSocket client (sync tungstenite): subscribe to /tf, receive messages.

use std::sync::mpsc;

use prost::Message as _;
use serde_json::{json, Value};
use tungstenite::client::IntoClientRequest;
use tungstenite::Message;

#[test]
fn a_client_subscribes_and_receives_tf() {
    let dir = std::env::temp_dir().join(format!("fox14-live-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("live.mcap");
    let (port_tx, port_rx) = mpsc::channel::<u16>();
    let (sub_tx, sub_rx) = mpsc::channel::<()>();
    let client = std::thread::spawn(move || {
        let port = port_rx.recv().unwrap();
        let mut req = format!("ws://127.0.0.1:{port}").into_client_request().unwrap();
        // The SDK 0.30 server negotiates only `foxglove.sdk.v1` / `foxglove.sdk.v1.1`.
        req.headers_mut()
            .insert("Sec-WebSocket-Protocol", "foxglove.sdk.v1".parse().unwrap());
        let (mut ws, resp) = tungstenite::connect(req).unwrap();
        assert_eq!(resp.headers()["sec-websocket-protocol"], "foxglove.sdk.v1");
        // 1. serverInfo, 2. advertise (JSON text frames)
        let mut tf_channel = None;
        while tf_channel.is_none() {
            if let Message::Text(text) = ws.read().unwrap() {
                let v: Value = serde_json::from_str(&text).unwrap();
                eprintln!("server: {}", &text[..text.len().min(300)]);
                if v["op"] == "advertise" {
                    for c in v["channels"].as_array().unwrap() {
                        if c["topic"] == "/tf" {
                            assert_eq!(c["encoding"], "protobuf");
                            assert_eq!(c["schemaName"], "foxglove.FrameTransforms");
                            tf_channel = Some(c["id"].as_u64().unwrap());
                        }
                    }
                }
            }
        }
        // 3. subscribe
        let sub = json!({"op": "subscribe", "subscriptions": [{"id": 7, "channelId": tf_channel.unwrap()}]});
        ws.send(Message::Text(sub.to_string().into())).unwrap();
        sub_tx.send(()).unwrap();
        // 4. binary MessageData frames: opcode 0x01, u32 LE subscription id, u64 LE log time (ns), payload
        let mut got = vec![];
        while got.len() < 10 {
            if let Message::Binary(b) = ws.read().unwrap() {
                assert_eq!(b[0], 0x01);
                let sub_id = u32::from_le_bytes(b[1..5].try_into().unwrap());
                let log_time = u64::from_le_bytes(b[5..13].try_into().unwrap());
                assert_eq!(sub_id, 7);
                let msg = foxglove::messages::FrameTransforms::decode(&b[13..]).unwrap();
                got.push((log_time, msg.transforms[0].translation.unwrap().x));
            }
        }
        ws.close(None).ok();
        got
    });
    // The server tells us when the subscription is in place (no sleeps, no race).
    struct OnSubscribe(std::sync::Mutex<mpsc::Sender<String>>);
    impl foxglove::websocket::ServerListener for OnSubscribe {
        fn on_subscribe(&self, _client: foxglove::websocket::Client, channel: foxglove::websocket::ChannelView) {
            self.0.lock().unwrap().send(channel.topic().to_string()).unwrap();
        }
    }
    let (subscribed_tx, subscribed_rx) = mpsc::channel();
    let listener = std::sync::Arc::new(OnSubscribe(std::sync::Mutex::new(subscribed_tx)));
    fox14_ws::live_run(path.to_str().unwrap(), 0, 200, 1e-3, Some(1.0), Some(listener), |port| {
        port_tx.send(port).unwrap();
        sub_rx.recv().unwrap();
        assert_eq!(subscribed_rx.recv().unwrap(), "/tf");
    })
    .unwrap();
    let got = client.join().unwrap();
    eprintln!("received {} /tf messages, first {:?}", got.len(), got[0]);
    assert!(got.windows(2).all(|w| w[1].0 > w[0].0));
    assert!((got[0].1 - got[0].0 as f64 * 1e-9).abs() < 1e-12);
    let bytes = std::fs::read(&path).unwrap();
    let n = mcap::MessageStream::new(&bytes).unwrap().count();
    assert_eq!(n, 400, "the file got every sample while the live view ran");
}
