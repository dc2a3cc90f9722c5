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

__all__ = ["FORMAT", "VERSION", "DatasetError", "Trajectories", "group", "write"]

#: ``format`` attribute of the file.
FORMAT = "halffold-adafold-dataset"
#: Schema version (``version`` attribute).
VERSION = 1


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


@dataclass
class Trajectories:
    """A dataset file in memory: ``points`` (F, P, 3), ``gripper`` (F, 3), ``action`` (F, 3)
    (the move out of each frame, metres; zero on a trajectory's last frame), ``iou`` (F,), ``step`` (F,),
    ``start``/``length`` (N,) (trajectory i's frames are ``start[i] .. start[i] + length[i]``),
    ``labels`` (N, P), ``place`` (N, 3), ``elastic``/``bending`` (N,), ``seed`` (N,), ``attrs``."""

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
    attrs: dict[str, Any]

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
                return cls(
                    points=fr["points"][()],
                    gripper=fr["gripper"][()],
                    action=fr["action"][()],
                    iou=fr["iou"][()],
                    step=fr["step"][()],
                    start=tr["start"][()],
                    length=tr["length"][()],
                    labels=tr["labels"][()],
                    place=tr["place"][()],
                    elastic=tr["elastic"][()],
                    bending=tr["bending"][()],
                    seed=tr["seed"][()],
                    final_iou=tr["final_iou"][()],
                    attrs={k: f.attrs[k] for k in f.attrs},
                )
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
            points=cat([p.points for p in parts]),
            gripper=cat([p.gripper for p in parts]),
            action=cat([p.action for p in parts]),
            iou=cat([p.iou for p in parts]),
            step=cat([p.step for p in parts]),
            start=cat([p.start + o for p, o in zip(parts, offsets)]),
            length=cat([p.length for p in parts]),
            labels=cat([p.labels for p in parts]),
            place=cat([p.place for p in parts]),
            elastic=cat([p.elastic for p in parts]),
            bending=cat([p.bending for p in parts]),
            seed=cat([p.seed for p in parts]),
            final_iou=cat([p.final_iou for p in parts]),
            attrs=attrs,
        )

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
            step=self.step[frames],
            start=starts,
            length=lengths,
            labels=self.labels[index],
            place=self.place[index],
            elastic=self.elastic[index],
            bending=self.bending[index],
            seed=self.seed[index],
            final_iou=self.final_iou[index],
            attrs=self.attrs,
        )
