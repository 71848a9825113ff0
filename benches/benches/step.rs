//! The stepping API of the control loop (issue 19): one `Sim::step` of 10 ms on the paper robot
//! (loose gravel, RK45 defaults, constant torques), and a `SimBatch` of 64 such robots stepped
//! on 1 and on 2 threads. Every 200 steps (2 s) the robots are reset to rest, so that each
//! sample measures the same mix of states.
//!
//! Beside `Sim::step`, in the same group, the bare integration work inside it
//! (`sim_step/bare_integration_dt10ms`): the integrator of the same solver settings on the
//! driver's ODE (`naxle_core::simulate::RobotOde`) with the same torques, over the same
//! `[k dt, (k + 1) dt]` from the same states (those of the 200 steps of the `Sim`, recorded
//! beforehand), restarted at each step as `Sim::step` restarts it — without the `Sim`'s
//! bookkeeping (argument checks, state copies, statistics, the per-wheel outputs and energies
//! at the end of the step, the reset every 200 steps).

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, Criterion};
use naxle_core::integrate::{Integrator, OdeSystem};
use naxle_core::simulate::RobotOde;
use naxle_core::{Model, Sim, SimBatch, SolverSettings, Surface, World};

const DT: f64 = 0.01;
const TAU: [f64; 4] = [1.0, 1.2, 1.0, 1.2];

fn setup() -> (Model, World) {
    let model = Model::preset("paper").expect("the paper robot");
    let world = World::flat(Surface::preset("loose_gravel").expect("loose gravel"));
    (model, world)
}

/// Steps between resets to rest.
const RESET: u64 = 200;

/// The states `y = (q, v, W_in, W_diss)` at the start of each of the first [`RESET`] steps of a
/// `Sim` from rest with [`TAU`] held, and the right-hand-side evaluations of those steps.
fn step_start_states(sim: &mut Sim) -> (Vec<Vec<f64>>, u64) {
    sim.reset(None, None).expect("reset");
    let mut states = Vec::new();
    for _ in 0..RESET {
        let e = sim.energy();
        let mut y = sim.q().to_vec();
        y.extend_from_slice(sim.v());
        y.extend_from_slice(&[e.input_work, e.dissipated]);
        states.push(y);
        sim.step(&TAU).expect("a step");
    }
    let rhs = sim.stats().rhs_evaluations;
    sim.reset(None, None).expect("reset");
    (states, rhs)
}

/// One bare step: `integrator` restarted, then over `[k dt, (k + 1) dt]` from `y`.
fn bare_step(integrator: &mut impl Integrator, ode: &mut RobotOde<'_>, k: usize, y: &mut [f64]) {
    integrator.restart();
    let (t0, t1) = (k as f64 * DT, (k + 1) as f64 * DT);
    integrator
        .integrate(ode, t0, t1, y, &mut ())
        .expect("a step");
}

fn sim_step(c: &mut Criterion) {
    let (model, world) = setup();
    let mut sim =
        Sim::new(model.clone(), world.clone(), SolverSettings::default(), DT).expect("a Sim");
    let (states, sim_rhs) = step_start_states(&mut sim);
    let mut group = c.benchmark_group("sim_step");
    if !naxle_benches::quick() {
        group.measurement_time(Duration::from_secs(6));
    }
    group.bench_function("paper_dt10ms", |b| {
        b.iter(|| {
            if sim.steps() >= RESET {
                sim.reset(None, None).expect("reset");
            }
            sim.step(black_box(&TAU)).expect("a step");
            black_box(sim.q()[0])
        })
    });
    let settings = SolverSettings::default();
    let mut ode = RobotOde::new(&model, &world, &TAU).expect("the robot ODE");
    let mut integrator = settings.integrator(ode.dim()).expect("an integrator");
    // The bare steps do the `Sim`'s integration work: the same evaluations, the same states.
    let mut y = states[0].clone();
    for (k, y0) in states.iter().enumerate() {
        y.copy_from_slice(y0);
        bare_step(&mut integrator, &mut ode, k, &mut y);
        if let Some(next) = states.get(k + 1) {
            assert_eq!(&y, next, "bare step {k}");
        }
    }
    assert_eq!(integrator.stats().rhs_evaluations, sim_rhs);
    let mut integrator = settings.integrator(ode.dim()).expect("an integrator");
    let mut k = 0;
    group.bench_function("bare_integration_dt10ms", |b| {
        b.iter(|| {
            if k == states.len() {
                // As `Sim::reset`: a new integrator, its first step chosen as in a new run.
                integrator = settings.integrator(ode.dim()).expect("an integrator");
                k = 0;
            }
            y.copy_from_slice(&states[k]);
            bare_step(&mut integrator, &mut ode, k, black_box(&mut y));
            k += 1;
            black_box(y[0])
        })
    });
    group.finish();

    // The same two loops interleaved, round by round (a reset and 200 steps each), so that a
    // change of the machine's load between the two criterion benchmarks above does not show as
    // a difference between them: the per-step time of each round, best and median.
    let rounds = if naxle_benches::quick() { 3 } else { 40 };
    let (mut t_sim, mut t_bare) = (Vec::new(), Vec::new());
    for _ in 0..rounds {
        let start = Instant::now();
        sim.reset(None, None).expect("reset");
        for _ in 0..RESET {
            sim.step(black_box(&TAU)).expect("a step");
        }
        black_box(sim.q()[0]);
        t_sim.push(start.elapsed().as_secs_f64() / RESET as f64);
        let start = Instant::now();
        let mut integrator = settings.integrator(ode.dim()).expect("an integrator");
        for (k, y0) in states.iter().enumerate() {
            y.copy_from_slice(y0);
            bare_step(&mut integrator, &mut ode, k, black_box(&mut y));
        }
        black_box(y[0]);
        t_bare.push(start.elapsed().as_secs_f64() / RESET as f64);
    }
    let best = |t: &[f64]| t.iter().copied().fold(f64::INFINITY, f64::min);
    let median = |t: &mut Vec<f64>| {
        t.sort_by(f64::total_cmp);
        t[t.len() / 2]
    };
    let (b_sim, b_bare) = (best(&t_sim), best(&t_bare));
    let (m_sim, m_bare) = (median(&mut t_sim), median(&mut t_bare));
    println!(
        "sim_step interleaved, {rounds} rounds of {RESET} steps: Sim.step best {:.1} µs, median \
         {:.1} µs; bare integration best {:.1} µs, median {:.1} µs; ratio of the bests {:.3}, of \
         the medians {:.3}; difference of the bests {:.1} µs",
        b_sim * 1e6,
        m_sim * 1e6,
        b_bare * 1e6,
        m_bare * 1e6,
        b_sim / b_bare,
        m_sim / m_bare,
        (b_sim - b_bare) * 1e6
    );
}

fn sim_batch(c: &mut Criterion) {
    let (model, world) = setup();
    let n = 64;
    let tau: Vec<f64> = (0..n).flat_map(|_| TAU).collect();
    let mut group = c.benchmark_group("sim_batch_64");
    if !naxle_benches::quick() {
        group
            .sample_size(20)
            .measurement_time(Duration::from_secs(8));
    }
    for threads in [1usize, 2] {
        let mut batch = SimBatch::uniform(
            n,
            model.clone(),
            world.clone(),
            SolverSettings::default(),
            DT,
        )
        .expect("a batch");
        let mut steps = 0;
        group.bench_function(format!("threads_{threads}"), |b| {
            b.iter(|| {
                if steps >= 200 {
                    batch.reset(None, None).expect("reset");
                    steps = 0;
                }
                let failed = batch.step(black_box(&tau), threads).expect("a step");
                assert_eq!(failed, 0);
                steps += 1;
            })
        });
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = naxle_benches::criterion();
    targets = sim_step, sim_batch
}
criterion_main!(benches);
