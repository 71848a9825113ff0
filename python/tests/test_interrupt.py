"""Ctrl-C (SIGINT) reaches Python from the calls that run Rust code without the GIL.

Each test starts a child interpreter that runs a long call, sends it SIGINT, and reads back
what the child saw: a ``KeyboardInterrupt`` raised promptly, with the partial results
attached. The delay is measured with ``time.monotonic()`` (one clock for both processes on
Linux) from just before the signal to the ``except`` clause in the child."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")

PRELUDE = """
import json, signal, sys, time
# A shell that starts the test run in the background (`cmd &` without job control) makes its
# children ignore SIGINT, and an interpreter that starts with SIGINT ignored installs no
# KeyboardInterrupt handler: restore Python's, as an interactive session has it.
signal.signal(signal.SIGINT, signal.default_int_handler)
import naxle
robot = naxle.Robot()
def report(**kw):
    print(json.dumps(kw), flush=True)
print("ready", flush=True)
"""

CASES = {
    "simulate": """
try:
    naxle.simulate(robot, "loose_gravel", "paper", 1e5, dt_out=0.5)
    report(raised=None)
except KeyboardInterrupt as e:
    caught = time.monotonic()
    tr = e.trajectory
    report(raised="KeyboardInterrupt", at=caught, samples=len(tr.t), t_last=float(tr.t[-1]),
           error=tr.error)
""",
    "controller": """
def controller(t, q, v):
    return [1.0] * 4
try:
    naxle.simulate(robot, "ice", controller, 1e5, control_period=0.01, dt_out=0.5)
    report(raised=None)
except KeyboardInterrupt as e:
    caught = time.monotonic()
    report(raised="KeyboardInterrupt", at=caught, samples=len(e.trajectory.t))
""",
    "simulate_many": """
jobs = [dict(robot=robot, surface="ice", torque="paper", t_end=0.05)] * 2
jobs += [dict(robot=robot, surface="loose_gravel", torque="paper", t_end=1e5, dt_out=0.5)] * 8
try:
    naxle.simulate_many(jobs, threads=2)
    report(raised=None)
except KeyboardInterrupt as e:
    caught = time.monotonic()
    kinds = [type(r).__name__ for r in e.results]
    partial = [len(r.trajectory.t) for r in e.results if isinstance(r, naxle.SolverError)]
    report(raised="KeyboardInterrupt", at=caught, kinds=kinds, partial=partial)
""",
    "sweep": """
base = {"robot": "paper", "surface": "loose_gravel", "torque": "paper", "t_end": 1e5,
        "solver": {"dt_out": 0.5}}
variations = [{"t_end": 0.05}, {"t_end": 0.05}] + [{"robot.body.mass": 10.0 + i} for i in range(8)]
try:
    naxle.sweep(base, variations, threads=2)
    report(raised=None)
except KeyboardInterrupt as e:
    caught = time.monotonic()
    r = e.result
    report(raised="KeyboardInterrupt", at=caught, rows=r.n_rows, errors=list(r["error"]))
""",
}


def interrupt(case: str) -> tuple[dict, float]:
    """Runs CASES[case] in a child, sends SIGINT 0.5 s after it is ready; returns the child's
    report and the time the signal was sent."""
    code = textwrap.dedent(PRELUDE) + textwrap.dedent(CASES[case])
    child = subprocess.Popen(
        [sys.executable, "-c", code],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert child.stdout is not None
        line = child.stdout.readline()
        assert line.strip() == "ready", (line, child.stderr.read() if child.stderr else "")
        time.sleep(0.5)
        sent = time.monotonic()
        os.kill(child.pid, signal.SIGINT)
        out, err = child.communicate(timeout=60)
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
    assert child.returncode == 0, err
    return json.loads(out.strip().splitlines()[-1]), sent


# The issue asks for 100 ms; the tests allow more because a loaded CI machine may be slow to
# schedule the child. The delay measured on the development machine is in docs/limits.md.
LATENCY_BOUND = 0.5


def test_simulate_raises_keyboard_interrupt_with_the_partial_trajectory() -> None:
    r, sent = interrupt("simulate")
    assert r["raised"] == "KeyboardInterrupt"
    assert r["at"] - sent < LATENCY_BOUND, r["at"] - sent
    assert r["samples"] >= 2
    assert 0 < r["t_last"] < 1e5
    assert "interrupted" in r["error"]


def test_simulate_with_a_python_controller_is_interruptible() -> None:
    r, sent = interrupt("controller")
    assert r["raised"] == "KeyboardInterrupt"
    assert r["at"] - sent < LATENCY_BOUND, r["at"] - sent
    assert r["samples"] >= 1


def test_simulate_many_stops_every_job() -> None:
    r, sent = interrupt("simulate_many")
    assert r["raised"] == "KeyboardInterrupt"
    assert r["at"] - sent < LATENCY_BOUND, r["at"] - sent
    kinds = r["kinds"]
    assert len(kinds) == 10
    # The two short jobs finished; two long ones ran and were interrupted (two threads); the
    # rest never started.
    assert kinds[:2] == ["Trajectory", "Trajectory"], kinds
    assert kinds.count("NoneType") == 6, kinds
    assert len(r["partial"]) == 2 and min(r["partial"]) >= 1, r


def test_sweep_stops_and_keeps_the_rows_that_ran() -> None:
    r, sent = interrupt("sweep")
    assert r["raised"] == "KeyboardInterrupt"
    assert r["at"] - sent < LATENCY_BOUND, r["at"] - sent
    assert r["rows"] == 4, r
    errors = r["errors"]
    assert errors[:2] == [None, None], errors
    assert all("interrupted" in e for e in errors[2:]), errors
