"""Python env speed: steps/s of HalfFold-v0 (single and native vector env) and the Python overhead
per step against the pure Rust step.

    python bench/bench_env.py [--episodes 12] [--vector-steps 150] [--envs 1 2 8] [--json FILE]

- Rust: ``_core.Env.rollout`` runs an episode's actions in one call, so no Python runs per step.
- Python: the same episodes (same seeds, same actions, hence the same physics, step for step)
  through ``HalfFoldEnv.step`` (unwrapped) and through ``gymnasium.make("HalfFold-v0")`` (with
  Gymnasium's default wrappers). Overhead = (Python time - Rust time) / Rust time, over the same
  steps. The three are interleaved episode by episode so that load from other processes hits
  them alike; since that load still adds noise of several percent, the cost outside the physics is
  also measured directly: the same calls on one-substep actions, against the Rust loop.
- Vector: ``gymnasium.make_vec(..., vectorization_mode="vector_entry_point")`` with N envs,
  random actions, autoreset included; env-steps/s = N * steps / time.

Episodes use random actions in [-1, 1]^3 (a seeded stream), so most run the full 25 steps, and
every episode's time includes its end (release, 0.28 s of settling, scoring).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import time
from typing import Any

import gymnasium as gym
import halffold
import numpy as np
from tqdm import tqdm


def episode_actions(seed: int, max_steps: int) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-1, 1, size=(max_steps, 3)).astype(np.float32)


def bench_single(episodes: int, progress: tqdm) -> dict[str, Any]:
    made = gym.make("HalfFold-v0")
    env = made.unwrapped  # one env for all three variants: same memory, same caches
    totals = {"rust": 0.0, "python": 0.0, "gym.make": 0.0}
    per_step: dict[str, list[float]] = {k: [] for k in totals}
    ratios: dict[str, list[float]] = {"python": [], "gym.make": []}
    steps = 0
    for ep in range(-1, episodes):  # episode -1 warms up
        seed = 1000 + max(ep, 0)
        actions = episode_actions(seed, env.max_steps)
        env.reset(seed=seed)
        k = len(env.core.rollout(actions)[0])  # the episode's length
        times: dict[str, float] = {}
        order = list(totals)
        order = order[ep % 3 :] + order[: ep % 3]  # rotate, so that no variant always runs first
        for name in order:
            runner = made if name == "gym.make" else env
            runner.reset(seed=seed)
            t0 = time.perf_counter()
            if name == "rust":
                rewards, _, _, _ = env.core.rollout(actions)
            else:
                for i in range(k):
                    _, r, terminated, _, _ = runner.step(actions[i])
            times[name] = time.perf_counter() - t0
        assert len(rewards) == k and terminated and np.float32(r) == rewards[-1], "the Python and Rust episodes differ"
        if ep < 0:
            continue
        steps += k
        for name, t in times.items():
            totals[name] += t
            per_step[name].append(t / k)
        for name in ratios:
            ratios[name].append(times[name] / times["rust"] - 1.0)
        progress.update(1)
    result: dict[str, Any] = {"episodes": episodes, "steps": steps}
    for name, t in totals.items():
        result[name] = {
            "steps_per_s": steps / t,
            "ms_per_step": 1e3 * t / steps,
            "median_ms_per_step": 1e3 * statistics.median(per_step[name]),
        }
    for name in ("python", "gym.make"):
        result[name]["overhead"] = totals[name] / totals["rust"] - 1.0
        result[name]["overhead_us_per_step"] = 1e6 * (totals[name] - totals["rust"]) / steps
        result[name]["overhead_median_paired"] = statistics.median(ratios[name])
    return result


def bench_fixed_overhead(steps: int = 400, repeats: int = 5) -> dict[str, float]:
    """The per-step cost outside the physics, in µs: the same calls on a cloth whose action is one
    solver substep (the 625-particle observation and the IoU are still computed), min of repeats."""
    cheap = {"config": {"sim": {"substeps": 1}, "task": {"action_time": 0.01, "max_steps": steps + 1}}}
    env = halffold.HalfFoldEnv(**cheap)
    made = gym.make("HalfFold-v0", **cheap)
    zeros = np.zeros((steps, 3), np.float32)
    a = zeros[0]
    best = {"rust": np.inf, "core.step": np.inf, "python": np.inf, "gym.make": np.inf}
    for _ in range(repeats):
        env.reset(seed=0)
        t0 = time.perf_counter()
        env.core.rollout(zeros)
        best["rust"] = min(best["rust"], time.perf_counter() - t0)
        for name, step in (("core.step", env.core.step), ("python", env.step), ("gym.make", made.step)):
            (made if name == "gym.make" else env).reset(seed=0)
            t0 = time.perf_counter()
            for _ in range(steps):
                step(a)
            best[name] = min(best[name], time.perf_counter() - t0)
    us = {k: 1e6 * v / steps for k, v in best.items()}
    return {"rust_us": us["rust"], **{f"{k}_extra_us": us[k] - us["rust"] for k in ("core.step", "python", "gym.make")}}


def bench_vector(n: int, steps: int, progress: tqdm) -> dict[str, Any]:
    envs = gym.make_vec("HalfFold-v0", num_envs=n, vectorization_mode="vector_entry_point")
    envs.reset(seed=0)
    rng = np.random.default_rng(n)
    actions = rng.uniform(-1, 1, size=(steps + 5, n, 3)).astype(np.float32)
    for a in actions[:5]:  # warm up
        envs.step(a)
    ended = 0
    t0 = time.perf_counter()
    for a in actions[5:]:
        _, _, terminated, _, _ = envs.step(a)
        ended += int(terminated.sum())
        progress.update(1)
    t = time.perf_counter() - t0
    envs.close()
    return {
        "num_envs": n,
        "steps": steps,
        "env_steps_per_s": n * steps / t,
        "batch_steps_per_s": steps / t,
        "episodes_ended": ended,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=24, help="single-env episodes per variant")
    parser.add_argument("--vector-steps", type=int, default=150, help="batch steps per vector size")
    parser.add_argument("--envs", type=int, nargs="+", default=[1, 2, 8], help="vector sizes")
    parser.add_argument("--json", help="also write the results here")
    args = parser.parse_args()

    machine = {
        "cpus": os.cpu_count(),
        "rayon_threads": os.environ.get("RAYON_NUM_THREADS", "default"),
        "load_avg": os.getloadavg()[0] if hasattr(os, "getloadavg") else None,
        "python": platform.python_version(),
        "halffold": halffold.__version__,
        "simulator": halffold.SIMULATOR_VERSION,
    }
    total = args.episodes + len(args.envs) * args.vector_steps
    with tqdm(total=total, desc="bench", unit="it") as progress:
        single = bench_single(args.episodes, progress)
        fixed = bench_fixed_overhead()
        vector = [bench_vector(n, args.vector_steps, progress) for n in args.envs]
    machine["load_avg_after"] = os.getloadavg()[0] if hasattr(os, "getloadavg") else None

    print(
        f"\nhalffold {machine['halffold']} ({machine['simulator']}), Python {machine['python']}, "
        f"{machine['cpus']} CPUs, load average {machine['load_avg']:.1f} -> {machine['load_avg_after']:.1f}"
    )
    print(f"\nSingle env, default cloth (625 particles), {single['episodes']} episodes, {single['steps']} steps:\n")
    print("| variant | steps/s | ms/step (median) | vs Rust: total time (median of per-episode ratios) |")
    print("|---|---|---|---|")
    for name, label in (
        ("rust", "Rust (`_core.Env.rollout`, one call per episode)"),
        ("python", "`HalfFoldEnv.step` (unwrapped)"),
        ("gym.make", '`gym.make("HalfFold-v0")` (default wrappers)'),
    ):
        r = single[name]
        over = f"{100 * r['overhead']:+.1f}% ({100 * r['overhead_median_paired']:+.1f}%)" if "overhead" in r else "—"
        print(f"| {label} | {r['steps_per_s']:.0f} | {r['ms_per_step']:.2f} ({r['median_ms_per_step']:.2f}) | {over} |")
    rust_ms = single["rust"]["median_ms_per_step"]
    print(
        "\nPer-step cost outside the physics (one-substep actions, min of 5 x 400 steps), and its share of the "
        f"default Rust step ({rust_ms:.2f} ms, median):\n"
    )
    print("| call | extra µs/step over the Rust loop | share of a default step |")
    print("|---|---|---|")
    for key, label in (
        ("core.step", "`_core.Env.step` (binding, fresh numpy arrays)"),
        ("python", "`HalfFoldEnv.step`"),
        ("gym.make", "`gym.make` env `.step`"),
    ):
        extra = fixed[f"{key}_extra_us"]
        print(f"| {label} | {extra:.1f} | {100 * extra / (1e3 * rust_ms):.2f}% |")
    base = vector[0]["env_steps_per_s"] if vector else 1.0
    print(
        f"\nNative vector env (`make_vec`, vector_entry_point), {args.vector_steps} batch steps each, autoreset included:\n"
    )
    print("| num_envs | env-steps/s | batch steps/s | vs 1 env |")
    print("|---|---|---|---|")
    for v in vector:
        print(
            f"| {v['num_envs']} | {v['env_steps_per_s']:.0f} | {v['batch_steps_per_s']:.1f} | {v['env_steps_per_s'] / base:.2f}x |"
        )
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"machine": machine, "single": single, "fixed_overhead": fixed, "vector": vector}, f, indent=2)


if __name__ == "__main__":
    main()
