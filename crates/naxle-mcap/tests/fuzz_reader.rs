//! Fuzz target of the MCAP reader, run as a bounded, reproducible proptest corpus run: CI runs it
//! with `cargo test --release` at the default case counts (a few seconds), and
//! `NAXLE_FUZZ_CASES=100000 cargo test --release -p naxle-mcap --test fuzz_reader` runs longer
//! (`NAXLE_FUZZ_SEED=<n>` picks another seed; the default seed is fixed).
//!
//! The corpus: a small recording written here by [`McapRecorder`], the same file re-encoded with
//! uncompressed chunks and no CRCs (so that mutations reach the records inside the chunks instead
//! of failing the chunk CRC) and without chunks at all, a small CRC-free one (two samples of the
//! three topics the reader decodes), and the committed v1 file. Two kinds of mutations:
//!
//! - of the bytes: bit flips, overwritten bytes, truncation, inserted, duplicated and removed
//!   ranges, length and offset fields of records (also inside chunks, and the footer's) set to
//!   huge or boundary values, random bytes after the magic;
//! - of the content, re-encoded into a valid MCAP file: metadata values (sizes, names) set to
//!   hostile JSON, message JSON with a leaf replaced, a key removed, an array shortened or
//!   lengthened, messages dropped, duplicated or moved in time, topics renamed.
//!
//! Every mutant goes through every public reading entry point (`read_recording`,
//! `visit_messages`, with a callback that succeeds and one that stops the visit). Each must return
//! `Ok` or an error with a message — never panic, never ask for more than [`MAX_RECORD_BYTES`]
//! (plus a margin) in one allocation (checked by the counting allocator below), never take more
//! than a few seconds — and a recording read back must be one consistent trajectory.

use std::alloc::{GlobalAlloc, Layout, System};
use std::borrow::Cow;
use std::cell::Cell;
use std::collections::BTreeMap;
use std::io::Cursor;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use naxle_core::{run, ScenarioConfig};
use naxle_mcap::MAX_RECORD_BYTES;
use naxle_mcap::{read_recording, visit_messages, McapError, McapRecorder, Recording, RunInfo};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed, TestCaseError};
use serde_json::Value;

// ---------------------------------------------------------------------------------------------
// The largest allocation.

/// The system allocator, noting the largest single request of each thread, and refusing any
/// request over
/// [`REFUSED_BYTES`] (an infallible allocation then aborts the test with "memory allocation of N
/// bytes failed": a finding, not a machine driven into swap).
struct Largest;

thread_local! {
    /// The largest request of this thread since [`reset_largest`].
    static LARGEST: Cell<usize> = const { Cell::new(0) };
}

fn note(size: usize) {
    // `try_with`: a thread being torn down has no slot left; nothing to note then.
    let _ = LARGEST.try_with(|l| l.set(l.get().max(size)));
}

fn reset_largest() {
    LARGEST.with(|l| l.set(0));
}

fn largest() -> usize {
    LARGEST.with(Cell::get)
}

/// What one allocation may ask for: a record of [`MAX_RECORD_BYTES`], plus a margin.
const ALLOWED_BYTES: usize = MAX_RECORD_BYTES + (1 << 20);

/// Requests over this are refused.
const REFUSED_BYTES: usize = 4 * MAX_RECORD_BYTES;

#[allow(unsafe_code)]
// SAFETY: every call goes to the system allocator with the caller's arguments, or returns null
// (allowed by `GlobalAlloc`: an allocation failure).
unsafe impl GlobalAlloc for Largest {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note(layout.size());
        if layout.size() > REFUSED_BYTES {
            return std::ptr::null_mut();
        }
        // SAFETY: the caller upholds `GlobalAlloc::alloc`'s contract.
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note(layout.size());
        if layout.size() > REFUSED_BYTES {
            return std::ptr::null_mut();
        }
        // SAFETY: as `alloc`.
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` was allocated by `System` with `layout`.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note(new_size);
        if new_size > REFUSED_BYTES {
            return std::ptr::null_mut();
        }
        // SAFETY: `ptr` was allocated by `System` with `layout`.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static ALLOCATOR: Largest = Largest;

// ---------------------------------------------------------------------------------------------
// Settings.

/// `NAXLE_FUZZ_CASES` when set, else `default`.
fn cases(default: u32) -> u32 {
    std::env::var("NAXLE_FUZZ_CASES")
        .ok()
        .and_then(|s| s.trim().parse().ok())
        .unwrap_or(default)
}

/// `NAXLE_FUZZ_SEED` when set, else a fixed seed: CI runs the same cases every time.
fn seed() -> u64 {
    std::env::var("NAXLE_FUZZ_SEED")
        .ok()
        .and_then(|s| s.trim().parse().ok())
        .unwrap_or(0x006e_6178_6c65_3133)
}

fn config(default_cases: u32) -> Config {
    Config {
        cases: cases(default_cases),
        rng_seed: RngSeed::Fixed(seed()),
        failure_persistence: None,
        max_shrink_iters: 2048,
        ..Config::default()
    }
}

/// The longest one mutant may take through every entry point (the files are 20–80 kB: a read
/// takes milliseconds; this only catches a hang or a pathological slowdown).
const SLOW: Duration = Duration::from_secs(5);

// ---------------------------------------------------------------------------------------------
// The corpus.

/// A small finished recording (paper-case1, 5 samples) written by [`McapRecorder`].
fn recording() -> Vec<u8> {
    let mut config = ScenarioConfig::preset("paper-case1").unwrap();
    config.t_end = 0.02;
    config.solver.dt_out = 0.005;
    let sc = config.build().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    let info = RunInfo::from_scenario("paper-case1", &config).unwrap();
    let mut recorder = McapRecorder::create(&path, &sc.model, &sc.world, info).unwrap();
    let input = sc.torque_input();
    let summary = run(&sc.model, &sc.world, input, &sc.options, &mut recorder).unwrap();
    recorder.finish(&summary).unwrap();
    std::fs::read(&path).unwrap()
}

fn v1_file() -> Vec<u8> {
    std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/v1-paper-case1.mcap"))
        .unwrap()
}

/// One channel of [`Parts`].
#[derive(Clone, Debug)]
struct ChannelDef {
    topic: String,
    encoding: String,
    metadata: BTreeMap<String, String>,
    /// Name, encoding, data.
    schema: Option<(String, String, Vec<u8>)>,
}

/// One message of [`Parts`].
#[derive(Clone, Debug)]
struct MessageDef {
    channel: usize,
    sequence: u32,
    log_time: u64,
    publish_time: u64,
    data: Vec<u8>,
}

/// The content of an MCAP file, to edit and write again.
#[derive(Clone, Debug)]
struct Parts {
    channels: Vec<ChannelDef>,
    messages: Vec<MessageDef>,
    metadata: Vec<(String, BTreeMap<String, String>)>,
    /// Name, media type, data.
    attachments: Vec<(String, String, Vec<u8>)>,
}

fn decode(bytes: &[u8]) -> Parts {
    let mut channels: Vec<ChannelDef> = Vec::new();
    let mut ids: BTreeMap<u16, usize> = BTreeMap::new();
    let mut messages = Vec::new();
    for m in mcap::MessageStream::new(bytes).unwrap() {
        let m = m.unwrap();
        let channel = *ids.entry(m.channel.id).or_insert_with(|| {
            channels.push(ChannelDef {
                topic: m.channel.topic.clone(),
                encoding: m.channel.message_encoding.clone(),
                metadata: m.channel.metadata.clone(),
                schema: m
                    .channel
                    .schema
                    .as_ref()
                    .map(|s| (s.name.clone(), s.encoding.clone(), s.data.to_vec())),
            });
            channels.len() - 1
        });
        messages.push(MessageDef {
            channel,
            sequence: m.sequence,
            log_time: m.log_time,
            publish_time: m.publish_time,
            data: m.data.to_vec(),
        });
    }
    let summary = mcap::Summary::read(bytes).unwrap().unwrap();
    let metadata = summary
        .metadata_indexes
        .iter()
        .map(|i| {
            let m = mcap::read::metadata(bytes, i).unwrap();
            (m.name, m.metadata)
        })
        .collect();
    let attachments = summary
        .attachment_indexes
        .iter()
        .map(|i| {
            let a = mcap::read::attachment(bytes, i).unwrap();
            (a.name, a.media_type, a.data.to_vec())
        })
        .collect();
    Parts {
        channels,
        messages,
        metadata,
        attachments,
    }
}

/// How [`encode`] lays a file out.
#[derive(Clone, Copy, Debug)]
enum Encoding {
    /// zstd chunks with every CRC, as naxle writes.
    Zstd,
    /// Uncompressed chunks, no CRCs: byte mutations reach the records in the chunks.
    Plain,
    /// No chunks, no CRCs.
    Unchunked,
}

fn encode(parts: &Parts, layout: Encoding) -> Vec<u8> {
    let crcs = matches!(layout, Encoding::Zstd);
    let options = mcap::WriteOptions::new()
        .compression(match layout {
            Encoding::Zstd => Some(mcap::Compression::Zstd),
            _ => None,
        })
        .use_chunks(!matches!(layout, Encoding::Unchunked))
        .chunk_size(Some(8 * 1024))
        .calculate_chunk_crcs(crcs)
        .calculate_data_section_crc(crcs)
        .calculate_summary_section_crc(crcs)
        .calculate_attachment_crcs(crcs);
    let mut w = mcap::Writer::with_options(Cursor::new(Vec::new()), options).unwrap();
    let mut ids = Vec::new();
    for c in &parts.channels {
        let schema = match &c.schema {
            Some((name, encoding, data)) => w.add_schema(name, encoding, data).unwrap(),
            None => 0,
        };
        // Explicit ids: two channels of the same content stay two channels.
        let id = ids.len() as u16 + 1;
        w.add_channel_with_id(id, schema, &c.topic, &c.encoding, &c.metadata)
            .unwrap();
        ids.push(id);
    }
    for m in &parts.messages {
        let header = mcap::records::MessageHeader {
            channel_id: ids[m.channel],
            sequence: m.sequence,
            log_time: m.log_time,
            publish_time: m.publish_time,
        };
        w.write_to_known_channel(&header, &m.data).unwrap();
    }
    for (name, metadata) in &parts.metadata {
        w.write_metadata(&mcap::records::Metadata {
            name: name.clone(),
            metadata: metadata.clone(),
        })
        .unwrap();
    }
    for (name, media_type, data) in &parts.attachments {
        w.attach(&mcap::Attachment {
            log_time: 0,
            create_time: 0,
            name: name.clone(),
            media_type: media_type.clone(),
            data: Cow::Borrowed(data),
        })
        .unwrap();
    }
    w.finish().unwrap();
    w.into_inner().into_inner()
}

/// The smallest naxle recording: the first two messages of the topics the reader decodes (the
/// exact record, and the viewer topics it reads in files without one), no schemas, no
/// attachment.
fn small(parts: &Parts) -> Parts {
    let mut p = parts.clone();
    let keep = |c: &ChannelDef| {
        matches!(
            c.topic.as_str(),
            "/naxle/state" | "/naxle/energy" | "/naxle/wheels" | naxle_mcap::TRAJECTORY_TOPIC
        )
    };
    let mut seen: BTreeMap<usize, usize> = BTreeMap::new();
    p.messages.retain(|m| {
        let n = seen.entry(m.channel).or_default();
        *n += 1;
        keep(&parts.channels[m.channel]) && *n <= 2
    });
    for c in &mut p.channels {
        c.schema = None;
    }
    p.attachments.clear();
    p
}

struct Corpus {
    /// The byte-mutation corpus: naxle's file, plain, unchunked, v1, small.
    files: Vec<(&'static str, Vec<u8>)>,
    /// The content of naxle's file.
    parts: Parts,
}

fn corpus() -> &'static Corpus {
    static CORPUS: OnceLock<Corpus> = OnceLock::new();
    CORPUS.get_or_init(|| {
        let naxle = recording();
        let parts = decode(&naxle);
        let files = vec![
            ("naxle", naxle),
            ("plain", encode(&parts, Encoding::Plain)),
            ("unchunked", encode(&parts, Encoding::Unchunked)),
            ("v1", v1_file()),
            ("small", encode(&small(&parts), Encoding::Plain)),
        ];
        Corpus { files, parts }
    })
}

// ---------------------------------------------------------------------------------------------
// The checks.

/// A recording read back is one trajectory: every array of the size its sizes give.
fn consistent(rec: &Recording) -> Result<(), String> {
    let t = &rec.trajectory;
    let n = t.len();
    let rows = |what: &str, len: usize, per: usize| match n.checked_mul(per) {
        Some(want) if want == len => Ok(()),
        _ => Err(format!(
            "{what}: {len} values for {n} samples of {per} entries"
        )),
    };
    rows("q", t.q.len(), t.nq)?;
    rows("v", t.v.len(), t.nv)?;
    rows("tau", t.tau.len(), t.n_wheels)?;
    for (quantity, column) in naxle_core::WheelOutputs::QUANTITIES
        .iter()
        .zip(t.wheels.columns())
    {
        rows(quantity.name, column.len(), t.n_wheels)?;
    }
    for (what, column) in [
        ("kinetic", &t.kinetic),
        ("potential", &t.potential),
        ("input_work", &t.input_work),
        ("dissipated", &t.dissipated),
        ("balance_residual", &rec.balance_residual),
    ] {
        rows(what, column.len(), 1)?;
    }
    if !(rec.q_names.is_empty() || rec.q_names.len() == t.nq) {
        return Err(format!("{} q_names for nq = {}", rec.q_names.len(), t.nq));
    }
    if !(rec.v_names.is_empty() || rec.v_names.len() == t.nv) {
        return Err(format!("{} v_names for nv = {}", rec.v_names.len(), t.nv));
    }
    let (first, last) = rec.time_range_ns;
    if first > last {
        return Err(format!("time range {first} > {last}"));
    }
    Ok(())
}

fn message_of(e: &McapError) -> Result<(), String> {
    if e.to_string().trim().is_empty() {
        Err(format!("an error without a message: {e:?}"))
    } else {
        Ok(())
    }
}

/// Every entry point on the file at `path`.
fn read_everything(path: &Path) -> Result<(), String> {
    reset_largest();
    let start = Instant::now();
    match read_recording(path) {
        Ok(rec) => consistent(&rec).map_err(|e| format!("read_recording: {e}"))?,
        Err(e) => message_of(&e)?,
    }
    let mut seen = 0u64;
    let mut bytes = 0usize;
    match visit_messages(path, |topic, _, data| {
        seen += 1;
        bytes += topic.len() + data.as_object().map_or(0, |o| o.len());
        Ok(())
    }) {
        Ok(()) => {}
        Err(e) => message_of(&e)?,
    }
    std::hint::black_box(bytes);
    // A callback's error stops the visit and comes back as it is.
    match visit_messages(path, |_, _, _| Err(McapError::Invalid("stop".into()))) {
        Err(McapError::Invalid(s)) if s == "stop" => {}
        Err(e) if seen == 0 => message_of(&e)?,
        Ok(()) if seen == 0 => {}
        other => {
            return Err(format!(
                "a visit that met {seen} messages, stopped at the first: {other:?}"
            ))
        }
    }
    let elapsed = start.elapsed();
    if elapsed > SLOW {
        return Err(format!("took {elapsed:?}"));
    }
    let largest = largest();
    if largest > ALLOWED_BYTES {
        return Err(format!(
            "an allocation of {largest} bytes (MAX_RECORD_BYTES is {MAX_RECORD_BYTES})"
        ));
    }
    Ok(())
}

fn check(path: &Path, bytes: &[u8]) -> Result<(), TestCaseError> {
    std::fs::write(path, bytes).map_err(|e| TestCaseError::fail(e.to_string()))?;
    read_everything(path).map_err(TestCaseError::fail)
}

/// A file of the test's own, in a directory removed at the end: in memory (`/dev/shm`) where
/// there is one, since every case writes a file.
fn scratch(name: &str) -> (tempfile::TempDir, PathBuf) {
    let shm = Path::new("/dev/shm");
    let dir = if shm.is_dir() {
        tempfile::tempdir_in(shm).or_else(|_| tempfile::tempdir())
    } else {
        tempfile::tempdir()
    }
    .unwrap();
    let path = dir.path().join(name);
    (dir, path)
}

// ---------------------------------------------------------------------------------------------
// Byte mutations.

/// Values for length, offset and size fields: boundaries, the record limit, and huge.
fn field_value() -> impl Strategy<Value = u64> {
    let m = MAX_RECORD_BYTES as u64;
    prop_oneof![
        4 => prop::sample::select(vec![
            0,
            1,
            2,
            8,
            9,
            0x7f,
            0xff,
            0xffff,
            0x7fff_ffff,
            0xffff_ffff,
            1 << 32,
            m - 1,
            m,
            m + 1,
            790_000_000_000_000_000,
            i64::MAX as u64,
            u64::MAX - 8,
            u64::MAX,
        ]),
        2 => 0u64..200_000,
        1 => any::<u64>(),
    ]
}

fn width() -> impl Strategy<Value = usize> {
    prop::sample::select(vec![1usize, 2, 4, 8])
}

#[derive(Clone, Debug)]
enum Mutation {
    FlipBit {
        at: u32,
        bit: u8,
    },
    Overwrite {
        at: u32,
        bytes: Vec<u8>,
    },
    Truncate {
        at: u32,
    },
    Insert {
        at: u32,
        bytes: Vec<u8>,
    },
    Duplicate {
        from: u32,
        len: u16,
        to: u32,
    },
    Remove {
        at: u32,
        len: u16,
    },
    /// A little-endian integer at a random offset.
    Integer {
        at: u32,
        width: usize,
        value: u64,
    },
    /// A field of a record: `offset` 0 is the record's length, then its content's first bytes.
    RecordField {
        record: u16,
        offset: u8,
        width: usize,
        value: u64,
    },
    /// The magic, then random bytes.
    AfterMagic {
        bytes: Vec<u8>,
    },
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        4 => (any::<u32>(), 0u8..8).prop_map(|(at, bit)| Mutation::FlipBit { at, bit }),
        2 => (any::<u32>(), prop::collection::vec(any::<u8>(), 1..16))
            .prop_map(|(at, bytes)| Mutation::Overwrite { at, bytes }),
        1 => any::<u32>().prop_map(|at| Mutation::Truncate { at }),
        1 => (any::<u32>(), prop::collection::vec(any::<u8>(), 1..64))
            .prop_map(|(at, bytes)| Mutation::Insert { at, bytes }),
        1 => (any::<u32>(), 0u16..4096, any::<u32>())
            .prop_map(|(from, len, to)| Mutation::Duplicate { from, len, to }),
        1 => (any::<u32>(), 0u16..4096).prop_map(|(at, len)| Mutation::Remove { at, len }),
        2 => (any::<u32>(), width(), field_value())
            .prop_map(|(at, width, value)| Mutation::Integer { at, width, value }),
        4 => (any::<u16>(), 0u8..48, width(), field_value()).prop_map(
            |(record, offset, width, value)| Mutation::RecordField {
                record,
                offset,
                width,
                value,
            }
        ),
        1 => prop::collection::vec(any::<u8>(), 0..512)
            .prop_map(|bytes| Mutation::AfterMagic { bytes }),
    ]
}

fn le(value: u64, width: usize) -> Vec<u8> {
    value.to_le_bytes()[..width].to_vec()
}

fn u64_at(bytes: &[u8], at: usize) -> Option<u64> {
    Some(u64::from_le_bytes(bytes.get(at..at + 8)?.try_into().ok()?))
}

fn u32_at(bytes: &[u8], at: usize) -> Option<u32> {
    Some(u32::from_le_bytes(bytes.get(at..at + 4)?.try_into().ok()?))
}

/// Offsets of the records of an MCAP file: the top-level ones (the footer among them) and those
/// inside uncompressed chunks.
fn records(bytes: &[u8]) -> Vec<usize> {
    fn walk(bytes: &[u8], mut pos: usize, end: usize, out: &mut Vec<usize>, inner: bool) {
        while pos + 9 <= end {
            let (op, len) = (bytes[pos], u64_at(bytes, pos + 1).unwrap_or(u64::MAX));
            out.push(pos);
            let content = pos + 9;
            let Some(next) = usize::try_from(len)
                .ok()
                .and_then(|l| content.checked_add(l))
                .filter(|&n| n <= end)
            else {
                break;
            };
            if op == 0x06 && !inner {
                // Chunk: start, end, uncompressed size, CRC, compression, records length, records.
                let name = content + 28;
                if u32_at(bytes, name) == Some(0) && name + 12 <= next {
                    walk(bytes, name + 12, next, out, true);
                }
            }
            pos = next;
        }
    }
    let mut out = Vec::new();
    walk(bytes, 8, bytes.len().saturating_sub(8), &mut out, false);
    out
}

fn put(bytes: &mut [u8], at: usize, data: &[u8]) {
    let end = (at + data.len()).min(bytes.len());
    if at < end {
        bytes[at..end].copy_from_slice(&data[..end - at]);
    }
}

fn apply(bytes: &mut Vec<u8>, m: &Mutation) {
    let len = bytes.len();
    let pos = |at: u32| if len == 0 { 0 } else { at as usize % len };
    let gap = |at: u32| at as usize % (len + 1);
    match m {
        Mutation::FlipBit { at, bit } => {
            if len > 0 {
                bytes[pos(*at)] ^= 1 << bit;
            }
        }
        Mutation::Overwrite { at, bytes: data } => put(bytes, pos(*at), data),
        Mutation::Truncate { at } => bytes.truncate(gap(*at)),
        Mutation::Insert { at, bytes: data } => {
            let at = gap(*at);
            bytes.splice(at..at, data.iter().copied());
        }
        Mutation::Duplicate { from, len: n, to } => {
            let from = pos(*from);
            let end = (from + *n as usize).min(len);
            let copy = bytes[from..end].to_vec();
            let to = gap(*to);
            bytes.splice(to..to, copy);
        }
        Mutation::Remove { at, len: n } => {
            let at = pos(*at);
            let end = (at + *n as usize).min(len);
            bytes.drain(at..end);
        }
        Mutation::Integer { at, width, value } => put(bytes, pos(*at), &le(*value, *width)),
        Mutation::RecordField {
            record,
            offset,
            width,
            value,
        } => {
            let recs = records(bytes);
            if !recs.is_empty() {
                let at = recs[*record as usize % recs.len()] + 1 + *offset as usize;
                put(bytes, at, &le(*value, *width));
            }
        }
        Mutation::AfterMagic { bytes: data } => {
            bytes.truncate(8);
            bytes.extend_from_slice(data);
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Content mutations.

/// Hostile JSON values.
fn hostile_value() -> impl Strategy<Value = Value> {
    let deep = |open: &str, close: &str, n: usize| {
        serde_json::from_str::<Value>(&format!("{}0{}", open.repeat(n), close.repeat(n)))
            .unwrap_or(Value::Null)
    };
    prop_oneof![
        prop::sample::select(vec![
            Value::Null,
            serde_json::json!(-1),
            serde_json::json!(0),
            serde_json::json!(1),
            serde_json::json!(3),
            serde_json::json!(1e308),
            serde_json::json!(-1e308),
            serde_json::json!(5e-324),
            serde_json::json!(0.5),
            serde_json::json!(i64::MIN),
            serde_json::json!(u64::MAX),
            serde_json::json!(1u64 << 40),
            serde_json::json!(""),
            serde_json::json!("x"),
            serde_json::json!(true),
            serde_json::json!([]),
            serde_json::json!({}),
            serde_json::json!(["x"]),
            serde_json::json!([1, 2, 3]),
            serde_json::json!({"x": 1}),
            Value::String("é".repeat(10_000)),
            Value::Array(vec![serde_json::json!(0.0); 10_000]),
            deep("[", "]", 100),
        ]),
        any::<f64>().prop_map(|x| serde_json::json!(x)),
        any::<i64>().prop_map(|x| serde_json::json!(x)),
        "[a-z_/]{0,12}".prop_map(Value::String),
    ]
}

#[derive(Clone, Debug)]
enum JsonEdit {
    /// Replaces the `leaf`-th leaf.
    Leaf { leaf: u16, value: Value },
    /// Removes a key of the `node`-th object.
    RemoveKey { node: u16, key: u16 },
    /// Keeps the first `keep` entries of the `node`-th array.
    Shorten { node: u16, keep: u8 },
    /// Repeats the `node`-th array's entries `times` times.
    Lengthen { node: u16, times: u8 },
}

fn json_edit() -> impl Strategy<Value = JsonEdit> {
    prop_oneof![
        3 => (any::<u16>(), hostile_value()).prop_map(|(leaf, value)| JsonEdit::Leaf { leaf, value }),
        1 => (any::<u16>(), any::<u16>()).prop_map(|(node, key)| JsonEdit::RemoveKey { node, key }),
        1 => (any::<u16>(), 0u8..4).prop_map(|(node, keep)| JsonEdit::Shorten { node, keep }),
        1 => (any::<u16>(), 2u8..4).prop_map(|(node, times)| JsonEdit::Lengthen { node, times }),
    ]
}

/// The kinds of JSON nodes an edit picks from.
#[derive(Clone, Copy)]
enum Kind {
    Leaf,
    Object,
    Array,
}

impl Kind {
    fn matches(self, v: &Value) -> bool {
        match self {
            Kind::Leaf => !(v.is_array() || v.is_object()),
            Kind::Object => v.is_object(),
            Kind::Array => v.is_array(),
        }
    }
}

/// The number of nodes of `kind` in `v`.
fn count(v: &Value, kind: Kind) -> usize {
    kind.matches(v) as usize
        + match v {
            Value::Array(items) => items.iter().map(|x| count(x, kind)).sum(),
            Value::Object(map) => map.values().map(|x| count(x, kind)).sum(),
            _ => 0,
        }
}

/// The `k`-th node of `kind` in `v`, depth first.
fn nth<'a>(v: &'a mut Value, kind: Kind, k: &mut usize) -> Option<&'a mut Value> {
    if kind.matches(v) {
        if *k == 0 {
            return Some(v);
        }
        *k -= 1;
    }
    match v {
        Value::Array(items) => items.iter_mut().find_map(|x| nth(x, kind, k)),
        Value::Object(map) => map.values_mut().find_map(|x| nth(x, kind, k)),
        _ => None,
    }
}

/// The node of `kind` that `index` picks, if `v` has any.
fn node(v: &mut Value, kind: Kind, index: u16) -> Option<&mut Value> {
    let n = count(v, kind);
    if n == 0 {
        return None;
    }
    let mut k = index as usize % n;
    nth(v, kind, &mut k)
}

fn edit_json(v: &mut Value, e: &JsonEdit) {
    match e {
        JsonEdit::Leaf { leaf, value } => {
            if let Some(x) = node(v, Kind::Leaf, *leaf) {
                *x = value.clone();
            }
        }
        JsonEdit::RemoveKey { node: i, key } => {
            if let Some(Value::Object(map)) = node(v, Kind::Object, *i) {
                if let Some(k) = map.keys().nth(*key as usize % map.len().max(1)).cloned() {
                    map.remove(&k);
                }
            }
        }
        JsonEdit::Shorten { node: i, keep } => {
            if let Some(Value::Array(items)) = node(v, Kind::Array, *i) {
                items.truncate(*keep as usize);
            }
        }
        JsonEdit::Lengthen { node: i, times } => {
            if let Some(Value::Array(items)) = node(v, Kind::Array, *i) {
                let copy = items.clone();
                for _ in 1..*times {
                    items.extend(copy.iter().cloned());
                }
            }
        }
    }
}

/// Keys of the `naxle` metadata record that the reader reads, and one it does not.
const META_KEYS: &[&str] = &[
    "nq",
    "nv",
    "n_wheels",
    "q_names",
    "v_names",
    "robot",
    "figures",
    "stats",
    "t_end",
    "terrain",
    "model_version",
    "unknown",
];

const TOPIC_NAMES: &[&str] = &[
    "/naxle/state",
    "/naxle/energy",
    "/naxle/wheels",
    "/naxle_state",
    "/tf",
    "",
    "/",
];

#[derive(Clone, Debug)]
enum Edit {
    MetaValue { key: usize, value: Value },
    MetaText { key: usize, text: String },
    MetaRemove { key: usize },
    MetaRename { record: u8 },
    MetaDuplicate { record: u8 },
    Message { index: u32, edit: JsonEdit },
    MessageBytes { index: u32, at: u16, bytes: Vec<u8> },
    MessageDrop { index: u32 },
    MessageDuplicate { index: u32, to: u32 },
    MessageTime { index: u32, log_time: u64 },
    MessageChannel { index: u32, channel: u8 },
    Topic { channel: u8, topic: usize },
    Schema { channel: u8 },
    Attachment { data: Vec<u8> },
}

fn edit() -> impl Strategy<Value = Edit> {
    let key = 0..META_KEYS.len();
    prop_oneof![
        4 => (key.clone(), hostile_value()).prop_map(|(key, value)| Edit::MetaValue { key, value }),
        1 => (key.clone(), "[\\[\\]{}\",:0-9a-z.e-]{0,24}")
            .prop_map(|(key, text)| Edit::MetaText { key, text }),
        1 => key.prop_map(|key| Edit::MetaRemove { key }),
        1 => any::<u8>().prop_map(|record| Edit::MetaRename { record }),
        1 => any::<u8>().prop_map(|record| Edit::MetaDuplicate { record }),
        6 => (any::<u32>(), json_edit()).prop_map(|(index, edit)| Edit::Message { index, edit }),
        1 => (any::<u32>(), any::<u16>(), prop::collection::vec(any::<u8>(), 1..8))
            .prop_map(|(index, at, bytes)| Edit::MessageBytes { index, at, bytes }),
        2 => any::<u32>().prop_map(|index| Edit::MessageDrop { index }),
        2 => (any::<u32>(), any::<u32>()).prop_map(|(index, to)| Edit::MessageDuplicate { index, to }),
        1 => (any::<u32>(), field_value()).prop_map(|(index, log_time)| Edit::MessageTime { index, log_time }),
        1 => (any::<u32>(), any::<u8>()).prop_map(|(index, channel)| Edit::MessageChannel { index, channel }),
        1 => (any::<u8>(), 0..TOPIC_NAMES.len()).prop_map(|(channel, topic)| Edit::Topic { channel, topic }),
        1 => any::<u8>().prop_map(|channel| Edit::Schema { channel }),
        1 => prop::collection::vec(any::<u8>(), 0..64).prop_map(|data| Edit::Attachment { data }),
    ]
}

/// The message `index` picks, preferring the three topics the reader decodes.
fn pick(parts: &Parts, index: u32) -> Option<usize> {
    let n = parts.messages.len();
    if n == 0 {
        return None;
    }
    let decoded: Vec<usize> = (0..n)
        .filter(|&i| {
            let topic = &parts.channels[parts.messages[i].channel].topic;
            matches!(
                topic.as_str(),
                "/naxle/state" | "/naxle/energy" | "/naxle/wheels"
            )
        })
        .collect();
    if index % 4 != 0 && !decoded.is_empty() {
        Some(decoded[(index / 4) as usize % decoded.len()])
    } else {
        Some(index as usize % n)
    }
}

fn apply_edit(parts: &mut Parts, e: &Edit) {
    let naxle = |parts: &mut Parts| -> Option<usize> {
        parts.metadata.iter().position(|(name, _)| name == "naxle")
    };
    match e {
        Edit::MetaValue { key, value } => {
            if let Some(i) = naxle(parts) {
                parts.metadata[i]
                    .1
                    .insert(META_KEYS[*key].into(), value.to_string());
            }
        }
        Edit::MetaText { key, text } => {
            if let Some(i) = naxle(parts) {
                parts.metadata[i]
                    .1
                    .insert(META_KEYS[*key].into(), text.clone());
            }
        }
        Edit::MetaRemove { key } => {
            if let Some(i) = naxle(parts) {
                parts.metadata[i].1.remove(META_KEYS[*key]);
            }
        }
        Edit::MetaRename { record } => {
            let n = parts.metadata.len();
            if n > 0 {
                parts.metadata[*record as usize % n].0 = "naxle.other".into();
            }
        }
        Edit::MetaDuplicate { record } => {
            let n = parts.metadata.len();
            if n > 0 {
                let copy = parts.metadata[*record as usize % n].clone();
                parts.metadata.push(copy);
            }
        }
        Edit::Message { index, edit } => {
            if let Some(i) = pick(parts, *index) {
                if let Ok(mut v) = serde_json::from_slice::<Value>(&parts.messages[i].data) {
                    edit_json(&mut v, edit);
                    parts.messages[i].data = v.to_string().into_bytes();
                }
            }
        }
        Edit::MessageBytes { index, at, bytes } => {
            if let Some(i) = pick(parts, *index) {
                let data = &mut parts.messages[i].data;
                let at = *at as usize % (data.len() + 1);
                data.splice(at..at, bytes.iter().copied());
            }
        }
        Edit::MessageDrop { index } => {
            if let Some(i) = pick(parts, *index) {
                parts.messages.remove(i);
            }
        }
        Edit::MessageDuplicate { index, to } => {
            if let Some(i) = pick(parts, *index) {
                let copy = parts.messages[i].clone();
                let to = *to as usize % (parts.messages.len() + 1);
                parts.messages.insert(to, copy);
            }
        }
        Edit::MessageTime { index, log_time } => {
            if let Some(i) = pick(parts, *index) {
                parts.messages[i].log_time = *log_time;
            }
        }
        Edit::MessageChannel { index, channel } => {
            if let Some(i) = pick(parts, *index) {
                parts.messages[i].channel = *channel as usize % parts.channels.len();
            }
        }
        Edit::Topic { channel, topic } => {
            let n = parts.channels.len();
            if n > 0 {
                parts.channels[*channel as usize % n].topic = TOPIC_NAMES[*topic].into();
            }
        }
        Edit::Schema { channel } => {
            let n = parts.channels.len();
            if n > 0 {
                parts.channels[*channel as usize % n].schema = None;
            }
        }
        Edit::Attachment { data } => {
            parts
                .attachments
                .push(("x.toml".into(), "application/toml".into(), data.clone()));
        }
    }
}

fn encoding() -> impl Strategy<Value = Encoding> {
    prop::sample::select(vec![Encoding::Zstd, Encoding::Plain, Encoding::Unchunked])
}

// ---------------------------------------------------------------------------------------------
// The targets.

#[test]
fn the_corpus_reads_back() {
    let (_dir, path) = scratch("corpus.mcap");
    for (name, bytes) in &corpus().files {
        std::fs::write(&path, bytes).unwrap();
        let rec = read_recording(&path).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(!rec.is_empty(), "{name}");
        consistent(&rec).unwrap();
    }
    // The re-encoded files hold the same trajectory as naxle's.
    std::fs::write(&path, &corpus().files[0].1).unwrap();
    let reference = read_recording(&path).unwrap();
    for (name, bytes) in &corpus().files[1..3] {
        std::fs::write(&path, bytes).unwrap();
        assert_eq!(
            read_recording(&path).unwrap().trajectory,
            reference.trajectory,
            "{name}"
        );
    }
}

proptest! {
    #![proptest_config(config(5000))]

    /// Byte mutations of every file of the corpus.
    #[test]
    fn mutated_bytes_are_read_or_refused(
        file in 0usize..5,
        mutations in prop::collection::vec(mutation(), 1..5),
    ) {
        let (name, good) = &corpus().files[file];
        let mut bytes = good.clone();
        for m in &mutations {
            apply(&mut bytes, m);
        }
        let (_dir, path) = scratch(&format!("{name}.mcap"));
        check(&path, &bytes)?;
    }
}

proptest! {
    #![proptest_config(config(2000))]

    /// Content mutations of naxle's file, written again as valid MCAP.
    #[test]
    fn mutated_content_is_read_or_refused(
        edits in prop::collection::vec(edit(), 1..4),
        encoding in encoding(),
    ) {
        let mut parts = corpus().parts.clone();
        for e in &edits {
            apply_edit(&mut parts, e);
        }
        let bytes = encode(&parts, encoding);
        let (_dir, path) = scratch("content.mcap");
        check(&path, &bytes)?;
    }
}

/// Every bit of the first 2 kB (magic, header, the chunk's first records: channels, the first
/// messages) and of the last 1 kB (summary section, footer) of the small CRC-free file, one at a
/// time; and every bit of the last 256 bytes (indexes, statistics, footer) of naxle's own file.
#[test]
fn every_single_bit_flip_of_the_header_and_summary_is_read_or_refused() {
    let (_dir, path) = scratch("flip.mcap");
    let start = Instant::now();
    let mut flips = 0;
    for (file, head, tail) in [(4usize, 2048usize, 1024usize), (0, 0, 256)] {
        let good = &corpus().files[file].1;
        let len = good.len();
        let ranges = [0..head.min(len), len.saturating_sub(tail)..len];
        for at in ranges.into_iter().flatten() {
            for bit in 0..8 {
                let mut bytes = good.clone();
                bytes[at] ^= 1 << bit;
                std::fs::write(&path, &bytes).unwrap();
                if let Err(e) = read_everything(&path) {
                    panic!("{}: bit {bit} of byte {at}: {e}", corpus().files[file].0);
                }
                flips += 1;
            }
        }
    }
    eprintln!("{flips} single-bit flips in {:?}", start.elapsed());
}

/// Files with the limits of the sizes the format declares: a chunk and a record claiming just
/// over [`MAX_RECORD_BYTES`], a metadata index pointing past the end or wrapping around.
#[test]
fn sizes_at_the_limits_are_refused_without_allocating_them() {
    let (_dir, path) = scratch("limits.mcap");
    let good = &corpus().files[1].1;
    let recs = records(good);
    let mut refused = 0;
    for &at in &recs {
        for value in [
            MAX_RECORD_BYTES as u64 + 1,
            u64::MAX,
            u64::MAX - 8,
            790_000_000_000_000_000,
        ] {
            let mut bytes = good.clone();
            put(&mut bytes, at + 1, &value.to_le_bytes());
            std::fs::write(&path, &bytes).unwrap();
            read_everything(&path).unwrap();
            refused += read_recording(&path).is_err() as usize;
        }
    }
    assert!(refused > 0);
    // Metadata indexes (opcode 0x0D: offset, length) that wrap around or point past the end.
    let mut checked = 0;
    for &at in &recs {
        if good[at] != 0x0D {
            continue;
        }
        for (offset, length) in [
            (u64::MAX - 4, 16),
            (8, u64::MAX),
            (good.len() as u64, 1),
            (u64::MAX, u64::MAX),
        ] {
            let mut bytes = good.clone();
            put(&mut bytes, at + 9, &offset.to_le_bytes());
            put(&mut bytes, at + 17, &length.to_le_bytes());
            std::fs::write(&path, &bytes).unwrap();
            read_everything(&path).unwrap();
            assert!(read_recording(&path).is_err());
            checked += 1;
        }
    }
    assert!(checked > 0, "no metadata index in the file");
}

/// The reader refuses trajectories whose topics disagree: a sample without its energy or its
/// wheels, names that do not match the sizes.
#[test]
fn topics_and_names_that_disagree_are_refused() {
    let (_dir, path) = scratch("disagree.mcap");
    let parts = &corpus().parts;
    let drop_first = |topic: &str| {
        let mut p = parts.clone();
        let i = p
            .messages
            .iter()
            .position(|m| p.channels[m.channel].topic == topic)
            .unwrap();
        p.messages.remove(i);
        p
    };
    // A file with the exact record: a block missing, or the per-sample topics of a file
    // without it (written before it) missing a message.
    for (topic, without_blocks) in [
        (naxle_mcap::TRAJECTORY_TOPIC, false),
        ("/naxle/energy", true),
        ("/naxle/wheels", true),
    ] {
        let mut p = drop_first(topic);
        if without_blocks {
            // A file written before the exact record: its channel is another (ignored) topic.
            for c in &mut p.channels {
                if c.topic == naxle_mcap::TRAJECTORY_TOPIC {
                    c.topic = "/other".into();
                }
            }
        }
        std::fs::write(&path, encode(&p, Encoding::Zstd)).unwrap();
        let err = read_recording(&path).unwrap_err().to_string();
        assert!(err.contains("disagree"), "{topic}: {err}");
    }
    for (key, value) in [
        ("q_names", "[\"x\",\"y\",\"z\",\"a\",\"b\",\"c\",\"d\",\"e\",\"f\",\"g\",\"h\",\"i\",\"j\",\"k\",\"l\",\"m\",\"n\",\"o\",\"p\",\"q\",\"r\",\"s\",\"t\",\"u\",\"v\",\"w\",\"x\",\"y\",\"z\",\"a\",\"b\",\"c\",\"d\",\"e\",\"f\",\"g\",\"h\",\"i\",\"j\",\"k\",\"l\",\"m\",\"n\",\"o\",\"p\",\"q\",\"r\",\"s\",\"t\",\"u\",\"v\",\"w\"]"),
        ("v_names", "[\"x\"]"),
        ("q_names", "\"x\""),
    ] {
        let mut p = parts.clone();
        let i = p.metadata.iter().position(|(n, _)| n == "naxle").unwrap();
        p.metadata[i].1.insert(key.into(), value.into());
        std::fs::write(&path, encode(&p, Encoding::Zstd)).unwrap();
        let err = read_recording(&path).unwrap_err().to_string();
        assert!(err.contains(key), "{key}: {err}");
    }
    // Absent names are no names.
    let mut p = parts.clone();
    let i = p.metadata.iter().position(|(n, _)| n == "naxle").unwrap();
    p.metadata[i].1.remove("q_names");
    std::fs::write(&path, encode(&p, Encoding::Zstd)).unwrap();
    assert!(read_recording(&path).unwrap().q_names.is_empty());
}

/// Every 4-byte field among the first 64 bytes of every record of the small CRC-free file (the
/// lengths of strings, maps and byte arrays among them) set to about 4 GiB, one at a time. The
/// MCAP library reserves a string's declared length before reading it: before the reader checked
/// the lengths inside records, a flipped bit in the header record (opcode 0x01 read as 0x09, an
/// attachment) asked for 775 MB, and a channel declaring a 4 GiB topic for 4 GiB.
#[test]
fn lengths_inside_records_set_to_gigabytes_are_refused_before_allocating() {
    let (_dir, path) = scratch("strings.mcap");
    let good = &corpus().files[4].1;
    let mut cases = 0;
    for at in records(good) {
        for offset in 0..64 {
            let at = at + 9 + offset;
            if at + 4 > good.len() {
                break;
            }
            let mut bytes = good.clone();
            put(&mut bytes, at, &0xffff_fff0u32.to_le_bytes());
            std::fs::write(&path, &bytes).unwrap();
            read_everything(&path).unwrap_or_else(|e| panic!("u32 at byte {at}: {e}"));
            cases += 1;
        }
    }
    assert!(cases > 500, "{cases}");
    // The header record read as an attachment.
    let mut bytes = good.clone();
    bytes[8] = 0x09;
    std::fs::write(&path, &bytes).unwrap();
    read_everything(&path).unwrap();
    assert!(read_recording(&path).is_err());
}
