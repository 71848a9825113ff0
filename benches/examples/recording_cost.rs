//! The cost of recording paper case 1 (4 s, 1 ms output) to MCAP, side by side with the same run
//! unrecorded, interleaved in one process (this VM's speed drifts by ±15 % between criterion
//! groups): best and median of `N` alternating runs each, and the file sizes.
//! `cargo run --release -p naxle-benches --example recording_cost [N]`.

use std::time::Instant;

use naxle_benches::{record_run, NoOp};
use naxle_core::{run, ScenarioConfig};
use naxle_mcap::RecordOptions;

fn stats(mut xs: Vec<f64>) -> (f64, f64) {
    xs.sort_by(f64::total_cmp);
    (xs[0], xs[xs.len() / 2])
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let n: usize = std::env::args()
        .nth(1)
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(15);
    let config = ScenarioConfig::preset("paper-case1")?;
    let sc = config.build()?;
    let dir = tempfile_dir()?;
    let layouts = [
        (
            "default (exact record, viewer 25 Hz)",
            RecordOptions::default(),
        ),
        (
            "viewer topics at every sample",
            RecordOptions {
                view_rate: f64::INFINITY,
                ..Default::default()
            },
        ),
    ];
    let mut plain = Vec::new();
    let mut recorded = vec![Vec::new(); layouts.len()];
    let mut sizes = vec![0u64; layouts.len()];
    for _ in 0..n {
        let t0 = Instant::now();
        run(
            &sc.model,
            &sc.world,
            sc.torque_input(),
            &sc.options,
            &mut NoOp,
        )?;
        plain.push(t0.elapsed().as_secs_f64() * 1e3);
        for (k, (_, options)) in layouts.iter().enumerate() {
            let path = dir.join(format!("case1-{k}.mcap"));
            let t0 = Instant::now();
            record_run(&path, &config, &sc, options.clone())?;
            recorded[k].push(t0.elapsed().as_secs_f64() * 1e3);
            sizes[k] = std::fs::metadata(&path)?.len();
        }
    }
    let (best0, med0) = stats(plain);
    println!(
        "| run | best of {n} [ms] | median [ms] | median ratio | file [MB] | MB per simulated s |"
    );
    println!("|---|---:|---:|---:|---:|---:|");
    println!("| no recording | {best0:.1} | {med0:.1} | 1 | — | — |");
    for (k, (name, _)) in layouts.iter().enumerate() {
        let (best, med) = stats(recorded[k].clone());
        println!(
            "| {name} | {best:.1} | {med:.1} | {:.2} | {:.3} | {:.3} |",
            med / med0,
            sizes[k] as f64 / 1e6,
            sizes[k] as f64 / 1e6 / sc.options.t_end
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
    Ok(())
}

fn tempfile_dir() -> std::io::Result<std::path::PathBuf> {
    let dir = std::env::temp_dir().join(format!("naxle-recording-cost-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    Ok(dir)
}
