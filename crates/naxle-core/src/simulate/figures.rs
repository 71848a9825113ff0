//! Summary figures of a run, accumulated sample by sample: the one definition of the pose,
//! distance, heading, slip and energy-balance figures that the MCAP metadata, `naxle run`'s
//! summary and the sweep metrics report.

use std::ops::ControlFlow;

use serde::{Deserialize, Serialize};

use super::output::{Sample, SampleObserver};

/// Figures that summarize a run (every sample seen so far). NaN in a sample's value makes the
/// figures built from it NaN, so a run that went wrong never looks clean.
///
/// Stored in a recording's `naxle` metadata record under `figures`; the fields added after the
/// first file format read as 0 from older files.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Figures {
    /// Number of samples seen.
    pub samples: u64,
    /// Time of the last sample [s].
    pub t_final: f64,
    /// Pose of the last sample: `x, y, z` [m], `roll, pitch, yaw` [rad].
    pub final_pose: [f64; 6],
    /// Length of the x–y path of the centre of mass [m] (sum over the output samples).
    pub distance: f64,
    /// Yaw of the last sample minus yaw of the first [rad].
    pub heading_change: f64,
    /// Largest `|κ_j|` over all wheels and samples.
    pub max_abs_slip_ratio: f64,
    /// Largest `|E(t) − E(0) − (W_in − W_diss)|` [J].
    pub max_abs_balance_residual: f64,
    /// The energy-balance residual of the last sample [J].
    pub final_balance_residual: f64,
    /// `E(0)` [J] (of the first sample).
    pub initial_energy: f64,
    /// Yaw of the first sample [rad].
    #[serde(default)]
    pub initial_yaw: f64,
    /// Lowest and highest `z` of `G` over the samples [m].
    #[serde(default)]
    pub z_range: [f64; 2],
    /// Largest `|roll|` and `|pitch|` over the samples [rad].
    #[serde(default)]
    pub max_abs_roll_pitch: [f64; 2],
    /// Smallest and largest normal load over all wheels and samples [N].
    #[serde(default)]
    pub normal_load_range: [f64; 2],
    /// `x, y` of the first sample [m].
    #[serde(default)]
    pub initial_position: [f64; 2],
    /// Largest distance of `G` from the line through the first sample's position along its
    /// heading [m].
    #[serde(default)]
    pub max_abs_lateral_deviation: f64,
    /// Largest `|α_j|` over all wheels and samples [rad].
    #[serde(default)]
    pub max_abs_slip_angle: f64,
    /// Motor input work `W_in` of the last sample [J].
    #[serde(default)]
    pub input_work: f64,
    /// Dissipated energy `W_diss` of the last sample [J].
    #[serde(default)]
    pub dissipated: f64,
}

/// `max(acc, |x|)`, NaN once any `x` is NaN.
fn max_abs(acc: f64, x: f64) -> f64 {
    if acc.is_nan() || x.is_nan() {
        f64::NAN
    } else {
        acc.max(x.abs())
    }
}

/// `min`/`max` that keep a NaN.
fn widen(range: [f64; 2], x: f64) -> [f64; 2] {
    if range[0].is_nan() || x.is_nan() {
        [f64::NAN, f64::NAN]
    } else {
        [range[0].min(x), range[1].max(x)]
    }
}

impl Figures {
    /// Adds one sample.
    pub fn add(&mut self, s: &Sample<'_>) {
        let q = s.q;
        if self.samples == 0 {
            self.initial_energy = s.energy.kinetic + s.energy.potential;
            self.initial_yaw = q[5];
            self.initial_position = [q[0], q[1]];
            self.z_range = [q[2], q[2]];
            self.normal_load_range = [f64::INFINITY, f64::NEG_INFINITY];
        } else {
            self.distance += (q[0] - self.final_pose[0]).hypot(q[1] - self.final_pose[1]);
        }
        self.samples += 1;
        self.t_final = s.t;
        self.final_pose.copy_from_slice(&q[..6]);
        self.heading_change = q[5] - self.initial_yaw;
        self.z_range = widen(self.z_range, q[2]);
        self.max_abs_roll_pitch = [
            max_abs(self.max_abs_roll_pitch[0], q[3]),
            max_abs(self.max_abs_roll_pitch[1], q[4]),
        ];
        let [x0, y0] = self.initial_position;
        let (s0, c0) = self.initial_yaw.sin_cos();
        let lateral = -(q[0] - x0) * s0 + (q[1] - y0) * c0;
        self.max_abs_lateral_deviation = max_abs(self.max_abs_lateral_deviation, lateral);
        for &n in &s.wheels.normal_load {
            self.normal_load_range = widen(self.normal_load_range, n);
        }
        for &k in &s.wheels.slip_ratio {
            self.max_abs_slip_ratio = max_abs(self.max_abs_slip_ratio, k);
        }
        for &a in &s.wheels.slip_angle {
            self.max_abs_slip_angle = max_abs(self.max_abs_slip_angle, a);
        }
        self.input_work = s.input_work;
        self.dissipated = s.dissipated;
        let r = s.balance_residual(self.initial_energy);
        self.final_balance_residual = r;
        self.max_abs_balance_residual = max_abs(self.max_abs_balance_residual, r);
    }
}

impl SampleObserver for Figures {
    fn on_sample(&mut self, sample: &Sample<'_>) -> ControlFlow<()> {
        self.add(sample);
        ControlFlow::Continue(())
    }
}
