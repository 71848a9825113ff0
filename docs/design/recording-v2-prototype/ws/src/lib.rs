//! A live run: one Context with both an MCAP sink and a WebSocket server sink.

use std::fs::File;
use std::io::BufWriter;
use std::time::{Duration, Instant};

use foxglove::messages::{FrameTransform, FrameTransforms, Quaternion, Timestamp, Vector3};

#[derive(foxglove::Encode, Clone, Default)]
pub struct State {
    pub timestamp: Timestamp,
    pub t: f64,
    pub q: Vec<f64>,
}

/// Serves `n` samples on `port` (0 = any free port) while recording them to `path`, paced at
/// `realtime` x real time (`None`: as fast as possible). `ready` is called with the bound port
/// and must return once the caller is ready to receive (a test waits for its subscription).
pub fn live_run(
    path: &str,
    port: u16,
    n: usize,
    dt: f64,
    realtime: Option<f64>,
    listener: Option<std::sync::Arc<dyn foxglove::websocket::ServerListener>>,
    ready: impl FnOnce(u16),
) -> Result<(), foxglove::FoxgloveError> {
    let ctx = foxglove::Context::new();
    let mcap = ctx
        .mcap_writer_with_options(mcap::WriteOptions::new().compression_threads(0))
        .create(BufWriter::new(File::create(path)?))?;
    let mut builder = ctx.websocket_server().name("naxle").bind("127.0.0.1", port);
    if let Some(l) = listener {
        builder = builder.listener(l);
    }
    let server = builder
        // the SDK spawns its own multi-thread tokio runtime for start_blocking (one worker per
        // core); pass `.tokio_runtime(&handle)` (doc-hidden) to use a smaller one.
        .start_blocking()?;
    let tf = ctx.channel_builder("/tf").build::<FrameTransforms>();
    let state = ctx.channel_builder("/naxle/state").build::<State>();
    ready(server.port());
    let t0 = Instant::now();
    for k in 0..n {
        let t = k as f64 * dt;
        let ns = (t * 1e9).round() as u64;
        let stamp = Timestamp::new((ns / 1_000_000_000) as u32, (ns % 1_000_000_000) as u32);
        tf.log_with_time(
            &FrameTransforms {
                transforms: vec![FrameTransform {
                    timestamp: Some(stamp),
                    parent_frame_id: "world".into(),
                    child_frame_id: "base_link".into(),
                    translation: Some(Vector3 { x: t, y: 0.0, z: 0.1 }),
                    rotation: Some(Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 1.0 }),
                }],
            },
            ns,
        );
        state.log_with_time(&State { timestamp: stamp, t, q: vec![t, 2.0 * t] }, ns);
        if let Some(f) = realtime {
            // pace: sample k is due at t / f of wall time after the start
            let due = Duration::from_secs_f64(t / f);
            if let Some(wait) = due.checked_sub(t0.elapsed()) {
                std::thread::sleep(wait);
            }
        }
    }
    mcap.close()?;
    server.stop().wait_blocking();
    Ok(())
}
