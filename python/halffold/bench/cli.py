"""The ``halffold bench`` subcommand (registered by :mod:`halffold.cli`)."""

from __future__ import annotations

import argparse
import json
import shlex
import sys
import time
from pathlib import Path
from typing import Any

__all__ = ["add_commands"]


def _entries(values: list[str]) -> dict[str, str]:
    """``--agent-entry [NAME=]module:function`` -> name -> target."""
    out = {}
    for value in values:
        name, eq, target = value.partition("=")
        if not eq:
            name, target = value, value
        out[name] = target
    return out


def _command(args: argparse.Namespace) -> str:
    """The command line that reproduces this run."""
    words = ["halffold", "bench", "--preset", args.preset, "--out", args.out]
    for flag, values in (("--agents", args.agents), ("--track", args.track), ("--folds", args.folds)):
        if values:
            words += [flag, *values]
    for entry in args.agent_entry:
        words += ["--agent-entry", entry]
    if args.jobs != 1:
        words += ["--jobs", str(args.jobs)]
    if args.ray is not None:
        words += ["--ray", *([args.ray] if args.ray else [])]
    return shlex.join(words)


def _manifest(
    out: Path,
    args: argparse.Namespace,
    agents: list[Any],
    tracks: list[str],
    fold_ids: list[str] | None,
    unavailable: dict[str, str],
    wall: float,
) -> None:
    """Adds this run (which wrote records) to ``OUT/bench.json``: a results directory can grow over
    several runs, so every command and agent is kept."""
    from halffold import _core
    from halffold.bench import suite
    from halffold.bench.leaderboard import commands_of

    path = out / "bench.json"
    manifest: dict[str, Any] = json.loads(path.read_text()) if path.exists() else {}
    command = _command(args)
    commands = [c for c in commands_of(manifest) if c != command]
    known = {a["label"]: a for a in manifest.get("agents", [])}
    known.update({a.label: a.as_dict() for a in agents})
    manifest.update(
        {
            "command": command,
            "commands": [*commands, command],
            "preset": args.preset,
            "tracks": tracks,
            "folds": fold_ids,
            "agents": list(known.values()),
            "skipped": unavailable,
            "jobs": args.jobs,
            "ray": args.ray,
            "env_version": _core.ENV_VERSION,
            "suite_version": suite.SUITE_VERSION,
            "wall_s_last_run": wall,
        }
    )
    path.write_text(json.dumps(manifest, indent=1) + "\n")


def _bench(args: argparse.Namespace) -> int:
    from halffold import parallel
    from halffold.bench import check, runner, suite, summary

    if args.ray is not None and args.check is None and not parallel.check_installed("halffold bench"):
        return 2
    out = Path(args.out)
    entries = _entries(args.agent_entry)
    if args.check is not None:
        ok, lines = check.check(args.check, rerun=args.rerun, entries=entries)
        print("\n".join(lines))
        return 0 if ok else 1
    if args.merge is not None:
        return _merge(args.merge, out, args.note)
    if args.note is not None:
        print("halffold bench: --note goes with --merge SRC (it is stamped on the merged records)", file=sys.stderr)
        return 2
    preset = runner.PRESETS[args.preset]
    specs = list(args.agents) if args.agents else list(preset["agents"])
    specs += [name for name in entries if name not in {s.split(",")[0] for s in specs}]
    agents = [runner.parse_agent(s, entries) for s in specs]
    unavailable = runner.check_agents(agents)
    explicit = set(args.agents or [])
    for label, reason in unavailable.items():
        if label in explicit:
            print(f"halffold bench: {reason}", file=sys.stderr)
            return 2
        print(f"skipping {label}: {reason}", file=sys.stderr)
    agents = [a for a in agents if a.label not in unavailable]
    if not agents:
        print("halffold bench: no agent can run", file=sys.stderr)
        return 2
    tracks = args.track or preset["tracks"]
    fold_ids = args.folds or preset["folds"]
    todo = runner.tasks(agents, tracks, fold_ids)
    left = runner.pending(out, todo)
    print(
        f"{len(todo)} folds ({len(agents)} agents x {len(todo) // len(agents)}), {len(todo) - len(left)} already "
        f"done, {len(left)} to run -> {out}",
        file=sys.stderr,
    )
    if not out.exists():
        print(f"{out} does not exist: creating it (and its missing parents)", file=sys.stderr)
    out.mkdir(parents=True, exist_ok=True)
    wrote: list[dict[str, Any]] = []
    start = time.perf_counter()
    try:
        runner.run(out, todo, jobs=args.jobs, ray=args.ray, quiet=args.quiet, written=wrote)
    finally:
        # bench.json lists the runs that wrote records (a run that fails before its first record is not one).
        if wrote:
            _manifest(
                out,
                args,
                [a for a in agents if a.label in {r["agent"] for r in wrote}],
                tracks,
                fold_ids,
                unavailable,
                time.perf_counter() - start,
            )
    wall = time.perf_counter() - start
    if args.gif is not None:
        from halffold.bench.gifs import write_gifs

        fold_id = args.gif or suite.folds(tracks[0], fold_ids)[0]["id"]
        for label, path in write_gifs(out, agents, tracks[0], fold_id).items():
            print(f"{label}: {path}", file=sys.stderr)
    paths = summary.write_summary(out, plot=not args.no_plot)
    print(paths["md"].read_text())
    print(f"{len(left)} folds in {wall:.1f} s -> " + ", ".join(str(p) for p in paths.values()), file=sys.stderr)
    return 0


def _merge(src: str, out: Path, note: str | None) -> int:
    from halffold.bench.merge import MergeError, merge

    try:
        done = merge(src, out, note=note)
    except MergeError as err:
        print(f"halffold bench --merge: {err}", file=sys.stderr)
        return 1
    print(
        f"{done['copied']} records merged into {out} ({done['unchanged']} already there); "
        f"agents added: {', '.join(done['agents']) or 'none'}; commands added: {len(done['commands'])}",
        file=sys.stderr,
    )
    return 0


def _leaderboard(args: argparse.Namespace) -> int:
    from halffold.bench.leaderboard import SuiteMismatch, write_leaderboard

    try:
        path = write_leaderboard(args.results, args.out)
    except SuiteMismatch as err:  # checked and refused (a damaged record or a missing DIR: exit 2, halffold.cli)
        print(f"halffold leaderboard: {err}", file=sys.stderr)
        return 1
    print(f"wrote {path}", file=sys.stderr)
    if args.html:
        from halffold.bench.site import write_site

        print(f"wrote {write_site(args.results, args.html)}", file=sys.stderr)
    return 0


def _compare(args: argparse.Namespace) -> int:
    from halffold.bench.compare import compare, markdown

    print(markdown(compare(args.results, args.track, args.baseline, args.agents), args.baseline), end="")
    return 0


def add_commands(sub: Any) -> None:
    """Adds ``bench``, ``leaderboard`` and ``compare`` to the ``halffold`` command's subparsers."""
    from halffold import parallel
    from halffold.agents.registry import names as agent_names
    from halffold.bench.runner import PRESETS
    from halffold.bench.suite import TRACKS

    names = ", ".join(agent_names())
    b = sub.add_parser(
        "bench",
        help="run agents on the frozen evaluation suite; one JSON record per fold, then a summary",
        description="Runs agents x folds of the frozen suite (halffold.bench.suite), writes one JSON record per "
        "fold under OUT/records (resumable: finished folds are skipped), then OUT/summary.md, summary.csv and "
        f"the figures (table1.png; horizon.png and ablations.png when the run has them). Agents: {names}; an agent spec is NAME[,key=value,...] (e.g. oracle,candidates=10).",
    )
    b.add_argument(
        "--preset",
        default="quick",
        choices=sorted(PRESETS),
        help="quick (~10 min on 2 cores), table1 (the paper's protocol), ablations (the paper's ablations and "
        "horizon sweep), generalization (poses, sizes, pants), perception (the paper's perception table, ~1 min), "
        "heldout (configurations chosen on the sim track, run on folds none was chosen on) "
        "(default: %(default)s)",
    )
    b.add_argument("--out", default="out/bench", help="results directory (default: %(default)s)")
    b.add_argument("--agents", nargs="+", default=None, metavar="SPEC", help="agents instead of the preset's")
    b.add_argument(
        "--agent-entry",
        action="append",
        default=[],
        metavar="[NAME=]MODULE:FUNCTION",
        help="add an agent: FUNCTION(env, seed, **config) returns it (repeatable)",
    )
    b.add_argument("--track", nargs="+", default=None, choices=list(TRACKS), help="tracks instead of the preset's")
    b.add_argument("--folds", nargs="+", default=None, metavar="ID", help="fold ids instead of the preset's")
    b.add_argument("--jobs", type=int, default=1, help="folds run in parallel, one process and one thread each")
    parallel.add_argument(
        b,
        "run the folds as Ray tasks, one CPU each: on the cluster at ADDRESS (e.g. auto), or without it on a "
        "local Ray instance of --jobs CPUs (default: all cores)",
    )
    b.add_argument("--check", default=None, metavar="DIR", help="only check that DIR's records match the frozen suite")
    b.add_argument(
        "--rerun",
        type=int,
        default=0,
        metavar="N",
        help="with --check: run the first N folds of every agent again and compare bit for bit (a learned agent "
        "measured on another CPU is reported as not reproducible on this CPU, not as wrong)",
    )
    b.add_argument(
        "--merge",
        default=None,
        metavar="SRC",
        help="only merge the results directory SRC (a finished run's OUT) into --out: checked against the frozen "
        "suite, records copied (never over different ones), agents and commands added to bench.json (a --out that "
        "does not exist yet becomes a new results directory)",
    )
    b.add_argument("--note", default=None, help="with --merge: what the merged row's numbers mean, kept in each record")
    b.add_argument("--no-plot", action="store_true", help="skip the PNG (no matplotlib needed)")
    b.add_argument(
        "--gif",
        nargs="?",
        const="",
        default=None,
        metavar="FOLD",
        help="also write OUT/gifs/AGENT.gif of one fold per agent (default fold: the run's first)",
    )
    b.add_argument("--quiet", action="store_true", help="no progress bar")
    b.set_defaults(run=_bench)

    lb = sub.add_parser(
        "leaderboard",
        help="write LEADERBOARD.md from results directories of `halffold bench`",
        description="Checks each results directory against the frozen suite (a mismatch is refused), ranks the "
        "agents that ran every fold of a track, and writes the tables beside the paper's Table I.",
    )
    lb.add_argument("results", nargs="+", metavar="DIR", help="results directories (OUT of `halffold bench`)")
    lb.add_argument("--out", default="LEADERBOARD.md", help="the file to write (default: %(default)s)")
    lb.add_argument(
        "--html",
        default=None,
        metavar="DIR",
        help="also write a static site of the same tables to DIR (DIR/index.html; opens from disk, offline)",
    )
    lb.set_defaults(run=_leaderboard)

    cmp = sub.add_parser(
        "compare",
        help="paired differences of agents against a baseline on the folds they share",
        description="For each agent against the baseline, on the same folds of one track: the mean of the per-fold "
        "differences of final IoU with its 95%% bootstrap interval, and on how many folds it scores higher and "
        "lower, per cloth group and over all shared folds (a Markdown table on stdout).",
    )
    cmp.add_argument("results", nargs="+", metavar="DIR", help="results directories (OUT of `halffold bench`)")
    cmp.add_argument("--track", default="sim", help="the track (default: %(default)s)")
    cmp.add_argument("--baseline", required=True, metavar="LABEL", help="the agent the others are measured against")
    cmp.add_argument("--agents", nargs="+", required=True, metavar="LABEL", help="the agents measured")
    cmp.set_defaults(run=_compare)
