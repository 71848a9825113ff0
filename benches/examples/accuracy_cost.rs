//! Accuracy against cost of the integration methods (docs/performance.md, issue 16): the final
//! pose error against an RK45 reference at `rtol = 1e-10` and the cost (right-hand-side
//! evaluations, best-of-3 wall time) of RK45 at several tolerances, RK4 and the fixed-step
//! implicit methods (ROS2 and the linearly implicit Euler method) at several steps, and RODAS at
//! several tolerances (with the default `atol = 1e-9` and with `atol = 1e-3 rtol`), on paper case
//! 1 (gravel), case 2 (ice) and a 10 s straight run on dry asphalt. All rows of a case are
//! measured in one run, side by side:
//! `cargo run --release -p naxle-benches --example accuracy_cost [--methods rk45,rodas,…] [case…]`.

use std::time::Instant;

use naxle_benches::{accuracy_case, LastPose};
use naxle_core::{run, Method, Scenario};

/// What one method did on one case.
struct Measured {
    /// Final `(x, y, yaw)`.
    pose: [f64; 3],
    evals: u64,
    rejected: u64,
    /// Best-of-`reps` wall time [s].
    wall: f64,
}

/// Runs `sc` `reps` times.
fn measure(sc: &Scenario, reps: usize) -> Result<Measured, Box<dyn std::error::Error>> {
    let mut best = f64::INFINITY;
    let mut out = ([0.0; 3], 0, 0);
    for _ in 0..reps {
        let mut obs = LastPose::new(&sc.model);
        let t0 = Instant::now();
        let summary = run(
            &sc.model,
            &sc.world,
            sc.torque_input(),
            &sc.options,
            &mut obs,
        )?;
        best = best.min(t0.elapsed().as_secs_f64());
        if let Some(e) = summary.error {
            return Err(e.into());
        }
        out = (
            obs.pose,
            summary.stats.rhs_evaluations,
            summary.stats.rejected_steps,
        );
    }
    Ok(Measured {
        pose: out.0,
        evals: out.1,
        rejected: out.2,
        wall: best,
    })
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let mut methods: Vec<Method> = Method::ALL.to_vec();
    if let Some(i) = args.iter().position(|a| a == "--methods") {
        let list = args.get(i + 1).ok_or("--methods needs a list")?.clone();
        methods = list.split(',').map(str::parse).collect::<Result<_, _>>()?;
        args.drain(i..i + 2);
    }
    let cases: Vec<&str> = if args.is_empty() {
        vec!["paper-case1", "paper-case2", "straight-asphalt"]
    } else {
        args.iter().map(String::as_str).collect()
    };
    for name in cases {
        let base = accuracy_case(name)?;
        let mut reference = base.clone();
        reference.options.solver.rtol = 1e-10;
        reference.options.solver.atol = 1e-12;
        let p_ref = measure(&reference, 1)?.pose;
        println!("\n{name} (t_end {} s)", base.options.t_end);
        println!("| method | setting | pose error [mm] | yaw error [mrad] | rhs evaluations | rejected | best of 3 wall [ms] |");
        println!("|---|---|---:|---:|---:|---:|---:|");
        // (method, rtol or dt, atol relative to rtol: None for the default 1e-9).
        let mut rows: Vec<(Method, f64, Option<f64>)> = Vec::new();
        for rtol in [1e-3, 1e-4, 1e-6, 1e-8] {
            rows.push((Method::Rk45, rtol, None));
        }
        rows.push((Method::Rk4, 2.5e-4, None));
        rows.push((Method::Rk4, 5e-4, None));
        for method in [Method::Implicit, Method::ImplicitEuler] {
            for dt in [5e-4, 1e-3, 2e-3, 5e-3, 1e-2, 2e-2] {
                rows.push((method, dt, None));
            }
        }
        for rtol in [1e-3, 1e-4, 1e-5, 1e-6, 1e-8] {
            rows.push((Method::Rodas, rtol, None));
        }
        for rtol in [1e-2, 1e-3, 1e-4, 1e-5] {
            rows.push((Method::Rodas, rtol, Some(1e-3)));
        }
        rows.retain(|r| methods.contains(&r.0));
        for (method, setting, atol) in rows {
            let mut sc = base.clone();
            sc.options.solver.method = method;
            if let Some(a) = atol {
                sc.options.solver.atol = a * setting;
            }
            let label = match method {
                Method::Rk45 | Method::Rodas => {
                    sc.options.solver.rtol = setting;
                    match atol {
                        Some(_) => format!("rtol {setting:e}, atol {:e}", sc.options.solver.atol),
                        None => format!("rtol {setting:e}"),
                    }
                }
                _ => {
                    sc.options.solver.dt = setting;
                    format!("dt {} ms", setting * 1e3)
                }
            };
            match measure(&sc, 3) {
                Ok(Measured {
                    pose: p,
                    evals,
                    rejected,
                    wall,
                }) => {
                    let e = ((p[0] - p_ref[0]).powi(2) + (p[1] - p_ref[1]).powi(2)).sqrt();
                    println!(
                        "| {method} | {label} | {:.3} | {:.3} | {evals} | {rejected} | {:.1} |",
                        e * 1e3,
                        (p[2] - p_ref[2]).abs() * 1e3,
                        wall * 1e3
                    );
                }
                Err(e) => println!("| {method} | {label} | failed: {e} | | | | |"),
            }
        }
    }
    Ok(())
}
