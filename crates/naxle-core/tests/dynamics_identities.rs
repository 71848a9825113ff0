//! The identities of MODEL.md §7 on random robots and states: `A S = 0`, `H̄` SPD and equal to the
//! structured body block, `H = ∂²T/∂q'²`, `c` from its definition, `g = ∂U/∂q`,
//! `∂D/∂q'`, structured = dense = multiplier forward dynamics, `q' = S v`, `H̄ v' = rhs`.

mod common_robots;
use common_robots::*;
use faer::Mat;
use nalgebra::DMatrix;
use naxle_core::{dense, forward_dynamics, velocity, Data, Model, Terrain, World};

const SEED: u64 = 0x5eed_0001;
const STATES_PER_MODEL: usize = 3;

fn to_na(m: &Mat<f64>) -> DMatrix<f64> {
    DMatrix::from_fn(m.nrows(), m.ncols(), |r, c| m[(r, c)])
}

fn mat_vec(m: &Mat<f64>, x: &[f64]) -> Vec<f64> {
    assert_eq!(m.ncols(), x.len());
    (0..m.nrows())
        .map(|r| (0..m.ncols()).map(|c| m[(r, c)] * x[c]).sum())
        .collect()
}

fn mat_t_vec(m: &Mat<f64>, x: &[f64]) -> Vec<f64> {
    assert_eq!(m.nrows(), x.len());
    (0..m.ncols())
        .map(|c| (0..m.nrows()).map(|r| m[(r, c)] * x[r]).sum())
        .collect()
}

/// Every (name, model, config, q, v, tau, terrain) case of the identity tests: suspended robots
/// alternate between flat ground and a terrain of every kind.
fn for_each_state(
    mut f: impl FnMut(&str, &naxle_core::RobotConfig, &Model, &[f64], &[f64], &[f64], &Terrain),
) {
    let mut rng = Rng::new(SEED ^ 0xabc);
    let models = random_models(SEED);
    assert!(models.len() > 20);
    let mut on_terrain = 0;
    for (m, (name, cfg, model)) in models.iter().enumerate() {
        for s in 0..STATES_PER_MODEL {
            let (q, v) = random_state(&mut rng, model);
            let tau = random_tau(&mut rng, model);
            let terrain = terrain_for(model, m + s);
            on_terrain += usize::from(!terrain.is_flat());
            let name = format!("{name} state {s} ({cfg:?})", cfg = cfg.traction_point);
            let name = if terrain.is_flat() {
                name
            } else {
                format!("{name} on terrain")
            };
            f(&name, cfg, model, &q, &v, &tau, &terrain);
        }
    }
    assert!(on_terrain > 10, "{on_terrain} states on a terrain");
}

#[test]
fn constraint_matrix_annihilates_null_space() {
    for_each_state(|name, _, model, q, _, _, _terrain| {
        let a = dense::constraint_matrix(model, q).unwrap();
        let s = dense::null_space(model, q).unwrap();
        assert_eq!(
            (a.nrows(), a.ncols()),
            (2 * model.n_wheels, model.nq),
            "{name}: A shape"
        );
        assert_eq!(
            (s.nrows(), s.ncols()),
            (model.nq, model.nv),
            "{name}: S shape"
        );
        let a_s = &a * &s;
        let mut worst: f64 = 0.0;
        for r in 0..a_s.nrows() {
            for c in 0..a_s.ncols() {
                worst = worst.max(a_s[(r, c)].abs());
            }
        }
        assert!(worst <= 1e-12, "{name}: max |A S| = {worst:e}");
        // S has full column rank (else A S = 0 would say nothing): SᵀS is positive definite.
        let sts = to_na(&(s.transpose() * &s));
        assert!(sts.cholesky().is_some(), "{name}: S rank deficient");
        // The rows of S for the coordinates in v are rows of the identity.
        let l = model.q_layout;
        let vl = model.v_layout;
        for (c, &k) in model.body_dofs().iter().enumerate() {
            for col in 0..model.nv {
                assert_eq!(
                    s[(k, col)],
                    if col == c { 1.0 } else { 0.0 },
                    "{name}: S row {k}"
                );
            }
        }
        for j in 0..model.n_wheels {
            for col in 0..model.nv {
                assert_eq!(
                    s[(l.spin + j, col)],
                    if col == vl.spin + j { 1.0 } else { 0.0 },
                    "{name}: S spin row"
                );
                assert_eq!(
                    s[(l.motor + j, col)],
                    if col == vl.motor + j { 1.0 } else { 0.0 },
                    "{name}: S motor row"
                );
            }
        }
    });
}

#[test]
fn reduced_mass_matrix_is_spd_and_matches_structured_blocks() {
    let tau_surface = naxle_core::Surface::preset("loose_gravel").unwrap();
    for_each_state(|name, cfg, model, q, v, tau, terrain| {
        let hbar = dense::reduced_mass_matrix(model, q).unwrap();
        let nv = model.nv;
        assert_eq!((hbar.nrows(), hbar.ncols()), (nv, nv));
        let hn = to_na(&hbar);
        let scale = hn.amax();
        for r in 0..nv {
            for c in 0..nv {
                assert!(
                    near(hn[(r, c)], hn[(c, r)], 1e-13, 1e-15 * scale),
                    "{name}: H̄ not symmetric at ({r},{c})"
                );
            }
        }
        assert!(
            hn.clone().cholesky().is_some(),
            "{name}: Cholesky of H̄ failed"
        );
        let eig = hn.clone().symmetric_eigen().eigenvalues;
        assert!(
            eig.min() > 0.0,
            "{name}: smallest eigenvalue of H̄ = {:e}",
            eig.min()
        );

        // Structured body block.
        let mut data = Data::new(model);
        forward_dynamics(
            model,
            &mut data,
            q,
            v,
            tau,
            &World::new(tau_surface.clone(), terrain.clone()),
        )
        .unwrap();
        let dofs = model.body_dofs();
        let nb = dofs.len();
        assert_eq!(
            nb,
            if cfg.suspension == naxle_core::SuspensionKind::Rigid {
                3
            } else {
                6
            }
        );
        for a in 0..nb {
            for b in 0..nb {
                let got = data.body_mass_matrix[(dofs[a], dofs[b])];
                assert!(
                    near(got, hn[(a, b)], 1e-12, 1e-14 * scale),
                    "{name}: body block ({a},{b}): {got:e} vs {:e}",
                    hn[(a, b)]
                );
            }
        }
        // The rest is diagonal: I_wy, J_r, m_L (from the configuration), zero elsewhere.
        let w = model.n_wheels;
        let mut diag = vec![cfg.wheel.inertia_spin; w];
        diag.extend(vec![cfg.motor.inertia; w]);
        if cfg.suspension == naxle_core::SuspensionKind::TwoStage {
            let pm = &cfg.particle.as_ref().unwrap().mass;
            diag.extend((0..w).map(|j| pm.get(j)));
        }
        assert_eq!(nb + diag.len(), nv, "{name}: nv");
        for r in nb..nv {
            for c in 0..nv {
                let want = if r == c { diag[r - nb] } else { 0.0 };
                assert!(
                    near(hn[(r, c)], want, 1e-14, 1e-15 * scale),
                    "{name}: H̄({r},{c}) = {:e}, want {want:e}",
                    hn[(r, c)]
                );
                assert!(
                    near(hn[(c, r)], want, 1e-14, 1e-15 * scale),
                    "{name}: H̄({c},{r}) = {:e}, want {want:e}",
                    hn[(c, r)]
                );
            }
        }
    });
}

#[test]
fn mass_matrix_is_hessian_of_kinetic_energy() {
    let mut rng = Rng::new(SEED ^ 0x77);
    for_each_state(|name, _, model, q, _, _, _terrain| {
        let nq = model.nq;
        let h = dense::mass_matrix(model, q).unwrap();
        let qd0: Vec<f64> = (0..nq).map(|_| rng.range(-1.0, 1.0)).collect();
        let t = |qd: &[f64]| naxle_core::kinetic_energy_full(model, q, qd);
        let eps = 0.1;
        let mut hmax: f64 = 0.0;
        for a in 0..nq {
            for b in 0..nq {
                hmax = hmax.max(h[(a, b)].abs());
            }
        }
        for a in 0..nq {
            for b in 0..nq {
                let mut x = qd0.clone();
                let mut eval = |da: f64, db: f64| {
                    x.copy_from_slice(&qd0);
                    x[a] += da;
                    x[b] += db;
                    t(&x)
                };
                let fd = (eval(eps, eps) - eval(eps, -eps) - eval(-eps, eps) + eval(-eps, -eps))
                    / (4.0 * eps * eps);
                assert!(
                    near(h[(a, b)], fd, 1e-6, 1e-9 * hmax),
                    "{name}: H({a},{b}) = {:e}, finite difference {fd:e}",
                    h[(a, b)]
                );
            }
        }
    });
}

#[test]
fn coriolis_matches_its_definition() {
    for_each_state(|name, _, model, q, v, _, _terrain| {
        let nq = model.nq;
        let c = dense::coriolis(model, q, v).unwrap();
        let qd = dense::velocity_dense(model, q, v).unwrap();
        let eps = 1e-5;
        // (∂(H q')/∂q) q': derivative of H(q) q' along q'.
        let shifted = |s: f64| -> Vec<f64> {
            let qs: Vec<f64> = (0..nq).map(|i| q[i] + s * qd[i]).collect();
            mat_vec(&dense::mass_matrix(model, &qs).unwrap(), &qd)
        };
        let (hp, hm) = (shifted(eps), shifted(-eps));
        // ∂T/∂q at fixed q'.
        let mut qs = q.to_vec();
        let mut dtdq = vec![0.0; nq];
        for k in 0..nq {
            qs[k] = q[k] + eps;
            let tp = naxle_core::kinetic_energy_full(model, &qs, &qd);
            qs[k] = q[k] - eps;
            let tm = naxle_core::kinetic_energy_full(model, &qs, &qd);
            qs[k] = q[k];
            dtdq[k] = (tp - tm) / (2.0 * eps);
        }
        let want: Vec<f64> = (0..nq)
            .map(|i| (hp[i] - hm[i]) / (2.0 * eps) - dtdq[i])
            .collect();
        let scale = max_abs(&want)
            .max(max_abs(&c))
            .max(max_abs(&hp) * max_abs(&qd))
            .max(1e-3);
        assert_vec_near(&format!("{name}: c"), &c, &want, 1e-6, 1e-6 * scale);
    });
}

#[test]
fn potential_and_damping_forces_are_gradients() {
    for_each_state(|name, _, model, q, v, _, terrain| {
        let nq = model.nq;
        let (g, d) = dense::potential_and_damping_forces(model, q, v, terrain).unwrap();
        let eps = 1e-6;
        let mut qs = q.to_vec();
        let mut grad = vec![0.0; nq];
        for k in 0..nq {
            qs[k] = q[k] + eps;
            let up = naxle_core::potential_energy(model, &qs, terrain);
            qs[k] = q[k] - eps;
            let um = naxle_core::potential_energy(model, &qs, terrain);
            qs[k] = q[k];
            grad[k] = (up - um) / (2.0 * eps);
        }
        let scale = max_abs(&grad).max(max_abs(&g)).max(1.0);
        assert_vec_near(&format!("{name}: g"), &g, &grad, 1e-6, 1e-7 * scale);

        let qd = dense::velocity_dense(model, q, v).unwrap();
        let mut x = qd.clone();
        let mut dgrad = vec![0.0; nq];
        let h = 1e-3;
        for k in 0..nq {
            x[k] = qd[k] + h;
            let dp = naxle_core::dissipation_full(model, q, &x, terrain);
            x[k] = qd[k] - h;
            let dm = naxle_core::dissipation_full(model, q, &x, terrain);
            x[k] = qd[k];
            dgrad[k] = (dp - dm) / (2.0 * h);
        }
        let scale = max_abs(&dgrad).max(max_abs(&d)).max(1e-3);
        assert_vec_near(&format!("{name}: dD/dq'"), &d, &dgrad, 1e-8, 1e-10 * scale);
    });
}

#[test]
fn structured_forward_dynamics_matches_dense_and_multiplier_forms() {
    for_each_state(|name, _, model, q, v, tau, terrain| {
        let surfaces = test_worlds(terrain);
        let mut data = Data::new(model);
        for (sname, surface) in &surfaces {
            let what = format!("{name} on {sname}");
            let vdot = forward_dynamics(model, &mut data, q, v, tau, surface)
                .unwrap()
                .to_vec();
            assert!(vdot.iter().all(|x| x.is_finite()), "{what}: non-finite v'");
            let dense_vdot = dense::forward_dynamics_dense(model, q, v, tau, surface).unwrap();
            assert_vec_near(
                &format!("{what}: structured vs dense"),
                &vdot,
                &dense_vdot,
                1e-9,
                1e-9,
            );
            let (kkt_vdot, lambda) =
                dense::forward_dynamics_multiplier(model, q, v, tau, surface).unwrap();
            assert_vec_near(
                &format!("{what}: structured vs multiplier"),
                &vdot,
                &kkt_vdot,
                1e-9,
                1e-9,
            );
            assert_eq!(lambda.len(), 2 * model.n_wheels);

            // Sᵀ applied to the multiplier form: with q'' = S v' + S' v the residual
            // r = H q'' + c + g + ∂D/∂q' − Q is a constraint force, r = Aᵀ λ, so Sᵀ r = 0.
            let s = dense::null_space(model, q).unwrap();
            let sdv = dense::null_space_rate_times_v(model, q, v).unwrap();
            let sv = mat_vec(&s, &vdot);
            let qdd: Vec<f64> = (0..model.nq).map(|i| sv[i] + sdv[i]).collect();
            let hq = mat_vec(&dense::mass_matrix(model, q).unwrap(), &qdd);
            let c = dense::coriolis(model, q, v).unwrap();
            let (g, d) = dense::potential_and_damping_forces(model, q, v, terrain).unwrap();
            let qf = dense::applied_forces(model, q, v, tau, surface).unwrap();
            let r: Vec<f64> = (0..model.nq)
                .map(|i| hq[i] + c[i] + g[i] + d[i] - qf[i])
                .collect();
            let term_scale: Vec<f64> = (0..model.nq)
                .map(|i| hq[i].abs() + c[i].abs() + g[i].abs() + d[i].abs() + qf[i].abs())
                .collect();
            let st_r = mat_t_vec(&s, &r);
            let st_scale = mat_t_vec(&s, &term_scale);
            for k in 0..model.nv {
                assert!(
                    st_r[k].abs() <= 1e-9 * (st_scale[k].abs() + 1.0),
                    "{what}: (Sᵀ r)[{k}] = {:e}",
                    st_r[k]
                );
            }
            // The residual equals Aᵀ λ on every coordinate that is not held by the rigid variant.
            let a = dense::constraint_matrix(model, q).unwrap();
            let at_l = mat_t_vec(&a, &lambda);
            let l = model.q_layout;
            for i in 0..model.nq {
                let held = model.rigid && ((2..5).contains(&i) || i >= l.height);
                if !held {
                    assert!(
                        (r[i] - at_l[i]).abs() <= 1e-9 * (term_scale[i] + at_l[i].abs() + 1.0),
                        "{what}: residual[{i}] = {:e} vs (Aᵀλ)[{i}] = {:e}",
                        r[i],
                        at_l[i]
                    );
                }
            }
        }
    });
}

#[test]
fn velocity_matches_dense_null_space() {
    let surface = naxle_core::Surface::preset("dry_asphalt").unwrap();
    for_each_state(|name, _, model, q, v, tau, terrain| {
        let mut data = Data::new(model);
        let qdot = velocity(model, &mut data, q, v).unwrap().to_vec();
        let want = dense::velocity_dense(model, q, v).unwrap();
        assert_vec_near(&format!("{name}: velocity"), &qdot, &want, 1e-13, 1e-14);
        forward_dynamics(
            model,
            &mut data,
            q,
            v,
            tau,
            &World::new(surface.clone(), terrain.clone()),
        )
        .unwrap();
        assert_vec_near(
            &format!("{name}: data.qdot after forward_dynamics"),
            &data.qdot,
            &want,
            1e-13,
            1e-14,
        );
        // And the constraints hold for it: A q' = 0.
        let a = dense::constraint_matrix(model, q).unwrap();
        let aq = mat_vec(&a, &qdot);
        assert!(
            max_abs(&aq) <= 1e-12 * (1.0 + max_abs(&qdot)),
            "{name}: A q' = {:e}",
            max_abs(&aq)
        );
    });
}

#[test]
fn reduced_mass_matrix_times_acceleration_is_reduced_rhs() {
    for_each_state(|name, _, model, q, v, tau, terrain| {
        let surfaces = test_worlds(terrain);
        let mut data = Data::new(model);
        let hbar = dense::reduced_mass_matrix(model, q).unwrap();
        for (sname, surface) in &surfaces {
            let vdot = forward_dynamics(model, &mut data, q, v, tau, surface)
                .unwrap()
                .to_vec();
            let lhs = mat_vec(&hbar, &vdot);
            let rhs = dense::reduced_rhs(model, q, v, tau, surface).unwrap();
            for k in 0..model.nv {
                let scale: f64 = (0..model.nv)
                    .map(|c| (hbar[(k, c)] * vdot[c]).abs())
                    .sum::<f64>()
                    + rhs[k].abs();
                assert!(
                    (lhs[k] - rhs[k]).abs() <= 1e-10 * scale + 1e-12,
                    "{name} on {sname}: (H̄ v')[{k}] = {:e}, rhs = {:e}",
                    lhs[k],
                    rhs[k]
                );
            }
            // The structured body rhs is the body part of the reduced rhs.
            for (a, &k) in model.body_dofs().iter().enumerate() {
                assert!(
                    near(
                        data.body_rhs[k],
                        rhs[a],
                        1e-10,
                        1e-10 * (1.0 + max_abs(&rhs[..model.body_dofs().len()]))
                    ),
                    "{name} on {sname}: body_rhs[{k}] = {:e}, reduced rhs = {:e}",
                    data.body_rhs[k],
                    rhs[a]
                );
            }
        }
    });
}
