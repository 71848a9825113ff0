#!/usr/bin/env python3
"""Throughput of ``naxle.sweep`` (issue 8): runs per second for a sweep of N runs of 1 s.

Three ways, in one process on one machine:

1. local, ``threads=1`` (serial);
2. local, ``threads=2`` (Rust threads, GIL released);
3. a Dask ``LocalCluster`` with 2 worker processes (1 thread each), ``executor=client``
   (skipped when ``dask.distributed`` is not installed). The cluster's start-up is not timed.

The sweep: the paper's robot, torque schedule ``paper``, ``t_end = 1`` s, ``dt_out = 0.01``,
a grid of surfaces x body masses with N runs (default 100: 4 surfaces x 25 masses).

Usage: ``python benches/python/bench_sweep.py [--runs 100] [--t-end 1.0] [--repeat 1]``.
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from typing import Any, Callable

import numpy as np

import naxle

SURFACES = ["loose_gravel", "ice", "snow", "dry_asphalt"]


def best_of(repeat: int, fn: Callable[[], Any]) -> tuple[float, Any]:
    best, result = float("inf"), None
    for _ in range(repeat):
        start = time.perf_counter()
        result = fn()
        best = min(best, time.perf_counter() - start)
    return best, result


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--runs", type=int, default=100)
    p.add_argument("--t-end", type=float, default=1.0)
    p.add_argument("--repeat", type=int, default=1)
    p.add_argument("--no-dask", action="store_true")
    args = p.parse_args()

    per_surface = max(1, args.runs // len(SURFACES))
    masses = list(np.linspace(8.0, 12.0, per_surface))
    variations = naxle.grid(surface=SURFACES, **{"robot.body.mass": masses})[: args.runs]
    n = len(variations)
    base = {"robot": "paper", "surface": "loose_gravel", "torque": "paper",
            "t_end": args.t_end, "dt_out": 0.01}
    print(f"naxle {naxle.__version__}, Python {platform.python_version()}, "
          f"{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f}")
    print(f"sweep: {n} runs of {args.t_end} s (paper robot, paper torque, 4 surfaces x masses)")

    results: dict[str, Any] = {}
    for label, threads in (("serial (threads=1)", 1), ("local, threads=2", 2)):
        t, r = best_of(args.repeat, lambda: naxle.sweep(base, variations, threads=threads))
        results[label] = r
        print(f"{label:28s} {t:8.2f} s  {n / t:8.1f} runs/s")

    if not args.no_dask:
        try:
            from dask.distributed import Client, LocalCluster
        except ImportError:
            print("dask.distributed not installed: LocalCluster skipped")
        else:
            with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                              dashboard_address=None) as cluster, Client(cluster) as client:
                client.wait_for_workers(2, timeout=120)
                # Warm-up: imports naxle on both workers.
                naxle.sweep(base, variations[:2], executor=client, chunk_size=1)
                label = "Dask LocalCluster, 2 procs"
                t, r = best_of(args.repeat,
                               lambda: naxle.sweep(base, variations, executor=client))
                results[label] = r
                print(f"{label:28s} {t:8.2f} s  {n / t:8.1f} runs/s")

    ref = results["serial (threads=1)"]
    for label, r in results.items():
        same = all(np.array_equal(ref[k], r[k]) for k in ref
                   if k not in ("wall_time", "error") and ref[k].dtype != object)
        print(f"{label:28s} identical metrics to serial: {same}; "
              f"failed runs: {sum(e is not None for e in r['error'])}")
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
