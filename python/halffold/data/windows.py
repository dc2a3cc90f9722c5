"""The training samples of AdaFold's model, cut from :class:`~halffold.data.schema.Trajectories`."""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from halffold.data.schema import Trajectories

__all__ = ["Windows", "cache_dir", "prune_cache"]


#: Bump when the graph construction changes (farthest points, balls, neighbours).
GRAPH_VERSION = 1
_GRAPH_SETTINGS = ("ratios", "radii", "k", "fp_k")


def cache_dir() -> Path:
    """Where the graphs of training frames are kept: ``$HALFFOLD_CACHE`` or ``~/.cache/halffold``,
    under ``graphs/`` (``halffold cache`` lists or clears it)."""
    return Path(os.environ.get("HALFFOLD_CACHE") or Path.home() / ".cache" / "halffold") / "graphs"


def prune_cache(*, older_than_days: float | None = None, max_mib: float | None = None) -> tuple[int, int]:
    """Removes cached graph files not used for ``older_than_days`` days, then the least recently used
    ones until the rest take at most ``max_mib`` MiB (a file's use is its modification time: a
    cache hit touches it). Returns (files removed, bytes freed)."""
    import time

    folder = cache_dir()
    stats = [(f, f.stat()) for f in folder.glob("*.npz")] if folder.is_dir() else []
    stats.sort(key=lambda e: e[1].st_mtime)  # least recently used first
    doomed: list[tuple[Path, int]] = []
    if older_than_days is not None:
        cutoff = time.time() - older_than_days * 86400.0
        doomed = [(f, st.st_size) for f, st in stats if st.st_mtime < cutoff]
    if max_mib is not None:
        kept = [(f, st.st_size) for f, st in stats[len(doomed) :]]  # the old ones lead the list
        total = sum(size for _, size in kept)
        for f, size in kept:
            if total <= max_mib * 2**20:
                break
            doomed.append((f, size))
            total -= size
    for f, _ in doomed:
        f.unlink(missing_ok=True)
    return len(doomed), sum(size for _, size in doomed)


def _graph_cache(cache: str | Path | None, frames: np.ndarray, config: dict[str, Any]) -> Path | None:
    if cache is None:
        return None
    folder = cache_dir() if cache == "default" else Path(cache) / "graphs"
    settings = json.dumps({k: config[k] for k in _GRAPH_SETTINGS}, sort_keys=True)
    h = hashlib.sha256(f"v{GRAPH_VERSION} {settings} {frames.shape}".encode())
    h.update(frames.tobytes())
    return folder / f"{h.hexdigest()[:32]}.npz"


def _frame_graphs(model: Any, frames: np.ndarray, cache: str | Path | None) -> dict[str, np.ndarray]:
    """The graph of each of ``frames`` (F, P, 3) for ``model``, from ``cache`` or built (and kept)."""
    import torch

    path = _graph_cache(cache, frames, model.config)
    if path is not None and path.exists():
        with np.load(path) as f:
            graphs = {name: f[name] for name in f.files}
        try:
            os.utime(path)  # used now: `halffold cache --older-than/--max-mib` removes the least recently used
        except OSError:  # a read-only cache still serves
            pass
        return graphs
    # A branch of `collect --branches` repeats its parent's first frames: each distinct frame once.
    first, inverse = _distinct_rows(frames)
    graph = model.frame_graphs(torch.as_tensor(frames[first]))
    graphs = {name: field.numpy()[inverse] for name, field in zip(graph._fields, graph)}
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(".tmp.npz")
        np.savez(tmp, **graphs)  # type: ignore[arg-type]  # numpy stubs: a key could be allow_pickle
        tmp.replace(path)  # whole or absent, even with two runs at once
    return graphs


def _distinct_rows(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The first index of each distinct row of ``x`` (compared byte for byte over all but the
    first axis), and each row's index into them."""
    rows = np.ascontiguousarray(x).reshape(len(x), -1)
    _, first, inverse = np.unique(rows.view(np.dtype((np.void, rows.strides[0]))).ravel(), True, True)
    return first, inverse.ravel()


def _move_history_ids(step: np.ndarray, action: np.ndarray) -> np.ndarray:
    """For each frame, an id of the moves its trajectory made before it (frames at the same step
    with the same moves so far share it; ids are compared only among frames of one step)."""
    ids = np.zeros(len(step), np.int64)
    for t in range(1, int(step.max(initial=0)) + 1):
        f = np.flatnonzero(step == t)
        before = np.concatenate(
            [ids[f - 1].view(np.uint8).reshape(-1, 8), action[f - 1].view(np.uint8).reshape(len(f), -1)], 1
        )
        ids[f] = _distinct_rows(before)[1]
    return ids


def appearance_ids(keys: np.ndarray) -> np.ndarray:
    """Each key's id among the distinct keys, numbered 0, 1, ... in order of first appearance."""
    _, first, inverse = np.unique(keys, return_index=True, return_inverse=True)
    return np.argsort(np.argsort(first))[inverse.ravel()]


class Windows:
    """Training samples cut from :class:`Trajectories`: for each trajectory i and step t with
    ``t + M <= length[i]``, the K + 1 frames of history ``t - K .. t`` (the episode start padded
    with copies of frame 0 and zero actions; frame t's action zeroed) and the M frames ahead
    with their actions. ``labels=True`` keeps the upper half only (the labels select points);
    ``False`` keeps the whole cloud (AdaFold-NL).

    ``to_end=True`` trains as the planner uses the model: every step t of a trajectory starts a
    window, and the M steps ahead run to the trajectory's end (place reaching included); steps
    past the end repeat the last frame with a zero action and are masked out (``mask``).

    ``sample(idx)`` returns numpy arrays: ``hist_points`` (B, K+1, P', 3), ``hist_gripper``
    (B, K+1, 3), ``hist_action`` (B, K+1, 3), ``points`` (B, P', 3) (frame t), ``gripper`` (B,
    M+1, 3), ``action`` (B, M, 3), ``target`` (B, M, P', 3), ``mask`` (B, M) (1 where the
    target is a real frame), ``cloth`` (B, 2) (the trajectory's elastic and bending stiffness),
    ``first_points`` (B, P', 3) and ``first_gripper`` (B, 3) (the episode's first frame, which a
    model's cloth reader reads; the augmentation leaves it as observed), ``traj`` (B,)."""

    def __init__(
        self, data: Trajectories, horizon: int = 3, history: int = 3, labels: bool = True, to_end: bool = False
    ) -> None:
        self.data, self.M, self.K, self.labels = data, int(horizon), int(history), bool(labels)
        self.to_end = bool(to_end)
        rows = []
        for i, (s, n, first) in enumerate(zip(data.start, data.length, data.first_window)):
            last = int(n) - 1 if self.to_end else int(n) - self.M
            for t in range(int(first), last + 1):  # a branch's first frames are its parent's
                rows.append((i, int(s), t))
        self.index = np.asarray(rows, np.int64).reshape(-1, 3)
        if labels:
            sel = [np.flatnonzero(data.labels[i] == 1) for i in range(len(data))]
            sizes = {len(s) for s in sel}
            if len(sizes) != 1:
                raise ValueError(f"upper halves of different sizes {sorted(sizes)}: one cloth geometry per file")
            self.select = np.stack(sel)
        else:
            self.select = np.tile(np.arange(data.points.shape[1]), (len(data), 1))

        self.graphs: dict[str, np.ndarray] | None = None

    def precompute_graphs(self, model: Any, cache: str | Path | None = "default") -> None:
        """Stores each frame's graph for ``model`` (an ``AdaFoldModel``: farthest points, balls,
        interpolation neighbours; ``AdaFoldModel.frame_graphs``), so that ``sample`` returns
        them (``hist_c1`` .. ``hist_up1`` for the history frames, ``c1`` .. ``up1`` for frame t).

        A graph depends on the frames and the model's graph settings only, not its weights: it
        is kept in ``cache`` (a folder; ``"default"``: ``$HALFFOLD_CACHE`` or
        ``~/.cache/halffold``, under ``graphs/``; None: not kept), named by a hash of both, one
        file per data file joined (``Trajectories.parts``), and read from there by the next run
        on the same data (or on a mix that adds a file: only the new file's graphs are built)."""
        sel = self.select[0]
        if not (self.select == sel).all():
            return  # one selection per file geometry; otherwise each batch computes its own
        frames = np.ascontiguousarray(self.data.points[:, sel])
        bounds = np.cumsum([0, *(self.data.parts or (len(frames),))])
        parts = [_frame_graphs(model, frames[lo:hi], cache) for lo, hi in zip(bounds[:-1], bounds[1:])]
        self.graphs = {name: np.concatenate([p[name] for p in parts]) for name in parts[0]}

    def groups(self) -> np.ndarray:
        """Each window's group (B,): the windows whose episodes share the reset seed and every move
        up to the window's start share an id >= 0; -1 for a window with no sibling. Two kinds of
        data have them: a trajectory of ``collect --branches`` and its branches at the step where
        they branch off (the same observation, only the actions ahead differ), and the
        trajectories of ``collect --cloth-groups`` (the same moves on other cloths: only the cloth
        differs). The ids are consecutive, in order of first appearance."""
        d = self.data
        out = np.full(len(self.index), -1, np.int64)
        if len(np.unique(d.seed)) == len(d.seed):
            return out  # each episode once: no siblings
        moves = _move_history_ids(d.step, d.action)
        i, s, t = self.index.T
        _, key, size = np.unique(
            np.stack([d.seed[i], t, moves[s + t]], 1), axis=0, return_inverse=True, return_counts=True
        )
        key = key.ravel()
        shared = size[key] > 1
        out[shared] = appearance_ids(key[shared])
        return out

    def __len__(self) -> int:
        return len(self.index)

    def first_frames(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Each trajectory's first frame: points (N, P', 3), gripper (N, 3), and its cloth (N, 2)."""
        d = self.data
        sel = self.select
        return (
            d.points[d.start[:, None], sel].astype(np.float64),
            d.gripper[d.start].astype(np.float64),
            np.stack([d.elastic, d.bending], axis=1).astype(np.float64),
        )

    @property
    def num_points(self) -> int:
        return int(self.select.shape[1])

    def sample(self, idx: Sequence[int] | np.ndarray) -> dict[str, np.ndarray]:
        rows = self.index[np.asarray(idx, np.int64)]
        traj, start, t = rows[:, 0], rows[:, 1], rows[:, 2]
        d = self.data
        sel = self.select[traj]  # (B, P')
        k = np.arange(-self.K, 1)
        hist_t = np.maximum(t[:, None] + k[None], 0)  # (B, K+1)
        hist_f = start[:, None] + hist_t
        hist_points = d.points[hist_f[:, :, None], sel[:, None, :]]
        hist_gripper = d.gripper[hist_f]
        hist_action = d.action[hist_f].copy()
        hist_action[(t[:, None] + k[None]) < 0] = 0.0  # padding frames carry no action
        hist_action[:, -1] = 0.0  # the current frame's action is not known yet
        ahead = t[:, None] + np.arange(0, self.M + 1)[None]  # (B, M+1) steps of the trajectory
        length = d.length[traj][:, None]
        fut = start[:, None] + np.minimum(ahead, length)  # past the end: the last frame (zero action)
        mask = (ahead[:, 1:] <= length).astype(np.float32)
        extra: dict[str, np.ndarray] = {}
        for name, field in (self.graphs or {}).items():
            extra["hist_" + name] = field[hist_f]
            extra[name] = field[fut[:, 0]]
        return {
            **extra,
            "hist_points": hist_points.astype(np.float32),
            "hist_gripper": hist_gripper.astype(np.float32),
            "hist_action": hist_action.astype(np.float32),
            "points": d.points[fut[:, 0, None], sel].astype(np.float32),
            "gripper": d.gripper[fut].astype(np.float32),
            "action": d.action[fut[:, :-1]].astype(np.float32),
            "target": d.points[fut[:, 1:, None], sel[:, None, :]].astype(np.float32),
            "mask": mask,
            "cloth": np.stack([d.elastic[traj], d.bending[traj]], axis=1).astype(np.float32),
            "first_points": d.points[start[:, None], sel].astype(np.float32),
            "first_gripper": d.gripper[start].astype(np.float32),
            "traj": traj,
        }
