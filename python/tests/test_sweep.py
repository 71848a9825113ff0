"""Parameter sweeps: `naxle.grid`, `naxle.sweep` locally, on executors, and on a Dask cluster."""

from __future__ import annotations

import math
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np
import pytest

import naxle

SURFACES = ["loose_gravel", "ice", "snow"]
MASSES = [8.0, 10.0, 12.0]
BASE: dict[str, Any] = {"robot": "paper", "surface": "loose_gravel", "torque": "paper",
                        "t_end": 0.3, "dt_out": 0.01}


def variations() -> list[dict[str, Any]]:
    return naxle.grid(surface=SURFACES, **{"robot.body.mass": MASSES})


def assert_same_results(a: naxle.SweepResult, b: naxle.SweepResult) -> None:
    assert list(a) == list(b)
    for key in a:
        if key == "wall_time":
            continue
        if a[key].dtype == object:
            assert list(a[key]) == list(b[key]), key
        else:
            np.testing.assert_array_equal(a[key], b[key], err_msg=key)


@pytest.fixture(scope="module")
def local() -> naxle.SweepResult:
    return naxle.sweep(BASE, variations(), threads=2)


def test_grid_is_a_cartesian_product_first_axis_slowest() -> None:
    g = variations()
    assert len(g) == 9
    assert g[0] == {"surface": "loose_gravel", "robot.body.mass": 8.0}
    assert g[1] == {"surface": "loose_gravel", "robot.body.mass": 10.0}
    assert g[3]["surface"] == "ice"
    with pytest.raises(naxle.ConfigError, match="surface"):
        naxle.grid(surface="ice")


def test_local_sweep_over_surfaces_and_payloads(local: naxle.SweepResult) -> None:
    assert isinstance(local, dict)
    assert local.n_rows == 9
    assert local.overrides == ["surface", "robot.body.mass"]
    assert list(local["surface"]) == [s for s in SURFACES for _ in MASSES]
    assert local["robot.body.mass"].dtype == np.float64
    np.testing.assert_array_equal(local["robot.body.mass"], MASSES * 3)
    assert list(local["error"]) == [None] * 9
    for name in ("x", "y", "z", "yaw", "distance", "heading_change", "lateral_deviation",
                 "max_slip_ratio", "max_slip_angle", "energy_used", "dissipated",
                 "balance_residual", "wall_time"):
        assert local[name].dtype == np.float64 and np.all(np.isfinite(local[name])), name
    for name in ("rhs_evaluations", "accepted_steps", "rejected_steps"):
        assert local[name].dtype == np.int64, name
    assert np.all(local["accepted_steps"] > 0)
    assert np.all(local["x"] > 0) and np.all(local["distance"] >= local["x"] * 0.999)
    assert np.all(np.abs(local["balance_residual"]) < 1e-3)
    # Ice is slippery: more slip than gravel for the same mass.
    assert np.all(local["max_slip_ratio"][3:6] > local["max_slip_ratio"][0:3])


def test_sweep_equals_separate_simulations(local: naxle.SweepResult) -> None:
    robot = naxle.Robot({**naxle.Robot().to_dict(), "body": {"mass": 12.0, "inertia":
                                                             [0.0708, 0.3007, 0.3701]}})
    traj = naxle.simulate(robot, "ice", "paper", 0.3, dt_out=0.01)
    k = 5  # ice, 12 kg
    assert local["x"][k] == traj.q[-1, 0]
    assert local["yaw"][k] == traj.q[-1, 5]
    assert local["energy_used"][k] == traj.energy["input_work"][-1]
    assert local["accepted_steps"][k] == traj.stats["accepted_steps"]
    xy = traj.q[:, :2]
    assert math.isclose(local["distance"][k], float(np.sum(np.hypot(*np.diff(xy, axis=0).T))),
                        rel_tol=1e-12)
    assert local["max_slip_ratio"][k] == np.max(np.abs(traj.wheels["slip_ratio"]))


def test_invalid_variation_gives_an_error_row() -> None:
    vs = [{"robot.body.mass": 10.0}, {"robot.body.mass": -1.0}, {"surface": "mud"},
          {"robot.body.mass": 11.0}, {"solver.max_steps": 2}]
    r = naxle.sweep(BASE, vs, threads=2)
    errors = list(r["error"])
    assert errors[0] is None and errors[3] is None
    assert "body.mass" in errors[1] and "-1" in errors[1]
    assert "mud" in errors[2] and "loose_gravel" in errors[2]
    assert "max_steps" in errors[4] or "steps" in errors[4]
    for k in (1, 2, 4):
        assert math.isnan(r["x"][k]) and math.isnan(r["energy_used"][k])
    assert np.isfinite(r["x"][[0, 3]]).all()
    assert r["robot.body.mass"].dtype == object  # missing in some rows
    assert r["robot.body.mass"][2] is None


def test_unknown_paths_are_rejected_before_anything_runs() -> None:
    calls: list[Any] = []

    class Spy(ThreadPoolExecutor):
        def submit(self, *args: Any, **kwargs: Any) -> Any:  # type: ignore[override]
            calls.append(args)
            return super().submit(*args, **kwargs)

    bad = variations() + [{"robot.body.weight": 3.0}]
    with pytest.raises(naxle.ConfigError, match=r"robot\.body\.weight") as info:
        naxle.sweep(BASE, bad)
    assert "mass" in str(info.value)  # the keys that exist
    with Spy(max_workers=2) as ex, pytest.raises(naxle.ConfigError, match="surfac"):
        naxle.sweep(BASE, [{"surface": "ice"}, {"surfac": "ice"}], executor=ex)
    assert calls == []
    with pytest.raises(naxle.ConfigError, match=r"t_end\.x"):
        naxle.sweep(BASE, [{"t_end.x": 1}])


def test_optional_fields_and_presets_can_be_overridden() -> None:
    r = naxle.sweep(BASE, [{"surface.reference_load": 25.0}, {"robot.mount_z": 0.0},
                           {"solver.h_max": 0.01}, {"surface": "ice", "surface.lon_peak": 30.0},
                           {"initial.yaw": 0.5}], threads=2)
    assert list(r["error"]) == [None] * 5, list(r["error"])
    assert r["yaw"][4] > 0.4


def test_thread_pool_executor_gives_the_same_results(local: naxle.SweepResult) -> None:
    with ThreadPoolExecutor(max_workers=2) as ex:
        r = naxle.sweep(BASE, variations(), executor=ex, chunk_size=2)
    assert_same_results(local, r)


def test_metrics_selection_pandas_and_trajectories() -> None:
    r = naxle.sweep(BASE, variations()[:2], metrics=["x", "distance"], threads=1,
                    trajectories=True)
    assert list(r) == ["surface", "robot.body.mass", "x", "distance", "error"]
    assert r.trajectories is not None and len(r.trajectories) == 2
    t = r.trajectories[1]
    assert t is not None and t.q[-1, 0] == r["x"][1]
    with pytest.raises(naxle.ConfigError, match="unknown metric"):
        naxle.sweep(BASE, variations(), metrics=["speed"])
    pd = pytest.importorskip("pandas")
    df = naxle.sweep(BASE, variations()[:2], as_frame=True)
    assert isinstance(df, pd.DataFrame) and len(df) == 2
    assert isinstance(r.to_pandas(), pd.DataFrame)


def test_base_forms() -> None:
    robot, surface, torque, _ = naxle.scenario("paper-case1")
    a = naxle.sweep({"robot": robot, "surface": surface, "torque": torque, "t_end": 0.1,
                     "dt_out": 0.01}, [{}])
    b = naxle.sweep({"robot": "paper", "surface": "loose_gravel",
                     "torque": [(t, list(tau)) for t, tau in torque.segments], "t_end": 0.1,
                     "dt_out": 0.01}, [{}])
    assert a["x"][0] == b["x"][0] and a["error"][0] is None
    c = naxle.sweep("paper-case2", [{"t_end": 0.1, "solver.dt_out": 0.01}])
    assert c["error"][0] is None
    with pytest.raises(naxle.ConfigError, match="callable"):
        naxle.sweep({**BASE, "torque": lambda t, q, v: [0.0] * 4}, [{}])
    with pytest.raises(naxle.ConfigError, match="unknown key"):
        naxle.sweep({**BASE, "speed": 1}, [{}])


@pytest.fixture(scope="module")
def dask_client() -> Iterator[Any]:
    distributed = pytest.importorskip("dask.distributed")
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                       dashboard_address=None)
    try:
        client = distributed.Client(cluster, timeout="60s")
        try:
            client.wait_for_workers(2, timeout=120)
            yield client
        finally:
            client.close()
    finally:
        cluster.close()


def test_dask_local_cluster_gives_identical_results(local: naxle.SweepResult,
                                                    dask_client: Any) -> None:
    r = naxle.sweep(BASE, variations(), executor=dask_client)
    assert_same_results(local, r)
    # An invalid run is an error row on the cluster too.
    bad = naxle.sweep(BASE, [{"robot.body.mass": -2.0}, {"robot.body.mass": 9.0}],
                      executor=dask_client, chunk_size=1)
    assert "body.mass" in bad["error"][0] and bad["error"][1] is None
