"""Robot, Surface and TorqueSchedule: construction, round trips, pickling, equality."""

import json
import pickle

import numpy as np
import pytest

import naxle


def test_robot_sizes_and_names() -> None:
    robot = naxle.Robot()
    assert (robot.n_axles, robot.n_wheels, robot.nq, robot.nv) == (2, 4, 26, 18)
    assert len(robot.q_names) == robot.nq and len(robot.v_names) == robot.nv
    assert robot.q_names[:6] == ["x", "y", "z", "roll", "pitch", "yaw"]
    six = naxle.Robot("six_wheel")
    assert (six.n_axles, six.n_wheels, six.nq, six.nv) == (3, 6, 36, 24)
    rigid = naxle.Robot("paper_rigid")
    assert rigid.nv == 3 + 4 * 2
    assert naxle.Robot.presets() == ["paper", "paper_rigid", "six_wheel", "paper_stiff"]


def test_to_dict_round_trip() -> None:
    for name in naxle.Robot.presets():
        robot = naxle.Robot(name)
        d = robot.to_dict()
        assert isinstance(d, dict)
        assert naxle.Robot(d) == robot
        assert naxle.Robot(json.loads(json.dumps(d))) == robot
    assert naxle.Robot() == naxle.Robot("paper")
    assert naxle.Robot() != naxle.Robot("six_wheel")


def test_from_files(tmp_path) -> None:
    robot = naxle.Robot("six_wheel")
    path = tmp_path / "robot.json"
    path.write_text(json.dumps(robot.to_dict()))
    assert naxle.Robot.from_json(path) == robot
    assert naxle.Robot.from_json(str(path)) == robot
    toml = tmp_path / "robot.toml"
    d = naxle.Robot().to_dict()
    lines = []
    for key in ("axles", "half_width", "wheel_radius", "mount_z", "gravity"):
        lines.append(f"{key} = {json.dumps(d[key])}")
    lines.append(f'suspension = "{d["suspension"]}"')
    for table in ("body", "wheel", "motor", "particle", "upper", "lower"):
        lines.append(f"[{table}]")
        lines += [f"{k} = {json.dumps(v)}" for k, v in d[table].items()]
    toml.write_text("\n".join(lines) + "\n")
    assert naxle.Robot.from_toml(toml) == naxle.Robot()


def test_pickle_and_equality() -> None:
    for obj in (
        naxle.Robot(),
        naxle.Robot("six_wheel"),
        naxle.Surface("ice"),
        naxle.Surface({"preset": "ice", "rolling_resistance": 0.02}),
        naxle.TorqueSchedule([(0.0, [1, 2, 3, 4]), (0.5, np.zeros(4))]),
    ):
        copy = pickle.loads(pickle.dumps(obj))
        assert copy == obj and copy is not obj and type(copy) is type(obj)
    assert naxle.Surface("ice") != naxle.Surface("loose_gravel")
    assert naxle.Surface("ice") != "ice"
    assert naxle.Robot() != naxle.Surface("ice")


def test_surface() -> None:
    s = naxle.Surface("loose_gravel")
    assert s.config == "loose_gravel"
    assert s.rolling_resistance == pytest.approx(0.06)
    assert naxle.Surface(s.config) == s
    table = naxle.Surface({"model": "linear", "Cx": 100.0, "Cy": 80.0})
    assert naxle.Surface(table.config) == table
    assert "dry_asphalt" in naxle.Surface.presets()


def test_torque_schedule() -> None:
    s = naxle.TorqueSchedule.paper(4)
    assert len(s) == 3 and s.n_wheels == 4
    np.testing.assert_array_equal(s.at(0.5), [1, 1, 1, 1])
    np.testing.assert_array_equal(s.at(1.5), [0, 2, 0, 2])
    np.testing.assert_array_equal(s.at(3.0), [0, 0, 0, 0])
    t0, tau0 = s.segments[0]
    assert t0 == 0.0 and tau0.dtype == np.float64
    assert naxle.TorqueSchedule(s.segments) == s
    with pytest.raises(naxle.ConfigError, match="increase strictly"):
        naxle.TorqueSchedule([(1.0, [1.0]), (0.5, [1.0])])
    with pytest.raises(ValueError):
        naxle.TorqueSchedule([(0.0, [1.0, 1.0]), (0.5, [1.0])])


def test_scenario_tuple() -> None:
    robot, surface, torque, t_end = naxle.scenario("paper-case2")
    assert robot == naxle.Robot() and surface == naxle.Surface("ice")
    assert torque == naxle.TorqueSchedule.paper(4) and t_end == 4.0
    assert naxle.scenario("paper-case4")[0].nv == 11
    assert naxle.scenarios() == ["paper-case1", "paper-case2", "paper-case3", "paper-case4",
                                 "ridge", "grade", "washboard", "uneven-turn",
                                 "square-gravel", "square-ice", "split-mu",
                                 "gravel-ice-turn"]


def test_equilibrium_is_static(robot, gravel) -> None:
    q = robot.equilibrium(x=0.3, y=-0.2, yaw=1.0)
    assert q.shape == (robot.nq,)
    vdot = robot.forward_dynamics(q, np.zeros(robot.nv), np.zeros(robot.n_wheels), gravel)
    np.testing.assert_allclose(vdot, 0.0, atol=1e-9)
    # Integer and list inputs go through numpy.asarray.
    robot.velocity(list(q), np.zeros(robot.nv, dtype=int))
