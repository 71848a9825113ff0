//! Shared helpers of the property tests: a seeded RNG, random robots, random states, the test
//! surfaces, tolerance checks and a tiny fixed-step RK4 (independent of `naxle_core::integrate`).
#![allow(dead_code, missing_docs)]

use naxle_core::config::{
    BodyConfig, MotorConfig, ParticleConfig, PerWheel, StageConfig, TractionPoint, WheelConfig,
};
use naxle_core::{
    equilibrium, Model, RobotConfig, Surface, SurfaceConfig, SurfacePatches, SuspensionKind,
    Terrain, World,
};

/// xorshift64* generator: deterministic and good enough for test inputs.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Rng {
        Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ 0xD1B5_4A32_D192_ED03 | 1)
    }

    pub fn next_u64(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.0 = x;
        x.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in [a, b).
    pub fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.uniform()
    }

    /// Uniform integer in [a, b].
    pub fn int(&mut self, a: usize, b: usize) -> usize {
        a + (self.next_u64() % (b - a + 1) as u64) as usize
    }

    pub fn coin(&mut self) -> bool {
        self.next_u64() >> 63 == 1
    }
}

/// How the spring lengths of a random robot are given.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Lengths {
    Installed,
    Free,
}

fn list_or_scalar(rng: &mut Rng, w: usize, lo: f64, hi: f64) -> PerWheel {
    if rng.coin() {
        PerWheel::List((0..w).map(|_| rng.range(lo, hi)).collect())
    } else {
        PerWheel::Scalar(rng.range(lo, hi))
    }
}

fn values(p: &PerWheel, w: usize) -> Vec<f64> {
    (0..w).map(|j| p.get(j)).collect()
}

/// The static upper spring forces `F_u,j = a + b_x x_i` of a level robot: `Σ F = weight`,
/// `Σ F x_i = 0` (MODEL.md §9; the wheels sit at `±b`, so the roll moment vanishes by itself).
pub fn level_upper_forces(axles: &[f64], weight: f64) -> Vec<f64> {
    // Normal equations of the two unknowns (a, b_x) over the W wheels.
    let s0 = 2.0 * axles.len() as f64;
    let s1: f64 = axles.iter().map(|x| 2.0 * x).sum();
    let s2: f64 = axles.iter().map(|x| 2.0 * x * x).sum();
    let det = s0 * s2 - s1 * s1;
    let (a, bx) = (weight * s2 / det, -weight * s1 / det);
    (0..2 * axles.len())
        .map(|j| a + bx * axles[j / 2])
        .collect()
}

/// A random robot with `n` axles. `springs = false` only for a rigid robot (then `particle`,
/// `upper`, `lower` are omitted and a single axle is allowed). Axles are distinct and shuffled.
pub fn random_robot(
    rng: &mut Rng,
    n: usize,
    rigid: bool,
    springs: bool,
    lengths: Lengths,
) -> RobotConfig {
    assert!(springs || rigid, "a two_stage robot needs springs");
    assert!(
        n >= 2 || !springs,
        "a robot with springs needs two distinct axles"
    );
    let w = 2 * n;
    let spacing = rng.range(0.15, 0.35);
    let offset = rng.range(-0.1, 0.1);
    let mut axles: Vec<f64> = (0..n)
        .map(|i| offset + spacing * ((n as f64 - 1.0) / 2.0 - i as f64) + rng.range(-0.03, 0.03))
        .collect();
    for i in (1..n).rev() {
        let k = rng.int(0, i);
        axles.swap(i, k);
    }
    let body_mass = rng.range(5.0, 20.0);
    let gravity = 9.81;
    let particle_mass = list_or_scalar(rng, w, 0.02, 0.1);
    let (particle, upper, lower) = if springs {
        // Stiffness sized so that the static deflection is about 0.1 m.
        let f_avg = body_mass * gravity / w as f64;
        let k_nominal = f_avg / 0.1;
        let ku = list_or_scalar(rng, w, 0.7 * k_nominal, 1.4 * k_nominal);
        let kl = list_or_scalar(rng, w, 0.7 * k_nominal, 1.4 * k_nominal);
        let cu = list_or_scalar(rng, w, 0.0, 80.0);
        let cl = list_or_scalar(rng, w, 0.0, 80.0);
        let (lu, ll, installed) = match lengths {
            Lengths::Installed => {
                // Per-wheel installed lengths must keep the robot level: l_u + l_l the same
                // for every wheel.
                let total = rng.range(0.05, 0.08);
                if rng.coin() {
                    let l: Vec<f64> = (0..w).map(|_| rng.range(0.02, 0.04)).collect();
                    let u: Vec<f64> = l.iter().map(|x| total - x).collect();
                    (PerWheel::List(u), PerWheel::List(l), true)
                } else {
                    let l = rng.range(0.02, 0.04);
                    (PerWheel::Scalar(total - l), PerWheel::Scalar(l), true)
                }
            }
            Lengths::Free => {
                // Near the installed design (static loads of MODEL.md §9), perturbed by a few
                // millimetres so that the robot rests slightly tilted.
                let (kuv, klv, mlv) = (values(&ku, w), values(&kl, w), values(&particle_mass, w));
                let f_u = level_upper_forces(&axles, body_mass * gravity);
                let (iu, il) = (rng.range(0.02, 0.05), rng.range(0.02, 0.05));
                let u: Vec<f64> = (0..w)
                    .map(|j| iu + f_u[j] / kuv[j] + rng.range(-0.004, 0.004))
                    .collect();
                let l: Vec<f64> = (0..w)
                    .map(|j| il + (f_u[j] + mlv[j] * gravity) / klv[j] + rng.range(-0.004, 0.004))
                    .collect();
                (PerWheel::List(u), PerWheel::List(l), false)
            }
        };
        let stage = |k: PerWheel, c: PerWheel, len: PerWheel| StageConfig {
            stiffness: k,
            damping: c,
            installed_length: if installed { Some(len.clone()) } else { None },
            free_length: if installed { None } else { Some(len) },
        };
        (
            Some(ParticleConfig {
                mass: particle_mass,
            }),
            Some(stage(ku, cu, lu)),
            Some(stage(kl, cl, ll)),
        )
    } else {
        (None, None, None)
    };
    RobotConfig {
        axles,
        half_width: rng.range(0.1, 0.2),
        wheel_radius: rng.range(0.03, 0.06),
        mount_z: rng.range(-0.05, 0.05),
        gravity,
        suspension: if rigid {
            SuspensionKind::Rigid
        } else {
            SuspensionKind::TwoStage
        },
        body: BodyConfig {
            mass: body_mass,
            inertia: [
                rng.range(0.05, 0.2),
                rng.range(0.2, 0.8),
                rng.range(0.25, 1.0),
            ],
        },
        wheel: WheelConfig {
            mass: rng.range(0.3, 0.8),
            inertia_spin: rng.range(2e-4, 8e-4),
            inertia_yaw: if rng.coin() {
                0.0
            } else {
                rng.range(1e-4, 4e-4)
            },
        },
        motor: MotorConfig {
            inertia: rng.range(5e-5, 2e-4),
            stiffness: rng.range(500.0, 1500.0),
            damping: if rng.coin() {
                0.0
            } else {
                rng.range(0.0, 0.01)
            },
            backlash: if rng.coin() {
                0.0
            } else {
                rng.range(0.005, 0.03)
            },
            limits: None,
            dc: None,
        },
        particle,
        upper,
        lower,
        traction_point: if rng.coin() {
            TractionPoint::Contact
        } else {
            TractionPoint::Mount
        },
    }
}

/// A random state near equilibrium: Euler angles up to 0.3 rad, random yaw, wheel and motor
/// angles (the motor joint error kept 1e-3 away from the dead-zone kinks), random velocities.
pub fn random_state(rng: &mut Rng, model: &Model) -> (Vec<f64>, Vec<f64>) {
    let w = model.n_wheels;
    let ql = model.q_layout;
    let mut q = equilibrium(
        model,
        &naxle_core::Terrain::flat(),
        rng.range(-5.0, 5.0),
        rng.range(-5.0, 5.0),
        rng.range(-3.2, 3.2),
    )
    .unwrap();
    q[2] += rng.range(-0.01, 0.01);
    q[3] += rng.range(-0.3, 0.3);
    q[4] += rng.range(-0.3, 0.3);
    let half = 0.5 * model.backlash;
    for j in 0..w {
        q[ql.eta + j] = rng.range(-1.0, 1.0);
        q[ql.rho + j] = rng.range(-10.0, 10.0);
        q[ql.spin + j] = rng.range(-10.0, 10.0);
        let mut e = rng.range(-0.05, 0.05);
        while (e.abs() - half).abs() < 1e-3 {
            e = rng.range(-0.05, 0.05);
        }
        q[ql.motor + j] = q[ql.spin + j] - e;
        q[ql.height + j] += rng.range(-0.005, 0.005);
    }
    let vl = model.v_layout;
    let mut v = vec![0.0; model.nv];
    if model.rigid {
        v[0] = rng.range(-1.0, 1.0);
        v[1] = rng.range(-1.0, 1.0);
        v[2] = rng.range(-1.0, 1.0);
    } else {
        for k in 0..6 {
            v[k] = rng.range(-1.0, 1.0) * if k == 2 { 0.2 } else { 1.0 };
        }
    }
    for j in 0..w {
        v[vl.spin + j] = rng.range(-20.0, 20.0);
        v[vl.motor + j] = v[vl.spin + j] + rng.range(-1.0, 1.0);
        if let Some(off) = vl.height {
            v[off + j] = rng.range(-0.2, 0.2);
        }
    }
    (q, v)
}

/// Random torques in [-2, 2] N·m.
pub fn random_tau(rng: &mut Rng, model: &Model) -> Vec<f64> {
    (0..model.n_wheels).map(|_| rng.range(-2.0, 2.0)).collect()
}

pub fn surface_json(value: serde_json::Value) -> Surface {
    Surface::new(&SurfaceConfig::from_json_value(value).unwrap()).unwrap()
}

/// One surface of every traction model: table without and with reference load, Magic Formula,
/// Dugoff, linear.
/// A terrain of every kind (plane, waves, ridge, bump, grid) around the origin, for the identity
/// and energy tests; the random states lie within `±5 m`.
pub fn test_terrain() -> Terrain {
    let heights: Vec<Vec<f64>> = (0..12)
        .map(|k| {
            (0..12)
                .map(|i| 0.01 * ((i as f64 * 0.9).sin() + (k as f64 * 0.7).cos()))
                .collect()
        })
        .collect();
    Terrain::from_json_value(
        serde_json::json!([
            {"kind": "plane", "slope": [0.04, -0.03], "height": 0.01},
            {"kind": "waves", "amplitude": 0.008, "wavelength": 0.7, "direction_deg": 20.0, "phase": 0.3},
            {"kind": "ridge", "position": 0.3, "width": 0.8, "height": 0.02, "direction_deg": 5.0},
            {"kind": "bump", "center": [0.2, -0.1], "radius": 1.5, "height": 0.015},
            {"kind": "grid", "origin": [-5.5, -5.5], "spacing": [1.0, 1.0], "heights": heights}
        ]),
        None,
    )
    .unwrap()
}

/// The terrain a state of `model` is tested on: flat for a rigid robot (it needs flat ground),
/// else flat or [`test_terrain`] by the parity of `k`.
pub fn terrain_for(model: &Model, k: usize) -> Terrain {
    if model.rigid || k % 2 == 0 {
        Terrain::flat()
    } else {
        test_terrain()
    }
}

/// [`test_surfaces`] as worlds over `terrain`, and a world of surface patches of every region
/// kind over loose gravel ([`test_patches`]).
pub fn test_worlds(terrain: &Terrain) -> Vec<(&'static str, World)> {
    let mut worlds: Vec<_> = test_surfaces()
        .into_iter()
        .map(|(n, s)| (n, World::new(s, terrain.clone())))
        .collect();
    let base = Surface::preset("loose_gravel").unwrap();
    let patches = SurfacePatches::from_json_value(&test_patches(), &base, "patches").unwrap();
    worlds.push((
        "patches",
        World::new(base, terrain.clone()).with_patches(patches),
    ));
    worlds
}

/// Surface patches of every region kind (each traction model among them) over `±5 m`, with wide
/// blends, so that the random states put wheels on blended, overlapping patches.
pub fn test_patches() -> serde_json::Value {
    let index: Vec<Vec<i64>> = (0..10)
        .map(|k| (0..10).map(|i| ((i * 7 + k * 3) % 4) as i64 - 1).collect())
        .collect();
    serde_json::json!([
        {"surface": "dry_asphalt", "region": {"kind": "half_plane", "point": [0.0, 0.5],
            "normal": [0.3, 1.0]}, "blend": 1.0},
        {"region": {"kind": "grid", "origin": [-5.0, -5.0], "spacing": [1.0, 0.8],
            "surfaces": ["ice", {"model": "dugoff", "mu": 0.8, "Cx": 300.0, "Cy": 250.0},
                {"model": "linear", "Cx": 200.0, "Cy": 150.0, "v_eps": 0.2}],
            "index": index}, "blend": 0.6},
        {"surface": {"preset": "loose_gravel", "lat_peak": 9.0, "reference_load": 25.0},
            "region": {"kind": "rectangle", "corners": [-1.0, -2.0, 1.5, 0.5], "angle_deg": 30.0},
            "blend": 0.8},
        {"surface": "wet_asphalt", "region": {"kind": "circle", "center": [1.0, 1.0],
            "radius": 1.2}, "blend": 0.5},
        {"surface": "ice", "region": {"kind": "polygon",
            "points": [[-3.0, 0.0], [-1.0, 0.2], [-1.5, 2.0], [-2.2, 1.0], [-3.5, 2.5]]},
            "blend": 0.4}
    ])
}

pub fn test_surfaces() -> Vec<(&'static str, Surface)> {
    vec![
        ("loose_gravel", Surface::preset("loose_gravel").unwrap()),
        (
            "table_ref_load",
            surface_json(serde_json::json!({
                "model": "table", "lon_peak": 56.0, "lon_peak_slip": 0.3, "lat_peak": 20.0,
                "lat_peak_angle_deg": 8.0, "reference_load": 30.0, "rolling_resistance": 0.05, "v_eps": 0.2
            })),
        ),
        ("dry_asphalt", Surface::preset("dry_asphalt").unwrap()),
        (
            "dugoff",
            surface_json(serde_json::json!({
                "model": "dugoff", "mu": 0.8, "Cx": 300.0, "Cy": 250.0, "rolling_resistance": 0.02
            })),
        ),
        (
            "linear",
            surface_json(
                serde_json::json!({"model": "linear", "Cx": 200.0, "Cy": 150.0, "rolling_resistance": 0.01}),
            ),
        ),
    ]
}

/// The random robots of the identity tests: rigid n = 1…8 (with and without springs, free or
/// installed lengths) and two-stage n = 2…8.
pub fn random_models(seed: u64) -> Vec<(String, RobotConfig, Model)> {
    let mut rng = Rng::new(seed);
    let mut out = Vec::new();
    for n in 1..=8 {
        for rep in 0..2 {
            let lengths = if rep == 0 {
                Lengths::Free
            } else {
                Lengths::Installed
            };
            // Rigid robot: a single axle only works without springs.
            let springs = n >= 2 && rng.coin();
            let cfg = random_robot(&mut rng, n, true, springs, lengths);
            let model = Model::new(&cfg).unwrap_or_else(|e| panic!("rigid n={n}: {e}"));
            out.push((
                format!("rigid n={n} springs={springs} {lengths:?}"),
                cfg,
                model,
            ));
            if n >= 2 {
                let cfg = random_robot(&mut rng, n, false, true, lengths);
                let model = Model::new(&cfg).unwrap_or_else(|e| panic!("two_stage n={n}: {e}"));
                out.push((format!("two_stage n={n} {lengths:?}"), cfg, model));
            }
        }
    }
    for name in ["paper", "paper_rigid", "six_wheel"] {
        let cfg = RobotConfig::preset(name).unwrap();
        out.push((name.to_string(), cfg.clone(), Model::new(&cfg).unwrap()));
    }
    out
}

/// `|a - b| <= rel * max(|a|, |b|) + abs`.
pub fn near(a: f64, b: f64, rel: f64, abs: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs()) + abs
}

pub fn max_abs(x: &[f64]) -> f64 {
    x.iter().fold(0.0, |m, v| m.max(v.abs()))
}

/// Asserts `got ≈ want` entry by entry with `rel * max(|got_i|, |want_i|) + abs`.
pub fn assert_vec_near(what: &str, got: &[f64], want: &[f64], rel: f64, abs: f64) {
    assert_eq!(got.len(), want.len(), "{what}: length");
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert!(
            near(*g, *w, rel, abs),
            "{what}[{i}]: got {g:e}, want {w:e} (diff {:e})",
            g - w
        );
    }
}

/// One classical RK4 step of `y' = f(y)` (autonomous) in place.
pub fn rk4_step(f: &mut dyn FnMut(&[f64], &mut [f64]), y: &mut [f64], h: f64) {
    let n = y.len();
    let (mut k1, mut k2, mut k3, mut k4) = (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let mut tmp = vec![0.0; n];
    f(y, &mut k1);
    for i in 0..n {
        tmp[i] = y[i] + 0.5 * h * k1[i];
    }
    f(&tmp, &mut k2);
    for i in 0..n {
        tmp[i] = y[i] + 0.5 * h * k2[i];
    }
    f(&tmp, &mut k3);
    for i in 0..n {
        tmp[i] = y[i] + h * k3[i];
    }
    f(&tmp, &mut k4);
    for i in 0..n {
        y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
}

/// The field an error names: an invalid parameter's name, or the field path a parse error starts
/// with (`terrain[0].slope`: …), else the source name. Panics on other errors.
pub fn invalid_name(e: &naxle_core::NaxleError) -> String {
    use naxle_core::NaxleError;
    match e {
        NaxleError::InvalidParameter { name, .. } => name.clone(),
        NaxleError::Parse {
            source_name,
            message,
        } => message
            .strip_prefix('`')
            .and_then(|m| m.split_once("`: "))
            .map_or_else(|| source_name.clone(), |(path, _)| path.to_owned()),
        other => panic!("expected an invalid parameter, got {other:?}"),
    }
}
