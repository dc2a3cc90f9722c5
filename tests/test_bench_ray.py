"""``halffold bench --ray``: a two-fold sweep on a local Ray instance gives the in-process records, and resumes."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path

import pytest
from halffold import parallel
from halffold.bench import records, runner
from halffold.cli import main

ray = pytest.importorskip("ray")

TWO_FOLDS = ["train-00", "cloth-00-0"]
#: What may differ between two runs of one fold: timings and where it ran.
VARIES = {"wall_s", "planning_s", "planning_s_per_step", "finished_at", "machine"}


@pytest.fixture
def no_ray_left() -> Iterator[None]:
    """Shuts down a Ray instance a failed test left running."""
    assert not ray.is_initialized()
    yield
    if ray.is_initialized():
        ray.shutdown()


def _fixed(out: Path) -> dict[str, dict]:
    return {r["fold"]: {k: v for k, v in r.items() if k not in VARIES} for r in records.iter_records(out)}


def test_a_local_ray_sweep_gives_the_in_process_records_and_resumes(
    tmp_path: Path, no_ray_left: None, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["bench", "--agents", "triangular", "--folds", *TWO_FOLDS, "--quiet", "--no-plot"]
    # No address: a local instance of --jobs CPUs, started for the run and shut down after it.
    assert main([*argv, "--out", str(tmp_path / "ray"), "--ray", "--jobs", "2"]) == 0
    assert not ray.is_initialized()
    assert "0 already done, 2 to run" in capsys.readouterr().err
    manifest = json.loads((tmp_path / "ray" / "bench.json").read_text())
    assert manifest["ray"] == "" and manifest["command"].endswith("--jobs 2 --ray")
    todo = runner.tasks([runner.parse_agent("triangular")], ["sim"], TWO_FOLDS)
    runner.run(tmp_path / "serial", todo, quiet=True)
    on_ray, serial = _fixed(tmp_path / "ray"), _fixed(tmp_path / "serial")
    assert sorted(on_ray) == sorted(TWO_FOLDS) and on_ray == serial
    # A second run finds both records and has nothing to run (no Ray started for nothing).
    assert main([*argv, "--out", str(tmp_path / "ray"), "--ray", "--jobs", "2"]) == 0
    assert "2 already done, 0 to run" in capsys.readouterr().err
    assert runner.run(tmp_path / "ray", todo, ray="", quiet=True) == []
    # A missing record is run again, on a Ray instance the caller started (and left running).
    records.record_path(tmp_path / "ray", "sim", "triangular", "train-00").unlink()
    ray.init(num_cpus=1, include_dashboard=False)
    (again,) = runner.run(tmp_path / "ray", todo, ray="", quiet=True)
    assert ray.is_initialized()
    assert again["fold"] == "train-00" and _fixed(tmp_path / "ray") == serial


def test_ray_task_errors_reach_the_driver(no_ray_left: None) -> None:
    ray.init(num_cpus=1, include_dashboard=False)
    with parallel.session():
        assert list(parallel.ray_imap(abs, [-3, 2, -1])) == [3, 2, 1]
        with pytest.raises(TypeError):
            list(parallel.ray_imap_unordered(abs, ["not a number"]))
