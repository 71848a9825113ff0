//! The analytic Jacobians (`naxle_core::jacobians`) against central finite differences: on the
//! reference robots and random robots of every size and variant, every traction model, flat
//! ground, terrain and surface patches; at the kinks of the traction table from either side, the
//! dead zone, `N = 0` and the motor envelopes; and their structure.

mod common_robots;
use common_robots::*;

use naxle_core::{
    forward_dynamics, jacobians, linearize, Data, Jacobians, Model, RobotConfig, Surface, World,
};

/// `f(x, τ) = (q', v')`.
fn f(model: &Model, world: &World, data: &mut Data, q: &[f64], v: &[f64], tau: &[f64]) -> Vec<f64> {
    let vdot = forward_dynamics(model, data, q, v, tau, world)
        .unwrap()
        .to_vec();
    let mut out = data.qdot.clone();
    out.extend(vdot);
    out
}

/// `[A | B]` of the analytic Jacobians, in the layout of [`linearize`].
fn assemble(model: &Model, j: &Jacobians) -> (nalgebra::DMatrix<f64>, nalgebra::DMatrix<f64>) {
    let (nq, nv, w) = (model.nq, model.nv, model.n_wheels);
    let n = nq + nv;
    let mut a = nalgebra::DMatrix::zeros(n, n);
    a.view_mut((0, 0), (nq, nq)).copy_from(&j.dqdot_dq);
    a.view_mut((0, nq), (nq, nv)).copy_from(&j.dqdot_dv);
    a.view_mut((nq, 0), (nv, nq)).copy_from(&j.dvdot_dq);
    a.view_mut((nq, nq), (nv, nv)).copy_from(&j.dvdot_dv);
    let mut b = nalgebra::DMatrix::zeros(n, w);
    b.view_mut((nq, 0), (nv, w)).copy_from(&j.dvdot_dtau);
    (a, b)
}

/// The largest error of the analytic `[A | B]` against the central differences of
/// [`linearize`], relative to each entry where it is at least `1e-3` of its column's largest,
/// and to `1e-3` of the column's largest below that; an error within 100 times the differences'
/// own round-off (`ε |f_r| / h_c`, `h_c` their step) counts as none.
fn worst_error(model: &Model, world: &World, q: &[f64], v: &[f64], tau: &[f64]) -> (f64, String) {
    let j = jacobians(model, world, q, v, tau).unwrap();
    let (a, b) = assemble(model, &j);
    let lin = linearize(model, world, q, v, tau).unwrap();
    let fx = f(model, world, &mut Data::new(model), q, v, tau);
    let x: Vec<f64> = q.iter().chain(v).chain(tau).copied().collect();
    let mut worst = (0.0, String::new());
    for (name, got, want, c0) in [("A", &a, &lin.a, 0), ("B", &b, &lin.b, fx.len())] {
        for c in 0..want.ncols() {
            let scale = (0..want.nrows()).fold(0.0f64, |m, r| m.max(want[(r, c)].abs()));
            let h = f64::EPSILON.cbrt() * x[c0 + c].abs().max(1.0);
            for r in 0..want.nrows() {
                let (g, w) = (got[(r, c)], want[(r, c)]);
                let round_off = 100.0 * f64::EPSILON * fx[r].abs() / h;
                let err =
                    ((g - w).abs() - round_off).max(0.0) / w.abs().max(1e-3 * scale).max(1e-9);
                if err > worst.0 || err.is_nan() {
                    worst = (
                        err,
                        format!("{name}[{r}, {c}]: analytic {g:e}, differences {w:e}"),
                    );
                }
            }
        }
    }
    worst
}

fn reference_models() -> Vec<(String, Model)> {
    let mut out: Vec<_> = ["paper", "paper_rigid", "six_wheel", "paper_stiff"]
        .iter()
        .map(|n| (n.to_string(), Model::preset(n).unwrap()))
        .collect();
    let mut mount = RobotConfig::preset("paper").unwrap();
    mount.traction_point = naxle_core::TractionPoint::Mount;
    out.push(("paper (mount)".into(), Model::new(&mount).unwrap()));
    out
}

/// Every reference robot, random robots of every size and variant, every traction model, flat
/// ground and terrain, patches: the analytic Jacobians agree with central differences to 1e-6.
#[test]
fn agrees_with_central_differences() {
    let mut rng = Rng::new(17);
    let mut models = reference_models();
    models.extend(
        random_models(5)
            .into_iter()
            .map(|(n, _, m)| (n, m))
            .step_by(3),
    );
    let mut worst = (0.0, String::new());
    for (name, model) in &models {
        for k in 0..2 {
            let terrain = terrain_for(model, k);
            for (surface, world) in test_worlds(&terrain) {
                let (q, v) = random_state(&mut rng, model);
                let tau = random_tau(&mut rng, model);
                let (err, at) = worst_error(model, &world, &q, &v, &tau);
                if err > worst.0 {
                    worst = (err, format!("{name} on {surface} (terrain {k}): {at}"));
                }
            }
        }
    }
    println!("worst relative error: {:e} at {}", worst.0, worst.1);
    assert!(worst.0 <= 1e-6, "{:e} at {}", worst.0, worst.1);
}

fn with_motor(key: &str, value: serde_json::Value) -> Model {
    let mut json = serde_json::to_value(RobotConfig::preset("paper").unwrap()).unwrap();
    json["motor"][key] = value;
    Model::new(&RobotConfig::from_json_value(json).unwrap()).unwrap()
}

/// The paper robot driving straight ahead at 0.5 m/s, level, at its equilibrium height, every
/// wheel driving with a slip ratio of about 2 % (away from the slip ratio's `max` switch at
/// `r θw' = ρ'`) and the motor joints relaxed.
fn straight(model: &Model) -> (Vec<f64>, Vec<f64>) {
    let mut q =
        naxle_core::equilibrium(model, &naxle_core::Terrain::flat(), 0.0, 0.0, 0.0).unwrap();
    let mut v = vec![0.0; model.nv];
    v[0] = 0.5;
    let (ql, vl) = (model.q_layout, model.v_layout);
    for j in 0..model.n_wheels {
        v[vl.spin + j] = 0.51 / model.wheel_radius;
        v[vl.motor + j] = v[vl.spin + j];
        q[ql.motor + j] = q[ql.spin + j];
    }
    (q, v)
}

fn jac(model: &Model, world: &World, q: &[f64], v: &[f64], tau: &[f64]) -> Jacobians {
    jacobians(model, world, q, v, tau).unwrap()
}

/// The table's saturation kinks, from either side: below and above the peak slip ratio and
/// the peak slip angle, the Jacobians agree with central differences, and the derivative of the
/// force jumps as the law says (`∂v'_θw/∂θw'` loses the traction term once `|κ| ≥ κ_p`, `∂η''`
/// loses the lateral one once `|α| ≥ α_p`); exactly at a kink the result is one of the two
/// one-sided derivatives, not their average.
#[test]
fn table_kinks_from_either_side() {
    let model = Model::preset("paper").unwrap();
    let world = World::from(Surface::preset("loose_gravel").unwrap());
    let (kp, ap) = (0.4, 10f64.to_radians()); // the preset's κ_p, α_p
    let (nq, vl, r) = (model.nq, model.v_layout, model.wheel_radius);
    let tau = vec![0.3; 4];
    let spin_col = nq + vl.spin;
    let spin_row = nq + vl.spin;
    let mut slopes = Vec::new();
    for kappa in [kp * (1.0 - 1e-3), kp * (1.0 + 1e-3), kp] {
        let (q, mut v) = straight(&model);
        // κ = (r ω − ρ') / (r ω) for wheel 0.
        v[vl.spin] = 0.5 / (r * (1.0 - kappa));
        if kappa != kp {
            let (err, at) = worst_error(&model, &world, &q, &v, &tau);
            assert!(err <= 1e-6, "κ = {kappa}: {err:e} at {at}");
        }
        let (a, _) = assemble(&model, &jac(&model, &world, &q, &v, &tau));
        slopes.push(a[(spin_row, spin_col)]);
    }
    // Unsaturated: the traction stiffens the spin mode; saturated: only the rolling
    // resistance's slope is left (and the motor joint's damping, zero for the paper robot).
    assert!(slopes[0] < -100.0, "{slopes:?}");
    assert!(slopes[1].abs() < 1e-3 * slopes[0].abs(), "{slopes:?}");
    // At the kink (within round-off of κ = κ_p): one of the one-sided differences.
    let (q, mut v) = straight(&model);
    v[vl.spin] = 0.5 / (r * (1.0 - kp));
    let mut data = Data::new(&model);
    let f0 = f(&model, &world, &mut data, &q, &v, &tau)[spin_row];
    let one_sided = |h: f64, data: &mut Data| {
        let mut vh = v.clone();
        vh[vl.spin] += h;
        (f(&model, &world, data, &q, &vh, &tau)[spin_row] - f0) / h
    };
    let (right, left) = (one_sided(1e-7, &mut data), one_sided(-1e-7, &mut data));
    assert!(right.abs() < 1e-3 * left.abs(), "{right} {left}");
    let at = slopes[2];
    let near = |x: f64| (at - x).abs() <= 1e-4 * left.abs();
    assert!(near(left) || near(right), "{at} vs {left} / {right}");

    // The lateral kink: a sideways velocity that puts α of every wheel near α_p.
    let mut lateral = Vec::new();
    for alpha in [ap * (1.0 - 1e-3), ap * (1.0 + 1e-3)] {
        let (q, mut v) = straight(&model);
        v[1] = 0.5 * alpha.tan();
        let (err, at) = worst_error(&model, &world, &q, &v, &tau);
        assert!(err <= 1e-6, "α = {alpha}: {err:e} at {at}");
        let (a, _) = assemble(&model, &jac(&model, &world, &q, &v, &tau));
        lateral.push(a[(nq + 1, nq + 1)]);
    }
    // ∂y''/∂y': the lateral forces damp the sideways motion below α_p, not above.
    assert!(lateral[0] < -1.0 && lateral[1].abs() < 1e-9, "{lateral:?}");
}

/// `N = 0`: a wheel pulled off the ground has no traction and no traction derivatives; just
/// on the ground it has them, and both agree with central differences.
#[test]
fn lifted_wheel_has_no_traction_derivatives() {
    let model = Model::preset("paper").unwrap();
    let world = World::from(Surface::preset("dry_asphalt").unwrap());
    let (ql, vl, nq) = (model.q_layout, model.v_layout, model.nq);
    let tau = vec![0.5; 4];
    let mut grip = Vec::new();
    for lift in [-1e-3, 2e-3] {
        let (mut q, mut v) = straight(&model);
        v[vl.spin] *= 1.1; // a slipping wheel 0
                           // The lower stage's force plus the wheel's weight is `N`: raise the particle of wheel 0
                           // by the static deflection and a bit (or a little less).
        let p = &model.wheels[0];
        let n0 = model.wheel_mass * model.gravity;
        let static_defl =
            (p.static_upper_force + p.particle_mass * model.gravity + n0) / p.lower_stiffness;
        q[ql.height] += static_defl + lift;
        let mut data = Data::new(&model);
        let ws = naxle_core::wheel_state(&model, &mut data, &q, &v, &world).unwrap();
        assert_eq!(ws.normal_load[0] == 0.0, lift > 0.0, "{:?}", ws.normal_load);
        let (err, at) = worst_error(&model, &world, &q, &v, &tau);
        assert!(err <= 1e-6, "lift {lift}: {err:e} at {at}");
        let (a, _) = assemble(&model, &jac(&model, &world, &q, &v, &tau));
        // ∂θw''_0/∂h_0: through N into the traction.
        grip.push(a[(nq + vl.spin, ql.height)]);
    }
    assert!(grip[0].abs() > 1.0 && grip[1] == 0.0, "{grip:?}");
}

/// The backlash dead zone: inside it the motor joint carries no stiffness, outside it carries
/// `K_t`; both agree with central differences.
#[test]
fn dead_zone_edges() {
    let mut cfg = RobotConfig::preset("paper").unwrap();
    cfg.motor.backlash = 0.02;
    let model = Model::new(&cfg).unwrap();
    let world = World::from(Surface::preset("loose_gravel").unwrap());
    let (ql, vl, nq) = (model.q_layout, model.v_layout, model.nq);
    let tau = vec![0.2; 4];
    let mut k = Vec::new();
    for e in [0.005, 0.015, -0.015] {
        let (mut q, v) = straight(&model);
        q[ql.motor] = q[ql.spin] - e;
        let (err, at) = worst_error(&model, &world, &q, &v, &tau);
        assert!(err <= 1e-6, "e = {e}: {err:e} at {at}");
        let (a, _) = assemble(&model, &jac(&model, &world, &q, &v, &tau));
        k.push(a[(nq + vl.motor, ql.spin)]);
    }
    let kt = model.motor_stiffness / model.motor_inertia;
    assert_eq!(k[0], 0.0);
    assert!(
        (k[1] - kt).abs() <= 1e-12 * kt && (k[2] - kt).abs() <= 1e-12 * kt,
        "{k:?}"
    );
}

/// The motor envelopes (`motor.limits`, `motor.dc`): `∂v'/∂τ` and the back-EMF's `∂/∂θm'` agree
/// with central differences inside the envelope and on its edges (a saturated input has no
/// effect).
#[test]
fn motor_envelopes() {
    let limits = with_motor(
        "limits",
        serde_json::json!({"stall_torque": 2.5, "no_load_speed": 300.0, "power_limit": 20.0}),
    );
    let dc = with_motor(
        "dc",
        serde_json::json!({"torque_constant": 0.02, "back_emf_constant": 0.02, "resistance": 1.0,
                           "gear_ratio": 20.0, "current_limit": 5.0, "supply_voltage": 12.0}),
    );
    let world = World::from(Surface::preset("loose_gravel").unwrap());
    for (name, model, inputs) in [
        ("limits", &limits, [0.5, 1.5, 2.4, 5.0]),
        ("dc", &dc, [1.0, 4.0, 8.0, 15.0]),
    ] {
        let (q, v) = straight(model);
        let (err, at) = worst_error(model, &world, &q, &v, &inputs);
        assert!(err <= 1e-6, "{name}: {err:e} at {at}");
        let j = jac(model, &world, &q, &v, &inputs);
        let vl = model.v_layout;
        // The last input is beyond the envelope: no effect.
        assert_eq!(j.dvdot_dtau[(vl.motor + 3, 3)], 0.0, "{name}");
        assert!(j.dvdot_dtau[(vl.motor, 0)] > 0.0, "{name}");
    }
}

/// The structure: `∂q'/∂v = S`, zero columns for `η_j`, `ρ_j`, `∂v'/∂τ` diagonal in the motor
/// rows; bad inputs get errors naming them.
#[test]
fn structure_and_errors() {
    let model = Model::preset("six_wheel").unwrap();
    let world = World::from(Surface::preset("loose_gravel").unwrap());
    let mut rng = Rng::new(3);
    let (q, v) = random_state(&mut rng, &model);
    let tau = random_tau(&mut rng, &model);
    let j = jac(&model, &world, &q, &v, &tau);
    let (ql, vl, w) = (model.q_layout, model.v_layout, model.n_wheels);
    let lin = linearize(&model, &world, &q, &v, &tau).unwrap();
    for r in 0..model.nq {
        for c in 0..model.nv {
            let want = lin.a[(r, model.nq + c)];
            assert!((j.dqdot_dv[(r, c)] - want).abs() <= 1e-9 * (1.0 + want.abs()));
        }
    }
    for c in (ql.eta..ql.eta + w).chain(ql.rho..ql.rho + w) {
        assert!(j.dqdot_dq.column(c).iter().all(|x| *x == 0.0));
        assert!(j.dvdot_dq.column(c).iter().all(|x| *x == 0.0));
    }
    for r in 0..model.nv {
        for c in 0..w {
            let nonzero = j.dvdot_dtau[(r, c)] != 0.0;
            assert_eq!(nonzero, r == vl.motor + c, "row {r}, column {c}");
        }
    }
    let bad = |e: naxle_core::NaxleError| e.to_string();
    let msg = bad(jacobians(&model, &world, &q[1..], &v, &tau).unwrap_err());
    assert!(msg.contains('q'), "{msg}");
    let mut vn = v.clone();
    vn[2] = f64::NAN;
    let msg = bad(jacobians(&model, &world, &q, &vn, &tau).unwrap_err());
    assert!(msg.contains("v"), "{msg}");
    let msg = bad(jacobians(&model, &world, &q, &v, &tau[1..]).unwrap_err());
    assert!(msg.contains("tau"), "{msg}");
}

/// `jacobians_into` with buffers reused across states (only the sparsity pattern is written)
/// equals `jacobians` at each state, bit for bit; wrong buffers are named.
#[test]
fn reused_buffers_equal_fresh_ones() {
    let terrain = test_terrain();
    for name in ["paper", "paper_rigid", "six_wheel"] {
        let model = Model::preset(name).unwrap();
        let world = World::new(Surface::preset("dry_asphalt").unwrap(), {
            if model.rigid {
                naxle_core::Terrain::flat()
            } else {
                terrain.clone()
            }
        });
        let (n, w) = (model.nq + model.nv, model.n_wheels);
        let mut work = naxle_core::JacobianWork::new(&model);
        let (mut a, mut b) = (vec![0.0; n * n], vec![0.0; n * w]);
        let mut rng = Rng::new(11);
        for _ in 0..4 {
            let (q, v) = random_state(&mut rng, &model);
            let tau = random_tau(&mut rng, &model);
            naxle_core::jacobians_into(&model, &world, &q, &v, &tau, &mut work, &mut a, &mut b)
                .unwrap();
            let (fa, fb) = assemble(&model, &jac(&model, &world, &q, &v, &tau));
            for r in 0..n {
                for c in 0..n {
                    assert_eq!(a[r * n + c], fa[(r, c)], "{name}: A[{r}, {c}]");
                }
                for c in 0..w {
                    assert_eq!(b[r * w + c], fb[(r, c)], "{name}: B[{r}, {c}]");
                }
            }
        }
        let (q, v) = random_state(&mut rng, &model);
        let tau = random_tau(&mut rng, &model);
        let err = naxle_core::jacobians_into(
            &model,
            &world,
            &q,
            &v,
            &tau,
            &mut work,
            &mut a[1..],
            &mut b,
        )
        .unwrap_err()
        .to_string();
        assert!(err.contains("jac"), "{err}");
    }
}
