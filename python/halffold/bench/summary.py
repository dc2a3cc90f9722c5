"""The summary of a results directory: ``summary.md`` (Table I's layout, next to the paper's
numbers; the generalization track by variation; the ablations and horizon sweep when the run has
them), ``summary.csv`` and the figures of :mod:`halffold.bench.plots` (``table1.png``, and
``horizon.png`` / ``ablations.png`` when the run has them).

Statistics per (track, agent, cloth group) over the fold records: :func:`halffold.stats.stats`.

Records of the perception tracks (their ``perception`` field) add the paper's perception table:
the MAE of the estimated fold IoU per representation (no semantics / AdaFold labels) and camera
set-up (Front / Back / Both), pooled over every observation of every fold and agent of the track,
and at the settled final state only (:mod:`halffold.bench.perception`); ``summary.csv`` then carries the
same numbers in extra columns, per row and in one ``all`` row per perception track.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

import numpy as np

from halffold.bench import paper, perception, plots, records, runner
from halffold.bench.perception import cells as perception_cells
from halffold.bench.suite import GROUPS, TABLE1_TRACKS
from halffold.stats import bootstrap_interval, stats, success_rate

__all__ = [
    "GROUP_TITLES",
    "stats",
    "bootstrap_interval",
    "rows",
    "variant_lines",
    "perception_cells",
    "write_summary",
]

GROUP_TITLES = {
    "training": "training cloth (40, 60)",
    "random": "random cloths",
    "pose": "10 poses (-45 to 45 degrees)",
    "size": "3 sizes",
    "pants": "pants",
    "pants-leg": "pants leg",
    "pants-prefolded": "pants, pre-folded (2 layers)",
}


def rows(out: str | Path, agents: list[str] | None = None) -> list[dict[str, Any]]:
    """One row per (track, agent, group) with its statistics and the paper's numbers; agents in the
    order of ``agents``, then the others by name."""
    groups: dict[tuple[str, str, str], list[dict[str, Any]]] = {}
    for r in records.iter_records(out):
        groups.setdefault((r["track"], r["agent"], r["group"]), []).append(r)
    result: list[dict[str, Any]] = []
    for (track, agent, group), recs in groups.items():
        ref = paper.TABLE1.get(runner.about(recs[0])["paper"] or "", {}).get(group)
        steps = [r["steps"] for r in recs]
        plan = [r["planning_s_per_step"] for r in recs]
        result.append(
            {
                "track": track,
                "agent": agent,
                "group": group,
                **stats([r["final_iou"] for r in recs]),
                "cloths": len({r["cloth_id"] for r in recs}),
                "success_rate": success_rate([r["final_iou"] for r in recs]),
                "steps": float(np.mean(steps)),
                "planning_s_per_step": float(np.mean(plan)),
                "wall_s": float(sum(r["wall_s"] for r in recs)),
                "paper_mean": ref[0] if ref else None,
                "paper_std": ref[1] if ref else None,
            }
        )
    known = list(agents or [])
    order = {name: i for i, name in enumerate(known + sorted({r["agent"] for r in result} - set(known)))}
    result.sort(key=lambda r: (r["track"], order[r["agent"]], GROUPS.index(r["group"])))
    return result


def _cell(row: dict[str, Any] | None) -> str:
    if row is None:
        return "—"
    return f"{row['mean']:.3f} ± {row['std']:.3f} [{row['ci_low']:.3f}, {row['ci_high']:.3f}] ({row['n']})"


def _paper(row: dict[str, Any] | None) -> str:
    return "—" if row is None or row["paper_mean"] is None else f"{row['paper_mean']:.2f} ± {row['paper_std']:.2f}"


def _totals(rows_of_agent: list[dict[str, Any]]) -> str:
    """Success rate, steps and planning time over all of an agent's folds."""
    n = sum(r["n"] for r in rows_of_agent)
    success = sum(r["success_rate"] * r["n"] for r in rows_of_agent) / n
    steps = sum(r["steps"] * r["n"] for r in rows_of_agent) / n
    plan = sum(r["planning_s_per_step"] * r["n"] for r in rows_of_agent) / n
    return f"{success:.0%} | {steps:.1f} | {plan:.3g}"


def _table1_lines(track: str, sub: list[dict[str, Any]]) -> list[str]:
    cloths = max((r["cloths"] for r in sub if r["group"] == "random"), default=0)
    lines = [
        f"## Track `{track}`",
        "",
        f"| agent | {GROUP_TITLES['training']} | paper, 1 cloth | random cloths ({cloths} of 10) | "
        "paper, N = 10 cloths | success | steps | planning s/step |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for agent in dict.fromkeys(r["agent"] for r in sub):
        by_group = {r["group"]: r for r in sub if r["agent"] == agent}
        lines.append(
            f"| {agent} | {_cell(by_group.get('training'))} | {_paper(by_group.get('training'))} | "
            f"{_cell(by_group.get('random'))} | {_paper(by_group.get('random'))} | {_totals(list(by_group.values()))} |"
        )
    return lines + [""]


def _groups_lines(track: str, sub: list[dict[str, Any]]) -> list[str]:
    """A track with groups of its own (generalization): one column per group."""
    groups = [g for g in GROUPS if any(r["group"] == g for r in sub)]
    lines = [
        f"## Track `{track}`",
        "",
        "| agent | " + " | ".join(GROUP_TITLES.get(g, g) for g in groups) + " | success | steps | planning s/step |",
        "|---|" + "---|" * (len(groups) + 3),
    ]
    for agent in dict.fromkeys(r["agent"] for r in sub):
        by_group = {r["group"]: r for r in sub if r["agent"] == agent}
        cells = " | ".join(_cell(by_group.get(g)) for g in groups)
        lines.append(f"| {agent} | {cells} | {_totals(list(by_group.values()))} |")
    return lines + [""]


def _pooled_cell(row: dict[str, Any]) -> str:
    return f"{row['mean']:.3f} ± {row['std']:.3f} [{row['ci_low']:.3f}, {row['ci_high']:.3f}] ({row['n']})"


def variant_lines(
    pooled: dict[str, dict[str, Any]], families: dict[str, dict[int, str]], agents: list[str]
) -> list[str]:
    """The ablations (every agent over all its folds, :func:`plots.pooled`) and the horizon sweep
    (:func:`plots.horizon_families`), as markdown."""
    lines = [
        "## Ablations",
        "",
        "Final IoU over every fold of the run (all cloth groups pooled): mean ± sample std [95% bootstrap "
        "interval] (folds).",
        "",
        "| agent | final IoU |",
        "|---|---|",
    ]
    lines += [f"| {a} | {_pooled_cell(pooled[a])} |" for a in agents if a in pooled]
    if families:
        hs = sorted({h for by_h in families.values() for h in by_h})
        lines += [
            "",
            "## Horizon sweep",
            "",
            "| agent | " + " | ".join(f"H = {h}" for h in hs) + " |",
            "|---|" + "---|" * len(hs),
        ]
        for family, by_h in families.items():
            cells = [f"{pooled[by_h[h]]['mean']:.3f} ± {pooled[by_h[h]]['std']:.3f}" if h in by_h else "—" for h in hs]
            lines.append(f"| {family} | " + " | ".join(cells) + " |")
    return lines + [""]


def _markdown(table: list[dict[str, Any]], manifest: dict[str, Any]) -> str:
    lines = ["# HalfFold bench summary", ""]
    if manifest:
        lines += [
            f"Command: `{manifest.get('command', '')}`  ",
            f"Machine: {json.dumps(records.machine())}  ",
            f"Env: {manifest.get('env_version')}, suite version {manifest.get('suite_version')}",
            "",
        ]
    lines += [
        "Final IoU per agent and cloth group: mean ± sample std [95% bootstrap interval of the mean] "
        "(folds), next to the paper's Table I (20 folds per cloth and method).",
        "",
    ]
    for track in dict.fromkeys(r["track"] for r in table):
        sub = [r for r in table if r["track"] == track]
        lines += _table1_lines(track, sub) if track in TABLE1_TRACKS else _groups_lines(track, sub)
    skipped = manifest.get("skipped") or {}
    if skipped:
        lines += ["Not run on this installation:", ""] + [f"- {k}: {v}" for k, v in skipped.items()] + [""]
    return "\n".join(lines)


def _perception_csv_rows(out: Path, table: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The CSV rows with their perception columns, then one ``all`` row per perception track; empty
    when no record carries ``perception``."""
    groups: dict[tuple[str, str, str], list[dict[str, Any]]] = {}
    tracks: dict[str, list[dict[str, Any]]] = {}
    for r in records.iter_records(out):
        if r.get("perception"):
            groups.setdefault((r["track"], r["agent"], r["group"]), []).append(r)
            tracks.setdefault(r["track"], []).append(r)
    if not tracks:
        return []
    blank = dict.fromkeys(perception.CSV_FIELDS)
    result = []
    for row in table:
        recs = groups.get((row["track"], row["agent"], row["group"]))
        result.append({**{k: row[k] for k in CSV_FIELDS}, **(perception.pool(recs) if recs else blank)})
    for track, recs in tracks.items():
        steps = [r["steps"] for r in recs]
        result.append(
            {
                "track": track,
                "agent": "all",
                "group": "all",
                **stats([r["final_iou"] for r in recs]),
                "cloths": len({r["cloth_id"] for r in recs}),
                "success_rate": success_rate([r["final_iou"] for r in recs]),
                "steps": float(np.mean(steps)),
                "planning_s_per_step": float(np.mean([r["planning_s_per_step"] for r in recs])),
                "wall_s": float(sum(r["wall_s"] for r in recs)),
                "paper_mean": None,
                "paper_std": None,
                **perception.pool(recs),
            }
        )
    return result


CSV_FIELDS = [
    "track",
    "agent",
    "group",
    "n",
    "cloths",
    "mean",
    "std",
    "ci_low",
    "ci_high",
    "min",
    "max",
    "success_rate",
    "steps",
    "planning_s_per_step",
    "wall_s",
    "paper_mean",
    "paper_std",
]


def write_summary(out: str | Path, *, plot: bool = True) -> dict[str, Path]:
    """Writes ``summary.md``, ``summary.csv`` and (with matplotlib) the figures into ``out``."""
    from halffold.bench.runner import PRESETS

    out = Path(out)
    manifest_path = out / "bench.json"
    manifest = json.loads(manifest_path.read_text()) if manifest_path.exists() else {}
    agents = [a["label"] for a in manifest.get("agents", [])]
    table = rows(out, agents)
    if not table:
        raise FileNotFoundError(f"no records under {out / 'records'}")
    recs = list(records.iter_records(out))
    wanted = set(PRESETS.get(manifest.get("preset", ""), {}).get("plots", []))
    families = plots.horizon_families(recs)
    variants = "ablations" in wanted or bool(families)
    pooled = plots.pooled(recs) if variants else {}
    order = agents + sorted({r["agent"] for r in recs} - set(agents))
    md = _markdown(table, manifest) + perception.markdown(perception_cells(out))
    if variants:
        md += "\n" + "\n".join(variant_lines(pooled, families, order))
    gifs = sorted((out / "gifs").glob("*.gif"))
    if gifs:
        md += "\n## One fold per agent\n\n" + "\n".join(f"![{g.stem}](gifs/{g.name})" for g in gifs) + "\n"
    paths = {"md": out / "summary.md", "csv": out / "summary.csv"}
    paths["md"].write_text(md)
    perception_rows = _perception_csv_rows(out, table)
    with paths["csv"].open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=CSV_FIELDS + (perception.CSV_FIELDS if perception_rows else []))
        writer.writeheader()
        for r in perception_rows or table:
            writer.writerow(r if perception_rows else {k: r[k] for k in CSV_FIELDS})
    if plot:
        paths["png"] = out / "table1.png"
        plots.table1(table, paths["png"], GROUP_TITLES)
        if families:
            paths["horizon"] = out / "horizon.png"
            plots.horizon(pooled, families, paths["horizon"])
        if "ablations" in wanted:
            paths["ablations"] = out / "ablations.png"
            plots.ablations(pooled, paths["ablations"], order)
    return paths
