//! The simulation driver: energy laws on whole runs, the paper's cases, breakpoints, control
//! ticks, the output grid and input checking.

use std::ops::ControlFlow;

use naxle_core::config::{PerWheel, StageConfig};
use naxle_core::{
    run, simulate, Method, Model, NaxleError, RobotConfig, Sample, SampleObserver, ScenarioConfig,
    SimOptions, Surface, SurfaceConfig, TorqueInput, TorqueSchedule, Trajectory, World,
};

fn frictionless() -> Surface {
    let table =
        serde_json::json!({"model": "linear", "Cx": 0.0, "Cy": 0.0, "rolling_resistance": 0.0});
    Surface::new(&SurfaceConfig::from_json_value(table).unwrap()).unwrap()
}

fn undamped_paper() -> Model {
    let mut c = RobotConfig::preset("paper").unwrap();
    let undamp = |s: &mut Option<StageConfig>| s.as_mut().unwrap().damping = PerWheel::Scalar(0.0);
    undamp(&mut c.upper);
    undamp(&mut c.lower);
    Model::new(&c).unwrap()
}

#[test]
fn conservative_run_conserves_energy_over_two_seconds() {
    let model = undamped_paper();
    let surface = World::from(frictionless());
    let mut q0 =
        naxle_core::equilibrium(&model, &naxle_core::Terrain::flat(), 0.0, 0.0, 0.3).unwrap();
    q0[2] += 0.004;
    q0[3] = 0.02;
    q0[4] = -0.03;
    let l = model.q_layout;
    q0[l.spin] = 0.01;
    q0[l.height + 1] += 0.002;
    let mut v0 = vec![0.0; model.nv];
    v0[0] = 0.5;
    v0[5] = 0.8;
    v0[6] = 3.0;
    v0[model.v_layout.motor + 2] = -2.0;
    let schedule = TorqueSchedule::new(vec![(0.0, vec![0.0; 4])], 4).unwrap();
    let mut options = SimOptions::new(2.0);
    options.q0 = Some(q0);
    options.v0 = Some(v0);
    options.solver.rtol = 1e-9;
    options.solver.atol = 1e-12;
    options.solver.dt_out = 0.01;
    let out = simulate(&model, &surface, TorqueInput::Schedule(&schedule), &options).unwrap();
    assert!(out.summary.error.is_none());
    let tr = &out.trajectory;
    let e: Vec<f64> = (0..tr.len())
        .map(|k| tr.kinetic[k] + tr.potential[k])
        .collect();
    let drift = e.iter().map(|x| (x - e[0]).abs()).fold(0.0, f64::max) / e[0].abs();
    assert!(drift <= 1e-6, "relative energy drift {drift:e}");
    // The run is not trivial: energy moves between kinetic and potential.
    let t_range = tr.kinetic.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
        - tr.kinetic.iter().cloned().fold(f64::INFINITY, f64::min);
    assert!(t_range > 1e-3, "kinetic energy barely changes: {t_range}");
    assert!(
        tr.dissipated.iter().all(|d| d.abs() < 1e-9)
            && tr.input_work.iter().all(|w| w.abs() < 1e-12)
    );
}

#[test]
fn power_balance_holds_over_paper_case1() {
    let mut sc = ScenarioConfig::preset("paper-case1").unwrap();
    sc.solver.rtol = 1e-8;
    sc.solver.atol = 1e-10;
    let sc = sc.build().unwrap();
    let out = simulate(&sc.model, &sc.world, sc.torque_input(), &sc.options).unwrap();
    assert!(out.summary.error.is_none());
    let tr = &out.trajectory;
    let scale = tr
        .input_work
        .last()
        .unwrap()
        .abs()
        .max(tr.dissipated.last().unwrap().abs());
    assert!(scale > 100.0, "the motors do work: {scale}");
    let worst = tr
        .balance_residual()
        .iter()
        .map(|r| r.abs())
        .fold(0.0, f64::max);
    assert!(
        worst / scale <= 1e-6,
        "energy balance residual {worst:e} J of {scale:e} J"
    );
}

#[test]
fn all_paper_cases_run_four_seconds_from_rest() {
    for name in ["paper-case1", "paper-case2", "paper-case3", "paper-case4"] {
        let sc = ScenarioConfig::preset(name).unwrap().build().unwrap();
        let out = simulate(&sc.model, &sc.world, sc.torque_input(), &sc.options).unwrap();
        assert!(
            out.summary.error.is_none(),
            "{name}: {:?}",
            out.summary.error
        );
        let tr = &out.trajectory;
        assert_eq!(
            tr.len(),
            4001,
            "{name}: 1 ms grid over 4 s including both ends"
        );
        assert_eq!(*tr.t.last().unwrap(), 4.0);
        assert!(tr.q.iter().all(|x| x.is_finite()));
        let q_end = tr.q_at(tr.len() - 1);
        assert!(q_end[0].hypot(q_end[1]) > 0.5, "{name}: the robot moved");
        assert!(out.summary.stats.accepted_steps > 100);
        let scale = tr.input_work.last().unwrap().abs();
        let worst = tr
            .balance_residual()
            .iter()
            .map(|r| r.abs())
            .fold(0.0, f64::max);
        assert!(worst / scale < 1e-5, "{name}: balance {worst:e}");
    }
}

#[derive(Default)]
struct Steps {
    steps: Vec<(f64, f64)>,
    samples: Vec<f64>,
    taus: Vec<Vec<f64>>,
}

impl SampleObserver for Steps {
    fn on_sample(&mut self, s: &Sample<'_>) -> ControlFlow<()> {
        self.samples.push(s.t);
        self.taus.push(s.tau.to_vec());
        ControlFlow::Continue(())
    }
    fn on_step(&mut self, t_old: f64, t: f64) -> ControlFlow<()> {
        self.steps.push((t_old, t));
        ControlFlow::Continue(())
    }
}

#[test]
fn no_step_straddles_a_schedule_breakpoint() {
    let model = Model::preset("paper").unwrap();
    let surface = World::from(Surface::preset("ice").unwrap());
    let breaks = [0.0, 0.0123, 0.05, 0.0777];
    let schedule = TorqueSchedule::new(
        breaks
            .iter()
            .enumerate()
            .map(|(i, &t)| (t, vec![i as f64 * 0.3; 4]))
            .collect(),
        4,
    )
    .unwrap();
    let mut options = SimOptions::new(0.1);
    options.solver.dt_out = 0.005;
    let mut obs = Steps::default();
    let summary = run(
        &model,
        &surface,
        TorqueInput::Schedule(&schedule),
        &options,
        &mut obs,
    )
    .unwrap();
    assert!(summary.error.is_none());
    for &b in &breaks[1..] {
        assert!(
            obs.steps.iter().all(|&(a, c)| !(a < b && c > b)),
            "a step straddles {b}"
        );
        assert!(
            obs.steps.iter().any(|&(_, c)| c == b),
            "a step ends exactly at {b}"
        );
    }
    // Output grid: 0, 0.005, …, 0.1 — 21 samples, sorted, torques as scheduled at each time.
    assert_eq!(obs.samples.len(), 21);
    assert!(obs.samples.windows(2).all(|w| w[1] > w[0]));
    for (t, tau) in obs.samples.iter().zip(&obs.taus) {
        assert_eq!(tau.as_slice(), schedule.at(*t), "torque at t = {t}");
    }
}

#[test]
fn controller_is_sampled_at_its_period_and_held() {
    let model = Model::preset("paper").unwrap();
    let surface = World::from(Surface::preset("loose_gravel").unwrap());
    let mut ticks = Vec::new();
    let mut controller = |t: f64, _q: &[f64], v: &[f64], tau: &mut [f64]| -> Result<(), String> {
        ticks.push(t);
        // Proportional wheel-speed loop towards 20 rad/s.
        for j in 0..4 {
            tau[j] = 0.05 * (20.0 - v[6 + j]);
        }
        Ok(())
    };
    let mut options = SimOptions::new(0.5);
    options.solver.dt_out = 0.01;
    let mut obs = Steps::default();
    let summary = run(
        &model,
        &surface,
        TorqueInput::Controller {
            controller: &mut controller,
            period: 0.02,
        },
        &options,
        &mut obs,
    )
    .unwrap();
    assert!(summary.error.is_none());
    assert_eq!(ticks.len(), 25, "ticks at 0, 0.02, …, 0.48");
    for (k, t) in ticks.iter().enumerate() {
        assert!((t - 0.02 * k as f64).abs() < 1e-12);
    }
    for k in 1..25 {
        let b = 0.02 * k as f64;
        assert!(
            obs.steps
                .iter()
                .all(|&(a, c)| !(a < b - 1e-12 && c > b + 1e-12)),
            "a step straddles tick {b}"
        );
    }
}

#[test]
fn controller_error_ends_the_run_with_its_message() {
    let model = Model::preset("paper").unwrap();
    let surface = World::from(Surface::preset("ice").unwrap());
    let mut controller = |t: f64, _q: &[f64], _v: &[f64], tau: &mut [f64]| -> Result<(), String> {
        tau.fill(0.1);
        if t > 0.05 {
            Err("sensor dropout".into())
        } else {
            Ok(())
        }
    };
    let mut tr = Trajectory::new(&model);
    let summary = run(
        &model,
        &surface,
        TorqueInput::Controller {
            controller: &mut controller,
            period: 0.01,
        },
        &SimOptions::new(0.2),
        &mut tr,
    )
    .unwrap();
    match summary.error {
        Some(NaxleError::Controller { t, ref message }) => {
            assert!(
                (t - 0.06).abs() < 1e-9 && message == "sensor dropout",
                "{t} {message}"
            );
        }
        ref e => panic!("expected a controller error, got {e:?}"),
    }
    assert!(tr.len() >= 60 && *tr.t.last().unwrap() <= 0.06 + 1e-12);
}

#[test]
fn solver_failure_returns_the_trajectory_so_far() {
    let sc = ScenarioConfig::preset("paper-case1")
        .unwrap()
        .build()
        .unwrap();
    let mut options = sc.options.clone();
    options.solver.max_steps = 200;
    let out = simulate(&sc.model, &sc.world, sc.torque_input(), &options).unwrap();
    match out.summary.error {
        Some(NaxleError::Solver(naxle_core::integrate::SolverError::TooManySteps { t, steps })) => {
            assert!(steps >= 200 && t > 0.0 && t < 4.0);
            assert_eq!(
                *out.trajectory.t.last().unwrap(),
                t,
                "the last accepted state is recorded"
            );
        }
        e => panic!("expected TooManySteps, got {e:?}"),
    }
}

#[test]
fn rk4_method_agrees_with_rk45() {
    let sc = ScenarioConfig::preset("paper-case2")
        .unwrap()
        .build()
        .unwrap();
    let mut options = sc.options.clone();
    options.t_end = 0.3;
    options.solver.dt_out = 0.1;
    let a = simulate(&sc.model, &sc.world, sc.torque_input(), &options).unwrap();
    options.solver.method = Method::Rk4;
    options.solver.dt = 1e-4;
    let b = simulate(&sc.model, &sc.world, sc.torque_input(), &options).unwrap();
    assert_eq!(b.trajectory.len(), 4);
    assert_eq!(b.summary.stats.accepted_steps, 3000);
    let (qa, qb) = (a.trajectory.q_at(3), b.trajectory.q_at(3));
    for i in 0..qa.len() {
        assert!(
            (qa[i] - qb[i]).abs() < 1e-4 * (1.0 + qa[i].abs()),
            "q[{i}]: {} vs {}",
            qa[i],
            qb[i]
        );
    }
}

#[test]
fn bad_inputs_are_rejected_before_running() {
    let model = Model::preset("paper").unwrap();
    let surface = World::from(Surface::preset("ice").unwrap());
    let schedule = TorqueSchedule::paper(4);
    let go = |o: &SimOptions| {
        simulate(&model, &surface, TorqueInput::Schedule(&schedule), o)
            .unwrap_err()
            .to_string()
    };
    let mut o = SimOptions::new(1.0);
    o.q0 = Some(vec![0.0; 3]);
    assert!(go(&o).contains("expected 26, got 3"), "{}", go(&o));
    let mut o = SimOptions::new(1.0);
    o.v0 = Some(vec![f64::NAN; 18]);
    assert!(go(&o).contains("non-finite"), "{}", go(&o));
    let o = SimOptions::new(-1.0);
    assert!(go(&o).contains("t_end"), "{}", go(&o));
    let mut o = SimOptions::new(1.0);
    o.solver.rtol = 0.0;
    assert!(go(&o).contains("solver.rtol"), "{}", go(&o));
    let e = TorqueSchedule::new(vec![(0.0, vec![1.0; 4]), (0.0, vec![0.0; 4])], 4)
        .unwrap_err()
        .to_string();
    assert!(e.contains("increase strictly"), "{e}");
    let e = TorqueSchedule::new(vec![(0.0, vec![1.0; 3])], 4)
        .unwrap_err()
        .to_string();
    assert!(e.contains("expected 4, got 3"), "{e}");
}

#[test]
fn equal_torques_drive_straight_and_turn_schedule_turns_right() {
    // Paper schedule: [1, 2) s left wheels (odd j) 2 N·m, right 0 → yaw rate negative (clockwise).
    let sc = ScenarioConfig::preset("paper-case1")
        .unwrap()
        .build()
        .unwrap();
    let mut options = sc.options.clone();
    options.t_end = 1.5;
    let out = simulate(&sc.model, &sc.world, sc.torque_input(), &options).unwrap();
    let tr = &out.trajectory;
    let at1 = tr.q_at(1000);
    assert!(
        at1[5].abs() < 1e-9 && at1[1].abs() < 1e-9 && at1[0] > 1.0,
        "straight until t = 1: {at1:?}"
    );
    let end = tr.q_at(tr.len() - 1);
    assert!(end[5] < -0.1, "turns right: yaw {}", end[5]);
}

/// Every sample as an observer sees it, flattened: what a recording of it would contain.
#[derive(Default)]
struct Everything(Vec<Vec<f64>>);

impl SampleObserver for Everything {
    fn on_sample(&mut self, s: &Sample<'_>) -> ControlFlow<()> {
        let p = s.power;
        let mut row = vec![s.t, s.input_work, s.dissipated];
        row.extend([s.energy.kinetic, s.energy.potential, s.energy.dissipation]);
        row.extend([p.input, p.traction, p.rolling, p.damping, p.total]);
        row.extend_from_slice(s.q);
        row.extend_from_slice(s.v);
        row.extend_from_slice(s.vdot);
        row.extend_from_slice(s.tau);
        for column in s.wheels.columns() {
            row.extend_from_slice(column);
        }
        self.0.push(row);
        ControlFlow::Continue(())
    }
}

#[test]
fn a_replayed_trajectory_gives_the_samples_of_the_live_run_bit_for_bit() {
    let mut config = ScenarioConfig::preset("uneven-turn").unwrap();
    config.t_end = 0.05;
    config.solver.dt_out = 0.01;
    let sc = config.build().unwrap();
    let mut live = Everything::default();
    let mut trajectory = Trajectory::new(&sc.model);
    let mut both = naxle_core::simulate::Tee(&mut live, &mut trajectory);
    let input = sc.torque_input();
    let summary = run(&sc.model, &sc.world, input, &sc.options, &mut both).unwrap();
    assert!(summary.error.is_none());
    let mut replayed = Everything::default();
    let complete = naxle_core::replay(&sc.model, &sc.world, &trajectory, &mut replayed).unwrap();
    assert!(complete);
    assert_eq!(live.0.len(), 6);
    // v' and the power terms are not stored in a trajectory: the replay recomputes them.
    let nonzero_vdot = live.0[3].iter().any(|x| *x != 0.0);
    assert!(nonzero_vdot);
    for (k, (a, b)) in live.0.iter().zip(&replayed.0).enumerate() {
        assert_eq!(a.len(), b.len());
        for (i, (x, y)) in a.iter().zip(b).enumerate() {
            assert_eq!(x.to_bits(), y.to_bits(), "sample {k} entry {i}: {x} vs {y}");
        }
    }
    // A trajectory of another robot is refused, naming what does not fit.
    let other = Model::preset("six_wheel").unwrap();
    let err = naxle_core::replay(
        &other,
        &World::from(frictionless()),
        &trajectory,
        &mut replayed,
    );
    assert!(
        matches!(err, Err(NaxleError::DimensionMismatch { .. })),
        "{err:?}"
    );
    let mut broken = trajectory.clone();
    broken.wheels.force_y.pop();
    let err = naxle_core::replay(&sc.model, &sc.world, &broken, &mut replayed).unwrap_err();
    assert!(err.to_string().contains("wheels.force_y"), "{err}");
}

/// A run that blows up names the state component that went non-finite (`theta_m_3`, not "state
/// component 21"): fixed-step RK4 at 1 ms on ice is beyond its stability limit.
#[test]
fn a_blown_up_run_names_the_state_component() {
    let mut config = ScenarioConfig::preset("paper-case2").unwrap();
    config.solver.method = naxle_core::Method::Rk4;
    config.solver.dt = 1e-3;
    config.t_end = 1.0;
    let sc = config.build().unwrap();
    let out = simulate(&sc.model, &sc.world, sc.torque_input(), &sc.options).unwrap();
    let e = out.summary.error.expect("RK4 at 1 ms on ice diverges");
    let naxle_core::NaxleError::Solver(naxle_core::integrate::SolverError::NonFinite {
        index,
        name,
        ..
    }) = &e
    else {
        panic!("{e}");
    };
    let nq = sc.model.nq;
    let expected = if *index < nq {
        sc.model.q_names()[*index].clone()
    } else {
        sc.model.v_names()[*index - nq].clone()
    };
    assert_eq!(name.as_deref(), Some(expected.as_str()));
    let message = e.to_string();
    assert!(
        message.contains(&format!("`{expected}` (state component {index})")),
        "{message}"
    );
}
