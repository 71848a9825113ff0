//! After `Data::new`, the evaluations allocate nothing: a counting global allocator (per thread,
//! so that tests running in parallel do not disturb each other) sees no allocation in 1000 calls
//! of `forward_dynamics` for the paper robot and 8-axle robots, two-stage and rigid, on every
//! traction model.
// The counting global allocator needs `unsafe impl GlobalAlloc`.
#![allow(unsafe_code)]

mod common_robots;
use common_robots::*;
use naxle_core::{
    energy, forward_dynamics, power, velocity, wheel_state, Data, Model, RobotConfig,
};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::hint::black_box;

struct Counting;

thread_local! {
    static ACTIVE: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<u64> = const { Cell::new(0) };
}

fn note() {
    // `try_with`: the thread-locals may be gone while a thread shuts down.
    let _ = ACTIVE.try_with(|a| {
        if a.get() {
            let _ = COUNT.try_with(|c| c.set(c.get() + 1));
        }
    });
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note();
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note();
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

/// Number of allocations of this thread while `f` runs.
fn allocations<R>(f: impl FnOnce() -> R) -> (u64, R) {
    COUNT.with(|c| c.set(0));
    ACTIVE.with(|a| a.set(true));
    let r = f();
    ACTIVE.with(|a| a.set(false));
    (COUNT.with(|c| c.get()), r)
}

#[test]
fn the_counter_counts() {
    let (n, v) = allocations(|| black_box(vec![1.0f64; 16]));
    assert!(n >= 1, "an allocation was not counted");
    drop(v);
    let (n, _) = allocations(|| black_box(3.0f64).sqrt());
    assert_eq!(n, 0);
}

fn robots() -> Vec<(String, Model)> {
    let mut rng = Rng::new(99);
    let mut out: Vec<(String, Model)> = ["paper", "paper_rigid"]
        .iter()
        .map(|n| (n.to_string(), Model::preset(n).unwrap()))
        .collect();
    let two = random_robot(&mut rng, 8, false, true, Lengths::Free);
    out.push(("8 axles two_stage".into(), Model::new(&two).unwrap()));
    let rigid = random_robot(&mut rng, 8, true, true, Lengths::Installed);
    out.push((
        "8 axles rigid with springs".into(),
        Model::new(&rigid).unwrap(),
    ));
    let bare: RobotConfig = random_robot(&mut rng, 8, true, false, Lengths::Installed);
    out.push((
        "8 axles rigid without springs".into(),
        Model::new(&bare).unwrap(),
    ));
    out
}

#[test]
fn forward_dynamics_allocates_nothing() {
    let mut rng = Rng::new(7);
    for (name, model) in robots() {
        let states: Vec<(Vec<f64>, Vec<f64>, Vec<f64>)> = (0..10)
            .map(|_| {
                let (q, v) = random_state(&mut rng, &model);
                (q, v, random_tau(&mut rng, &model))
            })
            .collect();
        for (sname, surface) in test_worlds(&terrain_for(&model, 1)) {
            let mut data = Data::new(&model);
            let (count, sum) = allocations(|| {
                let mut sum = 0.0;
                for i in 0..1000 {
                    let (q, v, tau) = &states[i % states.len()];
                    let vdot = forward_dynamics(&model, &mut data, q, v, tau, &surface).unwrap();
                    sum += black_box(vdot)[0];
                }
                sum
            });
            assert!(sum.is_finite());
            assert_eq!(
                count, 0,
                "{name} on {sname}: {count} allocations in 1000 forward_dynamics calls"
            );
        }
    }
}

#[test]
fn other_evaluations_allocate_nothing() {
    let mut rng = Rng::new(8);
    for (name, model) in robots() {
        let (q, v) = random_state(&mut rng, &model);
        let tau = random_tau(&mut rng, &model);
        for (sname, surface) in test_worlds(&terrain_for(&model, 1)) {
            let mut data = Data::new(&model);
            let (count, sum) = allocations(|| {
                let mut sum = 0.0;
                for _ in 0..100 {
                    sum += black_box(velocity(&model, &mut data, &q, &v).unwrap())[0];
                    sum += black_box(wheel_state(&model, &mut data, &q, &v, &surface).unwrap())
                        .normal_load[0];
                    sum += black_box(energy(&model, &mut data, &q, &v, &surface.terrain).unwrap())
                        .kinetic;
                    sum +=
                        black_box(power(&model, &mut data, &q, &v, &tau, &surface).unwrap()).total;
                }
                sum
            });
            assert!(sum.is_finite());
            assert_eq!(
                count, 0,
                "{name} on {sname}: {count} allocations in velocity/wheel_state/energy/power"
            );
        }
    }
}

#[test]
fn sim_step_allocates_nothing() {
    use naxle_core::{Method, Sim, SolverSettings, Surface, World};
    for method in Method::ALL {
        for name in [
            "paper",
            "paper_rigid",
            "paper with motor limits",
            "paper with dc motors",
        ] {
            let model = match name {
                "paper with dc motors" => {
                    let mut c = RobotConfig::preset("paper").unwrap();
                    c.motor.dc = Some(naxle_core::config::DcMotorConfig {
                        torque_constant: 0.02.into(),
                        back_emf_constant: 0.02.into(),
                        resistance: 1.0.into(),
                        gear_ratio: Some(10.0.into()),
                        current_limit: Some(5.0.into()),
                        supply_voltage: Some(12.0.into()),
                    });
                    Model::new(&c).unwrap()
                }
                "paper with motor limits" => {
                    let mut c = RobotConfig::preset("paper").unwrap();
                    c.motor.limits = Some(naxle_core::config::MotorLimitsConfig {
                        stall_torque: 2.5.into(),
                        no_load_speed: 300.0.into(),
                        power_limit: Some(40.0.into()),
                    });
                    Model::new(&c).unwrap()
                }
                _ => Model::preset(name).unwrap(),
            };
            let world = World::flat(Surface::preset("loose_gravel").unwrap());
            let solver = SolverSettings {
                method,
                dt: if method == Method::Implicit {
                    1e-3
                } else {
                    1e-4
                },
                ..SolverSettings::default()
            };
            let mut sim = Sim::new(model.clone(), world, solver, 0.01).unwrap();
            let tau = vec![1.0; model.n_wheels];
            sim.step(&tau).unwrap();
            let (count, x) = allocations(|| {
                for _ in 0..50 {
                    sim.step(black_box(&tau)).unwrap();
                }
                sim.q()[0]
            });
            assert!(x.is_finite());
            assert_eq!(
                count, 0,
                "{name}, {method:?}: {count} allocations in 50 Sim::step"
            );
        }
    }
}
