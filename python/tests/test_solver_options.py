"""Parity of the solver options across the Python front ends.

Every option of the core's list (``naxle.solver_options()``, i.e. ``naxle_core::SOLVER_OPTIONS``)
is set to a non-default value through ``naxle.simulate``, a ``simulate_many`` job, a sweep base key,
a sweep base ``solver`` table, a sweep path ``solver.<name>`` and ``Scenario.run``, and each time the
run must differ from the same run without it: the value reached the integrator. The command-line
front ends have the same test in ``crates/naxle-cli/tests/solver_options.rs``.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest

import naxle
from naxle import _sweep

T_END = 0.05
OPTIONS = naxle.solver_options()


@dataclass(frozen=True)
class Observed:
    samples: int
    accepted: int
    rejected: int
    rhs: int
    error: str | None


def observe(traj: naxle.Trajectory) -> Observed:
    s = traj.stats
    return Observed(len(traj), s["accepted_steps"], s["rejected_steps"], s["rhs_evaluations"],
                    traj.error)


def check_more_steps(base: Observed, got: Observed) -> None:
    assert got.accepted > base.accepted, (base, got)


def check_h0(base: Observed, got: Observed) -> None:
    # No automatic initial step (one evaluation saved), and a tiny first step.
    assert got != base


def check_h_max(base: Observed, got: Observed) -> None:
    assert got.accepted >= 500 and got.accepted > base.accepted, got


def check_method(base: Observed, got: Observed) -> None:
    # RK4 with the default step 1e-4 s: 500 steps of 4 evaluations, one at the start.
    assert (got.accepted, got.rhs) == (500, 2001), got


def check_dt(base: Observed, got: Observed) -> None:
    assert (got.accepted, got.rhs) == (200, 801), got


def check_max_steps(base: Observed, got: Observed) -> None:
    assert base.error is None, base
    assert got.error is not None and "too many steps" in got.error, got


def check_dt_out(base: Observed, got: Observed) -> None:
    assert (got.samples, base.samples) == (6, 51)
    assert got.accepted == base.accepted, "the output grid moves no step"


# name -> (settings it needs to take effect, a non-default value, check(without, with)).
CASES: dict[str, tuple[dict[str, Any], Any, Callable[[Observed, Observed], None]]] = {
    "method": ({}, "rk4", check_method),
    "rtol": ({}, 1e-9, check_more_steps),
    "atol": ({}, 1e-14, check_more_steps),
    "h0": ({}, 1e-9, check_h0),
    "h_max": ({}, 1e-4, check_h_max),
    "dt": ({"method": "rk4"}, 2.5e-4, check_dt),
    "max_steps": ({}, 10, check_max_steps),
    "dt_out": ({}, 0.01, check_dt_out),
}


def test_every_option_has_a_case() -> None:
    assert list(OPTIONS) == [name for name in OPTIONS]
    missing = [name for name in OPTIONS if name not in CASES]
    assert not missing, f"solver options without a parity case here: {missing}"
    assert set(CASES) <= set(OPTIONS), set(CASES) - set(OPTIONS)
    for name, (_, value, _) in CASES.items():
        assert value != OPTIONS[name]["default"], name


def test_the_option_list() -> None:
    assert list(OPTIONS) == ["method", "rtol", "atol", "h0", "h_max", "dt", "max_steps", "dt_out"]
    assert OPTIONS["rtol"] == {
        "default": 1e-6, "kind": "number", "unit": "", "unset": "",
        "doc": OPTIONS["rtol"]["doc"],
    }
    assert OPTIONS["method"]["default"] == "rk45"
    assert OPTIONS["max_steps"]["default"] == 10_000_000
    assert OPTIONS["h_max"]["default"] is None and OPTIONS["h_max"]["unset"] == "unbounded"
    assert OPTIONS["h0"]["default"] is None and OPTIONS["h0"]["unset"] == "automatic"
    assert OPTIONS["dt_out"]["unit"] == "s"
    # The sweep's job keys come from the same list.
    assert _sweep._SOLVER_KEYS == tuple(OPTIONS)
    assert set(OPTIONS) <= set(_sweep._JOB_KEYS)


def test_every_option_is_a_keyword_of_simulate_defaulting_to_the_core() -> None:
    params = inspect.signature(naxle.simulate).parameters
    for name in OPTIONS:
        p = params[name]
        assert p.kind is inspect.Parameter.KEYWORD_ONLY, name
        assert p.default is None, f"{name}: the default is written once, in the core"
    # Scenario.options carries every option.
    options = naxle.scenario("ridge").options
    assert set(OPTIONS) <= set(options)
    assert options["dt_out"] == 0.002 and options["rtol"] == OPTIONS["rtol"]["default"]
    assert options["h_max"] is None


def run_simulate(settings: dict[str, Any]) -> Observed:
    try:
        return observe(naxle.simulate(naxle.Robot(), "loose_gravel", "paper", T_END, **settings))
    except naxle.SolverError as e:
        return observe(e.trajectory)


def run_simulate_many(settings: dict[str, Any]) -> Observed:
    job = dict(robot=naxle.Robot(), surface="loose_gravel", torque="paper", t_end=T_END)
    (result,) = naxle.simulate_many([dict(job, **settings)], return_exceptions=True)
    if isinstance(result, naxle.SolverError):
        return observe(result.trajectory)
    assert isinstance(result, naxle.Trajectory), result
    return observe(result)


def sweep_row(base: dict[str, Any] | str, variation: dict[str, Any]) -> Observed:
    table = naxle.sweep(base, [variation], trajectories=True)
    (row,) = table.rows()
    (traj,) = table.trajectories
    assert traj is not None, row
    return Observed(len(traj), row["accepted_steps"], row["rejected_steps"],
                    row["rhs_evaluations"], row["error"])


BASE = {"robot": "paper", "surface": "loose_gravel", "torque": "paper", "t_end": T_END}


def run_sweep_key(settings: dict[str, Any]) -> Observed:
    return sweep_row(dict(BASE, **settings), {})


def run_sweep_table(settings: dict[str, Any]) -> Observed:
    return sweep_row(dict(BASE, solver=dict(settings)), {})


def run_sweep_path(settings: dict[str, Any]) -> Observed:
    return sweep_row(dict(BASE), {f"solver.{k}": v for k, v in settings.items()})


def run_scenario(settings: dict[str, Any]) -> Observed:
    try:
        return observe(naxle.scenario("paper-case1").run(t_end=T_END, **settings))
    except naxle.SolverError as e:
        return observe(e.trajectory)


FRONT_ENDS: dict[str, Callable[[dict[str, Any]], Observed]] = {
    "simulate": run_simulate,
    "simulate_many": run_simulate_many,
    "sweep base key": run_sweep_key,
    "sweep base solver table": run_sweep_table,
    "sweep path": run_sweep_path,
    "Scenario.run": run_scenario,
}


@pytest.mark.parametrize("name", list(OPTIONS))
def test_every_option_reaches_the_run_from_every_front_end(name: str) -> None:
    context, value, check = CASES[name]
    seen = {}
    for front, run in FRONT_ENDS.items():
        base = run(dict(context))
        got = run(dict(context, **{name: value}))
        try:
            check(base, got)
        except AssertionError as e:
            raise AssertionError(f"{name}={value!r} via {front}: {e}") from e
        seen[front] = got
    first = seen["simulate"]
    for front, got in seen.items():
        assert (got.samples, got.accepted, got.rejected, got.rhs) == (
            first.samples, first.accepted, first.rejected, first.rhs), front


@pytest.mark.parametrize("name", [n for n in OPTIONS if OPTIONS[n]["default"] is not None])
def test_the_listed_default_is_the_default_of_every_front_end(name: str) -> None:
    default = OPTIONS[name]["default"]
    context = CASES[name][0]
    for front, run in FRONT_ENDS.items():
        assert run(dict(context, **{name: default})) == run(dict(context)), (name, front)


def test_bad_values_name_the_option() -> None:
    robot = naxle.Robot()
    cases = [
        ({"rtol": 0.0}, r"invalid parameter `solver\.rtol` = 0: must be finite and > 0"),
        ({"rtol": float("nan")}, r"`solver\.rtol` = NaN: must be finite and > 0"),
        ({"atol": -1.0}, r"`solver\.atol` = -1: must be finite and >= 0"),
        ({"h0": -1e-3}, r"`solver\.h0` = -0\.001: must be finite and > 0"),
        ({"h_max": 0.0}, r"`solver\.h_max` = 0: must be > 0"),
        ({"dt": 0.0}, r"`solver\.dt` = 0: must be finite and > 0"),
        ({"max_steps": 0}, r"`solver\.max_steps` = 0: must be >= 1"),
        ({"dt_out": -1.0}, r"`solver\.dt_out` = -1: must be finite and > 0"),
        ({"method": "euler"}, "unknown method `euler`; expected one of: rk45, rk4, implicit, implicit_euler, rodas"),
        ({"rtol": "small"}, "`rtol` must be a number, not str"),
        ({"max_steps": 2.5}, "`max_steps` must be an integer, not float"),
        ({"method": 4}, "`method` must be a string, not int"),
    ]
    for kwargs, message in cases:
        with pytest.raises(naxle.ConfigError, match=message):
            naxle.simulate(robot, "ice", "paper", T_END, **kwargs)
        job = dict(robot=robot, surface="ice", torque="paper", t_end=T_END, **kwargs)
        with pytest.raises(naxle.ConfigError, match=message) as info:
            naxle.simulate_many([job])
        assert "in simulate_many jobs[0]" in str(getattr(info.value, "__notes__", [])), kwargs
    with pytest.raises(naxle.ConfigError, match="unknown key `h_min`; expected one of: .*h0, h_max"):
        naxle.simulate_many([dict(robot=robot, surface="ice", torque="paper", t_end=1.0, h_min=1.0)])


def test_rodas_runs_stiff_cases_in_few_steps_and_agrees_with_rk45() -> None:
    robot = naxle.Robot()
    ref = naxle.simulate(robot, "ice", "paper", 1.0, rtol=1e-10, atol=1e-12)
    rk45 = naxle.simulate(robot, "ice", "paper", 1.0, rtol=1e-3)
    rodas = naxle.simulate(robot, "ice", "paper", 1.0, method="rodas", rtol=1e-3)
    err = float(np.hypot(*(rodas.q[-1, :2] - ref.q[-1, :2])))
    assert err < 1e-3, err
    # RK45's step is held by the stiff modes; RODAS's follows the accuracy.
    assert 10 * rodas.stats["accepted_steps"] < rk45.stats["accepted_steps"], (rodas.stats, rk45.stats)
    # The stepping API too.
    sim = naxle.Sim(robot, "ice", dt=0.05, method="rodas", rtol=1e-4)
    for _ in range(4):
        sim.step([1.0, 1.5, 1.0, 1.5])
    assert sim.t == pytest.approx(0.2) and sim.q[0] > 0.0


def test_an_rk4_step_beyond_the_stability_limit_warns() -> None:
    robot = naxle.Robot()
    # On ice the limit is 0.81 ms (the motor torsion mode at standstill).
    with pytest.warns(RuntimeWarning, match="exceeds its linear stability limit of 0.81 ms"):
        naxle.Sim(robot, "ice", dt=0.01, method="rk4", rk4_dt=1e-3)
    with pytest.warns(RuntimeWarning, match="RK4 step dt = 1 ms"):
        naxle.simulate(robot, "ice", "paper", 0.002, method="rk4", dt=1e-3)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        naxle.Sim(robot, "ice", dt=0.01, method="rk4", rk4_dt=1e-4)
        naxle.Sim(robot, "ice", dt=0.01, method="implicit", rk4_dt=1e-2)
        naxle.simulate(robot, "ice", "paper", 0.002, method="rk4", dt=1e-4)
