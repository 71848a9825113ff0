"""``Sim.transition(q, v, tau)``: ``reset(q, v)`` + ``step(tau)`` in one call (the stepping of
``naxle.gym``), bit for bit, with its arguments validated by name."""

from __future__ import annotations

import numpy as np
import pytest

import naxle

DT = 0.02


def states(sim: naxle.Sim, n: int, seed: int) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """``n`` (q, v, tau) of a random-torque run of ``sim`` (reset at its end)."""
    rng = np.random.default_rng(seed)
    sim.reset()
    out = []
    for _ in range(n):
        tau = rng.uniform(-2.0, 2.0, size=sim.robot.n_wheels)
        out.append((sim.q, sim.v, tau))
        sim.step(tau)
    sim.reset()
    return out


@pytest.mark.parametrize("method", ["implicit_euler", "rk45"])
def test_transition_equals_reset_then_step(method: str) -> None:
    robot = naxle.Robot()
    kwargs = {"rk4_dt": DT} if method == "implicit_euler" else {}
    a = naxle.Sim(robot, "loose_gravel", dt=DT, method=method, **kwargs)
    b = naxle.Sim(robot, "loose_gravel", dt=DT, method=method, **kwargs)
    for q, v, tau in states(a, 12, seed=1)[::-1]:  # any order: nothing carries over
        b.reset(q, v)
        q1, v1 = b.step(tau)
        q2, v2 = a.transition(q.tolist(), v.tolist(), tau.tolist())
        assert type(q2) is list and type(v2) is list and all(type(x) is float for x in q2)
        assert q2 == q1.tolist() and v2 == v1.tolist()  # bit for bit
        # Arrays are taken as well, and the simulator is left as step leaves it.
        assert a.transition(q, v, tau) == (q2, v2)
        assert a.t == b.t == DT and a.tau.tolist() == b.tau.tolist()
        assert np.array_equal(a.q, b.q) and np.array_equal(a.v, b.v)
        assert a.energy == b.energy and a.stats == b.stats


def test_transition_takes_other_array_likes() -> None:
    robot = naxle.Robot()
    sim = naxle.Sim(robot, "ice", dt=DT)
    q, v = sim.q, sim.v
    ref = sim.transition(q.tolist(), v.tolist(), [1.0, 1.0, 1.0, 1.0])
    assert sim.transition(tuple(q), v.astype(np.float32).astype(np.float64), [1, 1, 1, 1]) == ref
    assert sim.transition(q, v, np.ones(4, dtype=np.float32)) == ref


def test_bad_arguments_raise_config_errors_naming_them() -> None:
    robot = naxle.Robot()
    sim = naxle.Sim(robot, "ice", dt=DT)
    sim.step([0.5] * 4)
    q, v, t = sim.q, sim.v, sim.t
    ok_q, ok_v, ok_tau = q.tolist(), v.tolist(), [0.0] * 4
    bad = [
        ("q", (ok_q[:-1], ok_v, ok_tau)),
        ("v", (ok_q, ok_v + [0.0], ok_tau)),
        ("tau", (ok_q, ok_v, [0.0] * 3)),
        ("q", (ok_q[:-1] + [float("nan")], ok_v, ok_tau)),
        ("v", (ok_q, ok_v[:-1] + [float("inf")], ok_tau)),
        ("tau", (ok_q, ok_v, [0.0, float("nan"), 0.0, 0.0])),
        ("tau", (ok_q, ok_v, "abcd")),
        ("q", (ok_q[:3] + [1j] + ok_q[4:], ok_v, ok_tau)),
    ]
    for name, args in bad:
        with pytest.raises(naxle.ConfigError, match=f"`{name}`"):
            sim.transition(*args)
        # Nothing changed.
        assert sim.t == t and np.array_equal(sim.q, q) and np.array_equal(sim.v, v)


def test_a_failed_transition_raises_and_leaves_the_reset_state() -> None:
    robot = naxle.Robot()
    other = naxle.Sim(robot, "loose_gravel", dt=DT)
    q, v = other.step([1.0] * 4)  # a state the failing simulator has never been in
    sim = naxle.Sim(robot, "loose_gravel", dt=DT, max_steps=3)
    with pytest.raises(naxle.TooManySteps):
        sim.transition(q.tolist(), v.tolist(), [1.0] * 4)
    assert sim.t == 0.0
    np.testing.assert_array_equal(sim.q, q)
    np.testing.assert_array_equal(sim.v, v)
