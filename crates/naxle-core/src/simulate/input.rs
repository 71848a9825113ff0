//! The torque input of a run: a validated schedule or a controller sampled at a fixed period.

use super::drive::Drive;
use crate::error::{check_vec, invalid, NaxleError, Result};

/// A validated piecewise-constant schedule of vectors: `(t_start, values)` pairs with `t_start`
/// strictly increasing and every `values` of the same length; `values` holds from its `t_start`
/// to the next one, zero before the first. The one schedule type: torques
/// ([`TorqueSchedule`]) and the drive controllers' set points use it.
#[derive(Clone, Debug, PartialEq)]
pub struct SetpointSchedule {
    segments: Vec<(f64, Vec<f64>)>,
    zero: Vec<f64>,
}

impl SetpointSchedule {
    /// Validates `segments` whose vectors have `width` entries. Errors name `field[i].t_start`
    /// or `field[i] what` (`torque.schedule[2] torques`).
    pub fn new(
        field: &str,
        what: &str,
        segments: Vec<(f64, Vec<f64>)>,
        width: usize,
    ) -> Result<Self> {
        if segments.is_empty() {
            return Err(invalid(
                field,
                "[]",
                format!("give at least one (t_start, {what}) entry"),
            ));
        }
        for (i, (t, values)) in segments.iter().enumerate() {
            if !t.is_finite() {
                return Err(invalid(
                    format!("{field}[{i}].t_start"),
                    t,
                    "must be finite",
                ));
            }
            if i > 0 && *t <= segments[i - 1].0 {
                return Err(invalid(
                    format!("{field}[{i}].t_start"),
                    t,
                    "start times must increase strictly",
                ));
            }
            check_vec(&format!("{field}[{i}] {what}"), values, width)?;
        }
        Ok(SetpointSchedule {
            segments,
            zero: vec![0.0; width],
        })
    }

    /// The `(t_start, values)` entries.
    pub fn segments(&self) -> &[(f64, Vec<f64>)] {
        &self.segments
    }

    /// The values in force at time `t` (zero before the first `t_start`).
    ///
    /// O(log n): the start times increase strictly, so the entries with `t_start <= t` are a
    /// prefix, found by bisection.
    pub fn at(&self, t: f64) -> &[f64] {
        match self.segments.partition_point(|(ts, _)| *ts <= t) {
            0 => &self.zero,
            n => &self.segments[n - 1].1,
        }
    }

    /// The first breakpoint strictly after `t`, if any. O(log n), as [`SetpointSchedule::at`].
    pub fn next_breakpoint(&self, t: f64) -> Option<f64> {
        let n = self.segments.partition_point(|(ts, _)| *ts <= t);
        self.segments.get(n).map(|(ts, _)| *ts)
    }
}

/// A validated piecewise-constant torque schedule: `(t_start, τ)` pairs, `t_start` strictly
/// increasing; `τ` (size `W`) holds from its `t_start` to the next one. Before the first
/// `t_start` the torque is zero. A [`SetpointSchedule`] of torques.
#[derive(Clone, Debug, PartialEq)]
pub struct TorqueSchedule(SetpointSchedule);

impl TorqueSchedule {
    /// Validates a schedule for a robot with `n_wheels` wheels (errors name `torque.schedule`).
    pub fn new(segments: Vec<(f64, Vec<f64>)>, n_wheels: usize) -> Result<TorqueSchedule> {
        SetpointSchedule::new("torque.schedule", "torques", segments, n_wheels).map(TorqueSchedule)
    }

    /// The paper's schedule (MODEL.md §11) for any number of wheels: all wheels 1 N·m on
    /// `[0, 1)`; right wheels (even `j`) 0 and left wheels (odd `j`) 2 N·m on `[1, 2)`; 0 after.
    pub fn paper(n_wheels: usize) -> TorqueSchedule {
        let turn = (0..n_wheels)
            .map(|j| if j % 2 == 0 { 0.0 } else { 2.0 })
            .collect();
        TorqueSchedule(SetpointSchedule {
            segments: vec![
                (0.0, vec![1.0; n_wheels]),
                (1.0, turn),
                (2.0, vec![0.0; n_wheels]),
            ],
            zero: vec![0.0; n_wheels],
        })
    }

    /// The `(t_start, τ)` entries.
    pub fn segments(&self) -> &[(f64, Vec<f64>)] {
        self.0.segments()
    }

    /// The torques in force at time `t`. O(log n).
    pub fn at(&self, t: f64) -> &[f64] {
        self.0.at(t)
    }

    /// The first breakpoint strictly after `t`, if any. O(log n).
    pub fn next_breakpoint(&self, t: f64) -> Option<f64> {
        self.0.next_breakpoint(t)
    }
}

/// A feedback controller sampled every control period (zero-order hold).
pub trait Controller {
    /// Writes the torques (size `W`) to hold from `t` until the next tick, from the state `q`
    /// (size `nq`) and `v` (size `nv`). An `Err` stops the run with [`NaxleError::Controller`].
    fn torques(
        &mut self,
        t: f64,
        q: &[f64],
        v: &[f64],
        tau: &mut [f64],
    ) -> std::result::Result<(), String>;
}

impl<F> Controller for F
where
    F: FnMut(f64, &[f64], &[f64], &mut [f64]) -> std::result::Result<(), String>,
{
    fn torques(
        &mut self,
        t: f64,
        q: &[f64],
        v: &[f64],
        tau: &mut [f64],
    ) -> std::result::Result<(), String> {
        self(t, q, v, tau)
    }
}

/// The torque input of a run.
pub enum TorqueInput<'a> {
    /// A fixed schedule.
    Schedule(&'a TorqueSchedule),
    /// A controller called every `period` seconds from `t = 0`.
    Controller {
        /// The controller.
        controller: &'a mut dyn Controller,
        /// Control period [s] (> 0).
        period: f64,
    },
    /// A validated drive controller (owned; called every [`Drive::period`] seconds from
    /// `t = 0`), e.g. [`Scenario::torque_input`](crate::Scenario::torque_input).
    Drive(Box<Drive>),
}

pub(crate) fn set_torques(
    input: &mut TorqueInput<'_>,
    t: f64,
    y: &[f64],
    nq: usize,
    nv: usize,
    tau: &mut [f64],
) -> Result<()> {
    match input {
        TorqueInput::Schedule(s) => {
            tau.copy_from_slice(s.at(t));
            Ok(())
        }
        TorqueInput::Controller { .. } | TorqueInput::Drive(_) => {
            let Some((controller, _)) = input.sampled() else {
                return Ok(());
            };
            controller
                .torques(t, &y[..nq], &y[nq..nq + nv], tau)
                .map_err(|message| NaxleError::Controller { t, message })?;
            if let Some((index, &value)) = tau.iter().enumerate().find(|(_, x)| !x.is_finite()) {
                return Err(NaxleError::NonFiniteInput {
                    what: format!("controller torques at t = {t}"),
                    index,
                    value,
                });
            }
            Ok(())
        }
    }
}

pub(crate) fn next_break(input: &mut TorqueInput<'_>, t: f64, t_end: f64) -> f64 {
    let b = match input {
        TorqueInput::Schedule(s) => s.next_breakpoint(t).unwrap_or(f64::INFINITY),
        _ => match input.sampled() {
            // The tick after t, robust to round-off in t.
            Some((_, period)) => ((t / period + 1e-9).floor() + 1.0) * period,
            None => f64::INFINITY,
        },
    };
    if b >= t_end - 1e-12 * t_end {
        t_end
    } else {
        b
    }
}

impl TorqueInput<'_> {
    /// The controller and its period for the inputs sampled at a fixed period (a borrowed
    /// controller or a drive); `None` for a schedule.
    fn sampled(&mut self) -> Option<(&mut dyn Controller, f64)> {
        match self {
            TorqueInput::Schedule(_) => None,
            TorqueInput::Controller { controller, period } => Some((&mut **controller, *period)),
            TorqueInput::Drive(d) => {
                let period = d.period();
                Some((&mut **d, period))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small deterministic generator (xorshift64*), so that the test needs no dependency.
    struct Rng(u64);

    impl Rng {
        fn next(&mut self) -> u64 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
        }

        fn uniform(&mut self) -> f64 {
            (self.next() >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    #[test]
    fn bisection_matches_the_linear_definition_on_random_schedules() {
        let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
        for case in 0..200 {
            let n = 1 + (rng.next() % 40) as usize;
            let mut t = -1.0 + rng.uniform();
            let segments: Vec<(f64, Vec<f64>)> = (0..n)
                .map(|i| {
                    // Some steps are tiny (one ulp) to probe ties.
                    t = if rng.next() % 5 == 0 {
                        f64::from_bits(t.to_bits() + 1).max(t + f64::EPSILON * t.abs())
                    } else {
                        t + rng.uniform()
                    };
                    (t, vec![i as f64, case as f64])
                })
                .collect();
            let s = TorqueSchedule::new(segments.clone(), 2).unwrap();
            let mut probes: Vec<f64> = segments.iter().map(|(ts, _)| *ts).collect();
            probes.extend(segments.iter().map(|(ts, _)| ts - 1e-12));
            probes.extend((0..50).map(|_| -2.0 + (n as f64 + 3.0) * rng.uniform()));
            probes.extend([f64::NEG_INFINITY, f64::INFINITY, -1e300, 1e300]);
            for p in probes {
                let linear_at = match segments.iter().rposition(|(ts, _)| *ts <= p) {
                    Some(i) => segments[i].1.as_slice(),
                    None => &[0.0, 0.0][..],
                };
                let linear_next = segments.iter().map(|(ts, _)| *ts).find(|ts| *ts > p);
                assert_eq!(s.at(p), linear_at, "at({p}) in case {case}");
                assert_eq!(
                    s.next_breakpoint(p),
                    linear_next,
                    "next({p}) in case {case}"
                );
            }
        }
    }
}
