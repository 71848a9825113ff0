"""The stepping simulator ``naxle.Sim`` and the batch ``naxle.SimBatch``."""

from __future__ import annotations

import numpy as np
import pytest

import naxle

DT = 0.01


def torques(k: int, w: int) -> np.ndarray:
    j = np.arange(w)
    return 1.0 + 0.5 * np.sin(0.7 * k + j) + 0.3 * (j % 2)


@pytest.mark.parametrize("method", ["rk45", "rk4"])
def test_steps_equal_simulate_with_breakpoints_at_the_steps(method: str) -> None:
    robot = naxle.Robot()
    options = {"method": method} if method == "rk45" else {"method": method, "rk4_dt": 1e-4}
    sim = naxle.Sim(robot, "loose_gravel", dt=DT, **options)
    n = 25
    qs, vs = [sim.q], [sim.v]
    for k in range(n):
        q, v = sim.step(torques(k, robot.n_wheels))
        qs.append(q)
        vs.append(v)
        assert np.array_equal(q, sim.q) and np.array_equal(v, sim.v)
    assert sim.t == pytest.approx(n * DT, abs=1e-15)
    schedule = [(k * DT, torques(k, robot.n_wheels)) for k in range(n)]
    sim_options = {"method": method} if method == "rk45" else {"method": method, "dt": 1e-4}
    traj = naxle.simulate(robot, "loose_gravel", schedule, n * DT, dt_out=DT, **sim_options)
    assert len(traj) == n + 1
    np.testing.assert_allclose(traj.t, DT * np.arange(n + 1), atol=1e-12)
    np.testing.assert_allclose(np.array(qs), traj.q, rtol=0, atol=1e-10)
    np.testing.assert_allclose(np.array(vs), traj.v, rtol=0, atol=1e-10)
    energy = sim.energy
    assert energy["input_work"] == pytest.approx(traj.energy["input_work"][-1], abs=1e-10)
    assert energy["dissipated"] == pytest.approx(traj.energy["dissipated"][-1], abs=1e-10)
    assert abs(energy["balance_residual"]) < 1e-3
    assert sim.q[0] > 0.01


def test_reset_defaults_and_given_states() -> None:
    robot = naxle.Robot()
    ridge = {"kind": "ridge", "position": 0.5, "width": 0.3, "height": 0.03}
    sim = naxle.Sim(robot, "loose_gravel", terrain=ridge, dt=DT)
    np.testing.assert_array_equal(sim.q, robot.equilibrium(terrain=ridge))
    np.testing.assert_array_equal(sim.v, np.zeros(robot.nv))
    assert sim.t == 0.0 and sim.dt == DT
    sim.step(np.ones(robot.n_wheels))
    assert sim.t == DT
    assert sim.stats["accepted_steps"] > 0
    q0 = sim.q.copy()
    q0[0] = 0.2
    v0 = np.zeros(robot.nv)
    v0[0] = 0.3
    sim.reset(q0, v0)
    np.testing.assert_array_equal(sim.q, q0)
    np.testing.assert_array_equal(sim.v, v0)
    assert sim.t == 0.0
    assert sim.energy["input_work"] == 0.0 and sim.stats["accepted_steps"] == 0
    sim.reset()
    np.testing.assert_array_equal(sim.q, robot.equilibrium(terrain=ridge))
    np.testing.assert_array_equal(sim.tau, np.zeros(robot.n_wheels))


def test_wheels_energy_and_stats_keys() -> None:
    robot = naxle.Robot()
    sim = naxle.Sim(robot, "dry_asphalt", dt=DT)
    sim.step(np.ones(robot.n_wheels))
    wheels = sim.wheels
    assert list(wheels) == list(naxle.wheel_quantities())
    assert all(a.shape == (robot.n_wheels,) for a in wheels.values())
    assert np.all(wheels["normal_load"] > 0)
    assert set(sim.energy) == {"kinetic", "potential", "input_work", "dissipated", "balance_residual"}
    assert set(sim.stats) == {"rhs_evaluations", "accepted_steps", "rejected_steps"}
    assert isinstance(sim.robot, naxle.Robot) and sim.robot == robot
    assert "Sim(" in repr(sim)


def test_bad_arguments_raise_config_errors_naming_them() -> None:
    robot = naxle.Robot()
    for dt in (0.0, -1.0, float("nan")):
        with pytest.raises(naxle.ConfigError, match="dt"):
            naxle.Sim(robot, "ice", dt=dt)
    with pytest.raises(naxle.ConfigError, match="rtol"):
        naxle.Sim(robot, "ice", dt=DT, rtol=-1.0)
    with pytest.raises(naxle.ConfigError, match="rk4_dt"):
        naxle.Sim(robot, "ice", dt=DT, method="rk4", rk4_dt=0.0)
    sim = naxle.Sim(robot, "ice", dt=DT)
    with pytest.raises(naxle.ConfigError, match="tau"):
        sim.step(np.ones(robot.n_wheels + 1))
    with pytest.raises(naxle.ConfigError, match="tau"):
        sim.step([1.0, float("nan"), 1.0, 1.0])
    with pytest.raises(naxle.ConfigError, match="q0"):
        sim.reset(q0=np.zeros(3))
    with pytest.raises(naxle.ConfigError, match="v0"):
        sim.reset(v0=np.zeros(3))
    with pytest.raises(naxle.ConfigError, match="tau"):
        sim.transition_jacobians(np.ones(2))
    assert sim.t == 0.0


def test_a_failed_step_raises_the_solver_error_and_keeps_the_state() -> None:
    robot = naxle.Robot()
    sim = naxle.Sim(robot, "loose_gravel", dt=DT, max_steps=3)
    q, v = sim.q, sim.v
    with pytest.raises(naxle.TooManySteps):
        sim.step(np.ones(robot.n_wheels))
    assert sim.t == 0.0
    np.testing.assert_array_equal(sim.q, q)
    np.testing.assert_array_equal(sim.v, v)


def test_transition_jacobians_shapes_and_consistency() -> None:
    robot = naxle.Robot()
    nq, nv, w = robot.nq, robot.nv, robot.n_wheels
    sim = naxle.Sim(robot, "loose_gravel", dt=DT, rtol=1e-10, atol=1e-12)
    for k in range(5):
        sim.step(torques(k, w))
    tau = torques(5, w)
    q, v, t = sim.q, sim.v, sim.t
    a, b = sim.transition_jacobians(tau)
    assert a.shape == (nq + nv, nq + nv) and b.shape == (nq + nv, w)
    np.testing.assert_array_equal(sim.q, q)
    assert sim.t == t
    rng = np.random.default_rng(3)
    dx = 1e-5 * rng.uniform(-1, 1, nq + nv)
    du = 1e-4 * rng.uniform(-1, 1, w)

    def after(sign: float) -> np.ndarray:
        copy = naxle.Sim(robot, "loose_gravel", dt=DT, rtol=1e-10, atol=1e-12)
        for k in range(5):
            copy.step(torques(k, w))
        copy.set_state(q + sign * dx[:nq], v + sign * dx[nq:])
        qn, vn = copy.step(tau + sign * du)
        return np.concatenate([qn, vn])

    observed = 0.5 * (after(1.0) - after(-1.0))
    predicted = a @ dx + b @ du
    scale = np.max(np.abs(observed))
    assert np.max(np.abs(observed - predicted)) <= 1e-6 * scale


def test_batch_equals_single_sims() -> None:
    robot = naxle.Robot()
    n, w = 4, robot.n_wheels
    batch = naxle.SimBatch(robot, n, "loose_gravel", dt=DT, threads=2)
    sims = [naxle.Sim(robot, "loose_gravel", dt=DT) for _ in range(n)]
    assert len(batch) == n and batch.n == n and batch.threads == 2 and batch.dt == DT
    for k in range(6):
        tau = np.array([torques(k + i, w) for i in range(n)])
        q, v = batch.step(tau)
        assert q.shape == (n, robot.nq) and v.shape == (n, robot.nv)
        for i, s in enumerate(sims):
            qi, vi = s.step(tau[i])
            np.testing.assert_array_equal(q[i], qi)
            np.testing.assert_array_equal(v[i], vi)
    np.testing.assert_array_equal(batch.t, np.full(n, 6 * DT))
    assert not batch.failed.any() and batch.errors == [None] * n
    # A (W,) torque is broadcast to every robot.
    q, _ = batch.step(np.ones(w))
    assert q.shape == (n, robot.nq)


def test_batch_marks_a_failed_robot_and_the_others_go_on() -> None:
    paper = naxle.Robot()
    config = paper.to_dict()
    config["motor"]["stiffness"] *= 1e4
    stiff = naxle.Robot(config)
    robots = [paper, paper, stiff, paper]
    batch = naxle.SimBatch(robots, 4, "loose_gravel", dt=DT, max_steps=300, threads=2)
    for k in range(3):
        batch.step(np.tile(torques(k, paper.n_wheels), (4, 1)))
    assert batch.failed.tolist() == [False, False, True, False]
    errors = batch.errors
    assert errors[2] is not None and "too many steps" in errors[2]
    assert [e is None for e in errors] == [True, True, False, True]
    np.testing.assert_array_equal(batch.t, [3 * DT, 3 * DT, 0.0, 3 * DT])
    assert np.isfinite(batch.q).all()
    batch.reset()
    assert not batch.failed.any()


def test_batch_bad_arguments() -> None:
    robot = naxle.Robot()
    with pytest.raises(naxle.ConfigError, match="n"):
        naxle.SimBatch(robot, 0, "ice", dt=DT)
    with pytest.raises(naxle.ConfigError, match="robots"):
        naxle.SimBatch([robot, robot], 3, "ice", dt=DT)
    with pytest.raises(naxle.ConfigError, match="robots"):
        naxle.SimBatch("paper", 3, "ice", dt=DT)
    with pytest.raises(naxle.ConfigError, match="dt"):
        naxle.SimBatch(robot, 2, "ice", dt=0.0)
    batch = naxle.SimBatch(robot, 3, "ice", dt=DT)
    with pytest.raises(naxle.ConfigError, match="tau"):
        batch.step(np.ones((2, robot.n_wheels)))
    tau = np.ones((3, robot.n_wheels))
    tau[1, 2] = np.nan
    with pytest.raises(naxle.ConfigError, match="tau"):
        batch.step(tau)
    np.testing.assert_array_equal(batch.t, np.zeros(3))
    with pytest.raises(naxle.ConfigError, match="q0"):
        batch.reset(q0=np.zeros((2, robot.nq)))
    q0 = np.tile(batch.q[0], (3, 1))
    q0[:, 0] = [0.0, 1.0, 2.0]
    batch.reset(q0=q0)
    np.testing.assert_array_equal(batch.q, q0)
