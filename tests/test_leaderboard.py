"""``halffold leaderboard``: ranks the agents that ran the whole track, beside the paper, checks the
paper's ordering, and refuses results that do not match the frozen suite."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from halffold.bench import records, runner
from halffold.cli import main


@pytest.fixture(scope="module")
def results(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("leaderboard") / "bench"
    agents = [runner.parse_agent(a) for a in ("random", "triangular")]
    runner.run(out, runner.tasks(agents, ["sim"], None), quiet=True)  # all 40 folds, ~10 s
    partial = [runner.parse_agent("tuned-shape")]
    runner.run(out, runner.tasks(partial, ["sim"], ["train-00"]), quiet=True)
    return out


def test_leaderboard_ranks_complete_agents_beside_the_paper(results: Path, tmp_path: Path) -> None:
    path = tmp_path / "LEADERBOARD.md"
    assert main(["leaderboard", str(results), "--out", str(path)]) == 0
    md = path.read_text()
    ious = {
        a: [r["final_iou"] for r in records.iter_records(results) if r["agent"] == a] for a in ("random", "triangular")
    }
    means = {a: float(np.mean(v)) for a, v in ious.items()}
    first, second = sorted(means, key=lambda a: -means[a])
    lines = [line for line in md.splitlines() if line.startswith("| 1 |") or line.startswith("| 2 |")]
    assert f"`{first}`" in lines[0] and f"`{second}`" in lines[1]
    assert f"{means['random']:.3f} ± {np.std(ious['random'], ddof=1):.3f}" in md
    assert "0.39 ± 0.14" in md and "0.41 ± 0.02" in md  # the paper's Random and Triangular
    # The paper's "Triangular ≈ Random" holds when the two 95% intervals overlap; the line says which.
    from halffold.stats import stats

    a, b = stats(ious["triangular"]), stats(ious["random"])
    holds = a["ci_low"] <= b["ci_high"] and b["ci_low"] <= a["ci_high"]
    line = (
        f"- {'✔' if holds else '✘'} Triangular ≈ Random: {a['mean']:.3f} [{a['ci_low']:.3f}, {a['ci_high']:.3f}] vs "
        f"{b['mean']:.3f} [{b['ci_low']:.3f}, {b['ci_high']:.3f}]"
    )
    assert line in md.splitlines() and holds  # on the suite, Triangular's interval lies inside Random's
    assert "`tuned-shape`" not in md  # ran 1 of 40 folds: not ranked


def test_a_claim_that_fails_is_marked(results: Path, tmp_path: Path) -> None:
    import shutil

    copy = tmp_path / "shifted"
    shutil.copytree(results, copy)
    for path in (copy / "records" / "sim" / "triangular").glob("*.json"):
        record = json.loads(path.read_text())
        record["final_iou"] = min(1.0, record["final_iou"] + 0.3)  # far above Random: not "about equal"
        path.write_text(json.dumps(record))
    path = tmp_path / "LB.md"
    assert main(["leaderboard", str(copy), "--out", str(path)]) == 0
    (line,) = [x for x in path.read_text().splitlines() if "Triangular ≈ Random" in x]
    assert line.startswith("- ✘ Triangular ≈ Random: 0.66")


def test_leaderboard_refuses_records_off_the_suite(results: Path, tmp_path: Path) -> None:
    import shutil

    copy = tmp_path / "tampered"
    shutil.copytree(results, copy)
    path = records.record_path(copy, "sim", "random", "train-03")
    record = json.loads(path.read_text())
    record["reset_seed"] = 99
    path.write_text(json.dumps(record))
    assert main(["leaderboard", str(copy), "--out", str(tmp_path / "LB.md")]) == 1
    assert not (tmp_path / "LB.md").exists()
