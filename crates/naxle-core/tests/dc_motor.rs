//! The voltage-driven DC motor (`motor.dc`): the map from armature voltage to delivered torque
//! (stall torque, no-load rate, current limit, supply clamp, odd symmetry, continuity), the
//! analytic steady state of a robot driven at constant voltage, the energy audit, the stepping
//! simulator and a drive controller whose outputs are volts, `linearize` through the motor, and
//! the validation naming the fields.

use naxle_core::config::{DcMotorConfig, MotorLimitsConfig};
use naxle_core::{
    equilibrium, linearize, simulate, DcMotor, Model, RobotConfig, Sim, SimOptions, SolverSettings,
    Surface, TorqueInput, TorqueSchedule, Trajectory, WheelSpeedPiConfig, World,
};

/// Torque constant [N·m/A], back-EMF constant [V·s/rad], resistance [Ω], gear ratio.
const KT: f64 = 0.02;
const KE: f64 = 0.02;
const R: f64 = 1.0;
const G: f64 = 10.0;

fn dc_config(current_limit: Option<f64>, supply_voltage: Option<f64>) -> DcMotorConfig {
    DcMotorConfig {
        torque_constant: KT.into(),
        back_emf_constant: KE.into(),
        resistance: R.into(),
        gear_ratio: Some(G.into()),
        current_limit: current_limit.map(Into::into),
        supply_voltage: supply_voltage.map(Into::into),
    }
}

fn dc_model(current_limit: Option<f64>, supply_voltage: Option<f64>) -> Model {
    let mut c = RobotConfig::preset("paper").unwrap();
    c.motor.dc = Some(dc_config(current_limit, supply_voltage));
    Model::new(&c).unwrap()
}

fn world(name: &str) -> World {
    World::from(Surface::preset(name).unwrap())
}

fn run(
    model: &Model,
    world: &World,
    schedule: &TorqueSchedule,
    t_end: f64,
    tight: bool,
) -> Trajectory {
    let mut options = SimOptions::new(t_end);
    options.solver.dt_out = 0.005;
    if tight {
        options.solver.rtol = 1e-8;
        options.solver.atol = 1e-10;
    }
    let out = simulate(model, world, TorqueInput::Schedule(schedule), &options).unwrap();
    assert!(out.summary.error.is_none(), "{:?}", out.summary.error);
    out.trajectory
}

fn motor(model: &Model) -> &DcMotor {
    model.dc_motor.as_ref().unwrap()
}

#[test]
fn the_map_has_the_dc_motor_line_and_its_limits() {
    let model = dc_model(Some(4.0), Some(10.0));
    let m = motor(&model);
    let close = |got: f64, want: f64, what: &str| {
        assert!(
            (got - want).abs() <= 1e-12 * want.abs().max(1.0),
            "{what}: {got} ≠ {want}"
        );
    };
    // Stall: τ = G k_t u / R at θm' = 0 (inside the limits: i = 3 A < 4 A).
    let u = 3.0;
    close(m.delivered(0, u, 0.0), G * KT * u / R, "stall torque");
    close(m.current(0, u, 0.0), u / R, "stall current");
    // No torque at the no-load rate u / (k_e G); braking beyond it, driving below it.
    let no_load = u / (KE * G);
    close(m.delivered(0, u, no_load), 0.0, "no-load torque");
    assert!(m.delivered(0, u, 1.1 * no_load) < 0.0);
    assert!(m.delivered(0, u, 0.9 * no_load) > 0.0);
    // On the line: τ = G k_t (u − k_e G ω) / R.
    let w = 0.4 * no_load;
    close(m.delivered(0, u, w), G * KT * (u - KE * G * w) / R, "line");
    // Current limit: |i| ≤ i_max, driving and braking (regeneration).
    close(
        m.delivered(0, 8.0, 0.0),
        G * KT * 4.0,
        "current limit, driving",
    );
    close(
        m.delivered(0, 0.0, 50.0),
        -G * KT * 4.0,
        "current limit, braking",
    );
    close(m.current(0, -8.0, 0.0), -4.0, "current limit, negative");
    // Supply clamp: |u| ≤ V_s (at a rate where the current limit does not bind: i = 2 A).
    let w = 40.0;
    close(
        m.delivered(0, 25.0, w),
        m.delivered(0, 10.0, w),
        "supply clamp",
    );
    close(
        m.delivered(0, 25.0, w),
        G * KT * (10.0 - KE * G * w) / R,
        "supply clamp value",
    );
    assert!(m.delivered(0, 9.0, w) < m.delivered(0, 10.0, w));
    // Odd symmetry and Lipschitz continuity: |∂τ/∂u| ≤ G k_t / R, |∂τ/∂ω| ≤ G² k_t k_e / R.
    let (lu, lw) = (G * KT / R, G * G * KT * KE / R);
    for i in -300..=300 {
        for k in -300..=300 {
            let (u, w) = (i as f64 * 0.05, k as f64 * 0.5);
            let t = m.delivered(0, u, w);
            assert_eq!(m.delivered(0, -u, -w), -t, "u = {u}, ω = {w}");
            assert!((m.delivered(0, u + 0.05, w) - t).abs() <= lu * 0.05 + 1e-12);
            assert!((m.delivered(0, u, w + 0.5) - t).abs() <= lw * 0.5 + 1e-12);
            assert!(t.abs() <= G * KT * 4.0 + 1e-12);
        }
    }
    // Without limits the map is the unclamped line.
    let free = dc_model(None, None);
    close(
        motor(&free).delivered(0, 100.0, 1.0),
        G * KT * (100.0 - KE * G) / R,
        "no limits",
    );
    // Model::delivered_torques applies it per wheel, reading θm' from v.
    let mut v = vec![0.0; model.nv];
    let vm = model.v_layout.motor;
    for j in 0..4 {
        v[vm + j] = 5.0 * j as f64;
    }
    let u = [1.0, 2.0, -3.0, 30.0];
    let mut out = [0.0; 4];
    model.delivered_torques(&u, &v, &mut out);
    for j in 0..4 {
        assert_eq!(out[j], m.delivered(j, u[j], v[vm + j]), "wheel {j}");
    }
}

/// At constant voltage `u` on flat ground the robot reaches a constant speed where the motors
/// only overcome the rolling resistance: summing `G k_t (u − k_e G θm'_j) / R = −M_j + r F_x,j`
/// over the wheels with `Σ F_x,j = 0` and `Σ M_j = −μ_r r m g` gives the mean rotor rate
/// `u / (k_e G) − R μ_r r m g / (W G² k_t k_e)`.
#[test]
fn constant_voltage_reaches_the_analytic_steady_state() {
    let model = dc_model(None, None);
    let world = world("loose_gravel");
    let u = 6.0;
    let w = model.n_wheels;
    let schedule = TorqueSchedule::new(vec![(0.0, vec![u; w])], w).unwrap();
    let tr = run(&model, &world, &schedule, 4.0, false);
    let (vm, vs) = (model.v_layout.motor, model.v_layout.spin);
    let no_load = u / (KE * G);
    let mass = model.body_mass
        + model
            .wheels
            .iter()
            .map(|p| p.particle_mass + model.wheel_mass)
            .sum::<f64>();
    let rolling = world.surface.rolling_resistance * model.wheel_radius * mass * model.gravity;
    let predicted = no_load - R * rolling / (w as f64 * G * G * KT * KE);
    let last = tr.len() - 1;
    let v = tr.v_at(last);
    let mean = v[vm..vm + w].iter().sum::<f64>() / w as f64;
    let torque: f64 = tr.tau[w * last..w * last + w].iter().sum();
    let speed = v[0];
    eprintln!(
        "u = {u} V: mean θm' = {mean:.5} rad/s (predicted {predicted:.5}, no-load {no_load}), \
         Σ τ = {torque:.5} N·m (rolling {rolling:.5}), x' = {speed:.5} m/s"
    );
    assert!(
        (mean - predicted).abs() <= 2e-3 * no_load,
        "{mean} vs {predicted}"
    );
    assert!(
        (torque - rolling).abs() <= 1e-2 * rolling,
        "{torque} vs {rolling}"
    );
    assert!(speed > 0.9 * model.wheel_radius * predicted, "{speed}");
    // No wheel or rotor ever passes the no-load rate, and the recorded torque is the delivered
    // one (the motor map of the recorded state).
    let mut expected = vec![0.0; w];
    for k in 0..tr.len() {
        let v = tr.v_at(k);
        for j in 0..w {
            assert!(
                v[vm + j] <= no_load * (1.0 + 1e-3),
                "t = {}: θm' {}",
                tr.t[k],
                v[vm + j]
            );
            assert!(
                v[vs + j] <= no_load * (1.0 + 1e-3),
                "t = {}: θw' {}",
                tr.t[k],
                v[vs + j]
            );
        }
        model.delivered_torques(schedule.at(tr.t[k]), v, &mut expected);
        assert_eq!(
            &tr.tau[w * k..w * k + w],
            expected.as_slice(),
            "t = {}",
            tr.t[k]
        );
    }
}

#[test]
fn energy_audit_balances_with_the_dc_motor() {
    let w = 4;
    // Drive, reverse (regenerative braking through the current limit), coast.
    let schedule = TorqueSchedule::new(
        vec![
            (0.0, vec![12.0; w]),
            (1.0, vec![-6.0, 6.0, -6.0, 6.0]),
            (2.0, vec![0.0; w]),
        ],
        w,
    )
    .unwrap();
    for (surface, limit, supply) in [
        ("loose_gravel", None, None),
        ("ice", Some(5.0), Some(10.0)),
        ("loose_gravel", Some(5.0), Some(10.0)),
    ] {
        let model = dc_model(limit, supply);
        let tr = run(&model, &world(surface), &schedule, 3.0, true);
        let scale = tr
            .input_work
            .last()
            .unwrap()
            .abs()
            .max(tr.dissipated.last().unwrap().abs());
        let worst = tr
            .balance_residual()
            .iter()
            .map(|r| r.abs())
            .fold(0.0, f64::max);
        let top = tr.tau.iter().fold(0.0, |m: f64, t| m.max(t.abs()));
        eprintln!(
            "{surface}, i_max {limit:?}, V_s {supply:?}: W_in = {:.4} J, max |τ| = {top:.4} N·m, \
             residual {worst:.3e} J (relative {:.3e})",
            tr.input_work.last().unwrap(),
            worst / scale
        );
        assert!(scale > 1.0, "the motors do work: {scale}");
        assert!(worst / scale <= 1e-6, "residual {worst:e} J of {scale:e} J");
        if let Some(i) = limit {
            assert!(top <= G * KT * i * (1.0 + 1e-12), "{top}");
            assert!(top >= 0.99 * G * KT * i, "the current limit binds: {top}");
        }
    }
}

#[test]
fn the_stepping_simulator_takes_volts() {
    let model = dc_model(None, None);
    let u = 4.0;
    let no_load = u / (KE * G);
    let mut sim = Sim::new(model.clone(), world("ice"), SolverSettings::default(), 0.01).unwrap();
    let vm = model.v_layout.motor;
    let mut top: f64 = 0.0;
    for _ in 0..200 {
        sim.step(&[u; 4]).unwrap();
        top = sim.v()[vm..vm + 4].iter().fold(top, |m, x| m.max(*x));
    }
    eprintln!("Sim, u = {u} V on ice for 2 s: max θm' = {top:.4} rad/s (no-load {no_load})");
    assert!(
        top <= no_load * (1.0 + 1e-3) && top > 0.9 * no_load,
        "{top}"
    );
    let e = sim.energy();
    let residual = e.kinetic + e.potential - sim.initial_energy() - e.input_work + e.dissipated;
    assert!(
        residual.abs() <= 1e-4 * e.input_work.abs(),
        "residual {residual}"
    );
}

#[test]
fn a_drive_controller_outputs_volts() {
    let model = dc_model(Some(5.0), None);
    let w = model.n_wheels;
    let target = 20.0;
    let v_max = 12.0;
    let mut pi = WheelSpeedPiConfig {
        kp: 1.0,
        ki: 20.0,
        tau_max: v_max,
        period: 1e-3,
        schedule: vec![(0.0, vec![target; w])],
    }
    .build(&model)
    .unwrap();
    let mut options = SimOptions::new(2.0);
    options.solver.dt_out = 0.01;
    let out = simulate(
        &model,
        &world("loose_gravel"),
        TorqueInput::Controller {
            controller: &mut pi,
            period: 1e-3,
        },
        &options,
    )
    .unwrap();
    assert!(out.summary.error.is_none(), "{:?}", out.summary.error);
    let tr = out.trajectory;
    let vs = model.v_layout.spin;
    let v = tr.v_at(tr.len() - 1);
    for j in 0..w {
        assert!(
            (v[vs + j] - target).abs() <= 0.01 * target,
            "wheel {j}: {}",
            v[vs + j]
        );
    }
    // The recorded torques are the motor's, within its current limit (G k_t i_max = 1 N·m).
    let top = tr.tau.iter().fold(0.0, |m: f64, t| m.max(t.abs()));
    eprintln!(
        "wheel PI in volts: θw' = {:.4} rad/s, max |τ| = {top:.4} N·m",
        v[vs]
    );
    assert!(top <= G * KT * 5.0 * (1.0 + 1e-12), "{top}");
}

#[test]
fn linearize_goes_through_the_motor() {
    let model = dc_model(None, None);
    let free = Model::preset("paper").unwrap();
    let w = world("loose_gravel");
    let q = equilibrium(&model, &w.terrain, 0.0, 0.0, 0.0).unwrap();
    let v = vec![0.0; model.nv];
    let u = [1.0; 4];
    let lin = linearize(&model, &w, &q, &v, &u).unwrap();
    let tau = [G * KT * 1.0 / R; 4];
    let lin_free = linearize(&free, &w, &q, &v, &tau).unwrap();
    let row = model.nq + model.v_layout.motor;
    let col = model.nq + model.v_layout.motor;
    let jr = model.motor_inertia;
    // B = ∂θm''/∂u = G k_t / (R J_r); the back-EMF adds −G² k_t k_e / (R J_r) to A.
    let b = lin.b[(row, 0)];
    let damping = lin.a[(row, col)] - lin_free.a[(row, col)];
    eprintln!(
        "linearize: B = {b:.6e} (G k_t / (R J_r) = {:.6e}), ΔA = {damping:.6e}",
        G * KT / (R * jr)
    );
    assert!((b * R * jr / (G * KT) - 1.0).abs() < 1e-6, "{b}");
    assert!(
        (damping * R * jr / (G * G * KT * KE) + 1.0).abs() < 1e-5,
        "{damping}"
    );
    // At the same delivered torque the rest of the dynamics is the same.
    let (nq, nv) = (model.nq, model.nv);
    for r in 0..nq + nv {
        assert!((lin.b[(r, 0)] - lin_free.b[(r, 0)] * G * KT / R).abs() <= 1e-6 * (1.0 / jr));
    }
}

fn message(motor: serde_json::Value) -> String {
    let mut json = serde_json::to_value(RobotConfig::preset("paper").unwrap()).unwrap();
    for (k, v) in motor.as_object().unwrap() {
        json["motor"][k] = v.clone();
    }
    match RobotConfig::from_json_value(json) {
        Err(e) => e.to_string(),
        Ok(c) => Model::new(&c).unwrap_err().to_string(),
    }
}

#[test]
fn validation_names_the_fields() {
    use serde_json::json;
    let ok = json!({"torque_constant": 0.02, "back_emf_constant": 0.02, "resistance": 1.0});
    let with = |key: &str, value: serde_json::Value| {
        let mut d = ok.clone();
        d[key] = value;
        json!({ "dc": d })
    };
    let cases = [
        (with("resistance", json!(-1.0)), "motor.dc.resistance"),
        (with("resistance", json!(0.0)), "motor.dc.resistance"),
        (
            with("torque_constant", json!(0.0)),
            "motor.dc.torque_constant",
        ),
        (
            with("back_emf_constant", json!(-0.1)),
            "motor.dc.back_emf_constant",
        ),
        (with("gear_ratio", json!(0.0)), "motor.dc.gear_ratio"),
        (with("current_limit", json!(-2.0)), "motor.dc.current_limit"),
        (
            with("supply_voltage", json!(0.0)),
            "motor.dc.supply_voltage",
        ),
        (
            with("resistance", json!([1.0, 1.0, -1.0, 1.0])),
            "motor.dc.resistance[2]",
        ),
        (with("resistance", json!([1.0, 1.0])), "motor.dc.resistance"),
        (with("resistance", json!("one")), "motor.dc.resistance"),
        (with("inductance", json!(1e-3)), "inductance"),
        (
            json!({"dc": {"torque_constant": 0.02, "resistance": 1.0}}),
            "back_emf_constant",
        ),
        (
            json!({"dc": ok, "limits": {"stall_torque": 1.0, "no_load_speed": 10.0}}),
            "motor.dc",
        ),
    ];
    for (motor, field) in cases {
        let m = message(motor.clone());
        assert!(m.contains(field), "{motor}: {m}");
    }
    let m = message(json!({"dc": ok, "limits": {"stall_torque": 1.0, "no_load_speed": 10.0}}));
    assert!(m.contains("motor.limits"), "{m}");
    // NaN (not expressible in JSON) is rejected too.
    let mut c = RobotConfig::preset("paper").unwrap();
    let mut d = dc_config(None, None);
    d.resistance = f64::NAN.into();
    c.motor.dc = Some(d);
    let m = Model::new(&c).unwrap_err().to_string();
    assert!(m.contains("motor.dc.resistance"), "{m}");
    // Both tables in the Rust configuration.
    let mut c = RobotConfig::preset("paper").unwrap();
    c.motor.dc = Some(dc_config(None, None));
    c.motor.limits = Some(MotorLimitsConfig {
        stall_torque: 1.0.into(),
        no_load_speed: 10.0.into(),
        power_limit: None,
    });
    assert!(Model::new(&c).unwrap_err().to_string().contains("motor.dc"));
    // Defaults and per-wheel values.
    let mut json = serde_json::to_value(RobotConfig::preset("paper").unwrap()).unwrap();
    json["motor"]["dc"] = json!({"torque_constant": [0.01, 0.02, 0.03, 0.04],
                                 "back_emf_constant": 0.02, "resistance": 2.0});
    let model = Model::new(&RobotConfig::from_json_value(json).unwrap()).unwrap();
    let d = motor(&model);
    assert_eq!(d.torque_constant, vec![0.01, 0.02, 0.03, 0.04]);
    assert_eq!(d.gear_ratio, vec![1.0; 4]);
    assert!(d.current_limit.iter().all(|c| c.is_infinite()));
    assert!(d.supply_voltage.iter().all(|c| c.is_infinite()));
    assert!(model.motor_limits.is_none());
    // It survives a round trip through JSON.
    let back = serde_json::to_value(model.config()).unwrap();
    assert_eq!(back["motor"]["dc"]["resistance"], json!(2.0));
}
