"""Paired comparison of agents on the same folds (``halffold compare``).

Two rows of the leaderboard whose intervals overlap may still differ: on a deterministic
simulator two agents meet the same folds (cloth, jitter, seed), so the difference fold by fold
removes what the folds share. For each agent against a baseline: the mean of the per-fold
differences of final IoU with a 95% percentile bootstrap interval over the folds
(:func:`halffold.stats.bootstrap_interval`), and on how many folds it scores higher or lower, per
cloth group and over all of the shared folds.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from halffold.bench import records
from halffold.bench.suite import GROUPS
from halffold.stats import bootstrap_interval

__all__ = ["CompareError", "final_ious", "paired", "compare", "markdown"]


class CompareError(ValueError):
    """Agents that cannot be compared: not in the records, no shared fold, records that disagree."""


def final_ious(dirs: Sequence[str | Path], track: str) -> dict[str, dict[str, tuple[str, float]]]:
    """``{agent label: {fold id: (group, final IoU)}}`` of a track's records in ``dirs``. A fold
    recorded twice with different results is refused (two runs of one label that disagree)."""
    out: dict[str, dict[str, tuple[str, float]]] = {}
    for d in dirs:
        if not (Path(d) / "records").is_dir():
            raise FileNotFoundError(2, "not a results directory of `halffold bench` (no records/)", str(d))
        for r in records.iter_records(d):
            if r["track"] != track:
                continue
            folds = out.setdefault(r["agent"], {})
            value = (str(r["group"]), float(r["final_iou"]))
            if folds.get(r["fold"], value) != value:
                raise CompareError(f"{r['agent']} / {r['fold']}: two records in {list(map(str, dirs))} disagree")
            folds[r["fold"]] = value
    return out


def paired(base: dict[str, float], other: dict[str, float]) -> dict[str, Any]:
    """``other`` minus ``base`` over the folds both ran: ``n``, both agents' means there
    (``mean``, ``baseline_mean``), the mean ``difference``, its 95% bootstrap interval
    (``ci_low``, ``ci_high``), ``higher`` / ``lower`` (folds where ``other`` scores above / below
    ``base``)."""
    shared = sorted(set(base) & set(other))
    if not shared:
        raise CompareError("the two agents share no fold")
    o = np.array([other[f] for f in shared], dtype=np.float64)
    b = np.array([base[f] for f in shared], dtype=np.float64)
    d = o - b
    low, high = bootstrap_interval(d)
    return {
        "n": len(shared),
        "mean": float(o.mean()),
        "baseline_mean": float(b.mean()),
        "difference": float(d.mean()),
        "ci_low": low,
        "ci_high": high,
        "higher": int((d > 0).sum()),
        "lower": int((d < 0).sum()),
    }


def compare(dirs: Sequence[str | Path], track: str, baseline: str, agents: Sequence[str]) -> list[dict[str, Any]]:
    """One row per (agent, group), in the suite's order of groups, and per agent over all shared
    folds (group ``"all"``): ``agent``, ``group`` and :func:`paired`'s numbers."""
    ious = final_ious(dirs, track)
    missing = [a for a in (baseline, *agents) if a not in ious]
    if missing:
        known = ", ".join(sorted(ious)) or "none"
        raise CompareError(
            f"no records of {missing} on track {track!r} in {list(map(str, dirs))}; agents there: {known}"
        )
    base = ious[baseline]
    rows = []
    for agent in agents:
        other = ious[agent]
        present = {base[f][0] for f in set(base) & set(other)}
        for group in [*(g for g in GROUPS if g in present), "all"]:
            b = {f: v for f, (g, v) in base.items() if group in ("all", g)}
            o = {f: v for f, (g, v) in other.items() if group in ("all", g)}
            rows.append({"agent": agent, "group": group, **paired(b, o)})
    return rows


def markdown(rows: list[dict[str, Any]], baseline: str) -> str:
    """The rows of :func:`compare` as a Markdown table."""
    lines = [
        f"| agent | group | folds | mean | `{baseline}` | difference [95% interval] | higher / lower |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| `{r['agent']}` | {r['group']} | {r['n']} | {r['mean']:.3f} | {r['baseline_mean']:.3f} | "
            f"{r['difference']:+.3f} [{r['ci_low']:+.3f}, {r['ci_high']:+.3f}] | "
            f"{r['higher']} / {r['lower']} |"
        )
    return "\n".join(lines) + "\n"
