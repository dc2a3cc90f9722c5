"""``halffold bench --merge SRC --out DEST``: a new run's records into a published results directory.

A published directory (``bench/results/table1``) grows one agent at a time: the agent is benched
into a fresh OUT, and OUT is merged. Merging checks SRC against the frozen suite (a mismatch is
refused, as the leaderboard would refuse it), copies its records under DEST (a record that would
replace a different one is refused: re-publishing a row is a deliberate delete, not a side effect),
stamps each with ``note`` when one is given (what the row's numbers mean; the leaderboard prints it
under its table), and adds SRC's agents and commands to DEST's ``bench.json``. The commands are
rewritten to DEST's ``--out``, so that DEST's commands, run in order into one directory, rebuild it.
A DEST that does not exist yet (or is an empty folder) is a new published directory: it starts with
SRC's preset and versions, and SRC's commands name it.
"""

from __future__ import annotations

import json
import shlex
from pathlib import Path
from typing import Any

from halffold.bench import check, records
from halffold.bench.leaderboard import commands_of

__all__ = ["MergeError", "merge"]


class MergeError(ValueError):
    """A merge refused; says why and which file."""


def _manifest(directory: Path) -> dict[str, Any]:
    path = directory / "bench.json"
    if not path.is_file():
        raise MergeError(f"{path}: missing (is {directory} the OUT of `halffold bench`?)")
    try:
        manifest = json.loads(path.read_text())
    except json.JSONDecodeError as err:
        raise MergeError(f"{path}: not JSON ({err})") from err
    if not isinstance(manifest, dict):
        raise MergeError(f"{path}: a manifest is a JSON object")
    return manifest


def _published(dest: Path) -> dict[str, Any] | None:
    """``dest``'s manifest, or None for a new results directory (absent, or an empty folder)."""
    if not dest.exists() or (dest.is_dir() and not any(dest.iterdir())):
        return None
    return _manifest(dest)  # a folder with content but no manifest is refused, not taken over


def _fresh(theirs: dict[str, Any]) -> dict[str, Any]:
    """The manifest of a new published directory: SRC's preset and versions, no agents yet."""
    return {key: theirs.get(key) for key in ("preset", "env_version", "suite_version")} | {"agents": [], "commands": []}


def _out_of(command: str) -> str | None:
    words = shlex.split(command)
    return words[words.index("--out") + 1] if "--out" in words[:-1] else None


def _with_out(command: str, out: str) -> str:
    words = shlex.split(command)
    if "--out" in words[:-1]:
        words[words.index("--out") + 1] = out
    return shlex.join(words)


def merge(src: str | Path, dest: str | Path, *, note: str | None = None) -> dict[str, Any]:
    """Merges the results directory ``src`` into ``dest`` (see the module); returns
    ``{"copied", "unchanged", "agents", "commands"}``: records written, records already there as
    they are, and what ``dest/bench.json`` gained. Nothing is written when anything is refused."""
    src, dest = Path(src), Path(dest)
    ok, lines = check.check(src)
    if not ok:
        raise MergeError(f"{src} does not match the frozen suite:\n" + "\n".join(lines))
    theirs = _manifest(src)
    ours = _published(dest) or _fresh(theirs)
    for key in ("env_version", "suite_version", "preset"):
        if theirs.get(key) != ours.get(key):
            raise MergeError(f"{src} has {key} {theirs.get(key)!r}, {dest} has {ours.get(key)!r}")
    planned: list[tuple[Path, dict[str, Any]]] = []
    unchanged = 0
    for record in records.iter_records(src):
        if note:
            record = {**record, "note": note}
        path = records.record_path(dest, record["track"], record["agent"], record["fold"])
        if path.exists():
            there = records.read(path)
            if there == record:
                unchanged += 1
                continue
            raise MergeError(
                f"{path}: already there with other content; remove it first to replace the record "
                f"(final IoU there {there['final_iou']!r}, in {src} {record['final_iou']!r})"
            )
        planned.append((path, record))
    dest.mkdir(parents=True, exist_ok=True)
    for _, record in planned:
        records.write(dest, record)

    out = next((o for o in map(_out_of, commands_of(ours)) if o), str(dest))
    known = {a["label"] for a in ours.get("agents", [])}
    agents = [a for a in theirs.get("agents", []) if a["label"] not in known]
    commands = [c for c in (_with_out(c, out) for c in commands_of(theirs)) if c not in commands_of(ours)]
    ours["agents"] = [*ours.get("agents", []), *agents]
    ours["commands"] = [*commands_of(ours), *commands]
    (dest / "bench.json").write_text(json.dumps(ours, indent=1) + "\n")
    return {
        "copied": len(planned),
        "unchanged": unchanged,
        "agents": [a["label"] for a in agents],
        "commands": commands,
    }
