//! Drive controllers that run inside the integration loop: a per-wheel speed PI
//! ([`WheelSpeedPi`]) and a twist controller ([`TwistController`]: commanded `(v, ω)` → wheel
//! rates by skid-steer kinematics with an ICR expansion factor, then the wheel PI). Both
//! implement [`Controller`]; run them with [`TorqueInput::Controller`](super::TorqueInput).
//! docs/control.md gives the equations, units and conventions.
//!
//! Their configurations ([`WheelSpeedPiConfig`], [`TwistConfig`]) are serde structs
//! (`deny_unknown_fields`) validated by `build`, whose errors name the field. [`DriveConfig`]
//! (tagged by `controller`) is the `[drive]` table of a scenario and the dict form of Python's
//! `simulate(torque=…)`; it builds a [`Drive`]: the controller with its control period.

use serde::{Deserialize, Serialize};

use super::input::{Controller, SetpointSchedule};
use crate::error::{invalid, Result};
use crate::model::Model;

fn check_gains(kp: f64, ki: f64, tau_max: f64) -> Result<()> {
    if !(kp.is_finite() && kp >= 0.0) {
        return Err(invalid("kp", kp, "must be finite and >= 0"));
    }
    if !(ki.is_finite() && ki >= 0.0) {
        return Err(invalid("ki", ki, "must be finite and >= 0"));
    }
    if !(tau_max.is_finite() && tau_max > 0.0) {
        return Err(invalid("tau_max", tau_max, "must be finite and > 0"));
    }
    Ok(())
}

/// The per-wheel PI law with conditional integration, shared by both controllers.
#[derive(Clone, Debug, PartialEq)]
struct PiCore {
    kp: f64,
    ki: f64,
    tau_max: f64,
    /// `∫ e dt` per wheel [rad].
    integral: Vec<f64>,
    /// Time of the previous tick.
    last_t: Option<f64>,
    /// Offset of the wheel spin rates `θw'_j` in `v`.
    spin: usize,
}

impl PiCore {
    fn new(model: &Model, kp: f64, ki: f64, tau_max: f64) -> PiCore {
        PiCore {
            kp,
            ki,
            tau_max,
            integral: vec![0.0; model.n_wheels],
            last_t: None,
            spin: model.v_layout.spin,
        }
    }

    /// One tick: `τ_j = sat(kp e_j + ki I_j)`, `e_j = ω*_j − θw'_j`; `I_j += e_j Δt` only when the
    /// output so obtained is not saturated or the error drives it back from the limit.
    fn update(&mut self, t: f64, v: &[f64], setpoint: &[f64], tau: &mut [f64]) {
        let dt = self.last_t.map_or(0.0, |t0| (t - t0).max(0.0));
        self.last_t = Some(t);
        for (j, out) in tau.iter_mut().enumerate() {
            let e = setpoint[j] - v[self.spin + j];
            let candidate = self.integral[j] + e * dt;
            let u = self.kp * e + self.ki * candidate;
            if u.abs() <= self.tau_max || e * u < 0.0 {
                self.integral[j] = candidate;
            }
            let u = self.kp * e + self.ki * self.integral[j];
            *out = u.clamp(-self.tau_max, self.tau_max);
        }
    }

    fn reset(&mut self) {
        self.integral.iter_mut().for_each(|x| *x = 0.0);
        self.last_t = None;
    }
}

/// Configuration of [`WheelSpeedPi`] (serde, unknown keys rejected).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WheelSpeedPiConfig {
    /// Proportional gain `k_p` [N·m·s/rad] (≥ 0).
    pub kp: f64,
    /// Integral gain `k_i` [N·m/rad] (≥ 0).
    pub ki: f64,
    /// Torque limit `τ_max` [N·m] (> 0): `|τ_j| ≤ τ_max`. With `motor.dc` the outputs are
    /// armature voltages and `τ_max` is a voltage limit [V] (`docs/control.md`).
    pub tau_max: f64,
    /// Control period [s] (> 0; default 0.001), used by [`DriveConfig`] (ignored by `build`).
    #[serde(default = "default_period")]
    pub period: f64,
    /// Wheel-rate set points `[(t_start, [ω*_0 … ω*_{W−1}]), …]` [s, rad/s], piecewise
    /// constant, `t_start` strictly increasing; zero before the first entry.
    pub schedule: Vec<(f64, Vec<f64>)>,
}

impl WheelSpeedPiConfig {
    /// Validates the configuration for `model` and builds the controller. Errors
    /// ([`crate::NaxleError::InvalidParameter`], `DimensionMismatch`, `NonFiniteInput`) name
    /// `kp`, `ki`, `tau_max` or `schedule[i]`.
    pub fn build(&self, model: &Model) -> Result<WheelSpeedPi> {
        check_gains(self.kp, self.ki, self.tau_max)?;
        let schedule =
            SetpointSchedule::new("schedule", "values", self.schedule.clone(), model.n_wheels)?;
        Ok(WheelSpeedPi {
            pi: PiCore::new(model, self.kp, self.ki, self.tau_max),
            schedule,
        })
    }
}

/// Per-wheel PI control of the wheel spin rates `θw'_j` (the entries `v[v_layout.spin + j]`):
/// `e_j = ω*_j(t) − θw'_j`, `τ_j = sat_{τ_max}(k_p e_j + k_i I_j)`, `I_j = ∫ e_j dt` (rectangle
/// rule over the control period) with **conditional integration** as anti-windup: `I_j` is
/// updated only if the output with the update is within `±τ_max`, or if the error drives the
/// output back from the limit. Built by [`WheelSpeedPiConfig::build`].
#[derive(Clone, Debug, PartialEq)]
pub struct WheelSpeedPi {
    pi: PiCore,
    schedule: SetpointSchedule,
}

impl WheelSpeedPi {
    /// The integrator states `I_j = ∫ e_j dt`, in rad.
    pub fn integral(&self) -> &[f64] {
        &self.pi.integral
    }

    /// The set-point schedule.
    pub fn schedule(&self) -> &SetpointSchedule {
        &self.schedule
    }

    /// Clears the integrators (before a new run).
    pub fn reset(&mut self) {
        self.pi.reset();
    }
}

impl Controller for WheelSpeedPi {
    fn torques(
        &mut self,
        t: f64,
        _q: &[f64],
        v: &[f64],
        tau: &mut [f64],
    ) -> std::result::Result<(), String> {
        self.pi.update(t, v, self.schedule.at(t), tau);
        Ok(())
    }
}

fn one() -> f64 {
    1.0
}

fn default_period() -> f64 {
    0.001
}

/// Configuration of [`TwistController`] (serde, unknown keys rejected).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TwistConfig {
    /// Proportional gain of the wheel PI `k_p` [N·m·s/rad] (≥ 0).
    pub kp: f64,
    /// Integral gain of the wheel PI `k_i` [N·m/rad] (≥ 0).
    pub ki: f64,
    /// Torque limit `τ_max` [N·m] (> 0; volts with `motor.dc`).
    pub tau_max: f64,
    /// ICR expansion factor `χ` (≥ 1; default 1: the kinematic track `2b`).
    #[serde(default = "one")]
    pub chi: f64,
    /// Control period [s] (> 0; default 0.001), used by [`DriveConfig`] (ignored by `build`).
    #[serde(default = "default_period")]
    pub period: f64,
    /// Commands `[(t_start, v, ω), …]` [s, m/s, rad/s]: forward speed and yaw rate, piecewise
    /// constant, `t_start` strictly increasing; zero before the first entry.
    pub schedule: Vec<(f64, f64, f64)>,
}

impl TwistConfig {
    /// Validates the configuration for `model` and builds the controller. Errors name `kp`,
    /// `ki`, `tau_max`, `chi` or `schedule[i]`.
    pub fn build(&self, model: &Model) -> Result<TwistController> {
        check_gains(self.kp, self.ki, self.tau_max)?;
        if !(self.chi.is_finite() && self.chi >= 1.0) {
            return Err(invalid("chi", self.chi, "must be finite and >= 1"));
        }
        let segments = self
            .schedule
            .iter()
            .map(|&(t, v, w)| (t, vec![v, w]))
            .collect();
        let schedule = SetpointSchedule::new("schedule", "values", segments, 2)?;
        // Left (+1) or right (−1) from the sign of the mount's lateral position.
        let side = model
            .wheels
            .iter()
            .map(|p| if p.mount.y > 0.0 { 1.0 } else { -1.0 })
            .collect();
        Ok(TwistController {
            pi: PiCore::new(model, self.kp, self.ki, self.tau_max),
            schedule,
            chi: self.chi,
            half_width: model.half_width,
            wheel_radius: model.wheel_radius,
            side,
            setpoint: vec![0.0; model.n_wheels],
        })
    }
}

/// The most points [`TwistConfig::commanded_path`] returns.
const MAX_PATH_POINTS: usize = 10_000_000;

/// `sin(u) / u`, 1 at 0 (its Taylor series near 0, where the quotient loses digits).
fn sinc(u: f64) -> f64 {
    if u.abs() < 1e-4 {
        1.0 - u * u / 6.0
    } else {
        u.sin() / u
    }
}

impl TwistConfig {
    /// The **commanded path**: the poses `[t, x, y, ψ]` [s, m, m, rad] of a unicycle that starts
    /// at `(x0, y0, ψ0)` at time `t0` and follows the commands of `schedule` exactly
    /// (`x' = v cos ψ`, `y' = v sin ψ`, `ψ' = ω`; zero before the first entry), up to `t_end`.
    /// This is the path the twist controller asks for; how far the robot's path departs from it
    /// is the skid (docs/control.md).
    ///
    /// The commands are piecewise constant, so each piece is integrated in closed form (a
    /// segment, or an arc of radius `v / ω`): the poses are exact, not a numerical integration.
    /// They are returned at `t0`, at every command breakpoint in `(t0, t_end)` (the corners of a
    /// square schedule are points of the path) and on an even grid of spacing at most `dt`
    /// inside each piece, ending at `t_end`. The control period and the gains do not enter: the
    /// controller's own zero-order hold shifts a command change by less than one period.
    ///
    /// # Errors
    /// [`NaxleError::InvalidParameter`] naming `schedule[i].t_start` (not finite or not strictly
    /// increasing), `x0`, `y0`, `yaw0`, `t0` (not finite), `t_end` (not finite or before `t0`),
    /// `dt` (not finite and > 0, or more than 10⁷ points);
    /// [`NaxleError::NonFiniteInput`] naming `schedule[i] values`.
    pub fn commanded_path(
        &self,
        x0: f64,
        y0: f64,
        yaw0: f64,
        t0: f64,
        t_end: f64,
        dt: f64,
    ) -> Result<Vec<[f64; 4]>> {
        let segments = self
            .schedule
            .iter()
            .map(|&(t, v, w)| (t, vec![v, w]))
            .collect();
        let schedule = SetpointSchedule::new("schedule", "values", segments, 2)?;
        for (name, x) in [("x0", x0), ("y0", y0), ("yaw0", yaw0), ("t0", t0)] {
            if !x.is_finite() {
                return Err(invalid(name, x, "must be finite"));
            }
        }
        if !(t_end.is_finite() && t_end >= t0) {
            return Err(invalid("t_end", t_end, "must be finite and >= t0"));
        }
        if !(dt.is_finite() && dt > 0.0) {
            return Err(invalid("dt", dt, "must be finite and > 0"));
        }
        // The pieces: from t0 through every breakpoint inside (t0, t_end) to t_end.
        let mut bounds = vec![t0];
        let mut t = t0;
        while let Some(b) = schedule.next_breakpoint(t).filter(|&b| b < t_end) {
            bounds.push(b);
            t = b;
        }
        bounds.push(t_end);
        let counts: Vec<usize> = bounds
            .windows(2)
            .map(|w| {
                ((w[1] - w[0]) / dt)
                    .ceil()
                    .max(1.0)
                    .min(MAX_PATH_POINTS as f64) as usize
            })
            .collect();
        let total = counts.iter().fold(1usize, |n, &c| n.saturating_add(c));
        if total > MAX_PATH_POINTS {
            return Err(invalid(
                "dt",
                dt,
                format!("gives {total} points, more than {MAX_PATH_POINTS}"),
            ));
        }
        let mut path = Vec::with_capacity(total);
        let (mut x, mut y, mut yaw) = (x0, y0, yaw0);
        path.push([t0, x, y, yaw]);
        if t_end == t0 {
            return Ok(path);
        }
        for (w, &n) in bounds.windows(2).zip(&counts) {
            let (a, b) = (w[0], w[1]);
            let cmd = schedule.at(a);
            let (v, omega) = (cmd[0], cmd[1]);
            for i in 1..=n {
                let s = if i == n {
                    b - a
                } else {
                    (b - a) * i as f64 / n as f64
                };
                let half = 0.5 * omega * s;
                let chord = v * s * sinc(half);
                path.push([
                    a + s,
                    x + chord * (yaw + half).cos(),
                    y + chord * (yaw + half).sin(),
                    yaw + omega * s,
                ]);
            }
            let end = path[path.len() - 1];
            (x, y, yaw) = (end[1], end[2], end[3]);
        }
        Ok(path)
    }
}

/// Twist control: the command `(v, ω)` (forward speed [m/s], yaw rate [rad/s], counter-clockwise
/// positive) gives each wheel the rate `ω*_j = (v − s_j χ b ω) / r`, `s_j = +1` for a left wheel
/// (mount `y_j > 0`), `−1` for a right one, `b` the half-width, `r` the wheel radius, `χ ≥ 1` the
/// ICR expansion factor (Mandow et al. 2007); the wheel PI of [`WheelSpeedPi`] tracks them.
/// Built by [`TwistConfig::build`].
#[derive(Clone, Debug, PartialEq)]
pub struct TwistController {
    pi: PiCore,
    schedule: SetpointSchedule,
    chi: f64,
    half_width: f64,
    wheel_radius: f64,
    side: Vec<f64>,
    setpoint: Vec<f64>,
}

impl TwistController {
    /// The wheel-rate set points `ω*_j` [rad/s] for the command `(v, ω)`.
    pub fn wheel_rates(&self, v: f64, omega: f64, out: &mut [f64]) {
        for (o, s) in out.iter_mut().zip(&self.side) {
            *o = (v - s * self.chi * self.half_width * omega) / self.wheel_radius;
        }
    }

    /// The side of each wheel: `+1` left, `−1` right.
    pub fn sides(&self) -> &[f64] {
        &self.side
    }

    /// The integrator states of the wheel PI, in rad.
    pub fn integral(&self) -> &[f64] {
        &self.pi.integral
    }

    /// Clears the integrators (before a new run).
    pub fn reset(&mut self) {
        self.pi.reset();
    }
}

impl Controller for TwistController {
    fn torques(
        &mut self,
        t: f64,
        _q: &[f64],
        v: &[f64],
        tau: &mut [f64],
    ) -> std::result::Result<(), String> {
        let cmd = self.schedule.at(t);
        let (lin, ang) = (cmd[0], cmd[1]);
        let mut setpoint = std::mem::take(&mut self.setpoint);
        self.wheel_rates(lin, ang, &mut setpoint);
        self.pi.update(t, v, &setpoint, tau);
        self.setpoint = setpoint;
        Ok(())
    }
}

/// A drive controller as configured: the `[drive]` table of a scenario, tagged by
/// `controller = "wheel_speed"` ([`WheelSpeedPiConfig`]) or `controller = "twist"`
/// ([`TwistConfig`]); both take `period` (the control period [s], default 0.001).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "controller", rename_all = "snake_case")]
pub enum DriveConfig {
    /// Per-wheel speed PI.
    WheelSpeed(WheelSpeedPiConfig),
    /// Twist `(v, ω)` control.
    Twist(TwistConfig),
}

impl DriveConfig {
    /// The control period [s].
    pub fn period(&self) -> f64 {
        match self {
            DriveConfig::WheelSpeed(c) => c.period,
            DriveConfig::Twist(c) => c.period,
        }
    }

    /// Validates the configuration for `model` and builds the drive; errors name the field under
    /// `prefix` (`drive` in a scenario: `drive.kp`, `drive.schedule[1]`; empty: `kp`).
    pub fn build(&self, model: &Model, prefix: &str) -> Result<Drive> {
        let period = self.period();
        let controller = (|| {
            if !(period.is_finite() && period > 0.0) {
                return Err(invalid("period", period, "must be finite and > 0"));
            }
            Ok(match self {
                DriveConfig::WheelSpeed(c) => DriveController::WheelSpeed(c.build(model)?),
                DriveConfig::Twist(c) => DriveController::Twist(c.build(model)?),
            })
        })()
        .map_err(|e| e.prefixed(prefix))?;
        Ok(Drive {
            config: self.clone(),
            controller,
            period,
        })
    }
}

/// A built drive controller.
#[derive(Clone, Debug, PartialEq)]
pub enum DriveController {
    /// Per-wheel speed PI.
    WheelSpeed(WheelSpeedPi),
    /// Twist control.
    Twist(TwistController),
}

/// A validated drive: the controller of a [`DriveConfig`] and its control period. Run it with
/// [`TorqueInput::Drive`](super::TorqueInput) (each run starts from a copy with cleared
/// integrators) or, by reference, with `TorqueInput::Controller`.
#[derive(Clone, Debug, PartialEq)]
pub struct Drive {
    config: DriveConfig,
    controller: DriveController,
    period: f64,
}

impl Drive {
    /// The configuration it was built from.
    pub fn config(&self) -> &DriveConfig {
        &self.config
    }

    /// The controller.
    pub fn controller(&self) -> &DriveController {
        &self.controller
    }

    /// The control period [s].
    pub fn period(&self) -> f64 {
        self.period
    }

    /// Clears the integrators (before a new run).
    pub fn reset(&mut self) {
        match &mut self.controller {
            DriveController::WheelSpeed(c) => c.reset(),
            DriveController::Twist(c) => c.reset(),
        }
    }

    /// A copy with cleared integrators, ready for a new run.
    pub fn fresh(&self) -> Drive {
        let mut d = self.clone();
        d.reset();
        d
    }
}

impl Controller for Drive {
    fn torques(
        &mut self,
        t: f64,
        q: &[f64],
        v: &[f64],
        tau: &mut [f64],
    ) -> std::result::Result<(), String> {
        match &mut self.controller {
            DriveController::WheelSpeed(c) => c.torques(t, q, v, tau),
            DriveController::Twist(c) => c.torques(t, q, v, tau),
        }
    }
}
