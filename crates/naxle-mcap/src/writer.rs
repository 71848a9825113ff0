//! The MCAP writer: a [`SampleObserver`] that records every sample.

use std::borrow::Cow;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use std::sync::mpsc::{sync_channel, Receiver, SyncSender};
use std::thread::JoinHandle;

use foxglove::messages::{FrameTransforms, SceneUpdate};
use mcap::records::{MessageHeader, Metadata};
use mcap::{Attachment, Compression, WriteOptions};
use naxle_core::{
    Model, RunSummary, Sample, SampleObserver, SensorLog, SensorSuite, SurfacePatches, Terrain,
    TractionPoint, Trajectory, World,
};
use serde_json::{json, Value};

use crate::blocks::{column_count, trajectory_columns, BlockWriter, TRAJECTORY_TOPIC};
use crate::figures::Figures;
use crate::info::RunInfo;
use crate::live::{LiveOptions, LiveServer};
use crate::messages::{self, Encoder, Geometry, SampleRecord};
use crate::patches::patch_entities;
use crate::proto;
use crate::sensors::{sensor_topics, Feed, Layout, SensorEncoder};
use crate::terrain::{terrain_update, PathBounds};
use crate::{
    time_ns, McapError, ERROR_METADATA_NAME, FORMAT_VERSION, METADATA_NAME, MODEL_VERSION,
    TERRAIN_TOPIC,
};

/// How a recording is written: the options of [`McapRecorder::create_with`].
#[derive(Clone, Debug, PartialEq)]
pub struct RecordOptions {
    /// The time base of log times and message timestamps.
    pub time_base: TimeBase,
    /// Whether to draw the traction force of every wheel on `/naxle/forces`.
    pub forces: bool,
    /// Serve the run on a Foxglove WebSocket while it records (needs the `live` feature).
    pub live: Option<LiveOptions>,
    /// Pace the recording (and so the run) at this many times real time: the writer holds each
    /// sample until it is due, and the bounded queue holds the simulation (`None`: as fast as
    /// possible). Finite and > 0.
    pub realtime: Option<f64>,
    /// Rate [Hz, simulated time] of the viewer topics (`/naxle/body`, `/naxle/wheels`,
    /// `/naxle/energy`, `/tf`, and at most 50 Hz of them `/naxle/trail`, `/naxle/forces`): > 0,
    /// default [`DEFAULT_VIEW_RATE`]; `f64::INFINITY` writes them at every sample. The exact record
    /// (`/naxle/trajectory`) has every sample whatever the rate.
    pub view_rate: f64,
}

impl RecordOptions {
    /// Checks the options: the real-time factor (finite, > 0) and the live view's host.
    pub fn check(&self) -> Result<(), McapError> {
        if self.view_rate.is_nan() || self.view_rate <= 0.0 {
            return Err(McapError::Invalid(format!(
                "view_rate = {}: the viewer topics' rate must be > 0 Hz (inf: every sample)",
                self.view_rate
            )));
        }
        if let Some(f) = self.realtime {
            if !(f.is_finite() && f > 0.0) {
                return Err(McapError::Invalid(format!(
                    "realtime = {f}: the real-time factor must be finite and > 0"
                )));
            }
        }
        match &self.live {
            Some(live) => live.check(),
            None => Ok(()),
        }
    }
}

impl Default for RecordOptions {
    fn default() -> Self {
        RecordOptions {
            time_base: TimeBase::Sim,
            forces: false,
            live: None,
            realtime: None,
            view_rate: DEFAULT_VIEW_RATE,
        }
    }
}

impl RecordOptions {
    /// The period of the viewer topics [ns] (0: every sample).
    pub fn view_period_ns(&self) -> u64 {
        // `as` saturates: a rate below 1e-9 Hz is a period of u64::MAX ns.
        (1e9 / self.view_rate).round() as u64
    }
}

/// The time base of a recording's log times and message timestamps (the `t` field of every
/// naxle message is the simulated time either way).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TimeBase {
    /// Simulated time: the run starts at 0 ns (1970-01-01 in a viewer that shows dates).
    Sim,
    /// Simulated time offset by the wall-clock time at which the recording started, so that a
    /// viewer shows the date of the run.
    Wall,
}

impl TimeBase {
    /// The name used in the metadata and on the command line (`sim`, `wall`).
    pub fn name(self) -> &'static str {
        match self {
            TimeBase::Sim => "sim",
            TimeBase::Wall => "wall",
        }
    }

    /// The time base of a [`TimeBase::name`]; an error names the value and what is allowed.
    pub fn from_name(name: &str) -> Result<TimeBase, McapError> {
        [TimeBase::Sim, TimeBase::Wall]
            .into_iter()
            .find(|t| t.name() == name)
            .ok_or_else(|| {
                McapError::Invalid(format!(
                    "time_base = {name:?}: expected \"sim\" or \"wall\""
                ))
            })
    }
}

/// The per-sample and viewer channels, in the order they are declared in the file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(usize)]
enum Ch {
    Body,
    Wheels,
    Energy,
    Tf,
    Scene,
    Trail,
    Forces,
    Terrain,
    Trajectory,
}

/// Number of channels.
const CHANNELS: usize = 9;

/// The topics of [`Ch`], in its order.
const CHANNEL_TOPICS: [&str; CHANNELS] = [
    "/naxle/body",
    "/naxle/wheels",
    "/naxle/energy",
    "/tf",
    "/scene",
    "/naxle/trail",
    "/naxle/forces",
    TERRAIN_TOPIC,
    TRAJECTORY_TOPIC,
];

/// Samples a recorder may hold in its queue before the simulation waits for the writer.
const QUEUE: usize = 1024;

/// Samples sent to the writer together: one wake-up of the writer thread per batch, not per
/// sample (a wake-up costs a few µs on a VM, as much as encoding a sample).
const BATCH: usize = 128;

/// The default rate of the viewer topics ([`RecordOptions::view_rate`]): 25 Hz of simulated
/// time (a period of 40 ms, on the grid of every usual output period), a video's frame rate
/// for the 3D view and plots, a fortieth of the samples at 1 ms (docs/recording.md).
pub const DEFAULT_VIEW_RATE: f64 = 25.0;

/// The shortest period of the scene updates (`/naxle/trail`, `/naxle/forces`): 50 Hz at most,
/// whatever the viewer rate (a trail segment per sample would be thousands of entities).
pub const MIN_SCENE_PERIOD_NS: u64 = 20_000_000;

/// The largest world (its JSON) kept in the metadata record itself; a larger one (a height map)
/// is attached, zstd-compressed, as [`crate::WORLD_ATTACHMENT`] (a metadata record is not
/// compressed, and a reader takes records of at most [`crate::MAX_RECORD_BYTES`]).
pub const WORLD_INLINE_BYTES: usize = 1 << 20;

/// The metadata's `world` and, for a large world, its attachment.
fn world_record(
    world: &World,
    shown: &str,
) -> Result<(String, Option<crate::info::ScenarioFile>), McapError> {
    let text = world.to_json_value().to_string();
    if text.len() <= WORLD_INLINE_BYTES {
        return Ok((text, None));
    }
    let data = zstd::bulk::compress(text.as_bytes(), 3).map_err(|source| McapError::Io {
        path: shown.to_string(),
        source,
    })?;
    let reference = json!({ "attachment": crate::WORLD_ATTACHMENT }).to_string();
    Ok((
        reference,
        Some(crate::info::ScenarioFile {
            name: crate::WORLD_ATTACHMENT.into(),
            media_type: "application/zstd".into(),
            data,
        }),
    ))
}

/// What the simulation thread sends the writer thread.
enum Job {
    /// The first `n` samples of the batch.
    Samples(Vec<SampleRecord>, usize),
    Finish(Box<FinishJob>),
}

/// What [`McapRecorder::finish`] hands the writer thread.
struct FinishJob {
    terrain: Terrain,
    bounds: Option<[f64; 4]>,
    first_ns: u64,
    metadata: BTreeMap<String, String>,
    error_record: Option<BTreeMap<String, String>>,
    attachments: Vec<crate::info::ScenarioFile>,
}

/// Writes a run to an MCAP file as it goes (see the crate docs for the layout).
///
/// Encoding, compression and I/O run on a writer thread of the recorder's own, fed by a
/// bounded queue of [`QUEUE`] samples in batches of [`BATCH`]: the simulation only copies each
/// sample. A full queue
/// makes the simulation wait (no sample is ever dropped); a write error ends the writer, and the
/// next sample (or [`McapRecorder::finish`]) returns it, with the operating system's message.
///
/// The file is written through an [`OutputFile`]: under a temporary name in the same directory,
/// renamed to its final name by [`McapRecorder::finish`]; a recorder dropped without `finish`
/// removes it, so an aborted run never leaves a half-written file under the final name.
pub struct McapRecorder {
    tx: Option<SyncSender<Job>>,
    /// Batches the writer is done with (their buffers are reused).
    recycled: Receiver<Vec<SampleRecord>>,
    /// The batch being filled, and how many of its samples are filled.
    batch: Vec<SampleRecord>,
    filled: usize,
    thread: Option<JoinHandle<Result<PathBuf, McapError>>>,
    path: PathBuf,
    nq: usize,
    nv: usize,
    n_wheels: usize,
    q_names: Vec<String>,
    v_names: Vec<String>,
    figures: Figures,
    last_ns: u64,
    /// Time of the first sample [ns] (the `/terrain` message's).
    first_ns: Option<u64>,
    /// The path of `G` so far (what `/terrain` covers).
    bounds: PathBounds,
    terrain: Terrain,
    /// Labels of the world's surfaces by index (the `surface` wheel output), and the number of
    /// patches: the metadata's `surface_labels` and `surface_patches`.
    surface_labels: Vec<String>,
    patch_count: usize,
    traction_point: TractionPoint,
    /// The columns of `/naxle/trajectory` (the metadata's `trajectory_columns`).
    trajectory_columns: Vec<String>,
    /// The metadata's `world`: the world as JSON (what a reader rebuilds it from), or, for a
    /// world larger than [`WORLD_INLINE_BYTES`], a reference to [`Self::world_attachment`].
    world: String,
    /// A large world's JSON, zstd-compressed ([`crate::WORLD_ATTACHMENT`]).
    world_attachment: Option<crate::info::ScenarioFile>,
    /// The sensors recorded, when there are any: where their measurements come from, and their
    /// layouts (the metadata's `sensors`).
    feed: Option<Feed>,
    sensor_layouts: Vec<Layout>,
    failure: Option<McapError>,
    info: RunInfo,
    options: RecordOptions,
    /// Added to every log time [ns] (the wall-clock start with [`TimeBase::Wall`]).
    offset_ns: u64,
    live_port: Option<u16>,
    /// Set when the run was interrupted (or the recorder dropped): the writer stops pacing and
    /// writes what is queued at once (a Ctrl-C of a `--realtime` run does not wait for the
    /// queue to play out).
    unpaced: std::sync::Arc<std::sync::atomic::AtomicBool>,
}

/// Output files created so far by this process: with the process id, it makes each temporary
/// name unique, so that writers of one process (threads writing the same path, say) never share
/// one.
static TMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// The temporary name of a file being written to `path`: `.naxle-{pid}-{n}.tmp` in the same
/// directory (so that the final rename stays on one file system), unique per call, and short,
/// so that any valid final name has a valid temporary name.
pub fn temporary_path(path: &Path) -> PathBuf {
    let n = TMP_COUNTER.fetch_add(1, Ordering::Relaxed);
    path.with_file_name(format!(".naxle-{}-{n}.tmp", std::process::id()))
}

/// An output file that never leaves a partial file under its final name: it is written under
/// [`temporary_path`] and moved into place by [`OutputFile::persist`]; dropped without
/// `persist` (an error, a panic, a failed run), it removes the temporary file. What was at the
/// final name before is replaced only by `persist`, and only by the complete file.
///
/// An output that exists and is not a regular file — a character device such as `/dev/null` or
/// `/dev/full`, a named pipe — is written in place instead: there is no file to replace (a
/// rename would replace the device node itself), and nothing to remove. A block device (a disk)
/// is refused.
///
/// Recordings ([`McapRecorder`]) and the CSV of `naxle sweep` are written this way.
#[derive(Debug)]
pub struct OutputFile {
    file: File,
    path: PathBuf,
    /// The temporary file, until it is persisted; `None` for an output written in place.
    tmp: Option<PathBuf>,
}

impl OutputFile {
    /// Creates the temporary file for `path` (or opens `path` itself when it exists and is not
    /// a regular file).
    ///
    /// # Errors
    /// The error of creating the file (a missing or unwritable directory, no space left, ...);
    /// [`std::io::ErrorKind::InvalidInput`] for a block device (a disk), which is never
    /// written.
    pub fn create(path: impl AsRef<Path>) -> std::io::Result<OutputFile> {
        let path = path.as_ref().to_path_buf();
        let meta = std::fs::metadata(&path).ok();
        #[cfg(unix)]
        {
            use std::os::unix::fs::FileTypeExt;
            if meta
                .as_ref()
                .is_some_and(|m| m.file_type().is_block_device())
            {
                return Err(std::io::Error::new(
                    std::io::ErrorKind::InvalidInput,
                    "a block device (a disk): no recording or CSV is written onto one",
                ));
            }
        }
        let in_place = meta.is_some_and(|m| !m.is_file() && !m.is_dir());
        if in_place {
            let file = std::fs::OpenOptions::new().write(true).open(&path)?;
            return Ok(OutputFile {
                file,
                path,
                tmp: None,
            });
        }
        let tmp = temporary_path(&path);
        let file = File::create(&tmp)?;
        Ok(OutputFile {
            file,
            path,
            tmp: Some(tmp),
        })
    }

    /// The final path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The path written to now: the temporary file, or the final path for an output written in
    /// place.
    pub fn writing_path(&self) -> &Path {
        self.tmp.as_deref().unwrap_or(&self.path)
    }

    /// Flushes the file to the disk (`fsync`) and renames it to its final path, which it
    /// returns.
    ///
    /// # Errors
    /// The error of the `fsync` or of the rename; the temporary file is then removed.
    pub fn persist(mut self) -> std::io::Result<PathBuf> {
        match self.tmp.take() {
            None => Ok(self.path.clone()),
            Some(tmp) => {
                let done = self
                    .file
                    .sync_all()
                    .and_then(|()| std::fs::rename(&tmp, &self.path));
                if done.is_err() {
                    let _ = std::fs::remove_file(&tmp);
                }
                done.map(|()| self.path.clone())
            }
        }
    }
}

impl Drop for OutputFile {
    fn drop(&mut self) {
        if let Some(tmp) = self.tmp.take() {
            let _ = std::fs::remove_file(tmp);
        }
    }
}

impl std::io::Write for OutputFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.file.write(buf)
    }
    fn write_all(&mut self, buf: &[u8]) -> std::io::Result<()> {
        self.file.write_all(buf)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.file.flush()
    }
}

impl std::io::Seek for OutputFile {
    fn seek(&mut self, pos: std::io::SeekFrom) -> std::io::Result<u64> {
        self.file.seek(pos)
    }
}

impl McapRecorder {
    /// Creates the (temporary) file, writes the schemas and channels and starts the writer
    /// thread, with the default [`RecordOptions`]. `world` is the world the run drives in (the
    /// simulation's): [`McapRecorder::finish`] draws its terrain under the path on `/terrain`,
    /// its surface patches are drawn on the ground in `/scene`, and the metadata names its
    /// surfaces (`surface_labels`).
    pub fn create(
        path: impl AsRef<Path>,
        model: &Model,
        world: &World,
        info: RunInfo,
    ) -> Result<McapRecorder, McapError> {
        McapRecorder::create_with(path, model, world, info, RecordOptions::default())
    }

    /// [`McapRecorder::create`] with `options`.
    pub fn create_with(
        path: impl AsRef<Path>,
        model: &Model,
        world: &World,
        info: RunInfo,
        options: RecordOptions,
    ) -> Result<McapRecorder, McapError> {
        McapRecorder::create_inner(Some(path.as_ref()), model, world, info, options, None)
    }

    /// [`McapRecorder::create_with`], recording the measurements of `sensors` too: the
    /// recorder resets the suite and feeds it every sample it records, and writes each
    /// measurement, with its ground truth, on `/naxle/sensors/<name>` at the measurement's time
    /// (an odometry also on `/naxle/sensors/<name>/pose` and `/truth_pose`, as
    /// `foxglove.PoseInFrame`); the metadata's `sensors` lists them. The measurements equal,
    /// bit for bit, those of [`naxle_core::simulate_with_sensors`] with the same suite (and
    /// seed) on the same run. The suite's periods should be multiples of the output grid
    /// ([`SensorSuite::check_grid`] with `solver.dt_out`), as for a run in memory.
    ///
    /// # Errors
    /// Those of [`McapRecorder::create_with`]; [`McapError::Invalid`] when the suite is for a
    /// model with another number of wheels.
    pub fn create_with_sensors(
        path: impl AsRef<Path>,
        model: &Model,
        world: &World,
        info: RunInfo,
        options: RecordOptions,
        sensors: SensorSuite,
    ) -> Result<McapRecorder, McapError> {
        let feed = Feed::suite(sensors);
        check_layouts(&feed.layouts(), model)?;
        McapRecorder::create_inner(Some(path.as_ref()), model, world, info, options, Some(feed))
    }

    /// A recorder without a file: the live view alone ([`RecordOptions::live`] must be set),
    /// for a run that should be watched and not kept. [`McapRecorder::finish`] returns an empty
    /// path.
    pub fn live_only(
        model: &Model,
        world: &World,
        options: RecordOptions,
    ) -> Result<McapRecorder, McapError> {
        McapRecorder::live_only_with(model, world, options, None)
    }

    /// [`McapRecorder::live_only`] serving the measurements of `sensors` too, on the topics of
    /// [`McapRecorder::create_with_sensors`].
    pub fn live_only_with_sensors(
        model: &Model,
        world: &World,
        options: RecordOptions,
        sensors: SensorSuite,
    ) -> Result<McapRecorder, McapError> {
        let feed = Feed::suite(sensors);
        check_layouts(&feed.layouts(), model)?;
        McapRecorder::live_only_with(model, world, options, Some(feed))
    }

    fn live_only_with(
        model: &Model,
        world: &World,
        options: RecordOptions,
        feed: Option<Feed>,
    ) -> Result<McapRecorder, McapError> {
        if options.live.is_none() {
            return Err(McapError::Invalid(
                "a recorder without a file needs a live view (RecordOptions::live)".into(),
            ));
        }
        let info = RunInfo {
            name: "live".into(),
            robot: Value::Null,
            surface: Value::Null,
            terrain: Value::Null,
            torque: Value::Null,
            solver: Value::Null,
            t_end: 0.0,
            initial: Value::Null,
            scenario_file: None,
        };
        McapRecorder::create_inner(None, model, world, info, options, feed)
    }

    fn create_inner(
        path: Option<&Path>,
        model: &Model,
        world: &World,
        info: RunInfo,
        options: RecordOptions,
        feed: Option<Feed>,
    ) -> Result<McapRecorder, McapError> {
        options.check()?;
        // An empty suite (or no logs) records nothing of sensors.
        let feed = feed.filter(|f| !f.layouts().is_empty());
        let sensor_layouts = feed.as_ref().map(Feed::layouts).unwrap_or_default();
        let extra = sensor_topics(&sensor_layouts);
        let shown = path.map_or_else(|| "the live view".into(), |p| p.display().to_string());
        let mcap_err = |source| McapError::from_mcap(shown.clone(), source);
        let mut channels = vec![0u16; CHANNELS + extra.len()];
        let mut declared = Vec::with_capacity(CHANNELS + extra.len());
        let mut writer = None;
        if let Some(path) = path {
            let file = OutputFile::create(path).map_err(|source| McapError::Io {
                path: shown.clone(),
                source,
            })?;
            let mut w = WriteOptions::new()
                .compression(Some(Compression::Zstd))
                // Level 1: the fastest of zstd's levels; level 3 (the default) saves ~4 % of the
                // bytes for ~25 % more time (docs/performance.md).
                .compression_level(1)
                // Chunks smaller than level 1's 512 KiB window keep zstd on its contiguous-input
                // path (a frame that outgrows the window wraps zstd's input buffer onto the slower
                // external-dictionary matcher).
                .chunk_size(Some(256 << 10))
                // zstd's worker threads would compete with the simulation for the cores.
                .compression_threads(0)
                .library(format!("naxle-mcap {}", env!("CARGO_PKG_VERSION")))
                .profile("")
                .create(BufWriter::new(file))
                .map_err(mcap_err)?;
            for (k, topic) in CHANNEL_TOPICS.iter().enumerate() {
                let (name, data) = channel_schema(k);
                let schema_id = w.add_schema(&name, "protobuf", &data).map_err(mcap_err)?;
                channels[k] = w
                    .add_channel(schema_id, topic, "protobuf", &BTreeMap::new())
                    .map_err(mcap_err)?;
            }
            for (k, (topic, name, data)) in extra.iter().enumerate() {
                let schema_id = w.add_schema(name, "protobuf", data).map_err(mcap_err)?;
                channels[CHANNELS + k] = w
                    .add_channel(schema_id, topic, "protobuf", &BTreeMap::new())
                    .map_err(mcap_err)?;
            }
            writer = Some(w);
        }
        // The live view serves what a viewer draws: not the exact record.
        for (k, topic) in CHANNEL_TOPICS.iter().enumerate() {
            let (name, data) = channel_schema(k);
            declared.push((k != Ch::Trajectory as usize).then_some((*topic, name, data)));
        }
        for (topic, name, data) in &extra {
            declared.push(Some((topic.as_str(), name.clone(), data.clone())));
        }
        let live = match &options.live {
            Some(l) => Some(LiveServer::start(l, &declared)?),
            None => None,
        };
        let live_port = live.as_ref().map(LiveServer::port);
        let geometry = Geometry::new(model);
        let weight = model.gravity
            * (model.body_mass
                + model.n_wheels as f64
                    * (model.wheel_mass + model.wheels.first().map_or(0.0, |w| w.particle_mass)));
        let unpaced = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let (world_json, world_attachment) = world_record(world, &shown)?;
        let sink = Sink {
            out: Output {
                writer,
                path: shown,
                channels,
                sequence: 0,
                live,
            },
            encoder: Encoder::new(&geometry),
            sensors: SensorEncoder::new(sensor_layouts.clone()),
            geometry,
            forces: options.forces,
            force_scale: messages::force_scale(weight),
            blocks: BlockWriter::new(column_count(model.nq, model.nv, model.n_wheels)),
            view_period_ns: options.view_period_ns(),
            next_viewer_ns: 0,
            next_scene_ns: 0,
            trail_point: None,
            last_point: None,
            trail_segments: 0,
            scene_written: false,
            patches: world.patches.clone(),
            terrain: world.terrain.clone(),
            realtime: options.realtime,
            pace_start: None,
            unpaced: unpaced.clone(),
        };
        let (tx, rx) = sync_channel::<Job>(QUEUE / BATCH);
        let (recycle, recycled) = std::sync::mpsc::channel();
        let thread = std::thread::Builder::new()
            .name("naxle-mcap-writer".into())
            .spawn(move || sink.run(rx, recycle))
            .map_err(|source| McapError::Io {
                path: path.map_or_else(String::new, |p| p.display().to_string()),
                source,
            })?;
        let offset_ns = match options.time_base {
            TimeBase::Sim => 0,
            TimeBase::Wall => std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX)),
        };
        Ok(McapRecorder {
            tx: Some(tx),
            recycled,
            batch: Vec::with_capacity(BATCH),
            filled: 0,
            thread: Some(thread),
            path: path.map(Path::to_path_buf).unwrap_or_default(),
            nq: model.nq,
            nv: model.nv,
            n_wheels: model.n_wheels,
            q_names: model.q_names(),
            v_names: model.v_names(),
            figures: Figures::default(),
            last_ns: 0,
            first_ns: None,
            bounds: PathBounds::new(),
            terrain: world.terrain.clone(),
            surface_labels: world.surface_labels(),
            patch_count: world.patches.len(),
            traction_point: model.config().traction_point,
            trajectory_columns: trajectory_columns(model),
            world: world_json,
            world_attachment,
            feed,
            sensor_layouts,
            failure: None,
            info,
            options,
            offset_ns,
            live_port,
            unpaced,
        })
    }

    /// The port of the live view, when [`RecordOptions::live`] started one.
    pub fn live_port(&self) -> Option<u16> {
        self.live_port
    }

    /// The final path of the file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The summary figures of the samples written so far.
    pub fn figures(&self) -> &Figures {
        &self.figures
    }

    /// Number of samples written.
    pub fn samples(&self) -> u64 {
        self.figures.samples
    }

    /// The error the writer thread ended with (it ends only on an error or at `finish`).
    fn writer_error(&mut self) -> McapError {
        self.tx = None;
        match self.thread.take().map(JoinHandle::join) {
            Some(Ok(Err(e))) => e,
            Some(Ok(Ok(_))) => McapError::Invalid("the recording was already finished".into()),
            Some(Err(_)) => McapError::Invalid(format!(
                "{}: the MCAP writer thread panicked",
                self.path.display()
            )),
            None => McapError::Invalid("the recorder already finished".into()),
        }
    }

    /// Queues one sample for every per-sample topic (all but `/terrain`, which
    /// [`McapRecorder::finish`] writes). An error is the writer's: the sample before which it
    /// failed, or one before it (the queue holds up to [`QUEUE`] samples).
    pub fn write_sample(&mut self, s: &Sample<'_>) -> Result<(), McapError> {
        if s.q.len() != self.nq
            || s.v.len() != self.nv
            || s.tau.len() != self.n_wheels
            || s.wheels.columns().iter().any(|c| c.len() != self.n_wheels)
        {
            return Err(McapError::Invalid(format!(
                "sample sizes (q {}, v {}, tau {}, per-wheel outputs {:?}) do not match the model \
                 (nq {}, nv {}, W {})",
                s.q.len(),
                s.v.len(),
                s.tau.len(),
                s.wheels.columns().map(|c| c.len()),
                self.nq,
                self.nv,
                self.n_wheels
            )));
        }
        if let Some(e) = self.failure.take() {
            return Err(e);
        }
        // Messages must be in non-decreasing time.
        let ns = time_ns(s.t)
            .saturating_add(self.offset_ns)
            .max(self.last_ns);
        self.last_ns = ns;
        self.first_ns.get_or_insert(ns);
        self.bounds.add(s.q[0], s.q[1]);
        self.figures.add(s);
        if self.filled == self.batch.len() {
            self.batch.push(SampleRecord::default());
        }
        let record = &mut self.batch[self.filled];
        record.fill(ns, s, self.figures.initial_energy);
        if let Some(feed) = &mut self.feed {
            feed.sample(s, ns, self.offset_ns, &mut record.sensors);
        }
        self.filled += 1;
        if self.filled == BATCH {
            self.send_batch()
        } else {
            Ok(())
        }
    }

    /// Sends the samples of the current batch to the writer.
    fn send_batch(&mut self) -> Result<(), McapError> {
        if self.filled == 0 {
            return Ok(());
        }
        let next = self
            .recycled
            .try_recv()
            .unwrap_or_else(|_| Vec::with_capacity(BATCH));
        let batch = std::mem::replace(&mut self.batch, next);
        let n = std::mem::take(&mut self.filled);
        let sent = match &self.tx {
            Some(tx) => tx.send(Job::Samples(batch, n)).is_ok(),
            None => false,
        };
        if sent {
            Ok(())
        } else {
            Err(self.writer_error())
        }
    }

    /// Writes the `/terrain` message (the terrain under the path of the samples written, stamped
    /// with the first sample's time, in a chunk of its own), the metadata record(s) and the
    /// attachment, finishes the MCAP file (checking the result), and moves it to its final path.
    /// `summary` is how the run ended: its error, if any, goes into a `naxle.error` metadata
    /// record. A write error met during the run is returned here.
    pub fn finish(mut self, summary: &RunSummary) -> Result<PathBuf, McapError> {
        self.finish_in_place(summary)
    }

    /// [`McapRecorder::finish`] through a `&mut` (for a recorder held as a trait object); the
    /// recorder is spent afterwards (a second call is an error).
    pub fn finish_in_place(&mut self, summary: &RunSummary) -> Result<PathBuf, McapError> {
        if let Some(e) = self.failure.take() {
            return Err(e);
        }
        if summary
            .error
            .as_ref()
            .is_some_and(|e| error_kind(e) == "interrupted")
        {
            self.unpaced
                .store(true, std::sync::atomic::Ordering::Relaxed);
        }
        self.send_batch()?;
        let metadata = self.metadata(summary);
        let error_record = summary.error.as_ref().map(|e| {
            let mut m = BTreeMap::new();
            m.insert("message".to_string(), e.to_string());
            m.insert("t".to_string(), summary.t_final.to_string());
            m.insert("kind".to_string(), error_kind(e).to_string());
            m
        });
        let job = FinishJob {
            terrain: self.terrain.clone(),
            bounds: self.bounds.bounds,
            first_ns: self.first_ns.unwrap_or(self.offset_ns),
            metadata,
            error_record,
            attachments: self
                .info
                .scenario_file
                .iter()
                .chain(&self.world_attachment)
                .cloned()
                .collect(),
        };
        // A writer that has already stopped answers with its error through `join`.
        if let Some(tx) = self.tx.take() {
            let _ = tx.send(Job::Finish(Box::new(job)));
        }
        match self.thread.take().map(JoinHandle::join) {
            Some(Ok(result)) => result,
            Some(Err(_)) => Err(McapError::Invalid(format!(
                "{}: the MCAP writer thread panicked",
                self.path.display()
            ))),
            None => Err(McapError::Invalid("the recorder already finished".into())),
        }
    }

    fn metadata(&self, summary: &RunSummary) -> BTreeMap<String, String> {
        let info = &self.info;
        let mut m = BTreeMap::new();
        let mut put = |k: &str, v: Value| {
            let text = match v {
                Value::String(s) => s,
                other => other.to_string(),
            };
            m.insert(k.to_string(), text);
        };
        put("format", json!(FORMAT_VERSION));
        put("version", json!(env!("CARGO_PKG_VERSION")));
        put(
            "library",
            json!(format!("naxle {}", env!("CARGO_PKG_VERSION"))),
        );
        put("model_version", json!(MODEL_VERSION));
        put("time_base", json!(self.options.time_base.name()));
        put("time_offset_ns", json!(self.offset_ns));
        put(
            "traction_point",
            serde_json::to_value(self.traction_point).unwrap_or(Value::Null),
        );
        put("scenario", json!(info.name));
        put("robot", info.robot.clone());
        put("surface", info.surface.clone());
        put("terrain", info.terrain.clone());
        put("surface_labels", json!(self.surface_labels));
        put("surface_patches", json!(self.patch_count));
        put("torque", info.torque.clone());
        put("solver", info.solver.clone());
        put("t_end", json!(info.t_end));
        put("initial", info.initial.clone());
        put("nq", json!(self.nq));
        put("nv", json!(self.nv));
        put("n_wheels", json!(self.n_wheels));
        put("q_names", json!(self.q_names));
        put("v_names", json!(self.v_names));
        put("trajectory_columns", json!(self.trajectory_columns));
        put(
            "view_rate",
            if self.options.view_rate.is_finite() {
                json!(self.options.view_rate)
            } else {
                json!("every sample")
            },
        );
        put("world", Value::String(self.world.clone()));
        put(
            "sensors",
            Value::Array(self.sensor_layouts.iter().map(Layout::metadata).collect()),
        );
        put(
            "stats",
            serde_json::to_value(summary.stats).unwrap_or(Value::Null),
        );
        put("t_final", json!(summary.t_final));
        put("samples", json!(self.figures.samples));
        put("initial_energy", json!(summary.initial_energy));
        put(
            "figures",
            serde_json::to_value(&self.figures).unwrap_or(Value::Null),
        );
        put(
            "status",
            json!(match &summary.error {
                None => "ok",
                Some(e) if error_kind(e) == "interrupted" => "interrupted",
                Some(_) => "failed",
            }),
        );
        if let Some(e) = &summary.error {
            put("error", json!(e.to_string()));
        }
        m
    }
}

impl Drop for McapRecorder {
    fn drop(&mut self) {
        // Without `finish`: the writer sees the queue close, stops, and its `OutputFile`
        // removes the temporary file. Waiting for it keeps that removal before the drop returns
        // (unpaced: what is queued is not played out).
        self.unpaced
            .store(true, std::sync::atomic::Ordering::Relaxed);
        self.tx = None;
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

/// The schema `(name, FileDescriptorSet)` of channel `k` of [`CHANNEL_TOPICS`].
fn channel_schema(k: usize) -> (String, Vec<u8>) {
    use foxglove::Encode;
    let fox = |s: Option<foxglove::Schema>| {
        let s = s.expect("Foxglove's messages have schemas");
        (s.name, s.data.into_owned())
    };
    match k {
        0 => proto::schema(proto::body()),
        1 => proto::schema(proto::wheels()),
        2 => proto::schema(proto::energy()),
        3 => fox(FrameTransforms::get_schema()),
        k if k == Ch::Trajectory as usize => proto::schema(proto::trajectory_block()),
        _ => fox(SceneUpdate::get_schema()),
    }
}

/// Where the writer thread's messages go: the file, and the live view if there is one.
struct Output {
    /// The file (`None` for [`McapRecorder::live_only`]).
    writer: Option<mcap::Writer<BufWriter<OutputFile>>>,
    path: String,
    /// The channel ids: those of [`Ch`], then the sensor topics.
    channels: Vec<u16>,
    sequence: u32,
    /// The live view, when there is one: it gets every message the file gets.
    live: Option<LiveServer>,
}

impl Output {
    fn mcap_err(&self) -> impl Fn(mcap::McapError) -> McapError + '_ {
        |source| McapError::from_mcap(self.path.clone(), source)
    }

    /// Writes one message of channel `ch` at `ns` (and sends it to the live view).
    fn put(&mut self, ch: Ch, ns: u64, data: &[u8]) -> Result<(), McapError> {
        self.put_at(ch as usize, ns, data)
    }

    /// Writes one message of channel number `k` (those of [`Ch`], then the sensor topics).
    fn put_at(&mut self, k: usize, ns: u64, data: &[u8]) -> Result<(), McapError> {
        if let Some(live) = &self.live {
            live.log(k, ns, data);
        }
        let Some(&channel_id) = self.channels.get(k) else {
            return Ok(());
        };
        let header = MessageHeader {
            channel_id,
            sequence: self.sequence,
            log_time: ns,
            publish_time: ns,
        };
        self.sequence = self.sequence.wrapping_add(1);
        let path = &self.path;
        match &mut self.writer {
            Some(w) => w
                .write_to_known_channel(&header, data)
                .map_err(|source| McapError::from_mcap(path.clone(), source)),
            None => Ok(()),
        }
    }

    fn put_scene(&mut self, ch: Ch, ns: u64, update: &SceneUpdate) -> Result<(), McapError> {
        let data = prost::Message::encode_to_vec(update);
        self.put(ch, ns, &data)
    }
}

/// The writer thread's side: the output and what it needs to encode the samples.
struct Sink {
    out: Output,
    geometry: Geometry,
    encoder: Encoder,
    /// Encodes the sensor measurements.
    sensors: SensorEncoder,
    forces: bool,
    force_scale: f64,
    /// The exact record being collected (`/naxle/trajectory`).
    blocks: BlockWriter,
    /// Period of the viewer topics [ns] (0: every sample).
    view_period_ns: u64,
    /// Log time of the next viewer update.
    next_viewer_ns: u64,
    /// Log time of the next trail and forces update (at most every [`MIN_SCENE_PERIOD_NS`]).
    next_scene_ns: u64,
    /// Position of `G` at the last trail update.
    trail_point: Option<[f64; 3]>,
    /// Position and log time of `G` at the last sample.
    last_point: Option<([f64; 3], u64)>,
    trail_segments: u64,
    scene_written: bool,
    /// The world's surface patches and terrain, drawn in `/scene`.
    patches: SurfacePatches,
    terrain: Terrain,
    realtime: Option<f64>,
    /// Wall clock and log time [ns] of the first paced sample.
    pace_start: Option<(std::time::Instant, u64)>,
    /// See [`McapRecorder`]'s field of the same name.
    unpaced: std::sync::Arc<std::sync::atomic::AtomicBool>,
}

impl Sink {
    /// Writes every queued sample until `finish`; returns the final path, or the first error
    /// (which ends the thread: the recorder's next send fails and fetches it).
    fn run(
        mut self,
        rx: Receiver<Job>,
        recycle: std::sync::mpsc::Sender<Vec<SampleRecord>>,
    ) -> Result<PathBuf, McapError> {
        loop {
            match rx.recv() {
                Ok(Job::Samples(batch, n)) => {
                    for record in &batch[..n.min(batch.len())] {
                        self.sample(record)?;
                    }
                    let _ = recycle.send(batch);
                }
                Ok(Job::Finish(job)) => return self.finish(*job),
                // The recorder was dropped without `finish`: the temporary file goes with `self`.
                Err(_) => {
                    return Err(McapError::Invalid(
                        "the recorder was dropped unfinished".into(),
                    ))
                }
            }
        }
    }

    fn sample(&mut self, r: &SampleRecord) -> Result<(), McapError> {
        let ns = r.ns;
        let paced = !self.unpaced.load(std::sync::atomic::Ordering::Relaxed);
        if let (Some(factor), true) = (self.realtime, paced) {
            // Sample `ns` is due (ns − ns0) / factor after the first.
            let (t0, ns0) = *self
                .pace_start
                .get_or_insert((std::time::Instant::now(), ns));
            let due =
                std::time::Duration::from_secs_f64(ns.saturating_sub(ns0) as f64 * 1e-9 / factor);
            // In slices, so that an interrupted run stops waiting at once.
            while let Some(wait) = due.checked_sub(t0.elapsed()) {
                if self.unpaced.load(std::sync::atomic::Ordering::Relaxed) {
                    break;
                }
                std::thread::sleep(wait.min(std::time::Duration::from_millis(20)));
            }
        }
        let row = std::iter::once(r.t)
            .chain(r.q.iter().copied())
            .chain(r.v.iter().copied())
            .chain(r.tau.iter().copied())
            .chain([r.input_work, r.dissipated]);
        if self.blocks.push(ns, r.t, row) {
            let (at, block) = self.blocks.take();
            self.out.put(Ch::Trajectory, at, block)?;
        }
        let viewed = ns >= self.next_viewer_ns;
        if viewed {
            // Each message is encoded into the encoder's buffer and written before the next.
            let (g, enc, out) = (&self.geometry, &mut self.encoder, &mut self.out);
            out.put(Ch::Body, ns, enc.body(g, r))?;
            out.put(Ch::Wheels, ns, enc.wheels(g, r))?;
            out.put(Ch::Energy, ns, enc.energy(r))?;
            out.put(Ch::Tf, ns, enc.transforms(g, r))?;
        }
        if !r.sensors.sensor.is_empty() {
            let out = &mut self.out;
            self.sensors
                .encode(&r.sensors, |k, ns, data| out.put_at(CHANNELS + k, ns, data))?;
        }
        if !self.scene_written {
            self.scene_written = true;
            let mut scene = messages::scene(&self.geometry, ns);
            scene.entities.extend(patch_entities(
                &self.patches,
                &self.terrain,
                [r.q[0], r.q[1]],
                ns,
            ));
            self.out.put_scene(Ch::Scene, ns, &scene)?;
        }
        let point = [r.q[0], r.q[1], r.q[2]];
        self.last_point = Some((point, ns));
        if viewed {
            self.next_viewer_ns = ns.saturating_add(self.view_period_ns);
        }
        // The scene updates at the viewer rate, but never faster than a viewer needs.
        if viewed && ns >= self.next_scene_ns {
            self.next_scene_ns = ns.saturating_add(MIN_SCENE_PERIOD_NS);
            self.trail_to(point, ns)?;
            if self.forces {
                let update = messages::forces(&self.geometry, ns, r, self.force_scale);
                self.out.put_scene(Ch::Forces, ns, &update)?;
            }
        }
        Ok(())
    }

    /// Extends the trail to `point` (the first call only starts it).
    fn trail_to(&mut self, point: [f64; 3], ns: u64) -> Result<(), McapError> {
        let finite = point.iter().all(|x| x.is_finite());
        if let (Some(from), true) = (self.trail_point, finite) {
            if from != point {
                let update = messages::trail_segment(ns, self.trail_segments, from, point);
                self.trail_segments += 1;
                self.out.put_scene(Ch::Trail, ns, &update)?;
            }
        }
        if finite {
            self.trail_point = Some(point);
        }
        Ok(())
    }

    fn finish(mut self, job: FinishJob) -> Result<PathBuf, McapError> {
        // The exact record's last block: the samples since the last full one.
        if !self.blocks.is_empty() {
            let (at, block) = self.blocks.take();
            self.out.put(Ch::Trajectory, at, block)?;
        }
        // The trail reaches the last sample.
        if let Some((point, ns)) = self.last_point {
            self.trail_to(point, ns)?;
        }
        // `/terrain` after the samples (its log time, the first sample's, is earlier than
        // theirs: MCAP allows that in an indexed file), in a chunk of its own, so the chunks of
        // the samples keep their own time ranges.
        let terrain = terrain_update(&job.terrain, job.bounds, job.first_ns);
        if let Some(w) = &mut self.out.writer {
            w.flush().map_err(self.out.mcap_err())?;
        }
        self.out.put_scene(Ch::Terrain, job.first_ns, &terrain)?;
        let Some(mut writer) = self.out.writer.take() else {
            // The live view alone: nothing to finish.
            return Ok(PathBuf::new());
        };
        let path = self.out.path.clone();
        let mcap_err = |source| McapError::from_mcap(path.clone(), source);
        writer.flush().map_err(mcap_err)?;
        writer
            .write_metadata(&Metadata {
                name: METADATA_NAME.into(),
                metadata: job.metadata,
            })
            .map_err(mcap_err)?;
        if let Some(m) = job.error_record {
            writer
                .write_metadata(&Metadata {
                    name: ERROR_METADATA_NAME.into(),
                    metadata: m,
                })
                .map_err(mcap_err)?;
        }
        for file in &job.attachments {
            writer
                .attach(&Attachment {
                    log_time: 0,
                    create_time: 0,
                    name: file.name.clone(),
                    media_type: file.media_type.clone(),
                    data: Cow::Borrowed(&file.data),
                })
                .map_err(mcap_err)?;
        }
        writer.finish().map_err(mcap_err)?;
        let io_err = |source| McapError::Io {
            path: path.clone(),
            source,
        };
        let file = writer
            .into_inner()
            .into_inner()
            .map_err(|e| io_err(e.into_error()))?;
        file.persist().map_err(io_err)
    }
}

fn error_kind(e: &naxle_core::NaxleError) -> &'static str {
    use naxle_core::integrate::SolverError as S;
    use naxle_core::NaxleError as E;
    match e {
        E::Solver(S::Interrupted { .. }) => "interrupted",
        E::Solver(S::TooManySteps { .. }) => "too_many_steps",
        E::Solver(S::StepSizeTooSmall { .. }) => "step_size_too_small",
        E::Solver(S::NonFinite { .. }) => "non_finite",
        E::Controller { .. } => "controller",
        _ => "other",
    }
}

/// A recorder is an observer of a whole run of a sweep (`naxle sweep --record DIR`).
impl naxle_core::sweep::RunObserver for McapRecorder {
    fn end(&mut self, summary: &RunSummary) -> Result<(), String> {
        self.finish_in_place(summary)
            .map(|_| ())
            .map_err(|e| format!("recording: {e}"))
    }
}

impl SampleObserver for McapRecorder {
    fn on_sample(&mut self, sample: &Sample<'_>) -> ControlFlow<()> {
        if self.failure.is_some() {
            return ControlFlow::Break(());
        }
        match self.write_sample(sample) {
            Ok(()) => ControlFlow::Continue(()),
            Err(e) => {
                self.failure = Some(e);
                ControlFlow::Break(())
            }
        }
    }
}

/// Writes a finished in-memory trajectory of `model` in `world` to `path`, replaying its
/// samples through a [`McapRecorder`] with [`naxle_core::replay`] (which recomputes what a
/// trajectory does not store — `v'`, the power terms — so the file is the one a live recording
/// would have written). `summary` is how the run ended (statistics, error).
pub fn write_trajectory(
    path: impl AsRef<Path>,
    model: &Model,
    world: &World,
    info: RunInfo,
    trajectory: &Trajectory,
    summary: &RunSummary,
) -> Result<PathBuf, McapError> {
    write_trajectory_with(
        path,
        model,
        world,
        info,
        trajectory,
        summary,
        RecordOptions::default(),
    )
}

/// [`write_trajectory`] with `options`: with [`RecordOptions::live`] and
/// [`RecordOptions::realtime`], the finished run is replayed on the live view at that pace
/// while it is written.
pub fn write_trajectory_with(
    path: impl AsRef<Path>,
    model: &Model,
    world: &World,
    info: RunInfo,
    trajectory: &Trajectory,
    summary: &RunSummary,
    options: RecordOptions,
) -> Result<PathBuf, McapError> {
    write_run(
        path,
        model,
        world,
        info,
        FinishedRun {
            trajectory,
            summary,
            sensors: &[],
            sensor_configs: &[],
        },
        options,
    )
}

/// A finished run to write with [`write_run`]: its trajectory, how it ended, and the logs of
/// its sensors (none: no sensor topic), with their configurations where they are known (the
/// metadata's `rate` of each sensor; `null` for a log without one).
#[derive(Clone, Copy, Debug)]
pub struct FinishedRun<'a> {
    /// The samples.
    pub trajectory: &'a Trajectory,
    /// How the run ended (statistics, error).
    pub summary: &'a RunSummary,
    /// The sensor logs ([`naxle_core::SimOutput::sensors`]).
    pub sensors: &'a [SensorLog],
    /// The sensors' configurations (may be empty).
    pub sensor_configs: &'a [naxle_core::SensorConfig],
}

/// [`write_trajectory_with`] for a run with sensors: the trajectory is replayed as there, and
/// every measurement of `run.sensors` is written on its sensor's topic (`/naxle/sensors/<name>`,
/// see [`McapRecorder::create_with_sensors`]) at its time, as a recording made while the run
/// streamed writes it; the values are the logs', bit for bit.
///
/// # Errors
/// Those of [`write_trajectory_with`]; [`McapError::Invalid`] when a log's arrays do not match
/// its length and widths, or its widths the model's wheels.
pub fn write_run(
    path: impl AsRef<Path>,
    model: &Model,
    world: &World,
    info: RunInfo,
    run: FinishedRun<'_>,
    options: RecordOptions,
) -> Result<PathBuf, McapError> {
    let FinishedRun {
        trajectory,
        summary,
        sensors,
        sensor_configs,
    } = run;
    let invalid = |e: naxle_core::NaxleError| McapError::Invalid(e.to_string());
    trajectory.check(model).map_err(invalid)?;
    world.check_model(model).map_err(invalid)?;
    for log in sensors {
        check_log(log)?;
    }
    let layouts = crate::sensors::layouts(sensors.iter(), sensor_configs);
    check_layouts(&layouts, model)?;
    let feed = Feed::logs(sensors.to_vec(), sensor_configs.to_vec());
    let mut recorder =
        McapRecorder::create_inner(Some(path.as_ref()), model, world, info, options, Some(feed))?;
    naxle_core::replay(model, world, trajectory, &mut recorder).map_err(invalid)?;
    if let Some(e) = recorder.failure.take() {
        return Err(e);
    }
    recorder.finish(summary)
}

/// Checks that a log's arrays have its length times its widths, and one width per channel.
fn check_log(log: &SensorLog) -> Result<(), McapError> {
    let k = log.len();
    let channels = log.kind.channels().len();
    let ok = log.widths.len() == channels
        && log.values.len() == channels
        && log.truth.len() == channels
        && log.widths.iter().enumerate().all(|(c, &w)| {
            k.checked_mul(w)
                .is_some_and(|n| log.values[c].len() == n && log.truth[c].len() == n)
        });
    if ok {
        Ok(())
    } else {
        Err(McapError::Invalid(format!(
            "sensor log `{}`: its arrays do not match its {k} measurements and the widths {:?}",
            log.name, log.widths
        )))
    }
}

/// Checks that the per-wheel channels of `layouts` have the model's number of wheels, the
/// fixed ones their width, and that the names are unique (one topic each).
fn check_layouts(layouts: &[Layout], model: &Model) -> Result<(), McapError> {
    for (i, l) in layouts.iter().enumerate() {
        let expected: Vec<usize> = l
            .kind
            .channels()
            .iter()
            .map(|c| match c.width {
                naxle_core::ChannelWidth::Fixed(n) => n,
                naxle_core::ChannelWidth::PerWheel => model.n_wheels,
            })
            .collect();
        if l.widths != expected {
            return Err(McapError::Invalid(format!(
                "sensor `{}`: channel widths {:?}, expected {expected:?} for this robot ({} \
                 wheels)",
                l.name, l.widths, model.n_wheels
            )));
        }
        if l.name.is_empty() || layouts[..i].iter().any(|o| o.name == l.name) {
            return Err(McapError::Invalid(format!(
                "sensor name {:?}: must be non-empty and unique (one topic per sensor)",
                l.name
            )));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    fn names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn an_output_file_appears_only_when_persisted() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.csv");
        std::fs::write(&path, "old").unwrap();
        let mut f = OutputFile::create(&path).unwrap();
        let tmp = f.writing_path().to_path_buf();
        let name = tmp.file_name().unwrap().to_string_lossy().into_owned();
        assert!(
            name.starts_with(&format!(".naxle-{}-", std::process::id())) && name.ends_with(".tmp"),
            "{name}"
        );
        f.write_all(b"new").unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "old");
        assert_eq!(f.persist().unwrap(), path);
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "new");
        assert_eq!(names(dir.path()), ["out.csv"]);
    }

    #[test]
    fn an_output_file_dropped_unpersisted_leaves_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.csv");
        let mut f = OutputFile::create(&path).unwrap();
        f.write_all(b"partial").unwrap();
        assert_eq!(names(dir.path()).len(), 1);
        drop(f);
        assert!(names(dir.path()).is_empty());
    }

    #[cfg(unix)]
    #[test]
    fn a_device_is_written_in_place_and_a_full_one_says_so() {
        // `/dev/null` takes anything, and stays the device (a rename would replace it).
        let mut f = OutputFile::create("/dev/null").unwrap();
        assert_eq!(f.writing_path(), Path::new("/dev/null"));
        f.write_all(b"x").unwrap();
        assert_eq!(f.persist().unwrap(), Path::new("/dev/null"));
        assert!(!std::fs::metadata("/dev/null").unwrap().is_file());
        // `/dev/full` fails every write with ENOSPC: the error is the OS's, with its message.
        let mut f = OutputFile::create("/dev/full").unwrap();
        let e = f.write_all(b"x").and_then(|()| f.flush()).unwrap_err();
        assert_eq!(e.kind(), std::io::ErrorKind::StorageFull);
        assert!(e.to_string().contains("No space left on device"), "{e}");
        let e = McapError::Io {
            path: "/dev/full".into(),
            source: e,
        };
        assert!(e.io_error().is_some());
        assert!(e.to_string().contains("No space left on device"), "{e}");
        assert!(!std::fs::metadata("/dev/full").unwrap().is_file());
    }

    #[cfg(unix)]
    #[test]
    fn a_block_device_is_refused() {
        use std::os::unix::fs::FileTypeExt;
        // An unattached loop device, if there is one: never a disk with data.
        let Some(device) = std::fs::read_dir("/dev").ok().and_then(|entries| {
            entries.filter_map(Result::ok).find_map(|e| {
                let loop_device = e.file_name().to_string_lossy().starts_with("loop");
                let block = e.file_type().is_ok_and(|t| t.is_block_device());
                (loop_device && block).then(|| e.path())
            })
        }) else {
            return;
        };
        let e = OutputFile::create(&device).unwrap_err();
        assert_eq!(e.kind(), std::io::ErrorKind::InvalidInput, "{e}");
        assert!(e.to_string().contains("block device"), "{e}");
    }

    #[test]
    fn an_io_error_of_the_mcap_library_keeps_the_os_message() {
        let io = std::io::Error::from_raw_os_error(28);
        let e = McapError::from_mcap("x.mcap".into(), mcap::McapError::Io(io));
        assert!(matches!(e, McapError::Io { .. }));
        assert_eq!(e.io_error().and_then(|io| io.raw_os_error()), Some(28));
        let kept = McapError::Mcap {
            path: "x.mcap".into(),
            source: mcap::McapError::Io(std::io::Error::from_raw_os_error(28)),
        };
        assert!(
            kept.to_string().contains("No space left on device"),
            "{kept}"
        );
        assert!(kept.io_error().is_some());
        let other = McapError::from_mcap("x.mcap".into(), mcap::McapError::BadMagic);
        assert!(other.io_error().is_none());
    }
}
