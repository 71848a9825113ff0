//! Summary figures of a run, accumulated sample by sample.

use naxle_core::Sample;
use serde::{Deserialize, Serialize};

/// Figures that summarize a run; stored in the `naxle` metadata record under `figures`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Figures {
    /// Number of samples seen.
    pub samples: u64,
    /// Time of the last sample [s].
    pub t_final: f64,
    /// Pose of the last sample: `x, y, z` [m], `roll, pitch, yaw` [rad].
    pub final_pose: [f64; 6],
    /// Length of the x–y path of the centre of mass [m] (sum over the output grid).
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
}

impl Figures {
    /// Adds one sample.
    pub fn add(&mut self, s: &Sample<'_>) {
        let q = s.q;
        if self.samples == 0 {
            self.initial_energy = s.energy.kinetic + s.energy.potential;
            self.initial_yaw = q[5];
            self.z_range = [q[2], q[2]];
            self.normal_load_range = [f64::INFINITY, f64::NEG_INFINITY];
        } else {
            self.distance += (q[0] - self.final_pose[0]).hypot(q[1] - self.final_pose[1]);
        }
        self.samples += 1;
        self.t_final = s.t;
        self.final_pose.copy_from_slice(&q[..6]);
        self.heading_change = q[5] - self.initial_yaw;
        self.z_range = [self.z_range[0].min(q[2]), self.z_range[1].max(q[2])];
        self.max_abs_roll_pitch = [
            self.max_abs_roll_pitch[0].max(q[3].abs()),
            self.max_abs_roll_pitch[1].max(q[4].abs()),
        ];
        for &n in &s.wheels.normal_load {
            self.normal_load_range = [
                self.normal_load_range[0].min(n),
                self.normal_load_range[1].max(n),
            ];
        }
        for k in &s.wheels.slip_ratio {
            if k.abs() > self.max_abs_slip_ratio || k.is_nan() {
                self.max_abs_slip_ratio = k.abs();
            }
        }
        let r = s.balance_residual(self.initial_energy);
        self.final_balance_residual = r;
        self.max_abs_balance_residual = self.max_abs_balance_residual.max(r.abs());
    }
}
