"""Drive controllers from Python: a ``{"controller": ...}`` dict as ``torque`` runs in Rust
(no Python callback), equals the scenario preset's run, and bad values raise ``ConfigError``
naming the field."""

import numpy as np
import pytest

import naxle

TWIST = {
    "controller": "twist",
    "kp": 0.05,
    "ki": 1.0,
    "tau_max": 1.5,
    "chi": 1.0,
    "period": 0.001,
    "schedule": [(0.0, 0.5, 0.0), (0.2, 0.0, 1.0)],
}


def test_twist_dict_runs_within_the_torque_limit() -> None:
    robot = naxle.Robot("paper")
    tr = naxle.simulate(robot, "loose_gravel", TWIST, 0.4, dt_out=0.01)
    assert np.all(np.abs(tr.tau) <= 1.5)
    assert np.abs(tr.tau).max() > 0.1
    # Driving straight, then turning left (counter-clockwise).
    assert tr.q[20, 0] > 0.02 and tr.q[-1, 5] > 0.01


def test_wheel_speed_dict_tracks_the_set_point() -> None:
    robot = naxle.Robot("paper")
    drive = {"controller": "wheel_speed", "kp": 0.05, "ki": 1.0, "tau_max": 1.5,
             "schedule": [(0.0, [12.5] * robot.n_wheels)]}
    tr = naxle.simulate(robot, "loose_gravel", drive, 1.5, dt_out=0.01)
    spin = tr.v[-1, 6 : 6 + robot.n_wheels]
    assert np.allclose(spin, 12.5, rtol=0.03), spin


def test_dict_equals_the_scenario_preset_and_simulate_many() -> None:
    sc = naxle.scenario("square-gravel")
    assert isinstance(sc.torque, dict) and sc.torque["controller"] == "twist"
    a = sc.run(t_end=0.5)
    robot, surface, torque, _ = sc
    b = naxle.simulate(robot, surface, dict(torque), 0.5, dt_out=0.01)
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.tau, b.tau)
    many = naxle.simulate_many(
        [dict(robot=robot, surface=surface, torque=torque, t_end=0.5, dt_out=0.01)] * 2
    )
    for tr in many:
        np.testing.assert_array_equal(tr.q, b.q)


@pytest.mark.parametrize(
    "change, field",
    [
        ({"kp": -1.0}, "torque.kp"),
        ({"ki": float("nan")}, "torque.ki"),
        ({"tau_max": 0.0}, "torque.tau_max"),
        ({"chi": 0.5}, "torque.chi"),
        ({"period": -0.001}, "torque.period"),
        ({"schedule": [(0.0, 0.5, 0.0), (0.0, 0.0, 1.0)]}, "torque.schedule[1].t_start"),
        ({"schedule": []}, "torque.schedule"),
        ({"kp": "fast"}, "kp"),
        ({"kd": 1.0}, "kd"),
        ({"controller": "pid"}, "pid"),
    ],
)
def test_bad_values_raise_config_error_naming_the_field(change: dict, field: str) -> None:
    robot = naxle.Robot("paper")
    with pytest.raises(naxle.ConfigError, match=field.replace("[", r"\[").replace("]", r"\]")):
        naxle.simulate(robot, "ice", {**TWIST, **change}, 0.1)
    # The same in a simulate_many job.
    with pytest.raises(naxle.ConfigError, match="kp|ki|tau_max|chi|period|schedule|kd|pid"):
        naxle.simulate_many([dict(robot=robot, surface="ice", torque={**TWIST, **change},
                                  t_end=0.1)])


def test_control_period_is_refused_with_a_drive() -> None:
    with pytest.raises(naxle.ConfigError, match="control_period"):
        naxle.simulate(naxle.Robot("paper"), "ice", TWIST, 0.1, control_period=0.01)
