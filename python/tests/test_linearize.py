"""Robot.linearize: shapes, agreement with finite differences of forward_dynamics, errors."""

import numpy as np
import pytest

import naxle


def f(robot: naxle.Robot, x: np.ndarray, tau: np.ndarray, surface, terrain=None) -> np.ndarray:
    q, v = x[: robot.nq], x[robot.nq :]
    return np.concatenate(
        [robot.velocity(q, v), robot.forward_dynamics(q, v, tau, surface, terrain)]
    )


def state(robot: naxle.Robot, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    q = robot.equilibrium(0.3, -0.2, 0.4)
    q[3:5] += rng.uniform(-0.05, 0.05, 2)
    v = np.zeros(robot.nv)
    v[:3] = rng.uniform(-0.5, 0.5, 3)
    return q, v


@pytest.mark.parametrize("preset", ["paper", "paper_rigid", "six_wheel"])
@pytest.mark.parametrize("surface", ["loose_gravel", "dry_asphalt"])
def test_shapes_and_directional_differences(preset: str, surface: str) -> None:
    robot = naxle.Robot(preset)
    rng = np.random.default_rng(19)
    q, v = state(robot, rng)
    tau = rng.uniform(-1.0, 1.0, robot.n_wheels)
    A, B = robot.linearize(q, v, tau, surface)
    n = robot.nq + robot.nv
    assert A.shape == (n, n) and B.shape == (n, robot.n_wheels)
    assert np.isfinite(A).all() and np.isfinite(B).all()
    x = np.concatenate([q, v])
    for _ in range(3):
        dx = 1e-5 * rng.uniform(-1.0, 1.0, n) * np.maximum(1.0, np.abs(x))
        want = 0.5 * (f(robot, x + dx, tau, surface) - f(robot, x - dx, tau, surface))
        got = A @ dx
        scale = np.abs(A) @ np.abs(dx)
        assert np.all(np.abs(got - want) <= 1e-5 * np.maximum(scale, np.abs(want)) + 1e-12)
        dt = 1e-4 * rng.uniform(-1.0, 1.0, robot.n_wheels)
        want = 0.5 * (f(robot, x, tau + dt, surface) - f(robot, x, tau - dt, surface))
        got = B @ dt
        assert np.allclose(got, want, rtol=1e-7, atol=1e-12)
    # q' = S(q) v: dq'/dv is the null-space basis, dq'/dtau is zero.
    np.testing.assert_allclose(A[: robot.nq, robot.nq :], robot.null_space(q), atol=1e-9)
    assert not B[: robot.nq].any()


def test_terrain_is_used() -> None:
    robot = naxle.Robot("paper")
    terrain = naxle.Terrain([{"kind": "plane", "slope": [0.1, 0.0]}])
    q = robot.equilibrium(terrain=terrain)
    v = np.zeros(robot.nv)
    tau = np.zeros(robot.n_wheels)
    A_flat, _ = robot.linearize(q, v, tau, "loose_gravel")
    A_slope, _ = robot.linearize(q, v, tau, "loose_gravel", terrain)
    # On flat ground nothing depends on x; on a slope the heights under the wheels do.
    assert not A_flat[:, 0].any()
    assert A_slope[:, 0].any()


def test_errors_name_the_argument() -> None:
    robot = naxle.Robot()
    q = robot.equilibrium()
    v = np.zeros(robot.nv)
    tau = np.zeros(robot.n_wheels)
    with pytest.raises(naxle.ConfigError, match="`q`"):
        robot.linearize(q[:-1], v, tau, "ice")
    with pytest.raises(naxle.ConfigError, match="`v`"):
        robot.linearize(q, np.zeros(robot.nv + 1), tau, "ice")
    with pytest.raises(naxle.ConfigError, match="`tau`"):
        robot.linearize(q, v, np.zeros(3), "ice")
    bad = tau.copy()
    bad[1] = np.nan
    with pytest.raises(naxle.ConfigError, match="`tau`"):
        robot.linearize(q, v, bad, "ice")
    with pytest.raises(naxle.ConfigError):
        robot.linearize(q, v, tau, "no_such_surface")


@pytest.mark.parametrize("preset", ["paper", "paper_rigid", "six_wheel"])
@pytest.mark.parametrize("surface", ["loose_gravel", "dry_asphalt"])
def test_analytic_jacobians_agree_with_linearize(preset: str, surface: str) -> None:
    robot = naxle.Robot(preset)
    rng = np.random.default_rng(23)
    q, v = state(robot, rng)
    tau = rng.uniform(-1.0, 1.0, robot.n_wheels)
    terrain = None if preset == "paper_rigid" else [{"kind": "waves", "amplitude": 0.01, "wavelength": 0.8}]
    jac = robot.jacobians(q, v, tau, surface, terrain)
    nq, nv, w = robot.nq, robot.nv, robot.n_wheels
    shapes = {
        "dqdot_dq": (nq, nq),
        "dqdot_dv": (nq, nv),
        "dvdot_dq": (nv, nq),
        "dvdot_dv": (nv, nv),
        "dvdot_dtau": (nv, w),
    }
    assert {k: a.shape for k, a in jac.items()} == shapes
    A, B = robot.linearize(q, v, tau, surface, terrain)
    got = np.block([[jac["dqdot_dq"], jac["dqdot_dv"]], [jac["dvdot_dq"], jac["dvdot_dv"]]])
    scale = np.abs(A).max(axis=0)
    assert np.all(np.abs(got - A) <= 1e-6 * np.maximum(np.abs(A), 1e-3 * scale) + 1e-9)
    np.testing.assert_allclose(jac["dvdot_dtau"], B[nq:], rtol=1e-6, atol=1e-12)
    np.testing.assert_allclose(jac["dqdot_dv"], robot.null_space(q), atol=1e-12)
    with pytest.raises(naxle.ConfigError, match="tau"):
        robot.jacobians(q, v, tau[1:], surface)
    with pytest.raises(naxle.ConfigError, match="q"):
        robot.jacobians(q[:-1], v, tau, surface)
