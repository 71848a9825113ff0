//! The exact record of a run: `/naxle/trajectory`, `naxle.TrajectoryBlock` messages of up to
//! [`BLOCK_SAMPLES`] consecutive samples each, every double bit for bit in a column code that
//! the file's zstd compresses about twice as well as the doubles themselves.
//!
//! A block holds `columns` columns of `samples` values (the columns of a sample, in the order of
//! the metadata's `trajectory_columns`: `t`, `q`, `v`, `tau`, then `input_work` and
//! `dissipated`, the integrals of the input power and the dissipation). Column by column, its `data` is:
//!
//! 1. the values' IEEE-754 bit patterns `x_i` as unsigned 64-bit integers;
//! 2. their third differences `r_i = Δ³x_i` in wrapping (mod 2⁶⁴) arithmetic, with
//!    `x_{-1} = x_{-2} = x_{-3} = 0` (`order = 3`): a smooth column's differences are small
//!    numbers, whatever the value's size;
//! 3. zigzag-coded (`z = (r << 1) ^ (r >> 63)`, arithmetic shift), so small negative numbers are
//!    small too;
//! 4. byte-shuffled: the 8 little-endian byte planes of the column one after the other (plane
//!    `b` holds byte `b` of every `z_i`), so the high bytes, mostly zero, lie together.
//!
//! `data` is `columns × 8 × samples` bytes. Decoding undoes the steps: recombine the planes,
//! un-zigzag (`r = (z >> 1) ^ −(z & 1)`), then three cumulative sums (mod 2⁶⁴) give the bits
//! back. NumPy does it in a few lines (`docs/recording.md`).

use prost::encoding::{decode_key, decode_varint, WireType};

use crate::proto::Out;

/// The topic of the exact record.
pub const TRAJECTORY_TOPIC: &str = "/naxle/trajectory";

/// Samples per block (the last block of a run holds the rest).
pub(crate) const BLOCK_SAMPLES: usize = 1000;

/// The order of the differences of [`encode_columns`] (the message's `order`).
pub(crate) const ORDER: u32 = 3;

/// Most columns a block may declare (a reader's bound before it allocates).
const MAX_COLUMNS: u64 = 1 << 16;

#[inline]
fn zigzag(r: u64) -> u64 {
    (r << 1) ^ (((r as i64) >> 63) as u64)
}

#[inline]
fn unzigzag(z: u64) -> u64 {
    (z >> 1) ^ (z & 1).wrapping_neg()
}

/// Appends the code of `columns` columns of `n` values each (`values` column-major,
/// `values[c * stride + i]`, `stride ≥ n`) to `out`.
pub(crate) fn encode_columns(
    values: &[f64],
    columns: usize,
    stride: usize,
    n: usize,
    out: &mut Vec<u8>,
) {
    let start = out.len();
    out.resize(start + columns * 8 * n, 0);
    let data = &mut out[start..];
    for c in 0..columns {
        let col = &values[c * stride..c * stride + n];
        let planes = &mut data[c * 8 * n..(c + 1) * 8 * n];
        let (mut x1, mut d1, mut d2) = (0u64, 0u64, 0u64);
        for (i, x) in col.iter().enumerate() {
            let x = x.to_bits();
            let e1 = x.wrapping_sub(x1);
            let e2 = e1.wrapping_sub(d1);
            let e3 = e2.wrapping_sub(d2);
            (x1, d1, d2) = (x, e1, e2);
            let z = zigzag(e3);
            for (b, byte) in z.to_le_bytes().into_iter().enumerate() {
                planes[b * n + i] = byte;
            }
        }
    }
}

/// Decodes `data` ([`encode_columns`]' code of `columns` columns of `n` values) into `out`,
/// column-major (`out[c * n + i]`). `data` must be exactly `columns × 8 × n` bytes.
pub(crate) fn decode_columns(
    data: &[u8],
    columns: usize,
    n: usize,
    out: &mut Vec<f64>,
) -> Result<(), String> {
    let expected = columns.checked_mul(8).and_then(|b| b.checked_mul(n));
    if expected != Some(data.len()) {
        return Err(format!(
            "`data` has {} bytes; {columns} columns of {n} samples need {}",
            data.len(),
            expected.map_or("more than this machine can address".into(), |e| e
                .to_string())
        ));
    }
    out.clear();
    out.reserve(columns * n);
    for c in 0..columns {
        let planes = &data[c * 8 * n..(c + 1) * 8 * n];
        let (mut x, mut d1, mut d2) = (0u64, 0u64, 0u64);
        for i in 0..n {
            let mut bytes = [0u8; 8];
            for (b, byte) in bytes.iter_mut().enumerate() {
                *byte = planes[b * n + i];
            }
            let e3 = unzigzag(u64::from_le_bytes(bytes));
            d2 = d2.wrapping_add(e3);
            d1 = d1.wrapping_add(d2);
            x = x.wrapping_add(d1);
            out.push(f64::from_bits(x));
        }
    }
    Ok(())
}

/// Collects samples column by column and encodes them as `naxle.TrajectoryBlock` messages;
/// its buffers are allocated once.
pub(crate) struct BlockWriter {
    columns: usize,
    /// Column-major, `columns × BLOCK_SAMPLES`.
    values: Vec<f64>,
    n: usize,
    first_ns: u64,
    first_t: f64,
    data: Vec<u8>,
    message: Vec<u8>,
}

impl BlockWriter {
    /// A writer of blocks of `columns` columns.
    pub fn new(columns: usize) -> BlockWriter {
        BlockWriter {
            columns,
            values: vec![0.0; columns * BLOCK_SAMPLES],
            n: 0,
            first_ns: 0,
            first_t: 0.0,
            data: Vec::with_capacity(columns * 8 * BLOCK_SAMPLES),
            message: Vec::with_capacity(columns * 8 * BLOCK_SAMPLES + 64),
        }
    }

    /// Adds one sample logged at `ns` (`t` its simulated time), its columns from `row` (exactly
    /// `columns` values). True when the block is full: then [`BlockWriter::take`] it.
    /// A row with fewer values has NaN in the missing columns; values beyond `columns` are
    /// ignored; a push to a full block (not taken) is ignored too.
    pub fn push(&mut self, ns: u64, t: f64, row: impl IntoIterator<Item = f64>) -> bool {
        if self.n == BLOCK_SAMPLES {
            return true;
        }
        if self.n == 0 {
            (self.first_ns, self.first_t) = (ns, t);
        }
        let mut row = row.into_iter();
        for c in 0..self.columns {
            self.values[c * BLOCK_SAMPLES + self.n] = row.next().unwrap_or(f64::NAN);
        }
        self.n += 1;
        self.n == BLOCK_SAMPLES
    }

    /// Whether no sample waits.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// The block of the samples so far, as `(log time of its first sample, message)`; the
    /// writer starts a new block.
    pub fn take(&mut self) -> (u64, &[u8]) {
        let n = std::mem::take(&mut self.n);
        self.data.clear();
        encode_columns(&self.values, self.columns, BLOCK_SAMPLES, n, &mut self.data);
        self.message.clear();
        let mut o = Out(&mut self.message);
        o.stamp(1, self.first_ns);
        o.double(2, self.first_t);
        o.uint(3, n as u32);
        o.uint(4, self.columns as u32);
        o.uint(5, ORDER);
        o.bytes(6, &self.data);
        (self.first_ns, &self.message)
    }
}

/// A decoded block: `samples` samples of `columns` columns, column-major.
#[derive(Debug, PartialEq)]
pub(crate) struct Block {
    pub samples: usize,
    pub columns: usize,
    pub values: Vec<f64>,
}

/// Decodes a `naxle.TrajectoryBlock` message.
pub(crate) fn decode_block(mut msg: &[u8]) -> Result<Block, String> {
    let err = |e: prost::DecodeError| e.to_string();
    let (mut samples, mut columns, mut order, mut data) = (0u64, 0u64, 0u64, None);
    while !msg.is_empty() {
        let (tag, wire) = decode_key(&mut msg).map_err(err)?;
        match (tag, wire) {
            (3..=5, WireType::Varint) => {
                let x = decode_varint(&mut msg).map_err(err)?;
                *[&mut samples, &mut columns, &mut order][tag as usize - 3] = x;
            }
            (6, WireType::LengthDelimited) => {
                let len = decode_varint(&mut msg).map_err(err)?;
                let len = usize::try_from(len)
                    .ok()
                    .filter(|&n| n <= msg.len())
                    .ok_or("`data` runs past the end of the message")?;
                let (head, rest) = msg.split_at(len);
                data = Some(head);
                msg = rest;
            }
            (3..=6, _) => return Err(format!("field number {tag} has wire type {wire:?}")),
            _ => prost::encoding::skip_field(
                wire,
                tag,
                &mut msg,
                prost::encoding::DecodeContext::default(),
            )
            .map_err(err)?,
        }
    }
    if order != u64::from(ORDER) {
        return Err(format!(
            "`order` = {order}: this naxle reads blocks of order {ORDER}"
        ));
    }
    if columns > MAX_COLUMNS {
        return Err(format!("`columns` = {columns}: at most {MAX_COLUMNS}"));
    }
    let data = data.unwrap_or(&[]);
    // `data` is in memory: a consistent size bounds what decoding allocates.
    let (columns, samples) = (
        columns as usize,
        usize::try_from(samples).unwrap_or(usize::MAX),
    );
    let mut values = Vec::new();
    decode_columns(data, columns, samples, &mut values)?;
    Ok(Block {
        samples,
        columns,
        values,
    })
}

/// The energy columns of a block, after `t`, `q`, `v` and `tau`: the integrals of the state
/// (the kinetic and potential energies are functions of the state, recomputed on reading).
pub(crate) const ENERGY_COLUMNS: [&str; 2] = ["input_work", "dissipated"];

/// The number of a block's columns for a robot of sizes `nq`, `nv` and `w` wheels (the length
/// of [`trajectory_columns`]).
pub(crate) fn column_count(nq: usize, nv: usize, w: usize) -> usize {
    1 + nq + nv + w + ENERGY_COLUMNS.len()
}

/// The names of a block's columns for `model` (the metadata's `trajectory_columns`): `t`,
/// `q.<name>` and `v.<name>` (the model's `q_names`, `v_names`), `tau.<j>` per wheel, then
/// [`ENERGY_COLUMNS`].
pub fn trajectory_columns(model: &naxle_core::Model) -> Vec<String> {
    std::iter::once("t".to_string())
        .chain(model.q_names().iter().map(|n| format!("q.{n}")))
        .chain(model.v_names().iter().map(|n| format!("v.{n}")))
        .chain((0..model.n_wheels).map(|j| format!("tau.{j}")))
        .chain(ENERGY_COLUMNS.iter().map(|n| n.to_string()))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn roundtrip(cols: &[Vec<f64>]) -> Vec<Vec<f64>> {
        let n = cols.first().map_or(0, Vec::len);
        let flat: Vec<f64> = cols.iter().flatten().copied().collect();
        let mut data = Vec::new();
        encode_columns(&flat, cols.len(), n, n, &mut data);
        assert_eq!(data.len(), cols.len() * 8 * n);
        let mut out = Vec::new();
        decode_columns(&data, cols.len(), n, &mut out).unwrap();
        out.chunks(n.max(1)).map(<[f64]>::to_vec).collect()
    }

    fn bits(cols: &[Vec<f64>]) -> Vec<Vec<u64>> {
        cols.iter()
            .map(|c| c.iter().map(|x| x.to_bits()).collect())
            .collect()
    }

    #[test]
    fn every_bit_pattern_comes_back() {
        let specials = vec![
            0.0,
            -0.0,
            f64::NAN,
            -f64::NAN,
            f64::from_bits(0x7ff0_0000_dead_beef),
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::MIN_POSITIVE,
            5e-324,
            f64::MAX,
            f64::MIN,
            1.0,
        ];
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let random: Vec<f64> = (0..12)
            .map(|_| {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                f64::from_bits(state)
            })
            .collect();
        let smooth: Vec<f64> = (0..12).map(|i| (0.01 * i as f64).sin()).collect();
        let cols = vec![specials, random, smooth];
        assert_eq!(bits(&roundtrip(&cols)), bits(&cols));
    }

    #[test]
    fn a_smooth_column_codes_to_small_numbers() {
        // Third differences of a smooth column's bits are small: most high byte planes are 0.
        let n = 1000;
        let col: Vec<f64> = (0..n).map(|i| 1.0 + (1e-3 * i as f64).sin()).collect();
        let mut data = Vec::new();
        encode_columns(&col, 1, n, n, &mut data);
        let zero_high = data[5 * n..].iter().filter(|&&b| b == 0).count();
        assert!(
            zero_high > 3 * n - 10,
            "{zero_high} of {} high bytes are 0",
            3 * n
        );
    }

    #[test]
    fn a_block_message_decodes_to_its_samples() {
        let mut w = BlockWriter::new(2);
        let rows: Vec<[f64; 2]> = (0..BLOCK_SAMPLES + 5)
            .map(|i| [i as f64 * 1e-3, (i as f64).sqrt()])
            .collect();
        let mut blocks = Vec::new();
        for (i, r) in rows.iter().enumerate() {
            if w.push(i as u64 * 1_000_000, r[0], *r) {
                let (ns, msg) = w.take();
                blocks.push((ns, decode_block(msg).unwrap()));
            }
        }
        assert!(!w.is_empty());
        let (ns, msg) = w.take();
        blocks.push((ns, decode_block(msg).unwrap()));
        assert!(w.is_empty());
        assert_eq!(blocks[0].0, 0);
        assert_eq!(blocks[1].0, BLOCK_SAMPLES as u64 * 1_000_000);
        assert_eq!(blocks[1].1.samples, 5);
        let mut back = Vec::new();
        for (_, b) in &blocks {
            for i in 0..b.samples {
                back.push([b.values[i], b.values[b.samples + i]]);
            }
        }
        assert_eq!(back, rows);
    }

    #[test]
    fn bad_blocks_are_errors() {
        let mut w = BlockWriter::new(3);
        w.push(0, 0.0, [1.0, 2.0, 3.0]);
        let msg = w.take().1.to_vec();
        assert!(decode_block(&msg).is_ok());
        // Truncated: `data` runs past the end.
        let e = decode_block(&msg[..msg.len() - 1]).unwrap_err();
        assert!(e.contains("runs past"), "{e}");
        // A declared size the data does not have.
        let mut data = Vec::new();
        encode_columns(&[1.0, 2.0, 3.0], 3, 1, 1, &mut data);
        let mut big = Vec::new();
        let mut o = Out(&mut big);
        o.uint(3, 1);
        o.uint(4, 4);
        o.uint(5, ORDER);
        o.bytes(6, &data);
        let e = decode_block(&big).unwrap_err();
        assert!(e.contains("need"), "{e}");
        // Another order.
        let mut o = Vec::new();
        Out(&mut o).uint(5, 2);
        assert!(decode_block(&o).unwrap_err().contains("order"));
        // Huge declared sizes allocate nothing.
        let mut h = Vec::new();
        let mut out = Out(&mut h);
        out.uint(3, u32::MAX);
        out.uint(4, 1 << 16);
        out.uint(5, ORDER);
        assert!(decode_block(&h).unwrap_err().contains("need"));
    }
}
