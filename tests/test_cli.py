"""The ``halffold`` command line."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from halffold.cli import main


@pytest.mark.parametrize("argv", [["--help"], ["demo", "--help"], ["info", "--help"]])
def test_help(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as excinfo:
        main(argv)
    assert excinfo.value.code == 0
    assert "usage: halffold" in capsys.readouterr().out


def test_demo_prints_ious_and_writes_gifs(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["demo", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    for name in ("Triangular", "Random"):
        assert name in out
        gif = tmp_path / f"halffold_{name.lower()}.gif"
        assert gif.stat().st_size > 1000
    from PIL import Image

    with Image.open(tmp_path / "halffold_triangular.gif") as im:
        assert im.n_frames > 5
    assert out.count("final IoU") == 2


def test_python_dash_m(tmp_path: Path) -> None:
    done = subprocess.run(
        [sys.executable, "-m", "halffold", "info"], capture_output=True, text=True, check=True, cwd=tmp_path
    )
    assert "HalfFold-v0" in done.stdout
