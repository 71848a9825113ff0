"""Parameter sweeps (``naxle.sweep``): the Python side.

The runs themselves are Rust (``naxle_core::sweep::run_sweep``); this module turns a job dict
into the scenario configuration (JSON), splits the variations into chunks for an executor, and
builds the result table. Everything sent to an executor is plain JSON text and dicts, so any
``concurrent.futures.Executor`` works, including a Dask ``distributed.Client``.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from . import _naxle

FLOAT_METRICS: tuple[str, ...] = tuple(_naxle._FLOAT_METRICS)
"""Float metric columns (NaN for a failed run; ``wall_time`` is always measured)."""

INT_METRICS: tuple[str, ...] = tuple(_naxle._INT_METRICS)
"""Integer metric columns: the solver statistics."""

METRICS: tuple[str, ...] = FLOAT_METRICS + INT_METRICS + ("error",)
"""Every metric column, in table order."""

_SOLVER_KEYS: tuple[str, ...] = tuple(_naxle.solver_options())
"""The solver options (the core's list): keys of a job dict that go to the ``solver`` table."""

_JOB_KEYS: tuple[str, ...] = (
    ("robot", "surface", "terrain", "patches", "torque", "t_end", "q0", "v0", "control_period")
    + _SOLVER_KEYS
    + ("solver", "initial")
)


_MAX_DEPTH = 64
"""How deep a configuration value may nest: the limit of the Rust conversion too."""


def _plain(value: Any, depth: int = 0) -> Any:
    """NumPy scalars and arrays as plain Python values (for JSON); ``ConfigError`` for a value
    nested deeper than ``_MAX_DEPTH`` levels (a value that contains itself is one)."""
    if depth > _MAX_DEPTH:
        raise _naxle.ConfigError(f"sweep input is nested deeper than {_MAX_DEPTH} levels (a cycle?)")
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Mapping):
        return {str(k): _plain(v, depth + 1) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v, depth + 1) for v in value]
    return value


def _dumps(value: Any) -> str:
    try:
        return json.dumps(_plain(value), allow_nan=False)
    except (TypeError, ValueError) as e:
        raise _naxle.ConfigError(f"sweep input is not plain JSON data: {e}") from None


def _schedule(segments: Iterable[Any]) -> dict[str, Any]:
    try:
        return {
            "schedule": [
                [float(t), [float(x) for x in np.asarray(tau, dtype=float).ravel()]]
                for t, tau in segments
            ]
        }
    except (TypeError, ValueError) as e:
        raise _naxle.ConfigError(
            f"`torque` must be a preset name, a TorqueSchedule or a list of (t_start, torques): {e}"
        ) from None


def base_config(base: Mapping[str, Any] | str) -> dict[str, Any]:
    """The scenario configuration (JSON form) of a job dict as for ``simulate_many``, or of a
    scenario preset name (``"paper-case1"``)."""
    if isinstance(base, str):
        preset: dict[str, Any] = _naxle._scenario_config(base)
        return preset
    if not isinstance(base, Mapping):
        raise _naxle.ConfigError(
            "`base` must be a dict of simulate() arguments or a scenario preset name"
        )
    unknown = [k for k in base if k not in _JOB_KEYS]
    if unknown:
        raise _naxle.ConfigError(
            f"sweep base: unknown key `{unknown[0]}`; expected one of: {', '.join(_JOB_KEYS)}"
        )
    if base.get("control_period") is not None:
        raise _naxle.ConfigError(
            "sweep base: `control_period` (a Python controller) is not supported in sweeps; "
            "give the torque as a preset name, a TorqueSchedule or a list of (t_start, torques)"
        )
    if "t_end" not in base:
        raise _naxle.ConfigError("sweep base: missing key `t_end`")
    robot = base.get("robot", "paper")
    if robot is None:
        robot = "paper"
    elif isinstance(robot, _naxle.Robot):
        robot = robot.to_dict()
    elif not isinstance(robot, (str, Mapping)):
        raise _naxle.ConfigError(
            "sweep base: `robot` must be a naxle.Robot, a configuration dict or a preset name"
        )
    if "surface" not in base:
        raise _naxle.ConfigError("sweep base: missing key `surface`")
    surface = base["surface"]
    if isinstance(surface, _naxle.Surface):
        surface = surface.config
    elif not isinstance(surface, (str, Mapping)):
        raise _naxle.ConfigError(
            "sweep base: `surface` must be a naxle.Surface, a configuration dict or a preset name"
        )
    torque = base.get("torque", "paper")
    if isinstance(torque, str):
        pass
    elif isinstance(torque, _naxle.TorqueSchedule):
        torque = _schedule(torque.segments)
    elif callable(torque):
        raise _naxle.ConfigError(
            "sweep base: a callable torque (a Python controller) cannot run in a sweep, which "
            "runs without Python; give a preset name, a TorqueSchedule or a list of "
            "(t_start, torques)"
        )
    elif isinstance(torque, Mapping):
        torque = dict(torque)
    else:
        torque = _schedule(torque)
    solver: dict[str, Any] = dict(base.get("solver") or {})
    for key in _SOLVER_KEYS:
        if base.get(key) is not None:  # None: the core's default, as in simulate()
            solver[key] = base[key]
    config: dict[str, Any] = {
        "robot": robot,
        "surface": surface,
        "torque": torque,
        "solver": solver,
        "t_end": base["t_end"],
    }
    terrain = base.get("terrain")
    if isinstance(terrain, _naxle.Terrain):
        terrain = terrain.config
    elif isinstance(terrain, Mapping):
        terrain = [dict(terrain)]
    elif terrain is not None and not isinstance(terrain, (list, tuple)):
        raise _naxle.ConfigError(
            "sweep base: `terrain` must be a naxle.Terrain, a component dict or a list of them"
        )
    if terrain:
        config["terrain"] = [dict(c) for c in terrain]
    patches = base.get("patches")
    if isinstance(patches, Mapping):
        patches = [patches]
    elif patches is not None and not isinstance(patches, (list, tuple)):
        raise _naxle.ConfigError(
            "sweep base: `patches` must be a patch dict, a list of them or None"
        )
    if patches:
        # The scenario file's `[[surface_patch]]` tables (errors name `surface_patch[k]`).
        config["surface_patch"] = list(patches)
    given_initial = base.get("initial") or {}
    if not isinstance(given_initial, Mapping):
        raise _naxle.ConfigError(
            "sweep base: `initial` must be a table (a dict with `q`, `v`), "
            f"got {type(given_initial).__name__}"
        )
    initial: dict[str, Any] = dict(given_initial)
    for key, name in (("q0", "q"), ("v0", "v")):
        if base.get(key) is not None:
            initial[name] = np.asarray(base[key], dtype=float).ravel().tolist()
    if initial:
        config["initial"] = initial
    return _plain(config)  # type: ignore[no-any-return]


def _pairs(variations: Sequence[Mapping[str, Any]]) -> list[list[list[Any]]]:
    out = []
    for i, v in enumerate(variations):
        if not isinstance(v, Mapping):
            raise _naxle.ConfigError(
                f"variations[{i}] must be a dict of overrides {{dotted path: value}}"
            )
        row = []
        for key, value in v.items():
            if not isinstance(key, str):
                raise _naxle.ConfigError(
                    f"variations[{i}]: override keys are dotted paths (str), got {key!r}"
                )
            row.append([key, _plain(value)])
        out.append(row)
    return out


def _sweep_chunk(base_json: str, chunk: list[dict[str, Any]], threads: int = 1) -> list[dict[str, Any]]:
    """Runs one chunk of a sweep on the machine it is called on (a worker of an executor) and
    returns one metrics dict per variation. Arguments and result are plain data (picklable)."""
    rows = _naxle._sweep_run(base_json, _dumps(_pairs(chunk)), threads, False)
    return [metrics for metrics, _ in rows]


def _workers(executor: Any) -> int | None:
    """The number of workers of an executor, when it can be told."""
    info = getattr(executor, "scheduler_info", None)  # dask.distributed.Client
    if callable(info):
        try:
            workers = info().get("workers", {})
            total = sum(int(w.get("nthreads", 1)) for w in workers.values())
            return total or None
        except Exception:  # noqa: BLE001 - a best-effort guess
            return None
    n = getattr(executor, "_max_workers", None)  # concurrent.futures pools
    return n if isinstance(n, int) and n > 0 else None


class SweepResult(dict[str, np.ndarray]):
    """The table of a sweep: a dict of NumPy arrays, one entry per row (run).

    Columns: one per override key (float64 when every value is a number, else an object array;
    ``None`` where a variation does not set the key), then the metrics (float64; the solver
    statistics as int64; ``error`` as an object array of ``str`` / ``None``)."""

    overrides: list[str]
    """The override columns, in order of first appearance."""
    metrics: list[str]
    """The metric columns."""
    trajectories: list[_naxle.Trajectory | None] | None
    """The full trajectories (``sweep(..., trajectories=True)``), else ``None``."""

    def __init__(
        self,
        columns: dict[str, np.ndarray],
        overrides: list[str],
        metrics: list[str],
        trajectories: list[_naxle.Trajectory | None] | None = None,
    ) -> None:
        super().__init__(columns)
        self.overrides = overrides
        self.metrics = metrics
        self.trajectories = trajectories

    @property
    def n_rows(self) -> int:
        """Number of runs."""
        return len(next(iter(self.values()))) if self else 0

    def rows(self) -> list[dict[str, Any]]:
        """The table as a list of dicts, one per run."""
        return [{k: col[i].item() if isinstance(col[i], np.generic) else col[i]
                 for k, col in self.items()} for i in range(self.n_rows)]

    def to_pandas(self) -> Any:
        """The table as a ``pandas.DataFrame`` (needs pandas)."""
        try:
            import pandas as pd  # type: ignore[import-untyped, unused-ignore]
        except ImportError as e:  # pragma: no cover - depends on the environment
            raise ImportError("SweepResult.to_pandas() needs pandas (pip install pandas)") from e
        return pd.DataFrame(dict(self))

    def __repr__(self) -> str:
        return (f"SweepResult(rows={self.n_rows}, overrides={self.overrides}, "
                f"failed={sum(e is not None for e in self.get('error', []))})")


def _column(values: list[Any]) -> npt.NDArray[Any]:
    numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)
    if numeric and values:
        return np.array(values, dtype=np.float64)
    col = np.empty(len(values), dtype=object)
    col[:] = values
    return col


def _table(
    variations: Sequence[Mapping[str, Any]],
    rows: list[dict[str, Any]],
    metrics: list[str],
    trajectories: list[_naxle.Trajectory | None] | None,
) -> SweepResult:
    keys: list[str] = []
    for v in variations:
        for k in v:
            if k not in keys:
                keys.append(k)
    columns: dict[str, np.ndarray] = {}
    for k in keys:
        columns[k] = _column([_plain(v.get(k)) for v in variations])
    for name in metrics:
        values = [r[name] for r in rows]
        if name in INT_METRICS:
            columns[name] = np.array(values, dtype=np.int64)
        elif name == "error":
            col = np.empty(len(values), dtype=object)
            col[:] = values
            columns[name] = col
        else:
            columns[name] = np.array(values, dtype=np.float64)
    return SweepResult(columns, keys, metrics, trajectories)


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
) -> Any:
    """See ``naxle.sweep``."""
    if isinstance(variations, Mapping):
        raise _naxle.ConfigError(
            "`variations` must be a list of override dicts (e.g. naxle.grid(...)), not one dict"
        )
    variations = list(variations)
    if metrics is None:
        selected = list(METRICS)
    else:
        if isinstance(metrics, str):
            metrics = [metrics]
        unknown = [m for m in metrics if m not in METRICS]
        if unknown:
            raise _naxle.ConfigError(
                f"unknown metric `{unknown[0]}`; expected one of: {', '.join(METRICS)}"
            )
        selected = [m for m in METRICS if m in metrics or m == "error"]
    base_json = _dumps(base_config(base))
    pairs_json = _dumps(_pairs(variations))
    trajs: list[_naxle.Trajectory | None] | None = None
    if executor is None:
        try:
            out = _naxle._sweep_run(base_json, pairs_json, threads, trajectories)
        except KeyboardInterrupt as e:
            # Ctrl-C: the runs that were running end as interrupted, the others never start.
            # `e.result` is the table of the runs that ran (interrupted ones with their error).
            ran = [(v, r) for v, r in zip(variations, getattr(e, "rows", [])) if r is not None]
            e.result = _table(  # type: ignore[attr-defined]
                [v for v, _ in ran],
                [m for _, (m, _) in ran],
                selected,
                [t for _, (_, t) in ran] if trajectories else None,
            )
            raise
        rows = [m for m, _ in out]
        if trajectories:
            trajs = [t for _, t in out]
    else:
        if trajectories:
            raise _naxle.ConfigError(
                "trajectories=True needs a local sweep (executor=None): trajectories are not "
                "sent back from executors"
            )
        if chunk_size is not None and chunk_size < 1:
            raise _naxle.ConfigError("`chunk_size` must be >= 1 (or None)")
        # Every path is checked here, before anything is submitted.
        _naxle._sweep_check(base_json, pairs_json)
        n = len(variations)
        if chunk_size is None:
            workers = _workers(executor)
            chunk_size = max(1, math.ceil(n / (2 * workers))) if workers else 8
        chunks = [
            [dict(v) for v in variations[i : i + chunk_size]] for i in range(0, n, chunk_size)
        ]
        futures = [executor.submit(_sweep_chunk, base_json, _plain(c)) for c in chunks]
        rows = []
        for f in futures:
            rows.extend(f.result())
    table = _table(variations, rows, selected, trajs)
    return table.to_pandas() if as_frame else table
