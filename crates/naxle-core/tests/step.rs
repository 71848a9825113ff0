//! The stepping simulator `Sim` and the batch `SimBatch`: stepping equals `simulate` with a
//! schedule whose breakpoints are the step boundaries, reset states, input errors, solver
//! failures, the discrete Jacobians, and batches equal to single simulators.

use naxle_core::{
    equilibrium, simulate, Method, Model, NaxleError, Sim, SimBatch, SimOptions, SolverSettings,
    Surface, Terrain, TerrainConfig, TorqueInput, TorqueSchedule, World,
};

fn paper() -> Model {
    Model::preset("paper").unwrap()
}

fn gravel() -> World {
    World::flat(Surface::preset("loose_gravel").unwrap())
}

fn settings(method: Method) -> SolverSettings {
    SolverSettings {
        method,
        dt: 1e-4,
        ..SolverSettings::default()
    }
}

/// A torque schedule with a new value at every step: `τ_k` for step `k`.
fn torques(k: usize, w: usize) -> Vec<f64> {
    (0..w)
        .map(|j| {
            1.0 + 0.5 * ((k as f64) * 0.7 + j as f64).sin() + if j % 2 == 1 { 0.3 } else { 0.0 }
        })
        .collect()
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

#[test]
fn stepping_equals_simulate_with_breakpoints_at_the_step_boundaries() {
    for method in Method::ALL {
        let model = paper();
        let world = gravel();
        let dt = 0.01;
        let n = 30;
        let w = model.n_wheels;
        let mut solver = settings(method);
        solver.dt_out = dt;
        let mut sim = Sim::new(model.clone(), world.clone(), solver.clone(), dt).unwrap();
        let mut states = vec![(sim.q().to_vec(), sim.v().to_vec())];
        let mut energies = vec![sim.energy()];
        for k in 0..n {
            sim.step(&torques(k, w)).unwrap();
            states.push((sim.q().to_vec(), sim.v().to_vec()));
            energies.push(sim.energy());
        }
        assert!((sim.t() - n as f64 * dt).abs() < 1e-15);
        let schedule =
            TorqueSchedule::new((0..n).map(|k| (k as f64 * dt, torques(k, w))).collect(), w)
                .unwrap();
        let mut options = SimOptions::new(n as f64 * dt);
        options.solver = solver;
        let out = simulate(&model, &world, TorqueInput::Schedule(&schedule), &options).unwrap();
        assert!(out.summary.error.is_none());
        let tr = &out.trajectory;
        assert_eq!(tr.len(), n + 1);
        let mut worst: f64 = 0.0;
        for (k, (q, v)) in states.iter().enumerate() {
            assert!((tr.t[k] - k as f64 * dt).abs() < 1e-12);
            worst = worst
                .max(max_diff(q, tr.q_at(k)))
                .max(max_diff(v, tr.v_at(k)));
            worst = worst
                .max((energies[k].input_work - tr.input_work[k]).abs())
                .max((energies[k].dissipated - tr.dissipated[k]).abs());
            if k > 0 {
                // The kinetic and potential energies of a sample do not depend on τ.
                worst = worst.max((energies[k].kinetic - tr.kinetic[k]).abs());
                worst = worst.max((energies[k].potential - tr.potential[k]).abs());
            }
        }
        assert!(worst <= 1e-12, "{method:?}: largest difference {worst:e}");
        // The robot moved and the energy balance holds.
        assert!(sim.q()[0] > 0.01, "x = {}", sim.q()[0]);
        let e = sim.energy();
        let residual =
            e.kinetic + e.potential - sim.initial_energy() - (e.input_work - e.dissipated);
        // The implicit methods damp the stiff torsion mode numerically (see
        // `the_implicit_methods_balance_residual_shrinks_with_its_step`): -4.5e-3 J here with
        // ROS2, -2.1e-2 J with the first-order Euler method, of 55 J of input work.
        let bound = match method {
            Method::Implicit => 1e-2,
            Method::ImplicitEuler => 5e-2,
            _ => 1e-3,
        };
        assert!(
            residual.abs() < bound,
            "{method:?}: energy residual {residual:e}"
        );
        let stats = sim.stats();
        assert!(stats.accepted_steps >= n as u64 && stats.rhs_evaluations > 0);
    }
}

#[test]
fn reset_gives_the_equilibrium_and_the_given_states() {
    let model = paper();
    let bump = TerrainConfig::Ridge {
        position: 0.5,
        width: 0.3,
        height: 0.03,
        direction_deg: 0.0,
    };
    let terrain = Terrain::new(&[bump], None).unwrap();
    let world = World::new(Surface::preset("loose_gravel").unwrap(), terrain.clone());
    let mut sim = Sim::new(model.clone(), world, SolverSettings::default(), 0.01).unwrap();
    let q_eq = equilibrium(&model, &terrain, 0.0, 0.0, 0.0).unwrap();
    assert_eq!(sim.q(), &q_eq[..]);
    assert!(sim.v().iter().all(|&x| x == 0.0));
    assert_eq!(sim.t(), 0.0);
    assert_eq!(sim.dt(), 0.01);
    assert_eq!(sim.wheels().normal_load.len(), model.n_wheels);
    assert!(sim.wheels().normal_load.iter().all(|&n| n > 0.0));
    sim.step(&vec![1.0; model.n_wheels]).unwrap();
    assert!(sim.t() > 0.0 && sim.energy().input_work != 0.0);
    let mut q0 = q_eq.clone();
    q0[0] = 0.2;
    let mut v0 = vec![0.0; model.nv];
    v0[0] = 0.3;
    sim.reset(Some(&q0), Some(&v0)).unwrap();
    assert_eq!(sim.q(), &q0[..]);
    assert_eq!(sim.v(), &v0[..]);
    assert_eq!(sim.t(), 0.0);
    assert_eq!(sim.steps(), 0);
    let e = sim.energy();
    assert_eq!((e.input_work, e.dissipated), (0.0, 0.0));
    assert!(e.kinetic > 0.0);
    assert_eq!(sim.stats(), Default::default());
    sim.reset(None, None).unwrap();
    assert_eq!(sim.q(), &q_eq[..]);
}

fn name_of(e: &NaxleError) -> String {
    match e {
        NaxleError::InvalidParameter { name, .. } => name.clone(),
        NaxleError::DimensionMismatch { what, .. } | NaxleError::NonFiniteInput { what, .. } => {
            what.clone()
        }
        other => panic!("unexpected error {other:?}"),
    }
}

#[test]
fn bad_inputs_are_typed_errors_naming_the_field() {
    let model = paper();
    let w = model.n_wheels;
    for dt in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let e = Sim::new(model.clone(), gravel(), SolverSettings::default(), dt).unwrap_err();
        assert_eq!(name_of(&e), "dt", "{e}");
    }
    let bad = SolverSettings {
        rtol: -1.0,
        ..SolverSettings::default()
    };
    let e = Sim::new(model.clone(), gravel(), bad, 0.01).unwrap_err();
    assert_eq!(name_of(&e), "solver.rtol");
    let mut sim = Sim::new(model.clone(), gravel(), SolverSettings::default(), 0.01).unwrap();
    let e = sim.step(&vec![1.0; w + 1]).unwrap_err();
    assert!(matches!(e, NaxleError::DimensionMismatch { .. }) && name_of(&e) == "tau");
    let mut tau = vec![1.0; w];
    tau[2] = f64::NAN;
    let e = sim.step(&tau).unwrap_err();
    assert!(matches!(e, NaxleError::NonFiniteInput { index: 2, .. }) && name_of(&e) == "tau");
    assert_eq!(sim.t(), 0.0);
    let e = sim.reset(Some(&[0.0; 3]), None).unwrap_err();
    assert_eq!(name_of(&e), "q0");
    let e = sim.reset(None, Some(&[0.0; 3])).unwrap_err();
    assert_eq!(name_of(&e), "v0");
    let e = sim.transition_jacobians(&[1.0]).unwrap_err();
    assert_eq!(name_of(&e), "tau");
    let e =
        SimBatch::uniform(0, model.clone(), gravel(), SolverSettings::default(), 0.01).unwrap_err();
    assert_eq!(name_of(&e), "n");
    let mut batch =
        SimBatch::uniform(3, model.clone(), gravel(), SolverSettings::default(), 0.01).unwrap();
    let e = batch.step(&vec![1.0; w], 1).unwrap_err();
    assert!(name_of(&e).starts_with("tau"), "{e}");
    let mut tau = vec![1.0; 3 * w];
    tau[w + 1] = f64::INFINITY;
    let e = batch.step(&tau, 2).unwrap_err();
    assert!(matches!(e, NaxleError::NonFiniteInput { .. }), "{e}");
    assert!(batch.t().iter().all(|&t| t == 0.0));
    let e = batch.reset(Some(&[0.0; 5]), None).unwrap_err();
    assert!(name_of(&e).starts_with("q0"), "{e}");
    let six = Model::preset("six_wheel").unwrap();
    let mixed = vec![
        Sim::new(model.clone(), gravel(), SolverSettings::default(), 0.01).unwrap(),
        Sim::new(six, gravel(), SolverSettings::default(), 0.01).unwrap(),
    ];
    let e = SimBatch::new(mixed).unwrap_err();
    assert_eq!(name_of(&e), "sims[1]");
}

#[test]
fn a_failing_step_returns_the_solver_error_and_keeps_the_last_state() {
    for method in Method::ALL {
        let model = paper();
        let solver = SolverSettings {
            max_steps: 3,
            ..settings(method)
        };
        let mut sim = Sim::new(model.clone(), gravel(), solver, 0.01).unwrap();
        let (q, v) = (sim.q().to_vec(), sim.v().to_vec());
        let e = sim.step(&vec![1.0; model.n_wheels]).unwrap_err();
        assert!(
            matches!(
                e,
                NaxleError::Solver(naxle_core::integrate::SolverError::TooManySteps { .. })
            ),
            "{method:?}: {e}"
        );
        assert_eq!(sim.t(), 0.0);
        assert_eq!((sim.q(), sim.v()), (&q[..], &v[..]));
        assert!(sim.q().iter().chain(sim.v()).all(|x| x.is_finite()));
        assert!(sim.stats().accepted_steps + sim.stats().rejected_steps >= 3);
        // The budget is per step: a shorter step within it succeeds afterwards.
        let mut short = Sim::new(
            model.clone(),
            gravel(),
            SolverSettings {
                max_steps: 3,
                dt: 1e-4,
                ..settings(method)
            },
            2e-4,
        )
        .unwrap();
        if method.is_fixed_step() {
            for _ in 0..5 {
                short.step(&vec![1.0; model.n_wheels]).unwrap();
            }
            assert!((short.t() - 1e-3).abs() < 1e-15);
        }
    }
}

/// A small pseudo-random vector in `[-1, 1]`.
fn noise(n: usize, seed: u64) -> Vec<f64> {
    let mut s = seed;
    (0..n)
        .map(|_| {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        })
        .collect()
}

#[test]
fn transition_jacobians_predict_a_perturbed_step() {
    for method in [Method::Rk4, Method::Rk45] {
        let model = paper();
        let (nq, nv, w) = (model.nq, model.nv, model.n_wheels);
        let n = nq + nv;
        let solver = SolverSettings {
            rtol: 1e-10,
            atol: 1e-12,
            ..settings(method)
        };
        let mut sim = Sim::new(model.clone(), gravel(), solver, 0.01).unwrap();
        for k in 0..10 {
            sim.step(&torques(k, w)).unwrap();
        }
        let tau = torques(10, w);
        let before = (sim.q().to_vec(), sim.v().to_vec(), sim.t());
        let (a, b) = sim.transition_jacobians(&tau).unwrap();
        assert_eq!((a.nrows(), a.ncols(), b.nrows(), b.ncols()), (n, n, n, w));
        assert_eq!(
            (sim.q(), sim.v(), sim.t()),
            (&before.0[..], &before.1[..], before.2)
        );
        // The travels `η, ρ` are integrated constraint coordinates: zero columns.
        let l = model.q_layout;
        for c in l.eta..l.eta + 2 * w {
            let mut col = a.column(c).clone_owned();
            col[c] -= 1.0;
            assert!(col.amax() < 1e-6, "column {c}: {}", col.amax());
        }
        let x0: Vec<f64> = before.0.iter().chain(&before.1).copied().collect();
        let delta: Vec<f64> = noise(n, 7).iter().map(|d| 1e-5 * d).collect();
        let dtau: Vec<f64> = noise(w, 11).iter().map(|d| 1e-4 * d).collect();
        let run = |sign: f64| -> Vec<f64> {
            let mut s = sim.clone();
            let x: Vec<f64> = x0.iter().zip(&delta).map(|(x, d)| x + sign * d).collect();
            let t: Vec<f64> = tau.iter().zip(&dtau).map(|(t, d)| t + sign * d).collect();
            s.set_state(&x[..nq], &x[nq..]).unwrap();
            s.step(&t).unwrap();
            s.q().iter().chain(s.v()).copied().collect()
        };
        let (plus, minus) = (run(1.0), run(-1.0));
        let observed: Vec<f64> = plus
            .iter()
            .zip(&minus)
            .map(|(p, m)| 0.5 * (p - m))
            .collect();
        let d = nalgebra::DVector::from_vec(delta.clone());
        let dt = nalgebra::DVector::from_vec(dtau.clone());
        let predicted = &a * d + &b * dt;
        let scale = observed.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let err = max_diff(&observed, predicted.as_slice());
        assert!(
            err <= 1e-6 * scale,
            "{method:?}: error {err:e}, scale {scale:e}"
        );
    }
}

/// The paper's robot with a motor joint 10⁴ times stiffer: same sizes, far more steps.
fn stiff_paper() -> Model {
    let mut c = naxle_core::RobotConfig::preset("paper").unwrap();
    c.motor.stiffness *= 1e4;
    Model::new(&c).unwrap()
}

#[test]
fn a_batch_equals_single_simulators_and_isolates_a_failure() {
    let model = paper();
    let w = model.n_wheels;
    let n = 5;
    let solver = SolverSettings {
        max_steps: 300,
        ..SolverSettings::default()
    };
    let sim = |m: Model| Sim::new(m, gravel(), solver.clone(), 0.01).unwrap();
    // Robot 2 is too stiff for the step budget: its first step fails.
    let robots: Vec<Sim> = (0..n)
        .map(|i| sim(if i == 2 { stiff_paper() } else { model.clone() }))
        .collect();
    let mut batch = SimBatch::new(robots).unwrap();
    let mut singles: Vec<Sim> = (0..n).map(|_| sim(model.clone())).collect();
    let (nq, nv) = (model.nq, model.nv);
    for threads in [1, 2, 3, 8] {
        batch.reset(None, None).unwrap();
        assert_eq!(batch.failed(), vec![false; n]);
        singles
            .iter_mut()
            .for_each(|s| s.reset(None, None).unwrap());
        for k in 0..6 {
            let tau: Vec<f64> = (0..n).flat_map(|i| torques(k + i, w)).collect();
            let failed = batch.step(&tau, threads).unwrap();
            assert_eq!(failed, usize::from(k == 0), "step {k}");
            for (i, s) in singles.iter_mut().enumerate() {
                s.step(&tau[i * w..(i + 1) * w]).unwrap();
            }
        }
        assert_eq!(batch.failed(), vec![false, false, true, false, false]);
        assert!(
            matches!(batch.error(2), Some(NaxleError::Solver(_))),
            "{:?}",
            batch.error(2)
        );
        let (q, v, t) = (batch.q(), batch.v(), batch.t());
        assert_eq!(t[2], 0.0);
        assert_eq!(&q[2 * nq..3 * nq], batch.sims()[2].q());
        for (i, s) in singles.iter().enumerate().filter(|(i, _)| *i != 2) {
            assert_eq!(t[i], s.t());
            assert_eq!(
                &q[i * nq..(i + 1) * nq],
                s.q(),
                "robot {i}, {threads} threads"
            );
            assert_eq!(&v[i * nv..(i + 1) * nv], s.v());
        }
        assert!(q.iter().chain(&v).all(|x| x.is_finite()));
    }
    // Broadcast and per-robot initial states.
    let q_eq = batch.sims()[0].q().to_vec();
    let mut q0 = Vec::new();
    for i in 0..n {
        let mut q = q_eq.clone();
        q[0] = i as f64;
        q0.extend(q);
    }
    batch.reset(Some(&q0), None).unwrap();
    assert_eq!(batch.failed(), vec![false; n]);
    assert_eq!(batch.q(), q0);
    batch.reset(Some(&q_eq), None).unwrap();
    assert_eq!(batch.q()[nq..2 * nq], q_eq[..]);
}

/// The implicit method's energy balance: its L-stable damping of the motor-joint torsion mode
/// (≈ 3300 rad/s, excited at every torque change) is numerical dissipation that the balance
/// shows; it vanishes as the step resolves the mode.
#[test]
fn the_implicit_methods_balance_residual_shrinks_with_its_step() {
    let model = paper();
    let w = model.n_wheels;
    let residual = |dt: f64| {
        let solver = SolverSettings {
            dt,
            ..settings(Method::Implicit)
        };
        let mut sim = Sim::new(model.clone(), gravel(), solver, 0.01).unwrap();
        for k in 0..30 {
            sim.step(&torques(k, w)).unwrap();
        }
        let e = sim.energy();
        (
            e.kinetic + e.potential - sim.initial_energy() - (e.input_work - e.dissipated),
            e.input_work,
        )
    };
    let (r3, input) = residual(1e-3);
    let (r4, _) = residual(1e-4);
    let (r5, _) = residual(1e-5);
    // Measured: -1.5e-2, -4.5e-3 and -2.9e-5 J of 55 J of input work: energy is lost, never
    // gained, and the loss falls with the step faster than h² once h ω < 1.
    assert!(input > 50.0, "{input}");
    assert!(r3 < r4 && r4 < r5 && r5 < 0.0, "{r3:e} {r4:e} {r5:e}");
    assert!(r5.abs() < 1e-4 && r4 / r5 > 20.0, "{r4:e} {r5:e}");
}

/// RK4's stability limit (0.1–0.8 ms for the paper robot, by surface) predicts the blow-up: a
/// step above it diverges on ice, a step below it does not; the warning names it.
#[test]
fn the_rk4_stability_limit_predicts_the_blow_up() {
    let model = paper();
    let ice = World::flat(Surface::preset("ice").unwrap());
    let limit = naxle_core::rk4_stability_limit(&model, &ice).unwrap();
    let on = |s: &str| {
        let world = World::flat(Surface::preset(s).unwrap());
        naxle_core::rk4_stability_limit(&model, &world).unwrap()
    };
    // Measured: 0.81 ms on ice (the motor torsion, -49 ± 3530j /s), 0.47 ms on gravel and
    // 0.11 ms on dry asphalt (the slip modes at standstill, -5954 and -24955 /s).
    let (gravel, asphalt) = (on("loose_gravel"), on("dry_asphalt"));
    assert!(asphalt.dt_max < gravel.dt_max && gravel.dt_max < limit.dt_max);
    assert!(gravel.eigenvalue.1 == 0.0 && limit.eigenvalue.1.abs() > 3000.0);
    let warning = naxle_core::rk4_warning(&model, &ice, &settings(Method::Rk4)).unwrap();
    assert!(warning.is_none(), "{warning:?}");
    let coarse = SolverSettings {
        dt: 1e-3,
        ..settings(Method::Rk4)
    };
    let warning = naxle_core::rk4_warning(&model, &ice, &coarse)
        .unwrap()
        .unwrap();
    assert!(warning.contains("0.81 ms"), "{warning}");
    assert!(
        naxle_core::rk4_warning(&model, &ice, &settings(Method::Rk45))
            .unwrap()
            .is_none()
    );
    assert!(
        (3e-4..1e-3).contains(&limit.dt_max),
        "{} s at {:?}",
        limit.dt_max,
        limit.eigenvalue
    );
    let run = |dt: f64| {
        let solver = SolverSettings {
            dt,
            ..settings(Method::Rk4)
        };
        let mut sim = Sim::new(model.clone(), ice.clone(), solver, 0.01).unwrap();
        (0..30).try_for_each(|_| sim.step(&vec![1.0; model.n_wheels]).map(|_| ()))
    };
    assert!(run(2.0 * limit.dt_max).is_err());
    assert!(run(0.9 * limit.dt_max).is_ok());
}
