"""Motor limits (``motor.limits`` in a robot dict): on ice the wheels saturate near the no-load
speed instead of spinning up to thousands of rad/s, and the recorded torque is the delivered one."""

import numpy as np
import pytest

import naxle

STALL, NO_LOAD, POWER = 2.5, 300.0, 40.0


def limited(**limits: float) -> naxle.Robot:
    config = naxle.Robot("paper").to_dict()
    config["motor"]["limits"] = {"stall_torque": STALL, "no_load_speed": NO_LOAD, **limits}
    return naxle.Robot(config)


def motor_rates(robot: naxle.Robot, traj: naxle.Trajectory) -> np.ndarray:
    names = robot.v_names
    cols = [names.index(f"theta_m_dot_{j}") for j in range(robot.n_wheels)]
    return traj.v[:, cols]


def test_wheels_saturate_on_ice() -> None:
    free = naxle.Robot("paper")
    robot = limited()
    assert robot.to_dict()["motor"]["limits"]["stall_torque"] == STALL
    a = naxle.simulate(free, "ice", "paper", 3.0, dt_out=0.01)
    b = naxle.simulate(robot, "ice", "paper", 3.0, dt_out=0.01)
    assert a.error is None and b.error is None
    assert np.abs(motor_rates(free, a)).max() > 4000.0
    rates = motor_rates(robot, b)
    top = np.abs(rates).max()
    assert 0.8 * NO_LOAD < top <= NO_LOAD * 1.001
    # The delivered torque stays on the DC-motor envelope.
    tau = b.tau
    assert np.all(np.abs(tau) <= STALL)
    assert np.all(tau <= STALL * (1.0 - rates / NO_LOAD) + 1e-12)
    assert np.all(tau >= -STALL * (1.0 + rates / NO_LOAD) - 1e-12)


def test_power_limit_and_energy_balance() -> None:
    robot = limited(power_limit=POWER)
    traj = naxle.simulate(robot, "ice", "paper", 3.0, dt_out=0.01, rtol=1e-8, atol=1e-10)
    power = np.abs(traj.tau * motor_rates(robot, traj))
    assert power.max() <= POWER * (1.0 + 1e-12)
    assert power.max() > 0.99 * POWER
    e = traj.energy
    assert np.abs(e["balance_residual"]).max() <= 1e-6 * abs(e["input_work"][-1])


@pytest.mark.parametrize(
    "limits, field",
    [
        ({"stall_torque": 0.0, "no_load_speed": 1.0}, "motor.limits.stall_torque"),
        ({"stall_torque": 1.0, "no_load_speed": -1.0}, "motor.limits.no_load_speed"),
        ({"stall_torque": 1.0, "no_load_speed": 1.0, "power_limit": 0.0}, "motor.limits.power_limit"),
        ({"stall_torque": 1.0, "no_load_speed": 1.0, "volts": 12.0}, "volts"),
    ],
)
def test_bad_limits_name_the_field(limits: dict, field: str) -> None:
    config = naxle.Robot("paper").to_dict()
    config["motor"]["limits"] = limits
    with pytest.raises(naxle.ConfigError, match=field.replace(".", r"\.")):
        naxle.Robot(config)
