"""``halffold bench``: the frozen suite, records, resume, the summary's statistics, a smoke run."""

from __future__ import annotations

import csv
import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from halffold import _core
from halffold.agents.registry import AgentUnavailable, resolve
from halffold.bench import check, records, runner, suite, summary
from halffold.cli import main

TWO_FOLDS = ["train-00", "cloth-00-0"]


def test_suite_file_is_the_generator_frozen() -> None:
    published = suite.load_suite()
    assert published == json.loads(json.dumps(suite.build_suite()))
    assert published["env_version"] == _core.ENV_VERSION
    assert suite.suite_path().name == f"suite-{_core.ENV_VERSION}.json"
    sim = published["tracks"]["sim"]["folds"]
    assert published["tracks"]["camera"]["folds"] == sim
    assert published["tracks"]["camera"]["env"]["obs_mode"] == "camera"
    training = [f for f in sim if f["group"] == "training"]
    random_ = [f for f in sim if f["group"] == "random"]
    assert len(training) == 20 and all(f["cloth"] == {"elastic": 40.0, "bending": 60.0} for f in training)
    cloths = {f["cloth_id"]: tuple(f["cloth"].values()) for f in random_}
    assert len(random_) == 20 and len(cloths) == 10 and len(set(cloths.values())) == 10
    assert all(20.0 <= v <= 100.0 for c in cloths.values() for v in c)
    assert len({f["reset_seed"] for f in sim}) == 40 and len({f["id"] for f in sim}) == 40
    assert all(f["jitter"] == {"translation": 0.003, "rotation": 3.0} for f in sim)


def _tasks(*agents: str, folds: list[str] = TWO_FOLDS) -> list[runner.Task]:
    return runner.tasks([runner.parse_agent(a) for a in agents], ["sim"], folds)


def test_record_round_trip(tmp_path: Path) -> None:
    (task,) = _tasks("triangular", folds=["cloth-00-0"])
    record = runner.run_fold(task)
    path = records.write(tmp_path, record)
    assert path == tmp_path / "records" / "sim" / "triangular" / "cloth-00-0.json"
    assert records.read(path) == json.loads(json.dumps(record))
    assert list(records.iter_records(tmp_path)) == [records.read(path)]
    fold = task.fold
    assert record["cloth"] == fold["cloth"] and record["reset_seed"] == fold["reset_seed"]
    assert record["env_version"] == _core.ENV_VERSION and record["machine"]["cores"]
    assert 0.0 < record["final_iou"] <= 1.0 and record["steps"] > 0
    assert record["planning_s_per_step"] >= 0.0 and record["wall_s"] > 0.0
    # The same fold again gives the same fold (deterministic simulator, fixed seeds).
    assert runner.run_fold(task)["final_iou"] == record["final_iou"]


def test_resume_skips_done_records(tmp_path: Path) -> None:
    todo = _tasks("random", "triangular")
    first = runner.run(tmp_path, todo, quiet=True)
    assert len(first) == 4 and runner.pending(tmp_path, todo) == []
    assert runner.run(tmp_path, todo, quiet=True) == []
    records.record_path(tmp_path, "sim", "random", "cloth-00-0").unlink()
    again = runner.run(tmp_path, todo, quiet=True)
    assert [(r["agent"], r["fold"]) for r in again] == [("random", "cloth-00-0")]
    # Another setting under the same label must not mix with the records.
    other = [runner.Task(runner.AgentSpec("random", "random", {"steps": 6}), "sim", todo[0].fold)]
    with pytest.raises(ValueError, match="use another --out"):
        runner.pending(tmp_path, other)


def test_stats_match_a_hand_computation() -> None:
    s = summary.stats([0.2, 0.4, 0.9])
    assert s["n"] == 3 and s["mean"] == pytest.approx(0.5)
    assert s["std"] == pytest.approx(math.sqrt((0.3**2 + 0.1**2 + 0.4**2) / 2))
    # Of the 27 equally likely resamples of 3 values, the lowest mean (all 0.2) and the highest
    # (all 0.9) each have probability 1/27 = 3.7% > 2.5%: the 95% interval is [0.2, 0.9].
    assert (s["ci_low"], s["ci_high"]) == pytest.approx((0.2, 0.9))
    # Two values: means a, (a+b)/2, b with probabilities 1/4, 1/2, 1/4.
    assert summary.bootstrap_interval([0.3, 0.7]) == pytest.approx((0.3, 0.7))
    # A wide sample: the interval lies inside the range and around the mean, about 2 standard errors each side.
    x = np.linspace(0.0, 1.0, 41)
    low, high = summary.bootstrap_interval(x)
    se = x.std(ddof=1) / math.sqrt(len(x))
    assert low < 0.5 < high and (high - low) / 2 == pytest.approx(1.96 * se, rel=0.1)
    one = summary.stats([0.42])
    assert one["std"] == 0.0 and (one["ci_low"], one["ci_high"]) == pytest.approx((0.42, 0.42))


def test_a_cluster_interval_resamples_whole_clusters() -> None:
    from halffold.stats import cluster_bootstrap_interval

    x = np.linspace(0.0, 1.0, 12)
    # every value its own cluster: the plain bootstrap of the values
    assert cluster_bootstrap_interval(x, np.arange(12)) == pytest.approx(summary.bootstrap_interval(x))
    # the same 12 values as 3 clusters of 4 alike ones: far fewer independent draws, a wider interval
    alike = np.repeat([0.1, 0.5, 0.9], 4)
    low, high = cluster_bootstrap_interval(alike, np.repeat(["a", "b", "c"], 4))
    naive_low, naive_high = summary.bootstrap_interval(alike)
    assert low < naive_low < 0.5 < naive_high < high
    # clusters of unequal size weigh each value once: one cluster is its mean exactly
    assert cluster_bootstrap_interval([0.2, 0.4, 0.9], ["f", "f", "f"]) == pytest.approx((0.5, 0.5))
    assert all(np.isnan(cluster_bootstrap_interval([], [])))
    # a ratio of sums: one cluster is its ratio exactly; denominators of ones are the mean's interval
    assert cluster_bootstrap_interval([1.0, 2.0], ["f", "f"], denominators=[2.0, 4.0]) == pytest.approx((0.5, 0.5))
    ones = cluster_bootstrap_interval(alike, np.repeat(["a", "b", "c"], 4), denominators=np.ones(12))
    assert ones == pytest.approx((low, high))
    with pytest.raises(ValueError, match="denominators: one per value"):
        cluster_bootstrap_interval(x, np.arange(12), denominators=[1.0])


def test_smoke_two_agents_two_folds(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "bench"
    argv = ["bench", "--out", str(out), "--agents", "random", "triangular", "--folds", *TWO_FOLDS, "--quiet", "--gif"]
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        argv.append("--no-plot")
    assert main(argv) == 0
    md = (out / "summary.md").read_text()
    assert "| random |" in md and "| triangular |" in md and "0.40 ± 0.17" in md  # the paper's Random
    with (out / "summary.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert [(r["agent"], r["group"]) for r in rows] == [
        ("random", "training"),
        ("random", "random"),
        ("triangular", "training"),
        ("triangular", "random"),
    ]
    recs = {(r["agent"], r["group"]): r["final_iou"] for r in records.iter_records(out)}
    for r in rows:
        assert float(r["mean"]) == pytest.approx(recs[(r["agent"], r["group"])]) and r["n"] == "1"
    if "--no-plot" not in argv:
        assert (out / "table1.png").stat().st_size > 1000
    # One GIF per agent, of the run's first fold, linked from the summary.
    from PIL import Image

    for agent in ("random", "triangular"):
        gif = Image.open(out / "gifs" / f"{agent}.gif")
        assert gif.n_frames > 5 and f"gifs/{agent}.gif" in md
    ok, lines = check.check(out)
    assert ok, lines
    assert main(["bench", "--check", str(out)]) == 0
    # A tampered record no longer matches the frozen suite.
    path = records.record_path(out, "sim", "triangular", "train-00")
    record = json.loads(path.read_text())
    record["cloth"]["elastic"] = 41.0
    path.write_text(json.dumps(record))
    ok, lines = check.check(out)
    assert not ok and any("MISMATCH sim/triangular/train-00" in line for line in lines)


def test_process_pool_gives_the_same_records(tmp_path: Path) -> None:
    todo = _tasks("random")
    serial = {r["fold"]: r["final_iou"] for r in runner.run(tmp_path / "a", todo, quiet=True)}
    pooled = {r["fold"]: r["final_iou"] for r in runner.run(tmp_path / "b", todo, jobs=2, quiet=True)}
    assert pooled == serial


def test_agent_entry_and_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    spec = runner.parse_agent("mine", {"mine": "halffold.agents.registry:_triangular"})
    assert spec.entry == "halffold.agents.registry:_triangular"
    (record,) = runner.run(tmp_path, runner.tasks([spec], ["sim"], ["train-00"]), quiet=True)
    assert record["agent"] == "mine" and record["entry"] == "halffold.agents.registry:_triangular"
    with pytest.raises(runner.SpecError, match="unknown agent 'no-such-agent'; known: adafold, "):
        runner.parse_agent("no-such-agent")
    # Without Ray installed, --ray says how to get it (tests/test_bench_ray.py runs it when it is).
    with pytest.MonkeyPatch.context() as mp:
        mp.setitem(sys.modules, "ray", None)
        assert main(["bench", "--out", str(tmp_path), "--ray"]) == 2
    assert "pip install halffold[ray]" in capsys.readouterr().err
    entry = resolve("adafold")
    if entry.unavailable({"model": str(tmp_path / "missing.safetensors")}) is None:
        pytest.fail("a missing checkpoint must make AdaFold unavailable")
    import gymnasium as gym

    env = gym.make("HalfFold-v0")
    with pytest.raises(AgentUnavailable, match="missing"):
        entry.factory(env, 0, model=str(tmp_path / "missing.safetensors"))


def test_evaluate_from_python(tmp_path: Path) -> None:
    from halffold.agents.registry import _triangular
    from halffold.evaluate import evaluate, summary_of

    by_name = evaluate("triangular", folds=TWO_FOLDS)
    by_factory = evaluate(_triangular, folds=TWO_FOLDS, out=str(tmp_path))
    assert [r["final_iou"] for r in by_name] == [r["final_iou"] for r in by_factory]
    assert len(list(records.iter_records(tmp_path))) == 2
    groups = summary_of(by_name)
    assert set(groups) == {"training", "random"} and groups["training"]["n"] == 1
