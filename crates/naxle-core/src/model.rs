//! The validated, immutable robot model (MODEL.md §1–3, §9).

use nalgebra::Vector3;

use crate::config::{PerWheel, RobotConfig, StageConfig, SuspensionKind, TractionPoint};
use crate::dual::{Dual, Real};
use crate::error::{invalid, NaxleError, Result};

/// Offsets of the coordinate groups inside `q` (size `nq = 6 + 10n`, MODEL.md §2).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct QLayout {
    /// First lateral travel `η_0`.
    pub eta: usize,
    /// First longitudinal travel `ρ_0`.
    pub rho: usize,
    /// First wheel spin angle `θw_0`.
    pub spin: usize,
    /// First motor angle `θm_0`.
    pub motor: usize,
    /// First particle height `h_0`.
    pub height: usize,
}

/// Offsets of the groups inside `v` (`nv = 6 + 6n`, or `3 + 4n` for the rigid variant).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct VLayout {
    /// Number of body velocities in `v` (6, or 3 for the rigid variant: `x', y', ψ'`).
    pub body: usize,
    /// First wheel spin rate.
    pub spin: usize,
    /// First motor rate.
    pub motor: usize,
    /// First particle rate (`None` for the rigid variant).
    pub height: Option<usize>,
}

/// Per-wheel suspension parameters after validation (free lengths resolved).
#[derive(Clone, Debug, PartialEq)]
pub struct WheelParams {
    /// Body-frame suspension mount `a_j = (x_i, y_j, m_z)` [m].
    pub mount: Vector3<f64>,
    /// Body-frame contact point `c_j = (x_i, y_j, m_z − d_j)` where the traction acts (MODEL.md
    /// v2 §3); equal to `mount` with `traction_point = "mount"`.
    pub contact: Vector3<f64>,
    /// Contact depth `d_j = r + l̄_l + l̄_u` below the mount [m] (0 with `traction_point = "mount"`).
    pub contact_depth: f64,
    /// Particle mass `m_L` [kg] (0 for a rigid robot without particles).
    pub particle_mass: f64,
    /// Upper stiffness `K_u`.
    pub upper_stiffness: f64,
    /// Upper damping `C_u`.
    pub upper_damping: f64,
    /// Upper free length `L_u`.
    pub upper_free_length: f64,
    /// Lower stiffness `K_l`.
    pub lower_stiffness: f64,
    /// Lower damping `C_l`.
    pub lower_damping: f64,
    /// Lower free length `L_l`.
    pub lower_free_length: f64,
    /// Static upper spring force `F_u,j` of the level robot (MODEL.md §9) [N].
    pub static_upper_force: f64,
}

/// The validated torque–speed envelope of the motors (`motor.limits`), per wheel; see
/// [`Model::delivered_torques`] and `docs/model.md` ("Motor limits"). An extension beyond
/// MODEL.md, which treats the motors as ideal torque sources.
#[derive(Clone, Debug, PartialEq)]
pub struct MotorLimits {
    /// Stall torque `τ_s` [N·m] (> 0), `W` entries.
    pub stall_torque: Vec<f64>,
    /// No-load speed `ω_0` [rad/s] (> 0), `W` entries.
    pub no_load_speed: Vec<f64>,
    /// Power limit `P` [W], `W` entries (`+∞` where none is given).
    pub power_limit: Vec<f64>,
}

impl MotorLimits {
    /// The delivered torque of wheel `j` for the commanded `tau` at rotor rate `omega`:
    /// `clamp(clamp(τ, −c, c), −τ_s (1 + ω/ω_0), τ_s (1 − ω/ω_0))` with `c = min(τ_s, P/|ω|)`.
    /// Continuous in `(τ, ω)`, piecewise linear in `τ`.
    #[inline]
    pub fn delivered(&self, j: usize, tau: f64, omega: f64) -> f64 {
        self.delivered_generic(j, tau, omega)
    }

    /// [`MotorLimits::delivered`] over any scalar (its derivatives with dual numbers).
    #[inline(always)]
    fn delivered_generic<T: Real>(&self, j: usize, tau: T, omega: T) -> T {
        let stall = T::cst(self.stall_torque[j]);
        let ratio = omega / self.no_load_speed[j];
        let p = self.power_limit[j];
        // Current (stall) and power limit: |τ| ≤ min(τ_s, P/|ω|) (P/0 = ∞).
        let c = if p.is_finite() {
            stall.min(T::cst(p) / omega.abs())
        } else {
            stall
        };
        let t = tau.clamp_by(-c, c);
        // Voltage band of the DC motor line (width 2 τ_s > 0, so the clamp is well defined).
        t.clamp_by(-stall * (T::one() + ratio), stall * (T::one() - ratio))
    }
}

/// The validated voltage-driven DC motors (`motor.dc`), per wheel; see
/// [`Model::delivered_torques`] and `docs/model.md` ("Motor limits"). With it the input of every
/// wheel is its armature voltage; `θm` is the gearbox output side and `J_r` the inertia reflected
/// to it. An extension beyond MODEL.md.
#[derive(Clone, Debug, PartialEq)]
pub struct DcMotor {
    /// Torque constant `k_t` [N·m/A] (> 0), `W` entries.
    pub torque_constant: Vec<f64>,
    /// Back-EMF constant `k_e` [V·s/rad] (> 0), `W` entries.
    pub back_emf_constant: Vec<f64>,
    /// Winding resistance `R` [Ω] (> 0), `W` entries.
    pub resistance: Vec<f64>,
    /// Gear ratio `G` (> 0; 1 where none is given), `W` entries.
    pub gear_ratio: Vec<f64>,
    /// Current limit `i_max` [A], `W` entries (`+∞` where none is given).
    pub current_limit: Vec<f64>,
    /// Supply voltage `V_s` [V], `W` entries (`+∞` where none is given).
    pub supply_voltage: Vec<f64>,
}

impl DcMotor {
    /// The armature current [A] of wheel `j` for the voltage `u` [V] at the rate `omega` of the
    /// gearbox output (`θm'`): `clamp((clamp(u, −V_s, V_s) − k_e G ω) / R, −i_max, i_max)`.
    #[inline]
    pub fn current(&self, j: usize, u: f64, omega: f64) -> f64 {
        self.current_generic(j, u, omega)
    }

    /// [`DcMotor::current`] over any scalar (its derivatives with dual numbers).
    #[inline(always)]
    fn current_generic<T: Real>(&self, j: usize, u: T, omega: T) -> T {
        let vs = self.supply_voltage[j];
        let u = u.clamp(-vs, vs);
        let i = (u - T::cst(self.back_emf_constant[j] * self.gear_ratio[j]) * omega)
            / self.resistance[j];
        let c = self.current_limit[j];
        i.clamp(-c, c)
    }

    /// The delivered torque [N·m] on the `θm` side of wheel `j` for the voltage `u` [V] at the
    /// rate `omega` (`θm'`): `G k_t i` with [`DcMotor::current`]. Continuous, piecewise linear,
    /// odd in `(u, ω)`; stall torque `G k_t u / R`, no-load rate `u / (k_e G)`.
    #[inline]
    pub fn delivered(&self, j: usize, u: f64, omega: f64) -> f64 {
        self.delivered_generic(j, u, omega)
    }

    /// [`DcMotor::delivered`] over any scalar.
    #[inline(always)]
    fn delivered_generic<T: Real>(&self, j: usize, u: T, omega: T) -> T {
        T::cst(self.gear_ratio[j] * self.torque_constant[j]) * self.current_generic(j, u, omega)
    }
}

/// A robot model: sizes, geometry and parameters, validated once, immutable afterwards.
#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    config: RobotConfig,
    /// Number of axles `n`.
    pub n_axles: usize,
    /// Number of wheels `W = 2n`.
    pub n_wheels: usize,
    /// Size of `q`.
    pub nq: usize,
    /// Size of `v`.
    pub nv: usize,
    /// Whether the suspension is rigid (MODEL.md §9).
    pub rigid: bool,
    /// Whether spring tables are present (always for two-stage).
    pub has_springs: bool,
    /// Whether the traction acts at the mounts (`traction_point = "mount"`, v1): then every
    /// contact point is its mount.
    pub traction_at_mount: bool,
    /// Layout of `q`.
    pub q_layout: QLayout,
    /// Layout of `v`.
    pub v_layout: VLayout,
    /// Half-width `b` [m].
    pub half_width: f64,
    /// Wheel radius `r` [m].
    pub wheel_radius: f64,
    /// Mount height `m_z` [m].
    pub mount_z: f64,
    /// Gravity `g` [m/s²].
    pub gravity: f64,
    /// Body mass `m_b`.
    pub body_mass: f64,
    /// Body inertia `(I_bx, I_by, I_bz)`.
    pub body_inertia: Vector3<f64>,
    /// Wheel mass `m_w`.
    pub wheel_mass: f64,
    /// Wheel spin inertia `I_wy`.
    pub wheel_inertia_spin: f64,
    /// Wheel yaw inertia `I_wz`.
    pub wheel_inertia_yaw: f64,
    /// Rotor inertia `J_r`.
    pub motor_inertia: f64,
    /// Motor joint stiffness `K_t`.
    pub motor_stiffness: f64,
    /// Motor joint damping `C_t`.
    pub motor_damping: f64,
    /// Total backlash `β`.
    pub backlash: f64,
    /// The motors' torque–speed envelope (`None`: ideal torque sources, as in MODEL.md).
    pub motor_limits: Option<MotorLimits>,
    /// The voltage-driven DC motors (`None`: the inputs are torques). At most one of
    /// `motor_limits` and `dc_motor` is set.
    pub dc_motor: Option<DcMotor>,
    /// Per-wheel parameters, `W` entries.
    pub wheels: Vec<WheelParams>,
    /// Static normal loads `F_u,j + (m_L + m_w) g` (used by the rigid variant) [N].
    pub static_normal_load: Vec<f64>,
    /// Held `(z, φ, θ)` of the rigid variant, and of the level rest state.
    pub held_body: [f64; 3],
    /// Held particle heights `h_j` of the rigid variant.
    pub held_heights: Vec<f64>,
}

fn check(name: &str, v: f64, rule: Rule) -> Result<f64> {
    let ok = v.is_finite()
        && match rule {
            Rule::Positive => v > 0.0,
            Rule::NonNegative => v >= 0.0,
            Rule::Finite => true,
        };
    if ok {
        Ok(v)
    } else {
        Err(invalid(name, v, rule.text()))
    }
}

#[derive(Clone, Copy)]
enum Rule {
    Positive,
    NonNegative,
    Finite,
}

impl Rule {
    fn text(self) -> &'static str {
        match self {
            Rule::Positive => "must be finite and > 0",
            Rule::NonNegative => "must be finite and >= 0",
            Rule::Finite => "must be finite",
        }
    }
}

fn per_wheel(name: &str, p: &PerWheel, w: usize, rule: Rule) -> Result<Vec<f64>> {
    let values = p.expand(name, w)?;
    for (j, &v) in values.iter().enumerate() {
        let field = match p {
            PerWheel::Scalar(_) => name.to_string(),
            PerWheel::List(_) => format!("{name}[{j}]"),
        };
        check(&field, v, rule)?;
    }
    Ok(values)
}

struct Stage {
    stiffness: Vec<f64>,
    damping: Vec<f64>,
    length: Vec<f64>,
    installed: bool,
}

fn stage(name: &str, s: &StageConfig, w: usize) -> Result<Stage> {
    let stiffness = per_wheel(
        &format!("{name}.stiffness"),
        &s.stiffness,
        w,
        Rule::Positive,
    )?;
    let damping = per_wheel(&format!("{name}.damping"), &s.damping, w, Rule::NonNegative)?;
    let (length, installed) = match (&s.installed_length, &s.free_length) {
        (Some(l), None) => (
            per_wheel(&format!("{name}.installed_length"), l, w, Rule::Positive)?,
            true,
        ),
        (None, Some(l)) => (
            per_wheel(&format!("{name}.free_length"), l, w, Rule::Positive)?,
            false,
        ),
        (Some(_), Some(_)) => {
            return Err(invalid(
                format!("{name}.installed_length"),
                "given together with free_length",
                "give exactly one of installed_length and free_length",
            ))
        }
        (None, None) => {
            return Err(invalid(
                format!("{name}.installed_length"),
                "(missing)",
                "give exactly one of installed_length and free_length",
            ))
        }
    };
    Ok(Stage {
        stiffness,
        damping,
        length,
        installed,
    })
}

/// Static upper spring forces `F_u,j = a + b_x x_i + b_y y_j` of the level robot (MODEL.md §9):
/// `Σ F = m_b g`, `Σ F x = 0`, `Σ F y = 0`. The wheels sit at `±b` on every axle, so `b_y = 0`.
/// With all axles at one `x` the moment condition cannot be met; the load is then shared equally
/// (only allowed for a rigid robot, whose hold carries the moment).
pub(crate) fn static_upper_forces(axles: &[f64], weight: f64) -> Vec<f64> {
    let w = 2 * axles.len();
    let s0 = w as f64;
    let s1: f64 = axles.iter().map(|x| 2.0 * x).sum();
    let s2: f64 = axles.iter().map(|x| 2.0 * x * x).sum();
    let det = s0 * s2 - s1 * s1;
    let (a, bx) = if det.abs() > 1e-12 * s0 * s2.max(1e-300) && det > 0.0 {
        (weight * s2 / det, -weight * s1 / det)
    } else {
        (weight / s0, 0.0)
    };
    (0..w).map(|j| a + bx * axles[j / 2]).collect()
}

impl Model {
    /// Validates `config` and builds the model. Every rule is checked here, once.
    pub fn new(config: &RobotConfig) -> Result<Model> {
        let n = config.axles.len();
        if n == 0 {
            return Err(invalid("axles", "[]", "give at least one axle position"));
        }
        for (i, &x) in config.axles.iter().enumerate() {
            check(&format!("axles[{i}]"), x, Rule::Finite)?;
        }
        let w = 2 * n;
        let half_width = check("half_width", config.half_width, Rule::Positive)?;
        let wheel_radius = check("wheel_radius", config.wheel_radius, Rule::Positive)?;
        let mount_z = check("mount_z", config.mount_z, Rule::Finite)?;
        let gravity = check("gravity", config.gravity, Rule::NonNegative)?;
        let body_mass = check("body.mass", config.body.mass, Rule::Positive)?;
        let mut body_inertia = Vector3::zeros();
        for k in 0..3 {
            body_inertia[k] = check(
                &format!("body.inertia[{k}]"),
                config.body.inertia[k],
                Rule::Positive,
            )?;
        }
        let wheel_mass = check("wheel.mass", config.wheel.mass, Rule::Positive)?;
        let wheel_inertia_spin = check(
            "wheel.inertia_spin",
            config.wheel.inertia_spin,
            Rule::Positive,
        )?;
        let wheel_inertia_yaw = check(
            "wheel.inertia_yaw",
            config.wheel.inertia_yaw,
            Rule::NonNegative,
        )?;
        let motor_inertia = check("motor.inertia", config.motor.inertia, Rule::Positive)?;
        let motor_stiffness = check("motor.stiffness", config.motor.stiffness, Rule::Positive)?;
        let motor_damping = check("motor.damping", config.motor.damping, Rule::NonNegative)?;
        let backlash = check("motor.backlash", config.motor.backlash, Rule::NonNegative)?;
        let motor_limits = match &config.motor.limits {
            None => None,
            Some(l) => Some(MotorLimits {
                stall_torque: per_wheel(
                    "motor.limits.stall_torque",
                    &l.stall_torque,
                    w,
                    Rule::Positive,
                )?,
                no_load_speed: per_wheel(
                    "motor.limits.no_load_speed",
                    &l.no_load_speed,
                    w,
                    Rule::Positive,
                )?,
                power_limit: match &l.power_limit {
                    None => vec![f64::INFINITY; w],
                    Some(p) => per_wheel("motor.limits.power_limit", p, w, Rule::Positive)?,
                },
            }),
        };
        let dc_motor = match &config.motor.dc {
            None => None,
            Some(_) if motor_limits.is_some() => {
                return Err(invalid(
                    "motor.dc",
                    "given together with motor.limits",
                    "give at most one of motor.limits and motor.dc (motor.dc has its own \
                     current_limit and supply_voltage)",
                ))
            }
            Some(d) => {
                let optional = |name: &str, p: &Option<PerWheel>, default: f64| match p {
                    None => Ok(vec![default; w]),
                    Some(p) => per_wheel(name, p, w, Rule::Positive),
                };
                Some(DcMotor {
                    torque_constant: per_wheel(
                        "motor.dc.torque_constant",
                        &d.torque_constant,
                        w,
                        Rule::Positive,
                    )?,
                    back_emf_constant: per_wheel(
                        "motor.dc.back_emf_constant",
                        &d.back_emf_constant,
                        w,
                        Rule::Positive,
                    )?,
                    resistance: per_wheel("motor.dc.resistance", &d.resistance, w, Rule::Positive)?,
                    gear_ratio: optional("motor.dc.gear_ratio", &d.gear_ratio, 1.0)?,
                    current_limit: optional(
                        "motor.dc.current_limit",
                        &d.current_limit,
                        f64::INFINITY,
                    )?,
                    supply_voltage: optional(
                        "motor.dc.supply_voltage",
                        &d.supply_voltage,
                        f64::INFINITY,
                    )?,
                })
            }
        };

        let rigid = config.suspension == SuspensionKind::Rigid;
        let particle_mass = match &config.particle {
            Some(p) => per_wheel("particle.mass", &p.mass, w, Rule::Positive)?,
            None if rigid => vec![0.0; w],
            None => {
                return Err(invalid(
                    "particle",
                    "(missing)",
                    "a two_stage suspension needs [particle] with `mass`",
                ))
            }
        };
        let springs = match (&config.upper, &config.lower) {
            (Some(u), Some(l)) => Some((stage("upper", u, w)?, stage("lower", l, w)?)),
            (None, None) if rigid => None,
            (None, _) => return Err(invalid(
                "upper",
                "(missing)",
                "a two_stage suspension needs [upper]; a rigid one gives both stages or neither",
            )),
            (_, None) => return Err(invalid(
                "lower",
                "(missing)",
                "a two_stage suspension needs [lower]; a rigid one gives both stages or neither",
            )),
        };
        let distinct = config.axles.iter().any(|&x| x != config.axles[0]);
        if springs.is_some() && !distinct {
            return Err(invalid(
                "axles",
                format!("{:?}", config.axles),
                "a robot with suspension springs needs two or more distinct axle positions (else nothing carries pitch)",
            ));
        }

        let static_upper = static_upper_forces(&config.axles, body_mass * gravity);
        let mut wheels = Vec::with_capacity(w);
        for j in 0..w {
            let side = if j % 2 == 0 { -1.0 } else { 1.0 };
            let mount = Vector3::new(config.axles[j / 2], side * half_width, mount_z);
            let m_l = particle_mass[j];
            let f_u = static_upper[j];
            let (ku, cu, lu, kl, cl, ll) = match &springs {
                Some((u, l)) => {
                    let lu = if u.installed {
                        u.length[j] + f_u / u.stiffness[j]
                    } else {
                        u.length[j]
                    };
                    let f_l = f_u + m_l * gravity;
                    let ll = if l.installed {
                        l.length[j] + f_l / l.stiffness[j]
                    } else {
                        l.length[j]
                    };
                    (
                        u.stiffness[j],
                        u.damping[j],
                        lu,
                        l.stiffness[j],
                        l.damping[j],
                        ll,
                    )
                }
                None => (0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
            };
            // d_j = r + l̄_l + l̄_u with l̄ = L − F_static / K (0 for an omitted stage).
            let rest = |l: f64, f: f64, k: f64| if k > 0.0 { l - f / k } else { 0.0 };
            let depth = wheel_radius + rest(ll, f_u + m_l * gravity, kl) + rest(lu, f_u, ku);
            let (contact, contact_depth) = match config.traction_point {
                TractionPoint::Contact => (mount - Vector3::new(0.0, 0.0, depth), depth),
                TractionPoint::Mount => (mount, 0.0),
            };
            wheels.push(WheelParams {
                mount,
                contact,
                contact_depth,
                particle_mass: m_l,
                upper_stiffness: ku,
                upper_damping: cu,
                upper_free_length: lu,
                lower_stiffness: kl,
                lower_damping: cl,
                lower_free_length: ll,
                static_upper_force: f_u,
            });
        }
        let static_normal_load = (0..w)
            .map(|j| static_upper[j] + (particle_mass[j] + wheel_mass) * gravity)
            .collect();
        let q_layout = QLayout {
            eta: 6,
            rho: 6 + w,
            spin: 6 + 2 * w,
            motor: 6 + 3 * w,
            height: 6 + 4 * w,
        };
        let v_layout = if rigid {
            VLayout {
                body: 3,
                spin: 3,
                motor: 3 + w,
                height: None,
            }
        } else {
            VLayout {
                body: 6,
                spin: 6,
                motor: 6 + w,
                height: Some(6 + 2 * w),
            }
        };
        let mut model = Model {
            config: config.clone(),
            n_axles: n,
            n_wheels: w,
            nq: 6 + 5 * w,
            nv: if rigid { 3 + 2 * w } else { 6 + 3 * w },
            rigid,
            has_springs: springs.is_some(),
            traction_at_mount: config.traction_point == TractionPoint::Mount,
            q_layout,
            v_layout,
            half_width,
            wheel_radius,
            mount_z,
            gravity,
            body_mass,
            body_inertia,
            wheel_mass,
            wheel_inertia_spin,
            wheel_inertia_yaw,
            motor_inertia,
            motor_stiffness,
            motor_damping,
            backlash,
            motor_limits,
            dc_motor,
            wheels,
            static_normal_load,
            held_body: [wheel_radius - mount_z, 0.0, 0.0],
            held_heights: vec![wheel_radius; w],
        };
        if model.has_springs {
            let (body, heights) = crate::equilibrium::static_geometry(&model)?;
            model.held_body = body;
            model.held_heights = heights;
        }
        Ok(model)
    }

    /// The model of a robot preset (see [`crate::config::ROBOT_PRESETS`]).
    pub fn preset(name: &str) -> Result<Model> {
        Model::new(&RobotConfig::preset(name)?)
    }

    /// The configuration this model was built from.
    pub fn config(&self) -> &RobotConfig {
        &self.config
    }

    /// Names of the entries of `q`.
    pub fn q_names(&self) -> Vec<String> {
        let mut names: Vec<String> = ["x", "y", "z", "roll", "pitch", "yaw"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        for group in ["eta", "rho", "theta_w", "theta_m", "h"] {
            names.extend((0..self.n_wheels).map(|j| format!("{group}_{j}")));
        }
        names
    }

    /// Name of entry `index` of the integrated state `y = (q, v, W_in, W_diss)` (`theta_m_3`,
    /// `yaw_dot`, `input_work`, `dissipated`), as solver errors name it; `None` beyond it.
    pub fn state_name(&self, index: usize) -> Option<String> {
        let (nq, nv) = (self.nq, self.nv);
        if index < nq {
            self.q_names().into_iter().nth(index)
        } else if index < nq + nv {
            self.v_names().into_iter().nth(index - nq)
        } else {
            ["input_work", "dissipated"]
                .get(index - nq - nv)
                .map(|s| s.to_string())
        }
    }

    /// Names of the entries of `v`.
    pub fn v_names(&self) -> Vec<String> {
        let body: &[&str] = if self.rigid {
            &["x_dot", "y_dot", "yaw_dot"]
        } else {
            &[
                "x_dot",
                "y_dot",
                "z_dot",
                "roll_dot",
                "pitch_dot",
                "yaw_dot",
            ]
        };
        let mut names: Vec<String> = body.iter().map(|s| s.to_string()).collect();
        let groups: &[&str] = if self.rigid {
            &["theta_w_dot", "theta_m_dot"]
        } else {
            &["theta_w_dot", "theta_m_dot", "h_dot"]
        };
        for group in groups {
            names.extend((0..self.n_wheels).map(|j| format!("{group}_{j}")));
        }
        names
    }

    /// Index in the 6-vector of body velocities `(x', y', z', φ', θ', ψ')` of each body entry of `v`.
    pub fn body_dofs(&self) -> &'static [usize] {
        if self.rigid {
            &[0, 1, 5]
        } else {
            &[0, 1, 2, 3, 4, 5]
        }
    }

    /// Whether the inputs pass through a motor model (`motor.limits` or `motor.dc`), i.e.
    /// whether [`Model::delivered_torques`] is anything but the identity.
    pub fn has_motor_model(&self) -> bool {
        self.motor_limits.is_some() || self.dc_motor.is_some()
    }

    /// The torques the motors deliver (size `W`, into `out`) for the inputs `tau_cmd`
    /// (size `W`) at the velocity `v` (size `nv`; the rotor rates `θm'` are read from it):
    /// the inputs themselves (torques) without a motor model; with `motor.limits` each
    /// commanded torque clamped to its motor's envelope ([`MotorLimits::delivered`]); with
    /// `motor.dc` each input is an armature voltage [V] and the torque is the DC motor's
    /// ([`DcMotor::delivered`]); `docs/model.md`, "Motor limits". The one map from the inputs to
    /// the delivered torques; allocates nothing, O(W).
    pub fn delivered_torques(&self, tau_cmd: &[f64], v: &[f64], out: &mut [f64]) {
        let w = self.n_wheels;
        let rates = &v[self.v_layout.motor..self.v_layout.motor + w];
        if let Some(l) = &self.motor_limits {
            for j in 0..w {
                out[j] = l.delivered(j, tau_cmd[j], rates[j]);
            }
        } else if let Some(d) = &self.dc_motor {
            for j in 0..w {
                out[j] = d.delivered(j, tau_cmd[j], rates[j]);
            }
        } else {
            out[..w].copy_from_slice(&tau_cmd[..w]);
        }
    }

    /// The delivered torque of wheel `j` ([`Model::delivered_torques`]) for the input `tau_cmd`
    /// at the rotor rate `omega`, and its exact partial derivatives `∂/∂τ_cmd`, `∂/∂θm'` (the
    /// branch the value takes at a corner of the envelope): for the analytic Jacobians.
    pub(crate) fn delivered_partials(&self, j: usize, tau_cmd: f64, omega: f64) -> (f64, f64, f64) {
        let (t, w) = (Dual::<2>::var(tau_cmd, 0), Dual::<2>::var(omega, 1));
        let d = if let Some(l) = &self.motor_limits {
            l.delivered_generic(j, t, w)
        } else if let Some(dc) = &self.dc_motor {
            dc.delivered_generic(j, t, w)
        } else {
            t
        };
        (d.v, d.d[0], d.d[1])
    }

    /// The slope of [`Model::dead_zone`] at `e`: 1 outside the backlash (and without one), 0
    /// inside.
    #[inline]
    pub(crate) fn dead_zone_slope(&self, e: f64) -> f64 {
        if self.backlash == 0.0 || e.abs() - 0.5 * self.backlash >= 0.0 {
            1.0
        } else {
            0.0
        }
    }

    /// Dead zone of the motor joint: `sign(e) · max(|e| − β/2, 0)` (MODEL.md §5).
    #[inline]
    pub fn dead_zone(&self, e: f64) -> f64 {
        if self.backlash == 0.0 {
            e
        } else {
            e.signum() * (e.abs() - 0.5 * self.backlash).max(0.0)
        }
    }
}

impl TryFrom<&RobotConfig> for Model {
    type Error = NaxleError;
    fn try_from(c: &RobotConfig) -> Result<Model> {
        Model::new(c)
    }
}
