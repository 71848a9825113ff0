#!/usr/bin/env python3
"""Python-side benchmark of the stepping API (issue 19): ``naxle.Sim.step`` at ``dt = 10 ms`` on
the paper robot (loose gravel, RK45 defaults, constant torques, reset to rest every 200 steps,
as in ``benches/benches/step.rs``), and ``naxle.SimBatch`` of 64 robots on 1 and 2 threads.

Compare the printed times with ``cargo bench -p naxle-benches --bench step`` run in the same
session: the difference per step is the Python overhead (argument conversion, the two NumPy
arrays returned).

Usage: ``python benches/python/bench_step.py [--steps 2000] [--repeat 5]``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import naxle

TAU = np.array([1.0, 1.2, 1.0, 1.2])


def per_step(step, reset, steps: int, repeat: int) -> float:
    """Best over `repeat` rounds of the mean time of one step [s]."""
    best = float("inf")
    for _ in range(repeat):
        reset()
        elapsed = 0.0
        for k in range(steps):
            if k % 200 == 0:
                reset()
            start = time.perf_counter()
            step()
            elapsed += time.perf_counter() - start
        best = min(best, elapsed / steps)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    robot = naxle.Robot()
    sim = naxle.Sim(robot, "loose_gravel", dt=0.01)
    t = per_step(lambda: sim.step(TAU), sim.reset, args.steps, args.repeat)
    print(f"Sim.step, dt = 10 ms: {t * 1e6:.1f} us per step")
    taus = np.tile(TAU, (64, 1))
    for threads in (1, 2):
        batch = naxle.SimBatch(robot, 64, "loose_gravel", dt=0.01, threads=threads)
        tb = per_step(lambda: batch.step(taus), batch.reset, args.steps // 10, args.repeat)
        print(f"SimBatch(64), {threads} thread(s): {tb * 1e3:.3f} ms per step")


if __name__ == "__main__":
    main()
