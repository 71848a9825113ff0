//! Solver settings as written in a configuration (`[solver]`), the one home of every solver
//! option of every front end.

use serde::{Deserialize, Serialize};

use crate::error::{invalid, Result};

/// Integration method.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Adaptive Dormand–Prince 5(4).
    #[default]
    Rk45,
    /// Fixed-step classical Runge–Kutta 4 (step `dt`), for real-time loops.
    Rk4,
}

fn default_rtol() -> f64 {
    1e-6
}
fn default_atol() -> f64 {
    1e-9
}
fn default_dt_out() -> f64 {
    1e-3
}
fn default_max_steps() -> u64 {
    10_000_000
}
fn default_rk4_dt() -> f64 {
    1e-4
}

/// Solver settings as written in a scenario's `[solver]` table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SolverSettings {
    /// `rk45` (default) or `rk4`.
    #[serde(default)]
    pub method: Method,
    /// Relative tolerance of RK45 (default 1e-6).
    #[serde(default = "default_rtol")]
    pub rtol: f64,
    /// Absolute tolerance of RK45 (default 1e-9).
    #[serde(default = "default_atol")]
    pub atol: f64,
    /// Step of RK4 [s] (default 1e-4).
    #[serde(default = "default_rk4_dt")]
    pub dt: f64,
    /// Output period [s] (default 1e-3); the end time is always included.
    #[serde(default = "default_dt_out")]
    pub dt_out: f64,
    /// Largest number of steps (default 10 000 000).
    #[serde(default = "default_max_steps")]
    pub max_steps: u64,
    /// Largest RK45 step [s] (default unbounded).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub h_max: Option<f64>,
}

impl Default for SolverSettings {
    fn default() -> Self {
        SolverSettings {
            method: Method::Rk45,
            rtol: default_rtol(),
            atol: default_atol(),
            dt: default_rk4_dt(),
            dt_out: default_dt_out(),
            max_steps: default_max_steps(),
            h_max: None,
        }
    }
}

impl SolverSettings {
    /// Checks every setting; the error names the field (`solver.rtol`, …), its value and the rule.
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
        Ok(())
    }
}
