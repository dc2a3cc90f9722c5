"""AdaFold's speed: one control step (N = 100, H = 12), one whole fold, and training throughput.

    python bench/bench_adafold.py                      # the shipped small model, 1 and 2 torch threads
    python bench/bench_adafold.py --size paper --device cuda --threads 1   # the reference widths (untrained weights)

A control step is timed at t = 0 (the longest plans: H = 12 sampled actions plus place reaching)
after one warm-up step, as the median of ``--repeats`` fresh episodes; it includes ask, the
model (z and all N candidates of every horizon step), the cost and tell. Training throughput
is samples per second of the training loop (M = 3, K = 3, batch 32 or `--batch`, augmentation) on a
freshly collected 32-trajectory dataset, run as ``halffold train --threads N`` runs it (on a
CPU, N shards of each batch at once). The load average is printed: on a shared machine
compare only runs made at the same load.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

os.environ.setdefault("RAYON_NUM_THREADS", "2")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--model", default=None, help="checkpoint (default: the shipped small; with --size: untrained)")
    p.add_argument("--size", default=None, choices=["small", "paper"], help="time an untrained model of this size")
    p.add_argument("--device", default="cpu")
    p.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    p.add_argument("--candidates", type=int, default=100)
    p.add_argument("--horizon", type=int, default=12)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--compile", action="store_true", help="AdaFold(compile=True): torch.compile's forward model")
    p.add_argument("--no-control", action="store_true", help="skip the control step and the whole fold")
    p.add_argument("--no-fold", action="store_true", help="skip the whole-fold timing")
    p.add_argument("--no-train", action="store_true", help="skip the training throughput")
    p.add_argument("--train-batches", type=int, default=8)
    p.add_argument("--batch", type=int, default=32, help="training batch size (32: halffold train's default)")
    p.add_argument(
        "--eager", action="store_true", help="train in eager torch, without the fused kernels (BallMlp, Interpolate)"
    )
    args = p.parse_args()

    import gymnasium as gym
    import halffold  # noqa: F401
    import numpy as np
    import torch
    from halffold.agents import rollout
    from halffold.learn.agents import AdaFold, load_model
    from halffold.learn.model import AdaFoldModel, model_config

    def make_model() -> AdaFoldModel:
        if args.size is not None:
            torch.manual_seed(0)
            cfg = model_config(args.size)
            cfg["num_points"] = 300
            return AdaFoldModel(cfg).to(args.device).eval()
        return load_model(args.model, device=args.device)

    print(f"load average {os.getloadavg()}, device {args.device}")
    results: dict[str, object] = {"load": os.getloadavg(), "train_batch": args.batch, "train_eager": args.eager}
    env = gym.make("HalfFold-v0")
    kw: dict[str, Any] = {"device": args.device, "compile": args.compile}
    for threads in [] if args.no_control else args.threads:
        torch.set_num_threads(threads)
        model = make_model()
        times, model_times, cpu = [], [], []
        for r in range(args.repeats):
            agent = AdaFold(env, model, seed=r, candidates=args.candidates, horizon=args.horizon, **kw)
            obs, info = env.reset(seed=r)
            agent.reset(obs, info)
            agent.act(obs, info)  # warm-up (first-call allocations)
            obs, info = env.reset(seed=r)
            agent.reset(obs, info)
            if args.device.startswith("cuda"):
                torch.cuda.synchronize()
            c0, t0 = time.process_time(), time.perf_counter()
            agent.act(obs, info)
            if args.device.startswith("cuda"):
                torch.cuda.synchronize()
            times.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
            model_times.append(agent.model_seconds[-1])
        line = {
            "threads": threads,
            "control_step_s": statistics.median(times),
            "model_s": statistics.median(model_times),
            "cpu_s": statistics.median(cpu),
        }
        print(
            f"control step (N={args.candidates}, H={args.horizon}, t=0), {threads} thread(s): "
            f"{line['control_step_s']:.2f} s (model {line['model_s']:.2f} s, process CPU {line['cpu_s']:.2f} s)"
        )
        if not args.no_fold:
            agent = AdaFold(env, model, seed=0, candidates=args.candidates, horizon=args.horizon, **kw)
            if args.compile:  # a fresh agent after the compiling call (acting draws from the planner's RNG)
                obs, info = env.reset(seed=0)
                agent.reset(obs, info)
                agent.act(obs, info)
                agent = AdaFold(env, model, seed=0, candidates=args.candidates, horizon=args.horizon, **kw)
            t0 = time.perf_counter()
            res = rollout(env, agent, seed=0)
            line["fold_s"] = time.perf_counter() - t0
            line["fold_steps"] = len(res.actions)
            line["fold_iou"] = res.final_iou
            print(
                f"whole fold, {threads} thread(s): {line['fold_s']:.1f} s ({len(res.actions)} actions, "
                f"{len(agent.model_seconds)} planned; final IoU {res.final_iou:.3f})"
            )
        results[f"threads_{threads}"] = line

    if not args.no_train:
        from halffold.data.collect import collect
        from halffold.data.schema import Trajectories
        from halffold.data.windows import Windows
        from halffold.learn.train import Augment, ShardedStep, adam, augment
        from halffold.nn.pointnet import FeaturePropagation, SetAbstraction

        with tempfile.TemporaryDirectory() as d:
            path = Path(d) / "bench.h5"
            t0 = time.perf_counter()
            collect(path, 32, seed=0, progress=False)
            print(f"collect: 32 trajectories in {time.perf_counter() - t0:.1f} s")
            data = Trajectories.load(path)
        rng = np.random.default_rng(0)
        for threads in args.threads:
            # as `halffold train --threads N` runs on a CPU: N shards of each batch, one torch thread each
            shards = threads if args.device == "cpu" else 1
            torch.set_num_threads(1 if shards > 1 else threads)
            model = make_model().train()
            for m in model.modules():
                if isinstance(m, (SetAbstraction, FeaturePropagation)):
                    m.fused = not args.eager
            w = Windows(data)
            w.precompute_graphs(model)
            step = ShardedStep(model, adam(model.parameters(), 1e-3, args.device), shards)

            def one(w: Windows = w, step: Any = step) -> None:
                step(augment(w.sample(rng.integers(0, len(w), args.batch)), rng, Augment()), args.device)

            one()
            if args.device.startswith("cuda"):
                torch.cuda.synchronize()
            t0 = time.perf_counter()
            for _ in range(args.train_batches):
                one()
            if args.device.startswith("cuda"):
                torch.cuda.synchronize()
            sps = args.batch * args.train_batches / (time.perf_counter() - t0)
            step.close()
            results[f"train_threads_{threads}"] = sps
            how = "eager" if args.eager else "fused"
            print(f"training, {threads} thread(s), batch {args.batch}, {how}: {sps:.1f} samples/s")
    print(json.dumps(results))


if __name__ == "__main__":
    main()
