#!/usr/bin/env python3
"""Environment steps per second of ``naxle.gym`` (issue 18; target: 10 000 single-threaded at
``dt = 20 ms``): ``SkidSteerNavEnv`` with random actions in both action modes (``twist`` and
``torque``), and ``SkidSteerNavVecEnv`` (one ``SimBatch`` call per step) on 1 and 2 threads.

Each case steps the environment ``--steps`` times with actions drawn beforehand (uniform in the
action space; episodes end by the goal, a solver failure or the 500-step limit, and are reset
inside the timed loop as a training loop would); the best of ``--repeat`` rounds is printed, with
the integrator's right-hand-side evaluations per step and the time of the bare ``Sim.reset`` +
``Sim.step`` calls of the same transitions with the environment's solver settings (what the
environment adds is the difference), of the same transitions through ``Sim.transition`` (the one
call the environment makes) and of the same torques without the per-step restart. ``--method``
and ``--rk4-dt`` select the solver (default: ``naxle.gym.DEFAULT_METHOD``).

Usage: ``python benches/python/bench_gym.py [--steps 2000] [--repeat 3] [--num-envs 16]``.
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import numpy as np

import naxle
import naxle.gym as ngym


def single(
    action: str, steps: int, repeat: int, solver: dict[str, Any]
) -> tuple[float, float, float]:
    """(seconds per env step, seconds per bare ``Sim.reset`` + ``Sim.step`` of the same
    transitions, RHS evaluations per step). Every round replays the same episodes (same seed,
    same actions), so the environment and the bare loop do the same integration work."""
    env = ngym.SkidSteerNavEnv(action=action, **solver)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1.0, 1.0, size=(steps, *env.action_space.shape)).astype(np.float32)

    def run(record: list[tuple[np.ndarray, np.ndarray, np.ndarray]] | None) -> float:
        env.reset(seed=0)
        k_ep = 0
        start = time.perf_counter()
        for k in range(steps):
            if record is not None:
                q, v = env.q, env.v
            _, _, terminated, _, _ = env.step(actions[k])
            if record is not None:
                record.append((q, v, env.sim.tau))
            k_ep += 1
            if terminated or k_ep >= 500:
                env.reset()
                k_ep = 0
        return (time.perf_counter() - start) / steps

    transitions: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
    run(transitions)
    best = min(run(None) for _ in range(repeat))
    # The environment's own solver settings (DEFAULT_METHOD when --method is not given).
    sim = naxle.Sim(env.robot, "loose_gravel", **env._task.sim_kwargs())
    bare, rhs = float("inf"), 0
    for _ in range(repeat):
        rhs = 0
        start = time.perf_counter()
        for q, v, tau in transitions:
            sim.reset(q, v)
            try:
                sim.step(tau)
            except naxle.SolverError:
                pass
            rhs += sim.stats["rhs_evaluations"]
        bare = min(bare, (time.perf_counter() - start) / steps)
    # The same torques stepped without the per-step restart (the integrator keeps its step-size
    # proposal from step to step; the states then differ slightly from the environment's).
    persistent, rhs_persistent = float("inf"), 0
    for _ in range(repeat):
        sim.reset(transitions[0][0], transitions[0][1])
        start = time.perf_counter()
        for q, v, tau in transitions:
            try:
                sim.step(tau)
            except naxle.SolverError:
                sim.reset(q, v)
        persistent = min(persistent, (time.perf_counter() - start) / steps)
        rhs_persistent = sim.stats["rhs_evaluations"]
    # The same transitions through the one-call Sim.transition (reset + step), from lists.
    lists = [(q.tolist(), v.tolist(), tau.tolist()) for q, v, tau in transitions]
    one_call = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        for q, v, tau in lists:
            try:
                sim.transition(q, v, tau)
            except naxle.SolverError:
                pass
        one_call = min(one_call, (time.perf_counter() - start) / steps)
    print(f"  (bare Sim.step without the per-step restart: {persistent * 1e6:.1f} us, "
          f"{rhs_persistent / steps:.0f} RHS per step; Sim.transition from lists: "
          f"{one_call * 1e6:.1f} us)")
    return best, bare, rhs / steps


def vectorised(n: int, threads: int, steps: int, repeat: int, solver: dict[str, Any]) -> float:
    """Seconds per batch step of SkidSteerNavVecEnv(n) (n environment steps each)."""
    envs = ngym.SkidSteerNavVecEnv(n, threads=threads, **solver)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1.0, 1.0, size=(steps, *envs.action_space.shape)).astype(np.float32)
    best = float("inf")
    for r in range(repeat):
        envs.reset(seed=r)
        start = time.perf_counter()
        for k in range(steps):
            envs.step(actions[k])
        best = min(best, (time.perf_counter() - start) / steps)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--num-envs", type=int, default=16)
    parser.add_argument("--method", default=None)
    parser.add_argument("--rk4-dt", type=float, default=None)
    args = parser.parse_args()
    solver: dict[str, Any] = {"method": args.method, "rk4_dt": args.rk4_dt}
    method = args.method or ngym.DEFAULT_METHOD or naxle.solver_options()["method"]["default"]
    print(f"method {method}, dt = 20 ms, paper robot on loose gravel, random actions")
    for action in ("twist", "torque"):
        t, bare, rhs = single(action, args.steps, args.repeat, solver)
        print(f"SkidSteerNavEnv action={action!r}: {1.0 / t:8.0f} steps/s ({t * 1e6:.1f} us/step; "
              f"bare Sim.reset + Sim.step {bare * 1e6:.1f} us; {rhs:.0f} RHS per step)")
    for threads in (1, 2):
        t = vectorised(args.num_envs, threads, max(1, args.steps // args.num_envs),
                       args.repeat, solver)
        print(f"SkidSteerNavVecEnv({args.num_envs}) threads={threads}: "
              f"{args.num_envs / t:8.0f} env steps/s ({t * 1e3:.2f} ms per batch step)")


if __name__ == "__main__":
    main()
