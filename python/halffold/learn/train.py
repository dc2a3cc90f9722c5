"""``halffold train``: fits AdaFold's model (f_θ and g_ψ) to a dataset of ``halffold collect``.

The loss is the multi-step MSE of the paper: from frame t, z is encoded from frames t - K .. t
(K = 3), then M = 3 steps are predicted autoregressively (each from the previous prediction)
and the M steps' MSEs are summed, every step back-propagated. Each sample is augmented with
one rigid transform shared by its points, gripper and actions (history and targets alike): a
rotation about the vertical axis, an xy translation and a scale about the table plane; Gaussian
noise is added to the input clouds only. Validation uses trajectories of a separate seed range
(``--val-data``, or the trajectories of the file's highest reset seeds), and training stops
early when the validation loss has not improved for ``patience`` epochs. On a CPU, each batch
is split into ``threads`` shards run at once (:class:`ShardedStep`), and each frame's graph is
computed once (and kept on disk) instead of in every batch. The best weights are
kept: ``OUT/model.safetensors`` with ``OUT/model.json`` (config and training record), and
TensorBoard logs in ``OUT/tb``.
"""

from __future__ import annotations

import json
import math
import os
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from halffold.data.windows import Windows, appearance_ids

__all__ = [
    "TrainConfig",
    "Augment",
    "ShardedStep",
    "adam",
    "augment",
    "train",
    "split_by_seed",
    "to_tensors",
    "evaluate_loss",
    "evaluate_group_loss",
]


@dataclass
class Augment:
    """Augmentation ranges (one rigid transform per sample): rotation about z in ±``rotation``
    degrees around the cloth's centre, translation uniform in ±``translation`` m (x and y),
    scale in [1 - ``scale``, 1 + ``scale``] about the table plane, input noise of std ``noise``
    m."""

    rotation: float = 30.0
    translation: float = 0.03
    scale: float = 0.05
    noise: float = 0.0005


@dataclass
class TrainConfig:
    """Settings of :func:`train` (the CLI's flags)."""

    #: The dataset file, or several (joined: e.g. the paper's random data and on-policy data).
    data: str | list[str] = "data/adafold.h5"
    out: str = "runs/small"
    size: str = "small"
    #: The validation file(s), joined likewise (None: a split of ``data``).
    val_data: str | list[str] | None = None
    val_fraction: float = 0.1
    epochs: int = 400
    batch: int = 32
    lr: float = 1e-3
    horizon: int = 3
    history: int = 3
    patience: int = 10
    max_minutes: float | None = None
    samples_per_epoch: int | None = None
    labels: bool = True
    adaptation: bool = True
    seed: int = 0
    device: str = "cpu"
    threads: int | None = None
    progress: bool = True
    augment: Augment = field(default_factory=Augment)
    #: Model settings on top of the size's (e.g. narrower widths for a test).
    model: dict[str, Any] = field(default_factory=dict)
    #: Windows run to the trajectory's end (``horizon`` is then the longest rollout trained on).
    to_end: bool = False
    #: Start from this checkpoint's weights (and its model config) instead of a fresh model.
    init: str | None = None
    #: Continue the run in ``out`` from its last epoch (weights, optimiser, RNG, history).
    resume: bool = False
    #: Validate on at most this many windows (spread evenly over the set; None: all).
    val_samples: int | None = None
    #: Every this many epochs, the ranking benchmark's cheap form on recorded steps (0: never).
    rank_every: int = 0
    #: The recorded steps of the cheap ranking metric (``halffold rank --record FILE``).
    rank_steps: str | None = None
    #: Weight of the group loss (:func:`_group_error`: what sets apart windows that share an
    #: observation, as a trajectory of ``collect --branches`` and its branches do); 0: none.
    group_loss: float = 0.0
    #: With ``group_loss``, this many whole groups are added to each batch.
    group_batch: int = 2
    #: Weight of the cloth loss: the model's cloth head reads (elastic, bending) from z, and its
    #: MSE (on the normalised values) is added, so that z must carry the cloth; 0: none.
    cloth_loss: float = 0.0


def device_is_cpu(device: Any) -> bool:
    return str(device).split(":")[0] == "cpu"


def adam(params: Any, lr: float, device: Any) -> Any:
    """Adam as training runs it: the fused kernel (one pass over all parameters) where torch has
    one, 6x faster than its loop over the small model's 72 tensors on a CPU (2 ms against 11 a
    step); the same update up to rounding, and as deterministic."""
    import torch

    return torch.optim.Adam(params, lr=lr, fused=torch.device(device).type in ("cpu", "cuda") or None)


def split_by_seed(data: Any, fraction: float) -> tuple[np.ndarray, np.ndarray]:
    """Indices (train, validation) of a file's trajectories: the ``fraction`` with the highest
    reset seeds validate (a seed range of their own)."""
    order = np.argsort(data.seed, kind="stable")
    n_val = max(1, int(round(fraction * len(order)))) if fraction > 0 else 0
    if n_val >= len(order):
        raise ValueError("the validation split leaves no training trajectories")
    return np.sort(order[: len(order) - n_val]), np.sort(order[len(order) - n_val :])


def augment(batch: dict[str, np.ndarray], rng: np.random.Generator, aug: Augment) -> dict[str, np.ndarray]:
    """Applies one random rigid transform per sample to every position (history, current,
    grippers, targets) and rotates/scales the actions alike; noise on the input clouds. The
    windows of a group (``batch["group"]`` >= 0: the same observation, other actions ahead)
    share their transform and their noise, so that they still differ by their actions only."""
    n = b = batch["points"].shape[0]  # windows, draws
    each = np.arange(n)
    if "group" in batch:  # one draw per group, one per lone window, in order of first appearance
        each = appearance_ids(np.where(batch["group"] >= 0, batch["group"], -1 - each))
        b = int(each.max()) + 1
    th = np.deg2rad(rng.uniform(-aug.rotation, aug.rotation, b))
    c, s = np.cos(th), np.sin(th)
    rot = np.zeros((b, 3, 3), np.float32)
    rot[:, 0, 0], rot[:, 0, 1], rot[:, 1, 0], rot[:, 1, 1], rot[:, 2, 2] = c, -s, s, c, 1.0
    scale = np.asarray(rng.uniform(1 - aug.scale, 1 + aug.scale, b), np.float32)
    shift = np.zeros((b, 3), np.float32)
    shift[:, :2] = rng.uniform(-aug.translation, aug.translation, (b, 2))
    lin = (rot * scale[:, None, None]).astype(np.float32)[each]  # (B, 3, 3)
    shift = shift[each]

    lin_t = np.ascontiguousarray(lin.transpose(0, 2, 1))  # row vectors: x @ lin^T

    def vec(x: np.ndarray) -> np.ndarray:  # (B, ..., 3); a batched matmul, ~10x einsum's speed here
        return np.matmul(x.reshape(n, -1, 3).astype(np.float32, copy=False), lin_t).reshape(x.shape)

    def pos(x: np.ndarray) -> np.ndarray:  # about the origin (the cloth's centre), z up
        out = vec(x)
        out.reshape(n, -1, 3)[...] += shift[:, None]
        return out

    out = dict(batch)
    for key in ("hist_points", "hist_gripper", "points", "gripper", "target"):
        out[key] = pos(batch[key])
    for key in ("hist_action", "action"):
        out[key] = vec(batch[key])
    if aug.noise > 0:
        hist, cur = out["hist_points"].shape[1:], out["points"].shape[1:]
        out["hist_points"] += (aug.noise * rng.standard_normal((b, *hist), np.float32))[each]
        out["points"] += (aug.noise * rng.standard_normal((b, *cur), np.float32))[each]
        out["hist_points"][:, -1] = out["points"]  # frame t is the same observation in both
    return out


def to_tensors(batch: dict[str, np.ndarray], device: Any) -> dict[str, Any]:
    import torch

    return {k: torch.as_tensor(v, device=device) for k, v in batch.items() if k != "traj"}


def _fit_cloth_reader(model: Any, wtrain: Windows, wval: Windows, cfg: TrainConfig) -> dict[str, Any]:
    """Gives ``model`` a cloth reader (f_θ's two new z inputs at zero weights) fitted on the
    training trajectories' first frames; returns the fit's record, with the R² of (elastic,
    bending) on the validation trajectories' first frames (None where they hold one cloth)."""
    if wtrain.num_points != int(model.config.get("num_points") or wtrain.num_points):
        raise ValueError(f"the model reads {model.config['num_points']} points, the data has {wtrain.num_points}")
    reader = model.reader if model.reader is not None else model.add_cloth_reader(wtrain.num_points)
    fitted = reader.fit(*wtrain.first_frames(), seed=cfg.seed)
    val = reader.score(*wval.first_frames())
    fitted.update(val_r2_elastic=val[0], val_r2_bending=val[1], trajectories=len(wtrain.data))
    print(
        f"cloth reader: R² (elastic, bending) {fitted['r2_elastic']:.3f} / {fitted['r2_bending']:.3f} on held-out "
        f"training cloths, {val} on the validation trajectories",
        flush=True,
    )
    return fitted


#: The cloth's stiffnesses as the cloth loss sees them: (value - 60) / 40, [-1, 1] over the
#: randomisation range [20, 100] of ``collect --randomize``.
CLOTH_CENTRE, CLOTH_SCALE = 60.0, 40.0


@dataclass
class Terms:
    """The loss's terms beyond the M-step MSE, with their counts over the whole batch (a shard's
    terms then add up to the batch's): ``group`` weighs :func:`_group_error` (``group_steps``
    (M,): its counts), ``cloth`` the MSE of the model's cloth head on z (``windows``: the batch's
    size)."""

    group: float = 0.0
    group_steps: Any = None
    cloth: float = 0.0
    windows: int | None = None


def _loss(model: Any, t: dict[str, Any], steps: Any = None, terms: Terms | None = None) -> tuple[Any, Any]:
    """The summed M-step MSE of a batch and each step's. ``steps`` (M,): how many windows
    reach each step in the whole batch when ``t`` is one shard of it (each step's mean is then
    over the whole batch, and the shards' losses add up to the batch's). ``terms`` adds the
    group and cloth losses (:class:`Terms`)."""
    terms = terms or Terms()
    if "mask" in t:  # roll out only as far as the batch's longest window
        m = max(1, int(t["mask"].sum(1).max()))
        t = {**t, "gripper": t["gripper"][:, : m + 1], "action": t["action"][:, :m], "target": t["target"][:, :m]}
        t["mask"] = t["mask"][:, :m]
    pred, z = model.forward_batch_z(t)
    err = ((pred - t["target"]) ** 2).mean(dim=(2, 3))  # (B, M)
    if "mask" in t:  # windows run to the trajectory's end: steps past it do not count
        mask = t["mask"]
        count = mask.sum(0) if steps is None else steps[: mask.shape[1]]
        per_step = (err * mask).sum(0) / count.clamp(min=1.0)
    else:
        per_step = err.sum(0) / (err.shape[0] if steps is None else steps[: err.shape[1]])
    loss = per_step.sum()
    if terms.group > 0 and "group" in t:
        g_err, g_count = _group_error(pred, t)
        count = g_count if terms.group_steps is None else terms.group_steps[: g_err.shape[0]]
        loss = loss + terms.group * (g_err / count.clamp(min=1.0)).sum()
    if terms.cloth > 0:
        if z is None or model.cloth_head is None or "cloth" not in t:
            raise ValueError("the cloth loss needs a model with adaptation and a cloth head, and windows' cloths")
        truth = (t["cloth"] - CLOTH_CENTRE) / CLOTH_SCALE
        n = len(truth) if terms.windows is None else terms.windows
        loss = loss + terms.cloth * ((model.cloth_head(z) - truth) ** 2).mean(1).sum() / n
    return loss, per_step


def _group_error(pred: Any, t: dict[str, Any]) -> tuple[Any, Any]:
    """The error of what sets a group's windows apart (they share an observation and differ by
    their actions, as the candidates of one planning step do): each prediction and target minus
    its group's mean at that step, their squared difference averaged over the points. Returns
    the sum at each step (M,) over the windows whose group has two or more windows at that
    step, and their number. An error common to a group (a bias the planner's ranking does not
    see) costs nothing here."""
    mask = t["mask"] if "mask" in t else pred.new_ones(pred.shape[:2])
    sel, inv, count, valid = _grouped(t["group"], mask)
    if not bool(sel.any()):
        zero = pred.new_zeros(pred.shape[1])
        return zero, zero
    p, y, wide = pred[sel], t["target"][sel], mask[sel][:, :, None, None]

    def centred(x: Any) -> Any:
        mean = x.new_zeros(count.shape[0], *x.shape[1:]).index_add_(0, inv, x * wide)
        return x - (mean / count.clamp(min=1.0)[:, :, None, None])[inv]

    err = ((centred(p) - centred(y)) ** 2).mean(dim=(2, 3)) * valid
    return err.sum(0), valid.sum(0)


def _grouped(group: Any, mask: Any) -> tuple[Any, Any, Any, Any]:
    """The windows of a group (``group`` >= 0, a tensor) among a batch's: which they are, their
    group's index, each group's number of windows at each step (G, M) (``mask`` (B, M)), and
    where a window counts (two or more of its group reach that step)."""
    import torch

    sel = group >= 0
    _, inv = torch.unique(group[sel], return_inverse=True)
    w = mask[sel]
    count = w.new_zeros(int(inv.max()) + 1 if len(inv) else 0, w.shape[1]).index_add_(0, inv, w)
    return sel, inv, count, w * (count[inv] >= 2).to(w.dtype)


class ShardedStep:
    """One optimiser step on a batch split into ``shards`` run concurrently, each with one
    torch thread: on a CPU, with this model's many small operations, two shards on two cores
    train about 1.7x faster than two intra-op threads on one batch (docs/BENCHMARKS.md). The
    shards' gradients add up to the whole batch's (summation order aside), and the same
    batches are drawn whatever the number of shards. A group's windows (``batch["group"]``)
    stay in one shard; ``group_weight`` and ``cloth_weight`` weigh the :class:`Terms`."""

    def __init__(self, model: Any, opt: Any, shards: int, group_weight: float = 0.0, cloth_weight: float = 0.0) -> None:
        from concurrent.futures import ThreadPoolExecutor

        self.model, self.opt, self.shards = model, opt, max(1, int(shards))
        self.group_weight, self.cloth_weight = float(group_weight), float(cloth_weight)
        self.pool = ThreadPoolExecutor(self.shards) if self.shards > 1 else None

    def _parts(self, batch: dict[str, np.ndarray]) -> list[dict[str, np.ndarray]]:
        n = len(batch["points"])
        if "group" not in batch:
            return [{k: v[r :: self.shards] for k, v in batch.items()} for r in range(min(self.shards, n))]
        group = batch["group"]
        lone, grouped = np.flatnonzero(group < 0), np.flatnonzero(group >= 0)
        shard = np.empty(n, np.int64)
        shard[lone] = np.arange(len(lone)) % self.shards
        shard[grouped] = appearance_ids(group[grouped]) % self.shards  # whole groups, in turn
        parts = [np.flatnonzero(shard == r) for r in range(self.shards)]
        return [{k: v[idx] for k, v in batch.items()} for idx in parts if len(idx)]

    def __call__(self, batch: dict[str, np.ndarray], device: Any) -> float:
        """Forward, backward and step on ``batch`` (numpy, as ``Windows.sample`` gives it);
        returns the batch's loss."""
        import torch

        n = len(batch["points"])
        steps = batch["mask"].sum(0) if "mask" in batch else np.full(batch["action"].shape[1], float(n))
        steps_t = torch.as_tensor(np.asarray(steps, np.float32), device=device)
        group_t = None
        if self.group_weight > 0 and "group" in batch:
            whole = to_tensors({k: batch[k] for k in ("group", "mask") if k in batch}, device)
            mask = whole.get("mask", torch.ones(n, batch["action"].shape[1], device=device))
            group_t = _grouped(whole["group"], mask)[3].sum(0)
        terms = Terms(group=self.group_weight, group_steps=group_t, cloth=self.cloth_weight, windows=n)
        parts = self._parts(batch)

        def run(part: dict[str, np.ndarray]) -> float:
            loss, _ = _loss(self.model, to_tensors(part, device), steps_t, terms)
            loss.backward()
            return float(loss.detach())

        self.opt.zero_grad(set_to_none=True)
        if self.pool is None:
            losses = [run(p) for p in parts]
        else:
            losses = list(self.pool.map(run, parts))
        self.opt.step()
        return float(sum(losses))

    def close(self) -> None:
        if self.pool is not None:
            self.pool.shutdown()


def evaluate_loss(
    model: Any, windows: Any, batch: int, device: Any, limit: int | None = None
) -> tuple[float, list[float]]:
    """Mean summed M-step MSE over ``windows`` (no augmentation; each batch's loss as training sees it,
    weighted by its size) and each step's MSE over the windows that reach that step."""
    import torch

    n = len(windows) if limit is None else min(limit, len(windows))
    idx = np.linspace(0, len(windows) - 1, n).round().astype(np.int64) if n < len(windows) else np.arange(n)
    total = 0.0
    steps, reach = np.zeros(windows.M), np.zeros(windows.M)
    model.eval()
    with torch.no_grad():
        for i in range(0, n, batch):
            sel = idx[i : i + batch]
            sample = windows.sample(sel)
            loss, per = _loss(model, to_tensors(sample, device))
            total += float(loss) * len(sel)
            # windows that end early do not reach the later steps (a batch of them rolls out fewer)
            here = sample["mask"].sum(0)
            steps[: len(per)] += per.cpu().numpy() * here[: len(per)]
            reach += here
    if n == 0:
        return math.nan, []
    return total / n, np.divide(steps, reach, out=np.zeros_like(steps), where=reach > 0).tolist()


def evaluate_group_loss(model: Any, windows: Any, groups: np.ndarray, device: Any, limit: int = 200) -> float | None:
    """The mean :func:`_group_error` (summed over the steps) of at most ``limit`` of the groups
    of ``windows`` (spread evenly; ``groups``: :meth:`Windows.groups`), or None without groups."""
    import torch

    ids = np.unique(groups[groups >= 0])
    if len(ids) == 0:
        return None
    ids = ids[np.linspace(0, len(ids) - 1, min(limit, len(ids))).round().astype(np.int64)]
    total: Any = 0.0
    count: Any = 0.0
    model.eval()
    with torch.no_grad():
        for chunk in np.array_split(ids, max(1, len(ids) // 8)):
            rows = np.flatnonzero(np.isin(groups, chunk))
            t = to_tensors({**windows.sample(rows), "group": groups[rows]}, device)
            err, n = _group_error(model.forward_batch(t), t)
            total, count = total + err, count + n
    return float((total / count.clamp(min=1.0)).sum())


def _group_members(groups: np.ndarray) -> list[np.ndarray]:
    order = np.argsort(groups, kind="stable")
    ids, starts = np.unique(groups[order], return_index=True)
    split = np.split(order, starts[1:])
    return [rows for gid, rows in zip(ids, split) if gid >= 0]


def train(cfg: TrainConfig) -> dict[str, Any]:
    """Trains a model as ``cfg`` says; returns the training record (also in ``model.json``)."""
    import torch

    from halffold.data.schema import Trajectories
    from halffold.data.windows import Windows
    from halffold.learn.model import AdaFoldModel, load, model_config, save

    if not (math.isfinite(cfg.group_loss) and cfg.group_loss >= 0):
        raise ValueError(f"group_loss must be a finite weight >= 0, got {cfg.group_loss}")
    if not (math.isfinite(cfg.cloth_loss) and cfg.cloth_loss >= 0):
        raise ValueError(f"cloth_loss must be a finite weight >= 0, got {cfg.cloth_loss}")
    if cfg.cloth_loss > 0 and not cfg.adaptation:
        raise ValueError("cloth_loss reads the cloth from z: it needs the adaptation module (no --no-adaptation)")
    if cfg.group_batch < 1:
        raise ValueError(f"group_batch must be >= 1, got {cfg.group_batch}")
    gain = cfg.model.get("cloth_gain")
    if gain is not None:
        if not (isinstance(gain, (int, float)) and math.isfinite(gain) and gain > 0):
            raise ValueError(f"cloth_gain must be a finite number > 0, got {gain}")
        if not cfg.model.get("cloth_reader"):
            raise ValueError("cloth_gain scales the cloth reader's numbers: it needs cloth_reader (--cloth-reader)")
    if cfg.model.get("cloth_film") and not cfg.model.get("cloth_reader"):
        raise ValueError("cloth_film reads the cloth reader's numbers: it needs cloth_reader (--cloth-reader)")
    threads = cfg.threads or min(2, os.cpu_count() or 1)
    # On a CPU the threads run shards of each batch (one torch thread each); on a GPU one batch.
    shards = threads if device_is_cpu(cfg.device) else 1
    torch.set_num_threads(threads)  # the training loop sets its own below
    torch.manual_seed(cfg.seed)
    rng = np.random.default_rng(cfg.seed)
    device = torch.device(cfg.device)

    files = [cfg.data] if isinstance(cfg.data, str) else list(cfg.data)
    data = Trajectories.concat([Trajectories.load(f) for f in files])
    if cfg.val_data:
        val_files = [cfg.val_data] if isinstance(cfg.val_data, str) else list(cfg.val_data)
        train_data, val_data = data, Trajectories.concat([Trajectories.load(f) for f in val_files])
        overlap = set(train_data.seed.tolist()) & set(val_data.seed.tolist())
        if overlap:
            raise ValueError(f"validation and training share reset seeds (e.g. {sorted(overlap)[:3]})")
    else:
        tr, va = split_by_seed(data, cfg.val_fraction)
        train_data, val_data = data.subset(tr), data.subset(va)
    wtrain = Windows(train_data, cfg.horizon, cfg.history, labels=cfg.labels, to_end=cfg.to_end)
    wval = Windows(val_data, cfg.horizon, cfg.history, labels=cfg.labels, to_end=cfg.to_end)
    out = Path(cfg.out)
    if cfg.init:
        model = load(cfg.init, device=device)
        if cfg.model.get("z_motion"):
            model.add_motion()  # a model without g_ψ says so
        if "cloth_gain" in cfg.model and model.reader is not None:
            model.set_cloth_gain(cfg.model["cloth_gain"])  # the same predictions, another learning rate
        model.config.update(cfg.model)
    else:
        mcfg = model_config(
            cfg.size,
            history=cfg.history,
            labels=cfg.labels,
            adaptation=cfg.adaptation,
            action_norm=float(data.attrs.get("action_norm", 0.03)),
            **cfg.model,
        )
        mcfg["num_points"] = wtrain.num_points
        model = AdaFoldModel(mcfg).to(device)
    if cfg.rank_every and (cfg.model.get("cloth_reader") or model.reader is not None):
        raise ValueError(
            "rank_every re-scores saved steps, which keep no first frame for the cloth reader: "
            "rank the run's checkpoints on their own folds (`halffold rank --model ...`) instead"
        )
    reader_record = _fit_cloth_reader(model, wtrain, wval, cfg) if cfg.model.get("cloth_reader") else None
    if cfg.model.get("cloth_film"):
        model.add_cloth_film()  # zero weights on an --init checkpoint; a model without a reader says so
    if cfg.cloth_loss > 0:
        if model.adaptation is None:
            raise ValueError(f"cloth_loss needs a model with adaptation; {cfg.init or 'this config'} has none")
        model.add_cloth_head()
    wtrain.precompute_graphs(model)  # ball queries once per frame, not per batch
    wval.precompute_graphs(model)
    opt = adam(model.parameters(), cfg.lr, device)
    train_step = ShardedStep(model, opt, shards, group_weight=cfg.group_loss, cloth_weight=cfg.cloth_loss)
    members: list[np.ndarray] = []
    if cfg.group_loss > 0:
        members = _group_members(wtrain.groups())
        if not members:
            raise ValueError(
                "group_loss needs windows that share an episode's start and moves: data of `halffold collect "
                "--branches` or `--cloth-groups`"
            )
    val_groups = wval.groups()  # with groups in the validation data, their group error is recorded
    out.mkdir(parents=True, exist_ok=True)
    rank_steps = _load_rank_steps(cfg) if cfg.rank_every else None
    writer = None
    try:
        from torch.utils.tensorboard import SummaryWriter

        writer = SummaryWriter(str(out / "tb"))
    except ImportError:  # tensorboard is optional
        pass

    record: dict[str, Any] = {
        "train": {
            **asdict(cfg),
            "threads": threads,
            "shards": shards,
            "train_trajectories": len(train_data),
            "val_trajectories": len(val_data),
            "train_windows": len(wtrain),
            "val_windows": len(wval),
            "train_seeds": [int(train_data.seed.min()), int(train_data.seed.max())],
            "val_seeds": [int(val_data.seed.min()), int(val_data.seed.max())],
            "parameters": int(sum(p.numel() for p in model.parameters())),
        },
        "history": [],
    }
    if reader_record is not None:
        record["cloth_reader"] = reader_record
    best, bad, first_epoch, elapsed = math.inf, 0, 0, 0.0
    step = 0
    if cfg.resume:
        state = resume_state(out, model, opt)
        record, rng = state["record"], state["rng"]
        best, bad, first_epoch, step, elapsed = (
            state["best"],
            state["bad"],
            state["epoch"] + 1,
            state["step"],
            state["elapsed"],
        )
        # A sitting may change settings (a lower lr, a longer budget): the record says what and from when.
        now = {**asdict(cfg), "threads": threads, "shards": shards}
        was = dict(record["train"])  # the settings as the last sitting left them
        for sitting in record.get("sittings", []):
            was.update({k: new for k, (_, new) in sitting["changed"].items()})
        derived = {"resume"}
        if "val_windows" not in was:  # records before val_windows held the count of windows in val_samples
            derived.add("val_samples")
        changed = {k: [was.get(k), v] for k, v in now.items() if k not in derived and was.get(k, v) != v}
        record.setdefault("sittings", []).append({"epoch": first_epoch, "changed": changed})
        print(f"resuming {out} at epoch {first_epoch} ({elapsed / 60:.1f} min trained)", flush=True)
    start = time.perf_counter() - elapsed
    per_epoch = len(wtrain) if cfg.samples_per_epoch is None else min(cfg.samples_per_epoch, len(wtrain))
    bar_cls = None
    if cfg.progress:
        from tqdm import tqdm

        bar_cls = tqdm
    stopped = "epochs"
    for epoch in range(first_epoch, cfg.epochs):
        model.train()
        torch.set_num_threads(1 if shards > 1 else threads)
        perm = rng.permutation(len(wtrain))[:per_epoch]
        t0, seen, run = time.perf_counter(), 0, 0.0
        bar = bar_cls(total=per_epoch, unit="sample", desc=f"epoch {epoch}", leave=False) if bar_cls else None
        for i in range(0, per_epoch, cfg.batch):
            sel = perm[i : i + cfg.batch]
            batch = wtrain.sample(sel)
            if members:  # whole groups beside the batch's lone windows
                picked = rng.choice(len(members), min(cfg.group_batch, len(members)), replace=False)
                rows = [members[g] for g in picked]
                more = wtrain.sample(np.concatenate(rows))
                batch = {k: np.concatenate([v, more[k]]) for k, v in batch.items()}
                ids = [np.full(len(sel), -1)] + [np.full(len(r), g) for g, r in zip(picked, rows)]
                batch["group"] = np.concatenate(ids)
            loss = train_step(augment(batch, rng, cfg.augment), device)
            seen += len(sel)
            run += loss * len(sel)
            step += 1
            if writer is not None and step % 10 == 0:
                writer.add_scalar("loss/train_step", loss, step)
            if bar is not None:
                bar.update(len(sel))
                bar.set_postfix(loss=f"{run / seen:.3g}")
        if bar is not None:
            bar.close()
        train_time = time.perf_counter() - t0
        torch.set_num_threads(threads)  # validation and ranking: one batch, every thread
        val, val_steps = evaluate_loss(model, wval, 64, device, limit=cfg.val_samples)
        entry: dict[str, Any] = {
            "epoch": epoch,
            "train_loss": run / max(1, seen),
            "val_loss": val,
            "val_steps": val_steps,
            "samples_per_s": seen / train_time,
            "minutes": (time.perf_counter() - start) / 60,
            "lr": opt.param_groups[0]["lr"],
        }
        if (val_groups >= 0).any():
            entry["val_group"] = evaluate_group_loss(model, wval, val_groups, device)
        if rank_steps is not None and (epoch + 1) % cfg.rank_every == 0:
            from halffold.learn import ranking

            model.eval()
            entry["ranking"] = ranking.summarize(ranking.score(model, rank_steps, device=cfg.device))
            warm = entry["ranking"]["t > 0"]
            print(f"  ranking t > 0: Spearman {warm['spearman']:.2f}, top-10% {warm['top10']:.0%}", flush=True)
            if writer is not None:
                writer.add_scalar("ranking/spearman_warm", warm["spearman"], epoch)
                writer.add_scalar("ranking/top10_warm", warm["top10"], epoch)
        record["history"].append(entry)
        if writer is not None:
            writer.add_scalar("loss/train", entry["train_loss"], epoch)
            writer.add_scalar("loss/val", val, epoch)
            writer.add_scalar("speed/samples_per_s", entry["samples_per_s"], epoch)
        # The best epoch by the training objective on the validation set: with a group loss, its term too.
        score = val if not members or entry.get("val_group") is None else val + cfg.group_loss * entry["val_group"]
        group_note = "" if entry.get("val_group") is None else f"  val group {entry['val_group']:.3e}"
        if writer is not None and entry.get("val_group") is not None:
            writer.add_scalar("loss/val_group", entry["val_group"], epoch)
        print(
            f"epoch {epoch:3d}  train {entry['train_loss']:.3e}  val {val:.3e}{group_note}  "
            f"({entry['samples_per_s']:.0f} samples/s, {entry['minutes']:.1f} min)",
            flush=True,
        )
        if score < best:
            best, bad = score, 0
            record["best"] = {"epoch": epoch, "val_loss": val, "val_steps": val_steps, "val_score": score}
            save(model, out / "model.safetensors", extra=record)
        else:
            bad += 1
        save_state(
            out,
            model,
            opt,
            rng,
            record,
            epoch=epoch,
            step=step,
            best=best,
            bad=bad,
            elapsed=time.perf_counter() - start,
        )
        if bad >= cfg.patience:
            stopped = "early stopping"
            break
        if cfg.max_minutes is not None and (time.perf_counter() - start) / 60 >= cfg.max_minutes:
            stopped = "time budget"
            break
    train_step.close()
    record["stopped"] = stopped
    record["minutes"] = (time.perf_counter() - start) / 60
    # Rewrite the JSON with the whole history (the weights stay those of the best epoch).
    cfg_path = out / "model.json"
    meta = json.loads(cfg_path.read_text())
    meta.update({k: v for k, v in record.items() if k != "model"})
    cfg_path.write_text(json.dumps(meta, indent=2, sort_keys=True) + "\n")
    if writer is not None:
        writer.close()
    return record


def _load_rank_steps(cfg: TrainConfig) -> Any:
    if not cfg.rank_steps:
        raise ValueError("rank_every needs rank_steps: a file of `halffold rank --record FILE`")
    from halffold.learn import ranking

    return ranking.load_steps(cfg.rank_steps)


# -- resumable runs ----------------------------------------------------------------------------
# The last epoch's state beside the best weights: OUT/last.safetensors (model), OUT/last-optim.safetensors
# (Adam's moments, by parameter index) and OUT/last-state.json (counters, RNG state, the record so far).


def save_state(
    out: Path, model: Any, opt: Any, rng: np.random.Generator, record: dict[str, Any], **counters: Any
) -> None:
    """Writes what :func:`resume_state` needs to continue after epoch ``counters["epoch"]``."""
    from halffold.learn.model import save
    from halffold.nn.checkpoint import write_record

    save(model, out / "last.safetensors")
    tensors = {
        f"{key}.{name}": t.detach().cpu().contiguous()
        for key, value in opt.state_dict()["state"].items()
        for name, t in value.items()
        if hasattr(t, "shape")
    }
    from safetensors.torch import save_file

    save_file(tensors, str(out / "last-optim.safetensors"))
    write_record(
        out / "last-state.json",
        {"counters": counters, "rng": rng.bit_generator.state, "record": record, "lr": opt.param_groups[0]["lr"]},
    )


def resume_state(out: Path, model: Any, opt: Any) -> dict[str, Any]:
    """Loads the last epoch's state of the run in ``out`` into ``model`` and ``opt``; returns the
    counters, the RNG and the record."""
    import torch
    from safetensors.torch import load_file

    from halffold.nn.checkpoint import CheckpointError, load_weights, read_record

    if not (out / "last-state.json").exists():
        raise CheckpointError(f"{out}: nothing to resume (no last-state.json: the run never finished an epoch)")
    meta = read_record(out / "last-state.json")
    load_weights(model, out / "last.safetensors")
    moments = load_file(str(out / "last-optim.safetensors"))
    state = opt.state_dict()
    for i in state["param_groups"][0]["params"]:
        entry = {name.split(".", 1)[1]: t for name, t in moments.items() if name.split(".", 1)[0] == str(i)}
        if entry:
            entry["step"] = entry.get("step", torch.tensor(float(meta["counters"]["step"])))
            state["state"][i] = entry
    opt.load_state_dict(state)
    rng = np.random.default_rng()
    rng.bit_generator.state = meta["rng"]
    return {"record": meta["record"], "rng": rng, **meta["counters"]}
