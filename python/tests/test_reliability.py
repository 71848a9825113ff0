"""No input may crash (issue 13): the conversion of Python values given as configuration.

Inputs that used to kill the interpreter (unbounded recursion while converting a value that
contains itself, or one nested very deeply) run in a child process, so that a crash shows as a
failure of one test rather than the end of pytest.
"""

from __future__ import annotations

import subprocess
import sys
import textwrap
from typing import Any

import numpy as np
import pytest

import naxle

# Builds `cyclic_dict`, `cyclic_list` and `deep` (a list nested 20 000 deep) in the child.
_PRELUDE = """
import naxle
cyclic_dict = {}
cyclic_dict["a"] = cyclic_dict
cyclic_list = []
cyclic_list.append(cyclic_list)
deep = 0.0
for _ in range(20000):
    deep = [deep]
deep_dict = {}
for _ in range(20000):
    deep_dict = {"a": deep_dict}
"""

_ENTRY_POINTS = {
    "robot": "naxle.Robot({value})",
    "surface": "naxle.Surface({value})",
    "grid": "naxle.grid(a=[{value}])",
    "terrain": "naxle.Terrain({value})",
    "job_surface": (
        "naxle.simulate_many([dict(robot=naxle.Robot(), surface={value}, torque='paper',"
        " t_end=0.1)])"
    ),
    "job_terrain": (
        "naxle.simulate_many([dict(robot=naxle.Robot(), surface='ice', terrain={value},"
        " torque='paper', t_end=0.1)])"
    ),
    "simulate_terrain": "naxle.simulate(naxle.Robot(), 'ice', 'paper', 0.1, terrain={value})",
}


def _run_child(statement: str) -> subprocess.CompletedProcess[str]:
    code = _PRELUDE + textwrap.dedent(
        f"""
        try:
            {statement}
        except naxle.ConfigError as e:
            print("CONFIG_ERROR:", e)
        else:
            print("NO_ERROR")
        """
    )
    return subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=False
    )


@pytest.mark.parametrize("value", ["cyclic_dict", "cyclic_list", "deep", "deep_dict"])
@pytest.mark.parametrize("entry", sorted(_ENTRY_POINTS))
def test_cyclic_or_deep_value_is_a_config_error(entry: str, value: str) -> None:
    if entry in ("terrain", "job_terrain", "simulate_terrain") and value == "deep":
        value = "[deep]"  # a list of components (a bare number is no terrain)
    done = _run_child(_ENTRY_POINTS[entry].format(value=value))
    assert done.returncode == 0, (done.returncode, done.stderr[-2000:])
    out = done.stdout
    assert "CONFIG_ERROR:" in out, out
    if value.startswith("cyclic"):
        assert "contains itself (a cycle)" in out, out
    else:
        assert "nested deeper than 64 levels (a cycle?)" in out, out


def test_nesting_within_the_limit_is_read() -> None:
    value: object = 1.0
    for _ in range(60):
        value = [value]
    out = naxle.grid(a=[value])
    assert out == [{"a": value}]


def test_shared_but_acyclic_values_are_fine() -> None:
    # The same dict twice is not a cycle.
    wheel = {"radius": 0.1}
    assert naxle.grid(a=[{"x": wheel, "y": wheel}]) == [{"a": {"x": wheel, "y": wheel}}]


def test_complex_in_a_dict_names_the_field() -> None:
    with pytest.raises(naxle.ConfigError, match=r"`body\.mass` = \(1\+2j\) is a complex number"):
        naxle.Robot({"body": {"mass": 1 + 2j}})
    with pytest.raises(naxle.ConfigError, match=r"grid axis `a`: the value = .* is a complex"):
        naxle.grid(a=[1.0, np.complex128(1 + 2j)])


@pytest.mark.parametrize(
    "tau",
    [
        [1 + 2j, 1.0, 1.0, 1.0],
        np.array([1 + 2j, 1.0, 1.0, 1.0]),
        [np.complex64(1 + 2j), 1.0, 1.0, 1.0],
    ],
    ids=["list", "array", "numpy-scalar"],
)
def test_complex_torque_is_rejected(tau: Any) -> None:
    with pytest.raises(naxle.ConfigError, match=r"torque schedule entry 0.*complex"):
        naxle.TorqueSchedule([(0.0, tau)])
    with pytest.raises(naxle.ConfigError, match=r"torque schedule entry 0.*complex"):
        naxle.simulate(naxle.Robot(), "ice", [(0.0, tau)], 0.1)


def test_complex_state_is_rejected() -> None:
    robot = naxle.Robot()
    q0 = robot.equilibrium().astype(complex)
    with pytest.raises(naxle.ConfigError, match=r"`q0`.*complex"):
        naxle.simulate(robot, "ice", "paper", 0.1, q0=q0)


def test_set_is_rejected_where_order_matters() -> None:
    config = naxle.Robot().to_dict()
    axles = config["axles"]
    with pytest.raises(naxle.ConfigError, match=r"`axles` is a set, which has no order"):
        naxle.Robot({**config, "axles": {1.0, 2.0}})
    with pytest.raises(naxle.ConfigError, match=r"set"):
        naxle.grid(a=[frozenset({1, 2})])
    assert naxle.Robot({**config, "axles": tuple(axles)}).to_dict()["axles"] == axles


def test_non_string_key_is_rejected() -> None:
    with pytest.raises(naxle.ConfigError, match=r"`motor` has a key of type int"):
        naxle.Robot({"motor": {1: 2.0}})


def test_huge_integer_is_a_config_error() -> None:
    with pytest.raises(naxle.ConfigError, match=r"`body\.mass` = 1180591620717411303424"):
        naxle.Robot({"body": {"mass": 2**70}})


def test_numpy_values_are_read_as_plain_values() -> None:
    config = naxle.Robot().to_dict()
    config["body"]["mass"] = np.float32(12.5)
    assert naxle.Robot(config).to_dict()["body"]["mass"] == 12.5
    assert naxle.grid(a=[np.arange(2)]) == [{"a": [0, 1]}]


def test_max_steps_negative_is_a_config_error() -> None:
    robot = naxle.Robot()
    for bad in (-1, 2**70):
        with pytest.raises(naxle.ConfigError, match="max_steps") as info:
            naxle.simulate(robot, "ice", "paper", 0.1, max_steps=bad)
        assert not isinstance(info.value, OverflowError)
    with pytest.raises(naxle.ConfigError, match=r"`solver\.max_steps` = -1"):
        naxle.simulate(robot, "ice", "paper", 0.1, max_steps=-1)
    job = dict(robot=robot, surface="ice", torque="paper", t_end=0.1, max_steps=-1)
    with pytest.raises(naxle.ConfigError, match=r"`solver\.max_steps` = -1"):
        naxle.simulate_many([job])


@pytest.mark.parametrize("threads", [-1, 0, 2**70, 1.5])
def test_bad_threads_is_a_config_error(threads: object) -> None:
    job = dict(robot=naxle.Robot(), surface="ice", torque="paper", t_end=0.01)
    with pytest.raises(naxle.ConfigError, match="`threads` must be an integer >= 1"):
        naxle.simulate_many([job], threads=threads)  # type: ignore[arg-type]


def test_parse_error_names_the_field_path() -> None:
    with pytest.raises(naxle.ConfigError, match=r"`motor\.stiffness`: invalid type") as info:
        naxle.Robot({"motor": {"stiffness": "stiff"}})
    assert "expected f64" in str(info.value)
    with pytest.raises(naxle.ConfigError, match=r"`motor\.foo`: unknown field `foo`"):
        naxle.Robot({"motor": {"foo": 1.0}})


def test_surface_parse_error_names_the_field_path() -> None:
    with pytest.raises(naxle.ConfigError) as info:
        naxle.Surface({"preset": "ice", "mu_peak": "high"})
    assert "mu_peak" in str(info.value), str(info.value)


def test_surface_field_is_named_once() -> None:
    with pytest.raises(naxle.ConfigError) as info:
        naxle.Surface({"model": "table", "lon_peak": "x"})
    assert "`lon_peak`: invalid type" in str(info.value)
    assert str(info.value).count("lon_peak") == 1, str(info.value)


@pytest.mark.parametrize(
    ("spec", "path"),
    [
        ({"kind": "waves", "amplitude": "big", "wavelength": 1.0}, "terrain[0].amplitude"),
        (
            [{"kind": "flat"}, {"kind": "bump", "center": [0, 0], "radius": 1, "height": "x"}],
            "terrain[1].height",
        ),
        (
            {"kind": "grid", "origin": [0, 0], "spacing": [1, 1], "heights": [[0, 1], [1, "a"]]},
            "terrain[0].heights[1][1]",
        ),
    ],
)
def test_terrain_dict_errors_name_the_field(spec: Any, path: str) -> None:
    """Terrain components are tagged by `kind`: the failing field is still named."""
    with pytest.raises(naxle.ConfigError) as info:
        naxle.Terrain(spec)
    assert f"`{path}`: invalid type" in str(info.value), str(info.value)
    with pytest.raises(naxle.ConfigError) as info:
        naxle.simulate(naxle.Robot(), "ice", "paper", 0.01, terrain=spec)
    assert f"`{path}`" in str(info.value), str(info.value)


def test_sweep_row_errors_name_the_path() -> None:
    result = naxle.sweep("paper-case1", [{"robot.motor.stiffness": "x"}])
    assert "`robot.motor.stiffness`: invalid type" in result["error"][0]


@pytest.mark.parametrize("key", ["t_end", "control_period"])
def test_simulate_many_number_keys_are_config_errors(key: str) -> None:
    job: dict[str, Any] = dict(robot=naxle.Robot(), surface="ice", torque="paper", t_end=0.05)
    job[key] = "soon"
    with pytest.raises(naxle.ConfigError, match=f"jobs\\[0\\]: `{key}` must be a number, not str"):
        naxle.simulate_many([job])


def test_simulate_many_names_the_failing_job() -> None:
    robot = naxle.Robot()
    good = dict(robot=robot, surface="ice", torque="paper", t_end=0.05)
    bad_arg = dict(good, surface="no-such-surface")
    with pytest.raises(naxle.ConfigError) as info:
        naxle.simulate_many([good, good, bad_arg])
    assert getattr(info.value, "job_index") == 2
    assert "in simulate_many jobs[2]" in info.value.__notes__
    with pytest.raises(naxle.ConfigError) as info:
        naxle.simulate_many([good, 7])  # type: ignore[list-item]
    assert getattr(info.value, "job_index") == 1

    failing = dict(good, max_steps=3)
    with pytest.raises(naxle.TooManySteps) as run_info:
        naxle.simulate_many([good, failing, failing])
    assert getattr(run_info.value, "job_index") == 1
    assert run_info.value.__notes__ == ["in simulate_many jobs[1]"]
    assert run_info.value.trajectory is not None

    results = naxle.simulate_many([good, failing], return_exceptions=True)
    assert isinstance(results[0], naxle.Trajectory)
    assert isinstance(results[1], naxle.TooManySteps)
    assert getattr(results[1], "job_index") == 1


def test_controller_exception_of_a_job_is_marked() -> None:
    robot = naxle.Robot()

    def controller(t: float, q: np.ndarray, v: np.ndarray) -> list[float]:
        raise KeyError("boom")

    good = dict(robot=robot, surface="ice", torque="paper", t_end=0.05)
    job = dict(good, torque=controller, control_period=0.01)
    with pytest.raises(KeyError) as info:
        naxle.simulate_many([good, job])
    assert getattr(info.value, "job_index") == 1


@pytest.mark.parametrize("value", ["cyclic_dict", "cyclic_list", "deep_dict"])
def test_a_cyclic_or_deep_sweep_base_is_a_config_error(value: str) -> None:
    done = _run_child(
        "naxle.sweep(dict(robot='paper', surface='ice', t_end=0.01, torque='paper',"
        f" initial={value}), [{{}}])"
    )
    assert done.returncode == 0, (done.returncode, done.stderr[-2000:])
    assert "CONFIG_ERROR:" in done.stdout, done.stdout


def test_a_grid_over_the_run_limit_is_a_config_error_not_a_panic() -> None:
    axes = {f"axis{k}": list(range(100)) for k in range(6)}
    with pytest.raises(naxle.ConfigError, match=r"axis0` \(100\)"):
        naxle.grid(**axes)
