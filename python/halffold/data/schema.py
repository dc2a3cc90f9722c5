"""The one HDF5 schema of HalfFold's datasets (documented in ``docs/DATA.md``): the format and
version attributes, the writer's deterministic groups and datasets, and :class:`Trajectories`, the
reader every user of a dataset goes through (AdaFold's training, DDPG-Critic's replay buffer), which
checks the format and the version and names the file when it is not a dataset."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["FORMAT", "VERSION", "FRAME_FIELDS", "TRAJ_FIELDS", "DatasetError", "Trajectories", "group", "write"]

#: ``format`` attribute of the file.
FORMAT = "halffold-adafold-dataset"
#: Schema version (``version`` attribute).
VERSION = 1


def _read(traj: Any, name: str) -> np.ndarray:
    if name not in traj and name in _OPTIONAL:
        return np.full(len(traj["start"]), _OPTIONAL[name])
    return np.asarray(traj[name][()])


class DatasetError(ValueError):
    """A file that is missing, is not HDF5, or is not a HalfFold dataset of a known version."""


def group(parent: Any, name: str) -> Any:
    """A group without modification times (so the file's bytes depend on its content only)."""
    import h5py

    gcpl = h5py.h5p.create(h5py.h5p.GROUP_CREATE)
    gcpl.set_obj_track_times(False)
    gid = h5py.h5g.create(parent.id, name.encode(), gcpl=gcpl)
    return h5py.Group(gid)


def write(group: Any, name: str, data: np.ndarray, compress: bool = True) -> None:
    kwargs: dict[str, Any] = {"track_times": False}
    if compress and data.ndim >= 2 and data.size > 4096:
        chunk = (min(len(data), max(1, 65536 // max(1, int(np.prod(data.shape[1:]))))),) + data.shape[1:]
        kwargs.update(compression="gzip", compression_opts=4, shuffle=True, chunks=chunk)
    group.create_dataset(name, data=data, **kwargs)


#: The per-frame arrays (group ``frames``) and the per-trajectory ones (group ``traj``; ``start``
#: and ``length`` index the frames and are rebuilt when trajectories are picked or joined).
FRAME_FIELDS = ("points", "gripper", "action", "iou", "step")
TRAJ_FIELDS = ("labels", "place", "elastic", "bending", "seed", "final_iou", "first_window")
#: Per-trajectory fields that files written before them lack, with the value they mean there.
_OPTIONAL = {"first_window": np.int32(0)}


@dataclass
class Trajectories:
    """A dataset file in memory: ``points`` (F, P, 3), ``gripper`` (F, 3), ``action`` (F, 3)
    (the move out of each frame, metres; zero on a trajectory's last frame), ``iou`` (F,), ``step`` (F,),
    ``start``/``length`` (N,) (trajectory i's frames are ``start[i] .. start[i] + length[i]``),
    ``labels`` (N, P), ``place`` (N, 3), ``elastic``/``bending`` (N,), ``seed`` (N,),
    ``final_iou`` (N,), ``first_window`` (N,): the first step of the trajectory that starts a
    training window (0, except for a branch of ``collect --branches``, whose frames before the
    step it leaves its parent are the parent's, there as its history), ``attrs``; ``parts``:
    the number of frames of each file :meth:`concat` joined, in order (None: one file)."""

    points: np.ndarray
    gripper: np.ndarray
    action: np.ndarray
    iou: np.ndarray
    step: np.ndarray
    start: np.ndarray
    length: np.ndarray
    labels: np.ndarray
    place: np.ndarray
    elastic: np.ndarray
    bending: np.ndarray
    seed: np.ndarray
    final_iou: np.ndarray
    first_window: np.ndarray
    attrs: dict[str, Any]
    parts: tuple[int, ...] | None = None

    @classmethod
    def load(cls, path: str | Path) -> Trajectories:
        """Reads the dataset at ``path``; :class:`DatasetError` names the file when it is missing,
        not HDF5, not a HalfFold dataset, of a newer schema, or truncated."""
        import h5py

        path = Path(path)
        if not path.is_file():
            raise DatasetError(f"{path}: no such dataset file")
        try:
            f = h5py.File(path, "r")
        except OSError as err:
            raise DatasetError(f"{path}: not an HDF5 file ({err})") from err
        with f:
            if f.attrs.get("format") != FORMAT:
                raise DatasetError(f"{path}: not a HalfFold dataset (format {f.attrs.get('format')!r})")
            if int(f.attrs["version"]) > VERSION:
                raise DatasetError(f"{path}: schema version {int(f.attrs['version'])} is newer than {VERSION}")
            try:
                fr, tr = f["frames"], f["traj"]
                arrays: dict[str, Any] = {k: fr[k][()] for k in FRAME_FIELDS}
                arrays.update({k: _read(tr, k) for k in ("start", "length", *TRAJ_FIELDS)})
                return cls(**arrays, attrs={k: f.attrs[k] for k in f.attrs})
            except (KeyError, OSError) as err:
                raise DatasetError(f"{path}: a damaged dataset ({err})") from err

    @property
    def action_norm(self) -> float:
        """v, the norm of one action in metres (actions in [-1, 1] are the stored metres / v)."""
        return float(self.attrs["action_norm"])

    def __len__(self) -> int:
        return len(self.start)

    @classmethod
    def concat(cls, parts: Sequence[Trajectories]) -> Trajectories:
        """One dataset of several files' trajectories (one cloth geometry: the same points per
        frame), in order; the first file's attributes, with every file's ``collect`` attribute."""
        if not parts:
            raise DatasetError("no datasets to join")
        shapes = {p.points.shape[1:] for p in parts}
        if len(shapes) != 1:
            raise DatasetError(f"datasets of different cloth geometries (points per frame {sorted(shapes)})")
        offsets = np.cumsum([0] + [len(p.points) for p in parts[:-1]])
        cat = np.concatenate
        attrs = dict(parts[0].attrs)
        attrs["collect"] = "[" + ", ".join(str(p.attrs.get("collect", "{}")) for p in parts) + "]"
        return cls(
            **{k: cat([getattr(p, k) for p in parts]) for k in (*FRAME_FIELDS, "length", *TRAJ_FIELDS)},
            start=cat([p.start + o for p, o in zip(parts, offsets)]),
            attrs=attrs,
            parts=tuple(n for p in parts for n in (p.parts or (len(p.points),))),
        )

    def subset(self, index: Sequence[int] | np.ndarray) -> Trajectories:
        """The trajectories ``index`` (frames copied)."""
        index = np.asarray(index, np.int64)
        frames = np.concatenate([np.arange(self.start[i], self.start[i] + self.length[i] + 1) for i in index])
        lengths = self.length[index]
        starts = np.concatenate([[0], np.cumsum(lengths + 1)[:-1]]).astype(np.int64)
        return Trajectories(
            **{k: getattr(self, k)[frames] for k in FRAME_FIELDS},
            **{k: getattr(self, k)[index] for k in TRAJ_FIELDS},
            start=starts,
            length=lengths,
            attrs=self.attrs,
        )
