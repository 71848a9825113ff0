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

#[test]
fn live_and_replayed_recordings_hold_the_exact_trajectory() {
    let (config, sc) = scenario(1.2);
    let dir = tempfile::tempdir().unwrap();
    let live = dir.path().join("live.mcap");
    let info = RunInfo::from_scenario("paper-case1", &config).unwrap();
    let mut recorder = McapRecorder::create(&live, &sc.model, &sc.world.terrain, info).unwrap();
    let mut trajectory = Trajectory::new(&sc.model);
    let summary = run(
        &sc.model,
        &sc.world,
        sc.torque_input(),
        &sc.options,
        &mut Tee(&mut recorder, &mut trajectory),
    )
    .unwrap();
    assert!(summary.error.is_none());
    recorder.finish(&summary).unwrap();

    let rec = read_recording(&live).unwrap();
    // Every sample, every per-wheel quantity, every energy: bit for bit.
    assert_eq!(rec.trajectory, trajectory);
    assert_eq!(rec.balance_residual, trajectory.balance_residual());
    assert_eq!(rec.q_names, sc.model.q_names());
    for topic in TOPICS {
        let per = if *topic == "/tf" {
            1 + sc.model.n_wheels
        } else {
            1
        };
        assert_eq!(rec.count(topic), (trajectory.len() * per) as u64, "{topic}");
    }
    assert_eq!(rec.count(naxle_mcap::TERRAIN_TOPIC), 1);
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
fn a_recorder_dropped_without_finish_leaves_nothing() {
    let (config, sc) = scenario(0.01);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("x.mcap");
    let info = RunInfo::from_scenario("x", &config).unwrap();
    let recorder = McapRecorder::create(&path, &sc.model, &sc.world.terrain, info).unwrap();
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
    let mut recorder = McapRecorder::create(&path, &sc.model, &sc.world.terrain, info).unwrap();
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
                let mut recorder =
                    McapRecorder::create(&path, &sc.model, &sc.world.terrain, info).unwrap();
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
    let mut recorder = McapRecorder::create(&path, &sc.model, &sc.world.terrain, info).unwrap();
    let input = sc.torque_input();
    let summary = run(&sc.model, &sc.world, input, &sc.options, &mut recorder).unwrap();
    recorder.finish(&summary).unwrap();
    read_recording(&path).unwrap();
}
