//! Does the SDK report a write error? Log to /dev/full.
use foxglove::messages::{FrameTransform, FrameTransforms};
fn main() {
    let ctx = foxglove::Context::new();
    let f = std::fs::OpenOptions::new().write(true).open("/dev/full").unwrap();
    let mcap = ctx.mcap_writer_with_options(mcap::WriteOptions::new().compression(None).compression_threads(0))
        .create(std::io::BufWriter::new(f));
    let mcap = match mcap { Ok(m) => m, Err(e) => { println!("create failed: {e}"); return; } };
    let tf = ctx.channel_builder("/tf").build::<FrameTransforms>();
    for k in 0..20000u64 {
        tf.log_with_time(&FrameTransforms { transforms: vec![FrameTransform::default(); 5] }, k);
    }
    println!("20000 log calls returned (no error visible)");
    println!("flush: {:?}", mcap.flush().map_err(|e| e.to_string()));
    println!("close: {:?}", mcap.close().map(|_| ()).map_err(|e| e.to_string()));
}
