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
VIEW_PERIOD = 0.04  # the viewer topics' default rate, 25 Hz
N_VIEWED = 8  # 0, 0.04, ..., 0.28
# The viewer topics, one message per viewed sample: schema.
TOPICS = {
    "/naxle/body": "naxle.Body",
    "/naxle/wheels": "naxle.Wheels",
    "/naxle/energy": "naxle.Energy",
    "/tf": "foxglove.FrameTransforms",
}
# Once per run: the scene (body and wheels, frame-locked) and the terrain mesh; the exact
# record, one block of up to 1000 samples.
RUN_TOPICS = {"/scene": ("foxglove.SceneUpdate", 1), "/terrain": ("foxglove.SceneUpdate", 1),
              "/naxle/trajectory": ("naxle.TrajectoryBlock", 1)}
# The path trail, one segment per viewer update and one to the last sample.
VIEWER_TOPICS = {"/naxle/trail": ("foxglove.SceneUpdate", N_VIEWED)}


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


def decode_block(block: Any) -> Any:
    """The values of a `naxle.TrajectoryBlock` (columns × samples), with NumPy alone: the byte
    planes recombined, un-zigzagged, three cumulative sums (docs/recording.md)."""
    import numpy as np

    n, c = block.samples, block.columns
    assert block.order == 3
    planes = np.frombuffer(block.data, np.uint8).reshape(c, 8, n).astype(np.uint64)
    z = np.zeros((c, n), np.uint64)
    for b in range(8):
        z |= planes[:, b, :] << np.uint64(8 * b)
    r = (z >> np.uint64(1)) ^ (np.uint64(0) - (z & np.uint64(1)))
    for _ in range(3):
        r = np.cumsum(r, axis=1, dtype=np.uint64)
    return r.view(np.float64)


def exact_record(messages: list[Any]) -> Any:
    """Every block of `/naxle/trajectory` decoded, joined: (columns, samples)."""
    import numpy as np

    return np.concatenate([decode_block(p) for _, c, _, p in messages
                           if c.topic == "/naxle/trajectory"], axis=1)


def stamp_ns(stamp: Any) -> int:
    # Foxglove's Timestamp is google.protobuf.Timestamp on the wire.
    return stamp.seconds * 1_000_000_000 + stamp.nanos


def test_every_topic_is_present_with_one_message_per_grid_point(recording: Path) -> None:
    summary, messages, _, _ = read_all(recording)
    topics = {c.topic: c for c in summary.channels.values()}
    every = {**{t: (s, N_VIEWED) for t, s in TOPICS.items()}, **RUN_TOPICS, **VIEWER_TOPICS}
    # `/naxle/forces` is declared; it has messages only with `--forces`.
    assert set(topics) == set(every) | {"/naxle/forces"}
    for topic, (schema_name, _) in every.items():
        channel = topics[topic]
        assert channel.message_encoding == "protobuf"
        schema = summary.schemas[channel.schema_id]
        assert (schema.name, schema.encoding) == (schema_name, "protobuf")
    counts = Counter(channel.topic for _, channel, _, _ in messages)
    for topic, (_, n) in every.items():
        assert counts[topic] == n, topic
    assert exact_record(messages).shape == (1 + 26 + 18 + N_WHEELS + 2, N_SAMPLES)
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
    body = [(m, p) for _, c, m, p in messages if c.topic == "/naxle/body"]
    assert len(body) == N_VIEWED
    for k, (m, proto) in enumerate(body):
        assert m.log_time == m.publish_time
        assert m.log_time == round(k * VIEW_PERIOD * 1e9)
        assert stamp_ns(proto.timestamp) == m.log_time
        assert math.isclose(proto.t, k * VIEW_PERIOD, rel_tol=0, abs_tol=1e-12)
    # The exact record: its samples on the output grid, the block stamped with its first.
    t = exact_record(messages)[0]
    assert [round(x / DT_OUT) for x in t] == list(range(N_SAMPLES))
    block = [(m, p) for _, c, m, p in messages if c.topic == "/naxle/trajectory"][0]
    assert block[0].log_time == 0 and stamp_ns(block[1].timestamp) == 0
    for _, c, m, proto in messages:
        if c.topic == "/tf":
            stamps = [t.timestamp for t in proto.transforms]
        elif c.topic != "/naxle/trajectory" and (c.topic in RUN_TOPICS or c.topic in VIEWER_TOPICS):
            stamps = [e.timestamp for e in proto.entities]
        else:
            stamps = [proto.timestamp]
        for s in stamps:
            assert stamp_ns(s) == m.log_time, c.topic


def test_every_message_decodes_with_the_fields_of_its_schema(recording: Path) -> None:
    _, messages, _, _ = read_all(recording)
    block = [p for _, c, _, p in messages if c.topic == "/naxle/trajectory"][0]
    assert (block.samples, block.columns, block.order) == (N_SAMPLES, 1 + 26 + 18 + N_WHEELS + 2, 3)
    assert len(block.data) == 8 * block.samples * block.columns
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
    exact = exact_record(messages)
    rec = naxle.read_mcap(str(recording))
    nq, nv = len(rec.q_names), len(rec.v_names)
    assert (exact[0] == rec.t).all()
    assert (exact[1:1 + nq].T == rec.q).all()
    assert (exact[1 + nq:1 + nq + nv].T == rec.v).all()
    assert rec.warnings == []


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
    # The exact record: every sample, bit for bit.
    exact = exact_record(messages)
    nq, nv = traj.q.shape[1], traj.v.shape[1]
    assert exact.shape == (1 + nq + nv + N_WHEELS + 2, 21)
    assert (exact[0] == traj.t).all()
    assert (exact[1:1 + nq].T == traj.q).all()
    assert (exact[1 + nq:1 + nq + nv].T == traj.v).all()
    assert (exact[1 + nq + nv:1 + nq + nv + N_WHEELS].T == traj.tau).all()
    assert (exact[-2] == traj.energy["input_work"]).all()
    assert (exact[-1] == traj.energy["dissipated"]).all()
    # The viewer topics: the samples at 0, 0.04, …, 0.2 (every 4th), each the trajectory's.
    viewed = slice(0, 21, 4)
    body = by_topic["/naxle/body"]
    assert len(body) == 6
    for k, name in enumerate(["x", "y", "z", "roll", "pitch", "yaw"]):
        assert [getattr(b, name) for b in body] == traj.q[viewed, k].tolist(), name
    wheels = by_topic["/naxle/wheels"]
    for name, values in traj.wheels.items():
        got = [[getattr(w, name) for w in msg.wheels] for msg in wheels]
        assert got == values[viewed].tolist(), name
    spin = traj.q_names.index("theta_w_0")
    assert [[w.theta_w for w in msg.wheels] for msg in wheels] == (
        traj.q[viewed, spin:spin + N_WHEELS].tolist())
    energy = by_topic["/naxle/energy"]
    for name, values in traj.energy.items():
        if name in {"kinetic", "potential", "input_work", "dissipated"}:
            assert [getattr(e, name) for e in energy] == values[viewed].tolist(), name
    tf = by_topic["/tf"]
    assert [t.transforms[0].translation.x for t in tf] == traj.q[viewed, 0].tolist()
    # read_mcap recomputes what the exact record does not hold, as the run computed it.
    for name, values in traj.energy.items():
        assert (rec.energy[name] == values).all(), name
    for name, values in traj.wheels.items():
        assert (rec.wheels[name] == values).all(), name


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


def test_to_mcap_options_forces_time_base_and_bad_values(tmp_path: Path) -> None:
    import time

    naxle = pytest.importorskip("naxle")
    robot, surface, torque, _ = naxle.scenario("paper-case1")
    traj = naxle.simulate(robot, surface, torque, 0.1, dt_out=0.01)
    path = tmp_path / "forces.mcap"
    before = time.time_ns()
    traj.to_mcap(path, forces=True, time_base="wall")
    _, messages, metadata, _ = read_all(path)
    forces = [(m, p) for _, c, m, p in messages if c.topic == "/naxle/forces"]
    assert len(forces) == 3, "every 40 ms of simulated time"
    arrows = forces[-1][1].entities[0].arrows  # (at rest at t = 0: no force, no arrow)
    assert len(arrows) == N_WHEELS and all(a.shaft_length > 0 for a in arrows)
    state = [m for _, c, m, _ in messages if c.topic == "/naxle/body"]
    assert state[0].log_time >= before
    assert state[-1].log_time - state[0].log_time == 80_000_000
    meta = {m.name: m.metadata for m in metadata}["naxle"]
    assert meta["time_base"] == "wall" and int(meta["time_offset_ns"]) == state[0].log_time
    rec = naxle.read_mcap(path)
    assert (rec.t == traj.t).all() and (rec.q == traj.q).all()
    with pytest.raises(ValueError, match="time_base"):
        traj.to_mcap(tmp_path / "x.mcap", time_base="gps")
    with pytest.raises(ValueError, match="realtime"):
        traj.to_mcap(tmp_path / "x.mcap", realtime=0.0)
    with pytest.raises(ValueError, match="view_rate"):
        traj.to_mcap(tmp_path / "x.mcap", view_rate=0.0)
    assert not (tmp_path / "x.mcap").exists()
    # The viewer topics at every sample on request; the exact record is the same.
    traj.to_mcap(tmp_path / "all.mcap", view_rate=float("inf"))
    _, every, _, _ = read_all(tmp_path / "all.mcap")
    assert sum(c.topic == "/naxle/wheels" for _, c, _, _ in every) == len(traj) == 11
    assert (exact_record(every) == exact_record(messages)).all()


def free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def handshake_while(port: int, replies: list[bytes]) -> Any:
    """A thread that connects to the live view on `port` as Foxglove does (a WebSocket upgrade
    asking for `foxglove.sdk.v1`) and keeps the server's answer."""
    import socket
    import threading
    import time

    def client() -> None:
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline:
            try:
                conn = socket.create_connection(("127.0.0.1", port), timeout=2)
            except OSError:
                time.sleep(0.02)
                continue
            with conn:
                conn.sendall(
                    b"GET / HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\n"
                    b"Connection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
                    b"Sec-WebSocket-Version: 13\r\nSec-WebSocket-Protocol: foxglove.sdk.v1\r\n\r\n")
                replies.append(conn.recv(4096))
            return

    thread = threading.Thread(target=client)
    thread.start()
    return thread


def test_to_mcap_serves_a_live_view_while_it_writes(tmp_path: Path) -> None:
    """A Foxglove client's WebSocket handshake succeeds while `to_mcap(live=...)` replays the
    run at real time; the file still gets every sample."""
    naxle = pytest.importorskip("naxle")
    robot, surface, torque, _ = naxle.scenario("paper-case1")
    traj = naxle.simulate(robot, surface, torque, 0.6, dt_out=0.01)
    port = free_port()
    replies: list[bytes] = []
    thread = handshake_while(port, replies)
    path = tmp_path / "live.mcap"
    traj.to_mcap(path, live=port, realtime=1.0)
    thread.join()
    assert replies and replies[0].startswith(b"HTTP/1.1 101"), replies
    assert b"foxglove.sdk.v1" in replies[0]
    assert len(naxle.read_mcap(path)) == len(traj) == 61


def test_simulate_serves_a_live_view_while_a_python_controller_drives(tmp_path: Path) -> None:
    """`simulate(..., live=PORT, realtime=...)`: served while it runs, paced, and the trajectory
    is the one without the live view."""
    import time

    import numpy as np

    naxle = pytest.importorskip("naxle")
    robot = naxle.Robot()

    def controller(t: float, q: Any, v: Any) -> Any:
        return np.full(N_WHEELS, 0.5)

    kwargs: dict[str, Any] = {"control_period": 0.01, "dt_out": 0.01}
    plain = naxle.simulate(robot, "loose_gravel", controller, 0.5, **kwargs)
    port = free_port()
    replies: list[bytes] = []
    thread = handshake_while(port, replies)
    start = time.monotonic()
    live = naxle.simulate(robot, "loose_gravel", controller, 0.5, live=port, realtime=1.0,
                          **kwargs)
    wall = time.monotonic() - start
    thread.join()
    assert replies and replies[0].startswith(b"HTTP/1.1 101"), replies
    assert wall >= 0.45, f"paced at real time: {wall:.3f} s for 0.5 s"
    assert (live.q == plain.q).all() and (live.tau == plain.tau).all()
    with pytest.raises(ValueError, match="realtime"):
        naxle.simulate(robot, "ice", "paper", 0.01, realtime=2.0)
    with pytest.raises(ValueError, match="realtime"):
        naxle.simulate(robot, "ice", "paper", 0.01, live=free_port(), realtime=-1.0)


def test_the_foxglove_layout_plots_fields_the_recording_has(recording: Path) -> None:
    """Every plot path of docs/foxglove/naxle-layout.json names a topic of the recording and a
    field its messages have; the 3D panel shows topics the recording has."""
    import re

    layout = json.loads((REPO / "docs/foxglove/naxle-layout.json").read_text())
    _, messages, _, _ = read_all(recording)
    last: dict[str, Any] = {}
    for _, c, _, p in messages:
        last[c.topic] = p
    paths = [p["value"] for key, cfg in layout["configById"].items() if key.startswith("Plot!")
             for p in cfg["paths"]]
    assert len(paths) >= 10
    for path in paths:
        topic, _, fields = path.partition(".")
        value = last[topic]
        for part in fields.split("."):
            m = re.fullmatch(r"(\w+)(?:\[(\d+)\])?", part)
            assert m, path
            value = getattr(value, m.group(1))
            if m.group(2) is not None:
                value = value[int(m.group(2))]
        assert isinstance(value, float), path
    three_d = layout["configById"]["3D!naxle"]
    assert set(three_d["topics"]) <= set(last) | {"/naxle/forces"}
    assert three_d["followTf"] == "base_link"
    # Every panel of the mosaic is configured.
    def panels(node: Any) -> list[str]:
        return [node] if isinstance(node, str) else panels(node["first"]) + panels(node["second"])
    assert sorted(panels(layout["layout"])) == sorted(layout["configById"])


def test_docs_recording_names_every_field_of_every_naxle_message(recording: Path) -> None:
    text = (REPO / "docs/recording.md").read_text()
    _, messages, _, _ = read_all(recording)
    seen: dict[str, Any] = {}
    for schema, c, _, p in messages:
        if schema.name.startswith("naxle."):
            seen[schema.name] = p
    assert set(seen) == {"naxle.TrajectoryBlock", "naxle.Body", "naxle.Wheels", "naxle.Energy"}
    names = set()
    for proto in seen.values():
        names |= {f.name for f in proto.DESCRIPTOR.fields}
    names |= {f.name for f in seen["naxle.Wheels"].wheels[0].DESCRIPTOR.fields}
    missing = sorted(n for n in names if f"`{n}`" not in text)
    assert not missing, f"docs/recording.md does not name {missing}"
    for topic in {c.topic for _, c, _, _ in messages} | {"/naxle/forces"}:
        assert f"`{topic}`" in text, topic


def test_runs_of_simulate_many_record_in_parallel_to_files_of_their_own(tmp_path: Path) -> None:
    """Each recording has its own writer thread (and Foxglove context): files written from
    threads at once are each the trajectory they were given."""
    from concurrent.futures import ThreadPoolExecutor

    naxle = pytest.importorskip("naxle")
    robot, _, torque, _ = naxle.scenario("paper-case1")
    surfaces = ["loose_gravel", "ice", "dry_asphalt", "snow"]
    trajs = naxle.simulate_many(
        [{"robot": robot, "surface": s, "torque": torque, "t_end": 0.2, "dt_out": 0.005}
         for s in surfaces])
    paths = [tmp_path / f"{s}.mcap" for s in surfaces]
    with ThreadPoolExecutor(4) as pool:
        list(pool.map(lambda job: job[0].to_mcap(job[1]), zip(trajs, paths)))
    for traj, path in zip(trajs, paths):
        rec = naxle.read_mcap(path)
        assert (rec.q == traj.q).all() and (rec.tau == traj.tau).all(), path.name
        assert rec.metadata["surface"]["preset"] == path.stem
