"""simulate, simulate_many, controllers, scenarios, and the GIL."""

import threading
import time

import numpy as np
import pytest

import naxle

SCENARIOS = ["paper-case1", "paper-case2", "paper-case3", "paper-case4"]


@pytest.mark.parametrize("name", SCENARIOS)
def test_paper_scenarios_run(name: str) -> None:
    robot, surface, torque, t_end = naxle.scenario(name)
    assert t_end == 4.0
    traj = naxle.simulate(robot, surface, torque, t_end)
    T = len(traj.t)
    assert T == 4001 and len(traj) == T
    assert traj.error is None and traj.t_final == 4.0
    assert traj.t[0] == 0.0 and traj.t[-1] == 4.0
    assert traj.q.shape == (T, robot.nq) and traj.v.shape == (T, robot.nv)
    assert traj.tau.shape == (T, robot.n_wheels)
    assert all(np.isfinite(a).all() for a in (traj.q, traj.v, traj.tau))
    for key in (
        "normal_load", "slip_ratio", "slip_angle", "slip_velocity", "longitudinal_slip",
        "lateral_slip", "force_x", "force_y", "rolling_moment", "upper_compression",
        "lower_compression",
    ):
        assert traj.wheels[key].shape == (T, robot.n_wheels), key
    energy = traj.energy
    for key in ("kinetic", "potential", "input_work", "dissipated", "balance_residual"):
        assert energy[key].shape == (T,), key
    # MODEL.md §10: E(t) - E(0) = W_in - W_diss to the solver's tolerance.
    assert np.abs(energy["balance_residual"]).max() < 1e-3 * max(1.0, energy["input_work"].max())
    stats = traj.stats
    assert stats["accepted_steps"] > 0 and stats["rhs_evaluations"] > stats["accepted_steps"]
    assert stats["rejected_steps"] >= 0
    # The torque schedule is the paper's: 1 N·m on [0, 1).
    np.testing.assert_array_equal(traj.tau[traj.t < 1.0], 1.0)
    assert traj.robot == robot and traj.surface == surface


def test_wheel_slips_computed_from_q() -> None:
    robot, surface, torque, t_end = naxle.scenario("paper-case1")
    traj = naxle.simulate(robot, surface, torque, 1.0, dt_out=0.01)
    names = traj.q_names
    idx = lambda group: [names.index(f"{group}_{j}") for j in range(robot.n_wheels)]  # noqa: E731
    r = robot.to_dict()["wheel_radius"]
    q = traj.q
    np.testing.assert_allclose(
        traj.wheels["longitudinal_slip"], r * q[:, idx("theta_w")] - q[:, idx("rho")]
    )
    np.testing.assert_allclose(traj.wheels["lateral_slip"], q[:, idx("eta")])


def test_torque_forms_agree(robot: naxle.Robot, gravel: naxle.Surface) -> None:
    pairs = [(0.0, [1.0] * 4), (1.0, [0.0, 2.0, 0.0, 2.0]), (2.0, np.zeros(4))]
    a = naxle.simulate(robot, gravel, "paper", 2.5, dt_out=0.01)
    b = naxle.simulate(robot, gravel, naxle.TorqueSchedule(pairs), 2.5, dt_out=0.01)
    c = naxle.simulate(robot, gravel, pairs, 2.5, dt_out=0.01)
    d = naxle.simulate(robot, "loose_gravel", naxle.TorqueSchedule.paper(4), 2.5, dt_out=0.01)
    for other in (b, c, d):
        np.testing.assert_array_equal(a.q, other.q)


def test_q0_v0_and_rk4(robot: naxle.Robot, gravel: naxle.Surface) -> None:
    q0 = robot.equilibrium(x=1.0, y=2.0, yaw=0.5)
    traj = naxle.simulate(robot, gravel, "paper", 0.1, q0=q0, v0=np.zeros(robot.nv), method="rk4")
    np.testing.assert_allclose(traj.q[0], q0)
    rk45 = naxle.simulate(robot, gravel, "paper", 0.1, q0=q0)
    np.testing.assert_allclose(traj.q[-1], rk45.q[-1], atol=1e-5)


def test_simulate_many_equals_serial() -> None:
    jobs = []
    for name in SCENARIOS:
        robot, surface, torque, _ = naxle.scenario(name)
        jobs.append(dict(robot=robot, surface=surface, torque=torque, t_end=1.5, dt_out=0.005))
    jobs.append(dict(jobs[0], rtol=1e-8, atol=1e-11))
    serial = [naxle.simulate(**job) for job in jobs]
    for threads in (1, 2, None):
        parallel = naxle.simulate_many(jobs, threads=threads)
        assert len(parallel) == len(jobs)
        for s, p in zip(serial, parallel):
            assert isinstance(p, naxle.Trajectory)
            np.testing.assert_array_equal(s.t, p.t)
            np.testing.assert_array_equal(s.q, p.q)
            np.testing.assert_array_equal(s.v, p.v)
            np.testing.assert_array_equal(s.tau, p.tau)
            for key, value in s.wheels.items():
                np.testing.assert_array_equal(value, p.wheels[key])
            for key, value in s.energy.items():
                np.testing.assert_array_equal(value, p.energy[key])
            assert s.stats == p.stats


def test_simulate_many_failures(robot: naxle.Robot, gravel: naxle.Surface) -> None:
    good = dict(robot=robot, surface=gravel, torque="paper", t_end=0.2)
    bad = dict(good, max_steps=5)
    results = naxle.simulate_many([good, bad, good], threads=2, return_exceptions=True)
    assert isinstance(results[0], naxle.Trajectory) and isinstance(results[2], naxle.Trajectory)
    assert isinstance(results[1], naxle.TooManySteps)
    with pytest.raises(naxle.TooManySteps):
        naxle.simulate_many([good, bad, good], threads=2)
    assert naxle.simulate_many([]) == []


def wheel_speed_pi(robot: naxle.Robot, target: float, kp: float, ki: float, period: float):
    spin = [robot.v_names.index(f"theta_w_dot_{j}") for j in range(robot.n_wheels)]
    state = {"integral": np.zeros(robot.n_wheels)}

    def controller(t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        error = target - v[spin]
        state["integral"] += error * period
        return kp * error + ki * state["integral"]

    return controller, spin


def test_python_pi_controller_reaches_commanded_speed(robot: naxle.Robot, gravel: naxle.Surface) -> None:
    target = 5.0  # rad/s, 0.2 m/s of a 4 cm wheel
    period = 0.01
    controller, spin = wheel_speed_pi(robot, target, kp=0.05, ki=0.5, period=period)
    traj = naxle.simulate(robot, gravel, controller, 3.0, control_period=period, dt_out=0.01)
    speeds = traj.v[:, spin]
    late = traj.t >= 2.0
    mean_error = np.abs(speeds[late].mean(axis=1) - target).max() / target
    assert mean_error < 0.02, mean_error
    # The torques recorded are the controller's, held between ticks.
    assert np.abs(traj.tau).max() > 0.0


def test_controller_sees_state_and_time(robot: naxle.Robot, gravel: naxle.Surface) -> None:
    calls: list[float] = []

    def controller(t: float, q: np.ndarray, v: np.ndarray) -> list[float]:
        assert q.shape == (robot.nq,) and v.shape == (robot.nv,)
        calls.append(t)
        return [0.5] * robot.n_wheels

    naxle.simulate(robot, gravel, controller, 0.1, control_period=0.02)
    np.testing.assert_allclose(calls, [0.0, 0.02, 0.04, 0.06, 0.08], atol=1e-12)


def test_gil_released_during_simulate(robot: naxle.Robot, gravel: naxle.Surface) -> None:
    stamps: list[float] = []
    stop = threading.Event()

    def spin() -> None:
        n = 0
        while not stop.is_set():
            n += 1
            if n % 1000 == 0:
                stamps.append(time.perf_counter())

    thread = threading.Thread(target=spin)
    thread.start()
    try:
        time.sleep(0.05)
        start = time.perf_counter()
        naxle.simulate(robot, gravel, "paper", 4.0, rtol=1e-10, atol=1e-12)
        end = time.perf_counter()
    finally:
        stop.set()
        thread.join()
    duration = end - start
    assert duration > 0.05, "the run is too short to tell"
    middle = [s for s in stamps if start + 0.25 * duration < s < start + 0.75 * duration]
    assert len(middle) > 10, f"the other thread made no progress during a {duration:.3f} s run"


def test_solver_failure_carries_partial_trajectory(robot: naxle.Robot, gravel: naxle.Surface) -> None:
    with pytest.raises(naxle.TooManySteps) as info:
        naxle.simulate(robot, gravel, "paper", 4.0, max_steps=50)
    err = info.value
    assert isinstance(err, naxle.SolverError) and isinstance(err, RuntimeError)
    assert isinstance(err, naxle.NaxleError)
    assert "too many steps" in str(err)
    traj = err.trajectory
    assert isinstance(traj, naxle.Trajectory)
    assert traj.error is not None and 0.0 < traj.t_final < 4.0
    assert len(traj) >= 1 and traj.t[-1] <= traj.t_final
