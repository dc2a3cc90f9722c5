"""How much of the cloth can any z hold? An upper bound for AdaFold's adaptation module.

The position loss never asked g_ψ for the cloth, and z did not learn it (``halffold probe``). This
script asks directly: g_ψ's own architecture (a fresh one, the model's size), trained on nothing but
the cloth, reads the normalised (elastic, bending) from K + 1 frames of history, and is scored (R²)
on the windows of held-out trajectories on other cloths. Beside it, a ridge regression on the raw
history (the upper half relative to the gripper, and the actions): the linear floor.

    python bench/cloth_identifiability.py --data data/cloths.h5 --val data/cloths_val.h5 --history 3 --minutes 12

If g_ψ trained for the cloth alone cannot read it, no weighting of a cloth term beside the position
loss will make z hold it: the history does not carry it. Windows whose history reaches before the
episode's start are left out (their padded frames say nothing about the cloth).
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np


def full_history(windows: object) -> np.ndarray:
    """Indices of the windows whose K + 1 frames are all real (t >= K)."""
    return np.flatnonzero(windows.index[:, 2] >= windows.K)  # type: ignore[attr-defined]


def raw_features(windows: object, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The history as one vector per window (upper half minus gripper, actions), and the cloth."""
    s = windows.sample(idx)  # type: ignore[attr-defined]
    rel = s["hist_points"] - s["hist_gripper"][:, :, None]
    x = np.concatenate([rel.reshape(len(idx), -1), s["hist_action"].reshape(len(idx), -1)], axis=1)
    return x.astype(np.float64), s["cloth"].astype(np.float64)


def ridge(train: tuple[np.ndarray, np.ndarray], test: tuple[np.ndarray, np.ndarray], alpha: float) -> list[float]:
    """Held-out R² (elastic, bending) of the project's probe regression (:func:`halffold.learn.probe.ridge_fit`)."""
    from halffold.learn.probe import r2_score, ridge_fit

    return [float(v) for v in r2_score(ridge_fit(*train, alpha)(test[0]), test[1])]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--data", nargs="+", default=["data/cloths.h5"], help="training files (random cloths)")
    parser.add_argument("--val", default="data/cloths_val.h5", help="held-out trajectories on other cloths")
    parser.add_argument("--history", type=int, default=3, help="K: frames of history before frame t")
    parser.add_argument("--minutes", type=float, default=12.0, help="training budget")
    parser.add_argument("--batch", type=int, default=32)
    parser.add_argument("--lr", type=float, default=1e-3)
    parser.add_argument("--threads", type=int, default=1, help="torch threads")
    parser.add_argument("--motion", action="store_true", help="g_ψ with each point's motion as a feature (z_motion)")
    parser.add_argument(
        "--encoder",
        choices=("gpsi", "mlp"),
        default="gpsi",
        help="gpsi: AdaFold's g_ψ; mlp: an MLP on the tracked points' history (as the ridge sees it, no rotations)",
    )
    parser.add_argument(
        "--noise",
        type=float,
        default=0.0005,
        help="input noise std (m) in training and for the noisy ridge (default: training's)",
    )
    parser.add_argument("--rotation", type=float, default=30.0, help="g_ψ's rotation augmentation (degrees)")
    parser.add_argument("--standardize", action="store_true", help="mlp: standardise each input feature")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", help="write the result as JSON here")
    args = parser.parse_args()

    import torch
    from halffold.data.schema import Trajectories
    from halffold.data.windows import Windows
    from halffold.learn.model import AdaFoldModel
    from halffold.learn.probe import r2_score
    from halffold.learn.train import CLOTH_CENTRE, CLOTH_SCALE, Augment, adam, augment, to_tensors
    from tqdm import tqdm

    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    rng = np.random.default_rng(args.seed)
    model = AdaFoldModel(size="small", history=args.history, z_motion=args.motion)
    head = torch.nn.Linear(model.z_dim, 2)
    train = Windows(Trajectories.concat([Trajectories.load(p) for p in args.data]), 1, args.history)
    val = Windows(Trajectories.load(args.val), 1, args.history)
    for w in (train, val):
        w.precompute_graphs(model)
    tr_idx, va_idx = full_history(train), full_history(val)
    n_cloths = len(np.unique(np.stack([val.data.elastic, val.data.bending], 1), axis=0))
    print(f"{len(tr_idx)} training windows, {len(va_idx)} held-out windows on {n_cloths} cloths")

    result: dict[str, object] = {
        "history": args.history,
        "encoder": args.encoder,
        "motion": args.motion,
        "noise": args.noise,
        "standardize": args.standardize,
        "rotation": args.rotation if args.encoder == "gpsi" else 0.0,
        "train_windows": len(tr_idx),
        "val_windows": len(va_idx),
    }
    lin_tr = raw_features(train, tr_idx[rng.permutation(len(tr_idx))[:6000]])
    lin_va = raw_features(val, va_idx)
    result["ridge_r2"] = {str(a): ridge(lin_tr, lin_va, a) for a in (1e-3, 1e-2, 1e-1)}
    print("ridge on the raw history, R² (elastic, bending):", result["ridge_r2"])
    # The same with the training's input noise on the points: is what the ridge reads above it?
    p = (args.history + 1) * train.num_points * 3

    def noisy(xy: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        x = xy[0].copy()
        x[:, :p] += args.noise * rng.standard_normal((len(x), p))
        return x, xy[1]

    result["ridge_r2_noisy"] = {str(a): ridge(noisy(lin_tr), noisy(lin_va), a) for a in (1e-3, 1e-2, 1e-1)}
    print(f"the same, points with noise of {1000 * args.noise:g} mm:", result["ridge_r2_noisy"])

    def targets(t: dict) -> torch.Tensor:
        return (t["cloth"] - CLOTH_CENTRE) / CLOTH_SCALE

    def evaluate() -> list[float]:
        model.eval()
        preds, truth = [], []
        with torch.no_grad():
            for i in range(0, len(va_idx), 128):
                t = to_tensors(val.sample(va_idx[i : i + 128]), "cpu")
                preds.append(head(encode(t)).numpy())
                truth.append(targets(t).numpy())
        model.train()
        return [float(v) for v in r2_score(np.concatenate(preds), np.concatenate(truth))]

    encode = model.encode_batch
    params = list(model.adaptation.parameters()) + list(head.parameters())
    aug = Augment(rotation=args.rotation, noise=args.noise)
    if args.encoder == "mlp":
        width = (args.history + 1) * (train.num_points + 2) * 3
        net = torch.nn.Sequential(torch.nn.Linear(width, 256), torch.nn.ReLU(), torch.nn.Linear(256, model.z_dim))

        def features(t: dict) -> torch.Tensor:
            rel = t["hist_points"] - t["hist_gripper"][:, :, None]
            x = torch.cat([rel.flatten(1), t["hist_gripper"].flatten(1), t["hist_action"].flatten(1) / 0.03], 1)
            return x * 10.0

        mu, sd = torch.zeros(width), torch.ones(width)
        if args.standardize:  # each feature to zero mean, unit variance over the training windows, as the ridge
            x = features(to_tensors(train.sample(tr_idx[rng.permutation(len(tr_idx))[:4000]]), "cpu"))
            mu, sd = x.mean(0), x.std(0) + 1e-6

        def encode(t: dict) -> torch.Tensor:
            return net((features(t) - mu) / sd)

        params = list(net.parameters()) + list(head.parameters())
        aug = Augment(rotation=0.0, noise=args.noise)  # an MLP on coordinates is not rotation-invariant
    opt = adam(params, args.lr, "cpu")
    curve = []
    start, step, seen = time.monotonic(), 0, 0
    bar = tqdm(
        total=int(args.minutes * 60),
        unit="s",
        desc=f"{args.encoder} for the cloth, K={args.history}{', motion' if args.motion else ''}",
    )
    while time.monotonic() - start < args.minutes * 60:
        batch = augment(train.sample(tr_idx[rng.integers(0, len(tr_idx), args.batch)]), rng, aug)
        t = to_tensors(batch, "cpu")
        loss = ((head(encode(t)) - targets(t)) ** 2).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
        step, seen = step + 1, seen + args.batch
        if step % 250 == 0:
            score = evaluate()
            curve.append({"samples": seen, "train_mse": loss.item(), "val_r2": score})
            bar.set_postfix(loss=f"{float(loss):.3f}", r2=f"{score[0]:.2f}/{score[1]:.2f}")
        bar.update(min(int(time.monotonic() - start), bar.total) - bar.n)
    bar.close()
    result.update(samples=seen, minutes=args.minutes, curve=curve, gpsi_r2=evaluate())
    print("g_ψ trained for the cloth alone, held-out R² (elastic, bending):", result["gpsi_r2"])
    if args.out:
        with open(args.out, "w") as fh:
            json.dump(result, fh, indent=1)


if __name__ == "__main__":
    main()
