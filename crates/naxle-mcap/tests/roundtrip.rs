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
    // The exact record in one block (241 samples); the viewer topics at 25 Hz of simulated time
    // (one `FrameTransforms` with every frame), each message the sample of its time; the scene
    // once; the trail at 25 Hz; no forces unless asked for.
    assert_eq!(rec.count(naxle_mcap::TRAJECTORY_TOPIC), 1);
    let viewed: Vec<usize> = (0..trajectory.len()).step_by(8).collect();
    assert_eq!(viewed.len(), 31);
    for topic in TOPICS {
        assert_eq!(rec.count(topic), viewed.len() as u64, "{topic}");
    }
    let mut bodies = Vec::new();
    naxle_mcap::visit_messages(&live, |topic, ns, m| {
        if topic == "/naxle/body" {
            bodies.push((ns, m["t"].as_f64().unwrap(), m["x"].as_f64().unwrap()));
        }
        Ok(())
    })
    .unwrap();
    assert_eq!(bodies.len(), viewed.len());
    for (&(ns, t, x), &k) in bodies.iter().zip(&viewed) {
        assert_eq!(ns, (k as u64) * 5_000_000);
        assert_eq!((t, x), (trajectory.t[k], trajectory.q_at(k)[0]));
    }
    assert_eq!(rec.count("/scene"), 1);
    assert_eq!(rec.count("/naxle/trail"), 30, "one segment per 40 ms");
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
    assert_eq!(rec.count("/naxle/forces"), 3, "0, 40, 80 ms");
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
    assert!(arrows >= 4 * 2, "{arrows} arrows");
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

/// A protobuf recording written before the exact record (format 2 with `/naxle/state` and the
/// other topics at every sample; paper-case1, 0.1 s, `dt_out = 0.005`): it reads back from its
/// per-sample topics as the trajectory the simulation gives today, bit for bit.
#[test]
fn a_protobuf_recording_without_the_exact_record_still_reads() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/protobuf-v2-per-sample-paper-case1.mcap");
    let rec = read_recording(&path).unwrap();
    assert_eq!(rec.metadata["format"], 2);
    assert_eq!(rec.count(naxle_mcap::TRAJECTORY_TOPIC), 0);
    assert_eq!(rec.count("/naxle/state"), 21);
    assert!(rec.warnings.is_empty());
    let (_, sc) = scenario(0.1);
    let run = naxle_core::simulate(&sc.model, &sc.world, sc.torque_input(), &sc.options);
    assert_eq!(rec.trajectory, run.unwrap().trajectory);
}

/// The exact record holds every sample bit for bit whatever the viewer rate, across blocks;
/// the viewer topics follow the rate; a rate that is no rate is refused, naming it.
#[test]
fn the_exact_record_does_not_depend_on_the_view_rate() {
    let mut config = ScenarioConfig::preset("paper-case2").unwrap();
    config.t_end = 2.5;
    config.solver.dt_out = 0.001;
    let sc = config.build().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let mut first = None;
    // Rate, viewer messages, trail segments (one per viewer update, at most 50 Hz, and one to
    // the last sample when it was not a viewer sample).
    for (rate, viewed, segments) in [(25.0, 63, 63), (10.0, 26, 25), (f64::INFINITY, 2501, 125)] {
        let path = dir.path().join(format!("{rate}.mcap"));
        let options = naxle_mcap::RecordOptions {
            view_rate: rate,
            ..Default::default()
        };
        let (trajectory, _) = record(&path, &config, &sc, options);
        let rec = read_recording(&path).unwrap();
        assert_eq!(rec.trajectory, trajectory, "view rate {rate}");
        assert_eq!(rec.count(naxle_mcap::TRAJECTORY_TOPIC), 3, "2501 samples");
        for topic in TOPICS {
            assert_eq!(rec.count(topic), viewed, "{topic} at {rate} Hz");
        }
        assert_eq!(rec.count("/naxle/trail"), segments, "{rate} Hz");
        let rate_meta = rec.metadata["view_rate"].clone();
        assert!(rate_meta == rate || (rate.is_infinite() && rate_meta == "every sample"));
        first.get_or_insert(trajectory);
    }
    for bad in [0.0, -1.0, f64::NAN] {
        let options = naxle_mcap::RecordOptions {
            view_rate: bad,
            ..Default::default()
        };
        let info = RunInfo::from_scenario("paper-case2", &config).unwrap();
        let path = dir.path().join("bad.mcap");
        let e = McapRecorder::create_with(&path, &sc.model, &sc.world, info, options)
            .err()
            .unwrap();
        assert!(e.to_string().contains("view_rate"), "{e}");
        assert!(!path.exists());
    }
}

/// A recording whose world cannot be rebuilt still reads its exact states, with the outputs
/// that need the world as NaN and a warning saying why.
#[test]
fn a_recording_whose_world_cannot_be_rebuilt_reads_its_states_and_warns() {
    let (config, sc) = scenario(0.05);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    let (trajectory, _) = record(&path, &config, &sc, Default::default());
    // Copy the file with a `world` that is no world.
    let bytes = std::fs::read(&path).unwrap();
    let broken = dir.path().join("broken.mcap");
    let mut w = mcap::Writer::new(std::io::BufWriter::new(
        std::fs::File::create(&broken).unwrap(),
    ))
    .unwrap();
    let mut channels = std::collections::BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let id = *channels.entry(m.channel.id).or_insert_with(|| {
            let c = &m.channel;
            let schema = c
                .schema
                .as_ref()
                .map_or(0, |s| w.add_schema(&s.name, &s.encoding, &s.data).unwrap());
            w.add_channel(schema, &c.topic, &c.message_encoding, &c.metadata)
                .unwrap()
        });
        let header = mcap::records::MessageHeader {
            channel_id: id,
            sequence: m.sequence,
            log_time: m.log_time,
            publish_time: m.publish_time,
        };
        w.write_to_known_channel(&header, &m.data).unwrap();
    }
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    for index in &summary.metadata_indexes {
        let mut md = mcap::read::metadata(&bytes, index).unwrap();
        if md.name == "naxle" {
            md.metadata
                .insert("world".into(), r#"{"surface": "nowhere"}"#.into());
        }
        w.write_metadata(&md).unwrap();
    }
    w.finish().unwrap();
    drop(w);
    let path = broken;
    let rec = read_recording(&path).unwrap();
    assert_eq!(rec.trajectory.q, trajectory.q);
    assert_eq!(rec.trajectory.input_work, trajectory.input_work);
    assert!(rec.trajectory.wheels.slip_ratio.iter().all(|x| x.is_nan()));
    assert!(rec.trajectory.kinetic.iter().all(|x| x.is_nan()));
    assert_eq!(rec.warnings.len(), 1);
    assert!(rec.warnings[0].contains("world"), "{}", rec.warnings[0]);
}
