//! Motor limits (`motor.limits`): the delivered torque stays inside the torque–speed envelope,
//! the wheels saturate near the no-load speed on ice, the power limit holds, the energy audit
//! balances, a model without limits (or with limits that never bind) runs bit-identically, the
//! validation names the fields, and `linearize`'s `B` vanishes for a saturated wheel.

use naxle_core::config::MotorLimitsConfig;
use naxle_core::{
    equilibrium, linearize, simulate, Model, RobotConfig, Sim, SimOptions, SolverSettings, Surface,
    TorqueInput, TorqueSchedule, Trajectory, World,
};

const STALL: f64 = 2.5;
const NO_LOAD: f64 = 300.0;

fn limited(stall: f64, no_load: f64, power: Option<f64>) -> Model {
    let mut c = RobotConfig::preset("paper").unwrap();
    c.motor.limits = Some(MotorLimitsConfig {
        stall_torque: stall.into(),
        no_load_speed: no_load.into(),
        power_limit: power.map(Into::into),
    });
    Model::new(&c).unwrap()
}

fn world(name: &str) -> World {
    World::from(Surface::preset(name).unwrap())
}

fn paper_run(model: &Model, surface: &str, t_end: f64, tight: bool) -> (Trajectory, f64) {
    let schedule = TorqueSchedule::paper(model.n_wheels);
    let mut options = SimOptions::new(t_end);
    options.solver.dt_out = 0.005;
    if tight {
        options.solver.rtol = 1e-8;
        options.solver.atol = 1e-10;
    }
    let out = simulate(
        model,
        &world(surface),
        TorqueInput::Schedule(&schedule),
        &options,
    )
    .unwrap();
    assert!(out.summary.error.is_none(), "{:?}", out.summary.error);
    (out.trajectory, out.summary.initial_energy)
}

/// The largest `|θ'|` over a run of the `W` rates starting at `offset` in `v`.
fn max_rate(model: &Model, tr: &Trajectory, offset: usize) -> f64 {
    (0..tr.len())
        .flat_map(|k| tr.v_at(k)[offset..offset + model.n_wheels].to_vec())
        .fold(0.0, |m: f64, x| m.max(x.abs()))
}

#[test]
fn delivered_torque_stays_in_the_envelope_and_wheels_saturate_on_ice() {
    let free = Model::preset("paper").unwrap();
    let model = limited(STALL, NO_LOAD, None);
    let schedule = TorqueSchedule::paper(4);
    let (tr_free, _) = paper_run(&free, "ice", 3.0, false);
    let (tr, _) = paper_run(&model, "ice", 3.0, false);
    let (vm, vs) = (model.v_layout.motor, model.v_layout.spin);
    let mut expected = vec![0.0; 4];
    for k in 0..tr.len() {
        let v = tr.v_at(k);
        let tau = &tr.tau[4 * k..4 * k + 4];
        // The recorded torque is the delivered one.
        model.delivered_torques(schedule.at(tr.t[k]), v, &mut expected);
        assert_eq!(tau, expected.as_slice(), "t = {}", tr.t[k]);
        for j in 0..4 {
            let w = v[vm + j];
            let (lo, hi) = (-STALL * (1.0 + w / NO_LOAD), STALL * (1.0 - w / NO_LOAD));
            assert!(tau[j].abs() <= STALL, "t = {}: τ = {}", tr.t[k], tau[j]);
            assert!(
                tau[j] <= hi + 1e-12 && tau[j] >= lo - 1e-12,
                "t = {}: τ_{j} = {} outside [{lo}, {hi}] at θm' = {w}",
                tr.t[k],
                tau[j]
            );
        }
    }
    let (free_spin, spin, motor) = (
        max_rate(&free, &tr_free, vs),
        max_rate(&model, &tr, vs),
        max_rate(&model, &tr, vm),
    );
    eprintln!(
        "ice, paper schedule, 3 s: max |θw'| ideal {free_spin:.1} rad/s; limited \
         (τ_s = {STALL}, ω_0 = {NO_LOAD}) max |θw'| {spin:.3}, max |θm'| {motor:.3} rad/s"
    );
    assert!(
        free_spin > 4000.0,
        "ideal motors spin up on ice: {free_spin}"
    );
    assert!(motor <= NO_LOAD * 1.001, "θm' = {motor}");
    assert!(spin <= NO_LOAD * 1.01, "θw' = {spin}");
    assert!(spin >= 0.9 * NO_LOAD, "the wheels approach ω_0: {spin}");
}

#[test]
fn power_limit_holds() {
    let power = 40.0;
    let model = limited(STALL, NO_LOAD, Some(power));
    let (tr, _) = paper_run(&model, "ice", 3.0, false);
    let vm = model.v_layout.motor;
    let mut worst: f64 = 0.0;
    for k in 0..tr.len() {
        let v = tr.v_at(k);
        for j in 0..4 {
            let w = v[vm + j];
            assert!(w.abs() <= NO_LOAD, "t = {}: θm' = {w}", tr.t[k]);
            let p = (tr.tau[4 * k + j] * w).abs();
            assert!(p <= power * (1.0 + 1e-12), "t = {}: |τ θm'| = {p}", tr.t[k]);
            worst = worst.max(p);
        }
    }
    eprintln!(
        "power limit {power} W: max |τ θm'| = {worst:.6} W, max |θm'| = {:.3} rad/s",
        max_rate(&model, &tr, vm)
    );
    assert!(worst > 0.99 * power, "the limit binds: {worst}");
}

#[test]
fn energy_audit_balances_with_limits() {
    for (surface, power) in [("ice", None), ("loose_gravel", None), ("ice", Some(40.0))] {
        let model = limited(STALL, NO_LOAD, power);
        let (tr, _) = paper_run(&model, surface, 3.0, true);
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
        eprintln!(
            "{surface}, power limit {power:?}: W_in = {:.4} J, residual {worst:.3e} J \
             (relative {:.3e})",
            tr.input_work.last().unwrap(),
            worst / scale
        );
        assert!(scale > 1.0, "the motors do work: {scale}");
        assert!(worst / scale <= 1e-6, "residual {worst:e} J of {scale:e} J");
    }
}

#[test]
fn no_limits_or_limits_that_never_bind_are_bit_identical() {
    let preset = Model::preset("paper").unwrap();
    assert!(preset.motor_limits.is_none());
    // `limits` absent in a JSON configuration is the preset.
    let mut json = serde_json::to_value(RobotConfig::preset("paper").unwrap()).unwrap();
    assert!(json["motor"].get("limits").is_none());
    json["motor"].as_object_mut().unwrap().remove("limits");
    let absent = Model::new(&RobotConfig::from_json_value(json).unwrap()).unwrap();
    let never = limited(1e6, 1e9, Some(1e12));
    let (a, _) = paper_run(&preset, "ice", 2.0, false);
    for other in [&absent, &never] {
        let (b, _) = paper_run(other, "ice", 2.0, false);
        assert_eq!(a.t, b.t);
        assert_eq!(a.q, b.q);
        assert_eq!(a.v, b.v);
        assert_eq!(a.tau, b.tau);
        assert_eq!(a.input_work, b.input_work);
        assert_eq!(a.dissipated, b.dissipated);
    }
}

#[test]
fn the_stepping_simulator_applies_the_limits() {
    let model = limited(STALL, NO_LOAD, None);
    let mut sim = Sim::new(model.clone(), world("ice"), SolverSettings::default(), 0.01).unwrap();
    let mut top: f64 = 0.0;
    for _ in 0..150 {
        sim.step(&[5.0; 4]).unwrap();
        let vm = model.v_layout.motor;
        top = sim.v()[vm..vm + 4].iter().fold(top, |m, x| m.max(x.abs()));
    }
    eprintln!("Sim, τ_cmd = 5 N·m on ice for 1.5 s: max |θm'| = {top:.3} rad/s");
    assert!(top <= NO_LOAD && top > 0.8 * NO_LOAD, "{top}");
    let e = sim.energy();
    let residual = e.kinetic + e.potential - sim.initial_energy() - e.input_work + e.dissipated;
    eprintln!(
        "Sim energy residual {residual:.3e} J of W_in = {:.4} J",
        e.input_work
    );
    assert!(
        residual.abs() <= 1e-4 * e.input_work.abs(),
        "residual {residual}"
    );
}

fn message(limits: serde_json::Value) -> String {
    let mut json = serde_json::to_value(RobotConfig::preset("paper").unwrap()).unwrap();
    json["motor"]["limits"] = limits;
    match RobotConfig::from_json_value(json) {
        Err(e) => e.to_string(),
        Ok(c) => Model::new(&c).unwrap_err().to_string(),
    }
}

#[test]
fn validation_names_the_fields() {
    use serde_json::json;
    let cases = [
        (
            json!({"stall_torque": 0.0, "no_load_speed": 300.0}),
            "motor.limits.stall_torque",
        ),
        (
            json!({"stall_torque": 1.0, "no_load_speed": -3.0}),
            "motor.limits.no_load_speed",
        ),
        (
            json!({"stall_torque": 1.0, "no_load_speed": 3.0, "power_limit": 0.0}),
            "motor.limits.power_limit",
        ),
        (
            json!({"stall_torque": [1.0, 1.0, -1.0, 1.0], "no_load_speed": 3.0}),
            "motor.limits.stall_torque[2]",
        ),
        (
            json!({"stall_torque": [1.0, 1.0], "no_load_speed": 3.0}),
            "motor.limits.stall_torque",
        ),
        (json!({"no_load_speed": 3.0}), "stall_torque"),
        (
            json!({"stall_torque": 1.0, "no_load_speed": 3.0, "voltage": 12.0}),
            "voltage",
        ),
    ];
    for (limits, field) in cases {
        let m = message(limits.clone());
        assert!(m.contains(field), "{limits}: {m}");
    }
    // Per-wheel values are accepted.
    let mut json = serde_json::to_value(RobotConfig::preset("paper").unwrap()).unwrap();
    json["motor"]["limits"] = json!({"stall_torque": [1.0, 2.0, 3.0, 4.0], "no_load_speed": 100.0});
    let model = Model::new(&RobotConfig::from_json_value(json).unwrap()).unwrap();
    let l = model.motor_limits.as_ref().unwrap();
    assert_eq!(l.stall_torque, vec![1.0, 2.0, 3.0, 4.0]);
    assert!(l.power_limit.iter().all(|p| p.is_infinite()));
}

#[test]
fn the_envelope_is_continuous_and_four_quadrant() {
    let model = limited(2.0, 100.0, Some(30.0));
    let l = model.motor_limits.as_ref().unwrap();
    let close = |tau: f64, w: f64, want: f64| {
        let got = l.delivered(0, tau, w);
        assert!(
            (got - want).abs() < 1e-12,
            "τ_cmd = {tau}, ω = {w}: {got} ≠ {want}"
        );
    };
    // Driving: the stall (current) limit, the DC-motor line, the power limit.
    close(10.0, 0.0, 2.0);
    close(-10.0, 0.0, -2.0);
    close(10.0, 10.0, 1.8);
    close(10.0, 50.0, 0.6);
    close(10.0, 90.0, 0.2);
    // Braking (τ θm' < 0): the stall limit, then the power limit.
    close(-10.0, 10.0, -2.0);
    close(-10.0, 40.0, -0.75);
    // Beyond ω_0 the back-EMF wins: even a positive command brakes.
    close(1.0, 120.0, -0.4);
    assert_eq!(l.delivered(0, 0.3, 10.0), 0.3);
    // Odd symmetry and Lipschitz continuity on a grid.
    let mut prev: Option<f64> = None;
    for i in -2000..=2000 {
        let w = i as f64 * 0.1;
        let t = l.delivered(0, 1.5, w);
        assert_eq!(l.delivered(0, -1.5, -w), -t);
        if let Some(p) = prev {
            assert!((t - p).abs() <= 0.1 * 2.0 + 1e-12, "jump at ω = {w}");
        }
        prev = Some(t);
    }
}

#[test]
fn linearize_b_vanishes_for_a_saturated_wheel() {
    let model = limited(STALL, NO_LOAD, None);
    let w = world("ice");
    let q = equilibrium(&model, &w.terrain, 0.0, 0.0, 0.0).unwrap();
    let mut v = vec![0.0; model.nv];
    let (vm, vs) = (model.v_layout.motor, model.v_layout.spin);
    // Wheel 0 near no-load speed with a large command (saturated on the DC-motor line); wheel 1
    // at rest with a small command (inside the envelope).
    v[vm] = 250.0;
    v[vs] = 250.0;
    let tau = [5.0, 0.5, 0.5, 0.5];
    let lin = linearize(&model, &w, &q, &v, &tau).unwrap();
    let row = model.nq + vm;
    let inside = lin.b[(row + 1, 1)];
    let saturated = lin.b[(row, 0)];
    let column0 = lin.b.column(0).amax();
    eprintln!(
        "linearize: B[θm'_1, τ_1] = {inside:.6e} (1/J_r = {:.6e}), saturated max |B[:, 0]| = \
         {column0:.3e}",
        1.0 / model.motor_inertia
    );
    assert!(
        (inside * model.motor_inertia - 1.0).abs() < 1e-6,
        "{inside}"
    );
    assert!(
        saturated.abs() < 1e-6 && column0 < 1e-6,
        "{saturated} {column0}"
    );
    // Without limits the same column is 1/J_r.
    let free = linearize(&Model::preset("paper").unwrap(), &w, &q, &v, &tau).unwrap();
    assert!((free.b[(row, 0)] * model.motor_inertia - 1.0).abs() < 1e-6);
}
