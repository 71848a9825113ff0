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

REPO = Path(__file__).resolve().parents[2]
T_END = 0.3
DT_OUT = 0.01
N_SAMPLES = 31  # 0, 0.01, ..., 0.3
N_WHEELS = 4
TOPICS = {
    "/naxle/state": ("naxle.State", 1),
    "/naxle/body": ("naxle.Body", 1),
    "/naxle/wheels": ("naxle.Wheels", 1),
    "/naxle/energy": ("naxle.Energy", 1),
    "/tf": ("foxglove.FrameTransform", 1 + N_WHEELS),
    "/scene": ("foxglove.SceneUpdate", 1),
}
# The terrain mesh: one message per run (not per sample).
RUN_TOPICS = {"/terrain": ("foxglove.SceneUpdate", 1)}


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


def read_all(path: Path) -> tuple[Any, list[tuple[Any, Any, Any]], list[Any], list[Any]]:
    with open(path, "rb") as f:
        reader = mcap_reader.make_reader(f, validate_crcs=True)
        summary = reader.get_summary()
        messages = list(reader.iter_messages(log_time_order=False))
        metadata = list(reader.iter_metadata())
        attachments = list(reader.iter_attachments())
    return summary, messages, metadata, attachments


JSON_TYPES = {
    "object": dict, "array": list, "string": str, "boolean": bool,
    "number": (int, float), "integer": int,
}


def check_schema(value: Any, schema: dict[str, Any], where: str) -> None:
    """The subset of JSON Schema these schemas use: type, required, properties, items."""
    kind = schema.get("type")
    if kind is not None:
        kinds = kind if isinstance(kind, list) else [kind]
        ok = any(isinstance(value, JSON_TYPES[k]) and not (k in ("number", "integer")
                 and isinstance(value, bool)) for k in kinds if k in JSON_TYPES)
        assert ok, f"{where}: {value!r} is not of type {kind}"
    if isinstance(value, dict):
        for key in schema.get("required", []):
            assert key in value, f"{where}: missing required field `{key}`"
        for key, sub in schema.get("properties", {}).items():
            if key in value:
                check_schema(value[key], sub, f"{where}.{key}")
    if isinstance(value, list) and "items" in schema:
        for i, item in enumerate(value):
            check_schema(item, schema["items"], f"{where}[{i}]")


def test_every_topic_is_present_with_one_message_per_grid_point(recording: Path) -> None:
    summary, messages, _, _ = read_all(recording)
    topics = {c.topic: c for c in summary.channels.values()}
    assert set(topics) == set(TOPICS) | set(RUN_TOPICS)
    for topic, (schema_name, _) in {**TOPICS, **RUN_TOPICS}.items():
        channel = topics[topic]
        assert channel.message_encoding == "json"
        schema = summary.schemas[channel.schema_id]
        assert (schema.name, schema.encoding) == (schema_name, "jsonschema")
    counts = Counter(channel.topic for _, channel, _ in messages)
    for topic, (_, per_sample) in TOPICS.items():
        assert counts[topic] == N_SAMPLES * per_sample, topic
    for topic, (_, per_run) in RUN_TOPICS.items():
        assert counts[topic] == per_run, topic
    assert summary.statistics.message_count == len(messages)
    assert summary.statistics.chunk_count >= 1


def test_timestamps_are_simulated_time_and_monotonic(recording: Path) -> None:
    _, messages, _, _ = read_all(recording)
    # In file order, the per-sample topics are in non-decreasing log_time; the terrain mesh
    # (covering the whole path) is written at the end with the first sample's time.
    times = [m.log_time for _, c, m in messages if c.topic not in RUN_TOPICS]
    assert times == sorted(times), "messages in non-decreasing log_time"
    terrain = [m.log_time for _, c, m in messages if c.topic == "/terrain"]
    assert terrain == [0]
    state = [(m, json.loads(m.data)) for _, c, m in messages if c.topic == "/naxle/state"]
    for k, (m, data) in enumerate(state):
        assert m.log_time == m.publish_time
        assert m.log_time == round(k * DT_OUT * 1e9)
        assert data["timestamp"]["sec"] * 1_000_000_000 + data["timestamp"]["nsec"] == m.log_time
        assert math.isclose(data["t"], k * DT_OUT, rel_tol=0, abs_tol=1e-12)
    for _, c, m in messages:
        data = json.loads(m.data)
        stamps = [data["timestamp"]] if "timestamp" in data else [
            e["timestamp"] for e in data.get("entities", [])]
        for s in stamps:
            assert s["sec"] * 1_000_000_000 + s["nsec"] == m.log_time, c.topic


def test_every_message_decodes_and_matches_its_schema(recording: Path) -> None:
    _, messages, _, _ = read_all(recording)
    for schema, channel, message in messages:
        data = json.loads(message.data)
        check_schema(data, json.loads(schema.data), channel.topic)
    state = [json.loads(m.data) for _, c, m in messages if c.topic == "/naxle/state"]
    assert len(state[0]["q"]) == 6 + 5 * N_WHEELS
    assert len(state[0]["tau"]) == N_WHEELS
    frames = {json.loads(m.data)["child_frame_id"] for _, c, m in messages if c.topic == "/tf"}
    assert frames == {"base_link"} | {f"wheel_{j}" for j in range(N_WHEELS)}


def test_metadata_and_attachment(recording: Path) -> None:
    _, _, metadata, attachments = read_all(recording)
    records = {m.name: m.metadata for m in metadata}
    assert "naxle" in records and "naxle.error" not in records
    meta = records["naxle"]
    assert meta["status"] == "ok"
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
    state = [json.loads(m.data) for _, c, m in messages if c.topic == "/naxle/state"]
    rec = naxle.read_mcap(str(recording))
    assert [list(row) for row in rec.q] == [s["q"] for s in state]
    assert [list(row) for row in rec.v] == [s["v"] for s in state]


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
    # The file is a valid MCAP for the `mcap` package too.
    _, messages, _, _ = read_all(path)
    assert sum(1 for _, c, _ in messages if c.topic == "/naxle/state") == 21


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
