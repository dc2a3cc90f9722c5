"""The AdaFold dataset: trajectories of the constrained random sampler, in HDF5.

:func:`collect` runs the paper's sampler (T = 12 random moves of norm v with cosine >= 0 to the
pick -> place direction, redrawn while they would leave the workspace, then straight steps to
the place until the episode ends) on the native vector env and writes every frame: the tracked
particle positions, their labels, the gripper, the actions, the per-step IoU and the cloth's
parameters (optionally the labelled camera clouds). Trajectory i is reset with seed
``seed + i`` and draws its random moves from ``numpy.random.default_rng([seed, i])``, so a file
depends on the seed and the options only (not on the number of envs), and the same seed writes
the same bytes. The schema is documented in ``docs/DATA.md``.

:class:`Trajectories` reads a file back; :class:`Windows` cuts it into the (history, M future
steps) samples of training.
"""

from __future__ import annotations

import functools
import json
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["FORMAT", "VERSION", "collect", "Trajectories", "Windows", "random_action", "straight_action"]

#: ``format`` attribute of the file.
FORMAT = "halffold-adafold-dataset"
#: Schema version (``version`` attribute).
VERSION = 1


def random_action(
    rng: np.random.Generator,
    gripper: np.ndarray,
    direction: np.ndarray,
    v: float,
    lo: np.ndarray,
    hi: np.ndarray,
    max_tries: int = 1000,
) -> np.ndarray:
    """One constrained random move in metres: uniform on the half-sphere facing ``direction``,
    norm ``v``, redrawn while ``gripper + a`` leaves [lo, hi] (after ``max_tries``: ``v *
    direction``)."""
    for _ in range(max_tries):
        d = rng.standard_normal(3)
        n = float(np.linalg.norm(d))
        if n == 0.0:
            continue
        d /= n
        if float(d @ direction) < 0.0:
            continue
        a = d * v
        q = gripper + a
        if np.all(q >= lo) and np.all(q <= hi):
            return a.astype(np.float32)
    return (direction * v).astype(np.float32)


def straight_action(gripper: np.ndarray, aim: np.ndarray, v: float) -> np.ndarray:
    """A straight step of at most v from ``gripper`` towards ``aim``, in metres."""
    d = np.asarray(aim, np.float64) - np.asarray(gripper, np.float64)
    n = float(np.linalg.norm(d))
    return (d if n <= v else d * (v / n)).astype(np.float32)


def _no_times_group(parent: Any, name: str) -> Any:
    """A group without modification times (so the file's bytes depend on its content only)."""
    import h5py

    gcpl = h5py.h5p.create(h5py.h5p.GROUP_CREATE)
    gcpl.set_obj_track_times(False)
    gid = h5py.h5g.create(parent.id, name.encode(), gcpl=gcpl)
    return h5py.Group(gid)


def _write(group: Any, name: str, data: np.ndarray, compress: bool = True) -> None:
    kwargs: dict[str, Any] = {"track_times": False}
    if compress and data.ndim >= 2 and data.size > 4096:
        chunk = (min(len(data), max(1, 65536 // max(1, int(np.prod(data.shape[1:]))))),) + data.shape[1:]
        kwargs.update(compression="gzip", compression_opts=4, shuffle=True, chunks=chunk)
    group.create_dataset(name, data=data, **kwargs)


def collect(
    path: str | Path,
    trajectories: int = 1000,
    *,
    steps: int = 12,
    seed: int = 0,
    num_envs: int = 8,
    cloth: Mapping[str, Any] | None = None,
    randomize: bool = False,
    config: Mapping[str, Any] | None = None,
    preset: str = "default",
    camera: bool = False,
    perception: Mapping[str, Any] | None = None,
    progress: bool = True,
    ray: str | None = None,
    chunk: int = 50,
) -> dict[str, Any]:
    """Collects ``trajectories`` episodes of the constrained random sampler (``steps`` random
    moves, then straight to the place) into the HDF5 file ``path``. ``cloth``, ``randomize``,
    ``config`` and ``preset`` are the env's arguments (e.g. ``randomize=True`` for the paper's
    random cloths, ``config={"jitter": {...}}`` or ``{"randomize": {"rotation": 45}}`` for poses,
    ``cloth={"width": 0.3}`` for another size); ``camera=True`` also stores the labelled camera
    clouds (a second, camera-mode batch stepped in lockstep). ``ray`` spreads the trajectories over
    Ray tasks of ``chunk`` trajectories each (:mod:`halffold.bench.distributed`; ``""``: a local Ray
    instance, else the cluster at that address), gathered in order: the same file as without Ray.
    Returns a summary dict."""
    import h5py

    if trajectories < 1:
        raise ValueError(f"trajectories must be >= 1, got {trajectories}")
    if chunk < 1:
        raise ValueError(f"chunk must be >= 1, got {chunk}")
    kwargs: dict[str, Any] = dict(
        cloth=dict(cloth or {}), randomize=randomize, config=dict(config or {}), preset=preset
    )
    sample = functools.partial(
        _sample, steps=steps, seed=seed, num_envs=num_envs, kwargs=kwargs, camera=camera, perception=perception
    )
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=trajectories, unit="traj", desc="collect")
    t0 = time.perf_counter()
    order: list[dict[str, Any]]
    if ray is None:
        env_config, v, order = sample((0, trajectories), bar=bar)
    else:
        from halffold.bench import distributed

        spans = [(first, min(chunk, trajectories - first)) for first in range(0, trajectories, chunk)]
        order = []
        with distributed.session(ray or None):
            for result in distributed.imap(sample, spans):
                env_config, v, part = result  # the same config and norm in every chunk
                order += part
                if bar is not None:
                    bar.update(len(part))
    if bar is not None:
        bar.close()
    elapsed = time.perf_counter() - t0

    lengths = np.array([len(b["actions"]) for b in order], np.int64)
    starts = np.concatenate([[0], np.cumsum(lengths + 1)[:-1]]).astype(np.int64)
    points = np.concatenate([np.stack(b["points"]) for b in order]).astype(np.float32)
    gripper = np.concatenate([np.stack(b["gripper"]) for b in order]).astype(np.float32)
    action = np.concatenate(
        [np.concatenate([np.stack(b["actions"]), np.zeros((1, 3), np.float32)]) for b in order]
    ).astype(np.float32)
    iou = np.concatenate([np.asarray(b["iou"], np.float32) for b in order])
    step = np.concatenate([np.arange(n + 1, dtype=np.int16) for n in lengths])
    cloths = [json.loads(b["cloth"]) for b in order]

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    import halffold

    with h5py.File(path, "w", track_order=False) as f:
        f.attrs["format"] = FORMAT
        f.attrs["version"] = VERSION
        f.attrs["halffold_version"] = str(halffold.__version__)
        f.attrs["env_config"] = json.dumps(env_config, sort_keys=True)
        f.attrs["collect"] = json.dumps(
            {
                "trajectories": trajectories,
                "steps": steps,
                "seed": seed,
                "cloth": dict(cloth or {}),
                "randomize": randomize,
                "config": dict(config or {}),
                "preset": preset,
                "camera": camera,
                "perception": dict(perception or {}),
            },
            sort_keys=True,
        )
        f.attrs["action_norm"] = v
        fr = _no_times_group(f, "frames")
        _write(fr, "points", points)
        _write(fr, "gripper", gripper)
        _write(fr, "action", action)
        _write(fr, "iou", iou)
        _write(fr, "step", step)
        tr = _no_times_group(f, "traj")
        _write(tr, "start", starts)
        _write(tr, "length", lengths)
        _write(tr, "labels", np.stack([b["labels"] for b in order]).astype(np.int8))
        _write(tr, "place", np.stack([b["place"] for b in order]).astype(np.float32))
        _write(tr, "seed", np.array([b["reset_seed"] for b in order], np.int64))
        _write(tr, "final_iou", np.array([b["final_iou"] for b in order], np.float32))
        for key in ("elastic", "bending", "mass", "damping", "friction", "table_friction"):
            if key in cloths[0]:
                _write(tr, key, np.array([c[key] for c in cloths], np.float32))
        tr.create_dataset(
            "cloth_json",
            data=np.array([json.dumps(c, sort_keys=True) for c in cloths], dtype=object),
            dtype=h5py.string_dtype(),
            track_times=False,
        )
        if camera:
            cg = _no_times_group(f, "camera")
            cam = [c for b in order for c in b["cam"]]
            _write(cg, "points", np.stack([c["points"] for c in cam]).astype(np.float32))
            _write(cg, "labels", np.stack([c["labels"] for c in cam]).astype(np.int8))
            _write(cg, "valid", np.stack([c["valid"] for c in cam]).astype(np.int8))
    return {
        "path": str(path),
        "trajectories": trajectories,
        "frames": int(len(points)),
        "transitions": int(lengths.sum()),
        "seconds": elapsed,
        "mean_final_iou": float(np.nanmean([b["final_iou"] for b in order])),
    }


@dataclass
class Trajectories:
    """A dataset file in memory: ``points`` (F, P, 3), ``gripper`` (F, 3), ``action`` (F, 3)
    (the move out of each frame, metres; zero on a trajectory's last frame), ``iou`` (F,),
    ``start``/``length`` (N,) (trajectory i's frames are ``start[i] .. start[i] + length[i]``),
    ``labels`` (N, P), ``elastic``/``bending`` (N,), ``seed`` (N,), ``attrs``."""

    points: np.ndarray
    gripper: np.ndarray
    action: np.ndarray
    iou: np.ndarray
    start: np.ndarray
    length: np.ndarray
    labels: np.ndarray
    elastic: np.ndarray
    bending: np.ndarray
    seed: np.ndarray
    final_iou: np.ndarray
    attrs: dict[str, Any]

    @classmethod
    def load(cls, path: str | Path) -> Trajectories:
        import h5py

        with h5py.File(path, "r") as f:
            if f.attrs.get("format") != FORMAT:
                raise ValueError(f"{path}: not a HalfFold AdaFold dataset (format {f.attrs.get('format')!r})")
            if int(f.attrs["version"]) > VERSION:
                raise ValueError(f"{path}: schema version {int(f.attrs['version'])} is newer than {VERSION}")
            fr, tr = f["frames"], f["traj"]
            return cls(
                points=fr["points"][()],
                gripper=fr["gripper"][()],
                action=fr["action"][()],
                iou=fr["iou"][()],
                start=tr["start"][()],
                length=tr["length"][()],
                labels=tr["labels"][()],
                elastic=tr["elastic"][()],
                bending=tr["bending"][()],
                seed=tr["seed"][()],
                final_iou=tr["final_iou"][()],
                attrs={k: f.attrs[k] for k in f.attrs},
            )

    def __len__(self) -> int:
        return len(self.start)

    def subset(self, index: Sequence[int] | np.ndarray) -> Trajectories:
        """The trajectories ``index`` (frames copied)."""
        index = np.asarray(index, np.int64)
        frames = np.concatenate([np.arange(self.start[i], self.start[i] + self.length[i] + 1) for i in index])
        lengths = self.length[index]
        starts = np.concatenate([[0], np.cumsum(lengths + 1)[:-1]]).astype(np.int64)
        return Trajectories(
            points=self.points[frames],
            gripper=self.gripper[frames],
            action=self.action[frames],
            iou=self.iou[frames],
            start=starts,
            length=lengths,
            labels=self.labels[index],
            elastic=self.elastic[index],
            bending=self.bending[index],
            seed=self.seed[index],
            final_iou=self.final_iou[index],
            attrs=self.attrs,
        )


class Windows:
    """Training samples cut from :class:`Trajectories`: for each trajectory i and step t with
    ``t + M <= length[i]``, the K + 1 frames of history ``t - K .. t`` (the episode start padded
    with copies of frame 0 and zero actions; frame t's action zeroed) and the M frames ahead
    with their actions. ``labels=True`` keeps the upper half only (the labels select points);
    ``False`` keeps the whole cloud (AdaFold-NL).

    ``sample(idx)`` returns numpy arrays: ``hist_points`` (B, K+1, P', 3), ``hist_gripper``
    (B, K+1, 3), ``hist_action`` (B, K+1, 3), ``points`` (B, P', 3) (frame t), ``gripper`` (B,
    M+1, 3), ``action`` (B, M, 3), ``target`` (B, M, P', 3), ``traj`` (B,)."""

    def __init__(self, data: Trajectories, horizon: int = 3, history: int = 3, labels: bool = True) -> None:
        self.data, self.M, self.K, self.labels = data, int(horizon), int(history), bool(labels)
        rows = []
        for i, (s, n) in enumerate(zip(data.start, data.length)):
            for t in range(0, int(n) - self.M + 1):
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

        self.centres: tuple[np.ndarray, np.ndarray] | None = None

    def precompute_centres(self, model: Any) -> None:
        """Stores each frame's farthest-point indices for ``model`` (an ``AdaFoldModel``), so
        that ``sample`` returns them (``hist_c1``, ``hist_c2``, ``c1``, ``c2``)."""
        import torch

        frames = self.data.points  # (F, P, 3); every trajectory has one selection per file geometry
        sel = self.select[0]
        if not (self.select == sel).all():
            return
        c1, c2 = model.frame_centres(torch.as_tensor(frames[:, sel]))
        self.centres = (c1.numpy(), c2.numpy())

    def __len__(self) -> int:
        return len(self.index)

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
        fut = start[:, None] + t[:, None] + np.arange(0, self.M + 1)[None]  # (B, M+1)
        extra = {}
        if self.centres is not None:
            c1, c2 = self.centres
            extra = {"hist_c1": c1[hist_f], "hist_c2": c2[hist_f], "c1": c1[fut[:, 0]], "c2": c2[fut[:, 0]]}
        return {
            **extra,
            "hist_points": hist_points.astype(np.float32),
            "hist_gripper": hist_gripper.astype(np.float32),
            "hist_action": hist_action.astype(np.float32),
            "points": d.points[fut[:, 0, None], sel].astype(np.float32),
            "gripper": d.gripper[fut].astype(np.float32),
            "action": d.action[fut[:, :-1]].astype(np.float32),
            "target": d.points[fut[:, 1:, None], sel[:, None, :]].astype(np.float32),
            "traj": traj,
        }


def _sample(
    span: tuple[int, int],
    *,
    steps: int,
    seed: int,
    num_envs: int,
    kwargs: dict[str, Any],
    camera: bool,
    perception: Mapping[str, Any] | None,
    bar: Any = None,
) -> tuple[dict[str, Any], float, list[dict[str, Any]]]:
    """Trajectories ``first .. first + count`` (``span``) of :func:`collect`, in order, on a batch of
    ``num_envs`` envs: the env's config, the action norm and one buffer per trajectory. Trajectory
    k depends on ``seed`` and k only, so chunks of any size give the same trajectories."""
    from halffold.vector import HalfFoldVectorEnv

    first, count = span
    end = first + count
    n_envs = max(1, min(int(num_envs), int(count)))
    envs = HalfFoldVectorEnv(n_envs, **kwargs)
    cams = HalfFoldVectorEnv(n_envs, obs_mode="camera", perception=perception, **kwargs) if camera else None
    task = envs._config["task"]
    v = float(envs.action_norm)
    lo = np.array([w[0] for w in task["workspace"]], np.float64)
    hi = np.array([w[1] for w in task["workspace"]], np.float64)
    max_steps = envs.max_steps

    # Per-trajectory buffers, filled as episodes end.
    done_traj: dict[int, dict[str, Any]] = {}
    slot_traj = [-1] * n_envs
    slot_buf: list[dict[str, Any]] = [{} for _ in range(n_envs)]
    next_traj = first

    def start(mask: list[bool]) -> None:
        nonlocal next_traj
        seeds: list[int | None] = [None] * n_envs
        for i in range(n_envs):
            if mask[i]:
                seeds[i] = seed + next_traj
                slot_traj[i] = next_traj
                next_traj += 1
        m = np.array(mask)
        obs, info = envs.reset(seed=seeds, options={"reset_mask": m})
        cobs = cams.reset(seed=seeds, options={"reset_mask": m})[0] if cams is not None else None
        for i in range(n_envs):
            if not mask[i]:
                continue
            k = slot_traj[i]
            gripper = np.asarray(obs["gripper"][i], np.float64)
            place = np.asarray(obs["place"][i], np.float64)
            d = place - gripper
            d[2] = 0.0
            nd = float(np.linalg.norm(d))
            buf = {
                "rng": np.random.default_rng([seed, k]),
                "direction": d / nd if nd > 0 else np.array([0.0, -1.0, 0.0]),
                "aim": np.array([place[0], place[1], max(place[2], lo[2])]),
                "points": [obs["points"][i].copy()],
                "gripper": [obs["gripper"][i].copy()],
                "iou": [float(info["iou"][i])],
                "actions": [],
                "labels": obs["labels"][i].copy(),
                "place": obs["place"][i].copy(),
                "cloth": json.dumps(_env_cloth(info, i)),
                "reset_seed": seed + k,
                "final_iou": float("nan"),
            }
            if cobs is not None:
                buf["cam"] = [{key: cobs[key][i].copy() for key in ("points", "labels", "valid")}]
            slot_buf[i] = buf

    start([True] * n_envs)
    while any(t >= 0 for t in slot_traj):
        actions = np.zeros((n_envs, 3), np.float32)
        for i in range(n_envs):
            if slot_traj[i] < 0:
                continue
            b = slot_buf[i]
            g = np.asarray(b["gripper"][-1], np.float64)
            if len(b["actions"]) < steps:
                a = random_action(b["rng"], g, b["direction"], v, lo, hi)
            else:
                a = straight_action(g, b["aim"], v)
            b["actions"].append(a)
            actions[i] = a / v
        # Idle slots repeat a zero action on an episode nobody records (they end after the last trajectory).
        obs, _r, terminated, _tr, info = envs.step(actions)
        cobs = cams.step(actions)[0] if cams is not None else None
        ended = [False] * n_envs
        for i in range(n_envs):
            if slot_traj[i] < 0:
                continue
            b = slot_buf[i]
            b["points"].append(obs["points"][i].copy())
            b["gripper"].append(obs["gripper"][i].copy())
            b["iou"].append(float(info["final_iou"][i]) if terminated[i] else float(info["iou"][i]))
            if cobs is not None:
                b["cam"].append({key: cobs[key][i].copy() for key in ("points", "labels", "valid")})
            if terminated[i] or len(b["actions"]) >= max_steps:
                b["final_iou"] = float(info["final_iou"][i]) if terminated[i] else float("nan")
                done_traj[slot_traj[i]] = b
                if bar is not None:
                    bar.update(1)
                ended[i] = True
        restart = [False] * n_envs
        for i in range(n_envs):
            if ended[i]:
                if next_traj < end:
                    restart[i] = True
                else:
                    slot_traj[i] = -1
        if any(restart):
            start(restart)
        elif any(ended):
            # Clear NEXT_STEP autoreset of finished slots so they do not step into new episodes unseen.
            pass
    env_config = envs._config
    envs.close()
    if cams is not None:
        cams.close()
    order = [done_traj[k] for k in range(first, end)]
    for b in order:  # the sampler's state, not data
        del b["rng"], b["direction"], b["aim"]
    return env_config, v, order


def _env_cloth(info: dict[str, Any], i: int) -> dict[str, Any]:
    """Env i's cloth parameters from a vector env's reset info (a dict of arrays)."""
    cloth = info["cloth"]
    return {
        k: (v[i].item() if isinstance(v[i], np.generic) else v[i]) for k, v in cloth.items() if not k.startswith("_")
    }
