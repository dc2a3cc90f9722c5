"""Does f_θ use the cloth it is given? A cloth-reader model's error with its own cloth, with
another trajectory's, and with every cloth read as the range's centre.

A model trained with ``halffold train --cloth-reader`` holds the cloth in z's last two numbers
(``halffold probe`` reads it there), but holding it and using it differ: if f_θ's predictions
depend on the cloth, giving each window another trajectory's cloth (g_ψ's part of z kept) costs
error. Windows of a dataset of random cloths (``halffold collect --randomize``), M steps from
each frame; errors in mm² (``halffold.learn.evaluate.accuracy``), after the first and the M-th step.

With ``--groups FILE`` (``halffold collect --cloth-groups K``: each episode's moves on K cloths) it
reports instead how much of what sets the cloths' motions apart each model predicts
(``halffold.learn.probe.cloth_effect``; any model, the sibling's-cloth share for reader models).

    python bench/cloth_use.py --models runs/reader/model.safetensors --data data/cloths_val.h5 \\
        --horizon 3 --out runs/cloth-use.json
    python bench/cloth_use.py --models small-v4 runs/reader/model.safetensors --groups data/cloth-groups_val.h5
"""

from __future__ import annotations

import argparse
import json


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--models", nargs="+", required=True, help="checkpoints trained with --cloth-reader")
    p.add_argument("--data", default="data/cloths_val.h5", help="trajectories of random cloths")
    p.add_argument("--horizon", type=int, default=3, help="M, the steps predicted from each frame")
    p.add_argument("--groups", default=None, help="cloth groups (collect --cloth-groups): the cloth's effect instead")
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--out", default=None, help="write the numbers here as JSON")
    args = p.parse_args()

    import torch
    from halffold.data.schema import Trajectories
    from halffold.data.windows import Windows
    from halffold.learn.agents import load_model
    from halffold.learn.evaluate import accuracy
    from halffold.learn.probe import cloth_effect

    torch.set_num_threads(args.threads)
    data = Trajectories.load(args.groups or args.data)
    results = {}
    for name in args.models:
        model = load_model(name)
        if not args.groups and model.reader is None:
            raise SystemExit(f"{name} has no cloth reader (train it with --cloth-reader)")
        w = Windows(data, args.horizon, int(model.config["history"]), labels=bool(model.config.get("labels", True)))
        w.precompute_graphs(model)
        if args.groups:
            results[name] = effect = cloth_effect(model, w)
            shares = "  ".join(f"{k} {effect[k]:.1%}" for k in ("explained", "swapped", "carried") if k in effect)
            print(
                f"{name}: the cloth's effect {effect['effect'] * 1e6:.2f} mm² ({effect['groups']:.0f} groups), {shares}"
            )
            continue
        acc = accuracy(model, w)
        results[name] = acc
        print(f"{name} ({len(w)} windows of {args.data}, M = {args.horizon}), mm²:")
        for predictor, row in acc.items():
            cells = "  ".join(f"{k} {v * 1e6:7.2f}" for k, v in row.items())
            print(f"  {predictor:28s} {cells}")
    if args.out:
        with open(args.out, "w") as f:
            json.dump({"data": args.groups or args.data, "horizon": args.horizon, "models": results}, f, indent=1)


if __name__ == "__main__":
    main()
