"""``LEADERBOARD.md`` from results directories of ``halffold bench``.

Every directory is checked against the frozen suite first (:func:`halffold.bench.check.check`):
a directory with a record that does not match is refused, so every row was measured on the
published folds. An agent is ranked on a track only when it ran all of the track's folds. Rows
of the ``sim`` track stand beside the paper's Table I, and the paper's ordering is checked
against ours (a claim "A > B" holds when A's mean over all folds is the higher one; "A ≈ B"
when the two 95% bootstrap intervals overlap).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from halffold import _core
from halffold.bench import check, paper, records, runner, suite
from halffold.bench.summary import GROUP_TITLES
from halffold.stats import stats, success_rate

__all__ = ["SuiteMismatch", "collect", "display_name", "order_checks", "paper_key", "ranked", "write_leaderboard"]


class SuiteMismatch(ValueError):
    """A results directory with a record that does not match the frozen suite."""


def commands_of(manifest: dict[str, Any]) -> list[str]:
    """The ``halffold bench`` commands a results directory's ``bench.json`` lists (older manifests
    kept the last one only, as ``command``)."""
    return [c for c in manifest.get("commands", [manifest.get("command")]) if c]


def display_name(record: dict[str, Any]) -> str:
    """The row's display name, from the record itself (nothing it names is read or imported)."""
    return str(runner.about(record)["name"])


def paper_key(record: dict[str, Any]) -> str | None:
    """The name the paper's Table I and its ordering know the row by: the paper's row, or the
    oracle's name; None for every other agent and variant (``ddpg-critic,select=best``)."""
    about = runner.about(record)
    if about["paper"]:
        return str(about["paper"])
    return str(about["name"]) if record["entry"] in runner.NAMES and about["name"] in runner.NAMES.values() else None


def collect(dirs: list[str | Path]) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """The records of ``dirs`` (each checked against the suite) and their manifests; raises
    :class:`SuiteMismatch` naming the first directory that does not match (and
    :class:`~halffold.bench.records.RecordError` naming a damaged record)."""
    recs: list[dict[str, Any]] = []
    manifests = []
    for d in dirs:
        ok, lines = check.check(d)
        if not ok:
            bad = [line for line in lines if line.startswith("MISMATCH")][:3]
            raise SuiteMismatch(f"{d} does not match the frozen suite: " + "; ".join(bad or lines[-1:]))
        recs.extend(records.iter_records(d))
        manifest = Path(d) / "bench.json"
        manifests.append(json.loads(manifest.read_text()) if manifest.exists() else {"command": f"(records in {d})"})
    return recs, manifests


def _cell(values: list[float]) -> str:
    if not values:
        return "—"
    s = stats(values)
    return f"{s['mean']:.3f} ± {s['std']:.3f} [{s['ci_low']:.3f}, {s['ci_high']:.3f}]"


def ranked(recs: list[dict[str, Any]], track: str) -> list[tuple[str, list[dict[str, Any]]]]:
    """(agent label, its records on ``track``) for the agents that ran every fold of the track,
    best mean final IoU first."""
    total = len(suite.folds(track))
    by_agent: dict[str, dict[str, dict[str, Any]]] = {}
    for r in recs:
        if r["track"] == track:
            by_agent.setdefault(r["agent"], {})[r["fold"]] = r
    complete = [(a, list(f.values())) for a, f in by_agent.items() if len(f) == total]
    return sorted(complete, key=lambda kv: -float(np.mean([r["final_iou"] for r in kv[1]])))


def order_checks(rows: dict[str, dict[str, Any]]) -> list[tuple[bool, str]]:
    """The paper's claims on ``rows`` (statistics of all folds by the paper's name), each with
    whether it holds: "A > B" when A's mean is higher, "A ≈ B" when the intervals overlap."""
    out = []
    for better, worse in paper.ORDER["above"]:
        if better in rows and worse in rows:
            a, b = rows[better], rows[worse]
            out.append((a["mean"] > b["mean"], f"{better} > {worse}: {a['mean']:.3f} vs {b['mean']:.3f}"))
    for x, y in paper.ORDER["equal"]:
        if x in rows and y in rows:
            a, b = rows[x], rows[y]
            ok = a["ci_low"] <= b["ci_high"] and b["ci_low"] <= a["ci_high"]
            text = (
                f"{x} ≈ {y}: {a['mean']:.3f} [{a['ci_low']:.3f}, {a['ci_high']:.3f}] vs "
                f"{b['mean']:.3f} [{b['ci_low']:.3f}, {b['ci_high']:.3f}]"
            )
            out.append((ok, text))
    return out


def _table1(recs: list[dict[str, Any]], track: str) -> tuple[list[str], dict[str, dict[str, Any]]]:
    rows = ranked(recs, track)
    lines = [
        "| # | agent | spec | training cloth (40, 60), 20 folds | paper | 10 random cloths, 20 folds | paper | "
        "all 40 folds | success | planning s/step |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    by_name: dict[str, dict[str, Any]] = {}
    for rank, (label, rs) in enumerate(rows, 1):
        name = display_name(rs[0])
        key = paper_key(rs[0])
        ref = paper.TABLE1.get(key or "", {})
        groups = {g: [r["final_iou"] for r in rs if r["group"] == g] for g in ("training", "random")}
        every = [r["final_iou"] for r in rs]
        if key is not None:
            by_name.setdefault(key, stats(every))
        cells = [
            str(rank),
            name,
            f"`{label}`",
            _cell(groups["training"]),
            "{:.2f} ± {:.2f}".format(*ref["training"]) if ref else "",
            _cell(groups["random"]),
            "{:.2f} ± {:.2f}".format(*ref["random"]) if ref else "",
            _cell(every),
            f"{success_rate(every):.0%}",
            f"{sum(r['planning_s_per_step'] for r in rs) / len(rs):.3g}",
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return lines, by_name


def _by_group(recs: list[dict[str, Any]], track: str) -> list[str]:
    rows = ranked(recs, track)
    groups = [g for g in suite.GROUPS if any(r["group"] == g for _, rs in rows for r in rs)]
    lines = [
        "| # | agent | spec | " + " | ".join(GROUP_TITLES.get(g, g) for g in groups) + " | all folds |",
        "|---|---|---|" + "---|" * (len(groups) + 1),
    ]
    for rank, (label, rs) in enumerate(rows, 1):
        cells = [_cell([r["final_iou"] for r in rs if r["group"] == g]) for g in groups]
        every = _cell([r["final_iou"] for r in rs])
        lines.append(f"| {rank} | {display_name(rs[0])} | `{label}` | " + " | ".join(cells) + f" | {every} |")
    return lines


def _notes(recs: list[dict[str, Any]], track: str) -> list[str]:
    """The ``note`` of each ranked row whose records carry one (what a row's numbers mean, e.g. why
    a row is all zeros), as a list under the table."""
    notes = []
    for label, rs in ranked(recs, track):
        note = rs[0].get("note")
        if note:
            notes.append(f"- {display_name(rs[0])} (`{label}`): {note}")
    return ["Notes:", "", *notes, ""] if notes else []


def write_leaderboard(dirs: list[str | Path], path: str | Path = "LEADERBOARD.md") -> Path:
    """Writes the leaderboard of the records in ``dirs`` to ``path`` (whose folder must exist: it
    is not created)."""
    out = Path(path)
    if not out.parent.is_dir():
        raise FileNotFoundError(2, "the folder of --out does not exist (it is not created)", str(out.parent))
    recs, manifests = collect(dirs)
    machines = sorted({json.dumps(r["machine"], sort_keys=True) for r in recs if "machine" in r})
    lines = [
        "# HalfFold leaderboard",
        "",
        f"Every agent on the frozen suite of `{_core.ENV_VERSION}` (suite version {suite.SUITE_VERSION}, "
        "`python/halffold/bench/suite-HalfFold-v0.json`): the same folds, seeds and metric (the final IoU "
        "of the folded cloth). Mean ± sample std [95% bootstrap interval of the mean]; ranked by the mean "
        "over all of the track's folds. Only agents that ran every fold of a track are ranked.",
        "",
        "Generated by `halffold leaderboard " + " ".join(str(d) for d in dirs) + "` from these runs:",
        "",
        *[f"- `{c}`" for m in manifests for c in commands_of(m)],
        "",
        "Measured on: " + "; ".join(machines),
        "",
        "Reproducing a row: the simulator and the scripted agents (Random, Triangular, the fixed shapes, "
        "AdaFold-Oracle) re-run bit for bit, on an Intel Xeon and an AMD EPYC alike. A learned agent's per-fold IoU depends on the "
        "CPU's floating point (one AdaFold fold scored 0.6087 on an AMD EPYC against the published 0.5906 from an Intel "
        "Xeon), so it re-runs bit for bit only on the kind of CPU its records name (each record carries its "
        "machine, and a learned agent's record the sha256 of its checkpoint): `halffold bench --check DIR "
        '--rerun N` re-runs N folds per agent and tells "not reproducible on this CPU" apart from wrong.',
        "",
        "Why a number differs from the paper's, and what the ablations, the horizon sweep and the other tracks "
        'show: docs/BENCHMARKS.md, section "The bench".',
        "",
    ]
    for track in suite.TABLE1_TRACKS:
        table, by_name = _table1(recs, track)
        if len(table) == 2:
            continue
        lines += [f"## Table I, track `{track}`", "", *table, ""]
        lines += _notes(recs, track)
        checks = [f"- {'✔' if ok else '✘'} {text}" for ok, text in order_checks(by_name)]
        if checks:
            lines += ["The paper's ordering (all 40 folds):", "", *checks, ""]
    for track in suite.TRACKS:
        if track in suite.TABLE1_TRACKS:
            continue
        table = _by_group(recs, track)
        if len(table) > 2:
            lines += [f"## Track `{track}`", "", *table, ""]
    lines += [
        "## Adding an agent",
        "",
        "An agent is a Python object with `reset(obs, info)` and `act(obs, info)` (`halffold.agents.Agent`), made "
        "by a factory `make_agent(env, seed, **config)`. Run it on the whole suite, check the records, and "
        "regenerate this file with your results directory added:",
        "",
        "```sh",
        "halffold bench --preset table1 --agent-entry mine=mypkg.agents:make_agent --agents mine --out out/mine",
        "halffold bench --check out/mine",
        "halffold leaderboard " + " ".join(str(d) for d in dirs) + " out/mine",
        "```",
        "",
        'An installed package can declare the factory as an entry point (`[project.entry-points."halffold.agents"]`) '
        "and be named by that entry's name. See `halffold.agents.registry`.",
        "",
    ]
    out.write_text("\n".join(lines))
    return out
