//! Kink events (issue 16, `[solver] events = true`) on the paper's case 1: the integrator ends
//! its steps at the kinks of the right-hand side (the traction table's saturations, the slip
//! ratio's `max`, `N = 0`, the dead zone's edges), the trajectory is the event-free one to the
//! tolerance, and the power balance holds.

use std::ops::ControlFlow;

use naxle_core::integrate::{AcceptedStep, Dopri5, Integrator, OdeSystem, Stats};
use naxle_core::simulate::RobotOde;
use naxle_core::{equilibrium, simulate, Scenario, ScenarioConfig};

fn case1(rtol: f64, events: bool) -> Scenario {
    let mut sc = ScenarioConfig::preset("paper-case1").unwrap();
    sc.solver.rtol = rtol;
    sc.solver.events = events;
    sc.build().unwrap()
}

/// What a bare integration of a schedule scenario did, segment by segment as the driver does.
struct Bare {
    stats: Stats,
    event_steps: u64,
    /// Accepted steps across which a switching function changes sign between `t_old + m` and
    /// `t − m`, `m = 1e-3 h` (a kink well inside the step).
    straddling: usize,
}

fn bare(sc: &Scenario) -> Bare {
    let schedule = sc.input.schedule().unwrap();
    let (nq, nv) = (sc.model.nq, sc.model.nv);
    let mut y = vec![0.0; nq + nv + 2];
    y[..nq].copy_from_slice(&equilibrium(&sc.model, &sc.world.terrain, 0.0, 0.0, 0.0).unwrap());
    let mut integrator = Dopri5::new(y.len(), sc.options.solver.dopri5_config()).unwrap();
    let segments = schedule.segments();
    let t_end = sc.options.t_end;
    let mut straddling = 0;
    for (k, (t_a, tau)) in segments.iter().enumerate() {
        let t_b = segments.get(k + 1).map_or(t_end, |s| s.0).min(t_end);
        let mut ode = RobotOde::new(&sc.model, &sc.world, tau).unwrap();
        // A second copy of the system for the observer's own evaluations.
        let mut probe = RobotOde::new(&sc.model, &sc.world, tau).unwrap();
        let n = probe.n_switches();
        let (mut ya, mut yb) = (vec![0.0; y.len()], vec![0.0; y.len()]);
        let (mut ga, mut gb) = (vec![0.0; n], vec![0.0; n]);
        let mut obs = |s: &AcceptedStep<'_>| {
            let m = 1e-3 * s.h();
            s.interpolate(s.t_old() + m, &mut ya);
            s.interpolate(s.t() - m, &mut yb);
            probe.switches(s.t_old() + m, &ya, &mut ga);
            probe.switches(s.t() - m, &yb, &mut gb);
            if ga.iter().zip(&gb).any(|(a, b)| a * b < 0.0) {
                straddling += 1;
            }
            ControlFlow::Continue(())
        };
        integrator.restart();
        integrator
            .integrate(&mut ode, t_a.max(0.0), t_b, &mut y, &mut obs)
            .unwrap();
    }
    Bare {
        stats: integrator.stats(),
        event_steps: integrator.event_steps(),
        straddling,
    }
}

/// With events no accepted step straddles a kink; without, about a hundred do. Measured at
/// rtol 1e-6: 102 event steps; error-test rejections 1 837 with events, 1 890 without (the
/// rejections of case 1 are set by stability, not by the kinks: docs/performance.md).
#[test]
fn events_end_the_steps_at_the_kinks_of_case1() {
    let off = bare(&case1(1e-6, false));
    let on = bare(&case1(1e-6, true));
    eprintln!(
        "off: {:?}, straddling {}; on: {:?}, {} event steps, straddling {}",
        off.stats, off.straddling, on.stats, on.event_steps, on.straddling
    );
    assert_eq!(off.event_steps, 0);
    assert!(
        off.straddling >= 50,
        "{} steps straddle a kink",
        off.straddling
    );
    assert!(on.event_steps >= 50, "{} event steps", on.event_steps);
    // A few kinks may stay inside a step: a crossing within 1e-3 h of a step's end, or more
    // than three relocations of one step (the error test then decides).
    assert!(
        on.straddling * 10 <= off.straddling,
        "{} of {} steps still straddle a kink",
        on.straddling,
        off.straddling
    );
    // The error test rejects no more steps than without events (each event step is counted as
    // rejected too: it was attempted and discarded).
    let error_rejections = on.stats.rejected_steps - on.event_steps;
    assert!(
        error_rejections <= off.stats.rejected_steps,
        "{error_rejections} error-test rejections with events, {} without",
        off.stats.rejected_steps
    );
    // The driver takes the same steps.
    let sc = case1(1e-6, true);
    let out = simulate(&sc.model, &sc.world, sc.torque_input(), &sc.options).unwrap();
    assert_eq!(out.summary.stats, on.stats);
}

/// The trajectory with events is the event-free one to the tolerance, on the whole output grid.
#[test]
fn events_keep_the_trajectory_of_case1() {
    let run = |events| {
        let sc = case1(1e-7, events);
        let out = simulate(&sc.model, &sc.world, sc.torque_input(), &sc.options).unwrap();
        assert!(out.summary.error.is_none());
        out.trajectory
    };
    let (off, on) = (run(false), run(true));
    assert_eq!(off.len(), on.len());
    assert_eq!(off.t, on.t);
    let nq = off.q.len() / off.len();
    let mut worst = 0.0f64;
    for k in 0..off.len() {
        for i in [0, 1, 5] {
            worst = worst.max((off.q[k * nq + i] - on.q[k * nq + i]).abs());
        }
    }
    // The pose moves about 2 m; both runs are within ~1 µm of an rtol 1e-10 reference.
    assert!(worst < 1e-5, "largest pose difference {worst:e}");
    assert!(worst > 0.0, "the events changed nothing");
}

/// The power balance `E − E₀ = W_in − W_diss` holds with events as without (the test of
/// `tests/simulate.rs` at the same tight tolerance).
#[test]
fn power_balance_holds_with_events() {
    let mut sc = ScenarioConfig::preset("paper-case1").unwrap();
    sc.solver.rtol = 1e-8;
    sc.solver.atol = 1e-10;
    sc.solver.events = true;
    let sc = sc.build().unwrap();
    let out = simulate(&sc.model, &sc.world, sc.torque_input(), &sc.options).unwrap();
    assert!(out.summary.error.is_none());
    let tr = &out.trajectory;
    let scale = tr
        .input_work
        .last()
        .unwrap()
        .abs()
        .max(tr.dissipated.last().unwrap().abs());
    assert!(scale > 100.0, "the motors do work: {scale}");
    let worst = tr
        .balance_residual()
        .iter()
        .map(|r| r.abs())
        .fold(0.0, f64::max);
    assert!(
        worst / scale <= 1e-6,
        "energy balance residual {worst:e} J of {scale:e} J"
    );
}

/// `events = true` is refused for the fixed-step methods, naming the field.
#[test]
fn events_are_refused_for_fixed_step_methods() {
    let mut sc = ScenarioConfig::preset("paper-case1").unwrap();
    sc.solver.events = true;
    sc.solver.method = naxle_core::Method::Rk4;
    let e = sc.build().unwrap_err().to_string();
    assert!(e.contains("solver.events"), "{e}");
}
