//! Simulated sensors with noise, and wheel odometry (docs/sensors.md).
//!
//! A [`SensorSuite`] is a [`SampleObserver`]: it reads the samples of a run ([`crate::run`],
//! [`crate::simulate::simulate_with_sensors`]) or of the stepping simulator ([`crate::Sim`]) and
//! keeps, per sensor, a columnar [`SensorLog`] of measurement times, measurements and the ground
//! truth beside them. The channels of each kind are defined once, in [`SensorKind::channels`];
//! the Python dicts and any recording derive their layout from that list.
//!
//! **Timing.** Sensor `s` with rate `f` takes its `k`-th measurement at the first sample with
//! `t ≥ k/f − 10⁻⁹/f`: measurements fall on the sample grid (the output grid `dt_out` of a run,
//! the step grid `dt` of a [`crate::Sim`]). Where the grid is known, a period `1/f` that is not an
//! integer multiple of the grid period is refused ([`SensorSuite::check_grid`]), so the
//! measurement times are exactly `k/f`.
//!
//! **Noise.** Every noisy sensor draws from its own stream of a small PRNG ([`Rng`]:
//! xoshiro256++ seeded through SplitMix64), derived from the suite's seed and the sensor's `seed`
//! (or its index when it has none): the same seed gives the same streams, bit for bit. White
//! noise of density `N` [unit/√Hz] sampled at `f` has the discrete standard deviation
//! `σ = N √f`; a bias random walk of density `K` [unit/s/√Hz] moves by `K √Δt · n`, `n ~ N(0, 1)`,
//! between two measurements `Δt` apart, starting at zero.

use std::ops::ControlFlow;

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::error::{invalid, Result};
use crate::kinematics::{body_velocities, BodyKinematics};
use crate::model::Model;
use crate::simulate::{Sample, SampleObserver};

/// The most sensors one suite may have.
pub const MAX_SENSORS: usize = 64;
/// The most outage windows of one GNSS sensor.
pub const MAX_OUTAGES: usize = 1024;
/// The most rows a log reserves up front ([`SensorSuite::reserve`]); it grows beyond that.
const MAX_RESERVE: usize = 1 << 20;

// ------------------------------------------------------------------------------------------
// The schema.

/// One sensor as configured (a `[[sensor]]` table of a scenario file, a dict of Python's
/// `sensors=`), tagged by `kind`. Every kind has a `name` (unique, non-empty); the noisy kinds
/// (`imu`, `motor_torque`, `gnss`) an optional `seed`. Every noise parameter defaults to 0 (an
/// ideal sensor).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum SensorConfig {
    /// An inertial measurement unit at a body-fixed point.
    Imu(ImuConfig),
    /// Wheel encoders on every wheel.
    Encoders(EncodersConfig),
    /// The delivered torque of every motor (a motor-current proxy).
    MotorTorque(MotorTorqueConfig),
    /// A GNSS-like position fix of an antenna on the body.
    Gnss(GnssConfig),
    /// Skid-steer wheel odometry from the ticks of an `encoders` sensor.
    Odometry(OdometryConfig),
}

fn is_zero3(x: &[f64; 3]) -> bool {
    *x == [0.0; 3]
}

/// An IMU (`kind = "imu"`): specific force and angular rate in body axes at `position`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImuConfig {
    /// Unique name.
    pub name: String,
    /// Measurement rate [Hz] (finite, > 0).
    pub rate: f64,
    /// Seed of its noise stream (default: its index in the suite).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    /// Body-frame position of the sensor [m] (default: the body's centre `G`).
    #[serde(default, skip_serializing_if = "is_zero3")]
    pub position: [f64; 3],
    /// Accelerometer white-noise density [m/s²/√Hz] (≥ 0).
    #[serde(default)]
    pub accel_noise_density: f64,
    /// Accelerometer bias random walk [m/s³/√Hz] (≥ 0).
    #[serde(default)]
    pub accel_bias_random_walk: f64,
    /// Accelerometer range [m/s²] (> 0; each axis saturates at `±range`; none: unlimited).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub accel_range: Option<f64>,
    /// Gyroscope white-noise density [rad/s/√Hz] (≥ 0).
    #[serde(default)]
    pub gyro_noise_density: f64,
    /// Gyroscope bias random walk [rad/s²/√Hz] (≥ 0).
    #[serde(default)]
    pub gyro_bias_random_walk: f64,
    /// Gyroscope range [rad/s] (> 0; none: unlimited).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gyro_range: Option<f64>,
}

/// Wheel encoders (`kind = "encoders"`): the tick count of every wheel.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EncodersConfig {
    /// Unique name.
    pub name: String,
    /// Measurement rate [Hz] (finite, > 0).
    pub rate: f64,
    /// Ticks per wheel revolution (0: ideal, the exact angle).
    #[serde(default)]
    pub ticks_per_rev: u32,
}

/// The motor torques (`kind = "motor_torque"`): the delivered torque of every motor with white
/// noise, a proxy of a motor-current measurement.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotorTorqueConfig {
    /// Unique name.
    pub name: String,
    /// Measurement rate [Hz] (finite, > 0).
    pub rate: f64,
    /// Seed of its noise stream (default: its index in the suite).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    /// Standard deviation of the white noise of each measurement [N·m] (≥ 0; per sample, not a
    /// density).
    #[serde(default)]
    pub noise: f64,
}

/// A GNSS-like position fix (`kind = "gnss"`) of an antenna at a body-fixed point.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GnssConfig {
    /// Unique name.
    pub name: String,
    /// Measurement rate [Hz] (finite, > 0).
    pub rate: f64,
    /// Seed of its noise stream (default: its index in the suite).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    /// Body-frame position of the antenna [m] (default: `G`).
    #[serde(default, skip_serializing_if = "is_zero3")]
    pub position: [f64; 3],
    /// Standard deviation of the `x` and `y` errors [m] (≥ 0).
    #[serde(default)]
    pub noise_horizontal: f64,
    /// Standard deviation of the `z` error [m] (≥ 0).
    #[serde(default)]
    pub noise_vertical: f64,
    /// Time windows `[t_start, t_end)` [s] without a fix (`valid = 0`, position NaN).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub outages: Vec<[f64; 2]>,
}

/// Wheel odometry (`kind = "odometry"`) from the ticks of the `encoders` sensor named, at its
/// rate.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OdometryConfig {
    /// Unique name.
    pub name: String,
    /// The name of the `encoders` sensor whose ticks it integrates.
    pub encoders: String,
    /// Rate [Hz]: optional, and if given equal to the encoders' rate.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rate: Option<f64>,
    /// Track width `B` [m] (> 0; default: the robot's, `2b`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub track_width: Option<f64>,
    /// ICR expansion factor `χ` (≥ 1; default 1).
    #[serde(default = "one")]
    pub icr_factor: f64,
    /// Wheel radius `r` [m] (> 0; default: the robot's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wheel_radius: Option<f64>,
}

fn one() -> f64 {
    1.0
}

impl SensorConfig {
    /// The sensor's name.
    pub fn name(&self) -> &str {
        match self {
            SensorConfig::Imu(c) => &c.name,
            SensorConfig::Encoders(c) => &c.name,
            SensorConfig::MotorTorque(c) => &c.name,
            SensorConfig::Gnss(c) => &c.name,
            SensorConfig::Odometry(c) => &c.name,
        }
    }

    /// The sensor's kind.
    pub fn kind(&self) -> SensorKind {
        match self {
            SensorConfig::Imu(_) => SensorKind::Imu,
            SensorConfig::Encoders(_) => SensorKind::Encoders,
            SensorConfig::MotorTorque(_) => SensorKind::MotorTorque,
            SensorConfig::Gnss(_) => SensorKind::Gnss,
            SensorConfig::Odometry(_) => SensorKind::Odometry,
        }
    }

    /// Reads a list of sensor tables from a JSON value (Python's `sensors=`); errors name the
    /// field path under `field` (`sensors[1].rate`).
    ///
    /// # Errors
    /// [`crate::NaxleError::Parse`] (through [`crate::config::from_json`], naming the path) for
    /// a table of the wrong shape or with an unknown key; [`crate::NaxleError::InvalidParameter`]
    /// naming `field` for a value that is not a list or has more than [`MAX_SENSORS`] entries.
    pub fn list_from_json(value: serde_json::Value, field: &str) -> Result<Vec<SensorConfig>> {
        let list = match value {
            serde_json::Value::Array(list) => list,
            other => {
                let kind = match other {
                    serde_json::Value::Object(_) => "a table",
                    serde_json::Value::String(_) => "a string",
                    serde_json::Value::Number(_) => "a number",
                    _ => "another value",
                };
                return Err(invalid(
                    field,
                    kind,
                    "must be a list of sensor tables (dicts)",
                ));
            }
        };
        if list.len() > MAX_SENSORS {
            return Err(invalid(
                field,
                format!("{} sensors", list.len()),
                format!("at most {MAX_SENSORS} sensors"),
            ));
        }
        list.into_iter()
            .enumerate()
            .map(|(i, v)| crate::config::from_json(&v, "a sensor table", &format!("{field}[{i}]")))
            .collect()
    }
}

// ------------------------------------------------------------------------------------------
// Kinds and channels: the one definition of what each sensor reports.

/// The kinds of sensor.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SensorKind {
    /// `imu`.
    Imu,
    /// `encoders`.
    Encoders,
    /// `motor_torque`.
    MotorTorque,
    /// `gnss`.
    Gnss,
    /// `odometry`.
    Odometry,
}

/// How many values a channel has per measurement.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ChannelWidth {
    /// A fixed number.
    Fixed(usize),
    /// One per wheel (`W`).
    PerWheel,
}

/// One channel of a sensor's measurement (and of its ground truth, which has the same channels).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Channel {
    /// Name (a key of the Python dicts).
    pub name: &'static str,
    /// Unit(s).
    pub unit: &'static str,
    /// Values per measurement.
    pub width: ChannelWidth,
    /// What it is.
    pub meaning: &'static str,
}

const fn ch(
    name: &'static str,
    unit: &'static str,
    width: ChannelWidth,
    meaning: &'static str,
) -> Channel {
    Channel {
        name,
        unit,
        width,
        meaning,
    }
}

use ChannelWidth::{Fixed, PerWheel};

const IMU_CHANNELS: &[Channel] = &[
    ch(
        "accel",
        "m/s²",
        Fixed(3),
        "specific force a − g at the sensor point in body axes (+g up at rest)",
    ),
    ch(
        "gyro",
        "rad/s",
        Fixed(3),
        "body angular velocity in body axes",
    ),
];
const ENCODER_CHANNELS: &[Channel] = &[
    ch(
        "ticks",
        "1",
        PerWheel,
        "tick count floor(θw N / 2π) per wheel (ideal: θw / 2π revolutions; truth: unquantized)",
    ),
    ch(
        "angle",
        "rad",
        PerWheel,
        "the wheel angle the count stands for, ticks · 2π / N",
    ),
];
const MOTOR_TORQUE_CHANNELS: &[Channel] = &[ch(
    "torque",
    "N·m",
    PerWheel,
    "delivered motor torque per wheel",
)];
const GNSS_CHANNELS: &[Channel] = &[
    ch(
        "position",
        "m",
        Fixed(3),
        "world position of the antenna (NaN during an outage)",
    ),
    ch("valid", "1", Fixed(1), "1 with a fix, 0 during an outage"),
];
const ODOMETRY_CHANNELS: &[Channel] = &[
    ch(
        "pose",
        "m, m, rad",
        Fixed(3),
        "x, y, yaw of the body (odometry: integrated from the ticks)",
    ),
    ch(
        "twist",
        "m/s, rad/s",
        Fixed(2),
        "forward speed and yaw rate (odometry: over the last tick interval, 0 at the first)",
    ),
];

impl SensorKind {
    /// Every kind.
    pub const ALL: [SensorKind; 5] = [
        SensorKind::Imu,
        SensorKind::Encoders,
        SensorKind::MotorTorque,
        SensorKind::Gnss,
        SensorKind::Odometry,
    ];

    /// The name (`kind` of the tables).
    pub fn name(self) -> &'static str {
        match self {
            SensorKind::Imu => "imu",
            SensorKind::Encoders => "encoders",
            SensorKind::MotorTorque => "motor_torque",
            SensorKind::Gnss => "gnss",
            SensorKind::Odometry => "odometry",
        }
    }

    /// The channels of a measurement (and of its truth).
    pub fn channels(self) -> &'static [Channel] {
        match self {
            SensorKind::Imu => IMU_CHANNELS,
            SensorKind::Encoders => ENCODER_CHANNELS,
            SensorKind::MotorTorque => MOTOR_TORQUE_CHANNELS,
            SensorKind::Gnss => GNSS_CHANNELS,
            SensorKind::Odometry => ODOMETRY_CHANNELS,
        }
    }
}

// ------------------------------------------------------------------------------------------
// The random numbers.

/// SplitMix64 (Steele, Lea, Flood 2014): the seeding generator.
fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The sensors' PRNG: xoshiro256++ (Blackman, Vigna 2019), its state filled by SplitMix64 from a
/// 64-bit seed; normal numbers by the Box–Muller transform (one per pair of uniforms, no cached
/// spare, so a stream's `k`-th number depends only on the seed and `k`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Rng {
    s: [u64; 4],
}

impl Rng {
    /// A generator seeded with `seed`.
    pub fn new(seed: u64) -> Rng {
        let mut sm = seed;
        Rng {
            s: [
                splitmix64(&mut sm),
                splitmix64(&mut sm),
                splitmix64(&mut sm),
                splitmix64(&mut sm),
            ],
        }
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        let s = &mut self.s;
        let result = s[0].wrapping_add(s[3]).rotate_left(23).wrapping_add(s[0]);
        let t = s[1] << 17;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(45);
        result
    }

    /// A uniform number in `(0, 1]` (53 bits).
    pub fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) + 1) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// A standard normal number.
    pub fn normal(&mut self) -> f64 {
        let u1 = self.uniform();
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

/// The seed of the stream of sensor `index` (with its own `seed`, if any) in a suite seeded with
/// `suite_seed`.
fn stream_seed(suite_seed: u64, index: usize, seed: Option<u64>) -> u64 {
    let mut s = suite_seed;
    let base = splitmix64(&mut s);
    // A sensor seed and an index never give the same key: the top bit tells them apart
    // (indices are < 64).
    let key = match seed {
        Some(seed) => seed.rotate_left(1) | 1,
        None => (index as u64) << 1,
    };
    let mut k = base ^ key;
    splitmix64(&mut k)
}

// ------------------------------------------------------------------------------------------
// The logs.

/// The log of one sensor: measurement times and, per channel, the measurements and the ground
/// truth, each `K × width` row-major (channels and widths: [`SensorLog::channels`],
/// [`SensorLog::widths`]).
#[derive(Clone, Debug, PartialEq)]
pub struct SensorLog {
    /// The sensor's name.
    pub name: String,
    /// Its kind.
    pub kind: SensorKind,
    /// The width of each channel (in the order of [`SensorKind::channels`]).
    pub widths: Vec<usize>,
    /// Measurement times [s], `K`.
    pub t: Vec<f64>,
    /// The measurements, one `K × width` array per channel.
    pub values: Vec<Vec<f64>>,
    /// The ground truth, one `K × width` array per channel.
    pub truth: Vec<Vec<f64>>,
}

impl SensorLog {
    fn new(name: &str, kind: SensorKind, n_wheels: usize) -> SensorLog {
        let widths: Vec<usize> = kind
            .channels()
            .iter()
            .map(|c| match c.width {
                Fixed(n) => n,
                PerWheel => n_wheels,
            })
            .collect();
        SensorLog {
            name: name.to_string(),
            kind,
            t: Vec::new(),
            values: vec![Vec::new(); widths.len()],
            truth: vec![Vec::new(); widths.len()],
            widths,
        }
    }

    /// The channels (of the kind).
    pub fn channels(&self) -> &'static [Channel] {
        self.kind.channels()
    }

    /// Number of measurements `K`.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// Whether there is no measurement.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// The index of channel `name`.
    pub fn channel_index(&self, name: &str) -> Option<usize> {
        self.channels().iter().position(|c| c.name == name)
    }

    /// Measurement `k` of channel `c` (size `widths[c]`).
    ///
    /// # Panics
    /// When `c` or `k` is out of range, as slice indexing.
    pub fn value(&self, c: usize, k: usize) -> &[f64] {
        let w = self.widths[c];
        &self.values[c][k * w..(k + 1) * w]
    }

    /// Ground truth `k` of channel `c`.
    ///
    /// # Panics
    /// When `c` or `k` is out of range, as slice indexing.
    pub fn truth_at(&self, c: usize, k: usize) -> &[f64] {
        let w = self.widths[c];
        &self.truth[c][k * w..(k + 1) * w]
    }

    fn clear(&mut self) {
        self.t.clear();
        self.values.iter_mut().for_each(Vec::clear);
        self.truth.iter_mut().for_each(Vec::clear);
    }

    fn reserve(&mut self, rows: usize) {
        self.t.reserve(rows);
        for (c, &w) in self.widths.iter().enumerate() {
            self.values[c].reserve(rows * w);
            self.truth[c].reserve(rows * w);
        }
    }
}

// ------------------------------------------------------------------------------------------
// The sensors.

#[derive(Clone, Debug)]
struct Imu {
    position: Vector3<f64>,
    accel_sigma: f64,
    accel_walk: f64,
    accel_range: f64,
    gyro_sigma: f64,
    gyro_walk: f64,
    gyro_range: f64,
    accel_bias: [f64; 3],
    gyro_bias: [f64; 3],
}

#[derive(Clone, Debug)]
struct Gnss {
    position: Vector3<f64>,
    sigma_h: f64,
    sigma_v: f64,
    outages: Vec<[f64; 2]>,
}

#[derive(Clone, Debug)]
struct Odometry {
    ticks_per_rev: u32,
    wheel_radius: f64,
    track: f64,
    chi: f64,
    /// `+1` left, `−1` right, per wheel.
    sides: Vec<f64>,
    /// The measured angles of the previous measurement.
    prev: Vec<f64>,
    pose: [f64; 3],
}

#[derive(Clone, Debug)]
enum SensorState {
    Imu(Box<Imu>),
    Encoders { ticks_per_rev: u32 },
    MotorTorque { sigma: f64 },
    Gnss(Box<Gnss>),
    Odometry(Box<Odometry>),
}

#[derive(Clone, Debug)]
struct Sensor {
    rate: f64,
    seed: Option<u64>,
    model: SensorState,
    rng: Rng,
    /// Index of the next measurement: due at `t ≥ next_k / rate`.
    next_k: u64,
    /// Time of the last measurement (`None` before the first).
    last_t: Option<f64>,
    log: SensorLog,
}

/// Quantized angle and tick count of an encoder with `n` ticks per revolution.
fn encoder(theta: f64, n: u32) -> (f64, f64) {
    if n == 0 {
        (theta / std::f64::consts::TAU, theta)
    } else {
        let per_rad = n as f64 / std::f64::consts::TAU;
        let ticks = (theta * per_rad).floor();
        (ticks, ticks / per_rad)
    }
}

/// `sin(u) / u`, 1 at 0.
fn sinc(u: f64) -> f64 {
    if u.abs() < 1e-4 {
        1.0 - u * u / 6.0
    } else {
        u.sin() / u
    }
}

/// Body accelerations `(x'', y'', z'', φ'', θ'', ψ'')` from `v'` (size `nv`).
fn body_accelerations(model: &Model, vdot: &[f64]) -> [f64; 6] {
    body_velocities(model, vdot)
}

impl Sensor {
    /// Takes the measurement of sample `s` and appends it to the log.
    fn measure(&mut self, s: &Sample<'_>, model: &Model, history: bool) {
        if !history {
            self.log.clear();
        }
        let first = self.last_t.is_none();
        let dt = self.last_t.map_or(0.0, |t0| (s.t - t0).max(0.0));
        self.last_t = Some(s.t);
        let log = &mut self.log;
        log.t.push(s.t);
        let rng = &mut self.rng;
        match &mut self.model {
            SensorState::Imu(imu) => {
                let vb = body_velocities(model, s.v);
                let ab = body_accelerations(model, s.vdot);
                let bk = BodyKinematics::new(s.q, vb);
                let rate_acc = Vector3::new(ab[3], ab[4], ab[5]);
                let alpha = bk.e * rate_acc + bk.edot_rates;
                let w = bk.omega_body;
                let r = imu.position;
                let a_rel_body = alpha.cross(&r) + w.cross(&w.cross(&r));
                let a_world = Vector3::new(ab[0], ab[1], ab[2]) + bk.rot * a_rel_body;
                let gravity = Vector3::new(0.0, 0.0, -model.gravity);
                let f = bk.rot.transpose() * (a_world - gravity);
                let walk = dt.sqrt();
                for i in 0..3 {
                    imu.accel_bias[i] += imu.accel_walk * walk * rng.normal();
                    imu.gyro_bias[i] += imu.gyro_walk * walk * rng.normal();
                }
                for i in 0..3 {
                    let m = f[i] + imu.accel_bias[i] + imu.accel_sigma * rng.normal();
                    log.values[0].push(m.clamp(-imu.accel_range, imu.accel_range));
                    log.truth[0].push(f[i]);
                }
                for i in 0..3 {
                    let m = w[i] + imu.gyro_bias[i] + imu.gyro_sigma * rng.normal();
                    log.values[1].push(m.clamp(-imu.gyro_range, imu.gyro_range));
                    log.truth[1].push(w[i]);
                }
            }
            SensorState::Encoders { ticks_per_rev } => {
                let spin = model.q_layout.spin;
                for &theta in &s.q[spin..spin + model.n_wheels] {
                    let (ticks, angle) = encoder(theta, *ticks_per_rev);
                    let exact = if *ticks_per_rev == 0 {
                        ticks
                    } else {
                        theta * *ticks_per_rev as f64 / std::f64::consts::TAU
                    };
                    log.values[0].push(ticks);
                    log.values[1].push(angle);
                    log.truth[0].push(exact);
                    log.truth[1].push(theta);
                }
            }
            SensorState::MotorTorque { sigma } => {
                for &tau in s.tau {
                    log.values[0].push(tau + *sigma * rng.normal());
                    log.truth[0].push(tau);
                }
            }
            SensorState::Gnss(g) => {
                let bk = BodyKinematics::new(s.q, [0.0; 6]);
                let p = Vector3::new(s.q[0], s.q[1], s.q[2]) + bk.rot * g.position;
                let noise = [
                    g.sigma_h * rng.normal(),
                    g.sigma_h * rng.normal(),
                    g.sigma_v * rng.normal(),
                ];
                let out = g.outages.iter().any(|w| s.t >= w[0] && s.t < w[1]);
                for i in 0..3 {
                    log.values[0].push(if out { f64::NAN } else { p[i] + noise[i] });
                    log.truth[0].push(p[i]);
                }
                log.values[1].push(if out { 0.0 } else { 1.0 });
                log.truth[1].push(1.0);
            }
            SensorState::Odometry(o) => {
                let spin = model.q_layout.spin;
                let vb = body_velocities(model, s.v);
                let yaw = s.q[5];
                let truth = [
                    s.q[0],
                    s.q[1],
                    yaw,
                    vb[0] * yaw.cos() + vb[1] * yaw.sin(),
                    vb[5],
                ];
                let mut sums = [0.0; 2];
                let mut counts = [0.0f64; 2];
                for (j, &theta) in s.q[spin..spin + model.n_wheels].iter().enumerate() {
                    let angle = encoder(theta, o.ticks_per_rev).1;
                    let side = usize::from(o.sides[j] > 0.0);
                    sums[side] += angle - o.prev[j];
                    counts[side] += 1.0;
                    o.prev[j] = angle;
                }
                let mut twist = [0.0; 2];
                if first {
                    o.pose = [truth[0], truth[1], truth[2]];
                } else {
                    let right = sums[0] / counts[0].max(1.0);
                    let left = sums[1] / counts[1].max(1.0);
                    let ds = o.wheel_radius * (right + left) / 2.0;
                    let dpsi = o.wheel_radius * (right - left) / (o.chi * o.track);
                    let heading = o.pose[2] + dpsi / 2.0;
                    let chord = ds * sinc(dpsi / 2.0);
                    o.pose[0] += chord * heading.cos();
                    o.pose[1] += chord * heading.sin();
                    o.pose[2] += dpsi;
                    if dt > 0.0 {
                        twist = [ds / dt, dpsi / dt];
                    }
                }
                log.values[0].extend_from_slice(&o.pose);
                log.values[1].extend_from_slice(&twist);
                log.truth[0].extend_from_slice(&truth[..3]);
                log.truth[1].extend_from_slice(&truth[3..]);
            }
        }
    }
}

// ------------------------------------------------------------------------------------------
// The suite.

/// The sensors of a robot: validated from their configurations, observing samples
/// ([`SampleObserver`]), keeping a [`SensorLog`] each.
#[derive(Clone, Debug)]
pub struct SensorSuite {
    sensors: Vec<Sensor>,
    seed: u64,
    /// Whether the logs keep every measurement (`false`: only the latest, as in a [`crate::Sim`]).
    history: bool,
    model: std::sync::Arc<Model>,
    configs: Vec<SensorConfig>,
}

fn check_rate(field: &str, rate: f64) -> Result<f64> {
    if rate.is_finite() && rate > 0.0 {
        Ok(rate)
    } else {
        Err(invalid(field, rate, "must be finite and > 0"))
    }
}

fn check_nonneg(field: &str, x: f64) -> Result<f64> {
    if x.is_finite() && x >= 0.0 {
        Ok(x)
    } else {
        Err(invalid(field, x, "must be finite and >= 0"))
    }
}

fn check_range(field: &str, x: Option<f64>) -> Result<f64> {
    match x {
        None => Ok(f64::INFINITY),
        Some(x) if x.is_finite() && x > 0.0 => Ok(x),
        Some(x) => Err(invalid(field, x, "must be finite and > 0")),
    }
}

fn check_point(field: &str, p: &[f64; 3]) -> Result<Vector3<f64>> {
    if let Some(i) = p.iter().position(|x| !x.is_finite()) {
        return Err(invalid(format!("{field}[{i}]"), p[i], "must be finite"));
    }
    Ok(Vector3::new(p[0], p[1], p[2]))
}

impl SensorSuite {
    /// Validates `configs` for `model` and builds the suite, its noise streams seeded from
    /// `seed`. Errors name the field as `sensor[i].field`.
    ///
    /// # Errors
    /// [`crate::NaxleError::InvalidParameter`] naming the field, its value and the rule: more
    /// than [`MAX_SENSORS`] sensors, an empty or repeated `name`, a `rate` not finite and > 0, a
    /// negative or non-finite noise parameter, a range ≤ 0, a non-finite position, more than
    /// [`MAX_OUTAGES`] outage windows or one with `t_start > t_end`, an odometry whose
    /// `encoders` names no encoders sensor or whose `rate` differs from theirs, a track width or
    /// wheel radius ≤ 0, an ICR factor < 1.
    pub fn new(
        configs: &[SensorConfig],
        model: impl Into<std::sync::Arc<Model>>,
        seed: u64,
    ) -> Result<SensorSuite> {
        let model = model.into();
        if configs.len() > MAX_SENSORS {
            return Err(invalid(
                "sensor",
                format!("{} sensors", configs.len()),
                format!("at most {MAX_SENSORS} sensors"),
            ));
        }
        let mut sensors = Vec::with_capacity(configs.len());
        for (i, config) in configs.iter().enumerate() {
            let field = |f: &str| format!("sensor[{i}].{f}");
            let name = config.name();
            if name.trim().is_empty() {
                return Err(invalid(field("name"), "\"\"", "must not be empty"));
            }
            if let Some(k) = configs[..i].iter().position(|c| c.name() == name) {
                return Err(invalid(
                    field("name"),
                    format!("{name:?}"),
                    format!("must be unique; sensor[{k}] has it already"),
                ));
            }
            let (rate, seed, sensor_model) = match config {
                SensorConfig::Imu(c) => {
                    let rate = check_rate(&field("rate"), c.rate)?;
                    let sqrt_rate = rate.sqrt();
                    let imu = Imu {
                        position: check_point(&field("position"), &c.position)?,
                        accel_sigma: check_nonneg(
                            &field("accel_noise_density"),
                            c.accel_noise_density,
                        )? * sqrt_rate,
                        accel_walk: check_nonneg(
                            &field("accel_bias_random_walk"),
                            c.accel_bias_random_walk,
                        )?,
                        accel_range: check_range(&field("accel_range"), c.accel_range)?,
                        gyro_sigma: check_nonneg(
                            &field("gyro_noise_density"),
                            c.gyro_noise_density,
                        )? * sqrt_rate,
                        gyro_walk: check_nonneg(
                            &field("gyro_bias_random_walk"),
                            c.gyro_bias_random_walk,
                        )?,
                        gyro_range: check_range(&field("gyro_range"), c.gyro_range)?,
                        accel_bias: [0.0; 3],
                        gyro_bias: [0.0; 3],
                    };
                    (rate, c.seed, SensorState::Imu(Box::new(imu)))
                }
                SensorConfig::Encoders(c) => (
                    check_rate(&field("rate"), c.rate)?,
                    None,
                    SensorState::Encoders {
                        ticks_per_rev: c.ticks_per_rev,
                    },
                ),
                SensorConfig::MotorTorque(c) => (
                    check_rate(&field("rate"), c.rate)?,
                    c.seed,
                    SensorState::MotorTorque {
                        sigma: check_nonneg(&field("noise"), c.noise)?,
                    },
                ),
                SensorConfig::Gnss(c) => {
                    let rate = check_rate(&field("rate"), c.rate)?;
                    if c.outages.len() > MAX_OUTAGES {
                        return Err(invalid(
                            field("outages"),
                            format!("{} windows", c.outages.len()),
                            format!("at most {MAX_OUTAGES} outage windows"),
                        ));
                    }
                    for (k, w) in c.outages.iter().enumerate() {
                        if !(w[0].is_finite() && w[1].is_finite() && w[0] <= w[1]) {
                            return Err(invalid(
                                field(&format!("outages[{k}]")),
                                format!("[{}, {}]", w[0], w[1]),
                                "must be [t_start, t_end] with finite t_start <= t_end",
                            ));
                        }
                    }
                    let gnss = Gnss {
                        position: check_point(&field("position"), &c.position)?,
                        sigma_h: check_nonneg(&field("noise_horizontal"), c.noise_horizontal)?,
                        sigma_v: check_nonneg(&field("noise_vertical"), c.noise_vertical)?,
                        outages: c.outages.clone(),
                    };
                    (rate, c.seed, SensorState::Gnss(Box::new(gnss)))
                }
                SensorConfig::Odometry(c) => {
                    let Some(SensorConfig::Encoders(enc)) = configs
                        .iter()
                        .find(|s| s.name() == c.encoders && matches!(s, SensorConfig::Encoders(_)))
                    else {
                        return Err(invalid(
                            field("encoders"),
                            format!("{:?}", c.encoders),
                            "must name a sensor of kind `encoders` of this suite",
                        ));
                    };
                    let rate = check_rate(&field("rate"), enc.rate).map_err(|_| {
                        invalid(field("encoders"), &c.encoders, "its rate is invalid")
                    })?;
                    if let Some(r) = c.rate {
                        if r != rate {
                            return Err(invalid(
                                field("rate"),
                                r,
                                format!("must equal the rate of its encoders ({rate} Hz), or be left out"),
                            ));
                        }
                    }
                    let positive = |f: &str, x: Option<f64>, default: f64| -> Result<f64> {
                        match x {
                            None => Ok(default),
                            Some(x) if x.is_finite() && x > 0.0 => Ok(x),
                            Some(x) => Err(invalid(field(f), x, "must be finite and > 0")),
                        }
                    };
                    if !(c.icr_factor.is_finite() && c.icr_factor >= 1.0) {
                        return Err(invalid(
                            field("icr_factor"),
                            c.icr_factor,
                            "must be finite and >= 1",
                        ));
                    }
                    let odo = Odometry {
                        ticks_per_rev: enc.ticks_per_rev,
                        wheel_radius: positive("wheel_radius", c.wheel_radius, model.wheel_radius)?,
                        track: positive("track_width", c.track_width, 2.0 * model.half_width)?,
                        chi: c.icr_factor,
                        sides: model
                            .wheels
                            .iter()
                            .map(|p| if p.mount.y > 0.0 { 1.0 } else { -1.0 })
                            .collect(),
                        prev: vec![0.0; model.n_wheels],
                        pose: [0.0; 3],
                    };
                    (rate, None, SensorState::Odometry(Box::new(odo)))
                }
            };
            sensors.push(Sensor {
                rate,
                seed,
                model: sensor_model,
                rng: Rng::new(0),
                next_k: 0,
                last_t: None,
                log: SensorLog::new(name, config.kind(), model.n_wheels),
            });
        }
        let mut suite = SensorSuite {
            sensors,
            seed,
            history: true,
            model,
            configs: configs.to_vec(),
        };
        suite.reseed(seed);
        Ok(suite)
    }

    /// Keeps only the latest measurement of each sensor (`false`) or all of them (`true`, the
    /// default). A [`crate::Sim`] keeps only the latest, so that its memory stays bounded.
    pub fn set_history(&mut self, history: bool) {
        self.history = history;
    }

    /// Checks that every sensor's period is an integer multiple of the sample grid's period
    /// `grid` [s] (a run's `dt_out`, a [`crate::Sim`]'s `dt`), to 1e-9 relative, so that the
    /// measurements fall exactly at `k / rate`.
    ///
    /// # Errors
    /// [`crate::NaxleError::InvalidParameter`] naming `sensor[i].rate` (odometry: its
    /// encoders' rate) and the grid.
    pub fn check_grid(&self, grid: f64, grid_name: &str) -> Result<()> {
        for (i, s) in self.sensors.iter().enumerate() {
            let ratio = 1.0 / (s.rate * grid);
            let n = ratio.round();
            if !(n >= 1.0 && (ratio - n).abs() <= 1e-9 * n) {
                return Err(invalid(
                    format!("sensor[{i}].rate"),
                    s.rate,
                    format!(
                        "the period 1/rate must be an integer multiple of {grid_name} = {grid} s \
                         (measurements fall on the sample grid)"
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Reserves room in every log for a run of `t_end` seconds (no reallocation while it runs,
    /// up to a cap).
    pub fn reserve(&mut self, t_end: f64) {
        for s in &mut self.sensors {
            let rows = (t_end * s.rate).ceil() + 2.0;
            if rows.is_finite() && rows > 0.0 {
                s.log.reserve((rows as usize).min(MAX_RESERVE));
            }
        }
    }

    /// Restarts every noise stream from `seed` (and resets the sensors: [`SensorSuite::reset`]).
    pub fn reseed(&mut self, seed: u64) {
        self.seed = seed;
        for (i, s) in self.sensors.iter_mut().enumerate() {
            s.rng = Rng::new(stream_seed(seed, i, s.seed));
        }
        self.reset();
    }

    /// Clears the logs and the sensors' states (biases, odometry pose, the next measurement time:
    /// the next sample is measured by every sensor); the noise streams go on.
    pub fn reset(&mut self) {
        for s in &mut self.sensors {
            s.next_k = 0;
            s.last_t = None;
            s.log.clear();
            match &mut s.model {
                SensorState::Imu(imu) => {
                    imu.accel_bias = [0.0; 3];
                    imu.gyro_bias = [0.0; 3];
                }
                SensorState::Odometry(o) => {
                    o.prev.fill(0.0);
                    o.pose = [0.0; 3];
                }
                _ => {}
            }
        }
    }

    /// The suite's seed.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// The configurations it was built from.
    pub fn configs(&self) -> &[SensorConfig] {
        &self.configs
    }

    /// Number of sensors.
    pub fn len(&self) -> usize {
        self.sensors.len()
    }

    /// Whether there is no sensor.
    pub fn is_empty(&self) -> bool {
        self.sensors.is_empty()
    }

    /// The logs, in the order of the configurations.
    pub fn logs(&self) -> impl ExactSizeIterator<Item = &SensorLog> {
        self.sensors.iter().map(|s| &s.log)
    }

    /// The log of sensor `name`.
    pub fn log(&self, name: &str) -> Option<&SensorLog> {
        self.logs().find(|l| l.name == name)
    }

    /// The logs, taken out of the suite.
    pub fn into_logs(self) -> Vec<SensorLog> {
        self.sensors.into_iter().map(|s| s.log).collect()
    }

    /// Observes sample `s`: every sensor whose next measurement is due takes it.
    pub fn observe(&mut self, s: &Sample<'_>) {
        let model = &*self.model;
        for sensor in &mut self.sensors {
            let period = 1.0 / sensor.rate;
            let due = sensor.next_k as f64 * period - 1e-9 * period;
            if s.t < due {
                continue;
            }
            sensor.measure(s, model, self.history);
            // The next measurement after this one; on a grid coarser than the period (no grid
            // check), measurements are skipped rather than bunched.
            let k = (s.t * sensor.rate + 1e-9).floor();
            sensor.next_k = if k.is_finite() && k >= 0.0 {
                (k as u64).max(sensor.next_k) + 1
            } else {
                sensor.next_k + 1
            };
        }
    }
}

impl SampleObserver for SensorSuite {
    fn on_sample(&mut self, sample: &Sample<'_>) -> ControlFlow<()> {
        self.observe(sample);
        ControlFlow::Continue(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rng_is_reproducible_and_normal() {
        let mut a = Rng::new(7);
        let mut b = Rng::new(7);
        let mut c = Rng::new(8);
        let xs: Vec<f64> = (0..10_000).map(|_| a.normal()).collect();
        let ys: Vec<f64> = (0..10_000).map(|_| b.normal()).collect();
        assert_eq!(xs, ys);
        assert_ne!(xs[0], c.normal());
        let mean = xs.iter().sum::<f64>() / xs.len() as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / xs.len() as f64;
        assert!(
            mean.abs() < 0.05 && (var - 1.0).abs() < 0.05,
            "{mean} {var}"
        );
    }

    #[test]
    fn encoder_quantizes_down() {
        assert_eq!(encoder(-0.001, 100).0, -1.0);
        let (t, a) = encoder(1.0, 100);
        assert_eq!(t, (100.0 / std::f64::consts::TAU).floor());
        assert!(a <= 1.0 && 1.0 - a < std::f64::consts::TAU / 100.0);
    }
}
