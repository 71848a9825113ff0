//! Fixed work for counting instructions with valgrind, which repeats exactly where wall time on a
//! shared machine does not (docs/performance.md): `instruction_count fd` runs 100 000 forward-dynamics
//! evaluations of the paper robot, `instruction_count case [METHOD [DT | RTOL]]` one second of paper case 1
//! without recording (RK45, or the method and fixed step given).
//! `instruction_count sim N` and `instruction_count bare N`: the stepping benchmark of
//! `benches/benches/step.rs` (paper robot, loose gravel, `dt = 10 ms`, constant torques), `N`
//! rounds of a reset and 200 `Sim::step`s, or of the bare integration of the same 200 steps;
//! both first record the 200 step-start states, so the difference of two counts is the
//! difference of the rounds. `instruction_count patches one|on|blends`: 100 000 forward
//! dynamics at the state of the `forward_dynamics/patches` benchmark, on one surface or over its
//! ten patches (on one patch, or in a blend).
use naxle_core::integrate::{Integrator, OdeSystem};
use naxle_core::simulate::RobotOde;
use naxle_core::{
    equilibrium, forward_dynamics, Data, Model, ScenarioConfig, Sim, SolverSettings, Surface,
    Terrain, World,
};

/// `N` rounds of 200 steps of `Sim::step` (`bare == false`) or of the bare integration.
fn stepping(bare: bool, rounds: usize) {
    const DT: f64 = 0.01;
    const TAU: [f64; 4] = [1.0, 1.2, 1.0, 1.2];
    let model = Model::preset("paper").unwrap();
    let world = World::flat(Surface::preset("loose_gravel").unwrap());
    let settings = SolverSettings::default();
    let mut sim = Sim::new(model.clone(), world.clone(), settings.clone(), DT).unwrap();
    let mut states = Vec::new();
    for _ in 0..200 {
        let e = sim.energy();
        let mut y = sim.q().to_vec();
        y.extend_from_slice(sim.v());
        y.extend_from_slice(&[e.input_work, e.dissipated]);
        states.push(y);
        sim.step(&TAU).unwrap();
    }
    let mut ode = RobotOde::new(&model, &world, &TAU).unwrap();
    let mut y = states[0].clone();
    let mut acc = 0.0;
    for _ in 0..rounds {
        if bare {
            let mut integrator = settings.integrator(ode.dim()).unwrap();
            for (k, y0) in states.iter().enumerate() {
                y.copy_from_slice(y0);
                integrator.restart();
                let (t0, t1) = (k as f64 * DT, (k + 1) as f64 * DT);
                integrator
                    .integrate(&mut ode, t0, t1, &mut y, &mut ())
                    .unwrap();
                acc += y[0];
            }
        } else {
            sim.reset(None, None).unwrap();
            for _ in 0..200 {
                sim.step(&TAU).unwrap();
                acc += sim.q()[0];
            }
        }
    }
    println!("{acc}");
}

fn main() {
    let which = std::env::args().nth(1).unwrap_or_default();
    if which == "sim" || which == "bare" {
        let rounds = std::env::args()
            .nth(2)
            .and_then(|n| n.parse().ok())
            .unwrap_or(1);
        stepping(which == "bare", rounds);
    } else if which == "patches" {
        // `patches one|on|blends`: 100 000 forward dynamics of the paper robot at the state of
        // the `forward_dynamics/patches` benchmark, on one surface or over its ten patches.
        let model = Model::preset("paper").unwrap();
        let base = Surface::preset("loose_gravel").unwrap();
        let [on, blends] = naxle_benches::patch_worlds(&base);
        let world = match std::env::args().nth(2).as_deref() {
            Some("on") => on,
            Some("blends") => blends,
            _ => World::flat(base),
        };
        let (q, mut v, tau) = naxle_benches::moving_state(&model);
        let mut data = Data::new(&model);
        let mut acc = 0.0;
        for k in 0..100_000 {
            v[1] = 1e-6 * k as f64;
            acc += forward_dynamics(&model, &mut data, &q, &v, &tau, &world).unwrap()[0];
        }
        println!("{acc}");
    } else if which == "fd" {
        let model = Model::preset("paper").unwrap();
        let world = World::new(Surface::preset("loose_gravel").unwrap(), Terrain::flat());
        let mut data = Data::new(&model);
        let q = equilibrium(&model, &world.terrain, 0.0, 0.0, 0.0).unwrap();
        let mut v = vec![0.0; model.nv];
        v[0] = 0.3;
        let tau = vec![1.0; model.n_wheels];
        let mut acc = 0.0;
        for k in 0..100_000 {
            v[1] = 1e-6 * k as f64;
            acc += forward_dynamics(&model, &mut data, &q, &v, &tau, &world).unwrap()[0];
        }
        println!("{acc}");
    } else {
        // `case [METHOD [DT | RTOL]]`: one second of paper case 1 (RK45 by default).
        let mut config = ScenarioConfig::preset("paper-case1").unwrap();
        config.t_end = 1.0;
        if let Some(method) = std::env::args().nth(2) {
            config.solver.method = method.parse().unwrap();
        }
        // The third argument: the step of a fixed-step method, the `rtol` of an adaptive one.
        if let Some(x) = std::env::args().nth(3) {
            if config.solver.method.is_fixed_step() {
                config.solver.dt = x.parse().unwrap();
            } else {
                config.solver.rtol = x.parse().unwrap();
            }
        }
        let sc = config.build().unwrap();
        let mut traj = naxle_core::Trajectory::new(&sc.model);
        let s = naxle_core::run(
            &sc.model,
            &sc.world,
            sc.torque_input(),
            &sc.options,
            &mut traj,
        )
        .unwrap();
        println!("{:?}", s.stats);
    }
}
