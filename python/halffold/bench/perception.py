"""The paper's perception table from the records of the perception tracks: the MAE of the
estimated fold IoU per representation (no semantics / AdaFold labels) and camera set-up
(Front / Back / Both), pooled over every observation of every fold and agent of a track, and at
the settled final state only."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from halffold.bench import paper, records

__all__ = ["CSV_FIELDS", "episode_errors", "pool", "cells", "markdown"]

#: The extra columns of ``summary.csv`` when records carry ``perception``.
CSV_FIELDS = [
    "representation",
    "cameras",
    "observations",
    "perception_mae",
    "perception_signed_error",
    "perception_final_mae",
    "perception_final_signed_error",
    "paper_perception_mae",
]


def episode_errors(infos: list[dict[str, Any]]) -> dict[str, Any] | None:
    """The error of the camera's IoU estimate over an episode's infos (the reset's, then every
    step's, the settled final state included): ``mae`` (mean |estimated − true IoU|),
    ``signed_error`` (mean estimated − true), ``final_error`` and ``final_abs_error`` (the final
    state's), ``observations``. The truth is ``info["final_iou"]`` where given, else ``info["iou"]``.
    None when the infos carry no ``estimated_iou`` (a particle track)."""
    if not infos or any("estimated_iou" not in info for info in infos):
        return None
    errors = [float(i["estimated_iou"]) - float(i.get("final_iou", i["iou"])) for i in infos]
    return {
        "mae": sum(abs(e) for e in errors) / len(errors),
        "signed_error": sum(errors) / len(errors),
        "final_error": errors[-1],
        "final_abs_error": abs(errors[-1]),
        "observations": len(errors),
    }


def pool(recs: list[dict[str, Any]]) -> dict[str, Any]:
    """The perception columns of a set of records: every-step errors pooled over observations,
    final-state errors averaged over folds."""
    per = [r["perception"] for r in recs]
    n = sum(p["observations"] for p in per)
    return {
        "representation": per[0]["representation"],
        "cameras": per[0]["cameras"],
        "observations": n,
        "perception_mae": sum(p["mae"] * p["observations"] for p in per) / n,
        "perception_signed_error": sum(p["signed_error"] * p["observations"] for p in per) / n,
        "perception_final_mae": float(np.mean([p["final_abs_error"] for p in per])),
        "perception_final_signed_error": float(np.mean([p["final_error"] for p in per])),
        "paper_perception_mae": paper.PERCEPTION.get(per[0]["representation"] or "", {}).get(per[0]["cameras"]),
    }


def cells(out: str | Path) -> list[dict[str, Any]]:
    """One cell per track whose records carry ``perception``: its representation and camera set-up,
    episodes (records), folds, agents and the pooled errors (:func:`pool`), in the records' track order."""
    by_track: dict[str, list[dict[str, Any]]] = {}
    for r in records.iter_records(out):
        if r.get("perception"):
            by_track.setdefault(r["track"], []).append(r)
    return [
        {
            "track": track,
            "episodes": len(recs),
            "folds": len({r["fold"] for r in recs}),
            "agents": sorted({r["agent"] for r in recs}),
            **pool(recs),
        }
        for track, recs in by_track.items()
    ]


_REPRESENTATIONS = {"none": "No semantics (fold-line split)", "labels": "AdaFold labels"}
_SETUPS = ("front", "back", "both")


def markdown(cells: list[dict[str, Any]]) -> str:
    """The perception tables of ``summary.md`` (empty without cells)."""
    if not cells:
        return ""
    grid = {(c["representation"], c["cameras"]): c for c in cells}

    def table(key: str) -> list[str]:
        lines = ["| representation | Front | Back | Both |", "|---|---|---|---|"]
        for rep, title in _REPRESENTATIONS.items():
            got = [grid.get((rep, setup)) for setup in _SETUPS]
            lines.append(f"| {title} | " + " | ".join("—" if c is None else f"{c[key]:.3f}" for c in got) + " |")
        return lines

    agents = sorted({a for c in cells for a in c["agents"]})
    lines = [
        "## Perception: error of the estimated fold IoU",
        "",
        "MAE |estimated − true fold IoU| of the camera tracks' `estimated_iou`, every observation (t = 0, "
        "every step, the settled final state) of every fold and agent, pooled "
        f"(agents: {', '.join(agents)}), next to the paper's perception table. "
        "Cells: "
        + "; ".join(
            f"`{c['track']}` {c['folds']} folds x {len(c['agents'])} agents, {c['observations']} observations"
            for c in cells
        )
        + ".",
        "",
        *table("perception_mae"),
        "| paper: No Semantic | " + " | ".join(f"{paper.PERCEPTION['none'][s]:.2f}" for s in _SETUPS) + " |",
        "| paper: AdaFold | " + " | ".join(f"{paper.PERCEPTION['labels'][s]:.2f}" for s in _SETUPS) + " |",
        "",
        "Final (settled) state only, one observation per fold:",
        "",
        *table("perception_final_mae"),
        "",
        "Mean signed error (estimate − truth), every step:",
        "",
        *table("perception_signed_error"),
        "",
    ]
    return "\n" + "\n".join(lines)
