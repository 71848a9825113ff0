"""Gymnasium environments of naxle: drive a skid-steer robot to a goal pose or along a path.

``import naxle.gym`` registers ``naxle/SkidSteerNav-v0`` (500 steps of 20 ms per episode), so
``gymnasium.make("naxle/SkidSteerNav-v0")`` and ``gymnasium.make_vec("naxle/SkidSteerNav-v0",
num_envs=8)`` work. The classes are :class:`SkidSteerNavEnv` (one robot, a ``naxle.Sim``) and
:class:`SkidSteerNavVecEnv` (``num_envs`` robots stepped together in one Rust call of a
``naxle.SimBatch``, with transitions identical to ``num_envs`` single environments seeded the
same way). Needs Gymnasium >= 1.0 (``pip install 'naxle[gym]'``); ``import naxle`` does not.
The spaces, the reward and every option are described in ``docs/gym.md``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

try:
    import gymnasium
    from gymnasium import spaces
    from gymnasium.utils import seeding
    from gymnasium.vector import AutoresetMode, VectorEnv
    from gymnasium.vector.utils import batch_space
except ImportError as _e:  # pragma: no cover - exercised only without gymnasium
    raise ImportError(
        "naxle.gym needs Gymnasium >= 1.0, which is not installed: "
        "pip install 'naxle[gym]' (or pip install 'gymnasium>=1.0')"
    ) from _e

import naxle

__all__ = [
    "DEFAULT_METHOD",
    "DEFAULT_SENSORS",
    "ENV_ID",
    "SkidSteerNavEnv",
    "SkidSteerNavVecEnv",
    "observation_names",
]

ENV_ID = "naxle/SkidSteerNav-v0"
"""The registered id (``gymnasium.make(ENV_ID)``)."""

DEFAULT_METHOD: str | None = "implicit_euler"
"""The integration method of the environments when ``method=`` is not given: the linearly
implicit Euler method, L-stable and strongly damping, stepping once per environment step (its
fixed step ``rk4_dt`` defaults to ``dt``) — fast and robust under any action sequence, but only
first-order accurate (docs/gym.md gives its error against RK45). ``None``: the ``Sim`` default,
RK45. One place to change it for every environment."""

DEFAULT_SENSORS: list[dict[str, Any]] = [
    {"kind": "imu", "name": "imu", "rate": 50.0},
    {"kind": "encoders", "name": "encoders", "rate": 50.0, "ticks_per_rev": 1024},
    {"kind": "gnss", "name": "gnss", "rate": 5.0, "noise_horizontal": 0.02,
     "noise_vertical": 0.05},
    {"kind": "odometry", "name": "odom", "encoders": "encoders"},
]
"""The sensor suite of ``observation="sensors"`` when ``sensors=`` is not given."""

_SOLVER_KEYS = ("method", "rtol", "atol", "h0", "h_max", "rk4_dt", "max_steps")
_TASK_NAMES = [
    "goal_x_body", "goal_y_body", "goal_distance", "sin_bearing", "cos_bearing",
    "sin_yaw_error", "cos_yaw_error",
]
_BODY_NAMES = ["forward_speed", "lateral_speed", "yaw_rate", "roll", "pitch"]


_COMPONENTS = {
    "accel": ("x", "y", "z"),
    "gyro": ("x", "y", "z"),
    "position": ("x", "y", "z"),
    "pose": ("x", "y", "yaw"),
    "twist": ("v", "omega"),
}


def _component_suffix(channel: str, i: int, size: int) -> str:
    """``_x`` / ``_yaw`` / ``_3`` for entry ``i`` of a sensor channel of ``size`` entries (nothing
    for a scalar)."""
    if size == 1:
        return ""
    names = _COMPONENTS.get(channel)
    return f"_{names[i]}" if names is not None and len(names) == size else f"_{i}"


def observation_names(robot: naxle.Robot | None = None) -> list[str]:
    """The names of the entries of the ``observation="truth"`` vector of ``robot`` (default the
    paper's robot), in order."""
    robot = naxle.Robot() if robot is None else robot
    return [*_TASK_NAMES, *_BODY_NAMES, *(f"wheel_rate_{j}" for j in range(robot.n_wheels))]


def _default_max_torque(robot: naxle.Robot) -> float:
    """The torque (or voltage, with ``motor.dc``) of action 1 in ``action="torque"``: the stall
    torque of ``motor.limits``, the supply voltage of ``motor.dc``, else 2 N·m (the paper's
    largest torque)."""
    motor = robot.to_dict().get("motor", {})
    for table, key in (("limits", "stall_torque"), ("dc", "supply_voltage")):
        value = (motor.get(table) or {}).get(key)
        if value is not None:
            return float(np.max(np.asarray(value, dtype=np.float64)))
    return 2.0


class _Task:
    """The configuration shared by the single and the vectorised environment, and the
    vectorised maths of a transition (every array has a leading axis of environments)."""

    def __init__(
        self,
        robot: naxle.Robot | None,
        surface: Any,
        terrain: Any,
        patches: Any,
        dt: float,
        action: str,
        observation: str,
        goal: Sequence[float] | None,
        path: npt.ArrayLike | None,
        goal_radius: float,
        goal_min_distance: float | None,
        goal_yaw: bool,
        goal_tolerance: float,
        yaw_tolerance: float,
        start: Sequence[float],
        max_torque: float | None,
        max_speed: float,
        max_yaw_rate: float,
        twist_gains: Mapping[str, float] | None,
        reward_weights: Mapping[str, float] | None,
        obs_dtype: Any,
        solver: dict[str, Any],
    ) -> None:
        self.robot = naxle.Robot() if robot is None else robot
        if not isinstance(self.robot, naxle.Robot):
            raise TypeError(f"`robot` must be a naxle.Robot, got {type(robot).__name__}")
        self.surface, self.terrain, self.patches = surface, terrain, patches
        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"`dt` must be finite and > 0, got {dt}")
        self.dt = float(dt)
        if action not in ("twist", "torque"):
            raise ValueError(f"`action` must be 'twist' or 'torque', got {action!r}")
        if observation not in ("truth", "sensors"):
            raise ValueError(f"`observation` must be 'truth' or 'sensors', got {observation!r}")
        self.action, self.observation = action, observation
        self.solver = {k: v for k, v in solver.items() if v is not None}
        if "method" not in self.solver and DEFAULT_METHOD is not None:
            self.solver["method"] = DEFAULT_METHOD
        # The implicit methods step once per environment step unless told otherwise (RK4 keeps
        # the Sim's default step: it is unstable beyond about 0.5 ms).
        if self.solver.get("method") in ("implicit", "implicit_euler"):
            self.solver.setdefault("rk4_dt", self.dt)

        robot_ = self.robot
        self.W = robot_.n_wheels
        qn, vn = robot_.q_names, robot_.v_names
        self.iq = {k: qn.index(k) for k in ("x", "y", "roll", "pitch", "yaw")}
        self.iv = {k: vn.index(k) for k in ("x_dot", "y_dot", "yaw_dot")}
        self.ixy_yaw = (self.iq["x"], self.iq["y"], self.iq["yaw"])
        self.obs_index = (self.iq["yaw"], self.iq["roll"], self.iq["pitch"],
                          self.iv["x_dot"], self.iv["y_dot"], self.iv["yaw_dot"])
        self.spin = vn.index("theta_w_dot_0")
        cfg = robot_.to_dict()
        self.radius = float(cfg["wheel_radius"])
        self.half_width = float(cfg["half_width"])
        axles = [float(a) for a in cfg["axles"]]
        self.length = max(axles) - min(axles) + 2.0 * self.radius
        # Wheel j: axle j // 2; even j on the right (s = -1), odd j on the left (s = +1).
        self.side = np.array([1.0 if j % 2 else -1.0 for j in range(self.W)])
        self.side_list = [float(x) for x in self.side]
        self.axle_x = np.array([axles[j // 2] for j in range(self.W)])

        self.max_speed, self.max_yaw_rate = float(max_speed), float(max_yaw_rate)
        if not (self.max_speed > 0 and self.max_yaw_rate > 0):
            raise ValueError("`max_speed` and `max_yaw_rate` must be > 0")
        self.max_torque = (
            _default_max_torque(robot_) if max_torque is None else float(max_torque)
        )
        if not (math.isfinite(self.max_torque) and self.max_torque > 0):
            raise ValueError(f"`max_torque` must be finite and > 0, got {max_torque}")
        gains = {"kp": 0.05, "ki": 0.5, "tau_max": 1.5, "chi": 1.0}
        unknown = set(twist_gains or {}) - set(gains)
        if unknown:
            raise ValueError(
                f"unknown `twist_gains` keys {sorted(unknown)}, expected {list(gains)}")
        gains.update({k: float(v) for k, v in (twist_gains or {}).items()})
        self.kp, self.ki, self.chi = gains["kp"], gains["ki"], gains["chi"]
        self.tau_max = gains["tau_max"]
        weights = {"progress": 10.0, "effort": 0.01, "goal": 10.0, "waypoint": 2.0,
                   "failure": 10.0, "yaw": 0.2}
        unknown = set(reward_weights or {}) - set(weights)
        if unknown:
            raise ValueError(
                f"unknown `reward_weights` keys {sorted(unknown)}, expected {list(weights)}"
            )
        weights.update({k: float(v) for k, v in (reward_weights or {}).items()})
        self.weights = weights

        self.start = tuple(float(s) for s in start)
        if len(self.start) != 3:
            raise ValueError("`start` must be (x, y, yaw)")
        self.q_start = robot_.equilibrium(*self.start, terrain=terrain)
        self.v_start = np.zeros(robot_.nv)

        self.path: npt.NDArray[np.float64] | None = None
        self.fixed_goal: npt.NDArray[np.float64] | None = None
        has_yaw = bool(goal_yaw)
        if path is not None and goal is not None:
            raise ValueError("give either `goal` or `path`, not both")
        if path is not None:
            p = np.array(path, dtype=np.float64)
            if p.ndim != 2 or p.shape[0] < 1 or p.shape[1] not in (2, 3):
                raise ValueError("`path` must be an (m, 2) or (m, 3) array of waypoints")
            has_yaw = p.shape[1] == 3
            if not has_yaw:
                p = np.column_stack([p, np.zeros(len(p))])
            self.path = p
        elif goal is not None:
            g = np.array(goal, dtype=np.float64).ravel()
            if g.shape not in ((2,), (3,)):
                raise ValueError("`goal` must be (x, y) or (x, y, yaw)")
            has_yaw = g.shape == (3,)
            self.fixed_goal = np.append(g, 0.0)[:3] if g.shape == (2,) else g
        self.has_yaw = has_yaw
        self.goal_radius = float(goal_radius)
        self.goal_tolerance = float(goal_tolerance)
        self.yaw_tolerance = float(yaw_tolerance)
        self.goal_min_distance = (
            max(2.0 * self.goal_tolerance, 0.25 * self.goal_radius)
            if goal_min_distance is None else float(goal_min_distance)
        )
        if not 0 <= self.goal_min_distance <= self.goal_radius:
            raise ValueError("need 0 <= goal_min_distance <= goal_radius")
        if not (self.goal_tolerance > 0 and self.yaw_tolerance > 0):
            raise ValueError("`goal_tolerance` and `yaw_tolerance` must be > 0")

        self.obs_dtype = np.dtype(obs_dtype)
        self.obs_names = observation_names(robot_)
        self.obs_dim = len(self.obs_names)
        n_act = self.W if action == "torque" else 2
        self.action_space = spaces.Box(-1.0, 1.0, shape=(n_act,), dtype=np.float32)
        self.rim = self.radius / self.max_speed  # wheel rate -> rim speed / max_speed
        low = np.full(self.obs_dim, -np.inf)
        high = np.full(self.obs_dim, np.inf)
        low[2] = 0.0
        low[3:7], high[3:7] = -1.0, 1.0
        self.observation_space = spaces.Box(
            low.astype(self.obs_dtype), high.astype(self.obs_dtype), dtype=self.obs_dtype
        )

    def sim_kwargs(self) -> dict[str, Any]:
        return {"terrain": self.terrain, "patches": self.patches, "dt": self.dt, **self.solver}

    # --- episodes -------------------------------------------------------------------------

    def new_goal(self, rng: np.random.Generator, options: Mapping[str, Any] | None) -> (
        npt.NDArray[np.float64]
    ):
        """The first goal of an episode (x, y, yaw): ``options["goal"]``, the fixed goal, the
        first waypoint, or sampled around the start."""
        if options and options.get("goal") is not None:
            g = np.array(options["goal"], dtype=np.float64).ravel()
            if g.shape not in ((2,), (3,)):
                raise ValueError("options['goal'] must be (x, y) or (x, y, yaw)")
            return np.append(g, 0.0)[:3] if g.shape == (2,) else g
        if self.path is not None:
            return self.path[0].copy()
        if self.fixed_goal is not None:
            return self.fixed_goal.copy()
        angle = rng.uniform(-math.pi, math.pi)
        dist = rng.uniform(self.goal_min_distance, self.goal_radius)
        yaw = rng.uniform(-math.pi, math.pi) if self.has_yaw else 0.0
        return np.array([self.start[0] + dist * math.cos(angle),
                         self.start[1] + dist * math.sin(angle), yaw])

    # --- the maths of a step, one environment at a time ------------------------------------

    def controls(
        self, action: Sequence[float], v: Sequence[float], integral: list[float]
    ) -> tuple[list[float], float]:
        """One environment's action (clipped to [-1, 1]) -> its torques (W,) and normalised
        effort ``mean((tau / tau_scale)**2)``; updates the twist PI's ``integral`` (W,) in
        place. Plain floats (a few µs; the same code for the single and the vectorised
        environment)."""
        # Clipping as min(max(x, -1), 1) does it (NaN stays NaN: the Sim then refuses it).
        a = [x if -1.0 <= x <= 1.0 else (1.0 if x > 1.0 else (-1.0 if x < -1.0 else x))
             for x in action]
        if self.action == "torque":
            effort = 0.0
            for x in a:
                effort += x * x
            m = self.max_torque
            return [x * m for x in a], effort / self.W
        # Twist: skid-steer kinematics to wheel-rate set points, then a wheel PI (conditional
        # integration, as naxle's Rust wheel PI) on the measured wheel rates.
        speed, yaw_rate = a[0] * self.max_speed, a[1] * self.max_yaw_rate
        turn = self.chi * self.half_width * yaw_rate
        kp, ki, limit, dt, radius = self.kp, self.ki, self.tau_max, self.dt, self.radius
        tau, effort = [], 0.0
        j = 0
        for side, w in zip(self.side_list, v[self.spin:self.spin + self.W]):
            error = (speed - side * turn) / radius - float(w)
            trial = integral[j] + error * dt
            u = kp * error + ki * trial
            if abs(u) <= limit or error * u < 0.0:
                integral[j] = trial
            t = kp * error + ki * integral[j]
            t = limit if t > limit else (-limit if t < -limit else t)  # min(max(t, -l), l)
            tau.append(t)
            effort += (t / limit) * (t / limit)
            j += 1
        return tau, effort / self.W

    def goal_terms(self, q: Sequence[float], goal: Sequence[float]) -> (
        tuple[float, float, float, float, float]
    ):
        """The goal seen from the robot at ``q`` (nq,): its body-frame position ``(xb, yb)``
        [m], the distance, the yaw error [rad] (0 when the task has no heading) and the
        progress distance ``d`` (the distance plus ``yaw`` weight × |yaw error|).

        Plain float arithmetic and ``math``, one environment at a time: the single and the
        vectorised environments call this same function, so they agree to the bit."""
        ix, iy, iyaw = self.ixy_yaw
        x, y, yaw = float(q[ix]), float(q[iy]), float(q[iyaw])
        c, s = math.cos(yaw), math.sin(yaw)
        dx, dy = float(goal[0]) - x, float(goal[1]) - y
        dist = math.sqrt(dx * dx + dy * dy)
        if self.has_yaw:
            e = float(goal[2]) - yaw
            e = math.atan2(math.sin(e), math.cos(e))
            d = dist + self.weights["yaw"] * abs(e)
        else:
            e, d = 0.0, dist
        return c * dx + s * dy, c * dy - s * dx, dist, e, d

    def observe_one(
        self, q: Sequence[float], v: Sequence[float], goal: Sequence[float],
        terms: tuple[float, float, float, float, float] | None = None,
    ) -> list[float]:
        """The ``truth`` observation of one environment (obs_dim floats); ``terms``: the
        ``goal_terms(q, goal)`` when the caller has them."""
        xb, yb, dist, e, _ = self.goal_terms(q, goal) if terms is None else terms
        iyaw, iroll, ipitch, ixd, iyd, iyawd = self.obs_index
        yaw = float(q[iyaw])
        c, s = math.cos(yaw), math.sin(yaw)
        xd, yd = float(v[ixd]), float(v[iyd])
        if dist > 0.0:
            sb, cb = yb / dist, xb / dist
        else:
            sb, cb = 0.0, 1.0
        rim = self.rim
        out = [xb, yb, dist, sb, cb, math.sin(e), math.cos(e), c * xd + s * yd,
               c * yd - s * xd, float(v[iyawd]), float(q[iroll]), float(q[ipitch])]
        out += [float(w) * rim for w in v[self.spin:self.spin + self.W]]
        return out

    def reached(self, dist: float, e: float) -> bool:
        """Whether the goal is reached (distance and, with a heading, yaw error)."""
        return dist < self.goal_tolerance and (not self.has_yaw or abs(e) < self.yaw_tolerance)


class _Episodes:
    """The per-environment episode state of ``n`` environments, in plain lists (one entry per
    environment; ``q``, ``v`` and ``goal`` lists of floats): the maths of a step reads a few
    entries of each, which Python does faster from lists than from arrays."""

    def __init__(self, task: _Task, n: int) -> None:
        q0, v0 = task.q_start.tolist(), task.v_start.tolist()
        self.q = [list(q0) for _ in range(n)]
        self.v = [list(v0) for _ in range(n)]
        self.goal = [[0.0, 0.0, 0.0] for _ in range(n)]
        self.waypoint = [0] * n
        self.d_prev = [0.0] * n
        self.dist = [0.0] * n
        # goal_terms(q[i], goal[i]) of the current state and goal (reused by the observation).
        self.terms: list[tuple[float, float, float, float, float] | None] = [None] * n
        self.integral = [[0.0] * task.W for _ in range(n)]
        self.steps = [0] * n
        self.success = [False] * n

    def start(self, task: _Task, i: int, goal: npt.NDArray[np.float64]) -> None:
        self.q[i] = task.q_start.tolist()
        self.v[i] = task.v_start.tolist()
        self.goal[i] = [float(g) for g in goal]
        self.waypoint[i] = 0
        self.integral[i] = [0.0] * task.W
        self.steps[i] = 0
        self.success[i] = False
        self.terms[i] = terms = task.goal_terms(self.q[i], self.goal[i])
        self.dist[i], self.d_prev[i] = terms[2], terms[4]

    def advance(self, task: _Task, i: int, effort: float, failed: bool) -> tuple[float, bool]:
        """Environment ``i`` has moved to ``q[i], v[i]`` (kept at the step's start if
        ``failed``): returns its reward and termination, and moves on its goal, waypoint and
        success."""
        w = task.weights
        self.steps[i] += 1
        if failed:
            return -w["failure"], True
        self.terms[i] = terms = task.goal_terms(self.q[i], self.goal[i])
        _, _, dist, e, d = terms
        reward = w["progress"] * (self.d_prev[i] - d) - w["effort"] * effort
        self.dist[i], self.d_prev[i] = dist, d
        if not task.reached(dist, e):
            return reward, False
        if task.path is not None and self.waypoint[i] + 1 < len(task.path):
            self.waypoint[i] += 1
            self.goal[i] = task.path[self.waypoint[i]].tolist()
            self.terms[i] = terms = task.goal_terms(self.q[i], self.goal[i])
            self.dist[i], self.d_prev[i] = terms[2], terms[4]
            return reward + w["waypoint"], False
        self.success[i] = True
        return reward + w["goal"], True

    def info(self, task: _Task, i: int) -> dict[str, Any]:
        ix, iy, iyaw = task.ixy_yaw
        q = self.q[i]
        return {
            "pose": np.array((q[ix], q[iy], q[iyaw])),
            "goal": np.array(self.goal[i]),
            "distance": self.dist[i],
            "waypoint": self.waypoint[i],
            "t": self.steps[i] * task.dt,
            "is_success": self.success[i],
        }


def _solver_kwargs(method: str | None, rtol: float | None, atol: float | None,
                   h0: float | None, h_max: float | None, rk4_dt: float | None,
                   max_steps: int | None, extra: Mapping[str, Any]) -> dict[str, Any]:
    solver = {"method": method, "rtol": rtol, "atol": atol, "h0": h0, "h_max": h_max,
              "rk4_dt": rk4_dt, "max_steps": max_steps}
    solver.update(extra)
    return solver


class SkidSteerNavEnv(gymnasium.Env[npt.NDArray[Any], npt.NDArray[np.float32]]):
    """Drive a skid-steer robot of naxle to a goal pose, or along a path of waypoints.

    One robot in a ``naxle.Sim`` stepping ``dt`` seconds per action (the action is held over
    the step: zero-order hold). Every argument is keyword-only; the defaults are the paper's
    robot on loose gravel, flat ground, twist actions and ground-truth observations. See
    ``docs/gym.md`` for the spaces, the reward and the options.

    Arguments: ``robot`` (a ``naxle.Robot``, default the paper's), ``surface``, ``terrain``,
    ``patches`` (as for ``naxle.Sim``), ``dt`` [s], ``action`` (``"twist"``: ``[-1, 1]^2``
    times ``(max_speed [m/s], max_yaw_rate [rad/s])``, the forward speed and yaw rate, tracked
    by a wheel-speed PI with ``twist_gains``; ``"torque"``: ``[-1, 1]^W`` times
    ``max_torque``), ``observation``
    (``"truth"`` or ``"sensors"``), the task (``goal=(x, y[, yaw])`` fixed, ``path=`` waypoints,
    else a goal sampled at reset at a distance in ``[goal_min_distance, goal_radius]`` from
    ``start`` with a heading if ``goal_yaw``; reached within ``goal_tolerance`` [m] and
    ``yaw_tolerance`` [rad]), ``reward_weights``, ``render_mode`` (``None`` or
    ``"rgb_array"``), ``render_size`` (pixels), ``dtype`` of the observations, and the solver
    options of ``naxle.Sim`` (``method`` — default ``DEFAULT_METHOD`` —, ``rtol``, ``atol``,
    ``h0``, ``h_max``, ``rk4_dt``, ``max_steps``; ``solver_options`` for any other keyword of
    ``Sim``). With ``observation="sensors"``: ``sensors`` (default ``DEFAULT_SENSORS``).
    ``observation_names`` names the entries of the observation vector (with sensors:
    ``"imu.accel_z"``, ``"gnss.position_x"``, ``"odom.pose_yaw"``, …).
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 50}

    def __init__(
        self,
        *,
        robot: naxle.Robot | None = None,
        surface: Any = "loose_gravel",
        terrain: Any = None,
        patches: Any = None,
        dt: float = 0.02,
        action: str = "twist",
        observation: str = "truth",
        goal: Sequence[float] | None = None,
        path: npt.ArrayLike | None = None,
        goal_radius: float = 2.0,
        goal_min_distance: float | None = None,
        goal_yaw: bool = False,
        goal_tolerance: float = 0.1,
        yaw_tolerance: float = 0.2,
        start: Sequence[float] = (0.0, 0.0, 0.0),
        max_torque: float | None = None,
        max_speed: float = 1.0,
        max_yaw_rate: float = 2.0,
        twist_gains: Mapping[str, float] | None = None,
        reward_weights: Mapping[str, float] | None = None,
        sensors: Sequence[Mapping[str, Any]] | None = None,
        render_mode: str | None = None,
        render_size: int = 256,
        dtype: Any = np.float32,
        method: str | None = None,
        rtol: float | None = None,
        atol: float | None = None,
        h0: float | None = None,
        h_max: float | None = None,
        rk4_dt: float | None = None,
        max_steps: int | None = None,
        solver_options: Mapping[str, Any] | None = None,
    ) -> None:
        super().__init__()
        self._task = task = _Task(
            robot, surface, terrain, patches, dt, action, observation, goal, path,
            goal_radius, goal_min_distance, goal_yaw, goal_tolerance, yaw_tolerance, start,
            max_torque, max_speed, max_yaw_rate, twist_gains, reward_weights, dtype,
            _solver_kwargs(method, rtol, atol, h0, h_max, rk4_dt, max_steps,
                           solver_options or {}),
        )
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"`render_mode` must be None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        self.metadata = {**type(self).metadata, "render_fps": max(1, round(1.0 / task.dt))}
        self.action_space = task.action_space
        self._render_size = int(render_size)
        self._trail: list[tuple[float, float]] = []
        self._ep = _Episodes(task, 1)
        self._action_shape = task.action_space.shape
        self._sensors: list[dict[str, Any]] | None = None
        if observation == "sensors":
            self._sensors = [dict(s) for s in (DEFAULT_SENSORS if sensors is None else sensors)]
            try:
                self._sim = naxle.Sim(task.robot, surface, sensors=self._sensors, seed=0,
                                      **task.sim_kwargs())  # type: ignore[call-arg]
            except TypeError as e:
                raise NotImplementedError(
                    "observation='sensors' needs a naxle whose Sim takes `sensors=` and `seed=` "
                    f"(this one does not: {e}); use observation='truth'"
                ) from e
            self._sensor_layout = self._probe_sensors()
            dim = 7 + sum(size for _, _, size in self._sensor_layout)
            self.observation_names: list[str] = task.obs_names[:7] + [
                f"{name}.{channel}{_component_suffix(channel, i, size)}"
                for name, channel, size in self._sensor_layout
                for i in range(size)
            ]
            self.observation_space = spaces.Box(-np.inf, np.inf, shape=(dim,),
                                                dtype=task.obs_dtype)
            self._held: dict[tuple[str, str], npt.NDArray[np.float64]] = {}
        else:
            self._sim = naxle.Sim(task.robot, surface, **task.sim_kwargs())
            self.observation_names = list(task.obs_names)
            self.observation_space = task.observation_space
        self._error: str | None = None

    # --- properties -------------------------------------------------------------------------

    @property
    def sim(self) -> naxle.Sim:
        """The underlying ``naxle.Sim`` (with ``observation="truth"`` it is restarted from the
        environment's state at every step)."""
        return self._sim

    @property
    def robot(self) -> naxle.Robot:
        return self._task.robot

    @property
    def dt(self) -> float:
        return self._task.dt

    @property
    def goal(self) -> npt.NDArray[np.float64]:
        """The current goal ``(x, y, yaw)`` (yaw 0 when the task has no heading)."""
        return np.array(self._ep.goal[0])

    @property
    def q(self) -> npt.NDArray[np.float64]:
        return np.array(self._ep.q[0])

    @property
    def v(self) -> npt.NDArray[np.float64]:
        return np.array(self._ep.v[0])

    # --- the Gymnasium API ------------------------------------------------------------------

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[npt.NDArray[Any], dict[str, Any]]:
        """Starts an episode at ``start`` (the equilibrium there, at rest) with a new goal
        (``options={"goal": (x, y[, yaw])}`` overrides it for this episode)."""
        super().reset(seed=seed)
        task = self._task
        self._ep.start(task, 0, task.new_goal(self.np_random, options))
        self._error = None
        if self._sensors is not None:
            sensor_seed = int(self.np_random.integers(2**63 - 1))
            self._sim.reset(np.array(self._ep.q[0]), np.array(self._ep.v[0]),
                            seed=sensor_seed)  # type: ignore[call-arg]
            self._held = {}
        else:
            self._sim.reset(np.array(self._ep.q[0]), np.array(self._ep.v[0]))
        self._trail = [self._xy()]
        return self._observation(), self._info()

    def step(
        self, action: npt.ArrayLike
    ) -> tuple[npt.NDArray[Any], float, bool, bool, dict[str, Any]]:
        """Applies ``action`` for ``dt`` seconds; returns ``(obs, reward, terminated, False,
        info)`` (the time limit of the registered id truncates)."""
        task, ep = self._task, self._ep
        # The common case (a float32/float64 array of the action's shape) without np.asarray.
        if (type(action) is np.ndarray and action.shape == self._action_shape
                and action.dtype.char in "fd"):
            a = action.tolist()
        else:
            arr = np.asarray(action, dtype=np.float64)
            if arr.shape != task.action_space.shape:
                raise ValueError(
                    f"action of shape {arr.shape}, expected {task.action_space.shape}")
            a = arr.tolist()
        tau, effort = task.controls(a, ep.v[0], ep.integral[0])
        failed = False
        self._error = None
        try:
            if self._sensors is None:
                # A pure transition of (q, v, action): the integrator starts afresh each step
                # at t = 0 (Sim.transition = reset(q, v) + step(tau); as in the vectorised
                # environment; see docs/gym.md).
                ep.q[0], ep.v[0] = self._sim.transition(ep.q[0], ep.v[0], tau)
            else:
                q, v = self._sim.step(tau)
                ep.q[0], ep.v[0] = q.tolist(), v.tolist()
        except naxle.SolverError as e:  # the state stays at the step's start
            failed = True
            self._error = str(e)
        reward, terminated = ep.advance(task, 0, effort, failed)
        if self.render_mode is not None:
            self._trail.append(self._xy())
        if self._sensors is None:
            obs = np.array(task.observe_one(ep.q[0], ep.v[0], ep.goal[0], ep.terms[0]),
                           dtype=task.obs_dtype)
        else:
            obs = self._observation()
        info = ep.info(task, 0)
        if self._error is not None:
            info["error"] = self._error
        return obs, reward, terminated, False, info

    def render(self) -> npt.NDArray[np.uint8] | None:
        """A top-down view (``render_size`` square, uint8 RGB) with ``render_mode="rgb_array"``:
        the robot's footprint and wheels, its trail, the goal (and the path)."""
        if self.render_mode != "rgb_array":
            return None
        return _render(self._task, np.array(self._ep.q[0]), np.array(self._ep.goal[0]),
                       self._trail, self._render_size)

    # --- internals --------------------------------------------------------------------------

    def _xy(self) -> tuple[float, float]:
        ix, iy, _ = self._task.ixy_yaw
        q = self._ep.q[0]
        return float(q[ix]), float(q[iy])

    def _info(self) -> dict[str, Any]:
        info = self._ep.info(self._task, 0)
        if self._error is not None:
            info["error"] = self._error
        return info

    def _observation(self) -> npt.NDArray[Any]:
        task, ep = self._task, self._ep
        if self._sensors is None:
            obs = task.observe_one(ep.q[0], ep.v[0], ep.goal[0], ep.terms[0])
            return np.array(obs, dtype=task.obs_dtype)
        return self._sensor_observation().astype(task.obs_dtype)

    # --- observation="sensors" (needs naxle.Sim(sensors=...)) -------------------------------

    def _probe_sensors(self) -> list[tuple[str, str, int]]:
        """The layout ``(log, channel, size)`` of the observation's sensor part: every channel
        (but ``t`` and ``truth``) of every log of ``Sim.measurements``, in its order, as they
        are after a reset (or, for a sensor that has not measured yet, after one step)."""
        self._sim.reset(seed=0)  # type: ignore[call-arg]
        measurements = self._sim.measurements  # type: ignore[attr-defined]
        if any(m is None for m in measurements.values()):
            self._sim.step(np.zeros(self._task.W))
            measurements = self._sim.measurements  # type: ignore[attr-defined]
        layout = []
        for name, m in measurements.items():
            if m is None:
                raise NotImplementedError(
                    f"sensor log {name!r} has no measurement after a step; its channel sizes "
                    "are needed to size the observation")
            for channel, value in m.items():
                if channel not in ("t", "truth"):
                    layout.append((name, channel, int(np.size(value))))
        return layout

    def _sensor_observation(self) -> npt.NDArray[np.float64]:
        """The goal relative to the odometry (or GNSS) pose estimate, then every sensor channel
        (the latest measurement held; zeros before the first)."""
        measurements = self._sim.measurements  # type: ignore[attr-defined]
        for name, channel, _ in self._sensor_layout:
            m = measurements.get(name)
            if m is not None and m.get(channel) is not None:
                value = np.ravel(np.asarray(m[channel], dtype=np.float64))
                if not np.isfinite(value).all():  # e.g. a GNSS outage: hold the last fix
                    value = np.where(np.isfinite(value),
                                     value, self._held.get((name, channel), 0.0))
                self._held[(name, channel)] = value
        pose = self._estimated_pose()
        q = list(self._ep.q[0])
        ix, iy, iyaw = self._task.ixy_yaw
        q[ix], q[iy], q[iyaw] = pose
        truth = self._task.observe_one(q, self._ep.v[0], self._ep.goal[0])
        parts = [np.array(truth[:7])]
        for name, channel, size in self._sensor_layout:
            parts.append(self._held.get((name, channel), np.zeros(size)))
        return np.concatenate(parts)

    def _estimated_pose(self) -> tuple[float, float, float]:
        """The pose (x, y, yaw) of the odometry sensor's ``pose`` channel if there is one, else
        the start pose."""
        for s in self._sensors or []:
            if s.get("kind") == "odometry":
                p = self._held.get((s["name"], "pose"))
                if p is not None and p.size >= 3:
                    return float(p[0]), float(p[1]), float(p[-1])
        return self._task.start  # type: ignore[return-value]


class SkidSteerNavVecEnv(VectorEnv[npt.NDArray[Any], npt.NDArray[np.float32],
                                   npt.NDArray[Any]]):
    """``num_envs`` copies of :class:`SkidSteerNavEnv` stepped together by one
    ``naxle.SimBatch`` (Rust threads, the GIL released), with the time limit
    ``max_episode_steps`` and next-step autoreset (``metadata["autoreset_mode"]``), as
    ``gymnasium.vector.SyncVectorEnv`` of ``TimeLimit(SkidSteerNavEnv(...))`` gives them: the
    same seeds and actions give the same transitions. ``threads`` as for ``SimBatch``; the other
    keywords are those of ``SkidSteerNavEnv``. With ``observation="sensors"`` the environments
    are ``num_envs`` ``SkidSteerNavEnv`` stepped one after the other in Python (their sensors run
    on between resets, which ``SimBatch``'s whole-batch reset cannot do; ``threads`` and
    ``batch`` play no part), with the same transitions.
    """

    def __init__(
        self,
        num_envs: int = 1,
        *,
        max_episode_steps: int | None = 500,
        threads: int | None = None,
        render_mode: str | None = None,
        render_size: int = 256,
        **kwargs: Any,
    ) -> None:
        if int(num_envs) < 1:
            raise ValueError(f"`num_envs` must be >= 1, got {num_envs}")
        # observation="sensors": single environments stepped in turn (see the class docstring).
        self._envs: list[SkidSteerNavEnv] | None = None
        if kwargs.get("observation", "truth") == "sensors":
            self._init_envs(int(num_envs), max_episode_steps, render_mode, render_size, kwargs)
            return
        kwargs.pop("sensors", None)
        kwargs.pop("observation", None)
        solver = {k: kwargs.pop(k, None) for k in _SOLVER_KEYS}
        extra = kwargs.pop("solver_options", None) or {}
        defaults: dict[str, Any] = {
            "robot": None, "surface": "loose_gravel", "terrain": None, "patches": None,
            "dt": 0.02, "action": "twist", "goal": None, "path": None, "goal_radius": 2.0,
            "goal_min_distance": None, "goal_yaw": False, "goal_tolerance": 0.1,
            "yaw_tolerance": 0.2, "start": (0.0, 0.0, 0.0), "max_torque": None,
            "max_speed": 1.0, "max_yaw_rate": 2.0, "twist_gains": None,
            "reward_weights": None, "dtype": np.float32,
        }
        unknown = set(kwargs) - set(defaults)
        if unknown:
            raise TypeError(f"unexpected keyword arguments {sorted(unknown)}")
        o = {**defaults, **kwargs}
        self._task = task = _Task(
            o["robot"], o["surface"], o["terrain"], o["patches"], o["dt"], o["action"],
            "truth", o["goal"], o["path"], o["goal_radius"], o["goal_min_distance"],
            o["goal_yaw"], o["goal_tolerance"], o["yaw_tolerance"], o["start"],
            o["max_torque"], o["max_speed"], o["max_yaw_rate"], o["twist_gains"],
            o["reward_weights"], o["dtype"],
            _solver_kwargs(solver["method"], solver["rtol"], solver["atol"], solver["h0"],
                           solver["h_max"], solver["rk4_dt"], solver["max_steps"], extra),
        )
        if render_mode is not None and render_mode != "rgb_array":
            raise ValueError(f"`render_mode` must be None or 'rgb_array', got {render_mode!r}")
        self.num_envs = n = int(num_envs)
        self.max_episode_steps = max_episode_steps
        self.render_mode = render_mode
        self._render_size = int(render_size)
        self.metadata = {"render_modes": ["rgb_array"],
                         "render_fps": max(1, round(1.0 / task.dt)),
                         "autoreset_mode": AutoresetMode.NEXT_STEP}
        self.single_action_space = task.action_space
        self.single_observation_space = task.observation_space
        self.action_space = batch_space(self.single_action_space, n)
        self.observation_space = batch_space(self.single_observation_space, n)
        self._batch = naxle.SimBatch(task.robot, n, task.surface, threads=threads,
                                     **task.sim_kwargs())
        self._ep = _Episodes(task, n)
        # The states as (n, nq) and (n, nv) arrays for SimBatch.reset (the lists of _ep mirror
        # them for the per-environment maths).
        self._q = np.tile(task.q_start, (n, 1))
        self._v = np.tile(task.v_start, (n, 1))
        self._rngs: list[np.random.Generator] = [seeding.np_random()[0] for _ in range(n)]
        self._seeds: list[int | None] = [None] * n
        self._autoreset = np.zeros(n, dtype=np.bool_)
        self._errors: list[str | None] = [None] * n
        self._trails: list[list[tuple[float, float]]] = [[] for _ in range(n)]

    def _init_envs(self, n: int, max_episode_steps: int | None, render_mode: str | None,
                   render_size: int, kwargs: dict[str, Any]) -> None:
        self._envs = envs = [SkidSteerNavEnv(render_mode=render_mode, render_size=render_size,
                                             **kwargs) for _ in range(n)]
        self._task = envs[0]._task
        self._batch = None  # type: ignore[assignment]  # (SimBatch with observation="truth")
        self.num_envs = n
        self.max_episode_steps = max_episode_steps
        self.render_mode = render_mode
        self.metadata = {"render_modes": ["rgb_array"],
                         "render_fps": envs[0].metadata["render_fps"],
                         "autoreset_mode": AutoresetMode.NEXT_STEP}
        self.single_action_space = envs[0].action_space
        self.single_observation_space = envs[0].observation_space
        self.action_space = batch_space(self.single_action_space, n)
        self.observation_space = batch_space(self.single_observation_space, n)
        self._autoreset = np.zeros(n, dtype=np.bool_)
        self._elapsed = [0] * n
        space: Any = self.single_observation_space
        self._obs: list[npt.NDArray[Any]] = [np.zeros(space.shape, space.dtype)
                                             for _ in range(n)]

    @property
    def batch(self) -> naxle.SimBatch | None:
        """The underlying ``naxle.SimBatch`` (restarted from the environments' states at every
        step); ``None`` with ``observation="sensors"``."""
        return self._batch

    @property  # type: ignore[misc]
    def np_random(self) -> tuple[np.random.Generator, ...]:  # type: ignore[override]
        """The random generators of the environments (goal sampling), as
        ``SyncVectorEnv.np_random`` gives them."""
        if self._envs is not None:
            return tuple(e.np_random for e in self._envs)
        return tuple(self._rngs)

    def reset(
        self,
        *,
        seed: int | list[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[npt.NDArray[Any], dict[str, Any]]:
        """Resets every environment (or those of ``options["reset_mask"]``); ``seed`` an int
        (environment ``i`` gets ``seed + i``), a list of ``num_envs`` seeds or ``None``."""
        n = self.num_envs
        if seed is None:
            seeds: list[int | None] = [None] * n
        elif isinstance(seed, (int, np.integer)):
            seeds = [int(seed) + i for i in range(n)]
        else:
            seeds = list(seed)
        if len(seeds) != n:
            raise ValueError(f"seeds must be {n}, got {len(seeds)}")
        options = dict(options) if options else {}
        mask = options.pop("reset_mask", None)
        if mask is None:
            mask = np.ones(n, dtype=np.bool_)
        else:
            mask = np.asarray(mask, dtype=np.bool_)
            if mask.shape != (n,) or not mask.any():
                raise ValueError("options['reset_mask'] must be a (num_envs,) bool array "
                                 "with a True")
        if self._envs is not None:  # as SyncVectorEnv of TimeLimit(SkidSteerNavEnv)
            infos: dict[str, Any] = {}
            for j in np.flatnonzero(mask).tolist():
                self._obs[j], info = self._envs[j].reset(seed=seeds[j], options=options or None)
                self._elapsed[j] = 0
                infos = self._add_info(infos, info, j)
            self._autoreset[mask] = False
            return np.stack(self._obs), infos
        for i in np.flatnonzero(mask):
            self._reset_one(int(i), seeds[i], options)
        self._autoreset[mask] = False
        return self._observations(), self._infos(np.zeros(n, dtype=np.bool_))

    def step(
        self, actions: npt.ArrayLike
    ) -> tuple[npt.NDArray[Any], npt.NDArray[np.float64], npt.NDArray[np.bool_],
               npt.NDArray[np.bool_], dict[str, Any]]:
        """Steps every environment by ``dt`` with its row of ``actions`` (those that ended
        in the previous step are reset instead: next-step autoreset)."""
        task, n = self._task, self.num_envs
        a = np.asarray(actions, dtype=np.float64).reshape(n, -1)
        if a.shape[1] != task.action_space.shape[0]:
            raise ValueError(f"actions of shape {np.shape(actions)}, expected "
                             f"{self.action_space.shape}")
        if self._envs is not None:
            return self._step_envs(a)
        ep = self._ep
        resetting = self._autoreset.tolist()
        active = []
        for i, r in enumerate(resetting):
            if r:
                self._reset_one(i, None, None)
            else:
                active.append(i)
        # Plain lists per environment (NumPy item access costs more than the maths).
        rewards = [0.0] * n
        terminated = [False] * n
        truncated = [False] * n
        failed_now = [False] * n
        self._errors = [None] * n
        if active:
            tau = [[0.0] * task.W] * n
            effort = [0.0] * n
            a_list = a.tolist()
            for i in active:
                tau[i], effort[i] = task.controls(a_list[i], ep.v[i], ep.integral[i])
            # A pure transition of (q, v, tau) per robot, as in SkidSteerNavEnv.step (the
            # robots being reset step from their start state with zero torque; discarded).
            self._batch.reset(self._q, self._v)
            q, v = self._batch.step(tau)
            failed_mask = self._batch.failed
            failed = failed_mask.tolist()
            if len(active) == n and not any(failed):
                self._q, self._v = q, v
            else:
                ok = ~failed_mask & ~np.array(resetting, dtype=np.bool_)
                self._q[ok], self._v[ok] = q[ok], v[ok]
            ep.q, ep.v = self._q.tolist(), self._v.tolist()
            errors = self._batch.errors if any(failed) else None
            limit = self.max_episode_steps
            for i in active:
                if failed[i]:
                    failed_now[i] = True
                    self._errors[i] = errors[i]  # type: ignore[index]
                rewards[i], terminated[i] = ep.advance(task, i, effort[i], failed[i])
                if limit is not None:
                    truncated[i] = ep.steps[i] >= limit
                if self.render_mode is not None:
                    self._trails[i].append(self._xy(i))
        term = np.array(terminated, dtype=np.bool_)
        trunc = np.array(truncated, dtype=np.bool_)
        self._autoreset = term | trunc
        return (self._observations(), np.array(rewards, dtype=np.float64), term, trunc,
                self._infos(np.array(failed_now, dtype=np.bool_)))

    def _step_envs(
        self, a: npt.NDArray[np.float64]
    ) -> tuple[npt.NDArray[Any], npt.NDArray[np.float64], npt.NDArray[np.bool_],
               npt.NDArray[np.bool_], dict[str, Any]]:
        """``step`` with ``observation="sensors"``: each environment in turn, as
        ``SyncVectorEnv`` steps ``TimeLimit(SkidSteerNavEnv)`` with next-step autoreset."""
        n, envs = self.num_envs, self._envs
        assert envs is not None
        rewards = np.zeros(n)
        terminated = np.zeros(n, dtype=np.bool_)
        truncated = np.zeros(n, dtype=np.bool_)
        infos: dict[str, Any] = {}
        for i, env in enumerate(envs):
            if self._autoreset[i]:
                self._obs[i], info = env.reset()
                self._elapsed[i] = 0
            else:
                self._obs[i], rewards[i], terminated[i], _, info = env.step(a[i])
                self._elapsed[i] += 1
                truncated[i] = (self.max_episode_steps is not None
                                and self._elapsed[i] >= self.max_episode_steps)
            infos = self._add_info(infos, info, i)
        self._autoreset = terminated | truncated
        return np.stack(self._obs), rewards, terminated, truncated, infos

    def render(self) -> tuple[npt.NDArray[np.uint8], ...] | None:
        """The top-down view of every environment (as ``SkidSteerNavEnv.render``)."""
        if self.render_mode != "rgb_array":
            return None
        if self._envs is not None:
            return tuple(e.render() for e in self._envs)  # type: ignore[misc]
        return tuple(_render(self._task, np.array(self._ep.q[i]), np.array(self._ep.goal[i]),
                             self._trails[i], self._render_size) for i in range(self.num_envs))

    # --- internals --------------------------------------------------------------------------

    def _reset_one(self, i: int, seed: int | None, options: Mapping[str, Any] | None) -> None:
        if seed is not None:
            self._rngs[i], self._seeds[i] = seeding.np_random(seed)
        self._ep.start(self._task, i, self._task.new_goal(self._rngs[i], options))
        self._q[i], self._v[i] = self._task.q_start, self._task.v_start
        self._trails[i] = [self._xy(i)]

    def _xy(self, i: int) -> tuple[float, float]:
        ix, iy, _ = self._task.ixy_yaw
        q = self._ep.q[i]
        return float(q[ix]), float(q[iy])

    def _observations(self) -> npt.NDArray[Any]:
        ep, task = self._ep, self._task
        return np.array([task.observe_one(ep.q[i], ep.v[i], ep.goal[i], ep.terms[i])
                         for i in range(self.num_envs)], dtype=task.obs_dtype)

    def _infos(self, failed: npt.NDArray[np.bool_]) -> dict[str, Any]:
        """The infos in the layout of ``SyncVectorEnv`` (a value array and a ``_key`` mask per
        key)."""
        task, ep, n = self._task, self._ep, self.num_envs
        ones = np.ones(n, dtype=np.bool_)
        ix, iy, iyaw = task.ixy_yaw
        infos: dict[str, Any] = {
            "pose": np.array([(q[ix], q[iy], q[iyaw]) for q in ep.q]), "_pose": ones,
            "goal": np.array(ep.goal), "_goal": ones.copy(),
            "distance": np.array(ep.dist, dtype=np.float64), "_distance": ones.copy(),
            "waypoint": np.array(ep.waypoint, dtype=np.int64), "_waypoint": ones.copy(),
            "t": np.array([k * task.dt for k in ep.steps]), "_t": ones.copy(),
            "is_success": np.array(ep.success, dtype=np.bool_), "_is_success": ones.copy(),
        }
        if failed.any():
            errors = np.full(n, None, dtype=object)
            for i in np.flatnonzero(failed):
                errors[i] = self._errors[i]
            infos["error"], infos["_error"] = errors, failed.copy()
        return infos


# --- rendering (NumPy only) -------------------------------------------------------------------

def _render(
    task: _Task, q: npt.NDArray[np.float64], goal: npt.NDArray[np.float64],
    trail: Sequence[tuple[float, float]], size: int,
) -> npt.NDArray[np.uint8]:
    """A top-down view centred on the start: a 1 m grid, the path, the goal (its heading when
    the task has one), the trail and the robot (body and wheels, front marked)."""
    points = [np.array(task.start[:2]), goal[:2]]
    if task.path is not None:
        points.extend(task.path[:, :2])
    extent = max(task.goal_radius, *(float(np.abs(p - task.start[:2]).max()) for p in points))
    half = extent + 0.5
    scale = size / (2.0 * half)  # pixels per metre
    cx, cy = task.start[0], task.start[1]
    img = np.full((size, size, 3), 235, dtype=np.uint8)

    def to_px(x: float, y: float) -> tuple[float, float]:
        return (x - cx + half) * scale, (half - (y - cy)) * scale  # column, row

    for k in range(-int(half) - 1, int(half) + 2):  # the 1 m grid
        col, row = to_px(cx + k - (cx % 1.0), cy + k - (cy % 1.0))
        if 0 <= int(col) < size:
            img[:, int(col)] = (215, 215, 215)
        if 0 <= int(row) < size:
            img[int(row), :] = (215, 215, 215)

    rows, cols = np.mgrid[0:size, 0:size]
    xs = (cols + 0.5) / scale - half + cx
    ys = half - (rows + 0.5) / scale + cy

    def disc(x: float, y: float, r: float, color: tuple[int, int, int]) -> None:
        r = max(r, 1.5 / scale)
        img[(xs - x) ** 2 + (ys - y) ** 2 <= r * r] = color

    def box(x: float, y: float, yaw: float, length: float, width: float,
            color: tuple[int, int, int]) -> None:
        c, s = math.cos(yaw), math.sin(yaw)
        u = (xs - x) * c + (ys - y) * s
        w = (ys - y) * c - (xs - x) * s
        img[(np.abs(u) <= length / 2) & (np.abs(w) <= width / 2)] = color

    if task.path is not None:
        for p in task.path:
            disc(p[0], p[1], 0.5 * task.goal_tolerance, (160, 160, 220))
    disc(goal[0], goal[1], task.goal_tolerance, (40, 170, 60))
    if task.has_yaw:
        box(goal[0] + 0.15 * math.cos(goal[2]), goal[1] + 0.15 * math.sin(goal[2]), goal[2],
            0.3, 0.02, (20, 110, 40))
    for x, y in trail[-2000:]:
        disc(x, y, 0.01, (90, 120, 200))
    x, y, yaw = q[task.iq["x"]], q[task.iq["y"]], q[task.iq["yaw"]]
    box(x, y, yaw, task.length, 2.0 * task.half_width, (200, 70, 50))
    c, s = math.cos(yaw), math.sin(yaw)
    for j in range(task.W):  # the wheels
        wx, wy = task.axle_x[j], task.side[j] * task.half_width
        box(x + c * wx - s * wy, y + s * wx + c * wy, yaw, 2.0 * task.radius, 0.03,
            (40, 40, 40))
    front = 0.5 * task.length
    disc(x + c * front, y + s * front, 0.025, (250, 220, 60))
    return img


# --- registration -----------------------------------------------------------------------------

if ENV_ID not in gymnasium.registry:
    gymnasium.register(
        id=ENV_ID,
        entry_point="naxle.gym:SkidSteerNavEnv",
        vector_entry_point="naxle.gym:SkidSteerNavVecEnv",
        max_episode_steps=500,
    )
