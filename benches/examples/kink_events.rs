//! Kink events (issue 16): RK45 with and without `[solver] events = true` on paper case 1
//! (gravel), case 2 (ice) and a 10 s straight run on dry asphalt, side by side in one run:
//! accepted and rejected steps (the rejected ones split into error-test failures and trial steps
//! shortened to end at a located kink), right-hand-side evaluations, the final pose error against
//! an RK45 reference at `rtol = 1e-10` (without events) and the best-of-3 wall time.
//! `cargo run --release -p naxle-benches --example kink_events [--rodas] [case…]`: `--rodas`
//! measures RODAS (`rtol` 1e-3, 1e-4, 1e-6) instead of RK45.

use std::time::Instant;

use naxle_benches::{accuracy_case, LastPose};
use naxle_core::integrate::{Dopri5, Integrator, OdeSystem, Rodas};
use naxle_core::simulate::RobotOde;
use naxle_core::{equilibrium, run, Method, Scenario};

type Res<T> = Result<T, Box<dyn std::error::Error>>;

/// What one run did.
struct Measured {
    pose: [f64; 3],
    evals: u64,
    accepted: u64,
    rejected: u64,
    /// Trial steps shortened to a kink (included in `rejected`).
    event_steps: u64,
    /// Best-of-`reps` wall time [s].
    wall: f64,
}

/// Runs `sc` through [`run`] `reps` times, and once more segment by segment on the bare
/// integrator for its count of event steps (the same steps: the driver restarts at the same
/// breakpoints and never shortens a step for its output).
fn measure(sc: &Scenario, reps: usize) -> Res<Measured> {
    let mut best = f64::INFINITY;
    let mut out = None;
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
        out = Some((obs.pose, summary.stats));
    }
    let (pose, stats) = out.ok_or("no repetition")?;
    // The bare integration, for the event count.
    let schedule = sc.input.schedule().ok_or("not a schedule")?;
    let (nq, nv) = (sc.model.nq, sc.model.nv);
    let mut y = vec![0.0; nq + nv + 2];
    y[..nq].copy_from_slice(&equilibrium(&sc.model, &sc.world.terrain, 0.0, 0.0, 0.0)?);
    let config = sc.options.solver.dopri5_config();
    let rodas = sc.options.solver.method == Method::Rodas;
    let (mut dopri5, mut rodas) = if rodas {
        (None, Some(Rodas::new(y.len(), config)?))
    } else {
        (Some(Dopri5::new(y.len(), config)?), None)
    };
    let segments = schedule.segments();
    let t_end = sc.options.t_end;
    for (k, (t_a, tau)) in segments.iter().enumerate() {
        let t_a = t_a.max(0.0);
        let t_b = segments.get(k + 1).map_or(t_end, |s| s.0).min(t_end);
        if t_b <= t_a {
            continue;
        }
        let mut ode = RobotOde::new(&sc.model, &sc.world, tau)?;
        assert_eq!(ode.dim(), y.len());
        if let Some(i) = dopri5.as_mut() {
            i.restart();
            i.integrate(&mut ode, t_a, t_b, &mut y, &mut ())?;
        }
        if let Some(i) = rodas.as_mut() {
            i.restart();
            i.integrate(&mut ode, t_a, t_b, &mut y, &mut ())?;
        }
    }
    let (bare, event_steps) = match (&dopri5, &rodas) {
        (Some(i), _) => (i.stats(), i.event_steps()),
        (_, Some(i)) => (i.stats(), i.event_steps()),
        _ => unreachable!("one integrator"),
    };
    if bare != stats {
        eprintln!("note: the bare integration's stats {bare:?} differ from the run's {stats:?}");
    }
    Ok(Measured {
        pose,
        evals: stats.rhs_evaluations,
        accepted: stats.accepted_steps,
        rejected: stats.rejected_steps,
        event_steps,
        wall: best,
    })
}

fn main() -> Res<()> {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let rodas = args.iter().any(|a| a == "--rodas");
    args.retain(|a| a != "--rodas");
    let (method, rtols) = if rodas {
        (Method::Rodas, [1e-3, 1e-4, 1e-6])
    } else {
        (Method::Rk45, [1e-3, 1e-6, 1e-8])
    };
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
        println!("\n{name} (t_end {} s), {method}", base.options.t_end);
        println!(
            "| rtol | events | accepted | rejected (error test + event) | rhs evaluations | \
             pose error [mm] | yaw error [mrad] | best of 3 wall [ms] |"
        );
        println!("|---|---|---:|---:|---:|---:|---:|---:|");
        for rtol in rtols {
            for events in [false, true] {
                let mut sc = base.clone();
                sc.options.solver.method = method;
                sc.options.solver.rtol = rtol;
                sc.options.solver.events = events;
                match measure(&sc, 3) {
                    Ok(m) => {
                        let p = m.pose;
                        let e = ((p[0] - p_ref[0]).powi(2) + (p[1] - p_ref[1]).powi(2)).sqrt();
                        println!(
                            "| {rtol:e} | {} | {} | {} ({} + {}) | {} | {:.4} | {:.4} | {:.1} |",
                            if events { "on" } else { "off" },
                            m.accepted,
                            m.rejected,
                            m.rejected - m.event_steps,
                            m.event_steps,
                            m.evals,
                            e * 1e3,
                            (p[2] - p_ref[2]).abs() * 1e3,
                            m.wall * 1e3
                        );
                    }
                    Err(e) => println!("| {rtol:e} | {events} | failed: {e} | | | | | |"),
                }
            }
        }
    }
    Ok(())
}
