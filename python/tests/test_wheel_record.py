"""The per-wheel record is defined once (``wheel_quantities()``): every per-wheel dict has its
keys in its order, and the values agree with the state they come from."""

from pathlib import Path

import numpy as np

import naxle


def test_every_per_wheel_dict_has_the_listed_quantities_in_order(tmp_path: Path) -> None:
    quantities = naxle.wheel_quantities()
    names = list(quantities)
    assert names[:2] == ["normal_load", "slip_ratio"]
    assert {"longitudinal_slip", "lateral_slip", "rho_dot", "eta_dot", "terrain_height"} <= set(names)
    assert quantities["normal_load"]["unit"] == "N"
    assert quantities["slip_ratio"]["unit"] == ""
    assert all(q["doc"] for q in quantities.values())

    robot = naxle.Robot()
    traj = naxle.simulate(robot, "loose_gravel", "paper", 0.05, dt_out=0.01)
    assert list(traj.wheels) == names
    q, v = traj.q[-1], traj.v[-1]
    state = robot.wheel_state(q, v, "loose_gravel")
    assert list(state) == names
    for name in names:
        assert traj.wheels[name].shape == (len(traj), robot.n_wheels)
        assert state[name].shape == (robot.n_wheels,)
        np.testing.assert_array_equal(state[name], traj.wheels[name][-1], err_msg=name)

    path = tmp_path / "run.mcap"
    traj.to_mcap(path)
    rec = naxle.read_mcap(path)
    assert list(rec.wheels) == names
    for name in names:
        np.testing.assert_array_equal(rec.wheels[name], traj.wheels[name], err_msg=name)


def test_the_accumulated_slips_are_those_of_the_state() -> None:
    robot = naxle.Robot()
    traj = naxle.simulate(robot, "ice", "paper", 0.05, dt_out=0.01)
    col = {n: i for i, n in enumerate(traj.q_names)}
    w = robot.n_wheels
    theta = traj.q[:, [col[f"theta_w_{j}"] for j in range(w)]]
    rho = traj.q[:, [col[f"rho_{j}"] for j in range(w)]]
    eta = traj.q[:, [col[f"eta_{j}"] for j in range(w)]]
    r = robot.to_dict()["wheel_radius"]
    np.testing.assert_allclose(traj.wheels["longitudinal_slip"], r * theta - rho, atol=1e-15)
    np.testing.assert_array_equal(traj.wheels["lateral_slip"], eta)
    assert np.abs(traj.wheels["longitudinal_slip"][-1]).max() > 0
