//! One right-hand-side evaluation (`forward_dynamics`, state and torques fixed) of the paper's
//! robot and of robots of n = 1 … 64 axles, structured against the dense (faer) reference.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use naxle_benches::{moving_state, robot, AXLE_COUNTS};
use naxle_core::dense::forward_dynamics_dense;
use naxle_core::{forward_dynamics, Data, Model, Surface};

/// Largest axle count of the dense reference (its cost grows like n³).
const DENSE_MAX_AXLES: usize = 32;

fn surface() -> Surface {
    Surface::preset("loose_gravel").expect("a surface preset")
}

fn paper(c: &mut Criterion) {
    let model = Model::preset("paper").expect("the paper preset");
    let surface = surface();
    let (q, v, tau) = moving_state(&model);
    let mut data = Data::new(&model);
    c.bench_function("forward_dynamics/paper", |b| {
        b.iter(|| {
            let vdot = forward_dynamics(
                &model,
                &mut data,
                black_box(&q),
                black_box(&v),
                black_box(&tau),
                &surface,
            )
            .expect("forward dynamics");
            black_box(vdot[0])
        })
    });
}

fn scaling(c: &mut Criterion) {
    let surface = surface();
    for (label, rigid) in [("two_stage", false), ("rigid", true)] {
        let mut group = c.benchmark_group(format!("forward_dynamics/{label}"));
        for n in AXLE_COUNTS {
            if n == 1 && !rigid {
                // A two-stage suspension on one axle has nothing to carry pitch (Model::new).
                continue;
            }
            let model = robot(n, rigid);
            let (q, v, tau) = moving_state(&model);
            let mut data = Data::new(&model);
            group.throughput(Throughput::Elements(n as u64));
            group.bench_with_input(BenchmarkId::new("structured", n), &n, |b, _| {
                b.iter(|| {
                    let vdot = forward_dynamics(
                        &model,
                        &mut data,
                        black_box(&q),
                        black_box(&v),
                        black_box(&tau),
                        &surface,
                    )
                    .expect("forward dynamics");
                    black_box(vdot[0])
                })
            });
            if n <= DENSE_MAX_AXLES {
                group.bench_with_input(BenchmarkId::new("dense", n), &n, |b, _| {
                    b.iter(|| {
                        let vdot = forward_dynamics_dense(
                            &model,
                            black_box(&q),
                            black_box(&v),
                            black_box(&tau),
                            &surface,
                        )
                        .expect("dense forward dynamics");
                        black_box(vdot[0])
                    })
                });
            }
        }
        group.finish();
    }
}

criterion_group! {
    name = benches;
    config = naxle_benches::criterion();
    targets = paper, scaling
}
criterion_main!(benches);
