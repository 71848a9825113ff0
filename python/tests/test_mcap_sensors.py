"""The sensor topics of a recording (`/naxle/sensors/<name>`), decoded by the PyPI `mcap` package
with `mcap-protobuf-support`: the measurements of `naxle.simulate(..., sensors=...)`, bit for bit,
one message per measurement at its time; an odometry's poses as `foxglove.PoseInFrame`."""

from __future__ import annotations

import json
import math
import subprocess
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import naxle

mcap_reader = pytest.importorskip("mcap.reader", reason="the `mcap` package is not installed")
DecoderFactory = pytest.importorskip(
    "mcap_protobuf.decoder", reason="`mcap-protobuf-support` is not installed").DecoderFactory

from test_mcap_file import naxle_binary  # noqa: E402

T_END = 0.2
DT_OUT = 0.01
SEED = 3
SENSORS: list[dict[str, Any]] = [
    {"kind": "imu", "name": "imu", "rate": 100.0, "accel_noise_density": 0.004,
     "gyro_noise_density": 0.0007},
    {"kind": "encoders", "name": "enc", "rate": 50.0, "ticks_per_rev": 4096},
    {"kind": "odometry", "name": "odo", "encoders": "enc"},
    {"kind": "gnss", "name": "gps", "rate": 20.0, "noise_horizontal": 0.02,
     "outages": [[0.05, 0.1]]},
    {"kind": "motor_torque", "name": "tau", "rate": 25.0, "noise": 0.1},
]
KINDS = {"imu": "Imu", "encoders": "Encoders", "odometry": "Odometry", "gnss": "Gnss",
         "motor_torque": "MotorTorque"}


def decode(path: Path) -> tuple[dict[str, list[tuple[Any, Any, Any]]], dict[str, str]]:
    """Per topic the `(schema, message, proto)` of its messages, and the `naxle` metadata."""
    out: dict[str, list[tuple[Any, Any, Any]]] = defaultdict(list)
    with open(path, "rb") as f:
        reader = mcap_reader.make_reader(f, validate_crcs=True,
                                          decoder_factories=[DecoderFactory()])
        for schema, channel, message, proto in reader.iter_decoded_messages():
            out[channel.topic].append((schema, message, proto))
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}["naxle"]
    return out, metadata


def as_array(field: Any) -> np.ndarray:
    return np.atleast_1d(np.asarray(list(field) if hasattr(field, "__len__") else field,
                                    dtype=float))


def same(a: np.ndarray, b: np.ndarray) -> bool:
    """Equal bit for bit (NaN included)."""
    a, b = np.ascontiguousarray(a, dtype=float), np.ascontiguousarray(b, dtype=float)
    return a.shape == b.shape and bool((a.view(np.uint64) == b.view(np.uint64)).all())


def check_topics(path: Path, sensors: dict[str, dict[str, Any]]) -> None:
    topics, metadata = decode(path)
    assert [s["name"] for s in json.loads(metadata["sensors"])] == list(sensors)
    for config in SENSORS:
        name = config["name"]
        log = sensors[name]
        messages = topics[f"/naxle/sensors/{name}"]
        assert len(messages) == len(log["t"]), name
        for k, (schema, message, proto) in enumerate(messages):
            assert schema.name == f"naxle.{KINDS[config['kind']]}Measurement"
            assert message.log_time == message.publish_time == round(log["t"][k] * 1e9)
            assert proto.timestamp.seconds * 10**9 + proto.timestamp.nanos == message.log_time
            assert proto.t == log["t"][k]
        for channel in (c for c in log if c not in ("t", "truth")):
            got = np.array([as_array(getattr(p, channel)) for _, _, p in messages])
            truth = np.array([as_array(getattr(p.truth, channel)) for _, _, p in messages])
            assert same(got, log[channel]), (name, channel)
            assert same(truth, log["truth"][channel]), (name, channel)
    # The GNSS outage: valid 0 and NaN positions.
    gps = [p for _, _, p in topics["/naxle/sensors/gps"]]
    assert [p.valid for p in gps] == [1.0, 0.0, 1.0, 1.0, 1.0]
    assert all(math.isnan(x) for x in gps[1].position)
    # The odometry beside the true pose, for Foxglove's 3D panel.
    odo = sensors["odo"]
    for suffix, pose in (("pose", odo["pose"]), ("truth_pose", odo["truth"]["pose"])):
        messages = topics[f"/naxle/sensors/odo/{suffix}"]
        assert len(messages) == len(odo["t"])
        for k, (schema, message, proto) in enumerate(messages):
            assert schema.name == "foxglove.PoseInFrame"
            assert proto.frame_id == "world"
            p, q = proto.pose.position, proto.pose.orientation
            assert (p.x, p.y, p.z) == (pose[k, 0], pose[k, 1], 0.0)
            assert math.isclose(math.cos(pose[k, 2]), q.w**2 - q.z**2, abs_tol=1e-12)
            assert math.isclose(math.sin(pose[k, 2]), 2 * q.z * q.w, abs_tol=1e-12)


def test_to_mcap_writes_one_topic_per_sensor(tmp_path: Path) -> None:
    traj = naxle.scenario("paper-case1").run(t_end=T_END, dt_out=DT_OUT, sensors=SENSORS,
                                             seed=SEED)
    path = tmp_path / "sensors.mcap"
    traj.to_mcap(path)
    check_topics(path, traj.sensors)
    # `read_mcap` gives them back in the shape of `Trajectory.sensors`.
    rec = naxle.read_mcap(path)
    assert list(rec.sensors) == list(traj.sensors)
    for name, log in traj.sensors.items():
        back = rec.sensors[name]
        assert same(back["t"], log["t"])
        for channel in log["truth"]:
            assert same(back[channel], log[channel]), (name, channel)
            assert same(back["truth"][channel], log["truth"][channel]), (name, channel)
    assert rec.metadata["sensors"][0] == {"name": "imu", "kind": "imu", "rate": 100.0,
                                          "topic": "/naxle/sensors/imu"}
    # docs/recording.md names every message and the pose topics.
    text = (Path(__file__).resolve().parents[2] / "docs/recording.md").read_text()
    for kind in KINDS.values():
        assert f"`naxle.{kind}Measurement`" in text
    assert "`/naxle/sensors/<name>/pose`" in text and "`/truth_pose`" in text
    # Without sensors: no sensor topic, an empty dict.
    plain = tmp_path / "plain.mcap"
    naxle.scenario("paper-case1").run(t_end=0.02, dt_out=DT_OUT).to_mcap(plain)
    assert naxle.read_mcap(plain).sensors == {}


def toml_value(v: Any) -> str:
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    return repr(v)


def test_naxle_run_records_the_sensor_tables(tmp_path: Path) -> None:
    scenario = (Path(__file__).resolve().parents[2] / "examples/paper_case1.toml").read_text()
    for config in SENSORS:
        scenario += "\n[[sensor]]\n" + "".join(
            f"{k} = {toml_value(v)}\n" for k, v in config.items())
    (tmp_path / "sensors.toml").write_text(scenario)
    out = tmp_path / "cli.mcap"
    done = subprocess.run(
        [str(naxle_binary()), "run", str(tmp_path / "sensors.toml"), "-o", str(out),
         "--t-end", str(T_END), "--dt-out", str(DT_OUT), "--seed", str(SEED), "--quiet"],
        capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    # The file's scenario is paper case 1: the same measurements as the preset's run.
    traj = naxle.scenario("paper-case1").run(t_end=T_END, dt_out=DT_OUT, sensors=SENSORS,
                                             seed=SEED)
    check_topics(out, traj.sensors)


def test_a_live_view_with_sensors_measures_the_same() -> None:
    """`simulate(..., live=PORT, sensors=...)` serves the sensor topics too (its own copy of the
    suite): the run's measurements are those without the live view."""
    from test_mcap_file import free_port

    robot, surface, torque, _ = naxle.scenario("paper-case1")
    kwargs: dict[str, Any] = {"dt_out": DT_OUT, "sensors": SENSORS, "seed": SEED}
    plain = naxle.simulate(robot, surface, torque, 0.05, **kwargs)
    live = naxle.simulate(robot, surface, torque, 0.05, live=free_port(), **kwargs)
    for name, log in plain.sensors.items():
        for channel in log["truth"]:
            assert same(live.sensors[name][channel], log[channel]), (name, channel)
