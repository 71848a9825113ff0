"""Voltage-driven DC motors (``motor.dc`` in a robot dict): every input is an armature voltage —
a schedule, a Python callback, a drive controller, ``Sim.step`` — the robot settles at the rate
the DC-motor line predicts, the recorded torque is the delivered one, the energy audit balances
and bad values name the field."""

import numpy as np
import pytest

import naxle

KT, KE, R, G = 0.02, 0.02, 1.0, 10.0


def dc_robot(**extra: float) -> naxle.Robot:
    config = naxle.Robot("paper").to_dict()
    config["motor"]["dc"] = {
        "torque_constant": KT,
        "back_emf_constant": KE,
        "resistance": R,
        "gear_ratio": G,
        **extra,
    }
    return naxle.Robot(config)


def motor_rates(robot: naxle.Robot, traj: naxle.Trajectory) -> np.ndarray:
    names = robot.v_names
    cols = [names.index(f"theta_m_dot_{j}") for j in range(robot.n_wheels)]
    return traj.v[:, cols]


def predicted_rate(robot: naxle.Robot, u: float) -> float:
    """Mean rotor rate at constant voltage ``u`` on flat loose gravel (rolling resistance 0.06):
    the motors overcome only the rolling moment ``μ_r r m g`` (docs/model.md)."""
    config = robot.to_dict()
    w = robot.n_wheels
    mass = config["body"]["mass"] + w * (config["wheel"]["mass"] + config["particle"]["mass"])
    rolling = 0.06 * config["wheel_radius"] * mass * 9.81
    return u / (KE * G) - R * rolling / (w * G * G * KT * KE)


def test_a_constant_voltage_settles_on_the_dc_motor_line() -> None:
    robot = dc_robot()
    assert robot.to_dict()["motor"]["dc"]["resistance"] == R
    u = 6.0
    w = robot.n_wheels
    traj = naxle.simulate(robot, "loose_gravel", [(0.0, [u] * w)], 4.0, dt_out=0.01)
    assert traj.error is None
    rates = motor_rates(robot, traj)
    no_load = u / (KE * G)
    assert rates.max() <= no_load * (1.0 + 1e-3)
    mean = rates[-1].mean()
    assert abs(mean - predicted_rate(robot, u)) <= 2e-3 * no_load, mean
    # The recorded torque is the motor's delivered torque: G k_t (u − k_e G θm') / R.
    assert np.allclose(traj.tau, G * KT * (u - KE * G * rates) / R, rtol=0, atol=1e-12)


def test_a_python_callback_returns_volts() -> None:
    robot = dc_robot(current_limit=4.0, supply_voltage=10.0)
    w = robot.n_wheels
    calls = []

    def controller(t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        calls.append(t)
        return np.full(w, 30.0)  # clamped to the 10 V supply

    tight = {"dt_out": 0.01, "rtol": 1e-9, "atol": 1e-11}
    a = naxle.simulate(robot, "loose_gravel", controller, 2.0, control_period=0.01, **tight)
    b = naxle.simulate(robot, "loose_gravel", [(0.0, [10.0] * w)], 2.0, **tight)
    assert a.error is None and b.error is None and len(calls) > 100
    # The same input as a schedule: the same run up to the integration error.
    assert np.allclose(motor_rates(robot, a), motor_rates(robot, b), rtol=0, atol=1e-4)
    # The current limit caps the torque at G k_t i_max = 0.8 N·m, and it binds at the start.
    assert np.abs(a.tau).max() <= G * KT * 4.0 * (1 + 1e-12)
    assert np.abs(a.tau).max() >= 0.99 * G * KT * 4.0
    assert motor_rates(robot, a).max() <= 10.0 / (KE * G) * (1 + 1e-3)


def test_a_drive_controller_and_the_stepping_simulator_take_volts() -> None:
    robot = dc_robot(current_limit=5.0)
    w = robot.n_wheels
    drive = {
        "controller": "wheel_speed",
        "kp": 1.0,
        "ki": 20.0,
        "tau_max": 12.0,
        "schedule": [(0.0, [20.0] * w)],
    }
    traj = naxle.simulate(robot, "loose_gravel", drive, 2.0, dt_out=0.01)
    assert traj.error is None
    names = robot.v_names
    spin = traj.v[-1, [names.index(f"theta_w_dot_{j}") for j in range(w)]]
    assert np.allclose(spin, 20.0, rtol=1e-2)
    sim = naxle.Sim(robot, "ice", dt=0.01)
    for _ in range(200):
        q, v = sim.step(np.full(w, 4.0))
    rates = v[[names.index(f"theta_m_dot_{j}") for j in range(w)]]
    assert np.all(rates <= 4.0 / (KE * G) * (1 + 1e-3)) and np.all(rates > 0.9 * 4.0 / (KE * G))


def test_energy_balances_with_dc_motors() -> None:
    robot = dc_robot(current_limit=5.0, supply_voltage=10.0)
    w = robot.n_wheels
    schedule = [(0.0, [12.0] * w), (1.0, [-6.0, 6.0] * (w // 2)), (2.0, [0.0] * w)]
    traj = naxle.simulate(robot, "ice", schedule, 3.0, dt_out=0.01, rtol=1e-8, atol=1e-10)
    e = traj.energy
    assert abs(e["input_work"][-1]) > 1.0
    assert np.abs(e["balance_residual"]).max() <= 1e-6 * np.abs(e["input_work"]).max()


OK = {"torque_constant": 0.02, "back_emf_constant": 0.02, "resistance": 1.0}


@pytest.mark.parametrize(
    "dc, field",
    [
        ({**OK, "resistance": -1.0}, "motor.dc.resistance"),
        ({**OK, "resistance": float("nan")}, "motor.dc.resistance"),
        ({**OK, "torque_constant": 0.0}, "motor.dc.torque_constant"),
        ({**OK, "gear_ratio": 0.0}, "motor.dc.gear_ratio"),
        ({**OK, "current_limit": -1.0}, "motor.dc.current_limit"),
        ({**OK, "supply_voltage": [12.0, 12.0, 0.0, 12.0]}, "motor.dc.supply_voltage[2]"),
        ({**OK, "inductance": 1e-3}, "inductance"),
        ({"torque_constant": 0.02, "resistance": 1.0}, "back_emf_constant"),
    ],
)
def test_bad_values_name_the_field(dc: dict, field: str) -> None:
    config = naxle.Robot("paper").to_dict()
    config["motor"]["dc"] = dc
    with pytest.raises(naxle.ConfigError, match=field.replace(".", r"\.").replace("[", r"\[")):
        naxle.Robot(config)


def test_dc_and_limits_together_are_rejected() -> None:
    config = naxle.Robot("paper").to_dict()
    config["motor"]["dc"] = OK
    config["motor"]["limits"] = {"stall_torque": 1.0, "no_load_speed": 10.0}
    with pytest.raises(naxle.ConfigError, match=r"motor\.dc.*motor\.limits"):
        naxle.Robot(config)
