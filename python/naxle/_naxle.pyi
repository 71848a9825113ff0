"""The compiled core of naxle (Rust, pyo3). Import from ``naxle``, not from here.

Conventions: ``nq`` is the size of the configuration ``q``, ``nv`` the size of the reduced
velocity ``v`` (``nq != nv``: the nonholonomic wheel constraints remove velocities), ``W`` the
number of wheels (``2 * n_axles``). Wheel ``j`` belongs to axle ``j // 2``; even ``j`` is on the
right, odd ``j`` on the left. Every array returned is a new float64 NumPy array; array inputs
accept any array-like (``numpy.asarray`` semantics) and raise ``ConfigError`` ("wrong size of
`q`: expected 26, got 3") on a wrong length or a NaN/infinite entry. Units are SI.
"""

from collections.abc import Callable, Iterator, Mapping, Sequence
from os import PathLike
from typing import Any, ClassVar, Literal, TypeAlias, TypedDict, final

import numpy as np
import numpy.typing as npt

from naxle._sweep import SweepResult

__all__ = [
    "ConfigError",
    "NaxleError",
    "NonFinite",
    "NumericalError",
    "Recording",
    "RecordingError",
    "Robot",
    "Scenario",
    "Sim",
    "SimBatch",
    "SolverError",
    "StepSizeTooSmall",
    "Surface",
    "Terrain",
    "TooManySteps",
    "TorqueSchedule",
    "Trajectory",
    "__version__",
    "grid",
    "load_scenario",
    "read_mcap",
    "scenario",
    "scenarios",
    "simulate",
    "simulate_many",
    "solver_options",
    "sweep",
    "wheel_quantities",
]

__version__: str

_Array: TypeAlias = npt.NDArray[np.float64]
_SurfaceLike: TypeAlias = Surface | str | Mapping[str, Any]
_TerrainLike: TypeAlias = Terrain | Mapping[str, Any] | Sequence[Mapping[str, Any]] | None
_PatchesLike: TypeAlias = Mapping[str, Any] | Sequence[Mapping[str, Any]] | None
_FloatOrArray: TypeAlias = float | _Array
_Controller: TypeAlias = Callable[[float, _Array, _Array], npt.ArrayLike]
_TorqueLike: TypeAlias = (
    str
    | TorqueSchedule
    | Sequence[tuple[float, npt.ArrayLike]]
    | Mapping[str, Any]
    | _Controller
)

class NaxleError(Exception):
    """Base class of every error raised by naxle (a Rust panic, should one happen, arrives as
    a plain ``NaxleError`` too)."""

class ConfigError(NaxleError, ValueError):
    """Invalid input: a parameter out of range ("invalid parameter `body.mass` = -1: ..."),
    a parse error or unknown key ("unknown field `foo`, expected one of ..."), an unknown preset
    or option (the message lists the allowed names), an array of the wrong size ("expected N,
    got M", naming the argument), or a NaN/infinite value (naming the argument and index)."""

class NumericalError(NaxleError, ArithmeticError):
    """A numerical procedure failed (equilibrium search, factorization of the mass matrix)."""

class SolverError(NaxleError, RuntimeError):
    """The time integration failed. The message names the time; ``.trajectory`` (a
    ``Trajectory``) holds the samples up to the failure, with ``.error`` set."""

    trajectory: Trajectory | None
    """The partial trajectory of the failed run (``None`` only on the class itself)."""

class StepSizeTooSmall(SolverError):
    """The adaptive step size fell below its floor (message: time and step)."""

class TooManySteps(SolverError):
    """``max_steps`` steps were spent before ``t_end`` (message: steps and time)."""

class NonFinite(SolverError):
    """The state became NaN or infinite (message: time and state component)."""

class RecordingError(NaxleError, OSError):
    """An MCAP recording could not be written or read: a missing or unreadable file, or a file
    that is not a finished naxle recording. The message names the file. For an error of the
    operating system (no such directory, no space left on the device, permission denied)
    ``errno``, ``strerror`` (the OS message) and ``filename`` are set, and the message reads
    ``[Errno 28] No space left on device: 'run.mcap'``."""

class _Energy(TypedDict):
    kinetic: float
    potential: float
    dissipation: float

class _Power(TypedDict):
    input: float
    traction: float
    rolling: float
    damping: float
    total: float

class _SolverOption(TypedDict):
    default: str | float | int | None
    kind: str
    unit: str
    unset: str
    doc: str

@final
class Robot:
    """A validated, immutable robot model (MODEL.md §1–3).

    ``Robot()`` is the paper's robot (preset ``"paper"``); ``Robot("six_wheel")`` another preset
    (see ``Robot.presets()``); ``Robot(config)`` a dict of the configuration schema (the same as
    the TOML/JSON files; unknown keys are rejected). Robots compare equal, and pickle, by their
    configuration.
    """

    __hash__: ClassVar[None]  # type: ignore[assignment]

    def __new__(cls, config: str | Mapping[str, Any] | None = None) -> Robot:
        """Builds and validates a robot. Raises ``ConfigError`` on an unknown preset, an unknown
        or missing key, or a parameter out of range (e.g. a negative mass)."""

    @staticmethod
    def from_toml(path: str | PathLike[str]) -> Robot:
        """Reads a robot configuration file (TOML). ``OSError`` if it cannot be read,
        ``ConfigError`` if it does not parse or validate."""

    @staticmethod
    def from_json(path: str | PathLike[str]) -> Robot:
        """Reads a robot configuration file (JSON). Errors as ``from_toml``."""

    @staticmethod
    def presets() -> list[str]:
        """Names of the robot presets."""

    def to_dict(self) -> dict[str, Any]:
        """The configuration as a dict; ``Robot(robot.to_dict()) == robot``."""

    @property
    def n_axles(self) -> int:
        """Number of axles ``n``."""

    @property
    def n_wheels(self) -> int:
        """Number of wheels ``W = 2n``."""

    @property
    def nq(self) -> int:
        """Size of the configuration ``q`` (``6 + 10n``)."""

    @property
    def nv(self) -> int:
        """Size of the reduced velocity ``v`` (``6 + 6n``; ``3 + 4n`` for a rigid suspension)."""

    @property
    def q_names(self) -> list[str]:
        """Names of the entries of ``q`` (``x, y, z, roll, pitch, yaw, eta_j, rho_j, theta_w_j,
        theta_m_j, h_j``)."""

    @property
    def v_names(self) -> list[str]:
        """Names of the entries of ``v``."""

    def equilibrium(
        self, x: float = 0.0, y: float = 0.0, yaw: float = 0.0, *, terrain: _TerrainLike = None
    ) -> _Array:
        """The static equilibrium configuration ``q`` (nq,) at planar position ``(x, y)`` and
        heading ``yaw``, on ``terrain`` (default flat: the rest state of the suspension there;
        ``x, y, yaw`` are not solved for). ``NumericalError`` if the search fails;
        ``ConfigError`` for a rigid robot on a non-flat terrain."""

    def forward_dynamics(
        self,
        q: npt.ArrayLike,
        v: npt.ArrayLike,
        tau: npt.ArrayLike,
        surface: _SurfaceLike,
        terrain: _TerrainLike = None,
        *,
        patches: _PatchesLike = None,
    ) -> _Array:
        """The acceleration ``v'`` (nv,) for ``q`` (nq,), ``v`` (nv,) and motor torques
        ``tau`` (W,) on ``surface`` over ``terrain`` (default flat; MODEL.md §7), with the surface
        ``patches`` (default none; as for ``simulate``). ``tau`` is the delivered torque: no motor
        model (``motor.limits``, ``motor.dc``) is applied here."""

    def linearize(
        self,
        q: npt.ArrayLike,
        v: npt.ArrayLike,
        tau: npt.ArrayLike,
        surface: _SurfaceLike,
        terrain: _TerrainLike = None,
        *,
        patches: _PatchesLike = None,
    ) -> tuple[_Array, _Array]:
        """The linearization ``(A, B)`` of the continuous dynamics ``x' = f(x, tau)`` at
        ``x = (q, v)`` and torques ``tau`` on ``surface`` over ``terrain`` (default flat) with the
        surface ``patches`` (default none): ``A = df/dx`` (nq+nv, nq+nv), ``B = df/dtau``
        (nq+nv, W); ``tau`` is the commanded torque, taken through the robot's ``motor.limits``
        (a saturated wheel's column is ~0), or the armature voltage [V] with ``motor.dc`` (then
        ``B`` is per volt).

        The state ``x`` is ``q`` (nq,) followed by ``v`` (nv,), in the order of ``q_names()`` and
        ``v_names()``: the pose ``x, y, z, roll, pitch, yaw``; the lateral and longitudinal
        travels ``eta_j``, ``rho_j`` (integrated constraint coordinates: their rates follow from
        the body velocities, nothing depends on their values, their columns of ``A`` are zero);
        the wheel and motor angles ``theta_w_j``, ``theta_m_j``; the particle heights ``h_j``;
        then the independent velocities. ``f = (q', v')`` with ``q' = S(q) v`` (``velocity``) and
        ``v'`` the forward dynamics. The energy accumulators of a simulation are not part of
        ``x``. Central finite differences with steps ``eps**(1/3) * max(1, |x_i|)``; at a kink of
        the dynamics (traction table saturation, backlash dead zone) they average the one-sided
        slopes. ``ConfigError`` naming ``q``, ``v`` or ``tau`` for a wrong size or a non-finite
        entry."""

    def jacobians(
        self,
        q: npt.ArrayLike,
        v: npt.ArrayLike,
        tau: npt.ArrayLike,
        surface: _SurfaceLike,
        terrain: _TerrainLike = None,
        *,
        patches: _PatchesLike = None,
    ) -> dict[str, _Array]:
        """The analytic Jacobians of the right-hand side at ``(q, v)`` with the motor inputs
        ``tau`` on ``surface`` over ``terrain`` (default flat) with the surface ``patches``
        (default none): a dict of NumPy arrays ``dqdot_dq`` (nq, nq), ``dqdot_dv`` (nq, nv),
        ``dvdot_dq`` (nv, nq), ``dvdot_dv`` (nv, nv) and ``dvdot_dtau`` (nv, W), rows and columns
        in the order of ``q_names()`` and ``v_names()``.

        Exact to round-off (forward-mode derivatives of the same formulas the right-hand side
        evaluates, with the model's structure: O(W) work), where ``linearize`` differences. At a
        kink of the dynamics (traction-table saturation, the slip ratio's ``max``, a wheel
        leaving the ground, the backlash dead zone, the motor envelope) the derivative of the
        branch taken at this point, not an average. ``tau`` is the commanded input, as in
        ``linearize``. ``ConfigError`` naming ``q``, ``v`` or ``tau`` for a wrong size or a
        non-finite entry."""

    def velocity(self, q: npt.ArrayLike, v: npt.ArrayLike) -> _Array:
        """``q' = S(q) v`` (nq,) for ``q`` (nq,) and ``v`` (nv,)."""

    def mass_matrix(self, q: npt.ArrayLike) -> _Array:
        """The mass matrix ``H(q)`` (nq, nq) of the unconstrained coordinates."""

    def reduced_mass_matrix(self, q: npt.ArrayLike) -> _Array:
        """The reduced mass matrix ``H̄ = Sᵀ H S`` (nv, nv), symmetric positive definite."""

    def null_space(self, q: npt.ArrayLike) -> _Array:
        """The null-space basis ``S(q)`` (nq, nv) of the constraints: ``A S = 0``."""

    def constraint_matrix(self, q: npt.ArrayLike) -> _Array:
        """The constraint matrix ``A(q)`` (rows, nq) of the nonholonomic constraints
        ``A q' = 0``."""

    def energy(
        self, q: npt.ArrayLike, v: npt.ArrayLike, terrain: _TerrainLike = None
    ) -> _Energy:
        """Energies at ``(q, v)`` over ``terrain`` (default flat) as floats: ``kinetic`` ``T``,
        ``potential`` ``U`` (springs, gravity, motor joints) and ``dissipation`` (the Rayleigh
        function ``D``)."""

    def power(
        self,
        q: npt.ArrayLike,
        v: npt.ArrayLike,
        tau: npt.ArrayLike,
        surface: _SurfaceLike,
        terrain: _TerrainLike = None,
        *,
        patches: _PatchesLike = None,
    ) -> float:
        """``dE/dt`` of MODEL.md §10 (``E = T + U``) at ``(q, v)`` with torques ``tau`` (on
        ``surface`` over ``terrain`` with the surface ``patches``, defaults flat and none):
        ``input + traction + rolling - damping``. The terms are in ``power_terms``."""

    def power_terms(
        self,
        q: npt.ArrayLike,
        v: npt.ArrayLike,
        tau: npt.ArrayLike,
        surface: _SurfaceLike,
        terrain: _TerrainLike = None,
        *,
        patches: _PatchesLike = None,
    ) -> _Power:
        """The power balance terms as floats [W]: ``input`` (``Σ τ θm'``), ``traction``
        (``≤ 0``), ``rolling`` (rolling resistance), ``damping`` (``2D``) and ``total``
        (``= power(...)``)."""

    def wheel_state(
        self,
        q: npt.ArrayLike,
        v: npt.ArrayLike,
        surface: _SurfaceLike,
        terrain: _TerrainLike = None,
        *,
        patches: _PatchesLike = None,
    ) -> dict[str, _Array]:
        """Per-wheel quantities at ``(q, v)``, each a (W,) array, keyed as ``wheel_quantities()``
        lists them (with units and meanings): ``normal_load`` [N], ``slip_ratio``,
        ``slip_angle`` [rad], ``slip_velocity`` [m/s], ``longitudinal_slip`` (``r θw − ρ`` [m]),
        ``lateral_slip`` (``η`` [m]), ``force_x``, ``force_y`` [N], ``rolling_moment`` [N·m],
        ``rho_dot``, ``eta_dot`` [m/s], ``upper_compression``, ``lower_compression`` [m],
        ``terrain_height`` (the terrain under the contact point [m]), ``surface`` (the index of
        the surface of largest weight under it: 0 ``surface``, then those of ``patches`` in
        order, as ``Trajectory.surface_labels`` lists them)."""

    def __reduce__(self) -> tuple[type[Robot], tuple[dict[str, Any]]]:
        """Pickles by configuration."""

    def __eq__(self, value: object, /) -> bool:
        """Equal when the configurations are equal."""

@final
class Surface:
    """A validated surface: traction model, rolling resistance, regularization speed.

    ``Surface("loose_gravel")`` is a preset (``Surface.presets()``); ``Surface(dict)`` a table
    of parameters as in the configuration files (``{"preset": "ice", "rolling_resistance":
    0.02}`` starts from a preset). Surfaces compare equal, and pickle, by their configuration.
    """

    __hash__: ClassVar[None]  # type: ignore[assignment]

    def __new__(cls, config: _SurfaceLike) -> Surface:
        """Builds and validates a surface; ``ConfigError`` on an unknown preset (the message
        lists the presets), an unknown key or a parameter out of range."""

    @staticmethod
    def presets() -> list[str]:
        """Names of the surface presets (MODEL.md §8.4)."""

    @property
    def config(self) -> str | dict[str, Any]:
        """The configuration: a preset name or a dict; ``Surface(s.config) == s``."""

    @property
    def rolling_resistance(self) -> float:
        """Rolling-resistance coefficient ``μ_r``."""

    @property
    def v_eps(self) -> float:
        """Regularization speed ``v_ε`` [m/s] of the slip ratio and angle."""

    def __reduce__(self) -> tuple[type[Surface], tuple[str | dict[str, Any]]]:
        """Pickles by configuration."""

    def __eq__(self, value: object, /) -> bool:
        """Equal when the configurations are equal."""

@final
class Terrain:
    """The ground's shape ``z = f(x, y)`` (MODEL.md v2 §3.1): the sum of terrain components
    (none: flat ground).

    ``Terrain(spec)`` takes a component dict (``{"kind": "ridge", "position": 1.0, "width": 0.3,
    "height": 0.03}``), a list of them, or ``None`` (flat). Kinds: ``flat``, ``plane``
    (``slope``, ``height``), ``waves`` (``amplitude``, ``wavelength``, ``direction_deg``,
    ``phase``), ``ridge`` (``position``, ``width``, ``height``, ``direction_deg``), ``bump``
    (``center``, ``radius``, ``height``) and ``grid`` (``origin``, ``spacing``, ``heights`` rows
    along y, or ``file``: a CSV or .npy path). Height maps from NumPy:
    ``Terrain.grid(heights, origin=(x0, y0), spacing=(dx, dy))``. Invalid input raises
    ``ConfigError`` naming the field (``terrain[2].wavelength``). Terrains compare equal, and
    pickle, by their components.
    """

    __hash__: ClassVar[None]  # type: ignore[assignment]

    def __new__(
        cls, spec: Mapping[str, Any] | Sequence[Mapping[str, Any]] | Terrain | None = None
    ) -> Terrain:
        """Builds and validates a terrain."""

    @classmethod
    def grid(
        cls,
        heights: npt.ArrayLike,
        origin: tuple[float, float] | Sequence[float] | None = None,
        spacing: tuple[float, float] | Sequence[float] | None = None,
    ) -> Terrain:
        """A height map from a 2-D array (``n_y`` rows along y of ``n_x`` heights, at least
        2 × 2): row ``k`` at ``y0 + k dy``, column ``i`` at ``x0 + i dx`` (defaults: origin
        ``(0, 0)``, spacing ``(1, 1)``). Bicubic Catmull–Rom between samples; clamped outside."""

    @staticmethod
    def kinds() -> list[tuple[str, str]]:
        """The component kinds with a one-line description each."""

    def height(self, x: npt.ArrayLike, y: npt.ArrayLike) -> _FloatOrArray:
        """Height ``f(x, y)`` [m]; vectorised: arrays broadcast like NumPy, two numbers give a
        float."""

    def gradient(
        self, x: npt.ArrayLike, y: npt.ArrayLike
    ) -> tuple[_FloatOrArray, _FloatOrArray]:
        """The gradient ``(∂f/∂x, ∂f/∂y)``; vectorised like ``height``."""

    @property
    def is_flat(self) -> bool:
        """Whether the terrain is flat ground ``z = 0``."""

    @property
    def config(self) -> list[dict[str, Any]]:
        """The components as a list of dicts (the scenario-file schema)."""

    def __len__(self) -> int:
        """Number of components."""

    def __reduce__(self) -> tuple[type[Terrain], tuple[list[dict[str, Any]]]]:
        """Pickles by components."""

    def __eq__(self, value: object, /) -> bool:
        """Equal when the components are equal."""

@final
class TorqueSchedule:
    """A piecewise-constant torque schedule: ``TorqueSchedule([(t0, tau0), (t1, tau1), ...])``
    with start times strictly increasing and every ``tau`` of the same length ``W``; ``tau_k``
    holds on ``[t_k, t_{k+1})``, the last one to the end, and the torque is zero before ``t0``.
    The length is checked against the robot when simulated."""

    __hash__: ClassVar[None]  # type: ignore[assignment]

    def __new__(cls, segments: Sequence[tuple[float, npt.ArrayLike]]) -> TorqueSchedule:
        """Validates the schedule; ``ConfigError`` on decreasing times, unequal lengths, NaN."""

    @staticmethod
    def paper(n_wheels: int = 4) -> TorqueSchedule:
        """The paper's schedule (MODEL.md §11): all wheels 1 N·m on [0, 1); left wheels 2,
        right wheels 0 on [1, 2); 0 after."""

    @property
    def segments(self) -> list[tuple[float, _Array]]:
        """The ``(t_start, tau)`` entries."""

    @property
    def n_wheels(self) -> int:
        """Length ``W`` of each torque vector."""

    def at(self, t: float) -> _Array:
        """The torques (W,) in force at time ``t``."""

    def __len__(self) -> int:
        """Number of segments."""

    def __reduce__(self) -> tuple[type[TorqueSchedule], tuple[list[tuple[float, _Array]]]]:
        """Pickles by its segments."""

    def __eq__(self, value: object, /) -> bool:
        """Equal when the segments are equal."""

@final
class Trajectory:
    """The result of ``simulate``: ``T`` samples on the output grid ``0, dt_out, 2 dt_out, ...,
    t_end`` (the end time is always included). Each attribute access returns new arrays."""

    @property
    def t(self) -> _Array:
        """Sample times (T,) [s]."""

    @property
    def q(self) -> _Array:
        """Configurations (T, nq)."""

    @property
    def v(self) -> _Array:
        """Reduced velocities (T, nv)."""

    @property
    def tau(self) -> _Array:
        """Motor torques in force (T, W) [N·m]: the delivered torques (the commanded ones
        clamped by the robot's ``motor.limits``, if any; with ``motor.dc`` the motors' torques for
        the commanded voltages)."""

    @property
    def wheels(self) -> dict[str, _Array]:
        """Per-wheel outputs, each (T, W), keyed as ``wheel_quantities()`` lists them (the keys
        of ``Robot.wheel_state``)."""

    @property
    def energy(self) -> dict[str, _Array]:
        """Energies, each (T,) [J]: ``kinetic``, ``potential``, ``input_work`` (cumulative motor
        work), ``dissipated`` (cumulative losses) and ``balance_residual``
        (``E(t) − E(0) − (input_work − dissipated)``, zero up to the solver tolerance)."""

    @property
    def sensors(self) -> dict[str, dict[str, Any]]:
        """The sensor logs of a run with ``sensors=``: a dict name → ``{"t": (K,), channel: (K,
        width), ..., "truth": {channel: (K, width), ...}}`` (channels per kind: docs/sensors.md);
        empty without sensors."""

    @property
    def stats(self) -> dict[str, int]:
        """Solver statistics: ``rhs_evaluations``, ``accepted_steps``, ``rejected_steps``."""

    @property
    def error(self) -> str | None:
        """``None`` for a complete run; the message of the failure for the partial trajectory
        attached to a ``SolverError``."""

    @property
    def t_final(self) -> float:
        """The time reached (``t_end`` for a complete run)."""

    @property
    def robot(self) -> Robot:
        """The robot simulated."""

    @property
    def surface(self) -> Surface:
        """The surface simulated."""

    @property
    def terrain(self) -> Terrain:
        """The terrain simulated."""

    @property
    def patches(self) -> list[dict[str, Any]]:
        """The surface patches simulated, as a list of dicts (the schema of ``simulate``'s
        ``patches``; empty for none)."""

    @property
    def surface_labels(self) -> list[str]:
        """Labels of the surfaces by the index of the per-wheel output ``surface``: 0 the base
        ``surface``, then the surfaces of ``patches`` in order (a preset name, ``table``, or
        ``<preset> (modified)``)."""

    @property
    def q_names(self) -> list[str]:
        """Names of the columns of ``q``."""

    @property
    def v_names(self) -> list[str]:
        """Names of the columns of ``v``."""

    def __len__(self) -> int:
        """Number of samples ``T``."""

    def to_mcap(
        self,
        path: str | PathLike[str],
        *,
        forces: bool = False,
        time_base: Literal["sim", "wall"] = "sim",
        live: int | None = None,
        live_host: str = "127.0.0.1",
        realtime: float | None = None,
        view_rate: float = 25.0,
    ) -> None:
        """Writes the trajectory to an MCAP file at ``path``, in the layout of ``naxle run``
        (protobuf topics: the exact record ``/naxle/trajectory``, the viewer topics
        ``/naxle/body``, ``/naxle/wheels``, ``/naxle/energy`` and ``/tf``, the scene, the trail
        and the terrain; with ``sensors=``, one
        topic ``/naxle/sensors/<name>`` per sensor; a ``naxle`` metadata record with the robot,
        surface, torque and solver configuration; a ``naxle.error`` record for a failed run;
        ``docs/recording.md``). ``read_mcap`` reads it back with ``t``, ``q``, ``v`` and the
        sensor logs equal bit for bit. ``forces=True`` adds the traction arrows
        (``/naxle/forces``); ``time_base="wall"`` stamps the messages from now instead of 0.
        ``live=PORT`` serves the run on a Foxglove WebSocket (``live_host``, default
        ``127.0.0.1``) while it is written, at ``realtime`` times real time (``None``: as fast
        as possible). ``view_rate`` is the rate in Hz of the viewer topics (``/tf``,
        ``/naxle/body``, ``/naxle/wheels``, …; ``float("inf")``: every sample); the exact
        record ``/naxle/trajectory`` has every sample. Raises ``RecordingError`` (an
        ``OSError``) when the file cannot be written and ``ValueError`` for a bad option."""

@final
class Recording:
    """A recording read back by ``read_mcap``: the arrays of a ``Trajectory`` and the file's
    metadata. Each attribute access returns new arrays."""

    @property
    def path(self) -> str:
        """The file."""

    @property
    def t(self) -> _Array:
        """Sample times (T,) [s]."""

    @property
    def q(self) -> _Array:
        """Configurations (T, nq)."""

    @property
    def v(self) -> _Array:
        """Reduced velocities (T, nv)."""

    @property
    def tau(self) -> _Array:
        """Motor torques in force (T, W) [N·m]: the delivered torques (the commanded ones
        clamped by the robot's ``motor.limits``, if any; with ``motor.dc`` the motors' torques for
        the commanded voltages)."""

    @property
    def wheels(self) -> dict[str, _Array]:
        """Per-wheel outputs, each (T, W), with the keys of ``Trajectory.wheels`` (a quantity
        absent from an older file: ``terrain_height`` 0 before model v2, anything else NaN)."""

    @property
    def energy(self) -> dict[str, _Array]:
        """Energies, each (T,) [J]: ``kinetic``, ``potential``, ``input_work``, ``dissipated``,
        ``balance_residual``."""

    @property
    def stats(self) -> dict[str, Any]:
        """Solver statistics of the run (``rhs_evaluations``, ``accepted_steps``,
        ``rejected_steps``), from the metadata."""

    @property
    def metadata(self) -> dict[str, Any]:
        """The ``naxle`` metadata record; JSON values (``robot``, ``surface``, ``solver``,
        ``stats``, ...) parsed."""

    @property
    def error(self) -> str | None:
        """The message of the ``naxle.error`` record of a failed run, else ``None``."""

    @property
    def sensors(self) -> dict[str, dict[str, Any]]:
        """The sensor logs of the recording's ``/naxle/sensors/<name>`` topics, as
        ``Trajectory.sensors``: a dict name → ``{"t": (K,), channel: (K, width), ..., "truth":
        {channel: (K, width), ...}}``; empty for a recording without sensors."""

    @property
    def q_names(self) -> list[str]:
        """Names of the columns of ``q``."""

    @property
    def v_names(self) -> list[str]:
        """Names of the columns of ``v``."""

    @property
    def robot(self) -> Robot | None:
        """The recorded robot, rebuilt from the metadata (``None`` if it cannot be)."""

    @property
    def warnings(self) -> list[str]:
        """What could not be read as it should though the rest could (for example per-wheel
        outputs that could not be recomputed from the exact record); empty for a sound file."""

    def __len__(self) -> int:
        """Number of samples ``T``."""

def read_mcap(path: str | PathLike[str]) -> Recording:
    """Reads an MCAP recording written by ``naxle run`` or ``Trajectory.to_mcap``. Raises
    ``RecordingError`` (a ``NaxleError`` and an ``OSError``) naming the path when the file is
    missing, unreadable, or not a finished naxle recording."""

def grid(**axes: Sequence[Any]) -> list[dict[str, Any]]:
    """The cartesian product of the axes, as a list of override dicts for ``sweep``. Keys are
    dotted paths into the scenario configuration (pass them with ``**{"robot.body.mass":
    [...]}``); the first axis varies slowest::

        naxle.grid(surface=["ice", "loose_gravel"], **{"robot.body.mass": [10, 12]})
        # [{"surface": "ice", "robot.body.mass": 10}, {"surface": "ice", ...: 12}, ...]
    """

def sweep(
    base: Mapping[str, Any] | str,
    variations: Sequence[Mapping[str, Any]],
    *,
    metrics: Sequence[str] | None = None,
    executor: Any = None,
    chunk_size: int | None = None,
    threads: int | None = None,
    trajectories: bool = False,
    as_frame: bool = False,
) -> SweepResult | Any:
    """Runs ``base`` once per variation and returns a table with one row per run.

    ``base``: a job dict as for ``simulate_many`` (``robot``: a ``Robot``, a configuration dict
    or a preset name, default ``"paper"``; ``surface``: a ``Surface``, dict or preset name;
    ``torque``: ``"paper"``, a ``TorqueSchedule`` or a list of ``(t_start, tau)`` — callables
    are rejected; ``t_end``; the solver options of ``solver_options()`` as keys; ``q0``/``v0``;
    also ``solver`` and ``initial`` tables as in a scenario file), or a scenario preset name
    (``"paper-case1"``).

    ``variations``: a list of override dicts ``{dotted path: value}`` applied in order to the
    scenario configuration (``robot``, ``surface``, ``torque``, ``solver``, ``t_end``,
    ``initial``), e.g. ``{"surface": "ice", "robot.body.mass": 12.0}``, or ``grid(...)``. A
    path into a preset name expands the preset first (``robot.body.mass`` on ``"paper"``).
    Every path is checked before anything runs: a path that is not in the configuration raises
    ``ConfigError`` naming it.

    Returns a ``SweepResult``: a dict of NumPy arrays with one column per override key, then
    the metrics: final pose ``x y z roll pitch yaw``, ``distance`` (x–y path length),
    ``heading_change``, ``lateral_deviation`` (largest distance from the initial heading line),
    ``max_slip_ratio``, ``max_slip_angle``, ``energy_used`` (input work), ``dissipated``,
    ``balance_residual``, ``wall_time`` [s] (float64), ``rhs_evaluations``, ``accepted_steps``,
    ``rejected_steps`` (int64) and ``error`` (``str`` or ``None``). A failed run (an override
    that makes the configuration invalid, or a solver failure) has its message in ``error`` and
    NaN metrics; it never stops the sweep. ``metrics`` selects metric columns (``error`` is
    always kept). ``.to_pandas()`` gives a DataFrame; ``as_frame=True`` returns one directly.

    Without ``executor`` the runs go through the Rust sweep on ``threads`` threads (default:
    the number of CPUs) with the GIL released. With an executor (any
    ``concurrent.futures.Executor``, or a ``dask.distributed.Client``) the variations are sent
    in chunks of ``chunk_size`` (default ``ceil(n / (2 * workers))``, or 8 when the number of
    workers is unknown) to ``naxle._sweep_chunk`` as JSON text and dicts; results come back in
    order. ``trajectories=True`` (local only) keeps every run's ``Trajectory`` in
    ``result.trajectories``.

    Ctrl-C (SIGINT) during a local sweep stops the running runs after their current step and
    starts no other; the ``KeyboardInterrupt`` raised has ``.result``, the table of the runs
    that ran (an interrupted one with ``error`` "interrupted at t = …"). With an executor,
    Ctrl-C interrupts the wait for the results as Python does.
    """

def _sweep_run(
    base_json: str, variations_json: str, threads: int | None = None, trajectories: bool = False
) -> list[tuple[dict[str, Any], Trajectory | None]]:
    """Runs a sweep from JSON (``variations_json``: a list of lists of ``[path, value]``):
    ``[(metrics dict, Trajectory | None), ...]`` in the order of the variations."""

_FLOAT_METRICS: list[str]
"""Names of the float metrics of a sweep row (from ``naxle_core::sweep``)."""
_INT_METRICS: list[str]
"""Names of the integer metrics (solver statistics) of a sweep row."""

def _sweep_check(base_json: str, variations_json: str) -> None:
    """Checks the base and every override path of a sweep; runs nothing."""

def _scenario_config(name: str) -> dict[str, Any]:
    """The scenario configuration (JSON form) of a scenario preset."""

@final
class Sim:
    """A stepping simulator of one robot: ``reset`` it, then ``step(tau)`` advances exactly ``dt``
    seconds with the torques ``tau`` (W,) held.

    ``patches`` as for ``simulate``; ``dt`` [s] is the step period; the solver options are those
    of ``simulate``
    (``solver_options()``), except that the fixed step of ``rk4``/``implicit``/``implicit_euler``
    is ``rk4_dt`` (``simulate``'s ``dt``) and there is no ``dt_out``; an RK4 step beyond its
    stability limit gives a ``RuntimeWarning`` as in ``simulate``. The integrator restarts at every step boundary (adaptive inside
    with RK45), so ``N`` steps with torques ``tau_k`` give what ``simulate`` gives with the
    schedule ``[(k * dt, tau_k)]``. ``max_steps`` is a budget per step. Starts at the
    equilibrium (``reset()``). Bad arguments raise ``ConfigError`` naming the argument.

    ``sensors``: a list of sensor dicts (the ``[[sensor]]`` tables of a scenario file,
    docs/sensors.md), measured after every reset and step on the step grid (each period an
    integer multiple of ``dt``); ``seed`` (int) seeds their noise; ``measurements`` holds the
    latest.
    """

    def __new__(
        cls,
        robot: Robot,
        surface: _SurfaceLike,
        *,
        terrain: _TerrainLike = None,
        patches: _PatchesLike = None,
        dt: float,
        method: str | None = None,
        rtol: float | None = None,
        atol: float | None = None,
        h0: float | None = None,
        h_max: float | None = None,
        rk4_dt: float | None = None,
        max_steps: int | None = None,
        sensors: Sequence[Mapping[str, Any]] | None = None,
        seed: int = 0,
    ) -> Sim: ...
    def reset(
        self,
        q0: npt.ArrayLike | None = None,
        v0: npt.ArrayLike | None = None,
        seed: int | None = None,
    ) -> None:
        """Resets to ``t = 0`` at ``q0`` (nq,) (default: the equilibrium at the origin on the
        terrain) and ``v0`` (nv,) (default zero); the energy integrals and statistics restart.

        ``seed`` (int): restarts the sensors' noise streams from it first (Gymnasium's
        ``reset(seed=...)``); without it they go on. The sensors measure the new state.

        ``ConfigError`` naming ``q0``/``v0`` for a wrong size or a non-finite value."""

    @property
    def measurements(self) -> dict[str, dict[str, Any] | None]:
        """The latest measurement of each sensor: a dict name → ``{"t": float, channel: (width,),
        ..., "truth": {channel: (width,), ...}}``, or ``None`` for a sensor that has not measured
        yet; empty without sensors."""

    def step(self, tau: npt.ArrayLike) -> tuple[_Array, _Array]:
        """Advances exactly ``dt`` with the torques ``tau`` (W,) [N·m] held (armature voltages [V]
        with ``motor.dc``); returns the new ``(q, v)`` (copies).

        ``ConfigError`` for a ``tau`` of the wrong size or with NaN/inf (nothing changes then).
        A failed integration raises the ``SolverError`` subclass (``TooManySteps``,
        ``StepSizeTooSmall``, ``NonFinite``) and leaves the state, ``t`` and the energies at the
        start of the failed step, so the caller may retry with other torques or ``reset``."""

    def transition(
        self, q: npt.ArrayLike, v: npt.ArrayLike, tau: npt.ArrayLike
    ) -> tuple[list[float], list[float]]:
        """The pure transition ``(q, v, tau) -> (q', v')`` of one step in one call: ``reset(q, v)``
        then ``step(tau)``; returns the new ``(q, v)`` as lists of floats.

        For loops that step from states they hold themselves (``naxle.gym``): every call starts
        at ``t = 0`` with a fresh integrator, so equal arguments give equal results whatever came
        before, as ``reset`` + ``step`` do, without their two calls and four array conversions.
        ``q`` (nq,), ``v`` (nv,) and ``tau`` (W,) are array-likes (lists of floats are the fast
        path); lists come back because a caller reading a few entries in Python does so faster
        from a list than from an array (``numpy.asarray`` makes arrays of them). The simulator
        is left as ``step`` leaves it (``t = dt``; ``q``, ``v``, ``tau``, ``wheels``, ``energy``
        and ``measurements`` those of the transition).

        ``ConfigError`` naming ``q``/``v``/``tau`` for a wrong size or a NaN/inf (nothing changes
        then). A failed integration raises the ``SolverError`` subclass and leaves the simulator
        as ``reset(q, v)`` leaves it."""

    def set_state(self, q: npt.ArrayLike, v: npt.ArrayLike) -> None:
        """Sets the state to ``(q, v)`` without resetting ``t``, the energy integrals or the
        integrator's step-size proposal (``reset`` restarts all of them)."""

    def transition_jacobians(self, tau: npt.ArrayLike) -> tuple[_Array, _Array]:
        """The discrete Jacobians ``(A_d, B_d)`` of one step from the current state with torques
        ``tau`` (W,): ``A_d`` (nq+nv, nq+nv) and ``B_d`` (nq+nv, W) of ``x+ = step(x, tau)`` with
        ``x = (q, v)``.

        Central finite differences with scaled steps ``h_i = eps**(1/3) * max(1, |x_i|)``
        (about 6e-6), on copies of the simulator (this one is unchanged); about 1e-10 relative
        for a smooth step map (RK4); with RK45 the adaptive step choice adds an error of about
        the local error estimate over ``h`` (use ``rtol <= 1e-8``). The travels ``eta_j, rho_j``
        of ``q`` are integrated constraint coordinates (their rates follow from ``v``; nothing
        depends on their values): their columns of ``A_d`` are unit vectors. Costs
        ``2 (nq + nv + W)`` steps."""

    @property
    def t(self) -> float:
        """Simulated time [s]: ``k * dt`` after ``k`` steps since the last reset."""

    @property
    def dt(self) -> float:
        """The step period [s]."""

    @property
    def q(self) -> _Array:
        """The configuration (nq,) (a copy)."""

    @property
    def v(self) -> _Array:
        """The independent velocity (nv,) (a copy)."""

    @property
    def tau(self) -> _Array:
        """The torques of the last step (W,) (zero after a reset)."""

    @property
    def wheels(self) -> dict[str, _Array]:
        """Per-wheel outputs at the current state, each (W,), keyed as ``wheel_quantities()`` lists
        them (evaluated with the torques of the last step)."""

    @property
    def energy(self) -> dict[str, float]:
        """Energies [J]: ``kinetic``, ``potential`` (now), ``input_work``, ``dissipated`` (since the
        last reset) and ``balance_residual`` (``E − E(0) − (input_work − dissipated)``)."""

    @property
    def stats(self) -> dict[str, int]:
        """Solver statistics since the last reset: ``rhs_evaluations``, ``accepted_steps``,
        ``rejected_steps``."""

    @property
    def robot(self) -> Robot:
        """The robot."""

@final
class SimBatch:
    """``n`` independent stepping simulators stepped together in Rust threads (the GIL released).

    ``robots`` is one ``Robot`` (shared by all ``n``) or a list of ``n`` robots with the same
    ``nq``, ``nv`` and ``W``; the other arguments as for ``Sim`` (``threads``: default the number
    of CPUs, at most ``n``). ``step(tau)`` takes ``(n, W)`` torques (or ``(W,)`` for all) and
    returns the stacked ``(q (n, nq), v (n, nv))``. A robot whose step fails is marked
    (``failed``, ``errors``) and skipped until the next ``reset``; the others go on.

    ``sensors`` and ``seed`` as for ``Sim``; robot ``i``'s noise is seeded with ``seed + i``;
    ``measurements`` is a list of ``n`` dicts.
    """

    def __new__(
        cls,
        robots: Robot | Sequence[Robot],
        n: int,
        surface: _SurfaceLike,
        *,
        terrain: _TerrainLike = None,
        patches: _PatchesLike = None,
        dt: float,
        threads: int | None = None,
        method: str | None = None,
        rtol: float | None = None,
        atol: float | None = None,
        h0: float | None = None,
        h_max: float | None = None,
        rk4_dt: float | None = None,
        max_steps: int | None = None,
        sensors: Sequence[Mapping[str, Any]] | None = None,
        seed: int = 0,
    ) -> SimBatch: ...
    def reset(
        self,
        q0: npt.ArrayLike | None = None,
        v0: npt.ArrayLike | None = None,
        seed: int | None = None,
    ) -> None:
        """Resets every robot to ``t = 0`` and clears the failure marks: ``q0`` (nq,) for all or
        (n, nq) per robot (default: each robot's equilibrium), ``v0`` (nv,) or (n, nv) (default
        zero). ``ConfigError`` naming ``q0``/``v0`` for other shapes or non-finite values.

        ``seed`` (int): restarts the sensors' noise streams first, robot ``i``'s from ``seed + i``."""

    @property
    def measurements(self) -> list[dict[str, dict[str, Any] | None]]:
        """The latest measurement of each sensor of each robot: a list of ``n`` dicts as
        ``Sim.measurements``."""

    def step(self, tau: npt.ArrayLike) -> tuple[_Array, _Array]:
        """Steps every robot that has not failed by ``dt`` with its row of ``tau`` ((n, W), or
        (W,) for all), in Rust threads with the GIL released; returns the stacked
        ``(q (n, nq), v (n, nv))`` (copies).

        ``ConfigError`` for another shape or a NaN/inf torque (then no robot moves). A robot
        whose integration fails is marked in ``failed`` with its message in ``errors``, keeps
        its last state and is skipped until ``reset``; the others go on."""

    @property
    def n(self) -> int:
        """Number of robots."""

    @property
    def threads(self) -> int:
        """Threads used by ``step``."""

    @property
    def dt(self) -> float:
        """The step period [s]."""

    @property
    def t(self) -> _Array:
        """Times (n,) [s] (a failed robot stays at its last completed step)."""

    @property
    def q(self) -> _Array:
        """Configurations (n, nq) (a copy)."""

    @property
    def v(self) -> _Array:
        """Velocities (n, nv) (a copy)."""

    @property
    def failed(self) -> npt.NDArray[np.bool_]:
        """Whether each robot has failed since the last reset (n,) bool."""

    @property
    def errors(self) -> list[str | None]:
        """The error message of each robot's failed step since the last reset (``None`` where it
        has not failed)."""

    def __len__(self) -> int:
        """Number of robots."""

def simulate(
    robot: Robot,
    surface: _SurfaceLike,
    torque: _TorqueLike,
    t_end: float,
    *,
    terrain: _TerrainLike = None,
    patches: _PatchesLike = None,
    q0: npt.ArrayLike | None = None,
    v0: npt.ArrayLike | None = None,
    method: str | None = None,
    rtol: float | None = None,
    atol: float | None = None,
    h0: float | None = None,
    h_max: float | None = None,
    dt: float | None = None,
    max_steps: int | None = None,
    dt_out: float | None = None,
    control_period: float | None = None,
    live: int | None = None,
    live_host: str = "127.0.0.1",
    realtime: float | None = None,
    sensors: Sequence[Mapping[str, Any]] | None = None,
    seed: int = 0,
) -> Trajectory:
    """Simulates ``robot`` on ``surface`` over ``terrain`` (a ``Terrain``, a component dict or
    list of them; default flat) from ``t = 0`` to ``t_end`` [s].

    ``patches``: surface patches (friction zones; docs/terrain.md, "Surface patches"), a patch
    dict or a list of them (later ones on top; default none: ``surface`` everywhere). A patch is
    ``{"surface": "ice" or a surface dict, "region": {...}, "blend": 0.05}`` with a region
    ``{"kind": "rectangle", "corners": [x0, y0, x1, y1], "angle_deg": 0}``, ``{"kind": "circle",
    "center": [x, y], "radius": r}``, ``{"kind": "polygon", "points": [[x, y], ...]}``,
    ``{"kind": "half_plane", "point": [x, y], "normal": [nx, ny]}`` (the side the normal points
    to) or a friction map ``{"kind": "grid", "origin": [x0, y0], "spacing": [dx, dy],
    "surfaces": [...], "index": [[...], ...]}`` (rows along y of indices into ``surfaces``, -1
    for none; a grid patch has no ``surface``); NumPy arrays are accepted for the lists. The
    traction blends across a boundary over ``blend`` metres (0: a switch). A bad patch raises
    ``ConfigError`` naming ``patches[k].<field>``. The per-wheel output ``surface`` is the index
    of the surface under each wheel (``Trajectory.surface_labels``).

    ``torque``: ``"paper"`` (the paper's schedule), a ``TorqueSchedule``, a list of
    ``(t_start, tau)`` pairs, a drive controller run in Rust, or a controller: a callable
    ``(t, q, v) -> tau`` (W,) called every ``control_period`` seconds from ``t = 0`` and held in
    between (zero-order hold); ``control_period`` is required for a callable and rejected
    otherwise. The integrator restarts at every breakpoint and control tick.

    A drive controller is a dict with the keys of a scenario's ``[drive]`` table
    (docs/control.md), called every ``period`` seconds inside the integration loop with no
    Python call: ``{"controller": "twist", "kp": 0.05, "ki": 1.0, "tau_max": 1.5, "chi": 1.0,
    "period": 0.001, "schedule": [(t_start, v, omega), ...]}`` (commanded forward speed [m/s]
    and yaw rate [rad/s]; ``chi`` the ICR expansion factor, default 1; ``period`` default
    0.001 s) or ``{"controller": "wheel_speed", "kp", "ki", "tau_max", "period", "schedule":
    [(t_start, [omega_0, ..., omega_{W-1}]), ...]}`` (wheel rates [rad/s]): a per-wheel PI
    (gains ``kp`` [N·m·s/rad], ``ki`` [N·m/rad] ``>= 0``) with anti-windup and the torque limit
    ``tau_max`` [N·m] ``> 0`` (with ``motor.dc`` the outputs and ``tau_max`` are volts, the gains
    V·s/rad and V/rad). A bad value raises ``ConfigError`` naming ``torque.<field>``
    (``torque.kp``, ``torque.schedule[1].t_start``).

    ``q0`` (nq,): initial configuration (default: ``robot.equilibrium(terrain=terrain)``);
    ``v0`` (nv,):
    initial velocity (default zero).

    The solver options are those of a scenario's ``[solver]`` table (``solver_options()``
    lists them with their defaults): ``method`` (``"rk45"``, adaptive Dormand–Prince with
    tolerances ``rtol``/``atol``, first step ``h0``, largest step ``h_max``; ``"rodas"``,
    the adaptive L-stable Rosenbrock RODAS4 with the same options, for stiff runs; or
    ``"rk4"``, ``"implicit"`` (ROS2) or ``"implicit_euler"``, fixed step ``dt``), ``max_steps`` (step
    budget) and ``dt_out`` (output period, dense output). ``None`` (the default of each) means
    the core's default. An RK4 ``dt`` beyond RK4's linear stability limit for the robot and
    surface at standstill (0.1–0.8 ms for the paper robot, by surface) gives a
    ``RuntimeWarning``.

    ``live=PORT`` serves the run on a Foxglove WebSocket while it is simulated (on
    ``live_host``, default ``127.0.0.1``; docs/recording.md), paced at ``realtime`` times real
    time (``None``: as fast as possible): open ``ws://localhost:PORT`` in Foxglove. The call
    returns when the live view has shown the whole run. A port in use raises ``RecordingError``;
    ``realtime`` without ``live`` or not finite and > 0 raises ``ValueError``.

    ``sensors``: a list of sensor dicts, the ``[[sensor]]`` tables of a scenario file
    (docs/sensors.md: ``imu``, ``encoders``, ``motor_torque``, ``gnss``, ``odometry``), each
    period an integer multiple of ``dt_out``; their noise is seeded by ``seed`` (int, default 0;
    the same seed gives the same measurements). ``Trajectory.sensors`` holds their logs. A bad
    sensor raises ``ConfigError`` naming ``sensors[i].<field>``.

    The GIL is released while the simulation runs; a controller takes it back for each call.
    Raises ``ConfigError`` for bad arguments, ``StepSizeTooSmall``/``TooManySteps``/
    ``NonFinite`` (``SolverError``) when the integration fails, with the partial trajectory as
    ``.trajectory``. An exception raised by the controller propagates unchanged; a controller
    result of the wrong size raises ``ConfigError``. Ctrl-C (SIGINT) stops the run within one
    integrator step and raises ``KeyboardInterrupt`` with the samples so far as
    ``.trajectory``.
    """

def simulate_many(
    jobs: Sequence[Mapping[str, Any]],
    threads: int | None = None,
    return_exceptions: bool = False,
) -> list[Trajectory | BaseException]:
    """Runs several simulations in parallel on Rust threads with the GIL released.

    Each job is a dict of ``simulate``'s arguments (``robot``, ``surface``, ``torque``,
    ``t_end`` required; the keyword arguments optional; unknown keys raise ``ConfigError``).
    ``threads``: number of worker threads (default: the number of CPUs, at most the number of
    jobs). Results are in job order and equal those of serial ``simulate`` calls. Controllers
    (callables) are allowed but take the GIL for each call, so they run one at a time.

    Arguments are checked before anything runs. If a run fails, with
    ``return_exceptions=False`` the first failure (in job order) is raised after every job has
    finished; with ``True`` its entry in the list is the exception instance instead. Every
    error of a job (a bad argument or a failed run) names it: its ``job_index`` attribute is the
    job's index in ``jobs`` and a note says "in simulate_many jobs[i]".

    Ctrl-C (SIGINT) stops every running job after its current step, starts no other, and
    raises ``KeyboardInterrupt`` whose ``.results`` has one entry per job: the ``Trajectory``
    of a job that finished, the exception of one that failed or was interrupted (its
    ``.trajectory`` holds the samples so far), ``None`` for one that never started.
    """

@final
class Scenario:
    """A scenario preset or file: unpacks as ``robot, surface, torque, t_end =
    naxle.scenario(name)`` (as in naxle 0.1), and also carries its ``terrain``, surface
    ``patches``, ``sensors`` and solver ``options``; ``scenario.run()`` simulates all of it."""

    @property
    def name(self) -> str:
        """The preset's name (a file's stem for ``load_scenario``)."""

    @property
    def robot(self) -> Robot:
        """The robot."""

    @property
    def surface(self) -> Surface:
        """The surface."""

    @property
    def torque(self) -> TorqueSchedule | dict[str, Any]:
        """The torque input: a ``TorqueSchedule``, or the drive controller as a dict
        (``{"controller": "twist", ...}``, the schema of a scenario's ``[drive]`` table)."""

    @property
    def t_end(self) -> float:
        """End time [s]."""

    @property
    def terrain(self) -> Terrain:
        """The terrain (flat for the paper's cases)."""

    @property
    def patches(self) -> list[dict[str, Any]]:
        """The surface patches (the scenario's ``[[surface_patch]]`` tables) as a list of dicts, the
        schema of ``simulate``'s ``patches`` (empty for none)."""

    @property
    def sensors(self) -> list[dict[str, Any]]:
        """The sensors (the scenario's ``[[sensor]]`` tables) as a list of dicts, the schema of
        ``simulate``'s ``sensors`` (empty for none; every preset has none)."""

    @property
    def options(self) -> dict[str, Any]:
        """The keyword arguments of ``simulate`` the scenario sets: ``terrain``, ``patches``,
        ``sensors`` (``None`` for none), ``q0`` and ``v0`` (a file's ``[initial]`` state, else
        ``None``) and every solver option of ``solver_options()`` (``None`` for one the scenario
        leaves unset)."""

    def run(self, **kwargs: Any) -> Trajectory:
        """``simulate(robot, surface, torque, t_end, **options)``; keyword arguments given here
        (``t_end=1.0``, ``rtol=1e-8``, ``terrain=...``, ``patches=...``) replace those of the
        scenario."""

    def __len__(self) -> int:
        """4: a scenario unpacks as ``(robot, surface, torque, t_end)``."""

    def __getitem__(self, index: int, /) -> Robot | Surface | TorqueSchedule | float:
        """``(robot, surface, torque, t_end)[index]``."""

    def __iter__(self) -> Iterator[Robot | Surface | TorqueSchedule | float]:
        """Iterates over ``robot, surface, torque, t_end``."""

def scenario(name: str) -> Scenario:
    """A scenario preset (``scenarios()``): unpacks as ``(robot, surface, torque, t_end)``,
    ready for ``simulate(*naxle.scenario("paper-case1"))``; a terrain or surface-patch preset
    runs with its terrain and patches by ``naxle.scenario("ridge").run()``."""

def load_scenario(path: str | PathLike[str]) -> Scenario:
    """Reads a scenario file (the format of ``naxle run``: TOML, or JSON with a ``.json``
    extension; docs/configuration.md): its robot, surface, torque input or drive controller,
    terrain (grid files relative to the file), surface patches, sensors, initial state, solver
    settings and end time, as a ``Scenario``; ``load_scenario(path).run()`` simulates what
    ``naxle run path`` records. ``OSError`` if the file cannot be read, ``ConfigError`` naming
    the file and the field if it does not parse or validate."""

def solver_options() -> dict[str, _SolverOption]:
    """The solver options, in documentation order: ``{name: {"default", "kind", "unit", "unset",
    "doc"}}``. They are the keyword arguments of ``simulate``, the solver keys of a
    ``simulate_many`` job and of a sweep base, the sweep paths ``solver.<name>``, the keys of a
    scenario's ``[solver]`` table and the flags of ``naxle run``; ``default`` is ``None`` where
    ``unset`` says what no value means (``h0``: automatic, ``h_max``: unbounded).

    >>> naxle.solver_options()["rtol"]["default"]
    1e-06
    """

def scenarios() -> list[str]:
    """Names of the scenario presets (``paper-case1`` … ``paper-case4``, the terrain presets
    ``ridge``, ``grade``, ``washboard``, ``uneven-turn``, and the twist-driven squares
    ``square-gravel``, ``square-ice``, and the surface-patch presets ``split-mu``,
    ``gravel-ice-turn``)."""

class _WheelQuantity(TypedDict):
    unit: str
    doc: str

def wheel_quantities() -> dict[str, _WheelQuantity]:
    """The per-wheel output quantities, in the order of every per-wheel dict (``Robot.wheel_state``,
    ``Trajectory.wheels``, ``Recording.wheels``), of the ``/naxle/wheels`` message fields and of
    the per-wheel columns of ``naxle export``: ``{name: {"unit", "doc"}}``.

    >>> naxle.wheel_quantities()["normal_load"]["unit"]
    'N'
    """
