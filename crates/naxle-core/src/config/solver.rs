//! Solver settings as written in a configuration (`[solver]`), the one home of every solver
//! option of every front end.
//!
//! [`SolverSettings`] is the schema (serde, with the defaults of [`SolverSettings::default`]),
//! [`SolverSettings::validate`] the one check, [`SolverSettings::integrator`] the one mapping
//! onto the integrators of [`crate::integrate`], and [`SOLVER_OPTIONS`] the list of the options
//! (name, unit, meaning) from which the front ends (CLI flags, Python keyword arguments, sweep
//! keys, the documentation) take theirs. A front end converts what the user gave into a
//! `SolverSettings` and calls `validate()`; it writes no default and no rule of its own.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize, Serializer};
use serde_json::Value;

use crate::error::{invalid, NaxleError, Result};
use crate::integrate::{
    Dopri5, Integrator, Observer, OdeSystem, Rk4, Rodas, Rosenbrock, Scheme, SolverConfig,
    SolverError, Stats, Tolerance,
};

/// Integration method.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(try_from = "String")]
pub enum Method {
    /// Adaptive Dormand–Prince 5(4).
    #[default]
    Rk45,
    /// Fixed-step classical Runge–Kutta 4 (step `dt`), for real-time loops.
    Rk4,
    /// Fixed-step, L-stable, linearly implicit Rosenbrock method ROS2 of order 2 (step `dt`),
    /// for stiff runs at a fixed step of milliseconds (real-time and reinforcement learning).
    Implicit,
    /// Fixed-step linearly implicit Euler method, order 1, L-stable and strongly damping (step
    /// `dt`): the robust choice at steps of 5–20 ms (reinforcement learning).
    ImplicitEuler,
    /// Adaptive, L-stable Rosenbrock method RODAS4 (order 4, embedded order 3; `rtol`, `atol`,
    /// `h0`, `h_max`), with the analytic Jacobian: steps set by the accuracy, not by the stiff
    /// modes ([`crate::integrate::Rodas`]).
    Rodas,
}

impl Method {
    /// Every method, in the order the error messages list them.
    pub const ALL: [Method; 5] = [
        Method::Rk45,
        Method::Rk4,
        Method::Implicit,
        Method::ImplicitEuler,
        Method::Rodas,
    ];

    /// The name in configurations, on the command line and in Python (`rk45`, `rk4`,
    /// `implicit`, `implicit_euler`, `rodas`).
    pub fn name(self) -> &'static str {
        match self {
            Method::Rk45 => "rk45",
            Method::Rk4 => "rk4",
            Method::Implicit => "implicit",
            Method::ImplicitEuler => "implicit_euler",
            Method::Rodas => "rodas",
        }
    }

    /// Whether the method steps with the fixed step `dt` (all but RK45 and RODAS) rather than
    /// adaptively.
    pub fn is_fixed_step(self) -> bool {
        !matches!(self, Method::Rk45 | Method::Rodas)
    }
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The one parser of method names (configurations, `--method`, Python's `method=`).
impl FromStr for Method {
    type Err = NaxleError;

    fn from_str(s: &str) -> Result<Method> {
        Method::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| NaxleError::UnknownName {
                kind: "method".into(),
                name: s.into(),
                allowed: Method::ALL.map(Method::name).join(", "),
            })
    }
}

impl TryFrom<String> for Method {
    type Error = NaxleError;

    fn try_from(s: String) -> Result<Method> {
        s.parse()
    }
}

impl Serialize for Method {
    fn serialize<S: Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

/// Solver settings as written in a scenario's `[solver]` table; a missing field takes its value
/// from [`SolverSettings::default`] (the one place the defaults are written). The options are
/// described in [`SOLVER_OPTIONS`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SolverSettings {
    /// `rk45` (default), `rk4`, `implicit`, `implicit_euler` or `rodas`.
    pub method: Method,
    /// Relative tolerance of the adaptive methods, RK45 and RODAS (default 1e-6).
    pub rtol: f64,
    /// Absolute tolerance of the adaptive methods (default 1e-9).
    pub atol: f64,
    /// Step of the fixed-step methods (`rk4`, `implicit`, `implicit_euler`) [s] (default 1e-4).
    pub dt: f64,
    /// Output period [s] (default 1e-3); the end time is always included.
    pub dt_out: f64,
    /// Largest number of attempted steps (default 10 000 000).
    pub max_steps: u64,
    /// Largest step of RK45 and RODAS [s] (default unbounded).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub h_max: Option<f64>,
    /// First step of RK45 and RODAS [s] (default: automatic; Hairer's for RK45).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub h0: Option<f64>,
    /// Kink events (`[solver] events = true`, default `false`; RK45 and RODAS): the adaptive
    /// methods end their steps just past every kink of the right-hand side (the traction table's saturations, the slip
    /// ratio's `max`, `N = 0`, the dead zone's edges; [`crate::integrate::events`]), so that no
    /// step straddles one. Not yet in [`SOLVER_OPTIONS`] (no command-line flag or Python
    /// keyword; it needs a boolean option kind there), and serialized only when on, so that
    /// the settings of a run without it are unchanged.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub events: bool,
}

impl Default for SolverSettings {
    fn default() -> Self {
        SolverSettings {
            method: Method::Rk45,
            rtol: 1e-6,
            atol: 1e-9,
            dt: 1e-4,
            dt_out: 1e-3,
            max_steps: 10_000_000,
            h_max: None,
            h0: None,
            events: false,
        }
    }
}

/// One solver option, as every front end names it: the `[solver]` key of a scenario file, the
/// sweep path `solver.<name>`, the keyword argument of `naxle.simulate` and the key of a
/// `simulate_many` job, and the flag `--<name>` of `naxle run` (with `-` for `_`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SolverOption {
    /// The field of [`SolverSettings`].
    pub name: &'static str,
    /// The value's type in a configuration: `string`, `number` or `integer`.
    pub kind: &'static str,
    /// Unit (empty for none).
    pub unit: &'static str,
    /// What an absent value means, for an option without a default value (empty otherwise).
    pub unset: &'static str,
    /// One line: what it does and its rule.
    pub doc: &'static str,
}

impl SolverOption {
    /// The default, as the JSON value of [`SolverSettings::default`] (`null` for an option
    /// that is unset by default, see [`SolverOption::unset`]).
    pub fn default_value(&self) -> Value {
        SolverSettings::default().get(self.name)
    }

    /// The command-line flag, e.g. `--h-max`.
    pub fn flag(&self) -> String {
        format!("--{}", self.name.replace('_', "-"))
    }
}

/// Every solver option, in the order the documentation lists them. A test checks that these are
/// exactly the fields of [`SolverSettings`].
pub const SOLVER_OPTIONS: &[SolverOption] = &[
    SolverOption {
        name: "method",
        kind: "string",
        unit: "",
        unset: "",
        doc: "integration method: `rk45` (adaptive Dormand–Prince 5(4), error-controlled), \
              `rk4` (fixed-step classical Runge–Kutta 4; its stability limit is 0.1–0.8 ms on \
              the paper robot, by surface, and a larger `dt` is warned about), `implicit` (fixed-step L-stable Rosenbrock ROS2 of order 2, \
              accurate at steps up to about 2 ms), `implicit_euler` (fixed-step linearly \
              implicit Euler, order 1, strongly damping: robust at steps of 5–20 ms, for \
              reinforcement learning) or `rodas` (adaptive L-stable Rosenbrock RODAS4 of order 4 \
              with the analytic Jacobian, error-controlled: its step follows the accuracy, not \
              the stiff modes; use it with `rtol` 1e-3–1e-4, where it is up to 9× faster than \
              RK45 at pose errors ≤ 1 mm, while at 1e-6 and tighter RK45 is faster)",
    },
    SolverOption {
        name: "rtol",
        kind: "number",
        unit: "",
        unset: "",
        doc: "relative tolerance of RK45 and RODAS; finite, > 0 (ignored by the fixed-step \
              methods)",
    },
    SolverOption {
        name: "atol",
        kind: "number",
        unit: "",
        unset: "",
        doc: "absolute tolerance of RK45 and RODAS; finite, ≥ 0 (ignored by the fixed-step \
              methods)",
    },
    SolverOption {
        name: "h0",
        kind: "number",
        unit: "s",
        unset: "automatic",
        doc: "first step of RK45 and RODAS; finite, > 0, capped by `h_max`. Omit it for an \
              automatic initial step (ignored by the fixed-step methods)",
    },
    SolverOption {
        name: "h_max",
        kind: "number",
        unit: "s",
        unset: "unbounded",
        doc: "largest step of RK45 and RODAS; > 0. Omit it for no limit (ignored by the \
              fixed-step methods)",
    },
    SolverOption {
        name: "dt",
        kind: "number",
        unit: "s",
        unset: "",
        doc: "step of the fixed-step methods `rk4`, `implicit` and `implicit_euler`; finite, > 0 \
              (ignored by RK45 and RODAS)",
    },
    SolverOption {
        name: "max_steps",
        kind: "integer",
        unit: "",
        unset: "",
        doc: "largest number of integrator steps (accepted and rejected); ≥ 1. A run that needs \
              more stops with an error",
    },
    SolverOption {
        name: "dt_out",
        kind: "number",
        unit: "s",
        unset: "",
        doc: "output period; finite, > 0. Samples are taken on the grid `0, dt_out, 2 dt_out, …` \
              by dense output (steps are never shortened for it), and the end time is always \
              included",
    },
];

/// A value of a solver option as a front end reads it from its own arguments (a Python keyword
/// argument, a job key), of the option's [`SolverOption::kind`].
#[derive(Clone, Debug, PartialEq)]
pub enum OptionValue {
    /// For a `number` option: any `f64`, NaN and infinities included ([`SolverSettings::validate`]
    /// judges them, as for a file).
    Number(f64),
    /// For an `integer` option.
    Integer(i64),
    /// For a `string` option.
    Text(String),
}

impl SolverSettings {
    /// Sets option `name` (one of [`SOLVER_OPTIONS`]) to `value`, through the deserializer of a
    /// `[solver]` table, so that a front end converts exactly as a file does (a method name is
    /// parsed by [`Method`]'s one parser). The value is not range-checked here (see
    /// [`SolverSettings::validate`]).
    ///
    /// # Errors
    /// [`NaxleError::UnknownName`] for a name that is not an option (the message lists them);
    /// [`NaxleError::InvalidParameter`] naming `solver.<name>` for a value of the wrong kind or
    /// an unknown method.
    pub fn set(&mut self, name: &str, value: OptionValue) -> Result<()> {
        if !SOLVER_OPTIONS.iter().any(|o| o.name == name) {
            return Err(NaxleError::UnknownName {
                kind: "solver option".into(),
                name: name.into(),
                allowed: SOLVER_OPTIONS
                    .iter()
                    .map(|o| o.name)
                    .collect::<Vec<_>>()
                    .join(", "),
            });
        }
        let (shown, item) = match value {
            OptionValue::Number(x) => (x.to_string(), toml::Value::Float(x)),
            OptionValue::Integer(n) => (n.to_string(), toml::Value::Integer(n)),
            OptionValue::Text(s) => (format!("{s:?}"), toml::Value::String(s)),
        };
        // TOML's value model (unlike JSON's) holds every f64, NaN and infinities included.
        let mut table = toml::Table::try_from(&*self).map_err(|e| NaxleError::Parse {
            source_name: "the solver settings".into(),
            message: e.to_string(),
        })?;
        table.insert(name.to_owned(), item);
        *self = table
            .try_into()
            .map_err(|e: toml::de::Error| invalid(format!("solver.{name}"), shown, e.message()))?;
        Ok(())
    }

    /// Checks every setting; the error names the field (`solver.rtol`, …), its value and the rule.
    /// Every front end calls this (through [`crate::ScenarioConfig::build`] or
    /// [`crate::simulate::run`]); none has rules of its own.
    pub fn validate(&self) -> Result<()> {
        let pos = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(invalid(
                    format!("solver.{name}"),
                    v,
                    "must be finite and > 0",
                ))
            }
        };
        pos("rtol", self.rtol)?;
        if !(self.atol.is_finite() && self.atol >= 0.0) {
            return Err(invalid("solver.atol", self.atol, "must be finite and >= 0"));
        }
        pos("dt", self.dt)?;
        pos("dt_out", self.dt_out)?;
        if self.max_steps == 0 {
            return Err(invalid("solver.max_steps", 0, "must be >= 1"));
        }
        if let Some(h) = self.h_max {
            if h.is_nan() || h <= 0.0 {
                return Err(invalid("solver.h_max", h, "must be > 0"));
            }
        }
        if let Some(h) = self.h0 {
            pos("h0", h)?;
        }
        if self.events && !matches!(self.method, Method::Rk45 | Method::Rodas) {
            return Err(invalid(
                "solver.events",
                self.events,
                format!(
                    "kink events are supported by the adaptive methods rk45 and rodas only, not \
                     `{}`",
                    self.method
                ),
            ));
        }
        Ok(())
    }

    /// The settings as a JSON object (absent optional fields left out).
    pub fn to_json_value(&self) -> Value {
        serde_json::to_value(self).unwrap_or(Value::Null)
    }

    /// The JSON value of option `name` (`null` for an unset optional field or an unknown name).
    pub fn get(&self, name: &str) -> Value {
        self.to_json_value()
            .get(name)
            .cloned()
            .unwrap_or(Value::Null)
    }

    /// Settings from a JSON object of options (absent ones take their defaults), as given by a
    /// front end that collects them from its own arguments. Unknown keys and values of the wrong
    /// type are errors naming the key; the values are not range-checked here (see
    /// [`SolverSettings::validate`]). `source_name` says where they came from in errors.
    pub fn from_json_value(value: Value, source_name: &str) -> Result<SolverSettings> {
        super::from_json(&value, source_name, "")
    }

    /// The step-size controller of RK45 for these settings: `rtol`, `atol`, `h0`, `h_max` and
    /// `max_steps`; the controller's other constants keep the defaults of [`SolverConfig`].
    pub fn dopri5_config(&self) -> SolverConfig {
        SolverConfig {
            rtol: self.rtol,
            atol: Tolerance::Scalar(self.atol),
            h_init: self.h0,
            h_max: self.h_max.unwrap_or(f64::INFINITY),
            max_steps: self.max_steps,
            events: self.events,
            ..SolverConfig::default()
        }
    }

    /// The integrator these settings select, for a system of dimension `dim`: the one mapping
    /// from settings to an integrator. The fixed-step methods use `dt` and `max_steps`; RK45 uses
    /// [`SolverSettings::dopri5_config`].
    ///
    /// # Errors
    /// [`SolverError::InvalidConfig`] for settings the integrator rejects (not possible after
    /// [`SolverSettings::validate`], except for `dim == 0`).
    pub fn integrator(&self, dim: usize) -> std::result::Result<MethodIntegrator, SolverError> {
        Ok(match self.method {
            Method::Rk45 => MethodIntegrator::Rk45(Dopri5::new(dim, self.dopri5_config())?),
            Method::Rk4 => {
                MethodIntegrator::Rk4(Rk4::with_max_steps(dim, self.dt, self.max_steps)?)
            }
            Method::Implicit => MethodIntegrator::Implicit(Rosenbrock::with_max_steps(
                Scheme::Ros2,
                dim,
                self.dt,
                self.max_steps,
            )?),
            Method::ImplicitEuler => MethodIntegrator::Implicit(Rosenbrock::with_max_steps(
                Scheme::Euler,
                dim,
                self.dt,
                self.max_steps,
            )?),
            Method::Rodas => MethodIntegrator::Rodas(Rodas::new(dim, self.dopri5_config())?),
        })
    }
}

/// The integrator of a [`Method`], built by [`SolverSettings::integrator`]. It dispatches once
/// per [`Integrator::integrate`] call (one segment of a run), not per step.
#[derive(Clone, Debug)]
// One value per run, on the driver's stack: boxing the larger variant would save nothing.
#[allow(clippy::large_enum_variant)]
pub enum MethodIntegrator {
    /// Adaptive Dormand–Prince 5(4).
    Rk45(Dopri5),
    /// Fixed-step Runge–Kutta 4.
    Rk4(Rk4),
    /// Fixed-step linearly implicit: ROS2 or Euler.
    Implicit(Rosenbrock),
    /// Adaptive Rosenbrock RODAS4.
    Rodas(Rodas),
}

impl MethodIntegrator {
    /// Resets the statistics, and with them the step budget.
    pub fn reset_stats(&mut self) {
        match self {
            MethodIntegrator::Rk45(i) => i.reset_stats(),
            MethodIntegrator::Rk4(i) => i.reset_stats(),
            MethodIntegrator::Implicit(i) => i.reset_stats(),
            MethodIntegrator::Rodas(i) => i.reset_stats(),
        }
    }
}

impl Integrator for MethodIntegrator {
    fn integrate<S: OdeSystem + ?Sized, O: Observer + ?Sized>(
        &mut self,
        sys: &mut S,
        t0: f64,
        t1: f64,
        y: &mut [f64],
        obs: &mut O,
    ) -> std::result::Result<(), SolverError> {
        match self {
            MethodIntegrator::Rk45(i) => i.integrate(sys, t0, t1, y, obs),
            MethodIntegrator::Rk4(i) => i.integrate(sys, t0, t1, y, obs),
            MethodIntegrator::Implicit(i) => i.integrate(sys, t0, t1, y, obs),
            MethodIntegrator::Rodas(i) => i.integrate(sys, t0, t1, y, obs),
        }
    }

    fn restart(&mut self) {
        match self {
            MethodIntegrator::Rk45(i) => i.restart(),
            MethodIntegrator::Rk4(i) => i.restart(),
            MethodIntegrator::Implicit(i) => i.restart(),
            MethodIntegrator::Rodas(i) => i.restart(),
        }
    }

    fn stats(&self) -> Stats {
        match self {
            MethodIntegrator::Rk45(i) => i.stats(),
            MethodIntegrator::Rk4(i) => i.stats(),
            MethodIntegrator::Implicit(i) => i.stats(),
            MethodIntegrator::Rodas(i) => i.stats(),
        }
    }

    fn dim(&self) -> usize {
        match self {
            MethodIntegrator::Rk45(i) => i.dim(),
            MethodIntegrator::Rk4(i) => i.dim(),
            MethodIntegrator::Implicit(i) => i.dim(),
            MethodIntegrator::Rodas(i) => i.dim(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    /// A non-default, valid value of every option.
    fn other_value(name: &str) -> Value {
        match name {
            "method" => json!("rk4"),
            "rtol" => json!(1e-8),
            "atol" => json!(1e-12),
            "h0" => json!(1e-5),
            "h_max" => json!(0.01),
            "dt" => json!(2e-4),
            "max_steps" => json!(1000),
            "dt_out" => json!(0.01),
            other => panic!("no test value for solver option `{other}`: add one"),
        }
    }

    /// `events` is read from a `[solver]` table, reaches the integrator's configuration, is
    /// serialized only when on, and is refused, naming the field, for the fixed-step methods.
    #[test]
    fn events_are_a_setting_of_rk45() {
        let s: SolverSettings = toml::from_str("events = true").unwrap();
        assert!(s.events && s.dopri5_config().events);
        s.validate().unwrap();
        assert_eq!(s.to_json_value()["events"], json!(true));
        assert!(SolverSettings::default()
            .to_json_value()
            .get("events")
            .is_none());
        assert!(!SolverSettings::default().dopri5_config().events);
        for method in ["rk4", "implicit", "implicit_euler"] {
            let s: SolverSettings =
                toml::from_str(&format!("events = true\nmethod = \"{method}\"")).unwrap();
            let e = s.validate().unwrap_err().to_string();
            assert!(
                e.contains("solver.events") && e.contains(method),
                "{method}: {e}"
            );
        }
        let rodas: SolverSettings = toml::from_str("events = true\nmethod = \"rodas\"").unwrap();
        rodas.validate().unwrap();
        assert!(rodas.dopri5_config().events);
        let e = toml::from_str::<SolverSettings>("events = 1").unwrap_err();
        assert!(e.to_string().contains("events"), "{e}");
    }

    #[test]
    fn the_option_list_is_the_struct() {
        let names: Vec<&str> = SOLVER_OPTIONS.iter().map(|o| o.name).collect();
        let mut sorted = names.clone();
        sorted.sort_unstable();
        sorted.dedup();
        assert_eq!(sorted.len(), names.len(), "duplicate names in {names:?}");
        // Every listed name is a field: setting it alone changes the settings.
        for o in SOLVER_OPTIONS {
            let s = SolverSettings::from_json_value(json!({ o.name: other_value(o.name) }), "test")
                .unwrap_or_else(|e| panic!("{}: {e}", o.name));
            assert_ne!(s, SolverSettings::default(), "{}", o.name);
            assert_eq!(s.get(o.name), other_value(o.name), "{}", o.name);
            s.validate().unwrap_or_else(|e| panic!("{}: {e}", o.name));
            assert!(
                ["string", "number", "integer"].contains(&o.kind),
                "{}",
                o.name
            );
            assert!(!o.doc.is_empty());
        }
        // The struct has no other field: all of them set, every field is listed.
        let all: serde_json::Map<String, Value> = SOLVER_OPTIONS
            .iter()
            .map(|o| (o.name.to_owned(), other_value(o.name)))
            .collect();
        let s = SolverSettings::from_json_value(Value::Object(all), "test").unwrap();
        let fields = s.to_json_value();
        let mut keys: Vec<&str> = fields
            .as_object()
            .unwrap()
            .keys()
            .map(|k| k.as_str())
            .collect();
        keys.sort_unstable();
        assert_eq!(keys, sorted);
        // The defaults: `null` exactly for the options with an `unset` meaning.
        for o in SOLVER_OPTIONS {
            assert_eq!(
                o.default_value().is_null(),
                !o.unset.is_empty(),
                "{}",
                o.name
            );
        }
        let d = SolverSettings::default().to_json_value();
        for (k, v) in d.as_object().unwrap() {
            let o = SOLVER_OPTIONS.iter().find(|o| o.name == k).unwrap();
            assert_eq!(&o.default_value(), v);
        }
        // An empty table is the default.
        assert_eq!(
            SolverSettings::from_json_value(json!({}), "test").unwrap(),
            SolverSettings::default()
        );
    }

    #[test]
    fn unknown_options_and_methods_are_named() {
        let e = SolverSettings::from_json_value(json!({"rtoll": 1e-3}), "test").unwrap_err();
        assert!(e.to_string().contains("unknown field `rtoll`"), "{e}");
        let e = "euler".parse::<Method>().unwrap_err();
        assert_eq!(
            e.to_string(),
            "unknown method `euler`; expected one of: rk45, rk4, implicit, implicit_euler, rodas"
        );
        let e = SolverSettings::from_json_value(json!({"method": "euler"}), "test").unwrap_err();
        assert!(
            e.to_string().contains(
                "unknown method `euler`; expected one of: rk45, rk4, implicit, implicit_euler"
            ),
            "{e}"
        );
        for m in Method::ALL {
            assert_eq!(m.name().parse::<Method>().unwrap(), m);
            assert_eq!(serde_json::to_value(m).unwrap(), json!(m.name()));
        }
    }

    #[test]
    fn set_converts_like_a_file() {
        for o in SOLVER_OPTIONS {
            let value = match other_value(o.name) {
                Value::String(t) => OptionValue::Text(t),
                Value::Number(n) if o.kind == "integer" => {
                    OptionValue::Integer(n.as_i64().unwrap())
                }
                Value::Number(n) => OptionValue::Number(n.as_f64().unwrap()),
                v => panic!("{v}"),
            };
            let mut s = SolverSettings::default();
            s.set(o.name, value)
                .unwrap_or_else(|e| panic!("{}: {e}", o.name));
            let from_file =
                SolverSettings::from_json_value(json!({ o.name: other_value(o.name) }), "test")
                    .unwrap();
            assert_eq!(s, from_file, "{}", o.name);
        }
        let mut s = SolverSettings::default();
        s.set("rtol", OptionValue::Number(f64::NAN)).unwrap();
        let e = s.validate().unwrap_err().to_string();
        assert_eq!(
            e,
            "invalid parameter `solver.rtol` = NaN: must be finite and > 0"
        );
        s.set("h_max", OptionValue::Number(f64::INFINITY)).unwrap();
        assert_eq!(s.h_max, Some(f64::INFINITY));
        let e = s
            .set("method", OptionValue::Text("euler".into()))
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("invalid parameter `solver.method` = \"euler\"")
                && e.contains(
                    "unknown method `euler`; expected one of: rk45, rk4, implicit, implicit_euler"
                ),
            "{e}"
        );
        let e = s.set("max_steps", OptionValue::Integer(-1)).unwrap_err();
        assert!(e.to_string().contains("solver.max_steps"), "{e}");
        let e = s
            .set("rtol", OptionValue::Text("small".into()))
            .unwrap_err();
        assert!(e.to_string().contains("solver.rtol"), "{e}");
        let e = s.set("rtoll", OptionValue::Number(1.0)).unwrap_err();
        assert!(
            e.to_string()
                .contains("unknown solver option `rtoll`; expected one of: method, rtol"),
            "{e}"
        );
    }

    #[test]
    fn validate_names_the_field_and_value() {
        let cases: [(&str, Value, &str); 9] = [
            ("rtol", json!(0.0), "must be finite and > 0"),
            ("rtol", json!(-1.0), "must be finite and > 0"),
            ("atol", json!(-1e-9), "must be finite and >= 0"),
            ("dt", json!(0.0), "must be finite and > 0"),
            ("dt_out", json!(-0.1), "must be finite and > 0"),
            ("max_steps", json!(0), "must be >= 1"),
            ("h_max", json!(0.0), "must be > 0"),
            ("h0", json!(0.0), "must be finite and > 0"),
            ("h0", json!(-1e-3), "must be finite and > 0"),
        ];
        for (name, value, rule) in cases {
            let s = SolverSettings::from_json_value(json!({ name: value }), "test").unwrap();
            let e = s.validate().unwrap_err().to_string();
            assert!(
                e.starts_with(&format!("invalid parameter `solver.{name}` = "))
                    && e.ends_with(rule),
                "{name}: {e}"
            );
        }
        let mut s = SolverSettings {
            h_max: Some(f64::INFINITY),
            ..SolverSettings::default()
        };
        s.validate().unwrap();
        s.h0 = Some(f64::INFINITY);
        assert!(s.validate().is_err());
    }

    #[test]
    fn the_integrator_gets_every_setting() {
        let s = SolverSettings {
            rtol: 1e-7,
            atol: 1e-10,
            h0: Some(1e-4),
            h_max: Some(0.5),
            max_steps: 77,
            ..SolverSettings::default()
        };
        let c = s.dopri5_config();
        assert_eq!(
            (c.rtol, c.atol, c.h_init, c.h_max, c.max_steps),
            (1e-7, Tolerance::Scalar(1e-10), Some(1e-4), 0.5, 77)
        );
        let d = SolverSettings::default().dopri5_config();
        assert_eq!((d.h_init, d.h_max), (None, f64::INFINITY));
        assert!(matches!(s.integrator(3), Ok(MethodIntegrator::Rk45(_))));
        let rk4 = SolverSettings {
            method: Method::Rk4,
            dt: 0.02,
            ..s
        };
        match rk4.integrator(3) {
            Ok(MethodIntegrator::Rk4(i)) => assert_eq!(i.dt(), 0.02),
            other => panic!("{other:?}"),
        }
    }
}
