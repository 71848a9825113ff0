//! Solver statistics and one wall-clock time of each of the paper's cases (docs/performance.md):
//! `cargo run --release -p naxle-benches --example case_stats`.

use std::time::Instant;

use naxle_benches::NoOp;
use naxle_core::{run, ScenarioConfig};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    println!("| case | rhs evaluations | accepted steps | rejected steps | mean accepted h [µs] | best of 5 wall [ms] |");
    println!("|---|---:|---:|---:|---:|---:|");
    for name in ["paper-case1", "paper-case2", "paper-case3", "paper-case4"] {
        let sc = ScenarioConfig::preset(name)?.build()?;
        let mut best = f64::INFINITY;
        let mut stats = None;
        for _ in 0..5 {
            let t0 = Instant::now();
            let summary = run(
                &sc.model,
                &sc.world,
                sc.torque_input(),
                &sc.options,
                &mut NoOp,
            )?;
            best = best.min(t0.elapsed().as_secs_f64());
            if let Some(e) = summary.error {
                return Err(e.into());
            }
            stats = Some(summary.stats);
        }
        let s = stats.expect("five runs");
        println!(
            "| {name} | {} | {} | {} | {:.1} | {:.1} |",
            s.rhs_evaluations,
            s.accepted_steps,
            s.rejected_steps,
            sc.options.t_end / s.accepted_steps as f64 * 1e6,
            best * 1e3
        );
    }
    Ok(())
}
