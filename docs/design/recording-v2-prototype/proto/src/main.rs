use foxglove::messages::{FrameTransform, FrameTransforms};
#[derive(foxglove::Encode)]
struct W { a: f64, b: Vec<f64> }
fn main() {
    let ctx = foxglove::Context::new();
    let mcap = ctx.mcap_writer().create_new_buffered_file("/tmp/fox14/min.mcap").unwrap();
    let tf = ctx.channel_builder("/tf").build::<FrameTransforms>();
    let w = ctx.channel_builder("/w").build::<W>();
    tf.log(&FrameTransforms { transforms: vec![FrameTransform::default()] });
    w.log(&W { a: 1.0, b: vec![2.0] });
    mcap.close().unwrap();
}
