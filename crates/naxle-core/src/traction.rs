//! Wheel–ground contact: slip kinematics and traction models (MODEL.md §8).

use crate::config::{SurfaceConfig, SurfaceTable, SURFACE_PRESETS};
use crate::error::{invalid, NaxleError, Result};

/// A traction model with its validated parameters (MODEL.md §8.3).
#[derive(Clone, Debug, PartialEq)]
pub enum TractionModel {
    /// The paper's Table 2: piecewise-linear, saturating.
    Table {
        /// Peak longitudinal force `F_lon` [N].
        lon_peak: f64,
        /// Slip ratio `κ_p` at the peak.
        lon_peak_slip: f64,
        /// Peak lateral force `F_lat` [N].
        lat_peak: f64,
        /// Slip angle `α_p` at the peak [rad].
        lat_peak_angle: f64,
        /// Optional reference load `N_ref` [N].
        reference_load: Option<f64>,
    },
    /// Pacejka's simplified Magic Formula, combined slip by similarity.
    MagicFormula {
        /// Stiffness factor.
        b: f64,
        /// Shape factor.
        c: f64,
        /// Peak friction coefficient.
        d: f64,
        /// Curvature factor.
        e: f64,
    },
    /// Dugoff's model.
    Dugoff {
        /// Friction coefficient.
        mu: f64,
        /// Longitudinal stiffness [N].
        cx: f64,
        /// Cornering stiffness [N/rad].
        cy: f64,
    },
    /// Linear (unbounded) tyre.
    Linear {
        /// Longitudinal stiffness [N].
        cx: f64,
        /// Cornering stiffness [N/rad].
        cy: f64,
    },
}

/// A validated surface: traction model, rolling resistance and regularization speed.
#[derive(Clone, Debug, PartialEq)]
pub struct Surface {
    /// The traction model.
    pub model: TractionModel,
    /// Rolling-resistance coefficient `μ_r ≥ 0`.
    pub rolling_resistance: f64,
    /// Regularization speed `v_ε > 0` [m/s].
    pub v_eps: f64,
    config: SurfaceConfig,
}

/// The contact quantities of one wheel.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Contact {
    /// Slip ratio `κ`.
    pub slip_ratio: f64,
    /// Slip angle `α` [rad].
    pub slip_angle: f64,
    /// Longitudinal force `F_x` [N].
    pub force_x: f64,
    /// Lateral force `F_y` [N].
    pub force_y: f64,
    /// Rolling-resistance moment `M` [N·m].
    pub rolling_moment: f64,
}

const MODELS: &str = "table, magic_formula, dugoff, linear";

fn param_names(model: &str) -> &'static [&'static str] {
    match model {
        "table" => &[
            "lon_peak",
            "lon_peak_slip",
            "lat_peak",
            "lat_peak_angle_deg",
            "reference_load",
        ],
        "magic_formula" => &["B", "C", "D", "E"],
        "dugoff" => &["mu", "Cx", "Cy"],
        _ => &["Cx", "Cy"],
    }
}

impl Surface {
    /// Validates a surface configuration.
    pub fn new(config: &SurfaceConfig) -> Result<Surface> {
        let table = match config {
            SurfaceConfig::Preset(name) => SurfaceTable::preset(name)?,
            SurfaceConfig::Table(t) => merge_preset(t)?,
        };
        let model_name = table.model.clone().ok_or_else(|| {
            invalid(
                "surface.model",
                "(missing)",
                format!("give `model` (one of {MODELS}) or `preset`"),
            )
        })?;
        if !["table", "magic_formula", "dugoff", "linear"].contains(&model_name.as_str()) {
            return Err(NaxleError::UnknownName {
                kind: "traction model".into(),
                name: model_name,
                allowed: MODELS.into(),
            });
        }
        let given: [(&str, Option<f64>); 12] = [
            ("lon_peak", table.lon_peak),
            ("lon_peak_slip", table.lon_peak_slip),
            ("lat_peak", table.lat_peak),
            ("lat_peak_angle_deg", table.lat_peak_angle_deg),
            ("reference_load", table.reference_load),
            ("B", table.B),
            ("C", table.C),
            ("D", table.D),
            ("E", table.E),
            ("mu", table.mu),
            ("Cx", table.Cx),
            ("Cy", table.Cy),
        ];
        let allowed = param_names(&model_name);
        for (name, value) in given {
            if let Some(v) = value {
                if !allowed.contains(&name) {
                    return Err(invalid(
                        format!("surface.{name}"),
                        v,
                        format!(
                            "not a parameter of model `{model_name}` (its parameters: {})",
                            allowed.join(", ")
                        ),
                    ));
                }
                if !v.is_finite() {
                    return Err(invalid(format!("surface.{name}"), v, "must be finite"));
                }
            }
        }
        let req = |name: &str, v: Option<f64>| {
            v.ok_or_else(|| {
                invalid(
                    format!("surface.{name}"),
                    "(missing)",
                    format!("required by model `{model_name}`"),
                )
            })
        };
        let positive = |name: &str, v: f64| {
            if v > 0.0 {
                Ok(v)
            } else {
                Err(invalid(format!("surface.{name}"), v, "must be > 0"))
            }
        };
        let non_negative = |name: &str, v: f64| {
            if v >= 0.0 {
                Ok(v)
            } else {
                Err(invalid(format!("surface.{name}"), v, "must be >= 0"))
            }
        };
        let model = match model_name.as_str() {
            "table" => {
                let deg = positive(
                    "lat_peak_angle_deg",
                    table.lat_peak_angle_deg.unwrap_or(10.0),
                )?;
                if deg >= 90.0 {
                    return Err(invalid("surface.lat_peak_angle_deg", deg, "must be < 90"));
                }
                TractionModel::Table {
                    lon_peak: non_negative("lon_peak", req("lon_peak", table.lon_peak)?)?,
                    lon_peak_slip: positive("lon_peak_slip", table.lon_peak_slip.unwrap_or(0.4))?,
                    lat_peak: non_negative("lat_peak", req("lat_peak", table.lat_peak)?)?,
                    lat_peak_angle: deg.to_radians(),
                    reference_load: table
                        .reference_load
                        .map(|n| positive("reference_load", n))
                        .transpose()?,
                }
            }
            "magic_formula" => TractionModel::MagicFormula {
                b: positive("B", req("B", table.B)?)?,
                c: positive("C", req("C", table.C)?)?,
                d: non_negative("D", req("D", table.D)?)?,
                e: req("E", table.E)?,
            },
            "dugoff" => TractionModel::Dugoff {
                mu: non_negative("mu", req("mu", table.mu)?)?,
                cx: non_negative("Cx", req("Cx", table.Cx)?)?,
                cy: non_negative("Cy", req("Cy", table.Cy)?)?,
            },
            _ => TractionModel::Linear {
                cx: non_negative("Cx", req("Cx", table.Cx)?)?,
                cy: non_negative("Cy", req("Cy", table.Cy)?)?,
            },
        };
        let rolling_resistance = table.rolling_resistance.unwrap_or(0.0);
        if !(rolling_resistance.is_finite() && rolling_resistance >= 0.0) {
            return Err(invalid(
                "surface.rolling_resistance",
                rolling_resistance,
                "must be finite and >= 0",
            ));
        }
        let v_eps = table.v_eps.unwrap_or(0.1);
        if !(v_eps.is_finite() && v_eps > 0.0) {
            return Err(invalid("surface.v_eps", v_eps, "must be finite and > 0"));
        }
        Ok(Surface {
            model,
            rolling_resistance,
            v_eps,
            config: config.clone(),
        })
    }

    /// A surface preset by name (MODEL.md §8.4).
    pub fn preset(name: &str) -> Result<Surface> {
        Surface::new(&SurfaceConfig::Preset(name.into()))
    }

    /// The configuration this surface was built from.
    pub fn config(&self) -> &SurfaceConfig {
        &self.config
    }

    /// The names and descriptions of the presets.
    pub fn presets() -> &'static [(&'static str, &'static str)] {
        SURFACE_PRESETS
    }

    /// Slip ratio, slip angle, traction forces and rolling moment of one wheel (MODEL.md §8.2–8.3)
    /// from its travel speed `ρ'`, lateral speed `η'`, spin rate `θw'` [rad/s], radius `r` and
    /// normal load `N`.
    #[inline]
    pub fn contact(
        &self,
        rho_dot: f64,
        eta_dot: f64,
        spin_rate: f64,
        radius: f64,
        normal_load: f64,
    ) -> Contact {
        self.contact_impl::<true>(rho_dot, eta_dot, spin_rate, radius, normal_load, f64::NAN)
    }

    /// [`Surface::contact`], for the right-hand side of the integrator: the slip angle is
    /// reported only where the forces need it (`NaN` otherwise). `tan_peak` is
    /// [`Surface::table_tan_peak`] (ignored by the other models).
    #[inline(always)]
    pub(crate) fn contact_rhs(
        &self,
        rho_dot: f64,
        eta_dot: f64,
        spin_rate: f64,
        radius: f64,
        normal_load: f64,
        tan_peak: f64,
    ) -> Contact {
        self.contact_impl::<false>(rho_dot, eta_dot, spin_rate, radius, normal_load, tan_peak)
    }

    /// `tan α_p` of the table model (`NaN` for the other models).
    pub(crate) fn table_tan_peak(&self) -> f64 {
        match self.model {
            TractionModel::Table { lat_peak_angle, .. } => lat_peak_angle.tan(),
            _ => f64::NAN,
        }
    }

    /// The contact; with `ANGLE` false the slip angle `α = atan2(η', max(|ρ'|, v_ε))` is
    /// computed only where the forces need it. `tan α = η' / max(|ρ'|, v_ε)` exactly, so the
    /// Magic Formula and Dugoff models use that quotient and need no `atan2`/`tan`; the table
    /// model's lateral force is saturated when `|η'| ≥ tan α_p · max(|ρ'|, v_ε)`.
    #[inline(always)]
    fn contact_impl<const ANGLE: bool>(
        &self,
        rho_dot: f64,
        eta_dot: f64,
        spin_rate: f64,
        radius: f64,
        normal_load: f64,
        tan_peak: f64,
    ) -> Contact {
        let rolling = radius * spin_rate;
        let slip_velocity = rolling - rho_dot;
        let slip_ratio = slip_velocity / rolling.abs().max(rho_dot.abs()).max(self.v_eps);
        let den = rho_dot.abs().max(self.v_eps);
        let angle = || eta_dot.atan2(den);
        let mut slip_angle = if ANGLE { angle() } else { f64::NAN };
        let (force_x, force_y) = match self.model {
            TractionModel::Table {
                lon_peak,
                lon_peak_slip,
                lat_peak,
                lat_peak_angle,
                reference_load,
            } => {
                let lat_ratio = if !ANGLE && eta_dot.abs() >= tan_peak * den {
                    eta_dot.signum()
                } else {
                    if !ANGLE {
                        slip_angle = angle();
                    }
                    (slip_angle / lat_peak_angle).clamp(-1.0, 1.0)
                };
                let scale = reference_load.map_or(1.0, |n_ref| normal_load / n_ref);
                let fx = lon_peak * (slip_ratio / lon_peak_slip).clamp(-1.0, 1.0);
                let fy = -lat_peak * lat_ratio;
                (scale * fx, scale * fy)
            }
            TractionModel::MagicFormula { b, c, d, e } => {
                magic_formula(b, c, d, e, slip_ratio, eta_dot / den, normal_load)
            }
            TractionModel::Dugoff { mu, cx, cy } => {
                dugoff(mu, cx, cy, slip_ratio, eta_dot / den, normal_load)
            }
            TractionModel::Linear { cx, cy } => {
                if !ANGLE {
                    slip_angle = angle();
                }
                (cx * slip_ratio, -cy * slip_angle)
            }
        };
        let rolling_moment =
            -self.rolling_resistance * normal_load * radius * (rolling / self.v_eps).tanh();
        Contact {
            slip_ratio,
            slip_angle,
            force_x,
            force_y,
            rolling_moment,
        }
    }

    /// Traction forces `(F_x, F_y)` from slip ratio `κ`, slip angle `α` and normal load `N`.
    #[inline]
    pub fn forces(&self, kappa: f64, alpha: f64, load: f64) -> (f64, f64) {
        match self.model {
            TractionModel::Table {
                lon_peak,
                lon_peak_slip,
                lat_peak,
                lat_peak_angle,
                reference_load,
            } => {
                let scale = reference_load.map_or(1.0, |n_ref| load / n_ref);
                let fx = lon_peak * (kappa / lon_peak_slip).clamp(-1.0, 1.0);
                let fy = -lat_peak * (alpha / lat_peak_angle).clamp(-1.0, 1.0);
                (scale * fx, scale * fy)
            }
            TractionModel::MagicFormula { b, c, d, e } => {
                magic_formula(b, c, d, e, kappa, alpha.tan(), load)
            }
            TractionModel::Dugoff { mu, cx, cy } => dugoff(mu, cx, cy, kappa, alpha.tan(), load),
            TractionModel::Linear { cx, cy } => (cx * kappa, -cy * alpha),
        }
    }
}

/// Pacejka's simplified Magic Formula, combined slip by similarity, from `κ` and `tan α`.
#[inline(always)]
fn magic_formula(
    b: f64,
    c: f64,
    d: f64,
    e: f64,
    kappa: f64,
    tan_alpha: f64,
    load: f64,
) -> (f64, f64) {
    let sigma = kappa.hypot(tan_alpha);
    if sigma == 0.0 {
        return (0.0, 0.0);
    }
    let bs = b * sigma;
    let f = load * d * (c * (bs - e * (bs - bs.atan())).atan()).sin();
    (f * kappa / sigma, -f * tan_alpha / sigma)
}

/// Dugoff's model from `κ` and `tan α`.
#[inline(always)]
fn dugoff(mu: f64, cx: f64, cy: f64, kappa: f64, tan_alpha: f64, load: f64) -> (f64, f64) {
    let nu = (cx * kappa).hypot(cy * tan_alpha);
    let f = if nu == 0.0 {
        1.0
    } else {
        let lambda = mu * load / (2.0 * nu);
        if lambda < 1.0 {
            lambda * (2.0 - lambda)
        } else {
            1.0
        }
    };
    (cx * kappa * f, -cy * tan_alpha * f)
}

fn merge_preset(t: &SurfaceTable) -> Result<SurfaceTable> {
    let Some(name) = &t.preset else {
        return Ok(t.clone());
    };
    let base = SurfaceTable::preset(name)?;
    if let (Some(m), Some(bm)) = (&t.model, &base.model) {
        if m != bm {
            return Err(invalid(
                "surface.model",
                m,
                format!("preset `{name}` uses model `{bm}`; drop `preset` to use another model"),
            ));
        }
    }
    let pick = |a: Option<f64>, b: Option<f64>| a.or(b);
    Ok(SurfaceTable {
        preset: None,
        model: base.model.clone(),
        lon_peak: pick(t.lon_peak, base.lon_peak),
        lon_peak_slip: pick(t.lon_peak_slip, base.lon_peak_slip),
        lat_peak: pick(t.lat_peak, base.lat_peak),
        lat_peak_angle_deg: pick(t.lat_peak_angle_deg, base.lat_peak_angle_deg),
        reference_load: pick(t.reference_load, base.reference_load),
        B: pick(t.B, base.B),
        C: pick(t.C, base.C),
        D: pick(t.D, base.D),
        E: pick(t.E, base.E),
        mu: pick(t.mu, base.mu),
        Cx: pick(t.Cx, base.Cx),
        Cy: pick(t.Cy, base.Cy),
        rolling_resistance: pick(t.rolling_resistance, base.rolling_resistance),
        v_eps: pick(t.v_eps, base.v_eps),
    })
}
