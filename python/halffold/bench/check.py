"""``halffold bench --check DIR``: does a results directory match the frozen suite?

Every record must name a fold of the published suite of its track and carry exactly that fold's
cloth, pose, jitter and seeds, this build's ``ENV_VERSION`` and the env kwargs of its track, and a
final IoU in [0, 1]. The report also says, per (track, agent), how many of the track's folds are
present.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from halffold import _core
from halffold.bench import records, suite

__all__ = ["check"]

_FOLD_FIELDS = ("group", "cloth_id", "cloth", "pose", "jitter", "reset_seed", "agent_seed")


def _problems(record: dict[str, Any]) -> list[str]:
    if record.get("env_version") != _core.ENV_VERSION:
        return [f"env version {record.get('env_version')!r}, the suite is {_core.ENV_VERSION!r}"]
    try:
        (fold,) = suite.folds(record["track"], [record["fold"]])
    except KeyError as err:
        return [str(err)]
    bad = [f"{key} {record.get(key)!r} != suite {fold[key]!r}" for key in _FOLD_FIELDS if record.get(key) != fold[key]]
    if record.get("env") != suite.env_kwargs(record["track"], fold):
        bad.append(f"env {record.get('env')!r} != track's {suite.env_kwargs(record['track'], fold)!r}")
    if not 0.0 <= float(record.get("final_iou", -1.0)) <= 1.0:
        bad.append(f"final IoU {record.get('final_iou')!r} outside [0, 1]")
    return bad


def check(out: str | Path) -> tuple[bool, list[str]]:
    """``(ok, report lines)`` for the records under ``out``."""
    lines: list[str] = []
    ok = True
    coverage: dict[tuple[str, str], int] = {}
    count = 0
    for record in records.iter_records(out):
        count += 1
        where = f"{record.get('track')}/{record.get('agent')}/{record.get('fold')}"
        for problem in _problems(record):
            ok = False
            lines.append(f"MISMATCH {where}: {problem}")
        key = (record["track"], record["agent"])
        coverage[key] = coverage.get(key, 0) + 1
    if count == 0:
        return False, [f"no records under {Path(out) / 'records'}"]
    for (track, agent), n in coverage.items():
        total = len(suite.folds(track))
        lines.append(f"{track}/{agent}: {n} of {total} folds" + ("" if n == total else " (partial)"))
    lines.append(f"{count} records, " + ("all match the frozen suite" if ok else "some do NOT match the frozen suite"))
    return ok, lines
