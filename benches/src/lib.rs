//! Shared fixtures of the naxle benchmarks (see `benches/benches/*.rs` and
//! `docs/performance.md`).
//!
//! Quick mode: with `NAXLE_BENCH_QUICK=1` in the environment every benchmark group uses few
//! samples and short warm-up and measurement times, so that the whole suite runs in well under two
//! minutes (CI uses it so that the benchmarks cannot rot).

use std::time::Duration;

use criterion::Criterion;
use naxle_core::integrate::OdeSystem;
use naxle_core::{
    equilibrium, forward_dynamics, Data, Model, RobotConfig, Surface, SurfacePatches,
    SuspensionKind, World,
};

/// The axle counts of the scaling benchmarks.
pub const AXLE_COUNTS: [usize; 7] = [1, 2, 4, 8, 16, 32, 64];

/// Whether `NAXLE_BENCH_QUICK` is set to something other than `0` or the empty string.
pub fn quick() -> bool {
    std::env::var("NAXLE_BENCH_QUICK").is_ok_and(|v| !v.is_empty() && v != "0")
}

/// The criterion configuration of every benchmark: the defaults, or few short samples in quick
/// mode. Command-line options (`--quick`, `--sample-size`, filters, …) still apply on top.
pub fn criterion() -> Criterion {
    let c = Criterion::default();
    let c = if quick() {
        c.sample_size(10)
            .warm_up_time(Duration::from_millis(100))
            .measurement_time(Duration::from_millis(300))
            .without_plots()
    } else {
        c
    };
    c.configure_from_args()
}

/// The paper's robot with `n` evenly spaced axles over the paper's wheelbase (`±0.24 m`; one axle
/// sits at `x = 0`). `rigid` selects the rigid suspension; the two-stage suspension needs `n ≥ 2`.
/// The body mass and inertia are the paper's, so the loads per wheel shrink as `n` grows.
pub fn robot_config(n: usize, rigid: bool) -> RobotConfig {
    let mut c = RobotConfig::preset("paper").expect("the paper preset exists");
    c.axles = if n == 1 {
        vec![0.0]
    } else {
        (0..n)
            .map(|i| 0.24 - 0.48 * i as f64 / (n - 1) as f64)
            .collect()
    };
    if rigid {
        c.suspension = SuspensionKind::Rigid;
        if n == 1 {
            // Springs need two distinct axle positions (they carry pitch); a one-axle rigid robot
            // has none, and its held pose comes from the hold alone.
            c.upper = None;
            c.lower = None;
        }
    }
    c
}

/// The model of [`robot_config`].
pub fn robot(n: usize, rigid: bool) -> Model {
    Model::new(&robot_config(n, rigid)).expect("a valid benchmark robot")
}

/// A moving state `(q, v, τ)` with slip on every wheel: the equilibrium pose shifted and tilted,
/// the body translating, turning, heaving and rocking, each wheel spinning at a rate that differs
/// from its rolling speed, the motor joints wound up and the particles moving.
pub fn moving_state(model: &Model) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let w = model.n_wheels;
    let ql = model.q_layout;
    let vl = model.v_layout;
    let mut q =
        equilibrium(model, &naxle_core::Terrain::flat(), 0.3, -0.2, 0.4).expect("an equilibrium");
    if !model.rigid {
        q[2] += 0.002;
        q[3] += 0.01;
        q[4] -= 0.015;
    }
    let mut v = vec![0.0; model.nv];
    if model.rigid {
        v[..3].copy_from_slice(&[0.4, 0.1, 0.5]);
    } else {
        v[..6].copy_from_slice(&[0.4, 0.1, -0.01, 0.05, -0.03, 0.5]);
    }
    let r = model.wheel_radius;
    let mut tau = vec![0.0; w];
    for j in 0..w {
        let side = if j % 2 == 0 { 1.0 } else { -1.0 };
        // Rolling speed 0.4 m/s ± yaw; spin 20-60 % faster (or slower) than rolling.
        let spin = (0.4 + side * 0.07) / r * (1.3 + 0.1 * (j % 3) as f64);
        v[vl.spin + j] = spin;
        v[vl.motor + j] = spin * 1.01;
        q[ql.spin + j] = 0.1 * j as f64;
        q[ql.motor + j] = 0.1 * j as f64 - 1e-3;
        if let Some(off) = vl.height {
            v[off + j] = 0.01 * side;
        }
        tau[j] = 1.0 + 0.5 * side;
    }
    (q, v, tau)
}

/// The robot's ODE `y = (q, v, W_in, W_diss)` of `naxle_core::simulate` (the driver's own is
/// private), built on the public [`forward_dynamics`]: the benchmark system of one RK45 step.
pub struct RobotSystem<'a> {
    /// The robot.
    pub model: &'a Model,
    /// The ground: surface and terrain.
    pub surface: &'a World,
    /// Work space.
    pub data: Data,
    /// Held torques (size `W`).
    pub tau: Vec<f64>,
}

impl OdeSystem for RobotSystem<'_> {
    fn dim(&self) -> usize {
        self.model.nq + self.model.nv + 2
    }

    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) {
        let (nq, nv) = (self.model.nq, self.model.nv);
        let (q, v) = (&y[..nq], &y[nq..nq + nv]);
        match forward_dynamics(self.model, &mut self.data, q, v, &self.tau, self.surface) {
            Ok(vdot) => dy[nq..nq + nv].copy_from_slice(vdot),
            Err(_) => dy.fill(f64::NAN),
        }
        dy[..nq].copy_from_slice(&self.data.qdot);
        let p = &self.data.power;
        dy[nq + nv] = p.input;
        dy[nq + nv + 1] = p.damping - p.traction - p.rolling;
    }
}

/// The trivial system `y' = −y` of a given size: the integrator's own overhead.
pub struct Decay(pub usize);

impl OdeSystem for Decay {
    fn dim(&self) -> usize {
        self.0
    }

    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) {
        for (d, x) in dy.iter_mut().zip(y) {
            *d = -x;
        }
    }
}

/// Ten patches of every region kind around the state of `moving_state` (G at (0.3, −0.2)):
/// nine that no wheel is on (a half-plane whose distance every wheel computes, a polygon, a
/// 50 × 50 friction map, six rectangles and circles metres away) above one under the robot, all
/// on table-model surfaces like the base, so that the comparison is the patches' cost, not
/// another traction model's. `under`: the patch under the robot; a rectangle holding every
/// wheel, or a half-plane through `G` with a 1 m blend, which puts every wheel in its blend
/// band (two contacts per wheel: the worst case).
pub fn ten_patches(base: &Surface, under: serde_json::Value) -> SurfacePatches {
    let index: Vec<Vec<i64>> = (0..50)
        .map(|k| (0..50).map(|i| ((i + 2 * k) % 3) as i64 - 1).collect())
        .collect();
    let far = |kind: &str, x: f64, y: f64| match kind {
        "rectangle" => serde_json::json!({"surface": "ice", "region": {"kind": "rectangle",
            "corners": [x, y, x + 1.0, y + 0.5], "angle_deg": 20.0}}),
        _ => serde_json::json!({"surface": "ice", "region": {"kind": "circle",
            "center": [x, y], "radius": 0.5}}),
    };
    let patches = serde_json::json!([
        {"surface": {"preset": "loose_gravel", "lon_peak": 40.0}, "region": under},
        {"surface": "ice", "region": {"kind": "half_plane", "point": [50.0, 0.0], "normal": [1.0, 0.3]}},
        {"surface": "ice", "region": {"kind": "polygon",
            "points": [[2.6, -0.8], [3.2, -0.7], [3.3, -0.2], [2.9, 0.1], [2.7, -0.3], [2.5, -0.5]]}},
        {"region": {"kind": "grid", "origin": [-6.0, 2.0], "spacing": [0.2, 0.2],
            "surfaces": ["ice", "loose_gravel"], "index": index}},
        far("rectangle", 3.0, 1.0), far("circle", -3.0, 1.0), far("rectangle", 2.0, -4.0),
        far("circle", -4.0, -3.0), far("rectangle", 5.0, 0.0), far("circle", 0.0, 4.0)
    ]);
    SurfacePatches::from_json_value(&patches, base, "patches").expect("patches")
}

/// The two patched worlds of the benchmarks over `base`: [`ten_patches`] with the robot on the
/// rectangle (every wheel on one surface), and with the robot in the 1 m blend of the half-plane.
pub fn patch_worlds(base: &Surface) -> [World; 2] {
    let on = ten_patches(
        base,
        serde_json::json!({"kind": "rectangle", "corners": [-5.0, -5.0, 5.0, 5.0]}),
    );
    let mut blends = ten_patches(
        base,
        serde_json::json!({"kind": "half_plane", "point": [0.3, -0.2], "normal": [1.0, 0.2]}),
    )
    .config()
    .to_vec();
    blends[0].blend = 1.0;
    let blends = SurfacePatches::new(&blends, base, "patches").expect("patches");
    [
        World::flat(base.clone()).with_patches(on),
        World::flat(base.clone()).with_patches(blends),
    ]
}

/// Keeps the last sample's pose `(x, y, yaw)`: the end pose of a run, for the accuracy
/// studies (`examples/accuracy_cost.rs`, `examples/kink_events.rs`).
pub struct LastPose {
    /// Index of the yaw in `q` (5, or 2 for the rigid variant).
    pub yaw: usize,
    /// The last sample's `(x, y, yaw)` (NaN before the first).
    pub pose: [f64; 3],
}

impl LastPose {
    /// For runs of `model`.
    pub fn new(model: &Model) -> LastPose {
        LastPose {
            yaw: if model.rigid { 2 } else { 5 },
            pose: [f64::NAN; 3],
        }
    }
}

impl naxle_core::SampleObserver for LastPose {
    fn on_sample(&mut self, s: &naxle_core::Sample<'_>) -> std::ops::ControlFlow<()> {
        self.pose = [s.q[0], s.q[1], s.q[self.yaw]];
        std::ops::ControlFlow::Continue(())
    }
}

/// The cases of the accuracy studies: a scenario preset by name, or `straight-asphalt`, the paper
/// robot from rest on dry asphalt with 0.5 N·m on every wheel for 10 s.
///
/// # Errors
/// An unknown preset name.
pub fn accuracy_case(name: &str) -> Result<naxle_core::Scenario, Box<dyn std::error::Error>> {
    use naxle_core::{ScenarioConfig, ScenarioInput, TorqueSchedule};
    if name != "straight-asphalt" {
        return Ok(ScenarioConfig::preset(name)?.build()?);
    }
    let mut sc = ScenarioConfig::preset("paper-case1")?.build()?;
    sc.world = World::flat(Surface::preset("dry_asphalt")?);
    let w = sc.model.n_wheels;
    sc.input = ScenarioInput::Schedule(TorqueSchedule::new(vec![(0.0, vec![0.5; w])], w)?);
    sc.options.t_end = 10.0;
    Ok(sc)
}

/// Discards every sample (the observer of the runs "without recording").
pub struct NoOp;

impl naxle_core::SampleObserver for NoOp {
    fn on_sample(&mut self, sample: &naxle_core::Sample<'_>) -> std::ops::ControlFlow<()> {
        std::hint::black_box(sample.t);
        std::ops::ControlFlow::Continue(())
    }
}

/// Runs the scenario `sc` (built from `config`) recorded to an MCAP file at `path` with
/// `options`, and finishes the file: the recorded run of the recording benchmarks.
pub fn record_run(
    path: &std::path::Path,
    config: &naxle_core::ScenarioConfig,
    sc: &naxle_core::Scenario,
    options: naxle_mcap::RecordOptions,
) -> Result<std::path::PathBuf, Box<dyn std::error::Error>> {
    let info = naxle_mcap::RunInfo::from_scenario("paper-case1", config)?;
    let mut rec = naxle_mcap::McapRecorder::create_with(path, &sc.model, &sc.world, info, options)?;
    let summary = naxle_core::run(
        &sc.model,
        &sc.world,
        sc.torque_input(),
        &sc.options,
        &mut rec,
    )?;
    if let Some(e) = &summary.error {
        return Err(e.to_string().into());
    }
    Ok(rec.finish(&summary)?)
}
