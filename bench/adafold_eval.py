"""AdaFold's evaluation: model accuracy and folds (docs/BENCHMARKS.md, "AdaFold").

    python bench/adafold_eval.py accuracy            # model vs no-learning predictors, z zeroed / shuffled
    python bench/adafold_eval.py folds --folds 10    # AdaFold, -OL, -NL, Triangular, Oracle: final IoU

``accuracy`` collects held-out trajectories (seeds from 2,000,000, never used for training) on
the training cloth and on each of the 10 unseen cloths of :data:`CLOTHS`, and scores the
model's one-step and M-step predictions (MSE and Chamfer of the upper half) against
``unchanged`` and ``rigid``, and with z zeroed or shuffled across cloths.

``folds`` runs each agent on the same folds: the training cloth (40, 60) with a 3 mm / 3° initial
jitter (reset seeds 0, 1, ...), and the 10 cloths of :data:`CLOTHS` (one fold each, the same
jitter). Results are appended to ``--out`` (JSON lines), so a run can be resumed or extended.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

#: 10 unseen cloths: (elastic, bending) drawn uniformly in [20, 100] (numpy seed 2024).
CLOTHS: list[tuple[float, float]] = [
    tuple(float(round(x, 1)) for x in row) for row in np.random.default_rng(2024).uniform(20, 100, (10, 2))
]
TRAINING = (40.0, 60.0)
JITTER = {"translation": 0.003, "rotation": 3.0}
#: The fixed shape of the reference grid tuned on the training cloth (docs/DESIGN.md).
TUNED_SHAPE = {"kind": "arc3d", "height": 0.08, "alpha": 0.7, "offset": 0.07}


def _accuracy(args: argparse.Namespace) -> None:
    import torch
    from halffold.learn.agents import load_model
    from halffold.learn.dataset import Trajectories, Windows, collect
    from halffold.learn.evaluate import accuracy

    torch.set_num_threads(args.threads)
    model = load_model(args.model)
    data_dir = Path(args.data_dir)
    sets = {"training cloth (40, 60)": [TRAINING], "10 unseen cloths": CLOTHS}
    rows = {}
    for name, cloths in sets.items():
        parts = []
        for k, (e, b) in enumerate(cloths):
            path = data_dir / f"eval_{e:g}_{b:g}.h5"
            if not path.exists():
                collect(
                    path,
                    args.trajectories,
                    seed=2_000_000 + 1000 * k,
                    cloth={"elastic": e, "bending": b},
                    progress=False,
                )
            parts.append(Trajectories.load(path))
        merged = _merge(parts)
        w = Windows(merged, horizon=3, history=int(model.config["history"]), labels=bool(model.config["labels"]))
        w.precompute_centres(model)
        t0 = time.perf_counter()
        rows[name] = accuracy(model, w)
        print(f"{name}: {len(w)} samples, {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    print("| data | predictor | MSE 1 step (mm²) | MSE 3 steps (mm²) | Chamfer 1 step (mm²) | Chamfer 3 steps (mm²) |")
    print("|---|---|---|---|---|---|")
    for name, res in rows.items():
        for pred, r in res.items():
            vals = " | ".join(f"{1e6 * r[k]:.1f}" for k in ("mse1", "mse3", "chamfer1", "chamfer3"))
            print(f"| {name} | {pred} | {vals} |")
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=2))


def _merge(parts: list) -> object:
    from halffold.learn.dataset import Trajectories

    if len(parts) == 1:
        return parts[0]
    offsets = np.cumsum([0] + [len(p.points) for p in parts[:-1]])
    cat = np.concatenate
    return Trajectories(
        points=cat([p.points for p in parts]),
        gripper=cat([p.gripper for p in parts]),
        action=cat([p.action for p in parts]),
        iou=cat([p.iou for p in parts]),
        start=cat([p.start + o for p, o in zip(parts, offsets)]),
        length=cat([p.length for p in parts]),
        labels=cat([p.labels for p in parts]),
        elastic=cat([p.elastic for p in parts]),
        bending=cat([p.bending for p in parts]),
        seed=cat([p.seed for p in parts]),
        final_iou=cat([p.final_iou for p in parts]),
        attrs=parts[0].attrs,
    )


def _agent(name: str, env: object, args: argparse.Namespace, seed: int) -> object:
    from halffold.agents import OracleAgent
    from halffold.baselines import FixedShape, Triangular
    from halffold.learn.agents import AdaFold, AdaFoldNL, AdaFoldOL

    n = args.candidates
    if name == "triangular":
        return Triangular(env)
    if name == "tuned-shape":  # the reference grid's best shape on the training cloth (SPEC §8)
        return FixedShape(env, shape=TUNED_SHAPE)
    if name == "oracle":
        return OracleAgent(env, candidates=args.oracle_candidates, seed=seed)
    if name == "adafold":
        return AdaFold(env, args.model, seed=seed, candidates=n)
    if name == "adafold-z0":
        return AdaFold(env, args.model, seed=seed, candidates=n, zero_z=True)
    if name == "adafold-ol":
        return AdaFoldOL(env, args.model, seed=seed, candidates=n)
    if name == "adafold-nl":
        return AdaFoldNL(env, args.model_nl, seed=seed, candidates=n)
    raise ValueError(name)


def _folds(args: argparse.Namespace) -> None:
    import gymnasium as gym
    import halffold  # noqa: F401
    import torch
    from halffold.agents import rollout

    torch.set_num_threads(args.threads)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    done = set()
    if out.exists():
        for line in out.read_text().splitlines():
            r = json.loads(line)
            done.add((r["agent"], r["set"], r["fold"]))
    folds = []
    if "train" in args.sets:
        folds += [("training", i, TRAINING) for i in range(args.folds)]
    if "random" in args.sets:
        folds += [("random", i, CLOTHS[i % len(CLOTHS)]) for i in range(args.folds)]
    for agent_name in args.agents:
        for set_name, i, (e, b) in folds:
            if (agent_name, set_name, i) in done:
                continue
            env = gym.make(
                "HalfFold-v0", cloth={"elastic": e, "bending": b}, config={"jitter": JITTER}, obs_mode=args.obs_mode
            )
            agent = _agent(agent_name, env, args, seed=i)
            t0 = time.perf_counter()
            res = rollout(env, agent, seed=i)
            row = {
                "agent": agent_name,
                "set": set_name,
                "fold": i,
                "elastic": e,
                "bending": b,
                "final_iou": res.final_iou,
                "steps": len(res.actions),
                "seconds": time.perf_counter() - t0,
            }
            with out.open("a") as f:
                f.write(json.dumps(row) + "\n")
            print(json.dumps(row), flush=True)
    _table(out)


ORDER = ["triangular", "tuned-shape", "adafold-ol", "adafold-nl", "adafold-z0", "adafold", "oracle"]


def _table(path: Path) -> None:
    rows = [json.loads(line) for line in path.read_text().splitlines()]
    agents = sorted({r["agent"] for r in rows}, key=lambda a: ORDER.index(a))
    print("| agent | training cloth | 10 random cloths |")
    print("|---|---|---|")
    for a in agents:
        cells = []
        for s in ("training", "random"):
            v = [r["final_iou"] for r in rows if r["agent"] == a and r["set"] == s]
            cells.append(f"{np.mean(v):.2f} ± {np.std(v):.2f} ({len(v)})" if v else "—")
        print(f"| {a} | {cells[0]} | {cells[1]} |")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="cmd", required=True)
    a = sub.add_parser("accuracy")
    a.add_argument("--model", default=None, help="checkpoint (default: the shipped small)")
    a.add_argument("--data-dir", default="out/adafold_eval")
    a.add_argument("--trajectories", type=int, default=10, help="held-out trajectories per cloth")
    a.add_argument("--threads", type=int, default=2)
    a.add_argument("--json", default=None)
    a.set_defaults(run=_accuracy)
    f = sub.add_parser("folds")
    f.add_argument("--agents", nargs="+", default=["triangular", "adafold-ol", "adafold", "adafold-nl", "oracle"])
    f.add_argument("--sets", nargs="+", default=["train", "random"])
    f.add_argument("--folds", type=int, default=10)
    f.add_argument("--candidates", type=int, default=100)
    f.add_argument("--oracle-candidates", type=int, default=100)
    f.add_argument("--model", default=None)
    f.add_argument("--model-nl", default=None)
    f.add_argument("--threads", type=int, default=2)
    f.add_argument("--obs-mode", default="particles", help="particles, or camera (AdaFold from the labelled clouds)")
    f.add_argument("--out", default="out/adafold_eval/folds.jsonl")
    f.set_defaults(run=_folds)
    t = sub.add_parser("table")
    t.add_argument("--out", default="out/adafold_eval/folds.jsonl")
    t.set_defaults(run=lambda args: _table(Path(args.out)))
    args = p.parse_args()
    os.environ.setdefault("RAYON_NUM_THREADS", "2")
    args.run(args)


if __name__ == "__main__":
    main()
