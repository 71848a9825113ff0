//! Physical checks of MODEL.md §9–10: static equilibrium, energy conservation, the power balance,
//! straight-line driving and mirror symmetry.

mod common_robots;
use common_robots::*;
use naxle_core::config::PerWheel;
use naxle_core::{
    energy, equilibrium, forward_dynamics, power, wheel_state, Data, Model, RobotConfig, Surface,
    Terrain, World,
};

/// The ODE right-hand side `(q, v)' = (S v, v')`, optionally with the integral of
/// `power.total` as one extra state.
fn dynamics_rhs<'a>(
    model: &'a Model,
    data: &'a mut Data,
    tau: &'a [f64],
    surface: &'a World,
    with_power: bool,
) -> impl FnMut(&[f64], &mut [f64]) + 'a {
    let (nq, nv) = (model.nq, model.nv);
    move |y: &[f64], dy: &mut [f64]| {
        let (q, v) = (&y[..nq], &y[nq..nq + nv]);
        let vdot = forward_dynamics(model, data, q, v, tau, surface).unwrap();
        dy[nq..nq + nv].copy_from_slice(vdot);
        dy[..nq].copy_from_slice(&data.qdot);
        if with_power {
            dy[nq + nv] = power(model, data, q, v, tau, surface).unwrap().total;
        }
    }
}

fn total_energy(model: &Model, data: &mut Data, y: &[f64], terrain: &Terrain) -> f64 {
    let e = energy(
        model,
        data,
        &y[..model.nq],
        &y[model.nq..model.nq + model.nv],
        terrain,
    )
    .unwrap();
    e.kinetic + e.potential
}

// ------------------------------------------------------------------------------------------
// Equilibrium.

/// Independent Newton solve of ∂U/∂(z, φ, θ, h_j) = 0 with the analytic gradient of MODEL.md §5
/// (free lengths from the configuration) and a finite-difference Jacobian.
fn newton_equilibrium(cfg: &RobotConfig) -> Vec<f64> {
    let n = cfg.axles.len();
    let w = 2 * n;
    let g = cfg.gravity;
    let r = cfg.wheel_radius;
    let up = cfg.upper.as_ref().unwrap();
    let lo = cfg.lower.as_ref().unwrap();
    let get = |p: &PerWheel, j: usize| p.get(j);
    let mass = cfg.particle.as_ref().unwrap().mass.clone();
    let lu = up.free_length.clone().expect("free lengths");
    let ll = lo.free_length.clone().expect("free lengths");
    let grad = |u: &[f64]| -> Vec<f64> {
        let (z, phi, theta) = (u[0], u[1], u[2]);
        let mut gr = vec![0.0; 3 + w];
        gr[0] = cfg.body.mass * g;
        for j in 0..w {
            let (ax, ay, az) = (
                cfg.axles[j / 2],
                if j % 2 == 0 {
                    -cfg.half_width
                } else {
                    cfg.half_width
                },
                cfg.mount_z,
            );
            // World height of the mount: z + (R a).z with R = Rz Ry Rx.
            let pz =
                z - theta.sin() * ax + theta.cos() * phi.sin() * ay + theta.cos() * phi.cos() * az;
            let dpz_dphi = theta.cos() * phi.cos() * ay - theta.cos() * phi.sin() * az;
            let dpz_dtheta =
                -theta.cos() * ax - theta.sin() * phi.sin() * ay - theta.sin() * phi.cos() * az;
            let h = u[3 + j];
            let du = get(&lu, j) - (pz - h);
            let dl = get(&ll, j) - (h - r);
            let (ku, kl) = (get(&up.stiffness, j), get(&lo.stiffness, j));
            // U_j = m_L g h + ½ K_u δ_u² + ½ K_l δ_l², ∂δ_u/∂(z, φ, θ) = −∂P_z/∂·, ∂δ_u/∂h = 1.
            gr[0] -= ku * du;
            gr[1] -= ku * du * dpz_dphi;
            gr[2] -= ku * du * dpz_dtheta;
            gr[3 + j] = get(&mass, j) * g + ku * du - kl * dl;
        }
        gr
    };
    let m = 3 + w;
    // Start level, every upper spring carrying an equal share of the body's weight.
    let mut u = vec![0.0; m];
    let f = cfg.body.mass * g / w as f64;
    for j in 0..w {
        let h = r + get(&ll, j) - (f + get(&mass, j) * g) / get(&lo.stiffness, j);
        u[3 + j] = h;
        u[0] += (h + get(&lu, j) - f / get(&up.stiffness, j) - cfg.mount_z) / w as f64;
    }
    for _ in 0..100 {
        let g0 = grad(&u);
        let eps = 1e-7;
        let mut jac = nalgebra::DMatrix::zeros(m, m);
        for c in 0..m {
            let mut up_ = u.clone();
            up_[c] += eps;
            let mut dn = u.clone();
            dn[c] -= eps;
            let (gp, gm) = (grad(&up_), grad(&dn));
            for rr in 0..m {
                jac[(rr, c)] = (gp[rr] - gm[rr]) / (2.0 * eps);
            }
        }
        let step = jac
            .lu()
            .solve(&nalgebra::DVector::from_vec(g0))
            .expect("singular Jacobian");
        // Damped: no angle step above 0.05 rad.
        let damp = (0.05 / step[1].abs().max(step[2].abs()).max(1e-300)).min(1.0);
        for k in 0..m {
            u[k] -= damp * step[k];
        }
        if step.amax() < 1e-14 {
            break;
        }
    }
    let res = grad(&u);
    assert!(
        max_abs(&res) < 1e-9 * cfg.body.mass * g,
        "independent Newton did not converge: {res:?}"
    );
    u
}

fn assert_at_rest(what: &str, model: &Model, q: &[f64]) {
    let mut data = Data::new(model);
    let v = vec![0.0; model.nv];
    let tau = vec![0.0; model.n_wheels];
    for (sname, surface) in test_worlds(&Terrain::flat()) {
        let vdot = forward_dynamics(model, &mut data, q, &v, &tau, &surface).unwrap();
        let worst = max_abs(vdot);
        assert!(
            worst < 1e-9 * model.gravity,
            "{what} on {sname}: |v'| = {worst:e} at equilibrium"
        );
    }
}

#[test]
fn equilibrium_is_at_rest_for_presets() {
    for name in ["paper", "paper_rigid", "six_wheel"] {
        let model = Model::preset(name).unwrap();
        let q = equilibrium(&model, &naxle_core::Terrain::flat(), 1.5, -2.0, 0.7).unwrap();
        assert_eq!((q[0], q[1], q[5]), (1.5, -2.0, 0.7));
        assert_at_rest(name, &model, &q);
    }
}

#[test]
fn equilibrium_with_installed_lengths_is_the_installed_configuration() {
    let mut rng = Rng::new(11);
    let mut cases: Vec<(String, RobotConfig)> =
        vec![("paper".into(), RobotConfig::preset("paper").unwrap())];
    for n in 2..=8 {
        cases.push((
            format!("random n={n}"),
            random_robot(&mut rng, n, false, true, Lengths::Installed),
        ));
    }
    for (name, cfg) in cases {
        let model = Model::new(&cfg).unwrap();
        let (x, y, yaw) = (
            rng.range(-3.0, 3.0),
            rng.range(-3.0, 3.0),
            rng.range(-3.0, 3.0),
        );
        let q = equilibrium(&model, &naxle_core::Terrain::flat(), x, y, yaw).unwrap();
        let l = model.q_layout;
        let w = model.n_wheels;
        let r = cfg.wheel_radius;
        let lu = cfg
            .upper
            .as_ref()
            .unwrap()
            .installed_length
            .clone()
            .unwrap();
        let ll = cfg
            .lower
            .as_ref()
            .unwrap()
            .installed_length
            .clone()
            .unwrap();
        let z = r + ll.get(0) + lu.get(0) - cfg.mount_z;
        assert!(
            (q[2] - z).abs() < 1e-12,
            "{name}: z = {}, installed {z}",
            q[2]
        );
        assert!(
            q[3].abs() < 1e-12 && q[4].abs() < 1e-12,
            "{name}: not level: roll {:e} pitch {:e}",
            q[3],
            q[4]
        );
        assert_eq!((q[0], q[1], q[5]), (x, y, yaw), "{name}: pose");
        for j in 0..w {
            let h = r + ll.get(j);
            assert!(
                (q[l.height + j] - h).abs() < 1e-12,
                "{name}: h_{j} = {}, installed {h}",
                q[l.height + j]
            );
            assert_eq!(q[l.eta + j], 0.0);
            assert_eq!(q[l.rho + j], 0.0);
            assert_eq!(q[l.spin + j], q[l.motor + j]);
        }
        assert_at_rest(&name, &model, &q);
    }
}

#[test]
fn equilibrium_with_free_lengths_matches_independent_newton() {
    let mut rng = Rng::new(12);
    for n in 2..=8 {
        let cfg = random_robot(&mut rng, n, false, true, Lengths::Free);
        let model = Model::new(&cfg).unwrap();
        let q = equilibrium(
            &model,
            &naxle_core::Terrain::flat(),
            0.3,
            0.2,
            rng.range(-3.0, 3.0),
        )
        .unwrap();
        let u = newton_equilibrium(&cfg);
        let l = model.q_layout;
        let got: Vec<f64> = [q[2], q[3], q[4]]
            .into_iter()
            .chain((0..model.n_wheels).map(|j| q[l.height + j]))
            .collect();
        assert_vec_near(
            &format!("n={n}: equilibrium (z, φ, θ, h)"),
            &got,
            &u,
            0.0,
            1e-10,
        );
        // Not trivially level: the random free lengths tilt the robot.
        assert!(
            q[3].abs() + q[4].abs() > 1e-6,
            "n={n}: the test robot should be tilted"
        );
        assert_at_rest(&format!("free n={n}"), &model, &q);
    }
}

// ------------------------------------------------------------------------------------------
// Energy conservation and the power balance.

fn undamped(mut cfg: RobotConfig) -> RobotConfig {
    cfg.motor.damping = 0.0;
    for st in [cfg.upper.as_mut().unwrap(), cfg.lower.as_mut().unwrap()] {
        st.damping = PerWheel::Scalar(0.0);
    }
    cfg
}

fn conserved_run(name: &str, cfg: RobotConfig, seed: u64, dt: f64, terrain: &Terrain) {
    let model = Model::new(&cfg).unwrap();
    let surface = World::new(
        surface_json(
            serde_json::json!({"model": "linear", "Cx": 0.0, "Cy": 0.0, "rolling_resistance": 0.0}),
        ),
        terrain.clone(),
    );
    let mut rng = Rng::new(seed);
    let (q, v) = random_state(&mut rng, &model);
    let tau = vec![0.0; model.n_wheels];
    let mut y: Vec<f64> = q.iter().chain(&v).copied().collect();
    let mut data = Data::new(&model);
    let mut edata = Data::new(&model);
    let e0 = total_energy(&model, &mut edata, &y, &surface.terrain);
    let t0 = energy(&model, &mut edata, &q, &v, terrain).unwrap().kinetic;
    assert!(t0 > 0.1, "{name}: the initial state should move");
    let steps = (0.5 / dt).round() as usize;
    let mut worst: f64 = 0.0;
    let mut f = dynamics_rhs(&model, &mut data, &tau, &surface, false);
    for _ in 0..steps {
        rk4_step(&mut f, &mut y, dt);
        let e = total_energy(&model, &mut edata, &y, &surface.terrain);
        worst = worst.max((e - e0).abs());
    }
    // The motion was not trivial: the kinetic energy changed a lot.
    let t_end = energy(&model, &mut edata, &y[..model.nq], &y[model.nq..], terrain)
        .unwrap()
        .kinetic;
    assert!(
        (t_end - t0).abs() > 1e-3 * t0,
        "{name}: nothing happened (T {t0} -> {t_end})"
    );
    eprintln!("{name}: max |E - E(0)| / T(0) = {:e}", worst / t0);
    assert!(
        worst / t0 < 1e-6,
        "{name}: energy drift {:e} relative to T(0) = {t0}",
        worst / t0
    );
}

#[test]
fn energy_is_conserved_without_damping_traction_and_torque() {
    let mut paper = undamped(RobotConfig::preset("paper").unwrap());
    // A softer motor joint keeps the fixed step reasonable.
    paper.motor.stiffness = 50.0;
    paper.motor.inertia = 1e-3;
    conserved_run(
        "paper (soft joint)",
        paper.clone(),
        1,
        5e-5,
        &Terrain::flat(),
    );
    let mut rng = Rng::new(2);
    for (n, lengths) in [
        (2, Lengths::Free),
        (3, Lengths::Installed),
        (5, Lengths::Free),
    ] {
        let mut cfg = undamped(random_robot(&mut rng, n, false, true, lengths));
        cfg.motor.stiffness = 50.0;
        cfg.motor.inertia = 1e-3;
        cfg.motor.backlash = 0.0;
        conserved_run(
            &format!("random n={n} {lengths:?}"),
            cfg,
            3 + n as u64,
            5e-5,
            &Terrain::flat(),
        );
    }
    // The paper's own stiff motor joint with a smaller step.
    let cfg = undamped(RobotConfig::preset("paper").unwrap());
    conserved_run("paper (stiff joint)", cfg, 7, 5e-6, &Terrain::flat());
}

/// MODEL.md §13: `E` is conserved on every terrain kind (each alone, and all together), for
/// both traction points.
#[test]
fn energy_is_conserved_on_every_terrain_kind() {
    let kinds = [
        serde_json::json!([{"kind": "plane", "slope": [0.08, -0.05], "height": 0.02}]),
        serde_json::json!([{"kind": "waves", "amplitude": 0.01, "wavelength": 0.6, "direction_deg": 30.0}]),
        serde_json::json!([{"kind": "ridge", "position": 0.0, "width": 3.0, "height": 0.03}]),
        serde_json::json!([{"kind": "bump", "center": [0.1, 0.0], "radius": 2.0, "height": 0.03}]),
    ];
    let mut stiff = RobotConfig::preset("paper_stiff").unwrap();
    stiff.motor.stiffness = 50.0;
    stiff.motor.inertia = 1e-3;
    let stiff = undamped(stiff);
    let mut mount = stiff.clone();
    mount.traction_point = naxle_core::TractionPoint::Mount;
    for (k, t) in kinds.into_iter().enumerate() {
        let terrain = Terrain::from_json_value(t, None).unwrap();
        conserved_run(
            &format!("paper_stiff on terrain kind {k}"),
            stiff.clone(),
            11 + k as u64,
            5e-6,
            &terrain,
        );
    }
    conserved_run(
        "paper_stiff on every kind",
        stiff,
        17,
        5e-6,
        &test_terrain(),
    );
    conserved_run(
        "paper_stiff (mount) on every kind",
        mount,
        18,
        5e-6,
        &test_terrain(),
    );
}

/// MODEL.md §13: the power balance holds on every terrain kind.
#[test]
fn power_balance_holds_on_terrain() {
    let cfg = RobotConfig::preset("paper_stiff").unwrap();
    let tau = [0.3, 0.5, 0.35, 0.6];
    for (sname, surface) in test_worlds(&test_terrain()) {
        power_balance_run(
            &format!("{sname} on terrain"),
            &surface,
            &cfg,
            &tau,
            5e-6,
            0.1,
        );
    }
}

fn power_balance_run(
    sname: &str,
    surface: &World,
    cfg: &RobotConfig,
    tau: &[f64],
    dt: f64,
    duration: f64,
) {
    let model = Model::new(cfg).unwrap();
    let (nq, nv) = (model.nq, model.nv);
    let q = equilibrium(&model, &surface.terrain, 0.0, 0.0, 0.3).unwrap();
    let mut v = vec![0.0; nv];
    v[0] = 0.2; // moving forward a little
    let mut y: Vec<f64> = q.iter().chain(&v).copied().collect();
    y.push(0.0);
    let mut data = Data::new(&model);
    let mut edata = Data::new(&model);
    let e0 = total_energy(&model, &mut edata, &y, &surface.terrain);
    let steps = (duration / dt).round() as usize;
    let mut abs_terms = 0.0; // ∫ (|input| + |traction| + |rolling| + |damping|) dt (rectangle rule)
    let (mut input, mut traction, mut damping) = (0.0, 0.0, 0.0);
    for _ in 0..steps {
        {
            let mut f = dynamics_rhs(&model, &mut data, tau, surface, true);
            rk4_step(&mut f, &mut y, dt);
        }
        let (qq, vv) = (&y[..nq], &y[nq..nq + nv]);
        let p = power(&model, &mut edata, qq, vv, tau, surface).unwrap();
        abs_terms += dt * (p.input.abs() + p.traction.abs() + p.rolling.abs() + p.damping.abs());
        input += dt * p.input;
        traction += dt * p.traction;
        damping += dt * p.damping;

        // The decomposition, with every term recomputed here from its definition.
        let e = energy(&model, &mut edata, qq, vv, &surface.terrain).unwrap();
        let wh = wheel_state(&model, &mut edata, qq, vv, surface).unwrap();
        let vl = model.v_layout;
        let r = model.wheel_radius;
        let mut want_in = 0.0;
        let mut want_tr = 0.0;
        let mut want_roll = 0.0;
        for j in 0..model.n_wheels {
            let spin = vv[vl.spin + j];
            want_in += tau[j] * vv[vl.motor + j];
            want_tr += wh.force_x[j] * (wh.rho_dot[j] - r * spin) + wh.force_y[j] * wh.eta_dot[j];
            want_roll += wh.rolling_moment[j] * spin;
        }
        let sc = p.input.abs() + p.traction.abs() + p.rolling.abs() + p.damping.abs() + 1e-12;
        assert!(
            near(p.input, want_in, 1e-12, 1e-14 * sc),
            "{sname}: input power"
        );
        assert!(
            near(p.traction, want_tr, 1e-12, 1e-14 * sc),
            "{sname}: traction power"
        );
        assert!(
            near(p.rolling, want_roll, 1e-12, 1e-14 * sc),
            "{sname}: rolling power"
        );
        assert!(
            near(p.damping, 2.0 * e.dissipation, 1e-12, 1e-14 * sc),
            "{sname}: damping power"
        );
        assert!(
            near(
                p.total,
                p.input + p.traction + p.rolling - p.damping,
                1e-12,
                1e-14 * sc
            ),
            "{sname}: total"
        );
        // Traction, rolling resistance and dampers only take energy out.
        assert!(
            p.traction <= 1e-12 * sc && p.rolling <= 1e-12 * sc && p.damping >= 0.0,
            "{sname}: {p:?}"
        );
    }
    let e1 = total_energy(&model, &mut edata, &y, &surface.terrain);
    let integral = y[nq + nv];
    assert!(
        input > 0.0 && traction < 0.0 && damping > 0.0,
        "{sname}: all terms should act ({input}, {traction}, {damping})"
    );
    assert!(
        (e1 - e0).abs() > 1e-3 * abs_terms,
        "{sname}: energy should change"
    );
    eprintln!(
        "{sname}: |E(t) - E(0) - ∫P dt| / ∫|terms| dt = {:e}",
        ((e1 - e0) - integral).abs() / abs_terms
    );
    assert!(
        ((e1 - e0) - integral).abs() <= 1e-6 * abs_terms,
        "{sname}: E(t) - E(0) = {:e}, ∫ P dt = {integral:e}, diff {:e}, ∫|terms| = {abs_terms:e}",
        e1 - e0,
        (e1 - e0) - integral
    );
}

#[test]
fn power_balance_holds_along_driven_runs() {
    let cfg = RobotConfig::preset("paper").unwrap();
    let tau = [0.6, 1.2, 0.8, 1.5];
    for (sname, surface) in test_worlds(&Terrain::flat()) {
        power_balance_run(sname, &surface, &cfg, &tau, 1e-5, 0.3);
    }
    // A random six-axle robot with per-wheel lists and backlash.
    let mut rng = Rng::new(21);
    let mut cfg = random_robot(&mut rng, 6, false, true, Lengths::Free);
    cfg.motor.backlash = 0.01;
    let tau: Vec<f64> = (0..12).map(|_| rng.range(0.2, 1.5)).collect();
    let surface = World::from(Surface::preset("loose_gravel").unwrap());
    power_balance_run("six axles on loose_gravel", &surface, &cfg, &tau, 1e-5, 0.3);
}

// ------------------------------------------------------------------------------------------
// Symmetry.

#[test]
fn equal_torques_keep_a_level_robot_straight() {
    let model = Model::preset("paper").unwrap();
    let (nq, nv) = (model.nq, model.nv);
    let l = model.q_layout;
    let tau = [1.0; 4];
    for sname in ["loose_gravel", "ice"] {
        let surface = World::from(Surface::preset(sname).unwrap());
        let q = equilibrium(&model, &naxle_core::Terrain::flat(), 0.0, 0.0, 0.0).unwrap();
        let mut y: Vec<f64> = q
            .iter()
            .copied()
            .chain(std::iter::repeat_n(0.0, nv))
            .collect();
        let mut data = Data::new(&model);
        let mut wdata = Data::new(&model);
        let dt = 2e-5;
        for step in 0..25_000 {
            {
                let mut f = dynamics_rhs(&model, &mut data, &tau, &surface, false);
                rk4_step(&mut f, &mut y, dt);
            }
            if step % 100 == 99 {
                let what = format!("{sname} t = {:.3}", (step + 1) as f64 * dt);
                assert!(y[1].abs() < 1e-9, "{what}: y = {:e}", y[1]);
                assert!(y[3].abs() < 1e-9, "{what}: roll = {:e}", y[3]);
                assert!(y[5].abs() < 1e-9, "{what}: yaw = {:e}", y[5]);
                for j in 0..4 {
                    assert!(
                        y[l.eta + j].abs() < 1e-9,
                        "{what}: eta_{j} = {:e}",
                        y[l.eta + j]
                    );
                }
                // Mirror symmetry: the right wheel j and the left wheel j + 1 of an axle agree.
                let wh = wheel_state(&model, &mut wdata, &y[..nq], &y[nq..], &surface).unwrap();
                for j in [0, 2] {
                    assert!(
                        near(y[l.spin + j], y[l.spin + j + 1], 1e-9, 1e-12),
                        "{what}: spin {j} vs {}",
                        j + 1
                    );
                    assert!(
                        near(y[l.height + j], y[l.height + j + 1], 1e-9, 1e-12),
                        "{what}: h {j} vs {}",
                        j + 1
                    );
                    assert!(
                        near(wh.normal_load[j], wh.normal_load[j + 1], 1e-9, 1e-9),
                        "{what}: load {j} vs {}",
                        j + 1
                    );
                }
            }
        }
        assert!(
            y[0] > 1e-3,
            "{sname}: the robot should drive forward, x = {}",
            y[0]
        );
        assert!(y[nq] > 1e-2, "{sname}: forward speed {}", y[nq]);
    }
}

/// A robot whose springs cannot hold it level (the centre of mass far ahead of both axles, soft
/// free-length springs) has no upright rest state: building it is an error, not a tipped robot.
#[test]
fn a_robot_that_cannot_stand_is_rejected() {
    use naxle_core::config::PerWheel;
    let mut c = naxle_core::RobotConfig::preset("paper").unwrap();
    c.axles = vec![-0.05, -0.4];
    for stage in [&mut c.upper, &mut c.lower] {
        let s = stage.as_mut().unwrap();
        s.installed_length = None;
        s.free_length = Some(PerWheel::Scalar(0.05));
        s.stiffness = PerWheel::Scalar(20.0);
    }
    let err = naxle_core::Model::new(&c).unwrap_err().to_string();
    assert!(err.contains("static equilibrium"), "{err}");
}
