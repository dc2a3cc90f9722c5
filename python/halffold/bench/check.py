"""``halffold bench --check DIR``: does a results directory match the frozen suite?

Every record must name a fold of the published suite of its track and carry exactly that fold's
cloth, pose, jitter and seeds, this build's ``ENV_VERSION`` and the env kwargs of its track, and a
final IoU in [0, 1]. Its ``agent`` label and ``entry`` must agree with the registry (the label's
name is the registered agent of that name, its settings are ``agent_config``); an entry given with
``--agent-entry`` (``module:function``) is reported, never imported. A damaged record file is
refused, naming it
(:class:`halffold.bench.records.RecordError`). The report also says, per (track, agent), how many
of the track's folds are present.

A learned agent's final IoU depends on the CPU's floating point (its network's sums), a scripted
agent's does not: the report says when a learned agent was measured on another CPU than this one.
With ``rerun``, the first folds of every (track, agent) are run again here and compared bit for bit:
a scripted agent that differs is wrong; a learned agent that differs on another CPU than the
record's is "not reproducible on this CPU", which is not a mismatch.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from halffold import _core
from halffold.agents.registry import resolve
from halffold.bench import records, runner, suite

__all__ = ["check"]

_FOLD_FIELDS = ("group", "cloth_id", "cloth", "pose", "jitter", "reset_seed", "agent_seed")


def _agent_problems(record: dict[str, Any]) -> list[str]:
    """The label and entry against the registry (nothing is imported)."""
    label, entry = str(record["agent"]), str(record["entry"])
    name = label.split(",")[0].strip()
    try:
        known = resolve(name).name
    except KeyError:
        known = None
    bad = []
    if known is not None and entry != known:
        bad.append(f"entry {entry!r} is not the registry's {known!r} for agent {name!r}")
    elif known is None and ":" not in entry:
        bad.append(f"entry {entry!r} is neither a registered agent nor a module:function")
    if runner._settings_of(label) != record.get("agent_config"):
        bad.append(f"agent_config {record.get('agent_config')!r} is not the settings of {label!r}")
    return bad


def _problems(record: dict[str, Any]) -> list[str]:
    if record.get("env_version") != _core.ENV_VERSION:
        return [f"env version {record.get('env_version')!r}, the suite is {_core.ENV_VERSION!r}"]
    try:
        (fold,) = suite.folds(record["track"], [record["fold"]])
    except KeyError as err:
        return [str(err).strip("\"'")]
    bad = [f"{key} {record.get(key)!r} != suite {fold[key]!r}" for key in _FOLD_FIELDS if record.get(key) != fold[key]]
    if record.get("env") != suite.env_kwargs(record["track"], fold):
        bad.append(f"env {record.get('env')!r} != track's {suite.env_kwargs(record['track'], fold)!r}")
    try:
        iou = float(record.get("final_iou", -1.0))
    except (TypeError, ValueError):
        iou = -1.0
    if not 0.0 <= iou <= 1.0:
        bad.append(f"final IoU {record.get('final_iou')!r} outside [0, 1]")
    return bad + _agent_problems(record)


def _learned(record: dict[str, Any]) -> bool:
    return runner.about(record)["checkpoint"] is not None


def _cpu(record: dict[str, Any]) -> str:
    return str((record.get("machine") or {}).get("cpu", "unknown"))


def _rerun(record: dict[str, Any], entries: dict[str, str], here: str, out: str | Path) -> tuple[bool, str]:
    """Runs the record's fold again; (still ok, report line)."""
    where = f"{record['track']}/{record['agent']}/{record['fold']}"
    entry = str(record["entry"])
    if ":" in entry and entry not in entries.values():
        return True, f"SKIPPED {where}: entry {entry!r} is imported only when given with --agent-entry"
    if ":" not in entry:
        try:
            resolve(entry)
        except KeyError:
            return True, f"SKIPPED {where}: agent {entry!r} is not installed here"
    spec = runner.AgentSpec(str(record["agent"]), entry, dict(record["agent_config"]))
    about = runner.about(record)
    recorded = (about["checkpoint"] or {}).get("files")
    if recorded:
        now = runner.describe(spec)["checkpoint"]["files"]
        if now != recorded:
            return True, f"SKIPPED {where}: the checkpoint {about['checkpoint']['path']} here is not the recorded one"
    unavailable = resolve(entry).unavailable(spec.config) if ":" not in entry else None
    if unavailable:
        return True, f"SKIPPED {where}: {unavailable}"
    (fold,) = suite.folds(record["track"], [record["fold"]])
    again = runner.run_fold(runner.Task(spec, record["track"], fold))["final_iou"]
    if again == record["final_iou"]:
        return True, f"REPRODUCED {where}: final IoU {again!r}, bit for bit"
    differs = f"re-run here {again!r}, recorded {record['final_iou']!r}"
    if _learned(record) and _cpu(record) != here:
        return True, (
            f"NOT REPRODUCIBLE ON THIS CPU {where}: {differs} (a learned agent, measured on {_cpu(record)!r}, "
            f"this is {here!r}: floating point differs; not a mismatch)"
        )
    return False, f"WRONG {where}: {differs}" + (" on the same CPU as the record's" if _learned(record) else "")


def check(out: str | Path, *, rerun: int = 0, entries: dict[str, str] | None = None) -> tuple[bool, list[str]]:
    """``(ok, report lines)`` for the records under ``out``; ``rerun``: how many folds of each
    (track, agent) to run again and compare (``entries``: the ``--agent-entry`` targets that may
    be imported for it)."""
    lines: list[str] = []
    ok = True
    coverage: dict[tuple[str, str], list[dict[str, Any]]] = {}
    count = 0
    for path in sorted((Path(out) / "records").glob("*/*/*.json")):
        count += 1
        record = records.read(path)  # a damaged file: RecordError naming it
        where = f"{record.get('track')}/{record.get('agent')}/{record.get('fold')}"
        for problem in _problems(record):
            ok = False
            lines.append(f"MISMATCH {where}: {problem}")
        coverage.setdefault((record["track"], record["agent"]), []).append(record)
    if count == 0:
        if not Path(out).is_dir():
            raise records.RecordError(f"{out}: no such results directory")
        return False, [f"no records under {Path(out) / 'records'}"]
    here = str(records.machine()["cpu"])
    for (track, agent), recs in coverage.items():
        try:
            total = len(suite.folds(track))
        except KeyError:
            continue
        n = len(recs)
        lines.append(f"{track}/{agent}: {n} of {total} folds" + ("" if n == total else " (partial)"))
        cpus = sorted({_cpu(r) for r in recs if _learned(r)} - {here})
        if cpus:
            lines.append(
                f"NOTE {track}/{agent}: a learned agent measured on {', '.join(map(repr, cpus))}, this CPU is "
                f"{here!r}: its final IoUs may not re-run bit for bit here (floating point), which is not a mismatch"
            )
    for (_, _), recs in coverage.items() if rerun else ():
        for record in recs[:rerun]:
            still, line = _rerun(record, entries or {}, here, out)
            ok = ok and still
            lines.append(line)
    lines.append(f"{count} records, " + ("all match the frozen suite" if ok else "some do NOT match the frozen suite"))
    return ok, lines
