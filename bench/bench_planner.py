"""Planner timings: the ask/tell overhead for a Python model, and one AdaFold-Oracle control step.

    python bench/bench_planner.py [--candidates 100] [--horizon 12] [--repeats 20] [--oracle-steps 1] [--fold]

- ask/cost/tell: one control step at t = 0 of MPPI with a Python model whose prediction is free
  (a precomputed (N, L, P, 3) array), so what is timed is the planner's own overhead: sampling,
  the array crossings, the batched paper cost (parallel IoUs) and the update.
- oracle: one control step at t = 0 with the simulator as the model (N rollouts, rayon), and
  with ``--fold`` one whole AdaFold-Oracle fold.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time

import halffold
import numpy as np
from halffold import _core
from halffold.agents import OracleAgent, core_env, mppi_config, rollout


def median_ms(times: list[float]) -> str:
    return f"{1e3 * statistics.median(times):.2f} ms (min {1e3 * min(times):.2f})"


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--candidates", type=int, default=100)
    parser.add_argument("--horizon", type=int, default=12)
    parser.add_argument("--repeats", type=int, default=20)
    parser.add_argument("--oracle-steps", type=int, default=1)
    parser.add_argument("--fold", action="store_true")
    args = parser.parse_args()
    print(
        f"halffold {halffold.__version__}, {os.cpu_count()} CPUs, RAYON_NUM_THREADS={os.environ.get('RAYON_NUM_THREADS', 'default')}"
    )

    env = halffold.HalfFoldEnv()
    obs, info = env.reset(seed=0)
    core = core_env(env)
    config = json.dumps(mppi_config(candidates=args.candidates, horizon=args.horizon))
    labels = np.asarray(obs["labels"]) == 1
    bottom = np.asarray(core.bottom_reference(), np.float32)
    hull = np.asarray(core.hull, np.float32)
    gripper = np.asarray(info["gripper"], np.float32)

    planner = _core.Mppi.from_env(core, config_json=config, seed=0)
    actions, paths, lengths, h = planner.ask(gripper)
    upper0 = np.asarray(obs["points"], np.float32)[labels]
    upper = np.ascontiguousarray(np.broadcast_to(upper0, (*paths.shape[:2], *upper0.shape)), np.float32)
    t_ask, t_cost, t_tell, t_full = [], [], [], []
    for _ in range(args.repeats):
        planner.reset(0)
        s = time.perf_counter()
        actions, paths, lengths, h = planner.ask(gripper)
        t_ask.append(time.perf_counter() - s)
        pred = (
            upper
            if upper.shape[1] == paths.shape[1]
            else np.ascontiguousarray(np.broadcast_to(upper0, (*paths.shape[:2], *upper0.shape)), np.float32)
        )
        s = time.perf_counter()
        costs = planner.cost(pred, bottom, hull)
        t_cost.append(time.perf_counter() - s)
        s = time.perf_counter()
        planner.tell(costs)
        t_tell.append(time.perf_counter() - s)
        t_full.append(t_ask[-1] + t_cost[-1] + t_tell[-1])
    n, length = paths.shape[:2]
    print(f"ask/tell, N={n}, H={h}, L={length}, P={upper0.shape[0]} upper points:")
    print(f"  ask  {median_ms(t_ask)}")
    print(f"  cost {median_ms(t_cost)}  ({n * length} clouds passed, IoUs only where c1 weighs)")
    print(f"  tell {median_ms(t_tell)}")
    print(f"  one control step's planner overhead {median_ms(t_full)}")

    agent = _core.Agent.oracle(core, config, 0)
    times = []
    for _ in range(args.oracle_steps):
        env.reset(seed=0)
        agent.reset(core)
        s = time.perf_counter()
        agent.act(core)
        times.append(time.perf_counter() - s)
    if times:
        print(f"oracle control step at t=0, N={args.candidates}, H={args.horizon}: {median_ms(times)}")
    if args.fold:
        s = time.perf_counter()
        r = rollout(env, OracleAgent(env, candidates=args.candidates, horizon=args.horizon, seed=0), seed=0)
        print(f"oracle fold: IoU {r.final_iou:.3f}, {len(r.actions)} actions, {time.perf_counter() - s:.1f} s")


if __name__ == "__main__":
    main()
