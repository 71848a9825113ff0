#!/usr/bin/env python3
"""Python-side benchmark of naxle (issue 6).

Times, in one run on one machine:

1. ``naxle.simulate`` on paper-case1 (4 s, rtol 1e-6, atol 1e-9);
2. the same problem with ``scipy.integrate.solve_ivp(method="RK45")`` calling
   ``robot.forward_dynamics`` / ``robot.velocity`` as the right-hand side (on a shorter horizon by
   default, since every RHS call crosses into Python; the naxle run is repeated on that horizon so
   that the ratio compares like with like);
3. ``naxle.simulate_many`` of N jobs on 1 and 2 threads (and a serial loop of ``simulate``).

Usage: ``python benches/python/bench_simulate.py [--jobs 8] [--repeat 3] [--scipy-t-end 0.5]``.
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from typing import Any, Callable

import numpy as np

import naxle

RTOL, ATOL = 1e-6, 1e-9


def best_of(repeat: int, fn: Callable[[], Any]) -> tuple[float, Any]:
    best, result = float("inf"), None
    for _ in range(repeat):
        start = time.perf_counter()
        result = fn()
        best = min(best, time.perf_counter() - start)
    return best, result


def scipy_run(robot: naxle.Robot, surface: naxle.Surface, torque: naxle.TorqueSchedule,
              t_end: float) -> tuple[np.ndarray, int]:
    """solve_ivp RK45 on [0, t_end], restarted at the torque breakpoints like naxle."""
    from scipy.integrate import solve_ivp

    nq = robot.nq
    y = np.concatenate([robot.equilibrium(), np.zeros(robot.nv)])
    starts = [t for t, _ in torque.segments if t < t_end] + [t_end]
    nfev = 0
    for t0, t1 in zip(starts[:-1], starts[1:]):
        tau = torque.at(t0)

        def rhs(t: float, state: np.ndarray) -> np.ndarray:
            q, v = state[:nq], state[nq:]
            return np.concatenate([robot.velocity(q, v), robot.forward_dynamics(q, v, tau, surface)])

        sol = solve_ivp(rhs, (t0, t1), y, method="RK45", rtol=RTOL, atol=ATOL)
        if not sol.success:
            raise RuntimeError(sol.message)
        y = sol.y[:, -1]
        nfev += sol.nfev
    return y, nfev


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--jobs", type=int, default=8, help="jobs of simulate_many (default 8)")
    parser.add_argument("--repeat", type=int, default=3, help="best of this many runs (default 3)")
    parser.add_argument("--scipy-t-end", type=float, default=0.5,
                        help="horizon of the scipy run [s] (default 0.5; 4 takes minutes)")
    args = parser.parse_args()

    robot, surface, torque, t_end = naxle.scenario("paper-case1")
    print(f"naxle {naxle.__version__}, Python {platform.python_version()}, "
          f"{platform.machine()}, {os.cpu_count()} CPUs")
    print(f"paper-case1: t_end = {t_end} s, rtol = {RTOL}, atol = {ATOL}, best of {args.repeat}\n")

    def run(t: float) -> naxle.Trajectory:
        return naxle.simulate(robot, surface, torque, t, rtol=RTOL, atol=ATOL)

    t_naxle, traj = best_of(args.repeat, lambda: run(t_end))
    stats = traj.stats
    print(f"naxle.simulate       {t_end:4.1f} s: {t_naxle * 1e3:9.1f} ms  "
          f"({stats['rhs_evaluations']} RHS, {stats['accepted_steps']} accepted, "
          f"{stats['rejected_steps']} rejected; {t_naxle / stats['rhs_evaluations'] * 1e6:.2f} us/RHS "
          f"incl. output)")

    t_short = args.scipy_t_end
    t_naxle_short, traj_short = best_of(args.repeat, lambda: run(t_short))
    t_scipy, (y_scipy, nfev) = best_of(1, lambda: scipy_run(robot, surface, torque, t_short))
    y_naxle = np.concatenate([traj_short.q[-1], traj_short.v[-1]])
    diff = np.abs(y_scipy - y_naxle).max()
    note = "" if t_short == t_end else f" (shorter horizon than {t_end} s: every RHS is a Python call)"
    print(f"naxle.simulate       {t_short:4.1f} s: {t_naxle_short * 1e3:9.1f} ms  "
          f"({traj_short.stats['rhs_evaluations']} RHS)")
    print(f"scipy solve_ivp RK45 {t_short:4.1f} s: {t_scipy * 1e3:9.1f} ms  "
          f"({nfev} RHS, {t_scipy / nfev * 1e6:.1f} us/RHS){note}")
    print(f"  ratio scipy / naxle on {t_short} s: {t_scipy / t_naxle_short:.1f}x; "
          f"max |state difference| at the end: {diff:.2e}\n")

    jobs = [dict(robot=robot, surface=surface, torque=torque, t_end=t_end, rtol=RTOL, atol=ATOL)
            for _ in range(args.jobs)]
    t_serial, _ = best_of(args.repeat, lambda: [naxle.simulate(**job) for job in jobs])
    t_one, _ = best_of(args.repeat, lambda: naxle.simulate_many(jobs, threads=1))
    t_two, _ = best_of(args.repeat, lambda: naxle.simulate_many(jobs, threads=2))
    print(f"{args.jobs} jobs, serial simulate loop: {t_serial * 1e3:9.1f} ms")
    print(f"{args.jobs} jobs, simulate_many threads=1: {t_one * 1e3:9.1f} ms")
    print(f"{args.jobs} jobs, simulate_many threads=2: {t_two * 1e3:9.1f} ms")
    print(f"  speed-up threads=2 vs threads=1: {t_one / t_two:.2f}x; "
          f"vs serial loop: {t_serial / t_two:.2f}x")


if __name__ == "__main__":
    main()
