"""Simulated sensors from Python: the logs of ``simulate(..., sensors=)``, zero noise equal to
the truth, seeds, ``Sim.measurements`` and ``Sim.reset(seed=)``, and errors naming the field."""

import numpy as np
import pytest

import naxle

IDEAL = [
    {"kind": "imu", "name": "imu", "rate": 100.0, "position": [0.1, 0.0, 0.05]},
    {"kind": "encoders", "name": "enc", "rate": 100.0},
    {"kind": "motor_torque", "name": "tau", "rate": 50.0},
    {"kind": "gnss", "name": "gps", "rate": 10.0},
    {"kind": "odometry", "name": "odo", "encoders": "enc"},
]

NOISY = [
    {"kind": "imu", "name": "imu", "rate": 100.0, "accel_noise_density": 0.01,
     "gyro_noise_density": 0.001, "gyro_bias_random_walk": 0.001},
    {"kind": "gnss", "name": "gps", "rate": 10.0, "noise_horizontal": 0.5,
     "outages": [[0.25, 0.45]]},
]


def run(sensors, seed=0, t_end=1.0):
    return naxle.simulate(naxle.Robot("paper"), "loose_gravel", [(0.0, [0.8, 1.2, 0.8, 1.2])],
                          t_end, dt_out=0.01, sensors=sensors, seed=seed)


def test_logs_have_the_documented_shapes() -> None:
    logs = run(IDEAL).sensors
    assert list(logs) == ["imu", "enc", "tau", "gps", "odo"]
    widths = {"imu": {"accel": 3, "gyro": 3}, "enc": {"ticks": 4, "angle": 4},
              "tau": {"torque": 4}, "gps": {"position": 3, "valid": 1},
              "odo": {"pose": 3, "twist": 2}}
    counts = {"imu": 101, "enc": 101, "tau": 51, "gps": 11, "odo": 101}
    for name, channels in widths.items():
        log = logs[name]
        k = counts[name]
        assert log["t"].shape == (k,)
        assert set(log) == {"t", "truth", *channels}
        for channel, w in channels.items():
            assert log[channel].shape == (k, w)
            assert log["truth"][channel].shape == (k, w)
    np.testing.assert_allclose(logs["gps"]["t"], np.arange(11) * 0.1, atol=1e-12)
    # No sensors: an empty dict.
    assert run(None).sensors == {}


def test_zero_noise_is_the_truth() -> None:
    logs = run(IDEAL).sensors
    for name in ["imu", "enc", "tau", "gps"]:
        for channel, truth in logs[name]["truth"].items():
            np.testing.assert_array_equal(logs[name][channel], truth, err_msg=f"{name}.{channel}")
    # At rest at t = 0 the accelerometer reads +g along body z.
    assert logs["imu"]["truth"]["accel"][0, 2] == pytest.approx(9.81, rel=1e-3)


def test_seeds_reproduce_the_streams() -> None:
    a, b, c = run(NOISY, seed=1).sensors, run(NOISY, seed=1).sensors, run(NOISY, seed=2).sensors
    np.testing.assert_array_equal(a["imu"]["gyro"], b["imu"]["gyro"])
    assert not np.array_equal(a["imu"]["gyro"], c["imu"]["gyro"])
    np.testing.assert_array_equal(a["imu"]["truth"]["gyro"], c["imu"]["truth"]["gyro"])
    gps = a["gps"]
    out = (gps["t"] >= 0.25) & (gps["t"] < 0.45)
    assert out.sum() == 2
    np.testing.assert_array_equal(gps["valid"][:, 0], np.where(out, 0.0, 1.0))
    assert np.isnan(gps["position"][out]).all() and not np.isnan(gps["position"][~out]).any()


def test_sim_measurements_and_reset_seed() -> None:
    sim = naxle.Sim(naxle.Robot("paper"), "loose_gravel", dt=0.01, sensors=NOISY, seed=3)
    m = sim.measurements
    assert m["imu"]["t"] == 0.0 and m["imu"]["gyro"].shape == (3,)
    assert m["imu"]["truth"]["accel"].shape == (3,)
    assert m["gps"]["valid"].shape == (1,)

    def record():
        out = []
        for _ in range(10):
            sim.step([1.0] * 4)
            out.append(sim.measurements["imu"]["gyro"])
        return np.array(out)

    sim.reset(seed=7)
    first = record()
    sim.reset()
    continued = record()
    sim.reset(seed=7)
    again = record()
    np.testing.assert_array_equal(first, again)
    assert not np.array_equal(first, continued)
    # The 10 Hz GNSS has measured at t = 0.1 last after 10 steps of 10 ms.
    assert sim.measurements["gps"]["t"] == pytest.approx(0.1)
    assert naxle.Sim(naxle.Robot("paper"), "ice", dt=0.01).measurements == {}


@pytest.mark.parametrize(
    ("sensors", "field"),
    [
        ([{"kind": "imu", "name": "a", "rate": 0.0}], "sensors[0].rate"),
        ([{"kind": "imu", "name": "a", "rate": 1.0},
          {"kind": "gnss", "name": "b", "rate": 1.0, "noise_vertical": -1.0}],
         "sensors[1].noise_vertical"),
        ([{"kind": "odometry", "name": "o", "encoders": "x"}], "sensors[0].encoders"),
        ([{"kind": "imu", "name": "a", "rate": 1.0, "bogus": 1.0}], "sensors[0]"),
        ([{"kind": "imu", "name": "a", "rate": 300.0}], "sensors[0].rate"),
    ],
)
def test_bad_sensors_raise_config_error_naming_the_field(sensors, field) -> None:
    with pytest.raises(naxle.ConfigError, match=field.replace("[", r"\[").replace("]", r"\]")):
        run(sensors, t_end=0.1)
    with pytest.raises(naxle.ConfigError, match=field.replace("[", r"\[").replace("]", r"\]")):
        naxle.Sim(naxle.Robot("paper"), "loose_gravel", dt=0.01 if "300" not in str(sensors)
                  else 0.001, sensors=sensors)


def test_sim_batch_sensors_match_single_sims() -> None:
    robot = naxle.Robot("paper")
    batch = naxle.SimBatch(robot, 3, "loose_gravel", dt=0.01, sensors=NOISY, seed=5, threads=2)
    singles = [naxle.Sim(robot, "loose_gravel", dt=0.01, sensors=NOISY, seed=5 + i)
               for i in range(3)]
    for _ in range(5):
        batch.step([1.0] * 4)
        for sim in singles:
            sim.step([1.0] * 4)
    for i, sim in enumerate(singles):
        np.testing.assert_array_equal(batch.measurements[i]["imu"]["gyro"],
                                      sim.measurements["imu"]["gyro"])
    assert not np.array_equal(batch.measurements[0]["imu"]["gyro"],
                              batch.measurements[1]["imu"]["gyro"])
    batch.reset(seed=5)
    assert batch.measurements[2]["imu"]["t"] == 0.0
    with pytest.raises(naxle.ConfigError, match=r"sensors\[0\]\.rate"):
        naxle.SimBatch(robot, 2, "ice", dt=0.01, sensors=[{"kind": "imu", "name": "a",
                                                           "rate": -1.0}])
