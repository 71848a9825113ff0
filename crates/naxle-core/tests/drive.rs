//! Drive controllers: the wheel-speed PI (tracking, torque limit, anti-windup) and the twist
//! controller (straight driving, turning with the ICR expansion factor), on loose gravel; the
//! `[drive]` table of scenarios (parsing, validation, runs through `Scenario` and sweeps); the
//! twist controller tracking `(v, ω) = (1 m/s, 0.5 rad/s)` on dry asphalt and on ice.

use naxle_core::{
    simulate, Controller, DriveConfig, Model, NaxleError, ScenarioConfig, ScenarioInput,
    SimOptions, Surface, Terrain, TorqueInput, Trajectory, TwistConfig, WheelSpeedPiConfig, World,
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
        period: PERIOD,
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
        period: PERIOD,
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
        period: PERIOD,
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
        period: PERIOD,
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

/// A scenario with a `[drive]` table (TOML), `extra` appended to the table.
fn drive_toml(drive: &str) -> String {
    format!("robot = \"paper\"\nsurface = \"loose_gravel\"\nt_end = 0.3\n[solver]\ndt_out = 0.01\n[drive]\n{drive}\n")
}

const TWIST: &str = "controller = \"twist\"\nkp = 0.05\nki = 1.0\ntau_max = 1.5\nchi = 1.2\nschedule = [[0.0, 0.5, 0.0], [0.1, 0.0, 1.0]]";

fn build_err(text: &str) -> String {
    match ScenarioConfig::from_toml_str(text, "s.toml") {
        Ok(c) => c.build().unwrap_err().to_string(),
        Err(e) => e.to_string(),
    }
}

#[test]
fn drive_tables_parse_and_are_validated_with_named_fields() {
    let config = ScenarioConfig::from_toml_str(&drive_toml(TWIST), "s.toml").unwrap();
    match &config.drive {
        Some(DriveConfig::Twist(t)) => {
            assert_eq!((t.chi, t.period, t.schedule.len()), (1.2, 0.001, 2));
        }
        other => panic!("{other:?}"),
    }
    assert!(config.torque.is_none());
    let sc = config.build().unwrap();
    assert!(matches!(sc.input, ScenarioInput::Drive(_)));
    // The TOML written back (what `naxle check` prints) parses to the same configuration.
    let back = ScenarioConfig::from_toml_str(&toml::to_string(&config).unwrap(), "b").unwrap();
    assert_eq!(back, config);
    let wheel = "controller = \"wheel_speed\"\nkp = 0.05\nki = 1.0\ntau_max = 1.0\nperiod = 0.002\nschedule = [[0.0, [10.0, 10.0, 10.0, 10.0]]]";
    let sc = ScenarioConfig::from_toml_str(&drive_toml(wheel), "s.toml")
        .unwrap()
        .build()
        .unwrap();
    assert_eq!(sc.input.drive().unwrap().period(), 0.002);

    for (table, needles) in [
        (
            TWIST.replace("kp = 0.05", "kp = -1.0"),
            vec!["`drive.kp`", "-1"],
        ),
        (TWIST.replace("ki = 1.0", "ki = nan"), vec!["`drive.ki`"]),
        (
            TWIST.replace("tau_max = 1.5", "tau_max = 0.0"),
            vec!["`drive.tau_max`"],
        ),
        (TWIST.replace("chi = 1.2", "chi = 0.5"), vec!["`drive.chi`"]),
        (format!("{TWIST}\nperiod = 0.0"), vec!["`drive.period`"]),
        (
            TWIST.replace("[0.1, 0.0, 1.0]", "[0.0, 0.0, 1.0]"),
            vec!["`drive.schedule[1].t_start`"],
        ),
        (
            TWIST.replace("[0.1, 0.0, 1.0]", "[0.1, inf, 1.0]"),
            vec!["`drive.schedule[1] values`"],
        ),
        (
            TWIST.replace("[[0.0, 0.5, 0.0], [0.1, 0.0, 1.0]]", "[]"),
            vec!["`drive.schedule`"],
        ),
        (
            wheel.replace("[10.0, 10.0, 10.0, 10.0]", "[10.0, 10.0]"),
            vec!["drive.schedule[0] values", "expected 4, got 2"],
        ),
        (format!("{TWIST}\nkd = 1.0"), vec!["unknown field `kd`"]),
        (
            TWIST.replace("\"twist\"", "\"pid\""),
            vec!["pid", "twist", "wheel_speed"],
        ),
        (
            TWIST.replace("[0.1, 0.0, 1.0]", "[0.1, 0.0]"),
            vec!["drive"],
        ),
    ] {
        let e = build_err(&drive_toml(&table));
        for n in needles {
            assert!(e.contains(n), "{table}: expected {n:?} in: {e}");
        }
    }
    // Exactly one of `torque` and `drive`.
    let both = drive_toml(TWIST).replace("t_end = 0.3", "t_end = 0.3\ntorque = \"paper\"");
    assert!(
        build_err(&both).contains("either `torque` or `drive`"),
        "{}",
        build_err(&both)
    );
    let neither = "robot = \"paper\"\nsurface = \"ice\"\nt_end = 0.3\n";
    let e = build_err(neither);
    assert!(e.contains("`torque`") && e.contains("`drive`"), "{e}");
    // A Python-style JSON value goes through the same reader, with the path in errors.
    let e = naxle_core::config::from_json::<DriveConfig>(
        &serde_json::json!({"controller": "twist", "kp": "x", "ki": 1.0, "tau_max": 1.0,
                            "schedule": [[0.0, 1.0, 0.0]]}),
        "the drive configuration",
        "torque",
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("kp"), "{e}");
}

#[test]
fn drive_scenarios_run_like_the_controller_and_in_sweeps() {
    let config = ScenarioConfig::from_toml_str(&drive_toml(TWIST), "s.toml").unwrap();
    let sc = config.build().unwrap();
    let a = simulate(&sc.model, &sc.world, sc.torque_input(), &sc.options).unwrap();
    assert!(a.summary.error.is_none(), "{:?}", a.summary.error);
    // Each run starts from cleared integrators: a second run is identical.
    let b = simulate(&sc.model, &sc.world, sc.torque_input(), &sc.options).unwrap();
    assert_eq!(a.trajectory.q, b.trajectory.q);
    // The same as the controller run by hand.
    let Some(DriveConfig::Twist(t)) = &config.drive else {
        unreachable!()
    };
    let mut c = t.build(&sc.model).unwrap();
    let by_hand = simulate(
        &sc.model,
        &sc.world,
        TorqueInput::Controller {
            controller: &mut c,
            period: t.period,
        },
        &sc.options,
    )
    .unwrap();
    assert_eq!(a.trajectory.q, by_hand.trajectory.q);
    assert_eq!(a.trajectory.tau, by_hand.trajectory.tau);

    // A sweep over `drive.chi`: the yaw grows with chi; chi = 1.2 reproduces the scenario run.
    let base = serde_json::to_value(&config).unwrap();
    let chis = [1.0, 1.2, 2.0];
    let variations: Vec<_> = chis
        .iter()
        .map(|c| vec![("drive.chi".to_string(), serde_json::json!(c))])
        .collect();
    let rows = naxle_core::sweep::run_sweep(&base, &variations, 2, true).unwrap();
    for r in &rows {
        assert!(r.metrics.error.is_none(), "{:?}", r.metrics.error);
    }
    let yaw: Vec<f64> = rows.iter().map(|r| r.metrics.yaw).collect();
    assert!(yaw[0] < yaw[1] && yaw[1] < yaw[2], "{yaw:?}");
    let kept = rows[1].run.as_ref().unwrap();
    assert_eq!(kept.trajectory.q, a.trajectory.q);
    assert!(matches!(kept.input, ScenarioInput::Drive(_)));
    // A bad override is the run's error, naming the field.
    let bad = vec![vec![("drive.kp".to_string(), serde_json::json!(-1.0))]];
    let rows = naxle_core::sweep::run_sweep(&base, &bad, 1, false).unwrap();
    let e = rows[0].metrics.error.clone().unwrap();
    assert!(e.contains("drive.kp"), "{e}");
}

/// Twist command `(v, ω)` on `surface`, 4 s: the forward speed and yaw rate averaged over the
/// last second.
fn track_twist(preset: &str, surface: &str, cmd: (f64, f64), tau_max: f64, chi: f64) -> (f64, f64) {
    let model = Model::preset(preset).unwrap();
    let world = World::new(Surface::preset(surface).unwrap(), Terrain::flat());
    let drive = DriveConfig::Twist(TwistConfig {
        kp: 0.05,
        ki: 1.0,
        tau_max,
        chi,
        period: PERIOD,
        schedule: vec![(0.0, cmd.0, cmd.1)],
    })
    .build(&model, "drive")
    .unwrap();
    let mut options = SimOptions::new(4.0);
    options.solver.dt_out = 0.01;
    let out = simulate(
        &model,
        &world,
        TorqueInput::Drive(Box::new(drive)),
        &options,
    )
    .unwrap();
    assert!(out.summary.error.is_none(), "{:?}", out.summary.error);
    let tr = out.trajectory;
    let v = mean_after(&tr, 3.0, |k| forward_and_yaw_rate(&model, &tr, k).0);
    let w = mean_after(&tr, 3.0, |k| forward_and_yaw_rate(&model, &tr, k).1);
    (v, w)
}

/// The Must-show item of issue 19: `(v, ω) = (1 m/s, 0.5 rad/s)` on dry asphalt (the paper
/// robot, `τ_max = 1.5 N·m`, forward speed and yaw rate averaged over the last second of 4 s).
/// The forward speed is tracked to 0.3 %; the yaw rate is not: on dry asphalt the lateral
/// resistance of the wheels caps the yaw rate of this robot near 0.22 rad/s whatever the wheel
/// rates (even turning on the spot with `χ = 3` and `τ_max = 5 N·m`), and with `χ = 1` it
/// reaches 26 % of any command below that cap. With `χ = 3.8` (identified from that ratio) a
/// reachable command, `(1 m/s, 0.1 rad/s)`, is tracked to a few percent. On ice both speed and
/// yaw rate are reported (docs/control.md has the numbers).
#[test]
fn twist_controller_tracks_a_constant_twist_on_asphalt_and_reports_ice() {
    let report = |preset: &str, surface: &str, cmd: (f64, f64), tau_max: f64, chi: f64| {
        let (v, w) = track_twist(preset, surface, cmd, tau_max, chi);
        let (ev, ew) = ((v - cmd.0) / cmd.0, (w - cmd.1) / cmd.1);
        eprintln!(
            "{preset} on {surface}, (v, omega) = {cmd:?}, tau_max = {tau_max}, chi = {chi}: \
             v = {v:.4} m/s (e_v = {:+.2} %), omega = {w:.4} rad/s (e_omega = {:+.1} %)",
            100.0 * ev,
            100.0 * ew
        );
        (ev, ew, w)
    };
    let (ev, _, w) = report("paper", "dry_asphalt", (1.0, 0.5), 1.5, 1.0);
    assert!(ev.abs() < 0.01, "e_v = {ev}");
    assert!(w > 0.1 && w < 0.2, "omega = {w}");
    let (ev, _, w) = report("paper", "dry_asphalt", (1.0, 0.5), 1.5, 3.8);
    assert!(
        ev.abs() < 0.3 && w > 0.15 && w < 0.25,
        "e_v = {ev}, omega = {w}"
    );
    let (_, _, w) = report("paper", "dry_asphalt", (0.0, 0.5), 5.0, 3.0);
    assert!(w > 0.15 && w < 0.25, "omega on the spot = {w}");
    let (ev, ew, _) = report("paper", "dry_asphalt", (1.0, 0.1), 1.5, 3.8);
    assert!(
        ev.abs() < 0.05 && ew.abs() < 0.1,
        "e_v = {ev}, e_omega = {ew}"
    );
    for chi in [1.0, 4.0] {
        let (ev, _, w) = report("paper", "ice", (1.0, 0.5), 1.5, chi);
        assert!(
            ev.abs() < 0.1 && w > 0.0 && w < 0.5,
            "ice: e_v = {ev}, omega = {w}"
        );
    }
}

/// The square presets: on loose gravel the twist-driven path closes (four legs of 0.49 m, four
/// quarter turns); on ice the same commands hardly turn the robot.
#[test]
fn square_presets_close_on_gravel_and_slide_on_ice() {
    let mut ends = Vec::new();
    for name in ["square-gravel", "square-ice"] {
        let sc = ScenarioConfig::preset(name).unwrap().build().unwrap();
        let out = simulate(&sc.model, &sc.world, sc.torque_input(), &sc.options).unwrap();
        assert!(out.summary.error.is_none(), "{:?}", out.summary.error);
        let tr = out.trajectory;
        let leg = 1.0 + naxle_core::scenario::SQUARE_TURN;
        let corner = |i: usize| {
            let k =
                tr.t.iter()
                    .position(|t| (t - (i as f64 * leg + 1.0)).abs() < 1e-9)
                    .unwrap();
            let q = tr.q_at(k);
            (q[0], q[1])
        };
        let q = tr.q_at(tr.len() - 1);
        eprintln!(
            "{name}: corners {:?}, end x = {:.3} m, y = {:.3} m, yaw = {:.4} rad",
            (0..4).map(corner).collect::<Vec<_>>(),
            q[0],
            q[1],
            q[5]
        );
        ends.push((q[0], q[1], q[5], corner(1)));
    }
    let (x, y, yaw, c1) = ends[0];
    assert!(x.hypot(y) < 0.03, "gravel: end ({x}, {y})");
    assert!(
        (yaw - std::f64::consts::TAU).abs() < 0.05,
        "gravel: yaw {yaw}"
    );
    assert!(
        (c1.0 - 0.49).abs() < 0.03 && (c1.1 - 0.49).abs() < 0.03,
        "{c1:?}"
    );
    let (x, _, yaw, _) = ends[1];
    assert!(x > 1.5 && yaw < 0.5, "ice: x = {x}, yaw = {yaw}");
}

/// examples/square_gravel.toml and square_ice.toml are the presets, written out.
#[test]
fn square_examples_are_the_presets() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples");
    for (file, preset) in [
        ("square_gravel.toml", "square-gravel"),
        ("square_ice.toml", "square-ice"),
    ] {
        let text = std::fs::read_to_string(dir.join(file)).unwrap();
        let ex = ScenarioConfig::from_toml_str(&text, file).unwrap();
        let pr = ScenarioConfig::preset(preset).unwrap();
        assert_eq!(ex.surface, pr.surface, "{file}");
        assert_eq!(ex.robot.resolve().unwrap(), pr.robot.resolve().unwrap());
        assert!((ex.t_end - pr.t_end).abs() < 1e-9, "{file}");
        assert_eq!(ex.solver, pr.solver, "{file}");
        let (Some(DriveConfig::Twist(a)), Some(DriveConfig::Twist(b))) = (&ex.drive, &pr.drive)
        else {
            panic!("{file}: twist drives expected");
        };
        assert_eq!(
            (a.kp, a.ki, a.tau_max, a.chi, a.period),
            (b.kp, b.ki, b.tau_max, b.chi, b.period)
        );
        assert_eq!(a.schedule.len(), b.schedule.len());
        for (x, y) in a.schedule.iter().zip(&b.schedule) {
            assert!(
                (x.0 - y.0).abs() < 1e-9 && x.1 == y.1 && x.2 == y.2,
                "{x:?} {y:?}"
            );
        }
    }
}

fn twist_config(schedule: Vec<(f64, f64, f64)>) -> TwistConfig {
    TwistConfig {
        kp: 0.05,
        ki: 1.0,
        tau_max: 1.5,
        chi: 1.0,
        period: PERIOD,
        schedule,
    }
}

/// The commanded path of a twist schedule: a straight segment is `v t` long; a full circle at
/// constant `(v, ω)` closes, every point on the circle of radius `v / ω`; an exact square
/// schedule has its corners where they belong and closes; the points include the breakpoints.
#[test]
fn commanded_path_is_the_exact_unicycle_path_of_the_schedule() {
    use std::f64::consts::{FRAC_PI_2, PI, TAU};
    // Straight: 0.7 m/s for 2 s from (1, 2) heading 30°, after 0.5 s at rest (zero before the
    // first entry).
    let yaw0 = PI / 6.0;
    let path = twist_config(vec![(0.5, 0.7, 0.0)])
        .commanded_path(1.0, 2.0, yaw0, 0.0, 2.5, 0.01)
        .unwrap();
    let first = path[0];
    let last = path[path.len() - 1];
    assert_eq!(first, [0.0, 1.0, 2.0, yaw0]);
    assert_eq!(last[0], 2.5);
    let (dx, dy) = (last[1] - 1.0, last[2] - 2.0);
    assert!((dx.hypot(dy) - 0.7 * 2.0).abs() < 1e-12, "{dx} {dy}");
    assert!((dy.atan2(dx) - yaw0).abs() < 1e-12 && last[3] == yaw0);
    let at_break = path.iter().find(|p| p[0] == 0.5).expect("the breakpoint");
    assert_eq!((at_break[1], at_break[2]), (1.0, 2.0));
    assert!(path
        .windows(2)
        .all(|w| w[1][0] > w[0][0] && w[1][0] - w[0][0] <= 0.01 + 1e-12));

    // A full circle: (0.5 m/s, 0.8 rad/s) for 2π / 0.8 s; radius 0.625 m, centre left of the
    // start.
    let (v, w) = (0.5, 0.8);
    let path = twist_config(vec![(0.0, v, w)])
        .commanded_path(0.0, 0.0, 0.0, 0.0, TAU / w, 1e-3)
        .unwrap();
    let last = path[path.len() - 1];
    assert!(last[1].hypot(last[2]) < 1e-12, "{last:?}");
    assert!((last[3] - TAU).abs() < 1e-12);
    let r = v / w;
    for p in &path {
        assert!((p[1].hypot(p[2] - r) - r).abs() < 1e-12, "{p:?}");
        assert!((p[3] - w * p[0]).abs() < 1e-12);
    }

    // An exact square: 1 s at 0.5 m/s, a quarter turn on the spot in 1 s, four times.
    let mut schedule = Vec::new();
    for i in 0..4 {
        schedule.push((2.0 * i as f64, 0.5, 0.0));
        schedule.push((2.0 * i as f64 + 1.0, 0.0, FRAC_PI_2));
    }
    let path = twist_config(schedule)
        .commanded_path(0.0, 0.0, 0.0, 0.0, 8.0, 0.05)
        .unwrap();
    let at = |t: f64| *path.iter().find(|p| p[0] == t).expect("a breakpoint");
    for (i, corner) in [(0.5, 0.0), (0.5, 0.5), (0.0, 0.5), (0.0, 0.0)]
        .into_iter()
        .enumerate()
    {
        let (arrive, leave) = (at(2.0 * i as f64 + 1.0), at(2.0 * i as f64 + 2.0));
        for p in [arrive, leave] {
            assert!(
                (p[1] - corner.0).abs() < 1e-12 && (p[2] - corner.1).abs() < 1e-12,
                "corner {i}: {p:?}"
            );
        }
        assert!((leave[3] - FRAC_PI_2 * (i + 1) as f64).abs() < 1e-12);
    }

    // The square presets' commands: each turn is 1 rad/s for SQUARE_TURN s, sized for gravel
    // (where a turn reaches about 94 % of the command), so the commanded path turns by more
    // than a quarter at each corner.
    let sc = ScenarioConfig::preset("square-gravel").unwrap();
    let Some(DriveConfig::Twist(t)) = &sc.drive else {
        panic!("a twist drive");
    };
    let path = t
        .commanded_path(0.0, 0.0, 0.0, 0.0, sc.t_end, 0.01)
        .unwrap();
    let first_corner = path.iter().find(|p| p[0] == 1.0).unwrap();
    assert!((first_corner[1] - 0.5).abs() < 1e-12 && first_corner[2] == 0.0);
    let last = path[path.len() - 1];
    let turn = naxle_core::scenario::SQUARE_TURN;
    assert!((last[3] - 4.0 * turn).abs() < 1e-12, "{last:?}");
    eprintln!("square-gravel commanded end: {last:?}");

    // Errors name the field.
    let cfg = twist_config(vec![(1.0, 0.5, 0.0), (1.0, 0.0, 1.0)]);
    let e = cfg
        .commanded_path(0.0, 0.0, 0.0, 0.0, 2.0, 0.01)
        .unwrap_err();
    assert!(e.to_string().contains("schedule[1].t_start"), "{e}");
    let cfg = twist_config(vec![(0.0, 0.5, 0.0)]);
    for (args, field) in [
        ((f64::NAN, 0.0, 1.0, 0.01), "x0"),
        ((0.0, 1.0, 0.5, 0.01), "t_end"),
        ((0.0, 0.0, 1.0, 0.0), "dt"),
        ((0.0, 0.0, 1e9, 1e-3), "dt"),
    ] {
        let (x0, t0, t_end, dt) = args;
        let e = cfg.commanded_path(x0, 0.0, 0.0, t0, t_end, dt).unwrap_err();
        assert!(e.to_string().contains(field), "{field}: {e}");
    }
    // An empty span is the start alone.
    let path = cfg.commanded_path(0.0, 0.0, 0.0, 1.0, 1.0, 0.01).unwrap();
    assert_eq!(path, vec![[1.0, 0.0, 0.0, 0.0]]);
}
