"""A recording written by the `naxle` CLI, read back by the PyPI `mcap` package.

The binary is `target/release/naxle` (the README's test command builds it first) or
`target/debug/naxle`; when neither exists and cargo is on PATH, a debug build is made.
"""

import json
import math
import shutil
import subprocess
from collections import Counter
from pathlib import Path
from typing import Any

import pytest

mcap_reader = pytest.importorskip("mcap.reader", reason="the `mcap` package is not installed")
DecoderFactory = pytest.importorskip(
    "mcap_protobuf.decoder", reason="`mcap-protobuf-support` is not installed").DecoderFactory

REPO = Path(__file__).resolve().parents[2]
T_END = 0.3
DT_OUT = 0.01
N_SAMPLES = 31  # 0, 0.01, ..., 0.3
N_WHEELS = 4
# Per-sample topics: schema, messages per sample.
TOPICS = {
    "/naxle/state": ("naxle.State", 1),
    "/naxle/body": ("naxle.Body", 1),
    "/naxle/wheels": ("naxle.Wheels", 1),
    "/naxle/energy": ("naxle.Energy", 1),
    "/tf": ("foxglove.FrameTransforms", 1),
}
# Once per run: the scene (body and wheels, frame-locked) and the terrain mesh.
RUN_TOPICS = {"/scene": ("foxglove.SceneUpdate", 1), "/terrain": ("foxglove.SceneUpdate", 1)}
# The path trail, one segment every 20 ms of simulated time.
VIEWER_TOPICS = {"/naxle/trail": ("foxglove.SceneUpdate", round(T_END / 0.02))}


def naxle_binary() -> Path:
    found = [p for p in (REPO / "target/release/naxle", REPO / "target/debug/naxle") if p.exists()]
    if found:
        # The newest build, so a stale release binary does not shadow a fresh debug one.
        return max(found, key=lambda p: p.stat().st_mtime)
    if shutil.which("cargo") is None:
        pytest.skip("no naxle binary in target/ and no cargo to build one "
                    "(run `cargo build --release -p naxle-cli`)")
    build = subprocess.run(["cargo", "build", "-p", "naxle-cli"], cwd=REPO,
                           capture_output=True, text=True, timeout=1200)
    if build.returncode != 0:
        pytest.skip(f"cannot build the naxle binary: {build.stderr[-2000:]}")
    return REPO / "target/debug/naxle"


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("mcap") / "case1.mcap"
    scenario = REPO / "examples/paper_case1.toml"
    done = subprocess.run(
        [str(naxle_binary()), "run", str(scenario), "-o", str(out), "--t-end", str(T_END),
         "--dt-out", str(DT_OUT), "--quiet"],
        capture_output=True, text=True, timeout=600,
    )
    assert done.returncode == 0, done.stderr
    return out


def read_all(path: Path) -> tuple[Any, list[tuple[Any, Any, Any, Any]], list[Any], list[Any]]:
    """Everything in the file, every message decoded by `mcap-protobuf-support`."""
    with open(path, "rb") as f:
        reader = mcap_reader.make_reader(f, validate_crcs=True,
                                          decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        messages = list(reader.iter_decoded_messages(log_time_order=False))
        metadata = list(reader.iter_metadata())
        attachments = list(reader.iter_attachments())
    return summary, messages, metadata, attachments


def stamp_ns(stamp: Any) -> int:
    # Foxglove's Timestamp is google.protobuf.Timestamp on the wire.
    return stamp.seconds * 1_000_000_000 + stamp.nanos


def test_every_topic_is_present_with_one_message_per_grid_point(recording: Path) -> None:
    summary, messages, _, _ = read_all(recording)
    topics = {c.topic: c for c in summary.channels.values()}
    every = {**TOPICS, **RUN_TOPICS, **VIEWER_TOPICS}
    # `/naxle/forces` is declared; it has messages only with `--forces`.
    assert set(topics) == set(every) | {"/naxle/forces"}
    for topic, (schema_name, _) in every.items():
        channel = topics[topic]
        assert channel.message_encoding == "protobuf"
        schema = summary.schemas[channel.schema_id]
        assert (schema.name, schema.encoding) == (schema_name, "protobuf")
    counts = Counter(channel.topic for _, channel, _, _ in messages)
    for topic, (_, per_sample) in TOPICS.items():
        assert counts[topic] == N_SAMPLES * per_sample, topic
    for topic, (_, n) in {**RUN_TOPICS, **VIEWER_TOPICS}.items():
        assert counts[topic] == n, topic
    assert counts["/naxle/forces"] == 0
    assert summary.statistics.message_count == len(messages)
    assert summary.statistics.chunk_count >= 1


def test_timestamps_are_simulated_time_and_monotonic(recording: Path) -> None:
    _, messages, _, _ = read_all(recording)
    # In file order, the per-sample topics are in non-decreasing log_time; the terrain mesh
    # (covering the whole path) is written at the end with the first sample's time.
    times = [m.log_time for _, c, m, _ in messages if c.topic not in RUN_TOPICS]
    assert times == sorted(times), "messages in non-decreasing log_time"
    terrain = [m.log_time for _, c, m, _ in messages if c.topic == "/terrain"]
    assert terrain == [0]
    state = [(m, p) for _, c, m, p in messages if c.topic == "/naxle/state"]
    for k, (m, proto) in enumerate(state):
        assert m.log_time == m.publish_time
        assert m.log_time == round(k * DT_OUT * 1e9)
        assert stamp_ns(proto.timestamp) == m.log_time
        assert math.isclose(proto.t, k * DT_OUT, rel_tol=0, abs_tol=1e-12)
    for _, c, m, proto in messages:
        if c.topic == "/tf":
            stamps = [t.timestamp for t in proto.transforms]
        elif c.topic in RUN_TOPICS or c.topic in VIEWER_TOPICS:
            stamps = [e.timestamp for e in proto.entities]
        else:
            stamps = [proto.timestamp]
        for s in stamps:
            assert stamp_ns(s) == m.log_time, c.topic


def test_every_message_decodes_with_the_fields_of_its_schema(recording: Path) -> None:
    _, messages, _, _ = read_all(recording)
    state = [p for _, c, _, p in messages if c.topic == "/naxle/state"]
    assert len(state[0].q) == 6 + 5 * N_WHEELS
    assert len(state[0].tau) == N_WHEELS
    tf = [p for _, c, _, p in messages if c.topic == "/tf"]
    for proto in tf:
        assert [t.child_frame_id for t in proto.transforms] == (
            ["base_link"] + [f"wheel_{j}" for j in range(N_WHEELS)])
    wheels = [p for _, c, _, p in messages if c.topic == "/naxle/wheels"]
    assert [w.side for w in wheels[0].wheels] == ["right", "left"] * (N_WHEELS // 2)
    # The plot paths of Foxglove: `/naxle/wheels.wheels[0].slip_ratio`.
    fields = [f.name for f in wheels[0].wheels[0].DESCRIPTOR.fields]
    assert fields[:3] == ["index", "axle", "side"]
    assert {"slip_ratio", "normal_load", "force_x", "terrain_height"} <= set(fields)
    scene = [p for _, c, _, p in messages if c.topic == "/scene"][0]
    assert [e.id for e in scene.entities] == ["body"] + [f"wheel_{j}" for j in range(N_WHEELS)]
    assert all(e.frame_locked for e in scene.entities)
    trail = [p for _, c, _, p in messages if c.topic == "/naxle/trail"]
    assert len({p.entities[0].id for p in trail}) == len(trail), "one entity per segment"
    # The segments join into one path.
    for a, b in zip(trail, trail[1:]):
        assert a.entities[0].lines[0].points[1] == b.entities[0].lines[0].points[0]


def test_metadata_and_attachment(recording: Path) -> None:
    _, _, metadata, attachments = read_all(recording)
    records = {m.name: m.metadata for m in metadata}
    assert "naxle" in records and "naxle.error" not in records
    meta = records["naxle"]
    assert meta["status"] == "ok"
    assert meta["format"] == "2" and meta["time_base"] == "sim"
    robot = json.loads(meta["robot"])
    assert robot["wheel_radius"] == 0.04
    assert json.loads(meta["solver"])["dt_out"] == DT_OUT
    assert json.loads(meta["stats"])["accepted_steps"] > 0
    assert json.loads(meta["q_names"])[:6] == ["x", "y", "z", "roll", "pitch", "yaw"]
    assert [a.name for a in attachments] == ["paper_case1.toml"]
    assert attachments[0].data == (REPO / "examples/paper_case1.toml").read_bytes()


def test_read_mcap_returns_the_recorded_state(recording: Path) -> None:
    naxle = pytest.importorskip("naxle")
    if not hasattr(naxle, "read_mcap"):
        pytest.skip("naxle.read_mcap is not in this build of the Python module yet")
    _, messages, _, _ = read_all(recording)
    state = [p for _, c, _, p in messages if c.topic == "/naxle/state"]
    rec = naxle.read_mcap(str(recording))
    assert [list(row) for row in rec.q] == [list(s.q) for s in state]
    assert [list(row) for row in rec.v] == [list(s.v) for s in state]


def test_to_mcap_then_read_mcap_round_trips_exactly(tmp_path: Path) -> None:
    naxle = pytest.importorskip("naxle")
    robot, surface, torque, _ = naxle.scenario("paper-case1")
    traj = naxle.simulate(robot, surface, torque, 0.2, dt_out=0.01)
    path = tmp_path / "traj.mcap"
    traj.to_mcap(path)
    rec = naxle.read_mcap(path)
    assert len(rec) == len(traj) == 21
    for name in ("t", "q", "v", "tau"):
        a, b = getattr(rec, name), getattr(traj, name)
        assert a.shape == b.shape and a.dtype == b.dtype
        assert (a == b).all(), name  # bit for bit
    assert set(rec.wheels) == set(traj.wheels)
    assert (rec.wheels["slip_ratio"] == traj.wheels["slip_ratio"]).all()
    assert set(rec.energy) == set(traj.energy)
    assert (rec.energy["input_work"] == traj.energy["input_work"]).all()
    assert rec.error is None and traj.error is None
    assert rec.q_names == traj.q_names and rec.v_names == traj.v_names
    assert rec.metadata["stats"]["accepted_steps"] == traj.stats["accepted_steps"]
    assert rec.metadata["robot"]["wheel_radius"] == 0.04
    assert rec.metadata["torque"]["schedule"][1][0] == 1.0
    assert rec.robot == robot
    # Every topic, decoded by the official reader, holds the values of the trajectory, bit
    # for bit.
    _, messages, _, _ = read_all(path)
    by_topic: dict[str, list[Any]] = {}
    for _, c, _, p in messages:
        by_topic.setdefault(c.topic, []).append(p)
    state = by_topic["/naxle/state"]
    assert len(state) == 21
    assert [s.t for s in state] == list(traj.t)
    assert [list(s.q) for s in state] == traj.q.tolist()
    assert [list(s.v) for s in state] == traj.v.tolist()
    assert [list(s.tau) for s in state] == traj.tau.tolist()
    body = by_topic["/naxle/body"]
    for k, name in enumerate(["x", "y", "z", "roll", "pitch", "yaw"]):
        assert [getattr(b, name) for b in body] == traj.q[:, k].tolist(), name
    wheels = by_topic["/naxle/wheels"]
    for name, values in traj.wheels.items():
        got = [[getattr(w, name) for w in msg.wheels] for msg in wheels]
        assert got == values.tolist(), name
    spin = traj.q_names.index("theta_w_0")
    assert [[w.theta_w for w in msg.wheels] for msg in wheels] == (
        traj.q[:, spin:spin + N_WHEELS].tolist())
    energy = by_topic["/naxle/energy"]
    for name, values in traj.energy.items():
        if name in {"kinetic", "potential", "input_work", "dissipated"}:
            assert [getattr(e, name) for e in energy] == values.tolist(), name
    tf = by_topic["/tf"]
    assert [t.transforms[0].translation.x for t in tf] == traj.q[:, 0].tolist()


def test_a_failed_run_round_trips_with_its_error(tmp_path: Path) -> None:
    naxle = pytest.importorskip("naxle")
    robot = naxle.Robot()
    with pytest.raises(naxle.TooManySteps) as info:
        naxle.simulate(robot, "ice", "paper", 1.0, dt_out=0.01, max_steps=20)
    traj = info.value.trajectory
    traj.to_mcap(str(tmp_path / "failed.mcap"))
    rec = naxle.read_mcap(str(tmp_path / "failed.mcap"))
    assert rec.error is not None and "steps" in rec.error
    assert (rec.q == traj.q).all()


def test_read_mcap_errors_name_the_path(tmp_path: Path) -> None:
    naxle = pytest.importorskip("naxle")
    missing = tmp_path / "missing.mcap"
    with pytest.raises(naxle.RecordingError, match="missing.mcap") as info:
        naxle.read_mcap(missing)
    assert isinstance(info.value, OSError) and isinstance(info.value, naxle.NaxleError)
    garbage = tmp_path / "garbage.mcap"
    garbage.write_bytes(b"not an mcap file at all")
    with pytest.raises(naxle.RecordingError, match="garbage.mcap"):
        naxle.read_mcap(garbage)
    robot, surface, torque, _ = naxle.scenario("paper-case1")
    traj = naxle.simulate(robot, surface, torque, 0.01, dt_out=0.01)
    with pytest.raises(naxle.RecordingError, match="no_such_dir"):
        traj.to_mcap(tmp_path / "no_such_dir" / "x.mcap")
