"""The peers' half-fold (``../shared/peers``) run in HalfFold, timed and scored their way.

Their episode: 0.20 m cloth, 0.5 kg, friction 1.5, the corner held, then 12 equal actions along a
triangle with a 0.10 m apex, 40 physics steps of 1/240 s each (2.0 s simulated), no release;
the IoU is their 2 mm raster of the clipped mesh halves (``common.fold_iou``).

    python bench/peers_fold.py [--peers ../shared/peers] [--n 25] [--preset reference] [--reps 3]
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import halffold
import numpy as np


def run(common, n: int, preset: str) -> dict:
    dt = 1.0 / 240.0
    config = {
        "sim": {"dt": dt, "substeps": 4},  # 4 substeps of 1/960 s: HalfFold's default ~1 ms substep
        "task": {
            "action_time": 40 * dt,
            "lift": 0.0,
            "min_gripper_z": 0.0,
            "place_tolerance": 1e-4,  # never "placed": their episode has no release
            "max_steps": 13,
            "action_norm": 0.05,
        },
    }
    env = halffold.HalfFoldEnv(cloth={"resolution": n}, preset=preset, config=config)
    obs, _ = env.reset(seed=0)
    pos_t0 = obs["points"].astype(np.float64)
    perm = common.canonical_order(pos_t0, n)
    start = obs["gripper"].astype(np.float64)
    target = pos_t0[perm[(n - 1) * n]].copy()  # canonical bottom-left vertex
    target[2] = start[2]
    waypoints = common.fold_waypoints(start, target)
    at = start
    t0 = time.perf_counter()
    for w in waypoints:
        action = (w - at) / env.action_norm
        obs, _, terminated, _, _ = env.step(action.astype(np.float32))
        assert not terminated
        at = obs["gripper"].astype(np.float64)
    elapsed = time.perf_counter() - t0
    pos = obs["points"].astype(np.float64)
    iou, _ = common.fold_iou(pos_t0[perm], pos[perm], n)
    return {
        "ms_per_physics_step": elapsed * 1e3 / 480,
        "s_per_episode": elapsed,
        "cpu_s_per_simulated_s": elapsed / 2.0,
        "final_iou": iou,
        "max_edge_stretch": float(common.max_edge_stretch(pos[perm], n)),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--peers", default=str(Path(__file__).resolve().parents[2] / "shared" / "peers"))
    parser.add_argument("--n", type=int, default=25)
    parser.add_argument("--preset", default="reference")
    parser.add_argument("--reps", type=int, default=3)
    args = parser.parse_args()
    sys.path.insert(0, args.peers)
    import common  # the peers' shared conventions

    runs = [run(common, args.n, args.preset) for _ in range(args.reps)]
    summary = {k: statistics.median(r[k] for r in runs) for k in runs[0]}
    print(json.dumps({"n": args.n, "preset": args.preset, "reps": args.reps, **summary}, indent=2))


if __name__ == "__main__":
    main()
