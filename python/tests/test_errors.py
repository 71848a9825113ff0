"""Bad inputs raise the documented exceptions with clear messages."""

import numpy as np
import pytest

import naxle


def test_hierarchy() -> None:
    assert issubclass(naxle.NaxleError, Exception)
    assert issubclass(naxle.ConfigError, naxle.NaxleError)
    assert issubclass(naxle.ConfigError, ValueError)
    assert issubclass(naxle.NumericalError, naxle.NaxleError)
    assert issubclass(naxle.SolverError, naxle.NaxleError)
    assert issubclass(naxle.SolverError, RuntimeError)
    for cls in (naxle.StepSizeTooSmall, naxle.TooManySteps, naxle.NonFinite):
        assert issubclass(cls, naxle.SolverError)
    assert naxle.ConfigError.__module__ == "naxle._naxle"


@pytest.mark.parametrize(
    "method, args, what, expected, got",
    [
        ("forward_dynamics", lambda r, s: ([0.0] * 3, np.zeros(r.nv), np.zeros(4), s), "q", 26, 3),
        ("forward_dynamics", lambda r, s: (r.equilibrium(), np.zeros(5), np.zeros(4), s), "v", 18, 5),
        ("forward_dynamics", lambda r, s: (r.equilibrium(), np.zeros(r.nv), [1, 2], s), "tau", 4, 2),
        ("velocity", lambda r, s: (r.equilibrium(), np.zeros(19)), "v", 18, 19),
        ("mass_matrix", lambda r, s: (np.zeros(25),), "q", 26, 25),
        ("wheel_state", lambda r, s: (np.zeros(27), np.zeros(r.nv), s), "q", 26, 27),
    ],
)
def test_wrong_array_sizes(robot, gravel, method, args, what, expected, got) -> None:
    with pytest.raises(naxle.ConfigError, match=f"`{what}`: expected {expected}, got {got}"):
        getattr(robot, method)(*args(robot, gravel))


def test_wrong_sizes_in_simulate(robot, gravel) -> None:
    with pytest.raises(ValueError, match="`q0`: expected 26, got 4"):
        naxle.simulate(robot, gravel, "paper", 1.0, q0=np.zeros(4))
    with pytest.raises(ValueError, match="`v0`: expected 18, got 2"):
        naxle.simulate(robot, gravel, "paper", 1.0, v0=[0.0, 0.0])
    with pytest.raises(ValueError, match="expected 4, got 3"):
        naxle.simulate(robot, gravel, [(0.0, [1.0, 1.0, 1.0])], 1.0)
    with pytest.raises(ValueError, match="expected 6, got 4"):
        naxle.simulate(naxle.Robot("six_wheel"), gravel, naxle.TorqueSchedule.paper(4), 1.0)


def test_not_an_array(robot, gravel) -> None:
    with pytest.raises(naxle.ConfigError, match="`q` must be a 1-D array"):
        robot.velocity(np.zeros((2, 13)), np.zeros(robot.nv))
    with pytest.raises(ValueError, match="`q`"):
        robot.velocity(["a"] * 26, np.zeros(robot.nv))


def test_nan_in_state(robot, gravel) -> None:
    v = np.zeros(robot.nv)
    v[4] = np.nan
    with pytest.raises(naxle.ConfigError, match=r"non-finite value in `v` at index 4: NaN"):
        robot.forward_dynamics(robot.equilibrium(), v, np.zeros(4), gravel)
    q = robot.equilibrium()
    q[2] = np.inf
    with pytest.raises(ValueError, match="non-finite value in `q0` at index 2"):
        naxle.simulate(robot, gravel, "paper", 1.0, q0=q)


def test_unknown_presets_list_the_allowed_names() -> None:
    with pytest.raises(naxle.ConfigError) as info:
        naxle.Surface("mud")
    msg = str(info.value)
    assert "mud" in msg
    for name in naxle.Surface.presets():
        assert name in msg
    with pytest.raises(ValueError, match="paper, paper_rigid, six_wheel"):
        naxle.Robot("tank")
    with pytest.raises(ValueError, match="paper-case1, paper-case2, paper-case3, paper-case4"):
        naxle.scenario("paper-case9")
    with pytest.raises(ValueError, match="unknown torque preset `step`; expected one of: paper"):
        naxle.simulate(naxle.Robot(), "ice", "step", 1.0)
    with pytest.raises(ValueError, match="unknown method `euler`; expected one of: rk45, rk4"):
        naxle.simulate(naxle.Robot(), "ice", "paper", 1.0, method="euler")


def test_negative_mass() -> None:
    config = naxle.Robot().to_dict()
    config["body"]["mass"] = -1.0
    with pytest.raises(naxle.ConfigError, match=r"body\.mass"):
        naxle.Robot(config)


def test_unknown_key() -> None:
    config = naxle.Robot().to_dict()
    config["wheel"]["colour"] = "red"
    with pytest.raises(naxle.ConfigError, match="unknown field `colour`"):
        naxle.Robot(config)
    with pytest.raises(naxle.ConfigError, match="unknown field `grip`"):
        naxle.Surface({"preset": "ice", "grip": 1.0})


def test_bad_solver_settings(robot, gravel) -> None:
    with pytest.raises(ValueError, match="t_end"):
        naxle.simulate(robot, gravel, "paper", -1.0)
    with pytest.raises(ValueError, match="rtol"):
        naxle.simulate(robot, gravel, "paper", 1.0, rtol=0.0)


def test_controller_errors(robot, gravel) -> None:
    with pytest.raises(naxle.ConfigError, match="control_period"):
        naxle.simulate(robot, gravel, lambda t, q, v: np.zeros(4), 1.0)
    with pytest.raises(naxle.ConfigError, match="control_period"):
        naxle.simulate(robot, gravel, "paper", 1.0, control_period=0.01)
    with pytest.raises(
        naxle.ConfigError, match=r"wrong size of `controller torques` at t = 0: expected 4, got 3"
    ):
        naxle.simulate(robot, gravel, lambda t, q, v: np.zeros(3), 1.0, control_period=0.01)

    class Boom(Exception):
        pass

    def late_failure(t, q, v):
        if t > 0.05:
            raise Boom(f"boom at {t}")
        return np.ones(4)

    with pytest.raises(Boom, match="boom at 0.06"):
        naxle.simulate(robot, gravel, late_failure, 1.0, control_period=0.01)
    with pytest.raises(KeyError):
        naxle.simulate(robot, gravel, lambda t, q, v: {}["x"], 1.0, control_period=0.01)
    results = naxle.simulate_many(
        [dict(robot=robot, surface=gravel, torque=late_failure, t_end=1.0, control_period=0.01)],
        return_exceptions=True,
    )
    assert isinstance(results[0], Boom)


def test_nan_from_controller(robot, gravel) -> None:
    with pytest.raises(naxle.ConfigError, match="non-finite value in `controller torques"):
        naxle.simulate(robot, gravel, lambda t, q, v: [np.nan] * 4, 1.0, control_period=0.01)


def test_bad_jobs(robot, gravel) -> None:
    job = dict(robot=robot, surface=gravel, torque="paper", t_end=0.1)
    with pytest.raises(naxle.ConfigError, match=r"jobs\[1\]: unknown key `tend`"):
        naxle.simulate_many([job, dict(job, tend=1.0)])
    with pytest.raises(naxle.ConfigError, match=r"jobs\[0\]: missing key `t_end`"):
        naxle.simulate_many([dict(robot=robot, surface=gravel, torque="paper")])
    with pytest.raises(naxle.ConfigError, match="threads"):
        naxle.simulate_many([job], threads=0)


def test_bad_files(tmp_path) -> None:
    with pytest.raises(FileNotFoundError):
        naxle.Robot.from_toml(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("axles = [0.2, \n")
    with pytest.raises(naxle.ConfigError, match="cannot parse TOML"):
        naxle.Robot.from_toml(bad)


def test_recording_errors_keep_the_os_error(tmp_path) -> None:
    import errno
    import os

    robot, surface, torque, _ = naxle.scenario("paper-case1")
    traj = naxle.simulate(robot, surface, torque, 0.01, dt_out=0.01)
    (tmp_path / "file").write_text("")
    cases = [
        (tmp_path / "no_such_dir" / "x.mcap", errno.ENOENT, "No such file or directory"),
        (tmp_path / "file" / "x.mcap", errno.ENOTDIR, "Not a directory"),
    ]
    if os.path.exists("/dev/full"):
        # Every write to /dev/full fails with ENOSPC (a device is written in place).
        cases.append(("/dev/full", errno.ENOSPC, "No space left on device"))
    for path, code, text in cases:
        with pytest.raises(naxle.RecordingError) as info:
            traj.to_mcap(path)
        e = info.value
        assert isinstance(e, OSError) and isinstance(e, naxle.NaxleError)
        assert e.errno == code, (path, e.errno, str(e))
        assert e.strerror == text, str(e)
        assert e.filename == str(path)
        assert text in str(e) and str(path) in str(e), str(e)
    assert sorted(os.listdir(tmp_path)) == ["file"], "no temporary file remains"
    if os.path.exists("/dev/full"):
        assert not os.path.isfile("/dev/full")
    with pytest.raises(naxle.RecordingError) as info:
        naxle.read_mcap(tmp_path / "missing.mcap")
    assert info.value.errno == errno.ENOENT and "missing.mcap" in str(info.value)
    # Not an OS error: no errno, the message names the file.
    garbage = tmp_path / "garbage.mcap"
    garbage.write_bytes(b"not an mcap file at all")
    with pytest.raises(naxle.RecordingError, match="garbage.mcap") as info:
        naxle.read_mcap(garbage)
    assert info.value.errno is None
