//! One Dormand–Prince step (`Dopri5::step_fixed`) of the paper's robot, and the integrator's own
//! overhead: the same step on the trivial system `y' = −y` of the same size.

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, Criterion};
use naxle_benches::{moving_state, Decay, RobotSystem};
use naxle_core::integrate::{Dopri5, OdeSystem, SolverConfig};
use naxle_core::{Data, Model, Surface};

/// Step size: about the mean accepted step of the paper's case 1 (4 s / 11 562 steps).
const H: f64 = 3e-4;
/// Steps between restarts from the initial state (keeps the state near the benchmark state; the
/// restart costs one extra right-hand side per this many steps).
const RESTART: u64 = 200;

/// Times `iters` consecutive fixed steps of `sys` from `y0` (FSAL: 6 evaluations per step).
fn steps<S: OdeSystem>(sys: &mut S, y0: &[f64], iters: u64) -> Duration {
    let mut solver = Dopri5::new(y0.len(), SolverConfig::default()).expect("a solver");
    let mut y = y0.to_vec();
    let mut t = 0.0;
    let start = Instant::now();
    for i in 0..iters {
        if i % RESTART == 0 {
            y.copy_from_slice(y0);
            t = 0.0;
        }
        let err = solver
            .step_fixed(sys, t, H, black_box(&mut y))
            .expect("a finite step");
        black_box(err);
        t += H;
    }
    start.elapsed()
}

fn rk45_step(c: &mut Criterion) {
    let model = Model::preset("paper").expect("the paper preset");
    let surface =
        naxle_core::World::from(Surface::preset("loose_gravel").expect("a surface preset"));
    let (q, v, tau) = moving_state(&model);
    let mut y0 = q.clone();
    y0.extend_from_slice(&v);
    y0.extend_from_slice(&[0.0, 0.0]);
    let mut sys = RobotSystem {
        model: &model,
        surface: &surface,
        data: Data::new(&model),
        tau,
    };
    let dim = sys.dim();
    let mut group = c.benchmark_group("rk45_step");
    group.bench_function("paper", |b| {
        b.iter_custom(|iters| steps(&mut sys, &y0, iters))
    });
    let y0_decay: Vec<f64> = (0..dim).map(|i| 1.0 + i as f64).collect();
    group.bench_function(format!("trivial_rhs_dim{dim}"), |b| {
        b.iter_custom(|iters| steps(&mut Decay(dim), &y0_decay, iters))
    });
    group.finish();
}

criterion_group! {
    name = benches;
    config = naxle_benches::criterion();
    targets = rk45_step
}
criterion_main!(benches);
