"""The ``halffold`` command line (also ``python -m halffold``).

A bad input (an unknown agent or fold, a damaged record, a missing or damaged dataset or
checkpoint, an invalid env setting) ends the command with one line on stderr that names the input
and what is wrong, and exit status 2; whatever the command had already written stays. ``--debug``
(anywhere on the command line) shows the traceback instead.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

__all__ = ["main", "USER_ERRORS"]

#: The exceptions that report a bad input (by module and class name, so that none of these
#: modules is imported to catch them): the command prints their message in one line, exit 2.
USER_ERRORS = frozenset(
    {
        ("halffold.bench.records", "RecordError"),
        ("halffold.bench.compare", "CompareError"),
        ("halffold.bench.runner", "SpecError"),
        ("halffold.data.schema", "DatasetError"),
        ("halffold.nn.checkpoint", "CheckpointError"),
        ("halffold.agents.registry", "UnknownAgent"),
        ("halffold.agents.registry", "AgentUnavailable"),
        ("halffold.exceptions", "UsageError"),
        ("halffold", "ConfigError"),
        ("halffold._core", "ConfigError"),
        ("halffold.exceptions", "ConfigError"),
    }
)


def _demo(args: argparse.Namespace) -> int:
    from halffold.agents import rollout
    from halffold.baselines import Random, Triangular
    from halffold.env import HalfFoldEnv
    from halffold.render import FrameRecorder, save_gif

    out = Path(args.out)
    if not args.no_gif:
        out.mkdir(parents=True, exist_ok=True)
    env = HalfFoldEnv(render_mode=None if args.no_gif else "rgb_array", preset=args.preset)
    # The paper's scripted baselines (Rust, halffold.baselines); Random is seeded like the reset.
    policies: list[tuple[str, Any]] = [("Triangular", Triangular(env)), ("Random", Random(env, seed=args.seed))]
    for name, agent in policies:
        recorder = FrameRecorder(env, name, record=not args.no_gif)
        start = time.perf_counter()
        result = rollout(recorder, agent, seed=args.seed)
        elapsed = time.perf_counter() - start
        steps = len(result.actions)
        line = f"{name:<10}  final IoU {result.final_iou:.3f}  ({steps} steps, {elapsed:.2f} s)"
        if not args.no_gif:
            frames = recorder.frames
            path = out / f"halffold_{name.lower()}.gif"
            save_gif(str(path), frames + [frames[-1]] * 4, fps=env.metadata["render_fps"])
            line += f"  -> {path}"
        print(line)
    return 0


def _info(args: argparse.Namespace) -> int:
    import halffold
    from halffold.config import preset

    print(f"halffold {halffold.__version__} ({halffold.SIMULATOR_VERSION})")
    print(f"env ids: {', '.join(halffold.ENV_IDS)}")
    if args.config:
        print(json.dumps(preset(args.preset), indent=2))
    return 0


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="halffold", description="HalfFold: a fast, reproducible cloth-folding benchmark."
    )
    parser.add_argument(
        "--debug", action="store_true", help="show the traceback of an error (also accepted after the command)"
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    demo = sub.add_parser(
        "demo",
        help="fold the default cloth with a Triangular and a Random policy; print final IoUs, write GIFs",
        description="Runs a Triangular and a Random fold on the default cloth, prints their final "
        "IoUs and writes a GIF of each (top and side view).",
    )
    demo.add_argument("--out", default="out", help="folder for the GIFs (default: %(default)s)")
    demo.add_argument("--seed", type=int, default=0, help="reset seed, also seeds Random (default: %(default)s)")
    demo.add_argument("--preset", default="default", choices=["default", "reference"], help="config preset")
    demo.add_argument("--no-gif", action="store_true", help="only print the final IoUs")
    demo.set_defaults(run=_demo)

    info = sub.add_parser(
        "info",
        help="print the version and the registered env ids",
        description="Prints HalfFold's version, the simulator version and the registered env ids.",
    )
    info.add_argument("--config", action="store_true", help="also print the preset's full config as JSON")
    info.add_argument("--preset", default="default", choices=["default", "reference"], help="config preset")
    info.set_defaults(run=_info)

    from halffold.data.cli import add_commands as add_data
    from halffold.learn.cli import add_commands as add_learn

    add_data(sub)  # collect (datasets)
    add_learn(sub)  # train (AdaFold's model)

    from halffold.bench.cli import add_commands as add_bench

    add_bench(sub)  # bench (the frozen evaluation suite)

    from halffold.rl.cli import add_commands as add_rl

    add_rl(sub)  # rl train, rl eval (Stable-Baselines3)
    return parser


def _user_error(err: BaseException) -> str | None:
    """The one line a bad input prints, or None for an error that is not one."""
    if any((c.__module__, c.__qualname__) in USER_ERRORS for c in type(err).__mro__):
        text = str(err.args[0]) if isinstance(err, KeyError) and err.args else str(err)
    elif isinstance(err, (FileNotFoundError, IsADirectoryError, NotADirectoryError, PermissionError)):
        text = f"{err.filename}: {err.strerror}" if err.filename else str(err)
    else:
        return None
    return " ".join(text.split()) or type(err).__name__


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``halffold`` command."""
    words = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in words
    words = [w for w in words if w != "--debug"]
    args = _parser().parse_args(words)
    try:
        code: int = args.run(args)
    except Exception as err:
        line = None if debug else _user_error(err)
        if line is None:
            raise
        command = " ".join(w for w in (args.command, getattr(args, "rl_command", None)) if w)
        print(f"halffold {command}: {line}", file=sys.stderr)
        return 2
    return code


if __name__ == "__main__":
    sys.exit(main())
