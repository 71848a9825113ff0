//! Wheel–ground contact: slip kinematics and traction models (MODEL.md §8).
//!
//! Each traction model has one home here: a struct of its parameters (their names in the
//! configuration, defaults and documentation), its `validate` (the rules of each parameter and
//! the constants derived from them) and its force law. [`TractionModel`] tags the structs by
//! `model`; serde's derive of it is also the catalogue of the models and their parameters
//! ([`TractionModel::catalogue`]) against which a surface table's keys are checked.

use std::fmt;
use std::sync::OnceLock;

use serde::de::{self, value::MapDeserializer, Deserializer, IntoDeserializer, Visitor};
use serde::{Deserialize, Serialize};

use crate::config::{SurfaceConfig, SURFACE_PRESETS};
use crate::dual::{Dual, Real};
use crate::error::{invalid, NaxleError, Result};

/// A traction model with its parameters (MODEL.md §8.3), read from a table tagged by `model`
/// (and serialized as one, every default filled in). Deserializing gives the parameters as
/// written; [`Surface::new`] checks them and derives the constants the force laws use, so the
/// forces come only from the model of a [`Surface`] ([`Surface::model`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "model", rename_all = "snake_case")]
pub enum TractionModel {
    /// `model = "table"`: the paper's Table 2, piecewise-linear and saturating.
    Table(TableParams),
    /// `model = "magic_formula"`: Pacejka's simplified Magic Formula, combined slip by
    /// similarity.
    MagicFormula(MagicFormulaParams),
    /// `model = "dugoff"`: Dugoff's model.
    Dugoff(DugoffParams),
    /// `model = "linear"`: a linear (unbounded) tyre.
    Linear(LinearParams),
}

/// The parameters of the `table` model: `F_x = F_lon sat(κ/κ_p)`, `F_y = −F_lat sat(α/α_p)`,
/// both times `N / N_ref` when a reference load is given.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TableParams {
    /// Peak longitudinal force `F_lon` [N]; ≥ 0.
    pub lon_peak: f64,
    /// Slip ratio `κ_p` at which `F_lon` is reached; > 0.
    #[serde(default = "TableParams::default_lon_peak_slip")]
    pub lon_peak_slip: f64,
    /// Peak lateral force `F_lat` [N]; ≥ 0.
    pub lat_peak: f64,
    /// Slip angle `α_p` at which `F_lat` is reached [deg]; > 0 and < 90.
    #[serde(default = "TableParams::default_lat_peak_angle_deg")]
    pub lat_peak_angle_deg: f64,
    /// Optional reference load `N_ref` [N] > 0: both forces are multiplied by `N / N_ref`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reference_load: Option<f64>,
    /// `α_p` [rad], set by `validate`.
    #[serde(skip)]
    lat_peak_angle: f64,
    /// `tan α_p`, set by `validate`.
    #[serde(skip)]
    lat_peak_tan: f64,
}

/// The parameters of the `magic_formula` model: with `σ = hypot(κ, tan α)`,
/// `F = N D sin(C atan(Bσ − E(Bσ − atan Bσ)))`, `F_x = F κ/σ`, `F_y = −F tan α/σ`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MagicFormulaParams {
    /// Stiffness factor `B`; > 0.
    #[serde(rename = "B")]
    pub b: f64,
    /// Shape factor `C`; > 0.
    #[serde(rename = "C")]
    pub c: f64,
    /// Peak friction coefficient `D`; ≥ 0.
    #[serde(rename = "D")]
    pub d: f64,
    /// Curvature factor `E`; any finite value.
    #[serde(rename = "E")]
    pub e: f64,
}

/// The parameters of the `dugoff` model: with `ν = hypot(C_x κ, C_y tan α)` and
/// `λ = μN/(2ν)`, `f = λ(2 − λ)` if `λ < 1` else 1, `F_x = C_x κ f`, `F_y = −C_y tan α f`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DugoffParams {
    /// Friction coefficient `μ`; ≥ 0.
    pub mu: f64,
    /// Longitudinal stiffness `C_x` [N per unit slip ratio]; ≥ 0.
    #[serde(rename = "Cx")]
    pub cx: f64,
    /// Cornering stiffness `C_y` [N/rad]; ≥ 0.
    #[serde(rename = "Cy")]
    pub cy: f64,
}

/// The parameters of the `linear` model: `F_x = C_x κ`, `F_y = −C_y α` (unbounded; for linear
/// analysis).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinearParams {
    /// Longitudinal stiffness `C_x` [N per unit slip ratio]; ≥ 0.
    #[serde(rename = "Cx")]
    pub cx: f64,
    /// Cornering stiffness `C_y` [N/rad]; ≥ 0.
    #[serde(rename = "Cy")]
    pub cy: f64,
}

/// A validated surface: traction model, rolling resistance and regularization speed.
#[derive(Clone, Debug, PartialEq)]
pub struct Surface {
    model: TractionModel,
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

/// A [`Contact`] with the partial derivatives of `(F_x, F_y, M)` (rows) with respect to
/// `(ρ', η', θw', N)` (columns); see [`Surface::contact_partials`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct ContactPartials {
    /// The contact.
    pub contact: Contact,
    /// `∂(F_x, F_y, M)/∂(ρ', η', θw', N)`.
    pub d: [[f64; 4]; 3],
}

/// The keys of a surface table that every model has: `μ_r` (default 0) and `v_ε` (default 0.1).
pub(crate) const COMMON_KEYS: [&str; 2] = ["rolling_resistance", "v_eps"];

// ------------------------------------------------------------------------------------------
// The models: rules, derived constants, force laws.

/// The slip of one wheel as the force laws see it (MODEL.md §8.2): the slip ratio `κ`, and the
/// lateral speed `η'` over `den = max(|ρ'|, v_ε)`, so that `tan α = η' / den` exactly. With
/// `ANGLE` the slip angle `α = atan2(η', den)` is computed up front; otherwise a law that needs
/// it computes it (and it is reported; `NaN` where no law needed it).
/// Generic over the scalar ([`Real`]): the force laws give their exact derivatives with dual
/// numbers ([`Surface::contact_partials`]).
struct Slip<T, const ANGLE: bool> {
    ratio: T,
    eta_dot: T,
    den: T,
    angle: T,
}

impl<T: Real, const ANGLE: bool> Slip<T, ANGLE> {
    /// The slip angle `α`.
    #[inline(always)]
    fn angle(&mut self) -> T {
        if !ANGLE {
            self.angle = self.eta_dot.atan2(self.den);
        }
        self.angle
    }

    /// `tan α`, without `atan2` or `tan`.
    #[inline(always)]
    fn tan_angle(&self) -> T {
        self.eta_dot / self.den
    }
}

/// The rule of a parameter, checked as `surface.<name>`.
#[derive(Clone, Copy)]
enum Rule {
    Finite,
    NonNegative,
    Positive,
}

fn check(name: &str, value: f64, rule: Rule) -> Result<()> {
    let name = || format!("surface.{name}");
    if !value.is_finite() {
        return Err(invalid(name(), value, "must be finite"));
    }
    match rule {
        Rule::NonNegative if value < 0.0 => Err(invalid(name(), value, "must be >= 0")),
        Rule::Positive if value <= 0.0 => Err(invalid(name(), value, "must be > 0")),
        _ => Ok(()),
    }
}

impl TableParams {
    fn default_lon_peak_slip() -> f64 {
        0.4
    }

    fn default_lat_peak_angle_deg() -> f64 {
        10.0
    }

    /// The slip angle `α_p` [rad] at which `F_lat` is reached.
    pub fn lat_peak_angle(&self) -> f64 {
        self.lat_peak_angle_deg.to_radians()
    }

    fn validate(mut self) -> Result<Self> {
        check("lon_peak", self.lon_peak, Rule::NonNegative)?;
        check("lon_peak_slip", self.lon_peak_slip, Rule::Positive)?;
        check("lat_peak", self.lat_peak, Rule::NonNegative)?;
        let deg = self.lat_peak_angle_deg;
        check("lat_peak_angle_deg", deg, Rule::Positive)?;
        if deg >= 90.0 {
            return Err(invalid("surface.lat_peak_angle_deg", deg, "must be < 90"));
        }
        if let Some(n) = self.reference_load {
            check("reference_load", n, Rule::Positive)?;
        }
        self.lat_peak_angle = self.lat_peak_angle();
        self.lat_peak_tan = self.lat_peak_angle.tan();
        Ok(self)
    }

    /// Without the slip angle, the lateral force is saturated when `|η'| ≥ tan α_p · den`
    /// (`|α| ≥ α_p`), and `α` is computed only below that.
    #[inline(always)]
    fn forces<T: Real, const ANGLE: bool>(&self, slip: &mut Slip<T, ANGLE>, load: T) -> (T, T) {
        let lat_ratio = if !ANGLE && slip.eta_dot.val().abs() >= self.lat_peak_tan * slip.den.val()
        {
            T::cst(slip.eta_dot.val().signum())
        } else {
            (slip.angle() / self.lat_peak_angle).clamp(-1.0, 1.0)
        };
        let scale = self.reference_load.map_or(T::one(), |n_ref| load / n_ref);
        let fx = (slip.ratio / self.lon_peak_slip).clamp(-1.0, 1.0) * self.lon_peak;
        let fy = lat_ratio * -self.lat_peak;
        (scale * fx, scale * fy)
    }
}

impl MagicFormulaParams {
    fn validate(self) -> Result<Self> {
        check("B", self.b, Rule::Positive)?;
        check("C", self.c, Rule::Positive)?;
        check("D", self.d, Rule::NonNegative)?;
        check("E", self.e, Rule::Finite)?;
        Ok(self)
    }

    #[inline(always)]
    fn forces<T: Real, const ANGLE: bool>(&self, slip: &Slip<T, ANGLE>, load: T) -> (T, T) {
        let (kappa, tan_alpha) = (slip.ratio, slip.tan_angle());
        let sigma = kappa.hypot(tan_alpha);
        if sigma.val() == 0.0 {
            // F = N D C B σ + O(σ³): zero forces, with the slopes of that limit.
            let slope = load * (self.d * self.c * self.b);
            return (kappa * slope, -(tan_alpha * slope));
        }
        let bs = sigma * self.b;
        let f = load * self.d * ((bs - (bs - bs.atan()) * self.e).atan() * self.c).sin();
        (f * kappa / sigma, -f * tan_alpha / sigma)
    }
}

impl DugoffParams {
    fn validate(self) -> Result<Self> {
        check("mu", self.mu, Rule::NonNegative)?;
        check("Cx", self.cx, Rule::NonNegative)?;
        check("Cy", self.cy, Rule::NonNegative)?;
        Ok(self)
    }

    #[inline(always)]
    fn forces<T: Real, const ANGLE: bool>(&self, slip: &Slip<T, ANGLE>, load: T) -> (T, T) {
        let (kappa, tan_alpha) = (slip.ratio, slip.tan_angle());
        let nu = (kappa * self.cx).hypot(tan_alpha * self.cy);
        let f = if nu.val() == 0.0 {
            T::one()
        } else {
            let lambda = load * self.mu / (nu * 2.0);
            if lambda.val() < 1.0 {
                lambda * (T::cst(2.0) - lambda)
            } else {
                T::one()
            }
        };
        (kappa * self.cx * f, tan_alpha * -self.cy * f)
    }
}

impl LinearParams {
    fn validate(self) -> Result<Self> {
        check("Cx", self.cx, Rule::NonNegative)?;
        check("Cy", self.cy, Rule::NonNegative)?;
        Ok(self)
    }

    #[inline(always)]
    fn forces<T: Real, const ANGLE: bool>(&self, slip: &mut Slip<T, ANGLE>) -> (T, T) {
        (slip.ratio * self.cx, slip.angle() * -self.cy)
    }
}

impl TractionModel {
    fn validate(self) -> Result<Self> {
        Ok(match self {
            TractionModel::Table(p) => TractionModel::Table(p.validate()?),
            TractionModel::MagicFormula(p) => TractionModel::MagicFormula(p.validate()?),
            TractionModel::Dugoff(p) => TractionModel::Dugoff(p.validate()?),
            TractionModel::Linear(p) => TractionModel::Linear(p.validate()?),
        })
    }

    /// `(F_x, F_y)` for `slip` and the normal load.
    #[inline(always)]
    fn forces<T: Real, const ANGLE: bool>(&self, slip: &mut Slip<T, ANGLE>, load: T) -> (T, T) {
        match self {
            TractionModel::Table(p) => p.forces(slip, load),
            TractionModel::MagicFormula(p) => p.forces(slip, load),
            TractionModel::Dugoff(p) => p.forces(slip, load),
            TractionModel::Linear(p) => p.forces(slip),
        }
    }

    /// The model's name in the configuration (`table`, `magic_formula`, `dugoff`, `linear`).
    pub fn name(&self) -> &'static str {
        let index = match self {
            TractionModel::Table(_) => 0,
            TractionModel::MagicFormula(_) => 1,
            TractionModel::Dugoff(_) => 2,
            TractionModel::Linear(_) => 3,
        };
        TractionModel::catalogue()[index].0
    }

    /// The traction models by name, each with the names of its parameters, in the order they
    /// are declared: what serde's derive of [`TractionModel`] and of the parameter structs
    /// reads, taken from the lists it gives its "unknown model" and "unknown parameter" errors.
    pub fn catalogue() -> &'static [(&'static str, &'static [&'static str])] {
        static CATALOGUE: OnceLock<Vec<(&'static str, &'static [&'static str])>> = OnceLock::new();
        CATALOGUE.get_or_init(|| {
            let expected = |name: &str, params: &[(&str, f64)]| match Self::read(name, params) {
                Err(Problem::UnknownModel(e) | Problem::UnknownParameter(_, e)) => e,
                _ => &[],
            };
            // `""` is neither a model nor a parameter.
            expected("", &[])
                .iter()
                .map(|&name| (name, expected(name, &[("", 0.0)])))
                .collect()
        })
    }

    /// Reads the model `name` from its parameters (not validated).
    fn read(name: &str, params: &[(&str, f64)]) -> std::result::Result<TractionModel, Problem> {
        let entries = std::iter::once(("model", Entry::Name(name)))
            .chain(params.iter().map(|&(key, x)| (key, Entry::Number(x))));
        TractionModel::deserialize(MapDeserializer::new(entries))
    }

    /// The validated model `name` (`None`: not given) from the numbers of a surface table
    /// (without the [`COMMON_KEYS`]).
    fn from_table(name: Option<&str>, params: &[(&str, f64)]) -> Result<TractionModel> {
        let Some(name) = name else {
            let names: Vec<&str> = Self::catalogue().iter().map(|(n, _)| *n).collect();
            return Err(invalid(
                "surface.model",
                "(missing)",
                format!("give `model` (one of {}) or `preset`", names.join(", ")),
            ));
        };
        let model = Self::read(name, params).map_err(|problem| match problem {
            Problem::UnknownModel(allowed) => NaxleError::UnknownName {
                kind: "traction model".into(),
                name: name.into(),
                allowed: allowed.join(", "),
            },
            Problem::UnknownParameter(key, allowed) => {
                let value = params
                    .iter()
                    .find(|(k, _)| *k == key)
                    .map_or(f64::NAN, |p| p.1);
                invalid(
                    format!("surface.{key}"),
                    value,
                    format!(
                        "not a parameter of model `{name}` (its parameters: {})",
                        allowed.join(", ")
                    ),
                )
            }
            Problem::Missing(key) => invalid(
                format!("surface.{key}"),
                "(missing)",
                format!("required by model `{name}`"),
            ),
            Problem::Other(message) => NaxleError::Parse {
                source_name: "surface configuration".into(),
                message,
            },
        })?;
        model.validate()
    }
}

// ------------------------------------------------------------------------------------------
// Reading a model from a surface table: the table as serde sees it, and its problems kept
// apart (not flattened into a message) so that they become errors naming the parameter.

/// A value of the table a [`TractionModel`] is read from: the model's name, or a parameter.
#[derive(Clone, Copy)]
enum Entry<'a> {
    Name(&'a str),
    Number(f64),
}

impl<'de> IntoDeserializer<'de, Problem> for Entry<'_> {
    type Deserializer = Self;
    fn into_deserializer(self) -> Self {
        self
    }
}

impl<'de> Deserializer<'de> for Entry<'_> {
    type Error = Problem;
    fn deserialize_any<V: Visitor<'de>>(self, v: V) -> std::result::Result<V::Value, Problem> {
        match self {
            Entry::Name(s) => v.visit_str(s),
            Entry::Number(x) => v.visit_f64(x),
        }
    }
    fn deserialize_option<V: Visitor<'de>>(self, v: V) -> std::result::Result<V::Value, Problem> {
        v.visit_some(self)
    }
    serde::forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes byte_buf unit
        unit_struct newtype_struct seq tuple tuple_struct map struct enum identifier ignored_any
    }
}

/// What serde's derive found wrong reading a [`TractionModel`].
#[derive(Debug)]
enum Problem {
    /// An unknown model: the models.
    UnknownModel(&'static [&'static str]),
    /// A key that is not a parameter of the model, and the model's parameters.
    UnknownParameter(String, &'static [&'static str]),
    /// A required parameter not given.
    Missing(&'static str),
    /// Anything else.
    Other(String),
}

impl fmt::Display for Problem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{self:?}")
    }
}

impl std::error::Error for Problem {}

impl de::Error for Problem {
    fn custom<T: fmt::Display>(message: T) -> Self {
        Problem::Other(message.to_string())
    }
    fn unknown_variant(_name: &str, expected: &'static [&'static str]) -> Self {
        Problem::UnknownModel(expected)
    }
    fn unknown_field(name: &str, expected: &'static [&'static str]) -> Self {
        Problem::UnknownParameter(name.into(), expected)
    }
    fn missing_field(name: &'static str) -> Self {
        Problem::Missing(name)
    }
}

// ------------------------------------------------------------------------------------------
// The surface.

impl Surface {
    /// Validates a surface configuration: the table it stands for (its preset laid under it,
    /// [`SurfaceConfig::resolve`]) is read as the model it names, every parameter checked.
    pub fn new(config: &SurfaceConfig) -> Result<Surface> {
        let mut table = config.resolve()?;
        let [rolling_resistance, v_eps] = COMMON_KEYS;
        let rolling_resistance = table.params.remove(rolling_resistance).unwrap_or(0.0);
        let v_eps = table.params.remove(v_eps).unwrap_or(0.1);
        let params: Vec<(&str, f64)> = table.params.iter().map(|(k, x)| (k.as_str(), *x)).collect();
        let model = TractionModel::from_table(table.model.as_deref(), &params)?;
        if !(rolling_resistance.is_finite() && rolling_resistance >= 0.0) {
            return Err(invalid(
                "surface.rolling_resistance",
                rolling_resistance,
                "must be finite and >= 0",
            ));
        }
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

    /// The validated traction model.
    pub fn model(&self) -> &TractionModel {
        &self.model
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
        self.contact_impl::<true>(rho_dot, eta_dot, spin_rate, radius, normal_load)
    }

    /// [`Surface::contact`], for the right-hand side of the integrator: the slip angle is
    /// reported only where the forces need it (`NaN` otherwise).
    #[inline(always)]
    pub(crate) fn contact_rhs(
        &self,
        rho_dot: f64,
        eta_dot: f64,
        spin_rate: f64,
        radius: f64,
        normal_load: f64,
    ) -> Contact {
        self.contact_impl::<false>(rho_dot, eta_dot, spin_rate, radius, normal_load)
    }

    /// The contact; with `ANGLE` false the slip angle is computed only where the forces need it
    /// (see [`Slip`]).
    #[inline(always)]
    fn contact_impl<const ANGLE: bool>(
        &self,
        rho_dot: f64,
        eta_dot: f64,
        spin_rate: f64,
        radius: f64,
        normal_load: f64,
    ) -> Contact {
        let [slip_ratio, slip_angle, force_x, force_y, rolling_moment] =
            self.contact_generic::<f64, ANGLE>(rho_dot, eta_dot, spin_rate, radius, normal_load);
        Contact {
            slip_ratio,
            slip_angle,
            force_x,
            force_y,
            rolling_moment,
        }
    }

    /// The rolling speed `r θw'`, the slip ratio `κ = (r θw' − ρ') / max(|r θw'|, |ρ'|, v_ε)`
    /// and the lateral denominator `max(|ρ'|, v_ε)` (MODEL.md §8.2): the one definition.
    #[inline(always)]
    fn slip_parts<T: Real>(&self, rho_dot: T, spin_rate: T, radius: f64) -> (T, T, T) {
        let v_eps = T::cst(self.v_eps);
        let rolling = spin_rate * radius;
        let slip_velocity = rolling - rho_dot;
        let slip_ratio = slip_velocity / rolling.abs().max(rho_dot.abs()).max(v_eps);
        let den = rho_dot.abs().max(v_eps);
        (rolling, slip_ratio, den)
    }

    /// Number of switching functions of the contact law ([`Surface::switches`]).
    pub(crate) const N_SWITCHES: usize = 4;

    /// The switching functions of the contact law of one wheel (arguments as for
    /// [`Surface::contact`]) into `g` (at least [`Surface::N_SWITCHES`] long): continuous
    /// functions whose sign changes exactly where a branch of the law switches, for kink events
    /// (`integrate::events`). `g[0] = max(|r θw'|, |ρ'|) − v_ε` (where the slip ratio's
    /// denominator leaves `v_ε`), `g[1] = |ρ'| − v_ε` (the lateral one, `max(|ρ'|, v_ε)`); then
    /// the model's own: for `table`, `g[2] = |κ| − κ_p` and `g[3] = |η'| − tan α_p ·
    /// max(|ρ'|, v_ε)` (the saturations); for `dugoff`, `g[2] = μN − 2ν` (the `λ < 1` switch).
    /// Unused entries are 0 (a zero never counts as a sign change); the smooth models
    /// (`magic_formula`, `linear`) have only the first two. The switch `|r θw'| = |ρ'|` of the
    /// denominator's `max` (above `v_ε`) is left out on purpose: where `r θw'` and `ρ'` have
    /// the same sign `κ` is continuously differentiable across it (both branches have the
    /// slopes `±1/|ρ'|` there), and it is crossed at every sign change of the slip, which would
    /// cut steps for nothing. Where they have opposite signs (`|κ| = 2`, a wheel spinning
    /// against its travel) it is a kink, not described (the table is saturated there).
    pub(crate) fn switches(
        &self,
        rho_dot: f64,
        eta_dot: f64,
        spin_rate: f64,
        radius: f64,
        normal_load: f64,
        g: &mut [f64],
    ) {
        let Some(g) = g.get_mut(..Self::N_SWITCHES) else {
            return;
        };
        let (rolling, slip_ratio, den) = self.slip_parts(rho_dot, spin_rate, radius);
        let v_eps = self.v_eps;
        g[0] = rolling.abs().max(rho_dot.abs()) - v_eps;
        g[1] = rho_dot.abs() - v_eps;
        g[2] = 0.0;
        g[3] = 0.0;
        match &self.model {
            TractionModel::Table(p) => {
                g[2] = slip_ratio.abs() - p.lon_peak_slip;
                g[3] = eta_dot.abs() - p.lat_peak_tan * den;
            }
            TractionModel::Dugoff(p) => {
                let nu = (slip_ratio * p.cx).hypot(eta_dot / den * p.cy);
                g[2] = normal_load * p.mu - 2.0 * nu;
            }
            TractionModel::MagicFormula(_) | TractionModel::Linear(_) => {}
        }
    }

    /// The contact law over any scalar: `[κ, α, F_x, F_y, M]`.
    #[inline(always)]
    fn contact_generic<T: Real, const ANGLE: bool>(
        &self,
        rho_dot: T,
        eta_dot: T,
        spin_rate: T,
        radius: f64,
        normal_load: T,
    ) -> [T; 5] {
        let (rolling, slip_ratio, den) = self.slip_parts(rho_dot, spin_rate, radius);
        let mut slip = Slip::<T, ANGLE> {
            ratio: slip_ratio,
            eta_dot,
            den,
            angle: if ANGLE {
                eta_dot.atan2(den)
            } else {
                T::cst(f64::NAN)
            },
        };
        let (force_x, force_y) = self.model.forces(&mut slip, normal_load);
        let rolling_moment =
            normal_load * -self.rolling_resistance * radius * (rolling / self.v_eps).tanh();
        [slip_ratio, slip.angle, force_x, force_y, rolling_moment]
    }

    /// [`Surface::contact_rhs`] and the exact partial derivatives of `(F_x, F_y, M)` (rows) with
    /// respect to `(ρ', η', θw', N)` (columns), from the same force law with dual numbers. At a
    /// kink (the table's saturation, the `max` of the slip ratio's denominator) the derivative is
    /// that of the branch the right-hand side takes there.
    #[inline]
    pub(crate) fn contact_partials(
        &self,
        rho_dot: f64,
        eta_dot: f64,
        spin_rate: f64,
        radius: f64,
        normal_load: f64,
    ) -> ContactPartials {
        let [ratio, angle, fx, fy, m] = self.contact_generic::<Dual<4>, false>(
            Dual::var(rho_dot, 0),
            Dual::var(eta_dot, 1),
            Dual::var(spin_rate, 2),
            radius,
            Dual::var(normal_load, 3),
        );
        ContactPartials {
            contact: Contact {
                slip_ratio: ratio.v,
                slip_angle: angle.v,
                force_x: fx.v,
                force_y: fy.v,
                rolling_moment: m.v,
            },
            d: [fx.d, fy.d, m.d],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn catalogue_is_the_models_and_their_parameters() {
        let expected: &[(&str, &[&str])] = &[
            (
                "table",
                &[
                    "lon_peak",
                    "lon_peak_slip",
                    "lat_peak",
                    "lat_peak_angle_deg",
                    "reference_load",
                ],
            ),
            ("magic_formula", &["B", "C", "D", "E"]),
            ("dugoff", &["mu", "Cx", "Cy"]),
            ("linear", &["Cx", "Cy"]),
        ];
        assert_eq!(TractionModel::catalogue(), expected);
        for (name, params) in expected {
            let mut table = serde_json::json!({ "model": name });
            for p in *params {
                table[p] = 1.0.into();
            }
            let s = Surface::new(&SurfaceConfig::from_json_value(table).unwrap()).unwrap();
            assert_eq!(s.model().name(), *name);
        }
    }

    #[test]
    fn a_model_serializes_as_its_table() {
        for (name, _) in SURFACE_PRESETS {
            let s = Surface::preset(name).unwrap();
            let json = serde_json::to_value(s.model()).unwrap();
            assert_eq!(json["model"], s.model().name());
            let back: TractionModel = serde_json::from_value(json).unwrap();
            assert_eq!(back.validate().unwrap(), *s.model());
        }
    }

    /// The force laws at a few points, against MODEL.md §8.3 written out.
    #[test]
    fn force_laws() {
        let surface = |v: serde_json::Value| {
            Surface::new(&SurfaceConfig::from_json_value(v).unwrap()).unwrap()
        };
        let (rho, eta, spin, r, load) = (0.5, 0.03, 12.0, 0.05, 20.0);
        let kappa = (r * spin - rho) / (r * spin);
        let alpha = f64::atan2(eta, rho);
        let table = surface(serde_json::json!({"model": "table", "lon_peak": 30.0,
            "lat_peak": 10.0, "reference_load": 25.0}));
        let c = table.contact(rho, eta, spin, r, load);
        assert_eq!((c.slip_ratio, c.slip_angle), (kappa, alpha));
        let scale = load / 25.0;
        assert!((c.force_x - scale * 30.0 * (kappa / 0.4).clamp(-1.0, 1.0)).abs() < 1e-12);
        let fy = -scale * 10.0 * (alpha / 10f64.to_radians()).clamp(-1.0, 1.0);
        assert!((c.force_y - fy).abs() < 1e-12);
        let linear = surface(serde_json::json!({"model": "linear", "Cx": 300.0, "Cy": 200.0}));
        let c = linear.contact(rho, eta, spin, r, load);
        assert_eq!((c.force_x, c.force_y), (300.0 * kappa, -200.0 * alpha));
        let dugoff = surface(
            serde_json::json!({"model": "dugoff", "mu": 0.2, "Cx": 3000.0,
            "Cy": 2000.0}),
        );
        let c = dugoff.contact(rho, eta, spin, r, load);
        let (tx, ty) = (3000.0 * kappa, 2000.0 * alpha.tan());
        let lambda = 0.2 * load / (2.0 * tx.hypot(ty));
        assert!(lambda < 1.0);
        let f = lambda * (2.0 - lambda);
        assert!((c.force_x - tx * f).abs() < 1e-9 && (c.force_y + ty * f).abs() < 1e-9);
        let mf = Surface::preset("dry_asphalt").unwrap();
        let c = mf.contact(rho, eta, spin, r, load);
        let sigma = kappa.hypot(alpha.tan());
        let bs = 10.0 * sigma;
        let f = load * (1.9 * (bs - 0.97 * (bs - bs.atan())).atan()).sin();
        assert!((c.force_x - f * kappa / sigma).abs() < 1e-9);
        assert!((c.force_y + f * alpha.tan() / sigma).abs() < 1e-9);
        assert_eq!(mf.contact(0.5, 0.0, 10.0, r, load).force_x, 0.0);
        // The rolling moment of every model.
        let m = -0.015 * load * r * (r * spin / 0.1).tanh();
        assert_eq!(c.rolling_moment, m);
    }
}
