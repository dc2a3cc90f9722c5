"""Can the first frames tell the cloth? Identifiability of (elastic, bending) from the reset's frame
and after a few chosen actions, against what a good fold's first actions show.

z never came to hold the cloth, and on a good fold the cloths' points part by little until the last
actions (``bench/cloth_effect.py``). This asks how much of the cloth the first frames carry all the
same, and whether a designed excitation at the start carries more: each motion (4 actions) is
played from the reset on cloths drawn from the paper's range, and a ridge regression
(:func:`halffold.learn.probe.ridge_fit`, the probe's; the penalty chosen on a split of the fitted
cloths) reads the normalised (elastic, bending) from the first F observed frames (the labelled upper
half relative to the gripper, as the model sees it, and the actions between them), fitted on three
quarters of the cloths and scored (R²) on the rest, clean and with the training's 0.5 mm of input
noise. Frame 0 is the reset's: the grasped corner already lifted 1 cm.

    python bench/cloth_excitation.py --cloths 400 --out runs/cloth-excitation.json
"""

from __future__ import annotations

import argparse
import json
import time
from typing import Any

import numpy as np

#: The suite's initial jitter (3 mm / 3 degrees from the reset seed).
JITTER = {"translation": 0.003, "rotation": 3.0}
UP, DOWN, OUT = (0.0, 0.0, 1.0), (0.0, 0.0, -1.0), (-1.0, 0.0, 0.0)


def motions(tuned: list[np.ndarray]) -> dict[str, list[tuple[float, ...]] | str]:
    """Candidate excitations (unit actions of v = 0.03 m each); ``tuned``: the tuned shape's first
    actions (what a good fold shows of the cloth)."""
    s = 1.0 / np.sqrt(2.0)
    return {
        "tuned shape (a good fold's start)": [tuple(map(float, a)) for a in tuned],
        "lift x4": [UP] * 4,
        "lift x2, lower x2": [UP, UP, DOWN, DOWN],
        "lift, lower, lift, lower": [UP, DOWN, UP, DOWN],
        "pull out x2 (-x), back x2": [OUT, OUT, (1.0, 0.0, 0.0), (1.0, 0.0, 0.0)],
        "lift and pull out x4 (-x, +z)": [(-s, 0.0, s)] * 4,
        "lift x2, pull out x2": [UP, UP, OUT, OUT],
        # chosen on each cloth from its own observations: the reader must also see the actions
        "the Random agent's start (other moves on every cloth)": "random",
    }


def tuned_start(steps: int) -> list[np.ndarray]:
    import gymnasium as gym
    from halffold.agents.registry import get

    env = gym.make("HalfFold-v0", config={"jitter": JITTER})
    agent = get("tuned-shape").factory(env.unwrapped, 0)
    obs, info = env.reset(seed=0)
    agent.reset(obs, info)
    out = []
    for _ in range(steps):
        a = np.asarray(agent.act(obs, info), dtype=np.float32)
        out.append(a)
        obs, _, _, _, info = env.step(a)
    env.close()
    return out


def histories(motion: list[tuple[float, ...]] | str, cloths: np.ndarray, seed0: int, steps: int) -> np.ndarray:
    """(cloths, (steps + 1) * U * 3) upper-half points relative to the gripper after each action, and
    the actions (steps * 3). ``motion``: the actions, or an agent (``"random"``) that chooses them on
    each cloth from its own observations."""
    import gymnasium as gym
    from halffold.agents.registry import get

    env = gym.make("HalfFold-v0", config={"jitter": JITTER})
    rows = []
    for i, (elastic, bending) in enumerate(cloths):
        obs, info = env.reset(seed=seed0 + i, options={"cloth": {"elastic": float(elastic), "bending": float(bending)}})
        agent = None
        if isinstance(motion, str):
            agent = get(motion).factory(env.unwrapped, seed0 + i)
            agent.reset(obs, info)
        upper = obs["labels"] == 1
        frames, actions = [obs["points"][upper] - info["gripper"]], []
        for k in range(steps):
            a = np.asarray(agent.act(obs, info) if agent is not None else motion[k], np.float32)  # type: ignore[index]
            obs, _, _, _, info = env.step(a)
            frames.append(obs["points"][upper] - info["gripper"])
            actions.append(a)
        rows.append(np.concatenate([np.concatenate(frames).reshape(-1), np.concatenate(actions)]).astype(np.float64))
    env.close()
    return np.stack(rows)


def identifiability(x: np.ndarray, y: np.ndarray, fit: int, noise: float, seed: int) -> list[float]:
    from halffold.learn.probe import r2_score, ridge_fit

    if noise > 0:
        x = x + np.random.default_rng(seed).normal(0.0, noise, x.shape)
    best = None
    for ridge in (1e-4, 1e-3, 1e-2, 1e-1):  # the penalty chosen on a split of the fitted cloths
        half = fit * 3 // 4
        r = float(np.mean(r2_score(ridge_fit(x[:half], y[:half], ridge)(x[half:fit]), y[half:fit])))
        if best is None or r > best[0]:
            best = (r, ridge)
    assert best is not None
    return [float(v) for v in r2_score(ridge_fit(x[:fit], y[:fit], best[1])(x[fit:]), y[fit:])]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--cloths", type=int, default=400, help="cloths drawn from [20, 100]^2 (a quarter held out)")
    p.add_argument("--noise", type=float, default=0.0005, help="input noise std (m) for the noisy column")
    p.add_argument("--seed", type=int, default=4000000, help="the first reset seed (and the cloths' draw)")
    p.add_argument("--out", help="write the result as JSON here")
    args = p.parse_args()

    import halffold  # noqa: F401  (registers HalfFold-v0)
    from halffold.learn.train import CLOTH_CENTRE, CLOTH_SCALE
    from tqdm import tqdm

    rng = np.random.default_rng(args.seed)
    cloths = rng.uniform(20.0, 100.0, size=(args.cloths, 2))
    y = (cloths - np.asarray(CLOTH_CENTRE)) / np.asarray(CLOTH_SCALE)
    fit = args.cloths * 3 // 4
    results: list[dict[str, Any]] = []
    steps = 4
    todo = motions(tuned_start(steps))
    for name, motion in tqdm(todo.items(), unit="motion", desc="excitations"):
        start = time.perf_counter()
        x = histories(motion, cloths, args.seed, steps)
        row = {"motion": name, "actions": motion if isinstance(motion, str) else [list(a) for a in motion]}
        row["seconds"] = time.perf_counter() - start
        points, actions = x[:, : -3 * steps].reshape(len(x), steps + 1, -1), x[:, -3 * steps :]
        for frames in range(1, steps + 2):  # the first F frames and the F - 1 actions between them
            cols = np.concatenate([points[:, :frames].reshape(len(x), -1), actions[:, : 3 * (frames - 1)]], axis=1)
            row[f"r2_after_{frames - 1}"] = identifiability(cols, y, fit, 0.0, args.seed)
            row[f"r2_noisy_after_{frames - 1}"] = identifiability(cols, y, fit, args.noise, args.seed)
        results.append(row)

    print(f"\nR² of (elastic, bending) on {args.cloths - fit} held-out cloths (ridge fitted on {fit})")
    after = ["frame 0", "after 1 action", "after 2", f"after {steps}"]
    print(f"| motion | {' | '.join(after)} | {' | '.join(f'{a}, {args.noise * 1e3:.1f} mm noise' for a in after)} |")
    print("|---|" + "---|" * 2 * len(after))
    for r in results:
        cols = [r[f"r2_after_{k}"] for k in (0, 1, 2, steps)] + [r[f"r2_noisy_after_{k}"] for k in (0, 1, 2, steps)]
        print(f"| {r['motion']} | " + " | ".join(f"{v[0]:.2f} / {v[1]:.2f}" for v in cols) + " |")
    if args.out:
        from pathlib import Path

        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        Path(args.out).write_text(
            json.dumps({"cloths": args.cloths, "held_out": args.cloths - fit, "results": results}, indent=1)
        )


if __name__ == "__main__":
    main()
