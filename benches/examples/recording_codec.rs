//! Study: how small can the exact trajectory be? Bytes per sample of lossless column codecs
//! (zstd after a transform) on paper case 1 at 1 ms output.
//! `cargo run --release -p naxle-benches --example recording_codec [CASE] [BLOCK]`.

use naxle_core::{simulate, ScenarioConfig, WheelOutputs};

fn shuffle(words: &[u64]) -> Vec<u8> {
    let n = words.len();
    let mut out = vec![0u8; n * 8];
    for (i, w) in words.iter().enumerate() {
        for b in 0..8 {
            out[b * n + i] = (w >> (8 * b)) as u8;
        }
    }
    out
}

fn zig(x: i64) -> u64 {
    ((x << 1) ^ (x >> 63)) as u64
}

fn codec(col: &[f64], kind: &str) -> Vec<u64> {
    let bits: Vec<u64> = col.iter().map(|x| x.to_bits()).collect();
    match kind {
        "raw" => bits,
        "xor" => (0..bits.len())
            .map(|i| {
                if i == 0 {
                    bits[0]
                } else {
                    bits[i] ^ bits[i - 1]
                }
            })
            .collect(),
        "delta" => (0..bits.len())
            .map(|i| {
                if i == 0 {
                    bits[0]
                } else {
                    zig(bits[i].wrapping_sub(bits[i - 1]) as i64)
                }
            })
            .collect(),
        "delta2" => (0..bits.len())
            .map(|i| match i {
                0 => bits[0],
                1 => zig(bits[1].wrapping_sub(bits[0]) as i64),
                _ => zig(bits[i]
                    .wrapping_sub(bits[i - 1].wrapping_mul(2))
                    .wrapping_add(bits[i - 2]) as i64),
            })
            .collect(),
        "delta3" => (0..bits.len())
            .map(|i| match i {
                0 => bits[0],
                1 => zig(bits[1].wrapping_sub(bits[0]) as i64),
                2 => zig(bits[2]
                    .wrapping_sub(bits[1].wrapping_mul(2))
                    .wrapping_add(bits[0]) as i64),
                _ => zig(bits[i]
                    .wrapping_sub(bits[i - 1].wrapping_mul(3))
                    .wrapping_add(bits[i - 2].wrapping_mul(3))
                    .wrapping_sub(bits[i - 3]) as i64),
            })
            .collect(),
        "fxor2" => (0..col.len())
            .map(|i| match i {
                0 => bits[0],
                1 => bits[1] ^ bits[0],
                _ => bits[i] ^ (2.0 * col[i - 1] - col[i - 2]).to_bits(),
            })
            .collect(),
        _ => unreachable!(),
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let case = args.get(1).map(String::as_str).unwrap_or("paper-case1");
    let block: usize = args.get(2).map(|s| s.parse()).transpose()?.unwrap_or(1000);
    let mut config = ScenarioConfig::preset(case)?;
    config.solver.dt_out = 1e-3;
    let sc = config.build()?;
    let out = simulate(&sc.model, &sc.world, sc.torque_input(), &sc.options)?;
    let tr = &out.trajectory;
    let n = tr.len();
    let col_of = |flat: &[f64], width: usize, k: usize| -> Vec<f64> {
        (0..n).map(|i| flat[i * width + k]).collect()
    };
    let mut groups: Vec<(&str, Vec<Vec<f64>>)> = Vec::new();
    let mut state = vec![tr.t.clone()];
    state.extend((0..tr.nq).map(|k| col_of(&tr.q, tr.nq, k)));
    state.extend((0..tr.nv).map(|k| col_of(&tr.v, tr.nv, k)));
    state.extend((0..tr.n_wheels).map(|k| col_of(&tr.tau, tr.n_wheels, k)));
    groups.push(("state", state));
    let mut wheels = Vec::new();
    for (_, c) in WheelOutputs::QUANTITIES.iter().zip(tr.wheels.columns()) {
        wheels.extend((0..tr.n_wheels).map(|k| col_of(c, tr.n_wheels, k)));
    }
    groups.push(("wheels", wheels));
    groups.push((
        "energy",
        vec![
            tr.kinetic.clone(),
            tr.potential.clone(),
            tr.input_work.clone(),
            tr.dissipated.clone(),
        ],
    ));
    println!("{case}: {n} samples, blocks of {block}");
    for level in [1, 3] {
        for kind in ["raw", "xor", "delta", "delta2", "delta3", "fxor2", "min"] {
            let mut line = format!("zstd {level} {kind:>6}:");
            let mut total = 0.0;
            for (name, cols) in &groups {
                let mut bytes = 0usize;
                for start in (0..n).step_by(block) {
                    let end = (start + block).min(n);
                    let mut buf = Vec::new();
                    for c in cols {
                        let words = if kind == "min" {
                            let size =
                                |w: &[u64]| zstd::bulk::compress(&shuffle(w), level).unwrap().len();
                            ["delta", "delta2", "delta3"]
                                .iter()
                                .map(|k| codec(&c[start..end], k))
                                .min_by_key(|w| size(w))
                                .unwrap()
                        } else {
                            codec(&c[start..end], kind)
                        };
                        buf.extend(shuffle(&words));
                    }
                    bytes += zstd::bulk::compress(&buf, level)?.len();
                }
                let per = bytes as f64 / n as f64;
                total += per;
                line += &format!(" {name} {per:.0} ({} cols)", cols.len());
            }
            println!("{line}  total {total:.0} B/sample");
        }
    }
    Ok(())
}
