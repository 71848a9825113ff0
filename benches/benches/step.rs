//! The stepping API of the control loop (issue 19): one `Sim::step` of 10 ms on the paper robot
//! (loose gravel, RK45 defaults, constant torques), and a `SimBatch` of 64 such robots stepped
//! on 1 and on 2 threads. Every 200 steps (2 s) the robots are reset to rest, so that each
//! sample measures the same mix of states.

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use naxle_core::{Model, Sim, SimBatch, SolverSettings, Surface, World};

const DT: f64 = 0.01;
const TAU: [f64; 4] = [1.0, 1.2, 1.0, 1.2];

fn setup() -> (Model, World) {
    let model = Model::preset("paper").expect("the paper robot");
    let world = World::flat(Surface::preset("loose_gravel").expect("loose gravel"));
    (model, world)
}

fn sim_step(c: &mut Criterion) {
    let (model, world) = setup();
    let mut sim = Sim::new(model, world, SolverSettings::default(), DT).expect("a Sim");
    let mut group = c.benchmark_group("sim_step");
    if !naxle_benches::quick() {
        group.measurement_time(Duration::from_secs(6));
    }
    group.bench_function("paper_dt10ms", |b| {
        b.iter(|| {
            if sim.steps() >= 200 {
                sim.reset(None, None).expect("reset");
            }
            sim.step(black_box(&TAU)).expect("a step");
            black_box(sim.q()[0])
        })
    });
    group.finish();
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

criterion_group!(benches, sim_step, sim_batch);
criterion_main!(benches);
