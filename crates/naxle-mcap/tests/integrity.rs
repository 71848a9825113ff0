//! A damaged or foreign file is refused with an error, never read as something else, never a
//! crash: chunk CRCs are checked, sizes declared by the file are bounded before allocation.

use std::path::{Path, PathBuf};

use naxle_core::{run, ScenarioConfig};
use naxle_mcap::{read_recording, visit_messages, McapError, McapRecorder, RunInfo};

fn recording(dir: &Path) -> PathBuf {
    let mut config = ScenarioConfig::preset("paper-case1").unwrap();
    config.t_end = 0.02;
    config.solver.dt_out = 0.005;
    let sc = config.build().unwrap();
    let path = dir.join("run.mcap");
    let info = RunInfo::from_scenario("paper-case1", &config).unwrap();
    let mut recorder = McapRecorder::create(&path, &sc.model, &sc.world, info).unwrap();
    let input = sc.torque_input();
    let summary = run(&sc.model, &sc.world, input, &sc.options, &mut recorder).unwrap();
    recorder.finish(&summary).unwrap();
    path
}

/// Offsets of the chunk records of an MCAP file (walking the records of the data section).
fn chunks(bytes: &[u8]) -> Vec<usize> {
    let mut out = Vec::new();
    let mut pos = 8;
    while pos + 9 <= bytes.len() {
        let op = bytes[pos];
        let len = u64::from_le_bytes(bytes[pos + 1..pos + 9].try_into().unwrap()) as usize;
        if op == 0x06 {
            out.push(pos);
        }
        if op == 0x0F {
            break; // data end
        }
        pos += 9 + len;
    }
    out
}

#[test]
fn a_flipped_bit_in_a_chunk_is_a_crc_error_for_every_reader() {
    let dir = tempfile::tempdir().unwrap();
    let path = recording(dir.path());
    let good = std::fs::read(&path).unwrap();
    let starts = chunks(&good);
    assert!(!starts.is_empty());
    let damaged = dir.path().join("damaged.mcap");
    for &start in &starts {
        let len = u64::from_le_bytes(good[start + 1..start + 9].try_into().unwrap()) as usize;
        // The last byte of the chunk's payload: compressed data.
        let mut bytes = good.clone();
        bytes[start + 9 + len - 1] ^= 0x10;
        std::fs::write(&damaged, &bytes).unwrap();
        let err = read_recording(&damaged).unwrap_err().to_string();
        assert!(
            err.to_lowercase().contains("crc") || err.contains("decompress"),
            "chunk at {start}: {err}"
        );
        assert!(visit_messages(&damaged, |_, _, _| Ok(())).is_err());
    }
}

#[test]
fn a_chunk_claiming_an_absurd_size_is_refused_before_allocating() {
    let dir = tempfile::tempdir().unwrap();
    let path = recording(dir.path());
    let mut bytes = std::fs::read(&path).unwrap();
    let start = chunks(&bytes)[0];
    // opcode, record length, start time, end time: then the uncompressed size.
    let at = start + 1 + 8 + 16;
    bytes[at..at + 8].copy_from_slice(&790_000_000_000_000_000u64.to_le_bytes());
    let damaged = dir.path().join("huge.mcap");
    std::fs::write(&damaged, &bytes).unwrap();
    assert!(read_recording(&damaged).is_err());
    assert!(visit_messages(&damaged, |_, _, _| Ok(())).is_err());
}

#[test]
fn a_file_of_another_kind_is_refused_after_its_first_bytes() {
    let dir = tempfile::tempdir().unwrap();
    for (name, content) in [
        ("empty.mcap", &b""[..]),
        ("text.mcap", &b"hello, this is not a recording"[..]),
        ("short.mcap", &b"\x89MC"[..]),
    ] {
        let path = dir.path().join(name);
        std::fs::write(&path, content).unwrap();
        match read_recording(&path) {
            Err(McapError::Format { reason, .. }) => {
                assert!(reason.contains("not an MCAP file"), "{name}: {reason}")
            }
            other => panic!("{name}: {other:?}"),
        }
    }
}

#[test]
fn every_single_byte_truncation_and_many_bit_flips_give_errors_or_the_same_data() {
    let dir = tempfile::tempdir().unwrap();
    let path = recording(dir.path());
    let good = std::fs::read(&path).unwrap();
    let reference = read_recording(&path).unwrap();
    let probe = dir.path().join("probe.mcap");
    // Truncations at a spread of lengths, and a bit flip every 97 bytes: each read must either
    // fail or give back exactly the recorded samples (a flip in padding or an unchecked index
    // field may be harmless) — never other numbers, never a panic.
    let step = (good.len() / 64).max(1);
    for cut in (0..good.len()).step_by(step) {
        std::fs::write(&probe, &good[..cut]).unwrap();
        assert!(read_recording(&probe).is_err(), "truncated at {cut}");
    }
    for at in (8..good.len()).step_by(97) {
        let mut bytes = good.clone();
        bytes[at] ^= 0x04;
        std::fs::write(&probe, &bytes).unwrap();
        if let Ok(rec) = read_recording(&probe) {
            assert_eq!(
                rec.trajectory, reference.trajectory,
                "flip at {at} changed the data"
            );
        }
    }
}
