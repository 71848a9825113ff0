"""Surface patches (friction zones) from Python: the ``patches=`` keyword of ``simulate``,
``Robot``'s methods, ``Sim``, ``SimBatch``, ``simulate_many`` and ``Scenario.run``
(docs/terrain.md, "Surface patches")."""

from __future__ import annotations

import pickle
from typing import Any

import numpy as np
import pytest

import naxle

T_END = 0.5
DT_OUT = 0.01

# Covers everything the robot reaches in the tests.
HUGE_ICE = {
    "surface": "ice",
    "region": {"kind": "rectangle", "corners": [-100.0, -100.0, 100.0, 100.0]},
}
# The left side (y > 0; the robot heads +x) is icy.
LEFT_ICE = {
    "surface": "ice",
    "region": {"kind": "half_plane", "point": [0.0, 0.0], "normal": [0.0, 1.0]},
    "blend": 0.02,
}


def constant(robot: naxle.Robot, tau: float) -> list[tuple[float, list[float]]]:
    return [(0.0, [tau] * robot.n_wheels)]


def test_a_patch_over_the_whole_path_is_that_surface() -> None:
    robot = naxle.Robot()
    given = naxle.simulate(
        robot, "loose_gravel", "paper", T_END, patches=[HUGE_ICE], dt_out=DT_OUT
    )
    ice = naxle.simulate(robot, "ice", "paper", T_END, dt_out=DT_OUT)
    assert np.array_equal(given.q, ice.q)
    assert np.array_equal(given.v, ice.v)
    # The surface under every wheel is the patch's (index 1), on ice alone the base (0).
    assert np.all(given.wheels["surface"] == 1)
    assert np.all(ice.wheels["surface"] == 0)
    assert given.surface_labels == ["loose_gravel", "ice"]
    assert ice.surface_labels == ["ice"]
    # One dict is one patch.
    single = naxle.simulate(robot, "loose_gravel", "paper", T_END, patches=HUGE_ICE, dt_out=DT_OUT)
    assert np.array_equal(single.q, ice.q)


def test_split_mu_turns_towards_the_icy_side() -> None:
    robot = naxle.Robot()
    traj = naxle.simulate(
        robot, "dry_asphalt", constant(robot, 0.3), 1.0, patches=[LEFT_ICE], dt_out=DT_OUT
    )
    yaw = traj.q[:, traj.q_names.index("yaw")]
    assert yaw[-1] > 1e-3, yaw[-1]
    assert traj.q[-1, 0] > 0.01  # it went forward
    # Even wheels are on the right (y < 0: asphalt, index 0), odd on the left (ice, index 1).
    surface = traj.wheels["surface"]
    assert surface.shape == (len(traj), robot.n_wheels)
    assert np.all(surface[:, 0::2] == 0)
    assert np.all(surface[:, 1::2] == 1)
    assert traj.surface_labels == ["dry_asphalt", "ice"]
    # Without the patch it goes straight.
    plain = naxle.simulate(robot, "dry_asphalt", constant(robot, 0.3), 1.0, dt_out=DT_OUT)
    assert abs(plain.q[-1, plain.q_names.index("yaw")]) < 1e-6


def test_the_robot_methods_take_patches() -> None:
    robot = naxle.Robot()
    q = robot.equilibrium()
    v = np.zeros(robot.nv)
    v[0] = 0.2
    tau = np.full(robot.n_wheels, 0.3)
    for name, args in [
        ("forward_dynamics", (q, v, tau)),
        ("linearize", (q, v, tau)),
        ("power", (q, v, tau)),
        ("power_terms", (q, v, tau)),
        ("wheel_state", (q, v)),
    ]:
        method = getattr(robot, name)
        with_patch = method(*args, "loose_gravel", patches=[HUGE_ICE])
        ice = method(*args, "ice")
        if isinstance(ice, dict):
            for key in ice:
                if key != "surface":
                    assert np.array_equal(with_patch[key], ice[key]), (name, key)
        elif isinstance(ice, tuple):
            for a, b in zip(with_patch, ice):
                assert np.array_equal(a, b), name
        else:
            assert np.array_equal(with_patch, ice), name
    assert not np.array_equal(
        robot.forward_dynamics(q, v, tau, "loose_gravel"), robot.forward_dynamics(q, v, tau, "ice")
    )
    state = robot.wheel_state(q, v, "dry_asphalt", patches=LEFT_ICE)
    np.testing.assert_array_equal(state["surface"], [0.0, 1.0, 0.0, 1.0])
    # None and [] are no patches.
    np.testing.assert_array_equal(
        robot.forward_dynamics(q, v, tau, "ice", None, patches=[]),
        robot.forward_dynamics(q, v, tau, "ice"),
    )


def test_numpy_arrays_inside_patches() -> None:
    robot = naxle.Robot()
    square = {
        "surface": "ice",
        "region": {
            "kind": "polygon",
            "points": np.array([[-50.0, -50.0], [50.0, -50.0], [50.0, 50.0], [-50.0, 50.0]]),
        },
        "blend": np.float64(0.05),
    }
    grid = {
        "region": {
            "kind": "grid",
            "origin": np.array([-50.0, -50.0]),
            "spacing": np.array([50.0, 50.0]),
            "surfaces": ["loose_gravel", "ice"],
            "index": np.array([[1, 1], [1, 1]], dtype=np.int64),
        },
    }
    ice = naxle.simulate(robot, "ice", "paper", 0.2, dt_out=DT_OUT)
    for patch in (square, grid):
        traj = naxle.simulate(robot, "dry_asphalt", "paper", 0.2, patches=[patch], dt_out=DT_OUT)
        assert np.array_equal(traj.q, ice.q)
        # The configuration comes back as plain lists.
        back = traj.patches
        assert isinstance(back, list) and len(back) == 1
        assert naxle.simulate(robot, "dry_asphalt", "paper", 0.2, patches=back, dt_out=DT_OUT) \
            .q.tolist() == traj.q.tolist()
    # A grid's surfaces are labelled in order after the base.
    traj = naxle.simulate(robot, "dry_asphalt", "paper", 0.05, patches=[grid])
    assert traj.surface_labels == ["dry_asphalt", "loose_gravel", "ice"]
    assert np.all(traj.wheels["surface"] == 2)


def bad(**changes: Any) -> dict[str, Any]:
    patch: dict[str, Any] = {
        "surface": "ice",
        "region": {"kind": "circle", "center": [0.0, 0.0], "radius": 1.0},
    }
    for key, value in changes.items():
        if key.startswith("region_"):
            patch["region"] = dict(patch["region"], **{key[len("region_"):]: value})
        else:
            patch[key] = value
    return patch


@pytest.mark.parametrize(
    ("patches", "field"),
    [
        ([bad(surface="lava")], "patches[0].surface"),
        ([bad(), bad(surface="lava")], "patches[1].surface"),
        (
            [{"surface": "ice", "region": {"kind": "polygon", "points": [[0, 0], [1, 1], [2, 2]]}}],
            "patches[0].region.points",
        ),
        ([bad(blend=-0.1)], "patches[0].blend"),
        ([bad(region_radius=-1.0)], "patches[0].region.radius"),
        ([bad(region_radius=float("nan"))], "patches[0].region.radius"),
        ([bad(region_radius="big")], "patches[0].region.radius"),
        ([bad(region_kind="hexagon")], "patches[0].region"),
        ([bad(colour="red")], "patches[0].colour"),
        (
            [
                {
                    "region": {
                        "kind": "grid",
                        "spacing": [1.0, 1.0],
                        "surfaces": ["ice"],
                        "index": np.array([[0, 1]]),
                    }
                }
            ],
            "patches[0].region.index[0][1]",
        ),
        ([{"region": {"kind": "circle", "center": [0, 0], "radius": 1}}], "patches[0].surface"),
        ([bad(region_center={1, 2})], "patches[0].region.center"),
        (5, "`patches`"),
        ("ice", "`patches`"),
        ([5], "patches[0]"),
    ],
)
def test_bad_patches_name_the_field(patches: Any, field: str) -> None:
    robot = naxle.Robot()
    with pytest.raises(naxle.ConfigError, match=field.replace("[", r"\[").replace("]", r"\]")):
        naxle.simulate(robot, "loose_gravel", "paper", 0.1, patches=patches)
    # The same conversion everywhere.
    q = robot.equilibrium()
    with pytest.raises(naxle.ConfigError):
        robot.forward_dynamics(q, np.zeros(robot.nv), np.zeros(4), "ice", patches=patches)
    with pytest.raises(naxle.ConfigError):
        naxle.Sim(robot, "ice", patches=patches, dt=0.01)
    with pytest.raises(naxle.ConfigError):
        naxle.SimBatch(robot, 2, "ice", patches=patches, dt=0.01)


def test_too_many_patches_and_deep_nesting() -> None:
    robot = naxle.Robot()
    with pytest.raises(naxle.ConfigError, match="at most"):
        naxle.simulate(robot, "ice", "paper", 0.1, patches=[bad()] * 100_000)
    deep: Any = [0.0, 0.0]
    for _ in range(200):
        deep = [deep]
    with pytest.raises(naxle.ConfigError, match="nested deeper"):
        naxle.simulate(robot, "ice", "paper", 0.1, patches=[bad(region_center=deep)])
    cycle: list[Any] = []
    cycle.append(cycle)
    with pytest.raises(naxle.ConfigError):
        naxle.simulate(robot, "ice", "paper", 0.1, patches=cycle)


def test_sim_and_sim_batch_take_patches() -> None:
    robot = naxle.Robot()
    dt = 0.02
    tau = np.full(robot.n_wheels, 0.3)
    traj = naxle.simulate(
        robot, "dry_asphalt", [(0.0, tau)], dt, patches=[LEFT_ICE], dt_out=dt
    )
    sim = naxle.Sim(robot, "dry_asphalt", patches=[LEFT_ICE], dt=dt)
    q, v = sim.step(tau)
    np.testing.assert_allclose(q, traj.q[-1], rtol=0, atol=1e-10)
    np.testing.assert_allclose(v, traj.v[-1], rtol=0, atol=1e-10)
    plain = naxle.Sim(robot, "dry_asphalt", dt=dt)
    assert not np.allclose(plain.step(tau)[1], v, rtol=0, atol=1e-10)
    batch = naxle.SimBatch(robot, 3, "dry_asphalt", patches=LEFT_ICE, dt=dt, threads=1)
    qb, vb = batch.step(tau)
    for k in range(3):
        np.testing.assert_array_equal(qb[k], q)
        np.testing.assert_array_equal(vb[k], v)


def test_simulate_many_and_scenario_run_take_patches() -> None:
    robot = naxle.Robot()
    job = {"robot": robot, "surface": "loose_gravel", "torque": "paper", "t_end": 0.2,
           "patches": [HUGE_ICE]}
    [many] = naxle.simulate_many([job], threads=1)
    ice = naxle.simulate(robot, "ice", "paper", 0.2)
    assert np.array_equal(many.q, ice.q)
    with pytest.raises(naxle.ConfigError, match=r"patches\[0\]\.blend") as e:
        naxle.simulate_many([dict(job, patches=[bad(blend=-1.0)])])
    assert e.value.job_index == 0  # type: ignore[attr-defined]
    sc = naxle.scenario("paper-case1")
    assert sc.patches == [] and sc.options["patches"] == []
    with_patch = sc.run(t_end=0.2, patches=[HUGE_ICE])
    assert with_patch.patches[0]["surface"] == "ice"
    plain = sc.run(t_end=0.2)
    again = naxle.simulate(sc.robot, "ice", sc.torque, 0.2, **dict(sc.options, patches=None))
    assert np.array_equal(with_patch.q, again.q)
    assert not np.array_equal(plain.q, with_patch.q)


def test_patches_round_trip() -> None:
    robot = naxle.Robot()
    patches = [
        HUGE_ICE,
        LEFT_ICE,
        {"surface": {"preset": "ice", "rolling_resistance": 0.02},
         "region": {"kind": "rectangle", "corners": [1, -1, 2, 1], "angle_deg": 30}, "blend": 0},
    ]
    traj = naxle.simulate(robot, "dry_asphalt", "paper", 0.05, patches=patches)
    back = traj.patches
    assert len(back) == 3
    assert back[0]["blend"] == 0.05 and back[0]["region"]["angle_deg"] == 0.0
    assert back[1]["region"] == LEFT_ICE["region"]
    assert back[2]["blend"] == 0.0 and back[2]["region"]["angle_deg"] == 30.0
    assert traj.surface_labels == ["dry_asphalt", "ice", "ice", "ice (modified)"]
    # The list pickles and feeds a run that is the same.
    restored = pickle.loads(pickle.dumps(back))
    assert restored == back
    again = naxle.simulate(robot, "dry_asphalt", "paper", 0.05, patches=restored)
    assert again.patches == back
    assert np.array_equal(again.q, traj.q)
    # No patches: an empty list.
    plain = naxle.simulate(robot, "ice", "paper", 0.05)
    assert plain.patches == [] and plain.surface_labels == ["ice"]


def test_sweep_base_takes_patches() -> None:
    from naxle import _sweep

    config = _sweep.base_config(
        {"surface": "loose_gravel", "t_end": 0.1, "patches": HUGE_ICE}
    )
    assert config["surface_patch"] == [HUGE_ICE]
    with pytest.raises(naxle.ConfigError, match="patches"):
        _sweep.base_config({"surface": "ice", "t_end": 0.1, "patches": 5})
    # A sweep runs them (the scenario file's `surface_patch` tables, paths into them too).
    base = {"surface": "dry_asphalt", "torque": [(0.0, [0.3] * 4)], "t_end": 0.5}
    split = naxle.sweep(dict(base, patches=[LEFT_ICE]), [{}, {"surface_patch.0.blend": 0.1}])
    straight = naxle.sweep(base, [{}])
    assert np.all(split["yaw"] > 1e-3)
    assert abs(straight["yaw"][0]) < 1e-6


def test_the_split_mu_preset_carries_its_patches() -> None:
    sc = naxle.scenario("split-mu")
    assert sc.patches == [
        {"surface": "ice", "blend": 0.05,
         "region": {"kind": "half_plane", "point": [0.0, 0.0], "normal": [0.0, 1.0]}}
    ]
    assert sc.options["patches"] == sc.patches
    traj = sc.run(t_end=0.3)
    assert traj.patches == sc.patches
    assert traj.q[-1, traj.q_names.index("yaw")] > 0
    surface = traj.wheels["surface"]
    assert np.all(surface[:, 0::2] == 0) and np.all(surface[:, 1::2] == 1)
    # The same run through simulate with the scenario's options; without the patches it goes
    # straight.
    again = naxle.simulate(sc.robot, sc.surface, sc.torque, 0.3, **sc.options)
    assert np.array_equal(again.q, traj.q)
    straight = sc.run(t_end=0.3, patches=None)
    assert abs(straight.q[-1, straight.q_names.index("yaw")]) < 1e-6
