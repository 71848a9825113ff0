"""Terrain (MODEL.md v2 §3.1) through Python: the Terrain class, terrain= everywhere a surface
goes, the terrain scenario presets, and errors naming the field."""

import json
import pathlib
import pickle

import numpy as np
import pytest

import naxle

SHARED = pathlib.Path(__file__).resolve().parents[3] / "shared" / "vectors"
LOCAL = pathlib.Path(__file__).resolve().parents[2] / "crates" / "naxle-core" / "tests" / "data"


def vectors_v2():
    for d in (SHARED, LOCAL):
        p = d / "paper_robot_v2.json"
        if p.exists():
            return json.loads(p.read_text())
    pytest.fail("paper_robot_v2.json not found")


def close(got, want, what):
    got, want = np.asarray(got, float), np.asarray(want, float)
    assert got.shape == want.shape, what
    tol = 1e-9 * np.maximum(np.abs(want), 1.0)
    assert np.all(np.abs(got - want) <= tol), f"{what}: {got} vs {want}"


def test_v2_reference_vectors_through_python():
    records = vectors_v2()
    assert len(records) == 12
    for i, rec in enumerate(records):
        robot = naxle.Robot(rec["robot"])
        terrain = naxle.Terrain(rec["terrain"])
        surface = rec["surface"]
        q, v, tau = rec["q"], rec["v"], rec["tau"]
        close(robot.forward_dynamics(q, v, tau, surface, terrain), rec["vdot"], f"{i} vdot")
        close(robot.velocity(q, v), rec["qdot"], f"{i} qdot")
        e = robot.energy(q, v, terrain)
        close([e["kinetic"], e["potential"], e["dissipation"]],
              [rec["kinetic"], rec["potential"], rec["dissipation"]], f"{i} energy")
        close(robot.power(q, v, tau, surface, terrain=terrain), rec["power"], f"{i} power")
        w = robot.wheel_state(q, v, surface, terrain)
        for key in ("slip_ratio", "slip_angle", "normal_load", "force_x", "force_y",
                    "rolling_moment"):
            close(w[key], rec["wheels"][key], f"{i} {key}")
        # A terrain given as plain dicts works the same as a Terrain.
        close(robot.forward_dynamics(q, v, tau, surface, rec["terrain"]), rec["vdot"], f"{i}")
    rest = records[7]
    q = naxle.Robot(rest["robot"]).equilibrium(
        rest["q"][0], rest["q"][1], rest["q"][5], terrain=rest["terrain"])
    close(q, rest["q"], "rest state on the terrain")


def test_terrain_height_and_gradient_are_vectorised():
    t = naxle.Terrain([{"kind": "waves", "amplitude": 0.01, "wavelength": 0.5},
                       {"kind": "plane", "slope": [0.1, -0.05], "height": 0.2}])
    x = np.linspace(-1, 1, 7)
    y = np.linspace(0, 2, 5)[:, None]
    h = t.height(x, y)
    assert h.shape == (5, 7)
    want = 0.01 * np.sin(2 * np.pi * x / 0.5) + 0.2 + 0.1 * x - 0.05 * y
    assert np.allclose(h, want, atol=1e-15)
    gx, gy = t.gradient(x, y)
    assert np.allclose(gx, 0.01 * 2 * np.pi / 0.5 * np.cos(2 * np.pi * x / 0.5) + 0.1 + 0 * y)
    assert np.allclose(gy, -0.05)
    assert isinstance(t.height(0.3, 0.4), float)
    assert t.height(0.3, 0.4) == pytest.approx(
        0.01 * np.sin(2 * np.pi * 0.3 / 0.5) + 0.2 + 0.03 - 0.02, abs=1e-15)
    with pytest.raises(naxle.ConfigError, match="broadcast"):
        t.height(np.zeros(3), np.zeros(4))
    assert not t.is_flat and len(t) == 2
    assert naxle.Terrain().is_flat and naxle.Terrain(None) == naxle.Terrain([])
    assert pickle.loads(pickle.dumps(t)) == t
    assert t.config[0]["kind"] == "waves"
    assert {k for k, _ in naxle.Terrain.kinds()} == {"flat", "plane", "waves", "ridge", "bump",
                                                      "grid"}


def test_grid_from_numpy_reproduces_a_plane():
    xs, ys = np.arange(6) * 0.5 - 1.0, np.arange(4) * 0.25 + 2.0
    heights = 0.1 + 0.03 * xs[None, :] - 0.07 * ys[:, None]
    g = naxle.Terrain.grid(heights, origin=(-1.0, 2.0), spacing=(0.5, 0.25))
    px, py = np.random.default_rng(1).uniform([-1, 2], [1.5, 2.75], size=(50, 2)).T
    assert np.allclose(g.height(px, py), 0.1 + 0.03 * px - 0.07 * py, atol=1e-14)
    gx, gy = g.gradient(px, py)
    assert np.allclose(gx, 0.03) and np.allclose(gy, -0.07)
    assert pickle.loads(pickle.dumps(g)) == g


def test_grid_files(tmp_path):
    heights = np.arange(12, dtype=float).reshape(3, 4) * 0.01
    np.save(tmp_path / "h.npy", heights)
    np.savetxt(tmp_path / "h.csv", heights, delimiter=",")
    spec = {"kind": "grid", "origin": [0, 0], "spacing": [1, 1]}
    a = naxle.Terrain({**spec, "file": str(tmp_path / "h.npy")})
    b = naxle.Terrain({**spec, "file": str(tmp_path / "h.csv")})
    c = naxle.Terrain.grid(heights)
    for t in (a, b):
        assert t.height(2.0, 1.0) == pytest.approx(c.height(2.0, 1.0), abs=1e-15)
    np.save(tmp_path / "bad.npy", np.zeros(5))
    with pytest.raises(naxle.ConfigError, match=r"terrain\[0\]\.file.*2-D"):
        naxle.Terrain({**spec, "file": str(tmp_path / "bad.npy")})


@pytest.mark.parametrize(
    "spec, field",
    [
        ({"kind": "hill"}, "terrain[0]"),
        ([{"kind": "flat"}, {"kind": "waves", "amplitude": 0.1, "wavelength": 0}],
         "terrain[1].wavelength"),
        ({"kind": "ridge", "position": 0, "width": -1, "height": 0.1}, "terrain[0].width"),
        ({"kind": "bump", "center": [0, 0], "radius": 0, "height": 0.1}, "terrain[0].radius"),
        ({"kind": "grid", "spacing": [1, 0], "heights": [[0, 0], [0, 0]]},
         "terrain[0].spacing[1]"),
        ({"kind": "grid", "spacing": [1, 1], "heights": [[0, 0], [0]]}, "terrain[0].heights[1]"),
        ({"kind": "grid", "spacing": [1, 1], "heights": [[0, 0]]}, "terrain[0].heights"),
        ({"kind": "grid", "spacing": [1, 1], "heights": [[0, float("nan")], [0, 0]]},
         "terrain[0].heights"),
        ({"kind": "grid", "spacing": [1, 1], "file": "/nonexistent/h.csv"}, "terrain[0].file"),
    ],
)
def test_bad_terrain_names_the_field(spec, field):
    with pytest.raises(naxle.ConfigError) as e:
        naxle.Terrain(spec)
    assert field in str(e.value)


def test_bad_terrain_types_and_rigid_robots():
    with pytest.raises(naxle.ConfigError, match="terrain"):
        naxle.Terrain("bumpy")
    with pytest.raises(naxle.ConfigError):
        naxle.Terrain.grid(np.zeros((1, 5)))
    with pytest.raises(naxle.ConfigError):
        naxle.Terrain.grid(np.zeros((3, 3)), spacing=(1.0,))
    rigid = naxle.Robot("paper_rigid")
    slope = {"kind": "plane", "slope": [0.1, 0.0]}
    with pytest.raises(naxle.ConfigError, match="rigid"):
        naxle.simulate(rigid, "ice", "paper", 0.1, terrain=slope)
    with pytest.raises(naxle.ConfigError, match="rigid"):
        rigid.equilibrium(terrain=slope)
    q = rigid.equilibrium()
    with pytest.raises(naxle.ConfigError, match="rigid"):
        rigid.forward_dynamics(q, np.zeros(rigid.nv), np.zeros(4), "ice", slope)


def test_scenario_unpacks_and_runs_with_its_terrain():
    robot, surface, torque, t_end = naxle.scenario("paper-case1")
    assert t_end == 4.0 and isinstance(robot, naxle.Robot)
    sc = naxle.scenario("ridge")
    assert len(sc) == 4 and sc[3] == sc.t_end and sc[-1] == sc.t_end
    assert not sc.terrain.is_flat and sc.options["dt_out"] == 0.002
    assert {"ridge", "grade", "washboard", "uneven-turn"} <= set(naxle.scenarios())
    traj = sc.run(t_end=1.5)
    assert traj.t[-1] == pytest.approx(1.5) and traj.terrain == sc.terrain
    # The robot reached the ridge (x = 1 m) and climbed it: z rose, the loads moved.
    assert traj.q[:, 0].max() > 1.0
    assert np.ptp(traj.q[:, 2]) > 5e-3
    assert np.ptp(traj.wheels["normal_load"]) > 5.0
    assert traj.wheels["terrain_height"].max() > 0.02
    # The same run through simulate with the scenario's options.
    again = naxle.simulate(sc.robot, sc.surface, sc.torque, 1.5, **sc.options)
    assert np.array_equal(again.q, traj.q)
    # Unpacking alone drops the terrain: the flat run differs.
    flat = naxle.simulate(sc[0], sc[1], sc[2], 1.5, dt_out=0.002)
    assert np.ptp(flat.q[:, 2]) < np.ptp(traj.q[:, 2])


def test_energy_balance_on_terrain_and_simulate_many():
    robot = naxle.Robot("paper_stiff")
    terrain = naxle.Terrain([{"kind": "waves", "amplitude": 0.004, "wavelength": 0.3},
                             {"kind": "bump", "center": [0.4, 0.1], "radius": 0.2,
                              "height": 0.01}])
    torque = [(0.0, [0.3, 0.35, 0.3, 0.35])]
    traj = naxle.simulate(robot, "dry_asphalt", torque, 1.0, terrain=terrain, rtol=1e-8,
                          atol=1e-11)
    assert np.abs(traj.energy["balance_residual"]).max() < 1e-5
    assert np.abs(traj.wheels["terrain_height"]).max() > 1e-3
    runs = naxle.simulate_many([
        {"robot": robot, "surface": "dry_asphalt", "torque": torque, "t_end": 1.0,
         "terrain": terrain, "rtol": 1e-8, "atol": 1e-11},
        {"robot": robot, "surface": "dry_asphalt", "torque": torque, "t_end": 1.0},
    ])
    assert np.array_equal(runs[0].q, traj.q)
    assert not np.array_equal(runs[1].q[:, 2], runs[0].q[:, 2])


def test_sweep_over_terrain_fields():
    sc = naxle.scenario("ridge")
    assert naxle._naxle._scenario_config("ridge")["terrain"][0]["kind"] == "ridge"
    base = {"robot": sc.robot, "surface": sc.surface, "torque": sc.torque, "t_end": 1.5,
            "terrain": sc.terrain, "dt_out": 0.01}
    rows = naxle.sweep(base, naxle.grid(**{"terrain.0.height": [0.0, 0.03]}))
    assert rows.n_rows == 2
    assert list(rows["error"]) == [None, None]
    assert list(rows["terrain.0.height"]) == [0.0, 0.03]
    # A 3 cm ridge leaves the robot behind the run over a zero-height one.
    assert rows["x"][1] < rows["x"][0]
    bad = naxle.sweep(base, naxle.grid(**{"terrain.0.width": [-1.0]}))
    assert "terrain[0].width" in bad["error"][0]


def test_mcap_records_the_terrain(tmp_path):
    sc = naxle.scenario("ridge")
    traj = sc.run(t_end=0.5)
    path = tmp_path / "ridge.mcap"
    traj.to_mcap(path)
    rec = naxle.read_mcap(path)
    assert np.array_equal(rec.q, traj.q)
    assert np.allclose(rec.wheels["terrain_height"], traj.wheels["terrain_height"])
    meta = rec.metadata
    assert str(meta.get("model_version")) == "2"
    assert meta.get("traction_point") == "contact"
