#!/usr/bin/env python3
"""Checks that `cargo test --workspace --release` can reuse `maturin develop --release`'s libraries.

Cargo reuses a compiled crate only when it is built with the same features. The test build adds the
dev-dependencies of every crate, and with them they may turn on features of shared crates that the
extension alone would not (criterion did, until it became halffold-env's optional `bench` feature).
When that happens the reuse stops silently (the tests take the time of a second release build of
rapier): this check fails instead and names the features, which python/Cargo.toml can turn on too.
"""

from __future__ import annotations

import subprocess
import sys


def features(*args: str) -> dict[str, set[str]]:
    """package -> its activated features, from `cargo tree`."""
    out = subprocess.run(
        ["cargo", "tree", "-f", "{p}|{f}", "--prefix", "none", *args],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    found: dict[str, set[str]] = {}
    for line in out.splitlines():
        package, _, feats = line.removesuffix(" (*)").partition("|")
        found.setdefault(package.strip(), set()).update(f for f in feats.split(",") if f)
    return found


def main() -> int:
    extension = features("-p", "halffold-python", "-e", "normal,build")
    workspace = features("--workspace", "-e", "normal,build,dev")
    missing = {p: sorted(workspace[p] - f) for p, f in extension.items() if p in workspace and workspace[p] != f}
    if not missing:
        print(f"feature unification: the {len(extension)} crates of the extension build alike in the test build")
        return 0
    print("cargo test --workspace would rebuild crates the extension build made, with other features:")
    for package, extra in sorted(missing.items()):
        print(f"  {package}: the test build also turns on {', '.join(extra) or '(fewer features)'}")
    print("turn them on in python/Cargo.toml too (see its comment on feature unification)")
    return 1


if __name__ == "__main__":
    sys.exit(main())
