//! naxle-mcap: MCAP recordings of naxle runs.
//!
//! [`McapRecorder`] is a [`naxle_core::SampleObserver`]: attach it to [`naxle_core::run`] and every
//! output sample is written to the topics below; [`McapRecorder::finish`] then writes the terrain
//! under the path (`/terrain`), the `naxle` metadata record (configuration, solver statistics,
//! summary figures), the scenario file as an attachment when there is one, and an error record
//! when the run failed, and moves the file into place. [`write_trajectory`] does the same from a finished in-memory [`naxle_core::Trajectory`];
//! [`read_recording`] reads a file back.
//!
//! Layout (format 2: protobuf messages, `log_time = publish_time` = simulated time in ns, or
//! simulated time plus the wall-clock start with [`TimeBase::Wall`]; the in-message
//! `timestamp` is the same time as `{sec, nsec}`, and `t` the simulated time in s). Full
//! description, with every field and unit: `docs/recording.md`.
//!
//! | topic           | schema                     | messages                                     |
//! |-----------------|----------------------------|----------------------------------------------|
//! | `/naxle/trajectory` | `naxle.TrajectoryBlock` | the exact record: every sample's `t`, `q`, `v`, `tau`, `input_work`, `dissipated`, bit for bit, 1000 samples per message (the `blocks` module's code) |
//! | `/naxle/body`   | `naxle.Body`               | 1 per viewer update ([`RecordOptions::view_rate`], default 25 Hz) |
//! | `/naxle/wheels` | `naxle.Wheels`             | 1 per viewer update                          |
//! | `/naxle/energy` | `naxle.Energy`             | 1 per viewer update                          |
//! | `/tf`           | `foxglove.FrameTransforms` | 1 per viewer update (world→base_link, base_link→wheel_j) |
//! | `/scene`        | `foxglove.SceneUpdate`     | 1 per run: body and wheels, frame-locked; the surface patches on the ground (`patch_k`) |
//! | `/naxle/trail`  | `foxglove.SceneUpdate`     | 1 per viewer update, at most 50 Hz: one more segment of the path of `G` |
//! | `/naxle/forces` | `foxglove.SceneUpdate`     | 1 per viewer update, at most 50 Hz, with [`RecordOptions::forces`]: traction arrows |
//! | `/terrain`      | `foxglove.SceneUpdate`     | 1 per run                                    |
//! | `/naxle/sensors/<name>` | `naxle.<Kind>Measurement` | 1 per measurement of the sensor, at its time |
//! | `/naxle/sensors/<name>/pose`, `/truth_pose` | `foxglove.PoseInFrame` | odometry: 1 per measurement |
//!
//! The sensor topics exist in a recording with sensors ([`McapRecorder::create_with_sensors`],
//! [`write_run`]): one per sensor, its message built from the kind's channels
//! ([`naxle_core::SensorKind::channels`]): `timestamp`, `t` (the measurement time), `truth` (a
//! nested message with the ground truth of every channel), then one field per channel named as
//! the channel (`double` for width 1, packed `repeated double` otherwise). An odometry's pose and
//! true pose are also drawn as `foxglove.PoseInFrame` in `world` (at `z = 0`). The metadata's
//! `sensors` lists `name`, `kind`, `rate` and `topic` of each; [`Recording::sensors`] reads
//! them back.
//!
//! The wheel frame `wheel_j` sits at the wheel centre of MODEL.md v2 §3: horizontally at the
//! contact point `C_j = r_G + R c_j`, vertically at `r + f_j` in the world, `f_j` the terrain
//! height under `C_j` (`/naxle/wheels` field `terrain_height`). `/terrain` is one entity `terrain`
//! in the `world` frame: a triangle mesh of the terrain over the path's bounding box plus 1 m
//! (at most 120 × 120 vertices, no finer than 0.02 m, coloured by height; a single quad at
//! `z = 0` on flat ground), logged at the first sample's time but written at the end of the file
//! (in a chunk of its own).
//!
//! Metadata records: `naxle` (always) and `naxle.error` (only when the run failed). `naxle` holds
//! `format` ([`FORMAT_VERSION`]; absent from the JSON files of format 1), `model_version`
//! ([`MODEL_VERSION`]; absent before v2), `time_base` and `time_offset_ns`, `traction_point`
//! (`contact` or `mount`), `terrain` (the list of terrain components, `[]` for flat ground),
//! `surface_labels` (the names of the surfaces the wheels' `surface` counts: the base surface,
//! then the patches'; `naxle_core::SurfacePatches::surface_labels`) and `surface_patches` (how
//! many patches), the robot, surface, torque, solver and initial state, and the run's statistics
//! and [`Figures`].
//!
//! The surface patches are drawn in `/scene` (entities `patch_k` in `world`): flat,
//! semi-transparent fills a few millimetres above the ground, coloured by surface, clipped to a
//! box around the start (`docs/recording.md`, "Surface patches").
//!
//! [`read_recording`] reads every layout naxle has written: the exact record (the per-wheel
//! outputs and the kinetic and potential energies recomputed from its states in the world of
//! the metadata's `world`), the protobuf files of format 2 before it (`/naxle/state` and every
//! topic at every sample), and the JSON files of format 1 (`jsonschema` schemas, one
//! `foxglove.FrameTransform` per transform, `/scene` every sample).
//!
//! ```
//! use naxle_core::{run, ScenarioConfig};
//! use naxle_mcap::{read_recording, McapRecorder, RunInfo};
//! let mut config = ScenarioConfig::preset("paper-case1").unwrap();
//! config.t_end = 0.02;
//! config.solver.dt_out = 0.01;
//! let sc = config.build().unwrap();
//! let dir = tempfile::tempdir().unwrap();
//! let path = dir.path().join("run.mcap");
//! let info = RunInfo::from_scenario("paper-case1", &config).unwrap();
//! let mut rec = McapRecorder::create(&path, &sc.model, &sc.world, info).unwrap();
//! let summary = run(&sc.model, &sc.world, sc.torque_input(), &sc.options, &mut rec).unwrap();
//! rec.finish(&summary).unwrap();
//! let r = read_recording(&path).unwrap();
//! assert_eq!(r.trajectory.t, vec![0.0, 0.01, 0.02]);
//! assert_eq!(r.trajectory.q.len(), 3 * r.trajectory.nq);
//! assert_eq!(r.count("/terrain"), 1);
//! ```
#![warn(missing_docs)]

mod blocks;
mod figures;
mod info;
mod live;
mod messages;
mod patches;
mod proto;
mod reader;
mod sensors;
mod terrain;
mod writer;

pub use blocks::{trajectory_columns, TRAJECTORY_TOPIC};
pub use figures::Figures;
pub use info::{input_json, schedule_json, RunInfo, ScenarioFile};
pub use live::LiveOptions;
pub use reader::{read_recording, visit_messages, Recording, TopicInfo, MAX_RECORD_BYTES};
pub use sensors::SENSOR_TOPIC_PREFIX;
pub use writer::{
    temporary_path, write_run, write_trajectory, write_trajectory_with, FinishedRun, McapRecorder,
    OutputFile, RecordOptions, TimeBase, DEFAULT_VIEW_RATE, WORLD_INLINE_BYTES,
};

/// The viewer topics of a sample, in the order they are written, at
/// [`RecordOptions::view_rate`] (the recording also has the exact record
/// [`TRAJECTORY_TOPIC`], `/scene` once, `/naxle/trail` and `/naxle/forces` at the viewer rate
/// but at most at 50 Hz, and [`TERRAIN_TOPIC`], one message per run).
pub const TOPICS: &[&str] = &["/naxle/body", "/naxle/wheels", "/naxle/energy", "/tf"];

/// The version of the recording format, written to the `naxle` metadata record as `format`:
/// 2 for protobuf files with one `/scene` per run (files without the key are format 1, JSON).
pub const FORMAT_VERSION: u32 = 2;

/// The attachment holding a large world's JSON, zstd-compressed, when the metadata's `world`
/// is `{"attachment": "naxle-world.json.zst"}` (a world over [`WORLD_INLINE_BYTES`]: height
/// maps).
pub const WORLD_ATTACHMENT: &str = "naxle-world.json.zst";

/// The topic of the terrain mesh, one `foxglove.SceneUpdate` per run.
pub const TERRAIN_TOPIC: &str = "/terrain";

/// The version of the model (`docs/model.md`) the recordings follow, written to the `naxle`
/// metadata record as `model_version` (the text `2`; [`read_recording`] gives the number, as for
/// every value that parses as JSON).
pub const MODEL_VERSION: u32 = 2;

/// Name of the metadata record with the configuration and statistics.
pub const METADATA_NAME: &str = "naxle";
/// Name of the metadata record written when a run failed.
pub const ERROR_METADATA_NAME: &str = "naxle.error";

/// Errors of writing or reading a recording.
#[derive(Debug, thiserror::Error)]
pub enum McapError {
    /// A file could not be created, written, renamed or read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// The MCAP library failed (an I/O error of the library is [`McapError::Io`] when this
    /// crate makes the error, see [`McapError::from_mcap`]; its OS message is shown either way).
    #[error("{path}: MCAP error: {}", mcap_message(source))]
    Mcap {
        /// The file.
        path: String,
        /// The cause.
        source: mcap::McapError,
    },
    /// The file is not a naxle recording, or a record in it is malformed.
    #[error("{path}: {reason}")]
    Format {
        /// The file.
        path: String,
        /// What is wrong.
        reason: String,
    },
    /// The inputs disagree (e.g. a trajectory for another model).
    #[error("{0}")]
    Invalid(String),
}

/// The text of an error of the MCAP library, with the OS message of an I/O error (the
/// library's own text, "I/O error from writing, or reading a compression stream", drops it).
fn mcap_message(e: &mcap::McapError) -> String {
    match e {
        mcap::McapError::Io(io) => io.to_string(),
        other => other.to_string(),
    }
}

impl McapError {
    /// The error of the MCAP library `source` on the file `path`: [`McapError::Io`] when it is an
    /// I/O error (a full disk, ...), so that the OS error and its message are kept;
    /// [`McapError::Mcap`] otherwise.
    pub fn from_mcap(path: String, source: mcap::McapError) -> McapError {
        match source {
            mcap::McapError::Io(source) => McapError::Io { path, source },
            source => McapError::Mcap { path, source },
        }
    }

    /// The operating-system error behind this error, if there is one: a file that could not be
    /// created, written, renamed or read (also inside an error of the MCAP library).
    pub fn io_error(&self) -> Option<&std::io::Error> {
        match self {
            McapError::Io { source, .. } => Some(source),
            McapError::Mcap {
                source: mcap::McapError::Io(source),
                ..
            } => Some(source),
            _ => None,
        }
    }
}

/// Simulated time [s] as MCAP nanoseconds (negative times clamp to 0).
pub fn time_ns(t: f64) -> u64 {
    if t.is_finite() && t > 0.0 {
        (t * 1e9).round() as u64
    } else {
        0
    }
}
