//! Drive controllers: the wheel-speed PI (tracking, torque limit, anti-windup) and the twist
//! controller (straight driving, turning with the ICR expansion factor), on loose gravel.

use naxle_core::{
    simulate, Controller, Model, NaxleError, SimOptions, Surface, Terrain, TorqueInput, Trajectory,
    TwistConfig, WheelSpeedPiConfig, World,
};

const PERIOD: f64 = 1e-3;

fn gravel() -> World {
    World::new(Surface::preset("loose_gravel").unwrap(), Terrain::flat())
}

fn run(model: &Model, controller: &mut dyn Controller, t_end: f64) -> Trajectory {
    let mut options = SimOptions::new(t_end);
    options.solver.dt_out = 0.01;
    let out = simulate(
        model,
        &gravel(),
        TorqueInput::Controller {
            controller,
            period: PERIOD,
        },
        &options,
    )
    .unwrap();
    assert!(out.summary.error.is_none(), "{:?}", out.summary.error);
    out.trajectory
}

/// Forward speed `x' cos ψ + y' sin ψ` and yaw rate `ψ'` at sample `k`.
fn forward_and_yaw_rate(model: &Model, tr: &Trajectory, k: usize) -> (f64, f64) {
    let (q, v) = (tr.q_at(k), tr.v_at(k));
    let psi = q[5];
    let yaw_rate = if model.rigid { v[2] } else { v[5] };
    (v[0] * psi.cos() + v[1] * psi.sin(), yaw_rate)
}

fn pi(model: &Model, schedule: Vec<(f64, Vec<f64>)>, tau_max: f64) -> naxle_core::WheelSpeedPi {
    WheelSpeedPiConfig {
        kp: 0.05,
        ki: 1.0,
        tau_max,
        schedule,
    }
    .build(model)
    .unwrap()
}

#[test]
fn wheel_pi_tracks_a_constant_rate_within_the_torque_limit() {
    let model = Model::preset("paper").unwrap();
    let w = model.n_wheels;
    let target = 12.5;
    let tau_max = 1.5;
    let mut c = pi(&model, vec![(0.0, vec![target; w])], tau_max);
    let tr = run(&model, &mut c, 2.0);
    let spin = model.v_layout.spin;
    let mut worst = 0.0f64;
    for k in 0..tr.len() {
        let tau = &tr.tau[k * w..(k + 1) * w];
        assert!(tau.iter().all(|t| t.abs() <= tau_max), "t = {}", tr.t[k]);
        if tr.t[k] >= 1.0 {
            let v = tr.v_at(k);
            for j in 0..w {
                worst = worst.max((v[spin + j] - target).abs() / target);
            }
        }
    }
    eprintln!("wheel PI: worst relative error after 1 s: {worst:e}");
    assert!(worst < 0.03, "worst relative tracking error {worst}");
}

#[test]
fn anti_windup_keeps_the_integrator_bounded_and_recovers() {
    let model = Model::preset("paper").unwrap();
    let w = model.n_wheels;
    let tau_max = 0.3;
    // 1000 rad/s is out of reach with 0.3 N·m on gravel for 1 s; then 10 rad/s.
    let mut c = pi(
        &model,
        vec![(0.0, vec![1000.0; w]), (1.0, vec![10.0; w])],
        tau_max,
    );
    // Conditional integration: k_i |I| stays within the limit at every tick (the error is
    // positive while the output saturates, negative after the drop, when I only shrinks).
    let ki = 1.0;
    let mut max_integral = 0.0f64;
    let mut wrapped = |t: f64, q: &[f64], v: &[f64], tau: &mut [f64]| {
        c.torques(t, q, v, tau)?;
        for &i in c.integral() {
            max_integral = max_integral.max(ki * i.abs());
        }
        Ok(())
    };
    let tr = run(&model, &mut wrapped, 2.5);
    assert!(
        max_integral <= tau_max + 1e-12,
        "k_i |I| reached {max_integral}"
    );
    let spin = model.v_layout.spin;
    // No windup: from the first sample after the drop the torque brakes at the limit (a wound-up
    // integrator would keep driving at +tau_max), until the rate nears 10 rad/s.
    let k_drop = tr.t.iter().position(|t| *t >= 1.01).unwrap();
    for j in 0..w {
        assert_eq!(tr.tau[k_drop * w + j], -tau_max, "wheel {j} brakes at once");
    }
    // Recovery: the braking is limited by tau_max (the whole robot decelerates through the
    // traction); 1 s after the drop the rates are within 5 % of 10 rad/s.
    let mut worst = 0.0f64;
    let mut settled = None;
    for k in 0..tr.len() {
        let v = tr.v_at(k);
        if settled.is_none() && tr.t[k] > 1.0 && (0..w).all(|j| (v[spin + j] - 10.0).abs() < 0.5) {
            settled = Some(tr.t[k]);
        }
        if tr.t[k] >= 2.0 {
            let v = tr.v_at(k);
            for j in 0..w {
                worst = worst.max((v[spin + j] - 10.0).abs() / 10.0);
            }
        }
    }
    let k1 = tr.t.iter().position(|t| *t >= 0.99).unwrap();
    eprintln!(
        "anti-windup: max k_i |I| {max_integral:.4} N·m, rate at 0.99 s {:.2} rad/s, within 5 % of 10 rad/s at t = {settled:?}, \
         worst error after 2 s {worst:e}",
        tr.v_at(k1)[spin]
    );
    assert!(worst < 0.05, "recovery error {worst}");
}

fn twist(model: &Model, v: f64, omega: f64, chi: f64) -> naxle_core::TwistController {
    TwistConfig {
        kp: 0.05,
        ki: 1.0,
        tau_max: 1.5,
        chi,
        schedule: vec![(0.0, v, omega)],
    }
    .build(model)
    .unwrap()
}

/// Mean of `f(k)` over the samples with `t >= t0`.
fn mean_after(tr: &Trajectory, t0: f64, f: impl Fn(usize) -> f64) -> f64 {
    let ks: Vec<usize> = (0..tr.len()).filter(|&k| tr.t[k] >= t0).collect();
    ks.iter().map(|&k| f(k)).sum::<f64>() / ks.len() as f64
}

#[test]
fn twist_controller_drives_straight() {
    for preset in ["paper", "paper_rigid", "six_wheel"] {
        let model = Model::preset(preset).unwrap();
        let mut c = twist(&model, 0.5, 0.0, 1.0);
        let sides: Vec<f64> = (0..model.n_wheels)
            .map(|j| if j % 2 == 0 { -1.0 } else { 1.0 })
            .collect();
        assert_eq!(
            c.sides(),
            &sides[..],
            "{preset}: even wheels right, odd left"
        );
        let tr = run(&model, &mut c, 2.0);
        let speed = mean_after(&tr, 1.0, |k| forward_and_yaw_rate(&model, &tr, k).0);
        let yaw = tr.q_at(tr.len() - 1)[5];
        eprintln!("{preset}: twist (0.5, 0): forward speed {speed:.4} m/s, final yaw {yaw:e}");
        assert!((speed - 0.5).abs() < 0.05 * 0.5, "{preset}: speed {speed}");
        assert!(yaw.abs() < 1e-6, "{preset}: yaw {yaw}");
    }
}

#[test]
fn twist_controller_turns_better_with_icr_expansion() {
    let model = Model::preset("paper").unwrap();
    let mut rates = Vec::new();
    for chi in [1.0, 1.5] {
        let mut c = twist(&model, 0.0, 0.5, chi);
        let tr = run(&model, &mut c, 2.0);
        let rate = mean_after(&tr, 1.0, |k| forward_and_yaw_rate(&model, &tr, k).1);
        eprintln!("twist (0, 0.5 rad/s), chi = {chi}: yaw rate {rate:.4} rad/s");
        rates.push(rate);
    }
    assert!(rates[0] > 0.0, "counter-clockwise command turns left");
    // The wheel-speed difference grows with chi, and so does the yaw rate.
    assert!(rates[1] > rates[0], "chi = 1.5 turns faster than chi = 1");
}

#[test]
fn configurations_are_validated_with_named_fields() {
    let model = Model::preset("paper").unwrap();
    let name = |e: NaxleError| match e {
        NaxleError::InvalidParameter { name, .. }
        | NaxleError::DimensionMismatch { what: name, .. }
        | NaxleError::NonFiniteInput { what: name, .. } => name,
        other => panic!("unexpected {other}"),
    };
    let good = WheelSpeedPiConfig {
        kp: 0.1,
        ki: 1.0,
        tau_max: 1.0,
        schedule: vec![(0.0, vec![1.0; 4])],
    };
    let mut c = good.clone();
    c.kp = -1.0;
    assert_eq!(name(c.build(&model).unwrap_err()), "kp");
    let mut c = good.clone();
    c.ki = f64::NAN;
    assert_eq!(name(c.build(&model).unwrap_err()), "ki");
    let mut c = good.clone();
    c.tau_max = 0.0;
    assert_eq!(name(c.build(&model).unwrap_err()), "tau_max");
    let mut c = good.clone();
    c.schedule = vec![(1.0, vec![1.0; 4]), (0.5, vec![1.0; 4])];
    assert_eq!(name(c.build(&model).unwrap_err()), "schedule[1].t_start");
    let mut c = good.clone();
    c.schedule = vec![(0.0, vec![1.0; 3])];
    assert_eq!(name(c.build(&model).unwrap_err()), "schedule[0] values");
    let mut c = good.clone();
    c.schedule = vec![];
    assert_eq!(name(c.build(&model).unwrap_err()), "schedule");
    let twist = TwistConfig {
        kp: 0.1,
        ki: 1.0,
        tau_max: 1.0,
        chi: 0.9,
        schedule: vec![(0.0, 0.5, 0.0)],
    };
    assert_eq!(name(twist.build(&model).unwrap_err()), "chi");
    let mut t = twist.clone();
    t.chi = 1.0;
    t.schedule = vec![(0.0, f64::NAN, 0.0)];
    assert_eq!(name(t.build(&model).unwrap_err()), "schedule[0] values");
    // serde: unknown keys rejected, chi defaults to 1.
    let parsed: TwistConfig = serde_json::from_value(serde_json::json!({
        "kp": 0.1, "ki": 1.0, "tau_max": 1.0, "schedule": [[0.0, 0.5, 0.0]]
    }))
    .unwrap();
    assert_eq!(parsed.chi, 1.0);
    assert!(
        serde_json::from_value::<WheelSpeedPiConfig>(serde_json::json!({
            "kp": 0.1, "ki": 1.0, "tau_max": 1.0, "schedule": [], "kd": 1.0
        }))
        .is_err()
    );
}
