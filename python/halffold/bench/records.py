"""One JSON record per (track, agent, fold): where it lives, how it is written and read.

Layout: ``DIR/records/<track>/<agent label>/<fold id>.json``. A record is written to a temporary
file and renamed, so a killed run leaves no half record and a resumed run skips exactly the folds
that finished.

Schema history: 1, the first; 2 adds ``perception`` to the records of the camera tracks (the IoU
estimate's error, :func:`halffold.bench.perception.episode_errors`). Records of schema 1 are still
read (they have no ``perception``).
"""

from __future__ import annotations

import json
import os
import platform
import re
from collections.abc import Iterator
from functools import lru_cache
from pathlib import Path
from typing import Any

__all__ = ["SCHEMA", "READABLE", "record_path", "write", "read", "iter_records", "machine", "slug"]

#: The record format's version (the one written).
SCHEMA = 2
#: The versions read.
READABLE = (1, 2)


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
    record: dict[str, Any] = json.loads(Path(path).read_text())
    if record.get("schema") not in READABLE:
        raise ValueError(f"{path}: record schema {record.get('schema')!r}, expected one of {READABLE}")
    return record


def iter_records(out: str | Path) -> Iterator[dict[str, Any]]:
    """Every record under ``out``, in a fixed order."""
    for path in sorted((Path(out) / "records").glob("*/*/*.json")):
        yield read(path)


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
