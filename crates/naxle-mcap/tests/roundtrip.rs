//! A recording reloads the run exactly, from the live observer and from a finished trajectory.

use naxle_core::simulate::Tee;
use naxle_core::{run, ScenarioConfig, Trajectory};
use naxle_mcap::{input_json, read_recording, write_trajectory, McapRecorder, RunInfo, TOPICS};

fn scenario(t_end: f64) -> (ScenarioConfig, naxle_core::Scenario) {
    let mut config = ScenarioConfig::preset("paper-case1").unwrap();
    config.t_end = t_end;
    config.solver.dt_out = 0.005;
    let sc = config.build().unwrap();
    (config, sc)
}

/// Runs `sc` recorded to `path` with `options` and kept in memory; the run and how it ended.
fn record(
    path: &std::path::Path,
    config: &ScenarioConfig,
    sc: &naxle_core::Scenario,
    options: naxle_mcap::RecordOptions,
) -> (Trajectory, naxle_core::RunSummary) {
    let info = RunInfo::from_scenario("paper-case1", config).unwrap();
    let mut recorder =
        McapRecorder::create_with(path, &sc.model, &sc.world, info, options).unwrap();
    let mut trajectory = Trajectory::new(&sc.model);
    let summary = run(
        &sc.model,
        &sc.world,
        sc.torque_input(),
        &sc.options,
        &mut Tee(&mut recorder, &mut trajectory),
    )
    .unwrap();
    recorder.finish(&summary).unwrap();
    (trajectory, summary)
}

#[test]
fn live_and_replayed_recordings_hold_the_exact_trajectory() {
    let (config, sc) = scenario(1.2);
    let dir = tempfile::tempdir().unwrap();
    let live = dir.path().join("live.mcap");
    let (trajectory, summary) = record(&live, &config, &sc, Default::default());
    assert!(summary.error.is_none());

    let rec = read_recording(&live).unwrap();
    // Every sample, every per-wheel quantity, every energy: bit for bit.
    assert_eq!(rec.trajectory, trajectory);
    assert_eq!(rec.balance_residual, trajectory.balance_residual());
    assert_eq!(rec.q_names, sc.model.q_names());
    // One message per sample on each per-sample topic (one `FrameTransforms` with every frame);
    // the scene once; the trail at 50 Hz of simulated time; no forces unless asked for.
    for topic in TOPICS {
        assert_eq!(rec.count(topic), trajectory.len() as u64, "{topic}");
    }
    assert_eq!(rec.count("/scene"), 1);
    let updates = (1.2 / 0.02) as u64;
    assert_eq!(rec.count("/naxle/trail"), updates, "one segment per 20 ms");
    assert_eq!(rec.count("/naxle/forces"), 0);
    assert_eq!(rec.count(naxle_mcap::TERRAIN_TOPIC), 1);
    assert_eq!(rec.metadata["format"], naxle_mcap::FORMAT_VERSION);
    assert_eq!(rec.metadata["time_base"], "sim");
    assert!(rec
        .topics
        .iter()
        .all(|t| t.encoding == "protobuf" && !t.schema.is_empty()));
    assert_eq!(
        rec.metadata["stats"]["accepted_steps"],
        summary.stats.accepted_steps
    );

    // The same trajectory replayed from memory gives the same arrays.
    let replayed = dir.path().join("replayed.mcap");
    let info = RunInfo::from_parts(
        "replay",
        &sc.model,
        &config.surface,
        &sc.world.terrain,
        input_json(&sc.input),
        &sc.options,
    );
    write_trajectory(&replayed, &sc.model, &sc.world, info, &trajectory, &summary).unwrap();
    let again = read_recording(&replayed).unwrap();
    // Everything a live recording holds, to the bit: the replay recomputes what a trajectory
    // does not store.
    assert_eq!(again.trajectory, rec.trajectory);
    assert_eq!(again.balance_residual, rec.balance_residual);
    assert_eq!(again.metadata["figures"], rec.metadata["figures"]);
    assert_eq!(again.topics, rec.topics);
}

#[test]
fn forces_and_the_wall_time_base_are_recorded_when_asked_for() {
    use naxle_mcap::{RecordOptions, TimeBase};
    let (config, sc) = scenario(0.1);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("forces.mcap");
    let before = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_nanos() as u64;
    let options = RecordOptions {
        time_base: TimeBase::Wall,
        forces: true,
        ..RecordOptions::default()
    };
    let (trajectory, _) = record(&path, &config, &sc, options);
    let rec = read_recording(&path).unwrap();
    assert_eq!(
        rec.trajectory, trajectory,
        "the samples keep simulated time in t"
    );
    assert_eq!(rec.count("/naxle/forces"), 6, "0, 20, …, 100 ms");
    assert_eq!(rec.metadata["time_base"], "wall");
    let offset = rec.metadata["time_offset_ns"].as_u64().unwrap();
    assert!(
        offset >= before && rec.time_range_ns.0 == offset,
        "{offset} {before}"
    );
    assert_eq!(rec.time_range_ns.1 - rec.time_range_ns.0, 100_000_000);
    // Arrows at the contact points, along the traction forces of the samples.
    let mut arrows = 0;
    naxle_mcap::visit_messages(&path, |topic, _, m| {
        if topic == "/naxle/forces" {
            let e = &m["entities"][0];
            assert_eq!(e["frame_id"], "base_link");
            arrows += e["arrows"].as_array().unwrap().len();
        }
        Ok(())
    })
    .unwrap();
    assert!(arrows >= 4 * 5, "{arrows} arrows");
}

#[test]
fn a_recorder_dropped_without_finish_leaves_nothing() {
    let (config, sc) = scenario(0.01);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("x.mcap");
    let info = RunInfo::from_scenario("x", &config).unwrap();
    let recorder = McapRecorder::create(&path, &sc.model, &sc.world, info).unwrap();
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        1,
        "a temporary file"
    );
    drop(recorder);
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}

#[test]
fn a_failed_run_is_recorded_with_its_error() {
    let (config, mut sc) = scenario(1.0);
    sc.options.solver.max_steps = 50;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("f.mcap");
    let info = RunInfo::from_scenario("f", &config).unwrap();
    let mut recorder = McapRecorder::create(&path, &sc.model, &sc.world, info).unwrap();
    let summary = run(
        &sc.model,
        &sc.world,
        sc.torque_input(),
        &sc.options,
        &mut recorder,
    )
    .unwrap();
    assert!(summary.error.is_some());
    recorder.finish(&summary).unwrap();
    let rec = read_recording(&path).unwrap();
    assert_eq!(rec.metadata["status"], "failed");
    assert_eq!(rec.error.as_ref().unwrap()["kind"], "too_many_steps");
    assert_eq!(rec.len(), summary.samples);
}

#[test]
fn recorders_of_one_process_writing_one_path_do_not_share_a_temporary_file() {
    let (config, sc) = scenario(0.01);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("same.mcap");
    std::thread::scope(|scope| {
        for _ in 0..4 {
            scope.spawn(|| {
                let info = RunInfo::from_scenario("same", &config).unwrap();
                let mut recorder = McapRecorder::create(&path, &sc.model, &sc.world, info).unwrap();
                let input = sc.torque_input();
                let summary = run(&sc.model, &sc.world, input, &sc.options, &mut recorder).unwrap();
                recorder.finish(&summary).unwrap();
            });
        }
    });
    let rec = read_recording(&path).unwrap();
    assert!(rec.error.is_none());
    let names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, ["same.mcap"], "no temporary file remains");
}

#[test]
fn a_final_name_of_250_characters_is_accepted() {
    let (config, sc) = scenario(0.005);
    let dir = tempfile::tempdir().unwrap();
    let name = format!("{}.mcap", "n".repeat(245));
    assert_eq!(name.len(), 250);
    let path = dir.path().join(&name);
    let info = RunInfo::from_scenario("long", &config).unwrap();
    let mut recorder = McapRecorder::create(&path, &sc.model, &sc.world, info).unwrap();
    let input = sc.torque_input();
    let summary = run(&sc.model, &sc.world, input, &sc.options, &mut recorder).unwrap();
    recorder.finish(&summary).unwrap();
    read_recording(&path).unwrap();
}

/// A JSON recording of format 1, written by naxle before protobuf (paper-case1, 0.05 s,
/// `dt_out = 0.01`): it reads back as the same trajectory the simulation gives today.
#[test]
fn a_json_recording_of_format_1_still_reads() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/json-v2-paper-case1.mcap");
    let rec = read_recording(&path).unwrap();
    assert!(rec.metadata["format"].is_null(), "format 1 has no key");
    assert_eq!(rec.metadata["model_version"], 2);
    assert!(rec.topics.iter().all(|t| t.encoding == "json"));
    assert_eq!(rec.count("/tf"), 6 * 5, "one FrameTransform per frame");
    let mut config = ScenarioConfig::preset("paper-case1").unwrap();
    config.t_end = 0.05;
    config.solver.dt_out = 0.01;
    let sc = config.build().unwrap();
    let mut trajectory = Trajectory::new(&sc.model);
    run(
        &sc.model,
        &sc.world,
        sc.torque_input(),
        &sc.options,
        &mut trajectory,
    )
    .unwrap();
    assert_eq!(rec.len(), trajectory.len());
    assert_eq!(rec.trajectory.t, trajectory.t);
    let close = |a: &[f64], b: &[f64], what: &str| {
        assert_eq!(a.len(), b.len(), "{what}");
        for (x, y) in a.iter().zip(b) {
            assert!(
                (x - y).abs() <= 1e-9 * (1.0 + y.abs()),
                "{what}: {x} vs {y}"
            );
        }
    };
    close(&rec.trajectory.q, &trajectory.q, "q");
    close(&rec.trajectory.v, &trajectory.v, "v");
    close(
        &rec.trajectory.wheels.normal_load,
        &trajectory.wheels.normal_load,
        "normal_load",
    );
    // Its messages are visited as JSON values like a protobuf file's.
    let mut tf = 0;
    naxle_mcap::visit_messages(&path, |topic, _, m| {
        if topic == "/tf" {
            assert!(m["child_frame_id"].is_string());
            tf += 1;
        }
        Ok(())
    })
    .unwrap();
    assert_eq!(tf, 30);
}

/// A paced recording (`realtime`) that is interrupted writes what is queued at once: a Ctrl-C
/// does not wait for the queue to play out at the real-time factor.
#[test]
fn an_interrupted_paced_recording_finishes_without_playing_out_its_queue() {
    use naxle_core::{Sample, SampleObserver, StopFlag};
    use naxle_mcap::RecordOptions;
    use std::ops::ControlFlow;

    /// Stops the run once `t` reaches `at`.
    struct StopAt(StopFlag, f64);
    impl SampleObserver for StopAt {
        fn on_sample(&mut self, s: &Sample<'_>) -> ControlFlow<()> {
            if s.t >= self.1 {
                self.0.stop();
            }
            ControlFlow::Continue(())
        }
    }
    let (config, mut sc) = scenario(0.5);
    let stop = StopFlag::new();
    sc.options.stop = Some(stop.clone());
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("paced.mcap");
    let info = RunInfo::from_scenario("paced", &config).unwrap();
    // 1/1000 of real time: the 0.2 s that run before the stop would take 200 s to play out.
    let options = RecordOptions {
        realtime: Some(1e-3),
        ..RecordOptions::default()
    };
    let mut recorder =
        McapRecorder::create_with(&path, &sc.model, &sc.world, info, options).unwrap();
    let start = std::time::Instant::now();
    let summary = run(
        &sc.model,
        &sc.world,
        sc.torque_input(),
        &sc.options,
        &mut Tee(&mut recorder, &mut StopAt(stop, 0.2)),
    )
    .unwrap();
    recorder.finish(&summary).unwrap();
    let elapsed = start.elapsed().as_secs_f64();
    assert!(elapsed < 4.0, "{elapsed} s: the queue was played out");
    let rec = read_recording(&path).unwrap();
    assert_eq!(rec.metadata["status"], "interrupted");
    assert_eq!(rec.len(), summary.samples);
    assert!(rec.len() >= 41, "{} samples", rec.len());
}
