"""How much does the cloth move the points a model predicts? The size of what z would have to explain.

The same actions replayed on cloths of the paper's range (same reset seed, so the same 3 mm / 3° jitter of the suite's folds): per
control step, how far the upper half's particles (the points AdaFold's model predicts) lie from
where they lie on the training cloth, and how much the cloth changes a window's M-step motion
(x[t + M] - x[t], what the model's M-step loss asks it to predict from the same history). The
numbers are mean squared distances per point in mm², the unit of the model's errors in
docs/BENCHMARKS.md. Actions: the tuned fixed shape (a good fold) and the paper's Random agent
(the dataset's moves), each on its own reset seeds.

    python bench/cloth_effect.py --seeds 4 --out runs/cloth-effect.json
"""

from __future__ import annotations

import argparse
import json
from typing import Any

import numpy as np

#: Cloths (elastic, bending), N/m: the paper's range, one stiffness at a time and both.
TRAINING = (40.0, 60.0)
ELASTIC = [(e, TRAINING[1]) for e in (20.0, 30.0, 60.0, 100.0)]
BENDING = [(TRAINING[0], b) for b in (20.0, 30.0, 80.0, 100.0)]
BOTH = [(20.0, 20.0), (100.0, 100.0), (20.0, 100.0), (100.0, 20.0)]
#: The suite's initial jitter (3 mm / 3 degrees from the reset seed): each seed is another fold.
JITTER = {"translation": 0.003, "rotation": 3.0}


def actions_of(policy: str, seed: int) -> list[np.ndarray]:
    """The actions ``policy`` takes on the training cloth from reset seed ``seed``."""
    import gymnasium as gym
    from halffold.agents.registry import get

    env = gym.make("HalfFold-v0", config={"jitter": JITTER})
    agent = get(policy).factory(env.unwrapped, seed)
    obs, info = env.reset(seed=seed, options={"cloth": dict(zip(("elastic", "bending"), TRAINING))})
    agent.reset(obs, info)
    out, done = [], False
    while not done:
        a = np.asarray(agent.act(obs, info), dtype=np.float32)
        out.append(a)
        obs, _, terminated, truncated, info = env.step(a)
        done = terminated or truncated
    env.close()
    return out


def replay(actions: list[np.ndarray], seed: int, cloth: tuple[float, float]) -> tuple[np.ndarray, float]:
    """The upper half's particles (T + 1, U, 3) after each action on ``cloth``, and the final IoU."""
    import gymnasium as gym

    env = gym.make("HalfFold-v0", config={"jitter": JITTER})
    obs, info = env.reset(seed=seed, options={"cloth": {"elastic": cloth[0], "bending": cloth[1]}})
    upper = obs["labels"] == 1
    frames = [obs["points"][upper].astype(np.float64)]
    for a in actions:
        obs, _, terminated, truncated, info = env.step(a)
        frames.append(obs["points"][upper].astype(np.float64))
        if terminated or truncated:
            break
    env.close()
    return np.stack(frames), float(info["iou"])


def msd_mm2(a: np.ndarray, b: np.ndarray) -> float:
    """Mean over points of the squared distance, mm²."""
    return float((((a - b) * 1000.0) ** 2).sum(-1).mean())


def measure(policy: str, seeds: list[int], cloths: dict[str, list[tuple[float, float]]], m: int) -> dict[str, Any]:
    """Per set of cloths: the state's distance from the training cloth's at each step, the M-step
    motion's difference, the final IoU's difference (means over cloths and seeds)."""
    from tqdm import tqdm

    out: dict[str, Any] = {}
    runs = [(s, actions_of(policy, s)) for s in seeds]
    base = {s: replay(a, s, TRAINING) for s, a in runs}
    for name, group in cloths.items():
        state, motion, iou = [], [], []
        for (s, acts), cloth in tqdm([(r, c) for r in runs for c in group], desc=f"{policy} {name}", leave=False):
            x, final = replay(acts, s, cloth)
            x0, final0 = base[s]
            t = min(len(x), len(x0))
            state.append([msd_mm2(x[i], x0[i]) for i in range(t)])
            motion.append([msd_mm2(x[i + m] - x[i], x0[i + m] - x0[i]) for i in range(t - m)])
            iou.append(final - final0)
        steps = min(len(r) for r in state)
        out[name] = {
            "state_msd_mm2": [float(np.mean([r[i] for r in state])) for i in range(steps)],
            "motion_msd_mm2": float(np.mean([v for r in motion for v in r])),
            "motion_msd_mm2_max_step": float(np.max([np.mean(r) for r in motion])),
            "final_iou_difference": float(np.mean(iou)),
            "final_iou_abs_difference": float(np.mean(np.abs(iou))),
        }
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=4, help="reset seeds per policy (from 5000 on)")
    parser.add_argument("--steps", type=int, default=3, help="M: the window's steps (the training's M = 3)")
    parser.add_argument("--policies", nargs="+", default=["tuned-shape", "random"])
    parser.add_argument("--out", default=None, help="write the numbers as JSON here")
    args = parser.parse_args()
    seeds = list(range(5000, 5000 + args.seeds))
    cloths = {"elastic": ELASTIC, "bending": BENDING, "both": BOTH}
    result = {"seeds": seeds, "m": args.steps, "cloths": cloths}
    for policy in args.policies:
        result[policy] = r = measure(policy, seeds, cloths, args.steps)
        for name, v in r.items():
            end = v["state_msd_mm2"][-1]
            print(
                f"{policy:12s} {name:8s} state at the end {end:8.1f} mm² (max over steps "
                f"{max(v['state_msd_mm2']):8.1f}), {args.steps}-step motion {v['motion_msd_mm2']:6.2f} mm² "
                f"(worst step {v['motion_msd_mm2_max_step']:6.2f}), final IoU {v['final_iou_difference']:+.3f} "
                f"(|.| {v['final_iou_abs_difference']:.3f})"
            )
    if args.out:
        with open(args.out, "w") as f:
            json.dump(result, f, indent=1)


if __name__ == "__main__":
    main()
