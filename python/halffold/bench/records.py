"""One JSON record per (track, agent, fold): where it lives, how it is written and read.

Layout: ``DIR/records/<track>/<agent label>/<fold id>.json``. A record is written to a temporary
file and renamed, so a killed run leaves no half record and a resumed run skips exactly the folds
that finished.

Schema history: 1, the first; 2 adds ``perception`` to the records of the camera tracks (the IoU
estimate's error, :func:`halffold.bench.perception.episode_errors`), and what a leaderboard row
needs without reading anything else, optional fields that readers do without: ``name`` (the
agent's display name), ``paper`` (the row of the paper's Table I it stands for, or null),
``checkpoint`` (the files a learned agent loaded, each with its sha256 and size, or null) and
``git_commit`` (of the source tree that ran it, null outside a git checkout); ``env_version``,
``halffold`` (the package version) and ``machine`` (the CPU) were there from 1. Also optional:
``note``, what a row's numbers mean (the leaderboard prints it under its table). Records of schema 1
are still read. The published ones in ``bench/results`` were written before ``name``, ``paper``,
``checkpoint`` and ``git_commit``, and carry them filled in after the run (their ``backfilled``
says which and from where; so do those of ``adafold,model=small-v3,covariance=0.111``, whose
``name`` was rewritten when variants began to be named by their every setting).
"""

from __future__ import annotations

import hashlib
import json
import os
import platform
import re
import subprocess
from collections.abc import Iterator
from functools import lru_cache
from pathlib import Path
from typing import Any

__all__ = [
    "SCHEMA",
    "READABLE",
    "RecordError",
    "record_path",
    "write",
    "read",
    "iter_records",
    "machine",
    "git_commit",
    "file_digest",
    "checkpoint_files",
    "slug",
]

#: The record format's version (the one written).
SCHEMA = 2
#: The versions read.
READABLE = (1, 2)
#: Fields every record has (a record without one is damaged).
REQUIRED = ("agent", "entry", "track", "fold", "group", "final_iou")


class RecordError(ValueError):
    """A record file that cannot be read (damaged, truncated, another format); names the file."""


def slug(label: str) -> str:
    """A file-name-safe form of an agent label."""
    return re.sub(r"[^A-Za-z0-9_.=-]+", "_", label).strip("_") or "agent"


def record_path(out: str | Path, track: str, agent: str, fold_id: str) -> Path:
    return Path(out) / "records" / track / slug(agent) / f"{fold_id}.json"


def write(out: str | Path, record: dict[str, Any]) -> Path:
    """Writes ``record`` atomically; returns its path."""
    path = record_path(out, record["track"], record["agent"], record["fold"])
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(f".tmp{os.getpid()}")
    tmp.write_text(json.dumps(record, indent=1, sort_keys=True) + "\n")
    os.replace(tmp, path)
    return path


def read(path: str | Path) -> dict[str, Any]:
    """The record in ``path``; raises :class:`RecordError` naming the file when it is not one."""
    try:
        record = json.loads(Path(path).read_text())
    except OSError as err:
        raise RecordError(f"{path}: cannot read the record ({err.strerror or err})") from err
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise RecordError(f"{path}: not a JSON record, damaged or truncated ({err})") from err
    if not isinstance(record, dict):
        raise RecordError(f"{path}: a record is a JSON object, got {type(record).__name__}")
    if record.get("schema") not in READABLE:
        raise RecordError(f"{path}: record schema {record.get('schema')!r}, expected one of {READABLE}")
    missing = [key for key in REQUIRED if key not in record]
    if missing:
        raise RecordError(f"{path}: a record without {', '.join(missing)}")
    return record


def iter_records(out: str | Path) -> Iterator[dict[str, Any]]:
    """Every record under ``out``, in a fixed order."""
    for path in sorted((Path(out) / "records").glob("*/*/*.json")):
        yield read(path)


def file_digest(path: str | Path) -> dict[str, Any]:
    """``{"sha256", "bytes"}`` of a file."""
    digest = hashlib.sha256()
    size = 0
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
            size += len(block)
    return {"sha256": digest.hexdigest(), "bytes": size}


def checkpoint_files(path: str | Path) -> list[dict[str, Any]]:
    """The files of a checkpoint, each ``{"file", "sha256", "bytes"}``: for a file, itself and the
    JSON of the same name beside it; for a folder, its ``*.safetensors`` and the JSON of the same
    name beside each (the files a loader reads, not the training logs). Empty when none exist."""
    p = Path(path)
    weights = [p] if p.is_file() else sorted(p.glob("*.safetensors")) if p.is_dir() else []
    files: list[Path] = []
    for w in weights:
        files += [w] + ([w.with_suffix(".json")] if w.suffix != ".json" and w.with_suffix(".json").is_file() else [])
    return [{"file": f.name, **file_digest(f)} for f in files]


@lru_cache(maxsize=1)
def git_commit() -> str | None:
    """The commit of the source tree HalfFold runs from (``+dirty`` when it has changes), or None
    when it is not a git checkout."""
    here = Path(__file__).resolve().parent
    try:
        top, head = subprocess.run(
            ["git", "rev-parse", "--show-toplevel", "HEAD"],
            cwd=here,
            capture_output=True,
            text=True,
            timeout=10,
            check=True,
        ).stdout.split()
        if Path(top).resolve() / "python" / "halffold" / "bench" != here:
            return None  # an installed package inside some other repository
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=top,
            capture_output=True,
            text=True,
            timeout=10,
        ).stdout.strip()
    except (OSError, ValueError, subprocess.SubprocessError):
        return None
    return head + ("+dirty" if dirty else "") if head else None


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


@lru_cache(maxsize=1)
def machine() -> dict[str, Any]:
    """What the results were measured on (no host name)."""
    return {
        "cpu": _cpu_model(),
        "cores": os.cpu_count(),
        "arch": platform.machine(),
        "os": f"{platform.system()} {platform.release()}",
        "python": platform.python_version(),
    }
