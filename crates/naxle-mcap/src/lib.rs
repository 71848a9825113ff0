//! naxle-mcap: MCAP recordings of naxle runs.
//!
//! [`McapRecorder`] is a [`naxle_core::SampleObserver`]: attach it to [`naxle_core::run`] and every
//! output sample is written to the topics below; [`McapRecorder::finish`] then writes the `naxle`
//! metadata record (configuration, solver statistics, summary figures), the scenario file as an
//! attachment when there is one, and an error record when the run failed, and moves the file into
//! place. [`write_trajectory`] does the same from a finished in-memory [`naxle_core::Trajectory`];
//! [`read_recording`] reads a file back.
//!
//! Layout (JSON messages with `jsonschema` schemas; `log_time = publish_time` = simulated time in
//! ns, in-message `timestamp` the same as `{sec, nsec}`):
//!
//! | topic           | schema                    | per output sample        |
//! |-----------------|---------------------------|--------------------------|
//! | `/naxle/state`  | `naxle.State`             | 1                        |
//! | `/naxle/body`   | `naxle.Body`              | 1                        |
//! | `/naxle/wheels` | `naxle.Wheels`            | 1                        |
//! | `/naxle/energy` | `naxle.Energy`            | 1                        |
//! | `/tf`           | `foxglove.FrameTransform` | `1 + W` (world→base_link, base_link→wheel_j) |
//! | `/scene`        | `foxglove.SceneUpdate`    | 1                        |
//!
//! Metadata records: `naxle` (always) and `naxle.error` (only when the run failed).
//!
//! ```
//! use naxle_core::{run, ScenarioConfig, TorqueInput};
//! use naxle_mcap::{read_recording, McapRecorder, RunInfo};
//! let mut config = ScenarioConfig::preset("paper-case1").unwrap();
//! config.t_end = 0.02;
//! config.solver.dt_out = 0.01;
//! let sc = config.build().unwrap();
//! let dir = tempfile::tempdir().unwrap();
//! let path = dir.path().join("run.mcap");
//! let info = RunInfo::from_scenario("paper-case1", &config).unwrap();
//! let mut rec = McapRecorder::create(&path, &sc.model, info).unwrap();
//! let summary = run(&sc.model, &sc.surface, TorqueInput::Schedule(&sc.torque), &sc.options, &mut rec).unwrap();
//! rec.finish(&summary).unwrap();
//! let r = read_recording(&path).unwrap();
//! assert_eq!(r.t, vec![0.0, 0.01, 0.02]);
//! assert_eq!(r.q.len(), 3 * r.nq);
//! ```
#![warn(missing_docs)]

mod figures;
mod info;
mod messages;
mod reader;
mod writer;

pub use figures::Figures;
pub use info::{schedule_json, RunInfo, ScenarioFile};
pub use reader::{read_recording, visit_messages, Recording, TopicInfo};
pub use writer::{write_trajectory, McapRecorder};

/// The topics of a recording, in the order they are written for one sample.
pub const TOPICS: &[&str] = &[
    "/naxle/state",
    "/naxle/body",
    "/naxle/wheels",
    "/naxle/energy",
    "/tf",
    "/scene",
];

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
    /// The MCAP library failed.
    #[error("{path}: MCAP error: {source}")]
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

/// Simulated time [s] as MCAP nanoseconds (negative times clamp to 0).
pub fn time_ns(t: f64) -> u64 {
    if t.is_finite() && t > 0.0 {
        (t * 1e9).round() as u64
    } else {
        0
    }
}
