"""naxle: dynamics of skid-steered robots with N parallel axles.

The physics and the integrator are Rust (``naxle-core``); this package is a thin NumPy layer over
them. Arrays are float64 NumPy arrays; inputs accept any array-like of the right length.

>>> import naxle
>>> robot, surface, torque, t_end = naxle.scenario("paper-case1")
>>> traj = naxle.simulate(robot, surface, torque, t_end)
>>> traj.q.shape == (len(traj.t), robot.nq)
True
"""

from ._naxle import (
    ConfigError,
    NaxleError,
    NonFinite,
    NumericalError,
    Recording,
    RecordingError,
    Robot,
    Scenario,
    Sim,
    SimBatch,
    SolverError,
    StepSizeTooSmall,
    Surface,
    Terrain,
    TooManySteps,
    TorqueSchedule,
    Trajectory,
    __version__,
    grid,
    load_scenario,
    read_mcap,
    scenario,
    scenarios,
    simulate,
    simulate_many,
    solver_options,
    sweep,
    wheel_quantities,
)
from ._sweep import SweepResult, _sweep_chunk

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

# ``SweepResult`` (the table ``sweep`` returns) and ``_sweep_chunk`` (the function an executor
# runs for one chunk of a sweep) live in ``naxle._sweep``; they are importable from ``naxle``
# but not part of ``__all__``, which lists the compiled module's names.
