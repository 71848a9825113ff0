//! The paper's case 1 end to end: 4 s from rest at `rtol = 1e-6`, `atol = 1e-9`, without
//! recording (a no-op observer), with an in-memory trajectory every 1 ms, and with MCAP recording
//! every 1 ms (`naxle_mcap::McapRecorder`, zstd chunks, into a file under the system temp
//! directory, finished and removed each iteration): the default layout (the exact record, the
//! viewer topics at 25 Hz) and the viewer topics at every sample.

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use naxle_benches::NoOp;
use naxle_core::{run, simulate, ScenarioConfig};

fn case1(c: &mut Criterion) {
    let config = ScenarioConfig::preset("paper-case1").expect("the paper-case1 preset");
    let sc = config.build().expect("a valid scenario");
    assert_eq!(sc.options.solver.dt_out, 1e-3);
    let mut group = c.benchmark_group("paper_case1");
    if !naxle_benches::quick() {
        group
            .sample_size(20)
            .measurement_time(Duration::from_secs(8));
    }
    group.bench_function("no_recording", |b| {
        b.iter(|| {
            let summary = run(
                &sc.model,
                &sc.world,
                sc.torque_input(),
                &sc.options,
                &mut NoOp,
            )
            .expect("a run");
            assert!(summary.error.is_none());
            black_box(summary.stats)
        })
    });
    group.bench_function("trajectory_1ms", |b| {
        b.iter(|| {
            let out =
                simulate(&sc.model, &sc.world, sc.torque_input(), &sc.options).expect("a run");
            assert!(out.summary.error.is_none());
            black_box(out.trajectory.len())
        })
    });
    let dir = std::env::temp_dir().join(format!("naxle-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a temporary directory");
    let path = dir.join("case1.mcap");
    for (name, view_rate) in [
        ("mcap_1ms", naxle_mcap::DEFAULT_VIEW_RATE),
        // The viewer topics at every sample (`--view-rate all`), for comparison.
        ("mcap_1ms_every_sample", f64::INFINITY),
    ] {
        let options = naxle_mcap::RecordOptions {
            view_rate,
            ..Default::default()
        };
        group.bench_function(name, |b| {
            b.iter(|| {
                let written = naxle_benches::record_run(&path, &config, &sc, options.clone())
                    .expect("a recorded run");
                black_box(written);
            })
        });
    }
    group.finish();
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group! {
    name = benches;
    config = naxle_benches::criterion();
    targets = case1
}
criterion_main!(benches);
