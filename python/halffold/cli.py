"""The ``halffold`` command line (also ``python -m halffold``)."""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

__all__ = ["main"]


def _demo(args: argparse.Namespace) -> int:
    from halffold._scripted import RandomFold, Triangular
    from halffold.env import HalfFoldEnv
    from halffold.render import save_gif

    out = Path(args.out)
    if not args.no_gif:
        out.mkdir(parents=True, exist_ok=True)
    env = HalfFoldEnv(render_mode=None if args.no_gif else "rgb_array", preset=args.preset)
    policies: list[Any] = [Triangular(env.action_norm), RandomFold(env.action_norm, seed=args.seed)]
    for policy in policies:
        start = time.perf_counter()
        obs, info = env.reset(seed=args.seed)
        policy.reset(obs)
        frames = [] if args.no_gif else [env.render_rgb(f"{policy.name}  step 0  IoU {info['iou']:.2f}")]
        terminated = False
        while not terminated:
            obs, _, terminated, _, info = env.step(policy.act(obs))
            if not args.no_gif:
                frames.append(env.render_rgb(f"{policy.name}  step {info['step']}  IoU {info['iou']:.2f}"))
        elapsed = time.perf_counter() - start
        line = f"{policy.name:<10}  final IoU {info['final_iou']:.3f}  ({info['step']} steps, {elapsed:.2f} s)"
        if not args.no_gif:
            path = out / f"halffold_{policy.name.lower()}.gif"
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

    info = sub.add_parser("info", help="print the version and the registered env ids", description="Prints "
                          "HalfFold's version, the simulator version and the registered env ids.")
    info.add_argument("--config", action="store_true", help="also print the preset's full config as JSON")
    info.add_argument("--preset", default="default", choices=["default", "reference"], help="config preset")
    info.set_defaults(run=_info)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``halffold`` command."""
    args = _parser().parse_args(argv)
    code: int = args.run(args)
    return code


if __name__ == "__main__":
    sys.exit(main())
