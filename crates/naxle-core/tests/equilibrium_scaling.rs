//! The static equilibrium is O(n) in the number of wheels (issue 13): a 10 000-axle robot is
//! built (the flat rest geometry, `Model::new`) and put at rest on a terrain in a few seconds,
//! without allocating anything of size O(W²).

use std::time::Instant;

use naxle_core::config::PerWheel;
use naxle_core::{
    equilibrium, forward_dynamics, potential_energy, Data, Model, RobotConfig, Surface, Terrain,
    TerrainConfig, World,
};

/// The paper's robot stretched to `n` axles 0.1 m apart, with the paper's load per axle (5 kg of
/// body per axle) and free spring lengths that differ from wheel to wheel by a few millimetres,
/// so that the robot rests slightly tilted and Newton's method has to iterate.
fn long_robot(n: usize) -> RobotConfig {
    let mut c = RobotConfig::preset("paper").unwrap();
    let w = 2 * n;
    let spacing = 0.1;
    let length = spacing * (n - 1) as f64;
    c.axles = (0..n).map(|i| 0.5 * length - spacing * i as f64).collect();
    let mass = 5.0 * n as f64;
    let b = c.half_width;
    c.body.mass = mass;
    c.body.inertia = [
        mass * b * b / 3.0,
        mass * length * length / 12.0,
        mass * (length * length / 12.0 + b * b / 3.0),
    ];
    let g = c.gravity;
    // Static forces of the paper's robot: every upper spring carries a quarter of 10 kg.
    let f_u = 10.0 * g / 4.0;
    let f_l = f_u + 0.04 * g;
    let wobble = |j: usize, k: f64| 0.003 * ((j as f64) * k).sin();
    for (stage, force, k) in [(&mut c.upper, f_u, 0.37), (&mut c.lower, f_l, 0.91)] {
        let s = stage.as_mut().unwrap();
        let stiffness = s.stiffness.get(0);
        let installed = s.installed_length.as_ref().unwrap().get(0);
        s.installed_length = None;
        s.free_length = Some(PerWheel::List(
            (0..w)
                .map(|j| installed + force / stiffness + wobble(j, k))
                .collect(),
        ));
    }
    c
}

fn waves() -> Terrain {
    Terrain::new(
        &[TerrainConfig::Waves {
            amplitude: 0.008,
            wavelength: 0.7,
            direction_deg: 20.0,
            phase: 0.3,
        }],
        None,
    )
    .unwrap()
}

/// `|∂U/∂q_k|` by central differences of the public potential energy, for `k` = z, roll, pitch.
fn body_gradient(model: &Model, q: &[f64], terrain: &Terrain) -> [f64; 3] {
    let mut out = [0.0; 3];
    let mut x = q.to_vec();
    for (i, k) in [2, 3, 4].into_iter().enumerate() {
        let e = 1e-6;
        x[k] = q[k] + e;
        let up = potential_energy(model, &x, terrain);
        x[k] = q[k] - e;
        let dn = potential_energy(model, &x, terrain);
        x[k] = q[k];
        out[i] = (up - dn) / (2.0 * e);
    }
    out
}

/// The largest `|v'|` of the particles at zero velocity and torque: `m_L h'' = −∂U/∂h_j` (the
/// particles' rows of the mass matrix are diagonal), so this is the residual of the heights.
fn particle_accelerations(model: &Model, q: &[f64], terrain: &Terrain) -> f64 {
    let world = World::new(Surface::preset("dry_asphalt").unwrap(), terrain.clone());
    let mut data = Data::new(model);
    let v = vec![0.0; model.nv];
    let tau = vec![0.0; model.n_wheels];
    let vdot = forward_dynamics(model, &mut data, q, &v, &tau, &world).unwrap();
    let off = model.v_layout.height.unwrap();
    vdot[off..off + model.n_wheels]
        .iter()
        .fold(0.0, |m, a| m.max(a.abs()))
}

/// Builds the robot and solves both equilibria; returns the seconds of `Model::new` and of
/// `equilibrium` on the waves.
fn solve(n: usize) -> (Model, Vec<f64>, Vec<f64>, f64, f64) {
    let cfg = long_robot(n);
    let t0 = Instant::now();
    let model = Model::new(&cfg).unwrap();
    let t_flat = t0.elapsed().as_secs_f64();
    let flat = equilibrium(&model, &Terrain::flat(), 0.3, -0.2, 0.1).unwrap();
    let terrain = waves();
    let t0 = Instant::now();
    let q = equilibrium(&model, &terrain, 0.3, -0.2, 0.1).unwrap();
    let t_terrain = t0.elapsed().as_secs_f64();
    (model, flat, q, t_flat, t_terrain)
}

#[test]
fn a_ten_thousand_axle_robot_stands_on_flat_ground_and_on_waves() {
    let n = 10_000;
    let (model, flat, q, t_flat, t_terrain) = solve(n);
    eprintln!("{n} axles: Model::new {t_flat:.3} s, equilibrium on waves {t_terrain:.3} s");
    assert_eq!(model.n_wheels, 2 * n);
    let weight = model.body_mass * model.gravity;
    // Flat ground: the whole robot is at rest (v' = 0 on every coordinate).
    let world = World::flat(Surface::preset("dry_asphalt").unwrap());
    let mut data = Data::new(&model);
    let vdot = forward_dynamics(
        &model,
        &mut data,
        &flat,
        &vec![0.0; model.nv],
        &vec![0.0; model.n_wheels],
        &world,
    )
    .unwrap();
    let worst = vdot.iter().fold(0.0_f64, |m, a| m.max(a.abs()));
    assert!(worst < 1e-9 * model.gravity, "flat: |v'| = {worst:e}");
    // The free lengths differ from wheel to wheel: the rest state is not the level start.
    assert!(flat[3].abs() > 1e-9 || flat[4].abs() > 1e-9);
    // Waves: the suspension is at rest (x, y, yaw are not solved for).
    let terrain = waves();
    let a = particle_accelerations(&model, &q, &terrain);
    assert!(a < 1e-9 * model.gravity, "waves: particle |h''| = {a:e}");
    let gb = body_gradient(&model, &q, &terrain);
    eprintln!("flat |v'| {worst:e}, waves |h''| {a:e}, dU/d(z, roll, pitch) {gb:?}, weight {weight:e}, tilt {:?}", &flat[3..5]);
    for (k, gk) in gb.iter().enumerate() {
        // Central differences of U (≈ 10⁶ J here) with a 1e-6 step resolve about 1e-6 N.
        assert!(gk.abs() < 1e-8 * weight, "waves: ∂U/∂q[{}] = {gk:e}", k + 2);
    }
    // The wheels follow the waves.
    let l = model.q_layout.height;
    let spread = q[l..]
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), h| {
            (lo.min(*h), hi.max(*h))
        });
    assert!(spread.1 - spread.0 > 0.01, "heights {spread:?}");
}

/// Wall times for the sizes in `NAXLE_EQ_AXLES` (comma-separated, default 1000,10000), printed;
/// run with `--ignored --nocapture`. No timing is asserted.
#[test]
#[ignore]
fn equilibrium_timing() {
    let sizes = std::env::var("NAXLE_EQ_AXLES").unwrap_or_else(|_| "1000,10000".into());
    for n in sizes
        .split(',')
        .filter_map(|s| s.trim().parse::<usize>().ok())
    {
        let (_, _, _, t_flat, t_terrain) = solve(n);
        eprintln!("{n} axles: Model::new {t_flat:.3} s, equilibrium on waves {t_terrain:.3} s");
    }
}
