//! Snippet (b): the static scene once (frame-locked body/wheels + ground), a path trail and
//! force arrows at <= 50 Hz, PoseInFrame; written with the SDK. Checked by verify.py.

use foxglove::messages::{
    line_primitive, ArrowPrimitive, Color, CubePrimitive, CylinderPrimitive, Duration,
    FrameTransform, FrameTransforms, LinePrimitive, Point3, Pose, PoseInFrame, Quaternion,
    SceneEntity, SceneUpdate, Timestamp, TriangleListPrimitive, Vector3,
};

fn pose(x: f64, y: f64, z: f64, q: Quaternion) -> Option<Pose> {
    Some(Pose { position: Some(Vector3 { x, y, z }), orientation: Some(q) })
}
const ID: Quaternion = Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 1.0 };
fn rgba(r: f64, g: f64, b: f64, a: f64) -> Option<Color> {
    Some(Color { r, g, b, a })
}

fn main() {
    let path = std::env::args().nth(1).unwrap_or_else(|| "/tmp/fox14/out/scene.mcap".into());
    let _ = std::fs::remove_file(&path);
    let ctx = foxglove::Context::new();
    let opts = mcap::WriteOptions::new().compression(Some(mcap::Compression::Zstd)).compression_threads(0);
    let mcap = ctx.mcap_writer_with_options(opts).create_new_buffered_file(&path).unwrap();
    let scene = ctx.channel_builder("/scene").build::<SceneUpdate>();
    let tf = ctx.channel_builder("/tf").build::<FrameTransforms>();
    let trail = ctx.channel_builder("/naxle/trail").build::<SceneUpdate>();
    let pose_ch = ctx.channel_builder("/naxle/pose").build::<PoseInFrame>();

    // Static scene, once, at t = 0: entities in moving frames, frame_locked = true, lifetime 0
    // (= forever). Ground: a 2-triangle plane in "world" (a terrain mesh the same way).
    let t0 = Timestamp::new(0, 0);
    let body = SceneEntity {
        timestamp: Some(t0),
        frame_id: "base_link".into(),
        id: "body".into(),
        lifetime: Some(Duration::new(0, 0)),
        frame_locked: true,
        cubes: vec![CubePrimitive {
            pose: pose(0.0, 0.0, 0.0, ID),
            size: Some(Vector3 { x: 0.56, y: 0.266, z: 0.06 }),
            color: rgba(0.2, 0.45, 0.8, 0.8),
        }],
        ..Default::default()
    };
    let wheels = (0..4).map(|j| SceneEntity {
        timestamp: Some(t0),
        frame_id: format!("wheel_{j}"),
        id: format!("wheel_{j}"),
        frame_locked: true,
        // cylinder axis is z: rotate 90 deg about x so it lies along the wheel axle (y)
        cylinders: vec![CylinderPrimitive {
            pose: pose(0.0, 0.0, 0.0, Quaternion { x: std::f64::consts::FRAC_1_SQRT_2, y: 0.0, z: 0.0, w: std::f64::consts::FRAC_1_SQRT_2 }),
            size: Some(Vector3 { x: 0.2, y: 0.2, z: 0.06 }),
            bottom_scale: 1.0,
            top_scale: 1.0,
            color: rgba(0.1, 0.1, 0.1, 1.0),
        }],
        ..Default::default()
    });
    let p = |x, y| Point3 { x, y, z: 0.0 };
    let ground = SceneEntity {
        timestamp: Some(t0),
        frame_id: "world".into(),
        id: "ground".into(),
        triangles: vec![TriangleListPrimitive {
            pose: pose(0.0, 0.0, 0.0, ID),
            points: vec![p(-5.0, -5.0), p(5.0, -5.0), p(5.0, 5.0), p(-5.0, 5.0)],
            indices: vec![0, 1, 2, 0, 2, 3],
            color: rgba(0.5, 0.52, 0.45, 1.0),
            ..Default::default()
        }],
        ..Default::default()
    };
    let mut entities = vec![body, ground];
    entities.extend(wheels);
    scene.log_with_time(&SceneUpdate { deletions: vec![], entities }, 0u64);

    let mut points = vec![];
    for k in 0..1000u64 {
        let ns = k * 1_000_000; // 1 ms samples
        let t = k as f64 * 1e-3;
        let (x, y, yaw) = (t, 0.2 * t * t, 0.4 * t);
        let q = Quaternion { x: 0.0, y: 0.0, z: (0.5 * yaw).sin(), w: (0.5 * yaw).cos() };
        let stamp = Timestamp::new(0, ns as u32);
        let mut transforms = vec![FrameTransform {
            timestamp: Some(stamp),
            parent_frame_id: "world".into(),
            child_frame_id: "base_link".into(),
            translation: Some(Vector3 { x, y, z: 0.1 }),
            rotation: Some(q),
        }];
        transforms.extend((0..4).map(|j| FrameTransform {
            timestamp: Some(stamp),
            parent_frame_id: "base_link".into(),
            child_frame_id: format!("wheel_{j}"),
            translation: Some(Vector3 { x: if j < 2 { 0.24 } else { -0.24 }, y: if j % 2 == 0 { -0.145 } else { 0.145 }, z: 0.0 }),
            rotation: Some(Quaternion { x: 0.0, y: (5.0 * t).sin(), z: 0.0, w: (5.0 * t).cos() }),
        }));
        // one FrameTransforms per sample (1 + W transforms)
        tf.log_with_time(&FrameTransforms { transforms }, ns);
        points.push(Point3 { x, y, z: 0.0 });
        if k % 20 == 0 {
            // <= 50 Hz: the path of G so far (replaces the entity with the same id) + force arrows
            let trail_entity = SceneEntity {
                timestamp: Some(stamp),
                frame_id: "world".into(),
                id: "trail".into(),
                lines: vec![LinePrimitive {
                    r#type: line_primitive::Type::LineStrip as i32,
                    pose: pose(0.0, 0.0, 0.0, ID),
                    thickness: 2.0,
                    scale_invariant: true,
                    points: points.clone(),
                    color: rgba(1.0, 0.6, 0.1, 1.0),
                    ..Default::default()
                }],
                ..Default::default()
            };
            let forces = SceneEntity {
                timestamp: Some(stamp),
                frame_id: "base_link".into(),
                id: "forces".into(),
                frame_locked: true,
                arrows: (0..4)
                    .map(|j| ArrowPrimitive {
                        pose: pose(if j < 2 { 0.24 } else { -0.24 }, if j % 2 == 0 { -0.145 } else { 0.145 }, -0.1, ID),
                        shaft_length: 0.1 + 0.05 * (t + j as f64).sin().abs(),
                        shaft_diameter: 0.01,
                        head_length: 0.03,
                        head_diameter: 0.02,
                        color: rgba(0.9, 0.1, 0.1, 1.0),
                    })
                    .collect(),
                ..Default::default()
            };
            trail.log_with_time(&SceneUpdate { deletions: vec![], entities: vec![trail_entity, forces] }, ns);
            pose_ch.log_with_time(&PoseInFrame { timestamp: Some(stamp), frame_id: "world".into(), pose: pose(x, y, 0.1, q) }, ns);
        }
    }
    mcap.close().unwrap();
    println!("wrote {path}");
}
