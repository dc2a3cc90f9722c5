"""The Python package's layers: every import (at module level, inside a function, or as a
``"halffold.x:y"`` string resolved later) runs downward. A module that imports one above it, or a
sibling of its own rank, fails here with the file and the line."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "python" / "halffold"

#: Each top-level unit of ``halffold`` (a module or a sub-package) and its rank: a unit may import
#: only units of a lower rank. Units of one rank are independent of each other (learn and rl).
RANKS = {
    "_core": 0,
    "exceptions": 1,
    "config": 2,
    "spaces": 2,
    "stats": 2,
    "parallel": 2,
    "protocol": 3,
    "render": 4,
    "env": 5,
    "vector": 6,
    "sb3": 7,
    "baselines": 8,
    "agents": 9,
    "data": 10,
    "nn": 10,
    "learn": 11,
    "rl": 11,
    "bench": 12,
    "evaluate": 13,
    "cli": 14,
    "__main__": 15,
    "__init__": 15,
}


def _unit(path: Path) -> str:
    rel = path.relative_to(PACKAGE)
    return rel.parts[0] if len(rel.parts) > 1 else rel.stem


def _module(path: Path) -> list[str]:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    return parts[:-1] if parts[-1] == "__init__" else parts


def imports(path: Path) -> list[tuple[int, str]]:
    """(line, imported halffold unit) of every import in ``path``, relative ones resolved."""
    found = []
    here = _module(path)
    package = here if path.name == "__init__.py" else here[:-1]
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        names: list[str] = []
        if isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(package[: len(package) - node.level + 1] + ([base] if base else []))
            names = [base] + [f"{base}.{a.name}" for a in node.names] if base == "halffold" else [base]
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.Constant) and isinstance(node.value, str) and node.value.startswith("halffold."):
            if ":" in node.value and " " not in node.value:
                names = [node.value.split(":")[0]]
        for name in names:
            parts = name.split(".")
            if parts[0] == "halffold" and len(parts) > 1 and parts[1] in RANKS:
                found.append((node.lineno, parts[1]))
    return found


FILES = sorted(PACKAGE.rglob("*.py"))


def test_every_unit_has_a_rank() -> None:
    units = {_unit(f) for f in FILES} | {p.stem for p in PACKAGE.glob("*.pyi")}
    assert units <= set(RANKS), f"give these a rank in RANKS: {sorted(units - set(RANKS))}"


@pytest.mark.parametrize("path", FILES, ids=[str(f.relative_to(PACKAGE)) for f in FILES])
def test_imports_run_downward(path: Path) -> None:
    unit = _unit(path)
    upward = [
        f"{path.relative_to(PACKAGE)}:{line} imports halffold.{target} (rank {RANKS[target]} >= {RANKS[unit]})"
        for line, target in imports(path)
        if target != unit and RANKS[target] >= RANKS[unit]
    ]
    assert not upward, "\n".join(upward)


def test_the_check_sees_an_upward_import(tmp_path: Path) -> None:
    """The checker itself: a function-level import of a higher unit and a lazy string are found."""
    probe = PACKAGE / "nn" / "_probe_upward.py"
    probe.write_text('def f():\n    from halffold.bench import runner\n\nTARGET = "halffold.learn.agents:AdaFold"\n')
    try:
        assert [t for _, t in imports(probe)] == ["bench", "learn"]
    finally:
        probe.unlink()
