//! One right-hand-side evaluation (`forward_dynamics`, state and torques fixed) of the paper's
//! robot and of robots of n = 1 … 64 axles, structured against the dense (faer) reference; and
//! the same evaluation on terrain (analytic components, a height-map grid) against flat ground,
//! and over ten surface patches against one surface; and the analytic Jacobians
//! (`jacobians_into`, issue 16) beside one evaluation, for the paper robot and n = 1 … 64 axles.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Bencher, BenchmarkId, Criterion, Throughput};
use naxle_benches::{moving_state, patch_worlds, robot, AXLE_COUNTS};
use naxle_core::dense::forward_dynamics_dense;
use naxle_core::{
    forward_dynamics, jacobians_into, Data, JacobianWork, Model, Surface, Terrain, World,
};

/// One timed `forward_dynamics` of `model` at `(q, v, tau)` in `world`.
fn rhs(b: &mut Bencher<'_>, model: &Model, data: &mut Data, state: &State, world: &World) {
    let (q, v, tau) = state;
    b.iter(|| {
        let vdot = forward_dynamics(
            model,
            data,
            black_box(q),
            black_box(v),
            black_box(tau),
            world,
        )
        .expect("forward dynamics");
        black_box(vdot[0])
    })
}

/// `(q, v, tau)`.
type State = (Vec<f64>, Vec<f64>, Vec<f64>);

/// One timed `jacobians_into` of `model` at `(q, v, tau)` in `world` (buffers made once).
fn jacobian(b: &mut Bencher<'_>, model: &Model, state: &State, world: &World) {
    let (q, v, tau) = state;
    let n = model.nq + model.nv;
    let mut work = JacobianWork::new(model);
    let mut jac = vec![0.0; n * n];
    let mut jtau = vec![0.0; n * model.n_wheels];
    b.iter(|| {
        jacobians_into(
            model,
            world,
            black_box(q),
            black_box(v),
            black_box(tau),
            &mut work,
            &mut jac,
            &mut jtau,
        )
        .expect("jacobians");
        black_box(jac[n])
    })
}

/// The analytic Jacobians beside one right-hand-side evaluation: the paper robot, and robots of
/// n axles (their cost per axle).
fn jacobians(c: &mut Criterion) {
    let surface = surface();
    let model = Model::preset("paper").expect("the paper preset");
    let state = moving_state(&model);
    let mut data = Data::new(&model);
    let mut group = c.benchmark_group("jacobian/paper");
    group.bench_function("forward_dynamics", |b| {
        rhs(b, &model, &mut data, &state, &surface)
    });
    group.bench_function("analytic", |b| jacobian(b, &model, &state, &surface));
    group.finish();
    let mut group = c.benchmark_group("jacobian/two_stage");
    for n in AXLE_COUNTS.into_iter().filter(|n| *n >= 2) {
        let model = robot(n, false);
        let state = moving_state(&model);
        group.throughput(Throughput::Elements(n as u64));
        group.bench_with_input(BenchmarkId::new("analytic", n), &n, |b, _| {
            jacobian(b, &model, &state, &surface)
        });
    }
    group.finish();
}

/// Largest axle count of the dense reference (its cost grows like n³).
const DENSE_MAX_AXLES: usize = 32;

fn surface() -> World {
    World::from(Surface::preset("loose_gravel").expect("a surface preset"))
}

/// Waves + ridge + bump, the analytic terrain of the cost target (≤ 1.3× flat).
fn analytic_terrain() -> Terrain {
    Terrain::from_json_value(
        serde_json::json!([
            {"kind": "waves", "amplitude": 0.005, "wavelength": 0.5, "direction_deg": 10.0},
            {"kind": "ridge", "position": 0.3, "width": 1.0, "height": 0.02},
            {"kind": "bump", "center": [0.3, -0.2], "radius": 2.0, "height": 0.02}
        ]),
        None,
    )
    .expect("a terrain")
}

/// A 200 × 200 height map at 5 cm over the state's neighbourhood (target ≤ 1.5× flat).
fn grid_terrain() -> Terrain {
    let n = 200;
    let heights: Vec<f64> = (0..n * n)
        .map(|k| 0.01 * ((k % n) as f64 * 0.3).sin() * ((k / n) as f64 * 0.2).cos())
        .collect();
    Terrain::grid([-5.0, -5.0], [0.05, 0.05], n, n, heights).expect("a grid")
}

fn terrain(c: &mut Criterion) {
    let base = Surface::preset("loose_gravel").expect("a surface preset");
    let cases = [
        ("flat", Terrain::flat()),
        ("analytic", analytic_terrain()),
        ("grid", grid_terrain()),
    ];
    let mut group = c.benchmark_group("forward_dynamics/terrain");
    for n in [2usize, 8, 64] {
        let model = robot(n, false);
        let state = moving_state(&model);
        let mut data = Data::new(&model);
        for (name, t) in &cases {
            let world = World::new(base.clone(), t.clone());
            group.throughput(Throughput::Elements(n as u64));
            group.bench_with_input(BenchmarkId::new(*name, n), &n, |b, _| {
                rhs(b, &model, &mut data, &state, &world)
            });
        }
    }
    group.finish();
}

fn patches(c: &mut Criterion) {
    let base = Surface::preset("loose_gravel").expect("a surface preset");
    let mut group = c.benchmark_group("forward_dynamics/patches");
    for (label, model) in [
        ("paper", Model::preset("paper").expect("the paper preset")),
        ("n8", robot(8, false)),
    ] {
        let state = moving_state(&model);
        let mut data = Data::new(&model);
        let one = World::flat(base.clone());
        let [on, blends] = patch_worlds(&base);
        let (q, v, tau) = &state;
        for (name, world) in [("ten_patches", &on), ("ten_patches_in_blends", &blends)] {
            forward_dynamics(&model, &mut data, q, v, tau, world).expect("forward dynamics");
            let s = &data.wheels.surface;
            eprintln!("{label}/{name}: surfaces under the wheels {s:?}");
        }
        group.bench_function(format!("{label}/one_surface"), |b| {
            rhs(b, &model, &mut data, &state, &one)
        });
        group.bench_function(format!("{label}/ten_patches"), |b| {
            rhs(b, &model, &mut data, &state, &on)
        });
        group.bench_function(format!("{label}/ten_patches_in_blends"), |b| {
            rhs(b, &model, &mut data, &state, &blends)
        });
    }
    group.finish();
}

fn paper(c: &mut Criterion) {
    let model = Model::preset("paper").expect("the paper preset");
    let surface = surface();
    let state = moving_state(&model);
    let mut data = Data::new(&model);
    // The v1 reading (traction at the mounts): one kinematics per wheel instead of two.
    let mut v1 = model.config().clone();
    v1.traction_point = naxle_core::TractionPoint::Mount;
    let mount = Model::new(&v1).expect("the paper robot, v1");
    let mut mount_data = Data::new(&mount);
    c.bench_function("forward_dynamics/paper_mount", |b| {
        rhs(b, &mount, &mut mount_data, &state, &surface)
    });
    c.bench_function("forward_dynamics/paper", |b| {
        rhs(b, &model, &mut data, &state, &surface)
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
            let state = moving_state(&model);
            let mut data = Data::new(&model);
            group.throughput(Throughput::Elements(n as u64));
            group.bench_with_input(BenchmarkId::new("structured", n), &n, |b, _| {
                rhs(b, &model, &mut data, &state, &surface)
            });
            if n <= DENSE_MAX_AXLES {
                let (q, v, tau) = &state;
                group.bench_with_input(BenchmarkId::new("dense", n), &n, |b, _| {
                    b.iter(|| {
                        let vdot = forward_dynamics_dense(
                            &model,
                            black_box(q),
                            black_box(v),
                            black_box(tau),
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
    targets = paper, scaling, terrain, patches, jacobians
}
criterion_main!(benches);
