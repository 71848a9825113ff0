"""``naxle.load_scenario``: scenario files (the format of ``naxle run``) in Python, with their
sensors, initial state and solver settings; errors name the file."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import naxle

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def test_a_file_runs_as_its_preset_does() -> None:
    sc = naxle.load_scenario(EXAMPLES / "paper_case1.toml")
    assert sc.name == "paper_case1" and sc.t_end == 4.0 and sc.sensors == []
    assert sc.options["sensors"] is None and sc.options["q0"] is None
    a = sc.run(t_end=0.3)
    b = naxle.scenario("paper-case1").run(t_end=0.3)
    assert np.array_equal(a.q, b.q) and np.array_equal(a.v, b.v)


def test_a_files_sensors_come_with_it() -> None:
    sc = naxle.load_scenario(str(EXAMPLES / "square_gravel_sensors.toml"))
    names = [s["name"] for s in sc.sensors]
    assert names == ["imu", "enc", "odo", "gps"], names
    assert sc.options["sensors"] == sc.sensors
    tr = sc.run(t_end=0.5)
    assert sorted(tr.sensors) == sorted(names)
    assert len(tr.sensors["imu"]["t"]) > 10
    # The same as passing the sensors by hand, with the same (default) seed.
    again = naxle.simulate(sc.robot, sc.surface, sc.torque, 0.5, **sc.options)
    assert np.array_equal(tr.sensors["imu"]["accel"], again.sensors["imu"]["accel"])


def test_a_files_initial_state_comes_with_it(tmp_path: Path) -> None:
    text = (EXAMPLES / "paper_case1.toml").read_text().replace("t_end = 4.0", "t_end = 0.2")
    path = tmp_path / "start.toml"
    path.write_text(text + "\n[initial]\nx = 1.0\ny = -2.0\n")
    sc = naxle.load_scenario(path)
    q0 = sc.options["q0"]
    assert q0 is not None and q0[0] == 1.0 and q0[1] == -2.0
    tr = sc.run()
    assert tr.q[0, 0] == 1.0 and tr.q[0, 1] == -2.0 and tr.t[-1] == 0.2


def test_bad_files_are_errors_naming_the_file(tmp_path: Path) -> None:
    with pytest.raises(OSError):
        naxle.load_scenario(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text('robot = "paper"\nsurface = "loose_gravel"\ntorque = "paper"\nt_end = -1.0\n')
    with pytest.raises(naxle.ConfigError, match="t_end"):
        naxle.load_scenario(bad)
    broken = tmp_path / "broken.json"
    broken.write_text("{not json")
    with pytest.raises(naxle.ConfigError, match="broken.json"):
        naxle.load_scenario(broken)
