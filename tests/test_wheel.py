"""The wheel of ``make wheel`` installs without Rust: built once per session (cargo's cache makes
a rebuild of unchanged sources a repackaging), it carries the abi3 and manylinux tags, ``py.typed``
and the shipped checkpoints, and installed into a fresh virtual environment whose PATH has no
cargo or rustc it runs ``python -m halffold demo`` and a ``halffold bench`` smoke run.

Installing the wheel's dependencies (numpy, gymnasium, pillow) needs the package index or pip's cache.
"""

from __future__ import annotations

import os
import platform
import shutil
import subprocess
import sys
import tarfile
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DIST = ROOT / "dist"
PACKAGE = ROOT / "python" / "halffold"


def _run(cmd: list[str], **kwargs: object) -> subprocess.CompletedProcess[str]:
    result = subprocess.run(cmd, capture_output=True, text=True, **kwargs)  # type: ignore[call-overload]
    assert result.returncode == 0, f"{' '.join(cmd)} failed:\n{result.stdout[-3000:]}\n{result.stderr[-3000:]}"
    return result  # type: ignore[no-any-return]


@pytest.fixture(scope="session")
def built() -> dict[str, Path]:
    """``make wheel`` (the wheel, the sdist and `twine check --strict`) with this interpreter's venv."""
    if shutil.which("make") is None or shutil.which("cargo") is None:
        pytest.skip("make wheel needs make and cargo")
    _run(["make", "-s", "wheel", f"VENV={sys.prefix}"], cwd=ROOT)
    (wheel,) = DIST.glob("halffold-*.whl")
    (sdist,) = DIST.glob("halffold-*.tar.gz")
    return {"wheel": wheel, "sdist": sdist}


def _shipped() -> list[str]:
    """The package's data files that the wheel must carry, relative to python/."""
    files = [PACKAGE / "py.typed", *PACKAGE.glob("learn/checkpoints/*"), *PACKAGE.glob("rl/checkpoints/*/*")]
    return sorted(str(f.relative_to(PACKAGE.parent)) for f in files if f.is_file())


def test_the_wheel_is_abi3_portable_and_carries_the_data(built: dict[str, Path]) -> None:
    name = built["wheel"].name
    assert "-cp310-abi3-" in name, name
    if sys.platform.startswith("linux"):
        assert f"manylinux_2_17_{platform.machine()}" in name and "manylinux2014" in name, name
    names = set(zipfile.ZipFile(built["wheel"]).namelist())
    shipped = _shipped()
    assert any("checkpoints" in f for f in shipped) and "halffold/py.typed" in shipped
    assert set(shipped) <= names, sorted(set(shipped) - names)
    assert any(n.startswith("halffold/_core") for n in names)
    assert "halffold/bench/suite-HalfFold-v0.json" in names
    with tarfile.open(built["sdist"]) as sdist:
        in_sdist = {n.split("/", 1)[1] for n in sdist.getnames() if "/" in n}
    assert {f"python/{f}" for f in shipped} <= in_sdist


def _no_rust_env(venv: Path) -> dict[str, str]:
    """The environment of a user without Rust: the venv first, then the PATH entries that hold
    neither cargo nor rustc; nothing that points back at the source tree."""
    keep = [
        p
        for p in os.environ.get("PATH", "").split(os.pathsep)
        if p and not any((Path(p) / t).exists() for t in ("cargo", "rustc"))
    ]
    path = os.pathsep.join([str(venv / "bin"), *keep])
    assert shutil.which("cargo", path=path) is None and shutil.which("rustc", path=path) is None
    drop = {"PYTHONPATH", "VIRTUAL_ENV", "PYO3_PYTHON", "CARGO_HOME", "RUSTUP_HOME", "MAKEFLAGS", "MAKELEVEL"}
    return {**{k: v for k, v in os.environ.items() if k not in drop}, "PATH": path}


def test_the_wheel_installs_and_runs_without_rust(built: dict[str, Path], tmp_path: Path) -> None:
    venv = tmp_path / "venv"
    _run([sys.executable, "-m", "venv", str(venv)])
    env = _no_rust_env(venv)
    python = str(venv / "bin" / "python")
    _run(
        [python, "-m", "pip", "install", "-q", "--disable-pip-version-check", str(built["wheel"])],
        env=env,
        cwd=tmp_path,
    )
    where = _run([python, "-c", "import halffold; print(halffold.__file__)"], env=env, cwd=tmp_path).stdout
    assert where.startswith(str(venv)), where  # the installed copy, not the source tree

    demo = _run([python, "-m", "halffold", "demo", "--out", "gifs"], env=env, cwd=tmp_path).stdout
    print(demo)
    assert "Triangular" in demo and "final IoU" in demo
    assert sorted(p.name for p in (tmp_path / "gifs").glob("*.gif")) == [
        "halffold_random.gif",
        "halffold_triangular.gif",
    ]

    cmd = "halffold bench --agents triangular --folds train-00 --out smoke --no-plot --quiet".split()
    bench = _run(cmd, env=env, cwd=tmp_path)
    print(bench.stdout, bench.stderr)
    assert "triangular" in bench.stdout
    assert (tmp_path / "smoke" / "records" / "sim" / "triangular" / "train-00.json").is_file()
    check = _run(["halffold", "bench", "--check", "smoke"], env=env, cwd=tmp_path).stdout
    assert "MISMATCH" not in check
