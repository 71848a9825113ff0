//! Simulated sensors and wheel odometry: zero noise is the ground truth, the noise statistics
//! match their parameters (white-noise density from the Allan deviation at the sample period,
//! the bias random walk from the variance growth), seeds reproduce streams, the accelerometer
//! reads +g up at rest, odometry is exact on a no-slip straight run and drifts more on ice than
//! on gravel, and every invalid configuration names its field.

// The counting global allocator of `stepping_with_sensors_allocates_nothing` needs
// `unsafe impl GlobalAlloc`.
#![allow(unsafe_code)]

use naxle_core::{
    simulate_with_sensors, Energy, Model, NaxleError, Power, Sample, ScenarioConfig, SensorConfig,
    SensorLog, SensorSuite, Sim, SimOptions, SolverSettings, Surface, TorqueInput, TorqueSchedule,
    WheelOutputs, World,
};

fn sensors(value: serde_json::Value) -> Vec<SensorConfig> {
    SensorConfig::list_from_json(value, "sensor").unwrap()
}

fn paper() -> Model {
    Model::preset("paper").unwrap()
}

fn gravel() -> World {
    World::flat(Surface::preset("loose_gravel").unwrap())
}

fn ideal_suite() -> serde_json::Value {
    serde_json::json!([
        {"kind": "imu", "name": "imu", "rate": 100.0, "position": [0.1, -0.05, 0.02]},
        {"kind": "encoders", "name": "enc", "rate": 100.0},
        {"kind": "motor_torque", "name": "torque", "rate": 50.0},
        {"kind": "gnss", "name": "gps", "rate": 10.0, "position": [0.0, 0.0, 0.1]},
        {"kind": "odometry", "name": "odo", "encoders": "enc"}
    ])
}

fn assert_exact(log: &SensorLog) {
    assert!(!log.is_empty(), "{} has no measurement", log.name);
    for c in 0..log.widths.len() {
        assert_eq!(
            log.values[c],
            log.truth[c],
            "{}.{}",
            log.name,
            log.channels()[c].name
        );
    }
}

/// With every noise parameter zero (and ideal encoders, no outage) a measurement is its truth,
/// bit for bit, through the run driver and through the stepping simulator.
#[test]
fn zero_noise_is_ground_truth() {
    let model = paper();
    let configs = sensors(ideal_suite());
    let suite = SensorSuite::new(&configs, model.clone(), 3).unwrap();
    let schedule = TorqueSchedule::new(vec![(0.0, vec![0.8, 1.2, 0.8, 1.2])], 4).unwrap();
    let mut options = SimOptions::new(1.0);
    options.solver.dt_out = 0.01;
    let out = simulate_with_sensors(
        &model,
        &gravel(),
        TorqueInput::Schedule(&schedule),
        &options,
        suite,
    )
    .unwrap();
    assert!(out.summary.error.is_none());
    let logs = out.sensors.unwrap();
    assert_eq!(logs.len(), 5);
    for log in &logs[..4] {
        assert_exact(log);
    }
    // Rates: 100 Hz over [0, 1] s is 101 measurements, 50 Hz 51, 10 Hz 11, at exactly k / rate.
    assert_eq!(logs[0].len(), 101);
    assert_eq!(logs[2].len(), 51);
    assert_eq!(logs[3].len(), 11);
    for (k, t) in logs[3].t.iter().enumerate() {
        assert!((t - k as f64 * 0.1).abs() < 1e-12, "{k}: {t}");
    }
    // The robot turns: the gyro's z channel is not trivially zero.
    let last = logs[0].len() - 1;
    assert!(logs[0].value(1, last)[2].abs() > 1e-3);
    // Shapes: per-wheel channels have W columns.
    assert_eq!(logs[1].widths, vec![4, 4]);
    assert_eq!(logs[1].values[0].len(), 101 * 4);

    let suite = SensorSuite::new(&configs, model.clone(), 3).unwrap();
    let mut sim = Sim::new(model, gravel(), SolverSettings::default(), 0.01)
        .unwrap()
        .with_sensors(suite)
        .unwrap();
    for _ in 0..20 {
        sim.step(&[0.8, 1.2, 0.8, 1.2]).unwrap();
        for log in sim.sensors().unwrap().logs().take(4) {
            assert!(log.len() <= 1);
            if !log.is_empty() {
                assert_exact(log);
            }
        }
    }
    // The latest measurement of the 10 Hz GNSS is that of t = 0.2.
    let gps = sim.sensors().unwrap().log("gps").unwrap();
    assert_eq!(gps.t, vec![0.2]);
}

/// The robot at rest at its equilibrium, zero torques, stepped at 1 ms.
fn resting_sim(suite: SensorSuite) -> Sim {
    Sim::new(paper(), gravel(), SolverSettings::default(), 0.001)
        .unwrap()
        .with_sensors(suite)
        .unwrap()
}

/// Allan deviation at `τ₀ = 1 / rate` of each of the 3 axes: `√(½ ⟨(y_{k+1} − y_k)²⟩)`.
fn allan(rows: &[[f64; 3]]) -> [f64; 3] {
    let mut out = [0.0; 3];
    for (i, o) in out.iter_mut().enumerate() {
        let n = rows.len() - 1;
        let s: f64 = rows.windows(2).map(|w| (w[1][i] - w[0][i]).powi(2)).sum();
        *o = (0.5 * s / n as f64).sqrt();
    }
    out
}

/// On a stationary robot (checked: it does not move), the white-noise densities estimated from
/// the Allan deviation at `τ₀ = 1 ms` (`N = σ_A(τ₀) √τ₀`) of 20 000 raw readings are within 10 %
/// of the configured ones; the accelerometer reads +g along body `z` (up).
#[test]
fn imu_noise_density_on_a_resting_robot() {
    let (na, ng) = (0.004, 0.0007);
    let configs = sensors(serde_json::json!([{
        "kind": "imu", "name": "imu", "rate": 1000.0,
        "accel_noise_density": na, "gyro_noise_density": ng
    }]));
    let mut sim = resting_sim(SensorSuite::new(&configs, paper(), 11).unwrap());
    let q0 = sim.q().to_vec();
    let n = 20_000;
    let (mut accel, mut gyro) = (Vec::with_capacity(n), Vec::with_capacity(n));
    let mut truth_accel = [0.0; 3];
    for _ in 0..n {
        sim.step(&[0.0; 4]).unwrap();
        let log = sim.sensors().unwrap().log("imu").unwrap();
        let a = log.value(0, 0);
        let g = log.value(1, 0);
        accel.push([a[0], a[1], a[2]]);
        gyro.push([g[0], g[1], g[2]]);
        truth_accel.copy_from_slice(log.truth_at(0, 0));
    }
    let moved = sim
        .q()
        .iter()
        .zip(&q0)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(moved < 1e-9, "the resting robot moved by {moved}");
    let g = sim.model().gravity;
    assert!((truth_accel[2] - g).abs() < 1e-6 * g, "{truth_accel:?}");
    assert!(truth_accel[0].abs() < 1e-6 && truth_accel[1].abs() < 1e-6);
    let tau0: f64 = 0.001;
    for (rows, density, what) in [(&accel, na, "accel"), (&gyro, ng, "gyro")] {
        for (axis, sigma) in allan(rows).iter().enumerate() {
            let ratio = sigma * tau0.sqrt() / density;
            println!("{what}[{axis}]: measured / configured noise density = {ratio:.4}");
            assert!((ratio - 1.0).abs() < 0.1, "{what}[{axis}]: ratio {ratio}");
        }
    }
}

/// A stationary sample (robot at rest at its equilibrium) at time `t`.
fn rest_sample<'a>(q: &'a [f64], zeros: &'a [f64], wheels: &'a WheelOutputs, t: f64) -> Sample<'a> {
    Sample {
        t,
        q,
        v: zeros,
        vdot: zeros,
        tau: &zeros[..4],
        wheels,
        energy: Energy::default(),
        power: Power::default(),
        input_work: 0.0,
        dissipated: 0.0,
    }
}

/// The bias random walk `K` grows the bias variance as `K² t`: over 300 seeds × 3 axes the
/// variances of the accelerometer and gyro biases after 0.25 s and 1 s are within 15 % of
/// `K² t` (fed synthetic stationary samples at 1 kHz; no white noise).
#[test]
fn bias_random_walk_variance_grows_linearly() {
    let model = paper();
    let (ka, kg) = (0.02, 0.003);
    let configs = sensors(serde_json::json!([{
        "kind": "imu", "name": "imu", "rate": 1000.0,
        "accel_bias_random_walk": ka, "gyro_bias_random_walk": kg
    }]));
    let q = naxle_core::equilibrium(&model, &naxle_core::Terrain::flat(), 0.0, 0.0, 0.0).unwrap();
    let zeros = vec![0.0; model.nv];
    let wheels = WheelOutputs::default();
    let mut suite = SensorSuite::new(&configs, model.clone(), 0).unwrap();
    let mut sums = [[0.0; 2]; 2]; // [time][accel, gyro] sum of squared biases
    let seeds = 300;
    for seed in 0..seeds {
        suite.reseed(seed);
        for k in 0..=1000 {
            let t = k as f64 * 0.001;
            suite.observe(&rest_sample(&q, &zeros, &wheels, t));
            if k == 250 || k == 1000 {
                let log = suite.log("imu").unwrap();
                let last = log.len() - 1;
                let slot = usize::from(k == 1000);
                for c in 0..2 {
                    let (m, tr) = (log.value(c, last), log.truth_at(c, last));
                    sums[slot][c] += (0..3).map(|i| (m[i] - tr[i]).powi(2)).sum::<f64>();
                }
            }
        }
    }
    for (slot, t) in [(0, 0.25), (1, 1.0)] {
        for (c, k) in [(0, ka), (1, kg)] {
            let var = sums[slot][c] / (3 * seeds) as f64;
            let ratio = var / (k * k * t);
            println!("bias variance at t = {t}, channel {c}: measured / K² t = {ratio:.4}");
            assert!(
                (ratio - 1.0).abs() < 0.15,
                "t = {t}, channel {c}: ratio {ratio}"
            );
        }
    }
}

fn noisy_suite() -> Vec<SensorConfig> {
    sensors(serde_json::json!([
        {"kind": "imu", "name": "a", "rate": 100.0, "accel_noise_density": 0.01,
         "gyro_noise_density": 0.001, "gyro_bias_random_walk": 0.01},
        {"kind": "imu", "name": "b", "rate": 100.0, "accel_noise_density": 0.01,
         "gyro_noise_density": 0.001, "gyro_bias_random_walk": 0.01},
        {"kind": "gnss", "name": "gps", "rate": 10.0, "noise_horizontal": 0.5,
         "noise_vertical": 1.0, "outages": [[0.25, 0.45]]},
        {"kind": "motor_torque", "name": "tau", "rate": 100.0, "noise": 0.05, "seed": 42}
    ]))
}

fn run_noisy(seed: u64, configs: &[SensorConfig]) -> Vec<SensorLog> {
    let model = paper();
    let suite = SensorSuite::new(configs, model.clone(), seed).unwrap();
    let schedule = TorqueSchedule::new(vec![(0.0, vec![1.0; 4])], 4).unwrap();
    let mut options = SimOptions::new(0.5);
    options.solver.dt_out = 0.01;
    simulate_with_sensors(
        &model,
        &gravel(),
        TorqueInput::Schedule(&schedule),
        &options,
        suite,
    )
    .unwrap()
    .sensors
    .unwrap()
}

/// The same seed gives identical streams, another seed other streams; two identical sensors of
/// one suite (streams keyed by their indices) differ; a sensor with its own `seed` keeps its
/// stream when it moves to another index. GNSS outages say `valid = 0`, position NaN. A `Sim`
/// reseeded before its reset repeats its measurements; a reset alone continues the streams.
#[test]
fn seeds_reproduce_streams() {
    let configs = noisy_suite();
    let a = run_noisy(5, &configs);
    let b = run_noisy(5, &configs);
    let c = run_noisy(6, &configs);
    assert_eq!(format!("{a:?}"), format!("{b:?}"));
    for k in [0, 2, 3] {
        assert_ne!(a[k].values[0], c[k].values[0], "{}", a[k].name);
    }
    // The truth does not depend on the seed.
    assert_eq!(a[0].truth, c[0].truth);
    // Two identical IMUs draw different noise.
    assert_ne!(a[0].values, a[1].values);
    // A sensor seed: the motor torque stream stays when the sensor moves to another index.
    let mut moved = configs.clone();
    moved.swap(0, 3);
    let d = run_noisy(5, &moved);
    assert_eq!(d[0].values, a[3].values);
    assert_ne!(d[3].values, a[0].values);
    // Outage: [0.25, 0.45) covers the fixes at 0.3 and 0.4.
    let gps = &a[2];
    for (k, t) in gps.t.iter().enumerate() {
        let out = (0.25..0.45).contains(t);
        assert_eq!(gps.value(1, k)[0], if out { 0.0 } else { 1.0 }, "t = {t}");
        assert_eq!(gps.value(0, k)[0].is_nan(), out);
    }
    // Reseeding a Sim reproduces its measurements after a reset.
    let model = paper();
    let suite = SensorSuite::new(&configs, model.clone(), 1).unwrap();
    let mut sim = Sim::new(model, gravel(), SolverSettings::default(), 0.01)
        .unwrap()
        .with_sensors(suite)
        .unwrap();
    let record = |sim: &mut Sim| {
        let mut out = Vec::new();
        for _ in 0..10 {
            sim.step(&[1.0; 4]).unwrap();
            out.extend_from_slice(&sim.sensors().unwrap().log("a").unwrap().values[1]);
        }
        out
    };
    sim.reseed(9);
    sim.reset(None, None).unwrap();
    let first = record(&mut sim);
    sim.reset(None, None).unwrap();
    let continued = record(&mut sim);
    sim.reseed(9);
    sim.reset(None, None).unwrap();
    let again = record(&mut sim);
    assert_eq!(first, again);
    assert_ne!(first, continued);
}

/// Odometry from ideal encoders equals the ground truth to 1e-6 relative on a no-slip straight
/// run: the robot coasts at 0.5 m/s with every wheel and motor turning at `v / r`, zero torque,
/// on gravel without rolling resistance. The slips are then exactly zero, so are the traction
/// forces, and nothing decelerates the robot: `x = v t` and `θw = v t / r`.
#[test]
fn odometry_is_exact_without_slip() {
    for preset in ["paper", "paper_rigid"] {
        let Ok(model) = Model::preset(preset) else {
            continue;
        };
        let mut surface = Surface::preset("loose_gravel").unwrap();
        surface.rolling_resistance = 0.0;
        let world = World::flat(surface);
        let speed = 0.5;
        let mut v0 = vec![0.0; model.nv];
        v0[0] = speed;
        let rate = speed / model.wheel_radius;
        let (s, m, w) = (model.v_layout.spin, model.v_layout.motor, model.n_wheels);
        v0[s..s + w].fill(rate);
        v0[m..m + w].fill(rate);
        let configs = sensors(serde_json::json!([
            {"kind": "encoders", "name": "enc", "rate": 100.0},
            {"kind": "odometry", "name": "odo", "encoders": "enc"}
        ]));
        let suite = SensorSuite::new(&configs, model.clone(), 0).unwrap();
        let schedule = TorqueSchedule::new(vec![(0.0, vec![0.0; w])], w).unwrap();
        let mut options = SimOptions::new(2.0);
        options.solver.dt_out = 0.01;
        options.v0 = Some(v0);
        let out = simulate_with_sensors(
            &model,
            &world,
            TorqueInput::Schedule(&schedule),
            &options,
            suite,
        )
        .unwrap();
        let odo = &out.sensors.unwrap()[1];
        let last = odo.len() - 1;
        let (pose, truth) = (odo.value(0, last), odo.truth_at(0, last));
        let distance = truth[0] - odo.truth_at(0, 0)[0];
        assert!(
            (distance - 2.0 * speed).abs() < 1e-6,
            "{preset}: moved {distance}"
        );
        for i in 0..3 {
            assert!(
                (pose[i] - truth[i]).abs() <= 1e-6 * distance,
                "{preset}: pose[{i}] {} vs {}",
                pose[i],
                truth[i]
            );
        }
        println!(
            "{preset}: odometry error {:e} m over {distance} m",
            pose[0] - truth[0]
        );
        let twist = odo.value(1, last);
        assert!((twist[0] - speed).abs() < 1e-6 * speed && twist[1].abs() < 1e-9);
    }
}

/// Final position and heading errors of the odometry in a scenario preset.
fn odometry_drift(preset: &str) -> (f64, f64) {
    let mut config = ScenarioConfig::preset(preset).unwrap();
    config.sensors = sensors(serde_json::json!([
        {"kind": "encoders", "name": "enc", "rate": 100.0, "ticks_per_rev": 4096},
        {"kind": "odometry", "name": "odo", "encoders": "enc"}
    ]));
    let scenario = config.build().unwrap();
    let suite = scenario.sensor_suite(0).unwrap().unwrap();
    let out = simulate_with_sensors(
        &scenario.model,
        &scenario.world,
        scenario.torque_input(),
        &scenario.options,
        suite,
    )
    .unwrap();
    let odo = &out.sensors.unwrap()[1];
    let last = odo.len() - 1;
    let (p, t) = (odo.value(0, last), odo.truth_at(0, last));
    ((p[0] - t[0]).hypot(p[1] - t[1]), (p[2] - t[2]).abs())
}

/// In the paper's turn (Table 2, cases 1 and 2) the odometry drifts much more on ice, where
/// the wheels skid, than on loose gravel.
#[test]
fn odometry_drifts_more_on_ice() {
    let (gravel_pos, gravel_yaw) = odometry_drift("paper-case1");
    let (ice_pos, ice_yaw) = odometry_drift("paper-case2");
    println!("drift gravel: {gravel_pos:.4} m, {gravel_yaw:.4} rad; ice: {ice_pos:.4} m, {ice_yaw:.4} rad");
    assert!(ice_pos > 2.0 * gravel_pos, "{ice_pos} vs {gravel_pos}");
    assert!(ice_yaw > gravel_yaw, "{ice_yaw} vs {gravel_yaw}");
}

/// The sensors of a scenario file (`[[sensor]]` tables) are validated by `build` and naming
/// `sensor[i]`.
#[test]
fn scenario_files_take_sensor_tables() {
    let text = r#"
        robot = "paper"
        surface = "loose_gravel"
        torque = "paper"
        t_end = 0.1
        [[sensor]]
        kind = "imu"
        name = "imu"
        rate = 200.0
        gyro_noise_density = 0.001
        [[sensor]]
        kind = "gnss"
        name = "gps"
        rate = 10.0
    "#;
    let config = ScenarioConfig::from_toml_str(text, "test.toml").unwrap();
    assert_eq!(config.sensors.len(), 2);
    let scenario = config.build().unwrap();
    assert!(scenario.sensor_suite(1).unwrap().is_some());
    let bad = text.replace("rate = 200.0", "rate = 300.0");
    let e = ScenarioConfig::from_toml_str(&bad, "test.toml")
        .unwrap()
        .build()
        .unwrap_err();
    assert!(e.to_string().contains("sensor[0].rate"), "{e}");
    let unknown = text.replace("rate = 10.0", "rate = 10.0\nnoise = 1.0");
    let e = ScenarioConfig::from_toml_str(&unknown, "test.toml").unwrap_err();
    assert!(e.to_string().contains("noise"), "{e}");
}

/// Every invalid configuration is refused with an error naming the field.
#[test]
fn invalid_configurations_name_the_field() {
    let model = paper();
    let cases: Vec<(serde_json::Value, &str)> = vec![
        (
            serde_json::json!([{"kind": "imu", "name": "a", "rate": 0.0}]),
            "sensor[0].rate",
        ),
        (
            serde_json::json!([{"kind": "imu", "name": "a", "rate": -1.0}]),
            "sensor[0].rate",
        ),
        (
            serde_json::json!([{"kind": "imu", "name": "", "rate": 1.0}]),
            "sensor[0].name",
        ),
        (
            serde_json::json!([{"kind": "imu", "name": "a", "rate": 1.0},
                               {"kind": "gnss", "name": "a", "rate": 1.0}]),
            "sensor[1].name",
        ),
        (
            serde_json::json!([{"kind": "imu", "name": "a", "rate": 1.0, "accel_noise_density": -1.0}]),
            "sensor[0].accel_noise_density",
        ),
        (
            serde_json::json!([{"kind": "imu", "name": "a", "rate": 1.0, "gyro_bias_random_walk": -1.0}]),
            "sensor[0].gyro_bias_random_walk",
        ),
        (
            serde_json::json!([{"kind": "imu", "name": "a", "rate": 1.0, "accel_range": 0.0}]),
            "sensor[0].accel_range",
        ),
        (
            serde_json::json!([{"kind": "imu", "name": "a", "rate": 1.0, "gyro_range": -2.0}]),
            "sensor[0].gyro_range",
        ),
        (
            serde_json::json!([{"kind": "motor_torque", "name": "a", "rate": 1.0, "noise": -0.1}]),
            "sensor[0].noise",
        ),
        (
            serde_json::json!([{"kind": "gnss", "name": "a", "rate": 1.0, "noise_vertical": -1.0}]),
            "sensor[0].noise_vertical",
        ),
        (
            serde_json::json!([{"kind": "gnss", "name": "a", "rate": 1.0, "noise_horizontal": -1.0}]),
            "sensor[0].noise_horizontal",
        ),
        (
            serde_json::json!([{"kind": "gnss", "name": "a", "rate": 1.0, "outages": [[0.0, 1.0], [2.0, 1.0]]}]),
            "sensor[0].outages[1]",
        ),
        (
            serde_json::json!([{"kind": "encoders", "name": "e", "rate": -1.0}]),
            "sensor[0].rate",
        ),
        (
            serde_json::json!([{"kind": "odometry", "name": "o", "encoders": "e"}]),
            "sensor[0].encoders",
        ),
        (
            serde_json::json!([{"kind": "imu", "name": "e", "rate": 1.0},
                               {"kind": "odometry", "name": "o", "encoders": "e"}]),
            "sensor[1].encoders",
        ),
        (
            serde_json::json!([{"kind": "encoders", "name": "e", "rate": 10.0},
                               {"kind": "odometry", "name": "o", "encoders": "e", "rate": 20.0}]),
            "sensor[1].rate",
        ),
        (
            serde_json::json!([{"kind": "encoders", "name": "e", "rate": 10.0},
                               {"kind": "odometry", "name": "o", "encoders": "e", "icr_factor": 0.5}]),
            "sensor[1].icr_factor",
        ),
        (
            serde_json::json!([{"kind": "encoders", "name": "e", "rate": 10.0},
                               {"kind": "odometry", "name": "o", "encoders": "e", "track_width": 0.0}]),
            "sensor[1].track_width",
        ),
        (
            serde_json::json!([{"kind": "encoders", "name": "e", "rate": 10.0},
                               {"kind": "odometry", "name": "o", "encoders": "e", "wheel_radius": -0.1}]),
            "sensor[1].wheel_radius",
        ),
    ];
    for (value, field) in cases {
        let configs = sensors(value.clone());
        match SensorSuite::new(&configs, model.clone(), 0) {
            Err(e @ NaxleError::InvalidParameter { .. }) => {
                assert!(e.to_string().contains(field), "{value}: {e}")
            }
            other => panic!("{value}: expected an error naming {field}, got {other:?}"),
        }
    }
    // A non-finite position names the component.
    let mut imu = naxle_core::ImuConfig {
        name: "a".into(),
        rate: 1.0,
        ..Default::default()
    };
    imu.position[1] = f64::NAN;
    let e = SensorSuite::new(&[SensorConfig::Imu(imu)], model.clone(), 0).unwrap_err();
    assert!(e.to_string().contains("sensor[0].position[1]"), "{e}");
    // Too many sensors, too many outages.
    let many: Vec<serde_json::Value> = (0..65)
        .map(|i| serde_json::json!({"kind": "encoders", "name": format!("e{i}"), "rate": 1.0}))
        .collect();
    let e = SensorConfig::list_from_json(serde_json::Value::Array(many), "sensors").unwrap_err();
    assert!(e.to_string().contains("sensors"), "{e}");
    let gnss = naxle_core::GnssConfig {
        name: "g".into(),
        rate: 1.0,
        outages: vec![[0.0, 1.0]; 1025],
        ..Default::default()
    };
    let e = SensorSuite::new(&[SensorConfig::Gnss(gnss)], model.clone(), 0).unwrap_err();
    assert!(e.to_string().contains("sensor[0].outages"), "{e}");
    // Unknown keys and kinds are parse errors naming the entry.
    for bad in [
        serde_json::json!([{"kind": "imu", "name": "a", "rate": 1.0, "noise": 1.0}]),
        serde_json::json!([{"kind": "lidar", "name": "a", "rate": 1.0}]),
    ] {
        let e = SensorConfig::list_from_json(bad, "sensors").unwrap_err();
        assert!(e.to_string().contains("sensors[0]"), "{e}");
    }
    // A period that is not a multiple of the grid.
    let configs = sensors(serde_json::json!([{"kind": "imu", "name": "a", "rate": 300.0}]));
    let suite = SensorSuite::new(&configs, model.clone(), 0).unwrap();
    let sim = Sim::new(model, gravel(), SolverSettings::default(), 0.001).unwrap();
    let e = sim.with_sensors(suite).unwrap_err();
    assert!(
        e.to_string().contains("sensor[0].rate") && e.to_string().contains("dt"),
        "{e}"
    );
}

/// The `[[sensor]]` example of docs/sensors.md parses and validates in a scenario.
#[test]
fn docs_example_parses() {
    let path = format!("{}/../../docs/sensors.md", env!("CARGO_MANIFEST_DIR"));
    let doc = std::fs::read_to_string(path).unwrap();
    let start = doc.find("```toml\n").expect("a toml block") + 8;
    let end = start + doc[start..].find("```").unwrap();
    let text = format!(
        "robot = \"paper\"\nsurface = \"ice\"\ntorque = \"paper\"\nt_end = 0.1\n{}",
        &doc[start..end]
    );
    let config = ScenarioConfig::from_toml_str(&text, "docs/sensors.md").unwrap();
    assert_eq!(config.sensors.len(), 3);
    let scenario = config.build().unwrap();
    assert_eq!(scenario.sensor_suite(0).unwrap().unwrap().len(), 3);
}

struct Counting;

thread_local! {
    static ACTIVE: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
    static COUNT: std::cell::Cell<u64> = const { std::cell::Cell::new(0) };
}

fn note() {
    let _ = ACTIVE.try_with(|a| {
        if a.get() {
            let _ = COUNT.try_with(|c| c.set(c.get() + 1));
        }
    });
}

unsafe impl std::alloc::GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: std::alloc::Layout) -> *mut u8 {
        note();
        unsafe { std::alloc::System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: std::alloc::Layout) -> *mut u8 {
        note();
        unsafe { std::alloc::System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: std::alloc::Layout, size: usize) -> *mut u8 {
        note();
        unsafe { std::alloc::System.realloc(ptr, layout, size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: std::alloc::Layout) {
        unsafe { std::alloc::System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

/// Number of allocations of this thread while `f` runs.
fn allocations(f: impl FnOnce()) -> u64 {
    COUNT.with(|c| c.set(0));
    ACTIVE.with(|a| a.set(true));
    f();
    ACTIVE.with(|a| a.set(false));
    COUNT.with(|c| c.get())
}

/// A `Sim` with every kind of sensor steps without allocating (each sensor keeps its latest
/// measurement in place), and a suite whose logs were reserved for a run observes without
/// allocating.
#[test]
fn stepping_with_sensors_allocates_nothing() {
    let model = paper();
    let mut configs = sensors(ideal_suite());
    configs.extend(noisy_suite().into_iter().filter(|c| c.name() != "gps"));
    let suite = SensorSuite::new(&configs, model.clone(), 0).unwrap();
    let mut sim = Sim::new(model.clone(), gravel(), SolverSettings::default(), 0.01)
        .unwrap()
        .with_sensors(suite)
        .unwrap();
    let tau = [0.8, 1.2, 0.8, 1.2];
    for _ in 0..10 {
        sim.step(&tau).unwrap();
    }
    let n = allocations(|| {
        for _ in 0..1000 {
            sim.step(&tau).unwrap();
        }
    });
    assert_eq!(n, 0, "{n} allocations in 1000 steps with sensors");
    let mut suite = SensorSuite::new(&configs, model.clone(), 0).unwrap();
    suite.reserve(1.0);
    let q = sim.q().to_vec();
    let zeros = vec![0.0; model.nv];
    let wheels = WheelOutputs::default();
    let n = allocations(|| {
        for k in 0..=100 {
            suite.observe(&rest_sample(&q, &zeros, &wheels, k as f64 * 0.01));
        }
    });
    assert_eq!(n, 0, "{n} allocations in 101 observations");
    assert_eq!(suite.log("imu").unwrap().len(), 101);
}

/// A batch gives robot `i` the streams of seed `seed + i`: its measurements are those of a
/// single `Sim` seeded so.
#[test]
fn batch_sensors_are_seeded_per_robot() {
    let model = paper();
    let configs = noisy_suite();
    let mut batch =
        naxle_core::SimBatch::uniform(3, model.clone(), gravel(), SolverSettings::default(), 0.01)
            .unwrap();
    batch.set_sensors(&configs, 10).unwrap();
    let mut singles: Vec<Sim> = (0..3)
        .map(|i| {
            let suite = SensorSuite::new(&configs, model.clone(), 10 + i).unwrap();
            Sim::new(model.clone(), gravel(), SolverSettings::default(), 0.01)
                .unwrap()
                .with_sensors(suite)
                .unwrap()
        })
        .collect();
    for _ in 0..5 {
        batch.step(&[1.0; 12], 2).unwrap();
        singles.iter_mut().for_each(|s| s.step(&[1.0; 4]).unwrap());
    }
    let gyro = |s: &Sim| s.sensors().unwrap().log("a").unwrap().values[1].clone();
    for (b, s) in batch.sims().iter().zip(&singles) {
        assert_eq!(gyro(b), gyro(s));
    }
    assert_ne!(gyro(&batch.sims()[0]), gyro(&batch.sims()[1]));
}
