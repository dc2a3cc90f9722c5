"""What z holds: two tests of AdaFold's adaptation module g_ψ.

- :func:`z_swap`: on windows with identical action histories on several cloths (the random sampler
  with one seed draws the same moves whatever the cloth), predict each window with its own z, with
  the z of the same window on another cloth, and with the z of another window of its own cloth.
  A z that encodes the cloth costs more when swapped across cloths than within one
  (``across / within`` > 1); a z that encodes the fold's state costs more within.
- :func:`linear_probe`: a ridge regression from z to (elastic, bending), fitted on some cloths and
  scored (R²) on held-out ones.
- :func:`cloth_effect`: on the same moves replayed on several cloths, how much of what sets the
  cloths' motions apart the model predicts (a model blind to the cloth predicts none of it).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

__all__ = ["SWAP_CLOTHS", "encode_all", "z_swap", "linear_probe", "cloth_effect", "ridge_fit", "r2_score", "report"]


def encode_all(model: Any, windows: Any, batch: int = 64) -> Any:
    """z (W, Z) of every window (a torch tensor)."""
    import torch

    from halffold.learn.train import to_tensors

    zs = []
    with torch.no_grad():
        for i in range(0, len(windows), batch):
            t = to_tensors(windows.sample(np.arange(i, min(len(windows), i + batch))), "cpu")
            zs.append(model.encode_batch(t))
    return torch.cat(zs)


def _errors(model: Any, windows: Any, z: Any, batch: int = 64) -> np.ndarray:
    """Each window's M-step MSE (m², shape (W,)) of ``windows`` predicted with the given z (W, Z)."""
    import torch

    from halffold.learn.model import Graph
    from halffold.learn.train import to_tensors

    errors = []
    with torch.no_grad():
        for i in range(0, len(windows), batch):
            idx = np.arange(i, min(len(windows), i + batch))
            t = to_tensors(windows.sample(idx), "cpu")
            cur_c = Graph.from_batch(t)
            pred = model.unroll(t["points"], t["gripper"], t["action"], z[idx], cur_c)
            err = ((pred - t["target"]) ** 2).mean(dim=(2, 3))
            if "mask" in t:
                err = (err * t["mask"]).sum(1) / t["mask"].sum(1).clamp(min=1.0)
            else:
                err = err.mean(1)
            errors.append(err.numpy())
    return np.concatenate(errors).astype(np.float64)


def z_swap(model: Any, windows_by_cloth: list[Any], seed: int = 0) -> dict[str, Any]:
    """The identical-action z swap over ``windows_by_cloth`` (one :class:`~halffold.data.windows.Windows`
    per cloth, the same seeds and actions in each): mean MSE with the own z, the z of another cloth
    (same window) and the z of another window of the same cloth, and the ratios to the own.

    How sure: 95% bootstrap intervals that resample whole episodes (an episode's windows, on every
    cloth, share its moves) of the two ratios and of ``across_minus_within``, the difference of the
    two swaps' costs relative to the own error: above zero when z swapped across cloths costs more
    than z swapped within one."""
    from halffold.stats import cluster_bootstrap_interval

    if len(windows_by_cloth) < 2:
        raise ValueError("the z swap needs windows of at least two cloths")
    n = {len(w) for w in windows_by_cloth}
    if len(n) != 1:
        raise ValueError(f"the cloths' windows differ in number {sorted(n)}: collect them with one seed")
    if n == {0}:
        raise ValueError(f"no trajectory is long enough for windows of {windows_by_cloth[0].M} steps")
    for w in windows_by_cloth[1:]:
        if not np.allclose(w.data.action, windows_by_cloth[0].data.action, atol=1e-6):
            raise ValueError("the cloths' action histories differ: collect them with one seed and the random sampler")
    zs = [encode_all(model, w) for w in windows_by_cloth]
    perm = np.random.default_rng(seed).permutation(len(windows_by_cloth[0]))
    errors: dict[str, list[np.ndarray]] = {"own": [], "across": [], "within": []}
    for c, w in enumerate(windows_by_cloth):
        errors["own"].append(_errors(model, w, zs[c]))
        errors["across"].append(_errors(model, w, zs[(c + 1) % len(zs)]))
        errors["within"].append(_errors(model, w, zs[c][perm]))
    own, across, within = (np.concatenate(errors[key]) for key in ("own", "across", "within"))
    episodes = np.concatenate([w.index[:, 0] for w in windows_by_cloth])

    def interval(values: np.ndarray) -> list[float]:
        return list(cluster_bootstrap_interval(values, episodes, denominators=own))

    return {
        "own": float(own.mean()),
        "across": float(across.mean()),
        "within": float(within.mean()),
        "across_ratio": float(across.mean() / own.mean()),
        "within_ratio": float(within.mean() / own.mean()),
        "across_over_within": float((across - own).mean() / max((within - own).mean(), 1e-12)),
        "across_minus_within": float((across - within).mean() / own.mean()),
        "across_ratio_interval": interval(across),
        "within_ratio_interval": interval(within),
        "across_minus_within_interval": interval(across - within),
        "episodes": int(len(np.unique(episodes))),
    }


def linear_probe(
    model: Any, windows: Any, *, held_out: float = 0.3, ridge: float = 1e-3, seed: int = 0
) -> dict[str, float]:
    """R² of a ridge regression from z to (elastic, bending) on the held-out cloths (a fraction
    ``held_out`` of the distinct cloths of ``windows``, by trajectory), and on the fitted ones."""
    d = windows.data
    z = encode_all(model, windows).numpy().astype(np.float64)
    traj = windows.index[:, 0]
    y = np.stack([d.elastic[traj], d.bending[traj]], axis=1).astype(np.float64)
    cloths = np.unique(np.stack([d.elastic, d.bending], 1), axis=0)
    if len(cloths) < 4:
        raise ValueError(f"the probe needs windows of several cloths, got {len(cloths)}")
    rng = np.random.default_rng(seed)
    test_cloths = cloths[rng.permutation(len(cloths))[: max(1, int(round(held_out * len(cloths))))]]
    test = np.zeros(len(y), bool)
    for c in test_cloths:
        test |= np.all(np.isclose(y, c), axis=1)
    fit = ridge_fit(z[~test], y[~test], ridge)

    def r2(mask: np.ndarray) -> float:
        return float(np.mean(r2_score(fit(z[mask]), y[mask])))

    return {"r2_held_out": r2(test), "r2_fit": r2(~test), "cloths": float(len(cloths))}


def cloth_effect(model: Any, windows: Any, batch: int = 64) -> dict[str, float]:
    """How much of the cloth's effect on the motion the model predicts, on windows that differ by
    their cloth alone (``windows``' groups: ``collect --cloth-groups``, or files of one seed on
    several cloths joined). Each window's target and prediction minus its group's mean at each
    step is what sets that cloth apart: ``effect`` is its mean square (m², per point and step),
    ``error`` the mean square of the prediction's miss of it, ``explained`` = 1 - error / effect;
    ``carried`` is the same for carrying each cloth's offset at the window's start forward
    unchanged (the share a model gets without knowing how the cloths move). With a cloth reader,
    ``swapped`` is ``explained`` with each window given a sibling's cloth (g_ψ's part of z kept):
    the share that comes from the cloth the model is told, ``explained - swapped``."""
    import torch

    from halffold.learn.model import Graph
    from halffold.learn.train import _group_error, to_tensors

    groups = windows.groups()
    ids = np.unique(groups[groups >= 0])
    if len(ids) == 0:
        raise ValueError("cloth_effect needs windows that differ by the cloth alone: collect --cloth-groups")
    sums = dict(effect=0.0, error=0.0, carried=0.0, swapped=0.0, count=0.0)
    model.eval()
    with torch.no_grad():
        for lo in range(0, len(ids), max(1, batch // 4)):
            rows = np.flatnonzero(np.isin(groups, ids[lo : lo + max(1, batch // 4)]))
            t = to_tensors({**windows.sample(rows), "group": groups[rows]}, "cpu")
            pred, z = model.forward_batch_z(t)
            carried = t["points"].unsqueeze(1) + (t["gripper"][:, 1:] - t["gripper"][:, :1]).unsqueeze(2)
            preds = {"effect": torch.zeros_like(pred), "error": pred, "carried": carried}
            if model.reader is not None:  # the reader's two numbers end z
                sibling = torch.as_tensor(_next_in_group(groups[rows]))
                swapped = torch.cat([z[:, :-2], z[sibling, -2:]], dim=1)
                preds["swapped"] = model.unroll(t["points"], t["gripper"], t["action"], swapped, Graph.from_batch(t))
            for key, p in preds.items():
                err, count = _group_error(p, t)  # the same count for every prediction
                sums[key] += float(err.sum())
            sums["count"] += float(count.sum())
    n = max(sums["count"], 1.0)
    effect = sums["effect"] / n
    out = {"effect": effect, "error": sums["error"] / n}
    for key in ("error", "carried", "swapped"):
        if key != "swapped" or model.reader is not None:
            out["explained" if key == "error" else key] = 1.0 - sums[key] / n / max(effect, 1e-18)
    out["groups"] = float(len(ids))
    return out


def _next_in_group(groups: np.ndarray) -> np.ndarray:
    """For each row, another row of its group (the next one, cyclically)."""
    out = np.arange(len(groups))
    for g in np.unique(groups):
        rows = np.flatnonzero(groups == g)
        out[rows] = np.roll(rows, -1)
    return out


def ridge_fit(x: np.ndarray, y: np.ndarray, ridge: float) -> Callable[[np.ndarray], np.ndarray]:
    """A ridge regression (penalty ``ridge`` per sample) from standardised ``x`` (W, F) and an
    intercept to ``y`` (W, T), fitted on these rows: returns its prediction for new rows."""
    from halffold.learn.reader import ridge_solve

    mu, sd, w = ridge_solve(x, y, ridge)

    def predict(rows: np.ndarray) -> np.ndarray:
        return ((rows - mu) / sd) @ w[:-1] + w[-1]

    return predict


def r2_score(pred: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """R² of each column of ``pred`` against ``truth`` (W, T) -> (T,)."""
    resid = ((pred - truth) ** 2).sum(0)
    total = ((truth - truth.mean(0)) ** 2).sum(0)
    return 1.0 - resid / np.maximum(total, 1e-12)


#: The z swap's cloths (elastic, bending), none of them the training cloth.
SWAP_CLOTHS = [(25.0, 30.0), (35.0, 90.0), (60.0, 60.0), (85.0, 40.0), (95.0, 95.0)]


def report(
    model: Any,
    *,
    trajectories: int = 16,
    probe_trajectories: int = 60,
    seed: int = 3_000_000,
    horizon: int = 3,
    progress: bool = False,
) -> dict[str, Any]:
    """Both tests on freshly collected held-out data (seeds from ``seed``, disjoint from the
    training sets): :data:`SWAP_CLOTHS` with ``trajectories`` each for the swap, and
    ``probe_trajectories`` random cloths for the probe. The swap and the cloth's effect score
    ``horizon``-step windows (3, as the models train; the planner's horizon is where the cloths
    part most). ``progress``: a bar over its stages (collecting each cloth, then the three tests)."""
    import tempfile
    from pathlib import Path

    from tqdm import tqdm

    from halffold.data.collect import collect
    from halffold.data.schema import Trajectories
    from halffold.data.windows import Windows

    k = int(model.config["history"])
    labels = bool(model.config.get("labels", True))
    bar = tqdm(total=len(SWAP_CLOTHS) + 4, unit="stage", desc="probe", disable=not progress)

    def stage(name: str) -> None:
        bar.set_postfix_str(name, refresh=False)
        bar.update(1)

    with tempfile.TemporaryDirectory() as tmp, bar:
        per_cloth = []
        for elastic, bending in SWAP_CLOTHS:
            path = Path(tmp) / f"swap-{elastic}-{bending}.h5"
            collect(path, trajectories, seed=seed, cloth={"elastic": elastic, "bending": bending}, progress=False)
            w = Windows(Trajectories.load(path), horizon, k, labels=labels)
            w.precompute_graphs(model)
            per_cloth.append(w)
            stage(f"cloth ({elastic:g}, {bending:g}) collected")
        probe_path = Path(tmp) / "probe.h5"
        collect(probe_path, probe_trajectories, seed=seed + 100_000, randomize=True, progress=False)
        pw = Windows(Trajectories.load(probe_path), 3, k, labels=labels)
        pw.precompute_graphs(model)
        stage(f"{probe_trajectories} random cloths collected")
        # The swap's files hold one seed's moves on each cloth: joined, they are cloth groups.
        joined = Windows(Trajectories.concat([w.data for w in per_cloth]), horizon, k, labels=labels)
        joined.precompute_graphs(model)
        result = {"swap": z_swap(model, per_cloth)}
        stage("z swap")
        result["probe"] = linear_probe(model, pw)
        stage("linear probe")
        result["cloth_effect"] = cloth_effect(model, joined)
        stage("cloth effect")
        return result
