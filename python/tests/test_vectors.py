"""The independent reference vectors (shared/vectors/paper_robot.json) through the Python API."""

from typing import Any

import numpy as np
import pytest

import naxle

RTOL = 1e-9
ATOL = 1e-9


def close(got: Any, want: Any, what: str) -> None:
    np.testing.assert_allclose(
        np.asarray(got, dtype=float), np.asarray(want, dtype=float), rtol=RTOL, atol=ATOL,
        err_msg=what,
    )


def test_there_are_eight_records(records: list[dict[str, Any]]) -> None:
    assert len(records) == 8


@pytest.mark.parametrize("i", range(8))
def test_record(records: list[dict[str, Any]], i: int) -> None:
    rec = records[i]
    robot = naxle.Robot(rec["robot"])
    surface = naxle.Surface(rec["surface"])
    q, v, tau = rec["q"], rec["v"], rec["tau"]
    assert (robot.nq, robot.nv, robot.n_wheels) == (len(q), len(v), len(tau))

    vdot = robot.forward_dynamics(q, v, tau, surface)
    assert vdot.shape == (robot.nv,) and vdot.dtype == np.float64
    close(vdot, rec["vdot"], f"record {i} vdot")
    close(robot.velocity(q, v), rec["qdot"], f"record {i} qdot")

    e = robot.energy(q, v)
    for key in ("kinetic", "potential", "dissipation"):
        close(e[key], rec[key], f"record {i} {key}")
    close(robot.power(q, v, tau, surface), rec["power"], f"record {i} power")
    terms = robot.power_terms(q, v, tau, surface)
    close(terms["total"], rec["power"], f"record {i} power_terms total")
    close(
        terms["input"] + terms["traction"] + terms["rolling"] - terms["damping"],
        terms["total"],
        f"record {i} power terms sum",
    )

    hbar = robot.reduced_mass_matrix(q)
    assert hbar.shape == (robot.nv, robot.nv)
    close(hbar, rec["reduced_mass_matrix"], f"record {i} reduced mass matrix")

    wheels = robot.wheel_state(q, v, surface)
    for key, want in rec["wheels"].items():
        assert wheels[key].shape == (robot.n_wheels,)
        close(wheels[key], want, f"record {i} wheels.{key}")


def test_dense_identities(records: list[dict[str, Any]]) -> None:
    """`A S = 0` and `H̄ = Sᵀ H S` hold for the matrices handed out."""
    for rec in records:
        robot = naxle.Robot(rec["robot"])
        q = rec["q"]
        a, s, h = robot.constraint_matrix(q), robot.null_space(q), robot.mass_matrix(q)
        assert s.shape == (robot.nq, robot.nv) and h.shape == (robot.nq, robot.nq)
        assert a.shape[1] == robot.nq
        np.testing.assert_allclose(a @ s, 0.0, atol=1e-12)
        np.testing.assert_allclose(s.T @ h @ s, robot.reduced_mass_matrix(q), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(robot.velocity(q, rec["v"]), s @ np.asarray(rec["v"]), atol=1e-12)
