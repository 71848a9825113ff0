//! `linearize`: the Jacobians of `x' = f(x, τ)` against directional central differences and a
//! Richardson-extrapolated difference, their structure, the invariants of the rest state, and
//! the errors of bad inputs.

mod common_robots;
use common_robots::*;

use naxle_core::{
    dense, equilibrium, forward_dynamics, linearize, Data, Model, NaxleError, Surface, World,
};

/// `f(x, τ) = (q', v')`.
fn f(model: &Model, world: &World, data: &mut Data, x: &[f64], tau: &[f64]) -> Vec<f64> {
    let (q, v) = x.split_at(model.nq);
    let vdot = forward_dynamics(model, data, q, v, tau, world)
        .unwrap()
        .to_vec();
    let mut out = data.qdot.clone();
    out.extend(vdot);
    out
}

/// Asserts `got ≈ want` entry by entry against a scale per entry (`Σ_k |M_ik δ_k|`: the size of
/// the terms whose sum is compared, so that cancellation does not make the test meaningless).
fn assert_near_scaled(what: &str, got: &[f64], want: &[f64], scale: &[f64], rel: f64) {
    for i in 0..got.len() {
        let err = (got[i] - want[i]).abs();
        let tol = rel * scale[i].max(want[i].abs()) + 1e-12;
        assert!(
            err <= tol,
            "{what}[{i}]: got {:e}, want {:e}, scale {:e}",
            got[i],
            want[i],
            scale[i]
        );
    }
}

fn mat_vec(m: &nalgebra::DMatrix<f64>, x: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let mut y = vec![0.0; m.nrows()];
    let mut s = vec![0.0; m.nrows()];
    for r in 0..m.nrows() {
        for c in 0..m.ncols() {
            y[r] += m[(r, c)] * x[c];
            s[r] += (m[(r, c)] * x[c]).abs();
        }
    }
    (y, s)
}

fn reference_models() -> Vec<(String, Model)> {
    ["paper", "paper_rigid", "six_wheel", "paper_stiff"]
        .iter()
        .map(|n| (n.to_string(), Model::preset(n).unwrap()))
        .collect()
}

/// (a), (b): `A δx` and `B δτ` agree with `(f(x + δ) − f(x − δ)) / 2` for random small `δ`,
/// on the reference robots, every traction model, flat ground and terrain.
#[test]
fn jacobians_predict_directional_differences() {
    let mut rng = Rng::new(19);
    let mut worst = 0.0f64;
    for (name, model) in reference_models() {
        let n = model.nq + model.nv;
        let mut data = Data::new(&model);
        for k in 0..4 {
            let terrain = terrain_for(&model, k);
            for (sname, world) in test_worlds(&terrain) {
                let (q, v) = random_state(&mut rng, &model);
                let tau = random_tau(&mut rng, &model);
                let lin = linearize(&model, &world, &q, &v, &tau).unwrap();
                let x: Vec<f64> = q.iter().chain(&v).copied().collect();
                // δx with entries ~1e-5 of their scale.
                let dx: Vec<f64> = x
                    .iter()
                    .map(|xi| 1e-5 * rng.range(-1.0, 1.0) * xi.abs().max(1.0))
                    .collect();
                let xp: Vec<f64> = x.iter().zip(&dx).map(|(a, b)| a + b).collect();
                let xm: Vec<f64> = x.iter().zip(&dx).map(|(a, b)| a - b).collect();
                let fp = f(&model, &world, &mut data, &xp, &tau);
                let fm = f(&model, &world, &mut data, &xm, &tau);
                let want: Vec<f64> = (0..n).map(|i| 0.5 * (fp[i] - fm[i])).collect();
                let (got, scale) = mat_vec(&lin.a, &dx);
                let ctx = format!("{name} on {sname}, terrain {k}: A dx");
                assert_near_scaled(&ctx, &got, &want, &scale, 1e-5);
                for i in 0..n {
                    let s = scale[i].max(want[i].abs());
                    if s > 1e-9 {
                        worst = worst.max((got[i] - want[i]).abs() / s);
                    }
                }
                // B: a torque perturbation.
                let dt: Vec<f64> = (0..model.n_wheels)
                    .map(|_| 1e-4 * rng.range(-1.0, 1.0))
                    .collect();
                let tp: Vec<f64> = tau.iter().zip(&dt).map(|(a, b)| a + b).collect();
                let tm: Vec<f64> = tau.iter().zip(&dt).map(|(a, b)| a - b).collect();
                let fp = f(&model, &world, &mut data, &x, &tp);
                let fm = f(&model, &world, &mut data, &x, &tm);
                let want: Vec<f64> = (0..n).map(|i| 0.5 * (fp[i] - fm[i])).collect();
                let (got, scale) = mat_vec(&lin.b, &dt);
                let ctx = format!("{name} on {sname}, terrain {k}: B dtau");
                assert_near_scaled(&ctx, &got, &want, &scale, 1e-7);
            }
        }
    }
    eprintln!("worst relative residual of A dx: {worst:e}");
}

/// The central differences with scaled steps agree with a Richardson-extrapolated difference
/// (steps h, h/2, h/4 with h = 1e-4 relative: other steps, a higher order) to 1e-6 relative,
/// beyond the round-off bound `ε |f_r| / h` of the differences.
#[test]
fn agrees_with_richardson_extrapolation() {
    let mut rng = Rng::new(7);
    let (mut worst, mut worst_plain) = (0.0f64, 0.0f64);
    for (name, model) in reference_models() {
        let n = model.nq + model.nv;
        let mut data = Data::new(&model);
        for (sname, surface) in test_surfaces() {
            let world = World::new(surface, terrain_for(&model, 1));
            let (q, v) = random_state(&mut rng, &model);
            let tau = random_tau(&mut rng, &model);
            let lin = linearize(&model, &world, &q, &v, &tau).unwrap();
            let x: Vec<f64> = q.iter().chain(&v).copied().collect();
            let f0 = f(&model, &world, &mut data, &x, &tau);
            for i in 0..n {
                let h_lin = f64::EPSILON.cbrt() * x[i].abs().max(1.0);
                let h = 1e-4 * x[i].abs().max(1.0);
                let d = |h: f64, data: &mut Data| -> Vec<f64> {
                    let mut xp = x.clone();
                    let mut xm = x.clone();
                    xp[i] += h;
                    xm[i] -= h;
                    let fp = f(&model, &world, data, &xp, &tau);
                    let fm = f(&model, &world, data, &xm, &tau);
                    (0..n).map(|r| (fp[r] - fm[r]) / (2.0 * h)).collect()
                };
                let d1 = d(h, &mut data);
                let d2 = d(0.5 * h, &mut data);
                let d4 = d(0.25 * h, &mut data);
                // Two Richardson levels: O(h^6).
                let r1: Vec<f64> = (0..n).map(|r| (4.0 * d2[r] - d1[r]) / 3.0).collect();
                let r2: Vec<f64> = (0..n).map(|r| (4.0 * d4[r] - d2[r]) / 3.0).collect();
                let rich: Vec<f64> = (0..n).map(|r| (16.0 * r2[r] - r1[r]) / 15.0).collect();
                let col_scale = rich.iter().fold(0.0f64, |m, y| m.max(y.abs()));
                for r in 0..n {
                    let err = (lin.a[(r, i)] - rich[r]).abs();
                    // 1e-6 relative, plus the round-off of both differences (ε |f_r| / h each).
                    let round_off = 4.0 * f64::EPSILON * f0[r].abs() * (1.0 / h_lin + 1.0 / h);
                    let tol = 1e-6 * rich[r].abs() + round_off + 1e-12 * col_scale;
                    assert!(
                        err <= tol,
                        "{name} on {sname}: A[{r}, {i}] = {:e}, Richardson {:e}; d1 {:e} d2 {:e} d4 {:e} col {:e}",
                        lin.a[(r, i)],
                        rich[r],
                        d1[r],
                        d2[r],
                        d4[r],
                        col_scale
                    );
                    if rich[r] != 0.0 {
                        worst = worst.max(err / tol);
                    }
                    if rich[r].abs() >= 1e-3 * col_scale {
                        worst_plain = worst_plain.max(err / rich[r].abs());
                    }
                }
            }
        }
    }
    eprintln!(
        "Richardson: worst error / tolerance {worst:e}; worst relative difference of the \
         entries >= 1e-3 of their column's largest {worst_plain:e}"
    );
}

/// (c) Structure: `∂q'/∂v = S(q)`, `∂q'/∂τ = 0`, `∂v'/∂τ_j = e_{θm_j} / J_r`; the columns of
/// `η_j`, `ρ_j` vanish; the columns of `θw_j` and `θm_j` are opposite (only the joint error
/// `θw − θm` acts); on flat ground the columns of `x`, `y` vanish.
#[test]
fn structure_of_the_jacobians() {
    let mut rng = Rng::new(3);
    for (name, model) in reference_models() {
        let (nq, nv, w) = (model.nq, model.nv, model.n_wheels);
        let ql = model.q_layout;
        let vl = model.v_layout;
        for k in 0..2 {
            let world = World::new(
                Surface::preset("loose_gravel").unwrap(),
                terrain_for(&model, k),
            );
            let (q, v) = random_state(&mut rng, &model);
            let tau = random_tau(&mut rng, &model);
            let lin = linearize(&model, &world, &q, &v, &tau).unwrap();
            let s = dense::null_space(&model, &q).unwrap();
            for r in 0..nq {
                for c in 0..nv {
                    let want = s[(r, c)];
                    let got = lin.a[(r, nq + c)];
                    assert!(
                        (got - want).abs() <= 1e-9 * want.abs().max(1.0),
                        "{name}: dq'/dv [{r}, {c}] = {got}, S = {want}"
                    );
                }
                for j in 0..w {
                    assert_eq!(lin.b[(r, j)], 0.0, "{name}: dq'/dtau [{r}, {j}]");
                }
            }
            for j in 0..w {
                for r in 0..nv {
                    let want = if r == vl.motor + j {
                        1.0 / model.motor_inertia
                    } else {
                        0.0
                    };
                    let got = lin.b[(nq + r, j)];
                    assert!(
                        (got - want).abs() <= 1e-7 * want.abs().max(1.0),
                        "{name}: dv'/dtau [{r}, {j}] = {got}, want {want}"
                    );
                }
            }
            let n = nq + nv;
            for r in 0..n {
                let row_scale = (0..n).fold(0.0f64, |m, c| m.max(lin.a[(r, c)].abs()));
                for j in 0..w {
                    assert_eq!(lin.a[(r, ql.eta + j)], 0.0, "{name}: column eta_{j}");
                    assert_eq!(lin.a[(r, ql.rho + j)], 0.0, "{name}: column rho_{j}");
                    let sum = lin.a[(r, ql.spin + j)] + lin.a[(r, ql.motor + j)];
                    assert!(
                        sum.abs() <= 1e-8 * row_scale.max(1.0),
                        "{name}: row {r}: columns theta_w_{j} + theta_m_{j} = {sum:e}"
                    );
                }
                if model.rigid {
                    // The held entries: zero rates; z and h_j are not read.
                    let mut held = vec![2, 3, 4];
                    held.extend(ql.height..ql.height + w);
                    for &h in &held {
                        assert_eq!(lin.a[(h, r)], 0.0, "{name}: rigid, row {h}, column {r}");
                    }
                    assert_eq!(lin.a[(r, 2)], 0.0, "{name}: rigid, column z, row {r}");
                    for j in 0..w {
                        assert_eq!(lin.a[(r, ql.height + j)], 0.0, "{name}: rigid, column h");
                    }
                }
                if k == 0 {
                    assert_eq!(lin.a[(r, 0)], 0.0, "{name}: flat ground, column x, row {r}");
                    assert_eq!(lin.a[(r, 1)], 0.0, "{name}: flat ground, column y, row {r}");
                }
            }
        }
    }
}

/// (d) At rest on flat ground with zero torque: `q' = S(q)·0`, so the whole `q`-block of the
/// `q'` rows is zero; the planar pose `x, y, ψ` restores nothing (its columns vanish) and nothing
/// pushes the robot in the plane (the rows of `x'', y'', ψ''` vanish in the `q`-block: the slip
/// is zero, so are the traction forces, and the springs act vertically).
#[test]
fn rest_state_invariants() {
    for (name, model) in reference_models() {
        let (nq, nv) = (model.nq, model.nv);
        let world = World::new(
            Surface::preset("loose_gravel").unwrap(),
            naxle_core::Terrain::flat(),
        );
        for yaw in [0.0, 0.7, -2.5] {
            let q = equilibrium(&model, &world.terrain, 1.5, -0.5, yaw).unwrap();
            let v = vec![0.0; nv];
            let tau = vec![0.0; model.n_wheels];
            let lin = linearize(&model, &world, &q, &v, &tau).unwrap();
            let scale = lin.a.iter().fold(0.0f64, |m, y| m.max(y.abs()));
            let tol = 1e-9 * scale;
            for r in 0..nq {
                for c in 0..nq {
                    assert_eq!(lin.a[(r, c)], 0.0, "{name}: dq'/dq [{r}, {c}] at rest");
                }
            }
            for r in 0..nq + nv {
                for c in [0, 1, 5] {
                    assert!(
                        lin.a[(r, c)].abs() <= tol,
                        "{name}: yaw {yaw}: A[{r}, {c}] = {:e} at rest",
                        lin.a[(r, c)]
                    );
                }
            }
            // The planar accelerations do not depend on the planar pose, the travels, or the
            // wheel and motor angles (at zero slip there is no traction; the motor joint acts
            // on the uncoupled spins). They do depend on z, roll, pitch and the particle
            // heights: those forces act on the body block, which couples to x'', y'' through
            // the reduced mass matrix.
            let planar: &[usize] = if model.rigid { &[0, 1, 2] } else { &[0, 1, 5] };
            let ql = model.q_layout;
            let w = model.n_wheels;
            let mut cols = vec![0, 1, 5];
            cols.extend(ql.eta..ql.height);
            for &r in planar {
                for &c in &cols {
                    assert!(
                        lin.a[(nq + r, c)].abs() <= tol,
                        "{name}: yaw {yaw}: d v'[{r}] / dq[{c}] = {:e} at rest",
                        lin.a[(nq + r, c)]
                    );
                }
            }
            if name == "paper" && yaw == 0.0 {
                eprintln!(
                    "paper at rest: dx''/dpitch = {:e}, dx''/dz = {:e}, dy''/droll = {:e}, \
                     dpsi''/droll = {:e} (w = {w})",
                    lin.a[(nq, 4)],
                    lin.a[(nq, 2)],
                    lin.a[(nq + 1, 3)],
                    lin.a[(nq + 5, 3)]
                );
            }
        }
    }
}

/// (e) Bad inputs are named.
#[test]
fn bad_inputs_are_named() {
    let model = Model::preset("paper").unwrap();
    let world = World::new(
        Surface::preset("loose_gravel").unwrap(),
        naxle_core::Terrain::flat(),
    );
    let q = equilibrium(&model, &world.terrain, 0.0, 0.0, 0.0).unwrap();
    let v = vec![0.0; model.nv];
    let tau = vec![0.0; model.n_wheels];
    let what = |e: NaxleError| match e {
        NaxleError::DimensionMismatch { what, .. } | NaxleError::NonFiniteInput { what, .. } => {
            what
        }
        other => panic!("unexpected error {other}"),
    };
    let e = linearize(&model, &world, &q[1..], &v, &tau).unwrap_err();
    assert_eq!(what(e), "q");
    let e = linearize(&model, &world, &q, &v[1..], &tau).unwrap_err();
    assert_eq!(what(e), "v");
    let e = linearize(&model, &world, &q, &v, &tau[1..]).unwrap_err();
    assert_eq!(what(e), "tau");
    let mut bad = q.clone();
    bad[3] = f64::NAN;
    assert_eq!(
        what(linearize(&model, &world, &bad, &v, &tau).unwrap_err()),
        "q"
    );
    let mut bad = v.clone();
    bad[0] = f64::INFINITY;
    assert_eq!(
        what(linearize(&model, &world, &q, &bad, &tau).unwrap_err()),
        "v"
    );
    let mut bad = tau.clone();
    bad[2] = f64::NAN;
    assert_eq!(
        what(linearize(&model, &world, &q, &v, &bad).unwrap_err()),
        "tau"
    );
    // A rigid robot on terrain.
    let rigid = Model::preset("paper_rigid").unwrap();
    let world = World::new(Surface::preset("loose_gravel").unwrap(), test_terrain());
    let q = equilibrium(&rigid, &naxle_core::Terrain::flat(), 0.0, 0.0, 0.0).unwrap();
    let e = linearize(&rigid, &world, &q, &vec![0.0; rigid.nv], &[0.0; 4]).unwrap_err();
    assert!(
        matches!(e, NaxleError::InvalidParameter { ref name, .. } if name == "terrain"),
        "{e}"
    );
}

/// Richardson difference of column `i` of `f` at `x` (steps `h, h/2, h/4`, two levels).
fn richardson_column(
    model: &Model,
    world: &World,
    data: &mut Data,
    x: &[f64],
    tau: &[f64],
    i: usize,
    h: f64,
) -> Vec<f64> {
    let n = x.len();
    let mut d = |h: f64| -> Vec<f64> {
        let (mut xp, mut xm) = (x.to_vec(), x.to_vec());
        xp[i] += h;
        xm[i] -= h;
        let fp = f(model, world, data, &xp, tau);
        let fm = f(model, world, data, &xm, tau);
        (0..n).map(|r| (fp[r] - fm[r]) / (2.0 * h)).collect()
    };
    let (d1, d2, d4) = (d(h), d(0.5 * h), d(0.25 * h));
    (0..n)
        .map(|r| {
            let r1 = (4.0 * d2[r] - d1[r]) / 3.0;
            let r2 = (4.0 * d4[r] - d2[r]) / 3.0;
            (16.0 * r2 - r1) / 15.0
        })
        .collect()
}

/// At driving states (0.5 s of 1 N·m on every wheel from rest, on gravel and asphalt) every
/// entry of `A` and `B` agrees with the Richardson difference to 1e-6 relative (entries below
/// 1e-3 of their column's largest: to 1e-9 of it).
#[test]
fn agrees_with_richardson_at_driving_states() {
    let mut worst = 0.0f64;
    for (name, model) in reference_models() {
        let w = model.n_wheels;
        for surface in ["loose_gravel", "dry_asphalt"] {
            let world = World::new(
                Surface::preset(surface).unwrap(),
                naxle_core::Terrain::flat(),
            );
            let schedule = naxle_core::TorqueSchedule::new(vec![(0.0, vec![1.0; w])], w).unwrap();
            let out = naxle_core::simulate(
                &model,
                &world,
                naxle_core::TorqueInput::Schedule(&schedule),
                &naxle_core::SimOptions::new(0.5),
            )
            .unwrap();
            let tr = &out.trajectory;
            let k = tr.len() - 1;
            let (q, v) = (tr.q_at(k), tr.v_at(k));
            let tau = vec![1.0; w];
            let lin = linearize(&model, &world, q, v, &tau).unwrap();
            let x: Vec<f64> = q.iter().chain(v).copied().collect();
            let n = x.len();
            let mut data = Data::new(&model);
            for i in 0..n + w {
                let (col, rich) = if i < n {
                    let h = 1e-4 * x[i].abs().max(1.0);
                    let rich = richardson_column(&model, &world, &mut data, &x, &tau, i, h);
                    ((0..n).map(|r| lin.a[(r, i)]).collect::<Vec<_>>(), rich)
                } else {
                    // τ enters linearly: a plain central difference is exact up to round-off.
                    let j = i - n;
                    let (mut tp, mut tm) = (tau.clone(), tau.clone());
                    tp[j] += 1e-3;
                    tm[j] -= 1e-3;
                    let fp = f(&model, &world, &mut data, &x, &tp);
                    let fm = f(&model, &world, &mut data, &x, &tm);
                    let d = (0..n).map(|r| (fp[r] - fm[r]) / 2e-3).collect();
                    ((0..n).map(|r| lin.b[(r, j)]).collect::<Vec<_>>(), d)
                };
                let scale = rich.iter().fold(0.0f64, |m, y| m.max(y.abs()));
                for r in 0..n {
                    let err = (col[r] - rich[r]).abs();
                    if rich[r].abs() >= 1e-3 * scale {
                        worst = worst.max(err / rich[r].abs());
                        assert!(
                            err <= 1e-6 * rich[r].abs(),
                            "{name} on {surface}: column {i}, row {r}: {:e} vs {:e}",
                            col[r],
                            rich[r]
                        );
                    } else {
                        assert!(
                            err <= 1e-9 * scale + 1e-12,
                            "{name} on {surface}: column {i}, row {r}: {:e} vs {:e}",
                            col[r],
                            rich[r]
                        );
                    }
                }
            }
        }
    }
    eprintln!("driving states: worst relative difference to Richardson {worst:e}");
}
