//! RODAS (`method = "rodas"`) on the robot: the power balance at tight tolerance, agreement with
//! RK45 on the paper's cases, its steps on ice against RK45's, and the block-structured linear
//! solves (the wheels' blocks of the Jacobian) against dense ones.

use naxle_core::integrate::{
    Integrator, OdeSystem, Rodas, Rosenbrock, Scheme, SolverConfig, Tolerance,
};
use naxle_core::simulate::RobotOde;
use naxle_core::{equilibrium, simulate, Method, Scenario, ScenarioConfig, SimOutput};

fn case(name: &str, method: Method, rtol: f64, atol: f64, t_end: f64) -> (Scenario, SimOutput) {
    let mut sc = ScenarioConfig::preset(name).unwrap();
    sc.solver.method = method;
    sc.solver.rtol = rtol;
    sc.solver.atol = atol;
    sc.t_end = t_end;
    let sc = sc.build().unwrap();
    let out = simulate(&sc.model, &sc.world, sc.torque_input(), &sc.options).unwrap();
    assert!(
        out.summary.error.is_none(),
        "{name}: {:?}",
        out.summary.error
    );
    (sc, out)
}

fn final_pose(out: &SimOutput) -> (f64, f64) {
    let q = out.trajectory.q_at(out.trajectory.len() - 1);
    (q[0], q[1])
}

/// The largest |energy balance residual| over the samples, and the input work at the end.
fn worst_balance(out: &SimOutput) -> (f64, f64) {
    let tr = &out.trajectory;
    let worst = tr
        .balance_residual()
        .iter()
        .map(|r| r.abs())
        .fold(0.0, f64::max);
    (worst, tr.input_work.last().unwrap().abs())
}

#[test]
fn the_power_balance_holds_over_paper_case1() {
    let (_, out) = case("paper-case1", Method::Rodas, 1e-8, 1e-10, 4.0);
    let (worst, scale) = worst_balance(&out);
    assert!(scale > 100.0, "the motors do work: {scale}");
    assert!(
        worst / scale <= 1e-6,
        "energy balance residual {worst:e} J of {scale:e} J"
    );
}

#[test]
fn its_dense_output_keeps_the_balance_between_long_steps() {
    // On ice at rtol 1e-3 the steps are ~20 ms long, ten torsion periods: the samples between
    // the step ends come from the continuous extension. A Hermite interpolant of the end
    // derivatives put the balance off by ~60 J there; the stage-based extension keeps it.
    let (_, out) = case("paper-case2", Method::Rodas, 1e-3, 1e-9, 4.0);
    assert!(out.summary.stats.accepted_steps < 400);
    let (worst, scale) = worst_balance(&out);
    assert!(
        worst / scale <= 5e-4,
        "energy balance residual {worst:e} J of {scale:e} J"
    );
}

#[test]
fn agrees_with_rk45_on_the_paper_cases() {
    for name in ["paper-case1", "paper-case2", "paper-case3", "paper-case4"] {
        let (_, reference) = case(name, Method::Rk45, 1e-9, 1e-11, 2.0);
        let (_, out) = case(name, Method::Rodas, 1e-5, 1e-9, 2.0);
        let (a, b) = (final_pose(&reference), final_pose(&out));
        let err = (a.0 - b.0).hypot(a.1 - b.1);
        assert!(err < 5e-4, "{name}: final position differs by {err:e} m");
        assert!(a.0.hypot(a.1) > 0.2, "{name}: the robot moved");
    }
}

#[test]
fn on_ice_its_steps_follow_the_accuracy_not_the_stiff_modes() {
    // RK45's step is held by stability (≈ 0.45 ms whatever the tolerance); RODAS's is not.
    let (_, reference) = case("paper-case2", Method::Rk45, 1e-10, 1e-12, 4.0);
    let (_, rk45) = case("paper-case2", Method::Rk45, 1e-3, 1e-9, 4.0);
    let (_, rodas) = case("paper-case2", Method::Rodas, 1e-3, 1e-9, 4.0);
    let (r, p) = (final_pose(&reference), final_pose(&rodas));
    let err = (r.0 - p.0).hypot(r.1 - p.1);
    assert!(err < 1e-3, "RODAS at rtol 1e-3: {err:e} m");
    let (n_rk, n_ro) = (
        rk45.summary.stats.accepted_steps,
        rodas.summary.stats.accepted_steps,
    );
    assert!(10 * n_ro < n_rk, "RODAS {n_ro} steps, RK45 {n_rk}");
}

/// The robot's ODE without its block structure: the implicit methods then solve densely.
struct Dense<'a>(RobotOde<'a>);

impl OdeSystem for Dense<'_> {
    fn dim(&self) -> usize {
        self.0.dim()
    }
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) {
        self.0.rhs(t, y, dy)
    }
    fn enters_rhs(&self, j: usize) -> bool {
        self.0.enters_rhs(j)
    }
    fn is_autonomous(&self) -> bool {
        self.0.is_autonomous()
    }
    fn jacobian(&mut self, t: f64, y: &[f64], jac: &mut [f64]) -> Option<bool> {
        self.0.jacobian(t, y, jac)
    }
}

#[test]
fn block_structured_solves_give_the_dense_solves_results() {
    // Two-stage, rigid (no particle rates) and on terrain.
    for name in ["paper-case1", "paper-case4", "ridge"] {
        let sc = ScenarioConfig::preset(name).unwrap().build().unwrap();
        let (model, world) = (&sc.model, &sc.world);
        assert!(RobotOde::new(model, world, &vec![0.0; model.n_wheels])
            .unwrap()
            .jacobian_blocks()
            .is_some_and(|b| b.len() == model.n_wheels));
        let tau: Vec<f64> = (0..model.n_wheels)
            .map(|j| if j % 2 == 0 { 1.0 } else { 2.0 })
            .collect();
        let mut y0 = equilibrium(model, &world.terrain, 0.0, 0.0, 0.0).unwrap();
        y0.extend(vec![0.0; model.nv + 2]);
        let dim = y0.len();
        let run = |structured: bool, adaptive: bool| {
            let mut y = y0.clone();
            let ode = RobotOde::new(model, world, &tau).unwrap();
            let result = match (structured, adaptive) {
                (true, false) => Rosenbrock::with_max_steps(Scheme::Ros2, dim, 1e-3, 1_000_000)
                    .unwrap()
                    .integrate(&mut { ode }, 0.0, 0.5, &mut y, &mut ()),
                (false, false) => Rosenbrock::with_max_steps(Scheme::Ros2, dim, 1e-3, 1_000_000)
                    .unwrap()
                    .integrate(&mut Dense(ode), 0.0, 0.5, &mut y, &mut ()),
                (s, true) => {
                    let mut m = Rodas::new(
                        dim,
                        SolverConfig {
                            rtol: 1e-7,
                            atol: Tolerance::Scalar(1e-10),
                            ..SolverConfig::default()
                        },
                    )
                    .unwrap();
                    if s {
                        m.integrate(&mut { ode }, 0.0, 0.5, &mut y, &mut ())
                    } else {
                        m.integrate(&mut Dense(ode), 0.0, 0.5, &mut y, &mut ())
                    }
                }
            };
            result.unwrap();
            y
        };
        for adaptive in [false, true] {
            let (a, b) = (run(true, adaptive), run(false, adaptive));
            let moved = a[0].hypot(a[1]);
            assert!(moved > 0.01, "{name}: the robot moved ({moved} m)");
            let worst = a
                .iter()
                .zip(&b)
                .map(|(x, y)| (x - y).abs() / (1.0 + y.abs()))
                .fold(0.0, f64::max);
            // Fixed steps: round-off only. Adaptive: the step sequences may part on round-off,
            // so agreement to the tolerance.
            let bound = if adaptive { 1e-6 } else { 1e-9 };
            assert!(worst < bound, "{name}, adaptive {adaptive}: {worst:e}");
        }
    }
}
