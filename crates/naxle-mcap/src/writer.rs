//! The MCAP writer: a [`SampleObserver`] that records every sample.

use std::borrow::Cow;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use mcap::records::{MessageHeader, Metadata};
use mcap::{Attachment, Compression, WriteOptions};
use naxle_core::{
    Model, RunSummary, Sample, SampleObserver, Terrain, TractionPoint, Trajectory, World,
};
use serde_json::{json, Value};

use crate::figures::Figures;
use crate::info::RunInfo;
use crate::messages::{self, Encoder, Geometry};
use crate::terrain::{terrain_update, PathBounds};
use crate::{time_ns, McapError, ERROR_METADATA_NAME, METADATA_NAME, MODEL_VERSION, TERRAIN_TOPIC};

const SCHEMAS: &[(&str, &str, &str)] = &[
    (
        "/naxle/state",
        "naxle.State",
        include_str!("schemas/State.json"),
    ),
    (
        "/naxle/body",
        "naxle.Body",
        include_str!("schemas/Body.json"),
    ),
    (
        "/naxle/wheels",
        "naxle.Wheels",
        include_str!("schemas/Wheels.json"),
    ),
    (
        "/naxle/energy",
        "naxle.Energy",
        include_str!("schemas/Energy.json"),
    ),
    (
        "/tf",
        "foxglove.FrameTransform",
        include_str!("schemas/FrameTransform.json"),
    ),
    (
        "/scene",
        "foxglove.SceneUpdate",
        include_str!("schemas/SceneUpdate.json"),
    ),
    (
        TERRAIN_TOPIC,
        "foxglove.SceneUpdate",
        include_str!("schemas/SceneUpdate.json"),
    ),
];

/// Index of [`TERRAIN_TOPIC`] in `SCHEMAS` (and the recorder's channels).
const TERRAIN_CHANNEL: usize = 6;

/// Writes a run to an MCAP file as it goes (see the crate docs for the layout).
///
/// The file is written through an [`OutputFile`]: under a temporary name in the same directory,
/// renamed to its final name by [`McapRecorder::finish`]; a recorder dropped without `finish`
/// removes it, so an aborted run never leaves a half-written file under the final name.
pub struct McapRecorder {
    writer: Option<mcap::Writer<BufWriter<OutputFile>>>,
    path: PathBuf,
    geometry: Geometry,
    encoder: Encoder,
    q_names: Vec<String>,
    v_names: Vec<String>,
    channels: [u16; 7],
    sequence: u32,
    figures: Figures,
    last_ns: u64,
    /// Time of the first sample [ns] (the `/terrain` message's).
    first_ns: Option<u64>,
    /// The path of `G` so far (what `/terrain` covers).
    bounds: PathBounds,
    terrain: Terrain,
    traction_point: TractionPoint,
    failure: Option<McapError>,
    info: RunInfo,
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
    /// Creates the (temporary) file and writes the schemas and channels. `terrain` is the
    /// ground the run drives on (the simulation's `World::terrain`): [`McapRecorder::finish`]
    /// draws it under the path on `/terrain`.
    pub fn create(
        path: impl AsRef<Path>,
        model: &Model,
        terrain: &Terrain,
        info: RunInfo,
    ) -> Result<McapRecorder, McapError> {
        let path = path.as_ref().to_path_buf();
        let shown = path.display().to_string();
        let file = OutputFile::create(&path).map_err(|source| McapError::Io {
            path: shown.clone(),
            source,
        })?;
        let mcap_err = |source| McapError::from_mcap(shown.clone(), source);
        let mut recorder = McapRecorder {
            writer: None,
            path: path.clone(),
            encoder: Encoder::new(&Geometry::new(model)),
            geometry: Geometry::new(model),
            q_names: model.q_names(),
            v_names: model.v_names(),
            channels: [0; 7],
            sequence: 0,
            figures: Figures::default(),
            last_ns: 0,
            first_ns: None,
            bounds: PathBounds::new(),
            terrain: terrain.clone(),
            traction_point: model.config().traction_point,
            failure: None,
            info,
        };
        let mut writer = WriteOptions::new()
            .compression(Some(Compression::Zstd))
            // Level 1 compresses this JSON ~1.6x faster than zstd's default (3), to a file ~7 %
            // smaller even (4.1 vs 4.4 MB for the paper's case 1).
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
        for (k, (topic, name, schema)) in SCHEMAS.iter().enumerate() {
            let schema_id = writer
                .add_schema(name, "jsonschema", schema.as_bytes())
                .map_err(mcap_err)?;
            recorder.channels[k] = writer
                .add_channel(schema_id, topic, "json", &BTreeMap::new())
                .map_err(mcap_err)?;
        }
        recorder.writer = Some(writer);
        Ok(recorder)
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

    /// Writes one sample to every per-sample topic (all but `/terrain`, which
    /// [`McapRecorder::finish`] writes).
    pub fn write_sample(&mut self, s: &Sample<'_>) -> Result<(), McapError> {
        let g = &self.geometry;
        if s.q.len() != g.nq
            || s.v.len() != g.nv
            || s.tau.len() != g.n_wheels
            || s.wheels.columns().iter().any(|c| c.len() != g.n_wheels)
        {
            return Err(McapError::Invalid(format!(
                "sample sizes (q {}, v {}, tau {}, per-wheel outputs {:?}) do not match the model \
                 (nq {}, nv {}, W {})",
                s.q.len(),
                s.v.len(),
                s.tau.len(),
                s.wheels.columns().map(|c| c.len()),
                g.nq,
                g.nv,
                g.n_wheels
            )));
        }
        // Messages must be in non-decreasing time.
        let ns = time_ns(s.t).max(self.last_ns);
        self.last_ns = ns;
        self.first_ns.get_or_insert(ns);
        self.bounds.add(s.q[0], s.q[1]);
        self.figures.add(s);
        let e0 = self.figures.initial_energy;
        let McapRecorder {
            writer,
            path,
            geometry: g,
            encoder: enc,
            channels,
            sequence,
            ..
        } = self;
        let writer = writer
            .as_mut()
            .ok_or_else(|| McapError::Invalid("recorder already finished".into()))?;
        let mut put = |channel: usize, data: &[u8]| -> Result<(), McapError> {
            let header = MessageHeader {
                channel_id: channels[channel],
                sequence: *sequence,
                log_time: ns,
                publish_time: ns,
            };
            *sequence = sequence.wrapping_add(1);
            writer
                .write_to_known_channel(&header, data)
                .map_err(|source| McapError::from_mcap(path.display().to_string(), source))
        };
        enc.begin(ns, s);
        put(0, enc.state())?;
        put(1, enc.body(g, s))?;
        put(2, enc.wheels(g, s))?;
        put(3, enc.energy(s, e0))?;
        let frame = messages::body_frame(s.q);
        put(4, enc.base_transform(frame.0))?;
        for j in 0..g.n_wheels {
            let f = s.wheels.terrain_height[j];
            put(4, enc.wheel_transform(g, s.q, frame, j, f))?;
        }
        put(5, enc.scene())
    }

    /// Writes the `/terrain` message (the terrain under the path of the samples written, stamped
    /// with the first sample's time, in a chunk of its own), the metadata record(s) and the
    /// attachment, finishes the MCAP file (checking the result), and moves it to its final path.
    /// `summary` is how the run ended: its error, if any, goes into a `naxle.error` metadata
    /// record. A write error met during the run is returned here.
    pub fn finish(mut self, summary: &RunSummary) -> Result<PathBuf, McapError> {
        if let Some(e) = self.failure.take() {
            return Err(e);
        }
        self.write_terrain()?;
        let metadata = self.metadata(summary);
        let error_record = summary.error.as_ref().map(|e| {
            let mut m = BTreeMap::new();
            m.insert("message".to_string(), e.to_string());
            m.insert("t".to_string(), summary.t_final.to_string());
            m.insert("kind".to_string(), error_kind(e).to_string());
            m
        });
        let attachment = self.info.scenario_file.clone();
        let mut writer = self
            .writer
            .take()
            .ok_or_else(|| McapError::Invalid("recorder already finished".into()))?;
        let path = self.path.display().to_string();
        let mcap_err = |source| McapError::from_mcap(path.clone(), source);
        writer
            .write_metadata(&Metadata {
                name: METADATA_NAME.into(),
                metadata,
            })
            .map_err(mcap_err)?;
        if let Some(m) = error_record {
            writer
                .write_metadata(&Metadata {
                    name: ERROR_METADATA_NAME.into(),
                    metadata: m,
                })
                .map_err(mcap_err)?;
        }
        if let Some(file) = attachment {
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

    /// Writes the one `/terrain` message, after the samples (its log time, the first sample's,
    /// is earlier than theirs: MCAP allows that in an indexed file). It gets a chunk of its own,
    /// so the chunks of the samples keep their own time ranges.
    fn write_terrain(&mut self) -> Result<(), McapError> {
        let ns = self.first_ns.unwrap_or(0);
        let message = terrain_update(&self.terrain, self.bounds.bounds, ns);
        let data = serde_json::to_vec(&message)
            .map_err(|e| McapError::Invalid(format!("the /terrain message: {e}")))?;
        let path = self.path.display().to_string();
        let writer = self
            .writer
            .as_mut()
            .ok_or_else(|| McapError::Invalid("recorder already finished".into()))?;
        let mcap_err = |source| McapError::from_mcap(path.clone(), source);
        writer.flush().map_err(mcap_err)?;
        let header = MessageHeader {
            channel_id: self.channels[TERRAIN_CHANNEL],
            sequence: self.sequence,
            log_time: ns,
            publish_time: ns,
        };
        self.sequence = self.sequence.wrapping_add(1);
        writer
            .write_to_known_channel(&header, &data)
            .map_err(mcap_err)?;
        writer.flush().map_err(mcap_err)
    }

    fn metadata(&self, summary: &RunSummary) -> BTreeMap<String, String> {
        let info = &self.info;
        let g = &self.geometry;
        let mut m = BTreeMap::new();
        let mut put = |k: &str, v: Value| {
            let text = match v {
                Value::String(s) => s,
                other => other.to_string(),
            };
            m.insert(k.to_string(), text);
        };
        put("version", json!(env!("CARGO_PKG_VERSION")));
        put(
            "library",
            json!(format!("naxle {}", env!("CARGO_PKG_VERSION"))),
        );
        put("model_version", json!(MODEL_VERSION));
        put(
            "traction_point",
            serde_json::to_value(self.traction_point).unwrap_or(Value::Null),
        );
        put("scenario", json!(info.name));
        put("robot", info.robot.clone());
        put("surface", info.surface.clone());
        put("terrain", info.terrain.clone());
        put("torque", info.torque.clone());
        put("solver", info.solver.clone());
        put("t_end", json!(info.t_end));
        put("initial", info.initial.clone());
        put("nq", json!(g.nq));
        put("nv", json!(g.nv));
        put("n_wheels", json!(g.n_wheels));
        put("q_names", json!(self.q_names));
        put("v_names", json!(self.v_names));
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
    let invalid = |e: naxle_core::NaxleError| McapError::Invalid(e.to_string());
    trajectory.check(model).map_err(invalid)?;
    world.check_model(model).map_err(invalid)?;
    let mut recorder = McapRecorder::create(path, model, &world.terrain, info)?;
    naxle_core::replay(model, world, trajectory, &mut recorder).map_err(invalid)?;
    if let Some(e) = recorder.failure.take() {
        return Err(e);
    }
    recorder.finish(summary)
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
